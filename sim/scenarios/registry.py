"""Named scenarios: fully resolved run configs of the thesis's simulations (Sec. 4.4, 5.5).

Each entry is a partial config merged over ``sim.scenarios.config.DEFAULTS``. Sources:

- ``hover``: a set-point at 1 m altitude from rest there; a smoke test of any UAM.
- ``figure8-fixed-arm``: Sec. 4.4 scenario 1. p_d = [1.5 sin(2 pi t/10),
  0.75 sin(4 pi t/10), -1] m, psi_d = 3 pi/4 cos(2 pi t/10); arm locked at
  alpha = 0; constant external disturbances tau_ext,p = tau_ext,eta = 0.2
  (Sec. 4.4); p(0) = [-2, 2, 0] m at rest.
- ``figure8-moving-arm``: Sec. 4.4 scenario 2, the same with the arm moving
  (alpha_1 = pi/3 sin(pi t), alpha_2 = 3 pi/2 t) and the same constant
  disturbances (the thesis states them for scenario 1; Ch. 5 applies them to all).
- ``ibvs-line``, ``ibvs-line-printed``, ``ibvs-line-turn``: Ch. 3, the bare IBVS vehicle
  of Table 3.2 over two parallel lines (Sec. 3.3; by default without noise and with the
  exact focal length, the only setting in which every Sec. 3.3 bound holds; ``-printed``
  with the Table 3.1 noise and the +20 % focal error) or a line with a 30 deg turn
  (Sec. 3.4), flown by the image-based controller; defined in ``sim.scenarios.ibvs``,
  flown on the engine by ``sim.scenarios.ibvs_build`` (``sim.plants.ibvs``: the camera
  a sensor).
- ``pick-and-place``: Table 4.4 to 90 s (the last row starts at 80 s), with the
  cube of Table 4.2 picked on table 1 at 29 s and released on table 2 at 70 s
  ("Extending" at 67 s read as "Extended"); tables placed by ``sim.scenarios.pick_place``.

The Ch. 4 scenarios (figure-8 with the arm fixed or moving, pick and place) are flown
by the thesis's own controller, IOABSC, by default (``--controller geometric`` and the
others stay available); ``hover`` keeps the geometric controller of the defaults.
"""

from __future__ import annotations

import copy
import math

from sim.scenarios.ibvs import IBVS_SCENARIOS
from uam_pin.errors import ConfigError

__all__ = ["SCENARIOS", "scenario_config", "scenario_lines"]

_FIG8_REF = {
    "kind": "figure8",
    "A": 1.5,
    "B": 0.75,
    "T": 10.0,
    "altitude_ned": -1.0,
    "psi_amp": 3 * math.pi / 4,
}
_THESIS_START = {
    "p_ned": [-2.0, 2.0, 0.0],
    "v_ned": [0.0, 0.0, 0.0],
    "eta": [0.0, 0.0, 0.0],
    "omega_frd": [0.0, 0.0, 0.0],
}

SCENARIOS: dict[str, dict] = {
    "hover": {
        "summary": "hold 1 m altitude from rest (any arm, fixed at a safe pose)",
        "config": {
            "duration": 5.0,
            "reference": {"kind": "hover", "p_ned": [0.0, 0.0, -1.0], "psi": 0.0},
            "arm_reference": "fixed",
            "disturbance": "none",
            "initial": {"p_ned": [0.0, 0.0, -1.0]},
            "settle_time": 2.0,
        },
    },
    "figure8-fixed-arm": {
        "summary": "Sec. 4.4: figure-8, arm locked at alpha = 0, 0.2 N / 0.2 N m disturbance "
        "(IOABSC)",
        "config": {
            "controller": "ioabsc",
            "duration": 30.0,
            "reference": _FIG8_REF,
            "arm_reference": "fixed",
            "disturbance": "ch4",
            "initial": _THESIS_START,
        },
    },
    "figure8-moving-arm": {
        "summary": "Sec. 4.4: figure-8 while the arm moves (alpha1 = pi/3 sin(pi t), "
        "alpha2 = 3pi/2 t; IOABSC)",
        "config": {
            "controller": "ioabsc",
            "duration": 30.0,
            "reference": _FIG8_REF,
            "arm_reference": "moving",
            "disturbance": "ch4",
            "initial": _THESIS_START,
        },
    },
    "pick-and-place": {
        "summary": "Table 4.4: fly to table 1, pick the cube, carry it to table 2, place it "
        "(90 s, IOABSC)",
        "config": {
            "controller": "ioabsc",
            "duration": 90.0,
            "reference": {"kind": "pick-and-place"},
            "arm_reference": "pick-and-place",
            "disturbance": "none",
            "initial": _THESIS_START,
            "payload": {"kind": "cube"},
        },
    },
}

SCENARIOS.update(IBVS_SCENARIOS)  # ibvs-line, ibvs-line-turn (defined in sim.scenarios.ibvs)


def scenario_config(name: str) -> dict:
    """The partial config of scenario ``name`` (with ``scenario`` set)."""
    if name not in SCENARIOS:
        raise ConfigError(
            f"scenario: unknown scenario {name!r}; known: {', '.join(SCENARIOS)} "
            "(see `uam scenarios`)"
        )
    cfg = copy.deepcopy(SCENARIOS[name]["config"])
    cfg["scenario"] = name
    return cfg


def scenario_lines() -> list[str]:
    """One line per scenario for ``uam scenarios``."""
    width = max(map(len, SCENARIOS))
    return [f"{name:<{width}}  {entry['summary']}" for name, entry in SCENARIOS.items()]
