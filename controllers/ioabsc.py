"""IOABSC: inner-outer loop adaptive backstepping control of the UAM-V (thesis Ch. 4).

Model (eq. 4.3, NED/FRD; assumption 1: a = 1/m, J, d_f, d_tau unknown constants)::

    p_dot = v,   v_dot = g e3 - a F + d_f,   F = u R e3,
    eta_dot = W(eta)^-1 omega,   J omega_dot = -S(omega) J omega + tau + d_tau.

The controller is decentralized: it reads only the vehicle state (``VehicleState``)
and the reference, never the arm state and never the truth.

Outer loop (Sec. 4.2.2), re-derived from V_2 of eq. 4.11::

    z1 = p - p_d,   z2 = v - v_d + k1 z1                               (4.5, 4.7)
    F  = (g e3 + d_f_hat - a_d + (1 - k1^2) z1 + (k1 + k2) z2) / a_hat   (4.16)
    a_hat_dot   = -lambda z2' F                                        (4.14, corrected)
    d_f_hat_dot =  k_df z2                                             (4.14, corrected)
    V_2 = |z1|^2/2 + |z2|^2/2 + |d_f - d_f_hat|^2/(2 k_df) + (a - a_hat)^2/(2 lambda)
    V_2_dot = -k1 |z1|^2 - k2 |z2|^2   (with a perfect inner loop: F applied as computed)

(The thesis prints 4.14 on the errors a_tilde, d_f_tilde; with a_tilde = a - a_hat the
laws above are the estimate laws, see docs/errata/ch4.md.) F maps to the thrust and the
roll/pitch commands by eq. 4.4 with the reference yaw psi_d (default: the measured yaw,
see below)::

    u = |F|,  phi_d = arcsin((s_psi F1 - c_psi F2)/u),  theta_d = atan2(c_psi F1 + s_psi F2, F3).

Inner loop (Sec. 4.3), re-derived from V_omega,2 of eq. 4.39::

    z_eta = eta - eta_d,   z_omega = omega - W (eta_d_dot - k_eta z_eta)          (4.31, 4.32)
    omega_bar_d = W_dot (eta_d_dot - k_eta z_eta) + W (eta_d_ddot + k_eta^2 z_eta)
                  - k_eta z_omega                                                  (4.35)
    Y = Phi(omega) + Psi(omega_bar_d)     (3, 6), regressors of eq. 4.36
    tau = -k_omega z_omega - W^-T z_eta + Y J_v_hat - d_tau_hat                    (4.41)
    J_v_hat_dot   = -Gamma Y' z_omega                                  (4.43, corrected)
    d_tau_hat_dot =  Upsilon z_omega                                   (4.43, corrected)
    V_omega,2 = |z_eta|^2/2 + z_omega' J z_omega/2 + J_v_tilde' Gamma^-1 J_v_tilde/2
                + d_tau_tilde' Upsilon^-1 d_tau_tilde/2
    V_omega,2_dot = -k_eta |z_eta|^2 - k_omega |z_omega|^2   (exact eta_d derivatives)

The yaw error is wrapped to [-pi, pi) (``uam_pin.rotations.wrap``).
J_v = [Jxx, Jyy, Jzz, Jxy, Jyz, Jzx] (eq. 4.36).

Attitude-command derivatives (Sec. 4.3: "numerical derivatives ... low-pass filter").
phi_d and theta_d are algebraic functions of the state; their derivatives are taken
with the explicit second-order low-pass differentiator of ``controllers.filters``
(bandwidth ``filter_bandwidth`` = 50 rad/s, damping 1), whose state is part of xc.
By default the inner loop tracks the *filtered* command (value x1, rate x2,
acceleration x2_dot), a triple of exact derivatives of each other, so Theorem 4.3.1
holds exactly with respect to it (``lyapunov_inner`` is non-increasing along the
full closed loop); the price is the filter lag (~ 2 zeta / omega_n = 40 ms) between
the outer loop's command and the inner loop's reference. With
``raw_attitude_error=True`` z_eta uses the raw command and only the derivatives are
filtered (a closer reading of the thesis; V_omega,2 then is not exactly monotone).
``differentiator="observer"`` replaces the filter by the third-order observer of
``controllers.observer_differentiator`` (same bandwidth option, no damping or limits):
its value and rate errors are O((f/omega)^3) instead of O(f/omega), which removes the
lag floor (on the thesis figure-8 with exact parameters: 1.2e-2 m with the low-pass
filter, below 1e-4 m with the observer; tests/controllers/test_ioabsc_tracking.py);
its triple is not an exact derivative chain, so V_omega,2 is then only nearly monotone.
psi_d and its derivatives come analytically from the reference. The option
``attitude_reference=f`` (``f(t) -> (eta_d, eta_d_dot, eta_d_ddot)``) replaces the
whole attitude reference by an analytic one (inner-loop test of Theorem 4.3.1).

Guard a_hat > 0 (projection, ``projection=True``): the law a_hat_dot is set to zero when
a_hat <= a_min and a_hat_dot < 0 (the standard parameter projection; it keeps
V_2_dot <= -k1|z1|^2 - k2|z2|^2 as long as the true a >= a_min), and ``post_step`` clamps
a_hat >= a_min against integration overshoot. Every step at which the projection is
active is counted in the last entry of xc (``estimates()["projection_count"]``). Default
a_min = 1/(10 m_nominal) (a mass estimate at most ten times the nominal).
``projection=False`` switches all projections off.

Robustness for a real (saturating) vehicle, beyond the thesis. ``thesis_exact=True``
switches all of it off (the laws above, exactly as derived); the defaults keep it on,
because the Sec. 4.4 start (3 m and 2.36 rad of yaw from the reference) asks a vehicle
with 2.1 thrust-to-weight and ~0.3 N m of yaw torque for 50 N m, and the pure law then
diverges on the Pinocchio simulator (the rotors saturate, a_hat winds down to a_min).
None of the options acts near the reference; set one to None to disable it:

- saturated errors (``z1_max`` = 1 m, ``z_eta_max`` = 0.5 rad): with
  ``s = c tanh(z/c)`` (componentwise) and ``D = ds/dz``, the backstepping is redone on
  ``V_1 = sum c^2 log cosh(z1/c)`` (gradient s1) instead of |z1|^2/2::

      z2 = v - v_d + k1 s1,
      F  = (g e3 + d_f_hat - a_d + k1 D1 (v - v_d) + s1 + k2 z2) / a_hat,
      V_2_dot = -k1 |s1|^2 - k2 |z2|^2      (same adaptive laws),

  and likewise in the inner loop with s_eta = c tanh(z_eta/c)::

      z_omega = omega - W (eta_d_dot - k_eta s_eta),
      omega_bar_d = W_dot (eta_d_dot - k_eta s_eta) + W eta_d_ddot
                    + k_eta^2 W D_eta s_eta - k_eta W D_eta W^-1 z_omega,
      tau = -k_omega z_omega - W^-T s_eta + Y J_v_hat - d_tau_hat,
      V_omega,2_dot = -k_eta |s_eta|^2 - k_omega |z_omega|^2.

  For small errors (D = I, s = z) these are eqs. 4.16 and 4.35/4.41 exactly; the commanded
  approach speed is bounded by ~k1 z1_max and the attitude-rate command by ~k_eta z_eta_max.
  ``lyapunov_outer`` / ``lyapunov_inner`` return these V (tests:
  ``test_saturated_outer_loop_V2_nonincreasing``, ``test_saturated_inner_loop_V_omega2_...``);
- eq. 4.4 with the *measured* yaw (``yaw_in_eq44="measured"``, thesis: ``"desired"``): the
  commanded roll/pitch then realize the direction of F whatever the yaw error; with the
  desired yaw a slow yaw transient tilts the thrust the wrong way (135 deg off at the
  Sec. 4.4 start). Identical once psi = psi_d;
- box projection of the disturbance estimates, |d_f_hat_i| <= ``d_f_max`` (5 m/s^2) and
  |d_tau_hat_i| <= ``d_tau_max`` (2 N m), and a_hat <= ``a_max`` (10/m_nominal): the same
  projection as for a_min (law zeroed when it pushes outward at the bound, clamp after the
  step, counted); V_2 and V_omega,2 stay non-increasing when the truth is inside the box,
  and adaptation cannot wind up while the actuators saturate;
- magnitude and rate limits of the attitude-command filter (``tilt_max`` 0.6 rad,
  ``tilt_rate_max`` 3 rad/s; the command filter of ``controllers.filters``): the
  filtered triple stays an exact derivative triple, so Theorem 4.3.1 still holds with
  respect to it, while a far-away start (3 m in Sec. 4.4) no longer asks for a 0.75 rad
  step in roll/pitch with a 2000 rad/s^2 acceleration.

Gains (Table 4.3, keys of ``gains``): k1 = 1.6, k2 = 2, lambda = 0.0055, k_df = 1,
k_eta = 3.5, k_omega = 5, Gamma = 2e-4 (scalar or (6,) diagonal), Upsilon = 5 (scalar
or (3,) diagonal). Initial estimates (Sec. 4.4): a_hat(0) = 1/(m_hat0_factor m_nominal)
with m_hat0_factor = 0.7, J_v_hat(0) = J_hat0_factor J_v(J_nominal) with 0.6,
d_f_hat(0) = d_tau_hat(0) = 0; the filter starts at rest at zero.

State layout xc (18,) with the low-pass differentiator: [a_hat, d_f_hat (3), J_v_hat (6),
d_tau_hat (3), filter x1 (phi_d, theta_d), filter x2 (2), projection_count]; with the
observer differentiator (20,): the filter block is x1, x2, x3 (2 each).

One implementation, compiled (DESIGN.md § Batch-first). The law above is written once,
as the per-vehicle numba function ``_law`` on 1-D row views (scalars and 3-tuples, no
array temporaries), and :data:`BATCH_LAW` holds its batch kernels over K vehicles:
``evaluate`` (command and xc_dot), ``project`` (the estimate projections of
``post_step``) and ``lyapunov`` (V_2 + V_omega,2). The class :class:`IOABSC` is the
readable K = 1 view; ``force_command``, ``x0_for``, ``lyapunov_outer`` and
``lyapunov_inner`` call the same compiled pieces (``_outer``, ``_lyapunov_outer``,
``_lyapunov_inner``) on one row. Every gain, option and nominal parameter of a vehicle
is a column of its ``params()`` row (layout: the ``P_*`` constants below; booleans as
0.0 / 1.0, a bound that is off as ``inf``, columns of the other differentiator NaN), so
one batch holds K different gain sets. The two differentiators have different state
sizes; ``batch_key()`` separates them.

The analytic ``attitude_reference`` option is a Python callable of t; ``params_at(t)``
writes its value at t into the columns ``P_ETA_D``.. of the row (flag ``P_ATT_REF``),
so those columns are time-varying parameters: such an instance has
``time_varying_params = True``, and the K = 1 view, like the engine
(``controllers.base.KernelController``), refreshes them before every kernel call.

eta is read from the state row (``uam_pin.types.STATE_ETA``), which does not check for
gimbal lock: at theta = +-pi/2 the law gives non-finite values (a divergence the
simulator records) instead of the ``ConventionError`` of ``euler_zyx_from_R``.

Parameter row (``params()``, (P_SIZE,) = (57,) float64; ``PARAM_NAMES`` names every
column)::

     0- 5  k1, k2, lambda, k_df, k_eta, k_omega          Table 4.3
     6-11  Gamma (6)            12-14  Upsilon (3)
       15  m_nominal [kg]       16-24  J_nominal (3, 3) row-major [kg m^2]
    25-26  m_hat0_factor, J_hat0_factor   (15-26: the inputs of x0, not read by the law)
    27-31  projection (0/1), a_min, a_max [1/kg], d_f_max [m/s^2], d_tau_max [N m]
    32-33  z1_max [m], z_eta_max [rad]
    34-36  yaw_in_eq44 == "desired" (0/1), raw_attitude_error (0/1), thesis_exact (0/1)
    37-39  differentiator (0 lowpass, 1 observer), filter_bandwidth [rad/s], damping
    40-43  low-pass: omega_n^2, 2 zeta omega_n, tilt_max [rad], tilt_rate_max [rad/s]
    44-46  observer: l1, l2, l3 = 3 w, 3 w^2, w^3
       47  attitude_reference given (0/1)
    48-56  eta_d (3), eta_d_dot (3), eta_d_ddot (3) at t (``params_at``)

A bound that is off (None) is ``inf``; the columns of the other differentiator, the
damping of the observer and the eta_d columns without ``attitude_reference`` are NaN.
``thesis_exact`` is informative: what it implies is already in the bounds and flags.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from controllers.base import BatchLaw, KernelController
from controllers.bounds import project_box3, project_rate, saturation_energy3, smooth_saturation
from controllers.filters import LowPassDifferentiator, lowpass_accel
from controllers.gains import resolve_gains
from controllers.observer_differentiator import ObserverDifferentiator, observer_derivative
from controllers.regressors import (
    J_from_Jv,
    Jv_from_J,
    inertia_estimate_energy,
    regressor_entries,
    regressor_t_times,
    regressor_times,
)
from uam_pin.errors import ConfigError, InputError
from uam_pin.jit import njit
from uam_pin.model import GRAVITY  # [m/s^2], the plant's
from uam_pin.rotations import (
    W_dot_times,
    W_inv_T_times,
    W_inv_times,
    W_times,
    dot3,
    euler_trig,
    mat_t_vec,
    scale3,
    sub3,
    vec3,
    wrap,
)
from uam_pin.types import (
    CMD_TAU,
    CMD_U,
    REF_A,
    REF_P,
    REF_PSI,
    REF_PSI_DDOT,
    REF_PSI_DOT,
    REF_V,
    STATE_ETA,
    STATE_OMEGA,
    STATE_P,
    STATE_V,
    TRUTH_D_F,
    TRUTH_D_TAU,
    TRUTH_J,
    TRUTH_M,
    Reference,
    Truth,
    VehicleState,
)

__all__ = ["IOABSC", "BATCH_LAW", "DEFAULT_GAINS", "force_to_thrust_attitude", "thrust_attitude",
           "GRAVITY",
           "P_SIZE", "PARAM_NAMES"]

_INF = math.inf

#: Table 4.3.
DEFAULT_GAINS: dict[str, object] = {
    "k1": 1.6,
    "k2": 2.0,
    "lambda": 0.0055,
    "k_df": 1.0,
    "k_eta": 3.5,
    "k_omega": 5.0,
    "Gamma": np.full(6, 2e-4),
    "Upsilon": np.full(3, 5.0),
}

# ------------------------------------------------------------------ xc layout
XC_A_HAT, XC_D_F, XC_J_V, XC_D_TAU = 0, 1, 4, 10
#: The differentiator state starts here: x1 (phi_d, theta_d) at 13, x2 at 15 (and the
#: observer's x3 at 17); the projection count is the last entry (17 or 19).
XC_FILTER = 13

# ------------------------------------------------------ parameter row layout
#: Gains (Table 4.3): k1, k2, lambda, k_df, k_eta, k_omega; Gamma (6), Upsilon (3).
P_K1, P_K2, P_LAMBDA, P_K_DF, P_K_ETA, P_K_OMEGA, P_GAMMA, P_UPSILON = 0, 1, 2, 3, 4, 5, 6, 12
#: Nominal mass [kg] and inertia J (9, row-major) [kg m^2] FRD (read by x0, not by the law),
#: the initial-estimate factors m_hat0_factor, J_hat0_factor.
P_M_NOMINAL, P_J_NOMINAL, P_M_HAT0_FACTOR, P_J_HAT0_FACTOR = 15, 16, 25, 26
#: Projection (0/1), a_min, a_max [1/kg], d_f_max [m/s^2], d_tau_max [N m] (inf: off).
P_PROJECTION, P_A_MIN, P_A_MAX, P_D_F_MAX, P_D_TAU_MAX = 27, 28, 29, 30, 31
#: Saturated errors z1_max [m], z_eta_max [rad] (inf: off).
P_Z1_MAX, P_Z_ETA_MAX = 32, 33
#: Flags (0/1): yaw of eq. 4.4 is the desired one, raw attitude error, thesis_exact (what
#: it implies is already in the bounds; the law does not read it).
P_YAW_DESIRED, P_RAW_ATT, P_THESIS_EXACT = 34, 35, 36
#: Differentiator: kind (0 low-pass, 1 observer), bandwidth [rad/s], damping (low-pass).
P_DIFF, P_BANDWIDTH, P_DAMPING = 37, 38, 39
#: Low-pass kernel arguments of ``lowpass_accel``: w^2, 2 zeta w, tilt_max [rad],
#: tilt_rate_max [rad/s] (inf: off). NaN for the observer.
P_LP_W2, P_LP_TWO_ZW, P_TILT_MAX, P_TILT_RATE_MAX = 40, 41, 42, 43
#: Observer gains l1, l2, l3 of ``observer_derivative``. NaN for the low-pass filter.
P_OBS_L1, P_OBS_L2, P_OBS_L3 = 44, 45, 46
#: Analytic attitude reference: flag (0/1), eta_d (3), eta_d_dot (3), eta_d_ddot (3) at the
#: time of the call (NaN without ``attitude_reference``).
P_ATT_REF, P_ETA_D, P_ETA_D_DOT, P_ETA_D_DDOT = 47, 48, 51, 54
P_SIZE = 57

#: Name of every column of the parameter row, in order.
PARAM_NAMES: tuple[str, ...] = (
    "k1", "k2", "lambda", "k_df", "k_eta", "k_omega",
    *(f"Gamma[{i}]" for i in range(6)), *(f"Upsilon[{i}]" for i in range(3)),
    "m_nominal", *(f"J_nominal[{i},{j}]" for i in range(3) for j in range(3)),
    "m_hat0_factor", "J_hat0_factor",
    "projection", "a_min", "a_max", "d_f_max", "d_tau_max", "z1_max", "z_eta_max",
    "yaw_desired", "raw_attitude_error", "thesis_exact",
    "differentiator", "filter_bandwidth", "filter_damping",
    "lowpass_w2", "lowpass_two_zeta_w", "tilt_max", "tilt_rate_max",
    "observer_l1", "observer_l2", "observer_l3",
    "attitude_reference", *(f"eta_d[{i}]" for i in range(3)),
    *(f"eta_d_dot[{i}]" for i in range(3)), *(f"eta_d_ddot[{i}]" for i in range(3)),
)

_DIFF_LOWPASS, _DIFF_OBSERVER = 0.0, 1.0


# ---------------------------------------------------------------- scalar pieces
@njit(cache=True)
def thrust_attitude(F0, F1, F2, psi):
    """Eq. 4.4 on scalars (the compiled kernel of :func:`force_to_thrust_attitude`):
    (u, phi_d, theta_d) realizing F = u R e3 at yaw psi."""
    u = math.sqrt(F0 * F0 + F1 * F1 + F2 * F2)
    if u <= 1e-12:
        return 0.0, 0.0, 0.0
    c, s = math.cos(psi), math.sin(psi)
    x = min(max((s * F0 - c * F1) / u, -1.0), 1.0)
    return u, math.asin(x), math.atan2(c * F0 + s * F1, F2)


def force_to_thrust_attitude(F: np.ndarray, psi: float) -> tuple[float, float, float]:
    """Eq. 4.4: thrust u [N] and roll/pitch commands [rad] realizing F = u R e3 at yaw psi.

    Args:
        F: (3,) force vector u R e3 [N], NED.
        psi: yaw [rad] of the attitude that should realize F.

    Returns:
        (u, phi_d, theta_d). ``theta_d = atan2(.., F3)`` equals the printed arctan for F3 > 0.
    """
    u, phi, theta = thrust_attitude(float(F[0]), float(F[1]), float(F[2]), float(psi))
    return float(u), float(phi), float(theta)


@njit(cache=True)
def _force_component(g_e3, d_f_hat, a_d, s1, ds1, e_v, z2, k1, k2, a_hat, saturated):
    """One component of F, eq. 4.16 (or its saturated form, module docstring)."""
    if saturated:
        return (g_e3 + d_f_hat - a_d + k1 * ds1 * e_v + s1 + k2 * z2) / a_hat
    return (g_e3 + d_f_hat - a_d + (1.0 - k1 * k1) * s1 + (k1 + k2) * z2) / a_hat


# ------------------------------------------------------------------ outer loop
@njit(cache=True)
def _outer_errors(y, ref, p):
    """(z1, s1, ds1, e_v, z2), 3-tuples: z1 = p - p_d (4.5), s1 its saturation (z1 when
    off), e_v = v - v_d, z2 = e_v + k1 s1 (4.7)."""
    k1, c = p[P_K1], p[P_Z1_MAX]
    z1 = sub3(vec3(y, STATE_P), vec3(ref, REF_P))
    e_v = sub3(vec3(y, STATE_V), vec3(ref, REF_V))
    s0, d0, _ = smooth_saturation(z1[0], c)
    s1_, d1, _ = smooth_saturation(z1[1], c)
    s2, d2, _ = smooth_saturation(z1[2], c)
    s1 = (s0, s1_, s2)
    z2 = (e_v[0] + k1 * s0, e_v[1] + k1 * s1_, e_v[2] + k1 * s2)
    return z1, s1, (d0, d1, d2), e_v, z2


@njit(cache=True)
def _outer(xc, y, ref, p):
    """The outer loop (Sec. 4.2.2) of one vehicle on row views.

    Returns:
        (z1, z2, F, a_hat_dot, d_f_hat_dot, u, phi_d, theta_d): the errors (4.5, 4.7), the
        force F of eq. 4.16 [N] NED, the estimate rates (4.14 corrected, projected), and
        thrust and raw roll/pitch command of eq. 4.4.
    """
    k1, k2, a_hat = p[P_K1], p[P_K2], xc[XC_A_HAT]
    saturated = p[P_Z1_MAX] != _INF
    z1, s1, ds1, e_v, z2 = _outer_errors(y, ref, p)
    F0 = _force_component(0.0, xc[XC_D_F], ref[REF_A], s1[0], ds1[0], e_v[0], z2[0],
                          k1, k2, a_hat, saturated)
    F1 = _force_component(0.0, xc[XC_D_F + 1], ref[REF_A + 1], s1[1], ds1[1], e_v[1], z2[1],
                          k1, k2, a_hat, saturated)
    F2 = _force_component(GRAVITY, xc[XC_D_F + 2], ref[REF_A + 2], s1[2], ds1[2], e_v[2],
                          z2[2], k1, k2, a_hat, saturated)
    F = (F0, F1, F2)
    a_hat_dot = -p[P_LAMBDA] * dot3(z2, F)  # eq. 4.14 (corrected: estimate law)
    k_df = p[P_K_DF]
    d_f_hat_dot = (k_df * z2[0], k_df * z2[1], k_df * z2[2])  # eq. 4.14 (corrected)
    proj = p[P_PROJECTION] != 0.0  # keep a_min <= a_hat <= a_max, |d_f_hat_i| <= d_f_max
    a_hat_dot = project_rate(a_hat, a_hat_dot, p[P_A_MIN], p[P_A_MAX], proj)[0]
    d_f_hat_dot = project_box3(vec3(xc, XC_D_F), d_f_hat_dot, p[P_D_F_MAX], proj)[0]
    psi = ref[REF_PSI] if p[P_YAW_DESIRED] != 0.0 else y[STATE_ETA + 2]
    u, phi_d, theta_d = thrust_attitude(F0, F1, F2, psi)  # eq. 4.4
    return z1, z2, F, a_hat_dot, d_f_hat_dot, u, phi_d, theta_d


# -------------------------------------------------- attitude-command derivatives
@njit(cache=True)
def _differentiator(xc, p, u0, u1):
    """The attitude-command differentiator of both channels at input (u0, u1) = (phi_d,
    theta_d): (value, rate, accel, x3_dot), each a 2-tuple (x3_dot: the observer's third
    state rate; 0 for the low-pass filter, which has none)."""
    x10, x11 = xc[XC_FILTER], xc[XC_FILTER + 1]
    x20, x21 = xc[XC_FILTER + 2], xc[XC_FILTER + 3]
    if p[P_DIFF] == _DIFF_LOWPASS:
        w2, two_zw, vmax, rmax = p[P_LP_W2], p[P_LP_TWO_ZW], p[P_TILT_MAX], p[P_TILT_RATE_MAX]
        acc0 = lowpass_accel(x10, x20, u0, w2, two_zw, vmax, rmax)
        acc1 = lowpass_accel(x11, x21, u1, w2, two_zw, vmax, rmax)
        return (x10, x11), (x20, x21), (acc0, acc1), (0.0, 0.0)
    l1, l2, l3 = p[P_OBS_L1], p[P_OBS_L2], p[P_OBS_L3]
    r0, a0, j0 = observer_derivative(x10, x20, xc[XC_FILTER + 4], u0, l1, l2, l3)
    r1, a1, j1 = observer_derivative(x11, x21, xc[XC_FILTER + 5], u1, l1, l2, l3)
    return (x10, x11), (r0, r1), (a0, a1), (j0, j1)


@njit(cache=True)
def _attitude_reference(ref, p, value, rate, accel, phi_d, theta_d):
    """(eta_d, eta_d_dot, eta_d_ddot), 3-tuples, as the inner loop tracks them: the
    analytic reference of the row, or the differentiator's triple (the raw command as the
    value with raw_attitude_error) with psi_d and its derivatives from the reference."""
    if p[P_ATT_REF] != 0.0:
        return ((p[P_ETA_D], p[P_ETA_D + 1], p[P_ETA_D + 2]),
                (p[P_ETA_D_DOT], p[P_ETA_D_DOT + 1], p[P_ETA_D_DOT + 2]),
                (p[P_ETA_D_DDOT], p[P_ETA_D_DDOT + 1], p[P_ETA_D_DDOT + 2]))
    if p[P_RAW_ATT] != 0.0:
        value = (phi_d, theta_d)
    return ((value[0], value[1], ref[REF_PSI]), (rate[0], rate[1], ref[REF_PSI_DOT]),
            (accel[0], accel[1], ref[REF_PSI_DDOT]))


# ------------------------------------------------------------------ inner loop
@njit(cache=True)
def _attitude_errors(y, p, eta_d, eta_d_dot):
    """z_eta (4.31, yaw wrapped), its saturation s_eta and slope ds_eta, sigma = eta_d_dot
    - k_eta s_eta and z_omega = omega - W sigma (4.32), 3-tuples, and the trigonometry
    ``w`` of W(eta) (``uam_pin.rotations.euler_trig``)."""
    k_eta, c = p[P_K_ETA], p[P_Z_ETA_MAX]
    phi, theta = y[STATE_ETA], y[STATE_ETA + 1]
    z_eta = (phi - eta_d[0], theta - eta_d[1], wrap(y[STATE_ETA + 2] - eta_d[2]))
    s0, d0, _ = smooth_saturation(z_eta[0], c)
    s1, d1, _ = smooth_saturation(z_eta[1], c)
    s2, d2, _ = smooth_saturation(z_eta[2], c)
    sigma = (eta_d_dot[0] - k_eta * s0, eta_d_dot[1] - k_eta * s1, eta_d_dot[2] - k_eta * s2)
    w = euler_trig(phi, theta)
    z_omega = sub3(vec3(y, STATE_OMEGA), W_times(w, sigma))
    return z_eta, (s0, s1, s2), (d0, d1, d2), sigma, z_omega, w


@njit(cache=True)
def _inner(xc, y, p, eta_d, eta_d_dot, eta_d_ddot):
    """The inner loop (Sec. 4.3) of one vehicle: (tau (4.41), J_v_hat_dot (4.43 corrected),
    d_tau_hat_dot (4.43 corrected, projected)), 3-, 6- and 3-tuples."""
    k_eta, k_omega = p[P_K_ETA], p[P_K_OMEGA]
    z_eta, s, ds, sigma, z, w = _attitude_errors(y, p, eta_d, eta_d_dot)
    omega = vec3(y, STATE_OMEGA)
    Wd_sigma = W_dot_times(w, W_inv_times(w, omega), sigma)  # eta_dot = W^-1 omega (4.3c)
    if p[P_Z_ETA_MAX] == _INF:  # eq. 4.35
        kk = k_eta * k_eta
        x = (eta_d_ddot[0] + kk * z_eta[0], eta_d_ddot[1] + kk * z_eta[1],
             eta_d_ddot[2] + kk * z_eta[2])
        damp = (k_eta * z[0], k_eta * z[1], k_eta * z[2])
    else:  # saturated attitude error (module docstring); = eq. 4.35 for small z_eta
        kk = k_eta * k_eta
        x = (eta_d_ddot[0] + kk * ds[0] * s[0], eta_d_ddot[1] + kk * ds[1] * s[1],
             eta_d_ddot[2] + kk * ds[2] * s[2])
        Wi_z = W_inv_times(w, z)
        q = (ds[0] * Wi_z[0], ds[1] * Wi_z[1], ds[2] * Wi_z[2])  # D_eta W^-1 z_omega
        damp = scale3(k_eta, W_times(w, q))  # k_eta W D_eta W^-1 z_omega
    W_x = W_times(w, x)
    b0 = Wd_sigma[0] + W_x[0] - damp[0]  # omega_bar_d, eq. 4.35
    b1 = Wd_sigma[1] + W_x[1] - damp[1]
    b2 = Wd_sigma[2] + W_x[2] - damp[2]
    Y = regressor_entries(omega, (b0, b1, b2))  # Phi(omega) + Psi(omega_bar_d), eq. 4.36
    YJ = regressor_times(Y, xc[XC_J_V : XC_J_V + 6])
    v = W_inv_T_times(w, s)  # W^-T s_eta
    tau = (-k_omega * z[0] - v[0] + YJ[0] - xc[XC_D_TAU],  # eq. 4.41
           -k_omega * z[1] - v[1] + YJ[1] - xc[XC_D_TAU + 1],
           -k_omega * z[2] - v[2] + YJ[2] - xc[XC_D_TAU + 2])
    YTz = regressor_t_times(Y, z)
    g = P_GAMMA
    J_v_hat_dot = (-p[g] * YTz[0], -p[g + 1] * YTz[1], -p[g + 2] * YTz[2],  # eq. 4.43
                   -p[g + 3] * YTz[3], -p[g + 4] * YTz[4], -p[g + 5] * YTz[5])  # (corrected)
    d_tau_hat_dot = (p[P_UPSILON] * z[0], p[P_UPSILON + 1] * z[1], p[P_UPSILON + 2] * z[2])
    d_tau_hat_dot = project_box3(vec3(xc, XC_D_TAU), d_tau_hat_dot, p[P_D_TAU_MAX],
                                 p[P_PROJECTION] != 0.0)[0]  # |d_tau_hat_i| <= d_tau_max
    return tau, J_v_hat_dot, d_tau_hat_dot


# ------------------------------------------------------------ the law, batched
@njit(cache=True)
def _law(t, xc, y, ref, tr, p, cmd, xcd):
    """IOABSC at one vehicle on row views: writes the command row ``cmd`` (u of eq. 4.4,
    tau of eq. 4.41) and ``xcd`` = xc_dot (eqs. 4.14, 4.43 corrected, the differentiator).
    ``tr`` is not read (the law is not an oracle)."""
    _, _, _, a_hat_dot, d_f_hat_dot, u, phi_d, theta_d = _outer(xc, y, ref, p)
    value, rate, accel, x3_dot = _differentiator(xc, p, phi_d, theta_d)
    eta_d, eta_d_dot, eta_d_ddot = _attitude_reference(ref, p, value, rate, accel,
                                                       phi_d, theta_d)
    tau, J_v_hat_dot, d_tau_hat_dot = _inner(xc, y, p, eta_d, eta_d_dot, eta_d_ddot)
    cmd[CMD_U] = u
    for i in range(3):
        cmd[CMD_TAU + i] = tau[i]
        xcd[XC_D_F + i] = d_f_hat_dot[i]
        xcd[XC_D_TAU + i] = d_tau_hat_dot[i]
    xcd[XC_A_HAT] = a_hat_dot
    for i in range(6):
        xcd[XC_J_V + i] = J_v_hat_dot[i]
    f = XC_FILTER
    xcd[f], xcd[f + 1] = rate[0], rate[1]  # x1_dot
    xcd[f + 2], xcd[f + 3] = accel[0], accel[1]  # x2_dot
    if p[P_DIFF] == _DIFF_LOWPASS:
        xcd[f + 4] = 0.0  # projection count
    else:
        xcd[f + 4], xcd[f + 5] = x3_dot[0], x3_dot[1]
        xcd[f + 6] = 0.0  # projection count


@njit(cache=True)
def evaluate(t, XC, Y, REF, TR, P, CMD, XCD, active):
    """``BatchLaw.evaluate`` of IOABSC: ``_law`` at every active vehicle."""
    for k in range(XC.shape[0]):
        if active[k]:
            _law(t, XC[k], Y[k], REF[k], TR[k], P[k], CMD[k], XCD[k])


@njit(cache=True)
def _project_one(xc, p):
    """post_step of one vehicle: clamp a_hat to [a_min, a_max] and d_f_hat, d_tau_hat to
    their boxes, counting the steps at which a bound was reached (last entry of xc)."""
    if p[P_PROJECTION] == 0.0:
        return
    a_lo, a_hi, df_hi, dt_hi = p[P_A_MIN], p[P_A_MAX], p[P_D_F_MAX], p[P_D_TAU_MAX]
    at_bound = xc[XC_A_HAT] <= a_lo or xc[XC_A_HAT] >= a_hi
    for i in range(3):
        at_bound = at_bound or abs(xc[XC_D_F + i]) >= df_hi or abs(xc[XC_D_TAU + i]) >= dt_hi
    if not at_bound:
        return
    xc[XC_A_HAT] = min(max(xc[XC_A_HAT], a_lo), a_hi)
    for i in range(3):
        xc[XC_D_F + i] = min(max(xc[XC_D_F + i], -df_hi), df_hi)
        xc[XC_D_TAU + i] = min(max(xc[XC_D_TAU + i], -dt_hi), dt_hi)
    pc = XC_FILTER + 4 if p[P_DIFF] == _DIFF_LOWPASS else XC_FILTER + 6
    xc[pc] += 1.0


@njit(cache=True)
def project(t, XC, P, active):
    """``BatchLaw.project`` of IOABSC (in place)."""
    for k in range(XC.shape[0]):
        if active[k]:
            _project_one(XC[k], P[k])


@njit(cache=True)
def _lyapunov_outer(xc, y, ref, tr, p):
    """V_2 of eq. 4.11 (saturated form with z1_max) with the true a and d_f."""
    z1, _, _, _, z2 = _outer_errors(y, ref, p)
    d_f_tilde = sub3(vec3(tr, TRUTH_D_F), vec3(xc, XC_D_F))
    a_tilde = 1.0 / tr[TRUTH_M] - xc[XC_A_HAT]
    w = 0.5 / p[P_K_DF]
    e_d = 0.0
    for i in range(3):
        e_d += (w * d_f_tilde[i]) * d_f_tilde[i]
    return (saturation_energy3(z1, p[P_Z1_MAX]) + 0.5 * dot3(z2, z2) + e_d
            + 0.5 / p[P_LAMBDA] * (a_tilde * a_tilde))


@njit(cache=True)
def _lyapunov_inner(xc, y, ref, tr, p):
    """V_omega,2 of eq. 4.39 (with Upsilon^-1, see errata; saturated form with z_eta_max)
    with the true J and d_tau, on the attitude reference the inner loop tracks."""
    _, _, _, _, _, _, phi_d, theta_d = _outer(xc, y, ref, p)
    value, rate, accel, _ = _differentiator(xc, p, phi_d, theta_d)
    eta_d, eta_d_dot, _ = _attitude_reference(ref, p, value, rate, accel, phi_d, theta_d)
    z_eta, _, _, _, z, _ = _attitude_errors(y, p, eta_d, eta_d_dot)
    J = tr[TRUTH_J : TRUTH_J + 9]
    zJ = mat_t_vec(J, z)  # (z_omega' J)'
    E_J = inertia_estimate_energy(J, xc[XC_J_V : XC_J_V + 6], p[P_GAMMA : P_GAMMA + 6])
    e_d = 0.0
    for i in range(3):
        d = tr[TRUTH_D_TAU + i] - xc[XC_D_TAU + i]
        e_d += d * (d / p[P_UPSILON + i])
    return saturation_energy3(z_eta, p[P_Z_ETA_MAX]) + 0.5 * dot3(zJ, z) + E_J + 0.5 * e_d


@njit(cache=True)
def lyapunov(t, XC, Y, REF, TR, P, V, active):
    """``BatchLaw.lyapunov`` of IOABSC: V = V_2 + V_omega,2 of every active vehicle."""
    for k in range(XC.shape[0]):
        if active[k]:
            V[k] = (_lyapunov_outer(XC[k], Y[k], REF[k], TR[k], P[k])
                    + _lyapunov_inner(XC[k], Y[k], REF[k], TR[k], P[k]))


#: The batch kernels of IOABSC (``controllers.base.BatchLaw``).
BATCH_LAW = BatchLaw(evaluate=evaluate, project=project, lyapunov=lyapunov)



class IOABSC(KernelController):
    """Inner-outer loop adaptive backstepping of Ch. 4 (see the module docstring).

    The K = 1 view of :data:`BATCH_LAW` (``controllers.base.KernelController``); its
    ``lyapunov`` is V_2 + V_omega,2: each part is proven non-increasing under its own
    loop's assumption (perfect inner loop / exact attitude-reference derivatives), not the
    sum. With ``attitude_reference`` the instance has ``time_varying_params`` (the eta_d
    columns, ``params_at``). Instances are read-only after construction
    (the parameter row is built once); build a new one to change a gain.

    Args:
        m_nominal: nominal UAM-V mass [kg] (the simulator passes the total mass).
        J_nominal: (3, 3) nominal inertia J_eta_eta(alpha = 0), FRD [kg m^2].
        gains: overrides of ``DEFAULT_GAINS`` (Table 4.3).
        **options: ``m_hat0_factor`` (0.7), ``J_hat0_factor`` (0.6), ``projection`` (True),
            ``a_min`` (1/(10 m_nominal)) [1/kg], ``filter_bandwidth`` (50) [rad/s],
            ``filter_damping`` (1.0), ``raw_attitude_error`` (False), ``a_max``
            (10/m_nominal), ``d_f_max`` (5 m/s^2), ``d_tau_max`` (2 N m), ``tilt_max``
            (0.6 rad), ``tilt_rate_max`` (3 rad/s), ``z1_max`` (1 m), ``z_eta_max``
            (0.5 rad) (None disables a bound), ``yaw_in_eq44`` ("measured"),
            ``differentiator`` ("lowpass" or "observer"),
            ``thesis_exact`` (False; True: every robustness option off unless given),
            ``attitude_reference`` (None or ``t -> (eta_d, eta_d_dot, eta_d_ddot)``).

    Raises:
        ConfigError: unknown option/gain key or invalid value (names the key).
    """

    name = "ioabsc"
    needs_truth = False
    BATCH_LAW = BATCH_LAW

    #: The options of ``**options`` and their kinds (``controllers.check_controller_options``).
    OPTIONS = {
        "m_hat0_factor": "number",
        "J_hat0_factor": "number",
        "projection": "bool",
        "a_min": "number",
        "filter_bandwidth": "number",
        "filter_damping": "number",
        "raw_attitude_error": "bool",
        "differentiator": "str",
        "attitude_reference": "callable",
        "a_max": "number or None",
        "d_f_max": "number or None",
        "d_tau_max": "number or None",
        "tilt_max": "number or None",
        "tilt_rate_max": "number or None",
        "z1_max": "number or None",
        "z_eta_max": "number or None",
        "yaw_in_eq44": "str",
        "thesis_exact": "bool",
    }
    _OPTIONS = tuple(OPTIONS)

    def __init__(self, m_nominal: float, J_nominal: np.ndarray, gains: dict | None = None,
                 **options):
        for key in options:
            if key not in self._OPTIONS:
                raise ConfigError(
                    f"ioabsc: unknown option {key!r}; known: {', '.join(self._OPTIONS)}"
                )
        if not (np.isfinite(m_nominal) and m_nominal > 0):
            raise ConfigError(f"ioabsc: m_nominal must be finite and > 0, got {m_nominal!r}")
        J_nominal = np.asarray(J_nominal, dtype=float)
        if J_nominal.shape != (3, 3) or not np.all(np.isfinite(J_nominal)):
            raise ConfigError(f"ioabsc: J_nominal must be a finite (3, 3) matrix, got {J_nominal}")
        self.m_nominal = float(m_nominal)
        self.J_nominal = J_nominal.copy()
        self.gains = resolve_gains(DEFAULT_GAINS, gains, "ioabsc")
        g = self.gains
        self.k1, self.k2 = g["k1"], g["k2"]
        self.lam, self.k_df = g["lambda"], g["k_df"]
        self.k_eta, self.k_omega = g["k_eta"], g["k_omega"]
        self.Gamma, self.Upsilon = np.asarray(g["Gamma"]), np.asarray(g["Upsilon"])

        def positive(key, default):
            val = options.get(key, default)
            if isinstance(val, bool) or not (np.isfinite(val) and val > 0):
                raise ConfigError(f"ioabsc: option {key!r} must be finite and > 0, got {val!r}")
            return float(val)

        self.m_hat0_factor = positive("m_hat0_factor", 0.7)
        self.J_hat0_factor = positive("J_hat0_factor", 0.6)
        self.a_min = positive("a_min", 0.1 / self.m_nominal)

        thesis_exact = bool(options.get("thesis_exact", False))

        def bound(key, default):
            if thesis_exact and key not in options:
                return None
            return None if options.get(key, default) is None else positive(key, default)

        self.thesis_exact = thesis_exact
        self.z1_max = bound("z1_max", 1.0)
        self.z_eta_max = bound("z_eta_max", 0.5)
        self.yaw_in_eq44 = options.get("yaw_in_eq44", "desired" if thesis_exact else "measured")
        if self.yaw_in_eq44 not in ("desired", "measured"):
            raise ConfigError(
                f"ioabsc: option 'yaw_in_eq44' must be 'desired' or 'measured', "
                f"got {self.yaw_in_eq44!r}"
            )

        self.a_max = bound("a_max", 10.0 / self.m_nominal)
        if self.a_max is not None and self.a_max <= self.a_min:
            raise ConfigError(f"ioabsc: option 'a_max' ({self.a_max}) must exceed a_min")
        self.d_f_max = bound("d_f_max", 5.0)
        self.d_tau_max = bound("d_tau_max", 2.0)
        self.projection = bool(options.get("projection", True))
        self.raw_attitude_error = bool(options.get("raw_attitude_error", False))
        self.attitude_reference: Callable | None = options.get("attitude_reference")
        if self.attitude_reference is not None and not callable(self.attitude_reference):
            raise ConfigError("ioabsc: option 'attitude_reference' must be a callable of t")
        self.differentiator = options.get("differentiator", "lowpass")
        if self.differentiator == "lowpass":
            self.filter = LowPassDifferentiator(
                2,
                bandwidth_rad_s=positive("filter_bandwidth", 50.0),
                damping=positive("filter_damping", 1.0),
                max_value=bound("tilt_max", 0.6),
                max_rate=bound("tilt_rate_max", 3.0),
            )
        elif self.differentiator == "observer":
            for key in ("filter_damping", "tilt_max", "tilt_rate_max"):
                if options.get(key) is not None:
                    raise ConfigError(
                        f"ioabsc: option {key!r} belongs to differentiator='lowpass'; "
                        "the observer differentiator has no damping or limits"
                    )
            self.filter = ObserverDifferentiator(
                2, bandwidth_rad_s=positive("filter_bandwidth", 50.0)
            )
        else:
            raise ConfigError(
                f"ioabsc: option 'differentiator' must be 'lowpass' or 'observer', "
                f"got {self.differentiator!r}"
            )
        self._filt = slice(XC_FILTER, XC_FILTER + self.filter.n_states)
        self._pc = XC_FILTER + self.filter.n_states
        self.n_xc = self._pc + 1
        #: the analytic attitude reference makes the eta_d columns functions of t
        self.time_varying_params = self.attitude_reference is not None

    # ------------------------------------------------------------ parameter row
    def _build_params(self) -> np.ndarray:
        def off(x):
            return math.inf if x is None else float(x)

        p = np.full(P_SIZE, np.nan)
        p[P_K1], p[P_K2], p[P_LAMBDA] = self.k1, self.k2, self.lam
        p[P_K_DF], p[P_K_ETA], p[P_K_OMEGA] = self.k_df, self.k_eta, self.k_omega
        p[P_GAMMA : P_GAMMA + 6] = self.Gamma
        p[P_UPSILON : P_UPSILON + 3] = self.Upsilon
        p[P_M_NOMINAL] = self.m_nominal
        p[P_J_NOMINAL : P_J_NOMINAL + 9] = self.J_nominal.reshape(9)
        p[P_M_HAT0_FACTOR], p[P_J_HAT0_FACTOR] = self.m_hat0_factor, self.J_hat0_factor
        p[P_PROJECTION] = float(self.projection)
        p[P_A_MIN], p[P_A_MAX] = self.a_min, off(self.a_max)
        p[P_D_F_MAX], p[P_D_TAU_MAX] = off(self.d_f_max), off(self.d_tau_max)
        p[P_Z1_MAX], p[P_Z_ETA_MAX] = off(self.z1_max), off(self.z_eta_max)
        p[P_YAW_DESIRED] = float(self.yaw_in_eq44 == "desired")
        p[P_RAW_ATT] = float(self.raw_attitude_error)
        p[P_THESIS_EXACT] = float(self.thesis_exact)
        p[P_BANDWIDTH] = self.filter.bandwidth_rad_s
        if self.differentiator == "lowpass":
            p[P_DIFF] = _DIFF_LOWPASS
            p[P_DAMPING] = self.filter.damping
            p[P_LP_W2 : P_TILT_RATE_MAX + 1] = self.filter.kernel_params
        else:
            p[P_DIFF] = _DIFF_OBSERVER
            p[P_OBS_L1 : P_OBS_L3 + 1] = self.filter.kernel_params
        p[P_ATT_REF] = float(self.attitude_reference is not None)
        return p

    def params_at(self, t: float) -> np.ndarray:
        """The parameter row at time t: ``params()`` (whose eta_d columns are NaN) with the
        analytic attitude reference (eta_d, eta_d_dot, eta_d_ddot)(t) in its columns, if
        the option is set (``time_varying_params``)."""
        p = self.params()
        if self.attitude_reference is not None:
            p = p.copy()
            eta_d, eta_d_dot, eta_d_ddot = self.attitude_reference(t)
            p[P_ETA_D : P_ETA_D + 3] = eta_d
            p[P_ETA_D_DOT : P_ETA_D_DOT + 3] = eta_d_dot
            p[P_ETA_D_DDOT : P_ETA_D_DDOT + 3] = eta_d_ddot
        return p

    def batch_key(self) -> tuple:
        return (*super().batch_key(), self.differentiator, self.attitude_reference is not None)

    # ------------------------------------------------------------------ state
    def x0(self) -> np.ndarray:
        """a_hat(0) = 1/(0.7 m), J_v_hat(0) = 0.6 J_v, d_hat = 0, filter at rest (Sec. 4.4)."""
        xc = np.zeros(self.n_xc)
        xc[XC_A_HAT] = 1.0 / (self.m_hat0_factor * self.m_nominal)
        xc[XC_J_V : XC_J_V + 6] = self.J_hat0_factor * Jv_from_J(
            0.5 * (self.J_nominal + self.J_nominal.T))
        xc[self._filt] = self.filter.x0()
        return xc

    def x0_for(self, t: float, y: VehicleState, r: Reference) -> np.ndarray:
        """x0 with the differentiator started at the attitude command of (t, y, r), at rest.

        Without it the differentiator starts at zero and, at a far-away start (Sec. 4.4:
        3 m), the observer differentiator's initial error reaches the rate and the
        acceleration outputs with gains 3 w and 3 w^2 (peaking).
        """
        xc = self.x0()
        k1 = self._rows(t, xc, y, r, None)
        phi_d, theta_d = _outer(k1.XC[0], k1.Y[0], k1.REF[0], k1.P[0])[6:8]
        xc[self._filt] = self.filter.x0(np.array([phi_d, theta_d]))
        return xc

    def estimates(self, xc: np.ndarray) -> dict[str, np.ndarray]:
        """a_hat [1/kg], m_hat [kg], d_f_hat [m/s^2] NED, J_v_hat, J_hat (3,3), d_tau_hat [N m],
        phi_theta_d / phi_theta_d_dot (filtered roll/pitch command [rad], [rad/s]),
        projection_count.

        ``xc`` is (n_xc,) or (N, n_xc); every entry then has the leading axis N.
        """
        xc = np.asarray(xc, dtype=float)
        if xc.shape[-1] != self.n_xc:
            raise InputError(
                f"ioabsc.estimates: xc must be (n_xc,) or (N, n_xc) with n_xc = {self.n_xc}, "
                f"got shape {xc.shape}")
        a_hat = xc[..., XC_A_HAT]
        with np.errstate(divide="ignore"):
            m_hat = np.where(a_hat != 0, 1.0 / np.where(a_hat != 0, a_hat, 1.0), np.inf)
        J_v_hat = xc[..., XC_J_V : XC_J_V + 6].copy()
        J_hat = J_from_Jv(J_v_hat)  # (..., 3, 3)
        return {
            "a_hat": np.float64(a_hat) if xc.ndim == 1 else a_hat.copy(),
            "m_hat": np.float64(m_hat) if xc.ndim == 1 else m_hat,
            "d_f_hat": xc[..., XC_D_F : XC_D_F + 3].copy(),
            "J_v_hat": J_v_hat,
            "J_hat": J_hat,
            "d_tau_hat": xc[..., XC_D_TAU : XC_D_TAU + 3].copy(),
            "phi_theta_d": xc[..., XC_FILTER : XC_FILTER + 2].copy(),
            "phi_theta_d_dot": xc[..., XC_FILTER + 2 : XC_FILTER + 4].copy(),
            "projection_count": (np.float64(xc[self._pc]) if xc.ndim == 1
                                 else xc[..., self._pc].copy()),
        }

    # --------------------------------------------------------------- interface
    def force_command(self, t: float, xc: np.ndarray, y: VehicleState, r: Reference) -> np.ndarray:
        """The outer-loop force F = u R e3 of eq. 4.16 [N], NED (for a perfect inner loop)."""
        k1 = self._rows(t, xc, y, r, None)
        return np.array(_outer(k1.XC[0], k1.Y[0], k1.REF[0], k1.P[0])[2])

    # --------------------------------------------------------------- Lyapunov
    def lyapunov_outer(self, t: float, xc: np.ndarray, y: VehicleState, r: Reference,
                       truth: Truth) -> float:
        """V_2 of eq. 4.11 with the true a and d_f."""
        k1 = self._rows(t, xc, y, r, truth)
        return float(_lyapunov_outer(k1.XC[0], k1.Y[0], k1.REF[0], k1.TR[0], k1.P[0]))

    def lyapunov_inner(self, t: float, xc: np.ndarray, y: VehicleState, r: Reference,
                       truth: Truth) -> float:
        """V_omega,2 of eq. 4.39 (with Upsilon^-1, see errata) with the true J and d_tau."""
        k1 = self._rows(t, xc, y, r, truth)
        return float(_lyapunov_inner(k1.XC[0], k1.Y[0], k1.REF[0], k1.TR[0], k1.P[0]))
