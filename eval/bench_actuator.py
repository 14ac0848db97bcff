"""Per-interval cost of ``Actuator.advance`` (the shell model's one implementation, compiled).

Control intervals of ``--steps`` physics steps of 1 ms on N vehicles, a new random command per
interval (so the motor is always in transit and crank events fall inside the intervals),
``--intervals`` of them per timed run, the best of ``--repeats`` runs; prints us per interval and
ns per vehicle and physics step, wall and CPU time, for the reading ``--loaded-speed``. With
``--compile-time`` it also measures the kernel's first call in a fresh interpreter with an empty
numba cache (the compile) and again with that cache filled (the cached load). With ``--env`` it
also times SoftJet-v0's ``env.step`` per physics step against a bare ``mj_step`` loop on the same
hull, in CPU time (the load of a shared machine inflates it least), in two configurations
alternated round by round: every compiled loop on; the single simulator's physics loop and the
energy sums on their Python twins (``softjet_env.compiled.set_enabled(False)``; the shell model
is compiled either way). Writes nothing unless ``--json FILE``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time

import numpy as np

import softjet_env
from softjet_env import compiled
from softjet_env.atomic_files import atomic_write_json
from softjet_env.physics.actuator import Actuator


def _run(prototype, n: int, commands: np.ndarray, steps: int, loaded_speed: str) -> tuple[float, float, int]:
    """Wall and CPU seconds per interval over ``commands`` (intervals, n), and the pulses counted."""
    act = Actuator(prototype, n, loaded_speed=loaded_speed)
    act.reset(alpha=np.linspace(0.0, 3.0, n), motor_speed=5.0)
    act.advance(commands[0], 1e-3, steps)  # warm: grids, tables, the kernel's dispatch
    advance = act.advance
    ws = list(commands) if n > 1 else [float(w[0]) for w in commands]
    c0, t0 = time.process_time(), time.perf_counter()
    for w in ws:
        advance(w, 1e-3, steps)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return wall / len(ws), cpu / len(ws), int(act.pulses.sum())


def time_sizes(sizes, prototype_name: str, intervals: int, steps: int, repeats: int, seed: int = 0,
               loaded_speed: str = "ratio"):
    """{N: (s, CPU s, pulses)} per interval, each the best of ``repeats`` runs."""
    p = softjet_env.load_prototype(prototype_name)
    out = {}
    for n in sizes:
        commands = np.random.default_rng(seed).uniform(0.0, 20.0, size=(intervals, n))
        runs = [_run(p, n, commands, steps, loaded_speed) for _ in range(repeats)]
        out[n] = (min(r[0] for r in runs), min(r[1] for r in runs), runs[-1][2])
    return out


ENV_CONFIGS = ("all compiled", "loops off")


def _env_step_cpu(config: str, control_steps: int, prototype: str) -> float:
    """SoftJet-v0 CPU seconds per physics step over random actions, in ``config``."""
    import gymnasium as gym

    previous = compiled.set_enabled(config == "all compiled")
    try:
        env = gym.make("SoftJet-v0", prototype=prototype)
        env.reset(seed=0)
        acts = np.random.default_rng(0).uniform(-1.0, 1.0, size=(control_steps, 1)).astype(np.float32)
        for a in acts[:20]:  # warm: the kernels, the grids
            env.step(a)
        return _bench_step()._time_env(env, acts, clock=time.process_time)[0]
    finally:
        compiled.set_enabled(previous)


def _bench_step():
    """eval/bench_step.py, whose env and bare-loop timers this benchmark reuses on CPU time."""
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    try:
        import bench_step
    finally:
        sys.path.pop(0)
    return bench_step


def _bare_cpu(physics_steps: int, prototype: str) -> float:
    """CPU seconds per step of eval/bench_step.py's bare mj_step loop (b)."""
    return _bench_step().time_bare_mujoco(physics_steps, prototype, clock=time.process_time)


def time_env(control_steps: int, prototype: str, rounds: int) -> dict:
    """Per configuration: SoftJet-v0 and bare-loop CPU us per physics step and their ratio, per
    round (each round runs every configuration once, with its own bare loop right after)."""
    out = {c: [] for c in ENV_CONFIGS}
    for _ in range(rounds):
        for c in ENV_CONFIGS:
            a = _env_step_cpu(c, control_steps, prototype)
            b = _bare_cpu(control_steps * 50, prototype)
            out[c].append({"softjet_cpu_us": a * 1e6, "bare_cpu_us": b * 1e6, "ratio": a / b})
    return out


