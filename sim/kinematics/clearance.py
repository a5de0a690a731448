"""Where the arm may be: below the mount plane and out of the airframe's keep-out zone.

The moving points of the arm (joint origins, link COMs, midpoints between
consecutive joints, the end effector; :func:`arm_points_flu`) must stay

- at least ``depth_margin`` below the mount plane (the body x-y plane through the
  arm's root frame);
- outside the airframe keep-out zone: a vertical cylinder about the body z axis
  that covers the rotor discs, from ``clearance`` below the lowest point of the
  vehicle body upwards (:func:`airframe_keepout`).

:func:`clearance_margins` gives those constraints as values >= 0 when satisfied
(what the home-pose optimizer of ``sim.kinematics.home`` imposes); :func:`is_clear`
checks one pose.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from sim.kinematics.limits import search_bounds

__all__ = [
    "AirframeKeepout",
    "airframe_keepout",
    "arm_points_flu",
    "moving_mask",
    "clearance_margins",
    "is_clear",
]

_DEFAULT_PROP_RADIUS = 0.14  # [m], an 11-inch propeller (thesis vehicle)


@dataclass(frozen=True)
class AirframeKeepout:
    """Vertical cylinder about the body z axis that the arm must stay out of (FLU).

    Attributes:
        radius: [m], covers the rotor discs and the body.
        z_bottom_flu: lowest point of the vehicle body, FLU z [m] (negative: below).
    """

    radius: float
    z_bottom_flu: float


def _floats(text: str | None, n: int, default: float = 0.0) -> np.ndarray:
    if not text:
        return np.full(n, default)
    vals = [float(x) for x in text.split()]
    return np.array(vals if len(vals) == n else [default] * n)


_KEEPOUT: dict = {}


def airframe_keepout(uam) -> AirframeKeepout:
    """Keep-out cylinder of the vehicle of ``uam`` from its URDF visuals and rotors.

    radius = max over rotors of (horizontal distance + propeller radius), the
    propeller radius from the rotor link's cylinder visual (0.14 m if none), and at
    least the horizontal half-diagonal of the body's box visuals; z_bottom from the
    lowest box/cylinder/sphere visual of the root link (-0.03 m if none).
    """
    key = hash(uam.urdf)
    if key not in _KEEPOUT:
        _KEEPOUT[key] = _airframe_keepout(uam)
    return _KEEPOUT[key]


def _airframe_keepout(uam) -> AirframeKeepout:
    root = ET.fromstring(uam.urdf)
    links = {lk.get("name"): lk for lk in root.findall("link")}
    rotor_frames = tuple(getattr(uam.rotors, "frames", ()))
    positions = np.asarray(uam.rotors.positions_flu, float)
    radius = 0.0
    for k, pos in enumerate(positions):
        prop_r = _DEFAULT_PROP_RADIUS
        link = links.get(rotor_frames[k]) if k < len(rotor_frames) else None
        if link is not None:
            cyl = link.find("visual/geometry/cylinder")
            if cyl is not None and cyl.get("radius"):
                prop_r = float(cyl.get("radius"))
        radius = max(radius, float(np.hypot(pos[0], pos[1])) + prop_r)
    z_bottom = None
    base = links.get(uam.root_link)
    for vis in base.findall("visual") if base is not None else ():
        xyz = _floats(vis.find("origin").get("xyz") if vis.find("origin") is not None else None, 3)
        geom = vis.find("geometry")
        half_h = None
        if geom is None:
            continue
        if geom.find("box") is not None:
            size = _floats(geom.find("box").get("size"), 3)
            half_h = size[2] / 2
            radius = max(
                radius, float(np.hypot(abs(xyz[0]) + size[0] / 2, abs(xyz[1]) + size[1] / 2))
            )
        elif geom.find("cylinder") is not None:
            half_h = float(geom.find("cylinder").get("length", 0.0)) / 2
        elif geom.find("sphere") is not None:
            half_h = float(geom.find("sphere").get("radius", 0.0))
        if half_h is not None:
            zb = xyz[2] - half_h
            z_bottom = zb if z_bottom is None else min(z_bottom, zb)
    return AirframeKeepout(radius=radius, z_bottom_flu=-0.03 if z_bottom is None else z_bottom)


def _arm_joint_ids(model: pin.Model) -> list[int]:
    return list(range(2, model.njoints))


def _mount_frame_id(uam) -> int:
    """Frame of the arm root: the composer's fixed joint ``arm_mount_joint``."""
    if uam.model.existFrame("arm_mount_joint"):
        return uam.model.getFrameId("arm_mount_joint")
    return uam.model.getFrameId(uam.root_link)


