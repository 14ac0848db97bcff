"""The performance profile of paper Fig 21 (mean speed against pulsation frequency) and its analysis.

The protocol (grid, run length, claims) is :mod:`softjet_env.paper.protocol`'s. :func:`profile` and
:func:`profile_many` run it: all the frequencies of one prototype as the vehicles of ONE
N-vehicle simulator (:func:`softjet_env.sim.sweep.batch_simulator_class`: N MjData of one MuJoCo
model, or ``mujoco.batch``), several prototypes one simulator each. :class:`Profile` holds the result, and the analysis helpers say where the maximum is,
whether a frequency range lies on the rising or the falling branch, and where the low-frequency
minimum lies.

The last section of this module, the general batch runner (:func:`run_batch`) and its worker
threads, is not about the paper: it moves to ``softjet_env/sim/sweep.py``.
"""

from __future__ import annotations

import dataclasses
import math
import os
import threading
import time
from collections.abc import Sequence
from concurrent.futures import FIRST_EXCEPTION, ThreadPoolExecutor, wait
from pathlib import Path

import numpy as np

from ..atomic_files import atomic_savefig, atomic_write_json
from ..envs.core import interval_energy
from ..errors import ParameterError
from ..limits import check_crank_speed
from ..physics.energy import (
    G_STANDARD,
    EnergyConstants,
    cost_of_transport,
    finite_or_none,
    propulsive_efficiency,
)
from ..prototypes.prototype import Prototype, load_prototype
from ..sim.sweep import batch_simulator_class
from .mean_speed import mean_speed_reading, run_steady
from .protocol import PAPER_SECONDS, PHYSICS_DT, check_frequencies, paper_frequencies


