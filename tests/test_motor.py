"""The DC motor, the shell's load and the loaded crank speed (softjet_env.physics.motor, docs/ENERGY.md)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from softjet_env import ParameterError, load_prototype
from softjet_env.physics import energy as en
from softjet_env.physics import motor as mo


# -- the motor alone ----------------------------------------------------------------------------
def test_torque_speed_line_closed_form():
    m = mo.DCMotor(torque_constant=0.01, resistance=4.0, gear_ratio=50.0, viscous_friction=2e-7)
    c_m = 50.0**2 * (0.01**2 / 4.0 + 2e-7)
    assert m.speed_regulation == pytest.approx(c_m, rel=1e-14)
    v = m.voltage_for_free_speed(6.0)
    assert v == pytest.approx(50 * 6.0 * (0.01 + 2e-7 * 4.0 / 0.01), rel=1e-14)
    assert m.free_speed(v) == pytest.approx(6.0, rel=1e-14)
    # unloaded: the current only feeds the friction; loaded: speed drops by tau / c_m
    assert m.current(6.0, 6.0) == pytest.approx(2e-7 * 50 * 6.0 / 0.01, rel=1e-12)
    assert m.crank_speed(6.0, 0.02) == pytest.approx(6.0 - 0.02 / c_m, rel=1e-14)
    assert m.crank_speed(6.0, 10.0) == 0.0  # stalled
    # on the line, the torque the motor delivers to the crank is the load
    w = m.crank_speed(6.0, 0.02)
    pw = m.powers(6.0, w)
    assert pw["mechanical"] == pytest.approx(0.02 * w, rel=1e-10)
    assert pw["electrical"] == pytest.approx(pw["resistive"] + pw["friction"] + pw["mechanical"], rel=1e-14)


def test_loaded_speed_solves_its_quadratic():
    rng = np.random.default_rng(3)
    w0 = rng.uniform(0.5, 15.0, 200)
    tau0 = rng.uniform(-0.01, 0.01, 200)
    a = rng.uniform(-2e-5, 2e-4, 200)
    c_m = 0.006
    w = mo.loaded_speed(w0, tau0, a, c_m)
    run = w > 0
    assert run.mean() > 0.9
    np.testing.assert_allclose(w[run], w0[run] - (tau0[run] + a[run] * w[run] ** 2) / c_m, rtol=0, atol=1e-12)
    assert mo.loaded_speed(5.0, 0.003, 0.0, c_m) == pytest.approx(5.0 - 0.003 / c_m, rel=1e-14)
    assert mo.loaded_speed(0.1, 0.01, 1e-4, c_m) == 0.0  # C = c_m w0 - tau0 < 0: stall


# -- the shell's load ------------------------------------------------------------------------------
def test_elastic_force_reproduces_the_refill_law(p3, load3):
    """Release the wall from rest at full contraction with a slack cable: under F_e(eps) against the
    water's pressure (steady + unsteady) it must follow eps_max - V_e t^2 (eq 8c as read)."""
    L = load3
    c_f, area, rho = p3.c_f_in, p3.nozzle_area, 1000.0

    def accel(e, v):
        # F_e + dV' p = 0, p = 1/2 rho q|q| + rho L C_f (dV'' v^2 + dV' a) / A: solve for a
        d1, d2 = L.dv(e), L.d2v(e)
        q = c_f * d1 * v / area
        rest = L.elastic_force(e) / d1 + 0.5 * rho * q * abs(q) + rho * L.l_eff * c_f * d2 * v * v / area
        return -rest * area / (rho * L.l_eff * c_f * d1)

    e, v, t, h = L.top, 0.0, 0.0, 5e-5
    t_end = 0.8 * p3.refill_time  # stop before eps -> 0, where dV' vanishes
    while t < t_end - 1e-12:
        k1e, k1v = v, accel(e, v)
        k2e, k2v = v + 0.5 * h * k1v, accel(e + 0.5 * h * k1e, v + 0.5 * h * k1v)
        k3e, k3v = v + 0.5 * h * k2v, accel(e + 0.5 * h * k2e, v + 0.5 * h * k2v)
        k4e, k4v = v + h * k3v, accel(e + h * k3e, v + h * k3v)
        e += h / 6 * (k1e + 2 * k2e + 2 * k3e + k4e)
        v += h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        t += h
    assert e == pytest.approx(L.top - p3.v_e * t * t, rel=2e-3)
    assert v == pytest.approx(-2 * p3.v_e * t, rel=2e-3)


