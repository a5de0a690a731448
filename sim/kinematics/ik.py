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

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from sim.kinematics.limits import search_bounds
from uam_pin.errors import IKError, InputError
from uam_pin.frames import T_FLIP, R_from_euler_zyx

__all__ = [
    "IKOptions",
    "IKResult",
    "solve_ik",
    "ee_pose_world",
    "base_q",
    "body_target_to_world",
]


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


@dataclass(frozen=True)
class IKOptions:
    """How :func:`solve_ik` searches.

    Attributes:
        alpha0: (n_arm,) first start [rad]; None: zeros clipped to the limits.
        lower, upper: (n_arm,) limits [rad]; None: the arm's URDF limits.
        tol: position tolerance [m]; tol_rot: rotation tolerance [rad].
        max_iter: iterations per start; n_restarts: extra seeded starts; seed: their seed.
        best_effort: return the least-residual result instead of raising when no
            start converges (the caller checks ``position_error``).
    """

    alpha0: np.ndarray | None = None
    lower: np.ndarray | None = None
    upper: np.ndarray | None = None
    tol: float = 1e-6
    tol_rot: float = 1e-5
    max_iter: int = 300
    n_restarts: int = 8
    seed: int = 0
    best_effort: bool = False


def solve_ik(
    uam,
    target,
    q_base=None,
    *,
    frame: str | None = None,
    orientation: bool = False,
    options: IKOptions = IKOptions(),  # noqa: B008 - frozen, never mutated
) -> IKResult:
    """Joint angles that put the end effector at ``target``, base held at ``q_base``.

    Args:
        uam: a ``uam_pin.UAM``.
        target: (3,) world position (NWU) [m], or a ``pin.SE3`` world placement
            (its rotation is used only when ``orientation`` is True).
        q_base: (nq,) configuration whose base part (first 7 entries) is used;
            default the base at the origin, level.
        frame: frame to place (default ``uam.ee_frame``).
        orientation: also match the rotation of ``target`` (6-D task).
        options: starts, limits, tolerances (:class:`IKOptions`).

    Returns:
        :class:`IKResult` of the first start that converges (or the best one).

    Raises:
        IKError: no start reaches the tolerance within the limits (names the best
            residual), or the UAM has no arm / end effector.
    """
    fid = _frame_id(uam, frame)
    lo, hi = _limits(uam, options)
    tgt = _target_placement(target, orientation)
    q = uam.neutral_q() if q_base is None else np.asarray(q_base, float).copy()
    if q.shape != (uam.nq,):
        raise InputError(f"IK q_base: expected shape ({uam.nq},), got {q.shape}")
    starts = _starts(uam.n_arm, lo, hi, options)
    best = None
    for k, a in enumerate(starts):
        a, pe, re, cost, it = _descend(uam, q, fid, tgt, orientation, a, lo, hi, options)
        if pe < options.tol and (not orientation or re < options.tol_rot):
            return IKResult(
                alpha=a, position_error=pe, orientation_error=re, iterations=it, start=k
            )
        if best is None or cost < best[0]:
            best = (cost, IKResult(alpha=a.copy(), position_error=pe, orientation_error=re,
                                   iterations=it, start=k))  # fmt: skip
    if options.best_effort:
        return best[1]
    raise IKError(
        f"IK: target {np.round(tgt.translation, 4).tolist()} (world, m) for frame "
        f"{uam.model.frames[fid].name!r} is unreachable within the joint limits: best residual "
        f"{best[1].position_error:.3g} m"
        + (f", {best[1].orientation_error:.3g} rad" if orientation else "")
        + f" after {len(starts)} starts"
    )


def _limits(uam, options: IKOptions) -> tuple[np.ndarray, np.ndarray]:
    n = uam.n_arm
    lo = np.asarray(uam.arm_lower if options.lower is None else options.lower, float)
    hi = np.asarray(uam.arm_upper if options.upper is None else options.upper, float)
    if lo.shape != (n,) or hi.shape != (n,):
        raise InputError(f"IK limits: expected ({n},) arrays, got {lo.shape}, {hi.shape}")
    return lo, hi


def _target_placement(target, orientation: bool) -> pin.SE3:
    if isinstance(target, pin.SE3):
        return pin.SE3(target)
    p = np.asarray(target, float).reshape(-1)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise InputError(f"IK target: expected a finite (3,) position, got {target!r}")
    if orientation:
        raise InputError("IK: orientation=True needs a pin.SE3 target")
    return pin.SE3(np.eye(3), p)


def _starts(n: int, lo: np.ndarray, hi: np.ndarray, options: IKOptions) -> list[np.ndarray]:
    """``alpha0`` (zeros) clipped to the limits, then seeded uniform starts over one turn."""
    slo, shi = search_bounds(lo, hi)
    alpha0 = np.zeros(n) if options.alpha0 is None else np.asarray(options.alpha0, float)
    rng = np.random.default_rng(options.seed)
    return [np.clip(alpha0, lo, hi)] + [rng.uniform(slo, shi) for _ in range(options.n_restarts)]


def _descend(uam, q, fid, tgt, orientation, a, lo, hi, options: IKOptions):
    """Levenberg-Marquardt from ``a`` (module docstring); returns (alpha, |e_p|, |e_R|,
    cost, iterations). ``q`` is the work configuration (its arm part is overwritten)."""
    a = a.copy()
    lam = 1e-2
    n = a.shape[0]
    q[7:] = a
    e, J, pe, re = _error_and_jacobian(uam, q, fid, tgt, orientation)
    cost = float(e @ e)
    it = 0
    for it in range(1, options.max_iter + 1):  # noqa: B007
        if pe < options.tol and (not orientation or re < options.tol_rot):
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
    return a, pe, re, cost, it
