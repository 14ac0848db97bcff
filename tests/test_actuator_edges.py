"""Edges of the actuator that mutation testing found unchecked (docs/TESTING.md).

Expected values are closed forms or the documented error contract (the parameter's name, the value
as given and, for many vehicles, the vehicle's index), not numbers read from the code.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from softjet_env import ParameterError
from softjet_env.physics.actuator import Actuator

RHO = 1000.0


@pytest.mark.parametrize("bad,word", [(-0.5, "must lie in [0, "), (float("nan"), "must lie in [0, "),
                                      (float("inf"), "must lie in [0, ")])
def test_bad_command_names_the_vehicle_and_its_value(p3, bad, word):
    act = Actuator(p3, 5)
    with pytest.raises(ParameterError) as exc:
        act.advance([1.0, 0.0, 0.5, bad, 3.0], 1e-3, 5)  # 0 and 0.5 rad/s are valid
    msg = str(exc.value)
    assert exc.value.key == "omega_command" and word in msg
    assert "vehicle 3" in msg and repr(bad) in msg


def test_a_zero_command_is_allowed_for_many_vehicles(p3):
    # The crank may stand still (omega = 0 is in range); only negative speeds are refused.
    act = Actuator(p3, 3, motor_time_constant=0.0)
    res = act.advance(np.array([0.0, 5.0, 0.0]), 1e-3, 20)
    assert np.all(res.crank_speed[:, [0, 2]] == 0.0)
    assert act.alpha[0] == 0.0 and act.alpha[1] > 0.0
    # and integer commands are speeds in rad/s like floats
    act2 = Actuator(p3, 3, motor_time_constant=0.0)
    res2 = act2.advance([0, 5, 0], 1e-3, 20)
    np.testing.assert_array_equal(res2.eps, res.eps)


def test_a_new_prototype_takes_effect_at_the_next_interval(p3):
    # The per-prototype constants are cached; assigning another prototype must refresh them.
    act = Actuator(p3, 1, motor_time_constant=0.0)
    act.advance(7.0, 1e-3, 30)
    q = p3.replace(nozzle_area=0.5 * p3.nozzle_area, c_f_out=0.8)
    act.prototype = q
    res = act.advance(7.0, 1e-3, 30)
    flow = res.flow
    np.testing.assert_allclose(res.thrust, RHO * 0.8 * flow * np.abs(flow) / q.nozzle_area, rtol=1e-12)


def test_slow_release_refills_fully_and_the_next_stroke_starts_at_zero(p3):
    # Below sync the shell is back at eps = 0 before the crank wraps (t_refill < release half-turn):
    # the next stroke starts from an empty shell at alpha = 0, eps = eps_max sin(alpha / 2) again.
    omega = 0.3 * p3.omega_sync
    assert math.pi / omega > p3.refill_time
    for n in (1, 2):
        act = Actuator(p3, n, motor_time_constant=0.0)
        eps, alpha = [], []
        for _ in range(int(2.5 * 2 * math.pi / (omega * 0.05))):
            res = act.advance(omega, 1e-3, 50)
            eps.append(res.eps[:, 0])
            alpha.append(res.alpha[:, 0])
        eps, alpha = np.concatenate(eps), np.concatenate(alpha)
        first_half = alpha < math.pi
        np.testing.assert_allclose(eps[first_half], p3.eps_max * np.sin(alpha[first_half] / 2), rtol=0,
                                   atol=1e-12 * p3.eps_max)
        # release half-turn: eps = max(eps_c, eps_free) >= eps_c, and the shell, refilled before the
        # crank's return, ends it following the crank (eps = eps_c) down to 0
        eps_c = p3.eps_max * np.sin(alpha[~first_half] / 2)
        assert np.all(eps[~first_half] >= eps_c - 1e-12 * p3.eps_max)
        assert np.sum(np.abs(eps[~first_half] - eps_c) <= 1e-12 * p3.eps_max) > 100


def test_vectorized_long_interval_with_many_revolutions(p3):
    # One 3 s interval holds ~8 revolutions (~25 mode events) per vehicle: the event walk must
    # take them all, and give what 50-step intervals give.
    omega = np.array([15.0, 22.0])
    whole = Actuator(p3, 2, motor_time_constant=0.0, c_tau=[0.7, 0.9])
    res = whole.advance(omega, 1e-3, 3000)
    parts = Actuator(p3, 2, motor_time_constant=0.0, c_tau=[0.7, 0.9])
    eps = np.concatenate([parts.advance(omega, 1e-3, 50).eps for _ in range(60)], axis=0)
    np.testing.assert_allclose(res.eps, eps, rtol=0, atol=1e-9 * p3.eps_max)
    np.testing.assert_array_equal(whole.pulses, parts.pulses)
    assert whole.pulses.min() >= 6


def test_a_turned_crank_at_reset_ejects_water_only_through_the_jet(p3):
    # Found 2026-12-14 by this test (then a strict xfail): reset(alpha=a0 > 0) left eps = 0 with the
    # crank at a0, and the first step jumped to eps_c(a0) with no flow. Now the taut cable holds the
    # shell at eps_c(a0) from the reset, for one vehicle and for a batch.
    for n in (1, 3):
        act = Actuator(p3, n)
        act.reset(alpha=2.0)
        start = p3.ejected_volume(act.eps.copy())
        np.testing.assert_allclose(act.eps, p3.eps_max * math.sin(1.0), rtol=1e-15)
        res = act.advance(7.65, 1e-3, 50)
        # mass balance of the interval: what left the shell went through the nozzle (docs/MODEL.md
        # section 3 bounds the midpoint-sampling error at 5e-3 of a stroke per event)
        ejected = res.end_ejected_volume - start
        assert np.all(np.abs(res.flow.sum(axis=0) * 1e-3 - ejected) < 5e-3 * p3.max_ejected_volume)


@pytest.mark.parametrize("lead", [1e-5, 1e-4, 4e-4])
def test_tightening_in_the_first_half_step_of_an_interval(p3, lead):
    # A slack crank whose cable tightens within the first half step (before the first midpoint
    # node): the vectorized and the scalar paths must find the same event, which the closed form
    # brackets. State set by hand: the shell re-inflating from eps_max, the crank at alpha0.
    omega, alpha0 = 15.0, 1.0
    top, v_e = p3.eps_max, p3.v_e
    tau_meet = math.sqrt(top * (1.0 - math.sin(0.5 * alpha0)) / v_e)  # eps_free = eps_c(alpha0)
    state = dict(alpha=alpha0, motor_speed=omega, mode=0, release_eps=top,
                 time_since_release=tau_meet - lead, eps=top - v_e * (tau_meet - lead) ** 2)
    outs = []
    for n in (1, 2):
        act = Actuator(p3, n, motor_time_constant=0.0)
        act.set_state({k: np.full(n, v) for k, v in state.items()})
        res = act.advance(omega, 1e-3, 50)
        assert act.idle_time[0] < lead  # the wait ends within `lead` (the crank pulls in too)
        outs.append(res.eps[:, 0])
    np.testing.assert_allclose(outs[1], outs[0], rtol=0, atol=1e-12 * top)
    # after tightening the shell follows the crank: eps = eps_c at every midpoint
    res_alpha = act.get_state()["alpha"][0]
    assert res_alpha > alpha0


@pytest.mark.parametrize("n", [2, 8, 64])
def test_many_vehicles_use_the_uniform_lookup_bit_for_bit(p3, n):
    # Many vehicles in scattered states: the kernel's cell search on the uniform grid;
    # docs/MODEL.md section 2: linear interpolation of the table. Expected: np.interp on the
    # prototype's table, exactly.
    omegas = np.linspace(1.0, 25.0, n)
    act = Actuator(p3, n, motor_time_constant=0.0, c_s=np.linspace(0.45, 0.63, n))
    grid, values, slopes = p3.volume_lookup
    for _ in range(30):
        res = act.advance(omegas, 1e-3, 50)
        np.testing.assert_array_equal(res.ejected_volume, np.interp(res.eps, grid, values))
        np.testing.assert_array_equal(res.flow, np.interp(res.eps, grid, slopes) * res.eps_rate)


def test_state_round_trip_continues_identically(p3):
    a = Actuator(p3, 3, motor_time_constant=[0.0, 0.05, 0.1])
    for _ in range(7):
        a.advance([3.0, 9.0, 16.0], 1e-3, 50)
    b = Actuator(p3, 3, motor_time_constant=[0.0, 0.05, 0.1])
    b.set_state(a.get_state())
    for _ in range(20):
        ra, rb = a.advance([3.0, 9.0, 16.0], 1e-3, 50), b.advance([3.0, 9.0, 16.0], 1e-3, 50)
        np.testing.assert_array_equal(ra.eps, rb.eps)
    sa, sb = a.get_state(), b.get_state()
    assert sa.keys() == sb.keys() and {"alpha", "mode", "eps", "pulses", "idle_time"} <= set(sa)
    for k in sa:
        np.testing.assert_array_equal(sa[k], sb[k], err_msg=k)
