"""The 6-DOF hull's rotational dynamics against closed forms written here (issue 29).

Every expectation is built from the prototype's own numbers (mass, water volume, shell length,
radius, X_AM) and the model of docs/MODEL_6DOF.md, not from ``FreeHull.inertia`` or
``FreeHull.added_mass``: a wrong principal inertia about one axis, in the hull or in either
backend's mapping onto MuJoCo, fails here. Body frame: x forward, z up; SI units.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from softjet_env.physics.free_hull import FreeHull
from softjet_env.prototypes.prototype import RHO_WATER, load_prototype
from softjet_env.sim.free_body import FreeBodyBatch, FreeBodyPhysics

PROTOTYPES = ["prototype1", "prototype2", "prototype3"]
BACKENDS = ["single", "batch"]
DT = 1e-3


def _semi_axes(p):
    """(a, b) (m) of the hull's ellipsoid: half the shell's length, the first section's radius."""
    return 0.5 * p.shell_length, p.sections[0].radius


def _mass(p, water):
    """M_th + rho V (kg), eq 9."""
    return p.mass + RHO_WATER * np.asarray(water, dtype=float)


def _spheroid_inertia(p, water):
    """Principal inertias (kg m^2) of a uniform solid spheroid of mass M(V) about its centre:
    I_xx = 2/5 M b^2, I_yy = I_zz = M (a^2 + b^2) / 5."""
    a, b = _semi_axes(p)
    m = _mass(p, water)
    return np.stack([0.4 * m * b * b, 0.2 * m * (a * a + b * b), 0.2 * m * (a * a + b * b)], axis=-1)


def _lamb(p):
    """(k2, k') of the prolate spheroid a/b (Lamb §373), from the eccentricity's closed forms."""
    a, b = _semi_axes(p)
    e = math.sqrt(1.0 - (b / a) ** 2)
    alpha0 = 2.0 * (1.0 - e * e) / e ** 3 * (math.atanh(e) - e)
    beta0 = 1.0 / (e * e) - (1.0 - e * e) / e ** 3 * math.atanh(e)
    k2 = beta0 / (2.0 - beta0)
    k_rot = e ** 4 * (beta0 - alpha0) / ((2.0 - e * e) * (2.0 * e * e - (2.0 - e * e) * (beta0 - alpha0)))
    return k2, k_rot


def _added(p):
    """(m11, m22, m66) (kg, kg, kg m^2): X_AM, k2 rho V_ell, k' rho V_ell (a^2 + b^2) / 5."""
    a, b = _semi_axes(p)
    v_ell = 4.0 / 3.0 * math.pi * a * b * b
    k2, k_rot = _lamb(p)
    return p.added_mass, k2 * RHO_WATER * v_ell, k_rot * RHO_WATER * v_ell * (a * a + b * b) / 5.0


def _sim(backend, p, **kw):
    if backend == "batch":
        return FreeBodyBatch(p, 2, nthread=1, **kw)
    return FreeBodyPhysics(p, **kw)


def _rows(x):
    """(n, k) rows of a backend's state: the batch's (N, k), the single simulator's (k,) as (1, k)."""
    return np.atleast_2d(np.asarray(x, dtype=float))


def _body_velocity(sim):
    """(n, 3) velocity of O in body axes (m/s)."""
    R = sim.rotation.reshape(-1, 3, 3)
    return np.einsum("nji,nj->ni", R, _rows(sim.velocity))


# -- the hull's constants ---------------------------------------------------------------------
def test_the_spheroids_inertia_factors_from_a_quadrature():
    """The closed form itself: a midpoint quadrature of int (y^2 + z^2) dm and int (x^2 + y^2) dm
    over a uniform ellipsoid (a, b, b) gives 2/5 M b^2 and M (a^2 + b^2) / 5 to 1e-3."""
    a, b = 0.1, 0.04
    n = 120
    s = (np.arange(n) + 0.5) / n * 2.0 - 1.0  # cell midpoints of the cube [-1, 1]^3
    x, y, z = np.meshgrid(s, s, s, indexing="ij")
    inside = x * x + y * y + z * z <= 1.0
    x, y, z = a * x[inside], b * y[inside], b * z[inside]  # the unit ball stretched to the ellipsoid
    mass = 1.0  # uniform: every cell carries mass / count
    i_xx = mass * np.mean(y * y + z * z)
    i_zz = mass * np.mean(x * x + y * y)
    assert i_xx == pytest.approx(0.4 * mass * b * b, rel=1e-3)
    assert i_zz == pytest.approx(0.2 * mass * (a * a + b * b), rel=1e-3)


