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
from ..prototypes.prototype import Prototype

#: Names :meth:`Simulator.set_coefficients` takes (SI units): C_s (-), V_e (m/s^2), C_tau (-),
#: C_d (-), X_AM (kg), the motor time constant (s).
COEFFICIENTS = ("c_s", "v_e", "c_tau", "c_d", "added_mass", "motor_time_constant")


@runtime_checkable
class Simulator(Protocol):
    """N hulls and their shell actuators (docs/MODEL.md), no rewards and no spaces."""

    n: int                  # number of vehicles
    prototype: Prototype
    physics_dt: float       # s
    actuator: Actuator      # the N shells; its state arrays are (N,)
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


__all__ = ["COEFFICIENTS", "Simulator"]
