"""The controllers table of docs/TRAINING.md (issue 16, item 5): trained policies against their yardsticks.

For each row of a manifest (YAML or JSON) it measures, on the same vehicles:

* the policy's return on the nominal vehicle and on ``--vehicles`` held-out domain-randomized
  vehicles (seeds 10000 + i, never used in training or in model selection), for each training
  seed's policy: mean over the vehicles, then mean and spread over the training seeds;
* the yardsticks under the same conditions: for SoftJet-v0 the best constant crank speed and the
  best two-speed schedule (chosen on validation seeds 20000 + i, then scored on the held-out ones),
  and an optimized law (``softjet optimize`` JSON) if the row names one; for SoftJet3D-v0 the
  library's heading controller;
* transfer: the same numbers on the other prototypes (``--prototypes``), the yardsticks re-chosen
  on each;
* training time and steps, from each policy's run information.

Return = the sum of the task's rewards over one episode under the environment's defaults (so a
policy trained with another command-change cost is scored like every other controller). Writes
``<out>/<name>.json``, ``<name>.md`` (the table) and ``<name>.png`` atomically; without ``--out``
it prints the table and writes nothing.

    python eval/controllers_table.py --manifest eval/controllers.yaml --out eval/results --name controllers

Manifest::

    rows:
      - task: efficient_cruise            # env_id defaults to SoftJet-v0
        label: PPO, residual on the optimized law
        policies: [runs/ecr_s0/best_model.zip, runs/ecr_s1/best_model.zip]
        optimized: assets/policies/optimized_efficient_cruise.json
      - task: waypoint
        env_id: SoftJet3D-v0
        label: PPO, residual on the heading controller
        policies: [runs/wp_s0/best_model.zip]
        env_kwargs: {waypoint_time_cost: 10.0}   # task options for policy and yardsticks alike
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

HELD_OUT = 10_000
VALIDATION = 20_000
ENV_3D = "SoftJet3D-v0"


def _seeds(base: int, n: int) -> list[int]:
    return [base + i for i in range(n)]


def _policy_returns(policy, env_id: str, env_kwargs: dict, seeds: list[int]) -> np.ndarray:
    from softjet_env.rl.returns import episode_returns

    return episode_returns(policy, len(seeds), env_id=env_id, env_kwargs=env_kwargs, seeds=seeds)["return"]


def _heading_controller(env_kwargs: dict):
    import gymnasium as gym

    from softjet_env.rl.heading_controller import HeadingController

    env = gym.make(ENV_3D, **env_kwargs)
    try:
        return HeadingController.for_env(env)
    finally:
        env.close()


_YARDSTICKS: dict = {}


def _one_dof(env_kwargs: dict, policies: list, optimized, optimized_path: str | None, held_out: list[int],
             validation: list[int], grid: int, two_grid: int) -> tuple[list[dict], dict]:
    """Policies and yardsticks on SoftJet-v0: the open-loop grids on the validation seeds choose the best
    constant and two-speed schedules, then every controller runs on the held-out seeds in one batch. The
    yardsticks of one condition are measured once and reused by every row of the same task."""
    from softjet_env.rl.baselines import (
        ConstantSchedule,
        PolicyController,
        TwoSpeedSchedule,
        constant_speeds,
        two_speed_grid,
    )
    from softjet_env.rl.rollouts import episode_spec, rollout_stacked

    key = (json.dumps(env_kwargs, sort_keys=True), len(held_out), optimized_path)
    rng = episode_spec(env_kwargs).crank_speed_range
    nh = len(held_out)
    parts = [PolicyController(p, nh) for p in policies]
    if key not in _YARDSTICKS:
        nv = len(validation)
        speeds = constant_speeds(grid, rng)
        _, taut, slack = two_speed_grid(two_grid, rng)
        const, two = rollout_stacked(
            [ConstantSchedule(np.repeat(speeds, nv), rng),
             TwoSpeedSchedule(np.repeat(taut, nv), np.repeat(slack, nv), rng)],
            seeds=validation * (speeds.size + taut.size), env_kwargs=env_kwargs, record=False)
        best_c = float(speeds[int(np.argmax(const["episode_return"].reshape(speeds.size, nv).mean(axis=1)))])
        k = int(np.argmax(two["episode_return"].reshape(taut.size, nv).mean(axis=1)))
        best_t, best_s = float(taut[k]), float(slack[k])
        yard_parts = [ConstantSchedule(np.full(nh, best_c), rng),
                      TwoSpeedSchedule(np.full(nh, best_t), np.full(nh, best_s), rng)]
        if optimized is not None:
            yard_parts.append(PolicyController(optimized, nh))
        res = rollout_stacked(yard_parts + parts, seeds=held_out * (len(yard_parts) + len(parts)),
                              env_kwargs=env_kwargs, record=False)
        yard = {"constant": {"describe": f"{best_c:.2f} rad/s", **_stats(res[0]["episode_return"])},
                "two_speed": {"describe": f"{best_t:.2f} taut / {best_s:.2f} slack rad/s",
                              **_stats(res[1]["episode_return"])}}
        if optimized is not None:
            yard["optimized"] = _stats(res[2]["episode_return"])
        _YARDSTICKS[key] = yard
        return [_stats(r["episode_return"]) for r in res[len(yard_parts):]], yard
    res = rollout_stacked(parts, seeds=held_out * len(parts), env_kwargs=env_kwargs, record=False)
    return [_stats(r["episode_return"]) for r in res], _YARDSTICKS[key]


def _stats(r) -> dict:
    from softjet_env.rl.returns import summary

    if not np.all(np.isfinite(r)):
        raise RuntimeError("a non-finite return")
    return summary(r)


def _run_info(policy_path: str) -> dict:
    """Seed, steps and wall time of the run that trained a policy (its run folder's run_info.json)."""
    from softjet_env.rl.policies import run_info_path_for

    p = Path(policy_path)
    f = p.parent / "run_info.json" if (p.parent / "run_info.json").is_file() else run_info_path_for(p)
    if f is None:
        return {}
    info = json.loads(Path(f).read_text(encoding="utf-8"))
    return {k: info.get(k) for k in ("seed", "num_timesteps", "wall_time_s", "config", "algo") if k in info}


def measure_row(row: dict, *, vehicles: int, validation: int, prototypes: list[str], grid: int, two_grid: int,
                transfer_vehicles: int | None = None, nominal_vehicles: int | None = None, progress=None) -> dict:
    from softjet_env.rl.policies import load_policy

    env_id = row.get("env_id", "SoftJet-v0")
    task = row["task"]
    val = _seeds(VALIDATION, validation)
    policies = [load_policy(p) for p in row["policies"]]
    optimized_path = str(Path(row["optimized"]).resolve()) if row.get("optimized") else None
    optimized = load_policy(optimized_path) if optimized_path else None
    result = {"task": task, "env_id": env_id, "label": row.get("label", ""), "policies": list(row["policies"]),
              "env_kwargs": dict(row.get("env_kwargs", {})),
              "training": [_run_info(p) for p in row["policies"]], "conditions": {}}
    conditions = [("nominal", row.get("prototype", "prototype3"), False),
                  ("randomized", row.get("prototype", "prototype3"), True)]
    conditions += [(f"nominal_{p}", p, False) for p in prototypes]
    for name, proto, dr in conditions:
        # the row's own task options (e.g. waypoint_time_cost) for policy and yardsticks alike
        kw = {**row.get("env_kwargs", {}), "task": task, "prototype": proto, "domain_randomization": dr}
        n_veh = {"nominal": nominal_vehicles or vehicles, "randomized": vehicles}.get(name, transfer_vehicles or vehicles)
        held_out = _seeds(HELD_OUT, n_veh)
        if env_id == ENV_3D:
            per_seed = [_stats(_policy_returns(pol, env_id, kw, held_out)) for pol in policies]
            key = ("3d", json.dumps(kw, sort_keys=True), len(held_out))
            if key not in _YARDSTICKS:  # shared by the rows of a task
                _YARDSTICKS[key] = {"heading_controller": _stats(
                    _policy_returns(_heading_controller(kw), env_id, kw, held_out))}
            yard = _YARDSTICKS[key]
        else:
            per_seed, yard = _one_dof(kw, policies, optimized, optimized_path, held_out, val, grid, two_grid)
        means = np.array([s["mean"] for s in per_seed])
        cond = {"prototype": proto, "domain_randomization": dr, "policy_per_seed": per_seed,
                "policy": {"mean": float(means.mean()), "std_over_seeds": float(means.std()),
                           "min_over_seeds": float(means.min()), "max_over_seeds": float(means.max()),
                           "std_over_vehicles": float(np.mean([s["std"] for s in per_seed])),
                           "seeds": len(per_seed)},
                "yardsticks": yard}
        best = max(cond["yardsticks"].items(), key=lambda kv: kv[1]["mean"])
        cond["best_yardstick"] = best[0]
        cond["ratio_to_best_yardstick"] = (cond["policy"]["mean"] / best[1]["mean"]
                                           if best[1]["mean"] > 0 else None)
        result["conditions"][name] = cond
        if progress is not None:
            progress.update(1)
    return result


def _fmt(s: dict) -> str:
    return f"{s['mean']:.1f} +- {s['std']:.1f}"


def table_markdown(results: list[dict]) -> str:
    lines = ["| Task | Policy | Seeds | Nominal: policy (spread over seeds) | Nominal: yardsticks | "
             "Randomized: policy (spread over vehicles) | Randomized: best yardstick | Ratio nominal / randomized | "
             "Training (steps, wall) |", "|" + "---|" * 9]
    for r in results:
        nom, ran = r["conditions"]["nominal"], r["conditions"]["randomized"]
        yard = "; ".join(f"{k} {v['mean']:.1f}" + (f" ({v['describe']})" if "describe" in v else "")
                         for k, v in nom["yardsticks"].items())
        by = ran["yardsticks"][ran["best_yardstick"]]
        tr = [t for t in r["training"] if t.get("wall_time_s")]
        train = (f"{np.mean([t['num_timesteps'] for t in tr]):,.0f}, {np.mean([t['wall_time_s'] for t in tr]) / 60:.1f} min"
                 if tr else "-")
        p, q = nom["policy"], ran["policy"]
        ratios = "/".join("-" if c["ratio_to_best_yardstick"] is None else f"{c['ratio_to_best_yardstick']:.3f}"
                          for c in (nom, ran))
        opts = "".join(f", {k} {v}" for k, v in r.get("env_kwargs", {}).items())
        lines.append(
            f"| {r['task']} ({r['env_id']}{opts}) | {r['label']} | {p['seeds']} | {p['mean']:.1f} "
            f"(+- {p['std_over_seeds']:.1f}; {p['min_over_seeds']:.1f}-{p['max_over_seeds']:.1f}) | {yard} | "
            f"{q['mean']:.1f} +- {q['std_over_vehicles']:.1f} | {ran['best_yardstick']} {_fmt(by)} | {ratios} | {train} |")
    transfer = [(r, k, c) for r in results for k, c in r["conditions"].items() if k.startswith("nominal_")]
    if transfer:
        lines += ["", "| Task | Policy | Prototype | Policy | Best yardstick there | Ratio |", "|" + "---|" * 6]
        for r, _k, c in transfer:
            by = c["yardsticks"][c["best_yardstick"]]
            ratio = "-" if c["ratio_to_best_yardstick"] is None else f"{c['ratio_to_best_yardstick']:.3f}"
            lines.append(f"| {r['task']} | {r['label']} | {c['prototype']} | {c['policy']['mean']:.1f} | "
                         f"{c['best_yardstick']} {by['mean']:.1f} | {ratio} |")
    return "\n".join(lines) + "\n"


def plot(results: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from softjet_env.atomic_files import atomic_savefig

    fig, axes = plt.subplots(1, len(results), figsize=(3.2 * len(results), 3.4), squeeze=False)
    for ax, r in zip(axes[0], results, strict=True):
        names, vals, errs = [], [], []
        for cond in ("nominal", "randomized"):
            c = r["conditions"][cond]
            names.append(f"policy\n{cond[:4]}")
            vals.append(c["policy"]["mean"])
            errs.append(c["policy"]["std_over_vehicles"] if cond == "randomized" else c["policy"]["std_over_seeds"])
            for k, v in c["yardsticks"].items():
                names.append(f"{k}\n{cond[:4]}")
                vals.append(v["mean"])
                errs.append(v["std"])
        ax.bar(range(len(vals)), vals, yerr=errs, color=["C0" if n.startswith("policy") else "0.6" for n in names])
        ax.set_xticks(range(len(vals)), names, rotation=90, fontsize=6)
        ax.set_title(f"{r['task']}\n{r['label']}", fontsize=7)
        ax.set_ylabel("episode return")
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=110)
    plt.close(fig)


def _read_manifest(path: Path) -> list[dict]:
    text = path.read_text(encoding="utf-8")
    if path.suffix in (".yaml", ".yml"):
        import yaml

        data = yaml.safe_load(text)
    else:
        data = json.loads(text)
    rows = data.get("rows") if isinstance(data, dict) else None
    if not isinstance(rows, list) or not rows:
        raise SystemExit(f"error: {path}: needs a non-empty 'rows' list")
    for i, row in enumerate(rows):
        if not isinstance(row, dict) or "task" not in row or not row.get("policies"):
            raise SystemExit(f"error: {path}: rows[{i}] needs 'task' and a non-empty 'policies' list")
        unknown = set(row) - {"task", "env_id", "label", "policies", "optimized", "prototype", "env_kwargs"}
        if unknown:
            raise SystemExit(f"error: {path}: rows[{i}]: unknown key(s) {sorted(unknown)}")
        if not isinstance(row.get("env_kwargs", {}), dict):
            raise SystemExit(f"error: {path}: rows[{i}]: env_kwargs must be a mapping")
        for p in row["policies"] + ([row["optimized"]] if row.get("optimized") else []):
            if not Path(p).is_file():
                raise SystemExit(f"error: {path}: rows[{i}]: no such file {p}")
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--manifest", type=Path, help="YAML or JSON with a 'rows' list")
    ap.add_argument("--vehicles", type=int, default=100, help="held-out vehicles (seeds 10000 + i) (default: 100)")
    ap.add_argument("--validation", type=int, default=4,
                    help="validation vehicles (seeds 20000 + i) choosing the open-loop yardsticks (default: 4)")
    ap.add_argument("--prototypes", nargs="*", default=["prototype1", "prototype2"],
                    help="other prototypes for the transfer table (default: prototype1 prototype2)")
    ap.add_argument("--nominal-vehicles", type=int,
                    help="held-out vehicles on the nominal vehicle (default: --vehicles; 1 suffices where the task "
                         "draws nothing per episode, as cruise and efficient_cruise)")
    ap.add_argument("--transfer-vehicles", type=int, help="held-out vehicles on the other prototypes (default: --vehicles)")
    ap.add_argument("--grid", type=int, default=11, help="constant speeds searched (default: 11)")
    ap.add_argument("--two-speed-grid", type=int, default=6,
                    help="points per axis of the two-speed grid (default: 6)")
    ap.add_argument("--only", nargs="*", help="measure only the rows with these tasks")
    ap.add_argument("--out", type=Path, help="write <name>.json/.md/.png here (default: print only)")
    ap.add_argument("--name", default="controllers")
    ap.add_argument("--from-json", type=Path, help="re-render the table of an earlier run's JSON (measures nothing)")
    args = ap.parse_args(argv)
    if args.from_json is None and args.manifest is None:
        raise SystemExit("error: --manifest is required (or --from-json)")
    if args.vehicles < 1 or args.validation < 1:
        raise SystemExit("error: --vehicles and --validation must be at least 1")
    if args.from_json is not None:
        results = json.loads(args.from_json.read_text(encoding="utf-8"))["rows"]
        for r in results:
            r["training"] = [_run_info(p) for p in r["policies"]]
        print(table_markdown(results))
        return 0
    rows = _read_manifest(args.manifest)
    if args.only:
        rows = [r for r in rows if r["task"] in args.only]
    from tqdm import tqdm

    t0 = time.perf_counter()
    results = []
    with tqdm(total=len(rows) * (2 + len(args.prototypes)), desc="conditions") as bar:
        for row in rows:
            results.append(measure_row(row, vehicles=args.vehicles, validation=args.validation,
                                       prototypes=args.prototypes, grid=args.grid, two_grid=args.two_speed_grid,
                                       transfer_vehicles=args.transfer_vehicles,
                                       nominal_vehicles=args.nominal_vehicles, progress=bar))
    md = table_markdown(results)
    print(md)
    if args.out is not None:
        from softjet_env.atomic_files import atomic_write_json, atomic_write_text

        args.out.mkdir(parents=True, exist_ok=True)
        meta = {"vehicles": args.vehicles, "transfer_vehicles": args.transfer_vehicles or args.vehicles,
                "nominal_vehicles": args.nominal_vehicles or args.vehicles, "held_out_seeds": [HELD_OUT, HELD_OUT + args.vehicles - 1],
                "validation_seeds": [VALIDATION, VALIDATION + args.validation - 1],
                "wall_time_s": time.perf_counter() - t0, "manifest": str(args.manifest)}
        atomic_write_json(args.out / f"{args.name}.json", {"settings": meta, "rows": results})
        atomic_write_text(args.out / f"{args.name}.md", md)
        plot(results, args.out / f"{args.name}.png")
        print(f"wrote {args.out / args.name}.json, .md, .png")
    return 0 if all(math.isfinite(r["conditions"]["nominal"]["policy"]["mean"]) for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
