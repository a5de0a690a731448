"""What feeds the plant's input rows: references, the mixer and motor lag, disturbances.

Each is a small object that fills batch rows (one row a vehicle) at a time t, by
compiled batch kernels on per-vehicle parameter rows (so one batch holds K different
references, rotor sets and disturbances):

- :class:`ReferenceRows` ``fill(t, REF, active, times)``: vehicle references (``REF_*``);
- :class:`ArmReferenceRows` ``fill(t, AREF, active, times)``: arm references
  ``[alpha_d, alpha_d_dot, alpha_d_ddot]`` (3 n_arm);
- :class:`MixerRows` ``mix(CMD, REAL, ROT, dt, active, lag)``: commanded (u, tau_frd)
  to the realized (u, tau_frd) of the rotors (eq. 2.7, saturation, motor lag) and the
  rotor thrusts (``sim.core.actuators.mix_rows``); ``mix_rotors(F, CMD, ...)`` the same
  from rotor thrust commands (rotor-level inputs, the ``rotor`` action mode of
  ``sim.gym``; ``mix_rotor_rows``);
- :class:`DisturbanceRows` ``fill(t, WEXT, active)``: the external wrench
  ``[f_ext_ned, tau_ext_frd]`` of eq. 2.5 (``sim.core.disturbances.disturbance_rows``).

The references come from a higher layer (``sim.references``): each object brings its
own batch kernel (``batch_kernel()``, ``fn(t, P, ROWS, active)``) and parameter row
(``params()``). Vehicles whose kernels are the same run in one call. A reference that
is a plain Python callable (no kernel) is called vehicle by vehicle, as before.

``times`` (optional, (K,)) replaces t for each vehicle: the episode time of a vehicle
that restarted inside a running batch (``sim.plants.uam.UamClosedLoop.restart``, a
learning environment's reset; such a batch has constant disturbances). Rows are cached
by t until ``invalidate()``; a vehicle's disturbance is replaced with ``set(k, ...)`` and
its motor state with ``MixerRows.reset(k)``.
"""

from __future__ import annotations

import math

import numpy as np

from sim.core.actuators import mix_rotor_rows, mix_rows
from sim.core.disturbances import DIST_P_MASS, disturbance_rows
from uam_pin.types import reference_row

__all__ = ["ReferenceRows", "ArmReferenceRows", "MixerRows", "DisturbanceRows", "KernelRows"]


class KernelRows:
    """Rows filled by per-object batch kernels, grouped by kernel (one call per group),
    and the vehicles whose objects have none (``python``: index, object).

    Args:
        objects: one per vehicle (None: nothing to fill).
        width: the smallest parameter width (the rows are padded with zeros).
    """

    def __init__(self, objects, width: int = 0):
        self.K = len(objects)
        groups: dict[int, list] = {}
        self.python: list[tuple[int, object]] = []
        for k, obj in enumerate(objects):
            if obj is None:
                continue
            kernel = getattr(obj, "batch_kernel", lambda: None)()
            if kernel is None:
                self.python.append((k, obj))
            else:
                groups.setdefault(id(kernel), [kernel, []])[1].append(k)
        self.groups: list[tuple] = []  # (kernel, P (K, n_p), mask or None, mask buffer)
        for kernel, members in groups.values():
            rows = [np.asarray(objects[k].params(), dtype=float) for k in members]
            n_p = max([width] + [r.shape[0] for r in rows])
            P = np.zeros((self.K, n_p))
            for k, r in zip(members, rows, strict=True):
                P[k, : r.shape[0]] = r
            if len(members) == self.K:
                self.groups.append((kernel, P, None, None))
            else:
                mask = np.zeros(self.K, dtype=np.bool_)
                mask[members] = True
                self.groups.append((kernel, P, mask, np.zeros(self.K, dtype=np.bool_)))
        self.any = bool(self.groups or self.python)

    def run(self, t: float, ROWS: np.ndarray, active: np.ndarray) -> None:
        """Every group's kernel on its active vehicles."""
        for kernel, P, mask, buf in self.groups:
            if mask is None:
                kernel(t, P, ROWS, active)
            else:
                kernel(t, P, ROWS, np.logical_and(mask, active, out=buf))

    def run_at(self, t: float, times, ROWS: np.ndarray, active: np.ndarray) -> None:
        """:meth:`run` at each vehicle's own time ``times[k]`` (None: all at t): one call
        per distinct time among the active vehicles."""
        if times is None:
            self.run(t, ROWS, active)
            return
        for tk in np.unique(times[active]).tolist():
            self.run(tk, ROWS, active & (times == tk))

    def call(self, ROWS: np.ndarray, active: np.ndarray):
        """(fn, args) with ``fn(t, *args)`` = the one kernel of a batch whose every vehicle
        has the same kernel (the hot call, its arguments bound once), else None."""
        if len(self.groups) == 1 and not self.python and self.groups[0][2] is None:
            kernel, P, _, _ = self.groups[0]
            return kernel, (P, ROWS, active)
        return None


