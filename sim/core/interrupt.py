"""The stop flag that every run loop polls between steps.

A loop never raises on a signal (a ``KeyboardInterrupt`` raised while a numba
kernel runs surfaces as a ``SystemError``). Instead ``sim.app.signals`` turns
SIGINT and SIGTERM into :meth:`StopFlag.request`, and the loop, between two steps,
sees ``STOP.signum`` set, ends the run as ``RunStatus.INTERRUPTED`` and returns
what it has. This module installs no handler.
"""

from __future__ import annotations

import signal

__all__ = ["StopFlag", "STOP"]


class StopFlag:
    """A request to stop, with the signal that asked for it (0: none).

    Attributes:
        signum: the signal number of the first request, 0 while none is pending.
    """

    __slots__ = ("signum",)

    def __init__(self) -> None:
        self.signum = 0

    def request(self, signum: int) -> None:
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


#: The one flag of this process (signal handlers run in the main thread).
STOP = StopFlag()
