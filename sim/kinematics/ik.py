"""Damped least-squares inverse kinematics of the end effector, on Pinocchio.

The vehicle base is held at a given pose; only the arm joints move. Each
iteration is a Levenberg-Marquardt step

    dalpha = J^T (J J^T + lambda^2 I)^-1 e

on the free joints, with the damping lambda adapted (halved after a step that
lowers the error, doubled and the step rejected otherwise). Joint limits are
handled by projection: the new alpha is clipped to [lower, upper], and a joint
sitting at a limit whose step points outwards is removed from J for that
iteration (an active set). Starts: ``alpha0`` (default: the zero pose clipped to
the limits), then seeded uniform starts inside the limits; deterministic.

Targets are positions (and optionally orientations) of the end-effector frame in
the Pinocchio world (NWU). :func:`body_target_to_world` converts a point given in
the thesis body frame (FRD) at a base pose given in NED.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from uam_pin.errors import InputError, UamError
from uam_pin.frames import T_FLIP, R_from_euler_zyx

__all__ = ["IKError", "IKResult", "solve_ik", "ee_pose_world", "base_q", "body_target_to_world"]


class IKError(UamError, ValueError):
    """The IK target is unreachable within the joint limits (or the UAM has no arm/EE)."""


@dataclass(frozen=True)
class IKResult:
    """IK solution: joint angles (n_arm,) [rad], final position error [m],
    orientation error [rad] (0 if not requested), iterations, start index used."""

    alpha: np.ndarray
    position_error: float
    orientation_error: float
    iterations: int
    start: int


def base_q(uam, p_ned=(0.0, 0.0, 0.0), eta=(0.0, 0.0, 0.0), alpha=None) -> np.ndarray:
    """Pinocchio q with the base at ``p_ned`` [m] (NED), attitude ``eta`` ZYX [rad]."""
    R = R_from_euler_zyx(np.asarray(eta, float))
    quat = pin.Quaternion(T_FLIP @ R @ T_FLIP)
    quat.normalize()
    q = uam.neutral_q(alpha)
    q[0:3] = T_FLIP @ np.asarray(p_ned, float)
    q[3:7] = quat.coeffs()
    return q


def body_target_to_world(p_frd, p_ned=(0.0, 0.0, 0.0), eta=(0.0, 0.0, 0.0)) -> np.ndarray:
    """World (NWU) position of a point p_frd [m] of the body at base pose (p_ned, eta)."""
    R = R_from_euler_zyx(np.asarray(eta, float))
    return T_FLIP @ (np.asarray(p_ned, float) + R @ np.asarray(p_frd, float))


def ee_pose_world(uam, q, frame: str | None = None) -> pin.SE3:
    """Placement of the end-effector (or ``frame``) in the world (NWU) at q."""
    fid = _frame_id(uam, frame)
    pin.framesForwardKinematics(uam.model, uam.data, q)
    return pin.SE3(uam.data.oMf[fid])


def _frame_id(uam, frame: str | None) -> int:
    if uam.n_arm == 0:
        raise IKError("IK: the UAM has no arm (arm = none)")
    name = uam.ee_frame if frame is None else frame
    if name is None:
        raise IKError("IK: the arm has no end-effector frame; pass frame=<name>")
    if not uam.model.existFrame(name):
        raise IKError(f"IK: frame {name!r} not found in the UAM model")
    return uam.model.getFrameId(name)


def _error_and_jacobian(uam, q, fid, target: pin.SE3, orientation: bool):
    model, data = uam.model, uam.data
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    oMf = data.oMf[fid]
    if not orientation:
        e = target.translation - oMf.translation
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3, 6:]
        return e, J, float(np.linalg.norm(e)), 0.0
    iMd = oMf.actInv(target)
    err = pin.log6(iMd).vector  # in the frame, [v; w]
    J_local = pin.getFrameJacobian(model, data, fid, pin.LOCAL)[:, 6:]
    J = pin.Jlog6(iMd.inverse()) @ J_local  # err(alpha + d) = err - J d (first order)
    e = err
    pos = float(np.linalg.norm(target.translation - oMf.translation))
    return e, J, pos, float(np.linalg.norm(err[3:]))


def solve_ik(
    uam,
    target,
    q_base=None,
    alpha0=None,
    frame: str | None = None,
    orientation: bool = False,
    lower=None,
    upper=None,
    tol: float = 1e-6,
    tol_rot: float = 1e-5,
    max_iter: int = 300,
    n_restarts: int = 8,
    seed: int = 0,
    best_effort: bool = False,
) -> IKResult:
    """Joint angles that put the end effector at ``target``, base held at ``q_base``.

    Args:
        uam: a ``uam_pin.UAM``.
        target: (3,) world position (NWU) [m], or a ``pin.SE3`` world placement
            (its rotation is used only when ``orientation`` is True).
        q_base: (nq,) configuration whose base part (first 7 entries) is used;
            default the base at the origin, level.
        alpha0: (n_arm,) first start [rad]; default zeros clipped to the limits.
        frame: frame to place (default ``uam.ee_frame``).
        orientation: also match the rotation of ``target`` (6-D task).
        lower, upper: (n_arm,) limits [rad]; default the arm's URDF limits.
        tol: position tolerance [m]; tol_rot: rotation tolerance [rad].
        max_iter: iterations per start; n_restarts: extra seeded starts.
        seed: seed of the extra starts.
        best_effort: return the least-residual result instead of raising when no
            start converges (the caller checks ``position_error``).

    Returns:
        :class:`IKResult` of the first start that converges (or the best one).

    Raises:
        IKError: no start reaches the tolerance within the limits (names the best
            residual), or the UAM has no arm / end effector.
    """
    fid = _frame_id(uam, frame)
    n = uam.n_arm
    lo = np.asarray(uam.arm_lower if lower is None else lower, float)
    hi = np.asarray(uam.arm_upper if upper is None else upper, float)
    if lo.shape != (n,) or hi.shape != (n,):
        raise InputError(f"IK limits: expected ({n},) arrays, got {lo.shape}, {hi.shape}")
    if isinstance(target, pin.SE3):
        tgt = pin.SE3(target)
    else:
        p = np.asarray(target, float).reshape(-1)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise InputError(f"IK target: expected a finite (3,) position, got {target!r}")
        tgt = pin.SE3(np.eye(3), p)
        if orientation:
            raise InputError("IK: orientation=True needs a pin.SE3 target")
    q = uam.neutral_q() if q_base is None else np.asarray(q_base, float).copy()
    if q.shape != (uam.nq,):
        raise InputError(f"IK q_base: expected shape ({uam.nq},), got {q.shape}")
    # search over one turn for joints with very wide limits
    slo, shi = lo.copy(), hi.copy()
    wide = (hi - lo) > 2 * math.pi
    slo[wide], shi[wide] = np.maximum(lo[wide], -math.pi), np.minimum(hi[wide], math.pi)
    first = np.clip(np.zeros(n) if alpha0 is None else np.asarray(alpha0, float), lo, hi)
    rng = np.random.default_rng(seed)
    starts = [first] + [rng.uniform(slo, shi) for _ in range(n_restarts)]

    best = None
    for k, a in enumerate(starts):
        a = a.copy()
        lam = 1e-2
        q[7:] = a
        e, J, pe, re = _error_and_jacobian(uam, q, fid, tgt, orientation)
        cost = float(e @ e)
        it = 0
        for it in range(1, max_iter + 1):  # noqa: B007
            if pe < tol and (not orientation or re < tol_rot):
                break
            # both tasks linearise as e(alpha + d) = e - J d: J^T e is the descent direction
            grad = J.T @ e
            free = ~(((a <= lo) & (grad < 0)) | ((a >= hi) & (grad > 0)))
            if not np.any(free):
                break
            Jf = J[:, free]
            step = np.zeros(n)
            step[free] = Jf.T @ np.linalg.solve(Jf @ Jf.T + lam**2 * np.eye(len(e)), e)
            a_new = np.clip(a + step, lo, hi)
            q[7:] = a_new
            e_new, J_new, pe_new, re_new = _error_and_jacobian(uam, q, fid, tgt, orientation)
            cost_new = float(e_new @ e_new)
            if cost_new < cost:
                a, e, J, pe, re, cost = a_new, e_new, J_new, pe_new, re_new, cost_new
                lam = max(lam * 0.5, 1e-6)
            else:
                lam *= 2.0
                q[7:] = a
                if lam > 1e4:
                    break
        if pe < tol and (not orientation or re < tol_rot):
            return IKResult(
                alpha=a, position_error=pe, orientation_error=re, iterations=it, start=k
            )
        if best is None or cost < best[0]:
            best = (cost, pe, re, a.copy(), it, k)
    if best_effort:
        return IKResult(
            alpha=best[3],
            position_error=best[1],
            orientation_error=best[2],
            iterations=best[4],
            start=best[5],
        )
    raise IKError(
        f"IK: target {np.round(tgt.translation, 4).tolist()} (world, m) for frame "
        f"{uam.model.frames[fid].name!r} is unreachable within the joint limits: best residual "
        f"{best[1]:.3g} m"
        + (f", {best[2]:.3g} rad" if orientation else "")
        + f" after {len(starts)} starts"
    )
