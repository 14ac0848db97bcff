"""Energy accounting of the vehicle model (paper eqs 9-13), numpy-vectorized over vehicles.

Everything here works on the per-step arrays the simulators already produce (the fields of
:class:`softjet_env.physics.actuator.IntervalResult` and of
:class:`softjet_env.physics.reference.ReferenceResult`): step-midpoint flow Q (m^3/s, outflow
positive), thrust tau (N) and water volume V (m^3), held over each physics step of ``dt``; and the
hull speed U (m/s) at the step ends, with the speed ``u0`` before the first step. Arrays are
``(n_steps,)`` for one vehicle or ``(n_steps, N)`` for N; per-vehicle constants broadcast.

Signs and conventions (docs/ENERGY.md):

* **Jet kinetic-energy flux** P_jet = 1/2 rho |Q| q^2 >= 0 with q = C_f Q / A_nz (eq 10): the power
  the actuator hands to the water it drives through the nozzle, counted positive in **both**
  directions. In expulsion (Q > 0) the crank pays it through the cable; in ingestion (Q < 0) the
  shell's elastic recoil pays it (the incoming jet's energy is lost inside the cavity).
* **Useful power** tau U (signed): the work rate of the jet force on the hull; negative in the
  ingestion phase, where eq 13's thrust points backward.
* **Drag power** P_D = k |U|^3 >= 0, k = 1/2 rho C_d A_ref (eq 9): dissipated.
* **Mass-flux term** -1/2 (dM/dt) U^2 = +1/2 rho Q U^2 (dM/dt = rho dV/dt = -rho Q, eq 5): with
  eq 9 as implemented, (M_th + rho V + X_AM) dU/dt = tau - D, the balance is
  tau U = d/dt(1/2 M U^2) - 1/2 (dM/dt) U^2 + D U. The term is the kinetic energy the water takes
  out of (or brings into) the hull's account as it leaves (enters) at the hull's speed; eq 9
  carries no momentum (dM/dt) U for it.

Steps are integrated as the simulators advance them: thrust, flow and mass held over a step, U
continuous, so step integrals use the trapezoid of the end speeds (the reference integrator's RK4
solves within each step the same held-force ODE; docs/ENERGY.md).
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ParameterError
from . import jet
from .constants import G_STANDARD, RHO_WATER
from .hull import SurgeHull
from .motor import ShellLoad

if TYPE_CHECKING:  # physics/ imports nothing of prototypes/ at run time
    from ..prototypes.prototype import Prototype


@dataclasses.dataclass(frozen=True)
class EnergyConstants:
    """The vehicle constants the accounting needs, SI; each a float or a per-vehicle array.

    ``mass`` M_th (kg), ``added_mass`` X_AM (kg), ``nozzle_area`` A_nz (m^2), ``c_f_out`` C_f1 and
    ``c_f_in`` C_f2 (-), ``drag_constant`` k = 1/2 rho C_d A_ref (kg/m), ``rho`` (kg/m^3).
    """

    mass: float | np.ndarray
    added_mass: float | np.ndarray
    nozzle_area: float | np.ndarray
    c_f_out: float | np.ndarray
    c_f_in: float | np.ndarray
    drag_constant: float | np.ndarray
    rho: float = RHO_WATER

    @classmethod
    def from_prototype(cls, p: Prototype, **overrides) -> EnergyConstants:
        """The prototype's constants (eq 9 and Tables 1-3); ``overrides`` replace any field."""
        values = dict(
            mass=p.mass,
            added_mass=p.added_mass,
            nozzle_area=p.nozzle_area,
            c_f_out=p.c_f_out,
            c_f_in=p.c_f_in,
            drag_constant=0.5 * RHO_WATER * p.c_d * p.a_ref,
            rho=RHO_WATER,
        )
        unknown = set(overrides) - set(values)
        if unknown:
            raise ParameterError(sorted(unknown)[0], f"not an energy constant; allowed: {', '.join(values)}")
        values.update(overrides)
        return cls(**values)


# -- instantaneous quantities ----------------------------------------------------------------
def nozzle_speed(flow, constants: EnergyConstants) -> np.ndarray:
    """Nozzle speed q = C_f Q / A_nz (m/s), eq 10; signed like Q, C_f1 out and C_f2 in (eq 11):
    physics/jet.py's formula."""
    return jet.nozzle_speed(flow, constants.nozzle_area, constants.c_f_out, constants.c_f_in)


def jet_power(flow, constants: EnergyConstants) -> np.ndarray:
    """Kinetic-energy flux of the jet 1/2 (rho |Q|) q^2 (W), >= 0 in both directions (eqs 10-11):
    physics/jet.py's formula."""
    return jet.jet_power(flow, constants.nozzle_area, constants.c_f_out, constants.c_f_in, constants.rho)


def jet_power_split(flow, constants: EnergyConstants) -> tuple[np.ndarray, np.ndarray]:
    """(expulsion, ingestion) parts of :func:`jet_power` (W), each >= 0."""
    flow = np.asarray(flow, dtype=float)
    p = jet_power(flow, constants)
    out = flow > 0.0
    return np.where(out, p, 0.0), np.where(out, 0.0, p)


def drag_power(speed, constants: EnergyConstants) -> np.ndarray:
    """Power dissipated by drag k |U|^3 (W), >= 0 (eq 9's drag times U)."""
    u = np.asarray(speed, dtype=float)
    return constants.drag_constant * np.abs(u) ** 3


def kinetic_energies(speed, water_volume, constants: EnergyConstants) -> dict[str, np.ndarray]:
    """Kinetic energies (J) at hull speed U: the body 1/2 M_th U^2, its added mass 1/2 X_AM U^2,
    the water it carries 1/2 rho V U^2, and their sum (eq 9's mass times U^2 / 2)."""
    u2 = np.asarray(speed, dtype=float) ** 2
    body = 0.5 * constants.mass * u2
    added = 0.5 * constants.added_mass * u2
    water = 0.5 * constants.rho * np.asarray(water_volume, dtype=float) * u2
    return {"body": body, "added_mass": added, "water": water, "total": body + added + water}


