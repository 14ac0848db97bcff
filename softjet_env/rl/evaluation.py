"""Evaluation of a SoftJet-v0 or SoftJet3D-v0 policy against baselines, as data.

SoftJet3D-v0 (:func:`evaluate` with ``env_id="SoftJet3D-v0"``, or a policy trained there): the
baseline is the library's heading controller (:mod:`softjet_env.rl.heading_controller`) at each of
a grid of constant crank speeds, every grid point on the same ``episodes`` vehicles (seeds
``seed + e``) as the policy; all in one batch (:func:`softjet_env.rl.rollouts.rollout_episodes`).
The report ranks them by the mean episode return and gives, per controller, the means of the
metrics the environment's info supports (:data:`FREE_METRICS`: the episode's length and
displacement; the distance along the initial heading, waypoints reached, the final heading and
depth errors, the jet's energy where the info has the keys they need). The rest of this
docstring is SoftJet-v0's evaluation against its crank schedules.

``evaluate`` runs the baselines of :mod:`softjet_env.rl.baselines` (on the same task, prototype and
limits as the policy) and the policy's episodes in ONE batch (:mod:`softjet_env.rl.rollouts`) and
returns an :class:`Evaluation`: the comparison report (a JSON-ready dict) and the rollouts behind
it. Nothing here plots, writes files or knows a repository path: ``softjet evaluate --out DIR``
writes the report and its plot (:mod:`softjet_env.viz.evaluation_plots`).

Metrics, per task (each task's declared evaluation, ``Task.evaluation``: a :class:`TaskEvaluation`)
-----------------------------------------------------------------------------------------------
A task without its own evaluation gets :data:`GENERIC_EVALUATION`: the baselines ranked by the
episode return, with the task's ``metrics`` (``efficient_cruise``, and any plug-in task).

``cruise``: the distance swum in the episode (25 s by default), ``x(T) - x(0)``, under the
caller's environment options (by default the environment's defaults, so the command-change cost a
policy was trained with does not matter).

``track``: the speed error is measured on the **cycle-averaged speed**: the mean speed over each
jet cycle, a cycle running from one pulse (the ``pulses`` counter incrementing) to the next, for
the cycles that start after a settling time (5 s, the spin-up from rest). Per episode the error is
the RMS of (cycle speed - target); the reported ``rms_speed_error`` is the RMS over all episodes'
cycles (episodes weighted equally) and ``relative_rms_error`` divides it by the mean target speed.
An episode with fewer than two pulses after the settling time counts its mean speed over
[settle, T] as its single cycle. The RMS error of the control-step-mean speed (dx / control_dt per
0.05 s step, which includes the within-cycle surge of a pulsed jet) is reported too. For the
baselines, whose trajectories do not depend on the target, each episode's target gets the grid
point with the smallest error (an oracle open-loop lookup table).

The task of a policy is read from its run information (:func:`softjet_env.rl.policies.policy_env_kwargs`)
or given by the caller; it is never guessed from the observation size.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..envs.config import EnvConfig
from ..envs.tasks import make_task, tasks_for
from ..envs.tasks3d import wrap_angle
from ..errors import ParameterError
from ..physics.energy import finite_or_none
from .baselines import (
    ConstantSchedule,
    PolicyController,
    Stacked,
    TwoSpeedSchedule,
    constant_speeds,
    to_action,
    two_speed_grid,
)
from .heading_controller import HeadingController
from .policies import load_policy, policy_env_id, policy_env_kwargs, resolve_policy
from .rollouts import ENV_ID, check_env_id, episode_spec, rollout, rollout_episodes, rollout_stacked

SETTLE_SECONDS = 5.0
FREE_ENV_ID = "SoftJet3D-v0"
#: Constant crank speeds of the baseline grid when the caller gives none, per environment (a
#: SoftJet3D-v0 episode is 40 s of a 6-DOF body and every grid point runs ``episodes`` vehicles).
DEFAULT_GRID = {ENV_ID: 41, FREE_ENV_ID: 5}
DEFAULT_TWO_SPEED_GRID = 12


def run_constant(speeds, *, env_kwargs=None, seed: int = 0, **kw) -> dict[str, Any]:
    """All constant crank speeds ``speeds`` (rad/s) in one batch."""
    spec = episode_spec(env_kwargs)
    ctrl = ConstantSchedule(speeds, spec.crank_speed_range)
    return rollout(ctrl, ctrl.n, env_kwargs=env_kwargs, seed=seed, **kw)


def run_two_speed(omega_taut, omega_slack, *, env_kwargs=None, seed: int = 0, **kw) -> dict[str, Any]:
    """Vehicle i at ``omega_taut[i]`` while its cable is taut and ``omega_slack[i]`` otherwise."""
    spec = episode_spec(env_kwargs)
    ctrl = TwoSpeedSchedule(omega_taut, omega_slack, spec.crank_speed_range)
    return rollout(ctrl, ctrl.n, env_kwargs=env_kwargs, seed=seed, **kw)


def run_all(speeds, omega_taut, omega_slack, policy=None, episodes: int = 0, *, seed: int = 0,
            env_kwargs=None, progress: str | None = None):
    """Constant speeds, two-speed schedules and ``episodes`` policy episodes in one batch.

    Returns (constant, two_speed, policy or None) results. Baseline vehicle i is seeded seed + i,
    policy episode e seed + e (the same seeds a single environment would get).
    """
    spec = episode_spec(env_kwargs)
    const = ConstantSchedule(speeds, spec.crank_speed_range)
    two = TwoSpeedSchedule(omega_taut, omega_slack, spec.crank_speed_range)
    npol = int(episodes) if policy is not None else 0
    parts = [const, two] + ([PolicyController(policy, npol)] if npol else [])
    seeds = np.concatenate([seed + np.arange(const.n + two.n), seed + np.arange(npol)]).astype(np.int64)
    res = rollout_stacked(parts, seeds=seeds, env_kwargs=env_kwargs, progress=progress)
    return res[0], res[1], (res[2] if npol else None)


# -- track metrics --------------------------------------------------------------------------------------
def cycle_speeds(res: dict[str, Any], settle: float = SETTLE_SECONDS) -> list[np.ndarray]:
    """Per vehicle, the mean speed of each jet cycle starting at or after ``settle`` seconds."""
    t, x, pulses = res["t"], res["x"], res["pulses"]
    t_all = np.concatenate([[0.0], t])
    out = []
    for i in range(x.shape[1]):
        xi = np.concatenate([[0.0], x[:, i]])
        p = np.concatenate([[pulses[0, i]], pulses[:, i]])
        edges = np.nonzero(np.diff(p) > 0)[0] + 1  # index into t_all where a pulse completed
        edges = edges[t_all[edges] >= settle - 1e-9]
        if edges.size >= 2:
            out.append(np.diff(xi[edges]) / np.diff(t_all[edges]))
        else:
            k = int(np.searchsorted(t_all, settle - 1e-9))
            out.append(np.array([(xi[-1] - xi[k]) / (t_all[-1] - t_all[k])]))
    return out


def _rms_err_cycles(cycles: list[np.ndarray], targets: np.ndarray) -> np.ndarray:
    """Per-episode RMS of cycle speed - target (targets per episode)."""
    return np.array([math.sqrt(float(np.mean((c - tg) ** 2))) for c, tg in zip(cycles, targets, strict=True)])


def _rms_err_steps(res: dict[str, Any], targets: np.ndarray, settle: float = SETTLE_SECONDS) -> np.ndarray:
    m = res["t"] > settle + 1e-9
    u = res["step_speed"][m]
    return np.sqrt(np.mean((u - targets[None, :]) ** 2, axis=0))


def _oracle(cycles_grid: list[np.ndarray], res_grid, targets: np.ndarray, settle: float):
    """For each target, the grid schedule with the smallest cycle RMS error: (index, cycle err, step err)."""
    idx, err_c, err_s = [], [], []
    m = res_grid["t"] > settle + 1e-9
    u = res_grid["step_speed"][m]
    for tg in targets:
        errs = np.array([math.sqrt(float(np.mean((c - tg) ** 2))) for c in cycles_grid])
        j = int(np.argmin(errs))
        idx.append(j)
        err_c.append(float(errs[j]))
        err_s.append(float(np.sqrt(np.mean((u[:, j] - tg) ** 2))))
    return np.array(idx), np.array(err_c), np.array(err_s)


def _pooled_rms(per_episode: np.ndarray) -> float:
    return float(math.sqrt(float(np.mean(np.asarray(per_episode) ** 2))))


# -- per-task metrics -----------------------------------------------------------------------------------
def _cruise_metrics(report: dict, const, two, pol, grids, episode_seconds: float, targets=None,
                    env_kwargs=None) -> dict:
    speeds, axis, wt, ws = grids
    i = int(np.argmax(const["distance"]))
    j = int(np.argmax(two["distance"]))
    best_c = float(const["distance"][i])
    best_2 = float(two["distance"][j])
    report["constant"] = {"distances_m": const["distance"].tolist(), "best_speed_rad_s": float(speeds[i]),
                          "best_distance_m": best_c}
    report["two_speed"] = {"distances_m": two["distance"].reshape(axis.size, axis.size).tolist(),
                           "best_taut_speed_rad_s": float(wt[j]), "best_slack_speed_rad_s": float(ws[j]),
                           "best_distance_m": best_2}
    if pol is not None:
        d = pol["distance"]
        report["policy_result"] = {
            "distances_m": d.tolist(), "mean_distance_m": float(d.mean()),
            "mean_speed_m_s": float(d.mean() / episode_seconds),
            "episode_return": pol["episode_return"].tolist(),
            "pulses": pol["pulses"][-1].tolist(),
            "ratio_to_best_constant": float(d.mean() / best_c),
            "ratio_to_best_two_speed": float(d.mean() / best_2),
        }
    return {"i_const": i, "i_two": j}


def _track_metrics(report: dict, const, two, pol, grids, episode_seconds: float, targets=None,
                   env_kwargs=None) -> dict:
    targets = np.asarray(targets["target_speed"], dtype=float)  # the policy's episodes' targets
    speeds, axis, wt, ws = grids
    cyc_c = cycle_speeds(const)
    cyc_2 = cycle_speeds(two)
    ic, ec, es = _oracle(cyc_c, const, targets, SETTLE_SECONDS)
    i2, e2c, e2s = _oracle(cyc_2, two, targets, SETTLE_SECONDS)
    mean_target = float(np.mean(targets))
    report["targets_m_s"] = targets.tolist()
    report["mean_target_m_s"] = mean_target
    report["speed_error_definition"] = (
        f"cycle-averaged speed (pulse to pulse) for cycles starting after {SETTLE_SECONDS} s; "
        "RMS over all episodes' cycles, episodes weighted equally")
    report["constant"] = {
        "per_target_best_speed_rad_s": speeds[ic].tolist(), "per_target_rms_error_m_s": ec.tolist(),
        "rms_speed_error_m_s": _pooled_rms(ec), "relative_rms_error": _pooled_rms(ec) / mean_target,
        "step_rms_speed_error_m_s": _pooled_rms(es)}
    report["two_speed"] = {
        "per_target_best_taut_speed_rad_s": wt[i2].tolist(), "per_target_best_slack_speed_rad_s": ws[i2].tolist(),
        "per_target_rms_error_m_s": e2c.tolist(), "rms_speed_error_m_s": _pooled_rms(e2c),
        "relative_rms_error": _pooled_rms(e2c) / mean_target, "step_rms_speed_error_m_s": _pooled_rms(e2s)}
    if pol is not None:
        cyc_p = cycle_speeds(pol)
        ep = _rms_err_cycles(cyc_p, targets)
        eps_ = _rms_err_steps(pol, targets)
        report["policy_result"] = {
            "per_episode_rms_error_m_s": ep.tolist(), "rms_speed_error_m_s": _pooled_rms(ep),
            "relative_rms_error": _pooled_rms(ep) / mean_target,
            "step_rms_speed_error_m_s": _pooled_rms(eps_),
            "step_relative_rms_error": _pooled_rms(eps_) / mean_target,
            "mean_cycle_speed_m_s": [float(np.mean(c)) for c in cyc_p],
            "episode_return": pol["episode_return"].tolist()}
    return {"i_const": ic, "i_two": i2, "targets": targets}


def _generic_metrics(report: dict, const, two, pol, grids, episode_seconds: float, targets=None,
                     env_kwargs=None) -> dict:
    """Any task without its own evaluation (efficient_cruise, docs/ENERGY.md section 5, among them):
    the baselines ranked by the task's own objective (episode return), with the task's metrics
    (``Task.metrics``; efficient_cruise's: distance, jet energy, cost of transport, distance per
    joule, and the electrical energy under the motor reading)."""
    task = make_task(EnvConfig.from_kwargs(**dict(env_kwargs or {})))
    speeds, axis, wt, ws = grids

    def table(res):
        return {k: np.asarray(v, dtype=float) for k, v in task.metrics(res).items()}

    mc, m2 = table(const), table(two)
    i = int(np.argmax(const["episode_return"]))
    j = int(np.argmax(two["episode_return"]))
    report["constant"] = {"episode_returns": const["episode_return"].tolist(), "best_speed_rad_s": float(speeds[i]),
                          "best_return": float(const["episode_return"][i]),
                          "best": {k: finite_or_none(v[i]) for k, v in mc.items()}}
    for k, v in mc.items():  # the lowest cost of any kind the task reports over the grid
        if k.startswith("cost_of_transport") or k.startswith("electrical_cost_of_transport"):
            # None if no speed moved the vehicle forward (every cost inf)
            report["constant"][f"lowest_{k}"] = finite_or_none(np.min(v))
    report["two_speed"] = {"best_taut_speed_rad_s": float(wt[j]), "best_slack_speed_rad_s": float(ws[j]),
                           "best_return": float(two["episode_return"][j]),
                           "best": {k: finite_or_none(v[j]) for k, v in m2.items()}}
    if pol is not None:
        mp = table(pol)
        report["policy_result"] = {
            "episode_return": pol["episode_return"].tolist(),
            "mean_return": float(np.mean(pol["episode_return"])),
            **{f"mean_{k}": finite_or_none(np.mean(v)) for k, v in mp.items()},
            "ratio_to_best_constant_return": float(np.mean(pol["episode_return"]) / report["constant"]["best_return"]),
        }
    return {"i_const": i, "i_two": j}


@dataclasses.dataclass(frozen=True)
class TaskEvaluation:
    """How a SoftJet-v0 task is evaluated against the baselines, declared by the task
    (``Task.evaluation``): ``metrics(report, const, two, pol, grids, episode_seconds, params,
    env_kwargs)`` fills the report (``params``: the policy's episodes' parameters by name) and returns
    what the plot marks; ``lines(report)`` the summary lines; ``panels`` the plot's panels
    (``viz.evaluation_plots``, by its "module:name": viz sits beside rl)."""

    metrics: Callable[..., dict]
    lines: Callable[[dict], list[str]]
    panels: str = "softjet_env.viz.evaluation_plots:return_panels"


def resolve_hook(value):
    """A declared hook: the object itself, or the attribute a "module:name" string names."""
    if isinstance(value, str):
        module, _, name = value.partition(":")
        return getattr(importlib.import_module(module), name)
    return value


def task_evaluation(env_id: str, task: str) -> TaskEvaluation:
    """The evaluation task ``task`` of ``env_id`` declares, or the generic one (:data:`GENERIC_EVALUATION`)."""
    kind = "6dof" if env_id == FREE_ENV_ID else "surge"
    tasks = tasks_for(kind)
    if task not in tasks:
        raise ParameterError("task", f"unknown task {task!r}; allowed: {', '.join(map(repr, tasks))}")
    declared = tasks[task].evaluation
    return GENERIC_EVALUATION if declared is None else resolve_hook(declared)


@dataclasses.dataclass
class Evaluation:
    """The comparison ``report`` (JSON-ready) and the ``rollouts`` behind it (for plots)."""

    report: dict[str, Any]
    rollouts: dict[str, Any]


def evaluate(policy=None, *, env_id: str | None = None, task: str | None = None, episodes: int = 5,
             prototype="prototype3", seed: int = 0, grid: int | None = None,
             two_speed_grid_points: int | None = None, env_kwargs: dict[str, Any] | None = None,
             policy_path: str | os.PathLike | None = None, progress: bool = False) -> Evaluation:
    """Evaluate a policy (or the baselines alone, ``policy=None``) on ``task`` of ``env_id``.

    ``policy``: a loaded policy (anything with ``predict``) or the path / shipped name of a policy
    file (loaded with :func:`softjet_env.rl.policies.load_policy`). ``env_id`` and ``task`` default
    to the policy's training environment and task from its run information (SoftJet-v0 without
    one); without a policy the task is required. ``grid``: constant crank speeds of the baseline
    (default :data:`DEFAULT_GRID` of the environment); ``two_speed_grid_points``: points per axis
    of SoftJet-v0's two-speed grid (default 12; SoftJet3D-v0 has no two-speed baseline and refuses
    one). ``progress``: a progress bar on stderr over the episode (all vehicles run in one batch).
    """
    t_start = time.perf_counter()
    if not isinstance(episodes, (int, np.integer)) or int(episodes) < 1:
        raise ParameterError("episodes", f"must be an integer >= 1, got {episodes!r}")
    if env_id is not None:
        check_env_id(env_id)
    trained_env = None
    has_policy = policy is not None
    if policy is not None and not hasattr(policy, "predict"):
        policy_path = resolve_policy(policy)
        policy = None
    if policy_path is not None:
        trained_env = policy_env_id(policy_path)
        if env_id is not None and env_id != trained_env:
            raise ParameterError("env", f"{Path(policy_path).stem} is a {trained_env} policy, not a {env_id} one")
    env_id = env_id or trained_env or ENV_ID
    grid = DEFAULT_GRID[env_id] if grid is None else grid
    if env_id == FREE_ENV_ID and two_speed_grid_points is not None:
        raise ParameterError("two_speed_grid", f"{FREE_ENV_ID} has no two-speed baseline (its baseline is the"
                             " heading controller at constant crank speeds, --grid)")
    two_speed_grid_points = DEFAULT_TWO_SPEED_GRID if two_speed_grid_points is None else two_speed_grid_points
    for key, g in (("grid", grid), ("two_speed_grid", two_speed_grid_points)):
        if not isinstance(g, (int, np.integer)) or int(g) < 2:
            raise ParameterError(key, f"a baseline grid needs at least 2 points per axis, got {g!r}")
    trained_kwargs = policy_env_kwargs(policy_path) if policy_path is not None else None
    trained_task = policy_task(trained_kwargs, env_id) if trained_kwargs is not None else None
    if task is None:
        task = trained_task
        if task is None:
            raise ParameterError("task", "cannot tell the policy's task (no run information beside or inside it):"
                                 " give it (--task cruise or --task track)" if has_policy
                                 else "give a task when evaluating the baselines without a policy")
    elif trained_task is not None and trained_task != task:
        raise ParameterError("task", f"the policy was trained on task {trained_task!r}, not {task!r}")
    hooks = task_evaluation(env_id, task)
    kw = {**(env_kwargs or {}), "task": task, "prototype": prototype}
    spec = episode_spec(kw, env_id)  # validates the task and every option before the policy loads
    if policy is None and policy_path is not None:
        policy = load_policy(policy_path)
    if env_id == FREE_ENV_ID:
        return _evaluate_free(policy, policy_path, spec, kw, dict(env_kwargs or {}), int(episodes), int(grid),
                              seed, str(prototype), progress, t_start)
    lo, hi = spec.crank_speed_range
    speeds = constant_speeds(grid, (lo, hi))
    axis, wt, ws = two_speed_grid(two_speed_grid_points, (lo, hi))
    const, two, pol = run_all(speeds, wt, ws, policy, int(episodes), seed=seed, env_kwargs=kw,
                              progress="evaluate" if progress else None)

    report: dict[str, Any] = {
        "env_id": env_id, "task": task, "prototype": str(prototype),
        "policy": str(policy_path) if policy_path else None,
        "episodes": int(episodes), "seed": int(seed), "episode_seconds": spec.episode_seconds,
        "control_dt": spec.control_dt, "crank_speed_range_rad_s": [lo, hi],
        "motor_time_constant_s": spec.motor_time_constant, "env_kwargs": dict(env_kwargs or {}),
        "constant_grid": {"n": int(grid), "speeds_rad_s": speeds.tolist()},
        "two_speed_grid": {"n": int(two_speed_grid_points), "speeds_rad_s": axis.tolist()},
    }
    params = {}  # the episode parameters of the policy's episodes (seeds seed, seed + 1, ...)
    if spec.parameters:
        res = pol if pol is not None else rollout(lambda o, i: -np.ones(int(episodes)), int(episodes), record=False,
                                                  seed=seed, env_kwargs=kw)
        params = {k: res[k] for k in spec.parameters}
    marks = hooks.metrics(report, const, two, pol, (speeds, axis, wt, ws), spec.episode_seconds, params,
                          env_kwargs=kw)
    report["evaluation_seconds"] = time.perf_counter() - t_start
    return Evaluation(report, {"const": const, "two": two, "policy": pol, **marks})


# -- SoftJet3D-v0 -------------------------------------------------------------------------------------
def _distance_along_heading(res):
    start, final = res["start"], res["final"]
    return np.sum((final["position"] - start["position"]) * final["initial_heading"], axis=1)


def _heading_error(res):
    final = res["final"]
    return np.abs(wrap_angle(final["target_heading"] - final["euler"][:, 2]))


def _depth_error(res):
    final = res["final"]
    return np.abs(final["target_depth"] + final["position"][:, 2])


def _final(key: str):
    return lambda res: res["final"][key]


#: The metrics of a SoftJet3D-v0 evaluation: name -> (the info keys it needs, its value per vehicle
#: from a :func:`~softjet_env.rl.rollouts.rollout_episodes` result: the info at the reset and at
#: the episode's end). A metric whose keys the environment's info lacks is left out: which ones a
#: task reports follows from what its info carries, not from its name.
FREE_METRICS: dict[str, tuple[tuple[str, ...], Any]] = {
    "episode_seconds_s": ((), lambda res: res["steps"] * res["spec"].control_dt),
    "displacement_m": (("position",), lambda res: np.linalg.norm(res["final"]["position"]
                                                                 - res["start"]["position"], axis=1)),
    "distance_along_initial_heading_m": (("position", "initial_heading"), _distance_along_heading),
    "waypoints_reached": (("waypoints_reached",), _final("waypoints_reached")),
    "course_completed": (("task_done", "waypoints_reached"), _final("task_done")),
    "final_heading_error_rad": (("target_heading", "euler"), _heading_error),
    "final_depth_error_m": (("target_depth", "position"), _depth_error),
    "jet_energy_J": (("jet_energy",), _final("jet_energy")),
    "electrical_energy_J": (("electrical_energy",), _final("electrical_energy")),
    "cost_of_transport_J_per_kg_m": (("cost_of_transport",), _final("cost_of_transport")),
}


def free_metrics(res: dict[str, Any]) -> dict[str, np.ndarray]:
    """``episode_return`` and the :data:`FREE_METRICS` the result's info supports, (n,) each."""
    out = {"episode_return": np.asarray(res["return"], dtype=float)}
    for name, (keys, f) in FREE_METRICS.items():
        if all(k in res["final"] for k in keys):
            out[name] = np.asarray(f(res), dtype=float)
    return out


