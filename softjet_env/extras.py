"""Optional dependencies: import one where a feature needs it, or say which extra installs it."""

from __future__ import annotations

import importlib
from types import ModuleType


def require(module: str, extra: str) -> ModuleType:
    """``import module``, or a ModuleNotFoundError saying ``pip install 'softjet-env[extra]'``.

    The error keeps the missing module's ``name``, so the command line prints its one-line
    install instruction (``softjet_env.cli.missing_extra_message``) instead of a traceback.
    """
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        raise ModuleNotFoundError(f"{module} is needed here: pip install 'softjet-env[{extra}]'",
                                  name=exc.name) from None


__all__ = ["require"]
