"""Residual policies: a fixed base controller plus a learned correction (docs/TRAINING.md, "Residual policies").

The action sent to the environment is

    a = clip(base(o) + scale * r, -1, 1)

with o the raw (unnormalized) observation, ``base`` a numpy controller (observation -> normalized
actions) and r in [-1, 1] the output of the learned network (which sees the normalized
observation when the run uses VecNormalize). This is residual policy learning (Silver et al. 2018,
"Residual Policy Learning"; Johannink et al. 2019, "Residual Reinforcement Learning for Robot
Control"): a freshly initialised network outputs r ~ 0 (exactly 0 with ``zero_init``, the default:
the actor's output layer starts at zero), so training starts AT the base controller's return and
only has to improve on it.

Bases:

* ``heading_controller``: :class:`~softjet_env.rl.heading_controller.HeadingController`
  (SoftJet3D-v0), with optional ``gains`` (``k_psi``, ``k_r``, ``k_theta``, ``lookahead``,
  ``crank_action``);
* an optimized crank-angle law (SoftJet-v0): a result JSON of ``softjet optimize`` by shipped name
  (``optimized_efficient_cruise``, in ``assets/policies/``) or by path. A periodic schedule is
  refused: its command depends on the time since the episode started, which the observation does
  not carry, so base + residual would not be a function of the observation.

A config sets ``residual: "dict(base='heading_controller', scale=0.3)"``; :func:`parse_residual`
turns it into a self-contained, JSON-ready spec (the law's parameters or the controller's gains
and observation layout inline), which ``run_info.json``, the model zip (attribute
``softjet_residual``) and the exported ``.npz`` carry, so a run never depends on the base file
again. Nothing here imports stable-baselines3 or torch at module level: the SB3 parts
(:func:`make_residual_vec_env`, :func:`prepare_model`) import them when called.
"""

from __future__ import annotations

import inspect
import json
import math
import os
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from ..envs.softjet3d import VEHICLE_OBSERVATION_3D, SoftJet3DConfig
from ..envs.tasks3d import TASKS3D
from ..errors import ParameterError
from ..resources import available, resolve
from .heading_controller import HeadingController
from .optimize import CrankAngleLaw, is_law_file
from .rollouts import ENV_IDS
from .zoo import zoo_dict

#: The format tag of a residual spec.
FORMAT = "softjet-residual-1"
HEADING_CONTROLLER = "heading_controller"
#: Keys a ``residual`` config entry may set.
KEYS = ("base", "scale", "gains", "zero_init", "initial_log_std")
#: Allowed residual scale: 0 < scale <= SCALE_MAX (normalized action units per unit of network output).
SCALE_MAX = 2.0
#: The attribute of an SB3 model (saved in its zip's ``data``) holding the residual spec.
MODEL_ATTRIBUTE = "softjet_residual"
_GAINS = ("k_psi", "k_r", "k_theta", "lookahead", "crank_action")


# -- the spec -------------------------------------------------------------------------------------------
def _eval_text(value, key: str) -> dict[str, Any]:
    """``"dict(base='x', scale=0.3)"`` (rl-zoo3's style of dict-valued strings) or a mapping -> dict."""
    if not isinstance(value, (dict, str)):
        raise ParameterError(key, f"expected a dict or a string such as \"dict(base='heading_controller',"
                             f" scale=0.3)\", got {value!r}")
    return zoo_dict(value, key)


def _number(key: str, value) -> float:
    ok = not isinstance(value, bool) and isinstance(value, (int, float, np.integer, np.floating))
    return float(value) if ok else math.nan


def _check_scale(value, key: str = "residual.scale") -> float:
    s = _number(key, value)
    if not (math.isfinite(s) and 0.0 < s <= SCALE_MAX):
        raise ParameterError(key, f"must be a number with 0 < scale <= {SCALE_MAX:g} (normalized action units),"
                             f" got {value!r}")
    return s


def _law_file(base: str) -> Path:
    """The optimized-law JSON named ``base`` (a shipped name or a path)."""
    try:
        p = resolve("law", base, key="residual.base")
    except ParameterError:
        p = None
    if p is None or not is_law_file(p):
        laws = [n for n in available("law") if is_law_file(resolve("law", n))]
        what = f"{base!r} is not a result JSON of softjet optimize" if p is not None else f"unknown base {base!r}"
        raise ParameterError("residual.base", f"{what}; allowed: {HEADING_CONTROLLER!r}, a shipped optimized law"
                             f" ({', '.join(laws) or 'none shipped'}) or the path of a softjet optimize JSON")
    return p


