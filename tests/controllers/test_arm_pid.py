"""Tests of controllers.arm_pid.ArmPID (independent joint PID with integral state)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from kernel_subprocess import assert_compiled_equals_python
from scipy.linalg import expm

from controllers.arm_pid import BATCH_LAW, ArmPID, arm_reference_row
from uam_pin.errors import ConfigError
from uam_pin.types import ArmState

ARM_URDF = Path(__file__).resolve().parents[2] / "urdf" / "thesis_arm_2dof.urdf"


def moving_profile(t):
    """Thesis moving arm (Sec. 4.4): alpha_1 = pi/3 sin(pi t), alpha_2 = 3 pi/2 t."""
    w = np.pi
    return (np.array([np.pi / 3 * np.sin(w * t), 1.5 * np.pi * t]),
            np.array([np.pi / 3 * w * np.cos(w * t), 1.5 * np.pi]),
            np.array([-np.pi / 3 * w**2 * np.sin(w * t), 0.0]))


def simulate(pid, accel, alpha0, aref, t_end, dt=1e-3, continuous=True, alpha_dot0=None):
    """RK4 on (alpha, alpha_dot, xc); accel(alpha, alpha_dot, tau) -> alpha_ddot.

    continuous=True puts the PID inside RK4; False holds tau over dt (1 kHz ZOH).
    """
    n = pid.n_arm
    z = np.concatenate([alpha0, np.zeros(n) if alpha_dot0 is None else alpha_dot0, pid.x0()])

    def rhs(t, z, tau=None):
        a, ad, xc = z[:n], z[n:2 * n], z[2 * n:]
        s = ArmState(a, ad)
        if tau is None:
            tau = pid.output(t, xc, s, aref(t))
        return np.concatenate([ad, accel(a, ad, tau), pid.derivative(t, xc, s, aref(t))])

    steps = round(t_end / dt)
    err = np.empty(steps + 1)
    for k in range(steps + 1):
        t = k * dt
        err[k] = np.abs(z[:n] - aref(t)[0]).max()
        if k == steps:
            break
        tau = None
        if not continuous:
            tau = pid.output(t, z[2 * n:], ArmState(z[:n], z[n:2 * n]), aref(t))
        k1 = rhs(t, z, tau)
        k2 = rhs(t + dt / 2, z + dt / 2 * k1, tau)
        k3 = rhs(t + dt / 2, z + dt / 2 * k2, tau)
        k4 = rhs(t + dt, z + dt * k3, tau)
        z = z + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        z[2 * n:] = pid.post_step(t + dt, z[2 * n:])
    return err, z


def test_1dof_double_integrator_with_constant_load_converges_to_setpoint():
    """I alpha_ddot = tau - d: P or PD alone keeps an offset d/kp; the integral removes it."""
    inertia, d = 0.01, 0.3  # [kg m^2], constant load torque [N m]
    target = (np.array([0.7]), np.zeros(1), np.zeros(1))

    def accel(a, ad, tau):
        return (tau - d) / inertia

    pid = ArmPID(1)
    err, z = simulate(pid, accel, np.zeros(1), lambda t: target, 6.0)
    assert err[0] == pytest.approx(0.7)
    assert err[-1] < 1e-4
    assert z[2] == pytest.approx(d / pid.ki[0], rel=1e-3)  # integral holds the load
    pd = ArmPID(1, ki=0.0)
    err_pd, _ = simulate(pd, accel, np.zeros(1), lambda t: target, 6.0)
    assert err_pd[-1] == pytest.approx(d / pd.kp[0], rel=1e-3)  # the offset the PID removes


def test_2dof_double_integrator_tracks_moving_profile_error_shrinks():
    inertia = np.array([0.015, 0.003])

    def accel(a, ad, tau):
        return tau / inertia

    for continuous in (True, False):
        err, _ = simulate(ArmPID(2), accel, np.array([0.3, -0.2]), moving_profile, 4.0,
                          continuous=continuous)
        assert err[0] > 0.29
        assert err[2000:].max() < 5e-3  # after 2 s
    # from the reference's initial state, feed-forward of the exact inertia tracks exactly
    start = dict(alpha_dot0=moving_profile(0.0)[1])
    err_ff, _ = simulate(ArmPID(2, inertia_ff=inertia), accel, np.zeros(2), moving_profile, 4.0,
                         **start)
    err_no, _ = simulate(ArmPID(2), accel, np.zeros(2), moving_profile, 4.0, **start)
    assert err_ff.max() < 1e-9
    assert err_no.max() > 1e-3


def test_default_gains_track_thesis_arm_moving_profile_on_fixed_base():
    """Real link inertias and gravity (Pinocchio ABA on the thesis arm URDF, vehicle level)."""
    # joint 2 is continuous: one angle (not Pinocchio's cos/sin pair), as uam_pin composes it
    model = pin.buildModelFromXML(ARM_URDF.read_text().replace('"continuous"', '"revolute"'))
    model.gravity.linear = np.array([0.0, 0.0, -9.81])  # FLU, level vehicle
    data = model.createData()

    def accel(a, ad, tau):
        return pin.aba(model, data, a, ad, tau)

    err, _ = simulate(ArmPID(2), accel, np.zeros(2), moving_profile, 3.0, continuous=False)
    assert err[1000:].max() < 0.012  # [rad] after 1 s, no feed-forward (measured 8.8e-3)
    assert err[1000:].max() > 1e-3  # gravity and coupling really act


def _fixed_base_inertia(model, data):
    def inertia(a2):
        M = pin.crba(model, data, np.array([0.0, a2]))
        return 0.5 * (M + M.T)
    return inertia


def _zoh_spectral_radius(joint_inertia, kp, ki, kd, dt=1e-3):
    """Worst spectral radius over alpha_2 of the linearised, 1 kHz ZOH joint loop."""
    worst = 0.0
    for a2 in np.linspace(0.0, 2 * np.pi, 13):
        M_inv = np.linalg.inv(joint_inertia(a2))
        A = np.zeros((6, 6))  # state [alpha, alpha_dot, xc], reference 0
        A[0:2, 2:4] = np.eye(2)
        A[4:6, 0:2] = -np.eye(2)
        B = np.zeros((6, 2))
        B[2:4] = M_inv
        K = np.hstack([np.diag(kp), np.diag(kd), -np.diag(ki)])  # tau = -K z
        E = expm(np.block([[A, B], [np.zeros((2, 8))]]) * dt)
        worst = max(worst, np.abs(np.linalg.eigvals(E[:6, :6] - E[:6, 6:] @ K)).max())
    return worst


def test_default_gains_are_stable_sampled_at_1khz_for_every_elbow_angle():
    """The coupled inertia has a light mode (~4.7e-4 kg m^2): a large distal kd aliases."""
    # joint 2 is continuous: one angle (not Pinocchio's cos/sin pair), as uam_pin composes it
    model = pin.buildModelFromXML(ARM_URDF.read_text().replace('"continuous"', '"revolute"'))
    data = model.createData()
    inertia = _fixed_base_inertia(model, data)
    pid = ArmPID(2)
    assert _zoh_spectral_radius(inertia, pid.kp, pid.ki, pid.kd) < 1.0
    lam_min = min(np.linalg.eigvalsh(inertia(a))[0] for a in np.linspace(0, np.pi, 7))
    assert 3e-4 < lam_min < 1e-3
    naive = np.full(2, 1.2)  # kd tuned on the diagonal inertias only
    assert _zoh_spectral_radius(inertia, pid.kp, pid.ki, naive) > 1.0


def test_default_gains_are_stable_on_the_free_flying_uam():
    """On the flying UAM the arm sees the Schur complement M_aa - M_ab M_bb^-1 M_ba."""
    from uam_pin import UAM

    uam = UAM.load(vehicle="thesis", arm="thesis")

    def inertia(a2):
        M = pin.crba(uam.model, uam.data, uam.neutral_q(np.array([0.0, a2])))
        M = np.triu(M) + np.triu(M, 1).T
        return M[6:, 6:] - M[6:, :6] @ np.linalg.solve(M[:6, :6], M[:6, 6:])

    pid = ArmPID(2)
    assert _zoh_spectral_radius(inertia, pid.kp, pid.ki, pid.kd) < 1.0
    assert _zoh_spectral_radius(inertia, pid.kp, pid.ki, np.full(2, 1.2)) > 1.0


def test_integral_limit_bounds_the_state_and_stops_windup():
    pid = ArmPID(1, integral_limit=0.05)
    far = (np.array([10.0]), np.zeros(1), np.zeros(1))
    s = ArmState(np.zeros(1), np.zeros(1))
    assert pid.derivative(0.0, np.array([0.05]), s, far)[0] == 0.0  # at limit, pushing out
    assert pid.derivative(0.0, np.array([-0.05]), s, far)[0] == 10.0  # back inwards is allowed
    assert pid.post_step(0.0, np.array([0.2]))[0] == 0.05


def test_output_is_the_pid_law():
    rng = np.random.default_rng(0)
    kp, ki, kd, iff = rng.uniform(1, 5, (4, 3))
    pid = ArmPID(3, kp, ki, kd, inertia_ff=iff)
    xc = rng.normal(size=3)
    s = ArmState(rng.normal(size=3), rng.normal(size=3))
    ref = tuple(rng.normal(size=3) for _ in range(3))
    tau = pid.output(0.0, xc, s, ref)
    np.testing.assert_allclose(
        tau, kp * (ref[0] - s.alpha) + ki * xc + kd * (ref[1] - s.alpha_dot) + iff * ref[2])
    np.testing.assert_allclose(pid.derivative(0.0, xc, s, ref), ref[0] - s.alpha)
    assert pid.x0().shape == (3,) and pid.estimates(xc) == {}


@pytest.mark.parametrize(
    "args, kwargs, match",
    [
        ((0,), {}, "n_arm"),
        ((2.0,), {}, "n_arm"),
        ((2, -1.0), {}, "'kp' must be > 0"),
        ((2, 1.0, -1.0), {}, "'ki' must be >= 0"),
        ((2, 1.0, 1.0, 0.0), {}, "'kd' must be > 0"),
        ((2, [1.0, np.nan]), {}, "'kp' must be finite"),
        ((2, [1.0, 2.0, 3.0]), {}, "'kp' must be shape"),
        ((2,), {"inertia_ff": -0.1}, "'inertia_ff' must be >= 0"),
        ((2,), {"integral_limit": 0.0}, "'integral_limit' must be > 0"),
    ],
)
def test_bad_gains_raise_config_error(args, kwargs, match):
    with pytest.raises(ConfigError, match=match):
        ArmPID(*args, **kwargs)


def test_wrong_sizes_at_runtime_raise_config_error():
    pid = ArmPID(2)
    ok_ref = (np.zeros(2), np.zeros(2), np.zeros(2))
    with pytest.raises(ConfigError, match="alpha must have shape"):
        pid.output(0.0, pid.x0(), ArmState(np.zeros(3), np.zeros(2)), ok_ref)
    with pytest.raises(ConfigError, match="alpha_d_ddot must have shape"):
        pid.output(0.0, pid.x0(), ArmState(np.zeros(2), np.zeros(2)),
                   (np.zeros(2), np.zeros(2), np.zeros(1)))
    with pytest.raises(ConfigError, match="alpha_ref"):
        pid.derivative(0.0, pid.x0(), ArmState(np.zeros(2), np.zeros(2)), np.zeros(2))


# --- the batch kernels ------------------------------------------------------------------
def _random_arms(rng, K, n):
    """K PIDs with different gains; every other one with an integral limit of 0.1-0.5."""
    return [ArmPID(n, rng.uniform(1, 50, n), rng.uniform(0, 80, n), rng.uniform(0.1, 1, n),
                   inertia_ff=rng.uniform(0, 0.02, n),
                   integral_limit=rng.uniform(0.1, 0.5, n) if k % 2 else None)
            for k in range(K)]


def _random_batch(rng, K, n):
    """(XA, ALPHA, ALPHA_DOT, AREF), states spread so that some integrals sit at a limit."""
    XA = rng.normal(scale=0.4, size=(K, n))
    return XA, rng.normal(size=(K, n)), rng.normal(size=(K, n)), rng.normal(size=(K, 3 * n))


_ARM_SCRIPT = r"""
import numpy as np
from controllers.arm_pid import BATCH_LAW, ArmPID
rng = np.random.default_rng(5)
K, n = 60, 3
pids = [ArmPID(n, rng.uniform(1, 50, n), rng.uniform(0, 80, n), rng.uniform(0.1, 1, n),
               inertia_ff=rng.uniform(0, 0.02, n),
               integral_limit=rng.uniform(0.1, 0.5, n) if k % 2 else None) for k in range(K)]
