"""The compiled physics loop over N ``MjData`` of one shared ``MjModel``: MuJoCo's C ``mj_step``
called from numba, the per-step inputs of :mod:`~softjet_env.sim.hull_mapping` written before
each call. One loop for any N: the single simulator's fast path (N = 1,
:class:`~softjet_env.sim.single.MujocoSimulator`) and the N-vehicle backend
(:class:`~softjet_env.sim.many.DataSimulator`) both run :func:`run_vehicles`.

The Python binding's ``mujoco.mj_step`` costs ~0.6-1 us per call on top of the physics (~3 us a
step here, docs/SCALING.md, "Speed"); ``mujoco.batch`` has to be called once per physics step
because the water mass changes at every step (0.6-0.85 of its own ``nstep`` throughput,
docs/SCALING.md "Speed, issue 24 item 4"). The loop calls the C function directly with the raw
mjModel*/mjData* pointers and runs one vehicle's whole interval before the next vehicle's: the
shared model's ``dof_M0`` (and, with a rate term, ``dof_damping``; with per-vehicle drag the
blunt coefficient) is the current vehicle's while its data steps.

What calling C directly gives up, and why it is safe here:

- MuJoCo *errors* (mju_error) are not caught: the binding turns them into mujoco.FatalError by
  installing a thread-local handler around each of its calls; outside such a call MuJoCo's
  default handler appends to MUJOCO_LOG.TXT in the current folder and exits the process
  (checked with MuJoCo 4.0.1 and an invalid integrator). mj_step raises errors only for the
  model's structure (integrator, arena size, plugins) and for running out of arena memory. The
  arena use of a step depends on the state only through contacts and constraints, and the loop is
  run only on models with both stages disabled (skip_unused_stages does so for the hull) and
  after one probe step of the same model through the binding (:func:`loop_supported`): a model
  that would raise steps in Python and raises FatalError as before. The values the loop writes
  (mass, force, damping) and any state reach MuJoCo as numbers: NaN, inf, 1e300, zero or negative
  masses only raise warnings (BADQACC, BADQVEL, BADQPOS, INERTIA) and never an error
  (tests/test_single_loop.py runs them in a subprocess).
- MuJoCo's *warnings* call the process's warning callback, a Python function
  (sim/mjcf.route_mujoco_warnings). :func:`run_vehicles` holds the GIL (the single simulator
  keeps the callback running inside the loop, as inside the binding's call);
  :func:`run_vehicles_nogil` releases it, so it runs on worker threads, and must run inside
  :func:`quiet_warnings`, which swaps MuJoCo's C callback for a compiled no-op: the counters in
  ``data.warning`` are MuJoCo's own either way, and the caller logs the new warnings from them
  after the loop (the kernel copies every vehicle's warning counters into ``counts``, (N, mjNWARNING)).
"""

from __future__ import annotations

import ctypes
import glob
import logging
import os
import threading

import mujoco
import numpy as np

from .. import compiled

