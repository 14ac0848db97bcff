"""Wall time of the full Fig 21 sweep: 3 prototypes x 41 frequencies x 25 s (123 runs, 1 ms steps).

Target (issue 14): under 4 s on the project's 2-core machine (issue 5 asked for 15 s). Each prototype's 41 runs are the
vehicles of one N-vehicle simulator (softjet_env.sim.sweep.SWEEP_BACKEND: "mujoco", N MjData on the
compiled loop; ``--batch`` also times "batch", mujoco.batch, in each round); the three batches run side by side on threads of this process
(softjet_env.paper.performance_profile.profile_many; mujoco.batch releases the GIL while it
steps). The baseline, measured in the same process: raw mujoco.batch stepping the same three
hull models (softjet_env.sim.single.compile_model) for the same vehicles and physics steps with a
constant qfrc_applied and no shell model, one thread per prototype as the sweep runs: the floor
of this machine, whose ratio to the sweep does not depend on how fast the machine is today. Prints the measured wall time and the result as JSON on stdout (not a timed test); writes the JSON to a file only with ``--json FILE``
(the tracked eval/results/bench_profile.json is regenerated on purpose with
``--json eval/results/bench_profile.json``).

    python eval/bench_profile.py [--workers N] [--repeat R] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import threading
import time

import numpy as np
from mujoco.batch import Batch

from softjet_env.atomic_files import atomic_write_json
from softjet_env.paper.performance_profile import profile_many
from softjet_env.paper.protocol import PAPER_SECONDS, paper_frequencies
from softjet_env.prototypes.prototype import load_prototype
from softjet_env.sim import sweep
from softjet_env.sim.single import compile_model

PROTOTYPES = ("prototype1", "prototype2", "prototype3")
TARGET_S = 4.0  # wall time of the whole sweep (s)


def _cpu() -> float:
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def raw_floor(n: int, steps: int, chunk: int = 250, per_step_mass: bool = False) -> float:
    """Wall time (s) of raw mujoco.batch stepping ``n`` hulls of each prototype for ``steps`` physics
    steps (``chunk`` per call, as the sweep), one thread per prototype: the sweep's physics alone.

    ``per_step_mass``: one substep per call instead, with the per-vehicle ``dof_M0`` (expanded) and
    ``qfrc_applied`` written before each, as BatchSimulator must step (the water mass changes at
    every physics step): the floor of any sweep on ``mujoco.batch``, still without the shell model.
    """
    batches = []
    for name in PROTOTYPES:
        model = compile_model(load_prototype(name), 1e-3)
        b = Batch(model, n, nthread=1)
        b.bind("qfrc_applied")[:, 0] = 0.05
        batches.append((b, float(model.dof_M0[0])))

    def run(b, mass):
        if per_step_mass:
            qf, m0 = b.bind("qfrc_applied")[:, 0], b.expand("dof_M0")[:, 0]
            masses = np.full(n, mass)
            for _ in range(steps):
                m0[:] = masses
                qf[:] = 0.05
                b.step()
            return
        for _ in range(steps // chunk):
            b.step(nstep=chunk)
        if steps % chunk:
            b.step(nstep=steps % chunk)

    threads = [threading.Thread(target=run, args=bm) for bm in batches]
    t0 = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return time.perf_counter() - t0


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--workers", type=int, default=None, help="threads (default: one per prototype)")
    ap.add_argument("--repeat", type=int, default=1, help="sweeps to time; the best is reported")
    ap.add_argument("--seconds", type=float, default=PAPER_SECONDS, help="length of each run (s)")
    ap.add_argument("--progress", action="store_true", help="show the progress bar")
    ap.add_argument("--batch", action="store_true",
                    help="also time the sweep on the 'batch' backend (mujoco.batch) in each round")
    ap.add_argument("--json", "--out", dest="json", metavar="FILE",
                    help="also write the result to this JSON file (default: stdout only)")
    args = ap.parse_args(argv)
    freqs = paper_frequencies()
    walls, cpus, floors, batch_walls, floor_cpus, batch_cpus, mass_floors = [], [], [], [], [], [], []
    steps = int(round(args.seconds / 1e-3))
    for _ in range(max(1, args.repeat)):  # sweeps and floor alternate, so that all see the same load
        c0 = _cpu()
        t0 = time.perf_counter()
        profs = profile_many(PROTOTYPES, freqs, args.seconds, progress=args.progress,
                             workers=args.workers)
        walls.append(time.perf_counter() - t0)
        cpus.append(_cpu() - c0)
        if args.batch:  # the same sweep on the "batch" backend (mujoco.batch, one substep a call)
            before, sweep.SWEEP_BACKEND = sweep.SWEEP_BACKEND, "batch"
            try:
                c0 = _cpu()
                t0 = time.perf_counter()
                profile_many(PROTOTYPES, freqs, args.seconds, progress=args.progress, workers=args.workers)
                batch_walls.append(time.perf_counter() - t0)
                batch_cpus.append(_cpu() - c0)
            finally:
                sweep.SWEEP_BACKEND = before
        c0 = _cpu()
        floors.append(raw_floor(freqs.size, steps))
        floor_cpus.append(_cpu() - c0)
        mass_floors.append(raw_floor(freqs.size, steps, per_step_mass=True))
    runs = len(PROTOTYPES) * freqs.size
    best = min(walls)
    floor = min(floors)
    mass_floor = min(mass_floors)
    print(f"Fig 21 sweep: {runs} runs x {args.seconds:g} s ({steps} physics steps of 1 ms each),"
          f" {os.cpu_count()} CPUs")
    for w, c in zip(walls, cpus, strict=True):
        print(f"  wall time {w:.2f} s  ({runs * steps / w / 1e6:.2f} M vehicle-steps/s);"
              f" CPU time {c:.2f} s (this process and any children)")
    print(f"  raw mujoco.batch, same vehicles and steps, no shell model: best {floor:.2f} s"
          f" (of {', '.join(f'{f:.2f}' for f in floors)}); CPU time best {min(floor_cpus):.2f} s")
    print(f"  raw mujoco.batch, one substep per call with the per-step mass written: best {mass_floor:.2f} s"
          f" (of {', '.join(f'{f:.2f}' for f in mass_floors)})")
    print(f"best {best:.2f} s: {'PASS' if best < TARGET_S else 'FAIL'} (target < {TARGET_S:g} s);"
          f" sweep / raw physics = {best / floor:.2f} (issue 24: at most 1.1) on the"
          f" {sweep.SWEEP_BACKEND!r} backend; sweep / per-step-mass floor = {best / mass_floor:.2f}")
    if batch_walls:
        print(f"  the same sweep on the 'batch' backend: best {min(batch_walls):.2f} s"
              f" (of {', '.join(f'{w:.2f}' for w in batch_walls)}); / raw physics = {min(batch_walls) / floor:.2f}")
    # CPU time (every thread of this process): what a loaded machine changes least
    print(f"  CPU time, best of each: sweep / raw physics = {min(cpus) / min(floor_cpus):.3f}"
          + (f"; the 'batch' backend's sweep / raw physics = {min(batch_cpus) / min(floor_cpus):.3f}"
             if batch_cpus else ""))
    try:
        load = os.getloadavg()
    except OSError:  # pragma: no cover
        load = (float("nan"),) * 3
    print(f"load average (1 min) after: {load[0]:.2f}; other processes share the CPUs when it"
          f" exceeds {os.cpu_count()}, and the wall time grows accordingly")
    result = {
        "runs": runs, "seconds_per_run": args.seconds, "physics_steps_per_run": steps,
        "wall_times_s": walls, "cpu_times_s": cpus, "load_average_1min": load[0], "best_wall_time_s": best, "target_s": TARGET_S, "passed": best < TARGET_S,
        "raw_batch_wall_times_s": floors, "best_raw_batch_wall_time_s": floor,
        "sweep_over_raw_physics": best / floor, "backend": sweep.SWEEP_BACKEND,
        "batch_backend_wall_times_s": batch_walls, "batch_backend_cpu_times_s": batch_cpus,
        "raw_batch_cpu_times_s": floor_cpus,
        "raw_batch_per_step_mass_wall_times_s": mass_floors, "best_raw_batch_per_step_mass_wall_time_s": mass_floor,
        "sweep_over_per_step_mass_floor": best / mass_floor,
        "cpus": os.cpu_count(), "platform": platform.platform(),
        "argmax_frequency_pps": {p.prototype: p.argmax_frequency for p in profs},
    }
    print(json.dumps(result, indent=2))
    if args.json:
        atomic_write_json(args.json, result)
        print(f"wrote {args.json}")
    return result


if __name__ == "__main__":
    main()
