"""Where the energy goes: the whole account per steady cycle (docs/ENERGY.md section 8), its
closure over crank speeds x prototypes x readings x simulators, and the energy-flow figure.

* :func:`flow_accounts`: the steady-cycle account (``energy.cycle_account``) of each prototype at
  three crank speeds under the motor reading (``loaded_speed="motor"``: the battery is then in the
  account), from the reference integrator.
* :func:`plot_energy_flow`: one stacked bar per prototype and crank speed, the electrical input
  split into winding and friction losses, the drive mismatch, the model defects, the wake, drag and
  the mass-flux terms (per cycle, in mJ), PNG with its JSON beside it (``softjet profile --energy
  --plot``, ``softjet reproduce``).
* :func:`closure_case` / :func:`closure_grid`: one run's closure, and the grid of
  eval/energy_table.py ``--closure``.
"""

from __future__ import annotations

import itertools
from pathlib import Path

from ..atomic_files import atomic_savefig, atomic_write_json
from ..errors import ParameterError
from ..physics import energy as en
from ..physics import motor as mo
from ..physics.free_hull import FreeHull
from ..physics.hull import SurgeHull
from ..physics.reference import simulate_reference
from ..prototypes import load_prototype
from ..prototypes.prototype import Prototype
from ..sim.energy_runs import account_hull, record_series
from ..sim.free_body import FreeBodyPhysics
from ..sim.single import MujocoSimulator

#: The crank speeds (rad/s) of the figure: P3's two validation tests and a fast crank
#: (issue 26's 5.96, 7.65 and 15 rad/s).
FLOW_SPEEDS = (5.96, 7.65, 15.0)
#: The figure's file name in a reproduction folder.
FLOW_FIGURE = "energy_flow.png"
#: The simulators of the closure: the reference integrator, SoftJet-v0's and SoftJet3D-v0's.
SIMULATORS = ("reference", "mujoco", "softjet3d", "crank")
#: The readings of the closure grid: (loaded_speed, refill, added_mass).
READINGS = tuple(itertools.product(("ratio", "drop", "motor"), ("held", "free"), ("constant", "shape")))

#: The figure's sinks, in stacking order, with their labels.
SINKS = (
    ("winding_loss", "winding R i^2"),
    ("friction_loss", "motor friction"),
    ("drive_mismatch", "drive mismatch"),
    ("constraint_work", "kinematic constraint"),
    ("impulsive_work", "flow jumps"),
    ("wake", "wake (jet left behind)"),
    ("drag", "drag"),
    ("mass_flux", "mass flux + added-mass rate"),
    ("rest", "stores + kinetic change + residual"),
)


def _prototype(p) -> Prototype:
    return load_prototype(p) if isinstance(p, str) else p


def flow_accounts(prototypes, speeds=FLOW_SPEEDS, *, seconds: float = 25.0, loaded_speed: str = "motor",
                  progress=None) -> dict:
    """{prototype name: {crank speed: cycle account dict}} (J per run window; ``per_cycle`` keys in
    J per cycle), from ``simulate_reference`` runs of ``seconds`` (s) at each free crank speed (rad/s)
    under ``loaded_speed``. ``progress``: a callable called after each run (e.g. a tqdm update)."""
    out: dict = {}
    for proto in prototypes:
        p = _prototype(proto)
        row = {}
        for w in speeds:
            r = simulate_reference(p, float(w), seconds, loaded_speed=loaded_speed)
            acc = en.cycle_account(p, r.series())
            if acc is not None:
                d = acc.to_dict()
                d["per_cycle_J"] = {k: float(v) / acc.cycles for k, v in acc.sinks.items()}
                d["per_cycle_J"]["input"] = acc.input / acc.cycles
                d["crank_speed_rad_per_s"] = float(w)
                row[f"{float(w):g}"] = d
            if progress is not None:
                progress()
        out[p.name] = row
    return {"loaded_speed": loaded_speed, "seconds": seconds, "prototypes": out}


def _stack(per_cycle: dict) -> dict[str, float]:
    """The figure's sinks (J per cycle) from a per-cycle account: the small stores, the kinetic
    change and the residual together as "rest"."""
    d = dict(per_cycle)
    out = {k: d.get(k, 0.0) for k, _ in SINKS if k not in ("mass_flux", "rest")}
    out["mass_flux"] = d.get("mass_flux", 0.0) + d.get("added_mass_flux", 0.0)
    out["rest"] = d["input"] - sum(out.values())
    return out


