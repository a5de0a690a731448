"""IBVS line following: output-feedback outer loop and PID inner loop (Ch. 3).

Outer loop (Sec. 3.2.1), fed by the moment features of eqs. 2.29-2.35 only:

- yaw: ``psi* = -K_psi int e_psi`` (eq. 3.2), ``e_psi = s_psi``;
- height: observer eq. 3.4 and thrust law eq. 3.6 on ``e_h = s_h - 1``;
- lateral: observer eq. 3.8 and roll law eq. 3.10 on ``e_l = s_l``.

Inner loop (Sec. 3.2.2): the PID laws eqs. 3.21, 3.27, 3.28 on roll, yaw and pitch,
with the pitch reference theta* given by the user (motion along the line).

The controller knows none of K_T, m, X3*, delta (nor b_h, b_l): it outputs the
normalized thrust ``f_T in [0, 1]``; the plant applies ``u = K_T f_T``. The focal
length does not appear in eqs. 3.2-3.28; it enters only the virtual-camera
transform of the features (eq. 2.24), done by the onboard vision (sim/vision.py)
with the nominal value.

Corrections to the printed formulas (docs/errata/ch3.md):
- eq. 3.8: printed ``D_l_hat_dot = xi_l + 2 beta_l e_l``; the estimate is algebraic,
  ``D_l_hat = xi_l + 2 beta_l e_l`` (as D_h_hat in eq. 3.4); only then does eq. 3.9 follow.
- eq. 3.6 / 3.10: ``f_bar_T = f_T cos(theta) cos(phi)`` (Sec. 3.1) is the control of
  eq. 3.6; the thrust sent is ``f_T = f_bar_T / (cos phi cos theta)`` with the measured
  attitude, saturated to [0, 1].

The law is written once, as the compiled per-vehicle kernel :func:`_law` on scalars,
and :func:`evaluate` runs it over a batch of K vehicles (:data:`BATCH_LAW`, an
:class:`ImageFeatureBatchLaw`); ``IbvsController.evaluate`` is the single-vehicle view (K = 1).
The batch rows (float64, leading axis K):

- measurement ``Y`` (K, IBVS_MEAS_SIZE = 12): ``IBVS_MEAS_S`` s (3) = [s_psi [rad], s_h,
  s_l], ``IBVS_MEAS_ETA_OUTER`` (3) sampled (phi, theta, psi) [rad] of the outer loop,
  ``IBVS_MEAS_ETA`` (3) attitude [rad] and ``IBVS_MEAS_ETA_DOT`` (3) Euler rates [rad/s]
  of the inner loop (the fields of ``IbvsMeasurement``);
- reference ``REF`` (K, IBVS_REF_SIZE = 1): ``IBVS_REF_THETA``, the pitch reference [rad];
- command ``CMD`` (K, IBVS_CMD_SIZE = 8): ``IBVS_CMD_F_T`` normalized thrust,
  ``IBVS_CMD_TAU`` (3) body torque [N m] FRD, ``IBVS_CMD_PHI_REF``,
  ``IBVS_CMD_THETA_REF``, ``IBVS_CMD_PSI_REF`` [rad], ``IBVS_CMD_F_BAR`` (the fields of
  ``IbvsCommand``);
- state ``XC`` (K, 10): [e_h_hat, v_h_hat, xi_h, e_l_hat, v_l_hat, xi_l, int e_psi,
  int e_phi, int e_theta, int e_yaw];
- parameters ``P`` (K, P_SIZE = 21): the 20 gains of ``DEFAULT_GAINS`` in its order
  (Table 3.3) from ``P_GAINS``, then ``P_ANGLE_LIMIT`` [rad].
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from controllers.base import ACTIVE_ONE, ImageFeatureBatchLaw, ImageFeatureController, KernelView
from controllers.gains import resolve_gains
from uam_pin.errors import ConfigError, InputError
from uam_pin.jit import njit
from uam_pin.rotations import wrap

__all__ = [
    "IbvsMeasurement",
    "IbvsReference",
    "IbvsCommand",
    "IbvsController",
    "DEFAULT_GAINS",
    "gain_condition_violations",
    "outer_closed_loop",
    "outer_closed_loop_z",
    "inner_loop_poles",
    "IbvsGainWarning",
    "BATCH_LAW",
    "evaluate",
    "ibvs_measurement_row",
    "ibvs_command_from_row",
    "IBVS_MEAS_S",
    "IBVS_MEAS_ETA_OUTER",
    "IBVS_MEAS_ETA",
    "IBVS_MEAS_ETA_DOT",
    "IBVS_MEAS_SIZE",
    "IBVS_REF_THETA",
    "IBVS_REF_SIZE",
    "IBVS_CMD_F_T",
    "IBVS_CMD_TAU",
    "IBVS_CMD_PHI_REF",
    "IBVS_CMD_THETA_REF",
    "IBVS_CMD_PSI_REF",
    "IBVS_CMD_F_BAR",
    "IBVS_CMD_SIZE",
    "P_GAINS",
    "P_ANGLE_LIMIT",
    "P_SIZE",
]

#: Table 3.3.
DEFAULT_GAINS: dict[str, float] = {
    "K_psi": 4.0,
    "l_h1": 16.0,
    "l_h2": 5.0,
    "k_h": 0.94,
    "gamma_h": 1.25,
    "beta_h": 0.9,
    "l_l1": 14.0,
    "l_l2": 4.37,
    "k_l": 0.36,
    "gamma_l": 1.093,
    "beta_l": 0.15,
    "k1_psi": 0.0008,
    "k2_psi": 0.002,
    "k3_psi": 0.1,
    "k1_phi": 0.0003,
    "k2_phi": 0.0078,
    "k3_phi": 0.1,
    "k1_theta": 0.0008,
    "k2_theta": 0.003,
    "k3_theta": 0.1,
}

# state layout
_EH, _VH, _XH, _EL, _VL, _XL, _IPSI, _IPHI, _ITH, _IYAW = range(10)
_N_XC = 10

#: Batch rows (module docstring): measurement, reference, command, parameters.
IBVS_MEAS_S, IBVS_MEAS_ETA_OUTER, IBVS_MEAS_ETA, IBVS_MEAS_ETA_DOT, IBVS_MEAS_SIZE = 0, 3, 6, 9, 12
IBVS_REF_THETA, IBVS_REF_SIZE = 0, 1
IBVS_CMD_F_T, IBVS_CMD_TAU, IBVS_CMD_PHI_REF, IBVS_CMD_THETA_REF = 0, 1, 4, 5
IBVS_CMD_PSI_REF, IBVS_CMD_F_BAR, IBVS_CMD_SIZE = 6, 7, 8
P_GAINS, P_ANGLE_LIMIT, P_SIZE = 0, 20, 21


class IbvsGainWarning(UserWarning):
    """Gains that violate the sufficient conditions eqs. 3.11-3.12 of Theorem 3.2.1."""


@dataclass(frozen=True)
class IbvsMeasurement:
    """What the IBVS controller sees.

    Attributes:
        s: (3,) sampled moment features [s_psi [rad], s_h, s_l] (zero-order hold).
        eta_outer: (3,) sampled attitude (phi, theta, psi) [rad] for the outer loop.
        eta: (3,) attitude (phi, theta, psi) [rad] for the inner loop (IMU).
        eta_dot: (3,) Euler-angle rates [rad/s] for the inner loop's derivative terms.
    """

    s: np.ndarray
    eta_outer: np.ndarray
    eta: np.ndarray
    eta_dot: np.ndarray


@dataclass(frozen=True)
class IbvsReference:
    """User input: the pitch reference theta* [rad] (motion along the line, Sec. 3.2.2)."""

    theta: float = 0.0


@dataclass(frozen=True)
class IbvsCommand:
    """Normalized thrust and body torque, with the attitude references for logging.

    Attributes:
        f_T: normalized thrust in [0, 1] (the plant applies u = K_T f_T).
        tau_frd: (3,) body torque [N m], FRD (eqs. 3.21, 3.28, 3.27).
        phi_ref, theta_ref, psi_ref: the attitude references [rad].
        f_bar_T: the unsaturated control of eq. 3.6.
    """

    f_T: float
    tau_frd: np.ndarray
    phi_ref: float
    theta_ref: float
    psi_ref: float
    f_bar_T: float


@njit(cache=True, inline="always")
def _law(xc, y, ref, prm, cmd, xcd):
    """Eqs. 3.2-3.28 at one vehicle: writes the command row ``cmd`` and ``xcd`` = d xc/dt.

    Args:
        xc: (10,) state; y: (IBVS_MEAS_SIZE,) measurement; ref: (IBVS_REF_SIZE,)
        reference; prm: (P_SIZE,) parameters (module docstring).
    """
    g = P_GAINS
    K_psi, lh1, lh2, kh, gh, bh = prm[g], prm[g + 1], prm[g + 2], prm[g + 3], prm[g + 4], prm[g + 5]
    ll1, ll2, kl, gl, bl = prm[g + 6], prm[g + 7], prm[g + 8], prm[g + 9], prm[g + 10]
    k1y, k2y, k3y = prm[g + 11], prm[g + 12], prm[g + 13]
    k1f, k2f, k3f = prm[g + 14], prm[g + 15], prm[g + 16]
    k1t, k2t, k3t = prm[g + 17], prm[g + 18], prm[g + 19]
    lim = prm[P_ANGLE_LIMIT]
    e_psi = y[IBVS_MEAS_S]
    e_h = y[IBVS_MEAS_S + 1] - 1.0
    e_l = y[IBVS_MEAS_S + 2]
    eh_hat, vh_hat, xi_h = xc[_EH], xc[_VH], xc[_XH]
    el_hat, vl_hat, xi_l = xc[_EL], xc[_VL], xc[_XL]
    phi_o, theta_o = y[IBVS_MEAS_ETA_OUTER], y[IBVS_MEAS_ETA_OUTER + 1]

    # height: observer eq. 3.4, control eq. 3.6
    D_h_hat = xi_h - 2.0 * bh * e_h
    f_bar = kh * (vh_hat - (lh2 + gh) * e_h + lh2 * eh_hat) + D_h_hat
    f_T = f_bar / (math.cos(phi_o) * math.cos(theta_o))
    f_T = min(1.0, max(0.0, f_T))
    # lateral: observer eq. 3.8 (D_l_hat algebraic), control eq. 3.10
    D_l_hat = xi_l + 2.0 * bl * e_l
    arg = math.cos(theta_o) * (-kl * (vl_hat - (ll2 + gl) * e_l + ll2 * el_hat) + D_l_hat)
    phi_ref = min(lim, max(-lim, math.atan(arg)))
    theta_ref = min(lim, max(-lim, ref[IBVS_REF_THETA]))
    psi_ref = -K_psi * xc[_IPSI]  # eq. 3.2

    # inner loop: eqs. 3.21, 3.28, 3.27
    e_phi = y[IBVS_MEAS_ETA] - phi_ref
    e_theta = y[IBVS_MEAS_ETA + 1] - theta_ref
    e_yaw = wrap(y[IBVS_MEAS_ETA + 2] - psi_ref)
    dphi, dtheta, dpsi = y[IBVS_MEAS_ETA_DOT], y[IBVS_MEAS_ETA_DOT + 1], y[IBVS_MEAS_ETA_DOT + 2]
    cmd[IBVS_CMD_F_T] = f_T
    cmd[IBVS_CMD_TAU] = -(k3f / k2f) * dphi - (k3f / k1f) * e_phi - k3f * xc[_IPHI]
    cmd[IBVS_CMD_TAU + 1] = -(k3t / k2t) * dtheta - (k3t / k1t) * e_theta - k3t * xc[_ITH]
    cmd[IBVS_CMD_TAU + 2] = -(k3y / k2y) * dpsi - (k3y / k1y) * e_yaw - k3y * xc[_IYAW]
    cmd[IBVS_CMD_PHI_REF] = phi_ref
    cmd[IBVS_CMD_THETA_REF] = theta_ref
    cmd[IBVS_CMD_PSI_REF] = psi_ref
    cmd[IBVS_CMD_F_BAR] = f_bar

    xcd[_EH] = -vh_hat + lh1 * (e_h - eh_hat)
    xcd[_VH] = -lh1 * lh2 * (e_h - eh_hat)
    xcd[_XH] = -bh * ((gh - lh2) * e_h + lh2 * eh_hat + vh_hat)
    xcd[_EL] = -vl_hat + ll1 * (e_l - el_hat)
    xcd[_VL] = -ll1 * ll2 * (e_l - el_hat)
    xcd[_XL] = bl * ((gl - ll2) * e_l + ll2 * el_hat + vl_hat)
    xcd[_IPSI] = e_psi
    xcd[_IPHI] = e_phi
    xcd[_ITH] = e_theta
    xcd[_IYAW] = e_yaw


@njit(cache=True)
def evaluate(t, XC, Y, REF, P, CMD, XCD, active):
    """The batch kernel (``ImageFeatureBatchLaw.evaluate``): ``_law`` on every active vehicle."""
    for k in range(XC.shape[0]):
        if active[k]:
            _law(XC[k], Y[k], REF[k], P[k], CMD[k], XCD[k])


#: The kernels of the law (the same object for every instance).
BATCH_LAW = ImageFeatureBatchLaw(evaluate=evaluate)


def ibvs_measurement_row(y: IbvsMeasurement, out: np.ndarray | None = None) -> np.ndarray:
    """``y`` as an (IBVS_MEAS_SIZE,) measurement row."""
    out = np.empty(IBVS_MEAS_SIZE) if out is None else out
    out[IBVS_MEAS_S : IBVS_MEAS_S + 3] = y.s
    out[IBVS_MEAS_ETA_OUTER : IBVS_MEAS_ETA_OUTER + 3] = y.eta_outer
    out[IBVS_MEAS_ETA : IBVS_MEAS_ETA + 3] = y.eta
    out[IBVS_MEAS_ETA_DOT : IBVS_MEAS_ETA_DOT + 3] = y.eta_dot
    return out


def ibvs_command_from_row(row: np.ndarray) -> IbvsCommand:
    """The ``IbvsCommand`` of an (IBVS_CMD_SIZE,) command row (copies)."""
    return IbvsCommand(
        f_T=float(row[IBVS_CMD_F_T]),
        tau_frd=row[IBVS_CMD_TAU : IBVS_CMD_TAU + 3].copy(),
        phi_ref=float(row[IBVS_CMD_PHI_REF]),
        theta_ref=float(row[IBVS_CMD_THETA_REF]),
        psi_ref=float(row[IBVS_CMD_PSI_REF]),
        f_bar_T=float(row[IBVS_CMD_F_BAR]),
    )


def gain_condition_violations(
    gains: dict, b_h: float | None = None, b_l: float | None = None
) -> list[str]:
    """The parts of eqs. 3.11-3.12 that ``gains`` violate (empty list: all hold).

    ``l1 > l2 > b k > gamma > 0`` for height (b_h) and lateral (b_l, which includes
    the scale epsilon). Without b, only ``l1 > l2 > gamma > 0`` is checked.
    """
    out = []
    for sub, b in (("h", b_h), ("l", b_l)):
        l1, l2 = gains[f"l_{sub}1"], gains[f"l_{sub}2"]
        k, g = gains[f"k_{sub}"], gains[f"gamma_{sub}"]
        eq = "3.11" if sub == "h" else "3.12"
        if not l1 > l2:
            out.append(f"eq. {eq}: l_{sub}1 > l_{sub}2 fails ({l1} <= {l2})")
        if b is None:
            if not l2 > g:
                out.append(f"eq. {eq}: l_{sub}2 > gamma_{sub} fails ({l2} <= {g})")
        else:
            bk = b * k
            if not l2 > bk:
                out.append(
                    f"eq. {eq}: l_{sub}2 > b_{sub} k_{sub} fails ({l2} <= {b} * {k} = {bk:.4g})"
                )
            if not bk > g:
                out.append(
                    f"eq. {eq}: b_{sub} k_{sub} > gamma_{sub} fails ({b} * {k} = {bk:.4g} <= {g})"
                )
        if not g > 0:
            out.append(f"eq. {eq}: gamma_{sub} > 0 fails ({g})")
    return out


def outer_closed_loop(gains: dict, b: float, sub: str) -> np.ndarray:
    """Linear closed loop of eqs. 3.3-3.6 (sub='h') or 3.7-3.10 (sub='l'), e_phi = 0.

    State ``[e, v, e_tilde, v_tilde, D_tilde]`` (the order of eq. 3.13), derived from
    the plant, observer and control laws directly (not from the printed eq. 3.15).
    For the lateral loop the small-angle, e_psi = 0, xi(t) = 0 form is used.
    """
    l1, l2 = gains[f"l_{sub}1"], gains[f"l_{sub}2"]
    k, g, be = gains[f"k_{sub}"], gains[f"gamma_{sub}"], gains[f"beta_{sub}"]
    A = np.zeros((5, 5))
    # e_dot = -v
    A[0, 1] = -1.0
    # control c = k (v_hat - (l2 + g) e + l2 e_hat), v_hat = v - vt, e_hat = e - et
    c = k * np.array([-(l2 + g) + l2, 1.0, -l2, -1.0, 0.0])
    if sub == "h":  # v_dot = b (D - f_bar) = b (-c - D_tilde)
        A[1] = -b * c
        A[1, 4] -= b
        sgn = -1.0
    else:  # v_dot = b (tan phi* - D) = b (-c + D_tilde)
        A[1] = -b * c
        A[1, 4] += b
        sgn = 1.0
    # e_tilde_dot = -v_tilde - l1 e_tilde
    A[2, 2], A[2, 3] = -l1, -1.0
    # v_tilde_dot = v_dot + l1 l2 e_tilde
    A[3] = A[1].copy()
    A[3, 2] += l1 * l2
    # D_tilde_dot = sgn beta (gamma e - l2 e_tilde - v - v_tilde)   (eqs. 3.5, 3.9)
    A[4] = sgn * be * np.array([g, -1.0, -l2, -1.0, 0.0])
    return A


def outer_closed_loop_z(gains: dict, b: float, sub: str) -> np.ndarray:
    """The closed loop in the z coordinates of eq. 3.13: ``T A T^-1`` (cf. eqs. 3.15, 3.17)."""
    l2, g = gains[f"l_{sub}2"], gains[f"gamma_{sub}"]
    T = np.array(
        [
            [g, -1.0, 0, 0, 0],
            [0, 0, -l2, -1.0, 0],
            [1.0, 0, 0, 0, 0],
            [0, 0, 1.0, 0, 0],
            [0, 0, 0, 0, 1.0],
        ]
    )
    return T @ outer_closed_loop(gains, b, sub) @ np.linalg.inv(T)


def inner_loop_poles(gains: dict, J_diag) -> dict[str, np.ndarray]:
    """Closed-loop poles of the PID inner loops (eqs. 3.20-3.28) [rad/s].

    ``J s^3 + (k3/k2) s^2 + (k3/k1) s + k3 = 0`` per axis (roll J1, pitch J2, yaw J3).
    """
    out = {}
    for ax, J in (("phi", J_diag[0]), ("theta", J_diag[1]), ("psi", J_diag[2])):
        k1, k2, k3 = gains[f"k1_{ax}"], gains[f"k2_{ax}"], gains[f"k3_{ax}"]
        out[ax] = np.roots([J, k3 / k2, k3 / k1, k3])
    return out


class IbvsController(KernelView, ImageFeatureController):
    """Inner-outer IBVS line-following controller of Ch. 3.

    Args:
        m_nominal: unused by the laws (the design is mass-free); kept for the common
            construction signature.
        J_nominal: unused by the laws (PID gains are absolute); kept likewise.
        gains: overrides of Table 3.3 (``DEFAULT_GAINS`` keys).
        angle_limit_rad: saturation of |phi*| and |theta*| (pi/4, Sec. 3.2.2).
        D_h_hat0, D_l_hat0: initial disturbance estimates (Sec. 3.3: 0.731, 0.171);
            ``x0(y0)`` sets xi so that D_hat(0) equals them.
        b_h_bounds, b_l_bounds: optional (min, max) of the unknown b_h, b_l; with them
            the b-dependent parts of eqs. 3.11-3.12 are checked for the worst case.

    Warns:
        IbvsGainWarning: naming each condition of eqs. 3.11-3.12 that fails.
    """

    name = "ibvs"

    def __init__(
        self,
        m_nominal: float = 2.3,
        J_nominal=None,
        gains: dict | None = None,
        angle_limit_rad: float = math.pi / 4,
        D_h_hat0: float = 0.731,
        D_l_hat0: float = 0.171,
        b_h_bounds: tuple[float, float] | None = None,
        b_l_bounds: tuple[float, float] | None = None,
    ):
        self.gains = resolve_gains(DEFAULT_GAINS, gains, "ibvs")
        if not (0.0 < angle_limit_rad < math.pi / 2):
            raise ConfigError(f"ibvs: angle_limit_rad must be in (0, pi/2), got {angle_limit_rad}")
        self.angle_limit = float(angle_limit_rad)
        self.D_h_hat0 = float(D_h_hat0)
        self.D_l_hat0 = float(D_l_hat0)
        msgs = gain_condition_violations(self.gains)
        for sub, bounds in (("h", b_h_bounds), ("l", b_l_bounds)):
            if bounds is not None:
                lo, hi = bounds
                for b in (lo, hi):
                    kw = {"b_h": b} if sub == "h" else {"b_l": b}
                    msgs += [m for m in gain_condition_violations(self.gains, **kw) if "b_" in m]
        for m in dict.fromkeys(msgs):
            warnings.warn(f"ibvs gains violate Theorem 3.2.1: {m}", IbvsGainWarning, stacklevel=2)

    # ------------------------------------------------------------------ batch
    BATCH_LAW = BATCH_LAW

    def _build_params(self) -> np.ndarray:
        """The parameter row (P_SIZE,) (module docstring)."""
        row = np.empty(P_SIZE)
        row[P_GAINS : P_GAINS + len(DEFAULT_GAINS)] = [
            float(self.gains[k]) for k in DEFAULT_GAINS
        ]
        row[P_ANGLE_LIMIT] = self.angle_limit
        return row

    # ------------------------------------------------------------------ state
    def x0(self, y0: IbvsMeasurement | None = None) -> np.ndarray:
        """Initial state: zero observers and integrals; xi such that D_hat(0) = D_hat0.

        Without ``y0`` (no image yet) xi = D_hat0, i.e. D_hat(0) = D_hat0 at e = 0.
        """
        x = np.zeros(10)
        e_h = 0.0 if y0 is None else float(y0.s[1]) - 1.0
        e_l = 0.0 if y0 is None else float(y0.s[2])
        x[_XH] = self.D_h_hat0 + 2.0 * self.gains["beta_h"] * e_h  # eq. 3.4
        x[_XL] = self.D_l_hat0 - 2.0 * self.gains["beta_l"] * e_l  # eq. 3.8
        return x

    def estimates(self, xc: np.ndarray, y: IbvsMeasurement | None = None) -> dict:
        """ê, v̂, D̂ for height and lateral (D̂ needs the current features y), and psi*.

        ``xc`` is one state (10,) (the values are floats) or a history (N, 10) (the
        values are (N,) arrays); ``y.s`` is then (3,) or (N, 3).
        """
        g = self.gains
        xc = np.asarray(xc, dtype=float)
        if xc.shape[-1:] != (_N_XC,):
            raise InputError(f"ibvs: xc must have shape (10,) or (N, 10), got {xc.shape}")
        s = np.zeros(3) if y is None else np.asarray(y.s, dtype=float)
        e_h = 0.0 if y is None else s[..., 1] - 1.0
        e_l = 0.0 if y is None else s[..., 2]
        out = {
            "e_h_hat": xc[..., _EH],
            "v_h_hat": xc[..., _VH],
            "D_h_hat": xc[..., _XH] - 2.0 * g["beta_h"] * e_h,
            "e_l_hat": xc[..., _EL],
            "v_l_hat": xc[..., _VL],
            "D_l_hat": xc[..., _XL] + 2.0 * g["beta_l"] * e_l,
            "psi_ref": -g["K_psi"] * xc[..., _IPSI],
        }
        if xc.ndim == 1:
            return {k: float(v) for k, v in out.items()}
        return {k: np.broadcast_to(v, xc.shape[:-1]).copy() for k, v in out.items()}

    # ------------------------------------------------------------------ laws
    def evaluate(
        self, t: float, xc: np.ndarray, y: IbvsMeasurement, r: IbvsReference
    ) -> tuple[np.ndarray, IbvsCommand]:
        """State derivative and command at once: the batch kernel at K = 1."""
        XC = np.array(xc, dtype=float).reshape(1, -1)
        if XC.shape != (1, _N_XC):
            raise InputError(f"ibvs: xc must have shape (10,), got {np.shape(xc)}")
        Y = ibvs_measurement_row(y).reshape(1, -1)
        REF = np.array([[float(r.theta)]])
        CMD = np.empty((1, IBVS_CMD_SIZE))
        XCD = np.empty_like(XC)
        BATCH_LAW.evaluate(float(t), XC, Y, REF, self.params().reshape(1, -1), CMD, XCD, ACTIVE_ONE)
        return XCD[0], ibvs_command_from_row(CMD[0])
