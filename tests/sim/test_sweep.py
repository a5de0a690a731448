"""`uam sweep`: spec parsing, deterministic expansion, local pool vs Dask LocalCluster,
resume, and failing cases recorded as rows.

The 54-case example spec runs twice (process pool with 2 workers, then a 2-worker
Dask LocalCluster on 127.0.0.1) with 0.05 s cases, so the whole file stays < 60 s.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from sim.scenarios.config import RunConfig
from sim.scenarios.registry import scenario_config
from sim.studies.sweep import WALL_CLOCK_METRICS, expand_cases, load_spec, parse_spec, run_sweep
from sim.studies.sweep_report import read_table
from uam_pin.errors import SweepSpecError

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "sweep_example.toml"
SHORT = {"duration": 0.05, "output_rate": 100.0}


def _spec(**sections) -> dict:
    data = {"sweep": {"scenario": "hover", "controller": "geometric", "seed": 1}}
    for key, value in sections.items():
        if key == "sweep":
            data["sweep"].update(value)
        else:
            data[key] = value
    return data


@pytest.mark.parametrize(
    "sections, key",
    [
        ({"sweep": {"scenario": "nowhere"}}, "sweep.scenario"),
        ({"sweep": {"controller": ["geometric", "nope"]}}, "nope"),
        ({"sweep": {"samples": 0}}, "sweep.samples"),
        ({"sweep": {"seed": -3}}, "sweep.seed"),
        ({"sweep": {"colour": "red"}}, "colour"),
        ({"grid": {"wind_speed": [1, 2]}}, "wind_speed"),
        ({"grid": {"gains.k_x": []}}, "gains.k_x"),
        ({"grid": {"initial.q_offset": [0.1]}}, "initial.q_offset"),
        ({"grid": {"initial.p_ned_offset": [[0.1, 0.2]]}}, "initial.p_ned_offset"),
        ({"grid": {"controller": ["geometric"]}}, "sweep.controller"),
        ({"grid": {"duration.x": [1.0]}}, "duration.x"),
        ({"random": {"gains.k_x": {"uniform": [2.0, 1.0]}}}, "gains.k_x"),
        ({"random": {"gains.k_v": {"gauss": [0, 1]}}}, "gains.k_v"),
        ({"random": {"gains.k_v": {"loguniform": [0.0, 1.0]}}}, "gains.k_v"),
        ({"random": {"gains.k_v": {"normal": [1.0, -1.0]}}}, "gains.k_v"),
        ({"success": {"final_position_error_m": -1}}, "success.final_position_error_m"),
        ({"controllers": {"dobsc": {"base": {}}}}, "controllers.dobsc"),
        ({"controllers": {"geometric": {"grd": {}}}}, "grd"),
        ({"base": {"durration": 1.0}}, "durration"),
        ({"extra": {}}, "extra"),
    ],
)
def test_spec_errors_name_the_key(sections, key):
    with pytest.raises(SweepSpecError) as info:
        parse_spec(_spec(**sections), "bad.toml")
    assert key in str(info.value) and "bad.toml" in str(info.value)


def test_spec_file_errors(tmp_path):
    with pytest.raises(SweepSpecError, match="not found"):
        load_spec(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[sweep\nscenario = 1")
    with pytest.raises(SweepSpecError, match="not valid TOML"):
        load_spec(bad)
    with pytest.raises(SweepSpecError, match=r"\[sweep\]"):
        parse_spec({"grid": {"disturbance": ["none"]}})


def test_example_spec_expands_deterministically():
    spec = load_spec(EXAMPLE)
    a, b = expand_cases(spec), expand_cases(load_spec(EXAMPLE))
    assert len(a) >= 50
    assert [(c.case_id, c.seed, c.params) for c in a] == [(c.case_id, c.seed, c.params) for c in b]
    assert len({c.case_id for c in a}) == len(a)
    assert len({c.seed for c in a}) == len(a)  # each case its own seed
    start = np.array(scenario_config("hover")["initial"]["p_ned"])
    by_sample: dict[int, list] = {}
    for c in a:
        cfg = RunConfig.from_dict(c.config_data)  # every case is a valid run config
        assert cfg["controller"] == c.controller and cfg["seed"] == c.seed
        assert cfg["duration"] == 10.0 and cfg["settle_time"] == 8.0
        offset = np.array(c.params["initial.p_ned_offset"])
        assert np.all(np.abs(offset) <= 0.6)
        np.testing.assert_allclose(cfg["initial"]["p_ned"], start + offset, rtol=0, atol=1e-15)
        by_sample.setdefault(c.sample, []).append(c)
    # common random numbers: one draw per sample, shared by every controller/disturbance
    for cases in by_sample.values():
        draws = {json.dumps(c.params["initial.eta_offset"]) for c in cases}
        assert len(draws) == 1
    first_draws = {json.dumps(cs[0].params["initial.eta_offset"]) for cs in by_sample.values()}
    assert len(first_draws) == len(by_sample)
    # per-controller axes only on their controller
    for c in a:
        assert ("gains.k_x" in c.params) == (c.controller == "geometric")
        if c.controller == "absc-modified":
            assert 0.5 <= c.params["controller_options.mass_factor0"] <= 1.5
    # another spec seed gives other draws
    other = expand_cases(
        parse_spec({**_toml(EXAMPLE), "sweep": {**_toml(EXAMPLE)["sweep"], "seed": 7}})
    )
    assert other[0].params["initial.p_ned_offset"] != a[0].params["initial.p_ned_offset"]


def _toml(path):
    import tomllib

    return tomllib.loads(Path(path).read_text())


def _comparable(records):
    out = {}
    for r in records:
        metrics = {k: v for k, v in r["metrics"].items() if k not in WALL_CLOCK_METRICS}
        out[r["case_id"]] = (r["status"], r["reason"], metrics)
    return out


@pytest.fixture(scope="module")
def pool_sweep(tmp_path_factory):
    spec = load_spec(EXAMPLE, SHORT)
    out = tmp_path_factory.mktemp("sweep") / "pool"
    return spec, run_sweep(spec, out, workers=2, progress=False)


def test_example_sweep_runs_on_a_process_pool(pool_sweep):
    spec, result = pool_sweep
    n = len(expand_cases(spec))
    assert n >= 50 and result.ran == n and result.skipped == 0
    assert len({r["pid"] for r in result.records}) == 2  # really 2 worker processes
    odd = [(r["status"], r["reason"]) for r in result.records if r["status"] != "completed"]
    assert not odd, odd[:3]
    for r in result.records:
        m = r["metrics"]
        assert math.isclose(m["simulated_time_s"], 0.05, abs_tol=1e-9)
        assert 0 <= m["final_position_error_m"] <= m["max_position_error_m"]
        # 0.05 s cannot remove an initial offset of ~0.3-0.9 m: every case misses the bounds
        offset = np.linalg.norm(r["params"]["initial.p_ned_offset"])
        assert m["final_position_error_m"] > 0.5 * offset
        assert r["success"] is False
    rows = read_table(result.table)
    assert len(rows) == n
    assert {
        "disturbance",
        "initial.eta_offset.norm",
        "gains.k_x",
        "status",
        "final_position_error_m",
    } <= set(rows[0])
    assert [int(row["index"]) for row in rows] == list(range(n))
    report = result.report.read_text()
    for ctrl in spec.controllers:
        assert f"### `{ctrl}`" in report
    assert "`disturbance`" in report
    assert {p.name for p in result.plots} == {"errors_by_controller.png", "success_vs_axes.png"}
    assert all(p.stat().st_size > 5000 for p in result.plots)
    for r in result.records[:3]:
        run_dir = result.out_dir / "cases" / r["case_id"]
        assert (run_dir / "summary.json").is_file() and (run_dir / "result.npz").is_file()


def test_example_sweep_on_a_local_dask_cluster_gives_identical_metrics(pool_sweep, tmp_path):
    distributed = pytest.importorskip("distributed")
    spec, local = pool_sweep
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
    ) as cluster:
        result = run_sweep(
            spec,
            tmp_path / "dask",
            scheduler=cluster.scheduler_address,
            progress=False,
            report=False,
        )
    assert result.ran == len(local.records)
    assert _comparable(result.records) == _comparable(local.records)
    assert not {r["pid"] for r in result.records} & {r["pid"] for r in local.records}


def test_resume_skips_recorded_cases(pool_sweep):
    spec, first = pool_sweep
    out = first.out_dir
    mtimes = {p: p.stat().st_mtime_ns for p in out.glob("cases/*/case.json")}
    again = run_sweep(spec, out, workers=2, progress=False, report=False)
    assert again.ran == 0 and again.skipped == len(first.records)
    assert {p: p.stat().st_mtime_ns for p in out.glob("cases/*/case.json")} == mtimes
    for r in first.records[5:7]:
        (out / "cases" / r["case_id"] / "case.json").unlink()
    third = run_sweep(spec, out, workers=0, progress=False)
    assert third.ran == 2 and third.skipped == len(first.records) - 2
    assert _comparable(third.records) == _comparable(first.records)
    # a changed base value makes other cases (an id hashes the full config): nothing is reused
    changed = expand_cases(load_spec(EXAMPLE, {**SHORT, "duration": 0.03}))
    assert not {c.case_id for c in changed} & {r["case_id"] for r in first.records}


def test_failing_cases_become_rows(tmp_path):
    spec = parse_spec(
        _spec(
            sweep={"controller": ["geometric", "absc-modified"]},
            base={**SHORT, "max_tilt_deg": 20.0},
            grid={"initial.eta_offset": [[0.0, 0.0, 0.0], [0.6, 0.0, 0.0]]},
            success={"final_position_error_m": 0.05},
            controllers={
                "geometric": {"grid": {"gains.k_x": [16.0, -1.0]}},
                "absc-modified": {"grid": {"controller_options.no_such_option": [1.0]}},
            },
        )
    )
    result = run_sweep(spec, tmp_path / "fail", workers=0, progress=False)
    rows = {
        (r["controller"], tuple(r["params"]["initial.eta_offset"]), r["params"].get("gains.k_x")): r
        for r in result.records
    }
    assert len(result.records) == 6
    ok = rows[("geometric", (0.0, 0.0, 0.0), 16.0)]
    assert ok["status"] == "completed" and ok["success"] is True
    assert ok["metrics"]["final_position_error_m"] < 1e-9  # starts on the set-point
    tilted = rows[("geometric", (0.6, 0.0, 0.0), 16.0)]
    assert tilted["status"] == "diverged" and "t = 0.000" in tilted["reason"]
    for eta in ((0.0, 0.0, 0.0), (0.6, 0.0, 0.0)):
        bad_gain = rows[("geometric", eta, -1.0)]
        assert bad_gain["status"] == "error" and "k_x" in bad_gain["reason"]
        bad_opt = rows[("absc-modified", eta, None)]
        # absc-modified takes keyword options: Python's TypeError, recorded as "failed"
        assert bad_opt["status"] in ("error", "failed") and "no_such_option" in bad_opt["reason"]
    assert sum(r["success"] for r in result.records) == 1
    report = result.report.read_text()
    assert "### `geometric`: 3 of 4 cases fail" in report
    assert "### `absc-modified`: 2 of 2 cases fail" in report
    assert "-1: 2/2" in report  # the bad gain fails on every eta
    assert "no_such_option" in report
    csv_rows = read_table(result.table)
    assert {"completed", "diverged", "error"} <= {row["status"] for row in csv_rows}
    # error rows are persisted too: a rerun skips them unless asked to retry
    assert run_sweep(spec, tmp_path / "fail", workers=0, progress=False, report=False).ran == 0
    retry = run_sweep(
        spec, tmp_path / "fail", workers=0, progress=False, report=False, retry_failed=True
    )
    assert retry.ran == 4  # 2 bad gains + 2 bad options; the diverged case is kept


def test_cli_dry_run_and_bad_spec(tmp_path, capsys):
    from sim.cli.uam import main

    assert main(["sweep", str(EXAMPLE), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert out.strip().endswith(f"{len(expand_cases(load_spec(EXAMPLE)))} cases")
    bad = tmp_path / "bad.toml"
    bad.write_text(
        '[sweep]\nscenario = "hover"\ncontroller = "geometric"\n[grid]\n"gains.k_x" = 3.0\n'
    )
    assert main(["sweep", str(bad), "--dry-run"]) == 2
    assert "grid.'gains.k_x'" in capsys.readouterr().err


def test_cli_runs_and_resumes(tmp_path, capsys):
    from sim.cli.uam import main

    spec = tmp_path / "tiny.toml"
    spec.write_text(
        '[sweep]\nscenario = "hover"\ncontroller = "geometric"\nseed = 3\n'
        "[base]\nduration = 0.05\n"
        '[grid]\n"initial.p_ned_offset" = [0.0, [0.1, 0.0, 0.0]]\n'
        "[success]\nfinal_position_error_m = 0.05\n"
    )
    args = ["sweep", str(spec), "--out", str(tmp_path / "out"), "--workers", "0", "--quiet"]
    assert main(args) == 0
    assert "2 cases (2 run, 0 already recorded)" in capsys.readouterr().out
    assert main(args) == 0
    assert "2 cases (0 run, 2 already recorded)" in capsys.readouterr().out
    rows = read_table(tmp_path / "out" / "cases.csv")
    # on the set-point: zero error, success; 0.1 m off after 0.05 s: still > 0.05 m off
    assert [row["success"] for row in rows] == ["True", "False"]
    assert float(rows[0]["final_position_error_m"]) < 1e-9
    assert float(rows[1]["final_position_error_m"]) > 0.05
