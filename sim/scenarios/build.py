"""Build a ready-to-run vehicle of the engine from a validated RunConfig (no I/O, no simulation)."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin

import sim.references.vehicle as refs
from controllers import make_controller
from controllers.arm_pid import ArmPID
from sim.core.actuators import Mixer
from sim.core.disturbances import disturbance_for
from sim.core.loop import Timing
from sim.core.payload import PayloadEvents
from sim.kinematics.arm_tuning import auto_arm_gains
from sim.plants.uam import CaseResult, UamCase, run_cases
from sim.references.arm import check_within_limits, is_thesis_arm
from sim.scenarios.arm_profiles import arm_reference_for
from sim.scenarios.config import RunConfig
from sim.scenarios.pick_place import pick_place_scene
from uam_pin import UAM
from uam_pin.errors import ConfigError, UamWarning
from uam_pin.frames import T_FLIP, W_of_eta, from_thesis

__all__ = ["Setup", "build", "timing_of", "initial_state"]


@dataclass
class Setup:
    """Everything a run needs: the vehicle of the engine and how the config runs it.

    Attributes:
        uam: the plant model; case: the vehicle (``sim.plants.uam.UamCase``: controllers,
            references, mixer, disturbance, payload, initial state); timing: its time grid;
        mode, integrator, control_dt: as the config; scene: summary.json's ``scene``.
    """

    uam: UAM
    case: UamCase
    timing: Timing
    mode: str = "sampled"
    integrator: str = "rk4"
    control_dt: float = 1e-3
    scene: dict = field(default_factory=dict)

    @property
    def q0(self) -> np.ndarray:
        return self.case.q0

    @property
    def v0(self) -> np.ndarray:
        return self.case.v0

    def run(self, *, record_truth: bool = True, progress=None, live=None) -> CaseResult:
        """Fly this one vehicle (the batch engine with K = 1)."""
        return run_cases([self.case], self.timing, mode=self.mode, integrator=self.integrator,
                         control_dt=self.control_dt, record_truth=record_truth,
                         progress=progress, live=live)[0]  # fmt: skip


def timing_of(cfg: RunConfig) -> Timing:
    """The time grid of a config: physics steps, control and recording every k steps."""
    dt = float(cfg["dt"])
    return Timing(
        dt=dt,
        n_steps=int(round(float(cfg["duration"]) / dt)),
        ctrl_every=max(1, int(round(float(cfg["control_dt"]) / dt))),
        out_every=max(1, int(round(1.0 / (float(cfg["output_rate"]) * dt)))),
    )


def initial_state(p_ned, v_ned, eta, omega_frd, alpha, alpha_dot) -> tuple[np.ndarray, np.ndarray]:
    """Pinocchio's (q, v) of a thesis initial state: position [m] and velocity [m/s] in
    NED, ZYX angles eta [rad], body rate omega [rad/s] in FRD (eta_dot = W(eta)^-1 omega,
    eq. 2.4), arm angles [rad] and rates [rad/s]."""
    x0 = np.concatenate([p_ned, eta, alpha])
    eta_dot0 = np.linalg.solve(W_of_eta(np.asarray(eta, float)), np.asarray(omega_frd, float))
    xdot0 = np.concatenate([v_ned, eta_dot0, alpha_dot])
    q0, v0 = from_thesis(x0, xdot0)
    return np.asarray(q0, float), np.asarray(v0, float)


def _reference(cfg: RunConfig, uam):
    spec = dict(cfg["reference"])
    kind = spec.pop("kind")
    try:
        if kind == "figure8":
            return refs.Figure8(**spec), {}
        if kind == "hover":
            return refs.Hover(**spec), {}
        if kind == "pick-and-place":
            return refs.PickAndPlaceReference(**spec), {}
    except TypeError as exc:
        raise ConfigError(f"reference: bad parameter for kind {kind!r}: {exc}") from exc
    raise ConfigError(f"reference.kind: unknown {kind!r}; choose figure8, hover or pick-and-place")


#: The most times at which the arm reference is checked against the joint limits.
_LIMIT_CHECK_POINTS = 20001


def _arm(cfg: RunConfig, uam):
    if uam.n_arm == 0:
        return None, None
    aref = arm_reference_for(uam, cfg["arm_reference"])
    # every 0.01 s, but at most _LIMIT_CHECK_POINTS times (a 1e9 s run must not hang here)
    n = min(int(cfg["duration"] / 0.01) + 1, _LIMIT_CHECK_POINTS)
    grid = (
        np.arange(0.0, cfg["duration"] + 1e-9, 0.01)
        if n < _LIMIT_CHECK_POINTS
        else np.linspace(0.0, cfg["duration"], n)
    )
    check_within_limits(aref, uam.arm_lower, uam.arm_upper, grid)
    gains = dict(cfg["arm_gains"])
    unknown = sorted(set(gains) - {"kp", "ki", "kd"})
    if unknown:
        raise ConfigError(f"arm_gains: unknown key(s) {unknown}; expected kp, ki, kd")
    if not gains and not is_thesis_arm(uam):
        gains = auto_arm_gains(uam, np.asarray(aref(0.0)[0], float), cfg["control_dt"])
    return ArmPID(uam.n_arm, **gains), aref


def _payload(cfg: RunConfig, uam, reference):
    """The cube of Table 4.2 and the tables of ``sim.scenarios.pick_place`` for pick and place."""
    if not cfg["payload"]:
        return None, {}
    unknown = sorted(set(cfg["payload"]) - {"kind", "mass_kg"})
    if unknown or cfg["payload"].get("kind") != "cube":
        raise ConfigError(
            f"payload: expected {{kind = 'cube', mass_kg = <optional>}}, got {cfg['payload']}"
        )
    kw = {}
    if "mass_kg" in cfg["payload"]:
        mass = float(cfg["payload"]["mass_kg"])
        if not np.isfinite(mass) or mass <= 0:
            raise ConfigError(f"payload.mass_kg: must be a positive mass [kg], got {mass}")
        kw["cube_mass"] = mass
    sc = pick_place_scene(uam, reference, **kw)
    s = sc.cube_size
    R_start_world = T_FLIP @ sc.cube_pick_R_ned @ T_FLIP
    start = pin.SE3ToXYZQUAT(pin.SE3(R_start_world, T_FLIP @ sc.cube_pick_ned))
    events = PayloadEvents(
        grasp_time=sc.grasp_time,
        release_time=sc.release_time,
        mass=sc.cube_mass,
        inertia_com=np.eye(3) * sc.cube_mass * s * s / 6.0,  # solid cube (Table 4.2)
        com_in_ee=np.asarray(sc.ee_to_cube_center, float),
        com_rotation_in_ee=np.asarray(sc.ee_to_cube_rotation, float),
        start_pose_world=np.asarray(start, float),
        rest_height_world=float(-sc.cube_place_ned[2]),
    )
    scene = {
        "tables": [
            {"center_world": table.center_world.tolist(), "size": np.asarray(table.size).tolist()}
            for table in sc.tables
        ],
        "cube_size": s,
        "grasp_time": sc.grasp_time,
        "release_time": sc.release_time,
        "alpha_extended": np.asarray(sc.alpha_extended).tolist(),
        "alpha_home": np.asarray(sc.alpha_home).tolist(),
    }
    return events, scene


def build(cfg: RunConfig) -> Setup:
    """Construct the UAM, controllers, references, disturbance and initial state.

    Raises:
        ConfigError / UamError subclasses for bad names or values (before any output).
    """
    if cfg["ibvs"]:  # it would be ignored: say so instead
        raise ConfigError(
            f"ibvs: the [ibvs] options ({', '.join(sorted(cfg['ibvs']))}) belong to the IBVS "
            f"scenarios (ibvs-line, ibvs-line-turn); scenario {cfg['scenario']!r} has none"
        )
    arm = None if cfg["arm"].lower() == "none" else cfg["arm"]
    uam = UAM.load(
        vehicle=cfg["vehicle"],
        arm=arm,
        mount=cfg["mount"] or None,
        check_thrust=bool(cfg["thrust_check"]),
    )
    m_nom, J_nom = uam.vehicle_inertia(np.zeros(uam.n_arm))
    controller = make_controller(
        cfg["controller"], m_nom, J_nom, cfg["gains"] or None, **cfg["controller_options"]
    )
    reference, _ = _reference(cfg, uam)
    payload, scene = _payload(cfg, uam, reference)
    arm_ctrl, aref = _arm(cfg, uam)
    disturbance = disturbance_for(cfg["disturbance"], uam.total_mass, uam.vehicle_mass)
    if cfg["disturbance_constants"]:  # the config's constants in place of the named ones
        disturbance = replace(disturbance, **cfg["disturbance_constants"])
    init = cfg["initial"]
    if "alpha" in init:
        alpha0 = np.asarray(init["alpha"], float)
        if alpha0.shape[0] != uam.n_arm:
            raise ConfigError(
                f"initial.alpha: expected {uam.n_arm} joint angles for arm {uam.arm_name!r}, "
                f"got {alpha0.shape[0]}"
            )
    elif aref is not None:
        alpha0 = np.asarray(aref(0.0)[0], float)
    else:
        alpha0 = np.zeros(0)
    alpha_dot0 = np.asarray(aref(0.0)[1], float) if aref is not None else np.zeros(0)
    q0, v0 = initial_state(init["p_ned"], init["v_ned"], init["eta"], init["omega_frd"], alpha0,
                           alpha_dot0)  # fmt: skip
    mixer = Mixer(uam.rotors, ideal=cfg["actuators"] == "ideal")
    case = UamCase(
        uam=uam, controller=controller, reference=reference, mixer=mixer,
        q0=np.asarray(q0, float), v0=np.asarray(v0, float), arm_controller=arm_ctrl,
        arm_reference=aref, disturbance=disturbance, payload=payload,
        motor_time_constant=float(cfg["motor_time_constant"]),
        max_position_m=float(cfg["max_position_m"]), max_tilt_deg=float(cfg["max_tilt_deg"]),
        scene=scene,
    )  # fmt: skip
    timing = timing_of(cfg)
    _say_recording_rate(cfg, timing)
    return Setup(uam, case, timing, cfg["mode"], cfg["integrator"],
                 float(cfg["control_dt"]), scene)  # fmt: skip


def _say_recording_rate(cfg: RunConfig, timing: Timing) -> None:
    """A warning when the recording cannot keep output_rate: a sample is taken every
    whole number of physics steps, so 300 Hz at dt = 1 ms records at 333 Hz, and a rate
    above 1/dt at 1/dt (the config alone would claim the rate asked for)."""
    asked = float(cfg["output_rate"])
    got = 1.0 / (timing.out_every * timing.dt)
    if abs(got - asked) > 0.01 * asked:
        warnings.warn(
            f"output_rate = {asked:g} Hz cannot be kept with dt = {timing.dt:g} s (a sample "
            f"every whole number of steps, at most one a step): recorded every "
            f"{timing.out_every} step(s), at {got:.4g} Hz",
            UamWarning,
            stacklevel=3,
        )
