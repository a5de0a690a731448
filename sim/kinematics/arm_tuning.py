"""Joint PID gains for any arm, from its inertia as seen on the flying vehicle.

On a free-flying base the arm's joints see the Schur complement of the base in
the joint-space inertia, ``M_s = M_aa - M_ab M_bb^-1 M_ba``, not M_aa. Gains are
placed per joint on its diagonal: ``kp_i = I_i w^2``, ``kd_i = 2 zeta w I_i``,
``ki_i = kp_i w_i`` with w = 25 rad/s, zeta = 1, w_i = 2 rad/s. A sampled PD loop
stays well resolved while the fastest rate of the coupled arm, the largest
eigenvalue of ``M_s^-1 K_d`` (and ``sqrt`` of that of ``M_s^-1 K_p``), times the
control period stays small; both gain sets are scaled down uniformly if those
products exceed 0.3 (see controllers/arm_pid.py for the thesis arm's coupled mode).
Capping every joint by the lightest one instead (the first version) left the
heavy joints of SO-101 almost undamped, and its pick-and-place diverged.
The thesis arm keeps the documented defaults of ``controllers.arm_pid``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["auto_arm_gains"]

OMEGA_RAD_S = 25.0
ZETA = 1.0
INTEGRAL_ZERO_RAD_S = 2.0
KD_DT_OVER_INERTIA_MAX = 0.3


def auto_arm_gains(uam, alpha: np.ndarray, control_dt: float) -> dict[str, np.ndarray]:
    """kp, ki, kd (n_arm,) for ``uam``'s arm at pose ``alpha`` and sample time [s]."""
    M = pin.crba(uam.model, uam.model.createData(), uam.neutral_q(alpha))
    M = np.triu(M) + np.triu(M, 1).T
    Mbb, Mba, Maa = M[:6, :6], M[:6, 6:], M[6:, 6:]
    schur = Maa - Mba.T @ np.linalg.solve(Mbb, Mba)
    inertia = np.diag(schur).copy()
    kp = inertia * OMEGA_RAD_S**2
    kd = 2.0 * ZETA * OMEGA_RAD_S * inertia
    rate_d = float(np.max(np.abs(np.linalg.eigvals(np.linalg.solve(schur, np.diag(kd))))))
    rate_p = float(np.sqrt(np.max(np.abs(np.linalg.eigvals(np.linalg.solve(schur, np.diag(kp)))))))
    scale_d = min(1.0, KD_DT_OVER_INERTIA_MAX / (rate_d * control_dt))
    scale_p = min(1.0, (KD_DT_OVER_INERTIA_MAX / (rate_p * control_dt)) ** 2)
    kp, kd = kp * scale_p, kd * scale_d
    return {"kp": kp, "ki": kp * INTEGRAL_ZERO_RAD_S, "kd": kd}
