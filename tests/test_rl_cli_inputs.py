"""Issue 23, the rl commands: every output path checked before the work, one-line refusals of files
a command does not take, evaluate's progress, optimize's budget, one --env-kwargs parser."""

from __future__ import annotations

import json
import shutil

import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("yaml")

from softjet_env.cli import main  # noqa: E402
from softjet_env.cli.rl import parse_env_kwargs  # noqa: E402
from softjet_env.resources import resource_dir  # noqa: E402
from softjet_env.rl import evaluation, optimize  # noqa: E402

POLICIES = resource_dir("policy")
QUICK = ["--episodes", "1", "--grid", "2", "--two-speed-grid", "2"]


def _first_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


@pytest.fixture
def no_work(monkeypatch):
    """Fail if a command gets as far as its work (the check must come first)."""
    def refuse(*a, **k):
        raise AssertionError("the work started before the output path was checked")

    monkeypatch.setattr(evaluation, "evaluate", refuse)
    monkeypatch.setattr(optimize, "optimize", refuse)
    from softjet_env.rl import curves, export, training

    monkeypatch.setattr(training, "train", refuse)
    monkeypatch.setattr(curves, "aggregate_curves", refuse)
    monkeypatch.setattr(export, "to_numpy_policy", refuse)


def _cases(tmp):
    f = tmp / "afile"
    return [
        (["evaluate", "--policy", "ppo_cruise", "--out", str(f)], f"softjet evaluate: error: --out: '{f}' is a file, not a folder"),
        (["evaluate", "--policy", "ppo_cruise", "--out", str(f / "sub")],
         f"softjet evaluate: error: --out: cannot write '{f / 'sub'}': '{f}' is a file, not a folder"),
        (["evaluate", "--policy", "ppo_cruise", "--out", "/proc/softjet"],
         "softjet evaluate: error: --out: cannot write '/proc/softjet': folder '/proc' is not writable"),
        (["evaluate", "--policy", "ppo_cruise", "--out", str(tmp), "--name", "a/b"],
         "softjet evaluate: error: --name: must be a plain file stem, got 'a/b'"),
        (["evaluate", "--policy", "ppo_track", "--out", str(f.parent / "res")],  # res/ppo_track.json is a folder
         f"softjet evaluate: error: --out: '{tmp / 'res' / 'ppo_track.json'}' is a folder; give a file name"),
        (["evaluate", "--policy", "ppo_cruise", "--video", str(tmp / "x.avi")],
         f"softjet evaluate: error: --video: '{tmp / 'x.avi'}' must end in .mp4 or .gif"),
        (["evaluate", "--policy", "ppo_cruise", "--video", str(f / "x.mp4")],
         f"softjet evaluate: error: --video: cannot write '{f / 'x.mp4'}': '{f}' is a file, not a folder"),
        (["export", "--policy", "ppo_cruise", "--out", str(f / "x")],
         f"softjet export: error: --out: cannot write '{f / 'x.npz'}': '{f}' is a file, not a folder"),
        (["export", "--policy", "ppo_cruise", "--out", "/proc/x", "--no-onnx"],
         "softjet export: error: --out: cannot write '/proc/x.npz': folder '/proc' is not writable"),
        (["optimize", "--out", str(f)], f"softjet optimize: error: --out: '{f}' is a file, not a folder"),
        (["optimize", "--out", str(tmp), "--name", "../x"], "softjet optimize: error: --name: must be a plain file stem, got '../x'"),
        (["curves", str(tmp), "--out", str(f)], f"softjet curves: error: --out: '{f}' is a file, not a folder"),
        (["curves", str(tmp), "--out", str(tmp), "--name", "a/b"], "softjet curves: error: --name: must be a plain file stem, got 'a/b'"),
        (["train", "--config", "ppo_cruise", "--out", str(f)], f"softjet train: error: --out: '{f}' is a file, not a folder"),
        (["train", "--config", "ppo_cruise", "--out", "/proc/run"],
         "softjet train: error: --out: cannot write '/proc/run': folder '/proc' is not writable"),
    ]


@pytest.mark.parametrize("i", range(15))
def test_bad_output_paths_are_refused_before_the_work(tmp_path, capsys, no_work, i):
    (tmp_path / "afile").write_text("x")
    (tmp_path / "res" / "ppo_track.json").mkdir(parents=True)
    argv, first = _cases(tmp_path)[i]
    assert main(argv) == 2
    assert _first_line(capsys) == first
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "res"]
    assert [p.name for p in (tmp_path / "res").iterdir()] == ["ppo_track.json"]


def test_export_refuses_what_it_does_not_take(tmp_path, capsys):
    npz, law = POLICIES / "ppo_cruise.npz", POLICIES / "optimized_cruise.json"
    truncated = tmp_path / "cut.npz"
    truncated.write_bytes(npz.read_bytes()[:20000])
    take = "export takes a stable-baselines3 model zip (or a shipped policy's name)"
    for policy, what in ((str(npz), f"{npz} is already a numpy export"),
                         ("optimized_cruise", f"{law} is an optimized law (softjet optimize), not a network"),
                         (str(truncated), f"{truncated} is already a numpy export")):
        assert main(["export", "--policy", policy, "--out", str(tmp_path / "x"), "--no-onnx"]) == 2
        assert _first_line(capsys) == f"softjet export: error: policy: {what}; {take}"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cut.npz"]