# --------------------------------------------------------------------------------------------
@dataclasses.dataclass
class Profile:
    """One prototype's profile: per frequency the crank speed, the mean speed and the pulse rate.

    ``freqs`` (pps, the commanded pulsation frequencies), ``omegas`` (rad/s, the commanded free
    crank speeds), ``mean_speed`` (m/s, x(T)/T), ``pulse_rate`` (pps, pulses counted over the run
    divided by T: below the commanded frequency by the start-up), ``seconds`` T (s).
    With ``reading="steady"`` ``mean_speed`` is the steady cycle average, ``pulse_rate`` the
    steady cycle rate and ``seconds`` the longest run (:mod:`softjet_env.paper.mean_speed`).

    With ``energy=True`` (docs/ENERGY.md): ``jet_energy`` int P_jet dt and ``useful_work``
    int tau U dt (J) per run, accumulated over every physics step, and ``mass`` M_th (kg); then
    :attr:`cost_of_transport` E_jet / (M_th x(T)) (J/kg/m), :attr:`dimensionless_cost`
    (COT / g) and :attr:`propulsive_efficiency` (useful work / jet energy).
    """

    prototype: str
    freqs: np.ndarray
    omegas: np.ndarray
    mean_speed: np.ndarray
    pulse_rate: np.ndarray
    seconds: float
    physics_dt: float
    f_sync: float
    motor_range_pps: tuple[float, float] | None = None
    wall_time: float = 0.0
    jet_energy: np.ndarray | None = None
    useful_work: np.ndarray | None = None
    mass: float | None = None
    #: The mean-speed reading (docs/MODEL.md section 3b): "run" (x(T)/T) or "steady" (the steady
    #: cycle average; then ``converged`` and ``steady_seconds``, the simulated time per run).
    reading: str = "run"
    converged: np.ndarray | None = None
    steady_seconds: np.ndarray | None = None
    #: L/D of each run's last completed pulse (-): ejected column length over nozzle diameter
    #: (docs/MODEL.md section 4); None for the steady reading.
    stroke_ratio: np.ndarray | None = None

    # -- energy (docs/ENERGY.md) ------------------------------------------------------------------
    @property
    def has_energy(self) -> bool:
        return self.jet_energy is not None

    @property
    def cost_of_transport(self) -> np.ndarray:
        """E_jet / (M_th x(T)) per run (J/kg/m); inf for a run that did not move forward."""
        return cost_of_transport(self.jet_energy, self.mass, self.mean_speed * self.seconds)

    @property
    def dimensionless_cost(self) -> np.ndarray:
        """P_jet / (M_th g U) per run (-), the cost of transport over g."""
        return self.cost_of_transport / G_STANDARD

    @property
    def propulsive_efficiency(self) -> np.ndarray:
        """int tau U dt / int P_jet dt per run (-); 0 without jet energy or for a run that did not
        move forward (:func:`~softjet_env.physics.energy.propulsive_efficiency`)."""
        return propulsive_efficiency(self.useful_work, self.jet_energy, self.mean_speed * self.seconds)

    # -- analysis -----------------------------------------------------------------------------
    @property
    def argmax_index(self) -> int:
        return int(np.argmax(self.mean_speed))

    @property
    def argmax_frequency(self) -> float:
        """Grid frequency of the largest mean speed (pps)."""
        return float(self.freqs[self.argmax_index])

    @property
    def max_speed(self) -> float:
        return float(self.mean_speed[self.argmax_index])

    def peak_frequency(self) -> float:
        """The maximum refined by the vertex of a parabola through the grid maximum and its
        neighbours (pps); the grid maximum itself at the ends of the grid."""
        return peak_frequency(self.freqs, self.mean_speed)

    def branch(self, lo: float, hi: float) -> str:
        """Where [lo, hi] lies on the profile: see :func:`classify_branch`."""
        return classify_branch(self.freqs, self.mean_speed, lo, hi)

    def low_frequency_minimum(self) -> tuple[float, float]:
        """(frequency pps, mean speed m/s) of the minimum on the low-frequency side of the maximum."""
        return low_frequency_minimum(self.freqs, self.mean_speed)

    def first_local_maximum(self) -> tuple[float, float] | None:
        """(frequency pps, mean speed m/s) of the lowest-frequency interior local maximum, or None."""
        return first_local_maximum(self.freqs, self.mean_speed)

    def to_dict(self) -> dict:
        f_min, v_min = self.low_frequency_minimum()
        out = {
            "prototype": self.prototype,
            "seconds": self.seconds,
            "physics_dt": self.physics_dt,
            "frequencies_pps": self.freqs.tolist(),
            "crank_speed_rad_per_s": self.omegas.tolist(),
            "mean_speed_m_per_s": self.mean_speed.tolist(),
            "measured_pulse_rate_pps": self.pulse_rate.tolist(),
            "argmax_frequency_pps": self.argmax_frequency,
            "max_mean_speed_m_per_s": self.max_speed,
            "peak_frequency_pps": self.peak_frequency(),
            "f_sync_pps": self.f_sync,
            "low_frequency_minimum": {"frequency_pps": f_min, "mean_speed_m_per_s": v_min},
            "wall_time_s": self.wall_time,
            "mean_speed_reading": self.reading,
        }
        if self.stroke_ratio is not None:
            out["stroke_ratio_last_pulse"] = self.stroke_ratio.tolist()
        if self.converged is not None:
            out["converged"] = self.converged.tolist()
            out["steady_seconds"] = self.steady_seconds.tolist()
        if self.has_energy:
            cot = self.cost_of_transport
            finite = np.isfinite(cot) & (self.mean_speed > 0)
            i = int(np.argmin(np.where(finite, cot, np.inf))) if finite.any() else None
            out["energy"] = {
                "mass_kg": self.mass,
                "jet_energy_J": self.jet_energy.tolist(),
                "useful_work_J": self.useful_work.tolist(),
                "cost_of_transport_J_per_kg_m": finite_or_none(cot),
                "dimensionless_cost": finite_or_none(self.dimensionless_cost),
                "propulsive_efficiency": self.propulsive_efficiency.tolist(),
                "min_cost_of_transport": None if i is None else {
                    "frequency_pps": float(self.freqs[i]), "cost_of_transport_J_per_kg_m": float(cot[i])},
                "efficiency_at_max_speed": float(self.propulsive_efficiency[self.argmax_index]),
                # None when even the fastest run did not move forward (zero distance: inf)
                "cost_of_transport_at_max_speed_J_per_kg_m": finite_or_none(cot[self.argmax_index]),
            }
        if self.motor_range_pps:
            lo, hi = self.motor_range_pps
            out["motor_range_pps"] = [lo, hi]
            lo, hi = max(lo, float(self.freqs[0])), min(hi, float(self.freqs[-1]))
            if lo < hi:
                out["motor_range_on_grid_pps"] = [lo, hi]
                out["motor_range_branch"] = self.branch(lo, hi)
        return out

    def to_csv(self) -> str:
        head = "frequency_pps,crank_speed_rad_per_s,mean_speed_m_per_s,measured_pulse_rate_pps"
        if self.has_energy:
            head += ",jet_energy_J,cost_of_transport_J_per_kg_m,propulsive_efficiency"
        lines = [head]
        for i, (f, w, v, r) in enumerate(zip(self.freqs, self.omegas, self.mean_speed, self.pulse_rate, strict=True)):
            line = f"{f:.6g},{w:.9g},{v:.9g},{r:.9g}"
            if self.has_energy:
                line += f",{self.jet_energy[i]:.9g},{self.cost_of_transport[i]:.9g},{self.propulsive_efficiency[i]:.9g}"
            lines.append(line)
        return "\n".join(lines) + "\n"


