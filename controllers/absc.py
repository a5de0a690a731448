"""Full-dynamics adaptive backstepping (ABSC, Sec. 5.2-5.3): numerical omega_d_dot.

One loop from position/yaw errors to thrust and torque. Thrust is a controller
state (its rate comes from the backstepping), the angular-velocity command
omega_d is algebraic, and its time derivative, needed by the torque, comes from a
filtered numerical derivative (Remark 3).

Laws (re-derived; notation of ``controllers/backstepping_common.py``; the
corrections of the print are in docs/errata/ch5.md)::

    a_hat_dot   = -lambda u sigma2^T R e3                          (5.21, on a_hat)
    d_f_hat_dot = k_df sigma2                                      (5.21, on d_f_hat)
    d(a_hat u)/dt = e3^T R^T (sigma1 + k_df sigma2)                           (5.15)
                (state w = a_hat u, so u_dot = (e3^T R^T s - a_hat_dot u) / a_hat)
    omega_d1,2  : a_hat u S(e3) omega_d = -P R^T (sigma1 + k_df sigma2)       (5.18, 5.19)
    omega_d3    = (c_th / c_ph) (-k_psi1 z_psi + psi_d_dot - (s_ph / c_th) omega_d2)
                                                               (5.38, sign corrected)
    omega_d_dot ~ filtered derivative of omega_d (below)
    z4 = omega - omega_d,  Y = Phi(omega) + Psi(omega_d_dot)
    tau = -(z_psi W^-T e3 + a_hat u S(e3)^T R^T z3) / gamma4 - k4 z4 + Y J_v_hat - d_tau_hat
                                                               (5.41, order S^T R^T corrected)
    J_v_hat_dot = -Gamma Y^T z4,   d_tau_hat_dot = k_dtau z4       (5.33)

Numerical omega_d_dot (Remark 3): omega_d passes through the second-order
low-pass differentiator of ``controllers/filters.py`` (``H(s) = w_n^2 / (s^2 +
2 zeta w_n s + w_n^2)``, w_n = ``bandwidth_rad_s`` = 50 rad/s by default, zeta = 1);
its rate output ``s H(s) omega_d`` is used as omega_d_dot. Its state is part of
``xc``. It starts at zero unless ``x0_for`` is used, which starts it at the
current omega_d and its model-predicted derivative (no start-up transient).

Lyapunov function (Theorem 5.3.1): ``V_4psi = |z1|^2/2 + |z2|^2/2 + |z3|^2/2 +
a_tilde^2/(2 lambda) + |d_f_tilde|^2/(2 k_df) + z4^T J z4/2 +
|d_tau_tilde|^2/(2 k_dtau) + J_v_tilde^T Gamma^-1 J_v_tilde/2 + z_psi^2/2``. With
an *exact* omega_d_dot, ``V_4psi_dot = -k1|z1|^2 - k2|z2|^2 - k3|z3|^2 - k4|z4|^2
- k_psi1 z_psi^2`` (eq. 5.44). With the filtered one, e = omega_d_dot_filter -
omega_d_dot_exact enters only through ``J z4_dot``, and the same laws give, exactly,

    V_4psi_dot = -(dissipation) + z4^T J e  <=  z4^T J e,

so the rise of V_4psi over any interval is bounded by the integral of
``max(0, z4^T J e)``. e is O(w / w_n) for signals of frequency w, so the bound
shrinks as the bandwidth grows: like 1/w_n when z4 is dominated by other causes
(the slowly adapted inertia error), like 1/w_n^2 when e itself drives z4
(tested in tests/controllers/test_absc.py: 1/w_n measured).
The exact omega_d_dot (eq. 5.55 with the corrected k_bar) needs the truth; it is
available for tests as :meth:`ABSC.lyapunov_terms`.

Cross-term weight gamma4 (default 1 = the thesis). Weighting the rotational part
of the Lyapunov function, ``V = V_3b + z_psi^2/2 + gamma4 (z4^T J z4/2 +
|d_tau_tilde|^2/(2 k_dtau) + J_v_tilde^T Gamma^-1 J_v_tilde/2)``, leaves the adaptive
laws unchanged and divides the two cancellation terms of the torque by gamma4
(dissipation ``gamma4 k4 |z4|^2``). The cancellation term ``a_hat u S(e3)^T R^T z3``
is ~10 N m per m/s^2 of z3 (a_hat u ~ g): with gamma4 = 1 it asks far more torque
than a small quadrotor has (3.3 N m roll/pitch, 0.3 N m yaw for the thesis
vehicle) and, through the arm coupling in d_f, closes a fast loop. gamma4 has the
units that make the torque law dimensionally consistent; gamma4 ~ 30-100 keeps the
torque within the rotors' authority (see the report of the comparison).

Gains: Table 5.1 (the thesis gives no separate set for this design); initial
states as Sec. 4.4: a_hat(0) = 1/(0.7 m), J_v_hat(0) = 0.6 J_v, d_hat(0) = 0,
u(0) = g / a_hat(0). Projection of a_hat and u: as ``controllers/absc_modified.py``.

State layout ``xc`` (23,): ``[w = a_hat u, a_hat, d_f_hat (3), J_v_hat (6), d_tau_hat (3),
filter (6: filtered omega_d, filtered omega_d_dot), proj_a_time, proj_u_time,
proj_d_time]``.
Reads only the vehicle state, never the arm or the truth.

Kernels (issue 12, one implementation): the per-vehicle law is :func:`_law` (compiled,
on row views); :func:`evaluate`, :func:`project` and :func:`lyapunov` are its batch
kernels over K vehicles (``BATCH_LAW``), and the ``ABSC`` object is their K = 1 view.
Parameter row (``ABSC.params``, (51,) float64): the head of
``controllers/adaptive_backstepping.py`` (columns 0:46, ``P_*``), then
``46 gamma4``, ``47 w_n^2`` [1/s^2], ``48 2 zeta w_n`` [1/s], ``49 max_value``,
``50 max_rate`` (the differentiator's ``lowpass_accel`` arguments; inf = no limit).
"""

