"""IBVS controller of Ch. 3: observers, laws, Theorem 3.2.1 structure, inner PID."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from kernel_subprocess import assert_compiled_equals_python

from controllers.ibvs import (
    BATCH_LAW,
    DEFAULT_GAINS,
    IBVS_CMD_SIZE,
    P_ANGLE_LIMIT,
    P_GAINS,
    P_SIZE,
    IbvsController,
    IbvsGainWarning,
    IbvsMeasurement,
    IbvsReference,
    gain_condition_violations,
    ibvs_command_from_row,
    ibvs_measurement_row,
    inner_loop_poles,
    outer_closed_loop,
    outer_closed_loop_z,
)
from uam_pin.errors import ConfigError, InputError

# true parameters of Sec. 3.3 from their definitions (below eqs. 3.3, 3.7)
M, K_T, X3S, LAM, EPS = 2.3, 37.6, 6.0, 415.0, 0.01
D_H = M * (9.81 - 1.0) / K_T
B_H = K_T / (M * X3S)
B_L = EPS * LAM * K_T * D_H / (M * X3S)
D_L = -M * (-1.0) / (K_T * D_H)
J_DIAG = (0.03, 0.03, 0.05)


def _printed_A(g, b, sub):
    """eq. 3.15 (sub='h') and the A_l of eq. 3.17 (sub='l') as printed."""
    l1, l2 = g[f"l_{sub}1"], g[f"l_{sub}2"]
    k, ga, be = g[f"k_{sub}"], g[f"gamma_{sub}"], g[f"beta_{sub}"]
    bk = b * k
    s = 1.0 if sub == "h" else -1.0
    return np.array(
        [
            [-(bk - ga), bk, -(ga**2), 0, s * b],
            [-bk, -(l2 - bk), 0, -(l2**2), s * b],
            [1, 0, -ga, 0, 0],
            [0, 1, 0, -(l1 - l2), 0],
            [-s * be, -s * be, 0, 0, 0],
        ]
    )


def _random_gains(rng, b):
    """Gains satisfying l1 > l2 > b k > gamma > 0 (eqs. 3.11-3.12)."""
    ga = rng.uniform(0.1, 2.0)
    bk = ga * rng.uniform(1.1, 3.0)
    l2 = bk * rng.uniform(1.1, 3.0)
    l1 = l2 * rng.uniform(1.1, 4.0)
    return dict(l1=l1, l2=l2, k=bk / b, gamma=ga, beta=rng.uniform(0.05, 2.0))


def _as_gains(sub, d):
    g = dict(DEFAULT_GAINS)
    g.update({f"l_{sub}1": d["l1"], f"l_{sub}2": d["l2"], f"k_{sub}": d["k"]})
    g.update({f"gamma_{sub}": d["gamma"], f"beta_{sub}": d["beta"]})
    return g


def test_thesis_parameters_from_definitions():
    """D_h, b_h as printed; b_l = 6.094 (printed 6.12), D_l = 0.1135 (printed 0.0612)."""
    assert D_H == pytest.approx(0.539, abs=5e-4)
    assert B_H == pytest.approx(2.725, abs=5e-4)
    assert B_L == pytest.approx(6.094, abs=1e-3) and abs(B_L - 6.12) > 0.02
    assert D_L == pytest.approx(0.1135, abs=1e-4) and abs(D_L - 0.0612) > 0.05
    assert M / K_T == pytest.approx(0.0612, abs=1e-4)  # the printed D_l lacks the 1/D_h


def test_printed_closed_loop_matrices_eq_3_15_3_17():
    """T A T^-1 of the loop derived from eqs. 3.3-3.10 equals the printed eqs. 3.15, 3.17."""
    g = DEFAULT_GAINS
    np.testing.assert_allclose(
        outer_closed_loop_z(g, B_H, "h"), _printed_A(g, B_H, "h"), atol=1e-12
    )
    np.testing.assert_allclose(
        outer_closed_loop_z(g, B_L, "l"), _printed_A(g, B_L, "l"), atol=1e-12
    )
    rng = np.random.default_rng(0)
    for sub in ("h", "l"):
        for _ in range(10):
            b = rng.uniform(0.5, 10.0)
            g = _as_gains(sub, _random_gains(rng, b))
            np.testing.assert_allclose(
                outer_closed_loop_z(g, b, sub), _printed_A(g, b, sub), atol=1e-12
            )


def test_lyapunov_derivative_of_theorem_3_2_1():
    """With V = (z1^2 + z2^2 + g^2 z3^2 + l2^2 z4^2 + b/beta z5^2)/2, V' is the printed form.

    sym(P A) = -diag(bk - g, l2 - bk, g^3, l2^2 (l1 - l2), 0), for both subsystems.
    """
    rng = np.random.default_rng(1)
    for sub in ("h", "l"):
        for _ in range(10):
            b = rng.uniform(0.5, 10.0)
            d = _random_gains(rng, b)
            A = outer_closed_loop_z(_as_gains(sub, d), b, sub)
            P = np.diag([1, 1, d["gamma"] ** 2, d["l2"] ** 2, b / d["beta"]])
            Q = 0.5 * (P @ A + A.T @ P)
            bk = b * d["k"]
            expect = -np.diag(
                [
                    bk - d["gamma"],
                    d["l2"] - bk,
                    d["gamma"] ** 3,
                    d["l2"] ** 2 * (d["l1"] - d["l2"]),
                    0,
                ]
            )
            np.testing.assert_allclose(Q, expect, atol=1e-10)
            assert np.max(np.linalg.eigvals(A).real) < 0.0  # Hurwitz (LaSalle + linearity)


def test_table_3_3_meets_conditions_and_slowest_poles():
    g = DEFAULT_GAINS
    assert gain_condition_violations(g, B_H, B_L) == []
    slow_h = np.max(np.linalg.eigvals(outer_closed_loop(g, B_H, "h")).real)
    slow_l = np.max(np.linalg.eigvals(outer_closed_loop(g, B_L, "l")).real)
    assert slow_h == pytest.approx(-0.8509, abs=1e-4)
    assert slow_l == pytest.approx(-0.4051, abs=1e-4)


def test_gain_violations_warn_with_the_failing_condition():
    with pytest.warns(IbvsGainWarning, match=r"eq. 3.11: l_h1 > l_h2 fails"):
        IbvsController(gains={"l_h2": 20.0})
    with pytest.warns(IbvsGainWarning, match=r"eq. 3.12: l_l2 > gamma_l fails"):
        IbvsController(gains={"gamma_l": 5.0})
    with pytest.warns(IbvsGainWarning, match=r"l_h2 > b_h k_h fails"):
        IbvsController(b_h_bounds=(2.0, 10.0))  # 10 * 0.94 > 5
    with pytest.warns(IbvsGainWarning, match=r"b_l k_l > gamma_l fails"):
        IbvsController(b_l_bounds=(1.0, 6.0))  # 1 * 0.36 < 1.093
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        IbvsController(b_h_bounds=(2.0, 3.0), b_l_bounds=(5.0, 7.0))  # Table 3.3 holds


def test_bad_gains_and_options():
    with pytest.raises(ConfigError, match="unknown gain 'kh'"):
        IbvsController(gains={"kh": 1.0})
    with pytest.raises(ConfigError, match="'beta_l' must be > 0"):
        IbvsController(gains={"beta_l": 0.0})
    with pytest.raises(ConfigError, match="angle_limit_rad"):
        IbvsController(angle_limit_rad=2.0)


def _meas(s, eta_o=(0.0, 0.0, 0.0), eta=(0.0, 0.0, 0.0), eta_dot=(0.0, 0.0, 0.0)):
    return IbvsMeasurement(np.array(s, float), np.array(eta_o), np.array(eta), np.array(eta_dot))


def test_observer_error_dynamics_eqs_3_5_3_9():
    """Along the plant (3.3), (3.7), the observer errors obey eqs. 3.5, 3.9.

    Needs the corrected eq. 3.8: D_l_hat = xi_l + 2 beta_l e_l (printed with a dot).
    """
    rng = np.random.default_rng(2)
    c = IbvsController()
    g = c.gains
    for _ in range(20):
        xc = rng.normal(0, 0.1, 10)
        e_h, v_h, e_l, v_l = rng.normal(0, 0.1, 4)
        theta = rng.uniform(-0.1, 0.1)
        y = _meas([0.0, 1.0 + e_h, e_l], eta_o=(0.0, theta, 0.0))
        xdot, cmd = c.evaluate(0.0, xc, y, IbvsReference(theta))
        est = c.estimates(xc, y)
        # plant (3.3) and (3.7) with perfect inner loop, xi(t) = 0
        e_h_dot, v_h_dot = -v_h, B_H * (D_H - cmd.f_bar_T)
        e_l_dot = -v_l
        v_l_dot = B_L * (math.tan(cmd.phi_ref) / math.cos(theta) - D_L)
        et_h, vt_h, Dt_h = e_h - est["e_h_hat"], v_h - est["v_h_hat"], est["D_h_hat"] - D_H
        et_l, vt_l, Dt_l = e_l - est["e_l_hat"], v_l - est["v_l_hat"], est["D_l_hat"] - D_L
        # derivatives of the errors from the controller's state derivative
        d_et_h = e_h_dot - xdot[0]
        d_vt_h = v_h_dot - xdot[1]
        d_Dt_h = xdot[2] - 2 * g["beta_h"] * e_h_dot
        d_et_l = e_l_dot - xdot[3]
        d_vt_l = v_l_dot - xdot[4]
        d_Dt_l = xdot[5] + 2 * g["beta_l"] * e_l_dot
        l1, l2, ga, be = g["l_h1"], g["l_h2"], g["gamma_h"], g["beta_h"]
        assert d_et_h == pytest.approx(-vt_h - l1 * et_h, abs=1e-12)
        assert d_vt_h == pytest.approx(B_H * (D_H - cmd.f_bar_T) + l1 * l2 * et_h, abs=1e-12)
        assert d_Dt_h == pytest.approx(-be * (ga * e_h - l2 * et_h - v_h - vt_h), abs=1e-12)
        # and in closed loop: v_h' = b_h (-k_h (-g e + v - l2 et - vt) - Dt)  (eq. 3.15 basis)
        kh = g["k_h"]
        assert v_h_dot == pytest.approx(
            B_H * (-kh * (-ga * e_h + v_h - l2 * et_h - vt_h) - Dt_h), abs=1e-12
        )
        l1, l2, ga, be = g["l_l1"], g["l_l2"], g["gamma_l"], g["beta_l"]
        assert d_et_l == pytest.approx(-vt_l - l1 * et_l, abs=1e-12)
        assert d_vt_l == pytest.approx(v_l_dot + l1 * l2 * et_l, abs=1e-12)
        assert d_Dt_l == pytest.approx(be * (ga * e_l - l2 * et_l - v_l - vt_l), abs=1e-12)
        kl = g["k_l"]
        assert v_l_dot == pytest.approx(
            B_L * (-kl * (-ga * e_l + v_l - l2 * et_l - vt_l) + Dt_l), abs=1e-10
        )


def test_theorem_3_2_1_rate_on_the_ideal_outer_model():
    """Controller + outer model (3.1) with perfect inner loop: exponential at the slowest pole.

    The yaw subsystem (3.2) and the height subsystem feed the lateral one through xi(t);
    the fitted decay rate of the estimation errors matches max Re eig of (3.15)/(3.17).
    """
    c = IbvsController()
    K_psi = c.gains["K_psi"]
    dt, T = 2e-3, 30.0
    n = int(T / dt)
    # plant: e_psi, e_h, v3 (m/s), e_l, v1, v2 (m/s) in V
    x = np.array([0.35 * math.pi, 5 / 6 - 1, 0.0, 0.35, 0.0, 0.0])
    y0 = _meas([x[0], 1 + x[1], x[3]])
    xc = c.x0(y0)
    a_kt = K_T / M

    def f(x, xc):
        y = _meas([x[0], 1 + x[1], x[3]])
        xcd, cmd = c.evaluate(0.0, xc, y, IbvsReference(0.0))
        psi_dot = -K_psi * x[0]  # perfect yaw tracking of eq. 3.2
        f_bar = cmd.f_bar_T  # unsaturated: Theorem 3.2.1 is linear
        e_l_dot = -EPS * LAM / X3S * (x[4] * math.sin(x[0]) + x[5] * math.cos(x[0]))
        v1_dot = psi_dot * x[5]
        v2_dot = -psi_dot * x[4] + a_kt * f_bar * math.tan(cmd.phi_ref) + (-1.0)
        v3_dot = 9.81 - a_kt * f_bar + (-1.0)
        return np.array([psi_dot, -x[2] / X3S, v3_dot, e_l_dot, v1_dot, v2_dot]), xcd

    log_h, log_l, ts = [], [], []
    for k in range(n):
        k1 = f(x, xc)
        k2 = f(x + 0.5 * dt * k1[0], xc + 0.5 * dt * k1[1])
        k3 = f(x + 0.5 * dt * k2[0], xc + 0.5 * dt * k2[1])
        k4 = f(x + dt * k3[0], xc + dt * k3[1])
        x = x + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        xc = xc + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        if k % 50 == 0:
            est = c.estimates(xc, _meas([x[0], 1 + x[1], x[3]]))
            ts.append((k + 1) * dt)
            log_h.append(abs(est["D_h_hat"] - D_H))
            log_l.append(abs(est["D_l_hat"] - D_L))
    ts, log_h, log_l = np.array(ts), np.array(log_h), np.array(log_l)
    assert log_h[-1] < 1e-8 and log_l[-1] < 1e-4
    g = c.gains
    for series, sub, b, window in ((log_h, "h", B_H, (8, 20)), (log_l, "l", B_L, (12, 30))):
        sel = (ts > window[0]) & (ts < window[1])
        rate = np.polyfit(ts[sel], np.log(series[sel]), 1)[0]
        slowest = np.max(np.linalg.eigvals(outer_closed_loop(g, b, sub)).real)
        assert rate == pytest.approx(slowest, rel=0.1)


def test_inner_loop_eq_3_23_and_poles():
    """A_phi of eq. 3.23 has the PID closed-loop poles; A + A^T < 0 with Table 3.3 gains."""
    g = DEFAULT_GAINS
    poles = inner_loop_poles(g, J_DIAG)
    for ax, J in zip(("phi", "theta", "psi"), J_DIAG, strict=True):
        k1, k2, k3 = g[f"k1_{ax}"], g[f"k2_{ax}"], g[f"k3_{ax}"]
        A = np.array(
            [
                [-k1, k1, 0],
                [-k1, k1 - k2 / k1, k2 / k1],
                [-k1, k1 - k2 / k1, k2 / k1 - k3 / (J * k2)],
            ]
        )
        np.testing.assert_allclose(
            np.sort_complex(np.linalg.eigvals(A)), np.sort_complex(poles[ax]), rtol=1e-6
        )
        assert np.max(np.linalg.eigvalsh(A + A.T)) < 0.0
    fastest = max(np.max(np.abs(p)) for p in poles.values())
    assert fastest == pytest.approx(1107.3, abs=0.5)  # pitch: needs dt << 1 ms


def test_pid_torques_and_yaw_wrap():
    rng = np.random.default_rng(3)
    c = IbvsController()
    g = c.gains
    for _ in range(10):
        xc = rng.normal(0, 0.1, 10)
        eta = rng.uniform(-0.3, 0.3, 3)
        eta_dot = rng.normal(0, 0.5, 3)
        th_ref = rng.uniform(-0.1, 0.1)
        y = _meas([0.1, 1.02, 0.05], eta=eta, eta_dot=eta_dot)
        xdot, cmd = c.evaluate(0.0, xc, y, IbvsReference(th_ref))
        e = [eta[0] - cmd.phi_ref, eta[1] - th_ref, eta[2] - cmd.psi_ref]
        for i, ax in enumerate(("phi", "theta", "psi")):
            k1, k2, k3 = g[f"k1_{ax}"], g[f"k2_{ax}"], g[f"k3_{ax}"]
            expect = -(k3 / k2) * eta_dot[i] - (k3 / k1) * e[i] - k3 * xc[7 + i]
            assert cmd.tau_frd[i] == pytest.approx(expect, rel=1e-12, abs=1e-12)
            assert xdot[7 + i] == pytest.approx(e[i])
        assert cmd.psi_ref == pytest.approx(-g["K_psi"] * xc[6])  # eq. 3.2
        assert xdot[6] == pytest.approx(0.1)
    # yaw error is wrapped: psi = pi - 0.01 against psi* = -pi + 0.01 is a 0.02 rad error
    xc = np.zeros(10)
    xc[6] = (math.pi - 0.01) / g["K_psi"]  # psi* = -(pi - 0.01)
    y = _meas([0.0, 1.0, 0.0], eta=(0.0, 0.0, math.pi - 0.01))
    xdot, cmd = c.evaluate(0.0, xc, y, IbvsReference())
    assert xdot[9] == pytest.approx(-0.02, abs=1e-9)  # 2 pi - 0.02 wrapped


def test_thrust_saturation_and_tilt_compensation():
    c = IbvsController()
    xc = c.x0(_meas([0.0, 1.0, 0.0]))
    _, cmd = c.evaluate(0.0, xc, _meas([0.0, 0.5, 0.0]), IbvsReference())  # far too low
    assert cmd.f_T == 1.0 and cmd.f_bar_T > 1.0
    _, cmd = c.evaluate(0.0, xc, _meas([0.0, 2.0, 0.0]), IbvsReference())  # far too high
    assert cmd.f_T == 0.0 and cmd.f_bar_T < 0.0
    phi, theta = 0.2, -0.1
    _, cmd = c.evaluate(0.0, xc, _meas([0.0, 1.0, 0.0], eta_o=(phi, theta, 0)), IbvsReference())
    assert cmd.f_T == pytest.approx(cmd.f_bar_T / (math.cos(phi) * math.cos(theta)))
    assert cmd.f_bar_T == pytest.approx(0.731)  # D_h_hat(0) at e = 0
    # roll and pitch references are saturated at pi/4
    _, cmd = c.evaluate(0.0, xc, _meas([0.0, 1.0, 50.0]), IbvsReference(1.0))
    assert cmd.phi_ref == pytest.approx(math.pi / 4) and cmd.theta_ref == pytest.approx(math.pi / 4)


def test_x0_sets_initial_disturbance_estimates():
    c = IbvsController()
    y0 = _meas([1.1, 0.8333, 0.35])
    est = c.estimates(c.x0(y0), y0)
    assert est["D_h_hat"] == pytest.approx(0.731) and est["D_l_hat"] == pytest.approx(0.171)
    assert est["e_h_hat"] == 0.0 and est["v_l_hat"] == 0.0


# --- the batch kernel -------------------------------------------------------------------
def _random_rows(rng, K):
    """(XC, Y, REF): states, measurements (yaw near +-pi to exercise the wrap), pitches."""
    XC = rng.normal(0.0, 0.5, (K, 10))
    Y = np.empty((K, 12))
    Y[:, 0:3] = rng.normal(0.0, 0.3, (K, 3)) + [0.0, 1.0, 0.0]
    Y[:, 3:6] = rng.normal(0.0, 0.3, (K, 3))
    Y[:, 6:9] = rng.normal(0.0, 1.0, (K, 3)) * [0.3, 0.3, 3.2]
    Y[:, 9:12] = rng.normal(0.0, 1.0, (K, 3))
    return XC, Y, rng.normal(0.0, 0.5, (K, 1))


_IBVS_SCRIPT = r"""
import warnings
import numpy as np
from controllers.ibvs import BATCH_LAW, DEFAULT_GAINS, IbvsController
rng = np.random.default_rng(9)
K = 200
warnings.simplefilter("ignore")
ctls = [IbvsController(gains={k: v * rng.uniform(0.5, 2.0) for k, v in DEFAULT_GAINS.items()},
                       angle_limit_rad=rng.uniform(0.2, 1.2)) for _ in range(K)]
