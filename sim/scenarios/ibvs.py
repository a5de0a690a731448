"""The IBVS scenarios of Ch. 3, defined once: their registry entries, builders and options.

- ``ibvs-line`` (Sec. 3.3): two parallel lines placed so that the printed initial
  features hold at the start (:func:`initial_placement_thesis`), without measurement
  noise and with the exact focal length: the closest setting to the thesis's in which
  every Sec. 3.3 bound holds (the reproduction report, ``uam reproduce``, measures it);
- ``ibvs-line-printed``: the same with the printed Table 3.1 noise and the +20 %
  focal-length error. It loses the target within seconds (``status = target_lost``):
  the printed sigma(e_l) = 0.1785 passes into the roll command as sigma(phi*) ~ 0.4 rad
  and a line leaves the 480-px image; the focal error alone biases the lateral error
  to ~0.14 m (docs/errata/ch3.md);
- ``ibvs-line-turn`` (Sec. 3.4): a line target with a 30 deg turn under a pitch
  profile, no noise and the exact focal length by default (as ``ibvs-line``).

The ``IbvsScenario`` dataclass keeps the printed values (Table 3.1 noise, +20 %) as its
defaults; the scenarios above set theirs in their ``[ibvs]`` table.

A run config's ``[ibvs]`` table sets the options of :data:`IBVS_OPTIONS`
(:func:`scenario_for`); the thesis's bounds after 10 s are :data:`THESIS_BOUNDS`.
"""

from __future__ import annotations

import math

import numpy as np

from sim.vision.closed_loop import IbvsScenario, PitchProfile
from sim.vision.features import EPSILON_LATERAL
from sim.vision.sensors import TABLE_3_1_NOISE, NoiseSpec
from sim.vision.targets import LineTarget, parallel_lines, piecewise_linear_lines
from uam_pin.errors import ConfigError, VisionError
from uam_pin.frames import T_FLIP

__all__ = [
    "IBVS_SCENARIOS",
    "IBVS_OPTIONS",
    "NOISE_PRESETS",
    "THESIS_BOUNDS",
    "initial_placement_thesis",
    "make_scenario",
    "is_ibvs",
    "scenario_for",
    "lines_near_flight",
]

#: Options of the [ibvs] table of a run config (fields of ``IbvsScenario``).
IBVS_OPTIONS = ("noise", "focal_error", "K_T", "X3_star", "delta_v", "p0_ned", "eta0",
                "physics_rate_hz", "tau_max_frd", "gains")


def initial_placement_thesis(
    p0_ned=(-0.3, 0.0, -5.0),
    psi0: float = 0.0,
    s_psi0: float = 0.35 * math.pi,
    s_l0: float = 0.35,
    X3_star: float = 6.0,
    focal_px: float = 415.0,
    epsilon: float = EPSILON_LATERAL,
    z_ned: float = 0.0,
    n_lines: int = 2,
    spacing_m: float = 1.0 / math.sqrt(3.0),
) -> LineTarget:
    """Lines placed so that the printed initial features of Sec. 3.3 hold at p0.

    ``s_psi0 = alpha^v = psi0 - psi_line`` gives the line heading
    ``psi_line = psi0 - s_psi0``. ``s_l = epsilon rho_m s_h = epsilon lambda c_m / X3*``
    gives the centre line's signed distance ``c_m = s_l0 X3* / (epsilon lambda)``
    (0.506 m for the thesis values) along the normal ``(sin s_psi0, cos s_psi0)`` of V.
    ``s_h0 = (z_ned - p0_3) / X3*`` is then fixed by the height (5/6 for the thesis
    values: the printed 0.82 cannot hold together with p_3 -> -6 m, see
    docs/errata/ch3.md).
    """
    if not (math.isfinite(focal_px) and focal_px > 0.0):
        raise VisionError(f"initial placement: focal length must be > 0 px, got {focal_px!r}")
    if not (math.isfinite(X3_star) and X3_star > 0.0):
        raise VisionError(f"initial placement: X3_star must be > 0 m, got {X3_star!r}")
    psi_line = psi0 - s_psi0
    c_m = s_l0 * X3_star / (epsilon * focal_px)
    a = s_psi0
    n_v = np.array([math.sin(a), math.cos(a)])
    cz, sz = math.cos(psi0), math.sin(psi0)
    n_ned = np.array([cz * n_v[0] - sz * n_v[1], sz * n_v[0] + cz * n_v[1]])
    point = np.asarray(p0_ned[:2], dtype=float) + c_m * n_ned
    return parallel_lines(psi_line, tuple(point), n_lines, spacing_m, z_ned=z_ned)


