"""`uam compare` (Sec. 5.6): identical cases in parallel processes, tables, plots, statuses."""

from __future__ import annotations

import csv
import json
import math
import os
import tomllib

import numpy as np
import pytest

import controllers
from sim.cli.uam import main
from sim.studies.compare import TABLE_METRICS, error_sum, run_comparison
from uam_pin.errors import ConfigError


def _can_import(name: str) -> bool:
    try:
        controllers.controller_class(name)
    except ConfigError:
        return False
    return True


def _second_controller() -> str | None:
    for name in ("absc-modified", "akbsc", "udbsc", "dobsc", "absc", "ioabsc"):
        if name in controllers.CONTROLLERS and _can_import(name):
            return name
    return None


@pytest.fixture(scope="module")
def comparison(tmp_path_factory):
    """geometric + a second real controller + a registered-but-unbuilt one, jobs=2, 0.5 s."""
    second = _second_controller()
    names = ["geometric", second, "not-built-yet"] if second else ["geometric", "not-built-yet"]
    out = tmp_path_factory.mktemp("cmp") / "cmp"
    mp = pytest.MonkeyPatch()
    # A registry entry whose module does not exist: exactly what a controller that is
    # registered but not yet written looks like to the registry.
    mp.setitem(controllers.CONTROLLERS, "not-built-yet", "controllers.not_built_yet:NotBuiltYet")
    try:
        cmp = run_comparison(
            "figure8-moving-arm", names, duration=0.5, disturbance="eq4.29", jobs=2,
            out_dir=out, plots=False, log=None,
        )
    finally:
        mp.undo()
    return names, cmp


def _csv_rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_table_rows_carry_each_case_status_and_its_summary_metrics(comparison):
    names, cmp = comparison
    out = cmp.out_dir
    rows = _csv_rows(out / "comparison.csv")
    assert [r["controller"] for r in rows] == names  # requested order
    md = (out / "comparison.md").read_text()
    for name, row in zip(names, rows, strict=True):
        assert f"| {name} | {row['status']} |" in md
        if name == "not-built-yet":
            assert row["status"] == "unavailable"
            assert "not available" in row["reason"]
            assert not (out / name).exists()
            assert all(row[k] == "" for k in TABLE_METRICS)
            continue
        assert row["status"] in ("completed", "diverged")
        summary = json.loads((out / name / "summary.json").read_text())
        assert summary["status"] == row["status"]
        for key in TABLE_METRICS:
            want = summary["metrics"][key]
            if want is None:  # NaN is written as null in summary.json, empty in the csv
                assert row[key] == ""
            else:
                assert float(row[key]) == want  # full precision, not rounded
        case = next(c for c in cmp.cases if c.controller == name)
        assert case.metrics["rms_position_error_m"] == summary["metrics"]["rms_position_error_m"]


def test_cases_ran_in_worker_processes(comparison):
    names, cmp = comparison
    ran = [c for c in cmp.cases if c.status != "unavailable"]
    assert ran and all(c.worker_pid is not None and c.worker_pid != os.getpid() for c in ran)
    assert all(c.worker_pid is None for c in cmp.cases if c.status == "unavailable")


def test_cases_share_the_config_except_the_controller(comparison):
    names, cmp = comparison
    ran = [n for n in names if n != "not-built-yet"]
    configs = []
    for name in ran:
        with open(cmp.out_dir / name / "config.toml", "rb") as fh:
            configs.append(tomllib.load(fh))
    for name, cfg in zip(ran, configs, strict=True):
        assert cfg["controller"] == name
        assert cfg["disturbance"] == "eq4.29" and cfg["duration"] == 0.5
    # The only other difference allowed: the measured full-simulator overrides of the
    # Ch. 5 designs (backstepping_common.FULL_SIMULATOR_GAINS), which `uam run` applies too.
    from controllers.backstepping_common import FULL_SIMULATOR_GAINS

    for name, cfg in zip(ran, configs, strict=True):
        assert cfg.get("gains", {}) == FULL_SIMULATOR_GAINS.get(name, {})
    base = {k: v for k, v in configs[0].items() if k not in ("controller", "gains")}
    for cfg in configs[1:]:
        assert {k: v for k, v in cfg.items() if k not in ("controller", "gains")} == base
    # identical reference and initial state in the logged data
    arrays = [np.load(cmp.out_dir / n / "result.npz") for n in ran]
    for a in arrays[1:]:
        np.testing.assert_array_equal(a["p_ref_ned"], arrays[0]["p_ref_ned"])
        np.testing.assert_array_equal(a["p_ned"][0], arrays[0]["p_ned"][0])


