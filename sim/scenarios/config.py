"""Run configuration: a fully resolved, validated, TOML-serializable description of a run.

``RunConfig.from_dict`` rejects unknown keys and bad values with a ``ConfigError``
that names the key; ``to_toml`` writes what ``uam run --config`` reads back, so
the same file reproduces the run bitwise.
"""

from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path
from typing import Any

import tomli_w

from controllers.backstepping_common import FULL_SIMULATOR_GAINS
from uam_pin.checks import positive, vector
from uam_pin.errors import ConfigError

__all__ = ["DEFAULTS", "DISTURBANCE_CONSTANTS", "RunConfig", "load_config_file", "read_toml_file"]

#: Every key a run config may have, with its default.
DEFAULTS: dict[str, Any] = {
    "scenario": "hover",
    "controller": "geometric",
    "vehicle": "thesis",
    "arm": "thesis",
    "mount": {},
    "thrust_check": True,
    "duration": 10.0,  # [s]
    "dt": 0.001,  # physics step [s]
    "control_dt": 0.001,  # controller sample period [s] (sampled mode)
    "output_rate": 200.0,  # recording rate [Hz]
    "mode": "sampled",  # sampled | continuous
    "integrator": "rk4",  # rk4 | euler
    "seed": 0,
    "reference": {"kind": "hover", "p_ned": [0.0, 0.0, -1.0], "psi": 0.0},
    "arm_reference": "fixed",
    "disturbance": "none",
    # the constant force f_ext_ned [N] and torque tau_ext_frd [N m] of eq. 2.5, each 3
    # numbers, in place of the named disturbance's (its time-varying parts stay)
    "disturbance_constants": {},
    "motor_time_constant": 0.0,  # [s]; 0 = ideal motors
    # rotors: the vehicle's rotor mixer (eq. 2.7) with its thrust limits; ideal: the
    # commanded (u, tau) applied exactly, no saturation (the thesis's simulations)
    "actuators": "rotors",
    "gains": {},
    "controller_options": {},
    # Joint PID of the arm (kp, ki, kd scalars or per joint). Empty: the documented
    # defaults of controllers.arm_pid for the thesis arm, sim.kinematics.arm_tuning for others.
    "arm_gains": {},
    "initial": {
        "p_ned": [0.0, 0.0, -1.0],
        "v_ned": [0.0, 0.0, 0.0],
        "eta": [0.0, 0.0, 0.0],
        "omega_frd": [0.0, 0.0, 0.0],
    },
    "payload": {},  # pick and place: filled by the scenario
    "ibvs": {},  # options of the Ch. 3 IBVS scenarios (sim.scenarios.ibvs.IBVS_OPTIONS)
    "max_position_m": 100.0,  # divergence bound on |p|
    "max_tilt_deg": 90.0,  # divergence bound on the tilt of b3 from n3
    "settle_time": 10.0,  # [s] start of the "after settle" metrics
}

#: The keys of ``disturbance_constants``: the constant force [N] NED and torque [N m] FRD.
DISTURBANCE_CONSTANTS = ("f_ext_ned", "tau_ext_frd")
_MODES = ("sampled", "continuous")
_ACTUATORS = ("rotors", "ideal")
_INTEGRATORS = ("rk4", "euler")


def _full_simulator_gains(controller: str | None) -> dict:
    """Default gain overrides of a controller in the full simulator (empty for most).

    Table 5.1 asks for more torque and thrust bandwidth than the thesis vehicle's
    rotors have; ``controllers.backstepping_common.FULL_SIMULATOR_GAINS`` holds the
    measured overrides with which the Ch. 5 designs fly it. They are written into
    config.toml like any gain, so a run's config reproduces it.
    """
    return dict(FULL_SIMULATOR_GAINS.get(controller or DEFAULTS["controller"], {}))


