"""Downward camera, line targets and the line moment features of IBVS (Secs. 2.2.2-2.2.3, 3.3).

Geometry (thesis convention, NED world / FRD body):

- The camera's optical centre is the vehicle's centre and its frame is the body
  frame B (Sec. 2.2.2): image axis Y1 along b1 (forward, 640 px wide), Y2 along
  b2 (right, 480 px), optical axis along b3 (down). Image coordinates ``y`` are
  measured from the image centre O_I in pixels, so (alpha, rho) of eq. 2.12 are
  relative to O_I; the image centre of Table 3.2, [320, 240], only sets the bounds
  ``|y1| <= 320``, ``|y2| <= 240`` of the field of view.
- A target is N >= 2 polylines (straight lines are 2-vertex polylines) on the
  horizontal plane ``n3 = z_ned`` (default the ground, z_ned = 0).
- The virtual camera V has the origin of B, zero roll and pitch and the yaw psi
  of B (Sec. 2.2.2): ``X^v = R_z(psi)^T (P - p^n)`` and ``X^b = R_theta_phi^T X^v``.

For a horizontal straight line seen in V, ``alpha^v = psi - psi_line`` (so that
``d alpha_m / dt = psi_dot``, eq. 2.28) and ``rho^v = lambda c / X3^v`` with ``c``
the signed horizontal distance from the vehicle to the line along the line
normal ``(sin alpha^v, cos alpha^v)`` of V. These closed forms are what the tests
compare the image pipeline against.

Pipeline of one camera frame (``IbvsSensors``): project every polyline into the
real image (true focal length, true pose), clip it to the image, fit each
line's (alpha, rho) (total least squares over the visible pixels, exact for a
straight line), transform to V with the *nominal* focal length and the sampled
attitude (eq. 2.24, what the onboard vision computer does), form s_psi, s_h, s_l
(eqs. 2.29-2.35), add Table 3.1 noise. Features are held at 21.7 Hz and attitude
at 93.9 Hz (zero-order hold). A line that leaves the image is reported as data:
``FeatureSample.visible`` is False and the loop records ``status = "target_lost"``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from uam_pin.errors import InputError
from uam_pin.rotations import euler_zyx

__all__ = [
    "VisionError",
    "Camera",
    "LineTarget",
    "parallel_lines",
    "piecewise_linear_lines",
    "initial_placement_thesis",
    "image_lines",
    "virtual_lines",
    "moment_features",
    "desired_mu",
    "virtual_lines_exact",
    "camera_footprint",
    "true_features",
    "NoiseSpec",
    "TABLE_3_1_NOISE",
    "FeatureSample",
    "IbvsSensors",
    "EPSILON_LATERAL",
    "FEATURE_RATE_HZ",
    "ATTITUDE_RATE_HZ",
]

#: Lateral feature scale epsilon of Sec. 3.3 (s_l = epsilon rho_m s_h).
EPSILON_LATERAL = 1.0 / 100.0
#: Sampling rates of Table 3.1 [Hz].
FEATURE_RATE_HZ = 21.7
ATTITUDE_RATE_HZ = 93.9


class VisionError(InputError):
    """A camera, target or feature input is invalid (names the value and the fix)."""


# --------------------------------------------------------------------------- camera


@dataclass(frozen=True)
class Camera:
    """Pinhole camera of eq. 2.8, parameters of Table 3.2.

    Attributes:
        focal_px: focal length lambda [px] (> 0).
        image_size: (width along Y1, height along Y2) [px].
        centre_px: image centre (y10, y20) [px]; sets the field-of-view bounds.
    """

    focal_px: float = 415.0
    image_size: tuple[float, float] = (640.0, 480.0)
    centre_px: tuple[float, float] = (320.0, 240.0)

    def __post_init__(self):
        f = float(self.focal_px)
        if not math.isfinite(f) or f <= 0.0:
            raise VisionError(
                f"camera focal length must be a finite value > 0 px, got {self.focal_px!r}"
            )
        w, h = (float(x) for x in self.image_size)
        cx, cy = (float(x) for x in self.centre_px)
        if not (w > 0 and h > 0 and 0 < cx < w and 0 < cy < h):
            raise VisionError(
                f"camera image size {self.image_size} must be positive and contain the "
                f"image centre {self.centre_px}"
            )

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(y1_min, y1_max, y2_min, y2_max) of the image, relative to the centre [px]."""
        w, h = self.image_size
        cx, cy = self.centre_px
        return (-cx, w - cx, -cy, h - cy)

    def project(self, X_frd: np.ndarray) -> np.ndarray:
        """eq. 2.8: image point(s) y = lambda (X1/X3, X2/X3) [px] of body point(s) (..., 3)."""
        X = np.asarray(X_frd, dtype=float)
        return self.focal_px * X[..., 0:2] / X[..., 2:3]


