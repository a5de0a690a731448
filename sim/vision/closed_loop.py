"""The IBVS line-following closed loop of Ch. 3: its scenario, checks and signals.

The loop itself is the engine's (``sim.core.loop.run_loop``): the IBVS vehicle of
Table 3.2 on the multibody plant with its camera as a sensor (``sim.plants.ibvs``),
built from an :class:`IbvsScenario` and run by ``sim.scenarios.ibvs_build.simulate_ibvs``.
This module holds what a scenario is and what a run's signals are:

- :class:`IbvsScenario` (Sec. 3.3 defaults), :class:`PitchProfile` (the user's pitch
  reference theta*(t), a compiled row kernel like the references of
  ``sim.references``), :func:`true_parameters` (D_h, b_h, D_l, b_l), the physics-rate
  rule :func:`check_physics_rate` and the model :func:`ibvs_model`;
- :func:`ibvs_signals`: from the recorded q, v and measurement rows of a run, the
  noise-free features, the camera footprint, the true scaled velocities and the
  lateral and height errors (NumPy at the output rate, after the run).

Plant: ``UAM.load(vehicle="ibvs", arm=None)`` (Table 3.2: 2.3 kg, J = diag(0.03,
0.03, 0.05)). Inputs on the body: thrust ``u = K_T f_T`` along +z FLU (= -b3 FRD),
torque ``T_FLIP tau_frd``, and the disturbance of eq. 2.22a: ``delta`` is defined in
the virtual-camera frame, so the world force ``m R_z(psi) delta`` turns with the yaw.

Sensing (``sim.vision.sensors``): features at 21.7 Hz and the outer-loop attitude at
93.9 Hz, zero-order hold, Table 3.1 noise; the onboard virtual-camera transform
uses the nominal focal length ``(1 + focal_error) lambda``. The inner PID loop reads
the attitude and Euler rates at every RK4 stage (the autopilot's fast IMU loop).

Physics rate: the PID gains of Table 3.3 put inner-loop poles at -400 (roll),
-1107 (pitch) and -997 (yaw) rad/s (``controllers.ibvs.inner_loop_poles``). The
default 4 kHz gives |lambda| dt <= 0.28 (RK4 error per step < 1e-4 on those
modes); 1 kHz (|lambda| dt = 1.1) is inside RK4's stability region but does not
resolve them. ``check_physics_rate`` raises the rate when asked for less.

A run (``simulate_ibvs``) gives a dict of arrays sampled at ``output_rate_hz``:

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
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from controllers.ibvs import inner_loop_poles
from sim.vision.camera import Camera, camera_footprint
from sim.vision.features import EPSILON_LATERAL, moment_features, true_features, virtual_lines_exact
from sim.vision.sensors import ATTITUDE_RATE_HZ, FEATURE_RATE_HZ, TABLE_3_1_NOISE, NoiseSpec
from sim.vision.targets import LineTarget
from uam_pin import UAM
from uam_pin.frames import state_rows_from_pin
from uam_pin.jit import njit
from uam_pin.model import GRAVITY
from uam_pin.types import STATE_ETA, STATE_P, STATE_R, STATE_SIZE, STATE_V

__all__ = [
    "recording_size",
    "PitchProfile",
    "IbvsScenario",
    "true_parameters",
    "check_physics_rate",
    "ibvs_model",
    "ibvs_signals",
    "polyline_signed_distance",
    "pitch_at",
    "pitch_rows",
]


@njit(cache=True)
def pitch_at(t, prm):
    """theta*(t) [rad] of a pitch row ``[n, (t0, t1, theta) * n]``: theta on [t0, t1), the
    first segment that holds t; 0 elsewhere."""
    for i in range(int(prm[0])):
        o = 1 + 3 * i
        if prm[o] <= t < prm[o + 1]:
            return prm[o + 2]
    return 0.0


@njit(cache=True)
def pitch_rows(t, P, REF, active):
    """:func:`pitch_at` for every active vehicle into REF[k, 0] (``IBVS_REF_THETA``)."""
    for k in range(P.shape[0]):
        if active[k]:
            REF[k, 0] = pitch_at(t, P[k])


@dataclass(frozen=True)
class PitchProfile:
    """Piecewise-constant user pitch reference theta*(t): ``segments`` of (t0, t1, theta [rad]).

    Written once, as the compiled :func:`pitch_at` on its row (``params()``); the engine
    fills a batch's reference rows with :func:`pitch_rows` (``batch_kernel()``).
    """

    segments: tuple = ()

    @cached_property
    def _row(self) -> np.ndarray:
        row = np.zeros(1 + 3 * len(self.segments))
        row[0] = len(self.segments)
        for i, (t0, t1, th) in enumerate(self.segments):
            row[1 + 3 * i : 4 + 3 * i] = float(t0), float(t1), float(th)
        row.flags.writeable = False
        return row

    def params(self) -> np.ndarray:
        return self._row

    def batch_kernel(self):
        return pitch_rows

    def __call__(self, t: float) -> float:
        return float(pitch_at(float(t), self._row))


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


def polyline_signed_distance(poly: np.ndarray, p: np.ndarray) -> float:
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


#: What a run returns at ``output_rate_hz`` (the module docstring): (name, columns) and
#: the scalars per sample.
_RESULT_VECTORS = (("q", 7), ("v", 6), ("p_ned", 3), ("eta", 3), ("features", 3),
                   ("features_true", 3), ("eta_outer", 3), ("tau_frd", 3),
                   ("footprint_ned", 12))  # fmt: skip
_RESULT_SCALARS = ("est_e_h_hat", "est_v_h_hat", "est_D_h_hat", "est_e_l_hat",
                   "est_v_l_hat", "est_D_l_hat", "v_h", "v_l", "f_T", "u", "phi_ref",
                   "theta_ref", "psi_ref", "lateral_error", "height_error", "t", "D_h",
                   "D_l")  # fmt: skip


def recording_size(sc: IbvsScenario) -> tuple[int, int]:
    """(samples, bytes) a run of scenario ``sc`` holds at once, about: its result arrays
    and, while they are made, the engine's recording of the same samples (counted as
    large again)."""
    n_out = int(round(sc.duration * sc.output_rate_hz)) + 1
    floats = sum(n for _, n in _RESULT_VECTORS) + len(_RESULT_SCALARS)
    return n_out, 2 * 8 * floats * n_out


def ibvs_signals(sc: IbvsScenario, arrays: dict, mu_star: float) -> dict[str, np.ndarray]:
    """The signals of a run from its recorded rows (``sim.plants.ibvs``): q (N, 7), v (N, 6)
    and the measured features (N, 3) ``features``.

    Returns ``p_ned``, ``v_ned``, ``eta`` (N, 3), ``features_true`` (N, 3) (the closed
    form of ``virtual_lines_exact`` for a straight parallel target, the true image
    otherwise), ``footprint_ned`` (N, 4, 3), ``v_h``, ``v_l``, ``lateral_error`` and
    ``height_error`` (N,), as the module docstring.
    """
    q, v = np.ascontiguousarray(arrays["q"]), np.ascontiguousarray(arrays["v"])
    n = q.shape[0]
    Y = np.zeros((n, STATE_SIZE))
    state_rows_from_pin(q, v, Y, np.ones(n, dtype=np.bool_))
    p_ned, v_ned = Y[:, STATE_P : STATE_P + 3], Y[:, STATE_V : STATE_V + 3]
    R, eta = Y[:, STATE_R : STATE_R + 9].reshape(n, 3, 3), Y[:, STATE_ETA : STATE_ETA + 3]
    cam = Camera(focal_px=sc.focal_px)
    lam, eps, X3s, z_t = sc.focal_px, sc.epsilon, sc.X3_star, sc.target.z_ned
    straight = sc.target.is_parallel_straight()
    centre = sc.target.centre_polyline()
    s_true, foot = np.full((n, 3), np.nan), np.zeros((n, 4, 3))
    lateral = np.zeros(n)
    for i in range(n):
        if straight:  # closed form in V (equal to the exact image pipeline, tested)
            av, rv = virtual_lines_exact(sc.target, lam, p_ned[i], eta[i, 2])
            s_true[i] = moment_features(av, rv, mu_star, eps)
        else:
            s_true[i] = true_features(sc.target, cam, p_ned[i], R[i], mu_star, eps)[0]
        foot[i] = camera_footprint(cam, p_ned[i], R[i], z_t)
        lateral[i] = polyline_signed_distance(centre, p_ned[i, 0:2])
    cz, sz = np.cos(eta[:, 2]), np.sin(eta[:, 2])
    vv0 = cz * v_ned[:, 0] + sz * v_ned[:, 1]  # R_z(psi)^T v_ned
    vv1 = -sz * v_ned[:, 0] + cz * v_ned[:, 1]
    e_psi = s_true[:, 0]
    return {
        "p_ned": p_ned.copy(),
        "v_ned": v_ned.copy(),
        "eta": eta.copy(),
        "features_true": s_true,
        "footprint_ned": foot,
        "v_h": v_ned[:, 2] / X3s,
        "v_l": eps * lam / X3s * (vv0 * np.sin(e_psi) + vv1 * np.cos(e_psi)),
        "lateral_error": lateral,
        "height_error": (z_t - p_ned[:, 2]) - X3s,
    }
