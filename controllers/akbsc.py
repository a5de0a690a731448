"""AKBSC: backstepping with every parameter and disturbance known (the benchmark of Sec. 5.6).

"All Known Backstepping Control": the law of ``known_model.known_model_law``
(the ABSC structure of Sec. 5.2-5.3 without adaptation, with an algebraic, exact
omega_d_dot) fed with the **true** mass, inertia J_eta_eta and coupling
disturbances d_f, d_tau.

**Oracle.** It reads ``truth`` (``needs_truth = True``): the simulator passes a
``uam_pin.types.Truth`` with m, J, d_f, d_tau. It never reads the arm state
directly, only these vehicle-level quantities.

**One-sample delay.** d_f and d_tau at time t depend, through the arm coupling
(eqs. 2.48-2.50), on the accelerations that the command computed at t causes:
an algebraic loop. The simulator therefore passes the truth of the previous
control sample (computed with the previous command); AKBSC uses that latest
value, one control period old (1 ms at the default 1 kHz rate). On the nominal
plant (constant m, J, d_f, d_tau) the delay is immaterial and AKBSC is exact:
its Lyapunov function ``V = (|z1|^2 + |z2|^2 + |z3|^2 + z_psi^2 + z4^T J z4)/2``
is non-increasing and the tracking error converges to zero
(tests/controllers/test_baselines.py).

**Low-pass on the truth (``truth_lowpass_s``, off by default).** With a heavy arm
the one-sample-old cancellation is unstable: d_tau contains the arm's reaction to
the base acceleration that the previous command caused, so ``-d_tau`` feeds the
command back into itself with a gain above one, and the command chatters between
the rotor limits every sample. Measured on figure8-moving-arm with SO-101 (arm
profile within the authority rule of ``sim.arm_reference``): the commanded roll/pitch
torque reached 49 N m, yaw 163 N m, and the vehicle ended 4.9 m off; UDBSC, the same
law without the cancellation, ends 0.14 m off. A first-order low-pass
``x_dot = (sat(d_truth) - x) / T`` of the known disturbance (d_f and d_tau, states
of ``xc``, from 0) breaks that loop; ``FULL_SIMULATOR_GAINS`` sets T = 0.02 s
(20 control samples). The thesis's constant-truth nominal plant, where AKBSC is
exact, runs without it (T = 0, the default): the tests of
tests/controllers/test_baselines.py see the law unchanged.

State ``xc = [u, proj_u_time]`` (and, with T > 0, the filtered d_f (3), d_tau (3))
with u(0) = m_nominal g. Gains: k1, k2, k3, k4, k_psi1 of Table 5.1, and
``truth_lowpass_s`` [s] (a gain so that ``FULL_SIMULATOR_GAINS`` can set it).

Kernels (issue 12): :func:`_law` (per vehicle, compiled; ``known_model.
known_model_law`` on the model of :func:`_model`), batch :func:`evaluate`, :func:`project`,
:func:`lyapunov` (``BATCH_LAW``); the ``AKBSC`` object is their K = 1 view. Parameter
row (``AKBSC.params``, (23,) float64): the baselines' head ``P_*`` of
``known_model`` (columns 0:20), then ``20 d_f_max`` [m/s^2], ``21 d_tau_max``
[N m], ``22 truth_lowpass_s`` [s] (0 = no filter).
"""

from __future__ import annotations

import numpy as np

from controllers.base import BatchLaw
from controllers.known_model import (
    P_HEAD_SIZE,
    P_PROJECTION,
    KnownModelController,
    known_model_lyapunov_of,
    known_model_project,
    known_model_step,
)
from uam_pin.errors import ConfigError, InputError
from uam_pin.jit import njit
from uam_pin.rotations import vec3
from uam_pin.types import CMD_SIZE, TRUTH_D_F, TRUTH_D_TAU, TRUTH_J, TRUTH_M

__all__ = ["AKBSC", "BATCH_LAW", "evaluate", "project", "lyapunov"]

#: Parameter columns after the baselines' head (module docstring).
P_D_F_MAX, P_D_TAU_MAX, P_LOWPASS = P_HEAD_SIZE, P_HEAD_SIZE + 1, P_HEAD_SIZE + 2
P_SIZE = P_HEAD_SIZE + 3
#: The low-passed known disturbance (with truth_lowpass_s > 0): d_f (3), d_tau (3).
XC_D_F_KNOWN, XC_D_TAU_KNOWN = 2, 5


@njit(cache=True)
def _known_disturbance(tr, p):
    """(d_f, d_tau) of the truth row, boxed by d_f_max, d_tau_max with ``projection``."""
    d_f, d_tau = vec3(tr, TRUTH_D_F), vec3(tr, TRUTH_D_TAU)
    if p[P_PROJECTION] != 0.0:
        bf, bt = p[P_D_F_MAX], p[P_D_TAU_MAX]
        d_f = (min(max(d_f[0], -bf), bf), min(max(d_f[1], -bf), bf), min(max(d_f[2], -bf), bf))
        d_tau = (min(max(d_tau[0], -bt), bt), min(max(d_tau[1], -bt), bt),
                 min(max(d_tau[2], -bt), bt))
    return d_f, d_tau


@njit(cache=True)
def _model(xc, tr, p):
    """(a, J (9-sequence), d_f, d_tau) the law uses: the truth, with the disturbance boxed and,
    with truth_lowpass_s > 0, replaced by its low-passed state."""
    d_f, d_tau = _known_disturbance(tr, p)
    if p[P_LOWPASS] > 0.0:
        d_f, d_tau = vec3(xc, XC_D_F_KNOWN), vec3(xc, XC_D_TAU_KNOWN)
    return 1.0 / tr[TRUTH_M], tr[TRUTH_J:TRUTH_J + 9], d_f, d_tau


