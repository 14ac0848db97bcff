"""The benchmark scripts run and report well-formed ratios (a smoke test, not a timing test)."""

import importlib.util
import json
import math
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _load(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "eval" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_bench_step_reports_ratios(tmp_path, capsys):
    out = tmp_path / "step.json"
    r = _load("bench_step").main(["--control-steps", "20", "--repeats", "1", "--json", str(out)])
    saved = json.loads(out.read_text())
    assert saved["ratio_softjet_to_bare"] == r["ratio_softjet_to_bare"]
    for key in ("softjet_us_per_physics_step", "bare_mj_step_us_per_physics_step", "swimmer_v5_us_per_physics_step"):
        assert math.isfinite(r[key]) and r[key] > 0
    assert r["ratio_softjet_to_bare"] == pytest.approx(
        r["softjet_us_per_physics_step"] / r["bare_mj_step_us_per_physics_step"], rel=1e-12)
    assert "ratio (a)/(b)" in capsys.readouterr().out


def test_bench_throughput_batched_and_raw(tmp_path):
    mod = _load("bench_throughput")
    a = mod.bench_batched(8, 8 * 50 * 3, "prototype3")
    a2 = mod.bench_batched(8, 8 * 50 * 3, "prototype3", backend="mujoco", nthread=1)
    b = mod.bench_raw_batch(8, 8 * 50 * 3, "prototype3", nthread=1)
    b1 = mod.bench_raw_one_substep(8, 8 * 50 * 3, "prototype3", nthread=1)
    assert a > 0 and a2 > 0 and b > 0 and b1 > 0 and math.isfinite(a / b) and math.isfinite(a / b1)


def test_bench_profile_prints_and_writes_json_only_when_asked(tmp_path, monkeypatch, capsys):
    tracked = ROOT / "eval" / "results" / "bench_profile.json"
    before = tracked.read_bytes()
    monkeypatch.chdir(tmp_path)
    mod = _load("bench_profile")
    r = mod.main(["--seconds", "0.05", "--workers", "1"])
    assert list(tmp_path.iterdir()) == [] and tracked.read_bytes() == before
    printed = capsys.readouterr().out
    assert json.loads(printed[printed.index("{"):])["runs"] == r["runs"] == 123
    assert r["physics_steps_per_run"] == 50 and math.isfinite(r["best_wall_time_s"])
    assert r["best_raw_batch_wall_time_s"] > 0 and r["sweep_over_raw_physics"] == r["best_wall_time_s"] / r["best_raw_batch_wall_time_s"]
    assert r["sweep_over_per_step_mass_floor"] == r["best_wall_time_s"] / r["best_raw_batch_per_step_mass_wall_time_s"]
    mod.main(["--seconds", "0.05", "--workers", "1", "--json", "b.json", "--batch"])
    written = json.loads((tmp_path / "b.json").read_text())
    assert written["seconds_per_run"] == 0.05 and written["backend"] == "mujoco"
    assert len(written["batch_backend_wall_times_s"]) == 1  # the same sweep on "batch"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.json"]


def test_bench_throughput_has_no_default_output_file():
    mod = _load("bench_throughput")
    import argparse

    seen = {}

    def fake_parse(self, argv=None, namespace=None):
        seen["json"] = argparse.ArgumentParser.parse_known_args(self, ["--sizes", "1"])[0].json
        raise SystemExit(0)

    import unittest.mock

    with unittest.mock.patch.object(argparse.ArgumentParser, "parse_args", fake_parse), \
            pytest.raises(SystemExit):
        mod.main([])
    assert seen["json"] is None


def test_bench_training_splits_the_wall_time(tmp_path, monkeypatch, capsys):
    """The shipped PPO cruise configuration, one rollout of 2 vehicles: the parts add up to the
    wall time, the environment includes the simulator core, and nothing is written unless asked."""
    monkeypatch.chdir(tmp_path)
    mod = _load("bench_training")
    r = mod.main(["--steps", "10", "--n-envs", "2"])
    assert list(tmp_path.iterdir()) == []
    assert r["steps_trained"] == 512 and r["rollouts"] == 1  # n_steps 256 x 2 vehicles, rounded up
    s = r["seconds"]
    parts = s["environment"] + s["learner_rollout"] + s["learner_updates"] + s["other"]
    assert parts == pytest.approx(r["wall_time_s"], rel=1e-9)
    assert 0 < s["environment_core"] <= s["environment"] and s["learner_updates"] > 0
    assert s["environment_wrappers"] == pytest.approx(s["environment"] - s["environment_core"], rel=1e-12)
    assert r["raw_mujoco_batch_s"] > 0
    assert "gradient updates" in capsys.readouterr().out
    mod.main(["--steps", "10", "--n-envs", "2", "--out", "t.json"])
    saved = json.loads((tmp_path / "t.json").read_text())
    assert saved["n_envs"] == 2 and sorted(p.name for p in tmp_path.iterdir()) == ["t.json"]
