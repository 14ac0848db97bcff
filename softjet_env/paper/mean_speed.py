"""The fourth reading of the paper: which mean speed a run reports (docs/MODEL.md section 3b).

* ``"run"`` (the default, the paper's protocol): x(T) / T of a run of T = 25 s from rest.
* ``"steady"``: the steady cycle average. The crank cycle is the time from the end of one
  contraction (the shell's expulsion stops) to the end of the next; its mean speed is
  U_k = (x(t_{k+1}) - x(t_k)) / (t_{k+1} - t_k). The run goes on until two consecutive cycle
  means differ by at most ``rtol`` |U_k| + ``atol``; the reading is then the mean over those two
  whole cycles, (x(t_{k+1}) - x(t_{k-1})) / (t_{k+1} - t_{k-1}).

The steady cycle does not depend on the hull's initial speed (quadratic drag has one attracting
periodic orbit), so the steady run starts the hull at the quasi-steady estimate
U_0 = sign(F) sqrt(|F| / k) (F the actuator's cycle-mean thrust, k = rho C_d A_ref / 2) rather
than from rest: the approach to the steady cycle is slow (time scale M / (2 k U), minutes at a few
mm/s) and this shortens it. Tested equal to the tail of a long run from rest.

Idle and non-periodic cases: a vehicle whose crank never contracts the shell (omega = 0, or a
loaded crank stalled under ``loaded_speed="drop"``) feels no thrust; starting at rest it stays
there, its steady reading is 0 and it counts as converged. A vehicle that has not converged by
``max_seconds`` (fewer than three cycle ends, or cycle means still changing) reports the mean over
its last two whole cycles if it has them, else x(T) / T, with ``converged`` False.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..errors import ParameterError
from ..physics.actuator import Actuator
from ..physics.hull import SurgeHull
from ..prototypes.schema import MEAN_SPEED_READINGS
from ..sim.sweep import batch_simulator_class

#: Default tolerances of the steady reading: relative change of the cycle mean, and an absolute
#: floor (m/s) for runs near zero speed.
STEADY_RTOL = 1e-3
STEADY_ATOL = 1e-5
#: Longest steady run (s of simulated time) before a vehicle is reported as not converged.
STEADY_MAX_SECONDS = 300.0

__all__ = ["MEAN_SPEED_READINGS", "STEADY_ATOL", "STEADY_MAX_SECONDS", "STEADY_RTOL", "CycleMeans",
           "SteadyResult", "check_mean_speed", "cycle_ends", "mean_speed_reading", "quasi_steady_speed",
           "reference_mean_speed", "run_steady", "steady_from_series"]


def check_mean_speed(value, key: str = "mean_speed") -> str:
    """``value`` if it is a mean-speed reading, else a ParameterError naming ``key`` and the list."""
    if value not in MEAN_SPEED_READINGS:
        raise ParameterError(key, f"must be one of {', '.join(map(repr, MEAN_SPEED_READINGS))}, got {value!r}")
    return value


def mean_speed_reading(prototype, mean_speed: str | None = None) -> str:
    """The reading in force: the keyword, else the prototype's ``[model] mean_speed``, else "run"."""
    if mean_speed is not None:
        return check_mean_speed(mean_speed)
    model = getattr(prototype, "model", None) or {}
    return check_mean_speed(model.get("mean_speed", "run"), "model.mean_speed")


def _check_tolerances(rtol, atol, max_seconds) -> None:
    for key, v, lo in (("rtol", rtol, 0.0), ("atol", atol, 0.0), ("max_seconds", max_seconds, 0.0)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= lo):
            raise ParameterError(key, f"must be a finite number >= {lo:g}, got {v!r}")
    if rtol == 0.0 and atol == 0.0:
        raise ParameterError("rtol", "rtol and atol cannot both be 0 (the run would never converge)")
    if max_seconds <= 0.0:
        raise ParameterError("max_seconds", f"must be > 0 s, got {max_seconds!r}")


