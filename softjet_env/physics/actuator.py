"""Crank, cables and passive re-inflation of the shell (paper eqs 6-8), vectorized over vehicles.

The crank angle alpha turns at the free motor speed omega_m, or at C_tau * omega_m while it is
loaded, i.e. while the taut cable collapses the shell (crank in its first half-turn). The crank asks
for a contraction eps_c = C_s * 2 l sin(alpha / 2) (eqs 6-7); the shell re-inflates on its own
along eps_free(t) = eps_r - V_e (t - t_r)^2 from the state (eps_r, t_r) where the contraction ended
(eq 8c as read in docs/MODEL.md, section 3). One rule covers every phase: eps = max(eps_c, eps_free).

Each revolution has three modes:

* ``SLACK`` (first half-turn, before the cable tightens): the crank turns freely, the shell follows
  its own law; this is the crank's idle time.
* ``LOADED`` (first half-turn, cable taut): eps = eps_c and the crank turns at C_tau * omega_m,
  until alpha = pi, where the release anchor (eps_r, t_r) is set and a pulse is counted.
* ``RELEASE`` (second half-turn): the crank turns freely; eps = max(eps_c, eps_free).

A first-order motor (time constant ``motor_time_constant``, 0 for ideal) follows the commanded
speed, so within a control interval omega_m(t) and the motor angle phi(t) = int omega_m dt are
closed forms (:class:`_Motor`). Because nothing here depends on the hull's motion,
:meth:`Actuator.advance` computes a whole control interval of physics steps in one vectorized call:
it walks the few mode events of the interval (:func:`_walk`; each event located exactly by the two
solvers :func:`_motor_angle_time` and :func:`_tightening_time`), then evaluates every step at once
(:func:`_evaluate`). One vehicle takes the same walk and the same evaluation; only the test for
"no event in this interval" is done in Python floats there, for speed. The per-step outputs are
sampled at step midpoints (flow, thrust, water volume: midpoint quadrature over the step) so that
results converge at second order in the step except at the one step per event.

The paper's alternative readings (docs/MODEL.md, section 3a) are options of this one model:
``reengagement="ratchet"`` (SLACK becomes whole free revolutions until the shell has refilled at a
revolution's start), ``refill="free"`` (eps = eps_free in RELEASE), ``loaded_speed="drop"``
(the LOADED crank turns at max(omega_m - d_omega, 0), :class:`_DropMotor`) and
``loaded_speed="motor"`` (the LOADED crank turns at the DC motor's half-turn speed, a speed factor
per vehicle and interval from physics/motor.py's HalfTurnSpeeds; docs/ENERGY.md section 4).
"""

from __future__ import annotations

import dataclasses
import math
from bisect import bisect_left

import numpy as np

from .. import compiled
from ..errors import ParameterError
from ..limits import MAX_CRANK_SPEED, check_crank_speed
from . import jet
from .constants import RHO_WATER
from .readings import READINGS, check_reading

try:  # np.interp's compiled kernel, bit for bit: the Python wrapper costs microseconds per call
    from numpy._core.multiarray import interp as _interp
except ImportError:  # pragma: no cover - numpy < 2
    _interp = np.interp

#: The crank's modes (``Actuator.mode``): see the module docstring.
SLACK, LOADED, RELEASE = 0, 1, 2
_PI = math.pi
_TWO_PI = 2.0 * math.pi
_SCALARS = (float, int, np.floating, np.integer)
_MAX_ITER = 60


class _Py:
    """The numpy functions the rules below use, for Python floats (one vehicle, no array cost)."""

    sin, cos, exp, log, minimum, maximum, abs, all = math.sin, math.cos, math.exp, math.log, min, max, abs, bool

    @staticmethod
    def where(cond, a, b):
        return a if cond else b


# -- the rules of eqs 6-8, each written once; ``xp`` is numpy or _Py --------------------------------
def speed_factor(mode, c_tau, xp=np):
    """Crank speed over motor speed: C_tau while LOADED (eq 8a), else 1."""
    return xp.where(mode == LOADED, c_tau, 1.0)


def crank_contraction(alpha, top, xp=np):
    """eps_c = C_s 2 l sin(alpha / 2) (eqs 6-7), ``top`` = C_s 2 l (m)."""
    return top * xp.sin(0.5 * alpha)


def free_contraction(tau, rel_e, v_e, xp=np):
    """eps_free = max(eps_r - V_e tau^2, 0) (eq 8c), tau the time since the release (s)."""
    return xp.maximum(rel_e - v_e * tau * tau, 0.0)


def follows_crank(mode, eps_c, eps_free, held=True):
    """The cable is taut (the shell follows the crank): LOADED, or RELEASE with eps_c >= eps_free.

    ``mode`` per node, or one Python int for every node. ``held`` False is the ``refill="free"``
    reading: the shell refills on its own law in RELEASE whatever the crank does (docs/MODEL.md,
    section 3), so the cable is taut only while LOADED.
    """
    if isinstance(mode, int):
        if mode == RELEASE and held:
            return eps_c >= eps_free
        return np.full(np.shape(eps_c), mode == LOADED)
    if not held:
        return np.broadcast_to(mode == LOADED, np.broadcast_shapes(np.shape(mode), np.shape(eps_c)))
    return (mode == LOADED) | ((mode == RELEASE) & (eps_c >= eps_free))


def _end_angle(mode):
    """The crank angle that ends a LOADED (pi) or RELEASE (2 pi) half-turn."""
    return np.where(mode == LOADED, _PI, _TWO_PI) if isinstance(mode, np.ndarray) else (
        _PI if mode == LOADED else _TWO_PI)


def _next_mode(mode, xp=np):
    """SLACK -> LOADED (the cable tightens) -> RELEASE (alpha = pi) -> SLACK (alpha = 2 pi)."""
    return xp.where(mode == SLACK, LOADED, xp.where(mode == LOADED, RELEASE, SLACK))


def _per_vehicle(name: str, value, n: int, lo: float, hi: float, *, lo_open: bool) -> np.ndarray:
    arr = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    bad = ~np.isfinite(arr) | (arr > hi) | ((arr <= lo) if lo_open else (arr < lo))
    if np.any(bad):
        i = int(np.nonzero(bad)[0][0])
        bracket = "(" if lo_open else "["
        raise ParameterError(name, f"must lie in {bracket}{lo:g}, {hi:g}], got {arr[i]!r} (vehicle {i})")
    return arr