def plot_energy_flow(data: dict, png) -> tuple[Path, Path]:
    """The stacked-bar figure of :func:`flow_accounts`' ``data`` (mJ per cycle; bars above zero
    for the sinks, below for energy the kinematics injects, a black tick at the input), written to
    ``png`` with ``data`` as JSON beside it (same stem), both atomically. Returns the two paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    png = Path(png)
    names = list(data["prototypes"])
    if not names:
        raise ParameterError("data", "holds no prototype")
    fig, axes = plt.subplots(1, len(names), figsize=(4.0 * len(names) + 1.8, 4.2), squeeze=False, sharey=False)
    colors = plt.get_cmap("tab10").colors
    for ax, name in zip(axes[0], names, strict=True):
        cases = data["prototypes"][name]
        labels = list(cases)
        for i, key in enumerate(labels):
            st = _stack(cases[key]["per_cycle_J"])
            up = down = 0.0
            for k, (sink, label) in enumerate(SINKS):
                v = st[sink] * 1e3
                base = up if v >= 0 else down
                ax.bar(i, v, bottom=base, color=colors[k % len(colors)], width=0.6,
                       label=label if (ax is axes[0][0] and i == 0) else None)
                if v >= 0:
                    up += v
                else:
                    down += v
            ax.plot([i - 0.35, i + 0.35], [cases[key]["per_cycle_J"]["input"] * 1e3] * 2, color="k", lw=2)
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_xticks(range(len(labels)), [f"{k} rad/s" for k in labels])
        ax.set_title(name)
        ax.set_ylabel("energy per cycle (mJ)")
        ax.grid(axis="y", alpha=0.3)
    handles, lbls = axes[0][0].get_legend_handles_labels()
    handles.append(plt.Line2D([], [], color="k", lw=2))
    lbls.append("electrical input")
    fig.legend(handles, lbls, loc="center right", fontsize=7)
    fig.suptitle(f"Where the energy goes (loaded_speed={data['loaded_speed']!r}, steady cycles,"
                 " docs/ENERGY.md section 8)", fontsize=9)
    fig.tight_layout(rect=(0, 0, 0.8, 0.95))
    atomic_savefig(fig, png, dpi=110)
    plt.close(fig)
    js = png.with_suffix(".json")
    atomic_write_json(js, data)
    return png, js


# -- closure over the grid ---------------------------------------------------------------------
def closure_case(prototype, simulator: str, omega: float, *, loaded_speed: str = "ratio", refill: str = "held",
                 added_mass: str = "constant", seconds: float = 25.0, dt: float = 1e-3) -> dict:
    """One run's steady-cycle account (``energy.cycle_account``) as a dict: ``simulator`` one of
    :data:`SIMULATORS` (``"crank"``: ``motor.simulate_crank``, no hull, its motor law for
    ``loaded_speed="motor"`` and C_tau otherwise, refill held), at the free crank speed ``omega``
    (rad/s). Adds ``relative_residual``, the model defects over the input, and the case's keys."""
    p = _prototype(prototype)
    if simulator not in SIMULATORS:
        raise ParameterError("simulator", f"must be one of {', '.join(SIMULATORS)}, got {simulator!r}")
    readings = dict(loaded_speed=loaded_speed, refill=refill)
    if simulator == "reference":
        hull = SurgeHull.from_prototype(p, added_mass_law=added_mass)
        r = simulate_reference(p, omega, seconds, dt, hull=hull, **readings)
        acc = en.cycle_account(p, r.series(), hull=hull)
    elif simulator == "crank":
        load = mo.ShellLoad(p)
        law = mo.LoadedSpeedLaw("motor", motor=mo.prototype_motor(p)) if loaded_speed == "motor" else mo.LoadedSpeedLaw("c_tau")
        run = mo.simulate_crank(p, omega, seconds, min(dt, 2e-4), law=law, load=load)
        acc = en.cycle_account(p, en.crank_series(run, load), load=load)
    else:
        sim = (MujocoSimulator(p, physics_dt=dt, added_mass_law=added_mass, **readings) if simulator == "mujoco"
               else FreeBodyPhysics(p, physics_dt=dt, hull=FreeHull.from_prototype(p, added_mass_law=added_mass),
                                    **readings))
        acc = en.cycle_account(p, record_series(sim, omega, seconds), hull=account_hull(sim))
    row = {"prototype": p.name, "simulator": simulator, "crank_speed_rad_per_s": float(omega),
           "loaded_speed": loaded_speed, "refill": refill, "added_mass": added_mass}
    if acc is None:
        row.update(cycles=0, relative_residual=None)
        return row
    row.update(acc.to_dict())
    inp = acc.input
    if inp == 0.0:  # nothing entered (a stalled or idle crank): no relative figures
        row.update(relative_residual=None, relative_defects=None)
        return row
    row["relative_residual"] = acc.relative_residual
    row["relative_defects"] = {
        "drive_mismatch": acc.drive_mismatch / inp, "constraint_work_slack": acc.constraint_work_slack / inp,
        "constraint_work_taut": acc.constraint_work_taut / inp, "impulsive_work": acc.impulsive_work / inp,
        "model_defect": acc.model_defect / inp}
    return row


