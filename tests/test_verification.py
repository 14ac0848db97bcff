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
    "acceleration_x", "acceleration_y", "acceleration_z", "munk_moment", "lamb_coefficients", "lamb_closed_form",
    "neutral_buoyancy", "pitch_period", "terminal_velocity", "ideal_fluid_energy", "ideal_fluid_impulse",
    "ideal_fluid_order", "pulsed_jet_efficiency", "energy_closure", "energy_account", "shrinking_added_mass", "shrinking_rocket",
    "shrinking_rocket_vs_vacuum", "fig13_rig_area", "fig13_cables", "stroke_ratio", "eq9_reference",
}
CASE_KEYS = {"name", "checks", "source", "unit", "expected", "measured", "error", "tolerance", "relative",
             "native", "passed", "bound"}


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    """One `softjet verify --quick --json --out DIR` run (about 4 CPU-s): exit status, stdout, folder."""
    out = tmp_path_factory.mktemp("verify") / "out"
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        status = main(["verify", "--quick", "--json", "--out", str(out)])
    return status, stdout.getvalue(), out


def test_verify_quick_passes_every_case_and_writes_its_json_and_plots(quick_run):
    status, text, out = quick_run
    assert status == 0
    report = json.loads(text)
    assert report["schema"] == 2 and report["quick"] is True and report["passed"] is True
    assert report["claims"] == []  # the claims by reading need the full profiles
    assert [(r["prototype"], r["frequency_pps"]) for r in report["stroke_ratios"]] == [
        ("prototype1", 0.5), ("prototype1", 2.0), ("prototype2", 0.73), ("prototype2", 1.77),
        ("prototype3", 0.88), ("prototype3", 1.13)]
    assert report["n_cases"] == report["n_passed"] == len(QUICK_CASES)
    by_name = {c["name"]: c for c in report["cases"]}
    assert set(by_name) == QUICK_CASES
    for c in report["cases"]:
        assert set(c) == CASE_KEYS, c["name"]
        assert c["passed"] is True, c["name"]
        # the reported error is measured - expected (over |expected| when relative), recomputed here
        scale = abs(c["expected"]) if c["relative"] else 1.0
        assert c["error"] == pytest.approx((c["measured"] - c["expected"]) / scale, rel=1e-9, abs=1e-15), c["name"]
        if c["bound"] == "within":
            assert abs(c["error"]) <= c["tolerance"], c["name"]
        else:  # a one-sided claim: measured below / above expected
            assert (c["measured"] < c["expected"]) == (c["bound"] == "below"), c["name"]
        assert all(math.isfinite(c[k]) for k in ("expected", "measured", "error", "tolerance"))
        assert c["source"] and c["checks"]
    assert json.loads((out / "verification.json").read_text()) == report
    pngs = {p.stem for p in out.glob("*.png")}
    assert pngs == {"neutral_buoyancy", "pitch_period", "terminal_velocity", "ideal_fluid_energy",
                    "shrinking_added_mass", "shrinking_rocket", "fig13_rig_area", "eq9_reference"}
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
    assert by_name["energy_closure"]["native"] is None and by_name["energy_account"]["native"] is None and by_name["pulsed_jet_efficiency"]["native"] is None
    assert by_name["lamb_coefficients"]["native"]["passed"] is True  # MuJoCo's virtual masses are Lamb's
    # the shrinking rocket: plain MuJoCo is the rocket in vacuum, q ln(M0 / M1), written out here
    p3 = load_prototype("prototype3")
    shell, v0 = 0.02 * 1000.0 * p3.v_max, p3.v_max
    q = p3.c_f_out * 0.95 * v0 / p3.nozzle_area
    vacuum = q * math.log((shell + 1000.0 * v0) / (shell + 50.0 * v0))
    rocket = by_name["shrinking_rocket"]
    assert rocket["native"]["measured"] == pytest.approx(vacuum, rel=1e-5)
    assert rocket["measured"] > 1.04 * vacuum  # Weymouth & Triantafyllou: faster than in vacuum
    assert by_name["shrinking_rocket_vs_vacuum"]["native"]["passed"] is False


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
    assert main(["verify", "--quick"]) == 1
    out = capsys.readouterr().out.splitlines()
    assert out[0].split()[:3] == ["case", "unit", "expected"]
    row = next(line for line in out if line.startswith("always_off"))
    assert "FAIL" in row and "+5.00e-01 rel" in row
    assert "0/1 cases pass. Native MuJoCo (x: outside the case's tolerance, n/a: no native counterpart):" in out


def _raises(quick: bool) -> CaseResult:
    raise FloatingPointError("went unstable")


def test_a_case_that_raises_is_a_failed_row_and_the_json_has_no_nan(monkeypatch, capsys):
    monkeypatch.setattr(cases, "CASES", (_raises, _failing))
    assert main(["verify", "--quick", "--json"]) == 1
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