@dataclasses.dataclass
class IntervalResult:
    """Per-physics-step outputs of one control interval, arrays of shape (n_steps, N), SI units.

    Flow, thrust, nozzle speed and water volume are midpoint samples of each step; ``eps``,
    ``eps_rate``, ``alpha`` and ``taut`` likewise. The actuator's state after the interval is in
    the :class:`Actuator` itself.
    """

    dt: float
    eps: np.ndarray          # shell contraction (m)
    eps_rate: np.ndarray     # d eps / dt (m/s)
    alpha: np.ndarray        # crank angle in [0, 2 pi) (rad)
    crank_speed: np.ndarray  # actual crank speed, C_tau omega_m when loaded (rad/s)
    taut: np.ndarray         # cable taut (bool)
    flow: np.ndarray         # volume outflow Q = d(dV)/dt, outflow positive (m^3/s)
    thrust: np.ndarray       # jet thrust tau (N), eqs 10-13 (physics/jet.py)
    water_volume: np.ndarray  # water in the shell V (m^3)
    ejected_volume: np.ndarray  # dV (m^3)
    end_ejected_volume: np.ndarray | None = None  # dV at the end of the interval, (N,) (m^3)
    # hull speed U at each step's end (m/s), filled in by the simulator that integrates the hull
    hull_speed: np.ndarray | None = None
    # loaded_speed="motor" only: the DC motor's electrical power V i (W) at each step, from the free
    # speed omega_m (the supply voltage) and the crank speed (physics/motor.py DCMotor.powers)
    electrical_power: np.ndarray | None = None
    motor_speed: np.ndarray | None = None  # free motor speed omega_m (rad/s), "motor" only

    @property
    def n_steps(self) -> int:
        return self.thrust.shape[0]


@dataclasses.dataclass
class _Motor:
    """omega_m(t) = w + dw e^(-t/T) and phi(t) = w t + dw T (1 - e^(-t/T)) over one interval.

    t (s) from the interval's start; per vehicle (arrays, or floats with ``xp=_Py``); ``T`` is 1
    where ``ideal`` (T = 0, the decay term then vanishes).
    """

    w: np.ndarray
    dw: np.ndarray
    T: np.ndarray
    ideal: np.ndarray
    xp: type = np

    def take(self, cols) -> _Motor:
        return _Motor(self.w[cols], self.dw[cols], self.T[cols], self.ideal[cols])

    def phi_omega(self, t):
        xp = self.xp
        d = xp.where(self.ideal, 0.0, xp.exp(-t / self.T))
        return self.w * t + xp.where(self.ideal, 0.0, self.dw * self.T) * (1.0 - d), self.w + self.dw * d


@dataclasses.dataclass
class _DropMotor:
    """The loaded crank angle of the ``loaded_speed="drop"`` reading over one interval:
    Psi(t) = int_0^t max(omega_m - d, 0) dt (the crank stalls while omega_m < d).

    omega_m - d = u_inf + dw e^(-t/T) is monotone, so it changes sign at most once, at
    t* = -T ln(-u_inf / dw); with Phi_u(t) = phi(t) - d t, Psi = Phi_u(t) - Phi_u(min(t, c)) when
    the speed ends above d (c = t* if it started below, else 0) and Psi = Phi_u(min(t, c)) when it
    ends below (c = t* if it started above, else 0). ``phi_omega`` returns (Psi, d Psi/dt) like
    :class:`_Motor`, so :func:`_motor_angle_time` solves the loaded half-turn's end on it.
    """

    motor: _Motor
    d: float

    @property
    def xp(self):
        return self.motor.xp

    def take(self, cols) -> _DropMotor:
        return _DropMotor(self.motor.take(cols), self.d)

    def _switch(self):
        m, xp, d = self.motor, self.motor.xp, self.d
        u_inf = m.w - d
        u0 = xp.where(m.ideal, u_inf, m.w + m.dw - d)
        ends_up = u_inf >= 0.0
        change = (u0 < 0.0) == ends_up
        ratio = xp.where(change, -u_inf / xp.where(m.dw != 0.0, m.dw, 1.0), 1.0)
        c = xp.where(change, -m.T * xp.log(xp.maximum(ratio, 1e-300)), 0.0)
        return ends_up, c

    def phi_omega(self, t):
        m, xp, d = self.motor, self.motor.xp, self.d
        ends_up, c = self._switch()
        phi, om = m.phi_omega(t)
        phi_c = m.phi_omega(xp.minimum(t, c))[0] - d * xp.minimum(t, c)
        psi = xp.where(ends_up, (phi - d * t) - phi_c, phi_c)
        return psi, xp.maximum(om - d, 0.0)

    def nodes(self, tq_col, phiq):
        """Psi at the query nodes (nq, k), from the motor angle there (numpy motor only)."""
        ends_up, c = self._switch()
        tc = np.minimum(tq_col, c)
        phi_c = self.motor.phi_omega(tc)[0] - self.d * tc
        return np.where(ends_up, (phiq - self.d * tq_col) - phi_c, phi_c)


# -- the two event solvers (arrays over vehicles, or one vehicle's floats with xp=_Py) ------------
def _newton(f_df, lo, hi, t, tol, xp=np):
    """Root of f in [lo, hi] (f(lo) < 0 <= f(hi), f increasing) by bracketed Newton from t."""
    done = False if xp is _Py else np.zeros(t.shape, dtype=bool)
    for _ in range(_MAX_ITER):
        f, df = f_df(t)
        hi = xp.where(f >= 0.0, t, hi)
        lo = xp.where(f < 0.0, t, lo)
        step = f / xp.where(df > 0.0, df, math.inf)
        t_new = t - step
        converged = (f == 0.0) | ((df > 0.0) & (xp.abs(step) <= tol))
        t_new = xp.where(converged | ((t_new > lo) & (t_new < hi)), t_new, 0.5 * (lo + hi))
        t = xp.where(done, t, t_new)
        done = done | converged | (hi - lo <= tol)
        if xp.all(done):
            break
    return t


def _node(xp):
    """(a2, a1): a2[j] per vehicle, row j[k] of column k of an (nq, k) array, and a1[j] of an (nq,)
    array; for one vehicle (``_Py``), its (nq,) nodes' values at j as Python numbers."""
    if xp is _Py:
        return (lambda a, j: a.item(j)), (lambda a, j: a.item(j))
    return (lambda a, j: a[j, np.arange(a.shape[1])]), (lambda a, j: a[j])