from __future__ import annotations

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
    cross_term_z3,
    mass_and_thrust_rates,
    nominal_rates,
    omega_d_dot_absc,
    omega_d_position,
    omega_d_yaw,
    position_terms,
    rotation_of,
    yaw_row,
)
from controllers.base import BatchLaw
from controllers.bounds import project_box3
from controllers.filters import LowPassDifferentiator, lowpass_accel
from controllers.gains import resolve_gains
from controllers.regressors import regressor_entries, regressor_times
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

__all__ = ["ABSC", "DEFAULT_GAINS", "BATCH_LAW", "evaluate", "project", "lyapunov"]

#: Table 5.1 (k_psi2 unused by this design). Gamma is diag (6,), k4 diag (3,).
DEFAULT_GAINS: dict[str, object] = {
    **{k: v for k, v in bc.TABLE_5_1.items() if k not in ("Gamma", "k_psi2")},
    "Gamma": np.full(6, bc.TABLE_5_1["Gamma"]),
    "k4": np.full(3, bc.TABLE_5_1["k4"]),
    "gamma4": 1.0,
}

#: Parameter columns after the shared head (module docstring).
P_GAMMA4, P_FILTER, P_SIZE = P_HEAD_SIZE, P_HEAD_SIZE + 1, P_HEAD_SIZE + 5
#: The differentiator's state: filtered omega_d (3), filtered omega_d_dot (3).
XC_FILTER = XC_VARIANT


