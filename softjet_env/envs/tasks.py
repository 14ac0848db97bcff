"""Tasks: what a controller is asked to do with the vehicle (dm_control's Task side), by name.

One protocol and one registry for every vehicle (:mod:`softjet_env.envs.vehicles`). A task declares
- the vehicle it runs on (``vehicle``: the kind of hull, ``"surge"`` or ``"6dof"``);
- its per-episode parameters, drawn from the vehicle's generator at each reset (``draw``);
  those named in ``parameters`` (with their observation scale) are kept by the core, observed and
  reported in the info under their names; ``reset`` hands every draw to the task;
- its observation entries (:class:`ObservationEntry`: name, scale, unit), appended after the
  vehicle's own entries, computed by ``columns`` from the vehicle's state (any function of it)
  and the episode parameters;
- its reward, plain numpy arithmetic on a :class:`StepSummary`, so the same code scores one vehicle
  (floats, SoftJet-v0's fast path) or a batch (arrays), its reward terms and when it is complete
  (``finished``);
- the task-specific options it reads (``options``) and its evaluation metrics over a rollout.

Tasks live in one registry by vehicle (:func:`register_task`, :func:`tasks_for`; :data:`TASKS` is
SoftJet-v0's view, ``tasks3d.TASKS3D`` SoftJet3D-v0's); nothing else in the library may assume
which tasks exist or how many. The environments expose the task's name in ``metadata["task"]``
and in their spec's kwargs.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np

from ..errors import ParameterError
from ..physics.energy import cost_of_transport, efficient_cruise_reward
from .config import check_number, check_pair
from .vehicles import SPEED_SCALE, VEHICLE_OBSERVATION, InfoEntry, ObservationEntry

#: Seconds at the start of an episode left out of speed-error metrics (the vehicle accelerates).
SETTLE_SECONDS = 5.0


@dataclasses.dataclass(frozen=True)
class TaskOption:
    """An option a task reads: ``name`` (the ``gym.make`` keyword), ``default``,
    ``check(key, value)`` returning the value normalized (raising ParameterError that names the key
    and quotes the value in its unit), and the docs' Arguments row (``type``, ``doc``)."""

    name: str
    default: Any
    check: Callable[[str, Any], Any]
    type: str
    doc: str


def _speed_range(key, value):
    lo, hi = check_pair(key, value, "m/s")
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 <= lo <= hi):
        raise ParameterError(key, f"expected (low, high) m/s with 0 <= low <= high, got {value!r}")
    return lo, hi


#: The reward forms of the ``efficient_cruise`` task (physics/energy.py efficient_cruise_reward).
ENERGY_REWARDS = ("speed_minus_power", "distance_per_joule")


def _energy_reward(key, value):
    if value not in ENERGY_REWARDS:
        raise ParameterError(key, f"allowed: {', '.join(map(repr, ENERGY_REWARDS))}, got {value!r}")
    return value


#: The options of the tasks that price the jet's energy (``efficient_cruise`` on both vehicles).
ENERGY_OPTIONS: tuple[TaskOption, ...] = (
    TaskOption("energy_reward", "speed_minus_power", _energy_reward, "str",
               "the reward: ``\"speed_minus_power\"`` or ``\"distance_per_joule\"``"),
    TaskOption("energy_price", 3.0, lambda k, v: check_number(k, v, "(m/s)/W"), "float",
               "lambda, the price on the mean jet power ((m/s)/W), >= 0"),
    TaskOption("energy_floor", 1e-4, lambda k, v: check_number(k, v, "J", positive=True), "float",
               "``\"distance_per_joule\"``: the energy floor E_0 (J), > 0"),
)


@dataclasses.dataclass(slots=True)
class StepSummary:
    """What a task sees of one control step (SI units; floats, or arrays over a batch)."""

    dx: Any               # forward progress over the step (m): surge x, or along the initial heading +x
    control_dt: float     # step length (s)
    action: Any           # normalized action in [-1, 1] after clipping, (N,) or (N, width)
    previous_action: Any
    params: dict[str, Any] = dataclasses.field(default_factory=dict)  # the episode's parameters
    # the interval's physics steps (docs/ENERGY.md), axis 0 the steps: hull speed U at each step's
    # end (m/s), U before the first step, the jet power held over each step (W), the step (s)
    speed: Any = None
    u0: Any = None
    jet_power: Any = None
    physics_dt: float | None = None
    # the free body (6-DOF): positions of O before and after (N, 3) (m), the attitude after (N, 3, 3)
    p0: Any = None
    p1: Any = None
    R1: Any = None
    interval: Any = None  # the simulator's IntervalResult of the step


