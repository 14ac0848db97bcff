"""A DC gear motor loaded by the shell through the cable, and the loaded crank speed it gives.

The paper turns the crank at C_tau omega while the cable collapses the shell (eq 8a) and at omega
otherwise (eq 8b), C_tau a constant "drop in angular velocity of the motor while loaded with a
resistive torque". Here the drop comes from a load and a motor instead (docs/ENERGY.md,
"Motor"):

* the **shell load** F (N), the generalized force conjugate to the contraction eps that the
  cable bundle must supply: F = F_e(eps) + p dV/deps, with p the gauge pressure the jet needs in
  the cavity, p = 1/2 rho q |q| + rho L_eff dq/dt (steady Bernoulli plus the inertia of the water
  column, L_eff from :func:`effective_length`), and F_e the shell's elastic restoring force,
  derived from the refill law eps_free = eps_r - V_e (t - t_r)^2 (eq 8c as read in
  docs/MODEL.md) by :meth:`ShellLoad.elastic_force`;
* the **crank torque** tau_c = F d eps_c / d alpha, eps_c = 2 C_s l sin(alpha / 2) (eqs 6-8);
* a **DC motor** (:class:`DCMotor`: torque constant, winding resistance, gear ratio, viscous
  friction) whose steady torque-speed line at the crank is omega = omega_free - tau_c / c_m.

Since tau_c grows with the crank speed (the jet pressure goes as omega^2), the loaded speed solves
a quadratic (:func:`loaded_speed`). The constant-ratio reading of the paper (C_tau) and issue 11's
fixed speed drop are the other two :class:`LoadedSpeedLaw` options of the same mechanism.
:func:`simulate_crank` is a small time-stepped crank + shell simulation with any of them; it gives
the pulse rate and the motor's electrical energy per run.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np
from scipy.optimize import brentq

from ..errors import ParameterError
from ..limits import MAX_CRANK_SPEED
from .actuator_kernel import drop_speeds
from .constants import RHO_WATER
from .hull import require_prototype

if TYPE_CHECKING:  # physics/ imports nothing of prototypes/ at run time
    from ..prototypes.prototype import Prototype


def _check_pos(key: str, value, *, allow_zero: bool = False) -> float:
    v = float(value)
    ok = math.isfinite(v) and (v >= 0.0 if allow_zero else v > 0.0)
    if not ok:
        raise ParameterError(key, f"must be a finite number {'>= 0' if allow_zero else '> 0'}, got {value!r}")
    return v


# -- the motor ---------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class DCMotor:
    """A permanent-magnet DC motor behind a gearbox, quasi-static (no winding inductance).

    ``torque_constant`` k_t (N m/A, equal to the back-emf constant in V s/rad), ``resistance`` R
    (ohm), ``gear_ratio`` G (motor speed over crank speed), ``viscous_friction`` b (N m s/rad at
    the motor shaft). The supply voltage is what sets the free crank speed
    (:meth:`voltage_for_free_speed`), so a commanded free speed omega_free stands for a voltage.

    At the crank, with i = (V - k_t G omega) / R: motor torque G k_t i = tau_c + b G^2 omega, so
    omega = omega_free - tau_c / c_m with c_m = G^2 (k_t^2 / R + b) (:attr:`speed_regulation`).
    """

    torque_constant: float
    resistance: float
    gear_ratio: float
    viscous_friction: float = 0.0

    def __post_init__(self):
        _check_pos("torque_constant", self.torque_constant)
        _check_pos("resistance", self.resistance)
        _check_pos("gear_ratio", self.gear_ratio)
        _check_pos("viscous_friction", self.viscous_friction, allow_zero=True)

    @property
    def speed_regulation(self) -> float:
        """c_m = G^2 (k_t^2 / R + b) (N m s/rad at the crank): torque per unit of speed drop."""
        k, g = self.torque_constant, self.gear_ratio
        return g * g * (k * k / self.resistance + self.viscous_friction)

    def voltage_for_free_speed(self, omega_free):
        """Supply voltage V (V) whose unloaded crank speed is ``omega_free`` (rad/s).

        V = G omega_free (k_t + b R / k_t): back emf plus the current that friction draws.
        """
        k = self.torque_constant
        return self.gear_ratio * np.asarray(omega_free, dtype=float) * (k + self.viscous_friction * self.resistance / k)

    def free_speed(self, voltage):
        """Unloaded crank speed (rad/s) at ``voltage`` (V)."""
        k = self.torque_constant
        return np.asarray(voltage, dtype=float) / (self.gear_ratio * (k + self.viscous_friction * self.resistance / k))

    def crank_speed(self, omega_free, crank_torque):
        """Steady crank speed (rad/s) on the torque-speed line, omega_free - tau_c / c_m, >= 0."""
        w = np.asarray(omega_free, dtype=float) - np.asarray(crank_torque, dtype=float) / self.speed_regulation
        return np.maximum(w, 0.0)

    def current(self, omega_free, crank_speed):
        """Winding current i = (V - k_t G omega) / R (A)."""
        v = self.voltage_for_free_speed(omega_free)
        return (v - self.torque_constant * self.gear_ratio * np.asarray(crank_speed, dtype=float)) / self.resistance

    def powers(self, omega_free, crank_speed) -> dict[str, np.ndarray]:
        """Electrical power V i and its parts (W) at a crank speed on the torque-speed line.

        ``electrical`` V i, ``resistive`` R i^2, ``friction`` b (G omega)^2, ``mechanical`` the
        power delivered to the crank G k_t i omega - b (G omega)^2 = tau_c omega. Exactly
        electrical = resistive + friction + mechanical (k_t equals the back-emf constant).
        """
        w = np.asarray(crank_speed, dtype=float)
        i = self.current(omega_free, w)
        v = self.voltage_for_free_speed(omega_free)
        wm = self.gear_ratio * w
        friction = self.viscous_friction * wm * wm
        return {
            "electrical": v * i,
            "resistive": self.resistance * i * i,
            "friction": friction,
            "mechanical": self.torque_constant * i * wm - friction,
            "current": i,
            "voltage": np.broadcast_to(v, np.shape(i)).copy() if np.ndim(i) else v,
        }


# -- the shell's load ----------------------------------------------------------------------------
def effective_length(p: Prototype) -> float:
    """L_eff (m) of the water column the jet accelerates, for the unsteady pressure rho L_eff dq/dt.

    The nozzle as a thin orifice of radius a = sqrt(A_nz / pi), whose inertance is that of a
    column pi a / 2 long (both end corrections), plus the water moving inside the shell: the
    axial flow of a cavity of cross-section A_ref and length L emptying uniformly grows linearly to
    Q at the nozzle. The wall's generalized force is the pressure averaged over the contracting
    wall (uniform weight along x), equivalently the kinetic energy of that flow: a column
    A_nz L / (3 A_ref) long at nozzle speed, not the closed end's A_nz L / (2 A_ref)
    (docs/ENERGY.md section 4; P3: 11.3 mm, not 16.9 mm).
    """
    a = math.sqrt(p.nozzle_area / math.pi)
    return 0.5 * math.pi * a + p.nozzle_area * p.shell_length / (3.0 * p.a_ref)


class ShellLoad:
    """The force the cable bundle must exert on the shell, and the crank torque it makes.

    Built once per prototype (tables of dV/deps and d2V/deps2 on the volume lookup's grid).
    All methods are numpy-vectorized. ``c_s`` and ``v_e`` default to the prototype's.
    """

    def __init__(self, prototype: Prototype, *, l_eff: float | None = None, c_s=None, v_e=None,
                 rho: float = RHO_WATER):
        p = require_prototype(prototype)
        self.prototype = p
        self.l_eff = effective_length(p) if l_eff is None else _check_pos("l_eff", l_eff)
        self.c_s = p.c_s if c_s is None else _check_pos("c_s", c_s)
        self.v_e = p.v_e if v_e is None else _check_pos("v_e", v_e)
        self.rho = float(rho)
        self.top = 2.0 * self.c_s * p.crank_length  # eps at full pull (m)
        if self.top > p.geometric_limit:
            raise ParameterError("c_s", f"C_s 2 l = {self.top * 1e3:.3f} mm exceeds the geometric limit {p.geometric_limit * 1e3:.3f} mm")
        grid, _, slopes = p.volume_lookup
        self._grid = grid
        self._d1 = slopes
        self._d2 = np.gradient(slopes, grid)
        self._elastic_table: tuple[np.ndarray, np.ndarray] | None = None  # built at first use

    def refill_rate(self, eps):
        """d eps/dt = -2 sqrt(V_e (eps_max - eps)) (m/s) of the free refill from full contraction
        eps_max = C_s 2 l, eps = eps_max - V_e s^2 (eq 8c) written in eps; 0 above eps_max."""
        return -2.0 * np.sqrt(np.maximum(self.v_e * (self.top - np.asarray(eps, dtype=float)), 0.0))

    # volume derivatives
    def dv(self, eps):
        """d(dV)/deps (m^2), eq 5."""
        return np.interp(eps, self._grid, self._d1)

    def d2v(self, eps):
        """d2(dV)/deps2 (m), eq 5 (finite differences of the tabulated slope)."""
        return np.interp(eps, self._grid, self._d2)

    def crank_profile(self, alpha):
        """(eps_c, d eps_c/d alpha, d2 eps_c/d alpha2) (m, m/rad, m/rad^2) at crank angle alpha (eqs 6-8)."""
        a = np.asarray(alpha, dtype=float)
        half = 0.5 * a
        return self.top * np.sin(half), 0.5 * self.top * np.cos(half), -0.25 * self.top * np.sin(half)

    def pressure(self, eps, eps_rate, eps_acc):
        """Cavity gauge pressure p = 1/2 rho q|q| + rho L_eff dq/dt (Pa) for a given shell motion.

        Q = dV' eps_rate, q = C_f Q / A_nz (eq 10, C_f1 out, C_f2 in), dq/dt from
        dQ/dt = dV'' eps_rate^2 + dV' eps_acc (C_f held at the flow's side).
        """
        p = self.prototype
        d1, d2 = self.dv(eps), self.d2v(eps)
        er = np.asarray(eps_rate, dtype=float)
        flow = d1 * er
        c_f = np.where(flow > 0.0, p.c_f_out, p.c_f_in)
        q = c_f * flow / p.nozzle_area
        dq = c_f * (d2 * er * er + d1 * np.asarray(eps_acc, dtype=float)) / p.nozzle_area
        return 0.5 * self.rho * q * np.abs(q) + self.rho * self.l_eff * dq

    def elastic_force(self, eps):
        """The shell's elastic restoring force F_e(eps) (N), >= 0, conjugate to eps.

        Chosen so that the shell, released from rest at full contraction eps_max = 2 C_s l with the
        cable slack, refills exactly along eps = eps_max - V_e s^2 against the water it draws in:
        along that motion (:meth:`refill_rate`) eps_rate^2 = 4 V_e (eps_max - eps) and eps_acc = -2 V_e, and the force
        balance of the (massless) wall with a slack cable, F_e + p dV' = 0, gives
        F_e(eps) = -dV'(eps) p(eps, -2 sqrt(V_e (eps_max - eps)), -2 V_e) (docs/ENERGY.md,
        "The shell's elastic force"). Clipped at 0 where the water would pull the wall.
        """
        e = np.clip(np.asarray(eps, dtype=float), 0.0, self.top)
        rate = self.refill_rate(e)
        f = -self.dv(e) * self.pressure(e, rate, -2.0 * self.v_e)
        return np.maximum(f, 0.0)

    def elastic_energy(self, eps):
        """The shell's elastic energy E_e(eps) = int_0^eps F_e de (J), the store that pays the
        passive refill (docs/ENERGY.md section 8); the trapezoid of :meth:`elastic_force` on 4097
        contractions over [0, eps_max], built once, interpolated linearly (clipped to the range)."""
        table = self._elastic_table
        if table is None:
            e = np.linspace(0.0, self.top, 4097)
            f = self.elastic_force(e)
            w = np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(e))])
            table = self._elastic_table = (e, w)
        return np.interp(np.clip(np.asarray(eps, dtype=float), 0.0, self.top), *table)

    def tension(self, eps, eps_rate, eps_acc):
        """Cable-bundle force F = F_e(eps) + p dV'(eps) (N) the shell needs, >= 0 (a cable cannot push)."""
        f = self.elastic_force(eps) + self.dv(eps) * self.pressure(eps, eps_rate, eps_acc)
        return np.maximum(f, 0.0)

    def torque_coefficients(self, alpha):
        """(tau_0, a) with crank torque tau_c = tau_0 + a omega^2 while the cable holds eps = eps_c.

        Quasi-steady crank (d omega/dt = 0): eps_rate = s omega, eps_acc = s' omega^2 with
        s = d eps_c/d alpha, s' its derivative; tau_0 = s F_e(eps_c) and a = s dV' p(s, s') (N m s^2).
        """
        eps_c, s, s2 = self.crank_profile(alpha)
        tau0 = s * self.elastic_force(eps_c)
        a = s * self.dv(eps_c) * self.pressure(eps_c, s, s2)  # p is quadratic in the rate: p(s, s') = p / omega^2
        return tau0, a


