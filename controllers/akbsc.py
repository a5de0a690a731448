"""AKBSC: backstepping with every parameter and disturbance known (the benchmark of Sec. 5.6).

"All Known Backstepping Control": the law of ``backstepping_common.known_model_law``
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
"""

from __future__ import annotations

import numpy as np

from controllers.backstepping_common import KnownModelController
from controllers.base import Controller
from uam_pin.errors import ConfigError, InputError

__all__ = ["AKBSC"]


class AKBSC(KnownModelController, Controller):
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
        self._known = (np.zeros(3), np.zeros(3))

    def model(self, t, xc, y, r, truth):
        if truth is None:
            raise InputError(
                "akbsc is an oracle: it needs the truth channel (Truth with m, J, d_f, d_tau); "
                "run it through the simulator, which passes it (needs_truth = True)"
            )
        d_f = np.asarray(truth.d_f, dtype=float)
        d_tau = np.asarray(truth.d_tau, dtype=float)
        if self.projection:
            d_f = np.clip(d_f, -self.d_f_max, self.d_f_max)
            d_tau = np.clip(d_tau, -self.d_tau_max, self.d_tau_max)
        if self.n_extra:  # the law uses the low-passed disturbance, the filter the raw one
            self._known = (d_f, d_tau)
            d_f, d_tau = xc[2:5], xc[5:8]
        return 1.0 / float(truth.m), np.asarray(truth.J, dtype=float), d_f, d_tau

    def extra_derivative(self, t, xc, y, r, tm, model) -> np.ndarray:
        """The low-pass ``x_dot = (d_known - x) / truth_lowpass_s`` (only with T > 0)."""
        if not self.n_extra:
            return np.zeros(0)
        d_f, d_tau = self._known
        return np.concatenate([d_f - xc[2:5], d_tau - xc[5:8]]) / self.truth_lowpass_s

    def estimates(self, xc):
        out = super().estimates(xc)
        if self.n_extra:
            out["d_f_known"] = xc[2:5].copy()
            out["d_tau_known"] = xc[5:8].copy()
        return out
