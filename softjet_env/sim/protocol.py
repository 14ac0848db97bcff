"""The Simulator protocol: N vehicles of one prototype, stepped one control interval at a time.

Every backend (:class:`~softjet_env.sim.single.MujocoSimulator` on one MuJoCo model,
:class:`~softjet_env.sim.batched.BatchSimulator` on ``mujoco.batch``, or one registered by name in
:mod:`~softjet_env.sim.backends`) has this surface, and the
environment core (:mod:`softjet_env.envs.core`) talks to nothing else. Always N vehicles: a
single-vehicle backend has N = 1 and (1,) arrays. SI units throughout.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..physics.actuator import Actuator, IntervalResult
from ..physics.jet import stroke_ratio
from ..prototypes.prototype import Prototype

#: Names :meth:`Simulator.set_coefficients` takes (SI units): C_s (-), V_e (m/s^2), C_tau (-),
#: C_d (-), X_AM (kg), the motor time constant (s).
COEFFICIENTS = ("c_s", "v_e", "c_tau", "c_d", "added_mass", "motor_time_constant")


def _actuator_copy(name: str) -> property:
    """A read-only property: a copy of the actuator's array ``name``."""
    return property(lambda self: getattr(self._actuator, name).copy())


class ShellState:
    """The N shells' state as the environments read it, read-only: every attribute is a fresh
    (N,) array (writing it changes nothing), SI units.

    ``eps`` contraction (m), ``eps_rate`` its rate (m/s), ``eps_max`` the contraction at full crank
    pull C_s 2 l (m), ``alpha`` crank angle (rad), ``crank_speed`` (rad/s), ``taut`` the cable's
    state (bool), ``thrust`` (N) and ``flow`` (outflow, m^3/s) at the last physics step of the last
    interval (0 after a reset), ``water_volume`` (m^3), ``pulses``, ``idle_time`` (s), ``time``
    (s since the reset); ``pulse_volume`` the water ejected by the last completed pulse (m^3, 0
    before the first) and ``stroke_ratio`` its L/D, ejected column length over nozzle diameter
    (-, docs/MODEL.md section 4); ``loaded_speed`` the actuator's loaded-speed reading (str).
    A backend owns one, over its :class:`~softjet_env.physics.actuator.Actuator`, and calls
    :meth:`record` after each interval and :meth:`reset` with its vehicles' reset.
    """

    def __init__(self, actuator: Actuator, prototype: Prototype):
        self._actuator = actuator
        self._prototype = prototype
        self._thrust = np.zeros(actuator.n)
        self._flow = np.zeros(actuator.n)
        self._stroke_one = None  # (inputs, vehicle 0's stroke ratio): stroke_ratio_one's cache
        self.loaded_speed = actuator.loaded_speed

    # -- the backend's side -----------------------------------------------------------------
    def record(self, res: IntervalResult) -> None:
        """Keep the last step's thrust and flow of interval ``res``."""
        self._thrust[:] = res.thrust[-1]
        self._flow[:] = res.flow[-1]

    def reset(self, index=None) -> None:
        """Zero the thrust and flow of vehicles ``index`` (default all)."""
        sel = slice(None) if index is None else index
        self._thrust[sel] = 0.0
        self._flow[sel] = 0.0

    def get_state(self) -> dict[str, np.ndarray]:
        return {"thrust": self._thrust.copy(), "flow": self._flow.copy()}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        self._thrust[:] = state["thrust"]
        self._flow[:] = state["flow"]

    # -- what the environments read ---------------------------------------------------------
    @property
    def n(self) -> int:
        return self._actuator.n

    eps = _actuator_copy("eps")
    eps_rate = _actuator_copy("eps_rate")
    eps_max = _actuator_copy("eps_max")
    alpha = _actuator_copy("alpha")
    crank_speed = _actuator_copy("crank_speed")
    taut = _actuator_copy("taut")
    pulses = _actuator_copy("pulses")
    idle_time = _actuator_copy("idle_time")
    time = _actuator_copy("time")
    thrust = property(lambda self: self._thrust.copy())
    flow = property(lambda self: self._flow.copy())

    @property
    def water_volume(self) -> np.ndarray:
        return np.asarray(self._prototype.water_volume(self._actuator.eps), dtype=float)

    @property
    def pulse_volume(self) -> np.ndarray:
        return self._actuator.pulse_volume

    @property
    def stroke_ratio(self) -> np.ndarray:
        return stroke_ratio(self._actuator.pulse_volume, self._prototype.nozzle_area)

    def stroke_ratio_one(self) -> float:
        """Vehicle 0's :attr:`stroke_ratio` as a Python float; kept until its inputs change (the
        pulse count, the contraction the pulse tightened at, the full pull C_s 2 l): the volume's
        two table lookups cost ~20 us, the single-vehicle step reads it every step."""
        a = self._actuator
        key = (a.pulses.item(0), a.pulse_eps.item(0), a.eps_max.item(0))
        cached = self._stroke_one
        if cached is None or cached[0] != key:
            cached = self._stroke_one = (key, self.stroke_ratio.item(0))
        return cached[1]

    def one(self) -> tuple[float, float, float, float, float, bool]:
        """Vehicle 0's (alpha rad, eps m, eps_rate m/s, eps_max m, crank speed rad/s, taut) as
        Python values (the single-vehicle environments' hot path: no arrays)."""
        a = self._actuator
        crank_speed, taut = a.crank_state_one()
        return a.alpha.item(0), a.eps.item(0), a.eps_rate.item(0), a.eps_max.item(0), crank_speed, taut

    def counters_one(self) -> tuple[int, float]:
        """Vehicle 0's (pulses, idle time s) as Python values."""
        a = self._actuator
        return a.pulses.item(0), a.idle_time.item(0)


