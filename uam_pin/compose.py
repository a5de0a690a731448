"""Compose a vehicle URDF and an arm URDF into one UAM URDF (with yourdfpy).

The arm's root link is fixed to the vehicle's root link (the FLU body frame at the
geometric centre) by a ``fixed`` joint named ``arm_mount_joint`` whose origin is the
mount placement. Arm link and joint names that collide with the vehicle's get an
``arm__`` prefix.

Unlimited arm joints: Pinocchio models a ``continuous`` joint with two coordinates
(cos, sin; nq = 2 for nv = 1), while the thesis coordinates are joint angles, one
per DOF. A ``continuous`` joint is therefore written as a ``revolute`` joint
without bounds, and listed in ``ComposedUrdf.unlimited_joints``; so are revolute
and prismatic joints whose URDF gives no usable bounds (no ``<limit>``, no
``lower``/``upper``, ``lower == upper`` such as the ``[0, 0]`` that CAD exporters
write when no limit was set, or an infinite bound, which Pinocchio's parser
rejects). ``uam_pin.UAM`` gives them the limits (-inf, inf) and warns about every
one that is not ``continuous``.
"""

from __future__ import annotations

import copy
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from uam_pin.arms import ArmSpec
from uam_pin.errors import MountError, UamWarning, UrdfError
from uam_pin.paths import example_robot_data_share
from uam_pin.validate import resolve_mesh

if TYPE_CHECKING:  # imported where used: it costs ~2.4 s (trimesh), see compose_cache
    import yourdfpy

__all__ = ["ComposedUrdf", "compose", "read_urdf", "dynamics_only_urdf", "rpy_matrix"]


@dataclass(frozen=True)
class ComposedUrdf:
    """The composed URDF and what the model layer needs to know about it."""

    text: str
    root_link: str
    arm_root: str | None
    ee_frame: str | None
    package_dirs: tuple[str, ...]
    missing_meshes: tuple[str, ...]
    vehicle_mass: float
    #: (joint name, why it is unlimited) for each arm joint without bounds
    #: ("continuous", "limits [0, 0]", ...): see the module docstring.
    unlimited_joints: tuple[tuple[str, str], ...] = ()


