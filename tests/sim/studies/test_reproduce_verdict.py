"""The verdict rule of `uam reproduce`: a value outside its tolerance is never reproduced."""

from __future__ import annotations

import math

import pytest

from sim.studies.reproduce.claims import CLAIMS, THRESHOLDS
from sim.studies.reproduce.experiments import all_runs
from sim.studies.reproduce.verdict import (
    VERDICTS,
    Claim,
    Measurement,
    Ref,
    Tolerance,
    judge,
    passes,
)

TOL = Tolerance("<", 0.05, "m", True)
DEV = Ref("docs/errata/ch4.md", "Specification gaps", "the robustness options")
READ = Ref("docs/errata/compare.md", "Errata", "Fig. 5.21 read as a 1-norm")


def _claim(tol=TOL, **kw) -> Claim:
    return Claim("ch4.test.claim", "ch4", "Sec. 4.4", 1807, "a small bound", "small",
                 "max |e| [m]", tol, lambda ctx, p: None, deviation=DEV,
                 cause="the measured cause", **kw)  # fmt: skip


def test_a_measured_value_outside_its_tolerance_is_not_reproduced():
    v = judge(_claim(), Measurement(0.07), Measurement(0.06))
    assert v.verdict == "not reproduced"
    assert "0.07 is not < 0.05 m [ours]" in v.reason and "the measured cause" in v.reason


@pytest.mark.parametrize("value", [0.05, 0.050000001, math.nan, math.inf, None])
def test_the_bound_itself_nan_inf_and_no_value_do_not_pass(value):
    assert judge(_claim(), Measurement(value), None).verdict == "not reproduced"


def test_printed_inside_is_reproduced_and_a_failing_check_is_not():
    assert judge(_claim(), Measurement(0.01), Measurement(0.2)).verdict == "reproduced"
    failing = Measurement(0.01, (("not growing", False),))
    v = judge(_claim(), failing, None)
    assert v.verdict == "not reproduced" and "not growing fails" in v.reason


def test_only_the_flown_profile_passing_is_a_deviation_linked_to_its_errata():
    v = judge(_claim(), Measurement(0.3), Measurement(0.02))
    assert v.verdict == "reproduced with deviation" and v.ref == DEV
    assert "only as flown passes" in v.reason


def test_a_reading_makes_a_printed_pass_a_deviation():
    v = judge(_claim(reading=READ), Measurement(0.01), None)
    assert v.verdict == "reproduced with deviation" and v.ref == READ


def test_nothing_measured_is_not_evaluated():
    assert judge(_claim(), None, None).verdict == "not evaluated"


def test_tolerance_comparisons_and_text():
    assert Tolerance(">", 1.5, "m").passes(1.6) and not Tolerance(">", 1.5, "m").passes(1.5)
    assert Tolerance(">=", 1.0).passes(1.0) and not Tolerance("<=", 0.0).passes(1e-12)
    assert Tolerance("<", 0.05, "m", True).text() == "< 0.05 m [ours]"
    with pytest.raises(ValueError, match="comparison"):
        Tolerance("!=", 1.0)
    assert not passes(Tolerance("<", 1.0), None)


def test_the_catalogue_is_complete_and_consistent():
    """63 claims with unique ids, chapters 3-5; every run a claim reads is planned; our
    thresholds are marked ours."""
    ids = [c.id for c in CLAIMS]
    assert len(ids) == 63 and len(set(ids)) == 63
    assert {c.chapter for c in CLAIMS} == {"ch3", "ch4", "ch5"}
    plan = set(all_runs(quick=False))
    for c in CLAIMS:
        for profile, runs in c.runs.items():
            assert profile in ("printed", "flown"), c.id
            assert set(runs) <= plan, (c.id, set(runs) - plan)
    ours = {v for k, (v, _, _) in THRESHOLDS.items()}
    assert ours and all(isinstance(v, float) for v in ours)
    assert set(VERDICTS) == {"reproduced", "reproduced with deviation", "not reproduced",
                             "not evaluated"}