def _evaluate_free(policy, policy_path, spec, kw, env_kwargs, episodes, grid, seed, prototype, progress,
                   t_start) -> Evaluation:
    """The heading controller at ``grid`` constant crank speeds and the policy, each on the same
    ``episodes`` vehicles, one batch; the report ranks them by the mean episode return."""
    lo, hi = spec.crank_speed_range
    speeds = constant_speeds(grid, (lo, hi))
    n_base = grid * episodes
    base = HeadingController(spec.observation_names, crank_action=np.repeat(to_action(speeds, (lo, hi)), episodes))
    parts = [PolicyController(base, n_base)] + ([PolicyController(policy, episodes)] if policy is not None else [])
    stacked = Stacked(parts)
    seeds = np.tile(seed + np.arange(episodes), len(parts) - 1 + grid)
    res = rollout_episodes(stacked, stacked.n, env_id=spec.env_id, env_kwargs=kw, seeds=seeds, trace=("position",),
                           progress="evaluate" if progress else None)
    metrics = free_metrics(res)
    per_speed = {k: v[:n_base].reshape(grid, episodes).mean(axis=1) for k, v in metrics.items()}
    i = int(np.argmax(per_speed["episode_return"]))
    best_return = float(per_speed["episode_return"][i])
    report: dict[str, Any] = {
        "env_id": spec.env_id, "task": spec.task, "prototype": prototype,
        "policy": str(policy_path) if policy_path else None, "episodes": episodes, "seed": int(seed),
        "episode_seconds": spec.episode_seconds, "control_dt": spec.control_dt, "crank_speed_range_rad_s": [lo, hi],
        "motor_time_constant_s": spec.motor_time_constant, "env_kwargs": env_kwargs,
        "baseline": "heading controller (softjet_env.rl.heading_controller) at a constant crank speed,"
                    " each speed on the policy's episodes' vehicles",
        "constant_grid": {"n": grid, "speeds_rad_s": speeds.tolist()},
        "constant": {"mean_returns": per_speed["episode_return"].tolist(), "best_speed_rad_s": float(speeds[i]),
                     "best_return": best_return,
                     "best": {k: finite_or_none(v[i]) for k, v in per_speed.items()}},
    }
    if policy is not None:
        mp = {k: v[n_base:] for k, v in metrics.items()}
        report["policy_result"] = {
            "episode_return": mp["episode_return"].tolist(), "mean_return": float(np.mean(mp["episode_return"])),
            **{f"mean_{k}": finite_or_none(np.mean(v)) for k, v in mp.items() if k != "episode_return"},
            "ratio_to_best_constant_return": (float(np.mean(mp["episode_return"]) / best_return)
                                              if best_return > 0 else None),
            "return_minus_best_constant": float(np.mean(mp["episode_return"]) - best_return)}
    report["evaluation_seconds"] = time.perf_counter() - t_start
    best = split_episodes(res, i * episodes, (i + 1) * episodes)
    pol = split_episodes(res, n_base, n_base + episodes) if policy is not None else None
    return Evaluation(report, {"const": best, "policy": pol, "i_const": i})


