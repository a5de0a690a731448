"""Validation of vehicle and arm URDFs before they are composed (xml.etree only).

The composer (yourdfpy, then Pinocchio) accepts many physically meaningless
URDFs silently or fails with messages that name neither the file nor the
element. :func:`validate_urdf_text` runs first and raises a
:class:`uam_pin.errors.UrdfError` subclass whose message names the file, the
link or joint, and what is expected.

Mass properties are judged on the *composite* bodies that Pinocchio builds:
links joined by ``fixed`` joints are merged into the body of the nearest
ancestor that is the child of a movable joint (or the root). A massless frame
on a fixed joint (a rotor frame, an end-effector frame) is therefore fine, as
long as the body it is merged into has positive mass and a positive definite
inertia. Each single link must still have a non-negative mass and a positive
semidefinite inertia that satisfies the triangle inequality of principal
moments (a point mass, i.e. zero inertia, is a valid link).
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import NoReturn

import numpy as np

from uam_pin.errors import UrdfError

__all__ = [
    "UrdfXmlError",
    "UrdfTreeError",
    "UrdfNumberError",
    "UrdfInertialError",
    "UrdfJointError",
    "UnsupportedJointError",
    "MOVABLE_JOINT_TYPES",
    "validate_urdf_text",
    "composite_bodies",
    "zero_pose_com",
    "missing_meshes",
    "resolve_mesh",
]


class UrdfXmlError(UrdfError):
    """The text is not XML, or its root element is not ``<robot>``."""


class UrdfTreeError(UrdfError):
    """The links and joints do not form one tree (missing/duplicate names, loops)."""


class UrdfNumberError(UrdfError):
    """A number is malformed, has the wrong count, or is not finite."""


class UrdfInertialError(UrdfError):
    """A mass or inertia is missing, non-positive or physically impossible."""


class UrdfJointError(UrdfError):
    """A joint is ill-formed (unknown type, zero axis) or an arm has no movable joint."""


class UnsupportedJointError(UrdfJointError):
    """A joint kind uam-pin refuses: ``mimic``, or ``floating``/``planar`` in an arm."""


#: Joint types that add a degree of freedom supported in an arm.
MOVABLE_JOINT_TYPES = frozenset({"revolute", "continuous", "prismatic"})
_ALL_JOINT_TYPES = MOVABLE_JOINT_TYPES | {"fixed", "floating", "planar"}
_ROLES = ("vehicle", "arm")

#: Relative tolerance of the positive-(semi)definiteness and triangle-inequality tests.
INERTIA_RTOL = 1e-9


@dataclass
class _Link:
    name: str
    mass: float = 0.0
    has_inertial: bool = False
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))  # [m], link frame
    R_com: np.ndarray = field(default_factory=lambda: np.eye(3))  # inertia frame in link frame
    inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))  # [kg m^2] about COM


@dataclass
class _Joint:
    name: str
    type: str
    parent: str
    child: str
    xyz: np.ndarray
    rpy: np.ndarray


def _fail(cls: type[UrdfError], source: str, what: str, problem: str, expected: str) -> NoReturn:
    """Raise ``cls`` with the uniform message ``<file>: <what>: <problem>; expected <...>``."""
    raise cls(f"{source}: {what}: {problem}; expected {expected}")


def _R_from_rpy(rpy: np.ndarray) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _local(tag: str) -> str:
    """Tag without an XML namespace."""
    return tag.rsplit("}", 1)[-1]


class _Reader:
    """Parses numbers of one URDF with messages that name ``source`` and the element."""

    def __init__(self, source: str):
        self.source = source

    def floats(self, elem: ET.Element, attr: str, n: int, default: str | None, what: str):
        raw = elem.get(attr, default)
        if raw is None:
            _fail(
                UrdfNumberError, self.source, what,
                f"<{_local(elem.tag)}> has no '{attr}' attribute", f"{n} number(s)",
            )
        parts = raw.split()
        try:
            values = np.array([float(s) for s in parts], dtype=float)
        except ValueError:
            _fail(
                UrdfNumberError, self.source, what,
                f"<{_local(elem.tag)} {attr}=\"{raw}\"> is not numeric", f"{n} number(s)",
            )
        if values.size != n:
            _fail(
                UrdfNumberError, self.source, what,
                f"<{_local(elem.tag)} {attr}=\"{raw}\"> has {values.size} value(s)",
                f"exactly {n} number(s)",
            )
        if not np.all(np.isfinite(values)):
            _fail(
                UrdfNumberError, self.source, what,
                f"<{_local(elem.tag)} {attr}=\"{raw}\"> is not finite",
                "finite numbers (no nan/inf)",
            )
        return values

    def origin(self, parent: ET.Element, what: str) -> tuple[np.ndarray, np.ndarray]:
        elem = parent.find("origin")
        if elem is None:
            return np.zeros(3), np.zeros(3)
        return (
            self.floats(elem, "xyz", 3, "0 0 0", what),
            self.floats(elem, "rpy", 3, "0 0 0", what),
        )


def _parse_root(text: str, source: str) -> ET.Element:
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        _fail(UrdfXmlError, source, "file", f"is not well-formed XML ({exc})", "a URDF XML file")
    except (TypeError, ValueError) as exc:
        _fail(UrdfXmlError, source, "file", f"cannot be parsed as XML ({exc})", "URDF text")
    if _local(root.tag) != "robot":
        _fail(
            UrdfXmlError, source, "root element",
            f"is <{_local(root.tag)}>", "<robot name=...> as the root element of a URDF",
        )
    for elem in root.iter():
        if isinstance(elem.tag, str) and "xacro" in elem.tag:
            _fail(
                UrdfXmlError, source, f"element <{elem.tag}>",
                "is an unexpanded xacro macro", "plain URDF (run `xacro` on the file first)",
            )
    return root


def _parse_link(elem: ET.Element, rd: _Reader) -> _Link:
    name = elem.get("name")
    what = f"link '{name}'"
    link = _Link(name=name)
    inertial = elem.find("inertial")
    if inertial is None:
        return link
    link.has_inertial = True
    link.com, rpy = rd.origin(inertial, what + " <inertial>")
    link.R_com = _R_from_rpy(rpy)
    mass_elem = inertial.find("mass")
    if mass_elem is None:
        _fail(
            UrdfInertialError, rd.source, what,
            "<inertial> has no <mass>", "<mass value=\"m\"/> with m > 0 [kg]",
        )
    link.mass = float(rd.floats(mass_elem, "value", 1, None, what + " <mass>")[0])
    if link.mass < 0.0:
        _fail(
            UrdfInertialError, rd.source, what,
            f"has negative mass {link.mass:g} kg", "a mass >= 0 [kg] (> 0 for a moving body)",
        )
    inertia_elem = inertial.find("inertia")
    if inertia_elem is None:
        _fail(
            UrdfInertialError, rd.source, what,
            "<inertial> has no <inertia>", "<inertia ixx= ixy= ixz= iyy= iyz= izz=/> [kg m^2]",
        )
    c = {
        k: float(rd.floats(inertia_elem, k, 1, None, what + " <inertia>")[0])
        for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    }
    link.inertia = np.array(
        [
            [c["ixx"], c["ixy"], c["ixz"]],
            [c["ixy"], c["iyy"], c["iyz"]],
            [c["ixz"], c["iyz"], c["izz"]],
        ]
    )
    _check_link_inertia(link, rd.source)
    return link


def _check_link_inertia(link: _Link, source: str) -> None:
    """Each link: inertia PSD, triangle inequality; zero mass needs zero inertia."""
    what = f"link '{link.name}'"
    inertia = link.inertia
    scale = float(np.max(np.abs(inertia)))
    if link.mass == 0.0:
        if scale > 0.0:
            _fail(
                UrdfInertialError, source, what,
                "has zero mass but a non-zero inertia",
                "a zero inertia for a massless frame, or a mass > 0 [kg]",
            )
        return
    if scale == 0.0:
        return  # a point mass: valid as a link; its composite body is checked later
    eig = np.linalg.eigvalsh(inertia)
    tol = INERTIA_RTOL * scale
    if eig[0] < -tol:
        _fail(
            UrdfInertialError, source, what,
            f"inertia is not positive definite (principal moments {_fmt(eig)} kg m^2)",
            "a symmetric positive definite inertia about the COM",
        )
    for k in range(3):
        i, j = [m for m in range(3) if m != k]
        if eig[i] + eig[j] < eig[k] - tol:
            _fail(
                UrdfInertialError, source, what,
                f"principal moments {_fmt(eig)} kg m^2 break the triangle inequality "
                f"({eig[i]:.6g} + {eig[j]:.6g} < {eig[k]:.6g})",
                "I1 + I2 >= I3 for every permutation of the principal moments",
            )


def _fmt(values: Iterable[float]) -> str:
    return "[" + ", ".join(f"{v:.6g}" for v in values) + "]"


def _parse_joint(elem: ET.Element, rd: _Reader, links: Mapping[str, _Link]) -> _Joint:
    name = elem.get("name")
    what = f"joint '{name}'"
    jtype = elem.get("type")
    if jtype not in _ALL_JOINT_TYPES:
        _fail(
            UrdfJointError, rd.source, what,
            f"has type {jtype!r}", f"one of {sorted(_ALL_JOINT_TYPES)}",
        )
    ends = {}
    for end in ("parent", "child"):
        e = elem.find(end)
        link_name = None if e is None else e.get("link")
        if link_name is None:
            _fail(
                UrdfTreeError, rd.source, what,
                f"has no <{end} link=...>", f"a <{end} link=\"...\"/> element",
            )
        if link_name not in links:
            _fail(
                UrdfTreeError, rd.source, what,
                f"{end} link '{link_name}' does not exist",
                f"a {end} link declared with <link name=\"{link_name}\">",
            )
        ends[end] = link_name
    if ends["parent"] == ends["child"]:
        _fail(
            UrdfTreeError, rd.source, what,
            f"connects link '{ends['parent']}' to itself", "different parent and child links",
        )
    if elem.find("mimic") is not None:
        _fail(
            UnsupportedJointError, rd.source, what,
            "is a mimic joint", "independent joints only; uam-pin refuses mimic joints "
            "rather than silently adding a degree of freedom (remove <mimic> or fix the joint)",
        )
    xyz, rpy = rd.origin(elem, what + " <origin>")
    if jtype in MOVABLE_JOINT_TYPES or jtype == "planar":
        axis_elem = elem.find("axis")
        axis = (
            np.array([1.0, 0.0, 0.0])
            if axis_elem is None
            else rd.floats(axis_elem, "xyz", 3, "1 0 0", what + " <axis>")
        )
        if float(np.linalg.norm(axis)) < 1e-12:
            _fail(
                UrdfJointError, rd.source, what,
                f"{jtype} joint has a zero axis {_fmt(axis)}", "a non-zero <axis xyz=...>",
            )
    limit = elem.find("limit")
    if limit is not None:
        bounds = {}
        for attr in ("lower", "upper", "effort", "velocity"):
            if limit.get(attr) is not None:
                try:
                    bounds[attr] = float(limit.get(attr))
                except ValueError:
                    _fail(
                        UrdfNumberError, rd.source, what,
                        f"<limit {attr}=\"{limit.get(attr)}\"> is not numeric", "a number",
                    )
                if math.isnan(bounds[attr]):
                    _fail(
                        UrdfNumberError, rd.source, what,
                        f"<limit {attr}> is nan", "a number (inf is allowed for no limit)",
                    )
        if bounds.get("lower", -math.inf) > bounds.get("upper", math.inf):
            _fail(
                UrdfJointError, rd.source, what,
                f"lower limit {bounds['lower']:g} > upper limit {bounds['upper']:g}",
                "lower <= upper",
            )
    return _Joint(name, jtype, ends["parent"], ends["child"], xyz, rpy)


def _composite(links: list[tuple[_Link, np.ndarray, np.ndarray]]):
    """Mass [kg], COM [m] and inertia about the COM [kg m^2] of rigidly joined links.

    Args:
        links: (link, R_body_link (3,3), p_body_link (3,)) for each merged link.
    """
    mass = sum(lk.mass for lk, _, _ in links)
    if mass <= 0.0:
        return mass, np.zeros(3), np.zeros((3, 3))
    coms = [(lk.mass, R @ lk.com + p) for lk, R, p in links]
    com = sum(m * c for m, c in coms) / mass
    inertia = np.zeros((3, 3))
    for lk, R, p in links:
        R_c = R @ lk.R_com
        d = R @ lk.com + p - com
        inertia += R_c @ lk.inertia @ R_c.T + lk.mass * (float(d @ d) * np.eye(3) - np.outer(d, d))
    return mass, com, inertia


@dataclass
class _Tree:
    links: dict[str, _Link]
    joints: dict[str, _Joint]
    root: str
    #: composite bodies: first link name -> [(link, R_body_link, p_body_link)]
    groups: dict[str, list[tuple[_Link, np.ndarray, np.ndarray]]]
    #: the movable joint that moves each composite body (None for the root)
    body_joint: dict[str, _Joint | None]


def _parse_tree(text: str, source: str) -> _Tree:
    """Parse links and joints, check names and tree shape, group fixed-joined links."""
    rd = _Reader(source)
    root = _parse_root(text, source)

    links: dict[str, _Link] = {}
    for elem in root.findall("link"):
        name = elem.get("name")
        if not name:
            _fail(UrdfTreeError, source, "a <link>", "has no name", "<link name=\"...\">")
        if name in links:
            _fail(
                UrdfTreeError, source, f"link '{name}'",
                "is declared more than once", "unique link names",
            )
        links[name] = _parse_link(elem, rd)
    if not links:
        _fail(UrdfTreeError, source, "robot", "has no <link>", "at least one <link>")

    joints: dict[str, _Joint] = {}
    parent_joint: dict[str, _Joint] = {}
    for elem in root.findall("joint"):
        name = elem.get("name")
        if not name:
            _fail(UrdfTreeError, source, "a <joint>", "has no name", "<joint name=\"...\">")
        if name in joints:
            _fail(
                UrdfTreeError, source, f"joint '{name}'",
                "is declared more than once", "unique joint names",
            )
        joint = _parse_joint(elem, rd, links)
        if joint.child in parent_joint:
            _fail(
                UrdfTreeError, source, f"joint '{name}'",
                f"makes link '{joint.child}' a child a second time "
                f"(already of joint '{parent_joint[joint.child].name}')",
                "a tree: every link has at most one parent joint",
            )
        joints[name] = joint
        parent_joint[joint.child] = joint

    roots = [n for n in links if n not in parent_joint]
    if len(roots) != 1:
        _fail(
            UrdfTreeError, source, "robot",
            f"has {len(roots)} root links {roots}" if roots else "has no root link (a loop)",
            "exactly one root link (every other link the child of one joint)",
        )
    root_name = roots[0]
    children: dict[str, list[_Joint]] = {n: [] for n in links}
    for j in joints.values():
        children[j.parent].append(j)

    # Walk the tree and merge links on fixed joints into composite bodies.
    # body_of[link] = (first link of its body, R_body_link, p_body_link)
    body_of: dict[str, tuple[str, np.ndarray, np.ndarray]] = {
        root_name: (root_name, np.eye(3), np.zeros(3))
    }
    body_joint: dict[str, _Joint | None] = {root_name: None}
    stack = [root_name]
    while stack:
        parent = stack.pop()
        body, R_bp, p_bp = body_of[parent]
        for j in children[parent]:
            if j.type == "fixed":
                body_of[j.child] = (body, R_bp @ _R_from_rpy(j.rpy), R_bp @ j.xyz + p_bp)
            else:
                body_of[j.child] = (j.child, np.eye(3), np.zeros(3))
                body_joint[j.child] = j
            stack.append(j.child)
    unreached = [n for n in links if n not in body_of]
    if unreached:
        _fail(
            UrdfTreeError, source, f"link '{unreached[0]}'",
            f"is part of a kinematic loop not connected to the root '{root_name}'",
            "a tree of joints",
        )
    groups: dict[str, list[tuple[_Link, np.ndarray, np.ndarray]]] = {}
    for name, (body, R, p) in body_of.items():
        groups.setdefault(body, []).append((links[name], R, p))
    return _Tree(links, joints, root_name, groups, body_joint)


def composite_bodies(text: str, source: str) -> dict[str, tuple[float, np.ndarray, np.ndarray]]:
    """Mass properties of the rigid bodies left after merging fixed joints.

    Args:
        text: the URDF XML text.
        source: a name for the file in messages.

    Returns:
        ``{first link name: (mass [kg], com (3,) [m], inertia about the COM (3, 3)
        [kg m^2])}``, COM and inertia expressed in that link's frame; the root
        body is keyed by the root link. Pinocchio's body inertias equal these.

    Raises:
        UrdfError: as :func:`validate_urdf_text` for syntax, numbers and tree shape.
    """
    tree = _parse_tree(text, source)
    return {body: _composite(members) for body, members in tree.groups.items()}


def zero_pose_com(text: str, source: str, skip_links=()) -> tuple[float, np.ndarray]:
    """Mass [kg] and centre of mass [m] in the root link's frame, every joint at zero.

    Args:
        text: the URDF XML text.
        source: a name for the file in messages.
        skip_links: links whose mass is left out (e.g. a base an arm does not carry).

    Raises:
        UrdfError: as :func:`validate_urdf_text` for syntax, numbers and tree shape.
    """
    tree = _parse_tree(text, source)
    children: dict[str, list[_Joint]] = {n: [] for n in tree.links}
    for j in tree.joints.values():
        children[j.parent].append(j)
    placement = {tree.root: (np.eye(3), np.zeros(3))}
    stack = [tree.root]
    while stack:
        parent = stack.pop()
        R_p, p_p = placement[parent]
        for j in children[parent]:  # a movable joint at zero is its origin alone
            placement[j.child] = (R_p @ _R_from_rpy(j.rpy), R_p @ j.xyz + p_p)
            stack.append(j.child)
    skip = set(skip_links)
    mass, moment = 0.0, np.zeros(3)
    for name, (R, p) in placement.items():
        link = tree.links[name]
        if name in skip or link.mass <= 0.0:
            continue
        mass += link.mass
        moment += link.mass * (R @ link.com + p)
    return mass, (moment / mass if mass > 0.0 else np.zeros(3))


def validate_urdf_text(text: str, source: str, *, role: str) -> None:
    """Check that a URDF is a valid tree of physically meaningful rigid bodies.

    Args:
        text: the URDF XML text.
        source: a name for the file in messages (usually its path).
        role: ``"vehicle"`` (the free-flying root body: its composite root body
            must have positive mass) or ``"arm"`` (needs at least one movable
            joint; its root body is merged into the vehicle and may be massless;
            ``floating``/``planar`` joints are refused).

    Raises:
        UrdfXmlError: not XML, no ``<robot>`` root, unexpanded xacro.
        UrdfTreeError: missing parent/child link, duplicate link or joint name,
            a link with two parents, several root links, a kinematic loop.
        UrdfNumberError: malformed or non-finite origin, axis, mass, inertia, limit.
        UrdfInertialError: a moving (composite) body without positive mass or with
            a singular inertia; a link with negative mass, or an inertia that is
            not positive semidefinite or breaks the triangle inequality.
        UrdfJointError: unknown joint type, zero axis, lower > upper, an arm without
            a movable joint.
        UnsupportedJointError: a ``mimic`` joint; ``floating``/``planar`` in an arm.
        ValueError: ``role`` is neither "vehicle" nor "arm" (a programming error).
    """
    if role not in _ROLES:
        raise ValueError(f"role must be one of {_ROLES}, got {role!r}")
    tree = _parse_tree(text, source)
    joints = tree.joints

    if role == "arm":
        for j in joints.values():
            if j.type in ("floating", "planar"):
                _fail(
                    UnsupportedJointError, source, f"joint '{j.name}'",
                    f"is a {j.type} joint in an arm",
                    "revolute, continuous, prismatic or fixed joints only: the vehicle "
                    "already carries the free-flying base, and a multi-DOF joint would "
                    "silently add unactuated degrees of freedom",
                )
        if not any(j.type in MOVABLE_JOINT_TYPES for j in joints.values()):
            _fail(
                UrdfJointError, source, f"robot (root link '{tree.root}')",
                "has no movable joint",
                "an arm with at least one revolute, continuous or prismatic joint "
                "(use arm=None for a bare vehicle)",
            )

    for body, members in tree.groups.items():
        if body == tree.root and role == "arm":
            continue  # merged into the vehicle body by the composer
        joint = tree.body_joint[body]
        merged = [lk.name for lk, _, _ in members]
        what = (
            f"link '{body}' (moved by joint '{joint.name}')"
            if joint is not None
            else f"root link '{body}' (the vehicle body)"
        )
        if len(merged) > 1:
            what += f", merged with fixed links {merged[1:]}"
        if not any(lk.has_inertial for lk, _, _ in members):
            _fail(
                UrdfInertialError, source, what,
                "has no <inertial>",
                "an <inertial> with a mass > 0 [kg] on this link or a link fixed to it",
            )
        mass, _, inertia = _composite(members)
        if mass <= 0.0:
            _fail(
                UrdfInertialError, source, what,
                f"has total mass {mass:g} kg", "a mass > 0 [kg] for a moving body",
            )
        eig = np.linalg.eigvalsh(inertia)
        if eig[-1] <= 0.0 or eig[0] <= INERTIA_RTOL * eig[-1]:
            _fail(
                UrdfInertialError, source, what,
                f"composite inertia is singular (principal moments {_fmt(eig)} kg m^2)",
                "a positive definite rotational inertia for a moving body "
                "(a point mass alone cannot be simulated)",
            )


def _package_dir_candidates(package_dirs) -> list[tuple[str | None, Path]]:
    """Normalize package_dirs to (package name or None, directory)."""
    if package_dirs is None:
        return []
    if isinstance(package_dirs, (str, os.PathLike)):
        package_dirs = [package_dirs]
    if isinstance(package_dirs, Mapping):
        return [(str(k), Path(v)) for k, v in package_dirs.items()]
    return [(None, Path(d)) for d in package_dirs]


def resolve_mesh(filename: str, urdf_dir: Path, package_dirs) -> Path | None:
    """Path of an existing mesh file, or None."""
    if filename.startswith("package://"):
        rest = filename[len("package://"):]
        pkg, _, rel = rest.partition("/")
        for name, d in _package_dir_candidates(package_dirs):
            if name is not None:
                options = [d / rel] if name == pkg else []
            else:
                options = [d / pkg / rel]
                if d.name == pkg:
                    options.append(d / rel)
            for cand in options:
                if cand.is_file():
                    return cand
        return None
    if filename.startswith("file://"):
        filename = filename[len("file://"):]
    path = Path(filename)
    if not path.is_absolute():
        path = urdf_dir / path
    return path if path.is_file() else None


def missing_meshes(text: str, source: str, package_dirs=None) -> list[str]:
    """Mesh filenames of a URDF that cannot be found on disk.

    ``package://pkg/rel`` is looked up as ``D/pkg/rel`` for each directory ``D``
    of ``package_dirs`` (as Pinocchio does), also as ``D/rel`` when ``D`` is
    named ``pkg``; ``package_dirs`` may also map package names to directories.
    ``file://`` and plain paths are resolved relative to the URDF's directory
    (the parent of ``source``).

    Args:
        text: the URDF XML text.
        source: the URDF's path (for relative mesh paths and messages).
        package_dirs: directories (or ``{package: directory}``) for ``package://``.

    Returns:
        The unresolved ``filename`` attributes, each once, in file order.

    Raises:
        UrdfXmlError: the text is not a URDF.
    """
    root = _parse_root(text, source)
    urdf_dir = Path(source).resolve().parent
    missing: list[str] = []
    for mesh in root.iter("mesh"):
        filename = mesh.get("filename")
        if not filename or filename in missing:
            continue
        if resolve_mesh(filename, urdf_dir, package_dirs) is None:
            missing.append(filename)
    return missing
