"""Plain data types shared by the model, the controllers and the simulator.

All quantities are in the thesis convention (NED world, FRD body, SI units),
see ``uam_pin.frames`` for the conversion from Pinocchio's (q, v).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from uam_pin.rotations import euler_zyx, euler_zyx_from_R

__all__ = [
    "VehicleState",
    "ArmState",
    "Reference",
    "Command",
    "Truth",
    "state_row",
    "state_from_row",
    "reference_row",
    "reference_from_row",
    "truth_row",
    "truth_from_row",
    "command_from_row",
]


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


# ---------------------------------------------------------------------------------
# Batch rows. In the batch engine each of these types travels through the compiled
# kernels as one float64 row of a (K, N) array, K vehicles in lockstep. The column
# layout is fixed here, once; the kernels read the module constants (numba freezes
# them as compile-time integers) and the objects above convert with the functions
# below (the readable single-vehicle view, K = 1).

#: VehicleState row: p (3) [m] NED, v (3) [m/s] NED, R_b^n (9, row-major), omega (3)
#: [rad/s] FRD, eta (3) [rad] ZYX of R (eq. 2.2; not checked for gimbal lock).
STATE_P, STATE_V, STATE_R, STATE_OMEGA, STATE_ETA, STATE_SIZE = 0, 3, 6, 15, 18, 21
#: Reference row: p, v, a, j, s (3 each) [m/s^k] NED, psi, psi_dot, psi_ddot [rad/s^k].
REF_P, REF_V, REF_A, REF_J, REF_S = 0, 3, 6, 9, 12
REF_PSI, REF_PSI_DOT, REF_PSI_DDOT, REF_SIZE = 15, 16, 17, 18
#: Truth row: m [kg], J (9, row-major) [kg m^2] FRD, d_f (3) [m/s^2] NED, d_tau (3) [N m] FRD.
TRUTH_M, TRUTH_J, TRUTH_D_F, TRUTH_D_TAU, TRUTH_SIZE = 0, 1, 10, 13, 16
#: Command row: u [N] along -b3, tau_frd (3) [N m].
CMD_U, CMD_TAU, CMD_SIZE = 0, 1, 4


def state_row(y: VehicleState, out: np.ndarray | None = None) -> np.ndarray:
    """``y`` as a (STATE_SIZE,) row (eta from R, eq. 2.2)."""
    out = np.empty(STATE_SIZE) if out is None else out
    out[STATE_P : STATE_P + 3] = y.p
    out[STATE_V : STATE_V + 3] = y.v
    out[STATE_R : STATE_R + 9] = np.asarray(y.R, dtype=float).reshape(9)
    out[STATE_OMEGA : STATE_OMEGA + 3] = y.omega
    R = out[STATE_R : STATE_R + 9]
    out[STATE_ETA : STATE_ETA + 3] = euler_zyx(R[0], R[3], R[6], R[7], R[8])
    return out


def state_from_row(row: np.ndarray) -> VehicleState:
    """The ``VehicleState`` of a state row (copies)."""
    return VehicleState(
        p=row[STATE_P : STATE_P + 3].copy(),
        v=row[STATE_V : STATE_V + 3].copy(),
        R=row[STATE_R : STATE_R + 9].reshape(3, 3).copy(),
        omega=row[STATE_OMEGA : STATE_OMEGA + 3].copy(),
    )


def reference_row(r: Reference, out: np.ndarray | None = None) -> np.ndarray:
    """``r`` as a (REF_SIZE,) row."""
    out = np.empty(REF_SIZE) if out is None else out
    for i, x in ((REF_P, r.p), (REF_V, r.v), (REF_A, r.a), (REF_J, r.j), (REF_S, r.s)):
        out[i : i + 3] = x
    out[REF_PSI], out[REF_PSI_DOT], out[REF_PSI_DDOT] = r.psi, r.psi_dot, r.psi_ddot
    return out


def reference_from_row(row: np.ndarray) -> Reference:
    """The ``Reference`` of a reference row (copies)."""
    return Reference(
        p=row[REF_P : REF_P + 3].copy(),
        v=row[REF_V : REF_V + 3].copy(),
        a=row[REF_A : REF_A + 3].copy(),
        j=row[REF_J : REF_J + 3].copy(),
        s=row[REF_S : REF_S + 3].copy(),
        psi=float(row[REF_PSI]),
        psi_dot=float(row[REF_PSI_DOT]),
        psi_ddot=float(row[REF_PSI_DDOT]),
    )


def truth_row(truth: Truth | None, out: np.ndarray | None = None) -> np.ndarray:
    """``truth`` as a (TRUTH_SIZE,) row; None gives NaNs (a law that reads it is wrong)."""
    out = np.empty(TRUTH_SIZE) if out is None else out
    if truth is None:
        out[:] = np.nan
        return out
    out[TRUTH_M] = truth.m
    out[TRUTH_J : TRUTH_J + 9] = np.asarray(truth.J, dtype=float).reshape(9)
    out[TRUTH_D_F : TRUTH_D_F + 3] = truth.d_f
    out[TRUTH_D_TAU : TRUTH_D_TAU + 3] = truth.d_tau
    return out


def truth_from_row(row: np.ndarray) -> Truth:
    """The ``Truth`` of a truth row (copies)."""
    return Truth(
        m=float(row[TRUTH_M]),
        J=row[TRUTH_J : TRUTH_J + 9].reshape(3, 3).copy(),
        d_f=row[TRUTH_D_F : TRUTH_D_F + 3].copy(),
        d_tau=row[TRUTH_D_TAU : TRUTH_D_TAU + 3].copy(),
    )


def command_from_row(row: np.ndarray) -> Command:
    """The ``Command`` of a command row (copies)."""
    return Command(u=float(row[CMD_U]), tau_frd=row[CMD_TAU : CMD_TAU + 3].copy())
