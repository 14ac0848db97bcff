"""Energy in SoftJet-v0's info and the efficient_cruise task (docs/ENERGY.md sections 5 and 7)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import softjet_env  # noqa: F401  (registers the environments)
from softjet_env import ParameterError, load_prototype, simulate_reference
from softjet_env.envs.config import EnvConfig
from softjet_env.envs.core import EnvCore, interval_energy
from softjet_env.envs.tasks import make_task
from softjet_env.physics import energy as en

ENERGY_KEYS = ("jet_power", "useful_power", "drag_power", "jet_energy", "cost_of_transport")


def _action(omega, hi=2.0 * np.pi * 3.2):
    return np.array([2.0 * omega / hi - 1.0], dtype=np.float32)


@pytest.fixture(params=[False, True], ids=["numpy", "compiled"])
def kernels(request):
    """Each test twice: on the numpy path and on the compiled kernels (numba; skipped without it)."""
    from softjet_env import compiled

    if request.param and not compiled.available():
        pytest.skip("numba is not installed")
    previous = compiled.set_enabled(request.param)
    yield request.param
    compiled.set_enabled(previous)


def test_interval_energy_equals_the_accounting_functions(kernels):
    # the env's sums against physics/energy.py's step_powers on the same per-step arrays
    p = load_prototype("prototype1")
    cfg = EnvConfig(prototype=p, domain_randomization=True)
    core = EnvCore(cfg, num_envs=3, batched=True)
    core.seed(5)
    core.reset()
    sim = core.simulator
    for _ in range(4):
        u_before = sim.u.copy()
        res = sim.step(np.array([5.0, 11.0, 17.0]), core.frame_skip)
        jet, useful, drag = interval_energy(res, u_before, core.energy_constants)
        ref = en.step_powers(res.thrust, res.flow, res.water_volume, res.hull_speed, core.energy_constants,
                             u0=u_before)
        np.testing.assert_allclose(jet, ref["jet"], rtol=1e-13, atol=0)
        np.testing.assert_allclose(useful, ref["useful"].mean(axis=0), rtol=1e-11, atol=1e-18)
        np.testing.assert_allclose(drag, ref["drag"].mean(axis=0), rtol=1e-11, atol=1e-18)
    # each vehicle's own drawn C_d sets its drag constant
    k = 0.5 * 1000.0 * core.coefficients["c_d"] * p.a_ref
    np.testing.assert_allclose(core.energy_constants.drag_constant, k, rtol=1e-14)
    assert np.ptp(k) > 0.0


@pytest.mark.parametrize("n", [1, 3])
def test_compiled_interval_energy_equals_the_numpy_sums(n):
    from softjet_env import compiled

    pytest.importorskip("numba")
    cfg = EnvConfig(prototype=load_prototype("prototype2"), domain_randomization=True)
    core = EnvCore(cfg, num_envs=n, batched=n > 1)
    core.seed(7)
    core.reset()
    sim = core.simulator
    rng = np.random.default_rng(3)
    for _ in range(6):  # events included: random commands up to full speed
        u_before = sim.u.copy()
        res = sim.step(rng.uniform(0.0, 20.0, n) if n > 1 else float(rng.uniform(0.0, 20.0)), core.frame_skip)
        out = {}
        for on in (False, True):
            previous = compiled.set_enabled(on)
            try:
                out[on] = interval_energy(res, u_before, core.energy_constants)
            finally:
                compiled.set_enabled(previous)
        for a, b in zip(out[False], out[True], strict=True):
            assert a.shape == b.shape
            np.testing.assert_allclose(b, a, rtol=1e-13, atol=1e-300)
        assert np.all(out[True][0] >= 0.0) and np.any(out[True][0] > 0.0)


def test_info_energy_against_the_reference_run():
    # 25 s at 7.65 rad/s: the flows are the actuator's (no hull in them), so the env's jet energy is
    # simulate_reference's; tau U and k |U|^3 follow MuJoCo's hull, within its distance of the RK4.
    p = load_prototype("prototype3")
    env = gym.make("SoftJet-v0", prototype=p)
    env.reset(seed=0)
    a = _action(7.65)
    useful = drag = 0.0
    while True:
        _, _, term, trunc, info = env.step(a)
        assert not term
        useful += info["useful_power"] * 0.05
        drag += info["drag_power"] * 0.05
        if trunc:
            break
    r = simulate_reference(p, 0.5 * (float(a[0]) + 1.0) * 2.0 * np.pi * 3.2, 25.0)
    assert info["jet_energy"] == pytest.approx(r.jet_energy, rel=1e-9)
    assert info["jet_power"] == pytest.approx(np.mean(r.jet_power[-50:]), rel=1e-9)
    b = r.energy_balance()
    assert useful == pytest.approx(b.jet_work, rel=5e-3)
    assert drag == pytest.approx(b.drag_energy, rel=5e-3)
    assert info["cost_of_transport"] == pytest.approx(info["jet_energy"] / (p.mass * info["x_position"]), rel=1e-12)
    assert info["cost_of_transport"] == pytest.approx(r.cost_of_transport(), rel=5e-3)


def test_info_energy_at_reset_and_before_moving():
    env = gym.make("SoftJet-v0")
    _, info = env.reset(seed=0)
    assert all(info[k] == 0.0 for k in ENERGY_KEYS[:4]) and info["cost_of_transport"] == np.inf
    _, _, _, _, info = env.step(_action(0.0))  # crank at rest: no flow, no power
    assert info["jet_power"] == info["jet_energy"] == info["useful_power"] == 0.0


def test_single_and_batched_give_equal_energy():
    kw = dict(task="efficient_cruise", domain_randomization=True, reset_noise_scale=0.5, episode_seconds=2.0)
    single = gym.make("SoftJet-v0", **kw)
    vec = gym.make_vec("SoftJet-v0", num_envs=2, vectorization_mode="vector_entry_point", **kw)
    single.reset(seed=3)
    vec.reset(seed=3)  # vehicle 0 seeded 3, as the single env
    acts = np.random.default_rng(1).uniform(-1, 1, size=(30, 1)).astype(np.float32)
    for a in acts:
        _, r1, _, _, i1 = single.step(a)
        _, r2, _, _, i2 = vec.step(np.repeat(a[None], 2, axis=0))
        assert r1 == pytest.approx(r2[0], rel=1e-12, abs=1e-15)
        for k in ENERGY_KEYS + ("reward_efficiency",):
            assert i1[k] == pytest.approx(i2[k][0], rel=1e-12, abs=1e-18), k


def test_scalar_path_equals_the_array_path_for_efficient_cruise():
    cfg = EnvConfig(task="efficient_cruise", energy_reward="distance_per_joule", domain_randomization=True,
                    reset_noise_scale=0.7, episode_seconds=2.0)
    one, arr = EnvCore(cfg), EnvCore(cfg)
    for core in (one, arr):
        core.seed(11)
        core.reset()
    for a in np.random.default_rng(4).uniform(-1.2, 1.2, size=(40, 1)).astype(np.float32):
        _, r1, _, _ = one.step_one(a)
        _, r2, _, _ = arr.step(a)
        assert isinstance(r1, float) and r1 == pytest.approx(r2[0], rel=1e-14, abs=1e-15)
        info1, info2 = one.info_one(), arr.step_infos()
        for k in ENERGY_KEYS + ("reward_efficiency",):
            assert info1[k] == pytest.approx(info2[k][0], rel=1e-14, abs=1e-18), k


@pytest.mark.parametrize("mode", ["speed_minus_power", "distance_per_joule"])
def test_efficient_cruise_reward_on_the_env(mode):
    # The reward against its formula from the info alone: MuJoCo's Euler step moves x by h U_j
    # (the step-end speed), so the trapezoid distance of the interval is dx + h (U_0 - U_n) / 2.
    price, floor, h, T = 2.0, 5e-5, 1e-3, 0.05
    env = gym.make("SoftJet-v0", task="efficient_cruise", energy_reward=mode, energy_price=price,
                   energy_floor=floor, command_change_cost=0.0)
    _, info = env.reset(seed=0)
    rng = np.random.default_rng(0)
    checked = 0
    for _ in range(60):
        x0, u0 = info["x_position"], info["x_velocity"]
        _, r, _, _, info = env.step(rng.uniform(-1, 1, size=1).astype(np.float32))
        d = info["x_position"] - x0 + 0.5 * h * (u0 - info["x_velocity"])
        e = info["jet_power"] * T
        expected = (d / T - price * e / T) / 0.1 if mode == "speed_minus_power" else d / (e + floor)
        assert r == pytest.approx(expected, rel=1e-9, abs=1e-12)
        checked += info["jet_power"] > 0
    assert checked > 20


def test_efficient_cruise_batched_reward_per_vehicle():
    price = 3.0
    vec = gym.make_vec("SoftJet-v0", num_envs=3, vectorization_mode="vector_entry_point",
                       task="efficient_cruise", energy_price=price, command_change_cost=0.0)
    _, info = vec.reset(seed=0)
    for _ in range(30):
        x0, u0 = info["x_position"].copy(), info["x_velocity"].copy()
        _, r, _, _, info = vec.step(np.array([[-0.5], [0.2], [0.9]], np.float32))
        d = info["x_position"] - x0 + 0.5e-3 * (u0 - info["x_velocity"])
        np.testing.assert_allclose(r, (d / 0.05 - price * info["jet_power"]) / 0.1, rtol=1e-9, atol=1e-12)
    # the faster cranks pay more energy
    assert info["jet_energy"][0] < info["jet_energy"][1] < info["jet_energy"][2]


def test_efficient_cruise_metrics_of_a_known_rollout():
    task = make_task(EnvConfig(task="efficient_cruise", prototype="prototype2"))
    t = 0.05 * np.arange(1, 101)
    x = np.stack([0.04 * t, 0.02 * t], axis=1)
    energy = np.stack([0.01 * t, 0.004 * t], axis=1)  # 10 mW and 4 mW
    m = task.metrics({"t": t, "x": x, "step_speed": np.gradient(x, axis=0), "jet_energy": energy})
    np.testing.assert_allclose(m["distance_m"], [0.2, 0.1], rtol=1e-12)
    np.testing.assert_allclose(m["mean_jet_power_W"], [0.01, 0.004], rtol=1e-12)
    np.testing.assert_allclose(m["cost_of_transport_J_per_kg_m"], [0.05 / (0.55 * 0.2), 0.02 / (0.55 * 0.1)], rtol=1e-12)
    with pytest.raises(KeyError, match="jet_energy"):
        task.metrics({"t": t, "x": x, "step_speed": x})


def test_efficient_cruise_options_are_checked():
    with pytest.raises(ParameterError, match="^energy_reward: .*'fast'"):
        EnvConfig(task="efficient_cruise", energy_reward="fast")
    with pytest.raises(ParameterError, match=r"^energy_price: .*-1\.0"):
        gym.make("SoftJet-v0", task="efficient_cruise", energy_price=-1.0)
    with pytest.raises(ParameterError, match="^energy_floor: .*0"):
        EnvConfig(energy_floor=0.0)
    with pytest.raises(ParameterError, match="did you mean 'energy_price'"):
        EnvConfig.from_kwargs(energy_prize=1.0)


# -- softjet profile --energy ---------------------------------------------------------------------
def test_energy_profile_against_the_reference_runs():
    # the batched profile's accumulated jet energy, cost and efficiency against simulate_reference
    # (same actuator, RK4 hull instead of MuJoCo's): within 1e-3 over 10 s
    from softjet_env.paper.performance_profile import profile

    p = load_prototype("prototype2")
    freqs = [0.6, 1.4]
    prof = profile(p, freqs, 10.0, energy=True, progress=False)
    for i, f in enumerate(freqs):
        r = simulate_reference(p, float(p.omega_for_pulse_rate(f)), 10.0)
        assert prof.jet_energy[i] == pytest.approx(r.jet_energy, rel=1e-9)
        assert prof.cost_of_transport[i] == pytest.approx(r.cost_of_transport(), rel=1e-3)
        assert prof.propulsive_efficiency[i] == pytest.approx(r.propulsive_efficiency, rel=1e-3)
    assert prof.dimensionless_cost == pytest.approx(prof.cost_of_transport / 9.80665, rel=1e-12)
    assert not profile(p, freqs, 1.0, progress=False).has_energy


def test_profile_cli_energy_json_and_plot(tmp_path, capsys):
    import json

    from softjet_env.cli import main

    png = tmp_path / "p3.png"
    assert main(["profile", "prototype3", "--freqs", "0.5,1.13", "--seconds", "3", "--energy", "--json",
                 "--no-progress", "--plot", str(png)]) == 0
    d = json.loads(capsys.readouterr().out)["energy"]
    cot = d["cost_of_transport_J_per_kg_m"]
    assert len(cot) == 2 and all(c > 0 for c in cot)
    assert cot[0] == pytest.approx(d["jet_energy_J"][0] / (d["mass_kg"] * _distance(png, 0)), rel=1e-9)
    assert 0.0 < min(d["propulsive_efficiency"]) and max(d["propulsive_efficiency"]) < 1.0
    assert png.stat().st_size > 1000 and json.loads(png.with_suffix(".json").read_text())["energy"]["mass_kg"] == 0.336
    # --energy --plot also draws where the energy goes (docs/ENERGY.md section 8), its JSON beside
    flow = json.loads((tmp_path / "p3_energy_flow.json").read_text())["prototypes"]["prototype3"]
    assert (tmp_path / "p3_energy_flow.png").stat().st_size > 1000 and list(flow) == ["5.96", "7.65", "15"]
    for case in flow.values():
        assert case["relative_residual"] < 1e-3


def _distance(png, i):
    import json

    d = json.loads(png.with_suffix(".json").read_text())
    return d["mean_speed_m_per_s"][i] * d["seconds"]


def test_core_drag_power_follows_each_resets_draw(kernels):
    # the core holds interval_energy's factors from reset to reset: after a reset of one vehicle
    # (a new C_d drawn), the step's drag power is still k |U|^3 of that vehicle's new C_d, as
    # physics/energy.py's step_powers takes it from the drawn constants
    cfg = EnvConfig(prototype=load_prototype("prototype1"), domain_randomization=True)
    core = EnvCore(cfg, num_envs=3, batched=True)
    core.seed(11)
    core.reset()
    sim = core.simulator
    step, seen = sim.step, []
    sim.step = lambda *args: seen.append(step(*args)) or seen[-1]
    actions = np.array([0.2, 0.6, 1.0])
    for _ in range(3):
        core.step(actions)
    c_d = core.coefficients["c_d"].copy()
    core.reset(index=[1])
    assert core.coefficients["c_d"][1] != c_d[1]  # the reset drew another drag coefficient
    u_before = sim.u.copy()
    core.step(actions)
    ref = en.step_powers(seen[-1].thrust, seen[-1].flow, seen[-1].water_volume, seen[-1].hull_speed,
                         en.EnergyConstants.from_prototype(
                             cfg.loaded_prototype, added_mass=core.coefficients["x_am"].copy(),
                             drag_constant=0.5 * 1000.0 * core.coefficients["c_d"] * cfg.loaded_prototype.a_ref),
                         u0=u_before)
    np.testing.assert_allclose(core.drag_power, ref["drag"].mean(axis=0), rtol=1e-11, atol=1e-18)
    np.testing.assert_allclose(core.useful_power, ref["useful"].mean(axis=0), rtol=1e-11, atol=1e-18)