class ReferenceRows:
    """REF rows of per-vehicle references: ``sim.references.vehicle`` objects (compiled)
    or any callable ``t -> uam_pin.types.Reference`` (Python, vehicle by vehicle).

    References are pure functions of t, so rows already filled at t are kept.
    """

    def __init__(self, references):
        self.references = list(references)
        self.rows = KernelRows(self.references)
        self._t = math.nan

    def fill(self, t: float, REF: np.ndarray, active: np.ndarray, times=None) -> None:
        if t == self._t:
            return
        self.rows.run_at(t, times, REF, active)
        for k, ref in self.rows.python:
            if active[k]:
                reference_row(ref(t if times is None else float(times[k])), REF[k])
        self._t = t

    def call(self, REF, active):
        """``KernelRows.call``: the one kernel of the batch, bound (no time cache)."""
        return self.rows.call(REF, active)

    def invalidate(self) -> None:
        """Forget the cached time (the rows were written by someone else)."""
        self._t = math.nan


class ArmReferenceRows:
    """AREF rows ``[alpha_d, alpha_d_dot, alpha_d_ddot]`` of per-vehicle arm references:
    ``sim.references.arm`` objects (compiled) or callables ``t -> (alpha_d, alpha_d_dot,
    alpha_d_ddot)`` (Python); None: no arm reference (zeros)."""

    def __init__(self, references, n_arm: int):
        self.references = list(references)
        self.n_arm = int(n_arm)
        for r in self.references:
            if r is not None and getattr(r, "n_arm", self.n_arm) != self.n_arm:
                raise ValueError(f"an arm reference of {r.n_arm} joints for an arm of {n_arm}")
        self.rows = KernelRows(self.references if self.n_arm else [None] * len(self.references))
        self.any = self.rows.any
        self._t = math.nan

    def fill(self, t: float, AREF: np.ndarray, active: np.ndarray, times=None) -> None:
        if t == self._t or not self.any:
            return
        self.rows.run_at(t, times, AREF, active)
        n = self.n_arm
        for k, ref in self.rows.python:
            if active[k]:
                a, ad, add = ref(t if times is None else float(times[k]))
                AREF[k, 0:n] = a
                AREF[k, n : 2 * n] = ad
                AREF[k, 2 * n : 3 * n] = add
        self._t = t

    def call(self, AREF, active):
        """``KernelRows.call``: the one kernel of the batch, bound (no time cache)."""
        return self.rows.call(AREF, active) if self.any else None

    def invalidate(self) -> None:
        self._t = math.nan


class MixerRows:
    """The rotor allocation of each vehicle (``sim.core.actuators.Mixer``) and its motor
    lag, in one compiled call (``mix_rows``).

    ``ROT`` rows: rotor thrusts f (n_rot) [N] (after saturation and lag), commanded
    thrusts f_cmd (n_rot) and the saturation flag (1.0 / 0.0). The motor states are
    ``F`` (K, n_rot); a vehicle's lag starts at its first allocation.
    """

    def __init__(self, mixers, time_constants_s):
        self.mixers = list(mixers)
        self.time_constants = [float(tc) for tc in time_constants_s]
        self.n_rot = self.mixers[0].B.shape[1]
        for m in self.mixers:
            if m.B.shape[1] != self.n_rot:
                raise ValueError("mixers with different rotor counts cannot share a batch")
        K = len(self.mixers)
        self.P = np.ascontiguousarray(
            np.stack([m.params(tc) for m, tc in zip(self.mixers, self.time_constants,
                                                      strict=True)])  # fmt: skip
        )
        self.F = np.zeros((K, self.n_rot))
        self.F_SET = np.zeros(K, dtype=np.bool_)

    @property
    def rot_size(self) -> int:
        return 2 * self.n_rot + 1

    def mix(self, CMD, REAL, ROT, dt: float, active, lag: bool = True) -> None:
        """Allocate CMD (K, 4) -> REAL (K, 4) realized [u, tau_frd], ROT (K, rot_size).

        With ``lag``, the motor lag of each vehicle steps by ``dt`` (the control period).
        """
        mix_rows(float(dt), bool(lag), CMD, self.P, self.F, self.F_SET, REAL, ROT, active)

    def call(self, CMD, REAL, ROT, dt: float, active, lag: bool) -> tuple:
        """(fn, args) with ``fn(*args)`` = :meth:`mix` (arguments bound once)."""
        return mix_rows, (float(dt), bool(lag), CMD, self.P, self.F, self.F_SET, REAL, ROT,
                          active)  # fmt: skip

    def mix_rotors(self, F, CMD, REAL, ROT, dt: float, active, lag: bool = True) -> None:
        """Rotor thrust commands F (K, n_rot) [N] instead of an allocation
        (``Mixer.realize``: each clamped to [f_min, f_max]); CMD receives the wrench
        ``B F`` they ask for, REAL and ROT as :meth:`mix`."""
        mix_rotor_rows(float(dt), bool(lag), F, CMD, self.P, self.F, self.F_SET, REAL, ROT,
                       active)  # fmt: skip

    def reset(self, k: int) -> None:
        """Vehicle k's motors start over (the lag starts at its next allocation)."""
        self.F_SET[k] = False


