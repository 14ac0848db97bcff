"""``softjet calibrate``: fit model coefficients to a user's measured runs."""

from __future__ import annotations

import json
import sys

from ..atomic_files import atomic_write_text, check_output_file
from ..fitting import fit, parse_fit_names, read_runs_csv
from ..prototypes.prototype import load_prototype, prototype_to_toml
from . import add_command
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
