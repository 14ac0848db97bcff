"""Training pipeline smoke tests (issue 6): train, checkpoint atomically, reload, resume, evaluate.

They check files and finite results, not a learning outcome. Skipped without stable_baselines3.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("yaml")

import gymnasium as gym  # noqa: E402

import softjet_env  # noqa: E402,F401
from softjet_env.rl import evaluation, training  # noqa: E402
from softjet_env.rl.policies import NormalizedPolicy, load_policy  # noqa: E402

TINY = """\
SoftJet-v0:
  n_timesteps: 512
  policy: 'MlpPolicy'
  n_envs: 4
  normalize: "dict(norm_obs=True, norm_reward=True)"
  n_steps: 64
  batch_size: 64
  n_epochs: 1
  gamma: 0.99
  learning_rate: lin_3e-4
  env_kwargs:
    task: cruise
    episode_seconds: 2.0
    command_change_cost: 0.001
  policy_kwargs: "dict(net_arch=dict(pi=[16], vf=[16]), log_std_init=-0.5)"
"""
SHORT = {"episode_seconds": 2.0}


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("train")
    cfg = root / "ppo_tiny.yaml"
    cfg.write_text(TINY)
    out = root / "run"
    summary = training.train(cfg, out=out, seed=1, checkpoint_freq=256, progress_bar=False, tensorboard=True)
    return cfg, out, summary


def _no_partial_files(folder: Path) -> None:
    leftovers = [p.name for p in folder.iterdir() if p.name.startswith(".") or ".tmp" in p.name]
    assert leftovers == []


def test_config_parsing_rl_zoo_format(tmp_path):
    for f in sorted(Path(__file__).resolve().parents[1].glob("train/configs/*.yaml")):
        hp = training.parse_hyperparams(training.load_config(f))
        assert hp["n_timesteps"] > 0 and hp["n_envs"] >= 1
        env_id = training.config_env_id(f)
        tasks = {"SoftJet-v0": ("cruise", "track", "efficient_cruise"),
                 "SoftJet3D-v0": ("waypoint", "heading")}[env_id]
        assert hp["env_kwargs"]["task"] in tasks
        stem, residual = (f.stem[:-len("_residual")], True) if f.stem.endswith("_residual") else (f.stem, False)
        # <algo>_<task>[_timed][_residual].yaml; "timed": the waypoint task with a time cost
        timed = stem.endswith("_timed")
        stem = stem[:-len("_timed")] if timed else stem
        assert stem.split("_", 1)[1] == hp["env_kwargs"]["task"]
        assert (hp["env_kwargs"].get("waypoint_time_cost", 0.0) > 0.0) == timed
        assert (hp["residual"] is not None) == residual
        assert training.algo_from_config_path(f) in training.ALGOS
    hp = training.parse_hyperparams(training.load_config(_write(tmp_path, TINY)))
    from stable_baselines3.common.utils import LinearSchedule

    lr = hp["algo_kwargs"]["learning_rate"]  # SB3's class (issue 23): a zip names no project module
    assert isinstance(lr, LinearSchedule) and lr(1.0) == pytest.approx(3e-4) and lr(0.25) == pytest.approx(7.5e-5)
    assert hp["policy_kwargs"]["net_arch"] == {"pi": [16], "vf": [16]}
    assert hp["normalize"] and hp["normalize_kwargs"] == {"norm_obs": True, "norm_reward": True}


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "ppo_x.yaml"
    p.write_text(text)
    return p


def test_train_writes_model_checkpoints_and_logs(tiny_run):
    _, out, summary = tiny_run
    assert summary["num_timesteps"] >= 512
    assert (out / "model.zip").is_file() and (out / "model_vecnormalize.pkl").is_file()
    info = json.loads((out / "run_info.json").read_text())
    assert info["status"] == "done" and info["num_timesteps"] == summary["num_timesteps"]
    assert math.isfinite(info["wall_time_s"]) and info["wall_time_s"] > 0
    ckpts = sorted((out / "checkpoints").glob("ppo_*_steps.zip"))
    assert len(ckpts) >= 2
    for c in ckpts:
        assert zipfile.ZipFile(c).testzip() is None
        assert training.vecnormalize_path_for(c) is not None
    _no_partial_files(out / "checkpoints")
    _no_partial_files(out)
    assert any((out / "tb").rglob("events.out.tfevents.*"))


def test_checkpoint_writer_is_atomic(tmp_path, monkeypatch):
    """Every file goes to a temporary name in the same folder and is renamed into place."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from softjet_env.rl.sb3_vec_env import SoftJetVecEnv

    venv = VecNormalize(VecMonitor(SoftJetVecEnv(2, **SHORT)))
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=32, n_epochs=1, seed=0, device="cpu",
                policy_kwargs={"net_arch": [8]})
    model.set_logger(training.logger_without_folder(0))  # no empty SB3-<date> folder in /tmp
    replaced = []
    real_replace = os.replace

    def spy(src, dst):
        src, dst = Path(src), Path(dst)
        assert src.parent == dst.parent, "the temporary file must live in the destination folder"
        assert src.is_file() and src.stat().st_size > 0, "the temporary file is complete before the rename"
        assert not dst.exists() or dst.stat().st_size > 0
        replaced.append((src.name, dst.name))
        real_replace(src, dst)

    monkeypatch.setattr(os, "replace", spy)
    cb = training.make_checkpoint_callback(64, tmp_path / "ck", name_prefix="ppo")
    model.learn(200, callback=cb)
    names = sorted(p.name for p in (tmp_path / "ck").iterdir())
    assert names and all(n.endswith((".zip", ".pkl")) for n in names)
    assert {d for _, d in replaced} == set(names)
    assert all(s.startswith(".") and ".tmp" in s for s, _ in replaced)
    for z in (tmp_path / "ck").glob("*.zip"):
        PPO.load(z, device="cpu")

    # A save that fails half-way leaves neither a partial model nor a temporary file behind.
    def broken_save(path, *a, **k):
        Path(path).write_bytes(b"PK\x03\x04 partial")
        raise OSError("disk full")

    monkeypatch.setattr(model, "save", broken_save)
    with pytest.raises(OSError):
        training.save_model_atomic(model, tmp_path / "ck2" / "model.zip")
    assert list((tmp_path / "ck2").iterdir()) == []


