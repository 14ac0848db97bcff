"""The hull free in six degrees of freedom: mass, buoyancy, added mass and the steerable nozzle.

numpy only; :mod:`softjet_env.sim.free_body` maps it onto MuJoCo. Body frame: origin O at the
centre of the hull's ellipsoid (semi-axes a = L/2 along x, b = R_1 across), x forward along the
hull's axis, z "up" in the vehicle's upright attitude. Every modelling choice and its reason is in
docs/MODEL_6DOF.md; in short:

* **Mass** M(t) = M_th + rho V(t) (paper eq 9), V the water inside the shell.
* **Centre of mass held fixed** in the body frame at r_G = (0, 0, -h), h = ``cb_offset``: the
  shell module gives the water volume, not the water's centroid, and the water's centroid moves
  by a few millimetres at most while the rigid parts (motor, crank, head) do not move at all.
* **Buoyancy** rho g (V_s + V(t)) acting at O, the centre of buoyancy, V_s = ``solid_volume``
  the displaced volume of the vehicle's solid parts. The default V_s = M_th / rho makes the full
  vehicle neutral at rest, as the paper's model assumes (eq 9 has no weight term); because the
  shell's rubber keeps its own volume, the displaced volume and the mass then shrink by the same
  rho dV as the shell collapses, so the vehicle stays neutral at every instant.
* **Centre of buoyancy above the centre of mass** by h (default 5 mm): the restoring moment
  -M g h sin(theta) in pitch and roll.
* **Rigid-body inertia** of a uniform solid spheroid of mass M(t) about r_G:
  I_xx = 2/5 M b^2, I_yy = I_zz = M (a^2 + b^2) / 5.
* **Added mass**, diagonal in the body frame about O: m11 = X_AM (the 1-DOF model's added mass,
  the prototype's ``added_mass``), m22 = m33, m55 = m66 Lamb's for the ellipsoid's aspect ratio
  a/b (:mod:`softjet_env.physics.added_mass`), m44 = 0; each can be overridden.
* **Thrust line through the centre of mass** by default: the nozzle at the aft end,
  r_N = (-a, 0, z_T - h), z_T = ``thrust_line_height`` (default 0) the height of the thrust line
  above r_G. A trimmed vehicle, the paper's axisymmetric one: a thrust line h above r_G turns each
  pulse into a pitching moment (docs/MODEL_6DOF.md, "The thrust line").
* **Nozzle**: the jet leaves along the nozzle axis, the body's -x
  axis turned by the nozzle's yaw psi about z and then its pitch theta about y; the thrust tau
  acts at r_N along the opposite direction d = (cos theta cos psi, cos theta sin psi, -sin theta).
  A positive nozzle yaw pushes the tail toward +y, so the vehicle yaws negatively (turns to its
  right); a positive nozzle pitch pushes the tail down, so the nose pitches up (negative rotation
  about +y). The angles follow their commands through a first-order servo (``NozzleServo``)
  within +-``nozzle_limit``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import TYPE_CHECKING

import numpy as np

from .. import limits
from ..errors import ParameterError
from .added_mass import ShapeLaw, spheroid_added_mass
from .constants import GRAVITY, RHO_WATER
from .hull import check_added_mass_law

if TYPE_CHECKING:  # physics/ imports nothing of prototypes/ at run time
    from ..prototypes.prototype import Prototype
DEFAULT_CB_OFFSET = 5e-3  # m: centre of buoyancy above the centre of mass
DEFAULT_NOZZLE_LIMIT = math.radians(30.0)  # rad
DEFAULT_NOZZLE_TIME_CONSTANT = 0.1  # s
ANGULAR_DRAG_COEFFICIENT = 1.5  # MuJoCo's default C_angular, kept (docs/MODEL_6DOF.md)


@functools.lru_cache(maxsize=32)
def _shape_law(a: float, b: float, v_max: float) -> ShapeLaw:
    return ShapeLaw(a, b, v_max)


def _check(key: str, value: float, *, lo: float = 0.0, allow_lo: bool = True, unit: str = "") -> float:
    value = float(value)
    ok = math.isfinite(value) and (value >= lo if allow_lo else value > lo)
    if not ok:
        rel = ">=" if allow_lo else ">"
        raise ParameterError(key, f"must be finite and {rel} {lo:g}{unit}, got {value!r}")
    return value


def _nozzle_limit(value) -> float:
    """The nozzle's limit (rad) within the file key's bound: > 0 (a zero limit would scale the
    observed angles by 1/0; a fixed nozzle is ``steerable_nozzle=False``), at most 80 deg."""
    return limits.check("nozzle_limit", value, limits.PROTOTYPE_BOUNDS["nozzle.limit_deg"], shown_as=f"{value!r} rad")


def _check_signed(key: str, value: float, *, unit: str = "") -> float:
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(key, f"must be finite{unit and ' (' + unit.strip() + ')'}, got {value!r}")
    return value


@dataclasses.dataclass(frozen=True)
class FreeHull:
    """Constants of the six-DOF hull, SI units (kg, m, m^3, kg m^2, rad, s).

    ``added_mass`` is the body-frame diagonal (m11, m22, m33, m44, m55, m66) about O;
    ``semi_axes`` are (a, b, b); ``cb_offset`` is h, the centre of buoyancy above the centre of
    mass; ``solid_volume`` V_s the solid parts' displaced volume; ``thrust_line_height`` z_T the
    height of the nozzle's axis above the centre of mass (0: through it).
    """

    dry_mass: float
    semi_axes: tuple[float, float, float]
    added_mass: tuple[float, float, float, float, float, float]
    c_d: float
    a_ref: float
    cb_offset: float = DEFAULT_CB_OFFSET
    solid_volume: float = 0.0
    steerable_nozzle: bool = False
    nozzle_limit: float = DEFAULT_NOZZLE_LIMIT
    nozzle_time_constant: float = DEFAULT_NOZZLE_TIME_CONSTANT
    v_max: float = 0.0
    thrust_line_height: float = 0.0
    #: "constant", or "shape": m11, m22 = m33 follow the shell's volume (docs/MODEL.md section 5a)
    added_mass_law: str = "constant"

    @classmethod
    def from_prototype(
        cls,
        p: Prototype,
        *,
        cb_offset: float | None = None,
        solid_volume: float | None = None,
        m11: float | None = None,
        m22: float | None = None,
        m55: float | None = None,
        c_d: float | None = None,
        steerable_nozzle: bool | None = None,
        nozzle_limit: float | None = None,
        nozzle_time_constant: float | None = None,
        thrust_line_height: float | None = None,
        added_mass_law: str = "constant",
    ) -> FreeHull:
        """The free hull of a prototype; every keyword overrides one default (SI units).

        Defaults, each taken from the prototype file when it gives the key (``p.free_hull``,
        docs/MODEL_6DOF.md "Prototype file keys"): m11 = the prototype's X_AM; m22 = m33 and
        m55 = m66 Lamb's for a/b with a = shell length / 2, b = R_1; V_s = M_th / rho (neutral);
        h = 5 mm; a fixed nozzle with limit 30 deg and servo time constant 0.1 s, its thrust line
        through the centre of mass (z_T = 0).
        """
        a, b = 0.5 * p.shell_length, p.sections[0].radius
        if a < b:  # an oblate hull: Lamb's prolate coefficients do not apply
            raise ParameterError("shell.length_mm", f"must be >= 2 radius_mm = {2e3 * b:.3f} for a prolate hull,"
                                 f" got {2e3 * a:.3f}")
        filed = getattr(p, "free_hull", None) or {}

        def pick(key, value, default):
            return value if value is not None else filed.get(key, default)

        lamb = spheroid_added_mass(a, b, RHO_WATER)
        m11 = p.added_mass if m11 is None else _check("m11", m11, unit=" kg")
        m22 = _check("m22", pick("m22", m22, lamb.m22), unit=" kg")
        m55 = _check("m55", pick("m55", m55, lamb.m55), unit=" kg m^2")
        solid_volume = pick("solid_volume", solid_volume, p.mass / RHO_WATER)
        hull = cls(
            dry_mass=p.mass,
            semi_axes=(a, b, b),
            added_mass=(float(m11), float(m22), float(m22), 0.0, float(m55), float(m55)),
            c_d=p.c_d if c_d is None else _check("c_d", c_d, allow_lo=False),
            a_ref=p.a_ref,
            cb_offset=_check("cb_offset", pick("cb_offset", cb_offset, DEFAULT_CB_OFFSET), unit=" m"),
            solid_volume=_check("solid_volume", solid_volume, unit=" m^3"),
            steerable_nozzle=bool(pick("steerable_nozzle", steerable_nozzle, False)),
            nozzle_limit=_nozzle_limit(pick("nozzle_limit", nozzle_limit, DEFAULT_NOZZLE_LIMIT)),
            nozzle_time_constant=_check("nozzle_time_constant", pick(
                "nozzle_time_constant", nozzle_time_constant, DEFAULT_NOZZLE_TIME_CONSTANT), unit=" s"),
            v_max=p.v_max,
            thrust_line_height=_check_signed("thrust_line_height",
                                             pick("thrust_line_height", thrust_line_height, 0.0), unit=" m"),
            added_mass_law=check_added_mass_law(added_mass_law),
        )
        return hull

    # -- mass properties ------------------------------------------------------------------------
    def translational_scale(self, water_volume) -> tuple[np.ndarray, np.ndarray]:
        """(s, ds/dV), shape V.shape + (3,): (m11, m22, m33)(V) = (m11, m22, m33) s(V) under the
        "shape" law (Lamb's ratios of the shrunk spheroid, physics/added_mass.py ShapeLaw); 1, 0
        for the constant law. The rotational added inertia is kept at the full shell's."""
        v = np.asarray(water_volume, dtype=float)
        if self.added_mass_law == "constant":
            return np.ones(v.shape + (3,)), np.zeros(v.shape + (3,))
        law = _shape_law(self.semi_axes[0], self.semi_axes[1], self.v_max)
        s1, d1 = law.scale(v, 0)
        s2, d2 = law.scale(v, 1)
        return np.stack([s1, s2, s2], axis=-1), np.stack([d1, d2, d2], axis=-1)

    def mass(self, water_volume):
        """M_th + rho V (kg) for water volume V (m^3), eq 9."""
        return self.dry_mass + RHO_WATER * np.asarray(water_volume, dtype=float)

    def inertia(self, water_volume) -> np.ndarray:
        """Principal rigid-body inertia about the centre of mass (kg m^2), shape (..., 3)."""
        a, b, _ = self.semi_axes
        m = self.mass(water_volume)[..., None]
        return m * np.array([0.4 * b * b, 0.2 * (a * a + b * b), 0.2 * (a * a + b * b)])

    @property
    def center_of_mass(self) -> tuple[float, float, float]:
        """r_G in the body frame (m): h below the centre of buoyancy O."""
        return (0.0, 0.0, -self.cb_offset)

    def displaced_volume(self, water_volume):
        """V_s + V (m^3)."""
        return self.solid_volume + np.asarray(water_volume, dtype=float)

    def buoyancy(self, water_volume):
        """rho g (V_s + V) (N), acting upward at O."""
        return RHO_WATER * GRAVITY * self.displaced_volume(water_volume)

    @property
    def nozzle_position(self) -> tuple[float, float, float]:
        """r_N (m), body frame: the aft end of the hull, ``thrust_line_height`` above r_G."""
        return (-self.semi_axes[0], 0.0, self.thrust_line_height - self.cb_offset)

    # -- the jet --------------------------------------------------------------------------------
    @staticmethod
    def thrust_direction(pitch, yaw) -> np.ndarray:
        """Body-frame unit vector of the thrust for nozzle angles (rad), shape (..., 3)."""
        pitch = np.asarray(pitch, dtype=float)
        yaw = np.asarray(yaw, dtype=float)
        cp = np.cos(pitch)
        return np.stack([cp * np.cos(yaw), cp * np.sin(yaw), -np.sin(pitch)], axis=-1)

    def thrust_wrench(self, thrust, pitch=0.0, yaw=0.0) -> tuple[np.ndarray, np.ndarray]:
        """Body-frame force (N) and moment about O (N m) of thrust tau (N) at the nozzle."""
        f = np.asarray(thrust, dtype=float)[..., None] * self.thrust_direction(pitch, yaw)
        return f, np.cross(np.asarray(self.nozzle_position), f)


class NozzleServo:
    """First-order servos of the nozzle's pitch and yaw (rad) of N vehicles.

    d(delta)/dt = (delta_cmd - delta) / T within one control interval, solved exactly; commands
    are clipped to +-limit. ``advance`` returns each physics step's midpoint angles, as the
    actuator returns midpoint thrusts (docs/MODEL.md section 3).
    """

    def __init__(self, n: int, *, limit: float = DEFAULT_NOZZLE_LIMIT,
                 time_constant: float = DEFAULT_NOZZLE_TIME_CONSTANT, steerable: bool = True):
        self.n = int(n)
        self.limit = float(limit)
        self.time_constant = float(time_constant)
        self.steerable = bool(steerable)
        self.angles = np.zeros((self.n, 2))  # (pitch, yaw) per vehicle

    def reset(self, index=None) -> None:
        if index is None:
            self.angles[:] = 0.0
        else:
            self.angles[np.asarray(index)] = 0.0

    def command(self, cmd) -> np.ndarray:
        """Checked, clipped command of shape (N, 2) from None, (2,) or (N, 2) angles (rad)."""
        if cmd is None:
            return np.zeros((self.n, 2))
        try:
            c = np.broadcast_to(np.asarray(cmd, dtype=float), (self.n, 2))
        except (ValueError, TypeError):
            raise ParameterError("nozzle_command", f"must be (pitch, yaw) in rad, or one pair per vehicle"
                                 f" ({self.n}, 2); got {cmd!r}") from None
        if not np.all(np.isfinite(c)):
            raise ParameterError("nozzle_command", f"must be finite angles in rad, got {np.asarray(cmd)!r}")
        if not self.steerable and np.any(c != 0.0):
            raise ParameterError("nozzle_command", "this hull's nozzle is fixed (steerable_nozzle=False);"
                                 f" got non-zero angles {np.asarray(cmd)!r} rad")
        return np.clip(c, -self.limit, self.limit)

    def advance(self, cmd, dt: float, n_steps: int) -> np.ndarray:
        """Advance n_steps of dt (s); return the steps' midpoint angles, shape (n_steps, N, 2)."""
        c = self.command(cmd)
        t_mid = (np.arange(n_steps) + 0.5) * dt
        if self.time_constant > 0.0:
            decay = np.exp(-t_mid / self.time_constant)[:, None, None]
            end = math.exp(-n_steps * dt / self.time_constant)
        else:
            decay = np.zeros((n_steps, 1, 1))
            end = 0.0
        mid = c + (self.angles - c) * decay
        self.angles = c + (self.angles - c) * end
        return mid


__all__ = ["FreeHull", "NozzleServo", "GRAVITY", "DEFAULT_CB_OFFSET", "DEFAULT_NOZZLE_LIMIT",
           "DEFAULT_NOZZLE_TIME_CONSTANT", "ANGULAR_DRAG_COEFFICIENT"]
