"""Loading trained SoftJet-v0 policies (stable-baselines3 zips), with their VecNormalize statistics.

``load_policy(path)`` returns the SB3 model itself, or, when the zip carries VecNormalize
statistics (:data:`VECNORMALIZE_MEMBER`, plain JSON written by ``softjet train``) or a sibling
``*vecnormalize*.pkl`` exists (:func:`vecnormalize_path_for`), a :class:`NormalizedPolicy` whose
``predict`` normalizes the raw SoftJet-v0 observation first. A zip whose run information says it
was trained with VecNormalize but that has neither is refused (never run unnormalized). An exported numpy policy (``.npz``,
:mod:`softjet_env.rl.numpy_policy`) and an optimized law (``.json`` of ``softjet optimize``,
:mod:`softjet_env.rl.optimize`) load too; when torch is not importable, a zip with its exported
``<stem>.npz`` beside it loads as that numpy policy. All take one observation ``(n_obs,)`` or a batch
``(n, n_obs)`` and return ``(action, state)`` like SB3's ``predict``. A residual run's zip (its
spec saved in the zip, or in its run information) loads as a
:class:`~softjet_env.rl.residual.ResidualPolicy`: the network normalizes the raw observation, the
base controller reads it raw, and ``predict`` returns clip(base + scale * residual, -1, 1).

:func:`policy_env_kwargs` reads the environment options a policy was trained with from its run
information: ``run_info.json`` of its run folder (written by ``softjet train``), or a
``<stem>_run_info.json`` beside the zip (the shipped policies carry one), else the copy inside the
zip (:data:`RUN_INFO_MEMBER`, written by ``softjet train``) or, for a numpy export, inside its
metadata (``softjet export`` copies it there). Nothing here imports the training code.
"""

from __future__ import annotations

import importlib.util
import json
import os
import pickle
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic_files import atomic_write
from ..errors import ParameterError
from ..resources import available, resolve, resource_dir
from .numpy_policy import NumpyPolicy
from .optimize import is_law_file, law_env_id, law_env_kwargs, load_law
from .residual import MODEL_ATTRIBUTE, ResidualPolicy, check_spec, spec_of_run_info, spec_of_zip
from .zoo import normalize_setting

ENV_ID = "SoftJet-v0"
#: The run-information file ``softjet train`` writes into a run folder.
RUN_INFO = "run_info.json"


def vecnormalize_path_for(model_path: str | os.PathLike) -> Path | None:
    """The normalization statistics that belong to a model zip, or None.

    Looked for, in order: ``<stem>_vecnormalize.pkl`` beside it; for a checkpoint
    ``<algo>_<n>_steps.zip`` also ``<algo>_vecnormalize_<n>_steps.pkl`` (SB3's naming);
    rl-zoo3's ``<dir>/<env_id>/vecnormalize.pkl``; and the only ``*vecnormalize*.pkl`` of the folder.
    """
    p = Path(model_path)
    stem = p.name[:-4] if p.name.endswith(".zip") else p.name
    folder = p.parent
    candidates = [folder / f"{stem}_vecnormalize.pkl", folder / f"{stem}.vecnormalize.pkl"]
    parts = stem.rsplit("_", 2)
    if len(parts) == 3 and parts[2] == "steps":
        candidates.append(folder / f"{parts[0]}_vecnormalize_{parts[1]}_steps.pkl")
    candidates += [folder / ENV_ID / "vecnormalize.pkl", folder / stem / "vecnormalize.pkl",
                   folder / "vecnormalize.pkl"]
    for c in candidates:
        if c.is_file():
            return c
    found = sorted(folder.glob("*vecnormalize*.pkl"))
    return found[0] if len(found) == 1 else None


def run_info_path_for(model_path: str | os.PathLike) -> Path | None:
    """The run information of a model zip, or None: ``<stem>_run_info.json`` beside it, else
    ``run_info.json`` of its run folder (the zip's folder, or the parent of ``checkpoints/``)."""
    p = Path(model_path)
    stem = _stem(p)
    run_dir = p.parent.parent if p.parent.name == "checkpoints" else p.parent
    for c in (p.parent / f"{stem}_run_info.json", run_dir / RUN_INFO):
        if c.is_file():
            return c
    return None


