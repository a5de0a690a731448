"""A controller as a user would write it: a plain Python class on the Controller API.

Lee's geometric law, shortened, with an integral of the position error as its
internal state (clamped in ``post_step``), in NumPy. It is not a ``KernelController``,
so the engine runs it vehicle by vehicle through ``output``, ``derivative`` and
``post_step``.
"""

from __future__ import annotations

import numpy as np

from controllers.base import Controller
from uam_pin.types import Command

G = 9.81
E3 = np.array([0.0, 0.0, 1.0])


class UserPD(Controller):
    """PD + integral on position, PD on attitude (NED/FRD, thrust along -b3)."""

    name = "user-pd"

    def __init__(self, m, J, kx=8.0, kv=5.0, ki=1.0, kR=2.0, kW=0.3, limit=0.5):
        self.m, self.J = float(m), np.asarray(J, float)
        self.kx, self.kv, self.ki, self.kR, self.kW = kx, kv, ki, kR, kW
        self.limit = limit

    def x0(self):
        return np.zeros(3)

    def derivative(self, t, xc, y, r, truth=None):
        return y.p - r.p

    def post_step(self, t, xc):
        return np.clip(xc, -self.limit, self.limit)

    def estimates(self, xc):
        return {"integral": xc.copy()}

    def output(self, t, xc, y, r, truth=None):
        A = -self.kx * (y.p - r.p) - self.kv * (y.v - r.v) - self.ki * xc - self.m * G * E3
        b3_d = -A / np.linalg.norm(A)
        b1_c = np.array([np.cos(r.psi), np.sin(r.psi), 0.0])
        b2_d = np.cross(b3_d, b1_c)
        b2_d /= np.linalg.norm(b2_d)
        R_d = np.column_stack([np.cross(b2_d, b3_d), b2_d, b3_d])
        E = R_d.T @ y.R - y.R.T @ R_d
        e_R = 0.5 * np.array([E[2, 1], E[0, 2], E[1, 0]])
        tau = -self.kR * e_R - self.kW * y.omega + np.cross(y.omega, self.J @ y.omega)
        return Command(u=float(-A @ (y.R @ E3)), tau_frd=tau)
