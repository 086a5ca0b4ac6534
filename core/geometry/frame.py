"""The local frame of a mesh: coordinates about its bounding-box centre, in units of a power
of two near its diagonal.

Real meshes sit far from the origin (a site in UTM metres: x = 5e6) or are tiny or huge;
geometry done in file coordinates then loses the digits that tell nearby points apart
(determinants and plane offsets cancel), and tolerances scaled by the diagonal meet the
rounding of the coordinates. In the local frame every mesh spans about one unit around 0.
The scale is a power of two, so mapping back and forth only rounds the translation.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Coordinates must resolve this fraction of the extent (float64: 2.2e-16 x |x| per ulp);
# beyond it, output vertices in file coordinates round by more than a hundredth of the
# convexity tolerance (``tolerance.REFLEX_RTOL``).
RESOLUTION_RTOL = 1e-8


@dataclass(frozen=True)
class LocalFrame:
    """x_local = (x - centre) / scale, with ``scale`` a power of two."""

    centre: np.ndarray
    scale: float

    @classmethod
    def of_points(cls, points: np.ndarray) -> "LocalFrame":
        pts = np.asarray(points, dtype=np.float64)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        diag = float(np.linalg.norm(hi - lo))
        if not np.isfinite(diag) or diag <= 0:
            raise ValueError("the points have no extent")
        return cls(centre=0.5 * (lo + hi), scale=float(2.0 ** np.round(np.log2(diag))))

    def resolution(self) -> float:
        """Spacing of float64 numbers at the file coordinates farthest from 0, relative to
        the extent: how finely the file can hold a vertex."""
        far = float(np.max(np.abs(self.centre))) + self.scale
        return float(np.spacing(far)) / self.scale

    def to_local(self, x: np.ndarray) -> np.ndarray:
        return (np.asarray(x, dtype=np.float64) - self.centre) / self.scale

    def to_file(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(x, dtype=np.float64) * self.scale + self.centre

    def planes_to_file(self, planes: np.ndarray) -> np.ndarray:
        """(k, 4) planes n.x + d = 0 given in local coordinates, in file coordinates."""
        planes = np.asarray(planes, dtype=np.float64).reshape(-1, 4)
        n = planes[:, :3]
        return np.column_stack([n, planes[:, 3] * self.scale - n @ self.centre])

    def planes_to_local(self, planes: np.ndarray) -> np.ndarray:
        planes = np.asarray(planes, dtype=np.float64).reshape(-1, 4)
        n = planes[:, :3]
        return np.column_stack([n, (planes[:, 3] + n @ self.centre) / self.scale])
