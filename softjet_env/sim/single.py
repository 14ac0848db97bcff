"""One vehicle on one MuJoCo model: :class:`MujocoSimulator`, the N = 1 backend.

MuJoCo carries the hull's side of eq 9 (the model is built by :mod:`softjet_env.sim.mjcf`); the jet
thrust from :mod:`softjet_env.physics.actuator` is written to the joint's generalized force before
every step: a force along the hull axis at the nozzle has exactly that generalized force on a
surge-only hull and no moment about it. The hot loop writes two floats and calls ``mj_step`` per
physics step, nothing else; with numba installed (:mod:`softjet_env.compiled`) one compiled call
runs the interval's steps (:class:`_CompiledLoop`), bit for bit the Python loop kept below.
"""

from __future__ import annotations

import ctypes
import glob
import logging
import math
import os

import mujoco
import numpy as np

from .. import compiled
from ..errors import ParameterError
from ..physics.actuator import IntervalResult
from ..physics.hull import SurgeHull
from ..prototypes.prototype import Prototype
from .backend_base import SingleData
from .hull_mapping import blunt_drag, dof_m0, end_interval, surge_inputs, write_step
from .mjcf import FLUID_BLUNT, build_mjcf, hull_only_model

#: MuJoCo warnings that mean the state is no longer trustworthy (with autoreset disabled MuJoCo
#: keeps integrating after them instead of resetting the data); every backend checks them.
BAD_STATE_WARNINGS = (int(mujoco.mjtWarning.mjWARN_BADQACC), int(mujoco.mjtWarning.mjWARN_BADQPOS),
                       int(mujoco.mjtWarning.mjWARN_BADQVEL))


_log = logging.getLogger(__name__)

# -- the compiled loop ------------------------------------------------------------------------------
# The Python binding's ``mujoco.mj_step`` costs ~0.6-1 us per call on top of the physics (~3 us a
# step here, docs/SCALING.md, "Speed"); a numba loop calls MuJoCo's C ``mj_step`` directly, with
# the raw mjModel*/mjData* pointers, and writes the per-step inputs into numpy views of the same
# C arrays the Python loop writes.
#
# What calling C directly gives up, and why it is safe here:
# - The GIL stays held (no ``nogil``): MuJoCo's warning callback (sim/mjcf.route_mujoco_warnings)
#   is Python and runs inside the loop as it does inside the binding's call; the bad-state
#   counters in ``data.warning`` are MuJoCo's own either way (is_unstable reads them).
# - MuJoCo *errors* (mju_error) are not caught: the binding turns them into mujoco.FatalError by
#   installing a thread-local handler around each of its calls; outside such a call MuJoCo's
#   default handler appends to MUJOCO_LOG.TXT in the current folder and exits the process
#   (checked with MuJoCo 4.0.1 and an invalid integrator). mj_step raises errors only for the
#   model's structure (integrator, arena size, plugins) and for running out of arena memory. The
#   arena use of a step depends on the state only through contacts and constraints, and the loop is
#   bound only to models with both stages disabled (skip_unused_stages does so for the hull) and
#   after one probe step of the same model through the binding (_CompiledLoop.bind): a model that
#   would raise steps in Python and raises FatalError as before. The values the loop writes (mass,
#   force, damping) and any state reach MuJoCo as numbers: NaN, inf, 1e300, zero or negative
#   masses only raise warnings (BADQACC, BADQVEL, BADQPOS, INERTIA) and never an error
#   (tests/test_single_loop.py runs them in a subprocess). NaN commands are refused upstream anyway
#   (Actuator.advance, EnvCore).


def _mujoco_library():
    """MuJoCo's shared library as loaded by the Python binding (ctypes), or None.

    The same file as the binding's: dlopen returns the process's existing copy, so MuJoCo's global
    state (the warning callback) is the binding's; checked through ``mju_user_warning``.
    """
    folder = os.path.dirname(mujoco.__file__)
    names = sorted(glob.glob(os.path.join(folder, "libmujoco.so*"))
                   + glob.glob(os.path.join(folder, "libmujoco*.dylib"))
                   + glob.glob(os.path.join(folder, "mujoco.dll")))
    if not names:
        _log.debug("compiled loop off: no MuJoCo library in %s", folder)
        return None
    lib = ctypes.CDLL(names[0])
    if (mujoco.get_mju_user_warning() is not None
            and not ctypes.c_void_p.in_dll(lib, "mju_user_warning").value):
        _log.debug("compiled loop off: %s is not the copy of MuJoCo the binding uses", names[0])
        return None
    return lib


