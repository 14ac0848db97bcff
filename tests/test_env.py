"""SoftJet-v0: Gymnasium conventions, determinism, robustness, rendering."""

import functools
import math
import pickle

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import softjet_env  # noqa: F401  (registers SoftJet-v0)
from softjet_env import ParameterError, load_prototype


def make(**kw):
    return gym.make("SoftJet-v0", **kw)


def test_both_ids_make_the_env():
    a = gym.make("SoftJet-v0")
    b = gym.make("softjet_env:SoftJet-v0")
    assert type(a.unwrapped) is type(b.unwrapped)
    assert a.unwrapped.prototype.name == "prototype3"
    assert a.unwrapped.frame_skip == 50
    assert a.unwrapped.dt == pytest.approx(0.05)
    assert a.unwrapped.model.opt.timestep == pytest.approx(0.001)
    assert a.unwrapped.data.qpos.shape == (1,)


def test_spaces_and_episode_length():
    env = make(episode_seconds=1.0)
    assert env.action_space.shape == (1,) and env.action_space.dtype == np.float32
    assert env.observation_space.shape == (7,)
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs in env.observation_space
    n = 0
    while True:
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        n += 1
        if term or trunc:
            break
    assert n == 20 and trunc and not term
    assert info["time"] == pytest.approx(1.0)
    for key in ["x_position", "x_velocity", "thrust", "ejected_volume", "shell_contraction",
                "crank_speed", "cable_taut", "pulses"]:
        assert key in info


def test_gymnasium_env_checker():
    from gymnasium.utils.env_checker import check_env

    check_env(make().unwrapped, skip_render_check=True)
    check_env(make(task="track").unwrapped, skip_render_check=True)


def test_sb3_env_checker():
    sb3 = pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_checker import check_env

    assert sb3 is not None
    check_env(make().unwrapped, warn=True)


def test_action_maps_linearly_and_is_clipped():
    env = make(crank_speed_range=(2.0, 12.0), motor_time_constant=0.0)
    base = env.unwrapped
    assert base.action_to_crank_speed(-1.0) == 2.0
    assert base.action_to_crank_speed(1.0) == 12.0
    assert base.action_to_crank_speed(0.0) == 7.0
    assert base.action_to_crank_speed(7.0) == 12.0
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([5.0], dtype=np.float32))
    assert info["crank_command"] == 12.0
    # Ideal motor: the crank turns at the command (or C_tau times it while loaded).
    assert info["crank_speed"] in (pytest.approx(12.0), pytest.approx(12.0 * base.prototype.c_tau))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_action_raises(bad):
    env = make()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="NaN or infinite"):
        env.step(np.array([bad], dtype=np.float32))


def test_bad_options_name_the_parameter():
    with pytest.raises(ParameterError, match="crank_speed_range"):
        make(crank_speed_range=(-1.0, 5.0))
    with pytest.raises(ParameterError, match="control_dt"):
        make(control_dt=0.0015)
    with pytest.raises(ParameterError, match="task"):
        make(task="hover")
    with pytest.raises(ParameterError, match="domain_randomization.c_q"):
        make(domain_randomization={"c_q": (0.1, 0.2)})
    with pytest.raises(ParameterError, match="domain_randomization.c_s"):
        make(domain_randomization={"c_s": (0.5, 9.0)})


def _rollout(env, seed, n=60):
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(123)
    out = [obs]
    for _ in range(n):
        obs, r, *_ = env.step(rng.uniform(-1, 1, size=1).astype(np.float32))
        out.append(np.append(obs, r))
    return np.concatenate(out)