def _motor_angle_time(motor: _Motor, phie, ts, tq, phiq, tol, xp=np):
    """Times >= ts at which the motor angle phi(t) reaches ``phie`` (it does within the interval).

    phi is increasing: the first query node with phi >= phie brackets the root, and the linear
    interpolation from the node before starts Newton (already second-order accurate).
    """
    at, at1 = _node(xp)
    j = np.count_nonzero(phiq < phie, axis=None if xp is _Py else 0)
    t1, p1 = at1(tq, j), at(phiq, j)
    first = j == 0
    t0 = xp.where(first, 0.0, at1(tq, j - 1))
    p0 = xp.where(first, 0.0, at(phiq, j - 1))
    lo, hi = xp.maximum(t0, ts), t1
    t = t0 + (t1 - t0) * (phie - p0) / xp.where(p1 > p0, p1 - p0, math.inf)
    t = xp.where((t > lo) & (t < hi), t, 0.5 * (lo + hi))

    def f_df(t):
        phi, om = motor.phi_omega(t)
        return phi - phie, om

    return _newton(f_df, lo, hi, t, tol, xp)


def _tightening_time(motor: _Motor, ts, phis, als, rel_t, rel_e, top, v_e, tq, phiq, tol, xp=np):
    """First times >= ts at which the cable tightens, eps_c(alpha(t)) >= eps_free(t) (inf if none).

    g(t) = eps_c - eps_free increases in SLACK (the crank pulls in, the shell inflates), so the first
    query node with g >= 0 brackets the root; Newton starts from the secant of g over the bracket.
    """
    def g_of(t, phi, xp):
        a = xp.minimum(als + (phi - phis), _PI)
        return crank_contraction(a, top, xp) - free_contraction(t - rel_t, rel_e, v_e, xp)

    g_ts = g_of(ts, phis, xp)
    if xp is _Py and g_ts >= 0.0:
        return ts
    tqb = tq if xp is _Py else tq[:, None]
    gq = g_of(tqb, phiq, np)
    cross = (gq >= 0.0) & (tqb > ts)
    at, at1 = _node(xp)
    j = np.argmax(cross, axis=0)
    found = at(cross, j)
    if xp is _Py and not found:
        return math.inf
    first = j == 0
    t_before = at1(tq, j - 1)
    t_lo = xp.where(first, ts, xp.maximum(t_before, ts))
    g_lo = xp.where(first | (t_before <= ts), g_ts, at(gq, j - 1))
    t_hi, g_hi = at1(tq, j), at(gq, j)
    t = t_lo + (t_hi - t_lo) * (-g_lo) / xp.where(g_hi > g_lo, g_hi - g_lo, math.inf)
    t = xp.where((t > t_lo) & (t < t_hi), t, 0.5 * (t_lo + t_hi))

    def f_df(t):
        phi, om = motor.phi_omega(t)
        a = xp.minimum(als + (phi - phis), _PI)
        tau = t - rel_t
        g = crank_contraction(a, top, xp) - free_contraction(tau, rel_e, v_e, xp)
        inflating = rel_e - v_e * tau * tau > 0.0
        return g, 0.5 * top * xp.cos(0.5 * a) * om + xp.where(inflating, 2.0 * v_e * tau, 0.0)

    te = xp.maximum(_newton(f_df, t_lo, t_hi, t, tol, xp), ts)
    return te if xp is _Py else np.where(g_ts >= 0.0, ts, np.where(found, te, np.inf))


# -- the event walk -------------------------------------------------------------------------------
def _walk(motor: _Motor, tq, phiq, alpha, mode, rel_t, rel_e, pulses, idle, c_tau, top, v_e, t_end,
          ratchet=False, drop: _DropMotor | None = None, psiq=None):
    """Walk the mode events of one interval for k vehicles: per-vehicle arrays of size k, query
    nodes (nq, k); with ``motor.xp`` = _Py one vehicle's floats and its (nq,) nodes.

    ``ratchet`` (the ``reengagement="ratchet"`` reading): SLACK is a free revolution from alpha = 0
    to 2 pi; the cable re-engages (SLACK -> LOADED) only at a revolution's start with the shell fully
    refilled (eps_free = 0), else the crank turns another free revolution. ``drop`` (the
    ``loaded_speed="drop"`` reading, with ``c_tau`` 1): the LOADED crank angle is Psi of the drop
    motor, ``psiq`` at the nodes, instead of the motor angle.

    Returns per-node crank angle, mode, release anchor and speed factor, and the pulse count and
    idle time at the interval's end.
    """
    xp = motor.xp
    one = xp is _Py
    tol = 1e-15 * max(t_end, 1.0)  # event times to ~100 ulps
    alpha_q = np.empty(phiq.shape)
    mode_q = np.empty(phiq.shape, dtype=np.int8)
    rel_t_q = np.empty(phiq.shape)
    rel_e_q = np.empty(phiq.shape)
    kappa_q = np.empty(phiq.shape)
    tql = tq.tolist() if one else None
    tqc = tq[:, None]
    ts = phis = psis = 0.0 if one else np.zeros(phiq.shape[1])
    psi_end = None if drop is None else psiq[-1]
    als = alpha
    active = None if one else np.ones(phiq.shape[1], dtype=bool)
    phi_end = phiq[-1]
    # At most three mode events per crank revolution: bound the walk by the revolutions.
    most, slowest = (phi_end, c_tau) if one else (phi_end.max(), c_tau.min())
    max_events = 8 + 3 * int(most / (_TWO_PI * min(slowest, 1.0)) + 2)
    for _ in range(max_events):
        kappa = speed_factor(mode, c_tau, xp)
        # LOADED ends at alpha = pi, RELEASE (and a ratchet's free revolution) at alpha = 2 pi: a
        # closed form in phi.
        phie = phis + (_end_angle(mode) - als) / kappa
        # The ratchet re-engages at once where the shell has refilled at a revolution's start.
        refilled = ((free_contraction(ts - rel_t, rel_e, v_e, xp) <= 0.0) & (als == 0.0)) if ratchet else False
        if one:
            slack = mode == SLACK
            if slack and ratchet and refilled:
                te = ts
            elif slack and not ratchet:
                te = _tightening_time(motor, ts, phis, als, rel_t, rel_e, top, v_e, tq, phiq, tol, xp)
            elif drop is not None and mode == LOADED:
                psie = psis + (_PI - als)
                te = _motor_angle_time(drop, psie, ts, tq, psiq, tol, xp) if psi_end >= psie else math.inf
            else:
                te = _motor_angle_time(motor, phie, ts, tq, phiq, tol, xp) if phi_end >= phie else math.inf
            j0, j1 = bisect_left(tql, ts), bisect_left(tql, te)
            if drop is not None and mode == LOADED:
                alpha_q[j0:j1] = als + (psiq[j0:j1] - psis)
            else:
                alpha_q[j0:j1] = als + kappa * (phiq[j0:j1] - phis)
            mode_q[j0:j1], rel_t_q[j0:j1], rel_e_q[j0:j1], kappa_q[j0:j1] = mode, rel_t, rel_e, kappa
            ev = te < math.inf
        else:
            te = np.full(ts.size, np.inf)
            slack = active & (mode == SLACK)
            turning = (mode != SLACK) | (slack & ~refilled) if ratchet else mode != SLACK
            if drop is not None:
                on_psi = mode == LOADED
                psie = psis + (_PI - als)
                turning = turning & ~on_psi
                hitd = active & on_psi & (psi_end >= psie)
                if hitd.any():
                    c = np.nonzero(hitd)[0]
                    te[c] = _motor_angle_time(drop.take(c), psie[c], ts[c], tq, psiq[:, c], tol)
            hit = active & turning & (phi_end >= phie)
            if hit.any():
                c = np.nonzero(hit)[0]
                te[c] = _motor_angle_time(motor.take(c), phie[c], ts[c], tq, phiq[:, c], tol)
            if ratchet:
                te = np.where(slack & refilled, ts, te)
            elif slack.any():
                c = np.nonzero(slack)[0]
                te[c] = _tightening_time(motor.take(c), ts[c], phis[c], als[c], rel_t[c], rel_e[c],
                                         top[c], v_e[c], tq, phiq[:, c], tol)
            inside = (tqc >= ts) & (tqc < te) & active
            seg = als + kappa * (phiq - phis)
            if drop is not None:
                seg = np.where(mode == LOADED, als + (psiq - psis), seg)
            np.copyto(alpha_q, seg, where=inside)
            np.copyto(mode_q, mode, where=inside)
            np.copyto(rel_t_q, rel_t, where=inside)
            np.copyto(rel_e_q, rel_e, where=inside)
            np.copyto(kappa_q, kappa, where=inside)
            ev = np.isfinite(te)
        idle = idle + xp.where(slack, xp.maximum(xp.minimum(te, t_end) - ts, 0.0), 0.0)
        if not one:
            active = ev
        if not (ev if one else ev.any()):
            break
        # The event: LOADED -> RELEASE sets the release anchor and counts a pulse.
        te = xp.where(ev, te, 0.0)
        phi_e = motor.phi_omega(te)[0]
        if drop is not None:
            psis = xp.where(ev, drop.phi_omega(te)[0], psis)
        was_loaded = ev & (mode == LOADED)
        rel_t = xp.where(was_loaded, te, rel_t)
        rel_e = xp.where(was_loaded, top, rel_e)
        pulses = pulses + was_loaded
        turned = (mode == SLACK) & (not refilled) if (one and ratchet) else (
            (mode == SLACK) & ~refilled if ratchet else False)  # a ratchet's free revolution ended
        new_alpha = xp.where(mode == SLACK, xp.where(turned, 0.0, als + (phi_e - phis)),
                             xp.where(mode == LOADED, _PI, 0.0))
        als = xp.where(ev, new_alpha, als)
        mode = xp.where(ev, xp.where(turned, SLACK, _next_mode(mode, xp)), mode)
        phis = xp.where(ev, phi_e, phis)
        ts = xp.where(ev, te, ts)
        if not one:
            mode = mode.astype(np.int8)
    else:  # pragma: no cover - the bound above counts every event a revolution can have
        raise ParameterError("n_steps", "more crank events in one interval than its revolutions allow")
    return alpha_q, mode_q, rel_t_q, rel_e_q, kappa_q, pulses, idle


