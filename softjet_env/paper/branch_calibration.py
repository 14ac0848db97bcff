"""Branch calibration: the V_e for which a prototype's profile puts a tested range on a claimed branch.

:func:`calibrate_branch` chooses V_e so that a prototype's profile maximum lies beyond (rising
branch) or below (falling branch) a tested frequency range with a margin: the V_e closest to the
starting one, in log scale, for which the claim holds (bisection on log V_e; each evaluation is a
full profile, :mod:`softjet_env.paper.protocol`). docs/REPRODUCTION.md records its use for the
shipped ``-calibrated`` prototypes (``softjet calibrate-branch``).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from ..atomic_files import atomic_write_text
from ..errors import ParameterError
from ..fitting import simulate_runs
from ..prototypes.prototype import Prototype, load_prototype, prototype_to_toml
from .performance_profile import Profile
from .protocol import PAPER_SECONDS, PHYSICS_DT, check_frequencies, paper_frequencies


@dataclasses.dataclass
class BranchCalibration:
    """Result of :func:`calibrate_branch`: the chosen V_e and the search that found it."""

    prototype: Prototype
    v_e: float
    v_e_initial: float
    branch: str
    tested_range: tuple[float, float]
    margin: float
    argmax_frequency: float
    history: list
    claim_holds: bool = True

    def to_dict(self) -> dict:
        return {
            "prototype": self.prototype.name,
            "claim_holds": self.claim_holds,
            "V_e_m_per_s2": self.v_e,
            "V_e_initial_m_per_s2": self.v_e_initial,
            "C_s": self.prototype.c_s,
            "max_ejected_volume_mL": self.prototype.max_ejected_volume * 1e6,
            "branch": self.branch,
            "tested_range_pps": list(self.tested_range),
            "margin_pps": self.margin,
            "argmax_frequency_pps": self.argmax_frequency,
            "f_sync_pps": self.prototype.f_sync,
            "search": self.history,
        }


def branch_claim_holds(prof, lo: float, hi: float, branch: str, margin: float) -> bool:
    """The profile's maximum lies at least ``margin`` pps beyond ``hi`` (rising) or below ``lo``
    (falling) and the range [lo, hi] classifies as that branch."""
    fmax = prof.argmax_frequency
    side = fmax >= hi + margin - 1e-9 if branch == "rising" else fmax <= lo - margin + 1e-9
    return bool(side and prof.branch(lo, hi) == branch)


def _violation(prof, lo: float, hi: float, branch: str, margin: float) -> float:
    """How far (pps) the profile maximum misses the claim's side; <= 0 when on the right side."""
    if branch == "rising":
        return (hi + margin) - prof.argmax_frequency
    return prof.argmax_frequency - (lo - margin)


