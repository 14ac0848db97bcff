"""Lamb's prolate-spheroid added-mass coefficients against independent values."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from scipy.integrate import quad

from softjet_env.errors import ParameterError
from softjet_env.physics.added_mass import lamb_coefficients, spheroid_added_mass

# Lamb, Hydrodynamics (1932) §373, k1, k2, k' against a/b, to three decimals (the rows at
# a/b = 1.5, 2, 3, 4 and 10; the table's own ratios are rounded, hence the 2e-3 tolerance).
LAMB_TABLE = [
    (1.5, 0.305, 0.621, 0.094),
    (2.0, 0.210, 0.704, 0.240),
    (3.0, 0.122, 0.803, 0.465),
    (4.0, 0.082, 0.860, 0.608),
    (10.0, 0.021, 0.960, 0.883),
]


def test_sphere_limit():
    assert lamb_coefficients(1.0) == (0.5, 0.5, 0.0)
    k1, k2, kr = lamb_coefficients(1.0 + 1e-6)
    assert k1 == pytest.approx(0.5, abs=1e-6)
    assert k2 == pytest.approx(0.5, abs=1e-6)
    assert 0.0 < kr < 1e-10  # k' ~ e^4 / 6 with e^2 ~ 2e-6


@pytest.mark.parametrize("ratio,k1,k2,kr", LAMB_TABLE)
def test_lamb_table(ratio, k1, k2, kr):
    got = lamb_coefficients(ratio)
    assert got == pytest.approx((k1, k2, kr), abs=2e-3)


def test_aspect_ratio_two_quoted_values():
    k1, k2, kr = lamb_coefficients(2.0)
    assert k1 == pytest.approx(0.210, abs=1e-3)
    assert k2 == pytest.approx(0.704, abs=1e-3)
    assert kr == pytest.approx(0.240, abs=1e-3)


def test_slender_limit():
    lam = 1000.0
    k1, k2, kr = lamb_coefficients(lam)
    # slender-body asymptote k1 ~ (ln(2 lam) - 1) / lam^2
    assert k1 == pytest.approx((math.log(2 * lam) - 1.0) / lam**2, rel=0.01)
    assert k2 == pytest.approx(1.0, abs=1e-4)
    assert kr == pytest.approx(1.0, abs=1e-3)


def test_series_and_closed_form_agree_at_the_switch():
    # e = 0.5 is where the series hand over to the closed forms
    r = 1.0 / math.sqrt(1.0 - 0.25)
    lo, hi = lamb_coefficients(r * (1 - 1e-12)), lamb_coefficients(r * (1 + 1e-12))
    assert lo == pytest.approx(hi, rel=1e-9)


def _kappa(r):
    """Tuckerman's integrals by quadrature (the form MuJoCo's fluid documentation gives)."""
    out = []
    for i in range(3):
        j, k = [n for n in range(3) if n != i]

        def f(lam, i=i, j=j, k=k):
            return r[0] * r[1] * r[2] / math.sqrt((r[i] ** 2 + lam) ** 3 * (r[j] ** 2 + lam) * (r[k] ** 2 + lam))

        out.append(quad(f, 0.0, math.inf, epsabs=1e-14, epsrel=1e-12, limit=400)[0])
    return out


@pytest.mark.parametrize("a,b", [(0.08, 0.03263), (0.105, 0.04), (0.2, 0.02)])
def test_against_quadrature(a, b):
    rho = 1000.0
    am = spheroid_added_mass(a, b, rho)
    kx, ky, kz = _kappa((a, b, b))
    vol = 4.0 / 3.0 * math.pi * a * b * b
    assert am.m11 == pytest.approx(rho * vol * kx / (2 - kx), rel=1e-8)
    assert am.m22 == pytest.approx(rho * vol * ky / (2 - ky), rel=1e-8)
    # added inertia about z (MuJoCo's fluid documentation, after Tuckerman)
    iz = rho * vol / 5 * (a**2 - b**2) ** 2 * (ky - kx) / (2 * (a**2 - b**2) + (a**2 + b**2) * (kx - ky))
    assert am.m66 == pytest.approx(iz, rel=1e-7)
    assert am.m55 == am.m66 and am.m44 == 0.0


def test_against_mujoco_virtual_masses():
    a, b, rho = 0.08, 0.03263, 1000.0
    xml = f"""<mujoco><option density="{rho}"/><worldbody><body><freejoint/>
      <geom type="ellipsoid" size="{a} {b} {b}" fluidshape="ellipsoid"/></body></worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    virtual = model.geom_fluid[0, 6:12] * rho  # MuJoCo stores them per unit density
    am = spheroid_added_mass(a, b, rho)
    np.testing.assert_allclose(virtual[:3], am.linear, rtol=1e-6)
    np.testing.assert_allclose(virtual[4:], am.angular[1:], rtol=1e-5)
    assert virtual[3] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("bad", [0.5, -2.0, float("nan"), float("inf")])
def test_bad_aspect_ratio(bad):
    with pytest.raises(ParameterError, match="aspect_ratio"):
        lamb_coefficients(bad)


def test_bad_semi_axes():
    with pytest.raises(ParameterError, match="^a:"):
        spheroid_added_mass(0.01, 0.02)
    with pytest.raises(ParameterError, match="^b:"):
        spheroid_added_mass(0.01, -0.02)


def test_prototype1_coefficients_as_docs_model_6dof_quotes_them():
    # issue 26 item 6: docs/MODEL_6DOF.md quoted k' = 0.355; Lamb's value at P1's a/b = 2.4517 is 0.3542
    from pathlib import Path

    from softjet_env import load_prototype
    from softjet_env.physics.free_hull import FreeHull

    hull = FreeHull.from_prototype(load_prototype("prototype1"))
    a, b, _ = hull.semi_axes
    k1, k2, kp = lamb_coefficients(a / b)
    assert a / b == pytest.approx(2.4517, abs=1e-4)
    assert k2 == pytest.approx(0.7571, abs=1e-4) and kp == pytest.approx(0.3542, abs=1e-4)
    assert hull.added_mass[1] == pytest.approx(0.2701, abs=1e-4) and hull.added_mass[4] == pytest.approx(1.887e-4, rel=1e-3)
    doc = (Path(__file__).resolve().parent.parent / "docs" / "MODEL_6DOF.md").read_text()
    assert "k2 = 0.757, k' = 0.3542, m22 = 0.270 kg, m55 = 1.89e-4 kg m^2" in doc
