"""The geometric law compiled by numba equals the same code run as plain Python, bitwise.

``uam_pin.jit.njit`` compiles the law when numba is present; with ``UAM_NO_JIT=1``
the very same functions run in Python. The law is written on scalars and 3-tuples
with ``math.tanh`` (libm in both), so both give the same bits, on seeded random
states and references, for every term of ``compute`` and for the batch kernel.
"""

from __future__ import annotations

import numpy as np
import pytest
from kernel_subprocess import assert_compiled_equals_python
from scipy.spatial.transform import Rotation

from controllers.geometric import BATCH_LAW, GeometricController
from uam_pin.types import (
    CMD_SIZE,
    TRUTH_SIZE,
    Reference,
    VehicleState,
    reference_row,
    state_row,
)

_SCRIPT = r"""
import numpy as np
from scipy.spatial.transform import Rotation
from controllers.geometric import BATCH_LAW, GeometricController
from uam_pin.types import Reference, VehicleState, reference_row, state_row

def cases():
    rng = np.random.default_rng(11)
    for yaw in ("projection", "euler"):
        for derivatives in ("model", "reference"):
            c = GeometricController(1.8, np.diag([0.03, 0.031, 0.05]),
                                    derivatives=derivatives, yaw=yaw)
            for _ in range(25):
                R = Rotation.from_rotvec(rng.normal(size=3) * 0.5).as_matrix()
                y = VehicleState(rng.normal(size=3), rng.normal(size=3), R, rng.normal(size=3))
                r = Reference(*(rng.normal(size=3) for _ in range(5)), *rng.normal(size=3))
                yield c, y, r

rows, Y, REF, P = [], [], [], []
for c, y, r in cases():
    t = c.compute(y, r)
    rows.append([t.f, *t.M, *t.e_x, *t.e_v, *t.R_d.ravel(), *t.R_d_dot.ravel(), *t.Omega_d,
                 *t.Omega_dot_d, *t.e_R, *t.e_Omega, t.Psi, *t.A, *t.A_dot, *t.A_ddot])
    Y.append(state_row(y)); REF.append(reference_row(r)); P.append(c.params())
K = len(Y)
CMD = np.empty((K, 4))
BATCH_LAW.evaluate(0.0, np.empty((K, 0)), np.array(Y), np.array(REF), np.full((K, 16), np.nan),
                   np.array(P), CMD, np.empty((K, 0)), np.ones(K, dtype=np.bool_))
dump(terms=np.array(rows), cmd=CMD)
"""


def test_compiled_and_plain_python_law_agree_bitwise():
    compiled = assert_compiled_equals_python(_SCRIPT)
    n_terms = 1 + 3 + 3 + 3 + 9 + 9 + 3 + 3 + 3 + 3 + 1 + 3 + 3 + 3
    assert compiled["terms"].shape == (100, n_terms)
    # the batch kernel's command is the (f, M) of compute, row by row
    np.testing.assert_array_equal(compiled["cmd"], compiled["terms"][:, :4])
    # the saturation acts (tanh is not the identity here): the tanh path is exercised
    assert np.abs(compiled["terms"][:, 4:7]).max() > 1.5


def test_output_equals_compute():
    """``output`` (the batch kernel at K = 1) returns exactly the terms of ``compute``."""
    rng = np.random.default_rng(3)
    c = GeometricController(1.8, np.diag([0.03, 0.03, 0.05]))
    for _ in range(10):
        R = Rotation.from_rotvec(rng.normal(size=3)).as_matrix()
        y = VehicleState(rng.normal(size=3), rng.normal(size=3), R, rng.normal(size=3))
        r = Reference(*(rng.normal(size=3) for _ in range(5)), *rng.normal(size=3))
        cmd, terms = c.output(0.0, np.zeros(0), y, r), c.compute(y, r)
        assert cmd.u == terms.f
        np.testing.assert_array_equal(cmd.tau_frd, terms.M)


def _seven_controllers(rng):
    """Seven different gain sets, masses, inertias and both options of each switch."""
    out = []
    for i in range(7):
        J = np.diag(rng.uniform(0.02, 0.06, 3))
        J[0, 1] = J[1, 0] = rng.uniform(-1e-3, 1e-3)
        gains = {"k_x": rng.uniform(5, 30), "k_v": rng.uniform(2, 12),
                 "k_R": rng.uniform(1, 6, 3), "k_Omega": rng.uniform(0.1, 1, 3),
                 "e_x_max": rng.uniform(0.2, 2.0)}
        out.append(GeometricController(
            rng.uniform(1.0, 3.0), J, gains, derivatives=("model", "reference")[i % 2],
            yaw=("projection", "euler")[(i // 2) % 2]))
    return out


def test_batch_of_seven_gain_sets_equals_seven_single_calls_bitwise():
    rng = np.random.default_rng(21)
    ctls = _seven_controllers(rng)
    assert len({c.params().tobytes() for c in ctls}) == 7
    for _ in range(5):
        ys = [VehicleState(rng.normal(size=3), rng.normal(size=3),
                           Rotation.random(random_state=rng).as_matrix(), rng.normal(size=3))
              for _ in ctls]
        rs = [Reference(*(rng.normal(size=3) for _ in range(5)), *rng.normal(size=3))
              for _ in ctls]
        K = len(ctls)
        CMD = np.full((K, CMD_SIZE), np.nan)
        active = np.ones(K, dtype=np.bool_)
        active[3] = False  # a frozen vehicle is skipped, its row untouched
        BATCH_LAW.evaluate(
            0.0, np.empty((K, 0)), np.array([state_row(y) for y in ys]),
            np.array([reference_row(r) for r in rs]), np.full((K, TRUTH_SIZE), np.nan),
            np.array([c.params() for c in ctls]), CMD, np.empty((K, 0)), active)
        for k, (c, y, r) in enumerate(zip(ctls, ys, rs, strict=True)):
            if not active[k]:
                assert np.isnan(CMD[k]).all()
                continue
            one = c.output(0.0, c.x0(), y, r)
            np.testing.assert_array_equal(CMD[k], [one.u, *one.tau_frd])
        assert len({CMD[k, 0] for k in range(K) if active[k]}) == K - 1  # the sets differ


def test_params_row_is_the_documented_layout_and_read_only():
    from controllers import geometric as geo

    c = GeometricController(2.0, np.diag([0.03, 0.04, 0.05]), {"k_R": [1.0, 2.0, 3.0]},
                            derivatives="reference", yaw="euler", gravity=9.8)
    p = c.params()
    assert p.shape == (geo.P_SIZE,) and c.batch_law() is BATCH_LAW
    assert p[geo.P_M] == 2.0 and p[geo.P_G] == 9.8
    np.testing.assert_array_equal(p[geo.P_J:geo.P_J + 9], c.J.ravel())
    np.testing.assert_array_equal(p[geo.P_K_R:geo.P_K_R + 3], [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(p[geo.P_K_X:geo.P_K_X + 3], c.gains["k_x"])
    np.testing.assert_array_equal(p[geo.P_E_X_MAX:geo.P_E_X_MAX + 3], 0.6)
    assert p[geo.P_MODEL] == 0.0 and p[geo.P_PROJECTION] == 0.0
    with pytest.raises(ValueError):
        p[0] = 1.0
    assert GeometricController(2.0, np.eye(3) * 0.03).params()[geo.P_MODEL] == 1.0
