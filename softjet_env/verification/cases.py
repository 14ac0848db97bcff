"""The verification catalogue behind ``softjet verify`` (docs/VERIFICATION.md).

Each case is a function ``case(quick: bool) -> CaseResult``: what it checks, the expected value and
its source, this project's measured value, its error and tolerance, and, where the case applies to
it, the same case on MuJoCo's native fluid model (:func:`native_model`: the hull alone with
``fluidshape="ellipsoid"`` and water's density, no buoyancy force and no added-mass acceleration).
The native column is information, not a pass criterion: it shows what plain MuJoCo gets wrong.
The rows are :mod:`.result`'s, the expected values :mod:`.closed_forms`' (from the prototype file,
never from the hull classes); the paper's cases (Fig 13, the stroke ratio) are
:mod:`.paper_cases`' and run in :data:`CASES` with these.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Callable

import mujoco
import numpy as np

from ..physics import energy
from ..physics.actuator import IntervalResult
from ..physics.added_mass import lamb_coefficients
from ..physics.free_hull import GRAVITY, FreeHull
from ..physics.hull import SurgeHull
from ..physics.jet import jet_thrust
from ..physics.reference import simulate_reference
from ..prototypes.prototype import RHO_WATER, Prototype, load_prototype
from ..sim.free_body import FreeBodyPhysics, quat_to_mat
from ..sim.hull_mapping import blunt_drag, end_interval, surge_inputs, write_step
from ..sim.mjcf import FLUID_BLUNT, route_mujoco_warnings
from ..sim.single import MujocoSimulator, compile_model
from .closed_forms import (
    ellipsoid_added_mass,
    rocket_constant_added_mass,
    rocket_in_vacuum,
    rocket_shrinking,
    spheroid_coefficients,
)
from .paper_cases import PAPER_CASES
from .result import CaseResult, error_of, native_of

#: Lamb, Hydrodynamics (6th ed., 1932) §373: k1, k2, k' of a prolate spheroid against a/b (his
#: table, to three decimals).
LAMB_TABLE = (
    (1.5, 0.305, 0.621, 0.094),
    (2.0, 0.210, 0.704, 0.240),
    (3.0, 0.122, 0.803, 0.465),
    (4.0, 0.082, 0.860, 0.608),
    (10.0, 0.021, 0.960, 0.883),
)

PROTOTYPE = "prototype1"
DT = 1e-3  # s, every case's physics step unless it says otherwise
#: The centre of buoyancy above the centre of mass (m) of the pitch case, given to the hull.
PITCH_H = 5e-3


def hull_constants(p: Prototype) -> dict:
    """The rigid body and Lamb's added masses of the prototype's spheroid, from the prototype file
    alone (not from the hull classes): semi-axes a = L / 2, b = R_1 (m), M = M_th + rho V_max (kg),
    the uniform spheroid's inertia M (a^2 + b^2) / 5 (kg m^2), X_AM (kg) and Lamb's added masses
    (:func:`~.closed_forms.ellipsoid_added_mass`, by quadrature)."""
    a, b = 0.5 * p.shell_length, p.sections[0].radius
    mass = p.mass + RHO_WATER * p.v_max
    return dict(a=a, b=b, mass=mass, i_yy=mass * (a * a + b * b) / 5.0, x_am=p.added_mass,
                lamb=ellipsoid_added_mass(a, b, b, RHO_WATER), volume=4.0 / 3.0 * math.pi * a * b * b)


def native_model(p: Prototype, hull: FreeHull, *, physics_dt: float = DT, drag: bool = True,
                 gravity: bool = True) -> mujoco.MjModel:
    """The hull alone in plain MuJoCo: the same rigid body (mass, spheroid inertia, centre of mass
    h below O) as a free ellipsoid with MuJoCo's ellipsoid fluid model, water's density, the same
    drag coefficients as this project's hull and MuJoCo's own virtual masses; no buoyancy, no
    added-mass acceleration, no armature. Semi-implicit Euler, as the project's hull."""
    a, b, _ = hull.semi_axes
    water = p.v_max
    inertia = [float(i) for i in hull.inertia(water)]
    blunt = blunt_drag(hull.c_d) if drag else 0.0
    angular = 1.5 if drag else 0.0
    route_mujoco_warnings()  # never MuJoCo's default: a MUJOCO_LOG.TXT in the current folder
    xml = f"""<mujoco><option timestep="{physics_dt!r}" density="{RHO_WATER!r}" viscosity="0"
      gravity="0 0 {-GRAVITY if gravity else 0.0!r}" integrator="Euler"/>
      <worldbody><body name="hull"><freejoint/>
      <inertial pos="0 0 {-hull.cb_offset!r}" mass="{float(hull.mass(water))!r}"
        diaginertia="{inertia[0]!r} {inertia[1]!r} {inertia[2]!r}"/>
      <geom type="ellipsoid" size="{a!r} {b!r} {b!r}" mass="0" fluidshape="ellipsoid"
        fluidcoef="{blunt!r} 0 {angular!r} 0 0" contype="0" conaffinity="0"/>
      </body></worldbody></mujoco>"""
    return mujoco.MjModel.from_xml_string(xml)


def _native_virtual(model: mujoco.MjModel) -> np.ndarray:
    """MuJoCo's virtual masses of the native hull (kg, kg m^2): geom_fluid stores them per unit density."""
    return model.geom_fluid[0, 6:12] * RHO_WATER


