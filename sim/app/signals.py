"""The one signal behaviour of a run: SIGINT and SIGTERM become a stop request.

:func:`stop_on_signals` is installed by ``sim.app.run.execute`` for the duration of
a run. Its handler only sets the stop flag (``sim.core.interrupt.STOP``), which the
loops poll between steps, so nothing raises inside a compiled kernel; the run ends
``interrupted`` with a valid folder and ``uam`` exits with 128 + the signal number
(130 for SIGINT, 143 for SIGTERM). The previous handlers come back afterwards.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

from sim.core.interrupt import STOP, StopFlag

__all__ = ["STOP_SIGNALS", "stop_on_signals"]

#: The signals that stop a run.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _request_stop(signum, _frame) -> None:
    STOP.request(signum)


@contextmanager
def stop_on_signals() -> Iterator[StopFlag]:
    """Turn SIGINT and SIGTERM into ``STOP.request`` inside the ``with`` block.

    Yields the (cleared) flag. Outside the main thread (a Dask worker's task) no
    handler can be installed; the flag is still cleared and polled, and the
    signals keep their process-wide behaviour.
    """
    STOP.clear()
    if threading.current_thread() is not threading.main_thread():
        yield STOP
        return
    previous = {sig: signal.getsignal(sig) for sig in STOP_SIGNALS}
    for sig in STOP_SIGNALS:
        signal.signal(sig, _request_stop)
    try:
        yield STOP
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, signal.SIG_DFL if handler is None else handler)
