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

Gains may be scalars or 3-vectors (diagonal gains); ``gains={"k_x": 20.0}``
overrides one. Unknown, non-finite or non-positive gains raise ``ConfigError``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.base import Controller
from controllers.gains import resolve_gains
from uam_pin.errors import ConfigError
from uam_pin.jit import njit
from uam_pin.rotations import cross, dot3, vee
from uam_pin.types import Command, Reference, Truth, VehicleState

__all__ = ["GeometricController", "GeometricTerms", "attitude_error", "GRAVITY"]

#: Gravitational acceleration [m/s^2] (same as uam_pin.model.GRAVITY).
GRAVITY = 9.81

_E3 = np.array([0.0, 0.0, 1.0])
#: Norms below this are floored so the law stays finite at its singularities [-].
_EPS = 1e-9


@njit(cache=True)
def _matvec(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """A x for a (3, 3) A."""
    return np.array(
        [
            A[0, 0] * x[0] + A[0, 1] * x[1] + A[0, 2] * x[2],
            A[1, 0] * x[0] + A[1, 1] * x[1] + A[1, 2] * x[2],
            A[2, 0] * x[0] + A[2, 1] * x[1] + A[2, 2] * x[2],
        ]
    )


@njit(cache=True)
def _mat_t_mat(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """A^T B for (3, 3) A, B."""
    C = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            C[i, j] = A[0, i] * B[0, j] + A[1, i] * B[1, j] + A[2, i] * B[2, j]
    return C


@njit(cache=True)
def _unit_derivatives(n, n_dot, n_ddot):
    """u = n/|n| and its first two time derivatives, given those of n."""
    norm = max(math.sqrt(dot3(n, n)), _EPS)
    u = n / norm
    u_dot = (n_dot - u * dot3(u, n_dot)) / norm
    u_ddot = (
        n_ddot - 2.0 * u_dot * dot3(u, n_dot) - u * (dot3(u_dot, n_dot) + dot3(u, n_ddot))
    ) / norm
    return u, u_dot, u_ddot


@njit(cache=True)
def _attitude_error(R: np.ndarray, R_d: np.ndarray):
    E = _mat_t_mat(R_d, R)
    psi = 0.5 * (3.0 - (E[0, 0] + E[1, 1] + E[2, 2]))
    return psi, vee(E)  # _vee already halves (E - E^T)


def attitude_error(R: np.ndarray, R_d: np.ndarray) -> tuple[float, np.ndarray]:
    """The paper's attitude error function Psi and attitude error vector e_R.

    Args:
        R: (3, 3) actual attitude R_b^n.
        R_d: (3, 3) desired attitude.

    Returns:
        (Psi, e_R): Psi = tr(I - R_d^T R) / 2 in [0, 2] [-], and
        e_R = vee(R_d^T R - R^T R_d) / 2, (3,) [-], with |e_R|^2 = Psi (2 - Psi).
    """
    psi, e_R = _attitude_error(_mat3(R), _mat3(R_d))
    return float(psi), e_R


def _mat3(A) -> np.ndarray:
    return np.ascontiguousarray(A, dtype=float)


def _vec(x) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=float)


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


class GeometricController(Controller):
    """Lee-Leok-McClamroch geometric tracking on SE(3), nominal parameters only.

    Args:
        m_nominal: nominal total mass [kg] (> 0).
        J_nominal: (3, 3) nominal inertia about the body origin, FRD [kg m^2]
            (symmetric positive definite).
        gains: overrides of ``default_gains(m_nominal, J_nominal)``; keys ``k_x``,
            ``k_v`` [N/m, N s/m] (NED), ``k_R``, ``k_Omega`` [N m, N m s] (FRD),
            each a scalar or a (3,) diagonal; ``e_x_max`` [m] scalar or (3,).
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
        self._kx = np.broadcast_to(self.gains["k_x"], (3,)).astype(float)
        self._kv = np.broadcast_to(self.gains["k_v"], (3,)).astype(float)
        self._kR = np.broadcast_to(self.gains["k_R"], (3,)).astype(float)
        self._kW = np.broadcast_to(self.gains["k_Omega"], (3,)).astype(float)
        self._emax = np.broadcast_to(self.gains["e_x_max"], (3,)).astype(float)

    # --- Controller interface -------------------------------------------------------
    def output(
        self,
        t: float,
        xc: np.ndarray,
        y: VehicleState,
        r: Reference,
        truth: Truth | None = None,
    ) -> Command:
        """Thrust f [N] along -b3 and torque M [N m] FRD of the law (module docstring)."""
        f, M = self._law(y, r, _geometric_command)
        return Command(u=f, tau_frd=M)

    # --- the law --------------------------------------------------------------------
    def compute(self, y: VehicleState, r: Reference) -> GeometricTerms:
        """Evaluate the law and return every intermediate term (see ``GeometricTerms``)."""
        return GeometricTerms(*self._law(y, r, _geometric_law))

    def _law(self, y: VehicleState, r: Reference, kernel) -> tuple:
        """``kernel`` (``_geometric_law`` or ``_geometric_command``) on (y, r)."""
        f = _vec
        return kernel(
            f(y.p), f(y.v), _mat3(y.R), f(y.omega),
            f(r.p), f(r.v), f(r.a), f(r.j), f(r.s),
            float(r.psi), float(r.psi_dot), float(r.psi_ddot),
            self.m, self.g, self.J, self._kx, self._kv, self._kR, self._kW, self._emax,
            self.derivatives == "model", self.yaw == "projection",
        )  # fmt: skip


@njit(cache=True)
def _geometric_law(
    p, v, R, Om, p_d, v_d, a_d, j_d, s_d, psi_d, psi_d_dot, psi_d_ddot,
    m, g, J, k_x, k_v, k_R, k_W, e_max, model_derivatives, projection,
):  # fmt: skip
    """The law of the module docstring; returns the fields of ``GeometricTerms`` in order.

    All vectors (3,) NED/FRD, R and J (3, 3); see ``GeometricController``.
    """
    e3 = np.array([0.0, 0.0, 1.0])
    e_x = p - p_d
    e_v = v - v_d

    # smooth componentwise saturation of the position error, and its derivatives
    th = np.tanh(e_x / e_max)
    s = e_max * th
    ds = 1.0 - th * th  # d sat / d e
    dds = -2.0 * th * ds / e_max  # d^2 sat / d e^2

    A = -k_x * s - k_v * e_v - m * g * e3 + m * a_d
    Re3 = R[:, 2].copy()
    f = -dot3(A, Re3)

    # vehicle acceleration and jerk needed by A_dot, A_ddot
    Re3_dot = _matvec(R, cross(Om, e3))
    if model_derivatives:
        acc = g * e3 - (f / m) * Re3
        e_a = acc - a_d
        A_dot = -k_x * ds * e_v - k_v * e_a + m * j_d
        f_dot = -dot3(A_dot, Re3) - dot3(A, Re3_dot)
        jerk = -(f_dot / m) * Re3 - (f / m) * Re3_dot
        e_j = jerk - j_d
    else:  # the common approximation: the vehicle follows the commanded acceleration
        e_a = np.zeros(3)
        e_j = np.zeros(3)
        A_dot = -k_x * ds * e_v + m * j_d
    A_ddot = -k_x * (dds * e_v * e_v + ds * e_a) - k_v * e_j + m * s_d

    # desired frame and its first two derivatives
    b3, b3_dot, b3_ddot = _unit_derivatives(-A, -A_dot, -A_ddot)
    cp, sp = math.cos(psi_d), math.sin(psi_d)
    c1 = np.array([cp, sp, 0.0])  # heading direction b1_c
    c2 = np.array([-sp, cp, 0.0])  # its horizontal normal b2_c
    if projection:  # Lee et al.: b2 = b3 x b1c, b1 = b2 x b3
        u, u_dot, u_ddot = c1, psi_d_dot * c2, psi_d_ddot * c2 - psi_d_dot**2 * c1
        sign = 1.0
    else:  # ZYX-consistent: b1 = b2c x b3 lies in the vertical plane of heading psi
        u, u_dot, u_ddot = c2, -psi_d_dot * c1, -psi_d_ddot * c1 - psi_d_dot**2 * c2
        sign = -1.0
    # C = b3 x u (projection) or u x b3 (euler), normalised to b2 or b1 respectively
    C = sign * cross(b3, u)
    C_dot = sign * (cross(b3_dot, u) + cross(b3, u_dot))
    C_ddot = sign * (cross(b3_ddot, u) + 2.0 * cross(b3_dot, u_dot) + cross(b3, u_ddot))
    bA, bA_dot, bA_ddot = _unit_derivatives(C, C_dot, C_ddot)
    if projection:  # bA = b2; b1 = b2 x b3
        b2, b2_dot, b2_ddot = bA, bA_dot, bA_ddot
        b1 = cross(b2, b3)
        b1_dot = cross(b2_dot, b3) + cross(b2, b3_dot)
        b1_ddot = cross(b2_ddot, b3) + 2.0 * cross(b2_dot, b3_dot) + cross(b2, b3_ddot)
    else:  # bA = b1; b2 = b3 x b1
        b1, b1_dot, b1_ddot = bA, bA_dot, bA_ddot
        b2 = cross(b3, b1)
        b2_dot = cross(b3_dot, b1) + cross(b3, b1_dot)
        b2_ddot = cross(b3_ddot, b1) + 2.0 * cross(b3_dot, b1_dot) + cross(b3, b1_ddot)
    R_d, R_d_dot, R_d_ddot = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    for i in range(3):
        R_d[i, 0], R_d[i, 1], R_d[i, 2] = b1[i], b2[i], b3[i]
        R_d_dot[i, 0], R_d_dot[i, 1], R_d_dot[i, 2] = b1_dot[i], b2_dot[i], b3_dot[i]
        R_d_ddot[i, 0], R_d_ddot[i, 1], R_d_ddot[i, 2] = b1_ddot[i], b2_ddot[i], b3_ddot[i]
    Omega_d = vee(_mat_t_mat(R_d, R_d_dot))
    # d/dt hat(Omega_d) = R_d_dot^T R_d_dot + R_d^T R_d_ddot; the first is symmetric
    Omega_dot_d = vee(_mat_t_mat(R_d, R_d_ddot))

    # attitude errors and torque
    Psi, e_R = _attitude_error(R, R_d)
    RtRd = _mat_t_mat(R, R_d)
    Om_d_body = _matvec(RtRd, Omega_d)
    e_Om = Om - Om_d_body
    M = (
        -k_R * e_R
        - k_W * e_Om
        + cross(Om, _matvec(J, Om))
        - _matvec(J, cross(Om, Om_d_body) - _matvec(RtRd, Omega_dot_d))
    )
    return f, M, e_x, e_v, R_d, R_d_dot, Omega_d, Omega_dot_d, e_R, e_Om, Psi, A, A_dot, A_ddot


@njit(cache=True)
def _geometric_command(
    p, v, R, Om, p_d, v_d, a_d, j_d, s_d, psi_d, psi_d_dot, psi_d_ddot,
    m, g, J, k_x, k_v, k_R, k_W, e_max, model_derivatives, projection,
):  # fmt: skip
    """(f, M) of ``_geometric_law`` only (returning fewer arrays is cheaper)."""
    terms = _geometric_law(
        p, v, R, Om, p_d, v_d, a_d, j_d, s_d, psi_d, psi_d_dot, psi_d_ddot,
        m, g, J, k_x, k_v, k_R, k_W, e_max, model_derivatives, projection,
    )  # fmt: skip
    return terms[0], terms[1]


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
