"""Bounds of the laws' robustness options, one implementation each: smooth saturation of an
error, and the projection that keeps an adaptive state in an interval.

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

**Projection.** The adaptive laws of Ch. 4 and 5 keep an estimate in an interval
(a_hat > 0, u > 0, boxes of the disturbance and inertia estimates): at a bound, a rate
that points outwards is set to zero (:func:`project_rate`; per component of a box:
:func:`project_box3`, of arrays: :func:`project_interval`). A bound that is off is
``inf`` here too.

Compiled scalar kernels (``uam_pin.jit.njit``; ``math.tanh``, ``t * t`` for squares,
sums in index order, so the compiled and the plain-Python code agree bitwise):
:func:`smooth_saturation`, :func:`saturation_energy` (one component),
:func:`saturation_energy3` (the sum over a 3-sequence), :func:`project_rate`,
:func:`project_box3`; :func:`project_interval` is their NumPy view.
"""

from __future__ import annotations

import math

import numpy as np

from uam_pin.jit import njit
from uam_pin.rotations import dot3

__all__ = ["smooth_saturation", "saturation_energy", "saturation_energy3", "project_rate",
           "project_box3", "project_interval"]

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


@njit(cache=True)
def project_rate(value, rate, lower, upper, enabled):
    """Projection keeping a scalar state in ``[lower, upper]`` (a_hat > 0, u > 0, boxes).

    Returns ``(rate', acted)`` with ``rate' = 0`` when the state is at (or beyond) a
    bound and the rate points outwards, else the rate unchanged. For an estimate
    whose true value lies inside the bounds this never increases a Lyapunov
    function with the term ``(true - value)^2 / (2 gain)`` (standard projection
    argument: the removed term has the sign of ``-(true - value) * rate <= 0``).
    A box ``|value| <= b`` is ``lower = -b, upper = b``; a floor is ``upper = inf``.
    """
    if enabled and ((value <= lower and rate < 0.0) or (value >= upper and rate > 0.0)):
        return 0.0, True
    return rate, False


@njit(cache=True)
def project_box3(value, rate, bound, enabled):
    """:func:`project_rate` per component in the box ``|value_i| <= bound``: (3-tuple, acted)."""
    r0, a0 = project_rate(value[0], rate[0], -bound, bound, enabled)
    r1, a1 = project_rate(value[1], rate[1], -bound, bound, enabled)
    r2, a2 = project_rate(value[2], rate[2], -bound, bound, enabled)
    return (r0, r1, r2), a0 or a1 or a2


def project_interval(value, rate, lower, upper, enabled: bool) -> tuple[np.ndarray, bool]:
    """:func:`project_rate` per component of arrays (the inertia box): ``(rate', acted)``."""
    out = np.array(rate, dtype=float)
    acted = False
    for i in range(out.shape[0]):
        out[i], a = project_rate(float(value[i]), float(out[i]), float(lower[i]),
                                 float(upper[i]), bool(enabled))
        acted = acted or a
    return out, acted
