"""The Gymnasium environment SoftJet-v0: choose the crank speed of a soft pulsed-jet vehicle.

A configuration of the one core: the options are an :class:`~softjet_env.envs.config.EnvConfig`,
the logic the :class:`~softjet_env.envs.core.EnvCore` of the surge vehicle
(:class:`~softjet_env.envs.vehicles.SurgeVehicle`) over one
:class:`~softjet_env.sim.single.MujocoSimulator`, the Gymnasium side the shared adapter
(:class:`~softjet_env.envs.adapter.CoreEnvAdapter`).
"""

from __future__ import annotations

import numpy as np

from .adapter import CoreEnvAdapter
from .config import DEFAULT_CRANK_SPEED_RANGE, EnvConfig
from .docs import document
from .tasks import TASKS
from .vehicles import SurgeVehicle


class SoftJetEnv(CoreEnvAdapter):
    """A cephalopod-like soft pulsed-jet vehicle swimming in surge; the action sets the crank speed.

    ## Description

    The vehicle is one of the paper's prototypes (Giorgio-Serchi et al.): a rigid MuJoCo hull on a
    surge slide joint (mass M_th + rho V(t), added mass as armature, ellipsoid-model drag) driven by
    the jet of an elastic shell that a crank collapses through cables and that re-inflates on its
    own (docs/MODEL.md). Each control step holds the commanded crank speed for ``frame_skip`` =
    ``control_dt / physics_dt`` physics steps.

    ## Action Space

    ``Box(-1, 1, (1,), float32)``, mapped linearly onto ``crank_speed_range``; out-of-range actions
    are clipped; a NaN, infinite or None action raises ``ValueError``, a string, complex or other
    non-real action ``TypeError``.

    | Num | Action                          | Min | Max | Unit                                   |
    |-----|---------------------------------|-----|-----|----------------------------------------|
    | 0   | commanded (free) crank speed    | -1  | 1   | -1 = crank_speed_range[0], 1 = [1], rad/s |

    ## Observation Space

    @@OBSERVATIONS@@

    ## Rewards

    @@REWARDS@@

    ## Starting State

    The hull at rest at x = 0 and the shell unstrained with the crank at alpha = 0; with
    ``reset_noise_scale`` s > 0 the crank angle is drawn uniformly in [0, s pi) and the speed in
    +-0.1 s m/s. Domain randomization draws the coefficients per episode (order of the draws:
    coefficients, reset noise, task parameters).

    ## Episode End

    Truncation after ``episode_seconds`` (default 25 s, the paper's run length). Termination when the
    step is unstable: MuJoCo flags a bad acceleration, position or speed (its auto-reset is disabled,
    so the data is never silently restarted) or any state value is non-finite; ``info["unstable"]``
    is then True. Normal use never reaches it.

    ## Info

    @@INFO@@

    Per-step means use U at every physics step's end (trapezoid), the simulators record it
    (docs/ENERGY.md).

    ## Arguments

    Unknown keywords raise ``ParameterError`` naming the closest valid one. Ranges of times and
    crank speeds are those of :mod:`softjet_env.limits`.

    | Parameter | Type | Default | Description |
    |-----------|------|---------|-------------|
    | ``prototype`` | str, path or Prototype | ``"prototype3"`` | shipped name or TOML file |
    | ``task`` | str | ``"cruise"`` | a registered task: ``"cruise"``, ``"track"``, ``"efficient_cruise"`` |
    | ``control_dt`` | float | ``0.05`` | control step (s), a whole multiple of ``physics_dt`` |
    | ``physics_dt`` | float | ``0.001`` | MuJoCo time step (s), in [1e-6, 0.01] |
    | ``crank_speed_range`` | (float, float) or str | ``(0, 2 pi 3.2)`` (``"profile"``) | crank speeds of actions -1 and 1 (rad/s), at most 50 rev/s and 20 physics steps per revolution; or ``"profile"`` (the default, about the paper's Fig 21 range) or ``"motor"`` (0 up to the prototype's top motor speed, ``crank.motor_range_pps``: P3 1.5 pps = 10.2 rad/s), see below |
    | ``motor_time_constant`` | float | ``0.05`` | first-order motor lag (s); 0 = ideal motor |
    | ``episode_seconds`` | float | ``25.0`` | episode length (s) |
    | ``reset_noise_scale`` | float | ``0.0`` | s >= 0, see Starting State |
    | ``domain_randomization`` | None, bool or mapping | ``None`` | True: +-10% on C_s, V_e, C_d, X_AM, C_tau; or a mapping name -> (low, high), names C_s, V_e, C_d, X_AM, C_tau, motor_time_constant in any case, the bounds absolute values in SI units (-, m/s^2, -, kg, -, s), not factors of the nominal |
    @@TASK_OPTIONS@@
    | ``command_change_cost`` | float | ``0.01`` | weight of (a - a_prev)^2 in the reward |
    | ``render_mode`` | str or None | ``None`` | ``"rgb_array"`` (headless: EGL if no display) or ``"human"`` (needs a display) |
    | ``width`` | int | ``640`` | frame width (px), in [1, 1280] |
    | ``height`` | int | ``480`` | frame height (px), in [1, 960] |
    | ``camera_name`` | str | ``"track"`` | a camera of the model: ``"track"``, ``"side"`` |
    | ``reengagement`` | str or None | ``None`` | ``"profile"`` (Fig 9b) or ``"ratchet"``; None: the prototype's ``[model]`` (docs/MODEL.md, section 3) |
    | ``refill`` | str or None | ``None`` | ``"held"`` (eq 8b) or ``"free"`` |
    | ``loaded_speed`` | str or None | ``None`` | ``"ratio"`` (C_tau, eq 8a), ``"drop"`` (omega - d_omega) or ``"motor"`` (the DC motor's half-turn speed; info adds ``electrical_power``, ``electrical_energy``) |
    | ``speed_drop`` | float or None | ``None`` | d_omega of ``"drop"`` (rad/s); None: 1.026 rad/s (P3's 7.65 rad/s <-> 1.13 pps) |
    | ``added_mass`` | str | ``"constant"`` | ``"constant"``: the paper's X_AM; ``"shape"``: X_AM follows the shell's volume, momentum form (docs/MODEL.md, section 5a) |
    | ``backend`` | str or None | ``None`` | the simulator backend by name (``softjet_env.sim.backends``): ``"mujoco"`` (MjData on one MuJoCo model, any number of vehicles), ``"batch"`` (``mujoco.batch``) or a registered one; None: ``"mujoco"`` here and in the vector env of N > 1 vehicles, ``"batch"`` in a vector env of one |

    The default ``crank_speed_range`` exceeds Prototype-3's motor: 2 pi 3.2 = 20.1 rad/s against
    its top of 10.2 rad/s (1.5 pps). P3's motor tops out barely above its f_sync (1.235 pps), so on
    ``"motor"`` the crank is hardly ever idle and the fastest crank gives the most pulses: an
    independent optimisation of crank-angle feedback laws found nothing better than full speed, so
    there the ``cruise`` task's optimum is trivial. The wider default range reaches the crank
    speeds past synchronization where idling, and the choice of crank speed, matter.

    ## Version History

    * v0: initial version (surge-only hull, tasks ``cruise`` and ``track``); task ``efficient_cruise``
      and the energy info keys added without a version bump (no existing key or reward changed).
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 20}
    config_class = EnvConfig

    @property
    def physics(self):
        return self.core.simulator

    def action_to_crank_speed(self, action) -> float:
        """Map a normalized action in [-1, 1] (clipped) to a crank speed (rad/s)."""
        a = float(np.clip(action, -1.0, 1.0))
        return self.core.action_to_crank_speed(a)


document(SoftJetEnv, SurgeVehicle, TASKS)

__all__ = ["DEFAULT_CRANK_SPEED_RANGE", "SoftJetEnv"]