def rpy_matrix(xyz, rpy) -> np.ndarray:
    """Homogeneous transform of a URDF origin (fixed-axis roll, pitch, yaw)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    T = np.eye(4)
    T[:3, :3] = np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )
    T[:3, 3] = xyz
    return T


def _validate(text: str, source: str, role: str) -> None:
    """Run the URDF checks of ``uam_pin.validate`` (clear errors before yourdfpy)."""
    from uam_pin.validate import validate_urdf_text

    validate_urdf_text(text, source, role=role)


def read_urdf(path: Path, role: str) -> yourdfpy.Robot:
    """Read and validate a URDF file; return its yourdfpy robot description."""
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise UrdfError(f"{path}: cannot read the URDF ({exc})") from exc
    _validate(text, str(path), role)
    import yourdfpy

    urdf = yourdfpy.URDF.load(
        str(path), build_scene_graph=False, load_meshes=False, load_collision_meshes=False
    )
    return copy.deepcopy(urdf.robot)


def _root_link(robot: yourdfpy.Robot) -> str:
    children = {j.child for j in robot.joints}
    roots = [link.name for link in robot.links if link.name not in children]
    if len(roots) != 1:
        raise UrdfError(f"robot {robot.name!r}: expected one root link, found {roots}")
    return roots[0]


def _scale_link_mass(link: yourdfpy.Link, mass: float) -> None:
    inertial = link.inertial
    scale = mass / inertial.mass
    inertial.mass = mass
    inertial.inertia = np.asarray(inertial.inertia) * scale


def _prepare_arm(robot: yourdfpy.Robot, spec: ArmSpec, taken: set[str]) -> tuple[str, dict]:
    """Drop/strip links of the arm per its spec, rename collisions. Returns (root, renames)."""
    drop = set(spec.drop_links)
    robot.links = [link for link in robot.links if link.name not in drop]
    robot.joints = [j for j in robot.joints if j.parent not in drop and j.child not in drop]
    for link in robot.links:
        if link.name in spec.massless_links:
            link.inertial = None
            link.visuals = []
            link.collisions = []
        if link.name in spec.mass_overrides:
            _scale_link_mass(link, spec.mass_overrides[link.name])
    root = spec.root or _root_link(robot)
    if root not in {link.name for link in robot.links}:
        raise MountError(
            f"arm {spec.name!r} ({spec.path}): mount link {root!r} not found; links are "
            f"{[link.name for link in robot.links]}"
        )
    renames = {}
    for item in [*robot.links, *robot.joints]:
        if item.name in taken:
            renames[item.name] = "arm__" + item.name
    for link in robot.links:
        link.name = renames.get(link.name, link.name)
    for joint in robot.joints:
        joint.name = renames.get(joint.name, joint.name)
        joint.parent = renames.get(joint.parent, joint.parent)
        joint.child = renames.get(joint.child, joint.child)
    # A joint named like a link (Z1's fixed joint and link "gripperStator") gives two
    # Pinocchio frames of one name, and getFrameId(name) then raises: the joint yields.
    names = {link.name for link in robot.links} | taken
    for joint in robot.joints:
        if joint.name in {link.name for link in robot.links}:
            new = f"{joint.name}_joint"
            while new in names:
                new += "_"
            names.add(new)
            joint.name = new
    return renames.get(root, root), renames


def _unbounded_reason(joint) -> str | None:
    """Why a movable joint has no usable bounds (None: it has them)."""
    if joint.type == "continuous":
        return "continuous"
    if joint.type not in ("revolute", "prismatic"):
        return None
    limit = joint.limit
    if limit is None:
        return "no <limit> element"
    if limit.lower is None or limit.upper is None:
        return "no lower/upper in its <limit>"
    lower, upper = float(limit.lower), float(limit.upper)
    if lower == upper or not (np.isfinite(lower) and np.isfinite(upper)):
        return f"limits [{lower:g}, {upper:g}]"
    return None


def _free_unbounded_joints(robot: yourdfpy.Robot) -> tuple[tuple[str, str], ...]:
    """Write every arm joint without usable bounds as an unbounded 1-DOF joint.

    ``continuous`` becomes ``revolute`` (one angle, not Pinocchio's cos/sin pair);
    the bounds are dropped (Pinocchio then reads [0, 0]; ``uam_pin.UAM`` replaces
    them with (-inf, inf)). Returns (joint name, reason) per joint changed.
    """
    import yourdfpy

    out = []
    for joint in robot.joints:
        reason = _unbounded_reason(joint)
        if reason is None:
            continue
        old = joint.limit
        joint.type = "revolute" if joint.type == "continuous" else joint.type
        joint.limit = yourdfpy.Limit(
            effort=0.0 if old is None or old.effort is None else old.effort,
            velocity=0.0 if old is None or old.velocity is None else old.velocity,
        )
        out.append((joint.name, reason))
    return tuple(out)


def _package_dirs() -> tuple[str, ...]:
    share = example_robot_data_share()
    return (str(share),) if share is not None else ()


def _resolve_meshes(robot: yourdfpy.Robot, base_dir: Path, package_dirs) -> list[str]:
    """Make mesh paths absolute; drop visuals whose mesh is missing. Returns the missing."""
    missing = []
    for link in robot.links:
        kept = []
        for visual in link.visuals:
            mesh = visual.geometry.mesh if visual.geometry is not None else None
            if mesh is None:
                kept.append(visual)
                continue
            resolved = resolve_mesh(mesh.filename, base_dir, package_dirs)
            if resolved is None:
                missing.append(f"{mesh.filename} (link {link.name})")
                continue
            mesh.filename = str(resolved)
            kept.append(visual)
        link.visuals = kept
        link.collisions = []
    return missing


def compose(
    vehicle_path: Path,
    arm: ArmSpec | None,
    mount_xyz=None,
    mount_rpy=None,
) -> ComposedUrdf:
    """Compose vehicle and arm into one URDF text.

    Args:
        vehicle_path: vehicle URDF; its root link is the body frame (FLU).
        arm: the arm to mount, or None for a bare vehicle.
        mount_xyz, mount_rpy: placement of the arm root in the body frame [m], [rad];
            None takes the arm's default.

    Returns:
        The composed URDF (mesh paths absolute, missing meshes dropped and listed).
    """
    import yourdfpy

    vehicle = read_urdf(vehicle_path, role="vehicle")
    root = _root_link(vehicle)
    vehicle_mass = sum(link.inertial.mass for link in vehicle.links if link.inertial is not None)
    package_dirs = _package_dirs()
    missing = _resolve_meshes(vehicle, Path(vehicle_path).parent, package_dirs)
    arm_root = None
    ee_frame = None
    unlimited: tuple[tuple[str, str], ...] = ()
    if arm is not None:
        arm_robot = read_urdf(arm.path, role="arm")
        taken = {link.name for link in vehicle.links} | {j.name for j in vehicle.joints}
        arm_root, renames = _prepare_arm(arm_robot, arm, taken)
        unlimited = _free_unbounded_joints(arm_robot)
        missing += _resolve_meshes(arm_robot, Path(arm.path).parent, package_dirs)
        xyz = arm.mount_xyz if mount_xyz is None else mount_xyz
        rpy = arm.mount_rpy if mount_rpy is None else mount_rpy
        origin = rpy_matrix(np.asarray(xyz, float), np.asarray(rpy, float))
        mount = yourdfpy.Joint(
            name="arm_mount_joint", type="fixed", parent=root, child=arm_root, origin=origin
        )
        vehicle.links += arm_robot.links
        vehicle.joints += [mount, *arm_robot.joints]
        known = {m.name for m in vehicle.materials}
        vehicle.materials += [m for m in arm_robot.materials if m.name not in known]
        ee_frame = arm.ee_frame
        if ee_frame is not None:
            ee_frame = renames.get(ee_frame, ee_frame)
        else:
            ee_frame = _last_link(arm_robot, arm_root)
        vehicle.name = f"{vehicle.name}__{arm.name}"
    if missing:
        warnings.warn(
            "missing meshes, replaced by primitives in views (dynamics unaffected):\n  "
            + "\n  ".join(missing),
            UamWarning,
            stacklevel=3,
        )
    text = yourdfpy.URDF(robot=vehicle, build_scene_graph=False, load_meshes=False)
    xml = text.write_xml_string()
    if isinstance(xml, bytes):
        xml = xml.decode()
    return ComposedUrdf(
        xml,
        root,
        arm_root,
        ee_frame,
        package_dirs,
        tuple(missing),
        float(vehicle_mass),
        unlimited,
    )


def _last_link(robot: yourdfpy.Robot, root: str) -> str:
    """The deepest link of the arm's kinematic tree (first one found)."""
    children: dict[str, list[str]] = {}
    for joint in robot.joints:
        children.setdefault(joint.parent, []).append(joint.child)
    best, depth, stack = root, 0, [(root, 0)]
    while stack:
        link, d = stack.pop()
        if d > depth:
            best, depth = link, d
        stack += [(c, d + 1) for c in children.get(link, [])]
    return best


def dynamics_only_urdf(text: str, root_link: str) -> str:
    """A copy for other engines: no visuals/collisions and a ``floating`` joint from ``world``."""
    import io

    import yourdfpy

    urdf = yourdfpy.URDF.load(io.BytesIO(text.encode()), build_scene_graph=False, load_meshes=False)
    robot = copy.deepcopy(urdf.robot)
    for link in robot.links:
        link.visuals = []
        link.collisions = []
    robot.materials = []
    robot.links.insert(0, yourdfpy.Link(name="world"))
    robot.joints.insert(
        0,
        yourdfpy.Joint(
            name="world_to_base",
            type="floating",
            parent="world",
            child=root_link,
            origin=np.eye(4),
        ),
    )
    out = yourdfpy.URDF(robot=robot, build_scene_graph=False, load_meshes=False)
    xml = out.write_xml_string()
    return xml.decode() if isinstance(xml, bytes) else xml
