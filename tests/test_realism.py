"""The realism models (softjet_env/realism/, docs/REALISM.md) against their closed forms: the
Gauss-Markov current's mean, variance and autocorrelation sigma^2 exp(-|s|/T) (eqs C2, C3, at a
step where a first-order scheme would be far off), the sensors' noise, bias walk, hold and
quantization (eqs S1-S4), the delays' step responses (eqs D1, D2), and the files' validation.

Statistical checks compare an ensemble estimate over N independent vehicles with its closed form
within 4 standard errors of the estimator (a false alarm about once in 16 000 runs; the seeds are
fixed, so a run is reproducible)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from softjet_env.errors import ParameterError
from softjet_env.physics.constants import RHO_WATER
from softjet_env.physics.free_hull import FreeHull
from softjet_env.prototypes.prototype import load_prototype
from softjet_env.realism import (
    Channel,
    ChannelSpec,
    Current,
    DeadTime,
    DelayPath,
    FirstOrderLag,
    GaussMarkov,
    SensorSuite,
    load_randomization,
    load_realism,
    randomization_from_mapping,
    realism_from_mapping,
    vehicle_variant,
)
from softjet_env.realism.config import DELAY_SCHEMA
from softjet_env.realism.currents import CURRENT_SCHEMA, autocorrelation, profile_factor
from softjet_env.realism.noise import vehicle_seeds
from softjet_env.realism.runtime import RealismRuntime
from softjet_env.realism.schema import describe
from softjet_env.realism.sensors import GRAVITY, SENSOR_SCHEMA, depth_of, specific_force, white_sigma
from softjet_env.sim.backends import make_simulator
from softjet_env.sim.free_body import euler_to_quat, quat_to_mat

N = 4000


# -- currents (eqs C1-C3) -----------------------------------------------------------------------
def test_gauss_markov_one_step_is_the_exact_conditional_law():
    """From g = x0, one step of dt = 2T has mean exp(-2) x0 and variance sigma^2 (1 - exp(-4)):
    the exact discretization; Euler would give mean -x0 (1 - dt/T) and blow up."""
    sigma, tau, dt, x0 = np.array([0.01, 0.02, 0.005]), np.array([1.0, 2.0, 0.5]), 2.0, 0.03
    gm = GaussMarkov(N, 3, sigma, tau, seeds=vehicle_seeds(7, N))
    gm.g[:] = x0
    g = gm.step(dt * np.ones(1)[0])
    phi = np.exp(-dt / tau)
    var = sigma ** 2 * (1 - phi ** 2)
    assert np.all(np.abs(g.mean(axis=0) - phi * x0) < 4 * np.sqrt(var / N))
    # the sample variance's standard error is var sqrt(2 / (N - 1)) for a normal law
    assert np.all(np.abs(g.var(axis=0, ddof=1) - var) < 4 * var * math.sqrt(2 / (N - 1)))


def test_gauss_markov_is_stationary_with_the_closed_form_autocorrelation():
    sigma, tau, dt = 0.01, 1.5, 0.3
    gm = GaussMarkov(N, 1, sigma, tau, seeds=vehicle_seeds(3, N))
    gm.reset()
    g0 = gm.g[:, 0].copy()
    lags = (1, 3, 6, 12)
    seen = {0: g0}
    for k in range(1, max(lags) + 1):
        g = gm.step(dt)[:, 0]
        if k in lags:
            seen[k] = g
    assert abs(g0.mean()) < 4 * sigma / math.sqrt(N)
    for k, g in seen.items():
        r = autocorrelation(tau, sigma, k * dt)
        est = float(np.mean(g0 * g))
        # standard error of the mean of products of two unit-correlated normals: sigma^2 sqrt(1 + rho^2)
        se = sigma ** 2 * math.sqrt(1 + (r / sigma ** 2) ** 2) / math.sqrt(N)
        assert abs(est - r) < 4 * se, (k, est, r)
        assert abs(g.var() - sigma ** 2) < 4 * sigma ** 2 * math.sqrt(2 / N)  # stationary variance


def test_current_mean_profile_and_per_vehicle_reproducibility():
    depths, factors = (0.0, 1.0, 3.0), (1.0, 0.5, 0.0)
    assert np.allclose(profile_factor([0.5, 2.0, 10.0, -1.0], depths, factors), [0.75, 0.25, 0.0, 1.0])
    c = Current(3, mean=(0.1, -0.02, 0.0), profile=(depths, factors))
    c.reset()
    assert np.allclose(c.step(0.05, [0.0, 0.5, 2.0]), [[0.1, -0.02, 0], [0.075, -0.015, 0], [0.025, -0.005, 0]])
    # vehicle i of a batch seeded s follows a single vehicle seeded s + i, whatever N
    big = Current(5, intensity=(0.01, 0.01, 0.01), seeds=vehicle_seeds(11, 5))
    one = Current(1, intensity=(0.01, 0.01, 0.01), seeds=[14])
    big.reset()
    one.reset()
    for _ in range(70):  # beyond one block of draws
        assert np.array_equal(big.step(0.05, np.zeros(5))[3], one.step(0.05, np.zeros(1))[0])
    with pytest.raises(ParameterError, match="profile_depth_m"):
        Current(1, profile=((1.0, 0.5), (1.0, 1.0)))


# -- sensors (eqs S1-S4) ------------------------------------------------------------------------
def test_white_noise_has_the_density_times_root_rate_sigma():
    """An IMU at f_s = 100 Hz read every 0.01 s: each reading's noise is N_d sqrt(f_s)."""
    nd = 2.3e-3
    sig = white_sigma(nd, 100.0, 0.01)
    ch = Channel(ChannelSpec((sig,), (0.0,), (0.0,), 100.0), N, vehicle_seeds(1, N))
    ch.reset()
    e = np.array([ch.read(np.full(N, 0.4), 0.01 * k)[:, 0] - 0.4 for k in range(10)])
    assert abs(e.mean()) < 4 * nd * 10 / math.sqrt(e.size)
    assert abs(e.std() / (nd * 10.0) - 1.0) < 4 * math.sqrt(1 / (2 * e.size))


