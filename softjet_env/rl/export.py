"""Deployment: a trained stable-baselines3 policy as a numpy-only file (``.npz``) and as ONNX.

Both carry the whole deterministic inference path of ``NormalizedPolicy.predict(obs,
deterministic=True)`` (:mod:`softjet_env.rl.policies`): the frozen VecNormalize observation
normalization, the actor's MLP and the action mapping (PPO: clip to the action bounds; SAC: tanh
then [-1, 1] -> bounds; TD3: its final tanh, then the same map). The numpy file is read by
:class:`softjet_env.rl.numpy_policy.NumpyPolicy` (no torch); the ONNX graph takes raw
observations ``obs`` (n, n_obs) float32 and returns ``action`` (n, n_actions) float32 (run it with
onnxruntime, the ``export`` extra). :func:`export_policy` checks both against SB3's ``predict``
on random observations before it reports success (docs/TRAINING.md, "Deployment").

A residual policy (:class:`~softjet_env.rl.residual.ResidualPolicy`) exports to ``.npz`` only:
the file carries the base controller's spec (entry ``residual``, a JSON string) and
:class:`NumpyPolicy` applies base + residual. ONNX is refused for it (a clear error, before
anything is written): the base is numpy code, not a graph, and an ONNX file of the network alone
would silently act as a different controller (docs/TRAINING.md, "Residual policies").
"""

from __future__ import annotations

import io
import os
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic_files import atomic_write, check_output_dir, check_output_file
from ..errors import ParameterError
from .numpy_policy import NumpyPolicy
from .optimize import is_law_file
from .policies import NormalizedPolicy, load_policy, resolve_policy, run_info, run_info_to_embed
from .residual import ResidualPolicy

_ACTIVATION_NAMES = {"Tanh": "tanh", "ReLU": "relu", "ELU": "elu", "LeakyReLU": "leaky_relu"}
#: Largest |difference| allowed between an export and SB3's predict in the check.
CHECK_ATOL = 1e-5


def _residual_of(policy):
    """(the network policy, the residual spec or None)."""
    if isinstance(policy, ResidualPolicy):
        return policy.residual, policy.spec
    return policy, None


def _unwrap(policy):
    """(SB3 model, normalization (mean, var, clip, epsilon) or None); a residual policy's network."""
    policy = _residual_of(policy)[0]
    if isinstance(policy, NormalizedPolicy):
        return policy.model, (policy.mean, policy.var, policy.clip_obs, policy.epsilon)
    return policy, None


def _layers(model) -> tuple[list, str, str, Any]:
    """(torch Linear layers in order, hidden activation, output mapping, [torch modules]) of the actor."""
    import torch.nn as nn

    name = type(model).__name__.lower()
    pol = model.policy
    if getattr(pol, "use_sde", False):
        raise ParameterError("policy", "policies with state-dependent exploration (use_sde) are not exportable")
    if name == "ppo":
        if getattr(pol, "squash_output", False):
            raise ParameterError("policy", "PPO with squash_output is not exportable")
        mods = list(pol.mlp_extractor.policy_net) + [pol.action_net]
        output = "clip"
        extractor = pol.pi_features_extractor if hasattr(pol, "pi_features_extractor") else pol.features_extractor
    elif name == "sac":
        mods = list(pol.actor.latent_pi) + [pol.actor.mu]
        output = "squash"
        extractor = pol.actor.features_extractor
    elif name == "td3":
        mods = list(pol.actor.mu)
        if not mods or type(mods[-1]).__name__ != "Tanh":
            raise ParameterError("policy", "a TD3 actor is expected to end in tanh")
        mods = mods[:-1]
        output = "squash"
        extractor = pol.actor.features_extractor
    else:
        raise ParameterError("policy", f"exporting {type(model).__name__} is not supported (PPO, SAC, TD3)")
    if type(extractor).__name__ != "FlattenExtractor":
        raise ParameterError("policy", f"only MLP policies on flat observations are exportable, not "
                             f"{type(extractor).__name__}")
    linears = [m for m in mods if isinstance(m, nn.Linear)]
    acts = {type(m).__name__ for m in mods if not isinstance(m, nn.Linear)}
    if len(acts) > 1 or not acts <= set(_ACTIVATION_NAMES):
        raise ParameterError("policy", f"unsupported actor layers {sorted(acts)}; supported activations: "
                             f"{', '.join(_ACTIVATION_NAMES)}")
    activation = _ACTIVATION_NAMES[acts.pop()] if acts else "identity"
    return linears, activation, output, mods


