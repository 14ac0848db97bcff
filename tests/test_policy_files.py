"""Issue 23: the shipped policy zips load with plain stable-baselines3 anywhere and carry their
normalization; a zip that needs statistics it does not have is refused, never run unnormalized."""

from __future__ import annotations

import json
import os
import pickle
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("yaml")

from softjet_env.cli import main  # noqa: E402
from softjet_env.resources import resource_dir  # noqa: E402
from softjet_env.rl.policies import (  # noqa: E402
    RUN_INFO_MEMBER,
    VECNORMALIZE_MEMBER,
    NormalizedPolicy,
    load_policy,
    run_info_to_embed,
)

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted(resource_dir("policy").glob("*.zip"))
QUICK = ["--episodes", "1", "--grid", "2", "--two-speed-grid", "2", "--json", "--no-progress"]

# Loads every zip with <Algo>.load in an interpreter where importing softjet_env fails.
PLAIN_LOAD = r"""
import importlib.abc, json, sys
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] == "softjet_env":
            raise ImportError("softjet_env is blocked in this interpreter")
sys.meta_path.insert(0, Block())
import stable_baselines3 as sb3
out = {}
for path in sys.argv[1:]:
    algo = path.rsplit("/", 1)[-1].split("_")[0].upper()
    model = getattr(sb3, algo).load(path, device="cpu")
    out[path] = [model.num_timesteps, float(model.lr_schedule(0.5)),
                 sum(float(p.detach().abs().sum()) for p in model.policy.parameters())]
print(json.dumps({"loaded": out, "softjet": [m for m in sys.modules if m.startswith("softjet")]}))
"""


def test_every_shipped_zip_loads_with_plain_sb3_in_a_fresh_interpreter(tmp_path):
    assert len(SHIPPED) == 6
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONSTARTUP")}
    res = subprocess.run([sys.executable, "-c", PLAIN_LOAD, *map(str, SHIPPED)], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    got = json.loads(res.stdout.strip().splitlines()[-1])
    assert got["softjet"] == [] and sorted(got["loaded"]) == sorted(map(str, SHIPPED))
    for path, (steps, lr_half, weight_sum) in got["loaded"].items():
        model = load_policy(path)
        net = getattr(model, "residual", model)
        net = getattr(net, "model", net)
        assert steps == net.num_timesteps > 100_000
        # the same network parameters as the project's loader sees
        assert weight_sum == pytest.approx(sum(float(p.detach().abs().sum()) for p in net.policy.parameters()), rel=1e-12)
        if Path(path).name == "ppo_cruise.zip":  # lin_3e-4: half of it at half the run
            assert lr_half == pytest.approx(1.5e-4, rel=1e-12)


@pytest.mark.parametrize("zip_path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_shipped_zips_carry_the_statistics_and_run_information_beside_them(zip_path):
    with zipfile.ZipFile(zip_path) as zf:
        stats = json.loads(zf.read(VECNORMALIZE_MEMBER))
        info = json.loads(zf.read(RUN_INFO_MEMBER))
    beside = json.loads(zip_path.with_name(zip_path.stem + "_run_info.json").read_text())
    assert info == run_info_to_embed(beside) and info["env_kwargs"]["task"] in zip_path.stem
    with open(zip_path.with_name(zip_path.stem + "_vecnormalize.pkl"), "rb") as f:
        vn = pickle.load(f)
    assert stats["obs_mean"] == vn.obs_rms.mean.tolist() and stats["obs_var"] == vn.obs_rms.var.tolist()
    assert (stats["clip_obs"], stats["epsilon"], stats["norm_obs"]) == (vn.clip_obs, vn.epsilon, vn.norm_obs)


def test_shipped_zip_copied_alone_swims_as_far_as_in_place(tmp_path, capsys):
    alone = tmp_path / "ppo_cruise.zip"
    shutil.copy(resource_dir("policy") / "ppo_cruise.zip", alone)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ppo_cruise.zip"]
    pol = load_policy(alone)
    assert isinstance(pol, NormalizedPolicy) and pol.vecnormalize_path == alone
    assert main(["evaluate", "--policy", str(alone), *QUICK]) == 0  # the task from the zip's run information
    report = json.loads(capsys.readouterr().out)
    copied = report["policy_result"]["distances_m"][0]
    # in place: the published first episode (tests/test_training.py evaluates it the same way)
    published = json.loads((ROOT / "eval" / "results" / "ppo_cruise.json").read_text())["policy_result"]
    assert report["task"] == "cruise" and 6.6 < copied < 6.61
    assert copied == pytest.approx(published["distances_m"][0], rel=1e-6)


def _legacy_copy(tmp_path: Path) -> Path:
    """ppo_cruise as it shipped before issue 23 (nothing embedded), its run info beside it, no pickle."""
    src = resource_dir("policy") / "ppo_cruise.zip"
    dst = tmp_path / "old.zip"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for info in zin.infolist():
            if info.filename not in (VECNORMALIZE_MEMBER, RUN_INFO_MEMBER):
                zout.writestr(info, zin.read(info.filename))
    shutil.copy(src.with_name("ppo_cruise_run_info.json"), tmp_path / "old_run_info.json")
    return dst


def test_a_normalized_zip_without_its_statistics_is_refused_by_evaluate_and_export(tmp_path, capsys):
    """(Before issue 23 both ran it unnormalized: 0.73 m instead of 6.61 m, exit 0.)"""
    old = _legacy_copy(tmp_path)
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main(["evaluate", "--policy", str(old), *QUICK]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"softjet evaluate: error: policy: {old} was trained with VecNormalize")
    assert f"{tmp_path / 'old_vecnormalize.pkl'} is missing" in err[0]
    assert main(["export", "--policy", str(old), "--out", str(tmp_path / "x"), "--no-onnx"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"softjet export: error: policy: {old} was trained with VecNormalize")
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing written
    # with its pickle beside it, the legacy zip loads and normalizes as the shipped one
    shutil.copy(resource_dir("policy") / "ppo_cruise_vecnormalize.pkl", tmp_path / "old_vecnormalize.pkl")
    legacy, shipped = load_policy(old), load_policy(resource_dir("policy") / "ppo_cruise.zip")
    assert legacy.vecnormalize_path == tmp_path / "old_vecnormalize.pkl"
    np.testing.assert_array_equal(legacy.mean, shipped.mean)
    np.testing.assert_array_equal(legacy.var, shipped.var)


def test_corrupt_embedded_statistics_are_one_line(tmp_path, capsys):
    src = resource_dir("policy") / "ppo_track.zip"
    bad = tmp_path / "bad.zip"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(bad, "w") as zout:
        for info in zin.infolist():
            data = zin.read(info.filename)
            if info.filename == VECNORMALIZE_MEMBER:
                stats = json.loads(data)
                stats["obs_var"] = stats["obs_var"][:-1]
                data = json.dumps(stats).encode()
            zout.writestr(info, data)
    assert main(["evaluate", "--policy", str(bad), "--task", "track", *QUICK]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"softjet evaluate: error: policy: {bad}: its {VECNORMALIZE_MEMBER} is not valid normalization"
                   " statistics (softjet-vecnormalize-1: finite obs_mean, obs_var >= 0, clip_obs > 0)"]
