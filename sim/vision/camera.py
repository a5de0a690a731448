"""The downward camera of Sec. 2.2.2 (pinhole, eq. 2.8) and where its image lies on the ground.

Geometry (thesis convention, NED world / FRD body): the camera's optical centre is
the vehicle's centre and its frame is the body frame B. Image axis Y1 along b1
(forward, 640 px wide), Y2 along b2 (right, 480 px), optical axis along b3 (down).
Image coordinates ``y`` are measured from the image centre O_I in pixels; the image
centre of Table 3.2, [320, 240], only sets the bounds ``|y1| <= 320``,
``|y2| <= 240`` of the field of view.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uam_pin.errors import VisionError

__all__ = ["Camera", "camera_footprint"]


@dataclass(frozen=True)
class Camera:
    """Pinhole camera of eq. 2.8, parameters of Table 3.2.

    Attributes:
        focal_px: focal length lambda [px] (> 0).
        image_size: (width along Y1, height along Y2) [px].
        centre_px: image centre (y10, y20) [px]; sets the field-of-view bounds.
    """

    focal_px: float = 415.0
    image_size: tuple[float, float] = (640.0, 480.0)
    centre_px: tuple[float, float] = (320.0, 240.0)

    def __post_init__(self):
        f = float(self.focal_px)
        if not math.isfinite(f) or f <= 0.0:
            raise VisionError(
                f"camera focal length must be a finite value > 0 px, got {self.focal_px!r}"
            )
        w, h = (float(x) for x in self.image_size)
        cx, cy = (float(x) for x in self.centre_px)
        if not (w > 0 and h > 0 and 0 < cx < w and 0 < cy < h):
            raise VisionError(
                f"camera image size {self.image_size} must be positive and contain the "
                f"image centre {self.centre_px}"
            )

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(y1_min, y1_max, y2_min, y2_max) of the image, relative to the centre [px]."""
        w, h = self.image_size
        cx, cy = self.centre_px
        return (-cx, w - cx, -cy, h - cy)

    def project(self, X_frd: np.ndarray) -> np.ndarray:
        """eq. 2.8: image point(s) y = lambda (X1/X3, X2/X3) [px] of body point(s) (..., 3)."""
        X = np.asarray(X_frd, dtype=float)
        return self.focal_px * X[..., 0:2] / X[..., 2:3]


def camera_footprint(
    camera: Camera, p_ned: np.ndarray, R_ned_frd: np.ndarray, z_ned: float = 0.0
) -> np.ndarray:
    """Where the four image corners' rays meet the plane n3 = z_ned, (4, 3) NED [m].

    Corners in the order (y1_min, y2_min), (y1_max, y2_min), (y1_max, y2_max),
    (y1_min, y2_max). A ray that does not go down to the plane gives a NaN row.
    """
    x0, x1, y0, y1 = camera.bounds
    out = np.full((4, 3), np.nan)
    R = np.asarray(R_ned_frd, dtype=float)
    p = np.asarray(p_ned, dtype=float)
    for i, (a, b) in enumerate(((x0, y0), (x1, y0), (x1, y1), (x0, y1))):
        d = R @ np.array([a / camera.focal_px, b / camera.focal_px, 1.0])  # ray in NED
        depth = z_ned - p[2]
        if d[2] > 1e-9 and depth > 0:
            out[i] = p + (depth / d[2]) * d
    return out
