"""Bad-input tests of uam_pin.validate (issue 2, "Bad input").

Each bad URDF is written into ``tmp_path`` under a distinctive file name; every
error test checks the exception type and that the message names the file and
the offending link or joint. The real URDFs of the repository and of
example-robot-data must pass, and the composite bodies the validator judges
must be the bodies Pinocchio builds.
"""

from __future__ import annotations

from importlib.metadata import distribution
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from uam_pin.errors import UamError, UrdfError
from uam_pin.validate import (
    UnsupportedJointError,
    UrdfInertialError,
    UrdfJointError,
    UrdfNumberError,
    UrdfTreeError,
    UrdfXmlError,
    composite_bodies,
    missing_meshes,
    validate_urdf_text,
)

REPO = Path(__file__).resolve().parents[2]
ERD_SHARE = Path(distribution("example-robot-data").locate_file("cmeel.prefix/share"))
ERD_ROBOTS = ERD_SHARE / "example-robot-data" / "robots"
ERD_URDFS = {
    "so100": ERD_ROBOTS / "so_arm_description/urdf/so100.urdf",
    "so101": ERD_ROBOTS / "so_arm_description/urdf/so101.urdf",
    "z1": ERD_ROBOTS / "z1_description/urdf/z1.urdf",
    "borinot": ERD_ROBOTS / "borinot_description/urdf/borinot_flying_arm_2.urdf",
}

ROD = '<inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-4"/>'


def link(name: str, mass: float | str | None = 0.1, inertia: str = ROD, com: str = "0 0 0") -> str:
    """A <link>; mass None gives a link without <inertial>."""
    if mass is None:
        return f'<link name="{name}"/>'
    return (
        f'<link name="{name}"><inertial><origin xyz="{com}" rpy="0 0 0"/>'
        f'<mass value="{mass}"/>{inertia}</inertial></link>'
    )


def joint(
    name: str, parent: str, child: str, jtype: str = "revolute", axis: str = "0 1 0",
    xyz: str = "0 0 -0.1", extra: str = "",
) -> str:
    lim = '<limit lower="-1" upper="1" effort="1" velocity="1"/>' if jtype == "revolute" else ""
    return (
        f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}" rpy="0 0 0"/><axis xyz="{axis}"/>{lim}{extra}</joint>'
    )


def robot(*elems: str) -> str:
    return '<?xml version="1.0"?>\n<robot name="test">' + "".join(elems) + "</robot>"


def good_arm(**overrides: str) -> str:
    """A valid 2-link arm with a massless root and a massless end-effector frame."""
    parts = {
        "root": link("mount", None),
        "l1": link("upper"),
        "l2": link("lower"),
        "ee": link("tool_tip", None),
        "j1": joint("shoulder", "mount", "upper"),
        "j2": joint("elbow", "upper", "lower"),
        "j3": joint("tip_joint", "lower", "tool_tip", "fixed"),
    }
    parts.update(overrides)
    return robot(*parts.values())


def write(tmp_path: Path, name: str, text: str) -> tuple[str, str]:
    path = tmp_path / name
    path.write_text(text)
    return path.read_text(), str(path)


def expect(
    tmp_path: Path, fname: str, text: str, exc: type[UrdfError], *names: str, role: str = "arm"
) -> str:
    """Validate a bad URDF; check type, and that the message names the file and ``names``."""
    text, source = write(tmp_path, fname, text)
    with pytest.raises(exc) as info:
        validate_urdf_text(text, source, role=role)
    msg = str(info.value)
    assert isinstance(info.value, UrdfError) and isinstance(info.value, UamError)
    assert isinstance(info.value, ValueError)
    assert fname in msg, msg
    for n in names:
        assert n in msg, (n, msg)
    assert "expected" in msg, msg
    return msg


# ---------------------------------------------------------------- valid inputs


def test_fixture_arm_is_valid(tmp_path):
    """The base fixture passes, so each failing variant fails for its one defect."""
    text, source = write(tmp_path, "good_arm.urdf", good_arm())
    validate_urdf_text(text, source, role="arm")


