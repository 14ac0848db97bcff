"""The switch for the optional compiled kernels (numba; ``pip install "softjet-env[fast]"``).

The numpy code of each model is the reference; a compiled kernel is a fast path of it, tested
equal to it (docs/SCALING.md, "Speed"). Kernels are used when numba imports and the environment
variable ``SOFTJET_COMPILED`` is not ``0``; :func:`set_enabled` switches them at run time (the tests
compare both paths in one process). Without numba everything runs on the numpy path.
"""

from __future__ import annotations

import os

try:  # an optional dependency: the environment itself needs only mujoco, gymnasium, numpy, scipy
    import numba as _numba
except ImportError:  # pragma: no cover - exercised where numba is absent
    _numba = None

_enabled = _numba is not None and os.environ.get("SOFTJET_COMPILED", "1").strip() != "0"


def available() -> bool:
    """True when numba is installed (whether or not the kernels are switched on)."""
    return _numba is not None


def enabled() -> bool:
    """True when the compiled kernels are used."""
    return _enabled


def set_enabled(on: bool) -> bool:
    """Switch the compiled kernels on or off; returns the previous setting.

    Switching on without numba raises ImportError naming the extra to install.
    """
    global _enabled
    if on and _numba is None:
        raise ImportError('the compiled kernels need numba: pip install "softjet-env[fast]"')
    previous, _enabled = _enabled, bool(on)
    return previous


def njit(*args, **kwargs):
    """``numba.njit`` (nopython, cached to disk) when numba is installed, else None.

    Modules define their kernels under ``if available():`` so that nothing is compiled or even
    defined without numba; the cache goes to numba's default place (the package's
    ``__pycache__``, or ``NUMBA_CACHE_DIR``), never the current folder.
    """
    if _numba is None:
        return None
    kwargs.setdefault("cache", True)
    return _numba.njit(*args, **kwargs)


__all__ = ["available", "enabled", "njit", "set_enabled"]
