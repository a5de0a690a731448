"""IOABSC full cascade on the nominal plant: what limits the tracking error on the figure-8.

Two causes add up (measurements in docs/tracking.md):

- the attitude-command differentiator. With exact, non-adapting estimates the cascade
  still lags: the 50 rad/s low-pass differentiator leaves a floor of ~1.2e-2 m on the
  thesis figure-8, the third-order observer differentiator (``differentiator="observer"``,
  controllers/observer_differentiator.py) ~2e-5 m;
- the outer-loop adaptation. With the Table 4.3 gains the planar figure-8 barely separates
  a from d_f3 (eq. 4.22 measure ~0.08 per 10 s, tests/controllers/test_ioabsc_convergence.py),
  so the a_hat error, and with it the position error, decays with a time constant of
  minutes.
"""

from __future__ import annotations

import numpy as np
import pytest

from controllers.ioabsc import IOABSC
from sim.references.vehicle import Figure8
from sim.studies.reproduce.setups import IOABSC_A as A_TRUE
from sim.studies.reproduce.setups import IOABSC_J as J_TRUE
from sim.studies.reproduce.setups import IOABSC_M as M_TRUE
from sim.studies.reproduce.setups import errors, exact_model_floor, ioabsc_cascade
from uam_pin.errors import ConfigError


def _errors(out, ref):
    e = errors(ref, out)
    return e["t"], e["e_p"], e["e_psi"]


def _exact_model_floor(differentiator: str) -> float:
    """Max |p - p_d| on [6, 12] s with exact, frozen estimates, from the reference start."""
    out = exact_model_floor(differentiator)
    assert out["status"] == "completed"
    t, e_p, _ = _errors(out, Figure8())
    return float(np.max(e_p[t >= 6.0]))


def test_differentiator_lag_floor_low_pass_vs_observer(capsys):
    """Exact model, no adaptation: the low-pass differentiator's lag alone keeps the error
    near 1e-2 m (measured 1.24e-2); the observer differentiator brings it below 1e-4 m
    (measured 2.0e-5), so it is not what limits the cascade any more."""
    low_pass = _exact_model_floor("lowpass")
    observer = _exact_model_floor("observer")
    assert low_pass > 5e-3, low_pass
    assert observer < 1e-4, observer
    with capsys.disabled():
        print(f"\n[IOABSC lag floor, exact model] low-pass {low_pass:.2e} m, "
              f"observer {observer:.2e} m")


@pytest.mark.parametrize("bad", [{"differentiator": "kalman"},
                                 {"differentiator": "observer", "tilt_max": 0.5}])
def test_differentiator_option_is_checked(bad):
    with pytest.raises(ConfigError, match="ioabsc: option"):
        IOABSC(M_TRUE, J_TRUE, **bad)


def test_full_cascade_with_observer_from_the_thesis_start(capsys):
    """Sec. 4.4 start (3 m and 2.36 rad of yaw off, a_hat(0) = 1/(0.7 m), J_v_hat(0) = 0.6 J_v,
    unknown d_f, d_tau), Table 4.3 gains, observer differentiator: yaw error below 1e-3 rad
    from t = 4.55 s (5.98e-4 rad on [15, 30] s, the J_v_hat error); position error
    1.9e-2 m on [10, 20] s and 8.1e-3 m on [20, 30] s, decaying with the outer-loop
    adaptation (it stays below 1e-3 m from t = 989.6 s in the 2500-s run of
    docs/tracking.md)."""
    ref = Figure8()
    out = ioabsc_cascade("observer", 30.0)
    assert out["status"] == "completed"
    t, e_p, e_psi = _errors(out, ref)
    assert np.max(e_p[t < 5.0]) > 1.0 and np.max(e_psi[t < 5.0]) > 2.0  # the far start
    assert np.max(e_psi[t >= 6.0]) < 1e-3
    mid, late = np.max(e_p[(t >= 10.0) & (t < 20.0)]), np.max(e_p[t >= 20.0])
    assert late < 1e-2 and late < 0.6 * mid, (mid, late)
    est = out["estimates"]
    assert np.all(np.abs(est["a_hat"] - A_TRUE) < 0.5 * A_TRUE)
    assert np.all(np.linalg.norm(est["d_tau_hat"], axis=1) < 5.0)
    t_psi = t[np.nonzero(e_psi > 1e-3)[0][-1] + 1]
    with capsys.disabled():
        print(f"\n[IOABSC cascade, observer] yaw < 1e-3 rad from t = {t_psi:.2f} s; max |e_p| "
              f"[10, 20] s {mid:.2e} m, [20, 30] s {late:.2e} m")
