"""``softjet calibrate`` (fit model coefficients to a user's measured runs) and ``softjet identify``
(fit them to free-swimming trajectories)."""

from __future__ import annotations

import json
import sys

from ..atomic_files import atomic_write_text, check_output_file
from ..fitting import fit, parse_fit_names, read_runs_csv
from ..identification import check_kind, identify, parse_parameters, parse_values, read_trace, write_result
from ..prototypes.prototype import load_prototype, prototype_to_toml
from . import CommandError, add_command
from .model import PROTOTYPE_HELP


def _cmd_calibrate(args) -> int:
    if args.out is not None:
        check_output_file(args.out, key="--out", suffixes=(".toml",))
    p = load_prototype(args.prototype)
    names = parse_fit_names(args.fit)
    out = args.out or check_output_file(f"{p.name}-fitted.toml", key="--out")
    runs = read_runs_csv(args.data)
    print(f"fitting {', '.join(names)} of {p.name} to {runs.size} values ({runs.kind}) from"
          f" {args.data} ...", file=sys.stderr)
    res = fit(p, runs, names, seconds=args.seconds)
    fitted = res.prototype.replace(name=args.name or f"{p.name}-fitted")
    header = (f"Calibrated by `softjet calibrate {args.prototype} --data {args.data} --fit"
              f" {','.join(names)}` from {p.name} ({p.source or 'in memory'}).\n"
              + "\n".join(f"{n} = {e:.6g} (95% CI {lo:.6g} .. {hi:.6g})"
                          for n, e, lo, hi in zip(res.names, res.estimate, res.ci_low, res.ci_high,
                                                  strict=True))
              + f"\nrms residual {res.rms_residual:.4g} m/s over {runs.size} values.")
    atomic_write_text(out, prototype_to_toml(fitted, header))
    if args.json:
        d = res.to_dict()
        d["output"] = str(out)
        print(json.dumps(d, indent=2))
    else:
        print(res.table())
        print("residuals (m/s): " + " ".join(f"{r:+.4g}" for r in res.residuals[:60])
              + (" ..." if res.residuals.size > 60 else ""))
        print(f"wrote {out}")
    return 0


def _pairs(text: str | None, key: str) -> dict[str, float]:
    """``A=1,B=2`` -> {"A": 1.0, "B": 2.0}; a malformed item raises naming ``key``."""
    out: dict[str, float] = {}
    for item in (text or "").split(","):
        if not item.strip():
            continue
        name, sep, value = item.partition("=")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            sep = ""
        if not sep:
            raise CommandError(f"{key}: expected NAME=VALUE[,NAME=VALUE...], got {item.strip()!r}")
    return out


def _cmd_identify(args) -> int:
    if args.out is not None:
        check_output_file(args.out, key="--out", suffixes=(".json",))
    kind = check_kind(args.hull)
    names = parse_parameters(args.fit)
    sigma, initial = _pairs(args.sigma, "--sigma"), _pairs(args.initial, "--initial")
    p = load_prototype(args.prototype)
    traces = [read_trace(t, kind) for t in args.traces]
    size = sum(t.size for t in traces)
    print(f"identifying {', '.join(names)} of {p.name} ({kind} hull) from {size} measured values in"
          f" {len(traces)} trace(s) by {args.method} ...", file=sys.stderr)
    res = identify(p, traces, names, kind=kind, method=args.method, sigma=sigma,
                   initial=parse_values(initial, "--initial"),
                   physics_dt=args.physics_dt, motor_time_constant=args.motor_time_constant, seed=args.seed,
                   max_evaluations=args.max_evaluations,
                   progress=lambda line: print(f"  {line}", file=sys.stderr))
    if args.json:
        print(json.dumps(res.to_dict(), indent=2))
    else:
        print(res.table())
        print("noise sigma (estimated unless given): " + ", ".join(f"{c} {s:.4g}" for c, s in res.sigma.items()))
        print(f"{res.evaluations} batch runs; {res.status}")
    if args.out is not None:
        out, png = write_result(res, args.out)
        print(f"wrote {out}" + (f" and {png}" if png else " (no plot: the viz extra is not installed)"),
              file=sys.stderr)
    return 0


def register_commands(sub) -> None:
    p = add_command(sub, "calibrate",
                    "fit V_e, C_s, C_tau (or C_d, X_AM) to measured runs by least squares, with 95% intervals",
                    _cmd_calibrate)
    p.add_argument("prototype", help="starting prototype: " + PROTOTYPE_HELP)
    p.add_argument("--data", required=True, metavar="CSV",
                   help="measured runs, required: frequency_pps,mean_speed_m_per_s or"
                   " frequency_pps,time_s,speed_m_per_s (UTF-8, a byte-order mark is fine)")
    p.add_argument("--fit", default="V_e,C_s,C_tau", help="coefficients to fit, from V_e,C_s,C_tau,C_d,X_AM")
    p.add_argument("--seconds", type=float,
                   help="run length of mean-speed data (default: 25 s; traces: their last time)")
    p.add_argument("--out", metavar="FILE",
                   help="calibrated prototype .toml file (default: PROTOTYPE-fitted.toml in the current folder)")
    p.add_argument("--name", help="name key of the written prototype (default: PROTOTYPE-fitted)")
    p.add_argument("--json", action="store_true", help="print the fit as JSON")

    p = add_command(sub, "identify",
                    "fit C_d, X_AM, V_e, C_s, C_tau or the motor time constant to free-swimming trajectories,"
                    " with 95% intervals and a residual plot", _cmd_identify)
    p.add_argument("traces", nargs="+", metavar="TRACE.csv",
                   help="trajectories: time_s, crank_command_rad_per_s, [nozzle_pitch_rad, nozzle_yaw_rad,] then"
                   " measured channels (surge: x_m, u_m_per_s, accel_x_m_per_s2; 6dof: x_m..z_m, u_m_per_s..w_m_per_s,"
                   " roll_rad..yaw_rad, accel_*_m_per_s2, gyro_*_rad_per_s); an empty cell is not measured;"
                   " the vehicle starts at rest at the origin (docs/REALISM.md section 5)")
    p.add_argument("--prototype", default="prototype3", help="the vehicle: " + PROTOTYPE_HELP)
    p.add_argument("--hull", default="surge", choices=("surge", "6dof"),
                   help="surge: SoftJet-v0's hull; 6dof: SoftJet3D-v0's free hull")
    p.add_argument("--fit", default="C_d,X_AM", help="coefficients to fit, from C_s,V_e,C_tau,C_d,X_AM,tau_m")
    p.add_argument("--method", default="lsq", choices=("lsq", "cma"),
                   help="bounded least squares, or CMA-ES (the optimize extra)")
    p.add_argument("--sigma", metavar="CH=VALUE,...",
                   help="known noise of channels, in their units (others estimated from the residuals)")
    p.add_argument("--initial", metavar="NAME=VALUE,...", help="starting values in SI (default: the prototype's)")
    p.add_argument("--physics-dt", type=float, default=1e-3, help="physics step (s); divides the traces' step")
    p.add_argument("--motor-time-constant", type=float, default=0.05, help="motor time constant (s) when not fitted")
    p.add_argument("--max-evaluations", type=int, default=60,
                   help="least squares: evaluations per pass; CMA-ES: generations per pass")
    p.add_argument("--seed", type=int, default=0, help="CMA-ES seed")
    p.add_argument("--out", metavar="FILE.json", help="write the result as JSON, and its residual plot beside it (.png)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
