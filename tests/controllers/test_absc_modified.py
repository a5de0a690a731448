"""ABSC-modified (Sec. 5.4): Lyapunov identities, V_4c non-increase, tracking, projection.

Two kinds of tests:

- at seeded random states, the time derivative of V along the exact vector
  field of the nominal plant + controller, by a central directional finite
  difference ``(V(X + h X_dot, t + h) - V(X - h X_dot, t - h)) / 2h`` (error
  O(h^2)), against the closed form the re-derived laws give (eqs. 5.78, 5.85).
  A wrong sign or index in any law (e.g. the printed 5.84b or 5.38) breaks them;
- closed-loop runs on the rigid plant ``sim.plants.rigid.run_rigid`` (continuous
  execution, RK4).
"""

from __future__ import annotations

import numpy as np
import pytest
from random_reference import random_reference as _ref_at

from controllers.absc_modified import ABSCModified
from controllers.bounds import smooth_saturation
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
from uam_pin.types import Truth, VehicleState

TRUTH = Truth(m=M, J=J_TRUE, d_f=D_F, d_tau=D_TAU)


def _rand_state(rng):
    eta = rng.uniform(-0.4, 0.4, 3)
    return VehicleState(
        p=rng.normal(0, 0.5, 3), v=rng.normal(0, 0.5, 3), R=R_from_euler_zyx(eta),
        omega=rng.normal(0, 0.5, 3),
    )


def _rand_xc(c, rng):
    xc = c.x0()
    xc[0] *= 1.0 + 0.2 * rng.uniform(-1, 1)
    xc[1] *= 1.0 + 0.2 * rng.uniform(-1, 1)
    xc[2:5] = rng.normal(0, 0.2, 3)
    xc[5:11] += rng.normal(0, 0.003, 6)
    xc[11:14] = rng.normal(0, 0.2, 3)
    xc[14:17] = rng.normal(0, 0.5, 3)
    return xc


def _plant_rates(c, t, xc, y, r, truth):
    cmd = c.output(t, xc, y, r)
    e3 = np.array([0.0, 0.0, 1.0])
    v_dot = 9.81 * e3 - truth.a * cmd.u * (y.R @ e3) + truth.d_f
    w = y.omega
    omega_dot = np.linalg.solve(truth.J, -np.cross(w, truth.J @ w) + cmd.tau_frd + truth.d_tau)
    S = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    return v_dot, y.R @ S, omega_dot, c.derivative(t, xc, y, r)


def _directional_dV(fn, c, t, xc, y, ref, truth, h=2e-6):
    """d/dt fn(t, xc, y, ref(t)) along the closed loop, central difference."""
    v_dot, R_dot, omega_dot, xc_dot = _plant_rates(c, t, xc, y, ref(t), truth)

    def shifted(s):
        ys = VehicleState(p=y.p + s * y.v, v=y.v + s * v_dot, R=y.R + s * R_dot,
                          omega=y.omega + s * omega_dot)
        return fn(t + s, xc + s * xc_dot, ys, ref(t + s))

    return (shifted(h) - shifted(-h)) / (2 * h), omega_dot




@pytest.mark.parametrize("seed", range(5))
def test_v4c_derivative_equals_minus_k4_z4_squared_at_random_states(seed):
    """eq. 5.85: V_4c_dot = -k4 |z4|^2 exactly, with d_tau_hat_dot = +k_dtau z4 (5.84b fixed)."""
    rng = np.random.default_rng(seed)
    c = ABSCModified(M, J_NOM)
    y, xc, ref = _rand_state(rng), None, _ref_at(rng)
    xc = _rand_xc(c, rng)
    t = float(rng.uniform(0, 10))

    def V4c(tt, xx, yy, rr):
        return c.lyapunov_terms(tt, xx, yy, rr, TRUTH)["V_4c"]

    dV, _ = _directional_dV(V4c, c, t, xc, y, ref, TRUTH)
    lt = c.lyapunov_terms(t, xc, y, ref(t), TRUTH)
    assert dV == pytest.approx(-lt["diss_4c"], rel=1e-6, abs=1e-9)
    assert lt["diss_4c"] > 1e-3  # the random state is not trivially at z4 = 0

    # The printed eq. 5.84b (d_tau_hat_dot = -k_dtau z4) adds 2 d_tau_tilde^T z4 to V_4c_dot.
    z4 = y.omega - xc[14:17]
    printed_extra = 2.0 * (TRUTH.d_tau - xc[11:14]) @ z4
    assert abs(printed_extra) > 1e3 * abs(dV + lt["diss_4c"]) + 1e-6


