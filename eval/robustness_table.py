"""Issue 28 item 6, the robustness table of docs/TRAINING.md: a PPO policy trained on the nominal
vehicle with ideal sensors against one trained with realism (sensor noise and biases, delays,
on SoftJet3D-v0 a current) and randomization (the shipped ``robust`` file: coefficients, sensor
noise scale, delays, current statistics per episode), both evaluated on the nominal vehicle with
ideal sensors and on held-out randomized vehicles with the realism file's sensors (evaluation
seeds disjoint from the training seeds).

The two policies see the same observation layout (the task's entries, then the same readings):
"ideal sensors" is the realism file with every noise and bias set to 0, no delay and still
water (the encoder's quantization stays). The budgets are small (tens of thousands of steps, a
few minutes each on 2 shared cores): the table says how a short run degrades, not what a full
training run reaches.

    python eval/robustness_table.py --out /tmp/robust                      # cruise, SoftJet-v0
    python eval/robustness_table.py --env SoftJet3D-v0 --task heading --out /tmp/robust3d

Prints Markdown; ``--out DIR`` holds the runs, the table and ``robustness.json``.
"""

from __future__ import annotations

import argparse
import time
import tomllib
from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode

import softjet_env  # noqa: F401  (registers the environments)
from softjet_env import resources
from softjet_env.atomic_files import atomic_write_json, atomic_write_text, check_output_dir
from softjet_env.rl import training
from softjet_env.rl.policies import load_policy

REALISM_FILE = {"SoftJet-v0": "surge", "SoftJet3D-v0": "default"}

CONFIG = """\
{env_id}:
  n_timesteps: {steps}
  policy: 'MlpPolicy'
  n_envs: 8
  normalize: "dict(norm_obs=True, norm_reward=True)"
  n_steps: 128
  batch_size: 256
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  clip_range: 0.2
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-0.5)"
"""


def ideal_sensors(name: str) -> dict:
    """The realism file ``name`` with every noise and bias 0, no delay, still water."""
    with open(resources.resolve("realism", name), "rb") as f:
        data = tomllib.load(f)
    for table, rows in data.items():
        if table in ("delays", "current"):
            continue
        for key in list(rows):
            if "noise" in key or "bias" in key:
                rows[key] = 0.0
    data["delays"] = {"actuation_steps": 0, "actuation_lag_s": 0.0, "sensing_steps": 0, "sensing_lag_s": 0.0}
    data.setdefault("current", {})["enabled"] = False
    return data


def evaluate(policy, env_id: str, env_kwargs: dict, episodes: int, seed: int) -> dict:
    """Mean and spread of the episode return, and the mean distance swum along x, of
    ``policy`` (None: constant full crank) over ``episodes`` vehicles seeded seed, seed + 1, ..."""
    env = gym.make_vec(env_id, num_envs=episodes, vectorization_mode="vector_entry_point",
                       autoreset_mode=AutoresetMode.DISABLED, **env_kwargs)
    obs, info = env.reset(seed=seed)
    total = np.zeros(episodes)
    alive = np.ones(episodes, dtype=bool)
    distance = np.zeros(episodes)
    while alive.any():
        if policy is None:
            act = np.zeros((episodes, *env.single_action_space.shape))
            act[:, 0] = 1.0
        else:
            act, _ = policy.predict(obs, deterministic=True)
        obs, r, term, trunc, info = env.step(act)
        total += np.where(alive, r, 0.0)
        x = info["x_position"] if "x_position" in info else info["position"][:, 0]
        distance = np.where(alive, x, distance)
        alive &= ~(term | trunc)
    env.close()
    return {"return_mean": float(total.mean()), "return_std": float(total.std()),
            "distance_mean_m": float(distance.mean())}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", default="SoftJet-v0", choices=sorted(REALISM_FILE))
    ap.add_argument("--task", default="cruise")
    ap.add_argument("--timesteps", type=int, default=40_000)
    ap.add_argument("--episode-seconds", type=float, default=10.0)
    ap.add_argument("--episodes", type=int, default=32)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    out = check_output_dir(args.out)
    name = REALISM_FILE[args.env]
    base = {"task": args.task, "episode_seconds": args.episode_seconds}
    ideal = {**base, "realism": ideal_sensors(name)}
    robust = {**base, "realism": name, "domain_randomization": "robust"}
    cfg = out / f"ppo_{args.task}.yaml"
    atomic_write_text(cfg, CONFIG.format(env_id=args.env, steps=args.timesteps))
    runs, rows = {}, []
    for label, kw in (("nominal, ideal sensors", ideal), ("realism + randomization", robust)):
        t0 = time.perf_counter()
        summary = training.train(cfg, out=out / label.split(",")[0].split(" ")[0], seed=args.seed,
                                 progress_bar=False, tensorboard=False, env_kwargs=kw, env_id=args.env)
        runs[label] = {"model": summary["model"], "train_s": time.perf_counter() - t0,
                       "timesteps": summary["num_timesteps"]}
    conditions = {"nominal vehicle, ideal sensors": (ideal, 50_000),
                  "held-out randomized vehicles, sensors": (robust, 100_000)}
    policies = {label: load_policy(r["model"]) for label, r in runs.items()}
    if args.task in ("cruise", "efficient_cruise"):  # a reference: the crank at full speed throughout
        policies["constant full crank"] = None
    for plabel, pol in policies.items():
        row = {"policy": plabel}
        for clabel, (kw, seed) in conditions.items():
            row[clabel] = evaluate(pol, args.env, kw, args.episodes, seed)
        rows.append(row)
    lines = [f"{args.env}, task {args.task}: PPO {args.timesteps} steps per policy (seed {args.seed}),"
             f" {args.episodes} evaluation episodes of {args.episode_seconds:g} s per condition",
             "", "| policy | " + " | ".join(f"{c}: return (distance along x)" for c in conditions) + " |",
             "|---" * (1 + len(conditions)) + "|"]
    for row in rows:
        cells = []
        for c in conditions:
            m = row[c]
            cell = f"{m['return_mean']:.3f} +- {m['return_std']:.3f}"
            cell += f" ({m['distance_mean_m']:.2f} m)"
            cells.append(cell)
        lines.append(f"| {row['policy']} | " + " | ".join(cells) + " |")
    lines += ["", "training wall time: " + ", ".join(f"{k} {v['train_s']:.0f} s" for k, v in runs.items())]
    table = "\n".join(lines)
    atomic_write_json(out / "robustness.json", {"args": {k: str(v) for k, v in vars(args).items()},
                                                 "runs": runs, "rows": rows})
    atomic_write_text(out / "robustness.md", table + "\n")
    print(table)


if __name__ == "__main__":
    main()
