"""Home-configuration optimizer of Sec. 4.1: first moment, constraints, thesis alpha_h."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from sim.kinematics.clearance import airframe_keepout, arm_points_flu, clearance_margins, is_clear
from sim.kinematics.home import first_moment, home_configuration
from sim.references.arm import THESIS_ALPHA_HOME
from uam_pin import UAM
from uam_pin.errors import ConfigError


def _thesis_first_moment_frd(alpha):
    """Independent planar FK of Fig. 4.1 / Table 4.2 in FRD (mount 0.05 m below the centre)."""
    a1, a12 = alpha[0], alpha[0] + alpha[1]
    d1 = np.array([math.sin(a1), 0.0, math.cos(a1)])
    d2 = np.array([math.sin(a12), 0.0, math.cos(a12)])
    mount = np.array([0.0, 0.0, 0.05])
    c1 = mount + 0.1 * d1
    c2 = mount + 0.2 * d1 + 0.15 * d2
    return 0.1 * c1 + 0.1 * c2


def test_first_moment_matches_planar_fk(thesis):
    rng = np.random.default_rng(0)
    for _ in range(20):
        a = rng.uniform(-math.pi, math.pi, 2)
        np.testing.assert_allclose(first_moment(thesis, a), _thesis_first_moment_frd(a), atol=1e-12)


def test_first_moment_of_so101_is_mass_weighted_com(so101):
    rng = np.random.default_rng(1)
    a = rng.uniform(so101.arm_lower, so101.arm_upper)
    q = so101.neutral_q(a)
    pin.forwardKinematics(so101.model, so101.data, q)
    s = sum(
        so101.model.inertias[j].mass * so101.data.oMi[j].act(so101.model.inertias[j].lever)
        for j in range(1, so101.model.njoints)
    )
    np.testing.assert_allclose(first_moment(so101, a), np.diag([1, -1, -1]) @ s, atol=1e-12)


def test_thesis_keepout_from_urdf(thesis):
    ko = airframe_keepout(thesis)
    # rotors at l = 0.25 m with 0.14 m propeller discs; body box 0.06 m high
    assert ko.radius == pytest.approx(0.39, abs=1e-9)
    assert ko.z_bottom_flu == pytest.approx(-0.03)


def test_unconstrained_optimum_goes_through_the_airframe(thesis):
    free = home_configuration(thesis, constrained=False)
    # link 1 straight up, link 2 straight down: |first moment| = 0.1 * 0.05 kg m
    assert free.norm == pytest.approx(0.005, abs=1e-6)
    assert abs(abs(free.alpha[0]) - math.pi) < 1e-3
    pts, mount = arm_points_flu(thesis, free.alpha)
    ko = airframe_keepout(thesis)
    above = pts[:, 2] > mount[2] + 1e-6
    inside = (np.hypot(pts[:, 0], pts[:, 1]) < ko.radius) & (pts[:, 2] > ko.z_bottom_flu)
    assert above.any() and inside.any()  # above the mount plane and inside the airframe
    assert not is_clear(thesis, free.alpha)


def test_constrained_optimum_is_clear_and_below_thesis_alpha_h(thesis):
    res = home_configuration(thesis)
    assert res.feasible and is_clear(thesis, res.alpha)
    assert np.all(clearance_margins(thesis, res.alpha) >= -1e-6)
    # the thesis alpha_h = (-pi/4, 3 pi/4) is feasible too, with a larger first moment
    thesis_norm = np.linalg.norm(first_moment(thesis, THESIS_ALPHA_HOME))
    assert thesis_norm == pytest.approx(0.0318256, abs=1e-6)
    assert is_clear(thesis, THESIS_ALPHA_HOME)
    assert res.norm < thesis_norm - 0.01
    # optimum: both links horizontal in the mount plane, folded (|m| = 0.1 * |(0.15, 0.1)|)
    assert res.norm == pytest.approx(0.1 * math.hypot(0.15, 0.1), abs=1e-5)
    # a local check: no feasible random pose does better
    rng = np.random.default_rng(4)
    for _ in range(400):
        a = rng.uniform(-math.pi, math.pi, 2)
        if is_clear(thesis, a):
            assert np.linalg.norm(first_moment(thesis, a)) >= res.norm - 1e-6


def test_deterministic(thesis):
    a = home_configuration(thesis, n_random_starts=5, seed=3).alpha
    b = home_configuration(thesis, n_random_starts=5, seed=3, depth_margin=0.0).alpha
    np.testing.assert_array_equal(a, b)


def test_so101_home_is_clear_and_within_limits(so101):
    free = home_configuration(so101, constrained=False)
    res = home_configuration(so101)
    assert not is_clear(so101, free.alpha)
    assert res.feasible and is_clear(so101, res.alpha)
    assert np.all(res.alpha >= so101.arm_lower - 1e-9) and np.all(
        res.alpha <= so101.arm_upper + 1e-9
    )
    assert res.norm >= free.norm - 1e-9
    # better than the zero pose (which is clear for so101)
    assert res.norm < np.linalg.norm(first_moment(so101, np.zeros(so101.n_arm)))


def test_clear_path_constraint(thesis):
    ext = np.array([math.pi / 4, math.pi / 4])
    res = home_configuration(thesis, clear_path_to=ext)
    for s in np.linspace(0, 1, 41):
        assert is_clear(thesis, res.alpha + s * (ext - res.alpha))


def test_bare_vehicle_raises():
    with pytest.raises(ConfigError, match="no arm"):
        home_configuration(UAM.load(arm=None))


def test_compare_with_thesis(thesis):
    from sim.kinematics.home import compare_with_thesis

    c = compare_with_thesis(thesis)
    assert c["given"]["clear"] and c["constrained"]["clear"] and not c["unconstrained"]["clear"]
    assert c["unconstrained"]["norm"] < c["constrained"]["norm"] < c["given"]["norm"]
    np.testing.assert_allclose(
        c["given"]["first_moment_frd"],
        [
            0.1 * (-0.1 / math.sqrt(2) - 0.2 / math.sqrt(2) + 0.15),
            0.0,
            0.1 * (0.1 + 0.3 / math.sqrt(2)),
        ],
        atol=1e-12,
    )
