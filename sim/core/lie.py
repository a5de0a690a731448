"""Configuration manifolds of the plants: ``integrate`` and the RKMK chart rate, compiled.

A plant's configuration ``q`` and velocity ``v`` are cut into segments (its
*layout*), each one of:

- ``SEG_SE3``: Pinocchio's free flyer, ``q = [p_world (3), quat xyzw (4)]``,
  ``v = [v_body, omega_body]`` (LOCAL), chart coordinates ``xi`` (6):
  ``integrate(q, xi) = q * exp6(xi)``, the SE(3) exponential in the base's local
  frame, written as Pinocchio 4 writes it (quaternion ``exp6``, sign alignment and
  first-order renormalization of the quaternion);
- ``SEG_RN``: Euclidean coordinates (revolute and prismatic joints, positions),
  ``integrate(q, xi) = q + xi``;
- ``SEG_SO2``: a continuous joint (Pinocchio's revolute-unbounded joint),
  ``q = (cos a, sin a)``, ``v = a_dot``, chart coordinate ``xi`` (1);
- ``SEG_ROTMAT``: a rotation matrix as nine Euclidean coordinates (row-major),
  ``v = omega_body`` (3), ``xi`` (9), ``q_dot = R S(omega)``: the rigid vehicle of
  the proofs (``sim.plants.rigid``), whose R is integrated as a matrix.

RK4 on the manifold is done in the Munthe-Kaas way (RKMK, ``sim.core.integrators``):
stages live in the chart ``q = integrate(q0, xi)``, whose ODE is
``xi_dot = dexp^-1_xi(v)``. For SE(3), ``dexp^-1_xi = (I + E)^-1`` with
``E = Jexp6(xi) - I = O(xi)`` (``Jexp6`` = Pinocchio's ``dIntegrate`` with respect to
xi, the right Jacobian of exp), expanded to ``v - E v + E (E v)``, exact to the order
RK4 needs; for the joints ``E = 0``; for ``SEG_ROTMAT`` the chart is the identity
and ``xi_dot = (R0 + xi) S(omega)``.

A layout is an int64 array (n_seg, LAYOUT_COLS) with columns ``kind, iq, nq, ixi,
nxi, iv, nv`` (offsets and sizes of the segment in q, xi and v). Every kernel is
written on scalars (``math.*``), so the compiled and the Python code
(``UAM_NO_JIT=1``) give the same bits.
"""

from __future__ import annotations

import math

import numpy as np

from uam_pin.errors import InputError
from uam_pin.jit import njit

__all__ = [
    "SEG_SE3",
    "SEG_RN",
    "SEG_SO2",
    "SEG_ROTMAT",
    "LAYOUT_COLS",
    "Layout",
    "layout_of_model",
    "rigid_layout",
    "integrate_row",
    "chart_rate_row",
    "integrate_rows",
    "chart_rate_rows",
]

SEG_SE3, SEG_RN, SEG_SO2, SEG_ROTMAT = 0, 1, 2, 3
_KIND, _IQ, _NQ, _IXI, _NXI, _IV, _NV = 0, 1, 2, 3, 4, 5, 6
LAYOUT_COLS = 7

_EPS = float(np.finfo(float).eps)
#: Pinocchio's TaylorSeriesExpansion<double>::precision<3>(): eps^(1/4).
_TS_PREC = _EPS ** 0.25


class Layout:
    """The segments of a configuration space (see the module docstring).

    Attributes:
        table: (n_seg, LAYOUT_COLS) int64, the kernels' view.
        nq, nv, nxi: sizes of q, v and the chart coordinates xi.
    """

    def __init__(self, segments: list[tuple[int, int, int]]):
        rows, iq, ixi, iv = [], 0, 0, 0
        for kind, nq, nv in segments:
            nxi = 9 if kind == SEG_ROTMAT else nv
            rows.append((kind, iq, nq, ixi, nxi, iv, nv))
            iq, ixi, iv = iq + nq, ixi + nxi, iv + nv
        self.table = np.array(rows, dtype=np.int64).reshape(-1, LAYOUT_COLS)
        self.nq, self.nv, self.nxi = iq, iv, ixi


