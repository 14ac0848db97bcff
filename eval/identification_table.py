"""The identification table of docs/REALISM.md section 5: coefficients recovered by
``softjet identify`` from synthetic free-swimming traces made with known coefficients plus white
sensor noise, with their 95 % intervals, for one and for several traces (the intervals shrink).

Surge hull (SoftJet-v0): C_d, X_AM, V_e, C_tau from position (2 mm) and speed (3 mm/s) traces.
6-DOF hull (SoftJet3D-v0): C_d, X_AM, V_e from position (2 mm), attitude (0.5 deg) and gyro
(2.6 mrad/s) traces (prototype3's nozzle is fixed: the run is straight, pitching with each pulse). Prints Markdown; ``--out DIR`` also writes each fit's
JSON and residual plot there.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

from softjet_env.atomic_files import check_output_dir
from softjet_env.identification import identify, staircase_command, synthesize_trace, write_result

CASES = {
    "surge": dict(true={"C_d": 1.05, "X_AM": 0.12, "V_e": 0.11, "C_tau": 0.82},
                  noise={"x_m": 0.002, "u_m_per_s": 0.003}, duration=12.0),
    "6dof": dict(true={"C_d": 1.05, "X_AM": 0.12, "V_e": 0.11},
                 noise={"x_m": 0.002, "z_m": 0.002,
                        "pitch_rad": math.radians(0.5), "gyro_z_rad_per_s": 2.6e-3}, duration=8.0),
}


def run(kind: str, n_traces: int, out: Path | None, physics_dt: float) -> str:
    case = CASES[kind]
    traces = []
    for s in range(n_traces):
        cmd = staircase_command(case["duration"], 0.05, seed=100 + s, hold=1.5)
        traces.append(synthesize_trace("prototype3", cmd, kind=kind, coefficients=case["true"], noise=case["noise"],
                                       seed=200 + s, physics_dt=physics_dt))
    t0 = time.perf_counter()
    res = identify("prototype3", traces, tuple(case["true"]), kind=kind, physics_dt=physics_dt, nthread=1)
    wall = time.perf_counter() - t0
    if out is not None:
        write_result(res, out / f"identify_{kind}_{n_traces}.json")
    inside = all(lo < case["true"][n] < hi for n, lo, hi in zip(res.names, res.ci_low, res.ci_high, strict=True))
    head = (f"**{kind} hull, {n_traces} trace(s) of {case['duration']:g} s** ({res.evaluations} batch runs,"
            f" {wall:.0f} s; every true value inside its interval: {'yes' if inside else 'NO'}; noise estimated: "
            + ", ".join(f"{c} {s:.3g}" for c, s in res.sigma.items()) + ")")
    return head + "\n\n" + res.table(case["true"]) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hull", choices=(*CASES, "both"), default="both")
    ap.add_argument("--traces", default="1,3", help="numbers of traces to fit, comma-separated")
    ap.add_argument("--physics-dt", type=float, default=2.5e-4,
                    help="physics step (s); 1e-3 leaves the thrust sampling jumps of docs/REALISM.md section 5")
    ap.add_argument("--out", help="folder for the JSON and PNG of each fit")
    args = ap.parse_args()
    out = check_output_dir(args.out) if args.out else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    for kind in (CASES if args.hull == "both" else (args.hull,)):
        for n in (int(x) for x in args.traces.split(",")):
            print(run(kind, n, out, args.physics_dt), flush=True)


if __name__ == "__main__":
    main()
