"""The paper's alternative readings as model options (issue 11; docs/MODEL.md, section 3)."""

import math

import numpy as np
import pytest

from softjet_env.errors import ParameterError
from softjet_env.physics.actuator import LOADED, RELEASE, Actuator
from softjet_env.physics.motor import calibrated_speed_drop
from softjet_env.prototypes import load_prototype

READING_SETS = [
    {"reengagement": "profile", "refill": "held"},
    {"reengagement": "ratchet", "refill": "held"},
    {"reengagement": "profile", "refill": "free"},
    {"reengagement": "ratchet", "refill": "free"},
    {"loaded_speed": "drop"},
    {"reengagement": "ratchet", "refill": "free", "loaded_speed": "drop"},
]


def _ratchet_pulses(p, omega, duration):
    """Pulses in ``duration`` s at a constant crank speed from alpha = 0, ideal motor, ratchet.

    A loaded half-turn pi / (C_tau omega), a free half-turn pi / omega, then, if the shell has not
    refilled (t_refill = sqrt(eps_max / V_e) longer than the free half-turn), as many free
    revolutions 2 pi / omega as the rest of the refill needs. Pulse k ends at t_L + k period.
    """
    t_refill = math.sqrt(2.0 * p.c_s * p.crank_length / p.v_e)
    t_load, t_free, t_rev = math.pi / (p.c_tau * omega), math.pi / omega, 2.0 * math.pi / omega
    extra = math.ceil(max(0.0, t_refill - t_free) / t_rev)
    period = t_load + t_free + extra * t_rev
    return math.floor((duration - t_load) / period) + 1, 1.0 / period


def _run(act, omegas, seconds, chunk=50, dt=1e-3):
    out = []
    for _ in range(int(round(seconds / (chunk * dt)))):
        out.append(act.advance(omegas, dt, chunk))
    return out


def test_ratchet_pulse_rate_matches_its_closed_form_single_and_vectorized(p3):
    omegas = np.array([3.0, 7.65, 10.0, 15.0, 25.0])
    duration = 30.0
    batch = Actuator(p3, omegas.size, motor_time_constant=0.0, reengagement="ratchet")
    batch.reset(motor_speed=omegas)
    _run(batch, omegas, duration)
    for i, w in enumerate(omegas):
        single = Actuator(p3, 1, motor_time_constant=0.0, reengagement="ratchet")
        single.reset(motor_speed=w)
        _run(single, float(w), duration)
        expected, _ = _ratchet_pulses(p3, float(w), duration)
        assert single.pulses[0] == expected, w
        assert batch.pulses[i] == expected, w
    # Above omega_sync the ratchet skips revolutions: 10 rad/s pulses at about half the profile's rate.
    profile = Actuator(p3, 1, motor_time_constant=0.0)
    profile.reset(motor_speed=10.0)
    _run(profile, 10.0, duration)
    assert profile.pulses[0] > 1.8 * batch.pulses[2]


def test_ratchet_equals_profile_below_synchronization(p3):
    # Slow enough that the shell refills within the free half-turn: the cable meets a refilled
    # shell at alpha = 0 under both readings, so the runs coincide.
    runs = []
    for reading in ("profile", "ratchet"):
        act = Actuator(p3, 1, motor_time_constant=0.0, reengagement=reading)
        act.reset(motor_speed=3.0)
        runs.append(np.concatenate([r.thrust[:, 0] for r in _run(act, 3.0, 6.0)]))
    np.testing.assert_allclose(runs[0], runs[1], rtol=0, atol=1e-12)


