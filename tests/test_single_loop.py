"""The compiled physics loop of MujocoSimulator.step against its Python loop, bit for bit.

INDEPENDENT: the Python loop (``use_compiled_loop = False``, or ``compiled.set_enabled(False)``)
calls MuJoCo through its Python binding, one ``mujoco.mj_step`` per physics step, as before the
compiled loop existed; the compiled loop calls the C function directly from numba. The reference
simulator switches only its loop off (``use_compiled_loop``), so that every other compiled kernel
(the shell model, the energy accounting) runs alike in both and the comparison is of the loops.
Both must give the same floats (assert_array_equal, no tolerance), the same MuJoCo warning counters
and the same logged warnings. The compiled path must really run (no binding mj_step is called during its intervals), survive any numbers MuJoCo gets
(a subprocess, since an uncaught MuJoCo error would end the process), and fall back to the Python
loop where MuJoCo would raise.
"""

from __future__ import annotations

import copy
import logging
import os
import pickle
import subprocess
import sys
import textwrap

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from subprocess_env import package_pythonpath

pytest.importorskip("numba")

import softjet_env  # noqa: E402
from softjet_env import compiled  # noqa: E402
from softjet_env.sim.single import MujocoSimulator  # noqa: E402

NAMES = ("prototype1", "prototype2", "prototype3")
BAD = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQPOS,
       mujoco.mjtWarning.mjWARN_BADQVEL)


@pytest.fixture(autouse=True)
def _switch_on():
    previous = compiled.set_enabled(True)
    yield
    compiled.set_enabled(previous)


def _pair(p, law="constant"):
    """(fast, ref): two simulators, the second on the Python loop."""
    fast, ref = MujocoSimulator(p, added_mass_law=law), MujocoSimulator(p, added_mass_law=law)
    ref.use_compiled_loop = False
    return fast, ref


def _warnings(sim):
    return np.array([[w.number, w.lastinfo] for w in sim.data.warning])


def _assert_same(a, b):
    np.testing.assert_array_equal(a.data.qpos, b.data.qpos)
    np.testing.assert_array_equal(a.data.qvel, b.data.qvel)
    assert a.data.time == b.data.time
    np.testing.assert_array_equal(_warnings(a), _warnings(b))
    np.testing.assert_array_equal(a.model.dof_M0, b.model.dof_M0)
    np.testing.assert_array_equal(a.model.dof_damping, b.model.dof_damping)
    assert a.model.body_mass[a.hull_body] == b.model.body_mass[b.hull_body]


