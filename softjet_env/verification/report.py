"""The verification scorecard as a terminal table, JSON and PNG curves (``softjet verify``)."""

from __future__ import annotations

import math
import platform
from pathlib import Path

import mujoco

from ..atomic_files import atomic_write, atomic_write_json
from .result import CaseResult, ClaimResult

#: JSON layout version of ``verification.json`` (2: ``bound`` per case, ``claims``, ``stroke_ratios``).
SCHEMA = 2


def _num(x: float | None) -> str:
    if x is None:
        return "-"
    if x == 0.0:
        return "0"
    return f"{x:.6g}" if 1e-3 <= abs(x) < 1e5 else f"{x:.3e}"


def _err(x: float | None, relative: bool) -> str:
    if x is None:
        return "-"
    return f"{x:+.2e}" + (" rel" if relative else "")


def _expected(r: CaseResult) -> str:
    return {"below": "< ", "above": "> "}.get(r.bound, "") + _num(r.expected)


def _tolerance(r: CaseResult) -> str:
    return "bound" if r.bound != "within" else f"{r.tolerance:.0e}"


def format_table(results: list[CaseResult], claims: list[ClaimResult] = (), stroke: list[dict] = ()) -> str:
    """One line per case: expected, this project's value, error, tolerance, pass/fail, and the
    native MuJoCo value and error; the native notes below; then the paper's claims by reading and
    the stroke ratios, when given."""
    head = ("case", "unit", "expected", "softjet", "error", "tol", "ok", "native MuJoCo", "native error")
    rows = [head]
    notes = []
    for r in results:
        n = r.native
        rows.append((r.name, r.unit, _expected(r), _num(r.measured), _err(r.error, r.relative),
                     _tolerance(r), "pass" if r.passed else "FAIL",
                     "n/a" if n is None else _num(n.measured),
                     "n/a" if n is None else (_err(n.error, r.relative) + ("" if n.passed else " x")
                                              if n.error is not None else "fails")))
        if n is not None and n.note:
            notes.append(f"  {r.name}: {n.note}")
    widths = [max(len(row[i]) for row in rows) for i in range(len(head))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip() for row in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    passed = sum(r.passed for r in results)
    lines.append(f"{passed}/{len(results)} cases pass. Native MuJoCo (x: outside the case's tolerance, n/a: no"
                 " native counterpart):")
    lines += notes
    if claims:
        lines += ["", "The paper's claims under the model's readings (docs/VERIFICATION.md):"]
        width = max(len(c.name) for c in claims)
        for c in claims:
            d = c.cells["default"]
            extra = ""
            if c.reading not in (None, "default"):
                opts = ", ".join(f"{k}={v!r}" for k, v in c.options.items())
                extra = f"; {c.reading} ({opts}): {c.cells[c.reading]['value']}"
            lines.append(f"  {c.name.ljust(width)}  {c.status}  (default: {d['value']}{extra})")
        counted = [c for c in claims if c.counted]
        lines.append(f"{sum(c.passed for c in counted)}/{len(counted)} reproduced claims hold;"
                     f" {len(claims) - len(counted)} claims no reading reproduces.")
    if stroke:
        lines += ["", "Stroke ratio L/D of the last pulse at the paper's validation frequencies (formation number"
                  f" {stroke[0]['formation_number']:g}):"]
        for s_ in stroke:
            lines.append(f"  {s_['prototype']} {s_['frequency_pps']:g} pps ({s_['crank_speed_rad_per_s']:.3g} rad/s):"
                         f" {s_['pulse_volume_mL']:.1f} mL, L/D {s_['stroke_ratio']:.2f}"
                         f" (full stroke {s_['full_stroke']:.2f})")
    return "\n".join(lines)


def _finite_or_none(value):
    """Non-finite numbers (a case that raised or went unstable) as None: the JSON has no NaN."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite_or_none(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite_or_none(v) for v in value]
    return value


def all_passed(results: list[CaseResult], claims: list[ClaimResult] = ()) -> bool:
    """Every case passes and every claim the model reproduces holds under its reading."""
    return all(r.passed for r in results) and all(c.passed for c in claims)


def report_dict(results: list[CaseResult], *, quick: bool, claims: list[ClaimResult] = (),
                stroke: list[dict] = ()) -> dict:
    """The scorecard as plain data (JSON-ready, no curves; a non-finite number is None)."""
    return _finite_or_none(dict(
        schema=SCHEMA, quick=bool(quick), mujoco=mujoco.__version__, python=platform.python_version(),
        passed=all_passed(results, claims), n_cases=len(results), n_passed=sum(r.passed for r in results),
        cases=[r.to_dict() for r in results], claims=[c.to_dict() for c in claims], stroke_ratios=list(stroke),
    ))


def plot_case(result: CaseResult, path) -> Path:
    """The case's curve (this project's, and the native model's or the reference's) as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    c = result.curve
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    ax.plot(c["x"], c["y"], color="C0", lw=1.2, label="softjet_env")
    if c.get("native_y") is not None:
        y = [v if v is not None and math.isfinite(v) else math.nan for v in c["native_y"]]
        ax.plot(c["x"][:len(y)], y, color="C3", lw=1.0, ls="--", label=c.get("native_label", "native MuJoCo"))
    ax.set_xlabel(c["x_label"])
    ax.set_ylabel(c["y_label"])
    ax.set_title(f"{result.name}: {'pass' if result.passed else 'FAIL'} (error {result.error:+.2e})", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    written = atomic_write(Path(path), lambda p: fig.savefig(p, format="png", dpi=110))
    plt.close(fig)
    return written


def write_report(results: list[CaseResult], out_dir, *, quick: bool, plots: bool = True,
                 claims: list[ClaimResult] = (), stroke: list[dict] = ()) -> list[Path]:
    """Write ``verification.json`` and, with ``plots``, ``<case>.png`` for each case with a curve,
    into ``out_dir`` (atomically). The PNGs need matplotlib (the viz extra)."""
    out = Path(out_dir)
    written = []
    if plots:
        written += [plot_case(r, out / f"{r.name}.png") for r in results if r.curve is not None]
    written.append(atomic_write_json(out / "verification.json",
                                     report_dict(results, quick=quick, claims=claims, stroke=stroke)))
    return written
