"""Every tool for every environment (issue 25, item 4): ``softjet train``, ``export``, ``curves``,
``evaluate``, ``record`` and ``optimize`` run on SoftJet-v0 and SoftJet3D-v0, each tiny (runs of
32 steps, episodes of 0.5 s), and each checked against an independent path: the evaluation's and
the optimization's returns against a single (non-vector) environment stepped here, the export
against the loaded policy, the aggregated curve against the run's own curve file, the video's
frames against its timing and, on SoftJet3D-v0, its goal marker. The full-size runs of the same
commands are docs/TRAINING.md's and eval/controllers_table.py's.
"""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

import softjet_env  # noqa: F401  (registers the ids)
from softjet_env.cli import main
from softjet_env.rl.policies import load_policy, policy_env_id, policy_env_kwargs

pytest.importorskip("stable_baselines3")
pytest.importorskip("cma")

ENVS = {"SoftJet-v0": "cruise", "SoftJet3D-v0": "heading"}
SECONDS = 0.5  # each episode: 10 control steps

CONFIG = """{env}:
  n_timesteps: 32
  policy: 'MlpPolicy'
  n_envs: 2
  normalize: "dict(norm_obs=True, norm_reward=False)"
  n_steps: 16
  batch_size: 16
  n_epochs: 1
  policy_kwargs: "dict(net_arch=[8])"
  eval_freq: 16
  eval_episodes: 1
  env_kwargs:
    task: {task}
    episode_seconds: {seconds}
"""


def single_env_return(policy, env_id: str, seed: int, **kwargs) -> float:
    """One episode of ``policy`` on the single Gymnasium env (not the vector env the tools use)."""
    env = gym.make(env_id, **kwargs)
    obs, _ = env.reset(seed=seed)
    total, done = 0.0, False
    while not done:
        obs, reward, term, trunc, _ = env.step(policy.predict(obs, deterministic=True)[0])
        total += reward
        done = term or trunc
    env.close()
    return total


@pytest.fixture(scope="module", params=list(ENVS))
def run(request, tmp_path_factory):
    """``softjet train`` of a tiny PPO config on each environment: (env id, run folder). The config
    is written for SoftJet-v0's cruise; ``--env`` and ``--task`` train its hyper-parameters on the
    other environment and task."""
    env_id = request.param
    d = tmp_path_factory.mktemp(env_id)
    cfg = d / "ppo_tiny.yaml"
    cfg.write_text(CONFIG.format(env="SoftJet-v0", task="cruise", seconds=SECONDS))
    out = d / "run"
    assert main(["train", "--config", str(cfg), "--env", env_id, "--task", ENVS[env_id], "--out", str(out),
                 "--seed", "0", "--no-progress-bar", "--no-tensorboard"]) == 0
    return env_id, out