def to_numpy_policy(policy, metadata: dict[str, Any] | None = None) -> NumpyPolicy:
    """The :class:`NumpyPolicy` of a loaded SB3 model or ``NormalizedPolicy``."""
    spec = _residual_of(policy)[1]
    model, norm = _unwrap(policy)
    linears, activation, output, _ = _layers(model)
    space = model.action_space
    w = [lin.weight.detach().cpu().numpy().astype(np.float64) for lin in linears]
    b = [lin.bias.detach().cpu().numpy().astype(np.float64) for lin in linears]
    kw: dict[str, Any] = {}
    if norm is not None:
        kw = {"obs_mean": norm[0], "obs_var": norm[1], "clip_obs": norm[2], "epsilon": norm[3]}
    meta = {"algo": type(model).__name__.lower(), **(metadata or {})}
    return NumpyPolicy(w, b, activation, action_low=space.low, action_high=space.high, output=output,
                       metadata=meta, residual=spec, **kw)


def _refuse_onnx_residual(policy) -> None:
    if _residual_of(policy)[1] is not None:
        raise ParameterError("onnx", "a residual policy's base controller is numpy code, not an ONNX graph: export"
                             " it to .npz only (--no-onnx; the .npz carries the base and NumpyPolicy applies it)")


def _torch_module(policy):
    """A torch module: raw observation -> deterministic action (SB3's layers, normalization folded in)."""
    import torch
    import torch.nn as nn

    model, norm = _unwrap(policy)
    _, _, output, mods = _layers(model)
    space = model.action_space

    class Deployed(nn.Module):
        def __init__(self):
            super().__init__()
            self.net = nn.Sequential(*mods)
            n = model.observation_space.shape[0]
            mean, var, clip, eps = norm if norm is not None else (np.zeros(n), np.ones(n), np.inf, 0.0)
            self.register_buffer("mean", torch.tensor(np.asarray(mean), dtype=torch.float32))
            self.register_buffer("scale", torch.tensor(1.0 / np.sqrt(np.asarray(var) + eps), dtype=torch.float32))
            self.clip = float(clip)
            self.normalize = norm is not None
            self.register_buffer("low", torch.tensor(space.low, dtype=torch.float32))
            self.register_buffer("high", torch.tensor(space.high, dtype=torch.float32))

        def forward(self, obs):
            x = obs
            if self.normalize:
                x = torch.clamp((x - self.mean) * self.scale, -self.clip, self.clip)
            a = self.net(x)
            if output == "clip":
                return torch.minimum(torch.maximum(a, self.low), self.high)
            return self.low + 0.5 * (torch.tanh(a) + 1.0) * (self.high - self.low)

    return Deployed().eval()


def export_onnx(policy, path: str | os.PathLike) -> Path:
    """Write the policy's deterministic inference (normalization included) as ONNX, atomically
    (refused for a residual policy)."""
    import torch

    _refuse_onnx_residual(policy)
    module = _torch_module(policy)
    n_obs = _unwrap(policy)[0].observation_space.shape[0]
    buf = io.BytesIO()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the TorchScript exporter's deprecation notice
        # dynamo=False: the TorchScript exporter needs no onnxscript; the graph is a small MLP.
        torch.onnx.export(module, (torch.zeros(1, n_obs),), buf, input_names=["obs"], output_names=["action"],
                          dynamic_axes={"obs": {0: "batch"}, "action": {0: "batch"}}, dynamo=False,
                          opset_version=17)
    data = buf.getvalue()
    return atomic_write(path, lambda p: p.write_bytes(data))


def onnx_predict(path: str | os.PathLike, obs) -> np.ndarray:
    """Run an exported ONNX policy on raw observations (n, n_obs) with onnxruntime."""
    import onnxruntime as ort

    sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    return sess.run(["action"], {"obs": np.atleast_2d(np.asarray(obs, dtype=np.float32))})[0]


def save_numpy_policy(npol: NumpyPolicy, path: str | os.PathLike) -> Path:
    arrays = npol.arrays()

    def write(p: Path) -> None:
        with open(p, "wb") as f:
            np.savez(f, **arrays)

    return atomic_write(path, write)


def check_observations(policy, n: int, seed: int = 0) -> np.ndarray:
    """``n`` raw observations spread over the policy's normalization statistics: normalized values
    uniform in +-1.2 clip_obs (so about a sixth of the entries are clipped), or uniform in +-4
    without statistics."""
    model, norm = _unwrap(policy)
    rng = np.random.default_rng(seed)
    k = model.observation_space.shape[0]
    half = 1.2 * min(norm[2], 100.0) if norm is not None else 4.0
    z = rng.uniform(-half, half, size=(n, k))
    if norm is None:
        return z.astype(np.float32)
    return (norm[0] + z * np.sqrt(norm[1] + norm[3])).astype(np.float32)


