"""SoftJet3D-v0: the environment on the free body, its tasks, vector env and heading controller."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import softjet_env  # noqa: F401  (registers the environments)
from softjet_env.errors import ParameterError
from softjet_env.rl.heading_controller import HeadingController

OMEGA = 7.65  # rad/s
HI = 2.0 * math.pi * 3.2  # the default crank_speed_range's top (rad/s)
A_OMEGA = 2.0 * OMEGA / HI - 1.0  # the action of OMEGA


def _make(**kw):
    return gym.make("SoftJet3D-v0", **kw).unwrapped


@pytest.mark.parametrize("task", ["cruise", "waypoint", "heading"])
def test_check_env(task):
    env = _make(prototype="prototype1", task=task, episode_seconds=2.0)
    check_env(env, skip_render_check=True)
    assert env.observation_space.shape == (18 + {"cruise": 0, "waypoint": 3, "heading": 2}[task],)
    assert env.action_space.shape == (3,)


# Measured with the thrust line through the centre of mass (tests/test_free_body.py).
@pytest.mark.parametrize("name", ["prototype1", "prototype2", "prototype3"])
def test_cruise_with_fixed_nozzle_swims_as_far_as_softjet_v0(name):
    one = gym.make("SoftJet-v0", prototype=name, task="cruise").unwrapped
    free = _make(prototype=name, task="cruise", steerable_nozzle=False, episode_seconds=25.0)
    one.reset(seed=0)
    free.reset(seed=0)
    for _ in range(500):  # 25 s
        _, _, _, _, info1 = one.step(np.array([A_OMEGA], dtype=np.float32))
        # the nozzle entries are ignored with a fixed nozzle
        _, r, term, trunc, info3 = free.step(np.array([A_OMEGA, 1.0, -1.0], dtype=np.float32))
    assert trunc and not term
    assert info3["time"] == pytest.approx(25.0, abs=1e-9)
    along = info3["position"][0]  # the initial heading is +x
    assert along == pytest.approx(info1["x_position"], rel=0.02)
    assert abs(info3["position"][1]) < 1e-6
    np.testing.assert_array_equal(info3["nozzle_angles"], 0.0)


def test_yawed_nozzle_turns_by_its_sign():
    rates = {}
    for sign in (1.0, -1.0):
        env = _make(prototype="prototype1", task="cruise")
        env.reset(seed=0)
        yaw = []
        for _ in range(160):  # 8 s
            _, _, _, _, info = env.step(np.array([1.0, 0.0, 0.5 * sign]))
            yaw.append(info["euler"][2])
        yaw = np.unwrap(yaw)
        rates[sign] = (yaw[-1] - yaw[79]) / 4.0
        assert math.copysign(1.0, rates[sign]) == -sign  # +yaw pushes the tail to +y: turns right
        assert abs(info["nozzle_angles"][1]) == pytest.approx(0.5 * math.radians(30.0), rel=1e-3)
    assert rates[1.0] == pytest.approx(-rates[-1.0], rel=1e-9)
    assert abs(rates[1.0]) > 0.05


def test_waypoint_reward_formula_and_the_controller_reaches_goals():
    env = _make(prototype="prototype1", task="waypoint", waypoint_count=2)
    ctrl = HeadingController.for_env(env)
    obs, info = env.reset(seed=0)
    goals = env.task.goals[0].copy()
    d_first = np.linalg.norm(goals[0] - info["position"])
    prev_a = np.array([-1.0, 0.0, 0.0])
    reached_at, bonuses = [], 0
    for k in range(800):
        goal = info["goal"]
        p0 = info["position"]
        a = ctrl(obs)
        obs, r, term, trunc, info = env.step(a)
        d0, d1 = np.linalg.norm(goal - p0), np.linalg.norm(goal - info["position"])
        bonus = 10.0 if d1 < 0.15 else 0.0
        expected = (d0 - d1) / (0.1 * 0.05) + bonus - 0.01 * np.sum((a - prev_a) ** 2)
        assert r == pytest.approx(expected, rel=1e-6, abs=1e-9)
        assert info["reward_bonus"] == bonus
        if bonus:
            reached_at.append(k)
            bonuses += 1
            assert d1 < 0.15
        # the observation is the goal vector in body axes
        np.testing.assert_allclose(obs[18:21], env.simulator.rotation[0].T @ (info["goal"] - info["position"]),
                                   atol=1e-6)
        prev_a = a.astype(float)
        if term or trunc:
            break
    assert d_first > 0.4  # the first goal was not next to the start
    assert bonuses == 2 and term and not trunc and info["task_done"]
    assert info["waypoints_reached"] == 2
    assert reached_at[0] < 600  # within the 40 s episode, well before its end


def test_waypoint_time_cost_charges_every_step_and_nothing_else():
    """The same course swum with w = 0 and w = 7 /s: the same trajectory (the reward does not act on
    the vehicle), every step costs w dt = 0.35 more, and the returns differ by w dt times the
    steps."""
    runs = {}
    for w in (0.0, 7.0):
        env = _make(prototype="prototype1", task="waypoint", waypoint_count=2, waypoint_time_cost=w)
        ctrl = HeadingController.for_env(env)
        obs, info = env.reset(seed=3)
        rewards, times, positions = [], [], []
        for _ in range(800):
            obs, r, term, trunc, info = env.step(ctrl(obs))
            rewards.append(r)
            times.append(info["reward_time"])
            positions.append(info["position"])
            if term or trunc:
                break
        assert term and info["task_done"]
        runs[w] = (np.array(rewards), np.array(times), np.array(positions))
    (r0, t0, p0), (r7, t7, p7) = runs[0.0], runs[7.0]
    np.testing.assert_array_equal(p0, p7)
    np.testing.assert_array_equal(t0, 0.0)
    np.testing.assert_allclose(t7, -7.0 * 0.05, rtol=1e-15)
    np.testing.assert_allclose(r7, r0 - 0.35, rtol=1e-12, atol=1e-12)
    assert r7.sum() == pytest.approx(r0.sum() - 0.35 * r0.size, rel=1e-12)


def test_heading_reward_formula_and_the_controller_holds_heading():
    env = _make(prototype="prototype2", task="heading", heading_range=1.0, depth_range=0.2)
    ctrl = HeadingController.for_env(env)
    obs, info = env.reset(seed=4)
    psi_t, z_t = info["target_heading"], info["target_depth"]
    assert abs(psi_t) <= 1.0 and abs(z_t - 1.0) <= 0.2
    e = np.array([math.cos(psi_t), math.sin(psi_t), 0.0])
    prev_a = np.array([-1.0, 0.0, 0.0])
    errors = []
    for _ in range(600):
        p0 = info["position"]
        a = ctrl(obs)
        obs, r, _, _, info = env.step(a)
        eh = (psi_t - info["euler"][2] + math.pi) % (2 * math.pi) - math.pi
        ed = z_t + info["position"][2]
        expected = (np.dot(info["position"] - p0, e) / 0.005 - abs(eh) / math.pi - abs(ed) / 0.1
                    - 0.01 * np.sum((a - prev_a) ** 2))
        assert r == pytest.approx(expected, rel=1e-6, abs=1e-9)
        assert obs[18] == pytest.approx(eh / math.pi, abs=1e-6)
        errors.append((eh, ed))
        prev_a = a.astype(float)
    late = np.abs(np.array(errors[-200:]))  # the last 10 s of 30 s
    assert abs(errors[0][0]) > 0.5  # it had to turn
    assert late[:, 0].max() < 0.1 and late[:, 1].max() < 0.02


def test_determinism_with_a_seed():
    kw = dict(prototype="prototype3", task="waypoint", domain_randomization=True, reset_noise_scale=0.5)
    runs = []
    for seed in (7, 7, 8):
        env = _make(**kw)
        obs, info = env.reset(seed=seed)
        rng = np.random.default_rng(0)
        traj = [obs]
        for _ in range(20):
            traj.append(env.step(rng.uniform(-1, 1, 3))[0])
        runs.append((np.array(traj), env.task.goals[0].copy(), env.coefficients))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])
    assert runs[0][2] == runs[1][2]
    assert not np.array_equal(runs[0][1], runs[2][1])
    assert runs[0][2]["c_d"] != runs[2][2]["c_d"]


def test_domain_randomization_reaches_the_free_body():
    env = _make(prototype="prototype1", task="cruise", domain_randomization={"x_am": (0.2, 0.3), "c_d": (0.5, 0.6)})
    env.reset(seed=3)
    c = env.coefficients
    assert 0.2 <= c["x_am"] <= 0.3 and 0.5 <= c["c_d"] <= 0.6
    sim = env.simulator
    assert sim.added_mass_m11[0] == c["x_am"]
    fluid = sim.model.geom_fluid[sim.hull_geom]
    assert fluid[1] == pytest.approx(0.5 * c["c_d"])
    assert fluid[6] == pytest.approx(c["x_am"] / 1000.0)


def test_random_steps_with_domain_randomization_stay_finite():
    # 10 x 200 = 2,000 random steps in 20 randomized episodes of 100 steps, each vehicle through one
    # auto-reset (as many steps and draws as 4 x 500, in 2/5 of the time: the batch steps ten
    # vehicles for little more than four)
    n = 10
    env = gym.make_vec("SoftJet3D-v0", num_envs=n, vectorization_mode="vector_entry_point",
                       prototype="prototype3", task="waypoint", domain_randomization=True, reset_noise_scale=1.0,
                       current=(0.03, -0.02, 0.01), episode_seconds=5.0, nthread=1)
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(1)
    ended = np.zeros(n, dtype=int)
    for _ in range(200):
        obs, r, term, trunc, info = env.step(rng.uniform(-1.5, 1.5, (n, 3)))
        assert np.isfinite(obs).all() and np.isfinite(r).all()
        assert not info["unstable"].any()
        ended += term | trunc
    np.testing.assert_array_equal(ended, 1)
    assert np.all(np.abs(env.unwrapped.core.simulator.servo.angles) <= math.radians(30) + 1e-12)


def test_vector_env_equals_single_envs():
    n, seed = 3, 11
    kw = dict(prototype="prototype2", task="waypoint", domain_randomization=True, reset_noise_scale=0.5,
              episode_seconds=1.0, waypoint_radius=0.02)
    venv = gym.make_vec("SoftJet3D-v0", num_envs=n, vectorization_mode="vector_entry_point", nthread=1, **kw)
    envs = [_make(**kw) for _ in range(n)]
    vobs, _ = venv.reset(seed=seed)
    sobs = [e.reset(seed=seed + i)[0] for i, e in enumerate(envs)]
    np.testing.assert_allclose(vobs, np.array(sobs), rtol=0, atol=1e-9)
    rng = np.random.default_rng(5)
    pending = np.zeros(n, dtype=bool)
    for _ in range(45):  # two auto-resets (episodes of 20 steps)
        actions = rng.uniform(-1, 1, (n, 3))
        vobs, vr, vterm, vtrunc, vinfo = venv.step(actions)
        for i, e in enumerate(envs):
            if pending[i]:  # NEXT_STEP: this step resets the vehicle
                o, _ = e.reset()
                r, te, tr = 0.0, False, False
            else:
                o, r, te, tr, _ = e.step(actions[i])
            np.testing.assert_allclose(vobs[i], o, rtol=0, atol=1e-6)  # float32 observations
            assert vr[i] == pytest.approx(r, abs=1e-9)
            assert (vterm[i], vtrunc[i]) == (te, tr)
            np.testing.assert_allclose(venv.unwrapped.core.simulator.qpos[i], e.simulator.data.qpos, rtol=0, atol=1e-9)
            pending[i] = te or tr
    assert np.ptp(venv.unwrapped.core.simulator.qpos[:, 1]) > 1e-4  # the vehicles did differ


def test_bad_inputs_raise():
    env = _make(prototype="prototype1")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.array([0.0, math.nan, 0.0]))
    with pytest.raises(ValueError, match="3 values"):
        env.step(np.array([0.0]))
    with pytest.raises(TypeError):
        env.step("go")
    with pytest.raises(ParameterError, match="unknown option"):
        _make(prototype="prototype1", targt=1)
    with pytest.raises(ParameterError, match="target_speed_range"):
        _make(target_speed_range=(0.0, 0.1))  # a SoftJet-v0 option no 3-D task uses
    with pytest.raises(ParameterError, match="task"):
        _make(task="track")
    with pytest.raises(ParameterError, match="current"):
        _make(current=(0.0, math.nan, 0.0))
    with pytest.raises(ParameterError, match="waypoint_distance_range"):
        _make(waypoint_distance_range=(0.5, 0.1))
    with pytest.raises(ParameterError, match=r"waypoint_time_cost.*reward units per second.*-1"):
        _make(waypoint_time_cost=-1.0)


def test_instability_terminates_with_info():
    env = _make(prototype="prototype1", task="cruise")
    env.reset(seed=0)
    env.simulator.data.qvel[0] = math.nan  # a non-finite state, as an unstable step would leave
    obs, r, term, _, info = env.step(np.zeros(3))
    assert term and info["unstable"] and r == 0.0
    assert np.isfinite(obs).all()


def test_render_rgb_array(headless_gl):
    env = _make(prototype="prototype1", task="waypoint", render_mode="rgb_array", width=96, height=64)
    env.reset(seed=0)
    frames = []
    for yaw in (1.0, -1.0):
        for _ in range(4):
            env.step(np.array([0.0, 0.0, yaw]))
        frames.append(env.render())
    for f in frames:
        assert f.shape == (64, 96, 3) and f.dtype == np.uint8 and f.std() > 1.0
    assert np.abs(frames[0].astype(int) - frames[1].astype(int)).sum() > 0  # the nozzle turned
    env.close()


def test_sb3_vec_env_follows_the_vector_env():
    pytest.importorskip("stable_baselines3")
    from softjet_env.rl.sb3_vec_env import SoftJet3DVecEnv

    kw = dict(prototype="prototype1", task="heading", episode_seconds=0.5, nthread=1)
    sb3 = SoftJet3DVecEnv(2, **kw)
    venv = gym.make_vec("SoftJet3D-v0", num_envs=2, vectorization_mode="vector_entry_point", **kw)
    sb3.seed(5)
    o1 = sb3.reset()
    o2, _ = venv.reset(seed=5)
    np.testing.assert_array_equal(o1, o2)
    rng = np.random.default_rng(0)
    for k in range(10):  # episodes of 10 steps: the last one ends them
        a = rng.uniform(-1, 1, (2, 3))
        o1, r1, done, infos = sb3.step(a)
        o2, r2, term, trunc, _ = venv.step(a)
        np.testing.assert_allclose(r1, r2, rtol=1e-6)
        if k < 9:
            np.testing.assert_array_equal(o1, o2)
            assert not done.any()
    assert done.all() and all(i["TimeLimit.truncated"] for i in infos)
    np.testing.assert_array_equal(np.stack([i["terminal_observation"] for i in infos]), o2)
    with pytest.raises(ParameterError, match="unknown option"):
        SoftJet3DVecEnv(2, prototype="prototype1", bogus=1)


def test_vector_render_gives_one_frame_per_vehicle(headless_gl):
    venv = gym.make_vec("SoftJet3D-v0", num_envs=2, vectorization_mode="vector_entry_point", prototype="prototype1",
                        render_mode="rgb_array", width=48, height=32, nthread=1)
    venv.reset(seed=0)
    venv.step(np.array([[1.0, 0.0, 1.0], [1.0, 0.0, -1.0]]))
    frames = venv.render()
    assert len(frames) == 2 and all(f.shape == (32, 48, 3) for f in frames)
    venv.close()


def test_vector_render_draws_what_the_single_render_draws(headless_gl):
    """Vehicle i of the vector env (seed s) is the single env seeded s + i: the same frame, with
    the jet arrow and the goals (one marker implementation, envs.softjet3d.vehicle_markers)."""
    kw = dict(prototype="prototype1", task="waypoint", render_mode="rgb_array", width=64, height=48)
    venv = gym.make_vec("SoftJet3D-v0", num_envs=2, vectorization_mode="vector_entry_point", nthread=1, **kw)
    venv.reset(seed=3)
    singles = [_make(**kw) for _ in range(2)]
    for i, env in enumerate(singles):
        env.reset(seed=3 + i)
    actions = np.array([[1.0, 0.0, 1.0], [1.0, 0.0, -1.0]])
    for _ in range(6):
        venv.step(actions)
        for env, a in zip(singles, actions, strict=True):
            env.step(a)
    frames = venv.render()
    for env, frame in zip(singles, frames, strict=True):
        single = env.render()
        assert np.abs(frame.astype(int) - single.astype(int)).mean() < 0.5
        env.close()
    # the markers are drawn: without them the frame differs
    from softjet_env.envs.rendering import VehicleFrames

    core = venv.unwrapped.core
    bare = VehicleFrames(core.simulator.batch.get_model(0), 64, 48, "track")
    inner = venv.unwrapped._pose
    plain = bare.render(1, lambda i, m, d: (inner(i, m, d), None)[1])[0]
    bare.close()
    assert np.abs(plain.astype(int) - frames[0].astype(int)).sum() > 0
    venv.close()


def test_record_script_writes_only_its_gif(tmp_path, headless_gl):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "eval" / "record_softjet3d.py"
    spec = importlib.util.spec_from_file_location("record_softjet3d", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = tmp_path / "w.gif"
    summary = mod.record(out, prototype="prototype3", width=48, height=32, fps=5, seconds=3.0)
    assert out.is_file() and summary["bytes"] == out.stat().st_size > 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["w.gif"]
    assert summary["time_s"] == pytest.approx(3.0, abs=1e-9) and summary["frames"] >= 15
    with pytest.raises(ParameterError, match="out"):
        mod.record(tmp_path / "w.avi")


def test_current_carries_a_vehicle_at_rest():
    env = _make(prototype="prototype1", task="cruise", current=(0.0, 0.04, 0.0))
    env.reset(seed=0)
    for _ in range(100):  # 5 s with the crank stopped (action -1 = 0 rad/s)
        _, _, _, _, info = env.step(np.array([-1.0, 0.0, 0.0]))
    assert info["pulses"] == 0
    vy = info["velocity"][1]
    assert 0.0 < vy < 0.04  # drag accelerates it toward the current, never beyond
    assert info["position"][1] > 0.0 and abs(info["position"][0]) < 1e-9


def test_instability_writes_no_mujoco_log(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    env = _make(prototype="prototype1", task="cruise")
    env.reset(seed=0)
    env.simulator.data.qvel[0] = math.inf
    assert env.step(np.zeros(3))[2]
    assert list(tmp_path.iterdir()) == []  # MuJoCo's warnings go to the logger, not MUJOCO_LOG.TXT


def test_markers_are_the_jet_arrow_and_the_goals_with_their_reach_radius():
    """Without a GL context: vehicle_markers' jet arrow starts at the nozzle and points along the
    jet (opposite to the thrust), its length a (0.4 + min(2, 10 tau)); each waypoint gets a
    2 cm sphere and a translucent one of the reach radius, the current goal green (issue 29)."""
    import mujoco

    from softjet_env.envs.softjet3d import vehicle_markers
    from softjet_env.sim.free_body import euler_to_quat, quat_to_mat

    env = _make(prototype="prototype1", task="waypoint")
    env.reset(seed=2)
    hull, task = env.core.simulator.hull, env.task
    R = quat_to_mat(euler_to_quat(0.1, -0.2, 0.7))
    position = np.array([0.3, -0.1, -0.9])
    pitch, yaw = 0.2, -0.3
    out = vehicle_markers(position, R, (pitch, yaw), hull, 0.05, task, 0)
    a = hull.semi_axes[0]
    arrow = out[0]
    assert arrow["type"] == mujoco.mjtGeom.mjGEOM_ARROW
    np.testing.assert_allclose(arrow["pos"], position + R @ np.asarray(hull.nozzle_position), atol=1e-15)
    thrust = R @ np.array([math.cos(pitch) * math.cos(yaw), math.cos(pitch) * math.sin(yaw), -math.sin(pitch)])
    mat = arrow["mat"].reshape(3, 3)
    np.testing.assert_allclose(mat[:, 2], -thrust, atol=1e-12)  # the arrow's axis: the jet
    np.testing.assert_allclose(mat.T @ mat, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(arrow["size"], [0.1 * a, 0.1 * a, a * (0.4 + 0.5)], rtol=1e-12)
    assert vehicle_markers(position, R, (pitch, yaw), hull, 1.0, task, 0)[0]["size"][2] == pytest.approx(2.4 * a)
    spheres = out[1:]
    assert len(spheres) == 2 * task.count
    for j, g in enumerate(task.goals[0]):
        dot, reach = spheres[2 * j], spheres[2 * j + 1]
        np.testing.assert_allclose(dot["pos"], g)
        np.testing.assert_allclose(reach["pos"], g)
        np.testing.assert_allclose(dot["size"], [0.02] * 3)
        np.testing.assert_allclose(reach["size"], [task.radius] * 3)
        assert reach["rgba"][3] < dot["rgba"][3]
    np.testing.assert_allclose(spheres[0]["rgba"][:3], [0.2, 0.9, 0.3])  # the current goal
    # a jet straight down (|z| > 0.9) takes the other branch and is still drawn along the jet
    down = vehicle_markers(position, quat_to_mat(euler_to_quat(0.0, -math.pi / 2, 0.0)), (0.0, 0.0), hull, 0.0,
                           task, 0)[0]["mat"].reshape(3, 3)
    np.testing.assert_allclose(np.abs(down[:, 2]), [0.0, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(down.T @ down, np.eye(3), atol=1e-12)
    # the env's own markers: the vehicle's pose, servo angles and the last step's mean thrust
    _, _, _, _, info = env.step(np.array([1.0, 0.3, -0.4], dtype=np.float32))
    sim = env.core.simulator
    mine = env.markers()
    assert info["thrust"] > 0.0
    expected = vehicle_markers(info["position"], sim.rotation[0], info["nozzle_angles"], hull, info["thrust"], task, 0)
    assert len(mine) == len(expected)
    for m, e in zip(mine, expected, strict=True):
        for key in ("pos", "size", "rgba"):
            np.testing.assert_allclose(m[key], e[key], rtol=1e-12)
    np.testing.assert_allclose(mine[0]["mat"], expected[0]["mat"], rtol=1e-12)


def test_single_render_draws_the_markers_and_a_rendered_vector_env_pickles(headless_gl):
    """The single env's frame carries its markers (the jet arrow, the goals): without them it
    differs. A (SoftJet-v0) vector env that has rendered still pickles (its GL renderer is left
    out) and the copy steps on identically (issue 29)."""
    import pickle

    env = _make(prototype="prototype1", task="waypoint", render_mode="rgb_array", width=64, height=48)
    env.reset(seed=3)
    for _ in range(4):
        env.step(np.array([1.0, 0.0, 0.5], dtype=np.float32))
    with_markers = env.render()
    env.markers = list  # no markers
    plain = env.render()
    assert np.abs(with_markers.astype(int) - plain.astype(int)).sum() > 0
    env.close()
    # SoftJet-v0's vector env (the free-body batch has no snapshot): the same render state
    venv = gym.make_vec("SoftJet-v0", num_envs=2, vectorization_mode="vector_entry_point", nthread=1,
                        render_mode="rgb_array", width=32, height=24)
    venv.reset(seed=1)
    venv.render()
    copy = pickle.loads(pickle.dumps(venv.unwrapped))
    actions = np.array([[0.4], [-0.2]])
    a, *_ = venv.step(actions)
    b, *_ = copy.step(actions)
    np.testing.assert_array_equal(a, b)
    venv.close()
