"""The motor's electrical power out of the simulators (loaded_speed="motor"): simulate_reference,
the per-step IntervalResult of every backend, and SoftJet-v0's info (docs/ENERGY.md section 4)."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import softjet_env  # noqa: F401  (registers the environments)
from softjet_env import simulate_reference
from softjet_env.physics import motor as mo


@pytest.fixture(scope="module")
def run(p3):
    return simulate_reference(p3, 7.65, 25.0, loaded_speed="motor")


def test_motor_energy_balance_per_step_and_over_the_run(run):
    """electrical = mechanical + resistive + friction, per step and over 25 s; each part against its
    hand formula from the motor's constants (V = G omega_m (k_t + b R / k_t), i = (V - k_t G omega) / R)."""
    m = mo.default_motor()
    k, r, g, b = m.torque_constant, m.resistance, m.gear_ratio, m.viscous_friction
    w_m, w = run.motor_speed, run.crank_speed
    v = g * w_m * (k + b * r / k)
    i = (v - k * g * w) / r
    np.testing.assert_allclose(run.electrical_power, v * i, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(run.resistive_power, r * i * i, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(run.friction_power, b * (g * w) ** 2, rtol=1e-12, atol=1e-15)
    # on the torque-speed line the crank receives tau_c = c_m (omega_m - omega)
    np.testing.assert_allclose(run.mechanical_power, m.speed_regulation * (w_m - w) * w, rtol=1e-9, atol=1e-15)
    parts = run.mechanical_power + run.resistive_power + run.friction_power
    np.testing.assert_allclose(run.electrical_power, parts, rtol=1e-12, atol=1e-15)
    e = run.electrical_energy
    assert e == pytest.approx(np.sum(parts) * run.dt, rel=1e-12)
    # the loaded half-turns take mechanical power, the slack crank none (only friction's current)
    slack = ~run.taut
    np.testing.assert_allclose(run.mechanical_power[slack], 0.0, atol=1e-15)
    assert np.all(run.mechanical_power[run.taut & (w < w_m)] > 0.0)


def test_electrical_energy_against_the_time_stepped_crank(run, p3):
    """Steady electrical power of the actuator's motor reading against simulate_crank's quasi-steady
    law at the same free speed (docs/ENERGY.md section 4 gives the measured gap)."""
    crank = mo.simulate_crank(p3, 7.65, 25.0, 2e-4)
    half = run.t > 12.5
    p_act = run.electrical_power[half].mean()
    p_crank = crank.electrical[crank.t > 12.5].mean()
    assert p_act == pytest.approx(p_crank, rel=0.05)
    assert run.pulse_rate == pytest.approx(1.13, abs=0.03)  # from rest: 25 s hold ~28 pulses
    assert run.electrical_energy > run.jet_energy > 0.0


def test_other_readings_have_no_electrical_power(p3):
    r = simulate_reference(p3, 7.65, 1.0)
    assert r.electrical_power is None and r.electrical_energy is None


def test_info_electrical_energy_equals_the_reference_run(p3, run):
    env = gym.make("SoftJet-v0", prototype=p3, loaded_speed="motor")
    _, info = env.reset(seed=0)
    assert info["electrical_power"] == 0.0 and info["electrical_energy"] == 0.0
    hi = 2.0 * math.pi * 3.2
    a = np.array([2.0 * 7.65 / hi - 1.0], dtype=np.float32)
    total = 0.0
    while True:
        _, _, term, trunc, info = env.step(a)
        assert not term
        total += info["electrical_power"] * 0.05
        if trunc:
            break
    r = simulate_reference(p3, 0.5 * (float(a[0]) + 1.0) * hi, 25.0, loaded_speed="motor")
    assert info["electrical_energy"] == pytest.approx(r.electrical_energy, rel=1e-9)
    assert total == pytest.approx(info["electrical_energy"], rel=1e-9)
    assert "electrical_energy" not in gym.make("SoftJet-v0").reset(seed=0)[1]


def test_batched_outputs_carry_the_electrical_power(p3):
    from softjet_env.sim.batched import BatchSimulator

    sim = BatchSimulator(p3, 3, loaded_speed="motor")
    sim.reset(None)
    res = sim.step(np.array([4.0, 7.65, 12.0]), 20)
    assert res.electrical_power.shape == (20, 3)
    m = mo.default_motor()
    np.testing.assert_allclose(res.electrical_power, m.powers(res.motor_speed, res.crank_speed)["electrical"],
                               rtol=1e-14)
    assert np.all(res.electrical_power > 0.0)
