"""Rolling a controller or a policy out on the batched environment, one episode per vehicle.

The rollouts use the public environment API only: ``gymnasium.make(env_id, ...)`` for the
episode's constants (crank-speed range, control step, episode length, observation names) and
``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")`` for the vehicles. Vehicle i
is seeded with ``seed + i`` (as a single reset with that seed), or ``seeds[i]``.

* :func:`rollout`: SoftJet-v0's per-step traces (position, speed, crank schedule) for the
  evaluation against the crank schedules; every vehicle runs the whole episode.
* :func:`rollout_episodes`: any environment (SoftJet-v0, SoftJet3D-v0): the episode return, its
  length and each vehicle's info at the end of its episode (a 3-D waypoint course may end early),
  with per-step traces of chosen info keys; a key the environment's info lacks is left out.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import gymnasium as gym  # (the ids are registered on importing the package, softjet_env/__init__.py)
import numpy as np

from ..errors import ParameterError
from .baselines import Stacked

ENV_ID = "SoftJet-v0"
#: The environments the tools run on (``--env``).
ENV_IDS = ("SoftJet-v0", "SoftJet3D-v0")
_RECORDED = ("x", "step_speed", "command", "crank_speed", "taut", "pulses")
#: Running energies (J since the reset) recorded when the environment's info has them
#: (docs/ENERGY.md): the jet's, and the motor's electrical energy under loaded_speed="motor".
_ENERGIES = ("jet_energy", "electrical_energy")


@dataclasses.dataclass(frozen=True)
class EpisodeSpec:
    """The constants of one episode of an environment under some options (SI units)."""

    task: str
    #: The task's episode parameters by name (the info reports them; a rollout records them).
    parameters: tuple[str, ...]
    crank_speed_range: tuple[float, float]
    control_dt: float
    episode_seconds: float
    max_episode_steps: int
    motor_time_constant: float
    env_id: str = ENV_ID
    #: The observation's entries by name, in order (the environment's observation table).
    observation_names: tuple[str, ...] = ()
    #: Actions per vehicle (1: the crank; 3 on SoftJet3D-v0: crank, nozzle pitch, nozzle yaw).
    action_dim: int = 1

    @property
    def has_target(self) -> bool:
        """The task has episode parameters."""
        return bool(self.parameters)


def check_env_id(env_id, key: str = "env") -> str:
    """``env_id`` if the tools run on it (:data:`ENV_IDS`), else a ParameterError naming them."""
    if env_id not in ENV_IDS:
        raise ParameterError(key, f"unknown environment {env_id!r}; allowed: {', '.join(ENV_IDS)}")
    return str(env_id)


def episode_spec(env_kwargs: dict[str, Any] | None = None, env_id: str = ENV_ID) -> EpisodeSpec:
    """Read the episode's constants from ``env_id`` built with ``env_kwargs`` (validated there)."""
    env = gym.make(check_env_id(env_id), **(env_kwargs or {}))
    try:
        base = env.unwrapped
        task, config = base.task, base.config
        lo, hi = config.crank_speed_range
        return EpisodeSpec(task=str(task.name), parameters=tuple(task.parameters),
                           crank_speed_range=(float(lo), float(hi)), control_dt=float(config.control_dt),
                           episode_seconds=float(config.episode_seconds),
                           max_episode_steps=int(config.max_episode_steps),
                           motor_time_constant=float(base.config.motor_time_constant), env_id=env_id,
                           observation_names=tuple(e.name for e in base.core.observation_entries),
                           action_dim=int(np.prod(base.action_space.shape)))
    finally:
        env.close()


def rollout(controller, n: int, *, env_kwargs: dict[str, Any] | None = None, seed: int = 0,
            seeds=None, record: bool = True, progress: str | None = None) -> dict[str, Any]:
    """Run ``n`` vehicles for one episode; ``controller(obs, info) -> normalized actions (n,)``.

    Returns per-step arrays of shape (steps, n): ``t`` (end of step, s; shape (steps,)), ``x``
    (m from the start), ``step_speed`` (m/s, the control step's mean), ``command`` and
    ``crank_speed`` (rad/s), ``taut``, ``pulses``, and ``jet_energy`` / ``electrical_energy`` (J
    since the reset) where the info has them; plus ``distance`` (n,), ``episode_return``
    (n,) and the task's episode parameters (n,) by name (``track``: ``target_speed``). ``progress``: a label for a progress bar
    on stderr (tqdm, simulated seconds), or None for none.
    """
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
        params = {k: np.asarray(info[k], float).copy() for k in spec.parameters}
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
    out.update(params)  # the episode parameters (n,) by name
    return out