def _ibvs_line(name: str = "ibvs-line", **kw) -> IbvsScenario:
    p0 = kw.pop("p0_ned", (-0.3, 0.0, -5.0))
    X3 = kw.get("X3_star", 6.0)
    lam = kw.get("focal_px", 415.0)
    target = kw.pop("target", None) or initial_placement_thesis(
        p0_ned=p0, X3_star=X3, focal_px=lam, epsilon=kw.get("epsilon", EPSILON_LATERAL)
    )
    return IbvsScenario(name=name, target=target, p0_ned=tuple(p0), **kw)


def _ibvs_line_printed(**kw) -> IbvsScenario:
    return _ibvs_line(name="ibvs-line-printed", **kw)


def _ibvs_line_turn(**kw) -> IbvsScenario:
    """Sec. 3.4 turn, in simulation: 2 lines with a 30 deg turn 5 m ahead, start above the
    first leg (0.1 m off, at X3* = 6 m, estimates at hover), pitch -0.04 rad for 3 s at
    t = 5 s, +0.04 rad for 3 s at t = 16 s (1.2 m/s cruise), 30 s, no noise by default."""
    target = kw.pop("target", None) or piecewise_linear_lines(
        heading_rad=0.0, turn_rad=math.radians(30.0), turn_point_ned=(5.0, 0.0)
    )
    defaults = dict(
        p0_ned=(0.0, 0.1, -6.0),
        pitch=PitchProfile(((5.0, 8.0, -0.04), (16.0, 19.0, 0.04))),
        duration=30.0,
        require_parallel=False,
        D_h_hat0=0.54,
        D_l_hat0=0.11,
        noise=NoiseSpec(),  # Table 3.1 noise loses the target within 1 s (docs/errata/ch3.md)
    )
    defaults.update(kw)
    return IbvsScenario(name="ibvs-line-turn", target=target, **defaults)


_IBVS_COMMON = {"vehicle": "ibvs", "arm": "none", "controller": "ibvs", "settle_time": 10.0}
#: What the thesis printed for Sec. 3.3 (Table 3.1 noise, lambda_hat = 1.2 lambda) and the
#: closest setting in which every Sec. 3.3 bound holds (no noise, lambda_hat = lambda).
_PRINTED = {"noise": "table3.1", "focal_error": 0.2}
_EXACT = {"noise": "none", "focal_error": 0.0}

#: The IBVS scenarios, defined here only: ``summary`` and ``config`` as every entry of
#: ``sim.scenarios.registry.SCENARIOS`` (which includes these), and ``build``, the
#: builder of the ``IbvsScenario`` that ``make_scenario`` calls.
IBVS_SCENARIOS: dict[str, dict] = {
    "ibvs-line": {
        "summary": "Ch. 3: hold height, lateral offset and heading over two parallel lines "
        "from image features (20 s); no noise and the exact focal length, the only setting "
        "in which every Sec. 3.3 bound holds (see ibvs-line-printed)",
        "config": {**_IBVS_COMMON, "duration": 20.0, "ibvs": dict(_EXACT)},
        "build": _ibvs_line,
    },
    "ibvs-line-printed": {
        "summary": "Ch. 3 as printed: Table 3.1 noise and +20 % focal error; the target is "
        "lost within seconds (status target_lost, docs/errata/ch3.md)",
        "config": {**_IBVS_COMMON, "duration": 20.0, "ibvs": dict(_PRINTED)},
        "build": _ibvs_line_printed,
    },
    "ibvs-line-turn": {
        "summary": "Sec. 3.4: follow a line target with a 30 deg turn under a pitch profile "
        "(30 s, no noise, exact focal length)",
        "config": {**_IBVS_COMMON, "duration": 30.0, "ibvs": dict(_EXACT)},
        "build": _ibvs_line_turn,
    },
}


#: Named noise settings. "table3.1": the printed means and standard deviations.
#: "table3.1-psd": the printed means with std sqrt(PSD f_s) from the "Mean PSD" column
#: (how Simulink's band-limited white noise turns a noise power into a variance);
#: the two columns disagree for e_h, e_l and phi (docs/errata/ch3.md). "none": no noise.
NOISE_PRESETS: dict[str, NoiseSpec] = {
    "table3.1": TABLE_3_1_NOISE,
    "table3.1-psd": NoiseSpec(
        e_h=(7.85e-4, math.sqrt(10 ** (-45.0 / 10) * 21.7)),
        e_l=(-0.0498, math.sqrt(10 ** (-36.3 / 10) * 21.7)),
        e_psi=(7.14e-4, math.sqrt(10 ** (-76.5 / 10) * 21.7)),
        phi=(-0.0026, math.sqrt(10 ** (-109.0 / 10) * 93.9)),
        theta=(0.0159, math.sqrt(10 ** (-94.6 / 10) * 93.9)),
    ),
    "none": NoiseSpec(),
}


