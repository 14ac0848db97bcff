"""The sweep runner (softjet_env.sim.sweep): spec validation, the plan, equality with the paper's
profile runner, metrics against closed forms, groups, samples, resume and the ``softjet sweep`` CLI."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from softjet_env.errors import ParameterError
from softjet_env.paper import performance_profile as pp
from softjet_env.prototypes.prototype import load_prototype
from softjet_env.sim import sweep

pytest.importorskip("pyarrow")


def spec(grid, *, seconds=1.0, prototypes=("prototype3",), **extra):
    data = {"prototypes": list(prototypes), "run": {"duration_s": seconds}, "grid": grid}
    data.update(extra)
    return sweep.spec_from_mapping(data)


def col(table, name):
    return table[name].to_numpy()


# -- equality with the profile runner ----------------------------------------------------------
def test_reproduces_the_profile_runner_bit_for_bit():
    """The paper's 41 frequencies through the sweep runner give run_batch's numbers exactly."""
    p = load_prototype("prototype3-calibrated")
    freqs = pp.paper_frequencies()
    s = spec({"pulse_rate_pps": {"start": 0.125, "stop": 3.125, "step": 0.075}}, seconds=3.0,
             prototypes=["prototype3-calibrated"])
    t = sweep.run_sweep(s, chunk_size=64, progress=False)
    np.testing.assert_array_equal(col(t, "pulse_rate_pps"), freqs)
    omegas = p.omega_for_pulse_rate(freqs)
    np.testing.assert_array_equal(col(t, "crank_speed_rad_per_s"), omegas)
    x, pulses, _, _ = pp.run_batch(p, omegas, 3.0)
    np.testing.assert_array_equal(col(t, "final_distance_m"), x)
    np.testing.assert_array_equal(col(t, "mean_speed_m_per_s"), x / 3.0)
    np.testing.assert_array_equal(col(t, "measured_pulse_rate_pps"), pulses / 3.0)
    assert np.all(col(t, "mean_speed_m_per_s") > 0)


def test_per_vehicle_coefficients_match_run_batch_with_the_same_coefficients():
    p = load_prototype("prototype3")
    s = spec({"pulse_rate_pps": [0.8, 1.6], "hull.drag_coefficient": [0.7, 1.3],
              "shell.inflation_coefficient_cm_per_s2": [30.0, 45.0]}, seconds=1.5)
    t = sweep.run_sweep(s, progress=False)
    assert t.num_rows == 8
    c_d = col(t, "hull.drag_coefficient")
    v_e = col(t, "shell.inflation_coefficient_cm_per_s2") * 1e-2
    # First grid axis slowest: the pulse rate, then C_d, then V_e.
    np.testing.assert_array_equal(col(t, "pulse_rate_pps"), np.repeat([0.8, 1.6], 4))
    np.testing.assert_array_equal(c_d, np.tile(np.repeat([0.7, 1.3], 2), 2))
    x, pulses, _, _ = pp.run_batch(p, col(t, "crank_speed_rad_per_s"), 1.5,
                                   coefficients={"c_d": c_d, "v_e": v_e})
    np.testing.assert_array_equal(col(t, "final_distance_m"), x)
    # Less drag, farther: every C_d = 0.7 run outruns its C_d = 1.3 twin.
    d = col(t, "final_distance_m").reshape(2, 2, 2)
    assert np.all(d[:, 0, :] > d[:, 1, :])


def test_group_coefficients_split_into_one_prototype_per_group():
    """The nozzle area is not a per-vehicle coefficient: each value is its own prototype."""
    s = spec({"jet.nozzle_area_mm2": [60.0, 120.0], "pulse_rate_pps": [0.5, 1.0, 1.5]}, seconds=1.0)
    plan = sweep.plan_sweep(s, chunk_size=2)
    assert [pr.nozzle_area for pr in plan.group_prototypes] == [pytest.approx(60e-6), pytest.approx(120e-6)]
    # 3 runs per group in chunks of at most 2: 2 chunks per group, never mixing groups.
    assert [(g, ids.tolist()) for g, ids in plan.chunks] == [(0, [0, 1]), (0, [2]), (1, [3, 4]), (1, [5])]
    t = sweep.run_sweep(s, chunk_size=2, progress=False)
    base = load_prototype("prototype3")
    for g, area_mm2 in enumerate((60.0, 120.0)):
        p = base.replace(nozzle_area=area_mm2 * 1e-6)  # the prototype loader's conversion
        ids = slice(3 * g, 3 * g + 3)
        omegas = p.omega_for_pulse_rate(np.array([0.5, 1.0, 1.5]))
        # Chunks of 2 and 1 vehicles: compare each with run_batch of the same vehicles.
        x01, _, _, _ = pp.run_batch(p, omegas[:2], 1.0)
        x2, _, _, _ = pp.run_batch(p, omegas[2:], 1.0)
        np.testing.assert_array_equal(col(t, "final_distance_m")[ids], np.concatenate([x01, x2]))


def test_chunking_does_not_change_the_numbers_beyond_rounding():
    s = spec({"pulse_rate_pps": {"start": 0.3, "stop": 2.7, "num": 9}}, seconds=1.0)
    a = sweep.run_sweep(s, chunk_size=9, progress=False)
    b = sweep.run_sweep(s, chunk_size=2, progress=False)
    np.testing.assert_allclose(col(a, "final_distance_m"), col(b, "final_distance_m"), rtol=1e-12, atol=1e-15)
    assert col(b, "chunk").max() == 4


# -- metrics against closed forms -----------------------------------------------------------
def test_metrics_against_the_pulse_rate_formula_and_each_other():
    """Below the synchronization speed the crank never idles and the pulse rate is
    omega / (pi (1 + 1/C_tau)) (docs/MODEL.md section 8) to one pulse over the run; above it the
    crank idles a growing fraction of the time."""
    p = load_prototype("prototype3")
    T = 10.0
    s = sweep.spec_from_mapping({"prototypes": ["prototype3"],
                                 "run": {"duration_s": T, "motor_time_constant_s": 0.0},
                                 "grid": {"crank_speed_rad_per_s": [2.0, 4.0, 5.5, 9.0, 12.0, 16.0]}})
    t = sweep.run_sweep(s, progress=False)
    w = col(t, "crank_speed_rad_per_s")
    rate, idle = col(t, "measured_pulse_rate_pps"), col(t, "idle_fraction")
    np.testing.assert_array_equal(col(t, "mean_speed_m_per_s"), col(t, "final_distance_m") / T)
    slow = w < 0.75 * p.omega_sync
    assert slow.sum() == 3
    np.testing.assert_array_equal(idle[slow], 0.0)
    assert np.all(np.abs(rate[slow] - p.pulse_rate(w[slow])) <= 1.0 / T + 1e-12)
    fast = w > p.omega_sync
    assert np.all(idle[fast] > 0) and np.all(np.diff(idle[fast]) > 0) and np.all(idle < 1)
    # Idling the crank turns free through part of the pull: pulses come at least as fast as the formula says.
    assert np.all(rate[fast] >= p.pulse_rate(w[fast]) - 1.0 / T)
    assert np.all(col(t, "duration_s") == T)


def test_an_accumulating_metric_sees_every_physics_step(monkeypatch):
    """The hook for cost of transport: accumulate over each call's IntervalResult."""

    def acc(a, res, sim):
        a["impulse"] = a.get("impulse", 0.0) + res.thrust.sum(axis=0) * res.dt
        a["steps"] = a.get("steps", 0) + res.n_steps

    def impulse(sim, duration, a):
        assert a["steps"] == round(duration / sim.physics_dt)
        return a["impulse"]

    monkeypatch.setitem(sweep.METRICS, "impulse", sweep.Metric("thrust_impulse_N_s", "int tau dt", impulse, acc))
    s = sweep.spec_from_mapping({"prototypes": ["prototype3"],
                                 "run": {"duration_s": 0.93, "metrics": ["impulse", "final_distance"]},
                                 "grid": {"pulse_rate_pps": [1.0, 2.0]}})
    t = sweep.run_sweep(s, progress=False)
    assert t.column_names[-2:] == ["thrust_impulse_N_s", "final_distance_m"]
    # Independently: the same simulator stepped one physics step at a time.
    p = load_prototype("prototype3")
    b = sweep.batch_simulator_class()(p, 2, nthread=1)
    b.reset()
    total = np.zeros(2)
    for _ in range(930):
        total += b.step(col(t, "crank_speed_rad_per_s"), 1).thrust[0] * 1e-3
    np.testing.assert_allclose(col(t, "thrust_impulse_N_s"), total, rtol=1e-9)
    assert np.all(total > 0)


