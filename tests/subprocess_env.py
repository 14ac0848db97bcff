"""The PYTHONPATH a test's subprocess needs to import the package under test.

From a checkout that is the checkout itself; under ``make test`` (SOFTJET_TEST_INSTALLED=1) it is
the installed wheel, so nothing may point the subprocess at the checkout's sources.
"""

from __future__ import annotations

import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def package_pythonpath(*first: str | os.PathLike) -> str:
    """``first`` entries, then the checkout unless the installed wheel is under test."""
    entries = [str(p) for p in first]
    if os.environ.get("SOFTJET_TEST_INSTALLED") != "1":
        entries.append(str(ROOT))
    return os.pathsep.join(entries)
