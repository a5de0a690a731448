"""Rotations and 3-vector helpers: the leaf module every layer shares.

It imports nothing of the project but ``uam_pin.errors`` and ``uam_pin.jit``, so
``frames`` and ``types`` (and the control laws) can all use it without a cycle.

Two kinds of helpers live here, one implementation each:

- scalar kernels compiled with numba (``uam_pin.jit.njit``), on 3-sequences
  (tuples or arrays) and scalars, written with ``math.*`` and explicit products so
  that the compiled and the Python code (``UAM_NO_JIT=1``) agree bitwise:
  :func:`cross3`, :func:`dot3`, :func:`wrap`, :func:`euler_zyx`, and the 3-tuple
  algebra of the control laws (results are tuples, so nothing is allocated):
  :func:`vec3` (three entries of a row), :func:`add3`, :func:`sub3`, :func:`neg3`,
  :func:`scale3`, :func:`div3`, and :func:`mat_vec` / :func:`mat_t_vec` (a (3, 3)
  matrix given row-major as a 9-sequence, e.g. R_b^n of a state row);
- the Euler-rate map W(eta) of eq. 2.4 (omega = W(eta) eta_dot) as compiled tuple
  kernels on the trigonometry :func:`euler_trig` of (phi, theta), computed once per
  state: :func:`W_times`, :func:`W_inv_times` (eta_dot = W^-1 omega),
  :func:`W_inv_T_times`, :func:`W_dot_times`, and the yaw row m(eta) = e3^T W^-1
  (:func:`W_inv_row3`, with its rate :func:`W_inv_row3_dot`). ``uam_pin.frames.W_of_eta``
  and ``W_dot_of_eta`` are the NumPy matrices of the same formulas;
- NumPy helpers on arrays: :func:`skew`, :func:`vee`, :func:`cross`,
  :func:`wrap_angle`, :func:`wrap_angles`, :func:`R_from_euler_zyx` (eq. 2.2) and
  its inverse :func:`euler_zyx_from_R`.

Angle wrapping has one convention, ``wrap(a) = (a + pi) mod 2 pi - pi`` in
[-pi, pi), with the floored ``mod`` of Python's ``%`` (numba and NumPy's
``remainder`` compute the same bits).
"""

from __future__ import annotations

import math

import numpy as np

from uam_pin.errors import ConventionError
from uam_pin.jit import njit

__all__ = [
    "GIMBAL_MARGIN_RAD",
    "cross3",
    "dot3",
    "vec3",
    "add3",
    "sub3",
    "neg3",
    "scale3",
    "div3",
    "mat_vec",
    "mat_t_vec",
    "euler_trig",
    "W_times",
    "W_inv_times",
    "W_inv_T_times",
    "W_dot_times",
    "W_inv_row3",
    "W_inv_row3_dot",
    "wrap",
    "wrap_angle",
    "wrap_angles",
    "skew",
    "vee",
    "cross",
    "R_from_euler_zyx",
    "euler_zyx",
    "R_ned_frd_of_quat",
    "euler_zyx_from_R",
    "check_pitch",
]

#: Distance from theta = +-pi/2 below which the Euler conversion refuses [rad].
GIMBAL_MARGIN_RAD = 1e-3

_PI = math.pi
_TWO_PI = 2.0 * math.pi


@njit(cache=True)
def cross3(a, b):
    """a x b of two 3-sequences, as a tuple (the formula of ``np.cross``)."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(cache=True)
def dot3(a, b):
    """a . b of two 3-sequences, summed in index order."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True)
def vec3(row, i):
    """``(row[i], row[i + 1], row[i + 2])``: three consecutive entries of a 1-D row."""
    return (row[i], row[i + 1], row[i + 2])


@njit(cache=True)
def add3(a, b):
    """a + b of two 3-sequences, as a tuple."""
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@njit(cache=True)
def sub3(a, b):
    """a - b of two 3-sequences, as a tuple."""
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit(cache=True)
def neg3(a):
    """-a of a 3-sequence, as a tuple."""
    return (-a[0], -a[1], -a[2])


@njit(cache=True)
def scale3(c, a):
    """c a of a scalar c and a 3-sequence, as a tuple."""
    return (c * a[0], c * a[1], c * a[2])


@njit(cache=True)
def div3(a, c):
    """a / c of a 3-sequence and a scalar c (divided, not multiplied by 1/c), as a tuple."""
    return (a[0] / c, a[1] / c, a[2] / c)


