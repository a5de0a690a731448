"""What the claims measure on a run: windowed errors, estimates against the truth, settling.

Every function takes the kept arrays of one run (``RunData.arrays``, the names of
result.npz) and returns plain floats; an empty window gives NaN. Windows of a figure-8
run of length T with settle time 10 s: W1 = [10, (10 + T)/2), W2 = [(10 + T)/2, T]
(periods 2 and 3 of the thesis figure-8 for T = 30 s).
"""

from __future__ import annotations

import math

import numpy as np

from sim.studies.compare import error_sum
from sim.studies.reproduce.setups import decay_rate, time_below
from sim.studies.reproduce.verdict import fmt as fmt3
from uam_pin.rotations import wrap, wrap_angles

__all__ = ["SETTLE", "pos_error", "yaw_error", "windows", "wmax", "wmean", "at", "settle_time",
           "att_error", "J_error", "envelope_windows", "predicted_time", "integral_sum",
           "time_below", "decay_rate", "fmt3", "wrap"]  # fmt: skip

#: Start of the steady-state windows [s] (the scenarios' settle_time; Sec. 3.3 "after 10 s").
SETTLE = 10.0


def pos_error(a: dict) -> np.ndarray:
    """|p - p_d| [m] at every sample."""
    return np.linalg.norm(a["p_ned"] - a["p_ref_ned"], axis=1)


def yaw_error(a: dict) -> np.ndarray:
    """|psi - psi_d| [rad], wrapped."""
    return np.abs(wrap_angles(a["eta"][:, 2] - a["psi_ref"]))


def windows(t: np.ndarray, settle: float = SETTLE) -> tuple[np.ndarray, np.ndarray]:
    """Masks of W1 and W2 (module docstring)."""
    mid = 0.5 * (settle + float(t[-1])) if len(t) else settle
    return (t >= settle) & (t < mid), t >= mid


def _masked(x: np.ndarray, mask: np.ndarray, fn) -> float:
    return float(fn(x[mask], axis=0).max()) if np.any(mask) else math.nan


def wmax(x: np.ndarray, mask: np.ndarray) -> float:
    """max of x (or of each column, then the largest) over the mask; NaN if empty."""
    return _masked(np.abs(x), mask, np.max)


def wmean(x: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Column means over the mask (NaN if empty)."""
    return x[mask].mean(axis=0) if np.any(mask) else np.full(x.shape[1:], math.nan)


def at(t: np.ndarray, x: np.ndarray, when: float):
    """x at the sample nearest to ``when`` [s] (NaN if the run ended before it)."""
    if len(t) == 0 or when > t[-1] + 1e-9:
        return math.nan
    return x[int(np.argmin(np.abs(t - when)))]


def settle_time(t: np.ndarray, e: np.ndarray, tol: float) -> float:
    """The time after which e stays below tol to the end (NaN if it ends above)."""
    v = time_below(t, e, tol)
    return math.nan if v is None else v


def att_error(a: dict) -> np.ndarray:
    """Inner-loop attitude error [rad]: max of |(phi, theta) - (phi_d, theta_d)| (IOABSC's
    filtered command) and the wrapped yaw error, per sample."""
    rp = np.abs(a["eta"][:, :2] - a["est_phi_theta_d"]).max(axis=1)
    return np.maximum(rp, yaw_error(a))


def J_error(a: dict) -> np.ndarray:
    """||J_hat - J||_F [kg m^2] against the truth, per sample."""
    return np.linalg.norm(a["est_J_hat"] - a["truth_J"], axis=(1, 2))


def envelope_windows(t: np.ndarray, e: np.ndarray, period: float = 10.0):
    """(window ends [s], max of e in each full window of ``period``) from t = 0."""
    n = int(np.floor(t[-1] / period + 1e-9))
    ends = np.arange(1, n + 1) * period
    vals = np.array([e[(t > w - period) & (t <= w + 1e-9)].max() for w in ends])
    return ends, vals


def predicted_time(t: np.ndarray, e: np.ndarray, tol: float, period: float = 10.0):
    """When the 10-s envelope of e reaches ``tol`` if it keeps decaying as over the second
    half of the run (least-squares fit of its log) [s]; inf if it does not decay or would
    take more than ten times the run (our rule for ``--quick``). Returns (time, rate [1/s])."""
    ends, vals = envelope_windows(t, e, period)
    half = ends > 0.5 * float(t[-1])
    if np.count_nonzero(half) < 3:
        return math.inf, math.nan
    x, y = ends[half], np.log(vals[half])
    rate = float(np.polyfit(x, y, 1)[0])
    if not rate < 0.0:
        return math.inf, rate
    when = float(x[-1] + (math.log(tol) - y[-1]) / rate)
    return (when if when <= 10.0 * float(t[-1]) else math.inf), rate


def integral_sum(a: dict, t0: float = 0.0) -> float:
    """int_{t0}^T (|e1| + |e2| + |e3|) dt [m s] (Fig. 5.21's curve, integrated)."""
    s, cum = error_sum(a)
    t = a["t"]
    if len(t) < 2 or t0 >= t[-1]:
        return math.nan
    i = int(np.searchsorted(t, t0))
    return float(cum[-1] - cum[i])