# -- loaded crank-speed laws (one mechanism, three readings) -----------------------------------
def loaded_speed(omega_free, tau0, a, speed_regulation):
    """Crank speed omega (rad/s) on the line omega = omega_free - (tau0 + a omega^2) / c_m, >= 0.

    The root near omega_free - tau0 / c_m, in the form 2 C / (c_m + sqrt(c_m^2 + 4 a C)),
    C = c_m omega_free - tau0, which is exact for a = 0 and stable for either sign of a; 0 where
    the motor stalls (C <= 0). Vectorized over any shape.
    """
    w0 = np.asarray(omega_free, dtype=float)
    c_m = float(speed_regulation)
    c = c_m * w0 - np.asarray(tau0, dtype=float)
    disc = np.maximum(c_m * c_m + 4.0 * np.asarray(a, dtype=float) * c, 0.0)
    w = 2.0 * c / (c_m + np.sqrt(disc))
    return np.where(c > 0.0, w, 0.0)


@dataclasses.dataclass(frozen=True)
class LoadedSpeedLaw:
    """How fast the crank turns while the cable is taut.

    ``kind``: ``"c_tau"`` (the paper's eq 8a: C_tau omega_free in the loaded half-turn, omega_free
    otherwise; ``c_tau`` None takes the prototype's), ``"speed_drop"`` (issue 11's reading:
    omega_free - ``d_omega`` (rad/s) in the loaded half-turn) or ``"motor"`` (the torque-speed line
    of ``motor``, default :func:`default_motor`, under the shell's load, in both half-turns
    whenever the cable is taut).
    """

    kind: str = "motor"
    c_tau: float | None = None
    d_omega: float = 1.03
    motor: DCMotor | None = None

    def __post_init__(self):
        if self.kind not in ("c_tau", "speed_drop", "motor"):
            raise ParameterError("kind", f"must be 'c_tau', 'speed_drop' or 'motor', got {self.kind!r}")
        if self.kind == "c_tau" and self.c_tau is not None and not (0.0 < self.c_tau <= 1.0):
            raise ParameterError("c_tau", f"must lie in (0, 1], got {self.c_tau!r}")
        if self.kind == "speed_drop":
            _check_pos("d_omega", self.d_omega, allow_zero=True)
        if self.kind == "motor" and self.motor is None:
            object.__setattr__(self, "motor", default_motor())

    def loaded(self, omega_free, c_tau=None):
        """The loaded crank speed (rad/s) of the ``"c_tau"`` and ``"speed_drop"`` laws at the free
        speed ``omega_free`` (rad/s): C_tau omega_free (eq 8a) or max(omega_free - d_omega, 0)
        (physics/actuator_kernel.py's ``drop_speed``, the actuator's rule); ``c_tau`` (per
        vehicle) overrides the law's.
        """
        if self.kind == "c_tau":
            return (self.c_tau if c_tau is None else c_tau) * omega_free
        if self.kind == "speed_drop":
            return drop_speeds(np.asarray(omega_free, dtype=float), float(self.d_omega))
        raise ParameterError("kind", f"the {self.kind!r} law has no closed-form loaded speed")

    def crank_speed(self, omega_free, alpha, taut, load: ShellLoad):
        """Crank speed (rad/s) and crank torque (N m) at crank angle alpha (vectorized).

        ``taut``: cable taut (eps = eps_c). The torque is the shell's load through the cable
        (0 when slack) at the speed returned; with ``"c_tau"`` and ``"speed_drop"`` the speed is
        imposed and the torque is what the shell then asks of the crank.
        """
        w0 = np.asarray(omega_free, dtype=float)
        alpha = np.asarray(alpha, dtype=float)
        taut = np.asarray(taut, dtype=bool)
        first = (alpha % (2.0 * math.pi)) < math.pi
        tau0, a = load.torque_coefficients(alpha)
        if self.kind in ("c_tau", "speed_drop"):
            c_tau = load.prototype.c_tau if self.c_tau is None else self.c_tau
            w = np.where(taut & first, self.loaded(w0, c_tau), w0)
        else:
            w = np.where(taut, loaded_speed(w0, tau0, a, self.motor.speed_regulation), w0)
        # A cable cannot push: where the shell would need a negative tension it goes slack.
        push = taut & ((tau0 + a * w * w) * np.sign(load.crank_profile(alpha)[1]) < 0.0)
        if self.kind == "motor" and np.any(push):
            w = np.where(push, w0, w)
        torque = np.where(taut & ~push, tau0 + a * w * w, 0.0)
        return w, torque

    def half_turn_speed(self, omega_free, load: ShellLoad, n_alpha: int = 513):
        """The loaded half-turn's constant-speed equivalent (rad/s) at free crank speed(s)
        ``omega_free`` (rad/s): what the actuator's event walk turns the LOADED crank at.

        ``"c_tau"`` and ``"speed_drop"``: :meth:`loaded` (their speed is constant already).
        ``"motor"``: the harmonic mean over alpha in [0, pi] of :meth:`crank_speed` with the cable
        taut, pi / int_0^pi d alpha / omega(alpha) (trapezoid on ``n_alpha`` angles), i.e. the speed
        that takes exactly as long over a half-turn loaded from alpha = 0 as the quasi-steady
        torque-speed line does; 0 where the motor stalls somewhere in the half-turn. The
        approximation and its error against :func:`simulate_crank` are in docs/ENERGY.md,
        section 4 ("The motor inside the actuator").
        """
        w0 = np.asarray(omega_free, dtype=float)
        if self.kind != "motor":
            c_tau = load.prototype.c_tau if self.c_tau is None else self.c_tau
            return self.loaded(w0, c_tau)
        alpha = np.linspace(0.0, math.pi, int(n_alpha))
        flat = w0.reshape(-1, 1)
        w, _ = self.crank_speed(flat, alpha[None, :], np.ones((1, alpha.size), dtype=bool), load)
        stalled = np.any(w <= 0.0, axis=1)
        inv = 1.0 / np.where(w > 0.0, w, 1.0)
        duration = np.sum(0.5 * (inv[:, 1:] + inv[:, :-1]), axis=1) * (alpha[1] - alpha[0])
        out = np.where(stalled | (flat[:, 0] <= 0.0), 0.0, math.pi / duration)
        return out.reshape(w0.shape) if w0.ndim else float(out[0])


