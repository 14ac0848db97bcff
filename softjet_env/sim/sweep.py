"""Design sweeps: many open-loop runs of the batched simulator, in-process or on a Ray cluster.

A sweep spec (TOML, units in the key names) names the prototypes, a full-factorial ``[grid]`` and
optionally ``[sample]`` points (uniform random or scrambled Sobol, seeded) over prototype
coefficients, run options and the crank drive, plus the run length and the metrics::

    description = "P3: pulse rate x inflation coefficient"
    prototypes = ["prototype3-calibrated"]

    [run]
    duration_s = 25.0               # the paper's run length
    physics_dt_s = 0.001
    motor_time_constant_s = 0.05
    metrics = ["mean_speed", "final_distance", "pulse_rate", "idle_fraction"]

    [grid]                          # a number, a list, {start, stop, step} (stop included) or {start, stop, num}
    pulse_rate_pps = {start = 0.5, stop = 3.0, step = 0.5}
    "shell.inflation_coefficient_cm_per_s2" = [30.0, 40.0, 50.0]

    [sample]                        # optional; its points are crossed with the grid's
    method = "sobol"                # or "random"
    n = 16
    seed = 0
    [sample.ranges]
    "hull.drag_coefficient" = [0.5, 1.5]

Swept keys: the prototype file's dotted keys (``shell.stretch_coefficient``,
``jet.nozzle_area_mm2``, ``hull.mass_g`` ..., see :data:`PROTOTYPE_KEYS`), the run options
``motor_time_constant_s`` and ``physics_dt_s``, and the drive: exactly one of ``pulse_rate_pps``
(converted per run to the free crank speed of the run's C_tau, ``Prototype.omega_for_pulse_rate``)
or ``crank_speed_rad_per_s``. Every run starts from rest with an unstrained shell and holds its
crank speed for the whole run, the protocol of the paper's profile (docs/MODEL.md section 8,
:func:`softjet_env.paper.performance_profile.run_batch`, whose numbers this runner reproduces
exactly).

C_s, V_e, C_tau, C_d, X_AM and the motor time constant vary per vehicle inside one batched
simulator; every other coefficient (geometry, nozzle area, flow coefficients, masses, volumes) and
the physics step split the sweep into groups with one prototype each. Each group is cut into
chunks of at most ``chunk_size`` vehicles; a chunk is one batched simulator run (in this process,
or one Ray task). Results go to ``OUT/chunks/chunk-NNNNNN.parquet`` (one row per run) as each
chunk finishes, written atomically, beside ``OUT/manifest.json`` which fingerprints the spec,
the prototypes' contents and the chunking, so an interrupted sweep resumes without recomputing
finished chunks and results of a different spec are never mixed in. :func:`load_results` reads
the table back, ordered by ``run_id``. A spec makes at most :data:`MAX_RUNS` runs (counted before
anything is built) and names each key once, whatever its TOML spelling.

Metrics are a registry (:data:`METRICS`, :func:`register_metric`); a metric may accumulate over
the run from each control interval's :class:`~softjet_env.physics.actuator.IntervalResult`, which
is the hook for cost of transport once the energy model provides the input power.

pyarrow (Parquet), tqdm (progress) and, for ``ray=...``, ray are imported inside the functions.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import socket
import tomllib
import warnings
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .. import limits
from ..atomic_files import atomic_write, atomic_write_json, check_output_dir
from ..errors import ParameterError
from ..extras import require
from ..prototypes.prototype import Prototype, load_prototype, prototype_to_toml
from .batched import BatchSimulator
from .many import DataSimulator

#: Format version of the output folder (manifest and chunk files).
FORMAT_VERSION = 1
#: Physics steps per simulator call. The crank command is constant over a run; this only sets the
#: actuator's vectorized interval length, and it equals the profile's so the numbers agree bit for bit.
STEPS_PER_CALL = 250
#: Default number of vehicles per chunk (one batched simulator run, one Ray task).
DEFAULT_CHUNK_SIZE = 256
#: Most runs one spec may plan (docs/SCALING.md, "Bounds"): the plan holds every run's columns on
#: the driver (the 2.56 M-run atlas peaks at 860 MB), so 10 M runs is about 3.4 GB. A larger spec
#: is refused with its count, before anything is materialized; split it into several specs.
MAX_RUNS = 10_000_000

#: Swept prototype keys (the prototype file's dotted keys, units in the names) -> Prototype field.
PROTOTYPE_KEYS: dict[str, str] = {
    "crank.length_mm": "crank_length",
    "crank.loaded_speed_factor": "c_tau",
    "shell.length_mm": "shell_length",
    "shell.stretch_coefficient": "c_s",
    "shell.inflation_coefficient_cm_per_s2": "v_e",
    "shell.max_water_volume_ml": "v_max",
    "shell.rubber_density_g_per_cm3": "rubber_density",
    "jet.nozzle_area_mm2": "nozzle_area",
    "jet.outflow_coefficient": "c_f_out",
    "jet.inflow_coefficient": "c_f_in",
    "hull.mass_g": "mass",
    "hull.added_mass_g": "added_mass",
    "hull.drag_coefficient": "c_d",
}
#: Swept run options -> (simulator option, bound in limits.OPTION_BOUNDS).
OPTION_KEYS: dict[str, str] = {"motor_time_constant_s": "motor_time_constant", "physics_dt_s": "physics_dt"}
#: The crank drive: one of these is swept (or fixed by a one-value grid entry).
DRIVE_KEYS = ("pulse_rate_pps", "crank_speed_rad_per_s")
#: Coefficients the batched simulator varies per vehicle (BatchSimulator.set_coefficients names).
PER_VEHICLE = ("c_s", "v_e", "c_tau", "c_d", "added_mass", "motor_time_constant")

_RUN_KEYS = ("duration_s", "physics_dt_s", "motor_time_constant_s", "metrics")


#: The backend the sweeps, the paper's profiles and the steady reading run their N vehicles on:
#: "mujoco" (N MjData of one model on the compiled loop, sim/many.py; bit for bit "batch", and
#: faster: docs/SCALING.md "Speed, issue 24 item 4") or "batch" (mujoco.batch).
SWEEP_BACKEND = "mujoco"


def batch_simulator_class():
    """The N-vehicle simulator class of :data:`SWEEP_BACKEND`: the one place that names it."""
    return DataSimulator if SWEEP_BACKEND == "mujoco" else BatchSimulator


# --------------------------------------------------------------------------------------------
# Metrics
@dataclasses.dataclass(frozen=True)
class Metric:
    """One output column: ``compute(sim, duration_s, acc) -> (N,)`` after the run.

    ``accumulate(acc, result, sim)``, when given, is called after every simulator call with that
    call's :class:`~softjet_env.physics.actuator.IntervalResult` (arrays (n_steps, N), SI) and a
    per-run dict ``acc`` it may fill (e.g. the integral of the input power for cost of transport).
    Functions must be picklable (module level) to run on Ray.
    """

    column: str
    description: str
    compute: Callable[[Any, float, dict], np.ndarray]
    accumulate: Callable[[dict, Any, Any], None] | None = None


def _mean_speed(sim, duration, acc):
    return sim.x / duration


def _final_distance(sim, duration, acc):
    return sim.x.copy()


def _pulse_rate(sim, duration, acc):
    return sim.actuator.pulses / duration


def _idle_fraction(sim, duration, acc):
    return sim.actuator.idle_time / duration


#: name -> Metric. "mean_speed" is x(T)/T as in the paper's profile; "pulse_rate" is the pulses
#: counted over the run divided by T (below the commanded rate by the start-up); "idle_fraction"
#: is the crank's idle (slack, waiting for the shell) time over T.
METRICS: dict[str, Metric] = {
    "mean_speed": Metric("mean_speed_m_per_s", "x(T) / T (m/s)", _mean_speed),
    "final_distance": Metric("final_distance_m", "x(T) (m)", _final_distance),
    "pulse_rate": Metric("measured_pulse_rate_pps", "pulses over the run / T (pps)", _pulse_rate),
    "idle_fraction": Metric("idle_fraction", "crank idle time / T (-)", _idle_fraction),
}
DEFAULT_METRICS = ("mean_speed", "final_distance", "pulse_rate", "idle_fraction")


def register_metric(name: str, metric: Metric) -> None:
    """Add a metric a spec can name (e.g. ``cost_of_transport`` from the energy model)."""
    if not isinstance(metric, Metric):
        raise TypeError("metric must be a softjet_env.sim.sweep.Metric")
    METRICS[str(name)] = metric


# --------------------------------------------------------------------------------------------
# The spec
@dataclasses.dataclass(frozen=True)
class Axis:
    """A swept key: ``values`` as written (key units) and in SI (``values_si``), one per point."""

    key: str
    values: np.ndarray
    values_si: np.ndarray


@dataclasses.dataclass(frozen=True)
class SweepSpec:
    """A parsed, validated sweep spec (see the module docstring)."""

    prototypes: tuple[Prototype, ...]
    grid: tuple[Axis, ...]
    sample: tuple[Axis, ...]
    sample_method: str | None
    sample_seed: int | None
    duration: float
    physics_dt: float
    motor_time_constant: float
    metrics: tuple[str, ...]
    description: str = ""
    raw: Mapping[str, Any] = dataclasses.field(default_factory=dict, compare=False)
    source: str = ""

    @property
    def n_runs(self) -> int:
        n = len(self.prototypes)
        for a in self.grid:
            n *= a.values.size
        if self.sample:
            n *= self.sample[0].values.size
        return n

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(a.key for a in self.grid + self.sample)

    def fingerprint(self, chunk_size: int) -> str:
        """SHA-256 over everything that sets the numbers: the spec, the prototypes' contents,
        the chunking and the output format."""
        blob = json.dumps({
            "format": FORMAT_VERSION,
            "spec": _jsonable(self.raw),
            "prototypes": [prototype_to_toml(p) for p in self.prototypes],
            "chunk_size": int(chunk_size),
            "steps_per_call": STEPS_PER_CALL,
        }, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()


def _jsonable(obj):
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    return obj


def load_spec(path: str | Path) -> SweepSpec:
    """Read and validate a sweep spec TOML file."""
    path = Path(path)
    if not path.is_file():
        raise ParameterError("spec", f"no such file: {path}")
    try:
        # utf-8-sig: a byte-order mark (as some editors write) is fine; anything else not UTF-8 is refused.
        data = tomllib.loads(path.read_text(encoding="utf-8-sig"))
    except UnicodeDecodeError as exc:
        raise ParameterError("spec", f"{path}: not UTF-8 text (byte {exc.start}: {exc.object[exc.start:exc.start + 1]!r});"
                             " save the spec as UTF-8") from None
    except OSError as exc:
        raise ParameterError("spec", f"cannot read {path}: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError("spec", f"{path}: not valid TOML: {exc}") from None
    return spec_from_mapping(data, source=str(path), base_dir=path.parent)


def _number(key: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(key, f"expected a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ParameterError(key, f"expected a finite number, got {value!r}")
    return v


def _unknown(key: str, table: Mapping, allowed: Sequence[str]) -> None:
    for k in table:
        if k not in allowed:
            where = f"{key}.{k}" if key else k
            raise ParameterError(where, f"unknown key; allowed here: {', '.join(allowed)}")


def _grid_values(key: str, value) -> np.ndarray:
    """A grid entry: a number, a list of numbers, {start, stop, step} or {start, stop, num}."""
    if isinstance(value, Mapping):
        _unknown(key, value, ("start", "stop", "step", "num"))
        for k in ("start", "stop"):
            if k not in value:
                raise ParameterError(f"{key}.{k}", "missing required key")
        start, stop = _number(f"{key}.start", value["start"]), _number(f"{key}.stop", value["stop"])
        if ("step" in value) == ("num" in value):
            raise ParameterError(key, "give exactly one of step or num")
        if stop < start:
            raise ParameterError(f"{key}.stop", f"must be >= start = {start:g}, got {stop:g}")
        if "num" in value:
            num = value["num"]
            if isinstance(num, bool) or not isinstance(num, int) or num < 1:
                raise ParameterError(f"{key}.num", f"expected an integer >= 1, got {num!r}")
            _check_count(key, num, "values")
            return np.linspace(start, stop, num)
        step = _number(f"{key}.step", value["step"])
        if not step > 0:
            raise ParameterError(f"{key}.step", f"must be > 0, got {step:g}")
        count = limits.range_count(start, stop, step)
        _check_count(key, count, "values")
        n = int(count)
        # The profile's formula (performance_profile.frequency_grid), so grids agree exactly.
        return np.round(start + step * np.arange(n), 12)
    if isinstance(value, list):
        if not value:
            raise ParameterError(key, "expected at least one value")
        return np.array([_number(f"{key}[{i}]", v) for i, v in enumerate(value)])
    return np.array([_number(key, value)])


def _check_count(key: str, n: float, noun: str = "runs") -> None:
    """Refuse more than MAX_RUNS runs (or values of one axis), saying how many (counted, not built)."""
    if n > MAX_RUNS:
        shown = f"{n:,}" if isinstance(n, int) else f"{n:.3g}"
        raise ParameterError(key, f"{shown} {noun}: more than the {MAX_RUNS:,} runs one sweep plans"
                             " (docs/SCALING.md); split it into several specs")


def _to_si(where: str, key: str, values: np.ndarray) -> np.ndarray:
    """Validate values written in ``key``'s units and return them in SI."""
    if key in PROTOTYPE_KEYS:
        bound = limits.PROTOTYPE_BOUNDS[key]
        si = values * bound.factor
        for i, (v, w) in enumerate(zip(si, values, strict=True)):
            limits.check(f"{where}[{i}]" if values.size > 1 else where, v, bound,
                         shown_as=f"{w:g} {bound.unit}".strip())
        return si
    if key in OPTION_KEYS:
        bound = limits.OPTION_BOUNDS[OPTION_KEYS[key]]
        for i, v in enumerate(values):
            limits.check(f"{where}[{i}]" if values.size > 1 else where, v, bound)
        return values.astype(float)
    if key == "pulse_rate_pps":
        for i, v in enumerate(values):
            limits.check_pulse_rate(f"{where}[{i}]" if values.size > 1 else where, v)
        return values.astype(float)
    if key == "crank_speed_rad_per_s":
        # The upper bound depends on the physics step: checked once the plan knows it.
        for i, v in enumerate(values):
            limits.check_crank_speed(f"{where}[{i}]" if values.size > 1 else where, v, 1e-6)
        return values.astype(float)
    allowed = ", ".join([*PROTOTYPE_KEYS, *OPTION_KEYS, *DRIVE_KEYS])
    raise ParameterError(where, f"unknown swept key {key!r}; allowed: {allowed}")