@njit(cache=True)
def _law(t, xc, y, ref, tr, p, cmd, xcd):
    """ABSC at one vehicle (module docstring): writes ``cmd`` and ``xcd``, returns its terms.

    Returns:
        (z1, z2, z3, sigma1, sigma2, s, z_psi, m, omega_d, omega_d_dot (filtered), d_au,
        d_f_hat_dot, z4, a_hat, u), 3-vectors as tuples.
    """
    k1, k2, k3, k_df = p[P_K1], p[P_K2], p[P_K3], p[P_K_DF]
    proj = p[P_PROJECTION] != 0.0
    a_hat, u = a_hat_u(xc, p)
    au = a_hat * u
    R = rotation_of(y)
    omega = vec3(y, STATE_OMEGA)
    z1, z2, z3, sigma1, sigma2, s = position_terms(y, ref, R, au, vec3(xc, XC_D_F), k1, k2, k3,
                                                   k_df)
    RTs = mat_t_vec(R, s)
    a_dot, d_au, act_a, act_u = mass_and_thrust_rates(
        p[P_LAMBDA], sigma2, (R[2], R[5], R[8]), RTs[2], a_hat, u, p[P_A_HAT_MIN],
        p[P_A_HAT_MAX], p[P_U_MIN], p[P_U_MAX], proj,
    )  # eqs. 5.21 (5.62) and 5.15 (5.64)
    d_f_dot, act_df = project_box3(
        vec3(xc, XC_D_F), (k_df * sigma2[0], k_df * sigma2[1], k_df * sigma2[2]), p[P_D_F_MAX],
        proj,
    )  # eq. 5.21
    wd1, wd2 = omega_d_position(R, au, s)  # eqs. 5.18, 5.19
    m = yaw_row(y[STATE_ETA], y[STATE_ETA + 1])
    z_psi = wrap(y[STATE_ETA + 2] - ref[REF_PSI])
    omega_d = (wd1, wd2, omega_d_yaw(m, -p[P_K_PSI1] * z_psi + ref[REF_PSI_DOT], wd2))  # 5.38
    omega_d_dot = vec3(xc, XC_FILTER + 3)  # filtered numerical derivative (Remark 3)
    z4 = sub3(omega, omega_d)
    Y = regressor_entries(omega, omega_d_dot)
    YJ = regressor_times(Y, xc[XC_J_V:XC_J_V + 6])
    cz = cross_term_z3(R, au, z3)
    gamma4 = p[P_GAMMA4]
    for i in range(3):  # eq. 5.41
        cmd[1 + i] = (-(z_psi * m[i] + cz[i]) / gamma4 - p[P_K4 + i] * z4[i] + YJ[i]
                      - xc[XC_D_TAU + i])
    cmd[0] = u
    xcd[0] = d_au
    xcd[1] = a_dot
    xcd[XC_D_F], xcd[XC_D_F + 1], xcd[XC_D_F + 2] = d_f_dot
    act_d = inertia_and_torque_rates(xc, p, Y, z4, xcd)  # eq. 5.33, projected
    w2, two_zw, max_value, max_rate = p[P_FILTER], p[P_FILTER + 1], p[P_FILTER + 2], p[P_FILTER + 3]
    for i in range(3):  # the differentiator of omega_d (controllers/filters.py)
        xcd[XC_FILTER + i] = xc[XC_FILTER + 3 + i]
        xcd[XC_FILTER + 3 + i] = lowpass_accel(xc[XC_FILTER + i], xc[XC_FILTER + 3 + i],
                                               omega_d[i], w2, two_zw, max_value, max_rate)
    write_flags(xcd, act_a, act_u, act_df or act_d)
    return (z1, z2, z3, sigma1, sigma2, s, z_psi, m, omega_d, omega_d_dot, d_au, d_f_dot, z4,
            a_hat, u)


@njit(cache=True)
def _omega_d_dot_model(y, ref, p, tm, delta):
    """The algebraic omega_d_dot (eq. 5.54) of the law's terms ``tm``, with ``ds/dt = s_bar +
    k_bar delta`` (eq. 5.55): the exact derivative for the true ``delta = -a_tilde u R e3 +
    d_f_tilde``, the model-predicted one for ``delta = 0``."""
    z1, z2, z3, s, omega_d, d_au, d_f_dot, a_hat, u = (tm[0], tm[1], tm[2], tm[5], tm[8], tm[10],
                                                        tm[11], tm[13], tm[14])
    R = rotation_of(y)
    omega = vec3(y, STATE_OMEGA)
    au = a_hat * u
    s_bar = nominal_rates(z1, z2, z3, R, omega, au, d_au, d_f_dot, ref, p[P_K1], p[P_K2],
                          p[P_K3], p[P_K_DF])
    k_bar = p[P_K_BAR]
    s_dot = (s_bar[0] + k_bar * delta[0], s_bar[1] + k_bar * delta[1],
             s_bar[2] + k_bar * delta[2])
    return omega_d_dot_absc(R, omega, y[STATE_ETA], y[STATE_ETA + 1], au, d_au, s, s_dot, omega_d,
                            ref[REF_PSI_DOT], ref[REF_PSI_DDOT], p[P_K_PSI1])


@njit(cache=True)
def _filter_start(t, xc, y, ref, tr, p, cmd, xcd):
    """(omega_d, its model-predicted rate) at the state: the differentiator's start (x0_for)."""
    tm = _law(t, xc, y, ref, tr, p, cmd, xcd)
    return tm[8], _omega_d_dot_model(y, ref, p, tm, (0.0, 0.0, 0.0))


