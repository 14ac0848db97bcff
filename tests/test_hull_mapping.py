"""The hull-to-MuJoCo mapping written once (sim/hull_mapping.py) and the batched backends'
snapshots written once (sim/batch_state.py), issue 24 item 2."""

import pickle

import numpy as np
import pytest

from softjet_env.physics.actuator import Actuator
from softjet_env.physics.hull import SurgeHull
from softjet_env.prototypes import load_prototype
from softjet_env.prototypes.prototype import RHO_WATER
from softjet_env.sim.batched import BatchSimulator
from softjet_env.sim.free_body import FreeBodyBatch
from softjet_env.sim.hull_mapping import surge_inputs
from softjet_env.sim.single import MujocoSimulator

P = load_prototype("prototype3")


@pytest.mark.parametrize("law", ["constant", "shape"])
def test_surge_inputs_are_the_hulls_mass_matrix_rate_and_stokes_compensation(law):
    hull = SurgeHull.from_prototype(P, added_mass_law=law)
    act = Actuator(P, 2)
    act.reset(alpha=0.3)
    res = act.advance(np.array([8.0, 12.0]), 1e-3, 200)
    inputs = surge_inputs(hull, np.full(2, hull.added_mass), res)
    water = res.water_volume
    # dof_M0 = M_th + rho V + X_AM s(V): the hull's own mass matrix (physics/hull.py)
    np.testing.assert_allclose(inputs.m0, hull.mass_matrix(water)[..., 0, 0], rtol=1e-15)
    np.testing.assert_allclose(inputs.body_mass_end, hull.mass + RHO_WATER * water[-1], rtol=1e-15)
    assert inputs.d0 == -hull.stokes_damping < 0.0
    np.testing.assert_array_equal(inputs.thrust, res.thrust)
    if law == "constant":
        assert inputs.half is None
        # the empty shell: M_th + X_AM
        assert inputs.m0.min() >= hull.mass + hull.added_mass
    else:
        np.testing.assert_allclose(inputs.half, -0.5 * hull.added_mass_rate(water, res.flow)[..., 0, 0],
                                   rtol=1e-15)
        assert np.abs(inputs.half).max() > 0.0


@pytest.mark.parametrize("law", ["constant", "shape"])
@pytest.mark.parametrize("compiled_loop", [True, False])
def test_single_and_batch_follow_the_same_mapping_bit_for_bit(law, compiled_loop):
    single = MujocoSimulator(P, added_mass_law=law)
    single.use_compiled_loop = compiled_loop
    batch = BatchSimulator(P, 1, added_mass_law=law, nthread=1)
    for sim in (single, batch):
        sim.reset(alpha0=0.2, u0=0.01)
    for omega in (6.0, 14.0, 9.0):
        a = single.step(omega, 50)
        b = batch.step(omega, 50)
        np.testing.assert_array_equal(a.hull_speed, b.hull_speed)
    np.testing.assert_array_equal(single.x, batch.x)
    assert single.get_state()["body_mass"][0] == batch.get_state()["body_mass"][0]
    assert single.model.dof_damping[0] == batch.hull.stokes_damping * -1.0


def _continue(sim, steps):
    for omega in (7.0, 13.0):
        sim.step(np.full(sim.n, omega), steps)
    return sim.qpos.copy()


@pytest.mark.parametrize("make", [lambda: BatchSimulator(P, 3, added_mass_law="shape", nthread=1),
                                  lambda: FreeBodyBatch(P, 3, nthread=1)], ids=["surge", "6dof"])
def test_batched_backends_pickle_and_continue_bit_for_bit(make):
    sim = make()
    sim.set_coefficients(c_d=np.array([1.0, 1.2, 1.4]), added_mass=np.array([0.08, 0.1, 0.12]))
    sim.reset()
    sim.step(np.array([5.0, 10.0, 15.0]), 40)
    copy = pickle.loads(pickle.dumps(sim))
    assert type(copy) is type(sim) and copy.n == 3
    np.testing.assert_array_equal(copy.c_d, [1.0, 1.2, 1.4])
    np.testing.assert_array_equal(_continue(sim, 30), _continue(copy, 30))
