"""A small, slow, time-stepped model of the crank, cable and shell (paper eqs 6-8), for tests only.

Written from docs/MODEL.md section 3, not from softjet_env/physics/actuator.py, and sharing no code
with it: no mode machine and no event solver. Every fixed step h (default 1e-4 s):

* motor: d omega_m/dt = (omega_cmd - omega_m) / T, advanced by its exact exponential over the step
  (T = 0: omega_m = omega_cmd); the motor angle increment over the step by the trapezoid rule;
* crank angle alpha in [0, 2 pi): turns at C_tau omega_m while the cable is taut in the first
  half-turn (loaded), at omega_m otherwise;
* the crank asks for eps_c = eps_top sin(alpha / 2) with eps_top = 2 C_s l (eqs 6-7), the shell
  re-inflates along eps_free(t) = max(eps_r - V_e (t - t_r)^2, 0) from the release anchor
  (eps_r, t_r) = (eps_top, time the crank passed alpha = pi), and eps = max(eps_c, eps_free);
* the cable is taut when eps_c >= eps_free; a pulse is counted at alpha = pi; idle time is the time
  spent in the first half-turn with a slack cable.

The step is split where alpha reaches pi or 2 pi (alpha is linear in the motor angle within a
step) and where the cable tightens (linear interpolation of eps_c - eps_free across the step),
so that the crank speed's jumps do not leave an O(h) phase error per revolution.

The paper's alternative readings (docs/MODEL.md, section 3a), from the same text:

* ``ratchet``: the cable engages only at a revolution's start (alpha = 0) with the shell fully
  refilled (eps_free = 0); a revolution that starts unrefilled is turned freely to 2 pi with
  eps = eps_free, all of it idle time;
* ``held=False`` (``refill="free"``): in the release half-turn eps = eps_free;
* ``speed_drop`` d: the loaded crank turns at max(omega_m - d, 0) (its angle over a step by the
  trapezoid rule) instead of C_tau omega_m.
"""

from __future__ import annotations

import math

PI = math.pi
TWO_PI = 2.0 * math.pi


def simulate(*, eps_top: float, v_e: float, c_tau: float, omega_command, duration: float,
             sample_dt: float, motor_time_constant: float = 0.0, h: float = 1e-4,
             alpha0: float = 0.0, control_dt: float = 0.05, ratchet: bool = False,
             held: bool = True, speed_drop: float | None = None) -> dict:
    """Run from an unstrained shell and a motor at rest; eps sampled at (k + 1/2) sample_dt.

    ``omega_command`` (rad/s) is a constant or a sequence, one command per ``control_dt``.
    Returns ``eps`` (list, m), ``pulses`` (int) and ``idle_time`` (s) at ``duration``.
    ``sample_dt`` must be an even multiple of h so that the sample times fall on step ends.
    """
    per_sample = round(sample_dt / h)
    if per_sample % 2 or abs(per_sample * h - sample_dt) > 1e-9 * sample_dt:
        raise ValueError("sample_dt must be an even multiple of h")
    per_control = round(control_dt / h)
    commands = [float(omega_command)] if isinstance(omega_command, (int, float)) else list(omega_command)
    n_steps = round(duration / h)
    T = motor_time_constant
    decay = math.exp(-h / T) if T > 0.0 else 0.0
    w = 0.0 if T > 0.0 else commands[0]
    alpha = alpha0
    t = 0.0
    t_r, eps_r = -1e9, 0.0  # no release yet: eps_free = 0
    pulses = 0
    idle = 0.0

    def eps_free(time):
        s = time - t_r
        return max(eps_r - v_e * s * s, 0.0)

    def eps_c(a):
        return eps_top * math.sin(0.5 * min(a, TWO_PI))

    engaged = True  # (ratchet) this revolution's cable engages

    def loaded_angle(w0, w1):  # loaded crank angle over the step
        if speed_drop is None:
            return c_tau * 0.5 * (w0 + w1) * h
        return 0.5 * (max(w0 - speed_drop, 0.0) + max(w1 - speed_drop, 0.0)) * h

    samples = []
    for step in range(1, n_steps + 1):
        w_cmd = commands[min((step - 1) // per_control, len(commands) - 1)]
        w_next = w_cmd + (w - w_cmd) * decay if T > 0.0 else w_cmd
        dphi = 0.5 * (w + w_next) * h  # motor angle over the step
        dpsi = loaded_angle(w, w_next)
        rem = 1.0  # fraction of the step still to walk
        t_step0 = t
        while rem > 0.0:
            t_now = t_step0 + (1.0 - rem) * h
            if ratchet and not engaged:  # a free revolution
                a1 = alpha + dphi * rem
                if a1 < TWO_PI:
                    idle += rem * h
                    alpha, rem = a1, 0.0
                else:
                    f = (TWO_PI - alpha) / dphi
                    idle += f * h
                    alpha, rem = 0.0, rem - f
                    engaged = eps_free(t_step0 + (1.0 - rem) * h) <= 0.0
            elif alpha < PI:
                g0 = 0.0 if ratchet else eps_c(alpha) - eps_free(t_now)
                if g0 >= 0.0:  # taut: loaded
                    a1 = alpha + dpsi * rem
                    if a1 < PI:
                        alpha, rem = a1, 0.0
                    else:
                        f = (PI - alpha) / dpsi
                        alpha, rem = PI, rem - f
                        pulses += 1
                        t_r, eps_r = t_step0 + (1.0 - rem) * h, eps_top
                else:  # slack: the crank turns freely, the shell follows its own law
                    a1 = alpha + dphi * rem
                    g1 = eps_c(min(a1, PI)) - eps_free(t_step0 + h)
                    if g1 < 0.0:
                        idle += rem * h
                        alpha, rem = a1, 0.0
                    else:
                        f = rem * g0 / (g0 - g1)  # where the cable tightens
                        idle += f * h
                        alpha += dphi * f
                        rem -= f
                        if alpha >= PI:  # cannot stay slack past pi: eps_c(pi) = eps_top
                            alpha = PI - 1e-15
            else:  # release half-turn at the free speed
                a1 = alpha + dphi * rem
                if a1 < TWO_PI:
                    alpha, rem = a1, 0.0
                else:
                    f = (TWO_PI - alpha) / dphi
                    alpha, rem = 0.0, rem - f
                    if ratchet:
                        engaged = eps_free(t_step0 + (1.0 - rem) * h) <= 0.0
        w = w_next
        t = step * h
        if step % per_sample == per_sample // 2:
            free = (ratchet and not engaged) or (not held and alpha >= PI)
            samples.append(eps_free(t) if free else max(eps_c(alpha), eps_free(t)))
    return {"eps": samples, "pulses": pulses, "idle_time": idle}
