"""K IBVS vehicles (Ch. 3) in closed loop on the multibody plant, their camera a sensor.

The system that ``sim.core.loop.run_loop`` steps for the image-based visual servoing
of Ch. 3 (:func:`run_ibvs_cases`): the bare IBVS vehicle of Table 3.2 on
``sim.plants.multibody.MultibodyPlant``, the compiled IBVS law
(``controllers.ibvs.BATCH_LAW``, an ``ImageFeatureBatchLaw``) in continuous execution
(its states in the RK4, as the thesis's Simulink model), and the camera as a sensor.

A control step (every physics step) is, per batch:

1. the sensor stage (``sensor.sense(t, Q, V, Y, active)``, injected: the camera and
   attitude sampling of ``sim.vision.sensors``): features at 21.7 Hz and the
   outer-loop attitude at 93.9 Hz, zero-order hold, Table 3.1 noise, into the
   measurement rows ``Y`` (``controllers.ibvs.IBVS_MEAS_S``, ``IBVS_MEAS_ETA_OUTER``);
   a vehicle whose target left the image ends ``target_lost``;
2. the inner-loop rows (``IBVS_MEAS_ETA``, ``IBVS_MEAS_ETA_DOT``) of (Q, V): the
   autopilot's IMU, which the PID reads at every RK4 stage (:func:`inner_rows`);
3. the pitch reference theta*(t) (injected rows, held over the step);
4. the law; 5. the inputs (:func:`ibvs_inputs`): thrust ``u = K_T f_T`` along +z FLU,
   the torque (clipped to ``tau_max_frd`` when given), and the disturbance of eq.
   2.22a, ``m R_z(psi) delta^v`` in NED with psi the stage's yaw.

A physics step is RK4 on the manifold; each of stages 2-4 is one compiled call
(:func:`ibvs_stage`: the stage state and its inner rows), the law, one call for the
inputs and generalized force, and one ABA (WORLD). Recorded at the output rate:
q, v, the measurement rows, the command rows, the applied (u, tau) and the law's
states; the signals of a run (true features, footprint, errors) are made from
them afterwards (``sim.scenarios.ibvs_build``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controllers.ibvs import (
    IBVS_CMD_F_T,
    IBVS_CMD_SIZE,
    IBVS_CMD_TAU,
    IBVS_MEAS_ETA,
    IBVS_MEAS_ETA_DOT,
    IBVS_MEAS_ETA_OUTER,
    IBVS_MEAS_S,
    IBVS_MEAS_SIZE,
    IBVS_REF_SIZE,
    IbvsMeasurement,
)
from sim.core.disturbances import virtual_frame_force
from sim.core.integrators import rk4_prepare_row, stage_h, z_finish, z_prepare
from sim.core.loop import Timing, run_loop
from sim.core.providers import KernelRows
from sim.core.recorder import Field, Recorder
from sim.core.status import RunStatus
from sim.plants.multibody import (
    DIVERGENCE_REASONS,
    IN_CMD,
    IN_WEXT,
    MultibodyPlant,
    check_kernel,
    finish_kernel,
    input_size,
    tau_row,
)
from uam_pin.errors import VisionError
from uam_pin.frames import state_row_from_pin
from uam_pin.jit import bound, njit
from uam_pin.rotations import W_inv_times, euler_trig
from uam_pin.types import STATE_ETA, STATE_OMEGA, STATE_P, STATE_R, STATE_SIZE

__all__ = ["IbvsCase", "IbvsClosedLoop", "IbvsCaseResult", "run_ibvs_cases", "inner_rows",
           "ibvs_inputs", "ibvs_stage", "TARGET_LOST", "ACT_SIZE"]  # fmt: skip

#: The code of a vehicle whose target left the image (the sensor's; divergence codes
#: are ``sim.plants.multibody.DIVERGENCE_REASONS``).
TARGET_LOST = 9
#: Columns of the actuation row: K_T [N], m [kg], delta^v (3) [m/s^2], tau_max_frd (3)
#: [N m] (inf: no clip).
ACT_K_T, ACT_M, ACT_DELTA, ACT_TAU_MAX, ACT_SIZE = 0, 1, 2, 5, 8


@dataclass
class IbvsCase:
    """One IBVS vehicle of a batch.

    Attributes:
        uam: the bare IBVS vehicle (``UAM.load(vehicle="ibvs", arm=None)``).
        controller: a ``controllers.ibvs.IbvsController`` (its gains are its row).
        sensor: its camera and attitude sensing (``sim.vision.sensors.IbvsSensors``:
            ``update(t, p_ned, R_ned_frd, eta)``, ``next_sample_time``), seeded.
        pitch: the pitch reference, an object with ``params()`` and ``batch_kernel()``
            (``sim.vision.closed_loop.PitchProfile``) or a callable t -> theta* [rad].
        q0, v0: the initial state (Pinocchio).
        K_T: thrust constant [N] (u = K_T f_T); delta_v: (3,) disturbance in the
            virtual-camera frame [m/s^2] (eq. 2.22a); mass: the vehicle's mass [kg];
        tau_max_frd: optional (3,) per-axis torque limits [N m].
        max_position_m: divergence bound on |p| [m].
    """

    uam: object
    controller: object
    sensor: object
    pitch: object
    q0: np.ndarray
    v0: np.ndarray
    K_T: float
    delta_v: tuple
    mass: float
    tau_max_frd: tuple | None = None
    max_position_m: float = 1e4


# ------------------------------------------------------------------------- kernels
@njit(cache=True)
def inner_rows(Q, V, YS, Y, active):
    """The inner loop's attitude (phi, theta, psi) [rad] and Euler rates W^-1 omega
    [rad/s] (eq. 2.4) of (Q, V) into the measurement rows Y; YS (K, STATE_SIZE) is the
    state row work array (``uam_pin.frames.state_row_from_pin``)."""
    for k in range(Q.shape[0]):
        if active[k]:
            ys, y = YS[k], Y[k]
            state_row_from_pin(Q[k], V[k], ys)
            phi, theta = ys[STATE_ETA], ys[STATE_ETA + 1]
            w = euler_trig(phi, theta)
            rates = W_inv_times(w, (ys[STATE_OMEGA], ys[STATE_OMEGA + 1], ys[STATE_OMEGA + 2]))
            for j in range(3):
                y[IBVS_MEAS_ETA + j] = ys[STATE_ETA + j]
                y[IBVS_MEAS_ETA_DOT + j] = rates[j]


@njit(cache=True)
def ibvs_inputs(CMD, Y, ACT, Q, IN, TAU, active):
    """The plant inputs of the IBVS command rows (module docstring) and their generalized
    force TAU at Q (``sim.plants.multibody.tau_row``)."""
    for k in range(Q.shape[0]):
        if not active[k]:
            continue
        a, c, inp = ACT[k], CMD[k], IN[k]
        inp[IN_CMD] = a[ACT_K_T] * c[IBVS_CMD_F_T]
        for j in range(3):  # np.clip(tau, -tau_max, tau_max)
            x = c[IBVS_CMD_TAU + j]
            lim = a[ACT_TAU_MAX + j]
            if x < -lim:
                x = -lim
            if x > lim:
                x = lim
            inp[IN_CMD + 1 + j] = x
        f = virtual_frame_force(a[ACT_M], Y[k, IBVS_MEAS_ETA + 2], a[ACT_DELTA],
                                a[ACT_DELTA + 1], a[ACT_DELTA + 2])  # fmt: skip
        for j in range(3):
            inp[IN_WEXT + j] = f[j]
            inp[IN_WEXT + 3 + j] = 0.0
        tau_row(Q[k], inp, TAU[k])


@njit(cache=True)
def ibvs_stage(s, dt, layout, nxi, Q, V, A, W, QS, VS, XC, XCD, XCS, XCSUM, YS, Y, active):
    """RK4 stage s (2..4): the stage state (QS, VS) and XCS from stage s - 1, and its
    inner-loop rows."""
    for k in range(Q.shape[0]):
        if active[k]:
            rk4_prepare_row(s, dt, layout, nxi, Q[k], V[k], A[k], W[k], QS[k], VS[k])
    z_prepare(s, dt, XC, XCD, XCS, XCSUM, active)
    inner_rows(QS, VS, YS, Y, active)


@njit(cache=True)
def end_rows(CODE, run, ENDED):
    """Vehicles of ``run`` with a code end: ENDED[k] = CODE[k], run[k] = False; how many."""
    n = 0
    for k in range(CODE.shape[0]):
        if run[k] and CODE[k] != 0:
            ENDED[k] = CODE[k]
            run[k] = False
            n += 1
    return n


@njit(cache=True)
def _record(i, REC, Q, V, Y, CMD, IN, XC, active):
    """Sample i: [q, v, y, cmd, u and tau applied, xc] of every active vehicle."""
    for k in range(Q.shape[0]):
        if not active[k]:
            continue
        r, o = REC[i, k], 0
        for row, n in ((Q[k], Q.shape[1]), (V[k], V.shape[1]), (Y[k], Y.shape[1]),
                       (CMD[k], CMD.shape[1]), (IN[k], 4), (XC[k], XC.shape[1])):  # fmt: skip
            for j in range(n):
                r[o + j] = row[j]
            o += n


def _fields(nq: int, nv: int, n_xc: int) -> list[Field]:
    return [Field("t"), Field("q", (nq,)), Field("v", (nv,)), Field("y", (IBVS_MEAS_SIZE,)),
            Field("cmd", (IBVS_CMD_SIZE,)), Field("inputs", (4,)), Field("xc", (n_xc,))]


class _PlainPitch:
    """A pitch reference given as a callable t -> theta* [rad] (Python, vehicle by vehicle)."""

    def __init__(self, fn):
        self.fn = fn

    def batch_kernel(self):
        return None


# ------------------------------------------------------------------------- the system
class IbvsClosedLoop:
    """The system of ``run_loop`` for K IBVS vehicles (module docstring).

    Raises:
        VisionError: a target line is outside the image at a vehicle's initial pose.
    """

    continuous = True
    has_events = False

    def __init__(self, cases: list[IbvsCase], timing: Timing, *, n_threads: int = 1):
        self.cases = cases
        self.K = K = len(cases)
        self.timing = timing
        self.dt = timing.dt
        self.active = np.ones(K, dtype=np.bool_)
        self.plant = p = MultibodyPlant([c.uam for c in cases], None, n_threads)
        nq, nv = p.nq, p.nv
        z = np.zeros
        self.Q = np.ascontiguousarray(np.stack([np.asarray(c.q0, float) for c in cases]))
        self.V = np.ascontiguousarray(np.stack([np.asarray(c.v0, float) for c in cases]))
        self.law = cases[0].controller.batch_law()
        self.P = np.ascontiguousarray(np.stack([c.controller.params() for c in cases]))
        self.Y, self.YS = z((K, IBVS_MEAS_SIZE)), z((K, STATE_SIZE))
        self.REF, self.CMD = z((K, IBVS_REF_SIZE)), z((K, IBVS_CMD_SIZE))
        self.IN = z((K, input_size(0)))
        self.ACT = z((K, ACT_SIZE))
        for k, c in enumerate(cases):
            lim = np.full(3, np.inf) if c.tau_max_frd is None else np.asarray(c.tau_max_frd)
            self.ACT[k] = [c.K_T, c.mass, *np.asarray(c.delta_v, float), *lim]
        self.pitch = KernelRows([c.pitch if callable(getattr(c.pitch, "batch_kernel", None))
                                 else _PlainPitch(c.pitch) for c in cases])  # fmt: skip
        self.sensors = [c.sensor for c in cases]
        self.TAU, self.A = z((K, nv)), p.accel_buffer()
        self.QS, self.VS, self.W = z((K, nq)), z((K, nv)), z((K, p.n_ws))
        self.CODE = z(K, dtype=np.int64)
        self.ENDED = z(K, dtype=np.int64)  # the codes of the vehicles a control step ends
        self.run = np.ones(K, dtype=np.bool_)  # the vehicles a control step goes on with
        self.BOUNDS = np.array([[c.max_position_m, -1.0] for c in cases])  # no tilt bound
        # the first samples (t = 0) and the law's initial states from them
        inner_rows(self.Q, self.V, self.YS, self.Y, self.active)
        if self._sense(0.0):
            j = int(np.flatnonzero(self.ENDED)[0])
            raise VisionError(f"ibvs: a target line is outside the image at the initial pose "
                              f"of vehicle {j} (q0 = {self.Q[j].round(4).tolist()})")  # fmt: skip
        y = self.Y
        self.XC = np.ascontiguousarray(np.stack([
            np.asarray(c.controller.x0(IbvsMeasurement(
                y[k, IBVS_MEAS_S : IBVS_MEAS_S + 3].copy(),
                y[k, IBVS_MEAS_ETA_OUTER : IBVS_MEAS_ETA_OUTER + 3].copy(),
                y[k, IBVS_MEAS_ETA : IBVS_MEAS_ETA + 3].copy(),
                y[k, IBVS_MEAS_ETA_DOT : IBVS_MEAS_ETA_DOT + 3].copy())), float)
            for k, c in enumerate(cases)]))  # fmt: skip
        n_xc = self.XC.shape[1]
        self.XCD, self.XCS, self.XCSUM = z((K, n_xc)), z((K, n_xc)), z((K, n_xc))
        self.fields = _fields(nq, nv, n_xc)
        self.recorder = Recorder(self.fields, timing.n_out, K, {})
        # the hot calls, bound once
        common = (p.layout, p.nxi)
        act, run = self.active, self.run  # the step's mask, the control step's
        self._law = (bound(self.law.evaluate, 0.0, self.XC, self.Y, self.REF, self.P, self.CMD,
                           self.XCD, run), (self.XC, self.Y, self.REF, self.P, self.CMD, self.XCD,
                                            run))  # fmt: skip
        self._law_stage = (bound(self.law.evaluate, 0.0, self.XCS, self.Y, self.REF, self.P,
                                 self.CMD, self.XCD, act),
                           (self.XCS, self.Y, self.REF, self.P, self.CMD, self.XCD, act))
        self._inputs = {id(Q): (bound(ibvs_inputs, self.CMD, self.Y, self.ACT, Q, self.IN,
                                      self.TAU, mask), (self.CMD, self.Y, self.ACT, Q, self.IN,
                                                        self.TAU, mask))
                        for Q, mask in ((self.Q, run), (self.QS, act))}  # fmt: skip
        self._inner = (bound(inner_rows, self.Q, self.V, self.YS, self.Y, run),
                       (self.Q, self.V, self.YS, self.Y, run))
        self._stages = [(s, bound(ibvs_stage, s, self.dt, *common, self.Q, self.V, self.A,
                                  self.W, self.QS, self.VS, self.XC, self.XCD, self.XCS,
                                  self.XCSUM, self.YS, self.Y, act),
                         (s, self.dt, *common, self.Q, self.V, self.A, self.W, self.QS,
                          self.VS, self.XC, self.XCD, self.XCS, self.XCSUM, self.YS, self.Y,
                          act)) for s in (2, 3, 4)]  # fmt: skip
        self._aba = {id(self.Q): p.bind_aba(self.Q, self.V, self.TAU, self.A),
                     id(self.QS): p.bind_aba(self.QS, self.VS, self.TAU, self.A)}  # fmt: skip
        self._finish = (False, self.dt, *common, self.Q, self.V, self.A, self.W, self.VS,
                        self.XC, self.BOUNDS, self.CODE, act)  # fmt: skip
        self._pitch_call = self.pitch.call(self.REF, run)
        rec = self.recorder
        self._rec = (rec.REC, self.Q, self.V, self.Y, self.CMD, self.IN, self.XC, act)

    # ---------------------------------------------------------------- pieces
    def _sense(self, t: float) -> int:
        """The camera and attitude samples due at t (the sensor stage) of the vehicles in
        ``run``; a vehicle whose target left the image ends (ENDED, TARGET_LOST). Returns
        how many ended."""
        n = 0
        run = self.run
        for k, sensor in enumerate(self.sensors):
            if not run[k] or t + 1e-9 < sensor.next_sample_time:
                continue
            y, ys = self.Y[k], self.YS[k]  # inner_rows wrote the state row of (q, v) at t
            p_ned = ys[STATE_P : STATE_P + 3].copy()
            R = ys[STATE_R : STATE_R + 9].reshape(3, 3).copy()
            eta = ys[STATE_ETA : STATE_ETA + 3].copy()
            eta_held, feat, _ = sensor.update(t, p_ned, R, eta)
            y[IBVS_MEAS_ETA_OUTER : IBVS_MEAS_ETA_OUTER + 3] = eta_held
            y[IBVS_MEAS_S : IBVS_MEAS_S + 3] = feat.s
            if not feat.visible:
                self.ENDED[k] = TARGET_LOST
                run[k] = False
                n += 1
        return n

    def _pitch(self, t: float) -> None:
        if self._pitch_call is not None:
            fn, args = self._pitch_call
            fn(t, *args)
            return
        self.pitch.run(t, self.REF, self.run)
        for k, obj in self.pitch.python:
            if self.run[k]:
                self.REF[k, 0] = float(obj.fn(t))

    def _forces(self, Q) -> None:
        fn, args = self._inputs[id(Q)]
        fn(*args)
        self._aba[id(Q)][0]()

    # ---------------------------------------------------------------- the loop's calls
    def control(self, t: float, update: bool):
        """Sensor stage, inner rows, pitch reference, law and inputs at (t, Q, V); the codes
        of the vehicles that end here (diverged in the last step, target lost), or None."""
        run = self.run
        np.copyto(run, self.active)
        self.ENDED[:] = 0
        check_kernel(self.Q, self.V, self.XC, self.BOUNDS, self.CODE, run)
        n_end = end_rows(self.CODE, run, self.ENDED)  # diverged: ends before the camera
        fn, args = self._inner
        fn(*args)
        n_end += self._sense(t)
        self._pitch(t)
        fn, args = self._law
        fn(t, *args)
        self._forces(self.Q)  # stage 1: a(t, Q, V)
        return self.ENDED if n_end else None

    def status_of(self, code: int) -> RunStatus:
        return RunStatus.TARGET_LOST if code == TARGET_LOST else RunStatus.DIVERGED

    def reason(self, j: int, code: int) -> str:
        if code == TARGET_LOST:
            return "a line left the image"
        return DIVERGENCE_REASONS[code].format(max_position_m=self.cases[j].max_position_m,
                                               max_tilt_deg=180.0)  # fmt: skip

    def record(self, t: float) -> None:
        rec = self.recorder
        _record(rec.i, *self._rec)
        rec.advance(t, self.active)

    def step(self, k: int, t: float):
        """One RK4 step (continuous: the law's states inside); the divergence codes."""
        aba = self._aba[id(self.QS)]
        law, law_args = self._law_stage
        f_in, in_args = self._inputs[id(self.QS)]
        for s, fn, args in self._stages:
            fn(*args)  # (QS, VS), XCS and the inner rows of stage s
            law(t + stage_h(s, self.dt), *law_args)
            f_in(*in_args)
            aba[0]()
        n_bad = finish_kernel(*self._finish)
        ok = self.active & (self.CODE == 0) if n_bad else self.active
        z_finish(self.dt, self.XC, self.XCD, self.XCSUM, ok)
        return self.CODE if n_bad else None

    def after_step(self, k: int, t: float) -> None:
        pass

    def final_codes(self) -> np.ndarray:
        check_kernel(self.Q, self.V, self.XC, self.BOUNDS, self.CODE, self.active)
        return np.where(self.active, self.CODE, 0)

    def events_log(self) -> list[list[dict]]:
        return [[] for _ in range(self.K)]

    def live_extras(self) -> dict:
        return {"thrust": float(self.IN[0, IN_CMD])}

    def case_arrays(self, j: int) -> dict[str, np.ndarray]:
        """Vehicle j's recorded rows: t, q, v, y, cmd, inputs (u, tau_frd), xc."""
        return self.recorder.case_arrays(j)


@dataclass
class IbvsCaseResult:
    """One IBVS vehicle of a batch: its recorded rows and how it ended."""

    arrays: dict[str, np.ndarray]
    status: RunStatus
    reason: str
    t_end: float
    steps: int
    wall_time_s: float
    index: int = 0
    batch_size: int = 1


def run_ibvs_cases(cases: list[IbvsCase], timing: Timing, *, n_threads: int = 1,
                   progress=None, live=None) -> list[IbvsCaseResult]:  # fmt: skip
    """One lockstep batch of IBVS vehicles on ``run_loop`` (``sim.scenarios.ibvs_build``
    makes them from scenarios)."""
    system = IbvsClosedLoop(list(cases), timing, n_threads=n_threads)
    res = run_loop(system, timing, progress=progress, live=live)
    return [IbvsCaseResult(system.case_arrays(j), res.status[j], res.reason[j],
                           float(res.t_end[j]), int(res.steps[j]), res.wall_time_s, j, system.K)
            for j in range(system.K)]  # fmt: skip

