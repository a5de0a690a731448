"""Tests of IOABSC (controllers/ioabsc.py) on the nominal plant of the Ch. 4 proofs.

Plant: sim/nominal_plant.py (bare rigid vehicle, constant unknown a, J, d_f, d_tau, no
saturation, controller states inside the plant's RK4). Integration tolerances:
RK4 with dt = 5e-3 (outer loop, slowest-fastest poles 1..50 rad/s) or 1e-3 (inner loop,
fastest pole k_omega / J_min ~ 150 rad/s, |lambda dt| = 0.15) has a local error
~ (|lambda| dt)^5 / 120 < 1e-6 per step relative, so a Lyapunov function whose exact
derivative is <= 0 may rise by at most ~1e-9 of its value per step; the tests allow
1e-8 V(0) and also check the exact balance V(t) - V(0) = -int D dt (D the dissipation).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import cumulative_simpson

from controllers import make_controller
from controllers.ioabsc import DEFAULT_GAINS, IOABSC, force_to_thrust_attitude
from controllers.regressors import Jv_from_J
from sim.plants.rigid import RigidCase, run_rigid
from sim.references.vehicle import Figure8, Hover
from uam_pin.errors import ConfigError
from uam_pin.frames import R_from_euler_zyx, W_of_eta, euler_zyx_from_R
from uam_pin.model import GRAVITY
from uam_pin.types import Truth, VehicleState

E3 = np.array([0.0, 0.0, 1.0])
M_TRUE = 1.8  # thesis vehicle 1.6 kg + two 0.1 kg links
J_TRUE = np.array([[0.035, 0.001, -0.002], [0.001, 0.040, 0.0015], [-0.002, 0.0015, 0.055]])
D_F = np.array([0.2, 0.2, 0.2]) / M_TRUE  # tau_ext,p = 0.2 N per axis (Sec. 4.4) [m/s^2]
D_TAU = np.array([0.2, 0.2, 0.2])  # tau_ext,eta (Sec. 4.4) [N m]
P0 = np.array([-2.0, 2.0, 0.0])  # Sec. 4.4


def _z_outer(out, ref, k1):
    p_d = np.array([ref(t).p for t in out["t"]])
    v_d = np.array([ref(t).v for t in out["t"]])
    z1 = out["p"] - p_d
    return z1, out["v"] - v_d + k1 * z1


# ----------------------------------------------------------------------------- eq. 4.4
@pytest.mark.parametrize("seed", range(10))
def test_force_to_thrust_attitude_inverts_u_R_e3(seed):
    """eq. 4.4: (u, phi, theta) recovered from F = u R(phi, theta, psi) e3."""
    rng = np.random.default_rng(seed)
    phi, theta, psi = rng.uniform(-1.2, 1.2), rng.uniform(-1.2, 1.2), rng.uniform(-3, 3)
    u = rng.uniform(1.0, 30.0)
    F = u * R_from_euler_zyx(np.array([phi, theta, psi])) @ E3
    np.testing.assert_allclose(force_to_thrust_attitude(F, psi), (u, phi, theta), atol=1e-12)


# ------------------------------------------------------------------ construction, x0
def test_initial_state_of_section_4_4_and_config_errors():
    ctl = make_controller("ioabsc", M_TRUE, J_TRUE)
    assert isinstance(ctl, IOABSC)
    est = ctl.estimates(ctl.x0())
    assert est["a_hat"] == pytest.approx(1.0 / (0.7 * M_TRUE))
    np.testing.assert_allclose(est["J_v_hat"], 0.6 * Jv_from_J(J_TRUE))
    np.testing.assert_allclose(est["J_hat"], 0.6 * J_TRUE)
    np.testing.assert_array_equal(est["d_f_hat"], 0.0)
    np.testing.assert_array_equal(est["d_tau_hat"], 0.0)
    assert ctl.gains["lambda"] == 0.0055 and ctl.gains["k_omega"] == 5.0  # Table 4.3
    assert set(ctl.gains) == set(DEFAULT_GAINS)
    with pytest.raises(ConfigError, match="k3"):
        IOABSC(M_TRUE, J_TRUE, gains={"k3": 1.0})
    with pytest.raises(ConfigError, match="lambda"):
        IOABSC(M_TRUE, J_TRUE, gains={"lambda": -1.0})
    with pytest.raises(ConfigError, match="bandwith"):
        IOABSC(M_TRUE, J_TRUE, bandwith=10.0)


def test_hover_equilibrium_with_true_estimates():
    """At the reference with a_hat = a, d_hat = d: xc_dot = 0, u = m |g e3 + d_f|, tau cancels."""
    ctl = IOABSC(M_TRUE, J_TRUE)
    xc = ctl.x0()
    xc[0], xc[1:4], xc[4:10], xc[10:13] = 1 / M_TRUE, D_F, Jv_from_J(J_TRUE), D_TAU
    ref = Hover(p_ned=(0.0, 0.0, -1.0), psi=0.0)
    r = ref(0.0)
    u, phi, theta = force_to_thrust_attitude(M_TRUE * (GRAVITY * E3 + D_F), 0.0)
    xc[13:15] = [phi, theta]  # filter at rest at the command
    y = VehicleState(p=r.p, v=np.zeros(3), R=R_from_euler_zyx(np.array([phi, theta, 0.0])),
                     omega=np.zeros(3))
    np.testing.assert_allclose(ctl.derivative(0.0, xc, y, r), 0.0, atol=1e-12)
    cmd = ctl.output(0.0, xc, y, r)
    assert cmd.u == pytest.approx(u)
    np.testing.assert_allclose(cmd.tau_frd, -D_TAU, atol=1e-12)  # tau + d_tau = 0
    V = ctl.lyapunov(0.0, xc, y, r, Truth(m=M_TRUE, J=J_TRUE, d_f=D_F, d_tau=D_TAU))
    assert V == pytest.approx(0.0, abs=1e-20)


# ---------------------------------------------------------------- outer loop, V_2
class PrintedOuterLaws(IOABSC):
    """eq. 4.14 exactly as printed, i.e. on the errors: a_tilde_dot = -lambda z2'F,
    d_f_tilde_dot = k_df z2, hence a_hat_dot = +lambda z2'F, d_f_hat_dot = -k_df z2."""

    def derivative(self, t, xc, y, r, truth=None):
        xd = super().derivative(t, xc, y, r, truth)
        xd[0:4] *= -1.0
        return xd


