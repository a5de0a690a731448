"""The base classes of the controllers (DESIGN.md § Controllers).

A controller is a dynamical system with internal state ``xc`` (adaptive
estimates, observers, filters). The simulator owns ``xc`` and integrates
``derivative`` either inside the plant's RK4 (continuous) or at the control rate
(sampled, zero-order hold on ``output``).

Two families, by what they measure:

- :class:`Controller`: state feedback (Ch. 4-5, the geometric baseline). It sees a
  ``VehicleState`` and a ``Reference`` and returns a ``Command``. Every
  state-feedback scenario can fly any of them.
- :class:`ImageFeatureController`: image-based visual servoing (Ch. 3). It sees
  image features and a sampled attitude, not the vehicle state, so it flies only
  the scenarios that have a camera.

Every law of the project is written once, as a compiled batch kernel over K
vehicles (DESIGN.md § Batch-first). A law's module exposes its kernels the same way
everywhere: a module constant ``BATCH_LAW``, a named tuple of the kernels that the
engine calls, of one of three contracts defined here:

- :class:`BatchLaw` (state feedback: ``evaluate``, ``project``, ``lyapunov``),
- :class:`ImageFeatureBatchLaw` (image features: ``evaluate``),
- :class:`ArmBatchLaw` (the arm's joint law: ``evaluate``, ``project``),

and a parameter row per vehicle (``params()``, built once, read-only) whose columns
are the module's ``P_*`` constants (``P_SIZE`` columns; the arm law's row is
``P_BLOCKS`` blocks of one column per joint). :class:`KernelController` is the
readable single-vehicle view of a state-feedback law: its ``output``, ``derivative``,
``post_step`` and ``lyapunov`` call the same kernels with K = 1. A user's own law can
instead subclass :class:`Controller` directly and implement ``output`` (and
``derivative``) in plain Python; the engine then runs it vehicle by vehicle.
"""

from __future__ import annotations

import abc
from collections.abc import Callable
from typing import ClassVar, NamedTuple

import numpy as np

from uam_pin.errors import InputError
from uam_pin.types import (
    CMD_SIZE,
    REF_SIZE,
    STATE_SIZE,
    TRUTH_SIZE,
    Command,
    Reference,
    Truth,
    VehicleState,
    command_from_row,
    reference_row,
    state_row,
    truth_row,
)

__all__ = [
    "Controller",
    "ImageFeatureController",
    "KernelController",
    "BatchLaw",
    "ImageFeatureBatchLaw",
    "ArmBatchLaw",
    "KernelView",
    "ACTIVE_ONE",
]


class _DynamicalController:
    """What both families share: a name, an internal state and its hooks."""

    name: str = "base"

    def x0(self) -> np.ndarray:
        """Initial internal state, shape (n_xc,). Empty for static laws."""
        return np.zeros(0)

    def estimates(self, xc: np.ndarray) -> dict[str, np.ndarray]:
        """Named estimates for logging (e.g. ``a_hat``, ``J_hat``, ``d_f_hat``)."""
        return {}

    def post_step(self, t: float, xc: np.ndarray) -> np.ndarray:
        """Hook after an integration step (projection of estimates). Returns xc."""
        return xc


class Controller(_DynamicalController, abc.ABC):
    """State feedback: ``xc_dot = f(t, xc, y, r)``, ``cmd = h(t, xc, y, r)``.

    Subclasses set ``name`` and implement ``output``; they override ``x0``,
    ``derivative`` and, where they have them, ``estimates`` and ``lyapunov``.
    ``needs_truth`` is True only for oracle designs (AKBSC), which read ``truth``;
    all others must ignore it.
    """

    needs_truth: bool = False

    def derivative(
        self,
        t: float,
        xc: np.ndarray,
        y: VehicleState,
        r: Reference,
        truth: Truth | None = None,
    ) -> np.ndarray:
        """Time derivative of the internal state, shape (n_xc,)."""
        return np.zeros_like(xc)

    @abc.abstractmethod
    def output(
        self,
        t: float,
        xc: np.ndarray,
        y: VehicleState,
        r: Reference,
        truth: Truth | None = None,
    ) -> Command:
        """The command for the current state and reference."""

    def lyapunov(
        self, t: float, xc: np.ndarray, y: VehicleState, r: Reference, truth: Truth
    ) -> float:
        """The Lyapunov function the thesis proves non-increasing, if any."""
        raise NotImplementedError(f"controller {self.name!r} has no Lyapunov function")