# --------------------------------------------------------------------------- targets


@dataclass(frozen=True)
class LineTarget:
    """N >= 2 polylines on the horizontal plane n3 = ``z_ned`` (NED) [m].

    Attributes:
        polylines: tuple of (M_k, 2) arrays of (n1, n2) vertices [m], M_k >= 2.
        z_ned: height coordinate of the target plane in NED [m] (0 = ground).
        name: label for plots.
    """

    polylines: tuple
    z_ned: float = 0.0
    name: str = "lines"
    _dirs: tuple = field(default=(), repr=False, compare=False)

    def __post_init__(self):
        lines = tuple(np.array(p, dtype=float) for p in self.polylines)
        if len(lines) < 2:
            raise VisionError(
                f"target {self.name!r}: needs at least 2 lines for the height feature s_h "
                f"(eq. 2.29 is zero for one line), got {len(lines)}"
            )
        for k, p in enumerate(lines):
            if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 2:
                raise VisionError(
                    f"target {self.name!r}: line {k} must be an (M >= 2, 2) array of "
                    f"(n1, n2) vertices, got shape {p.shape}"
                )
            if not np.all(np.isfinite(p)):
                raise VisionError(f"target {self.name!r}: line {k} has non-finite vertices")
            seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
            if np.any(seg <= 1e-9):
                raise VisionError(f"target {self.name!r}: line {k} has a zero-length segment")
        if not math.isfinite(float(self.z_ned)):
            raise VisionError(f"target {self.name!r}: z_ned must be finite")
        object.__setattr__(self, "polylines", lines)

    @property
    def n_lines(self) -> int:
        """Number of lines N."""
        return len(self.polylines)

    def is_parallel_straight(self, tol_rad: float = 1e-6) -> bool:
        """True if every line is one straight segment and all are parallel within tol."""
        if any(p.shape[0] != 2 for p in self.polylines):
            return False
        d0 = self.polylines[0][1] - self.polylines[0][0]
        d0 = d0 / np.linalg.norm(d0)
        for p in self.polylines[1:]:
            d = (p[1] - p[0]) / np.linalg.norm(p[1] - p[0])
            if abs(d0[0] * d[1] - d0[1] * d[0]) > math.sin(tol_rad):
                return False
        return True

    def require_parallel(self, scenario: str = "ibvs-line", tol_rad: float = 1e-6) -> None:
        """Raise ``VisionError`` unless the lines are straight and parallel (Sec. 2.2.2)."""
        if not self.is_parallel_straight(tol_rad):
            raise VisionError(
                f"scenario {scenario!r} needs straight parallel lines (sigma_alpha = 0 and "
                f"one depth for all lines, eq. 2.27); target {self.name!r} is not. Use "
                "parallel_lines(...) or the 'ibvs-line-turn' scenario for a piecewise target"
            )

    def centre_polyline(self) -> np.ndarray:
        """Vertex-wise mean of the lines (needs equal vertex counts): the path to follow."""
        counts = {p.shape[0] for p in self.polylines}
        if len(counts) != 1:
            raise VisionError(f"target {self.name!r}: lines have different vertex counts")
        return np.mean(np.stack(self.polylines), axis=0)


