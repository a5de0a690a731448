"""The Ch. 5 designs in the full simulator: FULL_SIMULATOR_GAINS and the anti-windup bounds.

With the so101 arm on figure8-moving-arm the yaw torque the rotors can give
(0.28 N m, yaw is given up first by the allocation) is used up by the 0.2 N m
yaw disturbance and the arm's reaction: yaw tracking is lost for every
controller (geometric included). Before the bounds tested here, the integrators
that see the undelivered yaw torque wound up (absc-modified: omega_d_3 -> -52
rad/s, J_zz_hat 0.04 -> 1.5 kg m^2; dobsc: d_tau_hat_3 -> 4000 N m) and the
vehicle flipped at 4-6 s. See docs/errata/ch5.md § Full-simulator gains.
"""

from __future__ import annotations

import numpy as np
import pytest

from controllers import make_controller
from controllers.absc import ABSC
from controllers.absc_modified import ABSCModified
from controllers.akbsc import AKBSC
from controllers.backstepping_common import FULL_SIMULATOR_GAINS, inertia_box
from controllers.bounds import project_interval
from controllers.dobsc import DOBSC
from controllers.regressors import Jv_from_J
from uam_pin.frames import R_from_euler_zyx
from uam_pin.types import Reference, Truth, VehicleState

M = 1.9
J_NOM = np.diag([0.035, 0.035, 0.052])
N_STEPS = 4000  # 4 s of the controller alone at 1 kHz
CH5 = ["absc", "absc-modified", "akbsc", "udbsc", "dobsc"]


def _hover_ref(t: float) -> Reference:
    z = np.zeros(3)
    return Reference(p=np.array([0.0, 0.0, -1.0]), v=z, a=z, j=z, s=z, psi=0.0, psi_dot=0.0,
                     psi_ddot=0.0)


def _spinning_state(yaw_rate: float) -> VehicleState:
    """At the reference position, level, spinning in yaw (yaw authority lost)."""
    return VehicleState(p=np.array([0.0, 0.0, -1.0]), v=np.zeros(3), R=R_from_euler_zyx(
        np.array([0.05, -0.03, 1.0])), omega=np.array([0.1, -0.1, yaw_rate]))


def test_full_simulator_gains_are_valid_for_each_design():
    for name, gains in FULL_SIMULATOR_GAINS.items():
        assert name in CH5
        make_controller(name, M, J_NOM, gains=gains)  # unknown key / bad value would raise


def test_inertia_box_contains_nominal_and_initial_estimate_and_bounds_moments():
    Jv = Jv_from_J(J_NOM + 0.002 * (np.ones((3, 3)) - np.eye(3)))
    lo, hi = inertia_box(Jv, 0.6 * Jv, 4.0)
    assert np.all(lo <= 0.6 * Jv) and np.all(0.6 * Jv <= hi)
    assert np.all(lo <= Jv) and np.all(Jv <= hi)
    np.testing.assert_allclose(lo[:3], Jv[:3] / 4.0)
    np.testing.assert_allclose(hi[:3], 4.0 * Jv[:3])
    rate, acted = project_interval(hi.copy(), np.ones(6), lo, hi, True)
    assert acted and np.all(rate == 0.0)
    rate, acted = project_interval(hi.copy(), -np.ones(6), lo, hi, True)
    assert not acted and np.all(rate == -1.0)


@pytest.mark.parametrize("cls", [ABSC, ABSCModified])
def test_inertia_estimate_stays_in_its_box_while_yaw_cannot_be_tracked(cls):
    """Euler-integrate the controller alone at a state spinning 6 rad/s in yaw (the so101 case).

    Without the box the gradient law J_v_hat_dot = -Gamma Y^T z4 grows J_zz_hat
    without bound (measured 0.04 -> 1.5 kg m^2 in 5 s in the simulator).
    """
    y = _spinning_state(6.0)
    dt = 1e-3
    free = cls(M, J_NOM, projection=False)  # the unprojected law does leave the box
    xf = free.x0()
    for k in range(N_STEPS):
        xf = xf + dt * free.derivative(k * dt, xf, y, _hover_ref(k * dt))
    assert np.any(xf[5:11] > free.J_v_hi) or np.any(xf[5:11] < free.J_v_lo)
    c = cls(M, J_NOM)
    xc = c.x0()
    for k in range(N_STEPS):
        xc = c.post_step(k * dt, xc + dt * c.derivative(k * dt, xc, y, _hover_ref(k * dt)))
    assert np.all(xc[5:11] >= c.J_v_lo - 1e-12) and np.all(xc[5:11] <= c.J_v_hi + 1e-12)
    assert np.all(np.isfinite(xc))
    # the raw law did push outwards: the estimate sits on a bound, and the box acted
    on_bound = np.isclose(xc[5:11], c.J_v_lo) | np.isclose(xc[5:11], c.J_v_hi)
    assert np.any(on_bound)
    assert float(xc[-1]) > 0.5  # proj_d_time [s]


def test_absc_modified_integrated_omega_d_is_bounded():
    c = ABSCModified(M, J_NOM)
    xc = c.x0()
    y = _spinning_state(6.0)
    dt = 1e-3
    for k in range(N_STEPS):
        xc = c.post_step(k * dt, xc + dt * c.derivative(k * dt, xc, y, _hover_ref(k * dt)))
    assert np.all(np.abs(xc[14:17]) <= c.omega_d_max + 1e-12)
    assert abs(xc[16]) == pytest.approx(c.omega_d_max)  # yaw command wound up to the bound