#: Free crank speeds (rad/s) of :class:`HalfTurnSpeeds`' table: 0.05 rad/s apart up to 30 rad/s
#: (Fig 21's grid ends at 21.2), 0.5 rad/s apart beyond, up to limits.MAX_CRANK_SPEED.
def _speed_grid() -> np.ndarray:

    fine = np.linspace(0.0, 30.0, 601)
    coarse = np.arange(30.5, MAX_CRANK_SPEED, 0.5)
    return np.concatenate([fine, coarse, [MAX_CRANK_SPEED]])


class HalfTurnSpeeds:
    """The ``"motor"`` law's loaded half-turn speed (:meth:`LoadedSpeedLaw.half_turn_speed`) for N
    vehicles, tabulated once per distinct (C_s, V_e) on a grid of free speeds and interpolated
    linearly: the actuator's ``loaded_speed="motor"`` reading (physics/actuator.py).

    :meth:`ratio` gives the loaded speed over the free speed, the actuator's speed factor in the
    LOADED mode (1e-6 where the motor stalls: the crank then barely moves).
    """

    #: speed factor of a stalled crank (the event walk divides by it)
    STALLED = 1e-6

    def __init__(self, law: LoadedSpeedLaw, prototype: Prototype, c_s, v_e):
        self.law = law
        self.prototype = prototype
        self.grid = _speed_grid()
        self._tables: dict[tuple[float, float], np.ndarray] = {}
        self.set(c_s, v_e)

    def _table(self, c_s: float, v_e: float) -> np.ndarray:
        key = (c_s, v_e)
        t = self._tables.get(key)
        if t is None:
            if len(self._tables) >= 256:
                self._tables.clear()
            load = ShellLoad(self.prototype, c_s=c_s, v_e=v_e)
            w = self.law.half_turn_speed(self.grid, load)
            t = np.maximum(w / np.where(self.grid > 0.0, self.grid, 1.0), self.STALLED)
            t[0] = t[1]  # (a crank at rest does not turn whatever the factor)
            self._tables[key] = t
        return t

    def set(self, c_s, v_e) -> None:
        """Per-vehicle C_s (-) and V_e (m/s^2), arrays of N."""
        c_s = np.asarray(c_s, dtype=float).ravel()
        v_e = np.asarray(v_e, dtype=float).ravel()
        self.tables = np.stack([self._table(float(a), float(b)) for a, b in zip(c_s, v_e, strict=True)])

    def ratio(self, omega_free) -> np.ndarray:
        """Loaded over free crank speed per vehicle at free speeds ``omega_free`` (N,) (rad/s)."""
        w = np.clip(np.asarray(omega_free, dtype=float), 0.0, self.grid[-1])
        j = np.clip(np.searchsorted(self.grid, w, side="right") - 1, 0, self.grid.size - 2)
        x0, x1 = self.grid[j], self.grid[j + 1]
        rows = np.arange(self.tables.shape[0])
        f0, f1 = self.tables[rows, j], self.tables[rows, j + 1]
        return f0 + (f1 - f0) * (w - x0) / (x1 - x0)


