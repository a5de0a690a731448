"""Physics invariants of the integrator and the simulator (issue: simulator tests)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from sim.core.actuators import Mixer, rotor_wrench_flu
from sim.core.integrators import euler_step, rk4_step
from sim.scenarios.config import RunConfig
from sim.scenarios.registry import scenario_config
from uam_pin import UAM
from uam_pin.frames import T_FLIP, from_thesis


@pytest.fixture(scope="module")
def free_uam():
    """The default UAM with gravity switched off (a free-floating system)."""
    uam = UAM.load()
    uam.model.gravity.linear = np.zeros(3)
    return uam


def _momentum(model, q, v) -> np.ndarray:
    """Total linear and angular momentum about the world origin, world frame (6,)."""
    data = model.createData()
    pin.computeCentroidalMomentum(model, data, q, v)
    h_com = data.hg  # about the COM, world axes
    com = data.com[0]
    linear = h_com.linear
    angular = h_com.angular + np.cross(com, linear)
    return np.concatenate([linear, angular])


def _joint_torque(t: float) -> np.ndarray:
    return np.array([0.05 * np.sin(3.0 * t), -0.03 * np.cos(5.0 * t)])


def _run_free(uam, dt: float, step, T: float = 1.0, torques=True):
    data = uam.model.createData()
    rng = np.random.default_rng(4)
    q, v = from_thesis(rng.normal(size=8) * 0.3, rng.normal(size=8) * 0.5)
    tau = np.zeros(uam.nv)
    t = 0.0
    m0, e0 = _momentum(uam.model, q, v), None
    e0 = pin.computeKineticEnergy(uam.model, data, q, v)
    for _ in range(int(round(T / dt))):
        tau[6:] = _joint_torque(t) if torques else 0.0

        def accel(qs, vs, tau=tau):
            return pin.aba(uam.model, data, qs, vs, tau).copy()

        q, v = step(uam.model, q, v, dt, accel)
        t += dt
    m1 = _momentum(uam.model, q, v)
    e1 = pin.computeKineticEnergy(uam.model, data, q, v)
    return np.abs(m1 - m0).max(), abs(e1 - e0) / e0


def test_momentum_is_conserved_and_rk4_drift_has_order_four(free_uam):
    """No gravity, no thrust, arm driven by its own joint torques (internal forces).

    Joint torques are held over each step, which is itself exact for the
    momentum (internal), so the drift is the integrator's: O(dt^4) for RK4.
    """
    drift_coarse, _ = _run_free(free_uam, 4e-3, rk4_step)
    drift_fine, _ = _run_free(free_uam, 2e-3, rk4_step)
    assert drift_fine < 2e-9  # |h| ~ 1 kg m/s; measured 4.4e-10 at dt = 2 ms
    ratio = drift_coarse / drift_fine
    assert 10.0 < ratio < 25.0, ratio  # 2^4 = 16 for a fourth-order method


def test_passive_energy_drift_rk4_below_euler_and_shrinking(free_uam):
    """No gravity, no input, no damping: kinetic energy is a constant of motion."""
    _, rk4_coarse = _run_free(free_uam, 4e-3, rk4_step, torques=False)
    _, rk4_fine = _run_free(free_uam, 2e-3, rk4_step, torques=False)
    _, euler_coarse = _run_free(free_uam, 4e-3, euler_step, torques=False)
    _, euler_fine = _run_free(free_uam, 2e-3, euler_step, torques=False)
    assert rk4_coarse < euler_coarse and rk4_fine < euler_fine
    assert rk4_fine < rk4_coarse and euler_fine < euler_coarse
    assert rk4_fine < 1e-8


def test_hover_with_arm_hanging_straight_down_stays_put():
    """alpha = 0 puts the arm's COM on the thrust axis: u = m g, tau = 0 is an equilibrium."""
    uam = UAM.load()
    data = uam.model.createData()
    q, v = from_thesis(np.array([0, 0, -1.0, 0, 0, 0, 0, 0]), np.zeros(8))
    tau = np.zeros(uam.nv)
    tau[:6] = uam.base_wrench_pin(uam.total_mass * 9.81, np.zeros(3), np.zeros(3), np.zeros(3), q)
    q0 = q.copy()
    for _ in range(2000):
        q, v = rk4_step(
            uam.model, q, v, 1e-3, lambda qs, vs: pin.aba(uam.model, data, qs, vs, tau).copy()
        )
    assert np.abs(q - q0).max() < 1e-12 and np.abs(v).max() < 1e-12


