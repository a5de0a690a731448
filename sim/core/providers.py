"""What feeds the plant's input rows: references, the mixer and motor lag, disturbances.

Each is a small object that fills batch rows (one row a vehicle) at a time t:

- :class:`ReferenceRows` ``fill(t, REF, active)``: vehicle references (``REF_*``);
- :class:`ArmReferenceRows` ``fill(t, AREF, active)``: arm references
  ``[alpha_d, alpha_d_dot, alpha_d_ddot]`` (3 n_arm);
- :class:`MixerRows` ``mix(CMD, REAL, ROT, dt, active, lag)``: commanded (u, tau_frd)
  to the realized (u, tau_frd) of the rotors (eq. 2.7, saturation, motor lag) and the
  rotor thrusts;
- :class:`DisturbanceRows` ``fill(t, WEXT, active)``: the external wrench
  ``[f_ext_ned, tau_ext_frd]`` of eq. 2.5.

Today they adapt the per-vehicle objects of ``sim`` (``Figure8``, ``Hover``,
``PickAndPlaceReference``, the arm references, ``Mixer``, ``MotorLag``,
``Disturbance``) vehicle by vehicle in Python. A compiled implementation of any of
them replaces its class here without touching the loop.
"""

from __future__ import annotations

import math

import numpy as np

from sim.core.actuators import MotorLag
from uam_pin.types import reference_row

__all__ = ["ReferenceRows", "ArmReferenceRows", "MixerRows", "DisturbanceRows"]


class ReferenceRows:
    """REF rows from per-vehicle callables ``t -> uam_pin.types.Reference``.

    References are pure functions of t, so rows already filled at t are kept.
    """

    def __init__(self, references):
        self.references = list(references)
        self._t = math.nan

    def fill(self, t: float, REF: np.ndarray, active: np.ndarray) -> None:
        if t == self._t:
            return
        for k, ref in enumerate(self.references):
            if active[k]:
                reference_row(ref(t), REF[k])
        self._t = t

    def invalidate(self) -> None:
        """Forget the cached time (the rows were written by someone else)."""
        self._t = math.nan


class ArmReferenceRows:
    """AREF rows ``[alpha_d, alpha_d_dot, alpha_d_ddot]`` from per-vehicle callables
    ``t -> (alpha_d, alpha_d_dot, alpha_d_ddot)`` (None: no arm reference, zeros)."""

    def __init__(self, references, n_arm: int):
        self.references = list(references)
        self.n_arm = int(n_arm)
        self.any = any(r is not None for r in self.references)
        self._t = math.nan

    def fill(self, t: float, AREF: np.ndarray, active: np.ndarray) -> None:
        if t == self._t or not self.any:
            return
        n = self.n_arm
        for k, ref in enumerate(self.references):
            if active[k] and ref is not None:
                a, ad, add = ref(t)
                AREF[k, 0:n] = a
                AREF[k, n : 2 * n] = ad
                AREF[k, 2 * n : 3 * n] = add
        self._t = t

    def invalidate(self) -> None:
        self._t = math.nan


class MixerRows:
    """The rotor allocation of each vehicle (``sim.actuators.Mixer``) and its motor lag.

    ``ROT`` rows: rotor thrusts f (n_rot) [N] (after saturation and lag), commanded
    thrusts f_cmd (n_rot) and the saturation flag (1.0 / 0.0).
    """

    def __init__(self, mixers, time_constants_s):
        self.mixers = list(mixers)
        self.time_constants = [float(tc) for tc in time_constants_s]
        self.n_rot = self.mixers[0].B.shape[1]
        for m in self.mixers:
            if m.B.shape[1] != self.n_rot:
                raise ValueError("mixers with different rotor counts cannot share a batch")
        self._lags: list = [None] * len(self.mixers)

    @property
    def rot_size(self) -> int:
        return 2 * self.n_rot + 1

    def mix(self, CMD, REAL, ROT, dt: float, active, lag: bool = True) -> None:
        """Allocate CMD (K, 4) -> REAL (K, 4) realized [u, tau_frd], ROT (K, rot_size).

        With ``lag``, the motor lag of each vehicle steps by ``dt`` (the control period).
        """
        n = self.n_rot
        for k, mixer in enumerate(self.mixers):
            if not active[k]:
                continue
            alloc = mixer.allocate(float(CMD[k, 0]), np.asarray(CMD[k, 1:4], dtype=float))
            tc = self.time_constants[k]
            if lag and tc > 0.0:
                if self._lags[k] is None:
                    self._lags[k] = MotorLag(n, tc, alloc.f)
                f = self._lags[k].step(alloc.f, dt)
                u, tau = mixer.wrench(f)
            else:
                f, u, tau = alloc.f, alloc.u, alloc.tau_frd
            REAL[k, 0] = u
            REAL[k, 1:4] = tau
            ROT[k, 0:n] = f
            ROT[k, n : 2 * n] = alloc.f_cmd
            ROT[k, 2 * n] = 1.0 if alloc.saturated else 0.0


class DisturbanceRows:
    """The external wrench of each vehicle (``sim.disturbances.Disturbance`` or None).

    A disturbance without a time-varying d_f is constant: its row is written once,
    as ``wrench(0, m)`` (``Simulator`` did the same). A time-varying d_f is applied as
    the force ``m d_f(t)`` with ``m = total_masses[k]`` (the UAM's total mass, plus a
    held payload; :meth:`set_mass`).
    """

    def __init__(self, disturbances, total_masses):
        self.disturbances = list(disturbances)
        self.masses = [float(m) for m in total_masses]
        self.varying = [d is not None and d.d_f_accel is not None for d in self.disturbances]
        self.any_varying = any(self.varying)
        self._t = math.nan
        self._written = False

    def set_mass(self, k: int, total_mass: float) -> None:
        self.masses[k] = float(total_mass)
        self._t = math.nan

    def fill(self, t: float, WEXT: np.ndarray, active) -> None:
        if not self._written:
            for k, d in enumerate(self.disturbances):
                if d is None:
                    WEXT[k] = 0.0
                elif not self.varying[k]:
                    f, tau = d.wrench(0.0, self.masses[k])
                    WEXT[k, 0:3] = f
                    WEXT[k, 3:6] = tau
            self._written = True
        if not self.any_varying or t == self._t:
            return
        for k, d in enumerate(self.disturbances):
            if active[k] and self.varying[k]:
                f, tau = d.wrench(t, self.masses[k])
                WEXT[k, 0:3] = f
                WEXT[k, 3:6] = tau
        self._t = t
