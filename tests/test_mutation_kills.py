"""Tests written against the mutants of ``make mutation`` that no other test killed (issue 17).

Each test checks behaviour through the public API against an expectation that does not come
from the code under test (a distribution's moments, a closed form, a limit, a conservation law);
docs/TESTING.md lists the mutants each one kills and the survivors left as equivalent.
"""

from __future__ import annotations

import numpy as np
import pytest
from two_coordinate_hull import SurgePlusIdle

from softjet_env import ParameterError, load_prototype
from softjet_env.envs.config import EnvConfig
from softjet_env.envs.tasks import make_task
from softjet_env.physics import energy as en
from softjet_env.physics.constants import RHO_WATER


def test_track_target_speed_is_uniform_over_its_range():
    lo, hi = 0.02, 0.06
    task = make_task(EnvConfig(task="track", target_speed_range=(lo, hi)))
    rng = np.random.default_rng(2026)
    draws = np.array([task.draw(rng)["target_speed"] for _ in range(4000)])
    assert draws.min() >= lo and draws.max() <= hi
    # U(lo, hi): mean (lo + hi) / 2, standard deviation (hi - lo) / sqrt(12); 4000 draws put the
    # sample mean within 4 standard errors and the extremes within 0.5% of the range's ends
    sd = (hi - lo) / np.sqrt(12.0)
    assert abs(draws.mean() - 0.5 * (lo + hi)) < 4.0 * sd / np.sqrt(draws.size)
    assert abs(draws.std() - sd) < 0.05 * sd
    assert draws.min() < lo + 0.005 * (hi - lo) and draws.max() > hi - 0.005 * (hi - lo)
    # a degenerate range is the one value, and draws nothing from the generator
    fixed = make_task(EnvConfig(task="track", target_speed_range=(0.04, 0.04)))
    state = rng.bit_generator.state
    assert fixed.draw(rng) == {"target_speed": 0.04}
    assert rng.bit_generator.state == state


def test_efficient_cruise_metrics_name_every_figure_of_a_known_rollout():
    # two vehicles at constant speeds (40 and 20 mm/s) and constant jet powers (10 and 4 mW) for 5 s
    task = make_task(EnvConfig(task="efficient_cruise", prototype="prototype2"))
    t = 0.05 * np.arange(1, 101)
    x = np.stack([0.04 * t, 0.02 * t], axis=1)
    energy = np.stack([0.01 * t, 0.004 * t], axis=1)
    m = task.metrics({"t": t, "x": x, "step_speed": np.gradient(x, axis=0), "jet_energy": energy})
    assert {"distance_m", "mean_speed_m_s", "jet_energy_J", "mean_jet_power_W",
            "cost_of_transport_J_per_kg_m"} <= set(m)
    np.testing.assert_allclose(m["mean_speed_m_s"], [0.04, 0.02], rtol=1e-12)
    np.testing.assert_allclose(m["jet_energy_J"], [0.05, 0.02], rtol=1e-12)


def test_efficient_cruise_metrics_say_what_the_rollout_lacks():
    task = make_task(EnvConfig(task="efficient_cruise"))
    t = 0.05 * np.arange(1, 11)
    with pytest.raises(KeyError) as err:
        task.metrics({"t": t, "x": np.ones((10, 1)), "step_speed": np.ones((10, 1))})
    message = str(err.value)
    for part in ("'jet_energy'", "(steps, n)", "running jet energy (J)"):
        assert part in message, part