def _count_binding_steps(monkeypatch):
    calls = []
    real = mujoco.mj_step

    def counted(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(mujoco, "mj_step", counted)
    return calls


@pytest.mark.parametrize("law", ["constant", "shape"])
@pytest.mark.parametrize("name", NAMES)
def test_compiled_loop_equals_the_python_loop(name, law, monkeypatch):
    p = softjet_env.load_prototype(name)
    rng = np.random.default_rng([NAMES.index(name), ("constant", "shape").index(law)])
    coeffs = dict(c_s=0.8 * p.c_s, v_e=1.3 * p.v_e, c_tau=0.9 * p.c_tau, c_d=1.4 * p.c_d,
                  added_mass=1.7 * p.added_mass, motor_time_constant=0.08)
    fast, ref = _pair(p, law)
    for sim in (fast, ref):
        sim.set_coefficients(**coeffs)
        sim.reset(alpha0=1.1, u0=0.02)
    calls = _count_binding_steps(monkeypatch)
    fast.step(1.0, 1)  # binds the loop (its set-up probes one step through the binding)
    ref.step(1.0, 1)
    assert fast.physics_loop == "compiled" and ref.physics_loop == "python"
    moved = 0.0
    for _ in range(20):
        omega, n = float(rng.uniform(0.0, 14.0)), int(rng.integers(1, 121))
        before = len(calls)
        r_fast = fast.step(omega, n)
        assert len(calls) == before  # the compiled loop ran: no binding mj_step
        r_ref = ref.step(omega, n)
        assert len(calls) == before + n  # the Python loop: one binding mj_step per physics step
        assert r_fast.hull_speed.shape == r_ref.hull_speed.shape == (n, 1)
        assert r_fast.hull_speed.dtype == r_ref.hull_speed.dtype == np.float64
        np.testing.assert_array_equal(r_fast.hull_speed, r_ref.hull_speed)
        np.testing.assert_array_equal(r_fast.hull_speed[-1], fast.data.qvel)
        _assert_same(fast, ref)
        moved = max(moved, float(np.ptp(r_ref.hull_speed)))
    assert not fast.is_unstable() and not ref.is_unstable()
    assert moved > 1e-3  # the hull really accelerated within an interval (m/s)
    if law == "shape":  # the damping is restored after the interval in both paths
        assert fast.model.dof_damping[0] == -fast.hull.stokes_damping


def test_copied_and_unpickled_simulators_bind_their_own_loop(monkeypatch):
    p = softjet_env.load_prototype("prototype2")
    a = MujocoSimulator(p, added_mass_law="shape")
    a.reset(alpha0=0.5)
    for w in (6.0, 9.0, 3.0):
        a.step(w, 50)
    b, c = copy.deepcopy(a), pickle.loads(pickle.dumps(a))
    ref = copy.deepcopy(a)
    ref.use_compiled_loop = False
    assert pickle.loads(pickle.dumps(ref)).use_compiled_loop is False  # copies keep the choice
    before = (a.data.qpos.copy(), a.data.qvel.copy(), a.data.time)
    calls = _count_binding_steps(monkeypatch)
    results = {}
    for key, sim in (("b", b), ("c", c)):
        first = sim.step(11.0, 5)  # binds; then steps without the binding
        before_calls = len(calls)
        rest = [sim.step(w, 50).hull_speed for w in (11.0, 2.0, 7.5)]
        assert len(calls) == before_calls
        loop = sim._compiled_loop()
        assert loop.model is sim.model and loop.data is sim.data
        assert sim.model._address != a.model._address and sim.data._address != a.data._address
        results[key] = np.concatenate([first.hull_speed, *rest])
    # stepping the copies wrote into their own data, not the original's
    assert a.data.time == before[2]
    np.testing.assert_array_equal(a.data.qpos, before[0])
    np.testing.assert_array_equal(a.data.qvel, before[1])
    expected = np.concatenate([ref.step(w, n).hull_speed
                               for w, n in ((11.0, 5), (11.0, 50), (2.0, 50), (7.5, 50))])
    for key, sim in (("b", b), ("c", c)):
        np.testing.assert_array_equal(results[key], expected)
        _assert_same(sim, ref)
    # and the original still steps on its own pointers, as the reference does from there
    a.step(4.0, 50)
    again = copy.deepcopy(a)
    again.use_compiled_loop = False
    np.testing.assert_array_equal(a.step(8.0, 30).hull_speed, again.step(8.0, 30).hull_speed)
    assert a.physics_loop == "compiled" and again.physics_loop == "python"


@pytest.mark.parametrize("law", ["constant", "shape"])
@pytest.mark.parametrize("u0", [1e11, 1e8])
def test_a_diverging_state_is_flagged_alike(u0, law, caplog):
    """A speed beyond MuJoCo's bound (1e10 m/s) or one whose drag overflows the acceleration:
    MuJoCo warns from inside the loop; the counters, the logged messages and the state match."""
    p = softjet_env.load_prototype("prototype3")
    logs = {}
    sims = {}
    for on, sim in zip((True, False), _pair(p, law), strict=True):
        sim.reset(u0=u0)
        assert not sim.is_unstable()
        caplog.clear()
        with caplog.at_level(logging.WARNING, logger="softjet_env.mujoco"):
            res = sim.step(5.0, 50)
        logs[on] = [r.getMessage() for r in caplog.records if r.name == "softjet_env.mujoco"]
        sims[on] = (sim, res)
        assert sim.is_unstable()
        assert sum(sim.data.warning[int(w)].number for w in BAD) > 0
    (a, ra), (b, rb) = sims[True], sims[False]
    _assert_same(a, b)
    np.testing.assert_array_equal(ra.hull_speed, rb.hull_speed)
    assert logs[True] == logs[False] and logs[True]
    assert all("unstable" in m for m in logs[True])


def _env_run(on: bool, loop: bool):
    compiled.set_enabled(on)
    env = gym.make("SoftJet-v0", prototype="prototype1")
    sim = env.unwrapped.core.simulator
    sim.use_compiled_loop = loop
    obs, _ = env.reset(seed=7)
    acts = np.random.default_rng(3).uniform(-1, 1, size=(200, 1)).astype(np.float32)
    rows, rewards, ends, infos = [obs], [], [], []
    for a in acts:
        obs, r, term, trunc, info = env.step(a)
        rows.append(obs)
        rewards.append(r)
        ends.append((term, trunc))
        infos.append({k: v for k, v in info.items() if np.isscalar(v) or isinstance(v, np.ndarray)})
        if term or trunc:
            rows.append(env.reset()[0])
    path = sim.physics_loop
    env.close()
    return np.array(rows), np.array(rewards), ends, infos, path


def _assert_runs_equal(one, two, rtol=0.0):
    (o1, r1, e1, i1, _), (o2, r2, e2, i2, _) = one, two
    np.testing.assert_allclose(o1, o2, rtol=rtol, atol=0)
    np.testing.assert_allclose(r1, r2, rtol=rtol, atol=0)
    assert e1 == e2
    assert [sorted(i) for i in i1] == [sorted(i) for i in i2]
    for a, b in zip(i1, i2, strict=True):
        for k in a:
            if np.issubdtype(np.asarray(a[k]).dtype, np.floating):
                np.testing.assert_allclose(a[k], b[k], rtol=rtol, atol=0, err_msg=k)
            else:
                np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    assert np.ptp(o1[:, 0]) > 0 and np.ptp(r1) > 0  # the episode moved


def test_softjet_env_trajectories_equal_with_the_switch_on_and_off():
    """200 SoftJet-v0 steps: the compiled loop against the Python loop with every other kernel on,
    bit for bit; and the whole switch on against off, where the other compiled kernels (the energy
    accounting, tests/test_energy_env.py) agree to rounding, not bit for bit."""
    fast = _env_run(True, True)
    python_loop = _env_run(True, False)
    assert (fast[4], python_loop[4]) == ("compiled", "python")
    _assert_runs_equal(fast, python_loop)
    all_off = _env_run(False, True)
    assert all_off[4] == "python"
    _assert_runs_equal(fast, all_off, rtol=1e-12)


_NASTY = textwrap.dedent("""
    import itertools, math, os
    import mujoco, numpy as np, softjet_env
    from softjet_env import compiled
    from softjet_env.sim.single import MujocoSimulator

    assert compiled.enabled()
    p = softjet_env.load_prototype("prototype3")
    fast, ref = MujocoSimulator(p), MujocoSimulator(p)
    loop = fast._compiled_loop()
    assert loop is not None
    vals = [0.0, -1.0, 1e300, -1e300, math.inf, -math.inf, math.nan, 1e-300]
    cases = 0
    for qpos, qvel, f, mass, half in itertools.product(
            [0.0, math.nan], [0.0, math.nan, 1e11], vals, vals, [0.0, 1e300, math.nan]):
        for sim in (fast, ref):
            mujoco.mj_resetData(sim.model, sim.data)
            sim.data.qpos[0], sim.data.qvel[0] = qpos, qvel
        d0 = float(fast.model.dof_damping[0])
        # (n_steps, 1) arrays, as an interval's inputs hold them
        thrust, m0, h, got = np.full((3, 1), f), np.full((3, 1), mass), np.full((3, 1), half), np.empty((3, 1))
        if half:
            loop.shape(thrust, m0, h, d0, got)
        else:
            loop.constant(thrust, m0, got)
        got = got[:, 0]
        want = []
        m, d = ref.model, ref.data
        for k in range(3):  # the Python loop's writes, through the binding
            m.dof_M0[0] = m0[k, 0]
            d.qfrc_applied[0] = thrust[k, 0] + h[k, 0] * d.qvel[0] if half else thrust[k, 0]
            if half:
                m.dof_damping[0] = d0 - h[k, 0]
            mujoco.mj_step(m, d)
            want.append(d.qvel[0])
        m.dof_damping[0] = d0
        np.testing.assert_array_equal(got, want)
        np.testing.assert_array_equal(fast.data.qpos, ref.data.qpos)
        assert [w.number for w in fast.data.warning] == [w.number for w in ref.data.warning]
        cases += 1
    # a model whose step raises a MuJoCo error gets no compiled loop: FatalError, as before
    broken = MujocoSimulator(p)
    broken.reset()
    broken.model.opt.integrator = 99
    try:
        broken.step(5.0, 10)
    except mujoco.FatalError as exc:
        print("fatal:", exc)
    print("cases", cases, "log file", os.path.exists("MUJOCO_LOG.TXT"))
""")


def test_no_number_ends_the_process_and_a_failing_model_raises(tmp_path):
    """NaN, inf, huge, zero and negative masses, forces, dampings and states through the compiled
    loop: MuJoCo only warns (as through the binding, bit for bit); a model MuJoCo refuses to step
    keeps the Python loop and raises mujoco.FatalError instead of ending the process."""
    env = dict(os.environ, PYTHONPATH=package_pythonpath(), SOFTJET_COMPILED="1")
    out = subprocess.run([sys.executable, "-c", _NASTY], capture_output=True, text=True,
                         timeout=600, cwd=tmp_path, env=env)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    lines = out.stdout.strip().splitlines()
    assert lines[-2] == "fatal: mj_step: invalid integrator"
    assert lines[-1] == f"cases {2 * 3 * 8 * 8 * 3} log file False"
    assert list(tmp_path.iterdir()) == []


def test_the_switch_off_or_a_multi_dof_model_uses_the_python_loop(monkeypatch):
    p = softjet_env.load_prototype("prototype3")
    sim = MujocoSimulator(p)
    sim.reset()
    calls = _count_binding_steps(monkeypatch)
    compiled.set_enabled(False)
    sim.step(5.0, 20)
    assert len(calls) == 20 and sim._loop is None  # never bound while off
    assert sim.physics_loop == "python"
    compiled.set_enabled(True)
    sim.use_compiled_loop = False
    sim.step(5.0, 20)
    assert len(calls) == 40 and sim._loop is None and sim.physics_loop == "python"
    sim.use_compiled_loop = True
    sim.step(5.0, 20)
    assert len(calls) == 41 and sim.physics_loop == "compiled"  # one probe step, then compiled
    from softjet_env.sim.single import _CompiledLoop

    xml = """<mujoco><worldbody><body><freejoint/><geom type="sphere" size="0.1" contype="0"
      conaffinity="0"/></body></worldbody></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    assert _CompiledLoop.bind(m, mujoco.MjData(m)) is None  # six DOF: not the loop's model
    from softjet_env.sim.single import compile_model, hull_only_model

    full, d_full = hull_only_model(p)  # contacts not skipped: arena use could depend on the state
    assert _CompiledLoop.bind(full, d_full) is None
    hull = compile_model(p, 1e-3)
    assert _CompiledLoop.bind(hull, mujoco.MjData(hull)) is not None


@pytest.mark.parametrize("law", ["constant", "shape"])
def test_every_physics_step_integrates_the_same_mass_force_and_damping(law):
    """Recorded inside each mj_step (MuJoCo's control callback, which both paths trigger): the mass
    matrix, the applied force and the joint damping of every physics step, the same in both."""
    p = softjet_env.load_prototype("prototype1")
    field = "M" if hasattr(mujoco.MjData(mujoco.MjModel.from_xml_string("<mujoco/>")), "M") else "qM"
    records = {True: [], False: []}
    current = []

    def control(m, d):
        current.append((getattr(d, field)[0], d.qfrc_applied[0], m.dof_damping[0], d.qvel[0]))

    sims = dict(zip((True, False), _pair(p, law), strict=True))
    for sim in sims.values():
        sim.reset(alpha0=2.0)
        sim.step(3.0, 1)  # binds the loop
    mujoco.set_mjcb_control(control)  # after the models are built (compiling one steps too)
    try:
        for on, sim in sims.items():
            current.clear()
            for w in (9.0, 0.5, 12.0, 6.0):
                sim.step(w, 40)
            records[on] = np.array(current)
    finally:
        mujoco.set_mjcb_control(None)
    fast, ref = records[True], records[False]
    assert fast.shape == ref.shape == (160, 4)
    np.testing.assert_array_equal(fast, ref)
    assert np.ptp(ref[:, 0]) > 1e-4 * ref[:, 0].max()  # the mass moved (the water)
    assert np.ptp(ref[:, 1]) > 0  # and the force
    if law == "shape":
        assert np.ptp(ref[:, 2]) > 0  # the shape law's damping changes per step


def test_bench_step_runs_either_loop_and_says_which(tmp_path, capsys, monkeypatch):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "eval" / "bench_step.py"
    spec = importlib.util.spec_from_file_location("bench_step", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    monkeypatch.chdir(tmp_path)
    compiled.set_enabled(True)
    for flags, loop in (([], "compiled"), (["--no-compiled"], "python")):
        r = mod.main(["--control-steps", "4", "--repeats", "1", *flags])
        assert r["physics_loop"] == loop
        assert f"SoftJet-v0 physics loop: {loop}" in capsys.readouterr().out
        assert compiled.enabled()  # the switch is restored after the run
    assert list(tmp_path.iterdir()) == []
