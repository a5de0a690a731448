"""`uam run --config`: one source wins, paths survive a move, a changed URDF is said (#15)."""

from __future__ import annotations

import hashlib
import json
import shutil
import tomllib
from pathlib import Path

from sim.cli.uam import main

REPO = Path(__file__).resolve().parents[2]
QUICK = ["--duration", "0.3", "--quiet", "--no-plots", "--no-replay"]


def _run(*args) -> int:
    return main(["run", *args, *QUICK])


def test_a_config_of_one_scenario_with_another_scenario_named_is_refused(tmp_path, capsys):
    """Before: it flew the hover of the config and labelled it figure8-moving-arm."""
    assert _run("hover", "--out", str(tmp_path / "h")) == 0
    capsys.readouterr()
    cfg = tmp_path / "h" / "config.toml"
    out = tmp_path / "mixed"
    assert _run("figure8-moving-arm", "--config", str(cfg), "--out", str(out)) == 2
    err = capsys.readouterr().err
    assert f"{cfg} is a 'hover' config" in err and "'figure8-moving-arm'" in err
    assert not out.exists()


def test_a_config_without_a_scenario_takes_the_named_scenarios_defaults(tmp_path):
    cfg = tmp_path / "gains.toml"
    cfg.write_text('controller = "geometric"\n[gains]\nk_x = 20.0\n')  # Ch. 4: IOABSC by default
    out = tmp_path / "f8"
    assert _run("figure8-moving-arm", "--config", str(cfg), "--out", str(out)) == 0
    written = tomllib.loads((out / "config.toml").read_text())
    assert written["scenario"] == "figure8-moving-arm" and written["gains"]["k_x"] == 20.0
    assert written["reference"]["kind"] == "figure8"


def test_arm_paths_are_stored_absolute_and_read_relative_to_the_config_file(
    tmp_path, monkeypatch
):
    arms = tmp_path / "project"
    arms.mkdir()
    shutil.copy(REPO / "urdf/thesis_arm_2dof.urdf", arms / "my_arm.urdf")
    monkeypatch.chdir(arms)
    assert _run("hover", "--arm", "my_arm.urdf", "--out", str(tmp_path / "a")) == 0
    stored = tomllib.loads((tmp_path / "a" / "config.toml").read_text())["arm"]
    assert stored == str(arms / "my_arm.urdf")
    # a hand-written config beside the arm, run from somewhere else
    (arms / "run.toml").write_text('scenario = "hover"\narm = "my_arm.urdf"\n')
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert _run("--config", str(arms / "run.toml"), "--out", str(tmp_path / "b")) == 0
    assert tomllib.loads((tmp_path / "b" / "config.toml").read_text())["arm"] == stored
    # and the run's own config.toml reruns from here too
    assert _run("--config", str(tmp_path / "a" / "config.toml"), "--out", "c") == 0


def test_a_rerun_after_the_arm_urdf_changed_warns_naming_the_file_and_both_hashes(
    tmp_path, capsys
):
    arm = tmp_path / "my_arm.urdf"
    shutil.copy(REPO / "urdf/thesis_arm_2dof.urdf", arm)
    assert _run("hover", "--arm", str(arm), "--out", str(tmp_path / "a")) == 0
    before = hashlib.sha256(arm.read_bytes()).hexdigest()
    arm.write_text(arm.read_text().replace('<mass value="0.1"/>', '<mass value="0.12"/>', 1))
    after = hashlib.sha256(arm.read_bytes()).hexdigest()
    capsys.readouterr()
    config = tmp_path / "a" / "config.toml"
    assert _run("--config", str(config), "--out", str(tmp_path / "b")) == 0
    err = capsys.readouterr().err
    (line,) = [x for x in err.splitlines() if x.startswith("uam: warning:")]
    assert str(config) in line and f"arm URDF {arm}" in line
    assert before[:16] in line and after[:16] in line
    recorded = json.loads((tmp_path / "b" / "summary.json").read_text())["warnings"]
    assert recorded == [line.removeprefix("uam: warning: ")]
    # an unchanged rerun says nothing
    capsys.readouterr()
    assert _run("--config", str(tmp_path / "b" / "config.toml"), "--out", str(tmp_path / "c")) == 0
    assert "warning" not in capsys.readouterr().err


def test_a_run_from_before_the_per_file_hashes_is_compared_by_its_composed_urdf(
    tmp_path, capsys
):
    arm = tmp_path / "my_arm.urdf"
    shutil.copy(REPO / "urdf/thesis_arm_2dof.urdf", arm)
    assert _run("hover", "--arm", str(arm), "--out", str(tmp_path / "a")) == 0
    summary_path = tmp_path / "a" / "summary.json"
    summary = json.loads(summary_path.read_text())
    del summary["manifest"]["source_files"]
    summary_path.write_text(json.dumps(summary))
    arm.write_text(arm.read_text().replace('<mass value="0.1"/>', '<mass value="0.12"/>', 1))
    capsys.readouterr()
    assert _run("--config", str(tmp_path / "a" / "config.toml"), "--out", str(tmp_path / "b")) == 0
    err = capsys.readouterr().err
    assert "the composed URDF of" in err and str(arm) in err
    assert summary["manifest"]["urdf_sha256"][:16] in err
