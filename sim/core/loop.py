"""THE loop: K vehicles stepped in lockstep, one time grid, one status each.

``run_loop(system, timing)`` is the only time-stepping loop of the project. A
*system* is a plant with its controllers, actuators and recorder for K vehicles
(``sim.plants.uam.UamClosedLoop`` on the Pinocchio multibody plant,
``sim.plants.ibvs.IbvsClosedLoop`` for the IBVS vehicle with its camera,
``sim.plants.rigid.RigidClosedLoop`` on the rigid body of the proofs); the loop
decides *when* things happen, the system *how*:

    for k in 0..n_steps:                          t = k dt
        system.events(k, t)                       payload grasp / release
        control step (k % ctrl_every == 0, or every step in continuous mode):
            codes = system.control(t, update = k < n_steps)
            a vehicle with a code != 0 ends here (a sensor lost its target: the IBVS
            camera); codes is None: none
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
A frozen vehicle's status is ``system.status_of(code)`` when the system has it
(``RunStatus.DIVERGED`` otherwise), its reason ``system.reason(j, code)``.

The body above is written once, in :class:`Stepper`: ``run_loop`` advances it over the
whole grid, a learning environment (``sim.gym``) n steps at a time with its inputs
set in between (``Stepper.advance(n)``), restarting vehicles whose episode ended.
``timing.out_every = 0`` records nothing.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from sim.core.interrupt import STOP
from sim.core.status import RunStatus

__all__ = ["Timing", "LoopOutcome", "Stepper", "run_loop"]


@dataclass(frozen=True)
class Timing:
    """The time grid of a batch: physics step, control and recording periods (in steps)."""

    dt: float
    n_steps: int
    ctrl_every: int = 1
    out_every: int = 1

    @property
    def n_out(self) -> int:
        """Recorded samples of a vehicle that runs to the end (0: nothing recorded)."""
        return self.n_steps // self.out_every + 1 if self.out_every else 0


@dataclass
class LoopOutcome:
    """How each vehicle's run ended."""

    status: list[RunStatus]
    reason: list[str]
    t_end: np.ndarray
    steps: np.ndarray
    wall_time_s: float
    events: list[list[dict]] = field(default_factory=list)


