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


def default_threads() -> int:
    """The batch's threads when not given: every core."""
    return max(1, os.cpu_count() or 1)


class BatchBackend:
    """Mixin for a batched backend with ``model``, ``n``, ``actuator``, ``shell``, ``c_d`` and
    ``set_coefficients``; :meth:`bind_batch` makes ``batch``, ``qpos``, ``qvel``, ``qfrc``, ``_time``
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

    def init_arguments(self) -> tuple[tuple, dict[str, Any]]:
        """(args, kwargs) that rebuild this simulator with its constructor (before set_state)."""
        raise NotImplementedError

    def extra_state(self) -> dict[str, Any]:
        """The backend's own fields of :meth:`get_state` (copies)."""
        return {}

    def extra_coefficients(self, state: dict[str, Any]) -> dict[str, Any]:
        """The backend's own keywords of set_coefficients, from a snapshot."""
        return {}

    def restore_extra(self, state: dict[str, Any]) -> None:
        """Restore :meth:`extra_state`'s fields, after the batch and the actuator are restored."""

    def get_state(self) -> dict[str, Any]:
        """Everything needed to continue bit for bit (state and per-vehicle coefficients), as arrays."""
        act = self.actuator
        state = {
            "qpos": self.qpos.copy(), "qvel": self.qvel.copy(), "time": self._time.copy(),
            "bad": self._bad.copy(), "actuator": act.get_state(), "shell": self.shell.get_state(),
            "c_s": act.c_s.copy(), "v_e": act.v_e.copy(), "c_tau": act.c_tau.copy(),
            "motor_time_constant": act.motor_time_constant.copy(), "c_d": self.c_d.copy(),
        }
        state.update(self.extra_state())
        return state

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a :meth:`get_state` snapshot into a simulator of the same prototype, hull and N."""
        self.set_coefficients(c_s=state["c_s"], v_e=state["v_e"], c_tau=state["c_tau"],
                              motor_time_constant=state["motor_time_constant"], c_d=state["c_d"],
                              **self.extra_coefficients(state))
        self.batch.reset(None, stage=mujoco.mjtStage.mjSTAGE_NONE)
        self.qpos[:] = state["qpos"]
        self.qvel[:] = state["qvel"]
        self._time[:] = state["time"]
        self._bad[:] = state["bad"]
        self.actuator.set_state(state["actuator"])
        self.shell.set_state(state["shell"])
        self.restore_extra(state)
        self.batch.forward(None)

    def __getstate__(self):
        return {"init": self.init_arguments(), "state": self.get_state()}

    def __setstate__(self, snap):
        args, kwargs = snap["init"]
        self.__init__(*args, **kwargs)
        self.set_state(snap["state"])


__all__ = ["BatchBackend", "default_threads"]
