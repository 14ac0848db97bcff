"""Domain randomization from one file: the ranges of every model coefficient, of the sensor
noise, the delays and the current statistics (docs/REALISM.md, section 4).

The file mirrors the prototype file's tables and keys (units in the key names) and adds
``[sensors]``, ``[delays]`` and ``[current]``. Each entry is either ``[low, high]`` in the key's
units, or ``{ relative = r }``: the vehicle's nominal value times (1 - r, 1 + r) (coefficient keys
only). Every range is checked against the key's bound (limits.PROTOTYPE_BOUNDS for the prototype
keys), low <= high; errors name the dotted key and quote the values in its units. Draws are
uniform, integers (delay steps) uniform over low..high inclusive, in the file-independent order
of :data:`KEYS`, from the generator the caller passes (the environments': one per vehicle).

:meth:`RandomizationFile.resolve` gives the absolute SI ranges for one prototype;
:func:`vehicle_variant` turns one draw into the Prototype of that vehicle (for what the batched
backends cannot change between episodes: a held-out vehicle is built, not reset).
"""

from __future__ import annotations

import dataclasses
import difflib
from collections.abc import Mapping
from typing import Any

import numpy as np

from .. import limits, resources
from ..errors import ParameterError
from ..limits import Bound
from ..physics.free_hull import FreeHull
from ..physics.motor import prototype_motor
from ..prototypes.prototype import Prototype
from .delays import MAX_DELAY_STEPS
from .schema import check_tables, load_toml

#: dotted file key -> draw name (SI). The first six are the environments' per-episode
#: coefficients (``Simulator.set_coefficients``: c_s, v_e, c_d, X_AM, C_tau, motor time constant).
COEFFICIENT_KEYS = {
    "shell.stretch_coefficient": "c_s",
    "shell.inflation_coefficient_cm_per_s2": "v_e",
    "hull.drag_coefficient": "c_d",
    "hull.added_mass_g": "x_am",
    "crank.loaded_speed_factor": "c_tau",
    "motor.time_constant_s": "motor_time_constant",
    "hull.mass_g": "mass",
    "hull.buoyancy_offset_mm": "cb_offset",
    "hull.sway_added_mass_g": "m22",
    "hull.pitch_added_inertia_g_mm2": "m55",
    "nozzle.thrust_line_height_mm": "thrust_line_height",
    "motor.torque_constant_mNm_per_A": "torque_constant",
    "motor.resistance_ohm": "resistance",
}
#: The environments' per-episode coefficients (names of envs' DomainRandomization).
EPISODE_COEFFICIENTS = ("c_s", "v_e", "c_d", "x_am", "c_tau", "motor_time_constant")
#: What a vehicle is built with: a held-out vehicle (vehicle_variant), not an episode's draw.
VEHICLE_COEFFICIENTS = ("mass", "cb_offset", "m22", "m55", "thrust_line_height", "torque_constant", "resistance")

_INT = "int"
#: dotted key -> (draw name, bound in the key's units, kind) of the realism entries.
OTHER_KEYS: dict[str, tuple[str, Bound, str]] = {
    "sensors.noise_scale": ("sensor_noise_scale", Bound(0.0, 100.0, low_open=False), "float"),
    "delays.actuation_steps": ("actuation_steps", Bound(0, MAX_DELAY_STEPS, low_open=False, unit="control steps"), _INT),
    "delays.actuation_lag_s": ("actuation_lag", Bound(0.0, 60.0, low_open=False, unit="s"), "float"),
    "delays.sensing_steps": ("sensing_steps", Bound(0, MAX_DELAY_STEPS, low_open=False, unit="control steps"), _INT),
    "delays.sensing_lag_s": ("sensing_lag", Bound(0.0, 60.0, low_open=False, unit="s"), "float"),
    "current.mean_x_m_per_s": ("current_x", Bound(-5.0, 5.0, low_open=False, unit="m/s"), "float"),
    "current.mean_y_m_per_s": ("current_y", Bound(-5.0, 5.0, low_open=False, unit="m/s"), "float"),
    "current.mean_z_m_per_s": ("current_z", Bound(-5.0, 5.0, low_open=False, unit="m/s"), "float"),
    "current.turbulence_intensity_m_per_s": ("turbulence_intensity", Bound(0.0, 1.0, low_open=False, unit="m/s"), "float"),
    "current.turbulence_time_constant_s": ("turbulence_time_constant", Bound(0.0, 3600.0, unit="s"), "float"),
}
#: The draws of the realism models (RealismRuntime; an environment's realism= option).
REALISM_DRAWS = tuple(v[0] for v in OTHER_KEYS.values())
#: Every key a file may give, in the order of the draws.
KEYS = (*COEFFICIENT_KEYS, *OTHER_KEYS)
_TIME_CONSTANT_BOUND = limits.OPTION_BOUNDS["motor_time_constant"]


