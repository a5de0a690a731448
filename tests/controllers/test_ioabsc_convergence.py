"""Convergence of IOABSC on the nominal plant: PE (eq. 4.22/4.24), a_hat -> a, tracking errors.

Measured with the Table 4.3 gains and the Sec. 4.4 initial conditions (p(0) = [-2, 2, 0] m,
a_hat(0) = 1/(0.7 m), J_v_hat(0) = 0.6 J_v), m = 1.8 kg, d_f = 0.2/m [1,1,1] m/s^2,
d_tau = 0.2 [1,1,1] N m (long runs outside the test suite, same code):

- thesis figure-8 (T = 10 s), perfect inner loop: PE measure of eq. 4.24
  lambda_min(int_T F F' dt) = 5.65 N^2 s per 10-s window but that of eq. 4.22
  (mu = [I3, -F]') only 0.084: F is dominated by the constant m g e3, so a and d_f3 are
  barely distinguishable. a_hat converges with a time constant of ~440 s; |a_hat - a|/a
  < 1e-2 after 881 s; position error < 1e-2 m after 307 s and < 1e-3 m after 1100 s.
- same in the full cascade (50 rad/s differentiator): yaw error < 1e-3 rad from t = 4.3 s;
  position error ~1.1e-2 m at 600 s (floor set mostly by the 2 zeta/omega_n = 40 ms lag of
  the filtered attitude command; it never reached 1e-3 m in 600 s).
- figure-8 with T = 5 s (16x the acceleration variance): eq. 4.22 measure 1.24 per 10 s
  (15x), a_hat time constant ~38 s (11.6x faster); position < 1e-3 m from t ~ 130 s.

The tests below check these facts within the time budget (perfect inner loop: RK4 with
dt = 0.02 s, whose outer-loop poles are <= 3 rad/s and whose differentiator pole 50 rad/s
gives |lambda dt| = 1 < 2.78; results agree with dt = 0.01 to 4 digits).
"""

from __future__ import annotations

import numpy as np

from controllers.ioabsc import IOABSC
from controllers.regressors import Jv_from_J
from sim.plants.rigid import RigidCase, run_rigid
from sim.references.vehicle import Figure8, Hover
from sim.studies.reproduce.setups import IOABSC_A as A_TRUE
from sim.studies.reproduce.setups import IOABSC_D_F as D_F
from sim.studies.reproduce.setups import IOABSC_D_TAU as D_TAU
from sim.studies.reproduce.setups import IOABSC_J as J_TRUE
from sim.studies.reproduce.setups import IOABSC_M as M_TRUE
from sim.studies.reproduce.setups import IOABSC_P0 as P0
from sim.studies.reproduce.setups import decay_rate, ioabsc_force_run, pe_measures
from uam_pin.frames import euler_zyx_from_R


def _force_run(ref, t_final):
    out = ioabsc_force_run(ref, t_final)
    assert out["status"] == "completed"
    assert np.max(np.diff(out["V"])) <= 1e-8 * out["V"][0]  # Theorem 4.2.1 throughout
    a_err = np.abs(out["estimates"]["a_hat"] - A_TRUE) / A_TRUE
    e_p = np.linalg.norm(out["p"] - np.array([ref(t).p for t in out["t"]]), axis=1)
    return out, a_err, e_p


