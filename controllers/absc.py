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
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from controllers import backstepping_common as bc
from controllers.adaptive_backstepping import AdaptiveBackstepping
from controllers.filters import LowPassDifferentiator
from controllers.gains import resolve_gains
from controllers.regressors import Jv_from_J, Phi, Psi
from uam_pin.rotations import wrap_angle
from uam_pin.types import Reference, Truth, VehicleState

__all__ = ["ABSC", "DEFAULT_GAINS"]

#: Table 5.1 (k_psi2 unused by this design). Gamma is diag (6,), k4 diag (3,).
DEFAULT_GAINS: dict[str, object] = {
    **{k: v for k, v in bc.TABLE_5_1.items() if k not in ("Gamma", "k_psi2")},
    "Gamma": np.full(6, bc.TABLE_5_1["Gamma"]),
    "k4": np.full(3, bc.TABLE_5_1["k4"]),
    "gamma4": 1.0,
}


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

    # ------------------------------------------------------------------ state
    def x0_for(self, t: float, y: VehicleState, r: Reference) -> np.ndarray:
        """x0 with the differentiator started at omega_d(t) and its model-predicted rate.

        The rate is the algebraic derivative of omega_d assuming the estimates are
        exact (eq. 5.54 without the d_f_tilde term), so the filter starts without
        the transient of a zero initial state.
        """
        xc = self.x0()
        tm = self.terms(t, xc, y, r)
        rate0 = bc.omega_d_dot_absc(
            y.R, y.omega, y.eta, *self.a_hat_u(xc), tm.d_au, tm.pt.s,
            self._s_bar(tm, xc, y, r), tm.omega_d, tm.z_psi, r.psi_dot, r.psi_ddot,
            self.gains["k_psi1"],
        )
        xc[14:20] = self.filter.x0(tm.omega_d, rate0)
        return xc

    def estimates(self, xc: np.ndarray) -> dict[str, np.ndarray]:
        """Estimates; ``omega_d`` / ``omega_d_dot`` are the differentiator's outputs."""
        return {**super().estimates(xc), "omega_d": xc[14:17].copy(),
                "omega_d_dot": xc[17:20].copy()}

    # ------------------------------------------------------------------ laws
    def terms(self, t: float, xc: np.ndarray, y: VehicleState, r: Reference) -> _Terms:
        """Every intermediate quantity of the law at (t, xc, y, r) (cached for one call)."""
        key = (t, xc.tobytes(), y.p.tobytes(), y.v.tobytes(), y.R.tobytes(), y.omega.tobytes())
        if key == self._cache_key:
            return self._cache_val
        g = self.gains
        k1, k2, k3, k_df = g["k1"], g["k2"], g["k3"], g["k_df"]
        a_hat, u = self.a_hat_u(xc)
        d_f_hat, J_v_hat, d_tau_hat, xf = xc[2:5], xc[5:11], xc[11:14], xc[14:20]
        R, omega = y.R, y.omega
        pt = bc.position_terms(y.p, y.v, R, a_hat, u, d_f_hat, r, k1, k2, k3, k_df)
        RTs = R.T @ pt.s
        a_dot, d_au, act_a, act_u = bc.mass_and_thrust_rates(
            g["lambda"], pt.sigma2, R, RTs, a_hat, u, self.a_hat_min, self.a_hat_max,
            self.u_min, self.u_max, self.projection,
        )  # eqs. 5.21 (5.62) and 5.15 (5.64)
        d_f_dot = k_df * pt.sigma2  # eq. 5.21
        d_f_dot, act_df = bc.project_box(d_f_hat, d_f_dot, self.d_f_max, self.projection)
        wd1, wd2 = bc.omega_d_position(R, a_hat, u, pt.s)  # eqs. 5.18, 5.19
        eta = y.eta
        m = bc.yaw_row(eta)
        z_psi = wrap_angle(eta[2] - r.psi)
        wd3 = bc.omega_d_yaw(m, -g["k_psi1"] * z_psi + r.psi_dot, wd2)  # eq. 5.38
        omega_d = np.array([wd1, wd2, wd3])
        omega_d_dot = xf[3:6]  # filtered numerical derivative (Remark 3)
        z4 = omega - omega_d
        Y = Phi(omega) + Psi(omega_d_dot)
        tau = (
            -(z_psi * m + bc.cross_term_z3(R, a_hat, u, pt.z3)) / g["gamma4"]
            - g["k4"] * z4
            + Y @ J_v_hat
            - d_tau_hat
        )  # eq. 5.41
        xc_dot = np.empty(23)
        xc_dot[0] = d_au
        xc_dot[1] = a_dot
        xc_dot[2:5] = d_f_dot
        J_dot, act_J = bc.project_interval(
            J_v_hat, -g["Gamma"] * (Y.T @ z4), self.J_v_lo, self.J_v_hi, self.projection
        )
        xc_dot[5:11] = J_dot  # eq. 5.33, projected into the inertia box
        d_tau_dot, act_dt = bc.project_box(
            d_tau_hat, g["k_dtau"] * z4, self.d_tau_max, self.projection
        )
        xc_dot[11:14] = d_tau_dot  # eq. 5.33
        xc_dot[14:20] = self.filter.derivative(xf, omega_d)
        xc_dot[20] = 1.0 if act_a else 0.0
        xc_dot[21] = 1.0 if act_u else 0.0
        xc_dot[22] = 1.0 if (act_df or act_dt or act_J) else 0.0
        out = _Terms(pt, z_psi, m, omega_d, omega_d_dot.copy(), d_au, d_f_dot, z4, tau, xc_dot)
        self._cache_key, self._cache_val = key, out
        return out

    def _s_bar(self, tm: _Terms, xc, y: VehicleState, r: Reference) -> np.ndarray:
        g = self.gains
        return bc.nominal_rates(
            tm.pt, y.R, y.omega, *self.a_hat_u(xc), tm.d_au, tm.d_f_dot, r,
            g["k1"], g["k2"], g["k3"], g["k_df"],
        )

    def derivative(self, t, xc, y, r, truth=None) -> np.ndarray:
        return self.terms(t, xc, y, r).xc_dot.copy()

    # ------------------------------------------------------------------ Lyapunov
    def lyapunov(self, t, xc, y, r, truth: Truth) -> float:
        """V_4,psi of Theorem 5.3.1 (needs the true a, J, d_f, d_tau)."""
        return self.lyapunov_terms(t, xc, y, r, truth)["V"]

    def lyapunov_terms(self, t, xc, y, r, truth: Truth) -> dict[str, object]:
        """V_4,psi, its dissipation, the exact omega_d_dot (eq. 5.55) and the rise rate z4^T J e.

        Returns:
            dict with ``V``, ``diss`` (the negative-definite part, >= 0),
            ``omega_d_dot_exact`` (3,), ``omega_d_dot_filter`` (3,), ``rise`` =
            ``z4^T J (omega_d_dot_filter - omega_d_dot_exact)``, so that
            ``dV/dt = -diss + rise`` exactly along the nominal closed loop.
        """
        g = self.gains
        tm = self.terms(t, xc, y, r)
        pt = tm.pt
        a_hat, u = self.a_hat_u(xc)
        a_tilde = truth.a - a_hat
        d_f_tilde = truth.d_f - xc[2:5]
        J_v_tilde = Jv_from_J(truth.J) - xc[5:11]
        d_tau_tilde = truth.d_tau - xc[11:14]
        V = 0.5 * (pt.z1 @ pt.z1 + pt.z2 @ pt.z2 + pt.z3 @ pt.z3 + tm.z_psi**2)
        V += a_tilde**2 / (2.0 * g["lambda"]) + d_f_tilde @ d_f_tilde / (2.0 * g["k_df"])
        gam = g["gamma4"]
        V += gam * 0.5 * tm.z4 @ (truth.J @ tm.z4)
        V += gam * d_tau_tilde @ d_tau_tilde / (2.0 * g["k_dtau"])
        V += gam * 0.5 * J_v_tilde @ (J_v_tilde / g["Gamma"])
        diss = (
            g["k1"] * pt.z1 @ pt.z1 + g["k2"] * pt.z2 @ pt.z2 + g["k3"] * pt.z3 @ pt.z3
            + gam * g["k4"] * tm.z4 @ tm.z4 + g["k_psi1"] * tm.z_psi**2
        )
        # exact ds/dt = s_bar + k_bar delta, delta = -a_tilde u R e3 + d_f_tilde (eq. 5.55)
        delta = -a_tilde * u * y.R[:, 2] + d_f_tilde
        s_dot = self._s_bar(tm, xc, y, r) + self.k_bar * delta
        wdd = bc.omega_d_dot_absc(
            y.R, y.omega, y.eta, a_hat, u, tm.d_au, pt.s, s_dot, tm.omega_d,
            tm.z_psi, r.psi_dot, r.psi_ddot, g["k_psi1"],
        )
        rise = float(gam * tm.z4 @ (truth.J @ (tm.omega_d_dot - wdd)))
        return {
            "V": float(V),
            "diss": float(diss),
            "omega_d": tm.omega_d.copy(),
            "omega_d_dot_exact": wdd,
            "omega_d_dot_filter": tm.omega_d_dot.copy(),
            "rise": rise,
        }

