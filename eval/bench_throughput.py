"""Physics steps per second for N vehicles, four ways, measured in one process (issue 4).

(a) the batched simulator on the ``"batch"`` backend (``EnvCore.step``: shell model +
    mujoco.batch + observations and rewards), random actions;
(a2) the same core on the ``"mujoco"`` backend, the vector envs' default (softjet_env.sim.many.DataSimulator:
    N MjData of one model, the compiled loop calling C ``mj_step``, no per-substep batch call), the same
    actions; target (issue 24): (a2) >= 0.9 of (b) at N = 64 and 1024;
(b) raw ``mujoco.batch`` stepping the same hull with a constant ``qfrc_applied`` and no Python model,
    ``frame_skip`` substeps per call: the ceiling of this machine;
(c) N SoftJet-v0 environments stepped in a Python loop;
(b2) the same raw stepping on the model the simulators step (softjet_env.sim.single.compile_model:
    MuJoCo's unused collision and constraint stages skipped, bit for bit the same trajectory);
    (a)/(b2) compares like with like, (a)/(b) stays comparable with earlier versions;
(b1) raw stepping of the pruned model as the simulator must step it: ONE substep per call, with
    the per-vehicle ``dof_M0`` (expanded) and ``qfrc_applied`` written before each (the water
    mass changes at every physics step, docs/SCALING.md "Speed"), no shell model: the ceiling of
    any backend on ``mujoco.batch``; (a)/(b1) is what the shell model and the environment cost;
(d) stable-baselines3's SubprocVecEnv of SoftJet-v0 with 2 worker processes (one environment per
    worker, as SubprocVecEnv runs them), whose throughput does not depend on N.

Targets (issue 14): (a) >= 85% of (b) at N = 1024 and >= 60% at N = 64 (the 20 x (d) target of
issue 4 is withdrawn: on 2 cores even raw mujoco.batch is only about 8 x it). Prints the table and the ratios;
writes JSON only with ``--json FILE`` (the tracked eval/results/throughput.json is regenerated on
purpose with ``--json eval/results/throughput.json``).
"""

from __future__ import annotations

import argparse
import functools
import os
import platform
import time

import gymnasium as gym
import mujoco
import numpy as np
from mujoco.batch import Batch

import softjet_env
from softjet_env.atomic_files import atomic_write_json
from softjet_env.envs.vector_env import batched_core
from softjet_env.sim.single import hull_only_model, skip_unused_stages


