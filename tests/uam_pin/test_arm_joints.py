"""New arms without hand edits: unbounded joints and the mount that hangs the arm (issue 15).

example-robot-data's double pendulum has revolute joints with limits [0, 0] (what a
CAD exporter writes when no limit was set), its ``_continuous`` twin has
continuous joints (Pinocchio: two coordinates, cos and sin, for one DOF), and
both point up from their root link. They must load and fly as they are.
"""

from __future__ import annotations

import math
import warnings
from importlib.metadata import distribution
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from uam_pin import UAM
from uam_pin.arms import arm_spec

REPO = Path(__file__).resolve().parents[2]
ERD_ROBOTS = Path(
    distribution("example-robot-data").locate_file("cmeel.prefix/share/example-robot-data/robots")
)
PENDULUM = ERD_ROBOTS / "double_pendulum_description/urdf/double_pendulum.urdf"
PENDULUM_CONTINUOUS = PENDULUM.with_name("double_pendulum_continuous.urdf")


def _load(arm, **kw):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        uam = UAM.load(arm=arm, **kw)
    return uam, [str(w.message) for w in caught if issubclass(w.category, UserWarning)]


def test_limits_0_0_are_unlimited_with_a_warning_that_names_the_file_and_the_joints():
    uam, messages = _load(PENDULUM)
    assert uam.nq == uam.nv + 1 == 9
    assert np.all(uam.arm_lower == -np.inf) and np.all(uam.arm_upper == np.inf)
    assert uam.unlimited_joints == {"joint1": "limits [0, 0]", "joint2": "limits [0, 0]"}
    (message,) = [m for m in messages if "unlimited" in m]
    assert str(PENDULUM) in message and "'joint1'" in message and "'joint2'" in message
    assert "unlimited (URDF: limits [0, 0])" in uam.summary()


def test_continuous_joints_are_one_angle_each_and_the_same_physics_as_revolute():
    """nq = nv + 1 (one angle per joint), no warning, and M(x) equals the revolute twin's."""
    uam, messages = _load(PENDULUM_CONTINUOUS)
    assert uam.nq == uam.nv + 1 == 9
    assert not [m for m in messages if "unlimited" in m]
    assert uam.unlimited_joints == {"joint1": "continuous", "joint2": "continuous"}
    assert np.all(np.isinf(uam.arm_lower)) and np.all(np.isinf(uam.arm_upper))
    assert "continuous (unlimited)" in uam.summary()
    twin, _ = _load(PENDULUM)
    rng = np.random.default_rng(15)
    for _ in range(3):
        x = np.concatenate([rng.normal(size=3), rng.uniform(-1, 1, 3), rng.uniform(-4, 4, 2)])
        np.testing.assert_allclose(uam.M(x), twin.M(x), rtol=0, atol=1e-14)


def test_continuous_matches_pinocchios_cos_sin_model_of_the_same_urdf():
    """Our one-angle joint is Pinocchio's continuous joint at (cos a, sin a)."""
    ours, _ = _load(PENDULUM_CONTINUOUS, mount={"xyz": (0, 0, 0), "rpy": (0, 0, 0)})
    theirs = pin.buildModelFromUrdf(str(PENDULUM_CONTINUOUS), pin.JointModelFreeFlyer())
    assert theirs.nq == 7 + 4 and theirs.nv == 8  # two coordinates per continuous joint
    alpha = np.array([0.7, -2.9])
    q_ours = ours.neutral_q(alpha)
    q_theirs = pin.neutral(theirs)
    q_theirs[7:] = [math.cos(alpha[0]), math.sin(alpha[0]), math.cos(alpha[1]), math.sin(alpha[1])]
    M_ours = pin.crba(ours.model, ours.model.createData(), q_ours)
    M_theirs = pin.crba(theirs, theirs.createData(), q_theirs)
    # the arm-joint block: the same links beyond the same joints (the root bodies differ:
    # ours is the vehicle with the arm's base fixed to it)
    np.testing.assert_allclose(M_ours[6:, 6:], M_theirs[6:, 6:], rtol=0, atol=1e-14)
    assert abs(M_ours[6, 6]) > 1e-3


def test_the_thesis_arm_joint_2_is_shown_continuous_not_plus_minus_1000():
    uam = UAM.load()
    line = next(x for x in uam.summary().splitlines() if "arm_joint2" in x)
    assert "continuous (unlimited)" in line and "1000" not in line
    assert uam.arm_lower[1] == -np.inf and uam.arm_upper[1] == np.inf
    assert uam.arm_lower[0] == pytest.approx(-3.14159)


@pytest.mark.parametrize(
    ("limit", "reason"),
    [
        ('<limit effort="1" velocity="1"/>', "no lower/upper in its <limit>"),
        ('<limit lower="-inf" upper="inf" effort="1" velocity="1"/>', "limits [-inf, inf]"),
        ('<limit lower="0.5" upper="0.5" effort="1" velocity="1"/>', "limits [0.5, 0.5]"),
    ],
)
def test_unusable_bounds_fly_unlimited_with_a_warning(tmp_path, limit, reason):
    path = tmp_path / "unbounded_arm.urdf"
    path.write_text(
        '<robot name="a"><link name="root"/>'
        '<link name="rod"><inertial><origin xyz="0 0 -0.1"/><mass value="0.1"/>'
        '<inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-4"/></inertial></link>'
        f'<joint name="swing" type="revolute"><parent link="root"/><child link="rod"/>'
        f'<axis xyz="0 1 0"/>{limit}</joint></robot>'
    )
    uam, messages = _load(path)
    assert uam.unlimited_joints == {"swing": reason}
    assert any(str(path) in m and "'swing'" in m for m in messages), messages


def _ee_z_flu(uam) -> float:
    data = uam.model.createData()
    pin.framesForwardKinematics(uam.model, data, uam.neutral_q())
    return float(data.oMf[uam.model.getFrameId(uam.ee_frame)].translation[2])


def test_an_arm_that_points_up_is_mounted_upside_down_and_mount_rpy_overrides_it():
    spec = arm_spec(PENDULUM)
    assert spec.mount_rpy == (math.pi, 0.0, 0.0) and "mount.rpy" in spec.note
    uam, _ = _load(PENDULUM)
    assert uam.mount["rpy"] == (math.pi, 0.0, 0.0)
    assert _ee_z_flu(uam) < -0.1  # the pendulum hangs below the airframe
    assert "mounted upside down" in uam.summary()
    upright, _ = _load(PENDULUM, mount={"rpy": (0.0, 0.0, 0.0)})
    assert _ee_z_flu(upright) > 0.05  # above the body origin: through the airframe
    # an arm that already hangs (the thesis arm, as a file) keeps the identity mount
    assert arm_spec(REPO / "urdf/thesis_arm_2dof.urdf").mount_rpy == (0.0, 0.0, 0.0)
