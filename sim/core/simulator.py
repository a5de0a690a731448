"""The closed-loop simulator: Pinocchio ABA + RK4 on the manifold, controllers, actuators.

Plant (eq. 2.5 on the full multibody): the base gets the realized thrust/torque of
the mixer and the external wrench; the arm joints get the arm controller's
torques. Controllers run **sampled** (zero-order hold at ``control_dt``, their
states stepped at that rate by forward Euler, as flight code does) or
**continuous** (their states inside the same RK4 as the plant).
Recording happens at ``output_rate`` into preallocated arrays.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from sim.core.actuators import MotorLag
from sim.core.integrators import rk4_step_aug
from sim.core.interrupt import STOP
from sim.core.payload import PayloadEvents
from sim.core.recorder import Recorder
from sim.core.status import RunStatus
from uam_pin.frames import T_FLIP, vehicle_state_from_pin
from uam_pin.types import ArmState, Truth

__all__ = ["Simulator", "SimResult"]


@dataclass
class SimResult:
    """What a run produced: arrays at the output rate, status and timing."""

    arrays: dict[str, np.ndarray]
    status: RunStatus
    reason: str = ""
    t_end: float = 0.0
    wall_time_s: float = 0.0
    steps: int = 0
    events: list = field(default_factory=list)


class Simulator:
    """Runs one closed loop.

    Args:
        uam: the ``uam_pin.UAM`` plant.
        controller: a vehicle controller (``controllers.base.Controller``).
        reference: callable t -> ``Reference``.
        mixer: ``sim.core.actuators.Mixer``.
        arm_controller, arm_reference: joint controller and t -> (alpha_d, ad_dot, ad_ddot).
        disturbance: ``sim.core.disturbances.Disturbance`` or None.
        dt, control_dt: physics and control periods [s].
        mode: "sampled" or "continuous"; integrator: "rk4" or "euler".
        output_rate: recording rate [Hz].
        motor_time_constant: first-order rotor lag [s] (0: ideal).
        payload: optional ``PayloadEvents``.
        max_position_m, max_tilt_deg: divergence bounds.
    """

    def __init__(
        self,
        uam,
        controller,
        reference,
        mixer,
        arm_controller=None,
        arm_reference=None,
        disturbance=None,
        *,
        dt=1e-3,
        control_dt=1e-3,
        mode="sampled",
        integrator="rk4",
        output_rate=200.0,
        motor_time_constant=0.0,
        payload: PayloadEvents | None = None,
        max_position_m=100.0,
        max_tilt_deg=90.0,
    ):
        self.uam, self.model = uam, uam.model
        self.data = self.model.createData()
        self.controller, self.reference, self.mixer = controller, reference, mixer
        self.arm_controller, self.arm_reference = arm_controller, arm_reference
        self.disturbance = disturbance
        self.dt, self.control_dt = float(dt), float(control_dt)
        self.ctrl_every = max(1, int(round(self.control_dt / self.dt)))
        self.mode, self.integrator = mode, integrator
        self.output_rate = float(output_rate)
        self.motor_time_constant = float(motor_time_constant)
        self.payload = payload
        self.max_position_m = float(max_position_m)
        self.cos_max_tilt = math.cos(math.radians(max_tilt_deg))
        self.n_arm = uam.n_arm
        self._tau = np.zeros(self.model.nv)
        self._base_inertia0 = pin.Inertia(self.model.inertias[1])
        self._payload_held = False
        self._has_lyapunov = True
        self._last_truth: Truth | None = None
        self._ee_id: int | None = None
        self._last_aref: tuple = (math.nan, None)
        self._constant_wrench = None
        self._has_mass_factor = disturbance is not None and disturbance.mass_factor is not None
        if disturbance is None:
            self._constant_wrench = (np.zeros(3), np.zeros(3))
        elif disturbance.d_f_accel is None:
            self._constant_wrench = disturbance.wrench(0.0, uam.total_mass)

    # ------------------------------------------------------------------ plant
    def _apply_mass_factor(self, t: float) -> None:
        if self.disturbance is None or self.disturbance.mass_factor is None:
            return
        dm = self.uam.vehicle_mass * (self.disturbance.vehicle_mass_factor(t) - 1.0)
        self.model.inertias[1] = self._base_inertia0 + pin.Inertia(
            dm, np.zeros(3), np.zeros((3, 3))
        )

    def _external(self, t: float):
        if self._constant_wrench is not None:
            return self._constant_wrench
        return self.disturbance.wrench(t, self.uam.total_mass)

    def _accel(self, t, q, v, u, tau_frd, tau_arm) -> np.ndarray:
        """Forward dynamics (ABA) with the inputs and the disturbance at time t."""
        if self._has_mass_factor:
            self._apply_mass_factor(t)
        if self._constant_wrench is not None:
            f_ext, tau_ext = self._constant_wrench
        else:
            f_ext, tau_ext = self.disturbance.wrench(t, self.uam.total_mass)
        tau = self._tau
        tau[:6] = self.uam.base_wrench_pin(u, tau_frd, f_ext, tau_ext, q)
        tau[6:] = tau_arm
        return pin.aba(self.model, self.data, q, v, tau).copy()

    def truth(self, t, q, v, a) -> Truth:
        """Ground truth of eq. 2.50 at (q, v, v_dot): m, J_eta_eta, d_f, d_tau."""
        self._apply_mass_factor(t)
        f_ext, tau_ext = self._external(t)
        d_f, d_tau = self.uam.coupling_pin(q, v, a, f_ext, tau_ext)
        M = pin.crba(self.model, self.data, q)  # upper triangle only
        J = M[3:6, 3:6] * _FLIP_SIGNS  # T J_flu T: flip the signs of the off-axis couplings
        J[1, 0], J[2, 0], J[2, 1] = J[0, 1], J[0, 2], J[1, 2]
        return Truth(m=float(M[0, 0]), J=J, d_f=d_f, d_tau=d_tau)

    # ------------------------------------------------------------------ controllers
    def _vehicle_command(self, t, xc, y, truth):
        r = self.reference(t)
        cmd = self.controller.output(t, xc, y, r, truth)
        return r, cmd

    def _arm_torque(self, t, xa, q, v):
        if self.arm_controller is None or self.n_arm == 0:
            return np.zeros(self.n_arm), np.zeros_like(xa)
        state = ArmState(alpha=q[7:], alpha_dot=v[6:])
        aref = self.arm_reference(t)
        self._last_aref = (t, aref)
        tau = self.arm_controller.output(t, xa, state, aref)
        return np.asarray(tau, float), self.arm_controller.derivative(t, xa, state, aref)

    # ------------------------------------------------------------------ payload
    def grasp(self, q, v) -> np.ndarray:
        """Attach the payload: a perfectly inelastic grasp of a body at rest.

        Returns the velocity after it, ``v+ = M+^-1 M- v-`` (the generalized momentum
        ``M v`` is kept). Called by the loop at ``payload.grasp_time``.
        """
        p = self.payload
        M_before = pin.crba(self.model, self.data, q)
        M_before = np.triu(M_before) + np.triu(M_before, 1).T
        R = p.com_rotation_in_ee
        self.uam.attach_payload(p.mass, R @ p.inertia_com @ R.T, p.com_in_ee)
        self._base_inertia0 = pin.Inertia(self.model.inertias[1])
        M_after = pin.crba(self.model, self.data, q)
        M_after = np.triu(M_after) + np.triu(M_after, 1).T
        self._payload_held = True
        return np.linalg.solve(M_after, M_before @ v)

    def release(self) -> None:
        """Detach the payload (called by the loop at ``payload.release_time``)."""
        self.uam.detach_payload()
        self._base_inertia0 = pin.Inertia(self.model.inertias[1])
        self._payload_held = False

    def _payload_pose(self, q, state):
        """World pose [xyz, quat xyzw] of the payload for recording."""
        p = self.payload
        if state == "held":
            pin.framesForwardKinematics(self.model, self.data, q)
            oMf = self.data.oMf[self.uam.ee_frame_id()]
            pose = oMf * pin.SE3(p.com_rotation_in_ee, p.com_in_ee)
            return pin.SE3ToXYZQUAT(pose)
        return self._payload_rest_pose

    def _steps(self, duration: float) -> tuple[int, int, int]:
        """(physics steps, steps per recorded sample, recorded samples) of a run."""
        n_steps = int(round(duration / self.dt))
        out_every = max(1, int(round(1.0 / (self.output_rate * self.dt))))
        return n_steps, out_every, n_steps // out_every + 1

    def recording_size(self, duration: float) -> tuple[int, int]:
        """(samples, bytes) that :meth:`run` would preallocate for ``duration`` [s]."""
        n_out = self._steps(duration)[2]
        per_sample = Recorder.bytes_per_sample(
            self.model.nq,
            self.model.nv,
            self.n_arm,
            self.payload is not None,
            len(self.mixer.rotors.frames),
            len(self.controller.x0()),
        )
        return n_out, n_out * per_sample

    # ------------------------------------------------------------------ main loop
    def run(self, x0_q, x0_v, duration, *, progress=None, live=None) -> SimResult:
        """Simulate from (q0, v0) for ``duration`` seconds.

        Args:
            progress: optional callable(fraction_done) called about 100 times.
            live: optional callable(t, q, extras) called at the recording rate.

        Returns:
            A SimResult whose arrays cover the valid prefix of the run.
        """
        dt = self.dt
        n_steps, out_every, n_out = self._steps(duration)
        q, v = np.array(x0_q, float), np.array(x0_v, float)
        xc = np.array(self.controller.x0(), float)
        xa = (
            np.array(self.arm_controller.x0(), float)
            if self.arm_controller is not None
            else np.zeros(0)
        )
        n_xc = xc.shape[0]
        lag = None
        rec = Recorder(n_out, self.model.nq, self.model.nv, self.n_arm, self.payload is not None)
        if self.payload is not None:
            self._payload_rest_pose = np.array(self.payload.start_pose_world, float)
        events: list = []
        u_cmd, tau_cmd = 0.0, np.zeros(3)
        alloc = self.mixer.allocate(0.0, np.zeros(3))
        tau_arm = np.zeros(self.n_arm)
        truth = None
        status, reason = RunStatus.COMPLETED, ""
        k = 0
        t = 0.0
        started = time.perf_counter()
        report_every = max(1, n_steps // 100)
        needs_truth = getattr(self.controller, "needs_truth", False)
        r_t = math.nan  # the time of the last reference evaluation
        continuous = self.mode == "continuous"
        ctrl_every = self.ctrl_every
        for k in range(n_steps + 1):
            t = k * dt
            if self.payload is not None:
                v = self._payload_events(t, q, v, events)
            y = vehicle_state_from_pin(q, v)
            a_out = None  # v_dot at (t, q, v) with this step's inputs, once recorded
            if k % ctrl_every == 0 or continuous:
                if needs_truth:
                    truth = self._last_truth or self.truth(t, q, v, np.zeros(self.model.nv))
                r, cmd = self._vehicle_command(t, xc, y, truth)
                r_t = t
                u_cmd, tau_cmd = float(cmd.u), np.asarray(cmd.tau_frd, float)
                tau_arm, xa_dot = self._arm_torque(t, xa, q, v)
                alloc = self.mixer.allocate(u_cmd, tau_cmd)
                if self.motor_time_constant > 0:
                    if lag is None:
                        lag = MotorLag(len(alloc.f), self.motor_time_constant, alloc.f)
                    f = lag.step(alloc.f, self.control_dt)
                    u_real, tau_real = self.mixer.wrench(f)
                    alloc = type(alloc)(
                        alloc.f_cmd, f.copy(), u_real, tau_real, alloc.saturated
                    )
                if self.mode == "sampled" and k < n_steps:
                    xc = xc + self.control_dt * self.controller.derivative(t, xc, y, r, truth)
                    xc = self.controller.post_step(t, xc)
                    if xa.shape[0]:
                        xa = self.arm_controller.post_step(t, xa + self.control_dt * xa_dot)
            if k % out_every == 0:
                a = a_out = self._accel(t, q, v, alloc.u, alloc.tau_frd, tau_arm)
                tr = self.truth(t, q, v, a)
                self._last_truth = tr
                if r_t != t:  # references are pure functions of t: reuse r(t)
                    r = self.reference(t)
                    r_t = t
                V = self._lyapunov(t, xc, y, r, tr)
                est = self.controller.estimates(xc)
                aref = None
                if self.arm_reference is not None:  # pure in t: reuse the control step's
                    t_aref, aref_t = self._last_aref
                    aref = (aref_t if t_aref == t else self.arm_reference(t))[0]
                payload_pose = None
                if self.payload is not None:
                    payload_pose = self._payload_pose(
                        q, "held" if self._payload_held else "rest"
                    )
                ee = self._ee_world(q)
                rec.record(
                    t,
                    q,
                    v,
                    y,
                    r,
                    u_cmd,
                    tau_cmd,
                    alloc,
                    tau_arm,
                    aref,
                    tr,
                    est,
                    V,
                    ee,
                    payload_pose,
                    self._payload_held,
                    a,
                )
                if live is not None:
                    live(t, q, {"thrust": alloc.u})
            if k == n_steps:
                break
            if progress is not None and k % report_every == 0:
                progress(k / n_steps)
            bad = self._diverged(q, v, xc)
            if bad:
                status, reason = RunStatus.DIVERGED, f"{bad} at t = {t:.3f} s"
                break
            if STOP.signum:  # SIGINT / SIGTERM (sim.app.signals): end between two steps
                status, reason = RunStatus.INTERRUPTED, f"{STOP.describe()} at t = {t:.3f} s"
                break
            if continuous:
                q, v, z = self._continuous_step(t, q, v, np.concatenate([xc, xa]))
                xc = self.controller.post_step(t + dt, z[:n_xc])
                xa = z[n_xc:]
                if xa.shape[0]:
                    xa = self.arm_controller.post_step(t + dt, xa)
            else:
                q, v = self._plant_step(t, q, v, alloc.u, alloc.tau_frd, tau_arm, a_out)
            if not math.isfinite(q.sum() + v.sum()):  # the step left the model (e.g. dt far
                # too long): stop before anything reads the state (frames refuse NaN)
                status = RunStatus.DIVERGED
                reason = f"non-finite state after the step at t = {t:.3f} s (dt = {dt:g} s)"
                break
            if needs_truth and k % ctrl_every == 0:
                # one control sample old: the truth of the last physics step
                a = self._accel(t, q, v, alloc.u, alloc.tau_frd, tau_arm)
                self._last_truth = self.truth(t + dt, q, v, a)
        wall = time.perf_counter() - started
        bad = self._diverged(q, v, xc)
        if status == RunStatus.COMPLETED and bad:
            status, reason = RunStatus.DIVERGED, f"{bad} at t = {t:.3f} s"
        return SimResult(rec.arrays(), status, reason, t, wall, k, events)

    def _payload_events(self, t, q, v, events):
        p = self.payload
        eps = 0.5 * self.dt
        if not self._payload_held and abs(t - p.grasp_time) < eps:
            v = self.grasp(q, v)
            events.append({"t": t, "event": "grasp"})
        elif self._payload_held and abs(t - p.release_time) < eps:
            pose = self._payload_pose(q, "held")
            rest = pose.copy()
            rest[2] = p.rest_height_world
            yaw = pin.rpy.matrixToRpy(pin.Quaternion(pose[6], *pose[3:6]).toRotationMatrix())[2]
            rest[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(0.0, 0.0, yaw)).coeffs()
            self._payload_rest_pose = rest
            self.release()
            events.append({"t": t, "event": "release"})
        return v

    def _ee_world(self, q):
        if self.uam.ee_frame is None:
            return None
        if self._ee_id is None:
            self._ee_id = self.uam.ee_frame_id()
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self._ee_id].translation.copy()

    def _lyapunov(self, t, xc, y, r, truth) -> float:
        if not self._has_lyapunov:
            return math.nan
        try:
            return float(self.controller.lyapunov(t, xc, y, r, truth))
        except NotImplementedError:
            self._has_lyapunov = False
            return math.nan

    def _diverged(self, q, v, xc) -> str:
        # a sum is NaN/inf iff an entry is (or, harmlessly, if it overflows past 1e308)
        if not math.isfinite(q.sum() + v.sum() + xc.sum()):
            return "non-finite state"
        px, py, pz, qx, qy = q[0:5].tolist()
        if math.sqrt(px * px + py * py + pz * pz) > self.max_position_m:
            return f"position beyond {self.max_position_m:g} m"
        cos_tilt = 1.0 - 2.0 * (qx * qx + qy * qy)  # z-axis of the body vs world z
        if cos_tilt < self.cos_max_tilt:
            return f"attitude tilted past {math.degrees(math.acos(self.cos_max_tilt)):g} deg"
        return ""

    def _plant_step(self, t, q, v, u, tau_frd, tau_arm, a0=None):
        """One physics step with inputs held (zero-order hold).

        ``a0``: v_dot at (t, q, v) with these inputs if already computed (recording).
        """
        dt = self.dt
        if self.integrator == "euler":
            a = self._accel(t, q, v, u, tau_frd, tau_arm) if a0 is None else a0
            v_next = v + dt * a
            return pin.integrate(self.model, q, dt * v_next), v_next

        def deriv(qs, vs, z, s):
            if s == 0.0 and a0 is not None:  # the first stage is (t, q, v)
                return a0, z
            return self._accel(t + s, qs, vs, u, tau_frd, tau_arm), z

        q, v, _ = rk4_step_aug(self.model, q, v, _EMPTY, dt, deriv)
        return q, v

    def _continuous_step(self, t, q, v, z):
        """RK4 of plant and controller states together (continuous execution)."""
        n_xc = z.shape[0] - (self.arm_controller.x0().shape[0] if self.arm_controller else 0)

        def deriv(qs, vs, zs, s):
            ts = t + s
            xc, xa = zs[:n_xc], zs[n_xc:]
            y = vehicle_state_from_pin(qs, vs)
            truth = self._last_truth
            r, cmd = self._vehicle_command(ts, xc, y, truth)
            alloc = self.mixer.allocate(float(cmd.u), np.asarray(cmd.tau_frd, float))
            tau_arm, xa_dot = self._arm_torque(ts, xa, qs, vs)
            a = self._accel(ts, qs, vs, alloc.u, alloc.tau_frd, tau_arm)
            xc_dot = self.controller.derivative(ts, xc, y, r, truth)
            return a, np.concatenate([xc_dot, xa_dot])

        return rk4_step_aug(self.model, q, v, z, self.dt, deriv)


_EMPTY = np.zeros(0)
#: T_FLIP X T_FLIP = X * _FLIP_SIGNS for any (3, 3) X (T_FLIP = diag(1, -1, -1)).
_FLIP_SIGNS = np.outer(np.diag(T_FLIP), np.diag(T_FLIP))
