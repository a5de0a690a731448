"""The batch engine with K = 1 reproduces the four old loops (issue 12 equivalence).

``tests/data/equivalence/reference.npz`` holds what ``Simulator.run``, ``simulate_ibvs``,
``simulate_nominal`` and ``simulate_translational`` produced (``make_reference.py``,
``cases.json``): 0.5 s of every controller on each scenario it flies, both
integrators sampled and RK4 continuous, plus so101, the time-varying mass, motor lag,
slower control rates and the 71 s pick-and-place with its grasp and release. Each
case must match to 1e-9 relative (``|new - old| / max(|old|, 1)``), with the same
status.

The engine differs from the old loops at round-off level on purpose: ABA in
Pinocchio's WORLD convention (bitwise that of ``abaInParallel``, so a case does not
depend on its batch; the old LOCAL call differs by ~1e-13), its own compiled SE(3)
integrate and chart rate (``sim.core.lie``, equal to ``pin.integrate`` and
``pin.dIntegrate`` to 2e-16 / 2e-15), Newton's polar factor for the rigid plant's
SO(3) projection instead of an SVD. The cases below agree to ~1e-13.

The ABSC and ABSC-modified laws cannot always: their adaptive laws switch (the
thrust floor u_min, the estimate boxes) within the first 0.15 s of these cases and
chatter at the switch, where a difference of one ulp decides a step of the
projection; the difference then grows by orders of magnitude within a few steps.
The old loops themselves leave their reference arrays by the same amounts when
perturbed by round-off only: ``Simulator`` with ``pin.aba(..., Convention.WORLD)``
and ``simulate_nominal`` with a Newton polar projection (measured when this test
was written), or a one-ulp change of the initial position (``sensitivity.json``:
13 ABSC/ABSC-modified cases beyond 1e-9, every other case below 1e-13). Which of
these cases flip depends on the round-off of the whole chain, so the rule, not a
list, is tested: for these two laws, once the reference shows a projection active
(``est_proj_*`` > 0 from sample ``onset``), every array must match to 1e-9 on every
sample up to the first one that does not, which must come no earlier than
``onset + SWITCH_MARGIN`` samples; afterwards the same status and trajectories
within 2 cm. Every other law must match everywhere (they do, to ~1e-12).

The three IBVS cases (``simulate_ibvs``, its own loop then) run on the engine with the
camera as a sensor of the multibody plant (``sim.plants.ibvs``): they agree to ~1e-11
(the WORLD ABA; the law's states in the same RK4).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).resolve().parents[2] / "data" / "equivalence"
sys.path.insert(0, str(DATA))
import make_reference as mr  # noqa: E402  (the cases' inputs, as made)

RTOL = 1e-9
#: Samples after the first projection before which the switch-sensitive laws must
#: still match: full simulator (200 Hz every 10th: 0.05 s a sample), rigid plant
#: (0.01 s a sample). Measured: the first deviation came 3-6 and 6-11 samples after.
SWITCH_MARGIN = {"full": 2, "rigid": 5}
_SWITCHING_LAWS = ("absc", "absc-modified")


@pytest.fixture(scope="module")
def reference():
    return np.load(DATA / "reference.npz")


def _stored_keys(reference, name):
    prefix = name + "/"
    return [k[len(prefix) :] for k in reference.files if k.startswith(prefix)]


def _deviation(new: np.ndarray, old: np.ndarray) -> np.ndarray:
    """Per sample: max |new - old| / max(|old|, 1), NaN where both are NaN."""
    n = old.shape[0]
    d = np.abs(new - old) / np.maximum(np.abs(old), 1.0)
    d = np.where(np.isnan(new) & np.isnan(old), 0.0, d)
    d = np.where(np.isnan(new) != np.isnan(old), np.inf, d)
    return d.reshape(n, -1).max(axis=1) if d.size else np.zeros(n)


def _projection_onset(reference, name) -> int | None:
    """The first reference sample at which a projection counter of the law is active."""
    counters = [reference[k] for k in reference.files if k.startswith(name + "/est_proj")]
    starts = [int(np.argmax(c > 0)) for c in counters if (c > 0).any()]
    return min(starts) if starts else None


def _compare(name, controller, plant, arrays, status, reference):
    assert str(status) == str(reference[f"{name}/status"]), name
    onset = _projection_onset(reference, name) if controller in _SWITCHING_LAWS else None
    keys = [k for k in _stored_keys(reference, name) if k != "status"]
    n = len(reference[f"{name}/t"])
    dev = np.zeros(n)
    for key in keys:
        old = reference[f"{name}/{key}"]
        new = np.asarray(arrays[key])
        assert new.shape == old.shape, (name, key, new.shape, old.shape)
        if old.dtype.kind in "fc":
            dev = np.maximum(dev, _deviation(new, old))
        else:
            dev = np.maximum(dev, np.where((new != old).reshape(n, -1).any(axis=1), np.inf, 0))
    bad = np.flatnonzero(dev > RTOL)
    if onset is None or bad.size == 0:
        assert bad.size == 0, (name, int(bad[0]), float(dev[bad[0]]))
        return
    first = int(bad[0])  # a switch flipped: exact before, close after
    assert first >= onset + SWITCH_MARGIN[plant], (name, onset, first, float(dev[first]))
    if "q" in arrays:
        p_new, p_old = np.asarray(arrays["q"])[:, :3], reference[f"{name}/q"][:, :3]
    else:
        p_new, p_old = np.asarray(arrays["p"]), reference[f"{name}/p"]
    assert np.abs(p_new - p_old).max() < 0.02, name


def _full_params():
    cases = mr.full_cases()
    return [pytest.param(c, id=mr.case_name(c)) for c in cases]


@pytest.mark.parametrize("case", _full_params())
def test_full_simulator_case_reproduces_simulator_run(case, reference):
    from sim.app.batch import run_batch
    from sim.app.run import resolve_config

    name = mr.case_name(case)
    overrides = {k: v for k, v in case.items() if k not in ("scenario", "every")}
    cfg = resolve_config(case["scenario"], overrides, None)
    res = run_batch([cfg])[0]
    every = case.get("every", mr.EVERY)
    arrays = {k: np.asarray(v)[::every] for k, v in res.arrays.items()}
    _compare(name, case["controller"], "full", arrays, res.status, reference)


@pytest.mark.parametrize("case", [pytest.param(c, id=mr.case_name(c))
                                  for c in mr.nominal_cases()])  # fmt: skip
def test_rigid_plant_case_reproduces_simulate_nominal(case, reference):
    from controllers import make_controller
    from sim.plants.rigid import RigidCase, run_rigid
    from sim.references.vehicle import Figure8, Hover

    name = mr.case_name(case)
    ctl = make_controller(case["controller"], mr.M_NOM, mr.J_NOM)
    ref = Figure8() if case["reference"] == "figure8" else Hover(p_ned=(0.0, 0.0, -1.0))
    p0 = np.array([-0.3, 0.2, -0.8])
    if case["plant"] == "nominal":
        rc = RigidCase(ctl, ref, a=1.0 / mr.M_TRUE, d_f=mr.D_F, p0=p0, J=mr.J_TRUE,
                       d_tau=mr.D_TAU, v0=[0.1, 0.0, -0.1], omega0=[0.05, -0.02, 0.1])  # fmt: skip
    else:
        rc = RigidCase(ctl, ref, a=1.0 / mr.M_TRUE, d_f=mr.D_F, p0=p0, force_mode=True)
    out = run_rigid(rc, t_final=case["duration"], dt=case["dt"],
                    record_every=int(round(0.01 / case["dt"])))  # fmt: skip
    arrays = {k: v for k, v in out.items() if isinstance(v, np.ndarray)}
    arrays.update({f"est_{k}": v for k, v in out["estimates"].items()})
    _compare(name, case["controller"], "rigid", arrays, out["status"], reference)


@pytest.mark.parametrize("case", [pytest.param(c, id=mr.case_name(c))
                                  for c in mr.ibvs_cases()])  # fmt: skip
def test_ibvs_case_reproduces_the_old_ibvs_loop(case, reference):
    from sim.scenarios.ibvs import make_scenario
    from sim.scenarios.ibvs_build import simulate_ibvs

    name = mr.case_name(case)
    kw = {k: case[k] for k in ("noise", "focal_error") if k in case}
    out = simulate_ibvs(make_scenario(case["scenario"], duration=case["duration"], **kw),
                        case["seed"])  # fmt: skip
    arrays = {k: np.asarray(v)[:: mr.EVERY] for k, v in out.items()
              if isinstance(v, np.ndarray) and v.shape[:1] == out["t"].shape}  # fmt: skip
    _compare(name, "ibvs", "ibvs", arrays, out["status"], reference)


def test_every_stored_case_is_covered(reference):
    """All 113 cases of cases.json are run above."""
    index = json.loads((DATA / "cases.json").read_text())["cases"]
    names = {c["name"] for c in index}
    run = {mr.case_name(c) for c in mr.full_cases() + mr.nominal_cases() + mr.ibvs_cases()}
    assert len(names) == 113
    assert names == run
    sensitivity = json.loads((DATA / "sensitivity.json").read_text())
    sensitive = {name for name, d in sensitivity.items() if d > RTOL}
    laws = {mr.case_name(c): c["controller"] for c in mr.full_cases() + mr.nominal_cases()}
    assert sensitive and all(laws[name] in _SWITCHING_LAWS for name in sensitive)


#: The result.npz arrays of a run today (Simulator.run), with their per-sample shapes.
RESULT_KEYS_HOVER_ABSC = {
    "t": (), "q": (9,), "v": (8,), "p_ned": (3,), "v_ned": (3,), "eta": (3,),
    "omega_frd": (3,), "alpha": (2,), "alpha_dot": (2,), "alpha_ref": (2,), "tau_arm": (2,),
    "p_ref_ned": (3,), "v_ref_ned": (3,), "psi_ref": (), "u_cmd": (), "u_real": (),
    "tau_cmd_frd": (3,), "tau_real_frd": (3,), "rotor_thrust": (4,), "rotor_thrust_cmd": (4,),
    "saturated": (), "truth_m": (), "truth_J": (3, 3), "truth_d_f": (3,), "v_dot_ned": (3,),
    "omega_dot_frd": (3,), "alpha_ddot": (2,), "truth_d_tau": (3,), "lyapunov": (),
    "ee_world": (3,), "est_u": (), "est_a_hat": (), "est_d_f_hat": (3,), "est_J_v_hat": (6,),
    "est_J_hat": (3, 3), "est_d_tau_hat": (3,), "est_proj_a_time": (),
    "est_proj_u_time": (), "est_proj_d_time": (), "est_omega_d": (3,),
    "est_omega_d_dot": (3,),
}  # fmt: skip


def test_result_arrays_have_todays_names_order_and_shapes():
    from sim.app.batch import run_batch
    from sim.app.run import resolve_config

    cfg = resolve_config("hover", {"duration": 0.05, "controller": "absc"}, None)
    arrays = run_batch([cfg])[0].arrays
    assert list(arrays) == list(RESULT_KEYS_HOVER_ABSC)
    for key, shape in RESULT_KEYS_HOVER_ABSC.items():
        assert arrays[key].shape == (11, *shape), key
        assert arrays[key].dtype == (bool if key == "saturated" else np.float64), key
    cfg = resolve_config("pick-and-place", {"duration": 0.05, "controller": "geometric"}, None)
    arrays = run_batch([cfg])[0].arrays
    assert list(arrays)[-3:] == ["ee_world", "payload_world", "payload_attached"]
    assert arrays["payload_attached"].dtype == bool
