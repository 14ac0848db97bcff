"""The compiled fast path of :meth:`Actuator.advance <softjet_env.physics.actuator.Actuator.advance>`
(numba; docs/SCALING.md, "Speed").

One kernel, :func:`interval`, computes a whole control interval for N vehicles: the motor's
closed forms at the query nodes, the mode events of each vehicle (a loop over vehicles, each
walking its events on floats like the N = 1 path of physics/actuator.py: ``_walk``,
``_motor_angle_time``, ``_tightening_time`` and ``_newton`` with ``_Py``), the evaluation of
every node (``_evaluate``, eqs 6-8), the volume lookup (``np.interp``'s formula on the prototype's
``volume_lookup`` grid, eq 5), the jet thrust (physics/jet.py ``jet_thrust``, eqs 10-13) and the
end state. It is a transcription of the numpy code, operation for operation, which stays the
reference: tests/test_actuator_kernel.py checks the two equal on every output. Where the numpy
code calls numpy's own ``exp``/``log`` (the N-vehicle walk, the drop reading's switch time) the
kernel calls the C library's, which can differ in the last bit; everything else is the same
arithmetic in the same order.

Covered: the readings ``reengagement`` "profile" and "ratchet", ``refill`` "held" and "free",
``loaded_speed`` "ratio" and "drop" (:func:`covers`). ``loaded_speed="motor"`` stays on the numpy
path. Nothing here is defined without numba (``softjet_env.compiled``).
"""

from __future__ import annotations

import math

import numpy as np

from .. import compiled
from ..errors import ParameterError
from .actuator import _MAX_ITER, _PI, _TWO_PI, LOADED, RELEASE, SLACK, IntervalResult
from .constants import RHO_WATER

# flags of the kernel (one int: fewer arguments, less dispatch cost)
RATCHET, HELD, DROP, ONE, SLOPES_OK = 1, 2, 4, 8, 16
_TABLES_OK = 32  # finite tables on an increasing grid: np.interp's NaN fallbacks cannot arise
_CHUNK = 16  # vehicles evaluated together (two cache lines of each output row)
_INF = math.inf


def covers(actuator) -> bool:
    """True when the kernel computes this actuator's readings (all but ``loaded_speed="motor"``)
    on its prototype's volume tables."""
    return not actuator._motor and bool(_constants(actuator)[2] & _TABLES_OK)


_CONSTANTS: dict = {}


def _constants(actuator):
    """The prototype's tables (grid, dV, its slopes, d dV/deps, its slopes) as one (5, G) array,
    the scalars of the kernel and its flags, cached per prototype, speed drop and readings."""
    a = actuator
    p, d = a.prototype, a.speed_drop
    key = (id(p), d, a._ratchet, a._held, a._drop, a.n == 1)
    c = _CONSTANTS.get(key)
    if c is not None and c[0] is p:
        return c[1:]
    grid, values, slopes = (np.asarray(a, dtype=float) for a in p.volume_lookup)
    dx = grid[1:] - grid[:-1]
    tables = np.zeros((5, grid.size))
    tables[0], tables[1], tables[3] = grid, values, slopes
    # np.interp's own slopes (it precomputes them the same way when there are fewer nodes than
    # samples, and computes the same quotient per sample otherwise)
    tables[2, :-1] = (values[1:] - values[:-1]) / dx
    tables[4, :-1] = (slopes[1:] - slopes[:-1]) / dx
    span = grid[-1] - grid[0]
    inv_h = (grid.size - 1) / span if span > 0.0 else 0.0  # only the search's first guess
    pc = np.array([p.nozzle_area, p.c_f_out, p.c_f_in, RHO_WATER, p.v_max, inv_h, d])
    for arr in (tables, pc):
        arr.flags.writeable = False
    flags = ((SLOPES_OK if np.all(slopes >= 0.0) else 0)
             | (_TABLES_OK if np.all(np.isfinite(tables)) and np.all(dx > 0.0) else 0)
             | (RATCHET if a._ratchet else 0) | (HELD if a._held else 0) | (DROP if a._drop else 0)
             | (ONE if a.n == 1 else 0))
    if len(_CONSTANTS) >= 16:
        _CONSTANTS.clear()
    _CONSTANTS[key] = (p, tables, pc, flags)
    return tables, pc, flags