def test_resume_keeps_num_timesteps_and_normalization(tiny_run, tmp_path, monkeypatch):
    cfg, out, summary = tiny_run
    ckpts = sorted((out / "checkpoints").glob("ppo_*_steps.zip"), key=lambda p: int(p.stem.split("_")[1]))
    first = ckpts[0]
    n0 = int(first.stem.split("_")[1])
    before = load_policy(first)
    # Without tensorboard nothing goes to the temporary folder (SB3's default logger made an empty
    # SB3-<date> folder there on every learn).
    system_tmp = tmp_path / "system-tmp"
    system_tmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(system_tmp))
    res = training.train(cfg, resume=first, out=tmp_path / "resumed", n_timesteps=1024,
                         checkpoint_freq=10**9, progress_bar=False, tensorboard=False)
    assert list(system_tmp.iterdir()) == []
    assert res["start_num_timesteps"] == n0
    assert res["num_timesteps"] >= 1024
    after = load_policy(tmp_path / "resumed" / "model.zip")
    assert after.num_timesteps == res["num_timesteps"]
    # The running statistics continued from the checkpoint's, they were not restarted.
    assert isinstance(before, NormalizedPolicy) and isinstance(after, NormalizedPolicy)
    assert after.count > before.count > 1


def test_load_policy_normalizes_like_vecnormalize(tiny_run):
    from stable_baselines3.common.vec_env import VecNormalize

    _, out, _ = tiny_run
    pol = load_policy(out / "model.zip")
    assert isinstance(pol, NormalizedPolicy)
    vn = VecNormalize.load(str(out / "model_vecnormalize.pkl"), _DummyVec())
    obs = np.random.default_rng(0).normal(size=(3, 7)).astype(np.float32)
    np.testing.assert_allclose(pol.normalize(obs), vn.normalize_obs(obs), rtol=1e-6, atol=1e-6)
    a1, _ = pol.predict(obs[0], deterministic=True)
    a2, _ = pol.model.predict(vn.normalize_obs(obs[:1]), deterministic=True)
    np.testing.assert_allclose(a1.reshape(-1), a2.reshape(-1), rtol=1e-6, atol=1e-6)


