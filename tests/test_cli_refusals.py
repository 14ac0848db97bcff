"""Issue 23, the sweep / paper / media commands: every mistake is one line (exit 2) before any work.

Each case asserts the exit status and the first line of the message. CI runs as root, for whom
permission bits do not forbid writing: "unwritable" uses paths nobody can write (under /proc,
under an existing file). Nothing is written outside tmp_path.
"""

from __future__ import annotations

import errno
import json
import os
import socket
import subprocess
import sys
import time

import pytest
from subprocess_env import package_pythonpath

from softjet_env.cli import main
from softjet_env.errors import ParameterError

SPEC = 'prototypes = ["prototype3"]\n[run]\nduration_s = 0.3\n[grid]\npulse_rate_pps = [0.5, 1.0, 1.5]\n'


def first_line(capsys) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return err.splitlines()[0] if err else ""


@pytest.fixture
def no_work(monkeypatch):
    """Fail the test if a command starts its simulation (the refusal must come first)."""
    from softjet_env.cli import paper as paper_commands
    from softjet_env.cli import sweep as sweep_commands
    from softjet_env.sim import sweep

    def work(*a, **k):
        raise AssertionError("the command started its work before refusing")

    # the names the commands call (imported at their modules' top)
    monkeypatch.setattr(paper_commands, "profile", work)
    monkeypatch.setattr(paper_commands, "calibrate_branch", work)
    monkeypatch.setattr(paper_commands, "reproduce", work)
    monkeypatch.setattr(sweep, "run_chunk", work)
    monkeypatch.setattr(sweep_commands, "plan_sweep", work)
    import gymnasium

    monkeypatch.setattr(gymnasium, "make", work)


def bad_paths(tmp_path, name: str) -> dict[str, str]:
    """An output path under a file, one under /proc (nobody can write there) and an existing folder."""
    (tmp_path / "file").write_text("x")
    (tmp_path / "dir").mkdir()
    return {"under a file": str(tmp_path / "file" / name), "in /proc": f"/proc/softjet-no/{name}",
            "a folder": str(tmp_path / "dir")}


def bad_file_paths(tmp_path, name: str) -> dict[str, tuple[str, str]]:
    """:func:`bad_paths` for an output *file*, each with the message the one check gives for it."""
    paths = bad_paths(tmp_path, name)
    return {
        "under a file": (paths["under a file"], f"cannot write '{paths['under a file']}':"
                                                f" '{tmp_path / 'file'}' is a file, not a folder"),
        "in /proc": (paths["in /proc"], f"cannot write '/proc/softjet-no/{name}': folder '/proc' is not writable"),
        "a folder": (paths["a folder"], f"'{paths['a folder']}' is a folder; give a file name"),
    }


# -- softjet sweep ---------------------------------------------------------------------------
SPELLINGS = {
    "quoted beside unquoted": '"jet.nozzle_area_mm2" = [80.0, 100.0]\njet.nozzle_area_mm2 = [90.0]\n',
    "quoted beside a sub-table": '"jet.nozzle_area_mm2" = [80.0, 100.0]\njet = {nozzle_area_mm2 = [90.0]}\n',
}


@pytest.mark.parametrize("entries", SPELLINGS.values(), ids=SPELLINGS.keys())
def test_sweep_refuses_one_key_in_two_spellings(tmp_path, capsys, entries, no_work):
    f = tmp_path / "s.toml"
    f.write_text('prototypes = ["prototype3"]\n[grid]\npulse_rate_pps = [1.0]\n' + entries)
    assert main(["sweep", str(f), "--out", str(tmp_path / "o")]) == 2
    assert first_line(capsys) == ("softjet sweep: error: grid.jet.nozzle_area_mm2: is given twice (quoted and"
                                  " unquoted, or in a sub-table); one key, one axis: give it once")
    assert not (tmp_path / "o").exists()


def test_sweep_refuses_a_sample_range_in_two_spellings(tmp_path):
    from softjet_env.sim import sweep

    f = tmp_path / "s.toml"
    f.write_text('prototypes = ["prototype3"]\n[grid]\npulse_rate_pps = [1.0]\n[sample]\nn = 2\n'
                 '[sample.ranges]\n"hull.drag_coefficient" = [0.6, 1.4]\n[sample.ranges.hull]\n'
                 'drag_coefficient = [0.7, 1.2]\n')
    with pytest.raises(ParameterError) as err:
        sweep.load_spec(f)
    assert err.value.key == "sample.ranges.hull.drag_coefficient"
    assert "is given twice" in str(err.value)


