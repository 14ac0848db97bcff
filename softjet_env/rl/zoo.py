"""rl-zoo3's hyper-parameter conventions, read once: dict-valued strings and the ``normalize`` entry.

Used by training (``softjet train``), policy loading (was a run normalized?) and the residual
spec of a config; imports nothing but the errors.
"""

from __future__ import annotations

from typing import Any

from ..errors import ParameterError


def zoo_dict(value, key: str, names: dict[str, Any] | None = None) -> dict[str, Any]:
    """An rl-zoo3 dict-valued entry as a dict: a mapping, None ({}), or a string such as
    ``"dict(norm_obs=True)"`` evaluated as rl-zoo3 does, without builtins (``names``: what the
    string may name besides ``dict``, e.g. torch's ``nn`` in ``policy_kwargs``)."""
    if value is None:
        return {}
    if isinstance(value, dict):
        return dict(value)
    try:
        out = eval(str(value), {"dict": dict, **(names or {}), "__builtins__": {}}, {})  # noqa: S307
    except Exception as exc:
        raise ParameterError(key, f"cannot evaluate {value!r}: {exc}") from None
    if not isinstance(out, dict):
        raise ParameterError(key, f"must evaluate to a dict, got {out!r}")
    return out


def normalize_setting(value) -> tuple[bool, dict[str, Any]]:
    """rl-zoo3's ``normalize`` entry: (whether VecNormalize wraps the env, its keyword arguments);
    a bool, or a dict string of VecNormalize's arguments (``"dict(norm_obs=True, norm_reward=False)"``,
    which means True). The one reading, for training and for loading a policy."""
    if isinstance(value, (str, dict)):
        return True, zoo_dict(value, "normalize")
    return bool(value), {}


__all__ = ["normalize_setting", "zoo_dict"]