def parallel_lines(
    heading_rad: float = 0.0,
    point_ned: tuple[float, float] = (0.0, 0.0),
    n_lines: int = 2,
    spacing_m: float = 1.0 / math.sqrt(3.0),
    half_length_m: float = 2000.0,
    z_ned: float = 0.0,
) -> LineTarget:
    """N straight parallel lines of direction ``heading_rad`` (from n1 toward n2).

    The lines' centre line passes through ``point_ned`` (n1, n2) [m]; they are
    ``spacing_m`` apart (Sec. 3.3: 2 lines, 1/sqrt(3) m) and ``2 half_length_m`` long.
    """
    if int(n_lines) < 2:
        raise VisionError(f"parallel_lines: n_lines must be >= 2, got {n_lines}")
    if not (spacing_m > 0 and math.isfinite(spacing_m)):
        raise VisionError(f"parallel_lines: spacing_m must be > 0, got {spacing_m}")
    d = np.array([math.cos(heading_rad), math.sin(heading_rad)])
    nrm = np.array([-d[1], d[0]])
    c = np.asarray(point_ned, dtype=float)
    offsets = (np.arange(n_lines) - 0.5 * (n_lines - 1)) * spacing_m
    lines = [
        np.stack([c + o * nrm - half_length_m * d, c + o * nrm + half_length_m * d])
        for o in offsets
    ]
    return LineTarget(tuple(lines), z_ned=z_ned, name=f"{n_lines} parallel lines")


def piecewise_linear_lines(
    heading_rad: float = 0.0,
    turn_rad: float = math.radians(30.0),
    turn_point_ned: tuple[float, float] = (8.0, 0.0),
    n_lines: int = 2,
    spacing_m: float = 1.0 / math.sqrt(3.0),
    leg_length_m: float = 200.0,
    z_ned: float = 0.0,
) -> LineTarget:
    """N parallel polylines with one change of direction (Sec. 3.4: a 30 deg turn).

    The centre line runs along ``heading_rad`` into ``turn_point_ned`` and along
    ``heading_rad + turn_rad`` after it; each line keeps the spacing on both legs
    (its corner is offset along the bisector, the miter point).
    """
    if int(n_lines) < 2:
        raise VisionError(f"piecewise_linear_lines: n_lines must be >= 2, got {n_lines}")
    if abs(turn_rad) >= math.radians(80.0):
        raise VisionError(f"piecewise_linear_lines: |turn_rad| must be < 80 deg, got {turn_rad}")
    d1 = np.array([math.cos(heading_rad), math.sin(heading_rad)])
    d2 = np.array([math.cos(heading_rad + turn_rad), math.sin(heading_rad + turn_rad)])
    n1 = np.array([-d1[1], d1[0]])
    n2 = np.array([-d2[1], d2[0]])
    miter = (n1 + n2) / (1.0 + float(n1 @ n2))  # offset o along miter keeps distance o to both
    c = np.asarray(turn_point_ned, dtype=float)
    offsets = (np.arange(n_lines) - 0.5 * (n_lines - 1)) * spacing_m
    lines = []
    for o in offsets:
        corner = c + o * miter
        lines.append(np.stack([corner - leg_length_m * d1, corner, corner + leg_length_m * d2]))
    return LineTarget(tuple(lines), z_ned=z_ned, name=f"{n_lines} lines with a turn")