def plot_profile(prof: Profile, png) -> tuple:
    """The profile against the measured pulse rate as a PNG, with its :meth:`Profile.to_dict` as JSON
    beside it (same stem), both atomically: mean speed (Fig 21) and, for an energy profile, the
    cost of transport (J/kg/m) and the propulsive efficiency. Returns (png path, json path)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    png = Path(png)
    rows = 3 if prof.has_energy else 1
    fig, axes = plt.subplots(rows, 1, figsize=(6.4, 2.4 * rows + 0.6), sharex=True, squeeze=False)
    axes = axes[:, 0]
    rate = prof.pulse_rate
    axes[0].plot(rate, prof.mean_speed * 100.0, "o-", ms=3)
    axes[0].set_ylabel("mean speed (cm/s)")
    axes[0].set_title(f"{prof.prototype}: {prof.seconds:g} s runs from rest (cf. paper Fig 21)")
    if prof.has_energy:
        cot = np.where(np.isfinite(prof.cost_of_transport), prof.cost_of_transport, np.nan)
        axes[1].plot(rate, cot, "o-", ms=3, color="C1")
        axes[1].set_ylabel("jet cost of transport\n(J/kg/m)")
        axes[2].plot(rate, prof.propulsive_efficiency, "o-", ms=3, color="C2")
        axes[2].set_ylabel("propulsive efficiency")
    axes[-1].set_xlabel("measured pulse rate (pps)")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    atomic_savefig(fig, png, dpi=120)
    plt.close(fig)
    js = atomic_write_json(png.with_suffix(".json"), prof.to_dict())
    return png, js


def peak_frequency(freqs, speeds) -> float:
    f = np.asarray(freqs, float)
    v = np.asarray(speeds, float)
    i = int(np.argmax(v))
    if i == 0 or i == f.size - 1:
        return float(f[i])
    x0, x1, x2 = f[i - 1: i + 2]
    y0, y1, y2 = v[i - 1: i + 2]
    denom = (x0 - x1) * (x0 - x2) * (x1 - x2)
    a = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / denom
    b = (x2 * x2 * (y0 - y1) + x1 * x1 * (y2 - y0) + x0 * x0 * (y1 - y2)) / denom
    if a >= 0.0:
        return float(f[i])
    return float(np.clip(-b / (2.0 * a), x0, x2))


def classify_branch(freqs, speeds, lo: float, hi: float, *, tol: float = 0.02) -> str:
    """Classify the frequency range [lo, hi] on a profile.

    Returns ``"rising"`` when the mean speed grows across the range (its largest value at the top
    end, no drop larger than ``tol`` times the range's speed spread between neighbouring grid
    points), ``"falling"`` in the mirror case, ``"peak inside"`` when the range's largest value is
    interior (the maximum lies in the range), ``"minimum inside"`` when the smallest is interior
    and ``"mixed"`` otherwise. The profile is linearly interpolated at lo and hi, so the ends count
    even off the grid. A range outside the profile's frequencies is an error.
    """
    f = np.asarray(freqs, float)
    v = np.asarray(speeds, float)
    if f.size < 2 or np.any(np.diff(f) <= 0):
        raise ParameterError("freqs", "need at least two strictly increasing frequencies")
    if not (lo < hi):
        raise ParameterError("range", f"need low < high, got [{lo}, {hi}]")
    if lo < f[0] - 1e-12 or hi > f[-1] + 1e-12:
        raise ParameterError("range", f"[{lo}, {hi}] pps is not within the profile's {f[0]}..{f[-1]} pps")
    inner = (f > lo) & (f < hi)
    fs = np.concatenate([[lo], f[inner], [hi]])
    vs = np.interp(fs, f, v)
    spread = float(vs.max() - vs.min())
    if spread == 0.0:
        return "mixed"
    d = np.diff(vs)
    slack = tol * spread
    if vs[-1] == vs.max() and np.all(d >= -slack):
        return "rising"
    if vs[0] == vs.max() and np.all(d <= slack):
        return "falling"
    k = int(np.argmax(vs))
    if 0 < k < vs.size - 1:
        return "peak inside"
    k = int(np.argmin(vs))
    if 0 < k < vs.size - 1:
        return "minimum inside"
    return "mixed"


def first_local_maximum(freqs, speeds) -> tuple[float, float] | None:
    """(frequency, mean speed) of the first grid point above its left neighbour and not below its
    right one (an interior local maximum), from the low end; None on a monotone profile. Under the
    ratchet this is the synchronization peak, before the drop to one pulse every two revolutions
    (docs/MODEL.md section 3a)."""
    f = np.asarray(freqs, float)
    v = np.asarray(speeds, float)
    for i in range(1, f.size - 1):
        if v[i] > v[i - 1] and v[i] >= v[i + 1]:
            return float(f[i]), float(v[i])
    return None


def low_frequency_minimum(freqs, speeds) -> tuple[float, float]:
    """(frequency, mean speed) of the smallest mean speed at or below the maximum's frequency."""
    f = np.asarray(freqs, float)
    v = np.asarray(speeds, float)
    i = int(np.argmax(v))
    j = int(np.argmin(v[: i + 1]))
    return float(f[j]), float(v[j])


