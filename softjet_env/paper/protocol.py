"""The paper's protocol and claims, in one place (section 4.3 and Figs 17-21).

Everything here is typed in from the paper; everything the report sets beside it is computed from
the model (:mod:`softjet_env.paper.reproduce`).

* The performance profile (Fig 21): a run from rest with an unstrained shell for every frequency
  from 0.125 to 3.125 pps in 0.075 pps steps (41 per prototype), 25 s each, the crank at the
  constant free speed that gives the frequency (``Prototype.omega_for_pulse_rate``, docs/MODEL.md
  section 8), the speed averaged over the run, x(25 s) / 25 s.
* The validation runs (Figs 18-20): each prototype's ``validation_frequencies_pps`` of its
  ``[paper]`` table, speed traces until the hull has crossed the tank.
* Fig 17: Prototype-3 at 7.65 rad/s, three cycles shown.
* The claims: the tested frequency range of each prototype and the branch of the profile it is
  said to lie on; a negative mean speed at very low frequency.

Frequencies are pulse rates: every grid a user gives is checked against
:func:`softjet_env.limits.check_pulse_rate`, so a typo such as ``--freqs 1000`` is refused with the
allowed range instead of being simulated.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ParameterError
from ..limits import check_pulse_rate, range_count

#: The paper's profile grid (Fig 21): 0.125 to 3.125 pps in steps of 0.075 pps.
PAPER_START, PAPER_STOP, PAPER_STEP = 0.125, 3.125, 0.075
#: The paper's run length for the profile (s).
PAPER_SECONDS = 25.0
#: The physics step of every reproduction run (s).
PHYSICS_DT = 1e-3

#: The paper's qualitative claims (section 4.3, Fig 21): the tested frequency range of each
#: prototype (pps) and the branch of the profile it is said to lie on. P1's motor reaches 6.5 pps,
#: beyond the profile's 3.125 pps; its tested runs span 0.5-2.0 pps (Fig 18).
PAPER_CLAIMS = {
    "prototype1": (0.5, 2.0, "falling"),
    "prototype2": (0.73, 2.6, "falling"),
    "prototype3": (0.88, 1.5, "rising"),
}
#: The paper: at very low frequency suction wins and the mean speed is negative.
PAPER_LOW_FREQUENCY_SIGN = "negative"
#: Fig 17's crank speed (rad/s) and the number of cycles shown.
FIG17_OMEGA = 7.65
FIG17_CYCLES = 3
#: The published prototypes the report covers (their ``-calibrated`` files are added when shipped).
PUBLISHED = ("prototype1", "prototype2", "prototype3")

#: Run lengths (s) of the full protocol and of ``--quick`` (a smoke run, NOT the paper's protocol).
FIG17_SECONDS = {"full": 8.0, "quick": 4.0}
VALIDATION_SECONDS = {"full": 30.0, "quick": 6.0}
PROFILE_SECONDS = {"full": PAPER_SECONDS, "quick": 5.0}
#: ``--quick`` profile grid: 0.125 to 3.125 pps in 0.375 pps steps (9 frequencies).
QUICK_GRID = (0.125, 3.125, 0.375)
#: Most frequencies one profile runs: they are one batch of vehicles (the paper's grid has 41).
MAX_FREQUENCIES = 10_000


def frequency_grid(start: float = PAPER_START, stop: float = PAPER_STOP, step: float = PAPER_STEP,
                   *, key: str = "freqs") -> np.ndarray:
    """Frequencies start, start + step, ... up to and including ``stop`` (to rounding), pps."""
    for name, v in (("start", start), ("stop", stop), ("step", step)):
        if not math.isfinite(v):
            raise ParameterError(f"{key}.{name}", f"must be finite, got {v!r}")
    if not (start > 0.0):
        raise ParameterError(f"{key}.start", f"must be > 0 pps, got {start!r}")
    if not (step > 0.0):
        raise ParameterError(f"{key}.step", f"must be > 0 pps, got {step!r}")
    if stop < start:
        raise ParameterError(f"{key}.stop", f"must be >= start = {start!r}, got {stop!r}")
    check_pulse_rate(f"{key}.stop", stop, shown_as=f"{stop:g} pps")
    count = range_count(start, stop, step)
    if count > MAX_FREQUENCIES:  # counted before anything is allocated
        raise ParameterError(f"{key}.step", f"{step!r} pps makes {count:.3g} frequencies from {start!r} to {stop!r};"
                             f" at most {MAX_FREQUENCIES} (one batch of vehicles)")
    return np.round(start + step * np.arange(int(count)), 12)


def paper_frequencies() -> np.ndarray:
    """The 41 frequencies of the paper's Fig 21 (pps)."""
    return frequency_grid()


