"""The convexification result: ``Convexification``, plain numpy arrays of convex imaginary
cells (vertices, triangles, planar faces with loops and planes) and their provenance.

Every face lists its parts: the mesh boundary triangles it covers (BOUNDARY), the cells
across it (CUT) or the hull/box face it lies on (HULL/BOX); a face that mixes kinds (a cut
plane through a boundary triangle) has kind MIXED and several parts. The interface arrays
(contacts with boundary triangles, cut pairs with their planes) are what the sorting graph
reads. ``to_arrays``/``from_arrays`` save and load it (results saved under older field
names still load).
"""
from __future__ import annotations
from dataclasses import MISSING, dataclass, fields
import numpy as np


BOUNDARY, CUT, HULL, BOX, MIXED = 0, 1, 2, 3, 4

# Names printed by earlier releases, kept beside the new ones for one release.
STATS_ALIASES = {"aux_cells": "imaginary_cells", "aux_faces_mean": "imaginary_faces_mean",
                 "hull_volume": "container_volume"}
FIELD_ALIASES = {"hull_volume": "container_volume"}


@dataclass(eq=False)
class Convexification:
    """Convex imaginary cells filling the exterior volume; plain numpy arrays only.

    Cells (n): vertices ``verts[cell_vert_offsets[c]:cell_vert_offsets[c+1]]``; faces
    ``cell_face_offsets[c]:cell_face_offsets[c+1]``; triangles likewise (the closed triangle
    mesh of the cell, for drawing and export; indices into ``verts``).
    Faces (F): loop ``face_loops[face_loop_offsets[f]:face_loop_offsets[f+1]]`` (indices into
    ``verts``, counter-clockwise seen from outside), ``face_planes[f] = (n, d)`` with unit n
    pointing out of the cell and n.x + d = 0, ``face_cell``, ``face_kind``, ``face_area``.
    Face parts (P), ``part_offsets`` per face: ``part_kind`` BOUNDARY / CUT / HULL / BOX,
    ``part_ref`` = boundary triangle index / neighbouring cell / container face index,
    ``part_tet``, ``part_local`` (the boundary triangle's tet and local face, else -1),
    ``part_area``.
    Interfaces for the sorting graph: ``contact_tri``, ``contact_cell``, ``contact_area``
    (k,) one row per (boundary triangle, cell) touching with positive area, plus
    ``contact_tet``, ``contact_local``; ``cut_pairs`` (q, 2) cells sharing a cut face,
    ``cut_planes`` (q, 4) unit normal from cut_pairs[:, 0] into cut_pairs[:, 1] and d,
    ``cut_area`` (q,).
    """

    verts: np.ndarray
    cell_vert_offsets: np.ndarray
    cell_face_offsets: np.ndarray
    cell_tri_offsets: np.ndarray
    tris: np.ndarray
    tri_label: np.ndarray
    tri_face: np.ndarray
    face_loop_offsets: np.ndarray
    face_loops: np.ndarray
    face_planes: np.ndarray
    face_cell: np.ndarray
    face_kind: np.ndarray
    face_area: np.ndarray
    part_offsets: np.ndarray
    part_kind: np.ndarray
    part_ref: np.ndarray
    part_tet: np.ndarray
    part_local: np.ndarray
    part_area: np.ndarray
    contact_tri: np.ndarray
    contact_cell: np.ndarray
    contact_area: np.ndarray
    contact_tet: np.ndarray
    contact_local: np.ndarray
    cut_pairs: np.ndarray
    cut_planes: np.ndarray
    cut_area: np.ndarray
    container_planes: np.ndarray
    cell_volume: np.ndarray
    # scalars (stored as 0-d arrays by to_arrays)
    n_tets: int = 0
    n_boundary: int = 0
    cuts: int = 0
    rejected_cuts: int = 0
    stuck_cells: int = 0   # pieces no cut could improve, kept as (nearly convex) cells
    merged_cells: int = 0  # thin cells and slivers merged into a neighbour (merge_cells)
    seconds: float = 0.0
    exterior_volume: float = 0.0
    container_volume: float = 0.0  # the convex hull's or the bounding box's volume
    mesh_volume: float = 0.0
    exterior_kind: str = "hull"
    candidates: int = 20
    seed: int = 0

    @property
    def n_cells(self) -> int:
        return len(self.cell_face_offsets) - 1

    @property
    def faces_per_cell(self) -> float:
        return float(np.diff(self.cell_face_offsets).mean()) if self.n_cells else 0.0

    def cell_verts(self, c: int) -> np.ndarray:
        return self.verts[self.cell_vert_offsets[c]:self.cell_vert_offsets[c + 1]]

    def cell_triangles(self, c: int) -> np.ndarray:
        """(t, 3) triangles of cell c indexing ``cell_verts(c)``."""
        t = self.tris[self.cell_tri_offsets[c]:self.cell_tri_offsets[c + 1]]
        return t - self.cell_vert_offsets[c]

    def stats(self) -> dict:
        out = {
            "tets": int(self.n_tets),
            "boundary_faces": int(self.n_boundary),
            "imaginary_cells": int(self.n_cells),
            "imaginary_faces_mean": round(self.faces_per_cell, 3),
            "cuts": int(self.cuts),
            "merged_cells": int(self.merged_cells),
            "exterior": self.exterior_kind,
            "exterior_volume": float(self.exterior_volume),
            "container_volume": float(self.container_volume),
            "candidates": int(self.candidates),
            "seed": int(self.seed),
            "seconds": round(float(self.seconds), 3),
        }
        return out | {old: out[new] for old, new in STATS_ALIASES.items()}

    def in_frame(self, frame, to_file: bool = True) -> "Convexification":
        """This result with its geometry mapped by a ``LocalFrame``: from local to file
        coordinates (``to_file``) or back. Lengths scale by ``frame.scale``, areas by its
        square, volumes by its cube; topology and provenance stay as they are."""
        from dataclasses import replace

        s = frame.scale if to_file else 1.0 / frame.scale
        pts = frame.to_file if to_file else frame.to_local
        pl = frame.planes_to_file if to_file else frame.planes_to_local
        return replace(
            self, verts=pts(self.verts).reshape(-1, 3), face_planes=pl(self.face_planes), cut_planes=pl(self.cut_planes),
            container_planes=pl(self.container_planes), face_area=self.face_area * s * s,
            part_area=self.part_area * s * s, contact_area=self.contact_area * s * s, cut_area=self.cut_area * s * s,
            cell_volume=self.cell_volume * s ** 3, exterior_volume=self.exterior_volume * s ** 3,
            container_volume=self.container_volume * s ** 3, mesh_volume=self.mesh_volume * s ** 3,
        )

    def to_arrays(self) -> dict:
        out = {}
        for f in fields(self):
            v = getattr(self, f.name)
            out[f.name] = np.asarray(v) if not isinstance(v, str) else np.array(v)
        return out

    @classmethod
    def from_arrays(cls, d: dict) -> "Convexification":
        d = {FIELD_ALIASES.get(k, k): v for k, v in d.items()}  # results saved before the renames
        kw = {}
        for f in fields(cls):
            if f.name not in d:
                if f.default is not MISSING:  # a scalar added later: results saved before lack it
                    continue
                raise KeyError(f"convexification array {f.name!r} is missing")
            v = np.asarray(d[f.name])
            if v.ndim == 0:
                v = v.item()
                v = str(v) if f.type in ("str", str) else v
            kw[f.name] = v
        return cls(**kw)


