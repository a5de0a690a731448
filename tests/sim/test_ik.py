"""Damped least-squares IK on Pinocchio: FK(IK(target)) == target, limits, unreachable."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from sim.kinematics.ik import IKOptions, base_q, body_target_to_world, ee_pose_world, solve_ik
from uam_pin import UAM
from uam_pin.errors import IKError, UamError


def _fk(uam, q, alpha):
    q = q.copy()
    q[7:] = alpha
    return ee_pose_world(uam, q)


def test_thesis_arm_planar_targets(thesis):
    """Targets in the body x-z plane (FRD), base at a tilted, yawed pose."""
    rng = np.random.default_rng(0)
    p_ned, eta = np.array([1.0, -2.0, -1.5]), np.array([0.1, -0.15, 0.8])
    q0 = base_q(thesis, p_ned, eta)
    for _ in range(25):
        # reachable annulus about the shoulder: 0.1 m < r < 0.5 m
        r, th = rng.uniform(0.12, 0.48), rng.uniform(-math.pi, math.pi)
        p_frd = np.array([0.0, 0.0, 0.05]) + r * np.array([math.sin(th), 0.0, math.cos(th)])
        target = body_target_to_world(p_frd, p_ned, eta)
        res = solve_ik(thesis, target, q_base=q0)
        got = _fk(thesis, q0, res.alpha).translation
        np.testing.assert_allclose(got, target, atol=1e-6)
        assert res.position_error < 1e-6
        assert np.all(res.alpha >= thesis.arm_lower) and np.all(res.alpha <= thesis.arm_upper)


def test_thesis_arm_analytic_solution(thesis):
    """A planar 2-link arm: the elbow angle satisfies the law of cosines."""
    q0 = thesis.neutral_q()
    p_frd = np.array([0.3, 0.0, 0.05 + 0.2])
    res = solve_ik(thesis, body_target_to_world(p_frd), q_base=q0, options=IKOptions(tol=1e-10))
    d2 = 0.3**2 + 0.2**2
    cos_a2 = (d2 - 0.2**2 - 0.3**2) / (2 * 0.2 * 0.3)
    assert math.cos(res.alpha[1]) == pytest.approx(cos_a2, abs=1e-8)


def test_thesis_arm_unreachable(thesis):
    q0 = thesis.neutral_q()
    with pytest.raises(IKError, match="unreachable") as exc:
        solve_ik(thesis, body_target_to_world([0.0, 0.2, 0.3]), q_base=q0)  # out of plane
    assert isinstance(exc.value, UamError)
    with pytest.raises(IKError, match="unreachable"):
        solve_ik(thesis, body_target_to_world([0.6, 0.0, 0.05]), q_base=q0)  # beyond 0.5 m
    best = solve_ik(thesis, body_target_to_world([0.0, 0.2, 0.3]), q_base=q0,
                    options=IKOptions(best_effort=True))
    assert best.position_error == pytest.approx(0.2, abs=1e-4)  # the y offset cannot be removed


def test_so101_position_and_pose(so101):
    rng = np.random.default_rng(1)
    q0 = base_q(so101, [0.5, 0.5, -2.0], [0.05, 0.1, -1.0])
    lo, hi = so101.arm_lower, so101.arm_upper
    for _ in range(10):
        a_true = rng.uniform(lo + 0.1, hi - 0.1)
        target = _fk(so101, q0, a_true)
        res = solve_ik(so101, target.translation, q_base=q0)
        np.testing.assert_allclose(
            _fk(so101, q0, res.alpha).translation, target.translation, atol=1e-6
        )
        res6 = solve_ik(so101, target, q_base=q0, orientation=True)
        got = _fk(so101, q0, res6.alpha)
        assert np.linalg.norm(pin.log6(got.actInv(target)).vector) < 1e-5
        assert np.all(res6.alpha >= lo - 1e-12) and np.all(res6.alpha <= hi + 1e-12)


def test_so101_respects_narrowed_limits(so101):
    """With a joint clamped the solver uses the others (projection onto the limits)."""
    q0 = so101.neutral_q()
    a_true = np.array([0.3, 0.4, -0.5, 0.6, 0.0, 0.2])
    target = _fk(so101, q0, a_true).translation
    lo, hi = so101.arm_lower.copy(), so101.arm_upper.copy()
    lo[3], hi[3] = -0.05, 0.05  # wrist_flex nearly locked
    res = solve_ik(so101, target, q_base=q0, options=IKOptions(lower=lo, upper=hi))
    assert -0.05 <= res.alpha[3] <= 0.05
    np.testing.assert_allclose(_fk(so101, q0, res.alpha).translation, target, atol=1e-6)


def test_deterministic(so101):
    q0 = so101.neutral_q()
    t = body_target_to_world([0.25, 0.05, 0.3])
    a = solve_ik(so101, t, q_base=q0).alpha
    b = solve_ik(so101, t, q_base=q0).alpha
    np.testing.assert_array_equal(a, b)


def test_bare_vehicle():
    with pytest.raises(IKError, match="no arm"):
        solve_ik(UAM.load(arm=None), [0.0, 0.0, -0.3])
