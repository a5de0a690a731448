"""Sweeps on batches: each case of a batch is bitwise the case run alone (its result.npz,
its summary.json and its row, but for the wall clock), and the packing."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sim.studies.sweep import (
    WALL_CLOCK_METRICS,
    expand_cases,
    load_spec,
    pack_cases,
    parse_spec,
    run_case,
    run_cases_batch,
    run_sweep,
)
from sim.studies.sweep_report import read_table
from uam_pin.errors import SweepSpecError

#: Wall-clock fields of a summary.json.
WALL_CLOCK_SUMMARY = ("created_utc",)

SPEC = {
    "sweep": {"scenario": "hover", "controller": ["geometric", "absc-modified"], "seed": 4,
              "samples": 2},
    "base": {"duration": 0.3, "output_rate": 100.0},
    "grid": {"disturbance": ["none", "eq4.29+4.30"], "max_tilt_deg": [90.0, 4.0]},
    "random": {"initial.eta_offset": {"uniform": [-0.1, 0.1]},
               "arm": {"choice": ["thesis", "none"]}},
    "controllers": {"absc-modified": {"random": {
        "controller_options.mass_factor0": {"uniform": [0.6, 1.4]}}}},
}  # fmt: skip


def _summary(path):
    data = json.loads(path.read_text())
    for key in WALL_CLOCK_SUMMARY:
        data.pop(key)
    for key in WALL_CLOCK_METRICS:
        data["metrics"].pop(key)
    return data


def _row(record):
    out = {k: v for k, v in record.items()
           if k not in ("wall_time_s", "cpu_time_s", "batch_size", "host", "pid")}  # fmt: skip
    out["metrics"] = {k: v for k, v in record["metrics"].items() if k not in WALL_CLOCK_METRICS}
    return out


@pytest.fixture(scope="module")
def batched(tmp_path_factory):
    spec = parse_spec(SPEC, "batches.toml")
    out = tmp_path_factory.mktemp("batched")
    return spec, out, run_sweep(spec, out, workers=0, progress=False, report=False)


def test_the_cases_ran_in_batches_of_mixed_arms_disturbances_and_outcomes(batched):
    spec, _, result = batched
    records = result.records
    assert len(records) == 16
    assert max(r["batch_size"] for r in records) > 2
    statuses = {r["status"] for r in records}
    assert {"completed", "diverged"} <= statuses  # the 4 deg tilt bound trips some


def test_each_case_of_a_batch_is_bitwise_the_case_alone(batched, tmp_path):
    spec, out, result = batched
    by_id = {r["case_id"]: r for r in result.records}
    for case in expand_cases(spec):
        alone = run_case(case, str(tmp_path), keep_runs=True)
        a, b = out / "cases" / case.case_id, tmp_path / case.case_id
        assert _row(alone) | {"success": by_id[case.case_id]["success"]} == _row(
            by_id[case.case_id])
        with np.load(a / "result.npz") as ra, np.load(b / "result.npz") as rb:
            assert sorted(ra.files) == sorted(rb.files)
            for key in ra.files:
                assert np.array_equal(ra[key], rb[key], equal_nan=True), (case.case_id, key)
        assert _summary(a / "summary.json") == _summary(b / "summary.json")
        assert (a / "config.toml").read_bytes() == (b / "config.toml").read_bytes()


def test_the_batch_size_bounds_the_batches_and_changes_nothing(batched, tmp_path):
    spec, _, result = batched
    small = run_sweep(spec, tmp_path / "small", workers=0, progress=False, report=False,
                      batch_size=3)  # fmt: skip
    assert max(r["batch_size"] for r in small.records) == 3
    assert [_row(r) for r in small.records] == [_row(r) for r in result.records]


def test_packing_groups_what_steps_in_lockstep():
    cases = expand_cases(parse_spec(SPEC))
    batches = pack_cases(cases, 5)
    assert sorted(c.index for b in batches for c in b) == list(range(len(cases)))
    for batch in batches:
        assert len(batch) <= 5
        assert len({(c.controller, c.config_data.get("arm")) for c in batch}) == 1
    assert [len(b) for b in batches] == sorted((len(b) for b in batches), reverse=True)
    with pytest.raises(SweepSpecError, match="batch-size"):
        run_sweep(parse_spec(SPEC), "unused", batch_size=0)


def test_no_run_folders_and_the_report_work_on_batches(tmp_path):
    spec = parse_spec(SPEC)
    result = run_sweep(spec, tmp_path / "s", workers=0, progress=False, keep_runs=False)
    assert not any((tmp_path / "s" / "cases" / r["case_id"] / "result.npz").exists()
                   for r in result.records)  # fmt: skip
    assert all((tmp_path / "s" / "cases" / r["case_id"] / "case.json").is_file()
               for r in result.records)  # fmt: skip
    rows = read_table(result.table)
    assert len(rows) == 16 and "batch_size" in rows[0]


def test_a_batch_without_run_folders_writes_nothing_and_gives_the_same_rows(batched, tmp_path):
    spec, _, result = batched
    by_id = {r["case_id"]: r for r in result.records}
    cases = expand_cases(spec)
    (tmp_path / "cases").mkdir()
    bare = run_cases_batch(cases, str(tmp_path / "cases"), keep_runs=False)
    assert [_row(r) for r in bare] == [
        {k: v for k, v in _row(by_id[c.case_id]).items() if k != "success"} for c in cases]
    assert not any((tmp_path / "cases").iterdir())
    assert {r["status"] for r in bare} >= {"completed", "diverged"}


def test_the_monte_carlo_example_is_1000_cases_in_full_batches():
    path = Path(__file__).resolve().parents[2] / "examples" / "monte_carlo_figure8.toml"
    cases = expand_cases(load_spec(path))
    assert len(cases) == 1000 and cases[0].config_data["duration"] == 30.0
    batches = pack_cases(cases, 32)
    assert [len(b) for b in batches] == [32] * 31 + [8]  # one controller, arm, time grid