def test_window_energy_dict_carries_each_phase_in_its_documented_key():
    # Q = +Q0 for the first half of the window and -Q0 for the second, at rest: the jet energy of
    # each phase is 1/2 rho C_f^2 |Q|^3 / A_nz^2 (eq 10) times its duration, C_f1 out, C_f2 in
    p = load_prototype("prototype1")
    c = en.EnergyConstants.from_prototype(p)
    n, dt, q0 = 200, 1e-3, 2e-5
    flow = np.where(np.arange(n) < n // 2, q0, -q0)
    w = en.window_energy(np.zeros(n), flow, np.full(n, 3e-4), np.zeros(n), dt, c)
    d = w.to_dict(mass=p.mass)
    half = 0.5 * n * dt
    out = 0.5 * RHO_WATER * p.c_f_out ** 2 * q0 ** 3 / p.nozzle_area ** 2 * half
    inn = 0.5 * RHO_WATER * p.c_f_in ** 2 * q0 ** 3 / p.nozzle_area ** 2 * half
    assert d["expulsion_energy_J"] == pytest.approx(out, rel=1e-12)
    assert d["ingestion_energy_J"] == pytest.approx(inn, rel=1e-12)
    assert d["jet_energy_J"] == pytest.approx(out + inn, rel=1e-12)
    assert d["pulses"] == 1 and d["energy_per_pulse_J"] == pytest.approx(out + inn, rel=1e-12)
    assert d["duration_s"] == pytest.approx(n * dt, rel=1e-15)


def test_unknown_energy_constant_is_refused_with_the_allowed_names():
    with pytest.raises(ParameterError) as err:
        en.EnergyConstants.from_prototype(load_prototype("prototype1"), drag=1.0)
    assert err.value.key == "drag"
    message = str(err.value)
    for name in ("mass", "added_mass", "nozzle_area", "c_f_out", "c_f_in", "drag_constant", "rho"):
        assert name in message, name


def test_solid_outline_is_the_arc_between_the_fixed_spots_closed_through_the_pulley():
    from softjet_env.physics.geometry import CrossSection

    r, pulley, n = 0.02, np.array([0.0, 0.004]), 48
    cs = CrossSection(radius=r, cable_angles_deg=[200.0, 300.0], fixed_angles_deg=[60.0, 120.0],
                      pulley=tuple(pulley))
    o = cs.solid_outline(points=n)
    assert o.shape == (n + 2, 2)
    np.testing.assert_allclose(np.hypot(o[:n, 0], o[:n, 1]), r, rtol=1e-14)
    np.testing.assert_allclose(np.degrees(np.arctan2(o[:n, 1], o[:n, 0])), np.linspace(60.0, 120.0, n),
                               atol=1e-12)
    np.testing.assert_array_equal(o[n], pulley)
    np.testing.assert_array_equal(o[-1], o[0])
    # its area, edge by edge about the origin: n - 1 chords of a 60 deg arc, R^2 sin(d) / 2 each,
    # then the two edges through the pulley
    d = np.radians(60.0) / (n - 1)
    a, b = r * np.array([np.cos(np.radians(60.0)), np.sin(np.radians(60.0))]), o[n - 1]
    expected = 0.5 * ((n - 1) * r * r * np.sin(d) + (b[0] * pulley[1] - b[1] * pulley[0])
                      + (pulley[0] * a[1] - pulley[1] * a[0]))
    x, y = o[:, 0], o[:, 1]
    assert 0.5 * np.sum(x[:-1] * y[1:] - x[1:] * y[:-1]) == pytest.approx(expected, rel=1e-12)
    # without fixed spots there is no solid region
    assert CrossSection(radius=r, cable_angles_deg=[0.0, 120.0, 240.0]).solid_outline() is None


def test_jet_thrust_fills_the_given_buffer():
    from softjet_env.physics import jet

    area, c_out, c_in, rho = 2.0e-4, 0.9, 0.6, 1000.0
    for flow in (np.array([1e-5, 3e-5]), np.array([-2e-5, -4e-5]), np.array([2e-5, -1e-5])):
        c_f = np.where(flow > 0.0, c_out, c_in)
        expected = rho * c_f * np.sign(flow) * flow ** 2 / area  # eq 13, consistent form
        buf = np.full(flow.shape, np.nan)
        res = jet.jet_thrust(flow, area, c_out, c_in, rho, out=buf)
        assert res is buf
        np.testing.assert_allclose(buf, expected, rtol=1e-14)


def test_surge_hull_takes_the_overrides_it_is_given():
    from softjet_env.physics.hull import SurgeHull

    p = load_prototype("prototype2")
    hull = SurgeHull.from_prototype(p, c_d=0.31, added_mass=0.125)
    assert hull.c_d == 0.31 and hull.added_mass == 0.125
    assert hull.mass == p.mass and hull.a_ref == p.a_ref
    assert hull.drag(0.1) == pytest.approx(-0.5 * RHO_WATER * 0.31 * p.a_ref * 0.01, rel=1e-14)
    np.testing.assert_allclose(hull.mass_matrix(np.array([0.0, 1e-4])).ravel(),
                               [p.mass + 0.125, p.mass + RHO_WATER * 1e-4 + 0.125], rtol=1e-14)
    default = SurgeHull.from_prototype(p)
    assert default.c_d == p.c_d and default.added_mass == p.added_mass


def test_table_of_a_taut_limited_section_built_here_matches_its_direct_solve():
    # test_geometry.py checks the same at its TAUT section, but builds it at import time: under
    # mutmut's forked workers that object predates the mutant, so a mutant of the constructor's
    # tabulation is invisible there. Built inside the test it is not.
    from softjet_env.physics.geometry import CrossSection

    cs = CrossSection(0.03, [0.0, 180.0, 210.0, 270.0, 330.0], [60.0, 120.0], (0.0, -0.015))
    assert cs.limit_kind == "taut"
    eps = np.linspace(0.0, 1.0, 23) * cs.max_contraction
    np.testing.assert_allclose(cs.area(eps), cs.direct_area(eps), rtol=1e-6, atol=0.0)
    # the fixed spots' solid region is the 60 deg circular segment plus the triangle F1 F2 O
    r, o = 0.03, np.array([0.0, -0.015])
    f1, f2 = r * np.array([np.cos(np.pi / 3), np.sin(np.pi / 3)]), r * np.array([np.cos(2 * np.pi / 3),
                                                                               np.sin(2 * np.pi / 3)])
    d1, d2 = f2 - f1, o - f1
    solid = 0.5 * r * r * (np.pi / 3 - np.sin(np.pi / 3)) + 0.5 * (d1[0] * d2[1] - d1[1] * d2[0])
    assert cs.area(0.0) == pytest.approx(np.pi * r * r - solid, rel=1e-9)


def test_efficient_cruise_metrics_report_the_electrical_cost_of_transport_under_the_motor_reading():
    # E_el / (m d) in J/(kg m), as the jet's cost of transport (docs/ENERGY.md), with the key named
    # for its units; absent without an electrical energy in the rollout
    task = make_task(EnvConfig(task="efficient_cruise", prototype="prototype3"))
    t = 0.05 * np.arange(1, 101)
    x = np.stack([0.05 * t], axis=1)
    rollout = {"t": t, "x": x, "step_speed": np.gradient(x, axis=0), "jet_energy": 0.01 * x,
               "electrical_energy": np.stack([0.03 * t], axis=1)}
    m = task.metrics(rollout)
    mass = load_prototype("prototype3").mass
    np.testing.assert_allclose(m["electrical_energy_J"], [0.15], rtol=1e-12)
    np.testing.assert_allclose(m["electrical_cost_of_transport_J_per_kg_m"], [0.15 / (mass * 0.25)], rtol=1e-12)
    del rollout["electrical_energy"]
    assert "electrical_cost_of_transport_J_per_kg_m" not in task.metrics(rollout)


def test_distance_per_joule_refuses_a_bad_energy_floor_by_its_name():
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ParameterError) as exc:
            en.cruise_reward(np.ones(2), np.ones(2), 1.0, mode="distance_per_joule", energy_floor=bad)
        assert exc.value.key == "energy_floor" and "J" in str(exc.value)