class Task:
    """Base of the registered tasks; subclasses set the class attributes and ``reward``."""

    name: ClassVar[str]
    #: The kind of hull the task runs on (sim.backends.KINDS): "surge" (SoftJet-v0) or "6dof".
    vehicle: ClassVar[str] = "surge"
    #: Per-episode parameters kept by the core (drawn by ``draw``) with their observation scale (SI / scale).
    parameters: ClassVar[dict[str, float]] = {}
    #: Observation entries after the vehicle's, in order.
    observation_entries: ClassVar[tuple[ObservationEntry, ...]] = ()
    #: Reward terms the info reports after each step.
    reward_terms: ClassVar[tuple[str, ...]] = ()
    #: The options the task reads (:class:`TaskOption`: default, check, docs row); the environments
    #: take them as keywords and refuse another task's at a value other than its default.
    options: ClassVar[tuple[TaskOption, ...]] = ()
    #: The reward in words and symbols, for the environment's docs (envs/docs.py).
    reward_doc: ClassVar[str] = ""
    #: The info keys ``infos`` adds (the value expressions unused: the task computes them).
    info_entries: ClassVar[tuple[InfoEntry, ...]] = ()
    #: How ``softjet evaluate`` compares the task's policies with the baselines and reports it:
    #: None, the generic comparison (ranked by episode return, with the task's ``metrics``); or
    #: an ``rl.evaluation.TaskEvaluation`` (its metrics, report lines and plot panels), given
    #: itself or by its "module:name" (rl/ sits above envs/, so a built-in task names it).
    evaluation: ClassVar[Any] = None

    def __init__(self, config, n: int = 1):
        self.n = n
        self.command_change_cost = config.command_change_cost

    @property
    def n_obs(self) -> int:
        return len(self.observation_entries)

    @property
    def has_target(self) -> bool:  # kept for callers that ask; means "has episode parameters"
        return bool(self.parameters)

    def draw(self, rng: np.random.Generator) -> dict[str, Any]:
        """This episode's parameters for one vehicle (SI units), drawn from its generator."""
        return {}

    def reset(self, i: int, params: dict[str, Any], p0: np.ndarray, R0: np.ndarray) -> None:
        """Start vehicle i's episode with its drawn parameters, at position p0 (m) and attitude R0."""

    def command_cost(self, s: StepSummary):
        change = s.action - s.previous_action
        if type(change) is np.ndarray and change.ndim == 2:  # several actions per vehicle: |a - a_prev|^2
            return self.command_change_cost * np.sum(change * change, axis=1)
        return self.command_change_cost * change * change

    def reward(self, s: StepSummary):
        """(reward, {term: value}) for one step; floats or arrays alike."""
        raise NotImplementedError

    def finished(self):
        """(N,) bool: the task is complete (the episode terminates), or None: never."""
        return None

    def columns(self, state, params: dict[str, Any], m) -> list:
        """The task's observation entries from the vehicle's ``state`` (vehicles.py) and the
        episode ``params``, with the arithmetic ``m`` (floats or arrays): by default each
        parameter over its scale."""
        return [params[k] / scale for k, scale in self.parameters.items()]

    def infos(self, params: dict[str, Any]) -> dict[str, Any]:
        """The task's info entries (copies): by default the episode parameters."""
        return {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in params.items()}

    def metrics(self, rollout: dict[str, Any]) -> dict[str, np.ndarray]:
        """Per-episode evaluation metrics of a rollout (arrays over episodes, SI units).

        ``rollout`` holds ``t`` (steps,), ``x`` (steps, n) distance from the start (m), ``step_speed``
        (steps, n) (m/s) and the episode parameters (n,) by name.
        """
        raise NotImplementedError