def test_bias_is_a_wiener_process_from_its_turn_on_law():
    """Var b(t) = sigma_b0^2 + sigma_w^2 t, and increments are independent of the past."""
    b0, w, dt = 0.05, 0.02, 0.25
    ch = Channel(ChannelSpec((0.0,), (w,), (b0,), 0.0), N, vehicle_seeds(5, N))
    ch.reset(time=0.0)
    start = ch.read(np.zeros(N), 0.0)[:, 0]  # the turn-on bias (no time walked yet)
    for k in range(1, 17):
        b = ch.read(np.zeros(N), k * dt)[:, 0]
        if k == 4:
            b1 = b.copy()
    t = 16 * dt
    var = b0 ** 2 + w ** 2 * t
    assert abs(start.var() - b0 ** 2) < 4 * b0 ** 2 * math.sqrt(2 / N)
    assert abs(b.var() - var) < 4 * var * math.sqrt(2 / N)
    inc = b - b1
    assert abs(np.mean(inc * b1)) < 4 * math.sqrt(w ** 2 * 12 * dt * (b0 ** 2 + w ** 2 * 4 * dt) / N)


def test_sample_and_hold_quantization_and_wrap():
    ch = Channel(ChannelSpec((0.0,), (0.0,), (0.0,), 20.0), 1)  # 20 Hz read at 100 Hz
    ch.reset()
    out = [ch.read([0.01 * k], 0.01 * k)[0, 0] for k in range(12)]
    # samples at t = 0, 0.05, 0.10 (the true value then), held in between
    assert np.allclose(out, [0.0] * 5 + [0.05] * 5 + [0.10] * 2)
    d = 2 * math.pi / 1024
    enc = Channel(ChannelSpec((0.0,), (0.0,), (0.0,), 0.0, d, wrap="2pi", floor=True), 3)
    enc.reset()
    a = np.array([0.5 * d, 100.3 * d, 2 * math.pi + 3.7 * d])
    assert np.allclose(enc.read(a, 0.0)[:, 0], [0.0, 100 * d, 3 * d])
    hd = Channel(ChannelSpec((0.0,), (0.0,), (0.0,), 0.0, wrap="pi"), 2)
    hd.reset()
    assert np.allclose(hd.read([3.5, -3.5], 0.0)[:, 0], [3.5 - 2 * math.pi, 2 * math.pi - 3.5])


