"""``uam run SCENARIO --batch N --seed S`` (sim.studies.seeded_batch): N seeded cases in
one batch, each bitwise its run alone, reproducible from S, --set keys fixed, bad input
refused before anything is written, an interrupt recorded in every folder and batch.csv."""

from __future__ import annotations

import csv
import json
import math
import os
import signal
from pathlib import Path

import numpy as np
import pytest

from sim.app.run import resolve_config
from sim.cli.uam import main
from sim.core.interrupt import STOP
from sim.studies.seeded_batch import RANGES, case_seed, run_seeded_batch, seeded_cases

HOVER = ["run", "hover", "--batch", "3", "--seed", "7", "--duration", "0.3", "--quiet"]


def _rows(out: Path) -> list[dict]:
    with open(out / "batch.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def _arrays(folder: Path) -> dict:
    with np.load(folder / "result.npz") as z:
        return {k: z[k] for k in z.files}


def _assert_bitwise(a: Path, b: Path) -> None:
    x, y = _arrays(a), _arrays(b)
    assert sorted(x) == sorted(y)
    for key in x:
        assert x[key].dtype == y[key].dtype and x[key].shape == y[key].shape, key
        assert x[key].tobytes() == y[key].tobytes(), key


@pytest.fixture(scope="module")
def hover_batch(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("batch") / "a"
    assert main([*HOVER, "--out", str(out)]) == 0
    return out


def test_batch_writes_valid_folders_and_one_row_a_case(hover_batch, capsys):
    names = sorted(p.name for p in hover_batch.iterdir())
    assert names == ["batch.csv", "case-000", "case-001", "case-002"]
    rows = _rows(hover_batch)
    assert [r["case"] for r in rows] == ["case-000", "case-001", "case-002"]
    for i, row in enumerate(rows):
        folder = hover_batch / row["case"]
        summary = json.loads((folder / "summary.json").read_text())
        assert summary["status"] == row["status"] == "completed"
        assert not (folder / "plots").exists() and not (folder / "replay.html").exists()
        assert int(row["seed"]) == case_seed(7, i) == summary["manifest"]["seed"]
        assert float(row["rms_position_error_m"]) == summary["metrics"]["rms_position_error_m"]
        assert float(row["saturation_fraction"]) == summary["metrics"]["saturation_fraction"]
        assert _arrays(folder)["t"][-1] == pytest.approx(0.3)
    # the varied keys differ from case to case, within their documented ranges
    for key, h in (("initial.p_ned", RANGES["initial.p_ned"]),
                   ("initial.eta", RANGES["initial.eta"])):  # fmt: skip
        start = resolve_config("hover", {}, None)["initial"][key.split(".")[1]]
        values = [[float(r[f"{key}.{j}"]) for j in range(3)] for r in rows]
        assert len({tuple(v) for v in values}) == 3
        assert np.all(np.abs(np.array(values) - start) <= h)
    # hover is undisturbed and geometric has no estimates: nothing else varies
    assert not any(c.startswith(("disturbance", "controller_options")) for c in rows[0])


def test_same_seed_same_bits_and_each_case_is_its_run_alone(hover_batch, tmp_path):
    again = tmp_path / "b"
    assert main([*HOVER, "--out", str(again)]) == 0
    for i in range(3):
        _assert_bitwise(hover_batch / f"case-{i:03d}", again / f"case-{i:03d}")
    assert (hover_batch / "batch.csv").read_text() == (again / "batch.csv").read_text()
    alone = tmp_path / "alone"
    config = hover_batch / "case-001" / "config.toml"
    assert main(["run", "--config", str(config), "--out", str(alone), "--no-plots",
                 "--no-replay", "--quiet"]) == 0  # fmt: skip
    _assert_bitwise(hover_batch / "case-001", alone)
    other = tmp_path / "c"
    assert main([*HOVER[:5], "8", *HOVER[6:], "--out", str(other)]) == 0
    assert _rows(other)[0]["initial.p_ned.0"] != _rows(hover_batch)[0]["initial.p_ned.0"]


def test_a_set_key_is_not_varied(hover_batch, tmp_path):
    out = tmp_path / "set"
    assert main([*HOVER, "--out", str(out), "--set", "initial.p_ned=[0.05, 0, -1.2]"]) == 0
    rows, free = _rows(out), _rows(hover_batch)
    assert not any(c.startswith("initial.p_ned") for c in rows[0])
    for i, row in enumerate(rows):
        cfg = (out / row["case"] / "config.toml").read_text()
        assert "0.05,\n    0.0,\n    -1.2,\n" in cfg
        # the other keys vary, and exactly as they did without the --set
        assert row["initial.eta.0"] == free[i]["initial.eta.0"]
    assert len({r["initial.eta.1"] for r in rows}) == 3


def test_estimates_and_disturbance_constants_vary_around_nominal():
    base = resolve_config("figure8-fixed-arm", {"controller": "absc", "duration": 0.2}, None)
    cases = seeded_cases(base, 4, 3)
    h = RANGES["disturbance_constants"]
    for case in cases:
        for key in ("f_ext_ned", "tau_ext_frd"):  # ch4: 0.2 N and 0.2 N m per axis
            value = np.array(case.cfg["disturbance_constants"][key])
            assert np.all((value >= 0.2 * (1 - h)) & (value <= 0.2 * (1 + h)))
        opts = case.cfg["controller_options"]
        assert 0.7 * 0.8 <= opts["mass_factor0"] <= 0.7 * 1.2
        assert 0.6 * 0.8 <= opts["inertia_factor0"] <= 0.6 * 1.2
        assert case.cfg["seed"] == case.seed
    assert len({c.cfg["controller_options"]["mass_factor0"] for c in cases}) == 4
    assert len({c.cfg["disturbance_constants"]["f_ext_ned"][0] for c in cases}) == 4
    eta = np.array([c.cfg["initial"]["eta"] for c in cases])
    assert np.all(np.abs(eta) <= math.radians(5.0))


@pytest.mark.parametrize(
    "extra",
    [["--batch", "0"], ["--batch", "-2"], ["--batch", "2.5"], ["--batch", "x"],
     ["--batch", "2", "--config", "CONFIG"],
     ["--batch", "100000000"]],  # before: minutes of validating cases without a word
)  # fmt: skip
def test_bad_batch_is_refused_before_anything_is_written(extra, tmp_path, capsys):
    config = tmp_path / "c.toml"
    config.write_text('scenario = "hover"\nduration = 0.2\n')
    out = tmp_path / "out"
    argv = ["run", "hover", "--duration", "0.2", "--out", str(out), "--quiet",
            *[str(config) if a == "CONFIG" else a for a in extra]]  # fmt: skip
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse: not an int
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err
    assert "--batch" in err
    assert not out.exists()


def test_out_is_new_empty_or_an_old_batch_which_is_replaced_whole(tmp_path, capsys):
    """A folder of the user's is refused (the batch wrote into it before); an old batch of
    5 cases with plots, flown again as 2 without, leaves 2 case folders and no plots."""
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep me")
    argv = ["run", "hover", "--duration", "0.2", "--quiet", "--batch"]
    assert main([*argv, "2", "--out", str(mine)]) == 2
    err = capsys.readouterr().err
    assert f"--out: {mine} exists and is not a batch folder (it holds notes.txt)" in err
    assert "--force" in err and sorted(p.name for p in mine.iterdir()) == ["notes.txt"]
    assert main([*argv, "2", "--out", str(mine), "--force"]) == 0
    assert (mine / "notes.txt").read_text() == "keep me" and (mine / "batch.csv").is_file()

    out = tmp_path / "batch"
    assert main([*argv, "5", "--out", str(out), "--plots"]) == 0
    assert list((out / "case-004" / "plots").glob("*.png"))
    assert main([*argv, "2", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["batch.csv", "case-000", "case-001"]
    assert not (out / "case-000" / "plots").exists() and len(_rows(out)) == 2


def test_interrupt_marks_every_unfinished_case_and_the_table(tmp_path):
    base = resolve_config("hover", {"duration": 0.5}, None)
    sent = []

    def progress(fraction: float) -> None:
        if fraction >= 0.4 and not sent:
            sent.append(fraction)
            os.kill(os.getpid(), signal.SIGINT)  # the batch's handler turns it into a stop

    try:
        result = run_seeded_batch(base, 2, 0, tmp_path / "out", progress=progress)
    finally:
        STOP.clear()  # the flag outlives the batch (the CLI reads it); later tests must not
    assert sent and result.signum == signal.SIGINT
    rows = _rows(tmp_path / "out")
    assert [r["status"] for r in rows] == ["interrupted", "interrupted"]
    for row in rows:
        summary = json.loads((tmp_path / "out" / row["case"] / "summary.json").read_text())
        assert summary["status"] == "interrupted"
        assert 0.0 < float(row["simulated_time_s"]) < 0.5
        assert "SIGINT" in row["reason"]