@pytest.mark.parametrize("flow, expected", [
    ([1.0, 0.0, 0.0, 1.0, 0.0], 2),   # opens in expulsion (one pulse) and one more starts at step 3
    ([0.0, 1.0, 1.0, 0.0, 0.0], 1),   # one expulsion starting at step 1
    ([-1.0, -1.0, 1.0, 1.0, -1.0], 1),
    ([1.0, 1.0, 0.0, 1.0, 1.0], 2),
])
def test_window_energy_counts_pulses_as_documented(flow, expected):
    # "the flow's expulsion starts ... plus one if the window opens in expulsion", counted by hand
    p = load_prototype("prototype1")
    c = en.EnergyConstants.from_prototype(p)
    q = 1e-5 * np.asarray(flow)
    n = q.size
    w = en.window_energy(np.zeros(n), q, np.full(n, 3e-4), np.zeros(n), 1e-3, c)
    assert int(w.pulses) == expected


def test_constant_added_mass_has_a_zero_float_rate_per_water_volume():
    # eq 9's constant X_AM: the momentum-form rate d m_a/dt is exactly zero, a float (1, 1) matrix
    # per sample (the MuJoCo backends add it to float arrays), and the matrix is X_AM at every V
    from softjet_env.physics.hull import SurgeHull

    p = load_prototype("prototype3")
    hull = SurgeHull.from_prototype(p)
    v = np.linspace(0.5, 1.0, 5) * p.v_max
    rate = hull.added_mass_rate(v, np.full(5, 1e-4))
    assert rate.shape == (5, 1, 1) and rate.dtype == np.float64 and not rate.any()
    m = hull.added_mass_matrix(v)
    assert m.shape == (5, 1, 1) and m.dtype == np.float64
    np.testing.assert_array_equal(m[:, 0, 0], np.full(5, p.added_mass))


