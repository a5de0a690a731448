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


def test_compiled_equals_python_bitwise():
    """The kernels give the same bits with numba and as plain Python (UAM_NO_JIT=1)."""
    rng = np.random.default_rng(3)
    for name in ("wrap", "euler_zyx", "cross3", "dot3", "add3", "sub3", "neg3", "scale3",
                 "div3", "mat_vec", "mat_t_vec"):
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
            else:
                args = (a, tuple(rng.normal(size=3)))
            assert fn(*args) == py(*args), name