def _native_energy(model, data) -> float:
    """Kinetic energy (J) of the native body plus MuJoCo's own virtual masses, body axes at O."""
    mujoco.mj_forward(model, data)
    m = np.zeros((6, 6))
    mujoco.mj_fullM(model, data, m)
    R = quat_to_mat(data.qpos[3:7])
    t = np.zeros((6, 6))
    t[:3, :3] = R
    t[3:, 3:] = np.eye(3)
    mb = t.T @ m @ t + np.diag(_native_virtual(model))
    nu = np.concatenate([R.T @ data.qvel[:3], data.qvel[3:6]])
    return 0.5 * float(nu @ mb @ nu)


def _native_unstable(data) -> bool:
    """MuJoCo flagged a bad acceleration, position or speed (the native hull tumbling away)."""
    return bool(data.warning.number[[int(mujoco.mjtWarning.mjWARN_BADQACC), int(mujoco.mjtWarning.mjWARN_BADQPOS),
                                     int(mujoco.mjtWarning.mjWARN_BADQVEL)]].sum() > 0)


def _reset_native(model, *, velocity=(0.0, 0.0, 0.0), pitch: float = 0.0):
    data = mujoco.MjData(model)
    q = np.array([math.cos(pitch / 2), 0.0, math.sin(pitch / 2), 0.0])
    data.qpos[3:7] = q
    data.qvel[:3] = quat_to_mat(q) @ np.asarray(velocity, float)
    mujoco.mj_forward(model, data)
    return data


# -- the cases, fastest first -------------------------------------------------------------------
def _acceleration_case(axis: int) -> Callable[[bool], CaseResult]:
    label = "xyz"[axis]

    def case(quick: bool) -> CaseResult:
        p = load_prototype(PROTOTYPE)
        hull = FreeHull.from_prototype(p, cb_offset=0.0)
        k = hull_constants(p)
        mass, m_a = k["mass"], (k["x_am"] if axis == 0 else float(k["lamb"][axis]))
        force = np.zeros(3)
        force[axis] = F = 0.05
        sim = FreeBodyPhysics(p, hull=hull)
        sim.external_force[:] = force
        sim.step(0.0, 1)
        measured = float(sim.body_velocity[0, axis] / DT)  # Euler from rest: v_1 = dt a_0
        expected = F / (mass + m_a)
        model = native_model(p, hull)
        data = _reset_native(model)
        data.xfrc_applied[1, :3] = force  # body upright: body axes are world axes
        # the native body is heavy (no buoyancy); gravity's share of the acceleration is taken off
        mujoco.mj_step(model, data)
        native = float(data.qvel[axis] / DT) + (GRAVITY if axis == 2 else 0.0)
        return CaseResult(
            f"acceleration_{label}", f"{label}-force 0.05 N from rest: acceleration F / (M + m_a{axis + 1}{axis + 1})",
            "Newton with added mass (docs/VERIFICATION.md 1); M and m11 = X_AM from the prototype file,"
            " m22 = m33 Lamb's by quadrature of the spheroid's integrals", "m/s^2",
            expected, measured, error_of(measured, expected, True), 1e-9, True,
            native_of(native, expected, True, 1e-9, "MuJoCo has no added-mass acceleration term: F / M"))
    case.__name__ = f"acceleration_{label}"
    return case


def _crank_still(sim, model, data, blocks: int, ours, native, block: int = 50):
    """Step this project's body (crank still) and the native one side by side, ``blocks`` times
    ``block`` physics steps; returns the times (s) and ``ours(sim)`` / ``native(data)`` after each."""
    t, y, yn = [], [], []
    for _ in range(blocks):
        sim.step(0.0, block)
        mujoco.mj_step(model, data, nstep=block)
        t.append(sim.time[0])
        y.append(float(ours(sim)))
        yn.append(float(native(data)))
    return t, y, yn


