"""N vehicles of one prototype on ``mujoco.batch``: :class:`BatchSimulator`.

The shell actuator computes all N vehicles in one kernel call (:class:`~softjet_env.physics.actuator.Actuator`);
MuJoCo 4's :class:`mujoco.batch.Batch` steps the N hulls on a thread pool. Per physics step the
per-vehicle mass (``dof_M0``, expanded per simulation, see docs/MODEL.md section 5) and thrust
(``qfrc_applied``) are written for all N at once and the batch takes one step. Per-vehicle drag
coefficient and added mass are expanded model fields too. For equal parameters and inputs vehicle
i follows exactly the arithmetic of a single :class:`~softjet_env.sim.single.MujocoSimulator`.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ..physics.actuator import IntervalResult
from ..prototypes.prototype import Prototype
from .backend_base import SurgeFleetSnapshot
from .batch_state import BatchBackend, default_threads
from .hull_mapping import blunt_drag, dof_m0, end_interval, surge_inputs, write_step
from .mjcf import FLUID_BLUNT
from .single import BAD_STATE_WARNINGS, compile_model


class BatchSimulator(SurgeFleetSnapshot, BatchBackend):
    """N hulls plus their shell actuators, stepped a control interval at a time (SI units); the
    :class:`~softjet_env.sim.protocol.Simulator` protocol on ``mujoco.batch``."""

    def __init__(self, prototype: Prototype, n: int, *, physics_dt: float = 1e-3,
                 motor_time_constant=0.05, nthread: int | None = None, reengagement: str | None = None,
                 refill: str | None = None, loaded_speed: str | None = None,
                 speed_drop: float | None = None, added_mass_law: str = "constant"):
        self.setup_fleet(prototype, n, physics_dt, motor_time_constant,
                         dict(reengagement=reengagement, refill=refill, loaded_speed=loaded_speed,
                              speed_drop=speed_drop), added_mass_law, compile_model)
        b = self.bind_batch(nthread)
        self._m0 = b.expand("dof_M0")
        # Each expanded field costs every simulation a copy into the step's model at every call
        # (~5 % of a step each at N = 256, docs/SCALING.md "Speed"): the body mass and armature
        # stay per vehicle outside the batch (setup_fleet); the fluid coefficients are expanded
        # only once a drag coefficient is set.
        self._fluid_field = None
        # per-vehicle damping only for the shape law's implicit half of -U dm_a/dt
        self._damping = b.expand("dof_damping") if added_mass_law != "constant" else None

    def apply_hull_coefficients(self, sel, *, drag: bool, added_mass: bool) -> None:
        """The drag into the per-vehicle fluid model (C_d / 2), X_AM into the per-vehicle armature."""
        if drag:
            self._fluid[sel, self.hull_geom, FLUID_BLUNT] = blunt_drag(self.c_d[sel])
        if added_mass:
            self._armature[sel, 0] = self.added_mass[sel]

    @property
    def _fluid(self) -> np.ndarray:
        """The per-simulation geom_fluid (N, ngeom, 12), expanded at first use."""
        if self._fluid_field is None:
            self._fluid_field = self.batch.expand("geom_fluid")
        return self._fluid_field

    def set_mass(self, body_mass, index=None) -> None:
        sel = slice(None) if index is None else np.asarray(index)
        self._body_mass[sel, self.hull_body] = body_mass
        self._m0[sel, 0] = dof_m0(np.asarray(body_mass), self._armature[sel, 0])

    def reset(self, index=None, *, alpha0=0.0, u0=0.0) -> None:
        """Reset vehicles ``index`` (default all): hull at rest at x = 0 (or speed u0), crank at alpha0."""
        ids = None if index is None else np.asarray(index, dtype=np.int64)
        if ids is not None and ids.size == 0:
            return
        self.batch.reset(ids, stage=mujoco.mjtStage.mjSTAGE_NONE)
        sel = slice(None) if ids is None else ids
        self.qvel[sel, 0] = u0
        self.actuator.reset(ids, alpha=alpha0)
        self.shell.reset(ids)
        self._bad[sel] = False
        water = self.prototype.water_volume(self.actuator.eps[sel])  # V(eps0): see Actuator.reset
        self.set_mass(self.hull.body_mass(water), ids)
        self.batch.forward(ids)

    @property
    def x(self) -> np.ndarray:
        return self.qpos[:, 0]

    @property
    def u(self) -> np.ndarray:
        return self.qvel[:, 0]

    @property
    def time(self) -> np.ndarray:
        return self._time

    @property
    def unstable(self) -> np.ndarray:
        """(N,) bool: a bad acceleration/position/speed warning since the reset, or non-finite x, U."""
        return self._bad | ~(np.isfinite(self.qpos[:, 0]) & np.isfinite(self.qvel[:, 0]))

    def step(self, omega_command, n_steps: int) -> IntervalResult:
        """Advance every vehicle ``n_steps`` physics steps at its commanded crank speed (rad/s)."""
        res = self.actuator.advance(omega_command, self.physics_dt, n_steps)
        self.shell.record(res)
        inputs = surge_inputs(self.hull, self._armature[:, 0], res)
        m0, qf, qv = self._m0[:, 0], self.qfrc[:, 0], self.qvel[:, 0]
        damping = None if self._damping is None else self._damping[:, 0]
        step = self.batch.step
        speeds = np.empty((n_steps, self.n))  # U at each step's end, for the energy accounting
        for j in range(n_steps):
            write_step(inputs, j, m0, qf, damping, qv)
            step()
            speeds[j] = qv
        res.hull_speed = speeds
        end_interval(inputs, damping)
        self._body_mass[:, self.hull_body] = inputs.body_mass_end
        # The batch's warning counters, (nsim, mjNWARNING, (lastinfo, number)), accumulate until a
        # reset, so one read per interval sees every step's warnings.
        self._bad |= (self.batch.warning[:, BAD_STATE_WARNINGS, 1] > 0).any(axis=1)
        return res

    # -- rendering ------------------------------------------------------------------------------
    def vehicle_data(self, i: int, model: mujoco.MjModel | None = None,
                     data: mujoco.MjData | None = None) -> tuple[mujoco.MjModel, mujoco.MjData]:
        """Vehicle i's model (with its coefficients; into ``model`` if given) and a forward-computed
        MjData (into ``data``), for rendering."""
        model = self.batch.get_model(int(i)) if model is None else self.batch.get_model(int(i), model)
        model.body_mass[:] = self._body_mass[int(i)]
        model.dof_armature[:] = self._armature[int(i)]
        data = self.batch.get_data(int(i), data)
        mujoco.mj_forward(model, data)
        return model, data


__all__ = ["BatchSimulator", "default_threads"]
