"""Energy accounting (softjet_env.physics.energy, docs/ENERGY.md): closed forms and eq 9's balance."""

from __future__ import annotations

import math

import numpy as np
import pytest

from softjet_env import ParameterError, load_prototype, simulate_reference
from softjet_env.physics import energy as en

PROTOS = ("prototype1", "prototype2", "prototype3")


def _constants(name="prototype3", **kw):
    return en.EnergyConstants.from_prototype(load_prototype(name), **kw)


# -- the balance of eq 9 over 25 s runs --------------------------------------------------------
@pytest.mark.parametrize("name", PROTOS)
@pytest.mark.parametrize("pps", [0.5, 1.13, 2.5])
def test_balance_closes_over_25_s(name, pps):
    # Through simulate_reference's own energy fields (docs/ENERGY.md section 7).
    p = load_prototype(name)
    r = simulate_reference(p, float(p.omega_for_pulse_rate(pps)), 25.0)
    b = r.energy_balance()
    # jet work = Delta KE + drag dissipation + the mass-flux term -1/2 dM/dt U^2
    assert b.relative_residual < 1e-3
    assert b.jet_work > 0.0 and b.drag_energy > 0.0
    # the mass-flux term matters at this tolerance: without it the balance would miss by > 5e-3
    assert abs(b.mass_flux_energy) > 5e-3 * b.jet_work
    # the drag energy is int k |U|^3 dt, independent of the reference's own drag series
    assert b.drag_energy == pytest.approx(-np.sum(r.drag * r.U) * r.dt, rel=2e-3)
    # the per-step fields against hand formulas on the raw series (trapezoid of the end speeds)
    u_a = np.r_[0.0, r.U[:-1]]
    q = np.where(r.flow > 0, p.c_f_out, p.c_f_in) * r.flow / p.nozzle_area
    assert np.allclose(r.jet_power, 0.5 * 1000.0 * np.abs(r.flow) * q**2, rtol=1e-12, atol=0)
    assert np.allclose(r.useful_power, r.thrust * 0.5 * (u_a + r.U), rtol=1e-12, atol=0)
    k = 0.5 * 1000.0 * p.c_d * p.a_ref
    assert np.allclose(r.drag_power, 0.5 * k * (np.abs(u_a) ** 3 + np.abs(r.U) ** 3), rtol=1e-12, atol=0)
    m_end = p.mass + 1000.0 * r.water_volume[-1] + p.added_mass
    assert r.kinetic_energy[-1] == pytest.approx(0.5 * m_end * r.U[-1] ** 2, rel=1e-12)
    assert r.water_volume0 == pytest.approx(p.v_max, rel=1e-12)  # from rest, shell unstrained
    # the episode summaries: E_jet / (M_th d), / g, E_jet / pulses, useful work over jet energy
    e_jet = np.sum(r.jet_power) * r.dt
    assert r.cost_of_transport() == pytest.approx(e_jet / (p.mass * r.x[-1]), rel=1e-6)
    assert r.dimensionless_cost() == pytest.approx(r.cost_of_transport() / 9.80665, rel=1e-12)
    assert r.energy_per_pulse == pytest.approx(e_jet / r.pulses, rel=1e-12)
    assert r.propulsive_efficiency == pytest.approx(b.jet_work / e_jet, rel=1e-12)
    # and the same as the accounting functions on the raw arrays
    c = en.EnergyConstants.from_prototype(p)
    b2 = en.energy_balance(r.thrust, r.flow, r.water_volume, r.U, r.dt, c, water_volume0=p.v_max)
    assert float(b.residual) == pytest.approx(float(b2.residual), rel=1e-9, abs=1e-15)
    d = r.energy_summary()
    assert d["cost_of_transport_J_per_kg_m"] == pytest.approx(r.cost_of_transport(), rel=1e-12)
    assert d["balance_relative_residual"] < 1e-3


def test_reference_without_the_thrust_does_no_jet_work():
    p = load_prototype("prototype1")
    r = simulate_reference(p, 9.0, 2.0, u0=0.05, thrust=False)
    assert np.all(r.useful_power == 0.0) and r.jet_energy > 0.0  # the shell still drives water
    b = r.energy_balance()
    # coasting with a pulsing shell: 0 = Delta KE + drag dissipation + the mass-flux term
    assert b.kinetic_energy_change < 0.0
    assert abs(float(b.residual)) < 1e-3 * b.drag_energy
    assert abs(b.mass_flux_energy) > 0.1 * b.drag_energy  # the term is needed to close it


