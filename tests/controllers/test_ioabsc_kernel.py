"""The IOABSC batch kernels (controllers/ioabsc.py): one law, compiled, over K vehicles.

- compiled (numba) and plain Python (``UAM_NO_JIT=1``, a subprocess on the same saved
  inputs) give the same bits for ``evaluate``, ``project`` and ``lyapunov``, on seeded
  random states, references, estimates and every option family;
- a batch with K = 5 different gain sets equals five K = 1 calls of the view, bitwise;
- the parameter row and ``estimates`` of a batch of states.
"""

from __future__ import annotations

import numpy as np
import pytest
from kernel_subprocess import assert_compiled_equals_python
from scipy.spatial.transform import Rotation

from controllers.ioabsc import (
    BATCH_LAW,
    IOABSC,
    P_A_MAX,
    P_ATT_REF,
    P_DIFF,
    P_ETA_D,
    P_K1,
    P_LP_W2,
    P_OBS_L1,
    P_PROJECTION,
    P_SIZE,
    P_TILT_MAX,
    P_YAW_DESIRED,
    P_Z1_MAX,
    PARAM_NAMES,
    force_to_thrust_attitude,
    thrust_attitude,
)
from controllers.observer_differentiator import ObserverDifferentiator, observer_derivative
from uam_pin.types import (
    CMD_SIZE,
    REF_SIZE,
    TRUTH_SIZE,
    Reference,
    Truth,
    VehicleState,
    reference_row,
    state_row,
    truth_row,
)

M_NOM = 1.8
J_NOM = np.diag([0.03, 0.031, 0.05])
J_TRUE = np.array([[0.035, 0.001, -0.002], [0.001, 0.040, 0.0015], [-0.002, 0.0015, 0.055]])


def _eta_ref(t):
    return (np.array([0.3 * np.sin(2 * t), 0.2 * np.cos(t), 0.5 * np.sin(t)]),
            np.array([0.6 * np.cos(2 * t), -0.2 * np.sin(t), 0.5 * np.cos(t)]),
            np.array([-1.2 * np.sin(2 * t), -0.2 * np.cos(t), -0.5 * np.sin(t)]))


#: One of each option family (the law's branches).
OPTION_SETS = [
    {},
    {"thesis_exact": True},
    {"differentiator": "observer"},
    {"differentiator": "observer", "thesis_exact": True},
    {"raw_attitude_error": True},
    {"yaw_in_eq44": "desired", "z1_max": None},
    {"projection": False},
    {"attitude_reference": _eta_ref},
    {"a_min": 0.5, "a_max": 0.6, "d_f_max": 0.05, "d_tau_max": 0.05, "tilt_max": 0.1,
     "tilt_rate_max": 0.2},
]


def _random_rows(rng, ctl: IOABSC, K: int, t: float):
    """Seeded random (XC, Y, REF, TR, P, active) for K vehicles of ``ctl``: states up to
    1.2 rad of tilt and any yaw (wrap), estimates near and beyond the projection bounds."""
    XC = np.empty((K, ctl.n_xc))
    Y = np.empty((K, 21))
    REF = np.empty((K, REF_SIZE))
    TR = np.empty((K, TRUTH_SIZE))
    for k in range(K):
        eta = np.array([rng.uniform(-1.2, 1.2), rng.uniform(-1.2, 1.2), rng.uniform(-3.1, 3.1)])
        R = Rotation.from_euler("ZYX", eta[::-1]).as_matrix()
        y = VehicleState(rng.normal(size=3), rng.normal(size=3), R, rng.normal(size=3))
        Y[k] = state_row(y)
        REF[k] = reference_row(Reference(*(rng.normal(size=3) for _ in range(5)),
                                         rng.uniform(-3.1, 3.1), *rng.normal(size=2)))
        TR[k] = truth_row(Truth(m=rng.uniform(1.5, 2.5), J=J_TRUE, d_f=rng.normal(size=3),
                                d_tau=rng.normal(size=3)))
        xc = ctl.x0() + 0.1 * rng.normal(size=ctl.n_xc)
        xc[0] = rng.uniform(0.3, 0.7)
        if rng.random() < 0.3:  # at the projection bounds
            xc[0] = rng.choice([ctl.a_min, ctl.a_max or 1.0])
            xc[1:4] = rng.choice([-5.0, 5.0, 0.05, -0.05], size=3)
            xc[10:13] = rng.choice([-2.0, 2.0, 0.05, -0.05], size=3)
        XC[k] = xc
    P = np.tile(ctl.params_at(t), (K, 1))
    active = rng.random(K) < 0.85
    return XC, Y, REF, TR, P, active


