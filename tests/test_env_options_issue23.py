"""Issue 23, the environments' part: options that were accepted and then failed or were ignored,
and the SoftJet3D-v0 vector env's copies (each test failed before its fix)."""

from __future__ import annotations

import copy
import math
import pickle
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import softjet_env  # noqa: F401  (registers the environments)
from softjet_env.cli import main
from softjet_env.errors import ParameterError
from softjet_env.physics.free_hull import FreeHull
from softjet_env.prototypes.prototype import load_prototype

ASSETS = Path(__file__).resolve().parent.parent / "assets" / "prototypes"


def _make3d(**kw):
    return gym.make("SoftJet3D-v0", **kw).unwrapped


def _first_line(exc) -> str:
    return str(exc.value).splitlines()[0]


# -- bug 4: [nozzle] limit_deg = 0 -------------------------------------------------------------------
def _prototype_with_nozzle(tmp_path, table: str) -> Path:
    text = (ASSETS / "prototype3.toml").read_text(encoding="utf-8")
    path = tmp_path / "p3-nozzle.toml"
    path.write_text(text + "\n[nozzle]\n" + table + "\n", encoding="utf-8")
    return path


def test_a_zero_nozzle_limit_is_refused_where_the_file_is_read(tmp_path, capsys):
    path = _prototype_with_nozzle(tmp_path, "limit_deg = 0")
    with pytest.raises(ParameterError) as exc:
        _make3d(prototype=str(path))
    assert exc.value.key == "nozzle.limit_deg"
    assert _first_line(exc) == ("nozzle.limit_deg: must lie in (0, 80] deg, got 0 deg (a fixed nozzle is"
                                " [nozzle] steerable = false, or steerable_nozzle=False)")
    assert main(["info", str(path)]) == 2
    assert capsys.readouterr().err.splitlines()[0].startswith(
        "softjet info: error: nozzle.limit_deg: must lie in (0, 80] deg, got 0 deg")
    with pytest.raises(ParameterError) as exc:
        FreeHull.from_prototype(load_prototype("prototype3"), nozzle_limit=0.0)
    assert _first_line(exc).startswith("nozzle_limit: must lie in (0, 80] deg, got 0.0 rad")


def test_a_small_nozzle_limit_steps_stably(tmp_path):
    path = _prototype_with_nozzle(tmp_path, "limit_deg = 0.5")
    env = _make3d(prototype=str(path), task="cruise", episode_seconds=1.0)
    assert env.config.hull.nozzle_limit == pytest.approx(math.radians(0.5), rel=1e-12)
    env.reset(seed=0)
    for _ in range(20):
        obs, _, term, _, info = env.step(np.array([0.5, 1.0, -1.0], np.float32))
        assert not term and not info["unstable"]
    # the servo (0.1 s) has nearly reached the commands: the observed angles are +-1 times the limit
    assert obs[16] == pytest.approx(1.0, abs=1e-3) and obs[17] == pytest.approx(-1.0, abs=1e-3)


# -- bug 7: the current's bound ------------------------------------------------------------------
@pytest.mark.parametrize("current,shown", [((1e6, 0.0, 0.0), "1e+06 m/s"), ((3.0, 4.0, 0.1), "5.001 m/s")])
def test_a_current_beyond_its_bound_is_refused_in_m_per_s(current, shown):
    with pytest.raises(ParameterError) as exc:
        _make3d(current=current)
    assert exc.value.key == "current"
    assert _first_line(exc) == f"current: its magnitude must lie in [0, 5] m/s, got {shown} ({current!r})"
    with pytest.raises(ParameterError, match=r"^current: its magnitude must lie in \[0, 5\] m/s"):
        gym.make_vec("SoftJet3D-v0", num_envs=2, vectorization_mode="vector_entry_point", current=current)


def test_a_current_at_the_bound_is_stable_at_the_coarsest_physics_step():
    c = 4.999 / math.sqrt(3.0)
    env = _make3d(task="cruise", current=(c, c, -c), physics_dt=0.01, control_dt=0.05, episode_seconds=3.0)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(60):
        obs, _, term, _, info = env.step(rng.uniform(-1, 1, 3).astype(np.float32))
        assert not term and not info["unstable"] and np.isfinite(obs).all()
    assert np.linalg.norm(info["velocity"]) > 1.0  # the water carries it (m/s)
    with pytest.raises(ParameterError, match=r"^current: must be 3 finite numbers"):
        _make3d(current=(True, 0, 0))


