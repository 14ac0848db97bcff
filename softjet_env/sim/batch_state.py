"""What every backend on ``mujoco.batch`` shares, written once: the batch and its bound fields
(:meth:`BatchBackend.bind_batch`), get_state / set_state and pickling.

``mujoco.batch`` does not pickle, so a batched simulator pickles (and deep-copies) as its
constructor's arguments plus a :meth:`~BatchSnapshots.get_state` snapshot, rebuilt by calling the
constructor again and restoring the snapshot. :class:`~softjet_env.sim.batched.BatchSimulator` and
:class:`~softjet_env.sim.free_body.FreeBodyBatch` add their own fields through the three hooks.
"""

from __future__ import annotations

import os
from typing import Any

import mujoco
import numpy as np
from mujoco.batch import Batch

from .backend_base import BackendBase


def default_threads() -> int:
    """The batch's threads when not given: every core."""
    return max(1, os.cpu_count() or 1)


class BatchBackend(BackendBase):
    """A backend on ``mujoco.batch`` (the MuJoCo-state half of
    :class:`~softjet_env.sim.backend_base.BackendBase`); :meth:`bind_batch` makes ``batch``, ``qpos``, ``qvel``, ``qfrc``, ``_time``
    (the batch's bound time) and ``_bad`` (the bad-state flags since each reset)."""

    def bind_batch(self, nthread: int | None) -> Batch:
        """Create ``self.batch``, ``self.n`` simulations of ``self.model`` on ``nthread`` threads
        (None: :func:`default_threads`), and bind the fields every batched backend steps."""
        self.nthread = nthread
        # not persistent: a persistent batch (whose step would continue from forward's stages)
        # measured slower at N = 1024 on 2 cores, its N MjData outgrowing the cache
        self.batch = b = Batch(self.model, self.n, nthread=default_threads() if nthread is None else int(nthread))
        self.qpos = b.bind("qpos")
        self.qvel = b.bind("qvel")
        self.qfrc = b.bind("qfrc_applied")
        self._time = b.bind("time")
        self._bad = np.zeros(self.n, dtype=bool)
        return b

    def data_state(self) -> dict[str, Any]:
        return {"qpos": self.qpos.copy(), "qvel": self.qvel.copy(), "time": self._time.copy(),
                "bad": self._bad.copy()}

    def restore_data(self, state: dict[str, Any]) -> None:
        self.batch.reset(None, stage=mujoco.mjtStage.mjSTAGE_NONE)
        self.qpos[:] = state["qpos"]
        self.qvel[:] = state["qvel"]
        self._time[:] = state["time"]
        self._bad[:] = state["bad"]

    def forward(self) -> None:
        self.batch.forward(None)

    def vehicle_data(self, i: int, model: mujoco.MjModel | None = None,
                     data: mujoco.MjData | None = None) -> tuple[mujoco.MjModel, mujoco.MjData]:
        """Vehicle i's model (its expanded fields; into ``model`` if given) and a forward-computed
        MjData (into ``data``), for rendering."""
        model = self.batch.get_model(int(i)) if model is None else self.batch.get_model(int(i), model)
        data = self.batch.get_data(int(i), data)
        mujoco.mj_forward(model, data)
        return model, data


__all__ = ["BatchBackend", "default_threads"]