def _kernel_outputs(XC, Y, REF, TR, P, active, t):
    """(CMD, XCD, XC after project, V) of the three batch kernels (NaN where inactive)."""
    K = XC.shape[0]
    CMD = np.full((K, CMD_SIZE), np.nan)
    XCD = np.full_like(XC, np.nan)
    BATCH_LAW.evaluate(t, XC, Y, REF, TR, P, CMD, XCD, active)
    XCP = XC.copy()
    BATCH_LAW.project(t, XCP, P, active)
    V = np.full(K, np.nan)
    BATCH_LAW.lyapunov(t, XC, Y, REF, TR, P, V, active)
    return CMD, XCD, XCP, V


_SCRIPT = r"""
import numpy as np

from controllers.observer_differentiator import observer_derivative
from test_ioabsc_kernel import _kernel_outputs

out = {}
for i in range(int(INPUTS["n"])):
    rows = [INPUTS[f"{i}/{k}"] for k in ("XC", "Y", "REF", "TR", "P", "active")]
    for k, a in zip(("CMD", "XCD", "XCP", "V"), _kernel_outputs(*rows, float(INPUTS["t"]))):
        out[f"{i}/{k}"] = a
out["obs"] = np.array([observer_derivative(*row) for row in INPUTS["obs"]])
dump(**out)
"""


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def test_compiled_and_plain_python_kernels_agree_bitwise():
    """evaluate, project, lyapunov and the observer kernel: numba == UAM_NO_JIT=1, bit for bit,
    on 9 option sets x 24 seeded random vehicles (some inactive, some at the bounds)."""
    rng = np.random.default_rng(20240612)
    t = 1.37
    inputs = {"n": np.array(len(OPTION_SETS)), "t": np.array(t)}
    for i, opts in enumerate(OPTION_SETS):
        rows = _random_rows(rng, IOABSC(M_NOM, J_NOM, **opts), 24, t)
        for k, a in zip(("XC", "Y", "REF", "TR", "P", "active"), rows, strict=True):
            inputs[f"{i}/{k}"] = a
    inputs["obs"] = np.column_stack([rng.normal(size=(200, 4)),
                                     np.tile(ObserverDifferentiator(1, 37.0).kernel_params,
                                             (200, 1))])
    compiled = assert_compiled_equals_python(_SCRIPT, inputs)
    for i in range(len(OPTION_SETS)):  # and the outputs are real numbers where active
        act = inputs[f"{i}/active"]
        assert np.all(np.isfinite(compiled[f"{i}/XCD"][act]))
        assert np.all(np.isnan(compiled[f"{i}/XCD"][~act]))


def test_scalar_kernels_compiled_equal_py_func():
    rng = np.random.default_rng(5)
    for _ in range(500):
        args = tuple(float(v) for v in rng.normal(size=7))
        assert observer_derivative(*args) == getattr(observer_derivative, "py_func",
                                                     observer_derivative)(*args)
    py = getattr(thrust_attitude, "py_func", thrust_attitude)
    for _ in range(500):
        args = (*rng.normal(size=3) * 10.0, rng.uniform(-3.2, 3.2))
        assert thrust_attitude(*args) == py(*args)
    F = np.array([1.0, -2.0, 15.0])
    assert force_to_thrust_attitude(F, 0.3) == py(*F, 0.3)


@pytest.mark.parametrize("differentiator", ["lowpass", "observer"])
def test_batch_of_five_gain_sets_equals_five_single_calls(differentiator):
    """K = 5 vehicles with different gains and options in one batch: each row is bitwise
    the K = 1 view (output, derivative, post_step, lyapunov) of its own controller."""
    rng = np.random.default_rng(7)
    ctls = []
    for i in range(5):
        gains = {"k1": 1.0 + 0.3 * i, "k2": 2.0 + 0.1 * i, "lambda": 0.004 + 0.001 * i,
                 "k_df": 0.5 + i, "k_eta": 3.0 + 0.2 * i, "k_omega": 4.0 + i,
                 "Gamma": 1e-4 * (1 + rng.random(6)), "Upsilon": 4.0 + rng.random(3)}
        opts = [{}, {"thesis_exact": True}, {"z1_max": 0.5, "z_eta_max": 0.3},
                {"projection": False}, {"yaw_in_eq44": "desired"}][i]
        ctls.append(IOABSC(M_NOM * (1 + 0.1 * i), J_NOM * (1 + 0.05 * i), gains,
                           differentiator=differentiator, **opts))
    assert len({c.batch_key() for c in ctls}) == 1
    t = 0.8
    rows = [_random_rows(rng, c, 1, t) for c in ctls]
    XC, Y, REF, TR, P = (np.vstack([r[j] for r in rows]) for j in range(5))
    CMD, XCD, XCP, V = _kernel_outputs(XC, Y, REF, TR, P, np.ones(5, dtype=bool), t)
    for k, c in enumerate(ctls):
        y = VehicleState(Y[k, 0:3], Y[k, 3:6], Y[k, 6:15].reshape(3, 3), Y[k, 15:18])
        r = Reference(*(REF[k, i : i + 3] for i in (0, 3, 6, 9, 12)), *REF[k, 15:18])
        tr = Truth(m=TR[k, 0], J=TR[k, 1:10].reshape(3, 3), d_f=TR[k, 10:13],
                   d_tau=TR[k, 13:16])
        cmd = c.output(t, XC[k], y, r)
        assert np.array_equal(_bits(np.r_[cmd.u, cmd.tau_frd]), _bits(CMD[k]))
        assert np.array_equal(_bits(c.derivative(t, XC[k], y, r)), _bits(XCD[k]))
        assert np.array_equal(_bits(c.post_step(t, XC[k])), _bits(XCP[k]))
        assert np.array_equal(_bits(np.array(c.lyapunov(t, XC[k], y, r, tr))), _bits(V[k]))
        assert c.lyapunov(t, XC[k], y, r, tr) == (c.lyapunov_outer(t, XC[k], y, r, tr)
                                                  + c.lyapunov_inner(t, XC[k], y, r, tr))


