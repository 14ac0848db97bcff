"""The realism file: what a vehicle senses, how late it acts and senses, and the water it swims in.

One TOML file (the shipped example is ``assets/realism/default.toml``; docs/REALISM.md documents
every key) with the sensor tables of :mod:`.sensors`, ``[delays]`` (:mod:`.delays`) and
``[current]`` (:mod:`.currents`); every table is optional and every key has a default, so ``{}``
is a file that changes nothing. :func:`load_realism` reads and checks it (errors name the dotted
key and quote the value in its units).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from .. import resources
from ..errors import ParameterError
from .currents import CURRENT_SCHEMA
from .delays import MAX_DELAY_STEPS
from .schema import Key, check_tables, load_toml, nonneg, read_table
from .sensors import SENSOR_SCHEMA, read_sensor_tables, sensor_specs

#: The ``[delays]`` table (SI defaults).
DELAY_SCHEMA: dict[str, Key] = {
    "actuation_steps": Key(nonneg("control steps", high=MAX_DELAY_STEPS), 0, "int",
                           doc="dead time d_a of the crank command (eq D1)"),
    "actuation_lag_s": Key(nonneg("s", high=60.0), 0.0, doc="lag tau_a of the crank command (eq D2)"),
    "sensing_steps": Key(nonneg("control steps", high=MAX_DELAY_STEPS), 0, "int",
                         doc="dead time d_s of every reading"),
    "sensing_lag_s": Key(nonneg("s", high=60.0), 0.0, doc="lag tau_s of every reading"),
}

TABLES = (*SENSOR_SCHEMA, "delays", "current")


@dataclasses.dataclass(frozen=True)
class Realism:
    """A read realism file, SI: ``sensors`` {table: {key: value}}, ``delays`` and ``current`` tables."""

    sensors: Mapping[str, Mapping[str, Any]]
    delays: Mapping[str, Any]
    current: Mapping[str, Any]
    source: str = ""

    def sensor_specs(self, control_dt: float):
        """The enabled sensors' channel parameters at control step ``control_dt`` (s)."""
        return sensor_specs(self.sensors, control_dt)

    @property
    def any_sensor(self) -> bool:
        return any(t["enabled"] for t in self.sensors.values())

    @property
    def any_delay(self) -> bool:
        return any(v for v in self.delays.values())


def realism_from_mapping(data: Mapping[str, Any], source: str = "") -> Realism:
    """A :class:`Realism` from a file's data (a dict as tomllib reads it)."""
    if not isinstance(data, Mapping):
        raise ParameterError("realism", f"expected a mapping of tables, got {data!r}")
    check_tables(data, TABLES)
    return Realism(sensors=read_sensor_tables(data), delays=read_table("delays", data.get("delays"), DELAY_SCHEMA),
                   current=read_table("current", data.get("current"), CURRENT_SCHEMA), source=source)


def load_realism(path_or_name) -> Realism:
    """Read a realism file: a path, or the name of a shipped one (``"default"``)."""
    path = resources.resolve("realism", path_or_name, key="realism")
    return realism_from_mapping(load_toml(path, "realism"), source=str(path))


def shipped_realism_files() -> list[str]:
    return resources.available("realism")


__all__ = ["DELAY_SCHEMA", "Realism", "TABLES", "load_realism", "realism_from_mapping", "shipped_realism_files"]

