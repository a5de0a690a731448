"""Arm joint references ``aref(t) -> (alpha_d, alpha_d_dot, alpha_d_ddot)`` (Sec. 4.4).

The thesis arm (2-DOF, Table 4.2) has four profiles:

- fixed: alpha = 0 (arm hanging straight down, Sec. 4.4 first scenario);
- moving: alpha_1 = pi/3 sin(pi t), alpha_2 = 3 pi/2 t (Sec. 4.4 second scenario);
- home: alpha_h = (-pi/4, 3 pi/4) (Sec. 4.4, the "retracted state");
- pick-and-place: the arm column of Table 4.4 (Home / Extending / Extended /
  Retracting), with quintic (minimum-jerk) moves that start and end at rest.

Any other arm gets per-joint sinusoids inside its limits (:func:`generic_moving_arm`);
which profile a scenario flies, with the arm's mass distribution and the vehicle's
rotor authority taken into account, is chosen in ``sim.scenarios.arm_profiles``.
:func:`check_within_limits` rejects a profile that leaves the limits, naming the
joint and the time.

The profiles (fixed, sinusoid, quintic move, schedule) are written once, as the
compiled per-vehicle function :func:`arm_reference_at` on a parameter row
(``params()``: ``P_ARM_KIND``, ``P_ARM_N`` and the kind's columns), and
:func:`arm_reference_rows` runs it over a batch into the engine's arm reference rows
``[alpha_d, alpha_d_dot, alpha_d_ddot]`` (3 n_arm), so one batch holds K different
arm profiles. The classes are the single-vehicle view (``aref(t)``). An arm reference
written as a plain Python callable runs vehicle by vehicle.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from functools import partial

import numpy as np

from sim.references.vehicle import TABLE_4_4_TIMES
from uam_pin.checks import joint_limits, vector
from uam_pin.errors import ConfigError
from uam_pin.jit import njit

__all__ = [
    "ArmReference",
    "KernelArmReference",
    "FixedArm",
    "SinusoidArm",
    "QuinticMove",
    "ArmSchedule",
    "THESIS_ALPHA_HOME",
    "THESIS_ALPHA_FIXED",
    "thesis_moving_arm",
    "pick_and_place_schedule",
    "check_within_limits",
    "generic_moving_arm",
    "is_thesis_arm",
    "arm_reference_at",
    "arm_reference_rows",
    "quintic",
    "schedule_interval",
    "ARM_KIND_FIXED",
    "ARM_KIND_SINUSOID",
    "ARM_KIND_QUINTIC",
    "ARM_KIND_SCHEDULE",
    "P_ARM_KIND",
    "P_ARM_N",
]

#: Home (retracted) configuration of Sec. 4.4 [rad].
THESIS_ALPHA_HOME = np.array([-math.pi / 4, 3 * math.pi / 4])
#: Fixed-arm scenario of Sec. 4.4 [rad].
THESIS_ALPHA_FIXED = np.zeros(2)

ArmRefTuple = tuple[np.ndarray, np.ndarray, np.ndarray]


#: ``_vec(name, value, n=None)``: joint values as a finite (n,) array (a number: n equal).
_vec = partial(vector, error=ConfigError, scalar=True)

# ------------------------------------------------------------------ parameter rows
#: The kinds of arm reference row (column ``P_ARM_KIND``); ``P_ARM_N``: the joints n.
ARM_KIND_FIXED, ARM_KIND_SINUSOID, ARM_KIND_QUINTIC, ARM_KIND_SCHEDULE = 0.0, 1.0, 2.0, 3.0
P_ARM_KIND, P_ARM_N = 0, 1
#: The kind's own columns start here: fixed: alpha (n); sinusoid: center, amplitude,
#: omega, phase, rate (n each); quintic: one move block; schedule: alpha0 (n), the
#: number of moves, then one move block each. A move block: t_start [s], duration [s],
#: duration^2, alpha_from (n), alpha_to (n).
_P_BODY = 2
_MOVE_FROM = 3  # alpha_from in a move block (after t_start, duration, duration^2)


def _move_block_size(n: int) -> int:
    return _MOVE_FROM + 2 * n


# ------------------------------------------------------------------ kernels
@njit(cache=True)
def quintic(tau):
    """Minimum-jerk s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 and ds/dtau, d2s/dtau2."""
    t2 = tau * tau
    s = t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2)
    ds = 30.0 * t2 * ((1.0 - tau) * (1.0 - tau))
    dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
    return s, ds, dds


@njit(cache=True)
def _move(t, prm, o, n, out):
    """The quintic move of the block at ``prm[o]`` (``QuinticMove``) into out (3 n)."""
    d = prm[o + 1]
    tau = (t - prm[o]) / d
    if 0.0 > tau:
        tau = 0.0
    if 1.0 < tau:
        tau = 1.0
    s, ds, dds = quintic(tau)
    a, b = o + _MOVE_FROM, o + _MOVE_FROM + n
    for i in range(n):
        delta = prm[b + i] - prm[a + i]
        out[i] = prm[a + i] + s * delta
        out[n + i] = delta * ds / d
        out[2 * n + i] = delta * dds / prm[o + 2]


@njit(cache=True)
def _hold(prm, o, n, out):
    for i in range(n):
        out[i] = prm[o + i]
        out[n + i] = 0.0
        out[2 * n + i] = 0.0


@njit(cache=True)
def schedule_interval(t, prm):
    """The interval of a schedule row at t: 0 before the first move, 2 i + 1 during
    move i, 2 i + 2 after it (until the next one)."""
    n = int(prm[P_ARM_N])
    o = _P_BODY + n
    size = _MOVE_FROM + 2 * n
    k = 0
    for i in range(int(prm[o])):
        b = o + 1 + i * size
        if t >= prm[b]:
            k = 2 * i + 1
        if t >= prm[b] + prm[b + 1]:
            k = 2 * i + 2
    return k


@njit(cache=True)
def arm_reference_at(t, prm, out):
    """The arm reference of one vehicle at t [s] from its parameter row ``prm``.

    Writes ``out`` (3 n): alpha_d (n) [rad], alpha_d_dot (n) [rad/s], alpha_d_ddot (n)
    [rad/s^2], n = ``prm[P_ARM_N]``.
    """
    n = int(prm[P_ARM_N])
    kind = prm[P_ARM_KIND]
    o = _P_BODY
    if kind == ARM_KIND_FIXED:
        _hold(prm, o, n, out)
    elif kind == ARM_KIND_SINUSOID:
        for i in range(n):
            c, amp, w = prm[o + i], prm[o + n + i], prm[o + 2 * n + i]
            phase, rate = prm[o + 3 * n + i], prm[o + 4 * n + i]
            x = w * t + phase
            s, co = math.sin(x), math.cos(x)
            out[i] = c + amp * s + rate * t
            out[n + i] = amp * w * co + rate
            out[2 * n + i] = -amp * (w * w) * s
    elif kind == ARM_KIND_QUINTIC:
        _move(t, prm, o, n, out)
    else:  # schedule: alpha0, then the moves; after a move its end pose is held
        k = schedule_interval(t, prm)
        if k == 0:
            _hold(prm, o, n, out)
        else:
            _move(t, prm, o + n + 1 + ((k - 1) // 2) * (_MOVE_FROM + 2 * n), n, out)


@njit(cache=True)
def arm_reference_rows(t, P, AREF, active):
    """:func:`arm_reference_at` for every active vehicle: P (K, n_p) -> AREF (K, 3 n)."""
    for k in range(P.shape[0]):
        if active[k]:
            arm_reference_at(t, P[k], AREF[k])


# ------------------------------------------------------------------ the objects
class ArmReference:
    """Base class: ``aref(t)`` returns (alpha_d, alpha_d_dot, alpha_d_ddot), each (n_arm,).

    A subclass written in Python runs vehicle by vehicle (``batch_kernel()`` is None);
    :class:`KernelArmReference` is the base of the compiled ones.
    """

    n_arm: int = 0

    def __call__(self, t: float) -> ArmRefTuple:
        raise NotImplementedError

    def batch_kernel(self):
        """The batch kernel ``fn(t, P, AREF, active)`` of this reference, or None."""
        return None


class KernelArmReference(ArmReference):
    """An arm reference whose one implementation is :func:`arm_reference_at` on
    ``params()`` (the row is built once, at the first use, and read-only)."""

    _row_cache: np.ndarray | None = None

    def _build_params(self) -> np.ndarray:
        raise NotImplementedError

    def params(self) -> np.ndarray:
        """The parameter row: kind, n, the kind's columns (module constants ``P_ARM_*``)."""
        if self._row_cache is None:
            row = np.asarray(self._build_params(), dtype=float)
            row.flags.writeable = False
            self._row_cache = row
        return self._row_cache

    def uses_kernel(self) -> bool:
        """False for a subclass that redefines ``__call__`` in Python."""
        return type(self).__call__ is KernelArmReference.__call__

    def batch_kernel(self):
        return arm_reference_rows if self.uses_kernel() else None

    def __call__(self, t: float) -> ArmRefTuple:
        n = self.n_arm
        out = np.empty(3 * n)
        arm_reference_at(float(t), self.params(), out)
        return out[0:n], out[n : 2 * n], out[2 * n : 3 * n]

    def _head(self, kind: float, size: int) -> np.ndarray:
        row = np.zeros(_P_BODY + size)
        row[P_ARM_KIND], row[P_ARM_N] = kind, self.n_arm
        return row


