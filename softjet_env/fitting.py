"""Fitting model coefficients to a user's measured runs (``softjet calibrate``).

Measured runs come as a CSV file in one of two forms (a header line, then one row per value):

* mean speed per frequency: ``frequency_pps,mean_speed_m_per_s`` — each a 25 s run from rest
  (the paper's Fig 21 protocol; another run length with ``seconds``);
* speed traces: ``frequency_pps,time_s,speed_m_per_s`` — the hull speed at the given times of
  a run from rest at that frequency.

The model is run as in the profile (:mod:`softjet_env.paper.performance_profile`): from rest, the crank at the free
speed ``omega_for_pulse_rate(f)`` of the *trial* coefficients (C_tau changes it), every frequency
and every finite-difference perturbation of one evaluation as a vehicle of ONE
N-vehicle simulator (:func:`softjet_env.sim.sweep.batch_simulator_class`). Bounded least squares (``scipy.optimize.least_squares``,
trust-region reflective) on relative multipliers of the starting values; confidence intervals are
t-intervals from the Jacobian at the optimum and the residual variance,
cov = s^2 (J^T J)^-1, s^2 = sum r^2 / (m - k).

Frequencies in the file must be pulse rates the library accepts
(:func:`softjet_env.limits.check_pulse_rate`); a row outside that range is refused at once, naming
its line. A UTF-8 byte-order mark (spreadsheet exports) is accepted.

The branch calibration of the shipped ``-calibrated`` prototypes, which fits the paper's claims
rather than measured runs, is :mod:`softjet_env.paper.branch_calibration`.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from .errors import ParameterError
from .limits import check_pulse_rate
from .paper.performance_profile import run_batch
from .prototypes.prototype import Prototype, load_prototype

#: Coefficient names: CLI spelling -> (Prototype / set_coefficients field, unit label).
PARAMETERS = {
    "V_e": ("v_e", "m/s^2"),
    "C_s": ("c_s", "-"),
    "C_tau": ("c_tau", "-"),
    "C_d": ("c_d", "-"),
    "X_AM": ("added_mass", "kg"),
}
DEFAULT_FIT = ("V_e", "C_s", "C_tau")

MEAN_COLUMNS = ("frequency_pps", "mean_speed_m_per_s")
TRACE_COLUMNS = ("frequency_pps", "time_s", "speed_m_per_s")


class DataError(ParameterError):
    """A malformed measured-runs file; ``line`` (1-based) and ``column`` name the offending cell."""

    def __init__(self, path, line: int | None, column: str | None, message: str):
        self.path = str(path)
        self.line = line
        self.column = column
        where = self.path
        if line is not None:
            where += f", line {line}"
        if column is not None:
            where += f", column {column!r}"
        super().__init__(where, message)


@dataclasses.dataclass
class Runs:
    """Measured runs: ``kind`` "mean" (one mean speed per frequency) or "trace".

    ``freqs`` (pps) are the distinct frequencies in file order. For "mean", ``values`` holds the
    mean speeds (m/s) in that order; for "trace", ``traces`` maps each frequency to (times s,
    speeds m/s) and ``values`` concatenates the speeds in frequency order.
    """

    kind: str
    freqs: np.ndarray
    values: np.ndarray
    traces: dict | None = None

    @property
    def size(self) -> int:
        return int(self.values.size)

    @property
    def duration(self) -> float | None:
        if self.traces is None:
            return None
        return float(max(t[-1] for t, _ in self.traces.values()))

    def to_csv(self) -> str:
        if self.kind == "mean":
            rows = [",".join(MEAN_COLUMNS)]
            rows += [f"{f:.9g},{v:.9g}" for f, v in zip(self.freqs, self.values, strict=True)]
        else:
            rows = [",".join(TRACE_COLUMNS)]
            for f in self.freqs:
                t, u = self.traces[float(f)]
                rows += [f"{f:.9g},{ti:.9g},{ui:.9g}" for ti, ui in zip(t, u, strict=True)]
        return "\n".join(rows) + "\n"


def number_cell(source, line: int, column: str, text: str, *, positive=False, nonneg=False) -> float:
    """The finite number in one CSV cell; anything else raises :class:`DataError` naming the cell."""
    try:
        value = float(text)
    except ValueError:
        raise DataError(source, line, column, f"expected a number, got {text.strip()!r}") from None
    if not math.isfinite(value):
        raise DataError(source, line, column, f"expected a finite number, got {text.strip()!r}")
    if positive and not value > 0:
        raise DataError(source, line, column, f"must be > 0, got {value!r}")
    if nonneg and value < 0:
        raise DataError(source, line, column, f"must be >= 0, got {value!r}")
    return value


def read_csv_text(path) -> str:
    """The text of a measured-data CSV file; an unreadable or non-UTF-8 file raises :class:`DataError`."""
    path = Path(path)
    try:
        # utf-8-sig: a spreadsheet's CSV export starts with a byte-order mark.
        return path.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise DataError(path, None, None, f"cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise DataError(path, None, None, f"not UTF-8 text (byte {exc.start}): save the file as"
                        " UTF-8 CSV") from None


def csv_rows(text: str) -> list[tuple[int, list[str]]]:
    """(1-based line, cells) of every CSV row that is neither blank nor a ``#`` comment."""
    rows = enumerate(csv.reader(text.removeprefix("\ufeff").splitlines()), start=1)
    return [(n, r) for n, r in rows if any(c.strip() for c in r) and not r[0].lstrip().startswith("#")]