def test_free_refill_follows_the_free_law_through_release(p3):
    # At a slow crank the held shell follows the crank (eps_c > eps_free); the free shell does not.
    held = Actuator(p3, 1, motor_time_constant=0.0, refill="held")
    free = Actuator(p3, 1, motor_time_constant=0.0, refill="free")
    for act in (held, free):
        act.reset(motor_speed=2.0)
    top, v_e = free.eps_max[0], free.v_e[0]
    t_load = math.pi / (p3.c_tau * 2.0)
    rh = _run(held, 2.0, 2.5, chunk=10)
    rf = _run(free, 2.0, 2.5, chunk=10)
    t = (np.arange(250 * 10) + 0.5) * 1e-3
    eps_h = np.concatenate([r.eps[:, 0] for r in rh])
    eps_f = np.concatenate([r.eps[:, 0] for r in rf])
    taut_f = np.concatenate([r.taut[:, 0] for r in rf])
    release = (t > t_load + 2e-3) & (t < t_load + math.pi / 2.0 - 2e-3)
    law = np.maximum(top - v_e * (t - t_load) ** 2, 0.0)
    np.testing.assert_allclose(eps_f[release], law[release], rtol=0, atol=1e-12)
    assert not taut_f[release].any()
    # The held shell is still above the free law (it follows the crank) for most of the release.
    assert np.mean(eps_h[release] > law[release] + 1e-6) > 0.5
    crank = top * np.sin(0.5 * np.minimum(math.pi + 2.0 * (t - t_load), 2 * math.pi))
    np.testing.assert_allclose(eps_h[release], np.maximum(crank, law)[release], rtol=0, atol=1e-9)


@pytest.mark.parametrize("readings", READING_SETS, ids=lambda r: "-".join(r.values()))
def test_vectorized_equals_single_for_every_reading(p3, readings):
    rng = np.random.default_rng(3)
    n = 4
    batch = Actuator(p3, n, motor_time_constant=[0.0, 0.05, 0.1, 0.3], **readings)
    singles = [Actuator(p3, 1, motor_time_constant=tc, **readings) for tc in (0.0, 0.05, 0.1, 0.3)]
    alpha0 = [0.0, 0.5, 2.0, 0.0]
    batch.reset(alpha=alpha0)
    for s, a in zip(singles, alpha0, strict=True):
        s.reset(alpha=a)
    for _ in range(120):
        cmd = rng.uniform(0.5, 30.0, size=n)
        rb = batch.advance(cmd, 1e-3, 50)
        for i, s in enumerate(singles):
            rs = s.advance(float(cmd[i]), 1e-3, 50)
            for field in ("eps", "flow", "thrust", "alpha", "crank_speed"):
                np.testing.assert_allclose(getattr(rs, field)[:, 0], getattr(rb, field)[:, i],
                                           rtol=1e-12, atol=1e-12, err_msg=field)
            assert (rs.taut[:, 0] == rb.taut[:, i]).all()
    assert [s.pulses[0] for s in singles] == batch.pulses.tolist()


def test_taut_property_follows_the_reading(p3):
    act = Actuator(p3, 1, motor_time_constant=0.0, refill="free")
    act.reset(motor_speed=1.0)
    while act.mode[0] != RELEASE:
        act.advance(1.0, 1e-3, 10)
    assert not act.taut[0]
    held = Actuator(p3, 1, motor_time_constant=0.0)
    held.reset(motor_speed=1.0)
    while held.mode[0] != RELEASE:
        held.advance(1.0, 1e-3, 10)
    assert held.taut[0]  # at 1 rad/s the crank lets the shell out slower than it refills
    assert LOADED != RELEASE


def test_speed_drop_calibration_and_pulse_rate_closed_form(p3):
    d = calibrated_speed_drop()
    # f = 1 / (pi / (omega - d) + pi / omega) gives P3's 1.13 pps at 7.65 rad/s (issue 11: 1.03 rad/s).
    assert d == pytest.approx(1.0262206, abs=1e-6)
    assert 1.0 / (math.pi / (7.65 - d) + math.pi / 7.65) == pytest.approx(1.13, rel=1e-12)
    omegas = np.array([2.0, 4.0, 6.0, 7.65])  # below omega_sync = pi / t_refill: never idle (tested)
    duration = 30.0
    batch = Actuator(p3, omegas.size, motor_time_constant=0.0, loaded_speed="drop")
    batch.reset(motor_speed=omegas)
    _run(batch, omegas, duration)
    for i, w in enumerate(omegas):
        t_load = math.pi / (w - d)
        f = 1.0 / (t_load + math.pi / w)
        expected = math.floor((duration - t_load) * f) + 1
        single = Actuator(p3, 1, motor_time_constant=0.0, loaded_speed="drop")
        single.reset(motor_speed=w)
        _run(single, float(w), duration)
        assert single.pulses[0] == expected == batch.pulses[i], w
    assert np.all(batch.idle_time < 1e-12)


