"""ABSC (Sec. 5.2-5.3, numerical omega_d_dot): V_4,psi identity, differentiator bound, tracking.

``V_4psi_dot = -dissipation + z4^T J e`` with e = omega_d_dot_filter - omega_d_dot_exact
(docstring of controllers/absc.py). Tested at seeded random states by a central
directional finite difference along the exact closed-loop vector field, and along
closed-loop runs on the nominal plant (continuous execution, RK4).
"""

from __future__ import annotations

import numpy as np
import pytest
from kernel_subprocess import run_without_jit
from random_reference import random_reference as _ref_at

import controllers.absc as absc
from controllers.absc import ABSC
from controllers.regressors import Jv_from_J
from sim.plants.rigid import RigidCase, run_rigid
from sim.references.vehicle import Figure8
from sim.studies.reproduce.setups import CH5_D_F as D_F
from sim.studies.reproduce.setups import CH5_D_TAU as D_TAU
from sim.studies.reproduce.setups import CH5_J_NOM as J_NOM
from sim.studies.reproduce.setups import CH5_J_TRUE as J_TRUE
from sim.studies.reproduce.setups import CH5_M as M
from uam_pin.errors import ConfigError
from uam_pin.frames import R_from_euler_zyx, euler_zyx_from_R
from uam_pin.jit import JIT_ENABLED
from uam_pin.types import Truth, VehicleState

TRUTH = Truth(m=M, J=J_TRUE, d_f=D_F, d_tau=D_TAU)


def _rand_state(rng):
    return VehicleState(p=rng.normal(0, 0.5, 3), v=rng.normal(0, 0.5, 3),
                        R=R_from_euler_zyx(rng.uniform(-0.4, 0.4, 3)), omega=rng.normal(0, 0.5, 3))


def _rand_xc(c, rng):
    xc = c.x0()
    xc[0] *= 1.0 + 0.2 * rng.uniform(-1, 1)
    xc[1] *= 1.0 + 0.2 * rng.uniform(-1, 1)
    xc[2:5] = rng.normal(0, 0.2, 3)
    xc[5:11] += rng.normal(0, 0.003, 6)
    xc[11:14] = rng.normal(0, 0.2, 3)
    xc[14:20] = rng.normal(0, 0.5, 6)
    return xc




def _flow_dt(fn, c, t, xc, y, ref, truth, h=2e-6):
    """d/dt fn(t, xc, y, r) along the nominal closed loop (central difference, O(h^2))."""
    r = ref(t)
    cmd = c.output(t, xc, y, r)
    e3 = np.array([0.0, 0.0, 1.0])
    v_dot = 9.81 * e3 - truth.a * cmd.u * (y.R @ e3) + truth.d_f
    w = y.omega
    w_dot = np.linalg.solve(truth.J, -np.cross(w, truth.J @ w) + cmd.tau_frd + truth.d_tau)
    R_dot = y.R @ np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    xc_dot = c.derivative(t, xc, y, r)

    def at(s):
        ys = VehicleState(p=y.p + s * y.v, v=y.v + s * v_dot, R=y.R + s * R_dot,
                          omega=w + s * w_dot)
        return fn(t + s, xc + s * xc_dot, ys, ref(t + s))

    return (np.asarray(at(h)) - np.asarray(at(-h))) / (2 * h)


@pytest.mark.parametrize("seed, gamma4", [(0, 1.0), (1, 1.0), (2, 1.0), (3, 40.0), (4, 40.0)])
def test_v4psi_derivative_is_dissipation_plus_differentiator_term(seed, gamma4):
    """Theorem 5.3.1, numerical omega_d_dot: V_dot = -diss + z4^T J e (eqs. 5.21, 5.33, 5.41).

    Also with the cross-term weight gamma4 != 1 (V weighted, torque terms / gamma4).
    """
    rng = np.random.default_rng(seed)
    c = ABSC(M, J_NOM, gains={"gamma4": gamma4})
    y, ref, xc = _rand_state(rng), _ref_at(rng), _rand_xc(c, rng)
    t = float(rng.uniform(0, 10))
    dV = _flow_dt(lambda *a: c.lyapunov(*a, TRUTH), c, t, xc, y, ref, TRUTH)
    lt = c.lyapunov_terms(t, xc, y, ref(t), TRUTH)
    assert dV == pytest.approx(-lt["diss"] + lt["rise"], rel=1e-5, abs=1e-7)
    assert abs(lt["rise"]) > 1e-4  # the filter error matters at a random state


