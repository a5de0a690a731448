"""Plain data types shared by the model, the controllers and the simulator.

All quantities are in the thesis convention (NED world, FRD body, SI units),
see ``uam_pin.frames`` for the conversion from Pinocchio's (q, v).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from uam_pin.rotations import euler_zyx_from_R

__all__ = ["VehicleState", "ArmState", "Reference", "Command", "Truth"]


@dataclass(frozen=True)
class VehicleState:
    """Vehicle state in the thesis frames (Sec. 2.2.1).

    Attributes:
        p: (3,) position of the body origin in NED [m] (p^n).
        v: (3,) linear velocity in NED [m/s] (v^n, eq. 2.1).
        R: (3, 3) rotation R_b^n from FRD to NED (eq. 2.2).
        omega: (3,) body angular velocity in FRD [rad/s] (eq. 2.3).
    """

    p: np.ndarray
    v: np.ndarray
    R: np.ndarray
    omega: np.ndarray

    @property
    def eta(self) -> np.ndarray:
        """ZYX Euler angles (phi, theta, psi) [rad] of R (eq. 2.2)."""
        return euler_zyx_from_R(self.R)


@dataclass(frozen=True)
class ArmState:
    """Arm joint state: angles alpha [rad] and rates alpha_dot [rad/s], (n_arm,)."""

    alpha: np.ndarray
    alpha_dot: np.ndarray


@dataclass(frozen=True)
class Reference:
    """Desired position with derivatives up to snap, and yaw with derivatives.

    Attributes:
        p: (3,) desired position in NED [m].
        v, a, j, s: (3,) its 1st..4th time derivatives (velocity, acceleration,
            jerk, snap) in NED [m/s^k].
        psi, psi_dot, psi_ddot: desired yaw [rad] and its rate/acceleration.
    """

    p: np.ndarray
    v: np.ndarray
    a: np.ndarray
    j: np.ndarray
    s: np.ndarray
    psi: float = 0.0
    psi_dot: float = 0.0
    psi_ddot: float = 0.0


@dataclass(frozen=True)
class Command:
    """Vehicle command: thrust u [N] along -b3 and body torque tau_frd [N m] (FRD).

    ``tau_arm`` holds arm joint torques [N m] when the command comes from an arm
    controller; vehicle controllers leave it empty.
    """

    u: float
    tau_frd: np.ndarray
    tau_arm: np.ndarray = field(default_factory=lambda: np.zeros(0))


@dataclass(frozen=True)
class Truth:
    """Ground truth of the UAM-vehicle parameters of eq. 2.50, for oracles and V.

    Attributes:
        m: total mass [kg]; a = 1/m is the mass admittance.
        J: (3, 3) J_eta_eta(alpha) about the body origin, FRD [kg m^2].
        d_f: (3,) translational coupling disturbance, NED [m/s^2] (eq. 2.50a).
        d_tau: (3,) rotational coupling disturbance, FRD [N m] (eq. 2.50b).
    """

    m: float
    J: np.ndarray
    d_f: np.ndarray
    d_tau: np.ndarray

    @property
    def a(self) -> float:
        """Mass admittance a = 1/m [1/kg]."""
        return 1.0 / self.m
