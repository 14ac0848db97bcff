"""softjet identify (softjet_env/identification.py) on synthetic traces made with known
coefficients plus white sensor noise: the coefficients are recovered inside their 95 % intervals,
the noise estimates match the noise put in, and twice the data shrinks the intervals by sqrt(2)
(the Fisher information adds). Short traces at a coarse physics step keep it fast."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from softjet_env.cli import main
from softjet_env.errors import ParameterError
from softjet_env.identification import (
    identify,
    intervals_at,
    parse_trace,
    read_trace,
    staircase_command,
    synthesize_trace,
    write_trace,
)
from softjet_env.prototypes.prototype import load_prototype

TRUE = {"C_d": 1.05, "X_AM": 0.12}       # prototype3 has C_d 1.2, X_AM 0.1027 kg: the fit starts there
NOISE = {"x_m": 0.002, "u_m_per_s": 0.003}
DT = 2e-3                                 # physics step (s); the traces' step is 0.1 s


@pytest.fixture(scope="module")
def traces():
    cmd = staircase_command(5.0, 0.1, seed=3, hold=1.25)
    return [synthesize_trace("prototype3", cmd, coefficients=TRUE, noise=NOISE, seed=20 + s, physics_dt=DT)
            for s in range(2)]


@pytest.fixture(scope="module")
def fitted(traces):
    return identify("prototype3", traces, ("C_d", "X_AM"), physics_dt=DT)


def test_recovers_the_true_coefficients_inside_their_intervals(fitted):
    p = load_prototype("prototype3")
    for name, lo, hi, est in zip(fitted.names, fitted.ci_low, fitted.ci_high, fitted.estimate, strict=True):
        assert lo < TRUE[name] < hi, (name, lo, TRUE[name], hi)
        start = {"C_d": p.c_d, "X_AM": p.added_mass}[name]
        assert abs(est - TRUE[name]) < 0.3 * abs(start - TRUE[name])  # far nearer the truth than the start
    for c, s in NOISE.items():  # the residuals are the noise put in: sigma_c estimated within 15 %
        assert fitted.sigma[c] == pytest.approx(s, rel=0.15)
        assert fitted.rms()[c] == pytest.approx(s, rel=0.15)


def test_twice_the_data_shrinks_the_intervals_by_root_two(fitted, traces):
    """Both traces share their command, so J of the pair is J of one trace stacked twice:
    (J^T J)^-1 halves and the standard errors shrink by sqrt(2) (up to the residual variance)."""
    at = dict(zip(fitted.names, fitted.estimate, strict=True))
    one = intervals_at("prototype3", traces[:1], at, sigma=fitted.sigma, physics_dt=DT)
    two = intervals_at("prototype3", traces, at, sigma=fitted.sigma, physics_dt=DT)
    s2 = [two.cost / two.dof, one.cost / one.dof]
    ratio = two.stderr / one.stderr
    assert np.allclose(ratio, math.sqrt(s2[0] / s2[1] / 2.0), rtol=0.02)
    assert np.all(ratio < 0.8)


def test_cma_es_finds_the_drag_coefficient():
    cmd = staircase_command(2.0, 0.1, seed=1, hold=0.5, low=8.0, high=14.0)
    tr = synthesize_trace("prototype3", cmd, coefficients={"C_d": 0.9}, noise={"u_m_per_s": 0.001}, seed=5,
                          physics_dt=DT)
    res = identify("prototype3", [tr], ("C_d",), method="cma", physics_dt=DT, sigma={"u_m_per_s": 0.001},
                   max_evaluations=12, seed=2)
    assert res.ci_low[0] < 0.9 < res.ci_high[0]
    assert res.estimate[0] == pytest.approx(0.9, rel=0.05)


def test_trace_files_round_trip_and_bad_files_name_line_and_column(tmp_path, traces):
    path = write_trace(traces[0], tmp_path / "t.csv")
    back = read_trace(path)
    assert np.allclose(back.time, traces[0].time) and np.allclose(back.measured["x_m"], traces[0].measured["x_m"])
    good = "time_s,crank_command_rad_per_s,x_m\n0,5,0\n0.1,5,\n0.2,5,0.001\n"
    tr = parse_trace(good)
    assert np.isnan(tr.measured["x_m"][1]) and tr.size == 2  # an empty cell is not measured
    for text, message in [
        ("time_s,crank_command_rad_per_s,yaw_rad\n", "unknown column for the surge hull"),
        ("time_s,x_m\n0,0\n", "needs the column 'crank_command_rad_per_s'"),
        ("time_s,crank_command_rad_per_s,x_m\n0,5,0\n0.1,5,0\n0.3,5,0\n", "line 4, column 'time_s'.*equal steps"),
        ("time_s,crank_command_rad_per_s,x_m\n0,5,0\n0.1,-1,0\n0.2,5,0\n", "line 3, column 'crank_command"),
        ("time_s,crank_command_rad_per_s,x_m\n0,5,0\n0.1,5,abc\n0.2,5,0\n", "expected a number, got 'abc'"),
    ]:
        with pytest.raises(ParameterError, match=message):
            parse_trace(text)


def test_cli_identify_writes_json_and_plot(tmp_path, capsys):
    cmd = staircase_command(2.0, 0.1, seed=4, hold=0.5, low=8.0, high=14.0)
    tr = synthesize_trace("prototype3", cmd, coefficients={"C_d": 1.1}, noise={"u_m_per_s": 0.001}, seed=6,
                          physics_dt=DT)
    trace = write_trace(tr, tmp_path / "trace.csv")
    out = tmp_path / "res" / "id.json"
    assert main(["identify", str(trace), "--fit", "C_d", "--physics-dt", str(DT), "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    lo, hi = data["parameters"]["C_d"]["ci95"]
    assert lo < 1.1 < hi
    assert out.with_suffix(".png").stat().st_size > 1000
    assert main(["identify", str(trace), "--fit", "C_q"]) == 2
    assert "unknown coefficient 'C_q'" in capsys.readouterr().err
