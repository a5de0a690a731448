"""Independent joint PID for the arm (thesis Sec. 4.1: "a simple PID control").

Each joint i tracks alpha_d,i(t) on its own:

    e_i = alpha_d,i - alpha_i,   xc_i_dot = e_i                       (integral state)
    tau_i = kp_i e_i + ki_i xc_i + kd_i (alpha_d_dot,i - alpha_dot,i) + I_ff,i alpha_d_ddot,i

The integral of the error is the explicit controller state ``xc`` (n_arm,), so the
simulator can integrate it continuously (inside RK4) or sampled, like every
controller (DESIGN.md § Controllers). ``I_ff`` is an optional nominal joint inertia
[kg m^2] for acceleration feed-forward (default 0: pure PID as in the thesis).
``integral_limit`` [rad s] optionally bounds |xc_i| (conditional integration plus
clipping in ``post_step``) against wind-up when the joint saturates.

Default gains (``DEFAULT_KP``, ``DEFAULT_KI``, ``DEFAULT_KD``) are given as (first
joint, every further joint): the proximal joint carries the whole arm, the distal
ones less. They are tuned for the thesis 2-DOF arm (Table 4.2 in
``urdf/thesis_arm_2dof.urdf``) under a 1 kHz zero-order-hold loop:

- The joint-space inertia M(alpha_2) is strongly coupled: diag ~ (1.5e-2, 3e-3)
  kg m^2 but its smallest eigenvalue is only ~4.7e-4 kg m^2 (joint 1 and joint 2
  counter-rotating, link 2 nearly still). Sampled at 1 kHz, a derivative gain
  kd with kd dt / lambda_min(M) > ~1 aliases or goes unstable (uniform kd = 1.2
  diverges). Hence the small distal kd.
- kp = (40, 20) N m/rad, kd = (0.8, 0.2) N m s/rad, ki = (80, 40) N m/(rad s)
  (PID zero at ki/kp = 2 rad/s): ZOH closed loop stable for every alpha_2, least
  damping ratio 0.36, fastest mode 805 rad/s (below the 3142 rad/s Nyquist rate).
- Moving profile (alpha_1 = pi/3 sin(pi t), alpha_2 = 3 pi/2 t) on a level fixed
  base with gravity: max error 9 mrad after 1 s (56 mrad peak in the start-up
  from rest, where alpha_d_dot(0) != 0), measured in
  ``tests/controllers/test_arm_pid.py``.

- On the flying UAM the arm sees the Schur complement of the base in M; its
  smallest eigenvalue is about the same (4.67e-4 kg m^2), and the gains stay
  stable there. In ``figure8-moving-arm`` (geometric controller, no disturbance)
  the joint error stays below 9 mrad after 1 s with joint torques below 0.33 N m;
  uniform kd = 1.2 diverges within 0.07 s.

For another arm, retune, keeping kd dt / lambda_min(M) well below 1.

The law is written once, as compiled kernels over K arms in lockstep
(:data:`BATCH_LAW`, a ``controllers.base.ArmBatchLaw``); ``ArmPID`` is their single-arm view
(K = 1) and checks its inputs there, never in the kernels. The batch arrays, each
float64 with a leading axis K and n = n_arm joints:

- ``XA`` (K, n) integral states [rad s]; ``ALPHA``, ``ALPHA_DOT`` (K, n) joint angles
  [rad] and rates [rad/s];
- ``AREF`` (K, 3 n) reference rows ``[alpha_d, alpha_d_dot, alpha_d_ddot]``: block b
  (``ARM_REF_*``) of joint j is column ``b n + j``;
- ``P`` (K, 5 n) parameter rows (``params()``) ``[kp, ki, kd, I_ff, integral_limit]``,
  block b (``P_*``) of joint j at column ``b n + j``; ``integral_limit`` is ``inf``
  where there is none;
- outputs ``TAU`` (K, n) joint torques [N m] and ``XAD`` (K, n) = d XA / dt [rad].
"""

from __future__ import annotations

import numpy as np

from controllers.base import ACTIVE_ONE, ArmBatchLaw, KernelView
from controllers.gains import resolve_gains
from uam_pin.errors import ConfigError
from uam_pin.jit import njit
from uam_pin.types import ArmState

__all__ = [
    "ArmPID",
    "BATCH_LAW",
    "DEFAULT_KP",
    "DEFAULT_KI",
    "DEFAULT_KD",
    "ARM_REF_ALPHA_D",
    "ARM_REF_ALPHA_D_DOT",
    "ARM_REF_ALPHA_D_DDOT",
    "P_KP",
    "P_KI",
    "P_KD",
    "P_I_FF",
    "P_INTEGRAL_LIMIT",
    "P_BLOCKS",
    "arm_reference_row",
]

#: Default gains as (first joint, every further joint).
DEFAULT_KP = (40.0, 20.0)  # [N m / rad]
DEFAULT_KI = (80.0, 40.0)  # [N m / (rad s)]
DEFAULT_KD = (0.8, 0.2)  # [N m s / rad]

