"""Hull models (paper eq 9) behind one protocol, shared by the MuJoCo models and the reference
integrator.

A hull has ``dof`` generalized coordinates; its equation of motion is

    M(V) dv/dt = D(v) + B tau,       M(V) = rigid mass(V) + added mass(V)

with V the water in the shell (m^3), v the generalized velocity, D the drag and B tau the
generalized force of the jet thrust tau (N) acting along the nozzle axis. :class:`Hull` states
what every hull provides; :class:`SurgeHull` is the paper's (surge only, 1-DOF):

    (M_th + rho V(t)) dU/dt = -1/2 rho C_d A_ref U |U| - X_AM dU/dt + tau

MuJoCo carries the (M_th + rho V) term as the hull body's mass, X_AM as the surge joint's armature
and the drag through its ellipsoid fluid model (docs/MODEL.md, "MuJoCo mapping"). A 6-DOF hull
implements the same protocol with dof = 6 (mass and added-mass matrices, drag per axis, the
thrust's force and moment about the centre of mass).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

from ..errors import ParameterError
from .added_mass import ADDED_MASS_LAWS, ShapeLaw
from .constants import MU_WATER, RHO_WATER

if TYPE_CHECKING:  # physics/ imports nothing of prototypes/ at run time
    from ..prototypes.prototype import Prototype


def require_prototype(value, key: str = "prototype") -> Prototype:
    """``value`` if it is a :class:`~softjet_env.prototypes.prototype.Prototype`, else a ParameterError.

    physics/ takes prototypes as objects, never by name: turning a name or a file into one is the
    prototypes layer's job (``softjet_env.load_prototype``), which sits above this one.
    """
    if not hasattr(value, "volume_lookup"):
        raise ParameterError(key, f"needs a Prototype (e.g. softjet_env.load_prototype({value!r}) for a name"
                                  f" or a file), got {type(value).__name__} {value!r}")
    return value


def check_added_mass_law(law) -> str:
    """``law`` if it is one of ADDED_MASS_LAWS, else a ParameterError naming ``added_mass``."""
    if not isinstance(law, str) or law not in ADDED_MASS_LAWS:
        raise ParameterError("added_mass", f"must be one of {', '.join(map(repr, ADDED_MASS_LAWS))}, got {law!r}")
    return law


@runtime_checkable
class Hull(Protocol):
    """What a hull model provides (SI units). Velocities and forces are generalized: arrays whose
    last axis has ``dof`` entries (a 1-DOF hull also takes and returns plain numbers)."""

    #: Number of degrees of freedom.
    dof: int
    #: Names of the generalized coordinates, e.g. ("x",) for surge.
    coordinates: tuple[str, ...]

    def body_mass(self, water_volume):
        """Rigid-body mass carried with the hull, dry mass plus the water inside (kg)."""

    def mass_matrix(self, water_volume):
        """Generalized mass M(V) = rigid mass + added mass, shape V.shape + (dof, dof)."""

    def added_mass_matrix(self, water_volume):
        """Added-mass matrix (same units as the mass matrix), shape V.shape + (dof, dof)."""

    def added_mass_rate(self, water_volume, flow):
        """d(added-mass matrix)/dt (kg/s) at water volume V (m^3) and outflow Q = -dV/dt (m^3/s),
        shape V.shape + (dof, dof): the equation of motion carries -rate v (the momentum form
        d/dt[m_a v] of a shrinking body, docs/MODEL.md section 5a); zero for a constant added mass."""

    def drag(self, velocity):
        """Generalized hydrodynamic drag at the generalized velocity (N, N m)."""

    def jet_force(self, thrust):
        """Generalized force of the jet thrust (N) along the nozzle axis, shape thrust.shape + (dof,)."""


def added_mass_rate_of(added_mass, slope, flow):
    """dm_a/dt (kg/s) of an added mass X s(V) (X in kg, scalar or per vehicle): X (ds/dV) (-Q),
    ``slope`` ds/dV (1/m^3), ``flow`` the outflow Q = -dV/dt (m^3/s). The one form of the rate for
    the reference integrator and the MuJoCo backends (sim/hull_mapping.py)."""
    return added_mass * slope * -flow


@dataclasses.dataclass(frozen=True)
class SurgeHull:
    """The paper's rigid hull in surge (eq 9): dry mass M_th (kg), added mass X_AM (kg), C_d,
    A_ref (m^2), shell length and radius R_1 (m) for MuJoCo's ellipsoid."""

    mass: float
    added_mass: float
    c_d: float
    a_ref: float
    length: float
    radius: float
    #: "constant" (eq 9) or "shape" (X_AM follows the shell's volume, docs/MODEL.md section 5a)
    added_mass_law: str = "constant"
    v_max: float = 0.0

    dof = 1
    coordinates = ("x",)

    @classmethod
    def from_prototype(cls, p: Prototype, *, c_d: float | None = None,
                       added_mass: float | None = None, added_mass_law: str = "constant") -> SurgeHull:
        return cls(
            mass=p.mass,
            added_mass=p.added_mass if added_mass is None else float(added_mass),
            c_d=p.c_d if c_d is None else float(c_d),
            a_ref=p.a_ref,
            length=p.shell_length,
            radius=p.sections[0].radius,
            added_mass_law=check_added_mass_law(added_mass_law),
            v_max=p.v_max,
        )

    @functools.cached_property
    def _shape_law(self) -> ShapeLaw:
        return ShapeLaw(0.5 * self.length, self.radius, self.v_max)

    def added_mass_scale(self, water_volume):
        """(s, ds/dV): the added mass is X_AM s(V), its rate X_AM (ds/dV) dV/dt (1, m^-3); s = 1
        for the constant law, Lamb's ratio of the shrunk spheroid for "shape"."""
        if self.added_mass_law == "constant":
            v = np.asarray(water_volume, dtype=float)
            return np.ones_like(v), np.zeros_like(v)
        return self._shape_law.scale(water_volume, 0)

    # -- the Hull protocol --------------------------------------------------------------------
    def body_mass(self, water_volume):
        """M_th + rho V (kg): the mass MuJoCo's hull body carries for water volume V (m^3)."""
        return self.mass + RHO_WATER * np.asarray(water_volume)

    def added_mass_matrix(self, water_volume=None):
        """X_AM s(V) as a (1, 1) matrix per water volume (kg); eq 9 keeps it constant (s = 1)."""
        if water_volume is None:
            water_volume = self.v_max
        return (self.added_mass * self.added_mass_scale(water_volume)[0])[..., None, None]

    def added_mass_rate(self, water_volume, flow):
        """d m_a / dt = X_AM (ds/dV) (-Q) (kg/s) as a (1, 1) matrix; zero for the constant law."""
        slope = self.added_mass_scale(water_volume)[1]
        return added_mass_rate_of(self.added_mass, slope, np.asarray(flow, dtype=float))[..., None, None]

    def mass_matrix(self, water_volume):
        """(M_th + rho V + X_AM) as a (1, 1) matrix per water volume (kg)."""
        return self.body_mass(water_volume)[..., None, None] + self.added_mass_matrix(water_volume)

    def drag(self, velocity):
        """Surge drag -1/2 rho C_d A_ref U |U| (N) at speed U (m/s), eq 9."""
        return -self.drag_constant * velocity * abs(velocity)

    def jet_force(self, thrust):
        """The thrust acts along the surge axis: the generalized force is tau itself (N)."""
        return np.asarray(thrust, dtype=float)[..., None]

    # -- constants ------------------------------------------------------------------------------
    @property
    def drag_constant(self) -> float:
        """k in drag = -k U |U| (kg/m): 1/2 rho C_d A_ref."""
        return 0.5 * RHO_WATER * self.c_d * self.a_ref

    # -- MuJoCo's ellipsoid fluid model ----------------------------------------------------------
    @property
    def semi_axes(self) -> tuple[float, float, float]:
        """Ellipsoid semi-axes (m): half the shell length along x, R_1 across."""
        return (0.5 * self.length, self.radius, self.radius)

    @functools.cached_property  # (a constant of the frozen hull, read at every control step)
    def stokes_damping(self) -> float:
        """MuJoCo's viscous (Stokes) surge resistance 6 pi r_D mu (N s/m), r_D the mean semi-axis.

        The surge joint carries the opposite damping so that the total surge drag is eq 9's alone:
        at Re ~ 1e4 the paper's empirical C_d already holds all the drag.
        """
        r_d = sum(self.semi_axes) / 3.0
        return 6.0 * math.pi * r_d * MU_WATER


__all__ = ["Hull", "SurgeHull", "added_mass_rate_of", "check_added_mass_law"]
