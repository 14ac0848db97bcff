"""Tasks of SoftJet3D-v0, the vehicle free in six DOF: ``cruise``, ``waypoint``, ``heading``.

The same shape as :mod:`softjet_env.envs.tasks` (a registry by name; per-episode parameters drawn
from the vehicle's generator; observation entries after the vehicle's; rewards as plain numpy on a
step summary), but over the 3-D state, numpy-vectorized over N vehicles. SI units; world frame z
up; depth = -z.

* ``cruise``: r = (p1 - p0) . h0 / (0.1 dt) - c |a - a_prev|^2, h0 the body x axis at reset.
* ``waypoint``: K goals drawn per episode; r = (d0 - d1) / (0.1 dt) + B [d1 < radius] - w dt
  - c |a - a_prev|^2, d the distance from the hull's centre O to the current goal before (d0) and
  after (d1) the step, w = ``waypoint_time_cost`` (per second, default 0); on reaching a goal the
  next one becomes current; the episode terminates when all K are reached. The progress terms sum
  to the distances closed whatever the time taken, so with w = 0 the return hardly depends on how
  fast the course is swum; w > 0 makes time count (docs/TRAINING.md, "The waypoint return").
* ``heading``: a commanded heading psi* and depth z* per episode; r = (p1 - p0) . e(psi*) / (0.1 dt)
  - |wrap(psi* - psi)| / pi - |z* - depth| / 0.1 - c |a - a_prev|^2, e(psi*) the horizontal unit
  vector of the commanded heading.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ParameterError
from ..physics import energy as en
from .config import check_integer, check_number, check_pair
from .tasks import (
    ENERGY_OPTIONS,
    SPEED_SCALE,
    ObservationEntry,
    StepSummary,
    Task,
    TaskOption,
    register_task,
    tasks_for,
)
from .vehicles import InfoEntry

_HEADING0 = InfoEntry("initial_heading", "-", "unit vector of the heading at reset (world)", "")

#: Depth scale (m) of the heading task's depth error in its reward.
DEPTH_SCALE = 0.1


def wrap_angle(a):
    """Angles wrapped into [-pi, pi) (rad)."""
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


def heading_of(R: np.ndarray) -> np.ndarray:
    """Heading psi (rad) of body-to-world rotations (N, 3, 3): the yaw of the body x axis."""
    return np.arctan2(R[:, 1, 0], R[:, 0, 0])


def _distance_range(key, value):
    lo, hi = check_pair(key, value, "m")
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo <= hi <= 100):
        raise ParameterError(key, f"expected (low, high) m with 0 < low <= high <= 100, got {value!r}")
    return lo, hi


def _number(unit: str, *, positive: bool = False, upper: float = math.inf):
    return lambda key, value: check_number(key, value, unit, positive=positive, upper=upper)


class Task3D(Task):
    """Base of the tasks of the free body (vehicle "6dof"); per-vehicle state lives in arrays the
    task owns, set by ``reset``."""

    vehicle = "6dof"

    def __init__(self, config, n: int = 1):
        super().__init__(config, n)
        self.start = np.array([0.0, 0.0, -config.start_depth])

    def columns(self, state, params, m) -> list[np.ndarray]:
        """The task's observation entries (N,) each, from the free state (vehicles.FreeState)."""
        return []

    def infos(self, params) -> dict[str, np.ndarray]:
        """Per-vehicle task state for the info (arrays over vehicles)."""
        return {}


class Cruise3D(Task3D):
    """Swim as far as possible along the initial heading."""

    name = "cruise"
    reward_terms = ("reward_progress", "reward_command_change")
    reward_doc = ("(p1 - p0) . h0 / (0.1 dt) - c |a - a_prev|^2, h0 the initial heading: the step's mean speed "
                  "along it in units of 0.1 m/s.")
    info_entries = (_HEADING0,)

    def __init__(self, config, n):
        super().__init__(config, n)
        self.heading0 = np.tile([1.0, 0.0, 0.0], (n, 1))

    def reset(self, i, params, p0, R0):
        self.heading0[i] = R0[:, 0]

    def reward(self, s):
        progress = np.sum((s.p1 - s.p0) * self.heading0, axis=1) / (SPEED_SCALE * s.control_dt)
        cost = self.command_cost(s)
        return progress - cost, {"reward_progress": progress, "reward_command_change": -cost}

    def infos(self, params):
        return {"initial_heading": self.heading0.copy()}