def test_steady_cycles_hold_as_many_ingestions_as_expulsions():
    # Issue 26 item 6: Fig 17's claim (P3, 7.65 rad/s, 8 s) measured the impulse ratio over the
    # run's second half, 4.5 ingestions against 4.1 expulsions: 0.951. Over whole cycles: 0.763.
    p = load_prototype("prototype3")
    r = simulate_reference(p, 7.65, 8.0, 1e-3)

    def ratio(th):
        return -np.clip(th, None, 0).sum() / np.clip(th, 0, None).sum()

    assert ratio(r.thrust[r.t > 0.5 * r.duration]) == pytest.approx(0.9513, abs=1e-4)
    i0, i1 = en.steady_cycles(r.flow)
    starts = en.cycle_starts(r.flow)
    assert i0 == starts[starts >= r.flow.size // 2][0] and i1 == starts[-1] and i0 >= r.flow.size // 2
    assert r.flow[i0] > 0.0 >= r.flow[i0 - 1] and r.flow[i1] > 0.0 >= r.flow[i1 - 1]
    assert ratio(r.thrust[i0:i1]) == pytest.approx(0.7629, abs=1e-4)
    assert en.steady_cycles(r.flow, start=r.flow.size - 10) is None
    assert en.steady_cycles(r.flow, start=0)[0] == starts[0]


def test_balance_residual_shrinks_with_the_step():
    p = load_prototype("prototype3")
    c = en.EnergyConstants.from_prototype(p)
    res = []
    for dt in (2e-3, 1e-3, 5e-4):
        r = simulate_reference(p, 7.65, 10.0, dt=dt)
        b = en.energy_balance(r.thrust, r.flow, r.water_volume, r.U, r.dt, c, water_volume0=p.v_max)
        res.append(abs(float(b.residual)) / float(b.jet_work))
    assert res[2] < res[0]
    assert res[2] < 1e-4


def test_balance_without_the_jet_is_pure_drag_decay():
    # Coasting from 0.1 m/s with the jet off and the shell still: tau = 0, Q = 0, so the kinetic
    # energy lost equals the drag dissipation, and the closed form U(t) = U0 / (1 + k U0 t / M).
    p = load_prototype("prototype2")
    c = en.EnergyConstants.from_prototype(p)
    n, dt, u0 = 4000, 1e-3, 0.1
    m = p.mass + 1000.0 * p.v_max + p.added_mass
    t = (np.arange(n) + 1) * dt
    u = u0 / (1.0 + c.drag_constant * u0 * t / m)
    zeros = np.zeros(n)
    b = en.energy_balance(zeros, zeros, np.full(n, p.v_max), u, dt, c, u0=u0)
    assert b.jet_work == 0.0 and b.mass_flux_energy == 0.0
    assert -b.kinetic_energy_change == pytest.approx(0.5 * m * (u0**2 - u[-1] ** 2), rel=1e-12)
    assert b.drag_energy == pytest.approx(-b.kinetic_energy_change, rel=1e-6)


def test_mass_flux_term_is_exact_where_u_squared_is_linear_in_time():
    """A hull driven at constant power without drag gains kinetic energy linearly: U^2 = c t. The
    mass-flux term's mean of the squares over each step (the trapezoid of U^2 at the step ends) is
    then exact, int 1/2 rho Q U^2 dt = 1/2 rho Q c T^2 / 2, on steps as coarse as one likes; the
    square of the step's mean speed would miss by 1/2 rho Q (Delta U)^2 / 4 dt per step (here 4.2%
    of the total; at a simulator's 1 ms steps that is below any balance tolerance, docs/TESTING.md)."""
    c = _constants("prototype1")
    n, dt, rate, q = 4, 0.5, 0.02, 1e-4  # steps, s, c (m^2/s^3), Q (m^3/s)
    t = (np.arange(n) + 1) * dt
    u = np.sqrt(rate * t)
    b = en.energy_balance(np.zeros(n), np.full(n, q), np.full(n, 5e-5), u, dt, c, u0=0.0)
    total = n * dt
    assert b.mass_flux_energy == pytest.approx(0.5 * c.rho * q * rate * total**2 / 2.0, rel=1e-12)
    powers = en.step_powers(np.zeros(n), np.full(n, q), np.full(n, 5e-5), u, c, u0=0.0)
    u_a = np.concatenate([[0.0], u[:-1]])
    np.testing.assert_allclose(powers["mass_flux"], 0.5 * c.rho * q * rate * (t - 0.5 * dt), rtol=1e-12)
    assert np.all(powers["mass_flux"] - 0.5 * c.rho * q * (0.5 * (u_a + u)) ** 2 > 0.0)  # the two differ


# -- instantaneous quantities against hand formulas ----------------------------------------------
def test_jet_power_closed_form_both_directions():
    p = load_prototype("prototype3")
    c = en.EnergyConstants.from_prototype(p)
    q_out, q_in = 3e-4, -2e-4
    pw = en.jet_power(np.array([q_out, q_in, 0.0]), c)
    assert pw[0] == pytest.approx(0.5 * 1000 * q_out * (0.95 * q_out / 706.9e-6) ** 2, rel=1e-12)
    assert pw[1] == pytest.approx(0.5 * 1000 * abs(q_in) * (0.6 * q_in / 706.9e-6) ** 2, rel=1e-12)
    assert pw[2] == 0.0
    out, inn = en.jet_power_split(np.array([q_out, q_in]), c)
    assert out.tolist() == [pw[0], 0.0] and inn.tolist() == [0.0, pw[1]]
    # the jet power is 1/2 tau q: thrust tau = rho C_f Q|Q| / A_nz (eq 13 in consistent form)
    from softjet_env.physics.jet import jet_thrust
    tau = jet_thrust(np.array([q_out]), p.nozzle_area, p.c_f_out, p.c_f_in)
    assert pw[0] == pytest.approx(0.5 * tau[0] * en.nozzle_speed(q_out, c), rel=1e-12)


def test_kinetic_energies_sum_to_eq9_mass():
    c = _constants("prototype1")
    ke = en.kinetic_energies(0.2, 300e-6, c)
    m = 0.3335 + 0.300 + 0.1027
    assert ke["total"] == pytest.approx(0.5 * m * 0.04, rel=1e-12)
    assert ke["water"] == pytest.approx(0.5 * 0.3 * 0.04, rel=1e-12)
    assert ke["added_mass"] == pytest.approx(0.5 * 0.1027 * 0.04, rel=1e-12)


def test_drag_power_and_costs():
    p = load_prototype("prototype3")
    c = en.EnergyConstants.from_prototype(p)
    k = 0.5 * 1000 * 1.2 * math.pi * 0.03263**2
    assert en.drag_power(-0.1, c) == pytest.approx(k * 1e-3, rel=1e-12)
    # cost of transport E / (m d) and P / (m g U) = COT / g
    assert en.cost_of_transport(2.0, 0.5, 4.0) == pytest.approx(1.0)
    assert en.dimensionless_cost(2.0, 0.5, 4.0) == pytest.approx(1.0 / en.G_STANDARD)
    assert en.cost_of_transport(1.0, 0.5, 0.0) == np.inf


# -- efficiency and the Froude bound ------------------------------------------------------------
def _square_cycle(q_out, q_in, u, c, n_out=300, n_in=500, cycles=4):
    """Flow, thrust and speed arrays of a steady pulsed jet at constant hull speed u."""
    a = c.nozzle_area
    flow_out = q_out * a / c.c_f_out      # volume flow giving nozzle speed q_out
    vol = flow_out * n_out                # same volume back in over n_in steps
    flow_in = -vol / n_in
    flow = np.tile(np.r_[np.full(n_out, flow_out), np.full(n_in, flow_in)], cycles)
    thrust = 1000.0 * np.where(flow > 0, c.c_f_out, c.c_f_in) * flow * np.abs(flow) / a
    return flow, thrust, np.full(flow.shape, u)


def test_steady_jet_efficiency_closed_forms():
    c = _constants("prototype3")
    dt = 1e-3
    # A steady expulsion (a rocket's phase: the water leaves with the hull's speed plus q): eta = 2U/q.
    q, u = 0.5, 0.08
    flow = np.full(1000, q * c.nozzle_area / c.c_f_out)
    thrust = 1000.0 * c.c_f_out * flow**2 / c.nozzle_area
    w = en.window_energy(thrust, flow, np.full(1000, 3e-4), np.full(1000, u), dt, c, u0=u)
    assert w.propulsive_efficiency == pytest.approx(2 * u / q, rel=1e-9)
    assert w.mean_expulsion_jet_speed == pytest.approx(q, rel=1e-12)
    # A whole pulsed cycle at constant U (equal volumes out at q_o and in at q_i):
    # eta = 2 U (q_o - q_i) / (q_o^2 + q_i^2), below the Froude bound 2 / (1 + q_o / U)
    # exactly when U <= q_i (q_o + q_i) / (q_o - q_i).
    u = 0.05
    flow, thrust, speed = _square_cycle(0.5, 0.0, u, c)
    q_i = abs(en.nozzle_speed(flow.min(), c))
    w = en.window_energy(thrust, flow, np.full(flow.size, 3e-4), speed, dt, c, u0=u)
    expected = 2 * u * (0.5 - q_i) / (0.5**2 + q_i**2)
    assert w.propulsive_efficiency == pytest.approx(expected, rel=1e-9)
    assert w.pulses == 4
    bound = en.froude_bound(u, 0.5)
    assert bound == pytest.approx(2 / (1 + 0.5 / u))
    assert u <= q_i * (0.5 + q_i) / (0.5 - q_i)
    assert w.propulsive_efficiency < bound
    # the ideal limit: eta -> Froude when the jet speed falls to the hull speed
    assert en.froude_bound(0.1, 0.1) == pytest.approx(1.0)


def test_froude_condition_counter_example_of_the_old_statement():
    # Issue 26 item 3: eta < 2 / (1 + q_o/U) <=> (q_o - q_i)(U + q_o) < q_o^2 + q_i^2
    # <=> U < q_i (q_o + q_i) / (q_o - q_i). At q_o = 0.5, q_i = 0.1 the bound holds up to U = 0.15,
    # past the old condition's q_o q_i / (q_o - q_i) = 0.125: U = 0.14 is below the bound.
    c = _constants("prototype3", c_f_out=1.0, c_f_in=1.0)  # q = Q / A_nz both ways
    q_o, q_i, u = 0.5, 0.1, 0.14
    n_out, n_in = 200, 1000  # equal volumes: q_o n_out = q_i n_in
    a = c.nozzle_area
    flow = np.tile(np.r_[np.full(n_out, q_o * a), np.full(n_in, -q_i * a)], 3)
    thrust = 1000.0 * flow * np.abs(flow) / a
    w = en.window_energy(thrust, flow, np.full(flow.size, 3e-4), np.full(flow.size, u), 1e-3, c, u0=u)
    assert w.propulsive_efficiency == pytest.approx(2 * u * (q_o - q_i) / (q_o**2 + q_i**2), rel=1e-9)
    assert w.propulsive_efficiency == pytest.approx(0.430769, abs=1e-6)
    assert en.froude_bound(u, q_o) == pytest.approx(0.4375, rel=1e-12)
    assert w.propulsive_efficiency < en.froude_bound(u, q_o)
    assert u > q_o * q_i / (q_o - q_i)            # the old condition says "above the bound": wrong
    assert u <= q_i * (q_o + q_i) / (q_o - q_i)   # the corrected one
    assert q_i * (q_o + q_i) / (q_o - q_i) == pytest.approx(0.15)
    # at the corrected threshold eta meets the bound, beyond it eta exceeds it
    for speed, above in ((0.15, None), (0.16, True)):
        eta = 2 * speed * (q_o - q_i) / (q_o**2 + q_i**2)
        if above is None:
            assert eta == pytest.approx(en.froude_bound(speed, q_o), rel=1e-12)
        else:
            assert eta > en.froude_bound(speed, q_o)


def test_backward_run_has_no_positive_efficiency():
    # Issue 26 item 3: P3 with refill="free" at 0.42 pps swims backward (U = -4.9 cm/s over 25 s);
    # the backward ingestion thrust times the backward speed is positive work (0.130 of the jet
    # energy), which the efficiency used to report. No forward travel: efficiency 0, cost inf.
    p = load_prototype("prototype3")
    r = simulate_reference(p, float(p.omega_for_pulse_rate(0.42)), 25.0, refill="free")
    assert r.mean_speed == pytest.approx(-0.0488, abs=5e-4)
    w = r.energy()
    assert w.distance < 0.0
    assert w.useful_work / w.jet_energy == pytest.approx(0.1302, abs=5e-4)  # the old definition
    assert r.propulsive_efficiency == 0.0
    assert r.cost_of_transport() == math.inf
    d = r.energy_summary()
    assert d["propulsive_efficiency"] == 0.0
    assert d["cost_of_transport_J_per_kg_m"] is None and d["dimensionless_cost"] is None
    # forward windows keep the ratio; the function on its own
    assert en.propulsive_efficiency(0.5, 2.0, 1.0) == pytest.approx(0.25)
    assert en.propulsive_efficiency(0.5, 2.0, 0.0) == 0.0
    assert en.propulsive_efficiency(0.5, 2.0, -1.0) == 0.0
    assert en.propulsive_efficiency(-0.5, 2.0, 1.0) == pytest.approx(-0.25)  # a brake moving forward
    assert en.propulsive_efficiency(0.0, 0.0, 1.0) == 0.0


def test_zero_distance_cost_is_inf_in_memory_and_none_in_saved_results(tmp_path):
    # Issue 26 item 3: a profile whose fastest run did not move forward saved its cost at the
    # maximum speed as inf, which the atomic JSON writer refuses ("non-finite number").
    import json

    from softjet_env.atomic_files import atomic_write_json
    from softjet_env.paper.performance_profile import Profile

    prof = Profile(prototype="prototype3", freqs=np.array([0.3, 0.42, 0.5]), omegas=np.array([2.0, 2.84, 3.4]),
                   mean_speed=np.array([-0.01, 0.0, -0.03]), pulse_rate=np.array([0.3, 0.42, 0.5]),
                   seconds=25.0, physics_dt=1e-3, f_sync=1.0, jet_energy=np.array([0.02, 0.04, 0.05]),
                   useful_work=np.array([0.003, 0.006, 0.007]), mass=0.336)
    assert np.all(prof.cost_of_transport == np.inf)
    assert prof.propulsive_efficiency.tolist() == [0.0, 0.0, 0.0]
    e = prof.to_dict()["energy"]
    assert e["cost_of_transport_at_max_speed_J_per_kg_m"] is None
    assert e["cost_of_transport_J_per_kg_m"] == [None, None, None] and e["min_cost_of_transport"] is None
    assert e["efficiency_at_max_speed"] == 0.0
    out = atomic_write_json(tmp_path / "profile.json", prof.to_dict())
    assert json.loads(out.read_text())["energy"]["cost_of_transport_at_max_speed_J_per_kg_m"] is None
    assert en.cost_of_transport(0.0, 0.336, 0.0) == np.inf  # no 0/0 NaN
    assert en.finite_or_none(np.inf) is None and en.finite_or_none([1.0, np.nan]) == [1.0, None]


def test_slow_refill_breaks_the_froude_bound_as_documented():
    # eq 9 takes no momentum for the water drawn in (docs/ENERGY.md): with a very slow refill the
    # model's cycle efficiency exceeds the Froude bound, U > q_i (q_o + q_i) / (q_o - q_i).
    c = _constants("prototype3")
    u = 0.05
    flow, thrust, speed = _square_cycle(0.5, 0.0, u, c, n_out=100, n_in=5000)
    q_i = abs(en.nozzle_speed(flow.min(), c))
    assert u > q_i * (0.5 + q_i) / (0.5 - q_i)
    w = en.window_energy(thrust, flow, np.full(flow.size, 3e-4), speed, 1e-3, c, u0=u)
    assert w.propulsive_efficiency > en.froude_bound(u, 0.5)


@pytest.mark.parametrize("name", PROTOS)
@pytest.mark.parametrize("pps", [0.9, 1.8])
def test_model_cycle_efficiency_below_froude_bound(name, pps):
    p = load_prototype(name)
    c = en.EnergyConstants.from_prototype(p)
    r = simulate_reference(p, float(p.omega_for_pulse_rate(pps)), 25.0)
    starts = en.cycle_starts(r.flow)
    i0, i1 = starts[len(starts) // 2], starts[-1]  # whole cycles of the second half
    sl = slice(i0, i1)
    w = en.window_energy(r.thrust[sl], r.flow[sl], r.water_volume[sl], r.U[sl], r.dt, c, u0=r.U[i0 - 1])
    assert w.pulses == len(starts) - 1 - len(starts) // 2
    assert 0.0 < w.propulsive_efficiency < w.froude_bound
    # the refill condition under which the bound is guaranteed holds with a wide margin
    q_o, q_i = en.nozzle_speed(r.flow.max(), c), abs(en.nozzle_speed(r.flow.min(), c))
    assert w.mean_speed < q_i * (q_o + q_i) / (q_o - q_i)


def test_vectorized_over_vehicles_equals_per_vehicle():
    p = load_prototype("prototype1")
    runs = [simulate_reference(p, w, 3.0) for w in (4.0, 9.0)]
    cols = {k: np.stack([getattr(r, k) for r in runs], axis=1) for k in ("thrust", "flow", "water_volume", "U")}
    c = en.EnergyConstants.from_prototype(p, mass=np.array([p.mass, 0.5]))
    both = en.window_energy(cols["thrust"], cols["flow"], cols["water_volume"], cols["U"], 1e-3, c)
    bal = en.energy_balance(cols["thrust"], cols["flow"], cols["water_volume"], cols["U"], 1e-3, c)
    for i, r in enumerate(runs):
        ci = en.EnergyConstants.from_prototype(p, mass=[p.mass, 0.5][i])
        one = en.window_energy(r.thrust, r.flow, r.water_volume, r.U, 1e-3, ci)
        assert both.jet_energy[i] == pytest.approx(one.jet_energy, rel=1e-14)
        assert both.distance[i] == pytest.approx(r.x[-1], rel=1e-6)
        assert both.pulses[i] == one.pulses
        b1 = en.energy_balance(r.thrust, r.flow, r.water_volume, r.U, 1e-3, ci)
        assert bal.kinetic_energy_change[i] == pytest.approx(b1.kinetic_energy_change, rel=1e-14)
    d = both.to_dict(mass=p.mass)
    assert len(d["cost_of_transport_J_per_kg_m"]) == 2 and all(map(math.isfinite, d["jet_energy_J"]))


def test_cycle_starts_and_energy_per_pulse():
    flow = np.array([0.0, 1.0, 1.0, -1.0, -1.0, 1.0, -1.0])
    assert en.cycle_starts(flow).tolist() == [1, 5]
    with pytest.raises(ParameterError, match="flow"):
        en.cycle_starts(np.zeros((3, 2)))


# -- the efficient-cruise reward ------------------------------------------------------------------
def test_efficient_cruise_reward_closed_forms():
    u, power, n, dt = 0.06, 0.4, 50, 1e-3
    speed, pw = np.full(n, u), np.full(n, power)
    r = en.efficient_cruise_reward(speed, pw, dt, u0=u, power_price=0.05)
    assert r == pytest.approx(u - 0.05 * power, rel=1e-12)
    r = en.efficient_cruise_reward(speed, pw, dt, u0=u, mode="distance_per_joule", energy_floor=1e-3)
    assert r == pytest.approx(u * n * dt / (power * n * dt + 1e-3), rel=1e-12)
    # constant acceleration a from rest: distance a T^2 / 2 (the trapezoid is exact for it), so the
    # mean speed is a T / 2; a power ramp P = b t costs b T / 2 on average
    acc, b = 2.0, 30.0
    t_end = (np.arange(n) + 1) * dt
    t_mid = (np.arange(n) + 0.5) * dt
    r = en.efficient_cruise_reward(acc * t_end, b * t_mid, dt, power_price=0.01)
    assert r == pytest.approx(0.5 * acc * n * dt - 0.01 * 0.5 * b * n * dt, rel=1e-12)
    # per vehicle
    both = en.efficient_cruise_reward(np.stack([speed, 2 * speed], 1), np.stack([pw, pw], 1), dt, u0=[u, 2 * u])
    assert both.shape == (2,) and both[1] - both[0] == pytest.approx(u)


def test_bad_input_is_named():
    c = _constants()
    with pytest.raises(ParameterError, match="^mode: "):
        en.efficient_cruise_reward(np.ones(3), np.ones(3), 1e-3, mode="fast")
    with pytest.raises(ParameterError, match="^power_price: .*-1"):
        en.efficient_cruise_reward(np.ones(3), np.ones(3), 1e-3, power_price=-1.0)
    with pytest.raises(ParameterError, match="^dt: .*0"):
        en.energy_balance(np.ones(3), np.ones(3), np.ones(3), np.ones(3), 0.0, c)
    with pytest.raises(ParameterError, match="^U: "):
        en.step_powers(np.ones(3), np.ones(3), np.ones(3), np.ones(2), c)
    with pytest.raises(ParameterError, match="^drag: "):
        en.EnergyConstants.from_prototype(load_prototype("prototype1"), drag=1.0)


def test_window_to_dict_is_json_ready_without_pulses():
    import json

    c = _constants("prototype1")
    n = 100
    w = en.window_energy(np.zeros(n), np.zeros(n), np.full(n, 3e-4), np.zeros(n), 1e-3, c)
    d = w.to_dict(mass=0.3)
    assert d["pulses"] == 0 and d["energy_per_pulse_J"] is None and d["cost_of_transport_J_per_kg_m"] is None
    json.dumps(d, allow_nan=False)


def test_energy_table_script(tmp_path, monkeypatch):
    import importlib.util
    import json
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "eval" / "energy_table.py"
    spec = importlib.util.spec_from_file_location("energy_table", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    # The grid holds P3's higher validation frequency (1.13 pps), the faster of the two points, so
    # the speed optimum is that validation point; its motor point (a root search over 16 s actuator
    # runs, most of the script's time) is the same computation for both rows, so it runs once. The
    # lower validation frequency (0.88 pps) is off the grid: its row runs its own simulation.
    computed = {}
    motor_point = mod.motor_point

    def motor_point_once(p, f, seconds):
        key = (p.name, float(f), float(seconds))
        if key not in computed:
            computed[key] = motor_point(p, f, seconds)
        return computed[key]

    monkeypatch.setattr(mod, "motor_point", motor_point_once)
    out = tmp_path / "energy.json"
    assert mod.main(["--prototypes", "prototype3", "--grid", "1.0,1.13", "--seconds", "6", "--json", str(out)]) == 0
    d = json.loads(out.read_text())["prototypes"]["prototype3"]
    speeds = d["profile"]["mean_speed_m_per_s"]
    assert d["profile"]["pps"] == [1.0, 1.13] and speeds[1] > speeds[0]
    assert d["speed_optimum_pps"] == 1.13 and d["speed_optimum_m_per_s"] == speeds[1]
    assert sorted(f for _, f, _ in computed) == [0.88, 1.13]
    assert d["points"]["speed_optimum"] == d["points"]["validation_high"]  # the same run, the same figures
    lo = d["points"]["validation_low"]
    assert lo["omega_rad_per_s"] == pytest.approx(float(load_prototype("prototype3").omega_for_pulse_rate(0.88)))
    assert lo["balance_relative_residual"] < 1e-3
    hi = d["points"]["validation_high"]
    assert hi["omega_rad_per_s"] == pytest.approx(7.65, rel=1e-6)
    assert hi["motor_reading"]["pulse_rate_pps"] == pytest.approx(1.13, abs=2e-3)
    assert hi["motor_reading"]["omega_free_rad_per_s"] == pytest.approx(7.65, abs=0.02)
    assert hi["balance_relative_residual"] < 1e-3
    w = hi["whole_run"]
    assert w["cost_of_transport_J_per_kg_m"] == pytest.approx(w["jet_energy_J"] / (0.336 * w["distance_m"]), rel=1e-12)
    assert 0 < w["propulsive_efficiency"] < w["froude_bound"]