def test_parameter_row_layout():
    assert len(PARAM_NAMES) == P_SIZE == len(set(PARAM_NAMES))
    import controllers.ioabsc as mod

    first = {"P_GAMMA": "Gamma[0]", "P_UPSILON": "Upsilon[0]", "P_M_NOMINAL": "m_nominal",
             "P_J_NOMINAL": "J_nominal[0,0]", "P_J_HAT0_FACTOR": "J_hat0_factor",
             "P_YAW_DESIRED": "yaw_desired",
             "P_RAW_ATT": "raw_attitude_error", "P_DIFF": "differentiator",
             "P_BANDWIDTH": "filter_bandwidth", "P_DAMPING": "filter_damping",
             "P_LP_W2": "lowpass_w2", "P_LP_TWO_ZW": "lowpass_two_zeta_w",
             "P_OBS_L1": "observer_l1", "P_OBS_L2": "observer_l2", "P_OBS_L3": "observer_l3",
             "P_ATT_REF": "attitude_reference", "P_ETA_D": "eta_d[0]",
             "P_ETA_D_DOT": "eta_d_dot[0]", "P_ETA_D_DDOT": "eta_d_ddot[0]"}
    constants = [k for k in vars(mod) if k.startswith("P_") and k != "P_SIZE"]
    assert len(constants) == 36
    for k in constants:  # every P_* constant is the column of its name
        name = first.get(k, k[2:].lower())
        assert PARAM_NAMES[getattr(mod, k)] == name, k
    c = IOABSC(M_NOM, J_NOM, gains={"k1": 1.25})
    p = c.params()
    assert p.shape == (P_SIZE,) and p.dtype == np.float64
    named = dict(zip(PARAM_NAMES, p, strict=True))
    assert named["k1"] == p[P_K1] == 1.25 and named["m_nominal"] == M_NOM
    assert named["J_nominal[1,1]"] == 0.031 and named["Gamma[5]"] == 2e-4
    assert p[P_PROJECTION] == 1.0 and p[P_YAW_DESIRED] == 0.0 and p[P_Z1_MAX] == 1.0
    assert p[P_DIFF] == 0.0 and p[P_LP_W2] == 2500.0 and p[P_TILT_MAX] == 0.6
    assert np.isnan(p[P_OBS_L1]) and p[P_ATT_REF] == 0.0 and np.isnan(p[P_ETA_D])
    exact = IOABSC(M_NOM, J_NOM, thesis_exact=True, differentiator="observer").params()
    assert exact[P_Z1_MAX] == exact[P_A_MAX] == np.inf and exact[P_YAW_DESIRED] == 1.0
    assert exact[P_DIFF] == 1.0 and exact[P_OBS_L1] == 150.0 and np.isnan(exact[P_LP_W2])
    analytic = IOABSC(M_NOM, J_NOM, attitude_reference=_eta_ref)
    assert analytic.params_at(0.4)[P_ATT_REF] == 1.0
    np.testing.assert_array_equal(analytic.params_at(0.4)[P_ETA_D : P_ETA_D + 3],
                                  _eta_ref(0.4)[0])
    # the differentiator changes n_xc, and the key keeps such instances apart
    assert IOABSC(M_NOM, J_NOM).batch_key() != IOABSC(M_NOM, J_NOM,
                                                      differentiator="observer").batch_key()


@pytest.mark.parametrize("differentiator", ["lowpass", "observer"])
def test_estimates_of_a_batch_of_states(differentiator):
    c = IOABSC(M_NOM, J_NOM, differentiator=differentiator)
    rng = np.random.default_rng(2)
    XC = c.x0() + rng.normal(size=(7, c.n_xc))
    XC[3, 0] = 0.0
    batch = c.estimates(XC)
    for k in range(7):
        one = c.estimates(XC[k])
        for key, val in one.items():
            assert batch[key].shape == (7, *np.shape(val)), key
            np.testing.assert_array_equal(batch[key][k], val, err_msg=key)
    assert batch["m_hat"][3] == np.inf and np.ndim(c.estimates(XC[0])["a_hat"]) == 0
    with pytest.raises(ValueError, match="n_xc"):
        c.estimates(np.zeros(5))