class BatchLaw(NamedTuple):
    """The compiled kernels of one state-feedback law, over K vehicles in lockstep.

    Arrays are float64 with a leading batch axis K (C-contiguous rows): ``XC``
    (K, n_xc) controller states, ``Y`` (K, STATE_SIZE) measured states, ``REF``
    (K, REF_SIZE) references, ``TR`` (K, TRUTH_SIZE) ground truth (read only by
    oracle laws), ``P`` (K, n_p) per-vehicle parameters (gains, options; see the
    law's ``params``), ``active`` (K,) bool (False: frozen, skip the vehicle). The
    column layouts are in ``uam_pin.types``. ``t`` [s] is shared by the batch.

    Attributes:
        evaluate: ``evaluate(t, XC, Y, REF, TR, P, CMD, XCD, active)`` writes the
            command rows ``CMD`` (K, CMD_SIZE) and the state derivatives ``XCD``
            (K, n_xc) in one pass (output and derivative share their terms).
        project: ``project(t, XC, P, active)`` or None: the projection of the
            estimates after an integration step, in place (``post_step``).
        lyapunov: ``lyapunov(t, XC, Y, REF, TR, P, V, active)`` or None: writes the
            Lyapunov function the thesis proves non-increasing into ``V`` (K,).
    """

    evaluate: Callable
    project: Callable | None = None
    lyapunov: Callable | None = None


class ImageFeatureBatchLaw(NamedTuple):
    """The compiled kernels of an image-feature law over K vehicles in lockstep.

    The rows are the law's own layouts (its module's measurement, reference and command
    columns, e.g. ``IBVS_MEAS_*``), float64 with a leading batch axis K; ``P`` (K, n_p)
    per-vehicle parameters, ``active`` (K,) bool as in :class:`BatchLaw`.

    Attributes:
        evaluate: ``evaluate(t, XC, Y, REF, P, CMD, XCD, active)`` writes the command
            rows ``CMD`` and the state derivatives ``XCD`` of every active vehicle
            (inactive rows untouched).
    """

    evaluate: Callable


class ArmBatchLaw(NamedTuple):
    """The compiled kernels of an arm joint law over K arms in lockstep.

    ``XA`` (K, n) joint-law states, ``ALPHA``, ``ALPHA_DOT`` (K, n) joint angles [rad]
    and rates [rad/s], ``AREF`` (K, 3 n) reference rows (the law module's ``ARM_REF_*``
    blocks), ``P`` (K, n_p) parameter rows, ``active`` (K,) bool as in :class:`BatchLaw`.

    Attributes:
        evaluate: ``evaluate(t, XA, ALPHA, ALPHA_DOT, AREF, P, TAU, XAD, active)`` writes
            the joint torques ``TAU`` (K, n) [N m] and the state derivatives ``XAD``
            (K, n) of every active arm (inactive rows untouched).
        project: ``project(t, XA, P, active)`` or None: the projection of the states
            after an integration step, in place (``post_step``).
    """

    evaluate: Callable
    project: Callable | None = None


#: The ``active`` mask of a single-vehicle (K = 1) call of a batch kernel; read only.
ACTIVE_ONE = np.ones(1, dtype=np.bool_)


