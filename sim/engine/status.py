"""How a vehicle's run ended, and the stop flag the loop polls between steps.

Until the layout of issue 11 lands (``sim.core.status``, ``sim.core.interrupt``),
these are the engine's own, with the same names and behaviour: a signal handler
(SIGINT in ``uam run``) calls ``STOP.request(signum)``; the loop, between two steps,
marks every vehicle still running ``interrupted`` with the reason
``"interrupted by SIGINT at t = ... s"`` and returns what it has. Nothing raises
inside a compiled kernel.
"""

from __future__ import annotations

import signal
from enum import StrEnum

__all__ = ["RunStatus", "StopFlag", "STOP"]


class RunStatus(StrEnum):
    """The end of a run (a ``str``: it compares, formats and serializes as its value).

    - ``completed``: the whole duration was simulated;
    - ``diverged``: the state left its bounds or turned non-finite (frozen there);
    - ``interrupted``: a stop request (SIGINT, SIGTERM) ended it;
    - ``target_lost``: a target line left the camera image (IBVS, Ch. 3).
    """

    COMPLETED = "completed"
    DIVERGED = "diverged"
    INTERRUPTED = "interrupted"
    TARGET_LOST = "target_lost"


class StopFlag:
    """A request to stop, with the signal that asked for it (0: none)."""

    __slots__ = ("signum",)

    def __init__(self) -> None:
        self.signum = 0

    def request(self, signum: int = signal.SIGINT) -> None:
        """Ask the running loop to stop; the first request's signal is kept."""
        if not self.signum:
            self.signum = int(signum)

    def clear(self) -> None:
        """Forget any request (a new run starts)."""
        self.signum = 0

    def describe(self) -> str:
        """``"interrupted by SIGINT"`` (the signal's name), for a run's ``reason``."""
        try:
            name = signal.Signals(self.signum).name
        except ValueError:
            name = f"signal {self.signum}"
        return f"interrupted by {name}"

    def __bool__(self) -> bool:
        return self.signum != 0


#: The one flag of this process.
STOP = StopFlag()