def split_episodes(res: dict[str, Any], start: int, stop: int) -> dict[str, Any]:
    """Vehicles ``start:stop`` of a :func:`~softjet_env.rl.rollouts.rollout_episodes` result."""
    out = dict(res)
    out["return"], out["steps"] = res["return"][start:stop], res["steps"][start:stop]
    for group in ("start", "final"):
        out[group] = {k: v[start:stop] for k, v in res[group].items()}
    out["trace"] = {k: v[:, start:stop] for k, v in res["trace"].items()}
    return out


def policy_task(env_kwargs: dict[str, Any], env_id: str = ENV_ID) -> str:
    """The task a policy was trained on: its env kwargs' task, or the environment's default."""
    return episode_spec({k: v for k, v in env_kwargs.items() if k == "task"}, env_id).task


def _cruise_lines(report: dict[str, Any]) -> list[str]:
    c, t2, p = report["constant"], report["two_speed"], report.get("policy_result")
    lines = [f"  best constant   {c['best_speed_rad_s']:6.2f} rad/s          {c['best_distance_m']:.3f} m",
             f"  best two-speed  {t2['best_taut_speed_rad_s']:6.2f} / {t2['best_slack_speed_rad_s']:5.2f} rad/s"
             f"  {t2['best_distance_m']:.3f} m"]
    if p:
        lines.append(f"  policy                                {p['mean_distance_m']:.3f} m"
                     f"  ({p['ratio_to_best_constant']:.3f}x constant, {p['ratio_to_best_two_speed']:.3f}x two-speed)")
    return lines


