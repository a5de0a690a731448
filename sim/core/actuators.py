"""Rotor allocation (eq. 2.7) derived from the URDF rotor frames, saturation, motor lag.

For rotor i at r_i (FLU) with thrust axis a_i, thrust f_i and spin s_i (+1 ccw,
-1 cw seen from above), the body wrench is
``force = sum f_i a_i`` and ``torque = sum r_i x f_i a_i - s_i (k_tau/k_u) f_i a_i``:
a rotor's reaction torque opposes its spin. In FRD this gives the rows of
eq. 2.7 with the yaw signs taken from that physics (see docs/thesis-errata.md).

The allocation and the motor lag are written once, as compiled per-vehicle functions
on a parameter row (:meth:`Mixer.params`: ``MIX_P_*``; the rotor count, the thrust
limits, the motor time constant, B and its pseudo-inverse), and :func:`mix_rows` runs
them over a batch, so one batch holds K different rotor sets (of one rotor count).
:class:`Mixer` and :class:`MotorLag` are the single-vehicle view.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uam_pin.frames import T_FLIP
from uam_pin.jit import njit
from uam_pin.rotors import RotorSet

__all__ = [
    "Mixer",
    "Allocation",
    "MotorLag",
    "rotor_wrench_flu",
    "allocate_row",
    "wrench_of",
    "lag_step",
    "mix_rows",
    "mix_rotor_rows",
    "realize_row",
    "mixer_row_size",
    "MIX_P_N",
    "MIX_P_F_MIN",
    "MIX_P_F_MAX",
    "MIX_P_TIME_CONSTANT",
    "MIX_P_B",
]

#: Columns of a mixer row: rotor count n, f_min, f_max [N], the motor time constant
#: [s] (0: no lag), then B (4, n) row-major from ``MIX_P_B`` and its pseudo-inverse
#: (n, 4) row-major after it (``MIX_P_B + 4 n``).
MIX_P_N, MIX_P_F_MIN, MIX_P_F_MAX, MIX_P_TIME_CONSTANT, MIX_P_B = 0, 1, 2, 3, 4


def mixer_row_size(n_rot: int) -> int:
    """Columns of the mixer row of n_rot rotors."""
    return MIX_P_B + 8 * n_rot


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


# ------------------------------------------------------------------ kernels
@njit(cache=True)
def wrench_of(prm, f):
    """(u [N], tau_frd (3) [N m]) = B f, no clamping, as a 4-tuple."""
    n = int(prm[MIX_P_N])
    b = MIX_P_B
    u, t1, t2, t3 = 0.0, 0.0, 0.0, 0.0
    for i in range(n):
        u += prm[b + i] * f[i]
        t1 += prm[b + n + i] * f[i]
        t2 += prm[b + 2 * n + i] * f[i]
        t3 += prm[b + 3 * n + i] * f[i]
    return u, t1, t2, t3


@njit(cache=True)
def allocate_row(u, t1, t2, t3, prm, f_cmd, f):
    """Rotor thrusts for (u [N], tau_frd [N m]) (``Mixer.allocate``); returns saturated.

    Writes ``f_cmd`` (n) = B^+ [u, tau], the unprioritized solution, and ``f`` (n), the
    thrusts clamped to [f_min, f_max]: outside the limits the yaw torque is given up
    first (scaled by the largest factor in [0, 1] that keeps every rotor inside), and
    only then is each rotor clamped.
    """
    n = int(prm[MIX_P_N])
    f_min, f_max = prm[MIX_P_F_MIN], prm[MIX_P_F_MAX]
    p = MIX_P_B + 4 * n  # B^+ (n, 4)
    inside, outside = True, False
    for i in range(n):
        r = p + 4 * i
        x = prm[r] * u + prm[r + 1] * t1 + prm[r + 2] * t2 + prm[r + 3] * t3
        f_cmd[i] = x
        if not (f_min <= x and x <= f_max):  # False for NaN, as min/max of NaN
            inside = False
        if x < f_min or x > f_max:
            outside = True
    if inside:
        for i in range(n):
            f[i] = f_cmd[i]
        return False
    if outside:  # give up the yaw torque first: f = f_rest + scale f_yaw
        scale = 1.0
        for i in range(n):
            d = prm[p + 4 * i + 3] * t3
            base = f_cmd[i] - d
            if d > 0:
                s = (f_max - base) / d
                if s < scale:
                    scale = s
            elif d < 0:
                s = (base - f_min) / -d
                if s < scale:
                    scale = s
        if not (scale > 0.0):
            scale = 0.0
        for i in range(n):
            d = prm[p + 4 * i + 3] * t3
            f[i] = (f_cmd[i] - d) + scale * d
    else:
        for i in range(n):
            f[i] = f_cmd[i]
    return clamp_row(prm, f, f_cmd, f)


@njit(cache=True)
def lag_step(f, f_cmd, dt, time_constant_s):
    """The first-order motor lag stepped exactly for a held command:
    ``f += (1 - exp(-dt / T)) (f_cmd - f)`` in place."""
    c = 1.0 - math.exp(-dt / time_constant_s)
    for i in range(f.shape[0]):
        f[i] = f[i] + c * (f_cmd[i] - f[i])


@njit(cache=True)
def clamp_row(prm, src, f_cmd, f):
    """f (n) = src (n) [N] each clamped to [f_min, f_max] (NaN stays NaN, as np.minimum /
    np.maximum); returns saturated, whether any f differs from f_cmd (n). src may be f
    (the last step of :func:`allocate_row`) or f_cmd (:func:`realize_row`)."""
    n = int(prm[MIX_P_N])
    f_min, f_max = prm[MIX_P_F_MIN], prm[MIX_P_F_MAX]
    saturated = False
    for i in range(n):
        x = src[i]
        if x < f_min:
            x = f_min
        if x > f_max:
            x = f_max
        f[i] = x
        if x != f_cmd[i]:
            saturated = True
    return saturated


@njit(cache=True)
def realize_row(prm, f_cmd, f):
    """Rotor thrust commands f_cmd (n) [N] each clamped to [f_min, f_max] into f (n)
    (``Mixer.realize``, the rotor-thrust input path); returns saturated."""
    return clamp_row(prm, f_cmd, f_cmd, f)


@njit(cache=True)
def _lag_and_realize(k, dt, lag, prm, F, F_SET, REAL, rot, sat):
    """Vehicle k's motor lag towards the clamped thrusts ``rot[0:n]`` (in place), the
    realized wrench into REAL[k] and the saturation flag (``mix_rows``)."""
    n = int(prm[MIX_P_N])
    f = rot[0:n]
    tc = prm[MIX_P_TIME_CONSTANT]
    if lag and tc > 0.0:
        fl = F[k]
        if not F_SET[k]:
            for i in range(n):
                fl[i] = f[i]
            F_SET[k] = True
        lag_step(fl, f, dt, tc)
        for i in range(n):
            f[i] = fl[i]
    u, t1, t2, t3 = wrench_of(prm, f)
    r = REAL[k]
    r[0], r[1], r[2], r[3] = u, t1, t2, t3
    rot[2 * n] = 1.0 if sat else 0.0


@njit(cache=True)
def mix_rows(dt, lag, CMD, P, F, F_SET, REAL, ROT, active):
    """The mixer of every active vehicle: commanded CMD (K, 4) [u, tau_frd] -> realized
    REAL (K, 4) and ROT (K, 2 n + 1) [f, f_cmd, saturated 1/0].

    With ``lag``, a vehicle whose time constant T > 0 steps its motor thrusts F (K, n)
    by dt towards the clamped allocation (F starts at the first allocation; F_SET (K,)
    says which rows are started), and realizes B F.
    """
    for k in range(CMD.shape[0]):
        if not active[k]:
            continue
        prm = P[k]
        n = int(prm[MIX_P_N])
        rot = ROT[k]
        c = CMD[k]
        sat = allocate_row(c[0], c[1], c[2], c[3], prm, rot[n : 2 * n], rot[0:n])
        _lag_and_realize(k, dt, lag, prm, F, F_SET, REAL, rot, sat)


@njit(cache=True)
def mix_rotor_rows(dt, lag, FCMD, CMD, P, F, F_SET, REAL, ROT, active):
    """:func:`mix_rows` from rotor thrust commands FCMD (K, n) [N] instead of an
    allocation (each clamped, :func:`realize_row`); CMD (K, 4) receives the wrench
    ``B f_cmd`` they ask for."""
    for k in range(CMD.shape[0]):
        if not active[k]:
            continue
        prm = P[k]
        n = int(prm[MIX_P_N])
        rot = ROT[k]
        f_cmd = rot[n : 2 * n]
        for i in range(n):
            f_cmd[i] = FCMD[k, i]
        u, t1, t2, t3 = wrench_of(prm, f_cmd)
        c = CMD[k]
        c[0], c[1], c[2], c[3] = u, t1, t2, t3
        sat = realize_row(prm, f_cmd, rot[0:n])
        _lag_and_realize(k, dt, lag, prm, F, F_SET, REAL, rot, sat)


# ------------------------------------------------------------------ the objects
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

    ``ideal=True`` models the actuators the thesis's simulations assume (config key
    ``actuators = "ideal"``): no rotor limits (f_min = -inf, f_max = +inf in the row,
    so the allocation never saturates) and the commanded (u, tau_frd) realized as
    ``B B^+ [u, tau_frd]``, i.e. exactly up to rounding; the rotor thrusts reported are
    ``B^+ [u, tau_frd]`` (they may be negative).
    """

    def __init__(self, rotors: RotorSet, ideal: bool = False):
        self.rotors = rotors
        self.ideal = bool(ideal)
        W = rotor_wrench_flu(rotors)
        self.B = np.vstack([W[2:3], T_FLIP @ W[3:6]])  # thrust along +z FLU, torque in FRD
        if self.ideal:
            self.f_min, self.f_max = -math.inf, math.inf
        else:
            self.f_min, self.f_max = rotors.f_min, rotors.f_max
        n = self.n_rot
        row = np.zeros(mixer_row_size(n))
        row[MIX_P_N], row[MIX_P_F_MIN], row[MIX_P_F_MAX] = n, self.f_min, self.f_max
        row[MIX_P_B : MIX_P_B + 4 * n] = self.B.reshape(-1)
        row[MIX_P_B + 4 * n :] = np.linalg.pinv(self.B).reshape(-1)
        row.flags.writeable = False
        self._row = row  # without motor lag

    @property
    def n_rot(self) -> int:
        return self.B.shape[1]

    def params(self, time_constant_s: float = 0.0) -> np.ndarray:
        """A new parameter row (``MIX_P_*``) with the motor time constant [s] (0: none)."""
        row = self._row.copy()
        row[MIX_P_TIME_CONSTANT] = float(time_constant_s)
        return row

    def allocate(self, u: float, tau_frd: np.ndarray) -> Allocation:
        """Rotor thrusts for (u [N], tau_frd [N m]), clamped, and what they realize.

        Inside the limits the solution is exact. Outside, the yaw torque is
        given up first (as flight stacks do: yaw authority comes from small
        drag torques and costs a lot of thrust differential): it is scaled by the
        largest factor in [0, 1] that keeps every rotor in [f_min, f_max], and only
        then is each rotor clamped. ``f_cmd`` is the unprioritized solution
        (:func:`allocate_row`).
        """
        f_cmd, f = np.empty(self.n_rot), np.empty(self.n_rot)
        tau = np.asarray(tau_frd, dtype=float)
        sat = allocate_row(float(u), float(tau[0]), float(tau[1]), float(tau[2]), self._row,
                           f_cmd, f)  # fmt: skip
        w = wrench_of(self._row, f)
        return Allocation(f_cmd, f, float(w[0]), np.array(w[1:4]), bool(sat))

    def realize(self, f_cmd: np.ndarray) -> Allocation:
        """What rotor thrust commands f_cmd (n,) [N] realize: each rotor clamped to
        [f_min, f_max], and the wrench ``B f`` of the clamped thrusts (the rotor-thrust
        input path: rotor-level control; :func:`realize_row`)."""
        f_cmd = np.array(f_cmd, dtype=float)
        f = np.empty(self.n_rot)
        sat = realize_row(self._row, f_cmd, f)
        w = wrench_of(self._row, f)
        return Allocation(f_cmd, f, float(w[0]), np.array(w[1:4]), bool(sat))

    def torque_authority(self, u: float) -> np.ndarray:
        """The largest |tau_i| [N m] about each FRD axis at collective thrust u [N] with
        the other two torques zero, every rotor inside [f_min, f_max] (3,)."""
        B_pinv = np.linalg.pinv(self.B)
        f_u = B_pinv[:, 0] * u
        out = np.zeros(3)
        for i in range(3):
            d = B_pinv[:, i + 1]
            room = [((self.f_max - f) / x if x > 0 else (f - self.f_min) / -x)
                    for f, x in zip(f_u.tolist(), d.tolist(), strict=True) if x != 0.0]  # fmt: skip
            out[i] = max(0.0, min(room)) if room else 0.0
        return out

    def wrench(self, f: np.ndarray) -> tuple[float, np.ndarray]:
        """(u, tau_frd) realized by rotor thrusts f (no clamping)."""
        w = wrench_of(self._row, np.asarray(f, dtype=float))
        return float(w[0]), np.array(w[1:4])


class MotorLag:
    """First-order lag of each rotor's thrust, ``f_dot = (f_cmd - f) / time_constant``.

    Stepped exactly for a held command: ``f += (1 - exp(-dt / T)) (f_cmd - f)``
    (:func:`lag_step`).
    """

    def __init__(self, n: int, time_constant_s: float, f0: np.ndarray | None = None):
        self.time_constant_s = float(time_constant_s)
        self.f = np.zeros(n) if f0 is None else np.array(f0, float)

    def step(self, f_cmd: np.ndarray, dt: float) -> np.ndarray:
        """Advance by dt [s] towards f_cmd; returns the new thrusts [N]."""
        lag_step(self.f, np.asarray(f_cmd, dtype=float), float(dt), self.time_constant_s)
        return self.f
