"""The vehicle free in six degrees of freedom on MuJoCo: one vehicle, or N on ``mujoco.batch``.

The hull (:class:`~softjet_env.physics.free_hull.FreeHull`) is one MuJoCo body on a free joint,
its origin O at the ellipsoid's centre (the centre of buoyancy), its centre of mass h below.
Who computes what (docs/MODEL_6DOF.md, "Who computes which force"):

* MuJoCo: the rigid body (mass M_th + rho V(t) and its inertia, rewritten before every physics
  step; Coriolis and centripetal terms; gravity at the centre of mass); the ellipsoid fluid model
  with ``fluidcoef = (C_d/2, 0, 1.5, 0, 0)`` and viscosity 0: blunt drag, angular drag and the
  velocity-dependent added-mass terms (m_A v) x omega and (m_A v) x v + (I_A omega) x omega, with
  its virtual masses overwritten by the hull's added masses, all relative to the current (MuJoCo's
  ``wind``); the rotational added inertia (m44, m55, m66) as the free joint's armature on its three
  rotational dofs, which are body-frame, so the armature is exactly the body-frame diagonal.
* Here: buoyancy at O, the jet thrust along the nozzle axis at the nozzle, and the translational
  added-mass term -A_v dv_r/dt. The free joint's translational dofs are world-frame, so in them the
  body-frame diagonal A_v is the rotating matrix R A_v R^T and the term is not an armature. It is
  made exact by solving, at the current state (after ``mj_step1``, or ``forward`` to the velocity
  stage on the batch), the augmented system

      (M + blockdiag(R A_v R^T, 0)) a = qfrc_passive - qfrc_bias + Q_thrust + Q_buoyancy + g_v,
      g_v = (R A_v (omega x v_r), 0),

  and applying Q = Q_thrust + Q_buoyancy + g_v - blockdiag(R A_v R^T, 0) a through
  ``qfrc_applied``: MuJoCo's own M^-1 (qfrc_passive - qfrc_bias + Q) is then exactly a, the
  acceleration of the body plus its body-frame added mass. Nothing is lagged, so it stays stable
  for any added mass. The integrator is semi-implicit Euler (``Euler``, no joint damping), whose
  velocity update uses exactly that acceleration; an implicit integrator would add velocity
  derivatives of the fluid forces to the matrix and break the identity.

:class:`FreeBodyPhysics` (one MjData, ``mj_step1`` / ``mj_step2``) and :class:`FreeBodyBatch`
(``Batch.forward`` to the velocity stage, then ``Batch.step``) share :func:`_added_mass_force`;
for equal inputs vehicle i of the batch follows the single simulator's arithmetic.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from .. import limits
from ..errors import ParameterError
from ..physics.actuator import IntervalResult
from ..physics.free_hull import ANGULAR_DRAG_COEFFICIENT, GRAVITY, FreeHull, NozzleServo
from ..prototypes.prototype import RHO_WATER, Prototype
from .backend_base import SingleData
from .batch_state import BatchBackend
from .hull_mapping import blunt_drag, free_inputs
from .mjcf import FLUID_BLUNT
from .single import BAD_STATE_WARNINGS

# geom_fluid: [flag, 5 coefficients, 3 virtual masses, 3 virtual inertias], the last six per unit
# fluid density (MuJoCo multiplies them by the density).
_FLUID_VIRTUAL = slice(6, 12)

_TEMPLATE = """<mujoco model="softjet3d-{name}">
  <compiler angle="radian" autolimits="true"/>
  <size memory="256K"/>
  <option timestep="{dt}" density="{rho}" viscosity="0" integrator="Euler" gravity="0 0 {g}" wind="{wind}">
    <!-- autoreset off: an unstable step must end the episode (SoftJet3D-v0 reads the warnings) -->
    <flag autoreset="disable"/>
  </option>
  <visual>
    <global offwidth="1280" offheight="960"/>
    <headlight ambient="0.35 0.38 0.42" diffuse="0.5 0.5 0.5"/>
    <rgba haze="0.15 0.32 0.45 1"/>
  </visual>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.20 0.45 0.60" rgb2="0.02 0.10 0.18" width="256" height="256"/>
    <material name="skin" rgba="0.95 0.62 0.35 0.35"/>
    <material name="rigid" rgba="0.25 0.25 0.28 1"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 2.5" dir="0 0 -1" directional="true" diffuse="0.7 0.7 0.7"/>
    <body name="hull" pos="0 0 0">
      <freejoint name="free"/>
      <inertial pos="0 0 {zg}" mass="{mass}" diaginertia="{ixx} {iyy} {iyy}"/>
      <geom name="hull" type="ellipsoid" size="{a} {b} {b}" mass="0" fluidshape="ellipsoid" fluidcoef="{blunt} 0 {angular} 0 0" contype="0" conaffinity="0" rgba="0 0 0 0" group="3"/>
      <geom name="shell" type="ellipsoid" size="{a_vis} {b} {b}" pos="{shell_x} 0 0" material="skin" mass="0" contype="0" conaffinity="0" group="1"/>
      <geom name="head" type="sphere" size="{head}" pos="{head_x} 0 0" material="rigid" mass="0" contype="0" conaffinity="0" group="1"/>
      <body name="nozzle" pos="{nz_x} 0 {nz_z}">
        <geom name="nozzle" type="cylinder" size="{nz_r} {nz_half}" pos="{nz_half_neg} 0 0" euler="0 1.5707963 0" material="rigid" mass="0" contype="0" conaffinity="0" group="1"/>
        <site name="nozzle" pos="{nz_exit} 0 0" size="0.004" rgba="0.1 0.5 1 1" group="1"/>
      </body>
      <camera name="track" mode="trackcom" pos="-0.5 -0.5 0.25" xyaxes="0.707 -0.707 0 0.25 0.25 0.935" fovy="45"/>
      <!-- farther back, for videos of waypoint runs (docs/media/softjet3d_waypoint.gif) -->
      <camera name="chase" mode="trackcom" pos="-1.1 -1.1 0.9" xyaxes="0.707 -0.707 0 0.354 0.354 0.866" fovy="50"/>
    </body>
  </worldbody>
