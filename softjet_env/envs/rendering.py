"""Rendering checks and the headless OpenGL choice, made when an environment is built.

``render_mode="human"`` opens a glfw window; without a display glfw aborts the interpreter
(SIGABRT, which kills a notebook kernel), so it is refused at construction. ``"rgb_array"`` renders
offscreen: Gymnasium's renderer takes the backend from MUJOCO_GL, read when the renderer is
created, and otherwise tries glfw first; without a display we choose EGL ourselves.
"""

from __future__ import annotations

import os
import sys

import mujoco

from ..errors import ParameterError


def has_display() -> bool:
    """True where a window can open: always off Linux, else when DISPLAY or WAYLAND_DISPLAY is set."""
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def check_render_mode(render_mode: str | None) -> None:
    """Refuse ``"human"`` where no window can open, with an explanation."""
    if render_mode == "human" and not has_display():
        raise ParameterError(
            "render_mode",
            "'human' opens a window, but there is no display (neither DISPLAY nor WAYLAND_DISPLAY is"
            " set); use render_mode='rgb_array' for offscreen frames (headless EGL) or run with a display",
        )


def choose_headless_backend() -> str | None:
    """Set MUJOCO_GL=egl (and PYOPENGL_PLATFORM=egl) if neither is set and there is no display.

    Returns the backend now in MUJOCO_GL (None: left to Gymnasium's own search).
    """
    if not os.environ.get("MUJOCO_GL") and not has_display():
        os.environ["MUJOCO_GL"] = "egl"
        os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    return os.environ.get("MUJOCO_GL")


def check_camera(model, camera_name: str) -> None:
    """The camera must exist in the compiled model (else MuJoCo silently renders another view)."""
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, i) for i in range(model.ncam)]
    if camera_name not in names:
        raise ParameterError("camera_name", f"unknown camera {camera_name!r}; the model's cameras: {', '.join(names)}")


def make_renderer(model, data, width: int, height: int, camera_name: str, render_mode: str = "rgb_array"):
    """Gymnasium's MujocoRenderer, on a headless backend when there is no display."""
    from gymnasium.envs.mujoco.mujoco_rendering import MujocoRenderer  # lazy: it imports imageio (viz extra)

    backend = choose_headless_backend()
    try:
        renderer = MujocoRenderer(model, data, width=width, height=height, camera_name=camera_name)
        if render_mode == "rgb_array":
            renderer._get_viewer("rgb_array")  # create the GL context now, to report a failure here
    except Exception as exc:
        raise RuntimeError(
            f"could not create an OpenGL context for offscreen rendering (MUJOCO_GL={backend!r}): {exc};"
            " install EGL (libegl1) or OSMesa and set MUJOCO_GL=egl or MUJOCO_GL=osmesa"
        ) from exc
    return renderer


class VehicleFrames:
    """One offscreen renderer over a copy of a batch's model, posed for each vehicle in turn: the
    vector environments' ``render()`` (one frame per vehicle), SoftJet-v0's and SoftJet3D-v0's.

    ``pose(i, model, data)`` writes vehicle i's state and visuals into ``model``/``data`` (and
    runs ``mj_forward``); it returns the markers to draw in that frame (Gymnasium ``add_marker``
    keywords), or None.
    """

    def __init__(self, model, width: int, height: int, camera_name: str):
        self.model = model
        self.data = mujoco.MjData(model)
        self.renderer = make_renderer(model, self.data, width, height, camera_name, "rgb_array")

    def render(self, count: int, pose) -> tuple:
        """``count`` frames, (height, width, 3) uint8 each."""
        frames = []
        for i in range(count):
            markers = pose(i, self.model, self.data)
            if markers:
                viewer = self.renderer._get_viewer("rgb_array")
                for marker in markers:
                    viewer.add_marker(**marker)  # drawn in the next frame only
            frames.append(self.renderer.render("rgb_array").copy())
        return tuple(frames)

    def close(self) -> None:
        self.renderer.close()


__all__ = ["VehicleFrames", "check_camera", "check_render_mode", "choose_headless_backend", "has_display",
           "make_renderer"]