def test_comparison_plots_exist_and_error_sum_is_the_l1_norm_and_its_integral(comparison):
    names, cmp = comparison
    for name in ("paths_2d.png", "paths_2d_panels.png", "error_sum.png"):
        path = cmp.out_dir / name
        assert path.is_file() and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert path.stat().st_size > 10_000
    with np.load(cmp.out_dir / "geometric" / "result.npz") as npz:
        a = {k: npz[k] for k in npz.files}
    s, cum = error_sum(a)
    e = a["p_ned"] - a["p_ref_ned"]
    k = len(s) // 2
    assert s[k] == pytest.approx(abs(e[k, 0]) + abs(e[k, 1]) + abs(e[k, 2]), rel=1e-14)
    assert cum[0] == 0.0 and np.all(np.diff(cum) >= 0)
    # the 1-norm dominates the 2-norm, so its integral bounds the run's int |e| dt
    metric = next(c for c in cmp.cases if c.controller == "geometric").metrics
    assert cum[-1] >= metric["integral_abs_position_error_m_s"] * (1 - 1e-2)
    assert cum[-1] <= math.sqrt(3) * metric["integral_abs_position_error_m_s"] * (1 + 1e-2)


def test_unknown_controller_is_an_error_before_any_output(tmp_path):
    out = tmp_path / "never"
    with pytest.raises(ConfigError, match="'nosuchctl'"):
        run_comparison("figure8-moving-arm", ["geometric", "nosuchctl"], duration=0.5,
                       out_dir=out, log=None)
    assert not out.exists()
    rc = main(["compare", "--controllers", "geometric,nosuchctl", "--duration", "0.5",
               "--out", str(out), "--quiet"])
    assert rc == 2 and not out.exists()


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"controllers": ["geometric", "geometric"]}, "listed twice"),
        ({"controllers": "geometric", "disturbance": "eq9.99"}, "eq9.99"),
        ({"controllers": "geometric", "jobs": 0}, "jobs"),
        ({"controllers": ""}, "at least one"),
    ],
)
def test_bad_options_are_errors_before_any_output(tmp_path, kwargs, match):
    out = tmp_path / "never"
    with pytest.raises(ConfigError, match=match):
        run_comparison("figure8-moving-arm", duration=0.5, out_dir=out, log=None, **kwargs)
    assert not out.exists()


