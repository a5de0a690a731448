"""Known vehicles and arms, by name.

Each arm entry says which URDF to read, which links to drop (a carried base such as
Borinot's hexarotor or Z1's ``world``), which link becomes the arm's root, the
end-effector frame, and a default mount placement on the vehicle (FLU).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from uam_pin.errors import UnknownArmError
from uam_pin.paths import example_robot_data_share, project_urdf

__all__ = ["ArmSpec", "KNOWN_ARMS", "KNOWN_VEHICLES", "arm_spec", "vehicle_path"]

KNOWN_VEHICLES: dict[str, str] = {
    "thesis": "thesis_quadrotor.urdf",  # Table 4.1
    "ibvs": "ibvs_quadrotor.urdf",  # Table 3.2
    "hexarotor": "hexarotor.urdf",  # not in the thesis: a heavy-lift vehicle for z1
}


@dataclass(frozen=True)
class ArmSpec:
    """How to take an arm out of a URDF and mount it on a vehicle.

    Attributes:
        name: registry name.
        path: URDF file.
        root: the link that is fixed to the vehicle.
        ee_frame: end-effector frame name (None: the last link of the chain).
        drop_links: links removed before mounting (and the joints to them).
        massless_links: links whose inertial and visuals are removed (a carried
            base that the vehicle replaces).
        mass_overrides: link -> mass [kg]; the inertia tensor is scaled with it.
        mount_xyz, mount_rpy: default placement of ``root`` in the vehicle's FLU
            body frame [m], [rad].
        note: why an entry deviates from its URDF.
    """

    name: str
    path: Path
    root: str
    ee_frame: str | None
    drop_links: tuple[str, ...] = ()
    massless_links: tuple[str, ...] = ()
    mass_overrides: dict[str, float] = field(default_factory=dict)
    mount_xyz: tuple[float, float, float] = (0.0, 0.0, -0.05)
    mount_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    note: str = ""


def _erd(rel: str) -> Path:
    share = example_robot_data_share()
    if share is None:
        raise UnknownArmError(
            "example-robot-data is not installed: `pip install example-robot-data`"
        )
    return share / "example-robot-data" / "robots" / rel


_PI = 3.141592653589793

_ARMS = {
    "thesis": lambda: ArmSpec(
        "thesis",
        project_urdf("thesis_arm_2dof.urdf"),
        root="arm_mount",
        ee_frame="end_effector",
        note="Table 4.2; mount 0.05 m below the centre (Fig. 4.1).",
    ),
    "flying_arm_2": lambda: ArmSpec(
        "flying_arm_2",
        _erd("borinot_description/urdf/borinot_flying_arm_2.urdf"),
        root="borinot__base_link",
        ee_frame="flying_arm_2__ee",
        massless_links=("borinot__base_link",),
        mount_xyz=(0.0, 0.0, 0.0),
        note="Borinot's hexarotor base is replaced by our vehicle: its link is kept "
        "as a massless mount frame, so the arm sits where it sits on Borinot.",
    ),
    "so100": lambda: ArmSpec(
        "so100",
        _erd("so_arm_description/urdf/so100.urdf"),
        root="base",
        ee_frame="jaw",
        mass_overrides={"base": 0.147},
        mount_rpy=(_PI, 0.0, 0.0),
        note="The URDF's 1 kg base link is a placeholder; it is replaced by the "
        "0.147 kg of SO-101's measured base (inertia scaled with the mass).",
    ),
    "so101": lambda: ArmSpec(
        "so101",
        _erd("so_arm_description/urdf/so101.urdf"),
        root="base_link",
        ee_frame="gripper_frame_link",
        mount_rpy=(_PI, 0.0, 0.0),
        note="Mounted upside down under the vehicle.",
    ),
    "z1": lambda: ArmSpec(
        "z1",
        _erd("z1_description/urdf/z1.urdf"),
        root="link00",
        ee_frame="gripperStator",
        drop_links=("world",),
        mount_rpy=(_PI, 0.0, 0.0),
        note="Unitree Z1 (about 5.2 kg): too heavy for the thesis vehicle (178 % of its "
        "thrust); fly it on vehicle 'hexarotor' (51 %).",
    ),
}

#: Names accepted by ``UAM.load(arm=...)`` besides a file path and None.
KNOWN_ARMS = tuple(sorted(_ARMS))


def arm_spec(arm: str | Path) -> ArmSpec:
    """The ArmSpec of a known arm name or of a URDF file path.

    A file path becomes an arm whose root is its URDF root link and whose end
    effector is its last link, mounted 0.05 m below the vehicle centre, the right
    way up or upside down (``mount_rpy = (pi, 0, 0)``), whichever puts its centre
    of mass at the zero pose below its root: an arm must hang under the airframe,
    and URDFs of arms on a table point up (so100, so101 and z1 are flipped for the
    same reason). ``mount.rpy`` overrides the choice.

    Raises:
        UnknownArmError: neither a known name nor an existing file.
    """
    key = str(arm)
    if key in _ARMS:
        return _ARMS[key]()
    path = Path(key)
    if path.suffix.lower() == ".urdf" or path.exists():
        if path.is_dir():
            raise UnknownArmError(f"arm: {path} is a folder; give the arm's .urdf file")
        if not path.is_file():
            raise UnknownArmError(f"arm: URDF file {path} not found")
        return _file_arm(path.resolve())
    raise UnknownArmError(
        f"arm: unknown arm {key!r}; known arms: {', '.join(KNOWN_ARMS)}, "
        "'none' for a bare vehicle, or a path to a .urdf file"
    )


def _file_arm(path: Path) -> ArmSpec:
    """The ArmSpec of a URDF file: mounted so that it hangs (see :func:`arm_spec`)."""
    from uam_pin.errors import UrdfError
    from uam_pin.validate import zero_pose_com

    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise UrdfError(f"{path}: cannot read the arm URDF ({exc})") from exc
    _, com = zero_pose_com(text, str(path))
    if com[2] <= 0.0:
        return ArmSpec(path.stem, path, root="", ee_frame=None)
    return ArmSpec(
        path.stem,
        path,
        root="",
        ee_frame=None,
        mount_rpy=(_PI, 0.0, 0.0),
        note=f"mounted upside down (mount.rpy = [pi, 0, 0]): at its zero pose the arm's "
        f"centre of mass is {com[2]:.3f} m above its root link, so it would stand on the "
        "airframe; set mount.rpy to mount it otherwise",
    )


def vehicle_path(vehicle: str | Path) -> Path:
    """The URDF path of a known vehicle name or a file."""
    key = str(vehicle)
    if key in KNOWN_VEHICLES:
        return project_urdf(KNOWN_VEHICLES[key])
    path = Path(key)
    if not path.is_file():
        raise UnknownArmError(
            f"vehicle: {key!r} is neither a known vehicle ({', '.join(KNOWN_VEHICLES)}) "
            "nor an existing URDF file"
        )
    return path.resolve()
