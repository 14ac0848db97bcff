"""Test-wide settings.

Hypothesis runs a bounded, derandomized number of examples without a deadline so that the suite
stays fast and deterministic on CI; the physics test modules also pass explicit ``settings``.
Headless rendering uses EGL (README.md, "Set-up"), as the CLI does.
"""

from __future__ import annotations

import os

import pytest
from hypothesis import HealthCheck, settings

from softjet_env import load_prototype
from softjet_env.physics.motor import ShellLoad

os.environ.setdefault("MUJOCO_GL", "egl")

settings.register_profile(
    "softjet",
    max_examples=40,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("softjet")


@pytest.fixture(scope="module")
def p3():
    """Prototype 3 (the default vehicle), loaded once per test module."""
    return load_prototype("prototype3")


@pytest.fixture(scope="module")
def load3(p3):
    """Prototype 3's shell load on its crank (physics.motor.ShellLoad)."""
    return ShellLoad(p3)


@pytest.fixture(scope="session")
def headless_gl():
    """Skip a rendering test only when this machine has no headless OpenGL (EGL).

    Probed once, by making a tiny MuJoCo GL context current. Any other failure in a rendering
    test is a failure, not a skip.
    """
    try:
        import mujoco

        ctx = mujoco.GLContext(16, 16)
        ctx.make_current()
        ctx.free()
    except Exception as exc:  # the capability probe: only this may turn into a skip
        pytest.skip(f"no headless OpenGL ({os.environ.get('MUJOCO_GL')}): {exc}")
    return os.environ.get("MUJOCO_GL")


def pytest_collection_modifyitems(config, items):
    """Under mutmut (``make mutation``, docs/TESTING.md), run a mutant's tests fastest first.

    mutmut runs each mutant's covering tests with ``-x``; ordering them by the durations its stats
    run measured lets a killed mutant stop at its fastest failing test. Outside mutmut (no mutant
    named in MUTANT_UNDER_TEST) the order is pytest's own.
    """
    if "__mutmut_" not in os.environ.get("MUTANT_UNDER_TEST", ""):
        return
    import json

    try:  # mutmut runs the tests from its mutants/ folder, next to its stats
        with open("mutmut-stats.json") as f:
            durations = json.load(f)["duration_by_test"]
    except (OSError, ValueError, KeyError):
        return
    items.sort(key=lambda item: durations.get(item.nodeid, 0.0))