# -- evaluation of every query node -------------------------------------------------------------
def _evaluate(tq_col, alpha_q, mode_q, rel_t_q, rel_e_q, kappa_q, wq, top, v_e, only=None, held=True):
    """eps, d eps/dt and the taut flag at every node (eqs 6-8): eps = eps_c where the cable is taut,
    else eps_free. ``only`` names the one mode of every node when known, to skip terms that vanish
    (same operations, same result)."""
    if only != SLACK:
        eps_c = crank_contraction(alpha_q, top)
        deps_c = np.cos(0.5 * alpha_q)  # d eps_c / dt = C_s l cos(alpha / 2) d alpha / dt
        deps_c *= 0.5 * top
        deps_c *= kappa_q
        deps_c *= wq
        if only == LOADED:
            return eps_c, deps_c, np.ones(eps_c.shape, dtype=bool)
    tau = tq_col - rel_t_q
    eps_f = free_contraction(tau, rel_e_q, v_e)
    deps_f = (-2.0 * v_e) * tau
    deps_f *= eps_f > 0.0
    if only == SLACK:
        return eps_f, deps_f, np.zeros(eps_f.shape, dtype=bool)
    taut = follows_crank(mode_q, eps_c, eps_f, held)
    return np.where(taut, eps_c, eps_f), np.where(taut, deps_c, deps_f), taut


_KERNEL = None


def _kernel():
    """physics/actuator_kernel.py (numba), imported on first use: it imports this module."""
    global _KERNEL
    if _KERNEL is None:
        from . import actuator_kernel

        _KERNEL = actuator_kernel
    return _KERNEL