class KernelView(abc.ABC):
    """What every object view of a compiled law has (state feedback, image features, arm).

    ``BATCH_LAW``, the law module's kernels (``batch_law()`` returns it), and one
    parameter row per instance, ``params()``, built once by ``_build_params()`` and
    read-only: instances are read-only after construction, build a new one to change a
    gain. :class:`KernelController` (state feedback), ``controllers.ibvs.IbvsController``
    and ``controllers.arm_pid.ArmPID`` are such views.
    """

    #: The law's kernels: the module constant ``BATCH_LAW`` of the law's module.
    BATCH_LAW: ClassVar[BatchLaw | ImageFeatureBatchLaw | ArmBatchLaw | None] = None

    def batch_law(self):
        """The law's kernels (``BATCH_LAW``, the same object for every instance)."""
        if self.BATCH_LAW is None:
            raise TypeError(f"{type(self).__name__} sets no BATCH_LAW (its module's kernels)")
        return self.BATCH_LAW

    @abc.abstractmethod
    def _build_params(self) -> np.ndarray:
        """This instance's parameter row (n_p,): gains and options, as the kernels read
        them (booleans as 0.0 / 1.0, a bound that is off as inf)."""

    def params(self) -> np.ndarray:
        """This instance's parameter row (n_p,) float64, read-only (built once); its
        columns are the law module's ``P_*`` constants."""
        row = self.__dict__.get("_params_row")
        if row is None:
            row = np.array(self._build_params(), dtype=float)
            row.flags.writeable = False
            self._params_row = row
        return row


#: The K = 1 views of a KernelController. A subclass that overrides one of them in Python
#: is not what its kernels compute, so ``uses_kernels()`` is False for it.
_KERNEL_VIEWS = ("evaluate", "output", "derivative", "post_step", "lyapunov")


class _Rows:
    """One vehicle's batch rows (K = 1), allocated once per controller and reused."""

    def __init__(self, n_xc: int, n_p: int):
        self.XC, self.XCD = np.empty((1, n_xc)), np.empty((1, n_xc))
        self.Y, self.REF = np.empty((1, STATE_SIZE)), np.empty((1, REF_SIZE))
        self.TR, self.P = np.empty((1, TRUTH_SIZE)), np.empty((1, n_p))
        self.CMD, self.V = np.empty((1, CMD_SIZE)), np.empty(1)


