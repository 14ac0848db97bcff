"""Training curves: periodic deterministic validation of a policy during training, the best model,
and the aggregation of several seeds' curves (docs/TRAINING.md, "Training curves and the best model").

During ``softjet train`` a callback (:func:`make_curve_callback`) evaluates the current policy every
``eval_freq`` environment steps, deterministically, on ``eval_episodes`` validation vehicles, one
episode each, vehicle k seeded ``VALIDATION_SEED + k`` (20000 + k: disjoint from the held-out test
seeds 10000-10099 of docs/TRAINING.md and from the training vehicles' seed + i). The evaluation
runs on its own vector environment built by the same function as the training one
(``make_training_env``), so every wrapper of the training stack (VecMonitor, a residual-policy
wrapper, VecNormalize) is applied the same way; the training VecNormalize's observation statistics
are copied into it before each evaluation and never updated there (``training=False``), and its
rewards are the raw ones (``norm_reward=False``). Each evaluation appends one entry to
``<run>/curve.json`` (atomically) and, when its mean return is the best so far, saves
``best_model.zip`` + ``best_model_vecnormalize.pkl`` + ``best_model_run_info.json`` (which
:func:`~softjet_env.rl.policies.load_policy` and ``softjet evaluate`` find).

An evaluation happens at the start of a collection (SB3's ``on_rollout_start``), when the policy
has been updated on all the steps counted so far, and once more at the end of training, so the
last entry is the policy saved as ``model.zip``.

:func:`aggregate_curves` interpolates several runs' curves onto common timesteps and takes the mean,
standard deviation, minimum and maximum over the runs; :func:`write_curves` writes them as
``<name>.json`` and ``<name>.png``. Nothing here imports stable-baselines3 at module level.
"""

from __future__ import annotations

import copy
import json
import math
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic_files import atomic_savefig, atomic_write, atomic_write_json
from ..errors import ParameterError
from .policies import save_model_atomic

CURVE_FILE = "curve.json"
BEST_MODEL = "best_model.zip"
BEST_VECNORMALIZE = "best_model_vecnormalize.pkl"
BEST_RUN_INFO = "best_model_run_info.json"
#: Vehicle k of a validation evaluation is seeded VALIDATION_SEED + k.
VALIDATION_SEED = 20000
DEFAULT_EVAL_EPISODES = 8
#: Evaluations over a run by default (eval_freq = total / this, at least one collection).
DEFAULT_EVALUATIONS = 20
#: Config keys read by ``softjet train`` for the curve (not algorithm arguments).
CURVE_KEYS = ("eval_freq", "eval_episodes")
FORMAT = "softjet-curve-1"


# -- settings -----------------------------------------------------------------------------------------

def default_eval_freq(total_timesteps: int, rollout_steps: int) -> int:
    """Environment steps between evaluations by default: a twentieth of the run, at least one
    collection (evaluations happen only between collections)."""
    return max(int(math.ceil(int(total_timesteps) / DEFAULT_EVALUATIONS)), int(rollout_steps))


def _as_int(key: str, value, lo: int) -> int:
    if isinstance(value, bool) or value is None:
        raise ParameterError(key, f"must be an integer >= {lo}, got {value!r}")
    try:
        f = float(value)
    except (TypeError, ValueError):
        raise ParameterError(key, f"must be an integer >= {lo}, got {value!r}") from None
    if not math.isfinite(f) or f != int(f) or f < lo:
        raise ParameterError(key, f"must be an integer >= {lo}, got {value!r}")
    return int(f)


def resolve_eval_settings(eval_freq, eval_episodes, config: dict[str, Any], total_timesteps: int,
                          rollout_steps: int) -> tuple[int, int]:
    """(eval_freq, eval_episodes): the arguments, else the config's keys, else the defaults.

    ``eval_freq`` 0 turns the curve off; otherwise it is environment steps (summed over the
    training vehicles) between evaluations."""
    src_f = "eval_freq" if eval_freq is not None else "config eval_freq"
    src_e = "eval_episodes" if eval_episodes is not None else "config eval_episodes"
    freq = eval_freq if eval_freq is not None else config.get("eval_freq")
    episodes = eval_episodes if eval_episodes is not None else config.get("eval_episodes", DEFAULT_EVAL_EPISODES)
    freq = default_eval_freq(total_timesteps, rollout_steps) if freq is None else _as_int(src_f, freq, 0)
    return freq, _as_int(src_e, episodes, 1)