def test_tension_and_torque_pieces(p3, load3):
    L = load3
    alpha = np.linspace(0.05, math.pi - 0.05, 50)
    eps_c, s, s2 = L.crank_profile(alpha)
    assert np.allclose(eps_c, 2 * p3.c_s * p3.crank_length * np.sin(alpha / 2))
    assert np.allclose(s, p3.c_s * p3.crank_length * np.cos(alpha / 2))
    w = 7.0
    tau0, a = L.torque_coefficients(alpha)
    # tau_c = F * d eps_c / d alpha with the full tension at eps_rate = s w, eps_acc = s' w^2
    f = L.elastic_force(eps_c) + L.dv(eps_c) * L.pressure(eps_c, s * w, s2 * w * w)
    np.testing.assert_allclose(tau0 + a * w * w, f * s, rtol=1e-10, atol=1e-15)
    # the steady part of p Q is the jet's kinetic-energy flux of softjet_env.physics.energy
    flow = L.dv(eps_c) * s * w
    p_steady = L.pressure(eps_c, s * w, 0.0) - 1000 * L.l_eff * p3.c_f_out * L.d2v(eps_c) * (s * w) ** 2 / p3.nozzle_area
    c = en.EnergyConstants.from_prototype(p3)
    np.testing.assert_allclose(p_steady * flow, en.jet_power(flow, c), rtol=1e-10)
    assert np.all(L.elastic_force(np.linspace(0, L.top, 40)) >= 0.0)
    # the elastic force's peak as docs/ENERGY.md quotes it (0.98 N with the closed-end L_eff)
    assert L.elastic_force(np.linspace(0, L.top, 2001)).max() == pytest.approx(0.921, abs=1e-3)
    a_nz = math.sqrt(p3.nozzle_area / math.pi)
    # the cavity's share is the wall-averaged (energy-consistent) A_nz L / (3 A_ref), issue 26 item 4
    cavity = p3.nozzle_area * p3.shell_length / (3 * p3.a_ref)
    assert cavity == pytest.approx(11.27e-3, abs=1e-5)
    assert mo.effective_length(p3) == pytest.approx(math.pi * a_nz / 2 + cavity, rel=1e-12)
    assert mo.effective_length(p3) == pytest.approx(34.83e-3, abs=1e-5)


# -- the crank + shell simulation --------------------------------------------------------------------
def _crank_motor():
    return mo.DCMotor(0.005, mo.CRANK_RESISTANCE, 60.0, 5e-8)


def test_crank_calibrated_motor_reproduces_p3_validation(p3):
    run = mo.simulate_crank(p3, 7.65, 8.0, 2e-4, law=mo.LoadedSpeedLaw("motor", motor=_crank_motor()))
    assert run.pulse_rate == pytest.approx(1.13, abs=1e-3)
    # the default motor is fitted to the actuator's half-turn law instead: a little faster here
    fast = mo.simulate_crank(p3, 7.65, 8.0, 2e-4).pulse_rate
    assert 1.13 < fast < 1.14
    # the crank slows under load: mean speed in the loaded half-turn below the free speed
    loaded = run.taut & (run.alpha < math.pi)
    assert run.crank_speed[loaded].mean() < 7.65 - 0.5


def test_c_tau_and_speed_drop_readings_closed_forms(p3):
    law = mo.LoadedSpeedLaw("c_tau", c_tau=p3.c_tau)
    run = mo.simulate_crank(p3, 7.65, 8.0, 2e-4, law=law)
    assert run.pulse_rate == pytest.approx(float(p3.pulse_rate(7.65)), rel=1e-3)  # 7.65 / (pi (1 + 1/C_tau))
    law = mo.LoadedSpeedLaw("speed_drop", d_omega=1.03)
    run = mo.simulate_crank(p3, 7.65, 8.0, 2e-4, law=law)
    assert run.pulse_rate == pytest.approx(1.0 / (math.pi / (7.65 - 1.03) + math.pi / 7.65), rel=1e-3)


def test_motor_energy_balance(p3):
    run = mo.simulate_crank(p3, 7.65, 5.0, 2e-4)
    e_el = run.energy("electrical")
    parts = run.energy("resistive") + run.energy("friction") + run.energy("mechanical")
    assert e_el > 0.0
    assert e_el == pytest.approx(parts, rel=1e-12)
    np.testing.assert_allclose(run.electrical, run.resistive + run.friction + run.mechanical, rtol=1e-12, atol=1e-15)
    # the mechanical power is the crank torque times its speed, and it is what the shell receives
    np.testing.assert_allclose(run.mechanical, run.torque * run.crank_speed, rtol=1e-9, atol=1e-12)
    assert run.energy("resistive") > 0.0 and run.energy("mechanical") > 0.0