# -- the third sample (seed 19, docs/TESTING.md) ------------------------------------------------
@pytest.mark.parametrize("two_coordinates", [False, True])
def test_reference_coasts_from_its_initial_speed_as_quadratic_drag_says(two_coordinates):
    # crank at rest and no jet: the shell stays full, the mass M = M_th + rho V_max + X_AM is
    # constant, and M dU/dt = -k U^2 from U(0) = u0 gives U = u0 / (1 + k u0 t / M) and
    # x = (M / k) ln(1 + k u0 t / M); RK4 at 1 ms meets both to ~4e-15 (measured)
    from softjet_env.physics.hull import SurgeHull
    from softjet_env.physics.reference import simulate_reference

    p = load_prototype("prototype3")
    surge = SurgeHull.from_prototype(p)
    hull = SurgePlusIdle(surge) if two_coordinates else surge
    u0 = 0.05
    r = simulate_reference(p, 0.0, duration=2.0, thrust=False, u0=u0, hull=hull)
    mass = p.mass + RHO_WATER * p.v_max + p.added_mass
    k = 0.5 * RHO_WATER * p.c_d * p.a_ref
    np.testing.assert_array_equal(r.water_volume, np.full(r.t.size, p.v_max))
    grow = 1.0 + k * u0 * r.t / mass
    np.testing.assert_allclose(r.U, u0 / grow, rtol=1e-12)
    np.testing.assert_allclose(r.x, mass / k * np.log(grow), rtol=1e-12)


