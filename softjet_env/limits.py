"""The allowed ranges of every physical parameter, in one place for the loader, ``softjet info``,
the simulators and the environments.

Each bound is physically meaningful, not only a guard against overflow (docs/MODEL.md, "Bounds"):
the crank speed is capped so that one crank revolution spans at least
:data:`MIN_STEPS_PER_REVOLUTION` physics steps and the pulse rate stays an order of magnitude above
the fastest prototype motor of the paper (6.5 pps); V_e is capped so that the shell cannot refill
faster than that pulse rate allows. Values are checked in SI units and reported in the units of the
key the user wrote (``radius_mm``, ``inflation_coefficient_cm_per_s2`` ...).
"""

from __future__ import annotations

import dataclasses
import math

from .errors import ParameterError

#: Highest pulse rate any part of the library accepts (pulses per second).
MAX_PULSE_RATE_PPS = 50.0
#: A crank revolution must span at least this many physics steps.
MIN_STEPS_PER_REVOLUTION = 20
#: Absolute cap on crank speeds (rad/s): one revolution per 1/MAX_PULSE_RATE_PPS seconds.
MAX_CRANK_SPEED = 2.0 * math.pi * MAX_PULSE_RATE_PPS


def max_crank_speed(physics_dt: float) -> float:
    """Largest crank speed (rad/s) allowed at physics step ``physics_dt`` (s)."""
    return min(MAX_CRANK_SPEED, 2.0 * math.pi / (MIN_STEPS_PER_REVOLUTION * float(physics_dt)))


@dataclasses.dataclass(frozen=True)
class Bound:
    """An allowed range [low, high] (``low_open``: low excluded) of a parameter, in SI units.

    ``unit`` and ``factor`` give the units of the key the user writes: value_in_key_units =
    value_si / factor. ``note``, if any, ends the error message (what to write instead).
    """

    low: float
    high: float
    low_open: bool = True
    unit: str = ""
    factor: float = 1.0
    note: str = ""

    def describe(self) -> str:
        lo = self.low / self.factor
        hi = self.high / self.factor
        bracket = "(" if self.low_open else "["
        unit = f" {self.unit}" if self.unit else ""
        return f"{bracket}{lo:g}, {hi:g}]{unit}"

    def contains(self, value_si: float) -> bool:
        if not math.isfinite(value_si):
            return False
        above = value_si > self.low if self.low_open else value_si >= self.low
        return above and value_si <= self.high


