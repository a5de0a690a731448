"""The part ABSC (Sec. 5.2-5.3) and modified ABSC (Sec. 5.4) share: adaptive state and guards.

Both designs adapt the same quantities with the same laws for the translational part
(``backstepping_common.mass_and_thrust_rates``) and the inertia / torque-disturbance
part (:func:`inertia_and_torque_rates`), and keep them in the same state layout::

    xc = [w = a_hat u, a_hat, d_f_hat (3), J_v_hat (6), d_tau_hat (3),
          variant states (n_variant), proj_a_time, proj_u_time, proj_d_time]

(``XC_*`` below). They differ only in how omega_d_dot is obtained (a filter state or
an integrated omega_d), i.e. in the variant states and in the torque.

Parameter row (``AdaptiveBackstepping.params``), float64, head shared by both
designs (``P_*``; each design appends its columns from ``P_HEAD_SIZE`` = 46 on)::

    0 k1, 1 k2, 2 k3, 3 k_df, 4 lambda, 5 k_dtau, 6 k_psi1, 7:10 k4 (diag),
    10:16 Gamma (diag), 16 k_bar (derived from k1, k2, k3, k_df; Sec. 5.4),
    17 projection (0/1), 18 a_hat_min [1/kg], 19 a_hat_max [1/kg], 20 u_min [N],
    21 u_max [N], 22 d_f_max [m/s^2], 23 d_tau_max [N m], 24:30 J_v_lo, 30:36 J_v_hi
    [kg m^2] (the inertia box), 36 m_nominal [kg], 37:46 J_nominal (row-major) [kg m^2]

The compiled pieces here (:func:`a_hat_u`, :func:`inertia_and_torque_rates`,
:func:`write_flags`, :func:`project_estimates`, :func:`estimation_energy`) are called
by the per-vehicle ``_law`` of both designs; the base class
:class:`AdaptiveBackstepping` is their shared object view (option checks, initial
state, estimates, parameter row).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from controllers import backstepping_common as bc
from controllers.base import KernelController
from controllers.bounds import project_rate
from controllers.regressors import (
    J_from_Jv,
    Jv_from_J,
    inertia_estimate_energy,
    regressor_t_times,
)
from uam_pin.errors import ConfigError
from uam_pin.jit import njit
from uam_pin.rotations import sub3, vec3
from uam_pin.types import CMD_SIZE, TRUTH_D_F, TRUTH_D_TAU, TRUTH_J, TRUTH_M

__all__ = ["AdaptiveBackstepping", "a_hat_u", "inertia_and_torque_rates", "project_estimates",
           "estimation_energy", "write_flags"]

#: State columns (module docstring).
XC_W, XC_A_HAT, XC_D_F, XC_J_V, XC_D_TAU, XC_VARIANT = 0, 1, 2, 5, 11, 14

#: Parameter-row head (module docstring).
P_K1, P_K2, P_K3, P_K_DF, P_LAMBDA, P_K_DTAU, P_K_PSI1, P_K4, P_GAMMA = (
    0, 1, 2, 3, 4, 5, 6, 7, 10)
P_K_BAR, P_PROJECTION, P_A_HAT_MIN, P_A_HAT_MAX, P_U_MIN, P_U_MAX = 16, 17, 18, 19, 20, 21
P_D_F_MAX, P_D_TAU_MAX, P_J_V_LO, P_J_V_HI, P_M_NOMINAL, P_J_NOMINAL = 22, 23, 24, 30, 36, 37
P_HEAD_SIZE = 46


@njit(cache=True)
def a_hat_u(xc, p):
    """(a_hat [1/kg], u [N]) of the state, clipped to the projection bounds if enabled.

    The thrust state is ``w = xc[0] = a_hat u`` [m/s^2]: eq. 5.15 is literally
    ``d(a_hat u)/dt = e3^T R^T s``, so w evolves smoothly even when a_hat moves
    fast (a forward-Euler step of (a_hat, u) separately breaks a_hat u by
    dt^2 a_hat_dot u_dot per step, which collapses the thrust at the 1 kHz
    sampled rate). u = w / a_hat is an output. The law is evaluated at the projected
    values (an RK4 stage may overshoot a bound).
    """
    a_hat, w = xc[XC_A_HAT], xc[XC_W]
    if p[P_PROJECTION] != 0.0:
        a_hat = min(max(a_hat, p[P_A_HAT_MIN]), p[P_A_HAT_MAX])
        w = min(max(w, a_hat * p[P_U_MIN]), a_hat * p[P_U_MAX])
    return a_hat, w / a_hat


@njit(cache=True)
def _thrusts(XC, p):
    """u [N] of each row of a state history (N, n_xc) (for ``estimates``)."""
    out = np.empty(XC.shape[0])
    for k in range(XC.shape[0]):
        out[k] = a_hat_u(XC[k], p)[1]
    return out


@njit(cache=True)
def inertia_and_torque_rates(xc, p, Y, z4, xcd):
    """The inner adaptive laws, projected, written into ``xcd[5:14]``; returns whether a box acted.

    ``J_v_hat_dot = -Gamma Y^T z4`` (eqs. 5.33, 5.84a) kept in the inertia box
    [J_v_lo, J_v_hi] and ``d_tau_hat_dot = k_dtau z4`` (eqs. 5.33, 5.84b sign corrected)
    kept in ``|d_tau_hat_i| <= d_tau_max``. Y: the 18-entry regressor, z4: 3-sequence.
    """
    proj = p[P_PROJECTION] != 0.0
    YTz4 = regressor_t_times(Y, z4)
    acted = False
    for i in range(6):
        rate, a = project_rate(xc[XC_J_V + i], -p[P_GAMMA + i] * YTz4[i], p[P_J_V_LO + i],
                               p[P_J_V_HI + i], proj)
        xcd[XC_J_V + i] = rate
        acted = acted or a
    bound = p[P_D_TAU_MAX]
    for i in range(3):
        rate, a = project_rate(xc[XC_D_TAU + i], p[P_K_DTAU] * z4[i], -bound, bound, proj)
        xcd[XC_D_TAU + i] = rate
        acted = acted or a
    return acted


@njit(cache=True)
def write_flags(xcd, act_a, act_u, act_d):
    """The three projection-time rates (1 while a projection acts), the last columns of xc_dot."""
    n = xcd.shape[0]
    xcd[n - 3] = 1.0 if act_a else 0.0
    xcd[n - 2] = 1.0 if act_u else 0.0
    xcd[n - 1] = 1.0 if act_d else 0.0


@njit(cache=True)
def project_estimates(xc, p):
    """Clip the shared estimates into their bounds after a step (RK4 overshoot), in place."""
    if p[P_PROJECTION] == 0.0:
        return
    xc[XC_A_HAT] = min(max(xc[XC_A_HAT], p[P_A_HAT_MIN]), p[P_A_HAT_MAX])
    xc[XC_W] = min(max(xc[XC_W], xc[XC_A_HAT] * p[P_U_MIN]), xc[XC_A_HAT] * p[P_U_MAX])
    for i in range(3):
        xc[XC_D_F + i] = min(max(xc[XC_D_F + i], -p[P_D_F_MAX]), p[P_D_F_MAX])
        xc[XC_D_TAU + i] = min(max(xc[XC_D_TAU + i], -p[P_D_TAU_MAX]), p[P_D_TAU_MAX])
    for i in range(6):
        xc[XC_J_V + i] = min(max(xc[XC_J_V + i], p[P_J_V_LO + i]), p[P_J_V_HI + i])


@njit(cache=True)
def estimation_energy(xc, tr, p, a_hat):
    """The estimation-error terms of the Lyapunov functions of Theorems 5.3.1 and 5.4.x.

    Returns ``(E_f, E_J, E_tau, a_tilde, d_f_tilde)`` with
    ``E_f = a_tilde^2 / (2 lambda) + |d_f_tilde|^2 / (2 k_df)``,
    ``E_J = J_v_tilde^T Gamma^-1 J_v_tilde / 2``, ``E_tau = |d_tau_tilde|^2 / (2 k_dtau)``
    (tildes: truth row minus estimate; a_tilde with the projected a_hat).
    """
    a_tilde = 1.0 / tr[TRUTH_M] - a_hat
    d_f_tilde = sub3(vec3(tr, TRUTH_D_F), vec3(xc, XC_D_F))
    d_tau_tilde = sub3(vec3(tr, TRUTH_D_TAU), vec3(xc, XC_D_TAU))
    E_J = inertia_estimate_energy(tr[TRUTH_J:TRUTH_J + 9], xc[XC_J_V:XC_J_V + 6],
                                  p[P_GAMMA:P_GAMMA + 6])
    E_f = (a_tilde * a_tilde / (2.0 * p[P_LAMBDA])
           + (d_f_tilde[0] * d_f_tilde[0] + d_f_tilde[1] * d_f_tilde[1]
              + d_f_tilde[2] * d_f_tilde[2]) / (2.0 * p[P_K_DF]))
    E_tau = (d_tau_tilde[0] * d_tau_tilde[0] + d_tau_tilde[1] * d_tau_tilde[1]
             + d_tau_tilde[2] * d_tau_tilde[2]) / (2.0 * p[P_K_DTAU])
    return E_f, E_J, E_tau, a_tilde, d_f_tilde


class AdaptiveBackstepping(KernelController):
    """Base of ``ABSC`` and ``ABSCModified``: their shared object view.

    Subclasses set ``n_variant``, ``BATCH_LAW``, ``_law_kernel`` (the module's per-vehicle
    ``_law``) and ``_variant_params()`` (the parameter columns after ``P_HEAD_SIZE``).
    """

    #: number of variant-specific states after d_tau_hat
    n_variant: int = 0
    _law_kernel: Callable

    def _init_adaptive(
        self,
        m_nominal,
        J_nominal,
        *,
        mass_factor0,
        inertia_factor0,
        projection,
        a_hat_min,
        a_hat_max,
        u_min,
        u_max,
        d_f_max,
        d_tau_max,
        inertia_factor_max,
    ) -> None:
        """Check and store the options both designs share (after ``self.gains``).

        a_hat(0) = 1/(mass_factor0 m), J_v_hat(0) = inertia_factor0 J_v (Sec. 4.4);
        a_hat in [a_hat_min, a_hat_max] (default [1/(3m), 3/m]); u in [u_min, u_max]
        (default [0.05, 2] m g); boxes for d_f_hat, d_tau_hat and J_v_hat.
        """
        m_nominal = float(m_nominal)
        J_nominal = np.asarray(J_nominal, dtype=float)
        if not (np.isfinite(m_nominal) and m_nominal > 0) or J_nominal.shape != (3, 3):
            raise ConfigError(f"{self.name}: need m_nominal > 0 and a (3, 3) J_nominal")
        for key, val in (("mass_factor0", mass_factor0), ("inertia_factor0", inertia_factor0)):
            if not (np.isfinite(val) and val > 0):
                raise ConfigError(f"{self.name}: option {key!r} must be > 0, got {val!r}")
        self.m_nominal = m_nominal
        self.J_nominal = J_nominal
        self.a_hat0 = 1.0 / (mass_factor0 * m_nominal)
        self.J_v_hat0 = inertia_factor0 * Jv_from_J(J_nominal)
        self.projection = bool(projection)
        self.a_hat_min = 1.0 / (3.0 * m_nominal) if a_hat_min is None else float(a_hat_min)
        self.a_hat_max = 3.0 / m_nominal if a_hat_max is None else float(a_hat_max)
        if not 0.0 < self.a_hat_min < self.a_hat0 < self.a_hat_max:
            raise ConfigError(
                f"{self.name}: need 0 < a_hat_min < a_hat(0) = {self.a_hat0:.4g} < a_hat_max, "
                f"got a_hat_min={self.a_hat_min!r}, a_hat_max={self.a_hat_max!r}"
            )
        self.u_min = 0.05 * m_nominal * bc.GRAVITY if u_min is None else float(u_min)
        self.u_max = 2.0 * m_nominal * bc.GRAVITY if u_max is None else float(u_max)
        if not self.u_max > self.u_min:
            raise ConfigError(f"{self.name}: need u_max > u_min")
        self.d_f_max, self.d_tau_max = float(d_f_max), float(d_tau_max)
        if not (self.d_f_max > 0 and self.d_tau_max > 0):
            raise ConfigError(f"{self.name}: d_f_max and d_tau_max must be > 0")
        if not (np.isfinite(inertia_factor_max) and inertia_factor_max > 1.0):
            raise ConfigError(f"{self.name}: inertia_factor_max must be > 1")
        self.J_v_lo, self.J_v_hi = bc.inertia_box(
            Jv_from_J(J_nominal), self.J_v_hat0, float(inertia_factor_max)
        )
        g = self.gains
        self.k_bar = bc.backstepping_constants(g["k1"], g["k2"], g["k3"], g["k_df"])[3]

    @property
    def k_bar(self) -> float:
        """k_bar of Sec. 5.4, a column of the parameter row. The one attribute that may be
        set after construction (a test sets the printed value): the row is then rebuilt."""
        return self._k_bar

    @k_bar.setter
    def k_bar(self, value: float) -> None:
        self._k_bar = float(value)
        self._params_row = None

    # ------------------------------------------------------------------ kernels
    def _build_params(self) -> np.ndarray:
        """The parameter row: the ``P_*`` head (module docstring), then the variant's columns."""
        g = self.gains
        return np.concatenate((
            [g["k1"], g["k2"], g["k3"], g["k_df"], g["lambda"], g["k_dtau"], g["k_psi1"]],
            np.reshape(g["k4"], 3), np.reshape(g["Gamma"], 6),
            [self.k_bar, float(self.projection), self.a_hat_min, self.a_hat_max, self.u_min,
             self.u_max, self.d_f_max, self.d_tau_max],
            self.J_v_lo, self.J_v_hi, [self.m_nominal], self.J_nominal.reshape(9),
            self._variant_params(),
        )).astype(float)

    def _variant_params(self) -> list[float]:
        return []

    def _law_at(self, t, xc, y, r, truth=None):
        """(the law's terms tuple, cmd row, xc_dot) at one vehicle."""
        k1 = self._rows(t, xc, y, r, truth)
        cmd, xcd = np.empty(CMD_SIZE), np.empty(k1.XC.shape[1])
        tm = self._law_kernel(float(t), k1.XC[0], k1.Y[0], k1.REF[0], k1.TR[0], k1.P[0], cmd, xcd)
        return tm, cmd, xcd

    # ------------------------------------------------------------------ state
    def x0(self) -> np.ndarray:
        xc = np.zeros(17 + self.n_variant)
        xc[XC_W] = bc.GRAVITY  # w(0) = a_hat(0) u(0) = g, i.e. u(0) = g / a_hat(0)
        xc[XC_A_HAT] = self.a_hat0
        xc[XC_J_V:XC_J_V + 6] = self.J_v_hat0
        return xc

    def estimates(self, xc: np.ndarray) -> dict[str, np.ndarray]:
        """The shared estimates and projection counters (subclasses add their own).

        ``xc`` is one state (n_xc,) or a history (N, n_xc); each entry keeps the
        leading axes (a scalar estimate is a 0-d array, or (N,)).
        """
        xc = np.asarray(xc, dtype=float)
        p = XC_VARIANT + self.n_variant
        u = _thrusts(np.ascontiguousarray(xc.reshape(-1, xc.shape[-1])), self.params().copy())
        return {
            "u": u.reshape(xc.shape[:-1]),
            "a_hat": xc[..., XC_A_HAT].copy(),
            "d_f_hat": xc[..., XC_D_F:XC_D_F + 3].copy(),
            "J_v_hat": xc[..., XC_J_V:XC_J_V + 6].copy(),
            "J_hat": J_from_Jv(xc[..., XC_J_V:XC_J_V + 6]),
            "d_tau_hat": xc[..., XC_D_TAU:XC_D_TAU + 3].copy(),
            "proj_a_time": xc[..., p].copy(),
            "proj_u_time": xc[..., p + 1].copy(),
            "proj_d_time": xc[..., p + 2].copy(),
        }

    def a_hat_u(self, xc: np.ndarray) -> tuple[float, float]:
        """(a_hat [1/kg], u [N]) of the state (the kernel :func:`a_hat_u`)."""
        a, u = a_hat_u(np.ascontiguousarray(xc, dtype=float), self.params().copy())
        return float(a), float(u)

    @staticmethod
    def J_hat(xc: np.ndarray) -> np.ndarray:
        """(3, 3) inertia estimate of the state."""
        return J_from_Jv(xc[XC_J_V:XC_J_V + 6])
