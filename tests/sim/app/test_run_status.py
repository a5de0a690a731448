"""How runs end on the engine: completed, diverged (frozen), interrupted; sub-batches."""

from __future__ import annotations

import signal

import numpy as np
import pytest

from sim.app.batch import run_batch
from sim.app.run import resolve_config
from sim.core.interrupt import STOP
from sim.core.status import RunStatus


def _cfgs(duration=0.2):
    return [
        resolve_config("figure8-fixed-arm", {"duration": duration}, None),
        resolve_config("figure8-fixed-arm", {"duration": duration, "max_tilt_deg": 4.0}, None),
        resolve_config("figure8-fixed-arm", {"duration": duration, "disturbance": "ch4"}, None),
    ]


@pytest.fixture(autouse=True)
def _clear_stop():
    STOP.clear()
    yield
    STOP.clear()


def test_a_stop_request_interrupts_every_running_vehicle_between_steps():
    def live(t, q, extras):
        if t >= 0.1:
            STOP.request(signal.SIGINT)

    res = run_batch(_cfgs(), live=live)
    diverged, *stopped = res[1], res[0], res[2]
    assert diverged.status == RunStatus.DIVERGED and diverged.t_end < 0.1
    for c in stopped:
        assert c.status == RunStatus.INTERRUPTED
        assert c.reason == "interrupted by SIGINT at t = 0.100 s"
        assert c.t_end == pytest.approx(0.1) and c.steps == 100
        assert c.arrays["t"][-1] == pytest.approx(0.1)  # the valid prefix, recorded there
        assert np.all(np.isfinite(c.arrays["q"]))


def test_ctrl_c_outside_a_kernel_interrupts_too():
    def live(t, q, extras):
        if t >= 0.05:
            raise KeyboardInterrupt

    res = run_batch(_cfgs()[:1], live=live)
    assert res[0].status == RunStatus.INTERRUPTED
    assert res[0].reason == "interrupted by SIGINT at t = 0.050 s"


def test_the_final_state_is_checked_like_every_other():
    cfg = resolve_config("hover", {"duration": 0.2, "max_position_m": 0.9}, None)  # |p| = 1
    res = run_batch([cfg])
    assert res[0].status == RunStatus.DIVERGED
    assert res[0].reason == "position beyond 0.9 m at t = 0.000 s"
    assert res[0].steps == 0 and len(res[0].arrays["t"]) == 1


def test_configs_that_cannot_step_together_go_into_sub_batches_in_order():
    a = resolve_config("hover", {"duration": 0.02}, None)
    b = resolve_config("hover", {"duration": 0.02, "dt": 0.002, "control_dt": 0.002}, None)
    c = resolve_config("hover", {"duration": 0.02, "integrator": "euler"}, None)
    d = resolve_config("hover", {"duration": 0.02, "arm": "so101", "thrust_check": False}, None)
    e = resolve_config("hover", {"duration": 0.02, "initial": {"p_ned": [0.1, 0.0, -1.0]}}, None)
    res = run_batch([a, b, c, d, e])
    assert sorted(res.sub_batches) == [[0, 4], [1], [2], [3]]
    assert [len(r.arrays["t"]) for r in res.cases] == [5, 6, 5, 5, 5]  # 200 Hz of 2 ms: 2 steps
    assert res[3].arrays["q"].shape[1] == 13 and res[4].batch_size == 2