@pytest.mark.parametrize("name", PROTOTYPES)
def test_each_principal_inertia_and_added_inertia_is_its_closed_form(name):
    p = load_prototype(name)
    hull = FreeHull.from_prototype(p)
    water = np.array([0.0, 0.37 * p.v_max, p.v_max])
    np.testing.assert_allclose(hull.inertia(water), _spheroid_inertia(p, water), rtol=1e-12)
    m11, m22, m66 = _added(p)
    np.testing.assert_allclose(hull.added_mass, [m11, m22, m22, 0.0, m66, m66], rtol=1e-9)
    # the three axes differ: a test blind to one of them could not pass on all three
    i = _spheroid_inertia(p, p.v_max)
    assert i[1] > 2.0 * i[0]


# -- each backend: MuJoCo's rotational inertia, axis by axis ------------------------------------
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("axis", [0, 1, 2])
def test_a_torque_from_rest_about_each_body_axis(backend, axis):
    """Centre of mass at O (h = 0), tilted and yawed start: a body-frame moment tau about axis i
    gives d(omega_i)/dt = tau / (I_ii + m_(i+3)(i+3)) and nothing else (Euler: omega_1 = dt a_0)."""
    p = load_prototype("prototype1")
    sim = _sim(backend, p, hull=FreeHull.from_prototype(p, cb_offset=0.0), gravity=False)
    sim.reset(attitude=(0.3, -0.2, 0.7))
    tau = 1e-4
    sim.external_moment[:, axis] = tau
    sim.step(0.0, 1)
    _, _, m66 = _added(p)
    inertia = _spheroid_inertia(p, p.v_max)[axis] + (0.0, m66, m66)[axis]  # m44 = 0, m55 = m66
    alpha = _rows(sim.angular_velocity) / DT
    np.testing.assert_allclose(alpha[:, axis], tau / inertia, rtol=1e-9)
    assert np.max(np.abs(np.delete(alpha, axis, axis=1))) < 1e-9 * tau / inertia
    assert np.max(np.abs(_rows(sim.velocity))) < 1e-15  # a pure moment about O = r_G moves nothing


@pytest.mark.parametrize("backend", BACKENDS)
def test_yaw_torque_with_the_default_offset_centre_of_mass(backend):
    """h = 5 mm, gravity on, upright: r_G lies on the yaw axis through O, so a yaw moment turns the
    hull about it with I_zz + m66 and couples to no translation."""
    p = load_prototype("prototype2")
    sim = _sim(backend, p)
    tau = 1e-4
    sim.external_moment[:, 2] = tau
    sim.step(0.0, 1)
    _, _, m66 = _added(p)
    alpha = _rows(sim.angular_velocity) / DT
    np.testing.assert_allclose(alpha[:, 2], tau / (_spheroid_inertia(p, p.v_max)[2] + m66), rtol=1e-9)
    assert np.max(np.abs(alpha[:, :2])) < 1e-12
    assert np.max(np.abs(_rows(sim.velocity))) < 1e-12


@pytest.mark.parametrize("backend", BACKENDS)
def test_roll_inertia_follows_the_water_mass_at_every_physics_step(backend):
    """Crank running, a roll moment, no drag, h = 0: roll couples to nothing (m44 = 0, an
    axisymmetric hull), so omega_x = sum_j tau dt / (2/5 M(V_j) b^2) over the physics steps, V_j
    each step's water volume from the actuator."""
    p = load_prototype("prototype3")
    sim = _sim(backend, p, hull=FreeHull.from_prototype(p, cb_offset=0.0), gravity=False, drag=False)
    tau = 2e-5
    sim.external_moment[:, 0] = tau
    _, b = _semi_axes(p)
    expected, masses = 0.0, []
    for _ in range(30):  # 1.5 s at 7.65 rad/s: through a stroke
        res = sim.step(7.65, 50)
        m = _mass(p, np.asarray(res.water_volume)[:, 0])
        masses.append(m)
        expected += float(np.sum(tau * DT / (0.4 * m * b * b)))
    masses = np.concatenate(masses)
    assert np.ptp(masses) / masses.max() > 0.05  # the mass did swing
    np.testing.assert_allclose(_rows(sim.angular_velocity)[:, 0], expected, rtol=1e-9)