def _geometry(uam):
    """Per-model constants of :func:`arm_points_flu` (joint ids, levers, EE placement)."""
    key = (id(uam.model), hash(uam.urdf), uam.model.nframes)
    geo = _GEOMETRY.get(key)
    if geo is None:
        model = uam.model
        ids = _arm_joint_ids(model)
        idset = set(ids)
        pairs = [(j, model.parents[j]) for j in ids if model.parents[j] in idset]
        ee = None
        if uam.ee_frame is not None:
            fr = model.frames[model.getFrameId(uam.ee_frame)]
            ee = (fr.parentJoint, pin.SE3(fr.placement), fr.parentJoint in idset)
        fm = model.frames[_mount_frame_id(uam)]
        mount_local = pin.SE3(fm.placement)
        geo = (ids, pairs, ee, fm.parentJoint, mount_local)
        _GEOMETRY[key] = geo
    return geo


_GEOMETRY: dict = {}


def arm_points_flu(uam, alpha) -> tuple[np.ndarray, np.ndarray]:
    """Moving points of the arm in the body FLU frame (base at the origin, level).

    Returns:
        (points (k, 3) [m], mount_flu (3,)): joint origins, link COMs, midpoints
        between consecutive joint origins, and the end effector (if any), for the
        arm joints; and the arm root (mount) position.
    """
    model, data = uam.model, uam.data
    ids, pairs, ee, mount_joint, mount_local = _geometry(uam)
    pin.forwardKinematics(model, data, uam.neutral_q(alpha))
    oMi = data.oMi
    pts = [oMi[j].translation for j in ids]
    pts += [oMi[j].act(model.inertias[j].lever) for j in ids]
    pts += [0.5 * (oMi[j].translation + oMi[pj].translation) for j, pj in pairs]
    if ee is not None:
        pj, placement, moving_parent = ee
        p_ee = oMi[pj].act(placement.translation)
        pts.append(p_ee)
        if moving_parent:
            pts.append(0.5 * (p_ee + oMi[pj].translation))
    mount = oMi[mount_joint].act(mount_local.translation)
    return np.array(pts), mount


_MASK: dict = {}


def moving_mask(uam) -> np.ndarray:
    """Which of :func:`arm_points_flu` move with alpha (the first joint origin does not).

    (k,) bool, cached per URDF: found by comparing the points at the zero pose with
    three seeded random poses inside the limits.
    """
    key = hash(uam.urdf)
    if key not in _MASK:
        _MASK[key] = _compute_moving_mask(uam)
    return _MASK[key]


def _compute_moving_mask(uam) -> np.ndarray:
    lo, hi = search_bounds(uam.arm_lower, uam.arm_upper)
    rng = np.random.default_rng(12345)
    p0, _ = arm_points_flu(uam, np.clip(np.zeros(uam.n_arm), lo, hi))
    moved = np.zeros(len(p0), bool)
    for _ in range(3):
        p1, _ = arm_points_flu(uam, rng.uniform(lo, hi))
        moved |= np.linalg.norm(p1 - p0, axis=1) > 1e-9
    return moved


def clearance_margins(
    uam, alpha, depth_margin: float = 0.0, clearance: float = 0.01, keepout=None, mask=None
) -> np.ndarray:
    """Constraint values (>= 0 means satisfied) for every moving arm point.

    Returns:
        (2k,) array: first the depths below the mount plane minus ``depth_margin``
        [m], then the keep-out margins ``max(r - radius, z_lim - z)`` [m], with r the
        horizontal distance from the body z axis and z_lim = z_bottom - clearance.
    """
    ko = airframe_keepout(uam) if keepout is None else keepout
    pts, mount = arm_points_flu(uam, alpha)
    if mask is None:
        mask = moving_mask(uam)
    pts = pts[mask]
    depth = (mount[2] - pts[:, 2]) - depth_margin
    r = np.hypot(pts[:, 0], pts[:, 1])
    keep = np.maximum(r - ko.radius, (ko.z_bottom_flu - clearance) - pts[:, 2])
    return np.concatenate([depth, keep])


def is_clear(uam, alpha, depth_margin: float = 0.0, clearance: float = 0.01, tol=1e-6) -> bool:
    """True if every moving arm point is below the mount plane and outside the keep-out."""
    if uam.n_arm == 0:
        return True
    return bool(np.all(clearance_margins(uam, alpha, depth_margin, clearance) >= -tol))