@pytest.mark.parametrize("seed", range(5))
def test_v4b_derivative_matches_eq_5_78_at_random_states(seed):
    """eq. 5.78: V_4b_dot = -diss + (a_hat u z_omega^T S(e3) + z_psi2 m)(omega_dot - omega_d_dot).

    Proves the corrected laws 5.62-5.64, 5.63 on d_f_hat, 5.66-5.68 and 5.75
    (sign of the omega_d2 term) and the corrected k_bar.
    """
    rng = np.random.default_rng(100 + seed)
    c = ABSCModified(M, J_NOM)
    y, ref = _rand_state(rng), _ref_at(rng)
    xc = _rand_xc(c, rng)
    t = float(rng.uniform(0, 10))

    def V4b(tt, xx, yy, rr):
        return c.lyapunov_terms(tt, xx, yy, rr, TRUTH)["V_4b"]

    dV, omega_dot = _directional_dV(V4b, c, t, xc, y, ref, TRUTH)
    lt = c.lyapunov_terms(t, xc, y, ref(t), TRUTH, omega_dot=omega_dot)
    assert dV == pytest.approx(lt["V_4b_dot"], rel=1e-5, abs=1e-7)
    # Theorem 5.4.1's case omega_dot = omega_d_dot: the pure dissipation
    lt0 = c.lyapunov_terms(t, xc, y, ref(t), TRUTH, omega_dot=c.terms(t, xc, y, ref(t)).omega_d_dot)
    assert lt0["V_4b_dot"] == pytest.approx(-lt0["diss_4b"], rel=1e-12)


@pytest.mark.parametrize("seed", range(3))
def test_saturated_yaw_error_identity(seed):
    """With z_psi_max = c the yaw term of V_4b is c^2 log cosh(z_psi/c) and eq. 5.78 holds
    with k_psi1 s^2 (module docstring), at random states where the saturation acts."""
    rng = np.random.default_rng(200 + seed)
    y, ref = _rand_state(rng), _ref_at(rng)
    t = float(rng.uniform(0, 10))
    z_psi = float(np.angle(np.exp(1j * (y.eta[2] - ref(t).psi))))
    c = ABSCModified(M, J_NOM, gains={"z_psi_max": 0.5 * abs(z_psi)})  # |z_psi| / c = 2
    xc = _rand_xc(c, rng)
    assert smooth_saturation(z_psi, c.z_psi_max)[1] < 0.1  # the saturation is active here

    def V4b(tt, xx, yy, rr):
        return c.lyapunov_terms(tt, xx, yy, rr, TRUTH)["V_4b"]

    dV, omega_dot = _directional_dV(V4b, c, t, xc, y, ref, TRUTH)
    lt = c.lyapunov_terms(t, xc, y, ref(t), TRUTH, omega_dot=omega_dot)
    assert dV == pytest.approx(lt["V_4b_dot"], rel=1e-5, abs=1e-7)
    # the unsaturated law at the same state breaks it (it is a different omega_d_dot)
    plain = ABSCModified(M, J_NOM)
    assert not np.allclose(plain.terms(t, xc, y, ref(t)).omega_d_dot,
                           c.terms(t, xc, y, ref(t)).omega_d_dot, rtol=1e-3)


@pytest.mark.parametrize("bad", [-0.1, float("nan"), "big", True])
def test_bad_z_psi_max_is_refused(bad):
    with pytest.raises(ConfigError, match="z_psi_max"):
        ABSCModified(M, J_NOM, gains={"z_psi_max": bad})


