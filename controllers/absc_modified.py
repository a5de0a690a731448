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

Saturated yaw error (gain ``z_psi_max`` = c [rad], default 0 = off, the thesis law; set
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
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from controllers import backstepping_common as bc
from controllers.adaptive_backstepping import AdaptiveBackstepping
from controllers.gains import resolve_gains
from controllers.regressors import Jv_from_J, Phi, Psi
from uam_pin.errors import ConfigError
from uam_pin.rotations import wrap_angle
from uam_pin.types import Reference, Truth, VehicleState

__all__ = ["ABSCModified", "DEFAULT_GAINS"]

#: Table 5.1 plus k_omega (see module docstring). Gamma is diag (6,), k4 diag (3,)
#: (a scalar override broadcasts; per-axis k4 lets the yaw gain respect the small
#: yaw-torque authority of a quadrotor).
DEFAULT_GAINS: dict[str, object] = {
    **{k: v for k, v in bc.TABLE_5_1.items() if k != "Gamma"},
    "Gamma": np.full(6, bc.TABLE_5_1["Gamma"]),
    "k4": np.full(3, bc.TABLE_5_1["k4"]),
    "k_omega": 2.0,
}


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

    # ------------------------------------------------------------------ state
    def estimates(self, xc: np.ndarray) -> dict[str, np.ndarray]:
        return {**super().estimates(xc), "omega_d": xc[14:17].copy()}

    # ------------------------------------------------------------------ laws
    def terms(self, t: float, xc: np.ndarray, y: VehicleState, r: Reference) -> _Terms:
        """Every intermediate quantity of the law at (t, xc, y, r) (cached for one call)."""
        key = (t, xc.tobytes(), y.p.tobytes(), y.v.tobytes(), y.R.tobytes(), y.omega.tobytes())
        if key == self._cache_key:
            return self._cache_val
        g = self.gains
        k1, k2, k3, k_df = g["k1"], g["k2"], g["k3"], g["k_df"]
        a_hat, u = self.a_hat_u(xc)
        d_f_hat, J_v_hat, d_tau_hat, omega_d = xc[2:5], xc[5:11], xc[11:14], xc[14:17]
        R, omega = y.R, y.omega
        pt = bc.position_terms(y.p, y.v, R, a_hat, u, d_f_hat, r, k1, k2, k3, k_df)
        RTs = R.T @ pt.s
        Se3 = np.array([omega[1], -omega[0], 0.0])
        z_omega = -(a_hat * u) * Se3 + bc.P12 @ RTs  # eq. 5.56
        # adaptive law (5.62) and thrust (5.64 = 5.15 with the projected a_hat_dot)
        a_dot, d_au, act_a, act_u = bc.mass_and_thrust_rates(
            g["lambda"], pt.sigma2, R, RTs, a_hat, u, self.a_hat_min, self.a_hat_max,
            self.u_min, self.u_max, self.projection,
        )  # eqs. 5.21 (5.62) and 5.15 (5.64)
        d_f_dot = k_df * (pt.sigma2 + self.k_bar * (R @ z_omega))  # eq. 5.63 (on d_f_hat)
        d_f_dot, act_df = bc.project_box(d_f_hat, d_f_dot, self.d_f_max, self.projection)
        s_bar = bc.nominal_rates(pt, R, omega, a_hat, u, d_au, d_f_dot, r, k1, k2, k3, k_df)
        eta = y.eta
        m = bc.yaw_row(eta)
        z_psi = wrap_angle(eta[2] - r.psi)
        z_psi1 = self._yaw_error(z_psi)  # s_psi; = z_psi when z_psi_max is off
        z_psi2 = g["k_psi1"] * z_psi1 + float(m @ omega) - r.psi_dot
        omega_d_dot = bc.omega_d_dot_modified(
            pt, R, omega, eta, a_hat, u, s_bar, z_omega, z_psi1, z_psi2,
            g["k_omega"], k_df, self.k_bar, g["k_psi1"], g["k_psi2"], r.psi_ddot,
            self._yaw_slope(z_psi),
        )  # eqs. 5.66-5.68, 5.75
        z4 = omega - omega_d
        Y = Phi(omega) + Psi(omega_d_dot)
        tau = -g["k4"] * z4 + Y @ J_v_hat - d_tau_hat  # eq. 5.83
        xc_dot = np.empty(20)
        xc_dot[0] = d_au
        xc_dot[1] = a_dot
        xc_dot[2:5] = d_f_dot
        J_dot, act_J = bc.project_interval(
            J_v_hat, -g["Gamma"] * (Y.T @ z4), self.J_v_lo, self.J_v_hi, self.projection
        )
        xc_dot[5:11] = J_dot  # eq. 5.84a, projected into the inertia box
        d_tau_dot, act_dt = bc.project_box(
            d_tau_hat, g["k_dtau"] * z4, self.d_tau_max, self.projection
        )
        xc_dot[11:14] = d_tau_dot  # eq. 5.84b (sign corrected)
        # anti-windup of the integrated omega_d (acts only at |omega_d_i| = omega_d_max)
        xc_dot[14:17], act_w = bc.project_box(
            omega_d, omega_d_dot, self.omega_d_max, self.projection
        )
        xc_dot[17] = 1.0 if act_a else 0.0
        xc_dot[18] = 1.0 if act_u else 0.0
        xc_dot[19] = 1.0 if (act_df or act_dt or act_J or act_w) else 0.0
        out = _Terms(pt, z_omega, z_psi1, z_psi2, m, omega_d, omega_d_dot, z4, tau, xc_dot)
        self._cache_key, self._cache_val = key, out
        return out

    def _yaw_error(self, z: float) -> float:
        """s_psi = c tanh(z / c) with c = z_psi_max (z itself when off)."""
        c = self.z_psi_max
        return z if c == 0.0 else c * math.tanh(z / c)

    def _yaw_slope(self, z: float) -> float:
        """ds_psi/dz = 1 - tanh(z / c)^2 (1 when off)."""
        c = self.z_psi_max
        return 1.0 if c == 0.0 else 1.0 - math.tanh(z / c) ** 2

    def _yaw_energy(self, z: float) -> float:
        """The yaw term of V_4b: z^2 / 2, or c^2 log cosh(z / c) (gradient s_psi) when on."""
        c = self.z_psi_max
        if c == 0.0:
            return 0.5 * z * z
        x = abs(z) / c  # log cosh x = x + log1p(exp(-2x)) - log 2, stable for large x
        return c * c * (x + math.log1p(math.exp(-2.0 * x)) - math.log(2.0))

    def derivative(self, t, xc, y, r, truth=None) -> np.ndarray:
        return self.terms(t, xc, y, r).xc_dot.copy()

    def _clip_variant(self, xc: np.ndarray) -> None:
        xc[14:17] = np.clip(xc[14:17], -self.omega_d_max, self.omega_d_max)

    # ------------------------------------------------------------------ Lyapunov
    def lyapunov(self, t, xc, y, r, truth: Truth) -> float:
        """V_4c of eq. 5.81 (proven non-increasing, eq. 5.85). Needs the true J, d_tau."""
        return self.lyapunov_terms(t, xc, y, r, truth)["V_4c"]

    def lyapunov_terms(
        self, t, xc, y, r, truth: Truth, omega_dot: np.ndarray | None = None
    ) -> dict[str, float]:
        """V_4b (eq. 5.77), V_4c (eq. 5.81), their proven dissipation, and V_4b_dot of eq. 5.78.

        Args:
            truth: the true a, J, d_f, d_tau (constant on the nominal plant).
            omega_dot: (3,) true angular acceleration [rad/s^2]; if given,
                ``V_4b_dot`` = the right side of eq. 5.78 is returned too.
        """
        g = self.gains
        tm = self.terms(t, xc, y, r)
        pt = tm.pt
        a_tilde = truth.a - self.a_hat_u(xc)[0]
        d_f_tilde = truth.d_f - xc[2:5]
        J_v_tilde = Jv_from_J(truth.J) - xc[5:11]
        d_tau_tilde = truth.d_tau - xc[11:14]
        V_3b = 0.5 * (pt.z1 @ pt.z1 + pt.z2 @ pt.z2 + pt.z3 @ pt.z3)
        V_3b += a_tilde**2 / (2.0 * g["lambda"]) + d_f_tilde @ d_f_tilde / (2.0 * g["k_df"])
        V_4b = V_3b + 0.5 * (tm.z_omega @ tm.z_omega + tm.z_psi2**2)
        V_4b += self._yaw_energy(wrap_angle(y.eta[2] - r.psi))
        V_4c = 0.5 * tm.z4 @ (truth.J @ tm.z4)
        V_4c += 0.5 * J_v_tilde @ (J_v_tilde / g["Gamma"])
        V_4c += d_tau_tilde @ d_tau_tilde / (2.0 * g["k_dtau"])
        diss_4b = (
            g["k1"] * pt.z1 @ pt.z1 + g["k2"] * pt.z2 @ pt.z2 + g["k3"] * pt.z3 @ pt.z3
            + g["k_omega"] * tm.z_omega @ tm.z_omega
            + g["k_psi1"] * tm.z_psi1**2 + g["k_psi2"] * tm.z_psi2**2
        )
        out = {
            "V_4b": float(V_4b),
            "V_4c": float(V_4c),
            "diss_4b": float(diss_4b),
            "diss_4c": float(g["k4"] * tm.z4 @ tm.z4),
        }
        if omega_dot is not None:
            a_hat, u = self.a_hat_u(xc)
            au = a_hat * u
            c = au * np.array([tm.z_omega[1], -tm.z_omega[0], 0.0]) + tm.z_psi2 * tm.m
            # z_omega^T S(e3) x = z_omega . (e3 x x) = (z_omega_2 ... ) -> S(e3)^T z_omega
            out["V_4b_dot"] = float(-diss_4b + c @ (np.asarray(omega_dot) - tm.omega_d_dot))
        return out

