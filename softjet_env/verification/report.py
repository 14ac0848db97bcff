"""The verification scorecard as a terminal table, JSON and PNG curves (``softjet verify``)."""

from __future__ import annotations

import math
import platform
from pathlib import Path

import mujoco

from ..atomic_files import atomic_write, atomic_write_json
from .cases import CaseResult

#: JSON layout version of ``verification.json``.
SCHEMA = 1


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


def format_table(results: list[CaseResult]) -> str:
    """One line per case: expected, this project's value, error, tolerance, pass/fail, and the
    native MuJoCo value and error; the native notes below."""
    head = ("case", "unit", "expected", "softjet", "error", "tol", "ok", "native MuJoCo", "native error")
    rows = [head]
    notes = []
    for r in results:
        n = r.native
        rows.append((r.name, r.unit, _num(r.expected), _num(r.measured), _err(r.error, r.relative),
                     f"{r.tolerance:.0e}", "pass" if r.passed else "FAIL",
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
    return "\n".join(lines + notes)


def _finite_or_none(value):
    """Non-finite numbers (a case that raised or went unstable) as None: the JSON has no NaN."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite_or_none(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite_or_none(v) for v in value]
    return value


def report_dict(results: list[CaseResult], *, quick: bool) -> dict:
    """The scorecard as plain data (JSON-ready, no curves; a non-finite number is None)."""
    return _finite_or_none(dict(
        schema=SCHEMA, quick=bool(quick), mujoco=mujoco.__version__, python=platform.python_version(),
        passed=all(r.passed for r in results), n_cases=len(results), n_passed=sum(r.passed for r in results),
        cases=[r.to_dict() for r in results],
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


def write_report(results: list[CaseResult], out_dir, *, quick: bool, plots: bool = True) -> list[Path]:
    """Write ``verification.json`` and, with ``plots``, ``<case>.png`` for each case with a curve,
    into ``out_dir`` (atomically). The PNGs need matplotlib (the viz extra)."""
    out = Path(out_dir)
    written = []
    if plots:
        written += [plot_case(r, out / f"{r.name}.png") for r in results if r.curve is not None]
    written.append(atomic_write_json(out / "verification.json", report_dict(results, quick=quick)))
    return written
