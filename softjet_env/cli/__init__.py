"""The ``softjet`` command line: one module per command group, each thin over library functions.

model (info, export-xml, calibrate-tables), paper (profile, reproduce, calibrate-branch), fit
(calibrate, identify), rl (train, evaluate), media (record), sweep (sweep), verify (verify). Every mistake the library reports as a
:class:`~softjet_env.errors.ParameterError` (or a missing optional extra, or a failed video write)
is printed as one line, ``softjet <command>: error: ...``, with exit code 2; never a traceback. So is
an OSError that escapes a command (a backstop: output paths are checked before any work).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

# Headless rendering (record, evaluate --video): MuJoCo reads MUJOCO_GL when it is first imported,
# which the command modules do; a user's own setting wins.
os.environ.setdefault("MUJOCO_GL", "egl")

from ..errors import ParameterError  # noqa: E402  (after MUJOCO_GL)
from ..extras import extra_of  # noqa: E402
from ..viz.video import VideoError  # noqa: E402

#: Modules that add sub-commands through a ``register_commands(subparsers)`` function, in the
#: order ``softjet --help`` lists them.
COMMAND_MODULES = ("model", "media", "paper", "fit", "rl", "sweep", "verify")

class CommandError(Exception):
    """A mistake at the command line that is not a library ParameterError (printed as one line)."""


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Show defaults; only where there is one (no "(default: None)" or "(default: False)")."""

    def _get_help_string(self, action):
        text = action.help or ""
        if "%(default)" in text or action.default is None or action.default is False \
                or action.default == argparse.SUPPRESS:
            return text
        if action.option_strings or action.nargs in (argparse.OPTIONAL, argparse.ZERO_OR_MORE):
            return text + " (default: %(default)s)"
        return text


def add_command(subparsers, name: str, help: str, func, description: str | None = None):
    """A sub-command with the shared help formatter; ``func(args) -> exit code``."""
    # argparse %-formats help strings (not descriptions): "95%" must be written "95%%" there.
    p = subparsers.add_parser(name, help=help.replace("%", "%%"), description=description or help,
                              formatter_class=HelpFormatter)
    p.set_defaults(func=func)
    return p


def missing_extra_message(exc: ModuleNotFoundError) -> str | None:
    """The install instruction for a missing optional dependency, or None if it is not one."""
    root = (exc.name or "").split(".")[0]
    extra = extra_of(root)
    if extra is None:
        return None
    if extra == "train":
        return (f"this command needs the train extra ({root} is not installed): run"
                ' `pip install torch==2.13.0` then `pip install "softjet-env[train]"`')
    return f'this command needs the {extra} extra ({root} is not installed): run `pip install "softjet-env[{extra}]"`'


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="softjet", formatter_class=HelpFormatter,
        description="Soft pulsed-jet underwater vehicles (Giorgio-Serchi et al.): the model, the"
        " paper's figures, fitting to measured runs, learned crank controllers."
        " `softjet COMMAND --help` lists a command's options with their defaults.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(f"{__name__}.{name}").register_commands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    prog = f"softjet {args.command}"
    try:
        return int(args.func(args) or 0)
    except (ParameterError, CommandError) as exc:
        return _fail(prog, str(exc))
    except ModuleNotFoundError as exc:
        message = missing_extra_message(exc)
        if message is None:
            raise
        return _fail(prog, message)
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:
        # A backstop: output paths are checked before any work (atomic_files.check_output_*), but a
        # disk that fills up or a file removed under a running command must still be one line.
        return _fail(prog, os_error_message(exc))
    except VideoError as exc:
        return _fail(prog, str(exc))


def os_error_message(exc: OSError) -> str:
    """One line for an OSError: the file(s) it names and the system's reason."""
    reason = exc.strerror or str(exc) or type(exc).__name__
    files = [repr(str(f)) for f in (exc.filename, exc.filename2) if f is not None]
    return f"{' -> '.join(files)}: {reason}" if files else reason


def _fail(prog: str, message: str) -> int:
    print(f"{prog}: error: {' '.join(message.split())}", file=sys.stderr)
    return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