def test_seed_gives_one_trajectory():
    kw = dict(domain_randomization=True, reset_noise_scale=0.5, task="track")
    a = _rollout(make(**kw), seed=7)
    b = _rollout(make(**kw), seed=7)
    c = _rollout(make(**kw), seed=8)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_domain_randomization_draws_per_episode_within_ranges():
    ranges = {"c_s": (0.5, 0.6), "v_e": (0.08, 0.12), "c_d": (1.0, 1.4), "x_am": (0.05, 0.15),
              "c_tau": (0.8, 0.9)}
    env = make(domain_randomization=ranges)
    env.reset(seed=3)
    first = env.unwrapped.coefficients
    env.reset()
    second = env.unwrapped.coefficients
    for k, (lo, hi) in ranges.items():
        assert lo <= first[k] <= hi and lo <= second[k] <= hi
        assert first[k] != second[k]
    ph = env.unwrapped.physics
    assert ph.model.dof_armature[0] == pytest.approx(second["x_am"])
    assert ph.actuator.c_s[0] == pytest.approx(second["c_s"])


def test_cruise_reward_is_progress_minus_command_cost():
    env = make(command_change_cost=0.5)
    env.reset(seed=0)
    x0 = 0.0
    for a in [0.2, 0.2, -0.4]:
        _, r, _, _, info = env.step(np.array([a], dtype=np.float32))
        dx = info["x_position"] - x0
        x0 = info["x_position"]
        progress = dx / (0.1 * 0.05)
        assert r == pytest.approx(progress + info["reward_command_change"], rel=1e-9, abs=1e-12)
    assert info["reward_command_change"] == pytest.approx(-0.5 * 0.6**2)


def test_track_observation_carries_the_target():
    env = make(task="track", target_speed_range=(0.03, 0.05))
    obs, info = env.reset(seed=0)
    assert obs.shape == (8,)
    assert 0.03 <= info["target_speed"] <= 0.05
    assert obs[7] == pytest.approx(info["target_speed"] / 0.1, rel=1e-6)
    _, r, _, _, info = env.step(np.array([0.0], dtype=np.float32))
    u_mean = info["x_position"] / 0.05
    assert r == pytest.approx(-abs(u_mean - info["target_speed"]) / 0.1 + info["reward_command_change"], rel=1e-6)


def test_observation_matches_state():
    env = make(motor_time_constant=0.0)
    env.reset(seed=0)
    for _ in range(7):
        obs, *_ , info = env.step(np.array([0.1], dtype=np.float32))
    p = env.unwrapped.prototype
    assert obs[0] == pytest.approx(info["x_velocity"] / 0.1, rel=1e-5)
    assert obs[1] == pytest.approx(info["shell_contraction"] / p.eps_max, rel=1e-5)
    assert obs[3] == pytest.approx(math.sin(info["crank_angle"]), abs=1e-6)
    assert obs[4] == pytest.approx(math.cos(info["crank_angle"]), abs=1e-6)
    assert obs[6] == float(info["cable_taut"])
    assert info["ejected_volume"] == pytest.approx(float(p.ejected_volume(info["shell_contraction"])))


def test_ten_thousand_random_steps_stay_finite():
    env = make(domain_randomization=True, reset_noise_scale=1.0, episode_seconds=5.0)
    env.reset(seed=11)
    env.action_space.seed(11)
    for _ in range(10_000):
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        assert np.all(np.isfinite(obs)) and math.isfinite(r)
        assert not term
        if trunc:
            env.reset()


def test_pickle_round_trip_continues_identically():
    env = make(domain_randomization=True).unwrapped
    env.reset(seed=5)
    for _ in range(13):
        env.step(np.array([0.4], dtype=np.float32))
    clone = pickle.loads(pickle.dumps(env))
    for _ in range(20):
        a = env.step(np.array([-0.2], dtype=np.float32))
        b = clone.step(np.array([-0.2], dtype=np.float32))
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1] == b[1]


def test_runs_under_sb3_subprocvecenv():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.vec_env import SubprocVecEnv

    # The "module:id" form imports softjet_env inside each worker process.
    factory = functools.partial(gym.make, "softjet_env:SoftJet-v0", episode_seconds=0.5)
    venv = SubprocVecEnv([factory] * 2, start_method="spawn")
    try:
        venv.seed(0)
        obs = venv.reset()
        assert obs.shape == (2, 7)
        for _ in range(12):  # crosses an episode end (10 steps): auto-reset
            obs, rew, done, infos = venv.step(np.zeros((2, 1), dtype=np.float32))
            assert np.all(np.isfinite(obs)) and np.all(np.isfinite(rew))
            if done.any():
                assert all("terminal_observation" in i for i in infos)
                assert np.all(np.isfinite(infos[0]["terminal_observation"]))
    finally:
        venv.close()