class Waypoint3D(Task3D):
    """Reach a sequence of 3-D goals drawn per episode (see the module docstring for the reward).

    Goal k+1 lies ``waypoint_distance_range`` (m) from goal k (the first from the start) in a
    direction turned from the previous leg's heading by a bearing uniform in +-``waypoint_angle``
    (rad) and with an elevation uniform in +-``waypoint_angle`` / 3 from the horizontal.
    """

    name = "waypoint"
    observation_entries = (
        ObservationEntry("goal_x", "vector to the current goal, body x", "-", "m"),
        ObservationEntry("goal_y", "vector to the current goal, body y", "-", "m"),
        ObservationEntry("goal_z", "vector to the current goal, body z", "-", "m"),
    )
    reward_terms = ("reward_progress", "reward_bonus", "reward_time", "reward_command_change")
    options = (
        TaskOption("waypoint_count", 3, lambda k, v: check_integer(k, v, 1, 1000), "int", "goals per episode"),
        TaskOption("waypoint_distance_range", (0.4, 0.7), _distance_range, "(float, float)",
                   "distance between goals (m)"),
        TaskOption("waypoint_angle", math.pi / 4, _number("rad", upper=math.pi), "float",
                   "bearing spread between legs (rad)"),
        TaskOption("waypoint_radius", 0.15, _number("m", positive=True, upper=100), "float",
                   "a goal is reached within this distance (m)"),
        TaskOption("waypoint_bonus", 10.0, _number("reward units"), "float", "reward on reaching a goal"),
        TaskOption("waypoint_time_cost", 0.0, _number("reward units per second", upper=1e3), "float",
                   "w: the reward's cost per second until the course is done (reward units/s)"),
    )
    reward_doc = ("(d0 - d1) / (0.1 dt) + ``waypoint_bonus`` on reaching the current goal (d1 < ``waypoint_radius``)"
                  " - w dt - c |a - a_prev|^2, d0, d1 the distances of O from the current goal before and after the"
                  " step, w = ``waypoint_time_cost``; the next goal then becomes current, and reaching the last one"
                  " ends the episode (``info[\"task_done\"]``).")
    info_entries = (InfoEntry("goal", "m", "the current goal (world)", ""),
                    InfoEntry("waypoint_index", "-", "index of the current goal", ""),
                    InfoEntry("waypoints_reached", "-", "goals reached so far", ""))

    def __init__(self, config, n):
        super().__init__(config, n)
        self.count = config.waypoint_count
        self.time_cost = config.waypoint_time_cost
        self.distance_range = config.waypoint_distance_range
        self.angle = config.waypoint_angle
        self.radius = config.waypoint_radius
        self.bonus = config.waypoint_bonus
        self.goals = np.zeros((n, self.count, 3))
        self.index = np.zeros(n, dtype=np.int64)

    def draw(self, rng):
        lo, hi = self.distance_range
        goals = np.zeros((self.count, 3))
        prev, yaw = self.start.copy(), 0.0
        for k in range(self.count):
            yaw += rng.uniform(-self.angle, self.angle)
            elev = rng.uniform(-self.angle / 3.0, self.angle / 3.0)
            d = rng.uniform(lo, hi) if hi > lo else lo
            prev = prev + d * np.array([math.cos(elev) * math.cos(yaw), math.cos(elev) * math.sin(yaw),
                                        math.sin(elev)])
            goals[k] = prev
        return {"waypoints": goals}

    def reset(self, i, params, p0, R0):
        self.goals[i] = params["waypoints"]
        self.index[i] = 0

    def current_goal(self) -> np.ndarray:
        """(N, 3) the current goal (the last one once all are reached) (m)."""
        k = np.minimum(self.index, self.count - 1)
        return self.goals[np.arange(self.n), k]

    def reward(self, s):
        g = self.current_goal()
        d0 = np.linalg.norm(g - s.p0, axis=1)
        d1 = np.linalg.norm(g - s.p1, axis=1)
        progress = (d0 - d1) / (SPEED_SCALE * s.control_dt)
        reached = (d1 < self.radius) & (self.index < self.count)
        bonus = np.where(reached, self.bonus, 0.0)
        self.index = self.index + reached
        cost = self.command_cost(s)
        # every step until the course is done costs w dt (none with w = 0, the default)
        time = np.full(progress.shape, -self.time_cost * s.control_dt)
        terms = {"reward_progress": progress, "reward_bonus": bonus, "reward_time": time,
                 "reward_command_change": -cost}
        return progress + bonus + time - cost, terms

    def finished(self):
        return self.index >= self.count

    def columns(self, state, params, m):
        rel = np.einsum("nji,nj->ni", state.R, self.current_goal() - state.p)  # R^T (g - p): body axes
        return [rel[:, 0], rel[:, 1], rel[:, 2]]

    def infos(self, params):
        return {"goal": self.current_goal(), "waypoint_index": self.index.copy(),
                "waypoints_reached": np.minimum(self.index, self.count)}


