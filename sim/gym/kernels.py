"""The compiled rows of the environments: actions in, observations and rewards out.

One row a vehicle, as every kernel of the engine (``sim.core``): the same per-row code
runs for one environment and for N, so a vector environment's rows are bitwise those of
N single ones. Layouts (``sim.gym`` docs, ``docs/gym.md``):

- action row ``A`` (n_act,), normalized to [-1, 1] and clipped there; column c becomes
  the physical input ``OFFSET[c] + SCALE[c] a_c`` (``scale_actions``); the first
  ``VEH.shape[1]`` columns go to the vehicle (rotor thrusts [N], or [u [N], tau_frd
  [N m]]), the rest to the arm joints [N m];
- observation row (``observe_rows``), thesis frames (NED world, FRD body):

  ====================  =====  ==============================================
  columns               size   content
  ====================  =====  ==============================================
  ``O_P``               3      p^n [m]
  ``O_V``               3      v^n = p_dot^n [m/s]
  ``O_R``               9      R_b^n, row-major
  ``O_OMEGA``           3      omega (FRD) [rad/s]
  ``O_E_P``             3      e_p = p - p_d [m]
  ``O_E_V``             3      e_v = v - v_d [m/s]
  ``O_E_PSI``           1      e_psi = wrap(psi - psi_d) [rad]
  ``O_ARM``             3 n    alpha [rad], alpha_dot [rad/s], alpha - alpha_d [rad]
  then                  n_xc   the controller state row (``observe_estimates``)
  ====================  =====  ==============================================

  A non-finite entry (a vehicle that diverged) is written as 0;
- reward (``observe_rows``), with the weights ``W`` = [alive, position, velocity, yaw,
  arm, effort, divergence]::

    r = w_alive - w_p |e_p| - w_v |e_v| - w_psi |e_psi| - w_arm |e_alpha|
        - w_effort mean(a^2) - w_div [diverged]

  (|.| the Euclidean norm; a non-finite error counts as the divergence alone).
"""

from __future__ import annotations

import math

from uam_pin.jit import njit
from uam_pin.types import REF_P, REF_PSI, REF_V, STATE_ETA, STATE_OMEGA, STATE_P, STATE_R, STATE_V

__all__ = [
    "O_P",
    "O_V",
    "O_R",
    "O_OMEGA",
    "O_E_P",
    "O_E_V",
    "O_E_PSI",
    "O_ARM",
    "obs_size",
    "obs_names",
    "scale_actions",
    "observe_rows",
    "REWARD_KEYS",
]

O_P, O_V, O_R, O_OMEGA, O_E_P, O_E_V, O_E_PSI, O_ARM = 0, 3, 6, 15, 18, 21, 24, 25
#: The reward weights, in the order of the kernel's ``W`` row.
REWARD_KEYS = ("alive", "position", "velocity", "yaw", "arm", "effort", "divergence")
_TWO_PI = 2.0 * math.pi


def obs_size(n_arm: int, n_xc: int) -> int:
    """Columns of an observation row (module docstring)."""
    return O_ARM + 3 * n_arm + n_xc


def obs_names(joints: list[str], xc_names: list[str]) -> list[str]:
    """The name of each observation column (module docstring)."""
    names = [f"p_ned.{i}" for i in range(3)] + [f"v_ned.{i}" for i in range(3)]
    names += [f"R_ned_frd.{i}{j}" for i in range(3) for j in range(3)]
    names += [f"omega_frd.{i}" for i in range(3)] + [f"e_p.{i}" for i in range(3)]
    names += [f"e_v.{i}" for i in range(3)] + ["e_psi"]
    names += [f"alpha.{j}" for j in joints] + [f"alpha_dot.{j}" for j in joints]
    return names + [f"e_alpha.{j}" for j in joints] + list(xc_names)


@njit(cache=True)
def scale_actions(A, OFFSET, SCALE, VEH, ARM, active):
    """Clip each action row to [-1, 1] in place and write the physical inputs
    ``OFFSET + SCALE a`` into VEH (the first columns) and ARM (the rest)."""
    nv = VEH.shape[1]
    for k in range(A.shape[0]):
        if not active[k]:
            continue
        for c in range(A.shape[1]):
            a = A[k, c]
            if a < -1.0:
                a = -1.0
            elif a > 1.0:
                a = 1.0
            A[k, c] = a
            x = OFFSET[c] + SCALE[c] * a
            if c < nv:
                VEH[k, c] = x
            else:
                ARM[k, c - nv] = x


@njit(cache=True)
def _finite(x):
    return x if math.isfinite(x) else 0.0


@njit(cache=True)
def _norm3(a, b, c):
    return math.sqrt(a * a + b * b + c * c)


@njit(cache=True)
def observe_rows(Y, REF, Q, V, AREF, XC, n_xc, A, W, diverged, OBS, R):
    """Observation rows OBS (K, obs_size) and rewards R (K,) of every vehicle (module
    docstring); ``n_xc`` controller-state columns are appended (0: none)."""
    n_arm = V.shape[1] - 6
    nq = Q.shape[1]
    for k in range(Y.shape[0]):
        y, ref, o = Y[k], REF[k], OBS[k]
        for i in range(3):
            o[O_P + i] = y[STATE_P + i]
            o[O_V + i] = y[STATE_V + i]
            o[O_OMEGA + i] = y[STATE_OMEGA + i]
            o[O_E_P + i] = y[STATE_P + i] - ref[REF_P + i]
            o[O_E_V + i] = y[STATE_V + i] - ref[REF_V + i]
        for i in range(9):
            o[O_R + i] = y[STATE_R + i]
        o[O_E_PSI] = (y[STATE_ETA + 2] - ref[REF_PSI] + math.pi) % _TWO_PI - math.pi
        e_arm = 0.0
        for j in range(n_arm):
            alpha = Q[k, nq - n_arm + j]
            e = alpha - AREF[k, j]
            o[O_ARM + j] = alpha
            o[O_ARM + n_arm + j] = V[k, 6 + j]
            o[O_ARM + 2 * n_arm + j] = e
            e_arm += e * e
        base = O_ARM + 3 * n_arm
        for i in range(n_xc):
            o[base + i] = XC[k, i]
        e_p = _norm3(o[O_E_P], o[O_E_P + 1], o[O_E_P + 2])
        e_v = _norm3(o[O_E_V], o[O_E_V + 1], o[O_E_V + 2])
        effort = 0.0
        for c in range(A.shape[1]):
            effort += A[k, c] * A[k, c]
        if A.shape[1] > 0:
            effort = effort / A.shape[1]
        cost = (W[1] * e_p + W[2] * e_v + W[3] * abs(o[O_E_PSI]) + W[4] * math.sqrt(e_arm)
                + W[5] * effort)  # fmt: skip
        r = W[0] - _finite(cost)
        if diverged[k] or not math.isfinite(cost):
            r = r - W[6]
        R[k] = r
        for i in range(o.shape[0]):
            o[i] = _finite(o[i])
