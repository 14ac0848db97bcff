"""``softjet info``, ``softjet export-xml``, ``softjet calibrate-tables``: one prototype's model."""

from __future__ import annotations

import json

from ..atomic_files import atomic_write_text, check_output_file
from ..limits import OPTION_BOUNDS, check
from ..paper.table_calibration import calibrate_paper_tables
from ..prototypes.prototype import load_prototype
from ..sim.single import build_mjcf
from . import add_command

PROTOTYPE_HELP = "prototype name (prototype1..3, prototypeN-calibrated) or path of a TOML file"


def _cmd_info(args) -> int:
    p = load_prototype(args.prototype)
    s = p.summary()
    warnings = p.warnings()
    overlaps = _lobe_overlaps(p)
    if args.json:
        s["warnings"] = warnings
        s["lobe_overlap_at_eps_max"] = overlaps
        print(json.dumps(s, indent=2))
        return 0
    print(f"{p.name}: {p.description}")
    print(f"  source                  {p.source}")
    rows = [
        ("crank length l", f"{p.crank_length * 1e3:.2f} mm"),
        ("stretch coefficient C_s", f"{p.c_s:.5f}"),
        ("loaded speed factor C_tau", f"{p.c_tau:.5f}"),
        ("inflation coefficient V_e", f"{p.v_e:.4f} m/s^2"),
        ("sections", f"{len(p.sections)}"),
        ("nozzle area A_nz", f"{p.nozzle_area * 1e6:.1f} mm^2"),
        ("C_f1 (outflow) / C_f2 (inflow)", f"{p.c_f_out} / {p.c_f_in}"),
        ("thruster mass M_th", f"{p.mass * 1e3:.1f} g"),
        ("added mass X_AM", f"{p.added_mass * 1e3:.1f} g"),
        ("drag coefficient C_d", f"{p.c_d}"),
        ("reference area pi R_1^2", f"{p.a_ref * 1e6:.1f} mm^2"),
        ("V_max", f"{p.v_max * 1e6:.1f} mL"),
        ("eps at full pull", f"{p.eps_max * 1e3:.3f} mm (geometric limit {p.geometric_limit * 1e3:.3f} mm)"),
        ("max ejected volume", f"{p.max_ejected_volume * 1e6:.2f} mL"
         + (f" (paper {s['paper_max_ejected_volume_mL']:.0f} mL)" if s["paper_max_ejected_volume_mL"] else "")),
        ("refill time", f"{p.refill_time:.4f} s"),
        ("f_sync", f"{p.f_sync:.4f} pps (free crank speed {p.omega_sync:.3f} rad/s)"),
    ]
    if p.motor_range_pps:
        rows.append(("motor range", f"{p.motor_range_pps[0]}-{p.motor_range_pps[1]} pps"))
    for o in overlaps:
        rows.append((f"section[{o['section']}] lobe overlap", f"{o['area_m2'] * 1e6:.2f} mm^2 at eps_max"
                     f" ({o['fraction_of_area']:.2%} of its area, counted twice by eq 4)"))
    for k, v in rows:
        print(f"  {k:<31} {v}")
    for w in warnings:
        print(f"  warning: {w}")
    return 0


def _lobe_overlaps(p) -> list[dict]:
    """Per section whose lobes overlap inside the stroke: the area eq 4 counts twice at eps_max."""
    out = []
    for i, cs in enumerate(p.cross_sections):
        onset = cs.self_intersection_eps
        if onset is not None and onset < p.eps_max:
            area = cs.lobe_overlap_area(p.eps_max)
            out.append({"section": i, "onset_eps_m": onset, "area_m2": area,
                        "fraction_of_area": area / float(cs.area(p.eps_max))})
    return out


def _cmd_calibrate_tables(args) -> int:
    out = calibrate_paper_tables(write=args.write)
    for name, (c_s, c_tau, vol) in out.items():
        print(f"{name}: C_s = {c_s:.8f}, C_tau = {c_tau:.8f}, max ejected volume = {vol * 1e6:.3f} mL")
    if not args.write:
        print("(dry run: pass --write to update the shipped prototype files)")
    return 0


def _cmd_export_xml(args) -> int:
    if args.out is not None:
        check_output_file(args.out, key="--out", suffixes=(".xml",))
    p = load_prototype(args.prototype)
    dt = check("--physics-dt", args.physics_dt, OPTION_BOUNDS["physics_dt"])
    out = args.out or check_output_file(f"{p.name}.xml", key="--out")
    atomic_write_text(out, build_mjcf(p, dt))
    print(f"wrote {out}  (open it with: python -m mujoco.viewer --mjcf {out})")
    return 0


def register_commands(sub) -> None:
    p = add_command(sub, "info", "print a prototype's parameters and derived figures", _cmd_info)
    p.add_argument("prototype", help=PROTOTYPE_HELP)
    p.add_argument("--json", action="store_true", help="print the figures as JSON (SI units)")

    p = add_command(sub, "export-xml", "write the prototype's MuJoCo model as a standalone MJCF file",
                    _cmd_export_xml)
    p.add_argument("prototype", help=PROTOTYPE_HELP)
    p.add_argument("--out", metavar="FILE", help="output .xml file (default: PROTOTYPE.xml in the current folder)")
    p.add_argument("--physics-dt", type=float, default=1e-3, metavar="S", help="physics step (s)")

    p = add_command(sub, "calibrate-tables",
                    "recompute C_s and C_tau of the shipped prototypes from the paper's measurements",
                    _cmd_calibrate_tables)
    p.add_argument("--write", action="store_true",
                   help="write the results into the shipped prototype files (default: a dry run)")
