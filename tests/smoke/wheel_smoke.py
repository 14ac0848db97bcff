"""Smoke test of an installed softjet_env wheel, used as a user would (run by ``make smoke``).

Run it with the virtual environment's python from a folder outside the checkout (the Makefile copies
it into a temporary folder), so that only the installed package can be imported. Each check prints
one line; any failure raises, so the script exits non-zero and CI fails. Named so that pytest does
not collect it: it needs the installed wheel, not the checkout.

Checks (issue 9): gym.make of both tasks for the three prototypes, 20 steps each; ``softjet info
prototype3 --json``; ``softjet reproduce --quick``; one episode of the shipped policy ``ppo_cruise``
found by name, and the same episode with torch made unimportable (the exported ``.npz``).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import softjet_env
from softjet_env import resources

PACKAGE = Path(softjet_env.__file__).resolve().parent
SOFTJET = Path(sys.executable).parent / "softjet"  # the console script the wheel installs
# The best constant crank speed swims Prototype-3 about 5.2 m in the 25 s cruise episode and the
# shipped PPO policy 6.6 m (README, docs/TRAINING.md); a policy loaded without its VecNormalize
# statistics, or a wrong file, does not beat the constant speed.
POLICY_MIN_DISTANCE_M = 5.5
START = time.perf_counter()


def check(name: str, ok: bool, detail: str = "") -> None:
    # the time since the start on every line: CI's log then shows where the smoke test's time goes
    print(f"{time.perf_counter() - START:6.1f} s  {'ok' if ok else 'FAIL'}  {name}{': ' + detail if detail else ''}",
          flush=True)
    if not ok:
        raise SystemExit(f"wheel smoke test failed: {name} {detail}")


STARTED: list[subprocess.Popen] = []


def start(*args: str, code: str | None = None) -> subprocess.Popen:
    """Start ``softjet ARGS`` (or ``python -c CODE``) in the background; :func:`finish` collects it.

    The long commands run side by side, on both cores, while the in-process checks go on. Their
    output goes to unnamed temporary files (a full pipe would stall them until collected).
    """
    cmd = [sys.executable, "-c", code] if code is not None else [str(SOFTJET), *args]
    out, err = tempfile.TemporaryFile("w+"), tempfile.TemporaryFile("w+")
    proc = subprocess.Popen(cmd, stdout=out, stderr=err, text=True)
    proc.output_files = (out, err)  # (Popen's own .stdout is None for a file)
    STARTED.append(proc)
    return proc


def finish(proc: subprocess.Popen, name: str, *, must_succeed: bool = True) -> subprocess.CompletedProcess:
    try:
        proc.wait(timeout=600)
    except subprocess.TimeoutExpired:
        proc.kill()
        check(name, False, "timed out after 600 s")
    out, err = (read_back(f) for f in proc.output_files)
    if must_succeed and proc.returncode != 0:
        sys.stderr.write(out + err)
        check(name, False, f"exit code {proc.returncode}")
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def read_back(f) -> str:
    f.seek(0)
    text = f.read()
    f.close()
    return text


def run(*args: str) -> str:
    return finish(start(*args), f"softjet {' '.join(args)}").stdout


def main() -> int:
    t0 = time.perf_counter()
    checkout = os.environ.get("SOFTJET_CHECKOUT")
    cwd = Path.cwd().resolve()
    check("package imported from the installed wheel", "site-packages" in PACKAGE.parts, str(PACKAGE))
    if checkout:
        root = Path(checkout).resolve()
        # the venv may live inside the checkout (.venv): compare with the checkout's own package
        check("package is not the checkout's", PACKAGE != root / "softjet_env", f"{PACKAGE} vs {root}")
        check("running outside the checkout", root != cwd and root not in cwd.parents, str(cwd))
    for kind in ("prototype", "policy", "config"):
        d = resources.resource_dir(kind)
        check(f"shipped {kind} files inside the package", d is not None and PACKAGE in d.parents, str(d))

    # The three long commands start now and are checked below, in the order of the checks.
    tmp = tempfile.TemporaryDirectory()
    reproduce_out = Path(tmp.name) / "reproduce"
    reproduce = start("reproduce", "--quick", "--no-progress", "--out", str(reproduce_out))
    # One episode through the command line, the policy given by name (small baseline grids).
    evaluate_args = ("evaluate", "--policy", "ppo_cruise", "--episodes", "1", "--json", "--grid", "3",
                     "--two-speed-grid", "2")
    evaluate = start(*evaluate_args)
    # The same episode with torch made unimportable: the exported ppo_cruise.npz runs it (issue 16).
    code = ("import sys; sys.modules['torch'] = None; sys.modules['stable_baselines3'] = None\n"
            "from softjet_env.cli import main\n"
            f"sys.exit(main({list(evaluate_args)!r}))")
    evaluate_numpy = start(code=code)

    for prototype in ("prototype1", "prototype2", "prototype3"):
        for task in ("cruise", "track"):
            env = gym.make("SoftJet-v0", prototype=prototype, task=task)
            obs, info = env.reset(seed=0)
            env.action_space.seed(0)
            for _ in range(20):
                obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
                if terminated or truncated:
                    break
            env.close()
            finite = bool(np.all(np.isfinite(obs))) and math.isfinite(reward)
            check(f"gym.make SoftJet-v0 {prototype} {task}, 20 steps",
                  finite and not terminated and info["time"] > 0.0,
                  f"t = {info['time']:.2f} s, x = {info['x_position'] * 1e3:.1f} mm")
    for task in ("cruise", "waypoint", "heading"):
        env = gym.make("SoftJet3D-v0", prototype="prototype1", task=task)
        obs, info = env.reset(seed=0)
        env.action_space.seed(0)
        for _ in range(20):
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        env.close()
        check(f"gym.make SoftJet3D-v0 prototype1 {task}, 20 steps",
              bool(np.all(np.isfinite(obs))) and math.isfinite(reward) and not info.get("unstable", False),
              f"obs {obs.shape}")

    info = json.loads(run("info", "prototype3", "--json"))
    source = Path(info["source"]).resolve()
    check("softjet info prototype3 --json", info["name"] == "prototype3" and PACKAGE in source.parents,
          f"source {source}")

    with tmp:
        out = reproduce_out
        finish(reproduce, "softjet reproduce --quick")
        report = json.loads((out / "report.json").read_text())
        pngs = sorted(p.name for p in out.glob("*.png"))
        check("softjet reproduce --quick: report.json and figures",
              report.get("quick") is True and len(pngs) >= 7 and all((out / p).stat().st_size > 0 for p in pngs),
              f"{len(pngs)} PNGs")

    from softjet_env.rl.policies import load_policy

    path = resources.resolve("policy", "ppo_cruise")
    check("policy ppo_cruise resolved by name inside the package", PACKAGE in path.resolve().parents, str(path))
    policy = load_policy(path)
    check("ppo_cruise loaded with its VecNormalize statistics", hasattr(policy, "normalize"),
          type(policy).__name__)
    report = json.loads(finish(evaluate, "softjet " + " ".join(evaluate_args)).stdout)
    distance = float(report["policy_result"]["distances_m"][0])
    check("softjet evaluate --policy ppo_cruise: one episode on prototype3",
          distance > POLICY_MIN_DISTANCE_M and PACKAGE in Path(report["policy"]).resolve().parents,
          f"{distance:.2f} m in {report['episode_seconds']:.0f} s (> {POLICY_MIN_DISTANCE_M} m expected)")
    proc = finish(evaluate_numpy, "softjet evaluate without torch", must_succeed=False)
    ok = proc.returncode == 0
    d_np = float(json.loads(proc.stdout)["policy_result"]["distances_m"][0]) if ok else float("nan")
    check("softjet evaluate --policy ppo_cruise without torch (numpy policy)", ok and abs(d_np - distance) < 1e-4,
          f"{d_np:.4f} m vs {distance:.4f} m" if ok else proc.stderr[-300:])

    print(f"wheel smoke test passed in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    finally:  # a failed check leaves no command running behind it
        for p in STARTED:
            if p.poll() is None:
                p.kill()
