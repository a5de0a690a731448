"""Pick-and-place geometry of Sec. 4.4: extended pose, tables and cube.

The thesis gives the vehicle poses at the tables (p_d^1, p_d^2, psi_d^1, psi_d^2),
the lowering h and the timing (Table 4.4), but no extended arm configuration and
no table positions. Its p_d put the vehicle 0.5621 m (horizontally) from the
points (2, 2) and (-2, -2), straight ahead along the desired yaw, which is more
than the 0.5 m the arm can reach. We therefore choose:

- **extended pose** of the thesis arm ``alpha_ext = (pi/4, pi/4)``: link 1 at 45 deg
  forward-down, link 2 horizontal forward. alpha_1 + alpha_2 = pi/2 as in the home
  pose (-pi/4, 3 pi/4), so along the joint-space move from home the last link stays
  horizontal and translates forward (0.16 m -> 0.44 m ahead of the centre); the
  end effector never dips below 0.25 m under the centre, i.e. it passes above the
  cube and the table while the vehicle is at p_d (not lowered);
- **grasp** from the side, along link 2: the cube's centre is half a cube
  (0.05 m) beyond the end effector along the last link;
- **cube and tables** placed so that the end effector is at the cube's grasp
  point at the grasp time (29 s) with the vehicle on the reference
  ``p_d^1 + h(2)`` (0.0951 m lowered, not the full 0.1 m of 29.5 s: the grasp of
  Table 4.4 happens at 29 s), yaw psi_d^1, arm at alpha_ext; the same at the
  release time (70 s) with ``p_d^2 + h(3)``, psi_d^2 for table 2. The cube rests on
  the table top (top = cube bottom); each table is a floor-standing box (NED z = 0 is
  the floor), 0.4 m x 0.4 m, centred 0.1 m beyond the cube along the vehicle's
  heading so the cube sits 0.05 m from its near edge.

Any other arm: the extended pose comes from IK (``sim.kinematics.ik``) to a point ahead of and
below the arm's first moving joint (0.65 and 0.55 of the arm's reach), and the
cube is grasped from above (its centre half a cube below the end effector). An arm
that cannot reach that point (e.g. one that swings sideways) takes the closest pose
it can reach (least-squares IK); the tables then extend away from the vehicle along
the horizontal vehicle-to-cube direction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from sim.kinematics.clearance import is_clear
from sim.kinematics.home import home_configuration
from sim.kinematics.ik import IKOptions, base_q, body_target_to_world, solve_ik
from sim.references.arm import THESIS_ALPHA_HOME, is_thesis_arm
from sim.references.vehicle import PickAndPlaceReference
from uam_pin.errors import ConfigError
from uam_pin.frames import T_FLIP

__all__ = [
    "THESIS_ALPHA_EXTENDED",
    "CUBE_SIZE_M",
    "CUBE_MASS_KG",
    "GRASP_TIME_S",
    "RELEASE_TIME_S",
    "Table",
    "PickPlaceScene",
    "extended_pose",
    "home_pose",
    "pick_place_scene",
    "arm_reach",
]

#: Extended pose of the thesis arm (our choice, module docstring) [rad].
THESIS_ALPHA_EXTENDED = np.array([math.pi / 4, math.pi / 4])
#: Cube of Sec. 4.4 / Table 4.2 Link 3: 0.1 m edge, 0.1 kg.
CUBE_SIZE_M = 0.1
CUBE_MASS_KG = 0.1
#: Table 4.4: the cube is on the UAM from the 29 s row, on table 2 from the 70 s row.
GRASP_TIME_S = 29.0
RELEASE_TIME_S = 70.0
_TABLE_FOOTPRINT_M = 0.4
_EDGE_MARGIN_M = 0.05


@dataclass(frozen=True)
class Table:
    """A floor-standing box table.

    Attributes:
        center_ned: (3,) centre of the box, NED [m] (z = -height/2).
        size: (3,) extents along the world axes [m] (x, y, height).
    """

    center_ned: np.ndarray
    size: np.ndarray

    @property
    def center_world(self) -> np.ndarray:
        """Centre in the Pinocchio world (NWU) [m]."""
        return T_FLIP @ self.center_ned

    @property
    def top_ned(self) -> float:
        """NED z of the top surface [m]."""
        return float(self.center_ned[2] - self.size[2] / 2)


@dataclass(frozen=True)
class PickPlaceScene:
    """Geometry of the pick-and-place scenario (all positions NED unless named world).

    Attributes:
        alpha_home, alpha_extended: (n_arm,) arm poses [rad].
        tables: (table 1, table 2).
        cube_size: edge [m]; cube_mass [kg].
        grasp_time, release_time: [s] (Table 4.4 rows 29 s and 70 s).
        cube_pick_ned, cube_place_ned: (3,) cube centre on table 1 / table 2 [m].
        cube_pick_R_ned, cube_place_R_ned: (3, 3) cube orientation (yaw of the
            vehicle at that instant) NED.
        ee_to_cube_center: (3,) cube centre in the end-effector frame when attached [m].
        ee_to_cube_rotation: (3, 3) cube axes in the end-effector frame (Pinocchio frame axes).
        ee_grasp_ned, ee_release_ned: (3,) end-effector position at grasp / release [m].
        approach: "link" (along the last link) or "down" (from above).
    """

    alpha_home: np.ndarray
    alpha_extended: np.ndarray
    tables: tuple[Table, Table]
    cube_pick_ned: np.ndarray
    cube_place_ned: np.ndarray
    cube_pick_R_ned: np.ndarray
    cube_place_R_ned: np.ndarray
    ee_to_cube_center: np.ndarray
    ee_to_cube_rotation: np.ndarray
    ee_grasp_ned: np.ndarray
    ee_release_ned: np.ndarray
    approach: str
    cube_size: float = CUBE_SIZE_M
    cube_mass: float = CUBE_MASS_KG
    grasp_time: float = GRASP_TIME_S
    release_time: float = RELEASE_TIME_S
    notes: dict = field(default_factory=dict)

    @property
    def cube_inertia_com(self) -> np.ndarray:
        """Solid cube inertia about its centre, m s^2 / 6 I [kg m^2] (Table 4.2: 1.667e-4)."""
        return self.cube_mass * self.cube_size**2 / 6.0 * np.eye(3)

    def cube_pose_world(self, where: str = "pick") -> np.ndarray:
        """Cube pose [x, y, z, qx, qy, qz, qw] in the world (NWU) on a table.

        Args:
            where: "pick" (table 1) or "place" (table 2).
        """
        if where not in ("pick", "place"):
            raise ConfigError(f"where: expected 'pick' or 'place', got {where!r}")
        p = self.cube_pick_ned if where == "pick" else self.cube_place_ned
        R = self.cube_pick_R_ned if where == "pick" else self.cube_place_R_ned
        quat = pin.Quaternion(T_FLIP @ R @ T_FLIP)
        quat.normalize()
        return np.concatenate([T_FLIP @ p, quat.coeffs()])

    def summary(self) -> dict:
        """The ``scene`` entry of summary.json (DESIGN.md § Results on disk)."""
        return {
            "tables": [
                {"center_world": t.center_world.tolist(), "size": t.size.tolist()}
                for t in self.tables
            ],
            "cube_size": self.cube_size,
            "cube_pick_world": self.cube_pose_world("pick").tolist(),
            "cube_place_world": self.cube_pose_world("place").tolist(),
            "grasp_time": self.grasp_time,
            "release_time": self.release_time,
            "alpha_extended": self.alpha_extended.tolist(),
            "alpha_home": self.alpha_home.tolist(),
        }


def _first_moving_joint_flu(uam) -> np.ndarray:
    pin.forwardKinematics(uam.model, uam.data, uam.neutral_q())
    return uam.data.oMi[2].translation.copy()


def arm_reach(uam) -> float:
    """Sum of the distances between consecutive joint origins and the EE [m] (at alpha = 0)."""
    model, data = uam.model, uam.data
    q = uam.neutral_q()
    pin.framesForwardKinematics(model, data, q)
    fid = model.getFrameId(uam.ee_frame)
    chain = []
    j = model.frames[fid].parentJoint
    while j > 1:
        chain.append(j)
        j = model.parents[j]
    pts = [data.oMi[j].translation for j in reversed(chain)] + [data.oMf[fid].translation]
    return float(sum(np.linalg.norm(b - a) for a, b in zip(pts, pts[1:], strict=False)))


def home_pose(uam, alpha_extended=None) -> np.ndarray:
    """Home pose for pick-and-place.

    The thesis alpha_h for the thesis arm; else the home optimizer's pose
    (``sim.kinematics.home``) with the extra condition that the straight joint-space move to
    ``alpha_extended`` (default :func:`extended_pose`) stays below the mount plane
    and clear of the airframe; without that condition if it is infeasible.
    """
    if is_thesis_arm(uam):
        return THESIS_ALPHA_HOME.copy()
    ext = extended_pose(uam) if alpha_extended is None else alpha_extended
    try:
        return home_configuration(uam, clear_path_to=ext).alpha.copy()
    except ConfigError:
        return home_configuration(uam).alpha.copy()


def extended_pose(uam) -> np.ndarray:
    """Extended pose: THESIS_ALPHA_EXTENDED for the thesis arm, else from IK.

    Other arms: IK for a point 0.65 L ahead (FRD x) and 0.55 L below (FRD z) the
    first moving joint, L = :func:`arm_reach`, base at the origin, level.

    Raises:
        ConfigError: bare vehicle / no end effector, or IK fails.
    """
    if uam.n_arm == 0 or uam.ee_frame is None:
        raise ConfigError("pick-and-place needs an arm with an end-effector frame")
    if is_thesis_arm(uam):
        return THESIS_ALPHA_EXTENDED.copy()
    L = arm_reach(uam)
    j1_frd = T_FLIP @ _first_moving_joint_flu(uam)
    target_frd = j1_frd + L * np.array([0.65, 0.0, 0.55])
    res = solve_ik(
        uam,
        body_target_to_world(target_frd),
        q_base=uam.neutral_q(),
        options=IKOptions(tol=1e-7, best_effort=True),
    )
    # an arm that cannot reach ahead (e.g. one that swings sideways) keeps the closest pose
    # it can reach; the cube and the table go wherever its end effector ends up.
    if not is_clear(uam, res.alpha):
        raise ConfigError(
            f"pick-and-place: the extended pose {np.round(res.alpha, 3).tolist()} of arm "
            f"{uam.arm_name!r} is not clear of the airframe; pass alpha_extended"
        )
    return res.alpha


def _ee_placement(uam, p_ned, psi, alpha) -> pin.SE3:
    q = base_q(uam, p_ned=p_ned, eta=(0.0, 0.0, psi), alpha=alpha)
    pin.framesForwardKinematics(uam.model, uam.data, q)
    return pin.SE3(uam.data.oMf[uam.model.getFrameId(uam.ee_frame)])


def _yaw_R(psi: float) -> np.ndarray:
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def pick_place_scene(
    uam,
    reference: PickAndPlaceReference | None = None,
    alpha_extended=None,
    alpha_home=None,
    grasp_time: float = GRASP_TIME_S,
    release_time: float = RELEASE_TIME_S,
    cube_size: float = CUBE_SIZE_M,
    cube_mass: float = CUBE_MASS_KG,
) -> PickPlaceScene:
    """Place the cube and the tables for ``uam`` following ``reference`` (module doc).

    Args:
        uam: a ``uam_pin.UAM`` with an arm and an end-effector frame.
        reference: the vehicle reference (default ``PickAndPlaceReference()``).
        alpha_extended, alpha_home: override the poses [rad].
        grasp_time, release_time: [s].
        cube_size [m], cube_mass [kg].

    Raises:
        ConfigError: no arm / EE, or a table top would be below the floor (NED z > 0).
    """
    ref = PickAndPlaceReference() if reference is None else reference
    a_ext = extended_pose(uam) if alpha_extended is None else np.asarray(alpha_extended, float)
    a_home = home_pose(uam, a_ext) if alpha_home is None else np.asarray(alpha_home, float)
    approach = "link" if is_thesis_arm(uam) else "down"
    fid = uam.model.getFrameId(uam.ee_frame)
    half = 0.5 * cube_size

    def cube_at(t):
        r = ref(t)
        oMf = _ee_placement(uam, r.p, r.psi, a_ext)
        if approach == "link":
            pj = uam.model.frames[fid].parentJoint
            d_world = oMf.translation - uam.data.oMi[pj].translation
            u_world = d_world / np.linalg.norm(d_world)
        else:
            u_world = np.array([0.0, 0.0, -1.0])  # world NWU down
        c_world = oMf.translation + half * u_world
        return r, oMf, c_world

    r1, oMf1, c1_world = cube_at(grasp_time)
    R_cube1_world = T_FLIP @ _yaw_R(r1.psi) @ T_FLIP
    ee_to_cube = oMf1.actInv(pin.SE3(R_cube1_world, c1_world))
    r2, oMf2, _ = cube_at(release_time)
    cube2 = oMf2.act(ee_to_cube)
    c1_ned, c2_ned = T_FLIP @ c1_world, T_FLIP @ cube2.translation
    R2_ned = T_FLIP @ cube2.rotation @ T_FLIP

    tables = []
    for k, (c_ned, r) in enumerate(((c1_ned, r1), (c2_ned, r2)), start=1):
        top = c_ned[2] + half
        if top >= 0.0:
            raise ConfigError(
                f"pick-and-place: table {k} top would be at NED z = {top:.3f} m, below the floor; "
                "raise p_d or use a shorter extended pose"
            )
        # tables extend away from the vehicle: along the horizontal vehicle -> cube direction
        d = c_ned[:2] - r.p[:2]
        fwd = (
            d / np.linalg.norm(d)
            if np.linalg.norm(d) > 0.01
            else np.array([math.cos(r.psi), math.sin(r.psi)])
        )
        offset = _TABLE_FOOTPRINT_M / 2 - half - _EDGE_MARGIN_M
        xy = c_ned[:2] + offset * fwd
        height = -top
        tables.append(
            Table(
                center_ned=np.array([xy[0], xy[1], -height / 2]),
                size=np.array([_TABLE_FOOTPRINT_M, _TABLE_FOOTPRINT_M, height]),
            )
        )
    return PickPlaceScene(
        alpha_home=a_home,
        alpha_extended=a_ext,
        tables=(tables[0], tables[1]),
        cube_pick_ned=c1_ned,
        cube_place_ned=c2_ned,
        cube_pick_R_ned=_yaw_R(r1.psi),
        cube_place_R_ned=R2_ned,
        ee_to_cube_center=ee_to_cube.translation.copy(),
        ee_to_cube_rotation=ee_to_cube.rotation.copy(),
        ee_grasp_ned=T_FLIP @ oMf1.translation,
        ee_release_ned=T_FLIP @ oMf2.translation,
        approach=approach,
        cube_size=cube_size,
        cube_mass=cube_mass,
        grasp_time=grasp_time,
        release_time=release_time,
        notes={"reach_m": arm_reach(uam)},
    )