def advance(actuator, w_c, dt: float, n_steps: int, grid) -> IntervalResult | None:
    """:meth:`Actuator.advance` on the kernel: the same result and the same committed state; None
    (nothing done) where the kernel does not cover the actuator (:func:`covers`).

    ``w_c`` is the validated command (N,) (rad/s), ``grid`` the actuator's ``_time_grid``.
    """
    a = actuator
    if a._motor:
        return None
    tables, pc, flags = _constants(a)
    if not flags & _TABLES_OK:
        return None
    tq, _, decay, omd, _, t_safe, _ = grid
    # the outputs, allocated here: arrays a kernel returns cost more to hand back than these
    n = a.n
    blk, taut, st = np.empty((8, n_steps, n)), np.empty((n_steps, n), dtype=bool), np.empty((10, n))
    mode, pulses = np.empty(n, dtype=np.int8), np.empty(n, dtype=np.int64)
    status = interval(tq, decay, omd, t_safe, a.motor_time_constant, w_c, a.motor_speed, a.alpha,
                      a.mode, a.release_eps, a.time_since_release, a.pulses, a.idle_time, a.time,
                      a._top, a.v_e, a.c_tau, tables, pc, n_steps * dt, flags, blk, taut, st, mode,
                      pulses)
    if status:  # pragma: no cover - the bound counts every event a revolution can have
        raise ParameterError("n_steps", "more crank events in one interval than its revolutions allow")
    eps, eps_rate, alpha, crank_speed, flow, thrust, water, dv = blk
    res = IntervalResult(dt, eps, eps_rate, alpha, crank_speed, taut, flow, thrust, water, dv, st[9])
    # the end state, fresh arrays (callers may keep the old ones)
    (a.alpha, a.release_eps, a.time_since_release, a.idle_time, a.time, a.motor_speed, a.eps,
     a.eps_rate, a.last_command, _) = st
    a.mode, a.pulses = mode, pulses
    return res


