"""Both ways to write a controller run on the engine.

- A plain Python ``Controller`` (``user_controller.UserPD``, what a user writes) runs
  vehicle by vehicle through ``output``/``derivative``/``post_step`` and flies.
- A ``KernelController`` runs once for the whole batch through its compiled
  ``batch_law()`` with stacked per-vehicle parameters, and gives bitwise what the
  same controller gives through its K = 1 object view.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/sim: user_controller

from user_controller import UserPD  # noqa: E402

from controllers.base import BatchLaw, Controller, KernelController  # noqa: E402
from sim.app.batch import build_case, run_cases, timing_of  # noqa: E402
from sim.app.run import resolve_config  # noqa: E402
from sim.core.laws import KernelLaw, PythonLaw, vehicle_law  # noqa: E402
from sim.core.status import RunStatus  # noqa: E402
from uam_pin.jit import njit  # noqa: E402
from uam_pin.types import REF_P, REF_V, STATE_OMEGA, STATE_P, STATE_R, STATE_V  # noqa: E402

G = 9.81


@njit
def _toy_law(t, xc, y, ref, p, cmd, xcd):
    """Position PD with an integral on e_z, attitude PD to a zero-yaw R_d (NED/FRD)."""
    m, kx, kv, ki, kR, kW = p[0], p[1], p[2], p[3], p[4], p[5]
    ex = y[STATE_P] - ref[REF_P]
    ey = y[STATE_P + 1] - ref[REF_P + 1]
    ez = y[STATE_P + 2] - ref[REF_P + 2]
    a0 = -kx * ex - kv * (y[STATE_V] - ref[REF_V])
    a1 = -kx * ey - kv * (y[STATE_V + 1] - ref[REF_V + 1])
    a2 = -kx * ez - kv * (y[STATE_V + 2] - ref[REF_V + 2]) - ki * xc[0] - m * G
    R = y[STATE_R : STATE_R + 9]
    cmd[0] = -(a0 * R[2] + a1 * R[5] + a2 * R[8])  # -A . R e3
    n = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    b3 = (-a0 / n, -a1 / n, -a2 / n)
    c = (0.0, b3[2], -b3[1])  # b3 x e1
    nc = math.sqrt(c[1] * c[1] + c[2] * c[2])
    b2 = (0.0, c[1] / nc, c[2] / nc)
    b1 = (b2[1] * b3[2] - b2[2] * b3[1], b2[2] * b3[0] - b2[0] * b3[2],
          b2[0] * b3[1] - b2[1] * b3[0])  # fmt: skip
    Rd = (b1[0], b2[0], b3[0], b1[1], b2[1], b3[1], b1[2], b2[2], b3[2])
    # e_R = vee(Rd^T R - R^T Rd) / 2
    def rtr(A, B, i, j):  # (A^T B)_ij
        return A[i] * B[j] + A[3 + i] * B[3 + j] + A[6 + i] * B[6 + j]

    e0 = 0.5 * (rtr(Rd, R, 2, 1) - rtr(R, Rd, 2, 1))
    e1 = 0.5 * (rtr(Rd, R, 0, 2) - rtr(R, Rd, 0, 2))
    e2 = 0.5 * (rtr(Rd, R, 1, 0) - rtr(R, Rd, 1, 0))
    cmd[1] = -kR * e0 - kW * y[STATE_OMEGA]
    cmd[2] = -kR * e1 - kW * y[STATE_OMEGA + 1]
    cmd[3] = -kR * e2 - kW * y[STATE_OMEGA + 2]
    xcd[0] = ez


@njit
def _toy_evaluate(t, XC, Y, REF, TR, P, CMD, XCD, active):
    for k in range(XC.shape[0]):
        if active[k]:
            _toy_law(t, XC[k], Y[k], REF[k], P[k], CMD[k], XCD[k])


@njit
def _toy_project(t, XC, P, active):
    for k in range(XC.shape[0]):
        if active[k]:
            XC[k, 0] = min(max(XC[k, 0], -0.2), 0.2)


class ToyKernel(KernelController):
    """A compiled law (module docstring of the test): one implementation, two views."""

    name = "toy-kernel"
    BATCH_LAW = BatchLaw(_toy_evaluate, _toy_project)

    def __init__(self, m, kx=8.0, kv=5.0, ki=1.0, kR=2.0, kW=0.3):
        self.gains = (m, kx, kv, ki, kR, kW)

    def _build_params(self):
        return np.array(self.gains, dtype=float)

    def x0(self):
        return np.zeros(1)

    def estimates(self, xc):  # (n_xc,) or a history (N, n_xc), as KernelControllers take
        return {"ez_integral": np.asarray(xc, dtype=float)[..., 0]}


class PlainView(Controller):
    """A plain controller that calls a KernelController's K = 1 view."""

    name = "plain-view"

    def __init__(self, inner):
        self.inner = inner

    def x0(self):
        return self.inner.x0()

    def output(self, t, xc, y, r, truth=None):
        return self.inner.output(t, xc, y, r, truth)

    def derivative(self, t, xc, y, r, truth=None):
        return self.inner.derivative(t, xc, y, r, truth)

    def post_step(self, t, xc):
        return self.inner.post_step(t, xc)

    def estimates(self, xc):
        return self.inner.estimates(xc)


