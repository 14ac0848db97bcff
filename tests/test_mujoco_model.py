"""The MuJoCo hull: facts about MuJoCo's fluid model and the eq 9 mapping (docs/MODEL.md section 5)."""

import math

import mujoco
import numpy as np
import pytest

from softjet_env import load_prototype, simulate_reference
from softjet_env.physics.hull import SurgeHull
from softjet_env.prototypes.prototype import RHO_WATER
from softjet_env.sim.mjcf import build_mjcf
from softjet_env.sim.single import MujocoSimulator

PROTOTYPES = ["prototype1", "prototype2", "prototype3"]


def _bare_ellipsoid(armature: float, fluid: bool = True) -> tuple[mujoco.MjModel, mujoco.MjData]:
    shape = 'fluidshape="ellipsoid" fluidcoef="0.6 0.25 1.5 1.0 1.0"' if fluid else ""
    xml = f"""<mujoco><option timestep="0.001" density="1000" viscosity="0.0009" gravity="0 0 0"/>
      <worldbody><body><joint type="slide" axis="1 0 0" armature="{armature}"/>
      <geom type="ellipsoid" size="0.08 0.03 0.03" mass="0.4" {shape}/></body></worldbody></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    return m, mujoco.MjData(m)


def test_ellipsoid_fluid_model_has_no_added_mass_acceleration_term():
    # Pushed from rest, the fluid forces vanish with the speed, so any added-mass reaction would
    # show as a <F/m acceleration at the first step. MuJoCo gives exactly F/m.
    m, d = _bare_ellipsoid(armature=0.0)
    d.qfrc_applied[0] = 0.3
    mujoco.mj_forward(m, d)
    assert d.qacc[0] == pytest.approx(0.3 / 0.4, rel=1e-12)


def test_armature_acts_as_added_mass():
    m, d = _bare_ellipsoid(armature=0.1027)
    d.qfrc_applied[0] = 0.3
    mujoco.mj_forward(m, d)
    assert d.qacc[0] == pytest.approx(0.3 / (0.4 + 0.1027), rel=1e-12)


@pytest.mark.parametrize("name", PROTOTYPES)
def test_surge_drag_equals_eq9_over_speeds(name):
    p = load_prototype(name)
    ph = MujocoSimulator(p)
    ph.reset()
    m, d = ph.model, ph.data
    for u in [-0.2, -0.05, 0.001, 0.01, 0.05, 0.1, 0.3, 1.0]:
        d.qvel[0] = u
        mujoco.mj_forward(m, d)
        expected = -0.5 * RHO_WATER * p.c_d * math.pi * p.sections[0].radius ** 2 * u * abs(u)
        total = d.qfrc_passive[0]  # fluid force plus the joint damping that cancels Stokes' term
        assert total == pytest.approx(expected, rel=1e-9, abs=1e-15)


def test_water_viscosity_is_set_and_its_stokes_term_cancelled():
    p = load_prototype("prototype3")
    ph = MujocoSimulator(p)
    ph.reset()
    assert ph.model.opt.viscosity == pytest.approx(0.0009)
    ph.data.qvel[0] = 0.05
    mujoco.mj_forward(ph.model, ph.data)
    stokes = SurgeHull.from_prototype(p).stokes_damping
    # The fluid model alone carries the Stokes term; the joint damping takes it back out.
    fluid_only = ph.data.qfrc_fluid[0]
    quad = -0.5 * RHO_WATER * p.c_d * p.a_ref * 0.05**2
    assert fluid_only == pytest.approx(quad - stokes * 0.05, rel=1e-9)


def test_mass_update_changes_the_acceleration():
    p = load_prototype("prototype3")
    ph = MujocoSimulator(p)
    ph.reset()
    for body_mass in [0.5, 0.6, 0.666]:
        ph.set_mass(body_mass)
        ph.data.qvel[0] = 0.0
        ph.data.qfrc_applied[0] = 0.2
        mujoco.mj_forward(ph.model, ph.data)
        assert ph.data.qacc[0] == pytest.approx(0.2 / (body_mass + p.added_mass), rel=1e-12)


def test_model_settings():
    p = load_prototype("prototype2")
    m = mujoco.MjModel.from_xml_string(build_mjcf(p, 0.002))
    assert m.opt.timestep == 0.002
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert m.opt.density == RHO_WATER
    assert m.dof_armature[0] == pytest.approx(p.added_mass)
    hull = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "hull")
    np.testing.assert_allclose(m.geom_size[hull], [p.shell_length / 2, 0.04, 0.04])
    assert m.body_mass[1] == pytest.approx(p.mass + RHO_WATER * p.v_max)


@pytest.mark.parametrize("name", PROTOTYPES)
def test_agrees_with_reference_integrator(name):
    """25 s mean speed within 1e-4 and speed traces within 2e-4 RMS of the mean, three crank speeds.

    Measured 2026-12-14: mean speed 7.6e-6..3.64e-5 relative, RMS trace difference 1.3e-5..6.34e-5
    of the mean speed (largest: prototype3 at omega_sync).
    """
    p = load_prototype(name)
    omegas = [0.5 * p.omega_sync, p.omega_sync, 2.0 * p.omega_sync]
    ph = MujocoSimulator(p)
    for w in omegas:
        ph.reset()
        us = np.empty(500)
        for k in range(500):
            ph.step(w, 50)
            us[k] = ph.u[0]
        ref = simulate_reference(p, w, 25.0, 1e-3)
        mean_env = ph.x[0] / 25.0
        assert mean_env == pytest.approx(ref.mean_speed, rel=1e-4)
        rms = np.sqrt(np.mean((us - ref.U[49::50]) ** 2))
        assert rms < 2e-4 * abs(ref.mean_speed)


def test_warnings_are_routed_once_and_simulators_build_on_threads_at_once(monkeypatch):
    """route_mujoco_warnings touches MuJoCo's callback functions only on its first call: their
    getter and setter block on a mutex while holding the GIL, and simulators built at once on
    worker threads (as the Fig 21 sweep builds them) deadlocked inside them."""
    import threading

    from softjet_env.sim import mjcf
    from softjet_env.sim.batched import BatchSimulator

    mjcf.route_mujoco_warnings()
    assert mujoco.get_mju_user_warning() is not None  # ours, or one the user installed

    def forbidden(*args):
        raise AssertionError("MuJoCo's callback functions called after the first routing")

    monkeypatch.setattr(mujoco, "get_mju_user_warning", forbidden)
    monkeypatch.setattr(mujoco, "set_mju_user_warning", forbidden)
    p = load_prototype("prototype3")
    errors, sims = [], []

    def build():
        try:
            for _ in range(5):
                sim = BatchSimulator(p, 4, nthread=1)
                sim.reset()
                sim.step(15.0, 50)
                sims.append(sim)
        except BaseException as exc:  # noqa: BLE001 - reported below
            errors.append(exc)

    threads = [threading.Thread(target=build) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    assert not any(t.is_alive() for t in threads), "a thread hung"
    assert errors == [] and len(sims) == 15
    assert all(np.all(s.u > 0.0) for s in sims)  # each swam
