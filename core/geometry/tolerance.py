"""Geometric tolerances of the convexification, all derived from one length: the mesh scale.

Every length tolerance is a named fraction of the bounding-box diagonal ``scale``, so a mesh
and a scaled copy of it are treated alike; the ratios that are not lengths (cosines, area
and volume fractions) are named here too. ``Tolerance(scale)`` is built once per run and
handed to the stages instead of float literals.

The ratios, and why they are what they are:

- ``REFLEX_RTOL`` (1e-6): an edge is reflex, a vertex in front of a plane, a cell convex,
  only beyond this distance. It sits above the noise of float32 input coordinates (the
  triangles of one flat CAD face are coplanar to about 1e-8 of the diagonal).
- ``SNAP_RTOL`` (1e-10): vertices this close to a cutting plane are moved onto it.
- ``CONTAINER_RTOL`` (1e-9): hull triangles this close to coplanar form one container face.
- ``ON_PLANE_RTOL`` (1e-12): a boundary triangle lies *in* a container plane, to rounding.
- ``SLIVER_RATIO`` (1e-3): a triangle whose smallest altitude is below this fraction of a
  length tolerance has a plane set by rounding noise.
- ``COPLANAR_COS`` (1 - 1e-6): unit normals this close are parallel (about 1.4e-3 rad).
- ``CELL_DELTA_RATIO`` (1): a cell is convex when moving each vertex by at most this
  fraction of the reflex tolerance could make it exactly convex (``geometry.convexity``):
  the construction guarantees convexity to its reflex tolerance, not beyond.
- ``ORIENT_ERRBOUND``: Shewchuk's static error bound of orient3d in float64 (doubled for
  numpy's evaluation order): |computed - exact| <= this times the permanent.
- ``DUST_RATIO`` (1e-6): slivers thinner than this fraction of the reflex tolerance are
  rounding debris of a split.
- ``HULL_EXCESS_RATIO`` (1e-3) and ``HULL_EXCESS_RTOL`` (1e-9): a cell whose convex hull
  exceeds it by more than this fraction of its volume and this fraction of the diagonal
  cubed is not convex to a consumer that takes hulls (a glTF importer's convex bodies). A
  sheet a few reflex tolerances thick can pass the exact test at the reflex tolerance and
  still fail this one: bends below that tolerance are a large part of its thickness.
- ``STRICT_RATIO`` (1e-2): such a cell is cut again at this fraction of the reflex
  tolerance, still above the noise of float32 coordinates.
"""
from __future__ import annotations

from dataclasses import dataclass

REFLEX_RTOL = 1e-6
SNAP_RTOL = 1e-10
CONTAINER_RTOL = 1e-9
ON_PLANE_RTOL = 1e-12
SLIVER_RATIO = 1e-3
COPLANAR_COS = 1 - 1e-6
DUST_RATIO = 1e-6
MIN_VOLUME_RTOL = 1e-14   # pieces below this fraction of the container volume are slivers
AREA_RTOL = 1e-9          # areas below this fraction of their face's are rounding, not contact
VOLUME_RTOL = 1e-9        # relative tolerance of volume balances (exterior, merges)
CELL_DELTA_RATIO = 1.0
HULL_EXCESS_RATIO = 1e-3
HULL_EXCESS_RTOL = 1e-9
STRICT_RATIO = 1e-2
ORIENT_ERRBOUND = 2 * (7.0 + 56.0 * 2.0 ** -53) * 2.0 ** -53
TINY = 1e-300             # guards divisions by a length, area or volume that may be 0


def sliver_altitude(tol: float) -> float:
    """Smallest altitude a triangle needs for its plane to be trusted at length ``tol``."""
    return SLIVER_RATIO * tol


@dataclass(frozen=True)
class Tolerance:
    """Length tolerances of one mesh: ``scale`` is its bounding-box diagonal.

    reflex:    reflex-edge, convexity and coplanarity distance (``REFLEX_RTOL * scale``)
    snap:      distance within which vertices are snapped onto a cutting plane
    container: coplanarity of hull triangles grouped into one container face
    on_plane:  a boundary triangle lying in a container plane, to rounding
    dust:      slivers thinner than this are dropped
    """

    scale: float

    @property
    def reflex(self) -> float:
        return REFLEX_RTOL * self.scale

    @property
    def snap(self) -> float:
        return SNAP_RTOL * self.scale

    @property
    def container(self) -> float:
        return CONTAINER_RTOL * self.scale

    @property
    def on_plane(self) -> float:
        return ON_PLANE_RTOL * self.scale

    @property
    def cell_delta(self) -> float:
        """Vertex uncertainty allowed by the exact convexity test of a cell."""
        return CELL_DELTA_RATIO * self.reflex

    @property
    def dust(self) -> float:
        return DUST_RATIO * self.reflex

    @staticmethod
    def min_volume(container_volume: float) -> float:
        """Pieces of at most this volume are slivers, too small to cut."""
        return MIN_VOLUME_RTOL * max(container_volume, TINY)