def test_pe_measure_and_a_hat_convergence(capsys):
    """a_hat -> a on a PE figure-8 at a rate that grows with the eq. 4.22 measure; on a hover
    (PE measure -> 0) the tracking error converges but a_hat does not."""
    # exciting figure-8 (T = 5 s): PE bounded away from zero, a_hat converges, |e_p| < 1 mm
    out5, a_err5, e_p5 = _force_run(Figure8(T=5.0), 150.0)
    t5 = out5["t"]
    pe5 = [pe_measures(t5, out5["F"], t0, 10.0) for t0 in (20.0, 60.0, 100.0, 140.0)]
    assert min(p[1] for p in pe5) > 1.0 and min(p[0] for p in pe5) > 50.0, pe5
    rate5 = decay_rate(t5, a_err5, 40.0, 150.0)
    assert rate5 < -0.02, rate5
    assert a_err5[-1] < 1.5e-3, a_err5[-1]
    assert np.max(e_p5[t5 >= 140.0]) < 1e-3, np.max(e_p5[t5 >= 140.0])
    t_1mm = t5[np.nonzero(e_p5 > 1e-3)[0][-1] + 1]
    # thesis figure-8 (T = 10 s): weakly exciting for (a, d_f3): eq. 4.22 measure ~0.08
    out10, a_err10, _ = _force_run(Figure8(), 40.0)
    pe10 = pe_measures(out10["t"], out10["F"], 30.0, 10.0)
    assert pe10[0] > 5.0 and 0.05 < pe10[1] < 0.15, pe10
    rate10 = decay_rate(out10["t"], a_err10, 15.0, 40.0)
    assert -0.005 < rate10 < -0.001, rate10
    # convergence rate scales with the eq. 4.22 measure (ratio 15 -> rate ratio ~12)
    assert 5.0 < rate5 / rate10 < 30.0, (rate5, rate10)
    # hover: not PE (eq. 4.22 measure -> 0), e_p -> 0 but a_hat stays wrong
    outh, a_errh, e_ph = _force_run(Hover(p_ned=(0.0, 0.0, -1.0)), 25.0)
    peh = pe_measures(outh["t"], outh["F"], 15.0, 10.0)
    assert peh[1] < 1e-6 and peh[0] < 1e-6, peh
    assert e_ph[-1] < 1e-4 and a_errh[-1] > 0.05
    assert abs(a_errh[-1] - a_errh[outh["t"] >= 15.0][0]) < 1e-4
    with capsys.disabled():
        print(f"\n[IOABSC PE] eq.4.24 / eq.4.22 measures per 10 s: figure-8 T=5: {pe5[-1]}, "
              f"T=10: {pe10}, hover: {peh}; |a_hat-a|/a decay rate T=5: {rate5:.4f} 1/s, "
              f"T=10: {rate10:.4f} 1/s; T=5 final |a_hat-a|/a = {a_err5[-1]:.1e}, "
              f"|e_p| < 1e-3 m from t = {t_1mm:.1f} s")


def test_figure8_full_cascade_tracking_and_bounded_estimates(capsys):
    """Full cascade on the thesis figure-8: V_omega,2 (w.r.t. the filtered attitude command) is
    non-increasing, yaw error < 1e-3 rad from t = 6 s, position error bounded (~3e-2 m, the
    floor of the 50 rad/s differentiator lag; see the module docstring), estimates bounded."""
    ref = Figure8()
    ctl = IOABSC(M_TRUE, J_TRUE, thesis_exact=True)
    out = run_rigid(
        RigidCase(ctl, ref, a=A_TRUE, J=J_TRUE, d_f=D_F, d_tau=D_TAU, p0=P0),
        t_final=12.0, dt=3e-3, record_every=4, V_method="lyapunov_inner",
    )
    assert out["status"] == "completed"
    t = out["t"]
    V = out["V"]
    assert np.max(np.diff(V)) <= 1e-6 * V[0], np.max(np.diff(V)) / V[0]
    e_p = np.linalg.norm(out["p"] - np.array([ref(s).p for s in t]), axis=1)
    e_psi = np.array([abs((euler_zyx_from_R(R)[2] - ref(s).psi + np.pi) % (2 * np.pi) - np.pi)
                      for R, s in zip(out["R"], t, strict=True)])
    assert np.max(e_psi[t >= 6.0]) < 1e-3, np.max(e_psi[t >= 6.0])
    assert np.max(e_p[t >= 8.0]) < 6e-2, np.max(e_p[t >= 8.0])
    est = out["estimates"]
    assert np.all(np.abs(est["a_hat"] - A_TRUE) < 0.5 * A_TRUE)
    assert np.all(np.abs(est["J_v_hat"]) < 2.0 * np.abs(Jv_from_J(J_TRUE)).max())
    assert np.all(np.linalg.norm(est["d_f_hat"], axis=1) < 5.0)
    assert np.all(np.linalg.norm(est["d_tau_hat"], axis=1) < 5.0)
    t_psi = t[np.nonzero(e_psi > 1e-3)[0][-1] + 1]
    with capsys.disabled():
        print(f"\n[IOABSC figure-8 cascade] yaw error < 1e-3 rad from t = {t_psi:.2f} s; "
              f"max |e_p| over [8, 12] s = {np.max(e_p[t >= 8.0]):.2e} m, at 12 s "
              f"{e_p[-1]:.2e} m; a_hat(12 s) = {est['a_hat'][-1]:.4f} (a = {A_TRUE:.4f})")