class KernelController(KernelView, Controller):
    """A state-feedback law whose one implementation is a :class:`BatchLaw`.

    Subclasses set ``BATCH_LAW`` (their module's constant) and provide
    ``_build_params()`` (their per-vehicle parameter row, :class:`KernelView`) and
    ``x0()``; ``evaluate``, ``output``, ``derivative``, ``post_step`` and ``lyapunov``
    below are the K = 1 view of those kernels, so the engine and this object can never
    disagree.

    **How the engine runs an instance** (DESIGN.md § Batch-first). Instances with equal
    ``batch_key()`` share one batch:

    - ``uses_kernels()`` is True for every law of the project: the engine stacks the
      ``params()`` rows into the batch's ``P`` and calls ``BATCH_LAW``'s kernels.
      It is False when a subclass overrides one of the K = 1 views in Python (tests do,
      e.g. ``PrintedOuterLaws`` flips the sign of the printed eq. 4.14 on top of
      ``derivative``): the kernels would skip that code, so such an instance must run
      through its object view, vehicle by vehicle, like a plain :class:`Controller`.
    - ``time_varying_params`` is False for almost every law: ``P`` is built once. A
      class (or instance) sets it True when some columns of its row are functions of
      time (IOABSC with an analytic ``attitude_reference``): the engine then writes
      ``params_at(t)`` into that vehicle's row of ``P`` before every kernel call, as
      the K = 1 views here do.
    - ``needs_truth`` (oracles): the engine fills the truth rows ``TR``.
    """

    #: True where ``params_at(t)`` differs from ``params()`` (see the class docstring).
    time_varying_params: bool = False

    def params_at(self, t: float) -> np.ndarray:
        """The parameter row at time t [s]: ``params()``, unless the class has
        ``time_varying_params`` and writes functions of t into some columns."""
        return self.params()

    def batch_key(self) -> tuple:
        """Instances with equal keys can share one batch (same kernels and sizes)."""
        return (type(self).__name__, len(self.x0()), len(self.params()))

    def uses_kernels(self) -> bool:
        """True unless the class overrides a K = 1 view in Python (class docstring)."""
        cls = type(self)
        return all(getattr(cls, name) is getattr(KernelController, name) for name in _KERNEL_VIEWS)

    def _check_truth(self, truth) -> None:
        """A law that reads the truth (``needs_truth``) refuses to run without it."""
        if truth is None:
            raise InputError(
                f"{self.name} reads the truth channel (needs_truth = True): pass a Truth "
                "(m, J, d_f, d_tau), as the simulator does"
            )

    def _rows(self, t, xc, y, r, truth) -> _Rows:
        """The K = 1 batch rows of (t, xc, y, r, truth), written into this controller's
        own buffers (reused by the next call: a caller copies what it keeps)."""
        rows = self._k1()
        if self.needs_truth:
            self._check_truth(truth)
        xc = np.asarray(xc, dtype=float)
        if xc.shape != rows.XC.shape[1:]:
            raise InputError(
                f"{self.name}: xc must have shape ({rows.XC.shape[1]},), got {xc.shape}")
        rows.XC[0] = xc
        state_row(y, rows.Y[0])
        reference_row(r, rows.REF[0])
        truth_row(truth, rows.TR[0])
        rows.P[0] = self.params_at(float(t)) if self.time_varying_params else self.params()
        return rows

    def _k1(self) -> _Rows:
        rows = self.__dict__.get("_k1_rows")
        if rows is None:
            rows = self._k1_rows = _Rows(len(self.x0()), len(self.params()))
        return rows

    def evaluate(self, t, xc, y, r, truth=None) -> tuple[np.ndarray, Command]:
        """(xc_dot (n_xc,), Command) of the law at one vehicle (K = 1)."""
        k1 = self._rows(t, xc, y, r, truth)
        self.batch_law().evaluate(float(t), k1.XC, k1.Y, k1.REF, k1.TR, k1.P, k1.CMD, k1.XCD,
                                  ACTIVE_ONE)
        return k1.XCD[0].copy(), command_from_row(k1.CMD[0])

    def output(self, t, xc, y, r, truth=None) -> Command:
        return self.evaluate(t, xc, y, r, truth)[1]

    def derivative(self, t, xc, y, r, truth=None) -> np.ndarray:
        return self.evaluate(t, xc, y, r, truth)[0]

    def post_step(self, t: float, xc: np.ndarray) -> np.ndarray:
        project = self.batch_law().project
        if project is None:
            return xc
        P = self._k1().P
        P[0] = self.params_at(float(t)) if self.time_varying_params else self.params()
        XC = np.array(xc, dtype=float).reshape(1, -1)
        project(float(t), XC, P, ACTIVE_ONE)
        return XC[0]

    def lyapunov(self, t, xc, y, r, truth) -> float:
        kernel = self.batch_law().lyapunov
        if kernel is None:
            return super().lyapunov(t, xc, y, r, truth)
        k1 = self._rows(t, xc, y, r, truth)
        kernel(float(t), k1.XC, k1.Y, k1.REF, k1.TR, k1.P, k1.V, ACTIVE_ONE)
        return float(k1.V[0])


class ImageFeatureController(_DynamicalController, abc.ABC):
    """Image-based visual servoing: the measurement is image features, not the state.

    ``evaluate(t, xc, y, r) -> (xc_dot, command)`` with ``y`` the controller's own
    measurement type (features, sampled attitude and rates) and ``r`` its own
    reference (e.g. the user's pitch); ``derivative`` and ``output`` are its halves.
    """

    @abc.abstractmethod
    def evaluate(self, t: float, xc: np.ndarray, y, r) -> tuple[np.ndarray, object]:
        """State derivative and command at once."""

    def derivative(self, t: float, xc: np.ndarray, y, r) -> np.ndarray:
        """Time derivative of the internal state, shape (n_xc,)."""
        return self.evaluate(t, xc, y, r)[0]

    def output(self, t: float, xc: np.ndarray, y, r):
        """The command for the current measurement and reference."""
        return self.evaluate(t, xc, y, r)[1]
