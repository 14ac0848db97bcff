"""The model's energy figures for the three prototypes (docs/ENERGY.md, "What the model predicts").

For each prototype: the Fig 21 profile with simulate_reference (25 s from rest at
omega = prototype.omega_for_pulse_rate(f), f on the paper's 41-frequency grid), its speed optimum,
and at the paper's validation frequencies and the optimum: mean speed, jet energy, useful work,
propulsive efficiency (whole run and steady whole cycles), energy per pulse, cost of transport
(J/kg/m and P / (m g U)) of the jet energy; and, under the actuator's motor reading
(loaded_speed="motor", default motor), the free crank speed that gives the same steady pulse rate,
and a simulate_reference run there: its electrical power (steady half) and its electrical cost of
transport (whole run, its own distance). Model estimates, not measurements.

    python eval/energy_table.py [--json FILE] [--prototypes prototype1,prototype3] [--grid START:STOP:STEP]
                                [--seconds S]

Writes JSON to FILE (atomically) or to stdout; progress goes to stderr.

The whole account (docs/ENERGY.md section 8), regenerated on purpose:

    python eval/energy_table.py --closure docs/data/energy_closure.json [--speeds 3,5.96,7.65,10,15,20,25]
    python eval/energy_table.py --flow-figure docs/media/energy_flow.png

``--closure`` runs the closure grid (crank speeds x prototypes x every loaded_speed, refill and
added-mass reading x the reference integrator, SoftJet-v0's and SoftJet3D-v0's simulators and
motor.simulate_crank) and writes its summary and table as JSON, every row as CSV beside it, and the
Markdown table (largest closure per prototype and speed) beside it as .md; ``--flow-figure`` the
energy-flow figure (three prototypes at 5.96, 7.65 and 15 rad/s, motor reading) with its JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np
from scipy.optimize import brentq
from tqdm import tqdm

from softjet_env import load_prototype, simulate_reference
from softjet_env.atomic_files import atomic_write_json, atomic_write_text
from softjet_env.paper import energy_flow as ef
from softjet_env.paper.protocol import paper_frequencies, parse_freqs
from softjet_env.physics import energy as en
from softjet_env.physics import motor as mo
from softjet_env.physics.actuator import Actuator

PROTOTYPES = ("prototype1", "prototype2", "prototype3")
VALIDATION = {"prototype1": (0.5, 2.0), "prototype2": (0.73, 1.77), "prototype3": (0.88, 1.13)}
SECONDS = 25.0


def steady_window(r, c):
    """Energy figures over the whole cycles of the run's second half."""
    cycles = en.steady_cycles(r.flow)
    if cycles is None:
        return None
    i0, i1 = cycles
    return en.window_energy(r.thrust[i0:i1], r.flow[i0:i1], r.water_volume[i0:i1], r.U[i0:i1], r.dt, c,
                            u0=r.U[i0 - 1])


def motor_rate(p, w, seconds=16.0, dt=1e-3):
    """Steady pulse rate (pps) of the actuator alone under the motor reading at free speed w."""
    act = Actuator(p, 1, motor_time_constant=0.0, loaded_speed="motor")
    times, last = [], 0
    for k in range(int(seconds / dt)):
        act.advance(w, dt, 1)
        if act.pulses[0] > last:
            last = int(act.pulses[0])
            times.append((k + 1) * dt)
    t = np.asarray(times[2:])
    return (t.size - 1) / (t[-1] - t[0]) if t.size >= 2 else 0.0


