"""External disturbances acting on the vehicle (thesis Secs. 4.3, 4.4, 5.5).

A :class:`Disturbance` gives, at time t,

- ``wrench(t) -> (f_ext_ned (3,) [N], tau_ext_frd (3,) [N m])``: the external
  force tau_ext,p in the NED world frame and the external torque tau_ext,eta in
  the FRD body frame of eq. 2.5, to be applied to the base;
- ``vehicle_mass_factor(t)``: a factor on the vehicle body's mass (1.0 when unused).

Sources:

- constants tau_ext,p = tau_ext,eta = [0.2, 0.2, 0.2] (Sec. 4.4) and
  [0.3, 0.3, 0.3] (Sec. 5.5);
- the triangular d_f(t) of eq. 4.29,
  ``d_f(t) = 2 |t - 2 floor(0.5 t + 0.5)| [1, 1, 1] + [0, -3, -2]``: period 2 s,
  range [0, 2] plus the offset. In eq. 2.50 d_f is an ACCELERATION
  (d_f = d̄_f / m [m/s^2]); it is applied as the force ``m(t) d_f(t)`` with m(t)
  the current total mass, so that the translational dynamics see exactly
  ``v_dot = ... + d_f`` (docs/errata/scenarios.md);
- the time-varying mass of eq. 4.30, ``a(t) = 1 / (1 + 0.5 sin(2 pi t / 6))``.
  Printed literally, m(t) = 1 +- 0.5 kg is less than the 1.6 kg vehicle alone,
  so it is applied as the factor ``1 + 0.5 sin(2 pi t / 6)`` on the nominal
  VEHICLE mass (not on the arm), see docs/errata/scenarios.md.

The wrench is written once, as the compiled per-vehicle function
:func:`disturbance_at` on a parameter row (:meth:`Disturbance.params`: ``DIST_P_*``,
the constants, the kind of d_f and the mass that turns it into a force), and
:func:`disturbance_rows` runs it over a batch, so one batch holds K different
disturbances; :meth:`Disturbance.wrench` is the single-vehicle view. A d_f given as
any other Python callable runs in Python (``Disturbance.params`` is None).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from uam_pin.checks import vector
from uam_pin.errors import ConfigError
from uam_pin.jit import njit

__all__ = [
    "Disturbance",
    "triangular_d_f",
    "mass_factor_eq_4_30",
    "CH4_CONSTANT",
    "CH5_CONSTANT",
    "DISTURBANCE_KINDS",
    "DISTURBANCE_HELP",
    "disturbance_for",
    "triangle_eq_4_29",
    "disturbance_at",
    "disturbance_rows",
    "DIST_P_F",
    "DIST_P_TAU",
    "DIST_P_D_F_KIND",
    "DIST_P_MASS",
    "DIST_P_SIZE",
    "D_F_NONE",
    "D_F_EQ_4_29",
    "virtual_frame_force",
]

#: Constant external force [N] and torque [N m] per axis of Sec. 4.4.
CH4_CONSTANT = 0.2
#: Constant external force [N] and torque [N m] per axis of Sec. 5.5.
CH5_CONSTANT = 0.3
#: Names accepted by :func:`disturbance_for`.
DISTURBANCE_KINDS = ("none", "ch4", "ch5", "eq4.29", "eq4.29+4.30", "eq4.30")
#: What each name means (``uam run --help``).
DISTURBANCE_HELP = {
    "none": "no disturbance",
    "ch4": f"constant {CH4_CONSTANT} N force and {CH4_CONSTANT} N m torque on every axis "
    "(Sec. 4.4)",
    "ch5": f"constant {CH5_CONSTANT} N and {CH5_CONSTANT} N m on every axis (Sec. 5.5)",
    "eq4.29": "triangular acceleration disturbance d_f(t) of eq. 4.29, constant mass",
    "eq4.30": "vehicle mass varying as 1 + 0.5 sin(2 pi t / 6) of eq. 4.30, no force",
    "eq4.29+4.30": "both, as in Fig. 4.4",
}


#: Columns of a disturbance row: f_ext_ned (3) [N], tau_ext_frd (3) [N m], the kind of
#: the time-varying d_f (``D_F_NONE`` or ``D_F_EQ_4_29``), the mass m [kg] of ``m d_f``.
DIST_P_F, DIST_P_TAU, DIST_P_D_F_KIND, DIST_P_MASS, DIST_P_SIZE = 0, 3, 6, 7, 8
D_F_NONE, D_F_EQ_4_29 = 0.0, 1.0
_D_F_OFFSET = (0.0, -3.0, -2.0)  # eq. 4.29 [m/s^2]


@njit(cache=True)
def triangle_eq_4_29(t):
    """The triangle wave of eq. 4.29, ``2 |t - 2 floor(0.5 t + 0.5)|``: period 2 s, [0, 2]."""
    return 2.0 * abs(t - 2.0 * math.floor(0.5 * t + 0.5))


def triangular_d_f(t: float) -> np.ndarray:
    """eq. 4.29: ``2 |t - 2 floor(0.5 t + 0.5)| [1, 1, 1] + [0, -3, -2]`` [m/s^2], NED, (3,)."""
    tri = triangle_eq_4_29(float(t))
    return tri * np.ones(3) + np.array(_D_F_OFFSET)


@njit(cache=True)
def mass_factor_eq_4_30(t):
    """eq. 4.30 as a factor on the vehicle mass: ``1 + 0.5 sin(2 pi t / 6)``, in [0.5, 1.5]."""
    return 1.0 + 0.5 * math.sin(2.0 * math.pi * t / 6.0)


@njit(cache=True)
def virtual_frame_force(m, psi, d0, d1, d2):
    """The force m R_z(psi) delta^v [N] NED of a disturbance acceleration delta^v [m/s^2]
    fixed in the virtual-camera frame (eq. 2.22a: it turns with the yaw psi [rad])."""
    cz, sz = math.cos(psi), math.sin(psi)
    return m * (cz * d0 - sz * d1), m * (sz * d0 + cz * d1), m * d2


@njit(cache=True)
def disturbance_at(t, prm, out):
    """The external wrench of one vehicle at t [s]: out (6) = [f_ext_ned + m d_f(t) [N],
    tau_ext_frd [N m]] from its row ``prm`` (``DIST_P_*``)."""
    for j in range(3):
        out[j] = prm[DIST_P_F + j]
        out[3 + j] = prm[DIST_P_TAU + j]
    if prm[DIST_P_D_F_KIND] == D_F_EQ_4_29:
        tri = triangle_eq_4_29(t)
        m = prm[DIST_P_MASS]
        for j in range(3):
            out[j] = out[j] + m * (tri * 1.0 + _D_F_OFFSET[j])


@njit(cache=True)
def disturbance_rows(t, P, WEXT, active):
    """:func:`disturbance_at` for every active vehicle: P (K, DIST_P_SIZE) -> WEXT (K, 6)."""
    for k in range(P.shape[0]):
        if active[k]:
            disturbance_at(t, P[k], WEXT[k])


@dataclass
class Disturbance:
    """External wrench and vehicle-mass variation as functions of time.

    Args:
        f_ext_ned: constant external force tau_ext,p [N], NED (scalar = every axis).
        tau_ext_frd: constant external torque tau_ext,eta [N m], FRD.
        d_f_accel: optional time-varying ACCELERATION disturbance t -> (3,) [m/s^2]
            NED (e.g. :func:`triangular_d_f`); applied as the force m(t) d_f(t).
        mass_factor: optional t -> factor on the vehicle mass (e.g.
            :func:`mass_factor_eq_4_30`).
        total_mass: nominal total mass of the UAM [kg] (vehicle + arm).
        vehicle_mass: nominal vehicle mass [kg]; required with ``mass_factor``
            or ``d_f_accel``.
    """

    f_ext_ned: np.ndarray | float = 0.0
    tau_ext_frd: np.ndarray | float = 0.0
    d_f_accel: Callable[[float], np.ndarray] | None = None
    mass_factor: Callable[[float], float] | None = None
    total_mass: float | None = None
    vehicle_mass: float | None = None
    name: str = "custom"

    def __post_init__(self) -> None:
        self.f_ext_ned = vector("f_ext_ned", self.f_ext_ned, 3, error=ConfigError, scalar=True)
        self.tau_ext_frd = vector(
            "tau_ext_frd", self.tau_ext_frd, 3, error=ConfigError, scalar=True
        )
        if self.d_f_accel is not None or self.mass_factor is not None:
            for key in ("total_mass", "vehicle_mass"):
                val = getattr(self, key)
                if val is None or not math.isfinite(float(val)) or float(val) <= 0:
                    raise ConfigError(
                        f"{key}: a positive mass [kg] is required by a time-varying d_f or mass "
                        f"factor, got {val!r}"
                    )
            if float(self.vehicle_mass) > float(self.total_mass):
                raise ConfigError(
                    f"vehicle_mass = {self.vehicle_mass} kg exceeds "
                    f"total_mass = {self.total_mass} kg"
                )

    def vehicle_mass_factor(self, t: float) -> float:
        """Factor on the vehicle body's nominal mass at t (1.0 when unused)."""
        return 1.0 if self.mass_factor is None else float(self.mass_factor(t))

    def current_total_mass(self, t: float, total_mass: float | None = None) -> float:
        """m(t) = m_total + m_vehicle (factor(t) - 1) [kg].

        Args:
            total_mass: a total mass WITHOUT the factor (e.g. nominal + payload);
                default the nominal ``total_mass``.
        """
        m = self.total_mass if total_mass is None else total_mass
        if m is None:
            raise ConfigError("total_mass: unknown; pass it to Disturbance(...) or to this call")
        dv = 0.0
        if self.mass_factor is not None:
            dv = float(self.vehicle_mass) * (self.vehicle_mass_factor(t) - 1.0)
        return float(m) + dv

    def params(self, total_mass: float | None = None) -> np.ndarray | None:
        """The parameter row (``DIST_P_*``) with the mass [kg] that turns d_f into a force
        (default the nominal ``total_mass``), or None when d_f is a Python callable other
        than :func:`triangular_d_f`."""
        if self.d_f_accel is None:
            kind = D_F_NONE
        elif self.d_f_accel is triangular_d_f:
            kind = D_F_EQ_4_29
        else:
            return None
        row = np.zeros(DIST_P_SIZE)
        row[DIST_P_F : DIST_P_F + 3] = self.f_ext_ned
        row[DIST_P_TAU : DIST_P_TAU + 3] = self.tau_ext_frd
        row[DIST_P_D_F_KIND] = kind
        m = self.total_mass if total_mass is None else total_mass
        row[DIST_P_MASS] = math.nan if m is None else float(m)
        return row

    @property
    def time_varying(self) -> bool:
        """Whether the wrench changes with t (a d_f(t))."""
        return self.d_f_accel is not None

    def wrench(self, t: float, total_mass: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """External force in NED [N] and torque in FRD [N m] at t.

        Args:
            t: time [s].
            total_mass: the plant's PRESENT total mass [kg], everything included
                (mass factor already applied, payload if attached), e.g.
                ``uam.total_mass`` after the factor was applied to the model. Default:
                :meth:`current_total_mass` of the nominal mass. Used only to turn the
                d_f acceleration into a force.

        Returns:
            (f_ext_ned (3,), tau_ext_frd (3,)).
        """
        m = None
        if self.d_f_accel is not None:
            m = self.current_total_mass(t) if total_mass is None else float(total_mass)
        row = self.params(m)
        if row is not None:  # the kernel (:func:`disturbance_at`)
            out = np.empty(6)
            disturbance_at(float(t), row, out)
            return out[0:3], out[3:6]
        f = self.f_ext_ned.copy()
        f += m * np.asarray(self.d_f_accel(t), float)
        return f, self.tau_ext_frd.copy()


def disturbance_for(kind: str, total_mass: float, vehicle_mass: float) -> Disturbance:
    """A named disturbance.

    Args:
        kind: "none"; "ch4" (0.2 N / 0.2 N m per axis, Sec. 4.4); "ch5" (0.3, Sec. 5.5);
            "eq4.29" (triangular d_f, constant mass); "eq4.30" (mass factor only);
            "eq4.29+4.30" (both, as Fig. 4.4).
        total_mass, vehicle_mass: nominal masses [kg] of the UAM.

    Raises:
        ConfigError: unknown kind.
    """
    kw = dict(total_mass=total_mass, vehicle_mass=vehicle_mass, name=kind)
    if kind == "none":
        return Disturbance(**kw)
    if kind == "ch4":
        return Disturbance(CH4_CONSTANT, CH4_CONSTANT, **kw)
    if kind == "ch5":
        return Disturbance(CH5_CONSTANT, CH5_CONSTANT, **kw)
    if kind == "eq4.29":
        return Disturbance(d_f_accel=triangular_d_f, **kw)
    if kind == "eq4.30":
        return Disturbance(mass_factor=mass_factor_eq_4_30, **kw)
    if kind == "eq4.29+4.30":
        return Disturbance(d_f_accel=triangular_d_f, mass_factor=mass_factor_eq_4_30, **kw)
    raise ConfigError(
        f"disturbance {kind!r} is unknown; choose one of {', '.join(DISTURBANCE_KINDS)}"
    )
