"""Provenance labels: the one place that says what an exterior triangle's label means.

Every triangle of the exterior, and of every piece and cell cut from it, carries an integer
label (manifold3d keeps it as ``face_id`` through booleans and ``split_by_plane``):

- ``0 <= label < b``: a piece of mesh boundary triangle ``label`` (``b = n_boundary``);
- ``b <= label < cut_base``: a piece of container face ``label - b`` (a hull plane or a box
  side, ``cut_base = b + n_container``);
- ``label >= cut_base``: made by cut ``(label - cut_base) // 2``, on its front side
  (``side`` 0, in front of the cut plane) or behind it (``side`` 1);
- ``INTERNAL_LABEL``: a face between tets that a union glues away (none survives).

A labelled closed triangle surface travels as a ``Piece`` (verts, tris, labels).
"""
from __future__ import annotations

from dataclasses import dataclass

from ..geometry.surfaces import Piece

__all__ = ["INTERNAL_LABEL", "LabelScheme", "Piece", "FRONT", "BEHIND"]

INTERNAL_LABEL = 1 << 50  # faces between tets that a union glues away; none should survive

FRONT, BEHIND = 0, 1                # the side of a cut a cut-labelled triangle bounds


@dataclass(frozen=True)
class LabelScheme:
    """Encodes and decodes the labels of one exterior (see the module docstring).

    n_boundary:  b, the mesh's boundary triangles
    n_container: the container's faces (hull planes or 6 box sides)
    """

    n_boundary: int
    n_container: int

    @property
    def cut_base(self) -> int:
        return self.n_boundary + self.n_container

    # ---- encode -------------------------------------------------------------------
    def boundary(self, tri):
        return tri

    def container(self, face):
        return self.n_boundary + face

    def cut(self, cut_id: int, side: int) -> int:
        """The label of the new faces cut ``cut_id`` makes on ``side`` (FRONT or BEHIND)."""
        return self.cut_base + 2 * cut_id + side

    # ---- decode -------------------------------------------------------------------
    def is_boundary(self, labels):
        return labels < self.n_boundary

    def is_container(self, labels):
        return (labels >= self.n_boundary) & (labels < self.cut_base)

    def is_cut(self, labels, n_cuts: int | None = None):
        """Labels made by a cut (of the first ``n_cuts`` cuts; None: any cut)."""
        top = INTERNAL_LABEL if n_cuts is None else self.cut_base + 2 * n_cuts
        return (labels >= self.cut_base) & (labels < top)

    def container_face(self, labels):
        return labels - self.n_boundary

    def cut_id(self, labels):
        return (labels - self.cut_base) // 2

    def cut_side(self, labels):
        """FRONT (0) or BEHIND (1) of the cut the label names."""
        return (labels - self.cut_base) % 2
