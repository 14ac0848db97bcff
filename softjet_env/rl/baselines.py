"""Open-loop crank schedules to compare learned controllers with (``softjet evaluate``).

* **constant**: one crank speed per vehicle, held for the whole episode; a grid of them over the
  environment's crank-speed range is the paper's constant-speed profiling, and its best point the
  open-loop optimum;
* **two-speed**: one speed while the cable is taut (the shell is being collapsed), another while it
  is slack (refill and the free half-turn); each vehicle switches on its own ``cable_taut`` info flag.

A controller here is a callable ``controller(obs, info) -> normalized actions (n,)`` in [-1, 1],
``obs`` the (n, n_obs) observations and ``info`` the vector environment's per-vehicle info arrays
of the same step (:mod:`softjet_env.rl.rollouts`).
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError


def to_action(omega, crank_speed_range) -> np.ndarray:
    """Crank speeds (rad/s) -> normalized actions, the inverse of the environment's linear map."""
    lo, hi = crank_speed_range
    return 2.0 * (np.asarray(omega, dtype=np.float64) - lo) / (hi - lo) - 1.0


def constant_speeds(grid: int, crank_speed_range) -> np.ndarray:
    """``grid`` evenly spaced crank speeds (rad/s) over the range, both ends included."""
    if int(grid) < 2:
        raise ParameterError("grid", f"a baseline grid needs at least 2 points, got {grid!r}")
    lo, hi = crank_speed_range
    return np.linspace(lo, hi, int(grid))


def two_speed_grid(grid: int, crank_speed_range) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(axis speeds (g,), taut speeds (g*g,), slack speeds (g*g,)): every pair of a g-point axis."""
    axis = constant_speeds(grid, crank_speed_range)
    taut, slack = (a.ravel() for a in np.meshgrid(axis, axis, indexing="ij"))
    return axis, taut, slack


class ConstantSchedule:
    """Vehicle i holds ``speeds[i]`` rad/s."""

    def __init__(self, speeds, crank_speed_range):
        self.speeds = np.asarray(speeds, dtype=np.float64).reshape(-1)
        self._action = to_action(self.speeds, crank_speed_range)

    @property
    def n(self) -> int:
        return self.speeds.size

    def __call__(self, obs, info) -> np.ndarray:
        return self._action


class TwoSpeedSchedule:
    """Vehicle i turns at ``taut[i]`` rad/s while its cable is taut and ``slack[i]`` otherwise."""

    def __init__(self, taut, slack, crank_speed_range):
        self.taut = np.asarray(taut, dtype=np.float64).reshape(-1)
        self.slack = np.asarray(slack, dtype=np.float64).reshape(-1)
        if self.taut.shape != self.slack.shape:
            raise ParameterError("two_speed", "need as many slack speeds as taut speeds")
        self._a_taut = to_action(self.taut, crank_speed_range)
        self._a_slack = to_action(self.slack, crank_speed_range)

    @property
    def n(self) -> int:
        return self.taut.size

    def __call__(self, obs, info) -> np.ndarray:
        return np.where(np.asarray(info["cable_taut"], bool), self._a_taut, self._a_slack)


class PolicyController:
    """A loaded policy (``predict(obs, deterministic=True)``) or a controller (``controller(obs,
    info)``, e.g. :class:`~softjet_env.rl.heading_controller.HeadingController`) as a controller
    of ``n`` vehicles: actions (n,) for one action per vehicle, else (n, n_actions)."""

    def __init__(self, policy, n: int):
        self.policy = policy
        self.n = int(n)

    def __call__(self, obs, info) -> np.ndarray:
        if hasattr(self.policy, "predict"):
            action, _ = self.policy.predict(obs, deterministic=True)
        else:
            action = self.policy(obs, info)
        a = np.asarray(action, dtype=np.float64).reshape(self.n, -1)
        return a[:, 0] if a.shape[1] == 1 else a


class Stacked:
    """Several controllers side by side in one batch: vehicles [0, n0) to the first, and so on
    (each returns (n_i,) actions, or (n_i, n_actions) on an environment with several)."""

    def __init__(self, parts):
        self.parts = [p for p in parts if p.n > 0]
        self.bounds = np.cumsum([0] + [p.n for p in self.parts])

    @property
    def n(self) -> int:
        return int(self.bounds[-1])

    def slices(self) -> list[slice]:
        return [slice(int(a), int(b)) for a, b in zip(self.bounds[:-1], self.bounds[1:], strict=True)]

    def __call__(self, obs, info) -> np.ndarray:
        out = []
        for part, sl in zip(self.parts, self.slices(), strict=True):
            sub = {k: v[sl] for k, v in info.items() if np.ndim(v) >= 1 and len(v) == self.n}
            out.append(np.asarray(part(obs[sl], sub), dtype=np.float64).reshape(sl.stop - sl.start, -1))
        a = np.concatenate(out, axis=0)
        return a[:, 0] if a.shape[1] == 1 else a


__all__ = ["ConstantSchedule", "PolicyController", "Stacked", "TwoSpeedSchedule", "constant_speeds",
           "to_action", "two_speed_grid"]
