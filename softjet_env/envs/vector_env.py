"""SoftJet-v0 for many vehicles at once: the Gymnasium VectorEnv adapter over the batched simulator.

``gymnasium.make_vec("SoftJet-v0", num_envs=N, vectorization_mode="vector_entry_point")`` builds a
:class:`SoftJetVectorEnv`: the :class:`~softjet_env.envs.core.EnvCore` of N vehicles on one N-vehicle simulator: by default
(:func:`~softjet_env.sim.backends.vector_backend`) :class:`~softjet_env.sim.many.DataSimulator`
(N MjData of one model, the ``"mujoco"`` backend) for N > 1, else
:class:`~softjet_env.sim.batched.BatchSimulator` (``"batch"``, ``mujoco.batch``); the numbers are
the same bit for bit. Vehicle i of a batch seeded with ``seed`` follows
a single SoftJet-v0 reset with ``seed + i``, as Gymnasium's SyncVectorEnv seeds its copies.
:mod:`softjet_env.rl.sb3_vec_env` has the stable-baselines3 VecEnv.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from ..errors import ParameterError
from ..sim.single import shell_visuals
from .config import VectorEnvConfig
from .core import EnvCore, check_reset_options
from .rendering import VehicleFrames, check_camera


def batched_core(num_envs: int, **kwargs: Any) -> EnvCore:
    """The core of ``num_envs`` vehicles (the vector env's default backend unless ``backend`` is
    given), options as SoftJet-v0's (plus ``nthread``)."""
    config = VectorEnvConfig.from_kwargs(num_envs=num_envs, **kwargs)
    return EnvCore(config, num_envs=config.num_envs, nthread=config.nthread, batched=True)