#: Blocks of the arm reference row (3 blocks of n columns, module docstring).
ARM_REF_ALPHA_D, ARM_REF_ALPHA_D_DOT, ARM_REF_ALPHA_D_DDOT = 0, 1, 2
#: Blocks of the parameter row (P_BLOCKS blocks of n columns, module docstring).
P_KP, P_KI, P_KD, P_I_FF, P_INTEGRAL_LIMIT, P_BLOCKS = 0, 1, 2, 3, 4, 5


# --- the law, once ------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _law(xa, alpha, alpha_dot, aref, prm, tau, xad):
    """The PID law of the module docstring at one arm; writes ``tau`` and ``xad`` (n,)."""
    n = xa.shape[0]
    for j in range(n):
        x = xa[j]
        e = aref[ARM_REF_ALPHA_D * n + j] - alpha[j]
        e_dot = aref[ARM_REF_ALPHA_D_DOT * n + j] - alpha_dot[j]
        limit = prm[P_INTEGRAL_LIMIT * n + j]
        tau[j] = (
            prm[P_KP * n + j] * e
            + prm[P_KI * n + j] * x
            + prm[P_KD * n + j] * e_dot
            + prm[P_I_FF * n + j] * aref[ARM_REF_ALPHA_D_DDOT * n + j]
        )
        # conditional integration: frozen at the limit while the error pushes outwards
        pushes_out = (e > 0.0 and x > 0.0) or (e < 0.0 and x < 0.0)
        xad[j] = 0.0 if (abs(x) >= limit and pushes_out) else e


@njit(cache=True)
def evaluate(t, XA, ALPHA, ALPHA_DOT, AREF, P, TAU, XAD, active):
    """The batch kernel (``ArmBatchLaw.evaluate``): ``_law`` on every active arm."""
    for k in range(XA.shape[0]):
        if active[k]:
            _law(XA[k], ALPHA[k], ALPHA_DOT[k], AREF[k], P[k], TAU[k], XAD[k])


@njit(cache=True)
def project(t, XA, P, active):
    """Clip every active arm's integral state to [-integral_limit, integral_limit]."""
    n = XA.shape[1]
    for k in range(XA.shape[0]):
        if active[k]:
            for j in range(n):
                limit = P[k, P_INTEGRAL_LIMIT * n + j]
                XA[k, j] = min(max(XA[k, j], -limit), limit)


#: The kernels of the law (the same object for every instance).
BATCH_LAW = ArmBatchLaw(evaluate=evaluate, project=project)


def _per_joint(pair: tuple[float, float], n: int) -> np.ndarray:
    return np.array([pair[0]] + [pair[1]] * (n - 1))


def arm_reference_row(alpha_ref, out: np.ndarray | None = None) -> np.ndarray:
    """``(alpha_d, alpha_d_dot, alpha_d_ddot)`` (each (n,)) as one (3 n,) reference row."""
    alpha_d, alpha_d_dot, alpha_d_ddot = alpha_ref
    n = len(alpha_d)
    out = np.empty(3 * n) if out is None else out
    out[ARM_REF_ALPHA_D * n : ARM_REF_ALPHA_D * n + n] = alpha_d
    out[ARM_REF_ALPHA_D_DOT * n : ARM_REF_ALPHA_D_DOT * n + n] = alpha_d_dot
    out[ARM_REF_ALPHA_D_DDOT * n : ARM_REF_ALPHA_D_DDOT * n + n] = alpha_d_ddot
    return out


