"""The actuator (eqs 6-8) against an independent, time-stepped model of the same equations.

INDEPENDENT: tests/independent_actuator.py is written from docs/MODEL.md section 3 and shares no
code with softjet_env/physics/actuator.py or actuator_kernel.py: it has no mode machine and no event solver (fixed steps
of 1e-4 s, the crank angle integrated with the loaded or free speed, eps = max(eps_c, eps_free)
with the release anchor, the taut rule eps_c >= eps_free, pulses counted at alpha = pi, idle time
summed while slack in the first half-turn, a first-order motor). Its error is second order in its
step (halving h cuts the eps error 4-fold, measured), so the tolerances below are its step error
at h = 1e-4 s with a margin of about 3.

The one kernel is checked for N = 1 (with and without crank events in an interval) and N > 1,
at crank speeds below, at and above omega_sync for each prototype, with the default motor
(T = 0.05 s) and an ideal one; tests/test_actuator_kernel.py does the same for the other readings.
"""

from __future__ import annotations

import math

import independent_actuator as ia
import numpy as np
import pytest

from softjet_env import load_prototype
from softjet_env.physics.actuator import Actuator

NAMES = ("prototype1", "prototype2", "prototype3")
FACTORS = (0.5, 1.0, 1.4, 2.0)  # crank speed / omega_sync
DT, CHUNK, SECONDS = 1e-3, 50, 6.0
# Measured at h = 1e-4 (2026-12-14): max |eps - eps_independent| / eps_top 9.2e-8 (T = 0.05 s,
# the motor angle's trapezoid error), 1.3e-8 (T = 0); idle time within 1.7e-8 s.
EPS_TOL = 3e-7
IDLE_TOL = 6e-8


def _independent(p, omega, motor_time_constant, alpha0=0.0, c_tau=None):
    return ia.simulate(eps_top=p.eps_max, v_e=p.v_e, c_tau=p.c_tau if c_tau is None else c_tau,
                       omega_command=omega, duration=SECONDS, sample_dt=DT,
                       motor_time_constant=motor_time_constant, alpha0=alpha0, control_dt=CHUNK * DT)


def _run(act, commands):
    """Advance control intervals of CHUNK steps, one command row per interval; eps (steps, N)."""
    eps, events = [], 0
    for c in commands:
        before = act.pulses.copy(), act.mode.copy()
        res = act.advance(c, DT, CHUNK)
        events += int(np.any(act.mode != before[1]) or np.any(act.pulses != before[0]))
        eps.append(res.eps)
    return np.concatenate(eps, axis=0), events


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("motor_time_constant", [0.05, 0.0])
def test_scalar_path_matches_the_independent_model(name, motor_time_constant):
    p = load_prototype(name)
    n_int = round(SECONDS / (CHUNK * DT))
    for fac in FACTORS if motor_time_constant else (0.5, 2.0):
        omega = fac * p.omega_sync
        act = Actuator(p, 1, motor_time_constant=motor_time_constant)
        eps, events = _run(act, [omega] * n_int)
        ref = _independent(p, omega, motor_time_constant)
        assert 0 < events < n_int  # both interval kinds: with and without a crank event
        err = np.max(np.abs(eps[:, 0] - np.array(ref["eps"]))) / p.eps_max
        assert err < EPS_TOL, (fac, err)
        assert act.pulses[0] == ref["pulses"] >= 2
        assert act.idle_time[0] == pytest.approx(ref["idle_time"], abs=IDLE_TOL)
        if fac >= 1.4:
            assert ref["idle_time"] > 0.3  # above sync the crank really waits
        else:
            assert ref["idle_time"] < 1e-9  # (at sync: rounding-size waits, measured < 1e-12 s)


@pytest.mark.parametrize("name", NAMES)
def test_vectorized_path_matches_the_independent_model(name):
    p = load_prototype(name)
    n_int = round(SECONDS / (CHUNK * DT))
    omegas = np.array(FACTORS) * p.omega_sync
    # A command that changes every interval for the last vehicle exercises the motor's memory.
    varying = [omegas[-1] * (1.0 + 0.3 * math.sin(k / 5.0)) for k in range(n_int)]
    commands = [np.append(omegas, varying[k]) for k in range(n_int)]
    act = Actuator(p, omegas.size + 1, motor_time_constant=0.05)
    eps, _ = _run(act, commands)
    for i in range(omegas.size + 1):
        ref = _independent(p, varying if i == omegas.size else omegas[i], 0.05)
        err = np.max(np.abs(eps[:, i] - np.array(ref["eps"]))) / p.eps_max
        assert err < EPS_TOL, (i, err)
        assert act.pulses[i] == ref["pulses"]
        assert act.idle_time[i] == pytest.approx(ref["idle_time"], abs=IDLE_TOL)


def test_start_from_a_turned_crank_and_a_changed_c_tau():
    # reset(alpha=...) (the environment's reset noise) and a per-vehicle C_tau.
    p = load_prototype("prototype3")
    n_int = round(SECONDS / (CHUNK * DT))
    omega = 1.6 * p.omega_sync
    for n in (1, 2):
        act = Actuator(p, n, motor_time_constant=0.05, c_tau=0.7)
        act.reset(alpha=2.0)
        eps, _ = _run(act, [omega] * n_int)
        ref = _independent(p, omega, 0.05, alpha0=2.0, c_tau=0.7)
        assert np.max(np.abs(eps[:, 0] - np.array(ref["eps"]))) / p.eps_max < EPS_TOL
        assert act.pulses[0] == ref["pulses"]
        assert act.idle_time[0] == pytest.approx(ref["idle_time"], abs=IDLE_TOL)


def test_the_independent_model_converges_at_second_order():
    # What makes its tolerance meaningful: its own step error, measured by halving its step.
    p = load_prototype("prototype3")
    act = Actuator(p, 1, motor_time_constant=0.05)
    eps, _ = _run(act, [2.0 * p.omega_sync] * 40)
    errs = []
    for h in (1e-4, 5e-5):
        ref = ia.simulate(eps_top=p.eps_max, v_e=p.v_e, c_tau=p.c_tau, omega_command=2.0 * p.omega_sync,
                          duration=2.0, sample_dt=DT, motor_time_constant=0.05, h=h)
        errs.append(np.max(np.abs(eps[:, 0] - np.array(ref["eps"]))))
    assert 3.0 < errs[0] / errs[1] < 5.0
