"""The tasks of the environments: which scenario, how long, where an episode starts.

=======================  ======================  ========  ================================
env id                   scenario                duration  start
=======================  ======================  ========  ================================
``uam-pin/Hover-v0``     ``hover``               5 s       hover at p = [0, 0, -1] m, arm
                                                           fixed at its start pose
``uam-pin/Figure8-v0``   ``figure8-moving-arm``  10 s      on the figure-8 at t = 0 (p_d,
                                                           v_d, psi_d), the arm moving as
                                                           Sec. 4.4 (one period, T = 10 s)
``uam-pin/PickPlace-v0`` ``pick-and-place``      90 s      the thesis start p = [-2, 2, 0]
                                                           m at rest; Table 4.4, the cube
                                                           grasped at 29 s, released at 70 s
=======================  ======================  ========  ================================

plus the initial errors of the episode's randomization (``sim.scenarios.randomize``). The
scenario's own disturbance is replaced by the episode's constant one. The ``estimates``
randomization defaults to ``{"mass_factor0": [0.7, 1.3], "inertia_factor0": [0.6, 1.4]}``
for ``absc`` and ``absc-modified`` in the residual mode (the initial estimates of Sec. 5.5
are 0.7 and 0.6), to nothing otherwise (:func:`default_estimates`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from uam_pin.errors import ConfigError

__all__ = ["Task", "TASKS", "task_of", "default_estimates"]


@dataclass(frozen=True)
class Task:
    """One environment's task.

    Attributes:
        env_id: the Gymnasium id.
        scenario: the ``sim.scenarios.registry`` scenario it flies.
        duration_s: the time limit [s] (``max_episode_steps`` = duration / env step).
        start: ``"scenario"`` (the scenario's initial state) or ``"reference"`` (on the
            reference at t = 0: p_d, v_d, psi_d, the arm reference).
        randomize: the default randomization (``sim.scenarios.randomize.RANDOMIZATION``).
    """

    env_id: str
    scenario: str
    duration_s: float
    start: str
    randomize: dict = field(default_factory=dict)
    summary: str = ""


_COMMON = {
    "p_ned_m": 0.2,
    "v_ned_m_s": 0.1,
    "eta_rad": 0.1,
    "omega_frd_rad_s": 0.1,
    "alpha_rad": 0.0,
    "f_ext_ned_n": 0.2,
    "tau_ext_frd_n_m": 0.05,
    "payload_mass_kg": None,
}

TASKS: dict[str, Task] = {
    "Hover": Task(
        "uam-pin/Hover-v0", "hover", 5.0, "scenario", {**_COMMON, "p_ned_m": 0.3},
        "hold 1 m altitude against initial errors and constant disturbances",
    ),
    "Figure8": Task(
        "uam-pin/Figure8-v0", "figure8-moving-arm", 10.0, "reference", dict(_COMMON),
        "one period of the Sec. 4.4 figure-8 while the arm moves",
    ),
    "PickPlace": Task(
        "uam-pin/PickPlace-v0", "pick-and-place", 90.0, "scenario",
        {**_COMMON, "v_ned_m_s": 0.0, "eta_rad": 0.05, "omega_frd_rad_s": 0.0,
         "payload_mass_kg": [0.05, 0.3]},
        "Table 4.4: take off, pick the cube on table 1, place it on table 2",
    ),
}  # fmt: skip


_ADAPTIVE_ESTIMATES = {"mass_factor0": [0.7, 1.3], "inertia_factor0": [0.6, 1.4]}


def default_estimates(action_mode: str, controller: str) -> dict:
    """The default ``estimates`` randomization of an environment (module docstring)."""
    if action_mode == "residual" and controller in ("absc", "absc-modified"):
        return {k: list(v) for k, v in _ADAPTIVE_ESTIMATES.items()}
    return {}


def task_of(name: str) -> Task:
    """The task ``name`` (``Hover``, ``Figure8``, ``PickPlace``)."""
    try:
        return TASKS[name]
    except KeyError:
        raise ConfigError(f"task: unknown {name!r}; choose one of {', '.join(TASKS)}") from None
