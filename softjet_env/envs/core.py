"""The one environment core of SoftJet-v0, over any simulator (:mod:`softjet_env.sim.protocol`).

:class:`EnvCore` holds N vehicles and everything an environment adds to the physics: the action
mapping and its checks, the observation, the task's reward, the info, resets with domain
randomization and reset noise, seeding per vehicle, the episode limit and termination on an
unstable state. It has no auto-reset: the adapters (:mod:`~softjet_env.envs.gym_env` for
Gymnasium's Env, :mod:`~softjet_env.envs.vector_env` for its VectorEnv, ``softjet_env.rl.sb3_vec_env``
for stable-baselines3) choose the semantics.

One control step, from action to observation:
1. the normalized actions (N,) are checked (real, finite, one per vehicle) and clipped to [-1, 1];
2. mapped linearly onto ``crank_speed_range``: omega_c = lo + (a + 1) (hi - lo) / 2 (rad/s);
3. ``simulator.step(omega_c, frame_skip)``: the actuator advances the shells over the interval
   (eqs 6-8, 10-13) and the hull integrates eq 9 under the per-step thrust and mass;
4. the energy of the interval (docs/ENERGY.md) from its per-step flow, thrust and hull speed:
   mean jet, useful and drag powers (:func:`interval_energy`), the episode's jet energy so far;
5. the task scores the step from the progress dx, the action change, its episode parameters and
   (``efficient_cruise``) the interval's per-step speeds and jet power;
6. the observation is read from the actuator's and the hull's state (:data:`VEHICLE_OBSERVATION`
   plus the task's entries); a MuJoCo warning or any non-finite value makes the step ``unstable``:
   reward 0, ``terminated``, zeros in place of non-finite observation entries;
7. ``truncated`` once ``max_episode_steps`` control steps have run.

Vehicle i draws its episode parameters from its own generator, in the order coefficients (domain
randomization), initial crank angle and speed (reset noise), task parameters; so vehicle i of a
batch seeded with ``s`` follows a single environment reset with ``s + i``.

For N = 1 the Gymnasium Env calls :meth:`step_one`, the same arithmetic on Python floats (a numpy
call on a one-element array costs about a microsecond); tests/test_env.py holds it equal to
:meth:`step`.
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
from ..sim import backends
from ..sim.protocol import ShellState, Simulator
from .config import EnvConfig
from .randomization import nominal_values
from .tasks import SPEED_SCALE, VEHICLE_OBSERVATION, StepSummary, make_task

_REAL_KINDS = "iuf"
_NUMBERS = (float, int)  # the exact types of a jet constant the compiled energy sums take as is  # numpy dtype kinds a crank command may have (no bool, complex, str, object)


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


def shell_columns(shell: ShellState, w_max: float) -> list[np.ndarray]:
    """The shell and crank observation entries (N,) each, rows 1-6 of :data:`VEHICLE_OBSERVATION`,
    from the simulator's read-only shell state: eps / eps_max, (d eps/dt) / (eps_max w_max),
    sin alpha, cos alpha, crank speed / w_max, taut."""
    eps_scale = shell.eps_max
    alpha = shell.alpha
    return [shell.eps / eps_scale, shell.eps_rate / (eps_scale * w_max), np.sin(alpha), np.cos(alpha),
            shell.crank_speed / w_max, shell.taut.astype(np.float64)]


def finite_observation(raw: np.ndarray) -> np.ndarray:
    """``raw`` observations as float32 with non-finite entries (an unstable, terminated vehicle)
    replaced by 0: never a NaN in an observation."""
    obs = raw.astype(np.float32)
    if not np.isfinite(obs).all():
        obs = np.nan_to_num(obs, nan=0.0, posinf=0.0, neginf=0.0)
    return obs


def interval_energy(res: IntervalResult, u_before, constants: en.EnergyConstants):
    """The energy of one control interval (docs/ENERGY.md section 1), N vehicles at once.

    ``res`` holds the interval's per-step flow and thrust (held over each step) and ``hull_speed``
    U at the step ends, (n_steps, N); ``u_before`` (N,) is U before the first step. Returns
    (per-step jet power (n_steps, N) W, mean useful power (N,) W, mean drag power (N,) W): the
    jet power is :func:`~softjet_env.physics.energy.jet_power`, the useful power tau U and the
    drag power k |U|^3 are the trapezoids of the step-end speeds, as
    :func:`~softjet_env.physics.energy.step_powers` takes them (tests/test_energy_env.py holds
    them equal), written as sums to keep the control step cheap.
    """
    u = res.hull_speed
    thrust = res.thrust
    if compiled.enabled() and compiled.JIT:  # (JIT off: the jet's kernel is plain Python)
        factors = _energy_factors(constants, thrust.shape[1])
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


def _energy_factors(constants: en.EnergyConstants, n: int):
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
    """The simulator for ``config`` on the backend ``config.backend`` names (sim/backends.py); None:
    ``"batch"`` where ``batched`` (the vector environments), ``"mujoco"`` where not, else by N."""
    backend = config.backend
    if backend is None and batched is not None:
        backend = "batch" if batched else "mujoco"
    return backends.make_simulator(config.loaded_prototype, num_envs, backend=backend, kind="surge",
                                   physics_dt=config.physics_dt, motor_time_constant=config.motor_time_constant,
                                   nthread=nthread, added_mass_law=config.added_mass, **config.readings)


class EnvCore:
    """N SoftJet-v0 vehicles over one simulator; no auto-reset (the adapters choose the semantics)."""

    def __init__(self, config: EnvConfig, simulator: Simulator | None = None, *, num_envs: int = 1,
                 nthread: int | None = None, batched: bool | None = None):
        self.config = config
        self.prototype = config.loaded_prototype
        self.task = make_task(config)
        self.randomization = config.randomization
        self.simulator = simulator if simulator is not None else make_simulator(
            config, num_envs, nthread=nthread, batched=batched)
        self.num_envs = n = self.simulator.n
        # MujocoSimulator's scalar form of ``unstable``, for step_one
        self._is_unstable_one = getattr(self.simulator, "is_unstable", None)
        self._info_cache: dict[str, Any] | None = None  # step_one's info, for the info_one after it
        self.frame_skip = config.frame_skip
        self.control_dt = config.control_dt
        self.physics_dt = config.physics_dt
        self.crank_speed_range = config.crank_speed_range
        self.episode_seconds = config.episode_seconds
        self.max_episode_steps = config.max_episode_steps
        self.reset_noise_scale = config.reset_noise_scale
        self.motor_time_constant = config.motor_time_constant
        self.observation_entries = VEHICLE_OBSERVATION + self.task.observation_entries
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.single_observation_space = spaces.Box(-np.inf, np.inf, shape=(len(self.observation_entries),),
                                                   dtype=np.float32)
        self.rngs = [seeding.np_random(None)[0] for _ in range(n)]
        self.steps = np.zeros(n, dtype=np.int64)
        self.prev_action = np.full(n, -1.0)
        self.command = np.full(n, self.crank_speed_range[0])
        self.params = {k: np.zeros(n) for k in self.task.parameters}
        self.last_thrust_mean = np.zeros(n)
        self.last_thrust = np.zeros(n)
        self.ejected = np.zeros(n)
        self.unstable = np.zeros(n, dtype=bool)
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
        self.energy_constants = self._energy_constants()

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
        """Seed vehicle i's generator with exactly ``seed``, as a single env's reset(seed=seed)."""
        self.rngs[i] = seeding.np_random(None if seed is None else int(seed))[0]

    def reset(self, index=None) -> None:
        """Start new episodes for vehicles ``index`` (all by default), drawing from their generators."""
        ids = np.arange(self.num_envs) if index is None else np.asarray(index, dtype=np.int64).reshape(-1)
        if ids.size == 0:
            return
        self._info_cache = None
        nominal = nominal_values(self.prototype, self.motor_time_constant)
        draws = {k: np.full(ids.size, v) for k, v in nominal.items()}
        alpha0 = np.zeros(ids.size)
        u0 = np.zeros(ids.size)
        params = {k: np.zeros(ids.size) for k in self.task.parameters}
        s = self.reset_noise_scale
        for j, i in enumerate(ids):  # per vehicle, in the documented order of draws
            rng = self.rngs[i]
            if self.randomization:
                for k, v in self.randomization.sample(rng).items():
                    draws[k][j] = v
            if s > 0:
                alpha0[j] = rng.uniform(0.0, s * math.pi)
                u0[j] = rng.uniform(-0.1 * s, 0.1 * s)
            for k, v in self.task.draw(rng).items():
                params[k][j] = v
        sim = self.simulator
        sel = None if ids.size == self.num_envs and index is None else ids
        sim.set_coefficients(sel, c_s=draws["c_s"], v_e=draws["v_e"], c_tau=draws["c_tau"],
                             c_d=draws["c_d"], added_mass=draws["x_am"],
                             motor_time_constant=draws["motor_time_constant"])
        for k in draws:
            self.coefficients[k][ids] = draws[k]
        self.energy_constants = self._energy_constants()
        for k in params:
            self.params[k][ids] = params[k]
        sim.reset(sel, alpha0=alpha0, u0=u0)
        self.steps[ids] = 0
        self.prev_action[ids] = -1.0
        self.command[ids] = self.crank_speed_range[0]
        self.last_thrust_mean[ids] = 0.0
        self.last_thrust[ids] = 0.0
        self.ejected[ids] = self.prototype.ejected_volume(sim.shell.eps[ids])
        self.unstable[ids] = False
        for v in (self.jet_power, self.useful_power, self.drag_power, self.jet_energy,
                  self.electrical_power, self.electrical_energy):
            v[ids] = 0.0
        for v in self.reward_terms.values():
            v[ids] = 0.0

    # -- stepping: N vehicles ------------------------------------------------------------------------
    def check_actions(self, actions) -> np.ndarray:
        """The actions checked (:func:`as_actions`) and clipped to [-1, 1]."""
        return np.clip(as_actions(actions, self.num_envs), -1.0, 1.0)

    def action_to_crank_speed(self, a):
        """Crank command (rad/s) of normalized actions ``a`` already clipped to [-1, 1]."""
        lo, hi = self.crank_speed_range
        return lo + 0.5 * (a + 1.0) * (hi - lo)

    def step(self, actions):
        """One control step of every vehicle: (obs (N, n_obs) float32, rewards, terminated, truncated)."""
        a = self.check_actions(actions)
        self._info_cache = None
        omega = self.action_to_crank_speed(a)
        sim = self.simulator
        x0 = sim.x.copy()
        u_before = sim.u.copy()
        res = sim.step(omega, self.frame_skip)
        x1 = sim.x
        self.steps += 1
        self.command = omega
        thrust = res.thrust
        self.last_thrust = thrust[-1].copy()
        self.last_thrust_mean = thrust.sum(axis=0) / thrust.shape[0]
        self.ejected = np.array(res.end_ejected_volume, dtype=float)
        jet, self.useful_power, self.drag_power = interval_energy(res, u_before, self.energy_constants)
        step_energy = jet.sum(axis=0) * self.physics_dt
        self.jet_power = step_energy / self.control_dt
        self.jet_energy = self.jet_energy + step_energy
        if self._electric:
            e_el = res.electrical_power.sum(axis=0) * self.physics_dt
            self.electrical_power = e_el / self.control_dt
            self.electrical_energy = self.electrical_energy + e_el
        reward, terms = self.task.reward(StepSummary(x1 - x0, self.control_dt, a, self.prev_action, self.params,
                                                     res.hull_speed, u_before, jet, self.physics_dt))
        raw = self._columns()
        unstable = sim.unstable | ~np.isfinite(raw).all(axis=1)
        self.unstable = unstable
        reward = np.where(unstable, 0.0, reward)
        for k, v in terms.items():
            self.reward_terms[k] = np.where(unstable, 0.0, v)
        self.prev_action = a
        truncated = self.steps >= self.max_episode_steps
        return finite_observation(raw), reward, unstable.copy(), truncated

    def _columns(self) -> np.ndarray:
        """The observation before the float32 cast and sanitizing, (N, n_obs) float64."""
        cols = [self.simulator.u / SPEED_SCALE, *shell_columns(self.simulator.shell, self.crank_speed_range[1])]
        for k, scale in self.task.parameters.items():
            cols.append(self.params[k] / scale)
        return np.stack(cols, axis=1)

    def observations(self) -> np.ndarray:
        """The current observations (N, n_obs), float32, always finite."""
        return finite_observation(self._columns())

    def infos(self) -> dict[str, np.ndarray]:
        """Per-vehicle state (SI units) as arrays (N,); see SoftJetEnv's Info section."""
        shell = self.simulator.shell  # fresh arrays: the info keeps this step's values
        sim = self.simulator
        info = {
            "x_position": sim.x.copy(),
            "x_velocity": sim.u.copy(),
            "thrust": self.last_thrust_mean.copy(),
            "thrust_last": self.last_thrust.copy(),
            "ejected_volume": self.ejected.copy(),
            "water_volume": self.prototype.v_max - self.ejected,
            "shell_contraction": shell.eps,
            "crank_speed": shell.crank_speed,
            "crank_command": np.array(self.command, dtype=float),
            "crank_angle": shell.alpha,
            "cable_taut": shell.taut,
            "pulses": shell.pulses,
            "stroke_ratio": shell.stroke_ratio,
            "idle_time": shell.idle_time,
            "time": np.array(sim.time, dtype=float),
            "unstable": self.unstable.copy(),
            "jet_power": self.jet_power.copy(),
            "useful_power": self.useful_power.copy(),
            "drag_power": self.drag_power.copy(),
            "jet_energy": self.jet_energy.copy(),
            "cost_of_transport": en.cost_of_transport(self.jet_energy, self.prototype.mass, sim.x),
        }
        if self._electric:
            info["electrical_power"] = self.electrical_power.copy()
            info["electrical_energy"] = self.electrical_energy.copy()
        for k in self.task.parameters:
            info[k] = self.params[k].copy()
        return info

    def step_infos(self) -> dict[str, np.ndarray]:
        """:meth:`infos` plus the last step's reward terms."""
        info = self.infos()
        for k, v in self.reward_terms.items():
            info[k] = np.array(v, dtype=float)
        return info

    # -- stepping: one vehicle on floats (the Gymnasium Env's hot path) --------------------------------
    def step_one(self, action):
        """:meth:`step` for N = 1 on Python floats: (obs (n_obs,) float32, reward, terminated, truncated).

        The step's info is built from the same floats and kept for the next :meth:`info_one`.
        """
        if type(action) is np.ndarray and action.shape == (1,) and action.dtype.kind == "f":
            a = action.item(0)
            if not math.isfinite(a):
                as_actions(action, 1)  # raises with the message of the N-vehicle path
        else:
            a = float(as_actions(action, 1)[0])
        a = 1.0 if a > 1.0 else (-1.0 if a < -1.0 else a)
        lo, hi = self.crank_speed_range
        omega = lo + 0.5 * (a + 1.0) * (hi - lo)
        sim = self.simulator
        x0 = sim.x.item(0)
        u_before = sim.u.item(0)
        res = sim.step(omega, self.frame_skip)
        x1 = sim.x.item(0)
        u1 = sim.u.item(0)
        steps = self.steps.item(0) + 1
        self.steps[0] = steps
        self.command[0] = omega
        thrust = res.thrust
        thrust_last = thrust.item(-1)
        thrust_mean = thrust.sum().item() / thrust.size
        ejected = res.end_ejected_volume.item()
        self.last_thrust[0] = thrust_last
        self.last_thrust_mean[0] = thrust_mean
        self.ejected[0] = ejected
        jet, useful, drag = interval_energy(res, u_before, self.energy_constants)
        jet = jet[:, 0]
        step_energy = jet.sum().item() * self.physics_dt
        jet_power = step_energy / self.control_dt
        jet_energy = self.jet_energy.item(0) + step_energy
        energy = (jet_power, useful.item(0), drag.item(0), jet_energy)
        self.jet_power[0], self.useful_power[0], self.drag_power[0], self.jet_energy[0] = energy
        if self._electric:
            e_el = res.electrical_power.sum().item() * self.physics_dt
            self.electrical_power[0] = e_el / self.control_dt
            self.electrical_energy[0] += e_el
        params = {k: v.item(0) for k, v in self.params.items()} if self.params else {}
        reward, terms = self.task.reward(StepSummary(x1 - x0, self.control_dt, a, self.prev_action.item(0), params,
                                                     res.hull_speed[:, 0], u_before, jet, self.physics_dt))
        crank = self._crank_one()
        raw = self._columns_from(u1, crank, params)
        check = self._is_unstable_one
        unstable = (check() if check is not None else bool(sim.unstable[0])) or not all(map(math.isfinite, raw))
        self.unstable[0] = unstable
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
        info = self._info_from(x1, u1, thrust_mean, thrust_last, ejected, omega, crank, unstable, params, energy)
        info.update(terms)
        self._info_cache = info
        return obs, float(reward), unstable, steps >= self.max_episode_steps

    def _crank_one(self) -> tuple[float, float, float, float, float, bool]:
        """Vehicle 0's (alpha rad, eps m, d eps/dt m/s, eps_max m, crank speed rad/s, taut) as floats.

        The scalar twins of ``Actuator.crank_speed`` and ``Actuator.taut`` (numpy on a one-element
        array costs ~1 us a call); tests/test_env.py holds them equal over random states.
        """
        return self.simulator.shell.one()  # the actuator's rules under its readings

    def _columns_from(self, u, crank, params) -> list[float]:
        alpha, eps, rate, eps_max, crank_speed, taut = crank
        w_max = self.crank_speed_range[1]
        raw = [u / SPEED_SCALE, eps / eps_max, rate / (eps_max * w_max),
               math.sin(alpha), math.cos(alpha), crank_speed / w_max, 1.0 if taut else 0.0]
        for k, scale in self.task.parameters.items():
            raw.append(params[k] / scale)
        return raw

    def _columns_one(self) -> list[float]:
        params = {k: v.item(0) for k, v in self.params.items()}
        return self._columns_from(self.simulator.u.item(0), self._crank_one(), params)

    def _info_from(self, x, u, thrust_mean, thrust_last, ejected, command, crank, unstable, params,
                   energy) -> dict[str, Any]:
        pulses, idle_time = self.simulator.shell.counters_one()
        alpha, eps, _, _, crank_speed, taut = crank
        info = {
            "x_position": x,
            "x_velocity": u,
            "thrust": thrust_mean,
            "thrust_last": thrust_last,
            "ejected_volume": ejected,
            "water_volume": self.prototype.v_max - ejected,
            "shell_contraction": eps,
            "crank_speed": crank_speed,
            "crank_command": command,
            "crank_angle": alpha,
            "cable_taut": taut,
            "pulses": pulses,
            "stroke_ratio": self.simulator.shell.stroke_ratio_one(),
            "idle_time": idle_time,
            "time": self.simulator.time.item(0),
            "unstable": unstable,
            "jet_power": energy[0],
            "useful_power": energy[1],
            "drag_power": energy[2],
            "jet_energy": energy[3],
            # energy.cost_of_transport on floats (a numpy call costs ~10 us here; tests hold them equal)
            "cost_of_transport": energy[3] / (self.prototype.mass * x) if x > 0.0 else math.inf,
        }
        if self._electric:
            info["electrical_power"] = self.electrical_power.item(0)
            info["electrical_energy"] = self.electrical_energy.item(0)
        info.update(params)
        return info

    def info_one(self, with_terms: bool = True) -> dict[str, Any]:
        """:meth:`infos` of vehicle 0 as Python scalars (plus the reward terms after a step)."""
        cached, self._info_cache = self._info_cache, None
        if cached is not None and with_terms:
            return cached
        sim = self.simulator
        info = self._info_from(
            sim.x.item(0), sim.u.item(0), self.last_thrust_mean.item(0), self.last_thrust.item(0),
            self.ejected.item(0), self.command.item(0), self._crank_one(), self.unstable.item(0),
            {k: v.item(0) for k, v in self.params.items()},
            (self.jet_power.item(0), self.useful_power.item(0), self.drag_power.item(0), self.jet_energy.item(0)))
        if with_terms:
            for k, v in self.reward_terms.items():
                info[k] = v.item(0)
        return info


__all__ = ["EnvCore", "as_actions", "check_reset_options", "make_simulator", "shell_columns"]
