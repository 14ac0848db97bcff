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
    Trace,
    TraceModel,
    identify,
    intervals_at,
    parse_trace,
    read_trace,
    staircase_command,
    synthesize_trace,
    write_trace,
)
from softjet_env.prototypes.prototype import load_prototype
from softjet_env.sim.backends import make_simulator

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
    """Both traces share their command, so with the noise known J of the pair is J of one trace
    stacked twice (J depends on the model, not on the noise drawn): (J^T J)^-1 halves and the
    standard errors shrink by exactly sqrt(2)."""
    at = dict(zip(fitted.names, fitted.estimate, strict=True))
    one = intervals_at("prototype3", traces[:1], at, sigma=fitted.sigma, physics_dt=DT)
    two = intervals_at("prototype3", traces, at, sigma=fitted.sigma, physics_dt=DT)
    assert np.allclose(two.stderr / one.stderr, 1.0 / math.sqrt(2.0), rtol=1e-9)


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
    assert main(["identify", str(trace), "--fit", "C_d", "--initial", "C_d=1,c_d=2"]) == 2
    assert "--initial: C_d given twice" in capsys.readouterr().err


def test_the_6dof_channels_are_the_free_bodys_state():
    """TraceModel's 6-DOF predictions are the simulator's pose, body velocity, attitude, gyro and
    specific force (eq S4), vehicle by vehicle, read off an independent run."""
    cmd = staircase_command(0.6, 0.1, seed=2, hold=0.3, low=8.0, high=12.0)
    cols = ("x_m", "z_m", "u_m_per_s", "w_m_per_s", "pitch_rad", "gyro_y_rad_per_s", "accel_x_m_per_s2",
            "accel_z_m_per_s2")
    tr = Trace(time=cmd[0], command=cmd[1], measured={c: np.zeros_like(cmd[0]) for c in cols})
    p = load_prototype("prototype3")
    pred = TraceModel(p, [tr], "6dof", physics_dt=DT).predict({"c_d": np.array([0.9, 1.3])})[0]
    sim = make_simulator(p, 1, backend="batch", kind="6dof", physics_dt=DT, nthread=1)
    sim.set_coefficients(c_d=1.3)
    sim.reset()
    v_prev = sim.velocity[0]
    for k in range(cmd[0].size - 1):
        sim.step(np.array([cmd[1][k]]), 50)
        R, v = sim.rotation[0], sim.velocity[0]
        body, f = R.T @ v, R.T @ ((v - v_prev) / 0.1 + np.array([0.0, 0.0, 9.81]))
        want = {"x_m": sim.position[0, 0], "z_m": sim.position[0, 2], "u_m_per_s": body[0], "w_m_per_s": body[2],
                "pitch_rad": math.asin(-R[2, 0]), "gyro_y_rad_per_s": sim.angular_velocity[0, 1],
                "accel_x_m_per_s2": f[0], "accel_z_m_per_s2": f[2]}
        for c in cols:
            assert pred[c][1, k + 1] == pytest.approx(want[c], rel=1e-9, abs=1e-12), (c, k)
        v_prev = v
    assert pred["accel_z_m_per_s2"][0, 0] == pytest.approx(9.81)  # at rest before the first step
    assert not np.allclose(pred["x_m"][0], pred["x_m"][1])  # the two drag coefficients differ


def test_a_synthetic_trace_without_coefficients_is_the_prototypes_own():
    cmd = staircase_command(0.6, 0.1, seed=2, hold=0.3, low=8.0, high=12.0)
    plain = synthesize_trace("prototype3", cmd, noise={"x_m": 0.0}, physics_dt=DT)
    nominal = synthesize_trace("prototype3", cmd, coefficients={"C_d": load_prototype("prototype3").c_d}, noise={"x_m": 0.0},
                               physics_dt=DT)
    assert np.abs(plain.measured["x_m"]).max() > 0.0
    assert np.array_equal(plain.measured["x_m"], nominal.measured["x_m"])
