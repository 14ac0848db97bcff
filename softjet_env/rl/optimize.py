"""Optimized open-loop and crank-angle feedback baselines: CMA-ES on the batched simulator.

The yardstick a learned SoftJet-v0 controller is judged against, beside the best constant and
two-speed schedules of :mod:`softjet_env.rl.baselines` (docs/TRAINING.md, "Optimized baselines").
Two families of laws, each a vector of parameters in [-1, 1] (normalized actions):

* ``crank_angle`` (:class:`CrankAngleLaw`): the command is a table of 2K actions, one per
  crank-angle bin (K equal bins of [0, 2 pi)) and cable state (slack, taut), read from the
  observation's sin/cos of the crank angle and its cable flag. The best constant and every
  two-speed schedule are members of the family (all bins equal; one value per cable state);
* ``periodic`` (:class:`PeriodicSchedule`): the command as a function of time only, K
  piecewise-constant segments of a period T, the last parameter mapping [-1, 1] to T in
  [``PERIOD_RANGE_S``] on a log scale.

:func:`optimize` runs CMA-ES (the ``cma`` package) over a law's parameters for any task of
SoftJet-v0 or SoftJet3D-v0 with a scalar episode return (the sum of the task's rewards). On
SoftJet3D-v0 the law drives the crank and the library's heading controller steers the nozzle
(:class:`SteeredLaw`; on ``cruise`` it keeps the nozzle centred). One generation is ONE batch of
``popsize x vehicles`` vehicles (:func:`softjet_env.rl.rollouts.rollout_episodes`), candidate c on
vehicles seeded ``seed + r``, r < ``vehicles`` (with domain randomization each seed draws a
vehicle). Before the search it evaluates a grid of constant speeds (the same batch machinery) and
starts from the best, so the result is never worse than that constant on the same vehicles. The
same seed gives the same result. The result (:class:`OptimizationResult`) holds the best law and
the convergence history; :func:`write_result` writes ``<name>.json`` and ``<name>.png``
atomically, and :func:`load_law` reads the JSON back into a law whose ``predict`` makes it a
policy for :func:`softjet_env.rl.evaluation.evaluate` (``softjet evaluate --policy result.json``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic_files import atomic_savefig, atomic_write_json
from ..envs.tasks import VEHICLE_OBSERVATION
from ..errors import ParameterError
from .heading_controller import HeadingController
from .rollouts import ENV_ID, check_env_id, episode_spec, rollout_episodes

LAWS = ("crank_angle", "periodic")
#: Period range (s) of the periodic schedule; the crank's own period at the top of P3's default
#: range is 2 pi / 20.11 = 0.31 s, at 1 rad/s 6.3 s.
PERIOD_RANGE_S = (0.2, 8.0)
#: SoftJet-v0's observation names: a law's default (result files from before SoftJet3D-v0 laws).
_NAMES_1DOF = tuple(e.name for e in VEHICLE_OBSERVATION)
#: The format tag of the result JSON.
FORMAT = "softjet-optimized-law-1"
#: Largest search :func:`optimize` runs, in simulated vehicle-seconds ((constant_grid + popsize x
#: iterations) x vehicles episodes of episode_seconds): 50,000 episodes of 25 s. A 25-s vehicle
#: episode costs 0.25 s (batches of 64 and more) to 0.7 s (batches of 12) on the 2-core machine,
#: so the bound is 3.5-10 hours (docs/TRAINING.md, "Optimized baselines"); a larger budget is
#: refused before any work.
MAX_VEHICLE_SECONDS = 1_250_000.0
#: Largest batch (popsize x vehicles vehicles simulated together).
MAX_BATCH = 4096


def _rows(params, dim: int, key: str = "params") -> np.ndarray:
    p = np.asarray(params, dtype=np.float64)
    if p.ndim == 1:
        p = p[None, :]
    if p.ndim != 2 or p.shape[1] != dim:
        raise ParameterError(key, f"expected {dim} parameters per law, got shape {np.shape(params)}")
    if not np.all(np.isfinite(p)):
        raise ParameterError(key, "parameters must be finite")
    return np.clip(p, -1.0, 1.0)


class CrankAngleLaw:
    """Normalized crank command from a table: ``params[taut * K + bin(alpha)]``.

    ``params``: (2K,) for one law, or (L, 2K) for L laws, vehicle j using law ``j // repeat``
    (a population evaluated ``repeat`` vehicles per candidate). The crank angle alpha is
    atan2(sin, cos) of the observation's entries (rad, folded into [0, 2 pi)), bin
    ``floor(K alpha / 2 pi)``; slack entries come first. ``observation_names``: the
    environment's observation entries by name (default SoftJet-v0's).
    """

    kind = "crank_angle"

    def __init__(self, params, bins: int, repeat: int = 1, observation_names=None):
        self.bins = _check_int("bins", bins, 1, 360)
        self.table = _rows(params, 2 * self.bins)
        self.repeat = _check_int("repeat", repeat, 1)
        names = list(observation_names or _NAMES_1DOF)
        missing = [k for k in ("sin_crank_angle", "cos_crank_angle", "cable_taut") if k not in names]
        if missing:
            raise ParameterError("observation_names", f"a crank-angle law reads {', '.join(missing)}, which the"
                                 f" observation ({', '.join(names)}) lacks")
        self.columns = {k: names.index(k) for k in ("sin_crank_angle", "cos_crank_angle", "cable_taut")}

    @staticmethod
    def dim(bins: int) -> int:
        return 2 * int(bins)

    @property
    def params(self) -> np.ndarray:
        return self.table[0] if self.table.shape[0] == 1 else self.table

    def actions(self, obs, step: int = 0) -> np.ndarray:
        obs = np.atleast_2d(np.asarray(obs, dtype=np.float64))
        col = self.columns
        alpha = np.mod(np.arctan2(obs[:, col["sin_crank_angle"]], obs[:, col["cos_crank_angle"]]), 2.0 * math.pi)
        b = np.minimum((alpha * self.bins / (2.0 * math.pi)).astype(np.int64), self.bins - 1)
        taut = (obs[:, col["cable_taut"]] > 0.5).astype(np.int64)
        law = _law_index(obs.shape[0], self.table.shape[0], self.repeat)
        return self.table[law, taut * self.bins + b]

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """SB3-style ``(action, state)``: action (n, 1), or (1,) for one observation; float64, the
        values the search evaluated (an SB3 policy's float32 would round them)."""
        single = np.ndim(observation) == 1
        a = self.actions(observation)[:, None]
        return (a[0] if single else a), state

    def describe(self) -> dict[str, Any]:
        return {"law": self.kind, "bins": self.bins, "params": self.params.tolist()}


class PeriodicSchedule:
    """Normalized crank command as a function of time: K piecewise-constant segments of a period.

    ``params``: (K + 1,) or (L, K + 1); the first K are the segments' actions, the last maps to the
    period T (s) = lo (hi / lo)^((p + 1) / 2) over :data:`PERIOD_RANGE_S`. The time is
    ``control_dt`` times the control steps since the episode started: ``predict`` counts its
    calls (one per control step, all vehicles starting together, as in an evaluation); call
    :meth:`reset` (or pass ``episode_start``) at a new episode.
    """

    kind = "periodic"

    def __init__(self, params, bins: int, control_dt: float, repeat: int = 1):
        self.bins = _check_int("bins", bins, 1, 360)
        self.table = _rows(params, self.bins + 1)
        self.control_dt = float(control_dt)
        if not (self.control_dt > 0 and math.isfinite(self.control_dt)):
            raise ParameterError("control_dt", f"must be > 0 s, got {control_dt!r}")
        self.repeat = _check_int("repeat", repeat, 1)
        self._step = 0

    @staticmethod
    def dim(bins: int) -> int:
        return int(bins) + 1

    @property
    def params(self) -> np.ndarray:
        return self.table[0] if self.table.shape[0] == 1 else self.table

    @property
    def periods(self) -> np.ndarray:
        """Period (s) of each law."""
        lo, hi = PERIOD_RANGE_S
        return lo * (hi / lo) ** ((self.table[:, -1] + 1.0) / 2.0)

    def reset(self) -> None:
        self._step = 0

    def actions(self, obs, step: int) -> np.ndarray:
        n = np.atleast_2d(obs).shape[0]
        law = _law_index(n, self.table.shape[0], self.repeat)
        phase = np.mod(step * self.control_dt / self.periods, 1.0)
        seg = np.minimum((phase * self.bins).astype(np.int64), self.bins - 1)
        return self.table[law, seg[law]]

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        if episode_start is not None and np.any(episode_start):
            self._step = 0
        single = np.ndim(observation) == 1
        a = self.actions(np.atleast_2d(observation), self._step)[:, None]
        self._step += 1
        return (a[0] if single else a), state

    def describe(self) -> dict[str, Any]:
        return {"law": self.kind, "bins": self.bins, "params": self.params.tolist(),
                "period_s": self.periods.tolist() if self.table.shape[0] > 1 else float(self.periods[0]),
                "control_dt_s": self.control_dt}


def _law_index(n: int, n_laws: int, repeat: int) -> np.ndarray:
    if n_laws == 1:
        return np.zeros(n, dtype=np.int64)
    if n != n_laws * repeat:
        raise ParameterError("params", f"{n_laws} laws x {repeat} vehicles each do not match {n} observations")
    return np.arange(n) // repeat


def _check_int(key: str, value, low: int, high: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low or (
            high is not None and value > high):
        rng = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise ParameterError(key, f"must be an integer {rng}, got {value!r}")
    return int(value)


class SteeredLaw:
    """A crank law on SoftJet3D-v0: the law's crank action, the heading controller's nozzle actions
    (:class:`~softjet_env.rl.heading_controller.HeadingController` of the observation's names).
    ``actions`` and ``predict`` return (n, 3)."""

    def __init__(self, law, observation_names):
        self.law = law
        self.kind = law.kind
        self.steering = HeadingController(observation_names)

    @property
    def params(self) -> np.ndarray:
        return self.law.params

    def reset(self) -> None:
        if hasattr(self.law, "reset"):
            self.law.reset()

    def actions(self, obs, step: int = 0) -> np.ndarray:
        obs = np.atleast_2d(np.asarray(obs, dtype=np.float64))
        a = np.asarray(self.steering(obs), dtype=np.float64)
        a[:, 0] = self.law.actions(obs, step)
        return a

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        single = np.ndim(observation) == 1
        crank, _ = self.law.predict(np.atleast_2d(observation), state, episode_start, deterministic)
        a = np.asarray(self.steering(np.atleast_2d(observation)), dtype=np.float64)
        a[:, 0] = np.asarray(crank).reshape(-1)
        return (a[0] if single else a), state

    def describe(self) -> dict[str, Any]:
        return {**self.law.describe(), "steering": "heading_controller"}


def make_law(law: str, params, bins: int, *, control_dt: float = 0.05, repeat: int = 1, env_id: str = ENV_ID,
             observation_names=None):
    """A :class:`CrankAngleLaw` or :class:`PeriodicSchedule` by name; on SoftJet3D-v0 (``env_id``)
    wrapped in a :class:`SteeredLaw` over ``observation_names`` (the environment's)."""
    if law == "crank_angle":
        out = CrankAngleLaw(params, bins, repeat=repeat, observation_names=observation_names)
    elif law == "periodic":
        out = PeriodicSchedule(params, bins, control_dt, repeat=repeat)
    else:
        raise ParameterError("law", f"unknown law {law!r}; allowed: {', '.join(LAWS)}")
    return out if check_env_id(env_id) == ENV_ID else SteeredLaw(out, observation_names)


def law_dim(law: str, bins: int) -> int:
    if law not in LAWS:
        raise ParameterError("law", f"unknown law {law!r}; allowed: {', '.join(LAWS)}")
    return CrankAngleLaw.dim(bins) if law == "crank_angle" else PeriodicSchedule.dim(bins)


class _Controller:
    """A law over a population as a rollout controller (``controller(obs, info)``), counting steps."""

    def __init__(self, law):
        self.law = law
        self.step = 0

    def __call__(self, obs, info):
        a = self.law.actions(obs, self.step)
        self.step += 1
        return a


@dataclasses.dataclass
class OptimizationResult:
    """The best law found and the search's history (JSON-ready through :meth:`to_dict`)."""

    law: Any
    best_return: float
    best_distance_m: float
    constant: dict[str, Any]
    history: list[dict[str, float]]
    settings: dict[str, Any]
    wall_time_s: float

    def to_dict(self) -> dict[str, Any]:
        return {"format": FORMAT, "env_id": self.settings["env_id"], **self.law.describe(), "best_return": self.best_return,
                "best_distance_m": self.best_distance_m, "constant": self.constant,
                "ratio_to_best_constant_return": _ratio(self.best_return, self.constant["best_return"]),
                "history": self.history, "settings": self.settings, "env_kwargs": self.settings["env_kwargs"],
                "wall_time_s": self.wall_time_s}


def _ratio(a: float, b: float) -> float | None:
    return float(a / b) if b > 0 else None


def distance_of(res: dict[str, Any]) -> np.ndarray:
    """The distance each vehicle swam in a :func:`~softjet_env.rl.rollouts.rollout_episodes` result
    (m): SoftJet-v0's x(T) - x(0), SoftJet3D-v0's straight-line displacement |p(T) - p(0)|."""
    start, final = res["start"], res["final"]
    if "x_position" in final:
        return np.asarray(final["x_position"], float) - np.asarray(start["x_position"], float)
    return np.linalg.norm(np.asarray(final["position"], float) - np.asarray(start["position"], float), axis=1)


def _evaluate(law_name, params, bins, spec, kw, seed, vehicles) -> tuple[np.ndarray, np.ndarray]:
    """Mean episode return and distance per candidate (rows of ``params``), one batch."""
    p = np.atleast_2d(params)
    law = make_law(law_name, p, bins, control_dt=spec.control_dt, repeat=vehicles, env_id=spec.env_id,
                   observation_names=spec.observation_names)
    seeds = np.tile(seed + np.arange(vehicles), p.shape[0])
    res = rollout_episodes(_Controller(law), p.shape[0] * vehicles, env_id=spec.env_id, env_kwargs=kw, seeds=seeds)
    ret = res["return"].reshape(p.shape[0], vehicles).mean(axis=1)
    dist = distance_of(res).reshape(p.shape[0], vehicles).mean(axis=1)
    if not np.all(np.isfinite(ret)):
        raise RuntimeError("a candidate's episode return is not finite")
    return ret, dist


def budget_episodes(popsize: int, iterations: int, vehicles: int, constant_grid: int) -> int:
    """Vehicle episodes a search simulates: (constant_grid + popsize x iterations) x vehicles."""
    return (int(constant_grid) + int(popsize) * int(iterations)) * int(vehicles)


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def optimize(task: str = "cruise", *, env_id: str = ENV_ID, law: str = "crank_angle", bins: int = 12, popsize: int = 12,
             iterations: int = 20, sigma0: float = 0.3, vehicles: int = 1, constant_grid: int = 11,
             seed: int = 0, prototype="prototype3", env_kwargs: dict[str, Any] | None = None,
             progress_bar: bool = True, log=None) -> OptimizationResult:
    """CMA-ES over a crank law for the mean episode return of a task of ``env_id`` (maximized).

    ``bins`` K (crank-angle bins per cable state, or segments of the period); ``popsize``
    candidates per generation, each on ``vehicles`` vehicles (seeds ``seed + r``); ``iterations``
    generations; ``sigma0`` the initial step size in normalized-action units; ``constant_grid``
    constant speeds evaluated first, the best of which is the start point (and the timed probe
    of the time estimate). ``env_kwargs`` are
    the environment's options (``episode_seconds``, ``domain_randomization``, ...; unknown names are
    refused by the environment's config). The budget, :func:`budget_episodes`, is bounded by
    :data:`MAX_VEHICLE_SECONDS`; ``log`` (if given) is told it, and the time it will take as timed on the
    constant grid.
    """
    import cma

    t0 = time.perf_counter()
    dim = law_dim(law, _check_int("bins", bins, 1, 360))
    popsize = _check_int("popsize", popsize, 2)
    iterations = _check_int("iterations", iterations, 1)
    vehicles = _check_int("vehicles", vehicles, 1)
    constant_grid = _check_int("constant_grid", constant_grid, 2)
    seed = _check_int("seed", seed, 0, 2**31 - 2)
    if isinstance(sigma0, bool) or not isinstance(sigma0, (int, float)) or not 0 < sigma0 <= 2:
        raise ParameterError("sigma0", f"must be a step size in (0, 2] (normalized action units), got {sigma0!r}")
    if env_kwargs is not None and not isinstance(env_kwargs, dict):
        raise ParameterError("env_kwargs", f"expected a mapping of {env_id} options, got {env_kwargs!r}")
    episodes = budget_episodes(popsize, iterations, vehicles, constant_grid)
    if popsize * vehicles > MAX_BATCH:
        raise ParameterError("popsize", f"popsize x vehicles = {popsize * vehicles} vehicles in one batch; at most"
                             f" {MAX_BATCH}")
    kw = {**(env_kwargs or {}), "task": task, "prototype": prototype}
    spec = episode_spec(kw, check_env_id(env_id))  # validates the task and every option
    if episodes * spec.episode_seconds > MAX_VEHICLE_SECONDS:
        raise ParameterError("iterations", f"the budget is {episodes:,} vehicle episodes ((constant_grid + popsize x"
                             f" iterations) x vehicles) of {spec.episode_seconds:g} s = {episodes * spec.episode_seconds:.3g}"
                             f" simulated s; at most {MAX_VEHICLE_SECONDS:.3g} s (50,000 25-s episodes, 3.5-10 h on 2"
                             " cores)")
    if log is not None:
        log(f"budget: {episodes:,} vehicle episodes of {spec.episode_seconds:g} s ({constant_grid} constant"
            f" speeds, then {iterations} generations of {popsize} candidates) x {vehicles} vehicle(s)")
    t_probe = time.perf_counter()

    # The constant grid: one law per speed with every parameter (the period's too) equal.
    levels = np.linspace(-1.0, 1.0, constant_grid)
    c_ret, c_dist = _evaluate(law, np.repeat(levels[:, None], dim, axis=1), bins, spec, kw, seed, vehicles)
    if log is not None:
        # the constant grid is the probe: a batch costs about its vehicles' share of this time
        dt = time.perf_counter() - t_probe
        per_gen = dt * popsize / constant_grid
        log(f"the constant grid took {dt:.1f} s; the {iterations} generations will take about"
            f" {_duration(per_gen * iterations)}")
    ic = int(np.argmax(c_ret))
    lo, hi = spec.crank_speed_range
    constant = {"speeds_rad_s": (lo + (levels + 1.0) * (hi - lo) / 2.0).tolist(), "returns": c_ret.tolist(),
                "distances_m": c_dist.tolist(), "best_speed_rad_s": float(lo + (levels[ic] + 1.0) * (hi - lo) / 2.0),
                "best_return": float(c_ret[ic]), "best_distance_m": float(c_dist[ic])}
    best_x = np.full(dim, levels[ic])
    best_r, best_d = float(c_ret[ic]), float(c_dist[ic])
    evaluations = constant_grid
    history = [{"generation": 0, "evaluations": evaluations, "best_so_far": best_r, "generation_best": best_r,
                "generation_mean": float(np.mean(c_ret)), "sigma": float(sigma0)}]

    # cma treats seed 0 as "from the clock": shift by one so that every seed is reproducible.
    es = cma.CMAEvolutionStrategy(best_x.tolist(), float(sigma0),
                                  {"popsize": popsize, "seed": seed + 1, "bounds": [-1.0, 1.0],
                                   "verbose": -9, "maxiter": iterations, "tolfun": 0.0, "tolx": 0.0,
                                   "tolflatfitness": iterations + 1})
    bar = None
    if progress_bar:
        from tqdm.auto import tqdm

        bar = tqdm(total=iterations, desc=f"optimize {law} on {task}", unit="gen")
    try:
        for g in range(1, iterations + 1):
            xs = np.asarray(es.ask(), dtype=np.float64)
            ret, dist = _evaluate(law, xs, bins, spec, kw, seed, vehicles)
            es.tell(list(xs), (-ret).tolist())
            evaluations += popsize
            k = int(np.argmax(ret))
            if ret[k] > best_r:
                best_r, best_d, best_x = float(ret[k]), float(dist[k]), np.clip(xs[k], -1.0, 1.0)
            history.append({"generation": g, "evaluations": evaluations, "best_so_far": best_r,
                            "generation_best": float(ret[k]), "generation_mean": float(np.mean(ret)),
                            "sigma": float(es.sigma)})
            if bar is not None:
                bar.update(1)
                bar.set_postfix(best=f"{best_r:.4g}")
    finally:
        if bar is not None:
            bar.close()
    settings = {"env_id": env_id, "task": task, "law": law, "bins": int(bins), "popsize": popsize, "iterations": iterations,
                "sigma0": float(sigma0), "vehicles": vehicles, "constant_grid": constant_grid, "seed": seed,
                "prototype": str(prototype), "env_kwargs": {**(env_kwargs or {}), "task": task},
                "episode_seconds": spec.episode_seconds, "control_dt_s": spec.control_dt,
                "crank_speed_range_rad_s": [lo, hi], "observation_names": list(spec.observation_names),
                "cma_version": cma.__version__}
    best_law = make_law(law, best_x, bins, control_dt=spec.control_dt, env_id=env_id,
                        observation_names=spec.observation_names)
    return OptimizationResult(best_law, best_r, best_d, constant, history, settings,
                              time.perf_counter() - t0)


def write_result(result: OptimizationResult, out_dir: str | os.PathLike, *, name: str | None = None,
                 plots: bool = True) -> list[Path]:
    """``<out_dir>/<name>.json`` (the law and history) and ``<name>.png`` (convergence), atomically."""
    s = result.settings
    stem = name or f"optimized_{s['law']}_{s['task']}"
    out = Path(out_dir)
    written = []
    if plots:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        h = result.history
        ev = [r["evaluations"] for r in h]
        fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
        ax.plot(ev, [r["best_so_far"] for r in h], "o-", label="best so far")
        ax.plot(ev, [r["generation_mean"] for r in h], ".--", label="generation mean")
        ax.axhline(result.constant["best_return"], color="k", lw=0.8,
                   label=f"best constant ({result.constant['best_speed_rad_s']:.2f} rad/s)")
        ax.set_xlabel("candidate evaluations")
        ax.set_ylabel("mean episode return")
        ax.set_title(f"CMA-ES, {s['law']} law (K = {s['bins']}), {s['env_id']} task {s['task']}, seed {s['seed']}")
        ax.legend()
        written.append(atomic_savefig(fig, out / f"{stem}.png", dpi=110))
        plt.close(fig)
    written.append(atomic_write_json(out / f"{stem}.json", result.to_dict()))
    return written


def is_law_file(path: str | os.PathLike) -> bool:
    """Whether ``path`` is a result JSON of :func:`write_result`."""
    p = Path(path)
    if p.suffix != ".json" or not p.is_file():
        return False
    try:
        return json.loads(p.read_text(encoding="utf-8")).get("format") == FORMAT
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, AttributeError):
        return False


def load_law(path: str | os.PathLike):
    """The optimized law of a result JSON, as a policy (``predict``)."""
    p = Path(path)
    try:
        d = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ParameterError("policy", f"cannot read the optimized law {p}: {exc}") from None
    if not isinstance(d, dict) or d.get("format") != FORMAT:
        raise ParameterError("policy", f"{p} is not a result of softjet optimize (format {FORMAT!r})")
    settings = d["settings"]
    return make_law(d["law"], d["params"], int(d["bins"]), control_dt=float(settings["control_dt_s"]),
                    env_id=d.get("env_id", ENV_ID), observation_names=settings.get("observation_names"))


def law_env_kwargs(path: str | os.PathLike) -> dict[str, Any]:
    """The environment options an optimized law was found under (its result JSON's env_kwargs)."""
    d = json.loads(Path(path).read_text(encoding="utf-8"))
    return dict(d["env_kwargs"])


def law_env_id(path: str | os.PathLike) -> str:
    """The environment an optimized law was found on (SoftJet-v0 for files from before SoftJet3D-v0)."""
    d = json.loads(Path(path).read_text(encoding="utf-8"))
    return str(d.get("env_id") or ENV_ID)


__all__ = ["FORMAT", "LAWS", "MAX_BATCH", "MAX_VEHICLE_SECONDS", "PERIOD_RANGE_S", "CrankAngleLaw", "OptimizationResult", "PeriodicSchedule",
           "SteeredLaw", "budget_episodes", "distance_of", "is_law_file", "law_dim", "law_env_id", "law_env_kwargs",
           "load_law", "make_law", "optimize", "write_result"]
