"""The nominal plant of the Ch. 4-5 proofs: a bare rigid vehicle, continuous execution.

This is the plant every Lyapunov argument of the thesis assumes (issue 4,
"Verification"): the UAM-V model of eq. 2.50 with *exactly* the controller's
model structure, constant (or user-given) unknown parameters and disturbances,
no actuator saturation or motor lag, and the controller's internal state
integrated **inside the same RK4 step** as the plant (continuous execution: the
command is re-evaluated at every RK4 stage). It is a test bench for control
laws, not a UAM simulator (that is ``sim/simulator.py`` on Pinocchio).

Dynamics (NED world, FRD body, eq. 2.50 / 4.3)::

    p_dot     = v
    v_dot     = g e3 - a u R e3 + d_f          a = 1/m [1/kg], d_f [m/s^2] NED
    R_dot     = R S(omega)
    J omega_dot = -omega x J omega + tau + d_tau      J [kg m^2], d_tau [N m] FRD
    xc_dot    = controller.derivative(t, xc, y, r[, truth])

with the command ``controller.output(t, xc, y, r) -> Command(u, tau_frd)``.
R is integrated as a 3x3 matrix by RK4 and projected back onto SO(3) (polar
decomposition) after each step; the projection moves R by O(dt^5) per step.
After each step ``xc = controller.post_step(t, xc)`` (projection of estimates).

``a``, ``d_f`` and ``d_tau`` may be constants or callables of time ``t -> value``
(e.g. the time-varying d_f of eq. 4.29); the proofs assume constants.

Force mode (``simulate_translational``) models a *perfect inner loop*: the
controller's force ``F = u R e3`` [N] (NED, from ``controller.force_command``)
acts directly on ``v_dot = g e3 - a F + d_f``. The controller then sees the
attitude that realizes F (eq. 4.4 inverted with the reference yaw ``r.psi``)
and omega = 0.

Public API (stable):

``simulate_nominal(controller, reference, *, a, J, d_f, d_tau, p0, v0=None,
R0=None, omega0=None, t_final, dt, record_every=1, truth=True,
V_method="lyapunov", xc0=None) -> dict``

``simulate_translational(controller, reference, *, a, d_f, p0, v0=None,
t_final, dt, J=None, d_tau=None, record_every=1, truth=True,
V_method="lyapunov", xc0=None) -> dict``

The returned dict holds (N = number of recorded samples): ``t`` (N,), ``p``,
``v``, ``omega`` (N, 3), ``R`` (N, 3, 3), ``xc`` (N, n_xc), ``u`` (N,),
``tau`` (N, 3), ``F`` (N, 3) (force mode: applied force; full mode: u R e3),
``V`` (N,) = ``getattr(controller, V_method)(t, xc, y, r, Truth(...))`` (NaN
if ``truth`` is False or the controller has none), ``estimates`` (dict name ->
(N, ...) array from ``controller.estimates(xc)``) and ``status``
(``RunStatus`` completed or diverged; a diverged run is truncated at the last finite
sample).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from sim.core.status import RunStatus
from uam_pin.checks import vector
from uam_pin.errors import InputError
from uam_pin.model import GRAVITY
from uam_pin.rotations import R_from_euler_zyx, skew
from uam_pin.types import Truth, VehicleState

__all__ = ["simulate_nominal", "simulate_translational", "project_to_so3"]

_E3 = np.array([0.0, 0.0, 1.0])


def project_to_so3(R: np.ndarray) -> np.ndarray:
    """The rotation matrix nearest to R (polar decomposition via SVD)."""
    U, _, Vt = np.linalg.svd(R)
    Q = U @ Vt
    if np.linalg.det(Q) < 0:
        U[:, -1] *= -1.0
        Q = U @ Vt
    return Q


def _as_fn(name: str, value, shape) -> Callable[[float], np.ndarray]:
    if callable(value):
        return value
    arr = np.asarray(value, dtype=float)
    if arr.shape != shape or not np.all(np.isfinite(arr)):
        raise InputError(f"{name}: expected a finite array of shape {shape} or a callable of t")
    return lambda t: arr


def _vec3(name: str, value) -> np.ndarray:
    """A copy of the finite (3,) vector ``value``; zeros for None."""
    return np.zeros(3) if value is None else vector(name, value, 3).copy()


def _check_timing(t_final: float, dt: float, record_every: int) -> int:
    if not (np.isfinite(dt) and dt > 0 and np.isfinite(t_final) and t_final > 0):
        raise InputError(f"t_final and dt must be finite and > 0, got {t_final!r}, {dt!r}")
    if int(record_every) != record_every or record_every < 1:
        raise InputError(f"record_every must be a positive integer, got {record_every!r}")
    return int(round(t_final / dt))


class _Recorder:
    """Preallocated sample arrays (no appends in the loop)."""

    def __init__(self, n_samples: int, n_xc: int, est0: dict[str, np.ndarray]):
        self.k = 0
        self.a = {
            "t": np.zeros(n_samples),
            "p": np.zeros((n_samples, 3)),
            "v": np.zeros((n_samples, 3)),
            "R": np.zeros((n_samples, 3, 3)),
            "omega": np.zeros((n_samples, 3)),
            "xc": np.zeros((n_samples, n_xc)),
            "u": np.zeros(n_samples),
            "tau": np.zeros((n_samples, 3)),
            "F": np.zeros((n_samples, 3)),
            "V": np.full(n_samples, np.nan),
        }
        self.est = {k: np.zeros((n_samples,) + np.shape(v)) for k, v in est0.items()}

    def record(self, t, p, v, R, omega, xc, u, tau, F, V, est):
        k = self.k
        a = self.a
        a["t"][k], a["p"][k], a["v"][k], a["R"][k], a["omega"][k] = t, p, v, R, omega
        a["xc"][k], a["u"][k], a["tau"][k], a["F"][k], a["V"][k] = xc, u, tau, F, V
        for name, val in est.items():
            self.est[name][k] = val
        self.k += 1

    def result(self, status: RunStatus) -> dict:
        n = self.k
        out = {key: val[:n] for key, val in self.a.items()}
        out["estimates"] = {key: val[:n] for key, val in self.est.items()}
        out["status"] = status
        return out


class _CachedReference:
    """reference(t), remembering the last few times (RK4 evaluates t + dt/2 twice and t + dt
    again at the next step). The reference must be a pure function of t."""

    def __init__(self, reference):
        self.reference = reference
        self.cache: dict[float, object] = {}

    def __call__(self, t: float):
        r = self.cache.get(t)
        if r is None:
            if len(self.cache) > 4:
                self.cache.clear()
            r = self.cache[t] = self.reference(t)
        return r


def _lyapunov(controller, V_method, t, xc, y, r, truth_obj) -> float:
    if truth_obj is None:
        return np.nan
    fn = getattr(controller, V_method, None)
    if fn is None:
        return np.nan
    try:
        return float(fn(t, xc, y, r, truth_obj))
    except NotImplementedError:
        return np.nan


def simulate_nominal(
    controller,
    reference,
    *,
    a,
    J,
    d_f,
    d_tau,
    p0,
    v0=None,
    R0=None,
    omega0=None,
    t_final: float,
    dt: float,
    record_every: int = 1,
    truth: bool = True,
    V_method: str = "lyapunov",
    xc0: np.ndarray | None = None,
) -> dict:
    """Closed loop of ``controller`` on the nominal rigid vehicle (eq. 2.50), RK4, continuous.

    Args:
        controller: a ``controllers.base.Controller``.
        reference: callable ``t -> uam_pin.types.Reference``.
        a: mass admittance 1/m [1/kg], float or callable of t.
        J: (3, 3) true inertia, FRD [kg m^2] (constant).
        d_f: (3,) force disturbance, NED [m/s^2], or callable of t.
        d_tau: (3,) torque disturbance, FRD [N m], or callable of t.
        p0, v0: (3,) initial position [m] / velocity [m/s], NED (v0 default 0).
        R0: (3, 3) initial R_b^n (default identity); omega0: (3,) [rad/s] FRD (default 0).
        t_final: duration [s]; dt: RK4 step [s]; record_every: record each k-th step.
        truth: if True, evaluate ``V`` with the true parameters.
        V_method: name of the controller method giving V (e.g. "lyapunov_inner").
        xc0: initial controller state (default ``controller.x0()``).

    Returns:
        dict of recorded arrays, see the module docstring.
    """
    n_steps = _check_timing(t_final, dt, record_every)
    a_fn = _as_fn("a", a, ())
    d_f_fn = _as_fn("d_f", d_f, (3,))
    d_tau_fn = _as_fn("d_tau", d_tau, (3,))
    J = np.asarray(J, dtype=float)
    if J.shape != (3, 3) or not np.all(np.isfinite(J)):
        raise InputError(f"J: expected a finite (3, 3) matrix, got shape {J.shape}")
    J_inv = np.linalg.inv(J)
    reference = _CachedReference(reference)
    pass_truth = bool(getattr(controller, "needs_truth", False))

    def truth_at(t):
        return Truth(
            m=1.0 / float(a_fn(t)), J=J, d_f=np.asarray(d_f_fn(t)), d_tau=np.asarray(d_tau_fn(t))
        )

    def evaluate(t, p, v, R, omega, xc):
        y = VehicleState(p=p, v=v, R=R, omega=omega)
        r = reference(t)
        tr = truth_at(t)
        tr_c = tr if pass_truth else None
        cmd = controller.output(t, xc, y, r, tr_c)
        xc_dot = controller.derivative(t, xc, y, r, tr_c)
        tau = np.asarray(cmd.tau_frd, dtype=float)
        F = cmd.u * (R @ _E3)
        v_dot = GRAVITY * _E3 - float(a_fn(t)) * F + tr.d_f
        S = skew(omega)
        R_dot = R @ S
        omega_dot = J_inv @ (-S @ (J @ omega) + tau + tr.d_tau)
        return (v, v_dot, R_dot, omega_dot, xc_dot), (y, r, tr, cmd, F)

    p = _vec3("p0", p0)
    v = _vec3("v0", v0)
    omega = _vec3("omega0", omega0)
    R = np.eye(3) if R0 is None else np.array(R0, dtype=float)
    if R.shape != (3, 3) or not np.allclose(R.T @ R, np.eye(3), atol=1e-9):
        raise InputError("R0: expected a (3, 3) rotation matrix")
    xc = np.array(controller.x0() if xc0 is None else xc0, dtype=float)

    rec = _Recorder(n_steps // record_every + 1, xc.size, controller.estimates(xc))
    status = RunStatus.COMPLETED

    def add(s, ks, h):
        return tuple(si + h * ki for si, ki in zip(s, ks, strict=True))

    for k in range(n_steps + 1):
        t = k * dt
        (k1, info) = evaluate(t, p, v, R, omega, xc)
        if k % record_every == 0:
            y, r, tr, cmd, F = info
            V = _lyapunov(controller, V_method, t, xc, y, r, tr if truth else None)
            rec.record(t, p, v, R, omega, xc, cmd.u, cmd.tau_frd, F, V, controller.estimates(xc))
        if k == n_steps:
            break
        state = (p, v, R, omega, xc)
        k2, _ = evaluate(t + 0.5 * dt, *add(state, k1, 0.5 * dt))
        k3, _ = evaluate(t + 0.5 * dt, *add(state, k2, 0.5 * dt))
        k4, _ = evaluate(t + dt, *add(state, k3, dt))
        p, v, R, omega, xc = (
            s + dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            for s, a1, a2, a3, a4 in zip(state, k1, k2, k3, k4, strict=True)
        )
        if not (np.all(np.isfinite(R)) and np.all(np.isfinite(xc)) and np.all(np.isfinite(p))):
            status = RunStatus.DIVERGED
            break
        R = project_to_so3(R)
        xc = np.asarray(controller.post_step(t + dt, xc), dtype=float)
    return rec.result(status)


def _stage(state, ks, h, R):
    """(p, v, R, xc) at an RK4 stage of the translational state (p, v, xc)."""
    p, v, xc = (si + h * ki for si, ki in zip(state, ks, strict=True))
    return p, v, R, xc


def _R_realizing_force(F: np.ndarray, psi: float) -> np.ndarray:
    """R_b^n with R e3 = F/|F| and yaw psi (eq. 4.4 inverted; perfect inner loop)."""
    u = float(np.linalg.norm(F))
    if u <= 0.0:
        return R_from_euler_zyx(np.array([0.0, 0.0, psi]))
    c, s = np.cos(psi), np.sin(psi)
    phi = np.arcsin(np.clip((s * F[0] - c * F[1]) / u, -1.0, 1.0))
    theta = np.arctan2(c * F[0] + s * F[1], F[2])
    return R_from_euler_zyx(np.array([phi, theta, psi]))


def simulate_translational(
    controller,
    reference,
    *,
    a,
    d_f,
    p0,
    v0=None,
    t_final: float,
    dt: float,
    J=None,
    d_tau=None,
    record_every: int = 1,
    truth: bool = True,
    V_method: str = "lyapunov",
    xc0: np.ndarray | None = None,
) -> dict:
    """Outer loop with a perfect inner loop: ``v_dot = g e3 - a F + d_f``, F applied directly.

    The controller must provide ``force_command(t, xc, y, r) -> F`` (3,) [N], NED.
    It sees ``y = VehicleState(p, v, R(F, r.psi), omega=0)``; its whole state xc is
    integrated in the same RK4 (inner-loop states evolve but do not act on the plant).

    Args:
        controller: a controller with ``force_command``.
        reference: callable ``t -> Reference``.
        a: mass admittance [1/kg] (float or callable of t); d_f: (3,) [m/s^2] NED or callable.
        p0, v0: initial position / velocity, NED.
        t_final, dt, record_every, truth, V_method, xc0: as in ``simulate_nominal``.
        J, d_tau: only reported in the ``Truth`` given to V (default identity, 0).

    Returns:
        dict of recorded arrays as ``simulate_nominal`` (``R``: the realizing attitude,
        ``u = |F|``, ``tau`` = 0, ``F`` = the applied force).
    """
    n_steps = _check_timing(t_final, dt, record_every)
    a_fn = _as_fn("a", a, ())
    d_f_fn = _as_fn("d_f", d_f, (3,))
    d_tau_fn = _as_fn("d_tau", np.zeros(3) if d_tau is None else d_tau, (3,))
    J = np.eye(3) if J is None else np.asarray(J, dtype=float)
    if not callable(getattr(controller, "force_command", None)):
        raise InputError(
            f"controller {getattr(controller, 'name', controller)!r} has no force_command(); "
            "force mode needs an inner-outer loop design such as IOABSC"
        )
    pass_truth = bool(getattr(controller, "needs_truth", False))
    reference = _CachedReference(reference)
    zeros3 = np.zeros(3)

    def evaluate(t, p, v, R_prev, xc):
        r = reference(t)
        tr = Truth(
            m=1.0 / float(a_fn(t)), J=J, d_f=np.asarray(d_f_fn(t)), d_tau=np.asarray(d_tau_fn(t))
        )
        # The attitude is that of the previous force (a fixed point of F(R)); F of
        # IOABSC does not depend on R, so one evaluation is exact there.
        y0 = VehicleState(p=p, v=v, R=R_prev, omega=zeros3)
        F = np.asarray(controller.force_command(t, xc, y0, r), dtype=float)
        R = _R_realizing_force(F, r.psi)
        y = VehicleState(p=p, v=v, R=R, omega=zeros3)
        xc_dot = controller.derivative(t, xc, y, r, tr if pass_truth else None)
        v_dot = GRAVITY * _E3 - float(a_fn(t)) * F + tr.d_f
        return (v, v_dot, xc_dot), (y, r, tr, F)

    p = _vec3("p0", p0)
    v = _vec3("v0", v0)
    xc = np.array(controller.x0() if xc0 is None else xc0, dtype=float)
    R = np.eye(3)
    rec = _Recorder(n_steps // record_every + 1, xc.size, controller.estimates(xc))
    status = RunStatus.COMPLETED
    for k in range(n_steps + 1):
        t = k * dt
        k1, (y, r, tr, F) = evaluate(t, p, v, R, xc)
        R = y.R
        if k % record_every == 0:
            V = _lyapunov(controller, V_method, t, xc, y, r, tr if truth else None)
            rec.record(
                t,
                p,
                v,
                R,
                zeros3,
                xc,
                float(np.linalg.norm(F)),
                zeros3,
                F,
                V,
                controller.estimates(xc),
            )
        if k == n_steps:
            break
        state = (p, v, xc)
        k2, _ = evaluate(t + 0.5 * dt, *_stage(state, k1, 0.5 * dt, R))
        k3, _ = evaluate(t + 0.5 * dt, *_stage(state, k2, 0.5 * dt, R))
        k4, _ = evaluate(t + dt, *_stage(state, k3, dt, R))
        p, v, xc = (
            s + dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            for s, a1, a2, a3, a4 in zip(state, k1, k2, k3, k4, strict=True)
        )
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(v)) and np.all(np.isfinite(xc))):
            status = RunStatus.DIVERGED
            break
        xc = np.asarray(controller.post_step(t + dt, xc), dtype=float)
    return rec.result(status)
