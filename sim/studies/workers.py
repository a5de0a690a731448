"""Local worker processes of the studies (sweep, compare) that end with their driver.

:func:`local_pool` makes a ``ProcessPoolExecutor`` whose workers, at start
(:func:`worker_start`):

- report their pid on a queue, so that the driver can signal them
  (:func:`signal_workers`): the pool has no public list of its processes;
- ignore SIGINT while idle: a terminal's Ctrl-C reaches the whole process group,
  and the driver decides what stops. A running case handles it as every run does
  (``sim.app.signals``): it ends ``interrupted`` with a valid folder;
- watch the driver (:func:`watch_driver`) and end once it is gone, so that no
  worker outlives a driver killed by SIGKILL (a forkserver and its workers were
  left behind before).

A driver that is asked to stop (its stop flag, ``sim.app.signals``) cancels the
queued cases, sends SIGINT to the workers and collects the running cases within
:data:`STOP_GRACE_S`, then SIGTERM to any still running.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import threading
import time
from concurrent.futures import ProcessPoolExecutor

__all__ = ["STOP_GRACE_S", "local_pool", "worker_start", "watch_driver", "signal_workers"]

#: How long an interrupted study waits for its running cases to end [s].
STOP_GRACE_S = 60.0


def local_pool(workers: int, preload=(), method: str | None = None):
    """``(pool, pids)``: a pool of ``workers`` processes and the queue of their pids.

    Args:
        workers: number of processes.
        preload: modules the forkserver imports once (ignored for other methods).
        method: start method; default ``forkserver`` where there is one, else ``spawn``.
    """
    if method is None:
        method = "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"
    ctx = mp.get_context(method)
    if method == "forkserver" and preload:
        # Workers fork from a server that imported the simulator once (~2.5 s saved each).
        ctx.set_forkserver_preload(list(preload))
    pids = ctx.SimpleQueue()
    pool = ProcessPoolExecutor(
        max_workers=workers,
        mp_context=ctx,
        initializer=worker_start,
        initargs=(pids, os.getpid()),
    )
    return pool, pids


def worker_start(pids, driver_pid: int) -> None:
    """Initializer of a local worker (module docstring)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    pids.put(os.getpid())
    threading.Thread(target=watch_driver, args=(driver_pid,), daemon=True).start()


def watch_driver(driver_pid: int, period_s: float = 1.0, grace_s: float = 5.0) -> None:
    """Once the driver is gone: SIGTERM to this worker (a running case ends
    ``interrupted``, an idle worker ends), then, if it is still there after ``grace_s``
    (a worker that finished its case waits on a queue nobody writes to), exit."""
    while True:
        time.sleep(period_s)
        try:
            os.kill(driver_pid, 0)
        except ProcessLookupError:
            break
        except PermissionError:
            pass  # alive, another user's (a reused pid would be too: harmless)
    os.kill(os.getpid(), signal.SIGTERM)
    time.sleep(grace_s)
    os._exit(128 + signal.SIGTERM)


def signal_workers(pids, signum: int) -> None:
    """Send ``signum`` to every worker that has reported its pid."""
    known = []
    while not pids.empty():
        known.append(pids.get())
    for pid in known:
        try:
            os.kill(pid, signum)
        except ProcessLookupError:
            pass
    for pid in known:  # keep them for a second signal
        pids.put(pid)