@pytest.mark.parametrize(
    ("args", "words"),
    [
        # each case was a 'failed' row before, with the reason only in comparison.md
        (["ibvs-line", "--controllers", "geometric"], ["ibvs-line is flown only by the image"]),
        # a worker's _ArrayMemoryError before; what `uam run` says now
        (["hover", "--controllers", "geometric", "--duration", "1e9"],
         ["duration = 1e+09 s", "TiB in memory"]),  # fmt: skip
    ],
    ids=["ibvs-scenario", "duration-1e9"],
)
def test_the_cli_refuses_what_uam_run_refuses_before_any_output(tmp_path, capsys, args, words):
    out = tmp_path / "never"
    assert main(["compare", *args, "--out", str(out), "--quiet", "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("uam: error: ") and err.count("\n") == 1, err
    for word in words:
        assert word in err, err
    assert not out.exists()


def test_unknown_scenario_is_an_error_before_any_output(tmp_path):
    out = tmp_path / "never"
    with pytest.raises(ConfigError, match="no-such-scenario"):
        run_comparison("no-such-scenario", "geometric", out_dir=out, log=None)
    mp = pytest.MonkeyPatch()
    mp.setitem(controllers.CONTROLLERS, "not-built-yet", "controllers.not_built_yet:NotBuiltYet")
    try:  # even when no case would run
        with pytest.raises(ConfigError, match="no-such-scenario"):
            run_comparison("no-such-scenario", "not-built-yet", out_dir=out, log=None)
    finally:
        mp.undo()
    assert not out.exists()


def test_cli_prints_one_line_per_controller_and_the_folder(tmp_path, capsys):
    out = tmp_path / "cli"
    # hover's own disturbance is "none"
    rc = main(["compare", "hover", "--controllers", "geometric", "--duration", "0.3",
               "--disturbance", "scenario", "--jobs", "1", "--no-plots", "--out", str(out)])
    text = capsys.readouterr().out
    assert rc == 0
    lines = text.strip().splitlines()
    assert lines[-1].startswith(f"-> {out}")
    assert lines[-2].split()[:2] == ["geometric", "completed"]
    rows = _csv_rows(out / "comparison.csv")
    summary = json.loads((out / "geometric" / "summary.json").read_text())
    assert float(rows[0]["rms_position_error_m"]) == summary["metrics"]["rms_position_error_m"]
    assert f"{summary['metrics']['rms_position_error_m']:.4f}" in lines[-2]
    with open(out / "geometric" / "config.toml", "rb") as fh:
        assert tomllib.load(fh)["disturbance"] == "none"


def test_ch5_family_shares_the_table_5_1_gains_the_comparison_relies_on():
    """Sec. 5.6 "same gains" (printed "Table 3.3", meant: Table 5.1) holds by default."""
    from controllers.backstepping_common import TABLE_5_1

    shared = ("k1", "k2", "k3", "k4", "k_psi1")
    J = np.diag([0.03, 0.03, 0.05])
    checked = 0
    for name in ("absc", "absc-modified", "akbsc", "udbsc", "dobsc"):
        if not _can_import(name):
            continue
        ctrl = controllers.make_controller(name, 1.8, J)
        for key in shared:  # scalar, or the value on every axis (k4 is diag (3,))
            assert np.all(np.asarray(ctrl.gains[key]) == TABLE_5_1[key]), (name, key)
        if name.startswith("absc"):
            for key in ("k_df", "lambda", "k_dtau", "k_psi2"):
                if key in ctrl.gains:
                    assert np.all(np.asarray(ctrl.gains[key]) == TABLE_5_1[key]), (name, key)
            np.testing.assert_array_equal(ctrl.gains["Gamma"], TABLE_5_1["Gamma"])
        checked += 1
    assert checked >= 1


def test_a_diverging_case_is_a_table_row_with_its_reason_and_partial_metrics(tmp_path):
    """A 2 deg tilt bound: the figure-8 from p(0) = [-2, 2, 0] m exceeds it at once."""
    out = tmp_path / "div"
    cmp = run_comparison("figure8-moving-arm", "geometric", duration=0.5, jobs=1, out_dir=out,
                         plots=False, overrides={"max_tilt_deg": 2.0}, log=None)
    (case,) = cmp.cases
    assert case.status == "diverged" and "tilt" in case.reason
    summary = json.loads((out / "geometric" / "summary.json").read_text())
    assert summary["status"] == "diverged"
    assert case.metrics["simulated_time_s"] < 0.5
    assert case.metrics["max_position_error_m"] == summary["metrics"]["max_position_error_m"]
    md = (out / "comparison.md").read_text()
    assert "| geometric | diverged |" in md and case.reason in md
    (row,) = _csv_rows(out / "comparison.csv")
    assert row["status"] == "diverged" and row["reason"] == case.reason


def test_per_controller_settings_reach_only_their_case(tmp_path):
    """The printed set-up of Sec. 5.6 needs options of one design (IOABSC's thesis-exact
    laws) next to keys for every case (ideal actuators)."""
    out = tmp_path / "cmp"
    rc = main(["compare", "--controllers", "geometric,ioabsc", "--duration", "0.2", "--jobs",
               "1", "--set", 'actuators="ideal"', "--set-for",
               "ioabsc:controller_options.thesis_exact=true", "--out", str(out), "--quiet",
               "--no-plots"])  # fmt: skip
    assert rc == 0
    cfg = {n: tomllib.loads((out / n / "config.toml").read_text()) for n in ("geometric", "ioabsc")}
    assert cfg["geometric"]["actuators"] == cfg["ioabsc"]["actuators"] == "ideal"
    assert cfg["ioabsc"]["controller_options"] == {"thesis_exact": True}
    assert cfg["geometric"]["controller_options"] == {}
    bad = tmp_path / "never"
    assert main(["compare", "--controllers", "geometric", "--set-for",
                 "ioabsc:controller_options.thesis_exact=true", "--out", str(bad)]) == 2
    assert not bad.exists()
