"""Water currents of N vehicles: a uniform mean, an optional depth profile and first-order
Gauss-Markov turbulence per axis (docs/REALISM.md, section 3).

    c(t, z) = f(d) c_0 + g(t),        d = -z the depth (m), f the profile factor (eq C1)
    dg_j = -g_j / T_j dt + sigma_j sqrt(2 / T_j) dW_j                                   (eq C2)

g_j is stationary with mean 0, variance sigma_j^2 and autocorrelation
E[g_j(t) g_j(t + s)] = sigma_j^2 exp(-|s| / T_j). Stepped over dt with the process's exact
discretization (no discretization error for any dt):

    g_{k+1} = phi g_k + sigma sqrt(1 - phi^2) xi_k,   phi = exp(-dt / T),  xi_k ~ N(0, 1) (eq C3)

and started from the stationary law g_0 ~ N(0, sigma^2). ``f`` interpolates a table of
(depth, factor) linearly, held constant beyond its ends (f = 1 without a table). Everything is per
vehicle ((N, 3) means, intensities and time constants), so it can be randomized; the draws come
from each vehicle's own stream (:mod:`.noise`).
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from ..limits import Bound
from .noise import VehicleNormals
from .schema import Key, nonneg, positive

#: The ``[current]`` table of a realism file (SI defaults; the keys' units in their names).
CURRENT_SCHEMA: dict[str, Key] = {
    "enabled": Key(None, False, "bool", doc="apply this current (SoftJet3D-v0)"),
    "mean_m_per_s": Key(Bound(-5.0, 5.0, low_open=False, unit="m/s"), (0.0, 0.0, 0.0), "vec3",
                        doc="c_0 (world x, y, z)"),
    "turbulence_intensity_m_per_s": Key(nonneg("m/s", high=1.0), (0.005, 0.005, 0.002), "vec3",
                                        doc="sigma_j, the stationary standard deviation per axis"),
    "turbulence_time_constant_s": Key(positive("s", high=3600.0), (2.0, 2.0, 2.0), "vec3", doc="T_j per axis"),
    "profile_depth_m": Key(nonneg("m", high=1e4), (), "list", doc="depths of the profile table (increasing)"),
    "profile_factor": Key(nonneg("", high=10.0), (), "list", doc="f at those depths"),
}


class GaussMarkov:
    """Eq C3 for N vehicles and ``dim`` axes; ``sigma`` and ``tau`` (N, dim) or broadcastable."""

    def __init__(self, n: int, dim: int = 3, sigma=0.0, tau=1.0, seeds=None):
        self.n, self.dim = int(n), int(dim)
        self.normals = VehicleNormals(self.n, self.dim, "current", seeds)
        self.sigma = np.zeros((self.n, self.dim))
        self.tau = np.ones((self.n, self.dim))
        self.set(slice(None), sigma=sigma, tau=tau)
        self.g = np.zeros((self.n, self.dim))

    def set(self, index, *, sigma=None, tau=None) -> None:
        sel = index if isinstance(index, slice) else np.atleast_1d(np.asarray(index, dtype=np.int64))
        if sigma is not None:
            s = np.asarray(sigma, dtype=float)
            if not np.all(np.isfinite(s)) or np.any(s < 0):
                raise ParameterError("current.turbulence_intensity_m_per_s", f"must be finite and >= 0 m/s, got {sigma!r}")
            self.sigma[sel] = s
        if tau is not None:
            t = np.asarray(tau, dtype=float)
            if not np.all(np.isfinite(t)) or np.any(t <= 0):
                raise ParameterError("current.turbulence_time_constant_s", f"must be finite and > 0 s, got {tau!r}")
            self.tau[sel] = t

    def reset(self, index=None, *, seeds=None) -> None:
        """Vehicles ``index`` restart from the stationary law g_0 ~ N(0, sigma^2) (reseeded by ``seeds``)."""
        ids = np.arange(self.n) if index is None else np.atleast_1d(np.asarray(index, dtype=np.int64))
        if seeds is not None:
            self.normals.seed(ids, seeds)
        for i in ids.tolist():
            self.g[i] = self.sigma[i] * self.normals.generator(i).standard_normal(self.dim)

    def step(self, dt: float) -> np.ndarray:
        """Advance every vehicle by ``dt`` (s) with eq C3; returns g (N, dim) (m/s)."""
        phi = np.exp(-float(dt) / self.tau)
        self.g = phi * self.g + self.sigma * np.sqrt(-np.expm1(-2.0 * float(dt) / self.tau)) * self.normals.draw()
        return self.g.copy()


def profile_factor(depth, depths, factors) -> np.ndarray:
    """f(d) of eq C1: the table interpolated linearly, constant beyond its ends; 1 without a table."""
    if len(depths) == 0:
        return np.ones(np.shape(depth))
    return np.interp(depth, depths, factors)


class Current:
    """The water velocity (N, 3) (m/s, world) of eq C1: mean, profile and turbulence.

    ``mean`` (3,) or (N, 3); ``intensity`` and ``time_constant`` (3,) or (N, 3); ``profile`` a
    pair (depths, factors) or None.
    """

    def __init__(self, n: int, *, mean=(0.0, 0.0, 0.0), intensity=(0.0, 0.0, 0.0), time_constant=(1.0, 1.0, 1.0),
                 profile=None, seeds=None):
        self.n = int(n)
        self.mean = np.zeros((self.n, 3))
        self.mean[:] = np.asarray(mean, dtype=float)
        if not np.all(np.isfinite(self.mean)):
            raise ParameterError("current.mean_m_per_s", f"must be finite (m/s), got {mean!r}")
        self.turbulence = GaussMarkov(self.n, 3, intensity, time_constant, seeds)
        depths, factors = ((), ()) if profile is None else profile
        depths, factors = np.asarray(depths, dtype=float), np.asarray(factors, dtype=float)
        if depths.shape != factors.shape:
            raise ParameterError("current.profile_factor", f"needs one factor per depth ({depths.size}), got {factors.size}")
        if depths.size and np.any(np.diff(depths) <= 0):
            raise ParameterError("current.profile_depth_m", f"must increase, got {depths.tolist()} m")
        self.depths, self.factors = depths, factors

    @classmethod
    def from_table(cls, table: dict, n: int, seeds=None) -> Current:
        """From a read ``[current]`` table (SI, :data:`CURRENT_SCHEMA`)."""
        prof = (table["profile_depth_m"], table["profile_factor"]) if table["profile_depth_m"] else None
        return cls(n, mean=table["mean_m_per_s"], intensity=table["turbulence_intensity_m_per_s"],
                   time_constant=table["turbulence_time_constant_s"], profile=prof, seeds=seeds)

    def reset(self, index=None, *, seeds=None) -> None:
        self.turbulence.reset(index, seeds=seeds)

    def step(self, dt: float, depth) -> np.ndarray:
        """The current (N, 3) at the end of a step of ``dt`` (s) for vehicles at ``depth`` (N,) (m)."""
        g = self.turbulence.step(dt)
        f = profile_factor(np.broadcast_to(np.asarray(depth, dtype=float), (self.n,)), self.depths, self.factors)
        return f[:, None] * self.mean + g


def autocorrelation(tau: float, sigma: float, lag) -> np.ndarray:
    """The closed form sigma^2 exp(-|lag| / tau) of eq C2 (m^2/s^2)."""
    return sigma * sigma * np.exp(-np.abs(np.asarray(lag, dtype=float)) / tau)


__all__ = ["CURRENT_SCHEMA", "Current", "GaussMarkov", "autocorrelation", "profile_factor"]
