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

The two families build on these pieces: ``controllers.adaptive_backstepping`` (ABSC and
modified ABSC: the adaptive state, its guards and object view) and
``controllers.known_model`` (AKBSC, UDBSC, DOBSC: the known-model law and object view).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from controllers.bounds import project_rate
from uam_pin.jit import njit
from uam_pin.model import GRAVITY  # [m/s^2], the plant's
from uam_pin.rotations import (
    W_inv_row3,
    W_inv_row3_dot,
    W_inv_times,
    cross3,
    dot3,
    euler_trig,
    mat_t_vec,
    mat_vec,
)
from uam_pin.types import (
    REF_A,
    REF_J,
    REF_P,
    REF_S,
    REF_V,
    STATE_P,
    STATE_R,
    STATE_V,
)

__all__ = [
    "GRAVITY",
    "E3",
    "P12",
    "TABLE_5_1",
    "FULL_SIMULATOR_GAINS",
    "PositionTerms",
    "backstepping_constants",
    "rotation_of",
    "position_terms",
    "nominal_rates",
    "omega_d_position",
    "yaw_row",
    "yaw_row_dot",
    "omega_d_yaw",
    "omega_d_dot_absc",
    "omega_d_dot_modified",
    "cross_term_z3",
    "mass_and_thrust_rates",
    "inertia_box",
]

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
# Rows (the 3-tuple algebra is uam_pin.rotations': vec3, mat_vec, mat_t_vec, ...)


@njit(cache=True)
def rotation_of(y):
    """R_b^n of a state row, row-major 9-tuple."""
    i = STATE_R
    return (y[i], y[i + 1], y[i + 2], y[i + 3], y[i + 4], y[i + 5], y[i + 6], y[i + 7],
            y[i + 8])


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
    """m(eta) = e3^T W^-1(eta), 3-tuple: ``psi_dot = m . omega`` (eqs. 2.4, 5.37;
    ``uam_pin.rotations.W_inv_row3``)."""
    return W_inv_row3(euler_trig(phi, theta))


@njit(cache=True)
def yaw_row_dot(phi, theta, omega):
    """d/dt m(eta) along eta_dot = W^-1 omega, 3-tuple (the e3^T d(W^-1)/dt of eq. 5.74;
    ``uam_pin.rotations.W_inv_row3_dot``)."""
    w = euler_trig(phi, theta)
    return W_inv_row3_dot(w, W_inv_times(w, omega))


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
# Projections of the adaptive and internal states (project_rate: controllers.bounds)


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
