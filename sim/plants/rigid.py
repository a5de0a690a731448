"""The rigid-body plant of the Ch. 4-5 proofs, K vehicles, on the one loop.

This is the plant every Lyapunov argument of the thesis assumes: the UAM-V model of
eq. 2.50 with *exactly* the controller's model structure, constant (or user-given)
unknown parameters and disturbances, no actuator saturation or motor lag, and the
controller's state integrated **inside the same RK4 step** as the plant (continuous
execution: the command is re-evaluated at every stage). It is a test bench for
control laws, not a UAM simulator (that is the multibody plant).

Dynamics (NED world, FRD body, eq. 2.50 / 4.3)::

    p_dot     = v
    v_dot     = g e3 - a u R e3 + d_f          a = 1/m [1/kg], d_f [m/s^2] NED
    R_dot     = R S(omega)
    J omega_dot = -omega x J omega + tau + d_tau      J [kg m^2], d_tau [N m] FRD
    xc_dot    = controller.derivative(t, xc, y, r[, truth])

R is integrated as a 3x3 matrix by RK4 (the ``SEG_ROTMAT`` chart of
``sim.core.lie``) and projected back onto SO(3) after each step (the polar factor,
by Newton's iteration ``X <- (X + X^-T) / 2``); the projection moves R by O(dt^5)
per step. After each step ``xc = controller.post_step(t, xc)``. A vehicle whose p,
R or xc is no longer finite after a step is ``diverged``.

``a``, ``d_f`` and ``d_tau`` may be constants or callables of time ``t -> value``
(e.g. the time-varying d_f of eq. 4.29); the proofs assume constants.

Force mode (``RigidCase(force_mode=True)``) models a *perfect inner loop*: the
controller's force ``F = u R e3`` [N] (NED, from ``controller.force_command``) acts
directly on ``v_dot = g e3 - a F + d_f``. The controller then sees the attitude that
realizes F (eq. 4.4 inverted with the reference yaw ``r.psi``) and omega = 0; the
state is (p, v, xc).

``run_rigid_batch(cases, t_final=..., dt=...)`` returns per case the dict of
``sim/nominal_plant.py``: ``t`` (N,), ``p``, ``v``, ``omega`` (N, 3), ``R`` (N, 3, 3),
``xc`` (N, n_xc), ``u`` (N,), ``tau`` (N, 3), ``F`` (N, 3) (force mode: the applied
force; full mode: u R e3), ``V`` (N,) = ``getattr(controller, V_method)(t, xc, y, r,
Truth(...))`` (NaN if ``truth`` is False or the controller has none),
``estimates`` (name -> (N, ...)) and ``status`` ("completed" | "diverged").
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from sim.core.integrators import rk4_finish, rk4_prepare, stage_h, z_finish, z_prepare
from sim.core.laws import vehicle_law
from sim.core.lie import SEG_RN, Layout, rigid_layout
from sim.core.loop import Timing, run_loop
from sim.core.providers import ReferenceRows
from sim.core.recorder import Field, Recorder
from uam_pin.errors import InputError
from uam_pin.jit import njit
from uam_pin.model import GRAVITY
from uam_pin.rotations import euler_zyx
from uam_pin.types import (
    CMD_SIZE,
    REF_PSI,
    REF_SIZE,
    STATE_ETA,
    STATE_OMEGA,
    STATE_P,
    STATE_R,
    STATE_SIZE,
    STATE_V,
    TRUTH_D_F,
    TRUTH_D_TAU,
    TRUTH_J,
    TRUTH_M,
    TRUTH_SIZE,
)

__all__ = ["RigidCase", "RigidClosedLoop", "run_rigid_batch", "run_rigid", "project_so3_row",
           "project_to_so3", "rigid_fields"]


@dataclass
class RigidCase:
    """One vehicle on the rigid plant (module docstring for the symbols).

    Args:
        controller: a ``controllers.base.Controller`` (force mode: one with
            ``force_command``).
        reference: callable ``t -> uam_pin.types.Reference``.
        a: mass admittance 1/m [1/kg], float or callable of t.
        J: (3, 3) true inertia, FRD [kg m^2] (constant; force mode: only reported in
            the Truth, default identity).
        d_f: (3,) force disturbance [m/s^2] NED, or callable of t.
        d_tau: (3,) torque disturbance [N m] FRD, or callable of t (default 0).
        p0, v0: (3,) initial position [m] / velocity [m/s], NED (v0 default 0).
        R0: (3, 3) initial R_b^n (default identity); omega0 (3,) [rad/s] FRD.
        xc0: initial controller state (default ``controller.x0()``).
        force_mode: the perfect inner loop (module docstring).
    """

    controller: object
    reference: Callable
    a: object
    d_f: object
    p0: object
    J: object = None
    d_tau: object = None
    v0: object = None
    R0: object = None
    omega0: object = None
    xc0: object = None
    force_mode: bool = False


def _as_fn(name: str, value, shape) -> Callable[[float], np.ndarray]:
    if callable(value):
        return value
    arr = np.asarray(value, dtype=float)
    if arr.shape != shape or not np.all(np.isfinite(arr)):
        raise InputError(f"{name}: expected a finite array of shape {shape} or a callable of t")
    return lambda t: arr


def _vec(name: str, value) -> np.ndarray:
    if value is None:
        return np.zeros(3)
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise InputError(f"{name}: expected a finite (3,) vector, got {value!r}")
    return arr.copy()


# ------------------------------------------------------------------------- kernels
@njit(cache=True)
def rigid_state_rows(Q, V, Y, active):
    """State rows of the rigid plant: Q = [p, R (row-major)], V = [v, omega]."""
    for k in range(Q.shape[0]):
        if active[k]:
            q, v, y = Q[k], V[k], Y[k]
            for i in range(3):
                y[STATE_P + i] = q[i]
                y[STATE_V + i] = v[i]
                y[STATE_OMEGA + i] = v[3 + i]
            for i in range(9):
                y[STATE_R + i] = q[3 + i]
            phi, theta, psi = euler_zyx(q[3], q[6], q[9], q[10], q[11])
            y[STATE_ETA] = phi
            y[STATE_ETA + 1] = theta
            y[STATE_ETA + 2] = psi


@njit(cache=True)
def rigid_accel(CMD, TR, ADM, JINV, Q, V, A, active):
    """eq. 2.50: v_dot = g e3 - a u R e3 + d_f, omega_dot = J^-1 (-w x J w + tau + d_tau)."""
    for k in range(Q.shape[0]):
        if not active[k]:
            continue
        q, v, tr, ji, a = Q[k], V[k], TR[k], JINV[k], A[k]
        u, adm = CMD[k, 0], ADM[k]
        f0, f1, f2 = u * q[5], u * q[8], u * q[11]  # u R e3
        a[0] = 0.0 - adm * f0 + tr[TRUTH_D_F]
        a[1] = 0.0 - adm * f1 + tr[TRUTH_D_F + 1]
        a[2] = GRAVITY - adm * f2 + tr[TRUTH_D_F + 2]
        w0, w1, w2 = v[3], v[4], v[5]
        J = tr[TRUTH_J : TRUTH_J + 9]
        jw0 = J[0] * w0 + J[1] * w1 + J[2] * w2
        jw1 = J[3] * w0 + J[4] * w1 + J[5] * w2
        jw2 = J[6] * w0 + J[7] * w1 + J[8] * w2
        b0 = -(w1 * jw2 - w2 * jw1) + CMD[k, 1] + tr[TRUTH_D_TAU]
        b1 = -(w2 * jw0 - w0 * jw2) + CMD[k, 2] + tr[TRUTH_D_TAU + 1]
        b2 = -(w0 * jw1 - w1 * jw0) + CMD[k, 3] + tr[TRUTH_D_TAU + 2]
        a[3] = ji[0] * b0 + ji[1] * b1 + ji[2] * b2
        a[4] = ji[3] * b0 + ji[4] * b1 + ji[5] * b2
        a[5] = ji[6] * b0 + ji[7] * b1 + ji[8] * b2


@njit(cache=True)
def force_accel(F, TR, ADM, A, active):
    """Force mode: v_dot = g e3 - a F + d_f."""
    for k in range(F.shape[0]):
        if active[k]:
            adm = ADM[k]
            A[k, 0] = 0.0 - adm * F[k, 0] + TR[k, TRUTH_D_F]
            A[k, 1] = 0.0 - adm * F[k, 1] + TR[k, TRUTH_D_F + 1]
            A[k, 2] = GRAVITY - adm * F[k, 2] + TR[k, TRUTH_D_F + 2]


@njit(cache=True)
def realize_force(F, REF, Y, CMD, active):
    """Force mode: R_b^n with R e3 = F / |F| and yaw psi_d (eq. 4.4 inverted) into the
    state rows Y, omega = 0, and u = |F| into CMD."""
    for k in range(F.shape[0]):
        if not active[k]:
            continue
        f0, f1, f2 = F[k, 0], F[k, 1], F[k, 2]
        psi = REF[k, REF_PSI]
        u = math.sqrt(f0 * f0 + f1 * f1 + f2 * f2)
        if u <= 0.0:
            phi, theta = 0.0, 0.0
        else:
            c, s = math.cos(psi), math.sin(psi)
            x = (s * f0 - c * f1) / u
            phi = math.asin(min(max(x, -1.0), 1.0))
            theta = math.atan2(c * f0 + s * f1, f2)
        cf, sf = math.cos(phi), math.sin(phi)
        ct, st = math.cos(theta), math.sin(theta)
        cp, sp = math.cos(psi), math.sin(psi)
        y = Y[k]
        R = (ct * cp, sf * st * cp - cf * sp, cp * st * cf + sp * sf,
             ct * sp, sp * st * sf + cp * cf, cf * st * sp - sf * cp,
             -st, ct * sf, ct * cf)  # fmt: skip  # eq. 2.2
        for i in range(9):
            y[STATE_R + i] = R[i]
        for i in range(3):
            y[STATE_OMEGA + i] = 0.0
        e0, e1, e2 = euler_zyx(R[0], R[3], R[6], R[7], R[8])
        y[STATE_ETA] = e0
        y[STATE_ETA + 1] = e1
        y[STATE_ETA + 2] = e2
        CMD[k, 0] = u
        CMD[k, 1] = 0.0
        CMD[k, 2] = 0.0
        CMD[k, 3] = 0.0


@njit(cache=True)
def project_so3_row(R):
    """R (9, row-major) replaced by its polar factor, the nearest rotation (Newton's
    iteration X <- (X + X^-T) / 2, to convergence); unchanged if not finite."""
    for _ in range(8):
        a, b, c, d, e, f, g, h, i = R[0], R[1], R[2], R[3], R[4], R[5], R[6], R[7], R[8]
        c00, c01, c02 = e * i - f * h, f * g - d * i, d * h - e * g  # cofactors
        c10, c11, c12 = c * h - b * i, a * i - c * g, b * g - a * h
        c20, c21, c22 = b * f - c * e, c * d - a * f, a * e - b * d
        det = a * c00 + b * c01 + c * c02
        if not math.isfinite(det) or det == 0.0:
            return
        n = (c00, c01, c02, c10, c11, c12, c20, c21, c22)  # X^-T = cof(X) / det
        change = 0.0
        for j in range(9):
            x = 0.5 * (R[j] + n[j] / det)
            change = max(change, abs(x - R[j]))
            R[j] = x
        if change <= 4e-16:
            return


def project_to_so3(R) -> np.ndarray:
    """The rotation matrix nearest to R (3, 3): the polar factor of
    :func:`project_so3_row` (the K = 1 view)."""
    row = np.array(R, dtype=float).reshape(9)
    project_so3_row(row)
    return row.reshape(3, 3)


@njit(cache=True)
def rigid_after_step(Q, active):
    """Project each R back onto SO(3)."""
    for k in range(Q.shape[0]):
        if active[k]:
            project_so3_row(Q[k, 3:12])


@njit(cache=True)
def finite_codes(Q, V, XC, force_mode, CODE, active):
    """1 where p, R (or v in force mode) or xc is no longer finite, else 0; returns the
    number of such vehicles."""
    n_bad = 0
    for k in range(Q.shape[0]):
        if not active[k]:
            continue
        s = 0.0
        for i in range(Q.shape[1]):
            s += Q[k, i]
        if force_mode:
            for i in range(V.shape[1]):
                s += V[k, i]
        for i in range(XC.shape[1]):
            s += XC[k, i]
        CODE[k] = 0 if math.isfinite(s) else 1
        n_bad += CODE[k]
    return n_bad


@njit(cache=True)
def rigid_record(i, REC, Q, V, Y, CMD, F, XC, LYA, active):
    """Sample i: p, v, R, omega, xc, u, tau, F, V (the columns of :func:`rigid_fields`)."""
    n_xc = XC.shape[1]
    for k in range(Q.shape[0]):
        if not active[k]:
            continue
        r, y = REC[i, k], Y[k]
        for j in range(3):
            r[j] = y[STATE_P + j]
            r[3 + j] = y[STATE_V + j]
            r[15 + j] = y[STATE_OMEGA + j]
        for j in range(9):
            r[6 + j] = y[STATE_R + j]
        for j in range(n_xc):
            r[18 + j] = XC[k, j]
        o = 18 + n_xc
        r[o] = CMD[k, 0]
        for j in range(3):
            r[o + 1 + j] = CMD[k, 1 + j]
            r[o + 4 + j] = F[k, j]
        r[o + 7] = LYA[k]


def rigid_fields(n_xc: int) -> list[Field]:
    """The recorded fields of the rigid plant (the columns of :func:`rigid_record`)."""
    return [Field("t"), Field("p", (3,)), Field("v", (3,)), Field("R", (3, 3)),
            Field("omega", (3,)), Field("xc", (n_xc,)), Field("u"), Field("tau", (3,)),
            Field("F", (3,)), Field("V")]  # fmt: skip


class _TruthRows:
    """TR rows (m = 1/a, J, d_f, d_tau) and the admittance a of each vehicle at t."""

    def __init__(self, cases):
        self.a, self.d_f, self.d_tau, self.J = [], [], [], []
        for c in cases:
            self.a.append(_as_fn("a", c.a, ()))
            self.d_f.append(_as_fn("d_f", c.d_f, (3,)))
            self.d_tau.append(_as_fn("d_tau", np.zeros(3) if c.d_tau is None else c.d_tau, (3,)))
            self.J.append(c.J)
        self._t = math.nan

    def fill(self, t, TR, ADM, active) -> None:
        if t == self._t:
            return
        for k in range(len(self.a)):
            if active[k]:
                a = float(self.a[k](t))
                ADM[k] = a
                TR[k, TRUTH_M] = 1.0 / a
                TR[k, TRUTH_J : TRUTH_J + 9] = self.J[k].reshape(9)
                TR[k, TRUTH_D_F : TRUTH_D_F + 3] = np.asarray(self.d_f[k](t))
                TR[k, TRUTH_D_TAU : TRUTH_D_TAU + 3] = np.asarray(self.d_tau[k](t))
        self._t = t


class RigidClosedLoop:
    """The system of ``run_loop`` for K rigid vehicles (module docstring)."""

    continuous = True
    has_events = False

    def __init__(self, cases: list[RigidCase], timing: Timing, *, truth: bool = True,
                 V_method: str = "lyapunov"):  # fmt: skip
        self.K = K = len(cases)
        self.dt = timing.dt
        modes = {bool(c.force_mode) for c in cases}
        if len(modes) != 1:
            raise InputError("force_mode: one batch is all force mode or all full mode")
        self.force = modes.pop()
        for c in cases:
            if self.force and not callable(getattr(c.controller, "force_command", None)):
                raise InputError(
                    f"controller {getattr(c.controller, 'name', c.controller)!r} has no "
                    "force_command(); force mode needs an inner-outer loop design such as IOABSC"
                )
            J = np.eye(3) if (self.force and c.J is None) else np.asarray(c.J, dtype=float)
            if J.shape != (3, 3) or not np.all(np.isfinite(J)):
                raise InputError(f"J: expected a finite (3, 3) matrix, got shape {J.shape}")
            c.J = J
        self.cases = cases
        self.truth_rows = _TruthRows(cases)
        self.truth, self.V_method = bool(truth), V_method
        self.active = np.ones(K, dtype=np.bool_)
        lay = Layout([(SEG_RN, 3, 3)]) if self.force else rigid_layout()
        self.layout, self.nxi = lay.table, lay.nxi
        nq, nv = (3, 3) if self.force else (12, 6)
        z = np.zeros
        self.Q, self.V = z((K, nq)), z((K, nv))
        for k, c in enumerate(cases):
            self.Q[k, 0:3] = _vec("p0", c.p0)
            self.V[k, 0:3] = _vec("v0", c.v0)
            if not self.force:
                R = np.eye(3) if c.R0 is None else np.array(c.R0, dtype=float)
                if R.shape != (3, 3) or not np.allclose(R.T @ R, np.eye(3), atol=1e-9):
                    raise InputError("R0: expected a (3, 3) rotation matrix")
                self.Q[k, 3:12] = R.reshape(9)
                self.V[k, 3:6] = _vec("omega0", c.omega0)
        self.law = vehicle_law([c.controller for c in cases], V_method)
        self.XC = np.ascontiguousarray(np.stack([
            np.array(c.controller.x0() if c.xc0 is None else c.xc0, dtype=float) for c in cases
        ]))  # fmt: skip
        n_xc = self.XC.shape[1]
        self.refs = ReferenceRows([c.reference for c in cases])
        self.Y, self.REF = z((K, STATE_SIZE)), z((K, REF_SIZE))
        if self.force:
            self.Y[:, STATE_R : STATE_R + 9] = np.eye(3).reshape(9)  # R before the first force
        self.TR, self.ADM = np.full((K, TRUTH_SIZE), np.nan), z(K)
        self.JINV = np.stack([np.linalg.inv(c.J).reshape(9) for c in cases])
        self.CMD, self.F = z((K, CMD_SIZE)), z((K, 3))
        self.XCD, self.XCS, self.XCSUM = z((K, n_xc)), z((K, n_xc)), z((K, n_xc))
        self.A, self.QS, self.VS = z((K, nv)), z((K, nq)), z((K, nv))
        self.W = z((K, 3 * self.nxi + nv))
        self.LYA = np.full(K, np.nan)
        self.CODE = z(K, dtype=np.int64)
        self.R_prev = self.Y[:, STATE_R : STATE_R + 9].copy()
        self.ETA_prev = z((K, 3))
        self.recorder = Recorder(rigid_fields(n_xc), timing.n_out, K, {})

    # ---------------------------------------------------------------- the chain
    def _evaluate(self, t, Q, V, XC) -> None:
        """XCD and A at (t, Q, V, XC): measurement, reference, truth, law, dynamics."""
        active = self.active
        self.refs.fill(t, self.REF, active)
        self.truth_rows.fill(t, self.TR, self.ADM, active)
        if self.force:
            for i in range(3):  # y0: the attitude of the previous force, omega = 0
                self.Y[:, STATE_P + i] = Q[:, i]
                self.Y[:, STATE_V + i] = V[:, i]
            self.Y[:, STATE_R : STATE_R + 9] = self.R_prev
            self.Y[:, STATE_ETA : STATE_ETA + 3] = self.ETA_prev
            self.law.evaluate_force(t, XC, self.Y, self.REF, self.F, active)
            realize_force(self.F, self.REF, self.Y, self.CMD, active)
            self.law.derivative(t, XC, self.Y, self.REF, self.TR, self.XCD, active)
            force_accel(self.F, self.TR, self.ADM, self.A, active)
        else:
            rigid_state_rows(Q, V, self.Y, active)
            self.law.evaluate(t, XC, self.Y, self.REF, self.TR, self.CMD, self.XCD, active)
            rigid_accel(self.CMD, self.TR, self.ADM, self.JINV, Q, V, self.A, active)

    # ---------------------------------------------------------------- the loop's calls
    def events(self, k, t) -> None:
        pass

    def control(self, t, update) -> None:
        """Stage 1: the law and the dynamics at the step start."""
        self._evaluate(t, self.Q, self.V, self.XC)
        if self.force:
            self.R_prev[:] = self.Y[:, STATE_R : STATE_R + 9]
            self.ETA_prev[:] = self.Y[:, STATE_ETA : STATE_ETA + 3]

    def record(self, t) -> None:
        active = self.active
        if self.truth:
            self.law.lyapunov(t, self.XC, self.Y, self.REF, self.TR, self.LYA, active)
        if not self.force:  # F = u R e3
            self.F[:] = self.CMD[:, 0:1] * self.Q[:, [5, 8, 11]]
        rec = self.recorder
        rigid_record(rec.i, rec.REC, self.Q, self.V, self.Y, self.CMD, self.F, self.XC,
                     self.LYA, active)  # fmt: skip
        rec.advance(t, active)

    def step(self, k, t):
        dt, active = self.dt, self.active
        for s in (2, 3, 4):
            ts = t + stage_h(s, dt)
            rk4_prepare(s, dt, self.layout, self.nxi, self.Q, self.V, self.A, self.W, self.QS,
                        self.VS, active)  # fmt: skip
            z_prepare(s, dt, self.XC, self.XCD, self.XCS, self.XCSUM, active)
            self._evaluate(ts, self.QS, self.VS, self.XCS)
        rk4_finish(dt, self.layout, self.nxi, self.Q, self.V, self.A, self.W, self.VS, active)
        z_finish(dt, self.XC, self.XCD, self.XCSUM, active)
        n_bad = finite_codes(self.Q, self.V, self.XC, self.force, self.CODE, active)
        return self.CODE if n_bad else None

    def after_step(self, k, t) -> None:
        if not self.force:
            rigid_after_step(self.Q, self.active)
        self.law.project(t + self.dt, self.XC, self.active)

    def final_codes(self) -> np.ndarray:
        return np.zeros(self.K, dtype=np.int64)

    def reason(self, j, code) -> str:
        return "non-finite state"

    def events_log(self):
        return [[] for _ in range(self.K)]

    def live_extras(self) -> dict:
        return {}

    def result(self, j: int, status) -> dict:
        """Vehicle j's dict (module docstring)."""
        arrays = self.recorder.case_arrays(j)
        if not self.truth:
            arrays["V"][:] = np.nan
        arrays["estimates"] = self.law.estimates(j, arrays["xc"])
        arrays["status"] = str(status)
        return arrays


