"""The leaf module of rotations: one wrap convention, Euler angles, compiled == Python."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uam_pin import rotations as rot
from uam_pin.errors import ConventionError


def test_wrap_is_the_floored_convention_in_range():
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.normal(0.0, 30.0, 5000), [math.pi, -math.pi, 0.0, 3 * math.pi]])
    w = rot.wrap_angles(x)
    assert np.all((w >= -math.pi) & (w < math.pi))
    assert np.allclose(np.cos(w), np.cos(x), atol=1e-12) and np.allclose(
        np.sin(w), np.sin(x), atol=1e-12
    )
    # the array form, the compiled scalar and Python's % give the same bits
    assert all(rot.wrap(float(a)) == b == (float(a) + math.pi) % (2 * math.pi) - math.pi
               for a, b in zip(x, w, strict=True))
    assert math.isnan(rot.wrap(math.nan))


def test_euler_round_trip_and_gimbal_lock():
    rng = np.random.default_rng(1)
    for _ in range(200):
        eta = rng.uniform([-3.0, -1.5, -3.1], [3.0, 1.5, 3.1])
        R = rot.R_from_euler_zyx(eta)
        assert np.allclose(rot.euler_zyx_from_R(R), eta, atol=1e-12)
    with pytest.raises(ConventionError, match="gimbal lock"):
        rot.euler_zyx_from_R(rot.R_from_euler_zyx([0.1, math.pi / 2, 0.2]))


def test_vector_helpers_match_numpy():
    rng = np.random.default_rng(2)
    for _ in range(100):
        a, b = rng.normal(size=3), rng.normal(size=3)
        assert np.allclose(rot.cross(a, b), np.cross(a, b), rtol=0, atol=1e-15)
        assert rot.dot3(a, b) == a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
        S = rot.skew(a)
        assert np.allclose(S @ b, np.cross(a, b), atol=1e-15)
        assert np.array_equal(rot.vee(S), a)


def test_tuple_algebra_is_the_numpy_formula():
    """vec3, add3, sub3, neg3, scale3, div3, mat_vec, mat_t_vec: the elementwise NumPy
    results exactly (each entry is one operation, or a sum in index order)."""
    rng = np.random.default_rng(4)
    for _ in range(200):
        a, b, M = rng.normal(size=3), rng.normal(size=3), rng.normal(size=(3, 3))
        c = float(rng.normal())
        row = rng.normal(size=12)
        assert rot.vec3(row, 7) == tuple(row[7:10])
        assert rot.add3(a, b) == tuple(a + b)
        assert rot.sub3(a, b) == tuple(a - b)
        assert rot.neg3(a) == tuple(-a)
        assert rot.scale3(c, a) == tuple(c * a)
        assert rot.div3(a, c) == tuple(a / c)
        by_rows = tuple(M[i, 0] * a[0] + M[i, 1] * a[1] + M[i, 2] * a[2] for i in range(3))
        by_cols = tuple(M[0, i] * a[0] + M[1, i] * a[1] + M[2, i] * a[2] for i in range(3))
        assert rot.mat_vec(M.reshape(9), a) == by_rows
        assert rot.mat_t_vec(M.reshape(9), a) == by_cols
        assert np.allclose(by_rows, M @ a, atol=1e-14) and np.allclose(by_cols, M.T @ a, atol=1e-14)


def test_euler_rate_kernels_are_the_matrices_of_frames():
    """W x, W^-1 x, W^-T x, W_dot x and m = e3^T W^-1 (with its rate) are the products
    with uam_pin.frames' W_of_eta / W_dot_of_eta (eq. 2.4) to round-off."""
    from uam_pin.frames import W_dot_of_eta, W_of_eta

    rng = np.random.default_rng(5)
    for _ in range(200):
        eta, eta_dot, x = rng.uniform(-1.4, 1.4, 3), rng.normal(size=3), rng.normal(size=3)
        w = rot.euler_trig(eta[0], eta[1])
        W, W_dot = W_of_eta(eta), W_dot_of_eta(eta, eta_dot)
        W_inv = np.linalg.inv(W)
        np.testing.assert_allclose(rot.W_times(w, x), W @ x, rtol=0, atol=1e-14)
        np.testing.assert_allclose(rot.W_inv_times(w, x), W_inv @ x, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(rot.W_inv_T_times(w, x), W_inv.T @ x, rtol=1e-12,
                                   atol=1e-12)
        np.testing.assert_allclose(rot.W_dot_times(w, eta_dot, x), W_dot @ x, rtol=0,
                                   atol=1e-14)
        np.testing.assert_allclose(rot.W_inv_row3(w), W_inv[2], rtol=1e-12, atol=1e-12)
        h = 1e-6  # d/dt m along eta_dot, by central differences
        m_dot = (np.linalg.inv(W_of_eta(eta + h * eta_dot))[2]
                 - np.linalg.inv(W_of_eta(eta - h * eta_dot))[2]) / (2 * h)
        np.testing.assert_allclose(rot.W_inv_row3_dot(w, eta_dot), m_dot, rtol=1e-6,
                                   atol=1e-6)


def test_compiled_equals_python_bitwise():
    """The kernels give the same bits with numba and as plain Python (UAM_NO_JIT=1)."""
    rng = np.random.default_rng(3)
    for name in ("wrap", "euler_zyx", "cross3", "dot3", "add3", "sub3", "neg3", "scale3",
                 "div3", "mat_vec", "mat_t_vec", "euler_trig", "W_times", "W_inv_times",
                 "W_inv_T_times", "W_dot_times", "W_inv_row3", "W_inv_row3_dot"):
        fn = getattr(rot, name)
        py = getattr(fn, "py_func", fn)
        for _ in range(300):
            a = tuple(rng.normal(size=3))
            if name == "wrap":
                args = (float(rng.normal(0, 20)),)
            elif name == "euler_zyx":
                R = rot.R_from_euler_zyx(rng.uniform(-1.4, 1.4, 3))
                args = (R[0, 0], R[1, 0], R[2, 0], R[2, 1], R[2, 2])
            elif name == "neg3":
                args = (a,)
            elif name == "scale3":
                args = (float(rng.normal()), a)
            elif name == "div3":
                args = (a, float(rng.normal()))
            elif name.startswith("mat"):
                args = (tuple(rng.normal(size=9)), a)
            elif name == "euler_trig":
                args = tuple(float(v) for v in rng.uniform(-1.5, 1.5, 2))
            elif name.startswith("W_"):
                w = rot.euler_trig(*rng.uniform(-1.5, 1.5, 2))
                args = {"W_dot_times": (w, a, tuple(rng.normal(size=3))), "W_inv_row3": (w,),
                        "W_inv_row3_dot": (w, a)}.get(name, (w, a))
            else:
                args = (a, tuple(rng.normal(size=3)))
            assert fn(*args) == py(*args), name
