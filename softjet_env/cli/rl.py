"""``softjet train``, ``softjet evaluate``, ``softjet optimize``, ``softjet export`` and ``softjet curves``,
for SoftJet-v0 and SoftJet3D-v0 alike (``--env``, or the policy's environment).

train and export need the ``train`` extra (stable-baselines3, torch; export to ONNX also the
``export`` extra); evaluate runs without torch for a numpy policy (``.npz``) or an optimized law
(``.json``), and for a zip with its exported ``.npz`` beside it.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from ..atomic_files import check_output_dir, check_output_file
from ..errors import ParameterError
from ..resources import available
from ..rl.curves import aggregate_curves, curves_report, parse_baselines, write_curves
from ..rl.evaluation import DEFAULT_GRID, evaluate, policy_task, report_lines
from ..rl.export import export_policy
from ..rl.optimize import LAWS, optimize, write_result
from ..rl.policies import needs_torch, policy_env_id, policy_env_kwargs, resolve_policy, shipped_laws
from ..rl.rollouts import ENV_IDS
from ..rl.training import train
from ..viz.evaluation_plots import default_stem, write_evaluation
from ..viz.video import record_rollout
from . import CommandError, add_command


def require_train_extra() -> None:
    """Import what the rl commands need now, so that a missing extra is one clear line, not a
    traceback from deep inside (``softjet.cli.main`` turns the ModuleNotFoundError into the
    install instruction)."""
    import stable_baselines3  # noqa: F401
    import torch  # noqa: F401
    import yaml  # noqa: F401


def _scalar(text: str):
    """One ``--env-kwargs`` value: YAML (``0.001``, ``[0, 10]``, ``true``, ``cruise``), plus what YAML
    1.1 leaves as text: ``1e6`` (a float), ``None``/``none`` (null)."""
    import yaml

    value = yaml.safe_load(text)
    if isinstance(value, str):
        if value.strip() in ("None", "none"):
            return None
        try:
            number = float(value)
        except ValueError:
            return value
        return number
    if isinstance(value, list):
        return [_scalar(v) if isinstance(v, str) else v for v in value]
    return value


def parse_env_kwargs(items) -> dict:
    """``--env-kwargs KEY=VALUE ...`` of train, evaluate and optimize, the one parser: numbers
    (``1e6`` a float), booleans, ``None``, lists, text; a non-finite number is refused here."""
    if not items:  # (evaluate runs an .npz or a law without the train extra, hence without yaml)
        return {}
    import yaml  # (the train extra)

    out = {}
    for item in items:
        if "=" not in item:
            raise CommandError(f"--env-kwargs expects KEY=VALUE, got {item!r}")
        key, value = item.split("=", 1)
        key = key.strip()
        try:
            parsed = _scalar(value)
        except yaml.YAMLError:
            raise CommandError(f"--env-kwargs: cannot read the value of {key!r}: {value!r}") from None
        if isinstance(parsed, float) and not math.isfinite(parsed):
            raise CommandError(f"--env-kwargs: {key} must be a finite number, got {value!r}")
        out[key] = parsed
    return out


def check_out_and_name(args, default_name) -> None:
    """``--out DIR`` and ``--name STEM`` of evaluate, optimize and curves, before any work: the
    folder can be written, the stem is a plain file name, and ``<stem>.json`` (and, without
    ``--no-plots``, ``<stem>.png``) can be written there. ``default_name()``: the stem without --name."""
    if args.out is None:
        if args.name is not None:
            raise CommandError("--name names the files written with --out DIR; give --out too")
        return
    out = check_output_dir(args.out, key="--out")
    if args.name is not None and (not args.name or Path(args.name).name != args.name):
        raise ParameterError("--name", f"must be a plain file stem, got {args.name!r}")
    name = args.name or default_name()
    for suffix in (".json",) + (() if args.no_plots else (".png",)):
        check_output_file(out / f"{name}{suffix}", key="--name" if args.name else "--out")


def _progress_log(command: str):
    return lambda s: print(f"softjet {command}: {s}", file=sys.stderr)


def _cmd_train(args) -> int:
    require_train_extra()
    if args.seed is None and args.resume is None:
        args.seed = 0
    if args.out is not None:  # before the work: the run folder must be creatable and writable
        check_output_dir(args.out, key="--out")
    env_kwargs = parse_env_kwargs(args.env_kwargs)
    if args.task is not None:
        if env_kwargs.get("task", args.task) != args.task:
            raise CommandError(f"--task {args.task} and --env-kwargs task={env_kwargs['task']} disagree; give one")
        env_kwargs["task"] = args.task
    summary = train(
        args.config, algo=args.algo, out=args.out, resume=args.resume, seed=args.seed,
        n_timesteps=args.n_timesteps, n_envs=args.n_envs, checkpoint_freq=args.checkpoint_freq,
        progress_bar=not args.no_progress_bar, tensorboard=not args.no_tensorboard,
        env_kwargs=env_kwargs or None, verbose=args.verbose,
        log=lambda s: print(f"softjet train: {s}", file=sys.stderr),
        eval_freq=args.eval_freq, eval_episodes=args.eval_episodes, env_id=args.env,
    )
    print(json.dumps({k: summary[k] for k in ("algo", "env_id", "model", "num_timesteps", "n_timesteps_requested",
                                              "wall_time_s", "steps_per_second")}, indent=2))
    return 0


def _cmd_evaluate(args) -> int:
    if needs_torch(args.policy):  # an SB3 zip without its numpy export beside it
        require_train_extra()
    check_out_and_name(args, lambda: _default_stem(args))
    if args.video:
        check_output_file(args.video, key="--video", suffixes=(".mp4", ".gif"))
    result = evaluate(
        args.policy, env_id=args.env, task=args.task, episodes=args.episodes, prototype=args.prototype,
        seed=args.seed, grid=args.grid, two_speed_grid_points=args.two_speed_grid,
        env_kwargs=parse_env_kwargs(args.env_kwargs) or None, progress=not args.no_progress,
    )
    report = result.report
    if args.out is not None:
        for path in write_evaluation(result, args.out, name=args.name, plots=not args.no_plots):
            report.setdefault("written", []).append(str(path))
    if args.video:
        video = record_rollout(args.video, prototype=args.prototype, seconds=report["episode_seconds"],
                               policy=report["policy"], seed=args.seed, env_id=report["env_id"],
                               env_kwargs={**report["env_kwargs"], "task": report["task"]})
        report.setdefault("written", []).append(str(video))
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print("\n".join(report_lines(report)))
        for path in report.get("written", []):
            print(f"  wrote {path}")
    return 0


def _default_stem(args) -> str:
    """The file stem ``--out`` gets without ``--name``: the policy's task as the evaluation reads it
    (``--task``, its run information's, else the environment's default)."""
    path = resolve_policy(args.policy)
    task = args.task or policy_task(policy_env_kwargs(path) or {}, args.env or policy_env_id(path))
    return default_stem({"policy": str(path), "task": task})


def _cmd_optimize(args) -> int:
    import cma  # noqa: F401  (the optimize extra: a missing one is a one-line instruction)
    import tqdm  # noqa: F401  (the progress bar; part of the train and viz extras)

    check_out_and_name(args, lambda: f"optimized_{args.law}_{args.task}")
    result = optimize(
        args.task, env_id=args.env, law=args.law, bins=args.bins, popsize=args.popsize,
        iterations=args.iterations, sigma0=args.sigma0, vehicles=args.vehicles, constant_grid=args.constant_grid,
        seed=args.seed, prototype=args.prototype, env_kwargs=parse_env_kwargs(args.env_kwargs) or None,
        progress_bar=not args.no_progress_bar, log=_progress_log("optimize"))
    d = result.to_dict()
    summary = {k: d[k] for k in ("env_id", "law", "bins", "best_return", "best_distance_m",
                                 "ratio_to_best_constant_return", "wall_time_s")}
    summary["best_constant_return"] = d["constant"]["best_return"]
    summary["best_constant_speed_rad_s"] = d["constant"]["best_speed_rad_s"]
    if args.out is not None:
        summary["written"] = [str(p) for p in write_result(result, args.out, name=args.name,
                                                           plots=not args.no_plots)]
    print(json.dumps(summary, indent=2))
    return 0


def _cmd_curves(args) -> int:
    check_out_and_name(args, lambda: "curves")
    baselines = parse_baselines(args.baseline)
    agg = aggregate_curves(args.run_dirs)
    report = curves_report(agg, baselines)
    summary = {"n_runs": report["n_runs"], "points": len(report["timesteps"]),
               "timesteps": [report["timesteps"][0], report["timesteps"][-1]], "final": report["final"],
               "best": report["best"], "runs": [{k: r[k] for k in ("path", "seed", "final_return_mean",
                                                                   "best_return_mean", "best_timesteps")}
                                                for r in report["runs"]]}
    for k in ("baselines", "final_mean_over_baseline"):
        if k in report:
            summary[k] = report[k]
    if args.out is not None:
        if not args.no_plots:
            import matplotlib  # noqa: F401  (the viz extra: a missing one is a one-line instruction)
        summary["written"] = [str(p) for p in write_curves(agg, args.out, name=args.name or "curves",
                                                           baselines=baselines, plots=not args.no_plots)]
    print(json.dumps(summary, indent=2))
    return 0


def _cmd_export(args) -> int:
    require_train_extra()
    if not args.no_onnx:
        # before anything is written: without the export extra this is one line (or use --no-onnx)
        import onnx  # noqa: F401
        import onnxruntime  # noqa: F401
    written = export_policy(args.policy, args.out, onnx=not args.no_onnx, n_check=args.check)
    print(json.dumps({k: str(v) for k, v in written.items()}, indent=2))
    return 0


def _register_optimize_export(sub) -> None:
    p = add_command(sub, "optimize", "CMA-ES over a crank-angle feedback law or a periodic crank schedule"
                    " (the optimized baseline), on the batched simulator", _cmd_optimize)
    p.add_argument("--env", choices=ENV_IDS, default="SoftJet-v0",
                   help="environment; on SoftJet3D-v0 the law drives the crank and the heading controller steers")
    p.add_argument("--task", default="cruise", help="the environment's task (any with a scalar episode return)")
    p.add_argument("--law", default="crank_angle", choices=LAWS,
                   help="crank_angle: a speed per crank-angle bin and cable state; periodic: a speed per"
                   " segment of a period (the period optimized too)")
    p.add_argument("--bins", type=int, default=12, help="crank-angle bins per cable state, or segments of the period")
    p.add_argument("--popsize", type=int, default=12, help="CMA-ES candidates per generation")
    p.add_argument("--iterations", type=int, default=20, help="CMA-ES generations")
    p.add_argument("--sigma0", type=float, default=0.3, help="initial step size (normalized action units)")
    p.add_argument("--vehicles", type=int, default=1,
                   help="vehicles per candidate (seeds seed + r; with domain randomization, different vehicles)")
    p.add_argument("--constant-grid", type=int, default=11, help="constant speeds tried first (the start point)")
    p.add_argument("--seed", type=int, default=0, help="seeds CMA-ES and the vehicles")
    p.add_argument("--prototype", default="prototype3", help="prototype name or TOML path")
    p.add_argument("--env-kwargs", nargs="*", metavar="KEY=VALUE", help="environment options (values as YAML; 1e6 is a number, None null)")
    p.add_argument("--out", metavar="DIR", help="write <name>.json (the law) and <name>.png there (default: nothing)")
    p.add_argument("--name", help="file stem inside --out (default: optimized_<law>_<task>)")
    p.add_argument("--no-plots", action="store_true", help="with --out, write the JSON only")
    p.add_argument("--no-progress-bar", action="store_true", help="no progress bar")

    p = add_command(sub, "curves", "aggregate the training curves (curve.json) of several runs: mean, spread,"
                    " baselines; JSON and PNG", _cmd_curves)
    p.add_argument("run_dirs", nargs="+", metavar="RUN_DIR", help="run folders of softjet train (or curve.json files)")
    p.add_argument("--out", metavar="DIR", help="write <name>.json and <name>.png there (default: nothing)")
    p.add_argument("--name", help="file stem inside --out (default: curves)")
    p.add_argument("--baseline", nargs="*", action="extend", metavar="LABEL=VALUE",
                   help="horizontal reference lines (returns), e.g. optimized=407.6")
    p.add_argument("--no-plots", action="store_true", help="with --out, write the JSON only")

    p = add_command(sub, "export", "export a trained SB3 policy (PPO/SAC/TD3, MLP) to numpy (.npz) and ONNX",
                    _cmd_export)
    p.add_argument("--policy", required=True, metavar="NAME|ZIP",
                   help="a shipped policy by name or an SB3 model zip (not a .npz export or an optimized law)")
    p.add_argument("--out", required=True, metavar="PATH",
                   help="output stem or .npz path: writes PATH.npz and PATH.onnx; a folder (DIR/ or an existing"
                   " one): writes DIR/<policy>.npz and .onnx")
    p.add_argument("--no-onnx", action="store_true", help="write the numpy file only")
    p.add_argument("--check", type=int, default=1000, metavar="N",
                   help="check the exports against SB3's predict on N observations (0: skip)")


def register_commands(sub) -> None:
    _register_optimize_export(sub)
    p = add_command(sub, "train", "train PPO, SAC or TD3 on SoftJet-v0 or SoftJet3D-v0 (stable-baselines3, batched vehicles)",
                    _cmd_train)
    p.add_argument("--config", metavar="NAME|FILE",
                   help="rl-zoo3 hyper-parameter file, or a shipped config by name: "
                   + ", ".join(available("config")) + " (required unless --resume finds one)")
    p.add_argument("--algo", choices=["ppo", "sac", "td3"], help="algorithm (default: from the config's name)")
    p.add_argument("--env", choices=ENV_IDS,
                   help="environment (default: the config's top-level key); the config's hyper-parameters train on it")
    p.add_argument("--task", help="the environment's task (default: the config's env_kwargs task), as --env-kwargs task=TASK")
    p.add_argument("--out", metavar="DIR", help="run folder (default: runs/<algo>_<config>_s<seed>)")
    p.add_argument("--resume", metavar="ZIP", help="model zip (checkpoint or final) of a run to continue")
    p.add_argument("--seed", type=int, default=None, help="random seed (default: 0; on --resume, the run's)")
    p.add_argument("-n", "--n-timesteps", type=int, metavar="N",
                   help="total environment steps, overriding the config's n_timesteps; rounded up to"
                   " whole rollouts (PPO: n_steps x n_envs), and the run says so")
    p.add_argument("--n-envs", type=int, metavar="N", help="batched vehicles, overriding the config's n_envs")
    p.add_argument("--checkpoint-freq", type=int, default=100_000, metavar="STEPS",
                   help="environment steps between checkpoints")
    p.add_argument("--env-kwargs", nargs="*", metavar="KEY=VALUE",
                   help="override the config's env_kwargs (values as YAML; 1e6 is a number, None null); unknown keys are refused")
    p.add_argument("--eval-freq", type=int, metavar="STEPS",
                   help="environment steps between deterministic validation evaluations (curve.json,"
                   " best_model.zip); default: the config's eval_freq, else a twentieth of the run; 0: off")
    p.add_argument("--eval-episodes", type=int, metavar="N",
                   help="validation vehicles (seeds 20000 + k), one episode each (default: config, else 8)")
    p.add_argument("--no-progress-bar", action="store_true", help="no progress bar")
    p.add_argument("--no-tensorboard", action="store_true", help="no TensorBoard logs")
    p.add_argument("-v", "--verbose", type=int, default=0, help="stable-baselines3 verbosity (0, 1, 2)")

    p = add_command(sub, "evaluate",
                    "compare a policy with the baselines: SoftJet-v0's best constant and two-speed crank schedules,"
                    " SoftJet3D-v0's heading controller at constant crank speeds", _cmd_evaluate)
    p.add_argument("--policy", required=True, metavar="NAME|ZIP",
                   help="a shipped policy by name (" + ", ".join(available("policy") + shipped_laws()) + "), an SB3"
                   " model zip (its normalization inside it or from a sibling *vecnormalize*.pkl; without torch,"
                   " its exported .npz),"
                   " a numpy policy .npz or an optimized law .json (softjet optimize), required")
    p.add_argument("--env", choices=ENV_IDS,
                   help="environment (default: the policy's, from its run information, else SoftJet-v0); a policy"
                   " of another environment is refused")
    p.add_argument("--episodes", type=int, default=5, help="policy episodes (episode i seeded seed + i)")
    p.add_argument("--task", help="task (default: the one the policy was trained on, from its run information)")
    p.add_argument("--prototype", default="prototype3", help="prototype name or TOML path")
    p.add_argument("--seed", type=int, default=0, help="episode i uses seed + i")
    p.add_argument("--grid", type=int, help="constant crank speeds in the baseline grid (default: "
                   + ", ".join(f"{v} on {k}" for k, v in DEFAULT_GRID.items())
                   + "; on SoftJet3D-v0 the heading controller steers, each speed on --episodes vehicles)")
    p.add_argument("--two-speed-grid", type=int, help="points per axis of SoftJet-v0's two-speed grid (default: 12)")
    p.add_argument("--json", action="store_true", help="print the report as JSON on stdout")
    p.add_argument("--out", metavar="DIR",
                   help="also write the report (JSON) and its plot (PNG) into DIR (default: write nothing)")
    p.add_argument("--name", help="file stem inside --out (default: <policy stem>, plus _<task> if absent)")
    p.add_argument("--no-plots", action="store_true", help="with --out, write the JSON only")
    p.add_argument("--video", metavar="FILE", help="also render the policy's first episode (.mp4 or .gif)")
    p.add_argument("--env-kwargs", nargs="*", metavar="KEY=VALUE",
                   help="environment options for the evaluation episodes (values as YAML; 1e6 is a number, None null)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (it goes to stderr)")

