"""The crank-cable-shell model (paper eqs 6-8), written once: scalar kernels over plain arrays.

The crank angle alpha turns at the free motor speed omega_m, or at C_tau omega_m while it is
loaded, i.e. while the taut cable collapses the shell (crank in its first half-turn). The crank asks
for a contraction eps_c = C_s 2 l sin(alpha / 2) (eqs 6-7); the shell re-inflates on its own along
eps_free(t) = max(eps_r - V_e (t - t_r)^2, 0) from the state (eps_r, t_r) where the contraction
ended (eq 8c as read in docs/MODEL.md, section 3). One rule covers every phase:
eps = max(eps_c, eps_free). Each revolution has three modes:

* ``SLACK`` (first half-turn, before the cable tightens): the crank turns freely, the shell follows
  its own law; this is the crank's idle time.
* ``LOADED`` (first half-turn, cable taut): eps = eps_c and the crank turns at the loaded speed,
  until alpha = pi, where the release anchor (eps_r, t_r) is set and a pulse is counted.
* ``RELEASE`` (second half-turn): the crank turns freely; eps = max(eps_c, eps_free).

A first-order motor follows the commanded speed, so within a control interval omega_m(t) and the
motor angle phi(t) are closed forms (:func:`motor_angle`). Nothing here depends on the hull's
motion, so :func:`interval` computes a whole control interval of N vehicles at once: per vehicle
it walks the few mode events of the interval (:func:`walk`; each event located exactly by
bracketed Newton, :func:`newton`, on the motor angle or on the tightening gap), then evaluates
every query node (:func:`shell`, the volume tables at :func:`lookup`, the jet at
physics/jet.py's :func:`~softjet_env.physics.jet.thrust_of`). Outputs are sampled at step midpoints
(midpoint quadrature over the step) so that results converge at second order in the step except at
the one step per event.

The paper's alternative readings (docs/MODEL.md, section 3a) are flags of this one model:
``RATCHET`` (SLACK becomes whole free revolutions until the shell has refilled at a revolution's
start), not ``HELD`` (eps = eps_free in RELEASE) and ``DROP`` (the LOADED crank turns at
max(omega_m - d, 0), :func:`drop_angle`); the motor reading is a per-vehicle loaded speed factor,
computed by the caller (physics/actuator.py).

Every function takes floats, ints and float arrays only and allocates nothing but
:func:`interval`'s per-chunk scratch, so that a GPU compiler (numba.cuda, Warp) can take them:
:func:`walk` is one vehicle's events, :func:`shell` with :func:`cell`, :func:`lookup` and the
jet's kernel one node's evaluation; :func:`interval` is the CPU driver over vehicles and nodes
(a GPU driver would run one vehicle a thread over the same functions). They are compiled by
:func:`softjet_env.compiled.jit` (numba, ``nogil``: the Fig 21 sweep's threads run in parallel),
or run as plain Python with ``SOFTJET_COMPILED=0``. Tested against the independent time-stepped
model and closed forms (tests/test_independent_actuator.py, tests/test_actuator_kernel.py,
tests/test_readings.py).
"""

from __future__ import annotations

import math

import numpy as np

from .. import compiled
from .jet import thrust_of

#: The crank's modes.
SLACK, LOADED, RELEASE = 0, 1, 2
#: Flags of the readings (one int).
RATCHET, HELD, DROP = 1, 2, 4
#: Iterations of a Newton solve at most (it converges in a few).
MAX_ITER = 60
#: Rows of :func:`interval`'s per-step outputs ``blk``: eps (m), d eps/dt (m/s), alpha (rad),
#: crank speed (rad/s), flow (m^3/s), thrust (N), water volume (m^3), dV (m^3) and, when ``blk``
#: has a ninth row, the free motor speed (rad/s).
EPS, EPS_RATE, ALPHA, CRANK_SPEED, FLOW, THRUST, WATER, DV, MOTOR_SPEED = range(9)
#: Rows of the float end state ``st``: alpha, eps_r, time since release, idle time, time, motor
#: speed, eps, eps_rate, command, dV, crank speed, the contraction where the cable last tightened
#: and that of the last completed pulse's start (m).
(S_ALPHA, S_REL_E, S_TSR, S_IDLE, S_TIME, S_MOTOR, S_EPS, S_RATE, S_COMMAND, S_DV,
 S_CRANK, S_TIGHT, S_PULSE) = range(13)
