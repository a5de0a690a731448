"""The nominal-plant set-ups of docs/tracking.md and of the convergence tests, in one place.

Every case flies the thesis figure-8 (Sec. 4.4, T = 10 s) on the rigid plant of the proofs
(``sim.plants.rigid``: a rigid vehicle, constant unknown a, J, d_f and d_tau, no
saturation, the controller states inside the plant's RK4) with the thesis's gains and
initial estimates. The constants are the tests' (they are not the thesis UAM's: that one
has m = 1.8 kg and J ~ diag(0.050, 0.050, 0.050) kg m^2); the tests import them from here.

- IOABSC (Ch. 4): the Sec. 4.4 start p(0) = [-2, 2, 0] m at rest (3 m and 2.36 rad of yaw
  off), m = 1.8 kg, d_f = 0.2/m [1, 1, 1] m/s^2, d_tau = 0.2 [1, 1, 1] N m, Table 4.3,
  a_hat(0) = 1/(0.7 m), J_v_hat(0) = 0.6 J_v.
- ABSC and modified ABSC (Ch. 5): a start on p_d(0), m = 1.9 kg (the cube included),
  Table 5.1 (k_omega = 2 for the modified design), the Sec. 4.4 initial estimates; ABSC
  without disturbances (as its test), the modified design with the Sec. 5.5 0.3 N and
  0.3 N m per axis.
"""

from __future__ import annotations

import numpy as np

from controllers.absc import ABSC
from controllers.absc_modified import ABSCModified
from controllers.ioabsc import IOABSC
from sim.plants.rigid import RigidCase, run_rigid
from sim.references.vehicle import Figure8
from uam_pin.frames import euler_zyx_from_R
from uam_pin.rotations import wrap_angles
from uam_pin.types import VehicleState

__all__ = [
    "IOABSC_M", "IOABSC_A", "IOABSC_J", "IOABSC_D_F", "IOABSC_D_TAU", "IOABSC_P0",
    "CH5_M", "CH5_J_NOM", "CH5_J_TRUE", "CH5_D_F", "CH5_D_TAU",
    "FROZEN", "TOL",
    "pe_measures", "decay_rate", "ioabsc_force_run", "exact_model_floor",
    "ioabsc_cascade", "ioabsc_outer", "absc_run", "absc_modified_run",
    "errors", "time_below", "envelope",
]  # fmt: skip

# ----------------------------------------------------------------- Ch. 4 (IOABSC)
IOABSC_M = 1.8  #: true mass [kg]
IOABSC_A = 1.0 / IOABSC_M  #: true mass admittance [1/kg]
#: true inertia (FRD) [kg m^2]
IOABSC_J = np.array([[0.035, 0.001, -0.002], [0.001, 0.040, 0.0015], [-0.002, 0.0015, 0.055]])
IOABSC_D_F = np.array([0.2, 0.2, 0.2]) / IOABSC_M  #: [m/s^2] NED
IOABSC_D_TAU = np.array([0.2, 0.2, 0.2])  #: [N m] FRD
IOABSC_P0 = np.array([-2.0, 2.0, 0.0])  #: Sec. 4.4 start [m] NED

# ----------------------------------------------------------------- Ch. 5 (ABSC)
CH5_M = 1.9  #: thesis UAM total mass with the cube [kg]
CH5_J_NOM = np.diag([0.035, 0.035, 0.052])  #: nominal inertia [kg m^2]
CH5_J_TRUE = np.array([[0.036, 0.001, -0.002], [0.001, 0.037, 0.0005], [-0.002, 0.0005, 0.053]])
CH5_D_F = np.array([0.3, 0.3, 0.3]) / CH5_M  #: Sec. 5.5 external force 0.3 N [m/s^2]
CH5_D_TAU = np.array([0.3, 0.3, 0.3])  #: Sec. 5.5 external torque [N m]

