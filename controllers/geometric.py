"""Geometric SE(3) tracking controller of Lee, Leok and McClamroch (2010).

T. Lee, M. Leok, N. H. McClamroch, "Geometric tracking control of a quadrotor
UAV on SE(3)", IEEE CDC 2010 (arXiv:1003.2005). The paper's convention is the
thesis's: world NED (``e3`` down), body FRD, thrust ``f`` along ``-R e3``, so the
law is implemented as printed there, on the nominal rigid body

    p_dot = v,   m v_dot = m g e3 - f R e3,   R_dot = R hat(Omega),
    J Omega_dot + Omega x J Omega = M.

It is the baseline of every comparison: it knows only the nominal UAM-V mass and
inertia (``m_nominal``, ``J_nominal``), adapts nothing and never reads the truth.
The law is static (empty internal state ``xc``).

Control law (paper Sec. III; the names are the paper's):

    e_x = p - p_d,  e_v = v - v_d
    A = -k_x sat(e_x) - k_v e_v - m g e3 + m a_d
    b3_d = -A / |A|,  f = -A . R e3
    b1_c = [cos psi_d, sin psi_d, 0]
    b2_d = b3_d x b1_c / |b3_d x b1_c|,  b1_d = b2_d x b3_d,  R_d = [b1_d b2_d b3_d]

    e_R = 1/2 vee(R_d^T R - R^T R_d),  e_Omega = Omega - R^T R_d Omega_d
    M = -k_R e_R - k_Omega e_Omega + Omega x J Omega
        - J (hat(Omega) R^T R_d Omega_d - R^T R_d Omega_dot_d)

With ``yaw="euler"`` the heading is instead built so that the thesis's ZYX yaw of
R_d (eq. 2.2) equals psi_d exactly; the paper's projection tracks a heading that
differs from the Euler yaw by O(tilt^2) (up to ~7 mrad on the figure-8).

``Omega_d = vee(R_d^T R_d_dot)`` and ``Omega_dot_d`` are computed ANALYTICALLY from
the reference jerk and snap, with no numerical differentiation. They need A_dot
and A_ddot, i.e. the vehicle's acceleration and jerk. Instead of the common
approximation v_dot ~ a_d, v_dddot ~ j_d (available as
``derivatives="reference"``), the default ``derivatives="model"`` uses the exact
derivatives along the nominal model above: v_dot = g e3 - (f/m) R e3 and
v_dddot = -(f_dot/m) R e3 - (f/m) R hat(Omega) e3 with
f_dot = -A_dot . R e3 - A . R hat(Omega) e3. Neither needs Omega_dot, so both are
algebraic in the measured state. On the nominal model they are the exact time
derivatives of R_d along the closed-loop motion (the assumption of the paper's
proof); with model error they are the nominal-model prediction.

``sat`` is an optional smooth, componentwise saturation of the position error,
``sat(e) = e_max tanh(e / e_max)`` (differentiated analytically too), that keeps
the thrust and tilt of a far-away start (the thesis starts 3 m from the
figure-8) within what the rotors can give. It is the identity to first order, so
near the reference the law is the paper's; the translational error dynamics
``m e_ddot = -k_x sat(e_x) - k_v e_dot`` stay globally asymptotically stable
(Lyapunov function ``sum k_x e_max^2 log cosh(e/e_max) + m |e_dot|^2 / 2``).
Set ``e_x_max`` very large (e.g. 1e9) to recover the paper's law exactly.

Default gains (``default_gains``) scale with the nominal parameters and are chosen
for a 1 kHz loop and the thesis UAM (m = 1.8 kg, J = diag(0.03, 0.03, 0.05) kg m^2,
rotors of 9.4 N at 0.25 m; 37.6 N total, about 2.1 x the weight):

- translation: ``k_x = m w_x^2``, ``k_v = 2 zeta_x w_x m`` with w_x = 3 rad/s,
  zeta_x = 0.9 -> k_x = 16.2 N/m, k_v = 9.72 N s/m; ``e_x_max = 0.6`` m, so the
  position feedback stays below k_x e_x_max ~ 10 N per axis;
- roll/pitch: ``k_R = J w_R^2``, ``k_Omega = 2 zeta_R w_R J`` with w_R = 12 rad/s,
  zeta_R = 0.8 -> k_R = 4.32 N m/rad, k_Omega = 0.576 N m s/rad for
  J_xx = 0.03 (the attitude loop is 4x faster than the position loop and
  ~260x below the 3142 rad/s Nyquist rate of a 1 kHz loop);
- yaw: w_psi = 2.5 rad/s, zeta = 0.8 on J_zz -> k_R_z = 0.3125, k_Omega_z = 0.2
  (slow, because the rotor drag torque available for yaw is only ~0.3 N m and
  the thesis starts 3 pi/4 rad away from psi_d(0)).

Measured (tests): from the thesis start p(0) = [-2, 2, 0] at rest, the figure-8 is
tracked to ~4e-6 m after 10 s (1 kHz zero-order hold), with peak thrust 27 N
(m = 1.8 kg) and peak torques (0.94, 0.85, 0.27) N m.

``k_x``, ``k_v`` and ``e_x_max`` are scalars; ``k_R`` and ``k_Omega`` are 3-vectors
(diagonal gains; a scalar broadcasts). ``gains={"k_x": 20.0}`` overrides one. Unknown,
non-finite or non-positive gains raise ``ConfigError``.

The law is written once, as the compiled per-vehicle kernel :func:`_law` on scalars
and 3-tuples (``sat`` is ``controllers.bounds.smooth_saturation``, with ``math.tanh``
per component; no NumPy on arrays, so the compiled and the plain-Python kernel give
the same bits), and :func:`evaluate` runs it over a
batch of K vehicles (``controllers.base.BatchLaw``). ``GeometricController`` is the
single-vehicle view (K = 1) over these kernels; ``compute`` returns every term of
the same ``_law``.

Parameter row (``params()``, float64, ``P_*`` columns): m [kg], g [m/s^2],
J (9, row-major) [kg m^2], k_x (3), k_v (3), k_R (3), k_Omega (3), e_x_max (3) [m],
then the flags ``derivatives == "model"`` and ``yaw == "projection"`` (1.0 / 0.0);
``P_SIZE`` = 28 columns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.base import BatchLaw, KernelController
from controllers.bounds import smooth_saturation
from controllers.gains import resolve_gains
from uam_pin.errors import ConfigError
from uam_pin.jit import njit
from uam_pin.model import GRAVITY  # [m/s^2], the plant's
from uam_pin.rotations import add3, cross3, div3, dot3, mat_vec, neg3, scale3, sub3, vec3
from uam_pin.types import (
    CMD_SIZE,
    CMD_TAU,
    CMD_U,
    REF_A,
    REF_J,
    REF_P,
    REF_PSI,
    REF_PSI_DDOT,
    REF_PSI_DOT,
    REF_S,
    REF_V,
    STATE_OMEGA,
    STATE_P,
    STATE_R,
    STATE_V,
    Reference,
    VehicleState,
    reference_row,
    state_row,
)

__all__ = [
    "GeometricController",
    "GeometricTerms",
    "attitude_error",
    "GRAVITY",
    "P_M",
    "P_G",
    "P_J",
    "P_K_X",
    "P_K_V",
    "P_K_R",
    "P_K_OMEGA",
    "P_E_X_MAX",
    "P_MODEL",
    "P_PROJECTION",
    "P_SIZE",
    "evaluate",
    "BATCH_LAW",
]


#: Norms below this are floored so the law stays finite at its singularities [-].
_EPS = 1e-9

#: Columns of the parameter row (module docstring).
P_M, P_G, P_J = 0, 1, 2
P_K_X, P_K_V, P_K_R, P_K_OMEGA, P_E_X_MAX = 11, 14, 17, 20, 23
P_MODEL, P_PROJECTION, P_SIZE = 26, 27, 28


# --- the pieces of the law (scalars and 3-tuples only: nothing is allocated) ---------------
@njit(cache=True)
def _unit_derivatives(n, n_dot, n_ddot):
    """u = n/|n| and its first two time derivatives, given those of n (3-tuples)."""
    norm = max(math.sqrt(dot3(n, n)), _EPS)
    u = div3(n, norm)
    u_n_dot = dot3(u, n_dot)
    u_dot = div3(sub3(n_dot, scale3(u_n_dot, u)), norm)
    u_ddot = div3(
        sub3(
            sub3(n_ddot, scale3(2.0 * u_n_dot, u_dot)),
            scale3(dot3(u_dot, n_dot) + dot3(u, n_ddot), u),
        ),
        norm,
    )
    return u, u_dot, u_ddot


@njit(cache=True)
def _cross_derivatives(a, a_dot, a_ddot, b, b_dot, b_ddot):
    """a x b and its first two time derivatives (product rule), 3-tuples."""
    c = cross3(a, b)
    c_dot = add3(cross3(a_dot, b), cross3(a, b_dot))
    c_ddot = add3(
        add3(cross3(a_ddot, b), scale3(2.0, cross3(a_dot, b_dot))), cross3(a, b_ddot)
    )
    return c, c_dot, c_ddot


@njit(cache=True)
def _vee_AtB(a0, a1, a2, b0, b1, b2):
    """vee of the skew part of A^T B, A and B (3, 3) given by their columns a_i, b_j.

    (A^T B)[i, j] = a_i . b_j, so vee = ((a2.b1 - a1.b2), (a0.b2 - a2.b0), (a1.b0 - a0.b1)) / 2.
    """
    return (
        0.5 * (dot3(a2, b1) - dot3(a1, b2)),
        0.5 * (dot3(a0, b2) - dot3(a2, b0)),
        0.5 * (dot3(a1, b0) - dot3(a0, b1)),
    )


@njit(cache=True)
def _AtB_x(a0, a1, a2, b0, b1, b2, x):
    """(A^T B) x, A and B (3, 3) given by their columns (row i of A^T B is a_i . b_j)."""
    return (
        dot3((dot3(a0, b0), dot3(a0, b1), dot3(a0, b2)), x),
        dot3((dot3(a1, b0), dot3(a1, b1), dot3(a1, b2)), x),
        dot3((dot3(a2, b0), dot3(a2, b1), dot3(a2, b2)), x),
    )


@njit(cache=True)
def _attitude_error(r0, r1, r2, d0, d1, d2):
    """(Psi, e_R) of R (columns r_j) against R_d (columns d_i): E = R_d^T R."""
    psi = 0.5 * (3.0 - (dot3(d0, r0) + dot3(d1, r1) + dot3(d2, r2)))
    return psi, _vee_AtB(d0, d1, d2, r0, r1, r2)


def attitude_error(R: np.ndarray, R_d: np.ndarray) -> tuple[float, np.ndarray]:
    """The paper's attitude error function Psi and attitude error vector e_R.

    Args:
        R: (3, 3) actual attitude R_b^n.
        R_d: (3, 3) desired attitude.

    Returns:
        (Psi, e_R): Psi = tr(I - R_d^T R) / 2 in [0, 2] [-], and
        e_R = vee(R_d^T R - R^T R_d) / 2, (3,) [-], with |e_R|^2 = Psi (2 - Psi).
    """
    R = np.asarray(R, dtype=float)
    R_d = np.asarray(R_d, dtype=float)
    cols = tuple(tuple(float(x) for x in R[:, j]) for j in range(3))
    cols_d = tuple(tuple(float(x) for x in R_d[:, j]) for j in range(3))
    psi, e_R = _attitude_error(*cols, *cols_d)
    return float(psi), np.array(e_R)


# --- the law, once -----------------------------------------------------------------------
@njit(cache=True, inline="always")
def _law(y, ref, prm, cmd):
    """The law of the module docstring at one vehicle; writes (f, M) into ``cmd``.

    Args:
        y: (STATE_SIZE,) measured state row; ref: (REF_SIZE,) reference row;
        prm: (P_SIZE,) parameter row; cmd: (CMD_SIZE,) command row (written).

    Returns:
        The fields of ``GeometricTerms`` in order, as scalars and 3-tuples; R_d and
        R_d_dot as the 3-tuples of their columns (b1_d, b2_d, b3_d).
    """
    p, v, Om = vec3(y, STATE_P), vec3(y, STATE_V), vec3(y, STATE_OMEGA)
    R0, R1, R2 = vec3(y, STATE_R), vec3(y, STATE_R + 3), vec3(y, STATE_R + 6)  # rows
    Rc0, Rc1, Rc2 = (R0[0], R1[0], R2[0]), (R0[1], R1[1], R2[1]), (R0[2], R1[2], R2[2])
    p_d, v_d, a_d = vec3(ref, REF_P), vec3(ref, REF_V), vec3(ref, REF_A)
    j_d, s_d = vec3(ref, REF_J), vec3(ref, REF_S)
    psi_d, psi_d_dot, psi_d_ddot = ref[REF_PSI], ref[REF_PSI_DOT], ref[REF_PSI_DDOT]
    m, g = prm[P_M], prm[P_G]
    J = prm[P_J : P_J + 9]  # row-major
    k_x, k_v = vec3(prm, P_K_X), vec3(prm, P_K_V)
    k_R, k_W = vec3(prm, P_K_R), vec3(prm, P_K_OMEGA)
    e_max = vec3(prm, P_E_X_MAX)
    model_derivatives = prm[P_MODEL] != 0.0
    projection = prm[P_PROJECTION] != 0.0

    e_x = sub3(p, p_d)
    e_v = sub3(v, v_d)
    # smooth componentwise saturation of the position error, and its derivatives
    sat0 = smooth_saturation(e_x[0], e_max[0])  # controllers.bounds
    sat1 = smooth_saturation(e_x[1], e_max[1])
    sat2 = smooth_saturation(e_x[2], e_max[2])
    s = (sat0[0], sat1[0], sat2[0])
    ds = (sat0[1], sat1[1], sat2[1])  # d sat / d e
    dds = (sat0[2], sat1[2], sat2[2])  # d^2 sat / d e^2

    # A = -k_x sat(e_x) - k_v e_v - m g e3 + m a_d, f = -A . R e3
    A = (
        -k_x[0] * s[0] - k_v[0] * e_v[0] + m * a_d[0],
        -k_x[1] * s[1] - k_v[1] * e_v[1] + m * a_d[1],
        -k_x[2] * s[2] - k_v[2] * e_v[2] - m * g + m * a_d[2],
    )
    Re3 = Rc2
    f = -dot3(A, Re3)

    # vehicle acceleration and jerk needed by A_dot, A_ddot
    Om_e3 = cross3(Om, (0.0, 0.0, 1.0))
    Re3_dot = mat_vec(y[STATE_R : STATE_R + 9], Om_e3)  # R hat(Omega) e3
    if model_derivatives:
        f_m = f / m
        acc = (0.0 - f_m * Re3[0], 0.0 - f_m * Re3[1], g - f_m * Re3[2])  # g e3 - f/m R e3
        e_a = sub3(acc, a_d)
        A_dot = (
            -k_x[0] * ds[0] * e_v[0] - k_v[0] * e_a[0] + m * j_d[0],
            -k_x[1] * ds[1] * e_v[1] - k_v[1] * e_a[1] + m * j_d[1],
            -k_x[2] * ds[2] * e_v[2] - k_v[2] * e_a[2] + m * j_d[2],
        )
        f_dot = -dot3(A_dot, Re3) - dot3(A, Re3_dot)
        jerk = sub3(scale3(-(f_dot / m), Re3), scale3(f_m, Re3_dot))
        e_j = sub3(jerk, j_d)
    else:  # the common approximation: the vehicle follows the commanded acceleration
        e_a = (0.0, 0.0, 0.0)
        e_j = (0.0, 0.0, 0.0)
        A_dot = (
            -k_x[0] * ds[0] * e_v[0] + m * j_d[0],
            -k_x[1] * ds[1] * e_v[1] + m * j_d[1],
            -k_x[2] * ds[2] * e_v[2] + m * j_d[2],
        )
    A_ddot = (
        -k_x[0] * (dds[0] * e_v[0] * e_v[0] + ds[0] * e_a[0]) - k_v[0] * e_j[0] + m * s_d[0],
        -k_x[1] * (dds[1] * e_v[1] * e_v[1] + ds[1] * e_a[1]) - k_v[1] * e_j[1] + m * s_d[1],
        -k_x[2] * (dds[2] * e_v[2] * e_v[2] + ds[2] * e_a[2]) - k_v[2] * e_j[2] + m * s_d[2],
    )

    # desired frame and its first two derivatives
    b3, b3_dot, b3_ddot = _unit_derivatives(neg3(A), neg3(A_dot), neg3(A_ddot))
    cp, sp = math.cos(psi_d), math.sin(psi_d)
    c1 = (cp, sp, 0.0)  # heading direction b1_c
    c2 = (-sp, cp, 0.0)  # its horizontal normal b2_c
    w2 = psi_d_dot * psi_d_dot
    if projection:  # Lee et al.: b2 = b3 x b1c, b1 = b2 x b3
        u, u_dot, u_ddot = c1, scale3(psi_d_dot, c2), sub3(scale3(psi_d_ddot, c2), scale3(w2, c1))
        sign = 1.0
    else:  # ZYX-consistent: b1 = b2c x b3 lies in the vertical plane of heading psi
        u, u_dot = c2, scale3(-psi_d_dot, c1)
        u_ddot = sub3(scale3(-psi_d_ddot, c1), scale3(w2, c2))
        sign = -1.0
    # C = b3 x u (projection) or u x b3 (euler), normalised to b2 or b1 respectively
    C, C_dot, C_ddot = _cross_derivatives(b3, b3_dot, b3_ddot, u, u_dot, u_ddot)
    bA, bA_dot, bA_ddot = _unit_derivatives(
        scale3(sign, C), scale3(sign, C_dot), scale3(sign, C_ddot)
    )
    if projection:  # bA = b2; b1 = b2 x b3
        b2, b2_dot, b2_ddot = bA, bA_dot, bA_ddot
        b1, b1_dot, b1_ddot = _cross_derivatives(b2, b2_dot, b2_ddot, b3, b3_dot, b3_ddot)
    else:  # bA = b1; b2 = b3 x b1
        b1, b1_dot, b1_ddot = bA, bA_dot, bA_ddot
        b2, b2_dot, b2_ddot = _cross_derivatives(b3, b3_dot, b3_ddot, b1, b1_dot, b1_ddot)
    Omega_d = _vee_AtB(b1, b2, b3, b1_dot, b2_dot, b3_dot)  # vee(R_d^T R_d_dot)
    # d/dt hat(Omega_d) = R_d_dot^T R_d_dot + R_d^T R_d_ddot; the first is symmetric
    Omega_dot_d = _vee_AtB(b1, b2, b3, b1_ddot, b2_ddot, b3_ddot)

    # attitude errors and torque
    Psi, e_R = _attitude_error(Rc0, Rc1, Rc2, b1, b2, b3)
    Om_d_body = _AtB_x(Rc0, Rc1, Rc2, b1, b2, b3, Omega_d)  # R^T R_d Omega_d
    e_Om = sub3(Om, Om_d_body)
    J_Om = mat_vec(J, Om)
    gyro = cross3(Om, J_Om)
    z = sub3(cross3(Om, Om_d_body), _AtB_x(Rc0, Rc1, Rc2, b1, b2, b3, Omega_dot_d))
    J_z = mat_vec(J, z)
    M = (
        -k_R[0] * e_R[0] - k_W[0] * e_Om[0] + gyro[0] - J_z[0],
        -k_R[1] * e_R[1] - k_W[1] * e_Om[1] + gyro[1] - J_z[1],
        -k_R[2] * e_R[2] - k_W[2] * e_Om[2] + gyro[2] - J_z[2],
    )
    cmd[CMD_U] = f
    cmd[CMD_TAU] = M[0]
    cmd[CMD_TAU + 1] = M[1]
    cmd[CMD_TAU + 2] = M[2]
    return (
        f, M, e_x, e_v, (b1, b2, b3), (b1_dot, b2_dot, b3_dot), Omega_d, Omega_dot_d,
        e_R, e_Om, Psi, A, A_dot, A_ddot,
    )  # fmt: skip


@njit(cache=True)
def evaluate(t, XC, Y, REF, TR, P, CMD, XCD, active):
    """The batch kernel (``BatchLaw.evaluate``): ``_law`` on every active vehicle.

    The law is static (n_xc = 0, ``XCD`` has no columns) and never reads ``TR``.
    """
    for k in range(Y.shape[0]):
        if active[k]:
            _law(Y[k], REF[k], P[k], CMD[k])


#: The kernels of the law (the same object for every instance).
BATCH_LAW = BatchLaw(evaluate=evaluate)


@dataclass(frozen=True)
class GeometricTerms:
    """Every intermediate quantity of one evaluation of the law (for tests and plots).

    Attributes:
        f: thrust [N] along -b3.  M: (3,) body torque [N m] FRD.
        e_x, e_v: (3,) position [m] and velocity [m/s] errors, NED.
        R_d: (3, 3) desired attitude.  Omega_d, Omega_dot_d: (3,) desired body rate
            [rad/s] and its derivative [rad/s^2], in the desired frame.
        e_R: (3,) attitude error [-].  e_Omega: (3,) rate error [rad/s] FRD.
        Psi: attitude error function tr(I - R_d^T R) / 2 [-].
        A, A_dot, A_ddot: (3,) the force vector -f b3_d and its derivatives [N, N/s, N/s^2].
    """

    f: float
    M: np.ndarray
    e_x: np.ndarray
    e_v: np.ndarray
    R_d: np.ndarray
    R_d_dot: np.ndarray
    Omega_d: np.ndarray
    Omega_dot_d: np.ndarray
    e_R: np.ndarray
    e_Omega: np.ndarray
    Psi: float
    A: np.ndarray
    A_dot: np.ndarray
    A_ddot: np.ndarray


class GeometricController(KernelController):
    """Lee-Leok-McClamroch geometric tracking on SE(3), nominal parameters only.

    The single-vehicle view of the batch kernels :data:`BATCH_LAW` (module docstring).

    Args:
        m_nominal: nominal total mass [kg] (> 0).
        J_nominal: (3, 3) nominal inertia about the body origin, FRD [kg m^2]
            (symmetric positive definite).
        gains: overrides of ``default_gains(m_nominal, J_nominal)``; keys ``k_x``,
            ``k_v`` [N/m, N s/m] (NED) and ``e_x_max`` [m], scalars; ``k_R``,
            ``k_Omega`` [N m, N m s] (FRD), each a scalar or a (3,) diagonal.
        derivatives: ``"model"`` (default, exact along the nominal model) or
            ``"reference"`` (v_dot ~ a_d, v_dddot ~ j_d) for Omega_d, Omega_dot_d.
        yaw: ``"projection"`` (default, the paper: b1_d is b1_c projected on the plane
            normal to b3_d) or ``"euler"`` (b1_d = unit(b2_c x b3_d) with
            b2_c = [-sin psi_d, cos psi_d, 0], so the ZYX yaw of R_d, eq. 2.2, is
            exactly psi_d; the projection differs from it by O(tilt^2)).
        gravity: g [m/s^2].

    Raises:
        ConfigError: bad mass, inertia, gains or option.
    """

    name = "geometric"

    def __init__(
        self,
        m_nominal: float,
        J_nominal: np.ndarray,
        gains: dict | None = None,
        *,
        derivatives: str = "model",
        yaw: str = "projection",
        gravity: float = GRAVITY,
    ) -> None:
        self.m = _check_mass(m_nominal)
        self.J = _check_inertia(J_nominal)
        if derivatives not in ("model", "reference"):
            raise ConfigError(
                f"geometric: derivatives must be 'model' or 'reference', got {derivatives!r}"
            )
        self.derivatives = derivatives
        if yaw not in ("projection", "euler"):
            raise ConfigError(f"geometric: yaw must be 'projection' or 'euler', got {yaw!r}")
        self.yaw = yaw
        if not (np.isfinite(gravity) and gravity > 0):
            raise ConfigError(f"geometric: gravity must be finite and > 0, got {gravity!r}")
        self.g = float(gravity)
        self.gains = resolve_gains(default_gains(self.m, self.J), gains, "geometric")

    BATCH_LAW = BATCH_LAW

    # --- KernelController interface ----------------------------------------------------
    def _build_params(self) -> np.ndarray:
        """The parameter row (P_SIZE,) (module docstring)."""
        row = np.empty(P_SIZE)
        row[P_M], row[P_G] = self.m, self.g
        row[P_J : P_J + 9] = self.J.reshape(9)
        for col, key in (
            (P_K_X, "k_x"),
            (P_K_V, "k_v"),
            (P_K_R, "k_R"),
            (P_K_OMEGA, "k_Omega"),
            (P_E_X_MAX, "e_x_max"),
        ):
            row[col : col + 3] = np.broadcast_to(self.gains[key], (3,))
        row[P_MODEL] = 1.0 if self.derivatives == "model" else 0.0
        row[P_PROJECTION] = 1.0 if self.yaw == "projection" else 0.0
        return row

    # --- every term of the law -------------------------------------------------------
    def compute(self, y: VehicleState, r: Reference) -> GeometricTerms:
        """Evaluate the law and return every intermediate term (see ``GeometricTerms``)."""
        cmd = np.empty(CMD_SIZE)
        (f, M, e_x, e_v, R_d, R_d_dot, Omega_d, Omega_dot_d, e_R, e_Om, Psi, A, A_dot,
         A_ddot) = _law(state_row(y), reference_row(r), self.params(), cmd)  # fmt: skip
        vec = np.array
        return GeometricTerms(
            f=float(f), M=vec(M), e_x=vec(e_x), e_v=vec(e_v),
            R_d=vec(R_d).T, R_d_dot=vec(R_d_dot).T,  # the tuples hold the columns
            Omega_d=vec(Omega_d), Omega_dot_d=vec(Omega_dot_d), e_R=vec(e_R),
            e_Omega=vec(e_Om), Psi=float(Psi), A=vec(A), A_dot=vec(A_dot), A_ddot=vec(A_ddot),
        )  # fmt: skip


def default_gains(m_nominal: float, J_nominal: np.ndarray) -> dict[str, float | np.ndarray]:
    """Default gains scaled to the nominal mass [kg] and inertia (3,3) [kg m^2].

    See the module docstring for the design (w_x = 3, w_R = 12, w_psi = 4 rad/s).
    """
    w_x, z_x = 3.0, 0.9
    w_R, z_R = 12.0, 0.8
    w_psi, z_psi = 2.5, 0.8
    Jd = np.diag(np.asarray(J_nominal, dtype=float))
    w = np.array([w_R, w_R, w_psi])
    z = np.array([z_R, z_R, z_psi])
    return {
        "k_x": m_nominal * w_x**2,
        "k_v": 2.0 * z_x * w_x * m_nominal,
        "k_R": Jd * w**2,
        "k_Omega": 2.0 * z * w * Jd,
        "e_x_max": 0.6,
    }


def _check_mass(m) -> float:
    try:
        m = float(m)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"geometric: m_nominal must be a number [kg], got {m!r}") from exc
    if not (np.isfinite(m) and m > 0):
        raise ConfigError(f"geometric: m_nominal must be finite and > 0 [kg], got {m!r}")
    return m


def _check_inertia(J) -> np.ndarray:
    J = np.asarray(J, dtype=float)
    if J.shape != (3, 3) or not np.all(np.isfinite(J)):
        raise ConfigError(f"geometric: J_nominal must be a finite (3, 3) matrix, got {J!r}")
    if not np.allclose(J, J.T, atol=1e-12 * max(1.0, np.abs(J).max())):
        raise ConfigError("geometric: J_nominal must be symmetric")
    if np.linalg.eigvalsh(J).min() <= 0:
        raise ConfigError("geometric: J_nominal must be positive definite")
    return 0.5 * (J + J.T)
