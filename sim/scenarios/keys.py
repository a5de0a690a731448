"""Every key ``uam run --set`` takes, with its type, default and unit (``--list-keys``).

:func:`config_keys` lists the keys of a resolved run config: the top-level keys of
``sim.scenarios.config.DEFAULTS``, then the entries of its tables, as the config
resolves them for its scenario, controller and arm (``gains.*`` are the gains of
that controller, ``controller_options.*`` its declared options, ``reference.*`` the
parameters of the scenario's reference, ``ibvs.*`` the options of an IBVS scenario).
The units and one-line meanings are :data:`KEY_DOCS`.
"""

from __future__ import annotations

import inspect
from dataclasses import MISSING, dataclass, fields

import numpy as np

from controllers import controller_options, make_controller
from sim.core.disturbances import DISTURBANCE_KINDS
from sim.references import vehicle as refs
from sim.scenarios.arm_profiles import ARM_REFERENCE_KINDS
from sim.scenarios.config import DEFAULTS, RunConfig
from sim.scenarios.ibvs import IBVS_OPTIONS, is_ibvs
from sim.vision.closed_loop import IbvsScenario
from uam_pin import UAM
from uam_pin.arms import arm_spec

__all__ = ["KeyRow", "KEY_DOCS", "config_keys", "format_keys"]

#: key -> (unit, meaning). Keys of tables are dotted (``initial.p_ned``).
KEY_DOCS: dict[str, tuple[str, str]] = {
    "scenario": ("", "a `uam scenarios` name"),
    "controller": ("", "vehicle controller (`uam run --help`)"),
    "vehicle": ("", "thesis | ibvs | hexarotor | a URDF path (rotor .toml beside it)"),
    "arm": ("", "thesis | flying_arm_2 | so100 | so101 | z1 | none | a URDF path"),
    "mount.xyz": ("m", "arm root in the body frame (FLU); default: the arm's"),
    "mount.rpy": ("rad", "arm root orientation (FLU); default: the arm's"),
    "thrust_check": ("", "refuse a UAM that needs > 80 % of the rotor thrust to hover"),
    "duration": ("s", "simulated time"),
    "dt": ("s", "physics step"),
    "control_dt": ("s", "controller period (sampled mode), a multiple of dt"),
    "output_rate": ("Hz", "recording rate of result.npz"),
    "mode": ("", "sampled (zero-order hold) | continuous (one RK4 with the controller)"),
    "integrator": ("", "rk4 | euler"),
    "seed": ("", "random seed, >= 0"),
    "reference.kind": ("", "hover | figure8 | pick-and-place"),
    "reference.p_ned": ("m", "hover set-point (NED)"),
    "reference.psi": ("rad", "hover yaw"),
    "reference.A": ("m", "figure-8 north amplitude"),
    "reference.B": ("m", "figure-8 east amplitude"),
    "reference.T": ("s", "figure-8 period"),
    "reference.altitude_ned": ("m", "figure-8 NED height (negative: up)"),
    "reference.psi_amp": ("rad", "figure-8 yaw amplitude"),
    "reference.p1_ned": ("m", "pick-and-place: above the cube (Table 4.4)"),
    "reference.psi1": ("rad", "pick-and-place: yaw there"),
    "reference.p2_ned": ("m", "pick-and-place: above the place"),
    "reference.psi2": ("rad", "pick-and-place: yaw there"),
    "reference.p_final_ned": ("m", "pick-and-place: the final set-point"),
    "reference.psi_final": ("rad", "pick-and-place: the final yaw"),
    "reference.lowering_amplitude": ("m", "pick-and-place: how far it lowers to grasp"),
    "reference.lowering_duration": ("s", "pick-and-place: how long the lowering takes"),
    "reference.sigmoid_center": ("s", "pick-and-place: middle of the transfer"),
    "reference.sigmoid_rate": ("1/s", "pick-and-place: steepness of the transfer"),
    "reference.normalize_sigmoid": ("", "pick-and-place: transfer exactly from p1 to p2"),
    "reference.times": ("s", "pick-and-place: the row times of Table 4.4"),
    "arm_reference": ("", " | ".join(ARM_REFERENCE_KINDS)),
    "disturbance": ("", " | ".join(DISTURBANCE_KINDS) + " (`uam run --help`)"),
    "motor_time_constant": ("s", "first-order rotor lag; 0: ideal motors"),
    "actuators": ("", "rotors (the mixer and rotor limits) | ideal (the commanded thrust and "
                  "torques exactly, as the thesis's simulations)"),
    "arm_gains.kp": ("N m/rad", "joint PID, a number or one per joint"),
    "arm_gains.ki": ("N m/(rad s)", "joint PID integral gain"),
    "arm_gains.kd": ("N m s/rad", "joint PID derivative gain"),
    "initial.p_ned": ("m", "initial position (NED)"),
    "initial.v_ned": ("m/s", "initial velocity (NED)"),
    "initial.eta": ("rad", "initial ZYX Euler angles (roll, pitch, yaw)"),
    "initial.omega_frd": ("rad/s", "initial body rate (FRD)"),
    "initial.alpha": ("rad", "initial joint angles; default: the arm reference at 0"),
    "max_position_m": ("m", "a run beyond |p| is diverged"),
    "max_tilt_deg": ("deg", "a run tilted beyond is diverged"),
    "settle_time": ("s", "start of the 'after settle' metrics"),
    "ibvs.noise": ("", "table3.1 | table3.1-psd | none (measurement noise)"),
    "ibvs.focal_error": ("", "nominal focal length = (1 + focal_error) true"),
    "ibvs.K_T": ("N", "thrust constant, u = K_T f_T"),
    "ibvs.X3_star": ("m", "desired depth of the lines"),
    "ibvs.delta_v": ("m/s^2", "disturbance in the virtual-camera frame (eq. 2.22a)"),
    "ibvs.p0_ned": ("m", "initial position (NED)"),
    "ibvs.eta0": ("rad", "initial attitude"),
    "ibvs.physics_rate_hz": ("Hz", "physics rate of the IBVS loop"),
    "ibvs.tau_max_frd": ("N m", "per-axis torque limits (3 numbers; none: unlimited)"),
    "ibvs.gains": ("", "a table of overrides of Table 3.3"),
}


