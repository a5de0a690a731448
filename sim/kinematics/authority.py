"""How much of the rotors' authority an arm's motion takes (the generic arm profiles' rule).

An arm that moves pushes on the vehicle (eq. 2.50's d_f and d_tau). From level
hover each rotor has a margin before it saturates (:func:`hover_authority`); the
arm's reaction wrench along a profile (:func:`reaction_wrench`) uses a share of
it (:func:`authority_use`). ``sim.scenarios.arm_profiles`` keeps a generic arm's
profile within a fraction of it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin

from sim.core.actuators import Mixer
from uam_pin.frames import T_FLIP
from uam_pin.model import GRAVITY

__all__ = ["hover_authority", "reaction_wrench", "authority_use"]

#: An arm profile ``aref(t) -> (alpha_d, alpha_d_dot, alpha_d_ddot)``, each (n_arm,).
ArmProfile = Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]


def hover_authority(uam) -> np.ndarray:
    """What the rotors can add from level hover, each input alone: (4,) [N, N m, N m, N m].

    From the allocation of ``sim.core.actuators.Mixer`` (``f = B^+ [u, tau_frd]``):
    the rotor thrusts of level hover are ``f_h = B^+ [m g, 0, 0, 0]``, rotor i can
    move by ``d_i = min(f_max - f_h,i, f_h,i - f_min)`` either way, and input j
    alone (total thrust, roll, pitch, yaw torque in FRD) can change by
    ``a_j = min_i d_i / |B^+_ij|`` before a rotor saturates. For the thesis
    quadrotor with SO-101 (hover at 58 % thrust): 15.7 N, 2.78, 2.78, 0.251 N m.
    Zeros if the UAM cannot hover.
    """
    mixer = Mixer(uam.rotors)
    B_pinv = np.linalg.pinv(mixer.B)
    f_h = B_pinv @ np.array([uam.total_mass * GRAVITY, 0.0, 0.0, 0.0])
    d = np.minimum(mixer.f_max - f_h, f_h - mixer.f_min)
    if np.any(d <= 0.0):
        return np.zeros(4)
    col = np.abs(B_pinv)
    return np.array([np.min(d[col[:, j] > 1e-12] / col[col[:, j] > 1e-12, j]) for j in range(4)])


def reaction_wrench(uam, aref: ArmProfile, t_grid) -> np.ndarray:
    """The arm's wrench on the vehicle held level and still at the origin, along ``aref``.

    ``[m d_f, d_tau]`` of eq. 2.50 (``uam_pin.UAM.coupling``) with the vehicle's
    velocity and acceleration zero: the force [N] (NED) and torque [N m] (FRD) the
    rotors must cancel to keep the vehicle still while the arm follows ``aref``.
    It includes the static torque of an arm whose centre of mass is not under the
    body origin (g times the horizontal first moment). From one Pinocchio RNEA per
    time (the base rows, less the UAM's weight).

    Returns:
        (len(t_grid), 6): force NED [N], torque FRD [N m].
    """
    model = uam.model
    data = model.createData()
    weight = np.array([0.0, 0.0, uam.total_mass * GRAVITY])  # NED
    ts = np.asarray(t_grid, dtype=float).reshape(-1)
    out = np.empty((ts.shape[0], 6))
    v, a = np.zeros(model.nv), np.zeros(model.nv)
    for k, t in enumerate(ts):
        alpha, alpha_dot, alpha_ddot = aref(float(t))
        v[6:], a[6:] = alpha_dot, alpha_ddot
        tau = pin.rnea(model, data, uam.neutral_q(alpha), v, a)
        out[k, 0:3] = -(T_FLIP @ tau[0:3]) - weight  # m d_f, eq. 2.50a with v_dot = 0
        out[k, 3:6] = -(T_FLIP @ tau[3:6])  # d_tau, eq. 2.50b with omega = 0
    return out


def authority_use(uam, aref: ArmProfile, t_grid) -> np.ndarray:
    """Share of the hover authority the arm's reaction takes, per time: (len(t_grid),).

    ``use = ||F|| / a_u + sum_j |tau_j| / a_tau,j`` with (F, tau) the
    :func:`reaction_wrench` and a the :func:`hover_authority` (the whole force
    counted against the thrust margin, conservatively). ``use <= 1`` guarantees
    that the rotors can cancel the reaction from level hover without saturating:
    each rotor moves by at most ``sum_j |w_j| |B^+_ij| <= d_i sum_j |w_j| / a_j``.
    """
    auth = hover_authority(uam)
    w = reaction_wrench(uam, aref, t_grid)
    if np.any(auth <= 0.0):
        return np.full(w.shape[0], np.inf)
    return np.linalg.norm(w[:, 0:3], axis=1) / auth[0] + np.abs(w[:, 3:6]) @ (1.0 / auth[1:])