class _DummyVec:
    """Just enough of a VecEnv for VecNormalize.load."""

    def __init__(self):
        from softjet_env.envs.gym_env import SoftJetEnv

        e = SoftJetEnv(**SHORT)
        self.num_envs = 1
        self.observation_space = e.observation_space
        self.action_space = e.action_space
        self.render_mode = None


def test_evaluate_smoke(tiny_run, tmp_path, monkeypatch):
    from softjet_env.viz.evaluation_plots import write_evaluation

    _, out, _ = tiny_run
    monkeypatch.chdir(tmp_path)
    result = evaluation.evaluate(out / "model.zip", episodes=2, grid=3, two_speed_grid_points=2,
                                 env_kwargs=SHORT)
    assert list(tmp_path.iterdir()) == []  # evaluate is data only: nothing written
    assert result.report["task"] == "cruise"  # from the run's run_info.json, not the observation size
    lines = evaluation.report_lines(result.report)
    assert lines[0].startswith("task cruise, prototype3, 2 episode(s) of 2 s")
    assert "x constant" in lines[-1]
    write_evaluation(result, tmp_path, name="smoke")
    assert (tmp_path / "smoke.json").is_file() and (tmp_path / "smoke.png").is_file()
    _no_partial_files(tmp_path)
    saved = json.loads((tmp_path / "smoke.json").read_text())
    d = saved["policy_result"]["mean_distance_m"]
    assert math.isfinite(d)
    assert math.isfinite(saved["constant"]["best_distance_m"]) and saved["constant"]["best_distance_m"] > 0
    assert saved["two_speed"]["best_distance_m"] >= max(saved["constant"]["distances_m"][0],
                                                        saved["constant"]["distances_m"][-1]) - 1e-12
    assert saved["policy_result"]["ratio_to_best_constant"] == pytest.approx(d / saved["constant"]["best_distance_m"])


def _direct_distance(omega: float, **env_kwargs) -> float:
    env = gym.make("SoftJet-v0", **env_kwargs)
    base = env.unwrapped
    lo, hi = base.crank_speed_range
    a = np.array([2.0 * (omega - lo) / (hi - lo) - 1.0], dtype=np.float32)
    _, info = env.reset(seed=0)
    x0 = info["x_position"]
    done = False
    while not done:
        _, _, term, trunc, info = env.step(a)
        done = term or trunc
    env.close()
    return info["x_position"] - x0


def test_constant_baseline_matches_direct_rollout():
    """The batched constant-speed baseline equals a plain SoftJet-v0 rollout (rel 1e-6)."""
    speeds = np.linspace(0.0, 2.0 * math.pi * 3.2, 5)
    res = evaluation.run_constant(speeds, env_kwargs={"task": "cruise", "episode_seconds": 3.0})
    for k in (1, 2, 4):
        direct = _direct_distance(float(speeds[k]), episode_seconds=3.0)
        assert res["distance"][k] == pytest.approx(direct, rel=1e-6)
    # The same inside the combined batch that `evaluate` runs (constant + two-speed + policy).
    const, two, _ = evaluation.run_all(speeds, [speeds[3]], [speeds[3]],
                                       env_kwargs={"task": "cruise", "episode_seconds": 3.0})
    np.testing.assert_allclose(const["distance"], res["distance"], rtol=1e-12)
    assert two["distance"][0] == pytest.approx(_direct_distance(float(speeds[3]), episode_seconds=3.0), rel=1e-6)


