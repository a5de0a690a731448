"""The simulator's recording: preallocated arrays at the output rate (DESIGN.md § Recording)."""

from __future__ import annotations

import numpy as np

from uam_pin.frames import T_FLIP
from uam_pin.rotations import cross, euler_zyx_from_R

__all__ = ["Recorder"]


class Recorder:
    """Preallocated arrays at the output rate (DESIGN.md § Recording)."""

    def __init__(self, n, nq, nv, n_arm, with_payload):
        self.n, self.i = n, 0
        z = np.zeros
        self.a = {
            "t": z(n),
            "q": z((n, nq)),
            "v": z((n, nv)),
            "p_ned": z((n, 3)),
            "v_ned": z((n, 3)),
            "eta": z((n, 3)),
            "omega_frd": z((n, 3)),
            "alpha": z((n, n_arm)),
            "alpha_dot": z((n, n_arm)),
            "alpha_ref": z((n, n_arm)),
            "tau_arm": z((n, n_arm)),
            "p_ref_ned": z((n, 3)),
            "v_ref_ned": z((n, 3)),
            "psi_ref": z(n),
            "u_cmd": z(n),
            "u_real": z(n),
            "tau_cmd_frd": z((n, 3)),
            "tau_real_frd": z((n, 3)),
            "rotor_thrust": None,
            "rotor_thrust_cmd": None,
            "saturated": np.zeros(n, bool),
            "truth_m": z(n),
            "truth_J": z((n, 3, 3)),
            "truth_d_f": z((n, 3)),
            "v_dot_ned": z((n, 3)),
            "omega_dot_frd": z((n, 3)),
            "alpha_ddot": z((n, n_arm)),
            "truth_d_tau": z((n, 3)),
            "lyapunov": z(n),
            "ee_world": None,
        }
        if with_payload:
            self.a["payload_world"] = z((n, 7))
            self.a["payload_attached"] = np.zeros(n, bool)
        self.est: dict[str, np.ndarray] = {}

    @staticmethod
    def bytes_per_sample(nq, nv, n_arm, with_payload, n_rotors, n_estimates=0) -> int:
        """Memory of one recorded sample [bytes]: every array of ``__init__`` for one
        row, the rotor and end-effector arrays allocated on the first record, and
        ``n_estimates`` floats of controller estimates."""
        row = Recorder(1, nq, nv, n_arm, with_payload)
        fixed = sum(a.nbytes for a in row.a.values() if a is not None)
        return int(fixed + 8 * (2 * n_rotors + 3 + n_estimates))

    def record(
        self,
        t,
        q,
        v,
        y,
        r,
        u_cmd,
        tau_cmd,
        alloc,
        tau_arm,
        aref,
        truth,
        est,
        V,
        ee,
        payload_pose,
        attached,
        accel,
    ):
        i, a = self.i, self.a
        if i >= self.n:
            return
        if a["rotor_thrust"] is None:
            a["rotor_thrust"] = np.zeros((self.n, len(alloc.f)))
            a["rotor_thrust_cmd"] = np.zeros((self.n, len(alloc.f)))
        a["t"][i] = t
        a["q"][i], a["v"][i] = q, v
        a["p_ned"][i], a["v_ned"][i], a["omega_frd"][i] = y.p, y.v, y.omega
        try:
            a["eta"][i] = euler_zyx_from_R(y.R)
        except ValueError:
            a["eta"][i] = np.nan
        a["alpha"][i], a["alpha_dot"][i] = q[7:], v[6:]
        if aref is not None:
            a["alpha_ref"][i] = aref
        a["tau_arm"][i] = tau_arm
        a["p_ref_ned"][i], a["v_ref_ned"][i], a["psi_ref"][i] = r.p, r.v, r.psi
        a["u_cmd"][i], a["tau_cmd_frd"][i] = u_cmd, tau_cmd
        a["u_real"][i], a["tau_real_frd"][i] = alloc.u, alloc.tau_frd
        a["rotor_thrust"][i], a["rotor_thrust_cmd"][i] = alloc.f, alloc.f_cmd
        a["saturated"][i] = alloc.saturated
        a["truth_m"][i], a["truth_J"][i] = truth.m, truth.J
        a["truth_d_f"][i], a["truth_d_tau"][i] = truth.d_f, truth.d_tau
        a["lyapunov"][i] = V
        a["v_dot_ned"][i] = y.R @ (T_FLIP @ (accel[0:3] + cross(v[3:6], v[0:3])))
        a["omega_dot_frd"][i] = T_FLIP @ accel[3:6]
        a["alpha_ddot"][i] = accel[6:]
        if ee is not None:
            if a["ee_world"] is None:
                a["ee_world"] = np.zeros((self.n, 3))
            a["ee_world"][i] = ee
        if payload_pose is not None:
            a["payload_world"][i] = payload_pose
            a["payload_attached"][i] = attached
        for name, value in est.items():
            value = np.asarray(value, float)
            if name not in self.est:
                self.est[name] = np.full((self.n, *value.shape), np.nan)
            self.est[name][i] = value
        self.i += 1

    def arrays(self) -> dict[str, np.ndarray]:
        out = {k: v[: self.i] for k, v in self.a.items() if v is not None}
        out.update({f"est_{k}": v[: self.i] for k, v in self.est.items()})
        return out