# -- bug 6: the SoftJet3D-v0 vector env pickles and deep-copies ------------------------------------------
@pytest.mark.parametrize("how,task,law", [("pickle", "efficient_cruise", "shape"), ("deepcopy", "waypoint", "constant")])
def test_the_3d_vector_env_copies_continue_bit_for_bit(how, task, law):
    # physics_dt 5 ms: 10 physics steps per control step, enough to show any state left behind
    env = gym.make_vec("SoftJet3D-v0", num_envs=3, vectorization_mode="vector_entry_point", task=task,
                       episode_seconds=0.5, physics_dt=0.005, domain_randomization=True, reset_noise_scale=0.5,
                       added_mass=law, nthread=1)
    acts = np.random.default_rng(7).uniform(-1.1, 1.1, size=(18, 3, 3)).astype(np.float32)
    env.reset(seed=3)
    for a in acts[:4]:
        env.step(a)
    clone = pickle.loads(pickle.dumps(env)) if how == "pickle" else copy.deepcopy(env)
    ended = False
    for a in acts[4:]:  # crosses the episode end (10 steps) and its auto-reset
        x, y = env.step(a), clone.step(a)
        for u, v in zip(x[:4], y[:4], strict=True):
            np.testing.assert_array_equal(u, v)
        for key in ("position", "nozzle_angles", "water_volume"):
            np.testing.assert_array_equal(x[4][key], y[4][key])
        ended |= bool(np.any(x[3]))
    assert ended
    assert np.abs(x[4]["position"]).max() > 1e-3  # they moved (m)


def test_the_3d_sb3_vec_env_pickles_and_continues():
    pytest.importorskip("stable_baselines3")
    from softjet_env.rl.sb3_vec_env import SoftJet3DVecEnv

    env = SoftJet3DVecEnv(2, task="cruise", episode_seconds=1.0, physics_dt=0.005, nthread=1)
    env.seed(4)
    env.reset()
    acts = np.random.default_rng(1).uniform(-1, 1, size=(10, 2, 3)).astype(np.float32)
    for a in acts[:4]:
        env.step(a)
    clone = pickle.loads(pickle.dumps(env))
    for a in acts[4:]:
        x, y = env.step(a), clone.step(a)
        np.testing.assert_array_equal(x[0], y[0])
        np.testing.assert_array_equal(x[1], y[1])


# -- accepted and ignored: energy options on a task that does not use them -------------------------
@pytest.mark.parametrize("env_id,task,key,value,default", [
    ("SoftJet-v0", "cruise", "energy_price", 5.0, "3.0"),
    ("SoftJet-v0", "track", "energy_reward", "distance_per_joule", "'speed_minus_power'"),
    ("SoftJet3D-v0", "waypoint", "energy_floor", 1e-3, "0.0001"),
    ("SoftJet3D-v0", "heading", "energy_price", 0.0, "3.0"),
])
def test_energy_options_are_refused_on_a_task_that_ignores_them(env_id, task, key, value, default):
    with pytest.raises(ParameterError) as exc:
        gym.make(env_id, task=task, **{key: value})
    assert exc.value.key == key
    assert _first_line(exc) == (f"{key}: only the task 'efficient_cruise' uses it; task {task!r} would ignore it,"
                                f" got {value!r} (leave it at its default, {default})")
    env = gym.make(env_id, task="efficient_cruise", **{key: value}).unwrapped  # the task that reads it
    assert getattr(env.config, key) == value


# -- accepted and ignored: reset options -----------------------------------------------------------
def test_unknown_reset_options_are_refused_naming_the_allowed_keys():
    for env_id in ("SoftJet-v0", "SoftJet3D-v0"):
        env = gym.make(env_id)
        with pytest.raises(ParameterError) as exc:
            env.reset(seed=0, options={"start_speed": 0.05})
        assert _first_line(exc) == "options: unknown key 'start_speed'; this reset takes no options"
        obs, _ = env.reset(seed=0, options={})  # what SyncVectorEnv passes once it took reset_mask out
        assert np.isfinite(obs).all()
        vec = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
        vec.reset(seed=0)
        with pytest.raises(ParameterError) as exc:
            vec.reset(options={"reset_maks": np.array([True, False])})
        assert _first_line(exc) == "options: unknown key 'reset_maks'; allowed keys: 'reset_mask'"
        vec.reset(options={"reset_mask": np.array([True, False])})


# -- accepted and ignored: a fixed nozzle's commands are not charged --------------------------------
def test_a_fixed_nozzle_is_not_charged_for_nozzle_commands():
    c = 0.5
    fixed = _make3d(task="cruise", steerable_nozzle=False, command_change_cost=c)
    steer = _make3d(task="cruise", steerable_nozzle=True, command_change_cost=c)
    for env in (fixed, steer):
        env.reset(seed=0)
    a = np.array([0.0, 1.0, -1.0], np.float32)  # from the reset's (-1, 0, 0)
    f = fixed.step(a)[4]
    s = steer.step(a)[4]
    assert f["reward_command_change"] == pytest.approx(-c * 1.0, rel=1e-12)  # the crank's change only
    assert s["reward_command_change"] == pytest.approx(-c * 3.0, rel=1e-12)
    f = fixed.step(np.array([0.0, -1.0, 1.0], np.float32))[4]  # only the (ignored) nozzle changes
    assert f["reward_command_change"] == 0.0
    np.testing.assert_array_equal(f["nozzle_command"], [0.0, 0.0])


# -- accepted and ignored: SoftJet3D-v0's readings reach its actuator -------------------------------
READING_CASES = [
    ({"reengagement": "ratchet"}, {}),
    ({"refill": "free"}, {}),
    ({"loaded_speed": "drop"}, {}),
    ({"loaded_speed": "motor"}, {}),
    ({"loaded_speed": "drop", "speed_drop": 3.0}, {"loaded_speed": "drop"}),
]


