"""Plots of an evaluation (``softjet evaluate --out DIR``): the speed traces and crank schedules of
the best baselines and the policy, and the baseline grid or the speed errors; and the report's
JSON beside it. The evaluation itself is :mod:`softjet_env.rl.evaluation` (data only).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..atomic_files import atomic_savefig, atomic_write_json
from ..rl.evaluation import resolve_hook, task_evaluation


def default_stem(report: dict[str, Any]) -> str:
    """``<policy stem>`` (plus ``_<task>`` unless the stem names it), or ``baselines_<task>``."""
    task = report["task"]
    if report.get("policy"):
        stem = Path(report["policy"]).stem
        return stem if task in stem else f"{stem}_{task}"
    return f"baselines_{task}"


def write_evaluation(result, out_dir, *, name: str | None = None, plots: bool = True) -> list[Path]:
    """Write ``<out_dir>/<name>.json`` (the report) and, with ``plots``, ``<name>.png``; atomically.

    Returns the paths written. The PNG needs matplotlib (the viz extra).
    """
    out_dir = Path(out_dir)
    stem = name or default_stem(result.report)
    written = []
    if plots:
        written.append(plot_evaluation(result.report, result.rollouts, out_dir / f"{stem}.png"))
    written.append(atomic_write_json(out_dir / f"{stem}.json", result.report))
    return written


def plot_evaluation(report: dict[str, Any], d: dict[str, Any], path) -> Path:
    """The comparison plot of an evaluation (``Evaluation.report``, ``Evaluation.rollouts``) as PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if report.get("env_id") == "SoftJet3D-v0":
        return _plot_free(report, d, path, plt)
    t = d["const"]["t"]
    fig, axes = plt.subplots(3, 1, figsize=(9, 10), constrained_layout=True)
    win = t > t[-1] - 4.0  # the last 4 s, to see the cycles
    # the task's panels, as its evaluation declares them (envs/tasks.py Task.evaluation)
    resolve_hook(task_evaluation(report.get("env_id", "SoftJet-v0"), report["task"]).panels)(report, d, axes, t, win)
    axes[0].set_xlabel("time (s)")
    axes[0].set_ylabel("speed (m/s)")
    axes[0].legend(fontsize=7, loc="lower right")
    axes[1].set_xlabel("time (s)")
    axes[1].set_ylabel("crank speed (rad/s)")
    axes[1].set_title("crank-speed schedules, last 4 s: command (solid), actual crank speed (dotted)")
    if axes[1].get_legend_handles_labels()[0]:
        axes[1].legend(fontsize=7, loc="upper right")
    out = atomic_savefig(fig, path, dpi=90)
    plt.close(fig)
    return out


def _schedules_panels(report, d, axes, t, win, *, metric: str, label: str, unit: str) -> None:
    """cruise and efficient_cruise: the speed traces and crank schedules of the best constant, the
    best two-speed schedule and the policy; the baseline grid's ``metric`` against crank speed."""
    const, two, pol = d["const"], d["two"], d["policy"]
    i, j = d["i_const"], d["i_two"]
    series = [
        (f"best constant {report['constant']['best_speed_rad_s']:.2f} rad/s", const, i, "C0"),
        (f"best two-speed {report['two_speed']['best_taut_speed_rad_s']:.2f}/"
         f"{report['two_speed']['best_slack_speed_rad_s']:.2f} rad/s", two, j, "C1")]
    if pol is not None:
        series.append(("policy", pol, 0, "C3"))
    for name, res, k, c in series:
        axes[0].plot(t, res["step_speed"][:, k], color=c, lw=0.8, label=f"{name}: {res['distance'][k]:.2f} m")
        axes[1].plot(t[win], res["command"][win, k], color=c, lw=1.0, label=f"{name} (command)")
        axes[1].plot(t[win], res["crank_speed"][win, k], color=c, lw=0.6, ls=":")
    axes[0].set_title(f"{report['prototype']}, {report['task']}: control-step mean speed")
    c, two_best, p = report["constant"], report["two_speed"], report.get("policy_result")
    values = c["distances_m"] if metric == "distance" else c["episode_returns"]
    axes[2].plot(report["constant_grid"]["speeds_rad_s"], values, "o-", ms=3, label="constant crank speed")
    axes[2].axhline(two_best["best_distance_m"] if metric == "distance" else two_best["best_return"], color="C1",
                    ls="--", label="best two-speed")
    if p is not None:
        axes[2].axhline(p["mean_distance_m"] if metric == "distance" else p["mean_return"], color="C3", ls="-",
                        label="policy")
    axes[2].set_xlabel("crank speed (rad/s)")
    axes[2].set_ylabel(f"{label} in {report['episode_seconds']:.0f} s ({unit})")
    axes[2].legend(fontsize=8)