class FixedArm(KernelArmReference):
    """Constant joint reference ``alpha`` [rad]."""

    def __init__(self, alpha) -> None:
        self.alpha = _vec("alpha", alpha)
        self.n_arm = self.alpha.shape[0]

    def _build_params(self) -> np.ndarray:
        row = self._head(ARM_KIND_FIXED, self.n_arm)
        row[_P_BODY:] = self.alpha
        return row


class SinusoidArm(KernelArmReference):
    """Per joint ``alpha_i = c_i + A_i sin(w_i t + phi_i) + r_i t`` [rad].

    Args:
        center, amplitude, omega, phase, rate: (n_arm,) each; omega [rad/s],
            rate [rad/s] (a constant spin, e.g. alpha_2 = 3 pi/2 t of Sec. 4.4).
    """

    def __init__(self, center, amplitude, omega, phase=None, rate=None) -> None:
        self.center = _vec("center", center)
        n = self.center.shape[0]
        self.amplitude = _vec("amplitude", amplitude, n)
        self.omega = _vec("omega", omega, n)
        self.phase = np.zeros(n) if phase is None else _vec("phase", phase, n)
        self.rate = np.zeros(n) if rate is None else _vec("rate", rate, n)
        self.n_arm = n

    def _build_params(self) -> np.ndarray:
        n = self.n_arm
        row = self._head(ARM_KIND_SINUSOID, 5 * n)
        for i, x in enumerate((self.center, self.amplitude, self.omega, self.phase, self.rate)):
            row[_P_BODY + i * n : _P_BODY + (i + 1) * n] = x
        return row