@njit(cache=True)
def mat_vec(M, x):
    """M x of a (3, 3) M given row-major as a 9-sequence and a 3-sequence (index-order sums)."""
    return (M[0] * x[0] + M[1] * x[1] + M[2] * x[2],
            M[3] * x[0] + M[4] * x[1] + M[5] * x[2],
            M[6] * x[0] + M[7] * x[1] + M[8] * x[2])


@njit(cache=True)
def mat_t_vec(M, x):
    """M^T x of a (3, 3) M given row-major as a 9-sequence and a 3-sequence (index-order sums)."""
    return (M[0] * x[0] + M[3] * x[1] + M[6] * x[2],
            M[1] * x[0] + M[4] * x[1] + M[7] * x[2],
            M[2] * x[0] + M[5] * x[1] + M[8] * x[2])


@njit(cache=True)
def wrap(angle):
    """``angle`` wrapped to [-pi, pi) [rad]: ``(angle + pi) % 2 pi - pi`` (NaN stays NaN)."""
    return (angle + _PI) % _TWO_PI - _PI


def wrap_angle(angle: float) -> float:
    """:func:`wrap` of one angle [rad], as a Python float."""
    return float(wrap(float(angle)))


def wrap_angles(angles) -> np.ndarray:
    """:func:`wrap` elementwise on an array of angles [rad] (same bits as the scalar)."""
    return np.remainder(np.asarray(angles, dtype=float) + _PI, _TWO_PI) - _PI


def skew(x) -> np.ndarray:
    """S(x) of Sec. 2.2.1, (3, 3): ``S(x) @ y == np.cross(x, y)``."""
    return np.array([[0.0, -x[2], x[1]], [x[2], 0.0, -x[0]], [-x[1], x[0], 0.0]])


@njit(cache=True)
def vee(S):
    """vee of the skew part of a (3, 3) array S, (3,): ``skew(vee(S)) = (S - S^T) / 2``."""
    return 0.5 * np.array([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]])


@njit(cache=True)
def cross(a, b):
    """a x b of two (3,) vectors as an array (``np.cross`` costs ~15 us on one pair)."""
    c = cross3(a, b)
    return np.array([c[0], c[1], c[2]])


def R_from_euler_zyx(eta) -> np.ndarray:
    """R_b^n = R_z(psi) R_y(theta) R_x(phi), eq. 2.2. ``eta = (phi, theta, psi)`` [rad]."""
    phi, theta, psi = eta
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    return np.array(
        [
            [ct * cp, sf * st * cp - cf * sp, cp * st * cf + sp * sf],
            [ct * sp, sp * st * sf + cp * cf, cf * st * sp - sf * cp],
            [-st, ct * sf, ct * cf],
        ]
    )


def check_pitch(theta: float) -> None:
    """Refuse a pitch within ``GIMBAL_MARGIN_RAD`` of +-pi/2, where eq. 2.4 is singular.

    Raises:
        ConventionError: at gimbal lock.
    """
    if abs(abs(theta) - np.pi / 2) < GIMBAL_MARGIN_RAD:
        raise ConventionError(
            f"pitch theta = {theta:.9f} rad is at +-pi/2 (gimbal lock): W(eta) of eq. 2.4 "
            "is singular, so the thesis coordinates x = [p, eta, alpha] are undefined there"
        )


@njit(cache=True)
def euler_zyx(r00, r10, r20, r21, r22):
    """(phi, theta, psi) [rad] of eq. 2.2 from the five entries of R_b^n it needs.

    The kernel form (no gimbal-lock check): theta = atan2(-r20, sqrt(r21^2 + r22^2)).
    """
    return (
        math.atan2(r21, r22),
        math.atan2(-r20, math.sqrt(r21 * r21 + r22 * r22)),
        math.atan2(r10, r00),
    )


@njit(cache=True)
def euler_trig(phi, theta):
    """(c_phi, s_phi, c_theta, s_theta, t_theta) of roll and pitch [rad]: the trigonometry
    the W(eta) kernels below take (``w``), computed once per state."""
    return math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta), math.tan(theta)


@njit(cache=True)
def W_times(w, x):
    """W(eta) x of eq. 2.4 (omega = W eta_dot), 3-tuple; ``w = euler_trig(phi, theta)``.

    ``W = [[1, 0, -s_theta], [0, c_phi, s_phi c_theta], [0, -s_phi, c_phi c_theta]]``.
    """
    cf, sf, ct, st = w[0], w[1], w[2], w[3]
    return (x[0] - st * x[2], cf * x[1] + sf * ct * x[2], -sf * x[1] + cf * ct * x[2])


