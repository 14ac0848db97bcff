"""The numpy reference integrator of the hull equation (paper eq 9).

    (M_th + rho V(t) + X_AM) dU/dt = -1/2 rho C_d A_ref U|U| + tau(t)
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from two_coordinate_hull import SurgePlusIdle

from softjet_env import ParameterError, simulate_reference

RHO = 1000.0
P3_TEST_OMEGA = 7.65


def test_mean_speed_converges_with_the_step(p3):
    coarse = simulate_reference(p3, P3_TEST_OMEGA, duration=25.0, dt=1e-3)
    fine = simulate_reference(p3, P3_TEST_OMEGA, duration=25.0, dt=5e-4)
    assert coarse.mean_speed > 0.0  # the vehicle swims forward
    assert coarse.mean_speed == pytest.approx(fine.mean_speed, rel=5e-3)
    assert coarse.pulses == fine.pulses
    assert coarse.duration == pytest.approx(25.0) and fine.duration == pytest.approx(25.0)
    assert coarse.mean_speed == pytest.approx(coarse.x[-1] / 25.0, rel=1e-12)
    assert coarse.pulse_rate == pytest.approx(coarse.pulses / 25.0)
    n = 25000
    for key in ("t", "x", "U", "eps", "thrust", "flow", "water_volume", "drag", "crank_speed", "taut"):
        assert coarse[key].shape == (n,)
        assert np.all(np.isfinite(coarse[key]))
    np.testing.assert_allclose(coarse.t, (np.arange(n) + 1) * 1e-3, rtol=1e-12)


@pytest.mark.parametrize("u0", [0.2, -0.15])
def test_coasting_follows_the_quadratic_drag_closed_form(p3, u0):
    # No thrust, no crank: M_eff dU/dt = -k U|U| with constant mass, so
    # U = U0 / (1 + k |U0| t / M_eff) and x = sign(U0) (M_eff / k) ln(1 + k |U0| t / M_eff).
    res = simulate_reference(p3, 0.0, duration=5.0, dt=1e-3, u0=u0, thrust=False)
    k = 0.5 * RHO * p3.c_d * math.pi * p3.sections[0].radius ** 2
    m_eff = p3.mass + RHO * p3.v_max + p3.added_mass
    s = k * abs(u0) * res.t / m_eff
    np.testing.assert_allclose(res.U, u0 / (1.0 + s), rtol=1e-6)
    np.testing.assert_allclose(res.x, math.copysign(1.0, u0) * m_eff / k * np.log1p(s), rtol=1e-6)
    assert np.all(res.eps == 0.0) and np.all(res.water_volume == p3.v_max)
    # drag is reported at step midpoints, -k U|U|
    u_mid = 0.5 * (np.concatenate([[u0], res.U[:-1]]) + res.U)
    np.testing.assert_allclose(res.drag, -k * u_mid * np.abs(u_mid), rtol=1e-12)


def test_no_thrust_means_no_motion_even_with_a_moving_shell(p3):
    res = simulate_reference(p3, P3_TEST_OMEGA, duration=3.0, dt=1e-3, thrust=False)
    assert np.all(res.U == 0.0) and np.all(res.x == 0.0)
    assert res.eps.max() == pytest.approx(p3.eps_max, rel=1e-3)  # the shell still pulses
    assert np.all(res.thrust == 0.0)


def test_momentum_balance_without_drag(p3):
    q = p3.replace(c_d=1e-9)
    dt = 1e-3
    res = simulate_reference(q, P3_TEST_OMEGA, duration=10.0, dt=dt, motor_time_constant=0.0)
    impulse = float(np.sum(res.thrust) * dt)
    mass = q.mass + RHO * res.water_volume + q.added_mass
    dU = np.diff(np.concatenate([[0.0], res.U]))
    assert impulse > 0.0
    assert impulse == pytest.approx(float(np.sum(mass * dU)), rel=1e-6)
    # Eq 9 carries no rho dV/dt U term, so the final momentum is only roughly the impulse (the
    # mass varies by the 120 mL stroke, ~15%).
    final_momentum = (q.mass + RHO * res.water_volume[-1] + q.added_mass) * res.U[-1]
    assert final_momentum == pytest.approx(impulse, rel=0.15)


def test_callable_command_is_held_per_control_interval(p3):
    const = simulate_reference(p3, P3_TEST_OMEGA, duration=2.0)
    func = simulate_reference(p3, lambda t: P3_TEST_OMEGA, duration=2.0)
    np.testing.assert_array_equal(const.x, func.x)
    # a step change in the command takes effect at the next control interval
    stepped = simulate_reference(p3, lambda t: 0.0 if t < 1.0 else P3_TEST_OMEGA, duration=2.0,
                                 motor_time_constant=0.0)
    assert np.all(stepped.eps[:1000] == 0.0)
    assert stepped.eps[1001] > 0.0


@pytest.mark.parametrize("kwargs,key", [(dict(duration=0.0), "duration"), (dict(duration=float("nan")), "duration"),
                                        (dict(dt=0.0), "dt"), (dict(dt=-1e-3), "dt")])
def test_bad_run_parameters(p3, kwargs, key):
    with pytest.raises(ParameterError) as exc:
        simulate_reference(p3, P3_TEST_OMEGA, **kwargs)
    assert exc.value.key == key


def test_reference_refuses_a_prototype_name_and_says_how_to_load_one():
    # physics/ takes Prototype objects; the name-to-file step belongs to the prototypes layer above
    with pytest.raises(ParameterError, match=r"^prototype: needs a Prototype \(e.g. softjet_env.load_prototype\('prototype3'\)"):
        simulate_reference("prototype3", P3_TEST_OMEGA, duration=1.0)


# -- the Hull protocol ---------------------------------------------------------------------------
def test_surge_hull_implements_the_protocol_with_eq_9s_terms(p3):
    from softjet_env.physics.hull import Hull, SurgeHull

    hull = SurgeHull.from_prototype(p3)
    assert isinstance(hull, Hull) and hull.dof == 1 and hull.coordinates == ("x",)
    v = np.array([0.0, 1e-4, 330e-6])
    m = hull.mass_matrix(v)
    assert m.shape == (3, 1, 1)
    np.testing.assert_allclose(m[:, 0, 0], p3.mass + RHO * v + p3.added_mass, rtol=1e-15)
    np.testing.assert_allclose(hull.added_mass_matrix(v)[:, 0, 0], p3.added_mass, rtol=0)
    k = 0.5 * RHO * p3.c_d * math.pi * p3.sections[0].radius ** 2
    u = np.array([-0.2, 0.0, 0.07])
    np.testing.assert_allclose(hull.drag(u), -k * u * np.abs(u), rtol=1e-12)
    assert hull.drag(0.07) == pytest.approx(-k * 0.07**2, rel=1e-12)  # plain numbers too
    np.testing.assert_array_equal(hull.jet_force([1.5, -0.25]), [[1.5], [-0.25]])


def test_reference_integrator_runs_through_the_hull_protocol(p3):
    from softjet_env.physics.hull import Hull, SurgeHull

    surge = simulate_reference(p3, P3_TEST_OMEGA, duration=3.0)
    two = SurgePlusIdle(SurgeHull.from_prototype(p3))
    assert isinstance(two, Hull)
    multi = simulate_reference(p3, P3_TEST_OMEGA, duration=3.0, hull=two)
    # surge is decoupled from the idle coordinate: the same trajectory (2 x 2 inverses vs divisions)
    np.testing.assert_allclose(multi.U, surge.U, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(multi.x, surge.x, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(multi.drag, surge.drag, rtol=1e-9, atol=1e-12)
    # a hull with twice the drag coefficient, passed as ``hull``, swims slower
    slow = simulate_reference(p3, P3_TEST_OMEGA, duration=3.0,
                              hull=SurgeHull.from_prototype(p3, c_d=2 * p3.c_d))
    assert 0.0 < slow.x[-1] < surge.x[-1]
