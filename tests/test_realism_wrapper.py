"""RealismWrapper (softjet_env/envs/realism_wrapper.py): an empty realism file changes nothing;
a dead time of d steps is the unwrapped environment driven by the actions d steps late (from
rest); the 6-DOF vehicle swims in the file's current."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import softjet_env  # noqa: F401  (registers the environments)
from softjet_env.envs.realism_wrapper import RealismWrapper
from softjet_env.errors import ParameterError

ACTIONS = np.array([0.6, -0.2, 1.0, 0.3, 0.8, -1.0, 0.5, 0.1])


def test_an_empty_realism_file_changes_nothing():
    plain = gym.make("SoftJet-v0")
    wrapped = RealismWrapper(gym.make("SoftJet-v0"), realism={}, keep_exact=True)
    o1, _ = plain.reset(seed=3)
    o2, _ = wrapped.reset(seed=3)
    assert np.array_equal(o1, o2)
    for a in ACTIONS:
        s1, s2 = plain.step(np.array([a])), wrapped.step(np.array([a]))
        assert np.array_equal(s1[0], s2[0]) and s1[1] == s2[1]


def test_dead_time_is_the_actions_shifted_from_rest():
    d = 2
    plain = gym.make("SoftJet-v0")
    wrapped = RealismWrapper(gym.make("SoftJet-v0"), realism={"delays": {"actuation_steps": d}}, keep_exact=True)
    plain.reset(seed=1)
    wrapped.reset(seed=1)
    late = np.concatenate([[-1.0] * d, ACTIONS[:-d]])  # the resting command first
    for a, b in zip(ACTIONS, late, strict=True):
        o2, _, _, _, info = wrapped.step(np.array([a]))
        o1 = plain.step(np.array([b]))[0]
        assert info["delayed_action"][0] == b and np.array_equal(o1, o2[:o1.size])


def test_the_free_vehicle_swims_in_the_files_current():
    c = [0.02, -0.01, 0.0]
    env = RealismWrapper(gym.make("SoftJet3D-v0"), realism={"current": {
        "enabled": True, "mean_m_per_s": c, "turbulence_intensity_m_per_s": [0.0, 0.0, 0.0]}})
    obs, _ = env.reset(seed=0)
    assert obs.shape == env.observation_space.shape
    env.step(env.action_space.sample())
    assert np.allclose(env.unwrapped.simulator.water_velocity, c)
    with pytest.raises(ParameterError, match="realism.current: the surge hull"):
        RealismWrapper(gym.make("SoftJet-v0"), realism={"current": {"enabled": True}})


def test_randomization_files_go_where_they_can_be_drawn():
    env = gym.make("SoftJet-v0", domain_randomization="coefficients")
    ranges = env.unwrapped.randomization.ranges
    p = env.unwrapped.prototype
    assert ranges["c_d"] == pytest.approx((0.8 * p.c_d, 1.2 * p.c_d)) and ranges["motor_time_constant"] == (0.03, 0.08)
    env.reset(seed=0)
    lo, hi = ranges["c_d"]
    assert lo <= env.unwrapped.coefficients["c_d"] <= hi
    vec = gym.make_vec("SoftJet-v0", num_envs=3, vectorization_mode="vector_entry_point",
                       domain_randomization="coefficients")
    vec.reset(seed=0)
    drawn = vec.unwrapped.core.coefficients["c_d"]
    assert np.all((drawn >= lo) & (drawn <= hi)) and np.unique(drawn).size == 3  # one draw per vehicle
    with pytest.raises(ParameterError, match="randomization.hull.mass_g: the environments' domain_randomization"
                                             " cannot draw it"):
        gym.make("SoftJet-v0", domain_randomization="vehicles")
    with pytest.raises(ParameterError, match="randomization.shell.stretch_coefficient: RealismWrapper cannot"):
        RealismWrapper(gym.make("SoftJet-v0"), realism={}, randomization="coefficients")
    wrapped = RealismWrapper(gym.make("SoftJet-v0"), realism={}, randomization="realism")
    wrapped.reset(seed=4)
    assert 0 <= wrapped.runtime.draws["actuation_steps"][0] <= 2


def test_the_imu_reads_the_intervals_acceleration_from_a_moving_start():
    """With reset noise the vehicle starts moving (u0 != 0): the first reading is still the first
    interval's mean acceleration (u1 - u0) / dt, not (u1 - 0) / dt."""
    quiet = {"imu": {"enabled": True, "sample_rate_hz": 0.0, "accel_noise_density_m_per_s2_per_sqrt_hz": 0.0,
                     "accel_bias_walk_m_per_s3_per_sqrt_hz": 0.0, "accel_bias_initial_m_per_s2": 0.0}}
    env = RealismWrapper(gym.make("SoftJet-v0", reset_noise_scale=1.0), realism=quiet)
    obs, _ = env.reset(seed=2)
    sim = env.unwrapped.simulator
    u0 = float(sim.u[0])
    assert u0 != 0.0 and obs[0] == 0.0
    obs, *_ = env.step(np.array([0.4]))
    assert obs[0] * 9.81 == pytest.approx((float(sim.u[0]) - u0) / env.unwrapped.control_dt, rel=1e-12)
