"""Modified full-dynamics adaptive backstepping (ABSC, Sec. 5.4): algebraic omega_d_dot.

The design of Sec. 5.2-5.3 (``controllers/absc.py``) needs the time derivative of
its angular-velocity command omega_d, which it can only get numerically. Sec. 5.4
continues the backstepping one stage further (the error z_omega of eq. 5.56),
defines omega_d_dot **algebraically** so that the unknown d_f_tilde it contains is
cancelled by a modified disturbance law, and integrates omega_d_dot to obtain
omega_d, which is therefore a controller state (omega_d(0) = 0).

Laws (re-derived from the Lyapunov functions; notation of
``controllers/backstepping_common.py``, corrections in docs/errata/ch5.md)::

    z_omega   = -a_hat u S(omega) e3 + P R^T s                               (5.56)
    a_hat_dot = -lambda u sigma2^T R e3                                      (5.62)
    d_f_hat_dot = k_df (sigma2 + k_bar R z_omega)                            (5.63, on d_f_hat)
    d(a_hat u)/dt = e3^T R^T s     (5.15; the state is w = a_hat u), i.e.
    u_dot     = (e3^T R^T s - a_hat_dot u) / a_hat
              = e3^T R^T (lambda u^2 sigma2 + sigma1 + k_df sigma2) / a_hat  (5.64)
    omega_d_dot: eqs. 5.66-5.68 (roll/pitch) and 5.75 (yaw), see
              ``backstepping_common.omega_d_dot_modified``
    z4 = omega - omega_d,  Y = Phi(omega) + Psi(omega_d_dot)
    tau       = -k4 z4 + Y J_v_hat - d_tau_hat                               (5.83)
    J_v_hat_dot = -Gamma Y^T z4                                              (5.84a)
    d_tau_hat_dot = +k_dtau z4                                               (5.84b, sign corrected)

Lyapunov functions. With ``V_4b = V_3b + |z_omega|^2/2 + z_psi1^2/2 + z_psi2^2/2``
(eqs. 5.10, 5.60, 5.72, 5.77) the laws give, exactly,

    V_4b_dot = -k1|z1|^2 - k2|z2|^2 - k3|z3|^2 - k_omega|z_omega|^2
               - k_psi1 z_psi1^2 - k_psi2 z_psi2^2
               + (a_hat u z_omega^T S(e3) + z_psi2 m(eta)) (omega_dot - omega_d_dot)   (5.78)

and with ``V_4c = z4^T J z4 / 2 + J_v_tilde^T Gamma^-1 J_v_tilde / 2
+ |d_tau_tilde|^2 / (2 k_dtau)`` (eq. 5.81), ``V_4c_dot = -k4 |z4|^2`` (eq. 5.85).

**Gap in Theorem 5.4.1.** The theorem assumes omega = omega_d for all t, i.e.
z4 = 0 *and* z4_dot = 0. Theorem 5.4.2 only gives z4 -> 0 (V_4c non-increasing,
z4 square-integrable); it gives no bound on z4_dot = omega_dot - omega_d_dot,
which multiplies the last term of V_4b_dot. The sum V_4b + V_4c is therefore
*not* shown to be non-increasing, and the two theorems do not compose into a
closed-loop proof (the cascade argument would need z4_dot -> 0 in L1/L2, e.g.
from boundedness of the closed-loop signals, which is assumed, not proven).
What does hold and is tested (tests/controllers/test_absc_modified.py):
V_4c is non-increasing along the closed loop (``lyapunov`` returns V_4c);
V_4b obeys the identity (5.78) above with the true omega_dot; and on the nominal
plant the figure-8 errors settle (yaw 5.5e-4 rad, position ~1e-3 m, still decaying
slowly: see the k_omega note and test_figure8_tracking_table_5_1).

k_omega (missing from Table 5.1): default **k_omega = 2 1/s**. z_omega converges
at rate k_omega (from -k_omega|z_omega|^2). It must be faster than the
translational errors (rates k1..k3 = 0.4-0.5 1/s) so that the attitude-level
error does not dominate the position response, and much slower than the
angular-velocity loop (rate k4 / J ~ 7 / 0.035 ~ 200 1/s) because the analysis
treats omega = omega_d as if instantaneous (the gap above): a factor ~4 above the
outer gains and ~100 below the inner one. Measured on the nominal plant (figure-8
from p_d(0), Sec. 4.4 initial estimates, Sec. 5.5 disturbances), maximum position
error on [30, 40] s: k_omega = 0.5 -> 1.3e-2 m, 1 -> 5.3e-3 m, 2 -> 1.1e-3 m,
5 -> 2.0e-3 m. The residual is set by how the start-up transient loads the weakly
excited (a_hat, d_f_hat_z) direction (docs/errata/ch5.md), which k_omega shapes
through the k_bar R z_omega term of eq. 5.63; 2 is the best of these and keeps
omega_d_dot (proportional to k_omega z_omega) moderate. Override with
``gains={"k_omega": ...}``.

Saturated yaw error (gain ``z_psi_max`` = c [rad], default 0 = off, the thesis law, ``inf`` in
the parameter row as every bound that is off (``controllers.bounds``); set
to 0.5 in ``FULL_SIMULATOR_GAINS``). With ``s = c tanh(z_psi/c)`` and ``D = ds/dz`` the yaw
backstepping is redone on ``c^2 log cosh(z_psi/c)`` (gradient s) instead of z_psi^2/2::

    z_psi2 = k_psi1 s + m omega - psi_d_dot,
    m omega_d_dot = -(1 - k_psi1^2 D) s - (k_psi1 D + k_psi2) z_psi2 - m_dot omega + psi_d_ddot,

which leaves eq. 5.78 as it is with ``k_psi1 s^2`` in place of ``k_psi1 z_psi1^2`` (D = 1,
s = z_psi for small errors: eq. 5.75 exactly; tested in
tests/controllers/test_absc_modified.py::test_saturated_yaw_error_identity). It bounds
the commanded yaw rate by ~k_psi1 c: from the Sec. 4.4 start (2.36 rad of yaw) the
unsaturated law asks for tens of N m of yaw torque against 0.28 N m, winds omega_d3 up to
its box and loses the yaw for good on the full simulator.

Initial states (Sec. 4.4 / 5.5): a_hat(0) = 1/(0.7 m_nominal), J_v_hat(0) = 0.6 J_v,
d_f_hat(0) = d_tau_hat(0) = 0, u(0) = g / a_hat(0) (hover thrust of the estimated
mass), omega_d(0) = 0.

Projection (``projection=True``, switch off with ``projection=False``): the proofs
assume a_hat > 0 and u > 0 (they divide by a_hat u). a_hat is kept in
[a_hat_min, a_hat_max]: at a bound with a_hat_dot pointing outwards, a_hat_dot is
set to 0 (standard projection; it cannot increase V_3b when the true a lies inside
the bounds; the thrust law uses the projected a_hat_dot, so eq. 5.15 still holds).
If u <= u_min with w_dot < 0, w_dot is set to 0; then eq. 5.15 no longer holds and
the Lyapunov identity is void while it acts. The law is evaluated at the clipped
values (an RK4 stage may overshoot a bound) and ``post_step`` clips the state. The
time each projection has acted [s] is a state (``proj_a_time``, ``proj_u_time``),
logged with the estimates. Defaults: a_hat in [1/(3 m_nominal), 3/m_nominal] (mass
estimate within a factor 3 of nominal), u_min = 0.05 m_nominal g. The disturbance
estimates are kept in boxes |d_f_hat_i| <= d_f_max = 5 m/s^2 and
|d_tau_hat_i| <= d_tau_max = 2 N m (same projection, per component; time logged as
``proj_d_time``): under actuator saturation z4 cannot go to zero and the integral
law d_tau_hat_dot = k_dtau z4 would wind up without bound.

Why the bounds matter: the gradient law 5.62 is fast, ``a_hat_dot = -lambda u
sigma2^T R e3`` with lambda u ~ 40-60 1/s for this vehicle, so a large vertical
position error (the thesis start, 1 m below the figure-8) drives a_hat down within
tens of milliseconds; the thrust law keeps a_hat u, so u = (a_hat u) / a_hat grows as
a_hat falls. Without a floor a_hat reaches 0 and the law divides by zero.

State layout ``xc`` (20,): ``[w = a_hat u, a_hat, d_f_hat (3), J_v_hat (6), d_tau_hat (3),
omega_d (3), proj_a_time, proj_u_time, proj_d_time]``. The controller reads only the vehicle
state (never the arm) and never the truth (``needs_truth = False``).

Kernels (issue 12, one implementation): the per-vehicle law is :func:`_law` (compiled,
on row views); :func:`evaluate`, :func:`project` and :func:`lyapunov` (V_4c) are its
batch kernels over K vehicles (``BATCH_LAW``), and the ``ABSCModified`` object is their
K = 1 view. Parameter row (``ABSCModified.params``, (50,) float64): the head of
``controllers/adaptive_backstepping.py`` (columns 0:46, ``P_*``), then ``46 k_omega``,
``47 k_psi2``, ``48 z_psi_max`` [rad] (``inf`` = off: the gain 0), ``49 omega_d_max``
[rad/s].
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from controllers import backstepping_common as bc
from controllers.adaptive_backstepping import (
    P_A_HAT_MAX,
    P_A_HAT_MIN,
    P_D_F_MAX,
    P_HEAD_SIZE,
    P_K1,
    P_K2,
    P_K3,
    P_K4,
    P_K_BAR,
    P_K_DF,
    P_K_PSI1,
    P_LAMBDA,
    P_PROJECTION,
    P_U_MAX,
    P_U_MIN,
    XC_D_F,
    XC_D_TAU,
    XC_J_V,
    XC_VARIANT,
    AdaptiveBackstepping,
    a_hat_u,
    estimation_energy,
    inertia_and_torque_rates,
    project_estimates,
    write_flags,
)
from controllers.backstepping_common import (
    mass_and_thrust_rates,
    nominal_rates,
    omega_d_dot_modified,
    position_terms,
    rotation_of,
    yaw_row,
)
from controllers.base import BatchLaw
from controllers.bounds import project_box3, saturation_energy, smooth_saturation
from controllers.gains import resolve_gains
from controllers.regressors import regressor_entries, regressor_times
from uam_pin.errors import ConfigError
from uam_pin.jit import njit
from uam_pin.rotations import dot3, mat_t_vec, mat_vec, sub3, vec3, wrap
from uam_pin.types import (
    CMD_SIZE,
    REF_PSI,
    REF_PSI_DDOT,
    REF_PSI_DOT,
    STATE_ETA,
    STATE_OMEGA,
    TRUTH_J,
    Reference,
    Truth,
    VehicleState,
)

__all__ = ["ABSCModified", "DEFAULT_GAINS", "BATCH_LAW", "evaluate", "project", "lyapunov"]

#: Table 5.1 plus k_omega (see module docstring). Gamma is diag (6,), k4 diag (3,)
#: (a scalar override broadcasts; per-axis k4 lets the yaw gain respect the small
#: yaw-torque authority of a quadrotor).
DEFAULT_GAINS: dict[str, object] = {
    **{k: v for k, v in bc.TABLE_5_1.items() if k != "Gamma"},
    "Gamma": np.full(6, bc.TABLE_5_1["Gamma"]),
    "k4": np.full(3, bc.TABLE_5_1["k4"]),
    "k_omega": 2.0,
}

#: Parameter columns after the shared head (module docstring).
P_K_OMEGA, P_K_PSI2, P_Z_PSI_MAX, P_OMEGA_D_MAX, P_SIZE = (
    P_HEAD_SIZE, P_HEAD_SIZE + 1, P_HEAD_SIZE + 2, P_HEAD_SIZE + 3, P_HEAD_SIZE + 4)
#: The integrated angular-velocity command omega_d (3).
XC_OMEGA_D = XC_VARIANT


@njit(cache=True)
def _law(t, xc, y, ref, tr, p, cmd, xcd):
    """Modified ABSC at one vehicle (module docstring): writes ``cmd``, ``xcd``; returns terms.

    Returns:
        (z1, z2, z3, sigma1, sigma2, s, z_omega, z_psi, z_psi1, z_psi2, m, omega_d,
        omega_d_dot, z4, a_hat, u), 3-vectors as tuples.
    """
    k1, k2, k3, k_df, k_bar = p[P_K1], p[P_K2], p[P_K3], p[P_K_DF], p[P_K_BAR]
    k_psi1 = p[P_K_PSI1]
    proj = p[P_PROJECTION] != 0.0
    a_hat, u = a_hat_u(xc, p)
    au = a_hat * u
    R = rotation_of(y)
    omega = vec3(y, STATE_OMEGA)
    d_f_hat = vec3(xc, XC_D_F)
    z1, z2, z3, sigma1, sigma2, s = position_terms(y, ref, R, au, d_f_hat, k1, k2, k3, k_df)
    RTs = mat_t_vec(R, s)
    z_omega = (-au * omega[1] + RTs[0], -au * -omega[0] + RTs[1], 0.0)  # eq. 5.56
    a_dot, d_au, act_a, act_u = mass_and_thrust_rates(
        p[P_LAMBDA], sigma2, (R[2], R[5], R[8]), RTs[2], a_hat, u, p[P_A_HAT_MIN],
        p[P_A_HAT_MAX], p[P_U_MIN], p[P_U_MAX], proj,
    )  # eq. 5.62 and the thrust 5.64 (= 5.15 with the projected a_hat_dot)
    Rz = mat_vec(R, z_omega)
    d_f_dot, act_df = project_box3(
        d_f_hat, (k_df * (sigma2[0] + k_bar * Rz[0]), k_df * (sigma2[1] + k_bar * Rz[1]),
                  k_df * (sigma2[2] + k_bar * Rz[2])), p[P_D_F_MAX], proj,
    )  # eq. 5.63 (on d_f_hat)
    s_bar = nominal_rates(z1, z2, z3, R, omega, au, d_au, d_f_dot, ref, k1, k2, k3, k_df)
    phi, theta = y[STATE_ETA], y[STATE_ETA + 1]
    m = yaw_row(phi, theta)
    z_psi = wrap(y[STATE_ETA + 2] - ref[REF_PSI])
    z_psi1, D_psi, _ = smooth_saturation(z_psi, p[P_Z_PSI_MAX])  # s_psi; = z_psi when off
    z_psi2 = k_psi1 * z_psi1 + dot3(m, omega) - ref[REF_PSI_DOT]
    omega_d_dot = omega_d_dot_modified(
        z3, s, R, omega, phi, theta, au, s_bar, z_omega, z_psi1, z_psi2, p[P_K_OMEGA], k_df,
        k_bar, k_psi1, p[P_K_PSI2], ref[REF_PSI_DDOT], D_psi,
    )  # eqs. 5.66-5.68, 5.75
    omega_d = vec3(xc, XC_OMEGA_D)
    z4 = sub3(omega, omega_d)
    Y = regressor_entries(omega, omega_d_dot)
    YJ = regressor_times(Y, xc[XC_J_V:XC_J_V + 6])
    for i in range(3):  # eq. 5.83
        cmd[1 + i] = -p[P_K4 + i] * z4[i] + YJ[i] - xc[XC_D_TAU + i]
    cmd[0] = u
    xcd[0] = d_au
    xcd[1] = a_dot
    xcd[XC_D_F], xcd[XC_D_F + 1], xcd[XC_D_F + 2] = d_f_dot
    act_d = inertia_and_torque_rates(xc, p, Y, z4, xcd)  # eqs. 5.84a, 5.84b, projected
    # anti-windup of the integrated omega_d (acts only at |omega_d_i| = omega_d_max)
    wd_rate, act_w = project_box3(omega_d, omega_d_dot, p[P_OMEGA_D_MAX], proj)
    xcd[XC_OMEGA_D], xcd[XC_OMEGA_D + 1], xcd[XC_OMEGA_D + 2] = wd_rate
    write_flags(xcd, act_a, act_u, act_df or act_d or act_w)
    return (z1, z2, z3, sigma1, sigma2, s, z_omega, z_psi, z_psi1, z_psi2, m, omega_d,
            omega_d_dot, z4, a_hat, u)


@njit(cache=True)
def _lyapunov_terms(t, xc, y, ref, tr, p, cmd, xcd):
    """(V_4b (eq. 5.77), V_4c (eq. 5.81), diss_4b, diss_4c, terms) at one vehicle.

    ``V_4c_dot = -diss_4c`` (eq. 5.85) and ``V_4b_dot = -diss_4b + (a_hat u z_omega^T S(e3)
    + z_psi2 m)(omega_dot - omega_d_dot)`` (eq. 5.78, :func:`_v4b_rate`), exactly.
    """
    tm = _law(t, xc, y, ref, tr, p, cmd, xcd)
    z1, z2, z3, z_omega, z_psi, z_psi1, z_psi2, z4, a_hat = (tm[0], tm[1], tm[2], tm[6], tm[7],
                                                              tm[8], tm[9], tm[13], tm[14])
    E_f, E_J, E_tau, _, _ = estimation_energy(xc, tr, p, a_hat)
    zz1, zz2, zz3, zzw = dot3(z1, z1), dot3(z2, z2), dot3(z3, z3), dot3(z_omega, z_omega)
    V_3b = 0.5 * (zz1 + zz2 + zz3) + E_f
    V_4b = V_3b + 0.5 * (zzw + z_psi2 * z_psi2) + saturation_energy(z_psi, p[P_Z_PSI_MAX])
    V_4c = 0.5 * dot3(z4, mat_vec(tr[TRUTH_J:TRUTH_J + 9], z4)) + E_J + E_tau
    diss_4b = (p[P_K1] * zz1 + p[P_K2] * zz2 + p[P_K3] * zz3 + p[P_K_OMEGA] * zzw
               + p[P_K_PSI1] * z_psi1 * z_psi1 + p[P_K_PSI2] * z_psi2 * z_psi2)
    k4 = vec3(p, P_K4)
    diss_4c = k4[0] * z4[0] * z4[0] + k4[1] * z4[1] * z4[1] + k4[2] * z4[2] * z4[2]
    return V_4b, V_4c, diss_4b, diss_4c, tm


@njit(cache=True)
def _v4b_rate(tm, diss_4b, omega_dot):
    """The right side of eq. 5.78 for the law's terms and a true angular acceleration."""
    z_omega, z_psi2, m, omega_d_dot = tm[6], tm[9], tm[10], tm[12]
    au = tm[14] * tm[15]
    c = (au * z_omega[1] + z_psi2 * m[0], au * -z_omega[0] + z_psi2 * m[1],
         au * 0.0 + z_psi2 * m[2])  # S(e3)^T z_omega a_hat u + z_psi2 m
    e = sub3(omega_dot, omega_d_dot)
    return -diss_4b + dot3(c, e)


