"""``softjet verify`` (issue 27): the quick catalogue passes, its JSON and files, its refusals, and
the closed forms the cases use against independent ones written here."""

from __future__ import annotations

import contextlib
import io
import json
import math

import numpy as np
import pytest
from scipy.special import ellipk

from softjet_env.cli import main
from softjet_env.physics.free_hull import GRAVITY, FreeHull
from softjet_env.prototypes.prototype import load_prototype
from softjet_env.verification import cases
from softjet_env.verification.cases import CaseResult, pendulum_period

QUICK_CASES = {
    "acceleration_x", "acceleration_y", "acceleration_z", "munk_moment", "lamb_coefficients",
    "neutral_buoyancy", "pitch_period", "terminal_velocity", "ideal_fluid_energy", "ideal_fluid_impulse",
    "ideal_fluid_order", "pulsed_jet_efficiency", "energy_closure", "shrinking_added_mass", "eq9_reference",
}
CASE_KEYS = {"name", "checks", "source", "unit", "expected", "measured", "error", "tolerance", "relative",
             "native", "passed"}


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    """One `softjet verify --quick --json --out DIR` run (about 7 s): exit status, stdout, folder."""
    out = tmp_path_factory.mktemp("verify") / "out"
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        status = main(["verify", "--quick", "--json", "--out", str(out)])
    return status, stdout.getvalue(), out


