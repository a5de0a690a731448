"""The engine's kernels: against Pinocchio, and compiled == plain Python bitwise.

- ``integrate`` equals ``pin.integrate`` and the RKMK chart rate ``v - E v + E (E v)``
  (E = ``pin.dIntegrate`` - I) on seeded random states, for the thesis UAM, so101 and
  models with continuous joints, to round-off: 4.5e-16 absolute for integrate (two
  ulps of the unit quaternion), 1e-14 relative for the chart rate (its 6x6 products
  sum in another order than Eigen and BLAS);
- ``abaInParallel`` is bitwise ``pin.aba(..., Convention.WORLD)`` (so K = 1 may call
  the latter), the default LOCAL ``pin.aba`` is not; ``rneaInParallel`` is bitwise
  ``pin.rnea``;
- every kernel under ``UAM_NO_JIT=1`` gives the compiled kernel's bits (a subprocess
  each way), and so do a whole closed loop whose controller is plain Python and
  the IBVS loop (its camera a sensor).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from sim.core.lie import layout_of_model
from uam_pin import UAM
from uam_pin.paths import example_robot_data_share

_ARG1 = pin.ArgumentPosition.ARG1


def _continuous_models():
    path = (example_robot_data_share() / "example-robot-data/robots/double_pendulum_description"
            / "urdf/double_pendulum_continuous.urdf")  # fmt: skip
    pendulum = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    m = pin.Model()  # free flyer + continuous X + revolute Y + continuous Z
    parent = m.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
    m.appendBodyToJoint(parent, pin.Inertia.FromBox(1.0, 0.2, 0.3, 0.1), pin.SE3.Identity())
    pin.seed(3)
    for i, joint in enumerate((pin.JointModelRUBX(), pin.JointModelRY(), pin.JointModelRUBZ())):
        parent = m.addJoint(parent, joint, pin.SE3.Random(), f"j{i}")
        m.appendBodyToJoint(parent, pin.Inertia.FromBox(0.3, 0.1, 0.1, 0.3), pin.SE3.Identity())
    return {"double_pendulum_continuous": pendulum, "continuous_chain": m}


@pytest.fixture(scope="module")
def models():
    out = {"thesis": UAM.load().model, "so101": UAM.load(arm="so101", check_thrust=False).model}
    out.update(_continuous_models())
    return out


def _random_states(model, K, scale, seed):
    rng = np.random.default_rng(seed)
    Q = np.stack([pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
                  for _ in range(K)])  # fmt: skip
    return Q, rng.normal(size=(K, model.nv)) * scale, rng.normal(size=(K, model.nv))


def test_layouts_name_the_segments(models):
    assert layout_of_model(models["thesis"]).table[:, 0].tolist() == [0, 1]  # SE3, R^2
    assert layout_of_model(models["continuous_chain"]).table[:, 0].tolist() == [0, 2, 1, 2]
    assert layout_of_model(models["double_pendulum_continuous"]).table[:, 0].tolist() == [0, 2, 2]


@pytest.mark.parametrize("name", ["thesis", "so101", "double_pendulum_continuous",
                                  "continuous_chain"])  # fmt: skip
@pytest.mark.parametrize("scale", [1.0, 1e-2, 1e-4, 0.0])
def test_integrate_and_chart_rate_equal_pinocchio(models, name, scale):
    from sim.core.lie import chart_rate_rows, integrate_rows

    model = models[name]
    lay = layout_of_model(model)
    K = 200
    Q, XI, V = _random_states(model, K, scale, seed=int(1e4 * scale) + len(name))
    act = np.ones(K, dtype=np.bool_)
    out = np.empty_like(Q)
    integrate_rows(lay.table, Q, XI, out, act)
    expected = np.stack([pin.integrate(model, Q[k], XI[k]) for k in range(K)])
    np.testing.assert_allclose(out, expected, rtol=0, atol=4.5e-16)
    rate = np.empty_like(XI)
    chart_rate_rows(lay.table, Q, XI, V, rate, act)
    eye = np.eye(model.nv)
    for k in range(K):
        E = pin.dIntegrate(model, Q[k], XI[k], _ARG1) - eye
        w = E.dot(V[k])
        ref = V[k] - w + E.dot(w)
        np.testing.assert_allclose(rate[k], ref, rtol=1e-14, atol=1e-14)


def test_aba_in_parallel_is_bitwise_the_world_aba_not_the_local_one(models):
    model = models["so101"]
    K = 64
    Q, V, TAU = _random_states(model, K, 1.0, seed=5)
    A = np.empty((K, model.nv))
    pool = pin.ModelPool(model, 1)
    pin.abaInParallel(1, pool, Q.T, V.T, TAU.T, A.T)
    data = model.createData()
    world = np.stack([pin.aba(model, data, Q[k], V[k], TAU[k], pin.Convention.WORLD)
                      for k in range(K)])  # fmt: skip
    local = np.stack([pin.aba(model, data, Q[k], V[k], TAU[k]) for k in range(K)])
    assert A.tobytes() == world.tobytes()
    assert not np.array_equal(A, local)
    np.testing.assert_allclose(local, A, rtol=1e-10, atol=1e-10)
    tau = np.empty((K, model.nv))
    pin.rneaInParallel(1, pool, Q.T, V.T, A.T, tau.T)
    single = np.stack([pin.rnea(model, data, Q[k], V[k], A[k]) for k in range(K)])
    assert tau.tobytes() == single.tobytes()


def test_the_plant_groups_agree_with_single_vehicle_aba(models):
    from sim.plants.multibody import MultibodyPlant

    thesis, flying = UAM.load(), UAM.load(arm="flying_arm_2")
    uams = [thesis, flying, thesis, thesis, flying]
    plant = MultibodyPlant(uams)
    assert plant.n_groups == 2
    K = len(uams)
    Q, V, TAU = _random_states(thesis.model, K, 1.0, seed=9)
    A = np.zeros((K, thesis.nv))
    plant.aba(Q, V, TAU, A)  # groups {0, 2, 3} (not contiguous) and {1, 4}
    for k, u in enumerate(uams):
        d = u.model.createData()
        assert A[k].tobytes() == pin.aba(u.model, d, Q[k], V[k], TAU[k],
                                         pin.Convention.WORLD).tobytes()  # fmt: skip
    # a payload held by vehicle 2 only: a group of its own, its dynamics change
    fid = thesis.ee_frame_id()
    plant.attach(2, 0.3, np.eye(3) * 1e-3, np.array([0.0, 0.0, 0.05]), fid)
    assert plant.n_groups == 3
    A2 = np.zeros_like(A)
    plant.aba(Q, V, TAU, A2)
    assert np.array_equal(np.delete(A2, 2, 0), np.delete(A, 2, 0))
    held = UAM.load()
    held.attach_payload(0.3, np.eye(3) * 1e-3, np.array([0.0, 0.0, 0.05]))
    d = held.model.createData()
    assert A2[2].tobytes() == pin.aba(held.model, d, Q[2], V[2], TAU[2],
                                      pin.Convention.WORLD).tobytes()  # fmt: skip
    plant.detach(2)
    assert plant.n_groups == 2


def test_truth_rows_equal_coupling_pin_and_the_crba(models):
    from sim.plants.multibody import MultibodyPlant
    from uam_pin.model import MASS_ROW_SIZE
    from uam_pin.types import TRUTH_D_F, TRUTH_D_TAU, TRUTH_J, TRUTH_M, TRUTH_SIZE

    uam = UAM.load(arm="so101", check_thrust=False)
    K = 8
    Q, V, A = _random_states(uam.model, K, 1.0, seed=2)
    rng = np.random.default_rng(4)
    W = rng.normal(size=(K, 6))
    plant = MultibodyPlant([uam] * K)
    TR = np.empty((K, TRUTH_SIZE))
    plant.truth(Q, V, A, W, TR, np.empty((K, MASS_ROW_SIZE)), np.empty((K, uam.nv)),
                np.ones(K, dtype=np.bool_))  # fmt: skip
    T = np.diag([1.0, -1.0, -1.0])
    for k in range(K):
        d_f, d_tau = uam.coupling_pin(Q[k], V[k], A[k], W[k, :3], W[k, 3:])
        assert TR[k, TRUTH_D_F : TRUTH_D_F + 3].tobytes() == d_f.tobytes()
        assert TR[k, TRUTH_D_TAU : TRUTH_D_TAU + 3].tobytes() == d_tau.tobytes()
        M = pin.crba(uam.model, uam.data, Q[k])
        M = np.triu(M) + np.triu(M, 1).T
        assert TR[k, TRUTH_M] == M[0, 0]
        np.testing.assert_array_equal(TR[k, TRUTH_J : TRUTH_J + 9].reshape(3, 3),
                                      T @ M[3:6, 3:6] @ T)  # fmt: skip


_KERNELS_SCRIPT = Path(__file__).with_name("kernel_outputs.py")


def _run(script: Path, no_jit: bool, out: Path) -> dict:
    env = dict(os.environ)
    env.pop("UAM_NO_JIT", None)
    if no_jit:
        env["UAM_NO_JIT"] = "1"
    root = Path(__file__).resolve().parents[3]
    subprocess.run([sys.executable, str(script), str(out)], env=env, cwd=root, check=True,
                   capture_output=True, text=True)  # fmt: skip
    with np.load(out) as f:
        return {k: f[k] for k in f.files}


def test_kernels_compiled_equal_plain_python_bitwise(tmp_path):
    compiled = _run(_KERNELS_SCRIPT, False, tmp_path / "jit.npz")
    plain = _run(_KERNELS_SCRIPT, True, tmp_path / "py.npz")
    assert compiled["jit_enabled"] and not plain["jit_enabled"]
    keys = sorted(set(compiled) - {"jit_enabled"})
    assert keys == sorted(set(plain) - {"jit_enabled"}) and len(keys) > 20
    for key in keys:
        assert compiled[key].tobytes() == plain[key].tobytes(), key


@pytest.mark.parametrize("arm", ["thesis", "flying_arm_2", "so100", "so101"])
def test_end_effector_kinematics_equal_pinocchio(arm):
    from sim.plants.multibody import frame_chain, frame_rows

    uam = UAM.load(arm=arm, check_thrust=False)
    model, fid = uam.model, uam.ee_frame_id()
    chain = frame_chain(model, fid)
    assert chain is not None  # revolute chains
    K = 40
    Q, _, _ = _random_states(model, K, 1.0, seed=11)
    out = np.zeros((K, 12))
    frame_rows(Q, *chain, out, np.ones(K, dtype=np.bool_))
    data = model.createData()
    for k in range(K):
        pin.framesForwardKinematics(model, data, Q[k])
        M = data.oMf[fid]
        np.testing.assert_allclose(out[k, :3], M.translation, rtol=0, atol=2e-15)
        np.testing.assert_allclose(out[k, 3:].reshape(3, 3), M.rotation, rtol=0, atol=2e-15)