class CruiseTask(Task):
    """Swim forward as far as possible.

    Reward per control step: dx / (SPEED_SCALE * control_dt) - command_change_cost * (a - a_prev)^2,
    i.e. the step's mean forward speed in units of 0.1 m/s, minus a small cost on changing the
    normalized crank command a (default 0.01: a full-range swing costs 0.04, a 0.07 m/s cruise earns
    0.7 per step).
    """

    name = "cruise"
    reward_terms = ("reward_progress", "reward_command_change")
    evaluation = "softjet_env.rl.evaluation:CRUISE_EVALUATION"
    reward_doc = ("mean forward speed over the step in units of 0.1 m/s, dx / (0.1 dt), minus "
                  "``command_change_cost * (a - a_prev)^2`` (default 0.01) on the normalized command a.")

    def reward(self, s: StepSummary):
        progress = s.dx / (SPEED_SCALE * s.control_dt)
        cost = self.command_cost(s)
        return progress - cost, {"reward_progress": progress, "reward_command_change": -cost}

    def metrics(self, rollout):
        distance = np.asarray(rollout["x"])[-1]
        seconds = float(np.asarray(rollout["t"])[-1])
        return {"distance_m": distance, "mean_speed_m_s": distance / seconds}


class TrackTask(Task):
    """Hold a target speed drawn uniformly from ``target_speed_range`` (m/s) at each reset.

    Reward per control step: -|u_mean - u_target| / SPEED_SCALE - command_change_cost * (a - a_prev)^2
    with u_mean = dx / control_dt the step's mean speed. The observation gains u_target / SPEED_SCALE.
    """

    name = "track"
    evaluation = "softjet_env.rl.evaluation:TRACK_EVALUATION"
    parameters = {"target_speed": SPEED_SCALE}
    observation_entries = (ObservationEntry("target_speed", "target speed", "/ 0.1", "m/s"),)
    reward_terms = ("reward_speed_error", "reward_command_change")
    options = (TaskOption("target_speed_range", (0.02, 0.06), _speed_range, "(float, float)",
                          "the range the episode's target speed is drawn from (m/s)"),)
    reward_doc = ("``-|U_mean - U_target| / 0.1`` minus the same command-change cost; the target is drawn per "
                  "episode from ``target_speed_range`` (default 0.02-0.06 m/s).")
    info_entries = (InfoEntry("target_speed", "m/s", "the episode's target speed", "s.target_speed"),)

    def __init__(self, config, n=1):
        super().__init__(config, n)
        self.target_speed_range = config.target_speed_range

    def draw(self, rng):
        lo, hi = self.target_speed_range
        return {"target_speed": float(rng.uniform(lo, hi)) if hi > lo else lo}

    def reward(self, s: StepSummary):
        err = abs(s.dx / s.control_dt - s.params["target_speed"]) / SPEED_SCALE
        cost = self.command_cost(s)
        return -err - cost, {"reward_speed_error": -err, "reward_command_change": -cost}

    def metrics(self, rollout):
        t = np.asarray(rollout["t"])
        u = np.asarray(rollout["step_speed"])[t > SETTLE_SECONDS + 1e-9]
        target = np.asarray(rollout["target_speed"])
        return {"rms_speed_error_m_s": np.sqrt(np.mean((u - target[None, :]) ** 2, axis=0))}


