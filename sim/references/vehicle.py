"""Vehicle reference trajectories with analytic derivatives (thesis Sec. 4.4).

Every reference is a callable ``ref(t) -> uam_pin.types.Reference`` in NED:
position and its first four time derivatives (velocity, acceleration, jerk,
snap), yaw and its first two derivatives. All derivatives are analytic
(no finite differences); ``ref.derivatives(t)`` also returns the yaw
derivatives up to the fourth order.

- :class:`Figure8`: the figure-8 of Sec. 4.4,
  ``p_d = [A sin(2 pi t/T), B sin(4 pi t/T), z]``, ``psi_d = 3 pi/4 cos(2 pi t/T)``.
- :class:`Hover`: a constant set-point.
- :class:`PickAndPlaceReference`: the pick-and-place plan of Table 4.4 (set-points,
  the lowering ``h(t0) = [0, 0, 0.1 sin(pi t0/5)]`` and the sigmoid transfer
  ``1/(1 + exp(-(t - 45)))``). Piecewise: inside each row of Table 4.4 every
  derivative is exact; at the row boundaries the thesis's own set-point steps
  remain (docs/errata/scenarios.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from uam_pin.checks import positive, vector
from uam_pin.errors import ConfigError
from uam_pin.types import Reference

__all__ = [
    "ReferenceTrajectory",
    "Figure8",
    "Hover",
    "PickAndPlaceReference",
    "sigmoid_derivatives",
    "TABLE_4_4_TIMES",
    "P_D1_NED",
    "PSI_D1",
    "P_D2_NED",
    "PSI_D2",
    "LOWERING_AMPLITUDE_M",
    "LOWERING_DURATION_S",
]

#: Row start times of Table 4.4 [s].
TABLE_4_4_TIMES = (0.0, 20.0, 27.0, 29.0, 32.0, 40.0, 60.0, 67.0, 70.0, 73.0, 80.0)
#: Desired pose at table 1 (Sec. 4.4) [m], [rad].
P_D1_NED = (1.4379, 2.0, -1.4121)
PSI_D1 = 0.0
#: Desired pose at table 2 (Sec. 4.4) [m], [rad].
P_D2_NED = (-2.0, -1.4379, -0.9121)
PSI_D2 = -math.pi / 2
#: h(t0) = [0, 0, 0.1 sin(pi t0 / 5)] (Sec. 4.4): amplitude [m] and duration of the half-sine [s].
LOWERING_AMPLITUDE_M = 0.1
LOWERING_DURATION_S = 5.0

_N_DERIV = 5  # orders 0..4 (position .. snap)


def _sin_derivatives(amp: float, omega: float, t: float, phase: float = 0.0) -> np.ndarray:
    """d^k/dt^k [amp sin(omega t + phase)] for k = 0..4: ``amp omega^k sin(. + k pi/2)``."""
    k = np.arange(_N_DERIV)
    return amp * omega**k * np.sin(omega * t + phase + k * np.pi / 2)


def sigmoid_derivatives(t: float, center: float = 45.0, rate: float = 1.0) -> np.ndarray:
    """sigma(t) = 1 / (1 + exp(-rate (t - center))) and its derivatives, orders 0..4.

    With s = sigma and derivatives taken in the scaled time rate*t:
    ``s' = s(1-s)``, ``s'' = s'(1-2s)``, ``s''' = s''(1-2s) - 2 s'^2``,
    ``s'''' = s'''(1-2s) - 6 s' s''``; order k carries a factor rate^k.

    Returns:
        (5,) array ``[sigma, sigma', sigma'', sigma''', sigma'''']``.
    """
    x = rate * (t - center)
    # numerically stable logistic
    s = 1.0 / (1.0 + math.exp(-x)) if x >= 0 else math.exp(x) / (1.0 + math.exp(x))
    d1 = s * (1.0 - s)
    d2 = d1 * (1.0 - 2.0 * s)
    d3 = d2 * (1.0 - 2.0 * s) - 2.0 * d1 * d1
    d4 = d3 * (1.0 - 2.0 * s) - 6.0 * d1 * d2
    return np.array([s, d1, d2, d3, d4]) * rate ** np.arange(_N_DERIV)


class ReferenceTrajectory:
    """Base class: subclasses implement :meth:`derivatives`.

    ``ref(t)`` packs the result into a :class:`uam_pin.types.Reference`.
    """

    def derivatives(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Analytic derivatives at time t [s].

        Returns:
            (P, Y): P (5, 3) position derivatives of orders 0..4 in NED [m/s^k];
            Y (5,) yaw derivatives of orders 0..4 [rad/s^k].
        """
        raise NotImplementedError

    def __call__(self, t: float) -> Reference:
        P, Y = self.derivatives(float(t))
        return Reference(
            p=P[0].copy(),
            v=P[1].copy(),
            a=P[2].copy(),
            j=P[3].copy(),
            s=P[4].copy(),
            psi=float(Y[0]),
            psi_dot=float(Y[1]),
            psi_ddot=float(Y[2]),
        )

    def breakpoints(self) -> tuple[float, ...]:
        """Times [s] where derivatives may be discontinuous (empty if smooth)."""
        return ()


@dataclass(frozen=True)
class Figure8(ReferenceTrajectory):
    """Figure-8 of Sec. 4.4: ``p_d = [A sin(wt), B sin(2wt), altitude_ned]``, ``w = 2 pi / T``.

    ``psi_d = psi_amp cos(w t)``. Defaults are the thesis's A = 1.5 m, B = 0.75 m,
    T = 10 s, altitude 1 m (NED z = -1), psi_amp = 3 pi / 4 rad.
    """

    A: float = 1.5
    B: float = 0.75
    T: float = 10.0
    altitude_ned: float = -1.0
    psi_amp: float = 3 * math.pi / 4

    def __post_init__(self) -> None:
        positive("T", self.T, error=ConfigError)
        for name in ("A", "B", "altitude_ned", "psi_amp"):
            if not math.isfinite(float(getattr(self, name))):
                raise ConfigError(f"{name}: expected a finite number, got {getattr(self, name)!r}")

    def derivatives(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        w = 2 * math.pi / self.T
        P = np.zeros((_N_DERIV, 3))
        P[:, 0] = _sin_derivatives(self.A, w, t)
        P[:, 1] = _sin_derivatives(self.B, 2 * w, t)
        P[0, 2] = self.altitude_ned
        Y = _sin_derivatives(self.psi_amp, w, t, phase=math.pi / 2)  # cos = sin(. + pi/2)
        return P, Y


class Hover(ReferenceTrajectory):
    """Constant set-point ``p_ned`` [m] and yaw ``psi`` [rad]; all derivatives zero."""

    def __init__(self, p_ned=(0.0, 0.0, -1.0), psi: float = 0.0) -> None:
        self.p_ned = vector("p_ned", p_ned, 3, error=ConfigError)
        self.psi = float(psi)
        if not math.isfinite(self.psi):
            raise ConfigError(f"psi: expected a finite number, got {psi!r}")

    def derivatives(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        P = np.zeros((_N_DERIV, 3))
        P[0] = self.p_ned
        Y = np.zeros(_N_DERIV)
        Y[0] = self.psi
        return P, Y


@dataclass(frozen=True)
class _Segment:
    """One row of Table 4.4: [t_start, t_end) and how p_d, psi_d are formed there."""

    t_start: float
    kind: str  # "hold" | "lower" | "transfer"
    p_a: np.ndarray
    psi_a: float
    p_b: np.ndarray = field(default_factory=lambda: np.zeros(3))
    psi_b: float = 0.0
    t0: float = 0.0  # start of the lowering h(t - t0)
    label: str = ""


class PickAndPlaceReference(ReferenceTrajectory):
    """The pick-and-place plan of Table 4.4.

    Rows (t [s], p_d, psi_d)::

        0   p1             psi1        (set-point; the vehicle starts at p(0) = [-2, 2, 0])
        20  p1             psi1        arm extending
        27  p1 + h(t-27)   psi1        arm extended, lowering; grasp at 29 s
        32  p1             psi1        retracting
        40  p1 + (p2-p1) sigma(t)   psi1 + (psi2-psi1) sigma(t),  sigma = 1/(1+exp(-(t-45)))
        60  p2             psi2        extending
        67  p2 + h(t-67)   psi2        extended, lowering; release at 70 s
        73  p2             psi2        retracting
        80  p_final        psi_final   ([0, 0, 0], 0 as printed)

    with ``h(t0) = [0, 0, a sin(pi t0 / d)]`` on [0, d), zero after, a = 0.1 m,
    d = 5 s (NED z down: the vehicle descends by up to 0.1 m and comes back).

    Args:
        p1_ned, psi1, p2_ned, psi2: desired poses at tables 1 and 2 (Sec. 4.4).
        p_final_ned, psi_final: the last row (Table 4.4 prints [0, 0, 0], 0).
        lowering_amplitude: a of h [m]; lowering_duration: d of h [s].
        sigmoid_center: the 45 s of the transfer; sigmoid_rate: its 1/s.
        normalize_sigmoid: if True (default), the transfer uses
            ``(sigma(t) - sigma(40)) / (sigma(60) - sigma(40))`` so that p_d is
            continuous at 40 s and 60 s (the literal sigmoid jumps by 0.67 % of
            |p2 - p1| = 3.3 cm at 40 s). False gives Table 4.4 literally.
        times: the 11 row start times of Table 4.4.
    """

    def __init__(
        self,
        p1_ned=P_D1_NED,
        psi1: float = PSI_D1,
        p2_ned=P_D2_NED,
        psi2: float = PSI_D2,
        p_final_ned=(0.0, 0.0, 0.0),
        psi_final: float = 0.0,
        lowering_amplitude: float = LOWERING_AMPLITUDE_M,
        lowering_duration: float = LOWERING_DURATION_S,
        sigmoid_center: float = 45.0,
        sigmoid_rate: float = 1.0,
        normalize_sigmoid: bool = True,
        times=TABLE_4_4_TIMES,
    ) -> None:
        self.p1 = vector("p1_ned", p1_ned, 3, error=ConfigError)
        self.p2 = vector("p2_ned", p2_ned, 3, error=ConfigError)
        self.p_final = vector("p_final_ned", p_final_ned, 3, error=ConfigError)
        self.psi1, self.psi2, self.psi_final = float(psi1), float(psi2), float(psi_final)
        for name, val in (("psi1", psi1), ("psi2", psi2), ("psi_final", psi_final)):
            if not math.isfinite(float(val)):
                raise ConfigError(f"{name}: expected a finite number, got {val!r}")
        if not math.isfinite(float(lowering_amplitude)):
            raise ConfigError(
                f"lowering_amplitude: expected a finite number, got {lowering_amplitude!r}"
            )
        self.lowering_amplitude = float(lowering_amplitude)
        self.lowering_duration = positive("lowering_duration", lowering_duration, error=ConfigError)
        self.sigmoid_center = float(sigmoid_center)
        self.sigmoid_rate = positive("sigmoid_rate", sigmoid_rate, error=ConfigError)
        self.normalize_sigmoid = bool(normalize_sigmoid)
        tt = tuple(float(x) for x in times)
        if len(tt) != 11 or any(b <= a for a, b in zip(tt, tt[1:], strict=False)):
            raise ConfigError(f"times: expected 11 strictly increasing row times, got {times!r}")
        if not all(math.isfinite(x) for x in tt):
            raise ConfigError(f"times: expected finite values, got {times!r}")
        self.times = tt
        t = tt
        p1, p2, s1, s2 = self.p1, self.p2, self.psi1, self.psi2
        self._segments = (
            _Segment(t[0], "hold", p1, s1, label="home, go to table 1"),
            _Segment(t[1], "hold", p1, s1, label="extending"),
            _Segment(t[2], "lower", p1, s1, t0=t[2], label="extended, lowering"),
            _Segment(t[3], "lower", p1, s1, t0=t[2], label="extended, cube grasped"),
            _Segment(t[4], "hold", p1, s1, label="retracting"),
            _Segment(t[5], "transfer", p1, s1, p2, s2, label="home, transfer to table 2"),
            _Segment(t[6], "hold", p2, s2, label="extending"),
            _Segment(t[7], "lower", p2, s2, t0=t[7], label="extended, lowering"),
            _Segment(t[8], "lower", p2, s2, t0=t[7], label="extended, cube released"),
            _Segment(t[9], "hold", p2, s2, label="retracting"),
            _Segment(t[10], "hold", self.p_final, self.psi_final, label="home, final set-point"),
        )
        # transfer window [t5, t6): used to normalise the sigmoid
        self._sig_lo = sigmoid_derivatives(t[5], self.sigmoid_center, self.sigmoid_rate)[0]
        self._sig_hi = sigmoid_derivatives(t[6], self.sigmoid_center, self.sigmoid_rate)[0]

    def breakpoints(self) -> tuple[float, ...]:
        return self.times[1:]

    def segment_index(self, t: float) -> int:
        """Index (0..10) of the Table 4.4 row active at t (rows are [t_k, t_{k+1}))."""
        i = 0
        for k, seg in enumerate(self._segments):
            if t >= seg.t_start:
                i = k
        return i

    def phase(self, t: float) -> str:
        """Human-readable label of the Table 4.4 row active at t."""
        return self._segments[self.segment_index(t)].label

    def lowering(self, t0: float) -> np.ndarray:
        """h(t0) and its derivatives, (5, 3) NED [m/s^k].

        ``h = [0, 0, a sin(pi t0 / d)]`` for 0 <= t0 < d and zero outside: one
        half-sine down and back up. Table 4.4 keeps ``p2 + h(t - 67)`` until 73 s,
        i.e. 6 s > d = 5 s; the literal sine would lift the vehicle 5.9 cm above
        p2 over [72, 73) s and then step down, so h ends at t0 = d
        (docs/errata/scenarios.md).
        """
        H = np.zeros((_N_DERIV, 3))
        if 0.0 <= t0 < self.lowering_duration:
            H[:, 2] = _sin_derivatives(
                self.lowering_amplitude, math.pi / self.lowering_duration, t0
            )
        return H

    def transfer_weight(self, t: float) -> np.ndarray:
        """The transfer weight of the 40 s row (sigmoid, maybe normalised), orders 0..4."""
        sig = sigmoid_derivatives(t, self.sigmoid_center, self.sigmoid_rate)
        if self.normalize_sigmoid:
            sig = sig.copy()
            sig[0] -= self._sig_lo
            sig /= self._sig_hi - self._sig_lo
        return sig

    def derivatives(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        seg = self._segments[self.segment_index(t)]
        P = np.zeros((_N_DERIV, 3))
        Y = np.zeros(_N_DERIV)
        P[0] = seg.p_a
        Y[0] = seg.psi_a
        if seg.kind == "lower":
            P += self.lowering(t - seg.t0)
        elif seg.kind == "transfer":
            w = self.transfer_weight(t)
            P += np.outer(w, seg.p_b - seg.p_a)
            Y += w * (seg.psi_b - seg.psi_a)
        return P, Y
