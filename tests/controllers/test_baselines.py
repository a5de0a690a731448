"""Baselines of Sec. 5.6 on the nominal plant: AKBSC exact, UDBSC offset, DOBSC observer."""

from __future__ import annotations

import numpy as np
import pytest
from random_reference import random_reference as _ref_at

from controllers import make_controller
from controllers.akbsc import AKBSC
from controllers.backstepping_common import backstepping_constants
from controllers.dobsc import DOBSC
from controllers.udbsc import UDBSC
from sim.plants.rigid import RigidCase, run_rigid
from sim.references.vehicle import Figure8, Hover
from uam_pin.errors import ConfigError, InputError
from uam_pin.frames import R_from_euler_zyx, euler_zyx_from_R
from uam_pin.types import Truth, VehicleState

M = 1.9
J_TRUE = np.array([[0.036, 0.001, -0.002], [0.001, 0.037, 0.0005], [-0.002, 0.0005, 0.053]])
D_F = np.array([0.3, -0.2, 0.25]) / M  # constant force disturbance [m/s^2]
D_TAU = np.array([0.03, -0.02, 0.01])  # constant torque disturbance [N m]
TRUTH = Truth(m=M, J=J_TRUE, d_f=D_F, d_tau=D_TAU)




def _flow_dt(fn, c, t, xc, y, ref, truth, h=2e-6):
    """d/dt fn(t, xc, y, r) along the nominal closed loop (central difference)."""
    tr = truth if c.needs_truth else None
    r = ref(t)
    cmd = c.output(t, xc, y, r, tr)
    e3 = np.array([0.0, 0.0, 1.0])
    v_dot = 9.81 * e3 - truth.a * cmd.u * (y.R @ e3) + truth.d_f
    w = y.omega
    w_dot = np.linalg.solve(truth.J, -np.cross(w, truth.J @ w) + cmd.tau_frd + truth.d_tau)
    R_dot = y.R @ np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    xc_dot = c.derivative(t, xc, y, r, tr)

    def at(s):
        ys = VehicleState(p=y.p + s * y.v, v=y.v + s * v_dot, R=y.R + s * R_dot,
                          omega=w + s * w_dot)
        return fn(t + s, xc + s * xc_dot, ys, ref(t + s))

    return (np.asarray(at(h)) - np.asarray(at(-h))) / (2 * h), v_dot, w_dot


def _rand_state(rng):
    return VehicleState(p=rng.normal(0, 0.5, 3), v=rng.normal(0, 0.5, 3),
                        R=R_from_euler_zyx(rng.uniform(-0.4, 0.4, 3)), omega=rng.normal(0, 0.5, 3))


@pytest.mark.parametrize("seed, gamma4", [(0, 1.0), (1, 1.0), (2, 50.0), (3, 50.0)])
def test_akbsc_lyapunov_derivative_is_minus_dissipation(seed, gamma4):
    """Exact model: V_dot = -(k1|z1|^2 + k2|z2|^2 + k3|z3|^2 + g4 k4|z4|^2 + k_psi1 z_psi^2)."""
    rng = np.random.default_rng(seed)
    c = AKBSC(M, J_TRUE, gains={"gamma4": gamma4})
    y, ref = _rand_state(rng), _ref_at(rng)
    xc = c.x0()
    xc[0] *= 1 + 0.2 * rng.uniform(-1, 1)
    t = float(rng.uniform(0, 10))
    dV, _, _ = _flow_dt(lambda *a: c.lyapunov(*a, TRUTH), c, t, xc, y, ref, TRUTH)
    tm = c.terms(t, xc, y, ref(t), TRUTH)[0]
    pt, g = tm.pt, c.gains
    diss = (g["k1"] * pt.z1 @ pt.z1 + g["k2"] * pt.z2 @ pt.z2 + g["k3"] * pt.z3 @ pt.z3
            + gamma4 * g["k4"] * tm.z4 @ tm.z4 + g["k_psi1"] * tm.z_psi**2)
    assert dV == pytest.approx(-diss, rel=1e-5, abs=1e-7)
    assert diss > 1e-2


def test_akbsc_tracks_figure8_with_exact_truth():
    """AKBSC with the (constant, hence exact) truth: V non-increasing, error -> 0.

    Start 0.3 m off the figure-8; after 19 s the error is below 1e-4 m (measured
    3.5e-5 m at 20 s, 2.3e-7 m at 30 s: the decay is set by the Table 5.1 gains).
    """
    ref = Figure8()
    r0 = ref(0.0)
    c = make_controller("akbsc", M, J_TRUE)
    assert c.needs_truth
    res = run_rigid(
        RigidCase(c, ref, a=1 / M, J=J_TRUE, d_f=D_F, d_tau=D_TAU,
                  p0=r0.p + np.array([0.2, -0.2, 0.1]), v0=r0.v),
        t_final=20.0, dt=1e-2, record_every=5,
    )
    assert res["status"] == "completed"
    assert np.max(np.diff(res["V"])) <= 1e-9
    t = res["t"]
    e_p = np.linalg.norm(res["p"] - np.array([ref(tt).p for tt in t]), axis=1)
    psi = np.array([euler_zyx_from_R(R)[2] for R in res["R"]])
    e_psi = np.abs(np.angle(np.exp(1j * (psi - np.array([ref(tt).psi for tt in t])))))
    assert e_p[0] > 0.2
    assert np.max(e_p[t > 19.0]) < 1e-4
    assert np.max(e_psi[t > 19.0]) < 1e-4