def parse_residual(value, *, env_id: str = "SoftJet-v0", env_kwargs: dict[str, Any] | None = None) -> dict[str, Any]:
    """The self-contained residual spec of a config's ``residual`` entry (see the module docstring).

    ``env_id`` and ``env_kwargs`` are the run's: a law base needs SoftJet-v0, the heading
    controller SoftJet3D-v0 (its observation layout is taken from the run's task).
    """
    d = _eval_text(value, "residual")
    unknown = [k for k in d if k not in KEYS]
    if unknown:
        raise ParameterError(f"residual.{unknown[0]}", f"unknown key {unknown[0]!r}; allowed: {', '.join(KEYS)}")
    if "base" not in d:
        raise ParameterError("residual.base", f"is required ({HEADING_CONTROLLER!r} or an optimized law)")
    if "scale" not in d:
        raise ParameterError("residual.scale", f"is required (0 < scale <= {SCALE_MAX:g})")
    if env_id not in ENV_IDS:
        raise ParameterError("env_id", f"unknown environment {env_id!r}; allowed: {', '.join(ENV_IDS)}")
    base = d["base"]
    if not isinstance(base, (str, os.PathLike)):
        raise ParameterError("residual.base", f"must be a name or a path, got {base!r}")
    base = str(base)
    zero_init = d.get("zero_init", True)
    if not isinstance(zero_init, (bool, np.bool_)):
        raise ParameterError("residual.zero_init", f"must be true or false, got {zero_init!r}")
    log_std = d.get("initial_log_std")
    if log_std is not None:
        v = _number("residual.initial_log_std", log_std)
        if not (math.isfinite(v) and -5.0 <= v <= 1.0):
            raise ParameterError("residual.initial_log_std", f"must be a number in [-5, 1] (natural log of the"
                                 f" network action's std), got {log_std!r}")
        log_std = v
    spec: dict[str, Any] = {"format": FORMAT, "base": base, "scale": _check_scale(d["scale"]),
                            "zero_init": bool(zero_init), "initial_log_std": log_std, "env_id": env_id}
    kw = dict(env_kwargs or {})
    if base == HEADING_CONTROLLER:
        if env_id != "SoftJet3D-v0":
            raise ParameterError("residual.base", f"{HEADING_CONTROLLER!r} steers SoftJet3D-v0 vehicles; this run"
                                 f" trains {env_id} (use an optimized law)")
        gains = d.get("gains") or {}
        if not isinstance(gains, dict):
            raise ParameterError("residual.gains", f"must be a dict of {', '.join(_GAINS)}, got {gains!r}")
        bad = [k for k in gains if k not in _GAINS]
        if bad:
            raise ParameterError(f"residual.gains.{bad[0]}", f"unknown gain {bad[0]!r}; allowed: {', '.join(_GAINS)}")
        defaults = {k: p.default for k, p in inspect.signature(HeadingController.__init__).parameters.items()
                    if k in _GAINS}
        full = {}
        for k in _GAINS:
            v = _number(f"residual.gains.{k}", gains.get(k, defaults[k]))
            if not math.isfinite(v):
                raise ParameterError(f"residual.gains.{k}", f"must be a finite number, got {gains[k]!r}")
            full[k] = v
        if not full["lookahead"] > 0:
            raise ParameterError("residual.gains.lookahead", f"must be > 0 m, got {full['lookahead']!r}")
        if not -1.0 <= full["crank_action"] <= 1.0:
            raise ParameterError("residual.gains.crank_action", f"must be in [-1, 1], got {full['crank_action']!r}")
        task = SoftJet3DConfig.from_kwargs(**kw).task
        names = [e.name for e in VEHICLE_OBSERVATION_3D + TASKS3D[task].observation_entries]
        spec.update(kind=HEADING_CONTROLLER, n_actions=3, gains=full, observation_names=names, task=task)
        return spec
    if "gains" in d:
        raise ParameterError("residual.gains", f"only the {HEADING_CONTROLLER!r} base takes gains")
    path = _law_file(base)
    law = json.loads(path.read_text(encoding="utf-8"))
    if law["law"] != "crank_angle":
        raise ParameterError("residual.base", f"{path} is a {law['law']!r} law; a residual base must be a feedback"
                             " law of the observation (crank_angle): a periodic schedule depends on the time"
                             " since the episode started, which the observation does not carry")
    if env_id != "SoftJet-v0":
        raise ParameterError("residual.base", f"an optimized crank-angle law drives SoftJet-v0 vehicles; this run"
                             f" trains {env_id} (use {HEADING_CONTROLLER!r})")
    spec.update(kind="crank_angle", n_actions=1, source=path.name,
                law={"law": "crank_angle", "bins": int(law["bins"]), "params": [float(v) for v in law["params"]],
                     "task": law.get("settings", {}).get("task"), "best_return": law.get("best_return"),
                     "env_kwargs": law.get("env_kwargs")})
    return spec


