"""The batched simulator and its Gymnasium / SB3 vector environments (issue 4)."""

import gymnasium as gym
import numpy as np
import pytest

import softjet_env  # noqa: F401
from softjet_env.envs.vector_env import SoftJetVectorEnv, batched_core

DR = {"c_s": (0.55, 0.65), "v_e": (0.08, 0.12), "c_d": (1.0, 1.4), "x_am": (0.08, 0.12),
      "c_tau": (0.8, 0.9), "motor_time_constant": (0.02, 0.08)}


def _actions(n_steps, n, seed=0):
    return np.random.default_rng(seed).uniform(-1.2, 1.2, size=(n_steps, n, 1)).astype(np.float32)


# The paper's readings (docs/MODEL.md, section 3): the default, each alternative, and all at once.
READINGS = [{}, {"reengagement": "ratchet"}, {"refill": "free"}, {"loaded_speed": "drop"},
            {"reengagement": "ratchet", "refill": "free", "loaded_speed": "drop", "speed_drop": 1.5},
            {"loaded_speed": "motor"}]


@pytest.mark.parametrize("task, readings", [("cruise", {}), ("track", {})]
                         + [("cruise", r) for r in READINGS[1:]],
                         ids=lambda v: (v if isinstance(v, str) else "-".join(map(str, v.values())) or "default"))
def test_vehicle_i_matches_a_single_env_over_an_episode(task, readings):
    n, seed, steps = 5, 21, 500  # one whole 25 s episode
    kw = dict(task=task, domain_randomization=DR, reset_noise_scale=0.5, **readings)
    core = batched_core(n, **kw)
    core.seed(seed)
    core.reset()
    acts = _actions(steps, n)
    speeds = np.empty((steps, n))
    rewards = np.empty((steps, n))
    obs0 = core.observations()
    info0 = core.infos()
    observations = np.empty((steps, n, obs0.shape[1]), dtype=np.float32)
    infos = []
    for k in range(steps):
        observations[k], rewards[k], _, _ = core.step(acts[k])
        speeds[k] = core.physics.u
        infos.append(core.step_infos())
    for i in [0, 3]:
        env = gym.make("SoftJet-v0", **kw)
        first, first_info = env.reset(seed=seed + i)
        for name, value in readings.items():  # the readings reached both actuators
            assert getattr(env.unwrapped.core.physics.actuator, name) == value
            assert getattr(core.physics.actuator, name) == value
        for name, value in core.coefficients.items():
            assert env.unwrapped.coefficients[name] == pytest.approx(value[i], rel=1e-15)
        np.testing.assert_array_equal(first, obs0[i])
        assert first_info.keys() <= info0.keys()
        for key, value in first_info.items():
            assert value == pytest.approx(info0[key][i], rel=1e-12, abs=1e-15), key
        u = np.empty(steps)
        r = np.empty(steps)
        for k in range(steps):
            obs, r[k], _, _, info = env.step(acts[k, i])
            u[k] = info["x_velocity"]
            # Observations: the same state read the same way, float32 (1e-9 of the scale of each entry).
            np.testing.assert_allclose(obs, observations[k, i], rtol=1e-6, atol=1e-6)
            assert info.keys() == infos[k].keys()
            for key, value in info.items():
                batched = infos[k][key][i]
                if isinstance(value, (bool, np.bool_)) or key == "pulses":
                    assert value == batched, (k, key)
                else:
                    assert value == pytest.approx(batched, rel=1e-9, abs=1e-12 * max(1.0, abs(value))), (k, key)
        scale = np.abs(u).max()
        assert np.max(np.abs(u - speeds[:, i])) <= 1e-9 * scale
        np.testing.assert_allclose(r, rewards[:, i], rtol=1e-9, atol=1e-12)


def test_make_vec_returns_the_batched_env():
    venv = gym.make_vec("SoftJet-v0", num_envs=3, vectorization_mode="vector_entry_point")
    assert isinstance(venv, SoftJetVectorEnv)
    obs, info = venv.reset(seed=0)
    assert obs.shape == (3, 7) and obs.dtype == np.float32
    assert venv.action_space.shape == (3, 1)
    assert info["x_position"].shape == (3,) and info["_x_position"].all()


def test_gymnasium_next_step_autoreset():
    venv = SoftJetVectorEnv(num_envs=2, episode_seconds=0.2)  # 4 control steps
    venv.reset(seed=1)
    a = np.zeros((2, 1), np.float32)
    first_reward = None
    for _ in range(3):
        _, rew, term, trunc, info = venv.step(a)
        first_reward = rew if first_reward is None else first_reward
        assert not (term.any() or trunc.any())
    obs, rew, term, trunc, info = venv.step(a)
    assert trunc.all() and not term.any()
    assert np.all(info["x_position"] > 0)
    # Next step: the vehicles restart from rest with zero reward and a fresh first observation.
    obs, rew, term, trunc, info = venv.step(a)
    assert np.all(rew == 0.0) and not (term.any() or trunc.any())
    np.testing.assert_array_equal(info["x_position"], 0.0)
    np.testing.assert_array_equal(obs[:, 0], 0.0)
    # The new episode repeats the first one (no randomization, no noise).
    obs, rew, *_ = venv.step(a)
    np.testing.assert_array_equal(rew, first_reward)