class EfficientCruiseTask(Task):
    """Swim forward cheaply: speed against the jet's power (docs/ENERGY.md section 5).

    The reward is :func:`softjet_env.physics.energy.efficient_cruise_reward` on the control
    interval's per-step hull speeds U (at the step ends) and jet powers P_jet = 1/2 rho |Q| q^2,
    with d = int U dt (trapezoid) and E = int P_jet dt over the interval of length T:

    * ``energy_reward="speed_minus_power"`` (default): (d / T - lambda E / T) / SPEED_SCALE, the
      mean speed minus ``energy_price`` lambda ((m/s) per W, default 3) times the mean jet power,
      in units of 0.1 m/s like ``cruise``. At the default price, prototype 3's best constant crank
      (25 s from rest) is 0.8 pps instead of the top of the Fig 21 grid; at 2 (m/s)/W it still is
      the top (docs/ENERGY.md section 7);
    * ``energy_reward="distance_per_joule"``: d / (E + E_0) (m/J), ``energy_floor`` E_0 (J,
      default 1e-4) keeping an idle interval finite;

    minus command_change_cost * (a - a_prev)^2 in both. Metrics: distance, jet energy, cost of
    transport E_jet / (M_th d) (J/kg/m) and the mean jet power, from the rollout's ``x`` and
    ``jet_energy`` (the info's running jet energy, recorded per step).
    """

    name = "efficient_cruise"
    options = ENERGY_OPTIONS
    reward_terms = ("reward_efficiency", "reward_command_change")
    reward_doc = ("``physics.energy.efficient_cruise_reward`` on the step's physics steps (docs/ENERGY.md section "
                  "5): with d the step's distance (trapezoid of U) and E its jet energy over T = control_dt, "
                  "``energy_reward=\"speed_minus_power\"`` (default) scores ``(d / T - energy_price * E / T) / 0.1`` "
                  "(price in (m/s)/W, default 3), ``\"distance_per_joule\"`` scores ``d / (E + energy_floor)`` "
                  "(m/J, floor default 1e-4 J); both minus the command-change cost.")

    def __init__(self, config, n=1):
        super().__init__(config, n)
        self.mode = config.energy_reward
        self.energy_price = config.energy_price
        self.energy_floor = config.energy_floor
        self.mass = config.loaded_prototype.mass
        self.scale = 1.0 / SPEED_SCALE if self.mode == "speed_minus_power" else 1.0

    def reward(self, s: StepSummary):
        r = efficient_cruise_reward(s.speed, s.jet_power, s.physics_dt, u0=s.u0, mode=self.mode,
                                    power_price=self.energy_price, energy_floor=self.energy_floor)
        r = r * self.scale
        if r.ndim == 0:  # one vehicle: a float, like the other tasks' rewards
            r = r.item()
        cost = self.command_cost(s)
        return r - cost, {"reward_efficiency": r, "reward_command_change": -cost}

    def metrics(self, rollout):
        if "jet_energy" not in rollout:
            raise KeyError("efficient_cruise metrics need the rollout's 'jet_energy' (steps, n), the info's "
                           "running jet energy (J) recorded each step")
        distance = np.asarray(rollout["x"])[-1]
        energy = np.asarray(rollout["jet_energy"])[-1]
        seconds = float(np.asarray(rollout["t"])[-1])
        out = {"distance_m": distance, "mean_speed_m_s": distance / seconds, "jet_energy_J": energy,
               "mean_jet_power_W": energy / seconds,
               "cost_of_transport_J_per_kg_m": cost_of_transport(energy, self.mass, distance),
               "distance_per_joule_m_per_J": distance / (energy + self.energy_floor)}
        if "electrical_energy" in rollout:  # the motor reading (loaded_speed="motor")
            e_el = np.asarray(rollout["electrical_energy"])[-1]
            out["electrical_energy_J"] = e_el
            out["electrical_cost_of_transport_J_per_kg_m"] = cost_of_transport(e_el, self.mass, distance)
        return out


#: The registered tasks: one registry, by vehicle (the kind of hull) and name.
_REGISTRY: dict[str, dict[str, type[Task]]] = {"surge": {}, "6dof": {}}
#: SoftJet-v0's tasks by name (the surge view of the registry).
TASKS: dict[str, type[Task]] = _REGISTRY["surge"]


def tasks_for(vehicle: str) -> dict[str, type[Task]]:
    """The registered tasks of ``vehicle`` ("surge", "6dof") by name (the registry's live view)."""
    return _REGISTRY[vehicle]


def register_task(cls: type[Task]) -> type[Task]:
    """Add a task class to the registry under ``cls.vehicle`` and ``cls.name`` (usable as a
    decorator); a plug-in task outside the package registers the same way."""
    if cls.vehicle not in _REGISTRY:
        raise ValueError(f"task {cls.name!r}: unknown vehicle {cls.vehicle!r}; allowed: {', '.join(_REGISTRY)}")
    if cls.vehicle == "surge" and cls.columns is Task.columns and len(cls.observation_entries) != len(cls.parameters):
        raise ValueError(f"task {cls.name!r}: one observation entry per episode parameter (or its own columns)")
    _REGISTRY[cls.vehicle][cls.name] = cls
    return cls


register_task(CruiseTask)
register_task(TrackTask)
register_task(EfficientCruiseTask)


def make_task(config, n: int = 1) -> Task:
    """The task ``config.task`` for ``n`` vehicles of the config's kind (``config.backend_kind``)."""
    return tasks_for(config.backend_kind)[config.task](config, n)


__all__ = ["ENERGY_OPTIONS", "ENERGY_REWARDS", "TaskOption", "CruiseTask", "EfficientCruiseTask", "ObservationEntry", "SETTLE_SECONDS", "SPEED_SCALE", "StepSummary",
           "TASKS", "Task", "TrackTask", "VEHICLE_OBSERVATION", "make_task", "register_task", "tasks_for"]
