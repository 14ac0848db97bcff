"""rollouts record the running energies and ``softjet evaluate`` reports efficient_cruise's metrics
(rl/rollouts.py, rl/evaluation.py, cli/rl.py; docs/ENERGY.md section 5)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from softjet_env import load_prototype, simulate_reference
from softjet_env.rl.rollouts import rollout


def test_rollout_records_jet_and_electrical_energy():
    hi = 2.0 * np.pi * 3.2
    a = 2.0 * 7.65 / hi - 1.0
    kw = {"task": "efficient_cruise", "episode_seconds": 5.0, "loaded_speed": "motor", "prototype": "prototype3"}
    res = rollout(lambda o, i: np.full(2, a), 2, env_kwargs=kw, seed=0)
    assert res["jet_energy"].shape == res["electrical_energy"].shape == (100, 2)
    assert np.all(np.diff(res["jet_energy"], axis=0) >= 0.0)
    r = simulate_reference(load_prototype("prototype3"), 0.5 * (a + 1.0) * hi, 5.0, loaded_speed="motor")
    np.testing.assert_allclose(res["electrical_energy"][-1], r.electrical_energy, rtol=1e-6)
    np.testing.assert_allclose(res["jet_energy"][-1], r.jet_energy, rtol=1e-6)
    plain = rollout(lambda o, i: np.full(1, a), 1, env_kwargs={"episode_seconds": 1.0}, seed=0)
    assert "jet_energy" in plain and "electrical_energy" not in plain


def test_evaluate_cli_reports_efficient_cruise_metrics(tmp_path, capsys):
    pytest.importorskip("stable_baselines3")
    import gymnasium as gym
    from stable_baselines3 import PPO

    from softjet_env.cli import main

    env = gym.make("SoftJet-v0", task="efficient_cruise")
    PPO("MlpPolicy", env, n_steps=64, seed=0).save(tmp_path / "untrained.zip")
    assert main(["evaluate", "--policy", str(tmp_path / "untrained.zip"), "--task", "efficient_cruise",
                 "--episodes", "1", "--grid", "3", "--two-speed-grid", "2", "--json"]) == 0
    out = capsys.readouterr().out
    report = json.loads(out[out.index("{"):])
    best = report["constant"]["best"]
    for key in ("distance_m", "jet_energy_J", "cost_of_transport_J_per_kg_m", "distance_per_joule_m_per_J"):
        assert key in best and np.isfinite(best[key])
    # the metrics' own definitions: COT = E / (M_th d), distance per joule d / (E + E_0)
    assert best["cost_of_transport_J_per_kg_m"] == pytest.approx(best["jet_energy_J"] / (0.336 * best["distance_m"]), rel=1e-9)
    assert best["distance_per_joule_m_per_J"] == pytest.approx(best["distance_m"] / (best["jet_energy_J"] + 1e-4), rel=1e-9)
    p = report["policy_result"]
    assert np.isfinite(p["mean_cost_of_transport_J_per_kg_m"]) or p["mean_distance_m"] <= 0.0
    assert len(report["constant"]["episode_returns"]) == 3


def test_efficient_metrics_without_forward_travel_save_none(tmp_path):
    # Issue 26 item 3: baselines that never move forward have an inf cost of transport; the report
    # holds None there (the atomic JSON writer refuses a non-finite number), not a crash.
    from softjet_env.atomic_files import atomic_write_json
    from softjet_env.rl.evaluation import task_evaluation

    def fake(n):  # 3 recorded steps of n vehicles, all ending at x <= 0
        x = np.tile(np.linspace(0.0, -0.01, 3)[:, None], (1, n))
        return {"x": x, "jet_energy": np.full((3, n), 0.02), "t": np.array([0.05, 0.1, 0.15]),
                "episode_return": -np.arange(1.0, n + 1.0)}

    report = {}
    task_evaluation("SoftJet-v0", "efficient_cruise").metrics(
        report, fake(3), fake(4), fake(2), (np.arange(3.0), None, np.arange(2.0), np.arange(2.0)), 0.15,
        env_kwargs={"task": "efficient_cruise"})
    assert report["constant"]["lowest_cost_of_transport_J_per_kg_m"] is None
    assert report["constant"]["best"]["cost_of_transport_J_per_kg_m"] is None
    assert report["two_speed"]["best"]["cost_of_transport_J_per_kg_m"] is None
    assert report["policy_result"]["mean_cost_of_transport_J_per_kg_m"] is None
    assert report["constant"]["best"]["distance_m"] == pytest.approx(-0.01)
    out = atomic_write_json(tmp_path / "report.json", report)
    assert json.loads(out.read_text())["constant"]["lowest_cost_of_transport_J_per_kg_m"] is None