def motor_point(p, f, seconds):
    """Free crank speed giving pulse rate f under the actuator's motor reading (default motor), and
    the steady powers of a simulate_reference run there (the second half of the run)."""
    seconds_rate = max(16.0, 8.0 / f)

    def miss(w):
        return motor_rate(p, w, seconds_rate) - f

    lo, hi = 0.8 * float(p.omega_for_pulse_rate(f)), 1.5 * float(p.omega_for_pulse_rate(f))
    if miss(lo) > 0 or miss(hi) < 0:
        return None
    w = brentq(miss, lo, hi, xtol=1e-4)
    r = simulate_reference(p, w, seconds, loaded_speed="motor")
    steady = r.t > 0.5 * seconds
    law_motor = mo.prototype_motor(p)
    return {
        "omega_free_rad_per_s": w,
        "pulse_rate_pps": motor_rate(p, w, seconds_rate),
        "mean_speed_m_per_s": r.mean_speed,
        "electrical_energy_J": r.electrical_energy,
        "electrical_power_W": float(r.electrical_power[steady].mean()),
        "mechanical_power_W": float(r.mechanical_power[steady].mean()),
        "resistive_power_W": float(r.resistive_power[steady].mean()),
        "friction_power_W": float(r.friction_power[steady].mean()),
        "supply_voltage_V": float(law_motor.voltage_for_free_speed(w)),
        "electrical_cost_of_transport_J_per_kg_m": float(r.cost_of_transport(energy=r.electrical_energy)),
        "electrical_dimensionless_cost": float(r.dimensionless_cost(energy=r.electrical_energy)),
    }


def figures(p, f, c, load, law, seconds, run=None):
    omega = float(p.omega_for_pulse_rate(f))
    r = simulate_reference(p, omega, seconds) if run is None else run
    whole = en.window_energy(r.thrust, r.flow, r.water_volume, r.U, r.dt, c)
    b = en.energy_balance(r.thrust, r.flow, r.water_volume, r.U, r.dt, c, water_volume0=p.v_max)
    row = {
        "pulse_rate_target_pps": f,
        "omega_rad_per_s": omega,
        "mean_speed_m_per_s": r.mean_speed,
        "pulse_rate_pps": r.pulse_rate,
        "whole_run": whole.to_dict(mass=p.mass),
        "balance_relative_residual": float(b.relative_residual),
    }
    s = steady_window(r, c)
    if s is not None:
        row["steady_cycles"] = s.to_dict(mass=p.mass)
    m = motor_point(p, f, seconds)
    if m is not None:
        row["motor_reading"] = m
    return row


CSV_KEYS = ("prototype", "simulator", "crank_speed_rad_per_s", "loaded_speed", "refill", "added_mass", "cycles",
            "input_J", "relative_residual", "residual_J", "winding_loss_J", "friction_loss_J", "shaft_work_J",
            "drive_mismatch_J", "cable_work_J", "constraint_work_slack_J", "constraint_work_taut_J",
            "impulsive_work_J", "elastic_change_J", "column_change_J", "nozzle_loss_J", "jet_out_J", "jet_in_J",
            "useful_work_J", "wake_J", "drag_J", "mass_flux_J", "added_mass_flux_J", "other_hull_J",
            "event_sampling_J", "model_defect_J", "gross_input_J", "gross_relative_residual")


