"""Fixed-step integrators on the configuration manifold of a Pinocchio model.

The state is (q, v) with q on the Lie group of the model (free flyer: SE(3) x R^n)
and v in its tangent space (Pinocchio's LOCAL velocity). RK4 is done in the
Munthe-Kaas way (RKMK): stages live in the chart ``q = integrate(q0, xi)``, whose
ODE is ``xi_dot = dexp^-1_xi(v)``. Applying v directly instead (the naive
scheme) is only second-order accurate on SE(3), which the momentum test shows.
``dexp^-1_xi = (I + E)^-1`` with ``E = dIntegrate/dxi - I = O(xi)`` is expanded to
``I - E + E^2``, exact to the order RK4 needs (the truncation of RKMK4).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["rk4_step", "euler_step", "rk4_step_aug"]

_ARG1 = pin.ArgumentPosition.ARG1

#: Identity matrices by size, so ``dIntegrate - I`` is one subtraction (no per-step eye).
_EYE: dict[int, np.ndarray] = {}


def _chart_rate(model: pin.Model, q0: np.ndarray, xi: np.ndarray, v: np.ndarray) -> np.ndarray:
    """xi_dot = dexp^-1_xi(v) to third order: ``v - E v + E (E v)``."""
    E = pin.dIntegrate(model, q0, xi, _ARG1)
    eye = _EYE.get(E.shape[0])
    if eye is None:
        eye = _EYE[E.shape[0]] = np.eye(E.shape[0])
    E -= eye
    w = E.dot(v)  # ndarray.dot: half the call overhead of ``@`` on these sizes
    return v - w + E.dot(w)


def rk4_step_aug(model: pin.Model, q, v, z, dt: float, deriv_fn):
    """One RKMK4 step of (q, v, z) where ``deriv_fn(q, v, z, stage_dt) -> (v_dot, z_dot)``.

    ``z`` holds Euclidean states integrated together with the plant (controller
    states in continuous execution). ``stage_dt`` is the time offset of the
    stage (0, dt/2, dt/2, dt). Returns (q_next, v_next, z_next). An empty ``z``
    (the sampled loop) skips its stage arithmetic.
    """
    h = 0.5 * dt
    has_z = z.shape[0] > 0
    a1, z1 = deriv_fn(q, v, z, 0.0)
    xi2 = h * v  # k1 = v
    v2 = v + h * a1
    a2, z2 = deriv_fn(pin.integrate(model, q, xi2), v2, z + h * z1 if has_z else z, h)
    k2 = _chart_rate(model, q, xi2, v2)
    xi3 = h * k2
    v3 = v + h * a2
    a3, z3 = deriv_fn(pin.integrate(model, q, xi3), v3, z + h * z2 if has_z else z, h)
    k3 = _chart_rate(model, q, xi3, v3)
    xi4 = dt * k3
    v4 = v + dt * a3
    a4, z4 = deriv_fn(pin.integrate(model, q, xi4), v4, z + dt * z3 if has_z else z, dt)
    k4 = _chart_rate(model, q, xi4, v4)
    c = dt / 6.0
    q_next = pin.integrate(model, q, c * (v + 2.0 * k2 + 2.0 * k3 + k4))
    v_next = v + c * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    z_next = z + c * (z1 + 2.0 * z2 + 2.0 * z3 + z4) if has_z else z
    return q_next, v_next, z_next


_EMPTY = np.zeros(0)


def rk4_step(model: pin.Model, q: np.ndarray, v: np.ndarray, dt: float, accel_fn):
    """One RKMK4 step of q_dot = v (on the manifold), v_dot = accel_fn(q, v)."""

    def deriv(qs, vs, z, s):
        return accel_fn(qs, vs), z

    q_next, v_next, _ = rk4_step_aug(model, q, v, _EMPTY, dt, deriv)
    return q_next, v_next


def euler_step(model: pin.Model, q: np.ndarray, v: np.ndarray, dt: float, accel_fn):
    """Semi-implicit (symplectic) Euler: v' = v + dt a(q, v), q' = integrate(q, dt v')."""
    v_next = v + dt * accel_fn(q, v)
    return pin.integrate(model, q, dt * v_next), v_next