</mujoco>
"""


def build_free_mjcf(prototype: Prototype, hull: FreeHull, physics_dt: float = 1e-3, *,
                    drag: bool = True, gravity: bool = True, current=(0.0, 0.0, 0.0)) -> str:
    """The MJCF of the free hull (SI units). The virtual masses and armature are set after compiling.

    The nozzle is a massless child body without a joint (welded), so its visual can turn with the
    servo angles without entering the dynamics.
    """
    if not (physics_dt > 0 and math.isfinite(physics_dt)):
        raise ParameterError("physics_dt", f"must be > 0 s, got {physics_dt!r}")
    a, b, _ = hull.semi_axes
    inertia = hull.inertia(hull.v_max)
    nz_r = math.sqrt(prototype.nozzle_area / math.pi)
    nz_half = 0.1 * a
    values = dict(
        name=prototype.name,
        dt=repr(float(physics_dt)),
        rho=RHO_WATER,
        g=repr(-GRAVITY if gravity else 0.0),
        wind=" ".join(repr(c) for c in limits.check_current("current", current)),
        zg=repr(-hull.cb_offset),
        mass=repr(float(hull.mass(hull.v_max))),
        ixx=repr(float(inertia[0])),
        iyy=repr(float(inertia[1])),
        a=repr(a),
        b=repr(b),
        blunt=repr(blunt_drag(hull.c_d) if drag else 0.0),
        angular=repr(ANGULAR_DRAG_COEFFICIENT if drag else 0.0),
        a_vis=repr(0.8 * a),
        shell_x=repr(-0.15 * a),
        head=repr(0.55 * b),
        head_x=repr(0.6 * a),
        nz_x=repr(hull.nozzle_position[0]),
        nz_z=repr(hull.nozzle_position[2]),
        nz_r=repr(nz_r),
        nz_half=repr(nz_half),
        nz_half_neg=repr(-nz_half),
        nz_exit=repr(-2.0 * nz_half),
    )
    return _TEMPLATE.format(**values)


def _vector3(key: str, value) -> np.ndarray:
    v = np.asarray(value, dtype=float)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ParameterError(key, f"must be 3 finite numbers (m/s, world frame), got {value!r}")
    return v


def compile_free_model(prototype: Prototype, hull: FreeHull, physics_dt: float = 1e-3, *,
                       drag: bool = True, gravity: bool = True, current=(0.0, 0.0, 0.0)) -> mujoco.MjModel:
    """The compiled model with the hull's added masses in the fluid model and the armature."""
    model = mujoco.MjModel.from_xml_string(
        build_free_mjcf(prototype, hull, physics_dt, drag=drag, gravity=gravity, current=current))
    geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "hull")
    am = np.asarray(hull.added_mass)
    # MuJoCo applies the velocity-dependent added-mass terms with these (per unit density); the
    # acceleration terms are the armature (rotation) and _added_mass_force (translation).
    model.dof_armature[:] = [0.0, 0.0, 0.0, *am[3:]]
    mujoco.mj_setConst(model, mujoco.MjData(model))
    # after mj_setConst, which recomputes the virtual masses from the ellipsoid's shape
    model.geom_fluid[geom, _FLUID_VIRTUAL] = am / RHO_WATER
    return model


def _dense_index(model: mujoco.MjModel) -> np.ndarray:
    """Index array mapping MjData.M (sparse, nM) to the dense (nv, nv) mass matrix."""
    data = mujoco.MjData(model)
    data.M[:] = np.arange(model.nM, dtype=float)
    dense = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, dense)
    return dense.astype(np.int64)


def quat_to_mat(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3), body to world, of unit quaternions (w, x, y, z) (..., 4)."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
    ], axis=-1).reshape(q.shape[:-1] + (3, 3))


def euler_to_quat(roll: float = 0.0, pitch: float = 0.0, yaw: float = 0.0) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of z-y-x (yaw, pitch, roll) rotations (rad)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return np.array([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy])


def mat_to_euler(R: np.ndarray) -> np.ndarray:
    """(roll, pitch, yaw) (rad), shape (..., 3), of rotation matrices (..., 3, 3) (z-y-x)."""
    pitch = np.arcsin(np.clip(-R[..., 2, 0], -1.0, 1.0))
    yaw = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    roll = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    return np.stack([roll, pitch, yaw], axis=-1)


_NEXT, _PREV = np.array([1, 2, 0]), np.array([2, 0, 1])


