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
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from functools import partial

import numpy as np

from sim.references.vehicle import TABLE_4_4_TIMES
from uam_pin.checks import joint_limits, vector
from uam_pin.errors import ConfigError

__all__ = [
    "ArmReference",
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
]

#: Home (retracted) configuration of Sec. 4.4 [rad].
THESIS_ALPHA_HOME = np.array([-math.pi / 4, 3 * math.pi / 4])
#: Fixed-arm scenario of Sec. 4.4 [rad].
THESIS_ALPHA_FIXED = np.zeros(2)

ArmRefTuple = tuple[np.ndarray, np.ndarray, np.ndarray]


#: ``_vec(name, value, n=None)``: joint values as a finite (n,) array (a number: n equal).
_vec = partial(vector, error=ConfigError, scalar=True)


class ArmReference:
    """Base class: ``aref(t)`` returns (alpha_d, alpha_d_dot, alpha_d_ddot), each (n_arm,)."""

    n_arm: int = 0

    def __call__(self, t: float) -> ArmRefTuple:
        raise NotImplementedError


class FixedArm(ArmReference):
    """Constant joint reference ``alpha`` [rad]."""

    def __init__(self, alpha) -> None:
        self.alpha = _vec("alpha", alpha)
        self.n_arm = self.alpha.shape[0]

    def __call__(self, t: float) -> ArmRefTuple:
        z = np.zeros(self.n_arm)
        return self.alpha.copy(), z, z.copy()


class SinusoidArm(ArmReference):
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

    def __call__(self, t: float) -> ArmRefTuple:
        arg = self.omega * t + self.phase
        s, c = np.sin(arg), np.cos(arg)
        alpha = self.center + self.amplitude * s + self.rate * t
        alpha_dot = self.amplitude * self.omega * c + self.rate
        alpha_ddot = -self.amplitude * self.omega**2 * s
        return alpha, alpha_dot, alpha_ddot


def _quintic(tau: float) -> tuple[float, float, float]:
    """Minimum-jerk s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 and ds/dtau, d2s/dtau2."""
    s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    ds = 30.0 * tau**2 * (1.0 - tau) ** 2
    dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
    return s, ds, dds


class QuinticMove(ArmReference):
    """Rest-to-rest move from ``alpha_from`` to ``alpha_to`` over [t_start, t_start + duration].

    Holds ``alpha_from`` before and ``alpha_to`` after; position, velocity and
    acceleration are continuous everywhere (quintic smoothstep).
    """

    def __init__(self, alpha_from, alpha_to, t_start: float, duration: float) -> None:
        self.alpha_from = _vec("alpha_from", alpha_from)
        self.alpha_to = _vec("alpha_to", alpha_to, self.alpha_from.shape[0])
        self.t_start = float(t_start)
        self.duration = float(duration)
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise ConfigError(f"duration: expected a positive number of seconds, got {duration!r}")
        self.n_arm = self.alpha_from.shape[0]

    def __call__(self, t: float) -> ArmRefTuple:
        tau = min(max((t - self.t_start) / self.duration, 0.0), 1.0)
        s, ds, dds = _quintic(tau)
        delta = self.alpha_to - self.alpha_from
        return (
            self.alpha_from + s * delta,
            delta * ds / self.duration,
            delta * dds / self.duration**2,
        )


class ArmSchedule(ArmReference):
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

    def _interval(self, t: float) -> int:
        k = 0
        for i, m in enumerate(self._moves):
            if t >= m.t_start:
                k = 2 * i + 1
            if t >= m.t_start + m.duration:
                k = 2 * i + 2
        return k

    def __call__(self, t: float) -> ArmRefTuple:
        k = self._interval(t)
        if k == 0:
            return FixedArm(self.alpha0)(t)
        return self._moves[(k - 1) // 2](t)

    def phase(self, t: float) -> str:
        """Name of the interval active at t (requires ``labels``)."""
        k = self._interval(t)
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