def _flatten(table: Mapping, prefix: str = "", where: str = "") -> dict:
    """Unquoted dotted TOML keys (``jet.nozzle_area_mm2 = ...``) arrive as nested tables: join them
    back into the prototype file's dotted keys. A table with range keys is a value, not a prefix.

    TOML lets one key be written twice in different spellings (``"jet.nozzle_area_mm2"`` quoted
    beside ``jet.nozzle_area_mm2`` unquoted, or inside ``[grid.jet]``); both would end as one
    dict entry and one axis would be dropped silently, so that is refused: one key, one axis."""
    out: dict = {}
    for k, v in table.items():
        if isinstance(v, Mapping) and not ({"start", "stop", "step", "num"} & set(v)) and v:
            items = _flatten(v, f"{prefix}{k}.", where).items()
        else:
            items = [(f"{prefix}{k}", v)]
        for key, value in items:
            if key in out:
                raise ParameterError(f"{where}.{key}" if where else key,
                                     "is given twice (quoted and unquoted, or in a sub-table);"
                                     " one key, one axis: give it once")
            out[key] = value
    return out


def spec_from_mapping(data: Mapping[str, Any], *, source: str = "", base_dir: str | Path | None = None) -> SweepSpec:
    """Validate a parsed spec; every mistake is a ParameterError naming the dotted key."""
    if not isinstance(data, Mapping):
        raise ParameterError("spec", "a sweep spec is a TOML table")
    _unknown("", data, ("description", "prototypes", "run", "grid", "sample"))
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ParameterError("description", f"expected a string, got {description!r}")
    names = data.get("prototypes")
    if names is None:
        raise ParameterError("prototypes", "missing required key (a list of prototype names or TOML paths)")
    if isinstance(names, str):
        names = [names]
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise ParameterError("prototypes", f"expected a non-empty list of names or paths, got {names!r}")
    protos = []
    for i, name in enumerate(names):
        candidate = Path(base_dir) / name if base_dir is not None else None
        try:
            protos.append(load_prototype(candidate if candidate is not None and candidate.is_file() else name))
        except ParameterError as exc:
            raise ParameterError(f"prototypes[{i}]", str(exc)) from None
    run = data.get("run", {})
    if not isinstance(run, Mapping):
        raise ParameterError("run", "expected a table [run]")
    _unknown("run", run, _RUN_KEYS)
    duration = limits.check("run.duration_s", _number("run.duration_s", run.get("duration_s", 25.0)),
                            limits.OPTION_BOUNDS["episode_seconds"])
    dt = limits.check("run.physics_dt_s", _number("run.physics_dt_s", run.get("physics_dt_s", 1e-3)),
                      limits.OPTION_BOUNDS["physics_dt"])
    tau = limits.check("run.motor_time_constant_s",
                       _number("run.motor_time_constant_s", run.get("motor_time_constant_s", 0.05)),
                       limits.OPTION_BOUNDS["motor_time_constant"])
    metrics = run.get("metrics", list(DEFAULT_METRICS))
    if not isinstance(metrics, list) or not metrics or not all(isinstance(m, str) for m in metrics):
        raise ParameterError("run.metrics", f"expected a non-empty list of metric names, got {metrics!r}")
    for i, m in enumerate(metrics):
        if m not in METRICS:
            raise ParameterError(f"run.metrics[{i}]", f"unknown metric {m!r}; allowed: {', '.join(METRICS)}")
    if len(set(metrics)) != len(metrics):
        raise ParameterError("run.metrics", f"lists a metric twice: {metrics!r}")

    grid_raw = data.get("grid", {})
    if not isinstance(grid_raw, Mapping):
        raise ParameterError("grid", "expected a table [grid]")
    grid = []
    grid_values = {key: _grid_values(f"grid.{key}", value)
                   for key, value in _flatten(grid_raw, where="grid").items()}
    sizes = [len(protos)] + [v.size for v in grid_values.values()]
    n_sample = data["sample"].get("n") if isinstance(data.get("sample"), Mapping) else None
    if isinstance(n_sample, int) and not isinstance(n_sample, bool) and n_sample >= 1:
        sizes.append(n_sample)
    # Python integers: the product of a 1e12-run grid neither overflows nor allocates anything.
    _check_count("grid", math.prod(sizes), "runs (" + " x ".join(
        [f"{len(protos)} prototypes"] + [f"{v.size} {k}" for k, v in grid_values.items()]
        + ([f"{sizes[-1]} samples"] if len(sizes) > 1 + len(grid_values) else [])) + ")")
    for key, vals in grid_values.items():
        grid.append(Axis(key, vals, _to_si(f"grid.{key}", key, vals)))

    sample, method, seed = [], None, None
    if "sample" in data:
        s = data["sample"]
        if not isinstance(s, Mapping):
            raise ParameterError("sample", "expected a table [sample]")
        _unknown("sample", s, ("method", "n", "seed", "ranges"))
        method = s.get("method", "sobol")
        if method not in ("sobol", "random"):
            raise ParameterError("sample.method", f"expected \"sobol\" or \"random\", got {method!r}")
        n = s.get("n")
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ParameterError("sample.n", f"expected an integer >= 1, got {n!r}")
        seed = s.get("seed", 0)
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ParameterError("sample.seed", f"expected an integer >= 0, got {seed!r}")
        ranges = s.get("ranges")
        if not isinstance(ranges, Mapping) or not ranges:
            raise ParameterError("sample.ranges", "expected a table of key = [low, high]")
        lows, highs, keys = [], [], []
        for key, r in _flatten(ranges, where="sample.ranges").items():
            where = f"sample.ranges.{key}"
            if not (isinstance(r, list) and len(r) == 2):
                raise ParameterError(where, f"expected [low, high], got {r!r}")
            lo, hi = _number(f"{where}[0]", r[0]), _number(f"{where}[1]", r[1])
            if not lo < hi:
                raise ParameterError(where, f"expected low < high, got [{lo:g}, {hi:g}]")
            _to_si(where, key, np.array([lo, hi]))  # both ends inside the allowed range
            keys.append(key)
            lows.append(lo)
            highs.append(hi)
        u = _unit_samples(method, n, len(keys), seed)
        lo, hi = np.array(lows), np.array(highs)
        pts = lo + u * (hi - lo)
        for j, key in enumerate(keys):
            vals = np.clip(pts[:, j], lo[j], hi[j])
            sample.append(Axis(key, vals, _to_si(f"sample.ranges.{key}", key, vals)))

    keys = [a.key for a in grid + sample]
    for k in set(keys):
        if keys.count(k) > 1:
            raise ParameterError(f"sample.ranges.{k}", "is also a [grid] key; sweep each key once")
    for k in ("physics_dt_s", "motor_time_constant_s"):
        if k in keys and k in run:
            raise ParameterError(f"run.{k}", "is also swept in [grid] or [sample]; give it once")
    drive = [k for k in keys if k in DRIVE_KEYS]
    if len(drive) != 1:
        raise ParameterError("grid", "give exactly one crank drive, pulse_rate_pps or crank_speed_rad_per_s,"
                             f" in [grid] or [sample.ranges]; got {drive or 'none'}")
    return SweepSpec(
        prototypes=tuple(protos), grid=tuple(grid), sample=tuple(sample), sample_method=method,
        sample_seed=seed, duration=duration, physics_dt=dt, motor_time_constant=tau,
        metrics=tuple(metrics), description=description, raw=dict(data), source=source,
    )


