"""N vehicles of one prototype on N ``MjData`` of one shared ``MjModel``: :class:`DataSimulator`,
the ``"compiled"`` surge backend (any N, N = 1 included).

The water mass changes at every physics step, so ``mujoco.batch`` has to be called once per step
(about 0.6 of its ``nstep`` throughput at N = 64 on two threads, docs/SCALING.md "Speed, issue 24
item 4"). Here one compiled call (:func:`~softjet_env.sim.data_loop.run_vehicles_nogil`, the single
simulator's loop generalized to N data) runs a whole control interval: one vehicle's steps after
another, the vehicle's ``dof_M0`` (and rate term, and blunt drag) written into the shared model
before each C ``mj_step`` of its data, the same per-step inputs
(:func:`~softjet_env.sim.hull_mapping.surge_inputs`) as the other surge backends, bit for bit
(tests/test_many.py). With ``nthread`` > 1 the vehicles are split into contiguous blocks, one per
thread, each thread on its own copy of the model (the loop writes the model's per-vehicle
fields); the loop releases the GIL, so other Python threads (the Fig 21 sweep's prototypes) run
meanwhile. MuJoCo's warnings are counted per data as always and logged after the loop
(:class:`~softjet_env.sim.data_loop.quiet_warnings`).
"""

from __future__ import annotations

import copy
import itertools
import weakref
from concurrent.futures import ThreadPoolExecutor

import mujoco
import numpy as np

from .. import compiled
from ..physics.actuator import IntervalResult
from ..prototypes.prototype import Prototype
from .backend_base import BackendBase, SurgeFleetSnapshot
from .batch_state import default_threads
from .data_loop import (
    gather,
    loop_supported,
    mj_step_address,
    mujoco_warnings,
    quiet_warnings,
    run_vehicles_nogil,
    warning_messages,
)
from .hull_mapping import blunt_drag, dof_m0, end_interval, surge_inputs, write_step
from .mjcf import FLUID_BLUNT, log_mujoco_warning
from .single import BAD_STATE_WARNINGS, compile_model

_NO_ROWS = np.zeros((0, 0))  # no rate term (the constant law)
_NO_VEHICLES = np.zeros(0)   # no per-vehicle drag (the model's)



