"""The immutable :class:`Prototype` (paper Tables 1-3, corrected per docs/MODEL.md) and its
derived quantities.

Its file schema, reader, writer and validation are in :mod:`.schema` (re-exported here); every
Prototype, loaded or made by :meth:`Prototype.replace`, is validated against the same bounds,
:data:`softjet_env.limits.PROTOTYPE_BOUNDS`.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import tomllib
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..physics.constants import MU_WATER, RHO_WATER
from ..physics.geometry import CrossSection
from ..physics.lookup_tables import UniformCubic
from . import schema
from .schema import (
    available_prototypes,
    prototype_dirs,
    prototype_fields,
    prototype_to_toml,
    resolve_prototype_path,
)

#: The largest stroke eps_max / R for which the paper validated its cross-section model (about 40%).
VALIDATED_STROKE_FRACTION = 0.4


@dataclasses.dataclass(frozen=True)
class SectionSpec:
    """One cable-loaded cross-section: radius R_N (m), axial extent dS_N (m), angles, pulley (m)."""

    radius: float
    axial_extent: float
    cable_angles_deg: tuple[float, ...]
    fixed_angles_deg: tuple[float, ...]
    pulley: tuple[float, float]


@dataclasses.dataclass(frozen=True)
class Prototype:
    """A vehicle's parameters in SI units, validated and immutable.

    Attributes (SI): ``crank_length`` l (m); ``c_tau`` loaded crank-speed factor C_tau (-);
    ``c_s`` stretch coefficient C_s (-); ``v_e`` inflation coefficient V_e (m/s^2);
    ``v_max`` water in the unstrained shell (m^3); ``nozzle_area`` A_nz (m^2); ``c_f_out`` and
    ``c_f_in`` flow coefficients C_f1, C_f2; ``mass`` M_th (kg); ``added_mass`` X_AM (kg);
    ``c_d`` drag coefficient; ``shell_length`` L (m); ``sections``.
    Use :meth:`replace` for variants (calibration, domain randomization).
    """

    name: str
    description: str
    crank_length: float
    c_tau: float
    c_s: float
    v_e: float
    v_max: float
    nozzle_area: float
    c_f_out: float
    c_f_in: float
    mass: float
    added_mass: float
    c_d: float
    shell_length: float
    rubber_density: float
    sections: tuple[SectionSpec, ...]
    motor_range_pps: tuple[float, float] | None = None
    paper: Mapping[str, Any] = dataclasses.field(default_factory=dict, compare=False)
    #: The paper's readings this prototype selects (the file's optional ``[model]`` table, SI):
    #: ``reengagement``, ``refill``, ``loaded_speed``, ``speed_drop`` (rad/s); absent keys take
    #: the defaults of physics/actuator.py (docs/MODEL.md, section 3).
    model: Mapping[str, Any] = dataclasses.field(default_factory=dict, compare=False)
    #: The 6-DOF hull's keys (the file's optional [hull] and [nozzle] keys of docs/MODEL_6DOF.md,
    #: SI, FreeHull.from_prototype's keyword names); absent keys take FreeHull's defaults.
    free_hull: Mapping[str, Any] = dataclasses.field(default_factory=dict, compare=False)
    source: str = dataclasses.field(default="", compare=False)

    def __post_init__(self):
        schema.validate_fields(self)
        # The solved geometry, looked up once per instance (hashing the sections is not free).
        object.__setattr__(self, "_geom", _geometry(self.sections))
        # Frozen all the way down: the paper's reference values cannot be edited in place.
        object.__setattr__(self, "paper", MappingProxyType(dict(self.paper)))
        object.__setattr__(self, "model", MappingProxyType(schema.validate_model(self.model)))
        object.__setattr__(self, "free_hull", MappingProxyType(schema.validate_free_hull(self.free_hull)))
        schema.validate_contraction(self)

    # -- geometry: solved once per distinct set of sections and shared by every copy ----------
    @property
    def cross_sections(self) -> tuple[CrossSection, ...]:
        return self._geom.cross_sections

    @property
    def geometric_limit(self) -> float:
        """Largest contraction every section allows (m)."""
        return self._geom.limit

    @property
    def _volume_table(self) -> UniformCubic:
        return self._geom.volume_table

    @property
    def volume_lookup(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(eps grid, dV, d dV/deps) on a fine uniform grid for ``np.interp`` in hot loops.

        Linear interpolation on 16385 nodes stays within about 1e-8 relative of the cubic table.
        """
        return self._geom.lookup

    # -- derived quantities -------------------------------------------------------------------
    @property
    def a_ref(self) -> float:
        """Reference (frontal) area pi R_1^2 (m^2), eq 9."""
        return math.pi * self.sections[0].radius ** 2

    @property
    def eps_max(self) -> float:
        """Contraction at the crank's full pull, C_s * 2 l (m), eqs 6-8."""
        return 2.0 * self.c_s * self.crank_length

    @property
    def refill_time(self) -> float:
        """Time for the shell to re-inflate from full contraction, sqrt(eps_max / V_e) (s)."""
        return math.sqrt(self.eps_max / self.v_e)

    @property
    def f_sync(self) -> float:
        """The paper's synchronization frequency 1 / (2 t_refill) (pulses per second)."""
        return 1.0 / (2.0 * self.refill_time)

    @property
    def omega_sync(self) -> float:
        """Free crank speed (rad/s) whose release half-turn lasts exactly the refill time."""
        return math.pi / self.refill_time

    def pulse_rate(self, omega) -> np.ndarray:
        """Pulse rate (pps) at constant free crank speed omega when the cable never idles."""
        return np.asarray(omega) / (math.pi * (1.0 + 1.0 / self.c_tau))

    def omega_for_pulse_rate(self, f) -> np.ndarray:
        """Inverse of :meth:`pulse_rate` (rad/s)."""
        return np.asarray(f) * math.pi * (1.0 + 1.0 / self.c_tau)

    def ejected_volume(self, eps):
        """Ejected volume dV = sum_k dS_k (A_k(0) - A_k(eps)) (m^3) at contraction eps (m), eq 5."""
        return self._volume_table(eps)

    def dejected_volume_deps(self, eps):
        """d(dV)/deps (m^3/m), eq 5."""
        return self._volume_table.derivative(eps)

    def water_volume(self, eps):
        """Water in the shell V = V_max - dV(eps) (m^3)."""
        return self.v_max - self._volume_table(eps)

    @property
    def max_ejected_volume(self) -> float:
        """Volume ejected by one full crank pull, dV(C_s 2 l) (m^3)."""
        return float(self._volume_table(self.eps_max))

    def __reduce__(self):
        # mappingproxy does not pickle; rebuild from the fields (validated again on load).
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        fields["paper"] = dict(self.paper)
        fields["model"] = dict(self.model)
        fields["free_hull"] = dict(self.free_hull)
        return (_rebuild_prototype, (fields,))

    def replace(self, **changes) -> Prototype:
        """A validated copy with some fields changed (the geometry is shared when sections are)."""
        return dataclasses.replace(self, **changes)

    def warnings(self) -> list[str]:
        """Human-readable warnings where the parameters leave the paper's model behind
        (docs/MODEL.md, sections 1 and 7); ``softjet info`` prints them."""
        out = []
        if self.c_s > 1.0:
            out.append(
                f"C_s = {self.c_s:.4g} > 1 contradicts its meaning: the stretch coefficient says how"
                " far the attachment point moves for a unit of cable, at most as far as the cable"
                " (calibrated values above 1 only make up for the ejected volume)")
        fracs = [self.eps_max / s.radius for s in self.sections]
        beyond = [f"section[{i}] {f:.0%}" for i, f in enumerate(fracs) if f > VALIDATED_STROKE_FRACTION]
        if beyond:
            out.append(
                f"the stroke eps_max = {self.eps_max * 1e3:.1f} mm exceeds the"
                f" {VALIDATED_STROKE_FRACTION:.0%} of the radius for which the paper validated the"
                f" geometry (eps_max / R: {', '.join(beyond)})")
        for i, cs in enumerate(self.cross_sections):
            onset = cs.self_intersection_eps
            if onset is not None and onset < self.eps_max:
                out.append(
                    f"section[{i}]'s lobes overlap from eps = {onset * 1e3:.1f} mm, inside the stroke"
                    f" (eps_max = {self.eps_max * 1e3:.1f} mm): the water area of eq 4 counts the"
                    " overlap twice there")
        return out

    def summary(self) -> dict[str, Any]:
        """The figures ``softjet info`` prints, in SI units and the paper's units."""
        return {
            "name": self.name,
            "source": self.source,
            "crank_length_m": self.crank_length,
            "stretch_coefficient_C_s": self.c_s,
            "loaded_speed_factor_C_tau": self.c_tau,
            "inflation_coefficient_V_e_m_per_s2": self.v_e,
            "nozzle_area_m2": self.nozzle_area,
            "outflow_coefficient_C_f1": self.c_f_out,
            "inflow_coefficient_C_f2": self.c_f_in,
            "thruster_mass_kg": self.mass,
            "added_mass_kg": self.added_mass,
            "drag_coefficient": self.c_d,
            "reference_area_m2": self.a_ref,
            "n_sections": len(self.sections),
            "sections": [dataclasses.asdict(s) for s in self.sections],
            "V_max_m3": self.v_max,
            "V_max_mL": self.v_max * 1e6,
            "eps_max_m": self.eps_max,
            "geometric_limit_m": self.geometric_limit,
            "max_ejected_volume_m3": self.max_ejected_volume,
            "max_ejected_volume_mL": self.max_ejected_volume * 1e6,
            "paper_max_ejected_volume_mL": (
                self.paper.get("max_ejected_volume_ml") * 1e6
                if self.paper.get("max_ejected_volume_ml")
                else None
            ),
            "refill_time_s": self.refill_time,
            "f_sync_pps": self.f_sync,
            "omega_sync_rad_per_s": self.omega_sync,
            "motor_range_pps": list(self.motor_range_pps) if self.motor_range_pps else None,
        }


