"""What the IBVS vehicle senses: features at 21.7 Hz, attitude at 93.9 Hz, Table 3.1 noise.

Features are held at 21.7 Hz and attitude at 93.9 Hz (zero-order hold). A line that
leaves the image is reported as data: ``FeatureSample.visible`` is False and the
loop records ``status = target_lost``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim.vision.camera import Camera
from sim.vision.features import EPSILON_LATERAL, image_lines, moment_features, virtual_lines
from sim.vision.targets import LineTarget
from uam_pin.errors import VisionError

__all__ = [
    "FEATURE_RATE_HZ",
    "ATTITUDE_RATE_HZ",
    "NoiseSpec",
    "TABLE_3_1_NOISE",
    "FeatureSample",
    "IbvsSensors",
]

#: Sampling rates of Table 3.1 [Hz].
FEATURE_RATE_HZ = 21.7
ATTITUDE_RATE_HZ = 93.9


@dataclass(frozen=True)
class NoiseSpec:
    """Gaussian measurement noise (mean, standard deviation) per signal (Table 3.1).

    Attributes:
        e_h, e_l, e_psi: (mean, std) added to s_h, s_l, s_psi [-, -, rad].
        phi, theta: (mean, std) added to the sampled roll and pitch [rad].
    """

    e_h: tuple[float, float] = (0.0, 0.0)
    e_l: tuple[float, float] = (0.0, 0.0)
    e_psi: tuple[float, float] = (0.0, 0.0)
    phi: tuple[float, float] = (0.0, 0.0)
    theta: tuple[float, float] = (0.0, 0.0)


#: Table 3.1, outer-loop measurement noise of the ANCLQ 2.0 platform.
TABLE_3_1_NOISE = NoiseSpec(
    e_h=(7.85e-4, 0.0051),
    e_l=(-0.0498, 0.1785),
    e_psi=(7.14e-4, 6.62e-4),
    phi=(-0.0026, 2.62e-4),
    theta=(0.0159, 1.83e-4),
)


@dataclass(frozen=True)
class FeatureSample:
    """One camera frame: measured features and whether every line was in view.

    Attributes:
        s: (3,) [s_psi, s_h, s_l] with noise (NaN when not visible).
        visible: every line is in the image.
        t: sample time [s].
    """

    s: np.ndarray
    visible: bool
    t: float


class IbvsSensors:
    """Camera + attitude sensing with zero-order hold and Table 3.1 noise.

    Args:
        target: the line target.
        camera: the real camera (true focal length, field of view).
        focal_nominal_px: the focal length the onboard vision uses in eq. 2.24.
        mu_star: mu at the desired configuration [px^2] (``desired_mu``).
        noise: NoiseSpec (``TABLE_3_1_NOISE`` or zero).
        rng: seeded ``numpy.random.Generator``.
        feature_rate_hz, attitude_rate_hz: sampling rates (Table 3.1).
        epsilon: lateral scale.
    """

    def __init__(
        self,
        target: LineTarget,
        camera: Camera,
        focal_nominal_px: float,
        mu_star: float,
        noise: NoiseSpec,
        rng: np.random.Generator,
        feature_rate_hz: float = FEATURE_RATE_HZ,
        attitude_rate_hz: float = ATTITUDE_RATE_HZ,
        epsilon: float = EPSILON_LATERAL,
    ):
        if not (math.isfinite(focal_nominal_px) and focal_nominal_px > 0.0):
            raise VisionError(
                f"nominal focal length must be a finite value > 0 px, got {focal_nominal_px!r}"
            )
        for name, rate in (("feature", feature_rate_hz), ("attitude", attitude_rate_hz)):
            if not (math.isfinite(rate) and rate > 0.0):
                raise VisionError(f"{name} rate must be > 0 Hz, got {rate!r}")
        self.target = target
        self.camera = camera
        self.focal_nominal_px = float(focal_nominal_px)
        self.mu_star = float(mu_star)
        self.noise = noise
        self.rng = rng
        self.T_feat = 1.0 / feature_rate_hz
        self.T_att = 1.0 / attitude_rate_hz
        self.epsilon = epsilon
        self._next_feat = 0.0
        self._next_att = 0.0
        self.eta_held = np.zeros(3)
        self.feat_held: FeatureSample | None = None

    @property
    def next_sample_time(self) -> float:
        """The time [s] from which ``update`` takes a new sample (-inf before the first
        frame): an update before it returns the held values and changes nothing."""
        if self.feat_held is None:
            return -math.inf
        return min(self._next_att, self._next_feat)

    def _gauss(self, spec: tuple[float, float]) -> float:
        mean, std = spec
        return mean + (std * float(self.rng.standard_normal()) if std > 0.0 else 0.0)

    def update(
        self, t: float, p_ned: np.ndarray, R_ned_frd: np.ndarray, eta: np.ndarray
    ) -> tuple[np.ndarray, FeatureSample, bool]:
        """Sample what is due at time t; return (held attitude, held features, new frame).

        The attitude sample (93.9 Hz) is taken first; a camera frame (21.7 Hz) uses the
        latest attitude sample in the virtual-camera transform (eq. 2.24).
        """
        eps_t = 1e-9
        if t + eps_t >= self._next_att:
            n = self.noise
            self.eta_held = np.array(
                [eta[0] + self._gauss(n.phi), eta[1] + self._gauss(n.theta), eta[2]]
            )
            while self._next_att <= t + eps_t:
                self._next_att += self.T_att
        new = False
        if self.feat_held is None or t + eps_t >= self._next_feat:
            alpha, rho, vis, _ = image_lines(self.target, self.camera, p_ned, R_ned_frd)
            if np.all(vis):
                av, rv = virtual_lines(
                    alpha, rho, self.eta_held[0], self.eta_held[1], self.focal_nominal_px
                )
                s = moment_features(av, rv, self.mu_star, self.epsilon)
                n = self.noise
                s = s + np.array([self._gauss(n.e_psi), self._gauss(n.e_h), self._gauss(n.e_l)])
                self.feat_held = FeatureSample(s, True, t)
            else:
                self.feat_held = FeatureSample(np.full(3, np.nan), False, t)
            while self._next_feat <= t + eps_t:
                self._next_feat += self.T_feat
            new = True
        return self.eta_held, self.feat_held, new
