"""The controllers of a batch, behind one interface over K vehicles.

A vehicle law fills, at time t, the command rows ``CMD`` (K, CMD_SIZE) and the
state derivatives ``XCD`` (K, n_xc) from the controller states ``XC``, the measured
state rows ``Y``, the references ``REF`` and (oracles only) the truth ``TR``:

- :class:`KernelLaw`: the controllers are ``controllers.base.KernelController``\\ s of
  one class; their compiled ``batch_law()`` runs once for the whole batch, with the
  per-vehicle parameter rows stacked (K different gain sets); its ``estimates`` takes
  the whole recorded history (N, n_xc) at once;
- :class:`PythonLaw`: any ``controllers.base.Controller`` written in plain Python,
  run vehicle by vehicle through ``output``, ``derivative`` and ``post_step`` on the
  ``VehicleState``/``Reference``/``Truth`` objects of the rows. Slower, and nothing
  else to write.

:func:`vehicle_law` picks the right one. The arm's joint controllers have the same
two forms (:class:`KernelArmLaw` on ``controllers.arm_pid.ArmBatchLaw``,
:class:`PythonArmLaw` for any object with the ``ArmPID`` methods).

A learning environment (``sim.gym``) commands the vehicles itself: :class:`ActionLaw`
writes the command rows from an action array ``ACT`` (the collective thrust and body
torques), alone or added to a base law's commands (a residual on a named controller),
or leaves them to the mixer (rotor thrust commands ``F``: ``rotors``);
:class:`ActionArmLaw` does the same for the joint torques. The base laws are the
classes above, unchanged: there is no second copy of any controller.
"""

from __future__ import annotations

import math

import numpy as np

from controllers.base import KernelController
from uam_pin.jit import njit
from uam_pin.types import (
    CMD_TAU,
    CMD_U,
    ArmState,
    reference_from_row,
    state_from_row,
    truth_from_row,
)

__all__ = ["KernelLaw", "PythonLaw", "vehicle_law", "PythonArmLaw", "KernelArmLaw", "arm_law",
           "ActionLaw", "ActionArmLaw", "ACTION_MODES", "add_action_rows"]
#: How :class:`ActionLaw` makes the commands: the action alone (collective thrust and
#: body torques), a base law's commands plus the action, or rotor thrusts (the mixer).
ACTION_MODES = ("wrench", "residual", "rotor")


def _x0_rows(controllers) -> np.ndarray:
    rows = [np.asarray(c.x0(), dtype=float) for c in controllers]
    sizes = {r.shape for r in rows}
    if len(sizes) != 1:
        raise ValueError(f"controllers of one batch must have one state size, got {sizes}")
    return np.ascontiguousarray(np.stack(rows))