if compiled.available():
    from llvmlite import ir as _ir
    from numba import types as _nb_types
    from numba.extending import intrinsic as _intrinsic

    @_intrinsic
    def _call_pp(typingctx, fn, a, b):
        """Call the C function at address ``fn`` as ``void fn(void*, void*)`` on addresses ``a, b``.

        The address is a run-time argument, not a constant of the compiled code (as a ctypes
        function object would be), so the kernels can be cached to disk across processes.
        """
        if not all(isinstance(t, _nb_types.Integer) for t in (fn, a, b)):
            return None

        def codegen(context, builder, signature, args):
            vp = _ir.IntType(8).as_pointer()
            fnty = _ir.FunctionType(_ir.VoidType(), [vp, vp])
            f = builder.inttoptr(args[0], fnty.as_pointer())
            builder.call(f, [builder.inttoptr(args[1], vp), builder.inttoptr(args[2], vp)])
            return context.get_dummy_value()

        return _nb_types.void(fn, a, b), codegen

    @compiled.njit
    def _steps_constant(fn, m, d, m0, qfrc, qvel, thrust, mass, speeds):  # pragma: no cover - compiled
        # hull_mapping.write_step of the constant law (no rate term), step for step; the interval's
        # arrays are (n_steps, 1), as surge_inputs and IntervalResult hold them (no views to make)
        for i in range(thrust.shape[0]):
            m0[0] = mass[i, 0]
            qfrc[0] = thrust[i, 0]
            _call_pp(fn, m, d)
            speeds[i, 0] = qvel[0]

    @compiled.njit
    def _steps_shape(fn, m, d, m0, qfrc, qvel, damping, thrust, mass, half, d0,
                     speeds):  # pragma: no cover - compiled
        # hull_mapping.write_step with the rate term, step for step
        for i in range(thrust.shape[0]):
            m0[0] = mass[i, 0]
            c = half[i, 0]
            qfrc[0] = thrust[i, 0] + c * qvel[0]
            damping[0] = d0 - c
            _call_pp(fn, m, d)
            speeds[i, 0] = qvel[0]
        damping[0] = d0


_MJ_STEP: dict = {}  # "address": int or None, found once per process; "fn": keeps the library loaded


def _mj_step_address() -> int | None:
    """The address of MuJoCo's C ``mj_step``, with both kernels compiled, or None (logged at
    debug level) if anything of that fails: then the Python loop runs."""
    if "address" not in _MJ_STEP:
        address = None
        try:
            lib = _mujoco_library()
            if lib is not None:
                fn = lib.mj_step
                fn.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
                fn.restype = None
                # compile (or load from numba's cache) both kernels now, on zero steps, so that a
                # failure turns the loop off here and not in the middle of an interval
                empty, one = np.empty((0, 1)), np.zeros(1)
                fn_address = ctypes.cast(fn, ctypes.c_void_p).value
                _steps_constant(fn_address, 0, 0, one, one, one, empty, empty, empty)
                _steps_shape(fn_address, 0, 0, one, one, one, one, empty, empty, empty, 0.0, empty)
                _MJ_STEP["fn"] = fn
                address = fn_address
        except Exception as exc:  # noqa: BLE001 - whatever fails here, the Python loop runs
            _log.debug("compiled loop off: %r", exc)
        _MJ_STEP["address"] = address
    return _MJ_STEP["address"]


class _CompiledLoop:
    """The physics steps of one control interval in one compiled call, for one model and data.

    Bit for bit :meth:`MujocoSimulator.step`'s Python loop (tests/test_single_loop.py). Holds the
    model and data (so their pointers stay valid) and numpy views of the fields the loop writes.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, address: int):
        self.model, self.data = model, data
        self._args = (address, model._address, data._address, model.dof_M0, data.qfrc_applied,
                      data.qvel)
        self._damping = model.dof_damping

    @classmethod
    def bind(cls, model: mujoco.MjModel, data: mujoco.MjData) -> _CompiledLoop | None:
        """The loop for ``model`` and ``data``, or None where the Python loop must run (numba or
        the library missing, a model other than one slide joint, a stage that allocates per state
        left on, a model whose step raises)."""
        address = _mj_step_address() if compiled.available() else None
        if address is None:
            return None
        skipped = int(mujoco.mjtDisableBit.mjDSBL_CONTACT) | int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
        if (model.nv != 1 or model.opt.disableflags & skipped != skipped):
            _log.debug("compiled loop off for this model (nv=%d, disableflags=%d)", model.nv,
                       model.opt.disableflags)
            return None
        try:  # a structural error (mju_error) must surface as FatalError in the Python loop
            mujoco.mj_step(model, mujoco.MjData(model))
        except Exception as exc:  # noqa: BLE001 - mujoco.FatalError, or MjData's allocation
            _log.debug("compiled loop off: the model's step raises %r", exc)
            return None
        return cls(model, data, address)

    def constant(self, thrust: np.ndarray, mass: np.ndarray, speeds: np.ndarray) -> None:
        """Step with dof_M0 = ``mass`` (kg) and force ``thrust`` (N) per step, (n_steps, 1) arrays;
        U (m/s) at each step's end into ``speeds`` (n_steps, 1)."""
        _steps_constant(*self._args, thrust, mass, speeds)

    def shape(self, thrust: np.ndarray, mass: np.ndarray, half: np.ndarray, d0: float,
              speeds: np.ndarray) -> None:
        """The shape added-mass law's steps: also the force ``half`` U and the damping d0 - ``half``
        (kg/s) per step (MujocoSimulator.step), the damping d0 restored after."""
        a = self._args
        _steps_shape(*a[:6], self._damping, thrust, mass, half, d0, speeds)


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
        # U at every step's end, for the energy accounting (tau U, k |U|^3)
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
