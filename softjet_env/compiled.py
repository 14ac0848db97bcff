"""numba for the model's kernels, and the switch for the optional compiled loops.

The shell model (eqs 6-8, physics/actuator_kernel.py) and the jet (eqs 10-13, physics/jet.py) are
written once, as scalar kernels decorated with :func:`jit`: numba's ``njit`` (numba is a core
dependency), or, with ``SOFTJET_COMPILED=0`` in the environment when the package is imported, the
same functions run as plain Python (slow; for debugging and stepping through them, like
``NUMBA_DISABLE_JIT`` for this package only). The other kernels (the single simulator's physics
loop, the interval's energy sums) are compiled twins of a Python loop: they run when
:func:`enabled`, which ``SOFTJET_COMPILED=0`` turns off and :func:`set_enabled` switches at run
time (the tests compare both loops in one process); the switch does not change the shell model.

The first use compiles the kernels (about 10 s, 20 s on a busy 2-core machine) and caches them in
:func:`cache_dir` (``$XDG_CACHE_HOME/softjet_env/numba``, else ``~/.cache/softjet_env/numba``;
``NUMBA_CACHE_DIR`` overrides it), never in the installed package. While that cache is cold, the
first use in a process says so once, as a WARNING of the ``softjet_env.compiled`` logger (shown
on stderr by default; ``logging.getLogger("softjet_env.compiled").setLevel(logging.ERROR)``
silences it).
"""

from __future__ import annotations

import logging
import os
import tempfile
from pathlib import Path

import numpy as np

try:  # a core dependency; were it missing, the kernels would run as Python (JIT off)
    import numba as _numba
except ImportError:  # pragma: no cover - exercised where numba is absent
    _numba = None

_enabled = _numba is not None and os.environ.get("SOFTJET_COMPILED", "1").strip() != "0"
_announced = False
_log = logging.getLogger(__name__)
#: The module whose kernels take the compile time; its index files mark a warm cache.
_MAIN_KERNELS = "actuator_kernel"


def cache_dir() -> Path:
    """Where the compiled kernels are cached: ``NUMBA_CACHE_DIR`` if set, else
    ``$XDG_CACHE_HOME/softjet_env/numba`` (``~/.cache/softjet_env/numba`` without XDG_CACHE_HOME)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "softjet_env" / "numba"


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError:
        return False
    return True


def _in_cache_dir(make):
    """Create a cached dispatcher with numba's cache folder set to :func:`cache_dir` (numba reads
    it when the dispatcher is made; set only around our kernels, so other libraries' numba caches
    stay where they were). An unwritable folder leaves numba's own choice."""
    if os.environ.get("NUMBA_CACHE_DIR") or not _writable(cache_dir()):
        return make()
    config = _numba.config
    previous = config.CACHE_DIR
    config.CACHE_DIR = str(cache_dir())
    try:
        return make()
    finally:
        config.CACHE_DIR = previous


def _cache_is_warm() -> bool:
    pattern = f"{_MAIN_KERNELS}.*.nbi"
    if os.environ.get("NUMBA_CACHE_DIR") or _writable(cache_dir()):
        return any(cache_dir().glob(f"*/{pattern}"))
    # numba's own fallback: the package's __pycache__
    return any((Path(__file__).resolve().parent / "physics" / "__pycache__").glob(pattern))


def announce_first_compile() -> None:
    """Say once per process, while the kernel cache is cold, that the kernels compile now (the
    actuator calls this before its first kernel call; a WARNING of this module's logger)."""
    global _announced
    if _announced or not JIT:
        return
    _announced = True
    if not _cache_is_warm():
        _log.warning("softjet_env: compiling the numba kernels on first use (about 10-20 s, once); they are"
                     " cached in %s (SOFTJET_COMPILED=0 runs without them)", cache_dir())


def available() -> bool:
    """True when numba is installed (whether or not the kernels are switched on)."""
    return _numba is not None


def enabled() -> bool:
    """True when the compiled kernels are used (the first call, with a cold cache, says that they
    compile now)."""
    if _enabled:
        announce_first_compile()
    return _enabled


def set_enabled(on: bool) -> bool:
    """Switch the compiled kernels on or off; returns the previous setting.

    Switching on without numba (a core dependency, so a broken install) raises ImportError.
    """
    global _enabled
    if on and _numba is None:
        raise ImportError("the compiled kernels need numba, a dependency of softjet-env: pip install numba")
    previous, _enabled = _enabled, bool(on)
    return previous


def njit(*args, **kwargs):
    """``numba.njit`` (nopython, cached to disk in :func:`cache_dir`) when numba is installed, else None.

    Used bare (``@njit``) or with options (``njit(nogil=True)`` returns the decorator). Modules
    define their kernels under ``if available():`` so that nothing is compiled or even defined
    without numba; the cache never goes into the installed package or the current folder.
    """
    if _numba is None:
        return None
    kwargs.setdefault("cache", True)
    if len(args) == 1 and callable(args[0]):
        func = args[0]
        return _in_cache_dir(lambda: _numba.njit(**kwargs)(func))
    decorator = _numba.njit(*args, **kwargs)
    return lambda func: _in_cache_dir(lambda: decorator(func))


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
        return _in_cache_dir(lambda: _numba.vectorize(cache=True)(f))
    return np.vectorize(f, otypes=[float])


__all__ = ["JIT", "announce_first_compile", "available", "cache_dir", "enabled", "jit", "njit", "set_enabled",
           "vectorize"]