def test_a_truncated_numpy_policy_is_one_line(tmp_path, capsys):
    truncated = tmp_path / "cut.npz"
    truncated.write_bytes((POLICIES / "ppo_cruise.npz").read_bytes()[:20000])
    assert main(["evaluate", "--policy", str(truncated), "--task", "cruise", *QUICK]) == 2
    assert _first_line(capsys) == (f"softjet evaluate: error: policy: {truncated} is not a numpy policy file"
                                   " (truncated or not .npz: File is not a zip file)")


@pytest.mark.parametrize("out", ["folder/", "existing"])
def test_export_into_a_folder_writes_the_policy_stem_there(tmp_path, capsys, out):
    (tmp_path / "existing").mkdir()
    target = tmp_path / out  # (Path drops the trailing slash; the argument keeps it)
    assert main(["export", "--policy", "ppo_track", "--out", f"{tmp_path}/{out}", "--no-onnx", "--check", "20"]) == 0
    written = json.loads(capsys.readouterr().out)
    assert written == {"npz": str(target / "ppo_track.npz")}
    assert sorted(p.name for p in target.iterdir()) == ["ppo_track.npz"]
    assert not (tmp_path / f"{out.rstrip('/')}.npz").exists()
    from softjet_env.rl.numpy_policy import NumpyPolicy

    got, shipped = NumpyPolicy.load(target / "ppo_track.npz"), NumpyPolicy.load(POLICIES / "ppo_track.npz")
    assert [w.tolist() for w in got.weights] == [w.tolist() for w in shipped.weights]


def test_env_kwargs_parser_reads_numbers_bools_and_none():
    got = parse_env_kwargs(["a=1e6", "b=0.001", "c=true", "d=None", "e=[1e3, 2]", "f=cruise", "g=~", "h=3"])
    assert got == {"a": 1e6, "b": 0.001, "c": True, "d": None, "e": [1000.0, 2], "f": "cruise", "g": None, "h": 3}
    assert type(got["a"]) is float and type(got["h"]) is int


def test_env_kwargs_non_finite_is_refused(capsys, no_work):
    assert main(["optimize", "--env-kwargs", "episode_seconds=nan"]) == 2
    assert _first_line(capsys) == "softjet optimize: error: --env-kwargs: episode_seconds must be a finite number, got 'nan'"


def test_optimize_refuses_a_budget_above_the_bound_and_states_it(capsys, monkeypatch):
    assert main(["optimize", "--iterations", "10000000000"]) == 2
    assert _first_line(capsys) == (
        "softjet optimize: error: iterations: the budget is 120,000,000,011 vehicle episodes ((constant_grid +"
        " popsize x iterations) x vehicles) of 25 s = 3e+12 simulated s; at most 1.25e+06 s (50,000 25-s"
        " episodes, 3.5-10 h on 2 cores)")
    assert main(["optimize", "--popsize", "5000"]) == 2
    assert _first_line(capsys) == ("softjet optimize: error: popsize: popsize x vehicles = 5000 vehicles in one"
                                   " batch; at most 4096")
    # within the bound: the budget and the estimate from the timed constant grid, on stderr
    assert main(["optimize", "--iterations", "1", "--popsize", "2", "--constant-grid", "2", "--bins", "1",
                 "--no-progress-bar", "--env-kwargs", "episode_seconds=1e0"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err[0] == ("softjet optimize: budget: 4 vehicle episodes of 1 s (2 constant speeds, then 1 generations"
                      " of 2 candidates) x 1 vehicle(s)")
    assert err[1].startswith("softjet optimize: the constant grid took ") and "the 1 generations will take about" in err[1]


def test_evaluate_takes_a_shipped_optimized_law_by_name_and_shows_progress(tmp_path, capsys):
    assert main(["evaluate", "--policy", "optimized_cruise", *QUICK, "--json"]) == 0
    captured = capsys.readouterr()
    report = json.loads(captured.out)
    assert report["policy"] == str(POLICIES / "optimized_cruise.json") and report["task"] == "cruise"
    assert 6.0 < report["policy_result"]["distances_m"][0] < 6.5
    # the bar, on stderr: 2 constant speeds, 4 two-speed schedules and the law in one batch
    assert "evaluate: 7 vehicles x 25 s" in captured.err and "500/500" in captured.err
    assert main(["evaluate", "--policy", "optimized_cruise", *QUICK, "--json", "--no-progress",
                 "--env-kwargs", "episode_seconds=2e0"]) == 0
    captured = capsys.readouterr()
    assert captured.err == "" and json.loads(captured.out)["episode_seconds"] == 2.0


def test_unknown_policy_names_lists_the_shipped_laws_too(capsys):
    assert main(["evaluate", "--policy", "nope"]) == 2
    line = _first_line(capsys)
    assert line.startswith("softjet evaluate: error: policy: unknown policy 'nope'; shipped: ppo_cruise,")
    assert "optimized_cruise" in line


def test_copied_legacy_zip_with_pickle_still_exports(tmp_path, capsys):
    shutil.copy(POLICIES / "ppo_cruise.zip", tmp_path / "p.zip")
    assert main(["export", "--policy", str(tmp_path / "p.zip"), "--out", str(tmp_path / "p"), "--no-onnx",
                 "--check", "20"]) == 0
    capsys.readouterr()
    from softjet_env.rl.numpy_policy import NumpyPolicy

    exported, shipped = NumpyPolicy.load(tmp_path / "p.npz"), NumpyPolicy.load(POLICIES / "ppo_cruise.npz")
    assert exported.obs_mean.tolist() == shipped.obs_mean.tolist()
