"""Sensor models of N vehicles: IMU, depth (pressure), heading, crank encoder, motor current or
cable tension, and a DVL-like speed sensor; parameters in SI from the ``[imu]``, ``[depth]``,
``[heading]``, ``[encoder]``, ``[load]`` and ``[dvl]`` tables of a realism file
(docs/REALISM.md, section 1; equations S1-S6 there).

Every sensor is a :class:`Channel`: the true value x(t_k) at the control steps becomes

    y_k = Q( hold( x + b + n ) ),                                                       (S1)

n white with per-sample standard deviation sigma = N_d sqrt(f_s) for a noise density N_d
(unit/sqrt(Hz)) at sample rate f_s; b a bias, b(0) ~ N(0, sigma_b0^2), walking as
b(t + dt) = b(t) + sigma_w sqrt(dt) xi (a Wiener process of intensity sigma_w, unit/sqrt(s));
``hold`` the sample-and-hold at f_s (a sample whenever a period has elapsed since the last one;
f_s = 0 samples at every control step); Q the quantization Delta floor(y / Delta + 1/2) (the
encoder: Delta floor(y / Delta), counts) and, for angles, the wrap to (-pi, pi] or [0, 2 pi).

Noise is seeded per vehicle (:mod:`.noise`): vehicle i's readings depend only on its own seed.
The true values come from the environment (the ``truth`` helpers below compute the IMU's
specific force and the depth from a simulator's state).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..prototypes.prototype import RHO_WATER
from .noise import VehicleNormals
from .schema import Key, nonneg, positive, read_table

#: Standard gravity (m/s^2); the IMU reads -g in world z at rest (z up): specific force = a - g.
GRAVITY = 9.81

_RATE = nonneg("Hz", high=1e4)
_ANGLE = nonneg("deg", math.pi / 180.0, high=math.pi)

#: The sensor tables of a realism file: file key -> Key (bound with the key's unit, default SI).
SENSOR_SCHEMA: dict[str, dict[str, Key]] = {
    "imu": {
        "enabled": Key(None, False, "bool", doc="include the IMU's six readings"),
        "sample_rate_hz": Key(_RATE, 100.0, doc="f_s; 0: every control step"),
        "accel_noise_density_m_per_s2_per_sqrt_hz": Key(nonneg("m/s^2/sqrt(Hz)", high=10.0), 2.3e-3,
                                                        doc="N_d of the specific force"),
        "accel_bias_walk_m_per_s3_per_sqrt_hz": Key(nonneg("m/s^3/sqrt(Hz)", high=10.0), 1e-4,
                                                    doc="sigma_w of the accelerometer bias"),
        "accel_bias_initial_m_per_s2": Key(nonneg("m/s^2", high=10.0), 0.05, doc="sigma_b0, turn-on bias"),
        "gyro_noise_density_rad_per_s_per_sqrt_hz": Key(nonneg("rad/s/sqrt(Hz)", high=1.0), 2.6e-4,
                                                        doc="N_d of the angular rate"),
        "gyro_bias_walk_rad_per_s2_per_sqrt_hz": Key(nonneg("rad/s^2/sqrt(Hz)", high=1.0), 1e-5,
                                                     doc="sigma_w of the gyro bias"),
        "gyro_bias_initial_rad_per_s": Key(nonneg("rad/s", high=1.0), 0.005, doc="sigma_b0, turn-on bias"),
    },
    "depth": {
        "enabled": Key(None, False, "bool", doc="include the depth reading"),
        "sample_rate_hz": Key(_RATE, 20.0, doc="f_s"),
        "noise_pa": Key(nonneg("Pa", high=1e5), 20.0, doc="sigma of the pressure per sample (20 Pa: 2 mm)"),
        "resolution_pa": Key(nonneg("Pa", high=1e5), 20.0, doc="Delta of the pressure; 0: none"),
        "bias_initial_pa": Key(nonneg("Pa", high=1e5), 0.0, doc="sigma_b0 (a zero-offset error)"),
    },
    "heading": {
        "enabled": Key(None, False, "bool", doc="include the heading (yaw) reading"),
        "sample_rate_hz": Key(_RATE, 20.0, doc="f_s"),
        "noise_deg": Key(_ANGLE, math.radians(2.0), doc="sigma per sample"),
        "bias_initial_deg": Key(_ANGLE, math.radians(3.0), doc="sigma_b0 (hard-iron miscalibration)"),
        "resolution_deg": Key(_ANGLE, math.radians(0.1), doc="Delta; 0: none"),
    },
    "encoder": {
        "enabled": Key(None, False, "bool", doc="include the crank encoder"),
        "counts_per_rev": Key(positive("counts", high=2 ** 24), 1024, "int", doc="Delta = 2 pi / counts"),
    },
    "load": {
        "enabled": Key(None, False, "bool", doc="include the load reading"),
        "kind": Key(None, "motor_current", "choice", ("motor_current", "cable_tension"),
                    doc="what is read: the winding current (A) or the cable tension (N)"),
        "sample_rate_hz": Key(_RATE, 0.0, doc="f_s; 0: every control step"),
        "current_noise_a": Key(nonneg("A", high=100.0), 2e-3, doc="sigma per sample (motor_current)"),
        "current_resolution_a": Key(nonneg("A", high=100.0), 1e-4, doc="Delta (motor_current)"),
        "tension_noise_n": Key(nonneg("N", high=1e4), 0.05, doc="sigma per sample (cable_tension)"),
        "tension_resolution_n": Key(nonneg("N", high=1e4), 0.01, doc="Delta (cable_tension)"),
    },
    "dvl": {
        "enabled": Key(None, False, "bool", doc="include the body-frame velocity over ground"),
        "sample_rate_hz": Key(_RATE, 5.0, doc="f_s"),
        "noise_m_per_s": Key(nonneg("m/s", high=10.0), 3e-3, doc="sigma per sample and axis"),
        "bias_initial_m_per_s": Key(nonneg("m/s", high=10.0), 0.0, doc="sigma_b0 per axis"),
    },
}

#: The readings each sensor adds, in order, with their units.
READINGS = {
    "imu": (("accel_x", "m/s^2"), ("accel_y", "m/s^2"), ("accel_z", "m/s^2"),
            ("gyro_x", "rad/s"), ("gyro_y", "rad/s"), ("gyro_z", "rad/s")),
    "depth": (("depth", "m"),),
    "heading": (("heading", "rad"),),
    "encoder": (("crank_angle", "rad"),),
    "load": (("load", "A or N"),),
    "dvl": (("dvl_u", "m/s"), ("dvl_v", "m/s"), ("dvl_w", "m/s")),
}
#: The true values each sensor reads (keys of the ``truth`` mapping), with their shapes per vehicle.
TRUTH = {"imu": ("specific_force", "angular_rate"), "depth": ("depth",), "heading": ("yaw",),
         "encoder": ("crank_angle",), "load": ("load",), "dvl": ("body_velocity",)}


@dataclasses.dataclass(frozen=True)
class ChannelSpec:
    """One channel group's parameters (SI, in the reading's units), one value per component."""

    white: tuple[float, ...]        # sigma per sample
    walk: tuple[float, ...]         # sigma_w (unit/sqrt(s))
    bias0: tuple[float, ...]        # sigma_b0
    sample_rate: float              # f_s (Hz); 0: every control step
    resolution: float = 0.0         # Delta; 0: none
    wrap: str | None = None         # None, "pi" (-pi, pi] or "2pi" [0, 2 pi)
    floor: bool = False             # quantize with floor (an encoder's counts)

    @property
    def dim(self) -> int:
        return len(self.white)


def white_sigma(noise_density: float, sample_rate: float, control_dt: float) -> float:
    """Per-sample sigma = N_d sqrt(f_s) of a noise density (eq S2); at f_s = 0 (every control
    step) the rate is 1 / control_dt."""
    rate = sample_rate if sample_rate > 0 else 1.0 / control_dt
    return noise_density * math.sqrt(rate)


def wrap_angle(a, mode: str):
    """Angles wrapped to (-pi, pi] (``"pi"``) or [0, 2 pi) (``"2pi"``)."""
    if mode == "2pi":
        return np.mod(a, 2.0 * math.pi)
    return math.pi - np.mod(math.pi - np.asarray(a), 2.0 * math.pi)


class Channel:
    """Eq S1 for N vehicles and ``spec.dim`` components: white noise, bias walk, sample-and-hold,
    quantization, wrap. ``noise_scale`` (N,) multiplies sigma, sigma_w and sigma_b0 per vehicle
    (domain randomization of the sensor noise)."""

    def __init__(self, spec: ChannelSpec, n: int, seeds=None):
        self.spec, self.n, d = spec, int(n), spec.dim
        self.normals = VehicleNormals(self.n, 2 * d, "sensors", seeds)
        self.white = np.tile(np.asarray(spec.white, dtype=float), (self.n, 1))
        self.walk = np.tile(np.asarray(spec.walk, dtype=float), (self.n, 1))
        self.bias0 = np.tile(np.asarray(spec.bias0, dtype=float), (self.n, 1))
        self.scale = np.ones(self.n)
        self.bias = np.zeros((self.n, d))
        self.held = np.zeros((self.n, d))
        self.last_sample = np.full(self.n, -math.inf)   # time of the last sample (s)
        self.last_bias = np.zeros(self.n)              # time of the last bias update (s)

    def reset(self, index=None, *, seeds=None, time=0.0, noise_scale=None) -> None:
        """Restart vehicles ``index`` (default all): reseed (``seeds``, one each), draw the turn-on
        bias, sample at the next read."""
        ids = np.arange(self.n) if index is None else np.atleast_1d(np.asarray(index, dtype=np.int64))
        if seeds is not None:
            self.normals.seed(ids, seeds)
        if noise_scale is not None:
            self.scale[ids] = noise_scale
        d = self.spec.dim
        for i in ids.tolist():
            self.bias[i] = self.scale[i] * self.bias0[i] * self.normals.generator(i).standard_normal(d)
        self.last_sample[ids] = -math.inf
        self.last_bias[ids] = time

    def read(self, truth, time, index=None) -> np.ndarray:
        """Readings (N, dim) of true values ``truth`` (N, dim) at times ``time`` (N,) (s); with
        ``index`` only those vehicles are read (a partial reset), the others' state and streams
        stay as they were."""
        x = np.asarray(truth, dtype=float).reshape(self.n, self.spec.dim)
        t = np.broadcast_to(np.asarray(time, dtype=float), (self.n,))
        spec = self.spec
        period = 1.0 / spec.sample_rate if spec.sample_rate > 0 else 0.0
        active = np.ones(self.n, dtype=bool)
        if index is not None:
            active[:] = False
            active[np.asarray(index, dtype=np.int64)] = True
        due = active & (t >= self.last_sample + period - 1e-9 * max(period, 1.0))
        xi = self.normals.draw(active)  # drawn at every read, used where due: a vehicle's stream is its own
        if due.any():
            d = spec.dim
            dt = np.maximum(t - self.last_bias, 0.0)
            s = self.scale[:, None]
            walked = self.bias + s * self.walk * np.sqrt(dt)[:, None] * xi[:, d:]
            y = x + walked + s * self.white * xi[:, :d]
            if spec.resolution > 0:
                q = y / spec.resolution
                y = spec.resolution * (np.floor(q) if spec.floor else np.floor(q + 0.5))
            if spec.wrap is not None:
                y = wrap_angle(y, spec.wrap)
            self.bias = np.where(due[:, None], walked, self.bias)
            self.held = np.where(due[:, None], y, self.held)
            self.last_bias = np.where(due, t, self.last_bias)
            # the sample clock: a period after the last sample (the first sample at the first read)
            first = ~np.isfinite(self.last_sample)
            nxt = np.where(first, t, self.last_sample + period)
            if period > 0:  # a read that came late does not accumulate a backlog of samples
                nxt = np.where(t - nxt >= period, t, nxt)
            self.last_sample = np.where(due, nxt if period > 0 else t, self.last_sample)
        return self.held.copy()


def sensor_specs(tables: Mapping[str, Mapping[str, Any]], control_dt: float) -> dict[str, ChannelSpec]:
    """The enabled sensors' :class:`ChannelSpec` from read sensor tables (SI), in READINGS order."""
    out: dict[str, ChannelSpec] = {}
    imu = tables["imu"]
    if imu["enabled"]:
        f = imu["sample_rate_hz"]
        a = white_sigma(imu["accel_noise_density_m_per_s2_per_sqrt_hz"], f, control_dt)
        g = white_sigma(imu["gyro_noise_density_rad_per_s_per_sqrt_hz"], f, control_dt)
        aw, gw = imu["accel_bias_walk_m_per_s3_per_sqrt_hz"], imu["gyro_bias_walk_rad_per_s2_per_sqrt_hz"]
        ab, gb = imu["accel_bias_initial_m_per_s2"], imu["gyro_bias_initial_rad_per_s"]
        out["imu"] = ChannelSpec((a,) * 3 + (g,) * 3, (aw,) * 3 + (gw,) * 3, (ab,) * 3 + (gb,) * 3, f)
    dep = tables["depth"]
    if dep["enabled"]:
        pa = 1.0 / (RHO_WATER * GRAVITY)  # depth per pascal (m/Pa), eq S3
        out["depth"] = ChannelSpec((dep["noise_pa"] * pa,), (0.0,), (dep["bias_initial_pa"] * pa,),
                                   dep["sample_rate_hz"], dep["resolution_pa"] * pa)
    hd = tables["heading"]
    if hd["enabled"]:
        out["heading"] = ChannelSpec((hd["noise_deg"],), (0.0,), (hd["bias_initial_deg"],), hd["sample_rate_hz"],
                                     hd["resolution_deg"], wrap="pi")
    enc = tables["encoder"]
    if enc["enabled"]:
        out["encoder"] = ChannelSpec((0.0,), (0.0,), (0.0,), 0.0, 2.0 * math.pi / enc["counts_per_rev"],
                                     wrap="2pi", floor=True)
    ld = tables["load"]
    if ld["enabled"]:
        cur = ld["kind"] == "motor_current"
        noise = ld["current_noise_a"] if cur else ld["tension_noise_n"]
        res = ld["current_resolution_a"] if cur else ld["tension_resolution_n"]
        out["load"] = ChannelSpec((noise,), (0.0,), (0.0,), ld["sample_rate_hz"], res)
    dvl = tables["dvl"]
    if dvl["enabled"]:
        out["dvl"] = ChannelSpec((dvl["noise_m_per_s"],) * 3, (0.0,) * 3, (dvl["bias_initial_m_per_s"],) * 3,
                                 dvl["sample_rate_hz"])
    return out


