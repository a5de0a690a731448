"""The one place that converts between Pinocchio's and the thesis's conventions.

Physics (Pinocchio, URDF, meshcat): world NWU (z up), body FLU, free-flyer
configuration ``q = [p_world, quat_xyzw, alpha]`` and velocity
``v = [v_body_flu, omega_body_flu, alpha_dot]`` (LOCAL).

Thesis (control laws): world NED, body FRD, generalized coordinates
``x = [p^n, eta = (phi, theta, psi) ZYX, alpha]`` (eq. 2.40).

Both are related by ``T = diag(1, -1, -1)``: ``p_world = T p^n``,
``R_world_flu = T R_b^n T``, ``omega_flu = T omega_frd`` and
``v_pin = J(x) xdot`` with ``J = blockdiag(T R^T, T W(eta), I)``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from uam_pin.errors import InputError
from uam_pin.jit import njit
from uam_pin.rotations import (
    GIMBAL_MARGIN_RAD,
    R_from_euler_zyx,
    R_ned_frd_of_quat,
    check_pitch,
    euler_zyx,
    euler_zyx_from_R,
    skew,
)
from uam_pin.types import (
    STATE_ETA,
    STATE_OMEGA,
    STATE_P,
    STATE_R,
    STATE_SIZE,
    STATE_V,
    VehicleState,
    state_from_row,
)

__all__ = [
    "T_FLIP",
    "skew",
    "R_from_euler_zyx",
    "euler_zyx_from_R",
    "W_of_eta",
    "W_dot_of_eta",
    "velocity_map",
    "velocity_map_dot",
    "to_thesis",
    "from_thesis",
    "vehicle_state_from_pin",
    "state_row_from_pin",
    "state_rows_from_pin",
    "GIMBAL_MARGIN_RAD",
]

#: The half-turn about x that maps NED <-> NWU and FRD <-> FLU.
T_FLIP = np.diag([1.0, -1.0, -1.0])


def W_of_eta(eta: np.ndarray) -> np.ndarray:
    """W(eta) of eq. 2.4, with omega_frd = W eta_dot."""
    phi, theta, _ = eta
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    return np.array([[1.0, 0.0, -st], [0.0, cf, sf * ct], [0.0, -sf, cf * ct]])


def W_dot_of_eta(eta: np.ndarray, eta_dot: np.ndarray) -> np.ndarray:
    """Time derivative of W(eta) along eta_dot (used in eq. 2.49)."""
    phi, theta, _ = eta
    dphi, dtheta, _ = eta_dot
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    return np.array(
        [
            [0.0, 0.0, -ct * dtheta],
            [0.0, -sf * dphi, cf * ct * dphi - sf * st * dtheta],
            [0.0, -cf * dphi, -sf * ct * dphi - cf * st * dtheta],
        ]
    )


def velocity_map(eta: np.ndarray, n_arm: int) -> np.ndarray:
    """J(x) with v_pin = J xdot: ``blockdiag(T R^T, T W, I)``, shape (6+n, 6+n)."""
    n = 6 + n_arm
    J = np.eye(n)
    R = R_from_euler_zyx(eta)
    J[0:3, 0:3] = T_FLIP @ R.T
    J[3:6, 3:6] = T_FLIP @ W_of_eta(eta)
    return J


def velocity_map_dot(eta: np.ndarray, eta_dot: np.ndarray, n_arm: int) -> np.ndarray:
    """dJ/dt along the motion: ``blockdiag(-T S(omega) R^T, T W_dot, 0)``."""
    n = 6 + n_arm
    Jd = np.zeros((n, n))
    R = R_from_euler_zyx(eta)
    omega_frd = W_of_eta(eta) @ eta_dot
    Jd[0:3, 0:3] = -T_FLIP @ skew(omega_frd) @ R.T
    Jd[3:6, 3:6] = T_FLIP @ W_dot_of_eta(eta, eta_dot)
    return Jd


def _as_vector(name: str, value, size: int | None) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 1 or (size is not None and arr.shape[0] != size):
        want = f"({size},)" if size is not None else "a 1-D vector"
        raise InputError(f"{name}: expected shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name}: contains non-finite values {arr}")
    return arr


def to_thesis(q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pinocchio (q, v) of a free-flyer UAM -> thesis (x, xdot).

    Args:
        q: (7+n,) ``[p_world, quat_xyzw, alpha]``.
        v: (6+n,) ``[v_body_flu, omega_flu, alpha_dot]``.

    Returns:
        x = [p^n, eta, alpha] and xdot = [p_dot^n, eta_dot, alpha_dot] (eq. 2.40).

    Raises:
        ConventionError: near theta = +-pi/2, where eta_dot is undefined.
    """
    q = _as_vector("q", q, None)
    if q.shape[0] < 7:
        raise InputError(f"q: expected at least 7 entries (free flyer), got {q.shape[0]}")
    n_arm = q.shape[0] - 7
    v = _as_vector("v", v, 6 + n_arm)
    quat = pin.Quaternion(q[6], q[3], q[4], q[5])
    quat.normalize()
    R_world_flu = quat.toRotationMatrix()
    R = T_FLIP @ R_world_flu @ T_FLIP
    eta = euler_zyx_from_R(R)
    check_pitch(eta[1])
    p_ned = T_FLIP @ q[0:3]
    p_dot_ned = R @ (T_FLIP @ v[0:3])
    omega_frd = T_FLIP @ v[3:6]
    eta_dot = np.linalg.solve(W_of_eta(eta), omega_frd)
    x = np.concatenate([p_ned, eta, q[7:]])
    xdot = np.concatenate([p_dot_ned, eta_dot, v[6:]])
    return x, xdot


