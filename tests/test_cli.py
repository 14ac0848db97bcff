"""The softjet command line: info, export-xml, record, errors."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
from subprocess_env import package_pythonpath

from softjet_env.cli import main

ROOT = Path(__file__).resolve().parent.parent


def test_info_json_prints_the_figures(capsys):
    assert main(["info", "prototype3", "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["max_ejected_volume_mL"] == pytest.approx(120.0, rel=1e-9)  # the calibration target
    eps_max = 2 * s["stretch_coefficient_C_s"] * s["crank_length_m"]
    t_refill = math.sqrt(eps_max / s["inflation_coefficient_V_e_m_per_s2"])
    assert s["refill_time_s"] == pytest.approx(t_refill, rel=1e-12)
    assert s["f_sync_pps"] == pytest.approx(1 / (2 * t_refill), rel=1e-12)
    assert s["V_max_mL"] == pytest.approx(330.0)
    assert s["n_sections"] == 4


def test_info_text_and_module_entry_point():
    out = subprocess.run([sys.executable, "-m", "softjet_env", "info", "prototype1"],
                         capture_output=True, text=True, check=True).stdout
    assert "f_sync" in out and "59.00 mL" in out


def test_unknown_prototype_is_a_clean_error(capsys):
    assert main(["info", "prototype9"]) == 2
    err = capsys.readouterr().err
    assert "prototype" in err and "Traceback" not in err


def test_export_xml_opens_in_mujoco(tmp_path):
    out = tmp_path / "p2.xml"
    assert main(["export-xml", "prototype2", "--out", str(out)]) == 0
    m = mujoco.MjModel.from_xml_path(str(out))
    assert m.nv == 1 and m.dof_armature[0] == pytest.approx(0.146)


def test_record_writes_a_gif(tmp_path, headless_gl):
    pytest.importorskip("imageio")
    out = tmp_path / "run.gif"
    code = main(["record", "--out", str(out), "--seconds", "0.3", "--width", "96", "--height", "64",
                 "--fps", "10"])
    assert code == 0 and out.stat().st_size > 1000
    import imageio.v2 as imageio

    frames = imageio.mimread(out)
    assert len(frames) >= 3 and np.asarray(frames[0]).shape[:2] == (64, 96)
    assert not list(tmp_path.glob(".*tmp*"))  # written atomically: no temporary left behind


# -- every option documented; errors as one line --------------------------------------------------------
def _subparsers():
    import argparse

    from softjet_env.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices


def test_every_command_is_listed_and_every_option_has_help_with_its_default():
    import argparse

    cmds = _subparsers()
    assert set(cmds) == {"info", "export-xml", "calibrate-tables", "record", "profile", "reproduce",
                         "calibrate-branch", "calibrate", "identify", "train", "evaluate", "sweep", "optimize", "export", "curves",
                         "verify"}
    for name, p in cmds.items():
        text = " ".join(p.format_help().split())
        for a in p._actions:
            if isinstance(a, argparse._HelpAction):
                continue
            assert a.help and a.help.strip(), f"softjet {name} {a.dest}: no help text"
            if a.option_strings and a.default is not None and a.default is not False:
                assert f"(default: {a.default})" in text, f"softjet {name} {a.option_strings[0]}: default not shown"


def test_help_of_softjet_and_of_every_command_prints(capsys, tmp_path):
    for argv in [["--help"]] + [[name, "--help"] for name in _subparsers()]:
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 0, argv
        assert "usage: softjet" in capsys.readouterr().out
    # From outside the checkout, so that under `make test` the installed wheel is what runs.
    out = subprocess.run([sys.executable, "-m", "softjet_env", "--help"], capture_output=True, text=True,
                         cwd=tmp_path, check=True, env={**os.environ, "PYTHONPATH": package_pythonpath()}).stdout
    assert "calibrate-branch" in out and "with 95% intervals" in out


def test_parameter_errors_are_one_line_with_the_command_name(capsys):
    assert main(["info", "prototype9"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("softjet info: error: ") and err.count("\n") == 1


@pytest.mark.parametrize("width", ["0", "-5", "100000"])
def test_record_refuses_bad_sizes_before_writing_anything(tmp_path, monkeypatch, capsys, width):
    monkeypatch.chdir(tmp_path)
    assert main(["record", "--out", "x.mp4", "--width", width, "--seconds", "0.1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("softjet record: error: width: must be an integer in [16, 4096] pixels")
    assert width in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []  # no 0-byte file, no temporary


def test_record_leaves_no_file_when_the_video_writer_fails(tmp_path, monkeypatch, capsys):
    imageio = pytest.importorskip("imageio.v2")

    def broken(path, frames, **kw):
        with open(path, "wb") as f:
            f.write(b"\x00" * 10)  # a partial file, then the encoder dies
        raise OSError("ffmpeg: encoder exited with status 1")

    monkeypatch.setattr(imageio, "mimsave", broken)
    monkeypatch.chdir(tmp_path)
    try:
        code = main(["record", "--out", "run.gif", "--seconds", "0.1", "--width", "32", "--height", "32"])
    except Exception as exc:  # pragma: no cover - no headless GL here
        pytest.skip(f"no headless OpenGL: {exc}")
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith("softjet record: error: cannot write run.gif: ffmpeg: encoder exited")
    assert list(tmp_path.iterdir()) == []


def test_rl_commands_without_the_train_extra_say_which_extra_to_install(tmp_path):
    # A fresh interpreter in which stable_baselines3 cannot be imported (as without the extra).
    code = ("import sys; sys.modules['stable_baselines3'] = None\n"
            "from softjet_env.cli import main\n"
            "sys.exit(main(sys.argv[1:]))\n")
    # (softjet evaluate of a shipped policy runs without it, on the exported .npz: tests/test_export.py
    # checks that, and that evaluating a zip with no export beside it gives this same message)
    for argv in (["export", "--policy", "ppo_cruise", "--out", "x"], ["train", "--config", "ppo_cruise"]):
        r = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True,
                           cwd=tmp_path, env={**os.environ, "PYTHONPATH": package_pythonpath()})
        assert r.returncode == 2, r.stderr
        assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
        assert r.stderr.startswith(f"softjet {argv[0]}: error: this command needs the train extra")
        assert "pip install torch==2.13.0" in r.stderr and 'pip install "softjet-env[train]"' in r.stderr
    assert list(tmp_path.iterdir()) == []


def test_optimize_without_cma_says_which_extra_to_install(tmp_path):
    # sys.modules['cma'] = None makes `import cma` raise ModuleNotFoundError, as without the extra.
    code = ("import sys; sys.modules['cma'] = None\n"
            "from softjet_env.cli import main\n"
            "sys.exit(main(sys.argv[1:]))\n")
    r = subprocess.run([sys.executable, "-c", code, "optimize", "--iterations", "1"], capture_output=True,
                       text=True, cwd=tmp_path, env={**os.environ, "PYTHONPATH": package_pythonpath()})
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert r.stderr.startswith("softjet optimize: error: this command needs the optimize extra (cma is not installed)")
    assert 'pip install "softjet-env[optimize]"' in r.stderr
    assert list(tmp_path.iterdir()) == []


def test_export_without_onnx_says_which_extra_to_install_and_writes_nothing(tmp_path):
    code = ("import sys; sys.modules['onnx'] = None; sys.modules['onnxruntime'] = None\n"
            "from softjet_env.cli import main\n"
            "sys.exit(main(sys.argv[1:]))\n")
    r = subprocess.run([sys.executable, "-c", code, "export", "--policy", "ppo_cruise", "--out", "p"],
                       capture_output=True, text=True, cwd=tmp_path, env={**os.environ, "PYTHONPATH": package_pythonpath()})
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert r.stderr.startswith("softjet export: error: this command needs the export extra (onnx is not installed)")
    assert list(tmp_path.iterdir()) == []