class ArmPID(KernelView):
    """Independent joint PID tracking alpha_d(t), with the error integral as state.

    The single-arm view (K = 1) of the batch kernels :data:`BATCH_LAW`.

    Args:
        n_arm: number of arm joints (>= 1).
        kp, ki, kd: proportional [N m/rad], integral [N m/(rad s)] and derivative
            [N m s/rad] gains, each a scalar (all joints) or an (n_arm,) array;
            None gives the documented default (``DEFAULT_*``: first joint, others).
            kp, kd must be > 0, ki >= 0.
        inertia_ff: optional nominal joint inertias (n_arm,) or scalar [kg m^2],
            >= 0, for the feed-forward I_ff alpha_d_ddot. None means no feed-forward.
        integral_limit: optional bound (n_arm,) or scalar [rad s], > 0, on |xc|.
            None means no bound (``inf`` in the parameter row).

    Raises:
        ConfigError: bad n_arm, non-finite or out-of-range gains, wrong sizes.
    """

    name = "arm_pid"

    def __init__(
        self,
        n_arm: int,
        kp=None,
        ki=None,
        kd=None,
        *,
        inertia_ff=None,
        integral_limit=None,
    ) -> None:
        if isinstance(n_arm, bool) or not isinstance(n_arm, (int, np.integer)) or n_arm < 1:
            raise ConfigError(f"arm_pid: n_arm must be an integer >= 1, got {n_arm!r}")
        self.n_arm = int(n_arm)
        n = self.n_arm
        defaults = {
            "kp": _per_joint(DEFAULT_KP, n),
            "ki": _per_joint(DEFAULT_KI, n),
            "kd": _per_joint(DEFAULT_KD, n),
            "inertia_ff": np.zeros(n),
            "integral_limit": np.ones(n),  # a placeholder: None means no bound
        }
        given = {
            key: value
            for key, value in (
                ("kp", kp),
                ("ki", ki),
                ("kd", kd),
                ("inertia_ff", inertia_ff),
                ("integral_limit", integral_limit),
            )
            if value is not None
        }
        g = resolve_gains(defaults, given, "arm_pid", positive={"kp", "kd", "integral_limit"})
        for key in ("ki", "inertia_ff"):
            if np.any(g[key] < 0.0):
                raise ConfigError(
                    f"arm_pid: gain {key!r} must be >= 0 (every joint), got {g[key].tolist()}"
                )
        self.kp, self.ki, self.kd = g["kp"], g["ki"], g["kd"]
        self.inertia_ff = g["inertia_ff"]
        #: (n_arm,) bound on |xc| [rad s], ``inf`` where there is none.
        self.integral_limit = np.full(n, np.inf) if integral_limit is None else g["integral_limit"]

    # --- batch interface ----------------------------------------------------------------
    BATCH_LAW = BATCH_LAW

    def _build_params(self) -> np.ndarray:
        """The parameter row (P_BLOCKS n_arm,) (module docstring)."""
        return np.concatenate([self.kp, self.ki, self.kd, self.inertia_ff, self.integral_limit])

    # --- controller interface (K = 1) ----------------------------------------------------
    def x0(self) -> np.ndarray:
        """Initial integral state, zeros (n_arm,) [rad s]."""
        return np.zeros(self.n_arm)

    def evaluate(
        self, t: float, xc: np.ndarray, arm_state: ArmState, alpha_ref
    ) -> tuple[np.ndarray, np.ndarray]:
        """(xc_dot (n_arm,) [rad], tau_arm (n_arm,) [N m]) of the law at once."""
        ref = self._check(xc, arm_state, alpha_ref)
        XA = np.array(xc, dtype=float).reshape(1, -1)
        ALPHA = np.array(arm_state.alpha, dtype=float).reshape(1, -1)
        ALPHA_DOT = np.array(arm_state.alpha_dot, dtype=float).reshape(1, -1)
        AREF = arm_reference_row(ref).reshape(1, -1)
        TAU, XAD = np.empty_like(XA), np.empty_like(XA)
        BATCH_LAW.evaluate(
            float(t), XA, ALPHA, ALPHA_DOT, AREF, self.params().reshape(1, -1), TAU, XAD, ACTIVE_ONE
        )
        return XAD[0], TAU[0]

    def derivative(self, t: float, xc: np.ndarray, arm_state: ArmState, alpha_ref) -> np.ndarray:
        """xc_dot = alpha_d - alpha (n_arm,) [rad], frozen where |xc| is at its limit
        and the error would push it further."""
        return self.evaluate(t, xc, arm_state, alpha_ref)[0]

    def output(self, t: float, xc: np.ndarray, arm_state: ArmState, alpha_ref) -> np.ndarray:
        """Joint torques tau_arm (n_arm,) [N m] of the PID law (module docstring)."""
        return self.evaluate(t, xc, arm_state, alpha_ref)[1]

    def estimates(self, xc: np.ndarray) -> dict[str, np.ndarray]:
        """No estimates (a PID adapts nothing), for xc (n_arm,) or a history (N, n_arm)."""
        return {}

    def post_step(self, t: float, xc: np.ndarray) -> np.ndarray:
        """Clip the integral state to ``integral_limit``."""
        XA = np.array(xc, dtype=float)
        if XA.shape != (self.n_arm,):
            raise ConfigError(f"arm_pid: xc must have shape ({self.n_arm},), got {XA.shape}")
        XA = XA.reshape(1, -1)
        BATCH_LAW.project(float(t), XA, self.params().reshape(1, -1), ACTIVE_ONE)
        return XA[0]

    # --- helpers ------------------------------------------------------------------
    def _check(self, xc, arm_state: ArmState, alpha_ref):
        n = self.n_arm
        try:
            alpha_d, alpha_d_dot, alpha_d_ddot = (np.asarray(a, dtype=float) for a in alpha_ref)
        except (TypeError, ValueError) as exc:
            raise ConfigError(
                "arm_pid: alpha_ref must be (alpha_d, alpha_d_dot, alpha_d_ddot)"
            ) from exc
        for name, arr in (
            ("xc", np.asarray(xc)),
            ("alpha", np.asarray(arm_state.alpha)),
            ("alpha_dot", np.asarray(arm_state.alpha_dot)),
            ("alpha_d", alpha_d),
            ("alpha_d_dot", alpha_d_dot),
            ("alpha_d_ddot", alpha_d_ddot),
        ):
            if arr.shape != (n,):
                raise ConfigError(f"arm_pid: {name} must have shape ({n},), got {arr.shape}")
        return alpha_d, alpha_d_dot, alpha_d_ddot
