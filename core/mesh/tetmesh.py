"""The tetrahedral mesh model: points, positively oriented tets, point and cell scalar fields.

Everything derived (volumes, face adjacency, boundary) is computed once, vectorised,
and cached on first access. The object never changes after construction.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

# Local face i is opposite local vertex i; the vertex order makes the normal
# (v1 - v0) x (v2 - v0) point out of a positively oriented tet.
FACE_VERTS = np.array([[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]], dtype=np.int64)


def signed_volumes(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """Signed volume of every tet: positive when (b-a, c-a, d-a) is right-handed."""
    a = points[tets[:, 0]]
    e1 = points[tets[:, 1]] - a
    e2 = points[tets[:, 2]] - a
    e3 = points[tets[:, 3]] - a
    return np.einsum("ij,ij->i", np.cross(e1, e2), e3) / 6.0


@dataclass(frozen=True, eq=False)
class TetMesh:
    """A tetrahedral mesh.

    points:     (n, 3) float64
    tets:       (m, 4) int64, every tet positively oriented (see ``signed_volumes``)
    point_data: name -> (n,) float64 scalar per point
    cell_data:  name -> (m,) float64 scalar per tet, constant inside it (names never
                repeat a point field's)
    cell_ids:   (m,) int64, the id of each tet in the source file (tets dropped as
                degenerate are absent, so ids can be checked against the file)
    reoriented, dropped: how many tets the reader flipped or removed
    source:     file name the mesh came from ("" if generated)
    cell_part:  (m,) int64, the index of each tet within its file cell: 0 for a tet, 0..k-1
                for the k tets a hexahedron, wedge or pyramid was split into
    """

    points: np.ndarray
    tets: np.ndarray
    point_data: dict = field(default_factory=dict)
    cell_data: dict = field(default_factory=dict)
    cell_ids: np.ndarray | None = None
    reoriented: int = 0
    dropped: int = 0
    source: str = ""
    cell_part: np.ndarray | None = None

    def __post_init__(self):
        pts = np.ascontiguousarray(self.points, dtype=np.float64)
        tets = np.ascontiguousarray(self.tets, dtype=np.int64)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise ValueError(f"points must be (n, 3), got {pts.shape}")
        if tets.ndim != 2 or tets.shape[1] != 4:
            raise ValueError(f"tets must be (m, 4), got {tets.shape}")
        ids = np.arange(len(tets), dtype=np.int64) if self.cell_ids is None else np.asarray(self.cell_ids, dtype=np.int64)
        part = np.zeros(len(tets), dtype=np.int64) if self.cell_part is None else np.asarray(self.cell_part, dtype=np.int64)
        if ids.shape != (len(tets),) or part.shape != (len(tets),):
            raise ValueError(f"cell_ids and cell_part must be ({len(tets)},), got {ids.shape} and {part.shape}")
        data = {str(k): np.ascontiguousarray(v, dtype=np.float64) for k, v in self.point_data.items()}
        for k, v in data.items():
            if v.shape != (len(pts),):
                raise ValueError(f"point field {k!r} has shape {v.shape}, expected ({len(pts)},)")
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "tets", tets)
        object.__setattr__(self, "cell_ids", ids)
        object.__setattr__(self, "cell_part", part)
        cdata = {str(k): np.ascontiguousarray(v, dtype=np.float64) for k, v in self.cell_data.items()}
        for k, v in cdata.items():
            if v.shape != (len(tets),):
                raise ValueError(f"cell field {k!r} has shape {v.shape}, expected ({len(tets)},)")
            if k in data:
                raise ValueError(f"cell field {k!r} has the name of a point field")
        object.__setattr__(self, "point_data", data)
        object.__setattr__(self, "cell_data", cdata)

    # ---- sizes -------------------------------------------------------------
    @property
    def n_points(self) -> int:
        return len(self.points)

    @property
    def n_tets(self) -> int:
        return len(self.tets)

    # ---- geometry ----------------------------------------------------------
    @cached_property
    def volumes(self) -> np.ndarray:
        """(m,) volume of each tet (positive by construction)."""
        return signed_volumes(self.points, self.tets)

    @cached_property
    def volume(self) -> float:
        return float(self.volumes.sum())

    @cached_property
    def bounds(self) -> np.ndarray:
        """(2, 3) min and max corner of the points used by tets."""
        used = self.points[np.unique(self.tets)] if self.n_tets else self.points
        return np.stack([used.min(axis=0), used.max(axis=0)])

    @cached_property
    def centroids(self) -> np.ndarray:
        return self.points[self.tets].mean(axis=1)

    # ---- topology ----------------------------------------------------------
    @cached_property
    def _faces(self):
        """All 4m local faces with a sort key, grouped so that equal faces are adjacent."""
        m = self.n_tets
        faces = self.tets[:, FACE_VERTS].reshape(-1, 3)  # (4m, 3), outward order
        key = np.sort(faces, axis=1)
        order = np.lexsort((key[:, 2], key[:, 1], key[:, 0]))
        sk = key[order]
        new = np.ones(len(sk), dtype=bool)
        new[1:] = np.any(sk[1:] != sk[:-1], axis=1)
        group = np.cumsum(new) - 1
        counts = np.bincount(group)
        return faces, order, group, counts, m

    def nonmanifold_faces(self) -> np.ndarray:
        """(k, 3) faces shared by three or more tets (an invalid mesh)."""
        faces, order, group, counts, _ = self._faces
        bad = np.flatnonzero(counts > 2)
        if len(bad) == 0:
            return np.empty((0, 3), dtype=np.int64)
        first = np.searchsorted(group, bad)
        return np.sort(faces[order[first]], axis=1)

    @cached_property
    def neighbors(self) -> np.ndarray:
        """(m, 4) tet across local face i, or -1 on the boundary."""
        faces, order, group, counts, m = self._faces
        if np.any(counts > 2):
            raise ValueError(f"{int(np.sum(counts > 2))} faces are shared by three or more tets")
        nb = np.full(4 * m, -1, dtype=np.int64)
        pair = counts[group] == 2
        idx = order[pair]  # consecutive pairs share a face
        a, b = idx[0::2], idx[1::2]
        nb[a] = b // 4
        nb[b] = a // 4
        return nb.reshape(m, 4)

    @cached_property
    def boundary_tet(self) -> np.ndarray:
        """(b,) tet owning each boundary face."""
        return np.nonzero(self.neighbors < 0)[0]

    @cached_property
    def boundary_local(self) -> np.ndarray:
        """(b,) local face index (0..3) of each boundary face in its tet."""
        return np.nonzero(self.neighbors < 0)[1]

    @cached_property
    def boundary_faces(self) -> np.ndarray:
        """(b, 3) boundary triangles, vertex order giving the outward normal."""
        return self.tets[self.boundary_tet[:, None], FACE_VERTS[self.boundary_local]]

    @cached_property
    def boundary_normals(self) -> np.ndarray:
        """(b, 3) unit outward normals of the boundary faces."""
        p = self.points[self.boundary_faces]
        n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        return n / np.linalg.norm(n, axis=1, keepdims=True)

    @cached_property
    def hull_volume(self) -> float:
        """Volume of the convex hull of the boundary vertices."""
        from ..geometry.hull import convex_hull
        from ..geometry.surfaces import surface_volume

        return surface_volume(*convex_hull(self.points[np.unique(self.boundary_faces)]))

    def is_convex(self, rtol: float = 1e-9) -> bool:
        """True when the boundary is the convex hull: tets (which never overlap)
        then fill the hull, so the mesh volume equals the hull volume."""
        if self.n_tets == 0:
            return False
        return abs(self.hull_volume - self.volume) <= rtol * self.hull_volume

    # ---- fields ------------------------------------------------------------
    @property
    def field_names(self) -> list:
        """Point fields, then cell fields."""
        return list(self.point_data) + list(self.cell_data)

    def is_cell_field(self, name: str) -> bool:
        self._check_field(name)
        return name in self.cell_data

    def _check_field(self, name):
        if name not in self.point_data and name not in self.cell_data:
            raise KeyError(f"no field {name!r} on the mesh (point fields: {sorted(self.point_data)}, "
                           f"cell fields: {sorted(self.cell_data)})")

    def point_values(self, name: str) -> np.ndarray:
        """(n,) the point field, or a cell field interpolated to the points (volume-weighted
        mean of the incident tets' values; cached)."""
        self._check_field(name)
        if name in self.point_data:
            return self.point_data[name]
        cache = self.__dict__.setdefault("_cell_to_point_cache", {})
        if name not in cache:
            cache[name] = cell_to_points(self.tets, self.volumes, self.cell_data[name], self.n_points)
        return cache[name]

    def field_range(self, name: str) -> tuple[float, float]:
        self._check_field(name)
        if name in self.cell_data:
            v = self.cell_data[name]
        else:
            v = self.point_data[name][np.unique(self.tets)]
        return float(v.min()), float(v.max())

    GEOMETRY_CACHE = ("volumes", "volume", "bounds", "centroids", "_faces", "neighbors", "boundary_tet",
                      "boundary_local", "boundary_faces", "boundary_normals", "hull_volume", "geometry_hash")

    def with_fields(self, point_data=None, cell_data=None, source=None) -> "TetMesh":
        """The same geometry (arrays shared, cached topology carried over) with other fields."""
        m = TetMesh(self.points, self.tets, point_data or {}, cell_data or {}, cell_ids=self.cell_ids,
                    reoriented=self.reoriented, dropped=self.dropped, source=self.source if source is None else source)
        for k in self.GEOMETRY_CACHE:
            if k in self.__dict__:
                m.__dict__[k] = self.__dict__[k]
        return m

    @cached_property
    def geometry_hash(self) -> str:
        """Digest of points and tets: equal for meshes that can share one convexification."""
        import hashlib

        h = hashlib.blake2b(digest_size=16)
        h.update(np.array(self.points.shape + self.tets.shape, dtype=np.int64).tobytes())
        h.update(self.points.tobytes())
        h.update(self.tets.tobytes())
        return h.hexdigest()


def cell_to_points(tets: np.ndarray, volumes: np.ndarray, values: np.ndarray, n_points: int) -> np.ndarray:
    """(n,) volume-weighted mean of the (m,) cell values of the tets around each point
    (0 at points no tet uses)."""
    w = np.repeat(volumes, 4)
    idx = tets.ravel()
    acc = np.bincount(idx, weights=w * np.repeat(values, 4), minlength=n_points)
    den = np.bincount(idx, weights=w, minlength=n_points)
    return np.divide(acc, den, out=np.zeros_like(acc), where=den > 0)

