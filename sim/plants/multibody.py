"""The Pinocchio multibody plant: K UAMs, forward dynamics by ABA on model pools.

Forward dynamics use ``pin.abaInParallel(n_threads, pool, Q, V, Tau, A)`` on a
``pin.ModelPool``. Its arrays are column-major (n, K); a C-contiguous (K, n) array's
``.T`` is exactly that, without a copy. Every column of a pool uses one model (the
pool holds a copy of it per thread), so vehicles whose models differ are in
different **groups**, one pool each:

- the UAM (its composed URDF: vehicle, arm, mount);
- the payload it holds (grasp and release move a vehicle between groups);
- the vehicle-mass factor of eq. 4.30, which is the same function of t for every
  vehicle that has it: at every evaluation time the group's pool models (never the
  source model) get ``inertias[1] = I0 + Inertia(m_v (f(t) - 1), 0, 0)``, as
  ``Simulator._apply_mass_factor`` did.

A payload mass or mass factor drawn per vehicle makes each such vehicle a group of one.
Everything is computed in Pinocchio's WORLD convention: ``abaInParallel`` is bitwise
equal to ``pin.aba(model, data, q, v, tau, pin.Convention.WORLD)``, which a group of
one calls directly (cheaper than a pool of one); the default LOCAL ``pin.aba`` differs
by ~1e-13 relative. A case's result therefore never depends on its batch.

Ground truth (eq. 2.50): ``pin.rneaInParallel`` gives the force each motion needs
(``pin.rnea`` for a group of one: the same bits), ``pin.crba`` per vehicle (there is no
``crbaInParallel``) the mass and J_eta_eta, and ``uam_pin.model.coupling_rows`` d_f
and d_tau.

Plant inputs, one row a vehicle (``IN``, ``input_size``): the realized thrust and
torque ``[u, tau_frd]`` (CMD layout), the external wrench ``[f_ext_ned, tau_ext_frd]``
and the arm joint torques.
"""

from __future__ import annotations

import functools
import hashlib
import math

import numpy as np
import pinocchio as pin

from sim.core.integrators import (
    euler_finish_row,
    rk4_finish_row,
    rk4_prepare_row,
    workspace_size,
)
from sim.core.lie import layout_of_model
from uam_pin.errors import InputError
from uam_pin.jit import njit
from uam_pin.model import base_wrench_row, coupling_rows, mass_row_into, mass_rows

__all__ = ["MultibodyPlant", "IN_CMD", "IN_WEXT", "IN_ARM", "input_size", "tau_row"]

#: Columns of a plant input row: realized [u, tau_frd] (4), [f_ext_ned, tau_ext_frd] (6),
#: arm joint torques (n_arm).
IN_CMD, IN_WEXT, IN_ARM = 0, 4, 10
_WORLD = pin.Convention.WORLD
#: Divergence codes of :func:`check_row` (0: fine).
DIVERGENCE_REASONS = ("", "non-finite state", "position beyond {max_position_m:g} m",
                      "attitude tilted past {max_tilt_deg:g} deg")  # fmt: skip


def input_size(n_arm: int) -> int:
    """Columns of the plant input row."""
    return IN_ARM + n_arm


# ------------------------------------------------------------------------- kernels
@njit(cache=True)
def tau_row(q, inp, tau):
    """Generalized force: the base wrench of (u, tau_frd, f_ext, tau_ext) and the arm."""
    base_wrench_row(
        inp[IN_CMD], inp[IN_CMD + 1 : IN_CMD + 4], inp[IN_WEXT : IN_WEXT + 3],
        inp[IN_WEXT + 3 : IN_WEXT + 6], q, tau,
    )  # fmt: skip
    for i in range(6, tau.shape[0]):
        tau[i] = inp[IN_ARM + i - 6]


