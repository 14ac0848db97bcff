"""``softjet reproduce``: the paper's Figs 11-21 and a report checking its claims, from the model.

Writes into one folder: the PNG figures (names in :data:`softjet_env.paper.figures.FIGURE_FILES`), the
plotted data beside each (JSON), ``report.json`` and ``REPORT.md``. Every number in the report is
computed here; the only typed-in values are the paper's claims it is compared with
(:mod:`softjet_env.paper.protocol`, and each prototype file's ``[paper]`` table).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from ..atomic_files import atomic_savefig, atomic_write_json, atomic_write_text, check_output_dir
from ..physics.actuator import Actuator
from ..physics.energy import steady_cycles
from ..physics.reference import simulate_reference
from ..prototypes.prototype import available_prototypes, load_prototype
from . import figures
from .energy_flow import FLOW_FIGURE, FLOW_SPEEDS, flow_accounts, plot_energy_flow
from .figures import RIG_CABLES, RIG_RADIUS, even_section
from .performance_profile import profile_many
from .protocol import (
    FIG17_CYCLES,
    FIG17_OMEGA,
    FIG17_SECONDS,
    PAPER_CLAIMS,
    PAPER_LOW_FREQUENCY_SIGN,
    PHYSICS_DT,
    PROFILE_SECONDS,
    PUBLISHED,
    VALIDATION_SECONDS,
    check_frequencies,
    claim_of,
    paper_frequencies,
    quick_frequencies,
    validation_frequencies,
)

#: The readings compared in the claims table (docs/MODEL.md sections 3a-3b): column -> [model]
#: keys. The mean speed is the paper's 25 s run from rest unless the column says "steady".
READING_COLUMNS: dict[str, dict[str, str]] = {
    "default": {},
    "ratchet": {"reengagement": "ratchet"},
    "free refill": {"refill": "free"},
    "speed drop": {"loaded_speed": "drop"},
    "ratchet + free refill": {"reengagement": "ratchet", "refill": "free"},
    "steady": {"mean_speed": "steady"},
    "ratchet, steady": {"reengagement": "ratchet", "mean_speed": "steady"},
    "free refill, steady": {"refill": "free", "mean_speed": "steady"},
}
#: The columns of ``--quick``: those of the 25 s run (fixed-length runs, shortened with the rest of
#: the quick protocol). The steady columns run each vehicle to its converged cycle, whatever the
#: protocol's run length (up to two minutes of simulated time at 0.125 pps), so only the full
#: protocol has them.
QUICK_READING_COLUMNS: dict[str, dict[str, str]] = {
    c: m for c, m in READING_COLUMNS.items() if m.get("mean_speed") != "steady"}
#: Fig 13's claim is checked at this cable shortening (m): 40% of the rig's 25 mm radius.
RIG_CLAIM_SHORTENING = 0.010
#: Fig 6 (paper section 2): Prototype-1 and -2 swim slower at the higher of their two validation
#: frequencies ("a clear inverse correlation"), Prototype-3 faster ("the opposite way").
FIG6_FASTER_AT = {"prototype1": "lower", "prototype2": "lower", "prototype3": "higher"}
#: "Maximum at synchronization" holds when the profile's maximum lies within 25% of f_sync.
SYNC_TOLERANCE = 0.25
#: P3's test (paper section 5): 7.65 rad/s gives 1.13 pps; holds within 2%.
P3_TEST = (7.65, 1.13, 0.02)


def _steady_pulse_rate(p, omega: float, seconds: float = 12.0, dt: float = PHYSICS_DT) -> float:
    """Pulses per second at a held command (pps), from the times of the pulses after a 2 s spin-up
    (the first-order motor from rest, as in the environment): (n - 1) / (t_last - t_first)."""
    act = Actuator(p, 1)
    times = []
    count = 0
    for k in range(int(round(seconds / dt))):
        act.advance(omega, dt, 1)
        if act.pulses[0] > count:
            count = int(act.pulses[0])
            if (k + 1) * dt > 2.0:
                times.append((k + 1) * dt)
    return (len(times) - 1) / (times[-1] - times[0]) if len(times) >= 2 else 0.0


def rig_area_claim(eps: float = RIG_CLAIM_SHORTENING) -> tuple[bool, str, dict]:
    """Fig 13's "more cables ... not substantiated by a proportional increase of squeezed area":
    the area squeezed out at cable shortening ``eps`` (m) for the rig's 4, 5, 8 and 10 evenly spaced
    cables. Holds when it grows with the number of cables, but by less than their ratio."""
    squeezed = {}
    for k in RIG_CABLES:
        cs = even_section(RIG_RADIUS, k)
        squeezed[k] = cs.area_unstrained - float(cs.area(eps))
    vals = [squeezed[k] for k in RIG_CABLES]
    lo, hi = RIG_CABLES[0], RIG_CABLES[-1]
    ratio = squeezed[hi] / squeezed[lo]
    holds = all(b > a for a, b in zip(vals, vals[1:], strict=False)) and ratio < hi / lo
    text = (", ".join(f"{k}: {squeezed[k] * 1e6:.0f}" for k in RIG_CABLES) + f" mm^2 at {eps * 1e3:g} mm;"
            f" {hi} vs {lo} cables x{ratio:.2f} (cables x{hi / lo:g})")
    return holds, text, {str(k): v for k, v in squeezed.items()}


def _validation_means(p, fa: float, fb: float, seconds: float) -> tuple[float, float]:
    """Mean speeds (m/s) at the two validation frequencies under ``p``'s readings (mean_speed
    included; runs of ``seconds`` for the "run" reading)."""
    prof = profile_many([p], [fa, fb], seconds, progress=False, workers=1)[0]
    return float(prof.mean_speed[0]), float(prof.mean_speed[1])


def claims_by_reading(freqs, seconds: float, fig17_seconds: float, *, progress: bool = False,
                      columns: dict[str, dict[str, str]] | None = None) -> dict:
    """The paper's checkable claims under each reading: ``{"columns", "rows", "cells"}``, each cell
    ``{"holds": bool, "value": str}``. The profiles run on ``freqs`` (pps) for ``seconds`` (s)."""
    columns = READING_COLUMNS if columns is None else columns
    published = [load_prototype(n) for n in PUBLISHED]
    cells: dict[str, dict[str, dict]] = {}
    curves: dict[str, dict[str, dict]] = {}

    def put(row, col, holds, value):
        cells.setdefault(row, {})[col] = {"holds": bool(holds), "value": value}

    rig_holds, rig_text, _ = rig_area_claim()
    for col, model in columns.items():
        put("Fig 13: more cables squeeze more area, less than proportionally", col, rig_holds, rig_text)
        protos = [p.replace(model={**p.model, **model}) for p in published]
        profs = profile_many(protos, freqs, seconds, progress=progress)
        for p, prof in zip(protos, profs, strict=True):
            name = _base(p.name)
            curves.setdefault(name, {})[col] = {"frequencies_pps": prof.freqs.tolist(),
                                                "mean_speed_m_per_s": prof.mean_speed.tolist(),
                                                "f_sync_pps": p.f_sync}
            paper_vol = p.paper.get("max_ejected_volume_ml")
            if paper_vol:
                vol = p.max_ejected_volume
                put(f"{name}: max ejected volume {paper_vol * 1e6:.0f} mL", col,
                    abs(vol / paper_vol - 1.0) <= 0.01, f"{vol * 1e6:.1f} mL")
            lo, hi, claim = claim_of(name)
            branch = prof.branch(lo, hi)
            put(f"{name}: {claim} branch on {lo:g}-{hi:g} pps", col, branch == claim, branch)
            ratio = prof.argmax_frequency / p.f_sync
            put(f"{name}: maximum at f_sync ({p.f_sync:.3f} pps)", col, abs(ratio - 1.0) <= SYNC_TOLERANCE,
                f"{prof.argmax_frequency:.2f} pps ({ratio:.2f} f_sync)")
            local = prof.first_local_maximum()
            put(f"{name}: first local maximum at f_sync", col,
                local is not None and abs(local[0] / p.f_sync - 1.0) <= SYNC_TOLERANCE,
                "none (monotone)" if local is None else
                f"{local[0]:.3f} pps ({local[0] / p.f_sync:.2f} f_sync), {local[1] * 100:.2f} cm/s")
            fa, fb = sorted(validation_frequencies(p))[:2]
            va, vb = _validation_means(p, fa, fb, seconds)
            faster = "lower" if va > vb else "higher"
            put(f"{name}: faster at the {FIG6_FASTER_AT[name]} of {fa:g} / {fb:g} pps (Fig 6)", col,
                faster == FIG6_FASTER_AT[name], f"{va * 100:.2f} / {vb * 100:.2f} cm/s")
            f_min, v_min = prof.low_frequency_minimum()
            put(f"{name}: negative mean speed at low frequency", col, v_min < 0.0,
                f"{v_min * 100:.2f} cm/s at {f_min:.2f} pps")
        p3 = protos[2]
        omega, rate, tol = P3_TEST
        f = _steady_pulse_rate(p3, omega)
        put(f"prototype3: {omega} rad/s gives {rate} pps", col, abs(f / rate - 1.0) <= tol, f"{f:.3f} pps")
        r = simulate_reference(p3, FIG17_OMEGA, fig17_seconds, PHYSICS_DT)
        # whole cycles of the second half (past the spin-up): a window cut mid-cycle holds more
        # ingestions than expulsions and biases the impulse ratio (0.95 against 0.763 per cycle)
        cycles = steady_cycles(r.flow)
        late = slice(*cycles) if cycles is not None else slice(r.flow.size // 2, None)
        th, q = r.thrust[late], r.flow[late]
        out_i, in_i = float(np.clip(th, 0, None).sum()), float(-np.clip(th, None, 0).sum())
        put("Fig 17: expulsion impulse larger than ingestion", col, out_i > in_i,
            f"ingestion / expulsion {in_i / out_i:.2f}" if out_i > 0 else "no expulsion")
        q_out, q_in = float(q.max()), float(-q.min())
        put("Fig 17: inflow slower than outflow", col, q_in < q_out,
            f"in {q_in * 1e6:.0f}, out {q_out * 1e6:.0f} mL/s")
    return {"columns": list(columns), "rows": list(cells), "cells": cells, "profiles": curves,
            "frequencies_pps": [float(x) for x in freqs], "seconds": float(seconds),
            "column_readings": {c: dict(m) for c, m in columns.items()}}


#: The Fig 21 overlay of the readings, beside the figures of :data:`figures.FIGURE_FILES`.
READINGS_FIGURE = "fig21_readings.png"


def fig_readings(out_dir, table: dict) -> Path:
    """Fig 21 with the readings overlaid: mean speed against frequency, one panel per prototype,
    one line per reading (PNG and its data as JSON, both atomic)."""
    plt = figures._plt()
    names = list(table["profiles"])
    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names), 3.4), squeeze=False)
    for ax, name in zip(axes[0], names, strict=True):
        for col, curve in table["profiles"][name].items():
            ax.plot(curve["frequencies_pps"], np.asarray(curve["mean_speed_m_per_s"]) * 100, marker=".", label=col)
        ax.axvline(next(iter(table["profiles"][name].values()))["f_sync_pps"], ls=":", color="k", lw=0.8)
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_title(name)
        ax.set_xlabel("frequency (pps, nominal)")
        ax.set_ylabel("mean speed (cm/s)")
    axes[0][0].legend(fontsize=7)
    png = Path(out_dir) / READINGS_FIGURE
    atomic_savefig(fig, png, dpi=figures.DPI, bbox_inches="tight")
    plt.close(fig)
    atomic_write_json(png.with_suffix(".json"), table["profiles"])
    return png


def render_claims_table(table: dict) -> list[str]:
    """The claims-by-reading table as Markdown lines."""
    cols = table["columns"]
    lines = ["## Claims by reading (docs/MODEL.md section 3a)", "",
             f"Profiles on {len(table['frequencies_pps'])} frequencies, {table['seconds']:g} s runs."
             " Each cell: holds or **fails**, with the model's number.", "",
             "| claim | " + " | ".join(cols) + " |", "|---|" + "---|" * len(cols)]
    for row in table["rows"]:
        cells = table["cells"][row]
        lines.append(f"| {row} | " + " | ".join(
            ("holds" if cells[c]["holds"] else "**fails**") + f" ({cells[c]['value']})" for c in cols) + " |")
    lines += ["", "Columns: the [model] readings of docs/MODEL.md sections 3a-3b; \"steady\" columns"
              " report the steady cycle average instead of the 25 s run from rest (the Fig 17 rows do"
              " not depend on it). \"First local maximum\" is the lowest-frequency interior peak (under the"
              " ratchet, the synchronization peak before the drop to one pulse every two revolutions)."
              " The Fig 6 rows compare the model's mean speeds at the two validation frequencies with"
              " the ordering the paper reports for its experiments (no values are printed in the paper).", "",
              f"![Fig 21 by reading]({READINGS_FIGURE})", ""]
    return lines


def calibrated_name(name: str) -> str:
    return f"{name}-calibrated"


def _base(name: str) -> str:
    return name.removesuffix("-calibrated")


def _validation_run(p, f, seconds):
    omega = float(p.omega_for_pulse_rate(f))
    r = simulate_reference(p, omega, seconds, PHYSICS_DT)
    end = int(np.searchsorted(r.x, figures.TANK_LENGTH)) + 1
    end = min(end, r.t.size)
    return f, omega, r.t[:end], r.U[:end]


def _sign(v: float, scale: float) -> str:
    if abs(v) <= 1e-9 * max(scale, 1e-12):
        return "zero"
    return "negative" if v < 0 else "positive"


def prototype_report(p, prof, label: str) -> dict:
    """The per-prototype rows of the report, all computed from ``p`` and its profile."""
    base = _base(p.name)
    lo, hi, claim = claim_of(base)
    f_min, v_min = prof.low_frequency_minimum()
    branch = prof.branch(lo, hi)
    paper_vol = p.paper.get("max_ejected_volume_ml")
    vol = p.max_ejected_volume
    out = {
        "prototype": p.name,
        "parameters": label,
        "V_e_m_per_s2": p.v_e,
        "C_s": p.c_s,
        "C_tau": p.c_tau,
        "argmax_frequency_pps": prof.argmax_frequency,
        "max_mean_speed_m_per_s": prof.max_speed,
        "f_sync_pps": p.f_sync,
        "argmax_over_f_sync": prof.argmax_frequency / p.f_sync,
        "interior_maximum": bool(0 < prof.argmax_index < prof.freqs.size - 1),
        "tested_range_pps": [lo, hi],
        "tested_range_branch": branch,
        "paper_branch": claim,
        "branch_claim_holds": branch == claim,
        "motor_range_pps": list(p.motor_range_pps) if p.motor_range_pps else None,
        "low_frequency_minimum": {
            "frequency_pps": f_min,
            "mean_speed_m_per_s": v_min,
            "sign": _sign(v_min, prof.max_speed),
            "paper_sign": PAPER_LOW_FREQUENCY_SIGN,
            "claim_holds": v_min < 0.0,
        },
        "max_ejected_volume_mL": vol * 1e6,
        "paper_max_ejected_volume_mL": None if paper_vol is None else paper_vol * 1e6,
        "ejected_volume_relative_error": None if paper_vol is None else vol / paper_vol - 1.0,
        "profile_wall_time_s": prof.wall_time,
    }
    return out


def reproduce(out_dir="reproduction", *, quick: bool = False, progress: bool = True,
              log=print, profile_freqs=None, profile_seconds: float | None = None,
              validation_seconds: float | None = None, fig17_seconds: float | None = None) -> dict:
    """Compute everything and write the figures, report.json and REPORT.md into ``out_dir``.

    The protocol is the paper's (:mod:`softjet_env.paper.protocol`), or its ``quick`` reduction;
    ``profile_freqs`` (pps), ``profile_seconds``, ``validation_seconds`` and ``fig17_seconds`` (s)
    override single settings of it (for tests; report.json records what was run). The claims table
    has every column of :data:`READING_COLUMNS` in the full protocol (unchanged by ``quick``), and
    the columns of :data:`QUICK_READING_COLUMNS` (no steady columns) under ``quick``.
    """
    t_start = time.perf_counter()
    out = check_output_dir(out_dir, key="--out")
    out.mkdir(parents=True, exist_ok=True)
    published = [load_prototype(n) for n in PUBLISHED]
    known = set(available_prototypes())
    calibrated = [load_prototype(calibrated_name(n)) for n in PUBLISHED if calibrated_name(n) in known]
    sets = [("published", p) for p in published] + [("calibrated (ours)", p) for p in calibrated]
    p3 = published[2]
    files = {}

    log("figures 11-13, 15-16: cross-sections")
    files["rig_area"], _ = figures.fig_rig_area(out)
    files["rig_sections"], _ = figures.fig_rig_sections(out)
    files["p3_sections"], _ = figures.fig_p3_sections(out, p3)
    files["p3_area"], _ = figures.fig_p3_area(out, p3)

    log(f"figure 17: {p3.name} at {FIG17_OMEGA} rad/s (reference integrator)")
    mode = "quick" if quick else "full"
    r17 = simulate_reference(p3, FIG17_OMEGA, fig17_seconds or FIG17_SECONDS[mode], PHYSICS_DT)
    period = r17.duration / max(r17.pulses, 1)
    window = (max(0.0, r17.duration - FIG17_CYCLES * period), r17.duration)
    files["p3_jet"], d17 = figures.fig_p3_jet(out, p3, r17, window, FIG17_OMEGA)

    log("figures 18-20: validation speed traces (reference integrator)")
    seconds_val = validation_seconds or VALIDATION_SECONDS[mode]
    traces: dict = {}
    for label, p in sets:
        traces.setdefault(_base(p.name), {})[label] = [
            _validation_run(p, f, seconds_val) for f in validation_frequencies(p)]
    files["validation"], _ = figures.fig_validation(out, traces)

    freqs = quick_frequencies() if quick else paper_frequencies()
    if profile_freqs is not None:
        freqs = check_frequencies(profile_freqs)
    seconds = profile_seconds or PROFILE_SECONDS[mode]
    log(f"figure 21: profile, {len(sets)} prototypes x {freqs.size} frequencies x {seconds:g} s"
        " on BatchSimulator (one batch per prototype)")
    profs = profile_many([p for _, p in sets], freqs, seconds, progress=progress)
    by_name: dict = {}
    rows = []
    for (label, p), prof in zip(sets, profs, strict=True):
        by_name.setdefault(_base(p.name), {})[label] = prof
        rows.append(prototype_report(p, prof, label))
    files["profile"], _ = figures.fig_profile(out, by_name, PAPER_CLAIMS)

    columns = QUICK_READING_COLUMNS if quick else READING_COLUMNS
    log(f"claims by reading: {len(columns)} readings x {len(published)} prototypes x"
        f" {freqs.size} frequencies")
    claims = claims_by_reading(freqs, seconds, fig17_seconds or FIG17_SECONDS[mode], progress=progress,
                               columns=columns)
    files["readings"] = fig_readings(out, claims)

    log("energy flow: the whole account per steady cycle at 5.96, 7.65 and 15 rad/s (motor reading)")
    flow = flow_accounts(published, FLOW_SPEEDS, seconds=10.0 if quick else 25.0)
    files["energy_flow"], _ = plot_energy_flow(flow, out / FLOW_FIGURE)

    fig17 = {
        "crank_speed_rad_per_s": FIG17_OMEGA,
        "pulse_rate_pps": r17.pulse_rate,
        "window_s": list(window),
        "expulsion_impulse_Ns": float(np.sum(np.clip(np.asarray(d17["thrust_N"]), 0, None)) * PHYSICS_DT),
        "ingestion_impulse_Ns": float(np.sum(np.clip(np.asarray(d17["thrust_N"]), None, 0)) * PHYSICS_DT),
        "peak_outflow_m3_per_s": float(np.max(d17["flow_m3_per_s"])),
        "peak_inflow_m3_per_s": float(-np.min(d17["flow_m3_per_s"])),
    }
    report = {
        "quick": quick,
        "profile_protocol": {"frequencies_pps": freqs.tolist(), "seconds": seconds,
                             "physics_dt_s": PHYSICS_DT, "runs": len(sets) * int(freqs.size),
                             "wall_time_s": profs[0].wall_time if profs else 0.0},
        "prototypes": rows,
        "fig17": fig17,
        "claims_by_reading": claims,
        "figures": {k: v.name for k, v in files.items()},
        "wall_time_s": time.perf_counter() - t_start,
    }
    atomic_write_json(out / "report.json", report)
    atomic_write_text(out / "REPORT.md", render_markdown(report))
    log(f"wrote {out / 'REPORT.md'}, report.json and {len(files)} figures in"
        f" {report['wall_time_s']:.1f} s")
    return report


def _fmt(v, spec=".3f"):
    if v is None:
        return "-"
    if isinstance(v, float) and not math.isfinite(v):
        return "-"
    return format(v, spec)


def render_markdown(report: dict) -> str:
    fig = report["figures"]
    proto = report["profile_protocol"]
    lines = ["# Reproduction of Giorgio-Serchi et al., Figs 11-21", ""]
    if report["quick"]:
        lines += ["**Quick mode** (reduced sweep and shorter runs, no steady columns in the claims"
                  " table): numbers below are NOT the paper's protocol; run `softjet reproduce` without"
                  " `--quick` for them.", ""]
    lines += [
        "Generated by `softjet reproduce`. Every number here is computed by the model"
        " (docs/MODEL.md); the paper's claims are quoted beside them. Rows marked *calibrated"
        " (ours)* use the `-calibrated` prototype files, whose V_e was chosen by our calibration"
        " procedure (docs/REPRODUCTION.md), not by the paper.",
        "",
        f"Profile protocol: {len(proto['frequencies_pps'])} frequencies from"
        f" {proto['frequencies_pps'][0]:g} to {proto['frequencies_pps'][-1]:g} pps, {proto['seconds']:g} s"
        f" runs from rest, physics step {proto['physics_dt_s'] * 1e3:g} ms, {proto['runs']} runs on"
        f" BatchSimulator in {proto['wall_time_s']:.1f} s wall time.",
        "",
        "## Claims, per prototype",
        "",
        "| prototype | parameters | V_e (m/s^2) | max at (pps) | f_sync (pps) | tested range (pps) |"
        " branch (model) | paper | holds | low-f minimum (pps, mm/s) | sign (paper: negative) |"
        " max ejected volume (mL) | paper (mL) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in report["prototypes"]:
        lm = r["low_frequency_minimum"]
        lo, hi = r["tested_range_pps"]
        lines.append(
            f"| {r['prototype']} | {r['parameters']} | {r['V_e_m_per_s2']:.4g} |"
            f" {r['argmax_frequency_pps']:.3f}{'' if r['interior_maximum'] else ' (grid end)'} |"
            f" {r['f_sync_pps']:.3f} | {lo:g}-{hi:g} | {r['tested_range_branch']} | {r['paper_branch']} |"
            f" {'yes' if r['branch_claim_holds'] else '**no**'} |"
            f" {lm['frequency_pps']:.3f}, {lm['mean_speed_m_per_s'] * 1e3:.2f} |"
            f" {lm['sign']}{'' if lm['claim_holds'] else ' (**claim fails**)'} |"
            f" {r['max_ejected_volume_mL']:.1f} | {_fmt(r['paper_max_ejected_volume_mL'], '.0f')} |")
    lines += ["", "## What holds and what does not", ""]
    for r in report["prototypes"]:
        lo, hi = r["tested_range_pps"]
        lm = r["low_frequency_minimum"]
        verdict = "holds" if r["branch_claim_holds"] else "does NOT hold"
        where = ("an interior maximum" if r["interior_maximum"]
                 else "no interior maximum on the grid (largest at its end)")
        lines.append(
            f"* **{r['prototype']}** ({r['parameters']}): {where} at {r['argmax_frequency_pps']:.3f} pps,"
            f" {r['argmax_over_f_sync']:.2f} x f_sync; the paper's claim that {lo:g}-{hi:g} pps lies on"
            f" the {r['paper_branch']} branch {verdict} (model: {r['tested_range_branch']}). The"
            f" low-frequency minimum is {lm['mean_speed_m_per_s'] * 1e3:.2f} mm/s at"
            f" {lm['frequency_pps']:.3f} pps, {lm['sign']}: the paper's negative mean speed at very"
            f" low frequency {'holds' if lm['claim_holds'] else 'does NOT hold'}.")
    f17 = report["fig17"]
    if "claims_by_reading" in report:
        lines += [""] + render_claims_table(report["claims_by_reading"])
    lines += [
        "",
        "## Figures",
        "",
        "### Test rig: area against cable shortening (Fig 13) and drawn sections (Figs 11-12)",
        "", f"![Fig 13]({fig['rig_area']})", "", f"![Figs 11-12]({fig['rig_sections']})", "",
        "### Prototype-3's sections (Fig 15) and their areas (Fig 16)",
        "", f"![Fig 15]({fig['p3_sections']})", "", f"![Fig 16]({fig['p3_area']})", "",
        f"### Prototype-3 at {f17['crank_speed_rad_per_s']} rad/s (Fig 17)",
        "",
        f"Pulse rate {f17['pulse_rate_pps']:.3f} pps over the run. Over the"
        f" {f17['window_s'][1] - f17['window_s'][0]:.2f} s shown: expulsion impulse"
        f" {f17['expulsion_impulse_Ns'] * 1e3:.2f} mN s, ingestion impulse"
        f" {f17['ingestion_impulse_Ns'] * 1e3:.2f} mN s (paper: the expulsion impulse is larger);"
        f" peak outflow {f17['peak_outflow_m3_per_s'] * 1e6:.0f} mL/s, peak inflow"
        f" {f17['peak_inflow_m3_per_s'] * 1e6:.0f} mL/s.",
        "", f"![Fig 17]({fig['p3_jet']})", "",
        "### Validation speed traces (Figs 18-20)",
        "", f"![Figs 18-20]({fig['validation']})", "",
        "### Performance profile (Fig 21)",
        "", f"![Fig 21]({fig['profile']})", "",
    ]
    if "energy_flow" in fig:  # not in the paper: where the energy goes (docs/ENERGY.md section 8)
        lines += ["### Where the energy goes (not in the paper)", "",
                  "The whole energy account per steady cycle under the motor reading, at 5.96, 7.65 and"
                  " 15 rad/s (model estimates, docs/ENERGY.md section 8).", "",
                  f"![Energy flow]({fig['energy_flow']})", ""]
    lines += [
        "The plotted data of every figure is in the JSON file of the same name.", "",
    ]
    return "\n".join(lines)
