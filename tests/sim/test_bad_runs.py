"""Runs that cannot be what they claim are refused up front, naming the key (issue 15).

Each case goes through ``uam run`` as a user types it and must end with exit 2,
one ``uam: error:`` line that names the key (and what would fix it), and no run
folder at all.
"""

from __future__ import annotations

import pytest

from sim.cli.uam import main

CASES = [
    # 0 s simulated, "nan x real time" before
    (["hover", "--dt", "2", "--duration", "1"], ["dt = 2 s is longer than duration = 1 s"]),
    (["hover", "--duration", "1", "--set", "settle_time=-1"], ["settle_time must be", ">= 0"]),
    (["hover", "--duration", "1", "--set", "output_rate=0.5"], ["output_rate = 0.5 Hz"]),
    # an _ArrayMemoryError traceback before; the memory and how to lower the rate now
    (
        ["hover", "--duration", "1e9"],
        ["duration = 1e+09 s", "TiB in memory", "--set output_rate="],
    ),
    (["ibvs-line", "--duration", "1e9"], ["duration = 1e+09 s", "lower duration"]),
    # flew the IBVS law while the CLI line said geometric
    (["ibvs-line", "--controller", "geometric"], ["'ibvs', not 'geometric'"]),
    # a numpy ValueError traceback before
    (["ibvs-line", "--seed", "-1"], ["seed must be >= 0", "got -1"]),
    # refused once config.toml was written, before (the vehicle was built at fly time)
    (["ibvs-line", "--set", "ibvs.focal_error=nan"], ["ibvs.focal_error = nan", "> -1"]),
    (["ibvs-line", "--set", "ibvs.focal_error=-1.5"], ["ibvs.focal_error = -1.5", "> -1"]),
    # silently ignored before
    (["hover", "--set", "ibvs.x=3"], ["ibvs: the [ibvs] options (x)", "'hover' has none"]),
    # flew the hover labelled figure8-fixed-arm before
    (
        ["hover", "--set", "scenario=figure8-fixed-arm"],
        ["--set scenario=figure8-fixed-arm", "fly 'hover' under", "`uam run figure8-fixed-arm"],
    ),
]


@pytest.mark.parametrize(("args", "words"), CASES, ids=lambda c: " ".join(c)[:40])
def test_bad_run_is_refused_before_anything_is_written(tmp_path, capsys, args, words):
    out = tmp_path / "run"
    rc = main(["run", *args, "--out", str(out), "--quiet", "--no-plots", "--no-replay"])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.startswith("uam: error: ") and err.count("\n") == 1, err
    for word in words:
        assert word in err, (word, err)
    assert not out.exists()


def test_a_state_that_turns_non_finite_ends_diverged_with_a_valid_folder(tmp_path):
    """--dt 0.5: the RK4 step blows up; before, 'q: contains non-finite values' and a
    config-only folder."""
    import json

    import numpy as np

    out = tmp_path / "run"
    rc = main(["run", "hover", "--dt", "0.5", "--out", str(out), "--quiet", "--no-replay"])
    assert rc == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "diverged"
    assert "non-finite state" in summary["reason"]
    assert summary["metrics"]["rms_position_error_m"] is not None  # not NaN
    assert "outputs_pending" not in summary and (out / "plots" / "pose.png").is_file()
    with np.load(out / "result.npz") as npz:
        assert np.all(np.isfinite(npz["q"])) and npz["t"][-1] > 0


def test_out_on_a_folder_that_is_not_a_run_is_refused_unless_force(tmp_path, capsys):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep me")
    args = ["run", "hover", "--duration", "0.3", "--out", str(mine), "--quiet", "--no-replay"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "is not a run folder (it holds notes.txt)" in err and "--force" in err
    assert sorted(p.name for p in mine.iterdir()) == ["notes.txt"]
    assert main([*args, "--force"]) == 0
    assert (mine / "notes.txt").read_text() == "keep me" and (mine / "summary.json").is_file()


def test_an_old_run_is_replaced_whole_without_stale_plots_or_replay(tmp_path):
    import json

    out = tmp_path / "run"
    assert main(["run", "hover", "--duration", "0.3", "--out", str(out), "--quiet"]) == 0
    assert (out / "replay.html").is_file() and (out / "plots").is_dir()
    args = ["run", "hover", "--duration", "0.4", "--out", str(out), "--quiet", "--no-plots",
            "--no-replay"]  # fmt: skip
    assert main(args) == 0
    assert sorted(p.name for p in out.iterdir()) == ["config.toml", "result.npz", "summary.json"]
    assert json.loads((out / "summary.json").read_text())["metrics"]["simulated_time_s"] > 0.35
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # no hidden leftovers
