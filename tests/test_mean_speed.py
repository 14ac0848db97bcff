"""The fourth reading: the mean speed of a run, "run" (x(25 s)/25 s) or "steady" (the steady cycle
average; docs/MODEL.md section 3b, softjet_env/paper/mean_speed.py)."""

import math

import numpy as np
import pytest

from softjet_env.cli import main
from softjet_env.errors import ParameterError
from softjet_env.paper.mean_speed import (
    STEADY_RTOL,
    cycle_ends,
    mean_speed_reading,
    reference_mean_speed,
    run_steady,
    steady_from_series,
)
from softjet_env.paper.performance_profile import profile
from softjet_env.physics.reference import simulate_reference
from softjet_env.prototypes import load_prototype


def _constant_thrust_series(force, k, mass, period, seconds, dt):
    """x(t) of M dU/dt = F - k U^2 from rest, in closed form: U* tanh(t / tau), tau = M / sqrt(F k),
    x = U* tau ln cosh(t / tau); cycle ends marked every ``period`` s by a synthetic eps rate
    (positive over the first half of each cycle)."""
    t = (np.arange(int(round(seconds / dt))) + 1) * dt
    u_star, tau = math.sqrt(force / k), mass / math.sqrt(force * k)
    x = u_star * tau * np.log(np.cosh(t / tau))
    phase = np.mod(t, period) / period
    rate = np.where(phase < 0.5, 1.0, -1.0)
    return x, rate, u_star


def test_steady_reading_of_constant_thrust_against_quadratic_drag_is_the_closed_form():
    # F = 0.02 N, k = 1.2 kg/m: U* = 0.1291 m/s; tau = M / sqrt(F k) = 5.1 s.
    x, rate, u_star = _constant_thrust_series(0.02, 1.2, 0.8, 0.7, 200.0, 1e-3)
    res = steady_from_series(1e-3, x, rate)
    assert res.converged
    # The approach is U* - U ~ 2 U* exp(-2 t / tau): the cycle-to-cycle change rtol |U| is reached
    # when U* - U ~ rtol U* tau / (2 x 0.7 s), i.e. within 4 rtol of U* here.
    assert abs(res.mean_speed / u_star - 1.0) < 4.0 * STEADY_RTOL
    assert res.mean_speed < u_star  # approached from below
    # A tighter tolerance gets closer, and the paper's 25 s run mean is far below.
    tight = steady_from_series(1e-3, x, rate, rtol=1e-7, atol=0.0)
    assert abs(tight.mean_speed / u_star - 1.0) < 1e-5
    assert abs(res.pulse_rate - 1 / 0.7) < 1e-6
    assert x[24999] / 25.0 < 0.9 * u_star


def test_cycle_ends_mark_the_first_step_after_each_contraction():
    rate = np.array([[0.0], [1.0], [2.0], [-1.0], [-1.0], [3.0], [0.0]])
    assert np.nonzero(cycle_ends(rate)[:, 0])[0].tolist() == [3, 6]
    # across chunks: the previous chunk ended contracting
    assert cycle_ends(np.array([[-1.0]]), previous=np.array([2.0]))[0, 0]


@pytest.mark.parametrize("f", [0.3, 1.0])
def test_steady_run_equals_the_tail_of_a_long_run_from_rest(p3, f):
    """The batched steady reading (warm start) against the independent reference integrator run from
    rest for 200 s: the mean over its last 60 s, whole cycles or not (cycles of 1-3.3 s)."""
    omega = float(p3.omega_for_pulse_rate(f))
    res = run_steady(p3, [omega])
    assert res.converged[0]
    assert res.seconds[0] < 200.0
    r = simulate_reference(p3, omega, 200.0, 1e-3)
    j = r.t.size - 60000
    tail = (r.x[-1] - r.x[j - 1]) / (r.t[-1] - r.t[j - 1])
    assert res.mean_speed[0] == pytest.approx(tail, rel=5e-3)
    # the same definition on the reference run's series (from rest) agrees too
    assert reference_mean_speed(r, "steady") == pytest.approx(tail, rel=5e-3)
    assert reference_mean_speed(r, "run") == r.mean_speed
    # and the steady mean is well above the 25 s mean from rest (the start-up is slow)
    assert res.mean_speed[0] > 1.05 * simulate_reference(p3, omega, 25.0, 1e-3).mean_speed


def test_steady_from_rest_and_from_the_warm_start_agree(p3):
    omega = float(p3.omega_for_pulse_rate(1.2))
    warm = run_steady(p3, [omega])
    cold = run_steady(p3, [omega], warm_start=False)
    assert warm.u0[0] > 0 and cold.u0[0] == 0
    assert warm.converged[0] and cold.converged[0]
    assert warm.mean_speed[0] == pytest.approx(cold.mean_speed[0], rel=5e-3)
    assert warm.seconds[0] < cold.seconds[0]


