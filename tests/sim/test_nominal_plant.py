"""Tests of the rigid-vehicle plant of the proofs (sim/plants/rigid.py) against exact solutions."""

from __future__ import annotations

import numpy as np
import pytest

from controllers.base import Controller
from sim.plants.rigid import RigidCase, project_to_so3, run_rigid
from uam_pin.errors import InputError
from uam_pin.frames import R_from_euler_zyx
from uam_pin.model import GRAVITY
from uam_pin.types import Command, Reference

E3 = np.array([0.0, 0.0, 1.0])


def hover_ref(t: float) -> Reference:
    z = np.zeros(3)
    return Reference(p=z, v=z, a=z, j=z, s=z)


class ConstantCommand(Controller):
    """Open loop u, tau constant; one state xc with xc_dot = t (so xc = t^2/2), clamped at cap."""

    name = "constant"

    def __init__(self, u=0.0, tau=(0.0, 0.0, 0.0), F=None, cap=np.inf):
        self.u, self.tau = float(u), np.asarray(tau, dtype=float)
        self.F = None if F is None else np.asarray(F, dtype=float)
        self.cap = cap
        self.post_calls = 0

    def x0(self):
        return np.zeros(1)

    def derivative(self, t, xc, y, r, truth=None):
        return np.array([t])

    def output(self, t, xc, y, r, truth=None):
        return Command(u=self.u, tau_frd=self.tau)

    def force_command(self, t, xc, y, r):
        return self.F

    def estimates(self, xc):
        return {"x": xc[0]}

    def lyapunov(self, t, xc, y, r, truth):
        return truth.m + truth.d_f[0]

    def post_step(self, t, xc):
        self.post_calls += 1
        return np.minimum(xc, self.cap)


def test_free_fall_with_constant_disturbance_is_exact():
    """u = 0: p(t) = p0 + v0 t + (g e3 + d_f) t^2 / 2 (RK4 is exact on polynomials)."""
    d_f = np.array([0.3, -0.2, 0.1])
    p0, v0 = np.array([1.0, 2.0, -3.0]), np.array([0.5, 0.0, -1.0])
    out = run_rigid(
        RigidCase(ConstantCommand(), hover_ref, a=1 / 1.6, J=np.eye(3), d_f=d_f, d_tau=np.zeros(3),
                  p0=p0, v0=v0),
        t_final=1.0, dt=0.01,
    )
    t = out["t"][:, None]
    np.testing.assert_allclose(out["p"], p0 + v0 * t + 0.5 * (GRAVITY * E3 + d_f) * t**2,
                               atol=1e-12)
    np.testing.assert_allclose(out["v"], v0 + (GRAVITY * E3 + d_f) * t, atol=1e-12)
    assert out["status"] == "completed" and out["t"][-1] == pytest.approx(1.0)
    # controller state inside the same RK4: xc = t^2/2 exactly; V sees the truth (m + d_f1)
    np.testing.assert_allclose(out["xc"][:, 0], 0.5 * out["t"] ** 2, atol=1e-13)
    np.testing.assert_allclose(out["estimates"]["x"], 0.5 * out["t"] ** 2, atol=1e-13)
    np.testing.assert_allclose(out["V"], 1.6 + 0.3)


def test_constant_thrust_on_tilted_vehicle():
    """v_dot = g e3 - a u R0 e3 + d_f with R0 fixed (omega = 0): thrust acts along -b3."""
    R0 = R_from_euler_zyx(np.array([0.2, -0.3, 1.0]))
    a, u = 1 / 1.8, 20.0
    out = run_rigid(
        RigidCase(ConstantCommand(u=u), hover_ref, a=a, J=np.diag([0.03, 0.03, 0.05]),
                  d_f=np.zeros(3), d_tau=np.zeros(3), p0=np.zeros(3), R0=R0),
        t_final=0.5, dt=0.01,
    )
    acc = GRAVITY * E3 - a * u * R0 @ E3
    t = out["t"][:, None]
    np.testing.assert_allclose(out["p"], 0.5 * acc * t**2, atol=1e-12)
    np.testing.assert_allclose(out["R"][-1], R0, atol=1e-14)
    np.testing.assert_allclose(out["F"][-1], u * R0 @ E3, atol=1e-12)


def test_constant_torque_spin_up_about_principal_axis():
    """tau = tau1 e1, J diagonal: omega = tau1/J1 t e1 and R = R0 Rx(tau1 t^2 / (2 J1))."""
    J = np.diag([0.03, 0.04, 0.05])
    tau1, d_tau1 = 0.02, 0.01
    R0 = R_from_euler_zyx(np.array([0.0, 0.1, 0.5]))
    out = run_rigid(
        RigidCase(ConstantCommand(tau=[tau1, 0, 0]), hover_ref, a=1.0, J=J, d_f=np.zeros(3),
                  d_tau=[d_tau1, 0, 0], p0=np.zeros(3), R0=R0),
        t_final=1.0, dt=1e-3,
    )
    alpha = (tau1 + d_tau1) / J[0, 0]
    np.testing.assert_allclose(out["omega"][:, 0], alpha * out["t"], atol=1e-12)
    np.testing.assert_allclose(out["omega"][:, 1:], 0.0, atol=1e-14)
    for k in (100, 500, 1000):
        angle = 0.5 * alpha * out["t"][k] ** 2
        c, s = np.cos(angle), np.sin(angle)
        Rx = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
        np.testing.assert_allclose(out["R"][k], R0 @ Rx, atol=1e-10)


