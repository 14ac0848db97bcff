"""Training curves (issue 16): the validation callback of ``softjet train`` and ``softjet curves``.

The callback's numbers are checked against an independent deterministic evaluation of the saved
models (``softjet_env.rl.returns.episode_returns``: Gymnasium's vector entry point and
``load_policy``'s own normalization, not the callback's SB3 VecEnv stack); the aggregation against a
hand computation. Skipped without stable_baselines3.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("yaml")

import softjet_env  # noqa: E402,F401
from softjet_env.errors import ParameterError  # noqa: E402
from softjet_env.rl import curves, training  # noqa: E402
from softjet_env.rl.policies import NormalizedPolicy, load_policy  # noqa: E402
from softjet_env.rl.returns import episode_returns  # noqa: E402

# Domain randomization on, so that the two validation vehicles differ and the seeds matter.
TINY = """\
SoftJet-v0:
  n_timesteps: 512
  policy: 'MlpPolicy'
  n_envs: 4
  normalize: "dict(norm_obs=True, norm_reward=True)"
  n_steps: 64
  batch_size: 64
  n_epochs: 2
  gamma: 0.99
  learning_rate: 3e-3
  env_kwargs:
    task: cruise
    episode_seconds: 2.0
    domain_randomization: true
  policy_kwargs: "dict(net_arch=dict(pi=[16], vf=[16]), log_std_init=-0.5)"
