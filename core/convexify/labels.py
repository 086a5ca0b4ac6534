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


INTERNAL_LABEL = 1 << 50  # faces between tets that a union glues away; none should survive