# -- the yaw response ---------------------------------------------------------------------------
@pytest.mark.parametrize("backend", BACKENDS)
def test_munk_moment_from_one_step(backend):
    """Ideal fluid, U at 20 degrees of incidence in the horizontal plane: the Munk moment
    N = (m11 - m22) u v turns the nose away from the flow, d(r)/dt = N / (I_zz + m66)."""
    p = load_prototype("prototype1")
    sim = _sim(backend, p, hull=FreeHull.from_prototype(p, cb_offset=0.0), drag=False, gravity=False)
    u, v = 0.1 * math.cos(math.radians(20.0)), 0.1 * math.sin(math.radians(20.0))
    sim.reset(velocity=(u, v, 0.0))
    sim.step(0.0, 1)
    m11, m22, m66 = _added(p)
    expected = (m11 - m22) * u * v / (_spheroid_inertia(p, p.v_max)[2] + m66)
    r_dot = _rows(sim.angular_velocity)[:, 2] / DT
    np.testing.assert_allclose(r_dot, expected, rtol=1e-9)
    assert expected < 0


@pytest.mark.parametrize("backend", BACKENDS)
def test_munk_instability_grows_at_its_closed_form_rate(backend):
    """Ideal fluid, straight at u0 with a small sideslip v0: linearized sway and yaw,

        (M + m22) dv/dt = -(M + m11) u0 r,   (I_zz + m66) dr/dt = (m11 - m22) u0 v,

    give v = v0 cosh(lambda t), r = -v0 lambda sinh(lambda t) / k, k = (M + m11) u0 / (M + m22),
    lambda^2 = k (m22 - m11) u0 / (I_zz + m66): the free spheroid's directional instability, whose
    rate holds I_zz. Measured at lambda t = 3 (P1, dt = 1 ms): v to 9.5e-4, r to 3.1e-4 (the
    first-order integrator's error; a 10% error in I_zz moves v by ~15%)."""
    p = load_prototype("prototype1")
    sim = _sim(backend, p, hull=FreeHull.from_prototype(p, cb_offset=0.0), drag=False, gravity=False)
    u0, v0 = 0.1, 1e-4
    sim.reset(velocity=(u0, v0, 0.0))
    m = float(_mass(p, p.v_max))
    m11, m22, m66 = _added(p)
    k = (m + m11) * u0 / (m + m22)
    lam = math.sqrt(k * (m22 - m11) * u0 / (_spheroid_inertia(p, p.v_max)[2] + m66))
    n = int(round(3.0 / lam / DT))
    sim.step(0.0, n)
    t = n * DT
    np.testing.assert_allclose(_body_velocity(sim)[:, 1], v0 * math.cosh(lam * t), rtol=3e-3)
    np.testing.assert_allclose(_rows(sim.angular_velocity)[:, 2], -v0 * lam * math.sinh(lam * t) / k, rtol=3e-3)
    assert math.cosh(lam * t) > 10.0  # it did grow


@pytest.mark.parametrize("backend", BACKENDS)
def test_steady_turn_needs_the_surge_mass_centripetal_force(backend):
    """Ideal fluid, surge u0 and yaw rate r0 with a constant body-frame side force
    Y = (M + m11) u0 r0 (the rigid body's M u r and the added mass's m11 u r): u, v, r stay put and
    O runs on the circle of radius u0 / r0, the heading r0 t. Measured over 2 s (P1, dt = 1 ms):
    position 4.1e-5 m, r 6.0e-5 rad/s, first order in the step (the turn is unstable, as above)."""
    p = load_prototype("prototype1")
    sim = _sim(backend, p, hull=FreeHull.from_prototype(p, cb_offset=0.0), drag=False, gravity=False)
    u0, r0 = 0.1, 0.4
    sim.reset(velocity=(u0, 0.0, 0.0), angular_velocity=(0.0, 0.0, r0))
    m11, _, _ = _added(p)
    sim.external_force[:, 1] = (float(_mass(p, p.v_max)) + m11) * u0 * r0
    sim.step(0.0, 2000)
    t = 2000 * DT
    radius = u0 / r0
    expected = np.array([radius * math.sin(r0 * t), radius * (1.0 - math.cos(r0 * t)), 0.0])
    np.testing.assert_allclose(_rows(sim.position), np.tile(expected, (len(_rows(sim.position)), 1)),
                               rtol=0, atol=2e-4)
    np.testing.assert_allclose(_body_velocity(sim), np.tile([u0, 0.0, 0.0], (len(_rows(sim.position)), 1)),
                               rtol=0, atol=5e-5)
    np.testing.assert_allclose(_rows(sim.angular_velocity)[:, 2], r0, rtol=5e-4)
    np.testing.assert_allclose(_rows(sim.euler)[:, 2], r0 * t, rtol=0, atol=1e-4)
