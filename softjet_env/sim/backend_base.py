"""What every simulator backend shares, written once: the N vehicles' actuator and shell state,
the readings, per-vehicle coefficients, get_state / set_state and pickling.

Four backends derive from :class:`BackendBase` (surge: ``MujocoSimulator`` on one ``MjData``,
``BatchSimulator`` on ``mujoco.batch``; 6-DOF: ``FreeBodyPhysics``, ``FreeBodyBatch``), through
one of two ways of holding the MuJoCo state: :class:`SingleData` (one ``MjModel`` and ``MjData``,
N = 1) here, :class:`~softjet_env.sim.batch_state.BatchBackend` (``mujoco.batch``, any N). A
backend adds only what its hull maps onto MuJoCo (:meth:`BackendBase.apply_hull_coefficients`)
and its own snapshot fields (:meth:`BackendBase.extra_state` / :meth:`BackendBase.restore_extra`).
The physics-step loops stay in each backend's module. SI units throughout.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from ..errors import ParameterError
from ..physics.actuator import Actuator
from ..physics.hull import SurgeHull
from ..prototypes.prototype import Prototype
from .mjcf import route_mujoco_warnings
from .protocol import ShellState

#: The keywords of the paper's readings (docs/MODEL.md, section 3) every backend takes.
READINGS = ("reengagement", "refill", "loaded_speed", "speed_drop")


def per_vehicle(key: str, value, count: int, unit: str, *, positive: bool) -> np.ndarray:
    """``value`` (scalar or one per selected vehicle) as a float (count,) array, finite and > 0
    (``positive``) or >= 0; anything else raises ParameterError(``key``) quoting it in ``unit``."""
    arr = np.asarray(value, dtype=float)
    if arr.size not in (1, count) or arr.ndim > 1:
        raise ParameterError(key, f"expected one value or {count} (one per selected vehicle), got {value!r}")
    arr = np.broadcast_to(arr.reshape(-1), (count,))
    ok = np.isfinite(arr) & ((arr > 0) if positive else (arr >= 0))
    if not ok.all():
        unit = "" if unit == "-" else f" {unit}"
        raise ParameterError(key, f"must be finite and {'>' if positive else '>='} 0{unit}, got {value!r}")
    return arr


class BackendBase:
    """N vehicles' actuator, shell state, readings and per-vehicle hull coefficients (``c_d``,
    ``added_mass``, (N,) arrays); snapshots and pickling through :meth:`init_arguments`."""

    def setup_vehicles(self, prototype: Prototype, n: int, physics_dt: float, motor_time_constant,
                       readings: dict[str, Any], c_d: float, added_mass: float) -> None:
        """The fields every backend has: ``prototype``, ``n``, ``physics_dt`` (s), ``readings``
        (None values: the prototype's), ``actuator``, ``shell``, ``c_d`` and ``added_mass`` (N,)."""
        if int(n) < 1:
            raise ParameterError("num_envs", f"must be >= 1, got {n!r}")
        self.prototype = prototype
        self.n = int(n)
        self.physics_dt = float(physics_dt)
        # The paper's readings for the actuator (docs/MODEL.md, section 3); None: the prototype's.
        self.readings = {k: readings.get(k) for k in READINGS}
        self._motor_time_constant0 = motor_time_constant
        route_mujoco_warnings()  # not MuJoCo's MUJOCO_LOG.TXT in the current folder
        self.actuator = Actuator(prototype, self.n, motor_time_constant=motor_time_constant, **self.readings)
        self.shell = ShellState(self.actuator, prototype)
        self.c_d = np.full(self.n, float(c_d))
        self.added_mass = np.full(self.n, float(added_mass))

    # -- per-vehicle coefficients -----------------------------------------------------------------
    def selection(self, index) -> tuple[Any, int]:
        """(selector, count) of vehicles ``index``: None for all, else indices (or a bool mask)
        within [0, N)."""
        if index is None:
            return slice(None), self.n
        ids = np.asarray(index).reshape(-1)
        if ids.dtype == np.bool_:
            if ids.size != self.n:
                raise ParameterError("index", f"a mask needs one entry per vehicle ({self.n}), got {index!r}")
            ids = np.nonzero(ids)[0]
        elif ids.size and (ids.dtype.kind not in "iu" or ids.min() < 0 or ids.max() >= self.n):
            raise ParameterError("index", f"vehicle indices must be integers in [0, {self.n}), got {index!r}")
        ids = ids.astype(np.int64)
        return ids, ids.size

    def set_coefficients(self, index=None, *, c_s=None, v_e=None, c_tau=None, c_d=None,
                         added_mass=None, motor_time_constant=None) -> None:
        """Per-vehicle coefficients (SI units; names in ``sim.protocol.COEFFICIENTS``) for all
        vehicles or those in ``index``: scalars or one per selected vehicle. ``c_d`` the drag
        coefficient, ``added_mass`` X_AM (surge; m11 of the 6-DOF hull) (kg)."""
        sel, count = self.selection(index)
        if c_d is not None:
            c_d = per_vehicle("c_d", c_d, count, "-", positive=True)
        if added_mass is not None:
            added_mass = per_vehicle("added_mass", added_mass, count, "kg", positive=False)
        self.actuator.set_coefficients(c_s=c_s, v_e=v_e, c_tau=c_tau, motor_time_constant=motor_time_constant,
                                       index=None if index is None else sel)
        if c_d is not None:
            self.c_d[sel] = c_d
        if added_mass is not None:
            self.added_mass[sel] = added_mass
        if c_d is not None or added_mass is not None:
            self.apply_hull_coefficients(sel, drag=c_d is not None, added_mass=added_mass is not None)

    def apply_hull_coefficients(self, sel, *, drag: bool, added_mass: bool) -> None:
        """Write ``self.c_d[sel]`` (``drag``) and ``self.added_mass[sel]`` (``added_mass``) into
        the backend's MuJoCo model(s)."""
        raise NotImplementedError

    # -- snapshots (pickling, deepcopy) -----------------------------------------------------------
    def init_arguments(self) -> tuple[tuple, dict[str, Any]]:
        """(args, kwargs) that rebuild this simulator with its constructor (before set_state)."""
        raise NotImplementedError

    def extra_state(self) -> dict[str, Any]:
        """The backend's own fields of :meth:`get_state` (copies)."""
        return {}

    def restore_extra(self, state: dict[str, Any]) -> None:
        """Restore :meth:`extra_state`'s fields, after the MuJoCo state and the actuator."""

    def data_state(self) -> dict[str, Any]:
        """The MuJoCo state's fields of :meth:`get_state` (SingleData / BatchBackend)."""
        raise NotImplementedError

    def restore_data(self, state: dict[str, Any]) -> None:
        """Reset the MuJoCo state and write :meth:`data_state`'s fields back."""
        raise NotImplementedError

    def forward(self) -> None:
        """Recompute the derived MuJoCo quantities after a restore."""
        raise NotImplementedError

    def get_state(self) -> dict[str, Any]:
        """Everything needed to continue bit for bit (state and per-vehicle coefficients), as arrays."""
        act = self.actuator
        state = self.data_state()
        state.update({
            "actuator": act.get_state(), "shell": self.shell.get_state(),
            "c_s": act.c_s.copy(), "v_e": act.v_e.copy(), "c_tau": act.c_tau.copy(),
            "motor_time_constant": act.motor_time_constant.copy(), "c_d": self.c_d.copy(),
            "added_mass": self.added_mass.copy(),
        })
        state.update(self.extra_state())
        return state

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a :meth:`get_state` snapshot into a simulator of the same prototype, hull and N."""
        self.set_coefficients(c_s=state["c_s"], v_e=state["v_e"], c_tau=state["c_tau"],
                              motor_time_constant=state["motor_time_constant"], c_d=state["c_d"],
                              added_mass=state["added_mass"])
        self.restore_data(state)
        self.actuator.set_state(state["actuator"])
        self.shell.set_state(state["shell"])
        self.restore_extra(state)
        self.forward()

    def __getstate__(self):
        return {"init": self.init_arguments(), "state": self.get_state()}

    def __setstate__(self, snap):
        args, kwargs = snap["init"]
        self.__init__(*args, **kwargs)
        self.set_state(snap["state"])


class SurgeFleetSnapshot:
    """The snapshot fields of the surge backends for any N (``BatchSimulator``, ``DataSimulator``):
    their constructor's arguments and each vehicle's hull body mass (kg), which the shape law
    changes per step. A mixin before :class:`BackendBase` in their bases."""

    def setup_fleet(self, prototype: Prototype, n: int, physics_dt: float, motor_time_constant,
                    readings: dict[str, Any], added_mass_law: str, compile_model) -> None:
        """:meth:`BackendBase.setup_vehicles` plus the fields both surge fleets have: ``model``
        (``compile_model(prototype, physics_dt)``, sim.single's), ``hull_body``, ``hull_geom``,
        ``hull`` (the SurgeHull) and each vehicle's body mass and armature (N, nbody) / (N, nv):
        with ``dof_M0`` given no stage of ``mj_step`` reads them (bit for bit, tests/test_speed.py),
        so they are kept here and written only into a rendered vehicle's model."""
        self.setup_vehicles(prototype, n, physics_dt, motor_time_constant, readings, prototype.c_d,
                            prototype.added_mass)
        self.model = m = compile_model(prototype, physics_dt)
        self.hull_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "hull")
        self.hull_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "hull")
        self._body_mass = np.tile(m.body_mass, (self.n, 1))
        self._armature = np.tile(m.dof_armature, (self.n, 1))
        self.hull = SurgeHull.from_prototype(prototype, added_mass_law=added_mass_law)

    def init_arguments(self) -> tuple[tuple, dict[str, Any]]:
        return ((self.prototype, self.n),
                dict(physics_dt=self.physics_dt, motor_time_constant=self._motor_time_constant0,
                     nthread=self.nthread, added_mass_law=self.hull.added_mass_law, **self.readings))

    def extra_state(self) -> dict[str, Any]:
        return {"body_mass": self._body_mass[:, self.hull_body].copy()}

    def restore_extra(self, state: dict[str, Any]) -> None:
        self.set_mass(state["body_mass"])


class SingleData(BackendBase):
    """A backend on one ``MjModel`` ``model`` and ``MjData`` ``data`` (N = 1)."""

    def data_state(self) -> dict[str, Any]:
        d = self.data
        return {"qpos": d.qpos.copy(), "qvel": d.qvel.copy(), "time": np.array([d.time]),
                "warning": d.warning.number.copy()}

    def restore_data(self, state: dict[str, Any]) -> None:
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = state["qpos"]
        self.data.qvel[:] = state["qvel"]
        self.data.time = float(np.asarray(state["time"]).reshape(-1)[0])
        for w, number in zip(self.data.warning, state["warning"], strict=True):
            w.number = int(number)

    def forward(self) -> None:
        mujoco.mj_forward(self.model, self.data)
        self.update_visuals()

    def update_visuals(self) -> None:
        """Rendering-only updates of the model after a state change (none by default)."""


__all__ = ["READINGS", "BackendBase", "SingleData", "SurgeFleetSnapshot", "per_vehicle"]