class Actuator:
    """The crank-cable-shell actuator of N vehicles of one prototype (eqs 6-8) plus its jet.

    Parameters
    ----------
    prototype:
        Geometry and default coefficients.
    n:
        Number of vehicles.
    motor_time_constant:
        First-order motor time constant (s), >= 0; 0 means the crank speed follows the command at
        once. Scalar or one per vehicle.
    c_s, v_e, c_tau:
        Per-vehicle overrides of C_s (-), V_e (m/s^2) and C_tau (-); default: the prototype's.
    reengagement, refill:
        The paper's readings (docs/MODEL.md, section 3), for all vehicles; None takes the
        prototype's ``[model]`` table (default ``"profile"`` and ``"held"``). ``reengagement``:
        ``"profile"`` (the cable tightens where eps_c meets eps_free, Fig 9b) or ``"ratchet"`` (only
        at a revolution's start with the shell fully refilled). ``refill``: ``"held"`` (eps =
        max(eps_c, eps_free) in the release half-turn, eq 8b) or ``"free"`` (eps = eps_free there).
    loaded_speed, speed_drop:
        The loaded crank speed (physics/motor.py's :class:`LoadedSpeedLaw`): ``"ratio"`` (C_tau
        omega_m, eq 8a), ``"drop"`` (max(omega_m - d_omega, 0), d_omega = ``speed_drop`` rad/s,
        default :func:`~softjet_env.physics.motor.calibrated_speed_drop`, 1.026 rad/s from P3's
        7.65 rad/s <-> 1.13 pps) or ``"motor"`` (the prototype's DC motor, its ``[motor]`` table,
        under the shell's load: omega_L(w) of :meth:`LoadedSpeedLaw.half_turn_speed` at the
        interval's mean free speed w; the result then carries ``electrical_power``). None takes
        the prototype's ``[model]`` table.
    """

    #: Use the compiled kernel (physics/actuator_kernel.py) when ``softjet_env.compiled`` is on and
    #: the readings are covered; False keeps this actuator on the numpy path (set per instance).
    use_kernel: bool = True

    def __init__(self, prototype, n: int = 1, *, motor_time_constant=0.05, c_s=None, v_e=None,
                 c_tau=None, reengagement=None, refill=None, loaded_speed=None, speed_drop=None):
        if int(n) < 1:
            raise ParameterError("n", f"number of vehicles must be >= 1, got {n!r}")
        model = getattr(prototype, "model", None) or {}
        self.reengagement = check_reading("reengagement", model.get("reengagement", "profile")
                                          if reengagement is None else reengagement)
        self.refill = check_reading("refill", model.get("refill", "held") if refill is None else refill)
        self._ratchet = self.reengagement == "ratchet"
        self._held = self.refill == "held"
        self.loaded_speed = check_reading("loaded_speed", model.get("loaded_speed", "ratio")
                                          if loaded_speed is None else loaded_speed)
        from .motor import LoadedSpeedLaw, calibrated_speed_drop  # (motor.py imports the prototypes)

        d = model.get("speed_drop", None) if speed_drop is None else speed_drop
        d = calibrated_speed_drop() if d is None else float(d)
        if not (math.isfinite(d) and 0.0 <= d <= MAX_CRANK_SPEED):
            raise ParameterError("speed_drop", f"must lie in [0, {MAX_CRANK_SPEED:g}] rad/s, got {d!r} rad/s")
        self.speed_drop = d
        #: The loaded-speed rule, one mechanism with physics/motor.py's DC motor.
        self.loaded_speed_law = (LoadedSpeedLaw("speed_drop", d_omega=d) if self.loaded_speed == "drop"
                                 else LoadedSpeedLaw("c_tau"))
        self._drop = self.loaded_speed == "drop"
        #: ``loaded_speed="motor"``: the DC motor's loaded half-turn speed (physics/motor.py,
        #: HalfTurnSpeeds), a speed factor per vehicle and control interval in place of C_tau.
        self._motor = self.loaded_speed == "motor"
        self._half_turn = None
        if self._motor:
            from .motor import prototype_motor

            self.loaded_speed_law = LoadedSpeedLaw("motor", motor=prototype_motor(prototype))
        self.prototype = prototype
        self.n = int(n)
        self._pconst = None  # per-prototype constants of advance()
        self._grids: dict = {}  # query times and motor decay per (dt, n_steps, time constants)
        self.motor_time_constant = _per_vehicle(
            "motor_time_constant", motor_time_constant, self.n, 0.0, 60.0, lo_open=False
        )
        self.set_coefficients(c_s=c_s, v_e=v_e, c_tau=c_tau)
        self.reset()

    # -- parameters ---------------------------------------------------------------------------
    def set_coefficients(self, *, c_s=None, v_e=None, c_tau=None, motor_time_constant=None,
                         index=None):
        """Change per-vehicle coefficients (all vehicles, or those selected by ``index``)."""
        p = self.prototype
        cs_max = p.geometric_limit / (2.0 * p.crank_length)
        if not hasattr(self, "c_s"):
            self.c_s = np.full(self.n, p.c_s)
            self.v_e = np.full(self.n, p.v_e)
            self.c_tau = np.full(self.n, p.c_tau)
        sel = slice(None) if index is None else index
        count = self.n if index is None else np.arange(self.n)[sel].size
        if c_s is not None:
            self.c_s[sel] = _per_vehicle("c_s", c_s, count, 0.0, cs_max, lo_open=True)
        if v_e is not None:
            self.v_e[sel] = _per_vehicle("v_e", v_e, count, 0.0, 1e3, lo_open=True)
        if c_tau is not None:
            self.c_tau[sel] = _per_vehicle("c_tau", c_tau, count, 0.0, 1.0, lo_open=True)
        if motor_time_constant is not None:
            self.motor_time_constant[sel] = _per_vehicle(
                "motor_time_constant", motor_time_constant, count, 0.0, 60.0, lo_open=False
            )
        self._top = 2.0 * self.c_s * p.crank_length  # eps at the crank's full pull (m)
        if self._motor:  # the motor's load depends on C_s and V_e
            from .motor import HalfTurnSpeeds

            if self._half_turn is None:
                self._half_turn = HalfTurnSpeeds(self.loaded_speed_law, p, self.c_s, self.v_e)
            else:
                self._half_turn.set(self.c_s, self.v_e)

    @property
    def eps_max(self) -> np.ndarray:
        """Contraction at full crank pull per vehicle, C_s 2 l (m)."""
        return self._top

    # -- state --------------------------------------------------------------------------------
    _STATE = ("alpha", "motor_speed", "mode", "release_eps", "time_since_release", "pulses",
              "idle_time", "time", "eps", "eps_rate", "last_command", "loaded_ratio")

    def reset(self, index=None, *, alpha=0.0, motor_speed=0.0):
        """Crank at ``alpha`` (rad, taken modulo pi: the first half-turn; scalar or one per selected
        vehicle), motor at ``motor_speed`` (rad/s).

        At alpha = 0 the shell is unstrained and the cable just taut. At alpha > 0 the taut cable
        already holds the shell at the crank's contraction eps_c(alpha) (eq 7), so the first step
        starts from there instead of jumping to it (a jump would expel water without a jet);
        callers take the water volume V_max - dV(eps) from :attr:`eps` (docs/MODEL.md, section 3).
        """
        sel = slice(None) if index is None else index
        if not hasattr(self, "alpha"):
            for k in self._STATE:
                setattr(self, k, np.zeros(self.n, dtype={"mode": np.int8, "pulses": np.int64}.get(k, float)))
        a = np.mod(np.asarray(alpha, dtype=float), _PI)
        self.alpha[sel] = a
        self.motor_speed[sel] = motor_speed
        self.release_eps[sel] = 0.0
        self.time_since_release[sel] = 1e9
        for k in ("pulses", "idle_time", "time", "eps_rate"):
            getattr(self, k)[sel] = 0
        self.eps[sel] = crank_contraction(self.alpha[sel], self._top[sel])
        self.mode[sel] = np.where(self.alpha[sel] > 0.0, LOADED, SLACK)
        self.last_command[sel] = motor_speed
        # the LOADED speed factor of the last interval: C_tau, 1 (drop) or the motor's
        self.loaded_ratio[sel] = (self._half_turn.ratio(self.motor_speed)[sel] if self._motor
                                  else 1.0 if self._drop else self.c_tau[sel])

    @property
    def taut(self) -> np.ndarray:
        """Cable taut now (bool per vehicle): the rule of the last step's end."""
        eps_c = crank_contraction(self.alpha, self._top)
        eps_f = free_contraction(self.time_since_release, self.release_eps, self.v_e)
        return follows_crank(self.mode, eps_c, eps_f, self._held)

    @property
    def crank_speed(self) -> np.ndarray:
        """Actual crank speed now (rad/s): the loaded speed while LOADED, else omega_m."""
        if self._drop:
            return np.where(self.mode == LOADED, self.loaded_speed_law.loaded(self.motor_speed), self.motor_speed)
        return speed_factor(self.mode, self.loaded_ratio if self._motor else self.c_tau) * self.motor_speed

    def crank_state_one(self) -> tuple[float, bool]:
        """Vehicle 0's (crank speed rad/s, cable taut) as Python values: :attr:`crank_speed` and
        :attr:`taut` by the same rules without the array overhead (the environments' hot path)."""
        mode, w = self.mode.item(0), self.motor_speed.item(0)
        if mode == LOADED:
            if self._drop:
                return self.loaded_speed_law.loaded(w, xp=_Py), True
            return (self.loaded_ratio if self._motor else self.c_tau).item(0) * w, True
        if mode == RELEASE and self._held:
            eps_c = crank_contraction(self.alpha.item(0), self._top.item(0), _Py)
            eps_f = free_contraction(self.time_since_release.item(0), self.release_eps.item(0),
                                     self.v_e.item(0), _Py)
            return w, eps_c >= eps_f
        return w, False

    def get_state(self) -> dict[str, np.ndarray]:
        return {k: getattr(self, k).copy() for k in self._STATE}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        for k, v in state.items():
            getattr(self, k)[...] = v

    # -- the interval -------------------------------------------------------------------------
    def _command(self, omega_command) -> np.ndarray:
        """The validated command, broadcast to (N,) (a read-only view)."""
        w_c = np.broadcast_to(np.asarray(omega_command, dtype=float), (self.n,))
        bad = ~((w_c >= 0.0) & (w_c <= MAX_CRANK_SPEED))
        if bad.any():
            i = int(np.nonzero(bad)[0][0])
            try:
                check_crank_speed("omega_command", float(w_c[i]), None)
            except ParameterError as exc:
                raise ParameterError("omega_command", f"{str(exc).split(': ', 1)[1]}, vehicle {i}") from None
        return w_c

    def _prototype_constants(self):
        """Per-prototype constants of the hot loop, recomputed only when the prototype changes."""
        p = self.prototype
        c = self._pconst
        if c is None or c[0] is not p:
            grid, values, slopes = p.volume_lookup
            c = (p, grid, values, slopes, p.nozzle_area, p.c_f_out, p.c_f_in, p.v_max,
                 bool(np.all(slopes >= 0.0)), _UniformLookup.build(grid, values, slopes))
            self._pconst = c
        return c

    def _time_grid(self, dt, n_steps):
        """Query times (step midpoints, then the interval end) and the motor's decay there.

        Cached per (dt, n_steps, time constants): they repeat from one control interval to the next.
        The arrays are read-only.
        """
        T = self.motor_time_constant
        key = (dt, n_steps, T.tobytes())
        g = self._grids.get(key)
        if g is not None:
            return g
        if len(self._grids) >= 16:
            self._grids.clear()
        tq = np.empty(n_steps + 1)
        tq[:n_steps] = (np.arange(n_steps) + 0.5) * dt
        tq[n_steps] = n_steps * dt
        ideal = T <= 0.0
        Tsafe = np.where(ideal, 1.0, T)
        decay = np.where(ideal[None, :], 0.0, np.exp(-tq[:, None] / Tsafe[None, :]))
        omd = 1.0 - decay
        g = (tq, tq[:, None], decay, omd, ideal, Tsafe, bool(ideal.all()))
        for a in g[:-1]:
            a.flags.writeable = False
        self._grids[key] = g
        return g

    def advance(self, omega_command, dt: float, n_steps: int = 1) -> IntervalResult:
        """Advance all vehicles by ``n_steps`` physics steps of ``dt`` (s) at a held command.

        ``omega_command`` (rad/s, in [0, limits.MAX_CRANK_SPEED]; scalar or one per vehicle) is the
        commanded free crank speed for the whole interval. Returns the per-step outputs (n_steps, N).
        """
        if self.n == 1:
            if isinstance(omega_command, _SCALARS) and 0.0 <= omega_command <= MAX_CRANK_SPEED:
                w = float(omega_command)
            else:
                w = float(self._command(omega_command)[0])
        else:
            w_c = self._command(omega_command)
        if not (dt > 0.0 and math.isfinite(dt)) or int(n_steps) < 1:
            raise ParameterError("dt", f"need dt > 0 and n_steps >= 1, got dt={dt!r}, n_steps={n_steps!r}")
        n_steps = int(n_steps)
        grid = self._time_grid(dt, n_steps)
        if self.use_kernel and compiled.enabled():  # tested equal; None where it does not cover
            res = _kernel().advance(self, np.array((w,)) if self.n == 1 else np.array(w_c, dtype=float),
                                    dt, n_steps, grid)
            if res is not None:
                return res
        tq, tq_col, decay, omd, ideal, Tsafe, all_ideal = grid
        t_end = n_steps * dt
        if self.n == 1:
            return self._advance_one(w, dt, n_steps, tq, tq_col, decay, omd, ideal, Tsafe, all_ideal,
                                     t_end)
        top, v_e, c_tau = self._top, self.v_e, self.c_tau
        if self._drop:
            c_tau = np.ones(self.n)
        dw = self.motor_speed - w_c
        if all_ideal:
            wq = np.broadcast_to(w_c, decay.shape)
            phiq = tq_col * w_c
        else:
            wq = dw * decay
            wq += w_c
            phiq = tq_col * w_c
            phiq += (dw * self.motor_time_constant) * omd  # (dw T = 0 for an ideal motor)
        mode, alpha, rel_e = self.mode, self.alpha, self.release_eps
        rel_t0 = -self.time_since_release  # release time relative to the interval's start
        phi_end = phiq[-1]
        if self._motor:  # the motor's half-turn speed at the interval's mean free speed
            c_tau = self._half_turn.ratio(phi_end / t_end)
        kappa = speed_factor(mode, c_tau)
        # Which vehicles have a mode event in the interval? Usually none: then one segment.
        slack = mode == SLACK
        if self._ratchet:  # refilled at the start, or the free revolution ends
            refilled = (free_contraction(-rel_t0, rel_e, v_e) <= 0.0) & (alpha == 0.0)
            g_end = np.where(refilled, 0.0, phi_end - (_TWO_PI - alpha))
        else:
            g_end = (crank_contraction(np.minimum(alpha + phi_end, _PI), top)
                     - free_contraction(t_end - rel_t0, rel_e, v_e))
        event = np.where(slack, g_end >= 0.0, phi_end * kappa >= _end_angle(mode) - alpha)
        alpha_q = kappa * phiq
        alpha_q += alpha
        drop = psiq = None
        if self._drop:
            drop = _DropMotor(_Motor(w_c, dw, Tsafe, ideal), self.speed_drop)
            psiq = drop.nodes(tq_col, phiq)
            loaded = mode == LOADED
            event = np.where(loaded, psiq[-1] >= _PI - alpha, event)
            alpha_q = np.where(loaded, alpha + psiq, alpha_q)
        idle = self.idle_time + np.where(slack, t_end, 0.0)
        if not event.any():
            mode_q, rel_t_q, rel_e_q, kappa_q, pulses = mode, rel_t0, rel_e, kappa, self.pulses
        elif event.all():
            alpha_q, mode_q, rel_t_q, rel_e_q, kappa_q, pulses, idle = _walk(
                _Motor(w_c, dw, Tsafe, ideal), tq, phiq, alpha, mode, rel_t0, rel_e, self.pulses,
                self.idle_time, c_tau, top, v_e, t_end, self._ratchet, drop, psiq)
        else:  # walk the vehicles with events, the others keep their one segment
            c = np.nonzero(event)[0]
            nq = tq.size
            mode_q, rel_t_q, rel_e_q, kappa_q = (np.repeat(x[None, :], nq, axis=0)
                                                 for x in (mode, rel_t0, rel_e, kappa))
            pulses = self.pulses.copy()
            out = _walk(_Motor(w_c[c], dw[c], Tsafe[c], ideal[c]), tq, phiq[:, c], alpha[c], mode[c],
                        rel_t0[c], rel_e[c], self.pulses[c], self.idle_time[c], c_tau[c], top[c],
                        v_e[c], t_end, self._ratchet, None if drop is None else drop.take(c),
                        None if psiq is None else psiq[:, c])
            for arr, part in zip((alpha_q, mode_q, rel_t_q, rel_e_q, kappa_q), out[:5], strict=True):
                arr[:, c] = part
            pulses[c], idle[c] = out[5], out[6]
        res, eps, eps_rate, alpha_end = self._finish(dt, n_steps, tq_col, alpha_q, mode_q, rel_t_q,
                                                     rel_e_q, kappa_q, wq, None)
        # Commit the end state (fresh arrays: callers may keep the old ones).
        def last(a):
            return a[-1] if a.ndim == 2 else a.copy()

        self.alpha = alpha_end
        self.mode = last(mode_q).astype(np.int8)
        self.release_eps = last(rel_e_q).astype(float)
        self.time_since_release = t_end - last(rel_t_q)
        self.pulses = pulses
        self.idle_time = idle
        self.motor_speed = np.array(wq[-1])
        self.time = self.time + t_end
        self.eps = eps[-1].copy()
        self.eps_rate = eps_rate[-1].copy()
        self.last_command = w_c.copy()
        if self._motor:
            self.loaded_ratio = c_tau
            self._electrical(res, wq)
        return res

    def _advance_one(self, w, dt, n_steps, tq, tq_col, decay, omd, ideal, Tsafe, all_ideal, t_end):
        """:meth:`advance` for N == 1 with the state as Python floats: the same rules, the same
        walk (:func:`_walk` with ``_Py``) and the same evaluation, without the array overhead."""
        alpha, mode, rel_e, tsr = (self.alpha.item(), self.mode.item(), self.release_eps.item(),
                                   self.time_since_release.item())
        top, v_e, c_tau, T, w0 = (self._top.item(), self.v_e.item(), self.c_tau.item(),
                                  self.motor_time_constant.item(), self.motor_speed.item())
        if self._drop:
            c_tau = 1.0
        dw = w0 - w
        if all_ideal:
            wq = np.full(tq_col.shape, w)
            phiq = tq_col * w
        else:
            wq = dw * decay
            wq += w
            phiq = tq_col * w
            phiq += (dw * T) * omd
        phi_end = phiq.item(-1)
        if self._motor:
            c_tau = self._half_turn.ratio_one(phi_end / t_end)
            self.loaded_ratio = np.full(1, c_tau)
        kappa = speed_factor(mode, c_tau, _Py)
        if mode == SLACK and self._ratchet:  # refilled at the start, or the free revolution ends
            event = (free_contraction(tsr, rel_e, v_e, _Py) <= 0.0 and alpha == 0.0) or phi_end >= _TWO_PI - alpha
        elif mode == SLACK:
            g_end = (crank_contraction(min(alpha + phi_end, _PI), top, _Py)
                     - free_contraction(t_end + tsr, rel_e, v_e, _Py))
            event = g_end >= 0.0
        else:
            event = phi_end * kappa >= _end_angle(mode) - alpha
        drop = psiq = None
        if self._drop:
            ideal1 = np.array([T <= 0.0])
            psiq = _DropMotor(_Motor(np.array([w]), np.array([dw]), np.array([Tsafe.item()]), ideal1),
                              self.speed_drop).nodes(tq_col, phiq)
            drop = _DropMotor(_Motor(w, dw, Tsafe.item(), T <= 0.0, _Py), self.speed_drop)
            if mode == LOADED:
                event = psiq.item(-1) >= _PI - alpha
        pulses, idle = self.pulses.item(), self.idle_time.item()
        only = None
        if not event:
            if drop is not None and mode == LOADED:
                alpha_q = alpha + psiq
            else:
                alpha_q = kappa * phiq
                alpha_q += alpha
            mode_q, rel_t_q, rel_e_q, kappa_q = mode, -tsr, rel_e, kappa
            only = mode
            if mode == SLACK:
                idle += t_end
        else:
            a_q, m_q, rt_q, re_q, k_q, pulses, idle = _walk(
                _Motor(w, dw, Tsafe.item(), T <= 0.0, _Py), tq, phiq[:, 0], alpha, mode, -tsr, rel_e,
                pulses, idle, c_tau, top, v_e, t_end, self._ratchet, drop,
                None if psiq is None else psiq[:, 0])
            alpha_q, mode_q, rel_t_q, rel_e_q, kappa_q = (x[:, None] for x in (a_q, m_q, rt_q, re_q, k_q))
        res, eps, eps_rate, self.alpha = self._finish(dt, n_steps, tq_col, alpha_q, mode_q, rel_t_q,
                                                      rel_e_q, kappa_q, wq, only)
        if only is None:
            rel_e, tsr = rel_e_q.item(-1), t_end - rel_t_q.item(-1)
            self.mode = mode_q[-1].astype(np.int8)
            self.pulses = np.full(1, pulses, dtype=np.int64)
        else:  # same mode, same pulse count
            tsr = t_end + tsr
            self.mode = self.mode.copy()
        buf = np.array((rel_e, tsr, idle, self.time.item() + t_end, w))
        self.release_eps, self.time_since_release, self.idle_time, self.time, self.last_command = (
            buf[0:1], buf[1:2], buf[2:3], buf[3:4], buf[4:5])
        self.motor_speed = wq[-1]
        self.eps = eps[-1]
        self.eps_rate = eps_rate[-1]
        if self._motor:
            self._electrical(res, wq)
        return res

    def _electrical(self, res: IntervalResult, wq) -> None:
        """The motor reading's per-step free speed and electrical power into ``res``."""
        w = np.broadcast_to(wq, res.crank_speed.shape) if np.ndim(wq) < 2 else wq[: res.crank_speed.shape[0]]
        res.motor_speed = np.array(w, dtype=float)
        res.electrical_power = self.loaded_speed_law.motor.powers(res.motor_speed, res.crank_speed)["electrical"]

    def _finish(self, dt, n_steps, tq_col, alpha_q, mode_q, rel_t_q, rel_e_q, kappa_q, wq, only):
        """Evaluate every query node at once (eqs 6-8, 5, 10-13) and build the result.

        Returns the result, the node eps and eps_rate, and the crank angle at the interval's end.
        """
        _, grid, values, slopes, area, c_out, c_in, v_max, slopes_ok, lookup = self._prototype_constants()
        if self._drop:  # the loaded speed of the drop reading; kappa_q is 1 there
            wq = np.where(mode_q == LOADED, self.loaded_speed_law.loaded(wq), wq)
        eps, eps_rate, taut = _evaluate(tq_col, alpha_q, mode_q, rel_t_q, rel_e_q, kappa_q, wq,
                                        self._top, self.v_e, only, self._held)
        # np.interp's binary search costs ~200 ns a sample once neighbours in memory (vehicles)
        # lie in different cells, already from a few vehicles on (docs/SCALING.md, "Speed").
        if lookup is not None and eps.size >= 64 and lookup.worth_it(eps):
            dv, flow = lookup(eps)
        else:
            dv = _interp(eps, grid, values)
            flow = _interp(eps, grid, slopes)
        flow *= eps_rate
        # The flow's sign is known in one mode: outflow while LOADED, inflow otherwise.
        sign = None
        if only is not None and slopes_ok and self.motor_speed.item() >= 0.0 and rel_t_q <= 0.0:
            sign = 1 if only == LOADED else -1
        thrust = jet.jet_thrust(flow, area, c_out, c_in, RHO_WATER, sign=sign)
        if alpha_q.size < 2048 or not (alpha_q.min() >= 0.0 and alpha_q.max() < _TWO_PI):
            alpha_q = alpha_q % _TWO_PI  # (else a no-op, and slow for large arrays)
        m = slice(0, n_steps)
        dv_m = dv[m]
        res = IntervalResult(
            dt=dt,
            eps=eps[m],
            eps_rate=eps_rate[m],
            alpha=alpha_q[m],
            crank_speed=(kappa_q * wq)[m],
            taut=taut[m],
            flow=flow[m],
            thrust=thrust[m],
            water_volume=v_max - dv_m,
            ejected_volume=dv_m,
            end_ejected_volume=dv[-1],
        )
        return res, eps, eps_rate, (alpha_q[-1] if alpha_q.shape[1] == 1 else alpha_q[-1].copy())