def test_mixer_round_trips_inside_limits_and_clamps_outside():
    mixer = Mixer(UAM.load().rotors)
    rng = np.random.default_rng(2)
    for _ in range(50):
        u = rng.uniform(8.0, 30.0)
        tau = rng.normal(size=3) * np.array([0.3, 0.3, 0.05])
        alloc = mixer.allocate(u, tau)
        if not alloc.saturated:
            assert alloc.u == pytest.approx(u, abs=1e-12)
            assert np.allclose(alloc.tau_frd, tau, atol=1e-12)
    alloc = mixer.allocate(60.0, np.zeros(3))  # above 4 x 9.4 N
    assert alloc.saturated and np.all(alloc.f == mixer.f_max) and alloc.u == pytest.approx(37.6)
    alloc = mixer.allocate(-5.0, np.zeros(3))
    assert alloc.saturated and np.all(alloc.f == 0.0)


def test_ideal_actuators_apply_the_commanded_wrench_beyond_the_rotor_limits():
    """actuators = "ideal" (the thesis's simulations): the kernel row has no limits, so a
    wrench the rotors cannot give (60 N > 4 x 9.4 N, a yaw torque beyond the drag
    authority) is realized as commanded, never saturated; the same command saturates
    the rotor mixer."""
    rotors = UAM.load().rotors
    ideal, real = Mixer(rotors, ideal=True), Mixer(rotors)
    for u, tau in ((60.0, np.array([0.0, 0.0, 0.0])), (-5.0, np.array([1.0, -2.0, 3.0])),
                   (20.0, np.array([0.2, 0.1, 2.0]))):  # fmt: skip
        alloc = ideal.allocate(u, tau)
        assert not alloc.saturated
        assert alloc.u == pytest.approx(u, rel=1e-12, abs=1e-12)
        np.testing.assert_allclose(alloc.tau_frd, tau, rtol=1e-12, atol=1e-12)
        assert real.allocate(u, tau).saturated
    assert ideal.allocate(-5.0, np.zeros(3)).f.min() < 0.0  # negative thrusts are allowed


def test_positive_yaw_torque_spins_the_body_up_through_the_rotor_forces():
    """tau_3 > 0 (FRD) -> rotor thrusts -> forces and drag at the rotor frames -> omega_3 grows.

    The rotor forces are applied one by one as external forces at the rotor frames
    (with the drag torque opposing each rotor's spin), not through the mixer matrix.
    """
    uam = UAM.load(arm=None)
    mixer = Mixer(uam.rotors)
    alloc = mixer.allocate(uam.total_mass * 9.81, np.array([0.0, 0.0, 0.1]))
    assert not alloc.saturated
    data = uam.model.createData()
    q, v = uam.neutral_q(), np.zeros(6)
    fext = [pin.Force.Zero() for _ in range(uam.model.njoints)]
    total = pin.Force.Zero()
    for i, name in enumerate(uam.rotors.frames):
        frame = uam.model.frames[uam.model.getFrameId(name)]
        spin_axis = uam.rotors.spin[i] * np.array([0.0, 0.0, 1.0])  # up for ccw
        drag = -uam.rotors.k_tau_over_k_u * alloc.f[i] * spin_axis  # opposes the spin
        local = pin.Force(np.array([0.0, 0.0, alloc.f[i]]), drag)
        total += frame.placement.act(local)
    fext[1] = total
    a = pin.aba(uam.model, data, q, v, np.zeros(6), fext)
    omega_dot_frd = T_FLIP @ a[3:6]
    assert omega_dot_frd[2] > 0.1 / 0.05 * 0.99  # J_zz = 0.05: 2 rad/s^2
    assert abs(omega_dot_frd[0]) < 1e-9 and abs(omega_dot_frd[1]) < 1e-9
    assert np.allclose(rotor_wrench_flu(uam.rotors) @ alloc.f, total.vector, atol=1e-12)