#: Bounds of the prototype coefficients, keyed by their dotted prototype-file key.
PROTOTYPE_BOUNDS: dict[str, Bound] = {
    "crank.length_mm": Bound(0.0, 0.5, unit="mm", factor=1e-3),
    "crank.loaded_speed_factor": Bound(0.0, 1.0),
    "shell.length_mm": Bound(0.0, 5.0, unit="mm", factor=1e-3),
    "shell.stretch_coefficient": Bound(0.0, 10.0),
    # 100 m/s^2 puts P3's f_sync at 39 pps, just under MAX_PULSE_RATE_PPS.
    "shell.inflation_coefficient_cm_per_s2": Bound(0.0, 100.0, unit="cm/s^2", factor=1e-2),
    "shell.max_water_volume_ml": Bound(0.0, 1e-1, unit="mL", factor=1e-6),
    "shell.rubber_density_g_per_cm3": Bound(0.0, 1e4, unit="g/cm^3", factor=1e3),
    "section.radius_mm": Bound(0.0, 1.0, unit="mm", factor=1e-3),
    "section.axial_extent_mm": Bound(0.0, 5.0, unit="mm", factor=1e-3),
    # Below 1 mm^2 the jet of a 100 mL stroke would exceed 100 m/s: no longer the paper's regime.
    "jet.nozzle_area_mm2": Bound(1e-6, 1e-1, low_open=False, unit="mm^2", factor=1e-6),
    "jet.outflow_coefficient": Bound(0.0, 1.0),
    "jet.inflow_coefficient": Bound(0.0, 1.0),
    "hull.mass_g": Bound(0.0, 100.0, unit="g", factor=1e-3),
    "hull.added_mass_g": Bound(0.0, 100.0, low_open=False, unit="g", factor=1e-3),
    "hull.drag_coefficient": Bound(0.0, 10.0),
    # The 6-DOF hull (docs/MODEL_6DOF.md, "Prototype file keys"). A buoyancy offset beyond 100 mm
    # is more than the hull's radius; a nozzle turned beyond 80 degrees no longer pushes forward.
    "hull.buoyancy_offset_mm": Bound(0.0, 0.1, low_open=False, unit="mm", factor=1e-3),
    "hull.solid_volume_ml": Bound(0.0, 1e-1, unit="mL", factor=1e-6),
    "hull.sway_added_mass_g": Bound(0.0, 100.0, low_open=False, unit="g", factor=1e-3),
    "hull.pitch_added_inertia_g_mm2": Bound(0.0, 10.0, low_open=False, unit="g mm^2", factor=1e-9),
    # A zero limit is no steerable nozzle at all (the observation scales the angles by the limit).
    "nozzle.limit_deg": Bound(0.0, math.radians(80.0), unit="deg", factor=math.pi / 180.0,
                              note="a fixed nozzle is [nozzle] steerable = false, or steerable_nozzle=False"),
    "nozzle.time_constant_s": Bound(0.0, 10.0, low_open=False, unit="s"),
    "nozzle.thrust_line_height_mm": Bound(-0.1, 0.1, low_open=False, unit="mm", factor=1e-3),
    # The "drop" reading's loaded speed drop: a crank speed (docs/MODEL.md, section 3a).
    "model.speed_drop_rad_per_s": Bound(0.0, MAX_CRANK_SPEED, low_open=False, unit="rad/s"),
    # The DC gear motor of the "motor" reading (physics/motor.py, docs/ENERGY.md section 4): wide
    # bounds around small gear motors (the default: 5 mN m/A, 15 ohm, 60:1, 0.05 uN m s/rad).
    "motor.torque_constant_mNm_per_A": Bound(0.0, 1.0, unit="mN m/A", factor=1e-3),
    "motor.resistance_ohm": Bound(0.0, 1e4, unit="ohm"),
    "motor.gear_ratio": Bound(0.0, 1e4),
    "motor.viscous_friction_uNm_s_per_rad": Bound(0.0, 1e-2, low_open=False, unit="uN m s/rad", factor=1e-6),
}

#: Bounds of the run-time options that are not prototype keys (SI units).
OPTION_BOUNDS: dict[str, Bound] = {
    "motor_time_constant": Bound(0.0, 60.0, low_open=False, unit="s"),
    "physics_dt": Bound(1e-6, 0.01, low_open=False, unit="s"),
    "control_dt": Bound(0.0, 10.0, unit="s"),
    "episode_seconds": Bound(0.0, 3600.0, unit="s"),
    # The magnitude of SoftJet3D-v0's uniform water current: the strongest tidal streams run at
    # about 5 m/s, 50 times the vehicles' top speed; up to 7 m/s the free body stays stable at the
    # coarsest physics_dt (0.01 s) in every direction tried, at 10 m/s it does not (MuJoCo's
    # explicit drag outruns the step).
    "current": Bound(0.0, 5.0, low_open=False, unit="m/s"),
}


