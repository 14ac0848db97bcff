"""Runs of the simulators recorded for the whole energy account (docs/ENERGY.md section 8).

:func:`record_series` steps a simulator (SoftJet-v0's ``MujocoSimulator``, SoftJet3D-v0's
``FreeBodyPhysics`` with its nozzle at 0) at a constant crank command and returns the run as a
:class:`~softjet_env.physics.energy.RunSeries`; :func:`account_hull` is the surge hull whose
masses and drag the account uses. ``energy.cycle_account(prototype, series, hull=...)`` then gives
every term per steady cycle.
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from ..physics.energy import RunSeries
from ..physics.free_hull import FreeHull
from ..physics.hull import SurgeHull


def account_hull(simulator) -> SurgeHull:
    """The surge hull of ``simulator``'s vehicle: its own for SoftJet-v0's simulator; for the
    6-DOF one the surge coordinate of its :class:`FreeHull` (m11, C_d, A_ref, the added-mass law),
    exact while the hull keeps its heading (nozzle angle 0, no roll or pitch)."""
    hull = simulator.hull
    if isinstance(hull, SurgeHull):
        return hull
    if isinstance(hull, FreeHull):
        return SurgeHull.from_prototype(simulator.prototype, c_d=hull.c_d, added_mass=hull.added_mass[0],
                                        added_mass_law=hull.added_mass_law)
    raise ParameterError("simulator", f"has a hull of type {type(hull).__name__}; the account needs a surge or free hull")


def record_series(simulator, omega: float, seconds: float, *, control_dt: float = 0.05) -> RunSeries:
    """Reset ``simulator`` (one vehicle, from rest, unstrained shell) and run it ``seconds`` (s) at
    the crank command ``omega`` (rad/s) in control intervals of ``control_dt`` (s); the run's
    per-step series with the hull's speed, and the motor's powers under ``loaded_speed="motor"``."""
    if getattr(simulator, "n", 1) != 1:
        raise ParameterError("simulator", f"record_series takes one vehicle, got {simulator.n}")
    simulator.reset()
    act = simulator.actuator
    dt = simulator.physics_dt
    per = max(1, int(round(control_dt / dt)))
    n_steps = int(round(seconds / dt))
    if n_steps < 1:
        raise ParameterError("seconds", f"must hold at least one physics step of {dt} s, got {seconds!r}")
    water0 = float(np.asarray(simulator.prototype.water_volume(act.eps))[0])
    results, done = [], 0
    while done < n_steps:
        k = min(per, n_steps - done)
        results.append(simulator.step(float(omega), k))
        done += k
    motor = act.loaded_speed_law.motor if act.loaded_speed == "motor" else None
    series = RunSeries.from_intervals(results, u0=0.0, water_volume0=water0, motor=motor)
    if isinstance(simulator.hull, FreeHull):  # semi-implicit Euler (sim/free_body.py)
        series.hull_rule = "explicit"
    return series


__all__ = ["account_hull", "record_series"]
