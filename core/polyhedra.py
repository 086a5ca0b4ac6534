"""The convexification result: convex imaginary cells with planar faces and provenance.

Built from the labelled triangle meshes the cutting loop leaves (one closed convex mesh per
cell). Faces are planar discs of a cell's triangles (``planar_faces``); every face lists its
parts: the mesh boundary triangles it covers (BOUNDARY), the cells across it (CUT) or the
hull/box face it lies on (HULL/BOX). A face that mixes kinds (a cut plane through a
boundary triangle) has kind MIXED and several parts.
"""
from __future__ import annotations

from dataclasses import MISSING, dataclass, fields

import numpy as np

from .contacts import boundary_contacts
from .exterior import INTERNAL_LABEL, connected_components, manifold_edge_pairs, sliver_mask, triangle_planes

BOUNDARY, CUT, HULL, BOX, MIXED = 0, 1, 2, 3, 4
KIND_NAMES = {BOUNDARY: "boundary", CUT: "cut", HULL: "hull", BOX: "box", MIXED: "mixed"}


# ---- geometry helpers ---------------------------------------------------------
def plane_basis(n: np.ndarray):
    """(u, w) unit vectors spanning the plane with unit normal n, u x w = n; n is (k, 3)."""
    n = np.atleast_2d(n)
    axis = np.eye(3)[np.argmin(np.abs(n), axis=1)]
    u = np.cross(n, axis)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return u, np.cross(n, u)


def _pad(idx_offsets: np.ndarray, idx: np.ndarray):
    """CSR lists -> (r, kmax) array padded by repeating each row's last entry."""
    cnt = np.diff(idx_offsets)
    kmax = int(cnt.max()) if len(cnt) else 0
    col = np.minimum(np.arange(kmax)[None, :], cnt[:, None] - 1)
    return idx[idx_offsets[:-1, None] + col]


def polygon_area_2d(p: np.ndarray) -> np.ndarray:
    """Signed shoelace area of padded (r, k, 2) polygons."""
    q = np.roll(p, -1, axis=1)
    return 0.5 * (p[..., 0] * q[..., 1] - p[..., 1] * q[..., 0]).sum(axis=1)


def _ccw(p: np.ndarray) -> np.ndarray:
    flip = polygon_area_2d(p) < 0
    p = p.copy()
    p[flip] = p[flip, ::-1]
    return p


