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

import numpy as np
from gymnasium.vector import AutoresetMode

from .. import limits
from ..errors import ParameterError
from ..physics.hull import check_added_mass_law
from ..physics.readings import check_reading
from ..prototypes.prototype import Prototype, load_prototype
from ..realism.config import Realism, load_realism, realism_from_mapping
from ..sim.backends import check_backend
from ..sim.mjcf import OFFSCREEN_HEIGHT, OFFSCREEN_WIDTH
from .randomization import DomainRandomization
from .rendering import check_render_mode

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



def check_number(key: str, value, unit: str, *, positive: bool = False, upper: float = math.inf) -> float:
    """``value`` as a finite float >= 0 (> 0 if ``positive``) and <= ``upper``; anything else raises
    ParameterError naming ``key`` and quoting the value in ``unit``."""
    ok = not isinstance(value, bool) and isinstance(value, (int, float)) or _is_numpy_number(value)
    v = float(value) if ok else math.nan
    if not (math.isfinite(v) and (v > 0 if positive else v >= 0) and v <= upper):
        rel = "> 0" if positive else ">= 0"
        up = f" and <= {upper:g}" if math.isfinite(upper) else ""
        raise ParameterError(key, f"must be a finite number {rel}{up} ({unit}), got {value!r}")
    return v


def _is_numpy_number(value) -> bool:
    return isinstance(value, (np.floating, np.integer))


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
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ParameterError(key, f"must be an integer, got {value!r}")
    if value < low or (high is not None and value > high):
        upper = f", {high}]" if high is not None else ", inf)"
        raise ParameterError(key, f"must lie in [{low}{upper}, got {value!r}")
    return int(value)


def task_options_of(tasks) -> dict:
    """Every option the tasks ``tasks`` (name -> class) declare, by name (the first declaration)."""
    out = {}
    for cls in tasks.values():
        for option in cls.options:
            out.setdefault(option.name, option)
    return out


