"""Claims, tolerances and the verdict rule of the reproduction report.

A :class:`Claim` is one simulation claim of the thesis (Chs. 3-5) or one nominal-plant
result of docs/tracking.md: its quote, the thesis's value, the metric, a
:class:`Tolerance` (``ours=True`` where the thesis gives no number: the report marks
those), and a ``measure`` function that reads the runs and returns a
:class:`Measurement` for each profile:

- **as printed**: the thesis's gains, noise, rotor assumptions (ideal actuators where the
  thesis had no rotor limits) and disturbances;
- **as flown**: the full simulator with the real rotor limits and our documented
  deviations (for a nominal-plant result: the documented alternative, e.g. the observer
  differentiator; for a printed number: the number after its erratum).

:func:`judge` applies the rule, in this order:

1. ``reproduced``: the printed measurement passes and the claim needs no reading that an
   errata entry records;
2. ``reproduced with deviation``: the printed one passes under such a reading (linked),
   or only the flown one passes (its deviation linked);
3. ``not reproduced``: neither passes (a missing value, e.g. a run that lost its target
   before the window, does not pass); the reason names the measured values that fail and
   the cause the docs measured;
4. ``not evaluated``: no measurement at all (no run of the claim was selected).

A measurement outside its tolerance is never ``reproduced``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

__all__ = ["Tolerance", "Measurement", "Ref", "Claim", "Verdict", "judge", "passes",
           "VERDICTS", "fmt"]  # fmt: skip

VERDICTS = ("reproduced", "reproduced with deviation", "not reproduced", "not evaluated")


def fmt(x, digits: int = 3) -> str:
    """A number for the report: 3 significant digits, '-' for None / NaN."""
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    try:
        v = float(x)
    except (TypeError, ValueError):
        return str(x)
    if not math.isfinite(v):
        return "inf" if v > 0 else ("-inf" if v < 0 else "-")
    if v != 0 and (abs(v) < 1e-3 or abs(v) >= 1e5):
        return f"{v:.{digits - 1}e}"
    return f"{v:.{digits}g}"


@dataclass(frozen=True)
class Tolerance:
    """How a measured value passes: ``value op bound``.

    Attributes:
        op: ``<``, ``<=``, ``>`` or ``>=``.
        bound: the number it is compared with.
        unit: of the value and the bound ("m", "rad", "" ...).
        ours: the thesis gives no number; the bound is ours (marked in the report).
        label: how the report writes the rule (default ``op bound unit``).
    """

    op: str
    bound: float
    unit: str = ""
    ours: bool = False
    label: str = ""

    def __post_init__(self):
        if self.op not in ("<", "<=", ">", ">="):
            raise ValueError(f"tolerance: unknown comparison {self.op!r}")

    def passes(self, value) -> bool:
        if value is None:
            return False
        v = float(value)
        if math.isnan(v):
            return False
        b = self.bound
        return {"<": v < b, "<=": v <= b, ">": v > b, ">=": v >= b}[self.op]

    def text(self) -> str:
        unit = f" {self.unit}" if self.unit else ""
        text = self.label or f"{self.op} {fmt(self.bound)}{unit}"
        return text + (" [ours]" if self.ours and "[ours]" not in text else "")


@dataclass(frozen=True)
class Measurement:
    """One profile's measurement of a claim.

    Attributes:
        value: the headline number compared with the tolerance (None: no value, e.g.
            the run ended before the window).
        checks: further conditions of the claim, (what, holds).
        note: how it was measured, and what else the report should say.
        quick: judged on the shorter horizon of ``--quick``.
    """

    value: float | None
    checks: tuple[tuple[str, bool], ...] = ()
    note: str = ""
    quick: bool = False

    def failed_checks(self) -> list[str]:
        return [what for what, ok in self.checks if not ok]


@dataclass(frozen=True)
class Ref:
    """A documented reading or deviation: the errata (or docs) entry that records it."""

    path: str  # repository-relative, e.g. docs/errata/ch3.md
    section: str  # the heading it is under
    what: str  # the deviation, in words


@dataclass(frozen=True)
class Claim:
    """One claim of the thesis (module docstring).

    Attributes:
        id: ``chN.<experiment>.<quantity>`` or ``nom.*``; chapter: ``ch3``, ``ch4``, ``ch5``.
        section: where it is (``Sec. 3.3``, ``Table 4.4``, ``Fig. 5.21`` ...); line: its
            line in the thesis text; quote: its words.
        thesis_value: the number or bound, or the statement, as the thesis gives it.
        metric: what is measured, over which window, in which unit.
        tolerance: how the headline value passes.
        measure: ``measure(ctx, profile) -> Measurement | None`` with profile
            ``printed`` or ``flown`` (None: the profile does not apply).
        runs: profile -> the run ids it reads (the plan runs them).
        reading: the errata entry without which the claim cannot be evaluated at all.
        deviation: the errata entry of what the flown profile changes.
        cause: the cause the docs measured, given when the claim is not reproduced.
        kind: quantitative, qualitative, static or diagnostic.
        figures: ids of the report's figures that show it.
        labels: column names for this claim's profiles (default "as printed", "as flown").
    """

    id: str
    chapter: str
    section: str
    line: int
    quote: str
    thesis_value: str
    metric: str
    tolerance: Tolerance
    measure: Callable
    runs: dict = field(default_factory=dict)
    reading: Ref | None = None
    deviation: Ref | None = None
    cause: str = ""
    kind: str = "qualitative"
    figures: tuple[str, ...] = ()
    labels: tuple[str, str] = ("as printed", "as flown")


@dataclass(frozen=True)
class Verdict:
    """The outcome of :func:`judge`: verdict, why, and the errata entry it rests on."""

    verdict: str
    reason: str
    ref: Ref | None = None


def passes(tolerance: Tolerance, m: Measurement | None) -> bool:
    """A measurement passes: a value inside the tolerance and every check holding."""
    return m is not None and tolerance.passes(m.value) and not m.failed_checks()


def _why_not(tolerance: Tolerance, label: str, m: Measurement | None) -> str:
    if m is None:
        return f"{label}: not run"
    if m.value is None or (isinstance(m.value, float) and math.isnan(m.value)):
        return f"{label}: no value ({m.note})" if m.note else f"{label}: no value"
    parts = []
    if not tolerance.passes(m.value):
        parts.append(f"{fmt(m.value)} is not {tolerance.text()}")
    parts += [f"{what} fails" for what in m.failed_checks()]
    return f"{label}: " + "; ".join(parts)


def judge(claim: Claim, printed: Measurement | None, flown: Measurement | None,
          cause: str | None = None) -> Verdict:
    """The verdict of ``claim`` from its two measurements (the rule of the module docstring).

    Args:
        cause: the measured cause to give when not reproduced (default ``claim.cause``).
    """
    tol = claim.tolerance
    if printed is None and flown is None:
        return Verdict("not evaluated", "none of its runs was selected")
    if passes(tol, printed):
        if claim.reading is not None:
            return Verdict("reproduced with deviation",
                           f"{claim.labels[0]} passes under a reading: {claim.reading.what}",
                           claim.reading)  # fmt: skip
        return Verdict("reproduced", f"{claim.labels[0]} passes")
    if passes(tol, flown):
        ref = claim.deviation or claim.reading
        what = f": {ref.what}" if ref is not None else ""
        return Verdict("reproduced with deviation",
                       f"only {claim.labels[1]} passes{what} "
                       f"({_why_not(tol, claim.labels[0], printed)})", ref)  # fmt: skip
    reason = "; ".join(_why_not(tol, lab, m) for lab, m in zip(claim.labels, (printed, flown),
                                                                strict=True) if m is not None)
    cause = claim.cause if cause is None else cause
    if cause and isinstance(cause, str):
        reason += f". Cause: {cause}"
    return Verdict("not reproduced", reason)