class CycleMeans:
    """Cycle-end bookkeeping of N vehicles, fed one chunk of physics steps at a time.

    :meth:`feed` takes the chunk's per-step positions (m, at each step's end) and a boolean mask of
    the steps that end a cycle (:func:`cycle_ends`).
    """

    def __init__(self, n: int, rtol: float = STEADY_RTOL, atol: float = STEADY_ATOL):
        self.n, self.rtol, self.atol = int(n), float(rtol), float(atol)
        self.ends: list[list[tuple[float, float]]] = [[] for _ in range(self.n)]  # (t, x) per vehicle
        self.converged = np.zeros(self.n, bool)
        self.value = np.zeros(self.n)
        self.converged_at = np.full(self.n, math.nan)  # s

    def feed(self, t0: float, dt: float, positions, ends) -> None:
        """One chunk: ``positions`` (k, N) x (m) at the end of each step of ``dt`` (s) from ``t0``,
        ``ends`` (k, N) the steps that end a cycle."""
        ends = np.asarray(ends, bool)
        if not ends.any():
            return
        x = np.asarray(positions, float)
        for j, i in zip(*np.nonzero(ends), strict=True):
            if self.converged[i]:
                continue
            e = self.ends[i]
            e.append((t0 + (j + 1) * dt, float(x[j, i])))
            if len(e) >= 3:
                (ta, xa), (tb, xb), (tc, xc) = e[-3:]
                u1, u2 = (xb - xa) / (tb - ta), (xc - xb) / (tc - tb)
                if abs(u2 - u1) <= self.rtol * abs(u2) + self.atol:
                    self.converged[i] = True
                    self.value[i] = (xc - xa) / (tc - ta)
                    self.converged_at[i] = tc

    def cycles(self) -> np.ndarray:
        """Whole cycles seen per vehicle."""
        return np.array([max(len(e) - 1, 0) for e in self.ends])

    def finish(self, t_end: float, x_end, at_rest) -> None:
        """Values of the vehicles that did not converge: the last two whole cycles, else x(T)/T;
        a vehicle ``at_rest`` throughout (no thrust, no speed) is converged at 0."""
        x_end = np.asarray(x_end, float)
        for i in range(self.n):
            if self.converged[i]:
                continue
            e = self.ends[i]
            if at_rest[i] and len(e) < 2:
                self.converged[i], self.value[i], self.converged_at[i] = True, 0.0, t_end
            elif len(e) >= 3:
                (ta, xa), (tc, xc) = e[-3], e[-1]
                self.value[i] = (xc - xa) / (tc - ta)
            else:
                self.value[i] = x_end[i] / t_end


def cycle_ends(eps_rate, previous=None) -> np.ndarray:
    """(n, N) mask of the steps that end a contraction: the first step with d eps/dt <= 0 after
    one with d eps/dt > 0. ``previous`` is the last row of the chunk before, (N,) (None: none)."""
    r = np.asarray(eps_rate, float)
    before = np.zeros(r.shape[1]) if previous is None else np.asarray(previous, float)
    prev = np.concatenate([before[None], r[:-1]])
    return (prev > 0.0) & (r <= 0.0)


@dataclasses.dataclass
class SteadyResult:
    """The steady reading of N runs: ``mean_speed`` (m/s), ``converged`` (bool), ``cycles`` (whole
    cycles seen), ``seconds`` (s simulated until convergence, or ``max_seconds``), ``u0`` (m/s, the
    warm start), ``pulse_rate`` (pps, cycles per second over the converged cycles, else over the run)."""

    mean_speed: np.ndarray
    converged: np.ndarray
    cycles: np.ndarray
    seconds: np.ndarray
    u0: np.ndarray
    pulse_rate: np.ndarray
    rtol: float
    atol: float


def steady_from_series(dt: float, positions, eps_rate, *, rtol: float = STEADY_RTOL,
                       atol: float = STEADY_ATOL) -> SteadyResult:
    """The steady reading of runs already simulated from t = 0: per-step positions x (m, at each
    step's end) and d eps/dt (any positive multiple of it, e.g. the step differences of eps),
    arrays (n,) for one run or (n, N). A run ending before it converges is reported as in
    :meth:`CycleMeans.finish`."""
    _check_tolerances(rtol, atol, 1.0)
    x = np.asarray(positions, float)
    r = np.asarray(eps_rate, float)
    one = x.ndim == 1
    x, r = x.reshape(x.shape[0], -1), r.reshape(r.shape[0], -1)
    if x.shape != r.shape:
        raise ParameterError("eps_rate", f"needs the shape of positions {x.shape}, got {r.shape}")
    cm = CycleMeans(x.shape[1], rtol, atol)
    cm.feed(0.0, dt, x, cycle_ends(r))
    t_end = x.shape[0] * dt
    cm.finish(t_end, x[-1], np.all(x == 0.0, axis=0) & np.all(r <= 0.0, axis=0))
    res = _result(cm, t_end, np.zeros(x.shape[1]), rtol, atol)
    if one:
        res = dataclasses.replace(res, **{f.name: getattr(res, f.name)[0] for f in dataclasses.fields(res)
                                          if isinstance(getattr(res, f.name), np.ndarray)})
    return res


def reference_mean_speed(result, mean_speed: str = "run", **tolerances) -> float:
    """The mean speed (m/s) of a :func:`~softjet_env.physics.reference.simulate_reference` run
    under a reading: ``"run"`` its x(T) / T, ``"steady"`` the steady cycle average of the run
    (:func:`steady_from_series`; NaN-free: a run too short to converge reports its last cycles)."""
    if check_mean_speed(mean_speed) == "run":
        return float(result.mean_speed)
    eps = np.asarray(result.eps, float)
    rate = np.diff(np.concatenate([[0.0], eps]))
    return float(steady_from_series(result.dt, result.x, rate, **tolerances).mean_speed)