@pytest.mark.parametrize(
    ("path", "role"),
    [
        (REPO / "urdf/thesis_quadrotor.urdf", "vehicle"),
        (REPO / "urdf/ibvs_quadrotor.urdf", "vehicle"),
        (REPO / "urdf/payload_cube.urdf", "vehicle"),
        (REPO / "urdf/thesis_arm_2dof.urdf", "arm"),
        (ERD_URDFS["so100"], "arm"),
        (ERD_URDFS["so101"], "arm"),
        (ERD_URDFS["z1"], "arm"),
        (ERD_URDFS["borinot"], "arm"),
        (ERD_URDFS["borinot"], "vehicle"),  # carries its own hexarotor base
    ],
    ids=lambda v: v if isinstance(v, str) else v.name,
)
def test_real_urdfs_pass(path, role):
    text = path.read_text()
    validate_urdf_text(text, str(path), role=role)
    assert missing_meshes(text, str(path), [ERD_SHARE]) == []


@pytest.mark.parametrize("name", ["so101", "z1", "borinot"])
def test_composite_bodies_equal_pinocchio_bodies(name):
    """The bodies judged after merging fixed joints are exactly Pinocchio's (rel 1e-12)."""
    path = ERD_URDFS[name]
    bodies = composite_bodies(path.read_text(), str(path))
    model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    assert len(bodies) == model.njoints - 1
    for jid in range(1, model.njoints):
        jframe = model.getFrameId(model.names[jid], pin.FrameType.JOINT)
        (body,) = [
            f.name for f in model.frames
            if f.type == pin.FrameType.BODY and f.parentJoint == jid and f.parentFrame == jframe
        ]
        mass, com, inertia = bodies[body]
        ref = model.inertias[jid]
        scale = max(1.0, float(np.abs(ref.inertia).max()))
        np.testing.assert_allclose(mass, ref.mass, rtol=1e-12)
        np.testing.assert_allclose(com, ref.lever, atol=1e-12)
        np.testing.assert_allclose(inertia, ref.inertia, atol=1e-12 * scale, rtol=1e-10)


def test_massless_fixed_frames_and_composite_mass_are_fine(tmp_path):
    """A massless moving link is fine when a massive link is fixed to it (composite > 0)."""
    text = good_arm(
        l1=link("upper", None),
        ee1=link("upper_payload", 0.2),
        jx=joint("upper_payload_joint", "upper", "upper_payload", "fixed", xyz="0 0 -0.05"),
    )
    text, source = write(tmp_path, "composite_ok.urdf", text)
    validate_urdf_text(text, source, role="arm")


def test_three_point_masses_make_a_valid_body(tmp_path):
    """Zero link inertias are fine if the composite (parallel-axis terms) is positive definite."""
    zero = '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>'
    base = good_arm(
        l2=link("lower", 0.1, zero),
        pa=link("pa", 0.1, zero),
        ja=joint("ja", "lower", "pa", "fixed", xyz="0.1 0 0"),
        pb=link("pb", 0.1, zero),
        jb=joint("jb", "lower", "pb", "fixed", xyz="0 0.1 0"),
    )
    text, source = write(tmp_path, "point_masses.urdf", base)
    validate_urdf_text(text, source, role="arm")
    # Two collinear point masses are a rod with zero inertia about its axis: singular.
    collinear = base.replace('name="jb" type="fixed"><parent link="lower"/><child link="pb"/>'
                             '<origin xyz="0 0.1 0"', 'name="jb" type="fixed"><parent '
                             'link="lower"/><child link="pb"/><origin xyz="0.2 0 0"')
    assert collinear != base
    expect(tmp_path, "collinear_masses.urdf", collinear, UrdfInertialError, "'lower'", "elbow",
           "singular")


# ---------------------------------------------------------------- XML and tree


def test_not_xml(tmp_path):
    expect(tmp_path, "not_xml.urdf", "<robot name='x'><link name='a'></robot", UrdfXmlError,
           "XML")


