"""An IBVS scenario of Ch. 3 as a vehicle of the engine, and its run.

:func:`ibvs_case` checks an ``IbvsScenario`` (``sim.vision.closed_loop``) and makes
the vehicle of the engine: the bare IBVS vehicle, its compiled IBVS law, its camera
and attitude sensing (a seeded ``IbvsSensors``), the pitch reference and the
actuation and disturbance constants (``sim.plants.ibvs.IbvsCase``).
:func:`simulate_ibvs` flies one through ``sim.core.loop.run_loop``
(``sim.plants.ibvs.run_ibvs_cases``) and returns the arrays of the run
(``sim.vision.closed_loop``'s module docstring); :func:`simulate_ibvs_batch` flies
many in one lockstep batch, each with its own seed, gains and scenario (of one
physics and output rate), each bitwise as it runs alone.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from controllers.ibvs import (
    IBVS_CMD_F_T,
    IBVS_CMD_PHI_REF,
    IBVS_CMD_PSI_REF,
    IBVS_CMD_THETA_REF,
    IBVS_MEAS_ETA_OUTER,
    IBVS_MEAS_S,
    IbvsController,
    IbvsGainWarning,
    IbvsMeasurement,
    gain_condition_violations,
)
from sim.core.loop import Timing
from sim.core.status import RunStatus
from sim.plants.ibvs import IbvsCase, run_ibvs_cases
from sim.vision.camera import Camera
from sim.vision.closed_loop import (
    IbvsScenario,
    check_physics_rate,
    ibvs_model,
    ibvs_signals,
    true_parameters,
)
from sim.vision.features import desired_mu
from sim.vision.sensors import IbvsSensors
from uam_pin import UAM
from uam_pin.errors import ConfigError, VisionError
from uam_pin.frames import from_thesis

__all__ = ["IbvsSetup", "fly_ibvs", "ibvs_case", "simulate_ibvs", "simulate_ibvs_batch"]


@dataclass
class IbvsSetup:
    """A checked scenario as a vehicle of the engine, and what its run's arrays need."""

    scenario: IbvsScenario
    case: IbvsCase
    timing: Timing
    rate_hz: float  # the physics rate used [Hz]
    mu_star: float
    parameters: dict  # true_parameters(): b_h, D_h, b_l, D_l
    focal_nominal_px: float


def ibvs_case(sc: IbvsScenario, seed: int = 0, enforce_rate: bool = True, model_data=None,
              uam: UAM | None = None) -> IbvsSetup:  # fmt: skip
    """The vehicle of one scenario (all the checks of a run, before it).

    Args:
        sc: the scenario (``sim.scenarios.ibvs.make_scenario``).
        seed: seed of the noise Generator of this vehicle.
        enforce_rate: raise the physics rate to resolve the inner-loop poles
            (``check_physics_rate``, with a warning); False keeps ``sc.physics_rate_hz``.
        model_data: optional (pin.Model, mass, J (3,3)) of ``ibvs_model``: the mass and
            J used; the plant is ``uam`` (loaded when None).

    Raises:
        VisionError: fewer than two lines, non-parallel lines for ``ibvs-line``,
            focal length <= 0.
        ConfigError: bad rates, gains or torque limits.
    """
    if sc.require_parallel:
        sc.target.require_parallel(sc.name)
    cam = Camera(focal_px=sc.focal_px)
    lam_nom = (1.0 + sc.focal_error) * sc.focal_px
    if not (math.isfinite(lam_nom) and lam_nom > 0):
        raise VisionError(
            f"ibvs.focal_error = {sc.focal_error!r}: the nominal focal length (1 + focal_error) "
            f"* focal_px = {lam_nom!r} must be > 0 px; use a focal_error > -1"
        )
    for k in ("duration", "physics_rate_hz", "output_rate_hz", "K_T", "X3_star"):
        val = getattr(sc, k)
        if not (math.isfinite(val) and val > 0):
            raise ConfigError(f"ibvs: {k} must be > 0, got {val!r}")
    uam = UAM.load(vehicle="ibvs", arm=None) if uam is None else uam
    _, m, J = model_data if model_data is not None else ibvs_model(uam)
    ctrl = IbvsController(m, J, sc.gains, D_h_hat0=sc.D_h_hat0, D_l_hat0=sc.D_l_hat0)
    rate = float(sc.physics_rate_hz)
    new_rate, lam_max = check_physics_rate(rate, ctrl.gains, np.diag(J))
    if enforce_rate and new_rate > rate:
        warnings.warn(
            f"ibvs: physics rate {rate:g} Hz does not resolve the inner-loop pole "
            f"{-lam_max:.0f} rad/s; using {new_rate:g} Hz",
            stacklevel=2,
        )
        rate = new_rate
    ratio = rate / sc.output_rate_hz
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise ConfigError(
            f"ibvs: physics rate {rate:g} Hz must be an integer multiple of the output rate "
            f"{sc.output_rate_hz:g} Hz"
        )
    par = true_parameters(sc, m)
    for msg in gain_condition_violations(ctrl.gains, par["b_h"], par["b_l"]):
        warnings.warn(f"ibvs gains violate Theorem 3.2.1: {msg}", IbvsGainWarning, stacklevel=2)
    tau_max = None
    if sc.tau_max_frd is not None:
        tau_max = np.asarray(sc.tau_max_frd, dtype=float)
        if tau_max.shape != (3,) or not np.all(tau_max > 0):
            raise ConfigError(f"ibvs: tau_max_frd must be 3 positive limits [N m], got {tau_max}")
    mu_star = desired_mu(sc.target, cam, sc.X3_star)
    sensor = IbvsSensors(
        sc.target, cam, lam_nom, mu_star, sc.noise, np.random.default_rng(seed),
        sc.feature_rate_hz, sc.attitude_rate_hz, sc.epsilon,
    )  # fmt: skip
    x0 = np.concatenate([np.asarray(sc.p0_ned, float), np.asarray(sc.eta0, float)])
    q0, v0 = from_thesis(x0, np.zeros(6))
    case = IbvsCase(
        uam=uam, controller=ctrl, sensor=sensor, pitch=sc.pitch, q0=np.asarray(q0, float),
        v0=np.asarray(v0, float), K_T=float(sc.K_T), mass=float(m),
        delta_v=tuple(float(x) for x in sc.delta_v),
        tau_max_frd=None if tau_max is None else tuple(tau_max.tolist()),
    )  # fmt: skip
    every = int(round(ratio))
    timing = Timing(dt=1.0 / rate, n_steps=int(round(sc.duration * rate)), out_every=every)
    return IbvsSetup(sc, case, timing, rate, mu_star, par, lam_nom)


