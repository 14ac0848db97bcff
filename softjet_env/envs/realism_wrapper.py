"""A Gymnasium wrapper that puts a realism file's sensors, delays and current between a
controller and SoftJet-v0 or SoftJet3D-v0 (docs/REALISM.md, section 6).

    env = RealismWrapper(gymnasium.make("SoftJet-v0"), realism="default")

The wrapped observation is the sensor readings (each divided by its scale in
:data:`READING_SCALES`) followed by the task's own entries (a target speed, a waypoint: what the
controller is told, not measured); ``keep_exact=True`` puts the exact observation first (a
privileged critic, or a check). The action passes the actuation path (dead time, lag) before the
environment sees it; the 6-DOF vehicle swims in the file's current, set on the simulator before
each step. ``randomization`` (a randomization file holding only ``[sensors]``, ``[delays]`` and
``[current]`` entries, e.g. the shipped ``"realism"``) draws the sensor noise scale, the delays and
the current statistics per episode; the model coefficients are the environment's own
``domain_randomization`` (e.g. the shipped ``"coefficients"``). Noise is seeded by ``reset(seed=...)`` (its own streams: the
environment's draws are unchanged). Works on one vehicle (the Gymnasium Env, not the vector envs).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..errors import ParameterError
from ..realism.config import Realism, load_realism, realism_from_mapping
from ..realism.randomization import REALISM_DRAWS, load_randomization
from ..realism.runtime import RealismRuntime

#: Each reading is divided by its scale in the observation (units of the reading).
READING_SCALES = {
    "accel_x": 9.81, "accel_y": 9.81, "accel_z": 9.81, "gyro_x": 1.0, "gyro_y": 1.0, "gyro_z": 1.0,
    "depth": 1.0, "heading": np.pi, "crank_angle": np.pi, "load": 0.1, "dvl_u": 0.1, "dvl_v": 0.1, "dvl_w": 0.1,
}


def _realism(value) -> Realism:
    if isinstance(value, Realism):
        return value
    if isinstance(value, dict):
        return realism_from_mapping(value)
    return load_realism(value)


class RealismWrapper(gym.Wrapper):
    """SoftJet-v0 or SoftJet3D-v0 with sensors, delays and a varying current (module docstring)."""

    def __init__(self, env: gym.Env, realism: Any = "default", *, randomization: Any = None,
                 keep_exact: bool = False):
        super().__init__(env)
        base = env.unwrapped
        sim = getattr(base, "simulator", None)
        if sim is None or not hasattr(base, "task"):
            raise ParameterError("env", f"RealismWrapper wraps SoftJet-v0 or SoftJet3D-v0, got {base!r}")
        self.kind = "6dof" if hasattr(sim, "rotation") else "surge"
        self.realism = _realism(realism)
        cfg = base.config
        ranges = None
        if randomization is not None:
            ranges = load_randomization(randomization).resolve(base.prototype, cfg.motor_time_constant).only(
                REALISM_DRAWS, "RealismWrapper", "the model coefficients are the environment's domain_randomization="
                " (a file such as 'coefficients'), a vehicle's build softjet_env.realism.vehicle_variant's")
        self.action_dim = int(np.prod(env.action_space.shape))
        self.runtime = RealismRuntime(self.realism, base.prototype, 1, base.control_dt, kind=self.kind,
                                      ranges=ranges, seeds=[None], action_dim=self.action_dim)
        self.n_task = len(base.task.observation_entries)
        self.keep_exact = bool(keep_exact)
        n_exact = int(np.prod(env.observation_space.shape))
        width = (n_exact if self.keep_exact else self.n_task) + self.runtime.dim
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(width,), dtype=np.float64)
        self._scales = np.array([READING_SCALES[r] for r in self.runtime.names])
        lo, hi = cfg.crank_speed_range
        self._crank = (float(lo), float(hi))

    @property
    def reading_names(self) -> tuple[str, ...]:
        return self.runtime.names

    def _command(self, action) -> np.ndarray:
        """The crank speed (rad/s) of a normalized action, the environments' map (docs/ENV.md)."""
        a = float(np.clip(np.asarray(action, dtype=float).reshape(-1)[0], -1.0, 1.0))
        lo, hi = self._crank
        return np.array([lo + (a + 1.0) * (hi - lo) / 2.0])

    def _observe(self, obs, command) -> np.ndarray:
        sim = self.env.unwrapped.simulator
        y = self.runtime.observe(self.runtime.truth(sim, command), sim.shell.time)[0] / self._scales
        exact = np.asarray(obs, dtype=np.float64).reshape(-1)
        head = exact if self.keep_exact else exact[len(exact) - self.n_task:]
        return np.concatenate([head, y])

    def _set_current(self) -> None:
        if self.runtime.current is None:
            return
        sim = self.env.unwrapped.simulator
        depth = -sim.position.reshape(1, 3)[:, 2]
        sim.set_current(self.runtime.water(depth))

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        self.runtime.reset(seeds=None if seed is None else [int(seed)], sim=self.env.unwrapped.simulator)
        # the actuation line starts full of the resting command (crank stopped, nozzle centred),
        # what the vehicle was doing before the episode, not of the first action
        rest = np.zeros((1, self.action_dim))
        rest[0, 0] = -1.0
        self.runtime.actuate(rest)
        self._set_current()
        return self._observe(obs, self._command(-1.0)), info

    def step(self, action):
        delayed = self.runtime.actuate(np.asarray(action, dtype=float).reshape(1, -1))
        delayed = delayed.reshape(np.shape(action)) if np.ndim(action) else delayed.reshape(())
        obs, reward, terminated, truncated, info = self.env.step(delayed)
        info = dict(info, delayed_action=delayed)
        self._set_current()
        return self._observe(obs, self._command(delayed)), reward, terminated, truncated, info


__all__ = ["READING_SCALES", "RealismWrapper"]
