"""The "mujoco" surge backend for N vehicles (sim/many.py DataSimulator: N MjData of one model on
the compiled loop of sim/data_loop.py) against the independent "batch" backend (mujoco.batch, its
own per-simulation model fields and thread pool), bit for bit; and its Python reference loop.

INDEPENDENT: BatchSimulator steps through ``mujoco.batch`` with expanded per-vehicle fields and
the per-step writes of hull_mapping.write_step on (N,) views; DataSimulator writes the shared
model's fields per vehicle from a numba loop calling C ``mj_step``. Equal bits mean the same
mapping of the same hull onto the same MuJoCo arithmetic, whatever the threads' split.
"""

import logging
import pickle

import numpy as np
import pytest

import softjet_env
from softjet_env.errors import ParameterError
from softjet_env.sim import backends
from softjet_env.sim.batched import BatchSimulator
from softjet_env.sim.many import DataSimulator
from softjet_env.sim.protocol import Simulator
from softjet_env.sim.single import MujocoSimulator

N = 5


def _pair(law, nthread, **kw):
    p = softjet_env.load_prototype("prototype3")
    sims = (BatchSimulator(p, N, nthread=1, added_mass_law=law, **kw),
            DataSimulator(p, N, nthread=nthread, added_mass_law=law, **kw))
    for s in sims:
        s.set_coefficients(c_d=np.linspace(0.6, 1.4, N), added_mass=np.linspace(0.01, 0.05, N),
                           c_s=np.linspace(0.9, 1.1, N))
        s.reset(alpha0=np.linspace(0.0, 3.0, N), u0=np.linspace(0.0, 0.1, N))
    return sims


def _same(a, b):
    for name in ("x", "u", "time", "unstable"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    np.testing.assert_array_equal(a.shell.eps, b.shell.eps)


@pytest.mark.parametrize("law,nthread", [("constant", 1), ("constant", 2), ("shape", 2)])
def test_n_mjdata_follow_the_batch_bit_for_bit(law, nthread):
    batch, many = _pair(law, nthread)
    assert isinstance(many, Simulator) and many.physics_loop == "compiled"
    rng = np.random.default_rng(1)
    for k in range(12):
        omega = rng.uniform(2.0, 20.0, N)
        ra, rb = batch.step(omega, 40), many.step(omega, 40)
        np.testing.assert_array_equal(ra.hull_speed, rb.hull_speed)
        if k == 5:  # a partial reset, with its own speeds
            for s in (batch, many):
                s.reset([1, 3], alpha0=1.0, u0=np.array([0.02, 0.03]))
    _same(batch, many)
    assert many.time[0] == pytest.approx(12 * 40 * 1e-3)
    # a snapshot of the batch continues on N MjData (the same keys), and a pickled copy too
    copy = pickle.loads(pickle.dumps(many))
    again = DataSimulator(batch.prototype, N, nthread=1, added_mass_law=law)
    again.set_state(batch.get_state())
    for s in (batch, many, copy, again):
        s.step(np.full(N, 9.0), 60)
    for s in (many, copy, again):
        _same(batch, s)


def test_the_python_loop_is_the_compiled_loop():
    _, fast = _pair("shape", 1)
    _, ref = _pair("shape", 1)
    ref.use_compiled_loop = False
    assert ref.physics_loop == "python"
    for omega in (4.0, 12.0, 18.0):
        np.testing.assert_array_equal(fast.step(np.full(N, omega), 30).hull_speed,
                                      ref.step(np.full(N, omega), 30).hull_speed)
    _same(fast, ref)


def test_a_bad_state_is_flagged_and_logged_as_by_the_batch(caplog):
    batch, many = _pair("constant", 2)
    logs = []
    for s in (batch, many):
        caplog.clear()
        with caplog.at_level(logging.WARNING, logger="softjet_env.mujoco"):
            state = s.get_state()
            state["qvel"][2] = 1e300  # MuJoCo's BADQVEL (above mjMAXVAL) at vehicle 2
            s.set_state(state)
            s.step(np.full(N, 5.0), 10)
            s.step(np.full(N, 5.0), 10)  # counted again, not logged again
        # MuJoCo's texts; the time each names is the step's (batch) or the interval's end
        logs.append(sorted(r.getMessage().split(" Time = ")[0] for r in caplog.records))
    assert many.unstable.tolist() == [False, False, True, False, False] == batch.unstable.tolist()
    assert logs[1] == logs[0] and len(logs[1]) == 3 and "QVEL" in logs[1][2], logs
    many.reset([2])
    assert not many.unstable.any()


def test_the_mujoco_backend_serves_any_n_and_renders_a_vehicle():
    p = softjet_env.load_prototype("prototype3")
    assert isinstance(backends.make_simulator(p, 1, backend="mujoco"), MujocoSimulator)
    many = backends.make_simulator(p, 3, backend="mujoco", nthread=1)
    assert isinstance(many, DataSimulator) and many.nthread == 1
    many.set_coefficients([1], c_d=1.3)
    many.reset()
    many.step(np.full(3, 8.0), 20)
    model, data = many.vehicle_data(1)
    assert model.geom_fluid[many.hull_geom, 1] == 0.5 * 1.3  # MuJoCo's blunt drag C_d / 2
    assert data.qpos[0] == many.x[1] and data.time == many.time[1]
    with pytest.raises(ParameterError, match="^backend: 'mujoco' runs one 6-DOF vehicle, got num_envs=2"):
        backends.make_simulator(p, 2, backend="mujoco", kind="6dof")
