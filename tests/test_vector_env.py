"""SoftJetVectorEnv against Gymnasium's own SyncVectorEnv of SoftJet-v0, in each autoreset mode."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import softjet_env  # noqa: F401
from softjet_env.envs.vector_env import SoftJetVectorEnv

N = 3
KW = dict(task="track", episode_seconds=0.25, domain_randomization=True, reset_noise_scale=0.3)


def _pair(mode):
    ours = gym.make_vec("SoftJet-v0", num_envs=N, vectorization_mode="vector_entry_point",
                        autoreset_mode=mode, **KW)
    sync = gym.make_vec("SoftJet-v0", num_envs=N, vectorization_mode="sync",
                        vector_kwargs={"autoreset_mode": mode}, **KW)
    assert isinstance(ours, SoftJetVectorEnv) and isinstance(sync, SyncVectorEnv)
    assert ours.metadata["autoreset_mode"] is mode and sync.metadata["autoreset_mode"] is mode
    return ours, sync


def _run(venv, mode, steps=16):
    """Seeded rollout; vehicle 1 restarts at step 2 (reset_mask) so the episodes end out of step."""
    rng = np.random.default_rng(0)
    obs, _ = venv.reset(seed=5)
    trace = [("reset", obs, None, None, None, None)]
    for k in range(steps):
        if k == 2:
            obs, _ = venv.reset(options={"reset_mask": np.array([False, True, False])})
            trace.append(("mask", obs, None, None, None, None))
        a = rng.uniform(-1.2, 1.2, size=(N, 1)).astype(np.float32)
        obs, r, term, trunc, info = venv.step(a)
        final = None
        if "_final_obs" in info:
            final = (info["_final_obs"].copy(), [info["final_obs"][i] for i in np.nonzero(info["_final_obs"])[0]])
        trace.append(("step", obs, r, term, trunc, final))
        done = term | trunc
        if mode == AutoresetMode.DISABLED and done.any():
            obs, _ = venv.reset(options={"reset_mask": done.copy()})
            trace.append(("mask", obs, None, None, None, None))
    return trace


@pytest.mark.parametrize("mode", list(AutoresetMode))
def test_each_autoreset_mode_matches_gymnasiums_sync_vector_env(mode):
    ours, sync = _pair(mode)
    a, b = _run(ours, mode), _run(sync, mode)
    assert [t[0] for t in a] == [t[0] for t in b]
    ended = 0
    for (kind, o1, r1, te1, tr1, f1), (_, o2, r2, te2, tr2, f2) in zip(a, b, strict=True):
        np.testing.assert_allclose(o1, o2, rtol=1e-6, atol=1e-6)
        if kind != "step":
            continue
        np.testing.assert_allclose(r1, r2, rtol=1e-9, atol=1e-12)
        np.testing.assert_array_equal(te1, te2)
        np.testing.assert_array_equal(tr1, tr2)
        ended += int(np.sum(tr1))
        assert (f1 is None) == (f2 is None)
        if f1 is not None:
            np.testing.assert_array_equal(f1[0], f2[0])
            for x, y in zip(f1[1], f2[1], strict=True):
                np.testing.assert_allclose(x, y, rtol=1e-6, atol=1e-6)
    assert ended >= 4  # episodes of every vehicle ended, at different steps
    if mode == AutoresetMode.SAME_STEP:
        assert any(t[5] is not None for t in a)


def test_same_step_final_info_holds_the_last_state():
    venv = SoftJetVectorEnv(num_envs=2, episode_seconds=0.2, autoreset_mode=AutoresetMode.SAME_STEP)
    venv.reset(seed=0)
    a = np.full((2, 1), 0.5, np.float32)
    for _ in range(3):
        venv.step(a)
    obs, r, term, trunc, info = venv.step(a)
    assert trunc.all() and info["_final_obs"].all()
    # The returned observation already starts the next episode (at rest), the final one moves.
    np.testing.assert_array_equal(obs[:, 0], 0.0)
    assert np.all(np.stack(info["final_obs"])[:, 0] > 0)
    assert np.all(info["final_info"]["x_position"] > 0) and np.all(info["x_position"] == 0.0)
    assert np.all(info["final_info"]["time"] == pytest.approx(0.2))


def test_disabled_mode_refuses_to_step_a_finished_vehicle():
    venv = SoftJetVectorEnv(num_envs=2, episode_seconds=0.1, autoreset_mode="Disabled")
    venv.reset(seed=0)
    a = np.zeros((2, 1), np.float32)
    venv.step(a)
    *_, trunc, _ = venv.step(a)
    assert trunc.all()
    with pytest.raises(RuntimeError, match="reset_mask"):
        venv.step(a)
    obs, info = venv.reset(options={"reset_mask": np.array([True, False])})
    assert info["_x_position"].tolist() == [True, False]
    with pytest.raises(RuntimeError, match="vehicle 1"):
        venv.step(a)


def test_rgb_array_frames_one_per_vehicle():
    venv = SoftJetVectorEnv(num_envs=3, render_mode="rgb_array", width=96, height=72)
    venv.reset(seed=0)
    for _ in range(4):
        venv.step(np.array([[1.0], [-1.0], [0.0]], np.float32))
    frames = venv.render()
    assert isinstance(frames, tuple) and len(frames) == 3
    for f in frames:
        assert f.shape == (72, 96, 3) and f.dtype == np.uint8 and f.std() > 5.0
    # Each frame shows its own vehicle: the shell of the full-speed vehicle is contracted, the
    # idle one's is not, so their frames differ.
    assert not np.array_equal(frames[0], frames[1])
    venv.close()


def test_vector_record_video_records_a_batched_rollout(tmp_path):
    pytest.importorskip("moviepy", reason="Gymnasium's RecordVideo writes through moviepy")
    from gymnasium.wrappers.vector import RecordVideo

    venv = gym.make_vec("SoftJet-v0", num_envs=2, vectorization_mode="vector_entry_point",
                        render_mode="rgb_array", width=64, height=48, episode_seconds=0.5)
    rec = RecordVideo(venv, str(tmp_path), episode_trigger=lambda e: e == 0, video_length=8)
    rec.reset(seed=0)
    for _ in range(10):
        rec.step(np.zeros((2, 1), np.float32))
    rec.close()
    videos = list(tmp_path.glob("*.mp4"))
    assert videos and videos[0].stat().st_size > 0


def test_instability_terminates_only_that_vehicle():
    venv = SoftJetVectorEnv(num_envs=3)
    venv.reset(seed=0)
    venv.step(np.zeros((3, 1), np.float32))
    state = venv.simulator.get_state()
    state["qvel"][1, 0] = 1e12  # beyond MuJoCo's bound on speeds: a bad-state warning
    venv.simulator.set_state(state)
    obs, r, term, trunc, info = venv.step(np.zeros((3, 1), np.float32))
    assert term.tolist() == [False, True, False] and not trunc.any()
    assert info["unstable"].tolist() == [False, True, False]
    assert np.isfinite(obs).all() and r[1] == 0.0
    # No silent restart: the unstable vehicle's clock went on.
    assert info["time"][1] == pytest.approx(0.1)
    # Next step: it restarts (next-step auto-reset), the others continue.
    obs, r, term, *_ , info = venv.step(np.zeros((3, 1), np.float32))
    assert not term.any() and info["time"].tolist() == pytest.approx([0.15, 0.0, 0.15])