# -- the closed forms the cases expect (verification/closed_forms.py) against simpler ones ---------
def test_lamb_quadrature_meets_the_sphere_and_lambs_table():
    """The sphere's added mass is half the displaced water and it has no added inertia; the
    prolate spheroid's coefficients meet Lamb's table (3 decimals)."""
    from softjet_env.verification.closed_forms import ellipsoid_added_mass, spheroid_coefficients

    m = ellipsoid_added_mass(0.1, 0.1, 0.1, 1000.0)
    assert m[:3] == pytest.approx([0.5 * 1000.0 * 4.0 / 3.0 * math.pi * 1e-3] * 3, rel=1e-12)
    assert np.all(m[3:] == 0.0)
    for ratio, *table in cases.LAMB_TABLE:
        assert spheroid_coefficients(ratio) == pytest.approx(table, abs=1.5e-3)
    tri = ellipsoid_added_mass(0.3, 0.2, 0.1, 1.0)  # a triaxial one: m11 < m22 < m33
    assert tri[0] < tri[1] < tri[2] and np.all(tri[3:] > 0.0)


def test_the_shrinking_rocket_reduces_to_its_closed_forms():
    """dP/dV = rho (U - q) integrated: no added mass is Tsiolkovsky's rocket, a constant one
    ln((M0 + m_a) / (M1 + m_a)), a massless shell with m_a = c rho V the power law."""
    from softjet_env.verification.closed_forms import proportional_shrinking, rocket_shrinking

    q, rho, v0, v1 = 0.4, 1000.0, 3e-4, 1.5e-5
    m = lambda v: 0.01 + rho * v  # noqa: E731
    assert rocket_shrinking(q, rho, v0, v1, m, lambda v: 0.0) == pytest.approx(
        q * math.log(m(v0) / m(v1)), rel=1e-10)
    assert rocket_shrinking(q, rho, v0, v1, m, lambda v: 0.1) == pytest.approx(
        q * math.log((m(v0) + 0.1) / (m(v1) + 0.1)), rel=1e-10)
    shrink = rocket_shrinking(q, rho, v0, v1, lambda v: rho * v, lambda v: 0.5 * rho * v)
    assert shrink == pytest.approx(proportional_shrinking(q, v0 / v1, 0.5), rel=1e-10)
    assert shrink > q * math.log(v0 / v1)  # ratio 20 > ~10: faster than in vacuum


def test_the_rigs_section_closed_form_at_its_ends():
    """Unstrained it is the circle; pulled until each arc is taut, the k-gon."""
    from softjet_env.verification.closed_forms import even_section_area

    assert even_section_area(0.025, 5, 0.0) == pytest.approx(math.pi * 0.025**2, rel=1e-12)
    r_taut = 2 * math.pi * 0.025 / 4 / (2 * math.sin(math.pi / 4))  # chord = arc
    assert even_section_area(0.025, 4, 0.025 - r_taut) == pytest.approx(2 * r_taut**2, rel=1e-12)


def test_each_claim_has_its_documented_reading_and_status():
    from softjet_env.verification.paper_cases import claim_reading
    from softjet_env.verification.result import ClaimResult

    assert claim_reading("prototype2: first local maximum at f_sync") == "ratchet"
    assert claim_reading("prototype1: first local maximum at f_sync") == "default"
    assert claim_reading("prototype3: maximum at f_sync (1.235 pps)") is None
    assert claim_reading("prototype3: negative mean speed at low frequency") == "free refill"
    assert claim_reading("prototype3: rising branch on 0.88-1.5 pps") == "default"
    cells = {"default": {"holds": False, "value": "+0.6"}, "free refill": {"holds": True, "value": "-4.9"}}
    c = ClaimResult("x", "paper", cells, "free refill")
    assert c.passed and c.counted and c.status == "holds under free refill"
    none = ClaimResult("y", "paper", {**cells, "free refill": {"holds": False, "value": "+1"}}, None)
    assert none.passed and not none.counted and none.status == "not reproduced"
    bad = ClaimResult("z", "paper", {**cells, "free refill": {"holds": False, "value": "+1"}}, "free refill")
    assert not bad.passed and bad.status == "FAILS under free refill"


def _passing(quick: bool) -> CaseResult:
    return CaseResult("always_on", "a case that passes", "this test", "m", 1.0, 1.0, 0.0, 1e-3, True)


@pytest.mark.parametrize("holds", [True, False])
def test_the_full_run_counts_a_reproduced_claim_and_reports_the_others(holds, monkeypatch, capsys):
    """Without --quick the claims by reading join the scorecard: a claim documented to hold under
    the free refill fails the run when it does not; one no reading reproduces is only reported."""
    from softjet_env.verification import paper_cases

    def table(freqs, seconds, fig17_seconds, columns):
        assert list(columns) == list(paper_cases.CLAIM_COLUMNS) and len(freqs) == 41 and seconds == 25.0
        cell = lambda h, v: {"holds": h, "value": v}  # noqa: E731
        return {"rows": ["prototype3: negative mean speed at low frequency", "Fig 17: inflow slower than outflow"],
                "cells": {"prototype3: negative mean speed at low frequency":
                          {c: cell(holds and c == "free refill", f"{c} speed") for c in columns},
                          "Fig 17: inflow slower than outflow": {c: cell(False, "in 488") for c in columns}}}

    monkeypatch.setattr(cases, "CASES", (_passing,))
    monkeypatch.setattr(paper_cases, "claims_by_reading", table)
    assert main(["verify", "--json"]) == (0 if holds else 1)
    report = json.loads(capsys.readouterr().out)
    low, inflow = report["claims"]
    assert low["reading"] == "free refill" and low["options"] == {"refill": "free"} and low["counted"] is True
    assert low["status"] == ("holds under free refill" if holds else "FAILS under free refill")
    assert inflow["status"] == "not reproduced" and inflow["counted"] is False and inflow["passed"] is True
    assert report["passed"] is holds
