"""Seeded single evaluations of every OLD law (inputs and outputs): ``laws.npz``.

Made once at commit d2546bc (before any law became a batch kernel), run from that
checkout: ``python tests/data/equivalence/make_laws.py laws.npz laws.json``.
``tests/controllers/test_law_equivalence.py`` holds the kernels to it.
"""

from __future__ import annotations

import json
import sys
import warnings

import numpy as np

sys.path.insert(0, "tests/controllers")
from random_reference import random_reference  # noqa: E402

from controllers import make_controller  # noqa: E402
from controllers.arm_pid import ArmPID  # noqa: E402
from controllers.ibvs import IbvsController, IbvsMeasurement, IbvsReference  # noqa: E402
from uam_pin.frames import R_from_euler_zyx  # noqa: E402
from uam_pin.types import ArmState, Truth, VehicleState  # noqa: E402

M_NOM, J_NOM = 1.8, np.diag([0.03, 0.03, 0.05])
N = 40
VARIANTS = [
    ("geometric", {}, {}),
    ("geometric", {}, {"derivatives": "reference", "yaw": "euler"}),
    ("ioabsc", {}, {}),
    ("ioabsc", {}, {"differentiator": "observer"}),
    ("absc", {}, {}),
    ("absc", {"lambda": 0.1}, {}),
    ("absc-modified", {}, {}),
    ("absc-modified", {"lambda": 0.1, "z_psi_max": 0.5}, {}),
    ("akbsc", {}, {}),
    ("akbsc", {"gamma4": 50.0, "truth_lowpass_s": 0.02}, {}),
    ("udbsc", {}, {}),
    ("dobsc", {}, {}),
]


def state_feedback(out: dict, index: list) -> None:
    for vi, (name, gains, opts) in enumerate(VARIANTS):
        rng = np.random.default_rng(100 + vi)
        c = make_controller(name, M_NOM, J_NOM, gains or None, **opts)
        x0 = np.asarray(c.x0(), float)
        rows: dict[str, list] = {}
        for _ in range(N):
            t = float(rng.uniform(0, 20))
            y = VehicleState(p=rng.normal(0, 0.5, 3), v=rng.normal(0, 0.5, 3),
                             R=R_from_euler_zyx(rng.uniform(-0.5, 0.5, 3)),
                             omega=rng.normal(0, 0.5, 3))
            ref = random_reference(rng)(t)
            xc = x0 + 0.05 * np.maximum(np.abs(x0), 0.05) * rng.normal(size=x0.shape)
            A = rng.normal(0, 0.002, (3, 3))
            tr = Truth(m=float(rng.uniform(1.6, 2.2)), J=J_NOM + A @ A.T + 0.005 * np.eye(3),
                       d_f=rng.normal(0, 0.3, 3), d_tau=rng.normal(0, 0.03, 3))
            tr_c = tr if c.needs_truth else None
            cmd = c.output(t, xc, y, ref, tr_c)
            xd = np.asarray(c.derivative(t, xc, y, ref, tr_c), float)
            try:
                V = float(c.lyapunov(t, xc, y, ref, tr))
            except NotImplementedError:
                V = np.nan
            r = np.concatenate([ref.p, ref.v, ref.a, ref.j, ref.s,
                                [ref.psi, ref.psi_dot, ref.psi_ddot]])
            for k, val in (("t", t), ("p", y.p), ("v", y.v), ("R", y.R), ("omega", y.omega),
                           ("xc", xc), ("r", r),
                           ("truth", np.concatenate([[tr.m], tr.J.ravel(), tr.d_f, tr.d_tau])),
                           ("u", float(cmd.u)), ("tau", np.asarray(cmd.tau_frd, float)),
                           ("xc_dot", xd),
                           ("post", np.asarray(c.post_step(t, xc + 0.001 * xd), float)),
                           ("V", V)):
                rows.setdefault(k, []).append(val)
        for k, val in rows.items():
            out[f"v{vi}/{k}"] = np.array(val)
        index.append({"key": f"v{vi}", "controller": name, "gains": gains, "options": opts})


def arm_pid(out: dict, index: list) -> None:
    rng = np.random.default_rng(7)
    arm = ArmPID(2)
    rows: dict[str, list] = {}
    for _ in range(N):
        xc = rng.normal(0, 0.1, 2)
        st = ArmState(rng.normal(0, 1, 2), rng.normal(0, 1, 2))
        aref = (rng.normal(0, 1, 2), rng.normal(0, 1, 2), rng.normal(0, 1, 2))
        for k, val in (("xc", xc), ("alpha", st.alpha), ("alpha_dot", st.alpha_dot),
                       ("aref", np.concatenate(aref)),
                       ("tau", np.asarray(arm.output(0.0, xc, st, aref), float)),
                       ("xc_dot", np.asarray(arm.derivative(0.0, xc, st, aref), float))):
            rows.setdefault(k, []).append(val)
    for k, val in rows.items():
        out[f"arm_pid/{k}"] = np.array(val)
    index.append({"key": "arm_pid", "controller": "arm_pid", "n_arm": 2})


def ibvs(out: dict, index: list) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ib = IbvsController()
    rng = np.random.default_rng(8)
    rows: dict[str, list] = {}
    for _ in range(N):
        t = float(rng.uniform(0, 20))
        xc = ib.x0() + rng.normal(0, 0.05, 10)
        s = np.array([rng.normal(0, 0.1), 1 + rng.normal(0, 0.1), rng.normal(0, 0.1)])
        m = IbvsMeasurement(s, rng.normal(0, 0.1, 3), rng.normal(0, 0.1, 3),
                            rng.normal(0, 0.2, 3))
        r = IbvsReference(float(rng.normal(0, 0.05)))
        xd, cmd = ib.evaluate(t, xc, m, r)
        command = [cmd.f_T, *cmd.tau_frd, cmd.phi_ref, cmd.theta_ref, cmd.psi_ref, cmd.f_bar_T]
        for k, val in (("t", t), ("xc", xc), ("pitch", r.theta),
                       ("meas", np.concatenate([m.s, m.eta_outer, m.eta, m.eta_dot])),
                       ("xc_dot", np.asarray(xd, float)), ("cmd", np.array(command))):
            rows.setdefault(k, []).append(val)
    for k, val in rows.items():
        out[f"ibvs/{k}"] = np.array(val)
    index.append({"key": "ibvs", "controller": "ibvs"})


def main() -> None:
    out: dict = {}
    index: list = []
    state_feedback(out, index)
    arm_pid(out, index)
    ibvs(out, index)
    np.savez_compressed(sys.argv[1], **out)
    with open(sys.argv[2], "w") as fh:
        json.dump(index, fh, indent=1)


if __name__ == "__main__":
    main()
