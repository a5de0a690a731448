"""Generic arm profiles respect the vehicle's rotor authority (sim.arm_reference).

The zero pose of SO-101 puts a 0.89 N m static pitch torque on the thesis
quadrotor, and with the 0.2 N m "ch4" disturbance the rotors could not hold it:
every controller flew figure8-moving-arm saturated and lost yaw. These tests
pin the rule that replaced it and the physics it rests on.
"""

from __future__ import annotations

import numpy as np
import pytest

from sim.core.actuators import Mixer
from sim.kinematics.authority import authority_use, hover_authority, reaction_wrench
from sim.kinematics.clearance import clearance_margins, is_clear
from sim.kinematics.home import first_moment, hanging_pose
from sim.references.arm import SinusoidArm
from sim.scenarios.arm_profiles import ARM_AUTHORITY_FRACTION, arm_reference_for
from uam_pin import UAM
from uam_pin.model import GRAVITY


@pytest.fixture(scope="module")
def so101():
    return UAM.load(arm="so101")


@pytest.fixture(scope="module")
def flying_arm_2():
    return UAM.load(arm="flying_arm_2")


def test_reaction_wrench_is_the_coupling_of_eq_2_50(so101):
    """RNEA base rows == (m d_f, d_tau) of UAM.coupling with the vehicle held still."""
    rng = np.random.default_rng(7)
    n = so101.n_arm
    aref = SinusoidArm(
        center=hanging_pose(so101),
        amplitude=rng.uniform(0.1, 0.4, n),
        omega=rng.uniform(1.0, 4.0, n),
        phase=rng.uniform(0, np.pi, n),
    )
    ts = rng.uniform(0.0, 20.0, 6)
    w = reaction_wrench(so101, aref, ts)
    for k, t in enumerate(ts):
        a, ad, add = aref(t)
        z = np.zeros(6)
        d_f, d_tau = so101.coupling(
            np.concatenate([z, a]), np.concatenate([z, ad]), np.concatenate([z, add])
        )
        np.testing.assert_allclose(w[k, 0:3], so101.total_mass * d_f, atol=1e-9)
        np.testing.assert_allclose(w[k, 3:6], d_tau, atol=1e-9)
    # a pose held still: no force, and the torque is g times the horizontal first moment
    alpha = hanging_pose(so101) + rng.uniform(-0.3, 0.3, n)
    still = reaction_wrench(so101, SinusoidArm(alpha, np.zeros(n), np.ones(n)), [0.0])[0]
    np.testing.assert_allclose(still[0:3], 0.0, atol=1e-9)
    fm = first_moment(so101, alpha)
    np.testing.assert_allclose(still[3:6], GRAVITY * np.cross(fm, [0.0, 0.0, 1.0]), atol=1e-9)


@pytest.mark.parametrize("arm", ["so101", "thesis"])
def test_hover_authority_is_where_the_mixer_saturates(arm):
    """Each input alone from level hover: inside a_j no rotor clamps, just beyond one does."""
    uam = UAM.load(arm=arm)
    mixer = Mixer(uam.rotors)
    auth = hover_authority(uam)
    u_h = uam.total_mass * GRAVITY
    assert np.all(auth > 0)
    B_pinv = np.linalg.pinv(mixer.B)

    def clamps(j, step):
        cmd = np.array([u_h, 0.0, 0.0, 0.0])
        cmd[j] += step
        f = B_pinv @ cmd
        return bool(np.any(f > mixer.f_max) or np.any(f < mixer.f_min))

    for j in range(4):
        assert not clamps(j, 0.999 * auth[j]) and not clamps(j, -0.999 * auth[j]), (arm, j)
        assert clamps(j, 1.001 * auth[j]) or clamps(j, -1.001 * auth[j]), (arm, j)
    # the thesis quadrotor: yaw authority 4 k_tau/k_u min(f_max - f_h, f_h - f_min)
    f_h = u_h / 4
    d = min(mixer.f_max - f_h, f_h - mixer.f_min)
    assert auth[3] == pytest.approx(4 * uam.rotors.k_tau_over_k_u * d)


def test_hanging_pose_of_the_thesis_arm_is_alpha_zero():
    """Sec. 4.4's fixed arm (alpha = 0, hanging straight down) is the hanging pose."""
    np.testing.assert_allclose(hanging_pose(UAM.load(arm="thesis")), 0.0, atol=1e-6)


def test_hanging_pose_has_its_centre_of_mass_under_the_origin(so101):
    alpha = hanging_pose(so101)
    assert is_clear(so101, alpha)
    assert np.all(clearance_margins(so101, alpha) >= -1e-6)
    assert np.linalg.norm(first_moment(so101, alpha)[:2]) < 1e-4  # [kg m]
    # the zero pose it replaces held 0.09 kg m ahead of the origin
    assert first_moment(so101, np.zeros(so101.n_arm))[0] > 0.05


@pytest.mark.parametrize("arm", ["so101", "flying_arm_2"])
def test_generic_profiles_take_at_most_the_stated_fraction(arm, so101, flying_arm_2):
    """Peak reaction of "fixed" and "moving" (vehicle still) within the fraction of authority."""
    uam = {"so101": so101, "flying_arm_2": flying_arm_2}[arm]
    ts = np.arange(0.0137, 60.0, 0.0071)  # another grid than the one the profile was built on
    for kind in ("fixed", "moving"):
        use = authority_use(uam, arm_reference_for(uam, kind), ts)
        assert use.max() <= ARM_AUTHORITY_FRACTION * 1.01, (arm, kind, use.max())
    moving = arm_reference_for(uam, "moving")
    # and it still moves: not a profile that cannot fail
    assert np.ptp([moving(t)[0] for t in ts[::50]], axis=0).max() > 0.2
    assert authority_use(uam, moving, ts).max() > 0.5 * ARM_AUTHORITY_FRACTION


def test_so101_moving_arm_under_ch4_hovers_unsaturated():
    """Closed loop, 3 s: the moving SO-101 under the 0.2 N / 0.2 N m disturbance of Sec. 4.4
    is held at hover with no rotor clamped, so the yaw torque asked for is delivered
    (before: rotor 1 pinned at f_max and the yaw torque given up)."""
    from sim.app.run import resolve_config
    from sim.scenarios.build import build

    cfg = resolve_config(
        "hover",
        {"arm": "so101", "controller": "geometric", "duration": 3.0, "disturbance": "ch4"},
        None,
        {"arm_reference": "moving"},
    )
    setup = build(cfg)
    res = setup.run()
    assert res.status == "completed"
    a = res.arrays
    late = a["t"] >= 1.0
    assert not np.any(a["saturated"][late])
    np.testing.assert_allclose(a["tau_real_frd"][late], a["tau_cmd_frd"][late], atol=1e-9)
    # the rotors hold the 0.2 N m yaw disturbance (geometric has no integral: a yaw offset)
    assert a["tau_real_frd"][-1, 2] == pytest.approx(-0.2, abs=0.03)
    assert np.linalg.norm(a["p_ned"][late] - a["p_ref_ned"][late], axis=1).max() < 0.1