def _stem(p: Path) -> str:
    for suffix in (".zip", ".npz"):
        if p.name.endswith(suffix):
            return p.name[: -len(suffix)]
    return p.name


def numpy_export_for(model_path: str | os.PathLike) -> Path | None:
    """The exported numpy policy ``<stem>.npz`` beside a model zip (``softjet export``), or None."""
    p = Path(model_path)
    c = p.parent / f"{_stem(p)}.npz"
    return c if c.is_file() else None


def _torch_available() -> bool:
    try:
        return importlib.util.find_spec("torch") is not None and importlib.util.find_spec("stable_baselines3") is not None
    except (ImportError, ValueError):  # a None entry in sys.modules (torch made unimportable)
        return False


def shipped_laws() -> list[str]:
    """Names of the shipped optimized laws (``softjet optimize`` results beside the policies)."""
    d = resource_dir("law")
    return sorted(p.stem for p in d.glob("*.json") if is_law_file(p)) if d is not None else []


def resolve_policy(name_or_path, *, key: str = "policy") -> Path:
    """A shipped policy (zip) or optimized law (JSON) by name, or a user's policy file by path."""
    try:
        return resolve("policy", name_or_path, key=key)
    except ParameterError as exc:
        text = str(name_or_path)
        if text in shipped_laws():
            return resolve("law", text, key=key)
        if "no policy file" in str(exc):
            raise
        known = ", ".join(available("policy") + shipped_laws()) or "(none shipped with this installation)"
        raise ParameterError(key, f"unknown policy {text!r}; shipped: {known}; or give the path of a file") from None


def needs_torch(policy) -> bool:
    """Whether loading ``policy`` (a path or shipped name) needs torch and stable-baselines3: a zip
    with no exported ``.npz`` beside it. Unknown names and paths are left to the loader's errors."""
    try:
        p = resolve_policy(policy)
    except ParameterError:
        return False
    return p.suffix not in (".npz", ".json") and numpy_export_for(p) is None


def policy_env_kwargs(model_path: str | os.PathLike) -> dict[str, Any] | None:
    """The environment options the policy was trained with (from its run information), or None.

    For an optimized law (``softjet optimize`` JSON) the options it was optimized under."""
    if is_law_file(model_path):
        return law_env_kwargs(model_path)
    info, f = _run_info(model_path)
    if info is None:
        return None
    kwargs = info.get("env_kwargs")
    if not isinstance(kwargs, dict):
        raise ParameterError("policy", f"{f} has no env_kwargs table")
    return dict(kwargs)


def policy_env_id(model_path: str | os.PathLike) -> str:
    """The environment id a policy was trained on (its run information's ``env_id``, an optimized
    law's ``env_id``; SoftJet-v0 when it has none, as runs and laws from before SoftJet3D-v0)."""
    if is_law_file(model_path):
        return law_env_id(model_path)
    return str((_run_info(model_path)[0] or {}).get("env_id") or ENV_ID)


def run_info(model_path: str | os.PathLike) -> dict[str, Any] | None:
    """A policy file's run information (:func:`policy_env_kwargs` says where it is looked for), or None."""
    return _run_info(model_path)[0]


def _run_info(model_path) -> tuple[dict[str, Any] | None, Path | None]:
    """(run information, its file): the file beside the zip or of its run folder, else the copy
    inside the zip (:data:`RUN_INFO_MEMBER`) or inside a numpy export's metadata (``run_info``,
    written by ``softjet export``); the file is then the zip or the ``.npz``."""
    f = run_info_path_for(model_path)
    if f is None:
        embedded = (NumpyPolicy.load(model_path).metadata.get("run_info") if Path(model_path).suffix == ".npz"
                    else _member_json(model_path, RUN_INFO_MEMBER))
        if not isinstance(embedded, dict):
            return None, None
        return embedded, Path(model_path)
    try:
        return json.loads(f.read_text(encoding="utf-8")), f
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ParameterError("policy", f"cannot read the run information {f}: {exc}") from None