def check_spec(spec, key: str = "residual") -> dict[str, Any]:
    """Validate a stored spec (from a zip, ``run_info.json`` or an ``.npz``) and return it."""
    if isinstance(spec, str):
        try:
            spec = json.loads(spec)
        except json.JSONDecodeError as exc:
            raise ParameterError(key, f"not a residual spec ({exc})") from None
    if not isinstance(spec, dict) or spec.get("format") != FORMAT:
        raise ParameterError(key, f"not a residual spec of format {FORMAT!r}: {spec!r}")
    _check_scale(spec.get("scale"), f"{key}.scale")
    if spec.get("kind") not in ("crank_angle", HEADING_CONTROLLER):
        raise ParameterError(f"{key}.kind", f"unknown base kind {spec.get('kind')!r}")
    return spec


# -- the base and the action mapping ----------------------------------------------------------------------
class _Entry:
    """An observation entry known by name only (what HeadingController reads)."""

    def __init__(self, name: str):
        self.name = name


class BaseController:
    """The base of a spec: ``base(obs)`` (n, n_obs) raw observations -> (n, n_actions) float64 in [-1, 1]."""

    def __init__(self, spec: dict[str, Any]):
        spec = check_spec(spec)
        self.kind = spec["kind"]
        self.n_actions = int(spec["n_actions"])
        if self.kind == HEADING_CONTROLLER:
            self.n_obs = len(spec["observation_names"])
            self._ctrl = HeadingController([_Entry(n) for n in spec["observation_names"]], **spec["gains"])
        else:
            self.n_obs = None
            self._law = CrankAngleLaw(spec["law"]["params"], int(spec["law"]["bins"]))

    def __call__(self, obs) -> np.ndarray:
        o = np.atleast_2d(np.asarray(obs, dtype=np.float64))
        if self.n_obs is not None and o.shape[1] != self.n_obs:
            raise ParameterError("observation", f"the {self.kind} base expects {self.n_obs} entries per observation,"
                                 f" got {o.shape[1]}")
        if self.kind == HEADING_CONTROLLER:
            return np.asarray(self._ctrl(o), dtype=np.float64).reshape(o.shape[0], 3)
        return self._law.actions(o)[:, None]


def make_base(spec) -> BaseController:
    return BaseController(spec)


def residual_action(base_action, residual, scale: float) -> np.ndarray:
    """clip(base + scale * residual, -1, 1), float64, of the shape of ``base_action``."""
    b = np.asarray(base_action, dtype=np.float64)
    r = np.asarray(residual, dtype=np.float64).reshape(b.shape)
    return np.clip(b + float(scale) * r, -1.0, 1.0)


class ResidualPolicy:
    """A loaded network policy (``predict`` on raw observations; a ``NormalizedPolicy`` normalizes
    them itself) plus the spec's base: ``predict`` returns clip(base(obs) + scale * r, -1, 1)
    like SB3's ``(action, state)``, float32, (n, n_actions) or (n_actions,) for one observation."""

    def __init__(self, policy, spec):
        self.residual = policy
        self.spec = check_spec(spec)
        self.scale = float(self.spec["scale"])
        self.base = BaseController(self.spec)
        self.observation_space = getattr(policy, "observation_space", None)
        self.action_space = getattr(policy, "action_space", None)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = False):
        obs = np.asarray(observation)
        single = obs.ndim == 1
        o2 = np.atleast_2d(obs)
        r, state = self.residual.predict(o2, state=state, episode_start=episode_start, deterministic=deterministic)
        a = residual_action(self.base(o2), r, self.scale).astype(np.float32)
        return (a[0] if single else a), state

    def __getattr__(self, name: str) -> Any:  # num_timesteps, policy, ... of the network's model
        if name == "residual":
            raise AttributeError(name)
        return getattr(self.residual, name)


# -- stored specs ---------------------------------------------------------------------------------------
def spec_of_zip(path: str | os.PathLike) -> dict[str, Any] | None:
    """The residual spec saved in an SB3 model zip (its ``data``), or None."""
    try:
        with zipfile.ZipFile(path) as zf:
            data = json.loads(zf.read("data"))
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        return None
    spec = data.get(MODEL_ATTRIBUTE) if isinstance(data, dict) else None
    return check_spec(spec, f"{Path(path).name}: {MODEL_ATTRIBUTE}") if spec is not None else None


