"""DOBSC: backstepping with a disturbance observer and mis-known parameters (Sec. 5.6).

The thesis cites its DOBSC ([1]) without equations; this is our design. The
vehicle law is ``known_model.known_model_law`` (the Sec. 5.2-5.3
structure with a fixed model and algebraic omega_d_dot) with the model

    a_c = 1 / ((1 - mass_error) m_nominal),   J_c = (1 - inertia_error) J_nominal,
    d_f_c = d_f_hat,   d_tau_c = d_tau_hat      (observer outputs)

with ``mass_error = 0.15`` and ``inertia_error = 0.10`` by default, as Sec. 5.6
says (the controller knows the bare UAM-V, not the UAM: 15 % light, 10 % off in
inertia). It never reads the truth or the arm.

Disturbance observer: an extended-state observer (ESO), one per channel. Write
the plant with the *model* parameters and a lumped disturbance::

    v_dot = g e3 - a_c u R e3 + D_f,          D_f   = d_f + (a_c - a) u R e3
    J_c omega_dot = -omega x J_c omega + tau + D_tau,
    D_tau = J_c omega_dot + omega x J_c omega - tau   (= d_tau when J_c = J)

and estimate (v, D_f) and (omega, D_tau) from the measured v and omega::

    v_hat_dot   = g e3 - a_c u R e3 + d_f_hat + 2 w_f (v - v_hat),   d_f_hat_dot = w_f^2 (v - v_hat)
    omega_hat_dot = J_c^-1 (-omega x J_c omega + tau + d_tau_hat) + 2 w_tau (omega - omega_hat),
    d_tau_hat_dot = w_tau^2 J_c (omega - omega_hat)

(tau = the torque this controller commands). With e_v = v - v_hat and
e_f = D_f - d_f_hat, the errors obey the *linear* system (exactly, tested)::

    e_v_dot = e_f - 2 w_f e_v,     e_f_dot = D_f_dot - w_f^2 e_v

(and the same for J_c e_omega, e_tau), whose characteristic polynomial is
(s + w_f)^2: critically damped, both poles at -w_f.

Stability argument. For constant D (a constant disturbance and, for D_f, a
constant thrust vector u R e3, e.g. hover), (e_v, e_f) -> 0 exponentially at rate
w_f: the estimate converges to the lumped disturbance (to d_f and d_tau
themselves when the parameters are exact). For slowly varying D the error system
is input-to-state stable: the transfer from D_dot to e_f is
(s + 2 w_f) / (s + w_f)^2, of DC gain 2 / w_f, so a slowly varying D leaves
|e_f| ~ 2 |D_dot| / w_f. The backstepping law with an exact model has
``V_dot = -sum k_i |z_i|^2`` (see ``known_model_law``); the estimation error
enters it linearly (through z2_dot, hence z3, sigma and the torque), so the
closed loop is a cascade of an exponentially stable error system driving a
uniformly exponentially stable tracking system: the tracking errors converge to
zero when e does and are ultimately bounded by O(sup|D_dot| / w) otherwise. The
result is local: the torque-channel lumped disturbance contains
``(J_c J^-1 - I) tau``, a contraction for a 10 % inertia error, and D_f contains
``(a_c - a) u R e3`` which depends on the thrust. The omega_d_dot of the law
treats d_hat as constant (an O(e) approximation).

Observer bandwidths: ``w_f = 10 rad/s`` and ``w_tau = 40 rad/s``. On the figure-8
the lumped D_f varies with the thrust vector (15 % mass error times ~2.5 N of
horizontal thrust variation at 0.6-1.3 rad/s), and the ESO leaves
|e_f| ~ 2 |D_dot| / w_f: 0.15 m/s^2 (0.19 m of tracking error, measured on the
nominal plant) at w_f = 2 rad/s, ~0.03 m/s^2 at 10 rad/s. w_tau stays well below
the angular-velocity loop rate k4 / J ~ 150-200 1/s; both are far below the 1 kHz
control rate (forward-Euler stepping of the observer is stable for w dt < 1).

State ``xc = [u, proj_u_time, v_hat (3), d_f_hat (3), omega_hat (3), d_tau_hat (3)]``
(14,), u(0) = (1 - mass_error) m_nominal g, the rest 0 (the vehicle starts at rest).

Kernels (issue 12): :func:`_law` (per vehicle, compiled: the law and the observer),
batch :func:`evaluate`, :func:`project`, :func:`lyapunov` (``BATCH_LAW``); the ``DOBSC``
object is their K = 1 view. Parameter row (``DOBSC.params``, (43,) float64): the
baselines' head ``P_*`` of ``known_model`` (columns 0:20), then ``20 w_f``,
``21 w_tau`` [rad/s], ``22 a_c`` [1/kg], ``23:32 J_c``, ``32:41 J_c^-1`` (row-major),
``41 d_f_max`` [m/s^2], ``42 d_tau_max`` [N m].
"""

