"""The vehicles an environment core runs: a hull's actions, state, observation and info entries.

An environment is a vehicle and a task (:mod:`softjet_env.envs.tasks`) over one simulator
(:mod:`softjet_env.sim.protocol`); the core (:mod:`softjet_env.envs.core`) is the same for all.
A :class:`Vehicle` declares, as tables:

* its observation entries (:class:`ObservationEntry`), each with the function that computes it
  from the vehicle's state;
* its info entries (:class:`InfoEntry`), likewise; the core adds its own (:data:`CORE_INFO`:
  thrust, shell, crank, energy) and the task its own;
* how an action maps onto the simulator's commands, how a vehicle is reset, and the pose a task
  measures progress with.

Every entry's function takes ``(s, m)``: ``s`` the state (attributes are (N,) arrays, or Python
floats on the single-vehicle fast path) and ``m`` the arithmetic for them (:data:`ARRAYS`,
numpy; :data:`SCALARS`, the math module), so one table serves N vehicles and the N = 1 fast path
(tests/test_env.py holds the two equal). Both vehicles are registered in :data:`VEHICLES` by the
kind of hull their backends simulate (``sim.backends.KINDS``). SI units.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable
from functools import cached_property
from types import SimpleNamespace
from typing import Any, ClassVar

import numpy as np

from ..physics import energy as en
from ..sim.free_body import mat_to_euler, quat_to_mat

#: Speed scale (m/s) used to make speeds O(1) in observations and rewards.
SPEED_SCALE = 0.1


def _cost_of_transport_one(energy: float, mass: float, distance: float) -> float:
    # energy.cost_of_transport on floats (a numpy call costs ~10 us here; tests hold them equal)
    return energy / (mass * distance) if distance > 0.0 else math.inf


#: The arithmetic of the entries' functions on (N,) arrays and on one vehicle's floats.
ARRAYS = SimpleNamespace(sin=np.sin, cos=np.cos, flag=lambda b: np.asarray(b, dtype=np.float64),
                         cost_of_transport=en.cost_of_transport, scalar=False)
SCALARS = SimpleNamespace(sin=math.sin, cos=math.cos, flag=lambda b: 1.0 if b else 0.0,
                          cost_of_transport=_cost_of_transport_one, scalar=True)


@dataclasses.dataclass(frozen=True)
class ObservationEntry:
    """One observation entry: the SI quantity ``name`` divided by ``scale`` (both for the docs);
    ``value`` the expression that computes it from the state ``s`` with the arithmetic ``m`` (a
    vehicle's entries: the core compiles the table into one function, :func:`table_function`; a
    task's entries may leave it None and compute them in ``Task.columns``)."""

    name: str
    description: str
    scale: str       # how the entry is scaled, for the docs ("/ 0.1", "-")
    unit: str
    value: str | None = dataclasses.field(default=None, compare=False)


@dataclasses.dataclass(frozen=True)
class InfoEntry:
    """One info key: ``name`` (``unit``, ``description``) and its ``value`` expression as for
    observations."""

    name: str
    unit: str
    description: str
    value: str = dataclasses.field(compare=False)


#: The names an entry's expression may use besides ``s`` and ``m``.
_EXPRESSION_NAMES = {"SPEED_SCALE": SPEED_SCALE, "mat_to_euler": mat_to_euler}


@functools.cache
def _compiled(kind: str, keys: tuple[str, ...], exprs: tuple[str, ...]) -> Callable[[Any, Any], Any]:
    if kind == "list":
        body = "[" + ", ".join(f"({e})" for e in exprs) + "]"
    else:
        body = "{" + ", ".join(f"{k!r}: ({e})" for k, e in zip(keys, exprs, strict=True)) + "}"
    namespace = dict(_EXPRESSION_NAMES)
    exec(compile(f"def table(s, m):\n    return {body}\n", f"<{kind} table>", "exec"), namespace)  # noqa: S102
    return namespace["table"]


def table_function(entries, kind: str = "list") -> Callable[[Any, Any], Any]:
    """One function ``f(s, m)`` evaluating every entry's expression of ``entries``: a list in
    order (``kind="list"``, observations) or a dict by name (``"dict"``, infos). Generated from
    the table once (no call per entry: the single-vehicle fast path stays as cheap as code
    written out by hand), the same function for arrays (:data:`ARRAYS`) and floats (:data:`SCALARS`)."""
    return _compiled(kind, tuple(e.name for e in entries), tuple(e.value for e in entries))


def _shell_entries() -> tuple[ObservationEntry, ...]:
    """The shell and crank entries both vehicles observe."""
    return (
        ObservationEntry("shell_contraction", "shell contraction eps", "/ eps_max (C_s 2 l)", "m",
                         "s.eps / s.eps_max"),
        ObservationEntry("shell_contraction_rate", "contraction rate d eps / dt", "/ (eps_max * max crank speed)",
                         "m/s", "s.eps_rate / (s.eps_max * s.w_max)"),
        ObservationEntry("sin_crank_angle", "sin of the crank angle alpha", "-", "-", "m.sin(s.alpha)"),
        ObservationEntry("cos_crank_angle", "cos of the crank angle alpha", "-", "-", "m.cos(s.alpha)"),
        ObservationEntry("crank_speed", "actual crank speed (C_tau omega if loaded)", "/ max crank speed", "rad/s",
                         "s.crank_speed / s.w_max"),
        ObservationEntry("cable_taut", "cable taut (1) or slack (0)", "-", "-", "m.flag(s.taut)"),
    )


#: The info every vehicle reports (the core's bookkeeping of the last step, the shell, energy).
CORE_INFO: tuple[InfoEntry, ...] = (
    InfoEntry("thrust", "N", "jet thrust, mean over the last control step", "s.thrust_mean"),
    InfoEntry("thrust_last", "N", "jet thrust at the last physics step", "s.thrust_last"),
    InfoEntry("ejected_volume", "m^3", "water ejected from the full shell", "s.ejected"),
    InfoEntry("water_volume", "m^3", "water in the shell, V_max - ejected_volume", "s.v_max - s.ejected"),
    InfoEntry("shell_contraction", "m", "shell contraction eps", "s.eps"),
    InfoEntry("crank_speed", "rad/s", "actual crank speed", "s.crank_speed"),
    InfoEntry("crank_command", "rad/s", "commanded crank speed", "s.command"),
    InfoEntry("crank_angle", "rad", "crank angle alpha", "s.alpha"),
    InfoEntry("cable_taut", "bool", "cable taut", "s.taut"),
    InfoEntry("pulses", "-", "pulses so far", "s.pulses"),
    InfoEntry("stroke_ratio", "-", "L/D of the last completed pulse: ejected column length over nozzle diameter "
              "(0 before the first; docs/MODEL.md section 4)", "s.stroke_ratio"),
    InfoEntry("idle_time", "s", "time the crank idled so far", "s.idle_time"),
    InfoEntry("time", "s", "simulated time since the reset", "s.time"),
    InfoEntry("unstable", "bool", "the step was unstable (the episode terminated)", "s.unstable"),
    InfoEntry("jet_power", "W", "jet kinetic-energy flux 1/2 rho abs(Q) q^2, mean over the last control step "
              "(>= 0 in both phases)", "s.jet_power"),
    InfoEntry("useful_power", "W", "tau U, mean over the last control step (negative in ingestion)",
              "s.useful_power"),
    InfoEntry("drag_power", "W", "k abs(U)^3, k = 1/2 rho C_d A_ref, mean over the last control step",
              "s.drag_power"),
    InfoEntry("jet_energy", "J", "int P_jet dt since the reset", "s.jet_energy"),
    InfoEntry("cost_of_transport", "J/(kg m)", "jet_energy / (M_th distance) so far, the distance along the "
              "initial heading; inf until the vehicle has moved forward",
              "m.cost_of_transport(s.jet_energy, s.mass, s.distance)"),
)

#: With ``loaded_speed="motor"``: the motor's electrical power and energy.
MOTOR_INFO: tuple[InfoEntry, ...] = (
    InfoEntry("electrical_power", "W", "the motor's mean electrical power over the last control step",
              "s.electrical_power"),
    InfoEntry("electrical_energy", "J", "the motor's electrical energy since the reset",
              "s.electrical_energy"),
)


class Vehicle:
    """A hull as an environment sees it; subclasses fill the tables and the hooks."""

    #: The kind of hull (``sim.backends.KINDS``) whose backends simulate it.
    kind: ClassVar[str]
    #: The action's entries (names for the docs and the errors); -1..1 each.
    action_names: ClassVar[str]
    action_width: ClassVar[int]
    observation_entries: ClassVar[tuple[ObservationEntry, ...]]
    info_entries: ClassVar[tuple[InfoEntry, ...]]
    #: True: the core's N = 1 fast path (Python floats, :meth:`state_one`) applies.
    scalar_path: ClassVar[bool] = False

    def __init__(self, config):
        self.crank_speed_range = config.crank_speed_range
        self.w_max = config.crank_speed_range[1]

    def initial_actions(self, n: int) -> np.ndarray:
        """The previous action of a fresh episode, (n,) or (n, width): the slowest crank."""
        a = np.zeros((n, self.action_width))
        a[:, 0] = -1.0
        return a[:, 0].copy() if self.action_width == 1 else a

    def crank_speed(self, a):
        """Crank command (rad/s) of normalized actions ``a`` clipped to [-1, 1] (floats or arrays)."""
        lo, hi = self.crank_speed_range
        return lo + 0.5 * (a + 1.0) * (hi - lo)

    def simulator_options(self, config) -> dict[str, Any]:
        """The backend's keywords beyond the shared ones (sim/backends.py)."""
        return {}

    def check(self, a: np.ndarray) -> np.ndarray:
        """The clipped actions as the task sees them (unchanged by default)."""
        return a

    def start_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Where an episode starts: position of O (m, world) and the body-to-world rotation."""
        return np.zeros(3), np.eye(3)


class SurgeVehicle(Vehicle):
    """The paper's vehicle in surge (SoftJet-v0): one action, the crank command."""

    kind = "surge"
    action_names = "crank command"
    action_width = 1
    scalar_path = True
    observation_entries = (
        ObservationEntry("x_velocity", "surge speed U", "/ 0.1", "m/s", "s.u / SPEED_SCALE"),
        *_shell_entries(),
    )
    info_entries = (
        InfoEntry("x_position", "m", "surge position x", "s.x"),
        InfoEntry("x_velocity", "m/s", "surge speed U", "s.u"),
        *CORE_INFO,
    )

    def simulator_options(self, config):
        return {"added_mass_law": config.added_mass}

    def commands(self, a: np.ndarray, n: int) -> tuple[np.ndarray, tuple]:
        """(crank command (N,) rad/s, the simulator's further step arguments)."""
        return self.crank_speed(a), ()

    def reset_simulator(self, sim, sel, ids, alpha0, u0) -> None:
        sim.reset(sel, alpha0=alpha0, u0=u0)

    def pose(self, state):
        """The positions a task's progress is measured from, of ``state`` (read before the step)."""
        return state.x

    def surge_speed(self, state) -> np.ndarray:
        """The surge speeds U (N,) (m/s) of ``state``, for the energy accounting."""
        return state.u

    def motion(self, before, state) -> dict[str, Any]:
        """The step summary's geometry (tasks.StepSummary): ``dx`` the progress (m)."""
        return {"dx": state.x - before}

    def state(self, sim) -> SurgeState:
        return SurgeState(sim, self.w_max)

    def state_one(self, sim) -> SimpleNamespace:
        """Vehicle 0's state as Python floats (the fast path: numpy on a one-element array costs
        about a microsecond a call)."""
        alpha, eps, rate, eps_max, crank_speed, taut = sim.shell.one()
        return SimpleNamespace(x=sim.x.item(0), u=sim.u.item(0), alpha=alpha, eps=eps, eps_rate=rate,
                               eps_max=eps_max, crank_speed=crank_speed, taut=taut, w_max=self.w_max)


class _Lazy:
    """A state read from the simulator on first use of each attribute (fresh arrays)."""

    def __init__(self, sim, w_max: float):
        self.sim = sim
        self.shell = sim.shell
        self.w_max = w_max

    alpha = cached_property(lambda self: self.shell.alpha)
    eps = cached_property(lambda self: self.shell.eps)
    eps_rate = cached_property(lambda self: self.shell.eps_rate)
    eps_max = cached_property(lambda self: self.shell.eps_max)
    crank_speed = cached_property(lambda self: self.shell.crank_speed)
    taut = cached_property(lambda self: self.shell.taut)
    pulses = cached_property(lambda self: self.shell.pulses)
    stroke_ratio = cached_property(lambda self: self.shell.stroke_ratio)
    idle_time = cached_property(lambda self: self.shell.idle_time)
    time = cached_property(lambda self: np.array(self.sim.time, dtype=float))


class SurgeState(_Lazy):
    """The surge vehicles' state, (N,) arrays: ``x`` (m), ``u`` (m/s) and the shell's."""

    x = cached_property(lambda self: self.sim.x.copy())
    u = cached_property(lambda self: self.sim.u.copy())
    distance = cached_property(lambda self: self.x)


class FreeState(_Lazy):
    """The free vehicles' state: ``p`` (N, 3) position of O (m, world), ``R`` (N, 3, 3)
    body-to-world rotation, ``qvel`` (N, 6), ``v_body`` (N, 3) (m/s), ``g_body`` (N, 3) the
    gravity direction in body axes, ``nozzle`` (N, 2) (rad) and the shell's."""

    def __init__(self, sim, w_max: float, nozzle_limit: float):
        super().__init__(sim, w_max)
        self.nozzle_limit = nozzle_limit

    p = cached_property(lambda self: self.sim.qpos[:, :3].copy())
    R = cached_property(lambda self: quat_to_mat(self.sim.qpos[:, 3:7]))
    qvel = cached_property(lambda self: self.sim.qvel.copy())
    v_body = cached_property(lambda self: (self.R.transpose(0, 2, 1) @ self.qvel[:, :3, None])[..., 0])
    g_body = cached_property(lambda self: -self.R[:, 2, :])  # R^T (0, 0, -1)
    nozzle = cached_property(lambda self: self.sim.servo.angles.copy())
    distance = cached_property(lambda self: self.p[:, 0])  # along the initial heading, +x


def _axis(name: str, description: str, scale: str, unit: str, field: str, k: int, divide: str = ""):
    """The entry of component ``k`` of the (N, 3) state ``field``, divided by ``divide``."""
    return ObservationEntry(name, description, scale, unit, f"s.{field}[:, {k}]" + (f" / {divide}" if divide else ""))


class FreeVehicle(Vehicle):
    """The vehicle free in six DOF, steered by its nozzle (SoftJet3D-v0): actions crank, nozzle
    pitch and nozzle yaw; with a fixed nozzle the last two are read as 0."""

    kind = "6dof"
    action_names = "crank command, nozzle pitch command, nozzle yaw command"
    action_width = 3
    observation_entries = (
        _axis("u", "velocity of O, body x (surge)", "/ 0.1", "m/s", "v_body", 0, "SPEED_SCALE"),
        _axis("v", "velocity of O, body y (sway)", "/ 0.1", "m/s", "v_body", 1, "SPEED_SCALE"),
        _axis("w", "velocity of O, body z (heave)", "/ 0.1", "m/s", "v_body", 2, "SPEED_SCALE"),
        _axis("p", "angular velocity, body x (roll rate)", "-", "rad/s", "qvel", 3),
        _axis("q", "angular velocity, body y (pitch rate)", "-", "rad/s", "qvel", 4),
        _axis("r", "angular velocity, body z (yaw rate)", "-", "rad/s", "qvel", 5),
        _axis("gravity_x", "gravity direction in body axes, x", "-", "-", "g_body", 0),
        _axis("gravity_y", "gravity direction in body axes, y", "-", "-", "g_body", 1),
        _axis("gravity_z", "gravity direction in body axes, z", "-", "-", "g_body", 2),
        ObservationEntry("depth", "depth of O, -z", "-", "m", "-s.p[:, 2]"),
        *_shell_entries(),
        ObservationEntry("nozzle_pitch", "nozzle pitch angle", "/ nozzle limit", "rad",
                         "s.nozzle[:, 0] / s.nozzle_limit"),
        ObservationEntry("nozzle_yaw", "nozzle yaw angle", "/ nozzle limit", "rad",
                         "s.nozzle[:, 1] / s.nozzle_limit"),
    )
    info_entries = (
        InfoEntry("position", "m", "position of O (x, y, z), world frame", "s.p"),
        InfoEntry("velocity", "m/s", "velocity of O, world frame", "s.qvel[:, :3].copy()"),
        InfoEntry("angular_velocity", "rad/s", "angular velocity, body axes", "s.qvel[:, 3:6].copy()"),
        InfoEntry("euler", "rad", "(roll, pitch, yaw), z-y-x", "mat_to_euler(s.R)"),
        InfoEntry("nozzle_angles", "rad", "nozzle (pitch, yaw) now", "s.nozzle"),
        InfoEntry("nozzle_command", "rad", "nozzle (pitch, yaw) commanded", "s.nozzle_command"),
        *CORE_INFO,
        InfoEntry("task_done", "bool", "the task is complete (the episode terminated)", "s.done"),
    )

    def __init__(self, config):
        super().__init__(config)
        self.steerable = config.hull.steerable_nozzle
        self.nozzle_limit = config.hull.nozzle_limit
        self.start = np.array([0.0, 0.0, -config.start_depth])

    def initial_actions(self, n):
        return np.tile([-1.0, 0.0, 0.0], (n, 1))

    def simulator_options(self, config):
        return {"hull": config.hull, "current": config.current}

    def check(self, a: np.ndarray) -> np.ndarray:
        """Actions 1 and 2 read as 0 with a fixed nozzle, so the task's command-change cost does
        not charge commands nothing executes."""
        if not self.steerable:
            a[:, 1:] = 0.0
        return a

    def commands(self, a: np.ndarray, n: int) -> tuple[np.ndarray, tuple]:
        """Crank command (N,) rad/s and the nozzle (pitch, yaw) command (N, 2) rad: a[:, 1:3]
        times the nozzle limit (zero, whatever the action, for a fixed nozzle)."""
        nozzle = a[:, 1:3] * self.nozzle_limit if self.steerable else np.zeros((n, 2))
        return self.crank_speed(a[:, 0]), (nozzle,)

    def reset_simulator(self, sim, sel, ids, alpha0, u0) -> None:
        for j, i in enumerate(ids):  # the surge speed of the reset noise is per vehicle
            sim.reset([int(i)], alpha0=alpha0[j], position=self.start, velocity=(u0[j], 0.0, 0.0))

    def start_pose(self):
        return self.start.copy(), np.eye(3)

    def pose(self, state):
        return state.p

    def surge_speed(self, state) -> np.ndarray:
        """The world-x velocity of O (the initial heading), as the free body records U per step."""
        return state.qvel[:, 0]

    def motion(self, before, state) -> dict[str, Any]:
        """``p0``, ``p1`` (N, 3) positions before and after (m), ``R1`` the attitude after, ``dx``
        the progress along the initial heading +x (m)."""
        return {"p0": before, "p1": state.p, "R1": state.R, "dx": state.p[:, 0] - before[:, 0]}

    def state(self, sim) -> FreeState:
        return FreeState(sim, self.w_max, self.nozzle_limit)


#: The vehicles by the kind of hull (sim.backends.KINDS).
VEHICLES: dict[str, type[Vehicle]] = {"surge": SurgeVehicle, "6dof": FreeVehicle}

#: The vehicles' own observation entries (SoftJet-v0, SoftJet3D-v0), before the task's.
VEHICLE_OBSERVATION = SurgeVehicle.observation_entries
VEHICLE_OBSERVATION_3D = FreeVehicle.observation_entries


__all__ = ["table_function", "ARRAYS", "CORE_INFO", "FreeState", "FreeVehicle", "InfoEntry", "MOTOR_INFO", "ObservationEntry",
           "SCALARS", "SPEED_SCALE", "SurgeState", "SurgeVehicle", "VEHICLES", "VEHICLE_OBSERVATION",
           "VEHICLE_OBSERVATION_3D", "Vehicle"]