def _n_steps(t_final: float, dt: float, record_every: int) -> int:
    if not (np.isfinite(dt) and dt > 0 and np.isfinite(t_final) and t_final > 0):
        raise InputError(f"t_final and dt must be finite and > 0, got {t_final!r}, {dt!r}")
    if int(record_every) != record_every or record_every < 1:
        raise InputError(f"record_every must be a positive integer, got {record_every!r}")
    return int(round(t_final / dt))


def run_rigid_batch(cases: list[RigidCase], *, t_final: float, dt: float, record_every: int = 1,
                    truth: bool = True, V_method: str = "lyapunov") -> list[dict]:  # fmt: skip
    """K vehicles on the rigid plant in lockstep, RK4, continuous (module docstring).

    Args:
        t_final: duration [s]; dt: RK4 step [s]; record_every: record each k-th step.
        truth: evaluate ``V`` with the true parameters.
        V_method: the controller method giving V (e.g. ``"lyapunov_inner"``).
    """
    n = _n_steps(t_final, dt, record_every)
    timing = Timing(dt=float(dt), n_steps=n, ctrl_every=1, out_every=int(record_every))
    system = RigidClosedLoop(list(cases), timing, truth=truth, V_method=V_method)
    out = run_loop(system, timing)
    return [system.result(j, out.status[j]) for j in range(system.K)]


def run_rigid(case: RigidCase, **kwargs) -> dict:
    """:func:`run_rigid_batch` of one vehicle."""
    return run_rigid_batch([case], **kwargs)[0]