# -- samples --------------------------------------------------------------------------------
def test_sobol_and_random_samples_are_seeded_and_in_range():
    def make(method, seed):
        return sweep.spec_from_mapping({
            "prototypes": ["prototype3"], "run": {"duration_s": 0.2},
            "grid": {"pulse_rate_pps": [1.0, 2.0]},
            "sample": {"method": method, "n": 8, "seed": seed,
                       "ranges": {"hull.drag_coefficient": [0.5, 1.5], "shell.stretch_coefficient": [0.9, 1.0]}}})

    a, b, c = make("sobol", 1), make("sobol", 1), make("sobol", 2)
    assert a.n_runs == 16
    np.testing.assert_array_equal(a.sample[0].values, b.sample[0].values)
    assert not np.array_equal(a.sample[0].values, c.sample[0].values)
    for ax, (lo, hi) in zip(a.sample, [(0.5, 1.5), (0.9, 1.0)], strict=True):
        assert np.all((ax.values >= lo) & (ax.values <= hi))
        # Scrambled Sobol with 8 points: exactly one point in each eighth of the range.
        counts = np.histogram(ax.values, bins=8, range=(lo, hi))[0]
        np.testing.assert_array_equal(counts, np.ones(8))
    r = make("random", 1)
    np.testing.assert_array_equal(r.sample[0].values, 0.5 + np.random.default_rng(1).random((8, 2))[:, 0])
    plan = sweep.plan_sweep(a)
    # The grid point is the outer loop, the sample the inner one.
    np.testing.assert_array_equal(plan.columns["hull.drag_coefficient"][:8], a.sample[0].values)
    np.testing.assert_array_equal(plan.columns["hull.drag_coefficient"][8:], a.sample[0].values)
    np.testing.assert_array_equal(plan.si["c_s"], plan.columns["shell.stretch_coefficient"])


