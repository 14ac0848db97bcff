"""Domain randomization of the model coefficients, drawn per episode from a seeded generator."""

from __future__ import annotations

import difflib
import math
import os
from collections.abc import Mapping

import numpy as np

from ..errors import ParameterError
from ..prototypes.prototype import Prototype
from ..realism.randomization import EPISODE_COEFFICIENTS, REALISM_DRAWS, Ranges, load_randomization

#: Coefficients that can be randomized, with their SI units. These are the canonical names; a
#: mapping may also spell them as the docs do (C_s, V_e, C_d, X_AM, C_tau), in any case.
RANDOMIZABLE = {
    "c_s": "-",                   # stretch coefficient C_s
    "v_e": "m/s^2",               # inflation coefficient V_e
    "c_d": "-",                   # drag coefficient C_d
    "x_am": "kg",                 # added mass X_AM
    "c_tau": "-",                 # loaded crank-speed factor C_tau
    "motor_time_constant": "s",
}

DEFAULT_RELATIVE_SPREAD = 0.1


def canonical_name(name) -> str:
    """The :data:`RANDOMIZABLE` name of ``name``, matched without regard to case (the docs write
    C_s, V_e, C_d, X_AM, C_tau); an unknown name raises naming the closest valid one."""
    key = name.lower() if isinstance(name, str) else None
    if key in RANDOMIZABLE:
        return key
    close = difflib.get_close_matches(key, RANDOMIZABLE, n=1, cutoff=0.5) if key is not None else []
    hint = f"did you mean {close[0]!r}? " if close else ""
    raise ParameterError(f"domain_randomization.{name}",
                         f"unknown coefficient; {hint}allowed (any case): {', '.join(RANDOMIZABLE)}")


def nominal_values(p: Prototype, motor_time_constant: float) -> dict[str, float]:
    return {"c_s": p.c_s, "v_e": p.v_e, "c_d": p.c_d, "x_am": p.added_mass, "c_tau": p.c_tau,
            "motor_time_constant": motor_time_constant}


class DomainRandomization:
    """Uniform ranges (low, high) per coefficient, SI units.

    ``spec`` is None/False (off), True (each of C_s, V_e, C_d, X_AM and C_tau within +-10% of the
    prototype's value, C_s and C_tau capped at their allowed maxima), a mapping from names in
    :data:`RANDOMIZABLE` (any case: ``"C_s"`` is ``"c_s"``, :func:`canonical_name`) to (low, high),
    absolute values in SI units (not factors of the nominal value), or a randomization file (a
    path, or a shipped name such as ``"coefficients"``; docs/REALISM.md section 4): its six
    coefficients' ranges, and its sensor noise, delay and current ranges in
    :attr:`realism_ranges` (drawn by the environment's ``realism`` models; a built vehicle's
    entries are refused).
    """

    def __init__(self, spec, prototype: Prototype, motor_time_constant: float = 0.05):
        self.ranges: dict[str, tuple[float, float]] = {}
        #: a randomization file's draws of the realism models (sensor noise scale, delays, current
        #: statistics; the environment's ``realism`` option runs them), else None
        self.realism_ranges: Ranges | None = None
        nominal = nominal_values(prototype, motor_time_constant)
        if isinstance(spec, (str, os.PathLike)):
            ranges = load_randomization(spec, key="domain_randomization").resolve(prototype, motor_time_constant).only(
                (*EPISODE_COEFFICIENTS, *REALISM_DRAWS), "the environments' domain_randomization",
                "a vehicle's mass, buoyancy offset, added masses, thrust line and motor constants are"
                " softjet_env.realism.vehicle_variant's"
            )
            realism = {k: v for k, v in ranges.ranges.items() if k in REALISM_DRAWS}
            if realism:
                self.realism_ranges = Ranges(realism, frozenset(k for k in ranges.integer if k in realism))
            spec = ranges.episode_spec()
        cs_max = prototype.geometric_limit / (2.0 * prototype.crank_length)
        limits = {"c_s": (0.0, cs_max), "v_e": (0.0, math.inf), "c_d": (0.0, math.inf),
                  "x_am": (0.0, math.inf), "c_tau": (0.0, 1.0), "motor_time_constant": (0.0, 60.0)}
        if spec is None or spec is False:
            return
        if spec is True:
            spec = {
                k: (nominal[k] * (1 - DEFAULT_RELATIVE_SPREAD),
                    min(nominal[k] * (1 + DEFAULT_RELATIVE_SPREAD), limits[k][1]))
                for k in ("c_s", "v_e", "c_d", "x_am", "c_tau")
            }
        if not isinstance(spec, Mapping):
            raise ParameterError(
                "domain_randomization", f"expected True, False/None or a mapping name -> (low, high), got {spec!r}"
            )
        named: dict[str, str] = {}
        for written, rng in spec.items():
            key = canonical_name(written)
            if key in named:
                raise ParameterError(f"domain_randomization.{written}",
                                     f"names the coefficient {key!r} again (as {named[key]!r}); give each once")
            named[key] = written
            try:
                lo, hi = (float(v) for v in rng)
            except (TypeError, ValueError):
                raise ParameterError(f"domain_randomization.{key}", f"expected (low, high), got {rng!r}") from None
            lo_lim, hi_lim = limits[key]
            strict_low = key != "x_am" and key != "motor_time_constant"
            ok_low = lo > lo_lim if strict_low else lo >= lo_lim
            if not (math.isfinite(lo) and math.isfinite(hi) and ok_low and lo <= hi <= hi_lim):
                low_txt = f"> {lo_lim:g}" if strict_low else f">= {lo_lim:g}"
                raise ParameterError(
                    f"domain_randomization.{key}",
                    f"need low {low_txt}, low <= high <= {hi_lim:g} ({RANDOMIZABLE[key]}), got ({lo!r}, {hi!r})",
                )
            self.ranges[key] = (lo, hi)

    def __bool__(self) -> bool:
        """True when it draws a model coefficient (the realism draws are the realism runtime's)."""
        return bool(self.ranges)

    def sample(self, rng: np.random.Generator, n: int | None = None) -> dict[str, float | np.ndarray]:
        """One draw per coefficient (scalars, or arrays of n for a batch), in a fixed key order."""
        out = {}
        for key in RANDOMIZABLE:
            if key in self.ranges:
                lo, hi = self.ranges[key]
                out[key] = rng.uniform(lo, hi, size=n) if n is not None else float(rng.uniform(lo, hi))
        return out