class EnergyAccumulator:
    """Per-vehicle jet energy and useful work (J) over a batch run, from every interval's per-step
    arrays (:func:`softjet_env.envs.core.interval_energy`, the environments' own accounting)."""

    def __init__(self, prototype: Prototype, n: int):
        self.constants = EnergyConstants.from_prototype(prototype)
        self.jet_energy = np.zeros(n)
        self.useful_work = np.zeros(n)

    def __call__(self, res, u_before) -> None:
        jet, useful, _ = interval_energy(res, u_before, self.constants)
        self.jet_energy += jet.sum(axis=0) * res.dt
        self.useful_work += useful * (res.thrust.shape[0] * res.dt)


def _profile_one(p: Prototype, freqs, seconds, physics_dt, motor_time_constant, report,
                 energy: bool = False, mean_speed: str | None = None) -> Profile:
    t0 = time.perf_counter()
    reading = mean_speed_reading(p, mean_speed)
    omegas = np.asarray(p.omega_for_pulse_rate(freqs), float)
    # Report progress per simulated second of the whole batch (not per chunk: fewer messages).
    acc = [0.0]

    def progress(s):
        acc[0] += s
        if report is not None and acc[0] >= 0.5:
            report(acc[0])
            acc[0] = 0.0

    if reading == "steady":
        res = run_steady(p, omegas, physics_dt=physics_dt, motor_time_constant=motor_time_constant)
        if report is not None:
            report(seconds)  # the bar counts the nominal run; the steady runs' length varies
        return Profile(
            prototype=p.name, freqs=np.asarray(freqs, float), omegas=omegas, mean_speed=res.mean_speed,
            pulse_rate=res.pulse_rate, seconds=float(res.seconds.max()), physics_dt=physics_dt,
            f_sync=p.f_sync, motor_range_pps=p.motor_range_pps, wall_time=time.perf_counter() - t0,
            reading=reading, converged=res.converged, steady_seconds=res.seconds)
    energies = EnergyAccumulator(p, omegas.size) if energy else None
    final: dict = {}
    x, pulses, _, _ = run_batch(p, omegas, seconds, physics_dt=physics_dt, motor_time_constant=motor_time_constant,
                                progress=progress, accumulate=energies, final=final)
    if report is not None and acc[0] > 0:
        report(acc[0])
    n_steps = int(round(seconds / physics_dt))
    duration = n_steps * physics_dt
    return Profile(
        prototype=p.name, freqs=np.asarray(freqs, float), omegas=omegas, mean_speed=x / duration,
        pulse_rate=pulses / duration, seconds=duration, physics_dt=physics_dt, f_sync=p.f_sync,
        motor_range_pps=p.motor_range_pps, wall_time=time.perf_counter() - t0,
        jet_energy=None if energies is None else energies.jet_energy,
        useful_work=None if energies is None else energies.useful_work,
        mass=p.mass if energy else None, stroke_ratio=final["stroke_ratio"],
    )


