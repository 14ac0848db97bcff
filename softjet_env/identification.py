"""Identification of model coefficients from free-swimming trajectories (``softjet identify``).

A trajectory (a *trace*) is a CSV file, one row per control step (docs/REALISM.md, section 5):
``time_s`` (uniform steps), ``crank_command_rad_per_s`` (held until the next row), for the 6-DOF
hull optionally ``nozzle_pitch_rad`` and ``nozzle_yaw_rad``, then any of the measured channels of
:data:`CHANNELS` (an empty cell: not measured at that row, e.g. a slower sensor). The vehicle
starts at rest at the origin, level, the crank at 0.

The fit runs the batched simulator (``sim.backends.make_simulator(..., backend="batch")``):
every trace and every trial coefficient set is one vehicle of one batch, each given its
coefficients with ``set_coefficients``. It minimizes

    S(theta) = sum_c sum_k ((y_c,k(theta) - m_c,k) / sigma_c)^2

over the chosen coefficients, by bounded least squares (``scipy.optimize.least_squares``, the
Jacobian by central differences, all 2p + 1 points in one batch) or by CMA-ES (the ``cma``
package, one batch per generation). sigma_c is a channel's noise: given, or estimated from the
residuals (a first pass with sigma_c from the data's second differences, sqrt(mean(d2^2) / 6),
then sigma_c^2 = S_c / (m_c (1 - p/m)) and a second pass). The intervals are cov = s^2 (J^T J)^-1 at the optimum (the Fisher
information of the weighted residuals; :func:`softjet_env.fitting.jacobian_intervals`), s^2 the
weighted residuals' variance, or 1 when every channel's sigma is given.

The synthetic traces of the tests and of docs/REALISM.md come from :func:`synthesize_trace`:
the simulator with known coefficients plus white Gaussian sensor noise.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from . import limits
from .atomic_files import atomic_savefig, atomic_write_json, atomic_write_text
from .errors import ParameterError
from .fitting import PARAMETERS as CALIBRATION_PARAMETERS
from .fitting import (
    DataError,
    coefficient_bounds,
    csv_rows,
    jacobian_intervals,
    number_cell,
    parse_coefficient_names,
    read_csv_text,
)
from .limits import check_crank_speed
from .prototypes.prototype import Prototype, load_prototype
from .realism.sensors import GRAVITY, specific_force
from .sim.backends import make_simulator
from .sim.free_body import mat_to_euler

INPUT_COLUMNS = ("time_s", "crank_command_rad_per_s")
NOZZLE_COLUMNS = ("nozzle_pitch_rad", "nozzle_yaw_rad")
#: Measured channels per kind of hull -> unit. surge: the SoftJet-v0 hull (position and speed
#: along x, the accelerometer's x); 6dof: the SoftJet3D-v0 hull (world position of the centre of
#: buoyancy, body-frame velocity, roll-pitch-yaw, the IMU's specific force and angular rate).
CHANNELS: dict[str, dict[str, str]] = {
    "surge": {"x_m": "m", "u_m_per_s": "m/s", "accel_x_m_per_s2": "m/s^2"},
    "6dof": {
        "x_m": "m", "y_m": "m", "z_m": "m",
        "u_m_per_s": "m/s", "v_m_per_s": "m/s", "w_m_per_s": "m/s",
        "roll_rad": "rad", "pitch_rad": "rad", "yaw_rad": "rad",
        "accel_x_m_per_s2": "m/s^2", "accel_y_m_per_s2": "m/s^2", "accel_z_m_per_s2": "m/s^2",
        "gyro_x_rad_per_s": "rad/s", "gyro_y_rad_per_s": "rad/s", "gyro_z_rad_per_s": "rad/s",
    },
}
ANGLES = ("roll_rad", "pitch_rad", "yaw_rad")
KINDS = tuple(CHANNELS)

#: Coefficients ``softjet identify`` fits: CLI name -> (``set_coefficients`` keyword, unit);
#: those of ``softjet calibrate`` and the motor time constant, which a trace shows and a mean speed does not.
PARAMETERS = {**CALIBRATION_PARAMETERS, "tau_m": ("motor_time_constant", "s")}
METHODS = ("lsq", "cma")


def parse_parameters(text: str | Sequence[str], key: str = "--fit") -> tuple[str, ...]:
    """Coefficient names (any case, or their set_coefficients keywords) -> PARAMETERS keys; a bad
    name raises under ``key``."""
    return parse_coefficient_names(text, PARAMETERS, key)


def nominal_value(p: Prototype, name: str, motor_time_constant: float) -> float:
    field = PARAMETERS[name][0]
    return float(motor_time_constant if field == "motor_time_constant" else getattr(p, field))


def parameter_bounds(p: Prototype, name: str) -> tuple[float, float]:
    """The search range (SI) of a coefficient: :func:`softjet_env.fitting.coefficient_bounds`, and
    0.1 ms to 2 s for the motor time constant."""
    return (1e-4, 2.0) if name == "tau_m" else coefficient_bounds(p, name)


# -- traces ----------------------------------------------------------------------------------------
@dataclasses.dataclass
class Trace:
    """One free-swimming run: ``time`` (K,) s, ``command`` (K,) rad/s, ``nozzle`` (K, 2) rad or
    None, ``measured`` {channel: (K,) values, NaN where not measured}."""

    time: np.ndarray
    command: np.ndarray
    measured: dict[str, np.ndarray]
    nozzle: np.ndarray | None = None
    source: str = ""

    @property
    def dt(self) -> float:
        return float(self.time[1] - self.time[0])

    @property
    def size(self) -> int:
        return int(sum(np.isfinite(v).sum() for v in self.measured.values()))

    def to_csv(self) -> str:
        cols = list(INPUT_COLUMNS) + (list(NOZZLE_COLUMNS) if self.nozzle is not None else []) + list(self.measured)
        data = [self.time, self.command] + ([self.nozzle[:, 0], self.nozzle[:, 1]] if self.nozzle is not None else [])
        data += [self.measured[c] for c in self.measured]
        rows = [",".join(cols)]
        for k in range(self.time.size):
            rows.append(",".join("" if not math.isfinite(v[k]) else f"{v[k]:.10g}" for v in data))
        return "\n".join(rows) + "\n"


def read_trace(path, kind: str = "surge") -> Trace:
    """Read a trace CSV (module docstring); a malformed file raises :class:`~softjet_env.fitting.DataError`
    naming the line and column."""
    kind = check_kind(kind)
    return parse_trace(read_csv_text(path), kind, source=str(Path(path)))


def parse_trace(text: str, kind: str = "surge", source: str = "<trace>") -> Trace:
    rows = csv_rows(text)
    channels = CHANNELS[kind]
    allowed = list(INPUT_COLUMNS) + (list(NOZZLE_COLUMNS) if kind == "6dof" else []) + list(channels)
    if not rows:
        raise DataError(source, None, None, f"empty file: expected a header with {', '.join(INPUT_COLUMNS)} and"
                        " measured channels")
    line0, header = rows[0]
    names = [h.strip() for h in header]
    for n in names:
        if n not in allowed:
            raise DataError(source, line0, n, f"unknown column for the {kind} hull; allowed: {', '.join(allowed)}")
    if len(set(names)) != len(names):
        raise DataError(source, line0, None, "a column is named twice")
    for n in INPUT_COLUMNS:
        if n not in names:
            raise DataError(source, line0, None, f"needs the column {n!r}")
    measured_cols = [n for n in names if n in channels]
    if not measured_cols:
        raise DataError(source, line0, None, f"needs at least one measured channel: {', '.join(channels)}")
    if (NOZZLE_COLUMNS[0] in names) != (NOZZLE_COLUMNS[1] in names):
        raise DataError(source, line0, None, f"give both {' and '.join(NOZZLE_COLUMNS)} or neither")
    values = {n: [] for n in names}
    for line, row in rows[1:]:
        if len(row) != len(names):
            raise DataError(source, line, None, f"expected {len(names)} values, got {len(row)}")
        for n, cell in zip(names, row, strict=True):
            cell = cell.strip()
            if cell == "" and n in channels:
                values[n].append(math.nan)
                continue
            v = number_cell(source, line, n, cell)
            if n == "crank_command_rad_per_s":
                try:
                    check_crank_speed(n, v, None)
                except ParameterError as exc:
                    raise DataError(source, line, n, str(exc).split(": ", 1)[1]) from None
            values[n].append(v)
    t = np.asarray(values["time_s"])
    if t.size < 3:
        raise DataError(source, None, "time_s", f"need at least 3 rows, got {t.size}")
    steps = np.diff(t)
    if not (steps > 0).all() or np.ptp(steps) > 1e-6 * steps.mean() + 1e-9:
        k = int(np.argmax(np.abs(steps - steps[0]) > 1e-6 * steps.mean() + 1e-9)) if (steps > 0).all() \
            else int(np.argmax(steps <= 0))
        raise DataError(source, rows[k + 2][0], "time_s", f"times must increase in equal steps (the control step),"
                        f" got {t[k + 1]!r} after {t[k]!r}")
    nozzle = (np.stack([values[c] for c in NOZZLE_COLUMNS], axis=1) if NOZZLE_COLUMNS[0] in names else None)
    return Trace(time=t - t[0], command=np.asarray(values["crank_command_rad_per_s"]),
                 measured={c: np.asarray(values[c]) for c in measured_cols}, nozzle=nozzle, source=source)


def check_kind(kind: str) -> str:
    if kind not in KINDS:
        raise ParameterError("--hull", f"unknown hull {kind!r}; allowed: {', '.join(KINDS)}")
    return kind


# -- the model's predictions -----------------------------------------------------------------------
class TraceModel:
    """The simulator's prediction of every measured channel of ``traces`` for M coefficient sets at
    once (one batch of M x T vehicles; the batch is kept for the next call of the same size)."""

    def __init__(self, prototype: Prototype, traces: Sequence[Trace], kind: str = "surge", *,
                 physics_dt: float = 1e-3, motor_time_constant: float = 0.05, nthread: int | None = None):
        self.prototype, self.kind = prototype, check_kind(kind)
        physics_dt = limits.check("physics_dt", physics_dt, limits.OPTION_BOUNDS["physics_dt"], shown_as=repr(physics_dt))
        motor_time_constant = limits.check("motor_time_constant", motor_time_constant,
                                           limits.OPTION_BOUNDS["motor_time_constant"], shown_as=repr(motor_time_constant))
        self.traces = list(traces)
        if not self.traces:
            raise ParameterError("traces", "give at least one trace")
        dt = self.traces[0].dt
        for tr in self.traces:
            if abs(tr.dt - dt) > 1e-9 * dt:
                raise ParameterError("traces", f"every trace needs the same control step; {tr.source or 'a trace'} has"
                                     f" {tr.dt:g} s, the first {dt:g} s")
        self.dt = dt
        steps = dt / physics_dt
        if abs(steps - round(steps)) > 1e-6 or round(steps) < 1:
            raise ParameterError("physics_dt", f"the traces' step {dt:g} s must be a whole number of physics steps"
                                 f" of {physics_dt:g} s")
        self.frame_skip = int(round(steps))
        # one thread unless told: the batches here are small (2p + 1 vehicles per trace), and the
        # pool's hand-off per physics step cost more than the steps (4x slower at N = 3 on 2 cores)
        self.physics_dt, self.motor_time_constant = physics_dt, motor_time_constant
        self.nthread = 1 if nthread is None else nthread
        self.k_max = max(tr.time.size for tr in self.traces)
        T = len(self.traces)
        self.commands = np.zeros((T, self.k_max))
        self.nozzles = np.zeros((T, self.k_max, 2))
        for j, tr in enumerate(self.traces):
            self.commands[j, :tr.time.size] = tr.command
            if tr.nozzle is not None:
                self.nozzles[j, :tr.time.size] = tr.nozzle
        self._sims: dict[int, object] = {}
        self.runs = 0

    def _simulator(self, n: int):
        if n not in self._sims:
            self._sims.clear()  # one size at a time (least squares and CMA-ES each use one)
            self._sims[n] = make_simulator(self.prototype, n, backend="batch", kind=self.kind,
                                           physics_dt=self.physics_dt, motor_time_constant=self.motor_time_constant,
                                           nthread=self.nthread)
        return self._sims[n]

    def predict(self, values: Mapping[str, np.ndarray]) -> list[dict[str, np.ndarray]]:
        """``values`` {set_coefficients keyword: (M,)} -> per trace {channel: (M, K)} predictions."""
        m = max((np.size(v) for v in values.values()), default=1)
        T = len(self.traces)
        n = m * T
        sim = self._simulator(n)
        coeff = {k: np.repeat(np.broadcast_to(np.asarray(v, dtype=float), (m,)), T) for k, v in values.items()}
        sim.set_coefficients(None, **coeff)
        sim.reset()
        order = np.tile(np.arange(T), m)  # vehicle i runs trace i % T
        wanted = set().union(*(tr.measured for tr in self.traces))
        out = {c: np.zeros((n, self.k_max)) for c in wanted}
        dt = self.dt
        if self.kind == "surge":
            u_prev = sim.u.copy()
            self._record_surge(out, 0, sim.x, u_prev, np.zeros(n))
            for k in range(self.k_max - 1):
                sim.step(self.commands[order, k], self.frame_skip)
                u = sim.u.copy()
                self._record_surge(out, k + 1, sim.x, u, (u - u_prev) / dt)
                u_prev = u
        else:
            v_prev = sim.velocity
            self._record_free(out, 0, sim, np.zeros((n, 3)))
            for k in range(self.k_max - 1):
                sim.step(self.commands[order, k], self.frame_skip, self.nozzles[order, k])
                v = sim.velocity
                self._record_free(out, k + 1, sim, (v - v_prev) / dt)
                v_prev = v
        self.runs += 1
        res = []
        for j, tr in enumerate(self.traces):
            rows = np.arange(m) * T + j
            res.append({c: out[c][rows, :tr.time.size] for c in tr.measured})
        return res

    @staticmethod
    def _record_surge(out, k, x, u, acc) -> None:
        for c, v in (("x_m", x), ("u_m_per_s", u), ("accel_x_m_per_s2", acc)):
            if c in out:
                out[c][:, k] = v

    @staticmethod
    def _record_free(out, k, sim, acc) -> None:
        R = sim.rotation
        pos = sim.position
        body_v = np.einsum("nji,nj->ni", R, sim.velocity)
        euler = mat_to_euler(R)
        gyro = sim.angular_velocity
        sf = specific_force(R, acc) if k else np.einsum("nji,j->ni", R, np.array([0.0, 0.0, GRAVITY]))
        cols = {"x_m": pos[:, 0], "y_m": pos[:, 1], "z_m": pos[:, 2], "u_m_per_s": body_v[:, 0],
                "v_m_per_s": body_v[:, 1], "w_m_per_s": body_v[:, 2], "roll_rad": euler[:, 0],
                "pitch_rad": euler[:, 1], "yaw_rad": euler[:, 2], "accel_x_m_per_s2": sf[:, 0],
                "accel_y_m_per_s2": sf[:, 1], "accel_z_m_per_s2": sf[:, 2], "gyro_x_rad_per_s": gyro[:, 0],
                "gyro_y_rad_per_s": gyro[:, 1], "gyro_z_rad_per_s": gyro[:, 2]}
        for c in out:
            out[c][:, k] = cols[c]


def _difference(channel: str, pred: np.ndarray, meas: np.ndarray) -> np.ndarray:
    d = pred - meas
    if channel in ANGLES:  # a heading of pi and -pi is the same
        d = math.pi - np.mod(math.pi - d, 2.0 * math.pi)
    return d


# -- the fit -----------------------------------------------------------------------------------------
@dataclasses.dataclass
class Identification:
    """The fitted coefficients (SI), their standard errors and 95 % intervals, the channels'
    noise sigma_c, and the residuals per trace and channel."""

    names: tuple[str, ...]
    nominal: np.ndarray
    estimate: np.ndarray
    stderr: np.ndarray
    ci_low: np.ndarray
    ci_high: np.ndarray
    sigma: dict[str, float]
    residuals: list[dict[str, np.ndarray]]
    times: list[np.ndarray]
    cost: float
    dof: int
    evaluations: int
    method: str
    status: str
    kind: str
    prototype: str
    sources: list[str]

    @property
    def units(self) -> tuple[str, ...]:
        return tuple(PARAMETERS[n][1] for n in self.names)

    def rms(self) -> dict[str, float]:
        """RMS residual per channel (its unit)."""
        out = {}
        for c in self.sigma:
            r = np.concatenate([res[c][np.isfinite(res[c])] for res in self.residuals if c in res])
            out[c] = float(np.sqrt(np.mean(r * r))) if r.size else math.nan
        return out

    def to_dict(self) -> dict:
        return {
            "prototype": self.prototype, "hull": self.kind, "method": self.method, "traces": self.sources,
            "parameters": {n: {"initial": float(i), "estimate": float(e), "stderr": float(s), "ci95": [float(lo), float(hi)],
                               "unit": PARAMETERS[n][1]}
                           for n, i, e, s, lo, hi in zip(self.names, self.nominal, self.estimate, self.stderr,
                                                         self.ci_low, self.ci_high, strict=True)},
            "noise_sigma": self.sigma, "rms_residual": self.rms(), "weighted_cost": self.cost,
            "degrees_of_freedom": self.dof, "model_evaluations": self.evaluations, "status": self.status,
        }

    def table(self, true: Mapping[str, float] | None = None) -> str:
        """The identification table (a Markdown table; with ``true``, the true values too)."""
        head = "| coefficient | unit | initial |" + (" true |" if true else "") + " recovered | 95 % interval |"
        lines = [head, "|" + "---|" * (head.count("|") - 1)]
        for n, i, e, lo, hi in zip(self.names, self.nominal, self.estimate, self.ci_low, self.ci_high, strict=True):
            t = f" {true[n]:.5g} |" if true else ""
            lines.append(f"| {n} | {PARAMETERS[n][1]} | {i:.5g} |{t} {e:.5g} | [{lo:.5g}, {hi:.5g}] |")
        return "\n".join(lines)


class Identifier:
    """Everything one identification needs: the trace model, the fitted names, scales, bounds and
    the channels' noise; :meth:`residuals` maps trial coefficient sets to weighted residuals."""

    def __init__(self, prototype, traces: Sequence[Trace], names: Sequence[str], *, kind: str = "surge",
                 initial: Mapping[str, float] | None = None, sigma: Mapping[str, float] | None = None,
                 physics_dt: float = 1e-3, motor_time_constant: float = 0.05, nthread: int | None = None):
        self.prototype = load_prototype(prototype)
        self.names = parse_parameters(names)
        self.model = TraceModel(self.prototype, traces, kind, physics_dt=physics_dt,
                                motor_time_constant=motor_time_constant, nthread=nthread)
        self.traces = self.model.traces
        initial = dict(initial or {})
        for k in initial:
            if k not in self.names:
                raise ParameterError("--initial", f"{k!r} is not a fitted coefficient ({', '.join(self.names)})")
        self.x0 = np.array([float(initial.get(n, nominal_value(self.prototype, n, motor_time_constant)))
                            for n in self.names])
        self.lo = np.array([parameter_bounds(self.prototype, n)[0] for n in self.names])
        self.hi = np.array([parameter_bounds(self.prototype, n)[1] for n in self.names])
        self.scale = np.where(self.x0 != 0.0, np.abs(self.x0), 1.0)
        self.channels = sorted(set().union(*(tr.measured for tr in self.traces)))
        given = dict(sigma or {})
        for c, s in given.items():
            if c not in self.channels:
                raise ParameterError("--sigma", f"{c!r} is not a measured channel ({', '.join(self.channels)})")
            if not (isinstance(s, (int, float)) and s > 0 and math.isfinite(s)):
                raise ParameterError(f"--sigma {c}", f"must be > 0 ({CHANNELS[kind][c]}), got {s!r}")
        self.fixed_sigma = given
        # first pass: each channel weighted by a noise estimate from its second differences
        self.sigma = {c: given.get(c, self._first_sigma(c)) for c in self.channels}
        m = sum(tr.size for tr in self.traces)
        if m <= len(self.names):
            raise ParameterError("traces", f"need more measured values ({m}) than fitted coefficients ({len(self.names)})")
        self.m = m

    def _first_sigma(self, c: str) -> float:
        """A first noise estimate of channel ``c`` from the data alone: the second differences of
        consecutive samples, whose variance is 6 sigma^2 for white noise on a signal smooth at the
        sampling rate (an upper bound otherwise). Not the signal's spread: a channel that barely
        moves (a level vehicle's pitch) would then outweigh one that carries the fit (x)."""
        d2 = []
        for tr in self.traces:
            if c in tr.measured:
                v = tr.measured[c]
                ok = np.isfinite(v[2:]) & np.isfinite(v[1:-1]) & np.isfinite(v[:-2])
                d2.append((v[2:] - 2.0 * v[1:-1] + v[:-2])[ok])
        d = np.concatenate(d2) if d2 else np.zeros(0)
        s = float(np.sqrt(np.mean(d * d) / 6.0)) if d.size else 0.0
        return s if s > 0 else 1.0

    def raw(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Unweighted residuals (M, m) of scaled sets ``z`` (M, p), and each residual's channel index."""
        z = np.atleast_2d(z)
        theta = z * self.scale
        preds = self.model.predict({PARAMETERS[n][0]: theta[:, i] for i, n in enumerate(self.names)})
        parts, chan = [], []
        for tr, pred in zip(self.traces, preds, strict=True):
            for c in self.channels:
                if c not in tr.measured:
                    continue
                ok = np.isfinite(tr.measured[c])
                parts.append(_difference(c, pred[c][:, ok], tr.measured[c][ok]))
                chan.append(np.full(int(ok.sum()), self.channels.index(c)))
        return np.concatenate(parts, axis=1), np.concatenate(chan)

    def residuals(self, z: np.ndarray) -> np.ndarray:
        r, chan = self.raw(z)
        w = np.array([self.sigma[c] for c in self.channels])[chan]
        return r / w

    def jacobian(self, z: np.ndarray, rel_step: float = 2e-2) -> tuple[np.ndarray, np.ndarray]:
        """(weighted residuals (m,), their Jacobian (m, p) in scaled units), central differences
        of relative step ``rel_step``, the 2p + 1 points in one batch (one-sided at a bound).

        The step is wide on purpose: the shell's thrust is sampled at the physics steps' midpoints,
        so the trajectory is piecewise smooth in the shell's coefficients (V_e, C_s, C_tau), with
        small jumps each time an event crosses a midpoint (about every 0.1 % of V_e on an 8 s
        trace, docs/REALISM.md section 5); a step of a few per cent measures the slope of the
        envelope, not of one smooth piece."""
        p = z.size
        h = rel_step * np.maximum(np.abs(z), 1e-2)
        up = np.minimum(z + h, self.hi / self.scale)
        down = np.maximum(z - h, self.lo / self.scale)
        Z = np.repeat(z[None], 2 * p + 1, axis=0)
        for i in range(p):
            Z[1 + i, i], Z[1 + p + i, i] = up[i], down[i]
        R = self.residuals(Z)
        J = np.stack([(R[1 + i] - R[1 + p + i]) / (up[i] - down[i]) for i in range(p)], axis=1)
        return R[0], J

    def update_sigma(self, z: np.ndarray) -> None:
        """sigma_c^2 = S_c / (m_c (1 - p / m)) from the unweighted residuals at ``z`` (not for given channels)."""
        r, chan = self.raw(z)
        r = r[0]
        p = len(self.names)
        for i, c in enumerate(self.channels):
            if c in self.fixed_sigma:
                continue
            rc = r[chan == i]
            self.sigma[c] = max(float(np.sqrt(np.sum(rc * rc) / (rc.size * (1.0 - p / self.m)))), 1e-300)


def identify(prototype, traces: Sequence[Trace], names: Sequence[str] = ("C_d", "X_AM"), *, kind: str = "surge",
             method: str = "lsq", initial: Mapping[str, float] | None = None, sigma: Mapping[str, float] | None = None,
             physics_dt: float = 1e-3, motor_time_constant: float = 0.05, seed: int = 0,
             max_evaluations: int = 60, rel_step: float = 2e-2, nthread: int | None = None,
             progress: Callable[[str], None] | None = None) -> Identification:
    """Fit coefficients ``names`` (:data:`PARAMETERS`) of ``prototype`` to ``traces`` (module docstring)."""
    if method not in METHODS:
        raise ParameterError("--method", f"unknown method {method!r}; allowed: {', '.join(METHODS)}")
    if isinstance(max_evaluations, bool) or not isinstance(max_evaluations, int) or max_evaluations < 1:
        raise ParameterError("--max-evaluations", f"must be an integer >= 1, got {max_evaluations!r}")
    if not (0.0 < rel_step < 0.5):
        raise ParameterError("rel_step", f"must lie in (0, 0.5), got {rel_step!r}")
    idf = Identifier(prototype, traces, names, kind=kind, initial=initial, sigma=sigma, physics_dt=physics_dt,
                     motor_time_constant=motor_time_constant, nthread=nthread)
    say = progress or (lambda s: None)
    z = idf.x0 / idf.scale
    lo, hi = idf.lo / idf.scale, idf.hi / idf.scale
    z = np.clip(z, lo + 1e-9, hi - 1e-9)
    status = ""
    for stage in ("first pass", "second pass"):
        if method == "lsq":
            z, status = _least_squares(idf, z, lo, hi, rel_step, max_evaluations)
        else:
            z, status = _cma(idf, z, lo, hi, seed, max_evaluations)
        if idf.fixed_sigma.keys() >= set(idf.channels):
            break  # every sigma given: one pass is the fit
        idf.update_sigma(z)
        say(f"{stage}: " + ", ".join(f"{n} = {v:.5g}" for n, v in zip(idf.names, z * idf.scale, strict=True)))
    return _assess(idf, z, rel_step, method, status)


def intervals_at(prototype, traces: Sequence[Trace], estimate: Mapping[str, float], *, kind: str = "surge",
                 sigma: Mapping[str, float] | None = None, physics_dt: float = 1e-3, motor_time_constant: float = 0.05,
                 rel_step: float = 2e-2, nthread: int | None = None) -> Identification:
    """The intervals (and residuals) of coefficients ``estimate`` {name: SI value} on ``traces``
    without fitting: what the data's Fisher information says at that point."""
    values = parse_values(estimate)
    idf = Identifier(prototype, traces, list(values), kind=kind, initial=values, sigma=sigma, physics_dt=physics_dt,
                     motor_time_constant=motor_time_constant, nthread=nthread)
    return _assess(idf, idf.x0 / idf.scale, rel_step, "none", "evaluated, not fitted")


def _assess(idf: Identifier, z: np.ndarray, rel_step: float, method: str, status: str) -> Identification:
    r, J = idf.jacobian(z, rel_step)
    dof = idf.m - len(idf.names)
    # every channel's noise given: the weighted residuals have unit variance by assumption
    known = idf.fixed_sigma.keys() >= set(idf.channels)
    stderr, tq = jacobian_intervals(J / idf.scale[None, :], r, dof, known_variance=known)
    estimate = z * idf.scale
    preds = idf.model.predict({PARAMETERS[n][0]: estimate[i:i + 1] for i, n in enumerate(idf.names)})
    residuals = [{c: _difference(c, pred[c][0], tr.measured[c]) for c in tr.measured}
                 for tr, pred in zip(idf.traces, preds, strict=True)]
    return Identification(
        names=idf.names, nominal=idf.x0, estimate=estimate, stderr=stderr, ci_low=estimate - tq * stderr,
        ci_high=estimate + tq * stderr, sigma=dict(idf.sigma), residuals=residuals,
        times=[tr.time for tr in idf.traces], cost=float(r @ r), dof=dof, evaluations=idf.model.runs,
        method=method, status=status, kind=idf.model.kind, prototype=idf.prototype.name,
        sources=[tr.source for tr in idf.traces])


def _least_squares(idf: Identifier, z0, lo, hi, rel_step: float, max_evaluations: int):
    """Bounded least squares (trust-region reflective); residuals and Jacobian from one batch."""
    cache: dict = {}

    def evaluate(x):
        key = x.tobytes()
        if key not in cache:
            cache.clear()
            cache[key] = idf.jacobian(x, rel_step)
        return cache[key]

    res = least_squares(lambda x: evaluate(x)[0], z0, jac=lambda x: evaluate(x)[1], bounds=(lo, hi),
                        method="trf", x_scale=1.0, xtol=1e-8, ftol=1e-10, gtol=1e-10, max_nfev=max_evaluations)
    return res.x, str(res.message)


def _cma(idf: Identifier, z0, lo, hi, seed: int, max_evaluations: int):
    """CMA-ES on the weighted cost, one batch of the population per generation."""
    import cma  # the optimize extra

    opts = {"bounds": [list(lo), list(hi)], "seed": int(seed) + 1, "verbose": -9, "maxiter": max_evaluations,
            "tolfun": 1e-9, "tolx": 1e-6}
    es = cma.CMAEvolutionStrategy(list(z0), 0.1, opts)
    while not es.stop():
        Z = np.asarray(es.ask())
        R = idf.residuals(Z)
        es.tell(list(Z), list(np.sum(R * R, axis=1)))
    stop = ", ".join(f"{k}" for k in es.stop())
    return np.asarray(es.result.xbest, dtype=float), f"CMA-ES stopped: {stop}"


# -- synthetic traces --------------------------------------------------------------------------------
def staircase_command(duration: float, dt: float, *, low: float = 3.0, high: float = 12.0, hold: float = 2.0,
                      seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(times, crank commands) of a seeded random staircase between ``low`` and ``high`` rad/s,
    a new level every ``hold`` s: an input that excites both the transients and the cruise."""
    k = int(round(duration / dt)) + 1
    t = dt * np.arange(k)
    levels = np.random.default_rng(seed).uniform(low, high, size=int(math.ceil(duration / hold)) + 1)
    return t, levels[np.minimum((t / hold).astype(int), levels.size - 1)]


def synthesize_trace(prototype, command: tuple[np.ndarray, np.ndarray], *, kind: str = "surge",
                     coefficients: Mapping[str, float] | None = None, noise: Mapping[str, float],
                     seed: int = 0, physics_dt: float = 1e-3, motor_time_constant: float = 0.05,
                     nozzle: np.ndarray | None = None) -> Trace:
    """The trace the simulator makes with ``coefficients`` (PARAMETERS names, SI) for ``command``
    (times, rad/s), measured on the channels of ``noise`` {channel: white noise sigma (its unit)}."""
    p = load_prototype(prototype)
    t, u = (np.asarray(a, dtype=float) for a in command)
    for c in noise:
        if c not in CHANNELS[check_kind(kind)]:
            raise ParameterError("noise", f"unknown channel {c!r} for the {kind} hull")
    zeros = {c: np.zeros_like(t) for c in noise}
    base = Trace(time=t, command=u, measured=zeros, nozzle=nozzle)
    model = TraceModel(p, [base], kind, physics_dt=physics_dt, motor_time_constant=motor_time_constant)
    values = {PARAMETERS[n][0]: np.array([float(v)]) for n, v in parse_values(coefficients or {}).items()}
    pred = model.predict(values)[0]
    rng = np.random.default_rng(seed)
    measured = {c: pred[c][0] + s * rng.standard_normal(t.size) for c, s in noise.items()}
    return Trace(time=t, command=u, measured=measured, nozzle=nozzle, source=f"synthetic(seed={seed})")


def parse_values(values: Mapping[str, float], key: str = "--fit") -> dict[str, float]:
    """{coefficient name in any spelling: value} -> {PARAMETERS key: value}; a bad or repeated name
    raises under ``key``."""
    if not values:
        return {}  # no coefficient changed (parse_parameters refuses an empty list of names)
    names = parse_parameters(list(values), key)
    return {n: float(v) for n, v in zip(names, values.values(), strict=True)}


# -- output ------------------------------------------------------------------------------------------
def plot_residuals(result: Identification, path) -> Path:
    """The residuals per channel against time, one line per trace, with the +-2 sigma_c band (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    chans = list(result.sigma)
    fig, axes = plt.subplots(len(chans), 1, figsize=(8, 2.2 * len(chans) + 0.6), sharex=True, squeeze=False)
    for ax, c in zip(axes[:, 0], chans, strict=True):
        for j, (t, res) in enumerate(zip(result.times, result.residuals, strict=True)):
            if c in res:
                ax.plot(t, res[c], lw=0.8, label=f"trace {j + 1}")
        s = result.sigma[c]
        ax.axhspan(-2 * s, 2 * s, color="0.85", zorder=0, label="+-2 sigma")
        ax.set_ylabel(f"{c}\nresidual")
    parts = [f"{n} = {e:.4g} +- {(hi - e):.2g}" for n, e, hi in zip(result.names, result.estimate, result.ci_high,
                                                                    strict=True)]
    lines = [", ".join(parts[i:i + 3]) for i in range(0, len(parts), 3)]
    axes[0, 0].set_title(f"{result.prototype} ({result.kind}), 95 %: " + "\n".join(lines), fontsize=9)
    axes[0, 0].legend(loc="upper right", fontsize=7)
    axes[-1, 0].set_xlabel("time (s)")
    fig.tight_layout()
    out = atomic_savefig(fig, path, dpi=110)
    plt.close(fig)
    return out


def write_result(result: Identification, path) -> tuple[Path, Path | None]:
    """The JSON at ``path`` and the residual plot beside it (same name, .png; None without matplotlib)."""
    out = atomic_write_json(path, result.to_dict())
    try:
        png = plot_residuals(result, Path(path).with_suffix(".png"))
    except ModuleNotFoundError:
        png = None
    return out, png


def write_trace(trace: Trace, path) -> Path:
    return atomic_write_text(path, trace.to_csv())


__all__ = ["CHANNELS", "INPUT_COLUMNS", "Identification", "Identifier", "KINDS", "METHODS", "NOZZLE_COLUMNS",
           "PARAMETERS", "Trace", "TraceModel", "identify", "intervals_at", "parse_parameters", "parse_trace", "plot_residuals",
           "read_trace", "staircase_command", "synthesize_trace", "write_result", "write_trace"]
