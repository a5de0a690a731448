"""What changes from one seeded variation of a scenario to the next: the randomization
options and their draws.

Two users draw from here: a Gymnasium environment draws each episode at ``reset`` from
its own generator (``env.np_random``, seeded by ``reset(seed=...)`` as Gymnasium
defines; ``sim.gym``), and ``uam run SCENARIO --batch N`` draws each case from a
generator of its own seed (``sim.studies.seeded_batch``). A draw takes, in this fixed
order, component by component, ``rng.uniform(lo, hi)``:

===================  ====  ====================================================  ========
key                  size  meaning                                               unit
===================  ====  ====================================================  ========
``p_ned_m``          3     initial position error, added to the start            m
``v_ned_m_s``        3     initial velocity error (NED)                          m/s
``eta_rad``          3     initial roll, pitch, yaw error                        rad
``omega_frd_rad_s``  3     initial body-rate error (FRD)                         rad/s
``alpha_rad``        n     initial arm-angle error                               rad
``f_ext_ned_n``      3     constant external force on the base, NED (eq. 2.5)    N
``tau_ext_frd_n_m``  3     constant external torque on the base, FRD             N m
``payload_mass_kg``  1     Hover, Figure8: a mass held at the end effector all   kg
                           episode; PickPlace: the cube's mass
``estimates``        -     controller options drawn per episode, by name, e.g.   -
                           ``{"mass_factor0": [0.7, 1.3]}`` (a_hat(0) of ABSC):
                           the initial estimates of the law
===================  ====  ====================================================  ========

A range is a number h (uniform in [-h, h] on every component), a pair ``[lo, hi]`` (the
same on every component) or a list of pairs, one per component. ``payload_mass_kg`` and
the ``estimates`` entries are ``[lo, hi]`` or a fixed value; ``payload_mass_kg = None``
holds nothing (Hover, Figure8) or the Table 4.2 cube (PickPlace). Every key is always
drawn (a zero range draws zeros), so changing one range leaves the draws of the others
as they were; ``estimates`` come last, in the order of their names.

The ranges are the caller's: an environment's task (``sim.gym.tasks``), or the
documented ranges of a seeded batch (``sim.studies.seeded_batch``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from uam_pin.errors import ConfigError

__all__ = ["RANDOMIZATION", "Episode", "check_randomization", "draw_episode"]

#: Randomization keys -> their size ("n": one per arm joint).
RANDOMIZATION = {
    "p_ned_m": 3,
    "v_ned_m_s": 3,
    "eta_rad": 3,
    "omega_frd_rad_s": 3,
    "alpha_rad": "n",
    "f_ext_ned_n": 3,
    "tau_ext_frd_n_m": 3,
    "payload_mass_kg": 1,
    "estimates": 0,
}
_VECTORS = ("p_ned_m", "v_ned_m_s", "eta_rad", "omega_frd_rad_s", "alpha_rad", "f_ext_ned_n",
            "tau_ext_frd_n_m")  # fmt: skip


@dataclass
class Episode:
    """One draw: an episode's or a case's (module docstring)."""

    p_ned_m: np.ndarray
    v_ned_m_s: np.ndarray
    eta_rad: np.ndarray
    omega_frd_rad_s: np.ndarray
    alpha_rad: np.ndarray
    f_ext_ned_n: np.ndarray
    tau_ext_frd_n_m: np.ndarray
    payload_mass_kg: float | None
    estimates: dict = field(default_factory=dict)


def _number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _range(key: str, value, size: int, source: str) -> np.ndarray:
    """(size, 2) [lo, hi] rows of a range (module docstring)."""
    where = f"{source}: randomize.{key}"
    if _number(value):
        if value < 0:
            raise ConfigError(f"{where}: a half-width is >= 0, got {value!r}")
        return np.tile([-float(value), float(value)], (size, 1))
    if isinstance(value, (list, tuple)) and len(value) == 2 and all(map(_number, value)):
        rows = np.tile([float(value[0]), float(value[1])], (size, 1))
    elif (isinstance(value, (list, tuple)) and len(value) == size
          and all(isinstance(v, (list, tuple)) and len(v) == 2 and all(map(_number, v))
                  for v in value)):  # fmt: skip
        rows = np.array(value, dtype=float).reshape(size, 2)
    else:
        raise ConfigError(
            f"{where}: expected a half-width h >= 0, a range [lo, hi] or {size} ranges "
            f"(one per component), got {value!r}"
        )
    if np.any(rows[:, 0] > rows[:, 1]):
        raise ConfigError(f"{where}: a range is [lo, hi] with lo <= hi, got {value!r}")
    return rows


def _fixed_or_range(where: str, value, positive: bool) -> tuple[float, float]:
    if _number(value):
        lo = hi = float(value)
    elif isinstance(value, (list, tuple)) and len(value) == 2 and all(map(_number, value)):
        lo, hi = float(value[0]), float(value[1])
    else:
        raise ConfigError(f"{where}: expected a value or a range [lo, hi], got {value!r}")
    if lo > hi or (positive and lo <= 0):
        raise ConfigError(
            f"{where}: expected lo <= hi{' and lo > 0' if positive else ''}, got {value!r}"
        )
    return lo, hi


def check_randomization(data: dict, n_arm: int, source: str = "env") -> dict:
    """The validated randomization: key -> (size, 2) ranges, ``payload_mass_kg`` ->
    (lo, hi) or None, ``estimates`` -> {option: (lo, hi)}.

    Raises:
        ConfigError: an unknown key or a bad range, naming the key.
    """
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: randomize must be a dict, got {data!r}")
    unknown = sorted(set(data) - set(RANDOMIZATION))
    if unknown:
        raise ConfigError(
            f"{source}: randomize has unknown key(s) {unknown}; known: {', '.join(RANDOMIZATION)}"
        )
    out: dict = {}
    for key in _VECTORS:
        size = n_arm if RANDOMIZATION[key] == "n" else RANDOMIZATION[key]
        out[key] = _range(key, data.get(key, 0.0), size, source)
    mass = data.get("payload_mass_kg")
    out["payload_mass_kg"] = None if mass is None else _fixed_or_range(
        f"{source}: randomize.payload_mass_kg", mass, True)
    est = data.get("estimates", {}) or {}
    if not isinstance(est, dict):
        raise ConfigError(f"{source}: randomize.estimates must be a dict of option -> range")
    out["estimates"] = {name: _fixed_or_range(f"{source}: randomize.estimates.{name}", v, False)
                        for name, v in sorted(est.items())}  # fmt: skip
    return out


def draw_episode(rng: np.random.Generator, spec: dict) -> Episode:
    """One episode from a validated randomization (``check_randomization``), in the order
    of the module docstring."""
    draws = {key: rng.uniform(spec[key][:, 0], spec[key][:, 1]) for key in _VECTORS}
    mass_range = spec["payload_mass_kg"]
    mass = float(rng.uniform(*(mass_range or (0.0, 0.0))))
    estimates = {name: float(rng.uniform(lo, hi)) for name, (lo, hi) in spec["estimates"].items()}
    return Episode(**draws, payload_mass_kg=None if mass_range is None else mass,
                   estimates=estimates)  # fmt: skip
