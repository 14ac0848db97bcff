"""Per-vehicle random streams: vehicle i's noise depends only on its own seed, never on N or on
the other vehicles, and is drawn in blocks so that N vehicles cost one numpy call per block each.

Every stochastic model of :mod:`softjet_env.realism` (sensor noise, bias walks, turbulence) draws
its standard normals from a :class:`VehicleNormals`. The generator of vehicle i is
``np.random.default_rng(SeedSequence([seed_i, stream]))``: ``stream`` separates the models, so
the sensors of a vehicle and its current are independent and adding a sensor does not change the
current's draws.
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError

#: Stream tags, one per model (so that each model's draws are independent of the others').
STREAMS = {"sensors": 101, "current": 202, "delays": 303, "randomization": 404}


def vehicle_generator(seed: int | None, stream: str) -> np.random.Generator:
    """The generator of one vehicle seeded with ``seed`` (None: fresh entropy) for ``stream``."""
    if stream not in STREAMS:
        raise ParameterError("stream", f"unknown stream {stream!r}; allowed: {', '.join(STREAMS)}")
    if seed is None:
        return np.random.default_rng()
    if isinstance(seed, bool) or int(seed) != seed or seed < 0:
        raise ParameterError("seed", f"must be an integer >= 0 or None, got {seed!r}")
    return np.random.default_rng(np.random.SeedSequence([int(seed), STREAMS[stream]]))


def vehicle_seeds(seed: int | None, n: int) -> list[int | None]:
    """The environments' rule: vehicle i of a batch seeded with ``seed`` gets ``seed + i``."""
    return [None if seed is None else int(seed) + i for i in range(int(n))]


class VehicleNormals:
    """Standard normal draws of shape (N, dim) per call, vehicle i from its own generator.

    ``block`` calls are drawn ahead per vehicle (one numpy call per vehicle per block); a vehicle
    reseeded with :meth:`seed` restarts its stream exactly.
    """

    def __init__(self, n: int, dim: int, stream: str, seeds=None, block: int = 64):
        if int(n) < 1 or int(dim) < 0:
            raise ParameterError("n", f"need n >= 1 and dim >= 0, got n={n!r}, dim={dim!r}")
        self.n, self.dim, self.stream, self.block = int(n), int(dim), stream, max(1, int(block))
        self._buffer = np.zeros((self.n, self.block, self.dim))
        self._next = np.full(self.n, self.block, dtype=np.int64)  # index of the next unused row
        seeds = vehicle_seeds(None, self.n) if seeds is None else list(seeds)
        if len(seeds) != self.n:
            raise ParameterError("seeds", f"need one seed per vehicle ({self.n}), got {len(seeds)}")
        self._rngs = [vehicle_generator(s, stream) for s in seeds]

    def seed(self, index, seeds) -> None:
        """Restart the streams of vehicles ``index`` (ints) from ``seeds`` (one each, or None)."""
        for i, s in zip(np.atleast_1d(index).tolist(), seeds, strict=True):
            self._rngs[int(i)] = vehicle_generator(s, self.stream)
            self._next[int(i)] = self.block

    def draw(self, active=None) -> np.ndarray:
        """(N, dim) standard normals: the next row of every vehicle's stream, or only of the
        vehicles where the (N,) mask ``active`` is true (the others' rows are 0, their streams
        do not advance)."""
        if self.dim == 0:
            return self._buffer[:, 0, :]
        act = np.ones(self.n, dtype=bool) if active is None else np.asarray(active, dtype=bool)
        empty = np.flatnonzero(act & (self._next >= self.block))
        for i in empty.tolist():
            self._buffer[i] = self._rngs[i].standard_normal((self.block, self.dim))
            self._next[i] = 0
        rows = np.minimum(self._next, self.block - 1)
        out = np.where(act[:, None], self._buffer[np.arange(self.n), rows], 0.0)
        self._next += act
        return out

    def generator(self, i: int) -> np.random.Generator:
        """Vehicle i's generator (for a model's uniform draws at reset)."""
        return self._rngs[int(i)]


__all__ = ["STREAMS", "VehicleNormals", "vehicle_generator", "vehicle_seeds"]