def _outer_run(cls, t_final=8.0, dt=5e-3, **options):
    ref = Figure8()
    ctl = cls(M_TRUE, J_TRUE, **({"thesis_exact": True} | options))
    out = run_rigid(
        RigidCase(ctl, ref, a=1 / M_TRUE, d_f=D_F, p0=P0, J=J_TRUE, d_tau=D_TAU, force_mode=True),
        t_final=t_final, dt=dt, V_method="lyapunov_outer",
    )
    return ctl, ref, out


def test_outer_V2_nonincreasing_with_perfect_inner_loop():
    """Theorem 4.2.1: V_2 (eq. 4.11) non-increasing, V_2_dot = -k1|z1|^2 - k2|z2|^2 (eq. 4.17)."""
    ctl, ref, out = _outer_run(IOABSC)
    V = out["V"]
    assert out["status"] == "completed"
    assert np.max(np.diff(V)) <= 1e-8 * V[0], np.max(np.diff(V))
    z1, z2 = _z_outer(out, ref, ctl.k1)
    D = ctl.k1 * np.sum(z1**2, axis=1) + ctl.k2 * np.sum(z2**2, axis=1)
    balance = V - V[0] + cumulative_simpson(D, x=out["t"], initial=0.0)
    assert np.max(np.abs(balance)) < 1e-6 * V[0], np.max(np.abs(balance))
    assert V[-1] < 0.5 * V[0]  # it did decrease substantially


def test_printed_outer_laws_make_V2_increase():
    """eq. 4.14 as printed (laws on a_tilde, d_f_tilde) violates eq. 4.17: V_2 rises."""
    _, _, out = _outer_run(PrintedOuterLaws, t_final=3.0)
    assert np.max(np.diff(out["V"])) > 1e-3 * out["V"][0]