@njit(cache=True)
def evaluate(t, XC, Y, REF, TR, P, CMD, XCD, active):
    """Modified ABSC over K vehicles: writes ``CMD`` (K, CMD_SIZE) and ``XCD`` (K, 20)."""
    for k in range(XC.shape[0]):
        if active[k]:
            _law(t, XC[k], Y[k], REF[k], TR[k], P[k], CMD[k], XCD[k])


@njit(cache=True)
def project(t, XC, P, active):
    """Clip the estimates and the integrated omega_d into their bounds after a step, in place."""
    for k in range(XC.shape[0]):
        if active[k]:
            xc, p = XC[k], P[k]
            project_estimates(xc, p)
            if p[P_PROJECTION] != 0.0:
                b = p[P_OMEGA_D_MAX]
                for i in range(3):
                    xc[XC_OMEGA_D + i] = min(max(xc[XC_OMEGA_D + i], -b), b)


@njit(cache=True)
def lyapunov(t, XC, Y, REF, TR, P, V, active):
    """V_4c of eq. 5.81 (proven non-increasing, eq. 5.85; needs the true J, d_tau) into V (K,)."""
    cmd = np.empty(CMD_SIZE)
    xcd = np.empty(XC.shape[1])
    for k in range(XC.shape[0]):
        if active[k]:
            V[k] = _lyapunov_terms(t, XC[k], Y[k], REF[k], TR[k], P[k], cmd, xcd)[1]


