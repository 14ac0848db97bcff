"""Sweeps and hyper-parameter search on a local Ray cluster of 2 CPUs (skipped without ray)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

ray = pytest.importorskip("ray")
pytest.importorskip("pyarrow")

from softjet_env.errors import ParameterError  # noqa: E402
from softjet_env.sim import sweep  # noqa: E402

# Under pytest-xdist (make test: --dist loadgroup) these tests run on one worker, so one local Ray
# runtime of 2 CPUs (the module's fixture) serves them all instead of one per worker.
pytestmark = pytest.mark.xdist_group("ray")


@pytest.fixture(scope="module")
def local_ray():
    if ray.is_initialized():  # pragma: no cover - someone else's runtime
        ray.shutdown()
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    yield ray
    ray.shutdown()


def mixed_spec():
    """Two prototype groups (nozzle area), per-vehicle C_d and V_e from Sobol samples, a pulse-rate grid."""
    return sweep.spec_from_mapping({
        "prototypes": ["prototype3"],
        "run": {"duration_s": 0.6},
        "grid": {"jet.nozzle_area_mm2": [80.0, 100.0], "pulse_rate_pps": [0.8, 1.6, 2.4]},
        "sample": {"method": "sobol", "n": 2, "seed": 3,
                   "ranges": {"hull.drag_coefficient": [0.6, 1.4],
                              "shell.inflation_coefficient_cm_per_s2": [8.0, 14.0]}},
    })


def test_sweep_on_ray_equals_in_process_bit_for_bit(local_ray, tmp_path):
    s = mixed_spec()
    here = sweep.run_sweep(s, chunk_size=5, progress=False)
    there = sweep.run_sweep(s, tmp_path / "ray", chunk_size=5, progress=False, ray=True)
    assert here.num_rows == 12
    assert len(list((tmp_path / "ray" / "chunks").iterdir())) == 4  # 6 runs per group: 5 + 1, twice
    assert there.equals(here)
    for name in ("final_distance_m", "mean_speed_m_per_s", "measured_pulse_rate_pps", "idle_fraction"):
        np.testing.assert_array_equal(there[name].to_numpy(), here[name].to_numpy())
    assert np.all(here["final_distance_m"].to_numpy() > 0)
    # Resume on Ray after losing a chunk: only it is recomputed, the table is the same.
    (tmp_path / "ray" / "chunks" / "chunk-000002.parquet").unlink()
    again = sweep.run_sweep(s, tmp_path / "ray", chunk_size=5, progress=False, ray=True, resume=True)
    assert again.equals(here)
    assert json.loads((tmp_path / "ray" / "manifest.json").read_text())["status"] == "complete"


def test_ray_tasks_run_in_other_processes(local_ray):
    """The equality above is not trivial: the chunks really ran in Ray worker processes."""
    import os

    def pid():
        return os.getpid()

    pids = set(ray.get([ray.remote(pid).remote() for _ in range(4)]))
    assert os.getpid() not in pids


TINY_PPO = """\
SoftJet-v0:
  n_timesteps: 64
  policy: 'MlpPolicy'
  n_envs: 2
  normalize: "dict(norm_obs=True, norm_reward=False)"
  n_steps: 16
  batch_size: 32
  n_epochs: 1
  learning_rate: 3.0e-4
  env_kwargs:
    task: cruise
    episode_seconds: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[8], vf=[8]))"