def spec_of_run_info(path: str | os.PathLike | None) -> dict[str, Any] | None:
    """The residual spec recorded in a ``run_info.json``, or None."""
    if path is None:
        return None
    try:
        info = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    spec = info.get("residual") if isinstance(info, dict) else None
    return check_spec(spec, f"{Path(path).name}: residual") if spec is not None else None


# -- stable-baselines3 (imported when called) -----------------------------------------------------------------
_VEC_CLASS = None


def _vec_class():
    global _VEC_CLASS
    if _VEC_CLASS is None:
        from stable_baselines3.common.vec_env import VecEnvWrapper

        class ResidualVecEnv(VecEnvWrapper):
            """Between the vehicles' VecEnv and VecMonitor/VecNormalize: the agent's actions are the
            residual r; the vehicles get clip(base(o) + scale r, -1, 1), o the raw observation of
            the step before (after an autoreset, the new episode's first). Same spaces as the
            wrapped env; ``infos[i]["base_action"]`` holds the base's action of the step."""

            def __init__(self, venv, spec):
                super().__init__(venv)
                # not ``spec``: VecMonitor reads ``venv.spec.id`` (Gymnasium's EnvSpec)
                self.residual_spec = check_spec(spec)
                self.scale = float(self.residual_spec["scale"])
                self.base = BaseController(self.residual_spec)
                if self.base.n_actions != venv.action_space.shape[0]:
                    raise ParameterError("residual.base", f"the {self.base.kind} base gives {self.base.n_actions}"
                                         f" actions; the environment takes {venv.action_space.shape[0]}")
                self._obs = None
                self._base_action = None

            def reset(self):
                self._obs = np.asarray(self.venv.reset())
                return self._obs

            def step_async(self, actions) -> None:
                if self._obs is None:
                    raise RuntimeError("ResidualVecEnv.step_async before reset")
                self._base_action = self.base(self._obs)
                self.venv.step_async(residual_action(self._base_action, actions, self.scale).astype(np.float32))

            def step_wait(self):
                obs, reward, done, infos = self.venv.step_wait()
                for i, info in enumerate(infos):
                    info["base_action"] = self._base_action[i].copy()
                self._obs = np.asarray(obs)
                return obs, reward, done, infos

        _VEC_CLASS = ResidualVecEnv
    return _VEC_CLASS


def make_residual_vec_env(venv, spec):
    """Wrap an SB3 VecEnv of raw observations so that its actions are residuals (see the module docstring)."""
    return _vec_class()(venv, spec)


def _output_layers(model):
    """(torch Linear output layer of the actor's mean, log-std parameter or layer or None) of an SB3 model."""
    import torch.nn as nn

    name = type(model).__name__.lower()
    pol = model.policy
    if name == "ppo":
        return pol.action_net, getattr(pol, "log_std", None)
    if name == "sac":
        return pol.actor.mu, pol.actor.log_std
    if name == "td3":
        lin = [m for m in pol.actor.mu if isinstance(m, nn.Linear)]
        return lin[-1], None
    raise ParameterError("algo", f"residual training supports PPO, SAC and TD3, not {type(model).__name__}")


def prepare_model(model, spec) -> None:
    """Make a freshly built SB3 model a residual one: record the spec on it (saved in its zip), and
    with ``zero_init`` zero the actor's output layer (r = 0 exactly: the untrained policy IS the
    base); ``initial_log_std`` sets the initial exploration std of r (PPO: its log_std; SAC: the
    log-std head's bias, its weights zeroed)."""
    import torch

    spec = check_spec(spec)
    setattr(model, MODEL_ATTRIBUTE, spec)
    out, log_std = _output_layers(model)
    with torch.no_grad():
        if spec.get("zero_init", True):
            out.weight.zero_()
            out.bias.zero_()
        v = spec.get("initial_log_std")
        if v is not None:
            if isinstance(log_std, torch.nn.Linear):
                log_std.weight.zero_()
                log_std.bias.fill_(float(v))
            elif isinstance(log_std, torch.nn.Parameter):
                log_std.fill_(float(v))
            else:
                raise ParameterError("residual.initial_log_std", f"{type(model).__name__} has no learned log std"
                                     " (TD3 explores with action noise: noise_type, noise_std)")
    if type(model).__name__ == "TD3":  # the target actor starts as a copy of the actor
        model.policy.actor_target.load_state_dict(model.policy.actor.state_dict())


__all__ = ["FORMAT", "HEADING_CONTROLLER", "KEYS", "MODEL_ATTRIBUTE", "SCALE_MAX", "BaseController",
           "ResidualPolicy", "check_spec", "make_base", "make_residual_vec_env", "parse_residual",
           "prepare_model", "residual_action", "spec_of_run_info", "spec_of_zip"]
