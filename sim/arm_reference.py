"""Arm joint references ``aref(t) -> (alpha_d, alpha_d_dot, alpha_d_ddot)`` (Sec. 4.4).

The thesis arm (2-DOF, Table 4.2) has four profiles:

- fixed: alpha = 0 (arm hanging straight down, Sec. 4.4 first scenario);
- moving: alpha_1 = pi/3 sin(pi t), alpha_2 = 3 pi/2 t (Sec. 4.4 second scenario);
- home: alpha_h = (-pi/4, 3 pi/4) (Sec. 4.4, the "retracted state");
- pick-and-place: the arm column of Table 4.4 (Home / Extending / Extended /
  Retracting), with quintic (minimum-jerk) moves that start and end at rest.

Any other arm gets generic profiles built from its joint limits, its mass
distribution and the vehicle's rotor authority (:func:`arm_reference_for`).
:func:`check_within_limits` rejects a profile that leaves the limits, naming the
joint and the time.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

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
    "safe_fixed_pose",
    "generic_moving_arm",
    "is_thesis_arm",
    "arm_reference_for",
    "ARM_REFERENCE_KINDS",
    "ARM_AUTHORITY_FRACTION",
    "hover_authority",
    "reaction_wrench",
    "authority_use",
]

#: Home (retracted) configuration of Sec. 4.4 [rad].
THESIS_ALPHA_HOME = np.array([-math.pi / 4, 3 * math.pi / 4])
#: Fixed-arm scenario of Sec. 4.4 [rad].
THESIS_ALPHA_FIXED = np.zeros(2)
#: The kinds accepted by :func:`arm_reference_for`.
ARM_REFERENCE_KINDS = ("fixed", "moving", "home", "pick-and-place")
#: Share of the hover authority (:func:`authority_use`) a generic arm profile may
#: take (:func:`arm_reference_for`); the rest is left to the disturbance and the
#: tracking. The thesis's own moving-arm profile takes 0.09 of the thesis vehicle's.
ARM_AUTHORITY_FRACTION = 0.1

ArmRefTuple = tuple[np.ndarray, np.ndarray, np.ndarray]


def _limits(lower, upper) -> tuple[np.ndarray, np.ndarray]:
    """Joint limits [rad]: (n,) each, no NaN, lower < upper; +-inf is an unlimited side."""
    lower = np.atleast_1d(np.asarray(lower, dtype=float))
    upper = np.atleast_1d(np.asarray(upper, dtype=float))
    if lower.ndim != 1 or upper.shape != lower.shape:
        raise ConfigError(
            f"joint limits: expected two (n,) arrays, got {lower.shape}, {upper.shape}"
        )
    if np.any(np.isnan(lower)) or np.any(np.isnan(upper)):
        raise ConfigError(f"joint limits: NaN in {lower} .. {upper}")
    bad = np.nonzero(~(upper > lower))[0]
    if bad.size:
        i = int(bad[0])
        raise ConfigError(
            f"joint limits: joint {i} has upper {upper[i]:g} <= lower {lower[i]:g}; a movable "
            "joint needs lower < upper (uam_pin treats URDF limits [0, 0] as unlimited)"
        )
    return lower, upper


def _vec(name: str, value, n: int | None = None) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.ndim != 1 or (n is not None and arr.shape[0] != n):
        raise ConfigError(f"{name}: expected shape ({n},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name}: expected finite values, got {arr}")
    return arr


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
    from sim.references import TABLE_4_4_TIMES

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
    lower, upper = _limits(lower, upper)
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


def safe_fixed_pose(lower, upper, preferred=None, margin: float = 0.1) -> np.ndarray:
    """A pose strictly inside the limits: ``preferred`` (default zeros) clipped to
    [lower + m, upper - m] with m = min(margin, 0.25 (upper - lower)) per joint."""
    lower, upper = _limits(lower, upper)
    m = np.minimum(margin, 0.25 * (upper - lower))
    pref = (
        np.zeros_like(lower) if preferred is None else _vec("preferred", preferred, lower.shape[0])
    )
    return np.clip(pref, lower + m, upper - m)


def generic_moving_arm(
    lower,
    upper,
    center=None,
    max_amplitude: float = math.pi / 3,
    omega0: float = math.pi / 2,
    margin: float = 0.05,
) -> SinusoidArm:
    """Per-joint sinusoids inside the limits for any arm.

    Joint i oscillates about ``center`` (default: :func:`safe_fixed_pose`) with
    amplitude ``min(max_amplitude, distance to the nearer limit - margin)`` and
    frequency ``omega0 (1 + 0.3 i)`` (distinct per joint, so the motion is not
    a single mode), phase ``i pi / 3``.
    """
    lower, upper = _limits(lower, upper)
    c = safe_fixed_pose(lower, upper) if center is None else _vec("center", center, lower.shape[0])
    room = np.minimum(c - lower, upper - c) - margin
    amp = np.clip(room, 0.0, max_amplitude)
    n = lower.shape[0]
    i = np.arange(n)
    return SinusoidArm(
        center=c, amplitude=amp, omega=omega0 * (1.0 + 0.3 * i), phase=i * math.pi / 3
    )


def hover_authority(uam) -> np.ndarray:
    """What the rotors can add from level hover, each input alone: (4,) [N, N m, N m, N m].

    From the allocation of ``sim.actuators.Mixer`` (``f = B^+ [u, tau_frd]``):
    the rotor thrusts of level hover are ``f_h = B^+ [m g, 0, 0, 0]``, rotor i can
    move by ``d_i = min(f_max - f_h,i, f_h,i - f_min)`` either way, and input j
    alone (total thrust, roll, pitch, yaw torque in FRD) can change by
    ``a_j = min_i d_i / |B^+_ij|`` before a rotor saturates. For the thesis
    quadrotor with SO-101 (hover at 58 % thrust): 15.7 N, 2.78, 2.78, 0.251 N m.
    Zeros if the UAM cannot hover.
    """
    from sim.actuators import Mixer
    from uam_pin.model import GRAVITY

    mixer = Mixer(uam.rotors)
    B_pinv = np.linalg.pinv(mixer.B)
    f_h = B_pinv @ np.array([uam.total_mass * GRAVITY, 0.0, 0.0, 0.0])
    d = np.minimum(mixer.f_max - f_h, f_h - mixer.f_min)
    if np.any(d <= 0.0):
        return np.zeros(4)
    col = np.abs(B_pinv)
    return np.array([np.min(d[col[:, j] > 1e-12] / col[col[:, j] > 1e-12, j]) for j in range(4)])


def reaction_wrench(uam, aref: Callable[[float], ArmRefTuple], t_grid) -> np.ndarray:
    """The arm's wrench on the vehicle held level and still at the origin, along ``aref``.

    ``[m d_f, d_tau]`` of eq. 2.50 (``uam_pin.UAM.coupling``) with the vehicle's
    velocity and acceleration zero: the force [N] (NED) and torque [N m] (FRD) the
    rotors must cancel to keep the vehicle still while the arm follows ``aref``.
    It includes the static torque of an arm whose centre of mass is not under the
    body origin (g times the horizontal first moment). From one Pinocchio RNEA per
    time (the base rows, less the UAM's weight).

    Returns:
        (len(t_grid), 6): force NED [N], torque FRD [N m].
    """
    import pinocchio as pin

    from uam_pin.frames import T_FLIP
    from uam_pin.model import GRAVITY

    model = uam.model
    data = model.createData()
    weight = np.array([0.0, 0.0, uam.total_mass * GRAVITY])  # NED
    ts = np.asarray(t_grid, dtype=float).reshape(-1)
    out = np.empty((ts.shape[0], 6))
    v, a = np.zeros(model.nv), np.zeros(model.nv)
    for k, t in enumerate(ts):
        alpha, alpha_dot, alpha_ddot = aref(float(t))
        v[6:], a[6:] = alpha_dot, alpha_ddot
        tau = pin.rnea(model, data, uam.neutral_q(alpha), v, a)
        out[k, 0:3] = -(T_FLIP @ tau[0:3]) - weight  # m d_f, eq. 2.50a with v_dot = 0
        out[k, 3:6] = -(T_FLIP @ tau[3:6])  # d_tau, eq. 2.50b with omega = 0
    return out


def authority_use(uam, aref: Callable[[float], ArmRefTuple], t_grid) -> np.ndarray:
    """Share of the hover authority the arm's reaction takes, per time: (len(t_grid),).

    ``use = ||F|| / a_u + sum_j |tau_j| / a_tau,j`` with (F, tau) the
    :func:`reaction_wrench` and a the :func:`hover_authority` (the whole force
    counted against the thrust margin, conservatively). ``use <= 1`` guarantees
    that the rotors can cancel the reaction from level hover without saturating:
    each rotor moves by at most ``sum_j |w_j| |B^+_ij| <= d_i sum_j |w_j| / a_j``.
    """
    auth = hover_authority(uam)
    w = reaction_wrench(uam, aref, t_grid)
    if np.any(auth <= 0.0):
        return np.full(w.shape[0], np.inf)
    return np.linalg.norm(w[:, 0:3], axis=1) / auth[0] + np.abs(w[:, 3:6]) @ (1.0 / auth[1:])


def _feasible_moving_arm(
    uam, lower, upper, pose, t_end: float = 60.0, dt: float = 0.02
) -> ArmReference:
    """:func:`generic_moving_arm` about ``pose`` with its amplitudes shrunk (x0.8 per try)
    until, over [0, t_end] every dt, the arm stays below the mount plane and clear of
    the airframe and its reaction takes at most ``ARM_AUTHORITY_FRACTION`` of the
    hover authority (:func:`authority_use`); ``FixedArm(pose)`` if no try passes."""
    from sim.home import _moving_mask, airframe_keepout, clearance_margins

    ko, mask = airframe_keepout(uam), _moving_mask(uam)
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


def is_thesis_arm(uam) -> bool:
    """True if the UAM carries the thesis 2-DOF arm (joints arm_joint1, arm_joint2)."""
    return tuple(getattr(uam, "arm_joint_names", ())) == ("arm_joint1", "arm_joint2")


def arm_reference_for(uam, kind: str) -> ArmReference:
    """The arm reference of a scenario for the arm of ``uam``.

    Args:
        uam: a ``uam_pin.UAM`` (uses n_arm, arm_lower, arm_upper, arm_joint_names).
        kind: "fixed" | "moving" | "home" | "pick-and-place".

    For the thesis arm these are the thesis profiles (module docstring), literally.
    For any other arm the profiles must respect the vehicle's actuation:

    - "fixed" is :func:`sim.home.hanging_pose`, the clear pose nearest zero with the
      arm's centre of mass under the body origin, so the arm puts no static torque
      on the vehicle, as the thesis arm at alpha = 0 (hanging straight down) does.
      (The zero pose of SO-101 holds its centre of mass 4 cm ahead: a 0.89 N m
      pitch torque that, with the 0.2 N / 0.2 N m of the "ch4" disturbance, asks
      rotor 1 for 9.9 N of its 9.4 N, and every controller lost yaw.)
    - "moving" is :func:`generic_moving_arm` about that pose, its amplitudes shrunk
      (x0.8 per try) until, over 60 s, the arm stays below the mount plane and
      clear of the airframe AND the reaction wrench on the vehicle held still
      (:func:`reaction_wrench`, Pinocchio RNEA along the profile) takes at most
      ``ARM_AUTHORITY_FRACTION`` = 0.1 of the authority the mixer has left at
      hover (:func:`authority_use`, :func:`hover_authority`). 0.1 is what the
      thesis's own moving-arm profile takes of the thesis vehicle (0.09); the rest
      is left to the disturbance (the "ch4" yaw torque alone takes 0.8 of the yaw
      authority) and to the tracking. If no amplitude passes, the arm is fixed.
    - "home" is the home optimizer's pose (``sim.home``); "pick-and-place" moves
      between the extended pose of ``sim.pick_place`` and a home pose optimised
      so that the joint-space move to the extended pose is clear as well
      (``sim.pick_place.home_pose``).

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
        from sim.pick_place import extended_pose

        return pick_and_place_schedule(THESIS_ALPHA_HOME, extended_pose(uam))

    from sim.home import hanging_pose, home_configuration

    lower, upper = np.asarray(uam.arm_lower, float), np.asarray(uam.arm_upper, float)
    if kind in ("fixed", "moving"):
        pose = hanging_pose(uam)
        if kind == "fixed":
            return FixedArm(pose)
        return _feasible_moving_arm(uam, lower, upper, pose)
    if kind == "home":
        return FixedArm(home_configuration(uam).alpha)
    from sim.pick_place import extended_pose, home_pose

    ext = extended_pose(uam)
    return pick_and_place_schedule(home_pose(uam, ext), ext)
