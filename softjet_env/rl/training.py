"""Training SoftJet-v0 and SoftJet3D-v0 controllers with stable-baselines3 (PPO, SAC, TD3); needs the
``train`` extra.

The hyperparameter files in ``train/configs/*.yaml`` are in rl-zoo3's format (top-level key the
environment id, ``n_timesteps``, ``policy``, ``n_envs``, ``normalize``, ``env_kwargs``,
``policy_kwargs`` as a string, ``lin_<v>`` schedules, everything else passed to the algorithm), so
the same file also works with ``python -m rl_zoo3.train``. Here the training vehicles run in one
batched :class:`~softjet_env.rl.sb3_vec_env.SoftJetVecEnv` (``mujoco.batch``) instead of rl-zoo3's one
process-local environment per vehicle. The config's top-level key chooses the environment:
``SoftJet-v0`` (:class:`~softjet_env.rl.sb3_vec_env.SoftJetVecEnv`) or ``SoftJet3D-v0``
(:class:`~softjet_env.rl.sb3_vec_env.SoftJet3DVecEnv`, the free-body batch). One key is softjet's
own: ``residual`` trains a residual policy over a base controller (:mod:`softjet_env.rl.residual`;
rl-zoo3 does not know it, so such a file is for ``softjet train`` only).

A run directory holds::

    run_info.json                       algorithm, hyperparameters, seed, steps, wall time
    model.zip, model_vecnormalize.pkl   the final policy and its normalization statistics (the zip
                                        also carries them, and its run information, as plain JSON)
    checkpoints/<algo>_<steps>_steps.zip (+ _vecnormalize.pkl)   written atomically
    tb/                                 TensorBoard logs

stable_baselines3 is imported lazily, inside the functions.
"""

from __future__ import annotations

import functools
import inspect
import json
import math
import os
import sys
import time
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic_files import atomic_write, atomic_write_json, check_output_dir
from ..envs.config import EnvConfig
from ..envs.softjet3d import SoftJet3DConfig
from ..errors import ParameterError
from ..resources import resolve
from .curves import CURVE_KEYS, make_curve_callback, resolve_eval_settings
from .policies import RUN_INFO, save_model_atomic, vecnormalize_path_for
from .residual import make_residual_vec_env, parse_residual, prepare_model, spec_of_zip
from .rollouts import ENV_ID, ENV_IDS, check_env_id  # the environment ids a config may train
from .zoo import normalize_setting, zoo_dict

ALGOS = ("ppo", "sac", "td3")
#: rl-zoo3 keys that are not algorithm arguments.
_ZOO_KEYS = ("n_timesteps", "policy", "n_envs", "normalize", "env_kwargs", "policy_kwargs",
             "env_wrapper", "frame_stack", "callback", "normalize_kwargs", "vec_env_wrapper")
#: softjet's own config keys (not rl-zoo3's, not algorithm arguments): ``residual`` trains a
#: residual policy over a base controller (:mod:`softjet_env.rl.residual`).
_SOFTJET_KEYS = ("residual",)


def algo_class(algo: str):
    """SB3's class of ``algo`` ("ppo", "sac", "td3")."""
    import stable_baselines3 as sb3

    algo = algo.lower()
    if algo not in ALGOS:
        raise ParameterError("algo", f"unknown algorithm {algo!r}; allowed: {', '.join(ALGOS)}")
    return {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}[algo]


def algo_from_config_path(path: str | os.PathLike) -> str | None:
    """``ppo_cruise.yaml`` -> ``"ppo"`` (None if the name does not start with an algorithm)."""
    stem = Path(path).stem.lower()
    head = stem.split("_", 1)[0]
    return head if head in ALGOS else None


def resolve_config(config: str | os.PathLike) -> Path:
    """A shipped config by name (``ppo_cruise``) or a user's file by path."""
    return resolve("config", config, key="config")


def _read_yaml(path: Path):
    import yaml

    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8-sig"))
    except UnicodeDecodeError as exc:
        raise ParameterError("config", f"{path} is not UTF-8 text (byte {exc.start})") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{path}, line {mark.line + 1}" if mark is not None else str(path)
        what = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ParameterError("config", f"{where}: invalid YAML: {what}") from None
    return data or {}