@dataclass(frozen=True)
class KeyRow:
    """One settable key: ``--set KEY=VALUE``."""

    key: str
    type: str
    default: object
    unit: str
    what: str


def _type(value) -> str:
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int):
        return "int"
    if isinstance(value, float):
        return "float"
    if isinstance(value, str):
        return "string"
    arr = np.asarray(value)
    if arr.dtype.kind in "fiu" and arr.ndim:
        return f"{arr.size} numbers"
    return type(value).__name__


def _plain(value):
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, float):
        return float(f"{value:.6g}")
    if isinstance(value, list):
        return [_plain(v) for v in value]
    return value


def _row(key: str, value, unit: str = "", what: str = "") -> KeyRow:
    doc_unit, doc_what = KEY_DOCS.get(key, (unit, what))
    return KeyRow(key, _type(value), _plain(value), doc_unit or unit, doc_what or what)


def config_keys(cfg: RunConfig) -> list[KeyRow]:
    """The settable keys of ``cfg`` with the values it resolves them to (module docstring)."""
    rows: list[KeyRow] = []
    for key, default in DEFAULTS.items():
        if isinstance(default, dict):
            continue
        rows.append(_row(key, cfg[key]))
    rows += [_row(f"mount.{k}", v) for k, v in _mount(cfg).items()]
    rows += [_row(f"initial.{k}", v) for k, v in cfg["initial"].items()]
    if "alpha" not in cfg["initial"] and cfg["arm"].lower() != "none" and not is_ibvs(cfg):
        rows.append(KeyRow("initial.alpha", "numbers", "arm reference at t = 0",
                           *KEY_DOCS["initial.alpha"]))  # fmt: skip
    if is_ibvs(cfg):
        return rows + _ibvs_rows(cfg)
    rows += _reference_rows(cfg)
    rows += _controller_rows(cfg)
    for k in ("kp", "ki", "kd"):
        value = cfg["arm_gains"].get(k)
        shown = "tuned for the arm" if value is None else _plain(value)
        unit, what = KEY_DOCS[f"arm_gains.{k}"]
        rows.append(KeyRow(f"arm_gains.{k}", "float or numbers", shown, unit, what))
    rows += [_row(f"payload.{k}", v, what="pick and place") for k, v in cfg["payload"].items()]
    return rows