def calibrate_branch(prototype, lo: float, hi: float, branch: str, *, margin: float = 0.15,
                     freqs=None, seconds: float = PAPER_SECONDS, scan=(-6, 3), rel_tol: float = 0.02,
                     max_bisections: int = 10, log=None) -> BranchCalibration:
    """Choose V_e so that the tested range [lo, hi] pps lies on the claimed ``branch``.

    The claim holds when the profile maximum lies at least ``margin`` pps beyond ``hi`` (rising)
    or below ``lo`` (falling) and the range classifies as that branch (:func:`branch_claim_holds`).
    Procedure: (1) the prototype's own V_e is kept if the claim holds there; (2) otherwise a scan
    of V_e0 * 2^k for k in ``range(*scan)`` (all trial V_e of the scan as vehicles of ONE batch,
    full profile each); (3) if some trial holds, bisection in log V_e between it and its failing
    neighbour nearer V_e0, to ``rel_tol``, keeps the holding V_e closest to V_e0; (4) if none
    holds, the V_e whose maximum comes nearest the claimed side (smallest miss, ties: nearest
    V_e0) is returned with ``claim_holds = False`` in the last history entry, and the caller must
    report the failure. C_s is kept (ejected volume unchanged).
    """
    if branch not in ("rising", "falling"):
        raise ParameterError("branch", f"must be 'rising' or 'falling', got {branch!r}")
    p = load_prototype(prototype)
    freqs = paper_frequencies() if freqs is None else check_frequencies(freqs)
    history: list = []

    def profiles(v_es):
        mean, _ = simulate_runs(p, freqs, seconds, {"V_e": np.asarray(v_es, float)})
        out = []
        for v, row in zip(v_es, mean, strict=True):
            q = p.replace(v_e=float(v))
            prof = Profile(q.name, freqs, np.asarray(q.omega_for_pulse_rate(freqs)), row,
                           np.zeros_like(row), seconds, PHYSICS_DT, q.f_sync, q.motor_range_pps)
            ok = branch_claim_holds(prof, lo, hi, branch, margin)
            miss = _violation(prof, lo, hi, branch, margin)
            history.append({"V_e_m_per_s2": float(v), "argmax_frequency_pps": prof.argmax_frequency,
                            "branch": prof.branch(lo, hi), "claim_holds": ok, "miss_pps": miss})
            if log is not None:
                log(f"  V_e = {v:.6g} m/s^2: maximum at {prof.argmax_frequency:.3f} pps,"
                    f" [{lo}, {hi}] {prof.branch(lo, hi)} -> {'holds' if ok else 'fails'}")
            out.append((float(v), ok, miss, prof))
        return out

    v0 = p.v_e
    (_, ok0, _, prof0), = profiles([v0])
    if ok0:
        return BranchCalibration(p, v0, v0, branch, (lo, hi), margin, prof0.argmax_frequency,
                                 history, True)
    trials = profiles([v0 * 2.0 ** k for k in range(*scan) if k != 0])
    holding = [t for t in trials if t[1]]
    if not holding:
        best = min(trials + [(v0, ok0, history[0]["miss_pps"], prof0)],
                   key=lambda t: (t[2], abs(math.log(t[0] / v0))))
        q = p.replace(v_e=best[0])
        return BranchCalibration(q, best[0], v0, branch, (lo, hi), margin, best[3].argmax_frequency,
                                 history, False)
    good_v, _, _, good_prof = min(holding, key=lambda t: abs(math.log(t[0] / v0)))
    # The failing neighbour on the V_e0 side (V_e0 itself fails).
    side = [t[0] for t in trials if not t[1] and (t[0] - good_v) * (v0 - good_v) > 0
            and abs(math.log(t[0] / v0)) < abs(math.log(good_v / v0))]
    bad_v = min(side, key=lambda v: abs(math.log(v / good_v))) if side else v0
    for _ in range(max_bisections):
        if abs(math.log(good_v / bad_v)) <= math.log1p(rel_tol):
            break
        (v, ok, _, prof), = profiles([math.sqrt(good_v * bad_v)])
        if ok:
            good_v, good_prof = v, prof
        else:
            bad_v = v
    q = p.replace(v_e=good_v)
    return BranchCalibration(q, good_v, v0, branch, (lo, hi), margin, good_prof.argmax_frequency,
                             history, True)


def write_branch_calibrated(res: BranchCalibration, path, *, command: str = "",
                            name: str | None = None) -> Path:
    """Write ``res.prototype`` as ``<name>-calibrated`` TOML with the procedure in its header."""
    base = res.prototype.name.removesuffix("-calibrated")
    name = name or f"{base}-calibrated"
    lo, hi = res.tested_range
    p = res.prototype.replace(
        name=name,
        description=(res.prototype.description + " [OUR calibration of V_e for the paper's"
                     " branch claim; not the paper's numbers]"),
    )
    paper_vol = p.paper.get("max_ejected_volume_ml")
    side = "beyond" if res.branch == "rising" else "below"
    lines = [
        f"{name}: OUR calibration, not the paper's numbers.",
        f"Made by softjet_env.paper.branch_calibration.calibrate_branch{(' (' + command + ')') if command else ''}.",
        "Procedure: keep the published V_e if the paper's claim holds; else scan V_e0 x 2^k,",
        "k = -6..2 (each a full Fig 21 profile, 41 x 25 s runs) and keep the V_e closest to V_e0",
        "(log scale, refined by bisection) for which it holds; if none does, keep the V_e whose",
        f"profile maximum comes nearest the claimed side. Claim: {lo:g}-{hi:g} pps on the {res.branch}",
        f"branch, the maximum at least {res.margin:g} pps {side} the range.",
        f"Result: V_e = {res.v_e:.6g} m/s^2 ({res.v_e * 1e2:.6g} cm/s^2; published {res.v_e_initial:g} m/s^2),"
        f" maximum at {res.argmax_frequency:.3f} pps.",
        f"C_s kept at {p.c_s:.10g}: max ejected volume {p.max_ejected_volume * 1e6:.2f} mL"
        + (f" (paper {paper_vol * 1e6:.0f} mL, {abs(p.max_ejected_volume / paper_vol - 1) * 100:.2f}%"
           " off; tolerance 2%)." if paper_vol else "."),
    ]
    if res.claim_holds:
        lines.append("The claim HOLDS with this V_e.")
    else:
        lines.append("THE CLAIM COULD NOT BE MET by any V_e of the scan: this file keeps the nearest miss.")
        lines.append("See docs/REPRODUCTION.md.")
    lines.append("Everything else is the published prototype's (docs/MODEL.md).")
    return atomic_write_text(path, prototype_to_toml(p, "\n".join(lines)))