STATE_ROWS = 13
#: Rows of the prototype's ``tables``: the eps grid, dV, its slopes, d dV/deps, its slopes.
#: Rows of the constants ``pc``: nozzle area, C_f1, C_f2, rho, V_max, 1/h of the grid, the drop d.
CHUNK = 16  # vehicles evaluated together (two cache lines of each output row)
PI = math.pi
TWO_PI = 2.0 * math.pi
_INF = math.inf
# the three functions whose roots the walk finds (one compiled Newton for all, a run-time kind)
_ANGLE, _DROP_ANGLE, _TIGHT = 0, 1, 2

_jit = compiled.jit(nogil=True)


@_jit
def _max(a, b):  # Python's max(a, b) and np.maximum, for numbers that are not NaN
    return b if b > a else a


@_jit
def _min(a, b):
    return b if b < a else a


# -- the rules of eqs 6-8, each once --------------------------------------------------------------
@_jit
def speed_factor(mode, c_tau):
    """Crank speed over motor speed: C_tau (or the motor's ratio) while LOADED (eq 8a), else 1."""
    return c_tau if mode == LOADED else 1.0


@_jit
def end_angle(mode):
    """The crank angle that ends a LOADED (pi) or RELEASE (2 pi) half-turn (rad)."""
    return PI if mode == LOADED else TWO_PI


@_jit
def drop_speed(w, d):
    """The drop reading's loaded crank speed max(omega_m - d, 0) (rad/s); physics/motor.py's
    ``LoadedSpeedLaw("speed_drop")`` uses it too (:data:`drop_speeds`)."""
    return _max(w - d, 0.0)


@_jit
def crank_contraction(alpha, top):
    """eps_c = C_s 2 l sin(alpha / 2) (m), eqs 6-7; ``top`` = C_s 2 l (m)."""
    return top * math.sin(0.5 * alpha)


@_jit
def crank_rate(alpha, top, kappa, w):
    """d eps_c / dt = C_s l cos(alpha / 2) d alpha / dt (m/s), d alpha/dt = ``kappa`` ``w``."""
    return math.cos(0.5 * alpha) * (0.5 * top) * kappa * w


@_jit
def free_contraction(tau, rel_e, v_e):
    """eps_free = max(eps_r - V_e tau^2, 0) (m), eq 8c; tau (s) since the release."""
    return _max(rel_e - v_e * tau * tau, 0.0)


@_jit
def free_rate(tau, eps_free, v_e):
    """d eps_free / dt = -2 V_e tau while the shell still refills, else 0 (m/s)."""
    return (-2.0 * v_e) * tau * (1.0 if eps_free > 0.0 else 0.0)


@_jit
def refilled(tau, alpha, rel_e, v_e):
    """The ratchet's re-engagement: the shell has refilled at a revolution's start."""
    return free_contraction(tau, rel_e, v_e) <= 0.0 and alpha == 0.0


@_jit
def slack_gap(t, phi, als, phis, rel_t, rel_e, top, v_e):
    """eps_c - eps_free at time t (s) and motor angle phi of a SLACK segment that started at
    crank angle ``als`` and motor angle ``phis``: the cable tightens where it reaches 0."""
    return crank_contraction(_min(als + (phi - phis), PI), top) - free_contraction(t - rel_t, rel_e, v_e)


@_jit
def shell(mode, alpha, tau, rel_e, kappa, w, top, v_e, held, drop, d):
    """(eps m, d eps/dt m/s, taut, crank speed rad/s) at one instant (eqs 6-8): eps = eps_c where
    the cable is taut (LOADED, or RELEASE with eps_c >= eps_free unless not ``held``), else
    eps_free; ``w`` the free motor speed, ``kappa`` the speed factor, ``d`` the drop reading's."""
    if mode == LOADED:
        if drop:
            w = drop_speed(w, d)
        return crank_contraction(alpha, top), crank_rate(alpha, top, kappa, w), True, kappa * w
    eps = free_contraction(tau, rel_e, v_e)
    if held and mode == RELEASE:
        eps_c = crank_contraction(alpha, top)
        if eps_c >= eps:
            return eps_c, crank_rate(alpha, top, kappa, w), True, kappa * w
    return eps, free_rate(tau, eps, v_e), False, kappa * w