def test_a_spherical_free_hull_is_accepted_with_lambs_sphere_added_mass():
    # shell length = 2 R_1: a = b, the limit of the prolate spheroid (not oblate). Lamb's sphere:
    # m22 = m33 = rho V / 2 with V = 4/3 pi R^3, and no added inertia about any axis (m55 = 0)
    import tomllib
    from pathlib import Path

    from softjet_env.physics.free_hull import FreeHull
    from softjet_env.prototypes.prototype import prototype_from_mapping

    data = tomllib.loads((Path(__file__).resolve().parent.parent / "assets" / "prototypes"
                          / "prototype1.toml").read_text(encoding="utf-8"))
    radius_mm = data["section"][0]["radius_mm"]
    data["shell"]["length_mm"] = 2.0 * radius_mm  # exact: a and b are then the same float
    p = prototype_from_mapping(data)
    radius = p.sections[0].radius
    assert 0.5 * p.shell_length == radius
    hull = FreeHull.from_prototype(p)
    assert hull.semi_axes == (radius,) * 3
    half_sphere = 0.5 * RHO_WATER * 4.0 / 3.0 * np.pi * radius ** 3
    assert hull.added_mass[1] == pytest.approx(half_sphere, rel=1e-12)
    assert hull.added_mass[2] == pytest.approx(half_sphere, rel=1e-12)
    # (a / b is 1 to rounding: k' ~ e^4 / 6 is ~1e-32, not exactly 0)
    assert abs(hull.added_mass[4]) < 1e-12 * half_sphere * radius ** 2 and hull.added_mass[5] == hull.added_mass[4]
    # a shorter shell is oblate: refused by the length key
    data["shell"]["length_mm"] = 1.9 * radius_mm
    with pytest.raises(ParameterError) as err:
        FreeHull.from_prototype(prototype_from_mapping(data))
    assert err.value.key == "shell.length_mm"


def test_a_vertex_touching_another_edge_is_not_a_crossing():
    # _polygon_self_intersects counts proper crossings only ("touching at a point ... is not a
    # crossing"): a pentagon whose first vertex (2, 0) lies inside its third edge, (0, 0)-(4, 0)
    from softjet_env.physics.geometry import _polygon_self_intersects

    touch = np.array([(2.0, 0.0), (0.0, 4.0), (0.0, 0.0), (4.0, 0.0), (4.0, 4.0), (2.0, 0.0)])
    assert not _polygon_self_intersects(touch)
    # moved 1 mm down, the vertex crosses that edge: two proper crossings
    cross = touch.copy()
    cross[[0, -1], 1] = -1e-3
    assert _polygon_self_intersects(cross)
    # a bow tie crosses, a square does not
    assert _polygon_self_intersects(np.array([(0.0, 0.0), (1.0, 1.0), (1.0, 0.0), (0.0, 1.0), (0.0, 0.0)]))
    assert not _polygon_self_intersects(np.array([(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0), (0.0, 0.0)]))


def test_track_metrics_count_every_step_after_the_settling_time():
    # the RMS speed error over the steps ending after SETTLE_SECONDS (5 s): an error of 0.02 m/s in
    # the first second after it and none later is 0.02 sqrt(20 / 100) over 10 s of 50 ms steps;
    # the large error before 5 s does not count
    from softjet_env.envs.tasks import SETTLE_SECONDS

    t = 0.05 * np.arange(1, 201)
    target = 0.03
    u = np.where(t <= SETTLE_SECONDS, 0.5, np.where(t <= SETTLE_SECONDS + 1.0 + 1e-9, target + 0.02, target))
    m = make_task(EnvConfig(task="track")).metrics({"t": t, "x": np.cumsum(u * 0.05)[:, None],
                                                    "step_speed": u[:, None],
                                                    "target_speed": np.array([target])})
    np.testing.assert_allclose(m["rms_speed_error_m_s"], [0.02 * np.sqrt(20.0 / 100.0)], rtol=1e-12)