def _rebuild_prototype(fields: dict[str, Any]) -> Prototype:
    return Prototype(**fields)


@functools.lru_cache(maxsize=256)
def _cross_section(spec: SectionSpec) -> CrossSection:
    return CrossSection(
        spec.radius, spec.cable_angles_deg, spec.fixed_angles_deg, spec.pulley
    )


@dataclasses.dataclass(frozen=True)
class _Geometry:
    cross_sections: tuple[CrossSection, ...]
    limit: float
    volume_table: UniformCubic
    lookup: tuple[np.ndarray, np.ndarray, np.ndarray]


def _section_geometry(i: int, spec: SectionSpec) -> CrossSection:
    try:
        return _cross_section(spec)
    except ParameterError as exc:  # name the file key: section[i].<parameter>
        raise ParameterError(f"section[{i}].{exc.key}", str(exc).split(": ", 1)[1]) from None


@functools.lru_cache(maxsize=64)
def _geometry(sections: tuple[SectionSpec, ...]) -> _Geometry:
    """Eqs 1-5 solved and tabulated for a set of sections (cached: sections are immutable)."""
    css = tuple(_section_geometry(i, s) for i, s in enumerate(sections))
    limit = min(cs.max_contraction for cs in css)
    eps = np.linspace(0.0, limit, 4097)
    ejected = np.zeros_like(eps)
    for spec, cs in zip(sections, css, strict=True):
        ejected = ejected + spec.axial_extent * (cs.area_unstrained - cs.area(eps))
    table = UniformCubic(0.0, limit, ejected)
    grid = np.linspace(0.0, limit, 16385)
    values, slopes = table.value_and_derivative(grid)
    # Kept writeable: np.interp copies read-only tables on every call (4x slower here).
    return _Geometry(css, float(limit), table, (grid, values, slopes))