#: :func:`drop_speed` as a numpy ufunc.
drop_speeds = compiled.vectorize(drop_speed)


# -- the motor ----------------------------------------------------------------------------------
@_jit
def motor_angle(t, w, dw, T, ideal):
    """(phi rad, omega_m rad/s) at t (s) from the interval's start: omega_m = w + dw e^(-t/T),
    phi = w t + dw T (1 - e^(-t/T)); T is 1 where ``ideal`` (T = 0: no decay term)."""
    e = 0.0 if ideal else math.exp(-t / T)
    return w * t + (0.0 if ideal else dw * T) * (1.0 - e), w + dw * e


@_jit
def drop_switch(w, dw, T, ideal, d):
    """(ends_up, c) of the drop reading: omega_m - d = u_inf + dw e^(-t/T) is monotone, so it
    changes sign at most once, at c = -T ln(-u_inf / dw); ``ends_up``: it ends above d."""
    u_inf = w - d
    u0 = u_inf if ideal else w + dw - d
    ends_up = u_inf >= 0.0
    change = (u0 < 0.0) == ends_up
    ratio = -u_inf / (dw if dw != 0.0 else 1.0) if change else 1.0
    c = -T * math.log(_max(ratio, 1e-300)) if change else 0.0
    return ends_up, c


@_jit
def drop_angle(t, w, dw, T, ideal, d, ends_up, c):
    """(Psi rad, d Psi/dt rad/s): Psi(t) = int_0^t max(omega_m - d, 0) dt, the drop reading's
    loaded crank angle (the crank stalls while omega_m < d). With Phi_u(t) = phi(t) - d t,
    Psi = Phi_u(t) - Phi_u(min(t, c)) when the speed ends above d, else Phi_u(min(t, c))."""
    phi, om = motor_angle(t, w, dw, T, ideal)
    tc = _min(t, c)
    phi_c = motor_angle(tc, w, dw, T, ideal)[0] - d * tc
    psi = (phi - d * t) - phi_c if ends_up else phi_c
    return psi, _max(om - d, 0.0)


# -- the event solvers --------------------------------------------------------------------------
@_jit
def _f_df(kind, t, target, w, dw, T, ideal, d, ends_up, c, als, phis, rel_t, rel_e, top, v_e):
    if kind == _ANGLE:
        phi, om = motor_angle(t, w, dw, T, ideal)
        return phi - target, om
    if kind == _DROP_ANGLE:
        psi, om = drop_angle(t, w, dw, T, ideal, d, ends_up, c)
        return psi - target, om
    phi, om = motor_angle(t, w, dw, T, ideal)
    a = _min(als + (phi - phis), PI)
    tau = t - rel_t
    eps_f = free_contraction(tau, rel_e, v_e)
    g = crank_contraction(a, top) - eps_f
    return g, crank_rate(a, top, 1.0, om) - free_rate(tau, eps_f, v_e)


@_jit
def newton(kind, lo, hi, t, tol, target, w, dw, T, ideal, d, ends_up, c, als, phis, rel_t, rel_e,
           top, v_e):
    """Root of f in [lo, hi] (f(lo) < 0 <= f(hi), f increasing) by bracketed Newton from t; f is
    the motor angle (``kind`` 0) or the drop angle (1) less ``target``, or the slack gap (2)."""
    for _ in range(MAX_ITER):
        f, df = _f_df(kind, t, target, w, dw, T, ideal, d, ends_up, c, als, phis, rel_t, rel_e, top, v_e)
        if f >= 0.0:
            hi = t
        if f < 0.0:
            lo = t
        step = f / (df if df > 0.0 else _INF)
        t_new = t - step
        converged = (f == 0.0) or (df > 0.0 and abs(step) <= tol)
        if not (converged or (t_new > lo and t_new < hi)):
            t_new = 0.5 * (lo + hi)
        t = t_new
        if converged or hi - lo <= tol:
            break
    return t