def initial_placement_thesis(
    p0_ned=(-0.3, 0.0, -5.0),
    psi0: float = 0.0,
    s_psi0: float = 0.35 * math.pi,
    s_l0: float = 0.35,
    X3_star: float = 6.0,
    focal_px: float = 415.0,
    epsilon: float = EPSILON_LATERAL,
    z_ned: float = 0.0,
    n_lines: int = 2,
    spacing_m: float = 1.0 / math.sqrt(3.0),
) -> LineTarget:
    """Lines placed so that the printed initial features of Sec. 3.3 hold at p0.

    ``s_psi0 = alpha^v = psi0 - psi_line`` gives the line heading
    ``psi_line = psi0 - s_psi0``. ``s_l = epsilon rho_m s_h = epsilon lambda c_m / X3*``
    gives the centre line's signed distance ``c_m = s_l0 X3* / (epsilon lambda)``
    (0.506 m for the thesis values) along the normal ``(sin s_psi0, cos s_psi0)`` of V.
    ``s_h0 = (z_ned - p0_3) / X3*`` is then fixed by the height (5/6 for the thesis
    values: the printed 0.82 cannot hold together with p_3 -> -6 m, see
    docs/errata/ch3.md).
    """
    if not (math.isfinite(focal_px) and focal_px > 0.0):
        raise VisionError(f"initial placement: focal length must be > 0 px, got {focal_px!r}")
    if not (math.isfinite(X3_star) and X3_star > 0.0):
        raise VisionError(f"initial placement: X3_star must be > 0 m, got {X3_star!r}")
    psi_line = psi0 - s_psi0
    c_m = s_l0 * X3_star / (epsilon * focal_px)
    a = s_psi0
    n_v = np.array([math.sin(a), math.cos(a)])
    cz, sz = math.cos(psi0), math.sin(psi0)
    n_ned = np.array([cz * n_v[0] - sz * n_v[1], sz * n_v[0] + cz * n_v[1]])
    point = np.asarray(p0_ned[:2], dtype=float) + c_m * n_ned
    return parallel_lines(psi_line, tuple(point), n_lines, spacing_m, z_ned=z_ned)


# --------------------------------------------------------------------------- image lines


def _clip_segment_rect(a, b, bounds):
    """Liang-Barsky: the part of 2-D segment a->b inside the rectangle, or None."""
    x0, x1, y0, y1 = bounds
    dx, dy = b[0] - a[0], b[1] - a[1]
    t0, t1 = 0.0, 1.0
    for p, q in ((-dx, a[0] - x0), (dx, x1 - a[0]), (-dy, a[1] - y0), (dy, y1 - a[1])):
        if p == 0.0:
            if q < 0.0:
                return None
        else:
            r = q / p
            if p < 0.0:
                if r > t1:
                    return None
                t0 = max(t0, r)
            else:
                if r < t0:
                    return None
                t1 = min(t1, r)
    if t1 <= t0:
        return None
    return (a[0] + t0 * dx, a[1] + t0 * dy), (a[0] + t1 * dx, a[1] + t1 * dy)


