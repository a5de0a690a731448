"""N environments of one task as ONE batch on the engine (``UamEnv`` is N = 1).

:class:`GymBatch` builds the task's scenario once (``sim.scenarios.build``), puts N
copies of its vehicle in one ``sim.plants.uam.UamClosedLoop`` and steps them with the
one loop's ``sim.core.loop.Stepper``: an env-step is ``Stepper.advance(substeps)`` with
the action held (zero-order hold). The engine's pieces:

- the vehicle law is ``sim.core.laws.ActionLaw`` (``wrench``: the command is the action,
  ``residual``: the named controller's command plus the action, ``rotor``: rotor thrust
  commands realized by the mixer, ``Mixer.realize``), the arm's ``ActionArmLaw`` (the
  action's joint torques, plus the joint PID in ``residual``);
- in ``residual`` the controller runs at every physics step (``control_dt = dt``: the
  thesis laws are designed for 1 kHz and lose the vehicle at 100 Hz), in the other modes
  the command is computed once per env-step;
- an episode restarts one vehicle of the running batch
  (``UamClosedLoop.restart``: its state, controller, disturbance, payload and its own
  clock), so a vector env autoresets each sub-env on its own;
- observations and rewards are one compiled call over the batch (``sim.gym.kernels``).

Every vehicle's rows go through the same per-row kernels, whatever N: a vector env's
sub-env i is bitwise the single env seeded alike (tests/sim/gym).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from controllers import CONTROLLERS, make_controller
from sim.app.run import resolve_config
from sim.core.disturbances import Disturbance
from sim.core.interrupt import STOP
from sim.core.laws import ACTION_MODES, ActionArmLaw, ActionLaw, arm_law, vehicle_law
from sim.core.loop import Stepper, Timing
from sim.core.status import RunStatus
from sim.gym.kernels import REWARD_KEYS, obs_names, obs_size, observe_rows, scale_actions
from sim.gym.tasks import Task, default_estimates
from sim.plants.uam import UamClosedLoop
from sim.scenarios.build import build, initial_state
from sim.scenarios.randomize import check_randomization, draw_episode
from uam_pin.errors import ConfigError, InputError
from uam_pin.model import GRAVITY

__all__ = ["GymBatch", "DEFAULT_REWARD", "INTEGRATORS", "held_mass_inertia"]

#: Default reward weights (``sim.gym.kernels``): per env-step, [1], [1/m], [s/m],
#: [1/rad], [1/rad], [1], [1].
DEFAULT_REWARD = {"alive": 1.0, "position": 1.0, "velocity": 0.1, "yaw": 0.2, "arm": 0.1,
                  "effort": 0.05, "divergence": 10.0}  # fmt: skip
INTEGRATORS = ("euler", "rk4")
#: Edge of the cube a held payload mass is modelled as [m] (Hover, Figure8).
HELD_MASS_EDGE_M = 0.05
_FOREVER = 2**62  # the loop's grid: episodes restart inside it, it never ends


def held_mass_inertia(mass: float, edge_m: float = HELD_MASS_EDGE_M) -> np.ndarray:
    """Inertia (3, 3) [kg m^2] of a solid cube of ``edge_m`` about its centre."""
    return np.eye(3) * mass * edge_m * edge_m / 6.0


class GymBatch:
    """N environments of ``task`` on one engine batch (module docstring).

    Args (each checked, a ``ConfigError`` names the option):
        action_mode: ``"wrench"``, ``"residual"`` or ``"rotor"``.
        controller: the residual mode's controller (a ``uam run`` name).
        controller_gains, controller_options: its gains and options (default: the
            full simulator's, as ``uam run``).
        integrator: ``"euler"`` (semi-implicit, the default) or ``"rk4"``.
        dt: physics step [s]; substeps: physics steps per env-step.
        observe_estimates: append the controller state to the observation (residual).
        randomize: overrides of the task's randomization (``sim.scenarios.randomize``).
        reward: overrides of :data:`DEFAULT_REWARD`.
        residual_scale: the residual action's share of the wrench-mode scales.
        max_tilt_deg, max_position_m: the divergence bounds that terminate an episode.
        arm, vehicle, motor_time_constant: as ``uam run``.
        record: keep the episode's samples (one per env-step) for ``save_episode``.
        n_threads: threads of the ABA pools.
    """

    def __init__(self, task: Task, num_envs: int, *, action_mode: str = "wrench",
                 controller: str = "absc-modified", controller_gains: dict | None = None,
                 controller_options: dict | None = None, integrator: str = "euler",
                 dt: float = 1e-3, substeps: int = 10, observe_estimates: bool = False,
                 randomize: dict | None = None, reward: dict | None = None,
                 residual_scale: float = 0.1, max_tilt_deg: float = 60.0,
                 max_position_m: float = 20.0, arm: str | None = None,
                 vehicle: str | None = None, motor_time_constant: float = 0.0,
                 record: bool = False, n_threads: int = 1):  # fmt: skip
        self.task = task
        self.num_envs = N = _count("num_envs", num_envs)
        self.substeps = _count("substeps", substeps)
        if action_mode not in ACTION_MODES:
            raise ConfigError(f"action_mode: {action_mode!r}; choose one of {ACTION_MODES}")
        if integrator not in INTEGRATORS:
            raise ConfigError(f"integrator: {integrator!r}; choose one of {INTEGRATORS}")
        if controller not in CONTROLLERS or controller == "ibvs":
            raise ConfigError(f"controller: {controller!r} is not a state-feedback controller;"
                              f" choose one of {', '.join(c for c in CONTROLLERS if c != 'ibvs')}")
        if observe_estimates and action_mode != "residual":
            raise ConfigError("observe_estimates: only the residual mode runs a controller")
        if not (_finite_number(residual_scale) and residual_scale > 0):
            raise ConfigError(f"residual_scale: a number > 0, got {residual_scale!r}")
        self.action_mode, self.controller = action_mode, controller
        self.residual_scale = float(residual_scale)
        self.residual = action_mode == "residual"
        ctrl_every = 1 if self.residual else self.substeps
        overrides = {
            "controller": controller, "integrator": integrator, "dt": dt,
            "control_dt": dt * ctrl_every, "output_rate": 1.0 / (dt * self.substeps),
            "duration": task.duration_s, "disturbance": "none",
            "max_tilt_deg": max_tilt_deg, "max_position_m": max_position_m,
            "motor_time_constant": motor_time_constant, "arm": arm, "vehicle": vehicle,
        }  # fmt: skip
        if controller_gains is not None:
            overrides["gains"] = dict(controller_gains)
        if controller_options is not None:
            overrides["controller_options"] = dict(controller_options)
        self.cfg = resolve_config(task.scenario, overrides, None)
        self.setup = setup = build(self.cfg)  # every bad value raises here
        self.uam = uam = setup.uam
        self.dt, self.env_dt = float(self.cfg["dt"]), float(self.cfg["dt"]) * self.substeps
        self.n_arm, self.n_rot = uam.n_arm, setup.case.mixer.B.shape[1]
        self.m_nominal, self.J_nominal = uam.vehicle_inertia(np.zeros(uam.n_arm))
        self.spec = check_randomization(
            {**task.randomize, "estimates": default_estimates(action_mode, controller),
             **(randomize or {})}, self.n_arm)  # fmt: skip
        unknown = sorted(set(reward or {}) - set(REWARD_KEYS))
        if unknown:
            raise ConfigError(f"reward: unknown key(s) {unknown}; known: {', '.join(REWARD_KEYS)}")
        weights = {**DEFAULT_REWARD, **(reward or {})}
        for key, value in weights.items():
            if not _finite_number(value):
                raise ConfigError(f"reward.{key}: a finite number, got {value!r}")
        self.reward_weights = weights
        self.W = np.array([float(weights[k]) for k in REWARD_KEYS])
        case = setup.case
        self._start = self._start_state(case)
        cases = [dataclasses.replace(case, payload=None if case.payload is None
                                     else dataclasses.replace(case.payload))
                 for _ in range(N)]  # fmt: skip
        if self.residual:
            law = ActionLaw(N, "residual", base=vehicle_law([c.controller for c in cases]))
            arm = ActionArmLaw(N, self.n_arm, base=arm_law([c.arm_controller for c in cases],
                                                           self.n_arm))  # fmt: skip
        else:
            law = ActionLaw(N, action_mode, n_rot=self.n_rot)
            arm = ActionArmLaw(N, self.n_arm)
        self.law, self.arm = law, arm
        out_every = self.substeps if record else 0
        capacity = Timing(self.dt, int(round(task.duration_s / self.dt)), ctrl_every, out_every)
        self.system = UamClosedLoop(
            cases, capacity, mode="sampled", integrator=integrator,
            control_dt=self.dt * ctrl_every, record_truth=False, n_threads=n_threads, law=law,
            arm_law=arm,
        )  # fmt: skip
        # a learning loop installs no signal handler (Ctrl-C is the user's
        # KeyboardInterrupt); a stop request left by an earlier run must not end it
        STOP.clear()
        self.stepper = Stepper(self.system, Timing(self.dt, _FOREVER, ctrl_every, out_every))
        self._init_spaces()
        self.n_xc = self.system.XC.shape[1] if observe_estimates else 0
        self.n_obs = obs_size(self.n_arm, self.n_xc)
        self.obs_names = obs_names(self.uam.arm_joint_names, self._xc_names())
        self.OBS = np.zeros((N, self.n_obs))
        self.R = np.zeros(N)
        self.A = np.zeros((N, self.n_act))
        self.episode_steps = np.zeros(N, dtype=np.int64)
        self.episodes: list = [None] * N
        self._gains: list[dict | None] = [None] * N
        self._veh = law.rotors if action_mode == "rotor" else law.ACT

    # ---------------------------------------------------------------- set-up
    def _start_state(self, case) -> dict:
        """The task's start (``sim.gym.tasks``) in thesis quantities."""
        n = self.n_arm
        alpha0, alpha_dot0 = case.q0[case.q0.shape[0] - n :].copy(), case.v0[6:].copy()
        if self.task.start == "reference":
            r = case.reference(0.0)
            if case.arm_reference is not None:
                a = case.arm_reference(0.0)
                alpha0, alpha_dot0 = np.asarray(a[0], float), np.asarray(a[1], float)
            return {"p": np.asarray(r.p, float), "v": np.asarray(r.v, float),
                    "eta": np.array([0.0, 0.0, r.psi]), "omega": np.array([0.0, 0.0, r.psi_dot]),
                    "alpha": alpha0, "alpha_dot": alpha_dot0}  # fmt: skip
        init = self.cfg["initial"]
        return {"p": np.array(init["p_ned"], float), "v": np.array(init["v_ned"], float),
                "eta": np.array(init["eta"], float), "omega": np.array(init["omega_frd"], float),
                "alpha": alpha0, "alpha_dot": alpha_dot0}  # fmt: skip

    def _init_spaces(self) -> None:
        """The action scales: physical input = OFFSET + SCALE a, a in [-1, 1] (docs/gym.md)."""
        mixer, uam = self.setup.case.mixer, self.uam
        self.u_hover = float(uam.total_mass) * GRAVITY
        self.tau_max = mixer.torque_authority(self.u_hover)
        effort = np.asarray(uam.model.effortLimit[6:], float)
        self.arm_effort = np.where(np.isfinite(effort) & (effort > 0) & (effort < 1e6), effort, 1.0)
        zeros_arm = np.zeros(self.n_arm)
        if self.action_mode == "rotor":
            lo, hi = float(mixer.f_min), float(mixer.f_max)
            offset = np.concatenate([np.full(self.n_rot, 0.5 * (lo + hi)), zeros_arm])
            scale = np.concatenate([np.full(self.n_rot, 0.5 * (hi - lo)), self.arm_effort])
        else:
            s = self.residual_scale if self.residual else 1.0
            u0 = 0.0 if self.residual else self.u_hover
            offset = np.concatenate([[u0, 0.0, 0.0, 0.0], zeros_arm])
            scale = np.concatenate([[s * self.u_hover], s * self.tau_max, s * self.arm_effort])
        self.OFFSET, self.SCALE = offset, scale
        self.n_act = offset.shape[0]

    def _xc_names(self) -> list[str]:
        if not self.n_xc:
            return []
        names = getattr(self.setup.case.controller, "STATE_NAMES", None)
        return [f"xc.{n}" for n in names] if names else [f"xc.{i}" for i in range(self.n_xc)]

    # ---------------------------------------------------------------- episodes
    def reset_env(self, j: int, rng: np.random.Generator, randomize: dict | None = None,
                  gains: dict | None = None, options: dict | None = None) -> None:
        """Vehicle j starts a new episode drawn from ``rng`` (``sim.scenarios.randomize``).

        Args:
            randomize: overrides of this episode's randomization.
            gains, options: the residual controller's gains and options from this episode
                on (gains stay until changed again).
        """
        spec = self.spec if not randomize else check_randomization(
            {**self._raw_spec(), **randomize}, self.n_arm, "reset options")
        ep = draw_episode(rng, spec)
        s = self._start
        q0, v0 = initial_state(s["p"] + ep.p_ned_m, s["v"] + ep.v_ned_m_s, s["eta"] + ep.eta_rad,
                               s["omega"] + ep.omega_frd_rad_s, s["alpha"] + ep.alpha_rad,
                               s["alpha_dot"])  # fmt: skip
        controller = None
        if self.residual:  # a controller of this episode's gains and initial estimates
            if gains is not None:
                self._gains[j] = dict(gains)
            controller = self._controller(self._gains[j], {**(options or {}), **ep.estimates})
        uam = self.uam
        disturbance = Disturbance(ep.f_ext_ned_n, ep.tau_ext_frd_n_m, total_mass=uam.total_mass,
                                  vehicle_mass=uam.vehicle_mass, name="gym")  # fmt: skip
        payload = held = None
        template, m = self.setup.case.payload, ep.payload_mass_kg
        if template is not None:  # the cube of pick and place (Table 4.2's unless drawn)
            payload = template if m is None else dataclasses.replace(
                template, mass=m, inertia_com=template.inertia_com * (m / template.mass))
        elif m is not None:
            held = (m, held_mass_inertia(m), np.zeros(3))
        self.system.restart(j, self.stepper.k, q0, v0, controller=controller,
                            disturbance=disturbance, payload=payload, held_mass=held)  # fmt: skip
        self.stepper.restart(j)
        self.episode_steps[j] = 0
        self.episodes[j] = ep

    def _raw_spec(self) -> dict:
        """The randomization as options (ranges as lists of pairs)."""
        out = {k: v.tolist() for k, v in self.spec.items() if isinstance(v, np.ndarray)}
        mass = self.spec["payload_mass_kg"]
        out["payload_mass_kg"] = None if mass is None else list(mass)
        out["estimates"] = {k: list(v) for k, v in self.spec["estimates"].items()}
        return out

    def _controller(self, gains: dict | None, options: dict):
        """A residual-mode controller with these gains and options (over the config's)."""
        g = self.cfg["gains"] if gains is None else {**self.cfg["gains"], **gains}
        opts = {**self.cfg["controller_options"], **options}
        try:
            return make_controller(self.controller, self.m_nominal, self.J_nominal, g or None,
                                   **opts)  # fmt: skip
        except TypeError as exc:
            raise ConfigError(
                f"{self.controller}: bad gains or options {sorted(opts)}: {exc}") from exc

    # ---------------------------------------------------------------- stepping
    def set_actions(self, actions) -> None:
        """Normalized actions (N, n_act) -> the engine's input rows (clipped to [-1, 1])."""
        a = np.asarray(actions, dtype=float)
        if a.size != self.num_envs * self.n_act:
            raise InputError(
                f"action: expected {self.n_act} numbers per env ({self.num_envs} env(s): shape "
                f"{(self.num_envs, self.n_act) if self.num_envs > 1 else (self.n_act,)}, the "
                f"action_space of action_mode {self.action_mode!r}), got shape {a.shape}"
            )
        np.copyto(self.A, a.reshape(self.num_envs, self.n_act))
        scale_actions(self.A, self.OFFSET, self.SCALE, self._veh, self.arm.ACT, self.system.active)

    def advance(self) -> None:
        """One env-step of every running vehicle, then the check of the state it ends in."""
        self.stepper.advance(self.substeps)
        self.stepper.check()
        self.episode_steps += 1

    def diverged(self) -> np.ndarray:
        """(N,) bool: the vehicle's episode ended diverged (non-finite, too far, tilted)."""
        return np.array([s == RunStatus.DIVERGED for s in self.stepper.status])

    def observe(self) -> None:
        """OBS and R of every vehicle's present state."""
        system = self.system
        system.observe(self.stepper.t)
        observe_rows(system.Y, system.REF, system.Q, system.V, system.AREF, system.XC, self.n_xc,
                     self.A, self.W, self.diverged(), self.OBS, self.R)  # fmt: skip

    def episode_time(self, j: int) -> float:
        return float(self.episode_steps[j]) * self.env_dt

    def reason(self, j: int) -> str:
        return self.stepper.reason[j]


def _count(key: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ConfigError(f"{key}: a whole number >= 1, got {value!r}")
    return int(value)


def _finite_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
