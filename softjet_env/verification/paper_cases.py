"""The paper's side of ``softjet verify`` (docs/VERIFICATION.md): the rig's areas of Fig 13, the
stroke ratio of each prototype's pulses against the formation number, and the paper's claims
(Figs 6, 13, 17-21) under the model's readings.

The claims are the reproduction's (:func:`softjet_env.paper.reproduce.claims_by_reading`, the
protocol of :mod:`softjet_env.paper.protocol`); this module only says, for each, the reading under
which the model reproduces it (:data:`CLAIM_READINGS`) and turns the table into rows.
"""

from __future__ import annotations

import math

import numpy as np

from ..paper.figures import RIG_CABLES, RIG_RADIUS, VALID_FRACTION, even_section
from ..paper.protocol import (
    FIG17_SECONDS,
    PAPER_SECONDS,
    PUBLISHED,
    paper_frequencies,
    validation_frequencies,
)
from ..paper.reproduce import READING_COLUMNS, claims_by_reading, rig_area_claim
from ..physics.actuator import Actuator
from ..physics.jet import FORMATION_NUMBER, stroke_ratio
from ..prototypes.prototype import load_prototype
from ..sim.protocol import ShellState
from .closed_forms import even_section_area
from .result import CaseResult, ClaimResult, error_of

#: The readings the full catalogue runs the claims under (columns of READING_COLUMNS).
CLAIM_COLUMNS = ("default", "ratchet", "free refill", "speed drop")
#: Under which reading the model reproduces each claim (a row of the claims table whose label
#: contains the key; the first key that matches): a column, a {prototype: column} map, or None
#: when no reading reproduces it (docs/VERIFICATION.md gives the reasons). Other rows: "default".
CLAIM_READINGS: tuple[tuple[str, object], ...] = (
    ("first local maximum at f_sync", {"prototype1": "default", "prototype2": "ratchet", "prototype3": "ratchet"}),
    ("negative mean speed at low frequency", "free refill"),
    ("falling branch", None),
    ("maximum at f_sync", None),
    ("faster at the lower", None),
    ("inflow slower than outflow", None),
)
#: The physics step (s) and run length (s) of the stroke-ratio runs (actuator alone: the pulses
#: do not depend on the hull).
STROKE_DT, STROKE_SECONDS = 1e-3, 10.0


def claim_reading(row: str) -> str | None:
    """The reading that reproduces the claim of table row ``row`` (:data:`CLAIM_READINGS`)."""
    for key, reading in CLAIM_READINGS:
        if key in row:
            if isinstance(reading, dict):
                return reading.get(row.split(":", 1)[0], "default")
            return reading
    return "default"


def run_claims(quick: bool = False) -> list[ClaimResult]:
    """The paper's claims under the readings of :data:`CLAIM_COLUMNS`, on the paper's protocol
    (41 frequencies, 25 s runs; about 40 s on two cores). ``quick``: none (the claims need the full
    profiles; the quick catalogue has the cheap paper cases only)."""
    if quick:
        return []
    columns = {c: READING_COLUMNS[c] for c in CLAIM_COLUMNS}
    table = claims_by_reading(paper_frequencies(), PAPER_SECONDS, FIG17_SECONDS["full"], columns=columns)
    out = []
    for row in table["rows"]:
        reading = claim_reading(row)
        out.append(ClaimResult(row, "Giorgio-Serchi et al., section 4.3, Figs 6, 13, 17, 21 (docs/REPRODUCTION.md)",
                               table["cells"][row], reading, dict(columns.get(reading, {})) if reading else {}))
    return out


# -- cases ---------------------------------------------------------------------------------------
def rig_area(quick: bool) -> CaseResult:
    """Fig 13's sections: 4, 5, 8 and 10 cables pulled evenly from the centre of the rig's 25 mm
    section, up to 40% of R; the model's area (eqs 1-4, physics/geometry.py) against the closed
    form of the k-lobed section (:func:`~.closed_forms.even_section_area`)."""
    shortenings = np.linspace(0.0, VALID_FRACTION * RIG_RADIUS, 11 if quick else 41)
    worst, curves = 0.0, {}
    for k in RIG_CABLES:
        cs = even_section(RIG_RADIUS, k)
        model = np.asarray(cs.area(shortenings), float)
        exact = np.array([even_section_area(RIG_RADIUS, k, float(e)) for e in shortenings])
        worst = max(worst, float(np.max(np.abs(model / exact - 1.0))))
        curves[k] = (model, exact)
    return CaseResult(
        "fig13_rig_area", "rig section R = 25 mm, 4/5/8/10 cables pulled from the centre, shortening 0-10 mm"
        " (40% of R): largest |A_model / A_exact - 1|",
        "the k-lobed section's closed form: k-gon of circumradius R - eps plus k circular segments of"
        " arc 2 pi R / k (paper eqs 1-4, Fig 13; docs/VERIFICATION.md)", "-", 0.0, worst, worst, 1e-9,
        False, None,
        dict(x=(shortenings * 1e3).tolist(), y=(curves[4][0] * 1e6).tolist(),
             native_y=(curves[4][1] * 1e6).tolist(), native_label="closed form (4 cables)",
             x_label="cable shortening (mm)", y_label="4-cable section area (mm^2)"))