def _shell_run(env_id, columns, **kw):
    """Shell and crank observations (6 columns) and the info's thrust, crank speed and pulses over
    80 steps of one crank command sequence, the nozzle centred."""
    env = gym.make(env_id, task="cruise", **kw).unwrapped
    env.reset(seed=0)
    crank = np.random.default_rng(5).uniform(-1.0, 1.0, 80)  # slow and fast: every reading shows
    rows = []
    for a in crank:
        action = np.array([a], np.float32) if env_id == "SoftJet-v0" else np.array([a, 0.0, 0.0], np.float32)
        obs, _, _, _, info = env.step(action)
        rows.append([*obs[columns], info["thrust"], info["crank_speed"], info["pulses"]])
    return np.array(rows, dtype=float)


@pytest.mark.parametrize("reading,baseline", READING_CASES, ids=lambda r: "-".join(f"{k}={v}" for k, v in r.items()))
def test_softjet3d_readings_drive_its_shell_as_softjet_v0s(reading, baseline):
    one = _shell_run("SoftJet-v0", slice(1, 7), **reading)
    free = _shell_run("SoftJet3D-v0", slice(10, 16), steerable_nozzle=False, **reading)
    np.testing.assert_allclose(free, one, rtol=1e-12, atol=1e-12)
    base = _shell_run("SoftJet3D-v0", slice(10, 16), steerable_nozzle=False, **baseline)
    assert np.abs(free - base).max() > 1e-3  # the reading changes the shell's run


# -- domain randomization: the docs' spelling --------------------------------------------------------
def test_randomization_accepts_the_docs_spelling_in_any_case():
    spec = {"C_s": (0.9, 0.95), "V_E": (0.2, 0.3), "c_d": (0.3, 0.4), "X_AM": (0.01, 0.02), "C_tau": (0.6, 0.7),
            "Motor_Time_Constant": (0.04, 0.06)}
    env = gym.make("SoftJet-v0", domain_randomization=spec).unwrapped
    assert env.config.randomization.ranges == {
        "c_s": (0.9, 0.95), "v_e": (0.2, 0.3), "c_d": (0.3, 0.4), "x_am": (0.01, 0.02), "c_tau": (0.6, 0.7),
        "motor_time_constant": (0.04, 0.06)}
    env.reset(seed=2)
    drawn = env.coefficients
    for key, (lo, hi) in env.config.randomization.ranges.items():
        assert lo <= drawn[key] <= hi  # absolute SI values, not factors
    same = gym.make("SoftJet-v0", domain_randomization={k.lower(): v for k, v in spec.items()}).unwrapped
    same.reset(seed=2)
    assert same.coefficients == drawn
    three = _make3d(domain_randomization={"C_d": (0.3, 0.4)})
    three.reset(seed=1)
    assert 0.3 <= three.coefficients["c_d"] <= 0.4


@pytest.mark.parametrize("spec,first", [
    ({"C_sx": (0.9, 1.0)}, "domain_randomization.C_sx: unknown coefficient; did you mean 'c_s'? allowed (any case):"
                           " c_s, v_e, c_d, x_am, c_tau, motor_time_constant"),
    ({"C_s": (0.9, 1.0), "c_s": (0.8, 0.9)},
     "domain_randomization.c_s: names the coefficient 'c_s' again (as 'C_s'); give each once"),
])
def test_randomization_names_refused_with_the_closest(spec, first):
    with pytest.raises(ParameterError) as exc:
        gym.make("SoftJet-v0", domain_randomization=spec)
    assert _first_line(exc) == first


# -- docs: SoftJet3D-v0's docstring covers every task and option ---------------------------------------
def _sections(doc: str) -> dict[str, str]:
    out, name = {}, None
    for line in doc.splitlines():
        if line.strip().startswith("## "):
            name = line.strip()[3:]
            out[name] = ""
        elif name:
            out[name] += line + "\n"
    return out


def test_softjet3d_docstring_covers_every_task_and_option():
    from softjet_env.envs.config import EnvConfig
    from softjet_env.envs.gym_env import SoftJetEnv
    from softjet_env.envs.softjet3d import SoftJet3DConfig, SoftJet3DEnv
    from softjet_env.envs.tasks3d import TASKS3D

    doc = _sections(SoftJet3DEnv.__doc__)
    for task, cls in TASKS3D.items():
        for section in ("Observation Space", "Rewards", "Info"):
            assert f"``{task}``" in doc[section], (task, section)
        for term in cls.reward_terms:
            assert f"``{term}``" in doc["Rewards"], (task, term)
    assert "``jet_energy``" in doc["Info"]
    for cls, config in ((SoftJet3DEnv, SoftJet3DConfig), (SoftJetEnv, EnvConfig)):
        arguments = _sections(cls.__doc__)["Arguments"]
        missing = [k for k in config.option_names() if f"``{k}``" not in arguments]
        assert missing == [], (cls.__name__, missing)