def test_no_robot_root(tmp_path):
    expect(tmp_path, "sdf_root.urdf", '<sdf version="1.6"><model name="m"/></sdf>', UrdfXmlError,
           "<sdf>", "<robot")


def test_unexpanded_xacro(tmp_path):
    text = good_arm().replace(
        '<robot name="test">',
        '<robot name="test" xmlns:xacro="http://www.ros.org/wiki/xacro">'
        '<xacro:property name="l" value="1"/>',
    )
    expect(tmp_path, "macro.urdf", text, UrdfXmlError, "xacro")


def test_joint_parent_missing(tmp_path):
    text = good_arm(j2=joint("elbow", "upper_typo", "lower"))
    expect(tmp_path, "no_parent.urdf", text, UrdfTreeError, "'elbow'", "'upper_typo'", "parent")


def test_joint_child_missing(tmp_path):
    text = good_arm(j3=joint("tip_joint", "lower", "tool_tipp", "fixed"))
    expect(tmp_path, "no_child.urdf", text, UrdfTreeError, "'tip_joint'", "'tool_tipp'", "child")


def test_duplicate_link(tmp_path):
    text = good_arm(dup=link("lower", 0.3))
    expect(tmp_path, "dup_link.urdf", text, UrdfTreeError, "link 'lower'", "more than once")


def test_duplicate_joint(tmp_path):
    text = good_arm(
        l3=link("extra"), j4=joint("elbow", "lower", "extra"),
    )
    expect(tmp_path, "dup_joint.urdf", text, UrdfTreeError, "joint 'elbow'", "more than once")


def test_link_with_two_parents(tmp_path):
    text = good_arm(j4=joint("loop", "mount", "lower"))
    expect(tmp_path, "two_parents.urdf", text, UrdfTreeError, "'loop'", "'lower'", "'elbow'")


def test_two_root_links(tmp_path):
    text = good_arm(stray=link("stray_link"))
    expect(tmp_path, "two_roots.urdf", text, UrdfTreeError, "'stray_link'", "'mount'", "root")


# ---------------------------------------------------------------- mass and inertia


def test_moving_body_without_inertial(tmp_path):
    text = good_arm(l2=link("lower", None))
    expect(tmp_path, "no_inertial.urdf", text, UrdfInertialError, "'lower'", "'elbow'",
           "no <inertial>")


def test_moving_body_with_zero_mass(tmp_path):
    zero = '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>'
    text = good_arm(l1=link("upper", 0.0, zero))
    expect(tmp_path, "zero_mass.urdf", text, UrdfInertialError, "'upper'", "'shoulder'",
           "mass 0")


def test_negative_mass(tmp_path):
    text = good_arm(l2=link("lower", -0.1))
    expect(tmp_path, "negative_mass.urdf", text, UrdfInertialError, "'lower'", "-0.1")


def test_negative_mass_on_fixed_frame(tmp_path):
    """A fixed frame cannot hide a negative mass inside a positive composite."""
    text = good_arm(ee=link("tool_tip", -0.01))
    expect(tmp_path, "negative_frame.urdf", text, UrdfInertialError, "'tool_tip'", "negative")


def test_zero_mass_with_inertia(tmp_path):
    text = good_arm(ee=link("tool_tip", 0.0))
    expect(tmp_path, "massless_inertia.urdf", text, UrdfInertialError, "'tool_tip'", "zero mass")


def test_vehicle_root_without_mass(tmp_path):
    """The vehicle's root body must have mass; the rotor frames fixed to it add none."""
    text = robot(
        link("base_link", None), link("rotor_1", None),
        joint("rotor_1_joint", "base_link", "rotor_1", "fixed"),
    )
    expect(tmp_path, "massless_vehicle.urdf", text, UrdfInertialError, "'base_link'",
           role="vehicle")


def test_inertia_not_positive_definite(tmp_path):
    bad = '<inertia ixx="1e-3" ixy="2e-3" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/>'
    text = good_arm(l1=link("upper", 0.1, bad))
    expect(tmp_path, "not_pd.urdf", text, UrdfInertialError, "'upper'", "positive definite")


