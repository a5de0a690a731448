"""The IBVS line-following closed loop of Ch. 3 on the Pinocchio model of the IBVS vehicle.

Plant: ``UAM.load(vehicle="ibvs", arm=None)`` (Table 3.2: 2.3 kg, J = diag(0.03,
0.03, 0.05)), forward dynamics ``pin.aba`` and RK4 on the manifold
(``sim.core.integrators.rk4_step_aug``) with the controller state in the same RK4.
Inputs on the body: thrust ``u = K_T f_T`` along +z FLU (= -b3 FRD), torque
``T_FLIP tau_frd``, and the disturbance of eq. 2.22a: ``delta`` is defined in the
virtual-camera frame, so the world force ``m R_z(psi) delta`` turns with the yaw.

Sensing (``sim.vision.sensors``): features at 21.7 Hz and the outer-loop attitude at
93.9 Hz, zero-order hold, Table 3.1 noise; the onboard virtual-camera transform
uses the nominal focal length ``(1 + focal_error) lambda``. The inner PID loop reads
the attitude and Euler rates at every RK4 stage (the autopilot's fast IMU loop).

Physics rate: the PID gains of Table 3.3 put inner-loop poles at -400 (roll),
-1107 (pitch) and -997 (yaw) rad/s (``controllers.ibvs.inner_loop_poles``). The
default 4 kHz gives |lambda| dt <= 0.28 (RK4 error per step < 1e-4 on those
modes); 1 kHz (|lambda| dt = 1.1) is inside RK4's stability region but does not
resolve them. ``check_physics_rate`` raises the rate when asked for less.

``simulate_ibvs`` returns a dict of arrays sampled at ``output_rate_hz``:

- ``t`` (N,); ``q`` (N,7); ``v`` (N,6); ``p_ned``, ``eta`` (N,3);
- ``features`` (N,3) measured [s_psi, s_h, s_l] (held, noisy); ``features_true`` (N,3)
  noise-free (true focal length and attitude); ``eta_outer`` (N,3) sampled attitude;
- ``est_e_h_hat, est_v_h_hat, est_D_h_hat, est_e_l_hat, est_v_l_hat, est_D_l_hat`` (N,);
- ``v_h, v_l`` (N,) true scaled velocities (below eqs. 3.3, 3.7); ``D_h, D_l`` (N,) true;
- ``f_T, u`` (N,); ``tau_frd`` (N,3) applied torque; ``phi_ref, theta_ref, psi_ref`` (N,);
- ``footprint_ned`` (N,4,3) where the image corners' rays meet the target plane (replay);
- ``lateral_error, height_error`` (N,) [m] w.r.t. the centre line and X3*;
- ``target_lines_ned`` (N_lines, M, 3); scalars ``status`` (a ``RunStatus``: completed,
  target_lost, diverged or interrupted), ``t_lost`` (NaN unless lost), ``b_h, b_l,
  physics_rate_hz``.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from controllers.ibvs import (
    IbvsController,
    IbvsGainWarning,
    IbvsMeasurement,
    IbvsReference,
    gain_condition_violations,
    inner_loop_poles,
)
from sim.core.integrators import rk4_step_aug
from sim.core.interrupt import STOP
from sim.core.status import RunStatus
from sim.vision.camera import Camera, camera_footprint
from sim.vision.features import (
    EPSILON_LATERAL,
    desired_mu,
    moment_features,
    true_features,
    virtual_lines_exact,
)
from sim.vision.sensors import (
    ATTITUDE_RATE_HZ,
    FEATURE_RATE_HZ,
    TABLE_3_1_NOISE,
    IbvsSensors,
    NoiseSpec,
)
from sim.vision.targets import LineTarget
from uam_pin import UAM
from uam_pin.errors import ConfigError, VisionError
from uam_pin.frames import T_FLIP, from_thesis
from uam_pin.model import GRAVITY
from uam_pin.rotations import euler_zyx

__all__ = [
    "recording_size",
    "PitchProfile",
    "IbvsScenario",
    "true_parameters",
    "check_physics_rate",
    "ibvs_model",
    "simulate_ibvs",
]


@dataclass(frozen=True)
class PitchProfile:
    """Piecewise-constant user pitch reference theta*(t): ``segments`` of (t0, t1, theta [rad])."""

    segments: tuple = ()

    def __call__(self, t: float) -> float:
        for t0, t1, th in self.segments:
            if t0 <= t < t1:
                return float(th)
        return 0.0


@dataclass(frozen=True)
class IbvsScenario:
    """Everything one IBVS run needs (Sec. 3.3 defaults).

    Attributes:
        name: scenario name.
        target: the line target.
        p0_ned: (3,) initial position [m]; eta0: (3,) initial attitude [rad].
        K_T: thrust constant [N] (u = K_T f_T). X3_star: desired depth [m].
        delta_v: (3,) disturbance in the virtual-camera frame [m/s^2] (eq. 2.22a).
        focal_px: true focal length [px]; focal_error: nominal = (1 + focal_error) true.
        feature_rate_hz, attitude_rate_hz: sensing rates (Table 3.1: 21.7, 93.9 Hz).
        tau_max_frd: optional (3,) per-axis torque limits [N m] (None: unlimited, as the
            thesis's rigid-body simulation; the Table 3.3 PID asks for up to 237 N m of roll
            torque at t = 0, the rotors of Table 4.1 give about 3.3 N m).
        noise: measurement noise; gains: overrides of Table 3.3.
        pitch: user pitch reference profile.
        duration: [s]; physics_rate_hz, output_rate_hz: [Hz].
        D_h_hat0, D_l_hat0: initial disturbance estimates (Sec. 3.3).
        require_parallel: reject non-parallel targets (``ibvs-line``).
        epsilon: lateral feature scale.
    """

    name: str
    target: LineTarget
    p0_ned: tuple = (-0.3, 0.0, -5.0)
    eta0: tuple = (0.0, 0.0, 0.0)
    K_T: float = 37.6
    X3_star: float = 6.0
    delta_v: tuple = (0.0, -1.0, -1.0)
    focal_px: float = 415.0
    focal_error: float = 0.2
    noise: NoiseSpec = TABLE_3_1_NOISE
    gains: dict | None = None
    pitch: Callable[[float], float] = field(default_factory=PitchProfile)
    duration: float = 20.0
    physics_rate_hz: float = 4000.0
    output_rate_hz: float = 200.0
    D_h_hat0: float = 0.731
    D_l_hat0: float = 0.171
    require_parallel: bool = True
    epsilon: float = EPSILON_LATERAL
    feature_rate_hz: float = FEATURE_RATE_HZ
    attitude_rate_hz: float = ATTITUDE_RATE_HZ
    tau_max_frd: tuple | None = None


def true_parameters(sc: IbvsScenario, m: float = 2.3) -> dict[str, float]:
    """D_h, b_h (below eq. 3.3) and D_l, b_l (below eq. 3.7, with epsilon) of a scenario.

    ``b_h = K_T / (m X3*)``, ``D_h = m (g + delta_3) / K_T``,
    ``b_l = epsilon lambda K_T D_h / (m X3*)``, ``D_l = -m delta_2 / (K_T D_h)``.
    """
    d = sc.delta_v
    b_h = sc.K_T / (m * sc.X3_star)
    D_h = m * (GRAVITY + d[2]) / sc.K_T
    b_l = sc.epsilon * sc.focal_px * sc.K_T * D_h / (m * sc.X3_star)
    D_l = -m * d[1] / (sc.K_T * D_h)
    return {"b_h": b_h, "D_h": D_h, "b_l": b_l, "D_l": D_l}


def check_physics_rate(
    rate_hz: float, gains: dict, J_diag, max_lambda_dt: float = 0.3
) -> tuple[float, float]:
    """Raise ``rate_hz`` until every inner-loop pole has |lambda| dt <= max_lambda_dt.

    Returns (rate to use [Hz], max |lambda| [rad/s]). Rates are rounded up to 1 kHz.
    """
    poles = inner_loop_poles(gains, J_diag)
    lam = max(float(np.max(np.abs(p))) for p in poles.values())
    need = lam / max_lambda_dt
    if rate_hz >= need:
        return float(rate_hz), lam
    return float(1000.0 * math.ceil(need / 1000.0)), lam


def ibvs_model(uam: UAM | None = None) -> tuple:
    """(pin.Model, mass [kg], J (3, 3) [kg m^2]) of the bare IBVS vehicle (Table 3.2).

    Args:
        uam: the loaded ``UAM.load(vehicle="ibvs", arm=None)``; None loads it.
    """
    if uam is None:
        uam = UAM.load(vehicle="ibvs", arm=None)
    return uam.model, float(uam.total_mass), np.array(uam.vehicle_inertia(np.zeros(0))[1])


def _state(q: np.ndarray, v: np.ndarray):
    """(R_world_flu as nested tuples, eta (phi, theta, psi), eta_dot) of a free flyer.

    eta is ZYX of R_ned_frd = T R_world_flu T (eq. 2.2), eta_dot = W^-1 omega_frd (eq. 2.4).
    Scalar math: this runs at every RK4 stage.
    """
    x, y, z, w = float(q[3]), float(q[4]), float(q[5]), float(q[6])
    Rw = (
        (1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)),
        (2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)),
        (2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)),
    )
    # R_ned_frd = T Rw T, T = diag(1, -1, -1)
    r20, r21, r22 = -Rw[2][0], Rw[2][1], Rw[2][2]
    phi, theta, psi = euler_zyx(Rw[0][0], -Rw[1][0], r20, r21, r22)
    w1, w2, w3 = float(v[3]), -float(v[4]), -float(v[5])  # omega_frd = T omega_flu
    sf, cf = math.sin(phi), math.cos(phi)
    tt, ct = math.tan(theta), math.cos(theta)
    eta_dot = (w1 + sf * tt * w2 + cf * tt * w3, cf * w2 - sf * w3, (sf * w2 + cf * w3) / ct)
    return Rw, (phi, theta, psi), eta_dot


def _polyline_signed_distance(poly: np.ndarray, p: np.ndarray) -> float:
    """Signed distance of p (2,) to the nearest segment of poly (left of travel < 0)."""
    best = (math.inf, 0.0)
    for i in range(poly.shape[0] - 1):
        a, b = poly[i], poly[i + 1]
        d = b - a
        L2 = float(d @ d)
        s = min(1.0, max(0.0, float((p - a) @ d) / L2))
        r = p - (a + s * d)
        dist = math.hypot(r[0], r[1])
        if dist < best[0]:
            sign = 1.0 if (d[0] * r[1] - d[1] * r[0]) >= 0.0 else -1.0
            best = (dist, sign * dist)
    return best[1]


#: What the loop records at ``output_rate_hz``: (name, columns) and the scalars.
_RECORDED_VECTORS = (("q", 7), ("v", 6), ("p_ned", 3), ("eta", 3), ("features", 3),
                     ("features_true", 3), ("eta_outer", 3), ("tau_frd", 3),
                     ("footprint_ned", 12))  # fmt: skip
_RECORDED_SCALARS = ("est_e_h_hat", "est_v_h_hat", "est_D_h_hat", "est_e_l_hat",
                     "est_v_l_hat", "est_D_l_hat", "v_h", "v_l", "f_T", "u", "phi_ref",
                     "theta_ref", "psi_ref", "lateral_error", "height_error", "t")  # fmt: skip


def recording_size(sc: IbvsScenario) -> tuple[int, int]:
    """(samples, bytes) that :func:`simulate_ibvs` preallocates for scenario ``sc``."""
    n_out = int(round(sc.duration * sc.output_rate_hz)) + 1
    floats = sum(n for _, n in _RECORDED_VECTORS) + len(_RECORDED_SCALARS)
    return n_out, 8 * floats * n_out


def simulate_ibvs(
    sc: IbvsScenario, seed: int = 0, enforce_rate: bool = True, model_data=None
) -> dict:
    """Run the closed loop of one scenario; see the module docstring for the result keys.

    Args:
        sc: the scenario (``sim.scenarios.ibvs.make_scenario``).
        seed: seed of the noise Generator.
        enforce_rate: raise the physics rate to resolve the inner-loop poles
            (``check_physics_rate``); False keeps ``sc.physics_rate_hz`` as given.
        model_data: optional (pin.Model, mass, J (3,3)) to reuse a loaded model
            (``ibvs_model``).

    Raises:
        VisionError: fewer than two lines, non-parallel lines for ``ibvs-line``,
            focal length <= 0.
        ConfigError: bad rates or gains.
    """
    if sc.require_parallel:
        sc.target.require_parallel(sc.name)
    cam = Camera(focal_px=sc.focal_px)
    lam_nom = (1.0 + sc.focal_error) * sc.focal_px
    if not (math.isfinite(lam_nom) and lam_nom > 0):
        raise VisionError(
            f"nominal focal length (1 + focal_error) * focal_px = {lam_nom!r} must be > 0 px"
        )
    for k in ("duration", "physics_rate_hz", "output_rate_hz", "K_T", "X3_star"):
        val = getattr(sc, k)
        if not (math.isfinite(val) and val > 0):
            raise ConfigError(f"ibvs: {k} must be > 0, got {val!r}")
    model, m, J = model_data if model_data is not None else ibvs_model()
    data = model.createData()
    ctrl = IbvsController(m, J, sc.gains, D_h_hat0=sc.D_h_hat0, D_l_hat0=sc.D_l_hat0)
    rate = float(sc.physics_rate_hz)
    lam_max = check_physics_rate(rate, ctrl.gains, np.diag(J))[1]
    if enforce_rate:
        new_rate = check_physics_rate(rate, ctrl.gains, np.diag(J))[0]
        if new_rate > rate:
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
    every = int(round(ratio))
    dt = 1.0 / rate
    par = true_parameters(sc, m)
    for msg in gain_condition_violations(ctrl.gains, par["b_h"], par["b_l"]):
        warnings.warn(f"ibvs gains violate Theorem 3.2.1: {msg}", IbvsGainWarning, stacklevel=2)

    mu_star = desired_mu(sc.target, cam, sc.X3_star)
    rng = np.random.default_rng(seed)
    sensors = IbvsSensors(
        sc.target, cam, lam_nom, mu_star, sc.noise, rng,
        sc.feature_rate_hz, sc.attitude_rate_hz, sc.epsilon,
    )  # fmt: skip

    x0 = np.concatenate([np.asarray(sc.p0_ned, float), np.asarray(sc.eta0, float)])
    q, v = from_thesis(x0, np.zeros(6))
    n_steps = int(round(sc.duration * rate))
    n_out = n_steps // every + 1
    centre = sc.target.centre_polyline()
    z_t = sc.target.z_ned
    dv = tuple(float(x) for x in sc.delta_v)
    K_T, X3s, eps, lam = sc.K_T, sc.X3_star, sc.epsilon, sc.focal_px
    straight = sc.target.is_parallel_straight()
    tau_max = None
    if sc.tau_max_frd is not None:
        tau_max = np.asarray(sc.tau_max_frd, dtype=float)
        if tau_max.shape != (3,) or not np.all(tau_max > 0):
            raise ConfigError(f"ibvs: tau_max_frd must be 3 positive limits [N m], got {tau_max}")

    rec = {k: np.full((n_out, n), np.nan) for k, n in _RECORDED_VECTORS}
    for k in _RECORDED_SCALARS:
        rec[k] = np.full(n_out, np.nan)

    status, t_lost = RunStatus.COMPLETED, math.nan
    Rw, eta, eta_dot = _state(q, v)
    p_ned = T_FLIP @ q[0:3]
    R_ned = T_FLIP @ np.array(Rw) @ T_FLIP
    eta_held, feat, _ = sensors.update(0.0, p_ned, R_ned, np.array(eta))
    if not feat.visible:
        raise VisionError(f"ibvs: a target line is outside the image at the initial pose {x0}")
    xc = ctrl.x0(IbvsMeasurement(feat.s, eta_held, np.array(eta), np.array(eta_dot)))
    i_out = 0
    for k in range(n_steps + 1):
        t = k * dt
        Rw, eta, eta_dot = _state(q, v)
        p_ned = T_FLIP @ q[0:3]
        R_ned = T_FLIP @ np.array(Rw) @ T_FLIP
        eta_held, feat, _ = sensors.update(t, p_ned, R_ned, np.array(eta))
        if not feat.visible:
            status, t_lost = RunStatus.TARGET_LOST, t
            break
        r = IbvsReference(sc.pitch(t))
        s_meas = feat.s
        if k % every == 0:
            y = IbvsMeasurement(s_meas, eta_held, np.array(eta), np.array(eta_dot))
            _, cmd = ctrl.evaluate(t, xc, y, r)
            est = ctrl.estimates(xc, y)
            if straight:  # closed form in V (equal to the exact image pipeline, tested)
                av, rv = virtual_lines_exact(sc.target, lam, p_ned, eta[2])
                s_true = moment_features(av, rv, mu_star, eps)
            else:
                s_true, _ = true_features(sc.target, cam, p_ned, R_ned, mu_star, eps)
            psi = eta[2]
            cz, sz = math.cos(psi), math.sin(psi)
            v_ned = R_ned @ (T_FLIP @ v[0:3])
            v_v = (cz * v_ned[0] + sz * v_ned[1], -sz * v_ned[0] + cz * v_ned[1], v_ned[2])
            e_psi_t = s_true[0]
            rec["t"][i_out] = t
            rec["q"][i_out], rec["v"][i_out] = q, v
            rec["p_ned"][i_out], rec["eta"][i_out] = p_ned, eta
            rec["features"][i_out], rec["features_true"][i_out] = s_meas, s_true
            tau_rec = cmd.tau_frd if tau_max is None else np.clip(cmd.tau_frd, -tau_max, tau_max)
            rec["eta_outer"][i_out], rec["tau_frd"][i_out] = eta_held, tau_rec
            rec["footprint_ned"][i_out] = camera_footprint(cam, p_ned, R_ned, z_t).ravel()
            for name in ("e_h_hat", "v_h_hat", "D_h_hat", "e_l_hat", "v_l_hat", "D_l_hat"):
                rec["est_" + name][i_out] = est[name]
            rec["v_h"][i_out] = v_v[2] / X3s
            rec["v_l"][i_out] = (
                eps * lam / X3s * (v_v[0] * math.sin(e_psi_t) + v_v[1] * math.cos(e_psi_t))
            )
            rec["f_T"][i_out], rec["u"][i_out] = cmd.f_T, K_T * cmd.f_T
            rec["phi_ref"][i_out], rec["theta_ref"][i_out] = cmd.phi_ref, cmd.theta_ref
            rec["psi_ref"][i_out] = cmd.psi_ref
            rec["lateral_error"][i_out] = _polyline_signed_distance(centre, p_ned[0:2])
            rec["height_error"][i_out] = (z_t - p_ned[2]) - X3s
            i_out += 1
        if k == n_steps:
            break
        if STOP.signum:  # SIGINT / SIGTERM (sim.app.signals): end between two steps
            status = RunStatus.INTERRUPTED
            break
        eta_o = eta_held

        def deriv(qs, vs, zs, sdt, s_meas=s_meas, eta_o=eta_o, r=r, t=t):
            Rws, eta_s, etad_s = _state(qs, vs)
            ys = IbvsMeasurement(s_meas, eta_o, eta_s, etad_s)
            zdot, cmd = ctrl.evaluate(t + sdt, zs, ys, r)
            cz, sz = math.cos(eta_s[2]), math.sin(eta_s[2])
            # world (NWU) force m T R_z(psi) delta^v, expressed in the body (FLU): Rw^T f_w
            f0 = m * (cz * dv[0] - sz * dv[1])
            f1 = -m * (sz * dv[0] + cz * dv[1])
            f2 = -m * dv[2]
            r0, r1, r2 = Rws
            tau = cmd.tau_frd if tau_max is None else np.clip(cmd.tau_frd, -tau_max, tau_max)
            gen = np.array(
                [
                    r0[0] * f0 + r1[0] * f1 + r2[0] * f2,
                    r0[1] * f0 + r1[1] * f1 + r2[1] * f2,
                    r0[2] * f0 + r1[2] * f1 + r2[2] * f2 + K_T * cmd.f_T,
                    tau[0],
                    -tau[1],
                    -tau[2],
                ]
            )
            return pin.aba(model, data, qs, vs, gen), zdot

        q, v, xc = rk4_step_aug(model, q, v, xc, dt, deriv)
        if not (math.isfinite(float(q.sum() + v.sum())) and abs(q[2]) < 1e4):
            status = RunStatus.DIVERGED
            break

    out = {k: a[:i_out] for k, a in rec.items()}
    out["footprint_ned"] = out["footprint_ned"].reshape(-1, 4, 3)
    par_arr = {k: np.full(i_out, val) for k, val in par.items() if k in ("D_h", "D_l")}
    out.update(par_arr)
    out.update(
        status=status,
        t_lost=t_lost,
        b_h=par["b_h"],
        b_l=par["b_l"],
        physics_rate_hz=rate,
        focal_nominal_px=lam_nom,
        X3_star=X3s,
        target_lines_ned=np.stack(
            [np.column_stack([p, np.full(len(p), z_t)]) for p in sc.target.polylines]
        )
        if len({len(p) for p in sc.target.polylines}) == 1
        else None,
    )
    return out


