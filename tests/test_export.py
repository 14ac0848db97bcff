"""Deployment: numpy-only and ONNX exports equal stable-baselines3's predict; evaluate without torch."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from subprocess_env import package_pythonpath

pytest.importorskip("stable_baselines3")
pytest.importorskip("yaml")

from softjet_env.cli import main  # noqa: E402
from softjet_env.errors import ParameterError  # noqa: E402
from softjet_env.rl import training  # noqa: E402
from softjet_env.rl.export import check_observations, export_policy, sb3_predict, to_numpy_policy  # noqa: E402
from softjet_env.rl.numpy_policy import NumpyPolicy  # noqa: E402
from softjet_env.rl.policies import NormalizedPolicy, load_policy  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SAC_TINY = """\
SoftJet-v0:
  n_timesteps: 300
  policy: 'MlpPolicy'
  n_envs: 2
  normalize: "dict(norm_obs=True, norm_reward=False)"
  learning_starts: 100
  batch_size: 32
  train_freq: 1
  gradient_steps: 1
  env_kwargs:
    task: cruise
    episode_seconds: 1.0
  policy_kwargs: "dict(net_arch=[16, 16])"
"""


@pytest.fixture(scope="module")
def sac_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("sac")
    cfg = root / "sac_tiny.yaml"
    cfg.write_text(SAC_TINY)
    # one learning-curve evaluation of 2 episodes (the default: 20 of 8, most of the time)
    training.train(cfg, out=root / "run", seed=2, checkpoint_freq=10**6, progress_bar=False, tensorboard=False,
                   eval_freq=300, eval_episodes=2)
    return root / "run" / "model.zip"


def _policies(sac_run):
    return {"ppo": ROOT / "assets" / "policies" / "ppo_cruise.zip", "sac": sac_run}


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_numpy_and_onnx_equal_sb3_predict_on_1000_observations(algo, sac_run, tmp_path):
    pytest.importorskip("onnxruntime")
    from softjet_env.rl.export import onnx_predict

    path = _policies(sac_run)[algo]
    pol = load_policy(path)
    assert isinstance(pol, NormalizedPolicy)  # normalization is part of what is compared
    written = export_policy(pol, tmp_path / "p", n_check=0)
    obs = check_observations(pol, 1000, seed=5)
    # the observations reach both sides of the clip at +-clip_obs
    z = np.abs((obs - pol.mean) / np.sqrt(pol.var + pol.epsilon))
    assert 0.05 < np.mean(z > pol.clip_obs) and np.mean(z < pol.clip_obs) > 0.5
    ref = sb3_predict(pol, obs)
    npol = NumpyPolicy.load(written["npz"])
    a_np, _ = npol.predict(obs)
    a_onnx = onnx_predict(written["onnx"], obs)
    np.testing.assert_allclose(a_np.reshape(ref.shape), ref, rtol=0, atol=1e-5)
    np.testing.assert_allclose(a_onnx.reshape(ref.shape), ref, rtol=0, atol=1e-5)
    assert ref.std() > 1e-3  # the actions vary: a constant output would pass trivially
    # one observation at a time too
    a1, _ = npol.predict(obs[0])
    assert a1.shape == (1,) and abs(float(a1[0]) - ref[0, 0]) <= 1e-5
    assert npol.metadata["algo"] == algo
    if algo == "sac":
        assert npol.output == "squash" and np.all(np.abs(a_np) <= 1.0)


def test_numpy_policy_imports_no_torch(tmp_path):
    code = ("import sys; sys.modules['torch'] = None; sys.modules['stable_baselines3'] = None\n"
            "from softjet_env.rl.numpy_policy import NumpyPolicy\n"
            f"p = NumpyPolicy.load({str(ROOT / 'assets' / 'policies' / 'ppo_cruise.npz')!r})\n"
            "import numpy as np; print(float(p.predict(np.zeros(7))[0][0]))")
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120,
                         env={**os.environ, "PYTHONPATH": package_pythonpath()})
    assert out.returncode == 0, out.stderr
    ref = load_policy(ROOT / "assets" / "policies" / "ppo_cruise.zip").predict(np.zeros(7, np.float32),
                                                                               deterministic=True)[0]
    assert float(out.stdout) == pytest.approx(float(ref[0]), abs=1e-5)


def test_shipped_npz_are_the_shipped_zips():
    for name in ("ppo_cruise", "ppo_track"):
        pol = load_policy(ROOT / "assets" / "policies" / f"{name}.zip")
        npol = NumpyPolicy.load(ROOT / "assets" / "policies" / f"{name}.npz")
        fresh = to_numpy_policy(pol)
        for a, b in zip(npol.weights + npol.biases, fresh.weights + fresh.biases, strict=True):
            np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(npol.obs_mean, pol.mean)
        np.testing.assert_array_equal(npol.obs_var, pol.var)


def test_evaluate_without_torch_uses_the_numpy_policy(tmp_path):
    shim = tmp_path / "shim"
    shim.mkdir()
    (shim / "sitecustomize.py").write_text("import sys\nsys.modules['torch'] = None\n"
                                           "sys.modules['stable_baselines3'] = None\n")
    env = {**os.environ, "PYTHONPATH": package_pythonpath(shim), "MUJOCO_GL": "egl"}
    args = ["evaluate", "--policy", "ppo_cruise", "--episodes", "1", "--grid", "3", "--two-speed-grid", "2",
            "--json"]
    code = ("import sys; assert sys.modules['torch'] is None\nfrom softjet_env.cli import main\n"
            f"rc = main({args!r})\nassert sys.modules.get('torch') is None\nsys.exit(rc)")
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True,
                         timeout=600, env=env)
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    # the published distance of the shipped policy (docs/TRAINING.md): the numpy path swims the same
    assert report["policy_result"]["mean_distance_m"] == pytest.approx(6.605, abs=5e-4)
    # a zip without an export next to it still asks for the extra, in one line
    bare = tmp_path / "bare"
    bare.mkdir()
    (bare / "m.zip").write_bytes((ROOT / "assets" / "policies" / "ppo_cruise.zip").read_bytes())
    args = ["evaluate", "--policy", str(bare / "m.zip"), "--task", "cruise"]
    code = f"import sys\nfrom softjet_env.cli import main\nsys.exit(main({args!r}))"
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True,
                         timeout=600, env=env)
    assert out.returncode == 2 and "train extra" in out.stderr and "Traceback" not in out.stderr


def test_cli_export_writes_npz_and_onnx_only_at_out(tmp_path, monkeypatch, capsys):
    pytest.importorskip("onnxruntime")
    monkeypatch.chdir(tmp_path)
    assert main(["export", "--policy", "ppo_track", "--out", "dep/track", "--check", "50"]) == 0
    written = json.loads(capsys.readouterr().out)
    assert sorted(written) == ["npz", "onnx"]
    assert sorted(p.name for p in (tmp_path / "dep").iterdir()) == ["track.npz", "track.onnx"]
    assert main(["export", "--policy", "ppo_track", "--out", "x", "--check", "-1"]) == 2
    assert "check" in capsys.readouterr().err


def test_bad_numpy_files_are_parameter_errors(tmp_path):
    bad = tmp_path / "bad.npz"
    np.savez(bad, W0=np.zeros((2, 2)))
    with pytest.raises(ParameterError, match="not a numpy policy file"):
        NumpyPolicy.load(bad)
    with pytest.raises(ParameterError, match="activation"):
        NumpyPolicy([np.zeros((1, 2))], [np.zeros(1)], "swish", action_low=[-1], action_high=[1], output="clip")
    npol = NumpyPolicy.load(ROOT / "assets" / "policies" / "ppo_cruise.npz")
    with pytest.raises(ParameterError, match="7 entries"):
        npol.predict(np.zeros((2, 5)))
