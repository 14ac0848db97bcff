"""The compiled shell model (physics/actuator_kernel.py) equals the numpy path of Actuator.advance.

Both paths run in this process (``softjet_env.compiled.set_enabled``) from the same state with the
same commands, interval after interval; every IntervalResult field and every committed state
attribute must agree in shape and dtype, and in value bit for bit where the two paths do the same
operations (one vehicle; ideal motors), else to 1e-12 relative (the numpy N-vehicle walk calls
numpy's exp and log, the kernel the C library's, which differ in the last bit).
"""

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("numba")

import softjet_env  # noqa: E402
from softjet_env import compiled  # noqa: E402
from softjet_env.envs.vector_env import batched_core  # noqa: E402
from softjet_env.errors import ParameterError  # noqa: E402
from softjet_env.limits import MAX_CRANK_SPEED  # noqa: E402
from softjet_env.physics import actuator_kernel  # noqa: E402
from softjet_env.physics.actuator import LOADED, RELEASE, SLACK, Actuator  # noqa: E402

FIELDS = [f.name for f in dataclasses.fields(actuator_kernel.IntervalResult) if f.name != "dt"]
STATE = Actuator._STATE
PROTOTYPES = ["prototype1", "prototype2", "prototype3"]
READINGS = [dict(reengagement=r, refill=f, loaded_speed=s)
            for r in ("profile", "ratchet") for f in ("held", "free") for s in ("ratio", "drop")]


@pytest.fixture(autouse=True)
def _restore_switch():
    previous = compiled.enabled()
    yield
    compiled.set_enabled(previous)


def _advance(act, on, w, dt, n_steps):
    compiled.set_enabled(on)
    return act.advance(w, dt, n_steps)


def _assert_same(ref, got, exact, what):
    assert type(got) is type(ref), what
    if ref is None:
        return
    ref, got = np.asarray(ref), np.asarray(got)
    assert got.shape == ref.shape and got.dtype == ref.dtype, (what, got.shape, ref.shape, got.dtype, ref.dtype)
    if exact or ref.dtype != float:
        np.testing.assert_array_equal(got, ref, err_msg=what)
    else:
        scale = float(np.max(np.abs(ref))) if ref.size else 0.0
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12 * scale, err_msg=what)


def _compare(ref_act, act, ref_res, res, exact, label):
    assert res.dt == ref_res.dt
    for f in FIELDS:
        _assert_same(getattr(ref_res, f), getattr(res, f), exact, f"{label}: result {f}")
    for k in STATE:
        _assert_same(getattr(ref_act, k), getattr(act, k), exact, f"{label}: state {k}")


def _pair(prototype, n, seed, **kw):
    """Two actuators in the same random state: warmed up with random commands on the numpy path
    (so that every mode, release anchors and idle times occur), per-vehicle coefficients."""
    rng = np.random.default_rng(seed)
    p = softjet_env.load_prototype(prototype)
    cs_max = p.geometric_limit / (2.0 * p.crank_length)
    coef = dict(c_s=rng.uniform(0.3, 0.95, n) * cs_max, v_e=rng.uniform(0.5, 2.0, n) * p.v_e,
                c_tau=rng.uniform(0.5, 1.0, n))
    acts = []
    for _ in range(2):
        a = Actuator(p, n, **kw)
        a.set_coefficients(**coef)
        acts.append(a)
    alpha, w0 = rng.uniform(0.0, np.pi, n), rng.uniform(0.0, 20.0, n)
    warm = [rng.uniform(0.0, 20.0, n) for _ in range(int(rng.integers(1, 6)))]
    compiled.set_enabled(False)
    for a in acts:
        a.reset(alpha=alpha, motor_speed=w0)
        for w in warm:
            a.advance(w if n > 1 else float(w[0]), 1e-3, 37)
    return acts


def _run(ref, act, commands, exact, label, dt=1e-3, n_steps=50):
    """Advance both paths through ``commands``, comparing after each interval; returns the pulses
    counted in them, how many (interval, vehicle) pairs changed mode inside an interval and the
    modes met at the intervals' ends."""
    changed, p_start, modes = 0, int(ref.pulses.sum()), set()
    for k, w in enumerate(commands):
        m0 = ref.mode.copy()
        r_ref = _advance(ref, False, w, dt, n_steps)
        r = _advance(act, True, w, dt, n_steps)
        _compare(ref, act, r_ref, r, exact, f"{label}, interval {k}")
        changed += int(np.count_nonzero(ref.mode != m0))
        modes |= {int(m) for m in ref.mode}
    return int(ref.pulses.sum()) - p_start, changed, modes


def _commands(rng, n, count):
    ws = rng.uniform(0.0, 40.0, size=(count, n))
    return [w if n > 1 else float(w[0]) for w in ws]


