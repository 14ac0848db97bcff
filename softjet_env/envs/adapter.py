"""The single-vehicle Gymnasium adapter over the environment core, for every environment
(SoftJet-v0, SoftJet3D-v0: each a subclass naming its options' class and documenting itself):
construction from keywords, reset and step (the core's float fast path where the vehicle has
one), Gymnasium's MuJoCo conventions (``model``, ``data``, ``dt``), the episode's drawn
coefficients, headless rendering and pickling without the GL context."""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym

from ..errors import ParameterError
from .config import EnvConfig
from .core import EnvCore, check_reset_options, copy_timing
from .rendering import check_camera, make_renderer


class CoreEnvAdapter(gym.Env):
    """The Gymnasium Env of one vehicle over :class:`~softjet_env.envs.core.EnvCore`; subclasses
    set :attr:`config_class` (the environment's options) and their docs."""

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 20}
    #: The environment's options (EnvConfig for SoftJet-v0, SoftJet3DConfig for SoftJet3D-v0).
    config_class: ClassVar[type[EnvConfig]] = EnvConfig

    def __init__(self, prototype=None, *, config: EnvConfig | None = None, **kwargs: Any):
        super().__init__()
        if prototype is not None:  # the one positional option, as before
            kwargs["prototype"] = prototype
        if config is None:
            config = self.config_class.from_kwargs(**kwargs)
        elif kwargs:
            config = config.replace(**kwargs)
        self.config = config
        self.core = EnvCore(config, num_envs=1)
        self.metadata = {**type(self).metadata, "task": config.task}
        self.prototype = config.loaded_prototype
        self.task = self.core.task
        copy_timing(config, self)
        self.randomization = config.randomization
        self.action_space = self.core.single_action_space
        self.observation_space = self.core.single_observation_space
        self.render_mode = config.render_mode
        self.width, self.height, self.camera_name = config.width, config.height, config.camera_name
        check_camera(self.model, self.camera_name)
        self.check_renderable()
        self.mujoco_renderer = None

    # -- core API -------------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        check_reset_options(options)  # no reset options: an unknown key is refused, not ignored
        super().reset(seed=seed)
        if seed is not None:  # (the realism streams too: vehicle 0's seed is this one)
            self.core.seed_vehicle(0, seed)
        self.core.rngs[0] = self.np_random  # one generator: the env's, as Gymnasium documents it
        self.core.reset()
        if self.render_mode == "human":
            self.render()
        return self.core.observations()[0], self.core.info_one(with_terms=False)

    def step(self, action):
        core = self.core
        if core.scalar_path:
            obs, reward, terminated, truncated = core.step_one(action)
        else:
            obs, reward, terminated, truncated = core.step(action)
            obs, reward, terminated, truncated = obs[0], float(reward[0]), bool(terminated[0]), bool(truncated[0])
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, truncated, core.info_one()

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