def _member_json(zip_path, member: str) -> Any:
    """The JSON of one member of a model zip; None when the file is no zip or has no such member."""
    try:
        with zipfile.ZipFile(zip_path) as zf:
            if member not in zf.namelist():
                return None
            raw = zf.read(member)
    except (OSError, zipfile.BadZipFile):
        return None
    try:
        return json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise ParameterError("policy", f"{zip_path}: its {member} is not JSON") from None




def detect_algo(path: str | os.PathLike) -> str:
    """"ppo", "sac" or "td3" from the saved attributes in an SB3 zip."""
    try:
        with zipfile.ZipFile(path) as zf:
            data = json.loads(zf.read("data"))
    except (OSError, KeyError, zipfile.BadZipFile, json.JSONDecodeError) as exc:
        raise ParameterError("policy", f"{path} is not a stable-baselines3 model zip ({exc})") from None
    if "gae_lambda" in data or "n_epochs" in data:
        return "ppo"
    if "policy_delay" in data or "target_policy_noise" in data:
        return "td3"
    if "target_entropy" in data or "ent_coef" in data:
        return "sac"
    raise ParameterError("policy", f"cannot tell the algorithm of {path}")


class NormalizedPolicy:
    """An SB3 model plus frozen observation-normalization statistics (from VecNormalize).

    ``source`` (also ``vecnormalize_path``) is the file the statistics came from: the model zip
    itself when they travel inside it (:data:`VECNORMALIZE_MEMBER`), else the sibling pickle.
    """

    def __init__(self, model, mean, var, clip_obs: float, epsilon: float, source: Path | None = None,
                 count: float | None = None):
        self.model = model
        self.mean = np.asarray(mean, dtype=np.float64)
        self.var = np.asarray(var, dtype=np.float64)
        self.clip_obs = float(clip_obs)
        self.epsilon = float(epsilon)
        self.count = None if count is None else float(count)
        self.vecnormalize_path = source
        self.observation_space = model.observation_space
        self.action_space = model.action_space

    def normalize(self, obs) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64)
        out = np.clip((obs - self.mean) / np.sqrt(self.var + self.epsilon), -self.clip_obs, self.clip_obs)
        return out.astype(np.float32)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = False):
        return self.model.predict(self.normalize(observation), state=state, episode_start=episode_start,
                                  deterministic=deterministic)

    def __getattr__(self, name: str) -> Any:  # num_timesteps, policy, ... of the model
        if name == "model":
            raise AttributeError(name)
        return getattr(self.model, name)


def _load_vecnormalize_stats(path: Path):
    """(obs_rms, clip_obs, epsilon, norm_obs) from a VecNormalize pickle, without an environment."""
    with open(path, "rb") as f:
        vn = pickle.load(f)
    return vn.obs_rms, float(vn.clip_obs), float(vn.epsilon), bool(getattr(vn, "norm_obs", True))


# -- normalization statistics inside the model zip (plain JSON, no pickle) ---------------------------

#: The zip member that carries a policy's VecNormalize observation statistics as plain JSON. SB3's
#: loader reads only ``data``, the ``*.pth`` files and its version and system files, so plain
#: ``<Algo>.load`` ignores it; :func:`load_policy` and ``softjet export`` use it.
VECNORMALIZE_MEMBER = "softjet_vecnormalize.json"
VECNORMALIZE_FORMAT = "softjet-vecnormalize-1"
#: The zip member with the run information a policy needs to be used (:data:`RUN_INFO_KEYS`),
#: so that a zip copied alone knows its environment, task and normalization.
RUN_INFO_MEMBER = "softjet_run_info.json"
RUN_INFO_KEYS = ("algo", "env_id", "env_kwargs", "hyperparams", "residual", "seed", "config")


