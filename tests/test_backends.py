"""Simulator backends behind a registry (sim/backends.py), chosen by the ``backend=`` option
(issue 24 item 2)."""

import gymnasium as gym
import numpy as np
import pytest

import softjet_env  # noqa: F401 - registers the ids
from softjet_env.envs.softjet3d import SoftJet3DVectorEnv
from softjet_env.envs.vector_env import SoftJetVectorEnv
from softjet_env.errors import ParameterError
from softjet_env.sim import backends
from softjet_env.sim.batched import BatchSimulator
from softjet_env.sim.free_body import FreeBodyBatch, FreeBodyPhysics
from softjet_env.sim.protocol import Simulator
from softjet_env.sim.single import MujocoSimulator


class ToySimulator:
    """A backend written outside the package: delegates to the batch and counts the intervals."""

    def __init__(self, prototype, n, **options):
        self.inner = BatchSimulator(prototype, n, **options)
        self.n, self.prototype, self.physics_dt = self.inner.n, prototype, self.inner.physics_dt
        self.shell = self.inner.shell  # the environments read the shell state, never an Actuator
        self.model = self.inner.model  # the MjModel, for the camera check
        self.options = options
        self.intervals = 0

    x = property(lambda self: self.inner.x)
    u = property(lambda self: self.inner.u)
    time = property(lambda self: self.inner.time)
    unstable = property(lambda self: self.inner.unstable)

    def reset(self, index=None, **kw):
        self.inner.reset(index, **kw)

    def step(self, omega_command, n_steps):
        self.intervals += 1
        return self.inner.step(omega_command, n_steps)

    def set_coefficients(self, index=None, **kw):
        self.inner.set_coefficients(index, **kw)

    def get_state(self):
        return self.inner.get_state()

    def set_state(self, state):
        self.inner.set_state(state)


@pytest.fixture
def toy():
    made = []

    def factory(prototype, n, **options):
        made.append(ToySimulator(prototype, n, **options))
        return made[-1]

    backends.register_backend("toy", factory)
    yield made
    backends.unregister_backend("toy")


def test_builtin_backends_by_kind():
    assert backends.backend_names("surge") == ("mujoco", "batch")
    assert backends.backend_names("6dof") == ("mujoco", "batch")
    assert type(gym.make("SoftJet-v0").unwrapped.core.simulator) is MujocoSimulator
    assert type(gym.make("SoftJet-v0", backend="batch").unwrapped.core.simulator) is BatchSimulator
    assert type(gym.make("SoftJet3D-v0").unwrapped.core.simulator) is FreeBodyPhysics
    assert type(gym.make("SoftJet3D-v0", backend="batch").unwrapped.core.simulator) is FreeBodyBatch


def test_a_backend_registered_from_outside_runs_the_env(toy):
    env = gym.make("SoftJet-v0", backend="toy", episode_seconds=1.0)
    ref = gym.make("SoftJet-v0", backend="batch", episode_seconds=1.0)
    sim = env.unwrapped.core.simulator
    assert sim is toy[0] and isinstance(sim, Simulator) and sim.n == 1
    assert sim.options["physics_dt"] == 0.001 and sim.options["added_mass_law"] == "constant"
    o1, _ = env.reset(seed=3)
    o2, _ = ref.reset(seed=3)
    np.testing.assert_array_equal(o1, o2)
    for a in (0.5, -0.2, 1.0):
        o1, r1, *_ = env.step(np.array([a], dtype=np.float32))
        o2, r2, *_ = ref.step(np.array([a], dtype=np.float32))
        np.testing.assert_array_equal(o1, o2)
        assert r1 == r2
    assert sim.intervals == 3
    # the vector env takes it too, N vehicles
    venv = SoftJetVectorEnv(num_envs=3, backend="toy")
    assert venv.core.simulator is toy[1] and toy[1].n == 3
    venv.reset(seed=0)
    venv.step(np.zeros((3, 1), dtype=np.float32))
    assert toy[1].intervals == 1


def test_unknown_backend_names_the_registered_ones(toy):
    for make in (lambda: gym.make("SoftJet-v0", backend="warp"),
                 lambda: SoftJetVectorEnv(num_envs=2, backend="warp")):
        with pytest.raises(ParameterError) as err:
            make()
        assert str(err.value).splitlines()[0] == "backend: unknown backend 'warp'; registered: 'mujoco', 'batch', 'toy'"
    # the toy backend is a surge backend only
    with pytest.raises(ParameterError) as err:
        gym.make("SoftJet3D-v0", backend="toy")
    assert str(err.value) == "backend: unknown backend 'toy'; registered: 'mujoco', 'batch'"
    with pytest.raises(ParameterError) as err:
        gym.make("SoftJet-v0", backend=3)
    assert str(err.value).startswith("backend: unknown backend 3; registered: 'mujoco'")


def test_the_mjdata_backend_serves_n_vehicles_as_the_batch():
    """SoftJet-v0's vector env on "mujoco" (N MjData, sim/many.py) and on "batch": the same
    observations and rewards, bit for bit (tests/test_many.py: the simulators themselves)."""
    envs = [SoftJetVectorEnv(num_envs=3, backend=b, nthread=1) for b in ("mujoco", "batch")]
    outs = [e.reset(seed=4)[0] for e in envs]
    np.testing.assert_array_equal(outs[0], outs[1])
    actions = np.random.default_rng(0).uniform(-1, 1, size=(8, 3, 1)).astype(np.float32)
    for a in actions:
        (o0, r0, *_), (o1, r1, *_) = (e.step(a) for e in envs)
        np.testing.assert_array_equal(o0, o1)
        np.testing.assert_array_equal(r0, r1)
    with pytest.raises(ParameterError) as err:
        SoftJet3DVectorEnv(num_envs=2, backend="mujoco")
    assert str(err.value) == "backend: 'mujoco' runs one 6-DOF vehicle, got num_envs=2; use 'batch' for N vehicles"