def sb3_predict(policy, obs) -> np.ndarray:
    a, _ = policy.predict(obs, deterministic=True)
    return np.asarray(a, dtype=np.float64).reshape(len(obs), -1)


def export_targets(out: str | os.PathLike, source: str | os.PathLike | None = None, *,
                   onnx: bool = True) -> dict[str, Path]:
    """The files :func:`export_policy` writes for ``out``, checked before any work.

    ``out`` is a path stem (a ``.npz`` or ``.onnx`` suffix is dropped), or a folder (an existing
    one, or a path ending in ``/``), into which ``<source stem>.npz`` (+ ``.onnx``) go. Refused,
    naming ``--out``: a folder without a source to name the files after, a path under a file, an
    unwritable folder.
    """
    text = str(out)
    if text.endswith(("/", os.sep)) or Path(out).is_dir():
        if source is None:
            raise ParameterError("--out", f"{text!r} is a folder; give the output stem (PATH writes PATH.npz)")
        folder = check_output_dir(out, key="--out")
        stem = folder / Path(source).stem
    else:
        stem = Path(out)
        if stem.suffix in (".npz", ".onnx"):
            stem = stem.with_suffix("")
    kinds = ("npz", "onnx") if onnx else ("npz",)
    return {k: check_output_file(stem.with_name(f"{stem.name}.{k}"), key="--out") for k in kinds}


def _check_exportable(path: Path) -> None:
    """Export takes an SB3 model zip; a numpy export or an optimized law is refused by name."""
    if path.suffix == ".npz":
        raise ParameterError("policy", f"{path} is already a numpy export; export takes a stable-baselines3 model"
                             " zip (or a shipped policy's name)")
    if path.suffix == ".json":
        what = "an optimized law (softjet optimize), not a network" if is_law_file(path) else "not a model zip"
        raise ParameterError("policy", f"{path} is {what}; export takes a stable-baselines3 model zip (or a shipped"
                             " policy's name)")


def export_policy(policy, out: str | os.PathLike, *, onnx: bool = True, n_check: int = 1000,
                  seed: int = 0) -> dict[str, Path]:
    """Export a policy (a loaded one, or a zip path / shipped name) to ``<out>.npz`` (+ ``.onnx``).

    ``out`` is a path stem or a folder (:func:`export_targets`; checked before the policy is
    loaded). With ``n_check`` > 0 both exports are compared with SB3's
    ``predict(deterministic=True)`` on that many observations and a difference above
    :data:`CHECK_ATOL` is an error (the files are then removed).
    """
    meta: dict[str, Any] = {}
    if isinstance(n_check, bool) or not isinstance(n_check, (int, np.integer)) or n_check < 0:
        raise ParameterError("check", f"must be an integer >= 0 (observations), got {n_check!r}")
    path = None
    if not hasattr(policy, "predict"):
        path = resolve_policy(policy)
        _check_exportable(path)
        meta["source"] = path.name
        info = run_info(path)
        if info is not None:  # the .npz knows its environment and task wherever it is copied
            meta["run_info"] = run_info_to_embed(info)
    targets = export_targets(out, path, onnx=onnx)
    if path is not None:
        policy = load_policy(path)
    if onnx:
        _refuse_onnx_residual(policy)
    npol = to_numpy_policy(policy, meta)
    written = {"npz": save_numpy_policy(npol, targets["npz"])}
    if onnx:
        written["onnx"] = export_onnx(policy, targets["onnx"])
    if n_check:
        obs = check_observations(policy, int(n_check), seed)
        ref = sb3_predict(policy, obs)
        outs = {"npz": NumpyPolicy.load(written["npz"]).predict(obs)[0]}
        if onnx:
            outs["onnx"] = onnx_predict(written["onnx"], obs)
        for kind, a in outs.items():
            err = float(np.max(np.abs(np.asarray(a, dtype=np.float64).reshape(ref.shape) - ref)))
            if not err <= CHECK_ATOL:
                for p in written.values():
                    p.unlink(missing_ok=True)
                raise RuntimeError(f"the {kind} export differs from SB3's predict by {err:.3g} > {CHECK_ATOL}")
    return written


__all__ = ["CHECK_ATOL", "check_observations", "export_onnx", "export_policy", "export_targets", "onnx_predict", "sb3_predict",
           "save_numpy_policy", "to_numpy_policy"]