def _result(setup: IbvsSetup, res) -> dict:
    """The arrays and scalars of a run (``sim.vision.closed_loop``'s module docstring)."""
    sc, rec = setup.scenario, res.arrays
    y, cmd, inputs = rec["y"], rec["cmd"], rec["inputs"]
    features = y[:, IBVS_MEAS_S : IBVS_MEAS_S + 3]
    out = {"q": rec["q"], "v": rec["v"]}
    sig = ibvs_signals(sc, rec, setup.mu_star)
    est = setup.case.controller.estimates(rec["xc"], IbvsMeasurement(features, None, None, None))
    n = len(rec["t"])
    out.update(
        p_ned=sig["p_ned"], eta=sig["eta"], features=features.copy(),
        features_true=sig["features_true"],
        eta_outer=y[:, IBVS_MEAS_ETA_OUTER : IBVS_MEAS_ETA_OUTER + 3].copy(),
        tau_frd=inputs[:, 1:4].copy(), footprint_ned=sig["footprint_ned"],
    )  # fmt: skip
    for name in ("e_h_hat", "v_h_hat", "D_h_hat", "e_l_hat", "v_l_hat", "D_l_hat"):
        out["est_" + name] = est[name]
    out.update(
        v_h=sig["v_h"], v_l=sig["v_l"], f_T=cmd[:, IBVS_CMD_F_T].copy(), u=inputs[:, 0].copy(),
        phi_ref=cmd[:, IBVS_CMD_PHI_REF].copy(), theta_ref=cmd[:, IBVS_CMD_THETA_REF].copy(),
        psi_ref=cmd[:, IBVS_CMD_PSI_REF].copy(), lateral_error=sig["lateral_error"],
        height_error=sig["height_error"], t=rec["t"],
    )  # fmt: skip
    par = setup.parameters
    out["D_h"], out["D_l"] = np.full(n, par["D_h"]), np.full(n, par["D_l"])
    lines = sc.target.polylines
    out.update(
        status=res.status,
        reason=res.reason,
        t_lost=res.t_end if res.status == RunStatus.TARGET_LOST else math.nan,
        t_end=res.t_end,
        b_h=par["b_h"],
        b_l=par["b_l"],
        physics_rate_hz=setup.rate_hz,
        focal_nominal_px=setup.focal_nominal_px,
        X3_star=sc.X3_star,
        wall_time_s=res.wall_time_s,
        target_lines_ned=np.stack(
            [np.column_stack([p, np.full(len(p), sc.target.z_ned)]) for p in lines]
        )
        if len({len(p) for p in lines}) == 1
        else None,
    )
    return out


def simulate_ibvs(sc: IbvsScenario, seed: int = 0, enforce_rate: bool = True, model_data=None,
                  *, uam: UAM | None = None, progress=None) -> dict:  # fmt: skip
    """Run the closed loop of one scenario on the engine (K = 1).

    Args:
        sc, seed, enforce_rate, model_data, uam: as :func:`ibvs_case`.
        progress: optional callable(fraction_done) (``sim.core.loop.run_loop``).

    Returns:
        The arrays of ``sim.vision.closed_loop``'s module docstring, and the scalars
        ``status``, ``reason``, ``t_lost``, ``t_end``, ``wall_time_s``.
    """
    return fly_ibvs(ibvs_case(sc, seed, enforce_rate, model_data, uam), progress)


def fly_ibvs(setup: IbvsSetup, progress=None) -> dict:
    """Run one vehicle that :func:`ibvs_case` built (and checked) on the engine (K = 1);
    returns what :func:`simulate_ibvs` returns."""
    res = run_ibvs_cases([setup.case], setup.timing, progress=progress)[0]
    return _result(setup, res)


def simulate_ibvs_batch(scenarios, seeds, enforce_rate: bool = True) -> list[dict]:
    """Many scenarios in one lockstep batch (one physics rate, output rate and duration).

    Raises:
        ConfigError: the scenarios do not share a time grid.
    """
    uam = UAM.load(vehicle="ibvs", arm=None)
    setups = [ibvs_case(sc, s, enforce_rate, uam=uam)
              for sc, s in zip(scenarios, seeds, strict=True)]  # fmt: skip
    grids = {(s.timing.dt, s.timing.n_steps, s.timing.out_every) for s in setups}
    if len(grids) != 1:
        raise ConfigError(f"ibvs: a batch needs one time grid, got {sorted(grids)}")
    results = run_ibvs_cases([s.case for s in setups], setups[0].timing)
    return [_result(s, r) for s, r in zip(setups, results, strict=True)]