class PythonLaw:
    """Plain ``Controller`` objects, one per vehicle (module docstring).

    Args:
        controllers: K controllers (state feedback).
        lyapunov_method: name of the method giving V (``"lyapunov"``, or e.g.
            ``"lyapunov_inner"`` for IOABSC).
    """

    def __init__(self, controllers, lyapunov_method: str = "lyapunov"):
        self.controllers = list(controllers)
        self.needs_truth = any(getattr(c, "needs_truth", False) for c in self.controllers)
        self._needs = [bool(getattr(c, "needs_truth", False)) for c in self.controllers]
        self.lyapunov_method = lyapunov_method
        self._has_lyapunov = [True] * len(self.controllers)
        self._truths: list = [None] * len(self.controllers)  # alive while cached by id

    def x0(self) -> np.ndarray:
        return _x0_rows(self.controllers)

    def x0_row(self, k: int) -> np.ndarray:
        """Vehicle k's initial controller state."""
        return np.asarray(self.controllers[k].x0(), dtype=float)

    def set_controller(self, k: int, controller) -> None:
        """Vehicle k is flown by ``controller`` from now on (same kind and state size)."""
        if np.shape(controller.x0()) != np.shape(self.controllers[k].x0()):
            raise ValueError("a controller of a running batch keeps its state size")
        self.controllers[k] = controller
        self._needs[k] = bool(getattr(controller, "needs_truth", False))
        self.needs_truth = any(self._needs)
        self._has_lyapunov[k] = True

    def call(self, XC, Y, REF, TR, CMD, XCD, active) -> tuple:
        """(fn, args) with ``fn(t, *args)`` = ``evaluate(t, XC, Y, ...)``: the hot call,
        its arguments bound once."""
        return self.evaluate, (XC, Y, REF, TR, CMD, XCD, active)

    def evaluate(self, t, XC, Y, REF, TR, CMD, XCD, active) -> None:
        for k, c in enumerate(self.controllers):
            if not active[k]:
                continue
            xc = XC[k].copy()
            y, r = state_from_row(Y[k]), reference_from_row(REF[k])
            truth = None
            if self._needs[k]:
                truth = self._truths[k] = truth_from_row(TR[k])
            cmd = c.output(t, xc, y, r, truth)
            XCD[k] = c.derivative(t, xc, y, r, truth)
            CMD[k, CMD_U] = float(cmd.u)
            CMD[k, CMD_TAU : CMD_TAU + 3] = cmd.tau_frd

    def evaluate_force(self, t, XC, Y, REF, F, active) -> None:
        """The force command ``force_command(t, xc, y, r)`` (NED) of inner-outer laws."""
        for k, c in enumerate(self.controllers):
            if active[k]:
                F[k] = c.force_command(t, XC[k].copy(), state_from_row(Y[k]),
                                       reference_from_row(REF[k]))  # fmt: skip

    def derivative(self, t, XC, Y, REF, TR, XCD, active) -> None:
        """Only the state derivatives (force mode)."""
        for k, c in enumerate(self.controllers):
            if active[k]:
                truth = truth_from_row(TR[k]) if self._needs[k] else None
                XCD[k] = c.derivative(t, XC[k].copy(), state_from_row(Y[k]),
                                      reference_from_row(REF[k]), truth)  # fmt: skip

    def project(self, t, XC, active) -> None:
        for k, c in enumerate(self.controllers):
            if active[k]:
                XC[k] = c.post_step(t, XC[k].copy())

    def project_call(self, XC, active) -> tuple:
        """(fn, args) with ``fn(t, *args)`` = ``project(t, XC, active)``, or None."""
        return self.project, (XC, active)

    def lyapunov_call(self, XC, Y, REF, TR, OUT, active) -> tuple:
        """(fn, args) with ``fn(t, *args)`` = ``lyapunov(t, XC, Y, REF, TR, OUT, active)``."""
        return self.lyapunov, (XC, Y, REF, TR, OUT, active)

    def lyapunov(self, t, XC, Y, REF, TR, OUT, active) -> None:
        """OUT[k] = V of vehicle k (NaN where the controller has none)."""
        for k, c in enumerate(self.controllers):
            if not active[k]:
                continue
            OUT[k] = math.nan
            fn = getattr(c, self.lyapunov_method, None)
            if fn is None or not self._has_lyapunov[k]:
                continue
            try:
                OUT[k] = float(fn(t, XC[k].copy(), state_from_row(Y[k]),
                                  reference_from_row(REF[k]), truth_from_row(TR[k])))  # fmt: skip
            except NotImplementedError:
                self._has_lyapunov[k] = False

    def estimates(self, k: int, xc_hist: np.ndarray) -> dict[str, np.ndarray]:
        """Named estimates of vehicle k along its recorded states (N, n_xc)."""
        return _estimates_per_sample(self.controllers[k], xc_hist)