_log = logging.getLogger(__name__)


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
    from numba import cfunc as _cfunc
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

    @_intrinsic
    def _store(typingctx, address, value):
        """Write the float64 ``value`` at ``address`` (a field of one vehicle's MjData)."""
        if not isinstance(address, _nb_types.Integer):
            return None

        def codegen(context, builder, signature, args):
            p = builder.inttoptr(args[0], _ir.DoubleType().as_pointer())
            builder.store(context.cast(builder, args[1], signature.args[1], _nb_types.float64), p)
            return context.get_dummy_value()

        return _nb_types.void(address, value), codegen

    @_intrinsic
    def _load(typingctx, address):
        """The float64 at ``address``."""
        if not isinstance(address, _nb_types.Integer):
            return None

        def codegen(context, builder, signature, args):
            return builder.load(builder.inttoptr(args[0], _ir.DoubleType().as_pointer()))

        return _nb_types.float64(address), codegen

    @_intrinsic
    def _load_int(typingctx, address):
        """The int32 at ``address``, as int64 (a warning counter of mjWarningStat)."""
        if not isinstance(address, _nb_types.Integer):
            return None

        def codegen(context, builder, signature, args):
            v = builder.load(builder.inttoptr(args[0], _ir.IntType(32).as_pointer()))
            return builder.sext(v, _ir.IntType(64))

        return _nb_types.int64(address), codegen

    @compiled.njit
    def _interval(fn, m, datas, qfrcs, qvels, warnings, m0, damping, fluid, blunt, thrust, mass, half,
                  d0, speeds, counts, lo, hi):  # pragma: no cover - compiled
        # hull_mapping.write_step for vehicles lo..hi-1, one vehicle's interval after another
        ns = thrust.shape[0]
        for i in range(lo, hi):
            d, qf, qv = datas[i], qfrcs[i], qvels[i]
            if blunt.size > 0:  # the vehicle's blunt drag C_d / 2 into the shared model
                fluid[0] = blunt[i]
            if half.shape[0] == 0:  # the constant law: no rate term
                for j in range(ns):
                    m0[0] = mass[j, i]
                    _store(qf, thrust[j, i])
                    _call_pp(fn, m, d)
                    speeds[j, i] = _load(qv)
            else:
                for j in range(ns):
                    m0[0] = mass[j, i]
                    c = half[j, i]
                    _store(qf, thrust[j, i] + c * _load(qv))
                    damping[0] = d0 - c
                    _call_pp(fn, m, d)
                    speeds[j, i] = _load(qv)
                damping[0] = d0
            if counts.size > 0:  # every warning counter (mjWarningStat.number, 8 bytes apart)
                w = warnings[i]
                for k in range(counts.shape[1]):
                    counts[i, k] = _load_int(w + 8 * k)

    @compiled.njit
    def run_vehicles(fn, m, datas, qfrcs, qvels, warnings, m0, damping, fluid, blunt, thrust, mass, half,
                     d0, speeds, counts, lo, hi):  # pragma: no cover - compiled
        """:func:`_interval` holding the GIL (MuJoCo's Python warning callback may run inside)."""
        _interval(fn, m, datas, qfrcs, qvels, warnings, m0, damping, fluid, blunt, thrust, mass, half, d0,
                  speeds, counts, lo, hi)

    @compiled.njit(nogil=True)
    def run_vehicles_nogil(fn, m, datas, qfrcs, qvels, warnings, m0, damping, fluid, blunt, thrust, mass,
                           half, d0, speeds, counts, lo, hi):  # pragma: no cover - compiled
        """:func:`_interval` without the GIL: only inside :func:`quiet_warnings`."""
        _interval(fn, m, datas, qfrcs, qvels, warnings, m0, damping, fluid, blunt, thrust, mass, half, d0,
                  speeds, counts, lo, hi)

    @compiled.njit
    def gather(addresses, out):  # pragma: no cover - compiled
        """The float64 at each of ``addresses`` into ``out`` (e.g. every vehicle's qvel[0]); ``out``."""
        for i in range(addresses.size):
            out[i] = _load(addresses[i])
        return out

    @_cfunc(_nb_types.void(_nb_types.voidptr), cache=True)
    def _no_warning(message):  # pragma: no cover - compiled
        # MuJoCo's warning callback while a loop runs without the GIL: the counters stay MuJoCo's
        pass
else:  # pragma: no cover - numba is a core dependency
    run_vehicles = run_vehicles_nogil = gather = None

#: mjNWARNING: the warning counters of each MjData.
mujoco_warnings = int(mujoco.mjtWarning.mjNWARNING)

_MJ_STEP: dict = {}  # "address": int or None, found once per process; "fn": keeps the library loaded


def _empty_call(kernel, fn_address: int) -> None:
    """Compile (or load from numba's cache) ``kernel`` now, on zero vehicles."""
    ints, no = np.zeros(0, dtype=np.int64), np.zeros((0, 0))
    one = np.zeros(1)
    kernel(fn_address, 0, ints, ints, ints, ints, one, one, one, np.zeros(0), no, no, no, 0.0, no,
           np.zeros((0, 0), dtype=np.int64), 0, 0)


