"""Every law, compiled once as a batch kernel, gives what the old NumPy classes gave.

``tests/data/equivalence/laws.npz`` holds seeded single evaluations of the old
classes (inputs and outputs), made by ``make_laws.py`` at the commit in
``cases.json`` (before any law became a kernel). One evaluation must agree to
round-off: the old classes summed with BLAS (``R @ x``, ``Y @ J_v``) and NumPy's
transcendental ufuncs, the kernels in index order with libm, so bits differ but
not more than a few ulps of the largest term. The closed-loop comparison is in
tests/sim (a loop can amplify a round-off where a projection switches).
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from controllers import make_controller
from uam_pin.types import Reference, Truth, VehicleState

DATA = Path(__file__).resolve().parents[1] / "data" / "equivalence"
LAWS = np.load(DATA / "laws.npz")
INDEX = json.loads((DATA / "laws.json").read_text())
M_NOM, J_NOM = 1.8, np.diag([0.03, 0.03, 0.05])
#: Relative to max(|old|, 1): a few ulps of the terms the laws sum.
RTOL = 1e-12


def _close(new, old, what):
    new, old = np.asarray(new, float), np.asarray(old, float)
    err = np.abs(new - old) / np.maximum(np.abs(old), 1.0)
    assert np.all((err <= RTOL) | (np.isnan(new) & np.isnan(old))), (what, float(np.nanmax(err)))


@pytest.mark.parametrize("entry", [e for e in INDEX if e["key"].startswith("v")],
                         ids=lambda e: f"{e['controller']}-{e['key']}")
def test_state_feedback_law_matches_the_old_class(entry):
    key = entry["key"]
    c = make_controller(entry["controller"], M_NOM, J_NOM, entry["gains"] or None,
                        **entry["options"])
    a = {k.split("/", 1)[1]: LAWS[k] for k in LAWS.files if k.startswith(key + "/")}
    for i in range(len(a["t"])):
        y = VehicleState(p=a["p"][i], v=a["v"][i], R=a["R"][i], omega=a["omega"][i])
        r = a["r"][i]
        ref = Reference(p=r[0:3], v=r[3:6], a=r[6:9], j=r[9:12], s=r[12:15], psi=r[15],
                        psi_dot=r[16], psi_ddot=r[17])
        tr_row = a["truth"][i]
        tr = Truth(m=tr_row[0], J=tr_row[1:10].reshape(3, 3), d_f=tr_row[10:13],
                   d_tau=tr_row[13:16])
        t, xc = float(a["t"][i]), a["xc"][i]
        tr_c = tr if c.needs_truth else None
        cmd = c.output(t, xc, y, ref, tr_c)
        xd = c.derivative(t, xc, y, ref, tr_c)
        _close(cmd.u, a["u"][i], "u")
        _close(cmd.tau_frd, a["tau"][i], "tau")
        _close(xd, a["xc_dot"][i], "xc_dot")
        _close(c.post_step(t, xc + 0.001 * xd), a["post"][i], "post_step")
        if not np.isnan(a["V"][i]):
            _close(c.lyapunov(t, xc, y, ref, tr), a["V"][i], "lyapunov")


def test_arm_pid_matches_the_old_class():
    from controllers.arm_pid import ArmPID
    from uam_pin.types import ArmState

    a = {k.split("/", 1)[1]: LAWS[k] for k in LAWS.files if k.startswith("arm_pid/")}
    arm = ArmPID(2)
    for i in range(len(a["xc"])):
        st = ArmState(a["alpha"][i], a["alpha_dot"][i])
        aref = tuple(a["aref"][i].reshape(3, 2))
        _close(arm.output(0.0, a["xc"][i], st, aref), a["tau"][i], "tau_arm")
        _close(arm.derivative(0.0, a["xc"][i], st, aref), a["xc_dot"][i], "xa_dot")


def test_ibvs_law_matches_the_old_class():
    from controllers.ibvs import IbvsController, IbvsMeasurement, IbvsReference

    a = {k.split("/", 1)[1]: LAWS[k] for k in LAWS.files if k.startswith("ibvs/")}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ib = IbvsController()
    for i in range(len(a["t"])):
        m = a["meas"][i]
        y = IbvsMeasurement(m[0:3], m[3:6], m[6:9], m[9:12])
        xd, cmd = ib.evaluate(float(a["t"][i]), a["xc"][i], y, IbvsReference(float(a["pitch"][i])))
        _close(xd, a["xc_dot"][i], "ibvs xc_dot")
        row = [cmd.f_T, *cmd.tau_frd, cmd.phi_ref, cmd.theta_ref, cmd.psi_ref, cmd.f_bar_T]
        _close(row, a["cmd"][i], "ibvs command")
