"""THE loop: K vehicles stepped in lockstep, one time grid, one status each.

``run_loop(system, timing)`` is the only time-stepping loop of the project. A
*system* is a plant with its controllers, actuators and recorder for K vehicles
(``sim.plants.uam.UamClosedLoop`` on the Pinocchio multibody plant,
``sim.plants.rigid.RigidClosedLoop`` on the rigid body of the proofs); the loop
decides *when* things happen, the system *how*:

    for k in 0..n_steps:                          t = k dt
        system.events(k, t)                       payload grasp / release
        control step (k % ctrl_every == 0, or every step in continuous mode):
            system.control(t, update = k < n_steps)
        record step (k % out_every == 0): system.record(t)
        k == n_steps: done
        a stop request (``STOP``, set by a signal handler): every running vehicle ->
        interrupted
        codes = system.step(k, t)                 RK4 or semi-implicit Euler
        a vehicle with a code != 0 is diverged: frozen (active = False), its time
        and reason kept; the others go on (codes is None: none diverged)
        system.after_step(k, t)

and at the end ``system.final_codes()`` on the last state. ``system.active`` (K,)
bool is the one mask every kernel reads. Sampled controllers (zero-order hold at
``control_dt``, states stepped by forward Euler at that rate) and continuous ones
(states inside the RK4) differ only inside ``system.control`` and ``system.step``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from sim.core.interrupt import STOP
from sim.core.status import RunStatus

__all__ = ["Timing", "LoopOutcome", "run_loop"]


@dataclass(frozen=True)
class Timing:
    """The time grid of a batch: physics step, control and recording periods (in steps)."""

    dt: float
    n_steps: int
    ctrl_every: int = 1
    out_every: int = 1

    @property
    def n_out(self) -> int:
        """Recorded samples of a vehicle that runs to the end."""
        return self.n_steps // self.out_every + 1


@dataclass
class LoopOutcome:
    """How each vehicle's run ended."""

    status: list[RunStatus]
    reason: list[str]
    t_end: np.ndarray
    steps: np.ndarray
    wall_time_s: float
    events: list[list[dict]] = field(default_factory=list)


def run_loop(system, timing: Timing, *, progress=None, live=None) -> LoopOutcome:
    """Step ``system`` over ``timing`` (module docstring).

    Args:
        progress: optional callable(fraction_done), called about 100 times.
        live: optional callable(t, q, extras) with vehicle 0's configuration, at the
            recording rate.
    """
    K = system.K
    active = system.active
    status = [RunStatus.COMPLETED] * K
    reason = [""] * K
    t_end = np.zeros(K)
    steps = np.zeros(K, dtype=np.int64)
    dt, n = timing.dt, timing.n_steps
    ce, oe = timing.ctrl_every, timing.out_every
    continuous = system.continuous
    report_every = max(1, n // 100)
    events = system.events if getattr(system, "has_events", True) else None
    started = time.perf_counter()
    k, t = 0, 0.0
    stop_reason = ""

    def freeze(codes, when: float, at_step: int) -> None:
        for j in np.flatnonzero(codes).tolist():
            if active[j]:
                active[j] = False
                status[j] = RunStatus.DIVERGED
                reason[j] = f"{system.reason(j, int(codes[j]))} at t = {when:.3f} s"
                t_end[j], steps[j] = when, at_step

    try:
        for k in range(n + 1):
            t = k * dt
            if events is not None:
                events(k, t)
            if continuous or k % ce == 0:
                system.control(t, k < n)
            if k % oe == 0:
                system.record(t)
                if live is not None:
                    live(t, system.Q[0], system.live_extras())
            if k == n:
                break
            if progress is not None and k % report_every == 0:
                progress(k / n)
            if STOP.signum:  # a signal asked to stop: end between two steps
                stop_reason = STOP.describe()
                break
            codes = system.step(k, t)
            if codes is not None:  # some vehicle diverged
                freeze(codes, t, k)
                if not active.any():
                    break
            system.after_step(k, t)
    except KeyboardInterrupt:  # no handler installed: Ctrl-C outside a kernel
        stop_reason = "interrupted by SIGINT"
    if stop_reason:
        for j in range(K):
            if active[j]:
                active[j] = False
                status[j] = RunStatus.INTERRUPTED
                reason[j] = f"{stop_reason} at t = {t:.3f} s"
                t_end[j], steps[j] = t, k
    wall = time.perf_counter() - started
    freeze(system.final_codes(), t, k)
    for j in range(K):
        if active[j]:
            t_end[j], steps[j] = t, k
    return LoopOutcome(status, reason, t_end, steps, wall, system.events_log())
