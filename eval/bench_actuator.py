"""Per-interval cost of ``Actuator.advance``: the numpy path against the compiled kernel.

Both paths run in this one process (``softjet_env.compiled.set_enabled``) on the same vehicles,
from the same state, with the same random commands (a new command per control interval, so the
motor is always in transit and crank events fall inside the intervals): control intervals of
``--steps`` physics steps of 1 ms, ``--intervals`` of them per timed run, the best of
``--repeats`` runs, the two paths interleaved so that drifts in the machine's load hit both
alike. Prints the table and the numpy / kernel ratio per N; with ``--compile-time`` it also
measures the kernel's first call in a fresh interpreter with an empty numba cache (the compile)
and again with that cache filled (the cached load). With ``--env`` it also times SoftJet-v0's
``env.step`` per physics step against a bare ``mj_step`` loop on the same hull, in CPU time (the
load of a shared machine inflates it least), in three configurations alternated round by round:
every compiled kernel on; the shell model on numpy (``Actuator.use_kernel = False``), the other
kernels on; everything off. Writes nothing unless ``--json FILE``. Needs numba
(``pip install "softjet-env[fast]"``).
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


def _run(prototype, n: int, commands: np.ndarray, steps: int, on: bool) -> tuple[float, float, int]:
    """Wall and CPU seconds per interval over ``commands`` (intervals, n), and the pulses counted."""
    previous = compiled.set_enabled(on)
    try:
        act = Actuator(prototype, n)
        act.reset(alpha=np.linspace(0.0, 3.0, n), motor_speed=5.0)
        act.advance(commands[0], 1e-3, steps)  # warm: grids, tables, the kernel's dispatch
        advance = act.advance
        ws = list(commands) if n > 1 else [float(w[0]) for w in commands]
        c0, t0 = time.process_time(), time.perf_counter()
        for w in ws:
            advance(w, 1e-3, steps)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        return wall / len(ws), cpu / len(ws), int(act.pulses.sum())
    finally:
        compiled.set_enabled(previous)


def time_sizes(sizes, prototype_name: str, intervals: int, steps: int, repeats: int, seed: int = 0):
    """{N: (numpy s, kernel s, numpy CPU s, kernel CPU s, pulses)} per interval, each the best of
    ``repeats`` interleaved runs."""
    p = softjet_env.load_prototype(prototype_name)
    out = {}
    for n in sizes:
        commands = np.random.default_rng(seed).uniform(0.0, 20.0, size=(intervals, n))
        runs = {False: [], True: []}
        cpus = {False: [], True: []}
        pulses = {}
        for _ in range(repeats):
            for on in (False, True):
                t, c, pulses[on] = _run(p, n, commands, steps, on)
                runs[on].append(t)
                cpus[on].append(c)
        if pulses[False] != pulses[True]:
            raise RuntimeError(f"N = {n}: the two paths counted {pulses[False]} and {pulses[True]} pulses")
        out[n] = (min(runs[False]), min(runs[True]), min(cpus[False]), min(cpus[True]), pulses[True])
    return out


ENV_CONFIGS = ("all compiled", "shell model on numpy", "all off")


def _env_step_cpu(config: str, control_steps: int, prototype: str) -> float:
    """SoftJet-v0 CPU seconds per physics step over random actions, in ``config``."""
    import gymnasium as gym

    previous = compiled.set_enabled(config != "all off")
    try:
        env = gym.make("SoftJet-v0", prototype=prototype)
        env.reset(seed=0)
        env.unwrapped.core.physics.actuator.use_kernel = config != "shell model on numpy"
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
    ap.add_argument("--compile-time", action="store_true", help="also time the first call (subprocesses)")
    ap.add_argument("--env", action="store_true", help="also time SoftJet-v0 against a bare mj_step loop")
    ap.add_argument("--env-control-steps", type=int, default=1000)
    ap.add_argument("--env-rounds", type=int, default=5)
    ap.add_argument("--json", help="also write the results to this JSON file")
    args = ap.parse_args(argv)
    if not compiled.available():
        ap.error('needs numba: pip install "softjet-env[fast]"')
    sizes = [int(s) for s in args.sizes.split(",")]
    # intervals scaled down for large N, so that each case takes about the same time
    table = {}
    for n in sizes:
        k = max(5, args.intervals // max(1, n // 64)) if n > 64 else args.intervals
        table[n] = (k, time_sizes([n], args.prototype, k, args.steps, args.repeats)[n])
    result = {
        "machine": platform.processor() or platform.machine(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": __import__("numba").__version__,
        "softjet_env": softjet_env.__version__,
        "prototype": args.prototype,
        "steps_per_interval": args.steps,
        "cases": [{"n": n, "intervals": k, "numpy_us_per_interval": a * 1e6,
                   "kernel_us_per_interval": b * 1e6, "ratio_numpy_to_kernel": a / b,
                   "numpy_cpu_us_per_interval": ca * 1e6, "kernel_cpu_us_per_interval": cb * 1e6,
                   "ratio_numpy_to_kernel_cpu": ca / cb, "pulses": pulses}
                  for n, (k, (a, b, ca, cb, pulses)) in table.items()],
    }
    print(f"{'N':>6}{'numpy us/interval':>19}{'kernel us/interval':>20}{'numpy/kernel':>14}"
          f"{'(CPU time)':>12}")
    for c in result["cases"]:
        print(f"{c['n']:>6}{c['numpy_us_per_interval']:>19.1f}{c['kernel_us_per_interval']:>20.1f}"
              f"{c['ratio_numpy_to_kernel']:>14.2f}{c['ratio_numpy_to_kernel_cpu']:>12.2f}")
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