def neutral_buoyancy(quick: bool) -> CaseResult:
    """Released at rest, crank still: the neutral hull keeps its depth."""
    p = load_prototype(PROTOTYPE)
    hull = FreeHull.from_prototype(p)
    seconds = 2.0
    model = native_model(p, hull)
    t, z, zn = _crank_still(FreeBodyPhysics(p, hull=hull), model, _reset_native(model),
                            int(round(seconds / DT)) // 50, lambda sim: sim.position[0, 2], lambda d: d.qpos[2])
    return CaseResult(
        "neutral_buoyancy", f"depth change after {seconds:g} s at rest (buoyancy rho g (V_s + V) = M g)",
        "Archimedes; V_s = M_th / rho (docs/MODEL_6DOF.md)", "m", 0.0, z[-1], z[-1], 1e-9, False,
        native_of(zn[-1], 0.0, False, 1e-9, "no buoyancy in MuJoCo: it sinks"),
        dict(x=t, y=z, native_y=zn, x_label="time (s)", y_label="depth change z (m)"))


def terminal_velocity(quick: bool) -> CaseResult:
    """A hull 10% heavier than the water it displaces sinks at the quadratic-drag terminal speed."""
    p = load_prototype(PROTOTYPE)
    hull0 = FreeHull.from_prototype(p)
    heavy = 0.1 * p.mass  # kg of net weight: solid volume 10% of M_th / rho smaller
    hull = FreeHull.from_prototype(p, solid_volume=(p.mass - heavy) / RHO_WATER)
    a, b, _ = hull.semi_axes
    area = math.pi * a * b  # the ellipsoid's projected area across z
    c_blunt = 0.5 * hull.c_d  # MuJoCo's rho C_blunt A |v| v is 1/2 rho C_d A v^2: written out, not sim.hull_mapping's
    expected = -math.sqrt(heavy * GRAVITY / (RHO_WATER * c_blunt * area))
    # time constant of the approach (M + m33) / (rho C_blunt A |w_t|) ~ 1 s; 12 of them: tanh -> 1 - 8e-11
    tau = (float(hull.mass(p.v_max)) + hull.added_mass[2]) / (RHO_WATER * c_blunt
                                                             * area * abs(expected))
    seconds = 12.0 * tau
    model = native_model(p, hull0)
    t, w, wn = _crank_still(FreeBodyPhysics(p, hull=hull), model, _reset_native(model),
                            int(seconds / (50 * DT)), lambda sim: sim.velocity[0, 2], lambda d: d.qvel[2])
    return CaseResult(
        "terminal_velocity", "sinking speed of a hull 10% heavy: sqrt(W_net / (rho C_blunt pi a b))",
        "quadratic drag, C_blunt = C_d / 2 on the projected area pi a b (docs/VERIFICATION.md 3)", "m/s",
        expected, w[-1], error_of(w[-1], expected, True), 1e-4, True,
        native_of(wn[-1], expected, True, 1e-4,
                "no buoyancy: the whole weight M g sinks it (the native hull has no V_s to set)"),
        dict(x=t, y=w, native_y=wn, x_label="time (s)", y_label="vertical velocity (m/s)"))


def pendulum_period(theta0: float, inertia: float, mass: float, h: float) -> float:
    """Period (s) of the metacentric pitch pendulum released at ``theta0`` (rad): the small-amplitude
    2 pi sqrt(J / (M g h)) (J in kg m^2, M in kg, h in m) times the finite-amplitude series
    1 + theta0^2 / 16 + 11 theta0^4 / 3072 of the pendulum's complete elliptic integral."""
    small = 2.0 * math.pi * math.sqrt(inertia / (mass * GRAVITY * h))
    return small * (1.0 + theta0**2 / 16.0 + 11.0 * theta0**4 / 3072.0)


def _down_crossings(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    down = np.nonzero((y[:-1] > 0) & (y[1:] <= 0))[0]
    return t[down] + (t[down + 1] - t[down]) * y[down] / (y[down] - y[down + 1])


def pitch_period(quick: bool) -> CaseResult:
    """Released at 10 degrees of pitch in still water (drag off: the amplitude holds)."""
    p = load_prototype(PROTOTYPE)
    h, theta0 = PITCH_H, math.radians(10.0)
    hull = FreeHull.from_prototype(p, cb_offset=h)
    k = hull_constants(p)
    mass, m11, m55 = k["mass"], k["x_am"], float(k["lamb"][4])
    J = k["i_yy"] + m55 + mass * h * h * m11 / (mass + m11)
    expected = pendulum_period(theta0, J, mass, h)
    sim = FreeBodyPhysics(p, hull=hull, drag=False)
    sim.reset(attitude=(0.0, theta0, 0.0))
    n = int(4.5 * expected / (10 * DT))
    t, pitch = np.empty(n), np.empty(n)
    for k in range(n):
        sim.step(0.0, 10)
        t[k], pitch[k] = sim.time[0], sim.euler[0, 1]
    measured = float(np.mean(np.diff(_down_crossings(t, pitch))))
    model = native_model(p, hull, drag=False)
    data = _reset_native(model, pitch=theta0)
    pn = np.full(n, np.nan)
    quiet = logging.getLogger("softjet_env.mujoco")
    level = quiet.level
    quiet.setLevel(logging.ERROR)  # the expected instability is reported in the note, not as a warning
    try:
        for k in range(n):
            mujoco.mj_step(model, data, nstep=10)
            if _native_unstable(data):
                break
            R = quat_to_mat(data.qpos[3:7])
            pn[k] = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    finally:
        quiet.setLevel(level)
    # Without buoyancy the native hull sinks at g; the Munk moment of the sinking, tilted body rocks
    # it about broadside ever faster, until MuJoCo flags the state: its crossings are no pendulum's.
    native = None
    note = "no buoyancy, no restoring moment: it does not oscillate"
    if _native_unstable(data):
        note = (f"no buoyancy: it sinks at g, the Munk moment rocks it ever faster about broadside and"
                f" MuJoCo flags the state unstable after {t[k - 1]:.2f} s; no pitch pendulum")
    return CaseResult(
        "pitch_period", "pitch period released at 10 deg, centre of buoyancy h = 5 mm above the centre of mass",
        "2 pi sqrt(J / (M g h)) (1 + theta0^2/16 + 11 theta0^4/3072), J = I_yy + m55 + M h^2 m11/(M + m11)"
        " (docs/MODEL_6DOF.md), I_yy = M (a^2 + b^2)/5, m55 Lamb's by quadrature", "s", expected, measured, error_of(measured, expected, True), 1e-4, True,
        native_of(native, expected, True, 1e-4, note),
        dict(x=t.tolist(), y=np.degrees(pitch).tolist(), native_y=np.degrees(pn).tolist(),
             x_label="time (s)", y_label="pitch (deg)"))


def munk_moment(quick: bool) -> CaseResult:
    """Moving at 0.1 m/s, 20 degrees off its axis, in ideal fluid: the Munk yaw moment's initial
    angular acceleration, potential-flow coefficients throughout (m11 = Lamb's k1 rho V)."""
    p = load_prototype(PROTOTYPE)
    k = hull_constants(p)
    m11, m22, m66 = (float(k["lamb"][i]) for i in (0, 1, 5))
    hull = FreeHull.from_prototype(p, cb_offset=0.0, m11=m11)
    U, aoa = 0.1, math.radians(20.0)
    u, v = U * math.cos(aoa), U * math.sin(aoa)
    expected = (m11 - m22) * u * v / (k["i_yy"] + m66)  # I_zz = I_yy for the spheroid
    sim = FreeBodyPhysics(p, hull=hull, drag=False, gravity=False)
    sim.reset(velocity=(u, v, 0.0))
    sim.step(0.0, 1)
    measured = float(sim.angular_velocity[0, 2] / DT)
    model = native_model(p, hull, drag=False, gravity=False)
    data = _reset_native(model, velocity=(u, v, 0.0))
    mujoco.mj_step(model, data)
    native = float(data.qvel[5] / DT)
    return CaseResult(
        "munk_moment", "initial yaw acceleration at 20 deg incidence, 0.1 m/s, ideal fluid",
        "Munk: N = (m11 - m22) u v, r' = N / (I_zz + m66); m11, m22, m66 Lamb's by quadrature,"
        " I_zz = M (a^2 + b^2)/5 (docs/VERIFICATION.md 2)", "rad/s^2",
        expected, measured, error_of(measured, expected, True), 1e-9, True,
        native_of(native, expected, True, 1e-9, "right moment, no added inertia m66 (no armature)"))


def native_spheroid_coefficients(ratio: float) -> tuple[float, float, float]:
    """MuJoCo's own k1, k2, k' of a prolate spheroid of axis ratio a/b: its ellipsoid fluid
    model's virtual masses over rho V (and the rotational one over the spheroid's rho V (a^2 + b^2) / 5)."""
    b = 0.02
    a = ratio * b
    model = mujoco.MjModel.from_xml_string(
        f'<mujoco><option density="{RHO_WATER!r}"/><worldbody><body><freejoint/><geom type="ellipsoid"'
        f' size="{a!r} {b!r} {b!r}" fluidshape="ellipsoid"/></body></worldbody></mujoco>')
    vm = _native_virtual(model)
    vol = 4.0 / 3.0 * math.pi * a * b * b
    return (vm[0] / (RHO_WATER * vol), vm[1] / (RHO_WATER * vol),
            vm[5] / (RHO_WATER * vol * (a * a + b * b) / 5.0))


def lamb_table(quick: bool) -> CaseResult:
    """Lamb's k1, k2, k' of a prolate spheroid at a/b = 1.5, 2, 3, 4, 10: the largest difference."""
    worst, worst_native = 0.0, 0.0
    for ratio, *table in LAMB_TABLE:
        worst = max(worst, max(abs(g - e) for g, e in zip(lamb_coefficients(ratio), table, strict=True)))
        native = native_spheroid_coefficients(ratio)
        worst_native = max(worst_native, max(abs(g - e) for g, e in zip(native, table, strict=True)))
    return CaseResult(
        "lamb_coefficients", "k1, k2, k' at a/b = 1.5, 2, 3, 4, 10: largest |computed - table|",
        "Lamb, Hydrodynamics (1932) §373, table (3 decimals)", "-", 0.0, worst, worst, 2e-3, False,
        native_of(worst_native, 0.0, False, 2e-3, "MuJoCo's virtual masses of the same ellipsoids"))


def eq9_reference(quick: bool) -> CaseResult:
    """SoftJet-v0's MuJoCo backend against the numpy reference integrator of eq 9: the 25 s mean
    speed at 7.65 rad/s, P3 (quick) or the largest error over P1-P3."""
    omega, seconds = 7.65, 25.0
    names = ("prototype3",) if quick else ("prototype1", "prototype2", "prototype3")
    worst = None
    for name in names:
        p = load_prototype(name)
        sim = MujocoSimulator(p)
        t, u = [], []
        for k in range(int(round(seconds / (50 * DT)))):
            sim.step(omega, 50)
            t.append((k + 1) * 50 * DT)
            u.append(float(sim.u[0]))
        ref = simulate_reference(p, omega, seconds, DT)
        measured, expected = float(sim.x[0]) / seconds, float(ref.mean_speed)
        err = error_of(measured, expected, True)
        if worst is None or abs(err) > abs(worst[2]):
            worst = (name, measured, err, expected, t, u, ref.U[49::50].tolist())
    name, measured, err, expected, t, u, ref_u = worst
    return CaseResult(
        "eq9_reference", f"{name} 25 s mean speed at 7.65 rad/s: MuJoCo backend (SoftJet-v0) vs reference"
        + ("" if quick else " (largest of P1-P3)"),
        "eq 9 integrated in numpy (physics/reference.py), independent of MuJoCo", "m/s",
        expected, measured, err, 1e-4, True, None,
        dict(x=t, y=u, native_y=ref_u, native_label="reference integrator", x_label="time (s)",
             y_label="surge speed (m/s)"))


def _impulses(R, position, vb, w, rigid: np.ndarray, added: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World linear impulse (N s) and angular impulse about the world origin (N m s) of body plus
    fluid (Kirchhoff: P = (M + A_v) v, Pi = (J + A_w) omega in body axes at O), for a body with
    diagonal ``rigid`` (M, M, M, I_xx, I_yy, I_zz) and ``added`` masses, its centre of mass at O."""
    m = np.asarray(rigid) + np.asarray(added)
    lin = R @ (m[:3] * vb)
    return lin, R @ (m[3:] * w) + np.cross(position, lin)


def _ideal_fluid_runs(quick: bool) -> dict:
    """Drag, gravity and thrust off, 10 s from 0.1 m/s at 20 degrees incidence, at dt = 1 and 2 ms,
    and the native hull at 1 ms: relative energy drift curves and impulse drifts. Cached per
    process (three cases read it)."""
    if quick in _IDEAL_CACHE:
        return _IDEAL_CACHE[quick]
    p = load_prototype(PROTOTYPE)
    hull = FreeHull.from_prototype(p, cb_offset=0.0)
    U, aoa, seconds = 0.1, math.radians(20.0), 10.0
    vel = (U * math.cos(aoa), U * math.sin(aoa), 0.0)
    mass = float(hull.mass(p.v_max))
    rigid = np.array([mass, mass, mass, *hull.inertia(p.v_max)])
    length = hull.semi_axes[0]  # m: angular impulse drift is measured against |P0| a
    out: dict = {}

    def drift(lin0, ang0, lin, ang) -> float:
        scale = float(np.linalg.norm(lin0))
        return max(float(np.linalg.norm(lin - lin0)) / scale, float(np.linalg.norm(ang - ang0)) / (scale * length))

    for dt in (DT, 2 * DT):
        sim = FreeBodyPhysics(p, hull=hull, drag=False, gravity=False, physics_dt=dt)
        sim.reset(velocity=vel)
        e0 = sim.kinetic_energy()
        state = lambda s=sim: _impulses(s.rotation[0], s.position[0], s.body_velocity[0], s.angular_velocity[0],  # noqa: E731
                                        rigid, hull.added_mass)
        lin0, ang0 = state()
        t, e = [], []
        for _ in range(int(round(seconds / (100 * dt)))):
            sim.step(0.0, 100)
            t.append(sim.time[0])
            e.append(sim.kinetic_energy() / e0 - 1.0)
        out[dt] = dict(t=t, e=e, impulse=drift(lin0, ang0, *state()))
    model = native_model(p, hull, drag=False, gravity=False)
    data = _reset_native(model, velocity=vel)
    virtual = _native_virtual(model)

    def native_state():
        R = quat_to_mat(data.qpos[3:7])
        return _impulses(R, data.qpos[:3].copy(), R.T @ data.qvel[:3], data.qvel[3:6].copy(), rigid, virtual)

    e0 = _native_energy(model, data)
    lin0, ang0 = native_state()
    en = []
    for _ in range(len(out[DT]["t"])):
        mujoco.mj_step(model, data, nstep=100)
        en.append(_native_energy(model, data) / e0 - 1.0)
    out["native"] = dict(e=en, impulse=drift(lin0, ang0, *native_state()))
    _IDEAL_CACHE[quick] = out
    return out


_IDEAL_CACHE: dict = {}
_IDEAL_SOURCE = "Kirchhoff's equations of a body in ideal fluid (Lamb §124): T, P and the angular impulse are invariants"


def ideal_fluid_energy(quick: bool) -> CaseResult:
    """Kinetic energy of body plus added mass after 10 s in ideal fluid, relative to its start."""
    runs = _ideal_fluid_runs(quick)
    drift, native = runs[DT]["e"][-1], runs["native"]["e"][-1]
    return CaseResult(
        "ideal_fluid_energy", "kinetic-energy drift T(10 s) / T(0) - 1 in ideal fluid (drag, gravity, thrust off), dt = 1 ms",
        _IDEAL_SOURCE, "-", 0.0, drift, drift, 1e-3, False,
        native_of(native, 0.0, False, 1e-3, "MuJoCo's virtual masses in the velocity terms only"),
        dict(x=runs[DT]["t"], y=runs[DT]["e"], native_y=runs["native"]["e"], x_label="time (s)",
             y_label="T / T0 - 1"))


def ideal_fluid_impulse(quick: bool) -> CaseResult:
    """Linear and angular impulse of body plus fluid after 10 s in ideal fluid: the larger drift."""
    runs = _ideal_fluid_runs(quick)
    drift = runs[DT]["impulse"]
    return CaseResult(
        "ideal_fluid_impulse", "max(|P - P0| / |P0|, |H - H0| / (|P0| a)) after 10 s in ideal fluid, dt = 1 ms",
        _IDEAL_SOURCE, "-", 0.0, drift, drift, 1e-3, False,
        native_of(runs["native"]["impulse"], 0.0, False, 1e-3, "impulses with MuJoCo's virtual masses"))


def ideal_fluid_order(quick: bool) -> CaseResult:
    """The energy drift is the integrator's: log2 of the drifts at 2 dt and dt, expected 1."""
    runs = _ideal_fluid_runs(quick)
    order = math.log2(runs[2 * DT]["e"][-1] / runs[DT]["e"][-1])
    return CaseResult(
        "ideal_fluid_order", "order in the step of the energy drift (dt = 1 and 2 ms)",
        "semi-implicit Euler is first order: the drift halves with the step, no model error", "-",
        1.0, order, order - 1.0, 0.1, False, None)


class ConstantBodyMassHull(SurgeHull):
    """Eq 9's hull with a constant body mass M_th + rho V_max (kg) and no drag: with thrust off and
    the ``shape`` added-mass law, (M + m_a(t)) U is then a constant of the motion."""

    def body_mass(self, water_volume):
        return np.full(np.shape(water_volume), self.mass + RHO_WATER * self.v_max)

    def drag(self, velocity):
        return 0.0 * velocity


def shrinking_added_mass(quick: bool) -> CaseResult:
    """Weymouth & Triantafyllou (2013): a body whose added mass shrinks recovers the momentum of
    the fluid it no longer carries. Thrust and drag off, constant body mass, the shell pumping at
    7.65 rad/s under the ``shape`` law: U(t) = U0 (M + m_a(V0)) / (M + m_a(V(t))), i.e. the
    d(m_a U)/dt term of docs/MODEL.md 5a; the largest relative drift of (M + m_a) U over 10 s."""
    p = load_prototype("prototype3")
    base = SurgeHull.from_prototype(p, added_mass_law="shape")
    hull = ConstantBodyMassHull(**{f.name: getattr(base, f.name) for f in dataclasses.fields(SurgeHull)})
    u0, seconds = 0.1, 10.0
    res = simulate_reference(p, 7.65, seconds, dt=DT, thrust=False, hull=hull, u0=u0)
    v_end = res.water_volume - res.flow * (0.5 * DT)  # the volume at the step ends, where U is
    total = hull.body_mass(v_end) + hull.added_mass_matrix(v_end)[:, 0, 0]
    p0 = (hull.body_mass(res.water_volume0) + hull.added_mass_matrix(res.water_volume0)[0, 0]) * u0
    ratio = total * res.U / p0 - 1.0
    drift = float(np.max(np.abs(ratio)))
    swing = float(np.ptp(total) / total[0])
    # native MuJoCo: the same body and shell volumes without added mass (nothing acts: U stays U0)
    still = dataclasses.replace(hull, added_mass=0.0, added_mass_law="constant")
    u_native = _prescribed_surge(p, still, res.flow, np.zeros_like(res.flow), res.water_volume, DT, u0=u0)
    ratio_native = total * u_native / p0 - 1.0
    return CaseResult(
        "shrinking_added_mass", f"P3, shape law, thrust and drag off: max |(M + m_a) U / (M + m_a0) U0 - 1| over"
        f" {seconds:g} s (M + m_a swings by {100 * swing:.1f}%)",
        "Weymouth & Triantafyllou 2013, J. Fluid Mech. 721: d(m_a U)/dt in place of m_a dU/dt"
        " (docs/MODEL.md 5a)", "-", 0.0, drift, drift, 2e-4, False,
        native_of(float(np.max(np.abs(ratio_native))), 0.0, False, 2e-4,
                  "no added mass: U stays U0 and the fluid's momentum m_a U swings with the shell"),
        dict(x=res.t[::10].tolist(), y=ratio[::10].tolist(), native_y=ratio_native[::10].tolist(), x_label="time (s)",
             y_label="(M + m_a) U / (M + m_a0) U0 - 1"))


def lamb_closed_form(quick: bool) -> CaseResult:
    """The model's Lamb coefficients (closed forms in the eccentricity, physics/added_mass.py)
    against the ellipsoid's integrals by quadrature, a/b from 1.01 to 20: the largest relative
    difference; native: MuJoCo's virtual masses of the same ellipsoids."""
    ratios = np.geomspace(1.01, 20.0, 12 if quick else 40)
    worst = worst_native = 0.0
    for ratio in map(float, ratios):
        exact = np.array(spheroid_coefficients(ratio))
        worst = max(worst, float(np.max(np.abs(np.array(lamb_coefficients(ratio)) / exact - 1.0))))
        native = np.array(native_spheroid_coefficients(ratio))
        worst_native = max(worst_native, float(np.max(np.abs(native / exact - 1.0))))
    return CaseResult(
        "lamb_closed_form", f"k1, k2, k' at {ratios.size} ratios a/b in [1.01, 20]: largest relative difference"
        " from the quadrature", "Lamb §114, §373: alpha0 = a b c int d lambda / ((a^2 + lambda) Delta) by"
        " quadrature (verification/closed_forms.py)", "-", 0.0, worst, worst, 1e-9, False,
        native_of(worst_native, 0.0, False, 1e-9, f"MuJoCo's virtual masses of the same ellipsoids:"
                  f" Lamb's to {worst_native:.1e} relative"))


def _prescribed_surge(p: Prototype, hull: SurgeHull, flow, thrust, water, dt: float, u0: float = 0.0) -> np.ndarray:
    """SoftJet-v0's MuJoCo hull (sim/single.compile_model, drag off) driven through the surge
    mapping (sim/hull_mapping.surge_inputs and write_step, as every surge backend) by a prescribed
    interval: per-step ``flow`` (m^3/s), ``thrust`` (N) and ``water`` volume (m^3) in place of the
    shell's, from the speed ``u0`` (m/s); returns the speed after each step (m/s)."""
    model = compile_model(p, dt)
    data = mujoco.MjData(model)
    data.qvel[0] = u0
    model.geom_fluid[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "hull"), FLUID_BLUNT] = 0.0
    n = len(flow)
    z = np.zeros((n, 1))
    res = IntervalResult(dt, eps=z, eps_rate=z, alpha=z, crank_speed=z, taut=np.zeros((n, 1), bool),
                         flow=np.asarray(flow, float)[:, None], thrust=np.asarray(thrust, float)[:, None],
                         water_volume=np.asarray(water, float)[:, None],
                         ejected_volume=p.v_max - np.asarray(water, float)[:, None])
    inputs = surge_inputs(hull, hull.added_mass, res)
    speeds = np.empty(n)
    m0, qf, damping, qv = model.dof_M0, data.qfrc_applied, model.dof_damping, data.qvel
    for j in range(n):
        write_step(inputs, j, m0, qf, damping, qv)
        mujoco.mj_step(model, data)
        speeds[j] = qv[0]
    end_interval(inputs, damping)
    return speeds


#: The shrinking rocket (docs/VERIFICATION.md 11): P3's spheroid with a shell of 2% of its water's
#: mass, emptied at a constant outflow from V_max to 5% of it in 1 s.
ROCKET_SHELL, ROCKET_EMPTY, ROCKET_SECONDS = 0.02, 0.05, 1.0


def _rocket_runs(quick: bool) -> dict:
    """The shrinking rocket in this project (the shape law, Lamb's added mass of the current
    spheroid) and on native MuJoCo (no added mass), and its closed forms. Cached per process."""
    if "rocket" in _ROCKET_CACHE:
        return _ROCKET_CACHE["rocket"]
    p = load_prototype("prototype3")
    a, b0, v_max = 0.5 * p.shell_length, p.sections[0].radius, p.v_max
    k10 = spheroid_coefficients(a / b0)[0]
    x_am = k10 * RHO_WATER * 4.0 / 3.0 * math.pi * a * b0 * b0  # Lamb's m11 of the full spheroid
    shell = ROCKET_SHELL * RHO_WATER * v_max
    base = SurgeHull.from_prototype(p, added_mass=x_am, added_mass_law="shape")
    hull = dataclasses.replace(base, mass=shell)
    vacuum_hull = dataclasses.replace(hull, added_mass=0.0, added_mass_law="constant")
    n = int(round(ROCKET_SECONDS / DT))
    q_flow = (1.0 - ROCKET_EMPTY) * v_max / ROCKET_SECONDS  # m^3/s
    flow = np.full(n, q_flow)
    water = v_max - q_flow * (np.arange(n) + 0.5) * DT  # step midpoints
    thrust = jet_thrust(flow, p.nozzle_area, p.c_f_out, p.c_f_in)
    u = _prescribed_surge(p, hull, flow, thrust, water, DT)
    u_native = _prescribed_surge(p, vacuum_hull, flow, thrust, water, DT)
    q = p.c_f_out * q_flow / p.nozzle_area  # the jet's speed relative to the hull (m/s), eq 10
    v1 = ROCKET_EMPTY * v_max

    def added(v):  # Lamb's m11 of the spheroid of the same length holding v
        b = b0 * math.sqrt(v / v_max)
        return spheroid_coefficients(a / b)[0] * RHO_WATER * 4.0 / 3.0 * math.pi * a * b * b

    expected = rocket_shrinking(q, RHO_WATER, v_max, v1, lambda v: shell + RHO_WATER * v, added)
    out = dict(t=((np.arange(n) + 1) * DT).tolist(), u=u, u_native=u_native, q=q, expected=expected,
               vacuum=rocket_in_vacuum(q, shell + RHO_WATER * v_max, shell + RHO_WATER * v1),
               constant=rocket_constant_added_mass(q, shell + RHO_WATER * v_max, shell + RHO_WATER * v1, x_am),
               ratio=(shell + RHO_WATER * v_max) / (shell + RHO_WATER * v1))
    _ROCKET_CACHE["rocket"] = out
    return out


_ROCKET_CACHE: dict = {}


def shrinking_rocket(quick: bool) -> CaseResult:
    """Weymouth & Triantafyllou (2013): a body that ejects its volume, its added mass shrinking
    with it, in ideal fluid; its speed when it has emptied against the momentum equation's
    closed form."""
    r = _rocket_runs(quick)
    measured, native = float(r["u"][-1]), float(r["u_native"][-1])
    return CaseResult(
        "shrinking_rocket", f"P3's spheroid, shell 2% of its water, emptied to 5% in 1 s at q = {r['q']:.3f} m/s"
        f" (mass ratio {r['ratio']:.1f}), drag off: final speed (vacuum {r['vacuum']:.4f},"
        f" constant X_AM {r['constant']:.4f} m/s)",
        "d[(M + m_a) U]/dV = rho (U - q), m_a Lamb's m11 of the shrinking spheroid (docs/VERIFICATION.md 11)",
        "m/s", r["expected"], measured, error_of(measured, r["expected"], True), 1e-4, True,
        native_of(native, r["expected"], True, 1e-4, "no added mass: the rocket in vacuum, q ln(M0 / M1)"),
        dict(x=r["t"], y=r["u"].tolist(), native_y=r["u_native"].tolist(), x_label="time (s)",
             y_label="speed (m/s)"))


def shrinking_rocket_vs_vacuum(quick: bool) -> CaseResult:
    """Weymouth & Triantafyllou (2013)'s finding: the shrinking rocket in a dense fluid ends faster
    than the same rocket in vacuum (its added-mass energy recovered): U / U_vacuum above 1."""
    r = _rocket_runs(quick)
    measured, native = float(r["u"][-1]) / r["vacuum"], float(r["u_native"][-1]) / r["vacuum"]
    return CaseResult(
        "shrinking_rocket_vs_vacuum", "the shrinking rocket's final speed over the same rocket's in vacuum"
        f" ({r['vacuum']:.4f} m/s; with a constant X_AM it would be {r['constant'] / r['vacuum']:.3f})",
        "Weymouth & Triantafyllou 2013, J. Fluid Mech. 721: added-mass recovery beats the vacuum rocket",
        "-", 1.0, measured, error_of(measured, 1.0, False), 0.0, False,
        native_of(native, 1.0, False, 0.0, "no added mass: exactly the vacuum rocket", bound="above"),
        bound="above")



def energy_closure(quick: bool) -> CaseResult:
    """Eq 9's kinetic-energy balance over a 25 s run (docs/ENERGY.md): jet work = Delta KE + drag
    dissipation + the mass-flux term -1/2 dM/dt U^2; the relative residual."""
    p = load_prototype("prototype3")
    res = simulate_reference(p, float(p.omega_for_pulse_rate(1.13)), 25.0, DT)
    b = res.energy_balance()
    residual = float(b.residual / b.jet_work)
    return CaseResult(
        "energy_closure", "P3 at 1.13 pps, 25 s: (jet work - Delta KE - drag energy - mass-flux term) / jet work",
        "the energy equation of eq 9 (docs/ENERGY.md section 7)", "-", 0.0, residual, residual, 1e-3, False, None)


def energy_account(quick: bool) -> CaseResult:
    """The whole account from the battery to the wake (docs/ENERGY.md section 8) over the steady
    cycles of P3 at 1.13 pps under the motor reading: electrical input minus every named term
    (losses, stores, model-defect terms, jet, hull, drag, wake) over the electrical input."""
    p = load_prototype("prototype3")
    duration = 10.0 if quick else 25.0
    run = simulate_reference(p, float(p.omega_for_pulse_rate(1.13)), duration, DT, loaded_speed="motor")
    acc = energy.cycle_account(p, run.series())
    measured = float(acc.relative_residual)
    return CaseResult(
        "energy_account", f"P3 at 1.13 pps, motor reading, {acc.cycles} steady cycles: |electrical input"
        " - every named term| / electrical input",
        "the energy account of docs/ENERGY.md section 8 (conservation of energy)", "-", 0.0, measured,
        measured, 1e-3, False, None)


def square_cycle(constants: energy.EnergyConstants, q_out: float, u: float, n_out: int = 300, n_in: int = 500,
                 cycles: int = 4) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Flow (m^3/s), thrust (N) and speed (m/s) per step of a steady pulsed jet at constant hull
    speed ``u``: ``n_out`` steps out at nozzle speed ``q_out`` (m/s), the same volume back in over
    ``n_in`` steps, ``cycles`` times; the thrust is eq 13's rho C_f Q |Q| / a_n of each phase."""
    a = constants.nozzle_area
    flow_out = q_out * a / constants.c_f_out
    flow_in = -flow_out * n_out / n_in
    flow = np.tile(np.r_[np.full(n_out, flow_out), np.full(n_in, flow_in)], cycles)
    thrust = RHO_WATER * np.where(flow > 0, constants.c_f_out, constants.c_f_in) * flow * np.abs(flow) / a
    return flow, thrust, np.full(flow.shape, u)


def pulsed_jet_efficiency(quick: bool) -> CaseResult:
    """A steady pulsed jet at constant hull speed U (equal volumes out at q_o and in at q_i): the
    accounted propulsive efficiency is 2 U (q_o - q_i) / (q_o^2 + q_i^2), below the Froude bound
    2 / (1 + q_o / U) whenever U <= q_o q_i / (q_o - q_i) (docs/ENERGY.md)."""
    c = energy.EnergyConstants.from_prototype(load_prototype("prototype3"))
    q_o, u = 0.5, 0.05
    flow, thrust, speed = square_cycle(c, q_o, u)
    # the inflow phase's nozzle speed from the cycle's construction, not from energy.nozzle_speed:
    # equal volumes, so the inflow lasts n_out / n_in as long, and q = C_f Q / A_nz in each phase
    n_out, n_in = int(np.sum(flow > 0)), int(np.sum(flow < 0))
    q_i = q_o * (c.c_f_in / c.c_f_out) * n_out / n_in
    w = energy.window_energy(thrust, flow, np.full(flow.size, 3e-4), speed, DT, c, u0=u)
    expected = 2 * u * (q_o - q_i) / (q_o**2 + q_i**2)
    measured = float(w.propulsive_efficiency)
    bound = float(energy.froude_bound(u, q_o))
    return CaseResult(
        "pulsed_jet_efficiency", f"steady pulsed jet, U = {u} m/s, q_o = {q_o} m/s, q_i = {q_i:.3g} m/s:"
        f" efficiency 2 U (q_o - q_i) / (q_o^2 + q_i^2) (Froude bound {bound:.4f})",
        "energy per cycle of the jet's two phases (docs/ENERGY.md)", "-", expected, measured,
        error_of(measured, expected, True), 1e-9, True, None)


CASES: tuple[Callable[[bool], CaseResult], ...] = (
    _acceleration_case(0), _acceleration_case(1), _acceleration_case(2),
    munk_moment, lamb_table, lamb_closed_form, neutral_buoyancy, pitch_period, terminal_velocity,
    ideal_fluid_energy, ideal_fluid_impulse, ideal_fluid_order, pulsed_jet_efficiency,
    energy_closure, energy_account, shrinking_added_mass, shrinking_rocket, shrinking_rocket_vs_vacuum, *PAPER_CASES,
    eq9_reference,
)


def run_cases(quick: bool = False) -> list[CaseResult]:
    """Run the catalogue, fastest first; ``quick`` shortens the runs that have a long form."""
    return [_run_one(case, quick) for case in CASES]


def _run_one(case: Callable[[bool], CaseResult], quick: bool) -> CaseResult:
    # A case that raises is a failed case with its reason, not a scorecard lost to a traceback.
    try:
        return case(quick)
    except Exception as exc:  # noqa: BLE001
        reason = " ".join(f"{type(exc).__name__}: {exc}".split())
        return CaseResult(getattr(case, "__name__", "case"), f"raised {reason}", "-", "-", math.nan, math.nan,
                          math.nan, 0.0, False, None)
