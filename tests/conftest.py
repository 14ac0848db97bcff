"""Test-wide settings.

Hypothesis runs a bounded, derandomized number of examples without a deadline so that the suite
stays fast and deterministic on CI; the physics test modules also pass explicit ``settings``.
Headless rendering uses EGL (MODEL_NOTES 5), as the CLI does.
"""

from __future__ import annotations

import os

from hypothesis import HealthCheck, settings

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
