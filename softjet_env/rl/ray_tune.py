"""Hyper-parameter search on Ray: Ray Tune's ASHA scheduler over the project's SB3 trainer.

Each trial is one :func:`softjet_env.rl.training.train` run of the rl-zoo3 config with the
trial's hyper-parameters written into a copy (``config.yaml`` in the trial's checkpoints),
trained in increments of ``steps_per_report`` environment steps (``train(resume=...)`` continues
the model and its normalization statistics). After each increment the trial reports
``mean_return``, the mean return of ``eval_episodes`` deterministic episodes with fixed seeds
(:func:`policy_return`), and ``timesteps`` to ``ray.tune.report`` together with a checkpoint
(the model zip, its VecNormalize statistics and run information: a folder
:func:`softjet_env.rl.policies.load_policy` and ``softjet evaluate`` read as they are).
``ray.tune.schedulers.ASHAScheduler`` (asynchronous successive halving, Li et al., "A System
for Massively Parallel Hyperparameter Tuning", MLSys 2020) stops the trials whose return at a
rung is below the top 1/``reduction_factor`` of what that rung has seen. Every trial trains with
the same seed, so the hyper-parameters are the only difference between trials. docs/SCALING.md
says why Tune over the SB3 trainer and not RLlib, and how to run it on a cluster.

Everything Tune writes goes to ``out/name/`` (``storage_path``; Ray's own session files stay in
its temporary folder): a folder per trial with ``result.json``, ``progress.csv`` and its latest
checkpoint, and ``out/name/tune_summary.json`` (this module's summary: the results in the order
the scheduler saw them, every trial and the best one). On a cluster of several machines ``out``
must be a folder all of them share.

ray[tune], stable_baselines3 and torch are imported inside the functions
(``softjet-env[ray,train]``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic_files import atomic_write_json, atomic_write_text
from ..errors import ParameterError
from ..extras import require
from ..sim.sweep import connect_ray
from .baselines import PolicyController
from .policies import load_policy, policy_env_kwargs
from .rollouts import rollout
from .training import ALGOS, ENV_ID, algo_from_config_path, load_config, resolve_config, train

#: A small search space for PPO on SoftJet-v0: name -> ("log", low, high) | ("uniform", low, high)
#: | ("choice", [values]). Names are rl-zoo3 config keys (algorithm arguments).
PPO_SPACE: dict[str, tuple] = {
    "learning_rate": ("log", 1e-4, 1e-3),
    "ent_coef": ("choice", [0.0, 0.001, 0.01]),
    "gae_lambda": ("uniform", 0.9, 0.98),
}

#: The seed of the first evaluation episode (episode e gets EVAL_SEED + e): far from the training
#: seeds, the same for every trial and every report.
EVAL_SEED = 10_000
METRIC = "mean_return"
TIME_ATTR = "timesteps"
#: The files of a run that make up a trial's checkpoint (what load_policy needs, and the config).
_CHECKPOINT_FILES = ("model.zip", "model_vecnormalize.pkl", "run_info.json", "config.yaml")


def _tune():

    require("ray")
    return require("ray.tune")


def tune_space(space: dict[str, tuple]) -> dict[str, Any]:
    """``space`` (see :data:`PPO_SPACE`) as Ray Tune sampling domains, checked."""
    tune = _tune()
    if not isinstance(space, dict) or not space:
        raise ParameterError("space", f"expected a non-empty table of hyper-parameters, got {space!r}")
    out: dict[str, Any] = {}
    for key, dist in space.items():
        kind = dist[0] if isinstance(dist, (tuple, list)) and dist else None
        if kind == "log" and len(dist) == 3 and 0 < dist[1] < dist[2]:
            out[key] = tune.loguniform(float(dist[1]), float(dist[2]))
        elif kind == "uniform" and len(dist) == 3 and dist[1] < dist[2]:
            out[key] = tune.uniform(float(dist[1]), float(dist[2]))
        elif kind == "choice" and len(dist) == 2 and len(dist[1]) > 0:
            out[key] = tune.choice([v.item() if hasattr(v, "item") else v for v in dist[1]])
        else:
            raise ParameterError(f"space.{key}", "expected ('log', low, high) with 0 < low < high,"
                                 f" ('uniform', low, high) or ('choice', [values]), got {dist!r}")
    return out


def policy_return(model: str | Path, episodes: int, *, seed: int = EVAL_SEED,
                  env_kwargs: dict[str, Any] | None = None) -> float:
    """Mean return of ``episodes`` deterministic episodes of the SB3 zip ``model``.

    Episode e is seeded ``seed + e``; the environment options are the ones the model was trained
    with (its run information), updated by ``env_kwargs``. All episodes run in one batch
    (:func:`softjet_env.rl.rollouts.rollout`).
    """
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ParameterError("eval_episodes", f"expected an integer >= 1, got {episodes!r}")
    kw = {**(policy_env_kwargs(model) or {}), **(env_kwargs or {})}
    res = rollout(PolicyController(load_policy(model), episodes), episodes, env_kwargs=kw, seed=seed,
                  record=False)
    score = float(np.mean(res["episode_return"]))
    if not math.isfinite(score):
        raise FloatingPointError(f"{model}: non-finite evaluation return")
    return score


def write_trial_config(base_config: str | Path | dict[str, Any], hyperparams: dict[str, Any],
                       path: str | Path) -> Path:
    """The base rl-zoo3 file (or its loaded entry) with ``hyperparams`` replacing its entries, at ``path``."""
    import yaml

    entry = dict(base_config) if isinstance(base_config, dict) else load_config(base_config)
    entry.update({k: (v.item() if hasattr(v, "item") else v) for k, v in hyperparams.items()})
    return atomic_write_text(path, "# written by softjet_env.rl.ray_tune\n"
                             + yaml.safe_dump({ENV_ID: entry}, sort_keys=False))


@dataclasses.dataclass(frozen=True)
class TrialSetup:
    """What every trial shares (picklable; handed to the trainable with ``tune.with_parameters``)."""

    config: dict[str, Any]  # the loaded rl-zoo3 entry: workers on other machines need not see the file
    algo: str
    max_steps: int
    steps_per_report: int
    seed: int
    n_envs: int | None
    env_kwargs: dict[str, Any]
    eval_episodes: int


def train_trial(hyperparams: dict[str, Any], setup: TrialSetup) -> None:
    """Ray Tune function trainable: train one trial in increments, report after each one.

    The run lives in the trial's working folder; each report carries a checkpoint of it
    (copied to the experiment's storage), from which a restored trial (``tune.get_checkpoint()``)
    continues.
    """
    from ray import tune

    # Tune made the trial's working folder (in Ray's session folder, removed with the session)
    # the current one; a stopped trial's process is ended, so nothing here is cleaned up by hand.
    _train_trial_in(Path.cwd() / "softjet_trial", hyperparams, setup, tune, train)


def _train_trial_in(work: Path, hyperparams, setup: TrialSetup, tune, train) -> None:
    run_dir = work / "run"
    run_dir.mkdir(parents=True, exist_ok=True)
    model = run_dir / "model.zip"
    cfg = write_trial_config(setup.config, hyperparams, run_dir / "config.yaml")
    done = 0
    restored = tune.get_checkpoint()
    if restored is not None:
        with restored.as_directory() as d:
            for name in _CHECKPOINT_FILES[:-1]:
                if (Path(d) / name).is_file():
                    shutil.copy2(Path(d) / name, run_dir / name)
        done = int(_read_json(run_dir / "run_info.json")["num_timesteps"])
    # No learning curve (eval_freq 0): the trial reports its own metric (policy_return below), and
    # a curve.json would be evaluated on every increment only to be removed with this folder.
    common = dict(algo=setup.algo, out=run_dir, seed=setup.seed, n_envs=setup.n_envs,
                  env_kwargs=setup.env_kwargs or None, progress_bar=False, tensorboard=False,
                  checkpoint_freq=10 * setup.max_steps, eval_freq=0)
    budget = setup.steps_per_report
    while done < setup.max_steps:
        while budget <= done:  # train() rounds up to whole rollouts: skip budgets already passed
            budget += setup.steps_per_report
        summary = train(cfg, n_timesteps=min(budget, setup.max_steps),
                        resume=model if model.is_file() else None, **common)
        done = int(summary["num_timesteps"])
        score = policy_return(model, setup.eval_episodes, env_kwargs=setup.env_kwargs)
        staging = work / f"checkpoint-{done}"
        staging.mkdir()
        for name in _CHECKPOINT_FILES:
            if (run_dir / name).is_file():
                shutil.copy2(run_dir / name, staging / name)
        # report() has copied the checkpoint to storage_path when it returns.
        tune.report({METRIC: score, TIME_ATTR: done}, checkpoint=tune.Checkpoint.from_directory(str(staging)))
        shutil.rmtree(staging, ignore_errors=True)


def _read_json(path: Path) -> dict[str, Any]:
    return json.loads(path.read_text(encoding="utf-8"))


def _check_int(key: str, v, low: int = 1) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < low:
        raise ParameterError(key, f"expected an integer >= {low}, got {v!r}")
    return int(v)


def tune_ppo(config: str | Path, out: str | Path, *, num_trials: int = 8, max_steps: int = 540_000,
             grace_steps: int | None = None, steps_per_report: int | None = None,
             reduction_factor: int = 3, space: dict[str, tuple] | None = None, algo: str | None = None,
             seed: int = 0, n_envs: int | None = None, env_kwargs: dict[str, Any] | None = None,
             eval_episodes: int = 8, name: str = "tune", ray_address: str | None = None,
             max_concurrent_trials: int | None = None, cpus_per_trial: float = 1.0,
             progress: bool = True, callbacks: list | None = None) -> dict[str, Any]:
    """ASHA over ``space`` (default :data:`PPO_SPACE`) around the rl-zoo3 file ``config``.

    ``num_trials`` hyper-parameter sets are drawn by Tune's random search seeded with ``seed``;
    every trial trains (seed ``seed``) up to ``max_steps`` environment steps, reporting every
    ``steps_per_report`` steps (default ``grace_steps``); ASHA stops a trial at a rung
    (``grace_steps * reduction_factor**k`` steps, default ``grace_steps = max_steps /
    reduction_factor**2``) when its return is below the top 1/``reduction_factor`` there.
    ``ray_address``: None reuses the runtime of this process or starts a local one, "local" starts
    one, "auto" or an address joins a cluster. ``callbacks``: extra ``ray.tune.Callback`` objects.

    Writes everything under ``out/name/`` (refused if it holds files already) and returns the summary written to
    ``out/name/tune_summary.json``: ``results`` (every report in the order the scheduler saw
    it: trial, timesteps, mean_return), ``trials`` (hyper-parameters, reports, last result,
    checkpoint folder) and ``best`` (the trial trained longest, then highest last return).
    """
    config = resolve_config(config)
    entry = load_config(config)  # fail early on a bad file
    algo = (algo or algo_from_config_path(config) or "").lower()
    if algo not in ALGOS:
        raise ParameterError("algo", f"expected one of {', '.join(ALGOS)} (or a config named <algo>_*.yaml),"
                             f" got {algo!r}")
    num_trials = _check_int("num_trials", num_trials)
    max_steps = _check_int("max_steps", max_steps)
    rf = _check_int("reduction_factor", reduction_factor, 2)
    grace = _check_int("grace_steps", grace_steps) if grace_steps is not None else max(1, max_steps // rf ** 2)
    if grace > max_steps:
        raise ParameterError("grace_steps", f"must be <= max_steps = {max_steps}, got {grace}")
    every = _check_int("steps_per_report", steps_per_report) if steps_per_report is not None else grace
    eval_episodes = _check_int("eval_episodes", eval_episodes)
    if not isinstance(name, str) or not name or Path(name).name != name:
        raise ParameterError("name", f"expected a folder name (no path), got {name!r}")
    space = PPO_SPACE if space is None else space

    for module in ("torch", "stable_baselines3", "yaml"):  # here, not as failed trials on the workers
        require(module)
    tune = _tune()
    param_space = tune_space(space)
    from ray.tune.schedulers import ASHAScheduler
    from ray.tune.search.basic_variant import BasicVariantGenerator

    out = Path(out).expanduser().resolve()  # Tune wants an absolute storage path
    if (out / name).exists() and any((out / name).iterdir()):
        # Tune would add a second experiment beside the first and overwrite its summary.
        raise ParameterError("name", f"{out / name} already holds an experiment: give another name or out folder")
    out.mkdir(parents=True, exist_ok=True)
    setup = TrialSetup(entry, algo, max_steps, every, int(seed), n_envs, dict(env_kwargs or {}),
                       eval_episodes)
    log = _result_log()
    started = connect_ray(True if ray_address is None else ray_address)
    try:
        tuner = tune.Tuner(
            tune.with_resources(tune.with_parameters(train_trial, setup=setup), {"cpu": float(cpus_per_trial)}),
            param_space=param_space,
            tune_config=tune.TuneConfig(
                num_samples=num_trials, max_concurrent_trials=max_concurrent_trials,
                search_alg=BasicVariantGenerator(random_state=int(seed)),
                scheduler=ASHAScheduler(time_attr=TIME_ATTR, metric=METRIC, mode="max", max_t=max_steps,
                                        grace_period=grace, reduction_factor=rf)),
            run_config=tune.RunConfig(
                storage_path=str(out), name=name, verbose=1 if progress else 0,
                callbacks=[log, *(callbacks or [])],
                checkpoint_config=tune.CheckpointConfig(num_to_keep=1),
                failure_config=tune.FailureConfig(max_failures=0)),
        )
        grid = tuner.fit()
    finally:
        if started:
            import ray

            ray.shutdown()
    return _summarize(grid, log.results, out / name, config, algo, space, setup, grace, rf)


def _result_log():
    """A Tune callback recording every result in the order the driver (and so ASHA) processed it."""
    tune = _tune()

    class ResultLog(tune.Callback):
        def __init__(self):
            self.results: list[dict[str, Any]] = []

        def on_trial_result(self, iteration, trials, trial, result, **info):
            self.results.append({"trial": trial.trial_id, TIME_ATTR: int(result[TIME_ATTR]),
                                 METRIC: float(result[METRIC])})

    return ResultLog()


def _summarize(grid, results, exp_dir: Path, config, algo, space, setup: TrialSetup, grace, rf) -> dict[str, Any]:
    errors = [r.error for r in grid if r.error is not None]
    if errors:
        raise RuntimeError(f"{len(errors)} trial(s) failed; first: {errors[0]}")
    trials = []
    for r in grid:
        tid = r.metrics.get("trial_id")
        trials.append({
            "trial": tid, "hyperparams": {k: r.config[k] for k in space},
            "reports": sum(1 for x in results if x["trial"] == tid),
            TIME_ATTR: int(r.metrics[TIME_ATTR]), METRIC: float(r.metrics[METRIC]),
            "checkpoint": r.checkpoint.path if r.checkpoint is not None else None, "path": r.path,
        })
    trials.sort(key=lambda t: t["trial"])
    best = max(trials, key=lambda t: (t[TIME_ATTR], t[METRIC]))
    summary = {
        "config": str(config), "algo": algo, "seed": setup.seed, "max_steps": setup.max_steps,
        "grace_steps": grace, "reduction_factor": rf, "steps_per_report": setup.steps_per_report,
        "eval_episodes": setup.eval_episodes, "eval_seed": EVAL_SEED, "metric": METRIC,
        "space": {k: list(v) if isinstance(v, tuple) else v for k, v in space.items()},
        "results": results, "trials": trials, "best": best, "experiment": str(exp_dir),
    }
    atomic_write_json(exp_dir / "tune_summary.json", summary)
    return summary


__all__ = ["EVAL_SEED", "METRIC", "PPO_SPACE", "TIME_ATTR", "TrialSetup", "policy_return", "train_trial",
           "tune_ppo", "tune_space", "write_trial_config"]
