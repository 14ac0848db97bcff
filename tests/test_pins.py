"""Regression pins: numbers the model produced, kept so that any change to the model shows.

Every test here is a PIN, not an independent check: its expected value was measured with this
code (2026-12-14, commit d95a7bd, MuJoCo 4.0.1, numpy on x86-64) and written in. A failing pin
means the model's output changed; if the change is intended, re-measure, update the number and
its comment, and say why in CHANGELOG.md. The independent checks of the same quantities live in
test_independent_actuator.py, test_paths_physics.py, test_mujoco_model.py and test_reference.py.

Tolerances are far above floating-point noise (1e-15 relative) and far below any model change
worth noticing.
"""

from __future__ import annotations

import numpy as np
import pytest

from softjet_env import load_prototype, simulate_reference
from softjet_env.paper.performance_profile import profile
from softjet_env.paper.table_calibration import calibrate_loaded_speed, calibrate_stretch
from softjet_env.physics.actuator import Actuator

P3_TEST_OMEGA = 7.65  # rad/s, P3's test (paper section 4.2, 1.13 pps)
PIN_REL = 1e-7


def test_pin_p3_mean_speed_25_s_at_7_65():
    # PIN: measured 2026-12-14 with simulate_reference("prototype3", 7.65, 25.0, 1e-3)
    # (default motor T = 0.05 s, control_dt 0.05 s): 0.07224524415791485 m/s, 28 pulses, no idle.
    # The MuJoCo environment gave 0.0722474430406918 m/s (agreement 3.0e-5, tested in
    # test_mujoco_model.py); a change means the model changed.
    r = simulate_reference(load_prototype("prototype3"), P3_TEST_OMEGA, 25.0, 1e-3)
    assert r.mean_speed == pytest.approx(0.07224524415791485, rel=PIN_REL)
    assert r.pulses == 28
    assert r.idle_time == 0.0


def test_pin_fig17_impulses_per_cycle():
    # PIN: measured 2026-12-14 with Actuator(prototype3, motor T = 0.05 s) at 7.65 rad/s, dt 1 ms,
    # one step per advance; the cycle runs from the 3rd release to the 4th (steps 2294..3179):
    # expulsion impulse 0.04973291881898788 N s, ingestion impulse -0.03794424881834582 N s
    # (successive cycles differ by 1e-8 and 1.4e-6 relative: the sampling phase of the release).
    p = load_prototype("prototype3")
    act = Actuator(p, 1)
    thrust, pulses = np.empty(3300), np.empty(3300, dtype=int)
    for k in range(3300):
        thrust[k] = act.advance(P3_TEST_OMEGA, 1e-3, 1).thrust[0, 0]
        pulses[k] = act.pulses[0]
    starts = np.nonzero(np.diff(pulses) > 0)[0] + 1
    np.testing.assert_array_equal(starts[:4], [524, 1409, 2294, 3179])
    cycle = thrust[starts[2]:starts[3]]
    assert cycle[cycle > 0].sum() * 1e-3 == pytest.approx(0.04973291881898788, rel=1e-7)
    assert cycle[cycle < 0].sum() * 1e-3 == pytest.approx(-0.03794424881834582, rel=1e-7)


# PIN: the calibrated coefficients as written in assets/prototypes/*.toml by
# `softjet calibrate-tables --write` (docs/MODEL.md section 7), 10 significant digits.
CALIBRATED = {"prototype1": (0.6544507264, 59e-6), "prototype2": (1.102495272, 100e-6),
              "prototype3": (0.6305007493, 120e-6)}
C_TAU = 0.8658535421


@pytest.mark.parametrize("name", sorted(CALIBRATED))
def test_pin_calibrated_c_s_and_c_tau(name):
    p = load_prototype(name)
    c_s, volume = CALIBRATED[name]
    assert p.c_s == pytest.approx(c_s, rel=1e-12)
    assert p.c_tau == pytest.approx(C_TAU, rel=1e-12)
    # Recomputing the calibration gives the stored value to the file's 10 digits
    # (measured: P3 C_s 0.6305007493453226, relative 7e-11).
    assert calibrate_stretch(p, volume) == pytest.approx(c_s, rel=1e-9)


def test_pin_calibrated_c_tau_recomputed():
    # measured 2026-12-14: calibrate_loaded_speed(P3, 7.65, 1.13) = 0.8658535420977735
    p = load_prototype("prototype3")
    assert calibrate_loaded_speed(p, P3_TEST_OMEGA, 1.13) == pytest.approx(C_TAU, rel=1e-9)


# PIN: Fig 21 argmax per prototype. Measured 2026-12-14 on the paper's full grid (41 frequencies
# 0.125..3.125 pps, 25 s, profile(name, paper_frequencies(), 25.0)): argmax 3.125 pps for
# prototype1 (0.0879065 m/s) and prototype3 (0.2086483 m/s), still rising at the grid's end;
# 2.825 pps for prototype2 (0.0902902 m/s). The reduced grids below hold the argmax and its
# neighbours of the full grid, so that the run takes ~1 s per prototype.
PROFILE_PINS = {
    "prototype1": ([2.975, 3.05, 3.125], 2, 0.08790651),
    "prototype2": ([2.75, 2.825, 2.9], 1, 0.09029016),
    "prototype3": ([2.975, 3.05, 3.125], 2, 0.20864834),
}


@pytest.mark.parametrize("name", sorted(PROFILE_PINS))
def test_pin_fig21_profile_argmax(name):
    freqs, index, speed = PROFILE_PINS[name]
    prof = profile(name, freqs, 25.0, progress=False)
    assert prof.argmax_index == index
    assert prof.argmax_frequency == pytest.approx(freqs[index], abs=1e-12)
    assert prof.max_speed == pytest.approx(speed, rel=1e-6)  # printed to 8 digits when measured
