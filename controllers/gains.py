"""Validation of controller gain dictionaries (shared by every controller).

Every controller takes ``gains: dict | None`` whose keys override its defaults
(a run config's ``[gains]`` table, ``uam run --set gains.KEY=VALUE``). ``resolve_gains``
merges the overrides into the defaults and rejects, with a ``ConfigError`` naming the
key and how to fix it:

- a key the controller does not know (typos such as ``"kx"`` for ``"k_x"``),
- a value that is not a real number or array of them (strings, bools, None),
- a value of the wrong shape (a 3-vector where a scalar is expected, ...),
- a non-finite value (NaN, inf),
- a non-positive value for a key that must be positive.

Example:
    >>> from controllers.gains import resolve_gains
    >>> g = resolve_gains({"k_x": 16.0, "k_R": [8.0, 8.0, 4.0]}, {"k_x": 10}, "geometric")
    >>> g["k_x"], g["k_R"].tolist()
    (10.0, [8.0, 8.0, 4.0])
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from uam_pin.errors import ConfigError

__all__ = ["resolve_gains"]


def _as_gain(owner: str, key: str, value, like) -> float | np.ndarray:
    """Convert ``value`` to a float or a float array shaped like the default ``like``."""
    if isinstance(value, (bool, np.bool_, str, bytes)) or value is None:
        raise ConfigError(
            f"{owner}: gain {key!r} must be a real number or array of them, got {value!r}"
        )
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigError(
            f"{owner}: gain {key!r} must be a real number or array of them, got {value!r}"
        ) from exc
    like_shape = np.shape(like) if like is not None else arr.shape
    if arr.shape != like_shape:
        if arr.ndim == 0 and len(like_shape) > 0:
            arr = np.full(like_shape, float(arr))  # a scalar broadcasts to a diagonal gain
        else:
            want = "a scalar" if len(like_shape) == 0 else f"shape {like_shape} or a scalar"
            raise ConfigError(f"{owner}: gain {key!r} must be {want}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{owner}: gain {key!r} must be finite, got {value!r}")
    return float(arr) if arr.ndim == 0 else arr


def resolve_gains(
    defaults: Mapping[str, object],
    overrides: Mapping[str, object] | None,
    owner: str,
    positive: set[str] | None = None,
) -> dict[str, float | np.ndarray]:
    """Merge ``overrides`` into ``defaults`` and validate every gain.

    Args:
        defaults: key -> default value (float, or array such as a (3,) diagonal gain).
            The set of keys is the set of known gains.
        overrides: key -> value overriding the default, or None. A scalar override of
            an array default is broadcast (``k_R=5`` means ``diag(5, 5, 5)``).
        owner: name of the controller, prefixed to every error message.
        positive: keys whose values must be strictly positive (every entry of an
            array). ``None`` (the default) means every key must be positive; pass
            an explicit (possibly empty) set for gains that may be zero or negative.

    Returns:
        A new dict with every known key: floats for scalar gains, fresh float
        ``np.ndarray`` copies for array gains (never aliases of the inputs).

    Raises:
        ConfigError: unknown key, non-numeric, wrong shape, non-finite, or
            non-positive where required; the message names the key.
    """
    if overrides is None:
        overrides = {}
    if not isinstance(overrides, Mapping):
        raise ConfigError(
            f"{owner}: gains must be a dict of name -> value, got {type(overrides).__name__}"
        )
    known = ", ".join(sorted(defaults))
    for key in overrides:
        if key not in defaults:
            raise ConfigError(f"{owner}: unknown gain {key!r}; known: {known}")
    must_be_positive = set(defaults) if positive is None else set(positive)
    for key in must_be_positive:
        if key not in defaults:
            raise ConfigError(f"{owner}: positivity required for unknown gain {key!r}")

    out: dict[str, float | np.ndarray] = {}
    for key, default in defaults.items():
        default_val = _as_gain(owner, key, default, None)
        value = overrides.get(key, default_val)
        gain = _as_gain(owner, key, value, default_val)
        if key in must_be_positive and np.any(np.asarray(gain) <= 0.0):
            raise ConfigError(
                f"{owner}: gain {key!r} must be > 0 (every entry), got {value!r}; "
                f"use a positive value (default {np.asarray(default_val).tolist()})"
            )
        out[key] = gain
    return out