def _unit_samples(method: str, n: int, d: int, seed: int) -> np.ndarray:
    """(n, d) points in [0, 1): scrambled Sobol (scipy.stats.qmc) or uniform random, seeded."""
    if method == "random":
        return np.random.default_rng(seed).random((n, d))
    from scipy.stats import qmc  # lazy: scipy.stats adds 0.38 s to every `softjet` start (see fitting.py)

    with warnings.catch_warnings():
        # Sobol's balance needs n a power of two; other n are allowed (and warned about by scipy).
        warnings.simplefilter("ignore", UserWarning)
        return qmc.Sobol(d, scramble=True, seed=seed).random(n)


# --------------------------------------------------------------------------------------------
# The plan: every run's inputs, its group (one prototype) and its chunk
@dataclasses.dataclass(frozen=True)
class ChunkTask:
    """Everything one chunk needs (picklable; one Ray task): runs ``run_ids`` of one prototype."""

    index: int
    prototype: Prototype
    physics_dt: float
    n_steps: int
    motor_time_constant: float
    omega: np.ndarray
    coefficients: Mapping[str, np.ndarray]
    metrics: tuple[Metric, ...]
    nthread: int | None = 1


@dataclasses.dataclass
class SweepPlan:
    """The runs of a spec: ``columns`` (one array per column, one entry per run, in run order),
    the group of each run and the chunks (run ids per chunk, in chunk order)."""

    spec: SweepSpec
    chunk_size: int
    columns: dict[str, np.ndarray]
    si: dict[str, np.ndarray]
    group_prototypes: list[Prototype]
    group_dt: list[float]
    chunks: list[tuple[int, np.ndarray]]  # (group index, run ids)

    @property
    def n_runs(self) -> int:
        return self.spec.n_runs

    def task(self, i: int, nthread: int | None = 1) -> ChunkTask:
        g, ids = self.chunks[i]
        s = self.spec
        dt = self.group_dt[g]
        coeffs = {f: self.si[f][ids] for f in PER_VEHICLE if f in self.si}
        return ChunkTask(
            index=i, prototype=self.group_prototypes[g], physics_dt=dt,
            n_steps=_n_steps(s.duration, dt), motor_time_constant=s.motor_time_constant,
            omega=self.si["omega"][ids], coefficients=coeffs,
            metrics=tuple(METRICS[m] for m in s.metrics), nthread=nthread,
        )


