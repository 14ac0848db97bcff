"""Calibration against measured runs: recovery of known coefficients, and malformed CSV files."""

from __future__ import annotations

import numpy as np
import pytest

from softjet_env import ParameterError, load_prototype
from softjet_env.cli import main
from softjet_env.fitting import DataError, fit, parse_fit_names, parse_runs_csv, read_runs_csv, synthetic_runs

TRUE = {"v_e": 0.13, "c_s": 0.60, "c_tau": 0.80}


def test_fit_recovers_known_coefficients_from_noisy_mean_speeds(tmp_path):
    # Synthetic "measured" mean speeds from known coefficients, 0.5% noise (seeded), fitted from
    # the published Prototype-3 values through the CSV file. Five frequencies across the profile
    # and 6 s runs are enough to tell V_e (the high-frequency end), C_s (the stroke) and C_tau (the
    # crank speed per pulse rate) apart.
    start = load_prototype("prototype3")  # V_e 0.1, C_s 0.6305, C_tau 0.8659
    truth = start.replace(**TRUE)
    freqs = [0.3, 0.9, 1.5, 2.4, 3.0]
    runs = synthetic_runs(truth, freqs, seconds=6.0, noise=0.005, seed=7, kind="mean")
    path = tmp_path / "runs.csv"
    path.write_text(runs.to_csv())
    res = fit(start, read_runs_csv(path), ("V_e", "C_s", "C_tau"), seconds=6.0, xtol=1e-3)
    for name, key in (("V_e", "v_e"), ("C_s", "c_s"), ("C_tau", "c_tau")):
        i = res.names.index(name)
        assert getattr(start, key) != pytest.approx(TRUE[key], rel=0.05)  # the start is off
        assert res.estimate[i] == pytest.approx(TRUE[key], rel=0.05), name
        assert res.ci_low[i] < res.estimate[i] < res.ci_high[i]
        assert res.ci_high[i] - res.ci_low[i] < 0.2 * TRUE[key]
    peak = np.max(np.abs(runs.values))
    assert res.rms_residual < 0.02 * peak
    assert res.residuals.shape == (len(freqs),)
    assert res.prototype.v_e == pytest.approx(res.estimate[res.names.index("V_e")])


def test_fit_drag_coefficient_from_speed_traces():
    start = load_prototype("prototype3")
    truth = start.replace(c_d=1.5)
    runs = synthetic_runs(truth, [0.9, 1.5], seconds=4.0, noise=0.01, seed=3, kind="trace", trace_dt=0.05)
    assert runs.kind == "trace" and runs.size == 160
    res = fit(start, runs, ("C_d",), xtol=1e-4)
    assert res.estimate[0] == pytest.approx(1.5, rel=0.05)
    assert res.ci_low[0] < 1.5 < res.ci_high[0]


def test_fit_names():
    assert parse_fit_names("V_e,C_s,C_tau") == ("V_e", "C_s", "C_tau")
    assert parse_fit_names("c_d, x_am") == ("C_d", "X_AM")
    with pytest.raises(ParameterError, match="unknown coefficient"):
        parse_fit_names("V_e,C_q")


@pytest.mark.parametrize(
    ("text", "line", "column", "what"),
    [
        ("frequency_pps,mean_speed_m_per_s\n0.5,0.01\n1.0,fast\n", 3, "mean_speed_m_per_s", "expected a number"),
        ("frequency_pps,mean_speed_m_per_s\n0.5,0.01\n-1,0.02\n", 3, "frequency_pps", "must be > 0"),
        ("frequency_pps,mean_speed_m_per_s\n0.5,0.01,3\n", 2, None, "expected 2 values"),
        ("frequency_pps,mean_speed_m_per_s\n0.5,nan\n", 2, "mean_speed_m_per_s", "finite"),
        ("frequency_pps,mean_speed_m_per_s\n0.5,0.01\n0.5,0.02\n", 3, "frequency_pps", "already given on line 2"),
        # a row of empty cells (a spreadsheet's blank line) is skipped, and still counts as a line
        ("frequency_pps,mean_speed_m_per_s\n0.5,0.01\n,\n0.5,0.02\n", 4, "frequency_pps", "already given on line 2"),
        ("frequency_pps,speed\n0.5,0.01\n", 1, "speed", "unknown column"),
        ("frequency_pps,time_s,speed_m_per_s\n0.5,0.1,0.01\n0.5,0.1,0.02\n", 3, "time_s", "must increase"),
        ("frequency_pps,time_s,speed_m_per_s\n", 1, None, "no data rows"),
    ],
)
def test_malformed_csv_names_line_and_column(text, line, column, what):
    with pytest.raises(DataError, match=what) as info:
        parse_runs_csv(text, source="runs.csv")
    err = info.value
    assert isinstance(err, ParameterError)
    assert err.line == line
    assert err.column == column
    assert f"line {line}" in str(err)
    if column:
        assert repr(column) in str(err)


