"""Crank, cable and shell (paper eqs 6-8), the first-order motor, and the jet (eqs 10-13).

Expected values come from closed forms written here: the crank schedule at constant speed, the
periodic slack regime solved with brentq, the motor's exponential, and tau = sign(Q) rho C_f Q^2/A.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from softjet_env import ParameterError
from softjet_env.limits import MAX_CRANK_SPEED
from softjet_env.physics.actuator import LOADED, RELEASE, SLACK, Actuator
from softjet_env.physics.jet import jet_thrust, nozzle_speed

RHO = 1000.0
KEYS = ("eps", "eps_rate", "alpha", "crank_speed", "taut", "flow", "thrust", "water_volume",
        "ejected_volume")
P3_TEST_OMEGA = 7.65


def run(act, omega, dt, n_steps, chunk=None):
    """Advance in control intervals of ``chunk`` steps (default 0.05 s); concatenated outputs."""
    chunk = chunk or max(1, int(round(0.05 / dt)))
    parts = {k: [] for k in KEYS}
    done = 0
    while done < n_steps:
        k = min(chunk, n_steps - done)
        res = act.advance(omega, dt, k)
        assert res.n_steps == k and res.dt == dt
        for key in KEYS:
            parts[key].append(getattr(res, key))
        done += k
    return {k: np.concatenate(v, axis=0)[:, 0] if v[0].shape[1] == 1 else np.concatenate(v, axis=0)
            for k, v in parts.items()}


def steady_cycle(proto, omega, dt, warmup_cycles=4):
    """Per-step flow and thrust over one cycle from a release (alpha = pi) to the next, in the
    periodic regime, plus the ejected volume of the end states bounding it."""
    act = Actuator(proto, 1, motor_time_constant=0.0)
    period = math.pi * (1.0 + 1.0 / proto.c_tau) / omega
    run(act, omega, dt, int(round(warmup_cycles * period / dt)))
    start = int(act.pulses[0])
    while act.pulses[0] == start:
        act.advance(omega, dt, 1)
    v0 = float(proto.ejected_volume(act.eps[0]))
    flows, thrusts = [], []
    mark = int(act.pulses[0])
    while act.pulses[0] == mark:
        res = act.advance(omega, dt, 1)
        flows.append(res.flow[0, 0])
        thrusts.append(res.thrust[0, 0])
    v1 = float(proto.ejected_volume(act.eps[0]))
    return np.array(flows), np.array(thrusts), v0, v1


# -- slow crank: the shell follows it -----------------------------------------------------------
def test_slow_crank_shell_follows_crank(p3):
    omega, dt, n = 1.0, 1e-3, 20000
    act = Actuator(p3, 1, motor_time_constant=0.0)
    out = run(act, omega, dt, n)
    top = p3.c_s * 2.0 * p3.crank_length
    np.testing.assert_allclose(out["eps"], top * np.sin(out["alpha"] / 2.0), rtol=0, atol=1e-12)
    assert np.all(out["taut"])
    assert act.idle_time[0] == 0.0
    # Crank schedule: the loaded half-turn at C_tau omega, the free half at omega, no waiting.
    t_loaded = math.pi / (p3.c_tau * omega)
    period = t_loaded + math.pi / omega
    phase = ((np.arange(n) + 0.5) * dt) % period
    alpha = np.where(phase < t_loaded, p3.c_tau * omega * phase, math.pi + omega * (phase - t_loaded))
    np.testing.assert_allclose(out["alpha"], alpha, rtol=0, atol=1e-9)
    np.testing.assert_allclose(out["crank_speed"], np.where(phase < t_loaded, p3.c_tau * omega, omega),
                               rtol=1e-12)
    # a pulse is counted at each release (alpha = pi, the end of a loaded half-turn)
    assert act.pulses[0] == int((n * dt - t_loaded) // period) + 1
    assert act.time[0] == pytest.approx(n * dt, rel=1e-12)


def test_outputs_are_consistent_with_the_volume_law(p3):
    act = Actuator(p3, 1, motor_time_constant=0.05)
    out = run(act, 9.0, 1e-3, 4000)
    np.testing.assert_allclose(out["ejected_volume"], p3.ejected_volume(out["eps"]), rtol=1e-7,
                               atol=1e-7 * p3.max_ejected_volume)  # linear lookup in the hot loop
    np.testing.assert_allclose(out["water_volume"] + out["ejected_volume"], p3.v_max, rtol=1e-12)
    np.testing.assert_allclose(out["flow"], p3.dejected_volume_deps(out["eps"]) * out["eps_rate"],
                               rtol=1e-6, atol=1e-6 * np.max(np.abs(out["flow"])))
    assert np.all(out["eps"] >= 0.0) and np.all(out["eps"] <= p3.eps_max * (1 + 1e-12))
    assert np.all((out["alpha"] >= 0.0) & (out["alpha"] < 2 * math.pi))


# -- fast crank: the cable goes slack -------------------------------------------------------------
def test_fast_crank_idles_as_the_closed_form_predicts(p3):
    omega, dt = 15.0, 1e-3
    assert omega / (math.pi * (1 + 1 / p3.c_tau)) > p3.f_sync
    act = Actuator(p3, 1, motor_time_constant=0.0)
    out, record = {k: [] for k in KEYS}, []
    for _ in range(300):  # 15 s
        res = act.advance(omega, dt, 50)
        for k in KEYS:
            out[k].append(getattr(res, k)[:, 0])
        record.append((int(act.pulses[0]), float(act.idle_time[0])))
    out = {k: np.concatenate(v) for k, v in out.items()}
    eps, alpha, taut = out["eps"], out["alpha"], out["taut"]
    top = p3.eps_max

    # Independent periodic regime. Each release is at eps = top (alpha = pi, t = 0); the crank
    # returns at omega, eps_c = top cos(omega t / 2), below the shell's top - V_e t^2 (slack); it
    # wraps at t1 = pi / omega and then climbs, top sin(omega (t - t1) / 2), until it meets the
    # inflating shell: that wait is the idle time of the revolution.
    t1 = math.pi / omega
    t = np.linspace(0.0, t1, 200)[1:]
    assert np.all(top * np.cos(omega * t / 2) < top - p3.v_e * t**2)
    t_tight = brentq(lambda s: top * math.sin(omega * (s - t1) / 2) - (top - p3.v_e * s * s),
                     t1, t1 + math.pi / omega, xtol=1e-14)
    idle_per_rev = t_tight - t1
    eps_tight = top - p3.v_e * t_tight**2

    second_half = alpha > math.pi
    assert np.any(~taut & second_half), "slack during refill"
    assert np.any(~taut & ~second_half), "slack wait at the start of the stroke"
    # The stroke resumes from a partly inflated shell, where the closed form says.
    starts = np.nonzero(taut[1:] & ~taut[:-1] & ~second_half[1:])[0] + 1
    assert starts.size >= 10
    assert np.all(eps[starts] > 0.05 * top)
    # measured 1.07e-2: the sample is a step midpoint, up to one step of the stroke after tightening
    np.testing.assert_allclose(eps[starts[2:]], eps_tight, rtol=0.015)
    assert act.idle_time[0] > 0.0
    # Idle time per revolution from the accrual between successive releases.
    rec = np.array(record)
    change = np.nonzero(np.diff(rec[:, 0]) > 0)[0] + 1
    idle_at_release = rec[change, 1]
    per_rev = np.diff(idle_at_release[2:])
    np.testing.assert_allclose(per_rev, idle_per_rev, rtol=1e-9)  # measured 4.4e-14
    mean_rate = (change.size - 3) / (15.0 * (change[-1] - change[2]) / 300.0)
    assert mean_rate == pytest.approx(1.0 / (t_tight + math.pi / (p3.c_tau * omega)
                                             - (2.0 * math.asin(eps_tight / top)) / (p3.c_tau * omega)),
                                      rel=5e-3)  # measured 4.4e-4; releases located to 0.05 s


# -- thrust -----------------------------------------------------------------------------------------
@settings(max_examples=60, deadline=None, derandomize=True)
@given(q=st.one_of(st.just(0.0), st.floats(1e-12, 2e-3), st.floats(-2e-3, -1e-12)),  # Q^2 representable
       area=st.floats(1e-5, 1e-2), c_out=st.floats(0.1, 1.0), c_in=st.floats(0.1, 1.0))
def test_jet_thrust_closed_form_of_the_jet_helpers(q, area, c_out, c_in):
    # jet.jet_thrust / nozzle_speed (figures, users); the simulator's own thrust is checked below.
    c_f = c_out if q > 0 else c_in
    expected = math.copysign(RHO * c_f * q * q / area, q) if q != 0 else 0.0
    assert float(jet_thrust(q, area, c_out, c_in)) == pytest.approx(expected, rel=1e-12, abs=1e-300)
    assert float(nozzle_speed(q, area, c_out, c_in)) == pytest.approx(c_f * q / area, rel=1e-12, abs=1e-300)
    # forward thrust on expulsion, backward on ingestion
    assert np.sign(float(jet_thrust(q, area, c_out, c_in))) == np.sign(q)


@settings(max_examples=12, deadline=None, derandomize=True)
@given(area=st.floats(2e-4, 2e-3), c_out=st.floats(0.3, 1.0), c_in=st.floats(0.3, 1.0),
       omega=st.floats(2.0, 20.0), n=st.sampled_from([1, 3]))
def test_jet_thrust_closed_form(p3, area, c_out, c_in, omega, n):
    # What the simulator computes: the Actuator's thrust (all its paths) against
    # tau = sign(Q) rho C_f Q^2 / A_nz from its own flow, with C_f1 / C_f2 by the flow's sign.
    p = p3.replace(nozzle_area=area, c_f_out=c_out, c_f_in=c_in)
    act = Actuator(p, n, motor_time_constant=0.0)
    for _ in range(30):
        res = act.advance(omega, 1e-3, 50)
        q = res.flow
        c_f = np.where(q > 0, c_out, c_in)
        np.testing.assert_allclose(res.thrust, np.sign(q) * RHO * c_f * q * q / area, rtol=1e-12,
                                   atol=1e-300)


def test_thrust_sign_and_impulses_over_a_steady_cycle(p3):
    act = Actuator(p3, 1, motor_time_constant=0.0)
    out = run(act, P3_TEST_OMEGA, 1e-3, 5000)
    flow, thrust = out["flow"], out["thrust"]
    assert np.all(thrust[flow > 0] > 0) and np.all(thrust[flow < 0] < 0)
    c_f = np.where(flow > 0, p3.c_f_out, p3.c_f_in)
    np.testing.assert_allclose(thrust, RHO * c_f * flow * np.abs(flow) / p3.nozzle_area, rtol=1e-12)

    flows, thrusts, _, _ = steady_cycle(p3, P3_TEST_OMEGA, 1e-3)
    dt = 1e-3
    forward = thrusts[thrusts > 0].sum() * dt
    backward = -thrusts[thrusts < 0].sum() * dt
    assert forward > backward > 0  # Fig 17: the expulsion impulse is the larger
    # Both phases move the whole stroke volume.
    assert flows[flows > 0].sum() * dt == pytest.approx(p3.max_ejected_volume, rel=1e-3)
    assert -flows[flows < 0].sum() * dt == pytest.approx(p3.max_ejected_volume, rel=1e-3)
    # The inflow jet is slower than the outflow jet (Fig 17).
    q = nozzle_speed(flows, p3.nozzle_area, p3.c_f_out, p3.c_f_in)
    assert -q.min() < q.max()


# -- volume conservation ----------------------------------------------------------------------------
def test_flow_integral_equals_ejected_volume_change_when_shell_follows_crank(p3):
    # At 1 rad/s the shell follows the crank at every instant, so eps(t) has no kink inside a
    # step except the tiny one at eps = 0: midpoint flow integrates to the volume change.
    dt = 1e-3
    act = Actuator(p3, 1, motor_time_constant=0.05)
    act.advance(1.0, dt, 300)
    v_ref = p3.max_ejected_volume
    for n in (37, 500, 1234, 4000):
        v0 = float(p3.ejected_volume(act.eps[0]))
        out = run(act, 1.0, dt, n, chunk=37)
        v1 = float(p3.ejected_volume(act.eps[0]))
        assert abs(out["flow"].sum() * dt - (v1 - v0)) < 1e-7 * v_ref


def test_net_volume_over_a_cycle_is_small_and_shrinks_with_the_step(p3):
    net = {}
    for dt in (1e-3, 2e-4):
        flows, _, v0, v1 = steady_cycle(p3, P3_TEST_OMEGA, dt)
        assert abs(v1 - v0) < 1e-6 * p3.max_ejected_volume  # same state one cycle later
        net[dt] = abs(flows.sum() * dt) / p3.max_ejected_volume
    assert net[1e-3] < 1e-3
    assert net[2e-4] < 1e-4


# Flow is a step-midpoint sample: in the one step that holds a mode event (a jump of the flow)
# the sample sees one side of the jump. docs/MODEL.md bounds the resulting volume accounting
# error; these tests hold the code to those bounds.
def test_net_volume_over_a_cycle_is_zero(p3):
    flows, _, v0, v1 = steady_cycle(p3, P3_TEST_OMEGA, 1e-3)
    assert abs(v1 - v0) < 1e-6 * p3.max_ejected_volume
    assert abs(flows.sum() * 1e-3) < 1e-3 * p3.max_ejected_volume  # measured 2.1e-4


@pytest.mark.parametrize("omega", [P3_TEST_OMEGA, 15.0])
def test_flow_integral_equals_ejected_volume_change_any_interval(p3, omega):
    dt = 1e-3
    act = Actuator(p3, 1, motor_time_constant=0.0)
    act.advance(omega, dt, 300)
    for _ in range(20):
        v0 = float(p3.ejected_volume(act.eps[0]))
        out = run(act, omega, dt, 370, chunk=37)
        v1 = float(p3.ejected_volume(act.eps[0]))
        # measured up to 2.5e-4 (7.65 rad/s) and 5e-3 (15 rad/s, the tightening step) of a stroke
        assert abs(out["flow"].sum() * dt - (v1 - v0)) < 1e-2 * p3.max_ejected_volume


# -- vectorization ----------------------------------------------------------------------------------
def test_vectorized_vehicles_match_single_ones(p3):
    omega = np.array([0.5, 3.0, 7.65, 12.0, 20.0])
    c_s = np.array([0.3, 0.5, p3.c_s, 0.4, 0.6])
    v_e = np.array([0.05, 0.1, 0.2, 0.08, 0.12])
    c_tau = np.array([0.5, 0.7, p3.c_tau, 0.9, 1.0])
    tau_m = np.array([0.0, 0.02, 0.05, 0.1, 0.0])
    batch = Actuator(p3, 5, motor_time_constant=tau_m, c_s=c_s, v_e=v_e, c_tau=c_tau)
    singles = [Actuator(p3, 1, motor_time_constant=tau_m[i], c_s=c_s[i], v_e=v_e[i], c_tau=c_tau[i])
               for i in range(5)]
    got = {k: [] for k in KEYS}
    want = {k: [[] for _ in range(5)] for k in KEYS}
    for j in range(80):
        command = omega * (1.0 + 0.3 * math.sin(j / 7.0))  # a command that changes each interval
        res = batch.advance(command, 1e-3, 50)
        for k in KEYS:
            got[k].append(getattr(res, k))
        for i, single in enumerate(singles):
            r = single.advance(command[i], 1e-3, 50)
            for k in KEYS:
                want[k][i].append(getattr(r, k)[:, 0])
    for k in KEYS:
        g = np.concatenate(got[k], axis=0)
        w = np.stack([np.concatenate(want[k][i]) for i in range(5)], axis=1)
        assert g.shape == w.shape == (4000, 5)
        if k == "taut":
            assert np.array_equal(g, w)
            continue
        # rtol 1e-12; the absolute part (1e-12 of each series' scale) covers values crossing
        # zero and the 1e-13 s tolerance of the event solves.
        np.testing.assert_allclose(g, w, rtol=1e-12, atol=1e-12 * np.max(np.abs(w)), err_msg=k)
    for i, single in enumerate(singles):
        assert batch.pulses[i] == single.pulses[0]
        assert batch.mode[i] == single.mode[0]
        for k in ("alpha", "motor_speed", "idle_time", "time", "eps", "release_eps"):
            assert getattr(batch, k)[i] == pytest.approx(getattr(single, k)[0], rel=1e-12, abs=1e-12)
    assert batch.pulses[0] < batch.pulses[4]  # the vehicles really differ
    assert batch.idle_time[4] > 0.0 and batch.idle_time[0] == 0.0


@pytest.mark.parametrize("omega,time_constant,n", [(P3_TEST_OMEGA, 0.05, 5000), (15.0, 0.0, 3000),
                                                    (3.0, 0.05, 8000)])
def test_one_long_interval_equals_many_short_ones(p3, omega, time_constant, n):
    whole = Actuator(p3, 1, motor_time_constant=time_constant)
    res = whole.advance(omega, 1e-3, n)
    parts = Actuator(p3, 1, motor_time_constant=time_constant)
    out = run(parts, omega, 1e-3, n)
    for k in KEYS:
        got, want = getattr(res, k)[:, 0], out[k]
        if k == "taut":
            assert np.array_equal(got, want)
        else:  # step times are (j + 1/2) dt in one case, accumulated in the other
            np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * np.max(np.abs(want)), err_msg=k)
    assert whole.pulses[0] == parts.pulses[0] > 2
    assert whole.idle_time[0] == pytest.approx(parts.idle_time[0], rel=1e-9, abs=1e-12)


def test_long_interval_with_many_revolutions(p3):
    whole = Actuator(p3, 1, motor_time_constant=0.0)
    res = whole.advance(15.0, 1e-3, 20000)
    parts = Actuator(p3, 1, motor_time_constant=0.0)
    out = run(parts, 15.0, 1e-3, 20000)
    np.testing.assert_allclose(res.eps[:, 0], out["eps"], rtol=1e-9, atol=1e-9 * p3.eps_max)
    assert whole.pulses[0] == parts.pulses[0]


# -- step convergence --------------------------------------------------------------------------------
@pytest.mark.parametrize("omega", [P3_TEST_OMEGA, 15.0])
def test_impulse_converges_with_the_step(p3, omega):
    impulses = []
    for dt in (1e-3, 5e-4):
        act = Actuator(p3, 1, motor_time_constant=0.05)
        out = run(act, omega, dt, int(round(10.0 / dt)))
        impulses.append(out["thrust"].sum() * dt)
    assert impulses[0] > 0.0
    assert abs(impulses[0] - impulses[1]) < 0.005 * abs(impulses[1])


# -- motor -------------------------------------------------------------------------------------------
@pytest.mark.parametrize("time_constant", [0.02, 0.05, 0.3])
@pytest.mark.parametrize("command", [2.0, 7.65, 25.0])
def test_first_order_motor_from_rest(p3, time_constant, command):
    act = Actuator(p3, 1, motor_time_constant=time_constant)
    dt, elapsed = 1e-3, 0.0
    for n in (1, 7, 50, 50, 200):
        res = act.advance(command, dt, n)
        t_mid = elapsed + (np.arange(n) + 0.5) * dt
        elapsed += n * dt
        expected = command * (1.0 - math.exp(-elapsed / time_constant))
        assert act.motor_speed[0] == pytest.approx(expected, rel=1e-9)
        w_mid = command * (1.0 - np.exp(-t_mid / time_constant))
        kappa = np.where(res.taut[:, 0] & (res.alpha[:, 0] < math.pi), p3.c_tau, 1.0)
        np.testing.assert_allclose(res.crank_speed[:, 0], kappa * w_mid, rtol=1e-9)
    # The first stroke starts at once (unstrained shell): alpha is C_tau times the motor angle.
    act = Actuator(p3, 1, motor_time_constant=time_constant)
    t = 0.05
    act.advance(command, dt, 50)
    phi = command * (t - time_constant * (1.0 - math.exp(-t / time_constant)))
    if p3.c_tau * phi < math.pi:
        assert act.alpha[0] == pytest.approx(p3.c_tau * phi, rel=1e-9)
        assert act.mode[0] == LOADED


def test_ideal_motor_follows_the_command_at_once(p3):
    act = Actuator(p3, 1, motor_time_constant=0.0)
    res = act.advance(7.65, 1e-3, 10)
    assert act.motor_speed[0] == 7.65
    np.testing.assert_allclose(res.crank_speed[:, 0], p3.c_tau * 7.65, rtol=1e-15)
    assert act.alpha[0] == pytest.approx(p3.c_tau * 7.65 * 0.01, rel=1e-12)
    act.advance(3.0, 1e-3, 1)
    assert act.motor_speed[0] == 3.0


def test_motor_slows_down_to_rest(p3):
    act = Actuator(p3, 1, motor_time_constant=0.1)
    act.reset(motor_speed=10.0)
    act.advance(0.0, 1e-3, 200)
    assert act.motor_speed[0] == pytest.approx(10.0 * math.exp(-2.0), rel=1e-9)


# -- modes and bad input -------------------------------------------------------------------------------
def test_mode_sequence_of_one_revolution(p3):
    act = Actuator(p3, 1, motor_time_constant=0.0)
    assert act.mode[0] == SLACK
    act.advance(2.0, 1e-3, 1)
    assert act.mode[0] == LOADED  # unstrained shell: the cable is taut at once
    t_loaded = math.pi / (p3.c_tau * 2.0)
    act.advance(2.0, 1e-3, int(t_loaded / 1e-3) + 5)
    assert act.mode[0] == RELEASE and act.pulses[0] == 1
    assert act.release_eps[0] == pytest.approx(p3.eps_max, rel=1e-12)
    assert act.time_since_release[0] == pytest.approx(act.time[0] - t_loaded, rel=1e-9)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -1.0, -1e-12, MAX_CRANK_SPEED * (1 + 1e-9),
                                 1e9])
@pytest.mark.parametrize("n", [1, 3])
def test_bad_command_names_omega_command(p3, bad, n):
    act = Actuator(p3, n, motor_time_constant=0.0)
    for command in (bad, [bad] if n == 1 else [1.0, bad, 2.0]):
        with pytest.raises(ParameterError) as exc:
            act.advance(command, 1e-3, 10)
        assert exc.value.key == "omega_command"
        msg = str(exc.value)
        assert f"must lie in [0, {MAX_CRANK_SPEED:g}] rad/s, got {bad!r} rad/s" in msg, msg
        assert "the crank only turns forward" in msg
        if n == 3 and not isinstance(command, float):
            assert msg.endswith("vehicle 1")
    assert act.time[0] == 0.0  # nothing advanced
    act.advance(MAX_CRANK_SPEED, 1e-3, 50)  # the bound itself is allowed, and does not hang
    assert act.pulses[0] >= 2


@pytest.mark.parametrize(
    "kwargs,key",
    [
        (dict(n=0), "n"),
        (dict(motor_time_constant=-0.1), "motor_time_constant"),
        (dict(c_s=0.0), "c_s"),
        (dict(c_s=10.0), "c_s"),
        (dict(v_e=-1.0), "v_e"),
        (dict(c_tau=1.5), "c_tau"),
        (dict(c_tau=[0.5, float("nan")], n=2), "c_tau"),
    ],
)
def test_bad_actuator_parameters(p3, kwargs, key):
    kwargs = dict(kwargs)  # a copy: popping from the parameter itself breaks a re-run
    n = kwargs.pop("n", 2)
    with pytest.raises(ParameterError) as exc:
        Actuator(p3, n, **kwargs)
    assert exc.value.key == key


def test_one_vehicle_path_equals_the_vectorized_path_through_events(p3):
    # The N = 1 path (Python-float event walk) and the vectorized one (arrays over vehicles) share
    # the rules, the two event solvers and the evaluation: over crank speeds from creeping to far
    # above synchronization, motor time constants and initial crank phases, they agree to 1e-12.
    omegas, taus, phases = [0.5, 3.0, 7.65, 12.0, 25.0, 60.0], [0.0, 0.02, 0.3], [0.0, 1.0, 2.5, 3.1]
    combos = [(w, t, a) for w in omegas for t in taus for a in phases]
    n = len(combos)
    w = np.array([c[0] for c in combos])
    batch = Actuator(p3, n, motor_time_constant=[c[1] for c in combos])
    singles = [Actuator(p3, 1, motor_time_constant=c[1]) for c in combos]
    for i, (_, _, a) in enumerate(combos):
        batch.reset([i], alpha=a, motor_speed=0.5 * w[i])
        singles[i].reset(alpha=a, motor_speed=0.5 * w[i])
    events = 0
    for j in range(40):
        command = w * (1.0 + 0.3 * math.sin(j / 5.0))
        mode_before = batch.mode.copy()
        res = batch.advance(command, 1e-3, 25)
        events += int(np.count_nonzero(batch.mode != mode_before))
        for i, single in enumerate(singles):
            r = single.advance(float(command[i]), 1e-3, 25)
            for k in KEYS:
                got, want = getattr(res, k)[:, i], getattr(r, k)[:, 0]
                if k == "taut":
                    assert np.array_equal(got, want), (combos[i], j)
                else:
                    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * (np.max(np.abs(want)) + 1e-30),
                                               err_msg=f"{k} {combos[i]} interval {j}")
    assert events > 3 * n  # the comparison ran through many mode events
    for i, single in enumerate(singles):
        assert batch.pulses[i] == single.pulses[0] and batch.mode[i] == single.mode[0]
        assert batch.taut[i] == single.taut[0]
        assert batch.crank_speed[i] == pytest.approx(single.crank_speed[0], rel=1e-12, abs=1e-12)
        for k in ("alpha", "motor_speed", "idle_time", "eps", "release_eps", "time_since_release"):
            assert getattr(batch, k)[i] == pytest.approx(getattr(single, k)[0], rel=1e-12, abs=1e-12)


def test_crank_speed_and_taut_properties_follow_the_state(p3):
    seen = set()
    for omega in (3.0, 15.0):  # 10 s each: the shell keeps up with the crank, then it does not
        act = Actuator(p3, 1, motor_time_constant=0.05)
        for _ in range(400):
            act.advance(omega, 1e-3, 25)
            mode = int(act.mode[0])
            seen.add((mode, bool(act.taut[0])))
            factor = p3.c_tau if mode == LOADED else 1.0
            assert act.crank_speed[0] == factor * act.motor_speed[0]
            eps_c = p3.eps_max * math.sin(0.5 * act.alpha[0])
            if act.taut[0]:  # the shell follows the crank
                assert act.eps[0] == pytest.approx(eps_c, rel=1e-12, abs=1e-15)
            else:  # the shell is ahead of the crank (more inflated than the crank allows)
                assert mode != LOADED and act.eps[0] > eps_c - 1e-15
    assert seen >= {(LOADED, True), (RELEASE, True), (RELEASE, False), (SLACK, False)}
