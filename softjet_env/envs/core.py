"""The one environment core of SoftJet-v0 and SoftJet3D-v0, over any simulator (:mod:`softjet_env.sim.protocol`).

:class:`EnvCore` holds N vehicles and everything an environment adds to the physics: the action
mapping and its checks, the observation, the task's reward, the info, resets with domain
randomization and reset noise, seeding per vehicle, the episode limit and termination on an
unstable state or a completed task. An environment is a configuration of it: a vehicle
(:mod:`~softjet_env.envs.vehicles`: SoftJet-v0's surge hull, SoftJet3D-v0's free body; the kind
of hull ``config.backend_kind``) and a task of that vehicle (:mod:`~softjet_env.envs.tasks`, one
registry). It has no auto-reset: the adapters (:mod:`~softjet_env.envs.adapter` for Gymnasium's
Env, :mod:`~softjet_env.envs.vector_env` for its VectorEnv, ``softjet_env.rl.sb3_vec_env`` for
stable-baselines3) choose the semantics, the same for both environments.

One control step, from action to observation:
1. the normalized actions (N, width) are checked (real, finite, one set per vehicle) and clipped to
   [-1, 1]; the vehicle maps them onto its commands: the crank speed
   omega_c = lo + (a_0 + 1) (hi - lo) / 2 (rad/s) on ``crank_speed_range`` (and the free body's
   nozzle angles);
2. ``simulator.step(omega_c, frame_skip, ...)``: the actuator advances the shells over the interval
   (eqs 6-8, 10-13) and the hull integrates under the per-step thrust and mass;
3. the energy of the interval (docs/ENERGY.md) from its per-step flow, thrust and surge speed:
   mean jet, useful and drag powers (:func:`interval_energy`), the episode's jet energy so far;
4. the task scores the step (:class:`~softjet_env.envs.tasks.StepSummary`: the progress, the
   vehicle's positions, the actions, its episode parameters, the interval's per-step speeds and
   jet power) and says whether it is complete;
5. the observation is read from the vehicle's state through its table of entries plus the task's;
   a MuJoCo warning or any non-finite value makes the step ``unstable``: reward 0,
   ``terminated``, zeros in place of non-finite observation entries;
6. ``truncated`` once ``max_episode_steps`` control steps have run.

With ``realism`` (a realism file, docs/REALISM.md section 6) the same step runs the realism
models of :class:`~softjet_env.realism.runtime.RealismRuntime`, vectorized over the N vehicles:
the checked actions pass the actuation path (dead time, lag: eqs D1, D2; the task scores the
delayed action the vehicle received) before step 1; on the free body the current at each
vehicle's depth (eqs C1-C3) is set on the simulator (``set_current``) before step 2; after step 5
the sensors read the true state (the sensing path after them) and the observation is the task's
own entries (what the controller is told: a target speed, a waypoint) followed by the readings,
each divided by its :data:`~softjet_env.realism.runtime.READING_SCALES` scale
(``realism_keep_exact``: the whole exact observation first). The realism streams are seeded with
the vehicle's seed (vehicle i of a batch seeded with s as a single environment seeded s + i),
apart from the environment's own draws; a partial reset restarts only its vehicles' sensors,
delay lines and currents.

Vehicle i draws its episode parameters from its own generator, in the order coefficients (domain
randomization), initial crank angle and speed (reset noise), task parameters; so vehicle i of a
batch seeded with ``s`` follows a single environment reset with ``s + i``.

For N = 1 on a vehicle with a scalar path (SoftJet-v0) the Gymnasium Env calls :meth:`step_one`,
the same tables on Python floats (a numpy call on a one-element array costs about a
microsecond); tests/test_env.py holds it equal to :meth:`step`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding

from .. import compiled
from ..errors import ParameterError
from ..physics import energy as en
from ..physics.actuator import IntervalResult
from ..physics.jet import power_of as jet_power_of
from ..prototypes.prototype import RHO_WATER
from ..realism.runtime import READING_SCALES, RealismRuntime
from ..sim import backends
from ..sim.protocol import Simulator
from .config import EnvConfig
from .randomization import nominal_values
from .tasks import StepSummary, Task, make_task
from .vehicles import ARRAYS, MOTOR_INFO, SCALARS, VEHICLES, table_function

_REAL_KINDS = "iuf"  # numpy dtype kinds a crank command may have (no bool, complex, str, object)
_NUMBERS = (float, int)  # the exact types of a jet constant the compiled energy sums take as is


def check_reset_options(options, allowed: tuple[str, ...] = ()) -> dict[str, Any]:
    """``reset``'s ``options`` as a dict (None: empty); a key not in ``allowed`` raises
    ParameterError naming the allowed keys (an ignored option would be a silent wrong result)."""
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise ParameterError("options", f"expected a dict or None, got {options!r}")
    for key in options:
        if key not in allowed:
            takes = f"allowed keys: {', '.join(map(repr, allowed))}" if allowed else "this reset takes no options"
            raise ParameterError("options", f"unknown key {key!r}; {takes}")
    return dict(options)


def as_actions(actions, n: int, width: int = 1, names: str = "crank command") -> np.ndarray:
    """``actions`` as a float64 (n,) array (or (n, width) for ``width`` > 1), unclipped, with clear
    errors for what cannot be one; ``names`` says what one vehicle's action holds."""
    if actions is None:
        raise ValueError(f"action is None: give one normalized {names} in [-1, 1] per vehicle")
    arr = np.asarray(actions)
    if arr.dtype.kind not in _REAL_KINDS:
        raise TypeError(
            f"action must be real numbers (the normalized {names} in [-1, 1]), got {actions!r}"
            f" of dtype {arr.dtype}"
        )
    if arr.size != n * width:
        if width == 1:
            what = f"one value (the {names})" if n == 1 else f"{n} actions (one {names} per vehicle)"
        else:
            what = f"{width} values ({names})" if n == 1 else f"({n}, {width}) actions ({names} per vehicle)"
        raise ValueError(f"expected {what}, got shape {arr.shape}")
    a = arr.astype(np.float64, copy=False).reshape((n,) if width == 1 else (n, width))
    bad = ~np.isfinite(a)
    if bad.any():
        i = int(np.nonzero(bad.reshape(n, -1).any(axis=1))[0][0])
        who = "action" if n == 1 else f"action of vehicle {i}"
        value = a[i] if width == 1 else a[i].tolist()
        raise ValueError(
            f"{who} is {value!r}: a NaN or infinite {names if width == 1 else 'value'} is not allowed"
            f" (finite values are clipped to [-1, 1])"
            + (f"; {int(bad.reshape(n, -1).any(axis=1).sum())} vehicle(s) affected" if n > 1 else "")
        )
    return a


