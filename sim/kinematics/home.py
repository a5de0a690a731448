"""Home (retracted) configuration of the arm, Sec. 4.1, for any arm.

Sec. 4.1 chooses the retracted pose that minimises the first moment of mass
about the body origin,

    alpha_h = argmin_alpha || sum_i m_Li p_Li^b(alpha) ||,

because the term sum_i m_Li S(p_Li^b) of eq. 4.2 couples roll/pitch motion into
d_f, and ``sum_i m_Li S(p_Li^b) delta = -S(delta) sum_i m_Li p_Li^b``. Every
component of the vector matters there (delta = W eta_ddot etc. is a general 3-vector),
so the FULL 3-D vector is minimised, not only its horizontal part (whose
minimiser would be the arm hanging straight down, the opposite of "retracted").

Without constraints the minimiser folds the arm up through the vehicle (for the
thesis arm: link 1 straight up, link 2 back down). :func:`home_configuration`
therefore minimises it subject to

- the joint limits (a joint whose range exceeds 2 pi is searched over one turn
  [-pi, pi], ``sim.kinematics.limits.search_bounds``);
- every moving point of the arm below the mount plane and outside the airframe
  keep-out zone (``sim.kinematics.clearance``).

SLSQP (scipy) from a deterministic set of starts (the zero pose clipped to the
limits, the middle of the limits, then seeded uniform samples); the best
feasible result wins. The first moment is that of the whole UAM about the body
origin, ``m_total c``: it equals sum_i m_Li p_Li^b plus the constant first moment
of the bodies rigid with the vehicle (zero for the thesis vehicle and arm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from sim.kinematics.clearance import (
    airframe_keepout,
    clearance_margins,
    is_clear,
    moving_mask,
)
from sim.kinematics.limits import safe_fixed_pose, search_bounds
from uam_pin.errors import ConfigError
from uam_pin.frames import T_FLIP

__all__ = [
    "HomeResult",
    "first_moment",
    "home_configuration",
    "hanging_pose",
    "compare_with_thesis",
]


def first_moment(uam, alpha) -> np.ndarray:
    """First moment of mass of the UAM about the body origin, FRD [kg m], shape (3,).

    ``m_total c(alpha)`` with the base at the origin, level; equals
    ``sum_i m_Li p_Li^b(alpha)`` of Sec. 4.1 plus the constant first moment of
    bodies rigid with the vehicle.
    """
    q = uam.neutral_q(alpha)
    c_flu = pin.centerOfMass(uam.model, uam.data, q)
    m = sum(inertia.mass for inertia in uam.model.inertias)
    return T_FLIP @ (m * np.asarray(c_flu))


@dataclass(frozen=True)
class HomeResult:
    """Outcome of :func:`home_configuration`.

    Attributes:
        alpha: (n_arm,) home pose [rad].
        first_moment_frd: (3,) first moment of mass about the body origin [kg m].
        norm: its norm [kg m].
        constrained: whether the mount-plane / airframe constraints were imposed.
        feasible: whether ``alpha`` satisfies them (always checked).
        n_starts: number of SLSQP starts.
    """

    alpha: np.ndarray
    first_moment_frd: np.ndarray
    norm: float
    constrained: bool
    feasible: bool
    n_starts: int


_CACHE: dict = {}


def home_configuration(
    uam,
    constrained: bool = True,
    depth_margin: float = 0.0,
    clearance: float = 0.01,
    n_random_starts: int = 16,
    seed: int = 0,
    clear_path_to=None,
    n_path_samples: int = 9,
) -> HomeResult:
    """Minimise ||first moment|| (Sec. 4.1) within the limits, optionally constrained.

    Args:
        uam: a ``uam_pin.UAM`` with an arm.
        constrained: impose the mount-plane and airframe constraints (module doc).
        depth_margin: required depth of moving points below the mount plane [m].
        clearance: vertical clearance below the vehicle body inside the keep-out [m].
        n_random_starts: seeded uniform starts besides the two fixed ones.
        seed: seed of those starts (deterministic).
        clear_path_to: optional (n_arm,) pose [rad] (e.g. the extended pose of
            pick-and-place): the straight joint-space move from the home pose to it
            must stay clear too (checked at ``n_path_samples`` interior points).
        n_path_samples: number of interior samples of that move.

    Raises:
        ConfigError: a bare vehicle, or no start converges to a feasible pose.
    """
    from scipy.optimize import minimize  # heavy (~0.2 s): only arms other than the thesis's

    if uam.n_arm == 0:
        raise ConfigError("home configuration: the UAM has no arm (arm = none)")
    key = (
        hash(uam.urdf),
        float(uam.payload_mass),
        constrained,
        depth_margin,
        clearance,
        n_random_starts,
        seed,
        None if clear_path_to is None else tuple(np.round(np.asarray(clear_path_to, float), 12)),
        n_path_samples,
    )
    if key in _CACHE:
        return _CACHE[key]
    lo, hi = search_bounds(uam.arm_lower, uam.arm_upper)
    ko = airframe_keepout(uam)
    mask = moving_mask(uam)
    rng = np.random.default_rng(seed)
    starts = [np.clip(np.zeros(uam.n_arm), lo, hi), 0.5 * (lo + hi)]
    starts += [rng.uniform(lo, hi) for _ in range(n_random_starts)]
    if clear_path_to is not None and constrained:
        # the plain home pose first, then the fixed and 3 random starts (each costs
        # n_path_samples + 1 constraint evaluations)
        plain = home_configuration(uam, True, depth_margin, clearance, n_random_starts, seed)
        starts = [plain.alpha, *starts[: 2 + min(3, n_random_starts)]]

    def objective(a):
        f = first_moment(uam, a)
        return float(f @ f) * 1e4  # [kg m]^2, scaled to O(1) for SLSQP

    path_s = np.linspace(0.0, 1.0, n_path_samples + 2)[1:-1]
    a_end = None if clear_path_to is None else np.asarray(clear_path_to, float).reshape(-1)
    if a_end is not None and a_end.shape != (uam.n_arm,):
        raise ConfigError(f"clear_path_to: expected {uam.n_arm} joint angles, got {a_end.shape}")

    def margins(a):
        m = [clearance_margins(uam, a, depth_margin, clearance, ko, mask)]
        if a_end is not None:
            m += [
                clearance_margins(uam, a + s * (a_end - a), depth_margin, clearance, ko, mask)
                for s in path_s
            ]
        return np.concatenate(m)

    cons = [{"type": "ineq", "fun": margins}] if constrained else []
    best = None
    for a0 in starts:
        res = minimize(
            objective,
            a0,
            method="SLSQP",
            bounds=list(zip(lo, hi, strict=True)),
            constraints=cons,
            options={"maxiter": 200, "ftol": 1e-12},
        )
        a = np.clip(res.x, lo, hi)
        ok = (not constrained) or np.all(margins(a) >= -1e-6)
        if not ok:
            continue
        val = objective(a)
        if best is None or val < best[0] - 1e-12:
            best = (val, a)
    if best is None:
        raise ConfigError(
            "home configuration: no start reached a pose below the mount plane and clear of the "
            "airframe; check the mount placement (mount.rpy, mount.xyz) or lower "
            "depth_margin/clearance"
        )
    alpha = best[1]
    fm = first_moment(uam, alpha)
    out = HomeResult(
        alpha=alpha,
        first_moment_frd=fm,
        norm=float(np.linalg.norm(fm)),
        constrained=constrained,
        feasible=bool(np.all(margins(alpha) >= -1e-6)),
        n_starts=len(starts),
    )
    _CACHE[key] = out
    return out


_HANGING: dict = {}


def hanging_pose(uam, preferred=None, clearance: float = 0.01) -> np.ndarray:
    """The clear pose nearest ``preferred`` whose centre of mass is under the body origin.

    Minimises the HORIZONTAL first moment ``||P m_total c(alpha)||^2`` (P drops the
    FRD z component), which is the arm's static gravity torque on the vehicle
    divided by g, plus ``1e-3 ||alpha - preferred||^2`` [rad^2] so that among the
    poses with no static torque the one nearest ``preferred`` wins (deterministic,
    SLSQP from ``preferred``), within the joint limits and subject to the
    mount-plane and airframe constraints of :func:`home_configuration`. For the
    thesis arm it is alpha = 0, the "arm hanging straight down" of Sec. 4.4.

    Args:
        uam: a ``uam_pin.UAM`` with an arm.
        preferred: (n_arm,) pose [rad]; default the zero pose kept 0.1 rad inside
            the limits (``sim.kinematics.limits.safe_fixed_pose``).
        clearance: as in :func:`home_configuration` [m].

    Returns:
        (n_arm,) pose [rad]. A first moment of bodies rigid with the vehicle (an
        arm mounted off the body axis) cannot be removed and stays.

    Raises:
        ConfigError: a bare vehicle, or the optimizer ends outside the constraints.
    """
    from scipy.optimize import minimize  # heavy (~0.2 s): only arms other than the thesis's

    if uam.n_arm == 0:
        raise ConfigError("hanging pose: the UAM has no arm (arm = none)")
    lo, hi = search_bounds(uam.arm_lower, uam.arm_upper)
    a0 = (
        safe_fixed_pose(uam.arm_lower, uam.arm_upper)
        if preferred is None
        else np.asarray(preferred, float).reshape(-1)
    )
    a0 = np.clip(a0, lo, hi)
    key = (hash(uam.urdf), float(uam.payload_mass), tuple(np.round(a0, 12)), clearance)
    if key in _HANGING:
        return _HANGING[key].copy()
    ko, mask = airframe_keepout(uam), moving_mask(uam)

    def objective(a):
        f = first_moment(uam, a)[:2]
        d = a - a0
        return float(f @ f) * 1e4 + 1e-3 * float(d @ d)

    def margins(a):
        return clearance_margins(uam, a, 0.0, clearance, ko, mask)

    def solve(start):
        res = minimize(
            objective,
            start,
            method="SLSQP",
            bounds=list(zip(lo, hi, strict=True)),
            constraints=[{"type": "ineq", "fun": margins}],
            options={"maxiter": 200, "ftol": 1e-12},
        )
        alpha = np.clip(res.x, lo, hi)
        return alpha, bool(np.all(margins(alpha) >= -1e-6)), res.message

    alpha, clear, message = solve(a0)
    if not clear:
        # From a0 alone SLSQP can stall in the keep-out (Kinova's zero pose lies outside
        # its limits, so a0 is folded into the airframe): the middle of the limits, then
        # seeded random starts; the best clear pose wins.
        rng = np.random.default_rng(0)
        starts = [0.5 * (lo + hi)] + [rng.uniform(lo, hi) for _ in range(_HANGING_RESTARTS)]
        found = [sol for sol in map(solve, starts) if sol[1]]
        if not found:
            raise ConfigError(
                f"hanging pose: SLSQP ended at a pose that is not clear of the airframe from "
                f"{len(starts) + 1} starts ({message}); check the mount placement of arm "
                f"{uam.arm_name!r}: mount.rpy turns it (--set 'mount.rpy=[3.14159,0,0]' "
                "hangs an arm that points up), mount.xyz moves it"
            )
        alpha = min(found, key=lambda sol: objective(sol[0]))[0]
    _HANGING[key] = alpha
    return alpha.copy()


#: Extra random starts of :func:`hanging_pose` when the one from ``preferred`` fails.
_HANGING_RESTARTS = 8


def compare_with_thesis(uam, alpha_thesis=(-math.pi / 4, 3 * math.pi / 4)) -> dict:
    """The optimizer's home pose next to a given pose (default the thesis's alpha_h).

    Returns:
        dict with, for "given", "constrained" and "unconstrained": ``alpha`` [rad],
        ``first_moment_frd`` [kg m], ``norm`` [kg m] and ``clear`` (below the mount
        plane and outside the airframe keep-out). "given" is omitted when the arm
        does not have len(alpha_thesis) joints.
    """
    out = {}
    if len(alpha_thesis) == uam.n_arm:
        a = np.asarray(alpha_thesis, float)
        fm = first_moment(uam, a)
        out["given"] = {
            "alpha": a.tolist(),
            "first_moment_frd": fm.tolist(),
            "norm": float(np.linalg.norm(fm)),
            "clear": is_clear(uam, a),
        }
    for name, constrained in (("constrained", True), ("unconstrained", False)):
        r = home_configuration(uam, constrained=constrained)
        out[name] = {
            "alpha": r.alpha.tolist(),
            "first_moment_frd": r.first_moment_frd.tolist(),
            "norm": r.norm,
            "clear": is_clear(uam, r.alpha),
        }
    return out
