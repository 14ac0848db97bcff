"""Per-physics-step cost of SoftJet-v0 against two baselines, measured in one process.

(a) SoftJet-v0 ``env.step`` (through ``gymnasium.make``, with its default wrappers), divided by
    its frame_skip;
(b) a bare Python loop of ``mujoco.mj_step`` with one ``qfrc_applied`` write per step, on the same
    hull model;
(c) Gymnasium's Swimmer-v5 ``env.step``, divided by its frame_skip;
(b2) the loop of (b) on the model the simulators step (softjet_env.sim.single.compile_model: the
    same hull with MuJoCo's unused collision and constraint stages skipped, bit for bit the same
    trajectory), so that (a)/(b2) compares like with like while (a)/(b) stays comparable with
    earlier versions.

Targets: (a) <= 1.3 x (b) (issue 14; issue 3 asked 1.5) and (a) < (c), per physics step. Prints the table and ratios
and writes JSON (``--json FILE``). Timings are the best of ``--repeats`` runs. SoftJet-v0 runs its
compiled physics loop where numba is installed (softjet_env.compiled); ``--no-compiled`` switches
it off (the Python loop); the table says which ran.
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import gymnasium as gym
import mujoco
import numpy as np

import softjet_env
from softjet_env import compiled
from softjet_env.atomic_files import atomic_write_json
from softjet_env.sim.single import hull_only_model, skip_unused_stages


def _time_env(env, actions, clock=time.perf_counter) -> tuple[float, int]:
    """Seconds per physics step of ``env.step`` over ``actions`` by ``clock`` (wall time;
    eval/bench_actuator.py passes time.process_time), and the env's frame_skip. Closes ``env``."""
    frame_skip = env.unwrapped.frame_skip
    t0 = clock()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    dt = clock() - t0
    env.close()
    return dt / (len(actions) * frame_skip), frame_skip


def physics_loop(prototype: str) -> str:
    """The loop SoftJet-v0's simulator steps with now: "compiled" or "python"."""
    env = gym.make("SoftJet-v0", prototype=prototype)
    try:
        return env.unwrapped.core.simulator.physics_loop
    finally:
        env.close()


def time_softjet(control_steps: int, prototype: str, actions: str = "random") -> tuple[float, int]:
    """SoftJet-v0 per physics step; ``actions`` "random" (a new command every step, the worst
    case: the motor is always in transit) or "constant" (the paper's runs, 7.65 rad/s)."""
    env = gym.make("SoftJet-v0", prototype=prototype)
    env.reset(seed=0)
    if actions == "constant":
        a = 2.0 * 7.65 / env.unwrapped.crank_speed_range[1] - 1.0
        acts = np.full((control_steps, 1), a, dtype=np.float32)
    else:
        acts = np.random.default_rng(0).uniform(-1, 1, size=(control_steps, 1)).astype(np.float32)
    return _time_env(env, acts)


def time_bare_mujoco(physics_steps: int, prototype: str, pruned: bool = False, clock=time.perf_counter) -> float:
    """Seconds per step of a bare mj_step loop with one qfrc_applied write ((b); (b2) ``pruned``),
    by ``clock`` (wall time; eval/bench_actuator.py passes time.process_time)."""
    model, data = hull_only_model(softjet_env.load_prototype(prototype))
    if pruned:
        skip_unused_stages(model)
    qf = data.qfrc_applied
    forces = np.random.default_rng(0).uniform(-0.2, 0.3, size=physics_steps).tolist()
    step = mujoco.mj_step
    t0 = clock()
    for f in forces:
        qf[0] = f
        step(model, data)
    return (clock() - t0) / physics_steps


def time_swimmer(control_steps: int) -> tuple[float, int]:
    env = gym.make("Swimmer-v5")
    env.reset(seed=0)
    env.action_space.seed(0)
    return _time_env(env, [env.action_space.sample() for _ in range(control_steps)])


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--control-steps", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--prototype", default="prototype3")
    ap.add_argument("--json", help="also write the results to this JSON file")
    ap.add_argument("--no-compiled", action="store_true",
                    help="SoftJet-v0 with the compiled physics loop switched off (the Python loop)")
    args = ap.parse_args(argv)
    previous = compiled.enabled()
    if args.no_compiled:
        compiled.set_enabled(False)
    try:
        return _run(args)
    finally:
        compiled.set_enabled(previous)


def _run(args) -> dict:
    loop = physics_loop(args.prototype)

    a_runs, a2_runs, b_runs, b2_runs, c_runs = [], [], [], [], []
    frame_skip = swim_skip = 0
    for _ in range(args.repeats):  # interleaved, so drifts in machine load hit all cases alike
        a, frame_skip = time_softjet(args.control_steps, args.prototype, "random")
        a2, _ = time_softjet(args.control_steps, args.prototype, "constant")
        b = time_bare_mujoco(args.control_steps * frame_skip, args.prototype)
        b2_runs.append(time_bare_mujoco(args.control_steps * frame_skip, args.prototype, pruned=True))
        c, swim_skip = time_swimmer(args.control_steps)
        a_runs.append(a)
        a2_runs.append(a2)
        b_runs.append(b)
        c_runs.append(c)
    a, a2, b, b2, c = min(a_runs), min(a2_runs), min(b_runs), min(b2_runs), min(c_runs)
    result = {
        "machine": platform.processor() or platform.machine(),
        "python": platform.python_version(),
        "mujoco": mujoco.__version__,
        "softjet_env": softjet_env.__version__,
        "prototype": args.prototype,
        "physics_loop": loop,
        "softjet_us_per_physics_step": a * 1e6,
        "softjet_constant_action_us_per_physics_step": a2 * 1e6,
        "ratio_softjet_constant_action_to_bare": a2 / b,
        "bare_mj_step_us_per_physics_step": b * 1e6,
        "bare_mj_step_pruned_us_per_physics_step": b2 * 1e6,
        "ratio_softjet_to_bare_pruned": a / b2,
        "swimmer_v5_us_per_physics_step": c * 1e6,
        "softjet_frame_skip": frame_skip,
        "swimmer_frame_skip": swim_skip,
        "ratio_softjet_to_bare": a / b,
        "ratio_softjet_to_swimmer": a / c,
        "target_ratio_to_bare_max": 1.3,
        "meets_bare_target": a / b <= 1.3,
        "meets_swimmer_target": a < c,
    }
    print(f"SoftJet-v0 physics loop: {loop}")
    print(f"{'case':<36}{'us / physics step':>18}")
    print(f"{'(a) SoftJet-v0 env.step, random':<36}{a * 1e6:>18.3f}")
    print(f"{'    SoftJet-v0 env.step, constant':<36}{a2 * 1e6:>18.3f}")
    print(f"{'(b) bare mj_step + qfrc_applied':<36}{b * 1e6:>18.3f}")
    print(f"{'(b2) the same on the pruned model':<36}{b2 * 1e6:>18.3f}")
    print(f"{'(c) Swimmer-v5 env.step':<36}{c * 1e6:>18.3f}")
    print(f"ratio (a)/(b) = {a / b:.3f}  (target <= 1.3); constant actions: {a2 / b:.3f}")
    print(f"ratio (a)/(b2) = {a / b2:.3f}; constant actions: {a2 / b2:.3f}")
    print(f"ratio (a)/(c) = {a / c:.3f}  (target < 1)")
    if args.json:
        atomic_write_json(args.json, result)
    return result


if __name__ == "__main__":
    json.dumps(main())
