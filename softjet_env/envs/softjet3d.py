"""SoftJet3D-v0: the soft pulsed-jet vehicle free in six DOF, steered by its nozzle.

A configuration of the one environment core: the options are a :class:`SoftJet3DConfig` (an
:class:`~softjet_env.envs.config.EnvConfig` with the free body's options; unknown keywords raise),
the logic is :class:`~softjet_env.envs.core.EnvCore` on the free vehicle
(:class:`~softjet_env.envs.vehicles.FreeVehicle`) over the 6-DOF backends
(:mod:`~softjet_env.sim.free_body`), the tasks are :mod:`softjet_env.envs.tasks3d`'s (the one
registry), and the adapters are SoftJet-v0's: :class:`SoftJet3DEnv` is the shared Gymnasium Env
adapter (:class:`~softjet_env.envs.adapter.CoreEnvAdapter`) with these options and docs,
:class:`SoftJet3DVectorEnv` the shared VectorEnv. The physics is docs/MODEL_6DOF.md.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar

import mujoco
import numpy as np

from .. import limits
from ..errors import ParameterError
from ..physics.free_hull import FreeHull
from ..sim.free_body import euler_to_quat, quat_to_mat
from .adapter import CoreEnvAdapter
from .config import EnvConfig, VectorEnvConfig, check_number
from .core import make_simulator
from .docs import document
from .tasks3d import TASKS3D
from .vector_env import SoftJetVectorEnv
from .vehicles import VEHICLE_OBSERVATION_3D, FreeVehicle

ACTION_NAMES = FreeVehicle.action_names


@dataclasses.dataclass(frozen=True, init=False)
class SoftJet3DConfig(EnvConfig):
    """Every option of SoftJet3D-v0 (SI units), validated at construction.

    SoftJet-v0's options (its tasks' options are its tasks', envs/tasks.py) plus those of the free
    body and its tasks' (tasks3d.py); see the Arguments table of :class:`SoftJet3DEnv`.
    """

    task: str = "waypoint"
    episode_seconds: float = 40.0
    steerable_nozzle: bool | None = None
    current: tuple[float, float, float] = (0.0, 0.0, 0.0)
    cb_offset: float | None = None
    thrust_line_height: float | None = None
    start_depth: float = 1.0

    backend_kind: ClassVar[str] = "6dof"

    def __post_init__(self):
        super().__post_init__()
        set_ = object.__setattr__
        if self.steerable_nozzle is not None and not isinstance(self.steerable_nozzle, (bool, np.bool_)):
            raise ParameterError("steerable_nozzle", f"must be True, False or None, got {self.steerable_nozzle!r}")
        set_(self, "current", limits.check_current("current", self.current))
        if self.cb_offset is not None:
            set_(self, "cb_offset", check_number("cb_offset", self.cb_offset, "m", upper=0.1))
        if self.thrust_line_height is not None:
            z = self.thrust_line_height
            ok = not isinstance(z, bool) and isinstance(z, (int, float, np.floating, np.integer))
            if not (ok and math.isfinite(z) and abs(z) <= 0.1):
                raise ParameterError("thrust_line_height", f"must be a finite number in [-0.1, 0.1] (m), got {z!r}")
            set_(self, "thrust_line_height", float(z))
        set_(self, "start_depth", check_number("start_depth", self.start_depth, "m", upper=1e3))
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


@dataclasses.dataclass(frozen=True, init=False)
class SoftJet3DVectorConfig(SoftJet3DConfig, VectorEnvConfig):
    """SoftJet3D-v0's options plus the vector adapters' (``num_envs``, ``nthread``, ...)."""

    render_modes = ("rgb_array",)

    def single(self) -> SoftJet3DConfig:
        kw = {k: getattr(self, k) for k in SoftJet3DConfig.field_names()}
        return SoftJet3DConfig(**kw, **self.task_options)


def make_free_simulator(config: SoftJet3DConfig, num_envs: int = 1, *, nthread: int | None = None,
                        batched: bool | None = None):
    """The free-body simulator for ``config`` (:func:`~softjet_env.envs.core.make_simulator`, kind "6dof")."""
    return make_simulator(config, num_envs, nthread=nthread, batched=batched)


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

    @@OBSERVATIONS@@

    ## Rewards

    With c = ``command_change_cost`` (0.01) and |a - a_prev|^2 summed over the three actions:

    @@REWARDS@@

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

    @@INFO@@

    The free body's surge speed U (for ``useful_power``, ``drag_power``) is the world-x velocity of
    O at each physics step's end, the initial heading's (the surge speed of a hull that keeps it,
    nozzle angle 0; docs/ENERGY.md); the distance of ``cost_of_transport`` is along it too.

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
    | ``domain_randomization`` | None, bool, mapping or file | ``None`` | True: +-10% on C_s, V_e, C_d, X_AM (= m11), C_tau; or a mapping name -> (low, high), names C_s, V_e, C_d, X_AM, C_tau, motor_time_constant in any case, the bounds absolute values in SI units (-, m/s^2, -, kg, -, s), not factors of the nominal; or a randomization file (a shipped name, ``"coefficients"``, ``"realism"``, ``"robust"``, or a path; docs/REALISM.md section 4): its coefficients per episode, its sensor-noise, delay and current ranges for ``realism`` |
    | ``realism`` | None, str, path or mapping | ``None`` | a realism file (docs/REALISM.md; shipped: ``"default"``): sensors, actuation and sensing delays, current. The observation becomes the task's entries, then the readings each divided by its scale (``realism_keep_exact``: the exact observation first); the delayed action is what the vehicle receives and the task scores. None: the exact observation, bit for bit |
    | ``realism_keep_exact`` | bool | ``False`` | with ``realism``: the whole exact observation before the readings |
    | ``command_change_cost`` | float | ``0.01`` | weight of the action change in the reward |
    @@TASK_OPTIONS@@
    | ``reengagement``, ``refill``, ``loaded_speed``, ``speed_drop`` | str / float or None | ``None`` | the paper's readings of the shell's actuator, as SoftJet-v0's (docs/MODEL.md, section 3); None: the prototype's ``[model]`` |
    | ``steerable_nozzle`` | bool or None | ``None`` | False: the paper's fixed nozzle (actions 1, 2 ignored); None: the prototype file's ``[nozzle] steerable``, else True |
    | ``current`` | (float, float, float) | ``(0, 0, 0)`` | uniform water velocity (m/s, world), magnitude at most 5 m/s (limits.OPTION_BOUNDS) |
    | ``cb_offset`` | float or None | ``None`` | centre of buoyancy above the centre of mass (m); None: the file's ``[hull] buoyancy_offset_mm``, else 0.005 |
    | ``thrust_line_height`` | float or None | ``None`` | the nozzle's thrust line above the centre of mass (m); None: the file's ``[nozzle] thrust_line_height_mm``, else 0 |
    | ``added_mass`` | str | ``"constant"`` | ``"shape"``: m11, m22 = m33 follow the shell's volume, momentum form (docs/MODEL.md, section 5a) |
    | ``backend`` | str or None | ``None`` | the free-body backend by name (``softjet_env.sim.backends``, kind ``"6dof"``): ``"mujoco"`` (one vehicle), ``"batch"`` or a registered one; None: ``"mujoco"`` here, ``"batch"`` in the vector env |
    | ``start_depth`` | float | ``1.0`` | initial depth (m) |
    | ``render_mode`` | str or None | ``None`` | ``"rgb_array"`` (headless: EGL) or ``"human"`` |
    | ``width``, ``height`` | int | ``640``, ``480`` | frame size (px) |
    | ``camera_name`` | str | ``"track"`` | a camera following the vehicle: ``"track"`` (close), ``"chase"`` (farther back) |

    ## Version History

    * v0: initial version (free body, tasks ``cruise``, ``waypoint``, ``heading``); task
      ``efficient_cruise`` and the readings' options added without a version bump (no existing key
      or reward changed).
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 20}
    config_class = SoftJet3DConfig

    def markers(self) -> list[dict[str, Any]]:
        """Rendering markers of the vehicle (:func:`vehicle_markers`)."""
        sim = self.simulator
        return vehicle_markers(sim.position[0], sim.rotation[0], sim.servo.angles[0], sim.hull,
                               float(self.core.last_thrust_mean[0]), self.task, 0)


def vehicle_markers(position, R, nozzle_angles, hull: FreeHull, thrust_mean: float, task, index: int
                    ) -> list[dict[str, Any]]:
    """Rendering markers (Gymnasium's ``add_marker`` parameters) of vehicle ``index``: an arrow
    along the jet from the nozzle, its length growing with the step's mean thrust (N), and the
    waypoint goals (the current one green, those to come white, those reached grey, each with a
    translucent sphere of the radius that counts as reached). ``position`` (m) of O and ``R`` the
    body-to-world rotation; ``nozzle_angles`` (pitch, yaw) (rad)."""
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

    def _pose(self, i, model, data):
        """Vehicle i into the render copy (envs.rendering.VehicleFrames): its pose, the nozzle
        turned to its servo angles, and the single env's markers (jet arrow, goals)."""
        sim, core = self.core.simulator, self.core
        data.qpos[:] = sim.qpos[i]
        pitch, yaw = sim.servo.angles[i]
        model.body_quat[sim.nozzle_body] = euler_to_quat(0.0, float(pitch), float(yaw))
        mujoco.mj_forward(model, data)
        return vehicle_markers(sim.qpos[i, :3], quat_to_mat(sim.qpos[i, 3:7]), sim.servo.angles[i], sim.hull,
                               float(core.last_thrust_mean[i]), core.task, i)


document(SoftJet3DEnv, FreeVehicle, TASKS3D)

__all__ = ["SoftJet3DConfig", "SoftJet3DEnv", "SoftJet3DVectorConfig", "SoftJet3DVectorEnv",
           "VEHICLE_OBSERVATION_3D", "make_free_simulator", "vehicle_markers"]
