"""The crank-cable-shell actuator of N vehicles (paper eqs 6-8): its state, its options and its
checks; the model itself is physics/actuator_kernel.py, its one implementation.

:class:`Actuator` owns the state of N vehicles (crank angle and mode, motor speed, release anchor,
pulses, idle time, the shell's contraction and rate, cable and crank speed) as plain arrays, checks
commands and coefficients, and hands the arrays to the kernel, which computes a whole control
interval of physics steps in one call (:meth:`Actuator.advance`; N = 1 and N = 1000 alike) and
writes the new state and the per-step outputs (:class:`IntervalResult`) into arrays this module
allocates.

The paper's alternative readings (docs/MODEL.md, section 3a) are options of this one model:
``reengagement="ratchet"``, ``refill="free"``, ``loaded_speed="drop"`` (the LOADED crank turns at
max(omega_m - d_omega, 0)) and ``loaded_speed="motor"`` (the LOADED crank turns at the DC motor's
half-turn speed, a speed factor per vehicle and interval from physics/motor.py's HalfTurnSpeeds at
the interval's mean free speed; docs/ENERGY.md section 4).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .. import compiled
from ..errors import ParameterError
from ..limits import MAX_CRANK_SPEED, check_crank_speed
from . import actuator_kernel as kernel
from .actuator_kernel import LOADED, RELEASE, SLACK
from .constants import RHO_WATER
from .motor import HalfTurnSpeeds, LoadedSpeedLaw, calibrated_speed_drop, prototype_motor
from .readings import READINGS, check_reading

_SCALARS = (float, int, np.floating, np.integer)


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

    def __init__(self, prototype, n: int = 1, *, motor_time_constant=0.05, c_s=None, v_e=None,
                 c_tau=None, reengagement=None, refill=None, loaded_speed=None, speed_drop=None):
        if int(n) < 1:
            raise ParameterError("n", f"number of vehicles must be >= 1, got {n!r}")
        compiled.announce_first_compile()  # the kernels compile at their first call, below
        model = getattr(prototype, "model", None) or {}
        self.reengagement = check_reading("reengagement", model.get("reengagement", "profile")
                                          if reengagement is None else reengagement)
        self.refill = check_reading("refill", model.get("refill", "held") if refill is None else refill)
        self._ratchet = self.reengagement == "ratchet"
        self._held = self.refill == "held"
        self.loaded_speed = check_reading("loaded_speed", model.get("loaded_speed", "ratio")
                                          if loaded_speed is None else loaded_speed)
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
            self.loaded_speed_law = LoadedSpeedLaw("motor", motor=prototype_motor(prototype))
        # the readings as the kernel's flags, fixed for the actuator's life
        self._flags = ((kernel.RATCHET if self._ratchet else 0) | (kernel.HELD if self._held else 0)
                       | (kernel.DROP if self._drop else 0))
        self.prototype = prototype
        self.n = int(n)
        self._pconst = None  # the prototype's tables and constants for the kernel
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
            if self._half_turn is None:
                self._half_turn = HalfTurnSpeeds(self.loaded_speed_law, p, self.c_s, self.v_e)
            else:
                self._half_turn.set(self.c_s, self.v_e)
        if hasattr(self, "alpha"):  # the cable and crank speed now follow the new coefficients
            self._refresh(sel, rates=False)

    @property
    def eps_max(self) -> np.ndarray:
        """Contraction at full crank pull per vehicle, C_s 2 l (m)."""
        return self._top

    # -- state --------------------------------------------------------------------------------
    _STATE = ("alpha", "motor_speed", "mode", "release_eps", "time_since_release", "pulses",
              "idle_time", "time", "eps", "eps_rate", "last_command", "loaded_ratio", "taut",
              "crank_speed", "tight_eps", "pulse_eps")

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
                dtype = {"mode": np.int8, "pulses": np.int64, "taut": bool}.get(k, float)
                setattr(self, k, np.zeros(self.n, dtype=dtype))
        a = np.mod(np.asarray(alpha, dtype=float), kernel.PI)
        self.alpha[sel] = a
        self.motor_speed[sel] = motor_speed
        self.release_eps[sel] = 0.0
        self.time_since_release[sel] = 1e9
        for k in ("pulses", "idle_time", "time"):
            getattr(self, k)[sel] = 0
        self.mode[sel] = np.where(self.alpha[sel] > 0.0, LOADED, SLACK)
        self.last_command[sel] = motor_speed
        # the LOADED speed factor of the last interval: C_tau, 1 (drop) or the motor's
        self.loaded_ratio[sel] = (self._half_turn.ratio(self.motor_speed)[sel] if self._motor
                                  else 1.0 if self._drop else self.c_tau[sel])
        self._refresh(sel, rates=True)
        # the shell starts its first contraction where the taut cable holds it, eps_c(alpha)
        self.tight_eps[sel] = self.eps[sel]
        self.pulse_eps[sel] = 0.0

    @property
    def pulse_volume(self) -> np.ndarray:
        """Water ejected by each vehicle's last completed pulse (m^3): dV(C_s 2 l) - dV(eps_t),
        eps_t the contraction where the cable tightened for it (eq 5; the whole stroke when the
        shell had refilled); 0 before the first pulse."""
        dv = self.prototype.ejected_volume
        return np.where(self.pulses > 0, dv(self._top) - dv(self.pulse_eps), 0.0)

    def _loaded_factor(self) -> np.ndarray:
        """The LOADED speed factor per vehicle now: C_tau (eq 8a), 1 (drop: the kernel applies the
        drop) or the motor's ratio of the last interval."""
        return self.loaded_ratio if (self._motor or self._drop) else self.c_tau

    def _refresh(self, sel, *, rates: bool) -> None:
        """Cable, crank speed and (``rates``: also eps and d eps/dt) of the vehicles ``sel`` from
        their state, by the kernel's rule (:func:`~.actuator_kernel.shell`)."""
        n = self.n
        eps, rate, taut, speed = np.empty(n), np.empty(n), np.empty(n, dtype=bool), np.empty(n)
        kernel.readings(self.mode, self.alpha, self.time_since_release, self.release_eps,
                        np.ascontiguousarray(self._loaded_factor(), dtype=float), self.motor_speed,
                        self._top, self.v_e, self._held, self._drop, self.speed_drop, eps, rate, taut,
                        speed)
        self.taut[sel] = taut[sel]
        self.crank_speed[sel] = speed[sel]
        if rates:
            self.eps[sel] = eps[sel]
            self.eps_rate[sel] = rate[sel]

    def crank_state_one(self) -> tuple[float, bool]:
        """Vehicle 0's (crank speed rad/s, cable taut) as Python values (the environments' hot
        path)."""
        return self.crank_speed.item(0), self.taut.item(0)

    def get_state(self) -> dict[str, np.ndarray]:
        return {k: getattr(self, k).copy() for k in self._STATE}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        for k, v in state.items():
            getattr(self, k)[...] = v

    # -- the interval -------------------------------------------------------------------------
    def _command(self, omega_command) -> np.ndarray:
        """The validated command as a fresh (N,) array (rad/s)."""
        if isinstance(omega_command, _SCALARS) and 0.0 <= omega_command <= MAX_CRANK_SPEED:
            return np.array((float(omega_command),)) if self.n == 1 else np.full(self.n, float(omega_command))
        w_c = np.asarray(omega_command, dtype=float)
        w_c = np.array(w_c if w_c.shape == (self.n,) else np.broadcast_to(w_c, (self.n,)))
        bad = ~((w_c >= 0.0) & (w_c <= MAX_CRANK_SPEED))
        if bad.any():
            i = int(np.nonzero(bad)[0][0])
            try:
                check_crank_speed("omega_command", float(w_c[i]), None)
            except ParameterError as exc:
                raise ParameterError("omega_command", f"{str(exc).split(': ', 1)[1]}, vehicle {i}") from None
        return w_c

    def _constants(self):
        """The prototype's tables (grid, dV, its slopes, d dV/deps, its slopes) as one (5, G) array
        and the kernel's constants (nozzle area, C_f1, C_f2, rho, V_max, 1/h, d), read-only,
        recomputed only when the prototype changes."""
        p = self.prototype
        c = self._pconst
        if c is not None and c[0] is p:
            return c[1], c[2]
        grid, values, slopes = (np.asarray(a, dtype=float) for a in p.volume_lookup)
        dx = grid[1:] - grid[:-1]
        if not (grid.ndim == 1 and grid.size >= 2 and np.all(dx > 0.0)
                and np.all(np.isfinite(values)) and np.all(np.isfinite(slopes))):
            raise ParameterError("prototype", "its volume_lookup tables must be finite on an increasing "
                                 "eps grid of at least 2 nodes")
        tables = np.zeros((5, grid.size))
        tables[0], tables[1], tables[3] = grid, values, slopes
        # np.interp's own slopes (it precomputes them the same way when there are fewer nodes than
        # samples, and computes the same quotient per sample otherwise)
        tables[2, :-1] = (values[1:] - values[:-1]) / dx
        tables[4, :-1] = (slopes[1:] - slopes[:-1]) / dx
        inv_h = (grid.size - 1) / (grid[-1] - grid[0])  # only the cell search's first guess
        pc = np.array([p.nozzle_area, p.c_f_out, p.c_f_in, RHO_WATER, p.v_max, inv_h, self.speed_drop])
        for arr in (tables, pc):
            arr.flags.writeable = False
        self._pconst = (p, tables, pc)
        return tables, pc

    def _time_grid(self, dt, n_steps):
        """Query times (step midpoints, then the interval end) and the motor's decay there.

        Cached per (dt, n_steps, time constants): they repeat from one control interval to the next.
        Returns (tq (nq,), e^(-t/T) (nq, N), 1 - e^(-t/T), T with 1 where T = 0), read-only.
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
        t_safe = np.where(ideal, 1.0, T)
        decay = np.where(ideal[None, :], 0.0, np.exp(-tq[:, None] / t_safe[None, :]))
        g = (tq, decay, 1.0 - decay, t_safe)
        for a in g:
            a.flags.writeable = False
        self._grids[key] = g
        return g

    def advance(self, omega_command, dt: float, n_steps: int = 1) -> IntervalResult:
        """Advance all vehicles by ``n_steps`` physics steps of ``dt`` (s) at a held command.

        ``omega_command`` (rad/s, in [0, limits.MAX_CRANK_SPEED]; scalar or one per vehicle) is the
        commanded free crank speed for the whole interval. Returns the per-step outputs (n_steps, N).
        """
        w_c = self._command(omega_command)
        if not (dt > 0.0 and math.isfinite(dt)) or int(n_steps) < 1:
            raise ParameterError("dt", f"need dt > 0 and n_steps >= 1, got dt={dt!r}, n_steps={n_steps!r}")
        n_steps = int(n_steps)
        tq, decay, omd, t_safe = self._time_grid(dt, n_steps)
        tables, pc = self._constants()
        t_end = n_steps * dt
        c_tau = self.c_tau
        if self._motor:  # the motor's half-turn speed at the interval's mean free speed
            dw = self.motor_speed - w_c
            phi_end = tq[n_steps] * w_c + (dw * self.motor_time_constant) * omd[n_steps]  # (the kernel's phi)
            c_tau = self._half_turn.ratio(phi_end / t_end)
        n = self.n
        # the outputs, allocated here: arrays a kernel returns cost more to hand back than these
        blk = np.empty((9 if self._motor else 8, n_steps, n))
        taut = np.empty((n_steps + 1, n), dtype=bool)
        st = np.empty((kernel.STATE_ROWS, n))
        mode, pulses = np.empty(n, dtype=np.int8), np.empty(n, dtype=np.int64)
        status = kernel.interval(tq, decay, omd, t_safe, self.motor_time_constant, w_c, self.motor_speed,
                                 self.alpha, self.mode, self.release_eps, self.time_since_release,
                                 self.pulses, self.idle_time, self.time, self.tight_eps, self.pulse_eps,
                                 self._top, self.v_e, c_tau,
                                 tables, pc, t_end, self._flags, blk, taut, st, mode, pulses)
        if status:  # pragma: no cover - the bound counts every event a revolution can have
            raise ParameterError("n_steps", "more crank events in one interval than its revolutions allow")
        k = kernel
        res = IntervalResult(dt, eps=blk[k.EPS], eps_rate=blk[k.EPS_RATE], alpha=blk[k.ALPHA],
                             crank_speed=blk[k.CRANK_SPEED], taut=taut[:n_steps], flow=blk[k.FLOW],
                             thrust=blk[k.THRUST], water_volume=blk[k.WATER], ejected_volume=blk[k.DV],
                             end_ejected_volume=st[k.S_DV])
        # the end state, fresh arrays (callers may keep the old ones)
        (self.alpha, self.release_eps, self.time_since_release, self.idle_time, self.time,
         self.motor_speed, self.eps, self.eps_rate, self.last_command, _, self.crank_speed,
         self.tight_eps, self.pulse_eps) = st
        self.mode, self.pulses, self.taut = mode, pulses, taut[n_steps]
        if self._motor:
            self.loaded_ratio = c_tau
            res.motor_speed = blk[kernel.MOTOR_SPEED]
            res.electrical_power = self.loaded_speed_law.motor.powers(res.motor_speed, res.crank_speed)["electrical"]
        return res


__all__ = ["Actuator", "IntervalResult", "READINGS", "SLACK", "LOADED", "RELEASE", "check_reading"]