@njit(cache=True)
def _law(t, xc, y, ref, tr, p, cmd, xcd):
    """AKBSC at one vehicle: writes ``cmd``, ``xcd``; returns ``known_model_law``'s terms."""
    a_c, J_c, d_f_c, d_tau_c = _model(xc, tr, p)
    tm = known_model_step(xc, y, ref, p, a_c, J_c, d_f_c, d_tau_c, cmd, xcd)
    T = p[P_LOWPASS]
    if T > 0.0:  # the low-pass x_dot = (d_known - x) / T of the raw (boxed) disturbance
        d_f, d_tau = _known_disturbance(tr, p)
        for i in range(3):
            xcd[XC_D_F_KNOWN + i] = (d_f[i] - xc[XC_D_F_KNOWN + i]) / T
            xcd[XC_D_TAU_KNOWN + i] = (d_tau[i] - xc[XC_D_TAU_KNOWN + i]) / T
    return tm


@njit(cache=True)
def evaluate(t, XC, Y, REF, TR, P, CMD, XCD, active):
    """AKBSC over K vehicles: writes ``CMD`` (K, CMD_SIZE) and ``XCD`` (K, n_xc)."""
    for k in range(XC.shape[0]):
        if active[k]:
            _law(t, XC[k], Y[k], REF[k], TR[k], P[k], CMD[k], XCD[k])


@njit(cache=True)
def project(t, XC, P, active):
    """Clip u at its floor after a step (RK4 overshoot), in place."""
    for k in range(XC.shape[0]):
        if active[k]:
            known_model_project(XC[k], P[k])


@njit(cache=True)
def lyapunov(t, XC, Y, REF, TR, P, V, active):
    """V of ``known_model_law`` (non-increasing when the truth is exact) into ``V`` (K,)."""
    cmd = np.empty(CMD_SIZE)
    xcd = np.empty(XC.shape[1])
    for k in range(XC.shape[0]):
        if active[k]:
            tm = _law(t, XC[k], Y[k], REF[k], TR[k], P[k], cmd, xcd)
            V[k] = known_model_lyapunov_of(tm, TR[k], P[k])[0]


BATCH_LAW = BatchLaw(evaluate, project, lyapunov)

class AKBSC(KnownModelController):
    """All-known backstepping (oracle; reads the truth channel, one sample old).

    Args:
        m_nominal: nominal mass [kg] (only for u(0) and the thrust floor).
        J_nominal: (3, 3) nominal inertia (unused by the law; kept for the common signature).
        gains: overrides of k1, k2, k3, k4, k_psi1 (Table 5.1 defaults).
        projection: keep u above u_min (default True); u_min [N] default 0.05 m g.
        d_f_max [m/s^2], d_tau_max [N m]: box of the known disturbances the law cancels
            (the same bounds as the estimates of ``controllers/absc.py``; only with
            ``projection``). The truth is one control sample old and, through the arm
            coupling, depends on the torque just commanded: with a heavy arm (so101) the
            cancellation -d_tau closes a fast loop that chatters at the rotor limits
            (measured |d_tau| up to 9 N m vs 2.2 N m under the geometric controller).
            On the thesis arm |d_tau| < 1.6 N m, |d_f| < 1 m/s^2: the box never acts.

    ``gains`` may also hold ``truth_lowpass_s`` [s] (default 0 = no filter): the time
    constant of the low-pass on the known disturbance (module docstring).
    """

    name = "akbsc"
    needs_truth = True
    BATCH_LAW = BATCH_LAW
    _law_kernel = staticmethod(_law)
    _model_kernel = staticmethod(_model)

    def __init__(
        self, m_nominal, J_nominal, gains=None, *, projection=True, u_min=None,
        d_f_max: float = 5.0, d_tau_max: float = 2.0,
    ):
        gains = dict(gains or {})
        lowpass = gains.pop("truth_lowpass_s", 0.0)
        try:
            self.truth_lowpass_s = float(lowpass)
        except (TypeError, ValueError) as exc:
            raise ConfigError(
                f"akbsc: gain 'truth_lowpass_s' must be a number [s], got {lowpass!r}"
            ) from exc
        if not (np.isfinite(self.truth_lowpass_s) and self.truth_lowpass_s >= 0):
            raise ConfigError(
                f"akbsc: gain 'truth_lowpass_s' must be >= 0 [s], got {self.truth_lowpass_s!r}"
            )
        self.n_extra = 6 if self.truth_lowpass_s > 0 else 0
        self._init_common(m_nominal, J_nominal, gains, projection, u_min)
        self.d_f_max, self.d_tau_max = float(d_f_max), float(d_tau_max)
        if not (self.d_f_max > 0 and self.d_tau_max > 0):
            raise ConfigError("akbsc: d_f_max and d_tau_max must be > 0")

    def _design_params(self) -> list[float]:
        return [self.d_f_max, self.d_tau_max, self.truth_lowpass_s]

    def _check_truth(self, truth) -> None:
        if truth is None:
            raise InputError(
                "akbsc is an oracle: it needs the truth channel (Truth with m, J, d_f, d_tau); "
                "run it through the simulator, which passes it (needs_truth = True)"
            )

    def estimates(self, xc):
        out = super().estimates(xc)
        if self.n_extra:
            xc = np.asarray(xc, dtype=float)
            out["d_f_known"] = xc[..., XC_D_F_KNOWN:XC_D_F_KNOWN + 3].copy()
            out["d_tau_known"] = xc[..., XC_D_TAU_KNOWN:XC_D_TAU_KNOWN + 3].copy()
        return out