def test_empty_csv_and_cli_error(tmp_path, capsys):
    with pytest.raises(DataError, match="empty file"):
        parse_runs_csv("", source="x.csv")
    bad = tmp_path / "runs.csv"
    bad.write_text("frequency_pps,mean_speed_m_per_s\n0.5,0.01\n1.0,oops\n")
    assert main(["calibrate", "prototype3", "--data", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "line 3" in err and "mean_speed_m_per_s" in err and "oops" in err
    assert main(["calibrate", "prototype3", "--data", str(tmp_path / "missing.csv")]) == 2


def test_parse_both_forms():
    m = parse_runs_csv("frequency_pps,mean_speed_m_per_s\n# comment\n0.5,0.01\n1.0,0.02\n")
    assert m.kind == "mean" and m.freqs.tolist() == [0.5, 1.0] and m.values.tolist() == [0.01, 0.02]
    t = parse_runs_csv("frequency_pps,time_s,speed_m_per_s\n0.5,0.1,0.01\n0.5,0.2,0.02\n1,0.1,0.03\n")
    assert t.kind == "trace" and t.freqs.tolist() == [0.5, 1.0] and t.duration == pytest.approx(0.2)
    np.testing.assert_allclose(t.values, [0.01, 0.02, 0.03])


def test_csv_with_a_byte_order_mark_is_accepted(tmp_path):
    # A spreadsheet's "CSV UTF-8" export starts with U+FEFF.
    f = tmp_path / "export.csv"
    f.write_bytes("frequency_pps,mean_speed_m_per_s\r\n0.5,0.01\r\n1.0,0.02\r\n".encode("utf-8-sig"))
    runs = read_runs_csv(f)
    assert runs.kind == "mean" and runs.freqs.tolist() == [0.5, 1.0]
    assert parse_runs_csv("\ufefffrequency_pps,mean_speed_m_per_s\n0.5,0.01\n").freqs.tolist() == [0.5]


def test_a_row_beyond_the_pulse_rate_limit_is_refused_at_once_naming_its_line(tmp_path, capsys):
    from softjet_env.limits import MAX_PULSE_RATE_PPS

    f = tmp_path / "runs.csv"
    f.write_text("frequency_pps,mean_speed_m_per_s\n0.5,0.01\n1e9,0.02\n1.0,0.03\n")
    with pytest.raises(DataError, match=rf"line 3, column 'frequency_pps': must lie in \(0, {MAX_PULSE_RATE_PPS:g}\] pps, got 1e9 pps"):
        read_runs_csv(f)
    assert main(["calibrate", "prototype3", "--data", str(f), "--out", str(tmp_path / "x.toml")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("softjet calibrate: error: ") and "line 3" in err and "1e9 pps" in err
    assert not (tmp_path / "x.toml").exists()


def test_a_non_utf8_csv_is_a_clear_error(tmp_path):
    f = tmp_path / "latin1.csv"
    f.write_bytes("frequency_pps,mean_speed_m_per_s\n0.5,0.01 \xb5\n".encode("latin-1"))
    with pytest.raises(DataError, match="not UTF-8 text"):
        read_runs_csv(f)