def test_dobsc_disturbance_estimates_stay_in_their_boxes_when_torque_is_not_delivered():
    """The ESO is fed the commanded torque; if the rotors deliver none of the yaw, it must not
    attribute the whole undelivered torque to D_tau without bound (measured 4000 N m)."""
    y = _spinning_state(6.0)
    dt = 1e-3
    free = DOBSC(M, J_NOM, projection=False)
    xf = free.x0()
    for k in range(N_STEPS):
        xf = xf + dt * free.derivative(k * dt, xf, y, _hover_ref(k * dt))
    assert abs(xf[13]) > 10.0 * free.d_tau_max  # winds up without the box
    c = DOBSC(M, J_NOM)
    xc = c.x0()
    for k in range(N_STEPS):
        xc = c.post_step(k * dt, xc + dt * c.derivative(k * dt, xc, y, _hover_ref(k * dt)))
    assert np.all(np.abs(xc[11:14]) <= c.d_tau_max + 1e-12)
    assert np.all(np.abs(xc[5:8]) <= c.d_f_max + 1e-12)
    assert abs(xc[13]) == pytest.approx(c.d_tau_max)


def test_akbsc_cancels_the_known_disturbance_inside_its_box_only():
    c = AKBSC(M, J_NOM)
    truth = Truth(m=M, J=J_NOM, d_f=np.array([0.1, -7.0, 0.2]),
                  d_tau=np.array([0.3, -9.0, 0.1]))
    y = _spinning_state(0.0)
    _, d_f_c, d_tau_c = c.model(0.0, c.x0(), y, _hover_ref(0.0), truth)[1:]
    np.testing.assert_allclose(d_f_c, [0.1, -c.d_f_max, 0.2])
    np.testing.assert_allclose(d_tau_c, [0.3, -c.d_tau_max, 0.1])
    free = AKBSC(M, J_NOM, projection=False)
    np.testing.assert_allclose(free.model(0.0, free.x0(), y, _hover_ref(0.0), truth)[3],
                               truth.d_tau)


@pytest.mark.parametrize("controller", CH5)
def test_ch5_designs_fly_figure8_moving_arm_with_so101(controller, tmp_path):
    """Smoke: 3 s of figure8-moving-arm with the so101 arm, FULL_SIMULATOR_GAINS applied."""
    from sim.app.run import execute, resolve_config
    from sim.io.run_folder import load_run

    cfg = resolve_config(
        "figure8-moving-arm", {"controller": controller, "arm": "so101", "duration": 3.0}, None
    )
    outcome = execute(cfg, tmp_path / "r", plots=False, replay=False, progress=False)
    assert outcome.status == "completed", outcome.reason
    _, arrays, _, _ = load_run(tmp_path / "r", with_uam=False)
    err = np.linalg.norm(arrays["p_ned"] - arrays["p_ref_ned"], axis=1)
    assert np.all(np.isfinite(err)) and err.max() < 4.0  # starts 3 m off
    tilt = np.degrees(np.arccos(np.clip(np.cos(arrays["eta"][:, 0]) * np.cos(arrays["eta"][:, 1]),
                                        -1, 1)))
    assert tilt.max() < 60.0


def test_akbsc_truth_lowpass_is_a_first_order_filter_and_off_by_default():
    truth = Truth(m=M, J=J_NOM, d_f=np.array([0.1, -7.0, 0.2]), d_tau=np.array([0.3, -9.0, 0.1]))
    y = _spinning_state(0.0)
    exact = AKBSC(M, J_NOM)
    assert exact.truth_lowpass_s == 0.0 and exact.x0().shape == (2,)  # thesis-exact path
    assert "truth_lowpass_s" in FULL_SIMULATOR_GAINS["akbsc"]
    T = 0.02
    c = AKBSC(M, J_NOM, gains={"truth_lowpass_s": T})
    xc = c.x0()
    assert xc.shape == (8,)
    dt = 1e-4
    for k in range(round(T / dt)):  # one time constant
        xc = xc + dt * c.derivative(k * dt, xc, y, _hover_ref(k * dt), truth)
    known = np.concatenate([np.clip(truth.d_f, -c.d_f_max, c.d_f_max),
                            np.clip(truth.d_tau, -c.d_tau_max, c.d_tau_max)])
    np.testing.assert_allclose(xc[2:8], (1.0 - np.exp(-1.0)) * known, rtol=2e-3)
    _, _, d_f_c, d_tau_c = c.model(0.0, xc, y, _hover_ref(0.0), truth)  # the law sees x
    np.testing.assert_allclose(np.concatenate([d_f_c, d_tau_c]), xc[2:8])
    with pytest.raises(Exception, match="truth_lowpass_s"):
        AKBSC(M, J_NOM, gains={"truth_lowpass_s": -1.0})


def test_akbsc_truth_lowpass_breaks_the_so101_cancellation_loop():
    """Hover with the moving so101 arm, 1.5 s: without the low-pass the one-sample-old
    cancellation of the arm's reaction chatters (measured 5.9 N m of roll/pitch torque
    asked for, the rotors have 2.8 N m); with it the command stays at 0.23 N m."""
    from sim.app.run import resolve_config
    from sim.scenarios.build import build

    peaks = {}
    for T in (0.0, 0.02):
        cfg = resolve_config(
            "hover",
            {"arm": "so101", "controller": "akbsc", "duration": 1.5},
            None,
            {"arm_reference": "moving", "gains": {"gamma4": 50.0, "truth_lowpass_s": T}},
        )
        setup = build(cfg)
        res = setup.run()
        assert res.status == "completed"
        peaks[T] = float(np.abs(res.arrays["tau_cmd_frd"][:, :2]).max())
    assert peaks[0.0] > 4.0, peaks
    assert peaks[0.02] < 1.0, peaks