@njit(cache=True)
def stage_kernel(s, dt, layout, nxi, Q, V, A, W, QS, VS, IN, TAU, active):
    """RK4 stage s: for s = 1 the generalized force at (Q, V); for s = 2..4 the stage
    state (QS, VS) from stage s - 1 (``sim.core.integrators``) and its force."""
    for k in range(Q.shape[0]):
        if active[k]:
            if s == 1:
                tau_row(Q[k], IN[k], TAU[k])
            else:
                rk4_prepare_row(s, dt, layout, nxi, Q[k], V[k], A[k], W[k], QS[k], VS[k])
                tau_row(QS[k], IN[k], TAU[k])


@njit(cache=True)
def truth_one(M, RNEA, Q, V, A, MASS, WEXT, TR, active):
    """The truth row of a batch of one from Pinocchio's own buffers after ``pin.rnea`` and
    ``pin.crba``: M (nv, nv) = data.M, RNEA (1, nv) = data.tau."""
    if active[0]:
        mass_row_into(M, MASS[0])
        coupling_rows(Q, V, A, RNEA, MASS, WEXT, TR, active)


@njit(cache=True)
def check_row(q, v, xc, max_position_m, cos_max_tilt):
    """Divergence code of one vehicle (``DIVERGENCE_REASONS``): a non-finite state, the
    base beyond ``max_position_m`` or its z axis tilted beyond the bound."""
    s = 0.0
    for i in range(q.shape[0]):
        s += q[i]
    for i in range(v.shape[0]):
        s += v[i]
    for i in range(xc.shape[0]):
        s += xc[i]
    if not math.isfinite(s):
        return 1
    px, py, pz, qx, qy = q[0], q[1], q[2], q[3], q[4]
    if math.sqrt(px * px + py * py + pz * pz) > max_position_m:
        return 2
    if 1.0 - 2.0 * (qx * qx + qy * qy) < cos_max_tilt:  # body z vs world z
        return 3
    return 0


@njit(cache=True)
def finish_kernel(euler, dt, layout, nxi, Q, V, A, W, VS, XC, BOUNDS, CODE, active):
    """Check each vehicle at the step start (``check_row`` into CODE; a diverged one is
    not stepped) and finish its RK4 (or semi-implicit Euler) step in place. Returns the
    number of vehicles found diverged."""
    n_bad = 0
    for k in range(Q.shape[0]):
        if active[k]:
            code = check_row(Q[k], V[k], XC[k], BOUNDS[k, 0], BOUNDS[k, 1])
            CODE[k] = code
            if code != 0:
                n_bad += 1
            else:
                if euler:
                    euler_finish_row(dt, layout, nxi, Q[k], V[k], A[k], W[k])
                else:
                    rk4_finish_row(dt, layout, nxi, Q[k], V[k], A[k], W[k], VS[k])
    return n_bad


@njit(cache=True)
def check_kernel(Q, V, XC, BOUNDS, CODE, active):
    """``check_row`` over a batch, without stepping."""
    for k in range(Q.shape[0]):
        if active[k]:
            CODE[k] = check_row(Q[k], V[k], XC[k], BOUNDS[k, 0], BOUNDS[k, 1])


