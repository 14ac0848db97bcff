"""The shape-dependent added mass (docs/MODEL.md section 5a): the law, the momentum form, and the
MuJoCo backends against the reference integrator with the option on."""

from __future__ import annotations

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest

import softjet_env  # noqa: F401  (registers the environments)
from softjet_env.errors import ParameterError
from softjet_env.physics.added_mass import ShapeLaw, spheroid_added_mass
from softjet_env.physics.free_hull import FreeHull
from softjet_env.physics.hull import SurgeHull
from softjet_env.physics.reference import simulate_reference
from softjet_env.prototypes.prototype import RHO_WATER, load_prototype
from softjet_env.sim.batched import BatchSimulator
from softjet_env.sim.free_body import FreeBodyBatch, FreeBodyPhysics
from softjet_env.sim.single import MujocoSimulator

OMEGA = 7.65  # rad/s


def _run(sim, seconds, omega=OMEGA, interval=50):
    for _ in range(int(round(seconds / (interval * sim.physics_dt)))):
        sim.step(omega, interval)


def test_the_law_is_lambs_spheroid_of_the_current_volume():
    """s(V) = m(a, b sqrt(V / V_max)) / m(a, b), computed here directly from Lamb's closed forms."""
    p = load_prototype("prototype3")
    a, b = 0.5 * p.shell_length, p.sections[0].radius
    law = ShapeLaw(a, b, p.v_max)
    full = spheroid_added_mass(a, b)
    v = np.linspace(p.v_max - p.max_ejected_volume, p.v_max, 13)
    for col, name in ((0, "m11"), (1, "m22"), (2, "m55")):
        s, ds = law.scale(v, col)
        direct = [getattr(spheroid_added_mass(a, b * math.sqrt(x / p.v_max)), name) / getattr(full, name) for x in v]
        np.testing.assert_allclose(s, direct, rtol=1e-6)
        h = 1e-9  # m^3
        fd = [(getattr(spheroid_added_mass(a, b * math.sqrt((x + h) / p.v_max)), name)
               - getattr(spheroid_added_mass(a, b * math.sqrt((x - h) / p.v_max)), name)) / (2 * h * getattr(full, name))
              for x in v[1:-1]]
        np.testing.assert_allclose(ds[1:-1], fd, rtol=1e-4)
    s, _ = law.scale(p.v_max)
    assert s == pytest.approx(1.0, abs=1e-15)  # X_AM at the full shell
    s_min, _ = law.scale(p.v_max - p.max_ejected_volume)
    assert 0.4 < s_min < 0.5  # P3's full stroke: 47 % of X_AM
    hull = SurgeHull.from_prototype(p, added_mass_law="shape")
    assert hull.added_mass_matrix(p.v_max)[0, 0] == pytest.approx(p.added_mass, rel=1e-15)
    constant = SurgeHull.from_prototype(p)
    np.testing.assert_array_equal(constant.added_mass_matrix(v)[:, 0, 0], p.added_mass)
    np.testing.assert_array_equal(constant.added_mass_rate(v, np.ones_like(v)), 0.0)


@dataclasses.dataclass(frozen=True)
class _FixedBodyHull(SurgeHull):
    """A body of constant mass and no drag whose added mass follows the shell: the momentum
    (M + m_a) U is then a constant of the motion."""

    def body_mass(self, water_volume):
        return np.full(np.shape(water_volume), self.mass + RHO_WATER * self.v_max)

    def drag(self, velocity):
        return 0.0 * velocity


@pytest.mark.parametrize("name", ["prototype1", "prototype3"])
def test_momentum_with_shrinking_added_mass_is_conserved(name):
    """Thrust and drag off, the shell still pumps: (M + m_a(t)) U stays at its initial value while
    m_a swings by 27 g (P1) or 55 g (P3). Measured over 10 s at dt = 1 ms: largest drift 1.2e-5
    (P1) and 1.1e-4 (P3) relative (2 ms: 1.3e-5, 6.4e-5; 0.5 ms: 6.7e-6, 1.9e-5): the step-held
    mass and rate at the crank events, where the flow jumps inside a step. Without the momentum
    term U would stay put and (M + m_a) U swing by 3.5 % (P1), 7 % (P3)."""
    p = load_prototype(name)
    hull = _FixedBodyHull(**{f.name: getattr(SurgeHull.from_prototype(p, added_mass_law="shape"), f.name)
                             for f in dataclasses.fields(SurgeHull)})
    u0, dt = 0.1, 1e-3
    res = simulate_reference(p, OMEGA, 10.0, dt=dt, thrust=False, hull=hull, u0=u0)
    v_end = res.water_volume - res.flow * (0.5 * dt)  # the volume at the step ends, where U is
    total = hull.body_mass(v_end) + hull.added_mass_matrix(v_end)[:, 0, 0]
    p0 = (hull.body_mass(res.water_volume0) + hull.added_mass_matrix(res.water_volume0)[0, 0]) * u0
    drift = np.abs(total * res.U / p0 - 1.0)
    assert np.max(drift) < 2e-4
    assert np.ptp(total) / total[0] > 0.03  # the mass did swing: a constant U would fail by 3 %
    assert np.ptp(res.U) / u0 > 0.03  # the speed followed it