def _bound(key: str) -> Bound:
    if key == "motor.time_constant_s":
        return _TIME_CONSTANT_BOUND
    if key in OTHER_KEYS:
        return OTHER_KEYS[key][1]
    return limits.PROTOTYPE_BOUNDS[key]


def nominal_coefficients(prototype: Prototype, motor_time_constant: float = 0.05) -> dict[str, float]:
    """The vehicle's nominal value of every :data:`COEFFICIENT_KEYS` draw (SI)."""
    hull = FreeHull.from_prototype(prototype)
    motor = prototype_motor(prototype)
    return {"c_s": prototype.c_s, "v_e": prototype.v_e, "c_d": prototype.c_d, "x_am": prototype.added_mass,
            "c_tau": prototype.c_tau, "motor_time_constant": float(motor_time_constant), "mass": prototype.mass,
            "cb_offset": hull.cb_offset, "m22": float(hull.added_mass[1]), "m55": float(hull.added_mass[4]),
            "thrust_line_height": hull.thrust_line_height, "torque_constant": motor.torque_constant,
            "resistance": motor.resistance}


@dataclasses.dataclass(frozen=True)
class Ranges:
    """Absolute SI ranges {draw name: (low, high)}, in the order of :data:`KEYS`."""

    ranges: Mapping[str, tuple[float, float]]
    integer: frozenset = frozenset()

    def __bool__(self) -> bool:
        return bool(self.ranges)

    def sample(self, rng: np.random.Generator, n: int | None = None) -> dict[str, Any]:
        """One draw per range (scalars, or arrays of ``n``), in a fixed order."""
        out = {}
        for name, (lo, hi) in self.ranges.items():
            if name in self.integer:
                out[name] = (int(rng.integers(int(lo), int(hi) + 1)) if n is None
                             else rng.integers(int(lo), int(hi) + 1, size=n))
            else:
                out[name] = float(rng.uniform(lo, hi)) if n is None else rng.uniform(lo, hi, size=n)
        return out

    def only(self, allowed, user: str, elsewhere: str) -> Ranges:
        """These ranges if every one is in ``allowed`` (draw names), else ParameterError naming the
        first other entry by its file key, ``user`` (who refused it) and ``elsewhere`` (who takes it)."""
        for name in self.ranges:
            if name not in allowed:
                key = next(k for k in KEYS if (COEFFICIENT_KEYS.get(k) or OTHER_KEYS[k][0]) == name)
                raise ParameterError(f"randomization.{key}", f"{user} cannot draw it; {elsewhere}")
        return self

    def episode_spec(self) -> dict[str, tuple[float, float]]:
        """The per-episode coefficients' ranges as the environments' ``domain_randomization``
        mapping (names c_s, v_e, c_d, x_am, c_tau, motor_time_constant)."""
        return {k: v for k, v in self.ranges.items() if k in EPISODE_COEFFICIENTS}


@dataclasses.dataclass(frozen=True)
class RandomizationFile:
    """A read randomization file: {dotted key: ("absolute", low_si, high_si) | ("relative", r)}."""

    entries: Mapping[str, tuple]
    source: str = ""

    def resolve(self, prototype: Prototype, motor_time_constant: float = 0.05) -> Ranges:
        """The absolute SI ranges for ``prototype``; relative entries around its nominal values,
        each checked against its bound (C_s also against the geometry's limit)."""
        nominal = nominal_coefficients(prototype, motor_time_constant)
        out: dict[str, tuple[float, float]] = {}
        ints = set()
        for key in KEYS:
            if key not in self.entries:
                continue
            entry = self.entries[key]
            name = COEFFICIENT_KEYS.get(key) or OTHER_KEYS[key][0]
            if entry[0] == "relative":
                base, r = nominal[name], entry[1]
                lo, hi = sorted((base * (1.0 - r), base * (1.0 + r)))
                b = _bound(key)
                lo, hi = _check_range(key, lo, hi, b, f"{{ relative = {r:g} }} of the nominal {base / b.factor:g} {b.unit}".rstrip())
            else:
                lo, hi = entry[1], entry[2]
            if name == "c_s":
                cap = prototype.geometric_limit / (2.0 * prototype.crank_length)
                if hi > cap:
                    raise ParameterError(f"randomization.{key}", f"high end {hi:g} exceeds the geometric limit of "
                                         f"{prototype.name}, C_s <= {cap:.4g}")
            if key in OTHER_KEYS and OTHER_KEYS[key][2] == _INT:
                ints.add(name)
            out[name] = (lo, hi)
        return Ranges(out, frozenset(ints))


def _check_range(key: str, lo: float, hi: float, bound: Bound, written: str) -> tuple[float, float]:
    ok = bound.contains(lo) and bound.contains(hi) and lo <= hi
    if not ok:
        raise ParameterError(f"randomization.{key}", f"needs low <= high, both in {bound.describe()}, got {written}")
    return lo, hi