def _track_lines(report: dict[str, Any]) -> list[str]:
    c, t2, p = report["constant"], report["two_speed"], report.get("policy_result")
    lines = [f"  mean target {report['mean_target_m_s']:.4f} m/s; cycle-averaged RMS speed error:",
             f"  constant (oracle)   {c['rms_speed_error_m_s']:.4f} m/s  ({100 * c['relative_rms_error']:.1f} %)",
             f"  two-speed (oracle)  {t2['rms_speed_error_m_s']:.4f} m/s  ({100 * t2['relative_rms_error']:.1f} %)"]
    if p:
        lines.append(f"  policy              {p['rms_speed_error_m_s']:.4f} m/s  ({100 * p['relative_rms_error']:.1f} %)"
                     f"; control-step mean speed: {100 * p['step_relative_rms_error']:.1f} %")
    return lines


def _generic_lines(report: dict[str, Any]) -> list[str]:
    c, t2, p = report["constant"], report["two_speed"], report.get("policy_result")

    def row(m):
        return ", ".join(f"{k} {v:.4g}" if v is not None else f"{k} -" for k, v in m.items())

    lines = [f"  best constant   {c['best_speed_rad_s']:6.2f} rad/s  return {c['best_return']:.2f}: {row(c['best'])}",
             f"  best two-speed  {t2['best_taut_speed_rad_s']:6.2f} / {t2['best_slack_speed_rad_s']:5.2f} rad/s"
             f"  return {t2['best_return']:.2f}: {row(t2['best'])}"]
    if p:
        lines.append(f"  policy          return {p['mean_return']:.2f}: "
                     + row({k[5:]: v for k, v in p.items() if k.startswith("mean_")}))
    return lines