class QuinticMove(KernelArmReference):
    """Rest-to-rest move from ``alpha_from`` to ``alpha_to`` over [t_start, t_start + duration].

    Holds ``alpha_from`` before and ``alpha_to`` after; position, velocity and
    acceleration are continuous everywhere (quintic smoothstep, :func:`quintic`).
    """

    def __init__(self, alpha_from, alpha_to, t_start: float, duration: float) -> None:
        self.alpha_from = _vec("alpha_from", alpha_from)
        self.alpha_to = _vec("alpha_to", alpha_to, self.alpha_from.shape[0])
        self.t_start = float(t_start)
        self.duration = float(duration)
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise ConfigError(f"duration: expected a positive number of seconds, got {duration!r}")
        self.n_arm = self.alpha_from.shape[0]

    def move_block(self) -> np.ndarray:
        """The move block of the parameter rows (module constants)."""
        n = self.n_arm
        block = np.empty(_move_block_size(n))
        block[0:3] = self.t_start, self.duration, self.duration**2
        block[_MOVE_FROM : _MOVE_FROM + n] = self.alpha_from
        block[_MOVE_FROM + n :] = self.alpha_to
        return block

    def _build_params(self) -> np.ndarray:
        row = self._head(ARM_KIND_QUINTIC, _move_block_size(self.n_arm))
        row[_P_BODY:] = self.move_block()
        return row


