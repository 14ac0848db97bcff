"""Evaluation of a SoftJet-v0 policy against the open-loop crank baselines, as data.

``evaluate`` runs the baselines of :mod:`softjet_env.rl.baselines` (on the same task, prototype and
limits as the policy) and the policy's episodes in ONE batch (:mod:`softjet_env.rl.rollouts`) and
returns an :class:`Evaluation`: the comparison report (a JSON-ready dict) and the rollouts behind
it. Nothing here plots, writes files or knows a repository path: ``softjet evaluate --out DIR``
writes the report and its plot (:mod:`softjet_env.viz.evaluation_plots`).

Metrics, per task (:data:`TASK_METRICS`)
----------------------------------------
``cruise``: the distance swum in the episode (25 s by default), ``x(T) - x(0)``, under the
caller's environment options (by default the environment's defaults, so the command-change cost a
policy was trained with does not matter).

``track``: the speed error is measured on the **cycle-averaged speed**: the mean speed over each
jet cycle, a cycle running from one pulse (the ``pulses`` counter incrementing) to the next, for
the cycles that start after a settling time (5 s, the spin-up from rest). Per episode the error is
the RMS of (cycle speed - target); the reported ``rms_speed_error`` is the RMS over all episodes'
cycles (episodes weighted equally) and ``relative_rms_error`` divides it by the mean target speed.
An episode with fewer than two pulses after the settling time counts its mean speed over
[settle, T] as its single cycle. The RMS error of the control-step-mean speed (dx / control_dt per
0.05 s step, which includes the within-cycle surge of a pulsed jet) is reported too. For the
baselines, whose trajectories do not depend on the target, each episode's target gets the grid
point with the smallest error (an oracle open-loop lookup table).

The task of a policy is read from its run information (:func:`softjet_env.rl.policies.policy_env_kwargs`)
or given by the caller; it is never guessed from the observation size.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..physics.energy import finite_or_none
from .baselines import (
    ConstantSchedule,
    PolicyController,
    TwoSpeedSchedule,
    constant_speeds,
    two_speed_grid,
)
from .rollouts import episode_spec, rollout, rollout_stacked

SETTLE_SECONDS = 5.0


def run_constant(speeds, *, env_kwargs=None, seed: int = 0, **kw) -> dict[str, Any]:
    """All constant crank speeds ``speeds`` (rad/s) in one batch."""
    spec = episode_spec(env_kwargs)
    ctrl = ConstantSchedule(speeds, spec.crank_speed_range)
    return rollout(ctrl, ctrl.n, env_kwargs=env_kwargs, seed=seed, **kw)


def run_two_speed(omega_taut, omega_slack, *, env_kwargs=None, seed: int = 0, **kw) -> dict[str, Any]:
    """Vehicle i at ``omega_taut[i]`` while its cable is taut and ``omega_slack[i]`` otherwise."""
    spec = episode_spec(env_kwargs)
    ctrl = TwoSpeedSchedule(omega_taut, omega_slack, spec.crank_speed_range)
    return rollout(ctrl, ctrl.n, env_kwargs=env_kwargs, seed=seed, **kw)


def run_all(speeds, omega_taut, omega_slack, policy=None, episodes: int = 0, *, seed: int = 0,
            env_kwargs=None, progress: str | None = None):
    """Constant speeds, two-speed schedules and ``episodes`` policy episodes in one batch.

    Returns (constant, two_speed, policy or None) results. Baseline vehicle i is seeded seed + i,
    policy episode e seed + e (the same seeds a single environment would get).
    """
    spec = episode_spec(env_kwargs)
    const = ConstantSchedule(speeds, spec.crank_speed_range)
    two = TwoSpeedSchedule(omega_taut, omega_slack, spec.crank_speed_range)
    npol = int(episodes) if policy is not None else 0
    parts = [const, two] + ([PolicyController(policy, npol)] if npol else [])
    seeds = np.concatenate([seed + np.arange(const.n + two.n), seed + np.arange(npol)]).astype(np.int64)
    res = rollout_stacked(parts, seeds=seeds, env_kwargs=env_kwargs, progress=progress)
    return res[0], res[1], (res[2] if npol else None)


# -- track metrics --------------------------------------------------------------------------------------
def cycle_speeds(res: dict[str, Any], settle: float = SETTLE_SECONDS) -> list[np.ndarray]:
    """Per vehicle, the mean speed of each jet cycle starting at or after ``settle`` seconds."""
    t, x, pulses = res["t"], res["x"], res["pulses"]
    t_all = np.concatenate([[0.0], t])
    out = []
    for i in range(x.shape[1]):
        xi = np.concatenate([[0.0], x[:, i]])
        p = np.concatenate([[pulses[0, i]], pulses[:, i]])
        edges = np.nonzero(np.diff(p) > 0)[0] + 1  # index into t_all where a pulse completed
        edges = edges[t_all[edges] >= settle - 1e-9]
        if edges.size >= 2:
            out.append(np.diff(xi[edges]) / np.diff(t_all[edges]))
        else:
            k = int(np.searchsorted(t_all, settle - 1e-9))
            out.append(np.array([(xi[-1] - xi[k]) / (t_all[-1] - t_all[k])]))
    return out


def _rms_err_cycles(cycles: list[np.ndarray], targets: np.ndarray) -> np.ndarray:
    """Per-episode RMS of cycle speed - target (targets per episode)."""
    return np.array([math.sqrt(float(np.mean((c - tg) ** 2))) for c, tg in zip(cycles, targets, strict=True)])


def _rms_err_steps(res: dict[str, Any], targets: np.ndarray, settle: float = SETTLE_SECONDS) -> np.ndarray:
    m = res["t"] > settle + 1e-9
    u = res["step_speed"][m]
    return np.sqrt(np.mean((u - targets[None, :]) ** 2, axis=0))


def _oracle(cycles_grid: list[np.ndarray], res_grid, targets: np.ndarray, settle: float):
    """For each target, the grid schedule with the smallest cycle RMS error: (index, cycle err, step err)."""
    idx, err_c, err_s = [], [], []
    m = res_grid["t"] > settle + 1e-9
    u = res_grid["step_speed"][m]
    for tg in targets:
        errs = np.array([math.sqrt(float(np.mean((c - tg) ** 2))) for c in cycles_grid])
        j = int(np.argmin(errs))
        idx.append(j)
        err_c.append(float(errs[j]))
        err_s.append(float(np.sqrt(np.mean((u[:, j] - tg) ** 2))))
    return np.array(idx), np.array(err_c), np.array(err_s)


def _pooled_rms(per_episode: np.ndarray) -> float:
    return float(math.sqrt(float(np.mean(np.asarray(per_episode) ** 2))))


# -- per-task metrics -----------------------------------------------------------------------------------
def _cruise_metrics(report: dict, const, two, pol, grids, episode_seconds: float, targets=None) -> dict:
    speeds, axis, wt, ws = grids
    i = int(np.argmax(const["distance"]))
    j = int(np.argmax(two["distance"]))
    best_c = float(const["distance"][i])
    best_2 = float(two["distance"][j])
    report["constant"] = {"distances_m": const["distance"].tolist(), "best_speed_rad_s": float(speeds[i]),
                          "best_distance_m": best_c}
    report["two_speed"] = {"distances_m": two["distance"].reshape(axis.size, axis.size).tolist(),
                           "best_taut_speed_rad_s": float(wt[j]), "best_slack_speed_rad_s": float(ws[j]),
                           "best_distance_m": best_2}
    if pol is not None:
        d = pol["distance"]
        report["policy_result"] = {
            "distances_m": d.tolist(), "mean_distance_m": float(d.mean()),
            "mean_speed_m_s": float(d.mean() / episode_seconds),
            "episode_return": pol["episode_return"].tolist(),
            "pulses": pol["pulses"][-1].tolist(),
            "ratio_to_best_constant": float(d.mean() / best_c),
            "ratio_to_best_two_speed": float(d.mean() / best_2),
        }
    return {"i_const": i, "i_two": j}


def _track_metrics(report: dict, const, two, pol, grids, episode_seconds: float, targets=None) -> dict:
    speeds, axis, wt, ws = grids
    cyc_c = cycle_speeds(const)
    cyc_2 = cycle_speeds(two)
    ic, ec, es = _oracle(cyc_c, const, targets, SETTLE_SECONDS)
    i2, e2c, e2s = _oracle(cyc_2, two, targets, SETTLE_SECONDS)
    mean_target = float(np.mean(targets))
    report["targets_m_s"] = targets.tolist()
    report["mean_target_m_s"] = mean_target
    report["speed_error_definition"] = (
        f"cycle-averaged speed (pulse to pulse) for cycles starting after {SETTLE_SECONDS} s; "
        "RMS over all episodes' cycles, episodes weighted equally")
    report["constant"] = {
        "per_target_best_speed_rad_s": speeds[ic].tolist(), "per_target_rms_error_m_s": ec.tolist(),
        "rms_speed_error_m_s": _pooled_rms(ec), "relative_rms_error": _pooled_rms(ec) / mean_target,
        "step_rms_speed_error_m_s": _pooled_rms(es)}
    report["two_speed"] = {
        "per_target_best_taut_speed_rad_s": wt[i2].tolist(), "per_target_best_slack_speed_rad_s": ws[i2].tolist(),
        "per_target_rms_error_m_s": e2c.tolist(), "rms_speed_error_m_s": _pooled_rms(e2c),
        "relative_rms_error": _pooled_rms(e2c) / mean_target, "step_rms_speed_error_m_s": _pooled_rms(e2s)}
    if pol is not None:
        cyc_p = cycle_speeds(pol)
        ep = _rms_err_cycles(cyc_p, targets)
        eps_ = _rms_err_steps(pol, targets)
        report["policy_result"] = {
            "per_episode_rms_error_m_s": ep.tolist(), "rms_speed_error_m_s": _pooled_rms(ep),
            "relative_rms_error": _pooled_rms(ep) / mean_target,
            "step_rms_speed_error_m_s": _pooled_rms(eps_),
            "step_relative_rms_error": _pooled_rms(eps_) / mean_target,
            "mean_cycle_speed_m_s": [float(np.mean(c)) for c in cyc_p],
            "episode_return": pol["episode_return"].tolist()}
    return {"i_const": ic, "i_two": i2, "targets": targets}


def _efficient_metrics(report: dict, const, two, pol, grids, episode_seconds: float, targets=None,
                       env_kwargs=None) -> dict:
    """efficient_cruise (docs/ENERGY.md section 5): the baselines ranked by the task's own objective
    (episode return), with the task's metrics (envs/tasks.py: distance, jet energy, cost of
    transport, distance per joule, and the electrical energy under the motor reading)."""
    from ..envs.config import EnvConfig
    from ..envs.tasks import make_task

    task = make_task(EnvConfig(**{k: v for k, v in (env_kwargs or {}).items()}))
    speeds, axis, wt, ws = grids

    def table(res):
        return {k: np.asarray(v, dtype=float) for k, v in task.metrics(res).items()}

    mc, m2 = table(const), table(two)
    i = int(np.argmax(const["episode_return"]))
    j = int(np.argmax(two["episode_return"]))
    report["constant"] = {"episode_returns": const["episode_return"].tolist(), "best_speed_rad_s": float(speeds[i]),
                          "best_return": float(const["episode_return"][i]),
                          "best": {k: finite_or_none(v[i]) for k, v in mc.items()},
                          # None if no speed moved the vehicle forward (every cost inf)
                          "lowest_cost_of_transport_J_per_kg_m":
                              finite_or_none(np.min(mc["cost_of_transport_J_per_kg_m"]))}
    report["two_speed"] = {"best_taut_speed_rad_s": float(wt[j]), "best_slack_speed_rad_s": float(ws[j]),
                           "best_return": float(two["episode_return"][j]),
                           "best": {k: finite_or_none(v[j]) for k, v in m2.items()}}
    if pol is not None:
        mp = table(pol)
        report["policy_result"] = {
            "episode_return": pol["episode_return"].tolist(),
            "mean_return": float(np.mean(pol["episode_return"])),
            **{f"mean_{k}": finite_or_none(np.mean(v)) for k, v in mp.items()},
            "ratio_to_best_constant_return": float(np.mean(pol["episode_return"]) / report["constant"]["best_return"]),
        }
    return {"i_const": i, "i_two": j}


#: Task name -> the function that fills the report's metrics (and returns what the plot marks).
#: When the task registry of softjet_env.envs.tasks declares evaluation metrics, this table is read
#: from it; a task without an entry cannot be evaluated against the baselines.
TASK_METRICS = {"cruise": _cruise_metrics, "track": _track_metrics, "efficient_cruise": _efficient_metrics}


@dataclasses.dataclass
class Evaluation:
    """The comparison ``report`` (JSON-ready) and the ``rollouts`` behind it (for plots)."""

    report: dict[str, Any]
    rollouts: dict[str, Any]


def evaluate(policy=None, *, task: str | None = None, episodes: int = 5, prototype="prototype3",
             seed: int = 0, grid: int = 41, two_speed_grid_points: int = 12,
             env_kwargs: dict[str, Any] | None = None, policy_path: str | os.PathLike | None = None,
             progress: bool = False) -> Evaluation:
    """Evaluate a policy (or the baselines alone, ``policy=None``) on ``task``.

    ``policy``: a loaded policy (anything with ``predict``) or the path / shipped name of an SB3
    zip (loaded with :func:`softjet_env.rl.policies.load_policy`). ``task`` defaults to the
    policy's training task from its run information; without a policy it is required.
    ``progress``: a progress bar on stderr over the episode (all vehicles run in one batch).
    """
    t_start = time.perf_counter()
    if not isinstance(episodes, (int, np.integer)) or int(episodes) < 1:
        raise ParameterError("episodes", f"must be an integer >= 1, got {episodes!r}")
    for key, g in (("grid", grid), ("two_speed_grid", two_speed_grid_points)):
        if not isinstance(g, (int, np.integer)) or int(g) < 2:
            raise ParameterError(key, f"a baseline grid needs at least 2 points per axis, got {g!r}")
    if policy is not None and not hasattr(policy, "predict"):
        from .policies import load_policy, policy_env_id, policy_env_kwargs, resolve_policy

        policy_path = resolve_policy(policy)
        if policy_env_id(policy_path) == "SoftJet3D-v0":
            # no crank schedules to compare a 3-D policy with: say so, not "unknown task"
            raise ParameterError("policy", f"{policy_path} was trained on SoftJet3D-v0; this evaluation compares "
                                 "SoftJet-v0 policies with crank schedules (for SoftJet3D-v0 policies use "
                                 "softjet_env.rl.returns.episode_returns against the heading controller, "
                                 "docs/TRAINING.md)")
        trained_kwargs = policy_env_kwargs(policy_path)
        policy = load_policy(policy_path)
    elif policy_path is not None:
        from .policies import policy_env_kwargs

        trained_kwargs = policy_env_kwargs(policy_path)
    else:
        trained_kwargs = None
    trained_task = policy_task(trained_kwargs) if trained_kwargs is not None else None
    if task is None:
        task = trained_task
        if task is None:
            raise ParameterError("task", "cannot tell the policy's task (no run information beside or inside it):"
                                 " give it (--task cruise or --task track)" if policy is not None
                                 else "give a task when evaluating the baselines without a policy")
    elif trained_task is not None and trained_task != task:
        raise ParameterError("task", f"the policy was trained on task {trained_task!r}, not {task!r}")
    if task not in TASK_METRICS:
        raise ParameterError("task", f"no evaluation metrics for task {task!r}; evaluable: {', '.join(TASK_METRICS)}")
    kw = {**(env_kwargs or {}), "task": task, "prototype": prototype}
    spec = episode_spec(kw)
    lo, hi = spec.crank_speed_range
    speeds = constant_speeds(grid, (lo, hi))
    axis, wt, ws = two_speed_grid(two_speed_grid_points, (lo, hi))
    const, two, pol = run_all(speeds, wt, ws, policy, int(episodes), seed=seed, env_kwargs=kw,
                              progress="evaluate" if progress else None)

    report: dict[str, Any] = {
        "task": task, "prototype": str(prototype), "policy": str(policy_path) if policy_path else None,
        "episodes": int(episodes), "seed": int(seed), "episode_seconds": spec.episode_seconds,
        "control_dt": spec.control_dt, "crank_speed_range_rad_s": [lo, hi],
        "motor_time_constant_s": spec.motor_time_constant, "env_kwargs": dict(env_kwargs or {}),
        "constant_grid": {"n": int(grid), "speeds_rad_s": speeds.tolist()},
        "two_speed_grid": {"n": int(two_speed_grid_points), "speeds_rad_s": axis.tolist()},
    }
    targets = None
    if spec.has_target:
        targets = pol["target"] if pol is not None else rollout(
            lambda o, i: -np.ones(int(episodes)), int(episodes), record=False, seed=seed,
            env_kwargs=kw)["target"]
    extra = {"env_kwargs": kw} if task == "efficient_cruise" else {}
    marks = TASK_METRICS[task](report, const, two, pol, (speeds, axis, wt, ws), spec.episode_seconds,
                               targets, **extra)
    report["evaluation_seconds"] = time.perf_counter() - t_start
    return Evaluation(report, {"const": const, "two": two, "policy": pol, **marks})


def policy_task(env_kwargs: dict[str, Any]) -> str:
    """The task a policy was trained on: its env kwargs' task, or the environment's default."""
    return episode_spec({k: v for k, v in env_kwargs.items() if k == "task"}).task


def _cruise_lines(report: dict[str, Any]) -> list[str]:
    c, t2, p = report["constant"], report["two_speed"], report.get("policy_result")
    lines = [f"  best constant   {c['best_speed_rad_s']:6.2f} rad/s          {c['best_distance_m']:.3f} m",
             f"  best two-speed  {t2['best_taut_speed_rad_s']:6.2f} / {t2['best_slack_speed_rad_s']:5.2f} rad/s"
             f"  {t2['best_distance_m']:.3f} m"]
    if p:
        lines.append(f"  policy                                {p['mean_distance_m']:.3f} m"
                     f"  ({p['ratio_to_best_constant']:.3f}x constant, {p['ratio_to_best_two_speed']:.3f}x two-speed)")
    return lines


def _track_lines(report: dict[str, Any]) -> list[str]:
    c, t2, p = report["constant"], report["two_speed"], report.get("policy_result")
    lines = [f"  mean target {report['mean_target_m_s']:.4f} m/s; cycle-averaged RMS speed error:",
             f"  constant (oracle)   {c['rms_speed_error_m_s']:.4f} m/s  ({100 * c['relative_rms_error']:.1f} %)",
             f"  two-speed (oracle)  {t2['rms_speed_error_m_s']:.4f} m/s  ({100 * t2['relative_rms_error']:.1f} %)"]
    if p:
        lines.append(f"  policy              {p['rms_speed_error_m_s']:.4f} m/s  ({100 * p['relative_rms_error']:.1f} %)"
                     f"; control-step mean speed: {100 * p['step_relative_rms_error']:.1f} %")
    return lines


def _efficient_lines(report: dict[str, Any]) -> list[str]:
    c, t2, p = report["constant"], report["two_speed"], report.get("policy_result")

    def row(m):
        return (f"{m['distance_m']:.3f} m, {m['jet_energy_J']:.3f} J, cost of transport "
                f"{m['cost_of_transport_J_per_kg_m']:.3f} J/(kg m), {m['distance_per_joule_m_per_J']:.2f} m/J")

    lines = [f"  best constant   {c['best_speed_rad_s']:6.2f} rad/s  return {c['best_return']:.2f}: {row(c['best'])}",
             f"  best two-speed  {t2['best_taut_speed_rad_s']:6.2f} / {t2['best_slack_speed_rad_s']:5.2f} rad/s"
             f"  return {t2['best_return']:.2f}: {row(t2['best'])}"]
    if p:
        lines.append(f"  policy          return {p['mean_return']:.2f}: "
                     + row({k[5:]: v for k, v in p.items() if k.startswith("mean_")}))
    return lines


_TASK_LINES = {"cruise": _cruise_lines, "track": _track_lines, "efficient_cruise": _efficient_lines}


def report_lines(report: dict[str, Any]) -> list[str]:
    """A short human-readable summary of a report."""
    head = (f"task {report['task']}, {report['prototype']}, {report['episodes']} episode(s) of "
            f"{report['episode_seconds']:.0f} s")
    return [head] + _TASK_LINES[report["task"]](report)