# -- validation -----------------------------------------------------------------------------
@pytest.mark.parametrize(("data", "key", "text"), [
    ({"prototypes": ["prototype3"], "grid": {"pulse_rate_pps": 1.0}, "runs": {}}, "runs", "unknown key"),
    ({"prototypes": ["prototype3"], "grid": {"pulse_rate_pps": 1.0}, "run": {"seconds": 3}}, "run.seconds", "unknown key"),
    ({"prototypes": ["prototype3"], "grid": {"pulse_rate_pps": 1.0, "shell.c_s": [1.0]}}, "grid.shell.c_s", "unknown swept key"),
    ({"prototypes": ["prototype3"], "grid": {"pulse_rate_pps": 1.0,
      "shell.inflation_coefficient_cm_per_s2": [30.0, 20000.0]}},
     "grid.shell.inflation_coefficient_cm_per_s2[1]", "got 20000 cm/s^2"),
    ({"prototypes": ["prototype3"], "grid": {"pulse_rate_pps": [1.0, 60.0]}}, "grid.pulse_rate_pps[1]", "(0, 50] pps"),
    ({"prototypes": ["prototype3"], "grid": {"hull.drag_coefficient": 1.0}}, "grid", "exactly one crank drive"),
    ({"prototypes": ["prototype3"], "grid": {"pulse_rate_pps": 1.0, "crank_speed_rad_per_s": 3.0}}, "grid",
     "exactly one crank drive"),
    ({"prototypes": ["prototype3"], "grid": {"pulse_rate_pps": {"start": 1.0, "stop": 0.5, "step": 0.1}}},
     "grid.pulse_rate_pps.stop", ">= start"),
    ({"prototypes": ["prototype3"], "grid": {"pulse_rate_pps": {"start": 1.0, "stop": 2.0}}},
     "grid.pulse_rate_pps", "exactly one of step or num"),
    ({"prototypes": ["nope"], "grid": {"pulse_rate_pps": 1.0}}, "prototypes[0]", "nope"),
    ({"prototypes": ["prototype3"], "grid": {"pulse_rate_pps": 1.0}, "run": {"metrics": ["speed"]}},
     "run.metrics[0]", "unknown metric"),
    ({"prototypes": ["prototype3"], "grid": {"pulse_rate_pps": 1.0}, "run": {"duration_s": -1.0}},
     "run.duration_s", "must lie in"),
    ({"prototypes": ["prototype3"], "grid": {"pulse_rate_pps": 1.0},
      "sample": {"n": 4, "ranges": {"hull.drag_coefficient": [1.5, 0.5]}}},
     "sample.ranges.hull.drag_coefficient", "low < high"),
    ({"prototypes": ["prototype3"], "grid": {"pulse_rate_pps": 1.0, "hull.drag_coefficient": 1.0},
      "sample": {"n": 4, "ranges": {"hull.drag_coefficient": [0.5, 1.5]}}},
     "sample.ranges.hull.drag_coefficient", "also a [grid] key"),
    ({"prototypes": ["prototype3"], "grid": {"pulse_rate_pps": 1.0},
      "sample": {"n": 4, "method": "lhs", "ranges": {"hull.drag_coefficient": [0.5, 1.5]}}},
     "sample.method", "sobol"),
])
def test_spec_errors_name_the_dotted_key(data, key, text):
    with pytest.raises(ParameterError) as err:
        sweep.spec_from_mapping(data)
    assert err.value.key == key
    assert text in str(err.value)