def test_torque_free_rigid_body_conserves_energy_and_world_momentum():
    """Non-diagonal J, tau = 0: 1/2 w'Jw and R J w constant (checks -w x Jw and R S(w))."""
    rng = np.random.default_rng(3)
    A = rng.normal(size=(3, 3))
    J = 0.02 * (A @ A.T + np.eye(3))
    omega0 = np.array([2.0, -1.0, 3.0])
    out = run_rigid(
        RigidCase(ConstantCommand(), hover_ref, a=1.0, J=J, d_f=np.zeros(3), d_tau=np.zeros(3),
                  p0=np.zeros(3), omega0=omega0),
        t_final=2.0, dt=1e-3, record_every=10,
    )
    energy = 0.5 * np.einsum("ni,ij,nj->n", out["omega"], J, out["omega"])
    h_world = np.einsum("nij,jk,nk->ni", out["R"], J, out["omega"])
    np.testing.assert_allclose(energy, energy[0], rtol=1e-9)
    np.testing.assert_allclose(h_world, np.broadcast_to(h_world[0], h_world.shape), atol=1e-9)
    RtR = np.einsum("nji,njk->nik", out["R"], out["R"])
    np.testing.assert_allclose(RtR, np.broadcast_to(np.eye(3), RtR.shape), atol=1e-12)
    assert out["t"].shape == (201,)


def test_time_varying_disturbance_callable_and_post_step():
    """d_f(t) = [t, 0, 0] -> p1 = t^3/6 (exact for RK4); post_step runs after every step."""
    ctl = ConstantCommand(cap=0.125)
    out = run_rigid(
        RigidCase(ctl, hover_ref, a=1.0, J=np.eye(3), d_f=lambda t: np.array([t, 0.0, 0.0]),
                  d_tau=np.zeros(3), p0=np.zeros(3)),
        t_final=1.0, dt=0.01,
    )
    np.testing.assert_allclose(out["p"][:, 0], out["t"] ** 3 / 6, atol=1e-12)
    assert ctl.post_calls == 100
    assert out["xc"][:, 0].max() == pytest.approx(0.125)  # clamped by post_step
    np.testing.assert_allclose(out["V"], 1.0 + out["t"])


def test_force_mode_applies_force_directly():
    """Force mode: v_dot = g e3 - a F + d_f; the attitude seen realizes F."""
    F = np.array([1.0, -2.0, 15.0])
    a, d_f = 1 / 1.6, np.array([0.1, 0.2, -0.3])
    out = run_rigid(
        RigidCase(ConstantCommand(F=F), hover_ref, a=a, d_f=d_f, p0=np.array([0.0, 0.0, -1.0]),
                  force_mode=True),
        t_final=1.0, dt=0.01,
    )
    acc = GRAVITY * E3 - a * F + d_f
    t = out["t"][:, None]
    np.testing.assert_allclose(out["p"], np.array([0, 0, -1.0]) + 0.5 * acc * t**2, atol=1e-12)
    np.testing.assert_allclose(out["R"][-1] @ E3, F / np.linalg.norm(F), atol=1e-14)
    np.testing.assert_allclose(out["u"], np.linalg.norm(F))


def test_bad_inputs():
    with pytest.raises(InputError):
        run_rigid(
            RigidCase(ConstantCommand(), hover_ref, a=1.0, J=np.eye(2), d_f=np.zeros(3),
                      d_tau=np.zeros(3), p0=np.zeros(3)),
            t_final=1.0, dt=0.1,
        )
    with pytest.raises(InputError):
        run_rigid(
            RigidCase(ConstantCommand(), hover_ref, a=1.0, J=np.eye(3), d_f=np.zeros(3),
                      d_tau=np.zeros(3), p0=np.zeros(3)),
            t_final=1.0, dt=-0.1,
        )

    class NoForce(Controller):  # a law with an output but no force_command
        def output(self, t, xc, y, r, truth=None):
            return Command(u=0.0, tau_frd=np.zeros(3))

    with pytest.raises(InputError, match="force_command"):
        run_rigid(
            RigidCase(NoForce(), hover_ref, a=1.0, d_f=np.zeros(3), p0=np.zeros(3),
                      force_mode=True),
            t_final=1.0, dt=0.1,
        )


def test_project_to_so3():
    R = R_from_euler_zyx(np.array([0.3, 0.2, -1.0]))
    np.testing.assert_allclose(project_to_so3(R + 1e-6 * np.ones((3, 3))), R, atol=2e-6)
    Q = project_to_so3(R + 1e-3 * np.arange(9.0).reshape(3, 3))
    np.testing.assert_allclose(Q.T @ Q, np.eye(3), atol=1e-14)
    assert np.linalg.det(Q) == pytest.approx(1.0)
