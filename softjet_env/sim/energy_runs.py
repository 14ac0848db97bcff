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
    if not log:
        raise ParameterError("log", "holds no step")
    cols = list(zip(*log, strict=True))
    R = np.asarray(cols[0], dtype=float).reshape(-1, 3, 3)
    v_a, M = np.asarray(cols[1], dtype=float), np.array(cols[2], dtype=float)
    bias, passive = np.asarray(cols[3], dtype=float), np.asarray(cols[4], dtype=float)
    f_body, m_body = np.asarray(cols[5], dtype=float), np.asarray(cols[6], dtype=float)
    buoy, a_lin, v_b = np.asarray(cols[7], dtype=float), np.asarray(cols[8], dtype=float), np.asarray(cols[10], dtype=float)
    M[:, :3, :3] += np.einsum("nij,nj,nkj->nik", R, a_lin, R)  # + R diag(a) R^T
    v_mean = 0.5 * (v_a + v_b)
    rot = np.einsum  # (world = R body, body = R^T world)
    v_r = rot("nji,nj->ni", R, v_a[:, :3])
    thrust = np.concatenate([rot("nij,nj->ni", R, f_body), m_body], axis=1)
    gyro = np.zeros_like(v_a)
    gyro[:, :3] = rot("nij,nj->ni", R, a_lin * np.cross(v_a[:, 3:], v_r))
    force = passive - bias + gyro
    force[:, 2] += buoy
    rate_f = np.zeros_like(v_a)
    if cols[9][0] is not None:  # -d v_r at the step's mean velocity (the solved half-step part included)
        d = np.asarray(cols[9], dtype=float)
        rate_f[:, :3] = rot("nij,nj->ni", R, -d * rot("nji,nj->ni", R, v_mean[:, :3]))

    def dot(a, b):
        return np.einsum("ni,ni->n", a, b)

    ke_a = 0.5 * np.einsum("ni,nij,nj->n", v_a, M, v_a)
    ke_b = 0.5 * np.einsum("ni,nij,nj->n", v_b, M, v_b)
    jump = np.zeros_like(ke_a)
    jump[1:] = ke_a[1:] - ke_b[:-1]
    return {
        "useful": dot(thrust, v_mean), "drag": -dot(passive, v_mean), "other": -dot(force - passive, v_mean),
        "rate": -dot(rate_f, v_mean), "ke_a": ke_a, "ke_b": ke_b, "jump": jump,
        "closure": ke_b - ke_a - dt * dot(thrust + force + rate_f, v_mean),
    }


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