def _cholesky_solve(a, b):
    """x of a x = b for N symmetric positive definite n x n matrices given as nested lists of
    (N,) arrays ``a[i][j]`` (i >= j read) and ``b[i]``: Cholesky column by column, vectorized
    over N (np.linalg.solve loops over the N small matrices, ten times slower at N = 1024)."""
    n = len(b)
    L = [[None] * n for _ in range(n)]
    for j in range(n):
        d = a[j][j]
        for k in range(j):
            d = d - L[j][k] * L[j][k]
        ljj = np.sqrt(d)
        L[j][j] = ljj
        inv = 1.0 / ljj
        for i in range(j + 1, n):
            s = a[i][j]
            for k in range(j):
                s = s - L[i][k] * L[j][k]
            L[i][j] = s * inv
    y = []
    for i in range(n):
        s = b[i]
        for k in range(i):
            s = s - L[i][k] * y[k]
        y.append(s / L[i][i])
    x = [None] * n
    for i in reversed(range(n)):
        s = y[i]
        for k in range(i + 1, n):
            s = s - L[k][i] * x[k]
        x[i] = s / L[i][i]
    return x


def _added_mass_force(R, qvel, m_dense, bias, passive, f_body, m_body, buoyancy, a_lin, wind, a_rate=None,
                      half_dt=0.0):
    """qfrc_applied (N, 6) that makes MuJoCo's acceleration that of body plus added mass.

    ``R`` (N, 3, 3) body-to-world rotations (MuJoCo's ``xmat`` at the current state);
    ``f_body``/``m_body`` (N, 3): the wrench at O in body axes that MuJoCo does not compute (thrust,
    external); ``buoyancy`` (N,) N upward at O; ``a_lin`` (N, 3) body-frame m11, m22, m33 (kg);
    ``wind`` (N, 3) the current (m/s, world). See the module docstring for the equations.

    ``a_rate`` (N, 3) d(m11, m22, m33)/dt (kg/s) of a shrinking added mass: its momentum form adds
    the body-frame force -a_rate v_r (docs/MODEL.md section 5a), taken at the step's midpoint
    velocity v_r + a dt/2 (trapezoidal, ``half_dt`` = dt/2): the a dt/2 part joins the solved
    matrix, so the force is again exact for the acceleration MuJoCo will compute.

    Written component by component on (N,) arrays, the arithmetic of
    :func:`_added_mass_force_one` (the single vehicle's, which solves through MuJoCo's
    factorization instead: the batch test compares the two).
    """
    r0, r1, r2, r3, r4, r5, r6, r7, r8 = R.reshape(-1, 9).T
    vx, vy, vz = (qvel[:, :3] - wind).T
    ox, oy, oz = qvel[:, 3:6].T
    u = r0 * vx + r3 * vy + r6 * vz  # v_r = R^T (v - w)
    v = r1 * vx + r4 * vy + r7 * vz
    w = r2 * vx + r5 * vy + r8 * vz
    a1, a2, a3 = a_lin.T
    gx, gy, gz = a1 * (oy * w - oz * v), a2 * (oz * u - ox * w), a3 * (ox * v - oy * u)  # A (omega x v_r)
    fx, fy, fz = f_body.T
    if a_rate is not None:
        d1, d2, d3 = a_rate.T
        fx, fy, fz = fx - d1 * u, fy - d2 * v, fz - d3 * w
        a1, a2, a3 = a1 + half_dt * d1, a2 + half_dt * d2, a3 + half_dt * d3
    hx, hy, hz = fx + gx, fy + gy, fz + gz
    qx = r0 * hx + r1 * hy + r2 * hz
    qy = r3 * hx + r4 * hy + r5 * hz
    qz = r6 * hx + r7 * hy + r8 * hz + buoyancy
    w00 = a1 * r0 * r0 + a2 * r1 * r1 + a3 * r2 * r2  # R diag(a) R^T
    w01 = a1 * r0 * r3 + a2 * r1 * r4 + a3 * r2 * r5
    w02 = a1 * r0 * r6 + a2 * r1 * r7 + a3 * r2 * r8
    w11 = a1 * r3 * r3 + a2 * r4 * r4 + a3 * r5 * r5
    w12 = a1 * r3 * r6 + a2 * r4 * r7 + a3 * r5 * r8
    w22 = a1 * r6 * r6 + a2 * r7 * r7 + a3 * r8 * r8
    mx, my, mz = m_body.T
    rhs = list((passive - bias).T)
    for k, val in enumerate((qx, qy, qz, mx, my, mz)):
        rhs[k] = rhs[k] + val
    lhs = [[m_dense[:, i, j] for j in range(6)] for i in range(6)]
    for (i, j), val in (((0, 0), w00), ((1, 0), w01), ((2, 0), w02), ((1, 1), w11), ((2, 1), w12), ((2, 2), w22)):
        lhs[i][j] = lhs[i][j] + val
    ax, ay, az = _cholesky_solve(lhs, rhs)[:3]
    return np.stack([qx - (w00 * ax + w01 * ay + w02 * az), qy - (w01 * ax + w11 * ay + w12 * az),
                     qz - (w02 * ax + w12 * ay + w22 * az), mx, my, mz], axis=1)


