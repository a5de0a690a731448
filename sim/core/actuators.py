"""Rotor allocation (eq. 2.7) derived from the URDF rotor frames, saturation, motor lag.

For rotor i at r_i (FLU) with thrust axis a_i, thrust f_i and spin s_i (+1 ccw,
-1 cw seen from above), the body wrench is
``force = sum f_i a_i`` and ``torque = sum r_i x f_i a_i - s_i (k_tau/k_u) f_i a_i``:
a rotor's reaction torque opposes its spin. In FRD this gives the rows of
eq. 2.7 with the yaw signs taken from that physics (see docs/thesis-errata.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uam_pin.frames import T_FLIP
from uam_pin.rotors import RotorSet

__all__ = ["Mixer", "Allocation", "rotor_wrench_flu"]


def rotor_wrench_flu(rotors: RotorSet) -> np.ndarray:
    """(6, n) map from rotor thrusts [N] to the body wrench [force; torque] in FLU."""
    n = len(rotors.frames)
    W = np.zeros((6, n))
    for i in range(n):
        axis = rotors.axes_flu[i]
        W[0:3, i] = axis
        W[3:6, i] = np.cross(rotors.positions_flu[i], axis) - (
            rotors.spin[i] * rotors.k_tau_over_k_u * axis
        )
    return W


@dataclass(frozen=True)
class Allocation:
    """The result of one allocation: commanded and realized inputs, rotor thrusts."""

    f_cmd: np.ndarray  # (n,) rotor thrusts asked for [N]
    f: np.ndarray  # (n,) after clamping to [f_min, f_max] [N]
    u: float  # realized total thrust [N]
    tau_frd: np.ndarray  # (3,) realized body torque [N m]
    saturated: bool


class Mixer:
    """Maps (u, tau_frd) <-> rotor thrusts with the allocation matrix of eq. 2.7.

    ``B`` (4, n) gives ``[u, tau_frd] = B f``; for a quadrotor it is square and
    invertible and ``allocate`` solves it exactly before clamping each rotor to
    [f_min, f_max]. The realized (u, tau) is ``B f_clamped``.
    """

    def __init__(self, rotors: RotorSet):
        self.rotors = rotors
        W = rotor_wrench_flu(rotors)
        self.B = np.vstack([W[2:3], T_FLIP @ W[3:6]])  # thrust along +z FLU, torque in FRD
        self._B_pinv = np.linalg.pinv(self.B)
        self.f_min, self.f_max = rotors.f_min, rotors.f_max

    def allocate(self, u: float, tau_frd: np.ndarray) -> Allocation:
        """Rotor thrusts for (u [N], tau_frd [N m]), clamped, and what they realize.

        Inside the limits the solution is exact. Outside, the yaw torque is
        given up first (as flight stacks do: yaw authority comes from small
        drag torques and costs a lot of thrust differential): it is scaled by the
        largest factor in [0, 1] that keeps every rotor in [f_min, f_max], and only
        then is each rotor clamped. ``f_cmd`` is the unprioritized solution.
        """
        f_cmd = self._B_pinv @ np.array([u, tau_frd[0], tau_frd[1], tau_frd[2]])
        lo, hi = f_cmd.min(), f_cmd.max()
        if self.f_min <= lo and hi <= self.f_max:  # inside the limits (False for NaN)
            wrench = self.B @ f_cmd
            return Allocation(f_cmd, f_cmd.copy(), float(wrench[0]), wrench[1:4], False)
        f = f_cmd
        if np.any(f_cmd < self.f_min) or np.any(f_cmd > self.f_max):
            f_yaw = self._B_pinv[:, 3] * tau_frd[2]
            f_rest = f_cmd - f_yaw
            scale = 1.0
            for base, d in zip(f_rest.tolist(), f_yaw.tolist(), strict=True):
                if d > 0:
                    scale = min(scale, (self.f_max - base) / d)
                elif d < 0:
                    scale = min(scale, (base - self.f_min) / -d)
            f = f_rest + max(0.0, scale) * f_yaw
        f = np.minimum(np.maximum(f, self.f_min), self.f_max)  # np.clip, 3x cheaper
        saturated = bool(np.any(f != f_cmd))
        wrench = self.B @ f
        return Allocation(f_cmd, f, float(wrench[0]), wrench[1:4], saturated)

    def wrench(self, f: np.ndarray) -> tuple[float, np.ndarray]:
        """(u, tau_frd) realized by rotor thrusts f (no clamping)."""
        w = self.B @ f
        return float(w[0]), w[1:4]


class MotorLag:
    """First-order lag of each rotor's thrust, ``f_dot = (f_cmd - f) / time_constant``.

    Stepped exactly for a held command: ``f += (1 - exp(-dt / T)) (f_cmd - f)``.
    """

    def __init__(self, n: int, time_constant_s: float, f0: np.ndarray | None = None):
        self.time_constant_s = float(time_constant_s)
        self.f = np.zeros(n) if f0 is None else np.array(f0, float)

    def step(self, f_cmd: np.ndarray, dt: float) -> np.ndarray:
        """Advance by dt [s] towards f_cmd; returns the new thrusts [N]."""
        self.f += (1.0 - np.exp(-dt / self.time_constant_s)) * (f_cmd - self.f)
        return self.f
