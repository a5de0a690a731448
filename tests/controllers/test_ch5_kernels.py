"""The Ch. 5 batch kernels (absc, absc-modified, akbsc, udbsc, dobsc): one law, any batch.

- compiled == plain Python (``UAM_NO_JIT=1``, in a subprocess) **bitwise**, for
  evaluate, project and lyapunov, on seeded random states, references, estimates and
  per-vehicle gain sets (KERNEL RULES of issue 12: scalar math only);
- a batch of K = 5 different gain sets and estimates gives, row for row, the bits of
  five K = 1 calls, and of the controller objects (the K = 1 view);
- inactive vehicles are left untouched; ``estimates`` of a history (N, n_xc) is the
  stack of the estimates of its rows.
"""

from __future__ import annotations

from importlib import import_module

import numpy as np
import pytest
from kernel_check import CH5_CASES, ch5_batch, run_batch_law
from kernel_subprocess import assert_compiled_equals_python

from uam_pin.types import reference_from_row, state_from_row, truth_from_row

CASES = sorted(CH5_CASES)


_SCRIPT = """
from kernel_check import run_batch_law
cases = sorted({k.split("/")[0] for k in INPUTS})
dump(**{f"{case}/{key}": value for case in cases
        for key, value in run_batch_law(case, {k.split("/")[1]: v for k, v in INPUTS.items()
                                                if k.startswith(case + "/")}).items()})
"""


def test_compiled_kernels_equal_plain_python_bitwise():
    inputs = {case: ch5_batch(case, 40, seed)[0] for seed, case in enumerate(CASES)}
    compiled = assert_compiled_equals_python(
        _SCRIPT, {f"{c}/{k}": v for c, d in inputs.items() for k, v in d.items()})
    for case in CASES:
        out = {key: compiled[f"{case}/{key}"] for key in ("CMD", "XCD", "XP", "V")}
        active = inputs[case]["active"]
        assert 0 < active.sum() < active.size
        for key, value in out.items():
            assert np.all(np.isfinite(value[active])), (case, key)
            if key != "XP":  # inactive rows keep the NaN they started with
                assert np.all(np.isnan(value[~active])), (case, key)
        # the random inputs do exercise the projections (flags in xc_dot, clipped states)
        if case.startswith("absc"):
            assert np.any(out["XCD"][active, -3:] == 1.0), case
        assert np.any(out["XP"][active] != inputs[case]["XC"][active]), case
        # and the subprocess ran the kernels of this process on the same inputs
        here = run_batch_law(case, inputs[case])
        for key, value in here.items():
            np.testing.assert_array_equal(value, out[key], err_msg=f"{case} {key}")


@pytest.mark.parametrize("case", CASES)
def test_batch_of_five_gain_sets_equals_five_single_calls(case):
    inputs, ctls = ch5_batch(case, 5, 100 + CASES.index(case))
    inputs["active"][:] = True
    assert len({c.params().tobytes() for c in ctls}) == 5  # five different gain sets
    batch = run_batch_law(case, inputs)
    t = float(inputs["t"])
    for k, c in enumerate(ctls):
        one = run_batch_law(case, {key: (v if key == "t" else v[k:k + 1])
                                   for key, v in inputs.items()})
        for key in batch:
            np.testing.assert_array_equal(batch[key][k:k + 1], one[key], err_msg=f"{case} {key}")
        # the object view builds the same rows and calls the same kernels
        y, r = state_from_row(inputs["Y"][k]), reference_from_row(inputs["REF"][k])
        truth = truth_from_row(inputs["TR"][k])
        xc = inputs["XC"][k]
        xc_dot, cmd = c.evaluate(t, xc, y, r, truth)
        np.testing.assert_array_equal(xc_dot, batch["XCD"][k])
        np.testing.assert_array_equal(np.r_[cmd.u, cmd.tau_frd], batch["CMD"][k])
        np.testing.assert_array_equal(c.post_step(t, xc), batch["XP"][k])
        assert c.lyapunov(t, xc, y, r, truth) == batch["V"][k]


@pytest.mark.parametrize("case", CASES)
def test_parameter_row_has_the_documented_size(case):
    """The layout constants (``P_SIZE``) of each module match what ``params()`` packs."""
    module = import_module(CH5_CASES[case][0])
    _, ctls = ch5_batch(case, 1, 400)
    assert ctls[0].params().shape == (module.P_SIZE,)
    assert ctls[0].batch_law() is module.BATCH_LAW


@pytest.mark.parametrize("case", CASES)
def test_inactive_vehicles_are_untouched(case):
    inputs, _ = ch5_batch(case, 6, 200 + CASES.index(case))
    inputs["active"][:] = [True, False, True, False, False, True]
    out = run_batch_law(case, inputs)
    off = ~inputs["active"]
    assert np.all(np.isnan(out["CMD"][off])) and np.all(np.isnan(out["XCD"][off]))
    assert np.all(np.isnan(out["V"][off]))
    np.testing.assert_array_equal(out["XP"][off], inputs["XC"][off])


@pytest.mark.parametrize("case", CASES)
def test_estimates_of_a_history_stack_the_estimates_of_its_rows(case):
    inputs, ctls = ch5_batch(case, 4, 300 + CASES.index(case))
    c, XC = ctls[0], inputs["XC"]
    hist = c.estimates(XC)
    for k in range(XC.shape[0]):
        for key, value in c.estimates(XC[k]).items():
            assert hist[key].shape == (XC.shape[0], *np.shape(value)), key
            np.testing.assert_array_equal(hist[key][k], value, err_msg=key)