def cruise_panels(report, d, axes, t, win) -> None:
    """cruise: the schedules' speed traces and distances."""
    _schedules_panels(report, d, axes, t, win, metric="distance", label="distance", unit="m")


def return_panels(report, d, axes, t, win) -> None:
    """Any task without its own panels (efficient_cruise among them): traces and episode returns."""
    _schedules_panels(report, d, axes, t, win, metric="return", label="episode return", unit="-")


def track_panels(report, d, axes, t, win) -> None:
    """track: the policy's and the two-speed oracle's speed traces against three targets; the RMS errors."""
    two, pol = d["two"], d["policy"]
    targets = d["targets"]
    k_show = min(len(targets), 3)
    for e in range(k_show):
        c = f"C{e}"
        tg = targets[e]
        if pol is not None:
            axes[0].plot(t, pol["step_speed"][:, e], color=c, lw=0.7, label=f"policy, target {tg:.3f} m/s")
            axes[1].plot(t[win], pol["command"][win, e], color=c, lw=1.0, label=f"policy, target {tg:.3f}")
        k = d["i_two"][e]
        axes[0].plot(t, two["step_speed"][:, k], color=c, lw=0.5, ls="--", alpha=0.6,
                     label=f"two-speed oracle {report['two_speed']['per_target_best_taut_speed_rad_s'][e]:.1f}/"
                           f"{report['two_speed']['per_target_best_slack_speed_rad_s'][e]:.1f} rad/s")
        axes[1].plot(t[win], two["command"][win, k], color=c, lw=0.6, ls="--")
        if pol is not None:
            axes[1].plot(t[win], pol["crank_speed"][win, e], color=c, lw=0.6, ls=":")
        axes[0].axhline(tg, color=c, lw=0.8, ls=":")
    axes[0].set_title(f"{report['prototype']}, track: control-step mean speed (dotted: targets)")
    names = ["constant (oracle)", "two-speed (oracle)"] + (["policy"] if pol is not None else [])
    vals = [report["constant"]["relative_rms_error"], report["two_speed"]["relative_rms_error"]]
    if pol is not None:
        vals.append(report["policy_result"]["relative_rms_error"])
    axes[2].bar(names, [100 * v for v in vals], color=["C0", "C1", "C3"][: len(vals)])
    axes[2].axhline(15, color="k", ls=":", label="15 % target")
    axes[2].set_ylabel("RMS speed error (%)")
    axes[2].set_title("cycle-averaged RMS speed error, % of the mean target speed")
    axes[2].legend(fontsize=8)


#: Task -> the three panels of its evaluation plot (speed traces, crank schedules, the comparison).


def _plot_free(report: dict[str, Any], d: dict[str, Any], path, plt) -> Path:
    """SoftJet3D-v0: the mean return against the heading controller's crank speed (the policy's as a
    line), and the paths of the first episode seen from above."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), constrained_layout=True)
    c, p = report["constant"], report.get("policy_result")
    ax = axes[0]
    ax.plot(report["constant_grid"]["speeds_rad_s"], c["mean_returns"], "o-", ms=3,
            label="heading controller, constant crank speed")
    if p is not None:
        ax.axhline(p["mean_return"], color="C3", label="policy")
    ax.set_xlabel("crank speed (rad/s)")
    ax.set_ylabel(f"mean return ({report['episodes']} episode(s))")
    ax.set_title(f"{report['prototype']}, SoftJet3D-v0 task {report['task']}")
    ax.legend(fontsize=8)
    ax = axes[1]
    series = [(f"heading controller {c['best_speed_rad_s']:.2f} rad/s", d["const"], "C0")]
    if d.get("policy") is not None:
        series.append(("policy", d["policy"], "C3"))
    for label, res, color in series:
        if "position" in res["trace"]:
            xy = res["trace"]["position"][:, 0, :2]
            start = res["start"]["position"][0, :2]
            ax.plot(np.r_[start[0], xy[:, 0]], np.r_[start[1], xy[:, 1]], color=color, label=label)
    ax.plot([0.0], [0.0], "ko", ms=4)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("first episode, seen from above")
    ax.legend(fontsize=8)
    out = atomic_savefig(fig, path, dpi=90)
    plt.close(fig)
    return out
