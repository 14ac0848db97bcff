"""Where PPO training time goes: the environment against the learner (issue 14).

Runs the shipped PPO cruise configuration (train/configs/ppo_cruise.yaml, through
softjet_env.rl.training: the same SoftJetVecEnv -> VecMonitor -> VecNormalize chain, hyperparameters
and single torch thread as ``softjet train``) for a fixed number of steps, and splits the wall time:

* environment: every ``reset`` and ``step`` of the outermost VecEnv, i.e. the batched simulator,
  observations and rewards (``core``) plus SB3's VecMonitor and VecNormalize (``wrappers``);
* learner, rollout: rollout collection minus the environment's time in it (policy forward passes,
  the rollout buffer, callbacks);
* learner, updates: PPO's gradient updates (``model.train``);
* other: setup, the first reset, logging.

Baseline in the same process: raw ``mujoco.batch`` stepping the same hull, N = n_envs, for the
same number of physics steps (``frame_skip`` substeps per call), i.e. the physics floor of the
environment's share. Prints a table; writes JSON only with ``--out FILE``. Nothing is saved.

    python eval/bench_training.py [--steps 20000] [--config ppo_cruise] [--out FILE]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import mujoco

import softjet_env
from softjet_env.atomic_files import atomic_write_json


class _Clock:
    """Accumulated seconds of the wrapped calls."""

    def __init__(self):
        self.total = 0.0
        self.calls = 0

    def wrap(self, fn):
        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                self.total += time.perf_counter() - t0
                self.calls += 1
        return timed


def _time_env(venv, clock: _Clock) -> None:
    """Route the VecEnv's reset/step_async/step_wait through ``clock`` (instance attributes: the
    wrappers above call ``self.venv.step_wait()`` and so meet the timed version)."""
    for name in ("reset", "step_async", "step_wait"):
        setattr(venv, name, clock.wrap(getattr(venv, name)))


def raw_physics_seconds(prototype: str, n: int, control_steps: int, frame_skip: int) -> float:
    """Seconds raw mujoco.batch takes for ``control_steps`` calls of ``frame_skip`` substeps, N = n."""
    from mujoco.batch import Batch

    from softjet_env.sim.mjcf import hull_only_model

    model, _ = hull_only_model(softjet_env.load_prototype(prototype))
    b = Batch(model, n, nthread=os.cpu_count() or 1)
    b.bind("qfrc_applied")[:, 0] = 0.05
    b.step(nstep=frame_skip)
    t0 = time.perf_counter()
    for _ in range(control_steps):
        b.step(nstep=frame_skip)
    return time.perf_counter() - t0


def run(config: str = "ppo_cruise", steps: int = 20_000, seed: int = 0, n_envs: int | None = None) -> dict:
    """Train ``steps`` steps (rounded up to whole rollouts) of ``config`` and time its parts (s)."""
    import torch
    from stable_baselines3.common.callbacks import BaseCallback

    from softjet_env.rl import training as tr
    from softjet_env.rl.sb3_vec_env import SoftJetVecEnv

    torch.set_num_threads(1)  # as train(): more threads fight the MuJoCo batch for the cores
    path = tr.resolve_config(config)
    algo = tr.algo_from_config_path(path)
    hp = tr.parse_hyperparams(tr.load_config(path))
    nenv = int(n_envs) if n_envs is not None else hp["n_envs"]
    unit = tr.rollout_unit(algo, hp["algo_kwargs"], nenv)
    total_steps = tr.steps_trained(int(steps), 0, unit)
    ekw = dict(hp["env_kwargs"])
    tr.check_env_kwargs(ekw)
    venv = tr.make_training_env(nenv, ekw, seed=seed, normalize=hp["normalize"],
                                normalize_kwargs=hp["normalize_kwargs"],
                                gamma=hp["algo_kwargs"].get("gamma", 0.99))
    inner = venv
    while not isinstance(inner, SoftJetVecEnv):
        inner = inner.venv
    env_clock, core_clock, train_clock = _Clock(), _Clock(), _Clock()
    _time_env(inner, core_clock)
    _time_env(venv, env_clock)

    class Rollouts(BaseCallback):
        def __init__(self):
            super().__init__()
            self.seconds = 0.0
            self.env_seconds = 0.0
            self._t0 = self._e0 = 0.0

        def _on_rollout_start(self) -> None:
            self._t0, self._e0 = time.perf_counter(), env_clock.total

        def _on_rollout_end(self) -> None:
            self.seconds += time.perf_counter() - self._t0
            self.env_seconds += env_clock.total - self._e0

        def _on_step(self) -> bool:
            return True

    model = tr.make_model(algo, hp, venv, seed=seed)
    model.train = train_clock.wrap(model.train)
    model.set_logger(tr.logger_without_folder(0))  # SB3's default leaves an empty SB3-<date> folder in /tmp
    rollouts = Rollouts()
    t0 = time.perf_counter()
    model.learn(total_timesteps=total_steps, callback=rollouts, progress_bar=False)
    wall = time.perf_counter() - t0
    venv.close()
    core = inner.core
    control_steps = int(model.num_timesteps) // nenv
    raw = raw_physics_seconds(core.prototype.name, nenv, control_steps, core.frame_skip)
    env = env_clock.total
    parts = {
        "environment": env,
        "environment_core": core_clock.total,
        "environment_wrappers": env - core_clock.total,
        "learner_rollout": rollouts.seconds - rollouts.env_seconds,
        "learner_updates": train_clock.total,
        "other": wall - rollouts.seconds - train_clock.total - (env - rollouts.env_seconds),
    }
    return {
        "config": str(path), "algo": algo, "n_envs": nenv, "steps_requested": int(steps),
        "steps_trained": int(model.num_timesteps), "rollouts": train_clock.calls,
        "physics_steps_per_vehicle_step": core.frame_skip, "wall_time_s": wall,
        "seconds": parts, "share_of_wall": {k: v / wall for k, v in parts.items()},
        "raw_mujoco_batch_s": raw, "raw_mujoco_batch_share_of_wall": raw / wall,
        "environment_over_raw_physics": env / raw,
        "env_steps_per_s": int(model.num_timesteps) / wall,
        "machine": platform.machine(), "cpus": os.cpu_count(), "mujoco": mujoco.__version__,
        "softjet_env": softjet_env.__version__,
    }


def print_table(r: dict) -> None:
    print(f"{r['algo'].upper()} {os.path.basename(r['config'])}: {r['steps_trained']} steps"
          f" ({r['rollouts']} rollouts of {r['n_envs']} vehicles), wall {r['wall_time_s']:.2f} s,"
          f" {r['env_steps_per_s']:.0f} env steps/s")
    print(f"{'part':<34}{'seconds':>10}{'share':>9}")
    labels = {
        "environment": "environment (step + reset)",
        "environment_core": "  simulator core",
        "environment_wrappers": "  VecMonitor + VecNormalize",
        "learner_rollout": "learner: rollout minus env",
        "learner_updates": "learner: gradient updates",
        "other": "other (setup, first reset, logs)",
    }
    for key, label in labels.items():
        print(f"{label:<34}{r['seconds'][key]:>10.3f}{100 * r['share_of_wall'][key]:>8.1f}%")
    print(f"{'baseline: raw mujoco.batch':<34}{r['raw_mujoco_batch_s']:>10.3f}"
          f"{100 * r['raw_mujoco_batch_share_of_wall']:>8.1f}%   (same physics steps, N = {r['n_envs']})")
    print(f"environment / raw physics = {r['environment_over_raw_physics']:.2f}")


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--steps", type=int, default=20_000,
                    help="environment steps to train (rounded up to whole rollouts)")
    ap.add_argument("--config", default="ppo_cruise", help="a shipped config's name or a path")
    ap.add_argument("--n-envs", type=int, default=None, help="vehicles (default: the config's)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=1, help="runs; the one of least wall time is reported")
    ap.add_argument("--out", "--json", dest="out", metavar="FILE",
                    help="also write the result to this JSON file (default: print only)")
    args = ap.parse_args(argv)
    if args.steps < 1:
        ap.error(f"--steps must be >= 1, got {args.steps}")
    runs = [run(args.config, args.steps, args.seed, args.n_envs) for _ in range(max(1, args.repeats))]
    best = min(runs, key=lambda r: r["wall_time_s"])
    best["wall_times_s"] = [r["wall_time_s"] for r in runs]
    print_table(best)
    if args.out:
        atomic_write_json(args.out, best)
        print(f"wrote {args.out}")
    return best


if __name__ == "__main__":
    main()