def _hover_cases(n, duration, controllers):
    cfg = resolve_config("hover", {"duration": duration}, None)
    cases = []
    for i in range(n):
        case = build_case(cfg)
        case.q0 = case.q0.copy()
        case.q0[0:3] += np.array([0.2, -0.1 * i, 0.15])  # start off the set-point
        case.controller = controllers(case, i)
        cases.append(case)
    return cases, timing_of(cfg)


def test_a_plain_python_controller_flies_on_the_engine():
    def make(case, i):
        m, J = case.uam.vehicle_inertia(np.zeros(case.uam.n_arm))
        return UserPD(m, J, kx=8.0 + i)

    cases, timing = _hover_cases(2, 4.0, make)
    assert isinstance(vehicle_law([c.controller for c in cases]), PythonLaw)
    res = run_cases(cases, timing)
    for r in res:
        assert r.status == RunStatus.COMPLETED
        p = r.arrays["p_ned"]
        assert np.linalg.norm(p[0] - [0.0, 0.0, -1.0]) > 0.2
        assert np.linalg.norm(p[-1] - [0.0, 0.0, -1.0]) < 0.02
        integral = r.arrays["est_integral"]
        assert integral.shape == (len(p), 3) and np.abs(integral).max() <= 0.5  # post_step
    assert not np.array_equal(res[0].arrays["q"], res[1].arrays["q"])


@pytest.mark.parametrize("mode", ["sampled", "continuous"])
def test_a_kernel_controller_runs_compiled_and_equals_its_object_view(mode):
    def kernel(case, i):
        m, _ = case.uam.vehicle_inertia(np.zeros(case.uam.n_arm))
        return ToyKernel(m, kx=8.0 + 2.0 * i, kW=0.3 + 0.05 * i)

    cases, timing = _hover_cases(3, 1.0, kernel)
    assert isinstance(vehicle_law([c.controller for c in cases]), KernelLaw)
    compiled = run_cases(cases, timing, mode=mode)
    for c in cases:
        c.controller = PlainView(c.controller)
    assert isinstance(vehicle_law([c.controller for c in cases]), PythonLaw)
    viewed = run_cases(cases, timing, mode=mode)
    for a, b in zip(compiled, viewed, strict=True):
        assert a.status == b.status == RunStatus.COMPLETED
        assert list(a.arrays) == list(b.arrays)
        for key in a.arrays:
            assert a.arrays[key].tobytes() == b.arrays[key].tobytes(), key
    z = [r.arrays["p_ned"][-1, 2] for r in compiled]
    assert np.allclose(z, -1.0, atol=0.05) and len(set(z)) == 3  # three gain sets


def test_a_kernel_controller_whose_law_a_subclass_changes_runs_through_its_methods():
    class Slower(ToyKernel):  # a user's change of the law: its object methods, not the kernel
        def derivative(self, t, xc, y, r, truth=None):
            return 0.5 * super().derivative(t, xc, y, r, truth)

    m = 1.8
    assert isinstance(vehicle_law([ToyKernel(m)]), KernelLaw)
    assert isinstance(vehicle_law([Slower(m)]), PythonLaw)
    assert isinstance(vehicle_law([ToyKernel(m), Slower(m)]), PythonLaw)