def _n_steps(duration: float, dt: float) -> int:
    n = int(round(duration / dt))
    if n < 1:
        raise ParameterError("run.duration_s", f"must be at least one physics step ({dt:g} s) long")
    return n


def plan_sweep(spec: SweepSpec, chunk_size: int = DEFAULT_CHUNK_SIZE) -> SweepPlan:
    """Expand the spec into runs, groups and chunks (deterministic: the same spec, the same plan)."""
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, (int, np.integer)) or chunk_size < 1:
        raise ParameterError("chunk_size", f"expected an integer >= 1 vehicle, got {chunk_size!r}")
    chunk_size = int(chunk_size)
    n_proto = len(spec.prototypes)
    sizes = [n_proto] + [a.values.size for a in spec.grid] + ([spec.sample[0].values.size] if spec.sample else [])
    idx = np.indices(sizes).reshape(len(sizes), -1)  # first axis slowest
    proto_idx = idx[0]
    columns: dict[str, np.ndarray] = {"run_id": np.arange(idx.shape[1], dtype=np.int64),
                                      "prototype": np.array([p.name for p in spec.prototypes])[proto_idx]}
    si: dict[str, np.ndarray] = {}
    for j, a in enumerate(spec.grid):
        columns[a.key] = a.values[idx[1 + j]]
        si[a.key] = a.values_si[idx[1 + j]]
    if spec.sample:
        k = idx[-1]
        for a in spec.sample:
            columns[a.key] = a.values[k]
            si[a.key] = a.values_si[k]
    n = idx.shape[1]
    # Per-run SI fields: the prototype's value unless swept.
    fields: dict[str, np.ndarray] = {}
    for key, field in PROTOTYPE_KEYS.items():
        if key in si:
            fields[field] = si[key]
    dt_run = si.get("physics_dt_s", np.full(n, spec.physics_dt))
    if "motor_time_constant_s" in si:
        fields["motor_time_constant"] = si["motor_time_constant_s"]
    # Groups: one prototype per (prototype, non-per-vehicle fields, physics step).
    group_fields = [f for f in fields if f not in PER_VEHICLE]
    gcols = [proto_idx.astype(float)] + [fields[f] for f in group_fields] + [dt_run]
    keys = np.stack(gcols, axis=1)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    order = np.argsort(first, kind="stable")  # groups in order of first appearance
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    group_of = rank[inverse]
    # The run ids of each group in ascending order, without a pass over all runs per group.
    by_group = np.argsort(group_of, kind="stable")
    bounds = np.concatenate([[0], np.cumsum(np.bincount(group_of, minlength=order.size))])
    group_ids = [by_group[bounds[g]:bounds[g + 1]] for g in range(order.size)]
    group_prototypes, group_dt, chunks = [], [], []
    vehicle_fields = [f for f in fields if f in PER_VEHICLE and f != "motor_time_constant"]
    for g, ids in enumerate(group_ids):
        r = ids[0]
        base = spec.prototypes[proto_idx[r]]
        changes = {f: float(fields[f][r]) for f in group_fields}
        try:
            p = base.replace(**changes) if changes else base
            # Per-vehicle coefficients are checked against this prototype at their extremes
            # (the contraction limit grows with C_s only, the rest are independent bounds).
            for pick in (np.min, np.max):
                ext = {f: float(pick(fields[f][ids])) for f in vehicle_fields}
                if ext:
                    p.replace(**ext)
        except ParameterError as exc:
            shown = ", ".join(f"{k} = {columns[k][r]:g}" for k in columns if k in PROTOTYPE_KEYS)
            raise ParameterError(exc.key, f"{str(exc).split(': ', 1)[1]} (prototype {base.name}"
                                 + (f", {shown}" if shown else "") + ")") from None
        group_prototypes.append(p)
        group_dt.append(float(dt_run[r]))
        _n_steps(spec.duration, float(dt_run[r]))
        for start in range(0, ids.size, chunk_size):
            chunks.append((g, ids[start:start + chunk_size]))
    si.update(fields)
    # The crank speed of every run (rad/s): the free speed for the pulse rate at the run's C_tau.
    c_tau = fields.get("c_tau")
    if c_tau is None:
        c_tau = np.array([group_prototypes[g].c_tau for g in range(order.size)])[group_of]
    if "pulse_rate_pps" in si:
        # Prototype.omega_for_pulse_rate's arithmetic, per run.
        omega = si["pulse_rate_pps"] * math.pi * (1.0 + 1.0 / c_tau)
    else:
        omega = si["crank_speed_rad_per_s"].astype(float)
    drive = "pulse_rate_pps" if "pulse_rate_pps" in si else "crank_speed_rad_per_s"
    key = f"grid.{drive}" if any(a.key == drive for a in spec.grid) else f"sample.ranges.{drive}"
    for g, ids in enumerate(group_ids):
        w = float(omega[ids].max())
        limits.check_crank_speed(key, w, group_dt[g], shown_as=f"{w:g} rad/s"
                                 + (" (the free speed of that pulse rate)" if drive == "pulse_rate_pps" else ""))
    si["omega"] = omega
    columns["crank_speed_rad_per_s"] = omega
    columns["physics_dt_s"] = dt_run
    # n_steps * dt per run, as run_chunk computes it (np.round and round both round half to even).
    columns["duration_s"] = np.round(spec.duration / dt_run) * dt_run
    return SweepPlan(spec, chunk_size, columns, si, group_prototypes, group_dt, chunks)