def _added_mass_force_one(model, data, R, qvel, bias, passive, f_body, m_body, buoyancy, a_lin, wind, a_rate,
                          half_dt, y, x, out) -> None:
    """:func:`_added_mass_force` for one vehicle, written into ``out`` (6,); ``R`` the flat
    row-major rotation, every vector a list of floats (numpy's per-call overhead on 3-vectors was
    most of the single vehicle's step, docs/MODEL_6DOF.md "Cost").

    The same equations, solved with MuJoCo's own factorization of M (``mj_solveM``, valid after
    ``mj_step1``) by the Woodbury form: with P the translational rows and A = R diag(a) R^T,
    (M + P^T A P) acc = rhs gives (I + S A) P acc = P M^-1 rhs, S = P M^-1 P^T, a 3 x 3 system
    solved by Cramer's rule. ``y`` (4, 6) holds rhs in row 0 and the unit vectors e0, e1, e2 in
    rows 1-3 (set once); ``x`` (4, 6) receives M^-1 y."""
    r0, r1, r2, r3, r4, r5, r6, r7, r8 = R
    vx, vy, vz, ox, oy, oz = qvel
    vx -= wind[0]
    vy -= wind[1]
    vz -= wind[2]
    u = r0 * vx + r3 * vy + r6 * vz  # v_r = R^T (v - w)
    v = r1 * vx + r4 * vy + r7 * vz
    w = r2 * vx + r5 * vy + r8 * vz
    a1, a2, a3 = a_lin
    gx, gy, gz = a1 * (oy * w - oz * v), a2 * (oz * u - ox * w), a3 * (ox * v - oy * u)  # A (omega x v_r)
    fx, fy, fz = f_body
    if a_rate is not None:
        d1, d2, d3 = a_rate
        fx -= d1 * u
        fy -= d2 * v
        fz -= d3 * w
        a1 += half_dt * d1
        a2 += half_dt * d2
        a3 += half_dt * d3
    # world-frame: q = R f (+ buoyancy) + R A (omega x v_r)
    qx = r0 * (fx + gx) + r1 * (fy + gy) + r2 * (fz + gz)
    qy = r3 * (fx + gx) + r4 * (fy + gy) + r5 * (fz + gz)
    qz = r6 * (fx + gx) + r7 * (fy + gy) + r8 * (fz + gz) + buoyancy
    # A = R diag(a) R^T
    w00 = a1 * r0 * r0 + a2 * r1 * r1 + a3 * r2 * r2
    w01 = a1 * r0 * r3 + a2 * r1 * r4 + a3 * r2 * r5
    w02 = a1 * r0 * r6 + a2 * r1 * r7 + a3 * r2 * r8
    w11 = a1 * r3 * r3 + a2 * r4 * r4 + a3 * r5 * r5
    w12 = a1 * r3 * r6 + a2 * r4 * r7 + a3 * r5 * r8
    w22 = a1 * r6 * r6 + a2 * r7 * r7 + a3 * r8 * r8
    mx, my, mz = m_body
    p0, p1, p2, p3, p4, p5 = passive
    b0, b1, b2, b3, b4, b5 = bias
    y[0] = (p0 - b0 + qx, p1 - b1 + qy, p2 - b2 + qz, p3 - b3 + mx, p4 - b4 + my, p5 - b5 + mz)
    mujoco.mj_solveM(model, data, x, y)
    h0, h1, h2, _, _, _, s00, s10, s20, _, _, _, s01, s11, s21, _, _, _, s02, s12, s22 = x.ravel()[:21].tolist()
    # B = I + S A (S symmetric; columns of M^-1 P^T are rows 1-3 of x)
    c00 = 1.0 + s00 * w00 + s01 * w01 + s02 * w02
    c01 = s00 * w01 + s01 * w11 + s02 * w12
    c02 = s00 * w02 + s01 * w12 + s02 * w22
    c10 = s10 * w00 + s11 * w01 + s12 * w02
    c11 = 1.0 + s10 * w01 + s11 * w11 + s12 * w12
    c12 = s10 * w02 + s11 * w12 + s12 * w22
    c20 = s20 * w00 + s21 * w01 + s22 * w02
    c21 = s20 * w01 + s21 * w11 + s22 * w12
    c22 = 1.0 + s20 * w02 + s21 * w12 + s22 * w22
    k00, k01, k02 = c11 * c22 - c12 * c21, c02 * c21 - c01 * c22, c01 * c12 - c02 * c11
    det = c00 * k00 + c10 * k01 + c20 * k02
    k10, k11, k12 = c12 * c20 - c10 * c22, c00 * c22 - c02 * c20, c02 * c10 - c00 * c12
    k20, k21, k22 = c10 * c21 - c11 * c20, c01 * c20 - c00 * c21, c00 * c11 - c01 * c10
    ax = (k00 * h0 + k01 * h1 + k02 * h2) / det  # the translational acceleration P acc
    ay = (k10 * h0 + k11 * h1 + k12 * h2) / det
    az = (k20 * h0 + k21 * h1 + k22 * h2) / det
    out[:] = (qx - (w00 * ax + w01 * ay + w02 * az), qy - (w01 * ax + w11 * ay + w12 * az),
              qz - (w02 * ax + w12 * ay + w22 * az), mx, my, mz)


