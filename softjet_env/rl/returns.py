"""Episode returns of any controller on SoftJet-v0 or SoftJet3D-v0, one episode per vehicle, as data.

The returns behind docs/TRAINING.md's controllers table: a policy (``predict``) or a baseline
controller (``controller(obs, info) -> actions``, e.g.
:class:`~softjet_env.rl.heading_controller.HeadingController`) on the same vehicles, nominal or
domain-randomized (vehicle i seeded ``seeds[i]``), through
:func:`softjet_env.rl.rollouts.rollout_episodes`. Episodes that end early (a 3-D waypoint course
completed) keep their return; the vehicle's later steps do not count.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .rollouts import rollout_episodes


def episode_returns(controller, n: int, *, env_id: str = "SoftJet-v0", env_kwargs: dict[str, Any] | None = None,
                    seeds=None, seed: int = 0) -> dict[str, np.ndarray]:
    """``return`` (n,) (sum of rewards until each vehicle's episode ends) and ``steps`` (n,).

    ``controller``: anything with ``predict(obs, deterministic=True)`` or a callable ``(obs, info) ->
    actions``; called on all n observations each step (:func:`softjet_env.rl.rollouts.rollout_episodes`).
    """
    res = rollout_episodes(controller, n, env_id=env_id, env_kwargs=env_kwargs, seeds=seeds, seed=seed)
    return {"return": res["return"], "steps": res["steps"]}


def summary(returns: np.ndarray) -> dict[str, float]:
    """Mean, standard deviation, minimum and maximum of per-vehicle returns."""
    r = np.asarray(returns, dtype=np.float64)
    return {"mean": float(r.mean()), "std": float(r.std()), "min": float(r.min()), "max": float(r.max()),
            "n": int(r.size)}


__all__ = ["episode_returns", "summary"]
