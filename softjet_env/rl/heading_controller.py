"""A proportional heading and depth controller for SoftJet3D-v0: the yardstick for learned policies.

It reads only the observation (names from the environment's ``observation_entries``) and returns
the normalized actions (crank, nozzle pitch, nozzle yaw):

* crank: ``crank_action`` (default 1, full crank speed);
* nozzle yaw: a positive nozzle yaw turns the vehicle to its right (docs/MODEL_6DOF.md), so
  a_yaw = -clip(k_psi e_psi - k_r r), e_psi the heading error (rad, positive: the goal is to the
  left) and r the yaw rate (rad/s, body z), its damping term;
* nozzle pitch: a positive nozzle pitch raises the nose by a few degrees only (the buoyancy
  offset restores pitch), while the jet's vertical component pushes the whole vehicle down: in
  depth the nozzle acts as thrust vectoring (measured in docs/MODEL_6DOF.md, "SoftJet3D-v0"), so
  a_pitch = -clip(k_theta e_theta), e_theta the elevation error (rad, positive: the goal is above).

The errors: ``waypoint``: the bearing atan2(g_y, g_x) and elevation atan2(g_z, |g_xy|) of the goal
vector g in body axes; ``heading``: e_psi the heading-error entry and e_theta = atan2(-e_z, L),
e_z = z* - depth the depth error (m; positive: the commanded depth is deeper) and L =
``lookahead`` (m). ``cruise`` has no goal: the nozzle stays centred.
"""

from __future__ import annotations

import math

import numpy as np

from ..envs.tasks3d import DEPTH_SCALE


class HeadingController:
    """``controller(obs) -> actions``: (n_obs,) -> (3,) or (n, n_obs) -> (n, 3), in [-1, 1].

    ``observation_entries``: the environment's (``env.unwrapped.core.observation_entries``), or
    their names (``EpisodeSpec.observation_names``). Gains in action units per rad (``k_psi``,
    ``k_theta``) and per rad/s (``k_r``); ``crank_action`` the normalized crank command, one for
    every vehicle or one per vehicle (n,).
    """

    def __init__(self, observation_entries, *, k_psi: float = 2.0, k_r: float = 2.0, k_theta: float = 2.0,
                 lookahead: float = 0.3, crank_action=1.0):
        names = [e if isinstance(e, str) else e.name for e in observation_entries]
        self.index = {n: i for i, n in enumerate(names)}
        self.mode = ("waypoint" if "goal_x" in self.index else
                     "heading" if "heading_error" in self.index else "cruise")
        self.k_psi, self.k_r, self.k_theta = float(k_psi), float(k_r), float(k_theta)
        self.lookahead = float(lookahead)
        self.crank_action = np.asarray(crank_action, dtype=np.float64)

    @classmethod
    def for_env(cls, env, **gains) -> HeadingController:
        """The controller of a SoftJet3D-v0 env (wrapped or not) or vector env."""
        return cls(env.unwrapped.core.observation_entries if hasattr(env, "unwrapped") else
                   env.core.observation_entries, **gains)

    def errors(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(heading error, elevation error) (rad), (n,) each, from observations (n, n_obs)."""
        col = self.index
        if self.mode == "waypoint":
            gx, gy, gz = obs[:, col["goal_x"]], obs[:, col["goal_y"]], obs[:, col["goal_z"]]
            return np.arctan2(gy, gx), np.arctan2(gz, np.hypot(gx, gy))
        if self.mode == "heading":
            e_psi = obs[:, col["heading_error"]] * math.pi
            e_z = obs[:, col["depth_error"]] * DEPTH_SCALE
            return e_psi, np.arctan2(-e_z, self.lookahead)
        z = np.zeros(obs.shape[0])
        return z, z

    def __call__(self, obs, info=None) -> np.ndarray:
        o = np.asarray(obs, dtype=np.float64)
        single = o.ndim == 1
        o = o.reshape(1, -1) if single else o
        e_psi, e_theta = self.errors(o)
        r = o[:, self.index["r"]]
        a = np.empty((o.shape[0], 3))
        a[:, 0] = self.crank_action
        if self.mode == "cruise":
            a[:, 1:] = 0.0
        else:
            a[:, 1] = -np.clip(self.k_theta * e_theta, -1.0, 1.0)
            a[:, 2] = -np.clip(self.k_psi * e_psi - self.k_r * r, -1.0, 1.0)
        return (a[0] if single else a).astype(np.float32)


__all__ = ["HeadingController"]
