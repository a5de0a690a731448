"""The line moment features of IBVS from a camera image (Secs. 2.2.2-2.2.3, 3.3).

Geometry (thesis convention, NED world / FRD body):

- The camera (``sim.vision.camera``) sits at the vehicle's centre in the body
  frame B (Sec. 2.2.2); image coordinates are measured from the image centre O_I
  in pixels, so (alpha, rho) of eq. 2.12 are relative to O_I.
- A target (``sim.vision.targets``) is N >= 2 polylines on the horizontal plane
  ``n3 = z_ned``.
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
(eqs. 2.29-2.35), add Table 3.1 noise (``sim.vision.sensors``).
"""

from __future__ import annotations

import math

import numpy as np

from sim.vision.camera import Camera
from sim.vision.targets import LineTarget
from uam_pin.errors import VisionError
from uam_pin.rotations import euler_zyx

__all__ = [
    "EPSILON_LATERAL",
    "image_lines",
    "virtual_lines",
    "moment_features",
    "desired_mu",
    "virtual_lines_exact",
    "true_features",
]

#: Lateral feature scale epsilon of Sec. 3.3 (s_l = epsilon rho_m s_h).
EPSILON_LATERAL = 1.0 / 100.0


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