def account_outputs(args, names) -> int:
    """--closure and --flow-figure."""
    if args.flow_figure:
        with tqdm(total=len(names) * len(ef.FLOW_SPEEDS), desc="energy flow", file=sys.stderr) as bar:
            data = ef.flow_accounts(names, ef.FLOW_SPEEDS, seconds=args.seconds, progress=bar.update)
        for path in ef.plot_energy_flow(data, args.flow_figure):
            print(f"wrote {path}", file=sys.stderr)
    if args.closure:
        speeds = [float(x) for x in args.speeds.split(",") if x.strip()]
        per = len(ef.READINGS) * (len(ef.SIMULATORS) - 1) + 2
        with tqdm(total=len(names) * len(speeds) * per, desc="closure grid", file=sys.stderr) as bar:
            rows = ef.closure_grid(names, speeds, seconds=args.seconds, progress=bar.update)
        out = {"note": "Energy closure of the whole account per steady cycle (docs/ENERGY.md section 8); "
                       "relative_residual = |input - every term| / input; gross_relative_residual over the "
                       "input plus what the model defects inject; the closure measure (paper/energy_flow.py "
                       "closure_of) is the first under the motor reading, the second otherwise.",
               "seconds": args.seconds, "speeds_rad_per_s": speeds, "summary": ef.closure_summary(rows)}
        path = args.closure
        base = path[:-5] if path.endswith(".json") else path
        out["rows_csv"] = base.rsplit("/", 1)[-1] + ".csv"  # every row, full precision, beside it
        out["table"] = ef.closure_table(rows)
        atomic_write_json(path, out)
        lines = [",".join(CSV_KEYS)]
        for r in rows:
            lines.append(",".join("" if r.get(k) is None else f"{r[k]:.9g}" if isinstance(r.get(k), float)
                                  else str(r.get(k)) for k in CSV_KEYS))
        atomic_write_text(base + ".csv", "\n".join(lines) + "\n")
        atomic_write_text(base + ".md", "\n".join(ef.closure_table(rows)) + "\n")
        print(json.dumps(out["summary"], indent=1), file=sys.stderr)
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=None, help="output file (default: stdout)")
    ap.add_argument("--prototypes", default=",".join(PROTOTYPES))
    ap.add_argument("--grid", default=None, help="profile frequencies START:STOP:STEP or a list (default: the paper's 41)")
    ap.add_argument("--seconds", type=float, default=SECONDS, help="run length (s), default the paper's 25")
    ap.add_argument("--closure", metavar="FILE.json", default=None,
                    help="run the closure grid of the whole account instead (JSON, CSV and .md beside)")
    ap.add_argument("--speeds", default="3,5.96,7.65,10,15,20,25", help="--closure's crank speeds (rad/s)")
    ap.add_argument("--flow-figure", metavar="FILE.png", default=None,
                    help="draw the energy-flow figure instead (JSON beside)")
    args = ap.parse_args(argv)
    names = [s.strip() for s in args.prototypes.split(",") if s.strip()]
    if args.closure or args.flow_figure:
        return account_outputs(args, names)
    freqs = paper_frequencies() if args.grid is None else parse_freqs(args.grid)
    law = mo.LoadedSpeedLaw("motor")
    out = {
        "note": "Model estimates (softjet_env, docs/ENERGY.md), not measurements. Mass in the costs: M_th.",
        "seconds": args.seconds,
        "motor": {"torque_constant_N_m_per_A": law.motor.torque_constant, "resistance_ohm": law.motor.resistance,
                  "gear_ratio": law.motor.gear_ratio, "viscous_friction_N_m_s_per_rad": law.motor.viscous_friction},
        "prototypes": {},
    }
    total = len(names) * (len(freqs) + 3)
    with tqdm(total=total, desc="energy table", file=sys.stderr) as bar:
        for name in names:
            p = load_prototype(name)
            c = en.EnergyConstants.from_prototype(p)
            load = mo.ShellLoad(p)
            runs, speeds, cots = {}, [], []
            for f in freqs:
                r = simulate_reference(p, float(p.omega_for_pulse_rate(f)), args.seconds)
                runs[float(f)] = r
                w = en.window_energy(r.thrust, r.flow, r.water_volume, r.U, r.dt, c)
                speeds.append(r.mean_speed)
                cots.append(float(w.cost_of_transport(p.mass)))
                bar.update(1)
            k = int(np.argmax(speeds))
            f_opt = float(freqs[k])
            k_cot = int(np.argmin(cots))
            rows = {}
            for label, f in (("validation_low", VALIDATION[name][0]), ("validation_high", VALIDATION[name][1]),
                             ("speed_optimum", f_opt)):
                rows[label] = figures(p, f, c, load, law, args.seconds, run=runs.get(f))
                bar.update(1)
            out["prototypes"][name] = {
                "mass_kg": p.mass,
                "f_sync_pps": p.f_sync,
                "speed_optimum_pps": f_opt,
                "speed_optimum_m_per_s": speeds[k],
                "min_cost_of_transport_pps": float(freqs[k_cot]),
                "min_cost_of_transport_J_per_kg_m": cots[k_cot],
                "profile": {"pps": [float(f) for f in freqs], "mean_speed_m_per_s": speeds,
                            "cost_of_transport_J_per_kg_m": cots},
                "points": rows,
            }
    if args.json:
        atomic_write_json(args.json, out)
    else:
        json.dump(out, sys.stdout, indent=1, allow_nan=False,
                  default=lambda o: float(o) if math.isfinite(o) else None)
        sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
