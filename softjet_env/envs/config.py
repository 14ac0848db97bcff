"""The options of SoftJet-v0, their defaults, types and validation, in ONE place.

:class:`EnvConfig` is what every adapter (the Gymnasium Env, the Gymnasium VectorEnv, the
stable-baselines3 VecEnv) builds from its keywords with :meth:`EnvConfig.from_kwargs`; the
vector adapters use :class:`VectorEnvConfig`, which adds ``num_envs``, ``nthread``,
``autoreset_mode`` and ``max_episode_steps``. Unknown keywords raise a ParameterError naming the
keyword, the closest valid one and the list of valid ones. Physical bounds come from
:mod:`softjet_env.limits` (the same table the prototype loader and ``softjet info`` use).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import os
from collections.abc import Mapping
from typing import Any, ClassVar

from .. import limits
from ..errors import ParameterError
from ..physics.readings import check_reading
from ..prototypes.prototype import Prototype, load_prototype
from ..sim.backends import check_backend

#: The crank speeds an action spans by default (rad/s): 0 to 3.2 revolutions per second, about
#: the range of the paper's Fig 21 (``crank_speed_range="profile"``).
DEFAULT_CRANK_SPEED_RANGE = (0.0, 2.0 * math.pi * 3.2)

#: Named crank speed ranges: ``"profile"`` (the default above) and ``"motor"`` (0 up to the
#: prototype's top motor speed, its ``crank.motor_range_pps`` high end through
#: Prototype.omega_for_pulse_rate: P3 1.5 pps, 10.2 rad/s).
CRANK_SPEED_RANGE_NAMES = ("profile", "motor")

#: The keywords of the paper's readings (docs/MODEL.md, section 3), passed to the Actuator.
READING_OPTIONS = ("reengagement", "refill", "loaded_speed", "speed_drop")


def named_crank_speed_range(name: str, prototype: Prototype) -> tuple[float, float]:
    """The crank speed range (rad/s) called ``name`` for ``prototype`` (CRANK_SPEED_RANGE_NAMES)."""
    if name == "profile":
        return DEFAULT_CRANK_SPEED_RANGE
    if name == "motor":
        if not prototype.motor_range_pps:
            raise ParameterError("crank_speed_range", f"'motor' needs the prototype's crank.motor_range_pps; {prototype.name!r} has none")
        return 0.0, float(prototype.omega_for_pulse_rate(prototype.motor_range_pps[1]))
    raise ParameterError("crank_speed_range", f"expected (low, high) in rad/s or one of "
                         f"{', '.join(map(repr, CRANK_SPEED_RANGE_NAMES))}, got {name!r}")

RENDER_MODES = ("human", "rgb_array")

#: The reward forms of the ``efficient_cruise`` task (physics/energy.py efficient_cruise_reward).
ENERGY_REWARDS = ("speed_minus_power", "distance_per_joule")

#: The options only the tasks that price the jet's energy read (a task lists those it reads in
#: its ``options``); another task refuses a value other than the default.
ENERGY_OPTIONS = ("energy_reward", "energy_price", "energy_floor")


def _time(key: str, value) -> float:
    return limits.check(key, value, limits.OPTION_BOUNDS[key], shown_as=repr(value))


def check_pair(key: str, value, unit: str) -> tuple[float, float]:
    """``value`` as two floats (low, high) in ``unit``; anything else raises naming ``key``."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 2:
        raise ParameterError(key, f"expected (low, high) in {unit}, got {value!r}")
    out = []
    for v in value:
        if isinstance(v, bool):
            raise ParameterError(key, f"expected (low, high) in {unit}, got {value!r}")
        try:
            out.append(float(v))
        except (TypeError, ValueError):
            raise ParameterError(key, f"expected (low, high) in {unit}, got {value!r}") from None
    return out[0], out[1]


def check_integer(key: str, value, low: int, high: int | None = None) -> int:
    """``value`` as an int in [low, high] (no bool); anything else raises naming ``key``."""
    import numpy as np

    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ParameterError(key, f"must be an integer, got {value!r}")
    if value < low or (high is not None and value > high):
        upper = f", {high}]" if high is not None else ", inf)"
        raise ParameterError(key, f"must lie in [{low}{upper}, got {value!r}")
    return int(value)


