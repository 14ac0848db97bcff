"""The vehicle free in six DOF (softjet_env.sim.free_body) against independent expectations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from softjet_env.errors import ParameterError
from softjet_env.physics.free_hull import GRAVITY, FreeHull, NozzleServo
from softjet_env.physics.reference import simulate_reference
from softjet_env.prototypes.prototype import RHO_WATER, load_prototype
from softjet_env.sim.free_body import FreeBodyBatch, FreeBodyPhysics, euler_to_quat, quat_to_mat

PROTOTYPES = ["prototype1", "prototype2", "prototype3"]
OMEGA = 7.65  # rad/s, P3's validation crank speed
DT = 1e-3


def _run(sim, seconds, omega=OMEGA, nozzle=None, interval=50):
    for _ in range(int(round(seconds / (interval * sim.physics_dt)))):
        sim.step(omega, interval, nozzle)


# -- the 1-DOF limit --------------------------------------------------------------------------
@pytest.mark.parametrize("name", PROTOTYPES)
def test_surge_only_matches_the_one_dof_reference(name):
    """Centre of buoyancy on the centre of mass, no initial rotation: pure surge, eq 9."""
    p = load_prototype(name)
    sim = FreeBodyPhysics(p, hull=FreeHull.from_prototype(p, cb_offset=0.0))
    _run(sim, 25.0)
    ref = simulate_reference(p, OMEGA, 25.0)
    assert sim.time[0] == pytest.approx(25.0, abs=1e-9)
    assert sim.position[0, 0] / sim.time[0] == pytest.approx(ref.mean_speed, rel=1e-4)
    assert np.max(np.abs(sim.position[0][1:])) < 1e-6
    assert np.max(np.abs(sim.euler[0])) < 1e-4


# Measured with the default thrust line through the centre of mass: P1 +0.003 %, P2 +0.004 %,
# P3 -0.30 % (docs/MODEL_6DOF.md, "The thrust line").
@pytest.mark.parametrize("name", PROTOTYPES)
def test_free_fixed_nozzle_swims_along_its_heading(name):
    p = load_prototype(name)
    sim = FreeBodyPhysics(p)  # default hull: h = 5 mm, thrust line through r_G, fixed nozzle, gravity on
    _run(sim, 25.0)
    ref = simulate_reference(p, OMEGA, 25.0)
    assert sim.position[0, 0] == pytest.approx(ref.x[-1], rel=0.02)
    assert abs(sim.position[0, 1]) < 1e-6  # symmetric about the vertical plane: no sideways drift
    assert abs(sim.position[0, 2]) < 0.05  # no climb or dive of note (P3: -0.036 m)


def test_thrust_line_above_the_centre_of_mass_pitches_the_pulses():
    """P3 with its thrust line on the hull's axis, h above r_G: each pulse pitches it through its
    1.2 s pendulum and the rectified pitch-thrust correlation climbs (-8.0 %, 0.20 m measured);
    a thrust line through the centre of the surge inertia, h m11 / (M + m11) above r_G, leaves
    the pulses nothing to pitch (+0.007 %, docs/MODEL_6DOF.md)."""
    p = load_prototype("prototype3")
    ref = simulate_reference(p, OMEGA, 25.0)
    h = FreeHull.from_prototype(p).cb_offset
    axis = FreeBodyPhysics(p, hull=FreeHull.from_prototype(p, thrust_line_height=h))
    _run(axis, 25.0)
    assert axis.position[0, 0] / ref.x[-1] - 1.0 < -0.05
    assert axis.position[0, 2] > 0.1
    hull = FreeHull.from_prototype(p)
    mass, m11 = float(hull.mass(p.v_max)), hull.added_mass[0]
    centred = FreeBodyPhysics(p, hull=FreeHull.from_prototype(p, thrust_line_height=h * m11 / (mass + m11)))
    _run(centred, 25.0)
    assert centred.position[0, 0] == pytest.approx(ref.x[-1], rel=2e-3)
    assert abs(centred.position[0, 2]) < 0.01


# -- body-frame added mass --------------------------------------------------------------------
def _one_step_acceleration(sim, force_body):
    sim.external_force[:] = force_body
    sim.step(0.0, 1)
    return sim.body_velocity[0] / sim.physics_dt  # Euler: v_1 = dt a_0 from rest


@pytest.mark.parametrize("yaw", [0.0, math.pi / 2, 0.7])
def test_initial_acceleration_in_body_axes(yaw):
    p = load_prototype("prototype1")
    hull = FreeHull.from_prototype(p, cb_offset=0.0)
    mass = float(hull.mass(p.v_max))
    m11, m22, m33 = hull.added_mass[:3]
    F = 0.05
    for axis, m_a in ((0, m11), (1, m22), (2, m33)):
        sim = FreeBodyPhysics(p, hull=hull)
        sim.reset(attitude=(0.0, 0.0, yaw))
        force = np.zeros(3)
        force[axis] = F
        acc = _one_step_acceleration(sim, force)
        assert acc[axis] == pytest.approx(F / (mass + m_a), rel=1e-9)
        others = np.delete(acc, axis)
        assert np.max(np.abs(others)) < 1e-9 * abs(acc[axis])
    assert m22 > 2 * m11  # sway and surge differ: a world-frame armature could not pass this


def test_sway_force_with_offset_centre_of_mass():
    """h != 0 couples sway and roll: the 2x2 closed form of the augmented mass matrix at O."""
    p = load_prototype("prototype2")
    h = 0.01
    hull = FreeHull.from_prototype(p, cb_offset=h)
    sim = FreeBodyPhysics(p, hull=hull, gravity=False)
    mass = float(hull.mass(p.v_max))
    b = hull.semi_axes[1]
    i_o = 0.4 * mass * b * b + mass * h * h  # roll inertia about O
    m22, m44 = hull.added_mass[1], hull.added_mass[3]
    F = 0.05
    acc = _one_step_acceleration(sim, (0.0, F, 0.0))
    expected = F * (i_o + m44) / ((mass + m22) * (i_o + m44) - (mass * h) ** 2)
    assert acc[1] == pytest.approx(expected, rel=1e-9)
    assert abs(expected / (F / (mass + m22)) - 1) > 0.01  # the coupling is visible


def test_current_drags_a_body_at_rest():
    """Uniform current w along x: initial acceleration 1/2 rho C_d A_ref w^2 / (M + m11)."""
    p = load_prototype("prototype1")
    w = 0.2
    hull = FreeHull.from_prototype(p, cb_offset=0.0)
    sim = FreeBodyPhysics(p, hull=hull, current=(w, 0.0, 0.0))
    acc = _one_step_acceleration(sim, (0.0, 0.0, 0.0))
    expected = 0.5 * RHO_WATER * p.c_d * p.a_ref * w * w / (float(hull.mass(p.v_max)) + hull.added_mass[0])
    assert acc[0] == pytest.approx(expected, rel=1e-9)


def test_energy_conservation_and_munk_moment():
    """Drag and gravity off: ideal fluid. Body plus added-mass kinetic energy is conserved and the
    Munk moment is (m11 - m22) u v about z (destabilizing, of size (m22 - m11) u v)."""
    p = load_prototype("prototype1")
    hull = FreeHull.from_prototype(p, cb_offset=0.0)
    sim = FreeBodyPhysics(p, hull=hull, drag=False, gravity=False)
    U, aoa = 0.1, math.radians(20.0)
    u, v = U * math.cos(aoa), U * math.sin(aoa)
    sim.reset(velocity=(u, v, 0.0))
    e0 = sim.kinetic_energy()
    m11, m22 = hull.added_mass[:2]
    mass = float(hull.mass(p.v_max))
    izz = float(hull.inertia(p.v_max)[2]) + hull.added_mass[5]
    assert e0 == pytest.approx(0.5 * ((mass + m11) * u * u + (mass + m22) * v * v), rel=1e-12)
    sim.step(0.0, 1)
    r_dot = sim.angular_velocity[0, 2] / DT
    assert r_dot == pytest.approx((m11 - m22) * u * v / izz, rel=1e-9)
    assert r_dot < 0  # turns the nose away from the flow: toward broadside
    _run(sim, 10.0 - DT, omega=0.0, interval=100)
    assert abs(sim.angular_velocity[0, 2]) > 0.05  # it did turn
    drift = sim.kinetic_energy() / e0 - 1.0
    assert abs(drift) < 1e-3
    # the drift is the first-order integrator's: it doubles with the step (no model error)
    coarse = FreeBodyPhysics(p, hull=hull, drag=False, gravity=False, physics_dt=2 * DT)
    coarse.reset(velocity=(u, v, 0.0))
    _run(coarse, 10.0, omega=0.0, interval=100)
    assert (coarse.kinetic_energy() / e0 - 1.0) / drift == pytest.approx(2.0, rel=0.05)


def test_metacentric_pitch_period():
    """Released at 10 degrees of pitch: T = 2 pi sqrt(J / (M g h)) / agm(1, cos(theta0 / 2)), with
    J the pitch inertia about O plus added inertia, less the surge coupling of the offset centre of
    mass, and the finite-amplitude factor of the pendulum's restoring moment -M g h sin(theta)
    (2 K(sin(theta0/2)) / pi = 1 / agm: 1.0019 at 10 degrees; issue 26 item 6)."""
    p = load_prototype("prototype1")
    hull = FreeHull.from_prototype(p)  # default h
    h = hull.cb_offset
    mass = float(hull.mass(p.v_max))
    m11, m55 = hull.added_mass[0], hull.added_mass[4]
    i_g = float(hull.inertia(p.v_max)[1])
    J = i_g + m55 + mass * h * h * m11 / (mass + m11)
    small = 2 * math.pi * math.sqrt(J / (mass * GRAVITY * h))
    a, b = 1.0, math.cos(math.radians(5.0))
    for _ in range(8):  # the arithmetic-geometric mean converges quadratically
        a, b = 0.5 * (a + b), math.sqrt(a * b)
    period = small / a
    assert small == pytest.approx(1.1947, abs=1e-4) and period == pytest.approx(1.1970, abs=1e-4)

    def measure(drag):
        sim = FreeBodyPhysics(p, hull=hull, drag=drag)
        sim.reset(attitude=(0.0, math.radians(10.0), 0.0))
        t, pitch = [], []
        for _ in range(int(4.5 * period / (10 * DT))):
            sim.step(0.0, 10)
            t.append(sim.time[0])
            pitch.append(sim.euler[0, 1])
        t, pitch = np.array(t), np.array(pitch)
        down = np.nonzero((pitch[:-1] > 0) & (pitch[1:] <= 0))[0]
        crossings = t[down] + (t[down + 1] - t[down]) * pitch[down] / (pitch[down] - pitch[down + 1])
        assert len(crossings) >= 3
        assert np.max(pitch) <= math.radians(10.0) + 1e-9  # no energy gained
        return float(np.mean(np.diff(crossings)))

    # without drag the simulation meets the finite-amplitude period to ~1e-6 (the small-angle
    # one it misses by 0.19 %); with drag the period is 0.12 % shorter (the swing decays)
    assert measure(False) == pytest.approx(period, rel=1e-5)
    assert measure(True) == pytest.approx(period, rel=5e-3)


# -- the nozzle -------------------------------------------------------------------------------
def test_thrust_wrench_geometry():
    p = load_prototype("prototype1")
    hull = FreeHull.from_prototype(p, thrust_line_height=FreeHull.from_prototype(p).cb_offset)  # on O's axis
    a = hull.semi_axes[0]
    assert hull.nozzle_position == (-a, 0.0, 0.0)
    d = 0.3
    f, m = hull.thrust_wrench(2.0, 0.0, d)
    np.testing.assert_allclose(f, [2 * math.cos(d), 2 * math.sin(d), 0.0], atol=1e-15)
    np.testing.assert_allclose(m, [0.0, 0.0, -a * 2 * math.sin(d)], atol=1e-15)
    f, m = hull.thrust_wrench(2.0, d, 0.0)
    np.testing.assert_allclose(f, [2 * math.cos(d), 0.0, -2 * math.sin(d)], atol=1e-15)
    np.testing.assert_allclose(m, [0.0, -a * 2 * math.sin(d), 0.0], atol=1e-15)
    # the default thrust line passes through r_G, h below O: the axial thrust's moment about O
    # is h tau nose-up (negative about y), zero about r_G
    low = FreeHull.from_prototype(p)
    h = low.cb_offset
    assert low.nozzle_position == (-a, 0.0, -h)
    f, m = low.thrust_wrench(2.0)
    np.testing.assert_allclose(m, [0.0, -h * 2.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(m + np.cross([0.0, 0.0, h], f), 0.0, atol=1e-15)  # about r_G


def test_nozzle_servo_first_order_and_limits():
    servo = NozzleServo(2, limit=math.radians(30), time_constant=0.1)
    mid = servo.advance([[0.2, -0.1], [1.0, -1.0]], 0.01, 10)  # 0.1 s: one time constant
    np.testing.assert_allclose(servo.angles[0], np.array([0.2, -0.1]) * (1 - math.exp(-1)), rtol=1e-12)
    np.testing.assert_allclose(servo.angles[1], np.array([1, -1]) * math.radians(30) * (1 - math.exp(-1)),
                               rtol=1e-12)
    np.testing.assert_allclose(mid[0, 0], np.array([0.2, -0.1]) * (1 - math.exp(-0.05)), rtol=1e-12)
    with pytest.raises(ParameterError, match="nozzle_command"):
        servo.advance([[float("nan"), 0.0], [0.0, 0.0]], 0.01, 1)
    fixed = NozzleServo(1, steerable=False)
    fixed.advance(None, 0.01, 3)
    with pytest.raises(ParameterError, match="fixed"):
        fixed.advance([0.0, 0.1], 0.01, 1)


def test_yawed_nozzle_turns_steadily_by_its_sign():
    p = load_prototype("prototype1")
    hull = FreeHull.from_prototype(p, steerable_nozzle=True)
    rates = {}
    for sign in (1.0, -1.0):
        sim = FreeBodyPhysics(p, hull=hull)
        delta = sign * math.radians(20.0)
        yaw = []
        for _ in range(240):  # 12 s
            sim.step(OMEGA, 50, (0.0, delta))
            yaw.append(sim.euler[0, 2])
        yaw = np.unwrap(np.array(yaw))
        early = (yaw[159] - yaw[79]) / 4.0  # rad/s over 4-8 s
        late = (yaw[239] - yaw[159]) / 4.0  # rad/s over 8-12 s
        assert late == pytest.approx(early, rel=0.15)  # steady turn
        assert math.copysign(1.0, late) == -sign  # a nozzle yawed by +delta pushes the tail to +y
        rates[sign] = late
    assert rates[1.0] == pytest.approx(-rates[-1.0], rel=1e-9)  # mirror symmetry
    assert abs(rates[1.0]) > 0.01


# -- batched and robust -----------------------------------------------------------------------
def test_batch_equals_single():
    p = load_prototype("prototype2")
    hull = FreeHull.from_prototype(p, steerable_nozzle=True)
    current = (0.03, -0.02, 0.01)
    rng = np.random.default_rng(3)
    n, intervals = 3, 20
    omegas = rng.uniform(0.0, 12.0, (intervals, n))
    nozzles = rng.uniform(-0.6, 0.6, (intervals, n, 2))
    batch = FreeBodyBatch(p, n, hull=hull, current=current, nthread=1)
    batch.reset(attitude=(0.1, -0.2, 0.3), velocity=(0.05, 0.01, 0.0))
    singles = [FreeBodyPhysics(p, hull=hull, current=current) for _ in range(n)]
    for s in singles:
        s.reset(attitude=(0.1, -0.2, 0.3), velocity=(0.05, 0.01, 0.0))
    for k in range(intervals):
        batch.step(omegas[k], 50, nozzles[k])
        for i, s in enumerate(singles):
            s.step(omegas[k, i], 50, nozzles[k, i])
    for i, s in enumerate(singles):
        np.testing.assert_allclose(batch.qpos[i], s.data.qpos, rtol=0, atol=1e-9)
        np.testing.assert_allclose(batch.qvel[i], s.data.qvel, rtol=0, atol=1e-9)
    assert np.ptp(batch.position[:, 1]) > 1e-3  # the vehicles did differ


def test_ten_thousand_random_steps_stay_finite():
    p = load_prototype("prototype3")
    hull = FreeHull.from_prototype(p, steerable_nozzle=True)
    n = 8
    batch = FreeBodyBatch(p, n, hull=hull, current=(0.05, 0.02, -0.01), nthread=1)
    batch.reset(attitude=(0.3, 0.2, -1.0), angular_velocity=(0.5, -0.3, 0.2))
    rng = np.random.default_rng(11)
    for _ in range(200):  # 200 intervals of 50 steps
        batch.step(rng.uniform(0.0, 20.0, n), 50, rng.uniform(-1.0, 1.0, (n, 2)))
        assert np.all(np.isfinite(batch.qpos)) and np.all(np.isfinite(batch.qvel))
    assert np.all(np.abs(batch.servo.angles) <= hull.nozzle_limit + 1e-12)
    np.testing.assert_allclose(np.linalg.norm(batch.qpos[:, 3:7], axis=1), 1.0, atol=1e-9)


# -- mass and buoyancy ------------------------------------------------------------------------
def test_neutral_at_every_water_volume():
    for name in PROTOTYPES:
        p = load_prototype(name)
        hull = FreeHull.from_prototype(p)
        water = np.linspace(p.v_max - p.max_ejected_volume, p.v_max, 7)
        np.testing.assert_allclose(hull.buoyancy(water), hull.mass(water) * GRAVITY, rtol=1e-14)


def test_bad_inputs_raise():
    p = load_prototype("prototype1")
    with pytest.raises(ParameterError, match="current"):
        FreeBodyPhysics(p, current=(0.0, float("nan"), 0.0))
    with pytest.raises(ParameterError, match="cb_offset"):
        FreeHull.from_prototype(p, cb_offset=-0.01)
    with pytest.raises(ParameterError, match="m22"):
        FreeHull.from_prototype(p, m22=float("inf"))
    with pytest.raises(ParameterError, match="nozzle_limit"):
        FreeHull.from_prototype(p, nozzle_limit=2.0)
    with pytest.raises(ParameterError, match="thrust_line_height"):
        FreeHull.from_prototype(p, thrust_line_height=float("nan"))
    sim = FreeBodyPhysics(p)
    with pytest.raises(ParameterError, match="omega_command"):
        sim.step(float("nan"), 5)
    with pytest.raises(ParameterError, match="nozzle_command"):
        sim.step(5.0, 5, (0.0, 0.2))  # the paper's prototypes have a fixed nozzle
    with pytest.raises(ParameterError, match="attitude"):
        sim.reset(attitude=(0.0, 0.0))
    with pytest.raises(ParameterError, match="n_steps"):
        sim.step(5.0, 0)
    steer = FreeBodyPhysics(p, hull=FreeHull.from_prototype(p, steerable_nozzle=True))
    with pytest.raises(ParameterError, match="nozzle_command"):
        steer.step(5.0, 5, (0.1, 0.2, 0.3))


def test_uniform_current_is_a_change_of_frame():
    """In a uniform current w the motion relative to the water is the still-water motion: positions
    differ by w t (Galilean invariance of drag, added mass and its velocity terms; gravity on)."""
    p = load_prototype("prototype1")
    hull = FreeHull.from_prototype(p, steerable_nozzle=True)
    w = np.array([0.04, -0.03, 0.02])
    still = FreeBodyPhysics(p, hull=hull)
    moving = FreeBodyPhysics(p, hull=hull, current=w)
    start = dict(attitude=(0.2, -0.3, 0.5), angular_velocity=(0.3, -0.2, 0.4))
    still.reset(velocity=(0.05, 0.02, -0.01), **start)
    R = quat_to_mat(euler_to_quat(*start["attitude"]))
    moving.reset(velocity=(0.05, 0.02, -0.01) + R.T @ w, **start)
    for k in range(40):
        cmd = (0.1 * math.sin(k), -0.2 * math.cos(k))
        still.step(OMEGA, 50, cmd)
        moving.step(OMEGA, 50, cmd)
    np.testing.assert_allclose(moving.position[0] - w * moving.time[0], still.position[0], atol=1e-9)
    np.testing.assert_allclose(moving.data.qpos[3:7], still.data.qpos[3:7], atol=1e-9)
    np.testing.assert_allclose(moving.velocity[0] - w, still.velocity[0], atol=1e-9)
    assert np.linalg.norm(still.position[0]) > 0.05  # it swam


def test_batch_partial_reset_restarts_only_those_vehicles():
    p = load_prototype("prototype1")
    batch = FreeBodyBatch(p, 2, nthread=1)
    batch.reset(attitude=(0.0, 0.2, 0.0))
    batch.step(OMEGA, 200)
    before = batch.qpos[0].copy()
    batch.reset([1], attitude=(0.0, 0.2, 0.0))
    np.testing.assert_array_equal(batch.qpos[0], before)
    assert batch.actuator.time[1] == 0.0 and batch.actuator.time[0] > 0.0
    single = FreeBodyPhysics(p)
    single.reset(attitude=(0.0, 0.2, 0.0))
    batch.step(OMEGA, 100)
    single.step(OMEGA, 100)
    np.testing.assert_allclose(batch.qpos[1], single.data.qpos, atol=1e-12)
