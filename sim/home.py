"""Home (retracted) configuration of the arm, Sec. 4.1, for any arm.

Sec. 4.1 chooses the retracted pose that minimises the first moment of mass
about the body origin,

    alpha_h = argmin_alpha || sum_i m_Li p_Li^b(alpha) ||,

because the term sum_i m_Li S(p_Li^b) of eq. 4.2 couples roll/pitch motion into
d_f, and ``sum_i m_Li S(p_Li^b) delta = -S(delta) sum_i m_Li p_Li^b``. Every
component of the vector matters there (delta = W eta_ddot etc. is a general 3-vector),
so the FULL 3-D vector is minimised, not only its horizontal part (whose
minimiser would be the arm hanging straight down, the opposite of "retracted").

Without constraints the minimiser folds the arm up through the vehicle (for the
thesis arm: link 1 straight up, link 2 back down). :func:`home_configuration`
therefore minimises it subject to

- the joint limits (a joint whose range exceeds 2 pi is searched over one turn
  [-pi, pi]);
- every moving point of the arm (joint origins, link COMs, midpoints between
  consecutive joints, the end effector) at least ``depth_margin`` below the
  mount plane (the body x-y plane through the arm's root frame);
- the same points outside the airframe keep-out zone: a vertical cylinder about
  the body z axis that covers the rotor discs, from ``clearance`` below the
  lowest point of the vehicle body upwards (:func:`airframe_keepout`).

SLSQP (scipy) from a deterministic set of starts (the zero pose clipped to the
limits, the middle of the limits, then seeded uniform samples); the best
feasible result wins. The first moment is that of the whole UAM about the body
origin, ``m_total c``: it equals sum_i m_Li p_Li^b plus the constant first moment
of the bodies rigid with the vehicle (zero for the thesis vehicle and arm).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.optimize import minimize

from uam_pin.errors import ConfigError
from uam_pin.frames import T_FLIP

__all__ = [
    "AirframeKeepout",
    "HomeResult",
    "airframe_keepout",
    "first_moment",
    "arm_points_flu",
    "clearance_margins",
    "is_clear",
    "home_configuration",
    "hanging_pose",
    "compare_with_thesis",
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


def first_moment(uam, alpha) -> np.ndarray:
    """First moment of mass of the UAM about the body origin, FRD [kg m], shape (3,).

    ``m_total c(alpha)`` with the base at the origin, level; equals
    ``sum_i m_Li p_Li^b(alpha)`` of Sec. 4.1 plus the constant first moment of
    bodies rigid with the vehicle.
    """
    q = uam.neutral_q(alpha)
    c_flu = pin.centerOfMass(uam.model, uam.data, q)
    m = sum(inertia.mass for inertia in uam.model.inertias)
    return T_FLIP @ (m * np.asarray(c_flu))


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


def _moving_mask(uam) -> np.ndarray:
    """Which of :func:`arm_points_flu` move with alpha (the first joint origin does not)."""
    key = hash(uam.urdf)
    if key not in _MASK:
        _MASK[key] = _compute_moving_mask(uam)
    return _MASK[key]


def _compute_moving_mask(uam) -> np.ndarray:
    lo, hi = _search_bounds(uam)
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
        mask = _moving_mask(uam)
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


@dataclass(frozen=True)
class HomeResult:
    """Outcome of :func:`home_configuration`.

    Attributes:
        alpha: (n_arm,) home pose [rad].
        first_moment_frd: (3,) first moment of mass about the body origin [kg m].
        norm: its norm [kg m].
        constrained: whether the mount-plane / airframe constraints were imposed.
        feasible: whether ``alpha`` satisfies them (always checked).
        n_starts: number of SLSQP starts.
    """

    alpha: np.ndarray
    first_moment_frd: np.ndarray
    norm: float
    constrained: bool
    feasible: bool
    n_starts: int


def _search_bounds(uam) -> tuple[np.ndarray, np.ndarray]:
    lo = np.asarray(uam.arm_lower, float).copy()
    hi = np.asarray(uam.arm_upper, float).copy()
    wide = (hi - lo) > 2 * math.pi
    lo[wide] = np.maximum(lo[wide], -math.pi)
    hi[wide] = np.minimum(hi[wide], math.pi)
    return lo, hi


_CACHE: dict = {}


def home_configuration(
    uam,
    constrained: bool = True,
    depth_margin: float = 0.0,
    clearance: float = 0.01,
    n_random_starts: int = 16,
    seed: int = 0,
    clear_path_to=None,
    n_path_samples: int = 9,
) -> HomeResult:
    """Minimise ||first moment|| (Sec. 4.1) within the limits, optionally constrained.

    Args:
        uam: a ``uam_pin.UAM`` with an arm.
        constrained: impose the mount-plane and airframe constraints (module doc).
        depth_margin: required depth of moving points below the mount plane [m].
        clearance: vertical clearance below the vehicle body inside the keep-out [m].
        n_random_starts: seeded uniform starts besides the two fixed ones.
        seed: seed of those starts (deterministic).
        clear_path_to: optional (n_arm,) pose [rad] (e.g. the extended pose of
            pick-and-place): the straight joint-space move from the home pose to it
            must stay clear too (checked at ``n_path_samples`` interior points).
        n_path_samples: number of interior samples of that move.

    Raises:
        ConfigError: a bare vehicle, or no start converges to a feasible pose.
    """
    if uam.n_arm == 0:
        raise ConfigError("home configuration: the UAM has no arm (arm = none)")
    key = (
        hash(uam.urdf),
        float(uam.payload_mass),
        constrained,
        depth_margin,
        clearance,
        n_random_starts,
        seed,
        None if clear_path_to is None else tuple(np.round(np.asarray(clear_path_to, float), 12)),
        n_path_samples,
    )
    if key in _CACHE:
        return _CACHE[key]
    lo, hi = _search_bounds(uam)
    ko = airframe_keepout(uam)
    mask = _moving_mask(uam)
    rng = np.random.default_rng(seed)
    starts = [np.clip(np.zeros(uam.n_arm), lo, hi), 0.5 * (lo + hi)]
    starts += [rng.uniform(lo, hi) for _ in range(n_random_starts)]
    if clear_path_to is not None and constrained:
        # the plain home pose first, then the fixed and 3 random starts (each costs
        # n_path_samples + 1 constraint evaluations)
        plain = home_configuration(uam, True, depth_margin, clearance, n_random_starts, seed)
        starts = [plain.alpha, *starts[: 2 + min(3, n_random_starts)]]

    def objective(a):
        f = first_moment(uam, a)
        return float(f @ f) * 1e4  # [kg m]^2, scaled to O(1) for SLSQP

    path_s = np.linspace(0.0, 1.0, n_path_samples + 2)[1:-1]
    a_end = None if clear_path_to is None else np.asarray(clear_path_to, float).reshape(-1)
    if a_end is not None and a_end.shape != (uam.n_arm,):
        raise ConfigError(f"clear_path_to: expected {uam.n_arm} joint angles, got {a_end.shape}")

    def margins(a):
        m = [clearance_margins(uam, a, depth_margin, clearance, ko, mask)]
        if a_end is not None:
            m += [
                clearance_margins(uam, a + s * (a_end - a), depth_margin, clearance, ko, mask)
                for s in path_s
            ]
        return np.concatenate(m)

    cons = [{"type": "ineq", "fun": margins}] if constrained else []
    best = None
    for a0 in starts:
        res = minimize(
            objective,
            a0,
            method="SLSQP",
            bounds=list(zip(lo, hi, strict=True)),
            constraints=cons,
            options={"maxiter": 200, "ftol": 1e-12},
        )
        a = np.clip(res.x, lo, hi)
        ok = (not constrained) or np.all(margins(a) >= -1e-6)
        if not ok:
            continue
        val = objective(a)
        if best is None or val < best[0] - 1e-12:
            best = (val, a)
    if best is None:
        raise ConfigError(
            "home configuration: no start reached a pose below the mount plane and clear of the "
            "airframe; check the mount placement (mount.rpy, mount.xyz) or lower "
            "depth_margin/clearance"
        )
    alpha = best[1]
    fm = first_moment(uam, alpha)
    out = HomeResult(
        alpha=alpha,
        first_moment_frd=fm,
        norm=float(np.linalg.norm(fm)),
        constrained=constrained,
        feasible=bool(np.all(margins(alpha) >= -1e-6)),
        n_starts=len(starts),
    )
    _CACHE[key] = out
    return out


_HANGING: dict = {}


def hanging_pose(uam, preferred=None, clearance: float = 0.01) -> np.ndarray:
    """The clear pose nearest ``preferred`` whose centre of mass is under the body origin.

    Minimises the HORIZONTAL first moment ``||P m_total c(alpha)||^2`` (P drops the
    FRD z component), which is the arm's static gravity torque on the vehicle
    divided by g, plus ``1e-3 ||alpha - preferred||^2`` [rad^2] so that among the
    poses with no static torque the one nearest ``preferred`` wins (deterministic,
    SLSQP from ``preferred``), within the joint limits and subject to the
    mount-plane and airframe constraints of :func:`home_configuration`. For the
    thesis arm it is alpha = 0, the "arm hanging straight down" of Sec. 4.4.

    Args:
        uam: a ``uam_pin.UAM`` with an arm.
        preferred: (n_arm,) pose [rad]; default the zero pose kept 0.1 rad inside
            the limits (``sim.arm_reference.safe_fixed_pose``).
        clearance: as in :func:`home_configuration` [m].

    Returns:
        (n_arm,) pose [rad]. A first moment of bodies rigid with the vehicle (an
        arm mounted off the body axis) cannot be removed and stays.

    Raises:
        ConfigError: a bare vehicle, or the optimizer ends outside the constraints.
    """
    from sim.arm_reference import safe_fixed_pose

    if uam.n_arm == 0:
        raise ConfigError("hanging pose: the UAM has no arm (arm = none)")
    lo, hi = _search_bounds(uam)
    a0 = (
        safe_fixed_pose(uam.arm_lower, uam.arm_upper)
        if preferred is None
        else np.asarray(preferred, float).reshape(-1)
    )
    a0 = np.clip(a0, lo, hi)
    key = (hash(uam.urdf), float(uam.payload_mass), tuple(np.round(a0, 12)), clearance)
    if key in _HANGING:
        return _HANGING[key].copy()
    ko, mask = airframe_keepout(uam), _moving_mask(uam)

    def objective(a):
        f = first_moment(uam, a)[:2]
        d = a - a0
        return float(f @ f) * 1e4 + 1e-3 * float(d @ d)

    def margins(a):
        return clearance_margins(uam, a, 0.0, clearance, ko, mask)

    def solve(start):
        res = minimize(
            objective,
            start,
            method="SLSQP",
            bounds=list(zip(lo, hi, strict=True)),
            constraints=[{"type": "ineq", "fun": margins}],
            options={"maxiter": 200, "ftol": 1e-12},
        )
        alpha = np.clip(res.x, lo, hi)
        return alpha, bool(np.all(margins(alpha) >= -1e-6)), res.message

    alpha, clear, message = solve(a0)
    if not clear:
        # From a0 alone SLSQP can stall in the keep-out (Kinova's zero pose lies outside
        # its limits, so a0 is folded into the airframe): the middle of the limits, then
        # seeded random starts; the best clear pose wins.
        rng = np.random.default_rng(0)
        starts = [0.5 * (lo + hi)] + [rng.uniform(lo, hi) for _ in range(_HANGING_RESTARTS)]
        found = [sol for sol in map(solve, starts) if sol[1]]
        if not found:
            raise ConfigError(
                f"hanging pose: SLSQP ended at a pose that is not clear of the airframe from "
                f"{len(starts) + 1} starts ({message}); check the mount placement of arm "
                f"{uam.arm_name!r}: mount.rpy turns it (--set 'mount.rpy=[3.14159,0,0]' "
                "hangs an arm that points up), mount.xyz moves it"
            )
        alpha = min(found, key=lambda sol: objective(sol[0]))[0]
    _HANGING[key] = alpha
    return alpha.copy()


#: Extra random starts of :func:`hanging_pose` when the one from ``preferred`` fails.
_HANGING_RESTARTS = 8


def compare_with_thesis(uam, alpha_thesis=(-math.pi / 4, 3 * math.pi / 4)) -> dict:
    """The optimizer's home pose next to a given pose (default the thesis's alpha_h).

    Returns:
        dict with, for "given", "constrained" and "unconstrained": ``alpha`` [rad],
        ``first_moment_frd`` [kg m], ``norm`` [kg m] and ``clear`` (below the mount
        plane and outside the airframe keep-out). "given" is omitted when the arm
        does not have len(alpha_thesis) joints.
    """
    out = {}
    if len(alpha_thesis) == uam.n_arm:
        a = np.asarray(alpha_thesis, float)
        fm = first_moment(uam, a)
        out["given"] = {
            "alpha": a.tolist(),
            "first_moment_frd": fm.tolist(),
            "norm": float(np.linalg.norm(fm)),
            "clear": is_clear(uam, a),
        }
    for name, constrained in (("constrained", True), ("unconstrained", False)):
        r = home_configuration(uam, constrained=constrained)
        out[name] = {
            "alpha": r.alpha.tolist(),
            "first_moment_frd": r.first_moment_frd.tolist(),
            "norm": r.norm,
            "clear": is_clear(uam, r.alpha),
        }
    return out