def calibrated_speed_drop(omega: float = 7.65, pulse_rate: float = 1.13) -> float:
    """d_omega (rad/s) of the ``"speed_drop"`` law that pulses at ``pulse_rate`` (pps) at the free
    crank speed ``omega`` (rad/s) without idling: f = 1 / (pi / (omega - d_omega) + pi / omega).

    The defaults are Prototype-3's test (paper section 5): 1.0262 rad/s (issue 11's 1.03).
    """
    rest = 1.0 / _check_pos("pulse_rate", pulse_rate) - math.pi / _check_pos("omega", omega)
    if rest <= 0.0:
        raise ParameterError("pulse_rate", f"{pulse_rate!r} pps at {omega!r} rad/s needs a loaded half-turn faster than the free one")
    return omega - math.pi / rest


def default_motor() -> DCMotor:
    """The default gear motor, calibrated on Prototype-3's 7.65 rad/s <-> 1.13 pps (docs/ENERGY.md).

    k_t = 0.005 N m/A, G = 60, b = 5e-8 N m s/rad (a no-load current of 4.6 mA at 7.65 rad/s);
    R = :data:`DEFAULT_RESISTANCE`, solved so that :func:`simulate_crank` gives 1.13 pps at
    omega_free = 7.65 rad/s (:func:`calibrate_resistance`).
    """
    return DCMotor(torque_constant=0.005, resistance=DEFAULT_RESISTANCE, gear_ratio=60.0, viscous_friction=5e-8)


