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
from controllers.base import ArmBatchLaw, BatchLaw, ImageFeatureBatchLaw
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