def test_inertia_breaks_triangle_inequality(tmp_path):
    bad = '<inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="2.1e-3"/>'
    text = good_arm(l2=link("lower", 0.1, bad))
    expect(tmp_path, "triangle.urdf", text, UrdfInertialError, "'lower'", "triangle")


def test_triangle_inequality_in_rotated_axes(tmp_path):
    """The check uses principal moments: a rotated impossible tensor is still refused."""
    R = pin.rpy.rpyToMatrix(0.3, -0.7, 1.1)
    Ib = R @ np.diag([1e-3, 1e-3, 2.1e-3]) @ R.T
    bad = (
        f'<inertia ixx="{Ib[0, 0]:.17g}" ixy="{Ib[0, 1]:.17g}" ixz="{Ib[0, 2]:.17g}" '
        f'iyy="{Ib[1, 1]:.17g}" iyz="{Ib[1, 2]:.17g}" izz="{Ib[2, 2]:.17g}"/>'
    )
    assert Ib[0, 0] + Ib[1, 1] >= Ib[2, 2]  # the diagonal alone would pass
    text = good_arm(l2=link("lower", 0.1, bad))
    expect(tmp_path, "triangle_rot.urdf", text, UrdfInertialError, "'lower'", "triangle")


def test_disk_at_triangle_boundary_is_accepted(tmp_path):
    """A flat disk has I3 = I1 + I2 exactly (up to 1e-9 relative), which is physical."""
    disk = '<inertia ixx="1e-3" ixy="0" ixz="0" iyy="1.5e-3" iyz="0" izz="2.5e-3"/>'
    text, source = write(tmp_path, "disk.urdf", good_arm(l2=link("lower", 0.1, disk)))
    validate_urdf_text(text, source, role="arm")


# ---------------------------------------------------------------- joints


def test_arm_without_movable_joint(tmp_path):
    text = robot(link("mount", None), link("box"), joint("weld", "mount", "box", "fixed"))
    expect(tmp_path, "rigid_arm.urdf", text, UrdfJointError, "'mount'", "no movable joint")


def test_mimic_joint_refused(tmp_path):
    text = good_arm(j2=joint("elbow", "upper", "lower", extra='<mimic joint="shoulder"/>'))
    msg = expect(tmp_path, "mimic.urdf", text, UnsupportedJointError, "'elbow'", "mimic")
    assert "degree of freedom" in msg


@pytest.mark.parametrize("jtype", ["floating", "planar"])
def test_floating_or_planar_joint_in_arm_refused(tmp_path, jtype):
    text = good_arm(j2=joint("elbow", "upper", "lower", jtype, axis="0 0 1"))
    expect(tmp_path, f"{jtype}.urdf", text, UnsupportedJointError, "'elbow'", jtype)


def test_unknown_joint_type(tmp_path):
    text = good_arm(j2=joint("elbow", "upper", "lower", "ball"))
    expect(tmp_path, "ball.urdf", text, UrdfJointError, "'elbow'", "'ball'")


def test_zero_axis(tmp_path):
    text = good_arm(j1=joint("shoulder", "mount", "upper", axis="0 0 0"))
    expect(tmp_path, "zero_axis.urdf", text, UrdfJointError, "'shoulder'", "zero axis")


def test_zero_axis_on_fixed_joint_is_ignored(tmp_path):
    """so101 declares <axis xyz="0 0 0"/> on a fixed joint; that is harmless."""
    text = good_arm(j3=joint("tip_joint", "lower", "tool_tip", "fixed", axis="0 0 0"))
    text, source = write(tmp_path, "fixed_zero_axis.urdf", text)
    validate_urdf_text(text, source, role="arm")


def test_limits_reversed(tmp_path):
    text = good_arm(j1=joint("shoulder", "mount", "upper").replace(
        'lower="-1" upper="1"', 'lower="1" upper="-1"'))
    expect(tmp_path, "limits.urdf", text, UrdfJointError, "'shoulder'", "lower")


# ---------------------------------------------------------------- numbers