# --------------------------------------------------------------------------------------------
# Running
def run_chunk(task: ChunkTask, on_steps: Callable[[int], None] | None = None) -> dict[str, np.ndarray]:
    """Run one chunk from rest on ONE batched simulator; metric column -> (N,) array.

    The same steps as the paper's profile (performance_profile.run_batch): construct, set the
    per-vehicle coefficients, reset, then ``STEPS_PER_CALL`` physics steps per call at constant
    crank speed until ``n_steps``. ``on_steps(k)``, when given, is called after each call with the
    number of physics steps it advanced (``task.n_steps`` in all): the progress within the chunk.
    """
    cls = batch_simulator_class()
    omega = np.asarray(task.omega, float)
    sim = cls(task.prototype, omega.size, physics_dt=task.physics_dt,
              motor_time_constant=task.motor_time_constant, nthread=task.nthread)
    if task.coefficients:
        sim.set_coefficients(**task.coefficients)
    sim.reset()
    accs = [dict() for _ in task.metrics]
    hooks = [(m.accumulate, a) for m, a in zip(task.metrics, accs, strict=True) if m.accumulate is not None]
    done = 0
    while done < task.n_steps:
        k = min(STEPS_PER_CALL, task.n_steps - done)
        res = sim.step(omega, k)
        for fn, acc in hooks:
            fn(acc, res, sim)
        done += k
        if on_steps is not None:
            on_steps(k)
    duration = task.n_steps * task.physics_dt
    out = {}
    for m, acc in zip(task.metrics, accs, strict=True):
        v = np.asarray(m.compute(sim, duration, acc), float).reshape(-1)
        if v.shape != omega.shape or not np.all(np.isfinite(v)):
            raise FloatingPointError(f"metric {m.column} of chunk {task.index} is not finite or not one per run")
        out[m.column] = v
    return out


