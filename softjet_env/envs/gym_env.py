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

    ``Box(-inf, inf, (7 + k,), float32)``: the vehicle's 7 entries, then the k entries of the task
    (``cruise``: none, ``track``: the target speed; see :mod:`softjet_env.envs.tasks`). Always finite.

    | Num | Observation                              | Scaling                      | Unit  |
    |-----|------------------------------------------|------------------------------|-------|
    | 0   | surge speed U                            | / 0.1                        | m/s   |
    | 1   | shell contraction eps                    | / eps_max (C_s 2 l)          | m     |
    | 2   | contraction rate d eps / dt              | / (eps_max * max crank speed) | m/s   |
    | 3   | sin of the crank angle alpha             | -                            | -     |
    | 4   | cos of the crank angle alpha             | -                            | -     |
    | 5   | actual crank speed (C_tau omega if loaded) | / max crank speed          | rad/s |
    | 6   | cable taut (1) or slack (0)              | -                            | -     |
    | 7   | target speed (``track`` only)            | / 0.1                        | m/s   |

    ## Rewards

    ``cruise``: mean forward speed over the step in units of 0.1 m/s, minus
    ``command_change_cost * (a - a_prev)^2`` (default 0.01) on the normalized command a.
    ``track``: ``-|U_mean - U_target| / 0.1`` minus the same command-change cost; the target is drawn
    per episode from ``target_speed_range`` (default 0.02-0.06 m/s).
    ``efficient_cruise`` (``physics.energy.efficient_cruise_reward`` on the step's physics steps,
    docs/ENERGY.md section 5): with d the step's distance (trapezoid of U) and E its jet energy over
    T = control_dt, ``energy_reward="speed_minus_power"`` (default) scores
    ``(d / T - energy_price * E / T) / 0.1`` (price in (m/s)/W, default 3), ``"distance_per_joule"``
    scores ``d / (E + energy_floor)`` (m/J, floor default 1e-4 J); both minus the command-change
    cost. An unstable step scores 0.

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

    ``x_position`` (m), ``x_velocity`` (m/s), ``thrust`` (N, mean over the step), ``thrust_last`` (N),
    ``ejected_volume`` (m^3), ``water_volume`` (m^3), ``shell_contraction`` (m), ``crank_speed``
    (rad/s, actual), ``crank_command`` (rad/s), ``crank_angle`` (rad), ``cable_taut`` (bool),
    ``pulses`` (count so far), ``idle_time`` (s), ``time`` (s), ``unstable`` (bool), the task's
    episode parameters (``track``: ``target_speed``, m/s) and, after a step, the reward terms.
    Energy (docs/ENERGY.md; 0 after a reset):

    | Key | Unit | Meaning |
    |-----|------|---------|
    | ``jet_power`` | W | jet kinetic-energy flux 1/2 rho abs(Q) q^2, mean over the last control step (>= 0 in both phases) |
    | ``useful_power`` | W | tau U, mean over the last control step (negative in ingestion) |
    | ``drag_power`` | W | k abs(U)^3, k = 1/2 rho C_d A_ref, mean over the last control step |
    | ``jet_energy`` | J | int P_jet dt since the reset |
    | ``cost_of_transport`` | J/(kg m) | jet_energy / (M_th x_position) so far; inf until the vehicle has moved forward |

    Per-step means use U at every physics step's end (trapezoid), the simulators record it.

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
    | ``target_speed_range`` | (float, float) | ``(0.02, 0.06)`` | ``track`` targets (m/s) |
    | ``command_change_cost`` | float | ``0.01`` | weight of (a - a_prev)^2 in the reward |
    | ``energy_reward`` | str | ``"speed_minus_power"`` | ``efficient_cruise``'s reward: or ``"distance_per_joule"`` |
    | ``energy_price`` | float | ``3.0`` | ``efficient_cruise``: price on the mean jet power ((m/s)/W), >= 0 |
    | ``energy_floor`` | float | ``1e-4`` | ``efficient_cruise``, distance per joule: energy floor E_0 (J), > 0 |
    | ``render_mode`` | str or None | ``None`` | ``"rgb_array"`` (headless: EGL if no display) or ``"human"`` (needs a display) |
    | ``width`` | int | ``640`` | frame width (px), in [1, 1280] |
    | ``height`` | int | ``480`` | frame height (px), in [1, 960] |
    | ``camera_name`` | str | ``"track"`` | a camera of the model: ``"track"``, ``"side"`` |
    | ``reengagement`` | str or None | ``None`` | ``"profile"`` (Fig 9b) or ``"ratchet"``; None: the prototype's ``[model]`` (docs/MODEL.md, section 3) |
    | ``refill`` | str or None | ``None`` | ``"held"`` (eq 8b) or ``"free"`` |
    | ``loaded_speed`` | str or None | ``None`` | ``"ratio"`` (C_tau, eq 8a), ``"drop"`` (omega - d_omega) or ``"motor"`` (the DC motor's half-turn speed; info adds ``electrical_power``, ``electrical_energy``) |
    | ``speed_drop`` | float or None | ``None`` | d_omega of ``"drop"`` (rad/s); None: 1.026 rad/s (P3's 7.65 rad/s <-> 1.13 pps) |
    | ``added_mass`` | str | ``"constant"`` | ``"constant"``: the paper's X_AM; ``"shape"``: X_AM follows the shell's volume, momentum form (docs/MODEL.md, section 5a) |
    | ``backend`` | str or None | ``None`` | the simulator backend by name (``softjet_env.sim.backends``): ``"mujoco"`` (one MuJoCo model, one vehicle), ``"batch"`` (``mujoco.batch``) or a registered one; None: ``"mujoco"`` here, ``"batch"`` in the vector env |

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


__all__ = ["DEFAULT_CRANK_SPEED_RANGE", "SoftJetEnv"]