def test_plan_errors_for_combinations_outside_the_prototype():
    """C_s up to the geometric limit of P3's sections is allowed, beyond it the plan refuses."""
    p = load_prototype("prototype3")
    cs_max = p.geometric_limit / (2 * p.crank_length)
    ok = spec({"pulse_rate_pps": 1.0, "shell.stretch_coefficient": [0.5, 0.999 * cs_max]})
    sweep.plan_sweep(ok)
    bad = spec({"pulse_rate_pps": 1.0, "shell.stretch_coefficient": [0.5, 1.01 * cs_max]})
    with pytest.raises(ParameterError, match="geometric limit") as err:
        sweep.plan_sweep(bad)
    assert err.value.key == "shell.stretch_coefficient"
    fast = sweep.spec_from_mapping({"prototypes": ["prototype3"], "run": {"physics_dt_s": 0.005},
                                    "grid": {"crank_speed_rad_per_s": [3.0, 70.0]}})
    with pytest.raises(ParameterError, match="70 rad/s") as err:
        sweep.plan_sweep(fast)
    assert err.value.key == "grid.crank_speed_rad_per_s"
    with pytest.raises(ParameterError) as err:
        sweep.plan_sweep(ok, chunk_size=0)
    assert err.value.key == "chunk_size"
    with pytest.raises(ParameterError) as err:
        sweep.run_sweep(ok, nthread=0, progress=False)
    assert err.value.key == "nthread"


def test_load_spec_reads_toml_and_the_shipped_example(tmp_path):
    from pathlib import Path

    example = Path(__file__).resolve().parents[1] / "eval" / "sweeps" / "p3_pulse_rate_x_ve.toml"
    s = sweep.load_spec(example)
    assert s.n_runs == len(s.prototypes) * np.prod([a.values.size for a in s.grid]) > 100
    atlas = sweep.load_spec(example.parent / "atlas_p3_4d.toml")
    assert atlas.n_runs == 40 ** 4
    assert atlas.keys == ("jet.nozzle_area_mm2", "pulse_rate_pps", "shell.inflation_coefficient_cm_per_s2",
                          "shell.stretch_coefficient")
    # Unquoted dotted keys are TOML sub-tables: read as the same dotted key.
    f = tmp_path / "dotted.toml"
    f.write_text("prototypes = ['prototype3']\n[grid]\npulse_rate_pps = 1.0\n"
                 "hull.drag_coefficient = [0.8, 1.2]\njet.nozzle_area_mm2 = {start = 100.0, stop = 200.0, num = 3}\n")
    d = sweep.load_spec(f)
    assert d.keys == ("pulse_rate_pps", "hull.drag_coefficient", "jet.nozzle_area_mm2") and d.n_runs == 6
    f = tmp_path / "bad.toml"
    f.write_text("prototypes = ['prototype3']\n[grid]\npulse_rate_pps = [1.0, true]\n")
    with pytest.raises(ParameterError) as err:
        sweep.load_spec(f)
    assert err.value.key == "grid.pulse_rate_pps[1]"
    f.write_text("prototypes = [")
    with pytest.raises(ParameterError, match="not valid TOML"):
        sweep.load_spec(f)