#: IOABSC gains that switch the adaptation off (every rate gain ~0): the estimates stay put.
FROZEN = {"lambda": 1e-12, "k_df": 1e-12, "Gamma": 1e-12, "Upsilon": 1e-12}
#: "-> 0" read as below this [m] or [rad] (ours; docs/tracking.md).
TOL = 1e-3


def pe_measures(t: np.ndarray, F: np.ndarray, t0: float, window: float) -> tuple[float, float]:
    """Smallest eigenvalues of int_{t0}^{t0+window} F F' dt (eq. 4.24) and of
    int mu mu' dt with mu = [I3, -F]' (eq. 4.22), by the trapezoidal rule.

    Args:
        t: (N,) times [s]; F: (N, 3) the outer loop's force u R e3 [N].
    """
    sel = (t >= t0 - 1e-9) & (t <= t0 + window + 1e-9)
    ts, Fs = t[sel], F[sel]
    G3 = np.trapezoid(Fs[:, :, None] * Fs[:, None, :], ts, axis=0)
    mu = np.zeros((len(ts), 4, 3))
    mu[:, :3, :] = np.eye(3)
    mu[:, 3, :] = -Fs
    G4 = np.trapezoid(np.einsum("nij,nkj->nik", mu, mu), ts, axis=0)
    return float(np.linalg.eigvalsh(G3)[0]), float(np.linalg.eigvalsh(G4)[0])


def decay_rate(t: np.ndarray, y: np.ndarray, t1: float, t2: float) -> float:
    """Least-squares slope of log y over [t1, t2] [1/s]."""
    sel = (t >= t1) & (t <= t2)
    return float(np.polyfit(t[sel], np.log(y[sel]), 1)[0])


def ioabsc_force_run(reference, t_final: float, *, dt: float = 0.04, record_every: int = 3,
                     V_method: str = "lyapunov_outer", truth: bool = True) -> dict:  # fmt: skip
    """IOABSC's outer loop with a perfect inner loop (force mode, Theorem 4.2.1), Sec. 4.4 start.

    Returns ``run_rigid``'s dict (``F``, ``estimates``, ``V`` = V_2, ...).
    """
    ctl = IOABSC(IOABSC_M, IOABSC_J, thesis_exact=True)
    return run_rigid(
        RigidCase(ctl, reference, a=IOABSC_A, d_f=IOABSC_D_F, p0=IOABSC_P0, force_mode=True),
        t_final=t_final, dt=dt, record_every=record_every, V_method=V_method, truth=truth,
    )  # fmt: skip


def exact_model_floor(differentiator: str, t_final: float = 12.0) -> dict:
    """IOABSC cascade with exact, frozen estimates from the reference start (no adaptation):
    what the attitude-command differentiator alone leaves. Returns ``run_rigid``'s dict."""
    ref = Figure8()
    r0 = ref(0.0)
    ctl = IOABSC(IOABSC_M, IOABSC_J, gains=FROZEN, thesis_exact=True, m_hat0_factor=1.0,
                 J_hat0_factor=1.0, differentiator=differentiator)  # fmt: skip
    y0 = VehicleState(p=r0.p, v=r0.v, R=np.eye(3), omega=np.zeros(3))
    return run_rigid(
        RigidCase(ctl, ref, a=IOABSC_A, J=IOABSC_J, d_f=np.zeros(3), d_tau=np.zeros(3),
                  p0=r0.p, v0=r0.v, xc0=ctl.x0_for(0.0, y0, r0)),
        t_final=t_final, dt=0.01, record_every=5,
    )  # fmt: skip


