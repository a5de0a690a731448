"""Third-order observer differentiator: derivatives with almost no lag (Sec. 4.3, Remark 3).

The second-order filter of ``controllers.filters`` returns a *consistent* triple
(value, rate, accel) but lags the raw signal by ``2 zeta / omega_n`` (40 ms at
50 rad/s). On the thesis figure-8 that lag alone keeps the IOABSC position error
near 1e-2 m (measured in tests/controllers/test_ioabsc_tracking.py). This module
is the alternative: a linear observer of the signal as a triple integrator,
one per channel::

    e      = u - x1
    x1_dot = x2 + l1 e,   x2_dot = x3 + l2 e,   x3_dot = l3 e,
    (l1, l2, l3) = (3 w, 3 w^2, w^3)          (all three poles at -w)

with outputs

    value = x1,   rate = x1_dot = x2 + l1 e,   accel = x2_dot = x3 + l2 e.

With ``D(s) = (s + w)^3`` the transfer functions from u are exact::

    u - value = s^3 / D(s) u,
    d/dt u - rate    = s^4 / D(s) u             (= s (u - value)),
    d2/dt2 u - accel = s^4 (s + 3 w) / D(s) u,

so for a sinusoid of frequency f << w the value and rate errors are O((f/w)^3) and
the accel error O((f/w)^2), relative to the signal and its derivatives, against
O(f/w) for the second-order filter (tested in
tests/controllers/test_filters.py::test_observer_errors_are_higher_order). A
quadratic in t is reproduced exactly after the transient. The price: the triple is
not an exact derivative chain (``d/dt rate != accel``), so a Lyapunov function
written on it rises by the (small) derivative errors instead of being exactly
non-increasing; and noise reaches ``rate`` and ``accel`` with gains 3 w and 3 w^2 at
high frequency (the same orders as the second-order filter). The three poles sit
at ``-w``: an explicit RK4 step is stable for ``dt < 2.78 / w``.

The law is one compiled scalar kernel, :func:`observer_derivative` (one channel), which
the batch law of IOABSC calls per channel and which this class applies channel by
channel (the readable view; same bits). Its first two rates are the rate and accel
outputs.

Public API, the same as ``LowPassDifferentiator`` (stable; used by IOABSC):
``ObserverDifferentiator(n, bandwidth_rad_s=50.0)`` with ``n``, ``n_states`` (= 3 n),
``bandwidth_rad_s``, ``x0(value0=None, rate0=None)``, ``derivative(xf, u)``,
``outputs(xf, u) -> (value, rate, accel)``, ``value(xf)``, ``rate(xf)``.
"""

from __future__ import annotations

import numpy as np

from controllers.filters import channel_vector
from uam_pin.errors import ConfigError
from uam_pin.jit import njit

__all__ = ["ObserverDifferentiator", "observer_derivative"]


@njit(cache=True)
def observer_derivative(x1, x2, x3, u, l1, l2, l3):
    """(x1_dot, x2_dot, x3_dot) = (x2 + l1 e, x3 + l2 e, l3 e), e = u - x1, of one channel
    (module docstring); x1_dot and x2_dot are the rate and accel outputs.

    Args:
        x1, x2, x3: observer state of the channel; u: its input.
        l1, l2, l3: the gains (3 w, 3 w^2, w^3).
    """
    e = u - x1
    return x2 + l1 * e, x3 + l2 * e, l3 * e


class ObserverDifferentiator:
    """n independent third-order observer differentiators (see module docstring).

    Args:
        n: number of channels (>= 1).
        bandwidth_rad_s: w [rad/s], > 0: the triple pole of the observer. Default 50.

    Raises:
        ConfigError: if n is not a positive integer or w is not finite and positive.
    """

    def __init__(self, n: int, bandwidth_rad_s: float = 50.0):
        if int(n) != n or n < 1:
            raise ConfigError(f"ObserverDifferentiator: n must be a positive integer, got {n!r}")
        w = bandwidth_rad_s
        if isinstance(w, bool) or not (np.isfinite(w) and w > 0):
            raise ConfigError(
                f"ObserverDifferentiator: bandwidth_rad_s must be finite and > 0, got {w!r}"
            )
        self.n = int(n)
        self.n_states = 3 * self.n
        self.bandwidth_rad_s = float(w)
        #: (l1, l2, l3) = (3 w, 3 w^2, w^3): the gain arguments of ``observer_derivative``.
        self.kernel_params = (3.0 * w, 3.0 * w * w, float(w) ** 3)

    def _split(self, xf: np.ndarray):
        n = self.n
        return xf[:n], xf[n : 2 * n], xf[2 * n :]

    def x0(self, value0: np.ndarray | None = None, rate0: np.ndarray | None = None) -> np.ndarray:
        """Initial state ``[x1, x2, x3]``, shape (3 n,): value0 and rate0 (default 0), x3 = 0."""
        xf = np.zeros(self.n_states)
        if value0 is not None:
            xf[: self.n] = self._check(value0, "value0")
        if rate0 is not None:
            xf[self.n : 2 * self.n] = self._check(rate0, "rate0")
        return xf

    def _rates(self, xf: np.ndarray, u: np.ndarray) -> np.ndarray:
        """(3, n): ``observer_derivative`` of every channel."""
        x1, x2, x3 = self._split(np.asarray(xf, dtype=float))
        u = np.broadcast_to(np.asarray(u, dtype=float), x1.shape)
        return np.array(
            [observer_derivative(float(a), float(b), float(c), float(d), *self.kernel_params)
             for a, b, c, d in zip(x1, x2, x3, u, strict=True)]
        ).T

    def derivative(self, xf: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``[x2 + l1 e, x3 + l2 e, l3 e]`` with ``e = u - x1``, shape (3 n,)."""
        return self._rates(xf, u).reshape(-1)

    def outputs(
        self, xf: np.ndarray, u: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(value, rate, accel) = (x1, x2 + l1 e, x3 + l2 e), each (n,); rate and accel
        depend on the current input u."""
        rates = self._rates(xf, u)
        return np.array(xf[: self.n], dtype=float), rates[0], rates[1]

    def value(self, xf: np.ndarray) -> np.ndarray:
        """Observed value x1, (n,)."""
        return xf[: self.n].copy()

    def rate(self, xf: np.ndarray) -> np.ndarray:
        """Observed first derivative x2 (without the input correction l1 e), (n,)."""
        return xf[self.n : 2 * self.n].copy()

    def _check(self, arr, name: str) -> np.ndarray:
        return channel_vector(arr, self.n, f"ObserverDifferentiator.{name}")
