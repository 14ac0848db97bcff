"""The DC motor inside the actuator: ``loaded_speed="motor"`` (physics/actuator.py with
physics/motor.py's LoadedSpeedLaw and HalfTurnSpeeds; docs/ENERGY.md section 4)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from softjet_env import ParameterError, load_prototype
from softjet_env.physics import motor as mo
from softjet_env.physics.actuator import LOADED, Actuator


def _pulse_times(act: Actuator, omega: float, seconds: float, dt: float = 1e-3) -> np.ndarray:
    times, last = [], 0
    for k in range(int(round(seconds / dt))):
        act.advance(omega, dt, 1)
        if act.pulses[0] > last:
            last = int(act.pulses[0])
            times.append((k + 1) * dt)
    return np.asarray(times)


def _rate(times: np.ndarray) -> float:
    t = times[2:]
    return (t.size - 1) / (t[-1] - t[0])


def test_defaults_reproduce_p3_validation(p3):
    """P3's test (paper section 5): 7.65 rad/s <-> 1.13 pps with the default motor."""
    act = Actuator(p3, 1, motor_time_constant=0.0, loaded_speed="motor")
    assert _rate(_pulse_times(act, 7.65, 12.0)) == pytest.approx(1.13, abs=1e-3)
    assert mo.calibrate_resistance(p3) == pytest.approx(mo.DEFAULT_RESISTANCE, rel=1e-6)


def test_loaded_half_turn_lasts_as_long_as_the_time_stepped_crank(p3):
    """The half-turn speed is the one that takes as long over a loaded half-turn as the quasi-steady
    torque-speed line: against simulate_crank's own first half-turn (an independent integrator), at
    7.65 rad/s where the cable is taut over the whole of it."""
    run = mo.simulate_crank(p3, 7.65, 10.0, 1e-4)
    pt = run.pulse_times
    m = (run.t > pt[2]) & (run.t < pt[-1])
    first = np.sum(m & (run.alpha < math.pi) & run.taut) * run.dt / (pt.size - 3)
    w_l = mo.LoadedSpeedLaw("motor").half_turn_speed(7.65, mo.ShellLoad(p3))
    assert math.pi / w_l == pytest.approx(first, rel=1e-3)
    assert w_l < 7.65 * p3.c_tau  # (R fitted to this law, not to C_tau: the two differ)


def test_actuator_loaded_speed_is_the_table_ratio(p3):
    act = Actuator(p3, 4, motor_time_constant=0.0, loaded_speed="motor")
    w = np.array([2.0, 5.0, 9.0, 20.0])
    for _ in range(40):
        res = act.advance(w, 1e-3, 10)
        loaded = act.mode == LOADED
        if loaded.all():
            break
    law = act.loaded_speed_law
    exact = law.half_turn_speed(w, mo.ShellLoad(p3))
    # the table's linear interpolation against the exact half-turn speed
    np.testing.assert_allclose(act._half_turn.ratio(w) * w, exact, rtol=2e-5)
    step_loaded = res.taut[-1] & (act.mode == LOADED)
    np.testing.assert_allclose(res.crank_speed[-1][step_loaded], exact[step_loaded], rtol=2e-5)
    np.testing.assert_allclose(act.crank_speed[loaded], exact[loaded], rtol=2e-5)
    assert law.kind == "motor" and law.motor == mo.default_motor()


def test_stalled_motor_does_not_turn_the_loaded_crank(p3):
    """Below ~1.1 rad/s the load exceeds the motor's torque in the half-turn (docs/ENERGY.md)."""
    law = mo.LoadedSpeedLaw("motor")
    assert law.half_turn_speed(0.8, mo.ShellLoad(p3)) == 0.0
    act = Actuator(p3, 1, motor_time_constant=0.0, loaded_speed="motor")
    act.advance(0.8, 1e-3, 3000)
    assert act.mode[0] == LOADED and act.pulses[0] == 0
    assert act.alpha[0] < 1e-3


@pytest.mark.parametrize("omega, lo, hi", [(3.0, -0.06, -0.03), (7.65, -0.01, 0.0), (15.0, -0.04, -0.02)])
def test_error_against_the_time_stepped_crank_as_documented(p3, omega, lo, hi):
    """The actuator's pulse rate under the motor reading against simulate_crank's (docs/ENERGY.md,
    section 4): lower, because the actuator's release half-turn turns at the free speed while the
    time-stepped crank is driven by the refilling shell wherever the cable is taut."""
    act = Actuator(p3, 1, motor_time_constant=0.0, loaded_speed="motor")
    f_act = _rate(_pulse_times(act, omega, 14.0))
    f_crank = mo.simulate_crank(p3, omega, 14.0, 2e-4).pulse_rate
    assert lo < f_act / f_crank - 1.0 < hi


def test_motor_reading_from_the_prototype_file_and_keywords(p3, tmp_path):
    text = (load_prototype("prototype3").source or "")
    assert text  # the loaded file's path
    src = open(text).read() + '\n[model]\nloaded_speed = "motor"\n'
    path = tmp_path / "p3m.toml"
    path.write_text(src)
    pm = load_prototype(path)
    assert Actuator(pm).loaded_speed == "motor"
    assert Actuator(pm, loaded_speed="ratio").loaded_speed == "ratio"
    assert Actuator(p3, loaded_speed="motor").loaded_speed == "motor"
    with pytest.raises(ParameterError, match="'ratio', 'drop', 'motor'"):
        Actuator(p3, loaded_speed="motors")


def test_motor_reading_follows_per_vehicle_coefficients(p3):
    """C_s and V_e change the shell's load, so each vehicle gets its own half-turn speed."""
    act = Actuator(p3, 2, motor_time_constant=0.0, loaded_speed="motor", c_s=[p3.c_s, 0.5 * p3.c_s])
    r = act._half_turn.ratio(np.array([7.65, 7.65]))
    w_small = mo.LoadedSpeedLaw("motor").half_turn_speed(7.65, mo.ShellLoad(p3, c_s=0.5 * p3.c_s))
    assert r[1] * 7.65 == pytest.approx(w_small, rel=2e-5)
    assert r[1] > r[0]  # the smaller stroke loads the motor less
    act.set_coefficients(v_e=[p3.v_e, 2 * p3.v_e], index=None)
    w_ve = mo.LoadedSpeedLaw("motor").half_turn_speed(7.65, mo.ShellLoad(p3, c_s=0.5 * p3.c_s, v_e=2 * p3.v_e))
    assert act._half_turn.ratio(np.array([7.65, 7.65]))[1] * 7.65 == pytest.approx(w_ve, rel=2e-5)