def test_crank_work_over_a_stroke_is_elastic_plus_jet_energy(p3, load3):
    """Over one contraction (cable tightening to alpha = pi) the crank's work equals the elastic
    energy stored, int F_e d eps (trapezoid in eps), plus the jet's expulsion energy of
    softjet_env.physics.energy (from the flow of eps(t) by finite differences), plus the unsteady
    pressure's work at the quasi-steady crank acceleration, over the part of the stroke where the
    cable pulls; near alpha = pi the decelerating water would pull the wall and the cable goes
    slack (zero torque) instead of pushing."""
    run = mo.simulate_crank(p3, 7.65, 4.0, 1e-4)
    loaded = run.taut & (run.alpha < math.pi)
    idx = np.nonzero(loaded)[0]
    breaks = np.nonzero(np.diff(idx) > 1)[0]
    sl = idx[breaks[0] + 1: breaks[1] + 1]  # the second contraction
    pull = run.torque[sl] > 0.0
    assert 0.6 < pull.mean() < 0.95 and pull[: pull.size // 2].all()
    sl = sl[pull]
    work = np.sum(run.torque[sl] * run.crank_speed[sl]) * run.dt
    eps = run.eps[sl]
    e_el = np.trapezoid(load3.elastic_force(eps), eps)
    flow = load3.dv(eps) * np.gradient(eps, run.dt)
    c = en.EnergyConstants.from_prototype(p3)
    e_jet = np.sum(en.jet_power(flow, c)) * run.dt
    _, s, s2 = load3.crank_profile(run.alpha[sl])
    w = run.crank_speed[sl]
    dq = p3.c_f_out * (load3.d2v(eps) * (s * w) ** 2 + load3.dv(eps) * s2 * w * w) / p3.nozzle_area
    e_unsteady = np.sum(1000 * load3.l_eff * dq * flow) * run.dt
    assert work == pytest.approx(e_el + e_jet + e_unsteady, rel=5e-3)
    assert e_jet > 0.4 * work and e_el > 0.3 * work


def test_bad_parameters_are_named(p3):
    with pytest.raises(ParameterError, match="^resistance: .*-1"):
        mo.DCMotor(0.01, -1.0, 50.0)
    with pytest.raises(ParameterError, match="^kind: "):
        mo.LoadedSpeedLaw("ratchet")
    with pytest.raises(ParameterError, match="^c_tau: "):
        mo.LoadedSpeedLaw("c_tau", c_tau=1.5)
    with pytest.raises(ParameterError, match="^omega_free: "):
        mo.simulate_crank(p3, -1.0, 1.0)
    with pytest.raises(ParameterError, match="^c_s: "):
        mo.ShellLoad(p3, c_s=5.0)


@pytest.mark.parametrize("name, omega", [("prototype1", 15.0), ("prototype3", 7.65), ("prototype2", 4.0)])
def test_crank_simulation_matches_the_actuator_under_c_tau(name, omega):
    """Under the paper's reading the standalone crank + shell simulation is the actuator's model
    (softjet_env.physics.actuator): same pulse times, with idling (P1 at 15 rad/s) or without."""
    from softjet_env.physics.actuator import Actuator

    p = load_prototype(name)
    act = Actuator(p, 1, motor_time_constant=0.0)
    dt, times, last = 1e-3, [], 0
    for k in range(6000):
        act.advance(omega, dt, 1)
        if act.pulses[0] > last:
            last = int(act.pulses[0])
            times.append((k + 1) * dt)
    run = mo.simulate_crank(p, omega, 6.0, 1e-4, law=mo.LoadedSpeedLaw("c_tau", c_tau=p.c_tau))
    n = min(len(times), run.pulse_times.size)
    assert n >= 3 and abs(len(times) - run.pulse_times.size) <= 1
    np.testing.assert_allclose(run.pulse_times[:n], np.asarray(times[:n]), atol=1.5e-3)
    idle = np.mean(~run.taut & (run.alpha < math.pi))  # slack in the first half-turn: idling
    assert (idle > 0.05) == (name == "prototype1")


def test_c_tau_reading_defaults_to_the_prototype(p3):
    a = mo.simulate_crank(p3, 6.0, 6.0, 2e-4, law=mo.LoadedSpeedLaw("c_tau"))
    b = mo.simulate_crank(p3.replace(c_tau=0.7), 6.0, 6.0, 2e-4, law=mo.LoadedSpeedLaw("c_tau"))
    assert a.pulse_rate == pytest.approx(float(p3.pulse_rate(6.0)), rel=1e-3)
    assert b.pulse_rate == pytest.approx(6.0 / (math.pi * (1 + 1 / 0.7)), rel=1e-3)


def test_default_resistance_is_the_calibrated_one(p3):
    r = mo.calibrate_resistance(p3, method="crank", duration=6.0, dt=4e-4)  # coarser, same answer
    assert r == pytest.approx(mo.CRANK_RESISTANCE, rel=2e-3)
    assert mo.calibrate_resistance(p3) == pytest.approx(mo.DEFAULT_RESISTANCE, rel=1e-6)
    assert mo.default_motor().resistance == mo.DEFAULT_RESISTANCE
    with pytest.raises(ParameterError, match="^method: "):
        mo.calibrate_resistance(p3, method="euler")


def test_crank_run_docstring_names_only_its_fields():
    # issue 26 item 6: the docstring listed a ``shell_power`` series that CrankRun does not have
    import dataclasses
    import re

    from softjet_env.physics.motor import CrankRun

    named = set(re.findall(r"``([a-z_]+)``", CrankRun.__doc__))
    fields = {f.name for f in dataclasses.fields(CrankRun)}
    assert "shell_power" not in named
    assert named <= fields | {n for n in dir(CrankRun) if not n.startswith("_")}
    assert fields <= named  # and every field is described
