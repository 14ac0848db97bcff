"""The paper's readings reach the 6-DOF simulator: SoftJet3D-v0 at nozzle angle 0 (fixed nozzle,
centre of buoyancy on the centre of mass: pure surge) follows SoftJet-v0 under each reading
(issue 25, item 3), while each reading moves SoftJet-v0 itself far more than the two differ."""

import gymnasium as gym
import numpy as np
import pytest

import softjet_env  # noqa: F401  (registers the environments)

# Changing commands (10 s): slow cranks (idle, refill and reengagement matter) and fast ones
# (the loaded speed matters), the same sequence for every case.
ACTIONS = np.repeat(np.random.default_rng(0).uniform(-1.0, 1.0, 12), 10)


def _speeds(env_id: str, **kw) -> np.ndarray:
    extra = dict(steerable_nozzle=False, cb_offset=0.0) if env_id == "SoftJet3D-v0" else {}
    env = gym.make(env_id, prototype="prototype3", task="cruise", **extra, **kw).unwrapped
    env.reset(seed=0)
    out = []
    for a in ACTIONS:
        action = [a] if env_id == "SoftJet-v0" else [a, 0.0, 0.0]
        info = env.step(np.array(action, dtype=np.float32))[4]
        out.append(info["x_velocity"] if env_id == "SoftJet-v0" else info["velocity"][0])
    return np.array(out)


@pytest.fixture(scope="module")
def default_1d():
    return _speeds("SoftJet-v0")


# Measured max |u_3D - u_1D| over these 120 steps (m/s): defaults 7.0e-5, ratchet 1.1e-4, free
# refill 7.0e-5, drop 8.7e-5, drop of 3 rad/s 5.6e-5, motor 5.4e-5; each reading moves
# SoftJet-v0 by 0.044-0.112 m/s from the defaults (the vehicle swims at up to 0.25 m/s).
@pytest.mark.parametrize("reading", [{"reengagement": "ratchet"}, {"refill": "free"}, {"loaded_speed": "drop"},
                                     {"loaded_speed": "drop", "speed_drop": 3.0}, {"loaded_speed": "motor"}],
                         ids=["ratchet", "free_refill", "drop", "speed_drop", "motor"])
def test_each_reading_reaches_the_free_body(reading, default_1d):
    u1 = _speeds("SoftJet-v0", **reading)
    u3 = _speeds("SoftJet3D-v0", **reading)
    assert np.abs(u1 - default_1d).max() > 0.03  # the reading changes the swim
    assert np.abs(u3 - u1).max() < 2e-4          # and the free body follows it


def test_the_free_body_reports_softjet_v0_s_energy_keys_with_its_values():
    """At nozzle angle 0 in pure surge the free body's energy info is SoftJet-v0's: the jet's terms
    are the same shell's (equal), the hull's (tau U, k |U|^3, the cost of transport) follow U within
    the two models' speed agreement (measured 3e-5, 1e-4, 9e-5 relative after 6 s)."""
    one = gym.make("SoftJet-v0", prototype="prototype3", task="cruise").unwrapped
    free = gym.make("SoftJet3D-v0", prototype="prototype3", task="cruise", steerable_nozzle=False,
                    cb_offset=0.0).unwrapped
    one.reset(seed=0)
    free.reset(seed=0)
    for _ in range(120):
        i1 = one.step(np.array([0.3], dtype=np.float32))[4]
        i3 = free.step(np.array([0.3, 0.0, 0.0], dtype=np.float32))[4]
    for key in ("jet_power", "jet_energy", "stroke_ratio"):
        assert i3[key] == i1[key] != 0.0
    for key in ("useful_power", "drag_power", "cost_of_transport"):
        assert i3[key] == pytest.approx(i1[key], rel=1e-3)
