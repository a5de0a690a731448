"""Bounds of the laws' robustness options: smooth saturation of an error (one implementation).

Several laws bound an error smoothly instead of using it raw, each beyond its paper or
thesis and documented there: the geometric law's position error (``e_x_max``),
IOABSC's outer and attitude errors (``z1_max``, ``z_eta_max``) and modified ABSC's yaw
error (``z_psi_max``). They all use the componentwise saturation

    s(z) = c tanh(z / c),   ds/dz = 1 - tanh(z / c)^2,   d2s/dz2 = -2 tanh(z / c) ds/dz / c,

the identity to first order (so a law is unchanged near its reference), with the
energy ``E(z) = c^2 log cosh(z / c)`` whose gradient is s (the Lyapunov term that
replaces z^2 / 2 in the saturated designs).

**Off is inf.** A bound that is off is ``c = inf`` in a parameter row (as every bound
of the project's kernels); then s = z, ds/dz = 1, d2s/dz2 = 0 and E = z^2 / 2 exactly.

Compiled scalar kernels (``uam_pin.jit.njit``; ``math.tanh``, ``t * t`` for squares,
sums in index order, so the compiled and the plain-Python code agree bitwise):
:func:`smooth_saturation`, :func:`saturation_energy` (one component) and
:func:`saturation_energy3` (the sum over a 3-sequence).
"""

from __future__ import annotations

import math

from uam_pin.jit import njit
from uam_pin.rotations import dot3

__all__ = ["smooth_saturation", "saturation_energy", "saturation_energy3"]

_LOG2 = math.log(2.0)


@njit(cache=True)
def smooth_saturation(z, c):
    """(s, ds/dz, d2s/dz2) of ``s = c tanh(z / c)`` at one component (module docstring).

    Args:
        z: the error; c: the bound (> 0, same unit as z; ``inf`` = off: ``(z, 1, 0)``).
    """
    if c == math.inf:
        return z, 1.0, 0.0
    th = math.tanh(z / c)
    ds = 1.0 - th * th
    return c * th, ds, -2.0 * th * ds / c


@njit(cache=True)
def _log_cosh(x):
    """log cosh x for x >= 0, as ``x + log1p(exp(-2 x)) - log 2`` (no overflow for large x)."""
    return x + math.log1p(math.exp(-2.0 * x)) - _LOG2


@njit(cache=True)
def saturation_energy(z, c):
    """``c^2 log cosh(z / c)``, whose derivative in z is the saturation s (``z^2 / 2`` for
    c = inf)."""
    if c == math.inf:
        return 0.5 * z * z
    return c * c * _log_cosh(abs(z) / c)


@njit(cache=True)
def saturation_energy3(z, c):
    """:func:`saturation_energy` summed over the components of a 3-sequence z, with one
    bound c (``|z|^2 / 2`` for c = inf)."""
    if c == math.inf:
        return 0.5 * dot3(z, z)
    return c * c * (_log_cosh(abs(z[0]) / c) + _log_cosh(abs(z[1]) / c)
                    + _log_cosh(abs(z[2]) / c))
