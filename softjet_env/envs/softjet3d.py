"""SoftJet3D-v0: the soft pulsed-jet vehicle free in six DOF, steered by its nozzle.

The same shape as SoftJet-v0: the options are a :class:`SoftJet3DConfig` (an
:class:`~softjet_env.envs.config.EnvConfig` with the 3-D options; unknown keywords raise), the
logic is one :class:`Core3D` of N vehicles over :class:`~softjet_env.sim.free_body.FreeBodyPhysics`
(N = 1) or :class:`~softjet_env.sim.free_body.FreeBodyBatch`, and thin adapters: the Gymnasium Env
:class:`SoftJet3DEnv` and the VectorEnv :class:`SoftJet3DVectorEnv` (the auto-reset logic of
:class:`~softjet_env.envs.vector_env.SoftJetVectorEnv`). The physics is docs/MODEL_6DOF.md; the
tasks are :mod:`softjet_env.envs.tasks3d`. Seeding, the order of draws and the action checks are
SoftJet-v0's (:mod:`softjet_env.envs.core`).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding

from .. import limits
from ..errors import ParameterError
from ..physics.free_hull import FreeHull
from ..sim import backends
from .adapter import CoreEnvAdapter
from .config import EnvConfig, VectorEnvConfig, check_integer, check_pair
from .core import EnvCore, as_actions, check_reset_options, finite_observation, shell_columns
from .randomization import nominal_values
from .rendering import check_camera
from .tasks import SPEED_SCALE, ObservationEntry
from .tasks3d import TASKS3D, Step3D
from .vector_env import SoftJetVectorEnv

ACTION_NAMES = "crank command, nozzle pitch command, nozzle yaw command"

#: The vehicle's own observation entries (before the task's).
VEHICLE_OBSERVATION_3D: tuple[ObservationEntry, ...] = (
    ObservationEntry("u", "velocity of O, body x (surge)", "/ 0.1", "m/s"),
    ObservationEntry("v", "velocity of O, body y (sway)", "/ 0.1", "m/s"),
    ObservationEntry("w", "velocity of O, body z (heave)", "/ 0.1", "m/s"),
    ObservationEntry("p", "angular velocity, body x (roll rate)", "-", "rad/s"),
    ObservationEntry("q", "angular velocity, body y (pitch rate)", "-", "rad/s"),
    ObservationEntry("r", "angular velocity, body z (yaw rate)", "-", "rad/s"),
    ObservationEntry("gravity_x", "gravity direction in body axes, x", "-", "-"),
    ObservationEntry("gravity_y", "gravity direction in body axes, y", "-", "-"),
    ObservationEntry("gravity_z", "gravity direction in body axes, z", "-", "-"),
    ObservationEntry("depth", "depth of O, -z", "-", "m"),
    ObservationEntry("shell_contraction", "shell contraction eps", "/ eps_max (C_s 2 l)", "m"),
    ObservationEntry("shell_contraction_rate", "contraction rate d eps / dt", "/ (eps_max * max crank speed)", "m/s"),
    ObservationEntry("sin_crank_angle", "sin of the crank angle alpha", "-", "-"),
    ObservationEntry("cos_crank_angle", "cos of the crank angle alpha", "-", "-"),
    ObservationEntry("crank_speed", "actual crank speed (C_tau omega if loaded)", "/ max crank speed", "rad/s"),
    ObservationEntry("cable_taut", "cable taut (1) or slack (0)", "-", "-"),
    ObservationEntry("nozzle_pitch", "nozzle pitch angle", "/ nozzle limit", "rad"),
    ObservationEntry("nozzle_yaw", "nozzle yaw angle", "/ nozzle limit", "rad"),
)


def _nonneg(key: str, value, unit: str, *, positive: bool = False, upper: float = math.inf) -> float:
    ok = not isinstance(value, bool) and isinstance(value, (int, float, np.floating, np.integer))
    v = float(value) if ok else math.nan
    if not (math.isfinite(v) and (v > 0 if positive else v >= 0) and v <= upper):
        rel = "> 0" if positive else ">= 0"
        up = f" and <= {upper:g}" if math.isfinite(upper) else ""
        raise ParameterError(key, f"must be a finite number {rel}{up} ({unit}), got {value!r}")
    return v


@dataclasses.dataclass(frozen=True)
class SoftJet3DConfig(EnvConfig):
    """Every option of SoftJet3D-v0 (SI units), validated at construction.

    SoftJet-v0's options (except ``target_speed_range``, which no 3-D task uses) plus those of the
    free body and the 3-D tasks; see the Arguments table of :class:`SoftJet3DEnv`.
    """

    task: str = "waypoint"
    episode_seconds: float = 40.0
    steerable_nozzle: bool | None = None
    current: tuple[float, float, float] = (0.0, 0.0, 0.0)
    cb_offset: float | None = None
    thrust_line_height: float | None = None
    start_depth: float = 1.0
    waypoint_count: int = 3
    waypoint_distance_range: tuple[float, float] = (0.4, 0.7)
    waypoint_angle: float = math.pi / 4
    waypoint_radius: float = 0.15
    waypoint_bonus: float = 10.0
    waypoint_time_cost: float = 0.0
    heading_range: float = math.pi / 2
    depth_range: float = 0.3

    _HIDDEN = ("target_speed_range",)
    backend_kind: ClassVar[str] = "6dof"

    @classmethod
    def task_registry(cls) -> dict:
        return TASKS3D

    @classmethod
    def option_names(cls) -> tuple[str, ...]:
        return tuple(n for n in super().option_names() if n not in cls._HIDDEN)

    def to_kwargs(self) -> dict[str, Any]:
        kw = super().to_kwargs()
        for k in self._HIDDEN:
            kw.pop(k, None)
        return kw

    def __post_init__(self):
        super().__post_init__()
        set_ = object.__setattr__
        if self.steerable_nozzle is not None and not isinstance(self.steerable_nozzle, (bool, np.bool_)):
            raise ParameterError("steerable_nozzle", f"must be True, False or None, got {self.steerable_nozzle!r}")
        set_(self, "current", limits.check_current("current", self.current))
        if self.cb_offset is not None:
            set_(self, "cb_offset", _nonneg("cb_offset", self.cb_offset, "m", upper=0.1))
        if self.thrust_line_height is not None:
            z = self.thrust_line_height
            ok = not isinstance(z, bool) and isinstance(z, (int, float, np.floating, np.integer))
            if not (ok and math.isfinite(z) and abs(z) <= 0.1):
                raise ParameterError("thrust_line_height", f"must be a finite number in [-0.1, 0.1] (m), got {z!r}")
            set_(self, "thrust_line_height", float(z))
        set_(self, "start_depth", _nonneg("start_depth", self.start_depth, "m", upper=1e3))
        set_(self, "waypoint_count", check_integer("waypoint_count", self.waypoint_count, 1, 1000))
        lo, hi = check_pair("waypoint_distance_range", self.waypoint_distance_range, "m")
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo <= hi <= 100):
            raise ParameterError("waypoint_distance_range",
                                 f"expected (low, high) m with 0 < low <= high <= 100, got {self.waypoint_distance_range!r}")
        set_(self, "waypoint_distance_range", (lo, hi))
        set_(self, "waypoint_angle", _nonneg("waypoint_angle", self.waypoint_angle, "rad", upper=math.pi))
        set_(self, "waypoint_radius", _nonneg("waypoint_radius", self.waypoint_radius, "m", positive=True, upper=100))
        set_(self, "waypoint_bonus", _nonneg("waypoint_bonus", self.waypoint_bonus, "reward units"))
        set_(self, "waypoint_time_cost", _nonneg("waypoint_time_cost", self.waypoint_time_cost,
                                                 "reward units per second", upper=1e3))
        set_(self, "heading_range", _nonneg("heading_range", self.heading_range, "rad", upper=math.pi))
        set_(self, "depth_range", _nonneg("depth_range", self.depth_range, "m", upper=1e3))
        p = self.loaded_prototype
        # the env's default is a steerable nozzle, unless the prototype file says otherwise
        steer = p.free_hull.get("steerable_nozzle", True) if self.steerable_nozzle is None else self.steerable_nozzle
        hull = FreeHull.from_prototype(p, cb_offset=self.cb_offset, steerable_nozzle=bool(steer),
                                       thrust_line_height=self.thrust_line_height, added_mass_law=self.added_mass)
        set_(self, "_hull", hull)

    @property
    def hull(self) -> FreeHull:
        """The free hull of the prototype with these options (nominal coefficients)."""
        return self._hull  # type: ignore[attr-defined]


@dataclasses.dataclass(frozen=True)
class SoftJet3DVectorConfig(SoftJet3DConfig, VectorEnvConfig):
    """SoftJet3D-v0's options plus the vector adapters' (``num_envs``, ``nthread``, ...)."""

    render_modes = ("rgb_array",)

    def single(self) -> SoftJet3DConfig:
        kw = {k: getattr(self, k) for k in SoftJet3DConfig.option_names()}
        return SoftJet3DConfig(**kw)


def make_free_simulator(config: SoftJet3DConfig, num_envs: int = 1, *, nthread: int | None = None,
                        batched: bool | None = None):
    """The free-body simulator for ``config`` on ``config.backend`` (sim/backends.py, kind "6dof");
    None: ``"batch"`` where ``batched``, ``"mujoco"`` where not, else by N."""
    backend = config.backend
    if backend is None and batched is not None:
        backend = "batch" if batched else "mujoco"
    return backends.make_simulator(config.loaded_prototype, num_envs, backend=backend, kind="6dof",
                                   physics_dt=config.physics_dt, motor_time_constant=config.motor_time_constant,
                                   hull=config.hull, current=config.current, nthread=nthread, **config.readings)


class Core3D:
    """N SoftJet3D-v0 vehicles over one free-body simulator; no auto-reset (the adapters choose).

    One control step: the actions (N, 3) are checked (:func:`~softjet_env.envs.core.as_actions`)
    and clipped to [-1, 1]; a[:, 0] maps onto ``crank_speed_range`` as in SoftJet-v0, a[:, 1:3]
    times the nozzle limit are the servo's (pitch, yaw) commands (rad; zero, whatever the action,
    for a fixed nozzle); the simulator advances ``frame_skip`` physics steps; the task scores the
    step; a MuJoCo bad-state warning or a non-finite value makes it ``unstable`` (reward 0,
    terminated, zeros in place of non-finite observation entries).
    """

    def __init__(self, config: SoftJet3DConfig, *, num_envs: int = 1, nthread: int | None = None,
                 batched: bool | None = None):
        self.config = config
        self.prototype = config.loaded_prototype
        self.simulator = make_free_simulator(config, num_envs, nthread=nthread, batched=batched)
        self.batched = hasattr(self.simulator, "batch")
        self.num_envs = n = self.simulator.n
        self.task = TASKS3D[config.task](config, n)
        self.randomization = config.randomization
        self.frame_skip = config.frame_skip
        self.control_dt = config.control_dt
        self.crank_speed_range = config.crank_speed_range
        self.max_episode_steps = config.max_episode_steps
        self.reset_noise_scale = config.reset_noise_scale
        self.motor_time_constant = config.motor_time_constant
        self.steerable = config.hull.steerable_nozzle
        self.nozzle_limit = config.hull.nozzle_limit
        self.start = np.array([0.0, 0.0, -config.start_depth])
        self.observation_entries = VEHICLE_OBSERVATION_3D + self.task.observation_entries
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
        self.single_observation_space = spaces.Box(-np.inf, np.inf, shape=(len(self.observation_entries),),
                                                   dtype=np.float32)
        self.rngs = [seeding.np_random(None)[0] for _ in range(n)]
        self.steps = np.zeros(n, dtype=np.int64)
        self.prev_action = np.tile([-1.0, 0.0, 0.0], (n, 1))
        self.command = np.full(n, self.crank_speed_range[0])
        self.nozzle_command = np.zeros((n, 2))
        self.last_thrust_mean = np.zeros(n)
        self.unstable = np.zeros(n, dtype=bool)
        self.done = np.zeros(n, dtype=bool)
        self.reward_terms = {k: np.zeros(n) for k in self.task.reward_terms}
        self.coefficients = {k: np.full(n, v) for k, v in
                             nominal_values(self.prototype, self.motor_time_constant).items()}

    # -- seeding and episodes (SoftJet-v0's rules) ------------------------------------------------
    def seed(self, seed: int | None, index=None) -> None:
        for i in (range(self.num_envs) if index is None else index):
            self.seed_vehicle(int(i), None if seed is None else int(seed) + int(i))

    def seed_vehicle(self, i: int, seed: int | None) -> None:
        self.rngs[i] = seeding.np_random(None if seed is None else int(seed))[0]

    def reset(self, index=None) -> None:
        """New episodes for vehicles ``index`` (all by default); draws per vehicle in the order
        coefficients, reset noise (crank angle, surge speed), task parameters."""
        ids = np.arange(self.num_envs) if index is None else np.asarray(index, dtype=np.int64).reshape(-1)
        sim = self.simulator
        nominal = nominal_values(self.prototype, self.motor_time_constant)
        s = self.reset_noise_scale
        for i in ids:
            rng = self.rngs[i]
            draws = dict(nominal)
            if self.randomization:
                draws.update(self.randomization.sample(rng))
            alpha0 = rng.uniform(0.0, s * math.pi) if s > 0 else 0.0
            u0 = rng.uniform(-0.1 * s, 0.1 * s) if s > 0 else 0.0
            params = self.task.draw(rng)
            sel = [int(i)] if self.batched else None
            sim.set_coefficients(sel, c_s=draws["c_s"], v_e=draws["v_e"], c_tau=draws["c_tau"], c_d=draws["c_d"],
                                 added_mass=draws["x_am"], motor_time_constant=draws["motor_time_constant"])
            for k, v in draws.items():
                self.coefficients[k][i] = v
            start = dict(alpha0=alpha0, position=self.start, velocity=(u0, 0.0, 0.0))
            if self.batched:
                sim.reset([int(i)], **start)
            else:
                sim.reset(**start)
            self.task.reset(int(i), params, self.start, np.eye(3))
        self.steps[ids] = 0
        self.prev_action[ids] = (-1.0, 0.0, 0.0)
        self.command[ids] = self.crank_speed_range[0]
        self.nozzle_command[ids] = 0.0
        self.last_thrust_mean[ids] = 0.0
        self.unstable[ids] = False
        self.done[ids] = False
        for v in self.reward_terms.values():
            v[ids] = 0.0

    # -- stepping -----------------------------------------------------------------------------------
    def check_actions(self, actions) -> np.ndarray:
        """(N, 3) actions checked and clipped to [-1, 1]; with a fixed nozzle actions 1 and 2 are
        read as 0, so the task's command-change cost does not charge commands nothing executes."""
        a = np.clip(as_actions(actions, self.num_envs, 3, ACTION_NAMES), -1.0, 1.0)
        if not self.steerable:
            a[:, 1:] = 0.0
        return a

    def commands(self, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Crank command (N,) rad/s and nozzle (pitch, yaw) command (N, 2) rad of clipped actions."""
        lo, hi = self.crank_speed_range
        omega = lo + 0.5 * (a[:, 0] + 1.0) * (hi - lo)
        nozzle = a[:, 1:3] * self.nozzle_limit if self.steerable else np.zeros((self.num_envs, 2))
        return omega, nozzle

    def _state(self):
        sim = self.simulator
        from ..sim.free_body import quat_to_mat

        qpos, qvel = sim.qpos, sim.qvel
        return qpos[:, :3].copy(), quat_to_mat(qpos[:, 3:7]), qvel

    def step(self, actions):
        """One control step: (obs (N, n_obs) float32, rewards, terminated, truncated)."""
        a = self.check_actions(actions)
        omega, nozzle = self.commands(a)
        sim = self.simulator
        p0 = sim.qpos[:, :3].copy()
        res = sim.step(omega if self.batched else float(omega[0]), self.frame_skip,
                       nozzle if self.batched else nozzle[0])
        p1, R1, _ = self._state()
        self.steps += 1
        self.command = omega
        self.nozzle_command = nozzle
        thrust = np.asarray(res.thrust).reshape(self.frame_skip, -1)
        self.last_thrust_mean = thrust.mean(axis=0)
        summary = Step3D(p0, p1, R1, self.control_dt, a, self.prev_action)
        summary.interval = res  # the per-step flows, for tasks that price the jet (tasks3d.py)
        reward, terms, done = self.task.reward(summary)
        raw = self._columns()
        unstable = sim.unstable | ~np.isfinite(raw).all(axis=1)
        self.unstable = unstable
        self.done = done & ~unstable
        reward = np.where(unstable, 0.0, reward)
        for k, v in terms.items():
            self.reward_terms[k] = np.where(unstable, 0.0, v)
        self.prev_action = a
        truncated = self.steps >= self.max_episode_steps
        return finite_observation(raw), reward, unstable | self.done, truncated

    def _columns(self) -> np.ndarray:
        """The observation before the float32 cast and sanitizing, (N, n_obs) float64."""
        sim = self.simulator
        p, R, qvel = self._state()
        Rt = R.transpose(0, 2, 1)
        v_body = (Rt @ qvel[:, :3, None])[..., 0]
        g_body = -Rt[:, :, 2]  # R^T (0, 0, -1)
        nz = sim.servo.angles / self.nozzle_limit
        cols = [*(v_body / SPEED_SCALE).T, *qvel[:, 3:6].T, *g_body.T, -p[:, 2],
                *shell_columns(sim.shell, self.crank_speed_range[1]), nz[:, 0], nz[:, 1],
                *self.task.columns(p, R)]
        return np.stack(cols, axis=1)

    def observations(self) -> np.ndarray:
        return finite_observation(self._columns())

    def infos(self) -> dict[str, np.ndarray]:
        """Per-vehicle state (SI units) as arrays over vehicles; see SoftJet3DEnv's Info section."""
        from ..sim.free_body import mat_to_euler

        sim = self.simulator
        act = sim.shell  # read-only, fresh arrays
        p, R, qvel = self._state()
        info = {
            "position": p,
            "velocity": qvel[:, :3].copy(),
            "angular_velocity": qvel[:, 3:6].copy(),
            "euler": mat_to_euler(R),
            "nozzle_angles": sim.servo.angles.copy(),
            "nozzle_command": self.nozzle_command.copy(),
            "thrust": self.last_thrust_mean.copy(),
            "water_volume": self.prototype.v_max - self.prototype.ejected_volume(act.eps),
            "crank_speed": act.crank_speed,
            "crank_command": np.array(self.command, dtype=float),
            "pulses": act.pulses,
            "stroke_ratio": act.stroke_ratio,
            "time": act.time,
            "unstable": self.unstable.copy(),
            "task_done": self.done.copy(),
        }
        info.update(self.task.infos())
        return info

    # infos() plus the last step's reward terms: SoftJet-v0's core's, one implementation
    step_infos = EnvCore.step_infos


def _one(info: dict[str, np.ndarray]) -> dict[str, Any]:
    """Vehicle 0's info: scalars as Python numbers, vectors as arrays."""
    return {k: (v[0].item() if np.ndim(v[0]) == 0 else v[0].copy()) for k, v in info.items()}


class SoftJet3DEnv(CoreEnvAdapter):
    """A soft pulsed-jet vehicle free in six DOF, steered by a nozzle; actions set the crank speed
    and the nozzle's pitch and yaw.

    ## Description

    The vehicle is one of the paper's prototypes on a MuJoCo free body (docs/MODEL_6DOF.md): mass
    M_th + rho V(t), buoyancy at the centre of buoyancy ``cb_offset`` above the centre of mass
    (neutral at every water volume), body-frame added mass (surge m11 = X_AM, Lamb's coefficients
    for sway, heave, pitch and yaw), MuJoCo's ellipsoid drag, and the jet of the shell (docs/MODEL.md)
    along the nozzle axis at the aft end. The nozzle turns through first-order servos (0.1 s) within
    +-30 degrees. World frame: z up, depth = -z; the vehicle starts at ``start_depth`` heading +x.

    ## Action Space

    ``Box(-1, 1, (3,), float32)``; out-of-range actions are clipped; a NaN, infinite or None action
    raises ``ValueError``, a non-real one ``TypeError``.

    | Num | Action                  | Min | Max | Unit                                                   |
    |-----|-------------------------|-----|-----|--------------------------------------------------------|
    | 0   | commanded crank speed   | -1  | 1   | -1 = crank_speed_range[0], 1 = [1], rad/s              |
    | 1   | nozzle pitch command    | -1  | 1   | times the nozzle limit (30 deg), rad; +: tail pushed down (the vehicle sinks, nose up a few deg) |
    | 2   | nozzle yaw command      | -1  | 1   | times the nozzle limit (30 deg), rad; +: turns right (heading decreases) |

    With a fixed nozzle (``steerable_nozzle=False``) actions 1 and 2 are ignored, in the reward's
    command-change cost too.

    ## Observation Space

    ``Box(-inf, inf, (18 + k,), float32)``: the vehicle's 18 entries, then the task's k (``cruise``: 0,
    ``waypoint``: 3, ``heading``: 2, ``efficient_cruise``: 0). Always finite.

    | Num | Observation                                  | Scaling                        | Unit  |
    |-----|----------------------------------------------|--------------------------------|-------|
    | 0-2 | velocity of O in body axes (u, v, w)         | / 0.1                          | m/s   |
    | 3-5 | angular velocity in body axes (p, q, r)      | -                              | rad/s |
    | 6-8 | gravity direction in body axes, R^T (0,0,-1) | -                              | -     |
    | 9   | depth of O (-z)                              | -                              | m     |
    | 10  | shell contraction eps                        | / eps_max (C_s 2 l)            | m     |
    | 11  | contraction rate d eps / dt                  | / (eps_max * max crank speed)  | m/s   |
    | 12  | sin of the crank angle alpha                 | -                              | -     |
    | 13  | cos of the crank angle alpha                 | -                              | -     |
    | 14  | actual crank speed (C_tau omega if loaded)   | / max crank speed              | rad/s |
    | 15  | cable taut (1) or slack (0)                  | -                              | -     |
    | 16  | nozzle pitch angle                           | / nozzle limit                 | rad   |
    | 17  | nozzle yaw angle                             | / nozzle limit                 | rad   |
    | 18-20 | ``waypoint``: vector to the current goal in body axes | -                   | m     |
    | 18  | ``heading``: heading error wrap(psi* - psi)  | / pi                           | rad   |
    | 19  | ``heading``: depth error z* - depth          | / 0.1                          | m     |

    ## Rewards

    With c = ``command_change_cost`` (0.01) and |a - a_prev|^2 summed over the three actions:

    * ``cruise``: (p1 - p0) . h0 / (0.1 dt) - c |a - a_prev|^2, h0 the initial heading: the step's
      mean speed along it in units of 0.1 m/s.
    * ``waypoint``: (d0 - d1) / (0.1 dt) + ``waypoint_bonus`` on reaching the current goal
      (d1 < ``waypoint_radius``) - w dt - c |a - a_prev|^2, d0, d1 the distances of O from the current
      goal before and after the step, w = ``waypoint_time_cost``; the next goal then becomes current.
    * ``heading``: (p1 - p0) . e(psi*) / (0.1 dt) - |wrap(psi* - psi)| / pi - |z* - depth| / 0.1
      - c |a - a_prev|^2.
    * ``efficient_cruise``: the distance d = (p1 - p0) . h0 along the initial heading against the
      jet's kinetic energy E of the step, int 1/2 rho |Q| q^2 dt over its physics steps (J):
      ``energy_reward="speed_minus_power"`` (default) scores (d / dt - lambda E / dt) / 0.1,
      lambda = ``energy_price`` ((m/s)/W, default 3), in units of 0.1 m/s; ``"distance_per_joule"``
      scores d / (E + E_0) (m/J), E_0 = ``energy_floor`` (J, default 1e-4); both - c |a - a_prev|^2
      (:class:`~softjet_env.envs.tasks3d.EfficientCruise3D`, docs/ENERGY.md section 5).

    Reward terms in the info after a step (they sum to the reward): ``cruise``: ``reward_progress``,
    ``reward_command_change``; ``waypoint``: ``reward_progress``, ``reward_bonus``, ``reward_time``,
    ``reward_command_change``; ``heading``: ``reward_progress``, ``reward_heading_error``,
    ``reward_depth_error``, ``reward_command_change``; ``efficient_cruise``: ``reward_efficiency``,
    ``reward_command_change``. An unstable step scores 0.

    ## Starting State

    At rest at (0, 0, -``start_depth``), upright, heading +x, the shell unstrained and the crank at
    alpha = 0, the nozzle centred. ``reset_noise_scale`` s > 0 draws the crank angle in [0, s pi) and
    the surge speed in +-0.1 s m/s. ``waypoint``: ``waypoint_count`` goals, each
    ``waypoint_distance_range`` from the previous (the first from the start) along a bearing turned by
    up to +-``waypoint_angle`` from the previous leg and an elevation within +-``waypoint_angle`` / 3.
    ``heading``: psi* uniform in +-``heading_range``, z* in ``start_depth`` +- ``depth_range``.
    Domain randomization draws the coefficients per episode; the order of the draws is coefficients,
    reset noise, task parameters, from the env's generator.

    ## Episode End

    Truncation after ``episode_seconds`` (default 40 s). Termination when the ``waypoint`` task has
    reached all its goals (``info["task_done"]``), or when the step is unstable (a MuJoCo bad
    acceleration/position/speed warning, MuJoCo's auto-reset being disabled, or a non-finite state;
    ``info["unstable"]``).

    ## Info

    ``position`` (m, world), ``velocity`` (m/s, world), ``angular_velocity`` (rad/s, body),
    ``euler`` (roll, pitch, yaw, rad), ``nozzle_angles`` and ``nozzle_command`` (pitch, yaw, rad),
    ``thrust`` (N, mean over the step), ``water_volume`` (m^3), ``crank_speed`` and ``crank_command``
    (rad/s), ``pulses``, ``time`` (s), ``unstable``, ``task_done``; ``cruise``: ``initial_heading``;
    ``waypoint``: ``goal`` (m), ``waypoint_index``, ``waypoints_reached``; ``heading``:
    ``target_heading`` (rad), ``target_depth`` (m); ``efficient_cruise``: ``initial_heading`` (unit
    vector, world) and ``jet_energy`` (J since the reset); after a step, the reward terms.

    ## Arguments

    Unknown keywords raise ``ParameterError`` naming the closest valid one; ``reset`` takes no
    ``options`` (a key raises). The nozzle's limit comes from the prototype file (``[nozzle]
    limit_deg``, in (0, 80] deg; a fixed nozzle is ``steerable_nozzle=False``).

    | Parameter | Type | Default | Description |
    |-----------|------|---------|-------------|
    | ``prototype`` | str, path or Prototype | ``"prototype3"`` | shipped name or TOML file |
    | ``task`` | str | ``"waypoint"`` | ``"cruise"``, ``"waypoint"``, ``"heading"``, ``"efficient_cruise"`` |
    | ``control_dt`` | float | ``0.05`` | control step (s), a whole multiple of ``physics_dt`` |
    | ``physics_dt`` | float | ``0.001`` | MuJoCo time step (s) |
    | ``crank_speed_range`` | (float, float) | ``(0, 2 pi 3.2)`` | crank speeds of action 0 = -1 and 1 (rad/s) |
    | ``motor_time_constant`` | float | ``0.05`` | first-order motor lag (s) |
    | ``episode_seconds`` | float | ``40.0`` | episode length (s) |
    | ``reset_noise_scale`` | float | ``0.0`` | s >= 0, see Starting State |
    | ``domain_randomization`` | None, bool or mapping | ``None`` | True: +-10% on C_s, V_e, C_d, X_AM (= m11), C_tau; or a mapping name -> (low, high), names C_s, V_e, C_d, X_AM, C_tau, motor_time_constant in any case, the bounds absolute values in SI units (-, m/s^2, -, kg, -, s), not factors of the nominal |
    | ``command_change_cost`` | float | ``0.01`` | weight of the action change in the reward |
    | ``energy_reward`` | str | ``"speed_minus_power"`` | ``efficient_cruise`` only (another task refuses a non-default value): or ``"distance_per_joule"`` |
    | ``energy_price`` | float | ``3.0`` | ``efficient_cruise`` only: lambda, the price on the mean jet power ((m/s)/W), >= 0 |
    | ``energy_floor`` | float | ``1e-4`` | ``efficient_cruise`` only, ``"distance_per_joule"``: E_0 (J), > 0 |
    | ``reengagement``, ``refill``, ``loaded_speed``, ``speed_drop`` | str / float or None | ``None`` | the paper's readings of the shell's actuator, as SoftJet-v0's (docs/MODEL.md, section 3); None: the prototype's ``[model]`` |
    | ``steerable_nozzle`` | bool or None | ``None`` | False: the paper's fixed nozzle (actions 1, 2 ignored); None: the prototype file's ``[nozzle] steerable``, else True |
    | ``current`` | (float, float, float) | ``(0, 0, 0)`` | uniform water velocity (m/s, world), magnitude at most 5 m/s (limits.OPTION_BOUNDS) |
    | ``cb_offset`` | float or None | ``None`` | centre of buoyancy above the centre of mass (m); None: the file's ``[hull] buoyancy_offset_mm``, else 0.005 |
    | ``thrust_line_height`` | float or None | ``None`` | the nozzle's thrust line above the centre of mass (m); None: the file's ``[nozzle] thrust_line_height_mm``, else 0 |
    | ``added_mass`` | str | ``"constant"`` | ``"shape"``: m11, m22 = m33 follow the shell's volume, momentum form (docs/MODEL.md, section 5a) |
    | ``backend`` | str or None | ``None`` | the free-body backend by name (``softjet_env.sim.backends``, kind ``"6dof"``): ``"mujoco"`` (one vehicle), ``"batch"`` or a registered one; None: ``"mujoco"`` here, ``"batch"`` in the vector env |
    | ``start_depth`` | float | ``1.0`` | initial depth (m) |
    | ``waypoint_count`` | int | ``3`` | goals per ``waypoint`` episode |
    | ``waypoint_distance_range`` | (float, float) | ``(0.4, 0.7)`` | distance between goals (m) |
    | ``waypoint_angle`` | float | ``pi / 4`` | bearing spread between legs (rad) |
    | ``waypoint_radius`` | float | ``0.15`` | a goal is reached within this distance (m) |
    | ``waypoint_bonus`` | float | ``10.0`` | reward on reaching a goal |
    | ``waypoint_time_cost`` | float | ``0.0`` | w: the ``waypoint`` reward's cost per second until the course is done (reward units/s) |
    | ``heading_range`` | float | ``pi / 2`` | ``heading``: commanded heading spread (rad) |
    | ``depth_range`` | float | ``0.3`` | ``heading``: commanded depth spread (m) |
    | ``render_mode`` | str or None | ``None`` | ``"rgb_array"`` (headless: EGL) or ``"human"`` |
    | ``width``, ``height`` | int | ``640``, ``480`` | frame size (px) |
    | ``camera_name`` | str | ``"track"`` | a camera following the vehicle: ``"track"`` (close), ``"chase"`` (farther back) |

    ## Version History

    * v0: initial version (free body, tasks ``cruise``, ``waypoint``, ``heading``); task
      ``efficient_cruise`` and the readings' options added without a version bump (no existing key
      or reward changed).
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 20}

    def __init__(self, prototype=None, *, config: SoftJet3DConfig | None = None, **kwargs: Any):
        super().__init__()
        if prototype is not None:
            kwargs["prototype"] = prototype
        if config is None:
            config = SoftJet3DConfig.from_kwargs(**kwargs)
        elif kwargs:
            config = config.replace(**kwargs)
        self.config = config
        self.core = Core3D(config, num_envs=1)
        self.metadata = {**type(self).metadata, "task": config.task}
        self.prototype = config.loaded_prototype
        self.task = self.core.task
        self.frame_skip = config.frame_skip
        self.control_dt = config.control_dt
        self.max_episode_steps = config.max_episode_steps
        self.action_space = self.core.single_action_space
        self.observation_space = self.core.single_observation_space
        self.render_mode = config.render_mode
        self.width, self.height, self.camera_name = config.width, config.height, config.camera_name
        check_camera(self.model, self.camera_name)
        self.check_renderable()
        self.mujoco_renderer = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        check_reset_options(options)  # no reset options: an unknown key is refused, not ignored
        super().reset(seed=seed)
        self.core.rngs[0] = self.np_random  # one generator: the env's
        self.core.reset()
        if self.render_mode == "human":
            self.render()
        return self.core.observations()[0], _one(self.core.infos())

    def step(self, action):
        obs, reward, terminated, truncated = self.core.step(action)
        if self.render_mode == "human":
            self.render()
        return obs[0], float(reward[0]), bool(terminated[0]), bool(truncated[0]), _one(self.core.step_infos())

    def markers(self) -> list[dict[str, Any]]:
        """Rendering markers of the vehicle (:func:`vehicle_markers`)."""
        sim = self.simulator
        return vehicle_markers(sim.position, sim.rotation, sim.servo.angles[0], sim.hull,
                               float(self.core.last_thrust_mean[0]), self.task, 0)


def vehicle_markers(position, R, nozzle_angles, hull: FreeHull, thrust_mean: float, task, index: int
                    ) -> list[dict[str, Any]]:
    """Rendering markers (Gymnasium's ``add_marker`` parameters) of vehicle ``index``: an arrow
    along the jet from the nozzle, its length growing with the step's mean thrust (N), and the
    waypoint goals (the current one green, those to come white, those reached grey, each with a
    translucent sphere of the radius that counts as reached). ``position`` (m) of O and ``R`` the
    body-to-world rotation; ``nozzle_angles`` (pitch, yaw) (rad)."""
    import mujoco

    position, R = np.asarray(position, dtype=float), np.asarray(R, dtype=float)
    pitch, yaw = nozzle_angles
    jet = -(R @ hull.thrust_direction(pitch, yaw))  # the jet leaves opposite to the thrust
    z = jet / np.linalg.norm(jet)
    x = np.cross([0.0, 0.0, 1.0], z) if abs(z[2]) < 0.9 else np.cross([1.0, 0.0, 0.0], z)
    x /= np.linalg.norm(x)
    mat = np.stack([x, np.cross(z, x), z], axis=1)
    a = hull.semi_axes[0]
    length = a * (0.4 + min(2.0, 10.0 * max(0.0, thrust_mean)))
    nozzle = position + R @ np.asarray(hull.nozzle_position)
    out = [dict(type=mujoco.mjtGeom.mjGEOM_ARROW, pos=nozzle, mat=mat.ravel(),
                size=np.array([0.1 * a, 0.1 * a, length]), rgba=np.array([0.1, 0.6, 1.0, 0.9]), label="")]
    if getattr(task, "goals", None) is not None:
        k = int(task.index[index])
        for j, g in enumerate(task.goals[index]):
            rgb = [0.2, 0.9, 0.3] if j == k else ([0.9, 0.9, 0.9] if j > k else [0.4, 0.4, 0.4])
            out.append(dict(type=mujoco.mjtGeom.mjGEOM_SPHERE, pos=g, size=np.full(3, 0.02),
                            rgba=np.array([*rgb, 1.0]), label=""))
            out.append(dict(type=mujoco.mjtGeom.mjGEOM_SPHERE, pos=g, size=np.full(3, task.radius),
                            rgba=np.array([*rgb, 0.12]), label=""))
    return out


class SoftJet3DVectorEnv(SoftJetVectorEnv):
    """Gymnasium VectorEnv of N SoftJet3D-v0 vehicles on ``mujoco.batch`` (FreeBodyBatch).

    The auto-reset modes, seeding (vehicle i of a batch seeded with s follows a single env reset
    with s + i) and info masks are :class:`~softjet_env.envs.vector_env.SoftJetVectorEnv`'s.
    ``render()`` returns one frame per vehicle.
    """

    config_class = SoftJet3DVectorConfig

    @staticmethod
    def _make_core(config):
        return Core3D(config, num_envs=config.num_envs, nthread=config.nthread, batched=True)

    def _pose(self, i, model, data):
        """Vehicle i into the render copy (envs.rendering.VehicleFrames): its pose, the nozzle
        turned to its servo angles, and the single env's markers (jet arrow, goals)."""
        import mujoco

        from ..sim.free_body import euler_to_quat, quat_to_mat

        sim, core = self.core.simulator, self.core
        data.qpos[:] = sim.qpos[i]
        pitch, yaw = sim.servo.angles[i]
        model.body_quat[sim.nozzle_body] = euler_to_quat(0.0, float(pitch), float(yaw))
        mujoco.mj_forward(model, data)
        return vehicle_markers(sim.qpos[i, :3], quat_to_mat(sim.qpos[i, 3:7]), sim.servo.angles[i], sim.hull,
                               float(core.last_thrust_mean[i]), core.task, i)


__all__ = ["Core3D", "SoftJet3DConfig", "SoftJet3DEnv", "SoftJet3DVectorConfig", "SoftJet3DVectorEnv",
           "VEHICLE_OBSERVATION_3D", "make_free_simulator", "vehicle_markers"]
