"""Rolling a controller or a policy out on the batched environment, one episode per vehicle.

The rollout uses the public environment API only: ``gymnasium.make("SoftJet-v0", ...)`` for the
episode's constants (crank-speed range, control step, episode length) and
``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")`` for the vehicles. Vehicle i
is seeded with ``seed + i`` (as a single SoftJet-v0 reset with that seed), or ``seeds[i]``.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

ENV_ID = "SoftJet-v0"
_RECORDED = ("x", "step_speed", "command", "crank_speed", "taut", "pulses")
#: Running energies (J since the reset) recorded when the environment's info has them
#: (docs/ENERGY.md): the jet's, and the motor's electrical energy under loaded_speed="motor".
_ENERGIES = ("jet_energy", "electrical_energy")


@dataclasses.dataclass(frozen=True)
class EpisodeSpec:
    """The constants of one episode of SoftJet-v0 under some options (SI units)."""

    task: str
    has_target: bool
    crank_speed_range: tuple[float, float]
    control_dt: float
    episode_seconds: float
    max_episode_steps: int
    motor_time_constant: float


def episode_spec(env_kwargs: dict[str, Any] | None = None) -> EpisodeSpec:
    """Read the episode's constants from a SoftJet-v0 built with ``env_kwargs`` (validated there)."""
    import gymnasium as gym

    import softjet_env  # noqa: F401  (registers SoftJet-v0)

    env = gym.make(ENV_ID, **(env_kwargs or {}))
    try:
        base = env.unwrapped
        task = base.task
        lo, hi = base.crank_speed_range
        return EpisodeSpec(task=str(task.name), has_target=bool(getattr(task, "has_target", False)),
                           crank_speed_range=(float(lo), float(hi)), control_dt=float(base.control_dt),
                           episode_seconds=float(base.episode_seconds),
                           max_episode_steps=int(base.max_episode_steps),
                           motor_time_constant=float(base.motor_time_constant))
    finally:
        env.close()


def rollout(controller, n: int, *, env_kwargs: dict[str, Any] | None = None, seed: int = 0,
            seeds=None, record: bool = True, progress: str | None = None) -> dict[str, Any]:
    """Run ``n`` vehicles for one episode; ``controller(obs, info) -> normalized actions (n,)``.

    Returns per-step arrays of shape (steps, n): ``t`` (end of step, s; shape (steps,)), ``x``
    (m from the start), ``step_speed`` (m/s, the control step's mean), ``command`` and
    ``crank_speed`` (rad/s), ``taut``, ``pulses``, and ``jet_energy`` / ``electrical_energy`` (J
    since the reset) where the info has them; plus ``distance`` (n,), ``episode_return``
    (n,) and, for a task with a target, ``target`` (n,). ``progress``: a label for a progress bar
    on stderr (tqdm, simulated seconds), or None for none.
    """
    import gymnasium as gym

    import softjet_env  # noqa: F401

    kw = dict(env_kwargs or {})
    spec = episode_spec(kw)
    venv = gym.make_vec(ENV_ID, num_envs=int(n), vectorization_mode="vector_entry_point", **kw)
    try:
        reset_seed = [int(s) for s in seeds] if seeds is not None else int(seed)
        obs, info = venv.reset(seed=reset_seed)
        x0 = np.asarray(info["x_position"], float).copy()
        x_prev = x0.copy()
        rec: dict[str, list] = {k: [] for k in _RECORDED + _ENERGIES if k in _RECORDED or k in info}
        ret = np.zeros(n)
        target = np.asarray(info["target_speed"], float).copy() if spec.has_target else None
        bar = _progress_bar(progress, n, spec)
        for _ in range(spec.max_episode_steps):
            if bar is not None:
                bar.update(1)
            a = np.asarray(controller(obs, info), dtype=np.float64).reshape(n)
            obs, reward, term, trunc, info = venv.step(a)
            ret += reward
            x = np.asarray(info["x_position"], float)
            if record:
                rec["x"].append(x - x0)
                rec["step_speed"].append((x - x_prev) / spec.control_dt)
                rec["command"].append(np.asarray(info["crank_command"], float))
                rec["crank_speed"].append(np.asarray(info["crank_speed"], float))
                rec["taut"].append(np.asarray(info["cable_taut"]).astype(np.int8))
                rec["pulses"].append(np.asarray(info["pulses"]))
                for k in _ENERGIES:
                    if k in rec:
                        rec[k].append(np.asarray(info[k], float))
            x_prev = x.copy()
            if np.any(term):
                raise RuntimeError("a vehicle's state became non-finite during the rollout")
    finally:
        if bar is not None:
            bar.close()
        venv.close()
    out: dict[str, Any] = {k: np.asarray(v) for k, v in rec.items()}
    out["t"] = spec.control_dt * np.arange(1, spec.max_episode_steps + 1)
    out["distance"] = x_prev - x0
    out["episode_return"] = ret
    out["spec"] = spec
    if target is not None:
        out["target"] = target
    return out


def _progress_bar(label: str | None, n: int, spec: EpisodeSpec):
    """A tqdm bar over the episode's control steps (on stderr), or None without a label or tqdm."""
    if label is None:
        return None
    try:
        from tqdm import tqdm
    except ImportError:  # tqdm comes with the train and viz extras; without it, no bar
        return None
    return tqdm(total=spec.max_episode_steps, desc=f"{label}: {n} vehicles x {spec.episode_seconds:g} s",
                unit="step", mininterval=0.5, dynamic_ncols=True, leave=True)


def split(res: dict[str, Any], start: int, stop: int) -> dict[str, Any]:
    """Vehicles ``start:stop`` of a rollout result."""
    out = dict(res)
    for k in _RECORDED + _ENERGIES:
        if k in res and np.ndim(res[k]) == 2:
            out[k] = res[k][:, start:stop]
    for k in ("distance", "episode_return", "target"):
        if k in res:
            out[k] = res[k][start:stop]
    return out


def rollout_stacked(parts, *, seeds, **kw) -> list[dict[str, Any]]:  # kw: rollout's options
    """Several controllers (each with an ``n``) in one batch; one result per controller."""
    from .baselines import Stacked

    stacked = Stacked(parts)
    res = rollout(stacked, stacked.n, seeds=seeds, **kw)
    return [split(res, sl.start, sl.stop) for sl in stacked.slices()]


__all__ = ["EpisodeSpec", "episode_spec", "rollout", "rollout_stacked", "split"]