@pytest.mark.parametrize("name", ["prototype1", "prototype2", "prototype3"])
def test_mujoco_equals_reference_with_the_shape_law(name):
    p = load_prototype(name)
    ref = simulate_reference(p, OMEGA, 25.0, hull=SurgeHull.from_prototype(p, added_mass_law="shape"))
    const = simulate_reference(p, OMEGA, 25.0)
    sim = MujocoSimulator(p, added_mass_law="shape")
    _run(sim, 25.0)
    assert float(sim.x[0]) / 25.0 == pytest.approx(ref.mean_speed, rel=1e-4)
    assert abs(ref.mean_speed / const.mean_speed - 1.0) > 1e-3  # the option changes the answer


def test_batch_equals_single_with_the_shape_law():
    p = load_prototype("prototype3")
    omegas = np.array([4.0, 7.65, 12.0])
    batch = BatchSimulator(p, 3, added_mass_law="shape", nthread=1)
    batch.set_coefficients([2], added_mass=0.9 * p.added_mass)
    singles = [MujocoSimulator(p, added_mass_law="shape") for _ in omegas]
    singles[2].set_coefficients(added_mass=0.9 * p.added_mass)
    assert singles[2].hull.added_mass_law == "shape"  # randomizing X_AM keeps the law
    for _ in range(60):  # 3 s
        batch.step(omegas, 50)
        for s, w in zip(singles, omegas, strict=True):
            s.step(float(w), 50)
    for i, s in enumerate(singles):
        assert batch.x[i] == pytest.approx(float(s.x[0]), rel=1e-9, abs=1e-12)
        assert batch.u[i] == pytest.approx(float(s.u[0]), rel=1e-9, abs=1e-12)


def test_free_body_surge_limit_with_the_shape_law():
    """The 6-DOF hull, centre of buoyancy on the centre of mass, the shape law: eq 9 in its
    momentum form, the reference's 25 s mean speed within 1e-4; the batch equals the single."""
    p = load_prototype("prototype3")
    ref = simulate_reference(p, OMEGA, 25.0, hull=SurgeHull.from_prototype(p, added_mass_law="shape"))
    hull = FreeHull.from_prototype(p, cb_offset=0.0, added_mass_law="shape")
    sim = FreeBodyPhysics(p, hull=hull)
    _run(sim, 25.0)
    assert sim.position[0, 0] / sim.time[0] == pytest.approx(ref.mean_speed, rel=1e-4)
    assert np.max(np.abs(sim.position[0][1:])) < 1e-6
    steer = FreeHull.from_prototype(p, steerable_nozzle=True, added_mass_law="shape")
    batch = FreeBodyBatch(p, 2, hull=steer, nthread=1)
    singles = [FreeBodyPhysics(p, hull=steer) for _ in range(2)]
    cmds = [(0.2, -0.3), (-0.1, 0.4)]
    for _ in range(20):
        batch.step(np.array([OMEGA, 12.0]), 50, np.array(cmds))
        for s, w, c in zip(singles, (OMEGA, 12.0), cmds, strict=True):
            s.step(w, 50, c)
    for i, s in enumerate(singles):
        np.testing.assert_allclose(batch.qpos[i], s.data.qpos, atol=1e-9)
        np.testing.assert_allclose(batch.qvel[i], s.data.qvel, atol=1e-9)


def test_env_option():
    env = gym.make("SoftJet-v0", prototype="prototype3", added_mass="shape").unwrapped
    assert env.core.simulator.hull.added_mass_law == "shape"
    env.reset(seed=0)
    for _ in range(20):
        obs, *_ = env.step(np.array([0.0], dtype=np.float32))
    assert np.all(np.isfinite(obs))
    vec = gym.make_vec("SoftJet-v0", num_envs=2, vectorization_mode="vector_entry_point", added_mass="shape")
    assert vec.unwrapped.core.simulator.hull.added_mass_law == "shape"
    vec.close()
    free = gym.make("SoftJet3D-v0", prototype="prototype3", task="cruise", added_mass="shape").unwrapped
    assert free.core.simulator.hull.added_mass_law == "shape"
    with pytest.raises(ParameterError, match="added_mass"):
        gym.make("SoftJet-v0", added_mass="shrinking")
