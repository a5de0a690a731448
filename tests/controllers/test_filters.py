"""Tests of the second-order low-pass differentiator (controllers/filters.py)."""

from __future__ import annotations

import numpy as np
import pytest

from controllers.filters import LowPassDifferentiator
from controllers.observer_differentiator import ObserverDifferentiator
from uam_pin.errors import ConfigError


def _run(filt: LowPassDifferentiator, u_fn, t_final: float, dt: float):
    """RK4 of the filter ODE on input u_fn(t); returns t and (value, rate, accel) samples."""
    n_steps = int(round(t_final / dt))
    xf = filt.x0(u_fn(0.0))
    ts = np.arange(n_steps + 1) * dt
    out = np.zeros((n_steps + 1, 3, filt.n))
    for k, t in enumerate(ts):
        out[k] = filt.outputs(xf, u_fn(t))
        if k == n_steps:
            break
        k1 = filt.derivative(xf, u_fn(t))
        k2 = filt.derivative(xf + 0.5 * dt * k1, u_fn(t + 0.5 * dt))
        k3 = filt.derivative(xf + 0.5 * dt * k2, u_fn(t + 0.5 * dt))
        k4 = filt.derivative(xf + dt * k3, u_fn(t + dt))
        xf = xf + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ts, out


W = np.array([2.0, 3.0])  # input frequencies of the two channels [rad/s]


def _sine(t):
    return np.sin(W * t)


def _errors(bandwidth: float) -> np.ndarray:
    filt = LowPassDifferentiator(2, bandwidth_rad_s=bandwidth)
    ts, out = _run(filt, _sine, t_final=4.0, dt=1e-3)
    keep = ts > 2.0  # after the transient (slowest pole 10 rad/s -> e^-20)
    t = ts[keep][:, None]
    exact = [np.sin(W * t), W * np.cos(W * t), -(W**2) * np.sin(W * t)]
    return np.array([np.abs(out[keep, i] - exact[i]).max() for i in range(3)])


def test_error_shrinks_with_bandwidth():
    """Value, rate and accel errors on a sinusoid fall as the bandwidth grows (~ 1/omega_n)."""
    errs = np.array([_errors(b) for b in (10.0, 50.0, 250.0)])
    assert np.all(np.diff(errs, axis=0) < 0), errs
    # phase lag 2 zeta w / omega_n: a 5x bandwidth cuts every error by at least 4x
    assert np.all(errs[1] < errs[0] / 4) and np.all(errs[2] < errs[1] / 4), errs
    # at the default 50 rad/s: rate error <= 2 * 2 zeta w^2/omega_n-ish (w = 3 rad/s)
    assert errs[1, 1] < 2 * 2 * 3.0**2 / 50.0


def test_steady_state_matches_transfer_function():
    """value = |H(jw)| sin(wt + arg H), H = wn^2/(s^2 + 2 zeta wn s + wn^2), per channel."""
    wn, zeta = 20.0, 0.7
    filt = LowPassDifferentiator(2, bandwidth_rad_s=wn, damping=zeta)
    ts, out = _run(filt, _sine, t_final=3.0, dt=1e-3)
    H = wn**2 / ((1j * W) ** 2 + 2 * zeta * wn * (1j * W) + wn**2)
    t = ts[-1]
    for i, s_pow in enumerate((1.0, 1j * W, (1j * W) ** 2)):
        G = s_pow * H
        expected = np.abs(G) * np.sin(W * t + np.angle(G))
        np.testing.assert_allclose(out[-1, i], expected, atol=1e-6)


def test_outputs_are_derivatives_of_each_other():
    """d/dt value == rate and d/dt rate == accel along the filter's own trajectory."""
    filt = LowPassDifferentiator(2, bandwidth_rad_s=50.0)
    dt = 1e-4
    ts, out = _run(filt, _sine, t_final=0.5, dt=dt)
    sl = slice(1000, -5)  # skip the start-up (third derivative ~ wn^2 w, dt^2 error too big)
    np.testing.assert_allclose(np.gradient(out[:, 0], dt, axis=0)[sl], out[sl, 1], atol=1e-7)
    np.testing.assert_allclose(np.gradient(out[:, 1], dt, axis=0)[sl], out[sl, 2], atol=5e-5)


def test_constant_input_is_fixed_point():
    filt = LowPassDifferentiator(3)
    xf = filt.x0([1.0, -2.0, 0.5])
    np.testing.assert_array_equal(filt.derivative(xf, np.array([1.0, -2.0, 0.5])), 0.0)
    assert filt.n_states == 6


