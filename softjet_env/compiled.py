"""numba for the model's kernels, and the switch for the optional compiled loops.

The shell model (eqs 6-8, physics/actuator_kernel.py) and the jet (eqs 10-13, physics/jet.py) are
written once, as scalar kernels decorated with :func:`jit`: numba's ``njit`` (numba is a core
dependency), or, with ``SOFTJET_COMPILED=0`` in the environment when the package is imported, the
same functions run as plain Python (slow; for debugging and stepping through them, like
``NUMBA_DISABLE_JIT`` for this package only). The other kernels (the single simulator's physics
loop, the interval's energy sums) are compiled twins of a Python loop: they run when
:func:`enabled`, which ``SOFTJET_COMPILED=0`` turns off and :func:`set_enabled` switches at run
time (the tests compare both loops in one process); the switch does not change the shell model.
"""

from __future__ import annotations

import os

import numpy as np

try:  # a core dependency; were it missing, the kernels would run as Python (JIT off)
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


#: Whether :func:`jit` compiles: fixed when the package is imported (``SOFTJET_COMPILED``), since
#: the kernels are compiled where they are defined.
JIT = _enabled


def jit(**kwargs):
    """The decorator of the model's scalar kernels: :func:`njit` (``kwargs`` such as ``nogil``),
    or the function itself, run by Python, when ``SOFTJET_COMPILED=0`` was set at import."""
    if JIT:
        return njit(**kwargs)
    return lambda f: f


def vectorize(f):
    """A numpy ufunc of the scalar kernel ``f`` (float64 arguments): ``numba.vectorize`` (compiled
    per argument types on first call, cached), or ``np.vectorize`` when :data:`JIT` is off."""
    f = getattr(f, "py_func", f)  # (a jitted kernel: its Python function)
    if JIT:
        return _numba.vectorize(cache=True)(f)
    return np.vectorize(f, otypes=[float])


__all__ = ["JIT", "available", "enabled", "jit", "njit", "set_enabled", "vectorize"]