def test_verify_quick_passes_every_case_and_writes_its_json_and_plots(quick_run):
    status, text, out = quick_run
    assert status == 0
    report = json.loads(text)
    assert report["schema"] == 1 and report["quick"] is True and report["passed"] is True
    assert report["n_cases"] == report["n_passed"] == len(QUICK_CASES)
    by_name = {c["name"]: c for c in report["cases"]}
    assert set(by_name) == QUICK_CASES
    for c in report["cases"]:
        assert set(c) == CASE_KEYS, c["name"]
        assert c["passed"] is True and abs(c["error"]) <= c["tolerance"], c["name"]
        assert all(math.isfinite(c[k]) for k in ("expected", "measured", "error", "tolerance"))
        assert c["source"] and c["checks"]
    assert json.loads((out / "verification.json").read_text()) == report
    pngs = {p.stem for p in out.glob("*.png")}
    assert pngs == {"neutral_buoyancy", "pitch_period", "terminal_velocity", "ideal_fluid_energy",
                    "shrinking_added_mass", "eq9_reference"}
    assert all((out / f"{n}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for n in pngs)


def test_the_two_columns_against_numbers_computed_here(quick_run):
    """This project: F / (M + m_a); plain MuJoCo: F / M (no added-mass acceleration), a sinking
    hull (no buoyancy) and no pitch pendulum."""
    by_name = {c["name"]: c for c in json.loads(quick_run[1])["cases"]}
    p = load_prototype("prototype1")
    hull = FreeHull.from_prototype(p, cb_offset=0.0)
    mass = p.mass + 1000.0 * p.v_max
    for axis, m_a in zip("xyz", hull.added_mass[:3], strict=True):
        c = by_name[f"acceleration_{axis}"]
        assert c["measured"] == pytest.approx(0.05 / (mass + m_a), rel=1e-9)
        assert c["native"]["measured"] == pytest.approx(0.05 / mass, rel=1e-9)
        assert c["native"]["passed"] is False
    assert abs(by_name["neutral_buoyancy"]["measured"]) < 1e-9
    assert by_name["neutral_buoyancy"]["native"]["measured"] < -1.0  # sinks more than 1 m in 2 s
    assert by_name["pitch_period"]["native"]["measured"] is None
    assert by_name["pitch_period"]["native"]["note"].startswith("no buoyancy")
    assert by_name["eq9_reference"]["native"] is None
    assert by_name["shrinking_added_mass"]["checks"].endswith("(M + m_a swings by 7.1%)")  # the term matters
    assert by_name["energy_closure"]["native"] is None and by_name["pulsed_jet_efficiency"]["native"] is None
    assert by_name["lamb_coefficients"]["native"]["passed"] is True  # MuJoCo's virtual masses are Lamb's


def test_pendulum_period_series_matches_the_elliptic_integral():
    """The finite-amplitude period is 4 sqrt(J / (M g h)) K(sin^2(theta0 / 2)); the series to
    theta0^4 is within 1e-6 of it at 10 degrees and gives 2 pi sqrt(J / (M g h)) at zero."""
    J, M, h = 2.1e-3, 1.3, 5e-3
    omega = math.sqrt(M * GRAVITY * h / J)
    theta0 = math.radians(10.0)
    exact = 4.0 / omega * ellipk(math.sin(theta0 / 2) ** 2)
    assert pendulum_period(theta0, J, M, h) == pytest.approx(exact, rel=1e-6)
    assert pendulum_period(0.0, J, M, h) == pytest.approx(2 * math.pi / omega, rel=1e-15)
    assert pendulum_period(theta0, J, M, h) / pendulum_period(0.0, J, M, h) - 1 == pytest.approx(1.907e-3, rel=1e-3)


def test_square_cycle_matches_a_hand_built_one():
    """cases.square_cycle against the jet written out here: 300 steps out at q_o, the same volume
    in over 500, thrust rho C_f Q |Q| / a_n."""
    from softjet_env.physics.energy import EnergyConstants

    c = EnergyConstants.from_prototype(load_prototype("prototype3"))
    flow, thrust, speed = cases.square_cycle(c, 0.5, 0.05, cycles=1)
    q_out = 0.5 * c.nozzle_area / c.c_f_out
    assert np.allclose(flow[:300], q_out, rtol=1e-15) and np.allclose(flow[300:], -q_out * 0.6, rtol=1e-15)
    assert flow.sum() == pytest.approx(0.0, abs=1e-18)
    assert thrust[0] == pytest.approx(1000.0 * c.c_f_out * q_out**2 / c.nozzle_area, rel=1e-15)
    assert thrust[-1] == pytest.approx(-1000.0 * c.c_f_in * (0.6 * q_out) ** 2 / c.nozzle_area, rel=1e-15)
    assert np.all(speed == 0.05)


def _failing(quick: bool) -> CaseResult:
    return CaseResult("always_off", "a case that fails", "this test", "m", 1.0, 1.5, 0.5, 1e-3, True)


def test_a_failing_case_exits_1_and_the_table_says_fail(monkeypatch, capsys):
    monkeypatch.setattr(cases, "CASES", (_failing,))
    assert main(["verify"]) == 1
    out = capsys.readouterr().out.splitlines()
    assert out[0].split()[:3] == ["case", "unit", "expected"]
    row = next(line for line in out if line.startswith("always_off"))
    assert "FAIL" in row and "+5.00e-01 rel" in row
    assert out[-1] == "0/1 cases pass. Native MuJoCo (x: outside the case's tolerance, n/a: no native counterpart):"


def _raises(quick: bool) -> CaseResult:
    raise FloatingPointError("went unstable")


def test_a_case_that_raises_is_a_failed_row_and_the_json_has_no_nan(monkeypatch, capsys):
    monkeypatch.setattr(cases, "CASES", (_raises, _failing))
    assert main(["verify", "--json"]) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["passed"] is False and report["n_passed"] == 0
    bad = report["cases"][0]
    assert bad["name"] == "_raises" and bad["checks"] == "raised FloatingPointError: went unstable"
    assert bad["measured"] is None and bad["error"] is None and bad["passed"] is False


def _no_cases(quick):
    raise AssertionError("a case ran before --out was checked")


@pytest.mark.parametrize("where", ["under a file", "in /proc", "a file"])
def test_verify_refuses_an_unwritable_out_before_any_case(where, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(cases, "CASES", (_no_cases,))
    (tmp_path / "file").write_text("x")
    path = {"under a file": str(tmp_path / "file" / "o"), "in /proc": "/proc/softjet-no/o",
            "a file": str(tmp_path / "file")}[where]
    assert main(["verify", "--quick", "--out", path]) == 2
    first = capsys.readouterr().err.splitlines()[0]
    expected = {
        "under a file": f"softjet verify: error: --out: cannot write {path!r}: {str(tmp_path / 'file')!r} is a file,"
                        " not a folder",
        "in /proc": "softjet verify: error: --out: cannot write '/proc/softjet-no/o': folder '/proc' is not writable",
        "a file": f"softjet verify: error: --out: {path!r} is a file, not a folder",
    }[where]
    assert first == expected
    assert np.array_equal(sorted(p.name for p in tmp_path.iterdir()), ["file"])  # nothing written