@pytest.mark.parametrize("prototype", PROTOTYPES)
@pytest.mark.parametrize("readings", READINGS, ids=lambda r: "-".join(r.values()))
@pytest.mark.parametrize("n", [1, 64])
def test_kernel_equals_numpy_path(prototype, readings, n):
    """Random states, coefficients and commands, eight intervals in a row, time constants mixed
    (zero and not) across the vehicles: equal to the numpy path, with crank events inside."""
    seed = 1000 * n + 10 * READINGS.index(readings) + PROTOTYPES.index(prototype)
    rng = np.random.default_rng(seed)
    t_m = np.where(rng.random(n) < 0.3, 0.0, rng.uniform(0.005, 0.1, n))
    ref, act = _pair(prototype, n, seed, motor_time_constant=t_m, **readings)
    # bit for bit where both call the same functions: N = 1 (math on floats in both)
    exact = n == 1
    count = 8 if n > 1 else 24
    pulses, changed, modes = _run(ref, act, _commands(rng, n, count), exact, f"{prototype} {readings} N={n}")
    assert changed >= (3 if n == 1 else 50) and pulses > 0  # crank events fell inside the intervals
    if n > 1:  # every mode was met at an interval's end
        assert modes == {SLACK, LOADED, RELEASE}


@pytest.mark.parametrize("readings", READINGS, ids=lambda r: "-".join(r.values()))
@pytest.mark.parametrize("n", [1, 64])
def test_ideal_motors_bit_for_bit(readings, n):
    """With motor_time_constant 0 the motor has no exponential: the kernel and the numpy path do
    the same operations in the same order, so every number is the same."""
    rng = np.random.default_rng(7 + n)
    ref, act = _pair("prototype3", n, 7 + n, motor_time_constant=0.0, **readings)
    _, changed, _ = _run(ref, act, _commands(rng, n, 24 if n == 1 else 6), True, f"ideal {readings} N={n}")
    assert changed >= (3 if n == 1 else 50)


@pytest.mark.parametrize("n", [1, 64])
@pytest.mark.parametrize("t_m", [0.0, 0.05])
def test_edge_commands_and_intervals(n, t_m):
    """Command 0 (the motor spins down, nothing moves once it stops), MAX_CRANK_SPEED (several
    revolutions, up to eight events an interval), a one-step interval and a long one, a scalar
    command for all vehicles, other step sizes."""
    rng = np.random.default_rng(3)
    for readings in (READINGS[0], READINGS[-1]):
        ref, act = _pair("prototype3", n, 5, motor_time_constant=t_m, **readings)
        exact = n == 1 or t_m == 0.0
        cases = [(0.0, 1e-3, 50), (0.0, 1e-3, 50), (MAX_CRANK_SPEED, 1e-3, 50),
                 (MAX_CRANK_SPEED, 1e-3, 1), (7.65, 1e-3, 1), (np.full(n, MAX_CRANK_SPEED), 2e-4, 500),
                 (rng.uniform(0, MAX_CRANK_SPEED, n) if n > 1 else 123.0, 5e-3, 10), (0.0, 1e-3, 1)]
        before = ref.pulses.sum()
        for k, (w, dt, steps) in enumerate(cases):
            r_ref = _advance(ref, False, w, dt, steps)
            r = _advance(act, True, w, dt, steps)
            _compare(ref, act, r_ref, r, exact, f"edge {readings} N={n} T={t_m} case {k}")
            assert r.thrust.shape == (steps, n)
        # MAX_CRANK_SPEED made pulses (the ratchet waits for the refill between them)
        assert ref.pulses.sum() - before >= (2 * n if readings["reengagement"] == "profile" else 1)
    # At rest (alpha = 0, the cable just taut) with command 0 and an ideal motor: the cable
    # tightens at once (LOADED, no idle time) and nothing moves.
    a = Actuator(softjet_env.load_prototype("prototype3"), n, motor_time_constant=0.0)
    compiled.set_enabled(True)
    r = a.advance(0.0, 1e-3, 50)
    assert np.all(r.thrust == 0.0) and np.all(r.alpha == 0.0) and np.all(r.eps == 0.0)
    assert np.all(a.mode == LOADED) and np.all(a.idle_time == 0.0) and np.all(a.pulses == 0)


