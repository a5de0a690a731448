"""The arm profile a scenario flies, for any arm (``arm_reference`` of a run config).

For the thesis arm the profiles of Sec. 4.4 (``sim.references.arm``), literally.
For any other arm a profile that respects the vehicle's actuation: the hanging
pose (``sim.kinematics.home``), per-joint sinusoids about it shrunk until they
stay clear of the airframe and within a share of the rotor authority
(``sim.kinematics.clearance``, ``sim.kinematics.authority``), and the poses of the
pick-and-place scene (``sim.scenarios.pick_place``).
"""

from __future__ import annotations

import numpy as np

from sim.kinematics.authority import authority_use
from sim.kinematics.clearance import airframe_keepout, clearance_margins, moving_mask
from sim.kinematics.home import hanging_pose, home_configuration
from sim.references.arm import (
    THESIS_ALPHA_FIXED,
    THESIS_ALPHA_HOME,
    ArmReference,
    FixedArm,
    SinusoidArm,
    generic_moving_arm,
    is_thesis_arm,
    pick_and_place_schedule,
    thesis_moving_arm,
)
from sim.scenarios.pick_place import extended_pose, home_pose
from uam_pin.errors import ConfigError

__all__ = [
    "ARM_REFERENCE_KINDS",
    "ARM_AUTHORITY_FRACTION",
    "arm_reference_for",
    "feasible_moving_arm",
]

#: The kinds accepted by :func:`arm_reference_for`.
ARM_REFERENCE_KINDS = ("fixed", "moving", "home", "pick-and-place")
#: Share of the hover authority (``sim.kinematics.authority.authority_use``) a generic
#: arm profile may take (:func:`arm_reference_for`); the rest is left to the
#: disturbance and the tracking. The thesis's own moving-arm profile takes 0.09 of
#: the thesis vehicle's.
ARM_AUTHORITY_FRACTION = 0.1


def arm_reference_for(uam, kind: str) -> ArmReference:
    """The arm reference of a scenario for the arm of ``uam``.

    Args:
        uam: a ``uam_pin.UAM`` (uses n_arm, arm_lower, arm_upper, arm_joint_names).
        kind: "fixed" | "moving" | "home" | "pick-and-place".

    For the thesis arm these are the thesis profiles (module docstring), literally.
    For any other arm the profiles must respect the vehicle's actuation:

    - "fixed" is ``hanging_pose`` (``sim.kinematics.home``), the clear pose nearest
      zero with the arm's centre of mass under the body origin, so the arm puts no static torque
      on the vehicle, as the thesis arm at alpha = 0 (hanging straight down) does.
      (The zero pose of SO-101 holds its centre of mass 4 cm ahead: a 0.89 N m
      pitch torque that, with the 0.2 N / 0.2 N m of the "ch4" disturbance, asks
      rotor 1 for 9.9 N of its 9.4 N, and every controller lost yaw.)
    - "moving" is ``generic_moving_arm`` about that pose, its amplitudes shrunk
      (x0.8 per try) until, over 60 s, the arm stays below the mount plane and
      clear of the airframe AND the reaction wrench on the vehicle held still
      (``reaction_wrench``, Pinocchio RNEA along the profile) takes at most
      ``ARM_AUTHORITY_FRACTION`` = 0.1 of the authority the mixer has left at
      hover (``sim.kinematics.authority``). 0.1 is what the thesis's own
      moving-arm profile takes of the thesis vehicle (0.09); the rest
      is left to the disturbance (the "ch4" yaw torque alone takes 0.8 of the yaw
      authority) and to the tracking. If no amplitude passes, the arm is fixed.
    - "home" is the home optimizer's pose (``sim.kinematics.home``); "pick-and-place"
      moves between the extended pose of ``sim.scenarios.pick_place`` and a home pose
      optimised so that the joint-space move to the extended pose is clear as well
      (``sim.scenarios.pick_place.home_pose``).

    The thesis's own moving-arm profile is kept literally: its link 2 turns full
    circles and passes up to 0.2 m above the mount plane (the thesis models no
    arm-airframe contact, nor does the simulator). A bare vehicle (n_arm = 0)
    gets an empty FixedArm.

    Raises:
        ConfigError: unknown kind.
    """
    if kind not in ARM_REFERENCE_KINDS:
        raise ConfigError(
            f"arm reference kind {kind!r} is unknown; "
            f"choose one of {', '.join(ARM_REFERENCE_KINDS)}"
        )
    n = int(uam.n_arm)
    if n == 0:
        return FixedArm(np.zeros(0))
    if is_thesis_arm(uam):
        if kind == "fixed":
            return FixedArm(THESIS_ALPHA_FIXED)
        if kind == "moving":
            return thesis_moving_arm()
        if kind == "home":
            return FixedArm(THESIS_ALPHA_HOME)
        return pick_and_place_schedule(THESIS_ALPHA_HOME, extended_pose(uam))

    lower, upper = np.asarray(uam.arm_lower, float), np.asarray(uam.arm_upper, float)
    if kind in ("fixed", "moving"):
        pose = hanging_pose(uam)
        if kind == "fixed":
            return FixedArm(pose)
        return feasible_moving_arm(uam, lower, upper, pose)
    if kind == "home":
        return FixedArm(home_configuration(uam).alpha)
    ext = extended_pose(uam)
    return pick_and_place_schedule(home_pose(uam, ext), ext)


def feasible_moving_arm(
    uam, lower, upper, pose, t_end: float = 60.0, dt: float = 0.02
) -> ArmReference:
    """``generic_moving_arm`` about ``pose`` with its amplitudes shrunk (x0.8 per try)
    until, over [0, t_end] every dt, the arm stays below the mount plane and clear of
    the airframe and its reaction takes at most ``ARM_AUTHORITY_FRACTION`` of the
    hover authority (``authority_use``); ``FixedArm(pose)`` if no try passes."""
    ko, mask = airframe_keepout(uam), moving_mask(uam)
    aref = generic_moving_arm(lower, upper, center=pose)
    ts = np.arange(0.0, t_end, dt)
    ts_clear = ts[:: max(1, round(0.05 / dt))]
    for _ in range(30):
        if authority_use(uam, aref, ts).max() <= ARM_AUTHORITY_FRACTION and all(
            clearance_margins(uam, aref(t)[0], keepout=ko, mask=mask).min() >= -1e-9
            for t in ts_clear
        ):
            return aref
        aref = SinusoidArm(aref.center, 0.8 * aref.amplitude, aref.omega, aref.phase)
    return FixedArm(pose)