def act(controller, obs, info) -> np.ndarray:
    """The actions of a policy (``predict(obs, deterministic=True)``) or a controller
    (``controller(obs, info)``) for the observations of every vehicle."""
    if hasattr(controller, "predict"):
        return controller.predict(obs, deterministic=True)[0]
    return controller(obs, info)


def rollout_episodes(controller, n: int, *, env_id: str = ENV_ID, env_kwargs: dict[str, Any] | None = None,
                     seed: int = 0, seeds=None, trace: tuple[str, ...] = (), progress: str | None = None
                     ) -> dict[str, Any]:
    """One episode on each of ``n`` vehicles of ``env_id``, each until it ends (terminated or truncated).

    ``controller``: a policy or a controller (:func:`act`), called on all n observations each step.
    Returns ``return`` (n,) (the sum of the rewards until the vehicle's episode ends; the vector
    env's NEXT_STEP autoreset restarts a finished vehicle while the others swim on, and its later
    steps do not count), ``steps`` (n,), ``start`` and ``final``: every info key at the reset and
    at each vehicle's last step (arrays over vehicles), ``trace``: for each key of ``trace`` the
    environment's info has, its per-step values (steps, n, ...), held at the last value once a
    vehicle's episode ended, and ``spec`` (:class:`EpisodeSpec`).
    """
    n = int(n)
    kw = dict(env_kwargs or {})
    spec = episode_spec(kw, env_id)
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kw)
    bar = _progress_bar(progress, n, spec)
    try:
        obs, info = venv.reset(seed=[int(s) for s in seeds] if seeds is not None else int(seed))
        start = {k: np.array(v) for k, v in info.items() if not k.startswith("_")}
        final = {k: v.copy() for k, v in start.items()}
        traces: dict[str, list] = {k: [] for k in trace if k in info}
        ret = np.zeros(n)
        steps = np.zeros(n, dtype=np.int64)
        alive = np.ones(n, dtype=bool)
        while alive.any():
            if bar is not None:
                bar.update(1)
            a = np.asarray(act(controller, obs, info), dtype=np.float64).reshape(venv.action_space.shape)
            obs, reward, term, trunc, info = venv.step(a)
            ret += np.where(alive, reward, 0.0)
            steps += alive
            for k, v in info.items():
                if k.startswith("_"):
                    continue
                v = np.asarray(v)
                if k not in final:  # a key that appears after the first step (reward terms)
                    final[k] = v.copy()
                mask = alive.reshape((n,) + (1,) * (v.ndim - 1))
                final[k] = np.where(mask, v, final[k])
            for k, rows in traces.items():
                rows.append(final[k].copy())
            alive &= ~(np.asarray(term) | np.asarray(trunc))
    finally:
        if bar is not None:
            bar.close()
        venv.close()
    return {"return": ret, "steps": steps, "start": start, "final": final,
            "trace": {k: np.asarray(v) for k, v in traces.items()}, "spec": spec}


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
    for k in ("distance", "episode_return", *res["spec"].parameters):
        if k in res:
            out[k] = res[k][start:stop]
    return out


def rollout_stacked(parts, *, seeds, **kw) -> list[dict[str, Any]]:  # kw: rollout's options
    """Several controllers (each with an ``n``) in one batch; one result per controller."""
    stacked = Stacked(parts)
    res = rollout(stacked, stacked.n, seeds=seeds, **kw)
    return [split(res, sl.start, sl.stop) for sl in stacked.slices()]


__all__ = ["ENV_IDS", "EpisodeSpec", "act", "check_env_id", "episode_spec", "rollout", "rollout_episodes",
           "rollout_stacked", "split"]