class Heading3D(Task3D):
    """Hold a commanded heading and depth while swimming (see the module docstring).

    The commanded heading is uniform within +-``heading_range`` (rad) of the initial heading 0, the
    commanded depth uniform within +-``depth_range`` (m) of ``start_depth``.
    """

    name = "heading"
    observation_entries = (
        ObservationEntry("heading_error", "wrap(psi* - psi), commanded minus actual heading", "/ pi", "rad"),
        ObservationEntry("depth_error", "z* - depth, commanded minus actual depth", "/ 0.1", "m"),
    )
    reward_terms = ("reward_progress", "reward_heading_error", "reward_depth_error", "reward_command_change")
    options = (
        TaskOption("heading_range", math.pi / 2, _number("rad", upper=math.pi), "float",
                   "commanded heading spread (rad)"),
        TaskOption("depth_range", 0.3, _number("m", upper=1e3), "float", "commanded depth spread (m)"),
    )
    reward_doc = ("(p1 - p0) . e(psi*) / (0.1 dt) - |wrap(psi* - psi)| / pi - |z* - depth| / 0.1 - c |a - a_prev|^2,"
                  " e(psi*) the horizontal unit vector of the commanded heading.")
    info_entries = (InfoEntry("target_heading", "rad", "the commanded heading psi*", ""),
                    InfoEntry("target_depth", "m", "the commanded depth z*", ""))

    def __init__(self, config, n):
        super().__init__(config, n)
        self.heading_range = config.heading_range
        self.depth_range = config.depth_range
        self.target_heading = np.zeros(n)
        self.target_depth = np.full(n, config.start_depth)
        self._start_depth = config.start_depth

    def draw(self, rng):
        h = rng.uniform(-self.heading_range, self.heading_range) if self.heading_range > 0 else 0.0
        z = rng.uniform(-self.depth_range, self.depth_range) if self.depth_range > 0 else 0.0
        return {"target_heading": float(h), "target_depth": float(self._start_depth + z)}

    def reset(self, i, params, p0, R0):
        self.target_heading[i] = params["target_heading"]
        self.target_depth[i] = params["target_depth"]

    def errors(self, p, R):
        """(heading error (rad), depth error (m)) (N,) each."""
        return wrap_angle(self.target_heading - heading_of(R)), self.target_depth - (-p[:, 2])

    def reward(self, s):
        e = np.stack([np.cos(self.target_heading), np.sin(self.target_heading), np.zeros(self.n)], axis=1)
        progress = np.sum((s.p1 - s.p0) * e, axis=1) / (SPEED_SCALE * s.control_dt)
        eh, ed = self.errors(s.p1, s.R1)
        heading = -np.abs(eh) / math.pi
        depth = -np.abs(ed) / DEPTH_SCALE
        cost = self.command_cost(s)
        terms = {"reward_progress": progress, "reward_heading_error": heading, "reward_depth_error": depth,
                 "reward_command_change": -cost}
        return progress + heading + depth - cost, terms

    def columns(self, state, params, m):
        eh, ed = self.errors(state.p, state.R)
        return [eh / math.pi, ed / DEPTH_SCALE]

    def infos(self, params):
        return {"target_heading": self.target_heading.copy(), "target_depth": self.target_depth.copy()}


