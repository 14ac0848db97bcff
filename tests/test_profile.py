"""The Fig 21 profile: the paper's grid, agreement with the reference integrator, the analysis."""

from __future__ import annotations

import json

import numpy as np
import pytest

from softjet_env import ParameterError, load_prototype, simulate_reference
from softjet_env.paper.performance_profile import (
    classify_branch,
    low_frequency_minimum,
    peak_frequency,
    profile,
    profile_many,
)
from softjet_env.paper.protocol import frequency_grid, paper_frequencies, parse_freqs


def test_paper_grid_is_41_frequencies_from_0125_to_3125():
    f = paper_frequencies()
    assert f.size == 41
    assert f[0] == pytest.approx(0.125, abs=1e-12)
    assert f[-1] == pytest.approx(3.125, abs=1e-12)
    np.testing.assert_allclose(np.diff(f), 0.075, atol=1e-12)
    np.testing.assert_allclose(parse_freqs("0.125:3.125:0.075"), f)
    np.testing.assert_allclose(parse_freqs("0.5, 1.0,2"), [0.5, 1.0, 2.0])


@pytest.mark.parametrize("bad", ["1:2", "a:b:c", "1:0.5:0.1", "0:1:0.1", "1:2:0", "", "-1,2"])
def test_bad_frequency_specs_are_refused(bad):
    with pytest.raises(ParameterError):
        parse_freqs(bad)


def test_profile_mean_speed_matches_reference_integrator():
    # 25 s from rest at 1.13 pps (P3's validation frequency): BatchSimulator vs the numpy integrator.
    p = load_prototype("prototype3")
    prof = profile(p, [1.13], 25.0, progress=False)
    ref = simulate_reference(p, float(p.omega_for_pulse_rate(1.13)), 25.0, 1e-3)
    assert prof.mean_speed[0] == pytest.approx(ref.mean_speed, rel=1e-4)  # measured 3.0e-5
    assert prof.omegas[0] == pytest.approx(float(p.omega_for_pulse_rate(1.13)))
    # pulses counted over the run: the start-up costs less than one pulse
    assert ref.pulses / 25.0 == pytest.approx(prof.pulse_rate[0], abs=1.0 / 25.0 + 1e-12)
    assert 1.13 - 2.0 / 25.0 <= prof.pulse_rate[0] <= 1.13 + 1e-9


def test_profile_threads_give_the_same_numbers_as_in_process():
    freqs = [0.5, 1.5]
    a = profile_many(["prototype1", "prototype3"], freqs, 1.0, progress=False, workers=1)
    b = profile_many(["prototype1", "prototype3"], freqs, 1.0, progress=False, workers=2)
    for pa, pb in zip(a, b, strict=True):
        assert pa.prototype == pb.prototype
        np.testing.assert_array_equal(pa.mean_speed, pb.mean_speed)
        np.testing.assert_array_equal(pa.pulse_rate, pb.pulse_rate)
    json.dumps(a[0].to_dict(), allow_nan=False)


def test_branch_classification_on_a_synthetic_curve():
    f = frequency_grid()
    v = 0.05 - 0.02 * (f - 1.5) ** 2  # maximum at 1.5 pps
    assert classify_branch(f, v, 0.5, 1.2) == "rising"
    assert classify_branch(f, v, 1.8, 2.6) == "falling"
    assert classify_branch(f, v, 1.0, 2.0) == "peak inside"
    assert classify_branch(f, -v, 1.0, 2.0) == "minimum inside"
    assert classify_branch(f, v, 0.53, 1.47) == "rising"  # ends off the grid
    assert peak_frequency(f, v) == pytest.approx(1.5, abs=1e-9)
    with pytest.raises(ParameterError):
        classify_branch(f, v, 2.0, 4.0)
    with pytest.raises(ParameterError):
        classify_branch(f, v, 1.0, 1.0)


def test_low_frequency_minimum_is_below_the_maximum():
    f = frequency_grid()
    # suction wins near 0.3 pps (negative), maximum at 2 pps, lower again beyond
    v = -0.01 * np.exp(-((f - 0.3) / 0.15) ** 2) + 0.05 * np.exp(-((f - 2.0) / 0.8) ** 2)
    f_min, v_min = low_frequency_minimum(f, v)
    assert f_min == pytest.approx(0.275, abs=0.04)
    assert v_min < 0
    # a monotone curve: the minimum is the first point
    assert low_frequency_minimum(f, f)[0] == pytest.approx(0.125)


@pytest.mark.parametrize("spec", ["1000", "0.5,1000", "0.5:1000:100", "1e9"])
def test_pulse_rates_beyond_the_limit_are_refused_with_the_range(spec, capsys):
    from softjet_env.cli import main
    from softjet_env.limits import MAX_PULSE_RATE_PPS

    with pytest.raises(ParameterError, match=rf"must lie in \(0, {MAX_PULSE_RATE_PPS:g}\] pps"):
        parse_freqs(spec)
    assert main(["profile", "prototype3", "--freqs", spec, "--no-progress", "--seconds", "0.1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("softjet profile: error: --freqs") and f"{MAX_PULSE_RATE_PPS:g}] pps" in err


def test_profile_refuses_a_frequency_whose_crank_speed_the_simulator_cannot_turn():
    # 45 pps is a valid pulse rate, but P3 needs pi f (1 + 1/C_tau) = 304 rad/s > the 2 pi / (20 dt)
    # = 314 rad/s cap only at a coarser step: at dt = 2 ms the cap is 157 rad/s.
    from softjet_env.limits import max_crank_speed

    p = load_prototype("prototype3")
    w = float(p.omega_for_pulse_rate(45.0))
    assert w > max_crank_speed(2e-3)
    with pytest.raises(ParameterError, match="freqs: must lie in"):
        profile(p, [45.0], 0.1, physics_dt=2e-3, progress=False)
    with pytest.raises(ParameterError, match="profile's|freqs"):
        profile_many(["prototype3"], [0.0], 0.1, progress=False)