def finite_observation(raw: np.ndarray) -> np.ndarray:
    """``raw`` observations as float32 with non-finite entries (an unstable, terminated vehicle)
    replaced by 0: never a NaN in an observation."""
    obs = raw.astype(np.float32)
    if not np.isfinite(obs).all():
        obs = np.nan_to_num(obs, nan=0.0, posinf=0.0, neginf=0.0)
    return obs


def interval_energy(res: IntervalResult, u_before, constants: en.EnergyConstants, factors=None):
    """The energy of one control interval (docs/ENERGY.md section 1), N vehicles at once.

    ``res`` holds the interval's per-step flow and thrust (held over each step) and ``hull_speed``
    U at the step ends, (n_steps, N); ``u_before`` (N,) is U before the first step. Returns
    (per-step jet power (n_steps, N) W, mean useful power (N,) W, mean drag power (N,) W): the
    jet power is :func:`~softjet_env.physics.energy.jet_power`, the useful power tau U and the
    drag power k |U|^3 are the trapezoids of the step-end speeds, as
    :func:`~softjet_env.physics.energy.step_powers` takes them (tests/test_energy_env.py holds
    them equal), written as sums to keep the control step cheap. ``factors``: ``energy_factors(constants,
    N)`` computed once where the constants are set (the core, at each reset), else here.
    """
    u = res.hull_speed
    thrust = res.thrust
    if compiled.enabled() and compiled.JIT:  # (JIT off: the jet's kernel is plain Python)
        if factors is None:
            factors = energy_factors(constants, thrust.shape[1])
        if factors is not None:
            return _interval_energy_compiled(res.flow, thrust, u,
                                             np.asarray(u_before, dtype=float).reshape(-1), *factors)
    n = thrust.shape[0]
    jet = en.jet_power(res.flow, constants)
    u_before = np.asarray(u_before, dtype=float)
    # sum_j tau_j (U_{j-1} + U_j) / 2 with U_{-1} = u_before
    u_sum = u.copy()
    u_sum[1:] += u[:-1]
    u_sum[0] += u_before
    useful = (thrust * u_sum).sum(axis=0) * (0.5 / n)
    # trapezoid of k |U|^3 over the step ends: sum_j (d_{j-1} + d_j) / 2
    a = np.abs(u)
    cube = a * a
    cube *= a
    b = abs(u_before)
    drag = constants.drag_constant * (cube.sum(axis=0) - 0.5 * cube[-1] + 0.5 * b * b * b) / n
    return jet, useful, drag


