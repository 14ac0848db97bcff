"""`softjet reproduce`: figures, data, a finite report.json, a REPORT.md, and the model's conclusions.

The run is the quick protocol shrunk further (8 frequencies x 3 s, short validation traces, coarse
PNGs, the quick claims table of five readings): enough to check every output and that the report's
verdicts follow from its own numbers. tests/test_readings.py checks the claims table's cells,
steady column included.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from softjet_env.paper import figures
from softjet_env.paper.figures import FIGURE_FILES
from softjet_env.paper.reproduce import READING_COLUMNS, reproduce

FREQS = [0.125, 0.5, 0.88, 1.2, 1.5, 2.0, 2.6, 3.125]


def _reject(value):
    raise ValueError(f"non-finite number {value} in report.json")


def _rising_across(f, v, lo, hi) -> bool:
    """Independent of the library's classifier: the speed grows between every pair of points in
    [lo, hi] (ends interpolated) and the maximum lies above hi."""
    f, v = np.asarray(f), np.asarray(v)
    pts = np.concatenate([[lo], f[(f > lo) & (f < hi)], [hi]])
    return bool(np.all(np.diff(np.interp(pts, f, v)) > 0) and f[np.argmax(v)] > hi)


def test_reproduce_writes_figures_and_a_report_whose_verdicts_follow_from_its_numbers(
        tmp_path, monkeypatch):
    monkeypatch.setattr(figures, "DPI", 40)
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "repro"
    reproduce(out, quick=True, progress=False, log=lambda s: None, profile_freqs=FREQS,
              profile_seconds=3.0, validation_seconds=2.0, fig17_seconds=3.0)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["repro"]
    for name in FIGURE_FILES.values():
        png = out / name
        assert png.is_file() and png.stat().st_size > 2_000, name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        data = json.loads(png.with_suffix(".json").read_text(), parse_constant=_reject)
        assert data
    report = json.loads((out / "report.json").read_text(), parse_constant=_reject)
    md = (out / "REPORT.md").read_text()
    # where the energy goes: the whole account per cycle, each bar adding up to its input
    flow = json.loads((out / "energy_flow.json").read_text(), parse_constant=_reject)
    for cases in flow["prototypes"].values():
        for per in (c["per_cycle_J"] for c in cases.values()):
            assert sum(v for k, v in per.items() if k != "input") == pytest.approx(per["input"], rel=1e-3)
    assert "](energy_flow.png)" in md
    for name in FIGURE_FILES.values():
        assert f"]({name})" in md
    assert report["profile_protocol"]["frequencies_pps"] == FREQS
    assert report["profile_protocol"]["seconds"] == 3.0
    rows = {r["prototype"]: r for r in report["prototypes"]}
    assert list(rows)[:3] == ["prototype1", "prototype2", "prototype3"]
    assert {"prototype1-calibrated", "prototype2-calibrated", "prototype3-calibrated"} <= set(rows)

    profiles = json.loads((out / "fig21_profile.json").read_text())
    for name in ("prototype1", "prototype2", "prototype3"):
        prof = profiles[name]["published"]
        f, v = prof["frequencies_pps"], prof["mean_speed_m_per_s"]
        r = rows[name]
        lo, hi = r["tested_range_pps"]
        # The model's conclusion, from the plotted numbers: under the published parameters every
        # tested range lies on the RISING branch, the maximum above it (so P3's claim holds and
        # P1's and P2's falling-branch claims do not).
        assert _rising_across(f, v, lo, hi), name
        assert r["argmax_frequency_pps"] == f[int(np.argmax(v))] > hi
        assert r["tested_range_branch"] == "rising"
        assert r["branch_claim_holds"] == (r["paper_branch"] == "rising")
        # The low-frequency minimum is the smallest speed below the maximum, and its sign is the
        # sign of that number (positive here: no suction-driven backward drift).
        k = int(np.argmax(v))
        assert r["low_frequency_minimum"]["mean_speed_m_per_s"] == min(v[: k + 1]) > 0
        assert r["low_frequency_minimum"]["sign"] == "positive"
        assert r["low_frequency_minimum"]["claim_holds"] is False
        # f_sync is the prototype's 1 / (2 t_refill), computed, not typed in.
        assert math.isfinite(r["f_sync_pps"]) and r["f_sync_pps"] > 0
        assert f"**{name}**" in md
    assert rows["prototype3"]["branch_claim_holds"] and not rows["prototype1"]["branch_claim_holds"]
    assert report["quick"] is True and "Quick mode" in md
    # --quick's claims table: the readings of the 25 s run, not the steady ones (which run to
    # convergence whatever the protocol's length); the full protocol keeps all eight.
    run_columns = ["default", "ratchet", "free refill", "speed drop", "ratchet + free refill"]
    claims = report["claims_by_reading"]
    assert claims["columns"] == run_columns and len(READING_COLUMNS) == 8
    assert claims["column_readings"] == {c: READING_COLUMNS[c] for c in run_columns}
    assert all(set(claims["cells"][row]) == set(run_columns) for row in claims["rows"])
    assert "| claim | " + " | ".join(run_columns) + " |" in md
    assert not list(out.glob(".*tmp*"))  # atomic writes leave no temporaries


def test_reproduce_command_refuses_a_bad_output_folder(tmp_path, capsys):
    from softjet_env.cli import main

    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["reproduce", "--out", str(blocker / "sub"), "--quick", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("softjet reproduce: error: --out:") and str(blocker) in err