def quick_frequencies() -> np.ndarray:
    """The 9 frequencies of ``softjet reproduce --quick`` (pps)."""
    return frequency_grid(*QUICK_GRID)


def check_frequencies(freqs, key: str = "freqs", *, written=None) -> np.ndarray:
    """``freqs`` as a 1-D float array of pulse rates, each in the range limits.check_pulse_rate
    allows; ``written`` (the values as the user wrote them) is quoted in the error."""
    f = np.atleast_1d(np.asarray(freqs, dtype=float))
    if f.ndim != 1 or f.size == 0:
        raise ParameterError(key, f"need one or more frequencies in pps, got {freqs!r}")
    if f.size > MAX_FREQUENCIES:
        raise ParameterError(key, f"{f.size} frequencies; at most {MAX_FREQUENCIES} (one batch of vehicles)")
    shown = list(written) if written is not None else [repr(float(v)) for v in f]
    for v, text in zip(f, shown, strict=True):
        check_pulse_rate(key, float(v), shown_as=f"{text} pps")
    return f


def parse_freqs(text: str, key: str = "--freqs") -> np.ndarray:
    """Parse ``START:STOP:STEP`` (pps, STOP included) or a comma-separated list of frequencies.

    An empty text or an empty item (``""``, ``"1,,2"``, ``"1:3:"``) is refused with the allowed form."""
    text = text.strip()
    try:
        if ":" in text:
            parts = text.split(":")
            if len(parts) != 3:
                raise ValueError
            return frequency_grid(*(float(x) for x in parts), key=key)
        tokens = [x.strip() for x in text.split(",")]
        values = [float(x) for x in tokens]  # float("") raises: no empty item slips through
    except ParameterError:
        raise
    except ValueError:
        raise ParameterError(key, f"expected START:STOP:STEP or f1,f2,... in pps, got {text!r}") from None
    return check_frequencies(values, key, written=tokens)


def validation_frequencies(prototype) -> tuple[float, ...]:
    """The frequencies (pps) of the prototype's validation runs (Figs 18-20), from its [paper] table."""
    return tuple(float(f) for f in prototype.paper.get("validation_frequencies_pps", ()))


def claim_of(prototype_name: str) -> tuple[float, float, str]:
    """(low pps, high pps, branch) the paper claims for a published prototype or its -calibrated file."""
    base = prototype_name.removesuffix("-calibrated")
    if base not in PAPER_CLAIMS:
        raise ParameterError("prototype", f"the paper makes no branch claim for {prototype_name!r};"
                             f" claims exist for {', '.join(PAPER_CLAIMS)}")
    return PAPER_CLAIMS[base]


__all__ = [
    "FIG17_CYCLES", "FIG17_OMEGA", "FIG17_SECONDS", "MAX_FREQUENCIES", "PAPER_CLAIMS", "PAPER_LOW_FREQUENCY_SIGN",
    "PAPER_SECONDS", "PAPER_START", "PAPER_STEP", "PAPER_STOP", "PHYSICS_DT", "PROFILE_SECONDS",
    "PUBLISHED", "QUICK_GRID", "VALIDATION_SECONDS", "check_frequencies", "claim_of",
    "frequency_grid", "paper_frequencies", "parse_freqs", "quick_frequencies",
    "validation_frequencies",
]
