"""Added mass of a prolate spheroid in an ideal fluid (Lamb's coefficients), numpy only.

For a prolate spheroid of semi-axes a (along its axis x) >= b = c, eccentricity
e = sqrt(1 - b^2/a^2), Lamb (Hydrodynamics, 6th ed., 1932, §373 and §114) gives with

    alpha0 = 2 (1 - e^2) / e^3 (atanh(e) - e)          (axial)
    beta0  = 1 / e^2 - (1 - e^2) / e^3 atanh(e)         (transverse)

the coefficients of added mass and added inertia relative to the displaced fluid:

    k1 = alpha0 / (2 - alpha0)                          surge:       m11 = k1 rho V
    k2 = beta0 / (2 - beta0)                            sway/heave:  m22 = m33 = k2 rho V
    k' = e^4 (beta0 - alpha0) /
         ((2 - e^2) (2 e^2 - (2 - e^2)(beta0 - alpha0)))  pitch/yaw:  m55 = m66 = k' rho V (a^2 + b^2) / 5

with V = 4/3 pi a b^2; rotation about the axis of symmetry displaces no fluid (m44 = 0). The
tabulated values checked in tests/test_added_mass.py are those of Lamb's §373 table (also given in
Newman, Marine Hydrodynamics, 1977, chapter 4), e.g. a/b = 2: k1 = 0.210, k2 = 0.704, k' = 0.240;
the sphere limit is k1 = k2 = 1/2, k' = 0 and the slender limit k1 -> 0, k2 -> 1, k' -> 1. See
docs/MODEL_6DOF.md.

With s(e) = (atanh(e) - e) / e^3 = sum_n e^(2n) / (2n + 3) the two integrals are
alpha0 = 2 (1 - e^2) s and beta0 = 1 - (1 - e^2) s; near the sphere (e < 0.5) s and
beta0 - alpha0 = sum_{n>=1} 6 e^(2n) / ((2n+1)(2n+3)) are summed as series, which avoids the
cancellation of the closed forms there.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..errors import ParameterError

_SERIES_BELOW = 0.5  # eccentricity below which the series are used (0.25^40 < 1e-24)
_TERMS = 40


def _integrals(e: float) -> tuple[float, float, float]:
    """(alpha0, beta0, beta0 - alpha0) for eccentricity e in [0, 1)."""
    e2 = e * e
    if e < _SERIES_BELOW:
        s = sum(e2 ** n / (2 * n + 3) for n in range(_TERMS))
        d = sum(6.0 * e2 ** n / ((2 * n + 1) * (2 * n + 3)) for n in range(1, _TERMS))
    else:
        s = (math.atanh(e) - e) / (e2 * e)
        d = None
    alpha0 = 2.0 * (1.0 - e2) * s
    beta0 = 1.0 - (1.0 - e2) * s
    if d is None:
        d = beta0 - alpha0
    return alpha0, beta0, d


def _eccentricity(aspect_ratio: float) -> float:
    if not (math.isfinite(aspect_ratio) and aspect_ratio >= 1.0):
        raise ParameterError(
            "aspect_ratio", f"must be a finite length/diameter ratio >= 1 (prolate), got {aspect_ratio!r}"
        )
    return math.sqrt(1.0 - 1.0 / (aspect_ratio * aspect_ratio))


def lamb_coefficients(aspect_ratio: float) -> tuple[float, float, float]:
    """Lamb's (k1, k2, k') of a prolate spheroid of semi-axis ratio a/b = ``aspect_ratio`` >= 1."""
    e = _eccentricity(float(aspect_ratio))
    if e == 0.0:
        return 0.5, 0.5, 0.0
    alpha0, beta0, d = _integrals(e)
    e2 = e * e
    k1 = alpha0 / (2.0 - alpha0)
    k2 = beta0 / (2.0 - beta0)
    # k' = e^4 d / ((2 - e^2)(2 e^2 - (2 - e^2) d)), written with d / e^2 so that it stays
    # accurate toward the sphere, where d ~ 2 e^2 / 5 and k' ~ e^4 / 6.
    de = d / e2
    k_rot = e2 * e2 * de / ((2.0 - e2) * (2.0 - (2.0 - e2) * de))
    return k1, k2, k_rot


@dataclasses.dataclass(frozen=True)
class SpheroidAddedMass:
    """Body-frame diagonal added mass of a prolate spheroid (SI): kg for m11..m33, kg m^2 for m44..m66.

    Axes: x along the spheroid's axis (surge), y and z across (sway, heave); rotations about x
    (roll), y (pitch) and z (yaw), about the spheroid's centre.
    """

    m11: float
    m22: float
    m33: float
    m44: float
    m55: float
    m66: float

    @property
    def linear(self) -> tuple[float, float, float]:
        return (self.m11, self.m22, self.m33)

    @property
    def angular(self) -> tuple[float, float, float]:
        return (self.m44, self.m55, self.m66)


def spheroid_added_mass(a: float, b: float, rho: float = 1000.0) -> SpheroidAddedMass:
    """Added masses of a prolate spheroid of semi-axes a (along its axis, m) >= b (m) in fluid of density rho (kg/m^3)."""
    for key, value in (("a", a), ("b", b), ("rho", rho)):
        if not (math.isfinite(value) and value > 0):
            raise ParameterError(key, f"must be finite and > 0, got {value!r}")
    if a < b:
        raise ParameterError("a", f"semi-axis along the axis must be >= b = {b!r} m (prolate), got {a!r} m")
    k1, k2, k_rot = lamb_coefficients(a / b)
    m_fluid = rho * 4.0 / 3.0 * math.pi * a * b * b
    i_fluid = m_fluid * (a * a + b * b) / 5.0  # displaced fluid's inertia about a transverse axis
    return SpheroidAddedMass(
        m11=k1 * m_fluid, m22=k2 * m_fluid, m33=k2 * m_fluid,
        m44=0.0, m55=k_rot * i_fluid, m66=k_rot * i_fluid,
    )


#: The added-mass laws: ``"constant"`` (the paper's eq 9) and ``"shape"`` (below).
ADDED_MASS_LAWS = ("constant", "shape")
_SHAPE_NODES = 1025
_SHAPE_LOW = 0.05  # of V_max: the table's lowest water volume (no prototype ejects 95%)


class ShapeLaw:
    """The ``"shape"`` added-mass law: each added mass scales as Lamb's of the spheroid the
    collapsing shell is at water volume V (docs/MODEL.md, section 5a).

    The shell is the hull: the cables pull its sections inward at constant length, so the spheroid
    keeps a and has b(V) = b sqrt(V / V_max), volume proportional to V. With Lamb's m(a, b),

        s_i(V) = m_i(a, b(V)) / m_i(a, b)        (i = surge, sway/heave, pitch/yaw)

    and the added mass m_i(V) = m_i(V_max) s_i(V): the constant of the prototype (X_AM in surge)
    at the full shell. Tabulated once on 1025 volumes over [0.05, 1] V_max with its derivative
    ds/dV (m^-3, centred differences), looked up by linear interpolation; the lookup is the law
    (reference and MuJoCo backends share it).
    """

    def __init__(self, a: float, b: float, v_max: float):
        if not (math.isfinite(v_max) and v_max > 0):
            raise ParameterError("v_max", f"must be finite and > 0 m^3, got {v_max!r}")

        self.v_max = float(v_max)
        self.grid = np.linspace(_SHAPE_LOW * v_max, v_max, _SHAPE_NODES)
        full = spheroid_added_mass(a, b)
        rows = []
        for v in self.grid:
            m = spheroid_added_mass(a, b * math.sqrt(v / v_max))
            rows.append((m.m11 / full.m11, m.m22 / full.m22, m.m55 / full.m55))
        self.scale_table = np.array(rows)  # (nodes, 3)
        self.slope_table = np.gradient(self.scale_table, self.grid, axis=0, edge_order=2)

    def scale(self, water_volume, column: int = 0):
        """(s, ds/dV) of column 0 (surge), 1 (sway/heave) or 2 (pitch/yaw) at V (m^3), V's shape."""
        v = np.asarray(water_volume, dtype=float)
        return (np.interp(v, self.grid, self.scale_table[:, column]),
                np.interp(v, self.grid, self.slope_table[:, column]))


__all__ = ["ADDED_MASS_LAWS", "ShapeLaw", "lamb_coefficients", "spheroid_added_mass", "SpheroidAddedMass"]