def _free_lines(report: dict[str, Any]) -> list[str]:
    """SoftJet3D-v0: the best constant crank speed under the heading controller, and the policy."""
    c, p = report["constant"], report.get("policy_result")

    def row(m):
        return ", ".join(f"{k} {v:.3g}" for k, v in m.items() if k != "episode_return" and v is not None)

    lines = [f"  heading controller, best constant {c['best_speed_rad_s']:6.2f} rad/s: return {c['best_return']:.2f};"
             f" {row(c['best'])}"]
    if p:
        lines.append(f"  policy: return {p['mean_return']:.2f} ({p['return_minus_best_constant']:+.2f}); "
                     + row({k[5:]: v for k, v in p.items() if k.startswith("mean_") and k != "mean_return"}))
    return lines


#: The built-in tasks' evaluations (envs/tasks.py names them); any other task gets the generic one.
CRUISE_EVALUATION = TaskEvaluation(_cruise_metrics, _cruise_lines, "softjet_env.viz.evaluation_plots:cruise_panels")
TRACK_EVALUATION = TaskEvaluation(_track_metrics, _track_lines, "softjet_env.viz.evaluation_plots:track_panels")
GENERIC_EVALUATION = TaskEvaluation(_generic_metrics, _generic_lines)


def report_lines(report: dict[str, Any]) -> list[str]:
    """A short human-readable summary of a report."""
    env_id = report.get("env_id", ENV_ID)
    head = (("" if env_id == ENV_ID else f"{env_id}, ") + f"task {report['task']}, {report['prototype']},"
            f" {report['episodes']} episode(s) of {report['episode_seconds']:g} s")
    if env_id == FREE_ENV_ID:
        return [head] + _free_lines(report)
    return [head] + task_evaluation(env_id, report["task"]).lines(report)