def _budget(n: int, physics_steps: int) -> int:
    """Control steps so that a case runs about physics_steps vehicle-steps (at least 2)."""
    return max(2, physics_steps // (50 * n))


def bench_batched(n: int, budget: int, prototype: str, backend: str | None = None,
                  nthread: int | None = None) -> float:
    core = batched_core(n, prototype=prototype, backend=backend, nthread=nthread)  # None: the default
    core.seed(0)
    core.reset()
    steps = _budget(n, budget)
    acts = np.random.default_rng(0).uniform(-1, 1, size=(steps, n, 1))
    core.step(acts[0])  # warm-up
    t0 = time.perf_counter()
    for a in acts:
        _, _, term, trunc = core.step(a)
        if trunc.any():
            core.reset(np.nonzero(trunc)[0])
    return steps * core.frame_skip * n / (time.perf_counter() - t0)


def bench_raw_batch(n: int, budget: int, prototype: str, frame_skip: int = 50, pruned: bool = False,
                    nthread: int | None = None) -> float:
    model, _ = hull_only_model(softjet_env.load_prototype(prototype))
    if pruned:
        skip_unused_stages(model)
    b = Batch(model, n, nthread=nthread or os.cpu_count() or 1)
    b.bind("qfrc_applied")[:, 0] = 0.05
    steps = _budget(n, budget)
    b.step(nstep=frame_skip)
    t0 = time.perf_counter()
    for _ in range(steps):
        b.step(nstep=frame_skip)
    return steps * frame_skip * n / (time.perf_counter() - t0)


def bench_raw_one_substep(n: int, budget: int, prototype: str, frame_skip: int = 50,
                          nthread: int | None = None) -> float:
    """(b1): the pruned model, one substep per ``Batch.step`` call with ``dof_M0`` and
    ``qfrc_applied`` written for all N before each, as BatchSimulator steps; physics steps/s."""
    model, _ = hull_only_model(softjet_env.load_prototype(prototype))
    skip_unused_stages(model)
    b = Batch(model, n, nthread=nthread or os.cpu_count() or 1)
    qf, m0 = b.bind("qfrc_applied")[:, 0], b.expand("dof_M0")[:, 0]
    mass = np.full(n, float(model.dof_M0[0]))
    steps = _budget(n, budget)
    b.step()
    t0 = time.perf_counter()
    for _ in range(steps * frame_skip):
        m0[:] = mass
        qf[:] = 0.05
        b.step()
    return steps * frame_skip * n / (time.perf_counter() - t0)


def bench_python_loop(n: int, budget: int, prototype: str) -> float:
    envs = [gym.make("SoftJet-v0", prototype=prototype) for _ in range(n)]
    for i, e in enumerate(envs):
        e.reset(seed=i)
    steps = _budget(n, budget)
    acts = np.random.default_rng(0).uniform(-1, 1, size=(steps, n, 1)).astype(np.float32)
    t0 = time.perf_counter()
    for a in acts:
        for e, ai in zip(envs, a, strict=False):
            e.step(ai)
    return steps * 50 * n / (time.perf_counter() - t0)


def bench_subproc(budget: int, prototype: str) -> float:
    from stable_baselines3.common.vec_env import SubprocVecEnv

    factory = functools.partial(gym.make, "softjet_env:SoftJet-v0", prototype=prototype)
    venv = SubprocVecEnv([factory, factory])
    venv.seed(0)
    venv.reset()
    steps = _budget(2, budget)
    acts = np.random.default_rng(0).uniform(-1, 1, size=(steps, 2, 1)).astype(np.float32)
    venv.step(acts[0])
    t0 = time.perf_counter()
    for a in acts:
        venv.step(a)
    rate = steps * 50 * 2 / (time.perf_counter() - t0)
    venv.close()
    return rate


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="1,64,256,1024")
    ap.add_argument("--budget", type=int, default=1_000_000, help="vehicle physics steps per case")
    ap.add_argument("--loop-budget", type=int, default=300_000, help="for the slow cases (c), (d)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--prototype", default="prototype3")
    ap.add_argument("--nthread", type=int, default=None,
                    help="threads of (a), (a2), (b), (b2) (default: every core)")
    ap.add_argument("--fast", action="store_true", help="only (a), (a2), (b), (b2): skip the slow (c) and (d)")
    ap.add_argument("--json", "--out", dest="json", metavar="FILE",
                    help="also write the results to this JSON file (default: print only)")
    args = ap.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",")]

    nan = float("nan")
    d_rate = nan if args.fast else max(bench_subproc(args.loop_budget, args.prototype) for _ in range(args.repeats))
    rows = []
    nt = args.nthread
    for n in sizes:
        a = a2 = b = b1 = b2 = c = 0.0
        for _ in range(args.repeats):  # interleaved repeats, best of each
            a = max(a, bench_batched(n, args.budget, args.prototype, backend="batch", nthread=nt))
            a2 = max(a2, bench_batched(n, args.budget, args.prototype, backend="mujoco", nthread=nt))
            b = max(b, bench_raw_batch(n, args.budget, args.prototype, nthread=nt))
            b2 = max(b2, bench_raw_batch(n, args.budget, args.prototype, pruned=True, nthread=nt))
            b1 = max(b1, bench_raw_one_substep(n, args.budget, args.prototype, nthread=nt))
            if not args.fast:
                c = max(c, bench_python_loop(n, min(args.loop_budget, 50 * n * 40), args.prototype))
        c = c or nan
        rows.append({"N": n, "nthread": nt or os.cpu_count(), "batched": a, "mujoco_backend": a2, "raw_batch": b,
                     "raw_batch_pruned": b2, "raw_batch_one_substep": b1, "python_loop": c,
                     "batched_over_one_substep": a / b1, "one_substep_over_raw": b1 / b,
                     "subproc_2_workers": d_rate, "batched_over_raw": a / b, "batched_over_raw_pruned": a / b2,
                     "mujoco_backend_over_raw": a2 / b, "mujoco_backend_over_raw_pruned": a2 / b2,
                     "batched_over_subproc": a / d_rate, "batched_over_python_loop": a / c})
    print(f"{'N':>6} {'(a) batch':>11} {'(a2) mujoco':>11} {'(b) raw':>11} {'(b2) pruned':>11} {'(b1) 1/call':>11}"
          f" {'(c) py loop':>11} {'(d) subproc':>11} {'a/b':>6} {'a/b2':>6} {'b1/b':>6} {'a/b1':>6} {'a2/b':>6}"
          f" {'a2/b2':>6} {'a/d':>6} {'a/c':>6}   physics steps/s, {nt or os.cpu_count()} thread(s)")
    for r in rows:
        print(f"{r['N']:>6} {r['batched']:>11.4g} {r['mujoco_backend']:>11.4g} {r['raw_batch']:>11.4g}"
              f" {r['raw_batch_pruned']:>11.4g} {r['raw_batch_one_substep']:>11.4g} {r['python_loop']:>11.4g}"
              f" {r['subproc_2_workers']:>11.4g} {r['batched_over_raw']:>6.3f} {r['batched_over_raw_pruned']:>6.3f}"
              f" {r['one_substep_over_raw']:>6.3f} {r['batched_over_one_substep']:>6.3f}"
              f" {r['mujoco_backend_over_raw']:>6.3f} {r['mujoco_backend_over_raw_pruned']:>6.3f}"
              f" {r['batched_over_subproc']:>6.1f} {r['batched_over_python_loop']:>6.1f}")
    for r in rows:
        target = {1024: 0.9, 64: 0.9}.get(r["N"])
        if target is not None:
            print(f"target at N={r['N']} (issue 24): >= {target} of (b); (a)/(b) = {r['batched_over_raw']:.3f},"
                  f" (a2)/(b) = {r['mujoco_backend_over_raw']:.3f}; (a2)/(b2) = {r['mujoco_backend_over_raw_pruned']:.3f}")
    result = {"machine": platform.machine(), "cpus": os.cpu_count(), "mujoco": mujoco.__version__,
              "softjet_env": softjet_env.__version__, "prototype": args.prototype, "rows": rows}
    if args.json:
        atomic_write_json(args.json, result)
        print(f"wrote {args.json}")
    return result


if __name__ == "__main__":
    main()
