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
"""

from __future__ import annotations

import abc

import numpy as np

from uam_pin.types import Command, Reference, Truth, VehicleState

__all__ = ["Controller", "ImageFeatureController"]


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