def config_env_id(path: str | os.PathLike) -> str:
    """The environment id a config trains: its one top-level key among :data:`ENV_IDS` (SoftJet-v0
    when it has none, so that :func:`load_config` names the key it misses)."""
    path = resolve_config(path)
    data = _read_yaml(path)
    found = [k for k in ENV_IDS if isinstance(data, dict) and k in data]
    if not found:
        return ENV_ID
    if len(found) > 1:
        keys = sorted(data) if isinstance(data, dict) else type(data).__name__
        raise ParameterError("config", f"{path} needs exactly one top-level key among {', '.join(ENV_IDS)}"
                             f" (found {keys})")
    return found[0]


def load_config(path: str | os.PathLike, env_id: str | None = None) -> dict[str, Any]:
    """Read an rl-zoo3 hyperparameter file and return the entry of ``env_id`` (a plain dict).

    ``env_id`` defaults to the file's environment (:func:`config_env_id`). ``path`` may also name a
    shipped config (``ppo_cruise``). Invalid YAML is reported with the file and the line of the
    mistake.
    """
    path = resolve_config(path)
    data = _read_yaml(path)
    if env_id is None:
        env_id = config_env_id(path)
    if not isinstance(data, dict) or env_id not in data:
        found = sorted(data) if isinstance(data, dict) else type(data).__name__
        raise ParameterError("config", f"{path} has no top-level key {env_id!r} (found {found})")
    if not isinstance(data[env_id], dict):
        raise ParameterError("config", f"{path}: {env_id} must be a table of hyper-parameters")
    return dict(data[env_id])


def algo_arguments(algo: str) -> list[str]:
    """Keyword arguments the algorithm's constructor takes (what a config may set besides rl-zoo3's keys)."""
    cls = algo_class(algo)
    skip = {"self", "policy", "env", "policy_kwargs", "seed", "device", "verbose", "tensorboard_log",
            "_init_setup_model", "action_noise"}
    params = inspect.signature(cls.__init__).parameters
    names = [n for n, prm in params.items() if n not in skip and prm.kind is not inspect.Parameter.VAR_KEYWORD]
    if algo != "ppo":
        names += ["noise_type", "noise_std"]  # rl-zoo3's action-noise keys (TD3, SAC)
    return sorted(names)


def check_hyperparams(algo: str, algo_kwargs: dict[str, Any], source="config") -> None:
    """Refuse a hyper-parameter the algorithm does not take, naming it and listing the valid ones."""
    valid = algo_arguments(algo)
    unknown = [k for k in algo_kwargs if k not in valid]
    if unknown:
        raise ParameterError(
            source, f"unknown hyper-parameter{'s' if len(unknown) > 1 else ''} {', '.join(map(repr, unknown))}"
            f" for {algo.upper()}; valid: {', '.join(valid)} (and rl-zoo3's {', '.join(_ZOO_KEYS)})")


def rollout_unit(algo: str, algo_kwargs: dict[str, Any], n_envs: int) -> int:
    """Environment steps SB3 collects between two checks of the step budget.

    PPO collects whole rollouts of n_steps x n_envs; SAC and TD3 collect train_freq steps of every
    vehicle (train_freq in steps; an episode-based train_freq counts as one step here).
    """
    if algo == "ppo":
        return int(algo_kwargs.get("n_steps", 2048)) * int(n_envs)
    freq = algo_kwargs.get("train_freq", 1)
    if isinstance(freq, (tuple, list)):
        freq = freq[0] if len(freq) == 2 and str(freq[1]) == "step" else 1
    return max(1, int(freq)) * int(n_envs)


def steps_trained(requested_total: int, start: int, unit: int) -> int:
    """The step count a run ends at: the first whole multiple of ``unit`` past ``start`` at or above
    ``requested_total`` (SB3 stops only between collections)."""
    remaining = requested_total - start
    return start + unit * max(0, math.ceil(remaining / unit))


def check_env_kwargs(env_kwargs: dict[str, Any], env_id: str = ENV_ID) -> None:
    """Validate ``env_kwargs`` as the environment's options (:class:`~softjet_env.envs.config.EnvConfig`,
    or :class:`~softjet_env.envs.softjet3d.SoftJet3DConfig` for SoftJet3D-v0): an unknown or invalid
    keyword is refused here, before anything is trained or written."""
    if env_id not in ENV_IDS:
        raise ParameterError("env_id", f"unknown environment {env_id!r}; allowed: {', '.join(ENV_IDS)}")
    (SoftJet3DConfig if env_id == "SoftJet3D-v0" else EnvConfig).from_kwargs(**env_kwargs)