def mj_step_address() -> int | None:
    """The address of MuJoCo's C ``mj_step``, with the kernels compiled, or None (logged at debug
    level) if anything of that fails: then the callers' Python loops run."""
    if "address" not in _MJ_STEP:
        address = None
        try:
            lib = _mujoco_library() if compiled.available() else None
            if lib is not None:
                fn = lib.mj_step
                fn.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
                fn.restype = None
                fn_address = ctypes.cast(fn, ctypes.c_void_p).value
                # now, on zero vehicles, so that a failure turns the loop off here and not in the
                # middle of an interval
                _empty_call(run_vehicles, fn_address)
                _empty_call(run_vehicles_nogil, fn_address)
                _MJ_STEP["warning"] = ctypes.c_void_p.in_dll(lib, "mju_user_warning")
                _MJ_STEP["fn"] = fn
                address = fn_address
        except Exception as exc:  # noqa: BLE001 - whatever fails here, the Python loop runs
            _log.debug("compiled loop off: %r", exc)
        _MJ_STEP["address"] = address
    return _MJ_STEP["address"]


def loop_supported(model: mujoco.MjModel) -> bool:
    """Whether the compiled loop can step ``model``: numba and MuJoCo's library found, one slide
    joint, the stages that allocate per state (contacts, constraints) disabled, and one probe
    step through the binding raising no MuJoCo error (then the Python loop raises FatalError)."""
    if mj_step_address() is None:
        return False
    skipped = int(mujoco.mjtDisableBit.mjDSBL_CONTACT) | int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    if model.nv != 1 or model.opt.disableflags & skipped != skipped:
        _log.debug("compiled loop off for this model (nv=%d, disableflags=%d)", model.nv, model.opt.disableflags)
        return False
    try:  # a structural error (mju_error) must surface as FatalError in the Python loop
        mujoco.mj_step(model, mujoco.MjData(model))
    except Exception as exc:  # noqa: BLE001 - mujoco.FatalError, or MjData's allocation
        _log.debug("compiled loop off: the model's step raises %r", exc)
        return False
    return True


_QUIET = {"depth": 0, "saved": None}
_QUIET_LOCK = threading.Lock()


class quiet_warnings:  # noqa: N801 - used as a context manager, like a function
    """MuJoCo's C warning callback swapped for a compiled no-op while the block runs (nested and
    concurrent blocks share one swap; the last one out restores the callback). Meanwhile a
    warning raised anywhere in the process only counts in its ``data.warning``; the loops'
    callers log theirs from the counters (:func:`warning_messages`)."""

    def __enter__(self):
        mj_step_address()
        slot = _MJ_STEP.get("warning")
        with _QUIET_LOCK:
            if _QUIET["depth"] == 0 and slot is not None:
                _QUIET["saved"] = slot.value
                slot.value = _no_warning.address
            _QUIET["depth"] += 1
        return self

    def __exit__(self, *exc):
        slot = _MJ_STEP.get("warning")
        with _QUIET_LOCK:
            _QUIET["depth"] -= 1
            if _QUIET["depth"] == 0 and slot is not None:
                slot.value = _QUIET["saved"]
        return False


def warning_messages(data: mujoco.MjData, before: np.ndarray) -> list[str]:
    """MuJoCo's text of each warning of ``data`` counted now and not in ``before`` (the
    (mjNWARNING,) counters at an earlier time): what MuJoCo's callback would have received (it
    reports a warning the first time it is counted after a reset), with the data's time now (the
    end of the loop's interval; MuJoCo's message has the time of the step that raised it)."""
    out = []
    for k, w in enumerate(data.warning):
        if w.number > 0 and before[k] == 0:
            out.append(f"{mujoco.mju_warningText(k, w.lastinfo)} Time = {data.time:.4f}.")
    return out


__all__ = ["gather", "loop_supported", "mj_step_address", "mujoco_warnings", "quiet_warnings", "run_vehicles",
           "run_vehicles_nogil", "warning_messages"]