@pytest.mark.parametrize(
    ("case", "overrides", "names"),
    [
        ("origin_nan", {"j1": joint("shoulder", "mount", "upper", xyz="0 nan 0")},
         ("'shoulder'", "xyz")),
        ("axis_inf", {"j2": joint("elbow", "upper", "lower", axis="0 inf 0")},
         ("'elbow'", "axis")),
        ("mass_nan", {"l1": link("upper", "nan")}, ("'upper'", "mass")),
        ("inertia_inf", {"l2": link("lower", 0.1, ROD.replace('iyy="1e-3"', 'iyy="inf"'))},
         ("'lower'", "iyy")),
        ("com_nan", {"l2": link("lower", 0.1, com="0 0 NaN")}, ("'lower'", "xyz")),
    ],
)
def test_non_finite_numbers(tmp_path, case, overrides, names):
    msg = expect(tmp_path, f"{case}.urdf", good_arm(**overrides), UrdfNumberError, *names)
    assert "finite" in msg


@pytest.mark.parametrize(
    ("case", "overrides", "names"),
    [
        ("origin_two", {"j1": joint("shoulder", "mount", "upper", xyz="0 0")},
         ("'shoulder'", "2 value")),
        ("axis_word", {"j2": joint("elbow", "upper", "lower", axis="0 one 0")},
         ("'elbow'", "not numeric")),
        ("inertia_missing_attr", {"l1": link("upper", 0.1, ROD.replace('izz="1e-4"', ""))},
         ("'upper'", "izz")),
    ],
)
def test_malformed_numbers(tmp_path, case, overrides, names):
    expect(tmp_path, f"{case}.urdf", good_arm(**overrides), UrdfNumberError, *names)


def test_role_must_be_known():
    with pytest.raises(ValueError, match="role"):
        validate_urdf_text(good_arm(), "x.urdf", role="gripper")


# ---------------------------------------------------------------- meshes


def test_missing_meshes(tmp_path):
    pkg = tmp_path / "share" / "my_pkg" / "meshes"
    pkg.mkdir(parents=True)
    (pkg / "found.stl").write_text("solid x\nendsolid x\n")
    (tmp_path / "robot_dir").mkdir()
    (tmp_path / "robot_dir" / "local.stl").write_text("solid x\nendsolid x\n")

    def vis(fn: str) -> str:
        return f'<visual><geometry><mesh filename="{fn}"/></geometry></visual>'

    text = robot(
        '<link name="a">' + vis("package://my_pkg/meshes/found.stl")
        + vis("package://my_pkg/meshes/lost.stl") + vis("local.stl")
        + vis("gone.dae") + "</link>",
        '<link name="b"><collision><geometry><mesh filename="package://other_pkg/x.stl"/>'
        "</geometry></collision>" + vis("package://my_pkg/meshes/lost.stl") + "</link>",
        joint("j", "a", "b", "fixed"),
    )
    source = str(tmp_path / "robot_dir" / "r.urdf")
    expected = ["package://my_pkg/meshes/lost.stl", "gone.dae", "package://other_pkg/x.stl"]
    assert missing_meshes(text, source, [tmp_path / "share"]) == expected
    # A directory named after the package, or an explicit {package: dir} map, also resolve.
    assert missing_meshes(text, source, [tmp_path / "share" / "my_pkg"]) == expected
    assert missing_meshes(text, source, {"my_pkg": tmp_path / "share" / "my_pkg"}) == expected
    # Without package dirs every package:// mesh is missing.
    assert missing_meshes(text, source) == [
        "package://my_pkg/meshes/found.stl", *expected,
    ]


# ---------------------------------------------------------------- through UAM.load


THESIS_ARM = (REPO / "urdf/thesis_arm_2dof.urdf").read_text()


