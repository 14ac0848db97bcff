"""SoftJet3D-v0's ``heading`` task across the cut at +-pi (issue 29).

The heading error is wrap(psi* - psi), the shorter way round; here it is computed as
atan2(sin d, cos d) (or math.remainder), not with the task's modulus, for vehicles whose heading
crosses +-pi and for commanded headings on either side of the cut.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest

import softjet_env  # noqa: F401  (registers the environments)
from softjet_env.envs.softjet3d import SoftJet3DConfig
from softjet_env.envs.tasks3d import Heading3D, StepSummary
from softjet_env.rl.heading_controller import HeadingController

NEAR_CUT = math.pi - 0.3  # rad: a commanded heading 0.3 rad short of the cut


def _error(target, psi):
    """The shorter signed angle from psi to target (rad), in (-pi, pi)."""
    d = target - psi
    return math.atan2(math.sin(d), math.cos(d))


def _yaw(psi):
    """(N, 3, 3) body-to-world rotations of headings psi (rad) about the vertical."""
    c, s = np.cos(psi), np.sin(psi)
    R = np.zeros((len(psi), 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1], R[:, 2, 2] = c, -s, s, c, 1.0
    return R


def _env(**kw):
    return gym.make("SoftJet3D-v0", task="heading", heading_range=math.pi, **kw).unwrapped


@pytest.mark.parametrize("target", [NEAR_CUT, -NEAR_CUT, math.pi - 1e-6, -math.pi + 1e-6])
def test_heading_error_observation_and_reward_across_the_cut(target):
    """Headings from 0.5 rad before the cut to 0.5 rad after it, in both wrapped forms: the error
    entry is the shorter angle / pi, the reward's heading term -|error| / pi, continuous across."""
    psi = np.linspace(math.pi - 0.5, math.pi + 0.5, 41)
    psi = np.concatenate([psi, psi - 2.0 * math.pi])  # the same attitudes, written on either side
    n = psi.size
    config = SoftJet3DConfig.from_kwargs(task="heading", heading_range=math.pi)
    task = Heading3D(config, n)
    task.target_heading[:] = target
    p = np.tile([0.0, 0.0, -config.start_depth - 0.03], (n, 1))  # 3 cm below the commanded depth
    R = _yaw(psi)
    expected = np.array([_error(target, x) for x in psi])
    eh, ed = task.errors(p, R)
    np.testing.assert_allclose(eh, expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ed, -0.03, rtol=1e-9)  # z* - depth
    heading_entry, depth_entry = task.columns(SimpleNamespace(p=p, R=R), {}, np)
    np.testing.assert_allclose(heading_entry, expected / math.pi, rtol=0, atol=1e-12)
    np.testing.assert_allclose(depth_entry, -0.3, rtol=1e-9)  # / 0.1 m
    a = np.zeros((n, 3))
    reward, terms = task.reward(StepSummary(dx=np.zeros(n), control_dt=0.05, action=a, previous_action=a,
                                            p0=p, p1=p, R1=R))  # no progress, no command change
    np.testing.assert_allclose(terms["reward_heading_error"], -np.abs(expected) / math.pi, rtol=0, atol=1e-12)
    np.testing.assert_allclose(terms["reward_depth_error"], -0.3, rtol=1e-9)
    np.testing.assert_allclose(reward, -np.abs(expected) / math.pi - 0.3, rtol=0, atol=1e-12)
    assert task.finished() is None  # the heading task never completes
    assert np.max(np.abs(expected)) < 1.0  # every heading here is within 1 rad of the target
    half = psi.size // 2
    assert np.max(np.abs(np.diff(eh[:half]))) < 0.03  # continuous through the cut (steps of 0.025)


@pytest.mark.parametrize("target", [NEAR_CUT, -NEAR_CUT])
@pytest.mark.parametrize("turn", [1.0, -1.0])
def test_a_vehicle_turning_through_the_cut(target, turn):
    """P3 at full crank speed and full nozzle yaw turns at about 1 rad/s through +-pi (left for
    turn = +1: a negative nozzle yaw); each step's error entry, heading reward term and reward
    follow the formulas with the shorter angle, and the error never jumps."""
    env = _env(prototype="prototype3")
    obs, info = env.reset(seed=1)
    env.task.target_heading[:] = target
    index = [e.name for e in env.core.observation_entries].index("heading_error")
    action = np.array([1.0, 0.0, -turn], dtype=np.float32)
    prev = np.array([-1.0, 0.0, 0.0])
    e_psi = np.array([math.cos(target), math.sin(target), 0.0])  # the commanded direction
    z_t = info["target_depth"]
    headings, errors = [], []
    for _ in range(90):  # 4.5 s
        p0 = info["position"]
        obs, r, terminated, truncated, info = env.step(action)
        assert not (terminated or truncated)
        psi = info["euler"][2]
        e = _error(target, psi)
        ed = z_t + info["position"][2]
        expected = (np.dot(info["position"] - p0, e_psi) / 0.005 - abs(e) / math.pi - abs(ed) / 0.1
                    - 0.01 * np.sum((action - prev) ** 2))
        assert obs[index] == pytest.approx(e / math.pi, abs=1e-6)
        assert info["reward_heading_error"] == pytest.approx(-abs(e) / math.pi, abs=1e-12)
        assert r == pytest.approx(expected, rel=1e-6, abs=1e-9)
        headings.append(psi)
        errors.append(obs[index] * math.pi)
        prev = action.astype(float)
    unwrapped = np.unwrap(headings)
    assert np.max(turn * unwrapped) > math.pi + 0.5  # it crossed the cut, and went on
    cut = np.nonzero(np.abs(np.diff(headings)) > math.pi)[0]  # the steps whose heading crossed +-pi
    assert cut.size == 1
    jumps = np.abs(np.diff(errors))
    assert jumps[cut[0]] < 0.1  # ~0.05 rad a step: the error is continuous through the cut
    # it may jump by 2 pi only where the heading passes psi* + pi, the point opposite the target
    errors = np.abs(np.array(errors))
    far = np.nonzero(jumps > 0.1)[0]
    assert np.all(errors[far] > math.pi - 0.1) and np.all(errors[far + 1] > math.pi - 0.1)
    assert np.max(errors) <= math.pi


def test_the_heading_controller_holds_a_heading_on_the_cut():
    """psi* = pi - 0.05: P3's 0.17 rad limit cycle about it crosses +-pi (30 times in the last
    10 s of 20 s, measured) and the controller, reading the error entry, still holds it: every
    error within 0.25 rad after 10 s (measured 0.172; with the error unwrapped it is 3.1 rad)."""
    env = _env(prototype="prototype3")
    ctrl = HeadingController.for_env(env)
    env.reset(seed=0)
    target = math.pi - 0.05
    env.task.target_heading[:] = target
    obs = env.core.observations()[0]
    headings = []
    for _ in range(400):
        obs, _, _, _, info = env.step(ctrl(obs))
        headings.append(info["euler"][2])
    late = np.array(headings[200:])
    assert max(abs(_error(target, x)) for x in late) < 0.25
    assert np.sum(np.abs(np.diff(late)) > math.pi) >= 5  # it did swing across the cut