def test_akbsc_without_truth_raises():
    c = AKBSC(M, J_TRUE)
    y = VehicleState(p=np.zeros(3), v=np.zeros(3), R=np.eye(3), omega=np.zeros(3))
    with pytest.raises(InputError, match="truth"):
        c.output(0.0, c.x0(), y, Hover()(0.0), None)


@pytest.fixture(scope="module")
def udbsc_hover():
    """UDBSC at hover under a constant force disturbance (no torque disturbance)."""
    ref = Hover(p_ned=(0.0, 0.0, -1.0), psi=0.3)
    c = UDBSC(M, J_TRUE)
    res = run_rigid(
        RigidCase(c, ref, a=1 / M, J=J_TRUE, d_f=D_F, d_tau=np.zeros(3),
                  p0=np.array([0.0, 0.0, -1.0])),
        t_final=25.0, dt=1e-2, record_every=10,
    )
    return c, ref, res


def _udbsc_equilibrium(c, d_f, psi_d):
    """Rest point of UDBSC at a hover reference under a constant d_f (no d_tau), by fsolve.

    At rest: v = 0 so z2 = k1 z1; z2_dot = 0 gives z3 = (1 + k1 k2) z1 - d_f; the
    thrust balances a u R e3 = g e3 + d_f; omega = 0 so omega_d = -z4 and the torque
    balance k4 omega_d = z_psi m + a u S(e3)^T R^T z3; u_dot = 0: e3^T R^T sigma1 = 0.
    Unknowns (z1, z_psi); returns z1. It neglects the J omega_d_dot term of the torque:
    the model-predicted omega_d_dot is not zero at rest because the model misses d_f
    (z2_dot predicted -d_f); this shifts the offset by < 0.1 %.
    """
    from scipy.optimize import fsolve

    g = c.gains
    k1, k2, k3 = g["k1"], g["k2"], g["k3"]
    c1, c2, c3, _ = backstepping_constants(k1, k2, k3, 0.0)
    a = 1.0 / M
    F = 9.81 * np.array([0.0, 0.0, 1.0]) + d_f
    u = np.linalg.norm(F) / a
    b3 = F / np.linalg.norm(F)

    def residual(x):
        z1, z_psi = x[:3], x[3]
        psi = psi_d + z_psi
        # R e3 = b3 with yaw psi (ZYX): solve phi, theta from the third column
        cp, sp = np.cos(psi), np.sin(psi)
        phi = np.arcsin(sp * b3[0] - cp * b3[1])
        theta = np.arctan2(cp * b3[0] + sp * b3[1], b3[2])
        R = R_from_euler_zyx(np.array([phi, theta, psi]))
        z3 = (1 + k1 * k2) * z1 - d_f
        s = c1 * z1 + c2 * k1 * z1 + c3 * z3
        w = R.T @ s / (a * u)
        m = np.array([0.0, np.sin(phi) / np.cos(theta), np.cos(phi) / np.cos(theta)])
        wd1, wd2 = -w[1], w[0]
        wd3 = (-g["k_psi1"] * z_psi - m[1] * wd2) / m[2]
        wd = np.array([wd1, wd2, wd3])
        q = R.T @ z3
        cross = a * u * np.array([q[1], -q[0], 0.0])
        return np.concatenate([g["k4"] * wd - (z_psi * m + cross) / g["gamma4"], [(R.T @ s)[2]]])

    x = fsolve(residual, np.concatenate([c3 * d_f, [0.0]]), xtol=1e-13)
    assert np.max(np.abs(residual(x))) < 1e-10
    return x[:3]


def test_udbsc_steady_offset_under_constant_disturbance(udbsc_hover):
    """UDBSC settles at a non-zero rest point; it matches the equilibrium solved independently.

    Measured offset for d_f = (0.3, -0.2, 0.25) N / 1.9 kg: about (0.14, -0.09, 0.19) m,
    i.e. ~0.9-1.4 x d_f [m per m/s^2] with the Table 5.1 gains.
    """
    c, ref, res = udbsc_hover
    assert res["status"] == "completed"
    offset = _udbsc_equilibrium(c, D_F, 0.3)
    e_end = res["p"][-1] - ref(0.0).p
    np.testing.assert_allclose(e_end, offset, rtol=2e-3, atol=1e-5)
    assert np.linalg.norm(e_end) > 0.1
    assert np.linalg.norm(res["v"][-1]) < 1e-4  # it is a steady offset, not a drift


