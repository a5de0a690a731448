"""Model-object behaviour: payload attach/detach, thrust-to-weight, composition, summary."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from uam_pin import UAM, InputError, ThrustToWeightError
from uam_pin.model import GRAVITY


@pytest.fixture(scope="module")
def uam():
    return UAM.load()


def test_attach_changes_mass_and_inertia_and_detach_restores_bitwise(uam):
    before = [pin.Inertia(i) for i in uam.model.inertias]
    alpha = np.array([0.4, -0.3])
    m0, J0 = uam.vehicle_inertia(alpha)
    side = 0.1
    uam.attach_payload(0.1, np.eye(3) * 0.1 * side**2 / 6, com_in_frame=(0.0, 0.0, -0.05))
    m1, J1 = uam.vehicle_inertia(alpha)
    assert m1 == pytest.approx(m0 + 0.1, abs=1e-14)
    assert uam.total_mass == pytest.approx(m0 + 0.1, abs=1e-14)
    # parallel-axis check: the cube at the EE adds m (|r|^2 I - r r^T) + I_c about the origin
    data = uam.model.createData()
    pin.framesForwardKinematics(uam.model, data, uam.neutral_q(alpha))
    oMf = data.oMf[uam.ee_frame_id()]
    r_flu = oMf.act(np.array([0.0, 0.0, -0.05]))
    r = np.diag([1.0, -1.0, -1.0]) @ r_flu
    dJ = 0.1 * (r @ r * np.eye(3) - np.outer(r, r)) + np.eye(3) * 0.1 * side**2 / 6
    assert np.allclose(J1 - J0, dJ, atol=1e-12)
    with pytest.raises(InputError):
        uam.attach_payload(0.1, np.eye(3) * 1e-4)  # already attached
    uam.detach_payload()
    for a, b in zip(before, uam.model.inertias, strict=True):
        assert np.array_equal(a.toDynamicParameters(), b.toDynamicParameters())
    assert uam.vehicle_inertia(alpha)[1].tobytes() == J0.tobytes()


@pytest.mark.parametrize(
    ("mass", "inertia"),
    [(-0.1, np.eye(3) * 1e-4), (np.nan, np.eye(3) * 1e-4), (0.1, np.ones(2))],
)
def test_attach_rejects_bad_payloads(uam, mass, inertia):
    with pytest.raises(InputError):
        uam.attach_payload(mass, inertia)


def test_z1_is_refused_with_both_numbers_and_the_override_works():
    with pytest.raises(ThrustToWeightError) as err:
        UAM.load(arm="z1")
    msg = str(err.value)
    assert "66.9 N" in msg and "37.6 N" in msg and "80 %" in msg
    assert "'hexarotor'" in msg  # the vehicle that carries it is named
    heavy = UAM.load(arm="z1", check_thrust=False)
    assert heavy.total_mass * GRAVITY > heavy.rotors.total_f_max


def test_z1_hovers_on_the_shipped_hexarotor_at_half_its_thrust():
    uam = UAM.load(vehicle="hexarotor", arm="z1")
    assert len(uam.rotors.frames) == 6
    assert uam.check_thrust_to_weight() == pytest.approx(0.513, abs=1e-3)


def test_hover_limit_is_configurable():
    uam = UAM.load()
    ratio = uam.total_mass * GRAVITY / uam.rotors.total_f_max  # 0.47 for the thesis UAM
    with pytest.raises(ThrustToWeightError):
        UAM.load(hover_limit=ratio - 0.01)
    UAM.load(hover_limit=ratio + 0.01)


def test_so100_placeholder_base_is_replaced():
    uam = UAM.load(arm="so100")
    assert uam.total_mass - uam.vehicle_mass < 0.8  # the URDF's 1 kg base would give 1.6 kg


def test_mount_placement_moves_the_arm(uam):
    low = UAM.load(mount={"xyz": (0.0, 0.0, -0.15)})
    data = low.model.createData()
    pin.framesForwardKinematics(low.model, data, low.neutral_q())
    ee = data.oMf[low.ee_frame_id()].translation
    assert ee == pytest.approx([0.0, 0.0, -0.15 - 0.5], abs=1e-12)
    with pytest.raises(InputError):
        UAM.load(mount={"xyz": (0.0, 0.0)})
    with pytest.raises(InputError):
        UAM.load(mount={"xyzw": (0.0, 0.0, 0.0)})


def test_summary_names_mass_inertia_joints_and_frames(uam):
    text = uam.summary()
    for needle in ("1.8000 kg", "J_eta_eta", "arm_joint1", "arm_joint2", "end_effector",
                   "rotor_1"):
        assert needle in text


def test_dynamics_only_urdf_has_a_floating_world_joint_and_no_visuals(uam):
    text = uam.dynamics_urdf()
    assert 'type="floating"' in text and '<link name="world"' in text
    assert "<visual" not in text and "<mesh" not in text
    model = pin.buildModelFromXML(text)  # plain URDF load: the floating joint is the root
    assert model.nv == uam.nv
