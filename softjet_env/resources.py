"""Where the files the library reads at run time live: prototypes, shipped policies, training configs.

One source of truth per file. In the repository they stay where the project's layout puts them
(``assets/prototypes/``, ``assets/policies/``, ``train/configs/``); the wheel build maps those
folders into the installed package (``softjet_env/assets/...``, see pyproject.toml and
docs/ARCHITECTURE.md). This module finds them in either place, so the same code serves an editable
checkout and an installed wheel, and it resolves a shipped file by name from any folder.
"""

from __future__ import annotations

from pathlib import Path

from .errors import ParameterError

_PACKAGE = Path(__file__).resolve().parent
_CHECKOUT = _PACKAGE.parent

#: kind -> (folder inside the installed package, folder in a source checkout, file suffixes)
_KINDS: dict[str, tuple[Path, Path, tuple[str, ...]]] = {
    "prototype": (_PACKAGE / "assets" / "prototypes", _CHECKOUT / "assets" / "prototypes", (".toml",)),
    "policy": (_PACKAGE / "assets" / "policies", _CHECKOUT / "assets" / "policies", (".zip",)),
    "config": (_PACKAGE / "assets" / "configs", _CHECKOUT / "train" / "configs", (".yaml", ".yml")),
    # optimized laws (``softjet optimize`` JSON) ship beside the policies; the folder also holds
    # run-information JSON, so a caller checks the format (softjet_env.rl.optimize.is_law_file)
    "law": (_PACKAGE / "assets" / "policies", _CHECKOUT / "assets" / "policies", (".json",)),
    # realism files (sensors, delays, currents) and domain-randomization files (docs/REALISM.md)
    "realism": (_PACKAGE / "assets" / "realism", _CHECKOUT / "assets" / "realism", (".toml",)),
    "randomization": (_PACKAGE / "assets" / "randomization", _CHECKOUT / "assets" / "randomization", (".toml",)),
}


def resource_dir(kind: str) -> Path | None:
    """The folder holding the shipped files of ``kind`` ("prototype", "policy", "config", "law", "realism", "randomization"), or None.

    The installed package's copy wins; a source checkout's folder is used when the package was not
    built (an editable install or ``PYTHONPATH``).
    """
    if kind not in _KINDS:
        raise ParameterError("kind", f"unknown resource kind {kind!r}; allowed: {', '.join(_KINDS)}")
    installed, checkout, _ = _KINDS[kind]
    for d in (installed, checkout):
        if d.is_dir():
            return d
    return None


def available(kind: str) -> list[str]:
    """Names (file stems) of the shipped files of ``kind``, sorted."""
    d = resource_dir(kind)
    if d is None:
        return []
    suffixes = _KINDS[kind][2]
    return sorted({p.stem for p in d.iterdir() if p.suffix in suffixes and not p.name.startswith(".")})


def resolve(kind: str, name_or_path: str | Path, *, key: str | None = None) -> Path:
    """Path of a shipped file given by name (``"ppo_cruise"``) or of a user's file given by path.

    A value with a known suffix, a path separator, or naming an existing file is taken as a path;
    anything else is looked up by name among the shipped files. ``key`` names the parameter in
    error messages (default: ``kind``).
    """
    key = key or kind
    suffixes = _KINDS[kind][2] if kind in _KINDS else ()
    text = str(name_or_path)
    p = Path(name_or_path).expanduser()
    looks_like_path = p.suffix in suffixes or "/" in text or "\\" in text or p.exists()
    if looks_like_path:
        if not p.is_file():
            raise ParameterError(key, f"no {kind} file at {text!r}")
        return p
    d = resource_dir(kind)
    if d is not None:
        for suffix in suffixes:
            candidate = d / f"{text}{suffix}"
            if candidate.is_file():
                return candidate
    known = ", ".join(available(kind)) or "(none shipped with this installation)"
    raise ParameterError(key, f"unknown {kind} {text!r}; shipped: {known}; or give the path of a file")


__all__ = ["available", "resolve", "resource_dir"]