class KernelLaw(PythonLaw):
    """``KernelController``\\ s of one class: their compiled batch law (module docstring).

    ``force_command``, ``estimates`` and Lyapunov functions other than the kernel's go
    through the objects, vehicle by vehicle (they are not in the hot loop).
    """

    def __init__(self, controllers, lyapunov_method: str = "lyapunov"):
        super().__init__(controllers, lyapunov_method)
        keys = {c.batch_key() for c in self.controllers}
        if len(keys) != 1:
            raise ValueError(f"one kernel law per batch, got {sorted(keys)}")
        self.law = self.controllers[0].batch_law()
        self.P = np.ascontiguousarray(np.stack([c.params() for c in self.controllers]))
        #: vehicles whose parameter row changes with time (``params_at``)
        self.varying = [k for k, c in enumerate(self.controllers) if c.time_varying_params]
        self._p_t = math.nan

    def set_controller(self, k: int, controller) -> None:
        """Vehicle k is flown by ``controller`` (same ``batch_key()``): its parameter row
        (gains, options) is rewritten in place, so bound calls stay valid."""
        if not _compiled(controller) or controller.batch_key() != self.controllers[k].batch_key():
            raise ValueError("a kernel law's controller is replaced by one of the same kind")
        super().set_controller(k, controller)
        self.P[k] = controller.params()
        if controller.time_varying_params and k not in self.varying:
            self.varying.append(k)
        elif not controller.time_varying_params and k in self.varying:
            self.varying.remove(k)
        self._p_t = math.nan

    def refresh(self, t: float) -> None:
        """The time-varying parameter rows at t (``KernelController.params_at``)."""
        if self.varying and t != self._p_t:
            for k in self.varying:
                self.P[k] = self.controllers[k].params_at(t)
            self._p_t = t

    def call(self, XC, Y, REF, TR, CMD, XCD, active) -> tuple:
        if self.varying:
            return self.evaluate, (XC, Y, REF, TR, CMD, XCD, active)
        return self.law.evaluate, (XC, Y, REF, TR, self.P, CMD, XCD, active)

    def evaluate(self, t, XC, Y, REF, TR, CMD, XCD, active) -> None:
        self.refresh(t)
        self.law.evaluate(float(t), XC, Y, REF, TR, self.P, CMD, XCD, active)

    def project(self, t, XC, active) -> None:
        if self.law.project is not None:
            self.law.project(float(t), XC, self.P, active)

    def project_call(self, XC, active):
        return None if self.law.project is None else (self.law.project, (XC, self.P, active))

    def lyapunov_call(self, XC, Y, REF, TR, OUT, active) -> tuple:
        kernel = self.law.lyapunov is not None and self.lyapunov_method == "lyapunov"
        if kernel and not self.varying:
            return self.law.lyapunov, (XC, Y, REF, TR, self.P, OUT, active)
        return super().lyapunov_call(XC, Y, REF, TR, OUT, active)

    def lyapunov(self, t, XC, Y, REF, TR, OUT, active) -> None:
        if self.law.lyapunov is not None and self.lyapunov_method == "lyapunov":
            self.refresh(t)
            self.law.lyapunov(float(t), XC, Y, REF, TR, self.P, OUT, active)
        else:
            super().lyapunov(t, XC, Y, REF, TR, OUT, active)

    def estimates(self, k: int, xc_hist: np.ndarray) -> dict[str, np.ndarray]:
        """A kernel controller's ``estimates`` takes the whole history (N, n_xc)."""
        n = xc_hist.shape[0]
        out = self.controllers[k].estimates(np.ascontiguousarray(xc_hist))
        for name, value in out.items():
            if np.shape(value)[:1] != (n,):
                raise ValueError(
                    f"{self.controllers[k].name}.estimates: {name!r} has shape "
                    f"{np.shape(value)} for (N, n_xc) = {xc_hist.shape}; a KernelController's "
                    "estimates must accept a history and keep its leading axis"
                )
        return {name: np.asarray(value, dtype=float) for name, value in out.items()}


def _compiled(c) -> bool:
    """A ``KernelController`` whose law is its batch kernel (``uses_kernels()``: a
    subclass that redefines a K = 1 view, e.g. to change a sign of the law, runs through
    its methods instead)."""
    return isinstance(c, KernelController) and c.uses_kernels()


def vehicle_law(controllers, lyapunov_method: str = "lyapunov"):
    """:class:`KernelLaw` when every controller is a ``KernelController`` of one kind
    whose law is its kernel (:func:`_compiled`), else :class:`PythonLaw`."""
    controllers = list(controllers)
    if all(_compiled(c) for c in controllers):
        if len({c.batch_key() for c in controllers}) == 1:
            return KernelLaw(controllers, lyapunov_method)
    return PythonLaw(controllers, lyapunov_method)


def _estimates_per_sample(controller, xc_hist: np.ndarray) -> dict[str, np.ndarray]:
    """``controller.estimates(xc)`` at every recorded state, stacked as the old recorder
    did (NaN-filled arrays of the first sample's shapes)."""
    n = xc_hist.shape[0]
    out: dict[str, np.ndarray] = {}
    for i in range(n):
        for name, value in controller.estimates(xc_hist[i].copy()).items():
            value = np.asarray(value, float)
            if name not in out:
                out[name] = np.full((n, *value.shape), np.nan)
            out[name][i] = value
    return out