@pytest.mark.parametrize("seed", range(3))
def test_exact_omega_d_dot_is_the_time_derivative_of_omega_d(seed):
    """eq. 5.55 with the corrected k_bar (no square) equals d/dt omega_d along the motion."""
    rng = np.random.default_rng(10 + seed)
    c = ABSC(M, J_NOM)
    y, ref, xc = _rand_state(rng), _ref_at(rng), _rand_xc(c, rng)
    t = float(rng.uniform(0, 10))
    fd = _flow_dt(lambda tt, xx, yy, rr: c.terms(tt, xx, yy, rr).omega_d, c, t, xc, y, ref, TRUTH)
    exact = c.lyapunov_terms(t, xc, y, ref(t), TRUTH)["omega_d_dot_exact"]
    np.testing.assert_allclose(exact, fd, rtol=1e-5, atol=1e-6)


def test_printed_yaw_sign_and_torque_order_break_the_identity(monkeypatch, request):
    """Printed eq. 5.38 ('+ (s_phi/c_theta) omega_d2') and 5.41 ('R^T S^T(e3) z3') are wrong.

    The printed formulas are patched into the law's helpers; a compiled kernel freezes
    its helpers, so this runs on the plain-Python kernels (``UAM_NO_JIT=1``, subprocess).
    """
    if JIT_ENABLED:
        run_without_jit(request.node.nodeid)
        return
    rng = np.random.default_rng(3)
    c = ABSC(M, J_NOM)
    y = VehicleState(p=rng.normal(0, 0.5, 3), v=rng.normal(0, 0.5, 3),
                     R=R_from_euler_zyx(np.array([0.3, -0.2, 1.0])), omega=rng.normal(0, 0.5, 3))
    ref, xc, t = _ref_at(rng), _rand_xc(c, rng), 2.0

    def mismatch():
        dV = _flow_dt(lambda *a: c.lyapunov(*a, TRUTH), c, t, xc, y, ref, TRUTH)
        lt = c.lyapunov_terms(t, xc, y, ref(t), TRUTH)
        return abs(dV - (-lt["diss"] + lt["rise"])), abs(dV)

    err, scale = mismatch()
    assert err < 1e-5 * scale + 1e-7
    with monkeypatch.context() as mp:
        mp.setattr(absc, "omega_d_yaw", lambda m, target, wd2: (target + m[1] * wd2) / m[2])
        bad, _ = mismatch()
    assert bad > 1e3 * err + 1e-3

    def printed_cross(R, au, z3):  # R: row-major 9-tuple, as the law passes it
        S_e3 = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
        return tuple(au * (np.reshape(R, (3, 3)).T @ (S_e3.T @ np.asarray(z3))))

    with monkeypatch.context() as mp:
        mp.setattr(absc, "cross_term_z3", printed_cross)
        bad, _ = mismatch()
    assert bad > 1e3 * err + 1e-3


def _run(bw, t_final=6.0, dt=2e-3):
    ref = Figure8()
    r0 = ref(0.0)
    c = ABSC(M, J_NOM, bandwidth_rad_s=bw)
    y0 = VehicleState(p=r0.p, v=r0.v, R=np.eye(3), omega=np.zeros(3))
    res = run_rigid(
        RigidCase(c, ref, a=1 / M, J=J_TRUE, d_f=D_F, d_tau=D_TAU, p0=r0.p, v0=r0.v,
                  xc0=c.x0_for(0.0, y0, r0)),
        t_final=t_final, dt=dt,
    )
    assert res["status"] == "completed"
    n = len(res["t"])
    rise, diss, e = np.zeros(n), np.zeros(n), np.zeros((n, 3))
    for i in range(n):
        y = VehicleState(p=res["p"][i], v=res["v"][i], R=res["R"][i], omega=res["omega"][i])
        lt = c.lyapunov_terms(res["t"][i], res["xc"][i], y, ref(res["t"][i]), TRUTH)
        rise[i], diss[i] = lt["rise"], lt["diss"]
        e[i] = lt["omega_d_dot_filter"] - lt["omega_d_dot_exact"]
    res["e"] = e
    return res, rise, diss


