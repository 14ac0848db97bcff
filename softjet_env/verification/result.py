"""The verification scorecard's rows: a case against its expected value (:class:`CaseResult`, with
the native-MuJoCo column :class:`NativeResult`) and a claim of the paper under the model's
readings (:class:`ClaimResult`)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

#: How a case's measured value is judged against the expected one: "within" |error| <= tolerance;
#: "below" / "above" a one-sided claim, measured < expected / measured > expected.
BOUNDS = ("within", "below", "above")


def error_of(measured: float, expected: float, relative: bool) -> float:
    """measured - expected, over |expected| when ``relative``."""
    if relative:
        return (measured - expected) / abs(expected)
    return measured - expected


def judged(error: float | None, tolerance: float, bound: str) -> bool:
    """Whether ``error`` (measured - expected, maybe relative) passes under ``bound``."""
    if error is None or not math.isfinite(error):
        return False
    if bound == "below":
        return bool(error < 0.0)
    if bound == "above":
        return bool(error > 0.0)
    return bool(abs(error) <= tolerance)


@dataclass
class NativeResult:
    """The same case on MuJoCo's native fluid model; ``measured`` None when it has no such value
    (``note`` says why)."""

    measured: float | None
    error: float | None
    passed: bool
    note: str = ""


def native_of(measured: float | None, expected: float, relative: bool, tolerance: float,
              note: str = "", bound: str = "within") -> NativeResult:
    """The native column of a case from the native model's ``measured`` value (None: none)."""
    if measured is None or not math.isfinite(measured):
        return NativeResult(None, None, False, note)
    err = error_of(measured, expected, relative)
    return NativeResult(float(measured), float(err), judged(err, tolerance, bound), note)


@dataclass
class CaseResult:
    """One verification case; ``error`` is relative when ``relative`` else absolute (in ``unit``);
    ``bound`` (:data:`BOUNDS`) says how it passes."""

    name: str
    checks: str
    source: str
    unit: str
    expected: float
    measured: float
    error: float
    tolerance: float
    relative: bool
    native: NativeResult | None = None
    #: a curve worth plotting: {"x": [...], "y": [...], "x_label": ..., "y_label": ..., "native_y": [...]}
    curve: dict | None = field(default=None, repr=False)
    bound: str = "within"

    @property
    def passed(self) -> bool:
        return judged(self.error, self.tolerance, self.bound)

    def to_dict(self, curves: bool = False) -> dict:
        d = asdict(self)
        d["passed"] = self.passed
        if not curves:
            d.pop("curve")
        return d


@dataclass
class ClaimResult:
    """One of the paper's claims under the model's readings (docs/MODEL.md section 3a).

    ``cells`` maps each reading run (a column of :data:`softjet_env.paper.reproduce.READING_COLUMNS`)
    to ``{"holds": bool, "value": str}``. ``reading`` is the reading under which the model is
    documented to reproduce the claim ("default", another column) or None when none does
    (docs/VERIFICATION.md); the row passes when the claim holds under that reading, and a claim
    that no reading reproduces is reported, not counted."""

    name: str
    source: str
    cells: dict
    reading: str | None
    #: the reading's model options (``reengagement``, ``refill``, ``loaded_speed``, ``speed_drop``)
    options: dict = field(default_factory=dict)

    @property
    def counted(self) -> bool:
        return self.reading is not None

    @property
    def passed(self) -> bool:
        return bool(self.cells[self.reading]["holds"]) if self.counted else True

    @property
    def status(self) -> str:
        if self.cells["default"]["holds"]:
            return "holds"
        if self.reading is not None:
            return f"holds under {self.reading}" if self.passed else f"FAILS under {self.reading}"
        others = [c for c, v in self.cells.items() if v["holds"]]
        return "not reproduced" + (f" (holds under {', '.join(others)})" if others else "")

    def to_dict(self) -> dict:
        return dict(name=self.name, source=self.source, cells=self.cells, reading=self.reading,
                    options=dict(self.options), status=self.status, counted=self.counted, passed=self.passed)


__all__ = ["BOUNDS", "CaseResult", "ClaimResult", "NativeResult", "error_of", "judged", "native_of"]