def _short(name: str, **kw) -> RunConfig:
    cfg = scenario_config(name)
    cfg.update(kw)
    return RunConfig.from_dict(cfg)


def test_logged_coupling_satisfies_eq_2_50_against_logged_accelerations():
    from sim.scenarios.build import build

    cfg = _short("figure8-moving-arm", duration=1.0, disturbance="ch4")
    setup = build(cfg)
    a = setup.run().arrays
    g = np.array([0.0, 0.0, 9.81])
    R = np.array(
        [T_FLIP @ (pin.Quaternion(q[6], *q[3:6]).toRotationMatrix()) @ T_FLIP for q in a["q"]]
    )
    e3 = np.array([0.0, 0.0, 1.0])
    pred = g - (a["u_real"] / a["truth_m"])[:, None] * (R @ e3) + a["truth_d_f"]
    assert np.abs(pred - a["v_dot_ned"]).max() < 1e-9  # eq. 2.50a, [m/s^2]
    w, J = a["omega_frd"], a["truth_J"]
    lhs = np.einsum("nij,nj->ni", J, a["omega_dot_frd"])
    rhs = -np.cross(w, np.einsum("nij,nj->ni", J, w)) + a["tau_real_frd"] + a["truth_d_tau"]
    assert np.abs(lhs - rhs).max() < 1e-10  # eq. 2.50b, [N m]
    assert np.abs(a["truth_d_f"]).max() > 0.1  # the moving arm does disturb the vehicle


def test_payload_grasp_conserves_momentum():
    """A cube at rest joins the arm (perfectly inelastic): total momentum is unchanged."""
    from sim.plants.uam import UamClosedLoop
    from sim.scenarios.build import build

    setup = build(_short("pick-and-place", duration=0.01))
    system = UamClosedLoop([setup.case], setup.timing)
    rng = np.random.default_rng(3)
    q, v = from_thesis(rng.normal(size=8) * 0.3, rng.normal(size=8))
    system.Q[0], system.V[0] = q, v
    before = _momentum(setup.uam.model, q, v)  # the cube at rest adds nothing
    system.grasp(0, 0.0)
    v_after = system.V[0].copy()
    holding = system.plant.group_of[0].model  # the model of the group with the cube
    assert holding.inertias[3].mass > setup.uam.model.inertias[3].mass
    after = _momentum(holding, q, v_after)
    assert np.abs(after - before).max() < 1e-12
    assert np.abs(v_after - v).max() > 1e-3  # the velocity did jump
    system.release(0, 0.0)
    assert system.plant.group_of[0].model.inertias[3] == setup.uam.model.inertias[3]


def test_time_varying_mass_is_a_plant_side_change_seen_in_the_truth():
    """eq. 4.30 as a factor on the vehicle mass: the logged true m follows it exactly."""
    from sim.core.disturbances import mass_factor_eq_4_30
    from sim.scenarios.build import build

    cfg = _short("hover", duration=1.5, disturbance="eq4.30")
    setup = build(cfg)
    a = setup.run().arrays
    uam = setup.uam
    expected = uam.total_mass + uam.vehicle_mass * (
        np.array([mass_factor_eq_4_30(t) for t in a["t"]]) - 1.0
    )
    assert np.abs(a["truth_m"] - expected).max() < 1e-12
    assert a["truth_m"].max() - a["truth_m"].min() > 0.5  # 1.6 kg x 0.5 x sin(...) over 1.5 s


def test_motor_lag_is_first_order():
    from sim.core.actuators import MotorLag

    lag = MotorLag(4, time_constant_s=0.05)
    f_cmd = np.full(4, 2.0)
    for _ in range(50):  # 50 ms = one time constant
        f = lag.step(f_cmd, 1e-3)
    assert f == pytest.approx(2.0 * (1.0 - np.exp(-1.0)), rel=1e-12)
