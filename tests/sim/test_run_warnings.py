"""A run that completed but is poor says so: one warning line, and summary.json ``warnings``.

Before, the README's own ``figure8-moving-arm --arm so101`` ended with 0.45 rad of yaw
error and 37 % saturation and said "completed" and nothing else (issue 15).
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from sim.app.run import execute
from sim.cli.uam import main
from sim.io.run_folder import load_run
from sim.scenarios.config import RunConfig
from sim.scenarios.registry import scenario_config
from uam_pin.errors import UamWarning

QUIET = ["--quiet", "--no-plots", "--no-replay"]


def _warnings(capsys, out) -> tuple[list[str], list[str]]:
    lines = [x for x in capsys.readouterr().err.splitlines() if x.startswith("uam: warning:")]
    return lines, json.loads((out / "summary.json").read_text())["warnings"]


def test_saturation_and_a_yaw_error_that_does_not_settle_are_one_warning_line(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["run", "figure8-moving-arm", "--arm", "so101", "--duration", "12", "--out", str(out)]
    assert main([*args, *QUIET]) == 0
    lines, recorded = _warnings(capsys, out)
    assert len(lines) == 1 and lines[0].startswith("uam: warning: the run completed, but ")
    assert len(recorded) == 2
    assert recorded[0].startswith("the rotors saturated in ") and "(more than 20 %)" in recorded[0]
    assert recorded[1].startswith("the yaw error did not settle: still up to ")
    for note in recorded:
        assert note in lines[0]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed"
    assert summary["metrics"]["saturation_fraction"] > 0.2
    assert summary["metrics"]["yaw_error_at_end_rad"] > 0.1


def test_an_arm_far_off_its_reference_names_the_joint(tmp_path, capsys):
    out = tmp_path / "run"
    weak = ["--set", "arm_gains.kp=0.05", "--set", "arm_gains.ki=0", "--set", "arm_gains.kd=0.01",
            "--set", 'arm_reference="moving"', "--set", "settle_time=0"]  # fmt: skip
    assert main(["run", "hover", "--duration", "3", *weak, "--out", str(out), *QUIET]) == 0
    lines, recorded = _warnings(capsys, out)
    assert len(lines) == 1 and len(recorded) == 1
    assert recorded[0].startswith("the arm is far off its reference: arm_joint")


def test_a_good_run_has_no_warning(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "hover", "--duration", "11", "--out", str(out), *QUIET]) == 0
    assert _warnings(capsys, out) == ([], [])


@pytest.mark.parametrize(
    ("rate", "dt", "every", "got"),
    [(300.0, 1e-3, 3, "333.3 Hz"), (1e9, 1e-3, 1, "1000 Hz"), (200.0, 0.05, 1, "20 Hz")],
)
def test_a_recording_rate_that_cannot_be_kept_is_said(tmp_path, rate, dt, every, got):
    """A sample is taken every whole number of physics steps: the rate recorded, not the
    one asked for, is in the warning, and result.npz's t is at that rate."""
    cfg = RunConfig.from_dict({**scenario_config("hover"), "duration": 0.3, "dt": dt,
                               "control_dt": dt, "output_rate": rate})  # fmt: skip
    with pytest.warns(UamWarning, match=f"recorded every {every} step\\(s\\), at {got}"):
        execute(cfg, tmp_path / "run", progress=False, plots=False, replay=False)
    _, arrays, _, _ = load_run(tmp_path / "run")
    assert np.diff(arrays["t"]) == pytest.approx(every * dt)


def test_a_recording_rate_kept_says_nothing(tmp_path):
    cfg = RunConfig.from_dict({**scenario_config("hover"), "duration": 0.3, "output_rate": 250.0})
    with warnings.catch_warnings():
        warnings.simplefilter("error", UamWarning)
        execute(cfg, tmp_path / "run", progress=False, plots=False, replay=False)
