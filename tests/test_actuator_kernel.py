"""The shell model's one implementation (physics/actuator_kernel.py, through Actuator.advance)
against independent expectations: every reading, N = 1 and N vehicles.

INDEPENDENT: tests/independent_actuator.py (a time-stepped model written from docs/MODEL.md,
sharing no code with the package) for the readings "profile"/"ratchet" x "held"/"free" x
"ratio"/"drop"; the "motor" reading against the "ratio" reading at the motor's own speed factor
and physics/motor.py's power law; closed forms for the drop reading's stalled crank and for a
motor at rest; np.interp for the table lookup; splitting an interval for the event solvers.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import independent_actuator as ia
import numpy as np
import pytest

import softjet_env
from softjet_env import compiled
from softjet_env.errors import ParameterError
from softjet_env.limits import MAX_CRANK_SPEED
from softjet_env.physics import actuator_kernel as kernel
from softjet_env.physics.actuator import LOADED, Actuator

STATE = Actuator._STATE
READINGS = [dict(reengagement=r, refill=f, loaded_speed=s)
            for r in ("profile", "ratchet") for f in ("held", "free") for s in ("ratio", "drop")]
DT, CHUNK, SECONDS = 1e-3, 50, 4.0
# The independent model's step error at h = 1e-4 s with a margin (tests/test_independent_actuator.py).
# Measured (2026-12-23): max |eps - eps_independent| / eps_top 2.4e-7; idle time within 4.8e-9 s,
# 6.4e-8 s for the ratchet (whole free revolutions summed, each with the motor angle's trapezoid
# error).
EPS_TOL, IDLE_TOL, RATCHET_IDLE_TOL = 3e-7, 6e-8, 2e-7


def _independent(p, omega, t_m, readings, c_tau, alpha0=0.0):
    return ia.simulate(eps_top=p.eps_max, v_e=p.v_e, c_tau=c_tau, omega_command=omega, duration=SECONDS,
                       sample_dt=DT, motor_time_constant=t_m, alpha0=alpha0, control_dt=CHUNK * DT,
                       ratchet=readings["reengagement"] == "ratchet", held=readings["refill"] == "held",
                       speed_drop=1.2 if readings["loaded_speed"] == "drop" else None)


@pytest.mark.parametrize("name", ["prototype1", "prototype3"])
@pytest.mark.parametrize("readings", READINGS, ids=lambda r: "-".join(r.values()))
def test_every_reading_matches_the_independent_model(name, readings):
    """Three vehicles in one actuator (below and above sync, the last with a command changing every
    interval; an ideal motor and two first-order ones) and each vehicle alone (N = 1): eps at every
    step midpoint, pulses and idle time as the independent model gives them."""
    p = softjet_env.load_prototype(name)
    n_int = round(SECONDS / (CHUNK * DT))
    base = np.array([0.7, 1.6]) * p.omega_sync
    varying = [1.2 * p.omega_sync * (1.0 + 0.3 * np.sin(k / 5.0)) for k in range(n_int)]
    commands = [np.append(base, varying[k]) for k in range(n_int)]
    t_m = np.array([0.0, 0.05, 0.02])
    kw = dict(readings, speed_drop=1.2)
    batch = Actuator(p, 3, motor_time_constant=t_m, **kw)
    singles = [Actuator(p, 1, motor_time_constant=t_m[i], **kw) for i in range(3)]
    eps, eps1 = [], [[] for _ in range(3)]
    for c in commands:
        eps.append(batch.advance(c, DT, CHUNK).eps)
        for i, a in enumerate(singles):
            eps1[i].append(a.advance(float(c[i]), DT, CHUNK).eps[:, 0])
    eps = np.concatenate(eps)
    for i in range(3):
        ref = _independent(p, varying if i == 2 else float(base[i]), t_m[i], readings, p.c_tau)
        for got, act, j in ((eps[:, i], batch, i), (np.concatenate(eps1[i]), singles[i], 0)):
            err = np.max(np.abs(got - np.array(ref["eps"]))) / p.eps_max
            assert err < EPS_TOL, (i, err)
            assert act.pulses[j] == ref["pulses"] >= 2
            tol = RATCHET_IDLE_TOL if readings["reengagement"] == "ratchet" else IDLE_TOL
            assert act.idle_time[j] == pytest.approx(ref["idle_time"], abs=tol)
    # the vehicle above sync waits for the refill (ratchet: whole free revolutions)
    assert batch.idle_time[1] > 0.3


@pytest.mark.parametrize("n", [1, 4])
def test_motor_reading_is_the_ratio_reading_at_the_motors_speed_factor(n):
    """loaded_speed="motor" with an ideal motor and a held command: the LOADED crank turns at the
    DC motor's half-turn speed factor (physics/motor.py), so the run is the "ratio" reading with
    C_tau set to that factor (itself checked against the independent model above), and the
    electrical power is the motor's V i at the free and the crank speed."""
    p = softjet_env.load_prototype("prototype3")
    w = np.linspace(3.0, 14.0, n) if n > 1 else 7.65
    motor = Actuator(p, n, motor_time_constant=0.0, loaded_speed="motor")
    factor = motor._half_turn.ratio(np.full(n, w))
    assert np.all((factor > 0.2) & (factor < 1.0))
    ratio = Actuator(p, n, motor_time_constant=0.0, c_tau=factor)
    for _ in range(60):
        rm, rr = motor.advance(w, DT, CHUNK), ratio.advance(w, DT, CHUNK)
        np.testing.assert_allclose(rm.eps, rr.eps, rtol=0, atol=1e-9 * p.eps_max)
        np.testing.assert_allclose(motor.loaded_ratio, factor, rtol=1e-12)
        np.testing.assert_array_equal(rm.motor_speed, np.broadcast_to(np.asarray(w, float), rm.eps.shape))
        law = motor.loaded_speed_law.motor
        # V i with the winding's own law, i = (V - k_t G omega_crank) / R, written out here
        v = law.voltage_for_free_speed(rm.motor_speed)
        i = (v - law.torque_constant * law.gear_ratio * rm.crank_speed) / law.resistance
        np.testing.assert_allclose(rm.electrical_power, v * i, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(motor.pulses, ratio.pulses)
    assert motor.pulses.min() >= 1 and motor.pulses.sum() >= (3 if n == 1 else 15)


@pytest.mark.parametrize("readings", [READINGS[0], READINGS[-1]], ids=lambda r: "-".join(r.values()))
@pytest.mark.parametrize("t_m", [0.0, 0.05])
def test_splitting_an_interval_changes_nothing(readings, t_m):
    """The events are located exactly, so 60 steps in one interval, in intervals of 7, 1 and 52
    steps, or in halved steps at the same nodes agree (1e-12 of eps_max): command 0 (the motor
    spins down), MAX_CRANK_SPEED (several revolutions an interval), one-step and long intervals."""
    p = softjet_env.load_prototype("prototype3")
    n = 5
    w = np.array([0.0, 3.0, 9.0, 25.0, MAX_CRANK_SPEED])
    whole, split = (Actuator(p, n, motor_time_constant=t_m, **readings) for _ in range(2))
    for a in (whole, split):
        a.reset(alpha=np.linspace(0.0, 3.0, n), motor_speed=5.0)
    ref = whole.advance(w, DT, 60)
    parts = [split.advance(w, DT, k) for k in (7, 1, 52)]
    got = np.concatenate([r.eps for r in parts])
    np.testing.assert_allclose(got, ref.eps, rtol=0, atol=1e-12 * p.eps_max)
    for k in STATE:
        np.testing.assert_allclose(np.asarray(getattr(split, k), float), np.asarray(getattr(whole, k), float),
                                   rtol=1e-12, atol=1e-12, err_msg=k)
    assert whole.pulses[-1] >= 2 * whole.pulses[1]  # MAX_CRANK_SPEED turned several revolutions


@pytest.mark.parametrize("n", [1, 64])
def test_at_rest_with_command_zero_nothing_moves(n):
    """alpha = 0 (the cable just taut), command 0, an ideal motor: the cable tightens at once
    (LOADED, no idle time) and nothing moves."""
    a = Actuator(softjet_env.load_prototype("prototype3"), n, motor_time_constant=0.0)
    r = a.advance(0.0, 1e-3, 50)
    assert np.all(r.thrust == 0.0) and np.all(r.alpha == 0.0) and np.all(r.eps == 0.0)
    assert np.all(a.mode == LOADED) and np.all(a.idle_time == 0.0) and np.all(a.pulses == 0)
    assert a.taut.all() and np.all(a.crank_speed == 0.0)


@pytest.mark.parametrize("n", [1, 64])
def test_drop_reading_stalled_crank(n):
    """loaded_speed="drop" from rest: the loaded crank stands still (its angle exactly what it was,
    not 2 pi less a rounding) until the spinning-up motor exceeds the drop d, then turns by
    Psi = int (omega_m - d) dt; a motor commanded below d never gets there."""
    p = softjet_env.load_prototype("prototype3")
    T, d, a0, t_end = 0.3, 1.5, 0.5, 0.4
    act = Actuator(p, n, motor_time_constant=T, loaded_speed="drop", speed_drop=d)
    act.reset(alpha=a0, motor_speed=0.0)
    w = np.linspace(1.0, 8.0, n) if n > 1 else 6.0
    for _ in range(8):
        act.advance(w, DT, 50)
    w = np.atleast_1d(w)
    t_star = np.where(w > d, -T * np.log(np.maximum(1.0 - d / w, 1e-300)), t_end)

    def phi_u(t):
        return w * t - w * T * (1.0 - np.exp(-t / T)) - d * t

    moving = t_star < t_end
    psi = np.where(moving, phi_u(t_end) - phi_u(np.minimum(t_star, t_end)), 0.0)
    assert np.all(a0 + psi < np.pi)  # still loaded: the closed form holds to the end
    np.testing.assert_allclose(act.alpha, a0 + psi, rtol=0, atol=1e-9)
    assert np.all(act.alpha[~moving] == a0) and np.all(act.pulses == 0)
    # w (1 - e^(-t_end / T)) > d: w = 6; of the 64, those from w = 2.04 on (54)
    assert moving.sum() == (1 if n == 1 else 54)
    np.testing.assert_array_equal(act.crank_speed, np.maximum(act.motor_speed - d, 0.0))


def test_the_end_state_is_fresh_arrays_and_stays_writable():
    """Callers may keep old state arrays and results: the next interval leaves them alone; the
    committed state can be written in place (reset of one vehicle) and is then used."""
    p = softjet_env.load_prototype("prototype3")
    act, twin = Actuator(p, 8), Actuator(p, 8)
    r0 = act.advance(9.0, 1e-3, 50)
    twin.advance(9.0, 1e-3, 50)
    kept = {k: getattr(act, k) for k in STATE}
    copies = {k: v.copy() for k, v in kept.items()}
    thrust = r0.thrust.copy()
    act.advance(15.0, 1e-3, 50)
    for k in STATE:
        if k != "loaded_ratio":  # (only the motor reading sets it)
            assert getattr(act, k) is not kept[k], k
        np.testing.assert_array_equal(kept[k], copies[k])
    np.testing.assert_array_equal(r0.thrust, thrust)
    act.reset(index=[2, 5], alpha=1.0, motor_speed=3.0)
    assert all(getattr(act, k).flags.writeable for k in STATE)
    # a reset vehicle starts afresh: the same as a new actuator reset the same way
    fresh = Actuator(p, 1)
    fresh.reset(alpha=1.0, motor_speed=3.0)
    assert act.eps[2] == fresh.eps[0] and act.taut[2] and act.crank_speed[2] == fresh.crank_speed[0] == p.c_tau * 3.0
    r, rf = act.advance(7.0, 1e-3, 50), fresh.advance(7.0, 1e-3, 50)
    np.testing.assert_array_equal(r.eps[:, 5], rf.eps[:, 0])


def test_set_coefficients_updates_the_cable_and_crank_speed():
    p = softjet_env.load_prototype("prototype3")
    a = Actuator(p, 2, motor_time_constant=0.0)
    a.reset(alpha=1.0, motor_speed=4.0)
    assert a.crank_speed.tolist() == [p.c_tau * 4.0] * 2
    a.set_coefficients(c_tau=0.5, index=[1])
    assert a.crank_speed.tolist() == [p.c_tau * 4.0, 2.0]


def test_bad_input_is_refused_before_the_kernel():
    a = Actuator(softjet_env.load_prototype("prototype3"), 4)
    with pytest.raises(ParameterError, match="omega_command"):
        a.advance(np.array([1.0, -1.0, 2.0, 3.0]), 1e-3, 50)
    with pytest.raises(ParameterError, match="dt"):
        a.advance(1.0, 0.0, 50)
    with pytest.raises(ParameterError, match="omega_command"):
        Actuator(softjet_env.load_prototype("prototype3"), 1).advance(MAX_CRANK_SPEED * 1.01, 1e-3, 5)
    assert a.time.tolist() == [0.0] * 4


def test_interp_is_numpys():
    """The kernel's table lookup is np.interp bit for bit, on and off the grid's nodes and edges."""
    grid, values, _ = softjet_env.load_prototype("prototype2").volume_lookup
    slopes = np.zeros_like(values)
    slopes[:-1] = (values[1:] - values[:-1]) / (grid[1:] - grid[:-1])
    inv_h = (grid.size - 1) / (grid[-1] - grid[0])
    x = np.concatenate([np.random.default_rng(0).uniform(-0.1, 1.1, 5000) * grid[-1], grid[::97],
                        [grid[-1], grid[0], -0.0, grid[1] * 0.5, np.nextafter(grid[-1], 0.0)]])
    got = np.array([kernel.lookup(kernel.cell(v, grid, inv_h), v, grid, values, slopes) for v in x])
    np.testing.assert_array_equal(got, np.interp(x, grid, values))


_PURE = """
import json, sys, numpy as np, softjet_env
from softjet_env import compiled
from softjet_env.physics import actuator_kernel, jet
from softjet_env.physics.actuator import Actuator
a = Actuator(softjet_env.load_prototype("prototype3"), 2, loaded_speed=sys.argv[1])
out = [a.advance(np.array([w, 2.0 * w]), 1e-3, 50).thrust.tolist() for w in (5.0, 9.0, 12.0, 15.0, 15.0, 15.0, 15.0, 15.0)]
print(json.dumps({"jit": compiled.JIT, "python": type(actuator_kernel.interval).__name__ == "function"
                  and type(jet.thrust_of).__name__ == "function", "thrust": out, "pulses": a.pulses.tolist()}))
"""


@pytest.mark.parametrize("loaded_speed", ["ratio", "motor"])
def test_softjet_compiled_0_runs_the_same_functions_as_python(loaded_speed):
    """SOFTJET_COMPILED=0 at import: the kernels are the plain Python functions (no numba), with
    the numbers of the compiled ones."""
    root = Path(__file__).resolve().parent.parent
    env = dict(os.environ, SOFTJET_COMPILED="0", PYTHONPATH=str(root))
    r = subprocess.run([sys.executable, "-c", _PURE, loaded_speed], env=env, capture_output=True, text=True,
                       check=True, timeout=600)
    pure = json.loads(r.stdout)
    assert pure["jit"] is False and pure["python"] is True
    assert compiled.JIT and type(kernel.interval).__name__ != "function"
    a = Actuator(softjet_env.load_prototype("prototype3"), 2, loaded_speed=loaded_speed)
    here = [a.advance(np.array([w, 2.0 * w]), 1e-3, 50).thrust for w in (5.0, 9.0, 12.0, 15.0, 15.0, 15.0, 15.0, 15.0)]
    np.testing.assert_allclose(np.array(pure["thrust"]), np.array(here), rtol=1e-12,
                               atol=1e-12 * np.abs(here).max())
    assert pure["pulses"] == a.pulses.tolist() and sum(pure["pulses"]) > 0


def test_bench_actuator_reports_and_writes_only_when_asked(tmp_path, monkeypatch, capsys):
    import importlib.util

    monkeypatch.chdir(tmp_path)
    path = Path(__file__).resolve().parent.parent / "eval" / "bench_actuator.py"
    spec = importlib.util.spec_from_file_location("bench_actuator", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    r = mod.main(["--sizes", "1,4", "--intervals", "5", "--repeats", "1"])
    assert list(tmp_path.iterdir()) == []
    assert [c["n"] for c in r["cases"]] == [1, 4]
    for c in r["cases"]:
        assert c["us_per_interval"] > 0
        assert c["ns_per_vehicle_step"] == pytest.approx(c["us_per_interval"] * 1e3 / (c["n"] * 50))
    assert "us/interval" in capsys.readouterr().out
    r = mod.main(["--sizes", "2", "--intervals", "3", "--repeats", "1", "--json", "b.json", "--env",
                  "--env-control-steps", "3", "--env-rounds", "1"])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.json"]
    assert list(r["env_step"]) == list(mod.ENV_CONFIGS)
    for (row,) in r["env_step"].values():
        assert row["ratio"] == pytest.approx(row["softjet_cpu_us"] / row["bare_cpu_us"])