#: Winding resistance (ohm) of :func:`default_motor`, from :func:`calibrate_resistance` (the
#: actuator's half-turn law; :func:`simulate_crank`'s time-stepped law gives 16.22 ohm). Refitted for
#: the wall-averaged L_eff of issue 26 item 4 (15.006782 and 16.037585 with the closed-end one).
DEFAULT_RESISTANCE = 15.341722
#: The resistance (ohm) with which :func:`simulate_crank` pulses at 1.13 pps at 7.65 rad/s
#: (``calibrate_resistance(method="crank")``), the other constants :func:`default_motor`'s.
CRANK_RESISTANCE = 16.222654


def prototype_motor(prototype) -> DCMotor:
    """The prototype's motor: its file's ``[motor]`` table (``prototype.model["motor"]``, SI keys
    of :class:`DCMotor`, prototypes/schema.py) over :func:`default_motor`'s values."""
    model = getattr(prototype, "model", None) or {}
    given = model.get("motor") or {}
    if not given:
        return default_motor()
    return dataclasses.replace(default_motor(), **dict(given))


def calibrate_resistance(prototype: Prototype, omega_free: float = 7.65,
                         pulse_rate: float = 1.13, *, torque_constant: float = 0.005,
                         gear_ratio: float = 60.0, viscous_friction: float = 5e-8,
                         method: str = "half_turn", duration: float = 8.0, dt: float = 2e-4) -> float:
    """Winding resistance R (ohm) with which the motor law pulses at ``pulse_rate`` (pps) at
    ``omega_free`` (rad/s), the other motor constants given (brentq, to 1e-10 relative).

    ``method="half_turn"`` (default, the actuator's ``loaded_speed="motor"``): the closed form
    f = 1 / (pi / omega_L + pi / omega_free), omega_L = :meth:`LoadedSpeedLaw.half_turn_speed`,
    which holds where the shell has refilled before the cable tightens (at and below f_sync);
    ``"crank"``: :func:`simulate_crank`'s pulse rate (``duration``, ``dt``), whose taut release
    half-turn also follows the motor's line. The defaults are Prototype-3's test (paper section 5:
    7.65 rad/s, 1.13 pps), for ``softjet_env.load_prototype("prototype3")``.
    """
    if method not in ("half_turn", "crank"):
        raise ParameterError("method", f"must be 'half_turn' or 'crank', got {method!r}")
    load = ShellLoad(prototype)

    def miss(log_r):
        motor = DCMotor(torque_constant, math.exp(log_r), gear_ratio, viscous_friction)
        law = LoadedSpeedLaw("motor", motor=motor)
        if method == "half_turn":
            w_l = law.half_turn_speed(omega_free, load)
            rate = 1.0 / (math.pi / w_l + math.pi / omega_free) if w_l > 0.0 else 0.0
            return rate - pulse_rate
        run = simulate_crank(load.prototype, omega_free, duration, dt, law=law, load=load)
        return run.pulse_rate - pulse_rate

    lo, hi = math.log(1e-3), math.log(1e4)
    if miss(lo) * miss(hi) > 0.0:
        raise ParameterError("pulse_rate", f"no resistance in [1e-3, 1e4] ohm gives {pulse_rate!r} pps at {omega_free!r} rad/s")
    return math.exp(brentq(miss, lo, hi, xtol=1e-12, rtol=1e-10))