@njit(cache=True)
def frame_rows(Q, CHAIN, AXES, IQ, FRAME, OUT, active):
    """World placement of one frame for each active vehicle, by forward kinematics
    along its serial chain: OUT (K, 12) = [translation (3), rotation (9, row-major)].

    The root is Pinocchio's free flyer (q[0:7], rotation of the quaternion by Eigen's
    formula); CHAIN (n, 12) the placements of the chain's joints in their parents
    (translation, rotation), AXES (n, 3) their unit axes, IQ (n,) their q index;
    every joint is revolute (rotation ``cos I + sin S(a) + (1 - cos) a a^T``, the
    Rodrigues formula); FRAME (12,) the frame in its joint.
    """
    for k in range(Q.shape[0]):
        if not active[k]:
            continue
        q = Q[k]
        x, y, z, w = q[3], q[4], q[5], q[6]
        tx, ty, tz = 2.0 * x, 2.0 * y, 2.0 * z
        twx, twy, twz = tx * w, ty * w, tz * w
        txx, txy, txz = tx * x, ty * x, tz * x
        tyy, tyz, tzz = ty * y, tz * y, tz * z
        R = (1.0 - (tyy + tzz), txy - twz, txz + twy,
             txy + twz, 1.0 - (txx + tzz), tyz - twx,
             txz - twy, tyz + twx, 1.0 - (txx + tyy))  # fmt: skip
        p = (q[0], q[1], q[2])
        for j in range(CHAIN.shape[0]):
            c = CHAIN[j]
            p, R = _se3_compose(p, R, c)
            a0, a1, a2 = AXES[j, 0], AXES[j, 1], AXES[j, 2]
            th = q[IQ[j]]
            cs, sn = math.cos(th), math.sin(th)
            v = 1.0 - cs
            J = (cs + v * a0 * a0, v * a0 * a1 - sn * a2, v * a0 * a2 + sn * a1,
                 v * a1 * a0 + sn * a2, cs + v * a1 * a1, v * a1 * a2 - sn * a0,
                 v * a2 * a0 - sn * a1, v * a2 * a1 + sn * a0, cs + v * a2 * a2)  # fmt: skip
            R = _mat_mul(R, J)
        p, R = _se3_compose(p, R, FRAME)
        o = OUT[k]
        o[0], o[1], o[2] = p[0], p[1], p[2]
        for i in range(9):
            o[3 + i] = R[i]


@njit(cache=True)
def _mat_mul(A, B):
    return (A[0] * B[0] + A[1] * B[3] + A[2] * B[6], A[0] * B[1] + A[1] * B[4] + A[2] * B[7],
            A[0] * B[2] + A[1] * B[5] + A[2] * B[8], A[3] * B[0] + A[4] * B[3] + A[5] * B[6],
            A[3] * B[1] + A[4] * B[4] + A[5] * B[7], A[3] * B[2] + A[4] * B[5] + A[5] * B[8],
            A[6] * B[0] + A[7] * B[3] + A[8] * B[6], A[6] * B[1] + A[7] * B[4] + A[8] * B[7],
            A[6] * B[2] + A[7] * B[5] + A[8] * B[8])  # fmt: skip


@njit(cache=True)
def _se3_compose(p, R, c):
    """(p, R) * (c[0:3], c[3:12])."""
    p = (p[0] + R[0] * c[0] + R[1] * c[1] + R[2] * c[2],
         p[1] + R[3] * c[0] + R[4] * c[1] + R[5] * c[2],
         p[2] + R[6] * c[0] + R[7] * c[1] + R[8] * c[2])  # fmt: skip
    C = (c[3], c[4], c[5], c[6], c[7], c[8], c[9], c[10], c[11])
    return p, _mat_mul(R, C)


def frame_chain(model, frame_id: int):
    """The arrays of :func:`frame_rows` for a frame of a free-flyer model, or None if
    its chain has a joint other than a revolute one (then Pinocchio's FK is used)."""
    fr = model.frames[frame_id]
    joints = []
    j = fr.parentJoint
    while j > 1:
        joints.append(j)
        j = model.parents[j]
    if j != 1:
        return None
    rows, axes, iq = [], [], []
    for j in reversed(joints):
        jm = model.joints[j]
        short = jm.shortname()
        if short in ("JointModelRX", "JointModelRY", "JointModelRZ"):
            axis = np.eye(3)["XYZ".index(short[-1])]
        elif short == "JointModelRevoluteUnaligned":
            axis = np.asarray(jm.extract().axis, float)
        else:
            return None
        M = model.jointPlacements[j]
        rows.append(np.concatenate([M.translation, M.rotation.reshape(9)]))
        axes.append(axis)
        iq.append(jm.idx_q)
    F = fr.placement
    return (np.array(rows).reshape(-1, 12), np.array(axes).reshape(-1, 3),
            np.array(iq, dtype=np.int64), np.concatenate([F.translation, F.rotation.reshape(9)]))