def test_specific_force_and_depth_truth():
    R = quat_to_mat(np.stack([euler_to_quat(0, 0, 0), euler_to_quat(math.pi / 2, 0, 0), euler_to_quat(0, 0.3, 1.0)]))
    f = specific_force(R, np.array([[0, 0, 0], [0, 0, 0], [0, 0, -GRAVITY]]))
    assert np.allclose(f[0], [0, 0, GRAVITY])            # at rest: +g along body z (z up)
    assert np.allclose(f[1], [0, GRAVITY, 0], atol=1e-12)  # rolled 90 deg: along body y
    assert np.allclose(f[2], 0.0)                        # free fall reads nothing
    assert np.allclose(depth_of(np.array([[1.0, 2.0, -0.3]])), [0.3])


def test_realism_file_defaults_and_suite_layout():
    r = load_realism("default")
    specs = r.sensor_specs(0.05)
    assert list(specs) == ["imu", "depth", "heading", "encoder", "load"]
    assert specs["depth"].white[0] == pytest.approx(20.0 / (RHO_WATER * GRAVITY))  # eq S3
    suite = SensorSuite(specs, 2, vehicle_seeds(0, 2))
    suite.reset()
    truth = {"specific_force": np.zeros((2, 3)), "angular_rate": np.zeros((2, 3)), "depth": np.zeros(2),
             "yaw": np.zeros(2), "crank_angle": np.zeros(2), "load": np.zeros(2)}
    assert suite.read(truth, 0.0).shape == (2, suite.dim) == (2, 10)
    assert suite.names[:3] == ("accel_x", "accel_y", "accel_z")
    with pytest.raises(ParameterError, match="sensors.load: needs the true value 'load'"):
        suite.read({k: v for k, v in truth.items() if k != "load"}, 0.0)
    empty = realism_from_mapping({})
    assert not empty.any_sensor and not empty.any_delay and not empty.current["enabled"]


@pytest.mark.parametrize(("data", "message"), [
    ({"imu": {"sample_rate_hz": -1.0}}, r"imu.sample_rate_hz: must lie in \[0, 10000\] Hz, got -1.0 Hz"),
    ({"heading": {"noise_deg": 200.0}}, r"heading.noise_deg: must lie in \[0, 180\] deg, got 200.0 deg"),
    ({"imu": {"sample_rate": 10.0}}, "did you mean 'sample_rate_hz'"),
    ({"deph": {}}, r"did you mean \[depth\]"),
    ({"encoder": {"counts_per_rev": 10.5}}, "must be an integer"),
    ({"current": {"mean_m_per_s": [0, 0]}}, "three numbers"),
    ({"load": {"kind": "torque"}}, "'motor_current', 'cable_tension'"),
])
def test_realism_file_errors_name_the_key_and_its_units(data, message):
    with pytest.raises(ParameterError, match=message):
        realism_from_mapping(data)


# -- delays (eqs D1, D2) ------------------------------------------------------------------------
def test_dead_time_shifts_each_vehicle_by_its_steps():
    dl = DeadTime(3, 1, steps=[0, 1, 3])
    out = np.array([dl(np.full(3, float(k))) for k in range(6)])
    k = np.arange(6)[:, None]
    assert np.array_equal(out, np.maximum(k - np.array([0, 1, 3]), 0).astype(float))  # u_0 fills the line
    with pytest.raises(ParameterError, match="whole control steps"):
        DeadTime(1, 1, steps=1.5)