BATCH_LAW = BatchLaw(evaluate, project, lyapunov)


class _Terms(NamedTuple):
    pt: bc.PositionTerms
    z_omega: np.ndarray
    z_psi1: float
    z_psi2: float
    m: np.ndarray
    omega_d: np.ndarray
    omega_d_dot: np.ndarray
    z4: np.ndarray
    tau: np.ndarray
    xc_dot: np.ndarray


class ABSCModified(AdaptiveBackstepping):
    """Adaptive backstepping with algebraic omega_d_dot (Sec. 5.4); see module docstring.

    Args:
        m_nominal: nominal UAM-V mass [kg] (sets a_hat(0) = 1/(mass_factor0 m_nominal)).
        J_nominal: (3, 3) nominal inertia, FRD [kg m^2] (J_v_hat(0) = inertia_factor0 J_v).
        gains: overrides of ``DEFAULT_GAINS`` (Table 5.1 + k_omega).
        mass_factor0: initial mass estimate factor (default 0.7, Sec. 4.4).
        inertia_factor0: initial inertia estimate factor (default 0.6, Sec. 4.4).
        projection: keep a_hat in [a_hat_min, a_hat_max] and u > u_min (default True).
        a_hat_min, a_hat_max: [1/kg] (default 1/(3 m_nominal), 3/m_nominal).
        u_min: [N] (default 0.05 m_nominal g).
        d_f_max: box bound of d_f_hat [m/s^2] (default 5); d_tau_max: of d_tau_hat [N m] (2).
        inertia_factor_max: J_v_hat box, moments in [J_ii/f, f J_ii], products +-0.5 min J_ii
            about the nominal (default f = 4; ``backstepping_common.inertia_box``).
        omega_d_max: box of the integrated omega_d [rad/s] (default 10; anti-windup while a
            torque axis saturates, the figure-8 needs <= 1.5).
        u_max: thrust ceiling [N] (default 2 m_nominal g); while u sits at it a_hat_dot = 0.
            All three act only with ``projection`` and never near the reference; see
            docs/errata/ch5.md "Full-simulator gains".

    Raises:
        ConfigError: bad gain (unknown key, non-finite, non-positive) or option.
    """

    name = "absc-modified"
    needs_truth = False
    n_variant = 3  # the integrated omega_d
    BATCH_LAW = BATCH_LAW
    _law_kernel = staticmethod(_law)
    STATE_NAMES = (
        ["u", "a_hat"]
        + [f"d_f_hat_{i}" for i in range(3)]
        + [f"J_v_hat_{i}" for i in range(6)]
        + [f"d_tau_hat_{i}" for i in range(3)]
        + [f"omega_d_{i}" for i in range(3)]
        + ["proj_a_time", "proj_u_time", "proj_d_time"]
    )

    def __init__(
        self,
        m_nominal: float,
        J_nominal,
        gains: dict | None = None,
        *,
        mass_factor0: float = 0.7,
        inertia_factor0: float = 0.6,
        projection: bool = True,
        a_hat_min: float | None = None,
        a_hat_max: float | None = None,
        u_min: float | None = None,
        u_max: float | None = None,
        d_f_max: float = 5.0,
        d_tau_max: float = 2.0,
        inertia_factor_max: float = 4.0,
        omega_d_max: float = 10.0,
    ):
        gains = dict(gains or {})
        z_psi_max = gains.pop("z_psi_max", 0.0)
        if isinstance(z_psi_max, bool) or not (
            isinstance(z_psi_max, (int, float)) and np.isfinite(z_psi_max) and z_psi_max >= 0
        ):
            raise ConfigError(
                f"{self.name}: gain 'z_psi_max' must be a number >= 0 [rad] (0: off), "
                f"got {z_psi_max!r}"
            )
        self.z_psi_max = float(z_psi_max)
        self.gains = resolve_gains(DEFAULT_GAINS, gains, self.name)
        self._init_adaptive(
            m_nominal, J_nominal, mass_factor0=mass_factor0, inertia_factor0=inertia_factor0,
            projection=projection, a_hat_min=a_hat_min, a_hat_max=a_hat_max, u_min=u_min,
            u_max=u_max, d_f_max=d_f_max, d_tau_max=d_tau_max,
            inertia_factor_max=inertia_factor_max,
        )
        self.omega_d_max = float(omega_d_max)
        if not (np.isfinite(self.omega_d_max) and self.omega_d_max > 0):
            raise ConfigError(f"{self.name}: omega_d_max must be > 0")

    def _variant_params(self) -> list[float]:
        g = self.gains
        z_psi_bound = self.z_psi_max if self.z_psi_max > 0.0 else math.inf  # off (0) is inf
        return [g["k_omega"], g["k_psi2"], z_psi_bound, self.omega_d_max]

    # ------------------------------------------------------------------ state
    def estimates(self, xc: np.ndarray) -> dict[str, np.ndarray]:
        xc = np.asarray(xc, dtype=float)
        return {**super().estimates(xc), "omega_d": xc[..., XC_OMEGA_D:XC_OMEGA_D + 3].copy()}

    # ------------------------------------------------------------------ laws
    def terms(self, t: float, xc: np.ndarray, y: VehicleState, r: Reference) -> _Terms:
        """Every intermediate quantity of the law at (t, xc, y, r) (the kernel's own terms)."""
        tm, cmd, xcd = self._law_at(t, xc, y, r)
        return _Terms(bc.PositionTerms.of(tm), np.array(tm[6]), float(tm[8]), float(tm[9]),
                      np.array(tm[10]), np.array(tm[11]), np.array(tm[12]), np.array(tm[13]),
                      cmd[1:4].copy(), xcd)

    # ------------------------------------------------------------------ Lyapunov
    def lyapunov_terms(
        self, t, xc, y, r, truth: Truth, omega_dot: np.ndarray | None = None
    ) -> dict[str, float]:
        """V_4b (eq. 5.77), V_4c (eq. 5.81), their proven dissipation, and V_4b_dot of eq. 5.78.

        Args:
            truth: the true a, J, d_f, d_tau (constant on the nominal plant).
            omega_dot: (3,) true angular acceleration [rad/s^2]; if given,
                ``V_4b_dot`` = the right side of eq. 5.78 is returned too.
        """
        k1 = self._rows(t, xc, y, r, truth)
        cmd, xcd = np.empty(CMD_SIZE), np.empty(k1.XC.shape[1])
        V_4b, V_4c, diss_4b, diss_4c, tm = _lyapunov_terms(
            float(t), k1.XC[0], k1.Y[0], k1.REF[0], k1.TR[0], k1.P[0], cmd, xcd)
        out = {"V_4b": float(V_4b), "V_4c": float(V_4c), "diss_4b": float(diss_4b),
               "diss_4c": float(diss_4c)}
        if omega_dot is not None:
            w_dot = np.ascontiguousarray(omega_dot, dtype=float)
            out["V_4b_dot"] = float(_v4b_rate(tm, diss_4b, w_dot))
        return out
