"""Optional dependencies: import one where a feature needs it, or say which extra installs it."""

from __future__ import annotations

import importlib
from types import ModuleType

#: Optional modules (top-level names) -> the extra that provides them (``pip install
#: "softjet-env[EXTRA]"``): the one table, for :func:`require` and the command line's message.
EXTRA_OF = {
    "torch": "train", "stable_baselines3": "train", "yaml": "train", "tensorboard": "train",
    "ray": "ray", "pyarrow": "ray",
    "matplotlib": "viz", "imageio": "viz", "imageio_ffmpeg": "viz", "tqdm": "viz", "rich": "viz",
    "cma": "optimize", "onnx": "export", "onnxruntime": "export",
}


def extra_of(module: str) -> str | None:
    """The extra that installs ``module`` (a dotted name: its top-level package), or None."""
    return EXTRA_OF.get(module.split(".")[0])


def require(module: str, extra: str | None = None) -> ModuleType:
    """``import module``, or a ModuleNotFoundError saying ``pip install 'softjet-env[extra]'``
    (``extra``: default :func:`extra_of`).

    The error keeps the missing module's ``name``, so the command line prints its one-line
    install instruction (``softjet_env.cli.missing_extra_message``) instead of a traceback.
    """
    extra = extra or extra_of(module)
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        how = f": pip install 'softjet-env[{extra}]'" if extra else ""
        raise ModuleNotFoundError(f"{module} is needed here{how}", name=exc.name) from None


__all__ = ["EXTRA_OF", "extra_of", "require"]