class DisturbanceRows:
    """The external wrench of each vehicle (``sim.core.disturbances.Disturbance`` or None).

    A disturbance without a time-varying d_f is constant: its row is written once,
    as ``wrench(0, m)``. A time-varying d_f is applied as the force ``m d_f(t)`` with
    ``m = total_masses[k]`` (the UAM's total mass, plus a held payload;
    :meth:`set_mass`). The compiled rows (``Disturbance.params``) run in one call;
    a d_f that is some other Python callable, vehicle by vehicle.
    """

    def __init__(self, disturbances, total_masses):
        self.disturbances = list(disturbances)
        self.masses = [float(m) for m in total_masses]
        K = len(self.disturbances)
        self.varying = [d is not None and d.d_f_accel is not None for d in self.disturbances]
        self.any_varying = any(self.varying)
        rows = [None if d is None else d.params(m)
                for d, m in zip(self.disturbances, self.masses, strict=True)]  # fmt: skip
        # a vehicle without a disturbance has a zero row
        self.compiled = np.array([r is not None or d is None
                                  for r, d in zip(rows, self.disturbances, strict=True)],
                                 dtype=np.bool_)  # fmt: skip
        self.python = [k for k in range(K) if not self.compiled[k]]
        self.P = np.zeros((K, 8))
        for k, r in enumerate(rows):
            if r is not None:
                self.P[k] = r
        self.all_compiled = bool(self.compiled.all())
        self._mask = np.zeros(K, dtype=np.bool_)
        self._t = math.nan
        self._written = False

    def set_mass(self, k: int, total_mass: float) -> None:
        self.masses[k] = float(total_mass)
        self.P[k, DIST_P_MASS] = float(total_mass)
        self._t = math.nan

    def _run(self, t: float, WEXT: np.ndarray, active) -> None:
        if self.all_compiled:
            disturbance_rows(t, self.P, WEXT, active)
        else:
            disturbance_rows(t, self.P, WEXT, np.logical_and(self.compiled, active,
                                                             out=self._mask))  # fmt: skip
            for k in self.python:
                if active[k]:
                    f, tau = self.disturbances[k].wrench(t, self.masses[k])
                    WEXT[k, 0:3] = f
                    WEXT[k, 3:6] = tau

    def fill(self, t: float, WEXT: np.ndarray, active) -> None:
        if not self._written:  # every row once (None: zeros; constants: for good)
            self._run(0.0, WEXT, np.ones(len(self.disturbances), dtype=np.bool_))
            self._written = True
        if not self.any_varying or t == self._t:
            return
        self._run(t, WEXT, active)
        self._t = t

    def set(self, k: int, disturbance, WEXT: np.ndarray) -> None:
        """Vehicle k feels ``disturbance`` (or None) from now on; its row is written into
        WEXT at once (a time-varying one again at the next :meth:`fill`)."""
        d = self.disturbances[k] = disturbance
        self.varying[k] = d is not None and d.d_f_accel is not None
        self.any_varying = any(self.varying)
        row = None if d is None else d.params(self.masses[k])
        self.compiled[k] = row is not None or d is None
        self.python = [j for j in range(len(self.disturbances)) if not self.compiled[j]]
        self.all_compiled = bool(self.compiled.all())
        self.P[k] = 0.0 if row is None else row
        one = np.zeros(len(self.disturbances), dtype=np.bool_)
        one[k] = True
        self._run(0.0, WEXT, one)
        self._t = math.nan
