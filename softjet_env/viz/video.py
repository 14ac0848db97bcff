"""Headless video of a rollout (imageio; MP4 through imageio-ffmpeg, or GIF).

Every size and rate is checked before the environment is built or a file is opened, and the video
is written to a temporary file beside its final name and renamed when complete: a failed write
raises :class:`VideoError` and leaves no file behind.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..errors import ParameterError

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
    from ..atomic_files import check_output_file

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
                   width=640, height=480, fps=20, seed=0, env_kwargs=None) -> Path:
    """Render ``seconds`` of SoftJet-v0 at a constant crank speed (rad/s) or a policy to ``out``.

    ``policy``: the path of a SoftJet-v0 policy; one trained on another environment (SoftJet3D-v0)
    is refused before anything is built (the recorder renders SoftJet-v0 only)."""
    out = check_video_options(out, seconds=seconds, width=width, height=height, fps=fps)
    if policy is not None:
        from ..rl.policies import ENV_ID, policy_env_id

        env_id = policy_env_id(policy)
        if env_id != ENV_ID:
            raise ParameterError("policy", f"{Path(policy).stem} is a {env_id} policy; record renders"
                                 f" {ENV_ID} only (a {ENV_ID} policy, or no policy)")
    import gymnasium as gym

    kwargs = dict(prototype=prototype, render_mode="rgb_array", width=width, height=height)
    kwargs.update(env_kwargs or {})
    env = gym.make("SoftJet-v0", **kwargs)
    base = env.unwrapped
    model = None
    if policy is not None:
        from ..rl.policies import load_policy

        model = load_policy(policy)
    lo, hi = base.crank_speed_range
    if model is None:
        from ..limits import check_crank_speed

        check_crank_speed("crank_speed", crank_speed, base.physics_dt)
        if not lo <= crank_speed <= hi:
            raise ParameterError("crank_speed", f"must lie in the environment's crank_speed_range"
                                 f" [{lo:g}, {hi:g}] rad/s, got {crank_speed!r}")
    a_const = np.array([2.0 * (crank_speed - lo) / (hi - lo) - 1.0], dtype=np.float32)
    steps = int(round(seconds / base.control_dt))
    every = max(1, int(round(1.0 / (fps * base.control_dt))))
    obs, _ = env.reset(seed=seed)
    frames = [env.render()]
    for i in range(steps):
        action = model.predict(obs, deterministic=True)[0] if model is not None else a_const
        obs, _, term, trunc, _ = env.step(action)
        if (i + 1) % every == 0:
            frames.append(env.render())
        if term or trunc:
            break
    env.close()
    return write_frames(out, frames, 1.0 / (every * base.control_dt))


def write_frames(out, frames, rate: float) -> Path:
    """Encode RGB ``frames`` at ``rate`` frames per second to ``out`` (.gif or .mp4), atomically."""
    import imageio.v2 as imageio

    from ..atomic_files import atomic_write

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