# -- one evaluation --------------------------------------------------------------------------------------

def wrapper_chain(venv) -> list[str]:
    """The class names of a VecEnv stack, outermost first (to check two stacks are built alike)."""
    names = []
    while venv is not None:
        names.append(type(venv).__name__)
        venv = getattr(venv, "venv", None)
    return names


def _vecnormalize(venv):
    from stable_baselines3.common.vec_env import VecNormalize

    while venv is not None:
        if isinstance(venv, VecNormalize):
            return venv
        venv = getattr(venv, "venv", None)
    return None


def freeze_normalization(eval_env, train_env) -> None:
    """Copy the training VecNormalize's observation statistics into the evaluation stack's, which
    then neither updates them nor normalizes rewards."""
    vn_eval, vn_train = _vecnormalize(eval_env), _vecnormalize(train_env)
    if vn_eval is None:
        return
    vn_eval.training = False
    vn_eval.norm_reward = False
    if vn_train is not None:
        vn_eval.obs_rms = copy.deepcopy(vn_train.obs_rms)
        vn_eval.norm_obs = vn_train.norm_obs
        vn_eval.clip_obs = vn_train.clip_obs
        vn_eval.epsilon = vn_train.epsilon


def evaluate_on(model, eval_env, *, seed: int = VALIDATION_SEED) -> dict[str, np.ndarray]:
    """One deterministic episode on each vehicle of an SB3 VecEnv stack, vehicle k seeded seed + k.

    Returns ``return`` (n,) (the sum of the raw rewards until the vehicle's first episode ends)
    and ``steps`` (n,). SB3's VecEnv restarts a finished vehicle in the step its episode ends; its
    later rewards are masked out (as :func:`softjet_env.rl.returns.episode_returns` does).
    """
    n = int(eval_env.num_envs)
    eval_env.seed(int(seed))
    obs = eval_env.reset()
    ret = np.zeros(n)
    steps = np.zeros(n, dtype=np.int64)
    alive = np.ones(n, dtype=bool)
    while alive.any():
        action, _ = model.predict(obs, deterministic=True)
        obs, reward, done, _ = eval_env.step(action)
        ret += np.where(alive, np.asarray(reward, dtype=np.float64), 0.0)
        steps += alive
        alive &= ~np.asarray(done, dtype=bool)
    return {"return": ret, "steps": steps}


# -- the callback ------------------------------------------------------------------------------------------