def _chunk_path(out: Path, i: int) -> Path:
    return out / "chunks" / f"chunk-{i:06d}.parquet"


def _chunk_table(plan: SweepPlan, i: int, values: Mapping[str, np.ndarray], fingerprint: str):
    pa = require("pyarrow", "ray")
    _, ids = plan.chunks[i]
    cols = {"run_id": plan.columns["run_id"][ids], "chunk": np.full(ids.size, i, dtype=np.int32)}
    for k, v in plan.columns.items():
        if k != "run_id":
            cols[k] = v[ids]
    cols.update(values)
    table = pa.table(cols)
    return table.replace_schema_metadata({"softjet.sweep.fingerprint": fingerprint, "softjet.sweep.chunk": str(i)})


def _write_chunk(out: Path, table, i: int) -> None:
    import pyarrow.parquet as pq

    atomic_write(_chunk_path(out, i), lambda p: pq.write_table(table, p))


def _finished_chunk(out: Path, plan: SweepPlan, i: int, fingerprint: str) -> bool:
    """True if chunk ``i``'s file exists and belongs to this spec (anything else is an error)."""
    path = _chunk_path(out, i)
    if not path.is_file():
        return False
    import pyarrow.parquet as pq

    try:
        meta = pq.read_metadata(path)
    except Exception as exc:  # a truncated or foreign file: not ours to overwrite silently
        raise ParameterError("out", f"{path} is not a readable Parquet file ({exc}); delete it to recompute") from None
    kv = {k.decode(): v.decode() for k, v in (meta.metadata or {}).items()}
    if kv.get("softjet.sweep.fingerprint") != fingerprint:
        raise ParameterError("out", f"{path} holds results of a different spec; use a new --out folder")
    if meta.num_rows != plan.chunks[i][1].size:
        raise ParameterError("out", f"{path} has {meta.num_rows} rows, expected {plan.chunks[i][1].size}")
    return True


def _manifest(plan: SweepPlan, fingerprint: str, status: str, done: int) -> dict:
    s = plan.spec
    return {
        "format": FORMAT_VERSION,
        "fingerprint": fingerprint,
        "status": status,
        "description": s.description,
        "source": s.source,
        "spec": _jsonable(s.raw),
        "prototypes": [p.name for p in s.prototypes],
        "n_runs": plan.n_runs,
        "chunk_size": plan.chunk_size,
        "n_chunks": len(plan.chunks),
        "chunks_done": done,
        "chunk_files": "chunks/chunk-NNNNNN.parquet",
        "columns": list(plan.columns) + ["chunk"] + [METRICS[m].column for m in s.metrics],
        "metrics": {METRICS[m].column: METRICS[m].description for m in s.metrics},
    }


