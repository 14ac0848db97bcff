"""README.md's command-line table lists every command and every option that ``softjet`` has.

The table is written by hand (its descriptions say what a command is for); this test reads the
parser itself, so a new command or option that the README does not show fails here.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import pytest

from softjet_env.cli import build_parser

README = Path(__file__).resolve().parents[1] / "README.md"


def _commands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def _rows() -> dict[str, str]:
    """command -> the text of its README table row (the first cell names it as `softjet NAME ...`)."""
    rows = {}
    for line in README.read_text(encoding="utf-8").splitlines():
        m = re.match(r"\|\s*`softjet ([a-z0-9-]+)", line)
        if m:
            rows[m.group(1)] = line
    return rows


@pytest.mark.skipif(not README.is_file(), reason="README.md is not beside an installed package")
def test_readme_table_lists_every_command_and_option():
    rows = _rows()
    missing = []
    for name, sub in _commands().items():
        if name not in rows:
            missing.append(f"command {name}")
            continue
        for action in sub._actions:
            longs = [o for o in action.option_strings if o.startswith("--") and o != "--help"]
            if longs and not any(re.search(re.escape(o) + r"(?![\w-])", rows[name]) for o in longs):
                missing.append(f"{name} {longs[0]}")
    assert missing == [], "README.md's command table lacks: " + ", ".join(missing)