def from_thesis(x: np.ndarray, xdot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Thesis (x, xdot) -> Pinocchio (q, v); inverse of ``to_thesis``."""
    x = _as_vector("x", x, None)
    if x.shape[0] < 6:
        raise InputError(f"x: expected at least 6 entries [p, eta], got {x.shape[0]}")
    n_arm = x.shape[0] - 6
    xdot = _as_vector("xdot", xdot, 6 + n_arm)
    eta = x[3:6]
    check_pitch(eta[1])
    R = R_from_euler_zyx(eta)
    R_world_flu = T_FLIP @ R @ T_FLIP
    quat = pin.Quaternion(R_world_flu)
    quat.normalize()
    q = np.concatenate([T_FLIP @ x[0:3], quat.coeffs(), x[6:]])
    v = velocity_map(eta, n_arm) @ xdot
    return q, v


@njit(cache=True)
def state_row_from_pin(q, v, y):
    """The thesis state row ``y`` (STATE_SIZE,) of the base of Pinocchio's (q, v).

    ``R = T R_world_flu T`` with R_world_flu of the quaternion q[3:7] (Eigen's
    formula, not normalized), ``p = T q[0:3]``, ``v^n = R T v[0:3]``,
    ``omega_frd = T v[3:6]`` and eta the ZYX angles of R (eq. 2.2, no gimbal check);
    column layout ``uam_pin.types.STATE_*``. Scalars only, so the compiled and the
    Python code give the same bits.
    """
    px, py, pz = q[0], q[1], q[2]
    vx, vy, vz = v[0], v[1], v[2]
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = R_ned_frd_of_quat(q[3], q[4], q[5], q[6])
    vy, vz = -vy, -vz  # T v_flu
    y[STATE_P] = px
    y[STATE_P + 1] = -py
    y[STATE_P + 2] = -pz
    y[STATE_V] = r00 * vx + r01 * vy + r02 * vz
    y[STATE_V + 1] = r10 * vx + r11 * vy + r12 * vz
    y[STATE_V + 2] = r20 * vx + r21 * vy + r22 * vz
    y[STATE_R] = r00
    y[STATE_R + 1] = r01
    y[STATE_R + 2] = r02
    y[STATE_R + 3] = r10
    y[STATE_R + 4] = r11
    y[STATE_R + 5] = r12
    y[STATE_R + 6] = r20
    y[STATE_R + 7] = r21
    y[STATE_R + 8] = r22
    y[STATE_OMEGA] = v[3]
    y[STATE_OMEGA + 1] = -v[4]
    y[STATE_OMEGA + 2] = -v[5]
    phi, theta, psi = euler_zyx(r00, r10, r20, r21, r22)
    y[STATE_ETA] = phi
    y[STATE_ETA + 1] = theta
    y[STATE_ETA + 2] = psi


@njit(cache=True)
def state_rows_from_pin(Q, V, Y, active):
    """:func:`state_row_from_pin` over a batch: Q (K, nq), V (K, nv) -> Y (K, STATE_SIZE).

    Rows with ``active[k]`` False are left as they are.
    """
    for k in range(Q.shape[0]):
        if active[k]:
            state_row_from_pin(Q[k], V[k], Y[k])


_ACTIVE_ONE = np.ones(1, dtype=np.bool_)


def vehicle_state_from_pin(q: np.ndarray, v: np.ndarray) -> VehicleState:
    """The thesis ``VehicleState`` (NED/FRD) of the base of (q, v): the K = 1 view of
    :func:`state_rows_from_pin` (no Euler-angle check here)."""
    Q = np.ascontiguousarray(q, dtype=float).reshape(1, -1)
    V = np.ascontiguousarray(v, dtype=float).reshape(1, -1)
    Y = np.empty((1, STATE_SIZE))
    state_rows_from_pin(Q, V, Y, _ACTIVE_ONE)
    return state_from_row(Y[0])