def check(key: str, value, bound: Bound | None = None, *, shown_as=None) -> float:
    """``value`` (SI) as a float if it lies in ``bound`` (default: looked up by ``key``).

    The error names ``key``, quotes the value in the key's units (or ``shown_as``, the value as the
    user wrote it) and gives the allowed range.
    """
    if bound is None:
        bound = PROTOTYPE_BOUNDS.get(key) or OPTION_BOUNDS.get(_last(key))
        if bound is None:
            raise KeyError(f"no bound is declared for {key!r}")
    if isinstance(value, bool):
        raise ParameterError(key, f"expected a number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(key, f"expected a number, got {value!r}") from None
    if not bound.contains(v):
        written = shown_as if shown_as is not None else _in_key_units(v, bound)
        note = f" ({bound.note})" if bound.note else ""
        raise ParameterError(key, f"must lie in {bound.describe()}, got {written}{note}")
    return v


def check_current(key: str, current) -> tuple[float, float, float]:
    """A uniform water velocity (m/s, world frame): 3 finite numbers whose magnitude lies in
    ``OPTION_BOUNDS["current"]``; the error quotes the magnitude in m/s."""
    try:
        v = () if any(isinstance(c, bool) for c in current) else tuple(float(c) for c in current)
    except (TypeError, ValueError):
        v = ()
    if isinstance(current, (str, bytes)) or len(v) != 3 or not all(map(math.isfinite, v)):
        raise ParameterError(key, f"must be 3 finite numbers (m/s, world frame), got {current!r}")
    bound = OPTION_BOUNDS["current"]
    speed = math.sqrt(sum(c * c for c in v))
    if not bound.contains(speed):
        raise ParameterError(key, f"its magnitude must lie in {bound.describe()}, got {speed:g} m/s ({current!r})")
    return v


def check_crank_speed(key: str, omega, physics_dt: float | None, *, shown_as=None) -> float:
    """A crank speed (rad/s) in [0, max_crank_speed(physics_dt)] ([0, MAX_CRANK_SPEED] without a
    physics step)."""
    hi = MAX_CRANK_SPEED if physics_dt is None else max_crank_speed(physics_dt)
    bound = Bound(0.0, hi, low_open=False, unit="rad/s")
    try:
        return check(key, omega, bound, shown_as=shown_as)
    except ParameterError as exc:
        steps = ("" if physics_dt is None else
                 f" and {MIN_STEPS_PER_REVOLUTION} physics steps of {physics_dt:g} s per revolution")
        raise ParameterError(
            key,
            str(exc).split(": ", 1)[1]
            + f" (the crank only turns forward; at most {MAX_PULSE_RATE_PPS:g} revolutions per second"
            + steps + ")",
        ) from None


def check_pulse_rate(key: str, f_pps, *, shown_as=None) -> float:
    """A pulse rate (pps) in (0, MAX_PULSE_RATE_PPS]."""
    return check(key, f_pps, Bound(0.0, MAX_PULSE_RATE_PPS, unit="pps"), shown_as=shown_as)


def range_count(start: float, stop: float, step: float) -> float:
    """How many points start, start + step, ... up to ``stop`` (included to rounding) there are,
    counted without making them (``math.inf`` if the ratio overflows): the one formula of the
    profile's and the sweep's ``START:STOP:STEP`` grids, so that they agree exactly and a huge
    grid can be refused before it is allocated. ``step`` > 0 and ``stop`` >= ``start``."""
    ratio = (stop - start) / step
    return math.floor(ratio + 1e-9) + 1 if math.isfinite(ratio) else math.inf


def _last(key: str) -> str:
    return key.rsplit(".", 1)[-1]


def _in_key_units(v: float, bound: Bound) -> str:
    if not math.isfinite(v) or bound.factor == 1.0:
        return f"{v!r}" + (f" {bound.unit}" if bound.unit else "")
    return f"{v / bound.factor:g} {bound.unit}"


__all__ = [
    "Bound",
    "MAX_CRANK_SPEED",
    "MAX_PULSE_RATE_PPS",
    "MIN_STEPS_PER_REVOLUTION",
    "OPTION_BOUNDS",
    "PROTOTYPE_BOUNDS",
    "check",
    "check_crank_speed",
    "check_current",
    "check_pulse_rate",
    "max_crank_speed",
    "range_count",
]