def _mount(cfg) -> dict:
    arm = cfg["arm"]
    if arm.lower() == "none" or is_ibvs(cfg):
        return {}
    spec = arm_spec(arm)
    return {"xyz": list(spec.mount_xyz), "rpy": list(spec.mount_rpy), **cfg["mount"]}


def _reference_rows(cfg) -> list[KeyRow]:
    ref = dict(cfg["reference"])
    kind = ref.get("kind")
    params = {}
    cls = {"hover": refs.Hover, "figure8": refs.Figure8,
           "pick-and-place": refs.PickAndPlaceReference}.get(kind)  # fmt: skip
    if cls is not None:
        for p in inspect.signature(cls).parameters.values():
            if p.default is not inspect.Parameter.empty and p.kind is not p.VAR_KEYWORD:
                params[p.name] = p.default
    params.update({k: v for k, v in ref.items() if k != "kind"})
    return [_row("reference.kind", kind)] + [_row(f"reference.{k}", v) for k, v in params.items()]


def _controller_rows(cfg) -> list[KeyRow]:
    name = cfg["controller"]
    arm = cfg["arm"]
    uam = UAM.load(vehicle=cfg["vehicle"], arm=None if arm.lower() == "none" else arm,
                   mount=cfg["mount"] or None, check_thrust=False)  # fmt: skip
    m, J = uam.vehicle_inertia(np.zeros(uam.n_arm))
    ctl = make_controller(name, m, J, cfg["gains"] or None)
    rows = [_row(f"gains.{k}", v, what=f"{name} gain") for k, v in sorted(ctl.gains.items())]
    for key, (kind, default) in sorted(controller_options(name).items()):
        shown = "controller's" if default is inspect.Parameter.empty else default
        rows.append(KeyRow(f"controller_options.{key}", _KIND_TYPES.get(kind, kind),
                           _plain(shown), "", f"{name} option"))  # fmt: skip
    return rows


#: ``controllers.OPTION_KINDS`` in the words of the other rows.
_KIND_TYPES = {"number": "float", "number or None": "float or none", "str": "string",
               "callable": "callable (API only)"}  # fmt: skip


def _ibvs_rows(cfg) -> list[KeyRow]:
    defaults = {f.name: f.default for f in fields(IbvsScenario) if f.default is not MISSING}
    types = {"tau_max_frd": "3 numbers", "gains": "table", "noise": "string"}
    rows = []
    for key in IBVS_OPTIONS:
        value = cfg["ibvs"].get(key, defaults.get(key))
        if key == "noise":
            value = cfg["ibvs"].get(key, "table3.1")
        unit, what = KEY_DOCS.get(f"ibvs.{key}", ("", "IBVS scenario option"))
        shown = "none" if value is None else _plain(value)
        rows.append(KeyRow(f"ibvs.{key}", types.get(key, _type(value)), shown, unit, what))
    return rows


def format_keys(rows: list[KeyRow]) -> str:
    """The rows as an aligned table (``uam run --list-keys``)."""
    cells = [(r.key, r.type, str(r.default), r.unit, r.what) for r in rows]
    head = ("KEY", "TYPE", "DEFAULT", "UNIT", "MEANING")
    width = [max(len(c[i]) for c in [head, *cells]) for i in range(4)]
    width = [min(w, limit) for w, limit in zip(width, (34, 14, 30, 12), strict=True)]
    lines = []
    for c in [head, *cells]:
        lines.append("  ".join(f"{c[i]:<{width[i]}}" for i in range(4)) + "  " + c[4])
    return "\n".join(lines)