from __future__ import annotations

import numpy as np

from controllers.backstepping_common import GRAVITY, rotation_of
from controllers.base import BatchLaw
from controllers.bounds import project_box3
from controllers.known_model import (
    BASELINE_GAINS,
    P_HEAD_SIZE,
    P_PROJECTION,
    KnownModelController,
    known_model_lyapunov_of,
    known_model_project,
    known_model_step,
)
from uam_pin.errors import ConfigError
from uam_pin.jit import njit
from uam_pin.rotations import cross3, mat_vec, sub3, vec3
from uam_pin.types import CMD_SIZE, STATE_OMEGA, STATE_V

__all__ = ["DOBSC", "DEFAULT_GAINS", "BATCH_LAW", "evaluate", "project", "lyapunov"]

#: Table 5.1 gains of the law plus the observer bandwidths w_f, w_tau [rad/s].
DEFAULT_GAINS: dict[str, object] = {**BASELINE_GAINS, "w_f": 10.0, "w_tau": 40.0}

#: Parameter columns after the baselines' head (module docstring).
P_W_F, P_W_TAU, P_A_C = P_HEAD_SIZE, P_HEAD_SIZE + 1, P_HEAD_SIZE + 2
P_J_C, P_J_C_INV = P_HEAD_SIZE + 3, P_HEAD_SIZE + 12
P_D_F_MAX, P_D_TAU_MAX, P_SIZE = P_HEAD_SIZE + 21, P_HEAD_SIZE + 22, P_HEAD_SIZE + 23
#: Observer states (module docstring).
XC_V_HAT, XC_D_F_HAT, XC_OMEGA_HAT, XC_D_TAU_HAT = 2, 5, 8, 11


@njit(cache=True)
def _model(xc, tr, p):
    """(a_c, J_c (9-sequence), d_f_hat, d_tau_hat): the mis-known model and the observer."""
    return p[P_A_C], p[P_J_C:P_J_C + 9], vec3(xc, XC_D_F_HAT), vec3(xc, XC_D_TAU_HAT)


@njit(cache=True)
def _law(t, xc, y, ref, tr, p, cmd, xcd):
    """DOBSC at one vehicle: the law, then the ESO driven by its torque (module docstring)."""
    a_c, J_c, d_f_hat, d_tau_hat = _model(xc, tr, p)
    tm = known_model_step(xc, y, ref, p, a_c, J_c, d_f_hat, d_tau_hat, cmd, xcd)
    tau = tm[13]
    w_f, w_tau = p[P_W_F], p[P_W_TAU]
    proj = p[P_PROJECTION] != 0.0
    R = rotation_of(y)
    omega = vec3(y, STATE_OMEGA)
    e_v = sub3(vec3(y, STATE_V), vec3(xc, XC_V_HAT))
    e_w = sub3(omega, vec3(xc, XC_OMEGA_HAT))
    au = a_c * xc[0]
    g_e3 = (0.0, 0.0, GRAVITY)
    Re3 = (R[2], R[5], R[8])
    for i in range(3):  # v_hat_dot
        xcd[XC_V_HAT + i] = g_e3[i] - au * Re3[i] + d_f_hat[i] + 2.0 * w_f * e_v[i]
    w_f2 = w_f * w_f
    d_f_dot, _ = project_box3(d_f_hat, (w_f2 * e_v[0], w_f2 * e_v[1], w_f2 * e_v[2]),
                              p[P_D_F_MAX], proj)
    gyro = cross3(omega, mat_vec(J_c, omega))
    rhs = (-gyro[0] + tau[0] + d_tau_hat[0], -gyro[1] + tau[1] + d_tau_hat[1],
           -gyro[2] + tau[2] + d_tau_hat[2])
    w_hat_dot = mat_vec(p[P_J_C_INV:P_J_C_INV + 9], rhs)
    J_e_w = mat_vec(J_c, e_w)
    w_tau2 = w_tau * w_tau
    d_tau_dot, _ = project_box3(d_tau_hat, (w_tau2 * J_e_w[0], w_tau2 * J_e_w[1],
                                            w_tau2 * J_e_w[2]), p[P_D_TAU_MAX], proj)
    for i in range(3):
        xcd[XC_D_F_HAT + i] = d_f_dot[i]
        xcd[XC_OMEGA_HAT + i] = w_hat_dot[i] + 2.0 * w_tau * e_w[i]
        xcd[XC_D_TAU_HAT + i] = d_tau_dot[i]
    return tm


@njit(cache=True)
def evaluate(t, XC, Y, REF, TR, P, CMD, XCD, active):
    """DOBSC over K vehicles: writes ``CMD`` (K, CMD_SIZE) and ``XCD`` (K, 14)."""
    for k in range(XC.shape[0]):
        if active[k]:
            _law(t, XC[k], Y[k], REF[k], TR[k], P[k], CMD[k], XCD[k])