@_jit
def angle_time(kind, target, ts, tq, nodes, tol, w, dw, T, ideal, d, ends_up, c):
    """The time >= ts (s) at which the angle (``nodes`` at the query times ``tq``, increasing)
    reaches ``target`` (it does within the interval): the first node at or past it brackets the
    root, the linear interpolation from the node before starts Newton."""
    j = 0
    for k in range(nodes.size):  # a count, like np.count_nonzero
        if nodes[k] < target:
            j += 1
    t1, p1 = tq[j], nodes[j]
    t0 = 0.0 if j == 0 else tq[j - 1]
    p0 = 0.0 if j == 0 else nodes[j - 1]
    lo, hi = _max(t0, ts), t1
    t = t0 + (t1 - t0) * (target - p0) / (p1 - p0 if p1 > p0 else _INF)
    if not (t > lo and t < hi):
        t = 0.5 * (lo + hi)
    return newton(kind, lo, hi, t, tol, target, w, dw, T, ideal, d, ends_up, c, 0.0, 0.0, 0.0, 0.0,
                  0.0, 0.0)


@_jit
def tightening_time(ts, phis, als, rel_t, rel_e, top, v_e, tq, phiq, tol, w, dw, T, ideal, d,
                    ends_up, c):
    """The first time >= ts (s) at which the cable tightens, slack gap >= 0 (inf if none): the gap
    increases in SLACK, so the first node with gap >= 0 brackets the root; Newton starts from the
    secant of the gap over the bracket."""
    g_ts = slack_gap(ts, phis, als, phis, rel_t, rel_e, top, v_e)
    if g_ts >= 0.0:
        return ts
    j = -1
    g_prev = g_hi = 0.0
    for k in range(tq.size):
        g = slack_gap(tq[k], phiq[k], als, phis, rel_t, rel_e, top, v_e)
        if g >= 0.0 and tq[k] > ts:
            j, g_hi = k, g
            break
        g_prev = g
    if j < 0:
        return _INF
    first = j == 0
    t_before = tq[j - 1] if j > 0 else tq[tq.size - 1]
    t_lo = ts if first else _max(t_before, ts)
    g_lo = g_ts if (first or t_before <= ts) else g_prev
    t_hi = tq[j]
    t = t_lo + (t_hi - t_lo) * (-g_lo) / (g_hi - g_lo if g_hi > g_lo else _INF)
    if not (t > t_lo and t < t_hi):
        t = 0.5 * (t_lo + t_hi)
    te = newton(_TIGHT, t_lo, t_hi, t, tol, 0.0, w, dw, T, ideal, d, ends_up, c, als, phis, rel_t,
                rel_e, top, v_e)
    return _max(te, ts)


@_jit
def _bisect_left(tq, x):
    lo, hi = 0, tq.size
    while lo < hi:
        mid = (lo + hi) // 2
        if tq[mid] < x:
            lo = mid + 1
        else:
            hi = mid
    return lo