def test_speed_drop_stalls_the_loaded_crank_while_the_motor_is_slower_than_the_drop(p3):
    # From rest the first-order motor spins up as w (1 - e^(-t/T)); the loaded crank turns at
    # max(omega_m - d, 0), so it stands still until omega_m = d, then its angle is the integral.
    w, T, d = 6.0, 0.3, 1.5
    act = Actuator(p3, 1, motor_time_constant=T, loaded_speed="drop", speed_drop=d)
    act.reset(motor_speed=0.0)
    res = _run(act, w, 0.4, chunk=20)
    t = (np.arange(400) + 0.5) * 1e-3
    speed = np.concatenate([r.crank_speed[:, 0] for r in res])
    alpha = np.concatenate([r.alpha[:, 0] for r in res])
    omega_m = w * (1.0 - np.exp(-t / T))
    np.testing.assert_allclose(speed, np.maximum(omega_m - d, 0.0), rtol=0, atol=1e-12)
    t_star = -T * math.log(1.0 - d / w)
    phi_u = w * t - w * T * (1.0 - np.exp(-t / T)) - d * t
    phi_star = w * t_star - w * T * (1.0 - math.exp(-t_star / T)) - d * t_star
    np.testing.assert_allclose(alpha, np.where(t > t_star, phi_u - phi_star, 0.0), rtol=0, atol=1e-12)
    assert (alpha[t < t_star] == 0.0).all() and alpha[-1] > 0.1


def test_ratio_reading_is_the_default_and_drop_changes_the_run(p3):
    runs = {}
    for kw in ({}, {"loaded_speed": "ratio"}, {"loaded_speed": "drop"}):
        act = Actuator(p3, 1, **kw)
        act.reset()
        runs[kw.get("loaded_speed", "")] = np.concatenate([r.thrust[:, 0] for r in _run(act, 10.0, 3.0)])
    assert np.array_equal(runs[""], runs["ratio"])
    assert np.abs(runs["drop"] - runs["ratio"]).max() > 1e-3


@pytest.mark.parametrize("name, value", [("reengagement", "clutch"), ("refill", "suction"),
                                         ("loaded_speed", "torque")])
def test_unknown_reading_is_refused_with_the_allowed_values(p3, name, value):
    with pytest.raises(ParameterError, match=rf"{name}.*'{value}'") as exc:
        Actuator(p3, 1, **{name: value})
    msg = str(exc.value)
    allowed = {"reengagement": "'profile', 'ratchet'", "refill": "'held', 'free'", "loaded_speed": "'ratio', 'drop'"}
    assert allowed[name] in msg


def test_negative_speed_drop_is_refused(p3):
    with pytest.raises(ParameterError, match=r"speed_drop.*-1.0 rad/s"):
        Actuator(p3, 1, loaded_speed="drop", speed_drop=-1.0)


# -- the keywords: prototype [model] table, EnvConfig, simulators, simulate_reference ------------
def _with_model(p, model):
    import tomllib

    from softjet_env.prototypes.prototype import prototype_from_mapping, prototype_to_toml

    data = tomllib.loads(prototype_to_toml(p))
    data["model"] = model
    return prototype_from_mapping(data), data


