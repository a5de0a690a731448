"""K UAMs in closed loop on the multibody plant: controllers, arm, actuators, recorder.

The system that ``sim.core.loop.run_loop`` steps for the full simulator
(:func:`run_cases`; it replaces ``Simulator.run``). Per vehicle it holds a
:class:`UamCase` (the objects ``sim.scenarios.build`` makes from a RunConfig); the batch
state is arrays with a leading axis K: ``Q`` (K, nq), ``V`` (K, nv), controller
states ``XC`` (K, n_xc), arm controller states ``XA`` (K, n_xa), motor states in
the mixer.

A control step (``control``) is: the state rows ``Y`` of (Q, V)
(``uam_pin.frames.state_rows_from_pin``), the references, the vehicle law, the arm
law, the mixer; in sampled mode the controller states then step by forward Euler
at ``control_dt`` and are projected (``post_step``), as ``Simulator.run`` did. A
physics step (``step``) is RK4 on the manifold (or semi-implicit Euler): each stage
is one compiled call (``sim.plants.multibody.stage_kernel``: the stage state and its
generalized force) and one ABA per model group; the last call also checks each
vehicle for divergence. In continuous mode the controllers are evaluated at every
stage and their states are part of the RK4.

Ground truth (m, J_eta_eta, d_f, d_tau of eq. 2.50) is computed at the recording
rate when it is recorded; an oracle (``needs_truth``, AKBSC) always gets it, one
control sample old as ``Simulator.run`` gave it: the truth of the last physics step.

A sensor (the IBVS camera of Ch. 3 is the next one) plugs in as one more stage of
``control``: it reads (Q, V) and writes its measurement rows, at its own rate (a
multiple of dt, like ``ctrl_every``), before the law that reads them.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from sim.core.actuators import mix_rows
from sim.core.integrators import rk4_prepare, stage_h, z_euler, z_finish, z_prepare
from sim.core.laws import arm_law as arm_law_of
from sim.core.laws import vehicle_law
from sim.core.loop import Timing, run_loop
from sim.core.providers import ArmReferenceRows, DisturbanceRows, MixerRows, ReferenceRows
from sim.core.recorder import Field, Recorder
from sim.core.status import RunStatus
from sim.plants.multibody import (
    DIVERGENCE_REASONS,
    IN_ARM,
    IN_CMD,
    IN_WEXT,
    MultibodyPlant,
    check_kernel,
    finish_kernel,
    frame_chain,
    frame_rows,
    input_size,
    stage_kernel,
    tau_row,
)
from uam_pin.errors import InputError
from uam_pin.frames import state_rows_from_pin
from uam_pin.jit import bound, njit
from uam_pin.model import MASS_ROW_SIZE
from uam_pin.rotations import GIMBAL_MARGIN_RAD
from uam_pin.types import (
    CMD_SIZE,
    REF_P,
    REF_PSI,
    REF_SIZE,
    REF_V,
    STATE_ETA,
    STATE_OMEGA,
    STATE_P,
    STATE_R,
    STATE_SIZE,
    STATE_V,
    TRUTH_D_F,
    TRUTH_D_TAU,
    TRUTH_J,
    TRUTH_M,
    TRUTH_SIZE,
)

__all__ = ["UamCase", "UamClosedLoop", "CaseResult", "run_cases", "result_fields",
           "record_kernel", "sampled_update", "FIELD_IDS"]


@dataclass
class UamCase:
    """One vehicle of a batch: everything ``Simulator`` held, and its initial state."""

    uam: object
    controller: object
    reference: object
    mixer: object
    q0: np.ndarray
    v0: np.ndarray
    arm_controller: object = None
    arm_reference: object = None
    disturbance: object = None
    payload: object = None  # sim.core.payload.PayloadEvents
    motor_time_constant: float = 0.0
    max_position_m: float = 100.0
    max_tilt_deg: float = 90.0
    scene: dict = field(default_factory=dict)


# ---------------------------------------------------------------- recorded fields
_NAMES = (
    "q", "v", "p_ned", "v_ned", "eta", "omega_frd", "alpha", "alpha_dot", "alpha_ref",
    "tau_arm", "p_ref_ned", "v_ref_ned", "psi_ref", "u_cmd", "u_real", "tau_cmd_frd",
    "tau_real_frd", "rotor_thrust", "rotor_thrust_cmd", "saturated", "truth_m", "truth_J",
    "truth_d_f", "v_dot_ned", "omega_dot_frd", "alpha_ddot", "truth_d_tau", "lyapunov",
    "ee_world", "payload_world", "payload_attached", "xc",
)  # fmt: skip
#: Field name -> its entry in the record kernel's offset table.
FIELD_IDS = {name: i for i, name in enumerate(_NAMES)}
(F_Q, F_V, F_P, F_VN, F_ETA, F_OM, F_AL, F_ALD, F_ALR, F_TARM, F_PREF, F_VREF, F_PSIR,
 F_UC, F_UR, F_TC, F_TR, F_ROT, F_ROTC, F_SAT, F_TM, F_TJ, F_TDF, F_VD, F_OMD, F_ALDD,
 F_TDT, F_LYA, F_EE, F_PAY, F_PAYA, F_XC) = range(len(_NAMES))  # fmt: skip
_TRUTH_FIELDS = ("truth_m", "truth_J", "truth_d_f", "truth_d_tau", "lyapunov")


def result_fields(nq, nv, n_rot, n_xc, *, truth=True, ee=True, payload=False) -> list[Field]:
    """The fields of a UAM run, in the order of today's result.npz (plus ``xc``, the
    controller states from which the ``est_*`` arrays are made)."""
    n_arm = nv - 6
    shapes = {
        "q": (nq,), "v": (nv,), "p_ned": (3,), "v_ned": (3,), "eta": (3,), "omega_frd": (3,),
        "alpha": (n_arm,), "alpha_dot": (n_arm,), "alpha_ref": (n_arm,), "tau_arm": (n_arm,),
        "p_ref_ned": (3,), "v_ref_ned": (3,), "psi_ref": (), "u_cmd": (), "u_real": (),
        "tau_cmd_frd": (3,), "tau_real_frd": (3,), "rotor_thrust": (n_rot,),
        "rotor_thrust_cmd": (n_rot,), "saturated": (), "truth_m": (), "truth_J": (3, 3),
        "truth_d_f": (3,), "v_dot_ned": (3,), "omega_dot_frd": (3,), "alpha_ddot": (n_arm,),
        "truth_d_tau": (3,), "lyapunov": (), "ee_world": (3,), "payload_world": (7,),
        "payload_attached": (), "xc": (n_xc,),
    }  # fmt: skip
    fields = [Field("t")]
    for name in _NAMES:
        if (name in _TRUTH_FIELDS and not truth) or (name == "ee_world" and not ee):
            continue
        if name.startswith("payload") and not payload:
            continue
        fields.append(Field(name, shapes[name], name in ("saturated", "payload_attached")))
    return fields


@njit(cache=True)
def _put(row, off, src):
    if off >= 0:
        for j in range(src.shape[0]):
            row[off + j] = src[j]


@njit(cache=True)
def record_kernel(i, REC, OFF, N_REC, Q, V, Y, REF, CMD, IN, ROT, AREF, TR, LYA, A, FRAME,
                  PAY, XC, active):  # fmt: skip
    """Sample i of every active vehicle into REC (field offsets OFF, -1: not recorded);
    N_REC[k] = i + 1 (samples recorded). FRAME (K, 12): the end effector's placement
    (position first, ``multibody.frame_rows``)."""
    nq, nv = Q.shape[1], V.shape[1]
    n_arm = nv - 6
    n_rot = (ROT.shape[1] - 1) // 2
    for k in range(Q.shape[0]):
        if not active[k]:
            continue
        N_REC[k] = i + 1
        r = REC[i, k]
        q, v, y, a = Q[k], V[k], Y[k], A[k]
        _put(r, OFF[F_Q], q)
        _put(r, OFF[F_V], v)
        _put(r, OFF[F_P], y[STATE_P : STATE_P + 3])
        _put(r, OFF[F_VN], y[STATE_V : STATE_V + 3])
        o = OFF[F_ETA]
        theta = y[STATE_ETA + 1]
        gimbal = abs(abs(theta) - math.pi / 2) < GIMBAL_MARGIN_RAD
        for j in range(3):
            r[o + j] = math.nan if gimbal else y[STATE_ETA + j]
        _put(r, OFF[F_OM], y[STATE_OMEGA : STATE_OMEGA + 3])
        _put(r, OFF[F_AL], q[nq - n_arm :])
        _put(r, OFF[F_ALD], v[6:])
        _put(r, OFF[F_ALR], AREF[k, 0:n_arm])
        _put(r, OFF[F_TARM], IN[k, IN_ARM : IN_ARM + n_arm])
        _put(r, OFF[F_PREF], REF[k, REF_P : REF_P + 3])
        _put(r, OFF[F_VREF], REF[k, REF_V : REF_V + 3])
        r[OFF[F_PSIR]] = REF[k, REF_PSI]
        r[OFF[F_UC]] = CMD[k, 0]
        r[OFF[F_UR]] = IN[k, IN_CMD]
        _put(r, OFF[F_TC], CMD[k, 1:4])
        _put(r, OFF[F_TR], IN[k, IN_CMD + 1 : IN_CMD + 4])
        _put(r, OFF[F_ROT], ROT[k, 0:n_rot])
        _put(r, OFF[F_ROTC], ROT[k, n_rot : 2 * n_rot])
        r[OFF[F_SAT]] = ROT[k, 2 * n_rot]
        if OFF[F_TM] >= 0:
            r[OFF[F_TM]] = TR[k, TRUTH_M]
            _put(r, OFF[F_TJ], TR[k, TRUTH_J : TRUTH_J + 9])
            _put(r, OFF[F_TDF], TR[k, TRUTH_D_F : TRUTH_D_F + 3])
            _put(r, OFF[F_TDT], TR[k, TRUTH_D_TAU : TRUTH_D_TAU + 3])
            r[OFF[F_LYA]] = LYA[k]
        # v_dot^n = R T (a_lin + omega x v), omega_dot_frd = T a_ang (LOCAL -> NED/FRD)
        ax = a[0] + (v[4] * v[2] - v[5] * v[1])
        ay = -(a[1] + (v[5] * v[0] - v[3] * v[2]))
        az = -(a[2] + (v[3] * v[1] - v[4] * v[0]))
        o = OFF[F_VD]
        for j in range(3):
            rr = STATE_R + 3 * j
            r[o + j] = y[rr] * ax + y[rr + 1] * ay + y[rr + 2] * az
        o = OFF[F_OMD]
        r[o] = a[3]
        r[o + 1] = -a[4]
        r[o + 2] = -a[5]
        _put(r, OFF[F_ALDD], a[6:])
        _put(r, OFF[F_EE], FRAME[k, 0:3])
        _put(r, OFF[F_PAY], PAY[k, 0:7])
        if OFF[F_PAYA] >= 0:
            r[OFF[F_PAYA]] = PAY[k, 7]
        _put(r, OFF[F_XC], XC[k])


@njit(cache=True)
def sampled_update(h, XC, XCD, XA, XAD, Q, IN, TAU, active):
    """After a sampled control step: XC += h XCD, XA += h XAD (forward Euler at the
    control period) and the generalized force of the new inputs at Q (RK4 stage 1)."""
    for k in range(Q.shape[0]):
        if active[k]:
            for i in range(XC.shape[1]):
                XC[k, i] = XC[k, i] + h * XCD[k, i]
            for i in range(XA.shape[1]):
                XA[k, i] = XA[k, i] + h * XAD[k, i]
            tau_row(Q[k], IN[k], TAU[k])


@njit(cache=True)
def finish_observe(euler, dt, layout, nxi, Q, V, A, W, VS, XC, BOUNDS, CODE, Y, active):
    """``multibody.finish_kernel`` (check, then finish the step), then the state rows Y of
    the new (Q, V), which the next control step reads. Returns the number diverged."""
    n_bad = finish_kernel(euler, dt, layout, nxi, Q, V, A, W, VS, XC, BOUNDS, CODE, active)
    state_rows_from_pin(Q, V, Y, active)
    return n_bad


@njit(cache=True)
def actuate(update, h, lag, CMD, PM, F, F_SET, REAL, ROT, XC, XCD, XA, XAD, Q, IN, TAU, active):
    """The sampled control step after the laws: the mixer (``sim.core.actuators.mix_rows``,
    the motor lag stepped by the control period h) and, with ``update``, the
    :func:`sampled_update`."""
    mix_rows(h, lag, CMD, PM, F, F_SET, REAL, ROT, active)
    if update:
        sampled_update(h, XC, XCD, XA, XAD, Q, IN, TAU, active)


def _bound_call(fn, *args) -> tuple:
    """(fn bound for these arguments, the arguments): called as ``fn(*args)``."""
    return bound(fn, *args), args


def _bound_t(call):
    """A call ``(fn, args)`` made as ``fn(t, *args)``, fn bound for a float t (None: None)."""
    if call is None:
        return None
    fn, args = call
    return bound(fn, 0.0, *args), args


def _event_step(t_event: float, dt: float, n_steps: int) -> int | None:
    """The step k at which ``abs(k dt - t_event) < dt / 2`` (Simulator's test), if any."""
    k0 = int(round(t_event / dt))
    for k in (k0 - 1, k0, k0 + 1):
        if 0 <= k <= n_steps and abs(k * dt - t_event) < 0.5 * dt:
            return k
    return None


class UamClosedLoop:
    """The system of ``run_loop`` for K UAMs (module docstring).

    Args:
        cases: the K vehicles.
        timing: ``sim.core.loop.Timing``.
        mode: "sampled" or "continuous"; integrator: "rk4" or "euler".
        control_dt: controller period [s] (sampled mode).
        record_truth: record truth_m, truth_J, truth_d_f, truth_d_tau and lyapunov.
        n_threads: threads of the ABA and RNEA pools.
    """

    def __init__(self, cases: list[UamCase], timing, *, mode="sampled", integrator="rk4",
                 control_dt=None, record_truth=True, n_threads=1, law=None,
                 arm_law=None):  # fmt: skip
        self.cases = cases
        self.K = K = len(cases)
        self.timing = timing
        self.dt = timing.dt
        self.control_dt = float(control_dt if control_dt is not None else timing.dt)
        self.continuous = mode == "continuous"
        self.euler = integrator == "euler"
        self.record_truth = bool(record_truth)
        self.active = np.ones(K, dtype=np.bool_)
        mass_factors = [None if c.disturbance is None else c.disturbance.mass_factor
                        for c in cases]  # fmt: skip
        self.plant = p = MultibodyPlant([c.uam for c in cases], mass_factors, n_threads)
        nq, nv, n_arm = p.nq, p.nv, p.n_arm
        self.law = law if law is not None else vehicle_law([c.controller for c in cases])
        self.needs_truth = self.law.needs_truth
        self.arm = arm_law if arm_law is not None else arm_law_of(
            [c.arm_controller if n_arm else None for c in cases], n_arm)
        self.refs = ReferenceRows([c.reference for c in cases])
        self.arefs = ArmReferenceRows([c.arm_reference for c in cases], n_arm)
        self.mixer = MixerRows([c.mixer for c in cases], [c.motor_time_constant for c in cases])
        self._mass0 = [float(c.uam.total_mass) for c in cases]
        self.dist = DisturbanceRows([c.disturbance for c in cases], self._mass0)
        z = np.zeros
        self.Q = np.ascontiguousarray(np.stack([np.asarray(c.q0, float) for c in cases]))
        self.V = np.ascontiguousarray(np.stack([np.asarray(c.v0, float) for c in cases]))
        self.XC = self.law.x0()
        self.XA = self.arm.x0()
        n_xc, n_xa = self.XC.shape[1], self.XA.shape[1]
        self.Y, self.REF = z((K, STATE_SIZE)), z((K, REF_SIZE))
        self.AREF = z((K, 3 * n_arm))
        self.TR = np.full((K, TRUTH_SIZE), np.nan)
        self.TRC = np.full((K, TRUTH_SIZE), np.nan)  # the truth the oracle reads
        self.TR_last = np.full((K, TRUTH_SIZE), np.nan)
        self.has_last = np.zeros(K, dtype=np.bool_)
        self.CMD, self.XCD, self.XAD = z((K, CMD_SIZE)), z((K, n_xc)), z((K, n_xa))
        self.IN = z((K, input_size(n_arm)))
        self.IN_CTRL = z((K, input_size(n_arm)))
        self.REAL = self.IN[:, IN_CMD : IN_CMD + 4]
        self.WEXT = self.IN[:, IN_WEXT : IN_WEXT + 6]
        self.TARM = self.IN[:, IN_ARM:]
        self.ROT = z((K, self.mixer.rot_size))
        self.TAU, self.A, self.ZERO_A = z((K, nv)), p.accel_buffer(), z((K, nv))
        self.QS, self.VS, self.W = z((K, nq)), z((K, nv)), z((K, p.n_ws))
        self.XCS, self.XCSUM = z((K, n_xc)), z((K, n_xc))
        self.XAS, self.XASUM = z((K, n_xa)), z((K, n_xa))
        self.LYA = np.full(K, np.nan)
        self.PAY = z((K, 8))
        self.MASS, self.RNEA = z((K, MASS_ROW_SIZE)), z((K, nv))
        self.CODE = z(K, dtype=np.int64)
        self.BOUNDS = np.array(
            [[c.max_position_m, math.cos(math.radians(c.max_tilt_deg))] for c in cases]
        )
        self._ee = [None if c.uam.ee_frame is None else c.uam.ee_frame_id() for c in cases]
        self._has_payload = [c.payload is not None for c in cases]
        self.held = np.zeros(K, dtype=np.bool_)
        self._rest = [None if c.payload is None else np.array(c.payload.start_pose_world, float)
                      for c in cases]  # fmt: skip
        self._events: list[list[dict]] = [[] for _ in range(K)]
        self._schedule: dict[int, list[tuple[int, str]]] = {}
        for j, c in enumerate(cases):
            if c.payload is None:
                continue
            for kind, te in (("grasp", c.payload.grasp_time), ("release", c.payload.release_time)):
                ks = _event_step(float(te), self.dt, timing.n_steps)
                if ks is not None:
                    self._schedule.setdefault(ks, []).append((j, kind))
        self.fields = result_fields(
            nq, nv, self.mixer.n_rot, n_xc, truth=self.record_truth,
            ee=any(e is not None for e in self._ee), payload=any(self._has_payload),
        )  # fmt: skip
        self.recorder = Recorder(self.fields, timing.n_out, K, FIELD_IDS)
        self._any_fk = any(e is not None for e in self._ee)
        self._payload_vehicles = [j for j in range(K) if self._has_payload[j]]
        # compiled FK of the end effector, one chain per UAM; others by Pinocchio's FK
        self.FRAME = z((K, 12))
        chains: dict[str, list] = {}
        self._fk_chains, self._fk_python = [], []
        for j, c in enumerate(cases):
            if self._ee[j] is None:
                continue
            key = c.uam.urdf
            if key not in chains:
                chains[key] = [frame_chain(c.uam.model, self._ee[j]), np.zeros(K, np.bool_)]
            if chains[key][0] is None:
                self._fk_python.append(j)
            else:
                chains[key][1][j] = True
        self._fk_chains = [(chain, mask) for chain, mask in chains.values() if chain is not None]
        self._y_t = math.nan  # Y (and REF, AREF) hold the state at this time
        self._stage1 = False  # A holds a(t, Q, V) with this step's inputs
        self._tv = p.time_varying or self.dist.any_varying  # inputs or models vary with t
        # the hot calls with their arguments, bound once (the arrays live as long as the
        # system): ``uam_pin.jit.bound`` resolves each compiled kernel for its argument
        # types, so a call skips numba's dispatch
        common = (p.layout, p.nxi)
        self._tau_calls = {
            id(Q): _bound_call(stage_kernel, 1, self.dt, *common, Q, V, self.A, self.W,
                               self.QS, self.VS, self.IN, self.TAU, self.active)
            for Q, V in ((self.Q, self.V), (self.QS, self.VS))
        }  # fmt: skip
        self._aba = {id(self.Q): p.bind_aba(self.Q, self.V, self.TAU, self.A),
                     id(self.QS): p.bind_aba(self.QS, self.VS, self.TAU, self.A)}  # fmt: skip
        self._stage_calls = [
            (s, *_bound_call(stage_kernel, s, self.dt, *common, self.Q, self.V, self.A, self.W,
                             self.QS, self.VS, self.IN, self.TAU, self.active))
            for s in (2, 3, 4)
        ]  # fmt: skip
        self._finish_call = _bound_call(
            finish_kernel, self.euler, self.dt, *common, self.Q, self.V, self.A, self.W,
            self.VS, self.XC, self.BOUNDS, self.CODE, self.active)  # fmt: skip
        self._rows_call = _bound_call(state_rows_from_pin, self.Q, self.V, self.Y, self.active)
        self._ref_call = _bound_t(self.refs.call(self.REF, self.active))
        self._aref_call = _bound_t(self.arefs.call(self.AREF, self.active))
        # the sampled control step after the laws: the mixer, the Euler step of XC and XA
        # and the stage-1 force, in one kernel (``actuate``; called as fn(update, *args))
        _, mix_args = self.mixer.call(self.CMD, self.REAL, self.ROT, self.control_dt,
                                      self.active, True)  # fmt: skip
        act_args = (*mix_args[:-1], self.XC, self.XCD, self.XA, self.XAD, self.Q, self.IN,
                    self.TAU, self.active)  # fmt: skip
        self._actuate_call = (bound(actuate, True, *act_args), act_args)
        self._tau1 = False  # TAU holds the stage-1 force at (Q, inputs of now)
        self._law_calls: dict[tuple, tuple] = {}
        self._projections = [_bound_t(c) for c in (self.law.project_call(self.XC, self.active),
                                                   self.arm.project_call(self.XA, self.active))
                             if c]  # fmt: skip
        rec = self.recorder
        rec_args = (rec.REC, rec.offsets, rec.n_rec, self.Q, self.V, self.Y, self.REF, self.CMD,
                    self.IN, self.ROT, self.AREF, self.TR, self.LYA, self.A, self.FRAME,
                    self.PAY, self.XC, self.active)  # fmt: skip
        self._record_call = (bound(record_kernel, 0, *rec_args), rec_args)  # fn(i, *args)
        self._lyapunov_call = _bound_t(self.law.lyapunov_call(
            self.XC, self.Y, self.REF, self.TR, self.LYA, self.active))  # fmt: skip
        self._fk_calls = []
        for chain, members in self._fk_chains:
            mask = self.active if members.all() else np.zeros(K, dtype=np.bool_)
            args = (self.Q, *chain, self.FRAME, mask)
            self._fk_calls.append((bound(frame_rows, *args), args, members))
        self.has_events = bool(self._schedule)
        #: rotor thrust commands (K, n_rot) [N] that replace the allocation, or None
        self._rotors = getattr(self.law, "rotors", None)
        # the sampled control step of a batch without an oracle, its calls in a row
        self._plan = None
        plain = self._rotors is None and not self.continuous and not self.needs_truth
        if plain and self._ref_call is not None and (
            self._aref_call is not None or not self.arefs.any
        ):
            aref = self._aref_call or (None, ())
            self._plan = (*self._rows_call, *self._ref_call, *aref,
                          *self._law_pair(self.Q, self.V, self.XC, self.XA, self.TR_last),
                          *self._actuate_call, tuple(self._projections))  # fmt: skip
            # the step then also writes the state rows of the new state (finish_observe)
            self._finish_call = _bound_call(
                finish_observe, self.euler, self.dt, *common, self.Q, self.V, self.A, self.W,
                self.VS, self.XC, self.BOUNDS, self.CODE, self.Y, self.active)  # fmt: skip
        self._y_fresh = False  # Y holds the rows of (Q, V) (finish_observe)
        self.dist.fill(0.0, self.WEXT, self.active)  # the constant wrenches, once
        #: the step at which each vehicle's episode began (``restart``); None: all at 0
        self.EPOCH: np.ndarray | None = None
        self._clock = z(K)
        self._every = np.ones(K, dtype=np.bool_)

    # ---------------------------------------------------------------- pieces
    def _accel(self, t, Q, V) -> None:
        """A = a(t, Q, V) with the held inputs (the disturbance and models at t)."""
        if self._tv:
            self.dist.fill(t, self.WEXT, self.active)
            self.plant.apply_time(t)
        if not (self._tau1 and Q is self.Q):
            fn, args = self._tau_calls[id(Q)]  # Q is self.Q or self.QS
            fn(*args)
        self._tau1 = False
        self._aba[id(Q)][0]()

    def _truth(self, t, A, TR) -> None:
        """TR = truth at (t, Q, V, A) (models and external wrench at t)."""
        self.plant.apply_time(t)
        self.dist.fill(t, self.WEXT, self.active)
        self.plant.truth(self.Q, self.V, A, self.WEXT, TR, self.MASS, self.RNEA, self.active)

    def _times(self, t: float):
        """Each vehicle's episode time at the loop's t = k dt, (k - EPOCH) dt (the bits of
        a fresh run's k' dt), or None while no vehicle restarted."""
        if self.EPOCH is None:
            return None
        np.multiply(int(round(t / self.dt)) - self.EPOCH, self.dt, out=self._clock)
        return self._clock

    def _references(self, t, active) -> None:
        """REF and AREF at t (one bound kernel each when the batch has one of each and no
        vehicle restarted), each vehicle at its own episode time (``_times``)."""
        times = self._times(t)
        if self._ref_call is not None and times is None and active is self.active:
            fn, args = self._ref_call
            fn(t, *args)
        else:
            self.refs.fill(t, self.REF, active, times)
        if self._aref_call is not None and times is None and active is self.active:
            fn, args = self._aref_call
            fn(t, *args)
        elif self.arefs.any:
            self.arefs.fill(t, self.AREF, active, times)

    def _observe(self, t, Q, V) -> None:
        state_rows_from_pin(Q, V, self.Y, self.active)
        self._references(t, self.active)

    def observe(self, t: float) -> None:
        """Y, REF and AREF of every vehicle's present state (Q, V) at t, running or frozen
        (what a learning environment observes between two ``Stepper.advance``)."""
        every = self._every
        state_rows_from_pin(self.Q, self.V, self.Y, every)
        self._references(t, every)  # the control step at t reuses these rows
        self._y_t = t
        self._y_fresh = False

    def _law_pair(self, Q, V, XC, XA, TR) -> tuple:
        """The vehicle and arm law calls on these arrays, bound once per combination."""
        key = (id(Q), id(TR))  # the arrays are the system's own
        calls = self._law_calls.get(key)
        if calls is None:
            calls = self._law_calls[key] = (
                *_bound_t(self.law.call(XC, self.Y, self.REF, TR, self.CMD, self.XCD,
                                        self.active)),
                *_bound_t(self.arm.call(XA, Q, V, self.AREF, self.TARM, self.XAD, self.active)),
            )  # fmt: skip
        return calls

    def _laws(self, t, Q, V, XC, XA, TR, lag: bool) -> None:
        """Vehicle law, arm law and mixer at (t, Q, V, XC, XA); Y, REF, AREF at t."""
        fv, av, fa, aa = self._law_pair(Q, V, XC, XA, TR)
        fv(t, *av)
        fa(t, *aa)
        if self._rotors is None:
            self.mixer.mix(self.CMD, self.REAL, self.ROT, self.control_dt, self.active, lag)
        else:
            self.mixer.mix_rotors(self._rotors, self.CMD, self.REAL, self.ROT, self.control_dt,
                                  self.active, lag)  # fmt: skip

    # ---------------------------------------------------------------- the loop's calls
    def events(self, k: int, t: float) -> None:
        """Payload grasp and release scheduled at step k."""
        todo = self._schedule.get(k)
        if not todo:
            return
        for j, kind in todo:
            if not self.active[j]:
                continue
            tj = t if self.EPOCH is None else (k - int(self.EPOCH[j])) * self.dt  # its clock
            if kind == "grasp" and not self.held[j]:
                self.grasp(j, tj)
            elif kind == "release" and self.held[j]:
                self.release(j, tj)
        self._y_t, self._stage1, self._y_fresh = math.nan, False, False

    def control(self, t: float, update: bool) -> None:
        """Measure, evaluate the laws and the mixer; sampled: step XC, XA by Euler."""
        if self._plan is not None:  # sampled, no oracle: the bound calls in a row
            (rows, rows_a, ref, ref_a, aref, aref_a, law, law_a, arm, arm_a, act, act_a,
             projections) = self._plan  # fmt: skip
            if not self._y_fresh:
                rows(*rows_a)
            ref(t, *ref_a)
            if aref is not None:
                aref(t, *aref_a)
            self._y_t = t
            law(t, *law_a)
            arm(t, *arm_a)
            act(update, *act_a)  # mixer, and the Euler step of XC, XA with update
            self._stage1 = False
            if update:
                self._tau1 = not self._tv  # TAU holds the stage-1 force (inputs of now)
                for fn, args in projections:
                    fn(t, *args)
            return
        active = self.active
        fn, args = self._rows_call
        fn(*args)
        self._references(t, active)
        self._y_t = t
        TR = self.TR_last
        if self.needs_truth:
            TR = self.TRC
            TR[:] = self.TR_last
            missing = active & ~self.has_last
            if missing.any():  # the first sample: the truth at rest (v_dot = 0)
                self.plant.apply_time(t)
                self.dist.fill(t, self.WEXT, active)
                self.plant.truth(self.Q, self.V, self.ZERO_A, self.WEXT, TR, self.MASS,
                                 self.RNEA, missing)  # fmt: skip
        self._stage1 = False
        if self.continuous:
            self._laws(t, self.Q, self.V, self.XC, self.XA, TR, True)
            if self.needs_truth:
                self.IN_CTRL[:] = self.IN  # the stages overwrite the inputs
            return
        if self._rotors is None:
            fv, av, fa, aa = self._law_pair(self.Q, self.V, self.XC, self.XA, TR)
            fv(t, *av)
            fa(t, *aa)
            fn, args = self._actuate_call  # mixer, and the Euler step with update
            fn(update, *args)
        else:  # rotor thrust commands (sim.gym's rotor action mode)
            self._laws(t, self.Q, self.V, self.XC, self.XA, TR, True)
            if update:
                sampled_update(self.control_dt, self.XC, self.XCD, self.XA, self.XAD, self.Q,
                               self.IN, self.TAU, self.active)  # fmt: skip
        if update:
            self._tau1 = not self._tv  # TAU holds the stage-1 force (inputs of now)
            for fn, args in self._projections:
                fn(t, *args)

    def record(self, t: float) -> None:
        """One recorded sample of every active vehicle (with a(t) and the truth); nothing
        once the recording is full (a restarted vehicle's episode that runs longer)."""
        active = self.active
        if self.recorder.i >= self.recorder.n_out:
            return
        if self._y_t != t:
            self._observe(t, self.Q, self.V)
            self._y_t = t
        self._accel(t, self.Q, self.V)
        self._stage1 = True
        if self.record_truth or self.needs_truth:
            self._truth(t, self.A, self.TR)
            if self.needs_truth:
                self.TR_last[active] = self.TR[active]
                self.has_last |= active
            if self.record_truth:
                fn, args = self._lyapunov_call
                fn(t, *args)
        if self._any_fk:
            self._kinematics()
        rec = self.recorder
        fn, args = self._record_call
        fn(rec.i, *args)
        rec.advance(t)

    def step(self, k: int, t: float):
        """One physics step of every active vehicle; returns the divergence codes."""
        if self.continuous:
            return self._continuous_step(t)
        if not self._stage1:
            self._accel(t, self.Q, self.V)
        if self._plan is not None and not self._tv and not self.euler:  # the bound calls
            aba = self._aba[id(self.QS)]
            (_, f2, a2), (_, f3, a3), (_, f4, a4) = self._stage_calls
            f2(*a2)
            aba[0]()
            f3(*a3)
            aba[0]()
            f4(*a4)
            aba[0]()
            fn, args = self._finish_call
            n_bad = fn(*args)
            self._y_fresh = True
            return self.CODE if n_bad else None
        if not self.euler:
            aba = self._aba[id(self.QS)]
            for s, fn, args in self._stage_calls:
                if self._tv:
                    ts = t + stage_h(s, self.dt)
                    self.dist.fill(ts, self.WEXT, self.active)
                    self.plant.apply_time(ts)
                fn(*args)
                aba[0]()
        fn, args = self._finish_call
        n_bad = fn(*args)
        self._y_fresh = self._plan is not None
        return self.CODE if n_bad else None

    def _continuous_step(self, t: float):
        p, dt, active = self.plant, self.dt, self.active
        if self.needs_truth:  # stage 1 with the truth the record may just have renewed
            self._observe(t, self.Q, self.V)
            self._laws(t, self.Q, self.V, self.XC, self.XA, self.TR_last, False)
            self._accel(t, self.Q, self.V)
        elif not self._stage1:  # stage 1 is the control step's evaluation
            self._accel(t, self.Q, self.V)
        if not self.euler:
            for s in (2, 3, 4):
                ts = t + stage_h(s, dt)
                rk4_prepare(s, dt, p.layout, p.nxi, self.Q, self.V, self.A, self.W, self.QS,
                            self.VS, active)  # fmt: skip
                z_prepare(s, dt, self.XC, self.XCD, self.XCS, self.XCSUM, active)
                z_prepare(s, dt, self.XA, self.XAD, self.XAS, self.XASUM, active)
                self._observe(ts, self.QS, self.VS)
                self._laws(ts, self.QS, self.VS, self.XCS, self.XAS, self.TR_last, False)
                self._accel(ts, self.QS, self.VS)
        fn, args = self._finish_call
        n_bad = fn(*args)
        ok = active & (self.CODE == 0) if n_bad else active
        if self.euler:
            z_euler(dt, self.XC, self.XCD, ok)
            z_euler(dt, self.XA, self.XAD, ok)
        else:
            z_finish(dt, self.XC, self.XCD, self.XCSUM, ok)
            z_finish(dt, self.XA, self.XAD, self.XASUM, ok)
        self.law.project(t + dt, self.XC, ok)
        if self.XA.shape[1]:
            self.arm.project(t + dt, self.XA, ok)
        return self.CODE if n_bad else None

    def after_step(self, k: int, t: float) -> None:
        """The oracle's truth of the new state (one sample old at the next control)."""
        self._y_t, self._stage1 = math.nan, False
        if self.needs_truth and k % self.timing.ctrl_every == 0:
            if self.continuous:
                self.IN[:] = self.IN_CTRL
            self._accel(t, self.Q, self.V)  # the inputs and disturbance of t, as Simulator
            self._truth(t + self.dt, self.A, self.TR_last)
            self.has_last |= self.active

    def final_codes(self) -> np.ndarray:
        check_kernel(self.Q, self.V, self.XC, self.BOUNDS, self.CODE, self.active)
        return np.where(self.active, self.CODE, 0)

    def reason(self, j: int, code: int) -> str:
        c = self.cases[j]
        tilt = math.degrees(math.acos(math.cos(math.radians(c.max_tilt_deg))))
        return DIVERGENCE_REASONS[code].format(max_position_m=c.max_position_m, max_tilt_deg=tilt)

    def events_log(self) -> list[list[dict]]:
        return self._events

    def live_extras(self) -> dict:
        return {"thrust": float(self.IN[0, IN_CMD])}

    # ---------------------------------------------------------------- restart
    def restart(self, j: int, k: int, q0, v0, *, controller=None, disturbance=None,
                payload=None, held_mass=None) -> None:  # fmt: skip
        """Vehicle j starts a new episode at step k of the running batch (a learning
        environment's reset; ``sim.core.loop.Stepper.restart`` revives it in the loop).

        From then on its references, arm references and payload events run on its own
        clock, (k' - k) dt at step k' (``_times``), so the episode is bitwise a fresh run
        of that vehicle. Its state is (q0, v0), its controller state the controller's
        ``x0()``, its arm controller's too, its motors start over and any held mass is
        let go.

        Args:
            controller: a new vehicle controller of the same kind (other gains, initial
                estimates), or None to keep the present one.
            disturbance: a constant ``sim.core.disturbances.Disturbance`` (or None: keep).
            payload: new ``PayloadEvents`` for a vehicle that has a payload (another
                cube mass), or None to keep.
            held_mass: (mass [kg], inertia about its centre (3, 3) [kg m^2], centre (3,)
                [m] in the end-effector frame) held from the start, or None.

        Raises:
            InputError: continuous mode, a time-varying disturbance or model (their
                time is the batch's, not the vehicle's), or a payload on a vehicle that
                has none.
        """
        c = self.cases[j]
        if self.continuous:
            raise InputError("restart: a vehicle restarts in sampled mode only")
        if disturbance is not None:
            self.dist.set(j, disturbance, self.WEXT)
        if self.dist.varying[j] or self.plant.mass_factors[j] is not None:
            raise InputError("restart: the vehicle's disturbance varies with time; a "
                             "restarted vehicle takes constant disturbances")  # fmt: skip
        if payload is not None:
            if c.payload is None:
                raise InputError("restart: payload given for a vehicle without one")
            c.payload = payload
        if self.EPOCH is None:
            self.EPOCH = np.zeros(self.K, dtype=np.int64)
        self.EPOCH[j] = k
        self.Q[j], self.V[j] = q0, v0
        if controller is not None:
            self.law.set_controller(j, controller)
        self.XC[j] = self.law.x0_row(j)
        self.XA[j] = self.arm.x0_row(j)
        self.mixer.reset(j)
        self.plant.detach(j)
        self.held[j] = False
        mass = self._mass0[j]
        if held_mass is not None and self._ee[j] is not None:
            m, inertia, com = held_mass
            self.plant.attach(j, float(m), inertia, com, self._ee[j])
            mass += float(m)
        self.dist.set_mass(j, mass)
        if c.payload is not None:
            self._rest[j] = np.array(c.payload.start_pose_world, float)
            self._schedule = {ks: [e for e in todo if e[0] != j]
                              for ks, todo in self._schedule.items()}  # fmt: skip
            for kind, te in (("grasp", c.payload.grasp_time), ("release", c.payload.release_time)):
                ks = _event_step(float(te), self.dt, sys.maxsize)
                if ks is not None:
                    self._schedule.setdefault(k + ks, []).append((j, kind))
        self._events[j] = []
        self.TR_last[j] = np.nan
        self.has_last[j] = False
        self.CODE[j] = 0
        self.refs.invalidate()
        self.arefs.invalidate()
        self._y_t, self._stage1, self._tau1, self._y_fresh = math.nan, False, False, False
        self._plan = None  # its references run on its own clock from now on (_references)

    # ---------------------------------------------------------------- payload, kinematics
    def _held_pose(self, j: int, oMf) -> np.ndarray:
        pl = self.cases[j].payload
        return pin.SE3ToXYZQUAT(oMf * pin.SE3(pl.com_rotation_in_ee, pl.com_in_ee))

    def _kinematics(self) -> None:
        """The end effector's world position (and a held payload's pose) of each vehicle."""
        active = self.active
        for fn, args, members in self._fk_calls:
            mask = args[-1]
            if mask is not active:
                np.logical_and(members, active, out=mask)
            fn(*args)
        for j in self._fk_python:
            if active[j]:
                oMf = self.plant.frame_placement(j, self.Q[j], self._ee[j])
                self.FRAME[j, 0:3] = oMf.translation
                self.FRAME[j, 3:12] = oMf.rotation.reshape(9)
        for j in self._payload_vehicles:
            if active[j]:
                if self.held[j]:
                    oMf = pin.SE3(self.FRAME[j, 3:12].reshape(3, 3), self.FRAME[j, 0:3])
                    self.PAY[j, 0:7] = self._held_pose(j, oMf)
                else:
                    self.PAY[j, 0:7] = self._rest[j]
                self.PAY[j, 7] = 1.0 if self.held[j] else 0.0

    def grasp(self, j: int, t: float) -> None:
        """Vehicle j grasps its payload (at rest, perfectly inelastic): v+ = M+^-1 M- v-."""
        pl, c = self.cases[j].payload, self.cases[j]
        self.plant.apply_time(t)
        M_before = self.plant.mass_matrix(j, self.Q[j])
        R = pl.com_rotation_in_ee
        self.plant.attach(j, pl.mass, R @ pl.inertia_com @ R.T, pl.com_in_ee, self._ee[j])
        self.plant.apply_time(t)
        M_after = self.plant.mass_matrix(j, self.Q[j])
        self.V[j] = np.linalg.solve(M_after, M_before @ self.V[j])
        self.held[j] = True
        self.dist.set_mass(j, float(c.uam.total_mass) + pl.mass)
        self._events[j].append({"t": t, "event": "grasp"})

    def release(self, j: int, t: float) -> None:
        """Vehicle j releases its payload, which comes to rest at its table height."""
        pl = self.cases[j].payload
        pose = self._held_pose(j, self.plant.frame_placement(j, self.Q[j], self._ee[j]))
        rest = pose.copy()
        rest[2] = pl.rest_height_world
        yaw = pin.rpy.matrixToRpy(pin.Quaternion(pose[6], *pose[3:6]).toRotationMatrix())[2]
        rest[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(0.0, 0.0, yaw)).coeffs()
        self._rest[j] = rest
        self.plant.detach(j)
        self.held[j] = False
        self.dist.set_mass(j, self._mass0[j])
        self._events[j].append({"t": t, "event": "release"})

    # ---------------------------------------------------------------- results
    def case_arrays(self, j: int) -> dict[str, np.ndarray]:
        """Vehicle j's result.npz arrays (today's names, ``est_*`` from its states)."""
        skip = ["xc"]
        if self._ee[j] is None:
            skip.append("ee_world")
        if not self._has_payload[j]:
            skip += ["payload_world", "payload_attached"]
        out = self.recorder.case_arrays(j, tuple(skip))
        xc = self.recorder.column(j, "xc")
        for name, value in self.law.estimates(j, xc).items():
            out[f"est_{name}"] = value
        return out


@dataclass
class CaseResult:
    """One vehicle of a batch: its arrays (today's result.npz content) and how it ended."""

    arrays: dict[str, np.ndarray]
    status: RunStatus
    reason: str
    t_end: float
    steps: int
    events: list
    wall_time_s: float  # of the chunk it ran in
    index: int = 0
    batch_size: int = 1  # vehicles of that chunk
    model_groups: int = 1  # the most model groups of its chunk at one time
    setup: object = None  # the UamCase it ran


def run_cases(cases: list[UamCase], timing: Timing, *, mode="sampled", integrator="rk4",
              control_dt=None, record_truth=True, n_threads=1, progress=None,
              live=None, sink=None) -> list[CaseResult]:  # fmt: skip
    """One lockstep batch of prepared vehicles (``sim.app.batch.run_batch`` builds them
    from configs and splits them into such batches).

    Args:
        cases: the vehicles, all able to share ``timing``, mode and integrator.
        control_dt: the controller period [s] (default dt).
        record_truth: record truth_m, truth_J, truth_d_f, truth_d_tau and lyapunov.
        n_threads: threads of Pinocchio's ABA/RNEA pools.
        progress, live: as ``sim.core.loop.run_loop``.
        sink: optional callable(j, CaseResult): each case's arrays are cut out of the
            recording and handed over one at a time (then the list returned is empty).
    """
    system = UamClosedLoop(
        list(cases), timing, mode=mode, integrator=integrator, control_dt=control_dt,
        record_truth=record_truth, n_threads=n_threads,
    )  # fmt: skip
    res = run_loop(system, timing, progress=progress, live=live)
    n_groups = system.plant.max_groups
    out = []
    for j in range(system.K):
        case = CaseResult(
            arrays=system.case_arrays(j), status=res.status[j], reason=res.reason[j],
            t_end=float(res.t_end[j]), steps=int(res.steps[j]), events=res.events[j],
            wall_time_s=res.wall_time_s, index=j, batch_size=system.K, model_groups=n_groups,
            setup=cases[j],
        )  # fmt: skip
        if sink is None:
            out.append(case)
        else:
            sink(j, case)
    return out