if compiled.available():
    _njit = compiled.njit(nogil=True)  # threads of one process (the Fig 21 sweep) run it in parallel

    @_njit
    def _max(a, b):  # Python's max(a, b) and np.maximum, for numbers that are not NaN
        return b if b > a else a

    @_njit
    def _min(a, b):
        return b if b < a else a

    @_njit
    def _motor(t, w, dw, T, ideal):
        """(phi, omega_m) of physics/actuator.py's ``_Motor.phi_omega`` (T = 1 where ideal)."""
        d = 0.0 if ideal else math.exp(-t / T)
        return w * t + (0.0 if ideal else dw * T) * (1.0 - d), w + dw * d

    @_njit
    def _drop_switch(w, dw, T, ideal, d):
        """``_DropMotor._switch``: (ends_up, c), the time c where omega_m crosses the drop d."""
        u_inf = w - d
        u0 = u_inf if ideal else w + dw - d
        ends_up = u_inf >= 0.0
        change = (u0 < 0.0) == ends_up
        ratio = -u_inf / (dw if dw != 0.0 else 1.0) if change else 1.0
        c = -T * math.log(_max(ratio, 1e-300)) if change else 0.0
        return ends_up, c

    @_njit
    def _drop(t, w, dw, T, ideal, d, ends_up, c):
        """(Psi, d Psi/dt) of ``_DropMotor.phi_omega``."""
        phi, om = _motor(t, w, dw, T, ideal)
        tc = _min(t, c)
        phi_c = _motor(tc, w, dw, T, ideal)[0] - d * tc
        psi = (phi - d * t) - phi_c if ends_up else phi_c
        return psi, _max(om - d, 0.0)

    # the three functions whose roots the walk finds (Newton's ``f_df``)
    _ANGLE, _DROP_ANGLE, _TIGHT = 0, 1, 2

    @_njit
    def _f_df(kind, t, target, w, dw, T, ideal, d, ends_up, c, als, phis, rel_t, rel_e, top, v_e):
        if kind == _ANGLE:
            phi, om = _motor(t, w, dw, T, ideal)
            return phi - target, om
        if kind == _DROP_ANGLE:
            psi, om = _drop(t, w, dw, T, ideal, d, ends_up, c)
            return psi - target, om
        phi, om = _motor(t, w, dw, T, ideal)
        a = _min(als + (phi - phis), _PI)
        tau = t - rel_t
        g = top * math.sin(0.5 * a) - _max(rel_e - v_e * tau * tau, 0.0)
        inflating = rel_e - v_e * tau * tau > 0.0
        return g, 0.5 * top * math.cos(0.5 * a) * om + (2.0 * v_e * tau if inflating else 0.0)

    @_njit
    def _newton(kind, lo, hi, t, tol, target, w, dw, T, ideal, d, ends_up, c, als, phis, rel_t,
                rel_e, top, v_e):
        """``_newton``: root of f in [lo, hi] by bracketed Newton from t."""
        for _ in range(_MAX_ITER):
            f, df = _f_df(kind, t, target, w, dw, T, ideal, d, ends_up, c, als, phis, rel_t, rel_e,
                          top, v_e)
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

    @_njit
    def _angle_time(kind, target, ts, tq, nodes, tol, w, dw, T, ideal, d, ends_up, c):
        """``_motor_angle_time``: the time >= ts where the angle (nodes at tq) reaches target."""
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
        return _newton(kind, lo, hi, t, tol, target, w, dw, T, ideal, d, ends_up, c, 0.0, 0.0, 0.0,
                       0.0, 0.0, 0.0)

    @_njit
    def _tightening_time(ts, phis, als, rel_t, rel_e, top, v_e, tq, phiq, tol, w, dw, T, ideal, d,
                         ends_up, c):
        """``_tightening_time``: the first time >= ts where eps_c >= eps_free (inf if none)."""
        tau = ts - rel_t
        g_ts = top * math.sin(0.5 * _min(als + (phis - phis), _PI)) - _max(rel_e - v_e * tau * tau, 0.0)
        if g_ts >= 0.0:
            return ts
        j = -1
        g_prev = g_hi = 0.0
        for k in range(tq.size):
            tau = tq[k] - rel_t
            g = top * math.sin(0.5 * _min(als + (phiq[k] - phis), _PI)) - _max(rel_e - v_e * tau * tau, 0.0)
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
        te = _newton(np.int64(_TIGHT), t_lo, t_hi, t, tol, 0.0, w, dw, T, ideal, d, ends_up, c, als,
                     phis, rel_t, rel_e, top, v_e)
        return _max(te, ts)

    @_njit
    def _bisect_left(tq, x):
        lo, hi = 0, tq.size
        while lo < hi:
            mid = (lo + hi) // 2
            if tq[mid] < x:
                lo = mid + 1
            else:
                hi = mid
        return lo

    @_njit
    def _walk(tq, phiq, psiq, w, dw, T, ideal, d, ends_up, c, alpha, mode, rel_t, rel_e, pulses,
              idle, c_tau, top, v_e, t_end, ratchet, drop, a_q, m_q, rt_q, re_q, k_q):
        """``_walk`` for one vehicle: fills the per-node crank angle, mode, release anchor and speed
        factor; returns (pulses, idle, ok)."""
        nq = tq.size
        tol = 1e-15 * _max(t_end, 1.0)
        ts = phis = psis = 0.0
        psi_end = psiq[nq - 1]
        phi_end = phiq[nq - 1]
        als = alpha
        max_events = 8 + 3 * int(phi_end / (_TWO_PI * _min(c_tau, 1.0)) + 2)
        for _ in range(max_events):
            kappa = c_tau if mode == LOADED else 1.0
            phie = phis + ((_PI if mode == LOADED else _TWO_PI) - als) / kappa
            refilled = False
            if ratchet:
                tau = ts - rel_t
                refilled = _max(rel_e - v_e * tau * tau, 0.0) <= 0.0 and als == 0.0
            slack = mode == SLACK
            on_psi = drop and mode == LOADED
            if slack and ratchet and refilled:
                te = ts
            elif slack and not ratchet:
                te = _tightening_time(ts, phis, als, rel_t, rel_e, top, v_e, tq, phiq, tol, w, dw, T,
                                      ideal, d, ends_up, c)
            else:  # the end of a half-turn (or of a ratchet's free revolution), on psi or phi
                target = psis + (_PI - als) if on_psi else phie
                if (psi_end if on_psi else phi_end) >= target:
                    # (one call site, the kind a run-time int: one compiled Newton, not three)
                    te = _angle_time(_DROP_ANGLE if on_psi else _ANGLE, target, ts, tq,
                                     psiq if on_psi else phiq, tol, w, dw, T, ideal, d, ends_up, c)
                else:
                    te = _INF
            for k in range(_bisect_left(tq, ts), _bisect_left(tq, te)):
                a_q[k] = als + (psiq[k] - psis) if on_psi else als + kappa * (phiq[k] - phis)
                m_q[k] = mode
                rt_q[k] = rel_t
                re_q[k] = rel_e
                k_q[k] = kappa
            ev = te < _INF
            idle = idle + (_max(_min(te, t_end) - ts, 0.0) if slack else 0.0)
            if not ev:
                return pulses, idle, True
            # the event: LOADED -> RELEASE sets the release anchor and counts a pulse
            phi_e = _motor(te, w, dw, T, ideal)[0]
            if drop:
                psis = _drop(te, w, dw, T, ideal, d, ends_up, c)[0]
            if mode == LOADED:
                rel_t, rel_e = te, top
                pulses += 1
            turned = ratchet and slack and not refilled  # a ratchet's free revolution ended
            if slack:
                als = 0.0 if turned else als + (phi_e - phis)
            else:
                als = _PI if mode == LOADED else 0.0
            if not turned:
                mode = LOADED if mode == SLACK else (RELEASE if mode == LOADED else SLACK)
            phis = phi_e
            ts = te
        return pulses, idle, False

    @_njit
    def _cell(x, grid, inv_h):
        """np.interp's cell of x: the last j with grid[j] <= x (-1 below the grid, also for NaN,
        which the state never holds; np.interp would give NaN), from a first guess on the
        (nearly) uniform grid."""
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

    @_njit
    def _lookup(j, x, grid, f, s):
        """np.interp(x, grid, f) in cell j by its own formula, s[j] = (f[j+1] - f[j]) / (x[j+1] - x[j])."""
        if j < 0:
            return f[0]
        if j == grid.size - 1 or grid[j] == x:
            return f[j]
        return s[j] * (x - grid[j]) + f[j]

    @_njit
    def interval(tq, decay, omd, t_safe, t_motor, w_c, w0, alpha, mode, rel_e, tsr, pulses, idle,
                 time, top, v_e, c_tau, tables, pc, t_end, flags, blk, taut, st, mode_end, pulses_end):
        """One control interval of N vehicles (physics/actuator.py ``Actuator.advance``).

        Inputs as the actuator holds them: the query nodes tq (nq,) (step midpoints, then the end)
        with the motor's decay and 1 - decay there (nq, N), the time constants (safe and as set),
        the command, the state and the coefficients (N,), the prototype's tables and constants
        (:func:`_constants`), t_end (s) and the flags. Fills the per-step outputs (8, nq - 1, N)
        (eps, eps_rate, alpha, crank speed, flow, thrust, water volume, dV), taut (nq - 1, N), the
        float end state (10, N) (alpha, eps_r, time since release, idle time, time, motor speed,
        eps, eps_rate, command, dV), the mode and the pulse count (N,); returns 1 when a walk
        overran its bound, else 0.
        """
        nq, n = tq.size, w_c.size
        ratchet, held, drop = (flags & RATCHET) != 0, (flags & HELD) != 0, (flags & DROP) != 0
        one, slopes_ok = (flags & ONE) != 0, (flags & SLOPES_OK) != 0
        grid, f_dv, s_dv, f_sl, s_sl = tables[0], tables[1], tables[2], tables[3], tables[4]
        area, c_out, c_in, rho, v_max, inv_h, d = pc[0], pc[1], pc[2], pc[3], pc[4], pc[5], pc[6]
        rho_out, rho_in = rho * c_out, rho * c_in
        # Vehicles in chunks: each vehicle's walk fills its rows of the chunk's node states, then
        # the chunk's nodes are evaluated step by step, so that the outputs (nq, N) are written
        # along their rows (a vehicle at a time would stride through all of them).
        ch = _CHUNK if n > _CHUNK else n
        scratch = np.zeros((8, ch, nq))
        phiq, wq, psiq, a_q, rt_q, re_q, k_q = (scratch[0], scratch[1], scratch[2], scratch[3],
                                                scratch[4], scratch[5], scratch[6])
        m_q = np.empty((ch, nq), dtype=np.int64)
        signs = np.zeros(ch, dtype=np.int64)
        status = 0
        for i0 in range(0, n, ch):
            i1 = min(i0 + ch, n)
            for k in range(nq):  # the motor's closed forms at the nodes
                for i in range(i0, i1):
                    w = w_c[i]
                    dw = w0[i] - w
                    wq[i - i0, k] = dw * decay[k, i] + w
                    phiq[i - i0, k] = tq[k] * w + (dw * t_motor[i]) * omd[k, i]
            for i in range(i0, i1):
                c = i - i0
                w = w_c[i]
                dw = w0[i] - w
                T = t_safe[i]
                ideal = t_motor[i] <= 0.0
                phi_end = phiq[c, nq - 1]
                top_i, ve_i = top[i], v_e[i]
                ct = 1.0 if drop else c_tau[i]
                m0, a0, re0, ts0 = int(mode[i]), alpha[i], rel_e[i], tsr[i]
                rt0 = -ts0
                kappa = ct if m0 == LOADED else 1.0
                # Is there a mode event in the interval? Usually not: then one segment.
                if m0 == SLACK:
                    if ratchet:
                        refilled = _max(re0 - ve_i * ts0 * ts0, 0.0) <= 0.0 and a0 == 0.0
                        event = refilled or phi_end - (_TWO_PI - a0) >= 0.0
                    else:
                        tau = t_end - rt0
                        event = (top_i * math.sin(0.5 * _min(a0 + phi_end, _PI))
                                 - _max(re0 - ve_i * tau * tau, 0.0)) >= 0.0
                else:
                    event = phi_end * kappa >= (_PI if m0 == LOADED else _TWO_PI) - a0
                ends_up, sw = False, 0.0
                if drop:
                    ends_up, sw = _drop_switch(w, dw, T, ideal, d)
                    phi_sw = _motor(sw, w, dw, T, ideal)[0] - d * sw
                    for k in range(nq):
                        # phi(min(t, c)) - d min(t, c); before the switch phi(t) is the node's own
                        # value (numpy's exp of the same time), so that a stalled crank's angle
                        # cancels to 0 exactly, as on the numpy path
                        phi_c = phiq[c, k] - d * tq[k] if tq[k] <= sw else phi_sw
                        psiq[c, k] = (phiq[c, k] - d * tq[k]) - phi_c if ends_up else phi_c
                    if m0 == LOADED:
                        event = psiq[c, nq - 1] >= _PI - a0
                p_end, idle_end = pulses[i], idle[i]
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
                    p_end, idle_end, ok = _walk(tq, phiq[c], psiq[c], w, dw, T, ideal, d, ends_up, sw,
                                                a0, m0, rt0, re0, p_end, idle_end, ct, top_i, ve_i,
                                                t_end, ratchet, drop, a_q[c], m_q[c], rt_q[c], re_q[c],
                                                k_q[c])
                    if not ok:
                        status = 1
                # The flow's sign is known in one mode (the N = 1 path's shortcut, the same numbers).
                signs[c] = 0
                if one and not event and slopes_ok and w0[i] >= 0.0 and rt0 <= 0.0:
                    signs[c] = 1 if m0 == LOADED else -1
                last = nq - 1
                st[1, i] = re_q[c, last]
                st[2, i] = t_end - rt_q[c, last]
                st[3, i] = idle_end
                st[4, i] = time[i] + t_end
                st[5, i] = wq[c, last]
                st[8, i] = w
                mode_end[i] = m_q[c, last]
                pulses_end[i] = p_end
            for k in range(nq):  # every node (eqs 6-8, 5, 10-13); only the terms the mode uses
                for i in range(i0, i1):
                    c = i - i0
                    a, m, kap = a_q[c, k], m_q[c, k], k_q[c, k]
                    wk = wq[c, k]
                    top_i = top[i]
                    if m == LOADED:
                        if drop:
                            wk = _max(wk - d, 0.0)
                        tt = True
                        eps = top_i * math.sin(0.5 * a)
                        rate = math.cos(0.5 * a) * (0.5 * top_i) * kap * wk
                    else:
                        ve_i = v_e[i]
                        tau = tq[k] - rt_q[c, k]
                        eps = _max(re_q[c, k] - ve_i * tau * tau, 0.0)
                        rate = (-2.0 * ve_i) * tau * (1.0 if eps > 0.0 else 0.0)
                        tt = False
                        if held and m == RELEASE:
                            eps_c = top_i * math.sin(0.5 * a)
                            if eps_c >= eps:
                                tt = True
                                eps = eps_c
                                rate = math.cos(0.5 * a) * (0.5 * top_i) * kap * wk
                    j = _cell(eps, grid, inv_h)
                    dv = _lookup(j, eps, grid, f_dv, s_dv)
                    flow = _lookup(j, eps, grid, f_sl, s_sl) * rate
                    sign = signs[c]
                    if sign == 0:
                        thrust = (rho_out if flow > 0.0 else rho_in) * flow * abs(flow) / area
                    elif sign > 0:
                        thrust = rho_out * flow * flow / area
                    else:
                        thrust = rho_in * flow * flow / -area
                    # numba's float modulo is Python's and numpy's; a no-op inside [0, 2 pi)
                    am = a if (a > 0.0 and a < _TWO_PI) else a % _TWO_PI
                    if k < nq - 1:
                        blk[0, k, i] = eps
                        blk[1, k, i] = rate
                        blk[2, k, i] = am
                        blk[3, k, i] = kap * wk
                        blk[4, k, i] = flow
                        blk[5, k, i] = thrust
                        blk[6, k, i] = v_max - dv
                        blk[7, k, i] = dv
                        taut[k, i] = tt
                    else:  # the interval's end: the state
                        st[0, i] = am
                        st[6, i] = eps
                        st[7, i] = rate
                        st[9, i] = dv
        return status


__all__ = ["advance", "covers"]
