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

The yaw error is wrapped to (-pi, pi]. J_v = [Jxx, Jyy, Jzz, Jxy, Jyz, Jzx] (eq. 4.36).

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
active is counted in the last entry of xc (``estimates()["projection_count"]``) and in
the attribute ``projection_count``. Default a_min = 1/(10 m_nominal) (a mass estimate
at most ten times the nominal). ``projection=False`` switches all projections off.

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
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from controllers.base import Controller
from controllers.filters import LowPassDifferentiator
from controllers.gains import resolve_gains
from controllers.observer_differentiator import ObserverDifferentiator
from controllers.regressors import J_from_Jv, Jv_from_J, Phi, Psi
from uam_pin.errors import ConfigError
from uam_pin.frames import W_dot_of_eta, W_of_eta
from uam_pin.rotations import euler_zyx_from_R, wrap_angle
from uam_pin.types import Command, Reference, Truth, VehicleState

__all__ = ["IOABSC", "DEFAULT_GAINS", "force_to_thrust_attitude", "GRAVITY"]

#: Gravitational acceleration [m/s^2] (= uam_pin.model.GRAVITY).
GRAVITY = 9.81
_E3 = np.array([0.0, 0.0, 1.0])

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

# slices of xc
_A = 0
_DF = slice(1, 4)
_JV = slice(4, 10)
_DT = slice(10, 13)
_FILT0 = 13  # the differentiator state starts here; its size depends on the differentiator


def force_to_thrust_attitude(F: np.ndarray, psi: float) -> tuple[float, float, float]:
    """Eq. 4.4: thrust u [N] and roll/pitch commands [rad] realizing F = u R e3 at yaw psi.

    Args:
        F: (3,) force vector u R e3 [N], NED.
        psi: yaw [rad] of the attitude that should realize F.

    Returns:
        (u, phi_d, theta_d). ``theta_d = atan2(.., F3)`` equals the printed arctan for F3 > 0.
    """
    u = float(np.sqrt(F[0] ** 2 + F[1] ** 2 + F[2] ** 2))
    c, s = np.cos(psi), np.sin(psi)
    if u <= 1e-12:
        return 0.0, 0.0, 0.0
    phi = float(np.arcsin(np.clip((s * F[0] - c * F[1]) / u, -1.0, 1.0)))
    theta = float(np.arctan2(c * F[0] + s * F[1], F[2]))
    return u, phi, theta


def _W_inv(eta: np.ndarray) -> np.ndarray:
    """W(eta)^-1 of eq. 2.4 in closed form (eta_dot = W^-1 omega)."""
    phi, theta = eta[0], eta[1]
    cf, sf = np.cos(phi), np.sin(phi)
    ct, tt = np.cos(theta), np.tan(theta)
    return np.array([[1.0, sf * tt, cf * tt], [0.0, cf, -sf], [0.0, sf / ct, cf / ct]])


def _sat(z: np.ndarray, c: float | None) -> tuple[np.ndarray, np.ndarray | float]:
    """Smooth saturation s = c tanh(z/c) (identity for c None) and its slope ds/dz."""
    if c is None:
        return z, 1.0
    th = np.tanh(z / c)
    return c * th, 1.0 - th * th


def _sat_energy(z: np.ndarray, c: float | None) -> float:
    """sum c^2 log cosh(z/c), whose gradient is the saturation s (|z|^2/2 for c None)."""
    if c is None:
        return 0.5 * float(z @ z)
    x = np.abs(z) / c
    return float(c * c * np.sum(x + np.log1p(np.exp(-2.0 * x)) - np.log(2.0)))


def _box_project(x: np.ndarray, x_dot: np.ndarray, bound: float) -> np.ndarray:
    """Zero the components of x_dot that push x outside [-bound, bound] at the boundary."""
    out = (x >= bound) & (x_dot > 0.0) | (x <= -bound) & (x_dot < 0.0)
    return np.where(out, 0.0, x_dot) if out.any() else x_dot


def _yaw_of(R: np.ndarray) -> float:
    """ZYX yaw psi [rad] of R_b^n (eq. 2.2)."""
    return float(np.arctan2(R[1, 0], R[0, 0]))


@dataclass(frozen=True)
class _Outer:
    z1: np.ndarray
    z2: np.ndarray
    F: np.ndarray
    a_hat_dot: float
    d_f_hat_dot: np.ndarray
    u: float
    phi_theta_d: np.ndarray  # raw commands (2,)


@dataclass(frozen=True)
class _Inner:
    z_eta: np.ndarray
    z_omega: np.ndarray
    tau: np.ndarray
    J_v_hat_dot: np.ndarray
    d_tau_hat_dot: np.ndarray