def energy_factors(constants: en.EnergyConstants, n: int):
    """(A_nz, C_f1, C_f2, rho, k (n,)): the jet's constants (physics/jet.py's power_of) and the
    drag power's k |U|^3 (W) per vehicle; None when a jet constant differs between vehicles (the
    numpy path takes those)."""
    rho, area, c_out, c_in = constants.rho, constants.nozzle_area, constants.c_f_out, constants.c_f_in
    # (type checks written out: a generator here cost ~2 us of a ~200 us control step)
    if not (type(rho) in _NUMBERS and type(area) in _NUMBERS and type(c_out) in _NUMBERS
            and type(c_in) in _NUMBERS):
        if not all(isinstance(v, float | int) for v in (rho, area, c_out, c_in)):
            return None
    k = constants.drag_constant
    if not (type(k) is np.ndarray and k.shape == (n,) and k.dtype == np.float64):  # (the usual case: as is)
        k = np.ascontiguousarray(np.broadcast_to(np.asarray(k, dtype=float), (n,)))
    return float(area), float(c_out), float(c_in), float(rho), k


if compiled.available():
    @compiled.njit
    def _interval_energy_compiled(flow, thrust, u, u_before, area, c_out, c_in, rho, k_drag):
        """:func:`interval_energy` in one compiled pass (tests/test_energy_env.py holds them equal
        to rounding): the same formulas (the jet power is physics/jet.py's), summed in step order
        instead of numpy's pairwise order."""
        n, m = flow.shape
        jet = np.empty((n, m))
        useful = np.empty(m)
        drag = np.empty(m)
        for i in range(m):
            tu = 0.0
            cubes = 0.0
            prev = u_before[i]
            for j in range(n):
                jet[j, i] = jet_power_of(flow[j, i], area, c_out, c_in, rho)
                uj = u[j, i]
                tu += thrust[j, i] * (prev + uj)
                b = abs(uj)
                cubes += b * b * b
                prev = uj
            useful[i] = tu * (0.5 / n)
            b0 = abs(u_before[i])
            last = abs(u[n - 1, i])
            drag[i] = k_drag[i] * (cubes - 0.5 * (last * last * last) + 0.5 * b0 * b0 * b0) / n
        return jet, useful, drag


def make_simulator(config: EnvConfig, num_envs: int = 1, *, nthread: int | None = None,
                   batched: bool | None = None) -> Simulator:
    """The simulator for ``config`` on the backend ``config.backend`` names (sim/backends.py, the
    kind of hull ``config.backend_kind``); None: where ``batched`` (the vector environments)
    :func:`~softjet_env.sim.backends.vector_backend`, ``"mujoco"`` where not, else by N."""
    backend = config.backend
    if backend is None and batched is not None:
        backend = backends.vector_backend(num_envs, config.backend_kind) if batched else "mujoco"
    vehicle = VEHICLES[config.backend_kind](config)
    return backends.make_simulator(config.loaded_prototype, num_envs, backend=backend, kind=config.backend_kind,
                                   physics_dt=config.physics_dt, motor_time_constant=config.motor_time_constant,
                                   nthread=nthread, **vehicle.simulator_options(config), **config.readings)



#: The configuration's timing and reset attributes the core and the adapters expose as their own
#: (SI units: s, rad/s; counts), read from the validated config once.
TIMING_ATTRIBUTES = ("frame_skip", "control_dt", "physics_dt", "crank_speed_range", "episode_seconds",
                     "max_episode_steps", "reset_noise_scale", "motor_time_constant")


def copy_timing(config, target) -> None:
    """Set :data:`TIMING_ATTRIBUTES` of ``config`` on ``target`` (the core, an adapter)."""
    for name in TIMING_ATTRIBUTES:
        setattr(target, name, getattr(config, name))