def profile(prototype, freqs=None, seconds: float = PAPER_SECONDS, *, physics_dt: float = PHYSICS_DT,
            motor_time_constant: float = 0.05, progress: bool = True, energy: bool = False,
            mean_speed: str | None = None) -> Profile:
    """The Fig 21 sweep of one prototype (name, TOML path or Prototype), all runs in one batch;
    ``energy`` adds the jet energy, cost of transport and efficiency per run. ``mean_speed``:
    ``"run"`` (x(T)/T of ``seconds`` from rest, the paper's) or ``"steady"`` (the steady cycle
    average, docs/MODEL.md section 3b); None takes the prototype's ``[model] mean_speed``."""
    return profile_many([prototype], freqs, seconds, physics_dt=physics_dt,
                        motor_time_constant=motor_time_constant, progress=progress, energy=energy,
                        mean_speed=mean_speed)[0]


def profile_many(prototypes: Sequence, freqs=None, seconds: float = PAPER_SECONDS, *,
                 physics_dt: float = PHYSICS_DT, motor_time_constant: float = 0.05, progress: bool = True,
                 workers: int | None = None, energy: bool = False, mean_speed: str | None = None) -> list[Profile]:
    """Profiles of several prototypes, one N-vehicle simulator each (``energy``, ``mean_speed``: see
    :func:`profile`; the steady reading has no energy accounting).

    ``workers`` threads run the batches side by side (default: one per prototype on more than
    one CPU; 1 runs them one after the other).
    """
    protos = [load_prototype(p) for p in prototypes]
    if not protos:
        return []
    freqs = paper_frequencies() if freqs is None else check_frequencies(freqs)
    n_steps = _check_run(seconds, physics_dt)

    for p in protos:
        if energy and mean_speed_reading(p, mean_speed) == "steady":
            raise ParameterError("energy", f"the energy profile needs mean_speed 'run'; {p.name} reads 'steady'")
    for p in protos:  # the crank speed each frequency needs must be one the simulator allows
        for f, w in zip(freqs, np.atleast_1d(p.omega_for_pulse_rate(freqs)), strict=True):
            check_crank_speed("freqs", float(w), physics_dt,
                              shown_as=f"{float(f)!r} pps ({p.name} needs {float(w):.4g} rad/s)")
    if workers is None:
        # One thread per prototype on more than one core: the batches release the GIL while they
        # step, and a thread costs nothing to start.
        workers = len(protos) if (os.cpu_count() or 1) > 1 else 1
    workers = max(1, min(int(workers), len(protos)))
    names = ", ".join(p.name for p in protos)
    total = len(protos) * freqs.size * n_steps * physics_dt
    bar = _progress_bar(total, f"profile {names} ({len(protos) * freqs.size} runs)", progress)
    t0 = time.perf_counter()
    try:
        if workers == 1:
            out = []
            for p in protos:
                report = (lambda s: _advance(bar, s * freqs.size)) if bar is not None else None
                out.append(_profile_one(p, freqs, seconds, physics_dt, motor_time_constant, report, energy,
                                        mean_speed))
        else:
            out = _run_parallel(protos, freqs, seconds, physics_dt, motor_time_constant, workers, bar, energy,
                                mean_speed)
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - t0
    for prof in out:
        prof.wall_time = wall
    return out


# ============================================================================================
# The general batch runner: "run these N vehicles at these constant crank speeds and coefficients
# for T seconds on the batched simulator, in chunks, optionally on worker threads". Nothing in
# it is about the paper; it moves to softjet_env/sim/sweep.py (being written with Ray), after which
# profile_many and fitting call that module instead.
# ============================================================================================
#: Physics steps per chunk (the crank command is constant; this only sets how often the progress
#: bar moves and the actuator's vectorized interval length). 250 rather than 50: the event walk
#: then runs five times less often for the same events, 0.6 instead of 1.0 us a vehicle-step at
#: 41 vehicles; the results move by ~1e-14 relative (the interval origin's rounding,
#: docs/SCALING.md "Speed").
_CHUNK = 250


def _progress_bar(total: float, desc: str, enabled: bool):
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        return None
    return tqdm(total=total, desc=desc, unit="sim s", leave=True, dynamic_ncols=True, mininterval=0.5,
                bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} {unit} [{elapsed}<{remaining}]")


def _advance(bar, amount: float) -> None:
    bar.update(max(0.0, min(amount, bar.total - bar.n)))


