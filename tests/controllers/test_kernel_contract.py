"""Every law module exposes its kernels the same way (controllers.base).

A module constant ``BATCH_LAW`` of one of the three contracts (state feedback, image
features, arm), the controller class's ``BATCH_LAW`` is that object, and the parameter
row has ``P_SIZE`` columns, each ``P_*`` constant inside it.
"""

from __future__ import annotations

from importlib import import_module

import numpy as np
import pytest

from controllers import CONTROLLERS, IMAGE_CONTROLLERS, make_controller
from controllers.arm_pid import ArmPID
from controllers.base import ArmBatchLaw, BatchLaw, ImageFeatureBatchLaw, KernelView
from controllers.ibvs import IbvsController

M, J = 1.8, np.diag([0.03, 0.031, 0.05])


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_state_feedback_laws_expose_batch_law_and_p_columns(name):
    module = import_module(CONTROLLERS[name].split(":")[0])
    c = make_controller(name, M, J)
    assert isinstance(module.BATCH_LAW, BatchLaw)
    assert type(c).BATCH_LAW is module.BATCH_LAW and c.batch_law() is module.BATCH_LAW
    assert c.params().shape == (module.P_SIZE,) and c.params().dtype == np.float64
    columns = {k: v for k, v in vars(module).items() if k.startswith("P_") and k != "P_SIZE"}
    assert columns and all(0 <= v < module.P_SIZE for v in columns.values()), columns


def test_image_feature_and_arm_laws_expose_batch_law_and_p_columns():
    module = import_module(IMAGE_CONTROLLERS["ibvs"].split(":")[0])
    c = IbvsController()
    assert isinstance(module.BATCH_LAW, ImageFeatureBatchLaw) and c.batch_law() is module.BATCH_LAW
    assert c.params().shape == (module.P_SIZE,)
    import controllers.arm_pid as arm

    pid = ArmPID(3)
    assert isinstance(arm.BATCH_LAW, ArmBatchLaw) and pid.batch_law() is arm.BATCH_LAW
    assert pid.params().shape == (arm.P_BLOCKS * 3,)
    for view in (c, pid):  # the one KernelView: a row built once, read-only
        assert isinstance(view, KernelView)
        assert view.params() is view.params() and not view.params().flags.writeable


def _state_ref(rng):
    from uam_pin.rotations import R_from_euler_zyx
    from uam_pin.types import Reference, VehicleState

    y = VehicleState(p=rng.normal(size=3), v=rng.normal(size=3),
                     R=R_from_euler_zyx(rng.uniform(-0.5, 0.5, 3)), omega=rng.normal(size=3))
    return y, Reference(*(rng.normal(size=3) for _ in range(5)), 0.3, 0.1, 0.0)


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_k1_view_rows_are_reused_but_results_are_not(name):
    """The K = 1 view writes into per-instance buffers; what it returns is the caller's."""
    from uam_pin.errors import InputError
    from uam_pin.types import Truth

    rng = np.random.default_rng(3)
    c = make_controller(name, M, J)
    truth = Truth(m=1.9, J=J * 1.1, d_f=rng.normal(size=3), d_tau=0.1 * rng.normal(size=3))
    (y1, r1), (y2, r2) = _state_ref(rng), _state_ref(rng)
    xc = c.x0()
    xd1, cmd1 = c.evaluate(0.2, xc, y1, r1, truth)
    keep = xd1.copy(), cmd1.tau_frd.copy()
    xd2, cmd2 = c.evaluate(0.3, xc, y2, r2, truth)
    np.testing.assert_array_equal(xd1, keep[0])
    np.testing.assert_array_equal(cmd1.tau_frd, keep[1])
    assert not np.array_equal(cmd1.tau_frd, cmd2.tau_frd)
    # the same inputs give the same bits again (nothing of the previous call leaks in)
    xd1b, cmd1b = c.evaluate(0.2, xc, y1, r1, truth)
    np.testing.assert_array_equal(xd1b, xd1)
    np.testing.assert_array_equal(cmd1b.tau_frd, cmd1.tau_frd)
    assert c.post_step(0.2, xc) is not xc or c.batch_law().project is None
    assert c.params() is c.params() and not c.params().flags.writeable
    assert c.uses_kernels() and not c.time_varying_params
    with pytest.raises(InputError, match="xc must have shape"):
        c.output(0.2, np.zeros(xc.size + 1), y1, r1, truth)


def test_overriding_a_k1_view_in_python_means_the_object_view():
    """A subclass that changes output/derivative/post_step/lyapunov/evaluate in Python is
    not what the kernels compute: ``uses_kernels()`` tells the engine to run its object."""
    from controllers.ioabsc import IOABSC

    class FlippedOuterLaws(IOABSC):
        def derivative(self, t, xc, y, r, truth=None):
            xd = super().derivative(t, xc, y, r, truth)
            xd[0:4] *= -1.0
            return xd

    class Stepped(IOABSC):
        def post_step(self, t, xc):
            return super().post_step(t, xc)

    assert IOABSC(M, J).uses_kernels()
    assert not FlippedOuterLaws(M, J).uses_kernels() and not Stepped(M, J).uses_kernels()


def test_time_varying_params_are_refreshed_at_every_call():
    """IOABSC with an analytic attitude reference: its eta_d columns are functions of t
    (``params_at``); the K = 1 view evaluates the kernels on the row at the call's t."""
    from controllers.ioabsc import IOABSC, P_ETA_D

    def eta_ref(t):
        return np.array([0.1 * t, 0.0, 0.2]), np.array([0.1, 0.0, 0.0]), np.zeros(3)

    c = IOABSC(M, J, attitude_reference=eta_ref)
    assert c.time_varying_params and not IOABSC(M, J).time_varying_params
    assert np.all(np.isnan(c.params()[P_ETA_D : P_ETA_D + 3]))
    np.testing.assert_array_equal(c.params_at(2.0)[P_ETA_D : P_ETA_D + 3], eta_ref(2.0)[0])
    y, r = _state_ref(np.random.default_rng(4))
    xc = c.x0()
    P = c.params_at(2.0).reshape(1, -1)
    law = c.batch_law()
    from uam_pin.types import reference_row, state_row, truth_row

    CMD, XCD = np.empty((1, 4)), np.empty((1, xc.size))
    law.evaluate(2.0, xc.reshape(1, -1).copy(), state_row(y).reshape(1, -1),
                 reference_row(r).reshape(1, -1), truth_row(None).reshape(1, -1), P, CMD, XCD,
                 np.ones(1, dtype=bool))
    xd, cmd = c.evaluate(2.0, xc, y, r)
    np.testing.assert_array_equal(xd, XCD[0])
    np.testing.assert_array_equal(np.r_[cmd.u, cmd.tau_frd], CMD[0])
    assert not np.array_equal(c.evaluate(1.0, xc, y, r)[1].tau_frd, cmd.tau_frd)


def test_the_one_settable_attribute_rebuilds_the_row():
    """k_bar of modified ABSC (Sec. 5.4) is a column of the row; setting it rebuilds the row."""
    from controllers.adaptive_backstepping import P_K_BAR

    c = make_controller("absc-modified", M, J)
    row = c.params()
    c.k_bar = 2.5
    assert c.params()[P_K_BAR] == 2.5 and row[P_K_BAR] != 2.5