def test_first_order_lag_step_response_is_exact():
    dt, tau = 0.05, np.array([0.0, 0.1, 0.7])
    lag = FirstOrderLag(3, dt, tau=tau)
    lag.reset(value=np.zeros((3, 1)))
    out = np.array([lag(np.ones(3)) for _ in range(20)])
    t = dt * np.arange(1, 21)[:, None]
    expected = np.where(tau > 0, 1 - np.exp(-t / np.where(tau > 0, tau, 1)), 1.0)
    assert np.allclose(out, expected, rtol=0, atol=1e-14)
    path = DelayPath(1, dt, steps=2, tau=0.1)
    path.reset()
    path.lag.reset(value=np.zeros((1, 1)))
    first = path(np.zeros(1))  # fills the line with 0
    ys = [path(np.ones(1))[0] for _ in range(4)]
    assert first[0] == 0.0 and ys[0] == ys[1] == 0.0  # two steps of dead time, then the lag
    assert ys[2] == pytest.approx(1 - math.exp(-dt / 0.1)) and ys[3] == pytest.approx(1 - math.exp(-2 * dt / 0.1))


# -- randomization file -------------------------------------------------------------------------
def test_randomization_file_resolves_relative_ranges_and_samples_inside():
    p = load_prototype("prototype3")
    ranges = load_randomization("vehicles").resolve(p, motor_time_constant=0.05)
    r = ranges.ranges
    assert r["c_d"] == pytest.approx((0.8 * p.c_d, 1.2 * p.c_d))
    assert r["cb_offset"] == pytest.approx((3e-3, 7e-3))
    assert set(ranges.episode_spec()) == {"c_s", "v_e", "c_d", "x_am", "c_tau", "motor_time_constant"}
    draws = ranges.sample(np.random.default_rng(0), 2000)
    for k, (lo, hi) in r.items():
        assert np.all((draws[k] >= lo) & (draws[k] <= hi)), k
    assert set(np.unique(draws["actuation_steps"])) == {0, 1, 2}  # integers, both ends included
    one = ranges.sample(np.random.default_rng(1))
    v = vehicle_variant(p, one)
    hull = FreeHull.from_prototype(v)
    assert v.mass == one["mass"] and hull.cb_offset == one["cb_offset"] and hull.added_mass[1] == one["m22"]
    assert hull.solid_volume == pytest.approx(p.mass / RHO_WATER)  # the nominal vehicle's: a trim error


@pytest.mark.parametrize(("data", "message"), [
    ({"hull": {"mass_g": [-1, 400]}}, r"randomization.hull.mass_g: needs low <= high, both in \(0, 100000\] g, got \[-1, 400\] g"),
    ({"hull": {"drag_coeficient": [1, 2]}}, "did you mean 'drag_coefficient'"),
    ({"delays": {"actuation_steps": [0, 1.5]}}, "expected whole control steps"),
    ({"delays": {"actuation_steps": {"relative": 0.1}}}, r"expected \[low, high\]"),
    ({"shell": {"stretch_coefficient": {"relative": 1.5}}}, r"relative: must lie in \[0, 1\)"),
    ({"shell": {"stretch_coefficient": [0.5, 5.0]}}, "geometric limit"),
    ({"hul": {}}, r"did you mean \[hull\]"),
])
def test_randomization_file_errors(data, message):
    with pytest.raises(ParameterError, match=message):
        randomization_from_mapping(data).resolve(load_prototype("prototype3"))


# -- the runtime on a simulator (realism/runtime.py) ------------------------------------------------
def _quiet(tables):
    """A realism file with the given sensors on and every noise off (exact readings)."""
    zero = {"imu": {"accel_noise_density_m_per_s2_per_sqrt_hz": 0.0, "accel_bias_walk_m_per_s3_per_sqrt_hz": 0.0,
                    "accel_bias_initial_m_per_s2": 0.0, "gyro_noise_density_rad_per_s_per_sqrt_hz": 0.0,
                    "gyro_bias_walk_rad_per_s2_per_sqrt_hz": 0.0, "gyro_bias_initial_rad_per_s": 0.0,
                    "sample_rate_hz": 0.0},
            "depth": {"noise_pa": 0.0, "resolution_pa": 0.0}, "heading": {"noise_deg": 0.0, "bias_initial_deg": 0.0,
                                                                          "resolution_deg": 0.0, "sample_rate_hz": 0.0},
            "encoder": {}, "load": {"current_noise_a": 0.0, "current_resolution_a": 0.0}}
    data = {name: {"enabled": True, **zero[name]} for name in tables}
    return realism_from_mapping(data)