def _check_run(seconds: float, physics_dt: float) -> int:
    if not (math.isfinite(seconds) and seconds > 0):
        raise ParameterError("seconds", f"must be > 0 s, got {seconds!r}")
    if not (math.isfinite(physics_dt) and physics_dt > 0):
        raise ParameterError("physics_dt", f"must be > 0 s, got {physics_dt!r}")
    n = int(round(seconds / physics_dt))
    if n < 1:
        raise ParameterError("seconds", "must be at least one physics step long")
    return n


def run_batch(prototype: Prototype, omegas, seconds: float, *, physics_dt: float = 1e-3,
              motor_time_constant: float = 0.05, coefficients: dict | None = None,
              sample_every: int | None = None, nthread: int | None = 1, progress=None, accumulate=None,
              final: dict | None = None):
    """Run ``len(omegas)`` vehicles of one prototype from rest in ONE N-vehicle simulator (sim/sweep.batch_simulator_class).

    The general batch runner (not about the paper): it moves to ``softjet_env/sim/sweep.py``,
    together with the worker threads below.

    ``coefficients`` maps the simulator's set_coefficients names (c_s, v_e, c_tau, c_d, added_mass)
    to per-vehicle arrays. ``sample_every`` (physics steps) also records the hull speeds every
    that many steps. ``progress`` is called with the simulated seconds of each chunk,
    ``accumulate(result, u_before)`` with each chunk's IntervalResult (per-step arrays, with the
    hull speeds) and the speeds before it (e.g. :class:`EnergyAccumulator`). ``final``, a dict, gets
    ``"stroke_ratio"``: each vehicle's last completed pulse's L/D at the end (-).
    Returns (x(T), pulses, t_samples or None, U samples (n_samples, N) or None).
    """
    n_steps = _check_run(seconds, physics_dt)
    omegas = np.asarray(omegas, float)
    b = batch_simulator_class()(prototype, omegas.size, physics_dt=physics_dt,
                     motor_time_constant=motor_time_constant, nthread=nthread)
    if coefficients:
        b.set_coefficients(**coefficients)
    b.reset()
    chunk = int(sample_every) if sample_every else _CHUNK
    done = 0
    times, speeds = [], []
    while done < n_steps:
        k = min(chunk, n_steps - done)
        u_before = b.u.copy() if accumulate is not None else None
        res = b.step(omegas, k)
        if accumulate is not None:
            accumulate(res, u_before)
        done += k
        if sample_every:
            times.append(done * physics_dt)
            speeds.append(b.u.copy())
        if progress is not None:
            progress(k * physics_dt)
    x = b.x.copy()
    pulses = b.actuator.pulses.copy()
    if final is not None:
        final["stroke_ratio"] = b.shell.stroke_ratio
    if sample_every:
        return x, pulses, np.asarray(times), np.asarray(speeds)
    return x, pulses, None, None


def _run_parallel(protos, freqs, seconds, physics_dt, motor_time_constant, workers, bar, energy=False,
                  mean_speed=None):
    """The prototypes' batches side by side on ``workers`` threads of this process.

    ``mujoco.batch`` releases the GIL while it steps (about 80 % of a batch's time, docs/SCALING.md
    "Speed"), so one prototype's shell model and bookkeeping run while another's hulls step, and
    no interpreter has to start and import the package (about 1.3 CPU-s each, which the worker
    processes this replaced paid three times). Each batch runs on one MuJoCo thread, as in
    process, so the numbers are the in-process ones bit for bit (tests/test_profile.py).
    """
    lock = threading.Lock()
    stop = threading.Event()  # set when the caller is interrupted: the others stop at their next report

    def run(p):
        def report(s):
            if stop.is_set():
                raise _Stopped
            if bar is not None:
                with lock:
                    _advance(bar, s * freqs.size)

        return _profile_one(p, freqs, seconds, physics_dt, motor_time_constant, report, energy, mean_speed)

    with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="profile") as pool:
        futures = [pool.submit(run, p) for p in protos]
        try:
            done, _ = wait(futures, return_when=FIRST_EXCEPTION)
            for f in done:
                if f.exception() is not None:
                    raise f.exception()
            return [f.result() for f in futures]
        except BaseException:  # an error or Ctrl-C: do not wait for the other batches to finish
            stop.set()
            for f in futures:
                f.cancel()
            raise


class _Stopped(Exception):
    """Raised in a profile thread once another one failed or the caller was interrupted."""