@pytest.mark.parametrize(
    ("case", "edit", "exc", "names"),
    [
        ("mimic", ('<axis xyz="0 -1 0"/>\n    <limit effort="5"',
                   '<axis xyz="0 -1 0"/><mimic joint="arm_joint1"/>\n    <limit effort="5"'),
         UnsupportedJointError, ("arm_joint2", "mimic")),
        ("lost_parent", ('<parent link="arm_link1"/>', '<parent link="arm_link_one"/>'),
         UrdfTreeError, ("arm_joint2", "arm_link_one")),
        ("floating", ('name="arm_joint1" type="revolute"', 'name="arm_joint1" type="floating"'),
         UnsupportedJointError, ("arm_joint1", "floating")),
        ("massless_link2", ('<mass value="0.1"/>\n      <inertia ixx="7.508e-4" ixy="0" ixz="0" '
                            'iyy="7.533e-4" iyz="0" izz="0.0417e-4"/>\n    </inertial>\n    '
                            '<visual>\n      <origin xyz="0 0 -0.15"',
                            '<mass value="0"/>\n      <inertia ixx="0" ixy="0" ixz="0" '
                            'iyy="0" iyz="0" izz="0"/>\n    </inertial>\n    '
                            '<visual>\n      <origin xyz="0 0 -0.15"'),
         UrdfInertialError, ("arm_link2", "arm_joint2")),
        ("not_xml", ("</robot>", ""), UrdfXmlError, ()),
    ],
)
def test_bad_arm_file_through_uam_load(tmp_path, case, edit, exc, names):
    """UAM.load(arm=<path>) validates before composing: the error names file and element."""
    from uam_pin import UAM

    old, new = edit
    assert old in THESIS_ARM
    path = tmp_path / f"bad_{case}.urdf"
    path.write_text(THESIS_ARM.replace(old, new, 1))
    with pytest.raises(exc) as info:
        UAM.load(arm=path)
    msg = str(info.value)
    assert path.name in msg, msg
    for n in names:
        assert n in msg, (n, msg)


def test_good_arm_file_through_uam_load(tmp_path):
    """The unedited copy loads: the failures above come from their one defect."""
    from uam_pin import UAM

    path = tmp_path / "copy_of_thesis_arm.urdf"
    path.write_text(THESIS_ARM)
    uam = UAM.load(arm=path)
    assert uam.n_arm == 2
    np.testing.assert_allclose(uam.total_mass, 1.8, rtol=1e-12)


def test_unknown_arm_name_lists_known_arms():
    from uam_pin import UAM
    from uam_pin.arms import KNOWN_ARMS
    from uam_pin.errors import UnknownArmError

    with pytest.raises(UnknownArmError) as info:
        UAM.load(arm="so102")
    msg = str(info.value)
    assert "so102" in msg
    assert set(KNOWN_ARMS) >= {"thesis", "flying_arm_2", "so100", "so101", "z1"}
    for name in KNOWN_ARMS:
        assert name in msg, (name, msg)


def test_missing_arm_file():
    from uam_pin import UAM
    from uam_pin.errors import UnknownArmError

    with pytest.raises(UnknownArmError, match="no_such_arm.urdf"):
        UAM.load(arm="/nonexistent/no_such_arm.urdf")


def test_mount_link_not_found():
    from uam_pin.arms import ArmSpec, vehicle_path
    from uam_pin.compose import compose
    from uam_pin.errors import MountError

    spec = ArmSpec("thesis", REPO / "urdf/thesis_arm_2dof.urdf", root="arm_flange",
                   ee_frame="end_effector")
    with pytest.raises(MountError) as info:
        compose(vehicle_path("thesis"), spec)
    msg = str(info.value)
    assert "arm_flange" in msg and "thesis_arm_2dof.urdf" in msg
    assert "arm_mount" in msg  # lists the links that exist


@pytest.mark.parametrize(
    ("mount", "key"),
    [
        ({"frame": "tool0"}, "frame"),
        ({"xyz": (0.0, 0.0)}, "mount.xyz"),
        ({"rpy": (0.0, float("nan"), 0.0)}, "mount.rpy"),
    ],
)
def test_bad_mount_placement(mount, key):
    from uam_pin import UAM
    from uam_pin.errors import InputError

    with pytest.raises(InputError, match=key.replace(".", r"\.")):
        UAM.load(mount=mount)