def test_register_backend_checks_its_arguments(toy):
    with pytest.raises(ParameterError, match="^name: backend 'toy' is already registered for 'surge'"):
        backends.register_backend("toy", lambda p, n, **kw: None)
    with pytest.raises(ParameterError, match="^factory: must be callable"):
        backends.register_backend("other", 42)
    with pytest.raises(ParameterError, match="^kind: unknown kind of backend 'gpu'; allowed: 'surge', '6dof'"):
        backends.register_backend("other", lambda p, n, **kw: None, kind="gpu")
    with pytest.raises(ParameterError, match="^name: the built-in backend 'batch' cannot be removed"):
        backends.unregister_backend("batch")


def test_cli_refuses_an_unknown_backend(capsys, tmp_path, monkeypatch):
    from softjet_env.cli import main

    monkeypatch.chdir(tmp_path)
    code = main(["evaluate", "--policy", "ppo_cruise", "--episodes", "1", "--no-plots", "--no-progress",
                 "--env-kwargs", "backend=warp"])
    assert code == 2
    assert capsys.readouterr().err.splitlines()[0] == (
        "softjet evaluate: error: backend: unknown backend 'warp'; registered: 'mujoco', 'batch'")
    assert list(tmp_path.iterdir()) == []


def test_the_shell_state_is_read_only_and_follows_the_interval():
    from softjet_env.prototypes import load_prototype

    p = load_prototype("prototype3")
    sim = BatchSimulator(p, 2, nthread=1)
    sim.reset(alpha0=0.4)
    shell = sim.shell
    np.testing.assert_array_equal(shell.thrust, 0.0)
    res = sim.step(np.array([8.0, 12.0]), 120)
    np.testing.assert_array_equal(shell.thrust, res.thrust[-1])
    np.testing.assert_array_equal(shell.flow, res.flow[-1])
    # the interval's own end state, V = V_max - dV(eps at the interval's end): the kernel reads dV
    # from its own tables, the shell state from the prototype's lookup (measured 7e-10 apart)
    np.testing.assert_allclose(shell.water_volume, p.v_max - res.end_ejected_volume, rtol=1e-8)
    assert shell.eps.shape == (2,) and shell.eps.max() > 0.0 and shell.water_volume.max() <= p.v_max
    before = sim.actuator.eps.copy()
    shell.eps[:] = 1.0  # a fresh array: the simulator's state is untouched
    shell.alpha[:] = 0.0
    np.testing.assert_array_equal(sim.actuator.eps, before)
    with pytest.raises(AttributeError):
        shell.eps = np.zeros(2)
    thrust1 = shell.thrust[1]
    sim.reset([0])
    assert shell.thrust[0] == 0.0 and shell.thrust[1] == thrust1 != 0.0


def test_infos_share_no_memory_with_the_simulator():
    # crank_speed and cable_taut used to be the actuator's live arrays, which the next step overwrites
    from softjet_env.envs.vector_env import batched_core

    core = batched_core(2)
    core.seed(0)
    core.reset()
    core.step(np.full((2, 1), 1.0, dtype=np.float32))
    info = core.infos()
    act = core.simulator.actuator
    shared = [k for k, v in info.items() if isinstance(v, np.ndarray)
              and any(np.shares_memory(v, getattr(act, name)) for name in act.get_state())]
    assert shared == []
    assert info["crank_speed"].min() > 0.0 and info["cable_taut"].dtype == bool


@pytest.mark.parametrize("env_id", ["SoftJet-v0", "SoftJet3D-v0"])
def test_rendering_on_a_backend_without_mjdata_is_refused_at_construction(env_id):
    with pytest.raises(ParameterError) as err:
        gym.make(env_id, backend="batch", render_mode="rgb_array")
    assert str(err.value) == "backend: render_mode='rgb_array' needs a backend with one MjData ('mujoco'), got 'batch'"
    gym.make(env_id, backend="batch")  # without rendering the batch serves one vehicle


def test_vector_rendering_on_the_single_model_backend_is_refused():
    with pytest.raises(ParameterError) as err:
        SoftJetVectorEnv(num_envs=1, backend="mujoco", render_mode="rgb_array")
    assert str(err.value) == ("backend: render_mode='rgb_array' of the vector env needs a backend with per-vehicle"
                              " data ('batch', or 'mujoco' for N > 1), got 'mujoco'")
    frames = SoftJetVectorEnv(num_envs=2, backend="mujoco", render_mode="rgb_array", width=64, height=48)
    frames.reset(seed=0)
    on_batch = SoftJetVectorEnv(num_envs=2, backend="batch", render_mode="rgb_array", width=64, height=48)
    on_batch.reset(seed=0)
    for a, b in zip(frames.render(), on_batch.render(), strict=True):  # N MjData render as the batch
        assert a.shape == (48, 64, 3) and a.std() > 0
        np.testing.assert_array_equal(a, b)
