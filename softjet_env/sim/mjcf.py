"""The MJCF (XML) of a prototype's hull in its water tank (SI units).

A rigid ellipsoid hull on a surge slide joint: the body mass M_th + rho V(t) (the simulators rewrite
it before every physics step), the added mass X_AM as the slide joint's armature (MuJoCo's fluid
model has no -m_A dv/dt term, docs/MODEL.md section 5), and the drag through the ellipsoid fluid
model with C_blunt = C_d / 2 and no slender, lift or Magnus terms. Water's viscosity is set; the
Stokes term it adds is cancelled by an equal negative joint damping, so the surge drag is exactly
eq 9's. MuJoCo's auto-reset on instability is disabled: the environments detect an unstable step
from ``data.warning`` and end the episode instead.
"""

from __future__ import annotations

import logging
import math
import threading

import mujoco

from ..errors import ParameterError
from ..physics.hull import SurgeHull
from ..prototypes.prototype import MU_WATER, RHO_WATER, Prototype
from .hull_mapping import blunt_drag, stokes_compensation

#: Size of the offscreen framebuffer (pixels): the largest frame the environments render.
OFFSCREEN_WIDTH = 1280
OFFSCREEN_HEIGHT = 960
#: The cameras of the model, by name.
CAMERAS = ("track", "side")

_log = logging.getLogger("softjet_env.mujoco")


def log_mujoco_warning(message: str) -> None:
    """Log one MuJoCo warning ``message`` on the logger ``softjet_env.mujoco`` (MuJoCo's callback)."""
    _log.warning("MuJoCo: %s", str(message).strip())


_ROUTE_LOCK = threading.Lock()
_routed = False


def route_mujoco_warnings() -> None:
    """Send MuJoCo's warnings to the logger ``softjet_env.mujoco``, once per process.

    MuJoCo's default handler appends every warning to MUJOCO_LOG.TXT in the current folder; an
    unstable episode (which the environments end, docs/MODEL.md) would write one there. A handler
    the user installed with ``mujoco.set_mju_user_warning`` is kept.

    Only the first call touches MuJoCo's callback functions, under a lock: the bindings' getter
    and setter block on their own mutex while holding the GIL, so two simulators constructed at
    once on worker threads (the Fig 21 sweep's) could deadlock each other inside them.
    """
    global _routed
    if _routed:
        return
    with _ROUTE_LOCK:
        if not _routed:
            if mujoco.get_mju_user_warning() is None:
                mujoco.set_mju_user_warning(log_mujoco_warning)
            _routed = True

#: geom_fluid layout in MuJoCo: [interaction flag, 5 fluid coefficients, 3 virtual masses,
#: 3 virtual inertias]; the blunt drag coefficient is entry 1 (shared by the backends).
FLUID_BLUNT = 1