def froude_bound(speed, jet_speed) -> np.ndarray:
    """Froude efficiency 2 / (1 + q/U) (-) of an ideal steady jet of speed q at hull speed U.

    The upper bound of a jet that draws its water from the stream it moves through; 0 for U <= 0.
    """
    u = np.asarray(speed, dtype=float)
    q = np.asarray(jet_speed, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        eta = np.where(u > 0.0, 2.0 * u / (u + q), 0.0)
    return eta


# -- per-step series -------------------------------------------------------------------------
def _end_speeds(speed, u0, n_steps: int) -> tuple[np.ndarray, np.ndarray]:
    """(speed before, speed after) each step from the step-end speeds and the initial speed."""
    u = np.asarray(speed, dtype=float)
    if u.shape[0] != n_steps:
        raise ParameterError("U", f"needs one speed per step ({n_steps}), got {u.shape[0]}")
    first = np.broadcast_to(np.asarray(u0, dtype=float), u.shape[1:])[None, ...]
    before = np.concatenate([first, u[:-1]], axis=0)
    return before, u


def step_powers(thrust, flow, water_volume, speed, constants: EnergyConstants, *,
                u0=0.0, added_mass=None, added_mass_rate=None) -> dict[str, np.ndarray]:
    """Step-averaged powers (W) and step-end kinetic energies (J), arrays of the input's shape.

    ``thrust`` tau (N), ``flow`` Q (m^3/s) and ``water_volume`` V (m^3) are the step values held
    over each step; ``speed`` the hull speed U (m/s) at the step ends, ``u0`` before the first.
    Over a step U moves continuously, so speed averages are trapezoids of the end speeds:

    ``jet`` 1/2 rho |Q| q^2 (``jet_expulsion``, ``jet_ingestion``), ``useful`` tau U,
    ``drag`` k |U|^3, ``mass_flux`` +1/2 rho Q U^2 (= -1/2 dM/dt U^2), and the step-end
    ``ke_body``, ``ke_added_mass``, ``ke_water`` and ``ke_total``; ``added_mass_flux``
    +1/2 (dm_a/dt) U^2.

    A shape-dependent added mass (docs/MODEL.md section 5a) passes ``added_mass`` m_a(V) (kg) and
    ``added_mass_rate`` dm_a/dt (kg/s) per step (the input's shape): the kinetic energy then uses
    m_a(V) and the balance gains +1/2 (dm_a/dt) U^2 (docs/ENERGY.md section 2); default: the
    constant X_AM of ``constants``, no rate.
    """
    thrust = np.asarray(thrust, dtype=float)
    flow = np.asarray(flow, dtype=float)
    u_a, u_b = _end_speeds(speed, u0, thrust.shape[0])
    u_mean = 0.5 * (u_a + u_b)
    u2_mean = 0.5 * (u_a * u_a + u_b * u_b)
    out_p, in_p = jet_power_split(flow, constants)
    if added_mass is not None:
        constants = dataclasses.replace(constants, added_mass=np.asarray(added_mass, dtype=float))
    ke = kinetic_energies(u_b, water_volume, constants)
    rate = 0.0 if added_mass_rate is None else np.asarray(added_mass_rate, dtype=float)
    return {
        "jet": out_p + in_p,
        "jet_expulsion": out_p,
        "jet_ingestion": in_p,
        "useful": thrust * u_mean,
        "drag": 0.5 * (drag_power(u_a, constants) + drag_power(u_b, constants)),
        "mass_flux": 0.5 * constants.rho * flow * u2_mean,
        "ke_body": ke["body"],
        "ke_added_mass": ke["added_mass"],
        "ke_water": ke["water"],
        "ke_total": ke["total"],
        "added_mass_flux": 0.5 * rate * u2_mean * np.ones_like(u2_mean),
    }


@dataclasses.dataclass(frozen=True)
class EnergyBalance:
    """Energies (J) over a run; arrays of shape (N,) for N vehicles, floats for one.

    ``jet_work`` int tau U dt, ``kinetic_energy_change`` Delta(1/2 M U^2), ``drag_energy``
    int D U dt, ``mass_flux_energy`` int -1/2 (dM/dt) U^2 dt (the water's), ``added_mass_flux_energy``
    int 1/2 (dm_a/dt) U^2 dt (a shape-dependent added mass); the balance (docs/ENERGY.md) is
    jet_work = kinetic_energy_change + drag_energy + mass_flux_energy + added_mass_flux_energy, and
    ``residual`` is
    jet_work minus that right-hand side.
    """

    jet_work: np.ndarray
    kinetic_energy_change: np.ndarray
    drag_energy: np.ndarray
    mass_flux_energy: np.ndarray
    #: int 1/2 (dm_a/dt) U^2 dt (J): the shape-dependent added mass's term, 0 for a constant X_AM
    added_mass_flux_energy: np.ndarray | float = 0.0

    @property
    def residual(self) -> np.ndarray:
        return self.jet_work - (self.kinetic_energy_change + self.drag_energy + self.mass_flux_energy
                                + self.added_mass_flux_energy)

    @property
    def relative_residual(self) -> np.ndarray:
        """|residual| / |jet_work|."""
        return np.abs(self.residual) / np.abs(self.jet_work)


def energy_balance(thrust, flow, water_volume, speed, dt: float, constants: EnergyConstants, *,
                   u0=0.0, water_volume0=None, added_mass=None, added_mass_rate=None,
                   added_mass0=None) -> EnergyBalance:
    """The kinetic-energy balance of eq 9 over a run (see :class:`EnergyBalance`).

    The initial kinetic energy uses ``water_volume0`` (m^3; default: the first step's V) with
    ``u0``; the final one the last step's V with the last speed. A shape-dependent added mass:
    ``added_mass`` and ``added_mass_rate`` per step as :func:`step_powers`, ``added_mass0`` (kg)
    the added mass before the first step (default the first step's).
    """
    dt = _positive_dt(dt)
    p = step_powers(thrust, flow, water_volume, speed, constants, u0=u0, added_mass=added_mass,
                    added_mass_rate=added_mass_rate)
    v = np.asarray(water_volume, dtype=float)
    v0 = v[0] if water_volume0 is None else np.asarray(water_volume0, dtype=float)
    c0 = constants
    if added_mass is not None:
        a0 = np.asarray(added_mass, dtype=float)[0] if added_mass0 is None else added_mass0
        c0 = dataclasses.replace(constants, added_mass=np.asarray(a0, dtype=float))
    ke0 = kinetic_energies(np.broadcast_to(np.asarray(u0, dtype=float), v[0].shape), v0, c0)["total"]
    return EnergyBalance(
        jet_work=p["useful"].sum(axis=0) * dt,
        kinetic_energy_change=p["ke_total"][-1] - ke0,
        drag_energy=p["drag"].sum(axis=0) * dt,
        mass_flux_energy=p["mass_flux"].sum(axis=0) * dt,
        added_mass_flux_energy=p["added_mass_flux"].sum(axis=0) * dt,
    )


# -- window and episode figures --------------------------------------------------------------
def cost_of_transport(energy, mass, distance) -> np.ndarray:
    """Cost of transport E / (m d) (J per kg per m); NaN-free: a distance <= 0 gives inf."""
    e = np.asarray(energy, dtype=float)
    d = np.asarray(distance, dtype=float) * np.asarray(mass, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(d > 0.0, e / np.where(d > 0.0, d, 1.0), np.inf)


def propulsive_efficiency(useful_work, jet_energy, distance) -> np.ndarray:
    """Efficiency of forward propulsion int tau U dt / int P_jet dt (-) over a window.

    ``useful_work`` (J), ``jet_energy`` (J), ``distance`` the window's net distance (m, +x the
    direction the expulsion thrust pushes). A window without net forward travel (distance <= 0)
    has transported nothing, so its efficiency is 0, as its cost of transport is inf: moving
    backward, the backward thrust of the ingestion times the backward speed is positive work,
    which is not propulsion (docs/ENERGY.md section 3). 0 without jet energy; never NaN.
    """
    w = np.asarray(useful_work, dtype=float)
    e = np.asarray(jet_energy, dtype=float)
    d = np.asarray(distance, dtype=float)
    ok = (e > 0.0) & (d > 0.0)
    return np.where(ok, w / np.where(ok, e, 1.0), 0.0)


def finite_or_none(value):
    """A float (or list of floats) ready for JSON: non-finite entries (a cost of transport at zero
    distance, an energy per pulse without a pulse) become None."""
    a = np.asarray(value, dtype=float)
    if a.ndim == 0:
        return float(a) if np.isfinite(a) else None
    return [float(x) if np.isfinite(x) else None for x in a.ravel()]


def dimensionless_cost(power, mass, speed, g: float = G_STANDARD) -> np.ndarray:
    """Dimensionless cost of transport P / (m g U) (-), i.e. the cost of transport over g."""
    return cost_of_transport(power, np.asarray(mass, dtype=float) * g, speed)


def cycle_starts(flow) -> np.ndarray:
    """Step indices where the flow turns to expulsion (Q <= 0 before, Q > 0 now), axis 0.

    For one vehicle ``(n_steps,)``; the start of each pulse's expulsion phase.
    """
    flow = np.asarray(flow, dtype=float)
    if flow.ndim != 1:
        raise ParameterError("flow", f"cycle_starts takes one vehicle's flow (n_steps,), got shape {flow.shape}")
    out = flow > 0.0
    return np.nonzero(out[1:] & ~out[:-1])[0] + 1


def steady_cycles(flow, start: int | None = None) -> tuple[int, int] | None:
    """Step range ``(i0, i1)`` of the whole cycles (expulsion start to expulsion start) that begin
    at or after step ``start`` (default: half the run, past the spin-up); None with fewer than two
    expulsion starts there. Figures over ``flow[i0:i1]`` hold as many ingestions as expulsions."""
    flow = np.asarray(flow, dtype=float)
    starts = cycle_starts(flow)
    starts = starts[starts >= (flow.size // 2 if start is None else int(start))]
    if starts.size < 2:
        return None
    return int(starts[0]), int(starts[-1])


@dataclasses.dataclass(frozen=True)
class WindowEnergy:
    """Energy figures of a window of steps (one vehicle: floats; N vehicles: arrays (N,)).

    ``duration`` (s), ``distance`` (m), ``mean_speed`` (m/s), ``jet_energy`` (J, both phases) and
    its ``expulsion_energy`` / ``ingestion_energy``, ``useful_work`` int tau U dt (J),
    ``drag_energy`` (J), ``pulses``; ``mean_expulsion_jet_speed`` (m/s) is the mass-flow-weighted
    nozzle speed over the outflow, int Q q dt / int Q dt.
    """

    duration: float
    distance: np.ndarray
    jet_energy: np.ndarray
    expulsion_energy: np.ndarray
    ingestion_energy: np.ndarray
    useful_work: np.ndarray
    drag_energy: np.ndarray
    mean_expulsion_jet_speed: np.ndarray
    pulses: np.ndarray | float

    @property
    def mean_speed(self) -> np.ndarray:
        return self.distance / self.duration

    @property
    def propulsive_efficiency(self) -> np.ndarray:
        """Useful work of the jet force over the jet's kinetic energy, int tau U / int P_jet (-);
        0 over a window without net forward travel (:func:`propulsive_efficiency`).

        The whole-cycle efficiency of the jet over whole pulses (docs/ENERGY.md section 3).
        """
        return propulsive_efficiency(self.useful_work, self.jet_energy, self.distance)

    @property
    def froude_bound(self) -> np.ndarray:
        """2 / (1 + q/U) at the window's mean speed and mean expulsion jet speed."""
        return froude_bound(self.mean_speed, self.mean_expulsion_jet_speed)

    @property
    def energy_per_pulse(self) -> np.ndarray:
        """Jet energy per pulse (J); inf without a pulse."""
        n = np.asarray(self.pulses, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(n > 0, self.jet_energy / np.where(n > 0, n, 1.0), np.inf)

    def cost_of_transport(self, mass, energy=None) -> np.ndarray:
        """(J/kg/m) of ``energy`` (default: the jet energy) over the window's distance."""
        return cost_of_transport(self.jet_energy if energy is None else energy, mass, self.distance)

    def dimensionless_cost(self, mass, energy=None) -> np.ndarray:
        """P / (m g U) with P = energy / duration and U the mean speed."""
        e = self.jet_energy if energy is None else np.asarray(energy, dtype=float)
        return dimensionless_cost(e / self.duration, mass, self.mean_speed)

    def to_dict(self, mass=None) -> dict:
        d = {
            "duration_s": self.duration,
            "distance_m": self.distance,
            "mean_speed_m_per_s": self.mean_speed,
            "jet_energy_J": self.jet_energy,
            "expulsion_energy_J": self.expulsion_energy,
            "ingestion_energy_J": self.ingestion_energy,
            "useful_work_J": self.useful_work,
            "drag_energy_J": self.drag_energy,
            "pulses": self.pulses,
            "energy_per_pulse_J": self.energy_per_pulse,
            "propulsive_efficiency": self.propulsive_efficiency,
            "mean_expulsion_jet_speed_m_per_s": self.mean_expulsion_jet_speed,
            "froude_bound": self.froude_bound,
        }
        if mass is not None:
            d["cost_of_transport_J_per_kg_m"] = self.cost_of_transport(mass)
            d["dimensionless_cost"] = self.dimensionless_cost(mass)
        # JSON-ready: plain floats and lists, non-finite values (no pulse, no distance) as None.
        return {k: finite_or_none(v) for k, v in d.items()}


def window_energy(thrust, flow, water_volume, speed, dt: float, constants: EnergyConstants, *,
                  u0=0.0, pulses=None) -> WindowEnergy:
    """Energy figures (:class:`WindowEnergy`) of the steps given (a window or a whole episode).

    Inputs as :func:`step_powers`; ``pulses`` is the number of pulses in the window (default: the
    flow's expulsion starts, counted with :func:`cycle_starts` per vehicle, plus one if the window
    opens in expulsion).
    """
    dt = _positive_dt(dt)
    p = step_powers(thrust, flow, water_volume, speed, constants, u0=u0)
    flow = np.asarray(flow, dtype=float)
    u_a, u_b = _end_speeds(speed, u0, flow.shape[0])
    distance = (0.5 * (u_a + u_b)).sum(axis=0) * dt
    q = nozzle_speed(flow, constants)
    out = np.where(flow > 0.0, flow, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        vol = out.sum(axis=0)
        q_mean = np.where(vol > 0.0, (out * q).sum(axis=0) / np.where(vol > 0.0, vol, 1.0), 0.0)
    if pulses is None:
        pos = flow > 0.0
        pulses = (pos[1:] & ~pos[:-1]).sum(axis=0) + pos[0]
    return WindowEnergy(
        duration=flow.shape[0] * dt,
        distance=distance,
        jet_energy=p["jet"].sum(axis=0) * dt,
        expulsion_energy=p["jet_expulsion"].sum(axis=0) * dt,
        ingestion_energy=p["jet_ingestion"].sum(axis=0) * dt,
        useful_work=p["useful"].sum(axis=0) * dt,
        drag_energy=p["drag"].sum(axis=0) * dt,
        mean_expulsion_jet_speed=q_mean,
        pulses=pulses,
    )


# -- reward helper for an efficient-cruise task ----------------------------------------------
def efficient_cruise_reward(speed, power, dt: float, *, u0=0.0, mode: str = "speed_minus_power",
                            power_price: float = 1.0, energy_floor: float = 1e-3) -> np.ndarray:
    """Reward of one control interval from its per-step arrays, for an ``efficient_cruise`` task.

    ``speed`` U (m/s) at the step ends (``u0`` before the first step), ``power`` the spent power
    held over each step (W; e.g. :func:`jet_power` or a motor's electrical power), axis 0 the
    steps of the interval. With the interval's distance d = int U dt (trapezoid) and energy
    E = int P dt:

    * ``"speed_minus_power"``: r = d / T - ``power_price`` E / T (m/s), the mean speed minus a
      price on the mean power; ``power_price`` in (m/s) per W.
    * ``"distance_per_joule"``: r = d / (E + ``energy_floor``) (m/J); the floor (J) keeps an idle
      interval finite.

    Returns one reward per vehicle (a float array of shape (N,), or 0-d for one vehicle).
    """
    dt = _positive_dt(dt)
    power = np.asarray(power, dtype=float)
    u_a, u_b = _end_speeds(speed, u0, power.shape[0])
    duration = power.shape[0] * dt
    distance = (0.5 * (u_a + u_b)).sum(axis=0) * dt
    energy = power.sum(axis=0) * dt
    return cruise_reward(distance, energy, duration, mode=mode, power_price=power_price, energy_floor=energy_floor)


def cruise_reward(distance, energy, duration: float, *, mode: str = "speed_minus_power",
                  power_price: float = 1.0, energy_floor: float = 1e-3):
    """The rule of :func:`efficient_cruise_reward` on an interval's distance d (m), spent energy E
    (J) and duration T (s), per vehicle: (d - ``power_price`` E) / T (m/s) or d / (E + ``energy_floor``)
    (m/J). For callers that measure d otherwise (SoftJet3D-v0: along the initial heading)."""
    distance = np.asarray(distance, dtype=float)
    energy = np.asarray(energy, dtype=float)
    if mode == "speed_minus_power":
        if not (math.isfinite(power_price) and power_price >= 0.0):
            raise ParameterError("power_price", f"must be a finite number >= 0 (m/s per W), got {power_price!r}")
        return (distance - power_price * energy) / duration
    if mode == "distance_per_joule":
        if not (math.isfinite(energy_floor) and energy_floor > 0.0):
            raise ParameterError("energy_floor", f"must be a finite number > 0 J, got {energy_floor!r}")
        return distance / (energy + energy_floor)
    raise ParameterError("mode", f"must be 'speed_minus_power' or 'distance_per_joule', got {mode!r}")


def _positive_dt(dt) -> float:
    dt = float(dt)
    if not (dt > 0.0 and math.isfinite(dt)):
        raise ParameterError("dt", f"must be a finite number > 0 s, got {dt!r}")
    return dt


__all__ = [
    "ACCOUNT_TERMS",
    "EnergyAccount",
    "G_STANDARD",
    "RunSeries",
    "account",
    "contraction_ends",
    "crank_series",
    "cycle_account",
    "cruise_reward",
    "interval_accounts",
    "EnergyBalance",
    "EnergyConstants",
    "WindowEnergy",
    "cost_of_transport",
    "cycle_starts",
    "dimensionless_cost",
    "drag_power",
    "efficient_cruise_reward",
    "energy_balance",
    "finite_or_none",
    "froude_bound",
    "jet_power",
    "jet_power_split",
    "kinetic_energies",
    "nozzle_speed",
    "propulsive_efficiency",
    "steady_cycles",
    "step_powers",
    "window_energy",
]


# -- the whole account: battery to wake (docs/ENERGY.md section 8) -------------------------------
@dataclasses.dataclass
class RunSeries:
    """One vehicle's per-step series of a run, SI, the input of :func:`account`.

    Step quantities are the actuator's step-midpoint samples (physics/actuator.py
    ``IntervalResult``), held over each step of ``dt`` (s): ``eps`` (m), ``eps_rate`` (m/s),
    ``alpha`` (rad), ``crank_speed`` (rad/s), ``taut`` (bool), ``flow`` Q (m^3/s), ``thrust``
    (N), ``water_volume`` (m^3); ``speed`` U (m/s) at the step ends, ``u0`` before the first step,
    ``water_volume0`` (m^3, default the first step's). The drive, W per step: ``shaft_power`` the
    mechanical power the drive delivers to the crank (None: an ideal crank that turns at the
    imposed speed and delivers whatever the cable asks, the ``"ratio"`` and ``"drop"`` readings),
    ``electrical_power`` V i, ``resistive_power`` R i^2, ``friction_power`` b (G omega)^2 (the
    motor reading; None otherwise).
    """

    dt: float
    eps: np.ndarray
    eps_rate: np.ndarray
    alpha: np.ndarray
    crank_speed: np.ndarray
    taut: np.ndarray
    flow: np.ndarray
    thrust: np.ndarray
    water_volume: np.ndarray
    speed: np.ndarray
    u0: float = 0.0
    water_volume0: float | None = None
    shaft_power: np.ndarray | None = None
    electrical_power: np.ndarray | None = None
    resistive_power: np.ndarray | None = None
    friction_power: np.ndarray | None = None
    #: a 6-DOF hull's own per-step terms (sim/energy_runs.py ``free_hull_powers``: ``useful``,
    #: ``drag``, ``other``, ``rate`` (W), ``ke_a``, ``ke_b``, ``jump`` (J)); None: the surge hull's
    hull_powers: dict | None = None

    @property
    def n_steps(self) -> int:
        return int(np.shape(self.flow)[0])

    @classmethod
    def from_intervals(cls, results, *, u0: float = 0.0, water_volume0: float | None = None,
                       motor=None, vehicle: int = 0) -> RunSeries:
        """The series of vehicle ``vehicle`` from a run's consecutive ``IntervalResult``s (each
        with ``hull_speed`` filled by the simulator; None: the hull at rest). ``motor`` (a
        physics/motor.py ``DCMotor``) gives the drive's powers from each step's free motor speed
        and crank speed (``loaded_speed="motor"``); None: an ideal crank."""
        results = list(results)
        if not results:
            raise ParameterError("results", "needs at least one control interval")

        def cat(key):
            return np.concatenate([np.asarray(getattr(r, key))[:, vehicle] for r in results])

        flow = cat("flow")
        speed = (np.concatenate([np.asarray(r.hull_speed)[:, vehicle] for r in results])
                 if all(r.hull_speed is not None for r in results) else np.zeros_like(flow))
        series = cls(dt=float(results[0].dt), eps=cat("eps"), eps_rate=cat("eps_rate"), alpha=cat("alpha"),
                     crank_speed=cat("crank_speed"), taut=cat("taut").astype(bool), flow=flow,
                     thrust=cat("thrust"), water_volume=cat("water_volume"), speed=speed, u0=float(u0),
                     water_volume0=water_volume0)
        if motor is not None:
            series.set_motor(motor, cat("motor_speed"))
        return series

    def set_motor(self, motor, motor_speed) -> None:
        """Fill the drive's powers from ``motor`` (``DCMotor``) at the free motor speeds
        ``motor_speed`` (rad/s, per step) and the series' crank speeds (its torque-speed line)."""
        pw = motor.powers(np.asarray(motor_speed, dtype=float), self.crank_speed)
        self.shaft_power = pw["mechanical"]
        self.electrical_power = pw["electrical"]
        self.resistive_power = pw["resistive"]
        self.friction_power = pw["friction"]


def crank_series(run, load) -> RunSeries:
    """:func:`~.motor.simulate_crank`'s run (a ``CrankRun``, no hull) as a :class:`RunSeries`.

    The shell's rate is its kinematics: s(alpha) omega while the cable is taut (eps = eps_c),
    the refill law's -2 sqrt(V_e (eps_max - eps)) while it is slack (simulate_crank releases
    always from eps_max); Q = dV'(eps) eps_rate (eq 5); the hull stays at rest. The drive: the
    run's mechanical power (its torque times its crank speed) and, under the motor law, its
    electrical, resistive and friction powers.
    """
    eps = np.asarray(run.eps, dtype=float)
    taut = np.asarray(run.taut, dtype=bool)
    s = load.crank_profile(run.alpha)[1]
    rate = np.where(taut, s * run.crank_speed, load.refill_rate(eps) * (eps > 0.0))
    flow = load.dv(eps) * rate
    p = load.prototype
    has_motor = bool(np.any(run.electrical))
    return RunSeries(dt=float(run.dt), eps=eps, eps_rate=rate, alpha=np.asarray(run.alpha, dtype=float),
                     crank_speed=np.asarray(run.crank_speed, dtype=float), taut=taut, flow=flow,
                     thrust=np.zeros_like(eps), water_volume=np.asarray(p.water_volume(eps), dtype=float),
                     speed=np.zeros_like(eps), shaft_power=np.asarray(run.mechanical, dtype=float),
                     electrical_power=run.electrical if has_motor else None,
                     resistive_power=run.resistive if has_motor else None,
                     friction_power=run.friction if has_motor else None)


#: The account's terms (J), in the order of docs/ENERGY.md section 8's chain.
ACCOUNT_TERMS = (
    "input", "electrical", "winding_loss", "friction_loss", "shaft_work", "drive_mismatch", "cable_work",
    "constraint_work_slack", "constraint_work_taut", "impulsive_work", "elastic_change", "event_sampling",
    "pressure_work",
    "column_change", "nozzle_loss", "jet_out", "jet_in", "useful_work", "wake", "kinetic_body",
    "kinetic_water", "kinetic_added", "drag", "mass_flux", "added_mass_flux", "other_hull",
)


@dataclasses.dataclass(frozen=True)
class EnergyAccount:
    """Every energy (J) of a window of steps, from the battery to the wake (docs/ENERGY.md
    section 8). One vehicle, floats. The chain, each line an equation of the model:

    * motor: ``electrical`` = ``winding_loss`` + ``friction_loss`` + ``shaft_work``
    * drive: ``shaft_work`` = ``cable_work`` + ``drive_mismatch``
    * wall: ``cable_work`` + ``constraint_work`` = ``elastic_change`` + ``event_sampling`` +
      ``pressure_work``
    * water: ``pressure_work`` + ``impulsive_work`` = ``jet_out`` + ``jet_in`` + ``column_change``
      + ``nozzle_loss``
    * jet: ``jet_out`` + ``jet_in`` = ``useful_work`` + ``wake``
    * hull: ``useful_work`` = ``kinetic_body`` + ``kinetic_water`` + ``kinetic_added`` (their
      changes) + ``drag`` + ``mass_flux`` + ``added_mass_flux``

    ``input`` is ``electrical`` under the motor reading, else ``shaft_work`` (an ideal crank:
    ``shaft_work`` = ``cable_work``). The model-defect terms, energy the paper's kinematics
    supplies (> 0) or absorbs (< 0) that no force of the model does: ``constraint_work_slack``
    (the wall's imposed motion with the cable slack, against the force model's F = 0),
    ``constraint_work_taut`` (the "cannot push" phase: the shell follows the crank while the force
    model would need a pushing cable), ``impulsive_work`` (the flow's jumps, the water column's
    kinetic energy changed in no time), and ``drive_mismatch`` (shaft work not passed to the
    cable: the motor reading's constant half-turn speed). ``event_sampling`` is the simulators' own
    discretisation at the crank events (the step's held midpoint rate against the shell's continuous
    contraction, O(dt), docs/MODEL.md section 3). ``residual`` is what no term holds.
    """

    input: float
    electrical: float
    winding_loss: float
    friction_loss: float
    shaft_work: float
    drive_mismatch: float
    cable_work: float
    constraint_work_slack: float
    constraint_work_taut: float
    impulsive_work: float
    elastic_change: float
    event_sampling: float
    pressure_work: float
    column_change: float
    nozzle_loss: float
    jet_out: float
    jet_in: float
    useful_work: float
    wake: float
    kinetic_body: float
    kinetic_water: float
    kinetic_added: float
    drag: float
    mass_flux: float
    added_mass_flux: float
    #: a 6-DOF hull only: minus the work of gravity, buoyancy and the Coriolis and gyroscopic terms
    other_hull: float = 0.0
    duration: float = 0.0
    cycles: int = 0

    @property
    def constraint_work(self) -> float:
        return self.constraint_work_slack + self.constraint_work_taut

    @property
    def model_defect(self) -> float:
        """The model-defect terms as sinks (J): drive_mismatch - constraint_work - impulsive_work."""
        return self.drive_mismatch - self.constraint_work - self.impulsive_work

    @property
    def sinks(self) -> dict[str, float]:
        """Where the input goes (J): every term of the summed chain, as sinks (they add to ``input``
        up to :attr:`residual`); the model defects enter with their sign as sinks."""
        return {
            "winding_loss": self.winding_loss, "friction_loss": self.friction_loss,
            "drive_mismatch": self.drive_mismatch, "constraint_work": -self.constraint_work,
            "impulsive_work": -self.impulsive_work, "elastic_change": self.elastic_change,
            "event_sampling": self.event_sampling,
            "column_change": self.column_change, "nozzle_loss": self.nozzle_loss, "wake": self.wake,
            "kinetic_change": self.kinetic_body + self.kinetic_water + self.kinetic_added,
            "drag": self.drag, "mass_flux": self.mass_flux, "added_mass_flux": self.added_mass_flux,
            "other_hull": self.other_hull,
        }

    @property
    def links(self) -> dict[str, float]:
        """Each equation's own residual (J): motor, drive, wall, water, hull (the jet line is the
        definition of ``wake``)."""
        ke = self.kinetic_body + self.kinetic_water + self.kinetic_added
        return {
            "motor": (self.electrical - self.winding_loss - self.friction_loss - self.shaft_work
                      if self.electrical else 0.0),
            "drive": self.shaft_work - self.cable_work - self.drive_mismatch,
            "wall": (self.cable_work + self.constraint_work - self.elastic_change - self.event_sampling
                     - self.pressure_work),
            "water": (self.pressure_work + self.impulsive_work - self.jet_out - self.jet_in
                      - self.column_change - self.nozzle_loss),
            "hull": self.useful_work - ke - self.drag - self.mass_flux - self.added_mass_flux - self.other_hull,
        }

    @property
    def residual(self) -> float:
        """input minus every sink (J): the sum of :attr:`links`."""
        return self.input - sum(self.sinks.values())

    @property
    def relative_residual(self) -> float:
        """|residual| / |input| (-)."""
        return abs(self.residual) / abs(self.input) if self.input else math.inf

    @property
    def gross_input(self) -> float:
        """Energy entering the account from any source (J): the input plus what the model defects
        inject (positive constraint or impulsive work, a negative drive mismatch). Under the kinematic
        readings at fast cranks the flow's jumps inject several times the shaft work."""
        injected = (max(self.constraint_work_slack, 0.0) + max(self.constraint_work_taut, 0.0)
                    + max(self.impulsive_work, 0.0) + max(-self.drive_mismatch, 0.0))
        return abs(self.input) + injected

    def to_dict(self) -> dict:
        """JSON-ready: every term (J), the links, the residual and its relative size."""
        d = {f"{k}_J": float(getattr(self, k)) for k in ACCOUNT_TERMS}
        d.update({"duration_s": self.duration, "cycles": self.cycles,
                  "model_defect_J": self.model_defect, "residual_J": self.residual,
                  "relative_residual": finite_or_none(self.relative_residual),
                  "gross_input_J": self.gross_input,
                  "gross_relative_residual": abs(self.residual) / self.gross_input if self.gross_input else None})
        d["links_J"] = {k: float(v) for k, v in self.links.items()}
        return d


def _crank_acceleration(w, taut, dt) -> np.ndarray:
    """d omega/dt (rad/s^2) per step by central differences where the crank speed is smooth (both
    neighbours taut like the step, no jump), one-sided at a run's ends, 0 at a jump of the speed
    (a mode change: its energy is the flow's jump, :func:`account`'s impulsive work)."""
    w = np.asarray(w, dtype=float)
    n = w.size
    out = np.zeros(n)
    if n < 3:
        return out
    d = np.diff(w)
    small = np.abs(d) <= 2e-3 * np.maximum(np.abs(w[1:]), np.abs(w[:-1])) + 1e-12
    same = taut[1:] == taut[:-1]
    ok = small & same  # a smooth link between steps j and j+1
    both = ok[1:] & ok[:-1]
    out[1:-1] = np.where(both, (w[2:] - w[:-2]) / (2.0 * dt), 0.0)
    return out


def _step_boundaries(eps, rate, acc, dt) -> np.ndarray:
    """The contraction (m) at the n + 1 boundaries of n steps from their midpoint samples: each
    side's second-order extrapolation (eps +- rate dt/2 + acc dt^2/8); where the two disagree the
    rate jumped between the midpoints (a crank event), and the boundary takes the side the event
    has not reached yet, the event's time from the crossing of the two sides' lines. The window's
    ends come from its first and last steps. Returns (boundaries (n + 1,), the event steps (n,) bool:
    those next to a boundary where the sides disagree)."""
    half = 0.5 * dt
    after = eps + rate * half + acc * half * half / 2.0  # the end of each step, from its midpoint
    before = eps - rate * half + acc * half * half / 2.0  # its start
    left, right = after[:-1], before[1:]
    agree = np.abs(left - right) <= 4.0 * np.abs(acc[:-1] - acc[1:]) * half * half + 1e-12
    d_rate = rate[:-1] - rate[1:]
    with np.errstate(divide="ignore", invalid="ignore"):
        tau = np.where(d_rate != 0.0, (eps[1:] - eps[:-1] - rate[1:] * dt) / d_rate, half)
    inner = np.where(agree, 0.5 * (left + right), np.where(tau > half, left, right))
    event = np.zeros(eps.size, dtype=bool)  # the steps on either side of a disagreeing boundary
    event[:-1] |= ~agree
    event[1:] |= ~agree
    return np.concatenate([before[:1], inner, after[-1:]]), event


def contraction_ends(run: RunSeries, load) -> np.ndarray:
    """Steps where a contraction has just ended: alpha crossed pi with the shell at eps_max
    (within 0.1 %). The flow is smooth there (eps_rate = 0 on both sides, Q = 0), so the stores
    are read without a jump: :func:`cycle_account`'s cycle boundaries."""
    a = np.asarray(run.alpha, dtype=float)
    crossed = (a[1:] >= math.pi) & (a[:-1] < math.pi)
    full = np.asarray(run.eps, dtype=float)[1:] >= 0.999 * load.top
    return np.nonzero(crossed & full)[0] + 1


def account(prototype, run: RunSeries, *, hull=None, load=None, start: int = 0,
            stop: int | None = None) -> EnergyAccount:
    """The energy account (:class:`EnergyAccount`) of steps ``start:stop`` of ``run``.

    ``prototype`` gives the shell's force model (physics/motor.py ``ShellLoad``: elastic force F_e,
    cavity pressure p = 1/2 rho q|q| + rho L_eff dq/dt); ``load`` overrides it (e.g. per-vehicle
    C_s, V_e); ``hull`` the hull's mass, added mass and drag (default the prototype's
    ``SurgeHull``; its ``added_mass_law`` "shape" adds the added-mass terms). A control interval,
    a cycle or a run: any window. Derivation: docs/ENERGY.md section 8.
    """
    load = ShellLoad(prototype) if load is None else load
    hull = SurgeHull.from_prototype(prototype) if hull is None else hull
    dt = _positive_dt(run.dt)
    n = run.n_steps
    stop = n if stop is None else int(stop)
    start = int(start)
    if not (0 <= start < stop <= n):
        raise ParameterError("start", f"window {start}:{stop} must lie in 0:{n} with start < stop")
    sl = slice(start, stop)
    eps, rate = np.asarray(run.eps, dtype=float), np.asarray(run.eps_rate, dtype=float)
    taut = np.asarray(run.taut, dtype=bool)
    w = np.asarray(run.crank_speed, dtype=float)
    _, s, s2 = load.crank_profile(run.alpha)
    wdot = _crank_acceleration(w, taut, dt)
    # the shell's acceleration from its kinematics: the crank's profile while taut, the refill law
    # eps_r - V_e (t - t_r)^2 while slack (0 once refilled)
    acc = np.where(taut, s2 * w * w + s * wdot, np.where(eps > 0.0, -2.0 * load.v_e, 0.0))
    rho, a_nz = load.rho, prototype.nozzle_area
    flow = np.asarray(run.flow, dtype=float)
    c_f = np.where(flow > 0.0, prototype.c_f_out, prototype.c_f_in)
    d1, d2 = load.dv(eps), load.d2v(eps)
    pressure = load.pressure(eps, rate, acc)
    f_req = load.elastic_force(eps) + d1 * pressure  # the force the imposed motion needs (N)
    tension = np.where(taut & (f_req > 0.0), f_req, 0.0)  # a cable pulls only
    p_req, p_cable = f_req * rate, tension * rate
    q = c_f * flow / a_nz
    jet_p = 0.5 * rho * np.abs(flow) * q * q
    flow_rate = d2 * rate * rate + d1 * acc  # dQ/dt from the kinematics

    def col(Q):
        return 0.5 * rho * load.l_eff * np.where(Q > 0.0, prototype.c_f_out, prototype.c_f_in) * Q * Q / a_nz

    # the flow on either side of each step boundary inside the window (step midpoint +- dt/2)
    q_after = flow[sl] + 0.5 * dt * flow_rate[sl]
    q_before = flow[sl] - 0.5 * dt * flow_rate[sl]
    impulsive = float(np.sum(col(q_before[1:]) - col(q_after[:-1])))
    bounds, event = _step_boundaries(eps[sl], rate[sl], acc[sl], dt)
    e_bounds = load.elastic_energy(bounds)
    # the simulators hold each step's midpoint rate over the step: in the two steps around a crank
    # event (a jump of the rate) F_e eps_rate dt is not the elastic store's change over the step;
    # elsewhere the difference is the midpoint rule's O(dt^2), left in the residual
    sampling = float(np.sum(np.where(event, load.elastic_force(eps[sl]) * rate[sl] * dt - np.diff(e_bounds), 0.0)))
    # the hull: U continuous (trapezoid of the end speeds), thrust, flow and masses held per step
    u = np.asarray(run.speed, dtype=float)
    u_a = np.concatenate([[run.u0], u[:-1]])[sl]
    u_b = u[sl]
    u_mean, u2_mean = 0.5 * (u_a + u_b), 0.5 * (u_a * u_a + u_b * u_b)
    vol = np.asarray(run.water_volume, dtype=float)
    v0 = (vol[0] if run.water_volume0 is None else float(run.water_volume0)) if start == 0 else vol[start - 1]
    m_a = hull.added_mass_matrix(np.array([v0, vol[stop - 1]]))[:, 0, 0]
    am_rate = hull.added_mass_rate(vol[sl], flow[sl])[:, 0, 0]
    ua, ub = float(u_a[0]), float(u_b[-1])
    out = flow[sl] > 0.0
    shaft = (float(np.sum(p_cable[sl]) * dt) if run.shaft_power is None
             else float(np.sum(np.asarray(run.shaft_power)[sl]) * dt))
    cable = float(np.sum(p_cable[sl]) * dt)

    def total(x):
        return 0.0 if x is None else float(np.sum(np.asarray(x)[sl]) * dt)

    electrical = total(run.electrical_power)
    jet_out = float(np.sum(np.where(out, jet_p[sl], 0.0)) * dt)
    jet_in = float(np.sum(np.where(out, 0.0, jet_p[sl])) * dt)
    useful = float(np.sum(np.asarray(run.thrust)[sl] * u_mean) * dt)
    drag = float(np.sum(0.5 * hull.drag_constant * (np.abs(u_a) ** 3 + np.abs(u_b) ** 3)) * dt)
    slack_k = float(np.sum(np.where(taut, 0.0, p_req - p_cable)[sl]) * dt)
    taut_k = float(np.sum(np.where(taut, p_req - p_cable, 0.0)[sl]) * dt)
    bernoulli = 0.5 * rho * q * np.abs(q) * flow  # the steady part of p Q
    hull_terms = dict(
        useful_work=useful, drag=drag,
        kinetic_body=0.5 * hull.mass * (ub * ub - ua * ua),
        kinetic_water=0.5 * rho * (vol[stop - 1] * ub * ub - v0 * ua * ua),
        kinetic_added=0.5 * float(m_a[1] * ub * ub - m_a[0] * ua * ua),
        mass_flux=float(np.sum(0.5 * rho * flow[sl] * u2_mean) * dt),
        added_mass_flux=float(np.sum(0.5 * am_rate * u2_mean) * dt), other_hull=0.0)
    if run.hull_powers is not None:  # a 6-DOF hull: its own terms (sim/energy_runs.py)
        h = run.hull_powers
        hull_terms = dict(
            useful_work=float(np.sum(h["useful"][sl]) * dt), drag=float(np.sum(h["drag"][sl]) * dt),
            kinetic_body=float(h["ke_b"][stop - 1] - h["ke_a"][start]), kinetic_water=0.0, kinetic_added=0.0,
            mass_flux=-float(np.sum(h["jump"][start + 1:stop])), added_mass_flux=float(np.sum(h["rate"][sl]) * dt),
            other_hull=float(np.sum(h["other"][sl]) * dt))
    useful = hull_terms["useful_work"]
    return EnergyAccount(
        input=electrical if run.electrical_power is not None else shaft,
        electrical=electrical,
        winding_loss=total(run.resistive_power),
        friction_loss=total(run.friction_power),
        shaft_work=shaft,
        drive_mismatch=shaft - cable,
        cable_work=cable,
        constraint_work_slack=slack_k,
        constraint_work_taut=taut_k,
        impulsive_work=impulsive,
        elastic_change=float(e_bounds[-1] - e_bounds[0]),
        event_sampling=sampling,
        pressure_work=float(np.sum((pressure * flow)[sl]) * dt),
        column_change=float(col(q_after[-1]) - col(q_before[0])),
        nozzle_loss=float(np.sum((bernoulli - jet_p)[sl]) * dt),
        jet_out=jet_out,
        jet_in=jet_in,
        wake=jet_out + jet_in - useful,
        **hull_terms,
        duration=(stop - start) * dt,
    )


def interval_accounts(prototype, run: RunSeries, steps_per_interval: int, *, hull=None,
                      load=None) -> list[EnergyAccount]:
    """One :func:`account` per control interval of ``steps_per_interval`` physics steps (the
    last may be shorter), in order."""
    k = int(steps_per_interval)
    if k < 1:
        raise ParameterError("steps_per_interval", f"must be an integer >= 1, got {steps_per_interval!r}")
    load = ShellLoad(prototype) if load is None else load
    hull = SurgeHull.from_prototype(prototype) if hull is None else hull
    return [account(prototype, run, hull=hull, load=load, start=i, stop=min(i + k, run.n_steps))
            for i in range(0, run.n_steps, k)]


def cycle_account(prototype, run: RunSeries, *, hull=None, load=None, start: int | None = None) -> EnergyAccount | None:
    """The account (:func:`account`) over the whole cycles of ``run`` from step ``start`` on
    (default: half the run, past the spin-up): contraction end to contraction end
    (:func:`contraction_ends`, where the flow is smooth and the stores are back where they were:
    their change over a steady cycle is zero). None with fewer than two contraction ends there.

    The library entry for a closure check (``softjet verify``'s energy case, eval/energy_table.py):
    ``cycle_account(p, series).relative_residual``.
    """
    load = ShellLoad(prototype) if load is None else load
    ends = contraction_ends(run, load)
    ends = ends[ends >= (run.n_steps // 2 if start is None else int(start))]
    if ends.size < 2:
        return None
    acc = account(prototype, run, hull=hull, load=load, start=int(ends[0]), stop=int(ends[-1]))
    return dataclasses.replace(acc, cycles=int(ends.size - 1))