# -- efficient_cruise (issue 13; docs/ENERGY.md section 5) -------------------------------------------
class EfficientCruise3D(Task3D):
    """Swim along the initial heading cheaply: distance against the jet's energy.

    With d = (p1 - p0) . h0 the step's distance along the heading at reset (m) and E the jet's
    kinetic energy of the control step, int 1/2 rho |Q| q^2 dt over its physics steps (J,
    physics/energy.py ``jet_power`` on the actuator's per-step flows), T = control_dt:

    | ``energy_reward`` | reward per control step | unit |
    |---|---|---|
    | ``"speed_minus_power"`` (default) | (d / T - lambda E / T) / 0.1, lambda = ``energy_price`` ((m/s)/W, default 3) | 0.1 m/s |
    | ``"distance_per_joule"`` | d / (E + E_0), E_0 = ``energy_floor`` (J, default 1e-4) | m/J |

    minus command_change_cost * |a - a_prev|^2 in both: SoftJet-v0's ``efficient_cruise`` rule
    (:func:`softjet_env.physics.energy.cruise_reward`) with the distance measured along the
    heading. Reward terms ``reward_efficiency``, ``reward_command_change``; info ``jet_energy``
    (J since the reset) and ``initial_heading``.
    """

    name = "efficient_cruise"
    options = ENERGY_OPTIONS
    reward_terms = ("reward_efficiency", "reward_command_change")
    reward_doc = ("the distance d = (p1 - p0) . h0 along the initial heading against the jet's kinetic energy E of "
                  "the step, int 1/2 rho |Q| q^2 dt over its physics steps (J): ``energy_reward="
                  "\"speed_minus_power\"`` (default) scores (d / dt - lambda E / dt) / 0.1, lambda = ``energy_price``"
                  " ((m/s)/W, default 3); ``\"distance_per_joule\"`` scores d / (E + E_0) (m/J), E_0 = "
                  "``energy_floor`` (J, default 1e-4); both - c |a - a_prev|^2 (docs/ENERGY.md section 5).")
    info_entries = (_HEADING0,)

    def __init__(self, config, n=1):
        super().__init__(config, n)
        self.heading0 = np.tile([1.0, 0.0, 0.0], (n, 1))
        self.mode = config.energy_reward
        self.price = config.energy_price
        self.floor = config.energy_floor
        self.physics_dt = config.physics_dt

    def reset(self, i, params, p0, R0):
        self.heading0[i] = R0[:, 0]

    def reward(self, s):
        if s.jet_power is None:
            raise ValueError("efficient_cruise needs the step's per-step jet power (StepSummary.jet_power)")
        energy = np.asarray(s.jet_power).sum(axis=0) * self.physics_dt  # the core's accounting (W per step)
        distance = np.sum((s.p1 - s.p0) * self.heading0, axis=1)
        r = en.cruise_reward(distance, energy, s.control_dt, mode=self.mode, power_price=self.price,
                             energy_floor=self.floor)
        if self.mode == "speed_minus_power":
            r = r / SPEED_SCALE
        cost = self.command_cost(s)
        return r - cost, {"reward_efficiency": r, "reward_command_change": -cost}

    def infos(self, params):
        return {"initial_heading": self.heading0.copy()}


#: SoftJet3D-v0's tasks by name (the free body's view of the one registry, envs/tasks.py).
TASKS3D = tasks_for("6dof")
for _cls in (Cruise3D, Waypoint3D, Heading3D, EfficientCruise3D):
    register_task(_cls)

__all__ = ["Cruise3D", "DEPTH_SCALE", "EfficientCruise3D", "Heading3D", "StepSummary", "TASKS3D", "Task3D",
           "Waypoint3D", "heading_of", "wrap_angle"]