def test_a_release_in_the_last_half_step_anchors_the_refill_at_full_contraction():
    # the N = 1 path keeps the release anchor (eps_r, t_r) of an interval's end node. Ideal motor,
    # P3's C_tau: from alpha = 0 the loaded crank reaches pi at t1 = pi / (C_tau omega); omega is
    # chosen so that t1 falls 0.25 ms before the end of a 500-step interval, after its last step's
    # midpoint. Then eps_r = eps_max = 2 C_s l (the first pulse), and in the next interval the
    # shell refills along eps_r - V_e (t - t1)^2 (eq 8c) wherever that exceeds the crank's eps_c
    from softjet_env.physics.actuator import Actuator

    p = load_prototype("prototype3")
    act = Actuator(p, 1, motor_time_constant=0.0)
    c_tau, top, v_e = act.c_tau.item(), act.eps_max.item(), act.v_e.item()
    dt, n, lead = 1e-3, 500, 2.5e-4
    omega = np.pi / (c_tau * (n * dt - lead))
    act.advance(omega, dt, n)
    assert act.pulses.item() == 1
    assert act.release_eps.item() == top
    assert act.time_since_release.item() == pytest.approx(lead, rel=1e-9)
    res = act.advance(omega, dt, 100)
    s = lead + (np.arange(100) + 0.5) * dt  # since the release, at the step midpoints
    free = top - v_e * s ** 2
    crank = top * np.sin(0.5 * (np.pi + omega * s))  # RELEASE: the crank turns at omega
    assert np.all(free > crank)  # this P3 shell refills more slowly than the crank lets go
    assert not res.taut[:, 0].any()
    np.testing.assert_allclose(res.eps[:, 0], free, rtol=1e-12)