"""
SEEDS = [curves.VALIDATION_SEED, curves.VALIDATION_SEED + 1]


def _train(root: Path, name: str, text: str, **kw):
    cfg = root / f"ppo_{name}.yaml"
    cfg.write_text(text)
    return training.train(cfg, out=root / name, seed=1, checkpoint_freq=10**6, progress_bar=False,
                          tensorboard=False, **kw)


@pytest.fixture(scope="module")
def curve_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("curves")
    summary = _train(root, "run", TINY, eval_freq=100, eval_episodes=2)
    return root / "run", summary


def _entries(run: Path):
    return json.loads((run / curves.CURVE_FILE).read_text())["entries"]


def test_curve_has_an_entry_per_collection_past_each_eval_freq_and_one_at_the_end(curve_run):
    run, summary = curve_run
    data = json.loads((run / curves.CURVE_FILE).read_text())
    e = data["entries"]
    # collections of 64 x 4 = 256 steps: evaluations at the start of the collections at 0 and 256
    # (the first at or past 100 and 200), and after the last update at 512
    assert [x["timesteps"] for x in e] == [0, 256, 512] and summary["num_timesteps"] == 512
    assert data["validation_seeds"] == SEEDS and data["eval_episodes"] == 2 and data["deterministic"]
    for x in e:
        r = np.array(x["returns"])
        assert r.shape == (2,) and r[0] != r[1]  # two different randomized vehicles
        assert x["return_mean"] == pytest.approx(r.mean(), rel=1e-12)
        assert x["return_std"] == pytest.approx(r.std(), rel=1e-12)
        assert (x["return_min"], x["return_max"]) == (r.min(), r.max())
        assert x["episode_steps"] == [40, 40]  # 2 s of 0.05 s control steps
        assert x["eval_wall_time_s"] > 0
    walls = [x["wall_time_s"] for x in e]
    assert walls == sorted(walls) and walls[-1] <= json.loads((run / "run_info.json").read_text())["wall_time_s"]
    assert data["eval_wall_time_total_s"] == pytest.approx(sum(x["eval_wall_time_s"] for x in e))
    assert summary["curve"] == str(run / "curve.json") and summary["eval_freq"] == 100
    assert not [p.name for p in run.iterdir() if p.name.startswith(".") or ".tmp" in p.name]


def test_last_entry_equals_an_independent_evaluation_of_the_final_model(curve_run):
    run, summary = curve_run
    got = episode_returns(load_policy(run / "model.zip"), 2, env_kwargs=summary["env_kwargs"], seeds=SEEDS)
    # the float32 rewards of SB3's VecEnv against the float64 ones of the Gymnasium vector env
    np.testing.assert_allclose(_entries(run)[-1]["returns"], got["return"], rtol=1e-6)
    other = episode_returns(load_policy(run / "model.zip"), 2, env_kwargs=summary["env_kwargs"], seeds=[0, 1])
    assert np.abs(other["return"] - got["return"]).min() > 1e-3  # the seeds are what selects the vehicles


def test_best_model_is_the_argmax_and_reproduces_its_entry(curve_run):
    run, summary = curve_run
    e = _entries(run)
    means = [x["return_mean"] for x in e]
    best = json.loads((run / curves.CURVE_FILE).read_text())["best"]
    i = int(np.argmax(means))
    assert best["timesteps"] == e[i]["timesteps"] and best["return_mean"] == means[i]
    pol = load_policy(run / curves.BEST_MODEL)
    # the statistics travel inside the zip (issue 23); the pickle beside it holds the same
    assert isinstance(pol, NormalizedPolicy) and pol.vecnormalize_path == run / curves.BEST_MODEL
    assert (run / curves.BEST_VECNORMALIZE).is_file()
    assert pol.num_timesteps == e[i]["timesteps"]
    info = json.loads((run / curves.BEST_RUN_INFO).read_text())
    assert info["env_kwargs"] == summary["env_kwargs"] and info["num_timesteps"] == e[i]["timesteps"]
    got = episode_returns(pol, 2, env_kwargs=summary["env_kwargs"], seeds=SEEDS)
    np.testing.assert_allclose(e[i]["returns"], got["return"], rtol=1e-6)


def test_evaluation_does_not_change_training(curve_run, tmp_path):
    # the same run with the curve turned off by the config key: the same policy and the same
    # normalization statistics (the evaluations neither update obs_rms nor draw random numbers)
    import pickle

    import torch

    run, _ = curve_run
    _train(tmp_path, "off", TINY.replace("  n_epochs: 2\n", "  n_epochs: 2\n  eval_freq: 0\n"))
    off = tmp_path / "off"
    assert not (off / curves.CURVE_FILE).exists() and not (off / curves.BEST_MODEL).exists()
    a, b = (load_policy(d / "model.zip").model.policy.state_dict() for d in (run, off))
    for k in a:
        assert torch.equal(a[k], b[k]), k
    with open(run / "model_vecnormalize.pkl", "rb") as f1, open(off / "model_vecnormalize.pkl", "rb") as f2:
        v1, v2 = pickle.load(f1), pickle.load(f2)
    np.testing.assert_array_equal(v1.obs_rms.mean, v2.obs_rms.mean)
    np.testing.assert_array_equal(v1.obs_rms.var, v2.obs_rms.var)


def test_resume_keeps_the_earlier_entries_and_continues(curve_run, tmp_path):
    import shutil

    run, _ = curve_run
    copy = tmp_path / "resumed"
    shutil.copytree(run, copy)
    before = _entries(run)
    training.train(resume=copy / "model.zip", n_timesteps=768, progress_bar=False, tensorboard=False,
                   checkpoint_freq=10**6)
    after = _entries(copy)
    assert [x["timesteps"] for x in after] == [0, 256, 512, 768]
    assert after[:2] == before[:2]  # kept as they were
    # 512 is evaluated again: the resumed run's reset has already updated the normalization statistics
    summary = json.loads((copy / "run_info.json").read_text())
    got = episode_returns(load_policy(copy / "model.zip"), 2, env_kwargs=summary["env_kwargs"], seeds=SEEDS)
    np.testing.assert_allclose(after[-1]["returns"], got["return"], rtol=1e-6)
    assert after[3]["wall_time_s"] > before[-1]["wall_time_s"]


TINY3D_SAC = """\
SoftJet3D-v0:
  n_timesteps: 60
  policy: 'MlpPolicy'
  n_envs: 2
  normalize: "dict(norm_obs=True, norm_reward=False)"
  learning_rate: !!float 1e-3
  buffer_size: 1000
  batch_size: 16
  learning_starts: 10
  train_freq: 1
  gradient_steps: 1
  env_kwargs:
    task: waypoint
    episode_seconds: 0.5
  policy_kwargs: "dict(net_arch=[16])"