def test_prototype_model_table_sets_the_actuator_and_round_trips(p3, tmp_path):
    import pickle
    import tomllib

    from softjet_env.prototypes.prototype import prototype_from_mapping, prototype_to_toml

    q, _ = _with_model(p3, {"reengagement": "ratchet", "refill": "free", "loaded_speed": "drop",
                            "speed_drop_rad_per_s": 0.75})
    assert dict(q.model) == {"reengagement": "ratchet", "refill": "free", "loaded_speed": "drop",
                             "speed_drop": 0.75}
    act = Actuator(q, 2)
    assert (act.reengagement, act.refill, act.loaded_speed, act.speed_drop) == ("ratchet", "free", "drop", 0.75)
    # A keyword overrides the file.
    assert Actuator(q, 1, refill="held", speed_drop=0.5).refill == "held"
    again = prototype_from_mapping(tomllib.loads(prototype_to_toml(q)))
    assert dict(again.model) == dict(q.model)
    assert dict(pickle.loads(pickle.dumps(q)).model) == dict(q.model)
    # No [model] table: today's readings.
    plain = Actuator(p3, 1)
    assert (plain.reengagement, plain.refill, plain.loaded_speed) == ("profile", "held", "ratio")
    assert plain.speed_drop == pytest.approx(calibrated_speed_drop(), rel=1e-15)


@pytest.mark.parametrize("model, key, message", [
    ({"refill": "suction"}, "model.refill", "'held', 'free'"),
    ({"reengagement": 3}, "model.reengagement", "expected a string"),
    ({"loaded_speed": "torque"}, "model.loaded_speed", "'ratio', 'drop'"),
    ({"speed_drop_rad_per_s": -0.5}, "model.speed_drop_rad_per_s", "-0.5 rad/s"),
    ({"speed_drop": 1.0}, "model.speed_drop", "allowed keys here: loaded_speed, mean_speed, reengagement, refill, speed_drop_rad_per_s"),
])
def test_prototype_model_table_refuses_bad_values(p3, model, key, message):
    with pytest.raises(ParameterError) as exc:
        _with_model(p3, model)
    assert exc.value.key == key
    assert message in str(exc.value)


def test_env_config_reading_keywords_validate_and_reach_the_simulator():
    import gymnasium as gym

    from softjet_env.envs.config import EnvConfig

    with pytest.raises(ParameterError, match=r"refill.*'held', 'free'.*'soak'"):
        EnvConfig(refill="soak")
    with pytest.raises(ParameterError, match=r"speed_drop.*-2"):
        EnvConfig(speed_drop=-2.0)
    env = gym.make("SoftJet-v0", reengagement="ratchet", loaded_speed="drop", speed_drop=0.8)
    act = env.unwrapped.core.physics.actuator
    assert (act.reengagement, act.refill, act.loaded_speed, act.speed_drop) == ("ratchet", "held", "drop", 0.8)
    env.close()


def test_simulators_keep_their_readings_through_pickling(p3):
    import pickle

    from softjet_env.sim.batched import BatchSimulator
    from softjet_env.sim.single import MujocoSimulator

    for sim in (MujocoSimulator(p3, refill="free"), BatchSimulator(p3, 2, refill="free", nthread=1)):
        again = pickle.loads(pickle.dumps(sim))
        assert again.actuator.refill == "free" and again.actuator.reengagement == "profile"


def test_simulate_reference_takes_the_readings(p3):
    from softjet_env.physics.reference import simulate_reference

    base = simulate_reference(p3, 15.0, 6.0)
    ratchet = simulate_reference(p3, 15.0, 6.0, reengagement="ratchet")
    # Above omega_sync the ratchet skips revolutions: fewer pulses, by the closed form's ratio.
    assert ratchet.pulses < 0.6 * base.pulses
    drop = simulate_reference(p3, 7.65, 6.0, loaded_speed="drop", motor_time_constant=0.0)
    d = calibrated_speed_drop()
    assert drop.pulses == math.floor((6.0 - math.pi / (7.65 - d)) * 1.13) + 1


