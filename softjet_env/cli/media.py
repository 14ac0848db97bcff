"""``softjet record``: a headless video of a rollout."""

from __future__ import annotations

import os

from ..resources import available
from . import add_command


def _cmd_record(args) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    from ..viz.video import record_rollout

    policy = None
    if args.policy:
        from ..rl.policies import resolve_policy  # one resolution for every command (shipped laws too)

        policy = resolve_policy(args.policy, key="--policy")
    path = record_rollout(
        args.out, prototype=args.prototype, seconds=args.seconds, crank_speed=args.crank_speed,
        policy=policy, width=args.width, height=args.height, fps=args.fps, seed=args.seed,
    )
    print(f"wrote {path}")
    return 0


def register_commands(sub) -> None:
    p = add_command(sub, "record", "render a headless rollout to MP4 or GIF", _cmd_record)
    p.add_argument("--prototype", default="prototype3", help="prototype name or TOML path")
    p.add_argument("--out", default="softjet.mp4", metavar="FILE", help="output .mp4 or .gif file")
    p.add_argument("--seconds", type=float, default=6.0, help="simulated time to record (s)")
    p.add_argument("--crank-speed", type=float, default=7.65, metavar="RAD_S",
                   help="constant crank speed (rad/s), unless --policy drives the crank")
    p.add_argument("--policy", metavar="ZIP",
                   help="a shipped SoftJet-v0 policy by name (" + ", ".join(available("policy")) + ") or an SB3"
                   " model zip; SoftJet3D-v0 policies are refused (record renders SoftJet-v0 only)")
    p.add_argument("--width", type=int, default=640, help="frame width (pixels)")
    p.add_argument("--height", type=int, default=480, help="frame height (pixels)")
    p.add_argument("--fps", type=int, default=20, help="frames per second of the video")
    p.add_argument("--seed", type=int, default=0, help="environment seed of the episode")