def make_scenario(name: str, **overrides) -> IbvsScenario:
    """Build scenario ``name`` (a key of ``IBVS_SCENARIOS``) with field overrides.

    ``noise`` may be a ``NoiseSpec`` or a key of ``NOISE_PRESETS``.
    """
    if isinstance(overrides.get("noise"), str):
        key = overrides["noise"]
        if key not in NOISE_PRESETS:
            raise ConfigError(f"ibvs: unknown noise {key!r}; known: {', '.join(NOISE_PRESETS)}")
        overrides["noise"] = NOISE_PRESETS[key]
    if name not in IBVS_SCENARIOS:
        raise ConfigError(
            f"ibvs: unknown scenario {name!r}; known: {', '.join(IBVS_SCENARIOS)}"
        )
    known = set(IbvsScenario.__dataclass_fields__) - {"name"}
    for k in overrides:
        if k not in known:
            raise ConfigError(f"ibvs: unknown scenario option {k!r}; known: {sorted(known)}")
    return IBVS_SCENARIOS[name]["build"](**overrides)


#: The thesis's claims for ibvs-line after 10 s (Sec. 3.3).
THESIS_BOUNDS = {
    "ibvs_abs_e_psi_max": 0.003,
    "ibvs_abs_e_l_max": 0.012,
    "ibvs_abs_e_h_max": 0.02,
    "ibvs_lateral_error_max": 0.035,
    "ibvs_height_error_max": 0.02,
}


def is_ibvs(cfg) -> bool:
    """True for a run config of an IBVS scenario (Ch. 3)."""
    return cfg["scenario"] in IBVS_SCENARIOS


def scenario_for(cfg) -> IbvsScenario:
    """The ``IbvsScenario`` of a validated run config; ConfigError names the key.

    Raises:
        ConfigError: an unknown ``[ibvs]`` option, a controller other than ibvs, an
            arm or another vehicle.
    """
    options = dict(cfg["ibvs"])
    unknown = sorted(set(options) - set(IBVS_OPTIONS))
    if unknown:
        raise ConfigError(f"ibvs: unknown option(s) {unknown}; known: {', '.join(IBVS_OPTIONS)}")
    for key in ("delta_v", "p0_ned", "eta0", "tau_max_frd"):
        if key in options:
            options[key] = tuple(float(x) for x in options[key])
    if cfg["controller"] != "ibvs":
        raise ConfigError(f"controller: {cfg['scenario']} is flown by the image-based "
                          f"controller of Ch. 3, 'ibvs', not {cfg['controller']!r} (a "
                          "state-feedback controller); drop --controller or give ibvs")
    if cfg["arm"].lower() != "none" or cfg["vehicle"] != "ibvs":
        raise ConfigError(f"{cfg['scenario']}: the IBVS vehicle of Table 3.2 flies bare; "
                          "use --arm none --vehicle ibvs (the defaults of this scenario)")
    return make_scenario(cfg["scenario"], duration=cfg["duration"], **options)


def lines_near_flight(lines_ned, p_ned: np.ndarray, margin_m: float = 3.0) -> list:
    """The target polylines clipped to the flight's bounding box (+ margin), in world
    coordinates and lifted 5 mm above the ground so that they draw over the grid
    (the ``ground_lines_world`` of the run's scene)."""
    if lines_ned is None or len(p_ned) == 0:
        return []
    lo, hi = p_ned[:, :2].min(axis=0) - margin_m, p_ned[:, :2].max(axis=0) + margin_m
    out = []
    for poly in np.asarray(lines_ned, dtype=float):
        pts = [poly[0]]
        for a, b in zip(poly[:-1], poly[1:], strict=True):
            n = max(2, int(np.linalg.norm(b - a) / 0.05))
            pts.extend(a + (b - a) * s for s in np.linspace(0.0, 1.0, n)[1:])
        pts = np.array(pts)
        inside = np.all((pts[:, :2] >= lo) & (pts[:, :2] <= hi), axis=1)
        if inside.sum() >= 2:
            world = pts[inside] @ T_FLIP
            world[:, 2] += 0.005
            out.append(world.tolist())
    return out
