"""The stroke ratio L/D of each pulse (issue 27 item 4): the shell model's per-pulse ejected volume
against the volume series it produces and the full stroke's closed form; the environments' info."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import softjet_env  # noqa: F401  (registers the environments)
from softjet_env.physics.actuator import Actuator
from softjet_env.prototypes.prototype import load_prototype
from softjet_env.sim.protocol import ShellState


def test_a_refilled_pulse_ejects_the_full_stroke_and_its_l_over_d_is_the_closed_form():
    """At 0.5 pps the shell refills before each pull: every pulse ejects dV(C_s 2 l), the paper's
    59 mL for P1 (C_s is calibrated to it), and L/D = V / (A_nz sqrt(4 A_nz / pi))."""
    p = load_prototype("prototype1")
    act = Actuator(p, 1)
    shell = ShellState(act, p)
    assert act.pulse_volume[0] == 0.0 and shell.stroke_ratio[0] == 0.0  # no pulse yet
    for _ in range(100):
        act.advance(float(p.omega_for_pulse_rate(0.5)), 1e-3, 50)
    assert act.pulses[0] >= 2
    assert act.pulse_volume[0] == pytest.approx(59e-6, rel=1e-8)
    a = p.nozzle_area
    assert shell.stroke_ratio[0] == pytest.approx(59e-6 / (a * math.sqrt(4.0 * a / math.pi)), rel=1e-8)


@pytest.mark.parametrize("reading", [None, "ratchet"])
def test_pulse_volume_is_the_volume_series_rise_over_its_contraction(reading):
    """Above synchronization the cable tightens before the shell has refilled: each pulse ejects
    only the rise of dV from its tightening (the series' minimum since the last pulse) to the full
    pull (its maximum). Checked at every pulse of a 6 s run against the per-step dV samples
    (dt = 0.1 ms: the minimum is a kink, sampled to within a step's change)."""
    p = load_prototype("prototype3")
    omega = 12.0  # rad/s: about 1.8 pps, beyond f_sync = 1.24 pps
    act = Actuator(p, 1, reengagement=reading)
    dt, checked = 1e-4, 0
    lowest = math.inf  # the series' minimum since the last pulse
    for _ in range(600):
        before = int(act.pulses[0])
        res = act.advance(omega, dt, 100)
        dv = res.ejected_volume[:, 0]
        if int(act.pulses[0]) > before:  # one pulse per interval at most here
            assert int(act.pulses[0]) == before + 1
            k = int(np.argmax(dv))  # the full pull at alpha = pi
            lowest = min(lowest, float(dv[: k + 1].min()))
            if before > 0:  # the first pulse starts at the reset, not at a tightening
                assert act.pulse_volume[0] == pytest.approx(float(dv[k]) - lowest, rel=2e-3)
                checked += 1
            lowest = float(dv[k:].min())
        else:
            lowest = min(lowest, float(dv.min()))
    assert checked >= 4  # 5 pulses checked under the ratchet, 9 without
    if reading == "ratchet":  # re-engages only with a refilled shell: the full stroke each time
        assert act.pulse_volume[0] == pytest.approx(p.max_ejected_volume, rel=1e-9)
    else:
        assert act.pulse_volume[0] < 0.8 * p.max_ejected_volume  # 89 of 120 mL


def test_info_reports_the_last_pulse_stroke_ratio_in_both_environments():
    env = gym.make("SoftJet-v0", prototype="prototype3")
    env.reset(seed=0)
    info = {}
    for _ in range(60):
        _, _, _, _, info = env.step(np.array([0.0]))
    core = env.unwrapped
    shell = core.core.simulator.shell if hasattr(core, "core") else core.simulator.shell
    assert info["pulses"] >= 1
    assert info["stroke_ratio"] == pytest.approx(float(shell.stroke_ratio[0]), rel=1e-15)
    assert info["stroke_ratio"] == pytest.approx(
        float(shell.pulse_volume[0]) / (p_area := load_prototype("prototype3").nozzle_area)
        / math.sqrt(4.0 * p_area / math.pi), rel=1e-12)
    env.close()
    env3 = gym.make("SoftJet3D-v0", prototype="prototype3")
    env3.reset(seed=0)
    for _ in range(60):
        _, _, _, _, info3 = env3.step(env3.action_space.sample() * 0.0)
    assert info3["pulses"] >= 1 and info3["stroke_ratio"] > 0.0
    assert info3["stroke_ratio"] == pytest.approx(  # L/D = V / (A_nz sqrt(4 A_nz / pi)), as above
        float(env3.unwrapped.simulator.shell.pulse_volume[0]) / p_area / math.sqrt(4.0 * p_area / math.pi),
        rel=1e-12)
    env3.close()


def test_the_profile_json_holds_each_runs_last_pulse_stroke_ratio():
    """`softjet profile`'s JSON: at 0.5 pps P1's shell refills (the full 59 mL stroke, L/D 2.78),
    at 3 pps it does not."""
    from softjet_env.paper.performance_profile import profile

    p = load_prototype("prototype1")
    prof = profile(p, [0.5, 3.0], 6.0, progress=False)
    ratios = prof.to_dict()["stroke_ratio_last_pulse"]
    a = p.nozzle_area
    assert ratios[0] == pytest.approx(59e-6 / (a * math.sqrt(4.0 * a / math.pi)), rel=1e-8)
    assert 0.0 < ratios[1] < 0.5 * ratios[0]