def test_sweep_refuses_a_spec_that_is_not_utf8(tmp_path, capsys, no_work):
    f = tmp_path / "s.toml"
    f.write_bytes(SPEC.replace("prototype3", "prototype\xe9").encode("latin-1"))
    assert main(["sweep", str(f), "--out", str(tmp_path / "o")]) == 2
    assert first_line(capsys) == (f"softjet sweep: error: spec: {f}: not UTF-8 text (byte 24: b'\\xe9');"
                                  " save the spec as UTF-8")
    f.write_bytes(b"\xef\xbb\xbf" + SPEC.encode())  # a byte-order mark is fine
    from softjet_env.sim import sweep

    assert sweep.load_spec(f).n_runs == 3


def test_sweep_refuses_a_grid_too_large_to_plan_without_building_it(tmp_path, capsys, no_work):
    f = tmp_path / "s.toml"
    f.write_text('prototypes = ["prototype3"]\n[grid]\npulse_rate_pps = {start = 0.5, stop = 2.0, num = 1000}\n'
                 '"shell.stretch_coefficient" = {start = 0.2, stop = 0.3, num = 1000}\n'
                 '"hull.drag_coefficient" = {start = 0.5, stop = 1.5, num = 1000}\n'
                 '"hull.added_mass_g" = {start = 10, stop = 50, num = 1000}\n')
    t0 = time.perf_counter()
    assert main(["sweep", str(f), "--out", str(tmp_path / "o")]) == 2
    assert time.perf_counter() - t0 < 5.0
    assert first_line(capsys) == (
        "softjet sweep: error: grid: 1,000,000,000,000 runs (1 prototypes x 1000 pulse_rate_pps x 1000"
        " shell.stretch_coefficient x 1000 hull.drag_coefficient x 1000 hull.added_mass_g): more than the"
        " 10,000,000 runs one sweep plans (docs/SCALING.md); split it into several specs")
    # One axis of 1.5e12 values is refused before its values are made.
    f.write_text('prototypes = ["prototype3"]\n[grid]\npulse_rate_pps = {start = 0.5, stop = 2.0, step = 1e-12}\n')
    assert main(["sweep", str(f), "--out", str(tmp_path / "o")]) == 2
    assert first_line(capsys) == ("softjet sweep: error: grid.pulse_rate_pps: 1,500,000,000,001 values: more than the"
                                  " 10,000,000 runs one sweep plans (docs/SCALING.md); split it into several specs")
    assert not (tmp_path / "o").exists()