def _prepare_out(out: Path, plan: SweepPlan, fingerprint: str, resume: bool) -> None:
    mf = out / "manifest.json"
    if mf.is_file():
        try:
            old = json.loads(mf.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise ParameterError("out", f"{mf} is not readable JSON ({exc})") from None
        if old.get("fingerprint") != fingerprint:
            raise ParameterError("out", f"{out} holds a sweep of a different spec or chunk size"
                                 " (fingerprint mismatch); use a new --out folder or delete it")
        if not resume:
            raise ParameterError("out", f"{out} already holds this sweep ({old.get('status')});"
                                 " pass --resume to continue it or use a new --out folder")
    elif out.is_dir() and any(out.iterdir()):
        # Not a sweep folder (no manifest): never write beside, or resume over, files of something else.
        held = ", ".join(sorted(p.name for p in out.iterdir())[:3])
        raise ParameterError("out", f"folder {str(out)!r} is not empty ({held}) and holds no sweep (no"
                             " manifest.json); give a new or empty folder")
    atomic_write_json(mf, _manifest(plan, fingerprint, "running", 0))


def _progress(total: int, initial: int, enabled: bool):
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        return None
    # The bar advances by fractions of a chunk's runs (all of a chunk's vehicles advance together);
    # shown as whole runs.
    return tqdm(total=total, initial=initial, desc="sweep", unit="run", dynamic_ncols=True, mininterval=0.5,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.0f}/{total_fmt} runs [{elapsed}<{remaining}]")


def run_sweep(spec: SweepSpec | str | Path | Mapping, out: str | Path | None = None, *,
              chunk_size: int = DEFAULT_CHUNK_SIZE, ray: str | bool | None = None, resume: bool = False,
              progress: bool | Callable[[float, int], None] = True, nthread: int | None = 1,
              max_in_flight: int | None = None):
    """Run a sweep; returns the results as one pyarrow Table ordered by ``run_id``.

    ``out``: folder for the chunk files and the manifest (None keeps the results in memory only);
    it must be new, empty or a folder of this sweep (checked before anything runs).
    ``resume``: continue a sweep in ``out``, skipping its finished chunks (a different spec is an
    error, never mixed in). ``ray``: None/False runs the chunks here one after the other; True
    uses the Ray runtime already initialized in this process (or starts a local one), "local"
    starts a local Ray instance, "auto" or "ADDRESS" connects to a running cluster (within
    :data:`RAY_CONNECT_TIMEOUT_S`, before the manifest is written). Each chunk is one Ray task of
    one CPU; results are written by this process as they arrive. If the sweep stops early (an
    error, Ctrl-C), the manifest says "interrupted" with the chunks done; ``resume`` continues it.
    ``progress``: True shows a bar, False nothing, or ``progress(runs_done, n_runs)`` is called as
    the sweep advances: in this process within each chunk (by the share of its physics steps done,
    so ``runs_done`` is a float), on Ray per finished chunk.
    ``nthread``: MuJoCo threads per batched simulator (1: one core per chunk, the cluster's unit).
    """
    pa = require("pyarrow", "ray")
    if nthread is not None and (isinstance(nthread, bool) or not isinstance(nthread, int) or nthread < 1):
        raise ParameterError("nthread", f"expected an integer >= 1 thread (or None), got {nthread!r}")
    out_path = None
    if out is not None:
        out_path = check_output_dir(out, key="out")
    if not isinstance(spec, SweepSpec):
        spec = load_spec(spec) if isinstance(spec, (str, Path)) else spec_from_mapping(spec)
    plan = plan_sweep(spec, chunk_size)
    fingerprint = spec.fingerprint(plan.chunk_size)
    # Connect before the manifest is written: an unreachable cluster leaves no "running" sweep.
    started = connect_ray(ray) if ray else False
    try:
        return _run_plan(pa, plan, fingerprint, out_path, ray, resume, progress, nthread, max_in_flight)
    finally:
        if started:
            _ray_module().shutdown()


def _run_plan(pa, plan: SweepPlan, fingerprint: str, out_path: Path | None, ray, resume: bool, progress,
              nthread, max_in_flight):
    todo = list(range(len(plan.chunks)))
    tables: dict[int, Any] = {}
    if out_path is not None:
        _prepare_out(out_path, plan, fingerprint, resume)
        todo = [i for i in todo if not _finished_chunk(out_path, plan, i, fingerprint)]
    n_done = len(plan.chunks) - len(todo)
    runs_done = float(plan.n_runs - sum(plan.chunks[i][1].size for i in todo))
    bar = _progress(plan.n_runs, int(runs_done), progress is True)
    report = progress if callable(progress) else None

    def advance(runs: float) -> None:
        nonlocal runs_done
        runs_done += runs
        if bar is not None:
            bar.update(runs)
        if report is not None:
            report(runs_done, plan.n_runs)

    def finish(i, values, runs):
        nonlocal n_done
        table = _chunk_table(plan, i, values, fingerprint)
        if out_path is not None:
            _write_chunk(out_path, table, i)
        else:
            tables[i] = table
        n_done += 1
        advance(runs)

    try:
        if ray:
            _run_on_ray(plan, todo, lambda i, values: finish(i, values, plan.chunks[i][1].size),
                        nthread, max_in_flight)
        else:
            for i in todo:
                task = plan.task(i, nthread)
                size = plan.chunks[i][1].size
                if bar is None and report is None:
                    finish(i, run_chunk(task), size)
                    continue
                moved, steps = 0.0, 0

                def on_steps(k, size=size, n=task.n_steps):
                    nonlocal moved, steps
                    steps += k
                    if steps < n:  # the last call is counted once the chunk is written
                        moved += size * k / n
                        advance(size * k / n)

                values = run_chunk(task, on_steps)
                finish(i, values, size - moved)  # the rest of the chunk's runs, exactly
    except BaseException:
        if out_path is not None:
            atomic_write_json(out_path / "manifest.json", _manifest(plan, fingerprint, "interrupted", n_done))
        raise
    finally:
        if bar is not None:
            bar.close()
    if out_path is None:
        return pa.concat_tables([tables[i] for i in range(len(plan.chunks))]).sort_by("run_id")

    atomic_write_json(out_path / "manifest.json", _manifest(plan, fingerprint, "complete", len(plan.chunks)))
    return load_results(out_path)


def _ray_module():
    return require("ray", "ray")


#: Seconds ``connect_ray`` waits for a cluster at an address (docs/SCALING.md, "Bounds"): the
#: address is probed with a plain TCP connection first, then ray.init makes one attempt.
RAY_CONNECT_TIMEOUT_S = 5.0


def _probe_ray_address(address: str, timeout: float) -> None:
    """Refuse, within ``timeout`` s, a ``host:port`` or ``ray://host:port`` where nothing listens
    (ray.init would retry for minutes)."""
    hostport = address.removeprefix("ray://")
    host, sep, port = hostport.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ParameterError("ray", f"expected 'local', 'auto', HOST:PORT or ray://HOST:PORT, got {address!r}")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout).close()
    except OSError as exc:
        reason = "timed out" if isinstance(exc, TimeoutError) else (exc.strerror or str(exc))
        raise ParameterError("ray", f"no Ray cluster answers at {address!r} ({reason}, waited at most"
                             f" {timeout:g} s); start one (`ray start --head`) or use 'local'") from None