# ------------------------------------------------------------------------- groups
def model_key(uam) -> str:
    """Vehicles whose composed URDF text is the same have the same model."""
    return hashlib.sha1(uam.urdf.encode()).hexdigest()


class _Group:
    """Vehicles that share one model: a pool, and its models to edit."""

    def __init__(self, model: pin.Model, mass_factor, vehicle_mass: float, n_threads: int):
        self.model = model  # the group's own copy (payload attached if held)
        self.pool = pin.ModelPool(model, n_threads)
        self.models = [self.pool.getModel(i) for i in range(self.pool.size())]
        self.model0, self.data0 = self.models[0], self.pool.getData(0)
        self.inertia0 = pin.Inertia(model.inertias[1])
        self.mass_factor, self.vehicle_mass = mass_factor, float(vehicle_mass)
        self.members = np.zeros(0, dtype=np.int64)
        self.span: slice | None = None
        self._factor_t = math.nan

    def set_members(self, members) -> None:
        self.members = np.array(sorted(members), dtype=np.int64)
        m = self.members
        contiguous = m.size > 0 and m[-1] - m[0] + 1 == m.size
        self.span = slice(int(m[0]), int(m[-1]) + 1) if contiguous else None

    def apply_mass_factor(self, t: float) -> None:
        """Set the pool's base inertia to the factor at t (eq. 4.30)."""
        if self.mass_factor is None or t == self._factor_t:
            return
        dm = self.vehicle_mass * (float(self.mass_factor(t)) - 1.0)
        inertia = self.inertia0 + pin.Inertia(dm, np.zeros(3), np.zeros((3, 3)))
        for m in self.models:
            m.inertias[1] = inertia
        self._factor_t = t