class DataSimulator(SurgeFleetSnapshot, BackendBase):
    """N hulls plus their shell actuators on N MjData of one model, stepped a control interval at
    a time (SI units); the :class:`~softjet_env.sim.protocol.Simulator` protocol for any N.

    ``nthread``: threads of the physics loop (None: every core, as ``mujoco.batch``).
    ``datas`` are the vehicles' MjData; ``model`` the shared model (one vehicle's, for camera
    checks; :meth:`vehicle_data` gives a vehicle's own model and data for rendering).
    """

    #: False: :meth:`step` runs the Python loop through the binding (the reference) even where the
    #: compiled loop is available and :mod:`softjet_env.compiled` is on (per instance).
    use_compiled_loop: bool = True

    def __init__(self, prototype: Prototype, n: int, *, physics_dt: float = 1e-3,
                 motor_time_constant=0.05, nthread: int | None = None, reengagement: str | None = None,
                 refill: str | None = None, loaded_speed: str | None = None,
                 speed_drop: float | None = None, added_mass_law: str = "constant"):
        self.setup_fleet(prototype, n, physics_dt, motor_time_constant,
                         dict(reengagement=reengagement, refill=refill, loaded_speed=loaded_speed,
                              speed_drop=speed_drop), added_mass_law, compile_model)
        self.nthread = nthread
        self.datas = [mujoco.MjData(self.model) for _ in range(self.n)]
        # the per-vehicle dof_M0 (written before each step), the blunt drag once a C_d is set
        self._m0 = np.full(self.n, float(self.model.dof_M0[0]))
        self._blunt = _NO_VEHICLES
        self._bad = np.zeros(self.n, dtype=bool)
        self._counts = np.zeros((self.n, mujoco_warnings), dtype=np.int64)  # warnings at the last read
        self._addresses()
        self._loop: tuple | None = None  # (the threads' models, the pool), bound at first use

    def _addresses(self) -> None:
        def column(arrays):
            return np.array([a.ctypes.data for a in arrays], dtype=np.int64)

        ds = self.datas
        self._datas = np.array([d._address for d in ds], dtype=np.int64)
        self._qfrc = column(d.qfrc_applied for d in ds)
        self._qpos = column(d.qpos for d in ds)
        self._qvel = column(d.qvel for d in ds)
        self._warnings = column(d.warning.number for d in ds)

    # -- the loop ---------------------------------------------------------------------------------
    def _threads(self) -> int:
        return max(1, min(self.n, default_threads() if self.nthread is None else int(self.nthread)))

    def _compiled(self) -> tuple | None:
        """(models, pool, blocks) of the compiled loop, bound once, or None for the Python loop."""
        if not (self.use_compiled_loop and compiled.enabled()):
            return None
        if self._loop is None:
            if not loop_supported(self.model):
                self._loop = (None,)
            else:
                t = self._threads()
                models = [self.model] + [copy.copy(self.model) for _ in range(t - 1)]
                pool = None
                if t > 1:
                    pool = ThreadPoolExecutor(max_workers=t - 1, thread_name_prefix="softjet-loop")
                    weakref.finalize(self, pool.shutdown, wait=False)
                # more blocks than threads, taken in turn: a thread descheduled on a shared
                # machine holds back only its block, not a fixed half of the vehicles
                blocks = np.linspace(0, self.n, (1 if t == 1 else min(self.n, 4 * t)) + 1).astype(np.int64)
                self._loop = (models, pool, blocks)
        return None if self._loop[0] is None else self._loop

    @property
    def physics_loop(self) -> str:
        """Which loop :meth:`step` runs: "compiled" or "python" (the reference)."""
        return "compiled" if self._compiled() is not None else "python"

    def _run_compiled(self, loop, inputs, speeds: np.ndarray) -> None:
        models, pool, blocks = loop
        fn = mj_step_address()
        half = _NO_ROWS if inputs.half is None else inputs.half
        counts = np.empty_like(self._counts)
        taken = itertools.count()  # the next block (next() on a count is atomic under the GIL)
        bounds = blocks.tolist()

        def run(thread):
            m = models[thread]  # each thread's own model: the loop writes its per-vehicle fields
            args = (fn, m._address, self._datas, self._qfrc, self._qvel, self._warnings, m.dof_M0,
                    m.dof_damping, m.geom_fluid[self.hull_geom, FLUID_BLUNT:FLUID_BLUNT + 1], self._blunt,
                    inputs.thrust, inputs.m0, half, inputs.d0, speeds, counts)
            while (k := next(taken)) < len(bounds) - 1:
                run_vehicles_nogil(*args, bounds[k], bounds[k + 1])

        with quiet_warnings():
            futures = [pool.submit(run, k) for k in range(1, len(models))] if pool is not None else []
            run(0)
            for f in futures:
                f.result()
        self._note_warnings(counts, log=True)

    def _run_python(self, inputs, speeds: np.ndarray) -> None:
        m = self.model
        m0, damping, fluid = m.dof_M0, m.dof_damping, m.geom_fluid[self.hull_geom]
        blunt0 = float(fluid[FLUID_BLUNT])
        for i, d in enumerate(self.datas):
            if self._blunt.size:
                fluid[FLUID_BLUNT] = self._blunt[i]
            qf, qv = d.qfrc_applied, d.qvel
            col = _Column(inputs, i)
            for j in range(speeds.shape[0]):
                write_step(col, j, m0, qf, damping, qv)
                mujoco.mj_step(m, d)
                speeds[j, i] = qv[0]
            end_interval(inputs, damping)
        fluid[FLUID_BLUNT] = blunt0
        counts = np.array([d.warning.number for d in self.datas], dtype=np.int64)
        self._note_warnings(counts, log=False)  # the callback logged them, inside mj_step

    def _note_warnings(self, counts: np.ndarray, *, log: bool) -> None:
        """The bad-state flags from the warning counters (they accumulate until a reset); with
        ``log``, MuJoCo's message of each warning new since the last read, as its callback would."""
        new = ((counts > 0) & (self._counts == 0)).any(axis=1)
        if log and new.any():
            for i in np.nonzero(new)[0]:
                for message in warning_messages(self.datas[i], self._counts[i]):
                    log_mujoco_warning(message)
        self._counts = counts
        self._bad |= (counts[:, BAD_STATE_WARNINGS] > 0).any(axis=1)

    def step(self, omega_command, n_steps: int) -> IntervalResult:
        """Advance every vehicle ``n_steps`` physics steps at its commanded crank speed (rad/s)."""
        res = self.actuator.advance(omega_command, self.physics_dt, n_steps)
        self.shell.record(res)
        inputs = surge_inputs(self.hull, self._armature[:, 0], res)
        speeds = np.empty((n_steps, self.n))  # U at each step's end, for the energy accounting
        loop = self._compiled()
        if loop is not None:
            self._run_compiled(loop, inputs, speeds)
        else:
            self._run_python(inputs, speeds)
        res.hull_speed = speeds
        self._m0[:] = inputs.m0[-1]
        self._body_mass[:, self.hull_body] = inputs.body_mass_end
        return res

    # -- coefficients (set_coefficients: sim/backend_base.py) ------------------------------------
    def apply_hull_coefficients(self, sel, *, drag: bool, added_mass: bool) -> None:
        """The drag per vehicle (C_d / 2, written by the loop), X_AM into the per-vehicle armature."""
        if drag:
            if not self._blunt.size:
                self._blunt = np.full(self.n, float(self.model.geom_fluid[self.hull_geom, FLUID_BLUNT]))
            self._blunt[sel] = blunt_drag(self.c_d[sel])
        if added_mass:
            self._armature[sel, 0] = self.added_mass[sel]

    def set_mass(self, body_mass, index=None) -> None:
        """The hull bodies' mass M_th + rho V (kg) of vehicles ``index`` (default all)."""
        sel = slice(None) if index is None else np.asarray(index)
        self._body_mass[sel, self.hull_body] = body_mass
        self._m0[sel] = dof_m0(np.asarray(body_mass), self._armature[sel, 0])

    # -- state ----------------------------------------------------------------------------------
    def _ids(self, index) -> np.ndarray:
        return np.arange(self.n) if index is None else np.asarray(index, dtype=np.int64).reshape(-1)

    def reset(self, index=None, *, alpha0=0.0, u0=0.0) -> None:
        """Reset vehicles ``index`` (default all): hull at rest at x = 0 (or speed u0), crank at alpha0."""
        ids = None if index is None else np.asarray(index, dtype=np.int64)
        if ids is not None and ids.size == 0:
            return
        sel = slice(None) if ids is None else ids
        rows = self._ids(ids)
        for i, ui in zip(rows, np.broadcast_to(np.asarray(u0, dtype=float), rows.shape), strict=True):
            d = self.datas[i]
            mujoco.mj_resetData(self.model, d)
            d.qvel[0] = ui
        self.actuator.reset(ids, alpha=alpha0)
        self.shell.reset(ids)
        self._bad[sel] = False
        self._counts[sel] = 0
        water = self.prototype.water_volume(self.actuator.eps[sel])  # V(eps0): see Actuator.reset
        self.set_mass(self.hull.body_mass(water), ids)
        self._forward(rows)

    def _forward(self, ids) -> None:
        """mj_forward of vehicles ``ids``, each with its own dof_M0 and drag in the model."""
        m = self.model
        fluid = m.geom_fluid[self.hull_geom]
        blunt0 = float(fluid[FLUID_BLUNT])
        for i in ids:
            m.dof_M0[0] = self._m0[i]
            if self._blunt.size:
                fluid[FLUID_BLUNT] = self._blunt[i]
            d = self.datas[i]
            mujoco.mj_forward(m, d)  # (through the binding: its warnings are logged by the callback)
            self._counts[i] = d.warning.number
        fluid[FLUID_BLUNT] = blunt0

    def forward(self) -> None:
        self._forward(range(self.n))

    @property
    def x(self) -> np.ndarray:
        return gather(self._qpos, np.empty(self.n))

    @property
    def u(self) -> np.ndarray:
        return gather(self._qvel, np.empty(self.n))

    @property
    def time(self) -> np.ndarray:
        return np.array([d.time for d in self.datas])

    @property
    def unstable(self) -> np.ndarray:
        """(N,) bool: a bad acceleration/position/speed warning since the reset, or non-finite x, U."""
        return self._bad | ~(np.isfinite(self.x) & np.isfinite(self.u))

    # -- snapshots (pickling, deepcopy): sim/backend_base.py; the keys of BatchSimulator's --------
    def data_state(self) -> dict:
        return {"qpos": np.array([d.qpos for d in self.datas]), "qvel": np.array([d.qvel for d in self.datas]),
                "time": self.time, "bad": self._bad.copy()}

    def restore_data(self, state: dict) -> None:
        qpos, qvel = np.asarray(state["qpos"]), np.asarray(state["qvel"])
        times = np.asarray(state["time"], dtype=float).reshape(-1)
        for i, d in enumerate(self.datas):
            mujoco.mj_resetData(self.model, d)
            d.qpos[:] = qpos[i]
            d.qvel[:] = qvel[i]
            d.time = float(times[i])
        self._bad[:] = state["bad"]
        self._counts[:] = 0

    def __getstate__(self):
        return {**super().__getstate__(), "use_compiled_loop": self.use_compiled_loop}

    def __setstate__(self, snap):
        super().__setstate__(snap)
        self.use_compiled_loop = bool(snap.get("use_compiled_loop", True))

    # -- rendering ------------------------------------------------------------------------------
    def vehicle_data(self, i: int, model: mujoco.MjModel | None = None,
                     data: mujoco.MjData | None = None) -> tuple[mujoco.MjModel, mujoco.MjData]:
        """Vehicle i's model (with its coefficients; into ``model`` if given) and a
        forward-computed copy of its data (into ``data``), for rendering."""
        i = int(i)
        model = copy.copy(self.model) if model is None else model
        model.body_mass[:] = self._body_mass[i]
        model.dof_armature[:] = self._armature[i]
        model.dof_M0[0] = self._m0[i]
        if self._blunt.size:
            model.geom_fluid[self.hull_geom, FLUID_BLUNT] = self._blunt[i]
        data = mujoco.MjData(model) if data is None else data
        mujoco.mj_copyData(data, model, self.datas[i])
        mujoco.mj_forward(model, data)
        return model, data


class _Column:
    """Vehicle i's column of a :class:`~softjet_env.sim.hull_mapping.SurgeInputs`, as (n_steps, 1)
    rows for :func:`~softjet_env.sim.hull_mapping.write_step` (the Python loop)."""

    def __init__(self, inputs, i: int):
        self.m0 = inputs.m0[:, i:i + 1]
        self.thrust = inputs.thrust[:, i:i + 1]
        self.half = None if inputs.half is None else inputs.half[:, i:i + 1]
        self.damping = None if inputs.damping is None else inputs.damping[:, i:i + 1]


__all__ = ["DataSimulator"]