def convex_overlap_area(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Area of the intersection of convex polygons a[i] and b[i] (padded (r, k, 2) arrays,
    either orientation). Sutherland-Hodgman of a against every edge of b, all rows at once."""
    if len(a) == 0:
        return np.zeros(0)
    x = _ccw(a)
    b = _ccw(b)
    r = np.arange(len(x))[:, None]
    for j in range(b.shape[1]):  # loop over the few edges of a polygon
        p, q = b[:, j], b[:, (j + 1) % b.shape[1]]
        e = q - p
        s = e[:, None, 0] * (x[..., 1] - p[:, None, 1]) - e[:, None, 1] * (x[..., 0] - p[:, None, 0])
        xn, sn = np.roll(x, -1, axis=1), np.roll(s, -1, axis=1)
        keep = s >= 0
        cross = (s * sn) < 0
        t = np.where(cross, s / np.where(cross, s - sn, 1.0), 0.0)
        hit = x + t[..., None] * (xn - x)
        pts = np.stack([x, hit], axis=2).reshape(len(x), -1, 2)
        ok = np.stack([keep, cross], axis=2).reshape(len(x), -1)
        order = np.argsort(~ok, axis=1, kind="stable")
        cnt = ok.sum(axis=1)
        m = max(int(cnt.max()), 1)
        order = order[:, :m]
        pts = pts[r, order]
        # pad each row with its first vertex (repeated vertices add no area)
        pad = np.arange(m)[None, :] >= cnt[:, None]
        pts = np.where(pad[..., None], pts[:, :1], pts)
        pts[cnt == 0] = 0.0
        x = pts
    return np.abs(polygon_area_2d(x))


def triangle_areas(verts, tris):
    return triangle_planes(verts, tris)[2]


# ---- faces: planar groups of a cell's triangles and their boundary loops ------------
JOIN_COS = 1 - 1e-6  # a face's triangles turn at most about 1.4e-3 rad from its seed


def _grow_faces(verts, tris, n, d, a, b, face, admit):
    """Grow the faces (``face``: face id = seed triangle, -1 free) across the edges from
    triangles a to triangles b, in rounds until none grows. A free triangle next to face f
    may join it when ``admit(triangles, f)`` holds and f stays a disc: it shares one edge
    with f and brings a vertex f does not have yet, or it shares two edges (fills a notch).
    One sharing an edge whose third vertex f already has would pinch f's boundary there
    (it may fill a notch later); of several bringing the same new vertex to f one joins per
    round. A triangle next to several faces joins the one whose seed plane fits it best."""
    nv, nt = len(verts), len(tris)
    grown = face >= 0
    vk = np.unique(face[grown, None] * nv + tris[grown])  # (face, vertex) pairs, sorted
    live = face[a] < 0  # edges from a free triangle: the only ones that can still matter
    a, b = a[live], b[live]
    while True:  # rounds: each adds a ring of triangles around every growing face
        m = np.flatnonzero(face[b] >= 0)
        adm = admit(a[m], face[b[m]])
        keep = np.ones(len(a), dtype=bool)
        keep[m[~adm]] = False  # the seed plane does not take it: it never will
        m = m[adm]
        if not len(m):
            break
        key, k = np.unique(a[m] * nt + face[b[m]], return_counts=True)  # k: edges shared with f
        a, b = a[keep], b[keep]
        s, f = key // nt, key % nt
        q = f[:, None] * nv + tris[s]
        pos = np.minimum(np.searchsorted(vk, q), len(vk) - 1)
        have = vk[pos] == q
        ok = ((k == 1) & (have.sum(axis=1) == 2)) | (k == 2)
        s, f, k, have = s[ok], f[ok], k[ok], have[ok]
        if not len(s):
            break
        fit = np.abs(np.einsum("ikj,ij->ik", verts[tris[s]], n[f]) + d[f, None]).max(axis=1)
        o = np.lexsort((fit, s))  # the best fitting face per triangle
        o = o[np.r_[True, s[o][1:] != s[o][:-1]]]
        s, f, k, have, fit = s[o], f[o], k[o], have[o], fit[o]
        # one triangle per (face, new vertex); notch fillers bring none (-1 - index: unique)
        newv = np.where(k == 1, (tris[s] * ~have).sum(axis=1), -1 - np.arange(len(s)))
        o = np.lexsort((fit, newv, f))
        o = o[np.r_[True, (f[o][1:] != f[o][:-1]) | (newv[o][1:] != newv[o][:-1])]]
        s, f = s[o], f[o]
        face[s] = f
        add = np.unique(f[:, None] * nv + tris[s])
        vk = np.insert(vk, np.searchsorted(vk, add), add)  # duplicates do no harm
        live = face[a] < 0
        a, b = a[live], b[live]
    return face


def planar_faces(verts: np.ndarray, tris: np.ndarray, tol: float) -> np.ndarray:
    """Face label per triangle of closed convex surfaces (the label is a triangle of the
    face, its seed). Every face is an edge-connected disc (its boundary one simple cycle)
    whose triangles lie within ``tol`` of its seed's plane and, but for slivers, face the
    seed's way within 1.4e-3 rad. Faces grow from the biggest free triangle of each
    flat-connected region: joining neighbours edge by edge (exterior.flat_groups) drifts
    across chains of bends each below the tolerance, and may close a face around a bump or
    pinch it at a vertex. Slivers (altitude below tol / 1000) have noisy normals: only their
    vertices are tested; one that fits no face is a face of its own."""
    nt = len(tris)
    n, d, area = triangle_planes(verts, tris)
    h1, h2 = manifold_edge_pairs(tris, len(verts))
    t1, t2 = h1 // 3, h2 // 3
    far1 = tris[t1, (h1 % 3 + 2) % 3]
    far2 = tris[t2, (h2 % 3 + 2) % 3]
    reliable = ~sliver_mask(verts, tris, 1e-3 * tol)
    flat = ((np.abs(np.einsum("ij,ij->i", n[t1], verts[far2]) + d[t1]) <= tol) | (
        np.abs(np.einsum("ij,ij->i", n[t2], verts[far1]) + d[t2]) <= tol)) & (
        np.einsum("ij,ij->i", n[t1], n[t2]) > 0) & reliable[t1] & reliable[t2]
    p = verts[tris]

    def admit(s, f):
        dist = np.abs(np.einsum("ikj,ij->ik", p[s], n[f]) + d[f, None]).max(axis=1)
        cos = np.einsum("ij,ij->i", n[s], n[f])
        return (dist <= tol) & (~reliable[s] | (cos > JOIN_COS))

    a, b = np.concatenate([t1, t2]), np.concatenate([t2, t1])
    face = np.full(nt, -1, dtype=np.int64)
    while True:  # rounds of seeding: what the faces left behind seeds the next ones
        free = reliable & (face < 0)
        if not free.any():
            break
        e = flat & free[t1] & free[t2]
        comp = connected_components(nt, t1[e], t2[e])
        idx = np.flatnonzero(free)
        o = idx[np.lexsort((-area[idx], comp[idx]))]
        seeds = o[np.r_[True, comp[o][1:] != comp[o][:-1]]]
        face[seeds] = seeds
        face = _grow_faces(verts, tris, n, d, a, b, face, admit)
    rest = face < 0
    face[rest] = np.flatnonzero(rest)
    return face


def face_planes(verts, tris, tri_face, nf, origin, centre):
    """(nf, 4) plane (unit n, d) of every face. n is the direction of the face's area
    vector (its triangles' summed, which its loop's equals); d makes the cone of the face
    about any point as big as its triangles' cones: |A| (n.o + d) = -sum of a_t.(x_t - o)
    (a_t, x_t: a triangle's area vector and centroid; o, per triangle, its cell's first
    vertex, against cancellation). That is the face's plane when the face is planar, and
    keeps cell volumes from faces exact when it bends below the tolerance. A face of
    degenerate triangles only (no area vector) gets the plane through its first triangle
    facing away from ``centre`` (per triangle: its cell's centroid)."""
    p = verts[tris] - origin[:, None, :]
    av = 0.5 * np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    area_vec = np.zeros((nf, 3))
    np.add.at(area_vec, tri_face, av)
    moment = np.bincount(tri_face, weights=np.einsum("ij,ij->i", av, p.mean(axis=1)), minlength=nf)
    o = np.zeros((nf, 3))
    o[tri_face] = origin  # one origin per face: its triangles share a cell
    size = np.linalg.norm(area_vec, axis=1)
    flat = size == 0
    n = area_vec / np.where(flat, 1.0, size)[:, None]
    d = -moment / np.where(flat, 1.0, size) - np.einsum("ij,ij->i", n, o)
    if flat.any():
        first = np.zeros(nf, dtype=np.int64)
        first[tri_face[::-1]] = np.arange(len(tris))[::-1]
        t = first[flat]
        q = verts[tris[t]]
        e = q[:, 1] - q[:, 0]
        e /= np.maximum(np.linalg.norm(e, axis=1, keepdims=True), 1e-300)
        r = q.mean(axis=1) - centre[t]
        r -= np.einsum("ij,ij->i", r, e)[:, None] * e
        n[flat] = r / np.maximum(np.linalg.norm(r, axis=1, keepdims=True), 1e-300)
        d[flat] = -np.einsum("ij,ij->i", n[flat], q.mean(axis=1))
    return np.column_stack([n, d])


def boundary_loops(tris: np.ndarray, tri_face: np.ndarray, nf: int, n_verts: int):
    """Boundary loop of every face: its half-edges whose twin lies in another face, chained
    start to end, ordered at once by list ranking (pointer jumping). Returns (offsets,
    loops, simple): ``simple[f]`` is False where the boundary is not one simple cycle (a
    vertex where it pinches, a break, or several cycles); such loops are not valid."""
    h1, h2 = manifold_edge_pairs(tris, n_verts)
    inner = np.zeros(3 * len(tris), dtype=bool)
    same = tri_face[h1 // 3] == tri_face[h2 // 3]
    inner[h1[same]] = inner[h2[same]] = True
    h = np.flatnonzero(~inner)  # a non-manifold edge counts as boundary: checked below
    lf = tri_face[h // 3]
    ls = tris.reshape(-1)[h]
    le = tris[h // 3, (h % 3 + 1) % 3]
    o = np.lexsort((ls, lf))
    lf, ls, le = lf[o], ls[o], le[o]
    key = lf * n_verts + ls
    bad = np.zeros(nf, dtype=bool)
    bad[lf[1:][key[1:] == key[:-1]]] = True  # a vertex the boundary passes twice
    nxt = np.minimum(np.searchsorted(key, lf * n_verts + le), max(len(key) - 1, 0))
    broken = key[nxt] != lf * n_verts + le
    bad[lf[broken]] = True
    head = np.searchsorted(lf, lf)  # each face's chain starts at its first half-edge
    stop = (np.arange(len(lf)) == head) | broken
    jump = np.where(stop, np.arange(len(lf)), nxt)
    dist = np.where(stop, 0, 1)
    for _ in range(int(np.ceil(np.log2(max(len(lf), 2)))) + 1):  # pointer jumping rounds
        dist = dist + dist[jump]
        jump = jump[jump]
    bad[lf[jump != head]] = True  # a second cycle never reaches the head
    length = np.bincount(lf, minlength=nf)
    bad |= length < 3
    rank = (length[lf] - dist) % np.maximum(length[lf], 1)
    order = np.lexsort((rank, lf))
    lo = np.searchsorted(lf[order], np.arange(nf + 1))
    return lo, ls[order], ~bad


# ---- the result -----------------------------------------------------------------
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
    hull_volume: float = 0.0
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
        return {
            "tets": int(self.n_tets),
            "boundary_faces": int(self.n_boundary),
            "aux_cells": int(self.n_cells),
            "aux_faces_mean": round(self.faces_per_cell, 3),
            "cuts": int(self.cuts),
            "merged_cells": int(self.merged_cells),
            "exterior": self.exterior_kind,
            "exterior_volume": float(self.exterior_volume),
            "hull_volume": float(self.hull_volume),
            "candidates": int(self.candidates),
            "seed": int(self.seed),
            "seconds": round(float(self.seconds), 3),
        }

    def to_arrays(self) -> dict:
        out = {}
        for f in fields(self):
            v = getattr(self, f.name)
            out[f.name] = np.asarray(v) if not isinstance(v, str) else np.array(v)
        return out

    @classmethod
    def from_arrays(cls, d: dict) -> "Convexification":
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


def _pair_join(key_a: np.ndarray, key_b: np.ndarray):
    """All index pairs (i, j) with key_a[i] == key_b[j] (a vectorised equi-join)."""
    ob = np.argsort(key_b, kind="stable")
    kb = key_b[ob]
    lo = np.searchsorted(kb, key_a, side="left")
    hi = np.searchsorted(kb, key_a, side="right")
    cnt = hi - lo
    i = np.repeat(np.arange(len(key_a)), cnt)
    start = np.repeat(lo, cnt)
    within = np.arange(len(i)) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    return i, ob[start + within]


def face_polygons_2d(conv_verts, loop_offsets, loops, faces, origin, u, w):
    """Padded 2D polygons of the given faces, in the plane frame (origin, u, w) per row."""
    offs = np.concatenate([[0], np.cumsum(loop_offsets[faces + 1] - loop_offsets[faces])])
    # gather the loops of the selected faces without a Python loop
    cnt = loop_offsets[faces + 1] - loop_offsets[faces]
    flat = np.repeat(loop_offsets[faces], cnt) + (np.arange(cnt.sum()) - np.repeat(offs[:-1], cnt))
    idx = loops[flat]
    pad = _pad(offs, idx)
    p = conv_verts[pad] - origin[:, None, :]
    return np.stack([np.einsum("rkj,rj->rk", p, u), np.einsum("rkj,rj->rk", p, w)], axis=-1)


def _buckets(*lengths):
    """Rows grouped by the power-of-two size class of their polygon lengths, so padding
    to the longest polygon stays local (a loop over a few size classes)."""
    key = np.zeros(len(lengths[0]), dtype=np.int64)
    for ln in lengths:
        key = key * 64 + np.ceil(np.log2(np.maximum(ln, 1))).astype(np.int64)
    for k in np.unique(key):
        yield np.flatnonzero(key == k)


def face_tri_overlap(verts, lo, loops, faces, origin, u, w, tri2):
    """Area of face polygon ∩ triangle per row (triangles given in the same 2D frame)."""
    out = np.zeros(len(faces))
    for sel in _buckets(lo[faces + 1] - lo[faces]):
        poly = face_polygons_2d(verts, lo, loops, faces[sel], origin[sel], u[sel], w[sel])
        out[sel] = convex_overlap_area(poly, tri2[sel])
    return out


def face_face_overlap(verts, lo, loops, fa, fb, origin, u, w):
    """Area of face fa[i] ∩ face fb[i]; the shorter loop clips the longer one."""
    out = np.zeros(len(fa))
    la, lb = lo[fa + 1] - lo[fa], lo[fb + 1] - lo[fb]
    big, small = np.where(la >= lb, fa, fb), np.where(la >= lb, fb, fa)
    for sel in _buckets(np.maximum(la, lb), np.minimum(la, lb)):
        pa = face_polygons_2d(verts, lo, loops, big[sel], origin[sel], u[sel], w[sel])
        pb = face_polygons_2d(verts, lo, loops, small[sel], origin[sel], u[sel], w[sel])
        out[sel] = convex_overlap_area(pa, pb)
    return out


def build_convexification(mesh, ext, cells, *, cut_base, n_cuts, seconds, candidates, seed, rejected, stuck, tol,
                          cut_planes, absorbed, snap_tol=None, merged=0):
    """Assemble the Convexification from the cells' labelled triangle meshes. ``snap_tol``:
    the distance within which the cutting loop snapped vertices onto a cutting plane."""
    if snap_tol is None:
        snap_tol = 1e-4 * tol
    b = ext.n_boundary
    scal = dict(
        n_tets=mesh.n_tets, n_boundary=b, cuts=n_cuts, rejected_cuts=rejected, stuck_cells=stuck, merged_cells=merged,
        seconds=seconds,
        exterior_volume=ext.volume, hull_volume=ext.container_volume, mesh_volume=mesh.volume,
        exterior_kind=ext.kind, candidates=candidates, seed=seed,
    )
    if not cells:
        return _empty_result(mesh, ext, **scal)
    nv = np.array([len(c[0]) for c in cells])
    nt = np.array([len(c[1]) for c in cells])
    vo = np.concatenate([[0], np.cumsum(nv)])
    to = np.concatenate([[0], np.cumsum(nt)])
    verts = np.concatenate([c[0] for c in cells])
    tris = np.concatenate([c[1] for c in cells]) + np.repeat(vo[:-1], nt)[:, None]
    labels = np.concatenate([c[2] for c in cells])
    tri_cell = np.repeat(np.arange(len(cells)), nt)
    tn, td, tarea = triangle_planes(verts, tris)

    # faces: planar discs of each cell's triangles; labels are seed triangles, so the
    # faces come sorted by cell
    lab = planar_faces(verts, tris, tol)
    _, tri_face = np.unique(lab, return_inverse=True)
    nf = int(tri_face.max()) + 1
    lo, face_loops, simple = boundary_loops(tris, tri_face.reshape(-1), nf, len(verts))
    if not simple.all():
        # planar_faces grows discs, so this is a safety net: a face whose boundary is not
        # one simple cycle is split into its triangles, each with its own exact loop
        lab = np.where(simple[tri_face.reshape(-1)], lab, np.arange(len(tris)))
        _, tri_face = np.unique(lab, return_inverse=True)
        nf = int(tri_face.max()) + 1
        lo, face_loops, simple = boundary_loops(tris, tri_face.reshape(-1), nf, len(verts))
    tri_face = tri_face.reshape(-1)
    face_cell = np.zeros(nf, dtype=np.int64)
    face_cell[tri_face] = tri_cell
    fo = np.searchsorted(face_cell, np.arange(len(cells) + 1))
    face_area = np.bincount(tri_face, weights=tarea, minlength=nf)
    centre = np.add.reduceat(verts, vo[:-1], axis=0) / nv[:, None]
    planes = face_planes(verts, tris, tri_face, nf, verts[vo[:-1]][tri_cell], centre[tri_cell])
    fn = planes[:, :3]

    # provenance: labels say which boundary triangles, container faces and cuts a face may
    # touch; the areas are measured geometrically (manifold3d may relabel faces lying in a
    # cutting plane as the cut, so labels alone are not trusted for areas)
    from .exterior import connected_components

    kind = np.where(labels < b, BOUNDARY, np.where(labels < cut_base, HULL if ext.kind == "hull" else BOX, CUT))
    n_cut_ids = len(cut_planes)
    cut_id = np.where(kind == CUT, (labels - cut_base) // 2, 0)
    ab_c = np.repeat(np.arange(n_cut_ids), [len(x) for x in absorbed]) if n_cut_ids else np.zeros(0, np.int64)
    ab_l = np.concatenate(absorbed).astype(np.int64) if n_cut_ids else np.zeros(0, np.int64)
    # cuts through faces of earlier coplanar cuts share their plane: one group
    m_cut = (ab_l >= cut_base) & (ab_l < INTERNAL_LABEL)
    group = connected_components(n_cut_ids, ab_c[m_cut], (ab_l[m_cut] - cut_base) // 2)
    tri_group = np.where(kind == CUT, group[cut_id] if n_cut_ids else 0, -1)
    cm = kind == CUT
    # side of each cut triangle in its group's frame: the label's parity says below (odd) or
    # above (even) its own cut's plane, whose normal may be opposite the group's
    gn = cut_planes[:, :3] if n_cut_ids else np.zeros((0, 3))  # group id = a member cut id
    below_c = (labels[cm] - cut_base) % 2 == 1
    same = np.einsum("ij,ij->i", cut_planes[cut_id[cm], :3], gn[tri_group[cm]]) > 0 if cm.any() else np.zeros(0, bool)
    fgs = np.unique(np.stack([tri_face[cm], tri_group[cm], (below_c == same).astype(np.int64)], axis=1),
                    axis=0).reshape(-1, 3)
    fg = np.unique(fgs[:, :2], axis=0).reshape(-1, 2)

    # boundary contacts: labelled pieces, plus a geometric fill where labels fall short
    ck, b_ov = boundary_contacts(mesh, verts, tris, labels, tri_face, b, cut_base, cut_planes,
                                 ext.container_planes, ext.scale, snap_tol)
    cf, ct = ck[:, 0], ck[:, 1]
    keep = b_ov > 1e-9 * face_area[cf]
    cf, ct, b_ov = cf[keep], ct[keep], b_ov[keep]
    key = ct * len(cells) + face_cell[cf]
    ukey, inv = np.unique(key, return_inverse=True)
    c_area = np.bincount(inv.reshape(-1), weights=b_ov) if len(b_ov) else np.zeros(0)
    c_tri, c_cell = ukey // len(cells), ukey % len(cells)

    # cut interfaces: faces in the same cut plane group with opposite normals. Two sides of
    # the same cut are pieces of one polygon in one plane. Across different cuts of a group
    # the planes coincide only where a cut absorbed an earlier one's face; elsewhere they may
    # be a tolerance apart with thin wedge cells between them, so such a pair counts only
    # when each face lies on the other's plane up to the snapping.
    fgsc = np.unique(np.stack([tri_face[cm], tri_group[cm], (below_c == same).astype(np.int64), cut_id[cm]],
                              axis=1), axis=0).reshape(-1, 4)
    # a face belongs to a cut only when it lies in that plane: a sliver labelled with a cut
    # may have joined a face of another plane (planar_faces gives slivers to a neighbour)
    if len(fgsc):
        fgsc = fgsc[np.abs(np.einsum("ij,ij->i", fn[fgsc[:, 0]], cut_planes[fgsc[:, 3], :3])) > 1 - 1e-6]
    below, above = fgsc[fgsc[:, 2] == 1], fgsc[fgsc[:, 2] == 0]
    ia, ib = _pair_join(below[:, 1], above[:, 1])
    fa, fb, ida, idb, grp_ab = below[ia, 0], above[ib, 0], below[ia, 3], above[ib, 3], below[ia, 1]
    ok = face_cell[fa] != face_cell[fb]
    fa, fb, ida, idb, grp_ab = fa[ok], fb[ok], ida[ok], idb[ok], grp_ab[ok]
    other = ida != idb
    if other.any():
        near = np.ones(len(fa), dtype=bool)
        for f_, id_ in ((fb, ida), (fa, idb)):  # each face against the other's cut plane
            cnt = lo[f_[other] + 1] - lo[f_[other]]
            row = np.repeat(np.arange(int(other.sum())), cnt)
            flat = np.repeat(lo[f_[other]], cnt) + (np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt))
            pl = cut_planes[id_[other]][row]
            dv = np.abs(np.einsum("ij,ij->i", verts[face_loops[flat]], pl[:, :3]) + pl[:, 3])
            far = np.zeros(int(other.sum()))
            np.maximum.at(far, row, dv)
            near[np.flatnonzero(other)] &= far <= 4 * snap_tol
        fa, fb, ida, idb, grp_ab, other = fa[near], fb[near], ida[near], idb[near], grp_ab[near], other[near]
    # each row's overlap from the triangles of fa in cut ida against those of fb in cut idb:
    # a face joining parts of two nearly coplanar cuts touches other cells with each part,
    # so whole face polygons would count the cells across one part on the other part too.
    # Measured in the plane of cut ida (a sliver's own plane is noise), its normal turned to
    # the group's: from the face below (fa) to the face above (fb).
    gp = cut_planes[ida] if len(ida) else np.zeros((0, 4))
    gp = gp * np.where(np.einsum("ij,ij->i", gp[:, :3], gn[grp_ab]) < 0, -1.0, 1.0)[:, None]
    ctri = np.flatnonzero(cm)
    tkey = tri_face[ctri] * max(n_cut_ids, 1) + cut_id[ctri]
    o = np.argsort(tkey, kind="stable")
    ctri, tkey = ctri[o], tkey[o]
    ka, kb = fa * max(n_cut_ids, 1) + ida, fb * max(n_cut_ids, 1) + idb
    sa, sb = np.searchsorted(tkey, ka), np.searchsorted(tkey, kb)
    na, nb = np.searchsorted(tkey, ka, side="right") - sa, np.searchsorted(tkey, kb, side="right") - sb
    cnt = na * nb
    row = np.repeat(np.arange(len(fa)), cnt)
    within = np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    ta, tb = ctri[sa[row] + within // nb[row]], ctri[sb[row] + within % nb[row]]
    # only triangle pairs whose boxes meet can overlap (most pairs of two big faces do not)
    tlo, thi = verts[tris].min(axis=1), verts[tris].max(axis=1)
    meet = np.all((np.minimum(thi[ta], thi[tb]) - np.maximum(tlo[ta], tlo[tb])) >= -tol, axis=1)
    row, ta, tb = row[meet], ta[meet], tb[meet]
    gu, gw = plane_basis(gp[row, :3]) if len(row) else (np.zeros((0, 3)), np.zeros((0, 3)))
    org = -gp[row, 3:4] * gp[row, :3]

    def _in_plane(t):
        rel = verts[tris[t]] - org[:, None, :]
        return np.stack([np.einsum("rkj,rj->rk", rel, gu), np.einsum("rkj,rj->rk", rel, gw)], axis=-1)

    ov_row = np.bincount(row, weights=convex_overlap_area(_in_plane(ta), _in_plane(tb)), minlength=len(fa))
    # one row per face pair: areas summed over its cut combinations (disjoint triangle sets),
    # the plane from a shared cut where there is one (it is the pair's plane exactly)
    o = np.lexsort((other, fb, fa))
    fa, fb, gp, ov_row = fa[o], fb[o], gp[o], ov_row[o]
    first = np.r_[True, (fa[1:] != fa[:-1]) | (fb[1:] != fb[:-1])] if len(fa) else np.zeros(0, bool)
    ov = np.add.reduceat(ov_row, np.flatnonzero(first)) if len(fa) else np.zeros(0)
    fa, fb, gp = fa[first], fb[first], gp[first]
    keep = ov > 1e-9 * np.minimum(face_area[fa], face_area[fb])
    fa, fb, ov, gp = fa[keep], fb[keep], ov[keep], gp[keep]
    ca, cb = face_cell[fa], face_cell[fb]
    ckey = ca * len(cells) + cb
    ucp, cfirst, cinv = np.unique(ckey, return_index=True, return_inverse=True)
    cut_area = np.bincount(cinv.reshape(-1), weights=ov) if len(ov) else np.zeros(0)
    cut_pairs = np.stack([ucp // len(cells), ucp % len(cells)], axis=1) if len(ucp) else np.zeros((0, 2), np.int64)
    cut_planes_out = gp[cfirst] if len(ucp) else np.zeros((0, 4))

    # face parts: boundary, container, cut (both directions)
    ctm = (kind == HULL) | (kind == BOX)
    hk = np.unique(np.stack([tri_face[ctm], labels[ctm] - b], axis=1), axis=0, return_inverse=True)
    h_rows, h_inv = hk[0].reshape(-1, 2), hk[1].reshape(-1)
    h_area = np.bincount(h_inv, weights=tarea[ctm]) if len(h_inv) else np.zeros(0)
    p_face = np.concatenate([cf, h_rows[:, 0], fa, fb])
    p_kind = np.concatenate([np.full(len(cf), BOUNDARY), np.full(len(h_rows), HULL if ext.kind == "hull" else BOX),
                             np.full(2 * len(fa), CUT)]).astype(np.int8)
    p_ref = np.concatenate([ct, h_rows[:, 1], face_cell[fb], face_cell[fa]])
    p_area = np.concatenate([b_ov, h_area, ov, ov])
    po = np.argsort(p_face, kind="stable")
    p_face, p_kind, p_ref, p_area = p_face[po], p_kind[po], p_ref[po], p_area[po]
    part_offsets = np.searchsorted(p_face, np.arange(nf + 1))
    # face kind: the parts' common kind, or MIXED
    kmin = np.full(nf, 127, dtype=np.int64)
    kmax = np.full(nf, -1, dtype=np.int64)
    np.minimum.at(kmin, p_face, p_kind)
    np.maximum.at(kmax, p_face, p_kind)
    face_kind = np.where(kmin == kmax, kmin, MIXED).astype(np.int8)
    is_b = p_kind == BOUNDARY
    part_tet = np.where(is_b, mesh.boundary_tet[np.where(is_b, p_ref, 0)], -1)
    part_local = np.where(is_b, mesh.boundary_local[np.where(is_b, p_ref, 0)], -1)

    # volumes about each cell's first vertex (no cancellation far from the origin)
    o = verts[vo[:-1]][tri_cell]
    q = verts[tris] - o[:, None, :]
    cv = np.einsum("ij,ij->i", np.cross(q[:, 0], q[:, 1]), q[:, 2]) / 6.0
    return Convexification(
        verts=verts, cell_vert_offsets=vo, cell_face_offsets=fo, cell_tri_offsets=to, tris=tris,
        tri_label=labels, tri_face=tri_face, face_loop_offsets=lo, face_loops=face_loops, face_planes=planes,
        face_cell=face_cell, face_kind=face_kind, face_area=face_area, part_offsets=part_offsets,
        part_kind=p_kind, part_ref=p_ref, part_tet=part_tet, part_local=part_local, part_area=p_area,
        contact_tri=c_tri, contact_cell=c_cell, contact_area=c_area,
        contact_tet=mesh.boundary_tet[c_tri], contact_local=mesh.boundary_local[c_tri],
        cut_pairs=cut_pairs, cut_planes=cut_planes_out, cut_area=cut_area,
        container_planes=np.asarray(ext.container_planes, dtype=np.float64),
        cell_volume=np.bincount(tri_cell, weights=cv, minlength=len(cells)), **scal,
    )
