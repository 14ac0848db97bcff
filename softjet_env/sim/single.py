"""One vehicle on one MuJoCo model: :class:`MujocoSimulator`, the N = 1 backend.

MuJoCo carries the hull's side of eq 9 (the model is built by :mod:`softjet_env.sim.mjcf`); the jet
thrust from :mod:`softjet_env.physics.actuator` is written to the joint's generalized force before
every step: a force along the hull axis at the nozzle has exactly that generalized force on a
surge-only hull and no moment about it. The hot loop writes two floats and calls ``mj_step`` per
physics step, nothing else; with numba installed (:mod:`softjet_env.compiled`) one compiled call
runs the interval's steps (:class:`_CompiledLoop`), bit for bit the Python loop kept below.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from .. import compiled
from ..errors import ParameterError
from ..physics.actuator import IntervalResult
from ..physics.hull import SurgeHull
from ..prototypes.prototype import Prototype
from .backend_base import SingleData
from .data_loop import loop_supported, mj_step_address, run_vehicles
from .hull_mapping import blunt_drag, dof_m0, end_interval, surge_inputs, write_step
from .mjcf import FLUID_BLUNT, build_mjcf, hull_only_model

#: MuJoCo warnings that mean the state is no longer trustworthy (with autoreset disabled MuJoCo
#: keeps integrating after them instead of resetting the data); every backend checks them.
BAD_STATE_WARNINGS = (int(mujoco.mjtWarning.mjWARN_BADQACC), int(mujoco.mjtWarning.mjWARN_BADQPOS),
                       int(mujoco.mjtWarning.mjWARN_BADQVEL))



# -- the compiled loop ------------------------------------------------------------------------------
# sim/data_loop.py's loop over N MjData of one model, here over the one (N = 1): it calls MuJoCo's C
# mj_step from numba and holds the GIL, so MuJoCo's Python warning callback runs inside it as
# inside the binding's call (sim/data_loop.py says why calling C directly is safe).

_NO_ROWS = np.zeros((0, 0))      # no rate term (the constant law)
_NO_VEHICLES = np.zeros(0)       # no per-vehicle drag written by the loop (the model holds it)
_NO_COUNTS = np.zeros((0, 0), dtype=np.int64)  # no warning counts (the callback logs them)


class _CompiledLoop:
    """The physics steps of one control interval in one compiled call, for one model and data.

    Bit for bit :meth:`MujocoSimulator.step`'s Python loop (tests/test_single_loop.py). Holds the
    model and data (so their pointers stay valid) and the loop's leading arguments.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, address: int):
        self.model, self.data = model, data

        def one(v):
            return np.array([v], dtype=np.int64)

        self._head = (address, model._address, one(data._address), one(data.qfrc_applied.ctypes.data),
                      one(data.qvel.ctypes.data), one(data.warning.number.ctypes.data), model.dof_M0,
                      model.dof_damping, model.dof_damping, _NO_VEHICLES)  # (no drag per vehicle: the
        # fluid argument is never written, the model holds the drag set_coefficients wrote)

    @classmethod
    def bind(cls, model: mujoco.MjModel, data: mujoco.MjData) -> _CompiledLoop | None:
        """The loop for ``model`` and ``data``, or None where the Python loop must run (numba or
        the library missing, a model other than one slide joint, a stage that allocates per state
        left on, a model whose step raises: :func:`~softjet_env.sim.data_loop.loop_supported`)."""
        if not (compiled.available() and loop_supported(model)):
            return None
        return cls(model, data, mj_step_address())

    def constant(self, thrust: np.ndarray, mass: np.ndarray, speeds: np.ndarray) -> None:
        """Step with dof_M0 = ``mass`` (kg) and force ``thrust`` (N) per step, (n_steps, 1) arrays;
        U (m/s) at each step's end into ``speeds`` (n_steps, 1)."""
        run_vehicles(*self._head, thrust, mass, _NO_ROWS, 0.0, speeds, _NO_COUNTS, 0, 1)

    def shape(self, thrust: np.ndarray, mass: np.ndarray, half: np.ndarray, d0: float,
              speeds: np.ndarray) -> None:
        """The shape added-mass law's steps: also the force ``half`` U and the damping d0 - ``half``
        (kg/s) per step (MujocoSimulator.step), the damping d0 restored after."""
        run_vehicles(*self._head, thrust, mass, half, d0, speeds, _NO_COUNTS, 0, 1)


def skip_unused_stages(model: mujoco.MjModel) -> mujoco.MjModel:
    """Disable the collision and constraint stages of ``model`` when it can have neither, in place.

    The hull model has no geom that collides (contype = conaffinity = 0), no equality, no joint
    limit, no friction loss and no tendon, so MuJoCo's broadphase and constraint assembly run on
    nothing every step; skipping them changes no number (tests/test_speed.py) and saves about 15 %
    of ``mj_step`` on this 1-DOF model (docs/SCALING.md, "Speed"). A model that could collide or
    has a constraint is left as it is.
    """
    collides = bool(np.any(model.geom_contype != 0) or np.any(model.geom_conaffinity != 0))
    constrained = bool(model.neq > 0 or model.ntendon > 0 or np.any(model.jnt_limited != 0)
                       or np.any(model.dof_frictionloss != 0.0))
    flags = 0
    if not collides:
        flags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    if not collides and not constrained:
        flags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    model.opt.disableflags |= flags
    return model