def vecnormalize_stats(vec_normalize) -> dict[str, Any] | None:
    """The plain-data statistics of a VecNormalize (or its unpickled object); None for a Dict
    observation space (not used by these environments, so not embedded)."""
    rms = vec_normalize.obs_rms
    if not hasattr(rms, "mean"):
        return None
    return {"format": VECNORMALIZE_FORMAT, "norm_obs": bool(getattr(vec_normalize, "norm_obs", True)),
            "obs_mean": np.asarray(rms.mean, dtype=np.float64).tolist(),
            "obs_var": np.asarray(rms.var, dtype=np.float64).tolist(), "obs_count": float(rms.count),
            "clip_obs": float(vec_normalize.clip_obs), "epsilon": float(vec_normalize.epsilon)}


def embed_member(zip_path: str | os.PathLike, member: str, data: Any) -> None:
    """Add (or replace) a plain-JSON member of a model zip, in place (call it on the temporary file
    of an atomic write)."""
    zip_path = Path(zip_path)
    text = json.dumps(data, allow_nan=False)
    with zipfile.ZipFile(zip_path) as zf:
        present = member in zf.namelist()
    if not present:
        with zipfile.ZipFile(zip_path, "a", compression=zipfile.ZIP_DEFLATED) as zf:
            zf.writestr(member, text)
        return
    members = {}
    with zipfile.ZipFile(zip_path) as zf:
        for info in zf.infolist():
            members[info.filename] = (info, zf.read(info.filename))
    with zipfile.ZipFile(zip_path, "w") as zf:
        for name, (info, body) in members.items():
            zf.writestr(info, text if name == member else body)


def run_info_to_embed(info: dict[str, Any]) -> dict[str, Any]:
    """The part of a run's information that travels inside its zips (:data:`RUN_INFO_KEYS`)."""
    return {k: info[k] for k in RUN_INFO_KEYS if k in info}


def embedded_vecnormalize(zip_path: str | os.PathLike) -> dict[str, Any] | None:
    """The statistics inside a model zip (:data:`VECNORMALIZE_MEMBER`), checked, or None."""
    stats = _member_json(zip_path, VECNORMALIZE_MEMBER)
    if stats is None:
        return None
    try:
        mean = np.asarray(stats["obs_mean"], dtype=np.float64)
        var = np.asarray(stats["obs_var"], dtype=np.float64)
        ok = (stats.get("format") == VECNORMALIZE_FORMAT and mean.ndim == 1 and mean.shape == var.shape
              and np.all(np.isfinite(mean)) and np.all(np.isfinite(var)) and np.all(var >= 0)
              and float(stats["clip_obs"]) > 0 and float(stats["epsilon"]) >= 0)
    except (AttributeError, ValueError, KeyError, TypeError):
        ok = False
    if not ok:
        raise ParameterError("policy", f"{zip_path}: its {VECNORMALIZE_MEMBER} is not valid normalization"
                             f" statistics ({VECNORMALIZE_FORMAT}: finite obs_mean, obs_var >= 0, clip_obs > 0)")
    return stats


def save_model_atomic(model, path: str | os.PathLike, run_info: dict[str, Any] | None = None) -> Path:
    """``model.save`` to a temporary zip in the same folder, with its VecNormalize statistics
    (:data:`VECNORMALIZE_MEMBER`) and ``run_info`` (:func:`run_info_to_embed`,
    :data:`RUN_INFO_MEMBER`) embedded, then ``os.replace`` onto ``path``."""
    vn = model.get_vec_normalize_env()
    stats = vecnormalize_stats(vn) if vn is not None else None

    def write(tmp: Path) -> None:
        model.save(tmp)
        if stats is not None:
            embed_member(tmp, VECNORMALIZE_MEMBER, stats)
        if run_info is not None:
            embed_member(tmp, RUN_INFO_MEMBER, run_info_to_embed(run_info))

    return atomic_write(path, write)


def _was_normalized(info: dict[str, Any] | None) -> bool:
    """Whether a run's information says it trained with VecNormalize on observations."""
    normalized, kwargs = normalize_setting(((info or {}).get("hyperparams") or {}).get("normalize", False))
    return normalized and bool(kwargs.get("norm_obs", True))