def rig_cables(quick: bool) -> CaseResult:
    """Fig 13's finding: more cables squeeze more area, but less than in proportion to their
    number; the 10-cable over the 4-cable squeezed area at 10 mm, below the cables' ratio 2.5."""
    holds, text, squeezed = rig_area_claim()
    lo, hi = RIG_CABLES[0], RIG_CABLES[-1]
    ratio = squeezed[str(hi)] / squeezed[str(lo)]
    grows = all(squeezed[str(b)] > squeezed[str(a)] for a, b in zip(RIG_CABLES, RIG_CABLES[1:], strict=False))
    return CaseResult(
        "fig13_cables", f"squeezed area at 10 mm, {hi} over {lo} cables ({text}); grows with the cables:"
        f" {'yes' if grows else 'NO'}", "the paper, section 3.1 and Fig 13: \"not substantiated by a"
        " proportional increase of squeezed area\"", "-", hi / lo, ratio,
        error_of(ratio, hi / lo, False) if grows else math.inf, 0.0, False, None, bound="below")


def stroke_ratios(freqs_by_prototype: dict | None = None) -> list[dict]:
    """L/D of the last pulse after :data:`STROKE_SECONDS` at each prototype's validation
    frequencies (Figs 18-20; P3's 1.13 pps is 7.65 rad/s), beside the formation number: rows
    {prototype, frequency_pps, crank_speed_rad_per_s, pulse_volume_mL, stroke_ratio, full_stroke}."""
    rows = []
    for name in PUBLISHED:
        p = load_prototype(name)
        freqs = (freqs_by_prototype or {}).get(name, validation_frequencies(p))
        omegas = np.asarray(p.omega_for_pulse_rate(np.asarray(freqs, float)), float)
        act = Actuator(p, omegas.size)
        shell = ShellState(act, p)
        for _ in range(int(round(STROKE_SECONDS / (50 * STROKE_DT)))):
            act.advance(omegas, STROKE_DT, 50)
        full = float(stroke_ratio(p.max_ejected_volume, p.nozzle_area))
        for f, w, v, r in zip(freqs, omegas, shell.pulse_volume, shell.stroke_ratio, strict=True):
            rows.append(dict(prototype=name, frequency_pps=float(f), crank_speed_rad_per_s=float(w),
                             pulse_volume_mL=float(v) * 1e6, stroke_ratio=float(r), full_stroke=full,
                             formation_number=FORMATION_NUMBER))
    return rows


def stroke_ratio_case(quick: bool) -> CaseResult:
    """A refilled pulse ejects the paper's measured maximum (59, 100, 120 mL: C_s is calibrated to
    it): its L/D is that volume over A_nz sqrt(4 A_nz / pi); the model's last pulse at each
    prototype's lower validation frequency, where the shell refills before each pull."""
    worst, text = 0.0, []
    for row in stroke_ratios({n: [min(validation_frequencies(load_prototype(n)))] for n in PUBLISHED}):
        p = load_prototype(row["prototype"])
        a = p.nozzle_area
        expected = p.paper["max_ejected_volume_ml"] / (a * math.sqrt(4.0 * a / math.pi))
        err = row["stroke_ratio"] / expected - 1.0
        worst = err if abs(err) > abs(worst) else worst
        text.append(f"{row['prototype'][-1]}: {row['stroke_ratio']:.2f}")
    return CaseResult(
        "stroke_ratio", f"L/D of a refilled pulse (P{', P'.join(text)}; formation number"
        f" {FORMATION_NUMBER:g}): largest relative error", "ejected column V / A_nz over D_nz ="
        " sqrt(4 A_nz / pi), V the paper's measured maximum (section 2.3); Gharib, Rambod & Shariff 1998",
        "-", 0.0, worst, worst, 1e-7, False, None)


PAPER_CASES = (rig_area, rig_cables, stroke_ratio_case)

__all__ = ["CLAIM_COLUMNS", "CLAIM_READINGS", "PAPER_CASES", "claim_reading", "rig_area", "rig_cables",
           "run_claims", "stroke_ratio_case", "stroke_ratios"]