@njit(cache=True)
def project(t, XC, P, active):
    """Clip u at its floor and the disturbance estimates into their boxes after a step."""
    for k in range(XC.shape[0]):
        if active[k]:
            xc, p = XC[k], P[k]
            known_model_project(xc, p)
            if p[P_PROJECTION] != 0.0:
                bf, bt = p[P_D_F_MAX], p[P_D_TAU_MAX]
                for i in range(3):
                    xc[XC_D_F_HAT + i] = min(max(xc[XC_D_F_HAT + i], -bf), bf)
                    xc[XC_D_TAU_HAT + i] = min(max(xc[XC_D_TAU_HAT + i], -bt), bt)


@njit(cache=True)
def lyapunov(t, XC, Y, REF, TR, P, V, active):
    """V of ``known_model_law`` with the true J into ``V`` (K,) (not a proof of DOBSC: the
    model is off; its observer errors are not in V)."""
    cmd = np.empty(CMD_SIZE)
    xcd = np.empty(XC.shape[1])
    for k in range(XC.shape[0]):
        if active[k]:
            tm = _law(t, XC[k], Y[k], REF[k], TR[k], P[k], cmd, xcd)
            V[k] = known_model_lyapunov_of(tm, TR[k], P[k])[0]


BATCH_LAW = BatchLaw(evaluate, project, lyapunov)

class DOBSC(KnownModelController):
    """Disturbance-observer backstepping with nominal parameters off by 15 % / 10 %.

    Args:
        m_nominal, J_nominal: nominal UAM-V mass [kg], (3, 3) inertia [kg m^2].
        gains: overrides of k1, k2, k3, k4, k_psi1, w_f, w_tau.
        mass_error: relative mass error of the model (default 0.15: m_c = 0.85 m_nominal).
        inertia_error: relative inertia error (default 0.10: J_c = 0.9 J_nominal).
        projection, u_min: the u > 0 guard.
        d_f_max [m/s^2], d_tau_max [N m]: boxes of the observer's disturbance estimates
            (projection of their integrators, as in ``controllers/absc.py``): the ESO
            sees the *commanded* torque, so while an axis saturates (yaw: 0.28 N m on the
            thesis vehicle) it attributes the undelivered torque to D_tau and, unbounded,
            winds up (measured 4000 N m in 4 s with the so101 arm). Inactive near the
            reference (|d_tau| < 1 N m there on the thesis plants).
    """

    name = "dobsc"
    needs_truth = False
    n_extra = 12
    BATCH_LAW = BATCH_LAW
    _law_kernel = staticmethod(_law)
    _model_kernel = staticmethod(_model)

    def __init__(
        self,
        m_nominal,
        J_nominal,
        gains=None,
        *,
        mass_error: float = 0.15,
        inertia_error: float = 0.10,
        projection: bool = True,
        u_min: float | None = None,
        d_f_max: float = 5.0,
        d_tau_max: float = 2.0,
    ):
        from controllers.gains import resolve_gains

        self._init_common(m_nominal, J_nominal, None, projection, u_min)
        self.gains = resolve_gains(DEFAULT_GAINS, gains, self.name)
        for key, val in (("mass_error", mass_error), ("inertia_error", inertia_error)):
            if not (np.isfinite(val) and -1.0 < val < 1.0):
                raise ConfigError(f"dobsc: option {key!r} must be in (-1, 1), got {val!r}")
        self.m_c = (1.0 - mass_error) * self.m_nominal
        self.a_c = 1.0 / self.m_c
        self.J_c = (1.0 - inertia_error) * self.J_nominal
        self.J_c_inv = np.linalg.inv(self.J_c)
        self.d_f_max, self.d_tau_max = float(d_f_max), float(d_tau_max)
        if not (self.d_f_max > 0 and self.d_tau_max > 0):
            raise ConfigError("dobsc: d_f_max and d_tau_max must be > 0")

    def x0(self) -> np.ndarray:
        xc = np.zeros(2 + self.n_extra)
        xc[0] = self.m_c * GRAVITY
        return xc

    def _design_params(self) -> list[float]:
        g = self.gains
        return [g["w_f"], g["w_tau"], self.a_c, *self.J_c.reshape(9), *self.J_c_inv.reshape(9),
                self.d_f_max, self.d_tau_max]

    def estimates(self, xc: np.ndarray) -> dict[str, np.ndarray]:
        xc = np.asarray(xc, dtype=float)
        return {
            **super().estimates(xc),
            "d_f_hat": xc[..., XC_D_F_HAT:XC_D_F_HAT + 3].copy(),
            "d_tau_hat": xc[..., XC_D_TAU_HAT:XC_D_TAU_HAT + 3].copy(),
            "v_hat": xc[..., XC_V_HAT:XC_V_HAT + 3].copy(),
            "omega_hat": xc[..., XC_OMEGA_HAT:XC_OMEGA_HAT + 3].copy(),
        }