def _normalization(path: Path) -> tuple[dict[str, Any] | None, Path | None]:
    """(statistics, their file) of a model zip: embedded, else the sibling pickle's; (None, None)
    for a zip trained without normalization. A zip whose run information says it was normalized
    but that has neither is refused, naming the missing file."""
    stats = embedded_vecnormalize(path)
    if stats is not None:
        return stats, path
    vn_path = vecnormalize_path_for(path)
    if vn_path is not None:
        rms, clip_obs, epsilon, norm_obs = _load_vecnormalize_stats(vn_path)
        return {"norm_obs": norm_obs, "obs_mean": rms.mean, "obs_var": rms.var, "obs_count": float(rms.count),
                "clip_obs": clip_obs, "epsilon": epsilon}, vn_path
    info, info_file = _run_info(path)
    if _was_normalized(info):
        missing = path.parent / f"{_stem(path)}_vecnormalize.pkl"
        raise ParameterError("policy", f"{path} was trained with VecNormalize ({info_file} says so) but carries no"
                             f" normalization statistics and {missing} is missing: copy that file beside the"
                             " zip, or re-save the zip with softjet train (it embeds them)")
    return None, None


def load_policy(path: str | os.PathLike, algo: str | None = None, device: str = "cpu"):
    """Load an SB3 model zip; wrap it in :class:`NormalizedPolicy` if it has VecNormalize statistics
    (inside it, else beside it); refused if its run information says it has some but none is found.

    A ``.npz`` loads as a :class:`~softjet_env.rl.numpy_policy.NumpyPolicy`, an optimized-law
    ``.json`` as its law; a zip loads as its exported ``<stem>.npz`` when torch or
    stable-baselines3 is not importable.
    """
    path = Path(path)
    if not path.is_file():
        raise ParameterError("policy", f"no such file: {path}")
    if path.suffix == ".npz":
        return NumpyPolicy.load(path)
    if path.suffix == ".json":
        return load_law(path)
    if not _torch_available() and numpy_export_for(path) is not None:
        return NumpyPolicy.load(numpy_export_for(path))
    import stable_baselines3 as sb3

    algo = (algo or detect_algo(path)).lower()
    classes = {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}
    if algo not in classes:
        raise ParameterError("algo", f"unknown algorithm {algo!r}")
    # Inference only: the schedules are training state. Shipped and new zips hold SB3's own
    # schedule classes, but older zips pickled a project class under a module path that has
    # moved; replacing them on load is SB3's documented way round (with SB3's classes, so that a
    # re-saved model names no project module).
    from stable_baselines3.common.utils import ConstantSchedule, FloatSchedule

    inference_only = {"learning_rate": 0.0, "lr_schedule": FloatSchedule(ConstantSchedule(0.0)),
                      "clip_range": FloatSchedule(ConstantSchedule(0.0)), "clip_range_vf": None}
    stats, source = _normalization(path)
    model = classes[algo].load(str(path), device=device, custom_objects=inference_only)
    policy = model
    if stats is not None and np.shape(stats["obs_mean"]) != model.observation_space.shape:
        raise ParameterError("policy", f"{source} holds statistics of {np.shape(stats['obs_mean'])[0]} observation"
                             f" entries; the model {path} takes {model.observation_space.shape}")
    if stats is not None and stats["norm_obs"]:
        policy = NormalizedPolicy(model, stats["obs_mean"], stats["obs_var"], stats["clip_obs"], stats["epsilon"],
                                  source=source, count=stats.get("obs_count"))
    spec = residual_spec_for(path, model)
    if spec is not None:
        return ResidualPolicy(policy, spec)
    return policy


def residual_spec_for(path: str | os.PathLike, model=None) -> dict[str, Any] | None:
    """The residual spec of a model zip (:mod:`softjet_env.rl.residual`), or None for a plain policy:
    the one saved in the zip (the loaded ``model``'s attribute), else its run information's."""

    saved = getattr(model, MODEL_ATTRIBUTE, None) if model is not None else spec_of_zip(path)
    if saved is not None:
        return check_spec(saved)
    return spec_of_run_info(run_info_path_for(path))