@dataclasses.dataclass(frozen=True, init=False)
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
    #: None (the exact observation, the command as given, still water), or a realism file (a
    #: shipped name such as ``"default"``, a path, a mapping, or a Realism; docs/REALISM.md)
    realism: Any = None
    #: with ``realism``: the exact observation first, then the readings (a privileged critic)
    realism_keep_exact: bool = False
    command_change_cost: float = 0.01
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
    #: The chosen task's options by name (envs/tasks.py ``TaskOption``), filled with its defaults:
    #: given as plain keywords (``target_speed_range=...``), read as attributes.
    task_options: dict[str, Any] = dataclasses.field(default_factory=dict)

    #: The kind of hull whose backends ``backend`` names (sim/backends.py).
    backend_kind: ClassVar[str] = "surge"

    #: Render modes this adapter offers.

    render_modes: ClassVar[tuple[str, ...]] = RENDER_MODES

    # -- construction ---------------------------------------------------------------------------
    def __init__(self, **kwargs):
        """The options as keywords; a task's options are plain keywords too (``task_options``)."""
        fields = {f.name: f for f in dataclasses.fields(self)}
        task_options = dict(kwargs.pop("task_options", None) or {})
        for key in [k for k in kwargs if k not in fields]:
            task_options[key] = kwargs.pop(key)
        for name, f in fields.items():
            if name == "task_options":
                value = task_options
            elif name in kwargs:
                value = kwargs[name]
            else:
                value = f.default if f.default is not dataclasses.MISSING else f.default_factory()
            object.__setattr__(self, name, value)
        self.__post_init__()

    def __getattr__(self, name: str):
        # a task option as an attribute: the chosen task's value, or another task's default
        if name.startswith("_") or "task_options" not in self.__dict__:
            raise AttributeError(name)
        options = self.__dict__["task_options"]
        if name in options:
            return options[name]
        for option in task_options_of(type(self).task_registry()).values():
            if option.name == name:
                return option.default
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    @classmethod
    def task_registry(cls) -> dict:
        """The tasks this environment offers by name (envs/tasks.py, the vehicle's view)."""
        from .tasks import tasks_for  # lazy: import cycle, tasks.py imports this module's checks

        return tasks_for(cls.backend_kind)

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """The options that are fields (everything but the tasks' options)."""
        return tuple(f.name for f in dataclasses.fields(cls) if f.name != "task_options")

    @classmethod
    def option_names(cls) -> tuple[str, ...]:
        """Every keyword: the fields and every registered task's options."""
        return cls.field_names() + tuple(n for n in task_options_of(cls.task_registry()) if n not in cls.field_names())

    def _check_task_options(self, tasks) -> None:
        """Validate the task's options with its declarations and fill its defaults; another task's
        option is refused unless at its default (an ignored option would be a silent wrong result)."""
        declared = task_options_of(tasks)
        mine = {o.name: o for o in tasks[self.task].options}
        out = {}
        for key, value in self.task_options.items():
            if key in mine:
                out[key] = mine[key].check(key, value)
            elif key in declared:
                option = declared[key]
                if value != option.default:
                    users = [repr(name) for name, cls in tasks.items() if key in {o.name for o in cls.options}]
                    raise ParameterError(key, f"only the task {' and '.join(users)} uses it; task {self.task!r} would "
                                         f"ignore it, got {value!r} (leave it at its default, {option.default!r})")
            else:
                type(self).check_names({key: value})
        for name, option in mine.items():
            out.setdefault(name, option.default)
        object.__setattr__(self, "task_options", out)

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
        """The options as keywords (``from_kwargs(**c.to_kwargs()) == c``), the task's too."""
        kw = {name: getattr(self, name) for name in self.field_names()}
        kw.update(self.task_options)
        return kw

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

        check_added_mass_law(self.added_mass)
        check_backend(self.backend, kind=self.backend_kind)

        s = self.reset_noise_scale
        if isinstance(s, bool) or not isinstance(s, (int, float)) or not (math.isfinite(s) and s >= 0):
            raise ParameterError("reset_noise_scale", f"must be a finite number >= 0, got {s!r}")
        set_(self, "reset_noise_scale", float(s))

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

        r = self.realism
        if isinstance(r, os.PathLike):
            r = os.fspath(r)
        if r is None or isinstance(r, Realism):
            model = r
        elif isinstance(r, str):
            model = load_realism(r)
        elif isinstance(r, Mapping):
            model = realism_from_mapping(r, "realism")
            r = model  # frozen: a caller's dict changed later cannot reach us
        else:
            raise ParameterError("realism", f"expected None, a realism file (shipped name or path), a mapping or a"
                                 f" Realism, got {r!r}")
        set_(self, "realism", r)
        set_(self, "_realism", model)
        if model is None and self._randomization.realism_ranges is not None:
            first = next(iter(self._randomization.realism_ranges.ranges))
            raise ParameterError("domain_randomization", f"the file draws {first!r} (a sensor, delay or current"
                                 " statistic): give realism= a realism file too (e.g. realism=\"default\")")
        if not isinstance(self.realism_keep_exact, bool):
            raise ParameterError("realism_keep_exact", f"expected True or False, got {self.realism_keep_exact!r}")
        if self.realism_keep_exact and model is None:
            raise ParameterError("realism_keep_exact", "keeps the exact observation before the readings of realism=;"
                                 " without realism the observation is the exact one already")

        c = self.command_change_cost
        if isinstance(c, bool) or not isinstance(c, (int, float)) or not (math.isfinite(c) and c >= 0):
            raise ParameterError("command_change_cost", f"must be a finite number >= 0, got {c!r}")
        set_(self, "command_change_cost", float(c))

        self._check_task_options(TASKS)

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
    def realism_model(self) -> Realism | None:
        """The validated realism file (None: no realism)."""
        return self._realism  # type: ignore[attr-defined]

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


@dataclasses.dataclass(frozen=True, init=False)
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
        names = super().option_names()
        return tuple("max_episode_steps" if k == "max_episode_steps_override" else k for k in names)

    def to_kwargs(self) -> dict[str, Any]:
        kw = super().to_kwargs()
        kw["max_episode_steps"] = kw.pop("max_episode_steps_override")
        return kw

    def __post_init__(self):
        super().__post_init__()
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
        kw = {k: getattr(self, k) for k in EnvConfig.field_names()}
        return EnvConfig(**kw, **self.task_options)


__all__ = ["CRANK_SPEED_RANGE_NAMES", "DEFAULT_CRANK_SPEED_RANGE", "EnvConfig", "READING_OPTIONS",
           "check_integer", "check_number", "check_pair", "task_options_of",
           "VectorEnvConfig", "named_crank_speed_range"]
