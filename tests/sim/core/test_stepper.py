"""The loop's body stepped from outside (``Stepper``), the action laws and the rotor path."""

from __future__ import annotations

import numpy as np
import pytest

from sim.app.run import resolve_config
from sim.core.actuators import Mixer
from sim.core.laws import ActionArmLaw, ActionLaw, arm_law, vehicle_law
from sim.core.loop import Stepper
from sim.plants.uam import UamClosedLoop, run_cases
from sim.scenarios.build import build
from uam_pin import UAM
from uam_pin.errors import InputError


def _setup(**overrides):
    cfg = resolve_config("figure8-moving-arm", {"duration": 0.25, "controller": "absc-modified",
                                                **overrides}, None)  # fmt: skip
    return build(cfg)


def _system(setup, **kwargs):
    return UamClosedLoop([setup.case], setup.timing, integrator=setup.integrator,
                         control_dt=setup.control_dt, **kwargs)  # fmt: skip


@pytest.mark.parametrize("chunk", [1, 7, 100])
def test_advancing_in_chunks_is_bitwise_one_run(chunk):
    setup = _setup(control_dt=0.002)
    whole = run_cases([setup.case], setup.timing, control_dt=0.002)[0]
    system = _system(_setup(control_dt=0.002))
    stepper = Stepper(system, setup.timing)
    while not stepper.done:
        stepper.advance(chunk)
    out = stepper.finish()
    arrays = system.case_arrays(0)
    assert out.status == [whole.status] and int(out.steps[0]) == whole.steps == 250
    assert arrays.keys() == whole.arrays.keys()
    for key, value in whole.arrays.items():
        assert np.array_equal(arrays[key], value, equal_nan=True), key


def test_a_restarted_vehicle_replays_its_episode_bitwise():
    """Vehicle 1 restarts at step 60 from vehicle 0's initial state: its next 100 steps are
    vehicle 0's first 100, on its own clock (the figure-8 and the moving arm at t - 0.06 s)."""
    setup = _setup(integrator="euler")
    timing = setup.timing
    system = UamClosedLoop([setup.case, setup.case], timing, integrator="euler")
    stepper = Stepper(system, timing)
    q_at, v_at = {}, {}
    for i in range(100):
        if i == 60:
            system.restart(1, stepper.k, setup.case.q0, setup.case.v0)
            stepper.restart(1)
        stepper.advance(1)
        q_at[i], v_at[i] = system.Q.copy(), system.V.copy()
    for i in range(40):  # vehicle 1's step i + 1 of its episode is vehicle 0's step i + 1
        assert np.array_equal(q_at[i][0], q_at[i + 60][1])
        assert np.array_equal(v_at[i][0], v_at[i + 60][1])
    assert not np.array_equal(q_at[70][0], q_at[70][1])


def test_restart_refuses_what_runs_on_the_batch_clock():
    setup = _setup(disturbance="eq4.29")
    system = _system(setup)
    with pytest.raises(InputError, match="varies with time"):
        system.restart(0, 0, setup.case.q0, setup.case.v0)


def test_action_laws_write_the_action_or_add_it_to_the_base_law():
    setup = _setup()
    K, case, n_arm = 2, setup.case, setup.uam.n_arm
    wrench = ActionLaw(K, "wrench")
    wrench.ACT[:] = [[17.0, 0.1, -0.2, 0.01], [18.0, 0.0, 0.0, 0.0]]
    system = UamClosedLoop([case, case], setup.timing, law=wrench, arm_law=ActionArmLaw(K, n_arm))
    system.control(0.0, False)
    assert np.array_equal(system.CMD, wrench.ACT)
    base = _system(setup)
    base.control(0.0, False)
    residual = ActionLaw(K, "residual", base=vehicle_law([case.controller] * K))
    residual.ACT[:] = [0.5, 0.01, 0.02, 0.0]
    arm = ActionArmLaw(K, n_arm, base=arm_law([case.arm_controller] * K, n_arm))
    arm.ACT[:] = 0.25
    system = UamClosedLoop([case, case], setup.timing, law=residual, arm_law=arm)
    system.control(0.0, False)
    assert np.array_equal(system.CMD[1], base.CMD[0] + residual.ACT[1])
    assert np.array_equal(system.TARM[0], base.TARM[0] + 0.25)
    assert system.XC.shape == (2, base.XC.shape[1])  # the base law's states


def test_the_rotor_path_clamps_and_realizes_the_thrusts():
    uam = UAM.load()
    mixer = Mixer(uam.rotors)
    inside = mixer.allocate(17.0, np.array([0.1, -0.05, 0.01]))
    same = mixer.realize(inside.f_cmd)
    assert np.array_equal(same.f, inside.f) and same.u == inside.u and not same.saturated
    out = mixer.realize(np.array([-1.0, 3.0, 12.0, 4.0]))
    assert np.array_equal(out.f, [0.0, 3.0, mixer.f_max, 4.0]) and out.saturated
    assert out.u == pytest.approx(7.0 + mixer.f_max)
    setup = _setup()
    law = ActionLaw(1, "rotor", n_rot=4)
    law.rotors[0] = [-1.0, 3.0, 12.0, 4.0]
    system = UamClosedLoop([setup.case], setup.timing, law=law, arm_law=ActionArmLaw(1, 2))
    system.control(0.0, False)
    assert np.array_equal(system.ROT[0, :4], out.f) and system.ROT[0, 8] == 1.0
    assert system.REAL[0, 0] == out.u and system.CMD[0, 0] == pytest.approx(18.0)
    authority = mixer.torque_authority(uam.total_mass * 9.81)
    assert authority[0] == pytest.approx(authority[1]) and 0 < authority[2] < authority[0]
