"""A batch of K different cases gives each case bitwise what it gets alone (K = 1).

Vehicles in a batch share the loop, the kernels and the model pools, never their
numbers: every kernel works row by row, ABA is Pinocchio's WORLD form for a pool, a
group of one and K = 1 alike, and a diverged vehicle is frozen without touching the
others.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sim.app.batch import build_case, run_batch, run_cases, timing_of
from sim.app.run import resolve_config
from sim.core.status import RunStatus

DURATION = 0.3

#: (scenario, overrides): gains, seeds, initial states, disturbances (constant, the
#: time-varying d_f and mass of eqs. 4.29-4.30: a model group of its own), another arm
#: of the same size (another model group), motor lag, one that diverges (a tilt bound
#: the figure-8 start exceeds), and other controllers (other sub-batches).
VARIANTS = [
    ("figure8-fixed-arm", {}),
    ("figure8-fixed-arm", {"gains": {"k_x": 20.0, "k_v": 11.0}}),
    ("figure8-fixed-arm", {"seed": 7, "initial": {"p_ned": [-1.9, 2.1, 0.1]}}),
    ("figure8-fixed-arm", {"disturbance": "ch4"}),
    ("figure8-fixed-arm", {"disturbance": "eq4.29+4.30"}),
    ("figure8-fixed-arm", {"arm": "flying_arm_2"}),
    ("figure8-fixed-arm", {"max_tilt_deg": 4.0}),
    ("figure8-moving-arm", {"motor_time_constant": 0.02}),
    ("hover", {"controller": "absc-modified"}),
    ("hover", {"controller": "absc-modified", "initial": {"eta": [0.1, -0.05, 0.3]}}),
    ("hover", {"controller": "akbsc", "disturbance": "eq4.30"}),
]


def _cfg(scenario, overrides):
    """The geometric controller unless the variant names another (the Ch. 4 scenarios
    fly IOABSC by default)."""
    return resolve_config(scenario, {"duration": DURATION, "controller": "geometric",
                                     **overrides}, None)


def _assert_bitwise(a: dict, b: dict, label) -> None:
    assert list(a) == list(b), label
    for key in a:
        x, y = np.asarray(a[key]), np.asarray(b[key])
        assert x.dtype == y.dtype and x.shape == y.shape, (label, key)
        assert x.tobytes() == y.tobytes(), (label, key)


def _same_case(batched, alone, label) -> None:
    _assert_bitwise(batched.arrays, alone.arrays, label)
    assert (batched.status, batched.reason, batched.t_end, batched.steps) == (
        alone.status, alone.reason, alone.t_end, alone.steps), label  # fmt: skip
    assert batched.events == alone.events, label


@pytest.fixture(scope="module")
def batch():
    configs = [_cfg(s, o) for s, o in VARIANTS]
    return configs, run_batch(configs)


def test_the_batch_holds_what_the_test_needs(batch):
    configs, res = batch
    assert len(res.sub_batches) == 3  # geometric, absc-modified, akbsc
    big = res[0]
    assert big.batch_size == 8  # the geometric cases step together
    assert big.model_groups == 3  # thesis arm, flying arm, the time-varying mass
    diverged = [c for c in res.cases if c.status == RunStatus.DIVERGED]
    assert len(diverged) == 1
    assert diverged[0].reason.startswith("attitude tilted past 4 deg at t = ")
    assert 0.0 < diverged[0].t_end < DURATION
    others = [c for c in res.cases if c is not diverged[0]]
    assert all(c.status == RunStatus.COMPLETED for c in others)
    t_full = res[0].arrays["t"]
    assert len(diverged[0].arrays["t"]) < len(t_full)  # its recording stops there


@pytest.mark.parametrize("i", range(len(VARIANTS)))
def test_each_case_of_a_batch_is_bitwise_the_case_alone(batch, i):
    configs, res = batch
    alone = run_batch([configs[i]])[0]
    assert alone.batch_size == 1
    _same_case(res[i], alone, VARIANTS[i])


def _pick_place_cases(masses):
    """Pick-and-place vehicles whose grasp and release come early (0.05 s, 0.2 s)."""
    out = []
    for mass in masses:
        case = build_case(_cfg("pick-and-place", {"payload": {"kind": "cube", "mass_kg": mass}}))
        case.payload = dataclasses.replace(case.payload, grasp_time=0.05, release_time=0.2)
        out.append(case)
    return out


def test_grasp_and_release_move_vehicles_between_model_groups_bitwise():
    cfg = _cfg("pick-and-place", {})
    timing = timing_of(cfg)
    masses = (0.1, 0.1, 0.25)
    hover = build_case(_cfg("hover", {}))
    batched = run_cases([*_pick_place_cases(masses), hover], timing)
    assert batched[0].model_groups == 3  # one UAM, holding no cube, 0.1 kg or 0.25 kg
    for j, mass in enumerate(masses):
        alone = run_cases(_pick_place_cases([mass]), timing)[0]
        _same_case(batched[j], alone, ("pick-and-place", mass))
        events = [e["event"] for e in alone.events]
        assert events == ["grasp", "release"]
        attached = alone.arrays["payload_attached"]
        t = alone.arrays["t"]
        assert not attached[t < 0.05].any() and attached[(t >= 0.05) & (t < 0.2)].all()
        assert not attached[t >= 0.2].any()
    assert batched[3].events == [] and "payload_world" not in batched[3].arrays
    # the heavier payload changes the motion: the cases really differ
    assert not np.array_equal(batched[0].arrays["q"], batched[2].arrays["q"])
    assert np.array_equal(batched[0].arrays["q"], batched[1].arrays["q"])


def test_chunks_bound_the_recording_memory_and_change_nothing(batch):
    configs, res = batch
    small = run_batch(configs[:3], max_record_bytes=1)  # one vehicle a chunk
    for i in range(3):
        assert small[i].batch_size == 1
        _same_case(small[i], res[i], i)


def test_a_sink_takes_the_cases_instead_of_the_result(batch):
    configs, res = batch
    got = {}
    out = run_batch(configs[:2], sink=lambda i, case: got.__setitem__(i, case))
    assert out.cases == [None, None] and sorted(got) == [0, 1]
    _same_case(got[1], res[1], 1)


@pytest.mark.parametrize("controller", ["geometric", "akbsc"])
def test_without_the_truth_the_run_is_the_same_minus_its_truth_arrays(controller):
    cfg = _cfg("figure8-moving-arm", {"controller": controller, "duration": 0.1})
    full = run_batch([cfg])[0].arrays
    lean = run_batch([cfg], record_truth=False)[0].arrays
    truth = {"truth_m", "truth_J", "truth_d_f", "truth_d_tau", "lyapunov"}
    assert set(full) - set(lean) == truth and set(lean) <= set(full)
    for key in lean:
        assert lean[key].tobytes() == full[key].tobytes(), key


def test_run_batch_is_the_package_entry_point(batch):
    """``from sim import run_batch`` is ``sim.app.batch.run_batch``: same cases, same bits."""
    import sim

    assert sim.run_batch is run_batch and "run_batch" in sim.__all__
    configs, res = batch
    out = sim.run_batch(configs[:1])
    assert isinstance(out, sim.BatchResult)
    _same_case(out[0], res[0], 0)