def test_render_rgb_array_shows_the_vehicle(headless_gl):
    env = make(render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0)
    for _ in range(5):
        env.step(np.array([0.5], dtype=np.float32))
    frame = env.render()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    assert frame.std() > 5.0
    # The shell is drawn orange-red and the water blue: the tracking camera keeps the vehicle in the
    # middle of the frame, and nothing else in the scene is red.
    f = frame.astype(int)
    red = (f[..., 0] > f[..., 2] + 60) & (f[..., 0] > f[..., 1] + 30)
    rows, cols = np.nonzero(red)
    assert rows.size > 50
    assert abs(cols.mean() - 80) < 25 and abs(rows.mean() - 60) < 30
    env.close()


def test_prototype_option_accepts_a_file(tmp_path):
    src = load_prototype("prototype1").source
    dst = tmp_path / "mine.toml"
    dst.write_text(open(src).read().replace('name = "prototype1"', 'name = "mine"'))
    env = make(prototype=str(dst))
    assert env.unwrapped.prototype.name == "mine"


# -- issue 9: every mistake a clear error; an unstable state ends the episode ----------------------------
@pytest.mark.parametrize(("action", "error", "match"), [
    (None, ValueError, "action is None"),
    ("fast", TypeError, "real numbers"),
    (np.array(["0.5"]), TypeError, "real numbers"),
    (0.5 + 0.1j, TypeError, "real numbers"),
    (np.array([0.5 + 0j]), TypeError, "complex"),
    ([None], TypeError, "real numbers"),
    (np.zeros(3), ValueError, "one value"),
])
def test_malformed_actions_are_refused_clearly(action, error, match):
    env = make()
    env.reset(seed=0)
    with pytest.raises(error, match=match):
        env.unwrapped.step(action)


def test_plain_float_and_int_actions_work_like_arrays():
    a, b = make().unwrapped, make().unwrapped
    a.reset(seed=0)
    b.reset(seed=0)
    for act in [1, 0.25, -1]:
        ra = a.step(act)
        rb = b.step(np.array([act], dtype=np.float32))
        np.testing.assert_array_equal(ra[0], rb[0])
        assert ra[1] == rb[1]


def _assert_unstable_end(obs, r, term, trunc, info):
    assert term and info["unstable"] is True and not trunc
    assert np.isfinite(obs).all() and r == 0.0
    assert info["time"] > 0.0  # MuJoCo did not silently restart the simulation


def test_mujoco_instability_terminates_instead_of_a_silent_reset():
    env = make()
    base = env.unwrapped
    assert base.model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_AUTORESET
    env.reset(seed=0)
    _, _, term, _, info = env.step(np.array([0.3], np.float32))
    assert not term and info["unstable"] is False
    base.data.qvel[0] = 1e12  # beyond MuJoCo's bound on speeds: a bad-state warning
    _assert_unstable_end(*env.step(np.array([0.3], np.float32)))
    # A NaN state also ends the episode, and the observation still holds no NaN.
    env.reset(seed=0)
    base.data.qvel[0] = np.nan
    _assert_unstable_end(*env.step(np.array([0.3], np.float32)))
    # Reset clears the flag.
    _, info = env.reset(seed=0)
    assert info["unstable"] is False
    assert not env.step(np.array([0.3], np.float32))[2]


def test_a_tiny_nozzle_is_refused_before_any_episode():
    """Issue 9's case, a 1e-9 mm^2 nozzle, made MuJoCo auto-reset while the episode went on. The
    nozzle bound (limits.PROTOTYPE_BOUNDS, >= 1 mm^2) now refuses it where the mistake is made;
    an instability that still happens ends the episode (the injected-state test above)."""
    with pytest.raises(ParameterError, match=r"jet.nozzle_area_mm2: must lie in \[1, .*got 1e-09 mm\^2"):
        load_prototype("prototype3").replace(nozzle_area=1e-15)