def _is_unbounded(shortname: str) -> bool:
    """A revolute-unbounded (continuous) joint: JointModelRUBX/Y/Z or ...Unbounded..."""
    return shortname.startswith("JointModelRUB") or "Unbounded" in shortname


def layout_of_model(model) -> Layout:
    """The layout of a Pinocchio model whose root is a free flyer.

    Joints with nq == nv are Euclidean (revolute, prismatic); revolute-unbounded
    (continuous) joints are ``SEG_SO2``; consecutive Euclidean joints are merged.

    Raises:
        InputError: the root is not a free flyer, or a joint of another kind (spherical,
            planar, composite) is present; the message names it.
    """
    segments: list[list[int]] = []
    for i in range(1, model.njoints):
        joint = model.joints[i]
        name, short = model.names[i], joint.shortname()
        if i == 1:
            if short != "JointModelFreeFlyer":
                raise InputError(
                    f"joint {name!r}: the root joint must be a free flyer, got {short}"
                )
            segments.append([SEG_SE3, 7, 6])
        elif joint.nq == joint.nv:
            if segments[-1][0] == SEG_RN:
                segments[-1][1] += joint.nq
                segments[-1][2] += joint.nv
            else:
                segments.append([SEG_RN, joint.nq, joint.nv])
        elif joint.nq == 2 and joint.nv == 1 and _is_unbounded(short):
            segments.append([SEG_SO2, 2, 1])
        else:
            raise InputError(
                f"joint {name!r}: {short} (nq = {joint.nq}, nv = {joint.nv}) is not supported; "
                "use revolute, prismatic or continuous joints"
            )
    layout = Layout([tuple(s) for s in segments])
    if (layout.nq, layout.nv) != (model.nq, model.nv):  # joints not in index order
        raise InputError("model: joint coordinates are not contiguous in joint order")
    return layout


def rigid_layout() -> Layout:
    """p (3, Euclidean, q_dot = v) and R (SEG_ROTMAT, q_dot = R S(omega))."""
    return Layout([(SEG_RN, 3, 3), (SEG_ROTMAT, 9, 3)])


# ---------------------------------------------------------------------- SE(3) pieces
@njit(cache=True)
def _quat_rotate(x, y, z, w, v0, v1, v2):
    """Eigen's ``quat * v``: v + w (2 u x v) + u x (2 u x v), u = (x, y, z)."""
    uv0 = y * v2 - z * v1
    uv1 = z * v0 - x * v2
    uv2 = x * v1 - y * v0
    uv0, uv1, uv2 = uv0 + uv0, uv1 + uv1, uv2 + uv2
    return (
        v0 + w * uv0 + (y * uv2 - z * uv1),
        v1 + w * uv1 + (z * uv0 - x * uv2),
        v2 + w * uv2 + (x * uv1 - y * uv0),
    )