def test_uniform_cubic_reproduces_a_cubic_with_its_derivative():
    # a not-a-knot spline is exact for a cubic: on any uniform grid of at least 4 nodes the table
    # of f(x) = x^3 - 2 x^2 + 0.5 x + 3 gives f and f' = 3 x^2 - 4 x + 0.5 to rounding, between
    # the nodes too, and clamps arguments outside [x0, x1] to the ends. Built here, not at import
    # (a prototype's tables predate a mutant under mutmut's forked workers: docs/TESTING.md).
    from softjet_env.physics.lookup_tables import UniformCubic

    def f(x):
        return ((x - 2.0) * x + 0.5) * x + 3.0

    def df(x):
        return (3.0 * x - 4.0) * x + 0.5

    x0, x1 = -0.5, 2.5
    table = UniformCubic(x0, x1, f(np.linspace(x0, x1, 13)))
    x = np.linspace(x0, x1, 301)
    np.testing.assert_allclose(table(x), f(x), rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(table.derivative(x), df(x), rtol=0.0, atol=1e-11)
    value, slope = table.value_and_derivative(x)
    np.testing.assert_allclose(value, f(x), rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(slope, df(x), rtol=0.0, atol=1e-11)
    outside = np.array([-3.0, 7.0])
    np.testing.assert_allclose(table(outside), f(np.array([x0, x1])), rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(table.derivative(outside), df(np.array([x0, x1])), rtol=0.0, atol=1e-11)
    with pytest.raises(ValueError):
        UniformCubic(0.0, 1.0, [1.0, 2.0, 3.0])
    with pytest.raises(ValueError):
        UniformCubic(1.0, 1.0, np.ones(5))


# -- sim/ and envs/ (issue 29) ----------------------------------------------------------------
def test_cruise3d_reports_its_progress_term():
    """SoftJet3D-v0's cruise: info["reward_progress"] is the distance along the initial heading
    per 0.1 m/s of the control step, and the terms add up to the reward."""
    import gymnasium as gym

    import softjet_env  # noqa: F401  (registers the environments)

    env = gym.make("SoftJet3D-v0", prototype="prototype3", task="cruise").unwrapped
    env.reset(seed=0)
    for _ in range(20):  # 1 s at full crank speed
        p0 = env.core.simulator.position[0]
        _, r, _, _, info = env.step(np.array([1.0, 0.0, 0.0], dtype=np.float32))
    progress = (info["position"][0] - p0[0]) / (0.1 * env.control_dt)  # heading +x at reset
    assert progress > 0.1
    assert info["reward_progress"] == pytest.approx(progress, rel=1e-9)
    assert info["reward_command_change"] == 0.0  # the same action twice
    assert r == pytest.approx(info["reward_progress"] + info["reward_command_change"], rel=1e-12)


def test_randomization_range_errors_state_the_bound_in_the_keys_sense():
    """C_s needs low > 0 (strictly), X_AM low >= 0: the message says which, with the upper bound
    and the unit, on its first line."""
    from softjet_env.envs.randomization import DomainRandomization

    p = load_prototype("prototype1")
    with pytest.raises(ParameterError) as err:
        DomainRandomization({"c_s": (0.0, 0.5)}, p)
    cs_max = p.geometric_limit / (2.0 * p.crank_length)
    assert str(err.value).splitlines()[0] == (f"domain_randomization.c_s: need low > 0, low <= high <= {cs_max:g}"
                                              " (-), got (0.0, 0.5)")
    with pytest.raises(ParameterError) as err:
        DomainRandomization({"x_am": (-0.01, 0.1)}, p)
    assert str(err.value).splitlines()[0] == ("domain_randomization.x_am: need low >= 0, low <= high <= inf (kg),"
                                              " got (-0.01, 0.1)")
    assert DomainRandomization({"x_am": (0.0, 0.1)}, p).ranges == {"x_am": (0.0, 0.1)}  # 0 is allowed there


def test_randomization_sample_for_a_batch_draws_each_vehicle_independently():
    """``sample(rng, n)``: arrays of n independent uniform draws per coefficient, in the fixed key
    order of RANDOMIZABLE, from the one generator."""
    from softjet_env.envs.randomization import RANDOMIZABLE, DomainRandomization

    p = load_prototype("prototype2")
    dr = DomainRandomization(True, p)
    n = 2000
    out = dr.sample(np.random.default_rng(5), n)
    ref = np.random.default_rng(5)
    assert list(out) == [k for k in RANDOMIZABLE if k in dr.ranges]
    for key, (lo, hi) in dr.ranges.items():
        draws = out[key]
        assert draws.shape == (n,)
        np.testing.assert_array_equal(draws, ref.uniform(lo, hi, size=n))
        assert draws.min() >= lo and draws.max() <= hi
        assert abs(draws.mean() - 0.5 * (lo + hi)) < 4.0 * (hi - lo) / np.sqrt(12.0 * n)
    one = dr.sample(np.random.default_rng(5))
    assert all(isinstance(v, float) for v in one.values())


def test_the_tank_floor_and_wall_span_the_tank():
    """The 1-DOF model's tank: the floor and the back wall run from 0.4 m behind the start to the
    tank's end (``tank_length``), whatever its length; the nozzle's visual (rendering only, no
    contact, no mass)."""
    import mujoco

    from softjet_env.sim.mjcf import build_mjcf

    p = load_prototype("prototype1")
    for length in (3.0, 5.0):
        model = mujoco.MjModel.from_xml_string(build_mjcf(p, tank_length=length))
        for name in ("floor", "back_wall"):
            g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
            lo, hi = model.geom_pos[g][0] - model.geom_size[g][0], model.geom_pos[g][0] + model.geom_size[g][0]
            assert (lo, hi) == pytest.approx((-0.4, length), abs=1e-12)
            assert model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0
    # the nozzle: a massless cylinder a fifth of the hull's half-length a long, its exit site at its
    # aft end, 0.15 a behind the hull's tail
    a = 0.5 * p.shell_length
    g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "nozzle")
    s = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "nozzle")
    assert 2.0 * model.geom_size[g][1] == pytest.approx(0.2 * a, rel=1e-12)
    assert model.site_pos[s][0] == pytest.approx(model.geom_pos[g][0] - model.geom_size[g][1], rel=1e-12)
    assert model.site_pos[s][0] == pytest.approx(-1.15 * a, rel=1e-12)
    assert model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0


def test_free_body_refuses_a_negative_or_infinite_surge_added_mass():
    from softjet_env.sim.free_body import FreeBodyPhysics

    sim = FreeBodyPhysics(load_prototype("prototype1"))
    for bad in (-0.1, float("inf"), float("nan")):
        with pytest.raises(ParameterError) as err:
            sim.set_coefficients(added_mass=bad)
        assert str(err.value).startswith("added_mass: must be finite and >= 0 kg, got")
    sim.set_coefficients(added_mass=0.0)  # no added mass is allowed
    assert sim.added_mass_m11.tolist() == [0.0]


def test_config_errors_name_the_option_and_its_bound():
    from softjet_env.envs.config import VectorEnvConfig

    with pytest.raises(ParameterError) as err:
        EnvConfig(crank_speed_range=(1.0, 2.0, 3.0))
    assert str(err.value) == "crank_speed_range: expected (low, high) in rad/s, got (1.0, 2.0, 3.0)"
    with pytest.raises(ParameterError) as err:
        EnvConfig(crank_speed_range=(True, 2.0))  # a bool is no speed
    assert str(err.value) == "crank_speed_range: expected (low, high) in rad/s, got (True, 2.0)"
    with pytest.raises(ParameterError) as err:
        VectorEnvConfig(num_envs=1_000_001)
    assert str(err.value) == "num_envs: must lie in [1, 1000000], got 1000001"
    assert VectorEnvConfig(num_envs=1_000_000).num_envs == 1_000_000


def test_default_randomization_is_ten_percent_either_side_of_the_nominal_values():
    from softjet_env.envs.randomization import DomainRandomization

    p = load_prototype("prototype3")
    ranges = DomainRandomization(True, p).ranges
    cs_max = p.geometric_limit / (2.0 * p.crank_length)
    nominal = {"c_s": p.c_s, "v_e": p.v_e, "c_d": p.c_d, "x_am": p.added_mass, "c_tau": p.c_tau}
    cap = {"c_s": cs_max, "c_tau": 1.0}
    assert set(ranges) == set(nominal)
    for key, value in nominal.items():
        lo, hi = ranges[key]
        assert lo == pytest.approx(0.9 * value, rel=1e-12)
        assert hi == pytest.approx(min(1.1 * value, cap.get(key, np.inf)), rel=1e-12)
    assert ranges["v_e"][1] == pytest.approx(1.1 * p.v_e, rel=1e-12)  # uncapped: the full +10%


def test_softjet3d_randomized_motor_lag_reaches_the_actuator_and_reset_clears_the_terms():
    import gymnasium as gym

    import softjet_env  # noqa: F401  (registers the environments)

    env = gym.make("SoftJet3D-v0", prototype="prototype1", task="cruise",
                   domain_randomization={"motor_time_constant": (0.2, 0.3)}).unwrapped
    env.reset(seed=4)
    lag = env.core.coefficients["motor_time_constant"][0]
    assert 0.2 <= lag <= 0.3
    assert env.core.simulator.actuator.motor_time_constant[0] == lag
    env.step(np.array([1.0, 0.0, 0.0], dtype=np.float32))
    env.reset(seed=5)
    assert all(float(v[0]) == 0.0 for v in env.core.reward_terms.values())
    assert env.core.simulator.actuator.motor_time_constant[0] == env.core.coefficients["motor_time_constant"][0]


def test_vector_env_reset_with_one_seed_per_vehicle():
    """reset(seed=[s0, s1]): vehicle i follows a single env reset with s_i."""
    import gymnasium as gym

    import softjet_env  # noqa: F401

    kw = dict(task="track", reset_noise_scale=1.0)
    venv = gym.make_vec("SoftJet-v0", num_envs=2, vectorization_mode="vector_entry_point", **kw)
    obs, _ = venv.reset(seed=[11, 4])
    for i, seed in enumerate((11, 4)):
        single, _ = gym.make("SoftJet-v0", **kw).reset(seed=seed)
        np.testing.assert_array_equal(obs[i], single)
    assert not np.array_equal(obs[0], obs[1])
    venv.close()