def _empty_result(mesh, ext, **scal) -> Convexification:
    z = lambda *s, dt=np.int64: np.zeros(s, dtype=dt)
    return Convexification(
        verts=z(0, 3, dt=np.float64), cell_vert_offsets=z(1), cell_face_offsets=z(1), cell_tri_offsets=z(1),
        tris=z(0, 3), tri_label=z(0), tri_face=z(0), face_loop_offsets=z(1), face_loops=z(0),
        face_planes=z(0, 4, dt=np.float64), face_cell=z(0), face_kind=z(0, dt=np.int8), face_area=z(0, dt=np.float64),
        part_offsets=z(1), part_kind=z(0, dt=np.int8), part_ref=z(0), part_tet=z(0), part_local=z(0),
        part_area=z(0, dt=np.float64), contact_tri=z(0), contact_cell=z(0), contact_area=z(0, dt=np.float64),
        contact_tet=z(0), contact_local=z(0), cut_pairs=z(0, 2), cut_planes=z(0, 4, dt=np.float64),
        cut_area=z(0, dt=np.float64), container_planes=np.asarray(ext.container_planes, dtype=np.float64),
        cell_volume=z(0, dt=np.float64), **scal,
    )


class ConvexifyCancelled(Exception):
    """Raised when ``should_cancel()`` returned True during convexification."""
