"""A trained policy's deterministic actor in numpy only (no torch): inference from an exported ``.npz``.

:func:`softjet_env.rl.export.export_numpy` writes the file from a stable-baselines3 model (PPO,
SAC or TD3 with an MLP actor) and its VecNormalize statistics; :class:`NumpyPolicy` reads it and
reproduces SB3's ``predict(obs, deterministic=True)`` of the normalized policy:

1. observation normalization (VecNormalize, frozen): clip((obs - mean) / sqrt(var + epsilon),
   -clip_obs, clip_obs), rounded to float32 as SB3's input is;
2. the actor's layers: h <- act(W h + b) for the hidden layers, then the output layer (PPO: the
   Gaussian's mean, SAC: mu, TD3: mu with its tanh);
3. PPO: clip to the action space's bounds; SAC: tanh then the affine map [-1, 1] -> [low, high]
   (SB3's ``squash_output``); TD3: that affine map only;
4. a residual policy (:mod:`softjet_env.rl.residual`; the file's ``residual`` entry, a JSON
   string holding the base controller's spec): clip(base(obs) + scale * a, -1, 1), the base
   reading the raw observation.

The file holds nothing executable (``np.load(..., allow_pickle=False)``). This module imports no
torch, so ``softjet evaluate`` runs on an exported policy without the train extra.
"""

from __future__ import annotations

import json
import os
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ParameterError
from .residual import BaseController, check_spec, residual_action

#: The format tag stored in every exported file.
FORMAT = "softjet-numpy-policy-1"
ACTIVATIONS = {
    "tanh": np.tanh,
    "relu": lambda x: np.maximum(x, 0.0),
    "elu": lambda x: np.where(x > 0, x, np.expm1(np.minimum(x, 0.0))),
    "leaky_relu": lambda x: np.where(x > 0, x, 0.01 * x),
    "identity": lambda x: x,
}