@pytest.fixture(scope="module")
def bandwidth_runs():
    return {bw: _run(bw) for bw in (25.0, 50.0, 100.0)}


def test_v4psi_rise_bounded_by_differentiator_error(bandwidth_runs):
    """V(t) - V(s) <= int_s^t max(0, z4^T J e) for all s < t (within 1e-9), at every bandwidth.

    Equivalently W = V - int max(0, rise) is non-increasing. Also dV/dt (central
    differences of the recorded V) matches -diss + rise after the start-up (t > 0.2 s).
    """
    for bw, (res, rise, diss) in bandwidth_runs.items():
        t, V = res["t"], res["V"]
        dt = t[1] - t[0]
        cum = np.concatenate([[0.0], np.cumsum(0.5 * (np.maximum(rise[1:], 0)
                                                      + np.maximum(rise[:-1], 0)) * dt)])
        W = V - cum
        assert np.max(np.diff(W)) <= 1e-9, bw
        k = int(0.2 / dt)
        dV = (V[2:] - V[:-2]) / (2 * dt)
        pred = (-diss + rise)[1:-1]
        assert np.max(np.abs(dV - pred)[k:]) < 1e-3 * np.max(np.abs(dV[k:])), bw


def test_differentiator_bound_shrinks_with_bandwidth(bandwidth_runs):
    """The bound int |z4^T J e| dt falls as the bandwidth w_n grows, about like 1/w_n.

    e (the differentiator error) is O(1/w_n); z4 is dominated by the slowly adapted
    inertia error (Y J_v_tilde / k4), which does not depend on w_n. Measured on
    [1, 6] s: bound 2.8e-4, 1.4e-4, 6.8e-5 at 25, 50, 100 rad/s; max |e| 0.115,
    0.056, 0.028 rad/s^2. From t = 0 (start-up included) the bound falls too.
    """
    bound, bound0, err = {}, {}, {}
    for bw, (res, rise, _) in bandwidth_runs.items():
        dt = res["t"][1] - res["t"][0]
        k = int(1.0 / dt)  # after the start-up
        bound0[bw] = float(np.sum(np.abs(rise)) * dt)
        bound[bw] = float(np.sum(np.abs(rise[k:])) * dt)
        err[bw] = float(np.max(np.linalg.norm(res["e"][k:], axis=1)))
    assert bound0[25.0] > bound0[50.0] > bound0[100.0]
    assert bound[25.0] > bound[50.0] > bound[100.0]
    assert bound[25.0] / bound[100.0] > 3.0
    assert err[25.0] > err[50.0] > err[100.0]
    assert err[25.0] / err[100.0] > 3.0


@pytest.fixture(scope="module")
def tracking_run():
    """Figure-8 (Sec. 4.4) from p_d(0), Table 5.1, a_hat(0) = 1/(0.7 m), J_v_hat(0) = 0.6 J_v.

    The disturbances are unknown to the controller (estimated from 0) and zero in the plant.
    """
    ref = Figure8()
    r0 = ref(0.0)
    c = ABSC(M, J_NOM)
    y0 = VehicleState(p=r0.p, v=r0.v, R=np.eye(3), omega=np.zeros(3))
    res = run_rigid(
        RigidCase(c, ref, a=1 / M, J=J_TRUE, d_f=np.zeros(3), d_tau=np.zeros(3), p0=r0.p, v0=r0.v,
                  xc0=c.x0_for(0.0, y0, r0)),
        t_final=25.0, dt=5e-3, record_every=4, truth=False,
    )
    return c, ref, res


