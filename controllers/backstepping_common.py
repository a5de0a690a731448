"""Shared pieces of the full-dynamics backstepping designs of Ch. 5 (one implementation each).

Used by ``absc`` (Sec. 5.2-5.3), ``absc-modified`` (Sec. 5.4) and the baselines
of Sec. 5.6 (``akbsc``, ``udbsc``, ``dobsc``). Everything is in the thesis
frames (NED world, FRD body) with the plant of eq. 5.1::

    p_dot = v,  v_dot = g e3 - a u R e3 + d_f,  R_dot = R S(omega),
    J omega_dot = -S(omega) J omega + tau + d_tau.

Notation (all re-derived, see docs/errata/ch5.md for where the print differs):

- ``z1 = p - p_d``, ``z2 = v - v_d + k1 z1``,
  ``z3 = g e3 - a_hat u R e3 + d_f_hat - a_d + (1 - k1^2) z1 + (k1 + k2) z2``  (eq. 5.7);
- ``sigma1 = c1 z1 + c2 z2 + c3 z3 - j_d`` (eq. 5.12) with
  ``c1 = k1 (k1^2 - 1) - k1 - k2``, ``c2 = 2 - k2 (k1 + k2) - k1^2``, ``c3 = k1 + k2 + k3``;
- ``sigma2 = z2 + (k1 + k2) z3`` (eq. 5.13) and ``s = sigma1 + k_df sigma2``.
  The baselines, whose disturbance is not adapted, use ``k_df = 0``.
- Along the true motion (``delta = -a_tilde u R e3 + d_f_tilde``)::

      z1_dot = -k1 z1 + z2                          (eq. 5.4)
      z2_dot = z2n_dot + delta,   z2n_dot = z3 - z1 - k2 z2          (eq. 5.8)
      z3_dot = z3n_dot + (k1 + k2) delta,
      z3n_dot = -d(a_hat u)/dt R e3 - a_hat u R S(omega) e3 + d_f_hat_dot - j_d
                + (1 - k1^2) z1_dot + (k1 + k2) z2n_dot                (eq. 5.9)
      s_dot = s_bar + k_bar delta,  s_bar = c1 z1_dot + c2 z2n_dot + c3 z3n_dot - snap_d
                                          + k_df (z2n_dot + (k1 + k2) z3n_dot)
      k_bar = k1 k2 + k2 k3 + k3 k1 + 2 + k_df (1 + (k1 + k2)^2)     (k of Sec. 5.4)

  ``s_bar`` is the known part of ``s_dot`` (sigma_bar_1 + k_df sigma_bar_2 of
  eqs. 5.49, 5.52) and contains the reference snap.
- The thrust law (eq. 5.15) ``d(a_hat u)/dt = e3^T R^T s`` and the roll/pitch
  virtual control ``a_hat u S(e3) omega_d = -P R^T s`` with ``P = I - e3 e3^T``
  (eqs. 5.17-5.19); yaw through ``m(eta) = e3^T W^-1(eta)`` (``psi_dot = m omega``):
  ``m omega_d = -k_psi1 z_psi + psi_d_dot`` (eqs. 5.37-5.38, sign corrected).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from uam_pin.rotations import skew, wrap_angle
from uam_pin.types import Reference

__all__ = [
    "GRAVITY",
    "E3",
    "P12",
    "TABLE_5_1",
    "FULL_SIMULATOR_GAINS",
    "PositionTerms",
    "position_terms",
    "nominal_rates",
    "backstepping_constants",
    "omega_d_position",
    "yaw_row",
    "yaw_row_dot",
    "omega_d_yaw",
    "omega_d_dot_absc",
    "omega_d_dot_modified",
    "cross_term_z3",
    "project_rate",
    "project_box",
    "mass_and_thrust_rates",
    "project_interval",
    "inertia_box",
    "BASELINE_GAINS",
    "KnownModelTerms",
    "known_model_law",
    "known_model_lyapunov",
    "KnownModelController",
]

#: Gravitational acceleration [m/s^2] (uam_pin.model.GRAVITY).
GRAVITY = 9.81
E3 = np.array([0.0, 0.0, 1.0])
#: P = I - e3 e3^T, the projection on the body x-y plane.
P12 = np.diag([1.0, 1.0, 0.0])

#: Table 5.1 (control gains of Ch. 5). ``Gamma`` is the scalar of Gamma = 0.001 I_6.
#: ``k_omega`` of eq. 5.66 is missing from the table; see controllers/absc_modified.py.
TABLE_5_1: dict[str, float] = {
    "k1": 0.4,
    "k2": 0.5,
    "k3": 0.5,
    "k4": 7.0,
    "k_df": 1.0,
    "lambda": 3.0,
    "Gamma": 0.001,
    "k_dtau": 5.0,
    "k_psi1": 1.0,
    "k_psi2": 1.0,
}


#: Gain overrides (on top of Table 5.1) with which the Ch. 5 designs run the
#: full simulator's thesis scenarios (rotor saturation at 4 x 9.4 N, 0.28 N m yaw
#: authority, 1 kHz sampled forward-Euler controller, start 3 m off the figure-8).
#: With Table 5.1 alone absc/absc-modified diverge (lambda = 3 makes the gradient
#: law a_hat_dot = -lambda u sigma2^T R e3 a ~1000 1/s exchange between a_hat and
#: u, whose thrust swings saturate the rotors), and akbsc diverges too (its
#: cancellation term a u S(e3)^T R^T z3, ~10 N m per m/s^2, through the arm's d_f
#: closes a fast loop); gamma4 is the Lyapunov weight of controllers/absc.py.
#: Measured, figure8-moving-arm, 40 s, rms position error on [20, 40] s:
#: akbsc 0.016 m, udbsc 0.21 m, dobsc 0.046 m, absc 0.091 m, absc-modified 0.16 m.
#: The controllers also carry anti-windup bounds (inertia-estimate box, omega_d box,
#: thrust ceiling, observer/known-disturbance boxes) that act only while an actuator
#: saturates, e.g. when the so101 arm and the 0.2 N m yaw disturbance use up the
#: 0.28 N m yaw authority; measured errors with them: docs/errata/ch5.md
#: "Full-simulator gains". akbsc's truth_lowpass_s = 0.02 s low-passes the known
#: d_f, d_tau: with the heavy so101 arm the one-sample-old cancellation of the arm's
#: reaction is a loop with gain above one (controllers/akbsc.py; figure8-moving-arm
#: so101 30 s: 4.9 m -> see the module docstring). absc-modified's z_psi_max = 0.5 rad
#: saturates its yaw error (controllers/absc_modified.py): from the 2.36 rad start the
#: unsaturated second-order yaw law winds omega_d3 up to its 10 rad/s box and never
#: recovers the yaw (thesis arm, figure8-moving-arm: max yaw error after 15 s 2.46 rad
#: without, 0.18 rad with it).
FULL_SIMULATOR_GAINS: dict[str, dict[str, float]] = {
    "absc": {"lambda": 0.1},
    "absc-modified": {"lambda": 0.1, "z_psi_max": 0.5},
    "akbsc": {"gamma4": 50.0, "truth_lowpass_s": 0.02},
}


class PositionTerms(NamedTuple):
    """Backstepping errors of Sec. 5.2, all (3,) NED."""

    z1: np.ndarray  #: position error [m]
    z2: np.ndarray  #: [m/s]
    z3: np.ndarray  #: [m/s^2]  (eq. 5.7)
    sigma1: np.ndarray  #: eq. 5.12
    sigma2: np.ndarray  #: eq. 5.13
    s: np.ndarray  #: sigma1 + k_df sigma2


def backstepping_constants(k1: float, k2: float, k3: float, k_df: float) -> tuple:
    """(c1, c2, c3, k_bar) of eqs. 5.12 and Sec. 5.4 (k_bar = the "k" after eq. 5.57)."""
    c1 = k1 * (k1 * k1 - 1.0) - k1 - k2
    c2 = 2.0 - k2 * (k1 + k2) - k1 * k1
    c3 = k1 + k2 + k3
    k_bar = k1 * k2 + k2 * k3 + k3 * k1 + 2.0 + k_df * (1.0 + (k1 + k2) ** 2)
    return c1, c2, c3, k_bar


def position_terms(
    p: np.ndarray,
    v: np.ndarray,
    R: np.ndarray,
    a_hat: float,
    u: float,
    d_f_hat: np.ndarray,
    r: Reference,
    k1: float,
    k2: float,
    k3: float,
    k_df: float,
) -> PositionTerms:
    """z1, z2, z3, sigma1, sigma2 and s (eqs. 5.2-5.13).

    Args:
        p, v: (3,) position [m] and velocity [m/s], NED.
        R: (3, 3) R_b^n.
        a_hat: mass-admittance estimate [1/kg]; u: thrust [N]; d_f_hat: (3,) [m/s^2].
        r: reference with p, v, a, j (jerk) in NED.
        k1, k2, k3, k_df: gains (k_df = 0 for designs without disturbance adaptation).
    """
    c1, c2, c3, _ = backstepping_constants(k1, k2, k3, k_df)
    z1 = p - r.p
    z2 = v - r.v + k1 * z1
    z3 = (
        GRAVITY * E3 - (a_hat * u) * R[:, 2] + d_f_hat - r.a + (1.0 - k1 * k1) * z1 + (k1 + k2) * z2
    )  # eq. 5.7
    sigma1 = c1 * z1 + c2 * z2 + c3 * z3 - r.j  # eq. 5.12
    sigma2 = z2 + (k1 + k2) * z3  # eq. 5.13
    return PositionTerms(z1, z2, z3, sigma1, sigma2, sigma1 + k_df * sigma2)


def nominal_rates(
    pt: PositionTerms,
    R: np.ndarray,
    omega: np.ndarray,
    a_hat: float,
    u: float,
    d_au: float,
    d_f_hat_dot: np.ndarray,
    r: Reference,
    k1: float,
    k2: float,
    k3: float,
    k_df: float,
) -> np.ndarray:
    """s_bar: the known part of ds/dt (sigma_bar_1 + k_df sigma_bar_2, eqs. 5.49, 5.52 corrected).

    Args:
        pt: position terms; R, omega: attitude and body rate [rad/s] FRD.
        d_au: d/dt (a_hat u) [N/kg/s] (= e3^T R^T s under the thrust law 5.15).
        d_f_hat_dot: (3,) rate of the disturbance estimate [m/s^3].
        r: reference, uses jerk ``j`` and snap ``s``.

    Returns:
        (3,) s_bar with ``ds/dt = s_bar + k_bar (-a_tilde u R e3 + d_f_tilde)``.
    """
    c1, c2, c3, _ = backstepping_constants(k1, k2, k3, k_df)
    z1_dot = -k1 * pt.z1 + pt.z2  # eq. 5.4
    z2n_dot = pt.z3 - pt.z1 - k2 * pt.z2  # eq. 5.8 without the unknowns
    # R S(omega) e3 = R (omega x e3)
    RSe3 = R @ np.array([omega[1], -omega[0], 0.0])
    z3n_dot = (
        -d_au * R[:, 2]
        - (a_hat * u) * RSe3
        + d_f_hat_dot
        - r.j
        + (1.0 - k1 * k1) * z1_dot
        + (k1 + k2) * z2n_dot
    )  # eq. 5.9 without the unknowns
    sigma1_bar = c1 * z1_dot + c2 * z2n_dot + c3 * z3n_dot - r.s
    sigma2_bar = z2n_dot + (k1 + k2) * z3n_dot
    return sigma1_bar + k_df * sigma2_bar


def omega_d_position(R: np.ndarray, a_hat: float, u: float, s: np.ndarray) -> tuple[float, float]:
    """(omega_d1, omega_d2) [rad/s] of eqs. 5.18, 5.19: ``a_hat u S(e3) omega_d = -P R^T s``."""
    w = (R.T @ s) / (a_hat * u)
    return -w[1], w[0]


def yaw_row(eta: np.ndarray) -> np.ndarray:
    """m(eta) = e3^T W^-1(eta), (3,): ``psi_dot = m @ omega`` (eq. 2.4)."""
    phi, theta = eta[0], eta[1]
    ct = math.cos(theta)
    return np.array([0.0, math.sin(phi) / ct, math.cos(phi) / ct])


def yaw_row_dot(eta: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """d/dt m(eta) along eta_dot = W^-1 omega, (3,) (the e3^T d(W^-1)/dt of eq. 5.74)."""
    phi, theta = eta[0], eta[1]
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    phi_dot = omega[0] + (sf * omega[1] + cf * omega[2]) * st / ct
    theta_dot = cf * omega[1] - sf * omega[2]
    return np.array(
        [
            0.0,
            (cf * phi_dot * ct + sf * st * theta_dot) / (ct * ct),
            (-sf * phi_dot * ct + cf * st * theta_dot) / (ct * ct),
        ]
    )


def omega_d_yaw(m: np.ndarray, target: float, omega_d2: float) -> float:
    """omega_d3 from ``m @ omega_d = target`` (eqs. 5.38, 5.75, omega_d2-term sign fixed).

    ``omega_d3 = (c_theta / c_phi) (target - (s_phi / c_theta) omega_d2)``.
    """
    return (target - m[1] * omega_d2) / m[2]


def omega_d_dot_absc(
    R: np.ndarray,
    omega: np.ndarray,
    eta: np.ndarray,
    a_hat: float,
    u: float,
    d_au: float,
    s: np.ndarray,
    s_dot: np.ndarray,
    omega_d: np.ndarray,
    z_psi: float,
    psi_d_dot: float,
    psi_d_ddot: float,
    k_psi1: float,
) -> np.ndarray:
    """Algebraic time derivative of the omega_d of eqs. 5.18, 5.19, 5.38 (eqs. 5.45-5.55 corrected).

    Differentiating ``a_hat u S(e3) omega_d = -P R^T s`` gives
    ``d_au S(e3) omega_d + a_hat u S(e3) omega_d_dot = P S(omega) R^T s - P R^T s_dot``, and
    differentiating ``m omega_d = -k_psi1 z_psi + psi_d_dot`` gives omega_d_dot3.

    Args:
        s_dot: (3,) ds/dt. The known-parameter designs pass ``s_bar`` (exact when
            the model is exact); a test passes ``s_bar + k_bar delta`` from the truth
            (eq. 5.55) to get the exact derivative of ABSC's omega_d.
        Others: as in :func:`nominal_rates`, omega_d (3,), z_psi [rad], psi_d rates.

    Returns:
        (3,) omega_d_dot [rad/s^2] FRD.
    """
    au = a_hat * u
    rhs = (
        -d_au * np.array([-omega_d[1], omega_d[0], 0.0])
        + P12 @ (skew(omega) @ (R.T @ s))
        - P12 @ (R.T @ s_dot)
    ) / au
    wd1, wd2 = rhs[1], -rhs[0]
    m = yaw_row(eta)
    m_dot = yaw_row_dot(eta, omega)
    z_psi_dot = float(m @ omega) - psi_d_dot
    target_dot = -k_psi1 * z_psi_dot + psi_d_ddot
    wd3 = (target_dot - float(m_dot @ omega_d) - m[1] * wd2) / m[2]
    return np.array([wd1, wd2, wd3])


def omega_d_dot_modified(
    pt: PositionTerms,
    R: np.ndarray,
    omega: np.ndarray,
    eta: np.ndarray,
    a_hat: float,
    u: float,
    s_bar: np.ndarray,
    z_omega: np.ndarray,
    z_psi1: float,
    z_psi2: float,
    k_omega: float,
    k_df: float,
    k_bar: float,
    k_psi1: float,
    k_psi2: float,
    psi_d_ddot: float,
    D_psi: float = 1.0,
) -> np.ndarray:
    """omega_d_dot of the modified design, eqs. 5.66-5.68 and 5.75 (corrected).

    ``a_hat u S(omega_d_dot) e3 = q`` with (eq. 5.66, third row dropped by P)::

        q = k_omega z_omega + P R^T z3 + k_df k_bar P R^T z3 - (e3^T R^T s) S(omega) e3
            + P S(omega)^T R^T s + P R^T s_bar

    and ``S(x) e3 = (x2, -x1, 0)``, so ``omega_d_dot1 = -q_2 / (a_hat u)``,
    ``omega_d_dot2 = q_1 / (a_hat u)`` (eqs. 5.67, 5.68). Yaw (eqs. 5.74, 5.75)::

        m omega_d_dot = -(1 - k_psi1^2) z_psi1 - (k_psi1 + k_psi2) z_psi2 - m_dot omega + psi_d_ddot

    Here ``s_bar`` must have been computed with the modified disturbance law
    (eq. 5.63) as d_f_hat_dot. With a saturated yaw error (``ABSCModified``'s
    ``z_psi_max``) pass ``z_psi1 = s = c tanh(z/c)`` and ``D_psi = ds/dz``; the yaw row is
    then ``-(1 - k_psi1^2 D) s - (k_psi1 D + k_psi2) z_psi2 - m_dot omega + psi_d_ddot``,
    which is eq. 5.75 for D = 1.
    """
    au = a_hat * u
    RTs = R.T @ pt.s
    RTz3 = R.T @ pt.z3
    Se3 = np.array([omega[1], -omega[0], 0.0])  # S(omega) e3
    q = (
        k_omega * z_omega
        + (1.0 + k_df * k_bar) * (P12 @ RTz3)
        - RTs[2] * Se3
        - P12 @ (skew(omega) @ RTs)
        + P12 @ (R.T @ s_bar)
    )
    wd1, wd2 = -q[1] / au, q[0] / au
    m = yaw_row(eta)
    m_dot = yaw_row_dot(eta, omega)
    rhs_psi = (
        -(1.0 - k_psi1 * k_psi1 * D_psi) * z_psi1
        - (k_psi1 * D_psi + k_psi2) * z_psi2
        - float(m_dot @ omega)
        + psi_d_ddot
    )
    return np.array([wd1, wd2, (rhs_psi - m[1] * wd2) / m[2]])


def cross_term_z3(R: np.ndarray, a_hat: float, u: float, z3: np.ndarray) -> np.ndarray:
    """``a_hat u S(e3)^T R^T z3`` (3,), the coupling the torque must cancel (eqs. 5.30, 5.41).

    The print has ``R^T S^T(e3)``; the derivation ``z3^T a_hat u R S(e3) z4`` gives
    ``S(e3)^T R^T``. ``S(e3)^T x = (x2, -x1, 0)``.
    """
    w = R.T @ z3
    return (a_hat * u) * np.array([w[1], -w[0], 0.0])


def project_rate(
    value: float, rate: float, lower: float, enabled: bool, upper: float = math.inf
) -> tuple[float, bool]:
    """Projection keeping a scalar state in ``[lower, upper]`` (the guard of a_hat > 0, u > 0).

    Returns ``(rate', acted)`` with ``rate' = 0`` when the state is at (or beyond) a
    bound and the rate points outwards, else the rate unchanged. For an estimate
    whose true value lies inside the bounds this never increases a Lyapunov
    function with the term ``(true - value)^2 / (2 gain)`` (standard projection
    argument: the removed term has the sign of ``-(true - value) * rate <= 0``).
    """
    if enabled and ((value <= lower and rate < 0.0) or (value >= upper and rate > 0.0)):
        return 0.0, True
    return rate, False


def project_box(
    value: np.ndarray, rate: np.ndarray, bound: float, enabled: bool
) -> tuple[np.ndarray, bool]:
    """Componentwise projection keeping ``|value_i| <= bound`` (disturbance estimates).

    Zeroes each rate component that points outwards at the bound; returns
    ``(rate', acted)``. Lyapunov-safe when the true value lies in the box (same
    argument as :func:`project_rate`, per component).
    """
    if not enabled:
        return rate, False
    out = (value >= bound) & (rate > 0.0) | (value <= -bound) & (rate < 0.0)
    if not np.any(out):
        return rate, False
    rate = rate.copy()
    rate[out] = 0.0
    return rate, True


def project_interval(
    value: np.ndarray, rate: np.ndarray, lower: np.ndarray, upper: np.ndarray, enabled: bool
) -> tuple[np.ndarray, bool]:
    """Componentwise projection keeping ``lower_i <= value_i <= upper_i`` (inertia estimates).

    As :func:`project_box` with per-component bounds; Lyapunov-safe when the true
    value lies inside the interval.
    """
    if not enabled:
        return rate, False
    out = (value >= upper) & (rate > 0.0) | (value <= lower) & (rate < 0.0)
    if not np.any(out):
        return rate, False
    rate = rate.copy()
    rate[out] = 0.0
    return rate, True


def inertia_box(
    J_v_nominal: np.ndarray, J_v_hat0: np.ndarray, factor: float
) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) (6,) bounds of the inertia estimate J_v = [Jxx, Jyy, Jzz, Jxy, Jyz, Jzx].

    Moments within ``[J_ii / factor, factor J_ii]`` of the nominal ones, products of
    inertia within ``+-0.5 min_i J_ii`` of the nominal products (a bound on the
    estimate, not a positive-definiteness guarantee), widened to contain J_v_hat(0).
    Against estimate wind-up: when a torque axis saturates (the 0.28 N m yaw of the
    thesis vehicle) z4 cannot go to zero and the gradient law J_v_hat_dot =
    -Gamma Y^T z4 drives J_hat to large, indefinite values
    (measured: J_zz_hat 0.04 -> 1.5 kg m^2 in 5 s, then the roll/pitch torques diverge).
    On the thesis plants the true inertia lies far inside, so the bound never acts near
    the reference and the projection argument keeps V non-increasing.
    """
    d = np.asarray(J_v_nominal[:3], dtype=float)
    prod = 0.5 * float(np.min(d))
    lower = np.concatenate([d / factor, J_v_nominal[3:] - prod])
    upper = np.concatenate([d * factor, J_v_nominal[3:] + prod])
    return np.minimum(lower, J_v_hat0), np.maximum(upper, J_v_hat0)


# ---------------------------------------------------------------------------
# Known-model backstepping: the common law of the baselines of Sec. 5.6
# ---------------------------------------------------------------------------

#: Gains of the known-model baselines: the Table 5.1 values of the same names
#: (Sec. 5.6: "similar controller gains for each approach").
BASELINE_GAINS: dict[str, object] = {
    **{k: TABLE_5_1[k] for k in ("k1", "k2", "k3", "k_psi1")},
    "k4": np.full(3, TABLE_5_1["k4"]),  # diag (3,); a scalar override broadcasts
    "gamma4": 1.0,  # Lyapunov weight of z4 (1 = thesis), see controllers/absc.py
}


class KnownModelTerms(NamedTuple):
    """Intermediate quantities of :func:`known_model_law`."""

    pt: PositionTerms
    z_psi: float
    m: np.ndarray
    omega_d: np.ndarray
    omega_d_dot: np.ndarray
    z4: np.ndarray
    u_dot: float
    u_projected: bool
    tau: np.ndarray


def known_model_law(
    y,
    r: Reference,
    u: float,
    a_c: float,
    J_c: np.ndarray,
    d_f_c: np.ndarray,
    d_tau_c: np.ndarray,
    gains: dict,
    u_min: float,
    projection: bool,
) -> KnownModelTerms:
    """Backstepping of Sec. 5.2-5.3 with a *given* model and no adaptation (AKBSC/UDBSC/DOBSC).

    It is the ABSC law with the estimates replaced by the model values
    ``(a_c, J_c, d_f_c, d_tau_c)``, k_df = 0 (no disturbance adaptation, so the
    ``k_df sigma2`` completion of eq. 5.14 is not needed) and an **algebraic**
    omega_d_dot, which is exact when the model is (the d_f_tilde of eq. 5.55
    vanishes)::

        u_dot = e3^T R^T sigma1 / a_c                                 (5.15, a_c constant)
        omega_d: eqs. 5.18, 5.19, 5.38 (corrected);  omega_d_dot: eq. 5.54 with s_dot = s_bar
        tau = -(z_psi W^-T e3 + a_c u S(e3)^T R^T z3) / gamma4 - k4 z4 + omega x J_c omega
              + J_c omega_d_dot - d_tau_c                             (5.41 with J_v_hat = J_v(J_c))

    With an exact model, ``V = (|z1|^2 + |z2|^2 + |z3|^2 + z_psi^2 + gamma4 z4^T J z4) / 2``
    has ``V_dot = -k1|z1|^2 - k2|z2|^2 - k3|z3|^2 - gamma4 k4|z4|^2 - k_psi1 z_psi^2``
    (eq. 5.44 without estimation errors). d_f_c is treated as constant in omega_d_dot.

    Args:
        y: VehicleState; r: Reference; u: thrust state [N].
        a_c: model mass admittance [1/kg]; J_c: (3, 3) [kg m^2]; d_f_c (3,) [m/s^2] NED;
        d_tau_c (3,) [N m] FRD. gains: dict with k1, k2, k3, k4, k_psi1.
        u_min, projection: the u > 0 guard (see ``project_rate``).
    """
    k1, k2, k3 = gains["k1"], gains["k2"], gains["k3"]
    R, omega = y.R, y.omega
    pt = position_terms(y.p, y.v, R, a_c, u, d_f_c, r, k1, k2, k3, 0.0)
    u_dot, acted = project_rate(u, float(R[:, 2] @ pt.s) / a_c, u_min, projection)
    d_au = a_c * u_dot
    wd1, wd2 = omega_d_position(R, a_c, u, pt.s)
    eta = y.eta
    m = yaw_row(eta)
    z_psi = wrap_angle(eta[2] - r.psi)
    wd3 = omega_d_yaw(m, -gains["k_psi1"] * z_psi + r.psi_dot, wd2)
    omega_d = np.array([wd1, wd2, wd3])
    s_bar = nominal_rates(pt, R, omega, a_c, u, d_au, np.zeros(3), r, k1, k2, k3, 0.0)
    omega_d_dot = omega_d_dot_absc(
        R, omega, eta, a_c, u, d_au, pt.s, s_bar, omega_d, z_psi, r.psi_dot, r.psi_ddot,
        gains["k_psi1"],
    )
    z4 = omega - omega_d
    tau = (
        -(z_psi * m + cross_term_z3(R, a_c, u, pt.z3)) / gains["gamma4"]
        - gains["k4"] * z4
        + np.cross(omega, J_c @ omega)
        + J_c @ omega_d_dot
        - d_tau_c
    )
    return KnownModelTerms(pt, z_psi, m, omega_d, omega_d_dot, z4, u_dot, acted, tau)


def known_model_lyapunov(tm: KnownModelTerms, J: np.ndarray, gains: dict) -> tuple[float, float]:
    """(V, dissipation) of :func:`known_model_law` with the true inertia J."""
    pt = tm.pt
    gam = gains["gamma4"]
    V = 0.5 * (pt.z1 @ pt.z1 + pt.z2 @ pt.z2 + pt.z3 @ pt.z3 + tm.z_psi**2)
    V += 0.5 * gam * tm.z4 @ (J @ tm.z4)
    diss = (
        gains["k1"] * pt.z1 @ pt.z1 + gains["k2"] * pt.z2 @ pt.z2 + gains["k3"] * pt.z3 @ pt.z3
        + gam * gains["k4"] * tm.z4 @ tm.z4 + gains["k_psi1"] * tm.z_psi**2
    )
    return float(V), float(diss)


class KnownModelController:
    """Mixin with the state handling shared by AKBSC, UDBSC and DOBSC.

    State ``xc = [u, proj_u_time, *extra]``; subclasses set ``n_extra``, implement
    ``model(t, xc, y, r, truth) -> (a_c, J_c, d_f_c, d_tau_c)`` and, if they have
    extra states (observers), ``extra_derivative(t, xc, y, r, tm, model) -> (n_extra,)``.
    Concrete classes also inherit ``controllers.base.Controller``.
    """

    n_extra = 0

    def _init_common(self, m_nominal, J_nominal, gains, projection, u_min):
        from controllers.gains import resolve_gains
        from uam_pin.errors import ConfigError

        self.gains = resolve_gains(BASELINE_GAINS, gains, self.name)
        m_nominal = float(m_nominal)
        J_nominal = np.asarray(J_nominal, dtype=float)
        if not (np.isfinite(m_nominal) and m_nominal > 0) or J_nominal.shape != (3, 3):
            raise ConfigError(f"{self.name}: need m_nominal > 0 and a (3, 3) J_nominal")
        self.m_nominal = m_nominal
        self.J_nominal = J_nominal
        self.projection = bool(projection)
        self.u_min = 0.05 * m_nominal * GRAVITY if u_min is None else float(u_min)
        self._cache_key = None
        self._cache_val = None

    def x0(self) -> np.ndarray:
        """u(0) = m_nominal g (hover thrust of the nominal mass), extra states 0."""
        xc = np.zeros(2 + self.n_extra)
        xc[0] = self.m_nominal * GRAVITY
        return xc

    def model(self, t, xc, y, r, truth):  # pragma: no cover - abstract
        raise NotImplementedError

    def extra_derivative(self, t, xc, y, r, tm, model) -> np.ndarray:
        return np.zeros(self.n_extra)

    def terms(self, t, xc, y, r, truth=None):
        """(KnownModelTerms, model, xc_dot) at (t, xc, y, r, truth), cached for one call."""
        key = (t, xc.tobytes(), y.p.tobytes(), y.v.tobytes(), y.R.tobytes(), y.omega.tobytes(),
               id(truth))
        if key == self._cache_key:
            return self._cache_val
        model = self.model(t, xc, y, r, truth)
        a_c, J_c, d_f_c, d_tau_c = model
        tm = known_model_law(
            y, r, float(xc[0]), a_c, J_c, d_f_c, d_tau_c, self.gains, self.u_min, self.projection
        )
        xc_dot = np.empty_like(xc)
        xc_dot[0] = tm.u_dot
        xc_dot[1] = 1.0 if tm.u_projected else 0.0
        xc_dot[2:] = self.extra_derivative(t, xc, y, r, tm, model)
        out = (tm, model, xc_dot)
        self._cache_key, self._cache_val = key, out
        return out

    def derivative(self, t, xc, y, r, truth=None) -> np.ndarray:
        return self.terms(t, xc, y, r, truth)[2].copy()

    def output(self, t, xc, y, r, truth=None):
        from uam_pin.types import Command

        return Command(u=float(xc[0]), tau_frd=self.terms(t, xc, y, r, truth)[0].tau.copy())

    def post_step(self, t: float, xc: np.ndarray) -> np.ndarray:
        """Clip u at its floor after a step (projection overshoot of RK4)."""
        if self.projection and xc[0] < self.u_min:
            xc = xc.copy()
            xc[0] = self.u_min
        return xc

    def estimates(self, xc: np.ndarray) -> dict[str, np.ndarray]:
        return {"u": np.array(xc[0]), "proj_u_time": np.array(xc[1])}

    def lyapunov(self, t, xc, y, r, truth) -> float:
        """V of :func:`known_model_lyapunov` (non-increasing when the model is exact)."""
        tm = self.terms(t, xc, y, r, truth if self.needs_truth else None)[0]
        return known_model_lyapunov(tm, truth.J, self.gains)[0]


def mass_and_thrust_rates(
    lam, sigma2, R, RTs, a_hat, u, a_hat_min, a_hat_max, u_min, u_max, projection
):
    """Adaptive mass law and thrust state of ABSC and modified ABSC, projected.

    ``a_hat_dot = -lambda u sigma2^T R e3`` (eq. 5.21 = 5.62, on the estimate) and the
    thrust state ``w = a_hat u`` with ``w_dot = e3^T R^T s`` (eq. 5.15 = 5.64), each
    kept in its interval by ``project_rate``. While the thrust sits at its ceiling
    ``u_max`` the position error no longer tells the mass, so both rates pause
    (conditional integration; never active near hover).

    Returns:
        (a_hat_dot, w_dot, a_projection_acted, u_projection_acted).
    """
    a_dot, act_a = project_rate(
        a_hat, -lam * u * float(sigma2 @ R[:, 2]), a_hat_min, projection, a_hat_max
    )
    d_au, act_u = project_rate(a_hat * u, RTs[2], a_hat * u_min, projection, a_hat * u_max)
    if act_u and u >= u_max:
        a_dot, d_au = 0.0, 0.0
    return a_dot, d_au, act_a, act_u