class NumpyPolicy:
    """The deterministic actor of an exported policy; ``predict`` like SB3's (``(action, state)``)."""

    def __init__(self, weights: list[np.ndarray], biases: list[np.ndarray], activation: str, *,
                 action_low, action_high, output: str, obs_mean=None, obs_var=None, clip_obs: float = 10.0,
                 epsilon: float = 1e-8, metadata: dict[str, Any] | None = None,
                 residual: dict[str, Any] | None = None):
        if activation not in ACTIVATIONS:
            raise ParameterError("activation", f"unknown activation {activation!r}; allowed: {', '.join(ACTIVATIONS)}")
        if output not in ("clip", "squash", "scale"):
            raise ParameterError("output", f"unknown output mapping {output!r}; allowed: clip, squash, scale")
        if len(weights) != len(biases) or not weights:
            raise ParameterError("weights", "need one bias per weight matrix, at least one layer")
        self.weights = [np.asarray(w, dtype=np.float64) for w in weights]
        self.biases = [np.asarray(b, dtype=np.float64) for b in biases]
        for k, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            if w.ndim != 2 or b.shape != (w.shape[0],) or (k and w.shape[1] != self.weights[k - 1].shape[0]):
                raise ParameterError("weights", f"layer {k}: weight {w.shape} and bias {b.shape} do not chain")
        self.activation = activation
        self.output = output
        self.action_low = np.asarray(action_low, dtype=np.float64).reshape(-1)
        self.action_high = np.asarray(action_high, dtype=np.float64).reshape(-1)
        self.normalize_obs = obs_mean is not None
        self.obs_mean = None if obs_mean is None else np.asarray(obs_mean, dtype=np.float64)
        self.obs_var = None if obs_var is None else np.asarray(obs_var, dtype=np.float64)
        self.clip_obs = float(clip_obs)
        self.epsilon = float(epsilon)
        self.metadata = dict(metadata or {})
        self.residual = None
        self._base = None
        if residual is not None:
            self.residual = check_spec(residual)
            self._base = BaseController(self.residual)
            if self._base.n_actions != self.n_actions:
                raise ParameterError("residual", f"the {self._base.kind} base gives {self._base.n_actions} actions,"
                                     f" the network {self.n_actions}")

    @property
    def n_obs(self) -> int:
        return self.weights[0].shape[1]

    @property
    def n_actions(self) -> int:
        return self.weights[-1].shape[0]

    def normalize(self, obs) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64)
        if not self.normalize_obs:
            return obs.astype(np.float32)
        out = np.clip((obs - self.obs_mean) / np.sqrt(self.obs_var + self.epsilon), -self.clip_obs, self.clip_obs)
        return out.astype(np.float32)

    def actor(self, normalized_obs) -> np.ndarray:
        """The actor's raw output (before clipping or squashing) for normalized observations (n, n_obs)."""
        h = np.asarray(normalized_obs, dtype=np.float64)
        act = ACTIVATIONS[self.activation]
        for w, b in zip(self.weights[:-1], self.biases[:-1], strict=True):
            h = act(h @ w.T + b)
        return h @ self.weights[-1].T + self.biases[-1]

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """Actions (n, n_actions) float32 for observations (n, n_obs), or (n_actions,) for one."""
        obs = np.asarray(observation)
        single = obs.ndim == 1
        obs2 = np.atleast_2d(obs)
        if obs2.shape[1] != self.n_obs:
            raise ParameterError("observation", f"expected {self.n_obs} entries per observation, got {obs2.shape[1]}")
        a = self.actor(self.normalize(obs2))
        if self.output == "clip":
            a = np.clip(a, self.action_low, self.action_high)
        else:
            if self.output == "squash":
                a = np.tanh(a)
            a = self.action_low + 0.5 * (a + 1.0) * (self.action_high - self.action_low)
        a = a.astype(np.float32)
        if self._base is not None:  # rounded to float32 first, as SB3's predict hands it over
            a = residual_action(self._base(obs2), a, self.residual["scale"]).astype(np.float32)
        return (a[0] if single else a), state

    # -- file ---------------------------------------------------------------------------------------
    def arrays(self) -> dict[str, np.ndarray]:
        """The ``.npz`` contents (plain arrays and strings only)."""
        d: dict[str, np.ndarray] = {
            "format": np.array(FORMAT), "activation": np.array(self.activation), "output": np.array(self.output),
            "n_layers": np.array(len(self.weights)), "action_low": self.action_low, "action_high": self.action_high,
            "normalize_obs": np.array(self.normalize_obs), "clip_obs": np.array(self.clip_obs),
            "epsilon": np.array(self.epsilon), "metadata": np.array(json.dumps(self.metadata)),
        }
        for k, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            d[f"W{k}"] = w
            d[f"b{k}"] = b
        if self.residual is not None:
            d["residual"] = np.array(json.dumps(self.residual))
        if self.normalize_obs:
            d["obs_mean"] = self.obs_mean
            d["obs_var"] = self.obs_var
        return d

    @classmethod
    def load(cls, path: str | os.PathLike) -> NumpyPolicy:
        p = Path(path)
        if not p.is_file():
            raise ParameterError("policy", f"no such file: {p}")
        try:
            with np.load(p, allow_pickle=False) as z:
                d = {k: z[k] for k in z.files}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:  # truncated or not an .npz
            raise ParameterError("policy", f"{p} is not a numpy policy file (truncated or not .npz: {exc})") from None
        if str(d.get("format", "")) != FORMAT:
            raise ParameterError("policy", f"{p} is not a numpy policy file of format {FORMAT!r}")
        try:
            return cls._from_arrays(d)
        except (KeyError, ValueError, TypeError) as exc:
            raise ParameterError("policy", f"{p} is an incomplete numpy policy file ({type(exc).__name__}:"
                                 f" {exc})") from None

    @classmethod
    def _from_arrays(cls, d: dict[str, Any]) -> NumpyPolicy:
        n = int(d["n_layers"])
        norm = bool(d["normalize_obs"])
        return cls([d[f"W{k}"] for k in range(n)], [d[f"b{k}"] for k in range(n)], str(d["activation"]),
                   action_low=d["action_low"], action_high=d["action_high"], output=str(d["output"]),
                   obs_mean=d["obs_mean"] if norm else None, obs_var=d["obs_var"] if norm else None,
                   clip_obs=float(d["clip_obs"]), epsilon=float(d["epsilon"]),
                   metadata=json.loads(str(d["metadata"])),
                   residual=json.loads(str(d["residual"])) if "residual" in d else None)


def load_numpy_policy(path: str | os.PathLike) -> NumpyPolicy:
    """Read an exported ``.npz`` policy."""
    return NumpyPolicy.load(path)


__all__ = ["ACTIVATIONS", "FORMAT", "NumpyPolicy", "load_numpy_policy"]