class PythonArmLaw:
    """Arm joint controllers with the ``ArmPID`` interface, vehicle by vehicle.

    ``output(t, xa, ArmState, aref)`` and ``derivative`` with ``aref = (alpha_d,
    alpha_d_dot, alpha_d_ddot)``; ``post_step(t, xa)``. None (no arm controller)
    gives zero torques.
    """

    def __init__(self, controllers, n_arm: int, nq_base: int = 7, nv_base: int = 6):
        self.controllers = list(controllers)
        self.n_arm = int(n_arm)
        self.iq, self.iv = nq_base, nv_base

    def x0_row(self, k: int) -> np.ndarray:
        """Arm k's initial controller state."""
        c = self.controllers[k]
        return np.zeros(0) if c is None else np.asarray(c.x0(), float)

    def x0(self) -> np.ndarray:
        rows = [self.x0_row(k) for k in range(len(self.controllers))]
        if len({r.shape for r in rows}) != 1:
            raise ValueError("arm controllers of one batch must have one state size")
        return np.ascontiguousarray(np.stack(rows))

    def call(self, XA, Q, V, AREF, TARM, XAD, active) -> tuple:
        """(fn, args) with ``fn(t, *args)`` = ``evaluate(t, XA, Q, ...)``."""
        return self.evaluate, (XA, Q, V, AREF, TARM, XAD, active)

    def evaluate(self, t, XA, Q, V, AREF, TARM, XAD, active) -> None:
        n = self.n_arm
        for k, c in enumerate(self.controllers):
            if not active[k]:
                continue
            if c is None or n == 0:
                TARM[k] = 0.0
                XAD[k] = 0.0
                continue
            state = ArmState(alpha=Q[k, self.iq :].copy(), alpha_dot=V[k, self.iv :].copy())
            aref = (AREF[k, 0:n].copy(), AREF[k, n : 2 * n].copy(), AREF[k, 2 * n : 3 * n].copy())
            xa = XA[k].copy()
            TARM[k] = np.asarray(c.output(t, xa, state, aref), float)
            XAD[k] = c.derivative(t, xa, state, aref)

    def project(self, t, XA, active) -> None:
        for k, c in enumerate(self.controllers):
            if active[k] and c is not None and XA.shape[1]:
                XA[k] = c.post_step(t, XA[k].copy())

    def project_call(self, XA, active):
        """(fn, args) with ``fn(t, *args)`` = ``project(t, XA, active)``, or None."""
        return (self.project, (XA, active)) if XA.shape[1] else None


class KernelArmLaw(PythonArmLaw):
    """Arm controllers with a compiled ``batch_law()`` (``controllers.arm_pid.ArmBatchLaw``):
    one call for the whole batch, the joint angles and rates read straight from (Q, V)."""

    def __init__(self, controllers, n_arm: int, nq_base: int = 7, nv_base: int = 6):
        super().__init__(controllers, n_arm, nq_base, nv_base)
        self.law = self.controllers[0].batch_law()
        self.P = np.ascontiguousarray(np.stack([c.params() for c in self.controllers]))
        self._views: dict[int, tuple] = {}

    def _joints(self, Q, V) -> tuple:
        key = (id(Q), id(V))
        views = self._views.get(key)
        if views is None:  # the loop's arrays live as long as the law: views once
            views = self._views[key] = (Q[:, self.iq :], V[:, self.iv :], Q, V)
        return views

    def call(self, XA, Q, V, AREF, TARM, XAD, active) -> tuple:
        alpha, alpha_dot, _, _ = self._joints(Q, V)
        return self.law.evaluate, (XA, alpha, alpha_dot, AREF, self.P, TARM, XAD, active)

    def evaluate(self, t, XA, Q, V, AREF, TARM, XAD, active) -> None:
        alpha, alpha_dot, _, _ = self._joints(Q, V)
        self.law.evaluate(float(t), XA, alpha, alpha_dot, AREF, self.P, TARM, XAD, active)

    def project(self, t, XA, active) -> None:
        if self.law.project is not None:
            self.law.project(float(t), XA, self.P, active)

    def project_call(self, XA, active):
        return None if self.law.project is None else (self.law.project, (XA, self.P, active))


def arm_law(controllers, n_arm: int):
    """:class:`KernelArmLaw` when every arm controller has the same compiled batch law,
    else :class:`PythonArmLaw`."""
    controllers = list(controllers)
    if n_arm and all(c is not None and callable(getattr(c, "batch_law", None))
                     for c in controllers):  # fmt: skip
        if len({(type(c), len(c.params())) for c in controllers}) == 1:
            return KernelArmLaw(controllers, n_arm)
    return PythonArmLaw(controllers, n_arm)


# ------------------------------------------------------------------ action inputs
@njit(cache=True)
def add_action_rows(add, ACT, OUT, active):
    """OUT[k] = ACT[k] (``add`` False) or OUT[k] + ACT[k] (``add``: a residual on what a
    base law wrote) for every active row."""
    for k in range(OUT.shape[0]):
        if active[k]:
            for i in range(OUT.shape[1]):
                OUT[k, i] = OUT[k, i] + ACT[k, i] if add else ACT[k, i]