def test_figure8_position_tracking_below_1mm_after_20s(tracking_run):
    """|p - p_d| < 1e-3 m on [20, 25] s; yaw error < 2e-3 rad (see the note on the plateau).

    Measured: position 6.8e-4 m max on [10, 20] s, 4.8e-4 on [30, 40] s. The yaw
    error settles at ~1.4e-3 rad: with Gamma = 0.001 (Table 5.1) the 40 % inertia
    error is adapted too slowly and leaves a periodic z4 ~ Y J_v_tilde / k4, which the
    yaw channel (first order in ABSC, k_psi1 = 1) sees directly.
    """
    c, ref, res = tracking_run
    assert res["status"] == "completed"
    t = res["t"]
    e_p = np.linalg.norm(res["p"] - np.array([ref(tt).p for tt in t]), axis=1)
    psi = np.array([euler_zyx_from_R(R)[2] for R in res["R"]])
    e_psi = np.abs(np.angle(np.exp(1j * (psi - np.array([ref(tt).psi for tt in t])))))
    late = t >= 20.0
    assert np.max(e_p[late]) < 1e-3
    assert np.max(e_psi[late]) < 2e-3
    assert np.max(e_p[t < 5.0]) > 1e-3  # there was a transient to converge from


def test_figure8_position_and_yaw_below_1e3_with_faster_inertia_adaptation():
    """Gamma = 0.02 (20 x Table 5.1, rest Table 5.1): |e_p| < 1e-3 m, |e_psi| < 1e-3 rad
    on [25, 30] s (measured on [20, 30] s: 4.4e-4 m and 8.9e-4 rad).

    This isolates the cause of the yaw plateau of the Table 5.1 run: the inertia
    estimate. (Gamma = 0.1 is too fast: yaw 1.1e-3 rad on [20, 30] s.)
    """
    ref = Figure8()
    r0 = ref(0.0)
    c = ABSC(M, J_NOM, gains={"Gamma": 0.02})
    y0 = VehicleState(p=r0.p, v=r0.v, R=np.eye(3), omega=np.zeros(3))
    res = run_rigid(
        RigidCase(c, ref, a=1 / M, J=J_TRUE, d_f=np.zeros(3), d_tau=np.zeros(3), p0=r0.p, v0=r0.v,
                  xc0=c.x0_for(0.0, y0, r0)),
        t_final=30.0, dt=5e-3, record_every=4, truth=False,
    )
    assert res["status"] == "completed"
    t = res["t"]
    e_p = np.linalg.norm(res["p"] - np.array([ref(tt).p for tt in t]), axis=1)
    psi = np.array([euler_zyx_from_R(R)[2] for R in res["R"]])
    e_psi = np.abs(np.angle(np.exp(1j * (psi - np.array([ref(tt).psi for tt in t])))))
    late = t >= 25.0
    assert np.max(e_p[late]) < 1e-3
    assert np.max(e_psi[late]) < 1e-3


def test_estimates_bounded(tracking_run):
    c, ref, res = tracking_run
    est = res["estimates"]
    assert np.all(est["a_hat"] > 0.3 / M) and np.all(est["a_hat"] < 3.0 / M)
    assert abs(est["a_hat"][-1] - 1 / M) < 0.02 / M  # a_hat -> a on the figure-8
    assert np.all(est["u"] > 0.5 * M * 9.81) and np.all(est["u"] < 2.0 * M * 9.81)
    assert np.all(np.abs(est["d_f_hat"]) < 1.0) and np.all(np.abs(est["d_tau_hat"]) < 1.0)
    assert np.all(np.abs(est["J_v_hat"] - Jv_from_J(J_TRUE)) < 0.05)
    assert est["proj_a_time"][-1] == 0.0 and est["proj_u_time"][-1] == 0.0
    assert est["proj_d_time"][-1] == 0.0


def test_bad_gain_and_option_raise_config_error():
    with pytest.raises(ConfigError, match="k_1"):
        ABSC(M, J_NOM, gains={"k_1": 1.0})
    with pytest.raises(ConfigError, match="k4"):
        ABSC(M, J_NOM, gains={"k4": -1.0})
    with pytest.raises(ConfigError):
        ABSC(M, J_NOM, bandwidth_rad_s=0.0)