def test_printed_k_bar_breaks_the_identity():
    """The printed k_bar of eq. 5.53 ((1 + (k1 + k2)^2)^2) violates eq. 5.78; ours satisfies it."""
    rng = np.random.default_rng(7)
    c = ABSCModified(M, J_NOM)
    y, ref = _rand_state(rng), _ref_at(rng)
    xc = _rand_xc(c, rng)
    t = 1.3

    def V4b(tt, xx, yy, rr):
        return c.lyapunov_terms(tt, xx, yy, rr, TRUTH)["V_4b"]

    dV, w_dot = _directional_dV(V4b, c, t, xc, y, ref, TRUTH)
    good = c.lyapunov_terms(t, xc, y, ref(t), TRUTH, omega_dot=w_dot)["V_4b_dot"]
    g = c.gains
    k_true = c.k_bar
    c.k_bar = (g["k1"] * g["k2"] + g["k2"] * g["k3"] + g["k3"] * g["k1"] + 2
               + g["k_df"] * (1 + (g["k1"] + g["k2"]) ** 2) ** 2)
    dV_bad, w_dot_bad = _directional_dV(V4b, c, t, xc, y, ref, TRUTH)
    bad = c.lyapunov_terms(t, xc, y, ref(t), TRUTH, omega_dot=w_dot_bad)["V_4b_dot"]
    assert dV == pytest.approx(good, rel=1e-5, abs=1e-7)
    # the uncancelled term is exactly d_f_tilde^T (k_true - k_printed) R z_omega
    z_omega = c.terms(t, xc, y, ref(t)).z_omega
    expected = (k_true - c.k_bar) * (TRUTH.d_f - xc[2:5]) @ (y.R @ z_omega)
    assert abs(expected) > 100 * abs(dV - good)
    assert dV_bad - bad == pytest.approx(expected, rel=1e-2)


@pytest.fixture(scope="module")
def fig8_run():
    """Figure-8 of Sec. 4.4 from p_d(0), Table 5.1 gains, Sec. 4.4 initial estimates, 5 s."""
    ref = Figure8()
    r0 = ref(0.0)
    c = ABSCModified(M, J_NOM)
    res = run_rigid(
        RigidCase(c, ref, a=1 / M, J=J_TRUE, d_f=D_F, d_tau=D_TAU, p0=r0.p, v0=r0.v),
        t_final=5.0, dt=2e-3,
    )
    return c, ref, res


def test_v4c_non_increasing_on_the_closed_loop(fig8_run):
    """Theorem 5.4.2: V_4c never rises by more than the RK4 tolerance 1e-10 per step.

    And its decrease equals the integral of k4 |z4|^2 (trapezoid, to 1e-3 relative).
    """
    c, ref, res = fig8_run
    assert res["status"] == "completed"
    V = res["V"]
    assert np.max(np.diff(V)) <= 1e-10
    z4 = res["omega"] - res["xc"][:, 14:17]
    diss = np.sum(c.gains["k4"] * z4**2, axis=1)
    integral = np.sum(0.5 * (diss[1:] + diss[:-1]) * np.diff(res["t"]))
    assert V[0] - V[-1] == pytest.approx(integral, rel=1e-3)
    assert V[0] - V[-1] > 1e-4  # it actually dissipates


def test_estimates_bounded_and_positive(fig8_run):
    c, ref, res = fig8_run
    est = res["estimates"]
    assert np.all(est["a_hat"] > 0.3 / M) and np.all(est["a_hat"] < 3.0 / M)
    assert np.all(est["u"] > 0.5 * M * 9.81) and np.all(est["u"] < 2.0 * M * 9.81)
    assert np.all(np.abs(est["d_f_hat"]) < 2.0)
    assert np.all(np.abs(est["d_tau_hat"]) < 2.0)
    assert np.all(np.abs(est["J_v_hat"] - Jv_from_J(J_TRUE)) < 0.05)
    assert est["proj_a_time"][-1] == 0.0 and est["proj_u_time"][-1] == 0.0
    assert est["proj_d_time"][-1] == 0.0


