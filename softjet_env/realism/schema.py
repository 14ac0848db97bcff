"""The realism files' schema: TOML tables whose keys carry their units (``noise_pa``,
``time_constant_s`` ...), read into SI values and checked against bounds as the prototype files
are (:mod:`softjet_env.prototypes.schema`): a mistake raises one
:class:`~softjet_env.errors.ParameterError` naming the dotted key, quoting the value in the key's
own units and saying what is allowed; an unknown key names the closest valid one.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..errors import ParameterError
from ..limits import Bound, check


@dataclasses.dataclass(frozen=True)
class Key:
    """One file key: its bound (in SI, with the key's unit and factor), its kind and default (SI).

    Kinds: ``"number"``, ``"int"`` (an integer in the bound), ``"bool"``, ``"vec3"`` (three
    numbers, each in the bound), ``"list"`` (a list of numbers, each in the bound), ``"choice"``
    (one of ``choices``).
    """

    bound: Bound | None
    default: Any
    kind: str = "number"
    choices: tuple[str, ...] = ()
    doc: str = ""


def _number(key: str, value, bound: Bound) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(key, f"expected a number in {bound.unit or 'the key units'}, got {value!r}")
    return check(key, float(value) * bound.factor, bound, shown_as=f"{value!r} {bound.unit}".rstrip())


def read_key(key: str, value, spec: Key):
    """``value`` as written in the file (the key's units) -> SI, checked."""
    b = spec.bound
    if spec.kind == "bool":
        if not isinstance(value, bool):
            raise ParameterError(key, f"expected true or false, got {value!r}")
        return value
    if spec.kind == "choice":
        if value not in spec.choices:
            raise ParameterError(key, f"must be one of {', '.join(map(repr, spec.choices))}, got {value!r}")
        return value
    if spec.kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParameterError(key, f"must be an integer, got {value!r}")
        return int(_number(key, value, b))
    if spec.kind in ("vec3", "list"):
        if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)) or (
                spec.kind == "vec3" and len(value) != 3):
            what = "three numbers [x, y, z]" if spec.kind == "vec3" else "a list of numbers"
            raise ParameterError(key, f"expected {what} in {b.unit or '-'}, got {value!r}")
        return tuple(_number(f"{key}[{i}]", v, b) for i, v in enumerate(value))
    return _number(key, value, b)


def read_table(where: str, table, schema: Mapping[str, Key]) -> dict[str, Any]:
    """Table ``where`` of a file (a mapping of file keys) -> {file key: SI value}, defaults filled in."""
    if table is None:
        table = {}
    if not isinstance(table, Mapping):
        raise ParameterError(where, f"expected a table [{where}], got {table!r}")
    out = {k: spec.default for k, spec in schema.items()}
    for key, value in table.items():
        if key not in schema:
            close = difflib.get_close_matches(key, schema, n=1, cutoff=0.5)
            hint = f"did you mean {close[0]!r}? " if close else ""
            raise ParameterError(f"{where}.{key}", f"unknown key; {hint}allowed keys here: {', '.join(schema)}")
        out[key] = read_key(f"{where}.{key}", value, schema[key])
    return out


def check_tables(data: Mapping[str, Any], allowed, where: str = "") -> None:
    """Refuse a top-level table of a file that ``allowed`` does not list (closest name named)."""
    for name in data:
        if name not in allowed:
            close = difflib.get_close_matches(name, allowed, n=1, cutoff=0.5)
            hint = f"did you mean [{close[0]}]? " if close else ""
            raise ParameterError(f"{where}{name}", f"unknown table; {hint}allowed: {', '.join(allowed)}")


def load_toml(path, key: str) -> dict[str, Any]:
    """A TOML file as a dict; a missing or malformed file raises ParameterError(``key``)."""
    p = Path(path).expanduser()
    if not p.is_file():
        raise ParameterError(key, f"no file at {str(path)!r}")
    try:
        return tomllib.loads(p.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ParameterError(key, f"{p.name} is not valid TOML: {exc}") from None


def describe(schema: Mapping[str, Key]) -> list[tuple[str, str, str]]:
    """(key, default in the key's units, doc) rows, for docs/REALISM.md's tables."""
    rows = []
    for k, spec in schema.items():
        d = spec.default
        if spec.bound is not None and isinstance(d, (int, float)) and not isinstance(d, bool):
            shown = f"{d / spec.bound.factor:g}"
        elif spec.bound is not None and isinstance(d, tuple):
            shown = "[" + ", ".join(f"{v / spec.bound.factor:g}" for v in d) + "]"
        else:
            shown = str(d).lower() if isinstance(d, bool) else str(d)
        rows.append((k, shown, spec.doc))
    return rows


#: A few bounds the tables share (SI; the unit and factor are the key's).
def nonneg(unit: str = "", factor: float = 1.0, high: float = math.inf) -> Bound:
    return Bound(0.0, high, low_open=False, unit=unit, factor=factor)


def positive(unit: str = "", factor: float = 1.0, high: float = math.inf) -> Bound:
    return Bound(0.0, high, low_open=True, unit=unit, factor=factor)


__all__ = ["Key", "check_tables", "describe", "load_toml", "nonneg", "positive", "read_key", "read_table"]