# -- output folder, resume, fingerprint -----------------------------------------------------
def test_resume_recomputes_only_missing_chunks_and_never_mixes_specs(tmp_path, monkeypatch):
    s = spec({"pulse_rate_pps": [0.5, 1.0, 1.5, 2.0, 2.5]}, seconds=0.5)
    out = tmp_path / "sweep"
    first = sweep.run_sweep(s, out, chunk_size=2, progress=False)
    files = sorted((out / "chunks").glob("chunk-*.parquet"))
    assert [f.name for f in files] == ["chunk-000000.parquet", "chunk-000001.parquet", "chunk-000002.parquet"]
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "complete" and manifest["n_runs"] == 5 and manifest["n_chunks"] == 3
    files[1].unlink()
    ran = []
    real = sweep.run_chunk
    monkeypatch.setattr(sweep, "run_chunk", lambda task: ran.append(task.index) or real(task))
    with pytest.raises(ParameterError, match="--resume"):
        sweep.run_sweep(s, out, chunk_size=2, progress=False)
    again = sweep.run_sweep(s, out, chunk_size=2, progress=False, resume=True)
    assert ran == [1]
    assert again.equals(first)
    assert sweep.load_results(out).equals(first)
    # Nothing left to do: resuming again runs nothing.
    ran.clear()
    sweep.run_sweep(s, out, chunk_size=2, progress=False, resume=True)
    assert ran == []
    # A changed spec or chunking is refused, never mixed in.
    other = spec({"pulse_rate_pps": [0.5, 1.0, 1.5, 2.0, 2.6]}, seconds=0.5)
    for changed, size in ((other, 2), (s, 3)):
        with pytest.raises(ParameterError, match="different spec") as err:
            sweep.run_sweep(changed, out, chunk_size=size, progress=False, resume=True)
        assert err.value.key == "out"
    assert ran == []
    # A chunk file from another sweep dropped into the folder is detected.
    other_out = tmp_path / "other"
    sweep.run_sweep(other, other_out, chunk_size=2, progress=False)
    files[1].unlink()
    (other_out / "chunks" / "chunk-000001.parquet").rename(files[1])
    with pytest.raises(ParameterError, match="different spec"):
        sweep.run_sweep(s, out, chunk_size=2, progress=False, resume=True)


def test_an_interrupted_sweep_keeps_its_finished_chunks(tmp_path, monkeypatch):
    s = spec({"pulse_rate_pps": [0.5, 1.0, 1.5, 2.0]}, seconds=0.3)
    out = tmp_path / "sweep"
    real = sweep.run_chunk

    def flaky(task):
        if task.index == 1:
            raise KeyboardInterrupt
        return real(task)

    monkeypatch.setattr(sweep, "run_chunk", flaky)
    with pytest.raises(KeyboardInterrupt):
        sweep.run_sweep(s, out, chunk_size=1, progress=False)
    assert [f.name for f in (out / "chunks").iterdir()] == ["chunk-000000.parquet"]
    m = json.loads((out / "manifest.json").read_text())
    assert (m["status"], m["chunks_done"], m["n_chunks"]) == ("interrupted", 1, 4)
    monkeypatch.setattr(sweep, "run_chunk", real)
    t = sweep.run_sweep(s, out, chunk_size=1, progress=False, resume=True)
    np.testing.assert_array_equal(col(t, "run_id"), [0, 1, 2, 3])
    ref = sweep.run_sweep(s, chunk_size=1, progress=False)
    assert t.equals(ref)


def test_progress_bar_counts_runs(capsys):
    s = spec({"pulse_rate_pps": [0.5, 1.0, 1.5]}, seconds=0.1)
    sweep.run_sweep(s, chunk_size=2, progress=True)
    err = capsys.readouterr().err
    assert "3/3" in err and "run" in err


def test_simulator_class_is_looked_up_in_one_place(monkeypatch):
    cls = sweep.batch_simulator_class()
    assert (cls.__module__, cls.__name__) == ("softjet_env.sim.many", "DataSimulator")  # "mujoco"
    monkeypatch.setattr(sweep, "SWEEP_BACKEND", "batch")
    cls = sweep.batch_simulator_class()
    assert (cls.__module__, cls.__name__) == ("softjet_env.sim.batched", "BatchSimulator")


def test_core_imports_do_not_import_ray():
    code = ("import sys, softjet_env, softjet_env.sim.sweep, softjet_env.cli.sweep, softjet_env.rl.ray_tune;"
            "import softjet_env.cli as c; c.build_parser();"
            "assert 'ray' not in sys.modules, 'ray imported'")
    subprocess.run([sys.executable, "-c", code], check=True)


