"""``softjet profile``, ``softjet reproduce``, ``softjet calibrate-branch``: the paper's cases."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..atomic_files import atomic_write_text, check_output_file
from ..errors import ParameterError
from ..paper.branch_calibration import calibrate_branch, write_branch_calibrated
from ..paper.energy_flow import FLOW_SPEEDS, flow_accounts, plot_energy_flow
from ..paper.performance_profile import plot_profile, profile
from ..paper.protocol import PAPER_SECONDS, parse_freqs
from ..paper.reproduce import reproduce
from . import add_command
from .model import PROTOTYPE_HELP


def energy_flow_path(plot):
    """The energy-flow figure written beside ``--plot FILE.png``: FILE_energy_flow.png."""
    p = Path(plot)
    return p.with_name(p.stem + "_energy_flow.png")


def _cmd_profile(args) -> int:
    if args.csv is not None:
        check_output_file(args.csv, key="--csv", suffixes=(".csv",))
    if args.plot is not None:
        check_output_file(args.plot, key="--plot", suffixes=(".png",))
        check_output_file(Path(args.plot).with_suffix(".json"), key="--plot")  # written beside it
        if args.energy:  # the energy-flow figure and its JSON, beside the plot
            flow_png = energy_flow_path(args.plot)
            check_output_file(flow_png, key="--plot")
            check_output_file(flow_png.with_suffix(".json"), key="--plot")
    freqs = parse_freqs(args.freqs)  # "" is a mistake, not the default
    prof = profile(args.prototype, freqs, args.seconds, progress=not args.no_progress, energy=args.energy,
                   mean_speed=args.mean_speed)
    if args.csv:
        atomic_write_text(args.csv, prof.to_csv())
    written = []
    if args.plot:
        written = [str(p) for p in plot_profile(prof, args.plot)]
        if args.energy:
            data = flow_accounts([args.prototype], FLOW_SPEEDS, seconds=max(args.seconds, 12.0))
            written += [str(p) for p in plot_energy_flow(data, energy_flow_path(args.plot))]
    if args.json:
        d = prof.to_dict()
        out = {
            "prototype": d["prototype"],
            "seconds": d["seconds"],
            "frequencies_pps": d["frequencies_pps"],
            "mean_speed_m_per_s": d["mean_speed_m_per_s"],
            "measured_pulse_rate_pps": d["measured_pulse_rate_pps"],
            "crank_speed_rad_per_s": d["crank_speed_rad_per_s"],
            "argmax_frequency_pps": d["argmax_frequency_pps"],
            "f_sync_pps": d["f_sync_pps"],
            "low_frequency_minimum": d["low_frequency_minimum"],
            "motor_range_branch": d.get("motor_range_branch"),
            "mean_speed_reading": d["mean_speed_reading"],
        }
        if "converged" in d:
            out["converged"] = d["converged"]
            out["steady_seconds"] = d["steady_seconds"]
        if "energy" in d:
            out["energy"] = d["energy"]
        print(json.dumps(out, indent=2))
        return 0
    if prof.reading == "steady":
        n_ok = int(prof.converged.sum())
        print(f"{prof.prototype}: steady cycle averages of {prof.freqs.size} runs (up to {prof.seconds:g} s;"
              f" {n_ok} converged) in {prof.wall_time:.1f} s")
    else:
        print(f"{prof.prototype}: {prof.freqs.size} runs of {prof.seconds:g} s in {prof.wall_time:.1f} s")
    head = f"  {'f (pps)':>8} {'omega (rad/s)':>14} {'mean speed (mm/s)':>18} {'pulse rate (pps)':>17}"
    print(head + (f" {'COT (J/kg/m)':>13} {'efficiency':>10}" if prof.has_energy else ""))
    for i, (f, w, v, r) in enumerate(zip(prof.freqs, prof.omegas, prof.mean_speed, prof.pulse_rate, strict=True)):
        line = f"  {f:8.3f} {w:14.4f} {v * 1e3:18.3f} {r:17.3f}"
        if prof.has_energy:
            line += f" {prof.cost_of_transport[i]:13.4g} {prof.propulsive_efficiency[i]:10.4f}"
        print(line)
    f_min, v_min = prof.low_frequency_minimum()
    print(f"  maximum {prof.max_speed * 1e3:.2f} mm/s at {prof.argmax_frequency:.3f} pps;"
          f" f_sync {prof.f_sync:.3f} pps; low-frequency minimum {v_min * 1e3:.2f} mm/s at {f_min:.3f} pps")
    if prof.motor_range_pps:
        lo, hi = prof.motor_range_pps
        lo, hi = max(lo, prof.freqs[0]), min(hi, prof.freqs[-1])
        if lo < hi:
            print(f"  motor range {lo:g}-{hi:g} pps (on the grid): {prof.branch(lo, hi)}")
    if prof.has_energy:
        e = prof.to_dict()["energy"]
        m = e["min_cost_of_transport"]
        if m is not None:
            print(f"  lowest jet cost of transport {m['cost_of_transport_J_per_kg_m']:.4g} J/kg/m at"
                  f" {m['frequency_pps']:.3f} pps; at the speed maximum"
                  f" {e['cost_of_transport_at_max_speed_J_per_kg_m']:.4g} J/kg/m, efficiency"
                  f" {e['efficiency_at_max_speed']:.3f} (model estimates, docs/ENERGY.md)")
    for path in ([args.csv] if args.csv else []) + written:
        print(f"wrote {path}")
    return 0


def _cmd_calibrate_branch(args) -> int:
    if args.out is not None:
        check_output_file(args.out, key="--out", suffixes=(".toml",))
    parts = args.range.split(":")
    if len(parts) != 2:
        raise ParameterError("--range", f"expected LOW:HIGH in pps, got {args.range!r}")
    try:
        lo, hi = float(parts[0]), float(parts[1])
    except ValueError:
        raise ParameterError("--range", f"expected LOW:HIGH in pps, got {args.range!r}") from None
    freqs = parse_freqs(args.freqs)
    res = calibrate_branch(args.prototype, lo, hi, args.branch, margin=args.margin, freqs=freqs,
                           seconds=args.seconds, log=lambda s: print(s, file=sys.stderr))
    if args.out:
        write_branch_calibrated(res, args.out, command=" ".join(["softjet"] + sys.argv[1:]))
    d = res.to_dict()
    if args.json:
        print(json.dumps(d, indent=2))
    else:
        print(f"{res.prototype.name}: V_e {res.v_e_initial:.6g} -> {res.v_e:.6g} m/s^2; maximum at"
              f" {res.argmax_frequency:.3f} pps; [{lo:g}, {hi:g}] on the {args.branch} branch:"
              f" {'holds' if res.claim_holds else 'NOT achievable by V_e (best found kept)'}")
        if args.out:
            print(f"wrote {args.out}")
    return 0 if res.claim_holds else 1


def _cmd_reproduce(args) -> int:
    reproduce(args.out, quick=args.quick, progress=not args.no_progress,
              log=lambda s: print(s, file=sys.stderr))
    return 0


def register_commands(sub) -> None:
    p = add_command(sub, "profile",
                    "mean speed against pulsation frequency (paper Fig 21) on the batched simulator",
                    _cmd_profile)
    p.add_argument("prototype", help=PROTOTYPE_HELP)
    p.add_argument("--freqs", default="0.125:3.125:0.075", metavar="SPEC",
                   help="START:STOP:STEP in pps (STOP included) or f1,f2,...; the paper's 41 by default")
    p.add_argument("--seconds", type=float, default=PAPER_SECONDS, help="length of each run from rest (s)")
    p.add_argument("--mean-speed", choices=("run", "steady"), default=None,
                   help="'run': x(T)/T of each run from rest (the paper's); 'steady': the steady cycle"
                        " average (docs/MODEL.md section 3b); default: the prototype's [model] mean_speed")
    p.add_argument("--json", action="store_true", help="print frequencies, mean speeds and pulse rates as JSON")
    p.add_argument("--csv", metavar="FILE.csv", help="also write the profile as CSV (default: none)")
    p.add_argument("--energy", action="store_true",
                   help="also the jet energy, cost of transport (J/kg/m) and propulsive efficiency of each run;"
                        " with --plot also where the energy goes (FILE_energy_flow.png: the whole account per"
                        " cycle at 5.96, 7.65 and 15 rad/s, docs/ENERGY.md section 8)")
    p.add_argument("--plot", metavar="FILE.png",
                   help="write the profile against pulse rate as PNG, with its JSON beside it (default: none)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")

    p = add_command(sub, "reproduce", "the paper's Figs 11-21 and a REPORT.md checking its claims",
                    _cmd_reproduce)
    p.add_argument("--out", default="reproduction", metavar="DIR",
                   help="output folder (created; relative to the current folder)")
    p.add_argument("--quick", action="store_true",
                   help="reduced sweep and short runs (a smoke test, not the paper's protocol)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")

    p = add_command(sub, "calibrate-branch",
                    "choose V_e so that a tested frequency range lies on a rising or falling branch",
                    _cmd_calibrate_branch)
    p.add_argument("prototype", help=PROTOTYPE_HELP)
    p.add_argument("--range", required=True, metavar="LOW:HIGH", help="tested frequency range (pps), required")
    p.add_argument("--branch", required=True, choices=("rising", "falling"), help="claimed branch, required")
    p.add_argument("--margin", type=float, default=0.15, metavar="PPS",
                   help="least distance of the profile maximum from the range (pps)")
    p.add_argument("--freqs", default="0.125:3.125:0.075", metavar="SPEC",
                   help="profile grid, START:STOP:STEP or f1,f2,... in pps")
    p.add_argument("--seconds", type=float, default=PAPER_SECONDS, help="length of each run from rest (s)")
    p.add_argument("--out", metavar="FILE", help="write the calibrated prototype .toml file (default: none)")
    p.add_argument("--json", action="store_true", help="print the result and the search as JSON")
