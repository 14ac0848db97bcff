"""Calibration of the coefficients the paper's tables omit (docs/MODEL.md section 7).

* C_s: the stretch coefficient such that one full crank pull ejects the measured maximum volume
  (P1 59 mL, P2 100 mL, P3 120 mL).
* C_tau: the loaded crank-speed factor such that Prototype-3, driven at omega = 7.65 rad/s,
  pulses at 1.13 pps. It is found on the simulated actuator, so an idle (slack) wait, if any,
  is accounted for; without one it equals the closed form 1 / (omega / (pi f) - 1).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from ..atomic_files import atomic_write_text
from ..errors import ParameterError
from ..physics.actuator import Actuator
from ..prototypes.prototype import Prototype, load_prototype, resolve_prototype_path


def calibrate_stretch(prototype: Prototype, max_ejected_volume: float) -> float:
    """C_s (-) such that ``prototype.max_ejected_volume`` equals ``max_ejected_volume`` (m^3)."""
    p = prototype
    cs_max = p.geometric_limit / (2.0 * p.crank_length)
    reachable = float(p.ejected_volume(p.geometric_limit))
    if not (0.0 < max_ejected_volume < reachable):
        raise ParameterError(
            "max_ejected_volume",
            f"must lie in (0, {reachable * 1e6:.1f}) mL, the most this geometry can eject before"
            f" its geometric limit; got {max_ejected_volume * 1e6:.1f} mL",
        )
    return float(
        brentq(
            lambda cs: float(p.ejected_volume(2.0 * cs * p.crank_length)) - max_ejected_volume,
            1e-9,
            cs_max,
            xtol=1e-14,
        )
    )


def release_times(prototype: Prototype, omega: float, seconds: float = 12.0, dt: float = 1e-3,
                  motor_time_constant: float = 0.0) -> np.ndarray:
    """Times (s) at which each contraction ends (alpha = pi) at a constant crank speed."""
    act = Actuator(prototype, 1, motor_time_constant=motor_time_constant)
    times = []
    steps = max(1, int(round(0.05 / dt)))
    last = 0
    for _ in range(int(round(seconds / (steps * dt)))):
        act.advance(omega, dt, steps)
        if act.pulses[0] != last:
            last = int(act.pulses[0])
            times.append(float(act.time[0] - act.time_since_release[0]))
    return np.asarray(times)


def steady_pulse_rate(prototype: Prototype, omega: float, **kwargs) -> float:
    """Pulse rate (pps) in the periodic regime: 1 / (mean spacing of the late releases)."""
    times = release_times(prototype, omega, **kwargs)
    if times.size < 4:
        raise ParameterError("omega", f"too slow to pulse repeatedly: {omega!r} rad/s")
    late = times[times.size // 2:]
    return float((late.size - 1) / (late[-1] - late[0]))


def calibrate_loaded_speed(prototype: Prototype, omega: float, pulse_rate: float) -> float:
    """C_tau (-) such that the simulated steady pulse rate at ``omega`` equals ``pulse_rate``."""
    closed_form = 1.0 / (omega / (math.pi * pulse_rate) - 1.0)
    if not (0.0 < closed_form <= 1.0):
        raise ParameterError(
            "pulse_rate",
            f"{pulse_rate} pps at {omega} rad/s needs C_tau = {closed_form:.3f}, outside (0, 1]",
        )

    def residual(c_tau: float) -> float:
        return steady_pulse_rate(prototype.replace(c_tau=c_tau), omega) - pulse_rate

    lo, hi = 0.2, 1.0
    if residual(hi) < 0.0:
        raise ParameterError("pulse_rate", f"{pulse_rate} pps is not reachable at {omega} rad/s")
    return float(brentq(residual, lo, hi, xtol=1e-7))


def calibrate_prototype(prototype: Prototype, *, c_tau_from: Prototype | None = None) -> Prototype:
    """The prototype with C_s from its paper volume and C_tau from its (or ``c_tau_from``'s) test.

    Prototypes without a paper pulse-rate test take C_tau from ``c_tau_from`` (Prototype-3's),
    the only one the paper reports.
    """
    vol = prototype.paper.get("max_ejected_volume_ml")
    if vol is None:
        raise ParameterError("paper.max_ejected_volume_ml", "needed to calibrate C_s")
    p = prototype.replace(c_s=calibrate_stretch(prototype, vol))
    omega = p.paper.get("validation_omega_rad_per_s")
    rate = p.paper.get("validation_pulse_rate_pps")
    if omega is not None and rate is not None:
        return p.replace(c_tau=calibrate_loaded_speed(p, omega, rate))
    if c_tau_from is not None:
        return p.replace(c_tau=c_tau_from.c_tau)
    return p


def update_coefficients_in_file(path, values: dict[str, float]) -> None:
    """Rewrite ``key = value`` lines of a prototype file in place (atomically), keeping comments."""
    path = Path(path)
    text = path.read_text(encoding="utf-8")
    for key, value in values.items():
        text, count = re.subn(rf"(?m)^{re.escape(key)}\s*=.*$", f"{key} = {value!r}", text)
        if count != 1:
            raise ParameterError(key, f"expected exactly one '{key} =' line in {path}, found {count}")
    atomic_write_text(path, text)


def calibrate_paper_tables(names=("prototype3", "prototype1", "prototype2"), write: bool = False):
    """Calibrate C_s and C_tau of the shipped prototypes; optionally write them into their files.

    Prototype-3 goes first: its 7.65 rad/s / 1.13 pps test gives the C_tau the others share.
    Returns {name: (C_s, C_tau, max ejected volume m^3)}.
    """
    out = {}
    reference = None
    for name in names:
        p = calibrate_prototype(load_prototype(name), c_tau_from=reference)
        if reference is None:
            reference = p
        out[name] = (p.c_s, p.c_tau, p.max_ejected_volume)
        if write:
            update_coefficients_in_file(
                resolve_prototype_path(name),
                {"stretch_coefficient": round(p.c_s, 10), "loaded_speed_factor": round(p.c_tau, 10)},
            )
    return out