class _FreeBodyBase:
    """What the single and batched simulators share: hull, actuator, servo, per-step inputs, the
    per-vehicle coefficients' mapping, the snapshot fields and the (N, ...) state accessors."""

    def _setup(self, prototype, n, physics_dt, motor_time_constant, hull, drag, gravity, current, readings):
        hull = FreeHull.from_prototype(prototype) if hull is None else hull
        self.setup_vehicles(prototype, n, physics_dt, motor_time_constant, readings, hull.c_d, hull.added_mass[0])
        self.hull = hull
        self.gravity = bool(gravity)
        self.drag = bool(drag)
        self.current = np.array(limits.check_current("current", current))
        self.model = compile_free_model(prototype, self.hull, physics_dt, drag=drag, gravity=gravity,
                                        current=self.current)
        self.hull_body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "hull")
        self.nozzle_body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "nozzle")
        self.hull_geom = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, "hull")
        self._dense = _dense_index(self.model)
        h = self.hull
        self.servo = NozzleServo(self.n, limit=h.nozzle_limit, time_constant=h.nozzle_time_constant,
                                 steerable=h.steerable_nozzle)
        # per vehicle: domain randomization changes m11 (set_coefficients)
        self._a_lin = np.tile(np.asarray(h.added_mass[:3], dtype=float), (self.n, 1))
        self._wind = np.tile(self.current, (self.n, 1))  # per vehicle: set_current changes it
        self.external_force = np.zeros((self.n, 3))   # body-frame force at O (N), e.g. for tests
        self.external_moment = np.zeros((self.n, 3))  # body-frame moment about O (N m)
        self.last: IntervalResult | None = None
        self.last_nozzle: np.ndarray | None = None
        #: None, or a list to which :meth:`FreeBodyPhysics.step` appends each physics step's
        #: rotation, velocities before and after, mass matrix and forces (sim/energy_runs.py's 6-DOF
        #: energy account; docs/ENERGY.md section 8)
        self.energy_log: list | None = None

    def _step_inputs(self, omega_command, n_steps, nozzle_command):
        if int(n_steps) != n_steps or n_steps < 1:
            raise ParameterError("n_steps", f"must be an integer >= 1, got {n_steps!r}")
        n_steps = int(n_steps)
        res = self.actuator.advance(omega_command, self.physics_dt, n_steps)
        self.shell.record(res)
        angles = self.servo.advance(nozzle_command, self.physics_dt, n_steps)
        f, m = self.hull.thrust_wrench(res.thrust, angles[..., 0], angles[..., 1])  # (n_steps, N, 3)
        f = f + self.external_force
        m = m + self.external_moment
        inputs = free_inputs(self.hull, self._a_lin, res, self.gravity)
        self._a_steps, self._a_rates = inputs.a_steps, inputs.a_rates
        mass, inertia, buoy = inputs.mass, inputs.inertia, inputs.buoyancy
        return res, angles, f, m, mass, inertia, buoy

    def _check_reset(self, velocity, angular_velocity, position, attitude):
        vel = _vector3("velocity", velocity)
        ang = _vector3("angular_velocity", angular_velocity)
        pos = _vector3("position", position)
        att = _vector3("attitude", attitude)
        return vel, ang, pos, euler_to_quat(*att)

    # -- per-vehicle coefficients (domain randomization; set_coefficients: sim/backend_base.py) --
    def hull_fields(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Writable views of the hull's per-vehicle model fields: body mass (N,) (kg), body inertia
        (N, 3) (kg m^2), the hull geom's geom_fluid row (N, 12)."""
        raise NotImplementedError

    def apply_hull_coefficients(self, sel, *, drag: bool, added_mass: bool) -> None:
        """``c_d``: MuJoCo's blunt drag C_d / 2 (with drag on); ``added_mass``: the surge added mass
        m11 (kg), in the translational added-mass term and the fluid model's virtual mass along x
        together, so the velocity-dependent terms (Munk moment) stay consistent."""
        fluid = self.hull_fields()[2]
        if drag and self.drag:
            fluid[sel, FLUID_BLUNT] = blunt_drag(self.c_d[sel])
        if added_mass:
            m11 = self.added_mass[sel]
            self._a_lin[sel, 0] = m11
            fluid[sel, _FLUID_VIRTUAL.start] = m11 / RHO_WATER

    def set_current(self, current, index=None) -> None:
        """The water's velocity (m/s, world) per vehicle from now on: (3,) or (N, 3) for vehicles
        ``index`` (default all); each magnitude within limits.OPTION_BOUNDS["current"]. It enters
        both the added-mass term and MuJoCo's fluid model (``wind``), as the constructor's
        ``current`` does (a time-varying current, docs/REALISM.md section 3, is set per interval)."""
        sel = slice(None) if index is None else np.asarray(index, dtype=np.int64).reshape(-1)
        count = np.arange(self.n)[sel].size
        c = np.broadcast_to(np.asarray(current, dtype=float), (count, 3))
        speed = np.sqrt(np.sum(c * c, axis=1)) if count else np.zeros(0)
        bound = limits.OPTION_BOUNDS["current"]
        if not (np.all(np.isfinite(c)) and all(bound.contains(float(v)) for v in speed)):
            raise ParameterError("current", f"each magnitude must lie in {bound.describe()}, got {c.tolist()!r}")
        self._wind[sel] = c
        self._set_wind(sel, c)

    def _set_wind(self, sel, value) -> None:
        raise NotImplementedError

    @property
    def water_velocity(self) -> np.ndarray:
        """The current (N, 3) (m/s, world) each vehicle swims in."""
        return self._wind.copy()

    @property
    def added_mass_m11(self) -> np.ndarray:
        """Surge added mass m11 (kg) per vehicle."""
        return self._a_lin[:, 0].copy()

    # -- snapshots (pickling, deepcopy): sim/backend_base.py, plus these fields ---------------------
    def init_arguments(self) -> tuple[tuple, dict]:
        kw = dict(physics_dt=self.physics_dt, motor_time_constant=self._motor_time_constant0, hull=self.hull,
                  drag=self.drag, gravity=self.gravity, current=tuple(self.current.tolist()), **self.readings)
        if hasattr(self, "batch"):
            return (self.prototype, self.n), dict(kw, nthread=self.nthread)
        return (self.prototype,), kw

    def extra_state(self) -> dict:
        mass, inertia, fluid = self.hull_fields()
        return {
            "a_lin": self._a_lin.copy(), "fluid": fluid.copy(), "body_mass": mass.copy(),
            "body_inertia": inertia.copy(), "nozzle_angles": self.servo.angles.copy(),
            "external_force": self.external_force.copy(), "external_moment": self.external_moment.copy(),
            "last": self.last, "last_nozzle": self.last_nozzle, "wind": self._wind.copy(),
        }

    def restore_extra(self, state: dict) -> None:
        mass, inertia, fluid = self.hull_fields()
        self._a_lin[:] = state["a_lin"]
        fluid[:] = state["fluid"]  # the drag and the virtual masses as they were
        mass[:] = state["body_mass"]
        inertia[:] = state["body_inertia"]
        self.servo.angles[:] = state["nozzle_angles"]
        self.external_force[:] = state["external_force"]
        self.external_moment[:] = state["external_moment"]
        self.last, self.last_nozzle = state["last"], state["last_nozzle"]
        if "wind" in state and not np.array_equal(state["wind"], self._wind):
            self.set_current(state["wind"])

    # -- state, (N, ...) arrays (SI units) --------------------------------------------------------
    @property
    def position(self) -> np.ndarray:
        """(N, 3) position of O (m), world frame."""
        return self.qpos[:, :3].copy()

    @property
    def quaternion(self) -> np.ndarray:
        """(N, 4) attitude quaternions (w, x, y, z), body to world."""
        return self.qpos[:, 3:7].copy()

    @property
    def rotation(self) -> np.ndarray:
        """(N, 3, 3) body-to-world rotation matrices."""
        return quat_to_mat(self.qpos[:, 3:7])

    @property
    def euler(self) -> np.ndarray:
        """(N, 3) (roll, pitch, yaw) (rad), z-y-x."""
        return mat_to_euler(self.rotation)

    @property
    def velocity(self) -> np.ndarray:
        """(N, 3) velocity of O (m/s), world frame."""
        return self.qvel[:, :3].copy()

    @property
    def body_velocity(self) -> np.ndarray:
        """(N, 3) velocity of O (m/s) in body axes."""
        return np.einsum("nji,nj->ni", self.rotation, self.qvel[:, :3])

    @property
    def angular_velocity(self) -> np.ndarray:
        """(N, 3) angular velocity (rad/s) in body axes."""
        return self.qvel[:, 3:6].copy()

    @property
    def nozzle_angles(self) -> np.ndarray:
        """(N, 2) nozzle (pitch, yaw) now (rad)."""
        return self.servo.angles.copy()


class FreeBodyPhysics(_FreeBodyBase, SingleData):
    """One vehicle free in six DOF: the MuJoCo free hull plus the shell actuator and nozzle servo.

    Parameters (SI): ``hull`` a :class:`FreeHull` (default: the prototype's defaults); ``drag``
    False zeroes MuJoCo's drag coefficients (the added-mass terms stay); ``gravity`` False switches
    off gravity and buoyancy together; ``current`` the water's uniform velocity (m/s, world);
    ``reengagement``, ``refill``, ``loaded_speed``, ``speed_drop`` the paper's readings for the
    actuator (docs/MODEL.md, section 3; None: the prototype's), as the 1-DOF simulators take them.
    The :class:`~softjet_env.sim.protocol.FreeBodySimulator` protocol with N = 1: (1, ...) arrays.
    """

    def __init__(self, prototype: Prototype, *, physics_dt: float = 1e-3, motor_time_constant: float = 0.05,
                 hull: FreeHull | None = None, drag: bool = True, gravity: bool = True,
                 current=(0.0, 0.0, 0.0), reengagement: str | None = None, refill: str | None = None,
                 loaded_speed: str | None = None, speed_drop: float | None = None):
        self._setup(prototype, 1, physics_dt, motor_time_constant, hull, drag, gravity, current,
                    dict(reengagement=reengagement, refill=refill, loaded_speed=loaded_speed, speed_drop=speed_drop))
        self.data = mujoco.MjData(self.model)
        self.reset()

    def reset(self, index=None, *, alpha0=0.0, position=(0.0, 0.0, 0.0), attitude=(0.0, 0.0, 0.0),
              velocity=(0.0, 0.0, 0.0), angular_velocity=(0.0, 0.0, 0.0)) -> None:
        """Crank at ``alpha0`` (rad; scalar or (1,); the shell held at eps_c(alpha0)), nozzle
        centred; ``position`` (m, world), ``attitude`` (roll, pitch, yaw) in rad, ``velocity``
        (m/s) and ``angular_velocity`` (rad/s) in body axes; ``index`` None or vehicle 0."""
        if self.selection(index)[1] == 0:
            return
        vel, ang, pos, quat = self._check_reset(velocity, angular_velocity, position, attitude)
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:3] = pos
        self.data.qpos[3:7] = quat
        self.data.qvel[:3] = quat_to_mat(quat) @ vel
        self.data.qvel[3:6] = ang
        self.actuator.reset(alpha=alpha0)
        self.shell.reset()
        self.servo.reset()
        water = float(self.prototype.water_volume(self.actuator.eps.item()))  # held at eps_c(alpha0)
        self._set_mass(self.hull.mass(water), self.hull.inertia(water))
        self.last = None
        mujoco.mj_forward(self.model, self.data)

    def hull_fields(self):
        hb, g = self.hull_body, self.hull_geom
        m = self.model
        return m.body_mass[hb:hb + 1], m.body_inertia[hb:hb + 1], m.geom_fluid[g:g + 1]

    def _set_wind(self, sel, value) -> None:
        self.model.opt.wind[:] = np.asarray(value, dtype=float).reshape(-1, 3)[0]

    @property
    def qpos(self) -> np.ndarray:
        """(1, 7) view of the free joint's position (as FreeBodyBatch.qpos)."""
        return self.data.qpos[None]

    @property
    def qvel(self) -> np.ndarray:
        """(1, 6) view of the free joint's velocity: world linear, body angular."""
        return self.data.qvel[None]

    @property
    def unstable(self) -> np.ndarray:
        """(1,) bool: MuJoCo flagged a bad acceleration/position/speed since the reset, or the
        state is non-finite."""
        bad = bool((self.data.warning.number[list(BAD_STATE_WARNINGS)] > 0).any())
        return np.array([bad or not (np.isfinite(self.data.qpos).all() and np.isfinite(self.data.qvel).all())])

    def _set_mass(self, mass, inertia) -> None:
        self.model.body_mass[self.hull_body] = mass
        self.model.body_inertia[self.hull_body] = inertia

    def step(self, omega_command: float, n_steps: int, nozzle_command=None) -> IntervalResult:
        """Advance ``n_steps`` physics steps at crank speed command (rad/s) and nozzle (pitch, yaw) (rad)."""
        res, angles, f, m, mass, inertia, buoy = self._step_inputs(omega_command, n_steps, nozzle_command)
        model, data = self.model, self.data
        bm, bi, b = model.body_mass, model.body_inertia, self.hull_body
        qvel, bias, passive, qfrc = data.qvel, data.qfrc_bias, data.qfrc_passive, data.qfrc_applied
        a_lin, wind = self._a_lin, self._wind
        steps, rates = self._a_steps, self._a_rates
        fluid = model.geom_fluid[self.hull_geom]
        xflat = data.xmat[b]  # (9,) view, current after mj_step1
        y, x = np.zeros((4, 6)), np.empty((4, 6))
        y[1, 0] = y[2, 1] = y[3, 2] = 1.0  # e0, e1, e2: M^-1 P^T
        # Python floats per step: one tolist per array instead of numpy calls on 3-vectors
        fl, ml, bl = f[:, 0].tolist(), m[:, 0].tolist(), buoy[:, 0].tolist()
        massl, inertial = mass[:, 0].tolist(), inertia[:, 0].tolist()
        a_one = a_lin[0].tolist()
        w_one = wind[0].tolist()
        half_dt = 0.5 * self.physics_dt
        speeds = np.empty(n_steps)
        log = self.energy_log  # None, or a list that collects each step's state and forces
        for j in range(n_steps):
            bm[b] = massl[j]
            bi[b] = inertial[j]
            rate = None
            if steps is not None:  # the shape law: this step's added mass, also in the Munk terms
                a_one = steps[j, 0].tolist()
                rate = rates[j, 0].tolist()
                fluid[_FLUID_VIRTUAL.start:_FLUID_VIRTUAL.start + 3] = steps[j, 0] / RHO_WATER
            mujoco.mj_step1(model, data)
            _added_mass_force_one(model, data, xflat.tolist(), qvel.tolist(), bias.tolist(), passive.tolist(),
                                  fl[j], ml[j], bl[j], a_one, w_one, rate, half_dt, y, x, qfrc)
            if log is not None:  # the step's state and forces for the 6-DOF energy account
                log.append([xflat.copy(), qvel.copy(), data.M[self._dense], bias.copy(), passive.copy(),
                            fl[j], ml[j], bl[j], list(a_one), rate, None])
            mujoco.mj_step2(model, data)
            speeds[j] = qvel[0]
            if log is not None:
                log[-1][-1] = qvel.copy()
        # the world-x velocity of O at every step's end (m/s): the surge speed of a hull that keeps
        # its initial heading (nozzle angle 0), for the energy account (physics/energy.py)
        res.hull_speed = speeds[:, None]
        self.last = res
        self.last_nozzle = angles
        self.update_visuals()
        return res

    @property
    def time(self) -> np.ndarray:
        """(1,) simulated time since the reset (s)."""
        return np.array([self.data.time])

    def kinetic_energy(self) -> float:
        """Kinetic energy of body plus added mass (J): 1/2 nu^T (M_RB + A) nu at O, body axes."""
        mujoco.mj_forward(self.model, self.data)  # M at the current state
        M = self.data.M[self._dense].copy()
        R = self.rotation[0]
        qv = self.data.qvel
        nu = np.concatenate([R.T @ (qv[:3] - self.current), qv[3:6]])
        # M (with armature) in (world v, body omega); T^T M T puts it in body axes
        T = np.zeros((6, 6))
        T[:3, :3] = R
        T[3:, 3:] = np.eye(3)
        m_body = T.T @ M @ T
        m_body[:3, :3] += np.diag(self.hull.added_mass[:3])
        return 0.5 * float(nu @ m_body @ nu)

    def update_visuals(self) -> None:
        """Turn the nozzle visual to the servo angles (rendering only)."""
        pitch, yaw = self.servo.angles[0]
        # nozzle body frame: -x along the jet, turned by yaw about z, then pitch about y
        self.model.body_quat[self.nozzle_body] = euler_to_quat(0.0, float(pitch), float(yaw))