@njit(cache=True)
def W_inv_times(w, x):
    """W(eta)^-1 x (eta_dot = W^-1 omega, eq. 4.3c), 3-tuple; singular at theta = +-pi/2.

    ``W^-1 = [[1, s_phi t_theta, c_phi t_theta], [0, c_phi, -s_phi],
    [0, s_phi / c_theta, c_phi / c_theta]]``.
    """
    cf, sf, ct, tt = w[0], w[1], w[2], w[4]
    return (x[0] + sf * tt * x[1] + cf * tt * x[2], cf * x[1] - sf * x[2],
            sf / ct * x[1] + cf / ct * x[2])


@njit(cache=True)
def W_inv_T_times(w, x):
    """W(eta)^-T x, 3-tuple (the W^-T of eqs. 4.41 and 5.41)."""
    cf, sf, ct, tt = w[0], w[1], w[2], w[4]
    return (x[0], sf * tt * x[0] + cf * x[1] + sf / ct * x[2],
            cf * tt * x[0] - sf * x[1] + cf / ct * x[2])


@njit(cache=True)
def W_dot_times(w, eta_dot, x):
    """(d/dt W(eta)) x along eta_dot (eq. 2.49), 3-tuple.

    ``W_dot = [[0, 0, -c_theta theta_dot], [0, -s_phi phi_dot, c_phi c_theta phi_dot -
    s_phi s_theta theta_dot], [0, -c_phi phi_dot, -s_phi c_theta phi_dot - c_phi s_theta
    theta_dot]]``.
    """
    cf, sf, ct, st = w[0], w[1], w[2], w[3]
    dphi, dtheta = eta_dot[0], eta_dot[1]
    return (-ct * dtheta * x[2],
            -sf * dphi * x[1] + (cf * ct * dphi - sf * st * dtheta) * x[2],
            -cf * dphi * x[1] + (-sf * ct * dphi - cf * st * dtheta) * x[2])


@njit(cache=True)
def W_inv_row3(w):
    """m(eta) = e3^T W(eta)^-1 = (0, s_phi / c_theta, c_phi / c_theta): psi_dot = m . omega."""
    return (0.0, w[1] / w[2], w[0] / w[2])


@njit(cache=True)
def W_inv_row3_dot(w, eta_dot):
    """d/dt m(eta) along eta_dot, 3-tuple (the e3^T d(W^-1)/dt of eq. 5.74)."""
    cf, sf, ct, st = w[0], w[1], w[2], w[3]
    phi_dot, theta_dot = eta_dot[0], eta_dot[1]
    return (0.0, (cf * phi_dot * ct + sf * st * theta_dot) / (ct * ct),
            (-sf * phi_dot * ct + cf * st * theta_dot) / (ct * ct))


def euler_zyx_from_R(R) -> np.ndarray:
    """Inverse of eq. 2.2: ZYX Euler angles (phi, theta, psi) [rad] of R_b^n, (3,).

    Raises:
        ConventionError: if theta is within ``GIMBAL_MARGIN_RAD`` of +-pi/2,
            where eq. 2.2 cannot be inverted (gimbal lock).
    """
    R = np.asarray(R, dtype=float)
    eta = euler_zyx(R[0, 0], R[1, 0], R[2, 0], R[2, 1], R[2, 2])
    check_pitch(eta[1])
    return np.array(eta)


@njit(cache=True)
def R_ned_frd_of_quat(x, y, z, w):
    """``R_ned_frd = T R_world_flu T`` (eq. 2.1's R in the thesis frames) of a Pinocchio
    base quaternion (x, y, z, w), with R_world_flu by Eigen's formula (not normalized:
    normalize first where needed); the 9 entries row-major, as a tuple. ``T`` flips the
    sign of the entries with exactly one index in {1, 2}. Scalars only, so the compiled
    and the Python code give the same bits."""
    tx, ty, tz = 2.0 * x, 2.0 * y, 2.0 * z
    twx, twy, twz = tx * w, ty * w, tz * w
    txx, txy, txz = tx * x, ty * x, tz * x
    tyy, tyz, tzz = ty * y, tz * y, tz * z
    return (1.0 - (tyy + tzz), -(txy - twz), -(txz + twy),
            -(txy + twz), 1.0 - (txx + tzz), tyz - twx,
            -(txz - twy), tyz + twx, 1.0 - (txx + tyy))  # fmt: skip
