"""Second-order low-pass differentiator with explicit state (Sec. 4.3, Remark 3 of Ch. 5).

The backstepping laws need the first two time derivatives of a signal that is
only known algebraically (the attitude command eta_d of IOABSC, the angular
velocity command omega_d of ABSC). The thesis recommends a numerical derivative
followed by a low-pass filter. We use the standard second-order "command
filter", one per channel, written as an ODE so that its state lives in the
controller state ``xc`` and the simulator integrates it with everything else::

    x1_dot = x2
    x2_dot = omega_n**2 (u - x1) - 2 zeta omega_n x2

with input u(t) (n,), state ``xf = [x1 (n), x2 (n)]`` and outputs

    value  = x1                      low-pass filtered u
    rate   = x2                      filtered first derivative of u
    accel  = x2_dot (algebraic)      filtered second derivative of u

i.e. per channel ``x1 = H(s) u`` with ``H(s) = omega_n^2 / (s^2 + 2 zeta omega_n s + omega_n^2)``,
``rate = s H(s) u`` and ``accel = s^2 H(s) u``. The three outputs are *exact*
derivatives of each other (``d/dt value == rate``, ``d/dt rate == accel``), so a
controller that tracks ``value`` with derivatives ``rate`` and ``accel`` uses a
consistent reference; it deviates from the raw signal by the filter lag. For a
sinusoid of frequency w << omega_n the errors are O(w / omega_n) (phase lag
``2 zeta w / omega_n``) and vanish as the bandwidth grows (tested in
tests/controllers/test_filters.py::test_error_shrinks_with_bandwidth).

Defaults: ``omega_n = 50 rad/s`` (the differentiator bandwidth the issue asks
for) and ``zeta = 1`` (critically damped: no overshoot of the derivative). Both
poles sit at ``-zeta omega_n``; an explicit RK4 step is stable for
``dt < 2.78 / omega_n`` (55 ms at 50 rad/s).

Optional magnitude and rate limits (the "command filter" of Farrell, Polycarpou,
Sharma and Dong, IEEE TAC 54(6), 2009): with ``max_value`` M and/or ``max_rate`` R,

    x2_dot = 2 zeta omega_n ( sat_R( omega_n / (2 zeta) (sat_M(u) - x1) ) - x2 )

which equals the linear law above while ``|u| <= M`` and ``|omega_n/(2 zeta)(u - x1)| <= R``
(so a filter whose limits never act is the linear one, bit for bit up to rounding), keeps
``|x1| <= M`` and ``|x2| <= R`` once inside, and keeps the three outputs exact derivatives
of each other. Both default to None (no limit).

The law is one compiled scalar kernel, :func:`lowpass_accel` (one channel, limits as
``inf`` when off), which the batch laws of IOABSC and ABSC call per channel and which
this class applies channel by channel (the readable view; same bits).

Public API (stable; used by IOABSC and ABSC):
``LowPassDifferentiator(n, bandwidth_rad_s=50.0, damping=1.0, max_value=None,
max_rate=None)`` with attributes
``n``, ``n_states`` (= 2 n), ``bandwidth_rad_s``, ``damping`` and methods
``x0(value0=None, rate0=None)``, ``derivative(xf, u)``, ``outputs(xf, u)``
``-> (value, rate, accel)``, ``value(xf)``, ``rate(xf)``.
"""

from __future__ import annotations

import math

import numpy as np

from uam_pin.errors import ConfigError, InputError
from uam_pin.jit import njit

__all__ = ["LowPassDifferentiator", "lowpass_accel"]


@njit(cache=True)
def lowpass_accel(x1, x2, u, w2, two_zw, max_value, max_rate):
    """x2_dot of one channel (module docstring): the linear law, or the command filter.

    Args:
        x1, x2: filter state (value, rate) of the channel; u: its input.
        w2: omega_n^2 [1/s^2]; two_zw: 2 zeta omega_n [1/s].
        max_value, max_rate: limits M, R (``math.inf`` when off; both inf: linear law).
    """
    if max_value == math.inf and max_rate == math.inf:
        return w2 * (u - x1) - two_zw * x2
    u = min(max(u, -max_value), max_value)
    rate_cmd = (w2 / two_zw) * (u - x1)
    rate_cmd = min(max(rate_cmd, -max_rate), max_rate)
    return two_zw * (rate_cmd - x2)


