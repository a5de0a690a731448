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

Kernels. Every formula here is a compiled scalar function (``uam_pin.jit.njit``) on
scalars and tuples, which the per-vehicle ``_law`` of each design calls (KERNEL RULES
of issue 12: ``x * x`` for squares, sums in index order, no NumPy on arrays, so that
the compiled and the Python code agree bitwise). Conventions of the arguments:

- ``y``, ``ref``, ``tr``: one row of the batch arrays (``uam_pin.types``: STATE_*,
  REF_*, TRUTH_*), read by index;
- ``R``: R_b^n as a row-major 9-tuple (:func:`rotation_of`); vectors: 3-sequences
  (tuples, or row views); results are tuples.

The known-model law of the baselines (:func:`known_model_law`) and their parameter-row
head (``KM_*``) and object view (:class:`KnownModelController`) live here too.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from controllers.base import KernelController
from uam_pin.jit import njit
from uam_pin.rotations import cross3, dot3, wrap
from uam_pin.types import (
    REF_A,
    REF_J,
    REF_P,
    REF_PSI,
    REF_PSI_DDOT,
    REF_PSI_DOT,
    REF_S,
    REF_V,
    STATE_ETA,
    STATE_OMEGA,
    STATE_P,
    STATE_R,
    STATE_V,
    TRUTH_J,
    truth_row,
)

