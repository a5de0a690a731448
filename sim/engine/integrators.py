"""The one RK4 (Munthe-Kaas, RKMK4) and the semi-implicit Euler step, as compiled rows.

Every plant integrates through these rows, on the manifold of its layout
(``sim.engine.lie``): ``q`` in the chart ``q = integrate(q0, xi)`` with
``xi_dot = dexp^-1_xi(v)``, ``v`` and the Euclidean states ``z`` (controller states
in continuous execution) with plain RK4. The loop drives the stages::

    stage 1:  a1 = f(t, q0, v0)                           (the plant: ABA or eq. 2.50)
    stage s:  K_{s-1} = chart_rate(q0, xi_{s-1}, v_{s-1})  (K_1 = chart_rate(q0, 0, v0))
              xi_s = h_s K_{s-1},  q_s = integrate(q0, xi_s),  v_s = v0 + h_s a_{s-1}
              a_s = f(t + h_s, q_s, v_s)                   h_2 = h_3 = dt/2, h_4 = dt
    finish:   q1 = integrate(q0, dt/6 (K_1 + 2 K_2 + 2 K_3 + K_4)),
              v1 = v0 + dt/6 (a1 + 2 a2 + 2 a3 + a4)

(the sums are accumulated in that order, as ``sim/integrator.py`` summed them).
Semi-implicit Euler: ``v1 = v0 + dt a(q0, v0)``, ``q1 = integrate(q0, dt chart_rate(q0, 0,
v1))``.

Per vehicle, the RK4 workspace row ``w`` (``workspace_size``) holds
``[xi (nxi) | K (nxi) | K_sum (nxi) | a_sum (nv)]``; z has its stage and sum arrays
(``ZS``, ``ZSUM``). No array is allocated in the loop over vehicles.
"""

from __future__ import annotations

from sim.engine.lie import chart_rate_row, integrate_row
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