@njit(cache=True)
def _se3_integrate(q0, xi, out):
    """``q0 * exp6(xi)`` for a free-flyer block (Pinocchio 4's integrate, quaternion form)."""
    l0, l1, l2 = xi[0], xi[1], xi[2]
    w0, w1, w2 = xi[3], xi[4], xi[5]
    ww = w0 * w0 + w1 * w1 + w2 * w2
    # exp6: the translation V(w) l
    t2 = ww + _EPS * _EPS
    t = math.sqrt(t2)
    if t < _TS_PREC:
        alpha_wxv = 0.5 - t2 / 24.0
        alpha_w2 = 1.0 / 6.0 - t2 / 120.0
    else:
        inv_t2 = 1.0 / t2
        alpha_wxv = (1.0 - math.cos(t)) * inv_t2
        alpha_w2 = (t - math.sin(t)) * inv_t2 / t
    c0 = w1 * l2 - w2 * l1  # w x l
    c1 = w2 * l0 - w0 * l2
    c2 = w0 * l1 - w1 * l0
    d0 = w1 * c2 - w2 * c1  # w x (w x l)
    d1 = w2 * c0 - w0 * c2
    d2 = w0 * c1 - w1 * c0
    e0 = l0 + alpha_wxv * c0 + alpha_w2 * d0
    e1 = l1 + alpha_wxv * c1 + alpha_w2 * d1
    e2 = l2 + alpha_wxv * c2 + alpha_w2 * d2
    # exp3: the rotation as a quaternion (angle-axis, or its Taylor expansion)
    if ww > _TS_PREC:
        tb = math.sqrt(ww + _EPS * _EPS)
        s, cw = math.sin(tb * 0.5), math.cos(tb * 0.5)
        ex, ey, ez, ew = s * (w0 / tb), s * (w1 / tb), s * (w2 / tb), cw
    else:
        t2_2 = ww / 4.0
        f = 0.5 * (1.0 - t2_2 / 6.0 + t2_2 * t2_2 / 120.0)
        ex, ey, ez = f * w0, f * w1, f * w2
        ew = 1.0 - t2_2 / 2.0 + t2_2 * t2_2 / 24.0
    x, y, z, w = q0[3], q0[4], q0[5], q0[6]
    r0, r1, r2 = _quat_rotate(x, y, z, w, e0, e1, e2)
    out[0] = r0 + q0[0]
    out[1] = r1 + q0[1]
    out[2] = r2 + q0[2]
    nw = w * ew - x * ex - y * ey - z * ez
    nx = w * ex + x * ew + y * ez - z * ey
    ny = w * ey + y * ew + z * ex - x * ez
    nz = w * ez + z * ew + x * ey - y * ex
    if nx * x + ny * y + nz * z + nw * w < 0.0:
        nx, ny, nz, nw = -nx, -ny, -nz, -nw
    alpha = (3.0 - (nx * nx + ny * ny + nz * nz + nw * nw)) / 2.0  # first-order normalize
    out[3] = nx * alpha
    out[4] = ny * alpha
    out[5] = nz * alpha
    out[6] = nw * alpha