def read_curve_file(path: str | os.PathLike) -> dict[str, Any]:
    """Read a ``curve.json`` (a file or a run folder), checking its shape; ParameterError if it is
    missing or malformed."""
    p = Path(path)
    f = p / CURVE_FILE if p.is_dir() else p
    if not f.is_file():
        what = f"{p} has no {CURVE_FILE}" if p.is_dir() else f"no such file: {f}"
        raise ParameterError("run_dir", f"{what} (train with --eval-freq above 0 to write one)")
    try:
        data = json.loads(f.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ParameterError("run_dir", f"{f} is not a readable curve file: {exc}") from None
    entries = data.get("entries") if isinstance(data, dict) else None
    if not isinstance(entries, list) or not entries:
        raise ParameterError("run_dir", f"{f} has no evaluations (an 'entries' list is required)")
    prev = -math.inf
    for i, e in enumerate(entries):
        if not isinstance(e, dict):
            raise ParameterError("run_dir", f"{f}: entries[{i}] is not a table")
        for k in ("timesteps", "return_mean"):
            v = e.get(k)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ParameterError("run_dir", f"{f}: entries[{i}].{k} must be a finite number, got {v!r}")
        if e["timesteps"] <= prev:
            raise ParameterError("run_dir", f"{f}: entries[{i}].timesteps {e['timesteps']!r} does not follow"
                                 f" {prev!r} (timesteps must increase)")
        prev = e["timesteps"]
    data["path"] = str(f)
    return data


def make_curve_callback(eval_env, train_env, *, eval_freq: int, run_dir, run_info: dict[str, Any],
                        t0: float | None = None, prev_wall_s: float = 0.0, resume: bool = False,
                        seed: int = VALIDATION_SEED, verbose: int = 0):
    """The SB3 callback that writes ``<run_dir>/curve.json`` and keeps the best model (module docstring).

    ``eval_env``: the evaluation stack (one vehicle per validation episode) built like ``train_env``
    (the same wrappers, checked); ``run_info``: ``algo``, ``env_id``, ``env_kwargs``, ``seed`` (into
    the curve file and the best model's run information). ``t0`` (``time.perf_counter``) and
    ``prev_wall_s`` date the entries in training wall time (cumulative over resumes). With
    ``resume`` an existing curve keeps its entries before the resumed step count and its best model.
    """
    from stable_baselines3.common.callbacks import BaseCallback

    if wrapper_chain(eval_env) != wrapper_chain(train_env):
        raise RuntimeError(f"the evaluation environment {wrapper_chain(eval_env)} is not built like the"
                           f" training one {wrapper_chain(train_env)}")
    eval_freq = int(eval_freq)
    if eval_freq < 1:
        raise ParameterError("eval_freq", f"must be >= 1 step for a curve, got {eval_freq!r}")
    run_dir = Path(run_dir)
    n = int(eval_env.num_envs)

    class CurveCallback(BaseCallback):
        def __init__(self):
            super().__init__(verbose)
            self.entries: list[dict[str, Any]] = []
            self.best: dict[str, Any] | None = None
            self.eval_wall_total_s = 0.0
            self._next = 0
            self.t0 = t0

        def _on_training_start(self) -> None:
            # (model.num_timesteps: the callback's own counter is only updated in on_step)
            if self.t0 is None:
                self.t0 = time.perf_counter()
            start = int(self.model.num_timesteps)
            if resume and (run_dir / CURVE_FILE).is_file():
                try:
                    old = read_curve_file(run_dir / CURVE_FILE)
                except ParameterError:
                    old = {"entries": []}
                self.entries = [e for e in old["entries"] if e["timesteps"] < start]
                best = old.get("best")
                if isinstance(best, dict) and (run_dir / BEST_MODEL).is_file():
                    self.best = best
                self.eval_wall_total_s = float(old.get("eval_wall_time_total_s", 0.0))
            self._next = start  # the policy we start from is the first point

        def _on_step(self) -> bool:
            return True

        def _on_rollout_start(self) -> None:
            steps = int(self.model.num_timesteps)
            if steps >= self._next:
                self.evaluate_now()
                self._next = (steps // eval_freq + 1) * eval_freq

        def _on_training_end(self) -> None:
            if not self.entries or self.entries[-1]["timesteps"] < self.model.num_timesteps:
                self.evaluate_now()

        def evaluate_now(self) -> dict[str, Any]:
            wall = prev_wall_s + time.perf_counter() - self.t0
            t_eval = time.perf_counter()
            freeze_normalization(eval_env, self.training_env)
            res = evaluate_on(self.model, eval_env, seed=seed)
            r = res["return"]
            eval_s = time.perf_counter() - t_eval
            self.eval_wall_total_s += eval_s
            entry = {"timesteps": int(self.model.num_timesteps), "wall_time_s": wall, "eval_wall_time_s": eval_s,
                     "return_mean": float(r.mean()), "return_std": float(r.std()),
                     "return_min": float(r.min()), "return_max": float(r.max()),
                     "returns": [float(x) for x in r], "episode_steps": [int(s) for s in res["steps"]]}
            if not all(math.isfinite(x) for x in entry["returns"]):
                raise RuntimeError(f"a validation return is not finite at {entry['timesteps']} steps")
            self.entries.append(entry)
            if self.best is None or entry["return_mean"] > self.best["return_mean"]:
                self.save_best(entry)
            self.write()
            if self.verbose:
                print(f"validation at {entry['timesteps']} steps: {entry['return_mean']:.4g}"
                      f" +- {entry['return_std']:.3g} ({eval_s:.1f} s)")
            return entry

        def save_best(self, entry: dict[str, Any]) -> None:
            # statistics and run information first: a visible best_model.zip always has them beside it
            vn = self.model.get_vec_normalize_env()
            if vn is not None:
                atomic_write(run_dir / BEST_VECNORMALIZE, lambda tmp: vn.save(tmp))
            else:
                (run_dir / BEST_VECNORMALIZE).unlink(missing_ok=True)
            info = {**run_info, "num_timesteps": entry["timesteps"], "validation_return_mean": entry["return_mean"],
                    "validation_seeds": [seed + k for k in range(n)], "best_of": CURVE_FILE}
            atomic_write_json(run_dir / BEST_RUN_INFO, info)
            save_model_atomic(self.model, run_dir / BEST_MODEL, run_info=info)
            self.best = {"timesteps": entry["timesteps"], "return_mean": entry["return_mean"], "model": BEST_MODEL}

        def write(self) -> None:
            atomic_write_json(run_dir / CURVE_FILE, {
                "format": FORMAT, **{k: run_info.get(k) for k in ("algo", "env_id", "env_kwargs", "seed")},
                "eval_freq": eval_freq, "eval_episodes": n, "deterministic": True,
                "validation_seeds": [seed + k for k in range(n)],
                "eval_wall_time_total_s": self.eval_wall_total_s,
                "best": self.best, "entries": self.entries})

    return CurveCallback()


# -- aggregation over runs ------------------------------------------------------------------------------------

def _stats(y: np.ndarray, axis=0) -> dict[str, Any]:
    return {"mean": np.mean(y, axis=axis), "std": np.std(y, axis=axis), "min": np.min(y, axis=axis),
            "max": np.max(y, axis=axis)}


def aggregate_curves(curves) -> dict[str, Any]:
    """Mean, standard deviation (over runs, ddof 0), minimum and maximum of several runs' validation
    mean returns on common timesteps.

    ``curves``: run folders, curve files, or dicts as :func:`read_curve_file` returns. The common
    timesteps are the union of the runs' timesteps within the range all runs cover (the latest first
    point to the earliest last point); each run is interpolated linearly onto them. Also the
    statistics over runs of each run's final and best validation mean.
    """
    runs = [c if isinstance(c, dict) else read_curve_file(c) for c in curves]
    if not runs:
        raise ParameterError("run_dir", "give at least one run folder or curve file")
    ts = [np.array([e["timesteps"] for e in r["entries"]], dtype=np.float64) for r in runs]
    ys = [np.array([e["return_mean"] for e in r["entries"]], dtype=np.float64) for r in runs]
    lo, hi = max(t[0] for t in ts), min(t[-1] for t in ts)
    if lo > hi:
        spans = ", ".join(f"{r.get('path', i)}: {t[0]:g}-{t[-1]:g}" for i, (r, t) in enumerate(zip(runs, ts, strict=True)))
        raise ParameterError("run_dir", f"the curves share no timesteps ({spans})")
    grid = np.unique(np.concatenate(ts))
    grid = grid[(grid >= lo) & (grid <= hi)]
    per_run = np.array([np.interp(grid, t, y) for t, y in zip(ts, ys, strict=True)])
    final = np.array([y[-1] for y in ys])
    best_i = [int(np.argmax(y)) for y in ys]
    best = np.array([y[i] for y, i in zip(ys, best_i, strict=True)])
    return {
        "timesteps": grid, **_stats(per_run), "per_run": per_run,
        "runs": [{"path": r.get("path"), "seed": r.get("seed"), "algo": r.get("algo"), "env_id": r.get("env_id"),
                  "timesteps": t, "return_mean": y, "final_return_mean": float(y[-1]),
                  "best_return_mean": float(y[i]), "best_timesteps": int(t[i])}
                 for r, t, y, i in zip(runs, ts, ys, best_i, strict=True)],
        "final": {k: float(v) for k, v in _stats(final).items()},
        "best": {k: float(v) for k, v in _stats(best).items()},
        "n_runs": len(runs),
    }


def parse_baselines(items) -> dict[str, float]:
    """``LABEL=VALUE`` pairs -> {label: value} (a finite return)."""
    out: dict[str, float] = {}
    for item in items or []:
        label, sep, value = str(item).rpartition("=")
        if not sep or not label.strip():
            raise ParameterError("baseline", f"expected LABEL=VALUE, got {item!r}")
        try:
            v = float(value)
        except ValueError:
            raise ParameterError("baseline", f"{label.strip()!r}: the value {value!r} is not a number") from None
        if not math.isfinite(v):
            raise ParameterError("baseline", f"{label.strip()!r}: the value {value!r} is not finite")
        out[label.strip()] = v
    return out


def plot_curves(agg: dict[str, Any], baselines: dict[str, float] | None = None, title: str | None = None):
    """The figure: each run's validation mean (thin), the mean over runs, the min-max band, baselines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.0, 4.2))
    for i, r in enumerate(agg["runs"]):
        label = f"seed {r['seed']}" if r.get("seed") is not None else f"run {i + 1}"
        ax.plot(r["timesteps"], r["return_mean"], lw=0.8, alpha=0.6, label=label)
    ax.fill_between(agg["timesteps"], agg["min"], agg["max"], color="k", alpha=0.12, lw=0, label="min-max over runs")
    ax.plot(agg["timesteps"], agg["mean"], color="k", lw=2.0, label=f"mean of {agg['n_runs']} runs")
    styles = ["--", ":", "-.", (0, (5, 1, 1, 1))]
    for j, (label, value) in enumerate((baselines or {}).items()):
        ax.axhline(value, color=f"C{(j + 5) % 10}", ls=styles[j % len(styles)], lw=1.2, label=f"{label}: {value:.4g}")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("validation return (deterministic, mean over vehicles)")
    if title:
        ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    return fig


def curves_report(agg: dict[str, Any], baselines: dict[str, float] | None = None) -> dict[str, Any]:
    """The JSON-ready aggregate (arrays as lists), with the baselines and each final mean's ratio to them."""
    def lst(a):
        return np.asarray(a).tolist()

    out = {"n_runs": agg["n_runs"], "timesteps": lst(agg["timesteps"]),
           **{k: lst(agg[k]) for k in ("mean", "std", "min", "max")}, "per_run": lst(agg["per_run"]),
           "final": agg["final"], "best": agg["best"],
           "runs": [{**{k: r[k] for k in ("path", "seed", "algo", "env_id", "final_return_mean",
                                          "best_return_mean", "best_timesteps")},
                     "timesteps": lst(r["timesteps"]), "return_mean": lst(r["return_mean"])} for r in agg["runs"]],
           "std_ddof": 0, "interpolation": "linear, on the union of the runs' timesteps within their common range"}
    if baselines:
        out["baselines"] = dict(baselines)
        out["final_mean_over_baseline"] = {k: out["final"]["mean"] / v for k, v in baselines.items() if v != 0}
    return out


def write_curves(agg: dict[str, Any], out: str | os.PathLike, name: str = "curves", *,
                 baselines: dict[str, float] | None = None, plots: bool = True) -> list[Path]:
    """Write ``<out>/<name>.json`` (and ``<name>.png``), atomically; returns the paths."""
    if not name or Path(name).name != name:
        raise ParameterError("name", f"must be a plain file stem, got {name!r}")
    out = Path(out)
    report = curves_report(agg, baselines)
    written = [atomic_write_json(out / f"{name}.json", report)]
    if plots:
        import matplotlib.pyplot as plt

        fig = plot_curves(agg, baselines, title=name)
        try:
            written.append(atomic_savefig(fig, out / f"{name}.png", dpi=120))
        finally:
            plt.close(fig)
    return written


__all__ = ["BEST_MODEL", "CURVE_FILE", "CURVE_KEYS", "VALIDATION_SEED", "aggregate_curves", "curves_report",
           "default_eval_freq", "evaluate_on", "freeze_normalization", "make_curve_callback", "parse_baselines",
           "plot_curves", "read_curve_file", "resolve_eval_settings", "write_curves"]