class MultibodyPlant:
    """K UAMs on Pinocchio (module docstring).

    Args:
        uams: one ``uam_pin.UAM`` per vehicle (the same object may repeat); all with the
            same nq and nv.
        mass_factors: per vehicle None or the t -> factor of eq. 4.30 on its vehicle mass.
        n_threads: threads of ``abaInParallel`` / ``rneaInParallel`` (default 1).
    """

    def __init__(self, uams, mass_factors=None, n_threads: int = 1):
        self.K = len(uams)
        self.uams = list(uams)
        self.n_threads = int(n_threads)
        if self.n_threads < 1:
            raise InputError(f"n_threads: must be >= 1, got {n_threads!r}")
        first = self.uams[0].model
        self.nq, self.nv = first.nq, first.nv
        self.n_arm = self.nv - 6
        lay = layout_of_model(first)
        self.layout, self.nxi = lay.table, lay.nxi
        for u in self.uams:
            if (u.model.nq, u.model.nv) != (self.nq, self.nv):
                raise InputError(
                    f"UAM {u.name!r}: nq = {u.model.nq}, nv = {u.model.nv} differ from "
                    f"{self.nq}, {self.nv}; such vehicles go in different sub-batches"
                )
        self.mass_factors = list(mass_factors or [None] * self.K)
        self.n_ws = workspace_size(self.nxi, self.nv)
        self._keys = [model_key(u) for u in self.uams]
        self._base_models: dict[str, pin.Model] = {}
        for key, u in zip(self._keys, self.uams, strict=True):
            self._base_models.setdefault(key, u.model)
        self._groups: dict[tuple, _Group] = {}
        self._payload_specs: dict[tuple, tuple] = {}
        self.group_of: list[_Group] = [None] * self.K  # type: ignore[list-item]
        for k in range(self.K):
            self.group_of[k] = self._group(k, None)
        self._refresh_members()
        self._ee_data: dict[str, tuple] = {}
        # K = 1: one Data for every model the vehicle takes, whose ddq is the plant's A
        self._data1 = self.group_of[0].data0 if self.K == 1 else None
        if self._data1 is not None:  # views of its M and tau (what crba and rnea write)
            self._M1, self._TAU1 = self._data1.M, self._data1.tau.reshape(1, self.nv)
        self._bound: list[tuple[list, tuple]] = []

    def bind_aba(self, Q, V, TAU, A) -> list:
        """A one-element list holding a callable without arguments that runs :meth:`aba`
        on these arrays (for K = 1: ``pin.aba`` on prebuilt row views); call
        ``bound[0]()``. The plant replaces the callable when the vehicles' groups change."""
        holder: list = [None]
        self._bound.append((holder, (Q, V, TAU, A)))
        self._rebind()
        return holder

    def _rebind(self) -> None:
        for holder, (Q, V, TAU, A) in self._bound:
            if self._data1 is not None:
                holder[0] = functools.partial(pin.aba, self.group_of[0].model0, self._data1,
                                              Q[0], V[0], TAU[0], _WORLD)  # fmt: skip
            else:
                holder[0] = functools.partial(self.aba, Q, V, TAU, A)

    def accel_buffer(self) -> np.ndarray:
        """The (K, nv) array :meth:`aba` writes. For K = 1 it is Pinocchio's own
        ``data.ddq``, so the ABA result needs no copy."""
        if self._data1 is not None:
            return self._data1.ddq.reshape(1, self.nv)
        return np.zeros((self.K, self.nv))

    @property
    def time_varying(self) -> bool:
        """Whether some vehicle's model changes with time (eq. 4.30)."""
        return any(g.mass_factor is not None for g in self._groups.values())

    # ---------------------------------------------------------------- groups
    def _group_key(self, k: int, payload) -> tuple:
        mf = self.mass_factors[k]
        mf_key = None if mf is None else (id(mf), self.uams[k].vehicle_mass)
        return (self._keys[k], payload, mf_key)

    def _group(self, k: int, payload) -> _Group:
        key = self._group_key(k, payload)
        g = self._groups.get(key)
        if g is None:
            model = pin.Model(self._base_models[self._keys[k]])
            if payload is not None:
                mass, inertia, com, joint, placement = self._payload_specs[payload]
                model.inertias[joint] = model.inertias[joint] + placement.act(
                    pin.Inertia(mass, com, inertia)
                )
            g = self._groups[key] = _Group(
                model, self.mass_factors[k], self.uams[k].vehicle_mass, self.n_threads
            )
        return g

    def _refresh_members(self) -> None:
        members: dict[int, list[int]] = {}
        for k, g in enumerate(self.group_of):
            members.setdefault(id(g), []).append(k)
        self.active_groups = []
        for g in self._groups.values():
            idx = members.get(id(g), [])
            g.set_members(idx)
            if idx:
                self.active_groups.append(g)
        self.max_groups = max(getattr(self, "max_groups", 0), len(self.active_groups))
        if getattr(self, "_bound", None):
            self._rebind()

    @property
    def n_groups(self) -> int:
        """Groups with at least one vehicle."""
        return len(self.active_groups)

    # ---------------------------------------------------------------- dynamics
    def apply_time(self, t: float) -> None:
        """Bring the time-varying models (eq. 4.30) to time t."""
        for g in self.active_groups:
            g.apply_mass_factor(t)

    def aba(self, Q, V, TAU, A) -> None:
        """A = ABA(Q, V, TAU) (WORLD) for every vehicle, group by group (A from
        :meth:`accel_buffer`)."""
        if self._data1 is not None:  # writes A through data.ddq
            pin.aba(self.group_of[0].model0, self._data1, Q[0], V[0], TAU[0], _WORLD)
            return
        for g in self.active_groups:
            m = g.members
            if m.size == 1:
                k = int(m[0])
                A[k] = pin.aba(g.model0, g.data0, Q[k], V[k], TAU[k], _WORLD)
            elif g.span is not None:
                s = g.span
                pin.abaInParallel(self.n_threads, g.pool, Q[s].T, V[s].T, TAU[s].T, A[s].T)
            else:
                Ag = np.empty((m.size, self.nv))
                pin.abaInParallel(self.n_threads, g.pool, Q[m].T, V[m].T, TAU[m].T, Ag.T)
                A[m] = Ag

    def truth(self, Q, V, A, WEXT, TR, MASS, RNEA, active) -> None:
        """Truth rows (m, J_eta_eta, d_f, d_tau of eq. 2.50) at (Q, V, A) with the
        external wrench WEXT (K, 6); MASS (K, 7) and RNEA (K, nv) are work arrays."""
        if self._data1 is not None:  # K = 1: read Pinocchio's own buffers
            model, data = self.group_of[0].model0, self._data1
            pin.rnea(model, data, Q[0], V[0], A[0])
            pin.crba(model, data, Q[0])
            truth_one(self._M1, self._TAU1, Q, V, A, MASS, WEXT, TR, active)
            return
        for g in self.active_groups:
            m = g.members
            data = g.data0 if self._data1 is None else self._data1
            if m.size == 1:
                k = int(m[0])
                RNEA[k] = pin.rnea(g.model0, data, Q[k], V[k], A[k])
            elif g.span is not None:
                s = g.span
                pin.rneaInParallel(self.n_threads, g.pool, Q[s].T, V[s].T, A[s].T, RNEA[s].T)
            else:
                Rg = np.empty((m.size, self.nv))
                pin.rneaInParallel(self.n_threads, g.pool, Q[m].T, V[m].T, A[m].T, Rg.T)
                RNEA[m] = Rg
            for k in m.tolist():
                if active[k]:
                    MASS[k] = mass_rows(pin.crba(g.model0, data, Q[k]))
        coupling_rows(Q, V, A, RNEA, MASS, WEXT, TR, active)

    def mass_matrix(self, k: int, q) -> np.ndarray:
        """The full (symmetric) mass matrix of vehicle k's present model."""
        g = self.group_of[k]
        M = pin.crba(g.model0, g.data0 if self._data1 is None else self._data1, q)
        return np.triu(M) + np.triu(M, 1).T

    # ---------------------------------------------------------------- payload
    def attach(self, k: int, mass, inertia, com, frame_id: int) -> None:
        """Vehicle k holds a payload from now on: mass [kg], inertia (3, 3) about its
        centre [kg m^2] and centre com (3,) [m], both in the axes of frame ``frame_id``
        (as ``UAM.attach_payload``). Its group changes."""
        model = self._base_models[self._keys[k]]
        fr = model.frames[frame_id]
        inertia, com = np.asarray(inertia, float), np.asarray(com, float)
        key = (self._keys[k], float(mass), inertia.tobytes(), com.tobytes(), int(frame_id))
        self._payload_specs.setdefault(
            key, (float(mass), inertia, com, fr.parentJoint, pin.SE3(fr.placement))
        )
        self.group_of[k] = self._group(k, key)
        self._refresh_members()

    def detach(self, k: int) -> None:
        """Vehicle k releases its payload (nothing to do if it holds none)."""
        g = self._group(k, None)
        if g is not self.group_of[k]:
            self.group_of[k] = g
            self._refresh_members()

    # ---------------------------------------------------------------- kinematics
    def frame_placement(self, k: int, q, frame_id: int) -> pin.SE3:
        """World placement of a frame of vehicle k (its UAM's kinematics)."""
        key = self._keys[k]
        md = self._ee_data.get(key)
        if md is None:
            model = self._base_models[key]
            md = self._ee_data[key] = (model, model.createData())
        model, data = md
        pin.framesForwardKinematics(model, data, q)
        return data.oMf[frame_id]
