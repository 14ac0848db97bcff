"""The expected values of the verification cases, computed here from first principles and
independently of the model's code (docs/VERIFICATION.md): Lamb's added masses of an ellipsoid by
quadrature of its integrals, the rocket's speed in vacuum and in a dense fluid, the rig's
evenly pulled cross-section.

Nothing here imports the model: a case compares the model's number with one of these.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import quad, solve_ivp
from scipy.optimize import brentq


# -- Lamb's added masses of an ellipsoid (Lamb 1932, §114 and §373) -------------------------------
def ellipsoid_integrals(a: float, b: float, c: float) -> tuple[float, float, float]:
    """(alpha0, beta0, gamma0) of the ellipsoid of semi-axes a, b, c (m) along x, y, z:
    alpha0 = a b c int_0^inf d lambda / ((a^2 + lambda) Delta), Delta = sqrt((a^2 + lambda)
    (b^2 + lambda)(c^2 + lambda)), and likewise with b^2, c^2 (Lamb §114), by quadrature."""
    def one(s2: float) -> float:
        f = lambda lam: 1.0 / ((s2 + lam) * math.sqrt((a * a + lam) * (b * b + lam) * (c * c + lam)))  # noqa: E731
        return a * b * c * quad(f, 0.0, math.inf, epsabs=0.0, epsrel=1e-13, limit=200)[0]

    return one(a * a), one(b * b), one(c * c)


def _rotational(p: float, q: float, ip: float, iq: float) -> float:
    """Lamb's §373 added inertia about the third axis over rho V / 5 (m^2), for the axes p, q (m)
    and their integrals ip, iq: (p^2 - q^2)^2 (iq - ip) / (2 (p^2 - q^2) + (p^2 + q^2)(ip - iq));
    0 for p = q (rotation about an axis of symmetry displaces no fluid)."""
    d = p * p - q * q
    if d == 0.0:
        return 0.0
    return d * d * (iq - ip) / (2.0 * d + (p * p + q * q) * (ip - iq))


def ellipsoid_added_mass(a: float, b: float, c: float, rho: float) -> np.ndarray:
    """(m11, m22, m33, m44, m55, m66) of the ellipsoid of semi-axes a, b, c (m) in fluid of density
    ``rho`` (kg/m^3): m11 = alpha0 / (2 - alpha0) rho V and likewise, V = 4/3 pi a b c (kg), and the
    added inertias about x, y, z (kg m^2) (Lamb §373)."""
    al, be, ga = ellipsoid_integrals(a, b, c)
    rv = rho * 4.0 / 3.0 * math.pi * a * b * c
    return np.array([al / (2.0 - al) * rv, be / (2.0 - be) * rv, ga / (2.0 - ga) * rv,
                     rv / 5.0 * _rotational(b, c, be, ga), rv / 5.0 * _rotational(c, a, ga, al),
                     rv / 5.0 * _rotational(a, b, al, be)])


def spheroid_coefficients(ratio: float) -> tuple[float, float, float]:
    """Lamb's (k1, k2, k') of the prolate spheroid of semi-axis ratio a/b = ``ratio`` by
    quadrature: m11 / (rho V), m22 / (rho V), m66 / (rho V (a^2 + b^2) / 5)."""
    a, b = float(ratio), 1.0
    m = ellipsoid_added_mass(a, b, b, 1.0)
    v = 4.0 / 3.0 * math.pi * a * b * b
    return float(m[0] / v), float(m[1] / v), float(m[5] / (v * (a * a + b * b) / 5.0))


# -- the rocket (docs/VERIFICATION.md, "the shrinking body") ------------------------------------------
def rocket_in_vacuum(q: float, m0: float, m1: float, u0: float = 0.0) -> float:
    """Tsiolkovsky: a body of mass m0 -> m1 (kg) ejecting at relative speed q (m/s) reaches
    u0 + q ln(m0 / m1) (m/s)."""
    return u0 + q * math.log(m0 / m1)


def rocket_constant_added_mass(q: float, m0: float, m1: float, added: float, u0: float = 0.0) -> float:
    """The same rocket in a fluid that adds a constant ``added`` mass (kg): (m + m_a) dU = -q dm,
    u0 + q ln((m0 + m_a) / (m1 + m_a)) (m/s)."""
    return u0 + q * math.log((m0 + added) / (m1 + added))


def rocket_shrinking(q: float, rho: float, v0: float, v1: float, body_mass, added_mass, u0: float = 0.0) -> float:
    """The rocket whose added mass shrinks with its volume V (m^3), from v0 to v1, ejecting water
    of density ``rho`` at relative speed q (m/s): the momentum of body plus added fluid,
    P = (M(V) + m_a(V)) U, gains only the momentum of the water that leaves, at U - q:
    dP/dV = rho (U - q) (docs/VERIFICATION.md), i.e. P(V) = E(V) [P0 - rho q int_V0^V dv / E(v)],
    E(V) = exp(int_V0^V rho / (M + m_a) dw). ``body_mass(V)`` and ``added_mass(V)`` in kg.
    Evaluated by integrating dP/dV in V (scipy's DOP853, rtol 1e-12); returns U(v1) (m/s)."""
    def w(v):
        return body_mass(v) + added_mass(v)

    sol = solve_ivp(lambda v, p: [rho * (p[0] / w(v) - q)], (v0, v1), [w(v0) * u0], method="DOP853",
                    rtol=1e-12, atol=1e-15)
    return float(sol.y[0, -1] / w(v1))


def proportional_shrinking(q: float, ratio: float, c: float) -> float:
    """The shrinking rocket of a massless shell whose added mass is c times the water it holds
    (c = 1/2: a sphere), from rest, at mass ratio ``ratio`` = V0 / V1: (q / c) (ratio^(c / (1 + c))
    - 1) (m/s); in vacuum q ln(ratio). Above a ratio of about 10 (c = 1/2) it is the faster:
    Weymouth & Triantafyllou (2013)'s added-mass recovery."""
    return q / c * (ratio ** (c / (1.0 + c)) - 1.0)


# -- the rig's section (Fig 13): k cables pulled evenly from the centre ------------------------------
def even_section_area(radius: float, cables: int, shortening: float) -> float:
    """Area (m^2) of a circular section of ``radius`` (m) whose ``cables`` evenly spaced attachment
    points are pulled ``shortening`` (m) toward the centre, each arc between them keeping its
    length a = 2 pi R / k and becoming a circular arc through the displaced points (the paper's
    eqs 1-4): the k-gon of circumradius R - eps plus k circular segments on chord
    m = 2 (R - eps) sin(pi / k), the segment's angle beta solving sin(beta / 2) = beta m / (2 a)."""
    k, r_in = int(cables), radius - shortening
    arc = 2.0 * math.pi * radius / k
    chord = 2.0 * r_in * math.sin(math.pi / k)
    polygon = 0.5 * k * r_in * r_in * math.sin(2.0 * math.pi / k)
    if chord >= arc:  # the arc is taut: a straight side
        return polygon
    beta = brentq(lambda x: math.sin(0.5 * x) - x * chord / (2.0 * arc), 1e-12, 2.0 * math.pi - 1e-12,
                  xtol=1e-15, rtol=1e-15)
    r = arc / beta
    segment = 0.5 * r * arc - 0.5 * r * math.cos(0.5 * beta) * chord
    return polygon + k * segment


__all__ = ["ellipsoid_added_mass", "ellipsoid_integrals", "even_section_area", "proportional_shrinking",
           "rocket_constant_added_mass", "rocket_in_vacuum", "rocket_shrinking", "spheroid_coefficients"]