# -- the CLI --------------------------------------------------------------------------------
def test_cli_sweep_writes_the_table_and_resumes(tmp_path, capsys):
    from softjet_env.cli import main

    f = tmp_path / "s.toml"
    f.write_text('prototypes = ["prototype3"]\n[run]\nduration_s = 0.4\n'
                 '[grid]\npulse_rate_pps = [0.5, 1.0, 1.5]\n"hull.drag_coefficient" = [0.8, 1.2]\n')
    out = tmp_path / "out"
    assert main(["sweep", str(f), "--out", str(out), "--chunk-size", "4", "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "6 runs" in text and str(out) in text
    t = sweep.load_results(out)
    assert t.num_rows == 6 and math.isclose(col(t, "duration_s")[0], 0.4)
    assert main(["sweep", str(f), "--out", str(out), "--no-progress", "--chunk-size", "4"]) == 2
    assert "--resume" in capsys.readouterr().err
    assert main(["sweep", str(f), "--out", str(out), "--chunk-size", "4", "--resume", "--no-progress"]) == 0
    f.write_text('prototypes = ["prototype3"]\n[grid]\npulse_rate_pps = [0.5, 70.0]\n')
    assert main(["sweep", str(f), "--out", str(tmp_path / "o2")]) == 2
    assert "grid.pulse_rate_pps[1]" in capsys.readouterr().err


def test_cli_sweep_help_gives_every_default(capsys):
    from softjet_env.cli import main

    with pytest.raises(SystemExit):
        main(["sweep", "--help"])
    text = capsys.readouterr().out
    for option in ("--ray", "--out", "--chunk-size", "--resume", "--nthread"):
        assert option in text
    from softjet_env.sim.sweep import DEFAULT_CHUNK_SIZE

    # every option with a default value shows it (flags and --ray say what their absence does)
    assert f"(default: {DEFAULT_CHUNK_SIZE})" in text and "(default: 1)" in text
    assert "without it" in text


def test_missing_ray_is_a_one_line_error_naming_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)
    s = spec({"pulse_rate_pps": [1.0]}, seconds=0.1)
    with pytest.raises(ImportError, match=r"softjet-env\[ray\]"):
        sweep.run_sweep(s, progress=False, ray="local")


def test_missing_ray_tune_is_a_one_line_error_naming_the_extra(monkeypatch):
    from softjet_env.rl import ray_tune

    monkeypatch.setitem(sys.modules, "ray.tune", None)
    with pytest.raises(ImportError, match=r"softjet-env\[ray\]"):
        ray_tune.tune_space(ray_tune.PPO_SPACE)


def test_tune_without_the_train_extra_is_a_one_line_error(monkeypatch, tmp_path):
    from softjet_env.rl import ray_tune

    cfg = tmp_path / "ppo_tiny.yaml"
    cfg.write_text("SoftJet-v0:\n  n_timesteps: 64\n  policy: 'MlpPolicy'\n")
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)
    with pytest.raises(ImportError, match=r"softjet-env\[train\]"):
        ray_tune.tune_ppo(cfg, tmp_path / "o", num_trials=1, max_steps=10)
    assert not (tmp_path / "o").exists()


def test_the_physics_step_is_a_group_key():
    s = sweep.spec_from_mapping({"prototypes": ["prototype3"], "run": {"duration_s": 0.3},
                                 "grid": {"physics_dt_s": [1e-3, 5e-4], "pulse_rate_pps": [1.0, 2.0]}})
    plan = sweep.plan_sweep(s)
    assert plan.group_dt == [1e-3, 5e-4] and [ids.tolist() for _, ids in plan.chunks] == [[0, 1], [2, 3]]
    assert [plan.task(i).n_steps for i in range(2)] == [300, 600]
    t = sweep.run_sweep(s, progress=False)
    p = load_prototype("prototype3")
    for g, dt in enumerate((1e-3, 5e-4)):
        x, _, _, _ = pp.run_batch(p, p.omega_for_pulse_rate(np.array([1.0, 2.0])), 0.3, physics_dt=dt)
        np.testing.assert_array_equal(col(t, "final_distance_m")[2 * g:2 * g + 2], x)
    np.testing.assert_array_equal(col(t, "duration_s"), 0.3)
    # Halving the step changes the distance by a small amount only (the integrator converges).
    d = col(t, "final_distance_m")
    np.testing.assert_allclose(d[:2], d[2:], rtol=0.02)