# ---------------------------------------------------------------- inner loop, V_w,2
def _eta_ref(t):
    """Analytic attitude reference (eta_d, eta_d_dot, eta_d_ddot) [rad, rad/s, rad/s^2]."""
    eta = np.array([0.3 * np.sin(2 * t), 0.2 * np.cos(1.5 * t), 0.5 * np.sin(t)])
    eta_dot = np.array([0.6 * np.cos(2 * t), -0.3 * np.sin(1.5 * t), 0.5 * np.cos(t)])
    eta_ddot = np.array([-1.2 * np.sin(2 * t), -0.45 * np.cos(1.5 * t), -0.5 * np.sin(t)])
    return eta, eta_dot, eta_ddot


class PrintedInnerSigns(IOABSC):
    """eq. 4.43 read as laws on the errors: J_v_hat_dot = +Gamma Y'z, d_tau_hat_dot = -Ups z."""

    def derivative(self, t, xc, y, r, truth=None):
        xd = super().derivative(t, xc, y, r, truth)
        xd[4:13] *= -1.0
        return xd


def _inner_run(cls, t_final=2.5, dt=1e-3, **options):
    ctl = cls(M_TRUE, J_TRUE, attitude_reference=_eta_ref, **({"thesis_exact": True} | options))
    out = run_rigid(
        RigidCase(ctl, Hover(p_ned=(0.0, 0.0, -1.0)), a=1 / M_TRUE, J=J_TRUE, d_f=D_F, d_tau=D_TAU,
                  p0=[0.0, 0.0, -1.0], omega0=[0.5, -0.3, 0.2]),
        t_final=t_final, dt=dt, V_method="lyapunov_inner",
    )
    return ctl, out


def _z_inner(out, k_eta):
    z_eta = np.zeros((len(out["t"]), 3))
    z_omega = np.zeros_like(z_eta)
    for k, t in enumerate(out["t"]):
        eta_d, eta_d_dot, _ = _eta_ref(t)
        eta = euler_zyx_from_R(out["R"][k])
        z = eta - eta_d
        z[2] = (z[2] + np.pi) % (2 * np.pi) - np.pi
        z_eta[k] = z
        z_omega[k] = out["omega"][k] - W_of_eta(eta) @ (eta_d_dot - k_eta * z)
    return z_eta, z_omega


