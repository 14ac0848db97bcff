"""The environment core's ``realism`` option (docs/REALISM.md section 6): an empty realism file
changes nothing, bit for bit; a dead time of d steps is the plain environment driven by the
actions d steps late (from rest); the free vehicle swims in the file's current; a randomization
file's entries go where they are drawn; the IMU reads the interval's acceleration; a seeded
vector env's vehicle i is a single env seeded s + i, and a partial reset leaves the other
vehicles' sensors alone; PPO trains on it."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import softjet_env  # noqa: F401  (registers the environments)
from softjet_env.errors import ParameterError

ACTIONS = np.array([0.6, -0.2, 1.0, 0.3, 0.8, -1.0, 0.5, 0.1])
#: sensors on, noisy, sampled every control step, with a dead time and a lag
NOISY = {"imu": {"enabled": True, "sample_rate_hz": 0.0}, "encoder": {"enabled": True},
         "load": {"enabled": True}, "delays": {"actuation_steps": 1, "actuation_lag_s": 0.02}}


def _vec(env_id, n, **kw):
    return gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kw)


@pytest.mark.parametrize("env_id", ["SoftJet-v0", "SoftJet3D-v0"])
def test_an_empty_realism_file_changes_nothing(env_id):
    """Every sensor off, no delay, still water, the exact observation kept: the same floats as
    realism=None (which keeps SoftJet-v0's scalar path), rewards included."""
    plain = gym.make(env_id, episode_seconds=1.0)
    real = gym.make(env_id, episode_seconds=1.0, realism={}, realism_keep_exact=True)
    assert real.unwrapped.core.realism.dim == 0 and not plain.unwrapped.core.realism
    o1, _ = plain.reset(seed=3)
    o2, _ = real.reset(seed=3)
    assert np.array_equal(o1, o2)
    rng = np.random.default_rng(0)
    for _ in range(8):
        a = rng.uniform(-1, 1, plain.action_space.shape)
        s1, s2 = plain.step(a), real.step(a)
        assert np.array_equal(s1[0], s2[0]) and s1[1] == s2[1]


def test_dead_time_is_the_actions_shifted_from_rest():
    d = 2
    plain = gym.make("SoftJet-v0")
    late_env = gym.make("SoftJet-v0", realism={"delays": {"actuation_steps": d}}, realism_keep_exact=True)
    plain.reset(seed=1)
    late_env.reset(seed=1)
    late = np.concatenate([[-1.0] * d, ACTIONS[:-d]])  # the resting command first
    for a, b in zip(ACTIONS, late, strict=True):
        o2, r2, *_ = late_env.step(np.array([a]))
        o1, r1, *_ = plain.step(np.array([b]))
        assert np.array_equal(o1, o2) and r1 == r2


def test_the_free_vehicle_swims_in_the_files_current():
    c = [0.02, -0.01, 0.0]
    env = gym.make("SoftJet3D-v0", realism={"current": {
        "enabled": True, "mean_m_per_s": c, "turbulence_intensity_m_per_s": [0.0, 0.0, 0.0]}})
    obs, _ = env.reset(seed=0)
    assert obs.shape == env.observation_space.shape == (len(env.unwrapped.core.task.observation_entries),)
    env.step(env.action_space.sample())
    assert np.allclose(env.unwrapped.simulator.water_velocity, c)
    with pytest.raises(ParameterError, match="realism.current: the surge hull"):
        gym.make("SoftJet-v0", realism={"current": {"enabled": True}})
    with pytest.raises(ParameterError, match="realism_keep_exact: keeps the exact observation"):
        gym.make("SoftJet-v0", realism_keep_exact=True)


def test_randomization_files_go_where_they_can_be_drawn():
    env = gym.make("SoftJet-v0", domain_randomization="coefficients")
    ranges = env.unwrapped.randomization.ranges
    p = env.unwrapped.prototype
    assert ranges["c_d"] == pytest.approx((0.8 * p.c_d, 1.2 * p.c_d)) and ranges["motor_time_constant"] == (0.03, 0.08)
    env.reset(seed=0)
    lo, hi = ranges["c_d"]
    assert lo <= env.unwrapped.coefficients["c_d"] <= hi and env.unwrapped.coefficients["c_d"] != p.c_d  # drawn
    with pytest.raises(ParameterError, match="randomization.hull.mass_g: the environments' domain_randomization"
                                             " cannot draw it"):
        gym.make("SoftJet-v0", domain_randomization="vehicles")
    with pytest.raises(ParameterError, match="domain_randomization: the file draws 'sensor_noise_scale'"):
        gym.make("SoftJet-v0", domain_randomization="realism")
    vec = _vec("SoftJet-v0", 3, realism={}, domain_randomization="realism")
    vec.reset(seed=4)
    steps = vec.unwrapped.core.realism.actuation.dead.steps
    assert steps.shape == (3,) and np.all((steps >= 0) & (steps <= 2))
    assert len(set(steps.tolist())) > 1  # drawn vehicle by vehicle (seed 4: 2, 0, 0)
    both = gym.make("SoftJet3D-v0", realism="default", domain_randomization="robust")  # coefficients and realism
    both.reset(seed=5)
    core = both.unwrapped.core
    lo3, hi3 = both.unwrapped.randomization.ranges["c_d"]
    assert lo3 <= core.coefficients["c_d"][0] <= hi3 and lo3 < hi3
    assert core.coefficients["c_d"][0] != both.unwrapped.prototype.c_d  # drawn, not the nominal
    tau = core.realism.current.turbulence.tau[0]
    assert np.all((tau >= 0.5) & (tau <= 5.0))  # robust.toml's turbulence_time_constant_s range
    assert np.all(tau != 2.0)  # drawn, not default.toml's 2 s


def test_the_imu_reads_the_intervals_acceleration_from_a_moving_start():
    """With reset noise the vehicle starts moving (u0 != 0): the first reading is still the first
    interval's mean acceleration (u1 - u0) / dt, not (u1 - 0) / dt."""
    quiet = {"imu": {"enabled": True, "sample_rate_hz": 0.0, "accel_noise_density_m_per_s2_per_sqrt_hz": 0.0,
                     "accel_bias_walk_m_per_s3_per_sqrt_hz": 0.0, "accel_bias_initial_m_per_s2": 0.0}}
    env = gym.make("SoftJet-v0", reset_noise_scale=1.0, realism=quiet)
    obs, _ = env.reset(seed=2)
    sim = env.unwrapped.simulator
    u0 = float(sim.u[0])
    assert u0 != 0.0 and obs[0] == 0.0
    obs, *_ = env.step(np.array([0.4]))
    assert obs[0] * 9.81 == pytest.approx((float(sim.u[0]) - u0) / env.unwrapped.control_dt, rel=1e-6)


@pytest.mark.parametrize("env_id,realism", [("SoftJet-v0", NOISY), ("SoftJet3D-v0", "default")])
def test_vehicle_i_of_a_seeded_vector_env_is_a_single_env_seeded_s_plus_i(env_id, realism):
    kw = dict(realism=realism, domain_randomization="realism", episode_seconds=1.0)
    n, seed, steps = 3, 11, 6
    rng = np.random.default_rng(5)
    vec = _vec(env_id, n, **kw)
    actions = rng.uniform(-1, 1, (steps, *vec.action_space.shape))
    o, _ = vec.reset(seed=seed)
    vec_obs = [o]
    for a in actions:
        vec_obs.append(vec.step(a)[0])
    again = _vec(env_id, n, **kw)
    o2, _ = again.reset(seed=seed)
    assert np.array_equal(o, o2)  # reproducible
    for a, ref in zip(actions, vec_obs[1:], strict=True):
        assert np.array_equal(again.step(a)[0], ref)
    i = 2
    single = gym.make(env_id, backend="batch", **kw)
    obs = [single.reset(seed=seed + i)[0]]
    for a in actions:
        obs.append(single.step(a[i])[0])
    np.testing.assert_allclose(np.array(obs), np.array(vec_obs)[:, i], rtol=1e-6, atol=1e-6)
    assert np.std(np.array(vec_obs)[-1], axis=0).max() > 0  # the vehicles' readings differ


def test_a_partial_reset_leaves_the_other_vehicles_sensors_alone():
    """Resetting vehicle 0 mid-episode: vehicles 1 and 2 read exactly what they read without it."""
    kw = dict(realism=NOISY, domain_randomization="realism", autoreset_mode=AutoresetMode.DISABLED)
    a = _vec("SoftJet-v0", 3, **kw)
    b = _vec("SoftJet-v0", 3, **kw)
    a.reset(seed=7)
    b.reset(seed=7)
    rng = np.random.default_rng(1)
    for k in range(6):
        act = rng.uniform(-1, 1, (3, 1))
        oa, ob = a.step(act)[0], b.step(act)[0]
        if k == 2:
            oa, _ = a.reset(options={"reset_mask": np.array([True, False, False])})
            assert np.array_equal(oa[1:], ob[1:]) and not np.array_equal(oa[0], ob[0])
        assert np.array_equal(oa[1:], ob[1:])


def test_ppo_trains_with_realism(tmp_path):
    pytest.importorskip("stable_baselines3")
    from softjet_env.rl import training

    cfg = tmp_path / "ppo_realism.yaml"
    cfg.write_text("SoftJet-v0:\n  n_timesteps: 256\n  policy: 'MlpPolicy'\n  n_envs: 2\n  n_steps: 64\n"
                   "  batch_size: 64\n  n_epochs: 1\n  env_kwargs:\n    task: cruise\n    episode_seconds: 1.0\n"
                   "  policy_kwargs: \"dict(net_arch=dict(pi=[8], vf=[8]))\"\n")
    summary = training.train(cfg, out=tmp_path / "run", seed=0, progress_bar=False, tensorboard=False,
                             env_kwargs={"realism": "surge", "domain_randomization": "realism"})
    from stable_baselines3 import PPO

    model = PPO.load(summary["model"])
    assert model.observation_space.shape == (8,)  # the surge file's IMU (6), encoder and motor current
    assert summary["num_timesteps"] >= 256 and summary["env_kwargs"]["realism"] == "surge"