# -- named crank speed ranges ---------------------------------------------------------------------
def test_crank_speed_range_names(p3):
    from softjet_env.envs.config import DEFAULT_CRANK_SPEED_RANGE, EnvConfig

    assert EnvConfig().crank_speed_range == DEFAULT_CRANK_SPEED_RANGE == (0.0, 2 * math.pi * 3.2)
    assert EnvConfig(crank_speed_range="profile").crank_speed_range == DEFAULT_CRANK_SPEED_RANGE
    top = EnvConfig(crank_speed_range="motor").crank_speed_range
    # P3's motor tops out at 1.5 pps: omega = 1.5 pi (1 + 1 / C_tau), about 10.2 rad/s.
    assert top == (0.0, pytest.approx(1.5 * math.pi * (1.0 + 1.0 / p3.c_tau), rel=1e-15))
    assert top[1] == pytest.approx(10.155, abs=1e-3)
    p1 = EnvConfig(prototype="prototype1", crank_speed_range="motor").crank_speed_range
    assert p1[1] == pytest.approx(6.5 * math.pi * (1.0 + 1.0 / load_prototype("prototype1").c_tau), rel=1e-15)
    with pytest.raises(ParameterError, match=r"crank_speed_range.*'profile', 'motor'.*'fast'"):
        EnvConfig(crank_speed_range="fast")
    bare = p3.replace(motor_range_pps=None)
    with pytest.raises(ParameterError, match=r"crank_speed_range.*motor_range_pps"):
        EnvConfig(prototype=bare, crank_speed_range="motor")


# -- behaviours of the default reading the documentation states (issue 11, item 3) ---------------
def _impulse_ratio(p, v_e, omega, cycles=2, dt=1e-3):
    """Ingestion over expulsion impulse over whole cycles: ``cycles`` counts the starts of loaded
    turns, the first at the first step, so 2 is one whole cycle (to the start of the next loaded
    turn). Each step's thrust is the actuator's interval mean, so the sums do not depend on dt
    (1e-3 s and 2e-4 s meet the closed form to 9e-11 and 1e-11)."""
    act = Actuator(p, 1, motor_time_constant=0.0, v_e=v_e)
    act.reset(motor_speed=omega)
    out = back = 0.0
    prev, seen = act.mode[0], 0
    while seen < cycles:
        th = act.advance(omega, dt, 1).thrust[0, 0]
        out, back = (out + th, back) if th > 0.0 else (out, back - th)
        if act.mode[0] == LOADED and prev != LOADED:
            seen += 1
        prev = act.mode[0]
    return back / out


def test_low_frequency_impulse_ratio_is_cf2_over_cf1_c_tau(p3):
    # When the shell follows the crank both ways, int Q^2 dt = omega_crank int (dV/dalpha)^2 dalpha
    # over each half-turn, so ingestion / expulsion = C_f2 omega / (C_f1 C_tau omega).
    closed = p3.c_f_in / (p3.c_f_out * p3.c_tau)
    assert closed == pytest.approx(0.7294, abs=1e-4)
    omega = 1.0
    # The shell follows the crank in release when V_e >= eps_max omega^2 / 8.
    v_follow = p3.eps_max * omega**2 / 8.0
    for v_e in (1.01 * v_follow, 0.1, 10.0):
        assert _impulse_ratio(p3, v_e, omega) == pytest.approx(closed, rel=1e-9)  # measured 8.7e-11
    # Slower refills let the shell leave the crank; the ingestion stays well below the expulsion.
    for v_e in (0.5 * v_follow, 0.2 * v_follow):
        assert _impulse_ratio(p3, v_e, omega) < 0.75


@pytest.mark.parametrize("v_e", [0.02, 0.1, 1.0])
def test_low_frequency_mean_speed_is_positive_held_and_negative_free(p3, v_e):
    from softjet_env.physics.reference import simulate_reference

    held = simulate_reference(p3.replace(v_e=v_e), 2.5, 25.0, dt=2e-3)
    assert held.U.mean() > 0.005
    if v_e >= 0.1:  # the free shell's fast refill: ingestion outweighs expulsion (issue 11's minima)
        free = simulate_reference(p3.replace(v_e=v_e), 2.5, 25.0, dt=2e-3, refill="free")
        assert free.U.mean() < -0.01


