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
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from controllers.base import ImageFeatureController
from controllers.gains import resolve_gains
from uam_pin.errors import ConfigError
from uam_pin.rotations import wrap_angle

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


class IbvsController(ImageFeatureController):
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
        g = self.gains
        self._p = tuple(float(g[k]) for k in DEFAULT_GAINS)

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
        """ê, v̂, D̂ for height and lateral (D̂ needs the current features y)."""
        g = self.gains
        e_h = 0.0 if y is None else float(y.s[1]) - 1.0
        e_l = 0.0 if y is None else float(y.s[2])
        return {
            "e_h_hat": float(xc[_EH]),
            "v_h_hat": float(xc[_VH]),
            "D_h_hat": float(xc[_XH] - 2.0 * g["beta_h"] * e_h),
            "e_l_hat": float(xc[_EL]),
            "v_l_hat": float(xc[_VL]),
            "D_l_hat": float(xc[_XL] + 2.0 * g["beta_l"] * e_l),
            "psi_ref": float(-g["K_psi"] * xc[_IPSI]),
        }

    # ------------------------------------------------------------------ laws
    def evaluate(
        self, t: float, xc: np.ndarray, y: IbvsMeasurement, r: IbvsReference
    ) -> tuple[np.ndarray, IbvsCommand]:
        """State derivative and command at once (shares the intermediate terms)."""
        (K_psi, lh1, lh2, kh, gh, bh, ll1, ll2, kl, gl, bl,
         k1y, k2y, k3y, k1f, k2f, k3f, k1t, k2t, k3t) = self._p  # fmt: skip
        e_psi = float(y.s[0])
        e_h = float(y.s[1]) - 1.0
        e_l = float(y.s[2])
        eh_hat, vh_hat, xi_h = float(xc[_EH]), float(xc[_VH]), float(xc[_XH])
        el_hat, vl_hat, xi_l = float(xc[_EL]), float(xc[_VL]), float(xc[_XL])
        phi_o, theta_o = float(y.eta_outer[0]), float(y.eta_outer[1])

        # height: observer eq. 3.4, control eq. 3.6
        D_h_hat = xi_h - 2.0 * bh * e_h
        f_bar = kh * (vh_hat - (lh2 + gh) * e_h + lh2 * eh_hat) + D_h_hat
        f_T = f_bar / (math.cos(phi_o) * math.cos(theta_o))
        f_T = min(1.0, max(0.0, f_T))
        # lateral: observer eq. 3.8 (D_l_hat algebraic), control eq. 3.10
        D_l_hat = xi_l + 2.0 * bl * e_l
        arg = math.cos(theta_o) * (-kl * (vl_hat - (ll2 + gl) * e_l + ll2 * el_hat) + D_l_hat)
        lim = self.angle_limit
        phi_ref = min(lim, max(-lim, math.atan(arg)))
        theta_ref = min(lim, max(-lim, float(r.theta)))
        psi_ref = -K_psi * float(xc[_IPSI])  # eq. 3.2

        # inner loop: eqs. 3.21, 3.28, 3.27
        phi, theta, psi = float(y.eta[0]), float(y.eta[1]), float(y.eta[2])
        dphi, dtheta, dpsi = float(y.eta_dot[0]), float(y.eta_dot[1]), float(y.eta_dot[2])
        e_phi = phi - phi_ref
        e_theta = theta - theta_ref
        e_yaw = wrap_angle(psi - psi_ref)
        tau = np.array(
            [
                -(k3f / k2f) * dphi - (k3f / k1f) * e_phi - k3f * float(xc[_IPHI]),
                -(k3t / k2t) * dtheta - (k3t / k1t) * e_theta - k3t * float(xc[_ITH]),
                -(k3y / k2y) * dpsi - (k3y / k1y) * e_yaw - k3y * float(xc[_IYAW]),
            ]
        )
        xdot = np.array(
            [
                -vh_hat + lh1 * (e_h - eh_hat),
                -lh1 * lh2 * (e_h - eh_hat),
                -bh * ((gh - lh2) * e_h + lh2 * eh_hat + vh_hat),
                -vl_hat + ll1 * (e_l - el_hat),
                -ll1 * ll2 * (e_l - el_hat),
                bl * ((gl - ll2) * e_l + ll2 * el_hat + vl_hat),
                e_psi,
                e_phi,
                e_theta,
                e_yaw,
            ]
        )
        cmd = IbvsCommand(f_T, tau, phi_ref, theta_ref, psi_ref, f_bar)
        return xdot, cmd