_FIRST_CALL = """
import time, numpy as np
t0 = time.perf_counter()
import softjet_env
from softjet_env.physics.actuator import Actuator
a = Actuator(softjet_env.load_prototype("prototype3"), 2)
t1 = time.perf_counter()
a.advance(np.array([3.0, 9.0]), 1e-3, 50)
t2 = time.perf_counter()
print(t1 - t0, t2 - t1)
"""


def time_first_call() -> dict:
    """The kernel's first call in a fresh interpreter: with an empty numba cache (compile) and
    with the cache that run wrote (load). The cache lives in a temporary folder, removed after."""
    with tempfile.TemporaryDirectory() as cache:
        # the package this process imported, not whichever the interpreter would find first
        root = os.path.dirname(os.path.dirname(os.path.abspath(softjet_env.__file__)))
        path = os.pathsep.join([root] + [p for p in [os.environ.get("PYTHONPATH")] if p])
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, SOFTJET_COMPILED="1", PYTHONPATH=path)
        times = []
        for _ in range(2):
            r = subprocess.run([sys.executable, "-c", _FIRST_CALL], env=env, capture_output=True,
                               text=True, check=True, cwd=cache)
            times.append([float(x) for x in r.stdout.split()])
    return {"import_s": times[0][0], "first_call_compile_s": times[0][1],
            "first_call_cached_s": times[1][1], "import_cached_s": times[1][0]}


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="1,64,1024", help="numbers of vehicles, comma-separated")
    ap.add_argument("--intervals", type=int, default=200, help="control intervals per timed run")
    ap.add_argument("--steps", type=int, default=50, help="physics steps (1 ms) per interval")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--prototype", default="prototype3")
    ap.add_argument("--loaded-speed", default="ratio", choices=("ratio", "drop", "motor"))
    ap.add_argument("--compile-time", action="store_true", help="also time the first call (subprocesses)")
    ap.add_argument("--env", action="store_true", help="also time SoftJet-v0 against a bare mj_step loop")
    ap.add_argument("--env-control-steps", type=int, default=1000)
    ap.add_argument("--env-rounds", type=int, default=5)
    ap.add_argument("--json", help="also write the results to this JSON file")
    args = ap.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",")]
    # intervals scaled down for large N, so that each case takes about the same time
    table = {}
    for n in sizes:
        k = max(5, args.intervals // max(1, n // 64)) if n > 64 else args.intervals
        table[n] = (k, time_sizes([n], args.prototype, k, args.steps, args.repeats,
                                  loaded_speed=args.loaded_speed)[n])
    result = {
        "machine": platform.processor() or platform.machine(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": __import__("numba").__version__,
        "softjet_env": softjet_env.__version__,
        "prototype": args.prototype,
        "steps_per_interval": args.steps,
        "loaded_speed": args.loaded_speed,
        "compiled": compiled.JIT,
        "cases": [{"n": n, "intervals": k, "us_per_interval": t * 1e6, "cpu_us_per_interval": c * 1e6,
                   "ns_per_vehicle_step": t * 1e9 / (n * args.steps), "pulses": pulses}
                  for n, (k, (t, c, pulses)) in table.items()],
    }
    print(f"{'N':>6}{'us/interval':>14}{'CPU us/interval':>17}{'ns/vehicle-step':>17}")
    for c in result["cases"]:
        print(f"{c['n']:>6}{c['us_per_interval']:>14.1f}{c['cpu_us_per_interval']:>17.1f}"
              f"{c['ns_per_vehicle_step']:>17.1f}")
    if args.compile_time:
        result["first_call"] = time_first_call()
        f = result["first_call"]
        print(f"first call: compile {f['first_call_compile_s']:.2f} s, from the cache "
              f"{f['first_call_cached_s']:.3f} s (import {f['import_s']:.2f} / {f['import_cached_s']:.2f} s)")
    if args.env:
        env = result["env_step"] = time_env(args.env_control_steps, args.prototype, args.env_rounds)
        print("SoftJet-v0 over the bare mj_step loop, CPU time per physics step, by round:")
        for c, rounds in env.items():
            ratios = [r["ratio"] for r in rounds]
            print(f"  {c:<22}" + " ".join(f"{x:5.2f}" for x in ratios)
                  + f"   median {float(np.median(ratios)):.2f}"
                  + f"  (SoftJet-v0 best {min(r['softjet_cpu_us'] for r in rounds):.2f} us)")
    if args.json:
        atomic_write_json(args.json, result)
    return result


if __name__ == "__main__":
    json.dumps(main())
