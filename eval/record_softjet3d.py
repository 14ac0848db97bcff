"""Headless video of a SoftJet3D-v0 waypoint episode steered by the library's heading controller.

The vehicle (default prototype1, seed 0) swims to its three goals under
:class:`softjet_env.rl.heading_controller.HeadingController`; the ``chase`` camera follows it; the
goals are spheres (current one green, the reach radius translucent) and an arrow shows the jet
leaving the nozzle. Writes only ``--out`` (GIF or MP4), and prints the episode's summary.

    python eval/record_softjet3d.py --out docs/media/softjet3d_waypoint.gif

(from a checkout whose package is not the installed one: ``PYTHONPATH=. python eval/...``).
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import softjet_env  # noqa: F401  (registers SoftJet3D-v0)
from softjet_env.rl.heading_controller import HeadingController
from softjet_env.viz.video import check_video_options, render_episode, write_frames


def record(out, *, prototype="prototype1", seed=0, width=256, height=192, fps=10, seconds=40.0,
           camera="chase") -> dict:
    """Record one waypoint episode to ``out``; return its summary (goals reached, time)."""
    out = check_video_options(out, seconds=seconds, width=width, height=height, fps=fps)
    env = gym.make("SoftJet3D-v0", prototype=prototype, task="waypoint", render_mode="rgb_array",
                   width=width, height=height, camera_name=camera, episode_seconds=seconds)
    frames, rate, info = render_episode(env, HeadingController.for_env(env), seconds=seconds, fps=fps, seed=seed)
    env.close()
    frames.extend([frames[-1]] * int(round(rate)))  # hold the last frame for a second
    write_frames(out, frames, rate)
    return {"out": str(out), "frames": len(frames), "time_s": float(info["time"]),
            "waypoints_reached": int(info["waypoints_reached"]), "final_position_m": np.round(info["position"], 3).tolist(),
            "bytes": out.stat().st_size}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="the video file to write (.gif or .mp4)")
    ap.add_argument("--prototype", default="prototype1")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--width", type=int, default=256)
    ap.add_argument("--height", type=int, default=192)
    ap.add_argument("--fps", type=int, default=10)
    ap.add_argument("--camera", default="chase")
    args = ap.parse_args()
    summary = record(args.out, prototype=args.prototype, seed=args.seed, width=args.width, height=args.height,
                     fps=args.fps, camera=args.camera)
    print(summary)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