def read_runs_csv(path) -> Runs:
    """Read measured runs (see the module docstring); a malformed file raises :class:`DataError`."""
    return parse_runs_csv(read_csv_text(path), source=str(Path(path)))


def parse_runs_csv(text: str, source: str = "<runs>") -> Runs:
    """Parse the text of a measured-runs CSV (see :func:`read_runs_csv`)."""
    rows = csv_rows(text)
    if not rows:
        raise DataError(source, None, None, "empty file: expected a header line "
                        f"{','.join(MEAN_COLUMNS)} or {','.join(TRACE_COLUMNS)}")
    header_line, header = rows[0]
    names = tuple(h.strip() for h in header)
    if names == MEAN_COLUMNS:
        kind = "mean"
    elif names == TRACE_COLUMNS:
        kind = "trace"
    else:
        known = set(MEAN_COLUMNS) | set(TRACE_COLUMNS)
        bad = [n for n in names if n not in known]
        hint = f"unknown column {bad[0]!r}; " if bad else ""
        raise DataError(source, header_line, bad[0] if bad else None,
                        f"{hint}expected the header {','.join(MEAN_COLUMNS)} (mean speed per frequency)"
                        f" or {','.join(TRACE_COLUMNS)} (speed traces), got {','.join(names)}")
    data = rows[1:]
    if not data:
        raise DataError(source, header_line, None, "no data rows after the header")
    freqs: list[float] = []
    values: list[float] = []
    traces: dict[float, tuple[list[float], list[float]]] = {}
    seen: dict[float, int] = {}
    for line, row in data:
        if len(row) != len(names):
            raise DataError(source, line, None,
                            f"expected {len(names)} values ({','.join(names)}), got {len(row)}")
        f = number_cell(source, line, names[0], row[0], positive=True)
        try:
            check_pulse_rate(names[0], f, shown_as=f"{row[0].strip()} pps")
        except ParameterError as exc:
            raise DataError(source, line, names[0], str(exc).split(": ", 1)[1]) from None
        if kind == "mean":
            v = number_cell(source, line, names[1], row[1])
            if f in seen:
                raise DataError(source, line, names[0],
                                f"frequency {f} pps already given on line {seen[f]}")
            seen[f] = line
            freqs.append(f)
            values.append(v)
        else:
            t = number_cell(source, line, names[1], row[1], nonneg=True)
            u = number_cell(source, line, names[2], row[2])
            if f not in traces:
                traces[f] = ([], [])
                freqs.append(f)
            ts, us = traces[f]
            if ts and t <= ts[-1]:
                raise DataError(source, line, names[1],
                                f"times of the {f} pps trace must increase, got {t} after {ts[-1]}")
            ts.append(t)
            us.append(u)
    if kind == "mean":
        return Runs("mean", np.asarray(freqs), np.asarray(values))
    tr = {f: (np.asarray(t), np.asarray(u)) for f, (t, u) in traces.items()}
    return Runs("trace", np.asarray(freqs), np.concatenate([tr[f][1] for f in freqs]), tr)


