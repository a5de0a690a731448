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

The three are written once, as the compiled per-vehicle function :func:`reference_at`
on a parameter row (``params()``; its columns are the ``P_*`` constants: the kind in
``P_KIND``, then the kind's own columns), and :func:`reference_rows` runs it over a
batch into the engine's ``REF`` rows (``uam_pin.types.REF_*``), so one batch holds K
different references. The classes are the single-vehicle view (``ref(t)``,
``ref.derivatives(t)``) over the same function. A reference written as a plain
Python callable, or a subclass that redefines ``derivatives`` or ``__call__``, runs
in Python, vehicle by vehicle (its ``batch_kernel()`` is None).

The derivative row that :func:`reference_at` writes (``DERIV_SIZE`` = 20 columns):
position orders 0..4, three columns each (the layout of ``REF_P`` .. ``REF_S``), then
yaw orders 0..4; a ``REF`` row (18 columns) takes yaw orders 0..2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from uam_pin.checks import positive, vector
from uam_pin.errors import ConfigError
from uam_pin.jit import njit
from uam_pin.types import Reference

__all__ = [
    "ReferenceTrajectory",
    "KernelReference",
    "Figure8",
    "Hover",
    "PickAndPlaceReference",
    "sigmoid_derivatives",
    "sigmoid_orders",
    "reference_at",
    "reference_rows",
    "TABLE_4_4_TIMES",
    "P_D1_NED",
    "PSI_D1",
    "P_D2_NED",
    "PSI_D2",
    "LOWERING_AMPLITUDE_M",
    "LOWERING_DURATION_S",
    "KIND_HOVER",
    "KIND_FIGURE8",
    "KIND_PICK_AND_PLACE",
    "P_KIND",
    "P_SIZE",
    "DERIV_SIZE",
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
_ORDERS = np.arange(_N_DERIV)
#: Columns of the derivative row of :func:`reference_at`.
DERIV_SIZE = 20
_YAW = 15  # the first yaw column of a derivative row (= REF_PSI)

# ------------------------------------------------------------------ parameter rows
#: The kinds of reference row (column ``P_KIND``).
KIND_HOVER, KIND_FIGURE8, KIND_PICK_AND_PLACE = 0.0, 1.0, 2.0
P_KIND = 0
#: Hover: the set-point p (3) [m] NED and yaw [rad].
P_HOVER_P, P_HOVER_PSI = 1, 4
#: Figure-8: w = 2 pi / T and 2 w [rad/s], the altitude [m] NED, then for x (A, w),
#: y (B, 2 w) and yaw (psi_amp, w) the amplitudes ``amp omega^k`` of orders 0..4.
P_F8_W, P_F8_W2, P_F8_ALT, P_F8_CX, P_F8_CY, P_F8_CPSI = 1, 2, 3, 4, 9, 14
#: Pick and place: the 11 row times [s]; p1, psi1, p2, psi2, p_final, psi_final; the
#: lowering (w = pi / d, d [s], ``a w^k`` for k = 0..4); the sigmoid (centre [s], rate
#: [1/s], ``rate^k`` for k = 0..4, normalize 1/0, sigma at the transfer's start and end).
P_PP_TIMES, P_PP_P1, P_PP_PSI1, P_PP_P2, P_PP_PSI2, P_PP_PF, P_PP_PSIF = 1, 12, 15, 16, 19, 20, 23
P_PP_LOW_W, P_PP_LOW_D, P_PP_LOW_C = 24, 25, 26
P_PP_SIG_C, P_PP_SIG_RATE, P_PP_SIG_RK = 31, 32, 33
P_PP_SIG_NORM, P_PP_SIG_LO, P_PP_SIG_HI = 38, 39, 40
#: Columns of a reference parameter row (the widest kind; narrower kinds leave zeros).
P_SIZE = 41


# ------------------------------------------------------------------ kernels
@njit(cache=True)
def _add_sin_orders(prm, c, w, t, phase, out, o, step, n):
    """out[o + step k] += d^k/dt^k [amp sin(w t + phase)] for k < n, where
    ``prm[c + k] = amp w^k``: the derivative is ``amp w^k sin(w t + phase + k pi/2)``."""
    x = w * t + phase
    for k in range(n):
        i = o + step * k
        out[i] = out[i] + prm[c + k] * math.sin(x + (k * math.pi) / 2.0)


@njit(cache=True)
def sigmoid_orders(t, center, rate):
    """sigma = 1 / (1 + exp(-x)), x = rate (t - center), and its derivatives with respect
    to x, orders 0..4, as a 5-tuple (a derivative of order k in t carries rate^k)."""
    x = rate * (t - center)
    # numerically stable logistic
    s = 1.0 / (1.0 + math.exp(-x)) if x >= 0 else math.exp(x) / (1.0 + math.exp(x))
    d1 = s * (1.0 - s)
    d2 = d1 * (1.0 - 2.0 * s)
    d3 = d2 * (1.0 - 2.0 * s) - 2.0 * d1 * d1
    d4 = d3 * (1.0 - 2.0 * s) - 6.0 * d1 * d2
    return s, d1, d2, d3, d4


@njit(cache=True)
def _segment(t, prm):
    """The Table 4.4 row (0..10) active at t: rows are [t_i, t_{i+1})."""
    i = 0
    for k in range(11):
        if t >= prm[P_PP_TIMES + k]:
            i = k
    return i


@njit(cache=True)
def _pick_and_place(t, prm, out, n_yaw):
    """Table 4.4 into a zeroed derivative row (``PickAndPlaceReference``)."""
    i = _segment(t, prm)
    if i <= 5:
        pa, psi_a = P_PP_P1, prm[P_PP_PSI1]
    elif i <= 9:
        pa, psi_a = P_PP_P2, prm[P_PP_PSI2]
    else:
        pa, psi_a = P_PP_PF, prm[P_PP_PSIF]
    for j in range(3):
        out[j] = prm[pa + j]
    out[_YAW] = psi_a
    if i == 2 or i == 3 or i == 7 or i == 8:  # p_a + h(t - t0) on [0, d)
        t0 = t - prm[P_PP_TIMES + 2] if i <= 3 else t - prm[P_PP_TIMES + 7]
        if 0.0 <= t0 < prm[P_PP_LOW_D]:
            _add_sin_orders(prm, P_PP_LOW_C, prm[P_PP_LOW_W], t0, 0.0, out, 2, 3, _N_DERIV)
    elif i == 5:  # p1 + w(t) (p2 - p1), psi1 + w(t) (psi2 - psi1): the sigmoid transfer
        s0, s1, s2, s3, s4 = sigmoid_orders(t, prm[P_PP_SIG_C], prm[P_PP_SIG_RATE])
        r = P_PP_SIG_RK
        w0, w1, w2 = s0 * prm[r], s1 * prm[r + 1], s2 * prm[r + 2]
        w3, w4 = s3 * prm[r + 3], s4 * prm[r + 4]
        if prm[P_PP_SIG_NORM] != 0.0:  # (sigma - sigma(t5)) / (sigma(t6) - sigma(t5))
            span = prm[P_PP_SIG_HI] - prm[P_PP_SIG_LO]
            w0 = (w0 - prm[P_PP_SIG_LO]) / span
            w1, w2, w3, w4 = w1 / span, w2 / span, w3 / span, w4 / span
        w = (w0, w1, w2, w3, w4)
        d_psi = prm[P_PP_PSI2] - prm[P_PP_PSI1]
        for k in range(_N_DERIV):
            for j in range(3):
                o = 3 * k + j
                out[o] = out[o] + w[k] * (prm[P_PP_P2 + j] - prm[P_PP_P1 + j])
            if k < n_yaw:
                out[_YAW + k] = out[_YAW + k] + w[k] * d_psi


@njit(cache=True)
def reference_at(t, prm, out):
    """The reference of one vehicle at t [s] from its parameter row ``prm`` (``P_*``).

    Writes ``out``: position orders 0..4 [m/s^k] NED in columns 0..14 (three each),
    yaw orders 0, 1, ... [rad/s^k] from column 15, as many as ``out`` has room for
    (3 in a ``REF`` row, 5 in a derivative row of ``DERIV_SIZE`` columns).
    """
    n_yaw = min(_N_DERIV, out.shape[0] - _YAW)
    for i in range(out.shape[0]):
        out[i] = 0.0
    kind = prm[P_KIND]
    if kind == KIND_HOVER:
        for j in range(3):
            out[j] = prm[P_HOVER_P + j]
        out[_YAW] = prm[P_HOVER_PSI]
    elif kind == KIND_FIGURE8:
        w = prm[P_F8_W]
        _add_sin_orders(prm, P_F8_CX, w, t, 0.0, out, 0, 3, _N_DERIV)
        _add_sin_orders(prm, P_F8_CY, prm[P_F8_W2], t, 0.0, out, 1, 3, _N_DERIV)
        out[2] = prm[P_F8_ALT]
        # psi_amp cos(w t) = psi_amp sin(w t + pi / 2)
        _add_sin_orders(prm, P_F8_CPSI, w, t, math.pi / 2, out, _YAW, 1, n_yaw)
    else:
        _pick_and_place(t, prm, out, n_yaw)


@njit(cache=True)
def reference_rows(t, P, REF, active):
    """:func:`reference_at` for every active vehicle: P (K, n_p) -> REF (K, REF_SIZE)."""
    for k in range(P.shape[0]):
        if active[k]:
            reference_at(t, P[k], REF[k])


def sigmoid_derivatives(t: float, center: float = 45.0, rate: float = 1.0) -> np.ndarray:
    """sigma(t) = 1 / (1 + exp(-rate (t - center))) and its derivatives, orders 0..4.

    With s = sigma and derivatives taken in the scaled time rate*t:
    ``s' = s(1-s)``, ``s'' = s'(1-2s)``, ``s''' = s''(1-2s) - 2 s'^2``,
    ``s'''' = s'''(1-2s) - 6 s' s''``; order k carries a factor rate^k
    (:func:`sigmoid_orders`).

    Returns:
        (5,) array ``[sigma, sigma', sigma'', sigma''', sigma'''']``.
    """
    return np.array(sigmoid_orders(float(t), float(center), float(rate))) * rate**_ORDERS


def _amplitudes(amp: float, omega: float) -> np.ndarray:
    """``amp omega^k`` for k = 0..4: the amplitudes of the derivatives of amp sin(omega t)."""
    return amp * omega**_ORDERS


# ------------------------------------------------------------------ the objects
class ReferenceTrajectory:
    """Base class: subclasses implement :meth:`derivatives`.

    ``ref(t)`` packs the result into a :class:`uam_pin.types.Reference`. Such a
    reference runs in Python (``batch_kernel()`` is None); :class:`KernelReference`
    is the base of the compiled ones.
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

    def batch_kernel(self):
        """The batch kernel ``fn(t, P, REF, active)`` of this reference, or None (Python)."""
        return None


class KernelReference(ReferenceTrajectory):
    """A reference whose one implementation is :func:`reference_at` on ``params()``."""

    def _build_params(self) -> np.ndarray:
        raise NotImplementedError

    @cached_property
    def _row(self) -> np.ndarray:
        row = np.zeros(P_SIZE)
        built = np.asarray(self._build_params(), dtype=float)
        row[: built.shape[0]] = built
        row.flags.writeable = False
        return row

    def params(self) -> np.ndarray:
        """The parameter row (P_SIZE,) (module docstring), built once, read-only."""
        return self._row

    def uses_kernel(self) -> bool:
        """False for a subclass that redefines ``derivatives`` or ``__call__`` in Python."""
        cls = type(self)
        return (cls.derivatives is KernelReference.derivatives
                and cls.__call__ is KernelReference.__call__)  # fmt: skip

    def batch_kernel(self):
        return reference_rows if self.uses_kernel() else None

    def derivative_row(self, t: float) -> np.ndarray:
        """The (DERIV_SIZE,) derivative row at t (module docstring)."""
        out = np.empty(DERIV_SIZE)
        reference_at(float(t), self._row, out)
        return out

    def derivatives(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        row = self.derivative_row(t)
        return row[0:_YAW].reshape(_N_DERIV, 3), row[_YAW:DERIV_SIZE]

    def __call__(self, t: float) -> Reference:
        if type(self).derivatives is not KernelReference.derivatives:
            return super().__call__(t)  # a subclass's own derivatives
        row = self.derivative_row(t)
        return Reference(p=row[0:3], v=row[3:6], a=row[6:9], j=row[9:12], s=row[12:15],
                         psi=float(row[15]), psi_dot=float(row[16]),
                         psi_ddot=float(row[17]))  # fmt: skip


@dataclass(frozen=True)
class Figure8(KernelReference):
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

    def _build_params(self) -> np.ndarray:
        w = 2 * math.pi / self.T
        row = np.zeros(P_F8_CPSI + _N_DERIV)
        row[P_KIND] = KIND_FIGURE8
        row[P_F8_W], row[P_F8_W2], row[P_F8_ALT] = w, 2 * w, self.altitude_ned
        row[P_F8_CX : P_F8_CX + _N_DERIV] = _amplitudes(self.A, w)
        row[P_F8_CY : P_F8_CY + _N_DERIV] = _amplitudes(self.B, 2 * w)
        row[P_F8_CPSI : P_F8_CPSI + _N_DERIV] = _amplitudes(self.psi_amp, w)
        return row


class Hover(KernelReference):
    """Constant set-point ``p_ned`` [m] and yaw ``psi`` [rad]; all derivatives zero."""

    def __init__(self, p_ned=(0.0, 0.0, -1.0), psi: float = 0.0) -> None:
        self.p_ned = vector("p_ned", p_ned, 3, error=ConfigError)
        self.psi = float(psi)
        if not math.isfinite(self.psi):
            raise ConfigError(f"psi: expected a finite number, got {psi!r}")

    def _build_params(self) -> np.ndarray:
        row = np.zeros(P_HOVER_PSI + 1)
        row[P_KIND] = KIND_HOVER
        row[P_HOVER_P : P_HOVER_P + 3] = self.p_ned
        row[P_HOVER_PSI] = self.psi
        return row


_LABELS = (
    "home, go to table 1",
    "extending",
    "extended, lowering",
    "extended, cube grasped",
    "retracting",
    "home, transfer to table 2",
    "extending",
    "extended, lowering",
    "extended, cube released",
    "retracting",
    "home, final set-point",
)


class PickAndPlaceReference(KernelReference):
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
        # the transfer window [t5, t6): used to normalise the sigmoid
        self._sig_lo = sigmoid_derivatives(tt[5], self.sigmoid_center, self.sigmoid_rate)[0]
        self._sig_hi = sigmoid_derivatives(tt[6], self.sigmoid_center, self.sigmoid_rate)[0]

    def _build_params(self) -> np.ndarray:
        row = np.zeros(P_SIZE)
        row[P_KIND] = KIND_PICK_AND_PLACE
        row[P_PP_TIMES : P_PP_TIMES + 11] = self.times
        row[P_PP_P1 : P_PP_P1 + 3], row[P_PP_PSI1] = self.p1, self.psi1
        row[P_PP_P2 : P_PP_P2 + 3], row[P_PP_PSI2] = self.p2, self.psi2
        row[P_PP_PF : P_PP_PF + 3], row[P_PP_PSIF] = self.p_final, self.psi_final
        w = math.pi / self.lowering_duration
        row[P_PP_LOW_W], row[P_PP_LOW_D] = w, self.lowering_duration
        row[P_PP_LOW_C : P_PP_LOW_C + _N_DERIV] = _amplitudes(self.lowering_amplitude, w)
        row[P_PP_SIG_C], row[P_PP_SIG_RATE] = self.sigmoid_center, self.sigmoid_rate
        row[P_PP_SIG_RK : P_PP_SIG_RK + _N_DERIV] = self.sigmoid_rate**_ORDERS
        row[P_PP_SIG_NORM] = 1.0 if self.normalize_sigmoid else 0.0
        row[P_PP_SIG_LO], row[P_PP_SIG_HI] = self._sig_lo, self._sig_hi
        return row

    def breakpoints(self) -> tuple[float, ...]:
        return self.times[1:]

    def segment_index(self, t: float) -> int:
        """Index (0..10) of the Table 4.4 row active at t (rows are [t_k, t_{k+1}))."""
        return int(_segment(float(t), self._row))

    def phase(self, t: float) -> str:
        """Human-readable label of the Table 4.4 row active at t."""
        return _LABELS[self.segment_index(t)]
