"""Actuation and sensing delays of N vehicles: a dead time of d control steps (a delay line) and
a first-order lag of time constant tau, each per vehicle, so both can be randomized
(docs/REALISM.md, section 2).

Dead time (eq D1):   y_k = u_{k - d}, with u_{j} = u_0 for j < 0 (the line starts full of the
                     first input, so a held command stays held).
First-order lag (eq D2), tau dy/dt = u - y with u held over the step dt (zero-order hold), solved
exactly:             y_{k+1} = y_k + (1 - exp(-dt / tau)) (u_k - y_k);  tau = 0 is no lag.

The actuation path is lag after dead time (a driver's filter after the link's latency); the
sensing path is the same operators on the readings.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ParameterError

#: Longest dead time a delay line holds (control steps).
MAX_DELAY_STEPS = 64


def _per_vehicle(key: str, value, n: int, *, integer: bool = False) -> np.ndarray:
    v = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    if not np.all(np.isfinite(v)) or np.any(v < 0):
        raise ParameterError(key, f"must be finite and >= 0, got {value!r}")
    if integer:
        if np.any(v != np.round(v)) or np.any(v > MAX_DELAY_STEPS):
            raise ParameterError(key, f"must be whole control steps in [0, {MAX_DELAY_STEPS}], got {value!r}")
        return v.astype(np.int64)
    return v


def _mask(n: int, index) -> np.ndarray:
    act = np.ones(n, dtype=bool)
    if index is not None:
        act[:] = False
        act[np.asarray(index, dtype=np.int64)] = True
    return act


class DeadTime:
    """Eq D1 for N vehicles and ``dim`` components; ``steps`` (N,) per-vehicle delays (ints)."""

    def __init__(self, n: int, dim: int = 1, steps=0):
        self.n, self.dim = int(n), int(dim)
        self.steps = _per_vehicle("delays.steps", steps, self.n, integer=True)
        self._line = np.zeros((self.n, MAX_DELAY_STEPS + 1, self.dim))
        self._head = np.zeros(self.n, dtype=np.int64)  # where the newest input goes
        self._filled = np.zeros(self.n, dtype=bool)

    def set_steps(self, index, steps) -> None:
        ids = np.atleast_1d(np.asarray(index, dtype=np.int64))
        self.steps[ids] = _per_vehicle("delays.steps", steps, ids.size, integer=True)

    def reset(self, index=None) -> None:
        """Empty the lines of vehicles ``index``: their next input fills them (eq D1's u_0)."""
        sel = slice(None) if index is None else np.asarray(index, dtype=np.int64)
        self._filled[sel] = False

    def __call__(self, u, index=None) -> np.ndarray:
        """Push inputs ``u`` (N, dim) (or (N,) for dim 1) and return the outputs d steps old;
        with ``index`` only those vehicles' lines move (the others' outputs are as before)."""
        x = np.asarray(u, dtype=float).reshape(self.n, self.dim)
        act = _mask(self.n, index)
        fresh = act & ~self._filled
        if fresh.any():
            self._line[fresh] = x[fresh, None, :]
            self._filled[fresh] = True
        size = MAX_DELAY_STEPS + 1
        self._head = np.where(act, (self._head + 1) % size, self._head)
        rows = np.flatnonzero(act)
        self._line[rows, self._head[rows]] = x[rows]
        out = self._line[np.arange(self.n), (self._head - self.steps) % size]
        return out.reshape(np.shape(u)) if np.ndim(u) == 1 and self.dim == 1 else out


class FirstOrderLag:
    """Eq D2 for N vehicles and ``dim`` components at control step ``dt`` (s); ``tau`` (N,) (s)."""

    def __init__(self, n: int, dt: float, dim: int = 1, tau=0.0):
        if not (dt > 0 and math.isfinite(dt)):
            raise ParameterError("control_dt", f"must be > 0 s, got {dt!r}")
        self.n, self.dim, self.dt = int(n), int(dim), float(dt)
        self.y = np.zeros((self.n, self.dim))
        self._started = np.zeros(self.n, dtype=bool)
        self.tau = np.zeros(self.n)
        self.gain = np.ones(self.n)  # 1 - exp(-dt / tau): 1 is no lag
        self.set_tau(slice(None), tau)

    def set_tau(self, index, tau) -> None:
        sel = index if isinstance(index, slice) else np.atleast_1d(np.asarray(index, dtype=np.int64))
        count = np.arange(self.n)[sel].size
        t = _per_vehicle("delays.lag_s", tau, count)
        self.tau[sel] = t
        self.gain[sel] = np.where(t > 0, -np.expm1(-self.dt / np.where(t > 0, t, 1.0)), 1.0)

    def reset(self, index=None, value=None) -> None:
        """Vehicles ``index`` start at ``value`` (default: their next input, no transient)."""
        sel = slice(None) if index is None else np.asarray(index, dtype=np.int64)
        if value is None:
            self._started[sel] = False
        else:
            self.y[sel] = np.asarray(value, dtype=float).reshape(-1, self.dim)
            self._started[sel] = True

    def __call__(self, u, index=None) -> np.ndarray:
        """The output after one step of input ``u`` (N, dim) held over dt (with ``index``: only
        those vehicles step)."""
        x = np.asarray(u, dtype=float).reshape(self.n, self.dim)
        act = _mask(self.n, index)
        fresh = act & ~self._started
        if fresh.any():
            self.y[fresh] = x[fresh]
            self._started[fresh] = True
        g = self.gain[:, None]
        new = np.where(g == 1.0, x, self.y + g * (x - self.y))  # tau = 0 passes the input exactly
        self.y = np.where(act[:, None], new, self.y)
        out = self.y.copy()
        return out.reshape(np.shape(u)) if np.ndim(u) == 1 and self.dim == 1 else out


class DelayPath:
    """Dead time then lag (the actuation or the sensing path of docs/REALISM.md section 2)."""

    def __init__(self, n: int, dt: float, dim: int = 1, steps=0, tau=0.0):
        self.dead = DeadTime(n, dim, steps)
        self.lag = FirstOrderLag(n, dt, dim, tau)

    def set(self, index, *, steps=None, tau=None) -> None:
        if steps is not None:
            self.dead.set_steps(index, steps)
        if tau is not None:
            self.lag.set_tau(np.atleast_1d(np.asarray(index, dtype=np.int64)), tau)

    def reset(self, index=None) -> None:
        self.dead.reset(index)
        self.lag.reset(index)

    @property
    def identity(self) -> bool:
        """No dead time and no lag on any vehicle (the path changes nothing)."""
        return not self.dead.steps.any() and not self.lag.tau.any()

    def __call__(self, u, index=None) -> np.ndarray:
        return self.lag(self.dead(u, index), index)


__all__ = ["DeadTime", "DelayPath", "FirstOrderLag", "MAX_DELAY_STEPS"]