_TEMPLATE = """<mujoco model="softjet-{name}">
  <compiler angle="radian" autolimits="true"/>
  <!-- one slide joint and no contacts: a small arena keeps a thousand copies cheap -->
  <size memory="256K"/>
  <!-- autoreset off: an unstable step must end the episode (the environment reads data.warning),
       not silently restart the simulation -->
  <option timestep="{dt}" density="{rho}" viscosity="{mu}" integrator="implicitfast" gravity="0 0 0">
    <flag autoreset="disable"/>
  </option>
  <visual>
    <global offwidth="{offwidth}" offheight="{offheight}"/>
    <quality shadowsize="2048"/>
    <headlight ambient="0.35 0.38 0.42" diffuse="0.5 0.5 0.5"/>
    <rgba haze="0.15 0.32 0.45 1"/>
  </visual>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.20 0.45 0.60" rgb2="0.02 0.10 0.18" width="256" height="256"/>
    <texture name="tiles" type="2d" builtin="checker" rgb1="0.78 0.82 0.80" rgb2="0.62 0.68 0.70" width="256" height="256" mark="edge" markrgb="0.2 0.3 0.35"/>
    <material name="tank_floor" texture="tiles" texrepeat="{tiles} 6" reflectance="0.05"/>
    <material name="glass" rgba="0.55 0.75 0.85 0.12"/>
    <material name="skin" rgba="0.95 0.62 0.35 0.35"/>
    <material name="rigid" rgba="0.25 0.25 0.28 1"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 2.5" dir="0 0 -1" directional="true" diffuse="0.7 0.7 0.7"/>
    <geom name="floor" type="plane" size="{tank_half} 0.3 0.01" pos="{tank_mid} 0 -0.25" material="tank_floor" contype="0" conaffinity="0" group="1"/>
    <geom name="back_wall" type="box" size="{tank_half} 0.004 0.25" pos="{tank_mid} 0.3 0" material="glass" contype="0" conaffinity="0" group="1"/>
    <geom name="start_line" type="box" size="0.003 0.3 0.001" pos="0 0 -0.249" rgba="0.95 0.85 0.1 1" contype="0" conaffinity="0" group="1"/>
    <body name="hull" pos="0 0 0">
      <joint name="surge" type="slide" axis="1 0 0" armature="{armature}" damping="{damping}"/>
      <geom name="hull" type="ellipsoid" size="{ax} {r} {r}" mass="{mass}" fluidshape="ellipsoid" fluidcoef="{blunt} 0 1.5 0 0" contype="0" conaffinity="0" rgba="0 0 0 0" group="3"/>
      <geom name="shell" type="ellipsoid" size="{ax_vis} {r} {r}" pos="{shell_x} 0 0" material="skin" mass="0" contype="0" conaffinity="0" group="1"/>
      <geom name="head" type="sphere" size="{head}" pos="{head_x} 0 0" material="rigid" mass="0" contype="0" conaffinity="0" group="1"/>
      <geom name="nozzle" type="cylinder" size="{nz_r} {nz_half}" pos="{nz_x} 0 0" euler="0 1.5707963 0" material="rigid" mass="0" contype="0" conaffinity="0" group="1"/>
      <site name="nozzle" pos="{nz_exit} 0 0" size="0.004" rgba="0.1 0.5 1 1" group="1"/>
      <camera name="track" mode="trackcom" pos="{cam_x} -0.55 0.12" xyaxes="1 0 0 0 0.22 1" fovy="45"/>
      <camera name="side" mode="trackcom" pos="0 -0.35 0" xyaxes="1 0 0 0 0 1" fovy="40"/>
    </body>
  </worldbody>
</mujoco>
"""


def build_mjcf(prototype: Prototype, physics_dt: float = 1e-3, *, tank_length: float = 3.0) -> str:
    """The MJCF (XML) of a prototype's hull in its water tank, as a string (SI units)."""
    if not (physics_dt > 0 and math.isfinite(physics_dt)):
        raise ParameterError("physics_dt", f"must be > 0 s, got {physics_dt!r}")
    p = prototype
    hull = SurgeHull.from_prototype(p)
    ax, r, _ = hull.semi_axes
    nz_r = math.sqrt(p.nozzle_area / math.pi)
    nz_half = 0.1 * ax
    values = dict(
        name=p.name,
        dt=repr(float(physics_dt)),
        rho=RHO_WATER,
        mu=MU_WATER,
        tiles=max(1, int(tank_length / 0.1)),
        tank_half=0.5 * tank_length + 0.2,
        tank_mid=0.5 * tank_length - 0.2,
        armature=repr(hull.added_mass),
        damping=repr(stokes_compensation(hull)),
        ax=repr(ax),
        r=repr(r),
        mass=repr(float(hull.body_mass(p.v_max))),
        blunt=repr(blunt_drag(hull.c_d)),
        ax_vis=repr(0.8 * ax),
        shell_x=repr(-0.15 * ax),
        head=repr(0.55 * r),
        head_x=repr(0.6 * ax),
        nz_r=repr(nz_r),
        nz_half=repr(nz_half),
        nz_x=repr(-ax - nz_half * 0.5),
        nz_exit=repr(-ax - nz_half * 1.5),
        cam_x=repr(0.0),
        offwidth=OFFSCREEN_WIDTH,
        offheight=OFFSCREEN_HEIGHT,
    )
    return _TEMPLATE.format(**values)


def hull_only_model(prototype: Prototype, physics_dt: float = 1e-3) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """The same hull model without the shell model, for baselines and tests."""
    model = mujoco.MjModel.from_xml_string(build_mjcf(prototype, physics_dt))
    return model, mujoco.MjData(model)


__all__ = ["CAMERAS", "OFFSCREEN_HEIGHT", "OFFSCREEN_WIDTH", "build_mjcf", "hull_only_model", "log_mujoco_warning",
           "route_mujoco_warnings"]
