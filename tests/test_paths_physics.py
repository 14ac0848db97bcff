"""What the simulator actually computes, checked on every code path against formulas written here.

INDEPENDENT: the expected thrust is eq 13 in docs/MODEL.md section 4's form,
tau = rho C_f sign(Q) Q^2 / A_nz with C_f = C_f1 for outflow and C_f2 for inflow, computed here
from the interval's own flow; the expected flow is the prototype's table slope d(dV)/deps times the
step's eps_rate, and the expected water volume V_max - dV(eps) (eq 5). For the hull, the mass
matrix MuJoCo used in every physics step (recorded around mujoco.mj_step and the batch's step)
must be M_th + rho V(t) + X_AM with V(t) that step's water volume (eq 9, docs/MODEL.md section 5),
and the generalized force that step's thrust.

Paths: the actuator's N = 1 path with and without crank events in an interval, its vectorized
path with and without events, the single environment and the batched environment.
"""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import softjet_env  # noqa: F401  (registers SoftJet-v0)
from softjet_env import compiled, load_prototype
from softjet_env.physics.actuator import Actuator

RHO = 1000.0
NAMES = ("prototype1", "prototype2", "prototype3")


def expected_thrust(p, flow):
    c_f = np.where(flow > 0.0, p.c_f_out, p.c_f_in)
    return RHO * c_f * np.sign(flow) * flow**2 / p.nozzle_area


def check_interval(p, res):
    """The interval's thrust, flow and volumes against eqs 5 and 13 (relative to their scales)."""
    flow = res.flow
    q_scale = max(np.max(np.abs(flow)), 1e-30)
    # measured 0 (the same operations in another order): 1e-12 of the scale leaves rounding room
    np.testing.assert_allclose(res.thrust, expected_thrust(p, flow), rtol=1e-12,
                               atol=1e-12 * RHO * q_scale**2 / p.nozzle_area)
    assert np.all(np.sign(res.thrust) == np.sign(flow))  # forward on expulsion, back on ingestion
    # flow = d(dV)/deps * d eps/dt: against the linear lookup of the prototype's table (what
    # docs/MODEL.md section 2 says the hot loop uses; measured equal, 0) and against the
    # prototype's smooth d(dV)/deps (measured <= 7e-7 of the scale, the lookup's error)
    grid, values, slopes = p.volume_lookup
    np.testing.assert_allclose(flow, np.interp(res.eps, grid, slopes) * res.eps_rate, rtol=1e-12,
                               atol=1e-14 * q_scale)
    np.testing.assert_allclose(flow, p.dejected_volume_deps(res.eps) * res.eps_rate, rtol=0,
                               atol=2e-6 * q_scale)
    np.testing.assert_allclose(res.ejected_volume, np.interp(res.eps, grid, values), rtol=1e-12,
                               atol=1e-14 * p.max_ejected_volume)  # measured equal
    np.testing.assert_allclose(res.ejected_volume, p.ejected_volume(res.eps), rtol=0,
                               atol=1e-7 * p.max_ejected_volume)  # measured <= 3e-8
    np.testing.assert_allclose(res.water_volume, p.v_max - res.ejected_volume, rtol=1e-15, atol=0)


def _walk(act, commands, chunk=50, dt=1e-3):
    """Advance and check every interval; count intervals with and without a crank event."""
    kinds = {True: 0, False: 0}
    for c in commands:
        before = act.pulses.copy(), act.mode.copy()
        res = act.advance(c, dt, chunk)
        check_interval(act.prototype, res)
        kinds[bool(np.any(act.mode != before[1]) or np.any(act.pulses != before[0]))] += 1
    return kinds


@pytest.mark.parametrize("name", NAMES)
def test_thrust_and_flow_on_the_scalar_path(name):
    p = load_prototype(name)
    for omega in (0.8 * p.omega_sync, 2.0 * p.omega_sync):
        kinds = _walk(Actuator(p, 1), [omega] * 60)
        assert kinds[True] >= 3 and kinds[False] >= 3


@pytest.mark.parametrize("name", NAMES)
def test_thrust_and_flow_on_the_vectorized_path(name):
    p = load_prototype(name)
    omegas = np.array([0.3, 0.9, 1.5, 2.5]) * p.omega_sync
    act = Actuator(p, 4, c_tau=[0.8, p.c_tau, 0.9, 0.7], motor_time_constant=[0.0, 0.05, 0.02, 0.1])
    kinds = _walk(act, [omegas] * 40 + [omegas * 0.01] * 5)  # the slow tail: no event for anyone
    assert kinds[True] >= 5 and kinds[False] >= 5