# --------------------------------------------------------------------------------------------
def parse_coefficient_names(text: str | Sequence[str], parameters: Mapping[str, tuple[str, str]] = PARAMETERS,
                            key: str = "--fit") -> tuple[str, ...]:
    """Coefficient names (comma-separated or a sequence; any case, or their ``set_coefficients``
    keywords) -> keys of ``parameters``, in order; unknown, repeated or no names raise under ``key``."""
    items = [s.strip() for s in (text.split(",") if isinstance(text, str) else text) if s.strip()]
    lookup = {k.lower(): k for k in parameters} | {v[0]: k for k, v in parameters.items()}
    out: list[str] = []
    for s in items:
        name = lookup.get(s.lower(), lookup.get(s))
        if name is None:
            raise ParameterError(key, f"unknown coefficient {s!r}; choose from {', '.join(parameters)}")
        if name in out:
            raise ParameterError(key, f"{name} given twice")
        out.append(name)
    if not out:
        raise ParameterError(key, "name at least one coefficient")
    return tuple(out)


def parse_fit_names(text: str | Sequence[str]) -> tuple[str, ...]:
    """``softjet calibrate --fit``'s names -> :data:`PARAMETERS` keys."""
    return parse_coefficient_names(text)


def coefficient_bounds(p: Prototype, name: str) -> tuple[float, float]:
    """The search range (SI) of a :data:`PARAMETERS` coefficient of ``p``: physical limits, wide
    around any vehicle (C_s below the geometric limit of the crank's stroke)."""
    return {"C_s": (1e-3, 0.999 * p.geometric_limit / (2.0 * p.crank_length)), "V_e": (1e-4, 10.0),
            "C_tau": (0.2, 1.0), "C_d": (0.01, 10.0), "X_AM": (0.0, 5.0)}[name]


def simulate_runs(p: Prototype, freqs, seconds: float, sets: dict[str, np.ndarray], *,
                  sample_times=None, physics_dt: float = 1e-3, motor_time_constant: float = 0.05,
                  sample_every: int = 10):
    """Run every coefficient set at every frequency in one batch.

    ``sets`` maps coefficient names (``PARAMETERS`` keys) to arrays of n_sets values. Returns the
    mean speeds (n_sets, n_freq) and, with ``sample_times`` (a list per frequency), the speeds
    there as a list (per set) of lists (per frequency), linearly interpolated from samples every
    ``sample_every`` physics steps.
    """
    freqs = np.asarray(freqs, float)
    n_sets = max((np.size(v) for v in sets.values()), default=1)
    nf = freqs.size
    coeff = {}
    for name, values in sets.items():
        coeff[PARAMETERS[name][0]] = np.repeat(np.broadcast_to(np.asarray(values, float), (n_sets,)), nf)
    c_tau = coeff.get("c_tau", np.full(n_sets * nf, p.c_tau))
    f_all = np.tile(freqs, n_sets)
    omegas = f_all * math.pi * (1.0 + 1.0 / c_tau)
    x, _, t_s, u_s = run_batch(p, omegas, seconds, physics_dt=physics_dt,
                               motor_time_constant=motor_time_constant, coefficients=coeff,
                               sample_every=sample_every if sample_times is not None else None)
    n_steps = int(round(seconds / physics_dt))
    mean = (x / (n_steps * physics_dt)).reshape(n_sets, nf)
    if sample_times is None:
        return mean, None
    t_full = np.concatenate([[0.0], t_s])
    u_full = np.vstack([np.zeros((1, x.size)), u_s])
    speeds = []
    for s in range(n_sets):
        per_f = []
        for j in range(nf):
            col = s * nf + j
            per_f.append(np.interp(sample_times[j], t_full, u_full[:, col]))
        speeds.append(per_f)
    return mean, speeds