class LowPassDifferentiator:
    """n independent second-order low-pass differentiators (see module docstring).

    Args:
        n: number of channels (>= 1).
        bandwidth_rad_s: natural frequency omega_n [rad/s], > 0. Default 50.
        damping: damping ratio zeta, > 0. Default 1 (critically damped).
        max_value: optional magnitude limit M (> 0) of the filtered value, same unit as u.
        max_rate: optional rate limit R (> 0) of the filtered value [unit/s].

    Raises:
        ConfigError: if a parameter is not finite and positive.
    """

    def __init__(
        self,
        n: int,
        bandwidth_rad_s: float = 50.0,
        damping: float = 1.0,
        max_value: float | None = None,
        max_rate: float | None = None,
    ):
        if int(n) != n or n < 1:
            raise ConfigError(f"LowPassDifferentiator: n must be a positive integer, got {n!r}")
        limits = (("max_value", max_value), ("max_rate", max_rate))
        for key, val in (("bandwidth_rad_s", bandwidth_rad_s), ("damping", damping)) + tuple(
            (k, v) for k, v in limits if v is not None
        ):
            if not (np.isfinite(val) and val > 0):
                raise ConfigError(
                    f"LowPassDifferentiator: {key} must be finite and > 0, got {val!r}"
                )
        self.n = int(n)
        self.n_states = 2 * self.n
        self.bandwidth_rad_s = float(bandwidth_rad_s)
        self.damping = float(damping)
        self.max_value = None if max_value is None else float(max_value)
        self.max_rate = None if max_rate is None else float(max_rate)
        w = self.bandwidth_rad_s
        #: (w2, two_zw, max_value, max_rate): the arguments of ``lowpass_accel``.
        self.kernel_params = (
            w * w,
            2.0 * self.damping * w,
            math.inf if self.max_value is None else self.max_value,
            math.inf if self.max_rate is None else self.max_rate,
        )

    def _accel(self, x1: np.ndarray, x2: np.ndarray, u: np.ndarray) -> np.ndarray:
        u = np.broadcast_to(np.asarray(u, dtype=float), x1.shape)
        return np.array(
            [lowpass_accel(float(a), float(b), float(c), *self.kernel_params)
             for a, b, c in zip(x1, x2, u, strict=True)]
        )

    def x0(self, value0: np.ndarray | None = None, rate0: np.ndarray | None = None) -> np.ndarray:
        """Initial filter state ``[x1, x2]``, shape (2 n,).

        Args:
            value0: (n,) initial filtered value (default 0). Start it at the
                signal's initial value to avoid a start-up transient.
            rate0: (n,) initial filtered rate (default 0).
        """
        xf = np.zeros(self.n_states)
        if value0 is not None:
            xf[: self.n] = self._check(value0, "value0")
        if rate0 is not None:
            xf[self.n :] = self._check(rate0, "rate0")
        return xf

    def derivative(self, xf: np.ndarray, u: np.ndarray) -> np.ndarray:
        """State derivative ``[x2, omega_n^2 (u - x1) - 2 zeta omega_n x2]``, shape (2 n,).

        Args:
            xf: (2 n,) filter state.
            u: (n,) current input signal.
        """
        x1 = xf[: self.n]
        x2 = xf[self.n :]
        return np.concatenate([x2, self._accel(x1, x2, u)])

    def outputs(
        self, xf: np.ndarray, u: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(value, rate, accel) of the filtered signal, each (n,).

        ``accel`` depends on the current input u (it is x2_dot).
        """
        x1 = xf[: self.n]
        x2 = xf[self.n :]
        return x1.copy(), x2.copy(), self._accel(x1, x2, u)

    def value(self, xf: np.ndarray) -> np.ndarray:
        """Filtered value x1, (n,)."""
        return xf[: self.n].copy()

    def rate(self, xf: np.ndarray) -> np.ndarray:
        """Filtered first derivative x2, (n,)."""
        return xf[self.n :].copy()

    def _check(self, arr, name: str) -> np.ndarray:
        return channel_vector(arr, self.n, f"LowPassDifferentiator.{name}")


def channel_vector(arr, n: int, where: str) -> np.ndarray:
    """``arr`` as a finite (n,) float vector, or InputError naming ``where``."""
    arr = np.asarray(arr, dtype=float).reshape(-1)
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise InputError(f"{where}: expected finite ({n},), got {arr}")
    return arr