def ioabsc_cascade(differentiator: str, t_final: float, *, dt: float = 1e-2,
                   record_every: int = 5) -> dict:  # fmt: skip
    """The IOABSC cascade (Table 4.3, thesis-exact laws) from the Sec. 4.4 start."""
    ref = Figure8()
    ctl = IOABSC(IOABSC_M, IOABSC_J, thesis_exact=True, differentiator=differentiator)
    y0 = VehicleState(p=IOABSC_P0, v=np.zeros(3), R=np.eye(3), omega=np.zeros(3))
    return run_rigid(
        RigidCase(ctl, ref, a=IOABSC_A, J=IOABSC_J, d_f=IOABSC_D_F, d_tau=IOABSC_D_TAU,
                  p0=IOABSC_P0, xc0=ctl.x0_for(0.0, y0, ref(0.0))),
        t_final=t_final, dt=dt, record_every=record_every, truth=False,
    )  # fmt: skip


def ioabsc_outer(t_final: float, *, dt: float = 0.04) -> dict:
    """IOABSC's outer loop alone (perfect inner loop) on the thesis figure-8."""
    return ioabsc_force_run(Figure8(), t_final, dt=dt, record_every=1, V_method="lyapunov",
                            truth=False)


def absc_run(t_final: float, gains: dict | None = None) -> dict:
    """ABSC (Secs. 5.2-5.3), Table 5.1 (or ``gains`` over it), from p_d(0), no disturbance."""
    ref = Figure8()
    r0 = ref(0.0)
    c = ABSC(CH5_M, CH5_J_NOM, gains=gains)
    y0 = VehicleState(p=r0.p, v=r0.v, R=np.eye(3), omega=np.zeros(3))
    return run_rigid(
        RigidCase(c, ref, a=1 / CH5_M, J=CH5_J_TRUE, d_f=np.zeros(3), d_tau=np.zeros(3),
                  p0=r0.p, v0=r0.v, xc0=c.x0_for(0.0, y0, r0)),
        t_final=t_final, dt=5e-3, record_every=4, truth=False,
    )  # fmt: skip


def absc_modified_run(t_final: float) -> dict:
    """Modified ABSC (Sec. 5.4), Table 5.1, from p_d(0), the Sec. 5.5 disturbances."""
    ref = Figure8()
    r0 = ref(0.0)
    c = ABSCModified(CH5_M, CH5_J_NOM)
    return run_rigid(
        RigidCase(c, ref, a=1 / CH5_M, J=CH5_J_TRUE, d_f=CH5_D_F, d_tau=CH5_D_TAU, p0=r0.p,
                  v0=r0.v),
        t_final=t_final, dt=5e-3, record_every=4, truth=False,
    )  # fmt: skip


def errors(reference, out: dict) -> dict[str, np.ndarray]:
    """t [s], |p - p_d| [m] and |psi - psi_d| [rad] (wrapped) along a rigid-plant run."""
    t = out["t"]
    e_p = np.linalg.norm(out["p"] - np.array([reference(s).p for s in t]), axis=1)
    psi = np.array([euler_zyx_from_R(R)[2] for R in out["R"]])
    e_psi = np.abs(wrap_angles(psi - np.array([reference(s).psi for s in t])))
    return {"t": t, "e_p": e_p, "e_psi": e_psi}


def time_below(t: np.ndarray, e: np.ndarray, tol: float = TOL) -> float | None:
    """First time after which e stays below tol to the end of the run (None if it ends above)."""
    above = np.nonzero(~(e < tol))[0]
    if above.size == 0:
        return float(t[0])
    return None if above[-1] == len(t) - 1 else float(t[above[-1] + 1])


def envelope(t: np.ndarray, e: np.ndarray, period: float = 10.0, n: int = 200):
    """(t_k, max of e over [t_k - period, t_k]) on ``n`` log-spaced t_k from 1 s (the plot)."""
    tk = np.geomspace(min(1.0, t[-1]), t[-1], n)
    idx = np.searchsorted(t, tk, side="right")
    lo = np.searchsorted(t, tk - period, side="left")
    return tk, np.array([e[a:max(b, a + 1)].max() for a, b in zip(lo, idx, strict=True)])
