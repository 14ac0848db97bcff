"""The speed work changes no number: every shortcut against the plain computation it replaces."""

import mujoco
import numpy as np
import pytest

import softjet_env
from softjet_env.sim.batched import BatchSimulator
from softjet_env.sim.mjcf import hull_only_model
from softjet_env.sim.single import MujocoSimulator, compile_model, skip_unused_stages

D = mujoco.mjtDisableBit


@pytest.mark.parametrize("name", ["prototype1", "prototype2", "prototype3"])
def test_skipped_stages_change_no_number(name):
    """The hull model with collision and constraints skipped steps bit for bit like the full one,
    through a random thrust history and a varying mass (what the simulators write per step)."""
    p = softjet_env.load_prototype(name)
    full, d_full = hull_only_model(p)
    assert not full.opt.disableflags & D.mjDSBL_CONTACT
    fast = compile_model(p, 1e-3)
    assert fast.opt.disableflags & D.mjDSBL_CONTACT and fast.opt.disableflags & D.mjDSBL_CONSTRAINT
    assert fast.opt.disableflags & D.mjDSBL_AUTORESET  # the model's own flag is kept
    d_fast = mujoco.MjData(fast)
    rng = np.random.default_rng(1)
    forces = rng.uniform(-0.5, 1.0, 3000)
    masses = full.dof_M0[0] + rng.uniform(0.0, 0.3, 3000)
    for f, m0 in zip(forces, masses, strict=True):
        for m, d in ((full, d_full), (fast, d_fast)):
            m.dof_M0[0] = m0
            d.qfrc_applied[0] = f
            mujoco.mj_step(m, d)
    assert d_fast.qvel[0] == d_full.qvel[0] and d_fast.qpos[0] == d_full.qpos[0]
    assert abs(d_full.qpos[0]) > 0.1  # it moved


def test_a_model_that_can_collide_keeps_its_stages():
    xml = """<mujoco><worldbody><geom type="plane" size="1 1 0.1"/>
      <body pos="0 0 1"><freejoint/><geom type="sphere" size="0.1"/></body></worldbody></mujoco>"""
    m = skip_unused_stages(mujoco.MjModel.from_xml_string(xml))
    assert not m.opt.disableflags & (D.mjDSBL_CONTACT | D.mjDSBL_CONSTRAINT)
    xml = """<mujoco><worldbody><body><joint type="slide" range="-1 1"/>
      <geom type="sphere" size="0.1" contype="0" conaffinity="0"/></body></worldbody></mujoco>"""
    m = skip_unused_stages(mujoco.MjModel.from_xml_string(xml))
    assert m.opt.disableflags & D.mjDSBL_CONTACT and not m.opt.disableflags & D.mjDSBL_CONSTRAINT


def test_simulators_step_the_pruned_model():
    p = softjet_env.load_prototype("prototype3")
    for sim in (MujocoSimulator(p), BatchSimulator(p, 3)):
        assert sim.model.opt.disableflags & D.mjDSBL_CONSTRAINT


def test_batch_vehicle_model_carries_its_mass_and_added_mass():
    """Body mass and armature are kept per vehicle outside mujoco.batch (no stage of mj_step reads
    them once dof_M0 is set); a materialized vehicle model still carries them, equal to what a
    single simulator with the same coefficients and command holds."""
    p = softjet_env.load_prototype("prototype3")
    b = BatchSimulator(p, 3)
    b.set_coefficients(added_mass=[0.05, 0.1, 0.2], c_d=[0.5, 0.6, 0.7])
    b.reset()
    b.step([4.0, 8.0, 12.0], 120)
    s = MujocoSimulator(p)
    s.set_coefficients(added_mass=0.2, c_d=0.7)
    s.reset()
    s.step(12.0, 120)
    model, data = b.vehicle_data(2)
    assert model.dof_armature[0] == s.model.dof_armature[0] == 0.2
    assert model.body_mass[b.hull_body] == s.model.body_mass[s.hull_body]
    assert model.body_mass[b.hull_body] > p.mass  # the hull holds water
    assert model.dof_M0[0] == s.model.dof_M0[0]
    assert model.geom_fluid[b.hull_geom, 1] == s.model.geom_fluid[s.hull_geom, 1]
    assert data.qvel[0] == s.data.qvel[0] and data.qpos[0] == s.data.qpos[0]
    assert b.get_state()["body_mass"][2] == s.get_state()["body_mass"][0]


def test_profile_threads_give_the_in_process_numbers():
    """The Fig 21 sweep's prototypes on threads of one process (mujoco.batch releases the GIL)
    give exactly the numbers of running them one after the other."""
    from softjet_env.paper.performance_profile import profile_many

    freqs = [0.4, 1.1, 2.3]
    names = ["prototype1", "prototype2", "prototype3"]
    seq = profile_many(names, freqs, 0.6, progress=False, workers=1)
    par = profile_many(names, freqs, 0.6, progress=False, workers=3)
    assert [p.prototype for p in par] == [p.prototype for p in seq]
    for a, b in zip(seq, par, strict=True):
        np.testing.assert_array_equal(a.mean_speed, b.mean_speed)
        np.testing.assert_array_equal(a.pulse_rate, b.pulse_rate)
    assert len({float(p.mean_speed[1]) for p in par}) == 3  # three different vehicles


def test_longer_sweep_chunks_move_results_by_rounding_only(monkeypatch):
    """run_batch steps 250 physics steps per simulator call (was 50): the interval origin's
    rounding moves positions by ~1e-14 relative, the pulse counts not at all."""
    import softjet_env.paper.performance_profile as pp

    p = softjet_env.load_prototype("prototype3")
    omegas = p.omega_for_pulse_rate(np.array([0.3, 0.9, 1.6, 2.5, 3.1]))
    assert pp._CHUNK == 250
    x_long, pulses_long, _, _ = pp.run_batch(p, omegas, 2.0)
    monkeypatch.setattr(pp, "_CHUNK", 50)
    x_short, pulses_short, _, _ = pp.run_batch(p, omegas, 2.0)
    np.testing.assert_array_equal(pulses_long, pulses_short)
    assert np.all(pulses_long >= 1)
    np.testing.assert_allclose(x_long, x_short, rtol=1e-12, atol=0.0)
    assert np.all(x_long > 0.0)


def test_a_failing_profile_thread_stops_the_others(monkeypatch):
    """An error in one prototype's thread reaches the caller at once, and the other threads stop
    at their next progress report instead of running their batches to the end."""
    import softjet_env.paper.performance_profile as pp

    real = pp._profile_one
    reports = []

    def fake(p, freqs, seconds, physics_dt, motor_time_constant, report, *args):
        if p.name == "prototype2":
            raise RuntimeError("boom in prototype2")

        def counting(s):
            reports.append(p.name)
            report(s)

        return real(p, freqs, seconds, physics_dt, motor_time_constant, counting, *args)

    monkeypatch.setattr(pp, "_profile_one", fake)
    with pytest.raises(RuntimeError, match="boom in prototype2"):
        pp.profile_many(["prototype1", "prototype2", "prototype3"], [0.5, 1.5], 20.0, progress=False,
                        workers=3)
    # 20 s runs report every 0.5 simulated s: 80 reports from the other two if they ran to the end
    assert len(reports) < 40
