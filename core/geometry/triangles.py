"""The exterior volume: convex hull (or bounding box) minus the mesh's solid, in float64.

Every exterior triangle carries a label that traces it back to where it came from:
``0 <= label < b`` is the mesh boundary triangle ``mesh.boundary_faces[label]``;
``b <= label < b + n_container`` is container face ``label - b`` (a hull plane or a box
side, see ``Exterior.container_planes``). The labels travel through manifold3d as
``face_id``, which survives booleans and ``split_by_plane``.

Overlapping tets. A mesh whose tets overlap (comb: two hexes folded in the source grid, so a
reader-reoriented tet lies inside its neighbour) has no exterior of volume container minus
``mesh.volume``: the sum of tet volumes counts the doubly covered space twice. The exterior
here is the container minus the exact union of the tets, the only region imaginary cells can
fill without overlapping the mesh. ``Exterior.overlap_volume`` (``mesh.volume`` minus that
union) and ``Exterior.folded_pairs`` (the tets either side of each folded face) say where and
by how much; the invariant that holds is ``volume == container_volume - solid_volume``.
"""
from __future__ import annotations
import numpy as np

from .. import native


def triangle_planes(verts: np.ndarray, tris: np.ndarray):
    """(unit normals (t, 3), offsets d (t,) with n.x + d = 0, areas (t,)); core/native
    computes the same bits when it runs, this numpy code is the reference."""
    if native.kernel() == "native":
        out = native.triangle_planes(verts, tris)
        if out is not None:
            return out
    p = verts[tris]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    area2 = np.linalg.norm(n, axis=1)
    n = n / np.where(area2 > 0, area2, 1.0)[:, None]
    d = -np.einsum("ij,ij->i", n, p.mean(axis=1))
    return n, d, 0.5 * area2


def sliver_mask(verts: np.ndarray, tris: np.ndarray, alt: float) -> np.ndarray:
    """Triangles whose smallest altitude is at most ``alt``: their normals are noise."""
    p = verts[tris]
    area2 = np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    longest = np.linalg.norm(p - p[:, [1, 2, 0]], axis=2).max(axis=1)
    return area2 <= alt * longest
