"""Camera, line targets and moment features (eqs. 2.8, 2.12, 2.24, 2.27-2.35)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.scenarios.ibvs import initial_placement_thesis
from sim.vision.camera import Camera, camera_footprint
from sim.vision.features import (
    EPSILON_LATERAL,
    desired_mu,
    image_lines,
    moment_features,
    true_features,
    virtual_lines,
    virtual_lines_exact,
)
from sim.vision.sensors import TABLE_3_1_NOISE, IbvsSensors, NoiseSpec
from sim.vision.targets import LineTarget, parallel_lines, piecewise_linear_lines
from uam_pin.errors import UamError, VisionError
from uam_pin.frames import R_from_euler_zyx

LAM = 415.0
X3S = 6.0


@pytest.fixture(scope="module")
def thesis_target():
    return initial_placement_thesis()


def _features(target, p, eta, lam_nom=LAM, cam=None):
    cam = cam or Camera(focal_px=LAM)
    R = R_from_euler_zyx(eta)
    a, r, vis, _ = image_lines(target, cam, p, R)
    assert np.all(vis)
    av, rv = virtual_lines(a, r, eta[0], eta[1], lam_nom)
    return moment_features(av, rv, desired_mu(target, cam, X3S))


def test_projection_eq_2_8():
    cam = Camera()
    X = np.array([[0.3, -0.2, 4.0], [1.0, 2.0, 5.0]])
    y = cam.project(X)
    np.testing.assert_allclose(y, LAM * X[:, :2] / X[:, 2:3])


def test_image_line_contains_projected_points(thesis_target):
    """Points of a 3-D line project onto y1 sin(a) + y2 cos(a) = rho (eq. 2.12)."""
    rng = np.random.default_rng(1)
    cam = Camera()
    for _ in range(5):
        eta = rng.uniform(-0.3, 0.3, 3)
        p = np.array([-0.3, 0.0, -5.0]) + rng.uniform(-0.5, 0.5, 3)
        R = R_from_euler_zyx(eta)
        a, r, vis, _ = image_lines(thesis_target, cam, p, R)
        assert np.all(vis)
        for k, poly in enumerate(thesis_target.polylines):
            s = rng.uniform(0.49, 0.51, 4)  # points near the middle of the long segment
            P = np.column_stack([poly[0] + s[:, None] * (poly[1] - poly[0]), np.zeros(4)])
            X = (P - p) @ R
            y = cam.project(X[X[:, 2] > 0])
            res = y[:, 0] * math.sin(a[k]) + y[:, 1] * math.cos(a[k]) - r[k]
            np.testing.assert_allclose(res, 0.0, atol=1e-6)


def test_virtual_lines_match_geometry(thesis_target):
    """eq. 2.24 with the true focal length and attitude equals the closed form in V.

    alpha^v = psi - psi_line and rho^v = lambda c / X3^v; this also checks the sign
    fix of the printed normalization (rho^v = -l3 / ||(l1, l2)|| drops sign(l2)).
    """
    rng = np.random.default_rng(2)
    cam = Camera()
    for _ in range(20):
        eta = rng.uniform(-0.4, 0.4, 3)
        p = np.array([-0.3, 0.0, -5.0]) + rng.uniform(-0.5, 0.5, 3)
        a, r, vis, _ = image_lines(thesis_target, cam, p, R_from_euler_zyx(eta))
        av, rv = virtual_lines(a, r, eta[0], eta[1], LAM)
        ae, re = virtual_lines_exact(thesis_target, LAM, p, eta[2])
        np.testing.assert_allclose(av, ae, atol=1e-9)
        np.testing.assert_allclose(rv, re, atol=1e-6)


def test_features_independent_of_roll_pitch(thesis_target):
    """The virtual camera removes the perspective effect of roll and pitch (Sec. 2.2.2)."""
    p = np.array([-0.3, 0.0, -5.0])
    s0 = _features(thesis_target, p, np.zeros(3))
    for eta in ([0.2, 0.0, 0.0], [0.0, -0.25, 0.0], [0.15, 0.1, 0.0]):
        np.testing.assert_allclose(_features(thesis_target, p, np.array(eta)), s0, atol=1e-9)
    # with a wrong focal length in H the compensation is no longer exact
    s_bad = _features(thesis_target, p, np.array([0.1, 0.0, 0.0]), lam_nom=1.2 * LAM)
    assert abs(s_bad[2] - s0[2]) > 1e-3


def test_thesis_initial_features(thesis_target):
    """Placement of Sec. 3.3: (s_psi0, s_h0, s_l0) = (0.35 pi, 5/6, 0.35) at p0.

    The printed rho_m = 770 px would give s_l = eps rho_m s_h = 6.4, not 0.35; the
    placement gives rho_m = 42.0 px. s_h0 = 5/6, not the printed 0.82 (docs/errata/ch3.md).
    """
    p0 = np.array([-0.3, 0.0, -5.0])
    s = _features(thesis_target, p0, np.zeros(3))
    np.testing.assert_allclose(s, [0.35 * math.pi, 5.0 / 6.0, 0.35], atol=1e-9)
    _, rho = virtual_lines_exact(thesis_target, LAM, p0, 0.0)
    assert rho.mean() == pytest.approx(42.0, abs=0.1)
    assert EPSILON_LATERAL * 770.0 * s[1] == pytest.approx(6.42, abs=0.01)
    # the line heading is psi - s_psi0 and the spacing 1/sqrt(3)
    d = thesis_target.polylines[0][1] - thesis_target.polylines[0][0]
    assert math.atan2(d[1], d[0]) == pytest.approx(-0.35 * math.pi)
    gap = thesis_target.polylines[1][0] - thesis_target.polylines[0][0]
    assert abs(d[0] * gap[1] - d[1] * gap[0]) / np.linalg.norm(d) == pytest.approx(1 / math.sqrt(3))


def test_feature_kinematics_finite_differences(thesis_target):
    """eqs. 2.32, 2.34, 2.35: s_h' = -v3/X3*, s_l' = -eps lam/X3* (v1 sin a + v2 cos a).

    And s_psi' = psi'.

    Checks the sign of the line angle against alpha_m' = psi' (eq. 2.28).
    """
    rng = np.random.default_rng(3)
    h = 1e-6
    for _ in range(5):
        p = np.array([-0.3, 0.0, -5.0]) + rng.uniform(-0.3, 0.3, 3)
        eta = np.array([*rng.uniform(-0.2, 0.2, 2), rng.uniform(-0.5, 0.5)])
        v_v = rng.uniform(-1.0, 1.0, 3)  # velocity in V
        psi_dot = rng.uniform(-1, 1)
        cz, sz = math.cos(eta[2]), math.sin(eta[2])
        v_ned = np.array([cz * v_v[0] - sz * v_v[1], sz * v_v[0] + cz * v_v[1], v_v[2]])
        s0 = _features(thesis_target, p, eta)
        s1 = _features(thesis_target, p + h * v_ned, eta + h * np.array([0, 0, psi_dot]))
        sdot = (s1 - s0) / h
        a = s0[0]
        assert sdot[0] == pytest.approx(psi_dot, abs=1e-4)
        s2 = _features(thesis_target, p + h * v_ned, eta)  # translation only
        sdot = (s2 - s0) / h
        assert sdot[1] == pytest.approx(-v_v[2] / X3S, abs=1e-4)
        expect = -EPSILON_LATERAL * LAM / X3S * (v_v[0] * math.sin(a) + v_v[1] * math.cos(a))
        assert sdot[2] == pytest.approx(expect, abs=1e-4)


def test_branch_alignment_near_vertical_lines():
    """Lines at alpha ~ +-pi/2 on different branches still average to s_psi ~ pi/2."""
    a = np.array([0.5 * math.pi - 1e-3, -0.5 * math.pi + 1e-3])
    rho = np.array([10.0, -30.0])  # second line on the other branch: (a + pi, -rho)
    s = moment_features(a, rho, mu_star=800.0)
    assert abs(abs(s[0]) - 0.5 * math.pi) < 2e-3
    # same lines written on one branch give the same mu, s_h
    s_same = moment_features(np.array([a[0], a[1] + math.pi]), np.array([10.0, 30.0]), 800.0)
    assert s[1] == pytest.approx(s_same[1])


def test_field_of_view_target_lost(thesis_target):
    """A line that leaves the image is reported as not visible (data), not an exception."""
    cam = Camera()
    far = np.array([30.0, 30.0, -5.0])
    _, _, vis, length = image_lines(thesis_target, cam, far, np.eye(3))
    assert not np.any(vis) and np.all(length == 0.0)
    s, ok = true_features(thesis_target, cam, far, np.eye(3), 100.0)
    assert not ok and np.all(np.isnan(s))
    sens = IbvsSensors(thesis_target, cam, LAM, 100.0, NoiseSpec(), np.random.default_rng(0))
    _, frame, _ = sens.update(0.0, far, np.eye(3), np.zeros(3))
    assert frame.visible is False
    # lines along b1 at +-0.0577 rad from nadir: a roll moves them across the
    # atan(240/415) = 0.524 rad half field of view along Y2
    tg = parallel_lines(0.0, (0.0, 0.0))
    p0 = np.array([0.0, 0.0, -5.0])
    assert np.all(image_lines(tg, cam, p0, R_from_euler_zyx([0.45, 0, 0]))[2])
    vis = image_lines(tg, cam, p0, R_from_euler_zyx([0.55, 0, 0]))[2]
    assert vis.tolist() == [True, False]  # the farther line has left the image
    assert not np.any(image_lines(tg, cam, p0, R_from_euler_zyx([0.6, 0, 0]))[2])


def test_zero_order_hold_rates_and_noise_statistics(thesis_target):
    """Features at 21.7 Hz and attitude at 93.9 Hz are held; noise follows Table 3.1."""
    cam = Camera()
    mu = desired_mu(thesis_target, cam, X3S)
    sens = IbvsSensors(thesis_target, cam, LAM, mu, TABLE_3_1_NOISE, np.random.default_rng(4))
    p = np.array([-0.3, 0.0, -5.0])
    dt = 1e-3
    n_att = n_feat = 0
    prev_eta = prev_s = None
    for k in range(1000):  # one second
        eta_h, frame, _ = sens.update(k * dt, p, np.eye(3), np.zeros(3))
        if prev_eta is None or not np.array_equal(eta_h, prev_eta):
            n_att += 1
        if prev_s is None or not np.array_equal(frame.s, prev_s):
            n_feat += 1
        prev_eta, prev_s = eta_h, frame.s
    assert n_feat == math.ceil(21.7)  # samples at 0, 1/21.7, ... < 1 s
    assert n_att == math.ceil(93.9)
    # statistics over many frames at a fixed pose: feature noise alone ...
    n = TABLE_3_1_NOISE
    s0 = _features(thesis_target, p, np.zeros(3))
    feat_only = NoiseSpec(e_h=n.e_h, e_l=n.e_l, e_psi=n.e_psi)
    N = 2000
    for spec_all, check_att in ((feat_only, False), (n, True)):
        sens = IbvsSensors(thesis_target, cam, LAM, mu, spec_all, np.random.default_rng(5))
        S, E = [], []
        for k in range(N):
            eta_h, frame, _ = sens.update(k / 21.7, p, np.eye(3), np.zeros(3))
            S.append(frame.s - s0)
            E.append(eta_h)
        S, E = np.array(S), np.array(E)
        if not check_att:
            for col, spec in ((0, n.e_psi), (1, n.e_h), (2, n.e_l)):
                assert S[:, col].mean() == pytest.approx(spec[0], abs=4 * spec[1] / math.sqrt(N))
                assert S[:, col].std() == pytest.approx(spec[1], rel=0.06)
        else:
            for col, spec in ((0, n.phi), (1, n.theta)):
                assert E[:, col].mean() == pytest.approx(spec[0], abs=4 * spec[1] / math.sqrt(N))
                assert E[:, col].std() == pytest.approx(spec[1], rel=0.06)
            assert np.all(E[:, 2] == 0.0)  # no yaw noise in Table 3.1
            # ... and the attitude bias enters the features through eq. 2.24 (lateral offset)
            assert abs(S[:, 1].mean() - n.e_h[0]) > 4 * n.e_h[1] / math.sqrt(N)


def test_piecewise_target_weighted_angle():
    """Over the 30 deg turn both legs are in view and alpha is their weighted mean."""
    tg = piecewise_linear_lines(turn_point_ned=(5.0, 0.0))
    cam = Camera()
    before = _features(tg, np.array([-20.0, 0.0, -6.0]), np.zeros(3))
    over = _features(tg, np.array([5.0, 0.0, -6.0]), np.zeros(3))
    after_p = np.array([5.0, 0.0]) + 30.0 * np.array([math.cos(math.pi / 6), math.sin(math.pi / 6)])
    after = _features(tg, np.array([*after_p, -6.0]), np.zeros(3))
    assert before[0] == pytest.approx(0.0, abs=1e-9)
    assert after[0] == pytest.approx(-math.pi / 6, abs=1e-9)  # alpha = psi - psi_line
    assert -math.pi / 6 + 0.05 < over[0] < -0.05
    for s in (before, after):
        assert s[1] == pytest.approx(1.0, abs=1e-9) and s[2] == pytest.approx(0.0, abs=1e-9)
    assert not tg.is_parallel_straight()
    assert cam.bounds == (-320.0, 320.0, -240.0, 240.0)


def test_bad_inputs():
    line = np.array([[0.0, 0.0], [1.0, 0.0]])
    with pytest.raises(VisionError, match="at least 2 lines"):
        LineTarget((line,))
    with pytest.raises(VisionError, match="n_lines must be >= 2"):
        parallel_lines(n_lines=1)
    skew = LineTarget((line, np.array([[0.0, 1.0], [1.0, 1.3]])))
    with pytest.raises(VisionError, match="parallel"):
        skew.require_parallel("ibvs-line")
    parallel_lines().require_parallel()  # no error
    for f in (0.0, -415.0, float("nan")):
        with pytest.raises(VisionError, match="focal length"):
            Camera(focal_px=f)
        with pytest.raises(VisionError, match="focal length"):
            virtual_lines(np.zeros(2), np.ones(2), 0.0, 0.0, f)
        with pytest.raises(VisionError, match="focal length"):
            IbvsSensors(parallel_lines(), Camera(), f, 1.0, NoiseSpec(), np.random.default_rng())
    with pytest.raises(VisionError, match=">= 2 lines"):
        moment_features(np.zeros(1), np.zeros(1), 1.0)
    with pytest.raises(VisionError, match="zero-length"):
        LineTarget((line, np.array([[0.0, 1.0], [0.0, 1.0]])))
    with pytest.raises(VisionError, match="X3_star"):
        desired_mu(parallel_lines(), Camera(), 0.0)
    assert issubclass(VisionError, UamError) and issubclass(VisionError, ValueError)


def test_camera_footprint():
    """Image corners' rays meet the ground at h (y1, y2)/lambda at zero attitude."""
    cam = Camera()
    p = np.array([1.0, 2.0, -5.0])
    fp = camera_footprint(cam, p, np.eye(3))
    np.testing.assert_allclose(fp[2], [1.0 + 5 * 320 / LAM, 2.0 + 5 * 240 / LAM, 0.0])
    np.testing.assert_allclose(fp[0], [1.0 - 5 * 320 / LAM, 2.0 - 5 * 240 / LAM, 0.0])
    # each footprint corner projects back onto the image corner it came from
    R = R_from_euler_zyx([0.2, -0.1, 0.7])
    fp = camera_footprint(cam, p, R)
    y = cam.project((fp - p) @ R)
    np.testing.assert_allclose(y, [[-320, -240], [320, -240], [320, 240], [-320, 240]], atol=1e-9)
    # looking at the horizon: rays above it never meet the ground
    fp = camera_footprint(cam, p, R_from_euler_zyx([1.4, 0.0, 0.0]))
    assert np.isnan(fp).any()
