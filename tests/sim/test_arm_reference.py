"""Arm references: derivatives, limits and the Table 4.4 arm schedule."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.kinematics.limits import safe_fixed_pose
from sim.references.arm import (
    THESIS_ALPHA_HOME,
    ArmSchedule,
    FixedArm,
    QuinticMove,
    SinusoidArm,
    check_within_limits,
    generic_moving_arm,
    pick_and_place_schedule,
    thesis_moving_arm,
)
from uam_pin.errors import ConfigError

H = 1e-5


def _check_derivs(aref, times, tol=1e-6):
    for t in times:
        a, ad, add = aref(t)
        ap, adp, _ = aref(t + H)
        am, adm, _ = aref(t - H)
        scale = 1.0 + np.abs(a).max()
        np.testing.assert_allclose((ap - am) / (2 * H), ad, atol=tol * scale, err_msg=f"t={t}")
        np.testing.assert_allclose((adp - adm) / (2 * H), add, atol=tol * scale, err_msg=f"t={t}")


def test_thesis_moving_arm_is_sec_4_4():
    aref = thesis_moving_arm()
    for t in (0.0, 0.3, 1.7, 5.0):
        a, ad, add = aref(t)
        np.testing.assert_allclose(a, [math.pi / 3 * math.sin(math.pi * t), 1.5 * math.pi * t])
        np.testing.assert_allclose(ad, [math.pi**2 / 3 * math.cos(math.pi * t), 1.5 * math.pi])
        np.testing.assert_allclose(
            add, [-(math.pi**3) / 3 * math.sin(math.pi * t), 0.0], atol=1e-12
        )
    _check_derivs(aref, np.random.default_rng(0).uniform(0, 10, 20))


def test_sinusoid_derivatives():
    aref = SinusoidArm(
        [0.1, -0.2, 0.3], [0.5, 0.2, 0.1], [1.0, 2.0, 3.3], [0.0, 1.0, 2.0], [0.0, 0.1, -0.05]
    )
    _check_derivs(aref, np.random.default_rng(1).uniform(0, 10, 20))


def test_quintic_move_is_rest_to_rest_and_smooth():
    a0, a1 = np.array([-0.5, 1.0]), np.array([0.7, 0.2])
    m = QuinticMove(a0, a1, t_start=2.0, duration=3.0)
    np.testing.assert_allclose(m(1.0)[0], a0)
    np.testing.assert_allclose(m(2.0)[0], a0)
    np.testing.assert_allclose(m(5.0)[0], a1)
    np.testing.assert_allclose(m(3.5)[0], 0.5 * (a0 + a1))  # symmetric smoothstep
    for t in (2.0, 5.0):  # rest at both ends: velocity and acceleration vanish
        np.testing.assert_allclose(m(t)[1], 0.0, atol=1e-14)
        np.testing.assert_allclose(m(t)[2], 0.0, atol=1e-14)
    # monotone between the poses, no overshoot
    ts = np.linspace(2, 5, 301)
    s = np.array([(m(t)[0] - a0) / (a1 - a0) for t in ts])
    assert np.all(np.diff(s, axis=0) >= -1e-15) and s.min() >= -1e-15 and s.max() <= 1 + 1e-15
    _check_derivs(m, np.linspace(2.1, 4.9, 15))
    # peak velocity of a quintic = 15/8 delta / duration
    assert np.abs(m(3.5)[1]).max() == pytest.approx(15 / 8 * 1.2 / 3.0)


def test_pick_and_place_schedule_phases():
    ext = np.array([math.pi / 4, math.pi / 4])
    aref = pick_and_place_schedule(THESIS_ALPHA_HOME, ext)
    for t in (0.0, 19.99, 40.0, 59.99, 80.0, 90.0):
        np.testing.assert_allclose(aref(t)[0], THESIS_ALPHA_HOME)
        assert aref.phase(t) == "home"
    for t in (27.0, 29.0, 31.99, 67.0, 70.0, 72.99):  # "Extending" at 67 s read as "Extended"
        np.testing.assert_allclose(aref(t)[0], ext)
        np.testing.assert_allclose(aref(t)[1], 0.0, atol=1e-14)
        assert aref.phase(t) == "extended"
    assert aref.phase(23.0) == "extending" and aref.phase(35.0) == "retracting"
    assert aref.phase(63.0) == "extending" and aref.phase(75.0) == "retracting"
    # continuous position, velocity and acceleration across every breakpoint
    for tb in aref.breakpoints():
        for k in range(3):
            np.testing.assert_allclose(aref(tb - 1e-9)[k], aref(tb + 1e-9)[k], atol=1e-7)
    ts = [
        t
        for t in np.random.default_rng(2).uniform(0, 90, 60)
        if min(abs(t - b) for b in aref.breakpoints()) > 1e-3
    ]
    _check_derivs(aref, ts)


def test_schedule_rejects_overlap():
    with pytest.raises(ConfigError, match="moves\\[1\\]"):
        ArmSchedule([0.0], [(0.0, 2.0, [1.0]), (1.0, 1.0, [0.0])])


def test_check_within_limits_names_joint_and_time():
    aref = thesis_moving_arm()
    lower, upper = np.array([-math.pi, -1000.0]), np.array([math.pi, 1000.0])
    check_within_limits(aref, lower, upper, np.linspace(0, 90, 901))
    with pytest.raises(ConfigError, match=r"joint 1 at t = 1\.7") as exc:
        check_within_limits(aref, lower, [math.pi, 8.0], np.linspace(0, 10, 1001))
    assert "8" in str(exc.value)
    with pytest.raises(ConfigError, match="elbow"):
        check_within_limits(FixedArm([0.0, -2.0]), [-1, -1], [1, 1], [0.0], ["shoulder", "elbow"])


def test_generic_profiles_stay_inside_limits():
    rng = np.random.default_rng(3)
    for _ in range(20):
        n = int(rng.integers(1, 7))
        lower = rng.uniform(-3.0, 0.5, n)
        upper = lower + rng.uniform(0.1, 4.0, n)
        pose = safe_fixed_pose(lower, upper)
        assert np.all(pose > lower) and np.all(pose < upper)
        aref = generic_moving_arm(lower, upper, pose)
        check_within_limits(aref, lower, upper, np.linspace(0, 60, 2001))
        assert aref.n_arm == n
        # it really moves where there is room (not a profile that cannot fail)
        room = np.minimum(pose - lower, upper - pose) - 0.05
        amp = np.ptp([aref(t)[0] for t in np.linspace(0, 60, 2001)], axis=0) / 2
        np.testing.assert_allclose(amp, np.clip(room, 0, math.pi / 3), rtol=2e-3, atol=1e-9)


# ----------------------------------------------------------------------------- factory on UAMs
@pytest.fixture(scope="module")
def thesis_uam():
    from uam_pin import UAM

    return UAM.load(arm="thesis")


@pytest.fixture(scope="module")
def so101_uam():
    from uam_pin import UAM

    return UAM.load(arm="so101", check_thrust=False)


def test_factory_thesis_arm(thesis_uam):
    from sim.references.arm import is_thesis_arm
    from sim.scenarios.arm_profiles import arm_reference_for

    assert is_thesis_arm(thesis_uam)
    np.testing.assert_array_equal(arm_reference_for(thesis_uam, "fixed")(3.0)[0], [0.0, 0.0])
    np.testing.assert_allclose(arm_reference_for(thesis_uam, "home")(3.0)[0], THESIS_ALPHA_HOME)
    mv = arm_reference_for(thesis_uam, "moving")
    np.testing.assert_allclose(mv(0.5)[0], [math.pi / 3, 0.75 * math.pi])
    pp = arm_reference_for(thesis_uam, "pick-and-place")
    np.testing.assert_allclose(pp(10.0)[0], THESIS_ALPHA_HOME)
    np.testing.assert_allclose(pp(29.0)[0], [math.pi / 4, math.pi / 4])
    for kind in ("fixed", "moving", "home", "pick-and-place"):
        check_within_limits(
            arm_reference_for(thesis_uam, kind),
            thesis_uam.arm_lower,
            thesis_uam.arm_upper,
            np.linspace(0, 90, 901),
        )
    with pytest.raises(ConfigError, match="unknown"):
        arm_reference_for(thesis_uam, "wave")


def test_factory_generic_arm_inside_limits_and_clear(so101_uam):
    from sim.kinematics.clearance import is_clear
    from sim.scenarios.arm_profiles import arm_reference_for

    u = so101_uam
    for kind in ("fixed", "moving", "home", "pick-and-place"):
        aref = arm_reference_for(u, kind)
        assert aref.n_arm == u.n_arm
        ts = np.linspace(0, 90, 361)
        check_within_limits(aref, u.arm_lower, u.arm_upper, ts, u.arm_joint_names)
        # generic profiles stay below the mount plane and clear of the airframe
        for t in ts:
            assert is_clear(u, aref(t)[0]), (kind, t)
    # "moving" really moves
    mv = arm_reference_for(u, "moving")
    assert np.ptp([mv(t)[0] for t in np.linspace(0, 20, 201)], axis=0).max() > 0.1


def test_factory_bare_vehicle():
    from sim.scenarios.arm_profiles import arm_reference_for
    from uam_pin import UAM

    aref = arm_reference_for(UAM.load(arm=None), "moving")
    a, ad, add = aref(1.0)
    assert a.shape == ad.shape == add.shape == (0,)