def test_runtime_reads_the_surge_simulator_exactly_without_noise():
    p = load_prototype("prototype3")
    sim = make_simulator(p, 2, backend="batch", nthread=1)
    sim.reset()
    rt = RealismRuntime(_quiet(("imu", "encoder", "load")), p, 2, 0.05, seeds=[0, 1])
    rt.reset()
    d = 2 * math.pi / 1024
    u_prev = sim.u.copy()
    for _ in range(12):
        cmd = rt.actuate(np.array([6.0, 9.0]))
        sim.step(cmd, 50)
        y = rt.observe(rt.truth(sim, cmd), sim.time)
        assert np.allclose(y[:, 0], (sim.u - u_prev) / 0.05) and np.allclose(y[:, 2], GRAVITY)  # eq S4, level hull
        assert np.array_equal(y[:, 6], d * np.floor(sim.shell.alpha / d))  # the encoder's counts
        u_prev = sim.u.copy()
    assert rt.names == ("accel_x", "accel_y", "accel_z", "gyro_x", "gyro_y", "gyro_z", "crank_angle", "load")
    with pytest.raises(ParameterError, match="realism.heading: the surge hull"):
        RealismRuntime(_quiet(("heading",)), p, 1, 0.05)


def test_runtime_free_body_at_rest_reads_gravity_depth_and_heading():
    p = load_prototype("prototype3")
    sim = make_simulator(p, 2, backend="batch", kind="6dof", nthread=1)
    sim.reset()
    rt = RealismRuntime(_quiet(("imu", "depth", "heading")), p, 2, 0.05, kind="6dof", seeds=[0, 1])
    rt.reset()
    for _ in range(3):
        sim.step(np.zeros(2), 50)
        y = rt.observe(rt.truth(sim, np.zeros(2)), sim.shell.time)
    # neutral, level and still: the accelerometer reads +g up, the gyro nothing, depth and yaw 0
    assert np.allclose(y[:, :3], [0.0, 0.0, GRAVITY], atol=1e-6) and np.allclose(y[:, 3:], 0.0, atol=1e-9)


def test_runtime_draws_delays_per_vehicle_from_the_randomization_file():
    p = load_prototype("prototype3")
    ranges = randomization_from_mapping({"delays": {"actuation_steps": [0, 3]}}).resolve(p)
    rt = RealismRuntime(realism_from_mapping({}), p, 4, 0.05, ranges=ranges, seeds=vehicle_seeds(9, 4))
    rt.reset()
    steps = rt.draws["actuation_steps"]
    out = np.array([rt.actuate(np.full(4, float(k))) for k in range(8)])
    assert np.array_equal(out, np.maximum(np.arange(8)[:, None] - steps[None, :], 0))  # eq D1 per vehicle
    one = RealismRuntime(realism_from_mapping({}), p, 1, 0.05, ranges=ranges, seeds=[9 + 2])
    one.reset()
    assert one.draws["actuation_steps"][0] == steps[2]  # vehicle i seeded s + i draws as one vehicle


def test_set_current_is_the_constructors_current_per_vehicle():
    """A current set per vehicle between intervals acts as the constructor's uniform current does
    (both the added-mass term and MuJoCo's wind), and survives a snapshot."""
    p = load_prototype("prototype3")
    c = (0.03, -0.02, 0.01)
    ref = make_simulator(p, 1, backend="batch", kind="6dof", nthread=1, current=c)
    sim = make_simulator(p, 2, backend="batch", kind="6dof", nthread=1)
    sim.set_current([c, (0.0, 0.0, 0.0)])
    for s in (ref, sim):
        s.reset()
        for _ in range(10):
            s.step(np.full(s.n, 8.0), 50)
    assert np.array_equal(sim.position[0], ref.position[0])
    assert np.linalg.norm(sim.position[0] - sim.position[1]) > 3e-4  # the current moved vehicle 0 (0.67 mm)
    again = make_simulator(p, 2, backend="batch", kind="6dof", nthread=1)
    again.set_state(sim.get_state())
    assert np.array_equal(again.water_velocity, sim.water_velocity)
    with pytest.raises(ParameterError, match="current: each magnitude"):
        sim.set_current((9.0, 0.0, 0.0))