class _OnBaseLaw:
    """What an action law hands to its base law (none: no state, nothing to project):
    the controllers, the initial state and the projections. Sets ``K`` and ``base``."""

    K: int
    base = None

    @property
    def controllers(self) -> list:
        return self.base.controllers if self.base is not None else [None] * self.K

    def x0(self) -> np.ndarray:
        return self.base.x0() if self.base is not None else np.zeros((self.K, 0))

    def x0_row(self, k: int) -> np.ndarray:
        return self.base.x0_row(k) if self.base is not None else np.zeros(0)

    def project(self, t, X, active) -> None:
        if self.base is not None:
            self.base.project(t, X, active)

    def project_call(self, X, active):
        return None if self.base is None else self.base.project_call(X, active)


class ActionLaw(_OnBaseLaw):
    """Vehicle commands from an action array (module docstring).

    Args:
        K: vehicles.
        mode: one of :data:`ACTION_MODES`: ``"wrench"`` CMD = ACT, ``"residual"``
            CMD = the base law's CMD + ACT (its state, projections, estimates and
            Lyapunov function are the base law's), ``"rotor"``: the commands are the
            rotor thrusts ``F`` (K, n_rot) [N], realized by the mixer
            (``MixerRows.mix_rotors``), which writes CMD = B F.
        base: the base vehicle law (:func:`vehicle_law`), for ``"residual"`` only.
        n_rot: rotors per vehicle (``"rotor"``).

    Attributes:
        ACT: (K, CMD_SIZE) the action [u [N], tau_frd [N m]] (``"wrench"``,
            ``"residual"``); rotors: (K, n_rot) rotor thrust commands, or None.
    """

    def __init__(self, K: int, mode: str, base=None, n_rot: int = 0):
        if mode not in ACTION_MODES:
            raise ValueError(f"action mode {mode!r}: choose one of {ACTION_MODES}")
        if (mode == "residual") != (base is not None):
            raise ValueError("a base law goes with the residual mode, and only with it")
        self.K, self.mode, self.base = int(K), mode, base
        self.ACT = np.zeros((self.K, 4))
        self.rotors = np.zeros((self.K, int(n_rot))) if mode == "rotor" else None
        self.needs_truth = bool(base is not None and base.needs_truth)

    def set_controller(self, k: int, controller) -> None:
        self.base.set_controller(k, controller)

    def call(self, XC, Y, REF, TR, CMD, XCD, active) -> tuple:
        if self.mode == "rotor":
            return _nothing, ()
        if self.base is None:
            return _actions, (self.ACT, CMD, active)
        fn, args = self.base.call(XC, Y, REF, TR, CMD, XCD, active)
        return _residual, (fn, args, self.ACT, CMD, active)

    def lyapunov_call(self, XC, Y, REF, TR, OUT, active) -> tuple:
        """(fn, args) with ``fn(t, *args)`` = :meth:`lyapunov` (the base law's own call)."""
        if self.base is not None:
            return self.base.lyapunov_call(XC, Y, REF, TR, OUT, active)
        return self.lyapunov, (XC, Y, REF, TR, OUT, active)

    def lyapunov(self, t, XC, Y, REF, TR, OUT, active) -> None:
        if self.base is not None:
            self.base.lyapunov(t, XC, Y, REF, TR, OUT, active)
        else:
            OUT[active] = math.nan

    def estimates(self, k: int, xc_hist: np.ndarray) -> dict[str, np.ndarray]:
        return {} if self.base is None else self.base.estimates(k, xc_hist)


class ActionArmLaw(_OnBaseLaw):
    """Arm joint torques from an action array: TARM = ACT (no base law) or the base
    arm law's torques + ACT (a residual on the joint PID).

    Attributes:
        ACT: (K, n_arm) joint torques [N m].
    """

    def __init__(self, K: int, n_arm: int, base=None):
        self.K, self.n_arm, self.base = int(K), int(n_arm), base
        self.ACT = np.zeros((self.K, self.n_arm))

    def call(self, XA, Q, V, AREF, TARM, XAD, active) -> tuple:
        if self.base is None:
            return _actions, (self.ACT, TARM, active)
        fn, args = self.base.call(XA, Q, V, AREF, TARM, XAD, active)
        return _residual, (fn, args, self.ACT, TARM, active)


def _nothing(t) -> None:
    """The rotor mode's vehicle law: the mixer writes the commands."""


def _actions(t, ACT, OUT, active) -> None:
    add_action_rows(False, ACT, OUT, active)


def _residual(t, fn, args, ACT, OUT, active) -> None:
    fn(t, *args)
    add_action_rows(True, ACT, OUT, active)