class FreeBodyBatch(_FreeBodyBase, BatchBackend):
    """N vehicles free in six DOF on ``mujoco.batch``, the arithmetic of :class:`FreeBodyPhysics`
    (its keywords, plus ``nthread``). Pickling and deepcopy go through :meth:`get_state` /
    :meth:`set_state`, as :class:`~softjet_env.sim.batched.BatchSimulator`'s (``mujoco.batch``
    does not pickle)."""

    def __init__(self, prototype: Prototype, n: int, *, physics_dt: float = 1e-3, motor_time_constant=0.05,
                 hull: FreeHull | None = None, drag: bool = True, gravity: bool = True,
                 current=(0.0, 0.0, 0.0), nthread: int | None = None, reengagement: str | None = None,
                 refill: str | None = None, loaded_speed: str | None = None, speed_drop: float | None = None):
        self._setup(prototype, n, physics_dt, motor_time_constant, hull, drag, gravity, current,
                    dict(reengagement=reengagement, refill=refill, loaded_speed=loaded_speed, speed_drop=speed_drop))
        b = self.bind_batch(nthread)
        self._M = b.bind("M")
        self._bias = b.bind("qfrc_bias")
        self._passive = b.bind("qfrc_passive")
        self._xmat = b.bind("xmat")
        self._body_mass = b.expand("body_mass")
        self._body_inertia = b.expand("body_inertia")
        self._fluid = b.expand("geom_fluid")
        self._wind_field = None
        self.reset()

    def hull_fields(self):
        hb = self.hull_body
        return self._body_mass[:, hb], self._body_inertia[:, hb], self._fluid[:, self.hull_geom]

    def _set_wind(self, sel, value) -> None:
        if self._wind_field is None:  # expanded on first use: an expanded field costs every step a copy
            self._wind_field = self.batch.expand("opt.wind")
        self._wind_field[sel] = value

    @property
    def time(self) -> np.ndarray:
        """(N,) simulated times since each vehicle's reset (s)."""
        return self._time.copy()

    @property
    def unstable(self) -> np.ndarray:
        """(N,) bool: a bad acceleration/position/speed warning since the reset, or a non-finite state."""
        return self._bad | ~(np.isfinite(self.qpos).all(axis=1) & np.isfinite(self.qvel).all(axis=1))

    def reset(self, index=None, *, alpha0=0.0, position=(0.0, 0.0, 0.0), attitude=(0.0, 0.0, 0.0),
              velocity=(0.0, 0.0, 0.0), angular_velocity=(0.0, 0.0, 0.0)) -> None:
        """Reset vehicles ``index`` (default all) as :meth:`FreeBodyPhysics.reset` (same for all)."""
        vel, ang, pos, quat = self._check_reset(velocity, angular_velocity, position, attitude)
        ids = None if index is None else np.asarray(index, dtype=np.int64)
        if ids is not None and ids.size == 0:
            return
        self.batch.reset(ids, stage=mujoco.mjtStage.mjSTAGE_NONE)
        sel = slice(None) if ids is None else ids
        self.qpos[sel, :3] = pos
        self.qpos[sel, 3:7] = quat
        self.qvel[sel, :3] = quat_to_mat(quat) @ vel
        self.qvel[sel, 3:6] = ang
        if ids is None:
            self.actuator.reset(alpha=alpha0)
        else:
            self.actuator.reset(ids, alpha=alpha0)
        self.shell.reset(ids)
        self.servo.reset(ids)
        self._bad[sel] = False
        water = self.prototype.water_volume(self.actuator.eps[sel])  # held at eps_c(alpha0)
        self._body_mass[sel, self.hull_body] = self.hull.mass(water)
        self._body_inertia[sel, self.hull_body] = self.hull.inertia(water)
        self.batch.forward(ids)

    def step(self, omega_command, n_steps: int, nozzle_command=None) -> IntervalResult:
        """Advance every vehicle ``n_steps`` physics steps: crank commands (N,) rad/s, nozzle (N, 2) rad."""
        res, angles, f, m, mass, inertia, buoy = self._step_inputs(omega_command, n_steps, nozzle_command)
        b, hb = self.batch, self.hull_body
        bm, bi = self._body_mass, self._body_inertia
        qvel, qM, bias, passive, qfrc = self.qvel, self._M, self._bias, self._passive, self.qfrc
        xmat = self._xmat
        dense = self._dense
        vel_stage = mujoco.mjtStage.mjSTAGE_VEL
        a_lin, wind = self._a_lin, self._wind
        steps, rates = self._a_steps, self._a_rates
        geom, v0 = self.hull_geom, _FLUID_VIRTUAL.start
        speeds = np.empty((n_steps, self.n))
        for j in range(n_steps):
            bm[:, hb] = mass[j]
            bi[:, hb] = inertia[j]
            if steps is not None:  # the shape law: this step's added mass, also in the Munk terms
                a_lin = steps[j]
                self._fluid[:, geom, v0:v0 + 3] = a_lin / RHO_WATER
            b.forward(stage=vel_stage)  # M, qfrc_bias and qfrc_passive at the current state
            R = xmat[:, hb].reshape(-1, 3, 3)
            qfrc[:] = _added_mass_force(R, qvel, qM[:, dense], bias, passive, f[j], m[j], buoy[j], a_lin, wind,
                                        None if rates is None else rates[j], 0.5 * self.physics_dt)
            b.step()
            speeds[j] = qvel[:, 0]
        # the world-x velocity of O at every step's end (m/s), as FreeBodyPhysics records it
        res.hull_speed = speeds
        # the warning counters accumulate until a reset: one read per interval sees every step
        self._bad |= (b.warning[:, BAD_STATE_WARNINGS, 1] > 0).any(axis=1)
        self.last = res
        self.last_nozzle = angles
        return res


__all__ = ["build_free_mjcf", "compile_free_model", "FreeBodyPhysics", "FreeBodyBatch",
           "quat_to_mat", "euler_to_quat", "mat_to_euler"]