class IOABSC(Controller):
    """Inner-outer loop adaptive backstepping of Ch. 4 (see the module docstring).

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
            ``thesis_exact`` (False; True: every robustness option off unless given),
            ``attitude_reference`` (None or ``t -> (eta_d, eta_d_dot, eta_d_ddot)``).

    Raises:
        ConfigError: unknown option/gain key or invalid value (names the key).
    """

    name = "ioabsc"
    needs_truth = False

    _OPTIONS = (
        "m_hat0_factor",
        "J_hat0_factor",
        "projection",
        "a_min",
        "filter_bandwidth",
        "filter_damping",
        "raw_attitude_error",
        "differentiator",
        "attitude_reference",
        "a_max",
        "d_f_max",
        "d_tau_max",
        "tilt_max",
        "tilt_rate_max",
        "z1_max",
        "z_eta_max",
        "yaw_in_eq44",
        "thesis_exact",
    )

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
        self._filt = slice(_FILT0, _FILT0 + self.filter.n_states)
        self._pc = _FILT0 + self.filter.n_states
        self.n_xc = self._pc + 1
        self.projection_count = 0
        self._cache = None

    # ------------------------------------------------------------------ state
    def x0(self) -> np.ndarray:
        """a_hat(0) = 1/(0.7 m), J_v_hat(0) = 0.6 J_v, d_hat = 0, filter at rest (Sec. 4.4)."""
        xc = np.zeros(self.n_xc)
        xc[_A] = 1.0 / (self.m_hat0_factor * self.m_nominal)
        xc[_JV] = self.J_hat0_factor * Jv_from_J(0.5 * (self.J_nominal + self.J_nominal.T))
        xc[self._filt] = self.filter.x0()
        return xc

    def x0_for(self, t: float, y: VehicleState, r: Reference) -> np.ndarray:
        """x0 with the differentiator started at the attitude command of (t, y, r), at rest.

        Without it the differentiator starts at zero and, at a far-away start (Sec. 4.4:
        3 m), the observer differentiator's initial error reaches the rate and the
        acceleration outputs with gains 3 w and 3 w^2 (peaking).
        """
        xc = self.x0()
        xc[self._filt] = self.filter.x0(self._outer(xc, y, r).phi_theta_d)
        return xc

    def estimates(self, xc: np.ndarray) -> dict[str, np.ndarray]:
        """a_hat [1/kg], m_hat [kg], d_f_hat [m/s^2] NED, J_v_hat, J_hat (3,3), d_tau_hat [N m],
        phi_theta_d / phi_theta_d_dot (filtered roll/pitch command [rad], [rad/s]),
        projection_count."""
        return {
            "a_hat": np.float64(xc[_A]),
            "m_hat": np.float64(1.0 / xc[_A]) if xc[_A] != 0 else np.float64(np.inf),
            "d_f_hat": xc[_DF].copy(),
            "J_v_hat": xc[_JV].copy(),
            "J_hat": J_from_Jv(xc[_JV]),
            "d_tau_hat": xc[_DT].copy(),
            "phi_theta_d": xc[_FILT0 : _FILT0 + 2].copy(),
            "phi_theta_d_dot": xc[_FILT0 + 2 : _FILT0 + 4].copy(),
            "projection_count": np.float64(xc[self._pc]),
        }

    # ------------------------------------------------------------ outer loop
    def _outer(self, xc: np.ndarray, y: VehicleState, r: Reference) -> _Outer:
        k1, k2 = self.k1, self.k2
        a_hat = xc[_A]
        d_f_hat = xc[_DF]
        z1 = y.p - r.p  # eq. 4.5
        if self.z1_max is None:
            z2 = y.v - r.v + k1 * z1  # eq. 4.7
            F = (GRAVITY * _E3 + d_f_hat - r.a + (1.0 - k1 * k1) * z1 + (k1 + k2) * z2) / a_hat
        else:  # saturated position error (module docstring); = eq. 4.16 for small z1
            s1, ds1 = _sat(z1, self.z1_max)
            e_v = y.v - r.v
            z2 = e_v + k1 * s1
            F = (GRAVITY * _E3 + d_f_hat - r.a + k1 * ds1 * e_v + s1 + k2 * z2) / a_hat
        a_hat_dot = -self.lam * float(z2 @ F)  # eq. 4.14 (corrected: estimate law)
        if self.projection:  # keep a_min <= a_hat (<= a_max)
            if (a_hat <= self.a_min and a_hat_dot < 0.0) or (
                self.a_max is not None and a_hat >= self.a_max and a_hat_dot > 0.0
            ):
                a_hat_dot = 0.0
        d_f_hat_dot = self.k_df * z2  # eq. 4.14 (corrected: estimate law)
        if self.projection and self.d_f_max is not None:
            d_f_hat_dot = _box_project(d_f_hat, d_f_hat_dot, self.d_f_max)
        psi = r.psi if self.yaw_in_eq44 == "desired" else _yaw_of(y.R)
        u, phi_d, theta_d = force_to_thrust_attitude(F, psi)  # eq. 4.4
        return _Outer(z1, z2, F, a_hat_dot, d_f_hat_dot, u, np.array([phi_d, theta_d]))

    def force_command(self, t: float, xc: np.ndarray, y: VehicleState, r: Reference) -> np.ndarray:
        """The outer-loop force F = u R e3 of eq. 4.16 [N], NED (for a perfect inner loop)."""
        return self._outer(xc, y, r).F

    # ------------------------------------------------------------ inner loop
    def _attitude_reference(self, t, xc, r, outer: _Outer):
        """(eta_d, eta_d_dot, eta_d_ddot), each (3,), as used by the inner loop."""
        if self.attitude_reference is not None:
            eta_d, eta_d_dot, eta_d_ddot = self.attitude_reference(t)
            return (np.asarray(eta_d, float), np.asarray(eta_d_dot, float),
                    np.asarray(eta_d_ddot, float))
        val, rate, acc = self.filter.outputs(xc[self._filt], outer.phi_theta_d)
        if self.raw_attitude_error:
            val = outer.phi_theta_d
        eta_d = np.array([val[0], val[1], r.psi])
        eta_d_dot = np.array([rate[0], rate[1], r.psi_dot])
        eta_d_ddot = np.array([acc[0], acc[1], r.psi_ddot])
        return eta_d, eta_d_dot, eta_d_ddot

    def _errors(self, y: VehicleState, eta_d: np.ndarray, eta_d_dot: np.ndarray):
        eta = euler_zyx_from_R(y.R)
        z_eta = eta - eta_d  # eq. 4.31
        z_eta[2] = wrap_angle(z_eta[2])
        s_eta, ds_eta = _sat(z_eta, self.z_eta_max)  # s_eta = z_eta without saturation
        W = W_of_eta(eta)
        sigma = eta_d_dot - self.k_eta * s_eta
        z_omega = y.omega - W @ sigma  # eq. 4.32
        return eta, W, z_eta, s_eta, ds_eta, sigma, z_omega

    def _inner(self, t, xc, y: VehicleState, r: Reference, outer: _Outer) -> _Inner:
        k_eta = self.k_eta
        eta_d, eta_d_dot, eta_d_ddot = self._attitude_reference(t, xc, r, outer)
        eta, W, z_eta, s_eta, ds_eta, sigma, z_omega = self._errors(y, eta_d, eta_d_dot)
        W_inv = _W_inv(eta)
        eta_dot = W_inv @ y.omega  # eq. 4.3c
        W_dot = W_dot_of_eta(eta, eta_dot)
        if self.z_eta_max is None:  # eq. 4.35
            omega_bar_d = (W_dot @ sigma + W @ (eta_d_ddot + k_eta * k_eta * z_eta)
                           - k_eta * z_omega)
        else:  # saturated attitude error (module docstring); = eq. 4.35 for small z_eta
            omega_bar_d = (W_dot @ sigma + W @ (eta_d_ddot + k_eta * k_eta * ds_eta * s_eta)
                           - k_eta * W @ (ds_eta * (W_inv @ z_omega)))
        Y = Phi(y.omega) + Psi(omega_bar_d)  # eq. 4.36
        W_inv_T_z = W_inv.T @ s_eta
        tau = -self.k_omega * z_omega - W_inv_T_z + Y @ xc[_JV] - xc[_DT]  # eq. 4.41
        J_v_hat_dot = -self.Gamma * (Y.T @ z_omega)  # eq. 4.43 (corrected)
        d_tau_hat_dot = self.Upsilon * z_omega  # eq. 4.43 (corrected)
        if self.projection and self.d_tau_max is not None:
            d_tau_hat_dot = _box_project(xc[_DT], d_tau_hat_dot, self.d_tau_max)
        return _Inner(z_eta, z_omega, tau, J_v_hat_dot, d_tau_hat_dot)

    # --------------------------------------------------------------- interface
    def _loops(self, t: float, xc: np.ndarray, y: VehicleState, r: Reference):
        """(outer, inner) terms; the last evaluation is reused when ``output`` and
        ``derivative`` are called with the same (t, xc, y, r) (same objects, same xc values)."""
        c = self._cache
        if c is not None and c[0] == t and c[1] is y and c[2] is r and np.array_equal(c[3], xc):
            return c[4], c[5]
        outer = self._outer(xc, y, r)
        inner = self._inner(t, xc, y, r, outer)
        self._cache = (t, y, r, np.array(xc, dtype=float), outer, inner)
        return outer, inner

    def output(self, t: float, xc: np.ndarray, y: VehicleState, r: Reference,
               truth: Truth | None = None) -> Command:
        """Thrust u = |F| [N] (eq. 4.4) and torque tau (eq. 4.41) [N m], FRD."""
        outer, inner = self._loops(t, xc, y, r)
        return Command(u=outer.u, tau_frd=inner.tau.copy())

    def derivative(self, t: float, xc: np.ndarray, y: VehicleState, r: Reference,
                   truth: Truth | None = None) -> np.ndarray:
        """xc_dot: adaptive laws 4.14 and 4.43 (corrected) and the differentiator ODE."""
        outer, inner = self._loops(t, xc, y, r)
        xc_dot = np.zeros(self.n_xc)
        xc_dot[_A] = outer.a_hat_dot
        xc_dot[_DF] = outer.d_f_hat_dot
        xc_dot[_JV] = inner.J_v_hat_dot
        xc_dot[_DT] = inner.d_tau_hat_dot
        xc_dot[self._filt] = self.filter.derivative(xc[self._filt], outer.phi_theta_d)
        return xc_dot

    def post_step(self, t: float, xc: np.ndarray) -> np.ndarray:
        """Projection: clamp a_hat to [a_min, a_max] and d_f_hat, d_tau_hat to their boxes
        after the step; counts the steps at which a bound was reached."""
        if not self.projection:
            return xc
        a_hi = np.inf if self.a_max is None else self.a_max
        df_hi = np.inf if self.d_f_max is None else self.d_f_max
        dt_hi = np.inf if self.d_tau_max is None else self.d_tau_max
        at_bound = (
            xc[_A] <= self.a_min
            or xc[_A] >= a_hi
            or np.any(np.abs(xc[_DF]) >= df_hi)
            or np.any(np.abs(xc[_DT]) >= dt_hi)
        )
        if not at_bound:
            return xc
        xc = xc.copy()
        xc[_A] = min(max(xc[_A], self.a_min), a_hi)
        xc[_DF] = np.clip(xc[_DF], -df_hi, df_hi)
        xc[_DT] = np.clip(xc[_DT], -dt_hi, dt_hi)
        xc[self._pc] += 1.0
        self.projection_count += 1
        return xc

    # --------------------------------------------------------------- Lyapunov
    def lyapunov_outer(self, t: float, xc: np.ndarray, y: VehicleState, r: Reference,
                       truth: Truth) -> float:
        """V_2 of eq. 4.11 with the true a and d_f."""
        z1 = y.p - r.p
        s1, _ = _sat(z1, self.z1_max)
        z2 = y.v - r.v + self.k1 * s1
        d_f_tilde = np.asarray(truth.d_f) - xc[_DF]
        a_tilde = truth.a - xc[_A]
        return float(_sat_energy(z1, self.z1_max) + 0.5 * z2 @ z2
                     + 0.5 / self.k_df * d_f_tilde @ d_f_tilde + 0.5 / self.lam * a_tilde**2)

    def lyapunov_inner(self, t: float, xc: np.ndarray, y: VehicleState, r: Reference,
                       truth: Truth) -> float:
        """V_omega,2 of eq. 4.39 (with Upsilon^-1, see errata) with the true J and d_tau."""
        outer = self._outer(xc, y, r)
        eta_d, eta_d_dot, _ = self._attitude_reference(t, xc, r, outer)
        _, _, z_eta, _, _, _, z_omega = self._errors(y, eta_d, eta_d_dot)
        J_v_tilde = Jv_from_J(truth.J) - xc[_JV]
        d_tau_tilde = np.asarray(truth.d_tau) - xc[_DT]
        return float(_sat_energy(z_eta, self.z_eta_max)
                     + 0.5 * z_omega @ np.asarray(truth.J) @ z_omega
                     + 0.5 * J_v_tilde @ (J_v_tilde / self.Gamma)
                     + 0.5 * d_tau_tilde @ (d_tau_tilde / self.Upsilon))

    def lyapunov(self, t: float, xc: np.ndarray, y: VehicleState, r: Reference,
                 truth: Truth) -> float:
        """V_2 + V_omega,2. Each part is proven non-increasing under its own loop's
        assumption (perfect inner loop / exact attitude-reference derivatives), not the sum."""
        return self.lyapunov_outer(t, xc, y, r, truth) + self.lyapunov_inner(t, xc, y, r, truth)