def _read_entry(key: str, value) -> tuple:
    b = _bound(key)
    unit = f" {b.unit}" if b.unit else ""
    if isinstance(value, Mapping):
        if key not in COEFFICIENT_KEYS or set(value) != {"relative"}:
            what = "{ relative = r }" if key in COEFFICIENT_KEYS else "[low, high]"
            raise ParameterError(f"randomization.{key}", f"expected {what}, got {dict(value)!r}")
        r = value["relative"]
        if isinstance(r, bool) or not isinstance(r, (int, float)) or not (0.0 <= r < 1.0):
            raise ParameterError(f"randomization.{key}.relative", f"must lie in [0, 1), got {r!r}")
        return ("relative", float(r))
    if (isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)) or len(value) != 2
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)):
        raise ParameterError(f"randomization.{key}", f"expected [low, high] in{unit or ' -'} or {{ relative = r }}, got {value!r}")
    if key in OTHER_KEYS and OTHER_KEYS[key][2] == _INT and any(not isinstance(v, int) for v in value):
        raise ParameterError(f"randomization.{key}", f"expected whole {b.unit}, got {value!r}")
    lo, hi = (float(v) * b.factor for v in value)
    _check_range(key, lo, hi, b, f"[{value[0]!r}, {value[1]!r}]{unit}")
    return ("absolute", lo, hi)


#: The file's tables and their keys.
FILE_TABLES: dict[str, tuple[str, ...]] = {}
for _key in KEYS:
    _table, _name = _key.split(".", 1)
    FILE_TABLES[_table] = (*FILE_TABLES.get(_table, ()), _name)


def randomization_from_mapping(data: Mapping[str, Any], source: str = "") -> RandomizationFile:
    """A :class:`RandomizationFile` from a file's data (tables of entries)."""
    if not isinstance(data, Mapping):
        raise ParameterError("randomization", f"expected a mapping of tables, got {data!r}")
    check_tables(data, tuple(FILE_TABLES), "randomization.")
    entries = {}
    for table, body in data.items():
        if not isinstance(body, Mapping):
            raise ParameterError(f"randomization.{table}", f"expected a table [{table}], got {body!r}")
        allowed = FILE_TABLES[table]
        for name, value in body.items():
            if name not in allowed:
                close = difflib.get_close_matches(name, allowed, n=1, cutoff=0.5)
                hint = f"did you mean {close[0]!r}? " if close else ""
                raise ParameterError(f"randomization.{table}.{name}",
                                     f"unknown key; {hint}allowed keys here: {', '.join(allowed)}")
            entries[f"{table}.{name}"] = _read_entry(f"{table}.{name}", value)
    return RandomizationFile(entries, source)


def load_randomization(path_or_name, *, key: str = "randomization") -> RandomizationFile:
    """Read a randomization file: a path, or the name of a shipped one (``"coefficients"``,
    ``"realism"``, ``"vehicles"``); a missing or malformed file raises naming ``key``."""
    path = resources.resolve("randomization", path_or_name, key=key)
    return randomization_from_mapping(load_toml(path, key), source=str(path))


def vehicle_variant(prototype: Prototype, draw: Mapping[str, float]) -> Prototype:
    """The Prototype of one drawn vehicle: every drawn coefficient of :data:`COEFFICIENT_KEYS`
    written into a copy (the motor time constant is an environment option and stays out). The
    solid volume is kept at the nominal vehicle's, so a drawn mass is a trim error (the vehicle
    sinks or floats), not a re-ballasted vehicle."""
    hull0 = FreeHull.from_prototype(prototype)
    fields = {"c_s": "c_s", "v_e": "v_e", "c_d": "c_d", "x_am": "added_mass", "c_tau": "c_tau", "mass": "mass"}
    changes = {fields[k]: float(v) for k, v in draw.items() if k in fields}
    free = dict(prototype.free_hull)
    free.setdefault("solid_volume", hull0.solid_volume)
    for k in ("cb_offset", "m22", "m55", "thrust_line_height"):
        if k in draw:
            free[k] = float(draw[k])
    model = dict(prototype.model)
    motor = dict(model.get("motor") or ())
    for k in ("torque_constant", "resistance"):
        if k in draw:
            motor[k] = float(draw[k])
    if motor:
        model["motor"] = tuple(sorted(motor.items()))
    return prototype.replace(free_hull=free, model=model, **changes)


__all__ = ["COEFFICIENT_KEYS", "EPISODE_COEFFICIENTS", "REALISM_DRAWS", "VEHICLE_COEFFICIENTS", "FILE_TABLES", "KEYS", "OTHER_KEYS", "RandomizationFile",
           "Ranges", "load_randomization", "nominal_coefficients", "randomization_from_mapping", "vehicle_variant"]
