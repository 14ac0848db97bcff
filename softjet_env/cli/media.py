"""``softjet record``: a headless video of a rollout."""

from __future__ import annotations

from ..resources import available
from ..rl.policies import resolve_policy, shipped_laws
from ..rl.rollouts import ENV_IDS
from ..viz.video import record_rollout
from . import add_command


def _cmd_record(args) -> int:
    policy = None
    if args.policy:  # one resolution for every command (shipped laws too)
        policy = resolve_policy(args.policy, key="--policy")
    path = record_rollout(
        args.out, prototype=args.prototype, seconds=args.seconds, crank_speed=args.crank_speed,
        policy=policy, width=args.width, height=args.height, fps=args.fps, seed=args.seed, env_id=args.env,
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
    p.add_argument("--env", choices=ENV_IDS,
                   help="environment (default: the policy's, else SoftJet-v0); on SoftJet3D-v0 without a policy"
                   " the heading controller steers at --crank-speed")
    p.add_argument("--policy", metavar="NAME|FILE",
                   help="a shipped policy or law by name (" + ", ".join(available("policy") + shipped_laws())
                   + "), an SB3 model zip, a numpy policy .npz or an optimized law .json; the video is of its"
                   " environment and task")
    p.add_argument("--width", type=int, default=640, help="frame width (pixels)")
    p.add_argument("--height", type=int, default=480, help="frame height (pixels)")
    p.add_argument("--fps", type=int, default=20, help="frames per second of the video")
    p.add_argument("--seed", type=int, default=0, help="environment seed of the episode")
