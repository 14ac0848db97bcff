"""The prototype file schema: TOML whose keys carry their units (``length_mm``, ``mass_g`` ...),
its reader and writer, and the validation of a :class:`~.prototype.Prototype` against the one table
of physical bounds, :data:`softjet_env.limits.PROTOTYPE_BOUNDS` (shared with ``softjet info`` and
the environments).

The reader (:func:`prototype_fields`) checks every key and converts to SI; :mod:`.prototype` builds
the immutable Prototype from its fields (``prototype_from_mapping``, ``load_prototype``), so this
module never imports that one (no import cycle). Any mistake raises
a single :class:`~softjet_env.errors.ParameterError` naming the dotted key, the value in the key's
own units and what is allowed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import limits, resources
from ..errors import ParameterError
from ..physics.added_mass import spheroid_added_mass
from ..physics.readings import check_reading

if TYPE_CHECKING:
    from .prototype import Prototype

def prototype_dirs() -> list[Path]:
    """The folder of the shipped prototype files (installed package, or the checkout's assets/)."""
    d = resources.resource_dir("prototype")
    return [] if d is None else [d]


def available_prototypes() -> list[str]:
    """Names of the shipped prototypes (``prototype1`` ... and their ``-calibrated`` variants)."""
    return resources.available("prototype")


# --------------------------------------------------------------------------------------------
# The file schema: key -> (unit factor to SI, kind). Kinds: "pos" (finite > 0), "nonneg",
# "frac" (0 < x <= 1), "any" (finite), "str", "angles", "point", "range".
_SCHEMA: dict[str, dict[str, tuple[float, str]]] = {
    "": {"name": (1.0, "str"), "description": (1.0, "str")},
    "crank": {
        "length_mm": (1e-3, "pos"),
        "loaded_speed_factor": (1.0, "frac"),
        "motor_range_pps": (1.0, "range"),
    },
    "shell": {
        "length_mm": (1e-3, "pos"),
        "stretch_coefficient": (1.0, "pos"),
        "inflation_coefficient_cm_per_s2": (1e-2, "pos"),
        "max_water_volume_ml": (1e-6, "pos"),
        "rubber_density_g_per_cm3": (1e3, "pos"),
    },
    "section": {
        "radius_mm": (1e-3, "pos"),
        "axial_extent_mm": (1e-3, "pos"),
        "cable_angles_deg": (1.0, "angles"),
        "fixed_angles_deg": (1.0, "angles"),
        "pulley_mm": (1e-3, "point"),
    },
    "jet": {
        "nozzle_area_mm2": (1e-6, "pos"),
        "outflow_coefficient": (1.0, "frac"),
        "inflow_coefficient": (1.0, "frac"),
    },
    "hull": {
        "mass_g": (1e-3, "pos"),
        "added_mass_g": (1e-3, "nonneg"),
        "drag_coefficient": (1.0, "pos"),
        "added_mass_rule": (1.0, "str"),
        # the 6-DOF hull's (docs/MODEL_6DOF.md, "Prototype file keys"); optional
        "buoyancy_offset_mm": (1e-3, "nonneg"),
        "solid_volume_ml": (1e-6, "pos"),
        "sway_added_mass_g": (1e-3, "nonneg"),
        "pitch_added_inertia_g_mm2": (1e-9, "nonneg"),
    },
    # The 6-DOF hull's nozzle (docs/MODEL_6DOF.md); every key optional.
    "nozzle": {
        "steerable": (1.0, "bool"),
        "limit_deg": (math.pi / 180.0, "nonneg"),
        "time_constant_s": (1.0, "nonneg"),
        "thrust_line_height_mm": (1e-3, "any"),
    },
    "paper": {
        "max_ejected_volume_ml": (1e-6, "pos"),
        "validation_frequencies_pps": (1.0, "range"),
        "validation_omega_rad_per_s": (1.0, "pos"),
        "validation_pulse_rate_pps": (1.0, "pos"),
    },
    # The paper's readings (docs/MODEL.md, section 3); every key optional.
    "model": {
        "reengagement": (1.0, "str"),
        "refill": (1.0, "str"),
        "loaded_speed": (1.0, "str"),
        "speed_drop_rad_per_s": (1.0, "nonneg"),
        "mean_speed": (1.0, "str"),
    },
    # The DC gear motor of the "motor" reading (physics/motor.py DCMotor); every key optional,
    # absent keys take physics.motor.default_motor()'s.
    "motor": {
        "torque_constant_mNm_per_A": (1e-3, "pos"),
        "resistance_ohm": (1.0, "pos"),
        "gear_ratio": (1.0, "pos"),
        "viscous_friction_uNm_s_per_rad": (1e-6, "nonneg"),
    },
}
_TABLES = ("crank", "shell", "section", "jet", "hull", "paper", "model", "motor", "nozzle")
_OPTIONAL: dict[str, set[str]] = {
    "": {"description"},
    "crank": {"motor_range_pps"},
    "shell": {"rubber_density_g_per_cm3"},
    "section": {"fixed_angles_deg"},
    "jet": set(),
    "hull": {"added_mass_g", "added_mass_rule", "buoyancy_offset_mm", "solid_volume_ml", "sway_added_mass_g",
             "pitch_added_inertia_g_mm2"},
    "paper": set(_SCHEMA["paper"]),
    "model": set(_SCHEMA["model"]),
    "motor": set(_SCHEMA["motor"]),
    "nozzle": set(_SCHEMA["nozzle"]),
}
#: X_AM rules of ``[hull] added_mass_rule`` (docs/MODEL.md, section 5): the tables' value, or the
#: paper's prolate-spheroid rule (surge k1 of a 2 R_1 by L spheroid, physics/added_mass.py).
ADDED_MASS_RULES = ("table", "spheroid")


def spheroid_added_mass_kg(shell_length: float, radius: float) -> float:
    """X_AM (kg) of the paper's rule: Lamb's surge added mass k1 rho (4/3) pi (L/2) R_1^2 of the
    prolate spheroid of semi-axes L/2 and R_1 (m); about 57 g for P1 and P3, 103 g for P2."""
    a, b = 0.5 * shell_length, radius
    if a < b:
        raise ParameterError("hull.added_mass_rule", f"'spheroid' needs L/2 >= R_1 (a prolate spheroid), got L/2 = {a * 1e3:g} mm, R_1 = {b * 1e3:g} mm")
    return float(spheroid_added_mass(a, b).m11)


#: [model] file key -> Prototype.model key (SI).
_MODEL_KEYS = {"reengagement": "reengagement", "refill": "refill", "loaded_speed": "loaded_speed",
               "speed_drop_rad_per_s": "speed_drop", "mean_speed": "mean_speed"}
#: The mean speed a run reports (docs/MODEL.md section 3b; softjet_env/paper/mean_speed.py).
MEAN_SPEED_READINGS = ("run", "steady")
#: [motor] file key -> physics.motor.DCMotor field (SI), kept in ``Prototype.model["motor"]``.
_MOTOR_KEYS = {"torque_constant_mNm_per_A": "torque_constant", "resistance_ohm": "resistance",
               "gear_ratio": "gear_ratio", "viscous_friction_uNm_s_per_rad": "viscous_friction"}


def validate_motor(motor) -> tuple[tuple[str, float], ...]:
    """The ``[motor]`` table (SI, DCMotor field names; a mapping or (key, value) pairs) checked
    against limits.PROTOTYPE_BOUNDS; errors name the file key and quote the value in its units.
    Returned as sorted (field, value) pairs: immutable and picklable inside a frozen Prototype."""
    try:
        items = dict(motor).items()
    except (TypeError, ValueError):
        raise ParameterError("motor", f"expected a table [motor], got {motor!r}") from None
    fields = {v: k for k, v in _MOTOR_KEYS.items()}
    out = {}
    for key, value in items:
        if key not in fields:
            raise ParameterError(f"motor.{key}", f"unknown key; allowed keys here: {', '.join(sorted(fields))}")
        dotted = f"motor.{fields[key]}"
        out[key] = limits.check(dotted, _number(dotted, value))
    return tuple(sorted(out.items()))


def validate_model(model: Mapping[str, Any]) -> dict[str, Any]:
    """The ``[model]`` readings as a dict (SI keys), each checked against physics/actuator.py's
    physics/readings.py's
    READINGS (unknown values listed) and the speed drop against the crank-speed bound."""
    out = dict(model)
    for key, value in out.items():
        dotted = f"model.{next((k for k, v in _MODEL_KEYS.items() if v == key), key)}"
        if key == "speed_drop":
            out[key] = limits.check("model.speed_drop_rad_per_s", _number(dotted, value))
        elif key == "added_mass_rule":  # set by [hull] added_mass_rule
            if value not in ADDED_MASS_RULES:
                raise ParameterError("hull.added_mass_rule", f"must be one of {', '.join(map(repr, ADDED_MASS_RULES))}, got {value!r}")
        elif key == "motor":  # set by the [motor] table
            out[key] = validate_motor(value)
        elif key == "mean_speed":
            if value not in MEAN_SPEED_READINGS:
                raise ParameterError(dotted, f"must be one of {', '.join(map(repr, MEAN_SPEED_READINGS))}, got {value!r}")
        elif key in ("reengagement", "refill", "loaded_speed"):
            try:
                check_reading(key, value)
            except ParameterError as exc:
                raise ParameterError(dotted, str(exc).split(": ", 1)[1]) from None
        else:
            raise ParameterError(f"model.{key}", f"unknown key; allowed keys here: {', '.join(sorted(_MODEL_KEYS))}")
    return out


#: The 6-DOF hull's file keys -> Prototype.free_hull keys (SI; FreeHull.from_prototype's keywords).
FREE_HULL_KEYS = {
    "hull.buoyancy_offset_mm": "cb_offset",
    "hull.solid_volume_ml": "solid_volume",
    "hull.sway_added_mass_g": "m22",
    "hull.pitch_added_inertia_g_mm2": "m55",
    "nozzle.steerable": "steerable_nozzle",
    "nozzle.limit_deg": "nozzle_limit",
    "nozzle.time_constant_s": "nozzle_time_constant",
    "nozzle.thrust_line_height_mm": "thrust_line_height",
}


def validate_free_hull(values: Mapping[str, Any]) -> dict[str, Any]:
    """The 6-DOF hull's keys (SI) as a dict, each within its bound in limits.PROTOTYPE_BOUNDS
    (errors name the file key and quote the value in its units)."""
    file_key = {v: k for k, v in FREE_HULL_KEYS.items()}
    out = dict(values)
    for key, value in out.items():
        if key not in file_key:
            raise ParameterError(f"free_hull.{key}", f"unknown key; allowed: {', '.join(sorted(file_key))}")
        dotted = file_key[key]
        if key == "steerable_nozzle":
            if not isinstance(value, (bool, np.bool_)):
                raise ParameterError(dotted, f"expected true or false, got {value!r}")
            out[key] = bool(value)
        else:
            out[key] = limits.check(dotted, value)
    return out


# -- validation against limits.PROTOTYPE_BOUNDS -------------------------------------------------
#: Prototype attribute -> dotted file key (its bound in limits.PROTOTYPE_BOUNDS).
_FIELD_KEYS = {
    "crank_length": "crank.length_mm",
    "c_tau": "crank.loaded_speed_factor",
    "shell_length": "shell.length_mm",
    "c_s": "shell.stretch_coefficient",
    "v_e": "shell.inflation_coefficient_cm_per_s2",
    "v_max": "shell.max_water_volume_ml",
    "rubber_density": "shell.rubber_density_g_per_cm3",
    "nozzle_area": "jet.nozzle_area_mm2",
    "c_f_out": "jet.outflow_coefficient",
    "c_f_in": "jet.inflow_coefficient",
    "mass": "hull.mass_g",
    "added_mass": "hull.added_mass_g",
    "c_d": "hull.drag_coefficient",
}


def validate_fields(p: Prototype) -> None:
    """Every coefficient within its bound, the sections well formed (before the geometry is solved)."""
    for field, key in _FIELD_KEYS.items():
        limits.check(key, getattr(p, field))
    if not p.sections:
        raise ParameterError("section", "at least one [[section]] is required")
    for i, spec in enumerate(p.sections):
        where = f"section[{i}]"
        limits.check(f"{where}.radius_mm", spec.radius, limits.PROTOTYPE_BOUNDS["section.radius_mm"])
        limits.check(f"{where}.axial_extent_mm", spec.axial_extent,
                     limits.PROTOTYPE_BOUNDS["section.axial_extent_mm"])
        for name, angles in (
            ("cable_angles_deg", spec.cable_angles_deg),
            ("fixed_angles_deg", spec.fixed_angles_deg),
        ):
            a = np.asarray(angles, dtype=float)
            if a.size and (np.any(a < 0.0) or np.any(a >= 360.0)):
                raise ParameterError(f"{where}.{name}", f"angles must lie in [0, 360), got {list(angles)}")
            if np.any(np.diff(a) <= 0.0):
                raise ParameterError(
                    f"{where}.{name}",
                    f"angles must be strictly increasing (no duplicates), got {list(angles)}",
                )
        if set(spec.cable_angles_deg) & set(spec.fixed_angles_deg):
            raise ParameterError(
                f"{where}.fixed_angles_deg", "a fixed spot cannot share an angle with a cable"
            )
        r = math.hypot(*spec.pulley)
        if r >= spec.radius:
            raise ParameterError(
                f"{where}.pulley_mm",
                f"the pulley must lie inside the section: distance from centre {r * 1e3:.3f} mm"
                f" must be < radius_mm = {spec.radius * 1e3:.3f}",
            )
    if p.motor_range_pps is not None:
        lo, hi = p.motor_range_pps
        if not (0.0 < lo <= hi <= limits.MAX_PULSE_RATE_PPS):
            raise ParameterError(
                "crank.motor_range_pps",
                f"expected [low, high] with 0 < low <= high <= {limits.MAX_PULSE_RATE_PPS:g} pps,"
                f" got {list(p.motor_range_pps)} pps")


def validate_contraction(p: Prototype) -> None:
    """The crank's full pull within the sections' geometric limit, the water volume positive."""
    if p.eps_max > p.geometric_limit:
        raise ParameterError(
            "shell.stretch_coefficient",
            f"C_s * 2 * crank.length_mm = {p.eps_max * 1e3:.3f} mm exceeds the geometric limit"
            f" {p.geometric_limit * 1e3:.3f} mm of the sections; C_s must be <="
            f" {p.geometric_limit / (2 * p.crank_length):.4f}",
        )
    if p.max_ejected_volume >= p.v_max:
        raise ParameterError(
            "shell.max_water_volume_ml",
            f"must exceed the maximum ejected volume {p.max_ejected_volume * 1e6:.1f} mL so that"
            " water volume stays positive, got {:g} mL".format(p.v_max * 1e6),
        )


def _number(key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(key, f"expected a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(key, f"expected a finite number, got {value!r}")
    return value


def _read_table(table: Mapping[str, Any], group: str, prefix: str, out: dict[str, Any]) -> None:
    schema = _SCHEMA[group]
    for key, value in table.items():
        dotted = f"{prefix}{key}"
        if group == "" and isinstance(value, (dict, list)):
            continue  # sub-tables are read on their own
        if group == "" and key in _TABLES:
            raise ParameterError(dotted, f"expected a table [{key}]" + ("" if key != "section" else
                                 " (one or more [[section]] tables)") + f", got {value!r}")
        if key not in schema:
            allowed = ", ".join(sorted(schema))
            raise ParameterError(dotted, f"unknown key; allowed keys here: {allowed}")
        factor, kind = schema[key]
        if kind == "bool":
            if not isinstance(value, bool):
                raise ParameterError(dotted, f"expected true or false, got {value!r}")
            out[key] = value
        elif kind == "str":
            if not isinstance(value, str):
                raise ParameterError(dotted, f"expected a string, got {value!r}")
            out[key] = value
        elif kind in ("angles", "point", "range"):
            if not isinstance(value, list):
                raise ParameterError(dotted, f"expected a list of numbers, got {value!r}")
            nums = [_number(f"{dotted}[{i}]", v) * factor for i, v in enumerate(value)]
            if kind == "point" and len(nums) != 2:
                raise ParameterError(dotted, f"expected two coordinates [y, z], got {value!r}")
            if kind == "range" and len(nums) != 2:
                raise ParameterError(dotted, f"expected [low, high], got {value!r}")
            out[key] = tuple(nums)
        else:
            out[key] = _number(dotted, value) * factor
    for key in schema:
        if key not in out and key not in _OPTIONAL[group]:
            raise ParameterError(f"{prefix}{key}", "missing required key")


def prototype_fields(data: Mapping[str, Any]) -> dict[str, Any]:
    """The :class:`~.prototype.Prototype` keyword arguments a parsed prototype file gives, in SI
    (``sections``: one dict of :class:`~.prototype.SectionSpec` keyword arguments per
    ``[[section]]``); :func:`~.prototype.prototype_from_mapping` builds and validates the object.
    """
    if not isinstance(data, Mapping):
        raise ParameterError("(file)", "a prototype file is a TOML table")
    allowed_tables = set(_TABLES)
    for key, value in data.items():
        if isinstance(value, (dict, list)) and key not in allowed_tables and key not in _SCHEMA[""]:
            raise ParameterError(key, f"unknown table; allowed: {', '.join(sorted(allowed_tables))}")
    top: dict[str, Any] = {}
    _read_table(data, "", "", top)
    groups: dict[str, dict[str, Any]] = {}
    for group in ("crank", "shell", "jet", "hull"):
        if group not in data:
            raise ParameterError(group, f"missing required table [{group}]")
        if not isinstance(data[group], dict):
            raise ParameterError(group, f"expected a table [{group}]")
        groups[group] = {}
        _read_table(data[group], group, f"{group}.", groups[group])
    paper: dict[str, Any] = {}
    if "paper" in data:
        if not isinstance(data["paper"], dict):
            raise ParameterError("paper", "expected a table [paper]")
        _read_table(data["paper"], "paper", "paper.", paper)
    model: dict[str, Any] = {}
    if "model" in data:
        if not isinstance(data["model"], dict):
            raise ParameterError("model", "expected a table [model]")
        raw_model: dict[str, Any] = {}
        _read_table(data["model"], "model", "model.", raw_model)
        model = {_MODEL_KEYS[k]: v for k, v in raw_model.items()}
    if "motor" in data:
        if not isinstance(data["motor"], dict):
            raise ParameterError("motor", "expected a table [motor]")
        raw_motor: dict[str, Any] = {}
        _read_table(data["motor"], "motor", "motor.", raw_motor)
        model["motor"] = {_MOTOR_KEYS[k]: v for k, v in raw_motor.items()}
    nozzle: dict[str, Any] = {}
    if "nozzle" in data:
        if not isinstance(data["nozzle"], dict):
            raise ParameterError("nozzle", "expected a table [nozzle]")
        _read_table(data["nozzle"], "nozzle", "nozzle.", nozzle)
    raw_sections = data.get("section")
    if not isinstance(raw_sections, list) or not raw_sections:
        raise ParameterError("section", "expected one or more [[section]] tables")
    sections = []
    for i, raw in enumerate(raw_sections):
        if not isinstance(raw, dict):
            raise ParameterError(f"section[{i}]", "expected a table")
        vals: dict[str, Any] = {}
        _read_table(raw, "section", f"section[{i}].", vals)
        sections.append(
            dict(
                radius=vals["radius_mm"],
                axial_extent=vals["axial_extent_mm"],
                cable_angles_deg=tuple(vals["cable_angles_deg"]),
                fixed_angles_deg=tuple(vals.get("fixed_angles_deg", ())),
                pulley=tuple(vals["pulley_mm"]),
            )
        )
    c, s, j, h = groups["crank"], groups["shell"], groups["jet"], groups["hull"]
    rule = h.get("added_mass_rule", "table")
    if rule not in ADDED_MASS_RULES:
        raise ParameterError("hull.added_mass_rule", f"must be one of {', '.join(map(repr, ADDED_MASS_RULES))}, got {rule!r}")
    if rule == "table" and "added_mass_g" not in h:
        raise ParameterError("hull.added_mass_g", "missing required key (or set added_mass_rule = \"spheroid\")")
    if rule == "spheroid":
        if "added_mass_g" in h:
            raise ParameterError("hull.added_mass_g", "give either added_mass_g or added_mass_rule = \"spheroid\", not both")
        h["added_mass_g"] = spheroid_added_mass_kg(s["length_mm"], sections[0]["radius"])
        model["added_mass_rule"] = "spheroid"
    found = {**{f"hull.{k}": v for k, v in h.items()}, **{f"nozzle.{k}": v for k, v in nozzle.items()}}
    free_hull = {si: found[fk] for fk, si in FREE_HULL_KEYS.items() if fk in found}
    return dict(
        name=top["name"],
        description=top.get("description", ""),
        crank_length=c["length_mm"],
        c_tau=c["loaded_speed_factor"],
        c_s=s["stretch_coefficient"],
        v_e=s["inflation_coefficient_cm_per_s2"],
        v_max=s["max_water_volume_ml"],
        nozzle_area=j["nozzle_area_mm2"],
        c_f_out=j["outflow_coefficient"],
        c_f_in=j["inflow_coefficient"],
        mass=h["mass_g"],
        added_mass=h["added_mass_g"],
        c_d=h["drag_coefficient"],
        shell_length=s["length_mm"],
        rubber_density=s.get("rubber_density_g_per_cm3", 1070.0),
        sections=tuple(sections),
        motor_range_pps=c.get("motor_range_pps"),
        paper=paper,
        model=model,
        free_hull=free_hull,
    )


def resolve_prototype_path(name_or_path: str | Path) -> Path:
    """Path of a prototype given by name (``prototype3``) or by a file path."""
    return resources.resolve("prototype", name_or_path)


# --------------------------------------------------------------------------------------------
def _fmt(v: Any) -> str:
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return repr(round(float(v), 12))


def _fmt_free(file_key: str, v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    group, key = file_key.split(".")
    return _fmt(v / _SCHEMA[group][key][0])


def prototype_to_toml(p: Prototype, header: str = "") -> str:
    """Serialize a prototype back to the file format (units in key names)."""
    lines = [f"# {line}" for line in header.splitlines()] if header else []
    lines += [f"name = {_fmt(p.name)}", f"description = {_fmt(p.description)}", ""]
    lines += ["[crank]", f"length_mm = {_fmt(p.crank_length * 1e3)}",
              f"loaded_speed_factor = {_fmt(p.c_tau)}"]
    if p.motor_range_pps:
        lines.append(f"motor_range_pps = {_fmt(list(p.motor_range_pps))}")
    lines += ["", "[shell]", f"length_mm = {_fmt(p.shell_length * 1e3)}",
              f"stretch_coefficient = {_fmt(p.c_s)}",
              f"inflation_coefficient_cm_per_s2 = {_fmt(p.v_e * 1e2)}",
              f"max_water_volume_ml = {_fmt(p.v_max * 1e6)}",
              f"rubber_density_g_per_cm3 = {_fmt(p.rubber_density * 1e-3)}", ""]
    lines += ["[jet]", f"nozzle_area_mm2 = {_fmt(p.nozzle_area * 1e6)}",
              f"outflow_coefficient = {_fmt(p.c_f_out)}",
              f"inflow_coefficient = {_fmt(p.c_f_in)}", ""]
    spheroid = p.model.get("added_mass_rule") == "spheroid"
    lines += ["[hull]", f"mass_g = {_fmt(p.mass * 1e3)}",
              'added_mass_rule = "spheroid"' if spheroid else f"added_mass_g = {_fmt(p.added_mass * 1e3)}",
              f"drag_coefficient = {_fmt(p.c_d)}"]
    free = {fk: p.free_hull[si] for fk, si in FREE_HULL_KEYS.items() if si in p.free_hull}
    for fk, v in free.items():
        if fk.startswith("hull."):
            lines.append(f"{fk[5:]} = {_fmt_free(fk, v)}")
    lines.append("")
    nozzle = [fk for fk in free if fk.startswith("nozzle.")]
    if nozzle:
        lines += ["[nozzle]", *(f"{fk[7:]} = {_fmt_free(fk, free[fk])}" for fk in nozzle), ""]
    for s in p.sections:
        lines += ["[[section]]", f"radius_mm = {_fmt(s.radius * 1e3)}",
                  f"axial_extent_mm = {_fmt(s.axial_extent * 1e3)}",
                  f"cable_angles_deg = {_fmt(list(s.cable_angles_deg))}"]
        if s.fixed_angles_deg:
            lines.append(f"fixed_angles_deg = {_fmt(list(s.fixed_angles_deg))}")
        lines += [f"pulley_mm = {_fmt([s.pulley[0] * 1e3, s.pulley[1] * 1e3])}", ""]
    if p.paper:
        lines.append("[paper]")
        for key, value in p.paper.items():
            factor = _SCHEMA["paper"][key][0]
            if isinstance(value, tuple):
                lines.append(f"{key} = {_fmt([v / factor for v in value])}")
            else:
                lines.append(f"{key} = {_fmt(value / factor)}")
        lines.append("")
    if set(p.model) - {"added_mass_rule", "motor"}:
        lines.append("[model]")
        for file_key, key in _MODEL_KEYS.items():
            if key in p.model and key != "added_mass_rule":
                lines.append(f"{file_key} = {_fmt(p.model[key])}")
        lines.append("")
    if p.model.get("motor"):
        lines.append("[motor]")
        motor = dict(p.model["motor"])
        for file_key, key in _MOTOR_KEYS.items():
            if key in motor:
                lines.append(f"{file_key} = {_fmt(motor[key] / _SCHEMA['motor'][file_key][0])}")
        lines.append("")
    return "\n".join(lines)


__all__ = [
    "available_prototypes",
    "prototype_dirs",
    "prototype_fields",
    "prototype_to_toml",
    "resolve_prototype_path",
    "validate_contraction",
    "validate_fields",
    "validate_free_hull",
    "validate_model",
    "validate_motor",
]