def test_sb3_vecenv_same_step_autoreset_and_seeding():
    pytest.importorskip("stable_baselines3")
    from softjet_env.rl.sb3_vec_env import SoftJetVecEnv

    def run(seed):
        venv = SoftJetVecEnv(3, episode_seconds=0.25, domain_randomization=True, reset_noise_scale=0.3)
        venv.seed(seed)
        obs = venv.reset()
        out, infos_at_end = [obs], None
        for k in range(7):
            obs, rew, done, infos = venv.step(np.full((3, 1), 0.3, np.float32))
            out.append(obs)
            if k == 4:
                assert done.all()
                infos_at_end = infos
                for info in infos:
                    assert info["TimeLimit.truncated"] is True
                    assert np.isfinite(info["terminal_observation"]).all()
                    # The returned observation is already the next episode's first one ...
                np.testing.assert_array_equal(obs, venv.core.observations())
                assert np.all(venv.core.steps == 0)
                # ... while the terminal observation describes a moving vehicle.
                assert all(info["terminal_observation"][0] != 0.0 for info in infos)
            else:
                assert not done.any()
        return np.concatenate(out), infos_at_end

    a, _ = run(4)
    b, _ = run(4)
    c, _ = run(5)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_sb3_vecenv_attr_plumbing_and_training_smoke():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from softjet_env.rl.sb3_vec_env import SoftJetVecEnv

    venv = SoftJetVecEnv(4, episode_seconds=1.0)
    assert venv.get_attr("frame_skip") == [50] * 4
    assert venv.env_is_wrapped(gym.Wrapper) == [False] * 4
    model = PPO("MlpPolicy", VecNormalize(VecMonitor(venv)), n_steps=32, batch_size=64, seed=0)
    from softjet_env.rl.training import logger_without_folder

    model.set_logger(logger_without_folder(0))  # SB3's default would leave an empty SB3-<date> folder in /tmp
    model.learn(256)
    assert model.num_timesteps == 256


def test_nan_action_names_the_vehicle():
    core = batched_core(6)
    core.seed(0)
    core.reset()
    a = np.zeros((6, 1))
    a[4, 0] = np.nan
    with pytest.raises(ValueError, match="vehicle 4"):
        core.step(a)
    a[4, 0] = 0.0
    a[2, 0] = np.inf
    with pytest.raises(ValueError, match="vehicle 2"):
        core.step(a)
    with pytest.raises(ValueError, match="expected 6 actions"):
        core.step(np.zeros(5))


def test_batched_clips_like_the_single_env():
    core = batched_core(2, motor_time_constant=0.0)
    core.seed(0)
    core.reset()
    core.step(np.array([[3.0], [-7.0]]))
    np.testing.assert_array_equal(core.command, [core.crank_speed_range[1], core.crank_speed_range[0]])


def test_both_backends_are_simulators_and_the_core_runs_on_either():
    from softjet_env.envs.config import EnvConfig
    from softjet_env.envs.core import EnvCore
    from softjet_env.sim.batched import BatchSimulator
    from softjet_env.sim.protocol import Simulator
    from softjet_env.sim.single import MujocoSimulator

    cfg = EnvConfig(task="track", domain_randomization=DR, reset_noise_scale=0.4, episode_seconds=1.0)
    single = EnvCore(cfg)
    batch = EnvCore(cfg, num_envs=1, batched=True)
    assert isinstance(single.simulator, MujocoSimulator) and isinstance(batch.simulator, BatchSimulator)
    assert isinstance(single.simulator, Simulator) and isinstance(batch.simulator, Simulator)
    for core in (single, batch):
        core.seed(9)
        core.reset()
    for a in _actions(20, 1, seed=3):
        o1, r1, t1, tr1 = single.step(a)
        o2, r2, t2, tr2 = batch.step(a)
        np.testing.assert_allclose(o1, o2, rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(r1, r2, rtol=1e-9, atol=1e-12)
        assert (t1 == t2).all() and (tr1 == tr2).all()
    np.testing.assert_allclose(single.simulator.x, batch.simulator.x, rtol=1e-9)
    np.testing.assert_array_equal(single.simulator.time, batch.simulator.time)


def test_batch_state_snapshot_continues_bit_for_bit():
    core = batched_core(4, domain_randomization=DR)
    core.seed(1)
    core.reset()
    acts = _actions(30, 4, seed=5)
    for a in acts[:10]:
        core.step(a)
    snap = core.simulator.get_state()
    other = batched_core(4)  # nominal coefficients: set_state must bring the drawn ones along
    other.simulator.set_state(snap)
    for a in acts[10:]:
        core.simulator.step(core.action_to_crank_speed(np.clip(a[:, 0], -1, 1)), 50)
        other.simulator.step(other.action_to_crank_speed(np.clip(a[:, 0], -1, 1)), 50)
    np.testing.assert_array_equal(core.simulator.x, other.simulator.x)
    np.testing.assert_array_equal(core.simulator.actuator.eps, other.simulator.actuator.eps)


def test_sb3_vecenv_reports_an_unstable_end():
    pytest.importorskip("stable_baselines3")
    from softjet_env.rl.sb3_vec_env import SoftJetVecEnv

    venv = SoftJetVecEnv(2)
    venv.seed(0)
    venv.reset()
    state = venv.core.simulator.get_state()  # (either backend: N MjData or mujoco.batch)
    state["qvel"][0, 0] = np.nan
    venv.core.simulator.set_state(state)
    obs, rew, done, infos = venv.step(np.zeros((2, 1), np.float32))
    assert done.tolist() == [True, False] and rew[0] == 0.0
    assert infos[0]["unstable"] is True and infos[0]["TimeLimit.truncated"] is False
    assert np.isfinite(infos[0]["terminal_observation"]).all() and np.isfinite(obs).all()
    assert venv.core.steps.tolist() == [0, 1]  # vehicle 0 restarted in the same step (SB3's rule)
