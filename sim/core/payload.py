"""A payload picked and released at given times (pick and place, Sec. 4.4)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["PayloadEvents"]


@dataclass
class PayloadEvents:
    """A payload picked at ``grasp_time`` and released at ``release_time`` [s].

    Attributes:
        mass, inertia_com: the payload's mass [kg] and inertia (3, 3) [kg m^2].
        com_in_ee: payload centre in the end-effector frame while held [m].
        com_rotation_in_ee: (3, 3) payload axes in the end-effector frame.
        start_pose_world: (7,) pose [xyz, quat xyzw] before the grasp (on table 1).
        rest_height_world: height [m] of the payload centre when resting after the
            release (on table 2); x, y and yaw are kept from the release pose.
    """

    grasp_time: float
    release_time: float
    mass: float
    inertia_com: np.ndarray
    com_in_ee: np.ndarray
    com_rotation_in_ee: np.ndarray
    start_pose_world: np.ndarray
    rest_height_world: float