def compile_model(prototype: Prototype, physics_dt: float) -> mujoco.MjModel:
    """The hull model of ``prototype`` (:func:`~softjet_env.sim.mjcf.build_mjcf`) with the unused
    stages skipped (:func:`skip_unused_stages`), as both simulators step it."""
    return skip_unused_stages(mujoco.MjModel.from_xml_string(build_mjcf(prototype, physics_dt)))


def _one(name: str, value, index) -> float:
    """The single vehicle's value from a scalar or a (1,) array."""
    if index is not None and np.asarray(index).reshape(-1).tolist() not in ([0], [], [True]):
        raise ParameterError("index", f"a single-vehicle simulator has only vehicle 0, got {index!r}")
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.size != 1:
        raise ParameterError(name, f"expected one value, got {value!r}")
    return float(arr[0])


class MujocoSimulator(SingleData):
    """One vehicle: the MuJoCo hull plus the shell actuator (the :class:`~softjet_env.sim.protocol.Simulator`
    protocol with N = 1). It knows nothing of rewards or spaces."""

    n = 1
    #: False: :meth:`step` runs the Python loop (the reference) even where the compiled loop is
    #: available and :mod:`softjet_env.compiled` is on, e.g. to compare the two with every other
    #: compiled kernel on (per instance; copies keep it).
    use_compiled_loop: bool = True

    def __init__(self, prototype: Prototype, *, physics_dt: float = 1e-3,
                 motor_time_constant: float = 0.05, reengagement: str | None = None,
                 refill: str | None = None, loaded_speed: str | None = None,
                 speed_drop: float | None = None, added_mass_law: str = "constant"):
        self.setup_vehicles(prototype, 1, physics_dt, motor_time_constant,
                            dict(reengagement=reengagement, refill=refill, loaded_speed=loaded_speed,
                                 speed_drop=speed_drop), prototype.c_d, prototype.added_mass)
        self.model = compile_model(prototype, physics_dt)
        self.data = mujoco.MjData(self.model)
        self.hull_body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "hull")
        self.hull_geom = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, "hull")
        self.shell_geom = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, "shell")
        self._shell_size0 = self.model.geom_size[self.shell_geom].copy()
        self.hull = SurgeHull.from_prototype(prototype, added_mass_law=added_mass_law)
        self._bind()
        self.last: IntervalResult | None = None

    def _bind(self) -> None:
        # Views held once: attribute access on MuJoCo structs is not free in the hot loop.
        self._body_mass = self.model.body_mass
        self._qfrc = self.data.qfrc_applied
        self._qpos = self.data.qpos
        self._qvel = self.data.qvel
        self._warning = self.data.warning
        self._warning_number = self.data.warning.number  # a live view of the counters
        # MuJoCo 4 takes the mass matrix of a "simple" body (a lone slide joint here) from the
        # compiled constant dof_M0 = body mass + armature, not from body_mass (sim/hull_mapping.py)
        self._dof_m0 = self.model.dof_M0
        self._loop: tuple | None = None  # (model, data, _CompiledLoop or None), bound at first use

    def _compiled_loop(self) -> _CompiledLoop | None:
        """The compiled loop for this model and data, bound once (pointers are per model and
        data: a copied or unpickled simulator binds its own), or None for the Python loop."""
        bound = self._loop
        if bound is None or bound[0] is not self.model or bound[1] is not self.data:
            bound = self._loop = (self.model, self.data, _CompiledLoop.bind(self.model, self.data))
        return bound[2]

    @property
    def physics_loop(self) -> str:
        """Which loop :meth:`step` runs: "compiled" (numba, :mod:`softjet_env.compiled` on) or
        "python" (the reference; without numba, with the switch or :attr:`use_compiled_loop` off,
        or where the compiled loop cannot be set up)."""
        on = self.use_compiled_loop and compiled.enabled() and self._compiled_loop() is not None
        return "compiled" if on else "python"

    # -- coefficients (set_coefficients: sim/backend_base.py) ------------------------------------
    def apply_hull_coefficients(self, sel, *, drag: bool, added_mass: bool) -> None:
        """The hull with the new C_d and X_AM, its blunt drag (C_d / 2) and armature in the model."""
        self.hull = SurgeHull.from_prototype(self.prototype, c_d=float(self.c_d[0]),
                                             added_mass=float(self.added_mass[0]),
                                             added_mass_law=self.hull.added_mass_law)
        self.model.geom_fluid[self.hull_geom, FLUID_BLUNT] = blunt_drag(self.hull.c_d)
        self.model.dof_armature[0] = self.hull.added_mass

    # -- state ----------------------------------------------------------------------------------
    def reset(self, index=None, *, alpha0=0.0, u0=0.0) -> None:
        """Hull at rest at x = 0 (or at speed ``u0`` m/s), crank at ``alpha0`` rad (the shell at eps_c(alpha0))."""
        alpha0 = _one("alpha0", alpha0, index)
        u0 = _one("u0", u0, index)
        mujoco.mj_resetData(self.model, self.data)
        self.data.qvel[0] = u0
        self.actuator.reset(alpha=alpha0)
        self.shell.reset()
        # the water held by the taut cable at alpha0 (Actuator.reset)
        self.set_mass(float(self.hull.body_mass(self.prototype.water_volume(self.actuator.eps.item()))))
        self.last = None
        mujoco.mj_forward(self.model, self.data)
        self.update_visuals()

    @property
    def x(self) -> np.ndarray:
        return self._qpos

    @property
    def u(self) -> np.ndarray:
        return self._qvel

    @property
    def time(self) -> np.ndarray:
        return np.array([self.data.time])

    @property
    def unstable(self) -> np.ndarray:
        return np.array([self.is_unstable()])

    def is_unstable(self) -> bool:
        """True once MuJoCo flagged a bad acceleration, position or speed, or x or U is non-finite."""
        w = self._warning_number
        a, b, c = BAD_STATE_WARNINGS
        return (w.item(a) > 0 or w.item(b) > 0 or w.item(c) > 0
                or not (math.isfinite(self._qpos.item(0)) and math.isfinite(self._qvel.item(0))))

    def set_mass(self, body_mass: float) -> None:
        """Set the hull body's mass M_th + rho V (kg) for the next step."""
        self._body_mass[self.hull_body] = body_mass
        self._dof_m0[0] = dof_m0(body_mass, self.model.dof_armature[0])

    def step(self, omega_command, n_steps: int) -> IntervalResult:
        """Advance ``n_steps`` physics steps at the commanded crank speed (rad/s)."""
        res = self.actuator.advance(omega_command, self.physics_dt, n_steps)
        self.shell.record(res)
        inputs = surge_inputs(self.hull, self.hull.added_mass, res)
        # the compiled loop where numba is installed and switched on, else the Python loop (the
        # reference): both write the same per-step inputs, step for step
        loop = self._compiled_loop() if self.use_compiled_loop and compiled.enabled() else None
        speeds = np.empty((n_steps, 1))
        if loop is not None and inputs.half is None:
            loop.constant(inputs.thrust, inputs.m0, speeds)
        elif loop is not None:
            loop.shape(inputs.thrust, inputs.m0, inputs.half, inputs.d0, speeds)
        else:
            m, d = self.model, self.data
            m0, qf, damping, qv = self._dof_m0, self._qfrc, m.dof_damping, self._qvel
            for j in range(n_steps):
                write_step(inputs, j, m0, qf, damping, qv)
                mujoco.mj_step(m, d)
                speeds[j] = qv
            end_interval(inputs, damping)
        self._body_mass[self.hull_body] = inputs.body_mass_end[0]
        # U at every step's end, for the energy accounting (tau U, k |U|^3): one read of a float
        # per physics step (about 1 % of the step's cost, eval/bench_step.py).
        res.hull_speed = speeds
        self.last = res
        return res

    # -- snapshots (pickling, deepcopy): sim/backend_base.py, plus these fields ---------------------
    def init_arguments(self) -> tuple[tuple, dict]:
        return ((self.prototype,),
                dict(physics_dt=self.physics_dt, motor_time_constant=self._motor_time_constant0,
                     added_mass_law=self.hull.added_mass_law, **self.readings))

    def extra_state(self) -> dict:
        return {"body_mass": np.array([self.model.body_mass[self.hull_body]])}

    def restore_extra(self, state: dict) -> None:
        self.set_mass(float(state["body_mass"][0]))

    def __getstate__(self):
        return {**super().__getstate__(), "use_compiled_loop": self.use_compiled_loop}

    def __setstate__(self, snap):
        super().__setstate__(snap)
        self.use_compiled_loop = bool(snap.get("use_compiled_loop", True))

    # -- rendering ------------------------------------------------------------------------------
    def update_visuals(self) -> None:
        """Shrink and recolour the shell with its contraction (rendering only)."""
        shell_visuals(self.model, self.shell_geom, self._shell_size0, self.prototype, self.actuator.eps[0])


def shell_visuals(model, shell_geom: int, size0, prototype: Prototype, eps: float) -> None:
    """Shrink and recolour the shell geom of ``model`` for contraction ``eps`` (m)."""
    p = prototype
    frac = float(eps / max(p.geometric_limit, 1e-12))
    vol = float(p.water_volume(eps) / p.v_max)
    size = np.array(size0, dtype=float)
    size[1:] *= math.sqrt(max(vol, 0.05)) if math.isfinite(vol) else 1.0
    model.geom_size[shell_geom] = size
    k = min(1.0, 3.0 * frac) if math.isfinite(frac) else 0.0
    model.geom_rgba[shell_geom] = (0.95, 0.62 - 0.35 * k, 0.35 - 0.2 * k, 0.55)


__all__ = ["MujocoSimulator", "build_mjcf", "compile_model", "hull_only_model", "shell_visuals",
           "skip_unused_stages"]