class RunConfig(dict):
    """A validated run configuration (a dict with every key of ``DEFAULTS``)."""

    @classmethod
    def from_dict(cls, data: dict, source: str = "config") -> RunConfig:
        """Merge ``data`` over the defaults and validate. Unknown keys are errors."""
        unknown = sorted(set(data) - set(DEFAULTS))
        if unknown:
            raise ConfigError(
                f"{source}: unknown key(s) {unknown}; known keys: {', '.join(DEFAULTS)}"
            )
        cfg = cls(copy.deepcopy(DEFAULTS))
        if not data.get("gains"):
            data = {**data, "gains": _full_simulator_gains(data.get("controller"))}
        for key, value in data.items():
            if isinstance(DEFAULTS[key], dict) and key not in (
                "gains", "payload", "reference", "ibvs"
            ):
                merged = dict(DEFAULTS[key])
                if not isinstance(value, dict):
                    raise ConfigError(f"{source}: {key} must be a table, got {value!r}")
                merged.update(value)
                cfg[key] = merged
            else:
                cfg[key] = copy.deepcopy(value)
        cfg.validate(source)
        return cfg

    def validate(self, source: str = "config") -> None:
        """Check values; raise ConfigError naming the key."""
        for key in ("duration", "dt", "control_dt", "output_rate", "max_position_m"):
            self[key] = positive(f"{source}: {key}", self[key], error=ConfigError)
        self["max_tilt_deg"] = positive(
            f"{source}: max_tilt_deg", self["max_tilt_deg"], error=ConfigError
        )
        settle = self["settle_time"]
        if isinstance(settle, bool) or not isinstance(settle, (int, float)) or not (
            math.isfinite(settle) and settle >= 0.0
        ):
            raise ConfigError(
                f"{source}: settle_time must be a number of seconds >= 0 (the start of the "
                f"'after settle' metrics), got {settle!r}"
            )
        self["settle_time"] = float(settle)
        for key in ("dt", "control_dt"):
            if self[key] > self["duration"]:
                raise ConfigError(
                    f"{source}: {key} = {self[key]:g} s is longer than duration = "
                    f"{self['duration']:g} s: not one step would be simulated; lower {key} "
                    "or raise duration"
                )
        if self["duration"] * self["output_rate"] < 1.0:
            raise ConfigError(
                f"{source}: output_rate = {self['output_rate']:g} Hz records nothing after "
                f"t = 0 in duration = {self['duration']:g} s; raise output_rate to at least "
                f"{1.0 / self['duration']:g} Hz"
            )
        if self["motor_time_constant"] != 0:
            self["motor_time_constant"] = positive(
                f"{source}: motor_time_constant", self["motor_time_constant"], error=ConfigError
            )
        if self["mode"] not in _MODES:
            raise ConfigError(f"{source}: mode must be one of {_MODES}, got {self['mode']!r}")
        if self["integrator"] not in _INTEGRATORS:
            raise ConfigError(
                f"{source}: integrator must be one of {_INTEGRATORS}, got {self['integrator']!r}"
            )
        if self["control_dt"] < self["dt"] * (1 - 1e-9):
            raise ConfigError(
                f"{source}: control_dt = {self['control_dt']} s is shorter than the physics "
                f"step dt = {self['dt']} s"
            )
        ratio = self["control_dt"] / self["dt"]
        if abs(ratio - round(ratio)) > 1e-9:
            raise ConfigError(f"{source}: control_dt must be a whole multiple of dt")
        if self["actuators"] not in _ACTUATORS:
            raise ConfigError(
                f"{source}: actuators must be one of {_ACTUATORS}, got {self['actuators']!r}"
            )
        if self["actuators"] == "ideal" and self["motor_time_constant"]:
            raise ConfigError(
                f"{source}: motor_time_constant needs actuators = 'rotors' (ideal actuators "
                "apply the commanded wrench at once)"
            )
        if self["mode"] == "continuous" and self["motor_time_constant"]:
            raise ConfigError(f"{source}: motor_time_constant needs mode = 'sampled'")
        if not isinstance(self["seed"], int) or isinstance(self["seed"], bool):
            raise ConfigError(f"{source}: seed must be an integer, got {self['seed']!r}")
        if self["seed"] < 0:
            raise ConfigError(
                f"{source}: seed must be >= 0 (numpy's SeedSequence takes no negative "
                f"seeds), got {self['seed']}"
            )
        init = self["initial"]
        unknown = sorted(set(init) - {"p_ned", "v_ned", "eta", "omega_frd", "alpha"})
        if unknown:
            raise ConfigError(f"{source}: initial has unknown key(s) {unknown}")
        for key in ("p_ned", "v_ned", "eta", "omega_frd"):
            init[key] = vector(f"{source}: initial.{key}", init[key], 3, error=ConfigError).tolist()
        if "alpha" in init:
            init["alpha"] = vector(
                f"{source}: initial.alpha", init["alpha"], error=ConfigError
            ).tolist()
        if abs(init["eta"][1]) >= math.pi / 2:
            raise ConfigError(f"{source}: initial.eta pitch must be inside (-pi/2, pi/2)")
        for key in ("controller", "vehicle", "arm", "scenario", "arm_reference", "disturbance"):
            if not isinstance(self[key], str):
                raise ConfigError(f"{source}: {key} must be a string, got {self[key]!r}")
        constants = self["disturbance_constants"]
        unknown = sorted(set(constants) - set(DISTURBANCE_CONSTANTS))
        if unknown:
            raise ConfigError(
                f"{source}: disturbance_constants has unknown key(s) {unknown}; known: "
                f"{', '.join(DISTURBANCE_CONSTANTS)}"
            )
        for key in constants:
            constants[key] = vector(f"{source}: disturbance_constants.{key}", constants[key], 3,
                                    error=ConfigError).tolist()  # fmt: skip
        if not isinstance(self["reference"], dict) or "kind" not in self["reference"]:
            raise ConfigError(f"{source}: reference must be a table with a 'kind'")

    def to_toml(self) -> str:
        """The fully resolved config as TOML text."""
        return tomli_w.dumps(_tomlable(dict(self)))


def _tomlable(value):
    """Drop None (TOML has no null) and make tuples lists."""
    if isinstance(value, dict):
        return {k: _tomlable(v) for k, v in value.items() if v is not None}
    if isinstance(value, (list, tuple)):
        return [_tomlable(v) for v in value]
    if hasattr(value, "tolist"):
        return value.tolist()
    return value


def load_config_file(path: str | Path) -> dict:
    """Read a TOML run config; errors name the file."""
    return read_toml_file(path, "--config: file")


def read_toml_file(path: str | Path, what: str, error: type[ConfigError] = ConfigError) -> dict:
    """Read the TOML file ``path``: every failure is one ``error`` that names the file.

    Args:
        path: the file.
        what: how a message names it, e.g. "--config: file" or "sweep spec".
        error: the ConfigError subclass to raise.
    """
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError as exc:
        raise error(f"{what} {path} not found") from exc
    except IsADirectoryError as exc:
        raise error(f"{what} {path} is a folder; give a .toml file") from exc
    except OSError as exc:
        raise error(f"{what} {path} cannot be read ({exc.strerror or exc})") from exc
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not valid TOML (not UTF-8 text: {exc.reason} at byte "
                    f"{exc.start})") from exc  # fmt: skip
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML ({exc})") from exc