def test_fig17_inflow_is_faster_than_outflow_under_the_default_reading(p3):
    # Fig 17 says the inflow is slower than the outflow; at P3's 7.65 rad/s the model's peak inflow
    # is 488 mL/s against a peak outflow of 389 mL/s (docs/REPRODUCTION.md).
    act = Actuator(p3, 1, motor_time_constant=0.0)
    act.reset(motor_speed=7.65)
    flow = np.concatenate([r.flow[:, 0] for r in _run(act, 7.65, 10.0)])[5000:]
    assert flow.max() * 1e6 == pytest.approx(389.0, abs=0.5)
    assert -flow.min() * 1e6 == pytest.approx(487.7, abs=0.5)
    # The outflow peak is the crank's: C_tau omega C_s l max(dV/deps cos(alpha/2)).
    top = act.eps_max[0]
    alpha = np.linspace(0.0, math.pi, 20001)
    q_crank = p3.dejected_volume_deps(top * np.sin(alpha / 2)) * 0.5 * top * np.cos(alpha / 2) * p3.c_tau * 7.65
    assert flow.max() == pytest.approx(q_crank.max(), rel=1e-3)


def test_spheroid_added_mass_rule(p3):
    import tomllib

    from softjet_env.physics.added_mass import lamb_coefficients
    from softjet_env.prototypes.prototype import prototype_from_mapping, prototype_to_toml

    data = tomllib.loads(prototype_to_toml(p3))
    del data["hull"]["added_mass_g"]
    data["hull"]["added_mass_rule"] = "spheroid"
    q = prototype_from_mapping(data)
    a, b = p3.shell_length / 2, p3.sections[0].radius
    k1 = lamb_coefficients(a / b)[0]
    assert q.added_mass == pytest.approx(k1 * 1000.0 * 4.0 / 3.0 * math.pi * a * b * b, rel=1e-12)
    assert q.added_mass == pytest.approx(0.0572, abs=5e-4)  # not the table's 102.7 g
    assert p3.added_mass == pytest.approx(0.1027, rel=1e-12)
    again = prototype_from_mapping(tomllib.loads(prototype_to_toml(q)))
    assert again.added_mass == q.added_mass
    # P2's 210 x 80 mm spheroid gives what P1's and P3's tables print.
    p2 = load_prototype("prototype2")
    from softjet_env.prototypes.schema import spheroid_added_mass_kg

    assert spheroid_added_mass_kg(p2.shell_length, p2.sections[0].radius) == pytest.approx(0.1027, abs=5e-4)
    data["hull"]["added_mass_g"] = 100.0
    with pytest.raises(ParameterError, match="hull.added_mass_g.*not both"):
        prototype_from_mapping(data)
    data["hull"]["added_mass_rule"] = "cylinder"
    with pytest.raises(ParameterError, match=r"hull.added_mass_rule.*'table', 'spheroid'.*'cylinder'"):
        prototype_from_mapping(data)


