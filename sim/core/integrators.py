"""The one RK4 (Munthe-Kaas, RKMK4) and the semi-implicit Euler step, as compiled rows.

Every plant integrates through these rows, on the manifold of its layout
(``sim.core.lie``): ``q`` in the chart ``q = integrate(q0, xi)`` with
``xi_dot = dexp^-1_xi(v)``, ``v`` and the Euclidean states ``z`` (controller states
in continuous execution) with plain RK4. The loop drives the stages::

    stage 1:  a1 = f(t, q0, v0)                           (the plant: ABA or eq. 2.50)
    stage s:  K_{s-1} = chart_rate(q0, xi_{s-1}, v_{s-1})  (K_1 = chart_rate(q0, 0, v0))
              xi_s = h_s K_{s-1},  q_s = integrate(q0, xi_s),  v_s = v0 + h_s a_{s-1}
              a_s = f(t + h_s, q_s, v_s)                   h_2 = h_3 = dt/2, h_4 = dt
    finish:   q1 = integrate(q0, dt/6 (K_1 + 2 K_2 + 2 K_3 + K_4)),
              v1 = v0 + dt/6 (a1 + 2 a2 + 2 a3 + a4)

(the sums are accumulated in that order, as the loops before the engine summed them).
Semi-implicit Euler: ``v1 = v0 + dt a(q0, v0)``, ``q1 = integrate(q0, dt chart_rate(q0, 0,
v1))``.

Per vehicle, the RK4 workspace row ``w`` (``workspace_size``) holds
``[xi (nxi) | K (nxi) | K_sum (nxi) | a_sum (nv)]``; z has its stage and sum arrays
(``ZS``, ``ZSUM``). No array is allocated in the loop over vehicles.
"""

from __future__ import annotations

import numpy as np

from sim.core.lie import chart_rate_row, integrate_row, layout_of_model
from uam_pin.jit import njit

__all__ = [
    "workspace_size",
    "stage_h",
    "rk4_prepare_row",
    "rk4_finish_row",
    "euler_finish_row",
    "rk4_prepare",
    "rk4_finish",
    "euler_finish",
    "z_prepare",
    "z_finish",
    "z_euler",
    "rk4_step_aug",
    "rk4_step",
    "euler_step",
]


def workspace_size(nxi: int, nv: int) -> int:
    """Columns of the RK4 workspace row: xi, K, K_sum (nxi each) and a_sum (nv)."""
    return 3 * nxi + nv


@njit(cache=True)
def stage_h(s, dt):
    """h_s of RK4 stage s (1..4): 0, dt/2, dt/2, dt."""
    if s == 1:
        return 0.0
    if s == 4:
        return dt
    return 0.5 * dt


@njit(cache=True)
def rk4_prepare_row(s, dt, layout, nxi, q0, v0, a_prev, w, qs, vs):
    """Stage s (2, 3 or 4) from stage s - 1: its (xi, q_s, v_s) and the sums.

    ``a_prev`` is a_{s-1}; ``vs`` holds v_{s-1} on entry (unused for s = 2) and v_s on
    return; ``qs`` receives q_s.
    """
    h = stage_h(s, dt)
    nv = v0.shape[0]
    xi = w[0:nxi]
    K = w[nxi : 2 * nxi]
    ksum = w[2 * nxi : 3 * nxi]
    asum = w[3 * nxi : 3 * nxi + nv]
    if s == 2:
        chart_rate_row(layout, q0, xi, v0, K, True)
        for i in range(nxi):
            ksum[i] = K[i]
        for i in range(nv):
            asum[i] = a_prev[i]
    else:
        chart_rate_row(layout, q0, xi, vs, K, False)
        for i in range(nxi):
            ksum[i] = ksum[i] + 2.0 * K[i]
        for i in range(nv):
            asum[i] = asum[i] + 2.0 * a_prev[i]
    for i in range(nxi):
        xi[i] = h * K[i]
    integrate_row(layout, q0, xi, qs)
    for i in range(nv):
        vs[i] = v0[i] + h * a_prev[i]


@njit(cache=True)
def rk4_finish_row(dt, layout, nxi, q, v, a4, w, vs):
    """The RK4 combination, written over (q, v) in place; ``vs`` holds v_4, ``a4`` a_4."""
    nv = v.shape[0]
    xi = w[0:nxi]
    K = w[nxi : 2 * nxi]
    ksum = w[2 * nxi : 3 * nxi]
    asum = w[3 * nxi : 3 * nxi + nv]
    chart_rate_row(layout, q, xi, vs, K, False)
    c = dt / 6.0
    for i in range(nxi):
        ksum[i] = ksum[i] + K[i]
        xi[i] = c * ksum[i]
    for i in range(nv):
        asum[i] = asum[i] + a4[i]
        v[i] = v[i] + c * asum[i]
    integrate_row(layout, q, xi, q)  # integrate_row reads each entry of q before writing it


@njit(cache=True)
def euler_finish_row(dt, layout, nxi, q, v, a, w):
    """Semi-implicit Euler over (q, v) in place: v += dt a, q = integrate(q, dt rate(v))."""
    nv = v.shape[0]
    xi = w[0:nxi]
    K = w[nxi : 2 * nxi]
    for i in range(nv):
        v[i] = v[i] + dt * a[i]
    chart_rate_row(layout, q, xi, v, K, True)
    for i in range(nxi):
        xi[i] = dt * K[i]
    integrate_row(layout, q, xi, q)