def image_lines(
    target: LineTarget,
    camera: Camera,
    p_ned: np.ndarray,
    R_ned_frd: np.ndarray,
    min_depth_m: float = 0.05,
    min_visible_px: float = 10.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(alpha, rho) of eq. 2.12 of every target line in the real image.

    Each segment is clipped to depth X3 >= ``min_depth_m`` (in front of the camera),
    projected (eq. 2.8), clipped to the image, and the line is the total-least-squares
    fit of the visible pixels (uniform along the visible image segments). For a
    straight line this is the exact projection; across a turn it is the
    length-weighted average the thesis describes in Sec. 3.4.

    Args:
        target: the line target.
        camera: the real camera (true focal length).
        p_ned: (3,) camera (vehicle) position in NED [m].
        R_ned_frd: (3, 3) attitude R_b^n.
        min_depth_m: near clipping depth [m].
        min_visible_px: a line with less visible image length is not visible.

    Returns:
        alpha (N,) [rad] in (-pi/2, pi/2], rho (N,) [px], visible (N,) bool,
        visible_length (N,) [px]. alpha, rho are NaN for a line that is not visible.
    """
    R = np.asarray(R_ned_frd, dtype=float)
    p = np.asarray(p_ned, dtype=float)
    bounds = camera.bounds
    lam = camera.focal_px
    n = target.n_lines
    alpha = np.full(n, np.nan)
    rho = np.full(n, np.nan)
    visible = np.zeros(n, dtype=bool)
    length = np.zeros(n)
    for k, poly in enumerate(target.polylines):
        P = np.column_stack([poly, np.full(poly.shape[0], target.z_ned)])
        X = (P - p) @ R  # rows: R^T (P - p), body FRD coordinates
        segs = []
        for i in range(X.shape[0] - 1):
            A, B = X[i], X[i + 1]
            if A[2] < min_depth_m and B[2] < min_depth_m:
                continue
            if A[2] < min_depth_m or B[2] < min_depth_m:  # clip to the near plane
                t = (min_depth_m - A[2]) / (B[2] - A[2])
                C = A + t * (B - A)
                A, B = (C, B) if A[2] < min_depth_m else (A, C)
            a2 = (lam * A[0] / A[2], lam * A[1] / A[2])
            b2 = (lam * B[0] / B[2], lam * B[1] / B[2])
            clipped = _clip_segment_rect(a2, b2, bounds)
            if clipped is not None:
                segs.append(clipped)
        if not segs:
            continue
        a = np.array([s[0] for s in segs])
        b = np.array([s[1] for s in segs])
        d = b - a
        L = np.linalg.norm(d, axis=1)
        total = float(L.sum())
        length[k] = total
        if total < min_visible_px:
            continue
        mid = 0.5 * (a + b)
        cen = (L[:, None] * mid).sum(axis=0) / total
        S = np.zeros((2, 2))
        for Li, di, mi in zip(L, d, mid, strict=True):
            r = mi - cen
            S += Li * (np.outer(di, di) / 12.0 + np.outer(r, r))
        # normal = direction of least scatter of the symmetric 2x2 S (closed form)
        ang = 0.5 * math.atan2(2.0 * S[0, 1], S[0, 0] - S[1, 1])  # principal direction
        nrm = np.array([-math.sin(ang), math.cos(ang)])
        if nrm[1] < 0.0 or (nrm[1] == 0.0 and nrm[0] < 0.0):
            nrm = -nrm
        alpha[k] = math.atan2(nrm[0], nrm[1])
        rho[k] = float(nrm @ cen)
        visible[k] = True
    return alpha, rho, visible, length


def _normalize_line(l1: float, l2: float, l3: float) -> tuple[float, float]:
    """(alpha, rho) of the homogeneous line [l1, l2, l3] ~ [sin a, cos a, -rho], a in (-pi/2, pi/2].

    The printed normalization of eq. 2.24 (rho = -l3 / ||(l1, l2)||) drops the sign
    of the scale: the representation is fixed by cos(alpha) >= 0 first.
    """
    s = 1.0 if (l2 > 0.0 or (l2 == 0.0 and l1 > 0.0)) else -1.0
    nn = math.hypot(l1, l2)
    return math.atan2(s * l1, s * l2), -s * l3 / nn


def virtual_lines(
    alpha: np.ndarray, rho: np.ndarray, phi: float, theta: float, focal_px: float
) -> tuple[np.ndarray, np.ndarray]:
    """eq. 2.24: lines of the real image -> lines of the virtual image.

    ``l^v_lambda = H R_theta_phi H^-1 l_lambda`` with ``l_lambda = [sin a, cos a, -rho]``,
    ``H = [[1,0,0],[0,1,0],[0,0,lambda]]`` (image coordinates from the centre, eq. 2.11
    with y10 = y20 = 0) and ``R_theta_phi = R_y(theta) R_x(phi) = R_b^v``.

    Args:
        alpha, rho: (N,) real-image lines [rad], [px].
        phi, theta: roll, pitch used for the transform [rad] (measured attitude).
        focal_px: focal length used in H [px] (the nominal one onboard).

    Returns:
        alpha_v (N,) [rad] in (-pi/2, pi/2], rho_v (N,) [px].
    """
    if not (math.isfinite(focal_px) and focal_px > 0.0):
        raise VisionError(f"virtual_lines: focal length must be > 0 px, got {focal_px!r}")
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    # R_y(theta) R_x(phi)
    R = (
        (ct, st * sf, st * cf),
        (0.0, cf, -sf),
        (-st, ct * sf, ct * cf),
    )
    av = np.empty(len(alpha))
    rv = np.empty(len(alpha))
    for k, (a, r) in enumerate(zip(alpha, rho, strict=True)):
        u = (math.sin(a), math.cos(a), -r / focal_px)  # H^-1 l_lambda
        w = [R[i][0] * u[0] + R[i][1] * u[1] + R[i][2] * u[2] for i in range(3)]
        av[k], rv[k] = _normalize_line(w[0], w[1], focal_px * w[2])
    return av, rv


def _align_branch(alpha: np.ndarray, rho: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Put every line on the (alpha, rho) branch nearest the circular mean of the lines.

    (alpha, rho) and (alpha -+ pi, -rho) are the same line; near alpha = +-pi/2 two
    parallel lines can land on different branches and their plain mean is wrong.
    """
    a_ref = 0.5 * math.atan2(float(np.sum(np.sin(2 * alpha))), float(np.sum(np.cos(2 * alpha))))
    a = alpha.copy()
    r = rho.copy()
    for k in range(len(a)):
        if a[k] - a_ref > 0.5 * math.pi:
            a[k] -= math.pi
            r[k] = -r[k]
        elif a[k] - a_ref < -0.5 * math.pi:
            a[k] += math.pi
            r[k] = -r[k]
    return a, r


def moment_features(
    alpha_v: np.ndarray, rho_v: np.ndarray, mu_star: float, epsilon: float = EPSILON_LATERAL
) -> np.ndarray:
    """Line moment features (s_psi, s_h, s_l) of eqs. 2.29-2.35.

    ``rho_m = mean(rho_k)``, ``alpha_m = mean(alpha_k)``, ``mu = sum (rho_k - rho_m)^2``
    (eq. 2.29), ``s_h = sqrt(mu*/mu)``, ``s_l = epsilon rho_m s_h`` (eq. 2.33 with the
    scale epsilon of Sec. 3.3), ``s_psi = alpha_m``.

    Args:
        alpha_v, rho_v: (N,) virtual-image lines [rad], [px], N >= 2.
        mu_star: mu at the desired configuration [px^2] (> 0).
        epsilon: lateral scale.

    Returns:
        (3,) array [s_psi [rad], s_h [-], s_l [-]].
    """
    a = np.asarray(alpha_v, dtype=float)
    r = np.asarray(rho_v, dtype=float)
    if a.shape != r.shape or a.ndim != 1 or a.shape[0] < 2:
        raise VisionError(f"moment_features: need >= 2 lines, got shapes {a.shape}, {r.shape}")
    if not (mu_star > 0.0 and math.isfinite(mu_star)):
        raise VisionError(f"moment_features: mu_star must be > 0, got {mu_star!r}")
    a, r = _align_branch(a, r)
    rho_m = float(np.mean(r))
    mu = float(np.sum((r - rho_m) ** 2))
    if mu <= 0.0:
        raise VisionError("moment_features: all lines coincide in the image (mu = 0)")
    s_h = math.sqrt(mu_star / mu)
    return np.array([float(np.mean(a)), s_h, epsilon * rho_m * s_h])


def virtual_lines_exact(
    target: LineTarget, focal_px: float, p_ned: np.ndarray, psi: float
) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form virtual-image lines of the first segment of every polyline.

    ``alpha^v = psi - psi_line`` wrapped to (-pi/2, pi/2] and ``rho^v = lambda c / X3^v``
    with c the signed distance from p to the line along (sin alpha^v, cos alpha^v) in V.
    Independent of the image pipeline (used for the true features and in tests).
    """
    X3 = target.z_ned - float(p_ned[2])
    cz, sz = math.cos(psi), math.sin(psi)
    av = np.empty(target.n_lines)
    rv = np.empty(target.n_lines)
    for k, poly in enumerate(target.polylines):
        d = poly[1] - poly[0]
        a = psi - math.atan2(d[1], d[0])
        a = (a + 0.5 * math.pi) % math.pi - 0.5 * math.pi  # (-pi/2, pi/2]
        if a == -0.5 * math.pi:
            a = 0.5 * math.pi
        rel = poly[0] - np.asarray(p_ned[:2], dtype=float)
        x_v = (cz * rel[0] + sz * rel[1], -sz * rel[0] + cz * rel[1])  # R_z(psi)^T rel
        c = math.sin(a) * x_v[0] + math.cos(a) * x_v[1]
        av[k] = a
        rv[k] = focal_px * c / X3
    return av, rv


def camera_footprint(
    camera: Camera, p_ned: np.ndarray, R_ned_frd: np.ndarray, z_ned: float = 0.0
) -> np.ndarray:
    """Where the four image corners' rays meet the plane n3 = z_ned, (4, 3) NED [m].

    Corners in the order (y1_min, y2_min), (y1_max, y2_min), (y1_max, y2_max),
    (y1_min, y2_max). A ray that does not go down to the plane gives a NaN row.
    """
    x0, x1, y0, y1 = camera.bounds
    out = np.full((4, 3), np.nan)
    R = np.asarray(R_ned_frd, dtype=float)
    p = np.asarray(p_ned, dtype=float)
    for i, (a, b) in enumerate(((x0, y0), (x1, y0), (x1, y1), (x0, y1))):
        d = R @ np.array([a / camera.focal_px, b / camera.focal_px, 1.0])  # ray in NED
        depth = z_ned - p[2]
        if d[2] > 1e-9 and depth > 0:
            out[i] = p + (depth / d[2]) * d
    return out


def desired_mu(target: LineTarget, camera: Camera, X3_star: float) -> float:
    """mu* (eq. 2.31): mu of the image taken above the target at depth X3* [px^2].

    Computed like the thesis does, from an image at the desired configuration
    (zero attitude, aligned, above the centre of the first leg), so it uses the
    true focal length; the controller never sees X3* itself.
    """
    if not (X3_star > 0 and math.isfinite(X3_star)):
        raise VisionError(f"desired_mu: X3_star must be > 0 m, got {X3_star!r}")
    first = np.mean(np.stack([p[0] for p in target.polylines]), axis=0)
    d = target.polylines[0][1] - target.polylines[0][0]
    psi_line = math.atan2(d[1], d[0])
    # a point on the first leg's centre line, far from the turn of a piecewise target
    p = np.array([*first, target.z_ned - X3_star])
    _, rho = virtual_lines_exact(target, camera.focal_px, p, psi_line)
    return float(np.sum((rho - rho.mean()) ** 2))


def true_features(
    target: LineTarget,
    camera: Camera,
    p_ned: np.ndarray,
    R_ned_frd: np.ndarray,
    mu_star: float,
    epsilon: float = EPSILON_LATERAL,
) -> tuple[np.ndarray, bool]:
    """Noise-free features: true image, true focal length, true attitude (eq. 2.24 exact).

    Returns ((3,) [s_psi, s_h, s_l] (NaN if a line is not visible), all_visible).
    """
    alpha, rho, vis, _ = image_lines(target, camera, p_ned, R_ned_frd)
    if not np.all(vis):
        return np.full(3, np.nan), False
    R = R_ned_frd
    phi, theta, _ = euler_zyx(R[0, 0], R[1, 0], R[2, 0], R[2, 1], R[2, 2])
    av, rv = virtual_lines(alpha, rho, phi, theta, camera.focal_px)
    return moment_features(av, rv, mu_star, epsilon), True


# --------------------------------------------------------------------------- sensing


@dataclass(frozen=True)
class NoiseSpec:
    """Gaussian measurement noise (mean, standard deviation) per signal (Table 3.1).

    Attributes:
        e_h, e_l, e_psi: (mean, std) added to s_h, s_l, s_psi [-, -, rad].
        phi, theta: (mean, std) added to the sampled roll and pitch [rad].
    """

    e_h: tuple[float, float] = (0.0, 0.0)
    e_l: tuple[float, float] = (0.0, 0.0)
    e_psi: tuple[float, float] = (0.0, 0.0)
    phi: tuple[float, float] = (0.0, 0.0)
    theta: tuple[float, float] = (0.0, 0.0)


#: Table 3.1, outer-loop measurement noise of the ANCLQ 2.0 platform.
TABLE_3_1_NOISE = NoiseSpec(
    e_h=(7.85e-4, 0.0051),
    e_l=(-0.0498, 0.1785),
    e_psi=(7.14e-4, 6.62e-4),
    phi=(-0.0026, 2.62e-4),
    theta=(0.0159, 1.83e-4),
)


@dataclass(frozen=True)
class FeatureSample:
    """One camera frame: measured features and whether every line was in view.

    Attributes:
        s: (3,) [s_psi, s_h, s_l] with noise (NaN when not visible).
        visible: every line is in the image.
        t: sample time [s].
    """

    s: np.ndarray
    visible: bool
    t: float


class IbvsSensors:
    """Camera + attitude sensing with zero-order hold and Table 3.1 noise.

    Args:
        target: the line target.
        camera: the real camera (true focal length, field of view).
        focal_nominal_px: the focal length the onboard vision uses in eq. 2.24.
        mu_star: mu at the desired configuration [px^2] (``desired_mu``).
        noise: NoiseSpec (``TABLE_3_1_NOISE`` or zero).
        rng: seeded ``numpy.random.Generator``.
        feature_rate_hz, attitude_rate_hz: sampling rates (Table 3.1).
        epsilon: lateral scale.
    """

    def __init__(
        self,
        target: LineTarget,
        camera: Camera,
        focal_nominal_px: float,
        mu_star: float,
        noise: NoiseSpec,
        rng: np.random.Generator,
        feature_rate_hz: float = FEATURE_RATE_HZ,
        attitude_rate_hz: float = ATTITUDE_RATE_HZ,
        epsilon: float = EPSILON_LATERAL,
    ):
        if not (math.isfinite(focal_nominal_px) and focal_nominal_px > 0.0):
            raise VisionError(
                f"nominal focal length must be a finite value > 0 px, got {focal_nominal_px!r}"
            )
        for name, rate in (("feature", feature_rate_hz), ("attitude", attitude_rate_hz)):
            if not (math.isfinite(rate) and rate > 0.0):
                raise VisionError(f"{name} rate must be > 0 Hz, got {rate!r}")
        self.target = target
        self.camera = camera
        self.focal_nominal_px = float(focal_nominal_px)
        self.mu_star = float(mu_star)
        self.noise = noise
        self.rng = rng
        self.T_feat = 1.0 / feature_rate_hz
        self.T_att = 1.0 / attitude_rate_hz
        self.epsilon = epsilon
        self._next_feat = 0.0
        self._next_att = 0.0
        self.eta_held = np.zeros(3)
        self.feat_held: FeatureSample | None = None

    def _gauss(self, spec: tuple[float, float]) -> float:
        mean, std = spec
        return mean + (std * float(self.rng.standard_normal()) if std > 0.0 else 0.0)

    def update(
        self, t: float, p_ned: np.ndarray, R_ned_frd: np.ndarray, eta: np.ndarray
    ) -> tuple[np.ndarray, FeatureSample, bool]:
        """Sample what is due at time t; return (held attitude, held features, new frame).

        The attitude sample (93.9 Hz) is taken first; a camera frame (21.7 Hz) uses the
        latest attitude sample in the virtual-camera transform (eq. 2.24).
        """
        eps_t = 1e-9
        if t + eps_t >= self._next_att:
            n = self.noise
            self.eta_held = np.array(
                [eta[0] + self._gauss(n.phi), eta[1] + self._gauss(n.theta), eta[2]]
            )
            while self._next_att <= t + eps_t:
                self._next_att += self.T_att
        new = False
        if self.feat_held is None or t + eps_t >= self._next_feat:
            alpha, rho, vis, _ = image_lines(self.target, self.camera, p_ned, R_ned_frd)
            if np.all(vis):
                av, rv = virtual_lines(
                    alpha, rho, self.eta_held[0], self.eta_held[1], self.focal_nominal_px
                )
                s = moment_features(av, rv, self.mu_star, self.epsilon)
                n = self.noise
                s = s + np.array([self._gauss(n.e_psi), self._gauss(n.e_h), self._gauss(n.e_l)])
                self.feat_held = FeatureSample(s, True, t)
            else:
                self.feat_held = FeatureSample(np.full(3, np.nan), False, t)
            while self._next_feat <= t + eps_t:
                self._next_feat += self.T_feat
            new = True
        return self.eta_held, self.feat_held, new