# -- the event walk of one vehicle ----------------------------------------------------------------
@_jit
def walk(tq, phiq, psiq, w, dw, T, ideal, d, ends_up, c, alpha, mode, rel_t, rel_e, pulses, idle,
         tight_e, pulse_e, c_tau, top, v_e, t_end, ratchet, drop, a_q, m_q, rt_q, re_q, k_q):
    """Walk one vehicle's mode events over the interval: fills the per-node crank angle, mode,
    release anchor (time, eps) and speed factor; returns (pulses, idle time s, tight_e, pulse_e,
    ok), ok False when the events overran their bound (three a revolution). ``tight_e`` (m) is the
    contraction where the cable last tightened (eps_c there: the start of the current or last
    contraction), ``pulse_e`` (m) that of the last completed pulse: the pulse ejects
    dV(C_s 2 l) - dV(pulse_e) (docs/MODEL.md section 4, stroke ratio).

    ``ratchet``: SLACK is a free revolution from alpha = 0 to 2 pi; the cable re-engages only at a
    revolution's start with the shell fully refilled, else the crank turns another one. ``drop``:
    the LOADED crank angle is the drop angle ``psiq`` instead of the motor angle ``phiq``.
    """
    nq = tq.size
    tol = 1e-15 * _max(t_end, 1.0)  # event times to ~100 ulps
    ts = phis = psis = 0.0
    psi_end = psiq[nq - 1]
    phi_end = phiq[nq - 1]
    als = alpha
    max_events = 8 + 3 * int(phi_end / (TWO_PI * _min(c_tau, 1.0)) + 2)
    for _ in range(max_events):
        kappa = speed_factor(mode, c_tau)
        phie = phis + (end_angle(mode) - als) / kappa  # the half-turn's end, a closed form in phi
        full = refilled(ts - rel_t, als, rel_e, v_e) if ratchet else False
        slack = mode == SLACK
        on_psi = drop and mode == LOADED
        if slack and ratchet and full:
            te = ts
        elif slack and not ratchet:
            te = tightening_time(ts, phis, als, rel_t, rel_e, top, v_e, tq, phiq, tol, w, dw, T,
                                 ideal, d, ends_up, c)
        else:  # the end of a half-turn (or of a ratchet's free revolution), on psi or phi
            target = psis + (PI - als) if on_psi else phie
            if (psi_end if on_psi else phi_end) >= target:
                te = angle_time(_DROP_ANGLE if on_psi else _ANGLE, target, ts, tq,
                                psiq if on_psi else phiq, tol, w, dw, T, ideal, d, ends_up, c)
            else:
                te = _INF
        for k in range(_bisect_left(tq, ts), _bisect_left(tq, te)):
            a_q[k] = als + (psiq[k] - psis) if on_psi else als + kappa * (phiq[k] - phis)
            m_q[k] = mode
            rt_q[k] = rel_t
            re_q[k] = rel_e
            k_q[k] = kappa
        idle = idle + (_max(_min(te, t_end) - ts, 0.0) if slack else 0.0)
        if not te < _INF:
            return pulses, idle, tight_e, pulse_e, True
        # the event: LOADED -> RELEASE sets the release anchor and counts a pulse
        phi_e = motor_angle(te, w, dw, T, ideal)[0]
        if drop:
            psis = drop_angle(te, w, dw, T, ideal, d, ends_up, c)[0]
        if mode == LOADED:
            rel_t, rel_e = te, top
            pulses += 1
            pulse_e = tight_e
        turned = ratchet and slack and not full  # a ratchet's free revolution ended
        if slack:
            als = 0.0 if turned else als + (phi_e - phis)
            if not turned:  # the cable tightens at the crank's contraction (0 for the ratchet)
                tight_e = crank_contraction(als, top)
        else:
            als = PI if mode == LOADED else 0.0
        if not turned:  # SLACK -> LOADED (the cable tightens) -> RELEASE (pi) -> SLACK (2 pi)
            mode = LOADED if mode == SLACK else (RELEASE if mode == LOADED else SLACK)
        phis = phi_e
        ts = te
    return pulses, idle, tight_e, pulse_e, False


# -- the volume tables (eq 5) ---------------------------------------------------------------------
@_jit
def cell(x, grid, inv_h):
    """np.interp's cell of x: the last j with grid[j] <= x (-1 below the grid, also for NaN, which
    the state never holds), from a first guess on the (nearly) uniform, increasing grid."""
    last = grid.size - 1
    if not (x >= grid[0]):
        return -1
    if x >= grid[last]:
        return last
    g = (x - grid[0]) * inv_h
    j = int(g) if g < last else last - 1
    while grid[j] > x:
        j -= 1
    while grid[j + 1] <= x:
        j += 1
    return j


@_jit
def lookup(j, x, grid, f, s):
    """np.interp(x, grid, f) in cell j by its own formula, s[j] = (f[j+1] - f[j]) / (x[j+1] - x[j])."""
    if j < 0:
        return f[0]
    if j == grid.size - 1 or grid[j] == x:
        return f[j]
    return s[j] * (x - grid[j]) + f[j]