def test_thrust_sign_follows_the_jet_direction_with_other_coefficients():
    # Coefficients far from the defaults, so that swapping C_f1 and C_f2 or dropping A_nz shows.
    p = load_prototype("prototype3").replace(c_f_out=0.9, c_f_in=0.3, nozzle_area=2.0e-4)
    act = Actuator(p, 1, motor_time_constant=0.0)
    ins = outs = 0
    for _ in range(80):
        res = act.advance(9.0, 1e-3, 50)
        check_interval(p, res)
        ins += int(np.sum(res.flow < 0))
        outs += int(np.sum(res.flow > 0))
    assert ins > 100 and outs > 100


# -- the hull's mass at every physics step --------------------------------------------------------
# MuJoCo 4 names the (sparse) mass matrix M; MuJoCo 3 called it qM.
_MASS_FIELD = "M" if hasattr(mujoco.MjData(mujoco.MjModel.from_xml_string("<mujoco/>")), "M") else "qM"


def _mass_matrix(d):
    return getattr(d, _MASS_FIELD)


class _Recorder:
    """Records the actuator's interval results and MuJoCo's mass matrix and force per step."""

    def __init__(self, monkeypatch):
        self.results, self.mass, self.force = [], [], []
        real_advance = Actuator.advance

        def advance(act, *args, **kwargs):
            res = real_advance(act, *args, **kwargs)
            self.results.append(res)
            return res

        monkeypatch.setattr(Actuator, "advance", advance)
        self._monkeypatch = monkeypatch

    def wrap_mj_step(self):
        real = mujoco.mj_step

        def step(m, d, *args):
            real(m, d, *args)
            # after mj_step, qM is the mass matrix the step integrated with
            self.mass.append(np.array([_mass_matrix(d)[0]]))
            self.force.append(np.array([d.qfrc_applied[0]]))

        self._monkeypatch.setattr(mujoco, "mj_step", step)

    def wrap_batch_step(self, batch):
        real = batch.step
        qm = batch.bind(_MASS_FIELD)
        qfrc = batch.bind("qfrc_applied")

        def step(*args, **kwargs):
            real(*args, **kwargs)
            # "derived fields describe the state before the last substep": the step's own qM
            self.mass.append(qm[:, 0].copy())
            self.force.append(qfrc[:, 0].copy())

        self._monkeypatch.setattr(batch, "step", step)


def _find_batch(obj, depth=4):
    """The mujoco.batch.Batch inside a vector env, wherever the refactor puts it."""
    from mujoco.batch import Batch

    if isinstance(obj, Batch):
        return obj
    if depth == 0 or not hasattr(obj, "__dict__"):
        return None
    for value in vars(obj).values():
        found = _find_batch(value, depth - 1)
        if found is not None:
            return found
    return None


def _check_mass(rec, p, x_am):
    water = np.concatenate([r.water_volume for r in rec.results], axis=0)
    thrust = np.concatenate([r.thrust for r in rec.results], axis=0)
    mass = np.array(rec.mass)
    assert mass.shape == water.shape  # one record per physics step
    expected = p.mass + RHO * water + x_am
    # measured: equal to rounding (<= 2e-16 relative)
    np.testing.assert_allclose(mass, expected, rtol=1e-13, atol=0)
    np.testing.assert_allclose(np.array(rec.force), thrust, rtol=0, atol=0)
    # the mass really moves within a control interval (one stroke is ~15% of it)
    assert np.ptp(mass[:50], axis=0).max() > 1e-4 * mass.max()


@pytest.mark.parametrize("name", ["prototype1", "prototype3"])
def test_single_env_holds_the_water_mass_at_every_physics_step(monkeypatch, name):
    p = load_prototype(name)
    # the recorder wraps the binding's mujoco.mj_step, which the Python loop (the reference) calls;
    # the compiled loop writes the same mass and force per step (tests/test_single_loop.py)
    previous = compiled.set_enabled(False)
    try:
        env = gym.make("SoftJet-v0", prototype=name)
        env.reset(seed=0)
        rec = _Recorder(monkeypatch)
        rec.wrap_mj_step()
        for k in range(60):
            env.step(np.array([0.6 if k < 30 else -0.2], dtype=np.float32))
    finally:
        compiled.set_enabled(previous)
    _check_mass(rec, p, p.added_mass)


def test_batched_env_holds_the_water_mass_at_every_physics_step(monkeypatch):
    p = load_prototype("prototype3")
    venv = gym.make_vec("SoftJet-v0", num_envs=3, vectorization_mode="vector_entry_point",
                        reset_noise_scale=0.5, backend="batch")  # the mujoco.batch path's writes
    venv.reset(seed=3)
    rec = _Recorder(monkeypatch)
    batch = _find_batch(venv)
    assert batch is not None
    rec.wrap_batch_step(batch)
    acts = np.array([[0.8], [0.0], [-0.5]], dtype=np.float32)
    for _ in range(40):
        venv.step(acts)
    _check_mass(rec, p, p.added_mass)
