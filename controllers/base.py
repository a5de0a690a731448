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
vehicles (DESIGN.md § Batch-first). :class:`KernelController` is the readable
single-vehicle view of such a law: its ``output``, ``derivative``, ``post_step``
and ``lyapunov`` call the same kernels with K = 1. A user's own law can instead
subclass :class:`Controller` directly and implement ``output`` (and
``derivative``) in plain Python; the engine then runs it vehicle by vehicle.
"""

from __future__ import annotations

import abc
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from uam_pin.types import (
    CMD_SIZE,
    Command,
    Reference,
    Truth,
    VehicleState,
    command_from_row,
    reference_row,
    state_row,
    truth_row,
)

__all__ = ["Controller", "ImageFeatureController", "KernelController", "BatchLaw"]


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


_ACTIVE_ONE = np.ones(1, dtype=np.bool_)


class KernelController(Controller):
    """A state-feedback law whose one implementation is a :class:`BatchLaw`.

    Subclasses provide ``batch_law()`` (module-level compiled kernels), ``params()``
    (their per-vehicle parameter row) and ``x0()``; ``output``, ``derivative``,
    ``post_step`` and ``lyapunov`` below are the K = 1 view of those kernels, so
    the engine and this object can never disagree.
    """

    @abc.abstractmethod
    def batch_law(self) -> BatchLaw:
        """The law's kernels (the same object for every instance of the class)."""

    @abc.abstractmethod
    def params(self) -> np.ndarray:
        """This instance's parameter row (n_p,) float64: gains and options, as the
        kernels read them (booleans as 0.0 / 1.0)."""

    def params_vary(self) -> bool:
        """True if the parameter row changes with time (see :meth:`params_at`)."""
        return False

    def params_at(self, t: float) -> np.ndarray:
        """The parameter row at time t [s]: ``params()`` unless the law has
        time-varying parameters (``params_vary()``), which a batch engine then
        refreshes before every evaluation."""
        return self.params()

    def batch_key(self) -> tuple:
        """Instances with equal keys can share one batch (same kernels and sizes)."""
        return (type(self).__name__, len(self.x0()), len(self.params()))

    def _rows(self, xc, y, r, truth):
        xc = np.ascontiguousarray(xc, dtype=float).reshape(1, -1)
        Y = state_row(y).reshape(1, -1)
        REF = reference_row(r).reshape(1, -1)
        TR = truth_row(truth).reshape(1, -1)
        return xc, Y, REF, TR, self.params().reshape(1, -1)

    def evaluate(self, t, xc, y, r, truth=None) -> tuple[np.ndarray, Command]:
        """(xc_dot (n_xc,), Command) of the law at one vehicle (K = 1)."""
        XC, Y, REF, TR, P = self._rows(xc, y, r, truth)
        CMD = np.empty((1, CMD_SIZE))
        XCD = np.empty_like(XC)
        self.batch_law().evaluate(float(t), XC, Y, REF, TR, P, CMD, XCD, _ACTIVE_ONE)
        return XCD[0], command_from_row(CMD[0])

    def output(self, t, xc, y, r, truth=None) -> Command:
        return self.evaluate(t, xc, y, r, truth)[1]

    def derivative(self, t, xc, y, r, truth=None) -> np.ndarray:
        return self.evaluate(t, xc, y, r, truth)[0]

    def post_step(self, t: float, xc: np.ndarray) -> np.ndarray:
        project = self.batch_law().project
        if project is None:
            return xc
        XC = np.array(xc, dtype=float).reshape(1, -1)
        project(float(t), XC, self.params().reshape(1, -1), _ACTIVE_ONE)
        return XC[0]

    def lyapunov(self, t, xc, y, r, truth) -> float:
        kernel = self.batch_law().lyapunov
        if kernel is None:
            return super().lyapunov(t, xc, y, r, truth)
        XC, Y, REF, TR, P = self._rows(xc, y, r, truth)
        V = np.empty(1)
        kernel(float(t), XC, Y, REF, TR, P, V, _ACTIVE_ONE)
        return float(V[0])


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
