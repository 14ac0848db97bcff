"""stable-baselines3 VecEnv adapter over the environment core (needs the ``train`` extra).

:class:`SoftJetVecEnv` follows SB3's conventions: ``step_wait`` auto-resets a vehicle in the step
its episode ends and puts its last observation in ``infos[i]["terminal_observation"]`` (with
``"TimeLimit.truncated"``, and ``"unstable"`` when the episode ended on an unstable state);
``seed()`` seeds vehicle i with seed + i at the next reset; ``get_attr``/``set_attr``/``env_method``
reach the core (the same value for every index). Options are SoftJet-v0's plus ``nthread``;
unknown keywords raise. Wrap it in ``VecMonitor`` for episode statistics and in ``VecNormalize``
as usual. The environments know nothing of SB3: this adapter lives in rl/.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from ..envs.core import EnvCore
from ..envs.softjet3d import SoftJet3DVectorConfig
from ..envs.vector_env import batched_core
from ..errors import ParameterError


class SoftJetVecEnv(VecEnv):
    """N SoftJet-v0 vehicles of one prototype as one SB3 VecEnv (options as SoftJetEnv's)."""

    def __init__(self, num_envs: int, **kwargs: Any):
        if "autoreset_mode" in kwargs:
            raise ParameterError("autoreset_mode", "SB3's VecEnv always resets in the step an episode ends")
        self.core = self._make_core(num_envs, **kwargs)
        self.render_mode = None
        super().__init__(self.core.num_envs, self.core.single_observation_space,
                         self.core.single_action_space)
        self._actions: np.ndarray | None = None

    @staticmethod
    def _make_core(num_envs: int, **kwargs: Any):
        return batched_core(num_envs, **kwargs)

    def reset(self) -> np.ndarray:
        core = self.core
        for i, s in enumerate(self._seeds):
            if s is not None:  # seed() gave vehicle i the seed s = seed + i
                core.seed_vehicle(i, s)
        core.reset()
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return core.observations()

    def seed(self, seed: int | None = None) -> Sequence[None | int]:
        # SB3 gives env i the seed seed + i; so does EnvCore.seed.
        if seed is None:
            seed = int(np.random.default_rng().integers(0, 2**31 - 1))
        self._seeds = [seed + i for i in range(self.num_envs)]
        return self._seeds

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        core = self.core
        obs, reward, term, trunc = core.step(self._actions)
        done = term | trunc
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        ids = np.nonzero(done)[0]
        if ids.size:
            for i in ids:
                infos[i]["terminal_observation"] = obs[i].copy()
                infos[i]["TimeLimit.truncated"] = bool(trunc[i] and not term[i])
                if core.unstable[i]:
                    infos[i]["unstable"] = True
            core.reset(ids)
            obs = core.observations()
        return obs, reward.astype(np.float32), done, infos

    def close(self) -> None:
        pass

    # -- SB3's attribute plumbing -------------------------------------------------------------------
    def _indices_list(self, indices) -> list[int]:
        return list(self._get_indices(indices))

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        if attr_name == "render_mode":
            return [None] * len(self._indices_list(indices))
        value = getattr(self.core, attr_name)
        return [value for _ in self._indices_list(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self.core, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        result = getattr(self.core, method_name)(*method_args, **method_kwargs)
        return [result for _ in self._indices_list(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._indices_list(indices)]


class SoftJet3DVecEnv(SoftJetVecEnv):
    """N SoftJet3D-v0 vehicles on FreeBodyBatch as one SB3 VecEnv (options as SoftJet3DEnv's plus
    ``nthread``), with :class:`SoftJetVecEnv`'s conventions: the same core on the free vehicle."""

    @staticmethod
    def _make_core(num_envs: int, **kwargs: Any):
        config = SoftJet3DVectorConfig.from_kwargs(num_envs=num_envs, **kwargs)
        return EnvCore(config, num_envs=config.num_envs, nthread=config.nthread, batched=True)