@dataclasses.dataclass(frozen=True)
class EnvConfig:
    """Every option of SoftJet-v0 (SI units), validated at construction.

    The fields are the keywords of ``gymnasium.make("SoftJet-v0", ...)``; see the Arguments table
    of :class:`~softjet_env.envs.gym_env.SoftJetEnv`. Derived values: :attr:`frame_skip`,
    :attr:`max_episode_steps`, :attr:`loaded_prototype`.
    """

    prototype: str | Prototype = "prototype3"
    task: str = "cruise"
    control_dt: float = 0.05
    physics_dt: float = 0.001
    crank_speed_range: tuple[float, float] | str = DEFAULT_CRANK_SPEED_RANGE
    motor_time_constant: float = 0.05
    episode_seconds: float = 25.0
    reset_noise_scale: float = 0.0
    domain_randomization: Any = None
    target_speed_range: tuple[float, float] = (0.02, 0.06)
    command_change_cost: float = 0.01
    energy_reward: str = "speed_minus_power"
    energy_price: float = 3.0
    energy_floor: float = 1e-4
    render_mode: str | None = None
    width: int = 640
    height: int = 480
    camera_name: str = "track"
    reengagement: str | None = None
    refill: str | None = None
    loaded_speed: str | None = None
    speed_drop: float | None = None
    added_mass: str = "constant"
    backend: str | None = None

    #: Render modes this adapter offers.
    #: The kind of hull whose backends ``backend`` names (sim/backends.py).
    backend_kind: ClassVar[str] = "surge"

    render_modes: ClassVar[tuple[str, ...]] = RENDER_MODES

    # -- construction ---------------------------------------------------------------------------
    @classmethod
    def task_registry(cls) -> dict:
        """The tasks this environment offers by name (SoftJet3D-v0's config returns its own)."""
        from .tasks import TASKS

        return TASKS

    @classmethod
    def option_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def check_names(cls, kwargs) -> None:
        """Raise ParameterError for the first keyword that is not an option."""
        valid = cls.option_names()
        for key in kwargs:
            if key not in valid:
                close = difflib.get_close_matches(key, valid, n=1, cutoff=0.6)
                hint = f"did you mean {close[0]!r}? " if close else ""
                raise ParameterError(key, f"unknown option; {hint}valid options: {', '.join(valid)}")

    @classmethod
    def from_kwargs(cls, **kwargs) -> EnvConfig:
        """The config of these keywords; an unknown keyword raises ParameterError naming it."""
        cls.check_names(kwargs)
        return cls(**kwargs)

    def replace(self, **changes) -> EnvConfig:
        """A copy with ``changes`` applied (validated like :meth:`from_kwargs`)."""
        kw = self.to_kwargs()
        kw.update(changes)
        return type(self).from_kwargs(**kw)

    def to_kwargs(self) -> dict[str, Any]:
        """The options as keywords (``from_kwargs(**c.to_kwargs()) == c``)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def __post_init__(self):
        set_ = object.__setattr__  # frozen: normalized values are written once, here
        try:
            proto = load_prototype(self.prototype)
        except ParameterError:
            raise
        except (TypeError, OSError) as exc:
            raise ParameterError("prototype", f"expected a prototype name, TOML path or Prototype, got {self.prototype!r} ({exc})") from None
        set_(self, "_prototype", proto)

        TASKS = self.task_registry()
        if not isinstance(self.task, str) or self.task not in TASKS:
            raise ParameterError("task", f"unknown task {self.task!r}; allowed: {', '.join(map(repr, TASKS))}")

        for key in ("control_dt", "physics_dt", "episode_seconds", "motor_time_constant"):
            set_(self, key, _time(key, getattr(self, key)))
        frame_skip = round(self.control_dt / self.physics_dt)
        if frame_skip < 1 or abs(frame_skip * self.physics_dt - self.control_dt) > 1e-9 * self.control_dt:
            raise ParameterError(
                "control_dt", f"must be a whole multiple of physics_dt={self.physics_dt!r} s, got {self.control_dt!r} s"
            )
        set_(self, "_frame_skip", int(frame_skip))

        if isinstance(self.crank_speed_range, str):
            set_(self, "crank_speed_range", named_crank_speed_range(self.crank_speed_range, proto))
        lo, hi = check_pair("crank_speed_range", self.crank_speed_range, "rad/s")
        for v in (lo, hi):
            limits.check_crank_speed("crank_speed_range", v, self.physics_dt,
                                     shown_as=f"{self.crank_speed_range!r} rad/s")
        if not lo < hi:
            raise ParameterError("crank_speed_range", f"need low < high (rad/s), got {self.crank_speed_range!r}")
        set_(self, "crank_speed_range", (lo, hi))


        for key in ("reengagement", "refill", "loaded_speed"):
            if getattr(self, key) is not None:
                check_reading(key, getattr(self, key))
        d = self.speed_drop
        if d is not None:
            if isinstance(d, bool) or not isinstance(d, (int, float)):
                raise ParameterError("speed_drop", f"expected a number in rad/s or None, got {d!r}")
            limits.check_crank_speed("speed_drop", float(d), None, shown_as=f"{d!r} rad/s")
            set_(self, "speed_drop", float(d))

        from ..physics.hull import check_added_mass_law

        check_added_mass_law(self.added_mass)
        check_backend(self.backend, kind=self.backend_kind)

        s = self.reset_noise_scale
        if isinstance(s, bool) or not isinstance(s, (int, float)) or not (math.isfinite(s) and s >= 0):
            raise ParameterError("reset_noise_scale", f"must be a finite number >= 0, got {s!r}")
        set_(self, "reset_noise_scale", float(s))

        from .randomization import DomainRandomization

        dr = self.domain_randomization
        if isinstance(dr, Mapping):  # frozen copy: a caller's dict changed later cannot reach us
            dr = {k: tuple(v) if hasattr(v, "__iter__") else v for k, v in dr.items()}
            set_(self, "domain_randomization", dr)
        elif isinstance(dr, os.PathLike):
            dr = os.fspath(dr)
            set_(self, "domain_randomization", dr)
        elif not (dr is None or isinstance(dr, (bool, str))):
            raise ParameterError(
                "domain_randomization", f"expected True, False/None, a mapping name -> (low, high) or a randomization"
                f" file, got {dr!r}"
            )
        set_(self, "_randomization", DomainRandomization(dr, proto, self.motor_time_constant))

        tlo, thi = check_pair("target_speed_range", self.target_speed_range, "m/s")
        if not (math.isfinite(tlo) and math.isfinite(thi) and 0.0 <= tlo <= thi):
            raise ParameterError(
                "target_speed_range", f"expected (low, high) m/s with 0 <= low <= high, got {self.target_speed_range!r}"
            )
        set_(self, "target_speed_range", (tlo, thi))

        c = self.command_change_cost
        if isinstance(c, bool) or not isinstance(c, (int, float)) or not (math.isfinite(c) and c >= 0):
            raise ParameterError("command_change_cost", f"must be a finite number >= 0, got {c!r}")
        set_(self, "command_change_cost", float(c))

        # efficient_cruise's reward (envs/tasks.py, docs/ENERGY.md section 5)
        if self.energy_reward not in ENERGY_REWARDS:
            raise ParameterError("energy_reward", f"allowed: {', '.join(map(repr, ENERGY_REWARDS))}, got {self.energy_reward!r}")
        for key, unit, positive in (("energy_price", "(m/s)/W", False), ("energy_floor", "J", True)):
            v = getattr(self, key)
            ok = not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v) and (v > 0 if positive else v >= 0)
            if not ok:
                raise ParameterError(key, f"must be a finite number {'>' if positive else '>='} 0 {unit}, got {v!r}")
            set_(self, key, float(v))
        defaults = {f.name: f.default for f in dataclasses.fields(EnvConfig)}
        for key in ENERGY_OPTIONS:
            if getattr(self, key) != defaults[key] and key not in TASKS[self.task].options:
                users = [repr(name) for name, cls in TASKS.items() if key in cls.options]
                raise ParameterError(key, f"only the task {' and '.join(users)} uses it; task {self.task!r} would ignore"
                                     f" it, got {getattr(self, key)!r} (leave it at its default, {defaults[key]!r})")

        from ..sim.mjcf import OFFSCREEN_HEIGHT, OFFSCREEN_WIDTH
        from .rendering import check_render_mode

        if self.render_mode is not None and self.render_mode not in self.render_modes:
            raise ParameterError(
                "render_mode", f"allowed: {', '.join(map(repr, self.render_modes))} or None, got {self.render_mode!r}"
            )
        check_render_mode(self.render_mode)
        set_(self, "width", check_integer("width", self.width, 1, OFFSCREEN_WIDTH))
        set_(self, "height", check_integer("height", self.height, 1, OFFSCREEN_HEIGHT))
        if not isinstance(self.camera_name, str):
            raise ParameterError("camera_name", f"expected a camera name (str), got {self.camera_name!r}")

    # -- derived --------------------------------------------------------------------------------
    @property
    def readings(self) -> dict[str, Any]:
        """The reading keywords for the simulators and the Actuator (None: the prototype's)."""
        return {k: getattr(self, k) for k in READING_OPTIONS}

    @property
    def loaded_prototype(self) -> Prototype:
        return self._prototype  # type: ignore[attr-defined]

    @property
    def randomization(self):
        """The validated :class:`~softjet_env.envs.randomization.DomainRandomization`."""
        return self._randomization  # type: ignore[attr-defined]

    @property
    def frame_skip(self) -> int:
        """Physics steps per control step."""
        return self._frame_skip  # type: ignore[attr-defined]

    @property
    def max_episode_steps(self) -> int:
        """Control steps per episode: ceil(episode_seconds / control_dt)."""
        return int(math.ceil(self.episode_seconds / self.control_dt - 1e-9))


@dataclasses.dataclass(frozen=True)
class VectorEnvConfig(EnvConfig):
    """The options of the vector adapters: those of :class:`EnvConfig` plus the batch's own.

    ``num_envs``: vehicles in the batch; ``nthread``: MuJoCo batch threads (None: all cores);
    ``autoreset_mode``: a :class:`gymnasium.vector.AutoresetMode` or its value (the Gymnasium
    VectorEnv only); ``max_episode_steps``: overrides the episode limit in control steps.
    """

    num_envs: int = 1
    nthread: int | None = None
    autoreset_mode: Any = "NextStep"
    max_episode_steps_override: int | None = None

    render_modes: ClassVar[tuple[str, ...]] = ("rgb_array",)

    @classmethod
    def from_kwargs(cls, **kwargs) -> VectorEnvConfig:
        cls.check_names(kwargs)
        if "max_episode_steps" in kwargs:  # Gymnasium's make_vec passes the spec's limit by this name
            kwargs["max_episode_steps_override"] = kwargs.pop("max_episode_steps")
        return cls(**kwargs)

    @classmethod
    def option_names(cls) -> tuple[str, ...]:
        names = tuple(f.name for f in dataclasses.fields(cls))
        return tuple("max_episode_steps" if k == "max_episode_steps_override" else k for k in names)

    def to_kwargs(self) -> dict[str, Any]:
        kw = super().to_kwargs()
        kw["max_episode_steps"] = kw.pop("max_episode_steps_override")
        return kw

    def __post_init__(self):
        super().__post_init__()
        from gymnasium.vector import AutoresetMode

        set_ = object.__setattr__
        set_(self, "num_envs", check_integer("num_envs", self.num_envs, 1, 1_000_000))
        if self.nthread is not None:
            set_(self, "nthread", check_integer("nthread", self.nthread, 1, 4096))
        mode = self.autoreset_mode
        if not isinstance(mode, AutoresetMode):
            by_name = {m.name.lower(): m for m in AutoresetMode} | {m.value.lower(): m for m in AutoresetMode}
            key = mode.lower().replace("-", "_") if isinstance(mode, str) else None
            if key not in by_name:
                allowed = ", ".join(f"AutoresetMode.{m.name} ({m.value!r})" for m in AutoresetMode)
                raise ParameterError("autoreset_mode", f"allowed: {allowed}, got {mode!r}")
            mode = by_name[key]
        set_(self, "autoreset_mode", mode)
        if self.max_episode_steps_override is not None:
            set_(self, "max_episode_steps_override",
                 check_integer("max_episode_steps", self.max_episode_steps_override, 1))

    @property
    def max_episode_steps(self) -> int:
        if self.max_episode_steps_override is not None:
            return self.max_episode_steps_override
        return super().max_episode_steps

    def single(self) -> EnvConfig:
        """The options of one vehicle's SoftJet-v0 (render_mode kept only if a single env has it)."""
        kw = {k: getattr(self, k) for k in EnvConfig.option_names()}
        return EnvConfig(**kw)


__all__ = ["CRANK_SPEED_RANGE_NAMES", "DEFAULT_CRANK_SPEED_RANGE", "ENERGY_OPTIONS", "EnvConfig", "READING_OPTIONS",
           "check_integer", "check_pair",
           "VectorEnvConfig", "named_crank_speed_range"]