def _result(cm: CycleMeans, t_end: float, u0, rtol, atol) -> SteadyResult:
    seconds = np.where(cm.converged & np.isfinite(cm.converged_at), cm.converged_at, t_end)
    rate = np.zeros(cm.n)
    for i, e in enumerate(cm.ends):
        if len(e) >= 3:
            rate[i] = 2.0 / (e[-1][0] - e[-3][0])
        elif len(e) >= 2:
            rate[i] = 1.0 / (e[-1][0] - e[-2][0])
    return SteadyResult(mean_speed=cm.value.copy(), converged=cm.converged.copy(), cycles=cm.cycles(),
                        seconds=seconds, u0=np.asarray(u0, float), pulse_rate=rate, rtol=rtol, atol=atol)


def quasi_steady_speed(prototype, omegas, *, physics_dt: float = 1e-3, motor_time_constant: float = 0.05,
                       readings: dict | None = None, max_seconds: float = 60.0) -> np.ndarray:
    """U_0 = sign(F) sqrt(|F| / k) per crank speed (m/s): F the actuator's mean thrust over its
    whole cycles after the motor's spin-up, k = rho C_d A_ref / 2 (the actuator alone: it does not
    depend on the hull). A vehicle without two cycle ends by ``max_seconds`` uses its mean thrust."""
    omegas = np.asarray(omegas, float)
    n = omegas.size
    act = Actuator(prototype, n, motor_time_constant=motor_time_constant, **(readings or {}))
    act.advance(omegas, physics_dt, int(math.ceil(max(1.0, 20.0 * motor_time_constant) / physics_dt)))
    first = np.full((2, n), math.nan)  # (t, impulse) at the first cycle end
    last = np.full((2, n), math.nan)   # ... at the latest
    count = np.zeros(n, int)
    total, t, prev, chunk = np.zeros(n), 0.0, None, 200
    while t < max_seconds and not np.all(count >= 3):
        res = act.advance(omegas, physics_dt, chunk)
        ends = cycle_ends(res.eps_rate, prev)
        prev = res.eps_rate[-1]
        cum = total[None, :] + physics_dt * np.cumsum(res.thrust, axis=0)
        for j, i in zip(*np.nonzero(ends), strict=True):
            point = (t + (j + 1) * physics_dt, cum[j, i])
            if count[i] == 0:
                first[:, i] = point
            last[:, i] = point
            count[i] += 1
        total = cum[-1]
        t += chunk * physics_dt
    span = last[0] - first[0]
    force = np.where(count >= 2, (last[1] - first[1]) / np.where(count >= 2, span, 1.0), total / t)
    k = SurgeHull.from_prototype(prototype).drag_constant
    return np.sign(force) * np.sqrt(np.abs(force) / k)


def run_steady(prototype, omegas, *, physics_dt: float = 1e-3, motor_time_constant: float = 0.05,
               rtol: float = STEADY_RTOL, atol: float = STEADY_ATOL, max_seconds: float = STEADY_MAX_SECONDS,
               warm_start: bool = True, progress=None, chunk: int = 50) -> SteadyResult:
    """The steady reading of ``len(omegas)`` vehicles of one prototype at constant free crank speeds
    (rad/s), all in ONE N-vehicle simulator (sim/sweep.batch_simulator_class; the readings of ``prototype.model``). The batch stops once
    every vehicle has converged or after ``max_seconds``; ``warm_start`` False starts from rest.
    ``progress`` is called with the simulated seconds of each chunk."""
    _check_tolerances(rtol, atol, max_seconds)
    omegas = np.asarray(omegas, float)
    n = omegas.size
    u0 = (quasi_steady_speed(prototype, omegas, physics_dt=physics_dt, motor_time_constant=motor_time_constant)
          if warm_start else np.zeros(n))
    b = batch_simulator_class()(prototype, n, physics_dt=physics_dt, motor_time_constant=motor_time_constant,
                                nthread=1)
    b.reset(u0=u0)
    cm = CycleMeans(n, rtol, atol)
    n_max = int(round(max_seconds / physics_dt))
    done, prev = 0, None
    moved = u0 != 0.0
    while done < n_max and not cm.converged.all():
        k = min(chunk, n_max - done)
        x0 = b.x.copy()
        res = b.step(omegas, k)
        ends = cycle_ends(res.eps_rate, prev)
        prev = res.eps_rate[-1]
        # MuJoCo's position update is x_{j+1} = x_j + dt U_{j+1} (U at the step's end): exact here.
        cm.feed(done * physics_dt, physics_dt, x0 + physics_dt * np.cumsum(res.hull_speed, axis=0), ends)
        moved |= np.any(res.hull_speed != 0.0, axis=0) | np.any(res.thrust != 0.0, axis=0)
        done += k
        if progress is not None:
            progress(k * physics_dt)
    t_end = done * physics_dt
    cm.finish(t_end, b.x, ~moved)
    return _result(cm, t_end, u0, rtol, atol)