def test_claims_by_reading_table_verdicts_follow_from_its_numbers(tmp_path):
    import json

    from softjet_env.paper.reproduce import claims_by_reading, fig_readings, render_claims_table

    cols = {"default": {}, "free refill": {"refill": "free"}, "steady": {"mean_speed": "steady"}}
    table = claims_by_reading([0.5, 1.5, 2.75], 5.0, 4.0, columns=cols)
    assert table["columns"] == ["default", "free refill", "steady"]
    cells = table["cells"]
    fig17 = cells["Fig 17: inflow slower than outflow"]
    assert not fig17["default"]["holds"] and fig17["default"]["value"] == "in 488, out 389 mL/s"
    # the impulse ratio over whole cycles (issue 26 item 6): 0.763 per cycle; the old window, the
    # second half cut mid-cycle, gave 0.62 here (4 s) and 0.95 in the report (8 s)
    impulse = cells["Fig 17: expulsion impulse larger than ingestion"]
    assert impulse["default"] == {"holds": True, "value": "ingestion / expulsion 0.76"}
    assert impulse["free refill"] == {"holds": True, "value": "ingestion / expulsion 0.77"}
    assert cells["prototype3: 7.65 rad/s gives 1.13 pps"]["default"] == {"holds": True, "value": "1.130 pps"}
    low = cells["prototype3: negative mean speed at low frequency"]
    assert not low["default"]["holds"] and low["free refill"]["holds"]
    assert low["free refill"]["value"].startswith("-")
    for row in table["rows"]:
        for col in cols:
            assert isinstance(cells[row][col]["holds"], bool)
    # Fig 6's ordering rows: the model's mean speeds at the validation frequencies, here against
    # the reference integrator's 5 s runs (default) and the steady reading (steady column).
    from softjet_env.paper.mean_speed import run_steady
    from softjet_env.physics.reference import simulate_reference

    for name, (fa, fb), faster in (("prototype1", (0.5, 2.0), "lower"), ("prototype2", (0.73, 1.77), "lower"),
                                    ("prototype3", (0.88, 1.13), "higher")):
        row = cells[f"{name}: faster at the {faster} of {fa:g} / {fb:g} pps (Fig 6)"]
        p = load_prototype(name)
        ref = [simulate_reference(p, float(p.omega_for_pulse_rate(f)), 5.0, 1e-3).mean_speed for f in (fa, fb)]
        va, vb = (float(x) for x in row["default"]["value"].removesuffix(" cm/s").split(" / "))
        assert va == pytest.approx(ref[0] * 100, abs=0.006) and vb == pytest.approx(ref[1] * 100, abs=0.006)
        assert row["default"]["holds"] == ((ref[0] > ref[1]) == (faster == "lower"))
        st = run_steady(p, p.omega_for_pulse_rate(np.array([fa, fb]))).mean_speed
        assert row["steady"]["value"] == f"{st[0] * 100:.2f} / {st[1] * 100:.2f} cm/s"
        assert row["steady"]["holds"] == ((st[0] > st[1]) == (faster == "lower"))
    # Under the default readings the model swims faster at the higher frequency for every
    # prototype: P3's ordering holds, P1's and P2's inverse correlation fails.
    assert [cells[r]["default"]["holds"] for r in table["rows"] if "(Fig 6)" in r] == [False, False, True]
    rig = cells["Fig 13: more cables squeeze more area, less than proportionally"]
    assert all(rig[c]["holds"] for c in cols) and "x1.65 (cables x2.5)" in rig["default"]["value"]
    md = "\n".join(render_claims_table(table))
    assert "| Fig 13: more cables squeeze more area, less than proportionally | holds (" in md
    assert "| Fig 17: inflow slower than outflow | **fails** (in 488, out 389 mL/s) |" in md
    # The overlay figure and its data: the free refill's P3 curve is the one with the negative minimum.
    png = fig_readings(tmp_path, table)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    data = json.loads(png.with_suffix(".json").read_text())
    p3 = data["prototype3"]
    assert min(p3["free refill"]["mean_speed_m_per_s"]) < 0.0 < min(p3["default"]["mean_speed_m_per_s"])
    assert sorted(q.name for q in tmp_path.iterdir()) == ["fig21_readings.json", "fig21_readings.png"]


def _even_area(radius, cables, eps):
    """Area of ``cables`` evenly spaced cables pulled by ``eps`` toward the centre, in closed form:
    the regular polygon at radius R - eps plus the lobes' segments (eqs 2-3, root by brentq)."""
    from scipy.optimize import brentq

    a = 2 * math.pi * radius / cables
    m = 2 * (radius - eps) * math.sin(math.pi / cables)
    x = brentq(lambda x: math.sin(x) / x - m / a, 1e-12, math.pi - 1e-12, xtol=1e-15)
    r = a / (2 * x)
    segment = r * a / 2 - r * math.cos(x) * m / 2
    return 0.5 * cables * (radius - eps) ** 2 * math.sin(2 * math.pi / cables) + cables * segment