@njit(cache=True)
def _jexp6_minus_identity(xi):
    """The blocks of E = Jexp6(xi) - I (Pinocchio's formulas): (A, B) as 9-tuples,
    E = [[A, B], [0, A]] with A = Jexp3(w) - I and B the translation-rotation block."""
    l0, l1, l2 = xi[0], xi[1], xi[2]
    w0, w1, w2 = xi[3], xi[4], xi[5]
    n2 = w0 * w0 + w1 * w1 + w2 * w2
    n = math.sqrt(n2)
    if n < _TS_PREC:
        a = 1.0 - n2 / 6.0
        b = -1.0 / 2.0 - n2 / 24.0
        c = 1.0 / 6.0 - n2 / 120.0
        beta = 1.0 / 12.0 + n2 / 720.0
        beta_dot = 1.0 / 360.0
    else:
        n_inv = 1.0 / n
        n2_inv = n_inv * n_inv
        sn, cn = math.sin(n), math.cos(n)
        a = sn * n_inv
        b = -(1.0 - cn) * n2_inv
        c = n2_inv * (1.0 - a)
        inv_2_2ct = 1.0 / (2.0 * (1.0 - cn))
        beta = n2_inv - sn * n_inv * inv_2_2ct
        beta_dot = -2.0 * n2_inv * n2_inv + (1.0 + sn * n_inv) * n2_inv * inv_2_2ct
    # J3 = Jexp3(w) (right Jacobian of exp on SO(3))
    cw0, cw1, cw2 = c * w0, c * w1, c * w2
    j00, j01, j02 = a + cw0 * w0, -b * w2 + cw0 * w1, b * w1 + cw0 * w2
    j10, j11, j12 = b * w2 + cw1 * w0, a + cw1 * w1, -b * w0 + cw1 * w2
    j20, j21, j22 = -b * w1 + cw2 * w0, b * w0 + cw2 * w1, a + cw2 * w2
    # p = J3^T l, w.p, and J = S(p)/2 + (beta_dot w.p) w w^T - (n2 beta_dot + 2 beta) p w^T
    #                          + (w.p) beta I + beta w p^T
    p0 = j00 * l0 + j10 * l1 + j20 * l2
    p1 = j01 * l0 + j11 * l1 + j21 * l2
    p2 = j02 * l0 + j12 * l1 + j22 * l2
    wp = w0 * p0 + w1 * p1 + w2 * p2
    g1 = beta_dot * wp
    g2 = n2 * beta_dot + 2.0 * beta
    g3 = wp * beta
    m00 = g1 * w0 * w0 - g2 * p0 * w0 + g3 + beta * w0 * p0
    m01 = -0.5 * p2 + g1 * w0 * w1 - g2 * p0 * w1 + beta * w0 * p1
    m02 = 0.5 * p1 + g1 * w0 * w2 - g2 * p0 * w2 + beta * w0 * p2
    m10 = 0.5 * p2 + g1 * w1 * w0 - g2 * p1 * w0 + beta * w1 * p0
    m11 = g1 * w1 * w1 - g2 * p1 * w1 + g3 + beta * w1 * p1
    m12 = -0.5 * p0 + g1 * w1 * w2 - g2 * p1 * w2 + beta * w1 * p2
    m20 = -0.5 * p1 + g1 * w2 * w0 - g2 * p2 * w0 + beta * w2 * p0
    m21 = 0.5 * p0 + g1 * w2 * w1 - g2 * p2 * w1 + beta * w2 * p1
    m22 = g1 * w2 * w2 - g2 * p2 * w2 + g3 + beta * w2 * p2
    # B = -J3 J
    b00 = -(j00 * m00 + j01 * m10 + j02 * m20)
    b01 = -(j00 * m01 + j01 * m11 + j02 * m21)
    b02 = -(j00 * m02 + j01 * m12 + j02 * m22)
    b10 = -(j10 * m00 + j11 * m10 + j12 * m20)
    b11 = -(j10 * m01 + j11 * m11 + j12 * m21)
    b12 = -(j10 * m02 + j11 * m12 + j12 * m22)
    b20 = -(j20 * m00 + j21 * m10 + j22 * m20)
    b21 = -(j20 * m01 + j21 * m11 + j22 * m21)
    b22 = -(j20 * m02 + j21 * m12 + j22 * m22)
    A = (j00 - 1.0, j01, j02, j10, j11 - 1.0, j12, j20, j21, j22 - 1.0)
    B = (b00, b01, b02, b10, b11, b12, b20, b21, b22)
    return A, B


@njit(cache=True)
def _apply_e(A, B, x0, x1, x2, x3, x4, x5):
    """E x for E = [[A, B], [0, A]] (9-tuples, row-major) and x = (x0..x5)."""
    return (
        A[0] * x0 + A[1] * x1 + A[2] * x2 + B[0] * x3 + B[1] * x4 + B[2] * x5,
        A[3] * x0 + A[4] * x1 + A[5] * x2 + B[3] * x3 + B[4] * x4 + B[5] * x5,
        A[6] * x0 + A[7] * x1 + A[8] * x2 + B[6] * x3 + B[7] * x4 + B[8] * x5,
        A[0] * x3 + A[1] * x4 + A[2] * x5,
        A[3] * x3 + A[4] * x4 + A[5] * x5,
        A[6] * x3 + A[7] * x4 + A[8] * x5,
    )