P = np.array([p.params() for p in pids])
XA = rng.normal(scale=0.4, size=(K, n))
ALPHA, ALPHA_DOT = rng.normal(size=(K, n)), rng.normal(size=(K, n))
AREF = rng.normal(size=(K, 3 * n))
TAU, XAD = np.empty((K, n)), np.empty((K, n))
active = np.ones(K, dtype=np.bool_)
BATCH_LAW.evaluate(0.0, XA, ALPHA, ALPHA_DOT, AREF, P, TAU, XAD, active)
XA_projected = XA.copy()
BATCH_LAW.project(0.0, XA_projected, P, active)
dump(tau=TAU, xad=XAD, xa_in=XA, xa=XA_projected, P=P)
"""


def test_compiled_and_plain_python_kernels_agree_bitwise():
    out = assert_compiled_equals_python(_ARM_SCRIPT)
    assert out["tau"].shape == (60, 3)
    # both branches of the conditional integration and of the clipping are exercised
    assert (out["xad"] == 0.0).sum() >= 5 and (out["xad"] != 0.0).sum() >= 100
    limit = out["P"][:, 4 * 3:]
    assert (np.abs(out["xa"]) <= limit).all()
    np.testing.assert_array_equal(out["xa"][0::2], out["xa_in"][0::2])  # no limit: untouched
    assert (out["xa"][1::2] != out["xa_in"][1::2]).sum() >= 10  # clipped


def test_batch_of_seven_gain_sets_equals_seven_single_calls_bitwise():
    rng = np.random.default_rng(7)
    K, n = 7, 2
    pids = _random_arms(rng, K, n)
    P = np.array([p.params() for p in pids])
    assert len({row.tobytes() for row in P}) == K
    for _ in range(5):
        XA, ALPHA, ALPHA_DOT, AREF = _random_batch(rng, K, n)
        TAU, XAD = np.full((K, n), np.nan), np.full((K, n), np.nan)
        active = np.ones(K, dtype=np.bool_)
        active[2] = False
        BATCH_LAW.evaluate(0.0, XA, ALPHA, ALPHA_DOT, AREF, P, TAU, XAD, active)
        XA_proj = XA.copy()
        BATCH_LAW.project(0.0, XA_proj, P, active)
        for k, pid in enumerate(pids):
            if not active[k]:
                assert np.isnan(TAU[k]).all() and np.isnan(XAD[k]).all()
                np.testing.assert_array_equal(XA_proj[k], XA[k])
                continue
            s = ArmState(ALPHA[k], ALPHA_DOT[k])
            ref = (AREF[k, :n], AREF[k, n:2 * n], AREF[k, 2 * n:])
            np.testing.assert_array_equal(TAU[k], pid.output(0.0, XA[k], s, ref))
            np.testing.assert_array_equal(XAD[k], pid.derivative(0.0, XA[k], s, ref))
            np.testing.assert_array_equal(XA_proj[k], pid.post_step(0.0, XA[k]))
            np.testing.assert_array_equal(arm_reference_row(ref), AREF[k])


def test_params_row_layout_and_no_limit_is_inf():
    pid = ArmPID(2, [1.0, 2.0], 3.0, [4.0, 5.0], inertia_ff=[0.1, 0.2])
    np.testing.assert_array_equal(
        pid.params(), [1.0, 2.0, 3.0, 3.0, 4.0, 5.0, 0.1, 0.2, np.inf, np.inf])
    assert pid.batch_law() is BATCH_LAW is ArmPID(3).batch_law()
    with pytest.raises(ValueError):
        pid.params()[0] = 0.0
    np.testing.assert_array_equal(pid.post_step(0.0, np.array([1e300, -1e300])), [1e300, -1e300])
    assert pid.estimates(np.zeros((10, 2))) == {}
    with pytest.raises(ConfigError, match=r"xc must have shape \(2,\)"):
        pid.post_step(0.0, np.zeros(3))