@njit(cache=True)
def _lyapunov_terms(t, xc, y, ref, tr, p, cmd, xcd):
    """(V_4psi, dissipation, exact omega_d_dot (eq. 5.55), rise z4^T J e, terms) at one vehicle.

    ``dV/dt = -dissipation + rise`` exactly along the nominal closed loop (module docstring);
    V is weighted by gamma4 as the torque is.
    """
    tm = _law(t, xc, y, ref, tr, p, cmd, xcd)
    z1, z2, z3, z_psi, omega_d_dot, z4, a_hat, u = (tm[0], tm[1], tm[2], tm[6], tm[9], tm[12],
                                                     tm[13], tm[14])
    E_f, E_J, E_tau, a_tilde, d_f_tilde = estimation_energy(xc, tr, p, a_hat)
    J = tr[TRUTH_J:TRUTH_J + 9]
    gam = p[P_GAMMA4]
    zz1, zz2, zz3 = dot3(z1, z1), dot3(z2, z2), dot3(z3, z3)
    V = (0.5 * (zz1 + zz2 + zz3 + z_psi * z_psi) + E_f + gam * 0.5 * dot3(z4, mat_vec(J, z4))
         + gam * E_tau + gam * E_J)
    k4 = vec3(p, P_K4)
    diss = (p[P_K1] * zz1 + p[P_K2] * zz2 + p[P_K3] * zz3
            + gam * (k4[0] * z4[0] * z4[0] + k4[1] * z4[1] * z4[1] + k4[2] * z4[2] * z4[2])
            + p[P_K_PSI1] * z_psi * z_psi)
    R = rotation_of(y)
    au_t = -a_tilde * u
    delta = (au_t * R[2] + d_f_tilde[0], au_t * R[5] + d_f_tilde[1], au_t * R[8] + d_f_tilde[2])
    exact = _omega_d_dot_model(y, ref, p, tm, delta)
    e = sub3(omega_d_dot, exact)
    rise = gam * dot3(z4, mat_vec(J, e))
    return V, diss, exact, rise, tm


@njit(cache=True)
def evaluate(t, XC, Y, REF, TR, P, CMD, XCD, active):
    """ABSC over K vehicles: writes ``CMD`` (K, CMD_SIZE) and ``XCD`` (K, 23) (``BatchLaw``)."""
    for k in range(XC.shape[0]):
        if active[k]:
            _law(t, XC[k], Y[k], REF[k], TR[k], P[k], CMD[k], XCD[k])


@njit(cache=True)
def project(t, XC, P, active):
    """Clip the estimates into their bounds after a step (RK4 overshoot), in place."""
    for k in range(XC.shape[0]):
        if active[k]:
            project_estimates(XC[k], P[k])


@njit(cache=True)
def lyapunov(t, XC, Y, REF, TR, P, V, active):
    """V_4psi of Theorem 5.3.1 (needs the true a, J, d_f, d_tau in ``TR``) into ``V`` (K,)."""
    cmd = np.empty(CMD_SIZE)
    xcd = np.empty(XC.shape[1])
    for k in range(XC.shape[0]):
        if active[k]:
            V[k] = _lyapunov_terms(t, XC[k], Y[k], REF[k], TR[k], P[k], cmd, xcd)[0]


BATCH_LAW = BatchLaw(evaluate, project, lyapunov)


class _Terms(NamedTuple):
    pt: bc.PositionTerms
    z_psi: float
    m: np.ndarray
    omega_d: np.ndarray
    omega_d_dot: np.ndarray  # the filtered one used by the law
    d_au: float
    d_f_dot: np.ndarray
    z4: np.ndarray
    tau: np.ndarray
    xc_dot: np.ndarray