@njit(cache=True)
def _se3_chart_rate(xi, v, out):
    """xi_dot = dexp^-1_xi(v) to third order, ``v - E v + E (E v)``, E = Jexp6(xi) - I."""
    A, B = _jexp6_minus_identity(xi)
    e = _apply_e(A, B, v[0], v[1], v[2], v[3], v[4], v[5])
    ee = _apply_e(A, B, e[0], e[1], e[2], e[3], e[4], e[5])
    for i in range(6):
        out[i] = v[i] - e[i] + ee[i]


# ---------------------------------------------------------------------- the rows
@njit(cache=True)
def integrate_row(layout, q0, xi, out):
    """``out = integrate(q0, xi)`` on the manifold of ``layout`` (module docstring)."""
    for s in range(layout.shape[0]):
        kind, iq, nq, ixi = layout[s, _KIND], layout[s, _IQ], layout[s, _NQ], layout[s, _IXI]
        if kind == SEG_SE3:
            _se3_integrate(q0[iq : iq + 7], xi[ixi : ixi + 6], out[iq : iq + 7])
        elif kind == SEG_SO2:
            ca, sa = q0[iq], q0[iq + 1]
            c, sn = math.cos(xi[ixi]), math.sin(xi[ixi])
            x, y = c * ca - sn * sa, sn * ca + c * sa
            f = (3.0 - (x * x + y * y)) / 2.0  # first-order normalization, as Pinocchio
            out[iq] = x * f
            out[iq + 1] = y * f
        else:  # SEG_RN, SEG_ROTMAT: Euclidean
            for i in range(nq):
                out[iq + i] = q0[iq + i] + xi[ixi + i]


@njit(cache=True)
def chart_rate_row(layout, q0, xi, v, out, xi_is_zero):
    """``out = xi_dot = dexp^-1_xi(v)`` (module docstring); ``xi_is_zero``: xi = 0 (the
    first RK4 stage, where the rate of a Lie segment is v itself)."""
    for s in range(layout.shape[0]):
        kind = layout[s, _KIND]
        iq, ixi, nxi, iv = layout[s, _IQ], layout[s, _IXI], layout[s, _NXI], layout[s, _IV]
        if kind == SEG_SE3 and not xi_is_zero:
            _se3_chart_rate(xi[ixi : ixi + 6], v[iv : iv + 6], out[ixi : ixi + 6])
        elif kind == SEG_ROTMAT:
            w0, w1, w2 = v[iv], v[iv + 1], v[iv + 2]
            for r in range(3):  # (R0 + xi) S(omega), row by row
                o = 3 * r
                if xi_is_zero:
                    a0, a1, a2 = q0[iq + o], q0[iq + o + 1], q0[iq + o + 2]
                else:
                    a0 = q0[iq + o] + xi[ixi + o]
                    a1 = q0[iq + o + 1] + xi[ixi + o + 1]
                    a2 = q0[iq + o + 2] + xi[ixi + o + 2]
                out[ixi + o] = a1 * w2 - a2 * w1
                out[ixi + o + 1] = a2 * w0 - a0 * w2
                out[ixi + o + 2] = a0 * w1 - a1 * w0
        else:  # SE(3) at xi = 0, Euclidean and continuous joints: E = 0
            for i in range(nxi):
                out[ixi + i] = v[iv + i]


@njit(cache=True)
def integrate_rows(layout, Q0, XI, OUT, active):
    """:func:`integrate_row` over a batch (K, ...)."""
    for k in range(Q0.shape[0]):
        if active[k]:
            integrate_row(layout, Q0[k], XI[k], OUT[k])


@njit(cache=True)
def chart_rate_rows(layout, Q0, XI, VS, OUT, active):
    """:func:`chart_rate_row` over a batch (K, ...)."""
    for k in range(Q0.shape[0]):
        if active[k]:
            chart_rate_row(layout, Q0[k], XI[k], VS[k], OUT[k], False)