def test_idle_crank_and_stalled_drop_are_steady_at_rest(p3):
    res = run_steady(p3, [0.0, 5.0], max_seconds=20.0)
    assert res.converged[0] and res.mean_speed[0] == 0.0 and res.cycles[0] == 0
    assert res.converged[1] and res.mean_speed[1] > 0
    # loaded_speed="drop" with the free crank below the drop: the loaded crank stalls at alpha = 0
    drop = p3.replace(model={"loaded_speed": "drop"})
    stalled = run_steady(drop, [0.5], max_seconds=20.0)
    assert stalled.converged[0] and stalled.mean_speed[0] == 0.0


def test_a_run_too_short_to_converge_is_flagged_not_nan(p3):
    res = run_steady(p3, [float(p3.omega_for_pulse_rate(0.2))], max_seconds=12.0, warm_start=False)
    assert not res.converged[0]
    assert np.isfinite(res.mean_speed[0]) and res.mean_speed[0] > 0
    assert res.seconds[0] == pytest.approx(12.0)


def test_mean_speed_reading_from_the_file_the_keyword_wins(tmp_path, p3):
    from softjet_env.prototypes.schema import prototype_to_toml

    assert mean_speed_reading(p3) == "run"
    steady = p3.replace(model={"mean_speed": "steady"})
    assert mean_speed_reading(steady) == "steady"
    assert mean_speed_reading(steady, "run") == "run"
    path = tmp_path / "p3-steady.toml"
    path.write_text(prototype_to_toml(steady))
    loaded = load_prototype(path)
    assert loaded.model["mean_speed"] == "steady"
    bad = path.read_text().replace('mean_speed = "steady"', 'mean_speed = "tail"')
    path.write_text(bad)
    with pytest.raises(ParameterError) as exc:
        load_prototype(path)
    assert exc.value.key == "model.mean_speed" and "'run', 'steady'" in str(exc.value) and "'tail'" in str(exc.value)
    with pytest.raises(ParameterError, match="mean_speed"):
        profile(p3, [1.0], 1.0, progress=False, mean_speed="tail")
    with pytest.raises(ParameterError, match="energy"):
        profile(steady, [1.0], 1.0, progress=False, energy=True)


def test_profile_under_the_steady_reading(p3):
    freqs = [0.5, 1.2]
    prof = profile(p3, freqs, 25.0, progress=False, mean_speed="steady")
    assert prof.reading == "steady" and prof.converged.all()
    direct = run_steady(p3, p3.omega_for_pulse_rate(np.array(freqs)))
    np.testing.assert_allclose(prof.mean_speed, direct.mean_speed, rtol=1e-12)
    run = profile(p3, freqs, 25.0, progress=False)
    assert run.reading == "run" and run.converged is None
    assert np.all(prof.mean_speed > run.mean_speed)
    d = prof.to_dict()
    assert d["mean_speed_reading"] == "steady" and len(d["steady_seconds"]) == 2


def test_cli_profile_mean_speed_steady_json(capsys):
    import json

    assert main(["profile", "prototype3", "--freqs", "1.0", "--mean-speed", "steady", "--json", "--no-progress"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["mean_speed_reading"] == "steady" and out["converged"] == [True]
    assert out["mean_speed_m_per_s"][0] > 0.05


@pytest.mark.slow
def test_lower_v_e_under_the_steady_reading_moves_every_maximum_down_alike():
    """The issue: "the steady cycle average (lower V_e then gives falling branches, for every
    prototype alike)". What the model gives: under "steady" the maximum sits at about 3 f_sync for
    every prototype (P1 2.7, P2 3.0, P3 3.2 x f_sync at V_e = 0.005 m/s^2), so lowering V_e moves it
    down for all alike; at V_e = 0.005 m/s^2 P2's 0.73-2.6 and P3's 0.88-1.5 pps both lie on the
    falling branch (P3's rising claim then fails), P1's maximum (0.725 pps) is still inside
    0.5-2.0. The paper's 25 s runs put P3's maximum higher (1.775 pps; the start-up dominates)."""
    from softjet_env.paper.performance_profile import profile_many
    from softjet_env.paper.protocol import claim_of, frequency_grid

    freqs = frequency_grid(0.275, 2.375, 0.3)
    names = ("prototype1", "prototype2", "prototype3")
    protos = [load_prototype(n).replace(v_e=0.005) for n in names]
    steady = profile_many(protos, freqs, 25.0, progress=False, mean_speed="steady")
    branches = []
    for p, prof in zip(protos, steady, strict=True):
        assert prof.converged.all()
        assert abs(prof.argmax_frequency - 3.0 * p.f_sync) <= 0.3  # within the grid step
        lo, hi, _ = claim_of(p.name)
        branches.append(prof.branch(lo, min(hi, freqs[-1])))
    assert branches == ["peak inside", "falling", "falling"]
    run = profile_many(protos[2:], freqs, 25.0, progress=False)[0]
    assert run.argmax_frequency > steady[2].argmax_frequency + 0.5