def test_train_export_and_curves(run, tmp_path, capsys):
    env_id, out = run
    info = json.loads((out / "run_info.json").read_text())
    assert info["env_id"] == env_id and info["env_kwargs"]["task"] == ENVS[env_id]
    capsys.readouterr()
    # export: numpy and ONNX, the numpy policy acting as the loaded SB3 policy on observations of its env
    assert main(["export", "--policy", str(out / "model.zip"), "--out", f"{tmp_path}/", "--check", "20"]) == 0
    written = json.loads(capsys.readouterr().out)
    assert set(written) == {"npz", "onnx"}
    pol, npol = load_policy(out / "model.zip"), load_policy(written["npz"])
    env = gym.make(env_id, task=ENVS[env_id])
    obs = np.stack([env.observation_space.sample() * 0.1 + env.reset(seed=s)[0] for s in range(8)])
    np.testing.assert_allclose(npol.predict(obs)[0], pol.predict(obs, deterministic=True)[0], atol=1e-5)
    assert npol.predict(obs)[0].shape == (8, env.action_space.shape[0])
    # the .npz alone (no run information beside it) knows its environment and task
    assert policy_env_id(written["npz"]) == env_id and policy_env_kwargs(written["npz"])["task"] == ENVS[env_id]
    # curves: one run aggregates to that run's own curve
    curve = json.loads((out / "curve.json").read_text())["entries"]
    assert main(["curves", str(out), "--out", str(tmp_path), "--no-plots"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["n_runs"] == 1 and summary["timesteps"] == [curve[0]["timesteps"], curve[-1]["timesteps"]]
    assert summary["final"]["mean"] == pytest.approx(curve[-1]["return_mean"], rel=1e-12)


def test_evaluate_the_trained_policy(run, capsys):
    env_id, out = run
    kw = {"episode_seconds": SECONDS}
    argv = ["evaluate", "--policy", str(out / "model.zip"), "--episodes", "2", "--grid", "2", "--seed", "3",
            "--env-kwargs", f"episode_seconds={SECONDS}", "--json", "--no-progress"]
    if env_id == "SoftJet-v0":
        argv += ["--two-speed-grid", "2"]
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["env_id"] == env_id and report["task"] == ENVS[env_id]
    pol = load_policy(out / "model.zip")
    expected = [single_env_return(pol, env_id, 3 + e, task=ENVS[env_id], **kw) for e in range(2)]
    np.testing.assert_allclose(report["policy_result"]["episode_return"], expected, rtol=1e-6, atol=1e-6)
    assert len(report["constant_grid"]["speeds_rad_s"]) == 2


def test_record_the_trained_policy(run, tmp_path, capsys, headless_gl):
    import imageio.v2 as imageio

    env_id, out = run
    gif = tmp_path / "v.gif"
    assert main(["record", "--policy", str(out / "model.zip"), "--seconds", "0.3", "--width", "32", "--height",
                 "32", "--fps", "20", "--out", str(gif)]) == 0
    frames = imageio.mimread(gif)
    assert len(frames) == 1 + 6 and frames[0].shape[:2] == (32, 32)  # the reset's frame, then one per 0.05 s


def test_record_softjet3d_without_a_policy_draws_the_goal(tmp_path, headless_gl):
    """The heading controller swims the waypoint task; the current goal is drawn green (vehicle_markers)."""
    import imageio.v2 as imageio

    gif = tmp_path / "w.gif"
    assert main(["record", "--env", "SoftJet3D-v0", "--seconds", "0.1", "--width", "128", "--height", "96",
                 "--out", str(gif)]) == 0
    f = np.asarray(imageio.mimread(gif)[-1], dtype=int)[..., :3]
    green = (f[..., 1] > 150) & (f[..., 0] < 120) & (f[..., 2] < 120)
    assert green.sum() >= 4


@pytest.mark.parametrize("env_id", list(ENVS))
def test_optimize_then_evaluate_the_law(env_id, tmp_path, capsys):
    task = ENVS[env_id]
    assert main(["optimize", "--env", env_id, "--task", task, "--popsize", "2", "--iterations", "1",
                 "--constant-grid", "2", "--bins", "2", "--seed", "1", "--env-kwargs", f"episode_seconds={SECONDS}",
                 "--out", str(tmp_path), "--no-plots", "--no-progress-bar"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["env_id"] == env_id and summary["best_return"] >= summary["best_constant_return"]
    law_file = tmp_path / f"optimized_crank_angle_{task}.json"
    law = load_policy(law_file)
    # the law's return on vehicle seed 1, stepped here on the single env, is the search's best
    got = single_env_return(law, env_id, 1, task=task, episode_seconds=SECONDS)
    assert got == pytest.approx(summary["best_return"], rel=1e-6, abs=1e-6)
    argv = ["evaluate", "--policy", str(law_file), "--episodes", "1", "--grid", "2", "--seed", "1", "--json",
            "--no-progress", "--env-kwargs", f"episode_seconds={SECONDS}"] + (
        ["--two-speed-grid", "2"] if env_id == "SoftJet-v0" else [])
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["env_id"] == env_id
    assert report["policy_result"]["episode_return"][0] == pytest.approx(got, rel=1e-6, abs=1e-6)


def test_record_a_shipped_policy_in_its_own_task(tmp_path, headless_gl):
    """ppo_track observes its target speed (8 entries, cruise 7): record builds its env from the
    policy's run information (it used to build the default task and fail on the observation's size)."""
    import imageio.v2 as imageio

    gif = tmp_path / "t.gif"
    assert main(["record", "--policy", "ppo_track", "--seconds", "0.1", "--width", "32", "--height", "32",
                 "--out", str(gif)]) == 0
    assert len(imageio.mimread(gif)) == 1 + 2
