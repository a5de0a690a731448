"""Pick-and-place geometry: FK at grasp/release puts the end effector at the cube."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from sim.kinematics.clearance import arm_points_flu, is_clear
from sim.kinematics.ik import base_q
from sim.references.vehicle import P_D1_NED, P_D2_NED, PickAndPlaceReference
from sim.scenarios.arm_profiles import arm_reference_for
from sim.scenarios.pick_place import THESIS_ALPHA_EXTENDED, extended_pose, pick_place_scene
from uam_pin.frames import T_FLIP, R_from_euler_zyx


def _ee_world(uam, t, alpha, ref):
    r = ref(t)
    q = base_q(uam, r.p, (0.0, 0.0, r.psi), alpha)
    pin.framesForwardKinematics(uam.model, uam.data, q)
    return pin.SE3(uam.data.oMf[uam.model.getFrameId(uam.ee_frame)]), q


def _inside_box(p_ned, table, tol=1e-9):
    return bool(np.all(np.abs(p_ned - table.center_ned) < table.size / 2 - tol))


def test_thesis_extended_pose_and_reach(thesis):
    np.testing.assert_allclose(extended_pose(thesis), [math.pi / 4, math.pi / 4])
    # the thesis's p_d sit 0.5621 m from (2, 2) / (-2, -2): more than the 0.5 m arm
    assert math.hypot(2 - P_D1_NED[0], 2 - P_D1_NED[1]) == pytest.approx(0.5621)
    assert math.hypot(-2 - P_D2_NED[0], -2 - P_D2_NED[1]) == pytest.approx(0.5621)


def test_thesis_fk_at_grasp_and_release(thesis):
    ref = PickAndPlaceReference()
    scene = pick_place_scene(thesis, ref)
    a = scene.alpha_extended
    # independent planar FK (Fig. 4.1): EE in FRD at alpha_ext
    ee_frd = np.array(
        [
            0.2 * math.sin(a[0]) + 0.3 * math.sin(a[0] + a[1]),
            0.0,
            0.05 + 0.2 * math.cos(a[0]) + 0.3 * math.cos(a[0] + a[1]),
        ]
    )
    np.testing.assert_allclose(ee_frd, [0.2 / math.sqrt(2) + 0.3, 0, 0.05 + 0.2 / math.sqrt(2)])
    lowering = 0.1 * math.sin(2 * math.pi / 5)  # h(29 - 27) = h(70 - 67)
    for t, p_d, psi, cube in (
        (29.0, P_D1_NED, 0.0, scene.cube_pick_ned),
        (70.0, P_D2_NED, -math.pi / 2, scene.cube_place_ned),
    ):
        p_vehicle = np.array(p_d) + [0.0, 0.0, lowering]
        np.testing.assert_allclose(ref(t).p, p_vehicle, atol=1e-12)
        R = R_from_euler_zyx([0.0, 0.0, psi])
        ee_ned = p_vehicle + R @ ee_frd
        oMf, _ = _ee_world(thesis, t, a, ref)
        np.testing.assert_allclose(T_FLIP @ oMf.translation, ee_ned, atol=1e-12)
        # the cube's centre is half a cube ahead along link 2 (horizontal, along the heading)
        np.testing.assert_allclose(cube, ee_ned + R @ [0.05, 0.0, 0.0], atol=1e-12)
        # ... and is where the attached offset puts it
        np.testing.assert_allclose(T_FLIP @ oMf.act(scene.ee_to_cube_center), cube, atol=1e-12)
    np.testing.assert_allclose(scene.ee_to_cube_center, [0.0, 0.0, -0.05], atol=1e-12)


@pytest.mark.parametrize("arm", ["thesis", "so101"])
def test_cube_rests_on_tables(arm, thesis, so101):
    uam = thesis if arm == "thesis" else so101
    ref = PickAndPlaceReference()
    scene = pick_place_scene(uam, ref)
    half = scene.cube_size / 2
    for table, cube, R in (
        (scene.tables[0], scene.cube_pick_ned, scene.cube_pick_R_ned),
        (scene.tables[1], scene.cube_place_ned, scene.cube_place_R_ned),
    ):
        assert table.top_ned == pytest.approx(cube[2] + half, abs=1e-12)  # bottom on the top
        assert table.center_ned[2] == pytest.approx(table.top_ned / 2)  # floor-standing
        # whole footprint of the cube on the table
        assert np.all(np.abs(cube[:2] - table.center_ned[:2]) + half <= table.size[:2] / 2 + 1e-12)
        np.testing.assert_allclose(R[:, 2], [0, 0, 1], atol=1e-12)  # level
    # carried rigidly from the grasp to the release pose, the cube lands on table 2
    oMf70, _ = _ee_world(uam, scene.release_time, scene.alpha_extended, ref)
    cube70 = oMf70.act(pin.SE3(scene.ee_to_cube_rotation, scene.ee_to_cube_center))
    np.testing.assert_allclose(T_FLIP @ cube70.translation, scene.cube_place_ned, atol=1e-12)
    s = scene.summary()
    assert s["cube_size"] == 0.1 and len(s["tables"]) == 2
    np.testing.assert_allclose(s["tables"][0]["center_world"], T_FLIP @ scene.tables[0].center_ned)
    assert scene.grasp_time == 29.0 and scene.release_time == 70.0


def test_thesis_tables_near_thesis_implied_positions(thesis):
    scene = pick_place_scene(thesis)
    assert np.linalg.norm(scene.tables[0].center_ned[:2] - [2.0, 2.0]) < 0.04
    assert np.linalg.norm(scene.tables[1].center_ned[:2] - [-2.0, -2.0]) < 0.04


@pytest.mark.parametrize("arm", ["thesis", "so101"])
def test_arm_and_vehicle_clear_of_tables_over_the_run(arm, thesis, so101):
    """Following the references exactly, no arm point enters a table and the vehicle stays
    above the table tops."""
    uam = thesis if arm == "thesis" else so101
    ref = PickAndPlaceReference()
    scene = pick_place_scene(uam, ref)
    aref = arm_reference_for(uam, "pick-and-place")
    np.testing.assert_allclose(aref(28.0)[0], scene.alpha_extended)
    for t in np.arange(18.0, 82.0, 0.25):
        r = ref(t)
        pts_flu, _ = arm_points_flu(uam, aref(t)[0])
        R = R_from_euler_zyx([0.0, 0.0, r.psi])
        for p in pts_flu:
            p_ned = r.p + R @ (T_FLIP @ p)
            for table in scene.tables:
                assert not _inside_box(p_ned, table), (t, p_ned)
        for table in scene.tables:  # vehicle over (or near) a table: well above its top
            if np.all(np.abs(r.p[:2] - table.center_ned[:2]) < table.size[:2] / 2 + 0.39):
                assert r.p[2] < table.top_ned - 0.2, (t, r.p)


def test_so101_uses_ik_and_top_grasp(so101):
    scene = pick_place_scene(so101)
    assert scene.approach == "down" and is_clear(so101, scene.alpha_extended)
    assert not np.allclose(scene.alpha_extended, THESIS_ALPHA_EXTENDED[0])
    np.testing.assert_allclose(scene.cube_pick_ned - scene.ee_grasp_ned, [0, 0, 0.05], atol=1e-12)
    ref = PickAndPlaceReference()
    oMf, _ = _ee_world(so101, 29.0, scene.alpha_extended, ref)
    np.testing.assert_allclose(T_FLIP @ oMf.translation, scene.ee_grasp_ned, atol=1e-12)
    # the EE is ahead of and below the vehicle
    d = scene.ee_grasp_ned - ref(29.0).p
    assert d[0] > 0.1 and d[2] > 0.1