# -- a standalone crank + shell simulation -------------------------------------------------------
@dataclasses.dataclass
class CrankRun:
    """Result of :func:`simulate_crank`: per-step series (step midpoints) and run totals, SI.

    ``t`` (s), ``alpha`` (rad), ``crank_speed`` (rad/s), ``torque`` (N m), ``eps`` (m), ``taut``;
    ``pulse_times`` (s) the times the crank passed alpha = pi (end of each contraction);
    ``electrical``, ``resistive``, ``friction``, ``mechanical`` powers (W, motor law only, else
    zero); ``dt`` (s) the step and ``omega_free`` (rad/s) the free speed commanded.
    """

    t: np.ndarray
    alpha: np.ndarray
    crank_speed: np.ndarray
    torque: np.ndarray
    eps: np.ndarray
    taut: np.ndarray
    pulse_times: np.ndarray
    electrical: np.ndarray
    resistive: np.ndarray
    friction: np.ndarray
    mechanical: np.ndarray
    dt: float
    omega_free: float

    @property
    def pulse_rate(self) -> float:
        """Steady pulse rate (pps) from the periods between the pulses after the first two."""
        pt = self.pulse_times[2:]
        if pt.size < 2:
            return 0.0
        return float((pt.size - 1) / (pt[-1] - pt[0]))

    def energy(self, key: str) -> float:
        """Energy (J) of a power series over the run."""
        return float(np.sum(getattr(self, key)) * self.dt)


