"""New arms as a user meets them through ``uam model`` and ``uam run`` (issue 15).

The API side (limits, continuous joints, the upside-down mount) is tested in
tests/uam_pin/test_arm_joints.py; here the same cases go through the CLI: what it
prints, which file an error blames, and the warning line of an unbounded joint.
"""

from __future__ import annotations

from importlib.metadata import distribution
from pathlib import Path

import pytest

from sim.cli.uam import main

PENDULUMS = Path(
    distribution("example-robot-data").locate_file(
        "cmeel.prefix/share/example-robot-data/robots/double_pendulum_description/urdf"
    )
)
VEHICLE_URDF = "thesis_quadrotor.urdf"


def test_uam_model_shows_the_thesis_arm_joint_2_as_continuous(capsys):
    assert main(["model"]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if "arm_joint2" in x)
    assert "continuous (unlimited)" in line and "1000" not in line


def test_uam_model_of_the_continuous_double_pendulum_names_no_vehicle_error(capsys):
    """Before: a nq = 2 error that blamed the vehicle URDF; now it loads as it is."""
    assert main(["model", "--arm", str(PENDULUMS / "double_pendulum_continuous.urdf")]) == 0
    captured = capsys.readouterr()
    joints = [x for x in captured.out.splitlines() if x.strip().startswith("joint joint")]
    assert len(joints) == 2 and all("continuous (unlimited)" in x for x in joints), joints
    assert "mounted upside down (mount.rpy = [pi, 0, 0])" in captured.out
    assert "error" not in captured.err


def test_limits_0_0_are_one_warning_line_naming_the_file_and_both_joints(capsys):
    path = PENDULUMS / "double_pendulum.urdf"
    assert main(["model", "--arm", str(path)]) == 0
    err = capsys.readouterr().err
    (line,) = [x for x in err.splitlines() if "without usable bounds" in x]
    assert line.startswith(f"uam: warning: {path}: joints 'joint1' (limits [0, 0]), 'joint2'")
    assert "flown as unlimited" in line and "<limit lower=... upper=...>" in line


@pytest.mark.parametrize("joint_type", ["planar", "floating"])
def test_an_error_in_an_arm_urdf_names_the_arm_file_not_the_vehicle(tmp_path, capsys, joint_type):
    arm = tmp_path / "my_arm.urdf"
    arm.write_text(
        '<robot name="a"><link name="root"/>'
        '<link name="rod"><inertial><origin xyz="0 0 -0.1"/><mass value="0.1"/>'
        '<inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-4"/></inertial></link>'
        f'<joint name="swing" type="{joint_type}"><parent link="root"/><child link="rod"/>'
        "</joint></robot>"
    )
    out = tmp_path / "run"
    rc = main(["run", "hover", "--arm", str(arm), "--duration", "0.2", "--out", str(out),
               "--quiet", "--no-plots", "--no-replay"])  # fmt: skip
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1, err
    assert err.startswith(f"uam: error: {arm}: joint 'swing': is a {joint_type} joint in an arm")
    assert VEHICLE_URDF not in err and not out.exists()


def test_z1_on_the_thesis_vehicle_is_refused_naming_the_hexarotor(tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(["run", "hover", "--arm", "z1", "--out", str(out), "--quiet", "--no-plots",
               "--no-replay"])  # fmt: skip
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("uam: error: ") and err.count("\n") == 1, err
    assert "178 % of the maximum thrust" in err and "vehicle 'hexarotor'" in err
    assert "--no-thrust-check" in err and not out.exists()