class _UniformLookup:
    """``np.interp`` of two tables on one uniform grid, bit for bit, without its binary search.

    For large arrays of scattered points (many vehicles in different states) np.interp's search
    dominates; on a uniform grid the cell index is x / h up to one cell, fixed by comparing with the
    grid. Then np.interp's own formula: f[j] + s[j] (x - x[j]), s[j] = (f[j+1] - f[j]) / (x[j+1] - x[j]).
    """

    def __init__(self, grid, tables):
        self.grid = grid
        self.grid_next = grid[1:]
        self.h = (grid[-1] - grid[0]) / (grid.size - 1)
        self.inv_h = (grid.size - 1) / (grid[-1] - grid[0])
        self.tables = [(f, (f[1:] - f[:-1]) / (grid[1:] - grid[:-1])) for f in tables]

    @classmethod
    def build(cls, grid, *tables):
        """The lookup, or None when the grid is not uniform enough for the one-cell fix."""
        grid = np.asarray(grid, dtype=float)
        if grid.ndim != 1 or grid.size < 3 or grid[0] != 0.0:
            return None
        step = np.diff(grid)
        h = (grid[-1] - grid[0]) / (grid.size - 1)
        if not (h > 0.0 and np.all(np.abs(step - h) <= 1e-6 * h)):
            return None
        return cls(grid, tables)

    def worth_it(self, x) -> bool:
        """False when neighbours in memory mostly share a cell: np.interp's guess then wins."""
        row = x[x.shape[0] // 2] if x.ndim == 2 else x
        if row.size < 2:
            return False
        near = np.count_nonzero(np.abs(row[1:] - row[:-1]) <= self.h)
        return near < 0.75 * (row.size - 1)

    def __call__(self, x):
        grid = self.grid
        last = grid.size - 1
        j = (x * self.inv_h).astype(np.intp)  # grid[0] == 0
        inside = x.min() >= 0.0 and x.max() < grid[last]
        if inside:
            np.minimum(j, last - 1, out=j)
        else:
            np.clip(j, 0, last - 1, out=j)
        j -= grid[j] > x
        if not inside:
            np.maximum(j, 0, out=j)
        j += self.grid_next[j] <= x
        if not inside:
            np.minimum(j, last - 1, out=j)
        dx = x - grid[j]
        out = []
        for f, s in self.tables:
            r = s[j]
            r *= dx
            r += f[j]
            if not inside:
                r[x < 0.0] = f[0]
                r[x >= grid[last]] = f[last]
            out.append(r)
        return out


__all__ = ["Actuator", "IntervalResult", "READINGS", "SLACK", "LOADED", "RELEASE", "check_reading"]
