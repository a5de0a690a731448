"""The known-model backstepping of the baselines of Sec. 5.6 (AKBSC, UDBSC, DOBSC), once.

The three baselines fly the same law, :func:`known_model_law`: the ABSC structure of
Sec. 5.2-5.3 (``controllers.backstepping_common``) with a *given* model (a, J, d_f,
d_tau) instead of estimates, and an algebraic omega_d_dot. They differ only in where
the model comes from (the truth, the nominal parameters, an observer) and in their extra
states. This module holds that law, their common kernel pieces (:func:`known_model_step`,
:func:`known_model_lyapunov_of`, :func:`known_model_project`), the head of their parameter
rows (``P_*`` below, the design's columns follow from ``P_HEAD_SIZE`` on) and their
shared object view :class:`KnownModelController` (as ``controllers.adaptive_backstepping``
does for ABSC and modified ABSC).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from controllers.backstepping_common import (
    GRAVITY,
    TABLE_5_1,
    PositionTerms,
    cross_term_z3,
    nominal_rates,
    omega_d_dot_absc,
    omega_d_position,
    omega_d_yaw,
    position_terms,
    rotation_of,
    yaw_row,
)
from controllers.base import KernelController
from controllers.bounds import project_rate
from controllers.gains import resolve_gains
from uam_pin.errors import ConfigError
from uam_pin.jit import njit
from uam_pin.rotations import cross3, dot3, mat_vec, sub3, vec3, wrap
from uam_pin.types import (
    REF_PSI,
    REF_PSI_DDOT,
    REF_PSI_DOT,
    STATE_ETA,
    STATE_OMEGA,
    TRUTH_J,
    truth_row,
)

__all__ = [
    "BASELINE_GAINS",
    "KnownModelTerms",
    "KnownModelController",
    "known_model_law",
    "known_model_lyapunov",
    "known_model_step",
    "known_model_lyapunov_of",
    "known_model_project",
]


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
#: columns from ``P_HEAD_SIZE`` on.
P_K1, P_K2, P_K3, P_K4, P_K_PSI1, P_GAMMA4 = 0, 1, 2, 3, 6, 7
P_U_MIN, P_PROJECTION, P_M_NOMINAL, P_J_NOMINAL, P_HEAD_SIZE = 8, 9, 10, 11, 20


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
    z4 = sub3(omega, omega_d)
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
    """The baselines' common step: :func:`known_model_law` with the ``P_*`` gains of ``p``.

    Writes ``cmd = [u, tau]`` and ``xcd[0:2] = [u_dot, projection acted (0/1)]`` (the state
    head ``xc = [u, proj_u_time, ...]``) and returns the law's terms.
    """
    tm = known_model_law(y, ref, xc[0], a_c, J_c, d_f_c, d_tau_c, p[P_K1], p[P_K2], p[P_K3],
                         vec3(p, P_K4), p[P_K_PSI1], p[P_GAMMA4], p[P_U_MIN],
                         p[P_PROJECTION] != 0.0)
    tau = tm[13]
    cmd[0] = xc[0]
    cmd[1], cmd[2], cmd[3] = tau[0], tau[1], tau[2]
    xcd[0] = tm[11]
    xcd[1] = 1.0 if tm[12] else 0.0
    return tm


@njit(cache=True)
def known_model_lyapunov_of(tm, tr, p):
    """(V, dissipation) of :func:`known_model_lyapunov`: ``P_*`` gains of p, J of the truth."""
    return known_model_lyapunov(tm, tr[TRUTH_J:TRUTH_J + 9], p[P_K1], p[P_K2], p[P_K3],
                                vec3(p, P_K4), p[P_K_PSI1], p[P_GAMMA4])


@njit(cache=True)
def known_model_project(xc, p):
    """Clip u at its floor after a step (projection overshoot of RK4), in place."""
    if p[P_PROJECTION] != 0.0 and xc[0] < p[P_U_MIN]:
        xc[0] = p[P_U_MIN]


class KnownModelController(KernelController):
    """Object view shared by AKBSC, UDBSC and DOBSC over their batch kernels.

    State ``xc = [u, proj_u_time, *extra]``; parameter row ``[P_* head, *design]``.
    Subclasses set ``n_extra`` (or an instance attribute), ``_law_kernel`` (the module's
    per-vehicle ``_law``), ``_model_kernel`` (its ``_model(xc, tr, p) -> (a_c, J_c,
    d_f_c, d_tau_c)``), ``BATCH_LAW`` and ``_design_params()`` (the columns after the head).
    """

    n_extra = 0
    _law_kernel: Callable
    _model_kernel: Callable

    def _init_common(self, m_nominal, J_nominal, gains, projection, u_min):
        self.gains = resolve_gains(BASELINE_GAINS, gains, self.name)
        m_nominal = float(m_nominal)
        J_nominal = np.asarray(J_nominal, dtype=float)
        if not (np.isfinite(m_nominal) and m_nominal > 0) or J_nominal.shape != (3, 3):
            raise ConfigError(f"{self.name}: need m_nominal > 0 and a (3, 3) J_nominal")
        self.m_nominal = m_nominal
        self.J_nominal = J_nominal
        self.projection = bool(projection)
        self.u_min = 0.05 * m_nominal * GRAVITY if u_min is None else float(u_min)

    def _build_params(self) -> np.ndarray:
        """The parameter row: the ``P_*`` head, then the design's columns (module docstring)."""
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

    def terms(self, t, xc, y, r, truth=None):
        """(KnownModelTerms, model, xc_dot) at (t, xc, y, r, truth): the law's own terms."""
        k1 = self._rows(t, xc, y, r, truth)
        cmd, xcd = np.empty(4), np.empty(k1.XC.shape[1])
        tm = self._law_kernel(float(t), k1.XC[0], k1.Y[0], k1.REF[0], k1.TR[0], k1.P[0], cmd, xcd)
        return KnownModelTerms.of(tm), self._model_of(k1.XC[0], k1.TR[0], k1.P[0]), xcd

    def model(self, t, xc, y, r, truth):
        """(a_c [1/kg], J_c (3, 3), d_f_c (3,), d_tau_c (3,)): the model the law uses."""
        if self.needs_truth:
            self._check_truth(truth)
        XC = np.ascontiguousarray(xc, dtype=float)
        return self._model_of(XC, truth_row(truth), self.params().copy())

    def _model_of(self, xc, tr, p):
        a_c, J_c, d_f_c, d_tau_c = self._model_kernel(xc, tr, p)
        return float(a_c), np.array(J_c).reshape(3, 3), np.array(d_f_c), np.array(d_tau_c)

    def estimates(self, xc: np.ndarray) -> dict[str, np.ndarray]:
        """u and proj_u_time of ``xc`` (n_xc,) or a history (N, n_xc) (same leading axes)."""
        xc = np.asarray(xc, dtype=float)
        return {"u": xc[..., 0].copy(), "proj_u_time": xc[..., 1].copy()}
