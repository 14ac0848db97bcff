"""The whole energy account, battery to wake (docs/ENERGY.md section 8; issue 26 items 1-2).

A coarse grid here (P3 at issue 26's three crank speeds, both drive paths, the shape law, the
three simulators at one speed); the full grid is eval/energy_table.py --closure.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from softjet_env import load_prototype, simulate_reference
from softjet_env.paper import energy_flow as ef
from softjet_env.physics import energy as en
from softjet_env.physics import motor as mo
from softjet_env.physics.hull import SurgeHull
from softjet_env.sim.energy_runs import account_hull, record_series
from softjet_env.sim.free_body import FreeBodyPhysics


@pytest.mark.parametrize("loaded_speed", ["ratio", "motor"])
@pytest.mark.parametrize("omega", [5.96, 7.65, 15.0])
def test_cycle_account_closes_and_the_stores_return(p3, omega, loaded_speed):
    r = simulate_reference(p3, omega, 14.0, loaded_speed=loaded_speed)
    acc = en.cycle_account(p3, r.series())
    assert acc.cycles >= 4
    assert acc.relative_residual < 1e-3
    # over whole cycles from contraction end to contraction end the stores are back (eps = eps_max, Q = 0)
    assert abs(acc.elastic_change) < 1e-5 * acc.input
    assert abs(acc.column_change) < 1e-5 * acc.input
    # the cavity pressure's steady part is Bernoulli on the jet speed: no loss at the nozzle
    assert abs(acc.nozzle_loss) < 1e-12 * acc.input
    # the jet's energy out and in, from the run's own jet power
    assert acc.jet_out + acc.jet_in == pytest.approx(
        float(np.sum(r.jet_power[_window(r, p3)]) * r.dt), rel=1e-12)
    if loaded_speed == "motor":  # V i = R i^2 + b (G omega)^2 + tau_c omega, per step exactly
        assert acc.input == acc.electrical
        assert acc.links["motor"] == pytest.approx(0.0, abs=1e-12 * acc.input)
        assert acc.winding_loss > 0 and acc.friction_loss > 0
    else:  # an ideal crank pays what the cable asks
        assert acc.drive_mismatch == 0.0 and acc.input == acc.cable_work


def _window(r, p):
    ends = en.contraction_ends(r.series(), mo.ShellLoad(p))
    ends = ends[ends >= r.t.size // 2]
    return slice(int(ends[0]), int(ends[-1]))


def test_the_refill_takes_its_energy_from_the_elastic_store(p3, load3):
    """While the cable is slack the shell follows eps_max - V_e s^2; the force model's F_e was built
    so that the wall needs no force there (F_e + p dV' = 0) wherever F_e > 0: no constraint work."""
    r = simulate_reference(p3, 7.65, 12.0)
    s = r.series()
    slack = ~s.taut & (load3.elastic_force(s.eps) > 0.05)
    assert slack.sum() > 1000
    f = load3.elastic_force(s.eps) + load3.dv(s.eps) * load3.pressure(s.eps, s.eps_rate, -2.0 * load3.v_e)
    assert np.max(np.abs(f[slack])) < 1e-9
    # and E_e is the integral of F_e: its slope is F_e (central differences)
    e = np.linspace(1e-3, load3.top - 1e-3, 7)
    h = 1e-6
    slope = (load3.elastic_energy(e + h) - load3.elastic_energy(e - h)) / (2 * h)
    np.testing.assert_allclose(slope, load3.elastic_force(e), rtol=2e-3, atol=1e-4)


def test_impulsive_work_is_the_water_columns_jump_at_each_tightening(p3, load3):
    """Above f_sync the cable tightens on a shell still refilling: the flow jumps from the refill's
    to the crank's at (alpha*, eps*), and the water column's energy 1/2 rho L_eff C_f Q^2 / A_nz
    jumps with it, paid by no force of the model."""
    r = simulate_reference(p3, 15.0, 12.0)
    s = r.series()
    acc = en.cycle_account(p3, s)
    ends = en.contraction_ends(s, load3)
    ends = ends[ends >= s.n_steps // 2]
    tight = np.nonzero(s.taut[1:] & ~s.taut[:-1])[0] + 1
    tight = tight[(tight > ends[0]) & (tight < ends[-1])]
    assert tight.size == acc.cycles

    def column(q):
        c_f = np.where(q > 0, p3.c_f_out, p3.c_f_in)
        return 0.5 * 1000.0 * load3.l_eff * c_f * q * q / p3.nozzle_area

    eps = s.eps[tight]
    q_refill = load3.dv(eps) * -2.0 * np.sqrt(load3.v_e * (load3.top - eps))
    q_crank = load3.dv(eps) * load3.crank_profile(s.alpha[tight])[1] * s.crank_speed[tight]
    expected = float(np.sum(column(q_crank) - column(q_refill)))
    assert acc.impulsive_work == pytest.approx(expected, rel=2e-2)
    assert acc.impulsive_work > 0.1 * acc.input  # a model defect worth naming


def test_simulate_crank_path_closes(p3, load3):
    run = mo.simulate_crank(p3, 7.65, 12.0, 5e-4, load=load3)
    acc = en.cycle_account(p3, en.crank_series(run, load3), load=load3)
    assert acc.relative_residual < 1e-3
    assert acc.input == acc.electrical > acc.shaft_work > 0.0
    assert acc.useful_work == 0.0 and acc.wake == pytest.approx(acc.jet_out + acc.jet_in)


@pytest.mark.parametrize("name", ["prototype1", "prototype3"])
def test_shape_added_mass_balance_closes(name):
    """Issue 26: the shape law's balance was off by 0.96 % (P1) and 1.95 % (P3): the kinetic energy
    kept X_AM and the balance lacked +1/2 (dm_a/dt) U^2 (docs/ENERGY.md section 2)."""
    p = load_prototype(name)
    hull = SurgeHull.from_prototype(p, added_mass_law="shape")
    r = simulate_reference(p, 7.65, 25.0, hull=hull)
    b = r.energy_balance()
    assert b.relative_residual < 1e-4
    assert b.added_mass_flux_energy != 0.0
    # the term is the step sum of 1/2 (dm_a/dt) U^2 from the hull's own rate
    rate = hull.added_mass_rate(r.water_volume, r.flow)[:, 0, 0]
    u_a = np.concatenate([[0.0], r.U[:-1]])
    hand = float(np.sum(0.25 * rate * (u_a ** 2 + r.U ** 2)) * r.dt)
    assert b.added_mass_flux_energy == pytest.approx(hand, rel=1e-12)
    assert en.cycle_account(p, r.series(), hull=hull).relative_residual < 1e-3


@pytest.fixture(scope="module")
def run3d(p3):
    """SoftJet3D-v0's simulator under the motor reading, 10 s at 7.65 rad/s, with its hull."""
    sim = FreeBodyPhysics(p3, loaded_speed="motor")
    return record_series(sim, 7.65, 10.0), account_hull(sim), sim


def test_the_6dof_hull_side_is_mujocos_own_step(p3, run3d):
    """Each step's K(v_b) - K(v_a) equals dt F . v_mean with every force the simulator and MuJoCo
    apply (an independent sum of the recorded forces), so the 6-DOF hull line closes to rounding;
    the off-axis terms (gravity, buoyancy, Coriolis, gyroscopic) are small."""
    s, hull, sim = run3d
    h = s.hull_powers
    assert np.max(np.abs(h["closure"])) < 1e-12 * np.max(h["ke_b"])
    assert sim.energy_log is None  # the recorder is off again
    acc = en.cycle_account(p3, s, hull=hull)
    assert abs(acc.links["hull"]) < 1e-9 * acc.useful_work
    assert abs(acc.other_hull) < 1e-3 * acc.useful_work
    # the surge hull's terms of the same run: the 6-DOF hull is nearly a surge hull at nozzle angle 0
    surge = en.cycle_account(p3, dataclasses.replace(s, hull_powers=None), hull=hull)
    assert surge.drag == pytest.approx(acc.drag, rel=2e-2)


def test_simulators_close(p3, run3d):
    """SoftJet-v0's and SoftJet3D-v0's simulators against the reference integrator (motor reading)."""
    ref = ef.closure_case(p3, "reference", 7.65, loaded_speed="motor", seconds=10.0)
    rows = [ef.closure_case(p3, "mujoco", 7.65, loaded_speed="motor", seconds=10.0),
            en.cycle_account(p3, run3d[0], hull=run3d[1]).to_dict()]
    for row in rows:
        assert row["cycles"] >= 4
        assert row["relative_residual"] < 1e-3
        # the same actuator: the drive side is the reference's to rounding
        assert row["electrical_J"] == pytest.approx(ref["electrical_J"], rel=1e-12)
        assert row["useful_work_J"] == pytest.approx(ref["useful_work_J"], rel=5e-3)


def test_account_per_control_interval_adds_up_and_bad_windows(p3):
    r = simulate_reference(p3, 7.65, 3.0, loaded_speed="motor")
    s = r.series()
    parts = en.interval_accounts(p3, s, 50)  # 50 ms control intervals
    assert len(parts) == 60 and parts[0].duration == pytest.approx(0.05)
    whole = en.account(p3, s)
    for key in ("electrical", "winding_loss", "shaft_work", "cable_work", "jet_out", "jet_in",
                "useful_work", "drag", "mass_flux", "pressure_work", "constraint_work_slack"):
        assert sum(getattr(a, key) for a in parts) == pytest.approx(getattr(whole, key), rel=1e-12, abs=1e-15)
    # the stores telescope: the intervals' changes add up to the run's (the boundaries' two sides
    # differ only by the flow's jumps, which the impulsive work holds)
    assert sum(a.kinetic_body + a.kinetic_water + a.kinetic_added for a in parts) == pytest.approx(
        whole.kinetic_body + whole.kinetic_water + whole.kinetic_added, rel=1e-9)
    assert max(abs(a.residual) for a in parts) < 1e-3 * whole.input
    with pytest.raises(ValueError, match="start"):
        en.account(p3, s, start=10, stop=10)
    with pytest.raises(ValueError, match="steps_per_interval"):
        en.interval_accounts(p3, s, 0)


def test_energy_flow_figure(p3, tmp_path):
    data = ef.flow_accounts([p3], (7.65,), seconds=8.0)
    png, js = ef.plot_energy_flow(data, tmp_path / "flow.png")
    assert png.stat().st_size > 1000
    d = json.loads(js.read_text())
    per = d["prototypes"]["prototype3"]["7.65"]["per_cycle_J"]
    assert sum(v for k, v in per.items() if k != "input") == pytest.approx(per["input"], rel=1e-3)


def test_a_fast_kinematic_crank_does_no_cable_work_and_the_jumps_pay_the_jet():
    """P1 at 25 rad/s under C_tau: the tightening's jump gives the water column more energy than
    the stroke needs, so the taut cable never has to pull (F_req <= 0: "cannot push" all along) and
    the shaft work is 0; the account still closes over its gross input (the energy the kinematics
    injects), and the closure measure says so."""
    p1 = load_prototype("prototype1")
    row = ef.closure_case(p1, "reference", 25.0, seconds=10.0)
    assert row["cycles"] >= 10
    assert row["input_J"] == 0.0 and row["cable_work_J"] == 0.0 and row["relative_residual"] is None
    assert row["impulsive_work_J"] > row["jet_out_J"]  # the jumps give more than the jet carries out
    assert row["constraint_work_taut_J"] < 0.0
    assert ef.closure_of(row) == row["gross_relative_residual"] < 1e-3
    motor = ef.closure_case(p1, "reference", 25.0, loaded_speed="motor", seconds=10.0)
    assert ef.closure_of(motor) == motor["relative_residual"] < 1e-3
    summary = ef.closure_summary([row, motor])
    assert summary["zero_shaft_work_cases"] == 1
    assert summary["max_residual_over_electrical"] == motor["relative_residual"]