"""


def test_curve_on_softjet3d_with_sac(tmp_path):
    cfg = tmp_path / "sac_tiny3d.yaml"
    cfg.write_text(TINY3D_SAC)
    summary = training.train(cfg, out=tmp_path / "run", seed=2, checkpoint_freq=10**6, progress_bar=False,
                             tensorboard=False, eval_freq=20, eval_episodes=2)
    run = tmp_path / "run"
    e = _entries(run)
    # SAC collects 1 step of each of the 2 vehicles: evaluations at 0, 20, 40 and at the end (60)
    assert [x["timesteps"] for x in e] == [0, 20, 40, 60]
    kw = summary["env_kwargs"]
    got = episode_returns(load_policy(run / "model.zip"), 2, env_id="SoftJet3D-v0", env_kwargs=kw, seeds=SEEDS)
    np.testing.assert_allclose(e[-1]["returns"], got["return"], rtol=1e-6, atol=1e-9)
    i = int(np.argmax([x["return_mean"] for x in e]))
    got = episode_returns(load_policy(run / curves.BEST_MODEL), 2, env_id="SoftJet3D-v0", env_kwargs=kw, seeds=SEEDS)
    np.testing.assert_allclose(e[i]["returns"], got["return"], rtol=1e-6, atol=1e-9)


def test_eval_settings_defaults_and_errors():
    # a twentieth of the run, at least one collection
    assert curves.resolve_eval_settings(None, None, {}, 2_007_040, 8192) == (100_352, 8)
    assert curves.resolve_eval_settings(None, None, {}, 10_000, 8192) == (8192, 8)
    assert curves.resolve_eval_settings(None, None, {"eval_freq": 5000, "eval_episodes": 3}, 10**6, 10) == (5000, 3)
    assert curves.resolve_eval_settings(0, 4, {"eval_freq": 5000}, 10**6, 10) == (0, 4)  # arguments win
    with pytest.raises(ParameterError, match=r"eval_episodes: must be an integer >= 1, got 0"):
        curves.resolve_eval_settings(None, 0, {}, 100, 10)
    with pytest.raises(ParameterError, match=r"config eval_freq: must be an integer >= 0, got -5"):
        curves.resolve_eval_settings(None, None, {"eval_freq": -5}, 100, 10)
    with pytest.raises(ParameterError, match=r"config eval_freq: .* got 'often'"):
        curves.resolve_eval_settings(None, None, {"eval_freq": "often"}, 100, 10)


# -- aggregation -------------------------------------------------------------------------------------------

def _write_curve(folder: Path, t, y, seed):
    folder.mkdir(parents=True)
    entries = [{"timesteps": a, "return_mean": b} for a, b in zip(t, y, strict=True)]
    (folder / "curve.json").write_text(json.dumps({"seed": seed, "entries": entries}))
    return folder


@pytest.fixture
def two_curves(tmp_path):
    a = _write_curve(tmp_path / "runs" / "a", [0, 100, 200], [0.0, 10.0, 20.0], 0)
    b = _write_curve(tmp_path / "runs" / "b", [50, 150, 250], [5.0, 5.0, 35.0], 1)
    return a, b


# By hand: common range 50-200, union of timesteps there 50, 100, 150, 200;
# a interpolated 5, 10, 15, 20; b 5, 5, 5, 20 (200 lies halfway from 5 at 150 to 35 at 250).
HAND = {"timesteps": [50, 100, 150, 200], "mean": [5, 7.5, 10, 20], "std": [0, 2.5, 5, 0],
        "min": [5, 5, 5, 20], "max": [5, 10, 15, 20]}


def test_aggregation_equals_a_hand_computation(two_curves):
    agg = curves.aggregate_curves(two_curves)
    for k, v in HAND.items():
        np.testing.assert_allclose(agg[k], v, rtol=0, atol=1e-12, err_msg=k)
    assert agg["final"] == {"mean": 27.5, "std": 7.5, "min": 20.0, "max": 35.0}
    assert agg["best"] == agg["final"]  # both curves peak at their last point
    assert [r["best_timesteps"] for r in agg["runs"]] == [200, 250]
    one = curves.aggregate_curves(two_curves[:1])  # one run: itself, no spread
    np.testing.assert_array_equal(one["mean"], [0, 10, 20])
    np.testing.assert_array_equal(one["std"], [0, 0, 0])


def test_cli_curves_writes_only_under_out(two_curves, tmp_path, monkeypatch, capsys):
    from softjet_env.cli import main

    monkeypatch.chdir(tmp_path)
    a, b = two_curves
    assert main(["curves", str(a), str(b), "--baseline", "constant=10", "optimized law=40"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["final"]["mean"] == 27.5 and summary["baselines"] == {"constant": 10.0, "optimized law": 40.0}
    assert summary["final_mean_over_baseline"] == {"constant": 2.75, "optimized law": 0.6875}
    # A repeated --baseline adds to the earlier ones instead of replacing them.
    assert main(["curves", str(a), str(b), "--baseline", "constant=10", "--baseline", "optimized law=40"]) == 0
    assert json.loads(capsys.readouterr().out)["baselines"] == {"constant": 10.0, "optimized law": 40.0}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["runs"]  # nothing written without --out
    assert main(["curves", str(a), str(b / "curve.json"), "--out", "res", "--name", "ppo_x",
                 "--baseline", "constant=10"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert sorted(p.name for p in (tmp_path / "res").iterdir()) == ["ppo_x.json", "ppo_x.png"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res", "runs"]
    assert out["written"] == ["res/ppo_x.json", "res/ppo_x.png"]
    data = json.loads((tmp_path / "res" / "ppo_x.json").read_text())
    for k, v in HAND.items():
        np.testing.assert_allclose(data[k], v, atol=1e-12, err_msg=k)
    assert data["per_run"] == [[5, 10, 15, 20], [5, 5, 5, 20]] and data["baselines"] == {"constant": 10.0}
    assert (tmp_path / "res" / "ppo_x.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("content, expected", [
    (None, "has no curve.json"),
    ("{not json", "is not a readable curve file"),
    ('{"entries": []}', "has no evaluations"),
    ('[1, 2]', "has no evaluations"),
    ('{"entries": [{"timesteps": 0}]}', r"entries\[0\]\.return_mean must be a finite number, got None"),
    ('{"entries": [{"timesteps": 0, "return_mean": 1}, {"timesteps": 0, "return_mean": 2}]}',
     r"entries\[1\]\.timesteps 0 does not follow 0"),
    ('{"entries": [{"timesteps": "5", "return_mean": 1}]}', r"entries\[0\]\.timesteps must be a finite number"),
])
def test_cli_curves_errors_are_one_line(tmp_path, monkeypatch, capsys, content, expected):
    from softjet_env.cli import main

    monkeypatch.chdir(tmp_path)
    run = tmp_path / "run"
    run.mkdir()
    if content is not None:
        (run / "curve.json").write_text(content)
    assert main(["curves", "run", "--out", "res"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("softjet curves: error: run_dir: ") and len(err.splitlines()) == 1
    assert __import__("re").search(expected, err), err
    assert not (tmp_path / "res").exists()


def test_cli_curves_other_mistakes(two_curves, tmp_path, monkeypatch, capsys):
    from softjet_env.cli import main

    monkeypatch.chdir(tmp_path)
    a, b = two_curves
    c = _write_curve(tmp_path / "runs" / "c", [300, 400], [1.0, 2.0], 2)
    cases = [([str(a), str(c)], "run_dir: the curves share no timesteps"),
             ([str(a), "--baseline", "constant"], "baseline: expected LABEL=VALUE, got 'constant'"),
             ([str(a), "--baseline", "constant=fast"], "baseline: 'constant': the value 'fast' is not a number"),
             ([str(a), "--baseline", "constant=nan"], "baseline: 'constant': the value 'nan' is not finite"),
             ([str(a), "--name", "x"], "--name names the files written with --out DIR"),
             ([str(a), "--out", "res", "--name", "../x"], "name: must be a plain file stem, got '../x'")]
    for argv, expected in cases:
        assert main(["curves", *argv]) == 2, argv
        err = capsys.readouterr().err
        assert expected in err and len(err.strip().splitlines()) == 1, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["runs"]


def test_train_cli_has_the_eval_options(tmp_path, monkeypatch, capsys):
    from softjet_env.cli import build_parser, main

    args = build_parser().parse_args(["train", "--config", "ppo_cruise", "--eval-freq", "5000", "--eval-episodes", "3"])
    assert (args.eval_freq, args.eval_episodes) == (5000, 3)
    monkeypatch.chdir(tmp_path)
    cfg = tmp_path / "ppo_t.yaml"
    cfg.write_text(TINY)
    assert main(["train", "--config", str(cfg), "--eval-episodes", "0", "--out", "r"]) == 2
    assert "eval_episodes: must be an integer >= 1, got 0" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ppo_t.yaml"]  # refused before anything is written


def test_callback_refuses_an_evaluation_stack_built_unlike_the_training_one(tmp_path):
    def build(n, **kw):
        return training.make_training_env(n, {"episode_seconds": 0.5}, seed=None, normalize=True,
                                          normalize_kwargs={}, gamma=0.99, **kw)

    train_env, plain = build(2), training.make_training_env(2, {"episode_seconds": 0.5}, seed=None, normalize=False,
                                                            normalize_kwargs={}, gamma=0.99)
    assert curves.wrapper_chain(train_env) == ["VecNormalize", "VecMonitor", "SoftJetVecEnv"]
    with pytest.raises(RuntimeError, match=r"not built like the training one \['VecNormalize'"):
        curves.make_curve_callback(plain, train_env, eval_freq=10, run_dir=tmp_path, run_info={})
    curves.make_curve_callback(build(2), train_env, eval_freq=10, run_dir=tmp_path, run_info={})
    assert list(tmp_path.iterdir()) == []  # nothing is written before training starts
