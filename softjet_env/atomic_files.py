"""Atomic file output: a reader never sees a half-written result, plot or checkpoint."""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from .errors import ParameterError


def check_output_file(path: str | os.PathLike, *, key: str = "--out", suffixes: tuple[str, ...] = (),
                      overwrite: bool = True) -> Path:
    """Check, before any work, that a result file can be written at ``path``; return it as a Path.

    Refused with a :class:`~softjet_env.errors.ParameterError` naming ``key``: an existing folder
    at ``path``; a parent that is a file or that cannot be created or written; a suffix outside
    ``suffixes`` (when given, lowercase with the dot); an existing file when ``overwrite`` is False.
    Nothing is left behind: no folder is created, and the probe of the nearest existing folder is removed.
    """
    p = Path(path).expanduser()
    text = str(path)
    if text.endswith(("/", os.sep)) or p.is_dir():
        raise ParameterError(key, f"{text!r} is a folder; give a file name")
    if suffixes and p.suffix.lower() not in suffixes:
        raise ParameterError(key, f"{text!r} must end in {' or '.join(suffixes)}")
    if p.exists() and not overwrite:
        raise ParameterError(key, f"{text!r} exists; remove it or choose another file")
    _check_writable_folder(p.parent, key, text)
    return p


def check_output_dir(path: str | os.PathLike, *, key: str = "--out", must_be_empty: bool = False) -> Path:
    """Check, before any work, that ``path`` is (or can be created as) a writable folder.

    Refused, naming ``key``: an existing file at ``path`` or at one of its parents, a folder that
    cannot be created or written, and, with ``must_be_empty``, a folder that holds anything.
    Leaves nothing behind.
    """
    p = Path(path).expanduser()
    text = str(path)
    if p.exists() and not p.is_dir():
        raise ParameterError(key, f"{text!r} is a file, not a folder")
    if p.is_dir():
        if must_be_empty and any(p.iterdir()):
            raise ParameterError(key, f"folder {text!r} is not empty; give a new or empty folder")
        if not _can_create_in(p):
            raise ParameterError(key, f"folder {text!r} is not writable")
        return p
    _check_writable_folder(p.parent, key, text)
    return p


def _check_writable_folder(folder: Path, key: str, text: str) -> None:
    """The nearest existing ancestor of ``folder`` must be a writable folder (so ``mkdir -p`` works)."""
    ancestor = folder if str(folder) else Path(".")
    while not ancestor.exists():
        if ancestor.parent == ancestor:
            break
        ancestor = ancestor.parent
    if ancestor.exists() and not ancestor.is_dir():
        raise ParameterError(key, f"cannot write {text!r}: {str(ancestor)!r} is a file, not a folder")
    if not _can_create_in(ancestor):
        raise ParameterError(key, f"cannot write {text!r}: folder {str(ancestor)!r} is not writable")


def _can_create_in(folder: Path) -> bool:
    """Whether a file can be created in ``folder``: tried, since permission bits do not bind root and a
    read-only or virtual file system (/proc) refuses what os.access allows. The probe is removed."""
    try:
        fd, probe = tempfile.mkstemp(prefix=".softjet-probe.", dir=folder)
    except OSError:
        return False
    os.close(fd)
    os.unlink(probe)
    return True


def atomic_write(path: str | os.PathLike, write: Callable[[Path], None]) -> Path:
    """Call ``write(tmp_path)`` on a temporary file beside ``path``, then rename it into place."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}", dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        write(tmp_path)
        # mkstemp creates 0600; give the result the permissions a plain open() would.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp_path, 0o666 & ~umask)
        os.replace(tmp_path, path)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    return atomic_write(path, lambda p: p.write_text(text, encoding="utf-8"))


def _finite(obj: Any, where: str = "$") -> Any:
    if isinstance(obj, float):
        if not math.isfinite(obj):
            raise ValueError(f"refusing to save a non-finite number at {where}: {obj!r}")
        return obj
    if isinstance(obj, dict):
        return {k: _finite(v, f"{where}.{k}") for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v, f"{where}[{i}]") for i, v in enumerate(obj)]
    if hasattr(obj, "tolist"):
        return _finite(obj.tolist(), where)
    if hasattr(obj, "item"):
        return _finite(obj.item(), where)
    return obj


def atomic_write_json(path: str | os.PathLike, data: Any) -> Path:
    """Write JSON atomically; a NaN or infinity anywhere is an error, never a saved result."""
    text = json.dumps(_finite(data), indent=2, allow_nan=False) + "\n"
    return atomic_write_text(path, text)


def atomic_savefig(fig, path: str | os.PathLike, **kwargs) -> Path:
    """Save a matplotlib figure atomically (format from ``path``'s suffix)."""
    fmt = Path(path).suffix.lstrip(".") or "png"
    return atomic_write(path, lambda p: fig.savefig(p, format=fmt, **kwargs))
