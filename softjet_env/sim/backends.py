"""Simulator backends by name: a registry the environments choose from (``backend=`` option).

A backend is a factory ``factory(prototype, n, **options) -> simulator`` registered under a name
for one kind of hull: ``"surge"`` (SoftJet-v0; the simulator satisfies
:class:`~softjet_env.sim.protocol.Simulator`) or ``"6dof"`` (SoftJet3D-v0; the always-N
:class:`~softjet_env.sim.protocol.FreeBodySimulator` of :mod:`~softjet_env.sim.free_body`). The options the environments pass (SI units):

* surge: ``physics_dt``, ``motor_time_constant``, ``added_mass_law``, ``nthread`` and the
  readings ``reengagement``, ``refill``, ``loaded_speed``, ``speed_drop``;
* 6dof: ``physics_dt``, ``motor_time_constant``, ``hull``, ``current``, ``nthread`` and the readings.

Built in: ``"mujoco"`` (MjData on one MuJoCo model: for the surge hull any N, N = 1 on
:class:`~softjet_env.sim.single.MujocoSimulator`, N > 1 on :class:`~softjet_env.sim.many.DataSimulator`,
the same compiled loop of :mod:`~softjet_env.sim.data_loop`; for the 6-DOF hull N = 1 only) and
``"batch"`` (``mujoco.batch``, any N), for both kinds. A new backend (a GPU one, say) registers itself with :func:`register_backend`; the
environments need no change.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ..errors import ParameterError
from ..prototypes.prototype import Prototype
from .batched import BatchSimulator
from .free_body import FreeBodyBatch, FreeBodyPhysics
from .many import DataSimulator
from .single import MujocoSimulator

#: The kinds of hull a backend simulates.
KINDS = ("surge", "6dof")

BackendFactory = Callable[..., Any]

_REGISTRY: dict[str, dict[str, BackendFactory]] = {kind: {} for kind in KINDS}


def _check_kind(kind: str) -> str:
    if kind not in KINDS:
        raise ParameterError("kind", f"unknown kind of backend {kind!r}; allowed: {', '.join(map(repr, KINDS))}")
    return kind


def register_backend(name: str, factory: BackendFactory, *, kind: str = "surge", replace: bool = False) -> None:
    """Register ``factory(prototype, n, **options)`` as backend ``name`` for ``kind`` of hull.

    Registering a taken name raises unless ``replace``."""
    registry = _REGISTRY[_check_kind(kind)]
    if not isinstance(name, str) or not name.isidentifier():
        raise ParameterError("name", f"a backend's name must be an identifier, got {name!r}")
    if not callable(factory):
        raise ParameterError("factory", f"must be callable, got {factory!r}")
    if name in registry and not replace:
        raise ParameterError("name", f"backend {name!r} is already registered for {kind!r}; pass replace=True")
    registry[name] = factory


def unregister_backend(name: str, *, kind: str = "surge") -> None:
    """Remove backend ``name`` (e.g. a test's toy backend); the built-in ones stay."""
    if name in ("mujoco", "batch"):
        raise ParameterError("name", f"the built-in backend {name!r} cannot be removed")
    _REGISTRY[_check_kind(kind)].pop(name, None)


def backend_names(kind: str = "surge") -> tuple[str, ...]:
    """The registered backends' names for ``kind``, in registration order."""
    return tuple(_REGISTRY[_check_kind(kind)])


def check_backend(name, *, kind: str = "surge", key: str = "backend") -> str | None:
    """``name`` if registered for ``kind`` (None: the default, :func:`default_backend`), else
    ParameterError(``key``) listing the registered names."""
    names = backend_names(kind)
    if name is not None and (not isinstance(name, str) or name not in names):
        raise ParameterError(key, f"unknown backend {name!r}; registered: {', '.join(map(repr, names))}")
    return name


def default_backend(n: int) -> str:
    """The default backend for ``n`` vehicles: "mujoco" for one, "batch" for more."""
    return "mujoco" if int(n) == 1 else "batch"


def vector_backend(n: int, kind: str = "surge") -> str:
    """The vector environments' default backend for ``n`` vehicles of ``kind``: "mujoco" for N > 1
    surge vehicles (N MjData on the compiled loop, sim/many.py: bit for bit the batch's numbers,
    faster: docs/SCALING.md "Speed, issue 24 item 4"), else "batch" (one vehicle keeps the
    batch's array semantics; the 6-DOF "mujoco" backend serves one vehicle)."""
    return "mujoco" if int(n) > 1 and _check_kind(kind) == "surge" else "batch"


def make_simulator(prototype: Prototype, n: int = 1, *, backend: str | None = None, kind: str = "surge",
                   **options: Any):
    """The simulator of ``n`` vehicles of ``prototype`` on ``backend`` (None: :func:`default_backend`)."""
    name = check_backend(backend, kind=kind) or default_backend(n)
    return _REGISTRY[kind][name](prototype, int(n), **options)


def _single_vehicle(name: str, n: int) -> None:
    if n != 1:
        raise ParameterError("backend", f"{name!r} runs one 6-DOF vehicle, got num_envs={n}; use 'batch' for N vehicles")


def _mujoco_surge(prototype: Prototype, n: int, *, nthread=None, **options) -> MujocoSimulator | DataSimulator:
    """One MjData (N = 1, the single simulator) or N MjData of one model (``nthread`` threads)."""
    if n == 1:
        return MujocoSimulator(prototype, **options)
    return DataSimulator(prototype, n, nthread=nthread, **options)


def _mujoco_free(prototype: Prototype, n: int, *, nthread=None, **options) -> FreeBodyPhysics:
    _single_vehicle("mujoco", n)
    return FreeBodyPhysics(prototype, **options)


register_backend("mujoco", _mujoco_surge, kind="surge")
register_backend("batch", BatchSimulator, kind="surge")
register_backend("mujoco", _mujoco_free, kind="6dof")
register_backend("batch", FreeBodyBatch, kind="6dof")


__all__ = ["KINDS", "BackendFactory", "backend_names", "check_backend", "default_backend", "make_simulator",
           "register_backend", "unregister_backend", "vector_backend"]