def closure_grid(prototypes, speeds, *, simulators=SIMULATORS, readings=READINGS, seconds: float = 25.0,
                 progress=None) -> list[dict]:
    """:func:`closure_case` over prototypes x crank speeds (rad/s) x readings x simulators (the
    ``"crank"`` simulator once per prototype and speed for each loaded_speed ``ratio``/``motor``:
    it has no hull and no refill or drop reading). ``progress``: called after each run."""
    rows = []
    for proto in prototypes:
        p = _prototype(proto)
        for w in speeds:
            for sim in simulators:
                cases = ([(ls, "held", "constant") for ls in ("ratio", "motor")] if sim == "crank" else readings)
                for ls, refill, am in cases:
                    rows.append(closure_case(p, sim, float(w), loaded_speed=ls, refill=refill, added_mass=am,
                                             seconds=seconds))
                    if progress is not None:
                        progress()
    return rows


def closure_of(row: dict) -> float | None:
    """A row's closure measure: |residual| over the electrical input under the motor reading (the
    battery is in the account); over the gross input otherwise (the shaft work plus what the model
    defects inject: under the kinematic readings at fast cranks the flow's jumps supply most of the
    jet's energy and the shaft work can be 0). None without whole cycles."""
    if not row.get("cycles"):
        return None
    if row["loaded_speed"] == "motor":
        return row["relative_residual"]
    return row["gross_relative_residual"]


def _defect_of(row: dict) -> float:
    """The model defect over the gross input (-)."""
    return row["model_defect_J"] / row["gross_input_J"]


_KEYS = ("prototype", "simulator", "crank_speed_rad_per_s", "loaded_speed", "refill", "added_mass")


def closure_summary(rows: list[dict]) -> dict:
    """The largest closure measure (:func:`closure_of`) over ``rows`` and its case, the largest
    residual over the electrical input (motor reading) and over the shaft work (kinematic
    readings, where it is not 0), and the largest model defect over the gross input."""
    ok = [r for r in rows if closure_of(r) is not None]
    out: dict = {"cases": len(rows), "cases_with_cycles": len(ok)}
    if not ok:
        return out
    worst = max(ok, key=closure_of)
    out.update(max_closure=closure_of(worst), max_closure_case={k: worst[k] for k in _KEYS})
    motor = [r for r in ok if r["loaded_speed"] == "motor"]
    if motor:
        m = max(motor, key=lambda r: r["relative_residual"])
        out.update(max_residual_over_electrical=m["relative_residual"],
                   max_residual_over_electrical_case={k: m[k] for k in _KEYS})
    shaft = [r for r in ok if r["loaded_speed"] != "motor" and r.get("relative_residual") is not None]
    if shaft:
        k = max(shaft, key=lambda r: r["relative_residual"])
        out.update(max_residual_over_shaft_work=k["relative_residual"],
                   max_residual_over_shaft_work_case={key: k[key] for key in _KEYS},
                   its_shaft_work_over_jet_energy=k["input_J"] / (k["jet_out_J"] + k["jet_in_J"]))
    out["zero_shaft_work_cases"] = sum(1 for r in ok if r["loaded_speed"] != "motor" and r["input_J"] == 0.0)
    d = max(ok, key=lambda r: abs(_defect_of(r)))
    out.update(max_model_defect_over_gross_input=_defect_of(d), max_model_defect_case={k: d[k] for k in _KEYS})
    out["max_event_sampling_over_gross_input"] = max(abs(r["event_sampling_J"]) / r["gross_input_J"] for r in ok)
    return out


def closure_table(rows: list[dict]) -> list[str]:
    """Markdown: the largest closure measure (:func:`closure_of`) per prototype x crank speed over
    the readings, one column per simulator, and the largest model defect over the gross input."""
    sims = [s for s in SIMULATORS if any(r["simulator"] == s for r in rows)]
    protos = list(dict.fromkeys(r["prototype"] for r in rows))
    speeds = sorted({r["crank_speed_rad_per_s"] for r in rows})
    lines = ["| P | omega (rad/s) | " + " | ".join(sims) + " | largest model defect / gross input |",
             "|---|---|" + "---|" * len(sims) + "---|"]
    for p in protos:
        for w in speeds:
            cells, defects = [], []
            for s in sims:
                sel = [r for r in rows if r["prototype"] == p and r["crank_speed_rad_per_s"] == w
                       and r["simulator"] == s and closure_of(r) is not None]
                cells.append(f"{max(closure_of(r) for r in sel):.1e}" if sel else "-")
                defects += [_defect_of(r) for r in sel]
            d = max(defects, key=abs) if defects else None
            lines.append(f"| {p} | {w:g} | " + " | ".join(cells) + f" | {'-' if d is None else f'{d:+.3f}'} |")
    return lines


__all__ = ["FLOW_FIGURE", "FLOW_SPEEDS", "READINGS", "SIMULATORS", "closure_case", "closure_grid",
           "closure_of", "closure_summary", "closure_table", "flow_accounts", "plot_energy_flow"]