def simulate_crank(prototype: Prototype, omega_free: float, duration: float = 10.0,
                   dt: float = 1e-4, *, law: LoadedSpeedLaw | None = None,
                   load: ShellLoad | None = None) -> CrankRun:
    """Time-step the crank and the shell alone (no hull) at a constant free crank speed.

    The shell follows eps = max(eps_c, eps_free) (eqs 6-8, docs/MODEL.md section 3); the crank
    turns at the speed ``law`` gives (default: the motor). Explicit midpoint steps of ``dt`` (s);
    the release anchor (eps_r, t_r) is set where alpha crosses pi, located within the step. Starts
    with an unstrained shell and the crank at alpha = 0.
    """
    p = require_prototype(prototype)
    load = ShellLoad(p) if load is None else load
    law = LoadedSpeedLaw() if law is None else law
    w0 = _check_pos("omega_free", omega_free, allow_zero=True)
    duration = _check_pos("duration", duration)
    dt = _check_pos("dt", dt)
    n = int(round(duration / dt))
    top, v_e = load.top, load.v_e
    two_pi = 2.0 * math.pi
    # While the cable is taut the speed and the torque depend on the crank angle alone (omega_free
    # is constant): tabulate them once on a fine grid and interpolate in the loop.
    m = 8192
    grid = np.linspace(0.0, two_pi, m + 1)
    w_tab, tq_tab = law.crank_speed(w0, grid, np.ones(grid.shape, dtype=bool), load)
    w_l, tq_l = w_tab.tolist(), tq_tab.tolist()
    scale = m / two_pi
    sin = math.sin

    def speed(alpha, t, eps_r, t_r):
        a = alpha % two_pi
        eps_c = top * sin(0.5 * a)
        s_ = t - t_r
        eps_f = eps_r - v_e * s_ * s_
        if eps_f < 0.0:
            eps_f = 0.0
        if eps_c < eps_f:
            return w0, 0.0, eps_f, False
        x = a * scale
        i = min(int(x), m - 1)
        f = x - i
        return (w_l[i] + f * (w_l[i + 1] - w_l[i]), tq_l[i] + f * (tq_l[i + 1] - tq_l[i]), eps_c, True)

    ts = np.empty(n)
    al = np.empty(n)
    ws = np.empty(n)
    tqs = np.empty(n)
    es = np.empty(n)
    taut_arr = np.empty(n, dtype=bool)
    alpha, t = 0.0, 0.0
    eps_r, t_r = 0.0, -1e9
    pulses: list[float] = []
    pi = math.pi
    for j in range(n):
        w1 = speed(alpha, t, eps_r, t_r)[0]
        a_mid = alpha + 0.5 * dt * w1
        w_mid, tq, eps_mid, taut = speed(a_mid, t + 0.5 * dt, eps_r, t_r)
        a_new = alpha + dt * w_mid
        ts[j] = t + 0.5 * dt
        al[j] = a_mid % two_pi
        ws[j] = w_mid
        tqs[j] = tq
        es[j] = eps_mid
        taut_arr[j] = taut
        # alpha crossing pi (mod 2 pi) within the step: the contraction ends, refill starts.
        k_new = math.floor((a_new - pi) / two_pi)
        if k_new > math.floor((alpha - pi) / two_pi):
            t_cross = t + dt * (pi + two_pi * k_new - alpha) / (a_new - alpha)
            pulses.append(t_cross)
            eps_r, t_r = top, t_cross
        alpha, t = a_new, t + dt
    out = {"t": ts, "alpha": al, "w": ws, "tq": tqs, "eps": es}
    zeros = np.zeros(n)
    if law.kind == "motor":
        pw = law.motor.powers(w0, out["w"])
        elec, res, fric, mech = pw["electrical"], pw["resistive"], pw["friction"], pw["mechanical"]
    else:
        elec = res = fric = zeros
        mech = out["tq"] * out["w"]
    return CrankRun(t=out["t"], alpha=out["alpha"], crank_speed=out["w"], torque=out["tq"], eps=out["eps"],
                    taut=taut_arr, pulse_times=np.asarray(pulses), electrical=np.asarray(elec),
                    resistive=np.asarray(res), friction=np.asarray(fric), mechanical=np.asarray(mech),
                    dt=dt, omega_free=w0)


__all__ = [
    "CrankRun",
    "DCMotor",
    "CRANK_RESISTANCE",
    "DEFAULT_RESISTANCE",
    "HalfTurnSpeeds",
    "LoadedSpeedLaw",
    "ShellLoad",
    "default_motor",
    "prototype_motor",
    "effective_length",
    "calibrate_resistance",
    "loaded_speed",
    "simulate_crank",
]
