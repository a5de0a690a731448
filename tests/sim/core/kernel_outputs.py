"""Every engine kernel on seeded inputs, and two small closed loops, into one npz.

``python kernel_outputs.py OUT.npz``; ``test_kernels.py`` runs it compiled and with
``UAM_NO_JIT=1`` and compares the files bitwise. The closed loops use the plain
Python ``UserPD`` controller, so everything outside the kernels is the same Python
code in both runs.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/sim: user_controller

from user_controller import UserPD  # noqa: E402

from sim.core import integrators, lie  # noqa: E402
from sim.plants import multibody, rigid  # noqa: E402
from sim.plants import uam as closed_loop  # noqa: E402
from uam_pin import UAM  # noqa: E402
from uam_pin.frames import state_rows_from_pin  # noqa: E402
from uam_pin.jit import JIT_ENABLED  # noqa: E402
from uam_pin.model import MASS_ROW_SIZE, base_wrench_rows, coupling_rows  # noqa: E402
from uam_pin.types import CMD_SIZE, REF_SIZE, STATE_SIZE, TRUTH_SIZE  # noqa: E402


def main(out_path: str) -> None:
    out: dict[str, np.ndarray] = {"jit_enabled": np.array(JIT_ENABLED)}
    rng = np.random.default_rng(42)
    uam = UAM.load()
    model = uam.model
    K, nq, nv = 6, model.nq, model.nv
    lay = lie.layout_of_model(model)
    act = np.ones(K, dtype=np.bool_)
    act[4] = False
    Q = np.stack([pin.randomConfiguration(model, -np.ones(nq), np.ones(nq)) for _ in range(K)])
    V, XI, A = (rng.normal(size=(K, nv)) for _ in range(3))
    # manifold
    o = np.zeros_like(Q)
    lie.integrate_rows(lay.table, Q, XI, o, act)
    out["integrate"] = o
    for scale in (1.0, 1e-3, 1e-6):
        o = np.zeros_like(XI)
        lie.chart_rate_rows(lay.table, Q, XI * scale, V, o, act)
        out[f"chart_rate_{scale:g}"] = o
    rl = lie.rigid_layout()
    QR = np.concatenate([rng.normal(size=(K, 3)), rng.normal(size=(K, 9))], axis=1)
    XR, VR = rng.normal(size=(K, 12)), rng.normal(size=(K, 6))
    o = np.zeros_like(XR)
    lie.chart_rate_rows(rl.table, QR, XR, VR, o, act)
    out["chart_rate_rotmat"] = o
    # RK4 / Euler rows, through every stage
    W = np.zeros((K, integrators.workspace_size(lay.nxi, nv)))
    QS, VS, Qc, Vc = np.zeros_like(Q), V.copy(), Q.copy(), V.copy()
    for s in (2, 3, 4):
        integrators.rk4_prepare(s, 1e-3, lay.table, lay.nxi, Qc, Vc, A * s, W, QS, VS, act)
        out[f"rk4_stage{s}"] = np.concatenate([QS, VS, W], axis=1)
    integrators.rk4_finish(1e-3, lay.table, lay.nxi, Qc, Vc, A, W, VS, act)
    out["rk4_finish"] = np.concatenate([Qc, Vc], axis=1)
    Qc, Vc = Q.copy(), V.copy()
    integrators.euler_finish(1e-3, lay.table, lay.nxi, Qc, Vc, A, W, act)
    out["euler_finish"] = np.concatenate([Qc, Vc], axis=1)
    Z, ZD = rng.normal(size=(K, 5)), rng.normal(size=(K, 5))
    ZS, ZSUM = np.zeros_like(Z), np.zeros_like(Z)
    for s in (2, 3, 4):
        integrators.z_prepare(s, 1e-3, Z, ZD * s, ZS, ZSUM, act)
    integrators.z_finish(1e-3, Z, ZD, ZSUM, act)
    integrators.z_euler(1e-3, Z, ZD, act)
    out["z"] = np.concatenate([Z, ZS, ZSUM], axis=1)
    # uam_pin rows
    Y = np.zeros((K, STATE_SIZE))
    state_rows_from_pin(Q, V, Y, act)
    out["state_rows"] = Y
    CMD = rng.normal(size=(K, CMD_SIZE))
    WEXT = rng.normal(size=(K, 6))
    WEXT[1, :3] = 0.0
    TAU = np.zeros((K, nv))
    base_wrench_rows(CMD, WEXT, Q, TAU, act)
    out["base_wrench"] = TAU
    TR = np.zeros((K, TRUTH_SIZE))
    MASS = np.abs(rng.normal(size=(K, MASS_ROW_SIZE))) + 1.0
    coupling_rows(Q, V, A, rng.normal(size=(K, nv)), MASS, WEXT, TR, act)
    out["coupling"] = TR
    # multibody stage, finish and check kernels
    IN = rng.normal(size=(K, multibody.input_size(nv - 6)))
    W[:] = 0.0
    QS, VS, Qc, Vc = np.zeros_like(Q), V.copy(), Q.copy(), V.copy()
    for s in (1, 2, 3, 4):
        multibody.stage_kernel(s, 1e-3, lay.table, lay.nxi, Qc, Vc, A, W, QS, VS, IN, TAU, act)
        out[f"mb_stage{s}"] = np.concatenate([QS, VS, TAU], axis=1)
    XC = rng.normal(size=(K, 4))
    XC[2, 1] = np.nan
    BOUNDS = np.array([[100.0, 0.0]] * K)
    BOUNDS[3, 0] = 0.5
    CODE = np.zeros(K, dtype=np.int64)
    for euler in (False, True):
        Qc, Vc = Q.copy(), V.copy()
        multibody.finish_kernel(euler, 1e-3, lay.table, lay.nxi, Qc, Vc, A, W, VS, XC, BOUNDS,
                                CODE, act)  # fmt: skip
        out[f"mb_finish_{euler}"] = np.concatenate([Qc, Vc, CODE[:, None]], axis=1)
    multibody.check_kernel(Q, V, XC, BOUNDS, CODE, act)
    out["mb_check"] = CODE.copy()
    # the sampled update
    XCu, XAu, TAUu = XC.copy(), rng.normal(size=(K, 2)), np.zeros((K, nv))
    closed_loop.sampled_update(1e-3, XCu, rng.normal(size=(K, 4)), XAu,
                               rng.normal(size=(K, 2)), Q, IN, TAUu, act)  # fmt: skip
    out["sampled_update"] = np.concatenate([XCu, XAu, TAUu], axis=1)
    # the record kernel
    fields = closed_loop.result_fields(nq, nv, 4, XC.shape[1], payload=True)
    from sim.core.recorder import Recorder

    rec = Recorder(fields, 2, K, closed_loop.FIELD_IDS)
    args = (Q, V, Y, rng.normal(size=(K, REF_SIZE)), CMD, IN, rng.normal(size=(K, 9)),
            rng.normal(size=(K, 6)), TR, rng.normal(size=K), A, rng.normal(size=(K, 12)),
            rng.normal(size=(K, 8)), XC, act)  # fmt: skip
    closed_loop.record_kernel(1, rec.REC, rec.offsets, rec.n_rec, *args)
    out["n_rec"] = rec.n_rec
    out["record"] = rec.REC
    # end-effector kinematics
    FR = np.zeros((K, 12))
    multibody.frame_rows(Q, *multibody.frame_chain(model, uam.ee_frame_id()), FR, act)
    out["frame_rows"] = FR
    # rigid kernels
    QR[:, 3:12] = (np.eye(3) + 0.01 * rng.normal(size=(3, 3))).reshape(9)
    YR = np.zeros((K, STATE_SIZE))
    rigid.rigid_state_rows(QR, VR, YR, act)
    AR = np.zeros((K, 6))
    JINV = rng.normal(size=(K, 9))
    rigid.rigid_accel(CMD, TR, np.abs(rng.normal(size=K)), JINV, QR, VR, AR, act)
    F = rng.normal(size=(K, 3))
    F[0] = 0.0
    AF = np.zeros((K, 3))
    rigid.force_accel(F, TR, np.ones(K), AF, act)
    REF = rng.normal(size=(K, REF_SIZE))
    CMDF = np.zeros((K, CMD_SIZE))
    rigid.realize_force(F, REF, YR, CMDF, act)
    rigid.rigid_after_step(QR, act)
    CODE[:] = 0
    rigid.finite_codes(QR, VR, XC, False, CODE, act)
    out["rigid"] = np.concatenate([YR, AR, AF, CMDF, QR, CODE[:, None]], axis=1)
    rec = Recorder(rigid.rigid_fields(XC.shape[1]), 2, K, {})
    rigid.rigid_record(0, rec.REC, QR, VR, YR, CMD, F, XC, rng.normal(size=K), act)
    out["rigid_record"] = rec.REC
    # two closed loops with a plain Python controller
    out.update(_loops())
    np.savez(out_path, **out)


def _loops() -> dict[str, np.ndarray]:
    from sim.app.batch import build_case, run_cases, timing_of
    from sim.app.run import resolve_config
    from sim.plants.rigid import RigidCase, run_rigid_batch
    from sim.references.vehicle import Hover

    out = {}
    cfgs = [resolve_config("figure8-moving-arm", {"duration": 0.02, "disturbance": d}, None)
            for d in ("ch4", "eq4.29+4.30")]  # fmt: skip
    cases = [build_case(c) for c in cfgs]
    for c in cases:
        m, J = c.uam.vehicle_inertia(np.zeros(c.uam.n_arm))
        c.controller = UserPD(m, J)
    for mode in ("sampled", "continuous"):
        res = run_cases(cases, timing_of(cfgs[0]), mode=mode)
        for j, r in enumerate(res):
            for key, a in r.arrays.items():
                out[f"loop_{mode}_{j}_{key}"] = np.asarray(a)
    rc = [RigidCase(UserPD(1.8, np.diag([0.03, 0.03, 0.05])), Hover(), a=1 / 1.9,
                    d_f=[0.1, 0.0, -0.1], p0=[0.2, 0.0, -0.9], J=np.diag([0.031, 0.03, 0.05]),
                    omega0=[0.1, 0.0, 0.0])]  # fmt: skip
    r = run_rigid_batch(rc, t_final=0.02, dt=1e-3)[0]
    for key, a in r.items():
        if isinstance(a, np.ndarray):
            out[f"rigid_loop_{key}"] = a
    out.update(_ibvs_loop())
    return out


def _ibvs_loop() -> dict[str, np.ndarray]:
    """Two IBVS vehicles (the camera a sensor, Table 3.1 noise, a torque limit, a pitch
    step) on the engine: every kernel of ``sim.plants.ibvs`` and the IBVS law."""
    from sim.scenarios.ibvs import make_scenario
    from sim.scenarios.ibvs_build import simulate_ibvs_batch
    from sim.vision.closed_loop import PitchProfile

    opts = dict(physics_rate_hz=1000.0, duration=0.03)
    scs = [make_scenario("ibvs-line", tau_max_frd=(5.0, 5.0, 0.5), **opts),
           make_scenario("ibvs-line-turn", noise="none",
                         pitch=PitchProfile(((0.01, 0.02, -0.05),)), **opts)]  # fmt: skip
    out = {}
    for j, r in enumerate(simulate_ibvs_batch(scs, [4, 5], enforce_rate=False)):
        for key, a in r.items():
            if isinstance(a, np.ndarray) and a.dtype.kind == "f":
                out[f"ibvs_loop_{j}_{key}"] = a
    return out


if __name__ == "__main__":
    main(sys.argv[1])