__all__ = [
    "GRAVITY",
    "E3",
    "P12",
    "TABLE_5_1",
    "FULL_SIMULATOR_GAINS",
    "BASELINE_GAINS",
    "PositionTerms",
    "KnownModelTerms",
    "KnownModelController",
    "backstepping_constants",
    "rotation_of",
    "vec3",
    "mat_vec",
    "mat_t_vec",
    "position_terms",
    "nominal_rates",
    "omega_d_position",
    "yaw_row",
    "yaw_row_dot",
    "omega_d_yaw",
    "omega_d_dot_absc",
    "omega_d_dot_modified",
    "cross_term_z3",
    "project_rate",
    "project_box3",
    "project_interval",
    "mass_and_thrust_rates",
    "inertia_box",
    "known_model_law",
    "known_model_lyapunov",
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
    """Backstepping errors of Sec. 5.2, all (3,) NED (the object view of the kernel's tuple)."""

    z1: np.ndarray  #: position error [m]
    z2: np.ndarray  #: [m/s]
    z3: np.ndarray  #: [m/s^2]  (eq. 5.7)
    sigma1: np.ndarray  #: eq. 5.12
    sigma2: np.ndarray  #: eq. 5.13
    s: np.ndarray  #: sigma1 + k_df sigma2

    @classmethod
    def of(cls, terms) -> PositionTerms:
        """From the first six 3-tuples a ``_law`` returns."""
        return cls(*(np.array(x) for x in terms[:6]))


# ---------------------------------------------------------------------------------
# Rows, tuples and rotations


@njit(cache=True)
def rotation_of(y):
    """R_b^n of a state row, row-major 9-tuple."""
    i = STATE_R
    return (y[i], y[i + 1], y[i + 2], y[i + 3], y[i + 4], y[i + 5], y[i + 6], y[i + 7],
            y[i + 8])


@njit(cache=True)
def vec3(row, i):
    """``(row[i], row[i + 1], row[i + 2])``."""
    return (row[i], row[i + 1], row[i + 2])


@njit(cache=True)
def mat_vec(R, x):
    """``R x`` of a row-major 9-sequence and a 3-sequence (tuple, index-order sums)."""
    return (R[0] * x[0] + R[1] * x[1] + R[2] * x[2],
            R[3] * x[0] + R[4] * x[1] + R[5] * x[2],
            R[6] * x[0] + R[7] * x[1] + R[8] * x[2])


@njit(cache=True)
def mat_t_vec(R, x):
    """``R^T x`` of a row-major 9-sequence and a 3-sequence (tuple, index-order sums)."""
    return (R[0] * x[0] + R[3] * x[1] + R[6] * x[2],
            R[1] * x[0] + R[4] * x[1] + R[7] * x[2],
            R[2] * x[0] + R[5] * x[1] + R[8] * x[2])


# ---------------------------------------------------------------------------------
# The translational backstepping (eqs. 5.2-5.15)


@njit(cache=True)
def backstepping_constants(k1, k2, k3, k_df):
    """(c1, c2, c3, k_bar) of eqs. 5.12 and Sec. 5.4 (k_bar = the "k" after eq. 5.57)."""
    c1 = k1 * (k1 * k1 - 1.0) - k1 - k2
    c2 = 2.0 - k2 * (k1 + k2) - k1 * k1
    c3 = k1 + k2 + k3
    k12 = k1 + k2
    k_bar = k1 * k2 + k2 * k3 + k3 * k1 + 2.0 + k_df * (1.0 + k12 * k12)
    return c1, c2, c3, k_bar


@njit(cache=True)
def _position_axis(e, ev, g_e3, au_Re3, d_f_hat, a_d, j_d, k1, k2, k_df, c1, c2, c3):
    """One axis of :func:`position_terms`: e = p - p_d, ev = v - v_d (eqs. 5.2-5.13)."""
    z1 = e
    z2 = ev + k1 * z1
    z3 = g_e3 - au_Re3 + d_f_hat - a_d + (1.0 - k1 * k1) * z1 + (k1 + k2) * z2  # eq. 5.7
    sigma1 = c1 * z1 + c2 * z2 + c3 * z3 - j_d  # eq. 5.12
    sigma2 = z2 + (k1 + k2) * z3  # eq. 5.13
    return z1, z2, z3, sigma1, sigma2, sigma1 + k_df * sigma2


@njit(cache=True)
def position_terms(y, ref, R, au, d_f_hat, k1, k2, k3, k_df):
    """(z1, z2, z3, sigma1, sigma2, s), six 3-tuples NED (eqs. 5.2-5.13).

    Args:
        y, ref: state and reference rows (p, v of y; p, v, a, j of ref).
        R: R_b^n 9-tuple; au: a_hat u [m/s^2] (mass admittance estimate x thrust);
        d_f_hat: 3-sequence [m/s^2].
        k1, k2, k3, k_df: gains (k_df = 0 for designs without disturbance adaptation).
    """
    c1, c2, c3, _ = backstepping_constants(k1, k2, k3, k_df)
    ax = _position_axis(y[STATE_P] - ref[REF_P], y[STATE_V] - ref[REF_V], 0.0, au * R[2],
                        d_f_hat[0], ref[REF_A], ref[REF_J], k1, k2, k_df, c1, c2, c3)
    ay = _position_axis(y[STATE_P + 1] - ref[REF_P + 1], y[STATE_V + 1] - ref[REF_V + 1], 0.0,
                        au * R[5], d_f_hat[1], ref[REF_A + 1], ref[REF_J + 1], k1, k2, k_df,
                        c1, c2, c3)
    az = _position_axis(y[STATE_P + 2] - ref[REF_P + 2], y[STATE_V + 2] - ref[REF_V + 2],
                        GRAVITY, au * R[8], d_f_hat[2], ref[REF_A + 2], ref[REF_J + 2], k1, k2,
                        k_df, c1, c2, c3)
    return ((ax[0], ay[0], az[0]), (ax[1], ay[1], az[1]), (ax[2], ay[2], az[2]),
            (ax[3], ay[3], az[3]), (ax[4], ay[4], az[4]), (ax[5], ay[5], az[5]))


@njit(cache=True)
def _rates_axis(z1, z2, z3, Re3, RSe3, d_f_hat_dot, j_d, snap_d, au, d_au, k1, k2, k_df, c1, c2,
                c3):
    """One axis of :func:`nominal_rates` (eqs. 5.4, 5.8, 5.9 without the unknowns)."""
    z1_dot = -k1 * z1 + z2  # eq. 5.4
    z2n_dot = z3 - z1 - k2 * z2  # eq. 5.8 without the unknowns
    z3n_dot = (-d_au * Re3 - au * RSe3 + d_f_hat_dot - j_d + (1.0 - k1 * k1) * z1_dot
               + (k1 + k2) * z2n_dot)  # eq. 5.9 without the unknowns
    sigma1_bar = c1 * z1_dot + c2 * z2n_dot + c3 * z3n_dot - snap_d
    sigma2_bar = z2n_dot + (k1 + k2) * z3n_dot
    return sigma1_bar + k_df * sigma2_bar


@njit(cache=True)
def nominal_rates(z1, z2, z3, R, omega, au, d_au, d_f_hat_dot, ref, k1, k2, k3, k_df):
    """s_bar: the known part of ds/dt (sigma_bar_1 + k_df sigma_bar_2, eqs. 5.49, 5.52 corrected).

    Args:
        z1, z2, z3: position terms; R: 9-tuple; omega: body rate [rad/s] FRD.
        au: a_hat u; d_au: d/dt (a_hat u) [N/kg/s] (= e3^T R^T s under the thrust law 5.15).
        d_f_hat_dot: 3-sequence, rate of the disturbance estimate [m/s^3].
        ref: reference row (jerk and snap).

    Returns:
        3-tuple s_bar with ``ds/dt = s_bar + k_bar (-a_tilde u R e3 + d_f_tilde)``.
    """
    c1, c2, c3, _ = backstepping_constants(k1, k2, k3, k_df)
    RSe3 = mat_vec(R, (omega[1], -omega[0], 0.0))  # R S(omega) e3 = R (omega x e3)
    return (
        _rates_axis(z1[0], z2[0], z3[0], R[2], RSe3[0], d_f_hat_dot[0], ref[REF_J],
                    ref[REF_S], au, d_au, k1, k2, k_df, c1, c2, c3),
        _rates_axis(z1[1], z2[1], z3[1], R[5], RSe3[1], d_f_hat_dot[1], ref[REF_J + 1],
                    ref[REF_S + 1], au, d_au, k1, k2, k_df, c1, c2, c3),
        _rates_axis(z1[2], z2[2], z3[2], R[8], RSe3[2], d_f_hat_dot[2], ref[REF_J + 2],
                    ref[REF_S + 2], au, d_au, k1, k2, k_df, c1, c2, c3),
    )


# ---------------------------------------------------------------------------------
# The angular-velocity command omega_d (eqs. 5.17-5.19, 5.37-5.38) and its rate


@njit(cache=True)
def omega_d_position(R, au, s):
    """(omega_d1, omega_d2) [rad/s] of eqs. 5.18, 5.19: ``a_hat u S(e3) omega_d = -P R^T s``."""
    w = mat_t_vec(R, s)
    return -(w[1] / au), w[0] / au


@njit(cache=True)
def yaw_row(phi, theta):
    """m(eta) = e3^T W^-1(eta), 3-tuple: ``psi_dot = m . omega`` (eq. 2.4)."""
    ct = math.cos(theta)
    return (0.0, math.sin(phi) / ct, math.cos(phi) / ct)


@njit(cache=True)
def yaw_row_dot(phi, theta, omega):
    """d/dt m(eta) along eta_dot = W^-1 omega, 3-tuple (the e3^T d(W^-1)/dt of eq. 5.74)."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    phi_dot = omega[0] + (sf * omega[1] + cf * omega[2]) * st / ct
    theta_dot = cf * omega[1] - sf * omega[2]
    return (0.0, (cf * phi_dot * ct + sf * st * theta_dot) / (ct * ct),
            (-sf * phi_dot * ct + cf * st * theta_dot) / (ct * ct))


@njit(cache=True)
def omega_d_yaw(m, target, omega_d2):
    """omega_d3 from ``m . omega_d = target`` (eqs. 5.38, 5.75, omega_d2-term sign fixed).

    ``omega_d3 = (c_theta / c_phi) (target - (s_phi / c_theta) omega_d2)``.
    """
    return (target - m[1] * omega_d2) / m[2]


@njit(cache=True)
def omega_d_dot_absc(R, omega, phi, theta, au, d_au, s, s_dot, omega_d, psi_d_dot, psi_d_ddot,
                     k_psi1):
    """Algebraic time derivative of the omega_d of eqs. 5.18, 5.19, 5.38 (eqs. 5.45-5.55 corrected).

    Differentiating ``a_hat u S(e3) omega_d = -P R^T s`` gives
    ``d_au S(e3) omega_d + a_hat u S(e3) omega_d_dot = P S(omega) R^T s - P R^T s_dot``, and
    differentiating ``m omega_d = -k_psi1 z_psi + psi_d_dot`` gives omega_d_dot3.

    Args:
        R, omega, (phi, theta): attitude (9-tuple, rate [rad/s] FRD, ZYX roll and pitch).
        au, d_au: a_hat u and its rate. s: 3-sequence.
        s_dot: ds/dt. The known-parameter designs pass ``s_bar`` (exact when the model
            is exact); ABSC's ``lyapunov_terms`` passes ``s_bar + k_bar delta`` from the
            truth (eq. 5.55) to get the exact derivative of ABSC's omega_d.
        omega_d: 3-sequence; psi_d_dot, psi_d_ddot: yaw reference rates; k_psi1: gain.

    Returns:
        3-tuple omega_d_dot [rad/s^2] FRD.
    """
    c = cross3(omega, mat_t_vec(R, s))  # S(omega) R^T s
    RTs_dot = mat_t_vec(R, s_dot)
    rhs0 = (-d_au * -omega_d[1] + c[0] - RTs_dot[0]) / au
    rhs1 = (-d_au * omega_d[0] + c[1] - RTs_dot[1]) / au
    wd1, wd2 = rhs1, -rhs0
    m = yaw_row(phi, theta)
    m_dot = yaw_row_dot(phi, theta, omega)
    z_psi_dot = dot3(m, omega) - psi_d_dot
    target_dot = -k_psi1 * z_psi_dot + psi_d_ddot
    return wd1, wd2, (target_dot - dot3(m_dot, omega_d) - m[1] * wd2) / m[2]


@njit(cache=True)
def omega_d_dot_modified(z3, s, R, omega, phi, theta, au, s_bar, z_omega, z_psi1, z_psi2,
                         k_omega, k_df, k_bar, k_psi1, k_psi2, psi_d_ddot, D_psi):
    """omega_d_dot of the modified design, eqs. 5.66-5.68 and 5.75 (corrected), 3-tuple.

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
    RTs = mat_t_vec(R, s)
    RTz3 = mat_t_vec(R, z3)
    RTs_bar = mat_t_vec(R, s_bar)
    c = cross3(omega, RTs)  # S(omega) R^T s = -S(omega)^T R^T s
    kz = 1.0 + k_df * k_bar
    q0 = k_omega * z_omega[0] + kz * RTz3[0] - RTs[2] * omega[1] - c[0] + RTs_bar[0]
    q1 = k_omega * z_omega[1] + kz * RTz3[1] - RTs[2] * -omega[0] - c[1] + RTs_bar[1]
    wd1, wd2 = -q1 / au, q0 / au
    m = yaw_row(phi, theta)
    m_dot = yaw_row_dot(phi, theta, omega)
    rhs_psi = (-(1.0 - k_psi1 * k_psi1 * D_psi) * z_psi1 - (k_psi1 * D_psi + k_psi2) * z_psi2
               - dot3(m_dot, omega) + psi_d_ddot)
    return wd1, wd2, (rhs_psi - m[1] * wd2) / m[2]


@njit(cache=True)
def cross_term_z3(R, au, z3):
    """``a_hat u S(e3)^T R^T z3`` (3-tuple), the coupling the torque must cancel (eqs. 5.30, 5.41).

    The print has ``R^T S^T(e3)``; the derivation ``z3^T a_hat u R S(e3) z4`` gives
    ``S(e3)^T R^T``. ``S(e3)^T x = (x2, -x1, 0)``.
    """
    w = mat_t_vec(R, z3)
    return au * w[1], au * -w[0], 0.0


# ---------------------------------------------------------------------------------
# Projections of the adaptive and internal states


@njit(cache=True)
def project_rate(value, rate, lower, upper, enabled):
    """Projection keeping a scalar state in ``[lower, upper]`` (a_hat > 0, u > 0, boxes).

    Returns ``(rate', acted)`` with ``rate' = 0`` when the state is at (or beyond) a
    bound and the rate points outwards, else the rate unchanged. For an estimate
    whose true value lies inside the bounds this never increases a Lyapunov
    function with the term ``(true - value)^2 / (2 gain)`` (standard projection
    argument: the removed term has the sign of ``-(true - value) * rate <= 0``).
    A box ``|value| <= b`` is ``lower = -b, upper = b``; a floor is ``upper = inf``.
    """
    if enabled and ((value <= lower and rate < 0.0) or (value >= upper and rate > 0.0)):
        return 0.0, True
    return rate, False


@njit(cache=True)
def project_box3(value, rate, bound, enabled):
    """:func:`project_rate` per component in the box ``|value_i| <= bound``: (3-tuple, acted)."""
    r0, a0 = project_rate(value[0], rate[0], -bound, bound, enabled)
    r1, a1 = project_rate(value[1], rate[1], -bound, bound, enabled)
    r2, a2 = project_rate(value[2], rate[2], -bound, bound, enabled)
    return (r0, r1, r2), a0 or a1 or a2


def project_interval(value, rate, lower, upper, enabled: bool) -> tuple[np.ndarray, bool]:
    """:func:`project_rate` per component of arrays (the inertia box): ``(rate', acted)``."""
    out = np.array(rate, dtype=float)
    acted = False
    for i in range(out.shape[0]):
        out[i], a = project_rate(float(value[i]), float(out[i]), float(lower[i]),
                                 float(upper[i]), bool(enabled))
        acted = acted or a
    return out, acted


@njit(cache=True)
def mass_and_thrust_rates(lam, sigma2, Re3, RTs2, a_hat, u, a_hat_min, a_hat_max, u_min, u_max,
                          projection):
    """Adaptive mass law and thrust state of ABSC and modified ABSC, projected.

    ``a_hat_dot = -lambda u sigma2^T R e3`` (eq. 5.21 = 5.62, on the estimate) and the
    thrust state ``w = a_hat u`` with ``w_dot = e3^T R^T s`` (eq. 5.15 = 5.64; RTs2 is
    that third component), each kept in its interval by ``project_rate``. While the
    thrust sits at its ceiling ``u_max`` the position error no longer tells the mass,
    so both rates pause (conditional integration; never active near hover).

    Returns:
        (a_hat_dot, w_dot, a_projection_acted, u_projection_acted).
    """
    a_dot, act_a = project_rate(a_hat, -lam * u * dot3(sigma2, Re3), a_hat_min, a_hat_max,
                                projection)
    d_au, act_u = project_rate(a_hat * u, RTs2, a_hat * u_min, a_hat * u_max, projection)
    if act_u and u >= u_max:
        a_dot, d_au = 0.0, 0.0
    return a_dot, d_au, act_a, act_u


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


# ---------------------------------------------------------------------------------
# Known-model backstepping: the common law of the baselines of Sec. 5.6

#: Gains of the known-model baselines: the Table 5.1 values of the same names
#: (Sec. 5.6: "similar controller gains for each approach").
BASELINE_GAINS: dict[str, object] = {
    **{k: TABLE_5_1[k] for k in ("k1", "k2", "k3", "k_psi1")},
    "k4": np.full(3, TABLE_5_1["k4"]),  # diag (3,); a scalar override broadcasts
    "gamma4": 1.0,  # Lyapunov weight of z4 (1 = thesis), see controllers/absc.py
}

#: Parameter-row head of the baselines (``KnownModelController.params``), float64:
#: k1 0, k2 1, k3 2, k4 3:6 (diag), k_psi1 6, gamma4 7, u_min [N] 8, projection 9 (0/1),
#: m_nominal [kg] 10, J_nominal 11:20 (row-major [kg m^2]). Each design appends its own
#: columns from ``KM_SIZE`` on.
KM_K1, KM_K2, KM_K3, KM_K4, KM_K_PSI1, KM_GAMMA4 = 0, 1, 2, 3, 6, 7
KM_U_MIN, KM_PROJECTION, KM_M_NOMINAL, KM_J_NOMINAL, KM_SIZE = 8, 9, 10, 11, 20


class KnownModelTerms(NamedTuple):
    """Intermediate quantities of :func:`known_model_law` (object view, arrays)."""

    pt: PositionTerms
    z_psi: float
    m: np.ndarray
    omega_d: np.ndarray
    omega_d_dot: np.ndarray
    z4: np.ndarray
    u_dot: float
    u_projected: bool
    tau: np.ndarray

    @classmethod
    def of(cls, tm) -> KnownModelTerms:
        """From the tuple :func:`known_model_law` returns."""
        return cls(PositionTerms.of(tm), float(tm[6]), np.array(tm[7]), np.array(tm[8]),
                   np.array(tm[9]), np.array(tm[10]), float(tm[11]), bool(tm[12]),
                   np.array(tm[13]))


@njit(cache=True)
def known_model_law(y, ref, u, a_c, J_c, d_f_c, d_tau_c, k1, k2, k3, k4, k_psi1, gamma4, u_min,
                    projection):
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
        y, ref: state and reference rows; u: thrust state [N].
        a_c: model mass admittance [1/kg]; J_c: 9-sequence [kg m^2]; d_f_c: 3-sequence
            [m/s^2] NED; d_tau_c: 3-sequence [N m] FRD.
        k1, k2, k3, k4 (3-sequence), k_psi1, gamma4: gains.
        u_min, projection: the u > 0 guard (see ``project_rate``).

    Returns:
        (z1, z2, z3, sigma1, sigma2, s, z_psi, m, omega_d, omega_d_dot, z4, u_dot,
        u_projected, tau), the 3-vectors as tuples.
    """
    R = rotation_of(y)
    omega = vec3(y, STATE_OMEGA)
    au = a_c * u
    z1, z2, z3, sigma1, sigma2, s = position_terms(y, ref, R, au, d_f_c, k1, k2, k3, 0.0)
    Re3 = (R[2], R[5], R[8])
    u_dot, acted = project_rate(u, dot3(Re3, s) / a_c, u_min, math.inf, projection)
    d_au = a_c * u_dot
    wd1, wd2 = omega_d_position(R, au, s)
    phi, theta, psi = y[STATE_ETA], y[STATE_ETA + 1], y[STATE_ETA + 2]
    m = yaw_row(phi, theta)
    z_psi = wrap(psi - ref[REF_PSI])
    omega_d = (wd1, wd2, omega_d_yaw(m, -k_psi1 * z_psi + ref[REF_PSI_DOT], wd2))
    s_bar = nominal_rates(z1, z2, z3, R, omega, au, d_au, (0.0, 0.0, 0.0), ref, k1, k2, k3, 0.0)
    omega_d_dot = omega_d_dot_absc(R, omega, phi, theta, au, d_au, s, s_bar, omega_d,
                                   ref[REF_PSI_DOT], ref[REF_PSI_DDOT], k_psi1)
    z4 = (omega[0] - omega_d[0], omega[1] - omega_d[1], omega[2] - omega_d[2])
    cz = cross_term_z3(R, au, z3)
    gyro = cross3(omega, mat_vec(J_c, omega))
    J_wdd = mat_vec(J_c, omega_d_dot)
    tau = (
        -(z_psi * m[0] + cz[0]) / gamma4 - k4[0] * z4[0] + gyro[0] + J_wdd[0] - d_tau_c[0],
        -(z_psi * m[1] + cz[1]) / gamma4 - k4[1] * z4[1] + gyro[1] + J_wdd[1] - d_tau_c[1],
        -(z_psi * m[2] + cz[2]) / gamma4 - k4[2] * z4[2] + gyro[2] + J_wdd[2] - d_tau_c[2],
    )
    return (z1, z2, z3, sigma1, sigma2, s, z_psi, m, omega_d, omega_d_dot, z4, u_dot, acted,
            tau)


@njit(cache=True)
def known_model_lyapunov(tm, J, k1, k2, k3, k4, k_psi1, gamma4):
    """(V, dissipation) of :func:`known_model_law`'s terms ``tm`` with the true J (9-sequence)."""
    z1, z2, z3, z_psi, z4 = tm[0], tm[1], tm[2], tm[6], tm[10]
    zz1, zz2, zz3 = dot3(z1, z1), dot3(z2, z2), dot3(z3, z3)
    V = 0.5 * (zz1 + zz2 + zz3 + z_psi * z_psi) + 0.5 * gamma4 * dot3(z4, mat_vec(J, z4))
    diss = (k1 * zz1 + k2 * zz2 + k3 * zz3
            + gamma4 * (k4[0] * z4[0] * z4[0] + k4[1] * z4[1] * z4[1] + k4[2] * z4[2] * z4[2])
            + k_psi1 * z_psi * z_psi)
    return V, diss


@njit(cache=True)
def known_model_step(xc, y, ref, p, a_c, J_c, d_f_c, d_tau_c, cmd, xcd):
    """The baselines' common step: :func:`known_model_law` with the ``KM_*`` gains of ``p``.

    Writes ``cmd = [u, tau]`` and ``xcd[0:2] = [u_dot, projection acted (0/1)]`` (the state
    head ``xc = [u, proj_u_time, ...]``) and returns the law's terms.
    """
    tm = known_model_law(y, ref, xc[0], a_c, J_c, d_f_c, d_tau_c, p[KM_K1], p[KM_K2], p[KM_K3],
                         vec3(p, KM_K4), p[KM_K_PSI1], p[KM_GAMMA4], p[KM_U_MIN],
                         p[KM_PROJECTION] != 0.0)
    tau = tm[13]
    cmd[0] = xc[0]
    cmd[1], cmd[2], cmd[3] = tau[0], tau[1], tau[2]
    xcd[0] = tm[11]
    xcd[1] = 1.0 if tm[12] else 0.0
    return tm


@njit(cache=True)
def known_model_lyapunov_of(tm, tr, p):
    """(V, dissipation) of :func:`known_model_lyapunov`: ``KM_*`` gains of p, J of the truth."""
    return known_model_lyapunov(tm, tr[TRUTH_J:TRUTH_J + 9], p[KM_K1], p[KM_K2], p[KM_K3],
                                vec3(p, KM_K4), p[KM_K_PSI1], p[KM_GAMMA4])


@njit(cache=True)
def known_model_project(xc, p):
    """Clip u at its floor after a step (projection overshoot of RK4), in place."""
    if p[KM_PROJECTION] != 0.0 and xc[0] < p[KM_U_MIN]:
        xc[0] = p[KM_U_MIN]


class KnownModelController(KernelController):
    """Object view shared by AKBSC, UDBSC and DOBSC over their batch kernels.

    State ``xc = [u, proj_u_time, *extra]``; parameter row ``[KM_* head, *design]``.
    Subclasses set ``n_extra`` (or an instance attribute), ``_law_kernel`` (the module's
    per-vehicle ``_law``), ``_model_kernel`` (its ``_model(xc, tr, p) -> (a_c, J_c,
    d_f_c, d_tau_c)``), ``BATCH_LAW`` and ``_design_params()`` (the columns after the head).
    """

    n_extra = 0
    BATCH_LAW = None
    _law_kernel: Callable
    _model_kernel: Callable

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

    def batch_law(self):
        return self.BATCH_LAW

    def params(self) -> np.ndarray:
        """The parameter row: the ``KM_*`` head, then the design's columns (module docstring)."""
        g = self.gains
        return np.concatenate((
            [g["k1"], g["k2"], g["k3"]], np.reshape(g["k4"], 3),
            [g["k_psi1"], g["gamma4"], self.u_min, float(self.projection), self.m_nominal],
            self.J_nominal.reshape(9), self._design_params(),
        )).astype(float)

    def _design_params(self) -> list[float]:
        return []

    def x0(self) -> np.ndarray:
        """u(0) = m_nominal g (hover thrust of the nominal mass), extra states 0."""
        xc = np.zeros(2 + self.n_extra)
        xc[0] = self.m_nominal * GRAVITY
        return xc

    def _check_truth(self, truth) -> None:
        """Subclasses that read the truth raise InputError here when it is missing."""

    def evaluate(self, t, xc, y, r, truth=None):
        if self.needs_truth:
            self._check_truth(truth)
        return super().evaluate(t, xc, y, r, truth)

    def terms(self, t, xc, y, r, truth=None):
        """(KnownModelTerms, model, xc_dot) at (t, xc, y, r, truth): the law's own terms."""
        if self.needs_truth:
            self._check_truth(truth)
        XC, Y, REF, TR, P = self._rows(xc, y, r, truth)
        cmd, xcd = np.empty(4), np.empty(XC.shape[1])
        tm = self._law_kernel(float(t), XC[0], Y[0], REF[0], TR[0], P[0], cmd, xcd)
        return KnownModelTerms.of(tm), self._model_of(XC[0], TR[0], P[0]), xcd

    def model(self, t, xc, y, r, truth):
        """(a_c [1/kg], J_c (3, 3), d_f_c (3,), d_tau_c (3,)): the model the law uses."""
        if self.needs_truth:
            self._check_truth(truth)
        XC = np.ascontiguousarray(xc, dtype=float)
        return self._model_of(XC, truth_row(truth), self.params())

    def _model_of(self, xc, tr, p):
        a_c, J_c, d_f_c, d_tau_c = self._model_kernel(xc, tr, p)
        return float(a_c), np.array(J_c).reshape(3, 3), np.array(d_f_c), np.array(d_tau_c)

    def estimates(self, xc: np.ndarray) -> dict[str, np.ndarray]:
        """u and proj_u_time of ``xc`` (n_xc,) or a history (N, n_xc) (same leading axes)."""
        xc = np.asarray(xc, dtype=float)
        return {"u": xc[..., 0].copy(), "proj_u_time": xc[..., 1].copy()}
