"""Headless video of a rollout (imageio; MP4 through imageio-ffmpeg, or GIF).

Every size and rate is checked before the environment is built or a file is opened, and the video
is written to a temporary file beside its final name and renamed when complete: a failed write
raises :class:`VideoError` and leaves no file behind.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import gymnasium as gym  # (the ids are registered on importing the package)
import numpy as np

from ..atomic_files import atomic_write, check_output_file
from ..errors import ParameterError
from ..limits import check_crank_speed
from ..rl.baselines import to_action
from ..rl.heading_controller import HeadingController
from ..rl.policies import ENV_ID, load_policy, policy_env_id, policy_env_kwargs
from ..rl.rollouts import check_env_id

#: Frame sizes (pixels) the recorder accepts: MuJoCo's offscreen buffer and the encoders handle
#: these; an H.264 MP4 needs even sizes.
MIN_FRAME, MAX_FRAME = 16, 4096
MAX_FPS = 240
MAX_SECONDS = 3600.0


class VideoError(RuntimeError):
    """The video could not be encoded or written (the message says why; no file is left)."""


def check_video_options(out, *, seconds, width, height, fps, key: str = "out") -> Path:
    """The output path, if every option is valid; a ParameterError naming the first bad one
    (``key`` names the output path: a .mp4 or .gif file that can be written)."""
    out = check_output_file(out, key=key, suffixes=(".mp4", ".gif"))
    if isinstance(seconds, bool) or not isinstance(seconds, (int, float)) or not (
            math.isfinite(seconds) and 0 < seconds <= MAX_SECONDS):
        raise ParameterError("seconds", f"must lie in (0, {MAX_SECONDS:g}] s, got {seconds!r}")
    for key, v in (("width", width), ("height", height)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not MIN_FRAME <= v <= MAX_FRAME:
            raise ParameterError(key, f"must be an integer in [{MIN_FRAME}, {MAX_FRAME}] pixels, got {v!r}")
        if out.suffix.lower() == ".mp4" and v % 2:
            raise ParameterError(key, f"an H.264 .mp4 needs an even {key}, got {v!r} pixels (or write a .gif)")
    if isinstance(fps, bool) or not isinstance(fps, (int, np.integer)) or not 1 <= fps <= MAX_FPS:
        raise ParameterError("fps", f"must be an integer in [1, {MAX_FPS}] frames per second, got {fps!r}")
    return out


def record_rollout(out, *, prototype="prototype3", seconds=6.0, crank_speed=7.65, policy=None,
                   width=640, height=480, fps=20, seed=0, env_kwargs=None, env_id: str | None = None) -> Path:
    """Render ``seconds`` of SoftJet-v0 or SoftJet3D-v0 at a constant crank speed (rad/s) or under a
    policy to ``out``.

    ``policy``: the path of a policy file; the video is of the environment it was trained on
    (``env_id``, if given, must be that one), under the options of its run information (its task
    and observation), updated by ``env_kwargs``. Without a policy, ``env_id`` (default SoftJet-v0)
    at ``crank_speed``; on SoftJet3D-v0 the library's heading controller steers the nozzle
    (:mod:`softjet_env.rl.heading_controller`) toward the task's goal, if it has one. SoftJet3D-v0's
    frames carry its markers (the jet, the waypoints)."""
    out = check_video_options(out, seconds=seconds, width=width, height=height, fps=fps)
    if env_id is not None:
        check_env_id(env_id)
    kwargs: dict[str, Any] = {}
    if policy is not None:
        trained = policy_env_id(policy)
        if env_id is not None and env_id != trained:
            raise ParameterError("env", f"{Path(policy).stem} is a {trained} policy, not a {env_id} one")
        env_id = trained
        kwargs.update(policy_env_kwargs(policy) or {})
    env_id = env_id or ENV_ID
    kwargs.update(env_kwargs or {})
    kwargs.update(prototype=prototype, render_mode="rgb_array", width=width, height=height)
    env = gym.make(env_id, **kwargs)
    base = env.unwrapped
    config = base.config
    lo, hi = config.crank_speed_range
    if policy is None:
        check_crank_speed("crank_speed", crank_speed, config.physics_dt)
        if not lo <= crank_speed <= hi:
            raise ParameterError("crank_speed", f"must lie in the environment's crank_speed_range"
                                 f" [{lo:g}, {hi:g}] rad/s, got {crank_speed!r}")
    a_const = to_action(crank_speed, (lo, hi))
    if policy is not None:
        model = load_policy(policy)
        controller = lambda obs: model.predict(obs, deterministic=True)[0]  # noqa: E731
    elif env_id == ENV_ID:
        controller = lambda obs: np.array([a_const], dtype=np.float32)  # noqa: E731
    else:
        controller = HeadingController.for_env(env, crank_action=a_const)
    frames, rate, _ = render_episode(env, controller, seconds=seconds, fps=fps, seed=seed)
    env.close()
    return write_frames(out, frames, rate)


def render_episode(env, controller, *, seconds: float, fps: int, seed: int = 0) -> tuple[list, float, dict]:
    """Step ``env`` (render_mode "rgb_array") from ``reset(seed)`` under ``controller(obs) -> action``
    for ``seconds`` or until the episode ends, rendering every k-th control step, k = round(1 /
    (fps control_dt)), and the last one: (frames, their rate (frames/s), the last step's info)."""
    dt = env.unwrapped.config.control_dt
    every = max(1, int(round(1.0 / (fps * dt))))
    obs, info = env.reset(seed=seed)
    frames = [env.render()]
    for i in range(int(round(seconds / dt))):
        obs, _, term, trunc, info = env.step(controller(obs))
        if (i + 1) % every == 0 or term or trunc:
            frames.append(env.render())
        if term or trunc:
            break
    return frames, 1.0 / (every * dt), info


def write_frames(out, frames, rate: float) -> Path:
    """Encode RGB ``frames`` at ``rate`` frames per second to ``out`` (.gif or .mp4), atomically."""
    import imageio.v2 as imageio

    out = Path(out)

    def write(tmp: Path) -> None:
        if out.suffix.lower() == ".gif":
            imageio.mimsave(tmp, frames, format="GIF", duration=1.0 / rate)
        else:
            imageio.mimsave(tmp, frames, format="FFMPEG", fps=rate, codec="libx264",
                            macro_block_size=1)
        if tmp.stat().st_size == 0:
            raise VideoError(f"the {out.suffix} writer produced an empty file")

    try:
        return atomic_write(out, write)
    except VideoError:
        raise
    except Exception as exc:  # the encoders raise OSError, RuntimeError, ValueError...
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise VideoError(f"cannot write {out}: {first}") from exc
