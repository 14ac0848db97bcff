"""The realism models of N vehicles put together, as an environment runs them each control step
(docs/REALISM.md, section 6): the actuation path on the crank command, the current, the sensors
on the simulator's true state and the sensing path on the readings, with the randomization
file's per-vehicle draws of the sensor noise, the delays and the current statistics.

It talks to a simulator only through the public surface of ``sim.protocol.Simulator`` (surge) or
the free-body backends (6-DOF): ``x``, ``u``, ``shell``, ``position``, ``rotation``, ``velocity``,
``angular_velocity``, ``time``; so the environments (and a Gymnasium wrapper) call it the same way.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..errors import ParameterError
from ..physics.motor import ShellLoad, prototype_motor
from ..prototypes.prototype import Prototype
from ..sim.free_body import mat_to_euler
from .config import Realism
from .currents import Current
from .delays import DelayPath
from .noise import vehicle_generator
from .randomization import Ranges
from .sensors import GRAVITY, READINGS, SensorSuite, depth_of, specific_force

#: Each reading is divided by its scale in an environment's observation (units of the reading):
#: accelerations by g, angles by pi, the load by 0.1 (A or N), DVL velocities by 0.1 m/s.
READING_SCALES = {
    "accel_x": 9.81, "accel_y": 9.81, "accel_z": 9.81, "gyro_x": 1.0, "gyro_y": 1.0, "gyro_z": 1.0,
    "depth": 1.0, "heading": np.pi, "crank_angle": np.pi, "load": 0.1, "dvl_u": 0.1, "dvl_v": 0.1, "dvl_w": 0.1,
}

#: The readings the surge hull has (its heading, depth and lateral axes do not move).
SURGE_SENSORS = ("imu", "encoder", "load", "dvl")


class RealismRuntime:
    """Sensors, delays and current of ``n`` vehicles of ``prototype`` at control step ``control_dt``.

    ``kind`` "surge" or "6dof"; ``ranges`` the resolved randomization file (or None): its
    ``sensor_noise_scale``, delay and current draws are taken per vehicle at each reset from the
    vehicle's "randomization" stream.
    """

    def __init__(self, realism: Realism, prototype: Prototype, n: int, control_dt: float, *, kind: str = "surge",
                 ranges: Ranges | None = None, seeds: Sequence[int | None] | None = None, action_dim: int = 1):
        self.realism, self.prototype, self.n, self.dt, self.kind = realism, prototype, int(n), float(control_dt), kind
        specs = realism.sensor_specs(self.dt)
        if kind == "surge":
            extra = [s for s in specs if s not in SURGE_SENSORS]
            if extra:
                raise ParameterError(f"realism.{extra[0]}", "the surge hull (SoftJet-v0) has no "
                                     f"{extra[0]} to sense; enable it only for SoftJet3D-v0")
            if realism.current["enabled"]:
                raise ParameterError("realism.current", "the surge hull (SoftJet-v0) swims in still water; "
                                     "currents need SoftJet3D-v0")
        self.sensors = SensorSuite(specs, self.n, seeds)
        d = realism.delays
        self.action_dim = int(action_dim)
        self.actuation = DelayPath(self.n, self.dt, self.action_dim, d["actuation_steps"], d["actuation_lag_s"])
        self.sensing = DelayPath(self.n, self.dt, max(self.sensors.dim, 1), d["sensing_steps"], d["sensing_lag_s"])
        self.current = Current.from_table(realism.current, self.n, seeds) if realism.current["enabled"] else None
        self.ranges = ranges if ranges else None
        self._rand = [vehicle_generator(s, "randomization") for s in (seeds or [None] * self.n)]
        self.load = ShellLoad(prototype) if "load" in specs and realism.sensors["load"]["kind"] == "cable_tension" else None
        self.motor = prototype_motor(prototype)
        self._prev_velocity = np.zeros((self.n, 3))
        self._prev_eps_rate = np.zeros(self.n)
        self._draws: dict[str, np.ndarray] = {}

    @property
    def names(self) -> tuple[str, ...]:
        """The readings, in order."""
        return self.sensors.names

    @property
    def dim(self) -> int:
        return self.sensors.dim

    # -- episodes ---------------------------------------------------------------------------------
    def reset(self, index=None, *, seeds: Sequence[int | None] | None = None, time=0.0, sim=None) -> None:
        """New episodes for vehicles ``index`` (default all); ``seeds`` reseed their streams; ``sim``
        (after its reset) gives the starting velocity and shell rate, so that the first step's
        IMU reads the first interval's acceleration (without it: from rest)."""
        ids = np.arange(self.n) if index is None else np.atleast_1d(np.asarray(index, dtype=np.int64))
        if seeds is not None:
            for i, s in zip(ids.tolist(), seeds, strict=True):
                self._rand[i] = vehicle_generator(s, "randomization")
        scale = None
        if self.ranges is not None:
            draws = [self.ranges.sample(self._rand[i]) for i in ids.tolist()]
            cols = {k: np.array([dr[k] for dr in draws]) for k in draws[0]} if draws else {}
            self._draws = cols
            scale = cols.get("sensor_noise_scale")
            self.actuation.set(ids, steps=cols.get("actuation_steps"), tau=cols.get("actuation_lag"))
            self.sensing.set(ids, steps=cols.get("sensing_steps"), tau=cols.get("sensing_lag"))
            if self.current is not None:
                mean = self.current.mean[ids]
                for j, k in enumerate(("current_x", "current_y", "current_z")):
                    if k in cols:
                        mean[:, j] = cols[k]
                self.current.mean[ids] = mean
                sig = cols.get("turbulence_intensity")
                tau = cols.get("turbulence_time_constant")
                self.current.turbulence.set(ids, sigma=None if sig is None else np.repeat(sig[:, None], 3, axis=1),
                                            tau=None if tau is None else np.repeat(tau[:, None], 3, axis=1))
        self.sensors.reset(ids, seeds=seeds, time=time, noise_scale=scale)
        self.actuation.reset(ids)
        self.sensing.reset(ids)
        if self.current is not None:
            self.current.reset(ids, seeds=seeds)
        self._prev_velocity[ids] = 0.0
        self._prev_eps_rate[ids] = 0.0
        if sim is not None:
            if self.kind == "surge":
                self._prev_velocity[ids, 0] = np.asarray(sim.u, dtype=float)[ids]
            else:
                self._prev_velocity[ids] = sim.velocity.reshape(self.n, 3)[ids]
            self._prev_eps_rate[ids] = sim.shell.eps_rate[ids]

    @property
    def draws(self) -> Mapping[str, np.ndarray]:
        """The last reset's randomization draws of the reset vehicles (SI)."""
        return self._draws

    # -- a control step ---------------------------------------------------------------------------
    def actuate(self, command, index=None) -> np.ndarray:
        """The command (N,) (or (N, action_dim)) after the actuation path (eqs D1, D2): the crank
        speed (rad/s), or an environment's whole action (delay and lag commute with its affine
        map to the crank speed); with ``index`` only those vehicles' lines move (a partial reset
        fills its vehicles' lines with the resting command)."""
        c = np.asarray(command, dtype=float)
        return self.actuation(c.reshape(self.n) if self.action_dim == 1 else c.reshape(self.n, self.action_dim),
                              index)

    def water(self, depth) -> np.ndarray | None:
        """The current (N, 3) (m/s, world) at the end of this step for vehicles at ``depth`` (N,) (m),
        or None without a current."""
        if self.current is None:
            return None
        return self.current.step(self.dt, depth)

    def truth(self, sim, command, index=None) -> dict[str, np.ndarray]:
        """The true values the enabled sensors read, from simulator ``sim`` after a step at crank
        command ``command`` (N,) (rad/s, the motor's free speed). The accelerations are the
        velocity change since the last call; ``index`` keeps that memory for those vehicles only
        (a partial reset reads its vehicles at rest, the others keep their step)."""
        if index is None:  # (the control step: every vehicle's memory moves, nothing to keep)
            return self._truth(sim, command)
        keep_v, keep_r = self._prev_velocity.copy(), self._prev_eps_rate.copy()
        out = self._truth(sim, command)
        sel = np.setdiff1d(np.arange(self.n), np.asarray(index, dtype=np.int64))
        self._prev_velocity[sel], self._prev_eps_rate[sel] = keep_v[sel], keep_r[sel]
        return out

    def _truth(self, sim, command) -> dict[str, np.ndarray]:
        shell = sim.shell
        out: dict[str, np.ndarray] = {"crank_angle": shell.alpha}
        if self.kind == "surge":
            u = np.asarray(sim.u, dtype=float)
            acc = (u - self._prev_velocity[:, 0]) / self.dt
            self._prev_velocity[:, 0] = u
            zeros = np.zeros(self.n)
            out["specific_force"] = np.stack([acc, zeros, np.full(self.n, GRAVITY)], axis=1)  # level hull, z up
            out["angular_rate"] = np.zeros((self.n, 3))
            out["body_velocity"] = np.stack([u, zeros, zeros], axis=1)
        else:
            R = sim.rotation.reshape(self.n, 3, 3)
            v = sim.velocity.reshape(self.n, 3)
            acc = (v - self._prev_velocity) / self.dt
            self._prev_velocity = v.copy()
            out["specific_force"] = specific_force(R, acc)
            out["angular_rate"] = sim.angular_velocity.reshape(self.n, 3)
            out["body_velocity"] = np.einsum("nji,nj->ni", R, v)
            out["depth"] = depth_of(sim.position.reshape(self.n, 3))
            out["yaw"] = mat_to_euler(R)[:, 2]
        if "load" in self.sensors.channels:
            if self.load is None:  # the winding current at the commanded free speed (physics/motor.py)
                out["load"] = self.motor.current(np.asarray(command, dtype=float), shell.crank_speed)
            else:  # the cable tension the shell's motion needs, 0 while the cable is slack
                rate = shell.eps_rate
                acc_eps = (rate - self._prev_eps_rate) / self.dt
                self._prev_eps_rate = np.asarray(rate, dtype=float).copy()
                out["load"] = np.where(shell.taut, self.load.tension(shell.eps, rate, acc_eps), 0.0)
        return out

    def observe(self, truth: Mapping[str, np.ndarray], time, index=None) -> np.ndarray:
        """The readings (N, dim) of ``truth`` at ``time`` (N,) (s), after the sensing path; with
        ``index`` only those vehicles are read (the others' rows: their last readings)."""
        y = self.sensors.read(truth, time, index)
        if self.sensing.identity or y.shape[1] == 0:
            return y
        return self.sensing(y, index)


def reading_units() -> dict[str, str]:
    """Every reading's unit (sensors.READINGS flattened)."""
    return {name: unit for rows in READINGS.values() for name, unit in rows}


__all__ = ["READING_SCALES", "RealismRuntime", "SURGE_SENSORS", "reading_units"]
