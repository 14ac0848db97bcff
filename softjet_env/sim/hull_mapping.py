"""The surge hull mapped onto MuJoCo, written once for every surge backend (N = 1 and N vehicles).

Eq 9 (docs/MODEL.md, section 5) in MuJoCo's terms, per physics step and vehicle:

* mass: MuJoCo 4 takes a simple body's mass matrix from ``dof_M0`` = body mass + armature, where
  the body mass is M_th + rho V(t) (:meth:`SurgeHull.body_mass`) and the armature the added mass X_AM times the shape law's
  scale s(V) (s = 1 for the constant law); ``dof_M0`` is rewritten before every step and the body
  mass once per interval (no stage of ``mj_step`` reads it while ``dof_M0`` is given).
* force: the jet thrust (N) as the joint's generalized force, plus, for a shrinking added mass,
  the momentum term -U dm_a/dt = 2 c U (c = -dm_a/dt / 2, kg/s): half at the step's start
  velocity (applied force c U), half at its end (the damping d0 - c, which ``implicitfast``
  integrates implicitly); the damping d0 is restored after the interval.
* drag: MuJoCo's blunt drag C_d / 2 (:func:`blunt_drag`), per vehicle where C_d is randomized.
* Stokes compensation: the joint's damping d0 = -(the Stokes drag MuJoCo's fluid model adds), so
  that only the blunt drag of eq 9 remains (:func:`stokes_compensation`; written into the MJCF by
  :func:`~softjet_env.sim.mjcf.build_mjcf`).

:func:`free_inputs` is the same for the 6-DOF hull (mass, inertia, buoyancy and the translational
added masses with their rates; :mod:`~softjet_env.sim.free_body` turns them into MuJoCo's inputs).
:func:`surge_inputs` computes every per-step value of one interval from the actuator's result;
:func:`write_step` writes step j into MuJoCo's arrays of N vehicles (the batch and the single
simulator's reference loop); the single simulator's compiled fast path consumes the same arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..physics.actuator import IntervalResult
from ..physics.free_hull import FreeHull
from ..physics.hull import SurgeHull, added_mass_rate_of


def stokes_compensation(hull: SurgeHull) -> float:
    """The joint damping d0 (kg/s) that cancels the Stokes drag of MuJoCo's fluid model."""
    return -hull.stokes_damping


def blunt_drag(c_d):
    """MuJoCo's blunt drag coefficient C_blunt (-) of the ellipsoid fluid model for eq 9's C_d:
    MuJoCo's drag rho C_blunt A_proj |v| v equals eq 9's -1/2 rho C_d A_ref U |U| for C_d / 2."""
    return 0.5 * c_d


def dof_m0(mass, armature):
    """MuJoCo 4's ``dof_M0`` (kg) of the surge joint: body mass + armature (the added mass)."""
    return mass + armature


@dataclass
class SurgeInputs:
    """One interval's per-step MuJoCo inputs for N vehicles; arrays (n_steps, N), SI units."""

    m0: np.ndarray              # dof_M0 before each step (kg)
    thrust: np.ndarray          # the joint's applied force before each step (N), C-contiguous
    half: np.ndarray | None     # c = -dm_a/dt / 2 (kg/s); None for the constant law (no rate term)
    d0: float                   # the joint's damping outside the interval (kg/s), the Stokes compensation
    damping: np.ndarray | None  # d0 - c, the joint's damping at each step (kg/s); None without a rate term
    body_mass_end: np.ndarray   # (N,) the body mass after the interval (kg)


def surge_inputs(hull: SurgeHull, armature, res: IntervalResult) -> SurgeInputs:
    """The per-step inputs of one interval: ``armature`` the added mass X_AM (kg), scalar or (N,);
    ``res`` the actuator's interval (water volume and flow (n_steps, N))."""
    water = res.water_volume
    mass = hull.body_mass(water)  # M_th + rho V
    if hull.added_mass_law == "constant":  # eq 9: X_AM fixed (s = 1, no rate term)
        m0, half = dof_m0(mass, armature), None
    else:
        scale, slope = hull.added_mass_scale(water)
        m0 = dof_m0(mass, armature * scale)
        half = np.ascontiguousarray(-0.5 * added_mass_rate_of(armature, slope, res.flow))
    d0 = stokes_compensation(hull)
    # m0 is a fresh array of its own (C-contiguous); the thrust is a block of the actuator's output
    return SurgeInputs(m0=m0, thrust=np.ascontiguousarray(res.thrust), half=half,
                       d0=d0, damping=None if half is None else d0 - half, body_mass_end=mass[-1])


@dataclass
class FreeInputs:
    """One interval's per-step inputs of the 6-DOF hull for N vehicles (SI units)."""

    mass: np.ndarray              # (n_steps, N) body mass M_th + rho V (kg)
    inertia: np.ndarray           # (n_steps, N, 3) body inertia (kg m^2)
    buoyancy: np.ndarray          # (n_steps, N) upward force at O (N); zero without gravity
    a_steps: np.ndarray | None    # (n_steps, N, 3) (m11, m22, m33)(V) (kg); None for the constant law
    a_rates: np.ndarray | None    # (n_steps, N, 3) their rates d/dt (kg/s); None for the constant law


def free_inputs(hull: FreeHull, a_lin, res: IntervalResult, gravity: bool) -> FreeInputs:
    """The 6-DOF hull's per-step inputs from the actuator's interval ``res``: ``a_lin`` (N, 3) the
    vehicles' translational added masses (kg) of the full shell; ``gravity`` False: no buoyancy."""
    water = res.water_volume
    buoyancy = hull.buoyancy(water) if gravity else np.zeros_like(water)
    a_steps = a_rates = None
    if hull.added_mass_law != "constant":
        scale, slope = hull.translational_scale(water)
        a_steps = a_lin * scale
        a_rates = added_mass_rate_of(a_lin, slope, res.flow[..., None])
    return FreeInputs(mass=hull.mass(water), inertia=hull.inertia(water), buoyancy=buoyancy, a_steps=a_steps,
                      a_rates=a_rates)


def write_step(inputs: SurgeInputs, j: int, m0, qfrc, damping, qvel) -> None:
    """Write step ``j`` of ``inputs`` into MuJoCo's (N,) views ``m0`` (dof_M0), ``qfrc``
    (qfrc_applied), ``damping`` (dof_damping, only read with a rate term) at speeds ``qvel``."""
    m0[:] = inputs.m0[j]
    if inputs.half is None:
        qfrc[:] = inputs.thrust[j]
    else:
        # in place: no temporary arrays in the per-step loop (tau + c U, the same sum)
        np.multiply(inputs.half[j], qvel, out=qfrc)
        qfrc += inputs.thrust[j]
        damping[:] = inputs.damping[j]


def end_interval(inputs: SurgeInputs, damping) -> None:
    """Restore the joint damping ``damping`` (N,) view to d0 after a rate-term interval."""
    if inputs.half is not None:
        damping[:] = inputs.d0


__all__ = ["FreeInputs", "SurgeInputs", "blunt_drag", "free_inputs", "dof_m0", "end_interval", "stokes_compensation", "surge_inputs",
           "write_step"]