def _eval_dict(text, key: str) -> dict[str, Any]:
    """rl-zoo3 evaluates dict-valued strings such as ``"dict(net_arch=[64, 64])"`` (torch's ``nn`` named)."""
    if isinstance(text, str):
        import torch.nn as nn  # (the train extra; names allowed in the string, as in rl-zoo3)

        return zoo_dict(text, key, {"nn": nn})
    return zoo_dict(text, key)


def _schedule(value):
    """rl-zoo3's ``lin_<v>`` (v falling linearly to 0 over the run) as SB3's own LinearSchedule: a
    saved model pickles its schedules, and a project class there would tie every zip to this
    module's path (plain ``PPO.load`` in an interpreter without softjet_env must work)."""
    if isinstance(value, str) and value.startswith("lin_"):
        from stable_baselines3.common.utils import LinearSchedule

        return LinearSchedule(float(value[4:]), 0.0, 1.0)
    if isinstance(value, str):
        return float(value)
    return value


def parse_hyperparams(hp: dict[str, Any]) -> dict[str, Any]:
    """Split an rl-zoo3 entry into what :func:`train` needs."""
    hp = dict(hp)
    unsupported = [k for k in ("env_wrapper", "frame_stack", "callback", "vec_env_wrapper") if hp.get(k)]
    if unsupported:
        raise ParameterError("config", f"keys not supported by `softjet train`: {unsupported}")
    normalize, norm_kwargs = normalize_setting(hp.get("normalize", False))
    norm_kwargs.update(_eval_dict(hp.get("normalize_kwargs"), "normalize_kwargs"))
    algo_kwargs = {k: v for k, v in hp.items() if k not in _ZOO_KEYS and k not in _SOFTJET_KEYS}
    for key in ("learning_rate", "clip_range", "clip_range_vf"):
        if key in algo_kwargs:
            algo_kwargs[key] = _schedule(algo_kwargs[key])
    if "train_freq" in algo_kwargs and isinstance(algo_kwargs["train_freq"], list):
        algo_kwargs["train_freq"] = tuple(algo_kwargs["train_freq"])
    if "n_timesteps" not in hp:
        raise ParameterError("config", "n_timesteps is required")
    return {
        "n_timesteps": int(float(hp["n_timesteps"])),
        "policy": hp.get("policy", "MlpPolicy"),
        "n_envs": int(hp.get("n_envs", 1)),
        "normalize": normalize,
        "normalize_kwargs": norm_kwargs,
        "env_kwargs": dict(hp.get("env_kwargs") or {}),
        "policy_kwargs": _eval_dict(hp.get("policy_kwargs"), "policy_kwargs"),
        "algo_kwargs": algo_kwargs,
        "residual": hp.get("residual"),
    }


def add_action_noise(algo: str, algo_kwargs: dict[str, Any], n_actions: int) -> dict[str, Any]:
    """rl-zoo3's ``noise_type``/``noise_std`` keys -> an action-noise object (TD3/SAC)."""
    kwargs = dict(algo_kwargs)
    noise_type = kwargs.pop("noise_type", None)
    noise_std = float(kwargs.pop("noise_std", 0.1))
    if noise_type is None:
        return kwargs
    from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

    mean, sigma = np.zeros(n_actions), noise_std * np.ones(n_actions)
    if noise_type == "normal":
        kwargs["action_noise"] = NormalActionNoise(mean, sigma)
    elif noise_type == "ornstein-uhlenbeck":
        kwargs["action_noise"] = OrnsteinUhlenbeckActionNoise(mean, sigma)
    else:
        raise ParameterError("noise_type", f"unknown {noise_type!r}")
    return kwargs


def make_model(algo: str, hp: dict[str, Any], venv, *, seed: int | None, device: str = "cpu", verbose: int = 0,
               tensorboard_log: str | None = None):
    """A new SB3 model of ``algo`` on ``venv`` from parsed hyper-parameters (:func:`parse_hyperparams`):
    the policy, its kwargs, the algorithm's arguments and rl-zoo3's action noise (:func:`add_action_noise`)."""
    kwargs = add_action_noise(algo, hp["algo_kwargs"], venv.action_space.shape[0])
    return algo_class(algo)(hp["policy"], venv, seed=seed, device=device, verbose=verbose,
                            tensorboard_log=tensorboard_log, policy_kwargs=hp["policy_kwargs"] or None, **kwargs)