class Stepper:
    """The one loop, resumable: :meth:`advance` runs its body for n steps at a time.

    ``run_loop`` is ``Stepper(system, timing).advance()`` then :meth:`finish`; a learning
    environment (``sim.gym``) calls ``advance(substeps)`` once per env-step, with its
    inputs set in between, and :meth:`check` / :meth:`restart` for the vehicles that end
    or start an episode. Each step k is the body of the module docstring; ``advance``
    stops *before* step ``k + n``'s events and control, so the inputs set before the next
    call are those of that control step.

    Attributes:
        k: the next step; t = k dt.
        status, reason, t_end, steps: how each vehicle's run ended so far.
    """

    def __init__(self, system, timing: Timing, *, progress=None, live=None):
        self.system, self.timing = system, timing
        self.progress, self.live = progress, live
        K = system.K
        self.active = system.active
        self.status = [RunStatus.COMPLETED] * K
        self.reason = [""] * K
        self.t_end = np.zeros(K)
        self.steps = np.zeros(K, dtype=np.int64)
        self.k, self.t = 0, 0.0
        self.stop_reason = ""
        self.wall_time_s = 0.0
        self._events = system.events if getattr(system, "has_events", True) else None
        self._status_of = getattr(system, "status_of", None)
        self._report_every = max(1, timing.n_steps // 100)

    @property
    def done(self) -> bool:
        """The run is over: the last step was reached, a stop was asked or no vehicle runs."""
        return self.k > self.timing.n_steps or bool(self.stop_reason) or not self.active.any()

    def freeze(self, codes, when: float, at_step: int) -> None:
        """Vehicles with a code != 0 stop: frozen, marked (diverged, or
        ``system.status_of(code)``), timed."""
        system, active, status_of = self.system, self.active, self._status_of
        for j in np.flatnonzero(codes).tolist():
            if active[j]:
                active[j] = False
                code = int(codes[j])
                self.status[j] = RunStatus.DIVERGED if status_of is None else status_of(code)
                self.reason[j] = f"{system.reason(j, code)} at t = {when:.3f} s"
                self.t_end[j], self.steps[j] = when, at_step

    def advance(self, n_steps: int | None = None) -> None:
        """Run steps k .. k + n_steps - 1 (all that are left: None); the last step of the
        grid (k = n_steps of the timing) only controls and records."""
        system, timing, active = self.system, self.timing, self.active
        dt, n = timing.dt, timing.n_steps
        ce, oe = timing.ctrl_every, timing.out_every
        continuous = system.continuous
        progress, live, events = self.progress, self.live, self._events
        report_every = self._report_every
        end = n + 1 if n_steps is None else min(n + 1, self.k + int(n_steps))
        started = time.perf_counter()
        k, t = self.k, self.t
        try:
            for k in range(self.k, end):
                t = k * dt
                if events is not None:
                    events(k, t)
                if continuous or k % ce == 0:
                    codes = system.control(t, k < n)
                    if codes is not None:  # a sensor's vehicle ends here
                        self.freeze(codes, t, k)
                        if not active.any():
                            k = end
                            break
                if oe and k % oe == 0:
                    system.record(t)
                    if live is not None:
                        live(t, system.Q[0], system.live_extras())
                if k == n:
                    k += 1  # the grid is done
                    break
                if progress is not None and k % report_every == 0:
                    progress(k / n)
                if STOP.signum:  # a signal asked to stop: end between two steps
                    self.stop_reason = STOP.describe()
                    break
                codes = system.step(k, t)
                if codes is not None:  # some vehicle diverged
                    self.freeze(codes, t, k)
                    if not active.any():
                        k = end  # the time grid goes on (a learning env restarts vehicles)
                        break
                system.after_step(k, t)
            else:
                k = end
        except KeyboardInterrupt:  # no handler installed: Ctrl-C outside a kernel
            self.stop_reason = "interrupted by SIGINT"
        self.k, self.t = k, k * dt if k <= n else t
        self.wall_time_s += time.perf_counter() - started
        if self.stop_reason:
            self._interrupt(t, k)

    def _interrupt(self, t: float, k: int) -> None:
        for j in range(self.system.K):
            if self.active[j]:
                self.active[j] = False
                self.status[j] = RunStatus.INTERRUPTED
                self.reason[j] = f"{self.stop_reason} at t = {t:.3f} s"
                self.t_end[j], self.steps[j] = t, k

    def check(self) -> np.ndarray:
        """Check the present state of every running vehicle (``system.final_codes``) and
        freeze the diverged ones; returns the codes."""
        codes = self.system.final_codes()
        self.freeze(codes, self.t, self.k)
        return codes

    def restart(self, j: int) -> None:
        """Vehicle j runs again from the present step (its state was reset by the system)."""
        self.active[j] = True
        self.status[j], self.reason[j] = RunStatus.COMPLETED, ""
        self.t_end[j], self.steps[j] = 0.0, 0

    def finish(self) -> LoopOutcome:
        """Check the last state and say how each vehicle ended."""
        t, k = self.t, min(self.k, self.timing.n_steps)
        self.freeze(self.system.final_codes(), t, k)
        for j in range(self.system.K):
            if self.active[j]:
                self.t_end[j], self.steps[j] = t, k
        return LoopOutcome(self.status, self.reason, self.t_end, self.steps, self.wall_time_s,
                           self.system.events_log())  # fmt: skip


def run_loop(system, timing: Timing, *, progress=None, live=None) -> LoopOutcome:
    """Step ``system`` over ``timing`` (module docstring): the whole grid in one
    :meth:`Stepper.advance`.

    Args:
        progress: optional callable(fraction_done), called about 100 times.
        live: optional callable(t, q, extras) with vehicle 0's configuration, at the
            recording rate.
    """
    stepper = Stepper(system, timing, progress=progress, live=live)
    stepper.advance()
    return stepper.finish()
