"""UDBSC: backstepping with known parameters and the disturbance left uncompensated (Sec. 5.6).

"Unknown Disturbance Backstepping Control": the law of
``known_model.known_model_law`` with the true mass and inertia but
``d_f = d_tau = 0`` in the model. By default the parameters come from the truth
channel (``parameters="truth"``, ``needs_truth = True``: only m and J are read,
never d_f or d_tau); ``parameters="nominal"`` uses m_nominal, J_nominal instead
and reads nothing (``needs_truth = False``).

Under a constant disturbance the errors settle at a non-zero equilibrium (no
integral action anywhere in the law): the steady offset is tested in
tests/controllers/test_baselines.py.

State ``xc = [u, proj_u_time]``, u(0) = m_nominal g. Gains: k1, k2, k3, k4, k_psi1
of Table 5.1.

Kernels (issue 12): :func:`_law` (per vehicle, compiled), batch :func:`evaluate`,
:func:`project`, :func:`lyapunov` (``BATCH_LAW``); the ``UDBSC`` object is their K = 1
view. Parameter row (``UDBSC.params``, (21,) float64): the baselines' head ``P_*`` of
``known_model`` (columns 0:20), then ``20 use_truth`` (1: m, J from the truth
row; 0: m_nominal, J_nominal of the head).
"""

from __future__ import annotations

import numpy as np

from controllers.base import BatchLaw
from controllers.known_model import (
    P_HEAD_SIZE,
    P_J_NOMINAL,
    P_M_NOMINAL,
    KnownModelController,
    known_model_lyapunov_of,
    known_model_project,
    known_model_step,
)
from uam_pin.errors import ConfigError, InputError
from uam_pin.jit import njit
from uam_pin.types import CMD_SIZE, TRUTH_J, TRUTH_M

__all__ = ["UDBSC", "BATCH_LAW", "evaluate", "project", "lyapunov"]

#: Parameter column after the baselines' head (module docstring).
P_USE_TRUTH, P_SIZE = P_HEAD_SIZE, P_HEAD_SIZE + 1


@njit(cache=True)
def _model(xc, tr, p):
    """(a, J (9-sequence), d_f = 0, d_tau = 0): the true or the nominal m and J."""
    zero = (0.0, 0.0, 0.0)
    if p[P_USE_TRUTH] != 0.0:
        return 1.0 / tr[TRUTH_M], tr[TRUTH_J:TRUTH_J + 9], zero, zero
    return 1.0 / p[P_M_NOMINAL], p[P_J_NOMINAL:P_J_NOMINAL + 9], zero, zero


@njit(cache=True)
def _law(t, xc, y, ref, tr, p, cmd, xcd):
    """UDBSC at one vehicle: writes ``cmd``, ``xcd``; returns ``known_model_law``'s terms."""
    a_c, J_c, d_f_c, d_tau_c = _model(xc, tr, p)
    return known_model_step(xc, y, ref, p, a_c, J_c, d_f_c, d_tau_c, cmd, xcd)


@njit(cache=True)
def evaluate(t, XC, Y, REF, TR, P, CMD, XCD, active):
    """UDBSC over K vehicles: writes ``CMD`` (K, CMD_SIZE) and ``XCD`` (K, 2)."""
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
    """V of ``known_model_law`` with the true J into ``V`` (K,)."""
    cmd = np.empty(CMD_SIZE)
    xcd = np.empty(XC.shape[1])
    for k in range(XC.shape[0]):
        if active[k]:
            tm = _law(t, XC[k], Y[k], REF[k], TR[k], P[k], cmd, xcd)
            V[k] = known_model_lyapunov_of(tm, TR[k], P[k])[0]


BATCH_LAW = BatchLaw(evaluate, project, lyapunov)

class UDBSC(KnownModelController):
    """Known-parameter backstepping without disturbance compensation.

    Args:
        m_nominal, J_nominal: nominal mass [kg] and (3, 3) inertia [kg m^2].
        gains: overrides of k1, k2, k3, k4, k_psi1.
        parameters: "truth" (default; m, J from the truth channel) or "nominal".
        projection, u_min: the u > 0 guard.
    """

    name = "udbsc"
    BATCH_LAW = BATCH_LAW
    _law_kernel = staticmethod(_law)
    _model_kernel = staticmethod(_model)

    def __init__(
        self, m_nominal, J_nominal, gains=None, *, parameters="truth", projection=True, u_min=None
    ):
        self._init_common(m_nominal, J_nominal, gains, projection, u_min)
        if parameters not in ("truth", "nominal"):
            raise ConfigError(f"udbsc: parameters must be 'truth' or 'nominal', got {parameters!r}")
        self.parameters = parameters
        self.needs_truth = parameters == "truth"

    def _design_params(self) -> list[float]:
        return [1.0 if self.parameters == "truth" else 0.0]

    def _check_truth(self, truth) -> None:
        if truth is None:
            raise InputError("udbsc(parameters='truth') needs the truth channel for m and J")
