"""What every single-vehicle Gymnasium adapter over an environment core shares (SoftJet-v0,
SoftJet3D-v0): Gymnasium's MuJoCo conventions (``model``, ``data``, ``dt``), the episode's drawn
coefficients, headless rendering and pickling without the GL context."""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from ..errors import ParameterError
from .rendering import make_renderer


class CoreEnvAdapter(gym.Env):
    """Base of the Gymnasium Env adapters; subclasses set ``self.core`` (N = 1), ``control_dt``,
    ``render_mode``, ``width``, ``height``, ``camera_name`` and ``mujoco_renderer = None``."""

    def check_renderable(self) -> None:
        """A ``render_mode`` needs a backend with one ``MjData`` (``data``); any other is refused at
        construction rather than at the first ``render()``."""
        if self.render_mode is not None and not hasattr(self.core.simulator, "data"):
            raise ParameterError("backend", f"render_mode={self.render_mode!r} needs a backend with one MjData "
                                 f"('mujoco'), got {self.core.config.backend!r}")

    @property
    def simulator(self):
        return self.core.simulator

    @property
    def model(self):
        return self.core.simulator.model

    @property
    def data(self):
        return self.core.simulator.data

    @property
    def dt(self) -> float:
        return self.control_dt

    @property
    def coefficients(self) -> dict[str, float]:
        """The coefficients drawn for this episode by domain randomization (SI units)."""
        return {k: v.item(0) for k, v in self.core.coefficients.items()}

    def markers(self) -> list[dict[str, Any]]:
        """Rendering markers drawn over the next frame (Gymnasium's ``add_marker`` parameters)."""
        return []

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        if self.mujoco_renderer is None:
            self.mujoco_renderer = make_renderer(self.model, self.data, self.width, self.height,
                                                 self.camera_name, self.render_mode)
        self.simulator.update_visuals()
        markers = self.markers()
        if markers:
            viewer = self.mujoco_renderer._get_viewer(self.render_mode)
            for marker in markers:
                viewer.add_marker(**marker)  # drawn in the next frame only
        return self.mujoco_renderer.render(self.render_mode)

    def close(self):
        if self.mujoco_renderer is not None:
            self.mujoco_renderer.close()
            self.mujoco_renderer = None

    # -- pickling (SubprocVecEnv, copies): the simulator snapshots itself; the GL context is not copied
    def __getstate__(self):
        state = self.__dict__.copy()
        state["mujoco_renderer"] = None
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)


__all__ = ["CoreEnvAdapter"]