def test_limits_bound_value_and_rate_and_are_inactive_when_not_reached():
    """Command filter with max_value / max_rate: a step of 1 gives |x1| <= 0.5, |x2| <= 2;
    on a small sinusoid the limited filter equals the linear one."""
    lim = LowPassDifferentiator(2, bandwidth_rad_s=50.0, max_value=0.5, max_rate=2.0)
    _, out = _run(lim, lambda t: np.array([1.0, -1.0]) * (t > 0.01), t_final=2.0, dt=1e-3)
    assert np.max(np.abs(out[:, 0])) <= 0.5 + 1e-9 and np.max(np.abs(out[:, 1])) <= 2.0 + 1e-9
    np.testing.assert_allclose(out[-1, 0], [0.5, -0.5], atol=1e-6)
    lin = LowPassDifferentiator(2, bandwidth_rad_s=50.0)
    small = lambda t: 0.1 * np.sin(W * t)  # noqa: E731  (rate 0.3 < 2, value 0.1 < 0.5)
    _, a = _run(lim, small, t_final=1.0, dt=1e-3)
    _, b = _run(lin, small, t_final=1.0, dt=1e-3)
    np.testing.assert_allclose(a, b, atol=1e-14)


@pytest.mark.parametrize("kw", [{"bandwidth_rad_s": 0.0}, {"damping": -1.0},
                                {"bandwidth_rad_s": np.nan}, {"max_rate": 0.0},
                                {"max_value": -1.0}])
def test_bad_parameters_raise(kw):
    with pytest.raises(ConfigError):
        LowPassDifferentiator(2, **kw)


def _observer_errors(bandwidth: float) -> np.ndarray:
    filt = ObserverDifferentiator(2, bandwidth_rad_s=bandwidth)
    ts, out = _run(filt, _sine, t_final=4.0, dt=1e-3)
    keep = ts > 2.0
    t = ts[keep][:, None]
    exact = [np.sin(W * t), W * np.cos(W * t), -(W**2) * np.sin(W * t)]
    return np.array([np.abs(out[keep, i] - exact[i]).max() for i in range(3)])


def test_observer_errors_are_higher_order():
    """Third-order observer on sinusoids: value and rate errors fall ~ (w/omega)^3, accel
    ~ (w/omega)^2 (transfer functions of controllers/observer_differentiator.py), and every
    error is far below the second-order filter's at the same bandwidth."""
    e25, e100 = _observer_errors(25.0), _observer_errors(100.0)
    ratio = e25 / e100  # 4x bandwidth: 64x for order 3, 16x for order 2
    assert ratio[0] > 40 and ratio[1] > 40, ratio
    assert 10 < ratio[2] < 25, ratio
    # leading terms at w = 3 rad/s, omega = 25: |s^3/D| ~ (w/omega)^3, |s^4(s+3 omega)/D| / w^2
    f = 3.0 / 25.0
    assert e25[0] == pytest.approx(f**3, rel=0.1)
    assert e25[2] / 9.0 == pytest.approx(3 * f**2, rel=0.1)
    assert np.all(e25 < _errors(25.0) / 5), (e25, _errors(25.0))


def test_observer_tracks_a_quadratic_exactly():
    """u = c0 + c1 t + c2 t^2 (a polynomial of the observer's model order): after the
    transient value, rate and accel are exact to rounding."""
    c = np.array([[0.3, -1.0], [2.0, 0.5], [-0.7, 1.5]])  # rows: c0, c1, c2
    filt = ObserverDifferentiator(2, bandwidth_rad_s=20.0)
    ts, out = _run(filt, lambda t: c[0] + c[1] * t + c[2] * t * t, t_final=4.0, dt=1e-3)
    t = ts[-1]
    exact = [c[0] + c[1] * t + c[2] * t * t, c[1] + 2 * c[2] * t, 2 * c[2]]
    for i in range(3):
        np.testing.assert_allclose(out[-1, i], exact[i], atol=1e-9)


@pytest.mark.parametrize("kw", [{"n": 0}, {"n": 2, "bandwidth_rad_s": -1.0},
                                {"n": 2, "bandwidth_rad_s": float("nan")}])
def test_observer_rejects_bad_parameters(kw):
    with pytest.raises(ConfigError, match="ObserverDifferentiator"):
        ObserverDifferentiator(**kw)
