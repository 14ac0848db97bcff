"""The paper's readings of the actuator, as model options (docs/MODEL.md, section 3a).

A leaf: the prototype schema, the environment configuration and the actuator validate against the
same table without importing the actuator (or anything above physics).
"""

from __future__ import annotations

from ..errors import ParameterError

#: The readings of the paper this model offers (docs/MODEL.md, section 3a); the first is the default.
READINGS = {
    "reengagement": ("profile", "ratchet"),
    "refill": ("held", "free"),
    "loaded_speed": ("ratio", "drop", "motor"),
}


def check_reading(name: str, value) -> str:
    """``value`` if it is one of the readings of ``name``, else a ParameterError listing them."""
    allowed = READINGS[name]
    if value not in allowed:
        raise ParameterError(name, f"must be one of {', '.join(repr(a) for a in allowed)}, got {value!r}")
    return value


__all__ = ["READINGS", "check_reading"]