def logger_without_folder(verbose: int):
    """An SB3 logger that writes no files: printing only when ``verbose``.

    Without tensorboard SB3's own default logger still creates an empty ``SB3-<date>`` folder in
    the system's temporary folder on every ``learn`` (stable_baselines3.common.logger.configure).
    """
    from stable_baselines3.common.logger import HumanOutputFormat, Logger

    return Logger(folder=None, output_formats=[HumanOutputFormat(sys.stdout)] if verbose else [])


def save_vecnormalize_atomic(vec_normalize, path: str | os.PathLike) -> Path:
    return atomic_write(path, lambda tmp: vec_normalize.save(tmp))


def _make_checkpoint_callback(save_freq: int, save_path, name_prefix: str, verbose: int = 0):
    from stable_baselines3.common.callbacks import BaseCallback

    class AtomicCheckpointCallback(BaseCallback):
        """Save the model (and its VecNormalize) every ``save_freq`` environment steps, atomically.

        Unlike SB3's CheckpointCallback, each file is written to a temporary name in the same
        folder and renamed into place, so a reader (or ``--resume``) never sees a partial zip.
        ``save_freq`` counts environment steps (summed over vehicles); a save happens at the first
        vector step at or past each multiple.
        """

        def __init__(self):
            super().__init__(verbose)
            self.save_freq = int(save_freq)
            self.save_path = Path(save_path)
            self.name_prefix = name_prefix
            self._next = None
            self.saved: list[Path] = []
            self.run_info: dict[str, Any] | None = None  # embedded in each zip (set by train)

        def _init_callback(self) -> None:
            self.save_path.mkdir(parents=True, exist_ok=True)
            self._next = (self.num_timesteps // self.save_freq + 1) * self.save_freq

        def save_now(self) -> Path:
            n = self.num_timesteps
            path = self.save_path / f"{self.name_prefix}_{n}_steps.zip"
            vn = self.model.get_vec_normalize_env()
            if vn is not None:  # statistics first: a visible zip always has its pkl beside it
                save_vecnormalize_atomic(vn, self.save_path / f"{self.name_prefix}_{n}_steps_vecnormalize.pkl")
            save_model_atomic(self.model, path, run_info=self.run_info)
            self.saved.append(path)
            if self.verbose:
                print(f"checkpoint: {path}")
            return path

        def _on_step(self) -> bool:
            if self.num_timesteps >= self._next:
                self.save_now()
                self._next = (self.num_timesteps // self.save_freq + 1) * self.save_freq
            return True

    return AtomicCheckpointCallback()


def make_checkpoint_callback(save_freq: int, save_path, name_prefix: str = "model", verbose: int = 0):
    """An SB3 callback that writes ``<prefix>_<steps>_steps.zip`` every ``save_freq`` steps, atomically."""
    if int(save_freq) < 1:
        raise ParameterError("checkpoint_freq", f"must be >= 1 step, got {save_freq!r}")
    return _make_checkpoint_callback(save_freq, save_path, name_prefix, verbose)


def make_training_env(n_envs: int, env_kwargs: dict[str, Any], *, seed: int | None,
                      normalize: bool, normalize_kwargs: dict[str, Any], gamma: float | None,
                      vecnormalize_path: str | os.PathLike | None = None, env_id: str = ENV_ID,
                      residual: dict[str, Any] | None = None):
    """SoftJetVecEnv(n_envs) (SoftJet3DVecEnv for SoftJet3D-v0) [-> ResidualVecEnv] -> VecMonitor ->
    VecNormalize (fresh, or loaded from a file).

    ``residual``: a spec of :func:`softjet_env.rl.residual.parse_residual`; the residual wrapper
    sits below VecMonitor and VecNormalize, so its base reads the raw observations."""
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from .sb3_vec_env import SoftJet3DVecEnv, SoftJetVecEnv  # (imports stable_baselines3 at its top)

    cls = SoftJet3DVecEnv if env_id == "SoftJet3D-v0" else SoftJetVecEnv
    venv = cls(n_envs, **env_kwargs)
    if seed is not None:
        venv.seed(seed)
    if residual is not None:
        venv = make_residual_vec_env(venv, residual)
    venv = VecMonitor(venv)
    if vecnormalize_path is not None:
        venv = VecNormalize.load(str(vecnormalize_path), venv)
        venv.training = True
    elif normalize:
        kw = dict(normalize_kwargs)
        if gamma is not None:
            kw.setdefault("gamma", gamma)
        venv = VecNormalize(venv, **kw)
    return venv


def _residual_spec(value, env_id: str, env_kwargs: dict[str, Any], resume_path: Path | None):
    """The run's residual spec: a resumed run keeps the one saved in its zip (the base file may
    have changed since); otherwise the config's ``residual`` entry, parsed (or None)."""
    if resume_path is not None:
        saved = spec_of_zip(resume_path)
        if saved is not None:
            return saved
    if value is None:
        return None
    return parse_residual(value, env_id=env_id, env_kwargs=env_kwargs)


def _fresh_schedules(algo_kwargs: dict[str, Any]) -> dict[str, Any]:
    """The config's schedules (SB3 classes) for a resumed model, in place of the pickled ones: a
    zip from before they were SB3's names a project class that has moved, and the resumed run must
    not save it again."""
    from stable_baselines3.common.utils import FloatSchedule

    out = {k: algo_kwargs[k] for k in ("learning_rate", "clip_range", "clip_range_vf") if k in algo_kwargs}
    if "learning_rate" in out:
        out["lr_schedule"] = FloatSchedule(out["learning_rate"])
    return out


def _read_info(run_dir: Path) -> dict[str, Any]:
    f = run_dir / RUN_INFO
    return json.loads(f.read_text()) if f.is_file() else {}


def _saved_num_timesteps(model_zip: Path) -> int:
    """num_timesteps stored in an SB3 model zip, without loading the model."""
    try:
        with zipfile.ZipFile(model_zip) as zf:
            return int(json.loads(zf.read("data")).get("num_timesteps", 0))
    except (OSError, KeyError, ValueError, zipfile.BadZipFile) as exc:
        raise ParameterError("resume", f"{model_zip} is not a stable-baselines3 model zip ({exc})") from None


def train(config: str | os.PathLike | None = None, *, algo: str | None = None, out: str | os.PathLike | None = None,
          resume: str | os.PathLike | None = None, seed: int | None = 0, n_timesteps: int | None = None,
          n_envs: int | None = None, checkpoint_freq: int = 100_000, progress_bar: bool = True,
          tensorboard: bool = True, env_kwargs: dict[str, Any] | None = None, device: str = "cpu",
          verbose: int = 0, torch_threads: int | None = 1, log=None, eval_freq: int | None = None,
          eval_episodes: int | None = None, env_id: str | None = None) -> dict[str, Any]:
    """Train (or resume) one run; returns the run summary also written to ``run_info.json``.

    ``env_id``: the environment to train on (default: the config's top-level key); the config's
    hyper-parameters then train on it (e.g. ``ppo_cruise`` on SoftJet3D-v0). A resumed run keeps
    its environment (another ``env_id`` is refused).

    ``resume``: a model zip (a checkpoint or a final model) of a run directory; the run continues
    with the same step count (``reset_num_timesteps=False``) and normalization statistics up to the
    configured ``n_timesteps``. The run directory is the zip's (or its ``checkpoints/`` parent's).
    ``torch_threads`` (default 1): torch's intra-op threads; more threads fight the MuJoCo batch
    thread pool for the cores and made small-network PPO 10x slower on a 2-core machine.
    ``config`` is a path or a shipped config's name (``ppo_cruise``).

    The run trains whole collections (:func:`rollout_unit`): ``n_timesteps`` is rounded up to the
    next one, ``log`` (if given) is told so, and the progress bar and ``run_info.json``
    (``n_timesteps``, beside ``n_timesteps_requested``) show the steps actually trained.

    ``eval_freq`` (environment steps; else the config's ``eval_freq``; default a twentieth of the
    run, at least one collection; 0: off) and ``eval_episodes`` (default 8): the training curve
    ``curve.json`` and ``best_model.zip`` of :mod:`softjet_env.rl.curves`.
    """
    if torch_threads:
        import torch

        torch.set_num_threads(int(torch_threads))
    resume_path = Path(resume) if resume is not None else None
    if resume_path is not None:
        if not resume_path.is_file():
            raise ParameterError("resume", f"no such model file: {resume_path}")
        run_dir = resume_path.parent.parent if resume_path.parent.name == "checkpoints" else resume_path.parent
        info = _read_info(run_dir)
        if out is not None:
            run_dir = Path(out)
        config = config or info.get("config")
        algo = algo or info.get("algo")
        if seed is None:
            seed = info.get("seed")
        if n_timesteps is None and info.get("n_timesteps_override"):
            n_timesteps = info["n_timesteps_override"]
        if env_kwargs is None and info.get("env_kwargs_override"):
            env_kwargs = info["env_kwargs_override"]
        if n_envs is None and info.get("n_envs_override"):
            n_envs = info["n_envs_override"]
        if eval_freq is None and info.get("eval_freq_override") is not None:
            eval_freq = info["eval_freq_override"]
        if eval_episodes is None and info.get("eval_episodes_override") is not None:
            eval_episodes = info["eval_episodes_override"]
        if env_id is not None and info.get("env_id") and env_id != info["env_id"]:
            raise ParameterError("env", f"{resume_path} is a run on {info['env_id']}; it cannot resume on {env_id}")
        env_id = env_id or info.get("env_id")
        prev_wall = float(info.get("wall_time_s", 0.0))
    else:
        info = {}
        prev_wall = 0.0
    if config is None:
        raise ParameterError("config", "a hyperparameter file is required (or --resume a run that has run_info.json)")
    config = resolve_config(config)
    algo = (algo or algo_from_config_path(config) or "").lower()
    if not algo:
        raise ParameterError("algo", f"cannot tell the algorithm from the config name {config.name!r}"
                             f" (expected it to start with {', '.join(ALGOS)}): give --algo")
    cls = algo_class(algo)
    config_env = config_env_id(config)
    env_id = check_env_id(env_id) if env_id is not None else config_env
    raw_config = load_config(config, config_env)
    hp = parse_hyperparams({k: v for k, v in raw_config.items() if k not in CURVE_KEYS})
    check_hyperparams(algo, {k: v for k, v in hp["algo_kwargs"].items()}, source=f"config {config}")
    requested = int(n_timesteps) if n_timesteps is not None else hp["n_timesteps"]
    if requested < 1:
        raise ParameterError("n_timesteps", f"must be >= 1 step, got {requested!r}")
    nenv = int(n_envs) if n_envs is not None else hp["n_envs"]
    if nenv < 1:
        raise ParameterError("n_envs", f"must be >= 1 vehicle, got {nenv!r}")
    ekw = {**hp["env_kwargs"], **(env_kwargs or {})}
    check_env_kwargs(ekw, env_id)  # before anything is written: run_info.json records only applied keywords
    residual = _residual_spec(hp["residual"], env_id, ekw, resume_path)
    start_saved = _saved_num_timesteps(resume_path) if resume_path is not None else 0
    if resume_path is not None and requested <= start_saved:
        raise ParameterError("n_timesteps", f"{resume_path} has already trained {start_saved} steps;"
                             f" -n {requested} leaves nothing to do: give a total above {start_saved}")
    unit = rollout_unit(algo, hp["algo_kwargs"], nenv)
    total = steps_trained(requested, start_saved, unit)
    curve_freq, curve_episodes = resolve_eval_settings(eval_freq, eval_episodes, raw_config, total, unit)
    if total != requested and log is not None:
        log(f"training {total - start_saved} steps to reach {total} (asked for {requested}):"
            f" {algo.upper()} collects whole batches of {unit} steps"
            + (f" (n_steps {hp['algo_kwargs'].get('n_steps', 2048)} x n_envs {nenv})" if algo == "ppo"
               else f" (train_freq x n_envs {nenv})"))
    if resume_path is None:
        run_dir = Path(out) if out is not None else Path("runs") / f"{algo}_{config.stem}_s{seed}"
    check_output_dir(run_dir, key="out")  # before the environments are built and anything trained
    gamma = hp["algo_kwargs"].get("gamma", 0.99)

    vn_path = vecnormalize_path_for(resume_path) if resume_path is not None else None
    if resume_path is not None and hp["normalize"] and vn_path is None:
        raise ParameterError("resume", f"{resume_path} uses VecNormalize but no *vecnormalize*.pkl was found beside it")
    # One builder for the training vehicles and the validation ones (rl/curves.py), so both get
    # the same wrapper stack.
    build_env = functools.partial(make_training_env, env_kwargs=ekw, normalize=hp["normalize"],
                                  normalize_kwargs=hp["normalize_kwargs"], gamma=gamma, env_id=env_id,
                                  residual=residual)
    venv = build_env(nenv, seed=seed, vecnormalize_path=vn_path)
    run_dir.mkdir(parents=True, exist_ok=True)
    tb_dir = str(run_dir / "tb") if tensorboard else None
    if resume_path is not None:
        model = cls.load(str(resume_path), env=venv, device=device, tensorboard_log=tb_dir,
                         custom_objects=_fresh_schedules(hp["algo_kwargs"]))
        if seed is not None:
            model.set_random_seed(seed + model.num_timesteps)
        # The zip holds the last observation of the interrupted episodes, but not their physics
        # state: start fresh episodes (SB3 resets the env when _last_obs is None).
        model._last_obs = None
        model._last_original_obs = None
    else:
        model = make_model(algo, hp, venv, seed=seed, device=device, verbose=verbose, tensorboard_log=tb_dir)
        if residual is not None:
            prepare_model(model, residual)
    if tb_dir is None:
        model.set_logger(logger_without_folder(verbose))
    start_steps = int(model.num_timesteps)
    remaining = total - start_steps
    ckpt = make_checkpoint_callback(checkpoint_freq, run_dir / "checkpoints", name_prefix=algo)

    summary = {
        "algo": algo, "config": str(config), "env_id": env_id, "seed": seed, "n_envs": nenv,
        "n_timesteps": total, "n_timesteps_requested": requested, "rollout_steps": unit,
        "env_kwargs": ekw, "hyperparams": raw_config, "residual": residual,
        "n_timesteps_override": n_timesteps, "env_kwargs_override": env_kwargs, "n_envs_override": n_envs,
        "resumed_from": str(resume_path) if resume_path is not None else info.get("resumed_from"),
        "status": "running", "start_num_timesteps": start_steps,
        "eval_freq": curve_freq, "eval_episodes": curve_episodes if curve_freq else None,
        "eval_freq_override": eval_freq, "eval_episodes_override": eval_episodes,
    }
    ckpt.run_info = summary
    t0 = time.perf_counter()

    def write_info(status: str, steps: int) -> None:
        summary.update(status=status, num_timesteps=steps,
                       wall_time_s=prev_wall + time.perf_counter() - t0)
        atomic_write_json(run_dir / "run_info.json", summary)

    write_info("running", start_steps)
    callbacks = [ckpt]
    eval_env = None
    if curve_freq > 0:
        eval_env = build_env(curve_episodes, seed=None)
        callbacks.append(make_curve_callback(
            eval_env, venv, eval_freq=curve_freq, run_dir=run_dir, t0=t0, prev_wall_s=prev_wall,
            resume=resume_path is not None, verbose=verbose,
            run_info={k: summary[k] for k in ("algo", "config", "env_id", "env_kwargs", "seed", "n_envs",
                                                "residual", "hyperparams")}))
        summary["curve"] = str(run_dir / "curve.json")
    try:
        if remaining > 0:
            model.learn(total_timesteps=remaining, callback=callbacks, progress_bar=progress_bar,
                        reset_num_timesteps=resume_path is None, tb_log_name=algo)
    except KeyboardInterrupt:
        ckpt.save_now()
        write_info("interrupted", int(model.num_timesteps))
        raise
    vn = model.get_vec_normalize_env()
    if vn is not None:
        save_vecnormalize_atomic(vn, run_dir / "model_vecnormalize.pkl")
    save_model_atomic(model, run_dir / "model.zip", run_info=summary)
    write_info("done", int(model.num_timesteps))
    summary["model"] = str(run_dir / "model.zip")
    summary["steps_per_second"] = (summary["num_timesteps"] - start_steps) / max(
        1e-9, summary["wall_time_s"] - prev_wall)
    if not math.isfinite(summary["steps_per_second"]):  # pragma: no cover
        summary["steps_per_second"] = 0.0
    venv.close()
    if eval_env is not None:
        eval_env.close()
    return summary
