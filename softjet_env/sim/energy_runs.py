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
    exact while the hull keeps its heading (nozzle angle 0, no roll or pitch): the account takes the
    6-DOF hull's own terms from :func:`free_hull_powers` instead where the series carries them."""
    hull = simulator.hull
    if isinstance(hull, SurgeHull):
        return hull
    if isinstance(hull, FreeHull):
        return SurgeHull.from_prototype(simulator.prototype, c_d=hull.c_d, added_mass=hull.added_mass[0],
                                        added_mass_law=hull.added_mass_law)
    raise ParameterError("simulator", f"has a hull of type {type(hull).__name__}; the account needs a surge or free hull")


def free_hull_powers(log, dt: float) -> dict[str, np.ndarray]:
    """The 6-DOF hull's per-step energy terms from :attr:`FreeBodyPhysics.energy_log`.

    MuJoCo's semi-implicit Euler gives v_b = v_a + dt a with (M + A) a = F, M the rigid mass
    matrix at the step (armature included), A = blockdiag(R diag(m11, m22, m33) R^T, 0) the
    translational added mass, and F the sum of the fluid forces (``qfrc_passive``), minus
    ``qfrc_bias`` (gravity, Coriolis), the thrust, the buoyancy, the added mass's gyroscopic term
    R A (omega x v_r) and, for the shape law, its rate force at the step's mean velocity. So
    K(v_b) - K(v_a) = dt F . (v_a + v_b) / 2 exactly, K = 1/2 v^T (M + A) v at the step's own
    matrices, and the matrices' change between steps at fixed v (the water's mass, the shape law's
    added mass, the rotation) is a jump. W per step (step averages) unless noted:

    ``useful`` thrust . v_mean, ``drag`` -(fluid forces) . v_mean, ``other`` minus the work of
    gravity, buoyancy, the Coriolis and gyroscopic terms, ``rate`` minus the rate force's,
    ``ke_a``/``ke_b`` K at the step's start and end (J), ``jump`` K_j(v_a) - K_{j-1}(v_b) into step j
    (J, 0 for the first), ``closure`` the step's identity residual (J; rounding).
    """
    n = len(log)
    out = {k: np.zeros(n) for k in ("useful", "drag", "other", "rate", "ke_a", "ke_b", "jump", "closure")}
    prev = None
    for j, (xmat, v_a, mass, bias, passive, f_body, m_body, buoy, a_lin, rate, v_b) in enumerate(log):
        R = np.asarray(xmat, dtype=float).reshape(3, 3)
        M = np.array(mass, dtype=float)
        M[:3, :3] += R @ np.diag(a_lin) @ R.T
        v_mean = 0.5 * (v_a + v_b)
        om = v_a[3:]
        v_r = R.T @ v_a[:3]
        thrust = np.concatenate([R @ np.asarray(f_body), np.asarray(m_body)])
        gyro = np.concatenate([R @ (np.asarray(a_lin) * np.cross(om, v_r)), np.zeros(3)])
        force = np.asarray(passive) - np.asarray(bias) + gyro
        force[2] += buoy
        rate_f = np.zeros(6)
        if rate is not None:  # -d v_r at the step's mean velocity (the solved half-step part included)
            rate_f[:3] = R @ (-np.asarray(rate) * (R.T @ v_mean[:3]))
        out["useful"][j] = thrust @ v_mean
        out["drag"][j] = -(np.asarray(passive) @ v_mean)
        out["other"][j] = -((force - np.asarray(passive)) @ v_mean)
        out["rate"][j] = -(rate_f @ v_mean)
        ke_a, ke_b = 0.5 * v_a @ M @ v_a, 0.5 * v_b @ M @ v_b
        out["ke_a"][j], out["ke_b"][j] = ke_a, ke_b
        out["closure"][j] = ke_b - ke_a - dt * ((thrust + force + rate_f) @ v_mean)
        if prev is not None:
            out["jump"][j] = ke_a - prev
        prev = ke_b
    return out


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
    free = isinstance(simulator.hull, FreeHull)
    if free:
        if np.any(np.asarray(simulator.current) != 0.0):
            raise ParameterError("current", "the 6-DOF energy account takes still water (current 0)")
        simulator.energy_log = []
    results, done = [], 0
    try:
        while done < n_steps:
            k = min(per, n_steps - done)
            results.append(simulator.step(float(omega), k))
            done += k
        log = simulator.energy_log if free else None
    finally:
        if free:
            simulator.energy_log = None
    motor = act.loaded_speed_law.motor if act.loaded_speed == "motor" else None
    series = RunSeries.from_intervals(results, u0=0.0, water_volume0=water0, motor=motor)
    if free:  # the 6-DOF hull's own terms (semi-implicit Euler, sim/free_body.py)
        series.hull_powers = free_hull_powers(log, dt)
    return series


__all__ = ["account_hull", "free_hull_powers", "record_series"]