class ArmSchedule(KernelArmReference):
    """Piecewise arm plan: start at ``alpha0``, then rest-to-rest quintic moves.

    Args:
        alpha0: (n_arm,) initial pose [rad].
        moves: sequence of (t_start [s], duration [s], alpha_target (n_arm,)),
            non-overlapping and in time order.
        labels: optional phase name per interval (len(moves) * 2 + 1 entries:
            hold, move, hold, move, ...), used by :meth:`phase`.
    """

    def __init__(self, alpha0, moves: Sequence, labels: Sequence[str] | None = None) -> None:
        self.alpha0 = _vec("alpha0", alpha0)
        self.n_arm = self.alpha0.shape[0]
        self._moves: list[QuinticMove] = []
        prev = self.alpha0
        t_prev_end = -math.inf
        for k, (t_start, duration, target) in enumerate(moves):
            if float(t_start) < t_prev_end:
                raise ConfigError(
                    f"moves[{k}]: starts at {t_start} s before the previous move ends"
                )
            move = QuinticMove(
                prev, _vec(f"moves[{k}] target", target, self.n_arm), t_start, duration
            )
            self._moves.append(move)
            prev = move.alpha_to
            t_prev_end = move.t_start + move.duration
        self.labels = tuple(labels) if labels is not None else None
        if self.labels is not None and len(self.labels) != 2 * len(self._moves) + 1:
            raise ConfigError(
                f"labels: expected {2 * len(self._moves) + 1} entries, got {len(labels)}"
            )

    def _build_params(self) -> np.ndarray:
        n = self.n_arm
        row = self._head(ARM_KIND_SCHEDULE, n + 1 + len(self._moves) * _move_block_size(n))
        row[_P_BODY : _P_BODY + n] = self.alpha0
        row[_P_BODY + n] = len(self._moves)
        o = _P_BODY + n + 1
        for m in self._moves:
            row[o : o + _move_block_size(n)] = m.move_block()
            o += _move_block_size(n)
        return row

    def phase(self, t: float) -> str:
        """Name of the interval active at t (requires ``labels``)."""
        k = int(schedule_interval(float(t), self.params()))
        return self.labels[k] if self.labels is not None else str(k)

    def breakpoints(self) -> tuple[float, ...]:
        """Start and end times [s] of every move."""
        out: list[float] = []
        for m in self._moves:
            out += [m.t_start, m.t_start + m.duration]
        return tuple(out)


def thesis_moving_arm() -> SinusoidArm:
    """alpha_1 = pi/3 sin(pi t), alpha_2 = 3 pi/2 t (Sec. 4.4, moving-arm scenario)."""
    return SinusoidArm(
        center=[0.0, 0.0],
        amplitude=[math.pi / 3, 0.0],
        omega=[math.pi, 0.0],
        rate=[0.0, 3 * math.pi / 2],
    )