def connect_ray(address: str | bool = True, *, num_cpus: int | None = None,
                timeout: float = RAY_CONNECT_TIMEOUT_S) -> bool:
    """Make sure a Ray runtime is up; returns True if this call started it (then shut it down).

    ``True`` reuses one already initialized in this process or starts a local one; "local" starts
    a local one; "auto" or "host:port" / "ray://host:port" connects to a running cluster: an
    address where nothing listens is refused within ``timeout`` seconds, and ray.init makes one
    connection attempt (unless ``RAY_gcs_server_port_wait_time_s`` is set) instead of retrying
    for minutes. A failed connection is a ParameterError naming ``ray``.
    """
    ray = _ray_module()
    if ray.is_initialized():
        return False
    kw = dict(include_dashboard=False, log_to_driver=False, configure_logging=False)
    if address is True or address == "local":
        ray.init(num_cpus=num_cpus, **kw)
        return True
    if not (isinstance(address, str) and address):
        raise ParameterError("ray", f"expected 'local', 'auto' or a cluster address, got {address!r}")
    # "auto" joins RAY_ADDRESS when it is set (else the cluster `ray start` recorded on this machine).
    target = os.environ.get("RAY_ADDRESS", "") if address == "auto" else address
    if target and target not in ("auto", "local"):
        _probe_ray_address(target, timeout)
    # Ray reads this when it connects (ray/_private/node.py, _init_gcs_client): the number of
    # connection attempts, 20 by default, which is minutes at an address that accepts but does not
    # answer. One attempt; the user's own setting wins.
    env_key = "RAY_gcs_server_port_wait_time_s"
    saved = os.environ.get(env_key)
    os.environ.setdefault(env_key, "1")
    try:
        ray.init(address=address, **kw)
    except Exception as exc:  # ConnectionError, RuntimeError, Ray's AuthenticationError...
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise ParameterError("ray", f"cannot connect to the Ray cluster at {address!r}: {first}") from None
    finally:
        if saved is None:
            os.environ.pop(env_key, None)
    return True


def _run_on_ray(plan: SweepPlan, todo: list[int], finish, nthread, max_in_flight) -> None:
    """Run the chunks ``todo`` as Ray tasks on the runtime ``run_sweep`` connected to."""
    ray = _ray_module()
    remote = ray.remote(num_cpus=1, max_retries=2)(run_chunk)
    cap = max_in_flight or max(2, 2 * int(ray.cluster_resources().get("CPU", 1)))
    pending: dict[Any, int] = {}
    queue = list(todo)
    while queue or pending:
        while queue and len(pending) < cap:
            i = queue.pop(0)
            pending[remote.remote(plan.task(i, nthread))] = i
        ready, _ = ray.wait(list(pending), num_returns=1)
        for ref in ready:
            finish(pending.pop(ref), ray.get(ref))


def load_results(out: str | Path):
    """The finished chunks of a sweep folder as one pyarrow Table ordered by ``run_id``.

    For a sweep whose manifest says "complete", every chunk must be there (a missing one is a
    ParameterError naming it); for a running or interrupted one, the chunks finished so far."""
    pa = require("pyarrow", "ray")
    import pyarrow.parquet as pq

    out = Path(out)
    mf = out / "manifest.json"
    if not mf.is_file():
        raise ParameterError("out", f"{out} has no manifest.json: not a sweep folder")
    try:
        manifest = json.loads(mf.read_text(encoding="utf-8"))
        fingerprint = manifest["fingerprint"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ParameterError("out", f"{mf} is not a sweep manifest ({exc})") from None
    paths = sorted((out / "chunks").glob("chunk-*.parquet"))
    if manifest.get("status") == "complete":
        # A complete sweep has every chunk: a missing one is an error, never a partial table.
        present = {p.name for p in paths}
        missing = [i for i in range(int(manifest.get("n_chunks", 0)))
                   if _chunk_path(out, i).name not in present]
        if missing:
            more = f" and {len(missing) - 1} more" if len(missing) > 1 else ""
            raise ParameterError("out", f"{out} is a complete sweep of {manifest['n_chunks']} chunks but"
                                 f" chunks/{_chunk_path(out, missing[0]).name}{more} is missing;"
                                 " run the sweep again with --resume to recompute it")
    tables = []
    for path in paths:
        t = pq.read_table(path)
        kv = {k.decode(): v.decode() for k, v in (t.schema.metadata or {}).items()}
        if kv.get("softjet.sweep.fingerprint") != fingerprint:
            raise ParameterError("out", f"{path} holds results of a different spec")
        tables.append(t.replace_schema_metadata(None))
    if not tables:
        raise ParameterError("out", f"{out} holds no finished chunks")
    return pa.concat_tables(tables).sort_by("run_id")


__all__ = [
    "DEFAULT_CHUNK_SIZE",
    "MAX_RUNS",
    "METRICS",
    "Metric",
    "RAY_CONNECT_TIMEOUT_S",
    "SweepPlan",
    "SweepSpec",
    "SWEEP_BACKEND",
    "batch_simulator_class",
    "connect_ray",
    "load_results",
    "load_spec",
    "plan_sweep",
    "register_metric",
    "run_chunk",
    "run_sweep",
    "spec_from_mapping",
]