@pytest.mark.parametrize("n", [1, 64])
def test_drop_reading_stalled_crank(n):
    """loaded_speed="drop" from rest: the loaded crank stands still (its angle exactly what it was,
    not 2 pi less a rounding) until the spinning-up motor exceeds the drop d, then turns by
    Psi = int (omega_m - d) dt; a motor commanded below d never gets there."""
    p = softjet_env.load_prototype("prototype3")
    T, d, a0, t_end = 0.3, 1.5, 0.5, 0.4
    acts = [Actuator(p, n, motor_time_constant=T, loaded_speed="drop", speed_drop=d) for _ in range(2)]
    for a in acts:
        a.reset(alpha=a0, motor_speed=0.0)
    w = np.linspace(1.0, 8.0, n) if n > 1 else 6.0
    _run(*acts, [w] * 8, n == 1, f"stall N={n}", n_steps=50)
    w = np.atleast_1d(w)
    t_star = np.where(w > d, -T * np.log(np.maximum(1.0 - d / w, 1e-300)), t_end)

    def phi_u(t):
        return w * t - w * T * (1.0 - np.exp(-t / T)) - d * t

    moving = t_star < t_end
    psi = np.where(moving, phi_u(t_end) - phi_u(np.minimum(t_star, t_end)), 0.0)
    assert np.all(a0 + psi < np.pi)  # still loaded: the closed form holds to the end
    np.testing.assert_allclose(acts[1].alpha, a0 + psi, rtol=0, atol=1e-9)
    assert np.all(acts[1].alpha[~moving] == a0) and np.all(acts[1].pulses == 0)
    # w (1 - e^(-t_end / T)) > d: w = 6; of the 64, those from w = 2.04 on (54)
    assert moving.sum() == (1 if n == 1 else 54)


def test_the_end_state_is_fresh_arrays_and_stays_writable():
    """Callers may keep old state arrays and results: the next interval leaves them alone; the
    committed state can be written in place (reset of one vehicle), and both paths agree after."""
    ref, act = _pair("prototype3", 8, 11)
    _advance(ref, False, 9.0, 1e-3, 50)
    r0 = _advance(act, True, 9.0, 1e-3, 50)
    kept = {k: getattr(act, k) for k in STATE}
    copies = {k: v.copy() for k, v in kept.items()}
    thrust = r0.thrust.copy()
    _advance(ref, False, 15.0, 1e-3, 50)
    _advance(act, True, 15.0, 1e-3, 50)
    for k in STATE:
        if k != "loaded_ratio":  # (only the motor reading sets it)
            assert getattr(act, k) is not kept[k]
        np.testing.assert_array_equal(kept[k], copies[k])
    np.testing.assert_array_equal(r0.thrust, thrust)
    for a in (ref, act):
        a.reset(index=[2, 5], alpha=1.0, motor_speed=3.0)
        a.set_coefficients(c_tau=0.7, index=[1])
        assert all(getattr(a, k).flags.writeable for k in STATE)
    _run(ref, act, [np.linspace(1.0, 20.0, 8)] * 3, False, "after reset")


def test_dispatch_follows_the_switch_and_the_readings(monkeypatch):
    """The kernel runs when compiled.enabled() and the readings are covered; the numpy path runs
    when switched off and for loaded_speed="motor"."""
    calls = []
    real = actuator_kernel.advance

    def counting(*args, **kwargs):
        res = real(*args, **kwargs)
        if res is not None:  # the kernel computed the interval (None: not covered, numpy runs)
            calls.append(args[0].n)
        return res

    monkeypatch.setattr(actuator_kernel, "advance", counting)
    p = softjet_env.load_prototype("prototype3")
    for n in (1, 3):
        a = Actuator(p, n)
        compiled.set_enabled(True)
        a.advance(5.0, 1e-3, 10)
        compiled.set_enabled(False)
        a.advance(5.0, 1e-3, 10)
        compiled.set_enabled(True)
        assert not actuator_kernel.covers(Actuator(p, n, loaded_speed="motor"))
        Actuator(p, n, loaded_speed="motor").advance(5.0, 1e-3, 10)
        a.use_kernel = False  # this actuator only
        a.advance(5.0, 1e-3, 10)
        Actuator(p, n).advance(5.0, 1e-3, 10)
    assert calls == [1, 1, 3, 3]


def test_bad_input_is_refused_before_the_kernel():
    compiled.set_enabled(True)
    a = Actuator(softjet_env.load_prototype("prototype3"), 4)
    with pytest.raises(ParameterError, match="omega_command"):
        a.advance(np.array([1.0, -1.0, 2.0, 3.0]), 1e-3, 50)
    with pytest.raises(ParameterError, match="dt"):
        a.advance(1.0, 0.0, 50)
    with pytest.raises(ParameterError, match="omega_command"):
        Actuator(softjet_env.load_prototype("prototype3"), 1).advance(MAX_CRANK_SPEED * 1.01, 1e-3, 5)