def test_udbsc_options_and_truth_flag():
    assert UDBSC(M, J_TRUE).needs_truth
    assert not UDBSC(M, J_TRUE, parameters="nominal").needs_truth
    with pytest.raises(ConfigError):
        UDBSC(M, J_TRUE, parameters="oracle")


@pytest.mark.parametrize("seed", range(3))
def test_dobsc_observer_error_dynamics_are_linear_at_random_states(seed):
    """ESO errors along the motion: e_v_dot = e_f - 2 w_f e_v, e_f_dot = -w_f^2 e_v (constant D).

    D_f, D_tau are the lumped disturbances of the model (computed from the plant's
    true v_dot, omega_dot); for the constant truth D_dot is the part due to u R e3 and
    omega varying, so the e_f check is done with D_f taken at the same instant.
    """
    rng = np.random.default_rng(seed)
    c = DOBSC(M, J_TRUE)
    y, ref = _rand_state(rng), _ref_at(rng)
    xc = c.x0()
    xc[2:14] = rng.normal(0, 0.3, 12)
    t = 1.0
    e3 = np.array([0.0, 0.0, 1.0])
    dv_hat, v_dot, w_dot = _flow_dt(lambda tt, xx, yy, rr: xx[2:5], c, t, xc, y, ref, TRUTH)
    dw_hat, _, _ = _flow_dt(lambda tt, xx, yy, rr: xx[8:11], c, t, xc, y, ref, TRUTH)
    cmd = c.output(t, xc, y, ref(t))
    D_f = v_dot - 9.81 * e3 + c.a_c * cmd.u * (y.R @ e3)
    D_tau = c.J_c @ w_dot + np.cross(y.omega, c.J_c @ y.omega) - cmd.tau_frd
    g = c.gains
    e_v, e_f = y.v - xc[2:5], D_f - xc[5:8]
    e_w, e_tau = y.omega - xc[8:11], D_tau - xc[11:14]
    np.testing.assert_allclose(v_dot - dv_hat, e_f - 2 * g["w_f"] * e_v, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(c.J_c @ (w_dot - dw_hat),
                               e_tau - 2 * g["w_tau"] * (c.J_c @ e_w), rtol=1e-6, atol=1e-7)
    d = c.derivative(t, xc, y, ref(t))
    np.testing.assert_allclose(d[5:8], g["w_f"] ** 2 * e_v)
    np.testing.assert_allclose(d[11:14], g["w_tau"] ** 2 * (c.J_c @ e_w))


def test_dobsc_observer_converges_to_constant_disturbance():
    """Exact parameters (errors 0): d_hat -> (d_f, d_tau) and the hover error -> 0.

    With the Sec. 5.6 errors (15 % mass, 10 % inertia) d_f_hat converges to the
    lumped D_f = d_f + (a_c - a) u R e3 instead, and the error still -> 0.
    """
    ref = Hover(p_ned=(0.0, 0.0, -1.0), psi=0.3)
    kw = dict(a=1 / M, J=J_TRUE, d_f=D_F, d_tau=D_TAU, p0=np.array([0.1, -0.1, -0.9]))
    for errors in ((0.0, 0.0), (0.15, 0.10)):
        c = DOBSC(M, J_TRUE, mass_error=errors[0], inertia_error=errors[1])
        res = run_rigid(RigidCase(c, ref, **kw), t_final=25.0, dt=1e-2, record_every=10)
        assert res["status"] == "completed"
        y = VehicleState(p=res["p"][-1], v=res["v"][-1], R=res["R"][-1], omega=res["omega"][-1])
        d_f_hat = res["estimates"]["d_f_hat"][-1]
        d_tau_hat = res["estimates"]["d_tau_hat"][-1]
        lumped_f = D_F + (c.a_c - 1 / M) * res["u"][-1] * (y.R @ np.array([0.0, 0.0, 1.0]))
        np.testing.assert_allclose(d_f_hat, lumped_f, atol=2e-4)
        np.testing.assert_allclose(d_tau_hat, D_TAU, atol=1e-6)
        assert np.linalg.norm(res["p"][-1] - ref(0.0).p) < 5e-4
        if errors == (0.0, 0.0):  # measured: 1e-16 (observer exact), error 4e-6 m
            np.testing.assert_allclose(d_f_hat, D_F, atol=1e-10)
            assert np.linalg.norm(res["p"][-1] - ref(0.0).p) < 2e-5


def test_baselines_reject_unknown_gain():
    for cls in (AKBSC, UDBSC, DOBSC):
        with pytest.raises(ConfigError, match="kx"):
            cls(M, J_TRUE, gains={"kx": 1.0})