def test_inner_V_omega2_nonincreasing_with_exact_attitude_reference():
    """Theorem 4.3.1: V_w,2 (eq. 4.39, Upsilon^-1) non-increasing, rate -k_eta|z_eta|^2
    - k_omega|z_omega|^2 (eq. 4.44), with the corrected laws 4.43 and non-diagonal J."""
    ctl, out = _inner_run(IOABSC)
    V = out["V"]
    assert out["status"] == "completed"
    assert np.max(np.diff(V)) <= 1e-8 * V[0], np.max(np.diff(V))
    z_eta, z_omega = _z_inner(out, ctl.k_eta)
    D = ctl.k_eta * np.sum(z_eta**2, axis=1) + ctl.k_omega * np.sum(z_omega**2, axis=1)
    balance = V - V[0] + cumulative_simpson(D, x=out["t"], initial=0.0)
    # quadrature of D in the first fast transient (rate ~150 1/s) dominates the max error
    assert np.max(np.abs(balance)) < 1e-5 * V[0], np.max(np.abs(balance))
    assert abs(balance[-1]) < 1e-6 * V[0], balance[-1]
    # the printed V_w,2 (1/2 d_tau_tilde' Upsilon d_tau_tilde, eq. 4.39) is NOT monotone
    d_tilde = D_TAU - out["estimates"]["d_tau_hat"]
    V_printed = V + 0.5 * np.sum(d_tilde**2, axis=1) * (5.0 - 1 / 5.0)
    assert np.max(np.diff(V_printed)) > 1e-4 * V_printed[0]
    # attitude tracking converges
    assert np.max(np.abs(z_eta[-1])) < 0.3 * np.max(np.abs(z_eta[len(z_eta) // 4]))


def test_printed_inner_law_signs_make_V_omega2_increase():
    _, out = _inner_run(PrintedInnerSigns, t_final=1.5)
    assert np.max(np.diff(out["V"])) > 1e-6 * out["V"][0]


# ------------------------------------------------------------------------ projection
@pytest.mark.parametrize("projection", [True, False])
def test_projection_keeps_a_hat_above_a_min(projection):
    """Start 5 m below the reference with lambda = 0.02: the unprojected a_hat crosses zero
    (F = .../a_hat then flips, u ~ 1e5 N); the projection keeps a_hat >= a_min (counted) and
    V_2 non-increasing (true a >= a_min)."""
    a_min = 0.5 / M_TRUE  # true a = 1/M_TRUE > a_min
    ctl = IOABSC(M_TRUE, J_TRUE, gains={"lambda": 0.02}, projection=projection, a_min=a_min,
                 thesis_exact=True)
    out = run_rigid(
        RigidCase(ctl, Figure8(), a=1 / M_TRUE, d_f=D_F, p0=[0.0, 0.0, 4.0], force_mode=True),
        t_final=3.0, dt=5e-3, V_method="lyapunov_outer",
    )
    a_hat = out["estimates"]["a_hat"]
    count = out["estimates"]["projection_count"]
    if projection:
        assert a_hat.min() >= a_min - 1e-15
        assert count[-1] > 0  # the steps at which a bound was reached, counted in xc
        assert np.max(np.diff(out["V"])) <= 1e-8 * out["V"][0]
        assert out["u"].max() < 100.0
    else:
        assert a_hat.min() < 0.0
        assert count[-1] == 0


# ------------------------------------------------------------ cascade error floor

def _on_reference_start(ctl, ref):
    """State on the reference with the true estimates and the filter at rest at the command."""
    r0 = ref(0.0)
    xc0 = ctl.x0()
    xc0[0], xc0[1:4], xc0[4:10], xc0[10:13] = 1 / M_TRUE, D_F, Jv_from_J(J_TRUE), D_TAU
    y0 = VehicleState(p=r0.p, v=r0.v, R=np.eye(3), omega=np.zeros(3))
    _, phi, theta = force_to_thrust_attitude(ctl.force_command(0.0, xc0, y0, r0), r0.psi)
    xc0[13:15] = phi, theta
    return xc0, R_from_euler_zyx(np.array([phi, theta, r0.psi]))


def test_cascade_position_floor_is_the_differentiator_lag():
    """Starting on the figure-8 with exact estimates, the cascade's remaining position error is
    set by the attitude-command filter: 4x the bandwidth -> >= 2.5x smaller error."""
    ref = Figure8()
    floors = []
    for bandwidth in (25.0, 100.0):
        ctl = IOABSC(M_TRUE, J_TRUE, filter_bandwidth=bandwidth, thesis_exact=True)
        xc0, R0 = _on_reference_start(ctl, ref)
        out = run_rigid(
            RigidCase(ctl, ref, a=1 / M_TRUE, J=J_TRUE, d_f=D_F, d_tau=D_TAU, p0=ref(0.0).p,
                      v0=ref(0.0).v, R0=R0, xc0=xc0),
            t_final=6.0, dt=3e-3, record_every=4, truth=False,
        )
        assert out["status"] == "completed"
        e_p = np.linalg.norm(out["p"] - np.array([ref(s).p for s in out["t"]]), axis=1)
        floors.append(np.max(e_p[out["t"] >= 3.0]))
    print(f"\n[IOABSC lag floor] max |e_p| over [3, 6] s at 25 / 100 rad/s: {floors}")
    assert floors[1] < floors[0] / 2.5, floors
    assert floors[1] > 1e-5, floors  # the lag is real: not zero


# ------------------------------------------- robust defaults (saturated errors, boxes)
def test_saturated_outer_loop_V2_nonincreasing():
    """Default z1_max = 1 m: V_2 with sum c^2 log cosh(z1/c) is non-increasing at the rate
    -k1|s1|^2 - k2|z2|^2, s1 = c tanh(z1/c), z2 = v - v_d + k1 s1 (thesis start, |z1| = 3 m)."""
    ref = Figure8()
    ctl = IOABSC(M_TRUE, J_TRUE)
    assert ctl.z1_max == 1.0 and not ctl.thesis_exact
    out = run_rigid(
        RigidCase(ctl, ref, a=1 / M_TRUE, d_f=D_F, p0=P0, force_mode=True),
        t_final=6.0, dt=5e-3, V_method="lyapunov_outer",
    )
    V = out["V"]
    assert np.max(np.diff(V)) <= 1e-8 * V[0], np.max(np.diff(V))
    z1 = out["p"] - np.array([ref(t).p for t in out["t"]])
    s1 = ctl.z1_max * np.tanh(z1 / ctl.z1_max)
    z2 = out["v"] - np.array([ref(t).v for t in out["t"]]) + ctl.k1 * s1
    D = ctl.k1 * np.sum(s1**2, axis=1) + ctl.k2 * np.sum(z2**2, axis=1)
    balance = V - V[0] + cumulative_simpson(D, x=out["t"], initial=0.0)
    assert np.max(np.abs(balance)) < 1e-6 * V[0], np.max(np.abs(balance))
    assert np.max(np.abs(z1[0])) > 1.5  # the saturation was active


def test_saturated_inner_loop_V_omega2_nonincreasing():
    """Default z_eta_max = 0.5 rad: V_w,2 with sum c^2 log cosh(z_eta/c) is non-increasing at
    the rate -k_eta|s_eta|^2 - k_omega|z_omega|^2 from a 1 rad yaw / 0.6 rad roll error."""
    ctl = IOABSC(M_TRUE, J_TRUE, attitude_reference=_eta_ref)
    out = run_rigid(
        RigidCase(ctl, Hover(p_ned=(0.0, 0.0, -1.0)), a=1 / M_TRUE, J=J_TRUE, d_f=D_F, d_tau=D_TAU,
                  p0=[0.0, 0.0, -1.0], R0=R_from_euler_zyx(np.array([0.6, -0.5, 1.0]))),
        t_final=1.5, dt=1e-3, V_method="lyapunov_inner",
    )
    V = out["V"]
    assert np.max(np.diff(V)) <= 1e-8 * V[0], np.max(np.diff(V))
    c = ctl.z_eta_max
    s_eta = np.zeros((len(out["t"]), 3))
    z_omega = np.zeros_like(s_eta)
    for k, t in enumerate(out["t"]):
        eta_d, eta_d_dot, _ = _eta_ref(t)
        eta = euler_zyx_from_R(out["R"][k])
        z = eta - eta_d
        z[2] = (z[2] + np.pi) % (2 * np.pi) - np.pi
        s_eta[k] = c * np.tanh(z / c)
        z_omega[k] = out["omega"][k] - W_of_eta(eta) @ (eta_d_dot - ctl.k_eta * s_eta[k])
    D = ctl.k_eta * np.sum(s_eta**2, axis=1) + ctl.k_omega * np.sum(z_omega**2, axis=1)
    balance = V - V[0] + cumulative_simpson(D, x=out["t"], initial=0.0)
    assert np.max(np.abs(balance)) < 1e-5 * V[0], np.max(np.abs(balance))
    assert abs(balance[-1]) < 1e-6 * V[0], balance[-1]


def test_box_projection_of_disturbance_estimates():
    """|d_tau_hat_i| <= d_tau_max under a torque disturbance outside the box (counted), and the
    thesis_exact switch removes every robustness option."""
    ctl = IOABSC(M_TRUE, J_TRUE, attitude_reference=_eta_ref, d_tau_max=0.1)
    out = run_rigid(
        RigidCase(ctl, Hover(p_ned=(0.0, 0.0, -1.0)), a=1 / M_TRUE, J=J_TRUE, d_f=D_F,
                  d_tau=[0.3, -0.3, 0.0], p0=[0.0, 0.0, -1.0]),
        t_final=1.0, dt=2e-3, truth=False,
    )
    d_tau_hat = out["estimates"]["d_tau_hat"]
    assert np.max(np.abs(d_tau_hat)) <= 0.1 + 1e-15
    assert np.max(np.abs(d_tau_hat[:, :2])) == pytest.approx(0.1)
    assert out["estimates"]["projection_count"][-1] > 0
    exact = IOABSC(M_TRUE, J_TRUE, thesis_exact=True)
    assert (exact.z1_max, exact.z_eta_max, exact.d_f_max, exact.d_tau_max, exact.a_max) == (
        None, None, None, None, None)
    assert exact.filter.max_value is None and exact.yaw_in_eq44 == "desired"
