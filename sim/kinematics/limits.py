"""Poses from the arm's joint limits alone: a safe pose inside them, one-turn search ranges."""

from __future__ import annotations

import math

import numpy as np

from uam_pin.checks import joint_limits, vector
from uam_pin.errors import ConfigError

__all__ = ["safe_fixed_pose", "search_bounds"]


def safe_fixed_pose(lower, upper, preferred=None, margin: float = 0.1) -> np.ndarray:
    """A pose strictly inside the limits: ``preferred`` (default zeros) clipped to
    [lower + m, upper - m] with m = min(margin, 0.25 (upper - lower)) per joint
    (an unlimited joint, limits +-inf, keeps ``preferred``)."""
    lower, upper = joint_limits(lower, upper, error=ConfigError)
    m = np.minimum(margin, 0.25 * (upper - lower))
    pref = (
        np.zeros_like(lower)
        if preferred is None
        else vector("preferred", preferred, lower.shape[0], error=ConfigError, scalar=True)
    )
    return np.clip(pref, lower + m, upper - m)


def search_bounds(lower, upper) -> tuple[np.ndarray, np.ndarray]:
    """Copies of the limits [rad], with a joint whose range exceeds 2 pi cut to [-pi, pi].

    What the optimizers (home pose, IK starts) search over: one turn is enough for a
    joint that can turn more than once.
    """
    lo = np.asarray(lower, float).copy()
    hi = np.asarray(upper, float).copy()
    wide = (hi - lo) > 2 * math.pi
    lo[wide] = np.maximum(lo[wide], -math.pi)
    hi[wide] = np.minimum(hi[wide], math.pi)
    return lo, hi
