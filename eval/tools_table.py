"""The commands x environments table (issue 25, item 4): every tool on SoftJet-v0 and SoftJet3D-v0.

Runs each row's ``softjet`` command line in a fresh interpreter (``python -m softjet_env.cli``),
in order (train before curves and export, optimize before the evaluation of its law), and records
its exit code and wall time. The rows cover ``train``, ``export``, ``curves``, ``evaluate``,
``record`` and ``optimize`` on both environments, and ``evaluate``, ``record`` and ``export`` of
every shipped policy and law by name. Budgets are small (short episodes, few steps) except where
a row says otherwise: the point is that every combination runs, not what it scores. Everything is
written under ``--out`` (the runs, videos and results the commands make, and ``tools_table.json``,
``tools_table.md``, ``tools_table.png``), atomically; a row that fails is reported, not fatal.

    PYTHONPATH=. python eval/tools_table.py --out /tmp/tools_table
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

from softjet_env.atomic_files import atomic_savefig, atomic_write, atomic_write_json, check_output_dir
from softjet_env.resources import available
from softjet_env.rl.policies import policy_env_id, residual_spec_for, resolve_policy, shipped_laws

ENVS = ("SoftJet-v0", "SoftJet3D-v0")


def rows(out: Path) -> list[tuple[str, str, list[str]]]:
    """(command, environment, argv after ``softjet``) in the order they must run."""
    o = str(out)
    short = ["--env-kwargs", "episode_seconds=5"]
    table = [
        ("train", "SoftJet-v0", ["train", "--config", "ppo_cruise", "-n", "2048", "--n-envs", "8", "--out",
                                 f"{o}/train_1d", "--no-progress-bar", "--no-tensorboard", *short]),
        ("train", "SoftJet3D-v0", ["train", "--config", "ppo_heading", "-n", "1024", "--n-envs", "4", "--out",
                                   f"{o}/train_3d", "--no-progress-bar", "--no-tensorboard", *short]),
        ("curves", "SoftJet-v0", ["curves", f"{o}/train_1d", "--out", f"{o}/curves_1d"]),
        ("curves", "SoftJet3D-v0", ["curves", f"{o}/train_3d", "--out", f"{o}/curves_3d"]),
        ("export", "SoftJet-v0", ["export", "--policy", f"{o}/train_1d/model.zip", "--out", f"{o}/export_1d/"]),
        ("export", "SoftJet3D-v0", ["export", "--policy", f"{o}/train_3d/model.zip", "--out", f"{o}/export_3d/"]),
        ("optimize", "SoftJet-v0", ["optimize", "--task", "cruise", "--popsize", "4", "--iterations", "2",
                                    "--constant-grid", "3", "--out", f"{o}/optimize_1d", "--no-progress-bar", *short]),
        ("optimize", "SoftJet3D-v0", ["optimize", "--env", "SoftJet3D-v0", "--task", "heading", "--popsize", "4",
                                      "--iterations", "2", "--constant-grid", "3", "--out", f"{o}/optimize_3d",
                                      "--no-progress-bar", *short]),
        ("evaluate", "SoftJet-v0", ["evaluate", "--policy", f"{o}/optimize_1d/optimized_crank_angle_cruise.json",
                                    "--episodes", "2", "--no-progress", *short]),
        ("evaluate", "SoftJet3D-v0", ["evaluate", "--policy", f"{o}/optimize_3d/optimized_crank_angle_heading.json",
                                      "--episodes", "2", "--no-progress", *short]),
        ("evaluate", "SoftJet-v0", ["evaluate", "--policy", f"{o}/train_1d/model.zip", "--episodes", "2",
                                    "--no-progress", "--out", f"{o}/evaluate_1d", *short]),
        ("evaluate", "SoftJet3D-v0", ["evaluate", "--policy", f"{o}/train_3d/model.zip", "--episodes", "2",
                                      "--no-progress", "--out", f"{o}/evaluate_3d", *short]),
        ("record", "SoftJet-v0", ["record", "--seconds", "2", "--width", "160", "--height", "120",
                                  "--out", f"{o}/record_1d.gif"]),
        ("record", "SoftJet3D-v0", ["record", "--env", "SoftJet3D-v0", "--seconds", "2", "--width", "160",
                                    "--height", "120", "--out", f"{o}/record_3d.gif"]),
    ]
    for name in available("policy") + shipped_laws():  # every shipped policy and law, by name
        path = resolve_policy(name)
        env = policy_env_id(path)
        table.append(("evaluate", env, ["evaluate", "--policy", name, "--episodes", "2", "--no-progress",
                                        "--out", f"{o}/evaluate_shipped"]))
        table.append(("record", env, ["record", "--policy", name, "--seconds", "2", "--width", "160", "--height",
                                      "120", "--out", f"{o}/record_{name}.gif"]))
        if path.suffix == ".zip":
            residual = residual_spec_for(path) is not None  # a residual's numpy base has no ONNX graph
            table.append(("export", env, ["export", "--policy", name, "--out", f"{o}/export_shipped/"]
                          + (["--no-onnx"] if residual else [])))
    return table


def run(out: Path) -> list[dict]:
    results = []
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    for command, env_id, argv in rows(out):
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "softjet_env.cli", *argv], capture_output=True, text=True,
                              env=env, check=False)
        wall = time.perf_counter() - t0
        last = (proc.stderr.strip().splitlines() or [""])[-1] if proc.returncode else ""
        results.append({"command": command, "env_id": env_id, "argv": "softjet " + " ".join(argv),
                        "returncode": proc.returncode, "wall_time_s": round(wall, 2), "error": last})
        print(f"{'ok ' if proc.returncode == 0 else 'FAIL'} {wall:6.1f} s  softjet {' '.join(argv)}"
              + (f"\n      {last}" if last else ""), file=sys.stderr, flush=True)
    return results


def markdown(results: list[dict]) -> str:
    lines = ["| command | environment | runs | wall time (s) | command line |", "|---|---|---|---|---|"]
    for r in results:
        lines.append(f"| {r['command']} | {r['env_id']} | {'yes' if r['returncode'] == 0 else 'NO'} |"
                     f" {r['wall_time_s']:.1f} | `{r['argv']}` |")
    return "\n".join(lines) + "\n"


def plot(results: list[dict], path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 0.25 * len(results) + 1.5), constrained_layout=True)
    labels = [f"{r['command']} {r['env_id']} {r['argv'].split('--policy ')[-1].split()[0] if '--policy' in r['argv'] else ''}"
              for r in results]
    colors = ["C0" if r["env_id"] == ENVS[0] else "C1" for r in results]
    ax.barh(range(len(results)), [r["wall_time_s"] for r in results], color=colors)
    for i, r in enumerate(results):
        if r["returncode"]:
            ax.text(r["wall_time_s"], i, " FAILED", va="center", color="r")
    ax.set_yticks(range(len(results)), labels, fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel("wall time (s), fresh interpreter each (blue: SoftJet-v0, orange: SoftJet3D-v0)")
    out = atomic_savefig(fig, path, dpi=100)
    plt.close(fig)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="folder for the commands' outputs and the table")
    args = ap.parse_args()
    out = check_output_dir(args.out, key="--out")
    results = run(out)
    atomic_write_json(out / "tools_table.json", {"rows": results})
    atomic_write(out / "tools_table.md", lambda tmp: tmp.write_text(markdown(results), encoding="utf-8"))
    plot(results, out / "tools_table.png")
    print(markdown(results))
    return 0 if all(r["returncode"] == 0 for r in results) else 1


if __name__ == "__main__":
    raise SystemExit(main())