@pytest.fixture(scope="module")
def thesis_uam():
    from uam_pin import UAM

    return UAM.load()


@pytest.mark.parametrize(
    ("bad", "name"),
    [
        (np.zeros(7), "x"),
        (np.zeros((8, 1)), "x"),
        (np.r_[np.zeros(7), np.nan], "x"),
        (np.r_[np.zeros(7), np.inf], "x"),
    ],
)
def test_mass_matrix_rejects_bad_x(thesis_uam, bad, name):
    from uam_pin.errors import InputError

    with pytest.raises(InputError, match=rf"^{name}\b"):
        thesis_uam.M(bad)
    with pytest.raises(InputError, match=rf"^{name}\b"):
        thesis_uam.coupling(bad, np.zeros(8), np.zeros(8))


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"xdot": np.zeros(9)}, "xdot"),
        ({"xdot": np.r_[np.zeros(7), np.nan]}, "xdot"),
        ({"xddot": np.zeros(3)}, "xddot"),
        ({"xddot": np.r_[np.inf, np.zeros(7)]}, "xddot"),
        ({"f_ext_ned": np.zeros(2)}, "f_ext_ned"),
        ({"tau_ext_frd": np.array([0.0, np.nan, 0.0])}, "tau_ext_frd"),
    ],
)
def test_coupling_rejects_bad_vectors(thesis_uam, kwargs, name):
    from uam_pin.errors import InputError

    args = {"x": np.zeros(8), "xdot": np.zeros(8), "xddot": np.zeros(8)} | kwargs
    with pytest.raises(InputError, match=rf"^{name}\b"):
        thesis_uam.coupling(**args)
    # the same call with good vectors works (the failure is the bad vector's)
    thesis_uam.coupling(np.zeros(8), np.zeros(8), np.zeros(8))


def test_missing_mesh_warns_once_and_keeps_dynamics(tmp_path):
    """Two missing meshes: one warning naming both; the model equals the mesh-free one."""
    from uam_pin import UAM

    text = THESIS_ARM.replace(
        '<geometry><cylinder radius="0.012" length="0.2"/></geometry>',
        '<geometry><mesh filename="meshes/upper_link.stl"/></geometry>',
    ).replace(
        '<geometry><cylinder radius="0.01" length="0.3"/></geometry>',
        '<geometry><mesh filename="package://nowhere_pkg/lower_link.dae"/></geometry>',
    )
    path = tmp_path / "meshy_arm.urdf"
    path.write_text(text)
    assert missing_meshes(text, str(path)) == [
        "meshes/upper_link.stl", "package://nowhere_pkg/lower_link.dae",
    ]
    with pytest.warns(UserWarning) as record:
        uam = UAM.load(arm=path)
    mesh_warnings = [w for w in record if "upper_link.stl" in str(w.message)]
    assert len(mesh_warnings) == 1, [str(w.message) for w in record]
    assert "lower_link.dae" in str(mesh_warnings[0].message)
    ref = UAM.load()
    x = np.r_[0.1, -0.2, 0.3, 0.2, -0.1, 0.4, 0.5, -0.7]
    np.testing.assert_allclose(uam.M(x), ref.M(x), rtol=1e-14, atol=1e-15)


@pytest.mark.parametrize("arm", ["thesis", "flying_arm_2", "so100", "so101", "z1", None])
def test_composed_urdf_is_valid(arm):
    """The composer's output is itself a valid vehicle URDF (unique names, one tree,
    positive composite bodies), and its bodies are the Pinocchio model's."""
    from uam_pin import UAM

    uam = UAM.load(arm=arm, check_thrust=False)
    validate_urdf_text(uam.urdf, f"composed[{arm}]", role="vehicle")
    bodies = composite_bodies(uam.urdf, f"composed[{arm}]")
    assert len(bodies) == uam.model.njoints - 1
    np.testing.assert_allclose(sum(b[0] for b in bodies.values()), uam.total_mass, rtol=1e-12)