"""


def test_tune_asha_stops_the_worse_trials_and_keeps_the_best_model(local_ray, tmp_path, monkeypatch):
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("ray.tune")
    from softjet_env.rl import ray_tune
    from softjet_env.rl.baselines import PolicyController
    from softjet_env.rl.policies import load_policy
    from softjet_env.rl.rollouts import rollout

    cwd = tmp_path / "cwd"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    home_results = Path("~/ray_results").expanduser()
    home_before = sorted(home_results.iterdir()) if home_results.is_dir() else None
    cfg = tmp_path / "ppo_tiny.yaml"
    cfg.write_text(TINY_PPO)
    out = tmp_path / "out"
    s = ray_tune.tune_ppo(cfg, out, num_trials=3, max_steps=96, grace_steps=32, steps_per_report=32,
                          reduction_factor=3, eval_episodes=2, seed=5, name="asha", progress=False)
    trials = {t["trial"]: t for t in s["trials"]}
    assert len(trials) == 3 and len({t["hyperparams"]["learning_rate"] for t in trials.values()}) == 3
    # Replay ASHA (rungs at 32 and 96 = max_t steps) on the results in the order the scheduler saw
    # them: at 32 steps a trial is stopped when its return is below the 2/3 quantile of the
    # returns that rung recorded before it; the others train on to max_t.
    rung: list[float] = []
    stopped = set()
    for r in s["results"]:
        if r["timesteps"] == 32:
            if rung and r["mean_return"] < np.percentile(rung, 100 * (1 - 1 / 3)):
                stopped.add(r["trial"])
            rung.append(r["mean_return"])
    # The first trial at a rung always goes on; with 2 CPUs the third starts after the first two
    # passed the rung, and with seed 5 its return there is the lowest, so at least it is stopped.
    assert len(rung) == 3 and 1 <= len(stopped) <= 2
    for tid, t in trials.items():
        steps = [r["timesteps"] for r in s["results"] if r["trial"] == tid]
        assert steps == ([32] if tid in stopped else [32, 64, 96])
        assert t["reports"] == len(steps) and t["timesteps"] == steps[-1]
        # Tune's own per-trial log agrees with what the scheduler was shown.
        logged = [json.loads(line) for line in (Path(t["path"]) / "result.json").read_text().splitlines()]
        assert [x["timesteps"] for x in logged] == steps
        assert logged[-1]["mean_return"] == t["mean_return"]
    stopped_returns = [trials[tid]["mean_return"] for tid in stopped]
    # The best trial is one trained to max_t; its checkpoint is a policy folder load_policy reads.
    best = s["best"]
    assert best["trial"] not in stopped and best["timesteps"] == 96
    assert best["mean_return"] == max(t["mean_return"] for t in trials.values() if t["timesteps"] == 96)
    assert min(stopped_returns) < best["mean_return"]
    model = Path(best["checkpoint"]) / "model.zip"
    info = json.loads((model.parent / "run_info.json").read_text())
    assert info["num_timesteps"] == 96 and info["seed"] == 5
    assert info["eval_freq"] == 0  # no learning curve inside a trial: it reports its own metric
    assert info["hyperparams"]["learning_rate"] == best["hyperparams"]["learning_rate"]
    # Its reported metric is the mean return of fixed-seed deterministic episodes of that model,
    # re-run here in this process.
    res = rollout(PolicyController(load_policy(model), 2), 2, env_kwargs=info["env_kwargs"],
                  seed=ray_tune.EVAL_SEED, record=False)
    assert float(np.mean(res["episode_return"])) == best["mean_return"]
    assert np.isfinite(best["mean_return"]) and best["mean_return"] > 0  # cruise rewards distance swum
    # Everything is in the out folder given: nothing in the current folder or ~/ray_results.
    assert sorted(p.name for p in out.iterdir()) == ["asha"]
    assert (out / "asha" / "tune_summary.json").is_file()
    assert all(Path(t["path"]).parent == out / "asha" for t in trials.values())
    assert list(cwd.iterdir()) == []
    assert (sorted(home_results.iterdir()) if home_results.is_dir() else None) == home_before


def test_tune_space_and_arguments(tmp_path):
    pytest.importorskip("ray.tune")
    from softjet_env.rl import ray_tune

    space = {"learning_rate": ("log", 1e-4, 1e-2), "ent_coef": ("choice", [0.0, 0.01]), "x": ("uniform", 2.0, 3.0)}
    sp = ray_tune.tune_space(space)
    lr = np.log10(sp["learning_rate"].sample(size=2000, random_state=np.random.default_rng(1)))
    assert lr.min() >= -4 and lr.max() <= -2 and abs(np.median(lr) + 3) < 0.1  # log-uniform: median at 1e-3
    assert set(sp["ent_coef"].sample(size=200, random_state=np.random.default_rng(1))) == {0.0, 0.01}
    x = np.asarray(sp["x"].sample(size=2000, random_state=np.random.default_rng(1)))
    assert x.min() >= 2.0 and x.max() <= 3.0 and abs(x.mean() - 2.5) < 0.03
    assert set(ray_tune.tune_space(ray_tune.PPO_SPACE)) == {"learning_rate", "ent_coef", "gae_lambda"}
    with pytest.raises(ParameterError) as err:
        ray_tune.tune_space({"learning_rate": ("log", 0.0, 1.0)})
    assert err.value.key == "space.learning_rate"
    cfg = tmp_path / "ppo_tiny.yaml"
    cfg.write_text(TINY_PPO)
    for kw, key in (({"grace_steps": 200, "max_steps": 100}, "grace_steps"), ({"num_trials": 0}, "num_trials"),
                    ({"reduction_factor": 1}, "reduction_factor"), ({"eval_episodes": 0}, "eval_episodes"),
                    ({"name": "a/b"}, "name")):
        with pytest.raises(ParameterError) as err:
            ray_tune.tune_ppo(cfg, tmp_path / "o", **kw)
        assert err.value.key == key
    assert not (tmp_path / "o").exists()
    (tmp_path / "o" / "tune").mkdir(parents=True)
    (tmp_path / "o" / "tune" / "tune_summary.json").write_text("{}")
    with pytest.raises(ParameterError, match="already holds an experiment") as err:
        ray_tune.tune_ppo(cfg, tmp_path / "o")
    assert err.value.key == "name"


def test_cli_sweep_on_ray(local_ray, tmp_path, capsys):
    from softjet_env.cli import main

    f = tmp_path / "s.toml"
    f.write_text('prototypes = ["prototype3"]\n[run]\nduration_s = 0.3\n[grid]\npulse_rate_pps = [0.5, 1.0, 1.5]\n')
    assert main(["sweep", str(f), "--out", str(tmp_path / "o"), "--ray", "local", "--chunk-size", "2",
                 "--no-progress", "--csv"]) == 0
    assert "on Ray (local)" in capsys.readouterr().out
    assert ray.is_initialized()  # the fixture's runtime was reused, not shut down
    here = sweep.run_sweep(sweep.load_spec(f), chunk_size=2, progress=False)
    assert sweep.load_results(tmp_path / "o").equals(here)
    lines = (tmp_path / "o" / "results.csv").read_text().splitlines()
    assert len(lines) == 4 and "mean_speed_m_per_s" in lines[0]