@njit(cache=True)
def rk4_prepare(s, dt, layout, nxi, Q, V, A, W, QS, VS, active):
    """:func:`rk4_prepare_row` over a batch (A holds a_{s-1}, VS v_{s-1})."""
    for k in range(Q.shape[0]):
        if active[k]:
            rk4_prepare_row(s, dt, layout, nxi, Q[k], V[k], A[k], W[k], QS[k], VS[k])


@njit(cache=True)
def rk4_finish(dt, layout, nxi, Q, V, A, W, VS, active):
    """:func:`rk4_finish_row` over a batch (A holds a_4, VS v_4)."""
    for k in range(Q.shape[0]):
        if active[k]:
            rk4_finish_row(dt, layout, nxi, Q[k], V[k], A[k], W[k], VS[k])


@njit(cache=True)
def euler_finish(dt, layout, nxi, Q, V, A, W, active):
    """:func:`euler_finish_row` over a batch."""
    for k in range(Q.shape[0]):
        if active[k]:
            euler_finish_row(dt, layout, nxi, Q[k], V[k], A[k], W[k])


@njit(cache=True)
def z_prepare(s, dt, Z, ZD, ZS, ZSUM, active):
    """Euclidean stage s (2..4) of z: ZS = z0 + h_s zd_{s-1}, and the running sum."""
    h = stage_h(s, dt)
    for k in range(Z.shape[0]):
        if active[k]:
            for i in range(Z.shape[1]):
                d = ZD[k, i]
                if s == 2:
                    ZSUM[k, i] = d
                else:
                    ZSUM[k, i] = ZSUM[k, i] + 2.0 * d
                ZS[k, i] = Z[k, i] + h * d


@njit(cache=True)
def z_finish(dt, Z, ZD, ZSUM, active):
    """RK4 combination of z in place (ZD holds zd_4)."""
    c = dt / 6.0
    for k in range(Z.shape[0]):
        if active[k]:
            for i in range(Z.shape[1]):
                ZSUM[k, i] = ZSUM[k, i] + ZD[k, i]
                Z[k, i] = Z[k, i] + c * ZSUM[k, i]


@njit(cache=True)
def z_euler(h, Z, ZD, active):
    """Forward Euler of z in place: z += h zd (sampled controller states, Euler plants)."""
    for k in range(Z.shape[0]):
        if active[k]:
            for i in range(Z.shape[1]):
                Z[k, i] = Z[k, i] + h * ZD[k, i]


# ---------------------------------------------------------------------------------
# One vehicle with Python callbacks, on the same rows: the IBVS loop (until it moves
# onto the engine as a camera sensor) and the integrator tests.

_LAYOUTS: dict[int, tuple] = {}


def _layout(model):
    """The layout of a Pinocchio model (kept with the model, so its id stays its own)."""
    entry = _LAYOUTS.get(id(model))
    if entry is None or entry[0] is not model:
        if len(_LAYOUTS) > 64:
            _LAYOUTS.clear()
        lay = layout_of_model(model)
        entry = _LAYOUTS[id(model)] = (model, lay.table, lay.nxi)
    return entry[1], entry[2]


def rk4_step_aug(model, q, v, z, dt: float, deriv_fn):
    """One RKMK4 step of (q, v, z) where ``deriv_fn(q, v, z, stage_dt) -> (v_dot, z_dot)``.

    ``z`` holds Euclidean states integrated together with the plant (controller
    states in continuous execution); ``stage_dt`` is the time offset of the stage
    (0, dt/2, dt/2, dt). Returns (q_next, v_next, z_next).
    """
    layout, nxi = _layout(model)
    q0, v0 = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
    has_z = z.shape[0] > 0
    w = np.zeros(workspace_size(nxi, v0.shape[0]))
    qs, vs = np.empty_like(q0), v0.copy()
    a, zd = deriv_fn(q0, v0, z, 0.0)
    z_sum = zd.copy() if has_z else z
    for s in (2, 3, 4):
        h = stage_h(s, dt)
        rk4_prepare_row(s, dt, layout, nxi, q0, v0, np.asarray(a, dtype=float), w, qs, vs)
        zs = z + h * zd if has_z else z
        a, zd = deriv_fn(qs.copy(), vs.copy(), zs, h)
        if has_z and s < 4:
            z_sum = z_sum + 2.0 * zd
    q1, v1 = q0.copy(), v0.copy()
    rk4_finish_row(dt, layout, nxi, q1, v1, np.asarray(a, dtype=float), w, vs)
    z1 = z + dt / 6.0 * (z_sum + zd) if has_z else z
    return q1, v1, z1


_EMPTY = np.zeros(0)


def rk4_step(model, q, v, dt: float, accel_fn):
    """One RKMK4 step of q_dot = v (on the manifold), v_dot = accel_fn(q, v)."""

    def deriv(qs, vs, z, s):
        return accel_fn(qs, vs), z

    q_next, v_next, _ = rk4_step_aug(model, q, v, _EMPTY, dt, deriv)
    return q_next, v_next


def euler_step(model, q, v, dt: float, accel_fn):
    """Semi-implicit (symplectic) Euler: v' = v + dt a(q, v), q' = integrate(q, dt v')."""
    layout, nxi = _layout(model)
    q1, v1 = np.array(q, dtype=float), np.array(v, dtype=float)
    a = np.asarray(accel_fn(q1.copy(), v1.copy()), dtype=float)
    euler_finish_row(dt, layout, nxi, q1, v1, a, np.zeros(workspace_size(nxi, v1.shape[0])))
    return q1, v1