def test_track_metrics_are_finite(tmp_path):
    from softjet_env.viz.evaluation_plots import write_evaluation

    result = evaluation.evaluate(None, task="track", episodes=2, grid=3, two_speed_grid_points=2,
                                 env_kwargs={"episode_seconds": 7.0})
    report = result.report
    assert math.isfinite(report["constant"]["relative_rms_error"])
    assert math.isfinite(report["two_speed"]["relative_rms_error"])
    write_evaluation(result, tmp_path, name="bt", plots=False)
    assert (tmp_path / "bt.json").is_file()


def test_cli_registers_train_and_evaluate():
    from softjet_env.cli import build_parser

    parser = build_parser()
    args = parser.parse_args(["train", "--config", "x.yaml", "--resume", "m.zip", "--seed", "3"])
    assert args.resume == "m.zip" and args.seed == 3
    args = parser.parse_args(["evaluate", "--policy", "p.zip", "--episodes", "2", "--json", "--video", "v.gif"])
    assert args.episodes == 2 and args.json and args.video == "v.gif"


# -- issue 9: the command line's training and evaluation cases -----------------------------------------
ROOT = Path(__file__).resolve().parents[1]


def test_shipped_policy_by_name_from_anywhere_writes_nothing_and_matches_its_published_distance(
        tmp_path, monkeypatch, capsys):
    from softjet_env.cli import main

    monkeypatch.chdir(tmp_path)
    tracked = ROOT / "eval" / "results" / "ppo_cruise.json"
    before = tracked.read_bytes()
    assert main(["evaluate", "--policy", "ppo_cruise", "--episodes", "1", "--grid", "2",
                 "--two-speed-grid", "2", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert list(tmp_path.iterdir()) == []  # nothing in the current folder
    assert tracked.read_bytes() == before  # nor in the repository's eval/results
    assert report["task"] == "cruise"  # from the policy's run information
    published = json.loads(before)["policy_result"]["distances_m"][0]  # episode seed 0, 25 s
    # The network runs in float32, whose sums depend on the batch shape at the 1e-7 level.
    assert report["policy_result"]["distances_m"][0] == pytest.approx(published, rel=1e-6)


def test_evaluate_out_writes_json_and_png_there_only(tmp_path, monkeypatch, capsys):
    from softjet_env.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(["evaluate", "--policy", "ppo_track", "--episodes", "1", "--grid", "2",
                 "--two-speed-grid", "2", "--out", "res"]) == 0
    out = capsys.readouterr().out
    assert "task track" in out and "wrote res/ppo_track.json" in out
    assert sorted(p.name for p in (tmp_path / "res").iterdir()) == ["ppo_track.json", "ppo_track.png"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]
    saved = json.loads((tmp_path / "res" / "ppo_track.json").read_text())
    assert saved["task"] == "track" and math.isfinite(saved["policy_result"]["relative_rms_error"])


def test_evaluate_refuses_a_task_the_policy_was_not_trained_on(capsys):
    from softjet_env.cli import main

    assert main(["evaluate", "--policy", "ppo_cruise", "--task", "track", "--episodes", "1"]) == 2
    assert "trained on task 'cruise', not 'track'" in capsys.readouterr().err


def test_shipped_config_by_name_from_anywhere(tmp_path, monkeypatch, capsys):
    from softjet_env.cli import main

    monkeypatch.chdir(tmp_path)
    hp = training.load_config("ppo_cruise")
    assert hp == training.load_config(ROOT / "train" / "configs" / "ppo_cruise.yaml")
    # The name resolves (the error is about the misspelt env keyword, not the config), and the
    # mistake is caught before any run folder is made.
    assert main(["train", "--config", "ppo_cruise", "--env-kwargs", "domain_randomisation=true",
                 "--out", "run"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("softjet train: error: domain_randomisation: unknown option; did you mean 'domain_randomization'?")
    assert "domain_randomization" in err  # the valid ones are listed
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (None, "config: no config file at"),
        ("SoftJet-v0:\n  n_timesteps: 512\n  n_steps: [64\n", "line 4: invalid YAML"),
        ("SoftJet-v0:\n  n_timesteps: 512\n  n_stepz: 64\n",
         "unknown hyper-parameter 'n_stepz' for PPO; valid: "),
    ],
)
def test_train_config_mistakes_are_one_line_errors(tmp_path, monkeypatch, capsys, text, expected):
    from softjet_env.cli import main

    monkeypatch.chdir(tmp_path)
    cfg = tmp_path / "ppo_bad.yaml"
    if text is not None:
        cfg.write_text(text)
    assert main(["train", "--config", str(cfg), "--no-progress-bar"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and expected in err, err
    if text is not None:
        assert str(cfg) in err
    if "hyper-parameter" in expected:
        assert "n_steps" in err and "batch_size" in err and "gae_lambda" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ([] if text is None else ["ppo_bad.yaml"])


def test_n_timesteps_is_rounded_to_whole_rollouts_and_the_bar_and_run_info_agree(tmp_path, monkeypatch):
    from stable_baselines3.common.callbacks import ProgressBarCallback

    bar_totals = []
    start = ProgressBarCallback._on_training_start

    def spy(self):
        bar_totals.append(self.locals["total_timesteps"] - self.model.num_timesteps)
        return start(self)

    monkeypatch.setattr(ProgressBarCallback, "_on_training_start", spy)
    cfg = _write(tmp_path, TINY)
    messages = []
    # TINY: PPO, n_steps 64 x n_envs 4 = 256 steps per rollout; 300 -> 2 rollouts = 512.
    summary = training.train(cfg, out=tmp_path / "run", n_timesteps=300, seed=0, tensorboard=False,
                             checkpoint_freq=10**9, progress_bar=True, log=messages.append)
    info = json.loads((tmp_path / "run" / "run_info.json").read_text())
    assert summary["num_timesteps"] == info["num_timesteps"] == info["n_timesteps"] == 512
    assert info["n_timesteps_requested"] == 300 and info["rollout_steps"] == 256
    assert bar_totals == [512]
    assert len(messages) == 1 and "512" in messages[0] and "300" in messages[0] and "256" in messages[0]


def test_resume_with_nothing_left_to_train_is_a_clear_error(tiny_run, tmp_path, capsys):
    from softjet_env.cli import main

    cfg, out, summary = tiny_run
    done = summary["num_timesteps"]
    for n in (done, done - 1):
        assert main(["train", "--config", str(cfg), "--resume", str(out / "model.zip"), "-n", str(n),
                     "--out", str(tmp_path / "r"), "--no-progress-bar"]) == 2
        err = capsys.readouterr().err
        assert f"has already trained {done} steps" in err and f"-n {n}" in err
    assert not (tmp_path / "r").exists()


def test_run_info_records_the_env_kwargs_that_were_applied(tiny_run):
    _, out, _ = tiny_run
    info = json.loads((out / "run_info.json").read_text())
    env = gym.make("SoftJet-v0", **info["env_kwargs"])  # every recorded keyword is a real option
    assert env.unwrapped.episode_seconds == info["env_kwargs"]["episode_seconds"] == 2.0
    env.close()


# -- issue 16: every task's shipped config trains, saves, exports and evaluates (CI smoke) ------------
NEW_CONFIGS = [("ppo_efficient_cruise", "SoftJet-v0"), ("sac_efficient_cruise", "SoftJet-v0"),
               ("sac_track", "SoftJet-v0"), ("ppo_waypoint", "SoftJet3D-v0"), ("sac_waypoint", "SoftJet3D-v0"),
               ("ppo_heading", "SoftJet3D-v0"), ("sac_heading", "SoftJet3D-v0")]


@pytest.mark.parametrize("name, env_id", NEW_CONFIGS)
def test_each_task_config_trains_saves_exports_and_evaluates(name, env_id, tmp_path):
    from softjet_env.rl.export import export_policy
    from softjet_env.rl.numpy_policy import NumpyPolicy
    from softjet_env.rl.returns import episode_returns

    assert training.config_env_id(name) == env_id
    task = training.load_config(name)["env_kwargs"]["task"]
    short = {"episode_seconds": 0.5}
    # The learning curve evaluates once on 2 episodes (tests/test_curves.py tests the curve): by
    # default, a twentieth of the run apart on 8 episodes, it was most of the time (SAC: every 5 steps).
    summary = training.train(name, out=tmp_path / "run", seed=0, n_timesteps=100, n_envs=2, env_kwargs=short,
                             checkpoint_freq=10**6, progress_bar=False, tensorboard=False,
                             eval_freq=100, eval_episodes=2)
    assert len(json.loads((tmp_path / "run" / "curve.json").read_text())["entries"]) >= 1
    info = json.loads((tmp_path / "run" / "run_info.json").read_text())
    assert info["env_id"] == env_id and info["status"] == "done" and info["env_kwargs"]["task"] == task
    assert summary["num_timesteps"] >= 100
    written = export_policy(tmp_path / "run" / "model.zip", tmp_path / "run" / "model", onnx=False, n_check=200)
    pol = load_policy(tmp_path / "run" / "model.zip")
    npol = load_policy(written["npz"])
    assert isinstance(npol, NumpyPolicy) and npol.n_actions == (3 if env_id == "SoftJet3D-v0" else 1)
    kw = {"task": task, **short}
    r_sb3 = episode_returns(pol, 2, env_id=env_id, env_kwargs=kw, seed=4)
    r_np = episode_returns(npol, 2, env_id=env_id, env_kwargs=kw, seed=4)
    assert np.all(np.isfinite(r_sb3["return"]))
    np.testing.assert_allclose(r_np["return"], r_sb3["return"], rtol=1e-6, atol=1e-6)


def test_config_with_two_environments_is_refused(tmp_path):
    from softjet_env.errors import ParameterError

    f = _write(tmp_path, TINY + TINY.replace("SoftJet-v0", "SoftJet3D-v0"))
    with pytest.raises(ParameterError, match="exactly one top-level key"):
        training.config_env_id(f)
    with pytest.raises(ParameterError, match="waypoint_count"):
        training.check_env_kwargs({"waypoint_count": 0}, "SoftJet3D-v0")


def test_episode_returns_match_single_environments_when_episodes_end_early():
    # waypoint courses of one goal 0.3 m ahead: vehicles finish at different steps (terminated),
    # each return must be its own single SoftJet3D-v0 episode's sum of rewards up to its end
    from softjet_env.rl.heading_controller import HeadingController
    from softjet_env.rl.returns import episode_returns

    kw = {"task": "waypoint", "waypoint_count": 1, "waypoint_distance_range": (0.25, 0.35), "episode_seconds": 8.0}
    env = gym.make("SoftJet3D-v0", **kw)
    hc = HeadingController.for_env(env)
    seeds = [3, 4, 5]
    got = episode_returns(hc, 3, env_id="SoftJet3D-v0", env_kwargs=kw, seeds=seeds)
    for i, s in enumerate(seeds):
        obs, _ = env.reset(seed=s)
        total, steps, done = 0.0, 0, False
        while not done:
            obs, r, term, trunc, _ = env.step(hc(obs))
            total += r
            steps += 1
            done = term or trunc
        assert got["steps"][i] == steps
        assert got["return"][i] == pytest.approx(total, rel=1e-6, abs=1e-6)
    env.close()
    assert got["steps"].min() < 160  # at least one course finished before the time limit


# -- issue 23: a run's zips load with plain SB3 and carry their normalization ----------------------

def test_new_run_zips_pickle_no_project_object_and_carry_their_statistics(tiny_run):
    import base64
    import pickle

    from softjet_env.rl.policies import RUN_INFO_MEMBER, VECNORMALIZE_MEMBER

    _, out, _ = tiny_run
    zips = [out / "model.zip", *sorted((out / "checkpoints").glob("*.zip"))]
    assert len(zips) >= 3
    for z in zips:
        with zipfile.ZipFile(z) as zf:
            data = json.loads(zf.read("data"))
            stats = json.loads(zf.read(VECNORMALIZE_MEMBER))
            info = json.loads(zf.read(RUN_INFO_MEMBER))
        assert info["env_kwargs"] == {"task": "cruise", "episode_seconds": 2.0, "command_change_cost": 0.001}
        assert info["env_id"] == "SoftJet-v0" and info["hyperparams"]["normalize"].startswith("dict(norm_obs=True")
        pickled = [base64.b64decode(v[":serialized:"]) for v in data.values()
                   if isinstance(v, dict) and ":serialized:" in v]
        assert pickled and not [p for p in pickled if b"softjet_env" in p], z
        with open(training.vecnormalize_path_for(z), "rb") as f:
            vn = pickle.load(f)
        assert stats["obs_mean"] == vn.obs_rms.mean.tolist() and stats["obs_var"] == vn.obs_rms.var.tolist()
        assert stats["obs_count"] == vn.obs_rms.count and stats["clip_obs"] == vn.clip_obs == 10.0


def _pickles_naming_the_project(z: Path) -> list[str]:
    import base64

    with zipfile.ZipFile(z) as zf:
        data = json.loads(zf.read("data"))
    return [k for k, v in data.items() if isinstance(v, dict) and ":serialized:" in v
            and b"softjet_env" in base64.b64decode(v[":serialized:"])]


def test_resume_from_a_zip_whose_schedule_names_a_moved_module(tiny_run, tmp_path):
    """A checkpoint from before issue 23 pickled softjet_env.training.LinearSchedule (a module that no
    longer exists): --resume replaces the schedules by the config's SB3 ones and saves none of it."""
    import base64
    import shutil
    import sys
    import types

    import cloudpickle
    from stable_baselines3 import PPO

    cfg, out, _ = tiny_run
    ckpt = sorted((out / "checkpoints").glob("ppo_*_steps.zip"), key=lambda p: int(p.stem.split("_")[1]))[0]
    run = tmp_path / "old"
    (run / "checkpoints").mkdir(parents=True)
    old = run / "checkpoints" / ckpt.name
    for f in ckpt.parent.glob(ckpt.stem + "*"):
        shutil.copy(f, run / "checkpoints" / f.name)
    shutil.copy(out / "run_info.json", run / "run_info.json")

    fake = types.ModuleType("softjet_env.training")

    class LinearSchedule:  # the former project class, under its former module path
        def __init__(self, v):
            self.initial_value = v

        def __call__(self, p):
            return p * self.initial_value

    LinearSchedule.__module__, LinearSchedule.__qualname__ = fake.__name__, "LinearSchedule"  # by reference
    fake.LinearSchedule = LinearSchedule
    sys.modules[fake.__name__] = fake
    try:
        blob = base64.b64encode(cloudpickle.dumps(LinearSchedule(3e-4))).decode()
    finally:
        del sys.modules[fake.__name__]
    with zipfile.ZipFile(ckpt) as zin, zipfile.ZipFile(old, "w") as zout:
        for info in zin.infolist():
            body = zin.read(info.filename)
            if info.filename == "data":
                data = json.loads(body)
                data["learning_rate"] = {":type:": "<class 'softjet_env.training.LinearSchedule'>", ":serialized:": blob}
                data["lr_schedule"] = data["learning_rate"]
                body = json.dumps(data).encode()
            zout.writestr(info, body)
    assert _pickles_naming_the_project(old) == ["learning_rate", "lr_schedule"]
    with pytest.raises(ModuleNotFoundError, match="softjet_env.training"):  # what plain SB3 meets
        PPO.load(str(old))
    res = training.train(cfg, resume=old, n_timesteps=1024, checkpoint_freq=10**9, progress_bar=False,
                         tensorboard=False, eval_freq=0)
    assert res["num_timesteps"] >= 1024 and res["start_num_timesteps"] == int(ckpt.stem.split("_")[1])
    assert _pickles_naming_the_project(run / "model.zip") == []
