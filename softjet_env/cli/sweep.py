"""Sub-command ``softjet sweep``: a design sweep on the batched simulator, in-process or on Ray."""

from __future__ import annotations

from pathlib import Path

from ..atomic_files import atomic_write, check_output_dir, check_output_file
from ..sim.sweep import DEFAULT_CHUNK_SIZE, MAX_RUNS, load_spec, plan_sweep, run_sweep
from . import add_command


def _cmd_sweep(args) -> int:
    check_output_dir(args.out, key="--out")  # before reading the spec; its contents: run_sweep
    if args.csv:
        check_output_file(Path(args.out) / "results.csv", key="--csv")
    spec = load_spec(args.spec)
    plan = plan_sweep(spec, args.chunk_size)
    where = "in this process" if not args.ray else f"on Ray ({args.ray})"
    print(f"sweep {args.spec}: {spec.n_runs} runs of {spec.duration:g} s in {len(plan.chunks)} chunks"
          f" of up to {plan.chunk_size} vehicles ({len(plan.group_prototypes)} prototype groups), {where}",
          flush=True)
    table = run_sweep(spec, args.out, chunk_size=args.chunk_size, ray=args.ray or None, resume=args.resume,
                      progress=not args.no_progress, nthread=args.nthread)
    out = Path(args.out)
    if args.csv:
        import pyarrow.csv as pacsv

        atomic_write(out / "results.csv", lambda p: pacsv.write_csv(table, p))
    print(f"wrote {table.num_rows} runs to {out}/chunks/*.parquet (manifest {out}/manifest.json"
          + (f", table {out}/results.csv" if args.csv else "") + ")")
    return 0


def register_commands(subparsers) -> None:
    """Add ``sweep`` to the ``softjet`` parser."""
    p = add_command(
        subparsers, "sweep", "run a design sweep (grid / Sobol / random over prototype coefficients and crank drive)",
        _cmd_sweep,
        description="Run the sweep a TOML spec describes (see softjet_env.sim.sweep and eval/sweeps/) on the"
        " batched simulator; results go to OUT/chunks/*.parquet as each chunk finishes.")
    p.add_argument("spec", help=f"sweep spec TOML file (UTF-8, at most {MAX_RUNS:,} runs; docs/SCALING.md),"
                   " e.g. eval/sweeps/p3_pulse_rate_x_ve.toml")
    p.add_argument("--out", required=True,
                   help="output folder for the manifest and the chunk files, new or empty (required)")
    p.add_argument("--ray", metavar="ADDRESS", default=None,
                   help="run one Ray task per chunk: 'local' starts a local Ray instance, 'auto' joins the"
                   " running cluster, or a cluster address HOST:PORT (refused within 5 s if nothing listens"
                   " there): without it, chunks run in this process")
    p.add_argument("--chunk-size", type=int, default=DEFAULT_CHUNK_SIZE,
                   help="vehicles per batched simulator run / Ray task")
    p.add_argument("--resume", action="store_true",
                   help="continue the sweep in --out, skipping finished chunks (without it a non-empty --out is"
                   " refused; a folder that holds anything but this sweep is refused always)")
    p.add_argument("--nthread", type=int, default=1,
                   help="MuJoCo threads per batched simulator (1: one core per chunk)")
    p.add_argument("--csv", action="store_true", help="also write OUT/results.csv with the whole table")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
