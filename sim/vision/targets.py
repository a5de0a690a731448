"""Line targets of Ch. 3: N >= 2 polylines on a horizontal plane (straight lines: 2 vertices).

A target lies on the plane ``n3 = z_ned`` (default the ground, z_ned = 0), NED [m].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from uam_pin.errors import VisionError

__all__ = ["LineTarget", "parallel_lines", "piecewise_linear_lines"]


@dataclass(frozen=True)
class LineTarget:
    """N >= 2 polylines on the horizontal plane n3 = ``z_ned`` (NED) [m].

    Attributes:
        polylines: tuple of (M_k, 2) arrays of (n1, n2) vertices [m], M_k >= 2.
        z_ned: height coordinate of the target plane in NED [m] (0 = ground).
        name: label for plots.
    """

    polylines: tuple
    z_ned: float = 0.0
    name: str = "lines"
    _dirs: tuple = field(default=(), repr=False, compare=False)

    def __post_init__(self):
        lines = tuple(np.array(p, dtype=float) for p in self.polylines)
        if len(lines) < 2:
            raise VisionError(
                f"target {self.name!r}: needs at least 2 lines for the height feature s_h "
                f"(eq. 2.29 is zero for one line), got {len(lines)}"
            )
        for k, p in enumerate(lines):
            if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 2:
                raise VisionError(
                    f"target {self.name!r}: line {k} must be an (M >= 2, 2) array of "
                    f"(n1, n2) vertices, got shape {p.shape}"
                )
            if not np.all(np.isfinite(p)):
                raise VisionError(f"target {self.name!r}: line {k} has non-finite vertices")
            seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
            if np.any(seg <= 1e-9):
                raise VisionError(f"target {self.name!r}: line {k} has a zero-length segment")
        if not math.isfinite(float(self.z_ned)):
            raise VisionError(f"target {self.name!r}: z_ned must be finite")
        object.__setattr__(self, "polylines", lines)

    @property
    def n_lines(self) -> int:
        """Number of lines N."""
        return len(self.polylines)

    def is_parallel_straight(self, tol_rad: float = 1e-6) -> bool:
        """True if every line is one straight segment and all are parallel within tol."""
        if any(p.shape[0] != 2 for p in self.polylines):
            return False
        d0 = self.polylines[0][1] - self.polylines[0][0]
        d0 = d0 / np.linalg.norm(d0)
        for p in self.polylines[1:]:
            d = (p[1] - p[0]) / np.linalg.norm(p[1] - p[0])
            if abs(d0[0] * d[1] - d0[1] * d[0]) > math.sin(tol_rad):
                return False
        return True

    def require_parallel(self, scenario: str = "ibvs-line", tol_rad: float = 1e-6) -> None:
        """Raise ``VisionError`` unless the lines are straight and parallel (Sec. 2.2.2)."""
        if not self.is_parallel_straight(tol_rad):
            raise VisionError(
                f"scenario {scenario!r} needs straight parallel lines (sigma_alpha = 0 and "
                f"one depth for all lines, eq. 2.27); target {self.name!r} is not. Use "
                "parallel_lines(...) or the 'ibvs-line-turn' scenario for a piecewise target"
            )

    def centre_polyline(self) -> np.ndarray:
        """Vertex-wise mean of the lines (needs equal vertex counts): the path to follow."""
        counts = {p.shape[0] for p in self.polylines}
        if len(counts) != 1:
            raise VisionError(f"target {self.name!r}: lines have different vertex counts")
        return np.mean(np.stack(self.polylines), axis=0)


def parallel_lines(
    heading_rad: float = 0.0,
    point_ned: tuple[float, float] = (0.0, 0.0),
    n_lines: int = 2,
    spacing_m: float = 1.0 / math.sqrt(3.0),
    half_length_m: float = 2000.0,
    z_ned: float = 0.0,
) -> LineTarget:
    """N straight parallel lines of direction ``heading_rad`` (from n1 toward n2).

    The lines' centre line passes through ``point_ned`` (n1, n2) [m]; they are
    ``spacing_m`` apart (Sec. 3.3: 2 lines, 1/sqrt(3) m) and ``2 half_length_m`` long.
    """
    if int(n_lines) < 2:
        raise VisionError(f"parallel_lines: n_lines must be >= 2, got {n_lines}")
    if not (spacing_m > 0 and math.isfinite(spacing_m)):
        raise VisionError(f"parallel_lines: spacing_m must be > 0, got {spacing_m}")
    d = np.array([math.cos(heading_rad), math.sin(heading_rad)])
    nrm = np.array([-d[1], d[0]])
    c = np.asarray(point_ned, dtype=float)
    offsets = (np.arange(n_lines) - 0.5 * (n_lines - 1)) * spacing_m
    lines = [
        np.stack([c + o * nrm - half_length_m * d, c + o * nrm + half_length_m * d])
        for o in offsets
    ]
    return LineTarget(tuple(lines), z_ned=z_ned, name=f"{n_lines} parallel lines")


def piecewise_linear_lines(
    heading_rad: float = 0.0,
    turn_rad: float = math.radians(30.0),
    turn_point_ned: tuple[float, float] = (8.0, 0.0),
    n_lines: int = 2,
    spacing_m: float = 1.0 / math.sqrt(3.0),
    leg_length_m: float = 200.0,
    z_ned: float = 0.0,
) -> LineTarget:
    """N parallel polylines with one change of direction (Sec. 3.4: a 30 deg turn).

    The centre line runs along ``heading_rad`` into ``turn_point_ned`` and along
    ``heading_rad + turn_rad`` after it; each line keeps the spacing on both legs
    (its corner is offset along the bisector, the miter point).
    """
    if int(n_lines) < 2:
        raise VisionError(f"piecewise_linear_lines: n_lines must be >= 2, got {n_lines}")
    if abs(turn_rad) >= math.radians(80.0):
        raise VisionError(f"piecewise_linear_lines: |turn_rad| must be < 80 deg, got {turn_rad}")
    d1 = np.array([math.cos(heading_rad), math.sin(heading_rad)])
    d2 = np.array([math.cos(heading_rad + turn_rad), math.sin(heading_rad + turn_rad)])
    n1 = np.array([-d1[1], d1[0]])
    n2 = np.array([-d2[1], d2[0]])
    miter = (n1 + n2) / (1.0 + float(n1 @ n2))  # offset o along miter keeps distance o to both
    c = np.asarray(turn_point_ned, dtype=float)
    offsets = (np.arange(n_lines) - 0.5 * (n_lines - 1)) * spacing_m
    lines = []
    for o in offsets:
        corner = c + o * miter
        lines.append(np.stack([corner - leg_length_m * d1, corner, corner + leg_length_m * d2]))
    return LineTarget(tuple(lines), z_ned=z_ned, name=f"{n_lines} lines with a turn")