def test_fig13_rig_claim_squeezed_areas_are_the_closed_form():
    from softjet_env.paper.reproduce import rig_area_claim

    holds, text, squeezed = rig_area_claim(0.010)
    want = {k: math.pi * 0.025 ** 2 - _even_area(0.025, k, 0.010) for k in (4, 5, 8, 10)}
    for k, v in want.items():
        assert squeezed[str(k)] == pytest.approx(v, rel=1e-9)
    # 552, 653, 839, 912 mm^2: more cables squeeze more, 10 cables 1.65 x what 4 do, not 2.5 x
    assert holds and want[10] / want[4] == pytest.approx(1.652, abs=1e-3)
    assert text.startswith("4: 552, 5: 653, 8: 839, 10: 912 mm^2 at 10 mm")


def test_ratchet_first_local_maxima_are_the_audits_1_03_0_80_1_10_pps():
    """The audit's ratchet maxima are the synchronization peaks (the first local maximum of the
    25 s profile), not the profile's largest value, which lies at the grid's end (3.125 pps)."""
    from softjet_env.paper.performance_profile import first_local_maximum, profile_many
    from softjet_env.paper.protocol import paper_frequencies

    f = paper_frequencies()
    grid = f[(f >= 0.575) & (f <= 1.475)]
    names = ("prototype1", "prototype2", "prototype3")
    protos = [load_prototype(n).replace(model={"reengagement": "ratchet"}) for n in names]
    profs = profile_many(protos, grid, 25.0, progress=False)
    got = [prof.first_local_maximum()[0] for prof in profs]
    assert got == pytest.approx([1.025, 0.8, 1.1], abs=1e-9)
    for p, prof, fl in zip(protos, profs, got, strict=True):
        # The last grid point before the drop: the free half-turn pi / omega shorter than t_refill
        # from omega_sync = pi / t_refill on, at the nominal frequency 2 f_sync / (1 + 1 / C_tau)
        # (0.93 f_sync), where the crank starts skipping a revolution.
        f_drop = p.omega_sync / (math.pi * (1.0 + 1.0 / p.c_tau))
        assert fl <= f_drop < fl + 2 * 0.075 + 1e-9
        i = int(np.searchsorted(grid, fl))
        assert prof.mean_speed[i + 1: i + 3].min() < 0.9 * prof.mean_speed[i]  # the drop past synchronization
    assert first_local_maximum([1, 2, 3], [0.0, 1.0, 2.0]) is None
    assert first_local_maximum([1, 2, 3, 4], [0.0, 2.0, 1.0, 3.0]) == (2.0, 2.0)


def test_speed_drop_stall_holds_on_the_vectorized_path_too(p3):
    # The spin-up of the stall test above, for two vehicles at once (the vectorized walk has its
    # own motor integral): the loaded crank stands still until omega_m = d, then turns at
    # omega_m - d, which stays below 1 rad/s for the first ~0.1 s after the stall ends.
    w, T, d = np.array([6.0, 4.0]), 0.3, 1.5
    act = Actuator(p3, 2, motor_time_constant=T, loaded_speed="drop", speed_drop=d)
    act.reset(motor_speed=np.zeros(2))
    res = _run(act, w, 0.4, chunk=20)
    t = (np.arange(400) + 0.5) * 1e-3
    speed = np.concatenate([r.crank_speed for r in res])
    omega_m = w[None, :] * (1.0 - np.exp(-t[:, None] / T))
    np.testing.assert_allclose(speed, np.maximum(omega_m - d, 0.0), rtol=0, atol=1e-12)
    assert ((speed > 0.0) & (speed < 1.0)).sum(axis=0).min() > 20  # the slow part is exercised