def test_sweep_at_the_bound_is_counted_not_refused():
    from softjet_env.sim import sweep

    s = sweep.spec_from_mapping({"prototypes": ["prototype3"], "grid": {
        "pulse_rate_pps": {"start": 0.5, "stop": 2.0, "num": 1000},
        "hull.drag_coefficient": {"start": 0.5, "stop": 1.5, "num": sweep.MAX_RUNS // 1000}}})
    assert s.n_runs == sweep.MAX_RUNS == 10_000_000


@pytest.mark.parametrize("case", ["under a file", "in /proc", "a file"])
def test_sweep_out_is_checked_before_the_spec_is_read(tmp_path, capsys, case, no_work):
    paths = bad_paths(tmp_path, "o")
    paths["a file"] = str(tmp_path / "file")
    f = tmp_path / "s.toml"
    f.write_text(SPEC)
    assert main(["sweep", str(f), "--out", paths[case]]) == 2
    line = first_line(capsys)
    expected = {"under a file": f"--out: cannot write '{paths[case]}': '{tmp_path / 'file'}' is a file, not a folder",
                "in /proc": "--out: cannot write '/proc/softjet-no/o': folder '/proc' is not writable",
                "a file": f"--out: '{paths[case]}' is a file, not a folder"}[case]
    assert line == f"softjet sweep: error: {expected}"


def test_sweep_csv_is_checked_before_the_spec_is_read(tmp_path, capsys, no_work):
    (tmp_path / "o" / "results.csv").mkdir(parents=True)
    assert main(["sweep", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "o"), "--csv"]) == 2
    assert first_line(capsys) == (f"softjet sweep: error: --csv: '{tmp_path}/o/results.csv' is a folder;"
                                  " give a file name")


def test_sweep_refuses_an_out_folder_of_unrelated_files_even_with_resume(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text(SPEC)
    out = tmp_path / "o"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    for extra in ([], ["--resume"]):
        assert main(["sweep", str(f), "--out", str(out), "--no-progress", *extra]) == 2
        assert first_line(capsys) == (f"softjet sweep: error: out: folder '{out}' is not empty (notes.txt) and"
                                      " holds no sweep (no manifest.json); give a new or empty folder")
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]  # nothing written beside them
    # An empty folder is fine, and --resume keeps working on the sweep's own folder.
    (out / "notes.txt").unlink()
    assert main(["sweep", str(f), "--out", str(out), "--no-progress", "--chunk-size", "2"]) == 0
    assert main(["sweep", str(f), "--out", str(out), "--no-progress", "--chunk-size", "2", "--resume"]) == 0
    assert json.loads((out / "manifest.json").read_text())["status"] == "complete"


def test_sweep_progress_moves_within_a_chunk():
    from softjet_env.sim import sweep

    s = sweep.spec_from_mapping({"prototypes": ["prototype3"], "run": {"duration_s": 1.0},
                                 "grid": {"pulse_rate_pps": [0.5, 1.0, 1.5]}})
    seen = []
    sweep.run_sweep(s, chunk_size=3, progress=lambda done, total: seen.append((done, total)))
    # One chunk of 3 runs, 1000 physics steps in calls of 250: the bar moves four times in it.
    assert seen == [(0.75, 3), (1.5, 3), (2.25, 3), (3.0, 3)]
    seen.clear()
    sweep.run_sweep(s, chunk_size=2, progress=lambda done, total: seen.append(done))
    assert seen == [0.5, 1.0, 1.5, 2.0, 2.25, 2.5, 2.75, 3.0]


def test_load_results_refuses_a_complete_sweep_that_misses_a_chunk(tmp_path):
    from softjet_env.sim import sweep

    s = sweep.spec_from_mapping({"prototypes": ["prototype3"], "run": {"duration_s": 0.3},
                                 "grid": {"pulse_rate_pps": [0.5, 1.0, 1.5, 2.0, 2.5]}})
    out = tmp_path / "o"
    assert sweep.run_sweep(s, out, chunk_size=2, progress=False).num_rows == 5
    (out / "chunks" / "chunk-000001.parquet").unlink()
    with pytest.raises(ParameterError) as err:
        sweep.load_results(out)
    assert str(err.value) == (f"out: {out} is a complete sweep of 3 chunks but chunks/chunk-000001.parquet is"
                              " missing; run the sweep again with --resume to recompute it")
    (out / "chunks" / "chunk-000002.parquet").unlink()
    with pytest.raises(ParameterError, match=r"chunk-000001.parquet and 1 more is missing"):
        sweep.load_results(out)
    # --resume recomputes them and the table is whole again.
    assert sweep.run_sweep(s, out, chunk_size=2, progress=False, resume=True).num_rows == 5


def test_an_unreachable_ray_address_fails_in_seconds_and_leaves_no_running_manifest(tmp_path):
    pytest.importorskip("ray")
    with socket.socket() as s:  # a port on the loopback where nothing listens
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    f = tmp_path / "s.toml"
    f.write_text(SPEC)
    out = tmp_path / "o"
    # A fresh interpreter: a Ray runtime another test left initialized here would be reused.
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "softjet_env", "sweep", str(f), "--out", str(out), "--ray",
                        f"127.0.0.1:{port}", "--no-progress"], capture_output=True, text=True, timeout=120,
                       cwd=tmp_path, env={**os.environ, "PYTHONPATH": package_pythonpath()})
    elapsed = time.perf_counter() - t0
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr
    assert r.stderr.splitlines()[0] == (
        f"softjet sweep: error: ray: no Ray cluster answers at '127.0.0.1:{port}' (Connection refused, waited at"
        " most 5 s); start one (`ray start --head`) or use 'local'")
    assert elapsed < 30.0  # the interpreter and `import ray` included; ray.init alone retried for minutes
    assert not (out / "manifest.json").exists()


def test_a_malformed_ray_address_is_refused_with_the_allowed_form():
    pytest.importorskip("ray")
    from softjet_env.sim import sweep

    with pytest.raises(ParameterError) as err:
        sweep.connect_ray("127.0.0.1")
    assert str(err.value) == "ray: expected 'local', 'auto', HOST:PORT or ray://HOST:PORT, got '127.0.0.1'"


# -- softjet profile, calibrate-branch, reproduce ---------------------------------------------
@pytest.mark.parametrize(("freqs", "message"), [
    ("", "--freqs: expected START:STOP:STEP or f1,f2,... in pps, got ''"),
    (" ", "--freqs: expected START:STOP:STEP or f1,f2,... in pps, got ''"),
    ("1,,2", "--freqs: expected START:STOP:STEP or f1,f2,... in pps, got '1,,2'"),
    ("1,2,", "--freqs: expected START:STOP:STEP or f1,f2,... in pps, got '1,2,'"),
    ("1:3:", "--freqs: expected START:STOP:STEP or f1,f2,... in pps, got '1:3:'"),
    (":", "--freqs: expected START:STOP:STEP or f1,f2,... in pps, got ':'"),
    ("0.1:3:1e-12", "--freqs.step: 1e-12 pps makes 2.9e+12 frequencies from 0.1 to 3.0; at most 10000"
                    " (one batch of vehicles)"),
])
@pytest.mark.parametrize("command", ["profile", "calibrate-branch"])
def test_empty_or_malformed_frequency_ranges_are_refused(capsys, freqs, message, command, no_work):
    extra = ["--range", "0.9:1.5", "--branch", "rising"] if command == "calibrate-branch" else []
    assert main([command, "prototype3", "--freqs", freqs, *extra]) == 2
    assert first_line(capsys) == f"softjet {command}: error: {message}"


@pytest.mark.parametrize(("option", "name", "suffix"), [("--plot", "p.png", ".png"), ("--csv", "p.csv", ".csv")])
def test_profile_output_files_are_checked_before_the_runs(tmp_path, capsys, option, name, suffix, no_work):
    for path, message in bad_file_paths(tmp_path, name).values():
        assert main(["profile", "prototype3", option, path]) == 2
        assert first_line(capsys) == f"softjet profile: error: {option}: {message}"
    assert main(["profile", "prototype3", option, str(tmp_path / "p.txt")]) == 2
    assert first_line(capsys) == f"softjet profile: error: {option}: '{tmp_path / 'p.txt'}' must end in {suffix}"


def test_profile_plot_refuses_a_folder_where_its_json_goes(tmp_path, capsys, no_work):
    (tmp_path / "p.json").mkdir()
    assert main(["profile", "prototype3", "--plot", str(tmp_path / "p.png")]) == 2
    assert first_line(capsys) == f"softjet profile: error: --plot: '{tmp_path / 'p.json'}' is a folder; give a file name"


def test_calibrate_branch_out_is_checked_before_the_search(tmp_path, capsys, no_work):
    (tmp_path / "file").write_text("x")
    argv = ["calibrate-branch", "prototype3", "--range", "0.9:1.5", "--branch", "rising", "--out"]
    assert main([*argv, str(tmp_path / "file" / "p.toml")]) == 2
    assert first_line(capsys) == (f"softjet calibrate-branch: error: --out: cannot write '{tmp_path}/file/p.toml':"
                                  f" '{tmp_path}/file' is a file, not a folder")
    assert main([*argv, str(tmp_path / "p.txt")]) == 2
    assert first_line(capsys) == f"softjet calibrate-branch: error: --out: '{tmp_path}/p.txt' must end in .toml"


def test_reproduce_refuses_an_unwritable_or_file_out_before_any_figure(tmp_path, capsys, monkeypatch):
    from softjet_env.paper import figures

    monkeypatch.setattr(figures, "fig_rig_area", lambda *a, **k: pytest.fail("a figure was drawn"))
    (tmp_path / "file").write_text("x")
    assert main(["reproduce", "--out", "/proc/softjet-no/rep", "--quick", "--no-progress"]) == 2
    assert first_line(capsys) == ("softjet reproduce: error: --out: cannot write '/proc/softjet-no/rep':"
                                  " folder '/proc' is not writable")
    assert main(["reproduce", "--out", str(tmp_path / "file"), "--quick", "--no-progress"]) == 2
    assert first_line(capsys) == f"softjet reproduce: error: --out: '{tmp_path}/file' is a file, not a folder"


# -- softjet export-xml, calibrate, record ----------------------------------------------------
def test_export_xml_out_is_checked_before_the_model_is_built(tmp_path, capsys, monkeypatch):
    from softjet_env.cli import model as model_commands

    monkeypatch.setattr(model_commands, "build_mjcf", lambda *a, **k: pytest.fail("the model was built"))
    for path, message in bad_file_paths(tmp_path, "p.xml").values():
        assert main(["export-xml", "prototype3", "--out", path]) == 2
        assert first_line(capsys) == f"softjet export-xml: error: --out: {message}"
    assert main(["export-xml", "prototype3", "--out", str(tmp_path / "p.txt")]) == 2
    assert first_line(capsys) == f"softjet export-xml: error: --out: '{tmp_path}/p.txt' must end in .xml"
    # The default name in a folder that cannot take it.
    monkeypatch.chdir(tmp_path / "dir")
    (tmp_path / "dir" / "prototype3.xml").mkdir()
    assert main(["export-xml", "prototype3"]) == 2
    assert first_line(capsys) == "softjet export-xml: error: --out: 'prototype3.xml' is a folder; give a file name"


def test_calibrate_out_is_checked_before_the_data_is_read_or_fitted(tmp_path, capsys):
    (tmp_path / "file").write_text("x")
    argv = ["calibrate", "prototype3", "--data", str(tmp_path / "missing.csv"), "--out"]
    assert main([*argv, str(tmp_path / "file" / "f.toml")]) == 2
    assert first_line(capsys) == (f"softjet calibrate: error: --out: cannot write '{tmp_path}/file/f.toml':"
                                  f" '{tmp_path}/file' is a file, not a folder")
    assert main([*argv, str(tmp_path / "f.txt")]) == 2
    assert first_line(capsys) == f"softjet calibrate: error: --out: '{tmp_path}/f.txt' must end in .toml"


def test_identify_out_is_checked_before_the_traces_are_read(tmp_path, capsys):
    (tmp_path / "file").write_text("x")
    argv = ["identify", str(tmp_path / "missing.csv"), "--out"]
    assert main([*argv, str(tmp_path / "file" / "f.json")]) == 2
    assert first_line(capsys) == (f"softjet identify: error: --out: cannot write '{tmp_path}/file/f.json':"
                                  f" '{tmp_path}/file' is a file, not a folder")
    assert main([*argv, str(tmp_path / "f.txt")]) == 2
    assert first_line(capsys) == f"softjet identify: error: --out: '{tmp_path}/f.txt' must end in .json"
    assert main(["identify", str(tmp_path / "missing.csv")]) == 2
    assert first_line(capsys).startswith(f"softjet identify: error: {tmp_path}/missing.csv: cannot read")
    assert main(["identify", str(tmp_path / "missing.csv"), "--sigma", "x_m"]) == 2
    assert first_line(capsys) == "softjet identify: error: --sigma: expected NAME=VALUE[,NAME=VALUE...], got 'x_m'"


def test_record_out_is_checked_before_the_environment_is_built(tmp_path, capsys, no_work):
    for path, message in bad_file_paths(tmp_path, "v.mp4").values():
        assert main(["record", "--out", path, "--seconds", "0.1"]) == 2
        assert first_line(capsys) == f"softjet record: error: out: {message}"
    assert main(["record", "--out", str(tmp_path / "v.avi")]) == 2
    assert first_line(capsys) == f"softjet record: error: out: '{tmp_path}/v.avi' must end in .mp4 or .gif"


@pytest.mark.parametrize("command", ["record", "evaluate"])
def test_a_policy_of_another_environment_than_env_is_refused_before_any_work(tmp_path, capsys, no_work, command):
    out = ["--out", str(tmp_path / "v.mp4")] if command == "record" else []
    assert main([command, "--env", "SoftJet-v0", "--policy", "ppo_heading_residual", *out]) == 2
    line = first_line(capsys)
    assert line.startswith(f"softjet {command}: error: env: ") and line.endswith(
        "ppo_heading_residual is a SoftJet3D-v0 policy, not a SoftJet-v0 one"), line
    assert list(tmp_path.iterdir()) == []


# -- the backstop ------------------------------------------------------------------------------
def test_an_oserror_escaping_a_command_is_one_line(capsys, monkeypatch):
    from softjet_env.cli import model as model_commands

    def full_disk(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device", "/data/out.json")

    monkeypatch.setattr(model_commands, "load_prototype", full_disk)  # the name `softjet info` calls
    assert main(["info", "prototype3"]) == 2
    err = capsys.readouterr().err
    assert err == "softjet info: error: '/data/out.json': No space left on device\n"


def test_python_dash_m_softjet_env_cli_is_the_command(tmp_path):
    r = subprocess.run([sys.executable, "-m", "softjet_env.cli", "profile", "prototype3", "--freqs", ""],
                       capture_output=True, text=True, cwd=tmp_path, timeout=120,
                       env={**os.environ, "PYTHONPATH": package_pythonpath()})
    assert r.returncode == 2
    assert r.stderr == "softjet profile: error: --freqs: expected START:STOP:STEP or f1,f2,... in pps, got ''\n"