class EnvCore:
    """N vehicles of one kind (``config.backend_kind``: SoftJet-v0's surge hull, SoftJet3D-v0's
    free body, :mod:`softjet_env.envs.vehicles`) and a task over one simulator; no auto-reset
    (the adapters choose the semantics)."""

    def __init__(self, config: EnvConfig, simulator: Simulator | None = None, *, num_envs: int = 1,
                 nthread: int | None = None, batched: bool | None = None):
        self.config = config
        self.prototype = config.loaded_prototype
        self.vehicle = vehicle = VEHICLES[config.backend_kind](config)
        self.randomization = config.randomization
        self.simulator = simulator if simulator is not None else make_simulator(
            config, num_envs, nthread=nthread, batched=batched)
        self.num_envs = n = self.simulator.n
        self.task = make_task(config, n)
        # the single-vehicle fast path (floats) where the vehicle has one and the simulator is
        # MujocoSimulator (its scalar ``is_unstable``)
        self._is_unstable_one = getattr(self.simulator, "is_unstable", None)
        self.realism = self._make_realism(config, n)
        self.scalar_path = vehicle.scalar_path and n == 1 and self.realism is None
        self._info_cache: dict[str, Any] | None = None  # step_one's info, for the info_one after it
        self._state = None  # the vehicles' state since the simulator last changed (lazy, vehicles.py)
        copy_timing(config, self)
        self._bind_tables()
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(vehicle.action_width,), dtype=np.float32)
        width = len(self.observation_entries)
        if self.realism is not None:
            width = (width if config.realism_keep_exact else len(self.task.observation_entries)) + self.realism.dim
        self.single_observation_space = spaces.Box(-np.inf, np.inf, shape=(width,), dtype=np.float32)
        self.rngs = [seeding.np_random(None)[0] for _ in range(n)]
        self.steps = np.zeros(n, dtype=np.int64)
        self.prev_action = vehicle.initial_actions(n)
        self.command = np.full(n, self.crank_speed_range[0])
        self.extra_commands: tuple = ()  # the vehicle's further commands of the last step (nozzle)
        self.params = {k: np.zeros(n) for k in self.task.parameters}
        self.last_thrust_mean = np.zeros(n)
        self.last_thrust = np.zeros(n)
        self.ejected = np.zeros(n)
        self.unstable = np.zeros(n, dtype=bool)
        self.done = np.zeros(n, dtype=bool)
        self.reward_terms = {k: np.zeros(n) for k in self.task.reward_terms}
        self.coefficients = {k: np.full(n, v) for k, v in
                             nominal_values(self.prototype, self.motor_time_constant).items()}
        # energy (docs/ENERGY.md): the last step's mean powers (W) and the episode's jet energy (J)
        self.jet_power = np.zeros(n)
        self.useful_power = np.zeros(n)
        self.drag_power = np.zeros(n)
        self.jet_energy = np.zeros(n)
        # loaded_speed="motor": the motor's mean electrical power (W) and energy since reset (J)
        self._electric = self.simulator.shell.loaded_speed == "motor"
        self.electrical_power = np.zeros(n)
        self.electrical_energy = np.zeros(n)
        self.energy_constants = constants = self._energy_constants()
        self._energy_factors = energy_factors(constants, n)  # (interval_energy's, once per reset, not per step)

    def _make_realism(self, config: EnvConfig, n: int) -> RealismRuntime | None:
        """The realism models of the N vehicles (None without ``realism``)."""
        model = config.realism_model
        if model is None:
            return None
        runtime = RealismRuntime(model, self.prototype, n, config.control_dt,
                                 kind="surge" if config.backend_kind == "surge" else "6dof",
                                 ranges=config.randomization.realism_ranges, seeds=[None] * n,
                                 action_dim=self.vehicle.action_width)
        self._realism_seeds: list[int | None] = [None] * n  # seeds given since each vehicle's last reset
        self.readings = np.zeros((n, runtime.dim))  # the last readings, each divided by its scale
        self._reading_scales = np.array([READING_SCALES[r] for r in runtime.names])
        self._keep_exact = config.realism_keep_exact
        self._n_task_obs = len(self.task.observation_entries)
        return runtime

    @property
    def reading_names(self) -> tuple[str, ...]:
        """The readings at the end of the observation, in order (empty without ``realism``)."""
        return () if self.realism is None else self.realism.names

    def _bind_tables(self) -> None:
        """The observation and info tables of this vehicle and task (their functions are looked up
        again after unpickling: lambdas of the class tables do not pickle)."""
        vehicle = self.vehicle
        self.observation_entries = vehicle.observation_entries + self.task.observation_entries
        electric = self.simulator.shell.loaded_speed == "motor"
        self.info_entries = vehicle.info_entries + (MOTOR_INFO if electric else ())
        self._observe = table_function(vehicle.observation_entries, "list")
        # (the fast path skips the task's calls where it has nothing to add)
        self._task_observes = bool(self.task.observation_entries)
        self._task_reports = bool(self.task.parameters) or type(self.task).infos is not Task.infos
        self._task_finishes = type(self.task).finished is not Task.finished
        self._info = table_function(self.info_entries, "dict")

    def __getstate__(self):
        state = self.__dict__.copy()
        for k in ("observation_entries", "info_entries", "_observe", "_info", "_task_observes", "_task_reports",
                  "_task_finishes"):
            state.pop(k, None)
        state["_state"] = None
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._bind_tables()

    def _energy_constants(self) -> en.EnergyConstants:
        """The accounting's constants with each vehicle's drawn C_d and X_AM, arrays (N,)."""
        c = self.coefficients
        return en.EnergyConstants.from_prototype(
            self.prototype, drag_constant=0.5 * RHO_WATER * c["c_d"] * self.prototype.a_ref,
            added_mass=c["x_am"].copy())

    # -- compatibility names used by rl/ -------------------------------------------------------------
    @property
    def physics(self) -> Simulator:
        return self.simulator

    @property
    def target(self) -> np.ndarray:
        """The track task's target speeds (N,) (m/s); zeros for tasks without one."""
        return self.params.get("target_speed", np.zeros(self.num_envs))

    # -- seeding and episodes --------------------------------------------------------------------
    def seed(self, seed: int | None, index=None) -> None:
        """Seed vehicle i's generator with seed + i (fresh entropy for None)."""
        ids = range(self.num_envs) if index is None else index
        for i in ids:
            self.seed_vehicle(int(i), None if seed is None else int(seed) + int(i))

    def seed_vehicle(self, i: int, seed: int | None) -> None:
        """Seed vehicle i's generator with exactly ``seed``, as a single env's reset(seed=seed)
        (and, with ``realism``, its realism streams at its next reset)."""
        self.rngs[i] = seeding.np_random(None if seed is None else int(seed))[0]
        if self.realism is not None:
            self._realism_seeds[i] = None if seed is None else int(seed)

    def reset(self, index=None) -> None:
        """Start new episodes for vehicles ``index`` (all by default), drawing from their generators."""
        ids = np.arange(self.num_envs) if index is None else np.asarray(index, dtype=np.int64).reshape(-1)
        if ids.size == 0:
            return
        self._info_cache = None
        self._state = None
        nominal = nominal_values(self.prototype, self.motor_time_constant)
        draws = {k: np.full(ids.size, v) for k, v in nominal.items()}
        alpha0 = np.zeros(ids.size)
        u0 = np.zeros(ids.size)
        task_draws = []
        s = self.reset_noise_scale
        for j, i in enumerate(ids):  # per vehicle, in the documented order of draws
            rng = self.rngs[i]
            if self.randomization:
                for k, v in self.randomization.sample(rng).items():
                    draws[k][j] = v
            if s > 0:
                alpha0[j] = rng.uniform(0.0, s * math.pi)
                u0[j] = rng.uniform(-0.1 * s, 0.1 * s)
            task_draws.append(self.task.draw(rng))
        sim = self.simulator
        sel = None if ids.size == self.num_envs and index is None else ids
        sim.set_coefficients(sel, c_s=draws["c_s"], v_e=draws["v_e"], c_tau=draws["c_tau"],
                             c_d=draws["c_d"], added_mass=draws["x_am"],
                             motor_time_constant=draws["motor_time_constant"])
        for k in draws:
            self.coefficients[k][ids] = draws[k]
        self.energy_constants = constants = self._energy_constants()
        self._energy_factors = energy_factors(constants, self.num_envs)
        for k in self.params:
            self.params[k][ids] = [d[k] for d in task_draws]
        self.vehicle.reset_simulator(sim, sel, ids, alpha0, u0)
        p0, R0 = self.vehicle.start_pose()
        for i, d in zip(ids, task_draws, strict=True):
            self.task.reset(int(i), d, p0, R0)
        self.steps[ids] = 0
        self.prev_action[ids] = self.vehicle.initial_actions(1)[0]
        self.command[ids] = self.crank_speed_range[0]
        self.extra_commands = tuple(np.zeros_like(c) for c in self.extra_commands) if index is None else tuple(
            _zeroed(c, ids) for c in self.extra_commands)
        self.last_thrust_mean[ids] = 0.0
        self.last_thrust[ids] = 0.0
        self.ejected[ids] = self.prototype.ejected_volume(sim.shell.eps[ids])
        self.unstable[ids] = False
        self.done[ids] = False
        for v in (self.jet_power, self.useful_power, self.drag_power, self.jet_energy,
                  self.electrical_power, self.electrical_energy):
            v[ids] = 0.0
        for v in self.reward_terms.values():
            v[ids] = 0.0
        if self.realism is not None:
            self._reset_realism(ids)

    def _reset_realism(self, ids: np.ndarray) -> None:
        """New realism episodes for vehicles ``ids`` (after the simulator's reset): their streams
        reseeded where a seed was given, their delay lines full of the resting command (what the
        vehicle did before the episode, not the first action), their first readings; the other
        vehicles' sensors, lines and currents stay as they are."""
        rt, sim = self.realism, self.simulator
        seeded = [i for i in ids.tolist() if self._realism_seeds[i] is not None]
        plain = [i for i in ids.tolist() if self._realism_seeds[i] is None]
        if seeded:
            rt.reset(seeded, seeds=[self._realism_seeds[i] for i in seeded], sim=sim)
            for i in seeded:
                self._realism_seeds[i] = None
        if plain:
            rt.reset(plain, sim=sim)
        rest = np.broadcast_to(self.vehicle.initial_actions(1)[0], self.prev_action.shape)
        rt.actuate(rest, ids)
        truth = rt.truth(sim, self.command, index=ids)
        self.readings[ids] = rt.observe(truth, sim.shell.time, index=ids)[ids] / self._reading_scales

    # -- stepping: N vehicles ------------------------------------------------------------------------
    def check_actions(self, actions) -> np.ndarray:
        """The actions checked (:func:`as_actions`) and clipped to [-1, 1], (N,) or (N, width)."""
        v = self.vehicle
        return v.check(np.clip(as_actions(actions, self.num_envs, v.action_width, v.action_names), -1.0, 1.0))

    def action_to_crank_speed(self, a):
        """Crank command (rad/s) of normalized crank actions ``a`` already clipped to [-1, 1]."""
        return self.vehicle.crank_speed(a)

    def step(self, actions):
        """One control step of every vehicle: (obs (N, n_obs) float32, rewards, terminated, truncated)."""
        a = self.check_actions(actions)
        self._info_cache = None
        vehicle, sim, rt = self.vehicle, self.simulator, self.realism
        if rt is not None:  # what the vehicle receives: the actions after the actuation path
            a = rt.actuate(a)
        omega, extra = vehicle.commands(a, self.num_envs)
        prev = self._state if self._state is not None else vehicle.state(sim)
        before = np.array(vehicle.pose(prev))  # read now, before the step (copies: an info may hold them)
        u_before = np.array(vehicle.surge_speed(prev))
        if rt is not None and rt.current is not None:  # the water over this interval, at each depth
            sim.set_current(rt.water(-sim.position[:, 2]))
        res = sim.step(omega, self.frame_skip, *extra)
        self.steps += 1
        self.command = omega
        self.extra_commands = extra
        thrust = res.thrust
        self.last_thrust = thrust[-1].copy()
        self.last_thrust_mean = thrust.sum(axis=0) / thrust.shape[0]
        self.ejected = np.array(res.end_ejected_volume, dtype=float)
        jet, self.useful_power, self.drag_power = interval_energy(res, u_before, self.energy_constants,
                                                                  self._energy_factors)
        step_energy = jet.sum(axis=0) * self.physics_dt
        self.jet_power = step_energy / self.control_dt
        self.jet_energy = self.jet_energy + step_energy
        if self._electric:
            e_el = res.electrical_power.sum(axis=0) * self.physics_dt
            self.electrical_power = e_el / self.control_dt
            self.electrical_energy = self.electrical_energy + e_el
        # this step's state, read lazily and kept until the simulator next changes (the infos and
        # the next step's "before" read it again)
        self._state = state = vehicle.state(sim)
        summary = StepSummary(control_dt=self.control_dt, action=a, previous_action=self.prev_action,
                              params=self.params, speed=res.hull_speed, u0=u_before, jet_power=jet,
                              physics_dt=self.physics_dt, interval=res, **vehicle.motion(before, state))
        reward, terms = self.task.reward(summary)
        done = self.task.finished()
        raw = self._columns(state)
        unstable = sim.unstable | ~np.isfinite(raw).all(axis=1)
        self.unstable = unstable
        self.done = np.zeros(self.num_envs, dtype=bool) if done is None else done & ~unstable
        reward = np.where(unstable, 0.0, reward)
        for k, v in terms.items():
            self.reward_terms[k] = np.where(unstable, 0.0, v)
        self.prev_action = a
        truncated = self.steps >= self.max_episode_steps
        if rt is not None:
            self.readings = rt.observe(rt.truth(sim, omega), sim.shell.time) / self._reading_scales
            raw = self._with_readings(raw)
        return finite_observation(raw), reward, unstable | self.done, truncated

    def _columns(self, state) -> np.ndarray:
        """The observation before the float32 cast and sanitizing, (N, n_obs) float64."""
        cols = self._observe(state, ARRAYS)
        cols += self.task.columns(state, self.params, ARRAYS)
        return np.stack(cols, axis=1)

    def _with_readings(self, exact: np.ndarray) -> np.ndarray:
        """The realism observation of the exact one: the task's entries (or all, keep_exact), then
        the scaled readings."""
        head = exact if self._keep_exact else exact[:, exact.shape[1] - self._n_task_obs:]
        return np.concatenate([head, self.readings], axis=1)

    def _current_state(self):
        """The vehicles' state now: the last step's (unchanged since), or read afresh."""
        if self._state is None:
            self._state = self.vehicle.state(self.simulator)
        return self._state

    def observations(self) -> np.ndarray:
        """The current observations (N, n_obs), float32, always finite."""
        raw = self._columns(self._current_state())
        return finite_observation(raw if self.realism is None else self._with_readings(raw))

    def _bookkeeping(self, s, copy) -> None:
        """The core's per-vehicle values the info entries read, into state ``s`` (``copy`` maps
        an (N,) array to what the info holds: a copy, or vehicle 0's Python value)."""
        s.thrust_mean = copy(self.last_thrust_mean)
        s.thrust_last = copy(self.last_thrust)
        s.ejected = copy(self.ejected)
        s.command = copy(self.command)
        s.unstable = copy(self.unstable)
        s.done = copy(self.done)
        s.jet_power = copy(self.jet_power)
        s.useful_power = copy(self.useful_power)
        s.drag_power = copy(self.drag_power)
        s.jet_energy = copy(self.jet_energy)
        s.electrical_power = copy(self.electrical_power)
        s.electrical_energy = copy(self.electrical_energy)
        s.v_max = self.prototype.v_max
        s.mass = self.prototype.mass

    def infos(self) -> dict[str, np.ndarray]:
        """Per-vehicle state (SI units) as arrays over vehicles; see the env's Info section."""
        s = self._current_state()  # fresh arrays: the info keeps this step's values
        self._bookkeeping(s, np.copy)
        s.nozzle_command = self.extra_commands[0].copy() if self.extra_commands else np.zeros((self.num_envs, 2))
        info = self._info(s, ARRAYS)
        info.update(self.task.infos(self.params))
        return info

    def step_infos(self) -> dict[str, np.ndarray]:
        """:meth:`infos` plus the last step's reward terms."""
        info = self.infos()
        for k, v in self.reward_terms.items():
            info[k] = np.array(v, dtype=float)
        return info

    # -- stepping: one vehicle on floats (the Gymnasium Env's hot path) --------------------------------
    def step_one(self, action):
        """:meth:`step` for N = 1 on Python floats, from the same tables (the vehicle's entries
        with :data:`~softjet_env.envs.vehicles.SCALARS`): (obs (n_obs,) float32, reward,
        terminated, truncated). Only where :attr:`scalar_path` (SoftJet-v0's vehicle on one MjData).

        The step's info is built from the same floats and kept for the next :meth:`info_one`.
        """
        if type(action) is np.ndarray and action.shape == (1,) and action.dtype.kind == "f":
            a = action.item(0)
            if not math.isfinite(a):
                as_actions(action, 1)  # raises with the message of the N-vehicle path
        else:
            a = float(as_actions(action, 1)[0])
        a = 1.0 if a > 1.0 else (-1.0 if a < -1.0 else a)
        vehicle, sim = self.vehicle, self.simulator
        self._state = None
        lo, hi = self.crank_speed_range
        omega = lo + 0.5 * (a + 1.0) * (hi - lo)  # vehicle.crank_speed on a float, inlined
        x0 = sim.x.item(0)
        u_before = sim.u.item(0)
        res = sim.step(omega, self.frame_skip)
        s = vehicle.state_one(sim)
        steps = self.steps.item(0) + 1
        self.steps[0] = steps
        self.command[0] = omega
        thrust = res.thrust
        s.thrust_last = thrust_last = thrust.item(-1)
        s.thrust_mean = thrust_mean = thrust.sum().item() / thrust.size
        s.ejected = ejected = res.end_ejected_volume.item()
        self.last_thrust[0] = thrust_last
        self.last_thrust_mean[0] = thrust_mean
        self.ejected[0] = ejected
        jet, useful, drag = interval_energy(res, u_before, self.energy_constants, self._energy_factors)
        jet = jet[:, 0]
        step_energy = jet.sum().item() * self.physics_dt
        s.jet_power = step_energy / self.control_dt
        s.jet_energy = self.jet_energy.item(0) + step_energy
        s.useful_power, s.drag_power = useful.item(0), drag.item(0)
        self.jet_power[0], self.useful_power[0], self.drag_power[0], self.jet_energy[0] = (
            s.jet_power, s.useful_power, s.drag_power, s.jet_energy)
        if self._electric:
            e_el = res.electrical_power.sum().item() * self.physics_dt
            self.electrical_power[0] = e_el / self.control_dt
            self.electrical_energy[0] += e_el
        params = {k: v.item(0) for k, v in self.params.items()} if self.params else {}
        reward, terms = self.task.reward(StepSummary(s.x - x0, self.control_dt, a, self.prev_action.item(0), params,
                                                     res.hull_speed[:, 0], u_before, jet, self.physics_dt,
                                                     interval=res))
        raw = self._observe(s, SCALARS)
        if self._task_observes:
            raw += self.task.columns(s, params, SCALARS)
        check = self._is_unstable_one
        unstable = (check() if check is not None else bool(sim.unstable[0])) or not all(map(math.isfinite, raw))
        self.unstable[0] = unstable
        done = self.task.finished() if self._task_finishes else None
        self.done[0] = done = done is not None and bool(done[0]) and not unstable
        if unstable:
            reward = 0.0
            terms = dict.fromkeys(terms, 0.0)
            raw = [v if math.isfinite(v) else 0.0 for v in raw]
        rt = self.reward_terms
        for k, v in terms.items():
            rt[k][0] = v
        self.prev_action[0] = a
        obs = np.array(raw, dtype=np.float32)
        if unstable and not np.isfinite(obs).all():  # finite float64 beyond float32's range
            obs = np.nan_to_num(obs, nan=0.0, posinf=0.0, neginf=0.0)
        s.command, s.unstable, s.done = omega, unstable, done
        info = self._info_one(s, params)
        info.update(terms)
        self._info_cache = info
        return obs, float(reward), unstable or done, steps >= self.max_episode_steps

    def _crank_one(self) -> tuple[float, float, float, float, float, bool]:
        """Vehicle 0's (alpha rad, eps m, d eps/dt m/s, eps_max m, crank speed rad/s, taut) as floats.

        The scalar twins of ``Actuator.crank_speed`` and ``Actuator.taut`` (numpy on a one-element
        array costs ~1 us a call); tests/test_env.py holds them equal over random states.
        """
        return self.simulator.shell.one()  # the actuator's rules under its readings

    def _info_one(self, s, params) -> dict[str, Any]:
        """Vehicle 0's info from the float state ``s`` (the info table with SCALARS)."""
        shell = self.simulator.shell
        s.pulses, s.idle_time = shell.counters_one()
        s.stroke_ratio = shell.stroke_ratio_one()
        s.time = self.simulator.time.item(0)
        s.distance = s.x
        s.v_max = self.prototype.v_max
        s.mass = self.prototype.mass
        if self._electric:
            s.electrical_power = self.electrical_power.item(0)
            s.electrical_energy = self.electrical_energy.item(0)
        info = self._info(s, SCALARS)
        if self._task_reports:
            info.update(self.task.infos(params))
        return info

    def info_one(self, with_terms: bool = True) -> dict[str, Any]:
        """:meth:`infos` of vehicle 0 as Python scalars (plus the reward terms after a step)."""
        cached, self._info_cache = self._info_cache, None
        if cached is not None and with_terms:
            return cached
        if not self.scalar_path:
            return _first(self.step_infos() if with_terms else self.infos())
        s = self.vehicle.state_one(self.simulator)
        self._bookkeeping(s, lambda v: v.item(0))
        info = self._info_one(s, {k: v.item(0) for k, v in self.params.items()})
        if with_terms:
            for k, v in self.reward_terms.items():
                info[k] = v.item(0)
        return info


def _zeroed(c: np.ndarray, ids) -> np.ndarray:
    c = c.copy()
    c[ids] = 0.0
    return c


def _first(info: dict[str, np.ndarray]) -> dict[str, Any]:
    """Vehicle 0's info: scalars as Python numbers, vectors as arrays."""
    return {k: (v[0].item() if np.ndim(v[0]) == 0 else v[0].copy()) for k, v in info.items()}


__all__ = ["TIMING_ATTRIBUTES", "EnvCore", "as_actions", "check_reset_options", "copy_timing", "energy_factors",
           "finite_observation", "interval_energy", "make_simulator"]
