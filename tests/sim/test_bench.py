"""``uam bench``: structure and consistency of its output (no timing thresholds).

Timings on a shared machine are not assertable; what is: every registered
controller is either measured or skipped with a reason, the statistics are
ordered (min <= median <= max), the ratio and the real-time factor are the
quotients they claim to be, the ``batch`` list holds every (law, K, integrator,
truth, threads) asked for, and bench.json round-trips.
"""

from __future__ import annotations

import json
import time

import pytest

from controllers import CONTROLLERS
from sim.cli.uam import main
from sim.studies.bench import BATCH_VARIANTS, gym_throughput, measure_startup, run_bench, stats

BATCH_KEYS = {"uam", "arm", "controller", "integrator", "batch_size", "threads", "truth",
              "time", "steps", "per_vehicle_step_us", "aba_us", "ratio_to_aba"}  # fmt: skip


def _check_stats(s: dict) -> None:
    assert set(s) == {"median", "min", "max", "n"}
    assert s["n"] >= 1
    assert 0.0 < s["min"] <= s["median"] <= s["max"]


def test_stats_of_known_numbers():
    s = stats([3.0, 1.0, 2.0, 10.0])
    assert s == {"median": 2.5, "min": 1.0, "max": 10.0, "n": 4}


def test_quick_bench_writes_consistent_json(tmp_path, capsys):
    out = tmp_path / "bench.json"
    code = main(
        ["bench", "--quick", "--no-startup", "--no-gym", "--controllers", "geometric,absc-modified",
         "--out", str(out), "--markdown", "--batch-sizes", "1,3"]
    )  # fmt: skip
    assert code == 0
    data = json.loads(out.read_text())
    assert data["machine"]["cores"] >= 1 and data["machine"]["cpu"]
    assert data["settings"]["quick"] is True
    rows = data["closed_loop"]
    measured = {(r["uam"], r["integrator"], r["controller"]) for r in rows}
    skipped = {s["controller"] for s in data["skipped"]}
    for uam in ("thesis-8dof", "so101-12dof"):
        for integrator in ("rk4", "euler"):
            for name in ("geometric", "absc-modified"):
                assert (uam, integrator, name) in measured or name in skipped
    nv = {r["uam"]: r["nv"] for r in rows}
    assert nv.get("thesis-8dof", 8) == 8 and nv.get("so101-12dof", 12) == 12
    for r in rows:
        for key in ("step_us", "step_wall_us", "aba_us", "ratio_to_aba", "rtf_1khz"):
            _check_stats(r[key])
        # the ratio is per repetition, so its median lies within the quotient bounds
        lo = r["step_us"]["min"] / r["aba_us"]["max"]
        hi = r["step_us"]["max"] / r["aba_us"]["min"]
        assert lo * (1 - 1e-12) <= r["ratio_to_aba"]["median"] <= hi * (1 + 1e-12)
        assert r["rtf_1khz"]["max"] == pytest.approx(1000.0 / r["step_us"]["min"])
        # a closed-loop step does at least four ABA calls (RK4) or one (Euler)
        assert r["ratio_to_aba"]["median"] > (4.0 if r["integrator"] == "rk4" else 1.0)
    _check_batch(data["batch"], ("geometric", "absc-modified"), (1, 3))
    text = capsys.readouterr().out
    assert "| UAM | integrator | controller |" in text and f"wrote {out}" in text
    assert "| controller | integrator | truth | threads | K |" in text


def _check_batch(rows, laws, sizes):
    """Every (law, K, variant) once, with consistent statistics (quick mode: 50 steps)."""
    seen = [(r["controller"], r["batch_size"], r["integrator"], r["truth"], r["threads"])
            for r in rows]  # fmt: skip
    want = [(law, K, *v) for law in laws for K in sizes for v in BATCH_VARIANTS]
    assert sorted(seen) == sorted(want)
    for r in rows:
        assert set(r) == BATCH_KEYS
        assert (r["uam"], r["arm"], r["steps"]) == ("thesis-8dof", "thesis", 50)
        assert r["time"] == ("cpu" if r["threads"] == 1 else "wall")
        for key in ("per_vehicle_step_us", "aba_us", "ratio_to_aba"):
            _check_stats(r[key])
        lo = r["per_vehicle_step_us"]["min"] / r["aba_us"]["max"]
        hi = r["per_vehicle_step_us"]["max"] / r["aba_us"]["min"]
        assert lo * (1 - 1e-12) <= r["ratio_to_aba"]["median"] <= hi * (1 + 1e-12)
        # a vehicle-step of RK4 holds four ABA columns, each at least 0.4 of a bare aba
        if r["integrator"] == "rk4" and r["threads"] == 1:
            assert r["ratio_to_aba"]["min"] > 1.6


def test_every_registered_controller_is_measured_or_skipped():
    data = run_bench(
        quick=True, arms=(("thesis-8dof", "thesis"),), integrators=("euler",),
        startup=False, batch=False, gym=False, echo=lambda *_: None,
    )  # fmt: skip
    assert data["batch"] == []
    measured = {r["controller"] for r in data["closed_loop"]}
    skipped = {s["controller"] for s in data["skipped"]}
    assert set(CONTROLLERS) <= measured | skipped
    for s in data["skipped"]:
        assert s["reason"]


def test_startup_measurement_runs_the_command(tmp_path):
    result = measure_startup(repeat=1, cold=False)
    assert result["command"].startswith("uam run hover --duration 1")
    _check_stats(result["warm_s"])
    assert "cold_s" not in result


def test_the_gym_entry_counts_env_steps_per_cpu_second():
    row = gym_throughput(num_envs=4, steps=3, repeat=2, integrator="rk4")
    assert {"env_id", "num_envs", "substeps", "env_steps_per_s"} <= set(row)
    assert (row["env_id"], row["num_envs"], row["substeps"]) == ("uam-pin/Figure8-v0", 4, 10)
    _check_stats(row["env_steps_per_s"])
    _check_stats(row["vehicle_step_us"])
    # env-steps/s x us per vehicle-step = 1e6 / substeps, repetition by repetition
    assert row["env_steps_per_s"]["max"] * row["vehicle_step_us"]["min"] == pytest.approx(1e5)
    assert row["env_steps_timed"] == 4 * 3 * 2


def test_an_unknown_controller_is_refused_before_the_measurements(tmp_path, capsys):
    """Before: one 'skip' line, then minutes of measuring the others and bench.json."""
    out = tmp_path / "bench.json"
    assert main(["bench", "--quick", "--controllers", "geometric,absc-modifed", "--out",
                 str(out)]) == 2  # fmt: skip
    err = capsys.readouterr().err
    assert err.startswith("uam: error: --controllers: unknown controller(s) 'absc-modifed'")
    assert "absc-modified" in err and not out.exists()


@pytest.mark.parametrize("out", ["/proc/x.json", "FOLDER"], ids=["unwritable", "folder"])
def test_an_unwritable_out_is_refused_before_the_measurements(tmp_path, capsys, out):
    """Before: minutes of measuring, then an error when bench.json was written."""
    out = str(tmp_path) if out == "FOLDER" else out
    started = time.monotonic()
    assert main(["bench", "--quick", "--out", out]) == 2
    assert time.monotonic() - started < 5
    err = capsys.readouterr().err
    assert err.startswith(f"uam: error: {out}: ") and err.count("\n") == 1, err
    assert "cannot write it" in err or "is a folder, not a file" in err
    assert not list(tmp_path.glob(".*.tmp"))