# -- the interval --------------------------------------------------------------------------------
@_jit
def interval(tq, decay, omd, t_safe, t_motor, w_c, w0, alpha, mode, rel_e, tsr, pulses, idle, time,
             tight, pulse0, top, v_e, c_tau, tables, pc, t_end, flags, blk, taut, st, mode_end, pulses_end):
    """One control interval of N vehicles on the CPU.

    Inputs: the query nodes tq (nq,) (s; step midpoints, then the end) with the motor's decay
    e^(-t/T) and 1 - decay there (nq, N), the motor time constants (s; ``t_safe`` 1 where 0), the
    command w_c (rad/s), the state (motor speed rad/s, alpha rad, mode, eps_r m, time since release
    s, pulses, idle time s, time s, the contractions where the cable last tightened and where the
    last pulse started, m), C_s 2 l (m), V_e (m/s^2) and the loaded speed factor (N,), the
    prototype's ``tables`` (5, G) and constants ``pc`` (7,), t_end (s) and the reading ``flags``.
    Fills the per-step outputs ``blk`` (8 or 9, nq - 1, N) and ``taut`` (nq, N) (its last row: the
    end), the float end state ``st`` (STATE_ROWS, N), the mode and pulse count (N,); returns 1 when
    a walk overran its bound, else 0.

    Per vehicle: the motor's closed forms at the nodes, the one-segment test, else :func:`walk`;
    per node: :func:`shell`, the tables at :func:`cell` / :func:`lookup`, the jet's
    :func:`~softjet_env.physics.jet.thrust_of`. (Those two bodies stay here rather than in
    functions of their own: a call passing ~20 arrays takes and drops a reference count on each,
    which doubled the time at N = 1024.)
    """
    nq, n = tq.size, w_c.size
    ratchet, held, drop = (flags & RATCHET) != 0, (flags & HELD) != 0, (flags & DROP) != 0
    grid, f_dv, s_dv, f_sl, s_sl = tables[0], tables[1], tables[2], tables[3], tables[4]
    area, c_out, c_in, rho, v_max, inv_h, d = pc[0], pc[1], pc[2], pc[3], pc[4], pc[5], pc[6]
    motor_row = blk.shape[0] > MOTOR_SPEED
    last = nq - 1
    # Vehicles in chunks: each vehicle fills its rows of the chunk's node states, then the chunk's
    # nodes are evaluated step by step, so that the outputs (nq, N) are written along their rows.
    ch = CHUNK if n > CHUNK else n
    scratch = np.zeros((8, ch, nq))
    phiq, wq, psiq, a_q, rt_q, re_q, k_q = (scratch[0], scratch[1], scratch[2], scratch[3],
                                            scratch[4], scratch[5], scratch[6])
    m_q = np.empty((ch, nq), dtype=np.int64)
    status = 0
    for i0 in range(0, n, ch):
        i1 = min(i0 + ch, n)
        for i in range(i0, i1):  # vehicle i up to its node states (rows c) and its end state
            c = i - i0
            w = w_c[i]
            dw = w0[i] - w
            for k in range(nq):
                wq[c, k] = dw * decay[k, i] + w
                phiq[c, k] = tq[k] * w + (dw * t_motor[i]) * omd[k, i]
            T = t_safe[i]
            ideal = t_motor[i] <= 0.0
            phi_end = phiq[c, last]
            top_i, ve_i = top[i], v_e[i]
            ct = 1.0 if drop else c_tau[i]
            m0, a0, re0, ts0 = int(mode[i]), alpha[i], rel_e[i], tsr[i]
            rt0 = -ts0  # release time relative to the interval's start
            kappa = speed_factor(m0, ct)
            # Is there a mode event in the interval? Usually not: then one segment.
            if m0 == SLACK:
                if ratchet:  # refilled at the start, or the free revolution ends
                    event = refilled(ts0, a0, re0, ve_i) or phi_end - (TWO_PI - a0) >= 0.0
                else:
                    event = slack_gap(t_end, phi_end, a0, 0.0, rt0, re0, top_i, ve_i) >= 0.0
            else:
                event = phi_end * kappa >= end_angle(m0) - a0
            ends_up, sw = False, 0.0
            if drop:
                ends_up, sw = drop_switch(w, dw, T, ideal, d)
                phi_sw = motor_angle(sw, w, dw, T, ideal)[0] - d * sw
                for k in range(nq):
                    # drop_angle at the nodes from their motor angle; before the switch phi(t) is
                    # the node's own value, so that a stalled crank's angle cancels to 0 exactly
                    phi_c = phiq[c, k] - d * tq[k] if tq[k] <= sw else phi_sw
                    psiq[c, k] = (phiq[c, k] - d * tq[k]) - phi_c if ends_up else phi_c
                if m0 == LOADED:
                    event = psiq[c, last] >= PI - a0
            p_end, idle_end, tight_end, pulse_end = pulses[i], idle[i], tight[i], pulse0[i]
            if not event:
                on_psi = drop and m0 == LOADED
                for k in range(nq):
                    a_q[c, k] = a0 + psiq[c, k] if on_psi else kappa * phiq[c, k] + a0
                    m_q[c, k] = m0
                    rt_q[c, k] = rt0
                    re_q[c, k] = re0
                    k_q[c, k] = kappa
                idle_end = idle_end + (t_end if m0 == SLACK else 0.0)
            else:
                p_end, idle_end, tight_end, pulse_end, ok = walk(
                    tq, phiq[c], psiq[c], w, dw, T, ideal, d, ends_up, sw, a0, m0, rt0, re0, p_end, idle_end,
                    tight_end, pulse_end, ct, top_i, ve_i, t_end, ratchet, drop, a_q[c], m_q[c], rt_q[c],
                    re_q[c], k_q[c])
                if not ok:
                    status = 1
            st[S_REL_E, i] = re_q[c, last]
            st[S_TSR, i] = t_end - rt_q[c, last]
            st[S_IDLE, i] = idle_end
            st[S_TIME, i] = time[i] + t_end
            st[S_MOTOR, i] = wq[c, last]
            st[S_COMMAND, i] = w
            st[S_TIGHT, i] = tight_end
            st[S_PULSE, i] = pulse_end
            mode_end[i] = m_q[c, last]
            pulses_end[i] = p_end
        for k in range(nq):  # every node (eqs 6-8, 5, 10-13)
            for i in range(i0, i1):
                c = i - i0
                a = a_q[c, k]
                eps, rate, tt, speed = shell(m_q[c, k], a, tq[k] - rt_q[c, k], re_q[c, k], k_q[c, k],
                                             wq[c, k], top[i], v_e[i], held, drop, d)
                j = cell(eps, grid, inv_h)
                dv = lookup(j, eps, grid, f_dv, s_dv)
                flow = lookup(j, eps, grid, f_sl, s_sl) * rate
                # numba's float modulo is Python's and numpy's; a no-op inside [0, 2 pi)
                am = a if (a > 0.0 and a < TWO_PI) else a % TWO_PI
                taut[k, i] = tt
                if k < last:
                    blk[EPS, k, i] = eps
                    blk[EPS_RATE, k, i] = rate
                    blk[ALPHA, k, i] = am
                    blk[CRANK_SPEED, k, i] = speed
                    blk[FLOW, k, i] = flow
                    blk[THRUST, k, i] = thrust_of(flow, area, c_out, c_in, rho)
                    blk[WATER, k, i] = v_max - dv
                    blk[DV, k, i] = dv
                    if motor_row:
                        blk[MOTOR_SPEED, k, i] = wq[c, k]
                else:  # the interval's end: the state
                    st[S_ALPHA, i] = am
                    st[S_EPS, i] = eps
                    st[S_RATE, i] = rate
                    st[S_DV, i] = dv
                    st[S_CRANK, i] = speed
    return status


@_jit
def readings(mode, alpha, tsr, rel_e, kappa, w, top, v_e, held, drop, d, eps, rate, taut, speed):
    """:func:`shell` for N vehicles at their state (a reset, a restored state): fills eps (m),
    d eps/dt (m/s), taut and the crank speed (rad/s), arrays (N,)."""
    for i in range(mode.size):
        eps[i], rate[i], taut[i], speed[i] = shell(int(mode[i]), alpha[i], tsr[i], rel_e[i], kappa[i],
                                                   w[i], top[i], v_e[i], held, drop, d)


__all__ = ["DROP", "drop_speed", "drop_speeds", "HELD", "LOADED", "RATCHET", "RELEASE", "SLACK", "interval", "readings"]