def test_scalar_path_equals_the_vehicle_array_path():
    """EnvCore.step_one (the single env's hot path, floats) against EnvCore.step on the same simulator type."""
    from softjet_env.envs.config import EnvConfig
    from softjet_env.envs.core import EnvCore

    cfg = EnvConfig(task="track", domain_randomization=True, reset_noise_scale=0.7, episode_seconds=2.0)
    one, arr = EnvCore(cfg), EnvCore(cfg)
    assert type(one.simulator) is type(arr.simulator)
    for core in (one, arr):
        core.seed(17)
        core.reset()
    acts = np.random.default_rng(2).uniform(-1.3, 1.3, size=(40, 1)).astype(np.float32)
    for k, a in enumerate(acts):
        o1, r1, t1, tr1 = one.step_one(a)
        o2, r2, t2, tr2 = arr.step(a)
        np.testing.assert_allclose(o1, o2[0], rtol=1e-7, atol=1e-7)
        assert r1 == pytest.approx(r2[0], rel=1e-14, abs=1e-15)
        assert (t1, tr1) == (bool(t2[0]), bool(tr2[0])) == (False, k == 39)
        info1, info2 = one.info_one(), arr.step_infos()
        assert one.info_one() == info1  # the info step_one built equals one read from the state
        assert info1.keys() == info2.keys()
        for key, v in info1.items():
            assert v == pytest.approx(info2[key][0], rel=1e-14, abs=1e-18), key


def test_env_exposes_its_task():
    env = make(task="track")
    assert env.unwrapped.metadata["task"] == "track" and env.spec.kwargs["task"] == "track"
    assert [e.name for e in env.unwrapped.core.observation_entries][-1] == "target_speed"
    assert make().unwrapped.metadata["task"] == "cruise"


def test_scalar_crank_state_equals_the_actuators_rule():
    """EnvCore._crank_one (floats) against Actuator.taut / Actuator.crank_speed, over every mode."""
    from softjet_env.envs.config import EnvConfig
    from softjet_env.envs.core import EnvCore
    from softjet_env.physics.actuator import LOADED, RELEASE, SLACK

    core = EnvCore(EnvConfig(motor_time_constant=0.0))
    core.seed(0)
    core.reset()
    act = core.simulator.actuator
    seen = set()
    rng = np.random.default_rng(4)
    for _ in range(300):
        core.step_one(rng.uniform(-1, 1, size=1))
        alpha, eps, rate, eps_max, crank_speed, taut = core._crank_one()
        assert taut == bool(act.taut[0])
        assert crank_speed == act.crank_speed[0]
        assert (alpha, eps, rate, eps_max) == (act.alpha[0], act.eps[0], act.eps_rate[0], act.eps_max[0])
        seen.add((int(act.mode[0]), taut))
    # Every branch was exercised: slack, loaded (taut), release both taut and slack.
    assert {(SLACK, False), (LOADED, True), (RELEASE, True), (RELEASE, False)} <= seen


def test_an_unstable_episode_writes_no_file_in_the_current_folder(tmp_path, monkeypatch, caplog):
    """MuJoCo's default warning handler appends to ./MUJOCO_LOG.TXT; ours logs instead."""
    from softjet_env.envs.vector_env import SoftJetVectorEnv

    monkeypatch.chdir(tmp_path)
    env = make()
    env.reset(seed=0)
    env.unwrapped.data.qvel[0] = 1e12
    assert env.step(np.zeros(1, np.float32))[2]
    venv = SoftJetVectorEnv(2)
    venv.reset(seed=0)
    state = venv.simulator.get_state()  # (either backend: N MjData or mujoco.batch)
    state["qvel"][1, 0] = 1e12
    venv.simulator.set_state(state)
    assert venv.step(np.zeros((2, 1), np.float32))[2].tolist() == [False, True]
    assert list(tmp_path.iterdir()) == []
    assert any("unstable" in r.getMessage() and r.name == "softjet_env.mujoco" for r in caplog.records)