P = np.array([c.params() for c in ctls])
XC = rng.normal(0.0, 0.5, (K, 10))
Y = np.empty((K, 12))
Y[:, 0:3] = rng.normal(0.0, 0.3, (K, 3)) + [0.0, 1.0, 0.0]
Y[:, 3:6] = rng.normal(0.0, 0.3, (K, 3))
Y[:, 6:9] = rng.normal(0.0, 1.0, (K, 3)) * [0.3, 0.3, 3.2]
Y[:, 9:12] = rng.normal(0.0, 1.0, (K, 3))
REF = rng.normal(0.0, 0.5, (K, 1))
CMD, XCD = np.empty((K, 8)), np.empty((K, 10))
BATCH_LAW.evaluate(0.0, XC, Y, REF, P, CMD, XCD, np.ones(K, dtype=np.bool_))
dump(cmd=CMD, xcd=XCD, P=P)
"""


def test_compiled_and_plain_python_kernel_agree_bitwise():
    out = assert_compiled_equals_python(_IBVS_SCRIPT)
    cmd, P = out["cmd"], out["P"]
    assert cmd.shape == (200, IBVS_CMD_SIZE)
    # every clamp is exercised both ways: thrust at 0 and 1 and between, roll and pitch refs
    f_T = cmd[:, 0]
    assert (f_T == 0.0).any() and (f_T == 1.0).any() and ((f_T > 0) & (f_T < 1)).any()
    lim = P[:, P_ANGLE_LIMIT]
    for col in (4, 5):
        assert (np.abs(cmd[:, col]) == lim).any() and (np.abs(cmd[:, col]) < lim).any()


def test_batch_of_seven_gain_sets_equals_seven_single_calls_bitwise():
    rng = np.random.default_rng(13)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IbvsGainWarning)
        ctls = [IbvsController(gains={k: v * rng.uniform(0.5, 2.0)
                                      for k, v in DEFAULT_GAINS.items()},
                               angle_limit_rad=rng.uniform(0.2, 1.2)) for _ in range(7)]
    P = np.array([c.params() for c in ctls])
    assert len({row.tobytes() for row in P}) == 7 and P.shape == (7, P_SIZE)
    for _ in range(5):
        XC, Y, REF = _random_rows(rng, 7)
        CMD, XCD = np.full((7, IBVS_CMD_SIZE), np.nan), np.full((7, 10), np.nan)
        active = np.ones(7, dtype=np.bool_)
        active[4] = False
        BATCH_LAW.evaluate(0.0, XC, Y, REF, P, CMD, XCD, active)
        for k, c in enumerate(ctls):
            if not active[k]:
                assert np.isnan(CMD[k]).all() and np.isnan(XCD[k]).all()
                continue
            y = IbvsMeasurement(Y[k, 0:3], Y[k, 3:6], Y[k, 6:9], Y[k, 9:12])
            np.testing.assert_array_equal(ibvs_measurement_row(y), Y[k])
            xcd, cmd = c.evaluate(0.0, XC[k], y, IbvsReference(float(REF[k, 0])))
            np.testing.assert_array_equal(XCD[k], xcd)
            np.testing.assert_array_equal(
                [cmd.f_T, *cmd.tau_frd, cmd.phi_ref, cmd.theta_ref, cmd.psi_ref, cmd.f_bar_T],
                CMD[k])
            back = ibvs_command_from_row(CMD[k])
            assert (back.f_T, back.psi_ref, back.f_bar_T) == (cmd.f_T, cmd.psi_ref, cmd.f_bar_T)


def test_params_row_layout():
    c = IbvsController(gains={"k_h": 0.5}, angle_limit_rad=0.3)
    p = c.params()
    assert c.batch_law() is BATCH_LAW
    np.testing.assert_array_equal(p[P_GAINS:P_GAINS + 20],
                                  [c.gains[k] for k in DEFAULT_GAINS])
    assert p[P_GAINS + list(DEFAULT_GAINS).index("k_h")] == 0.5
    assert p[P_ANGLE_LIMIT] == 0.3
    with pytest.raises(ValueError):
        p[0] = 1.0


def test_estimates_of_a_history_equal_those_of_each_sample():
    rng = np.random.default_rng(4)
    c = IbvsController()
    XC, Y, _ = _random_rows(rng, 30)
    hist = c.estimates(XC, IbvsMeasurement(Y[:, 0:3], Y[:, 3:6], Y[:, 6:9], Y[:, 9:12]))
    no_y = c.estimates(XC)
    for i in range(30):
        one = c.estimates(XC[i], _meas(Y[i, 0:3]))
        assert set(one) == set(hist)
        for k, v in one.items():
            assert isinstance(v, float) and hist[k].shape == (30,) and hist[k][i] == v
            assert no_y[k].shape == (30,) and no_y[k][i] == c.estimates(XC[i])[k]
    assert hist["D_h_hat"][0] != no_y["D_h_hat"][0]  # the features enter D_hat
    with pytest.raises(InputError, match="xc must have shape"):
        c.estimates(np.zeros(9))
    with pytest.raises(InputError, match="xc must have shape"):
        c.evaluate(0.0, np.zeros(9), _meas(Y[0, 0:3]), IbvsReference())
