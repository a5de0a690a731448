"""Input checks shared by every layer: one vector check and one positive-number check.

A leaf module (NumPy and ``uam_pin.errors`` only), so that ``uam_pin``, ``controllers``
and ``sim`` check their inputs the same way. Each message starts with the name it
is given (a key such as ``initial.p_ned`` or an argument such as ``p0``), then says
what was expected and what came. The caller picks the error class of its layer:
``InputError`` for API arguments (the default), ``ConfigError`` for run-config keys.
"""

from __future__ import annotations

import math

import numpy as np

from uam_pin.errors import InputError, UamError

__all__ = ["vector", "positive", "joint_limits"]


def vector(
    name: str,
    value,
    size: int | None = None,
    *,
    error: type[UamError] = InputError,
    scalar: bool = False,
) -> np.ndarray:
    """``value`` as a finite 1-D float array, or ``error`` naming ``name``.

    Args:
        name: what the value is (a config key or an argument name), first in the message.
        value: anything ``np.asarray(value, dtype=float)`` accepts.
        size: the number of entries required; None accepts any length.
        error: the exception class to raise (a ``UamError`` subclass).
        scalar: a single number stands for ``size`` equal entries (1 if ``size`` is None).

    Returns:
        (size,) float array (``value`` itself when it already is one, not a copy).

    Raises:
        error: not numbers, not 1-D, the wrong length, or a NaN/inf entry.
    """
    want = "a vector" if size is None else f"{size} numbers"
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise error(f"{name}: expected {want}, got {value!r}") from exc
    if scalar and arr.ndim == 0:
        arr = np.full(1 if size is None else size, float(arr))
    if arr.ndim != 1 or (size is not None and arr.shape[0] != size):
        raise error(f"{name}: expected {want}, got {value!r} (shape {arr.shape})")
    if not np.all(np.isfinite(arr)):
        raise error(f"{name}: expected finite values, got {value!r}")
    return arr


def positive(name: str, value, *, error: type[UamError] = InputError) -> float:
    """``value`` as a finite float > 0, or ``error`` naming ``name``."""
    try:
        out = float(value)
    except (TypeError, ValueError) as exc:
        raise error(f"{name}: expected a number, got {value!r}") from exc
    if not math.isfinite(out) or out <= 0.0:
        raise error(f"{name}: expected a finite positive number, got {value!r}")
    return out


def joint_limits(
    lower, upper, *, error: type[UamError] = InputError
) -> tuple[np.ndarray, np.ndarray]:
    """Joint limits [rad or m] as two (n,) float arrays with lower < upper per joint.

    An infinite bound is an unlimited side (``uam_pin.UAM`` gives unbounded joints
    (-inf, inf); see ``uam_pin.compose``); NaN is refused.

    Raises:
        error: not 1-D numbers of one length, a NaN, or upper <= lower (names the joint).
    """
    try:
        lo = np.atleast_1d(np.asarray(lower, dtype=float))
        hi = np.atleast_1d(np.asarray(upper, dtype=float))
    except (TypeError, ValueError) as exc:
        raise error(f"joint limits: expected numbers, got {lower!r} .. {upper!r}") from exc
    if lo.ndim != 1 or hi.shape != lo.shape:
        raise error(f"joint limits: expected two (n,) arrays, got shapes {lo.shape}, {hi.shape}")
    if np.any(np.isnan(lo)) or np.any(np.isnan(hi)):
        raise error(f"joint limits: NaN in {lo} .. {hi}")
    bad = np.nonzero(~(hi > lo))[0]
    if bad.size:
        i = int(bad[0])
        raise error(
            f"joint limits: joint {i} has upper {hi[i]:g} <= lower {lo[i]:g}; a movable "
            "joint needs lower < upper (uam_pin reads URDF limits [0, 0] as unlimited)"
        )
    return lo, hi