def prototype_from_mapping(data: Mapping[str, Any], source: str = "") -> Prototype:
    """Build a validated :class:`Prototype` from a parsed prototype file (read by
    :func:`.schema.prototype_fields`)."""
    fields = prototype_fields(data)
    sections = tuple(SectionSpec(**spec) for spec in fields.pop("sections"))
    return Prototype(**fields, sections=sections, source=source)


def load_prototype(name_or_path: str | Path | Prototype) -> Prototype:
    """Load a prototype by name (``"prototype1"``, ``"prototype3-calibrated"``...) or TOML path."""
    if isinstance(name_or_path, Prototype):
        return name_or_path
    path = resolve_prototype_path(name_or_path)
    try:  # utf-8-sig: a byte-order mark (a spreadsheet or Windows editor's) is not an error
        data = tomllib.loads(path.read_text(encoding="utf-8-sig"))
    except UnicodeDecodeError as exc:
        raise ParameterError(
            "(file)", f"{path}: not UTF-8 text (byte 0x{exc.object[exc.start]:02x} at offset"
            f" {exc.start}); save the prototype file as UTF-8") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError("(file)", f"{path}: not valid TOML: {exc}") from None
    return prototype_from_mapping(data, source=str(path))


__all__ = [
    "MU_WATER",
    "RHO_WATER",
    "Prototype",
    "SectionSpec",
    "available_prototypes",
    "load_prototype",
    "prototype_dirs",
    "prototype_from_mapping",
    "prototype_to_toml",
    "resolve_prototype_path",
]