def pick_and_place_schedule(
    alpha_home, alpha_extended, times: Sequence[float] | None = None
) -> ArmSchedule:
    """The arm column of Table 4.4 as an :class:`ArmSchedule`.

    Home [0, 20), extending [20, 27), extended [27, 32) (grasp at 29 s),
    retracting [32, 40), home [40, 60), extending [60, 67), extended [67, 73)
    (Table 4.4 prints "Extending" at 67 s; read as "Extended", release at 70 s),
    retracting [73, 80), home from 80 s. Each move is a rest-to-rest quintic over
    the whole interval.

    Args:
        alpha_home, alpha_extended: (n_arm,) poses [rad].
        times: the 11 row times of Table 4.4 (default ``TABLE_4_4_TIMES``).
    """
    t = tuple(TABLE_4_4_TIMES if times is None else times)
    if len(t) != 11:
        raise ConfigError(f"times: expected the 11 row times of Table 4.4, got {len(t)}")
    home = _vec("alpha_home", alpha_home)
    ext = _vec("alpha_extended", alpha_extended, home.shape[0])
    moves = [
        (t[1], t[2] - t[1], ext),  # extending 20 -> 27
        (t[4], t[5] - t[4], home),  # retracting 32 -> 40
        (t[6], t[7] - t[6], ext),  # extending 60 -> 67
        (t[9], t[10] - t[9], home),  # retracting 73 -> 80
    ]
    labels = (
        "home",
        "extending",
        "extended",
        "retracting",
        "home",
        "extending",
        "extended",
        "retracting",
        "home",
    )
    return ArmSchedule(home, moves, labels)


def check_within_limits(
    aref: Callable[[float], ArmRefTuple],
    lower,
    upper,
    t_grid,
    joint_names: Sequence[str] | None = None,
) -> None:
    """Raise if ``aref`` leaves [lower, upper] anywhere on ``t_grid``.

    Args:
        aref: arm reference callable.
        lower, upper: (n_arm,) joint limits [rad].
        t_grid: times [s] to check.
        joint_names: names used in the message (default ``joint i``).

    Raises:
        ConfigError: naming the first joint and time where the profile is out of
            its limits, with the value and the limits.
    """
    lower, upper = joint_limits(lower, upper, error=ConfigError)
    for t in np.asarray(t_grid, dtype=float).reshape(-1):
        alpha = np.asarray(aref(float(t))[0], dtype=float)
        if alpha.shape != lower.shape:
            raise ConfigError(
                f"arm reference returns {alpha.shape[0]} joints, the arm has {lower.shape[0]}"
            )
        bad = np.nonzero((alpha < lower) | (alpha > upper) | ~np.isfinite(alpha))[0]
        if bad.size:
            i = int(bad[0])
            name = joint_names[i] if joint_names is not None else f"joint {i}"
            raise ConfigError(
                f"arm reference leaves the limits of {name} at t = {t:.4g} s: "
                f"alpha = {alpha[i]:.6g} rad, limits [{lower[i]:.6g}, {upper[i]:.6g}] rad; "
                "shorten the run or choose a profile inside the limits"
            )


def generic_moving_arm(
    lower,
    upper,
    center,
    max_amplitude: float = math.pi / 3,
    omega0: float = math.pi / 2,
    margin: float = 0.05,
) -> SinusoidArm:
    """Per-joint sinusoids inside the limits for any arm.

    Joint i oscillates about ``center`` (n_arm,) [rad] (e.g.
    ``sim.kinematics.limits.safe_fixed_pose`` or a hanging pose) with
    amplitude ``min(max_amplitude, distance to the nearer limit - margin)`` and
    frequency ``omega0 (1 + 0.3 i)`` (distinct per joint, so the motion is not
    a single mode), phase ``i pi / 3``.
    """
    lower, upper = joint_limits(lower, upper, error=ConfigError)
    c = _vec("center", center, lower.shape[0])
    room = np.minimum(c - lower, upper - c) - margin
    amp = np.clip(room, 0.0, max_amplitude)
    n = lower.shape[0]
    i = np.arange(n)
    return SinusoidArm(
        center=c, amplitude=amp, omega=omega0 * (1.0 + 0.3 * i), phase=i * math.pi / 3
    )


def is_thesis_arm(uam) -> bool:
    """True if the UAM carries the thesis 2-DOF arm (joints arm_joint1, arm_joint2)."""
    return tuple(getattr(uam, "arm_joint_names", ())) == ("arm_joint1", "arm_joint2")