@dataclasses.dataclass
class FitResult:
    """Estimates (in the prototype's SI units), their standard errors and 95% intervals."""

    names: tuple[str, ...]
    initial: np.ndarray
    estimate: np.ndarray
    stderr: np.ndarray
    ci_low: np.ndarray
    ci_high: np.ndarray
    residuals: np.ndarray
    rms_residual: float
    dof: int
    nfev: int
    status: str
    prototype: Prototype
    runs: Runs
    seconds: float
    model: np.ndarray

    def to_dict(self) -> dict:
        return {
            "prototype": self.prototype.name,
            "data_kind": self.runs.kind,
            "seconds": self.seconds,
            "parameters": {
                n: {"initial": float(i), "estimate": float(e), "stderr": float(s),
                    "ci95": [float(lo), float(hi)], "unit": PARAMETERS[n][1]}
                for n, i, e, s, lo, hi in zip(self.names, self.initial, self.estimate, self.stderr,
                                              self.ci_low, self.ci_high, strict=True)
            },
            "residuals_m_per_s": self.residuals.tolist(),
            "rms_residual_m_per_s": self.rms_residual,
            "degrees_of_freedom": self.dof,
            "model_evaluations": self.nfev,
            "status": self.status,
        }

    def table(self) -> str:
        lines = [f"{'coefficient':<8} {'initial':>12} {'estimate':>12} {'95% interval':>29}  unit"]
        for n, i, e, lo, hi in zip(self.names, self.initial, self.estimate, self.ci_low, self.ci_high,
                                   strict=True):
            lines.append(f"{n:<8} {i:12.6g} {e:12.6g} [{lo:12.6g}, {hi:12.6g}]  {PARAMETERS[n][1]}")
        lines.append(f"rms residual {self.rms_residual:.4g} m/s over {self.runs.size} values"
                     f" ({self.dof} degrees of freedom), {self.nfev} batch evaluations; {self.status}")
        return "\n".join(lines)


def jacobian_intervals(jac: np.ndarray, r: np.ndarray, dof: int, level: float = 0.95, *,
                       known_variance: bool = False) -> tuple[np.ndarray, float]:
    """Standard errors and the quantile of a least-squares fit at its optimum: with the
    residuals ``r`` (m,) and their Jacobian ``jac`` (m, k) in the parameters' units,
    cov = s^2 (J^T J)^-1, s^2 = sum r^2 / dof (the Fisher information of Gaussian residuals of
    variance s^2); the interval at ``level`` is estimate +- t_{dof} stderr. With
    ``known_variance`` the residuals are already divided by their known standard deviations:
    s^2 = 1 and the normal quantile. A singular J^T J (a parameter the data cannot see) gives
    infinite errors."""
    k = jac.shape[1]
    s2 = 1.0 if known_variance else float(r @ r) / dof
    try:
        cov = s2 * np.linalg.inv(jac.T @ jac)
        stderr = np.sqrt(np.maximum(np.diag(cov), 0.0))
    except np.linalg.LinAlgError:
        stderr = np.full(k, np.inf)
    q = 0.5 + 0.5 * level
    from scipy import stats  # lazy: scipy.stats adds 0.38 s to every `softjet` start (measured)

    return stderr, float(stats.norm.ppf(q) if known_variance else stats.t.ppf(q, dof))


