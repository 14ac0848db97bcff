"""``softjet verify``: the hydrodynamics scorecard (docs/VERIFICATION.md)."""

from __future__ import annotations

import json

from ..atomic_files import check_output_dir
from ..verification.cases import run_cases
from ..verification.paper_cases import run_claims, stroke_ratios
from ..verification.report import all_passed, format_table, report_dict, write_report
from . import add_command


def _cmd_verify(args) -> int:
    if args.out is not None:
        check_output_dir(args.out, key="--out")

    results = run_cases(quick=args.quick)
    claims = run_claims(quick=args.quick)
    stroke = stroke_ratios()
    if args.json:
        print(json.dumps(report_dict(results, quick=args.quick, claims=claims, stroke=stroke), indent=2,
                         allow_nan=False))
    else:
        print(format_table(results, claims, stroke))
    if args.out is not None:
        written = write_report(results, args.out, quick=args.quick, claims=claims, stroke=stroke)
        if not args.json:
            print(f"wrote {len(written)} files to {args.out}")
    return 0 if all_passed(results, claims) else 1


def register_commands(sub) -> None:
    p = add_command(sub, "verify",
                    "the verification scorecard: closed forms and Lamb's table, this model against MuJoCo's"
                    " native fluid model; exit 1 if a case fails",
                    _cmd_verify)
    p.add_argument("--quick", action="store_true",
                   help="the CI catalogue (eq 9 on P3 only, no claims by reading: those need the full profiles)")
    p.add_argument("--json", action="store_true", help="print the scorecard as JSON")
    p.add_argument("--out", metavar="DIR", help="write verification.json and a PNG per case with a curve into DIR")