def test_a_drawn_mass_is_a_trim_error_the_free_body_sinks_with():
    """vehicle_variant keeps the solid volume: 2 % more dry mass Delta m sinks the vehicle from
    rest at a = Delta m g / (M + rho V + m33), the heave added mass included (drag ~ v^2 is
    negligible over 0.2 s), so z(t) = -a t^2 / 2."""
    p = load_prototype("prototype3")
    dm = 0.02 * p.mass
    v = vehicle_variant(p, {"mass": p.mass + dm})
    hull = FreeHull.from_prototype(v)
    sim = make_simulator(v, 1, backend="batch", kind="6dof", nthread=1)
    sim.reset()
    water = float(v.water_volume(sim.shell.eps[0]))
    a = dm * GRAVITY / (float(hull.mass(water)) + hull.added_mass[2])
    for _ in range(4):
        sim.step(np.zeros(1), 50)
    t = 0.2
    assert sim.position[0, 2] == pytest.approx(-0.5 * a * t * t, rel=0.02)


def test_docs_tables_give_every_key_and_its_default():
    """docs/REALISM.md's key tables are the schema's: every key with its default in the key's units."""
    doc = Path(__file__).resolve().parents[1] / "docs" / "REALISM.md"
    if not doc.is_file():
        pytest.skip("docs/ is not beside an installed package")
    text = doc.read_text(encoding="utf-8")
    for schema in (*SENSOR_SCHEMA.values(), DELAY_SCHEMA, CURRENT_SCHEMA):
        for key, default, meaning in describe(schema):
            assert f"| `{key}` | {default} | {meaning} |" in text, key


def test_reading_some_vehicles_leaves_the_others_streams_alone():
    """A partial read (a vector env's reset of some vehicles) draws nothing for the others: their
    next readings are those of a suite that never made the partial read."""
    r = load_realism("default")
    specs = r.sensor_specs(0.05)
    truth = {"specific_force": np.ones((3, 3)), "angular_rate": np.zeros((3, 3)), "depth": np.zeros(3),
             "yaw": np.zeros(3), "crank_angle": np.zeros(3), "load": np.zeros(3)}
    a, b = (SensorSuite(specs, 3, vehicle_seeds(1, 3)) for _ in range(2))
    for s in (a, b):
        s.reset()
        s.read(truth, 0.0)
    a.read(truth, 0.01, index=[1])  # only vehicle 1 of suite a
    ya, yb = a.read(truth, 0.05), b.read(truth, 0.05)
    assert np.array_equal(ya[[0, 2]], yb[[0, 2]]) and not np.array_equal(ya[1], yb[1])
    dl = DelayPath(3, 0.05, 1, steps=1, tau=0.1)
    ref = DelayPath(3, 0.05, 1, steps=1, tau=0.1)
    for d in (dl, ref):
        d.reset()
        d(np.zeros(3))
    dl(np.ones(3), index=[0])
    out, expect = dl(np.full(3, 2.0)), ref(np.full(3, 2.0))
    assert np.array_equal(out[1:], expect[1:]) and out[0] != expect[0]


def test_sensor_noise_of_a_vehicle_depends_on_its_seed_only():
    specs = load_realism("default").sensor_specs(0.05)
    truth = {"specific_force": np.zeros((3, 3)), "angular_rate": np.zeros((3, 3)), "depth": np.zeros(3),
             "yaw": np.zeros(3), "crank_angle": np.zeros(3), "load": np.zeros(3)}
    big, one = SensorSuite(specs, 3, vehicle_seeds(40, 3)), SensorSuite(specs, 1, [42])
    big.reset()
    one.reset()
    for k in range(80):  # beyond one block of draws
        t = 0.05 * k
        y3 = big.read(truth, t)
        y1 = one.read({key: v[:1] for key, v in truth.items()}, t)
        assert np.array_equal(y3[2], y1[0])
    assert not np.array_equal(y3[0], y3[2])