@runtime_checkable
class Simulator(Protocol):
    """N hulls and their shell actuators (docs/MODEL.md), no rewards and no spaces."""

    n: int                  # number of vehicles
    prototype: Prototype
    physics_dt: float       # s
    shell: ShellState       # the N shells' state, read-only (N,) arrays
    model: Any              # a mujoco.MjModel of one vehicle: the adapters check camera names on it

    @property
    def x(self) -> np.ndarray:
        """Surge positions (N,) (m); may be a live view, copy it to keep it."""

    @property
    def u(self) -> np.ndarray:
        """Surge speeds (N,) (m/s)."""

    @property
    def time(self) -> np.ndarray:
        """Simulated times since each vehicle's reset (N,) (s)."""

    @property
    def unstable(self) -> np.ndarray:
        """(N,) bool: the vehicle's MuJoCo state was flagged bad (a warning) or is non-finite."""

    def reset(self, index=None, *, alpha0=0.0, u0=0.0) -> None:
        """Restart vehicles ``index`` (default all) at x = 0 with speed ``u0`` (m/s) and the crank at
        ``alpha0`` (rad, in [0, pi)); scalars or one value per selected vehicle."""

    def step(self, omega_command, n_steps: int) -> IntervalResult:
        """Advance every vehicle ``n_steps`` physics steps at its commanded crank speed (rad/s,
        scalar or (N,)); per-step outputs are (n_steps, N) arrays."""

    def set_coefficients(self, index=None, *, c_s=None, v_e=None, c_tau=None, c_d=None,
                         added_mass=None, motor_time_constant=None) -> None:
        """Per-vehicle model coefficients (names in :data:`COEFFICIENTS`) for vehicles ``index``."""

    def get_state(self) -> dict[str, Any]:
        """Everything needed to continue bit for bit (state and coefficients), as arrays."""

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a :meth:`get_state` snapshot into a simulator of the same prototype and N."""


@runtime_checkable
class FreeBodySimulator(Protocol):
    """N hulls free in six DOF with their shells and nozzle servos (docs/MODEL_6DOF.md): the
    surge protocol's always-N surface over the free joint's state. Every state is an (N, ...)
    array, for N = 1 too (FreeBodyPhysics and FreeBodyBatch, sim/free_body.py)."""

    n: int
    prototype: Prototype
    physics_dt: float       # s
    shell: ShellState
    model: Any              # one vehicle's mujoco.MjModel
    hull: Any               # the physics.free_hull.FreeHull
    servo: Any              # the physics.free_hull.NozzleServo of the N nozzles; ``angles`` (N, 2) rad

    @property
    def qpos(self) -> np.ndarray:
        """(N, 7) the free joint's positions (m) and quaternions (w, x, y, z), world frame."""

    @property
    def qvel(self) -> np.ndarray:
        """(N, 6) world linear velocity of O (m/s), body angular velocity (rad/s)."""

    @property
    def time(self) -> np.ndarray:
        """(N,) simulated times since each vehicle's reset (s)."""

    @property
    def unstable(self) -> np.ndarray:
        """(N,) bool: a MuJoCo bad-state warning since the reset or a non-finite state."""

    def reset(self, index=None, *, alpha0=0.0, position=(0.0, 0.0, 0.0), attitude=(0.0, 0.0, 0.0),
              velocity=(0.0, 0.0, 0.0), angular_velocity=(0.0, 0.0, 0.0)) -> None:
        """Restart vehicles ``index`` (default all): crank at ``alpha0`` (rad, scalar or one per
        selected vehicle), at ``position`` (m), ``attitude`` (roll, pitch, yaw, rad), body-axes
        ``velocity`` (m/s) and ``angular_velocity`` (rad/s), the nozzle centred."""

    def step(self, omega_command, n_steps: int, nozzle_command=None) -> IntervalResult:
        """Advance every vehicle ``n_steps`` physics steps: crank commands (rad/s, scalar or (N,)),
        nozzle (pitch, yaw) commands (rad, (2,) or (N, 2)); per-step outputs (n_steps, N)."""

    def set_coefficients(self, index=None, *, c_s=None, v_e=None, c_tau=None, c_d=None,
                         added_mass=None, motor_time_constant=None) -> None:
        """As :meth:`Simulator.set_coefficients`; ``added_mass`` is m11 (kg)."""

    def set_current(self, current, index=None) -> None:
        """The water's velocity (m/s, world) for vehicles ``index`` (default all) from now on:
        (3,) or (count, 3); a time-varying current (docs/REALISM.md section 3) is set per interval."""

    @property
    def water_velocity(self) -> np.ndarray:
        """(N, 3) the current (m/s, world) each vehicle swims in."""

    def get_state(self) -> dict[str, Any]:
        """Everything needed to continue bit for bit."""

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a :meth:`get_state` snapshot."""


__all__ = ["COEFFICIENTS", "FreeBodySimulator", "ShellState", "Simulator"]