def fit(prototype, runs: Runs, names: Sequence[str] = DEFAULT_FIT, *, seconds: float | None = None,
        physics_dt: float = 1e-3, motor_time_constant: float = 0.05, rel_step: float = 1e-3,
        xtol: float = 1e-5, ftol: float = 1e-8, max_nfev: int = 40,
        initial: dict | None = None) -> FitResult:
    """Fit coefficients ``names`` of ``prototype`` to ``runs`` by bounded least squares."""
    p = load_prototype(prototype)
    names = parse_fit_names(names)
    k = len(names)
    m = runs.size
    if m <= k:
        raise ParameterError("data", f"need more measured values ({m}) than fitted coefficients ({k})")
    if seconds is None:
        seconds = runs.duration if runs.kind == "trace" else 25.0
    if runs.kind == "trace":
        seconds = max(seconds, runs.duration)
    initial = dict(initial or {})
    x0 = np.array([float(initial.get(n, getattr(p, PARAMETERS[n][0]))) for n in names])
    lo = np.array([coefficient_bounds(p, n)[0] for n in names])
    hi = np.array([coefficient_bounds(p, n)[1] for n in names])
    x0 = np.clip(x0, lo + 1e-12, hi - 1e-12)
    scale = np.where(x0 != 0.0, np.abs(x0), 1.0)
    sample_times = [runs.traces[float(f)][0] for f in runs.freqs] if runs.kind == "trace" else None
    cache: dict = {}
    evaluations = [0]

    def evaluate(z: np.ndarray):
        key = z.tobytes()
        if key in cache:
            return cache[key]
        # The point and its k forward-difference neighbours, all in one batch.
        steps = rel_step * np.maximum(np.abs(z), 1e-3)
        zs = [z.copy()]
        for i in range(k):
            zi = z.copy()
            zi[i] += steps[i] if z[i] + steps[i] <= hi[i] / scale[i] else -steps[i]
            zs.append(zi)
        zs = np.asarray(zs)
        sets = {n: zs[:, i] * scale[i] for i, n in enumerate(names)}
        mean, speeds = simulate_runs(p, runs.freqs, seconds, sets, sample_times=sample_times,
                                     physics_dt=physics_dt, motor_time_constant=motor_time_constant)
        evaluations[0] += 1
        if runs.kind == "mean":
            model = mean
        else:
            model = np.asarray([np.concatenate(s) for s in speeds])
        r = model - runs.values[None, :]
        jac = np.stack([(r[i + 1] - r[0]) / (zs[i + 1, i] - z[i]) for i in range(k)], axis=1)
        cache.clear()
        cache[key] = (r[0], jac, model[0])
        return cache[key]

    z0 = x0 / scale
    res = least_squares(lambda z: evaluate(z)[0], z0, jac=lambda z: evaluate(z)[1],
                        bounds=(lo / scale, hi / scale), method="trf", x_scale=1.0, xtol=xtol,
                        ftol=ftol, gtol=1e-10, max_nfev=max_nfev)
    r, jac, model = evaluate(res.x)
    estimate = res.x * scale
    dof = m - k
    stderr, tq = jacobian_intervals(jac / scale[None, :], r, dof)
    fitted = p.replace(**{PARAMETERS[n][0]: float(v) for n, v in zip(names, estimate, strict=True)})
    return FitResult(names=names, initial=x0, estimate=estimate, stderr=stderr,
                     ci_low=estimate - tq * stderr, ci_high=estimate + tq * stderr, residuals=r,
                     rms_residual=float(np.sqrt(np.mean(r * r))), dof=dof, nfev=evaluations[0],
                     status=str(res.message), prototype=fitted, runs=runs, seconds=float(seconds),
                     model=model)


def synthetic_runs(prototype, freqs, *, seconds: float = 25.0, noise: float = 0.0, seed: int = 0,
                   kind: str = "mean", trace_dt: float = 0.1, physics_dt: float = 1e-3,
                   motor_time_constant: float = 0.05) -> Runs:
    """Runs simulated from ``prototype`` (its own coefficients) plus seeded Gaussian noise.

    ``noise`` is the standard deviation relative to the largest |value| (m/s).
    """
    p = load_prototype(prototype)
    freqs = np.asarray(freqs, float)
    rng = np.random.default_rng(seed)
    if kind == "mean":
        mean, _ = simulate_runs(p, freqs, seconds, {}, physics_dt=physics_dt,
                                motor_time_constant=motor_time_constant)
        v = mean[0]
        return Runs("mean", freqs, v + noise * np.max(np.abs(v)) * rng.standard_normal(v.size))
    times = [np.round(np.arange(1, int(round(seconds / trace_dt)) + 1) * trace_dt, 9) for _ in freqs]
    _, speeds = simulate_runs(p, freqs, seconds, {}, sample_times=times, physics_dt=physics_dt,
                              motor_time_constant=motor_time_constant)
    top = max(np.max(np.abs(u)) for u in speeds[0])
    traces = {float(f): (t, u + noise * top * rng.standard_normal(u.size))
              for f, t, u in zip(freqs, times, speeds[0], strict=True)}
    return Runs("trace", freqs, np.concatenate([traces[float(f)][1] for f in freqs]), traces)