class ABSC(AdaptiveBackstepping):
    """Adaptive backstepping of Sec. 5.2-5.3 with a filtered numerical omega_d_dot.

    Args:
        m_nominal, J_nominal, gains: as ``ABSCModified`` (gains: Table 5.1).
        bandwidth_rad_s: differentiator natural frequency [rad/s] (default 50).
        damping: differentiator damping ratio (default 1).
        mass_factor0, inertia_factor0, projection, a_hat_min, a_hat_max, u_min, d_f_max,
            d_tau_max, inertia_factor_max, u_max: as ``ABSCModified`` (projections of a_hat,
            u, d_f_hat, d_tau_hat, J_v_hat and the thrust ceiling).

    Raises:
        ConfigError: bad gain or option.
    """

    name = "absc"
    needs_truth = False
    n_variant = 6  # the omega_d differentiator: filtered omega_d, its rate
    BATCH_LAW = BATCH_LAW
    _law_kernel = staticmethod(_law)

    def __init__(
        self,
        m_nominal: float,
        J_nominal,
        gains: dict | None = None,
        *,
        bandwidth_rad_s: float = 50.0,
        damping: float = 1.0,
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
    ):
        self.gains = resolve_gains(DEFAULT_GAINS, gains, self.name)
        self.filter = LowPassDifferentiator(3, bandwidth_rad_s, damping)
        self._init_adaptive(
            m_nominal, J_nominal, mass_factor0=mass_factor0, inertia_factor0=inertia_factor0,
            projection=projection, a_hat_min=a_hat_min, a_hat_max=a_hat_max, u_min=u_min,
            u_max=u_max, d_f_max=d_f_max, d_tau_max=d_tau_max,
            inertia_factor_max=inertia_factor_max,
        )

    def _variant_params(self) -> list[float]:
        return [self.gains["gamma4"], *self.filter.kernel_params]

    # ------------------------------------------------------------------ state
    def x0_for(self, t: float, y: VehicleState, r: Reference) -> np.ndarray:
        """x0 with the differentiator started at omega_d(t) and its model-predicted rate.

        The rate is the algebraic derivative of omega_d assuming the estimates are
        exact (eq. 5.54 without the d_f_tilde term), so the filter starts without
        the transient of a zero initial state.
        """
        xc = self.x0()
        k1 = self._rows(t, xc, y, r, None)
        cmd, xcd = np.empty(CMD_SIZE), np.empty(k1.XC.shape[1])
        omega_d, rate0 = _filter_start(float(t), k1.XC[0], k1.Y[0], k1.REF[0], k1.TR[0],
                                       k1.P[0], cmd, xcd)
        xc[XC_FILTER:XC_FILTER + 6] = self.filter.x0(np.array(omega_d), np.array(rate0))
        return xc

    def estimates(self, xc: np.ndarray) -> dict[str, np.ndarray]:
        """Estimates; ``omega_d`` / ``omega_d_dot`` are the differentiator's outputs."""
        xc = np.asarray(xc, dtype=float)
        return {**super().estimates(xc), "omega_d": xc[..., XC_FILTER:XC_FILTER + 3].copy(),
                "omega_d_dot": xc[..., XC_FILTER + 3:XC_FILTER + 6].copy()}

    # ------------------------------------------------------------------ laws
    def terms(self, t: float, xc: np.ndarray, y: VehicleState, r: Reference) -> _Terms:
        """Every intermediate quantity of the law at (t, xc, y, r) (the kernel's own terms)."""
        tm, cmd, xcd = self._law_at(t, xc, y, r)
        return _Terms(bc.PositionTerms.of(tm), float(tm[6]), np.array(tm[7]), np.array(tm[8]),
                      np.array(tm[9]), float(tm[10]), np.array(tm[11]), np.array(tm[12]),
                      cmd[1:4].copy(), xcd)

    # ------------------------------------------------------------------ Lyapunov
    def lyapunov_terms(self, t, xc, y, r, truth: Truth) -> dict[str, object]:
        """V_4,psi, its dissipation, the exact omega_d_dot (eq. 5.55) and the rise rate z4^T J e.

        Returns:
            dict with ``V``, ``diss`` (the negative-definite part, >= 0),
            ``omega_d_dot_exact`` (3,), ``omega_d_dot_filter`` (3,), ``rise`` =
            ``z4^T J (omega_d_dot_filter - omega_d_dot_exact)``, so that
            ``dV/dt = -diss + rise`` exactly along the nominal closed loop.
        """
        k1 = self._rows(t, xc, y, r, truth)
        cmd, xcd = np.empty(CMD_SIZE), np.empty(k1.XC.shape[1])
        V, diss, exact, rise, tm = _lyapunov_terms(float(t), k1.XC[0], k1.Y[0], k1.REF[0],
                                                   k1.TR[0], k1.P[0], cmd, xcd)
        return {
            "V": float(V),
            "diss": float(diss),
            "omega_d": np.array(tm[8]),
            "omega_d_dot_exact": np.array(exact),
            "omega_d_dot_filter": np.array(tm[9]),
            "rise": float(rise),
        }
