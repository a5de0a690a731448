"""How a vehicle's run ended, and the stop flag checked between steps.

``RunStatus`` is the ``status`` of a run folder's summary.json. The stop flag is
module-level so a signal handler (Ctrl-C in ``uam run``) can set it without any
reference to the loop: the loop checks it between steps and marks every vehicle
still running ``interrupted``.
"""

from __future__ import annotations

from enum import StrEnum

__all__ = ["RunStatus", "request_stop", "clear_stop", "stop_requested"]


class RunStatus(StrEnum):
    """The end of a run: it reached its duration, diverged (then frozen), or was stopped."""

    COMPLETED = "completed"
    DIVERGED = "diverged"
    INTERRUPTED = "interrupted"


_stop = False


def request_stop() -> None:
    """Ask every running loop to stop after its current step."""
    global _stop
    _stop = True


def clear_stop() -> None:
    """Reset the flag (a loop does so when it starts)."""
    global _stop
    _stop = False


def stop_requested() -> bool:
    """True once :func:`request_stop` was called (since the last :func:`clear_stop`)."""
    return _stop
