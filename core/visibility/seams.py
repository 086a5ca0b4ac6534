"""Seams: boundary triangles lying on each other with opposite orientation.

O-grids duplicate the vertices of their seam plane, so the two sides of the seam are
separate boundary surfaces, often triangulated with diagonals that do not line up. The
cells on either side still occlude each other, so each overlapping pair becomes an
interface of the sort graph.

Matching, all vectorised:
  1. every boundary triangle enters twice, with its plane (n, d) and negated (-n, -d);
     a triangle and an opposite partner then have (nearly) equal keys;
  2. gap clustering of the keys, one component at a time (sort, split where
     consecutive values differ by more than the tolerance): unlike fixed quantisation
     bins this never separates two keys that agree within the tolerance;
  3. inside clusters holding both an original and a negated entry, candidate pairs
     share a cell of a 3D grid hash of their bounding boxes;
  4. an exact test per candidate: planes opposite within tolerance, and a positive-area
     2D overlap by the separating axis theorem on the six edge normals.
"""
from __future__ import annotations

import numpy as np

from ..graph import expand_counts
from ..mesh.tetmesh import TetMesh


def _gap_cluster(values: np.ndarray, tol: float) -> np.ndarray:
    """Cluster ids for rows of ``values`` (k, c): rows end up in one cluster when a chain
    of rows joins them with every component differing by at most ``tol``."""
    label = np.zeros(len(values), dtype=np.int64)
    for c in range(values.shape[1]):
        order = np.lexsort((values[:, c], label))
        v = values[order, c]
        lab = label[order]
        new = np.ones(len(v), dtype=bool)
        new[1:] = (lab[1:] != lab[:-1]) | (np.diff(v) > tol)
        label = np.empty_like(label)
        label[order] = np.cumsum(new) - 1
    return label


def _pairs_within_groups(keys: np.ndarray, ids: np.ndarray, side: np.ndarray):
    """All (ids[i], ids[j]) with equal keys, side[i] == 0 and side[j] == 1."""
    order = np.lexsort((side, keys))
    keys, ids, side = keys[order], ids[order], side[order]
    start = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]])
    size = np.diff(np.r_[start, len(keys)])
    n0 = np.add.reduceat((side == 0).astype(np.int64), start) if len(keys) else np.zeros(0, np.int64)
    n1 = size - n0
    cnt = n0 * n1
    total = int(cnt.sum())
    if total == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    g, k = expand_counts(cnt)  # group and rank within the group
    i = start[g] + k // n1[g]
    j = start[g] + n0[g] + k % n1[g]
    return ids[i], ids[j]


def triangles_overlap_2d(a: np.ndarray, b: np.ndarray, eps: float) -> np.ndarray:
    """(k,) True where 2D triangles a[k] and b[k] ((k, 3, 2) each) overlap with positive
    area: no edge normal of either separates them by more than -eps."""
    best = np.full(len(a), np.inf)
    for tri in (a, b):
        for e in range(3):
            edge = tri[:, (e + 1) % 3] - tri[:, e]
            axis = np.stack([-edge[:, 1], edge[:, 0]], axis=1)
            axis /= np.maximum(np.linalg.norm(axis, axis=1, keepdims=True), 1e-300)
            pa = np.einsum("kvi,ki->kv", a, axis)
            pb = np.einsum("kvi,ki->kv", b, axis)
            overlap = np.minimum(pa.max(1), pb.max(1)) - np.maximum(pa.min(1), pb.min(1))
            best = np.minimum(best, overlap)
    return best > eps


def match_seams(mesh: TetMesh, tol: float = 1e-6):
    """Pairs (i, j), i < j, of boundary triangles (indices into ``mesh.boundary_faces``)
    that are coplanar with opposite normals and overlap with positive area.

    ``tol`` is relative to the bounding-box diagonal (distances) and absolute for unit
    normals."""
    faces = mesh.boundary_faces
    empty = (np.zeros(0, np.int64), np.zeros(0, np.int64))
    if len(faces) < 2:
        return empty
    tri = mesh.points[faces]  # (b, 3, 3)
    scale = float(np.linalg.norm(mesh.bounds[1] - mesh.bounds[0])) or 1.0
    dtol = tol * scale
    n = mesh.boundary_normals
    d = -np.einsum("ij,ij->i", n, tri.mean(axis=1)) / scale  # offset in units of the mesh size
    b = len(faces)
    keys = np.concatenate([np.c_[n, d], -np.c_[n, d]])
    label = _gap_cluster(keys, tol)
    # keep clusters that hold an original (side 0) and a negated (side 1) entry
    side = np.repeat(np.array([0, 1], dtype=np.int8), b)
    has = np.zeros((label.max() + 1, 2), dtype=bool)
    has[label, side] = True
    live = has[label].all(axis=1)
    if not live.any():
        return empty
    ids = np.tile(np.arange(b), 2)[live]
    label, side = label[live], side[live]
    # grid hash of bounding boxes; cells no smaller than the typical triangle
    lo = tri[ids].min(axis=1) - dtol
    hi = tri[ids].max(axis=1) + dtol
    h = max(float(np.median((hi - lo).max(axis=1))), dtol * 4)
    origin = lo.min(axis=0)
    ilo = np.floor((lo - origin) / h).astype(np.int64)
    ihi = np.floor((hi - origin) / h).astype(np.int64)
    span = ihi - ilo + 1
    cells = span.prod(axis=1)
    rep, k = expand_counts(cells)
    sx, sy = span[rep, 0], span[rep, 1]
    cx = ilo[rep, 0] + k % sx
    cy = ilo[rep, 1] + (k // sx) % sy
    cz = ilo[rep, 2] + k // (sx * sy)
    dims = ihi.max(axis=0) + 1
    key = ((label[rep] * dims[0] + cx) * dims[1] + cy) * dims[2] + cz
    i, j = _pairs_within_groups(key, ids[rep], side[rep])
    i, j = i[i != j], j[i != j]
    if len(i) == 0:
        return empty
    # each geometric pair appears in several cells and from both sides: dedupe as i < j
    lo_, hi_ = np.minimum(i, j), np.maximum(i, j)
    pair = np.unique(lo_ * b + hi_)
    i, j = pair // b, pair % b
    # exact tests
    opposite = np.einsum("ij,ij->i", n[i], n[j]) < -1 + tol
    dist = np.abs(np.einsum("kvi,ki->kv", tri[j] - tri[i][:, :1], n[i])).max(axis=1)
    ok = opposite & (dist <= dtol)
    i, j = i[ok], j[ok]
    # 2D coordinates in the plane of triangle i
    ni = n[i]
    helper = np.where(np.abs(ni[:, :1]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]))
    u = np.cross(ni, helper)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(ni, u)
    o = tri[i][:, 0]
    a2 = np.stack([np.einsum("kvi,ki->kv", tri[i] - o[:, None], u), np.einsum("kvi,ki->kv", tri[i] - o[:, None], v)], -1)
    b2 = np.stack([np.einsum("kvi,ki->kv", tri[j] - o[:, None], u), np.einsum("kvi,ki->kv", tri[j] - o[:, None], v)], -1)
    ok = triangles_overlap_2d(a2, b2, dtol)
    return i[ok], j[ok]