def test_projection_keeps_a_hat_above_floor_and_records_it():
    """a_hat(0) = 1/(0.7 m) falls towards a; a floor at 1.2 a stops it, and the time is logged."""
    ref = Figure8()
    r0 = ref(0.0)
    floor = 1.2 / M
    kw = dict(a=1 / M, J=J_TRUE, d_f=D_F, d_tau=D_TAU, p0=r0.p, v0=r0.v)
    on = run_rigid(RigidCase(ABSCModified(M, J_NOM, a_hat_min=floor), ref, **kw),
                   t_final=4.0, dt=4e-3)  # fmt: skip
    off = run_rigid(RigidCase(ABSCModified(M, J_NOM, a_hat_min=floor, projection=False), ref,
                              **kw), t_final=4.0, dt=4e-3)  # fmt: skip
    assert np.min(on["estimates"]["a_hat"]) >= floor - 1e-12
    assert on["estimates"]["proj_a_time"][-1] > 0.5
    assert np.min(off["estimates"]["a_hat"]) < floor - 0.01
    assert off["estimates"]["proj_a_time"][-1] == 0.0


def _errors(res, ref):
    t = res["t"]
    p_ref = np.array([ref(tt).p for tt in t])
    psi = np.array([euler_zyx_from_R(R)[2] for R in res["R"]])
    psi_ref = np.array([ref(tt).psi for tt in t])
    e_p = np.linalg.norm(res["p"] - p_ref, axis=1)
    e_psi = np.abs(np.angle(np.exp(1j * (psi - psi_ref))))
    return t, e_p, e_psi


def test_figure8_tracking_table_5_1():
    """Figure-8 from p_d(0), Table 5.1 (k_omega = 2), Sec. 4.4 estimates, Sec. 5.5 disturbances.

    Yaw: below 1e-3 rad from t = 20 s (measured 5.5e-4 rad on [20, 30] s and after).
    Position: below 2e-3 m on [20, 30] s (measured 1.14e-3 m, and still 1.16e-3 m at
    150 s). It does **not** reach 1e-3 m with these gains: the planar figure-8 barely
    excites the direction a_tilde u R e3 ~ d_f_tilde (the vertical thrust is
    constant), which the initial transient loads and the Table 5.1 adaptation gains
    unload with a time constant of minutes (docs/errata/ch5.md). ABSC (Sec. 5.2-5.3)
    reaches 1e-3 m; see tests/controllers/test_absc.py.
    """
    ref = Figure8()
    r0 = ref(0.0)
    c = ABSCModified(M, J_NOM)
    res = run_rigid(
        RigidCase(c, ref, a=1 / M, J=J_TRUE, d_f=D_F, d_tau=D_TAU, p0=r0.p, v0=r0.v),
        t_final=30.0, dt=5e-3, record_every=4, truth=False,
    )
    assert res["status"] == "completed"
    t, e_p, e_psi = _errors(res, ref)
    late = t >= 20.0
    assert np.max(e_psi[late]) < 1e-3
    assert np.max(e_p[late]) < 2e-3
    assert np.max(e_p[t < 5.0]) > 1e-2  # converged from a real transient


def test_disturbance_box_projection_bounds_the_estimate_and_records_it():
    """|d_tau_hat_i| <= d_tau_max even when the true d_tau (0.3 N m) lies outside the box."""
    ref = Figure8()
    r0 = ref(0.0)
    c = ABSCModified(M, J_NOM, d_tau_max=0.1)
    res = run_rigid(
        RigidCase(c, ref, a=1 / M, J=J_TRUE, d_f=D_F, d_tau=D_TAU, p0=r0.p, v0=r0.v),
        t_final=3.0, dt=4e-3, truth=False,
    )
    assert res["status"] == "completed"
    est = res["estimates"]
    assert np.max(np.abs(est["d_tau_hat"])) <= 0.1 + 1e-12
    assert est["proj_d_time"][-1] > 0.5