def read_sensor_tables(data: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """The sensor tables of a realism file's data (every table optional), in SI."""
    return {name: read_table(name, data.get(name), schema) for name, schema in SENSOR_SCHEMA.items()}


class SensorSuite:
    """The enabled sensors of N vehicles; :meth:`read` turns true values into readings.

    ``specs`` from :func:`sensor_specs`; ``seeds`` one per vehicle (the environments' seed + i).
    """

    def __init__(self, specs: Mapping[str, ChannelSpec], n: int, seeds=None):
        self.n = int(n)
        self.specs = dict(specs)
        self.channels = {name: Channel(spec, self.n, seeds) for name, spec in self.specs.items()}

    @property
    def names(self) -> tuple[str, ...]:
        """The readings, in order (READINGS of each enabled sensor)."""
        return tuple(r for s in self.channels for r, _ in READINGS[s])

    @property
    def dim(self) -> int:
        return sum(c.spec.dim for c in self.channels.values())

    def reset(self, index=None, *, seeds=None, time=0.0, noise_scale=None) -> None:
        for c in self.channels.values():
            c.reset(index, seeds=seeds, time=time, noise_scale=noise_scale)

    def read(self, truth: Mapping[str, np.ndarray], time, index=None) -> np.ndarray:
        """(N, dim) readings from ``truth`` (TRUTH's keys of the enabled sensors, (N,) or (N, 3));
        ``index``: read only those vehicles (:meth:`Channel.read`)."""
        parts = []
        for name, ch in self.channels.items():
            try:
                x = np.concatenate([np.asarray(truth[k], dtype=float).reshape(self.n, -1) for k in TRUTH[name]], axis=1)
            except KeyError as exc:
                raise ParameterError(f"sensors.{name}", f"needs the true value {exc.args[0]!r}; this "
                                     "environment does not provide it") from None
            parts.append(ch.read(x, time, index))
        return np.concatenate(parts, axis=1) if parts else np.zeros((self.n, 0))


# -- the true values -----------------------------------------------------------------------------
def specific_force(rotation, acceleration) -> np.ndarray:
    """The accelerometer's true reading f = R^T (a - g) (m/s^2, body axes; eq S4), ``rotation``
    (N, 3, 3) body to world, ``acceleration`` (N, 3) world (m/s^2), g = (0, 0, -GRAVITY)."""
    a = np.asarray(acceleration, dtype=float) - np.array([0.0, 0.0, -GRAVITY])
    return np.einsum("nji,nj->ni", np.asarray(rotation, dtype=float), a)


def depth_of(position) -> np.ndarray:
    """Depth (m) below the start plane z = 0 of world positions (N, 3) (z up), eq S3."""
    return -np.asarray(position, dtype=float)[:, 2]


__all__ = ["Channel", "ChannelSpec", "GRAVITY", "READINGS", "SENSOR_SCHEMA", "SensorSuite", "TRUTH", "depth_of",
           "read_sensor_tables", "sensor_specs", "specific_force", "white_sigma", "wrap_angle"]