def test_interp_is_numpys():
    """The kernel's table lookup is np.interp bit for bit, on and off the grid's nodes and edges."""
    a = Actuator(softjet_env.load_prototype("prototype2"), 1)
    tables, _, flags = actuator_kernel._constants(a)
    grid, values = tables[0], tables[1]
    pc = actuator_kernel._constants(a)[1]
    x = np.concatenate([np.random.default_rng(0).uniform(-0.1, 1.1, 5000) * grid[-1], grid[::97],
                        [grid[-1], grid[0], -0.0, grid[1] * 0.5, np.nextafter(grid[-1], 0.0)]])
    got = np.array([actuator_kernel._lookup(actuator_kernel._cell(v, grid, pc[5]), v, grid, values,
                                            tables[2]) for v in x])
    np.testing.assert_array_equal(got, np.interp(x, grid, values))
    assert flags & actuator_kernel.SLOPES_OK


def test_single_env_same_with_and_without_kernels():
    """SoftJet-v0 over 200 random steps: the same observations, rewards and infos either way."""
    runs = []
    for on in (False, True):
        compiled.set_enabled(on)
        env = gym.make("SoftJet-v0", prototype="prototype3", reset_noise_scale=0.5)
        obs, _ = env.reset(seed=4)
        acts = np.random.default_rng(4).uniform(-1.0, 1.0, size=(200, 1)).astype(np.float32)
        out = [obs]
        rewards = []
        for a in acts:
            obs, r, term, trunc, _ = env.step(a)
            out.append(obs)
            rewards.append(r)
            if term or trunc:
                out.append(env.reset()[0])
        runs.append((np.array(out), np.array(rewards), env.unwrapped.core.physics.actuator.get_state()))
        env.close()
    np.testing.assert_array_equal(runs[1][0], runs[0][0])
    np.testing.assert_array_equal(runs[1][1], runs[0][1])
    for k, v in runs[0][2].items():
        np.testing.assert_array_equal(runs[1][2][k], v, err_msg=k)
    assert runs[0][2]["pulses"][0] > 0


def test_batched_core_same_with_and_without_kernels():
    """The batched EnvCore (8 vehicles, domain-randomized coefficients and motors) over 200 random
    steps: observations and rewards equal to 1e-12 relative either way."""
    dr = {"c_s": (0.55, 0.65), "v_e": (0.08, 0.12), "c_tau": (0.8, 0.9),
          "motor_time_constant": (0.02, 0.08)}
    acts = np.random.default_rng(6).uniform(-1.2, 1.2, size=(200, 8, 1)).astype(np.float32)
    runs = []
    for on in (False, True):
        compiled.set_enabled(on)
        core = batched_core(8, domain_randomization=dr, reset_noise_scale=0.5)
        core.seed(6)
        core.reset()
        obs, rewards = [core.observations()], []
        for a in acts:
            o, r, _, _ = core.step(a)
            obs.append(o)
            rewards.append(r)
        runs.append((np.array(obs, dtype=float), np.array(rewards), core.physics.actuator.pulses.copy()))
    np.testing.assert_allclose(runs[1][0], runs[0][0], rtol=1e-12, atol=1e-12 * np.abs(runs[0][0]).max())
    np.testing.assert_allclose(runs[1][1], runs[0][1], rtol=1e-12, atol=1e-12 * np.abs(runs[0][1]).max())
    np.testing.assert_array_equal(runs[1][2], runs[0][2])
    assert runs[0][2].min() > 0


def test_bench_actuator_reports_ratios_and_writes_only_when_asked(tmp_path, monkeypatch, capsys):
    import importlib.util
    from pathlib import Path

    monkeypatch.chdir(tmp_path)
    path = Path(__file__).resolve().parent.parent / "eval" / "bench_actuator.py"
    spec = importlib.util.spec_from_file_location("bench_actuator", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    r = mod.main(["--sizes", "1,4", "--intervals", "5", "--repeats", "1"])
    assert list(tmp_path.iterdir()) == []
    assert [c["n"] for c in r["cases"]] == [1, 4]
    for c in r["cases"]:
        assert c["numpy_us_per_interval"] > 0 and c["kernel_us_per_interval"] > 0
        assert c["ratio_numpy_to_kernel"] == pytest.approx(c["numpy_us_per_interval"] / c["kernel_us_per_interval"])
    assert "numpy/kernel" in capsys.readouterr().out
    r = mod.main(["--sizes", "2", "--intervals", "3", "--repeats", "1", "--json", "b.json", "--env",
                  "--env-control-steps", "3", "--env-rounds", "1"])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.json"]
    assert list(r["env_step"]) == list(mod.ENV_CONFIGS)
    for (row,) in r["env_step"].values():
        assert row["ratio"] == pytest.approx(row["softjet_cpu_us"] / row["bare_cpu_us"])
