"""Reference integrator of the vehicle equation (paper eq 9) in numpy alone, without MuJoCo.

    M(V(t)) dv/dt = D(v) + B tau(t) - (dA/dt) v,   for the surge hull  (M_th + rho V + X_AM) dU/dt = -k U|U| + tau

(dA/dt, the rate of a shape-dependent added mass A(V), is zero for the paper's constant X_AM;
docs/MODEL.md section 5a)

The actuator and jet (:mod:`softjet_env.physics.actuator`) give, for every step of ``dt``, the
step-midpoint thrust tau and water volume V; the hull's equation (any :class:`~.hull.Hull`: its mass
matrix, drag and jet force) is then integrated over each step by classical Runge-Kutta (4th order)
with tau and the mass held at those values, the generalized position following dq/dt = v. This is
the yardstick the MuJoCo environment is checked against: it shares the shell model but not the hull
integration.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ParameterError
from . import energy as energy_model  # (``energy`` is also a method and an argument name here)
from .actuator import Actuator
from .energy import EnergyBalance, EnergyConstants, WindowEnergy
from .hull import Hull, SurgeHull, require_prototype

if TYPE_CHECKING:  # physics/ imports nothing of prototypes/ at run time
    from ..prototypes.prototype import Prototype


@dataclasses.dataclass
class ReferenceResult:
    """Time series of one run, SI units. Step quantities are step-midpoint samples.

    ``t`` (s) are step end times; ``x`` (m) and ``U`` (m/s) the hull state there; ``eps`` (m),
    ``thrust`` (N), ``flow`` (m^3/s, outflow positive), ``water_volume`` (m^3), ``drag`` (N),
    ``added_mass_force`` (-X_AM dU/dt, N), ``crank_speed`` (rad/s) and ``taut`` describe each step.

    Energy per step (docs/ENERGY.md section 1, computed by :func:`.energy.step_powers` from the
    step's held thrust, flow and volume and the step-end speeds): ``jet_power`` 1/2 rho |Q| q^2
    (W, >= 0 in both phases), ``useful_power`` tau U (W, signed), ``drag_power`` k |U|^3 (W),
    ``mass_flux_power`` -1/2 (dM/dt) U^2 (W), each a step average, and ``kinetic_energy``
    1/2 (M_th + rho V + m_a(V)) U^2 (J) at the step end, m_a = X_AM or the shape law's (``thrust=False``: tau = 0, the flow and its jet power remain).
    ``water_volume0`` (m^3) and ``u0`` (m/s) are the state before the first step,
    ``energy_constants`` the constants used. Episode summaries:
    :meth:`energy` (any window), :attr:`propulsive_efficiency`, :attr:`energy_per_pulse`,
    :meth:`cost_of_transport`, :meth:`dimensionless_cost`, :meth:`energy_balance`.
    """

    t: np.ndarray
    x: np.ndarray
    U: np.ndarray
    eps: np.ndarray
    thrust: np.ndarray
    flow: np.ndarray
    water_volume: np.ndarray
    drag: np.ndarray
    added_mass_force: np.ndarray
    crank_speed: np.ndarray
    taut: np.ndarray
    pulses: int
    idle_time: float
    dt: float
    jet_power: np.ndarray | None = None
    useful_power: np.ndarray | None = None
    drag_power: np.ndarray | None = None
    mass_flux_power: np.ndarray | None = None
    kinetic_energy: np.ndarray | None = None
    water_volume0: float = 0.0
    u0: float = 0.0
    energy_constants: EnergyConstants | None = None
    # loaded_speed="motor" only (docs/ENERGY.md section 4), W per step, None otherwise:
    # electrical V i = mechanical tau_c omega + resistive R i^2 + friction b (G omega)^2
    electrical_power: np.ndarray | None = None
    mechanical_power: np.ndarray | None = None
    resistive_power: np.ndarray | None = None
    friction_power: np.ndarray | None = None
    motor_speed: np.ndarray | None = None  # free motor speed omega_m (rad/s), the supply voltage's
    # the shell's rate (m/s) and the crank angle (rad) per step, for the whole account (series())
    eps_rate: np.ndarray | None = None
    alpha: np.ndarray | None = None
    hull: Hull | None = None  # the hull integrated (its added-mass law enters the account)
    # a shape-dependent added mass: +1/2 (dm_a/dt) U^2 (W, step averages); None for a constant X_AM
    added_mass_flux_power: np.ndarray | None = None
    kinetic_energy0: float | None = None  # 1/2 M U^2 before the first step (J)

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    @property
    def mean_speed(self) -> float:
        """Speed averaged over the run, x(T) / T (m/s), as in the paper's Fig 21."""
        return float(self.x[-1] / self.t[-1])

    @property
    def pulse_rate(self) -> float:
        """Pulses per second over the run."""
        return self.pulses / self.duration

    def __getitem__(self, key: str) -> np.ndarray:
        return getattr(self, key)

    # -- energy summaries (docs/ENERGY.md section 1) ------------------------------------------
    def energy(self, start: int = 0, stop: int | None = None) -> WindowEnergy:
        """Energy figures (:class:`~.energy.WindowEnergy`) of steps ``start:stop`` (default: the run)."""
        sl = slice(start, stop)
        i0 = range(len(self.t))[sl].start
        u0 = self.u0 if i0 == 0 else self.U[i0 - 1]
        return energy_model.window_energy(self.thrust[sl], self.flow[sl],
                                self.water_volume[sl], self.U[sl], self.dt, self.energy_constants, u0=u0)

    @property
    def jet_energy(self) -> float:
        """Jet kinetic energy over the run, int P_jet dt (J)."""
        return float(np.sum(self.jet_power) * self.dt)

    @property
    def propulsive_efficiency(self) -> float:
        """int tau U dt / int P_jet dt over the run (-)."""
        return float(self.energy().propulsive_efficiency)

    @property
    def electrical_energy(self) -> float | None:
        """The motor's electrical energy over the run, int V i dt (J); None unless
        ``loaded_speed="motor"``."""
        return None if self.electrical_power is None else float(np.sum(self.electrical_power) * self.dt)

    @property
    def energy_per_pulse(self) -> float:
        """Jet energy per pulse (J) over the run; inf without a pulse."""
        return self.jet_energy / self.pulses if self.pulses else math.inf

    def cost_of_transport(self, mass: float | None = None, energy: float | None = None) -> float:
        """E / (m d) (J/kg/m): the jet energy (or ``energy``, J) over the run's distance; ``mass``
        defaults to M_th."""
        m = self.energy_constants.mass if mass is None else mass
        return float(self.energy().cost_of_transport(m, energy))

    def dimensionless_cost(self, mass: float | None = None, energy: float | None = None) -> float:
        """P / (m g U) over the run (-), P the mean power, U the mean speed (the distance is the
        trapezoid of U, as in :func:`~.energy.window_energy`; it equals x(T) to ~1e-9)."""
        return self.cost_of_transport(mass, energy) / energy_model.G_STANDARD

    def energy_balance(self) -> EnergyBalance:
        """Eq 9's kinetic-energy balance over the run (:func:`~.energy.energy_balance`)."""
        return energy_model.EnergyBalance(
            jet_work=float(np.sum(self.useful_power) * self.dt),
            kinetic_energy_change=float(self.kinetic_energy[-1] - self._kinetic_energy0),
            drag_energy=float(np.sum(self.drag_power) * self.dt),
            mass_flux_energy=float(np.sum(self.mass_flux_power) * self.dt),
            added_mass_flux_energy=(0.0 if self.added_mass_flux_power is None
                                    else float(np.sum(self.added_mass_flux_power) * self.dt)),
        )

    @property
    def _kinetic_energy0(self) -> float:
        if self.kinetic_energy0 is not None:
            return self.kinetic_energy0
        return float(energy_model.kinetic_energies(self.u0, self.water_volume0, self.energy_constants)["total"])

    def series(self) -> energy_model.RunSeries:
        """The run as :class:`~.energy.RunSeries`, the input of :func:`~.energy.account` and
        :func:`~.energy.cycle_account` (docs/ENERGY.md section 8), with the motor's powers under
        ``loaded_speed="motor"``."""
        s = energy_model.RunSeries(
            dt=self.dt, eps=self.eps, eps_rate=self.eps_rate, alpha=self.alpha, crank_speed=self.crank_speed,
            taut=self.taut, flow=self.flow, thrust=self.thrust, water_volume=self.water_volume, speed=self.U,
            u0=self.u0, water_volume0=self.water_volume0)
        if self.electrical_power is not None:
            s.shaft_power, s.electrical_power = self.mechanical_power, self.electrical_power
            s.resistive_power, s.friction_power = self.resistive_power, self.friction_power
        return s

    def energy_summary(self, mass: float | None = None) -> dict:
        """The run's energy figures as a JSON-ready dict (:meth:`.energy.WindowEnergy.to_dict`),
        costs with ``mass`` (default M_th), plus the balance's relative residual."""
        d = self.energy().to_dict(mass=self.energy_constants.mass if mass is None else mass)
        d["balance_relative_residual"] = float(self.energy_balance().relative_residual)
        return d


def simulate_reference(
    prototype: Prototype,
    omega: float | Callable[[float], float],
    duration: float = 25.0,
    dt: float = 1e-3,
    *,
    motor_time_constant: float = 0.05,
    control_dt: float = 0.05,
    u0: float = 0.0,
    thrust: bool = True,
    hull: Hull | None = None,
    reengagement: str | None = None,
    refill: str | None = None,
    loaded_speed: str | None = None,
    speed_drop: float | None = None,
) -> ReferenceResult:
    """Simulate one vehicle from rest with an unstrained shell (paper section 4.1).

    ``omega`` is the commanded crank speed (rad/s): a constant, or a function of time held over
    each ``control_dt``. ``thrust=False`` switches the jet off (the shell still moves), ``u0`` is
    the initial speed (m/s). ``hull`` defaults to the prototype's :class:`~.hull.SurgeHull`; the
    result's ``x`` and ``U`` are its first coordinate and velocity. ``reengagement``, ``refill``,
    ``loaded_speed`` and ``speed_drop`` select the paper's readings (:class:`~.actuator.Actuator`,
    docs/MODEL.md section 3); None takes the prototype's.
    """
    p = require_prototype(prototype)
    hull = SurgeHull.from_prototype(p) if hull is None else hull
    if not (duration > 0 and math.isfinite(duration)):
        raise ParameterError("duration", f"must be > 0 s, got {duration!r}")
    if not (dt > 0 and math.isfinite(dt)):
        raise ParameterError("dt", f"must be > 0 s, got {dt!r}")
    steps_per_control = max(1, int(round(control_dt / dt)))
    n_steps = int(round(duration / dt))
    if n_steps < 1:
        raise ParameterError("duration", "must be at least one step long")
    act = Actuator(p, 1, motor_time_constant=motor_time_constant, reengagement=reengagement,
                   refill=refill, loaded_speed=loaded_speed, speed_drop=speed_drop)
    water_volume0 = float(p.water_volume(act.eps)[0])
    command = omega if callable(omega) else (lambda _t, w=float(omega): w)

    keys = ("eps", "eps_rate", "alpha", "thrust", "flow", "water_volume", "crank_speed", "taut") + (
        ("motor_speed",) if act.loaded_speed == "motor" else ())
    parts: dict[str, list[np.ndarray]] = {k: [] for k in keys}
    done = 0
    while done < n_steps:
        k = min(steps_per_control, n_steps - done)
        res = act.advance(float(command(done * dt)), dt, k)
        for key in keys:
            parts[key].append(getattr(res, key)[:, 0])
        done += k
    series = {key: np.concatenate(parts[key]) for key in keys}
    tau = series["thrust"] if thrust else np.zeros(n_steps)
    mass = hull.mass_matrix(series["water_volume"])  # (n, dof, dof)
    force = hull.jet_force(tau)  # (n, dof)
    # a shrinking added mass: the momentum form d/dt[m_a v] puts -(d m_a/dt) v on the right
    rate = hull.added_mass_rate(series["water_volume"], series["flow"])  # (n, dof, dof)
    shape = bool(np.any(rate))
    if hull.dof == 1:  # plain floats: the same arithmetic without the cost of 1-vectors
        masses, forces = mass[:, 0, 0].tolist(), force[:, 0].tolist()
        rates = rate[:, 0, 0].tolist()
        v = float(u0)

        if shape:
            def accel(j, v):
                return (forces[j] + hull.drag(v) - rates[j] * v) / masses[j]
        else:
            def accel(j, v):
                return (forces[j] + hull.drag(v)) / masses[j]
    else:
        masses, forces = np.linalg.inv(mass), force
        v = np.zeros(hull.dof)
        v[0] = u0

        def accel(j, v):
            return masses[j] @ (forces[j] + hull.drag(v) - rate[j] @ v)

    q = 0.0 * v
    v_init = v
    qs = np.empty((n_steps,) + np.shape(v))
    vs = np.empty((n_steps,) + np.shape(v))
    h = dt
    for j in range(n_steps):
        # RK4 on (q, v) with the step's thrust and mass held constant.
        a1 = accel(j, v)
        v2 = v + 0.5 * h * a1
        a2 = accel(j, v2)
        v3 = v + 0.5 * h * a2
        a3 = accel(j, v3)
        v4 = v + h * a3
        a4 = accel(j, v4)
        q = q + h / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4)
        v = v + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        qs[j] = q
        vs[j] = v
    t = (np.arange(n_steps) + 1) * dt
    v0 = np.asarray(v_init, dtype=float)[None]
    v_mid = np.concatenate([v0, vs[:-1]]) * 0.5 + vs * 0.5
    drag = hull.drag(v_mid)
    if hull.dof != 1:  # the result follows the first coordinate
        qs, vs, drag = qs[:, 0], vs[:, 0], drag[:, 0]
    us = vs
    accel_u = np.diff(np.concatenate([[u0], us])) / dt
    # Energy of the surge coordinate, with the hull's own C_d and X_AM (for a hull of more
    # coordinates these are the first coordinate's figures; its balance is not closed by them).
    en = energy_model
    constants = en.EnergyConstants.from_prototype(
        p, **({"drag_constant": hull.drag_constant, "added_mass": hull.added_mass}
              if isinstance(hull, SurgeHull) else {}))
    # a shape-dependent added mass (docs/MODEL.md section 5a): m_a(V) in the kinetic energy and the
    # balance's +1/2 (dm_a/dt) U^2 (docs/ENERGY.md section 2); None for the constant X_AM
    shaped = isinstance(hull, SurgeHull) and hull.added_mass_law != "constant"
    m_a = hull.added_mass_matrix(series["water_volume"])[:, 0, 0] if shaped else None
    powers = en.step_powers(tau, series["flow"], series["water_volume"],
                            us, constants, u0=u0, added_mass=m_a,
                            added_mass_rate=rate[:, 0, 0] if shaped else None)
    motor = {}
    if act.loaded_speed == "motor":
        pw = act.loaded_speed_law.motor.powers(series["motor_speed"], series["crank_speed"])
        motor = {f"{k}_power": pw[k] for k in ("electrical", "mechanical", "resistive", "friction")}
        motor["motor_speed"] = series["motor_speed"]
    return ReferenceResult(
        t=t,
        x=qs,
        U=us,
        eps=series["eps"],
        thrust=tau,
        flow=series["flow"],
        water_volume=series["water_volume"],
        drag=drag,
        added_mass_force=-hull.added_mass_matrix(series["water_volume"])[:, 0, 0] * accel_u,
        crank_speed=series["crank_speed"],
        taut=series["taut"].astype(bool),
        pulses=int(act.pulses[0]),
        idle_time=float(act.idle_time[0]),
        dt=dt,
        jet_power=powers["jet"],
        useful_power=powers["useful"],
        drag_power=powers["drag"],
        mass_flux_power=powers["mass_flux"],
        kinetic_energy=powers["ke_total"],
        added_mass_flux_power=powers["added_mass_flux"] if shaped else None,
        kinetic_energy0=float(en.kinetic_energies(
            u0, water_volume0, dataclasses.replace(constants, added_mass=float(
                hull.added_mass_matrix(np.array([water_volume0]))[0, 0, 0])) if shaped else constants)["total"]),
        water_volume0=water_volume0,
        u0=float(u0),
        energy_constants=constants,
        eps_rate=series["eps_rate"],
        alpha=series["alpha"],
        hull=hull,
        **motor,
    )