class SoftJetVectorEnv(gym.vector.VectorEnv):
    """Gymnasium VectorEnv of N SoftJet-v0 vehicles (N MjData, or ``mujoco.batch`` with
    ``backend="batch"``).

    Options are those of :class:`~softjet_env.envs.gym_env.SoftJetEnv` plus ``num_envs``,
    ``nthread`` (the simulator's physics threads, default all cores), ``autoreset_mode`` (a
    :class:`gymnasium.vector.AutoresetMode` or its value, default NEXT_STEP) and
    ``max_episode_steps``. Infos hold per-vehicle arrays (SI units) with Gymnasium's ``_key`` masks.

    Auto-reset, as Gymnasium documents it:
    - NEXT_STEP: the step after an episode ends resets those vehicles and returns their first
      observation with zero reward (the action given for them is ignored);
    - SAME_STEP: the step that ends an episode resets the vehicle at once and returns the new
      episode's first observation; the last one is in ``info["final_obs"]`` (an object array) and
      its info in ``info["final_info"]``, with masks ``_final_obs`` and ``_final_info``;
    - DISABLED: no reset until ``reset(options={"reset_mask": mask})`` resets the masked vehicles.

    ``render_mode="rgb_array"``: ``render()`` returns one frame per vehicle (a tuple), as Gymnasium's
    vector RecordVideo expects.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": ["rgb_array"], "render_fps": 20}
    #: The options' class (SoftJet3D-v0's vector env substitutes its own; the core is the same).
    config_class = VectorEnvConfig

    @staticmethod
    def _make_core(config):
        return EnvCore(config, num_envs=config.num_envs, nthread=config.nthread, batched=True)

    def __init__(self, num_envs: int | None = None, *, config: VectorEnvConfig | None = None, **kwargs: Any):
        if num_envs is not None:
            kwargs["num_envs"] = num_envs
        if config is None:
            config = self.config_class.from_kwargs(**kwargs)
        elif kwargs:
            config = config.replace(**kwargs)
        self.config = config
        self.core = self._make_core(config)
        self.num_envs = self.core.num_envs
        self.autoreset_mode = config.autoreset_mode
        self.metadata = {**type(self).metadata, "autoreset_mode": self.autoreset_mode, "task": config.task}
        self.single_observation_space = self.core.single_observation_space
        self.single_action_space = self.core.single_action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = config.render_mode
        check_camera(self.core.simulator.model, config.camera_name)
        if self.render_mode is not None and not hasattr(self.core.simulator, "vehicle_data"):
            # the frames come from each vehicle's own model and data (vehicle_data)
            raise ParameterError("backend", f"render_mode={self.render_mode!r} of the vector env needs a backend "
                                 f"with per-vehicle data ('batch', or 'mujoco' for N > 1), got {config.backend!r}")
        self._renderer = None
        self._render_model = self._render_data = None
        self._autoreset = np.zeros(self.num_envs, dtype=bool)

    @property
    def simulator(self):
        return self.core.simulator

    # -- Gymnasium API --------------------------------------------------------------------------------
    def reset(self, *, seed: int | list[int | None] | None = None, options: dict | None = None):
        opts = check_reset_options(options, ("reset_mask",))  # refused before anything changes
        super().reset(seed=seed if isinstance(seed, int) or seed is None else None)
        core = self.core
        n = self.num_envs
        if isinstance(seed, (list, tuple, np.ndarray)):
            if len(seed) != n:
                raise ValueError(f"seed: a list of seeds needs one per vehicle ({n}), got {len(seed)}")
            seeds = list(seed)
        elif seed is not None:
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = [None] * n
        mask = opts.get("reset_mask")
        if mask is not None:
            mask = np.asarray(mask)
            if mask.shape != (n,) or mask.dtype != np.bool_:
                raise ValueError(f"options['reset_mask'] must be a bool array of shape ({n},), got {mask!r}")
            ids = np.nonzero(mask)[0]
        else:
            ids = np.arange(n)
        for i in ids:
            if seeds[i] is not None:
                core.seed_vehicle(int(i), seeds[i])
        core.reset(None if mask is None else ids)
        self._autoreset[ids] = False
        info = core.infos()
        return core.observations(), self._masked(info, ids)

    def step(self, actions):
        core = self.core
        n = self.num_envs
        mode = self.autoreset_mode
        if mode == AutoresetMode.NEXT_STEP:
            pending = np.nonzero(self._autoreset)[0]
            if pending.size == n:  # every vehicle restarts: no physics step at all
                core.reset()
                zeros = np.zeros(n, dtype=bool)
                self._autoreset[:] = False
                return (core.observations(), np.zeros(n), zeros, zeros.copy(),
                        self._masked(core.infos(), np.arange(n)))
            obs, reward, term, trunc = core.step(actions)
            info = self._masked(core.step_infos(), np.arange(n))
            if pending.size:
                core.reset(pending)
                obs = core.observations()
                reward[pending] = 0.0
                term[pending] = False
                trunc[pending] = False
                fresh = core.infos()
                for k, v in info.items():
                    if k.startswith("_"):
                        continue
                    if k in fresh:
                        v[pending] = fresh[k][pending]
                    else:  # a reward term: a reset vehicle has none this step
                        info[f"_{k}"][pending] = False
                        v[pending] = 0.0
            self._autoreset = term | trunc
            return obs, reward, term, trunc, info
        if mode == AutoresetMode.DISABLED:
            if self._autoreset.any():
                i = int(np.nonzero(self._autoreset)[0][0])
                raise RuntimeError(
                    f"vehicle {i}'s episode has ended and autoreset_mode is DISABLED: call"
                    " reset(options={'reset_mask': mask}) for the finished vehicles before stepping"
                )
            obs, reward, term, trunc = core.step(actions)
            self._autoreset = term | trunc
            return obs, reward, term, trunc, self._masked(core.step_infos(), np.arange(n))
        # SAME_STEP
        obs, reward, term, trunc = core.step(actions)
        info = self._masked(core.step_infos(), np.arange(n))
        done = np.nonzero(term | trunc)[0]
        if done.size:
            final_obs = np.full(n, None, dtype=object)
            for i in done:
                final_obs[i] = obs[i].copy()
            final_info = {}
            keep = np.zeros(n, dtype=bool)
            keep[done] = True
            for k, v in info.items():
                w = v.copy()
                if k.startswith("_"):
                    w &= keep
                else:
                    w[~keep] = 0
                final_info[k] = w
            core.reset(done)
            obs = core.observations()
            fresh = core.infos()
            for k, v in info.items():
                if k.startswith("_"):
                    continue
                if k in fresh:
                    v[done] = fresh[k][done]
                else:  # a reward term: the reset info of a new episode has none
                    info[f"_{k}"][done] = False
                    v[done] = 0.0
            mask = np.zeros(n, dtype=bool)
            mask[done] = True
            info["final_obs"], info["_final_obs"] = final_obs, mask
            info["final_info"], info["_final_info"] = final_info, mask.copy()
        return obs, reward, term, trunc, info

    def _masked(self, info: dict[str, np.ndarray], ids) -> dict[str, np.ndarray]:
        """Gymnasium's vector info layout: each key with a ``_key`` mask of the vehicles it describes."""
        mask = np.zeros(self.num_envs, dtype=bool)
        mask[ids] = True
        out: dict[str, np.ndarray] = {}
        for k, v in info.items():
            v = np.asarray(v).copy()
            if not mask.all():  # as SyncVectorEnv: zeros where a vehicle has no entry
                v[~mask] = 0
            out[k] = v
            out[f"_{k}"] = mask.copy()
        return out

    # -- rendering --------------------------------------------------------------------------------------
    def render(self):
        """One RGB frame per vehicle, (height, width, 3) uint8 each, or None without render_mode."""
        if self.render_mode is None:
            gym.logger.warn("render() called without render_mode; pass render_mode='rgb_array'")
            return None
        if self._renderer is None:
            c = self.config
            self._renderer = VehicleFrames(self.core.simulator.vehicle_data(0)[0], c.width, c.height, c.camera_name)
        return self._renderer.render(self.num_envs, self._pose)

    def _pose(self, i, model, data):
        """Vehicle i's state and shell visuals into the render copy (VehicleFrames); no markers."""
        sim = self.core.simulator
        if self._render_model is not model:
            self._render_model = model
            self._shell_geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "shell")
            self._shell_size0 = model.geom_size[self._shell_geom].copy()
        sim.vehicle_data(i, model, data)  # (forward-computed)
        shell_visuals(model, self._shell_geom, self._shell_size0, sim.prototype, sim.shell.eps[i])
        return None

    def close_extras(self, **kwargs):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_renderer"] = None
        state["_render_model"] = state["_render_data"] = None
        return state


__all__ = ["SoftJetVectorEnv", "batched_core"]
