"""The uam command line, a thin parser over the library (entry point ``sim.cli:main``).

This module stays light (the standard library only): it is what the ``uam`` script
imports first, so that a Ctrl-C or a SIGTERM while the commands and their libraries
import ends in one line, not a traceback.
"""

from __future__ import annotations

import signal
import sys
import threading

__all__ = ["main", "Terminated"]


class Terminated(BaseException):
    """Raised by ``uam``'s SIGTERM handler outside a run (a run stops on its own flag)."""


def _terminate(signum, _frame) -> None:
    raise Terminated(signum)


def main(argv: list[str] | None = None) -> int:
    """Run ``uam`` (``sim.cli.uam.main``); returns the exit code.

    Outside a run (whose pipeline turns SIGINT and SIGTERM into a stop request,
    ``sim.app.signals``), Ctrl-C prints ``uam: interrupted`` and returns 130, and
    SIGTERM prints ``uam: terminated`` and returns 143, as a shell reports them;
    ``finally`` blocks run on the way, so child processes (a meshcat server, a
    sweep's workers) are stopped.
    """
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminate) if main_thread else None
    try:
        from sim.cli.uam import main as uam_main

        return uam_main(argv)
    except KeyboardInterrupt:
        print("uam: interrupted", file=sys.stderr)
        return 128 + signal.SIGINT
    except Terminated:
        print("uam: terminated", file=sys.stderr)
        return 128 + signal.SIGTERM
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)
