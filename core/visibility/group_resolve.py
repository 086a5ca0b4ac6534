"""Exact order inside the cyclic groups that hold imaginary cells.

MPVO over tets + imaginary cells orders a cell B behind a face of a convex imaginary cell C
before every cell F in front of any other face of C: "all behind before all in front". A
ray from the eye only needs B before F when it crosses both faces, i.e. when the two faces'
projections from the eye overlap. Chained over many large imaginary cells, the transitive
relation closes cycles that no ray sees, and the strongly connected groups can hold most of
a mesh although its tets have no cycle.

Per view, for the groups that contain imaginary cells (never drawn), this module eliminates
the imaginary cells from the group's graph: edges X -> C -> Y become X -> Y only where the
face of C shared with X (behind) and the face shared with Y (in front) overlap on screen.
Every edge keeps the polygon on each of its ends (the face it leaves and the face it
enters), so eliminating a neighbour later tests that neighbour's own faces; any ray's chain
of cells survives elimination, so the reduced graph keeps every constraint a ray imposes
(a superset: polygons are whole faces and boundary triangles, the pairwise test ignores
longer chains). Imaginary cells are eliminated in rounds, each an independent set of cells
with locally the fewest in x out pairs, all pair tests of a round vectorised. What still
cycles among the real cells afterwards is returned as (smaller) groups for the exact
per-pixel fallback; everything else of the group gets a topological order in place.

Polygons (``FaceGeometry``): the mesh's boundary triangles (a tet-imaginary contact is
crossed inside its triangle) and the imaginary cells' faces (a cut between two cells inside
each cell's face that lists the other as a part). Unknown polygons (extra interfaces, faces
not found) count as overlapping everything: conservative.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..graph import pair_join, condensation_order, gather_ranges
from ..convexify.result import CUT
from .sortgraph import IMAGINARY_IMAGINARY, TET_IMAGINARY, SortGraph, face_planes

MAX_ROUNDS = 256     # elimination rounds per view; cells left keep their edges (conservative)
WINDOW_CAP = 12     # vertices of a ray window; larger ones are replaced by their bounding box
OVERLAP_RTOL = 1e-9  # polygons closer than this (relative to their size) count as overlapping
_CHUNK = 1 << 22     # floats per vectorised pair-test chunk


@dataclass(frozen=True, eq=False)
class FaceGeometry:
    """Planar convex polygons of a sort graph's interfaces.

    poly_ptr (P+1,), poly_xyz (V, 3): polygon p's vertices are
    poly_xyz[poly_ptr[p]:poly_ptr[p+1]] (boundary triangles first, then imaginary faces);
    poly_plane (P, 4): unit normal and offset; if_poly (e, 2): the polygon on the src side
    and on the dst side of every interface, -1 where unknown or not needed (a tet's side)."""

    poly_ptr: np.ndarray
    poly_xyz: np.ndarray
    poly_plane: np.ndarray
    if_poly: np.ndarray
    scale: float


def _clip_step(P: np.ndarray, cnt: np.ndarray, nrm: np.ndarray, off: np.ndarray):
    """One Sutherland-Hodgman step: convex polygons P (k, w, dim) padded by repeating their
    last vertex, counts cnt (k,), clipped to the half-spaces nrm . p + off <= 0 (rows of
    nrm (k, dim), off (k,); a zero normal keeps everything). Returns (P, cnt)."""
    k, w = P.shape[:2]
    slot = np.arange(w)[None, :]
    valid = slot < cnt[:, None]
    dist = np.einsum("kwi,ki->kw", P, nrm) + off[:, None]
    inside = dist <= 0
    nxt = np.where(slot + 1 < cnt[:, None], slot + 1, 0)
    dn = np.take_along_axis(dist, nxt, axis=1)
    Pn = np.take_along_axis(P, nxt[..., None], axis=1)
    in_n = np.take_along_axis(inside, nxt, axis=1)
    emit = np.stack([valid & inside, valid & (inside != in_n)], axis=2).reshape(k, 2 * w)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.nan_to_num(np.clip(dist / (dist - dn), 0.0, 1.0))
    vals = np.stack([P, P + t[..., None] * (Pn - P)], axis=2).reshape(k, 2 * w, P.shape[2])
    pos = np.cumsum(emit, axis=1) - 1
    cnt = emit.sum(axis=1)
    out = np.zeros((k, max(int(cnt.max()) if k else 0, 1), P.shape[2]))
    r, c = np.nonzero(emit)
    out[r, pos[r, c]] = vals[r, c]
    last = out[np.arange(k), np.maximum(cnt - 1, 0)]
    out = np.where((np.arange(out.shape[1])[None, :] >= cnt[:, None])[..., None], last[:, None, :], out)
    return out, cnt


def _clip_many(P: np.ndarray, cnt: np.ndarray, n_planes: np.ndarray, plane_of):
    """Clip each polygon i by its planes j < n_planes[i] (``plane_of(rows, j)`` gives
    (normals, offsets) of plane j for polygon rows), one plane slot at a time over the
    polygons that still have one (sorted by plane count, so they are a prefix)."""
    order = np.argsort(-n_planes, kind="stable")
    P, cnt, npl = P[order], cnt[order], n_planes[order]
    for j in range(int(npl.max()) if len(npl) else 0):
        h = int(np.searchsorted(-npl, -j, side="left"))  # rows with npl > j
        if h == 0:
            break
        Q, c = _clip_step(P[:h], cnt[:h], *plane_of(order[:h], j))
        w = max(Q.shape[1], int(cnt[h:].max()) if h < len(cnt) else 1)
        P = _pad(P[:, :w], w) if P.shape[1] < w else P[:, :w]
        P[:h], cnt[:h] = _pad(Q, w), c
    back = np.empty_like(order)
    back[order] = np.arange(len(order))
    return P[back], cnt[back]


def _by_width(cnt: np.ndarray):
    """Index sets of polygons of similar size (less padding): counts up to 8, 16, 32, ..."""
    edges = [0, 8, 16, 32, 64, 1 << 62]
    return [np.flatnonzero((cnt > lo) & (cnt <= hi)) for lo, hi in zip(edges[:-1], edges[1:])]


def clip_to_cells(P: np.ndarray, cnt: np.ndarray, cells: np.ndarray, conv, eps: float):
    """Clip convex planar polygons to convex imaginary cells (every face plane of the cell,
    pushed out by eps). P (k, w, 3) vertices padded by repeating the last one, cnt (k,),
    cells (k,). Only planes that cut a polygon are applied (most leave it whole). Returns a
    list of (index, P, cnt) blocks of similar width; a polygon left with fewer than three
    vertices keeps its input (conservative)."""
    planes = np.asarray(conv.face_planes, np.float64).reshape(-1, 4)
    off = np.asarray(conv.cell_face_offsets, np.int64)
    nf = off[cells + 1] - off[cells]
    # (polygon, plane) pairs whose plane has a vertex of the polygon outside it
    rows = np.repeat(np.arange(len(P)), nf)
    pid = gather_ranges(off, cells)
    cut = np.zeros(len(rows), bool)
    step = 1 << 18
    for i in range(0, len(rows), step):  # chunks of pairs
        r, q = rows[i:i + step], pid[i:i + step]
        d = np.einsum("kwi,ki->kw", P[r], planes[q, :3]) + planes[q, 3:4] - eps
        cut[i:i + step] = (d > 0).any(axis=1)
    rows, pid = rows[cut], pid[cut]
    n_cut = np.bincount(rows, minlength=len(P))
    rank = np.arange(len(rows)) - np.repeat(np.cumsum(n_cut) - n_cut, n_cut)
    table = np.zeros((len(P), max(int(n_cut.max()) if len(P) else 0, 1)), np.int64)
    table[rows, rank] = pid
    blocks = []
    for idx in _by_width(cnt):
        if not len(idx):
            continue
        w = int(cnt[idx].max())
        P0, c0 = P[idx, :w], cnt[idx]
        pl = lambda r, j: (planes[table[idx[r], j], :3], planes[table[idx[r], j], 3] - eps)
        Q, c = _clip_many(P0.copy(), c0.copy(), n_cut[idx], pl)
        bad = c < 3
        w = max(Q.shape[1], P0.shape[1])
        Q, P0 = _pad(Q, w), _pad(P0, w)
        Q[bad], c = P0[bad], np.where(bad, c0, c)
        blocks.append((idx, Q, c))
    return blocks


def _loops_padded(verts, off, loops, faces, rtol: float = 1e-9):
    """(k, w, 3) padded vertex loops of ``faces`` without (nearly) collinear or repeated
    vertices, and their counts (k,)."""
    cnt = off[faces + 1] - off[faces]
    idx = gather_ranges(off, faces)
    X = verts[loops[idx]]
    start = np.repeat(np.cumsum(cnt) - cnt, cnt)
    local = np.arange(len(idx)) - start
    n_of = np.repeat(cnt, cnt)
    prv = start + (local - 1) % n_of
    nxt = start + (local + 1) % n_of
    cr = np.linalg.norm(np.cross(X - X[prv], X[nxt] - X), axis=1)
    ln = np.linalg.norm(X - X[prv], axis=1) * np.linalg.norm(X[nxt] - X, axis=1)
    keep = cr > rtol * np.maximum(ln, 1e-300)
    row = np.repeat(np.arange(len(faces)), cnt)
    few = np.bincount(row[keep], minlength=len(faces)) < 3
    keep |= few[row]  # degenerate after dropping: keep the loop as it is
    new = np.bincount(row[keep], minlength=len(faces))
    w = max(int(new.max()) if len(new) else 1, 1)
    pos = (np.cumsum(keep) - 1) - np.repeat(np.cumsum(new) - new, cnt)
    out = np.zeros((len(faces), w, 3))
    out[row[keep], pos[keep]] = X[keep]
    last = out[np.arange(len(faces)), np.maximum(new - 1, 0)]
    out = np.where((np.arange(w)[None, :] >= new[:, None])[..., None], last[:, None, :], out)
    return out, new


def face_geometry(mesh, conv, graph: SortGraph) -> FaceGeometry:
    """Interface polygons of ``graph`` built by ``build_sort_graph(mesh, conv)``: per
    contact its boundary triangle clipped to the imaginary cell, per cut the first cell's
    face clipped to the second cell (both: where a ray can cross from one into the other)."""
    m, e = graph.n_tets, graph.n_interfaces
    a = int(conv.n_cells)
    scale = float(np.linalg.norm(mesh.bounds[1] - mesh.bounds[0])) or 1.0
    eps = 1e-6 * scale
    bf = np.asarray(mesh.boundary_faces, np.int64)
    loop_off = np.asarray(conv.face_loop_offsets, np.int64)
    loops = np.asarray(conv.face_loops, np.int64)
    n_faces = len(loop_off) - 1
    verts = np.asarray(conv.verts, np.float64).reshape(-1, 3)
    if_poly = np.full((e, 2), -1, np.int64)
    polys, counts, planes = [], [], []
    # tet-imaginary contacts, in contact order (build_sort_graph keeps it)
    ct = np.asarray(conv.contact_tri, np.int64)
    cc = np.asarray(conv.contact_cell, np.int64)
    ti = np.flatnonzero(graph.kind == TET_IMAGINARY)
    if len(ct) and len(ti) == len(ct) and np.array_equal(graph.dst[ti], m + cc):
        blocks = clip_to_cells(mesh.points[bf[ct]].astype(np.float64), np.full(len(ct), 3), cc, conv, eps)
        pl = face_planes(mesh.points, bf[ct])
        for idx, P, cnt in blocks:
            polys.append(P), counts.append(cnt), planes.append(pl[idx])
            if_poly[ti[idx], 1] = sum(len(c) for c in counts[:-1]) + np.arange(len(idx))
    # cuts: the face of the first cell that lists the second as a CUT part, clipped to it
    ii = np.flatnonzero(graph.kind == IMAGINARY_IMAGINARY)
    cp = np.asarray(conv.cut_pairs, np.int64).reshape(-1, 2)
    if len(cp) and len(ii) == len(cp) and np.array_equal(graph.src[ii], m + cp[:, 0]):
        poff = np.asarray(conv.part_offsets, np.int64)
        part_face = np.repeat(np.arange(n_faces), np.diff(poff))
        cut = np.asarray(conv.part_kind) == CUT
        key = np.asarray(conv.face_cell, np.int64)[part_face[cut]] * a + np.asarray(conv.part_ref, np.int64)[cut]
        face = part_face[cut]
        srt = np.argsort(key, kind="stable")
        key, face = key[srt], face[srt]
        unique = np.r_[key[1:] != key[:-1], True] & np.r_[True, key[1:] != key[:-1]]
        q = cp[:, 0] * a + cp[:, 1]
        i = np.minimum(np.searchsorted(key, q), max(len(key) - 1, 0))
        found = np.flatnonzero((key[i] == q) & unique[i]) if len(key) else np.zeros(0, np.int64)
        if len(found):
            P, cnt = _loops_padded(verts, loop_off, loops, face[i[found]])
            pl = np.asarray(conv.cut_planes, np.float64).reshape(-1, 4)[found]
            pl = pl / np.linalg.norm(pl[:, :3], axis=1, keepdims=True)
            for idx, Q, c in clip_to_cells(P, cnt, cp[found[:, None], 1].ravel(), conv, eps):
                base = sum(len(x) for x in counts)
                polys.append(Q), counts.append(c), planes.append(pl[idx])
                if_poly[ii[found[idx]], 0] = if_poly[ii[found[idx]], 1] = base + np.arange(len(idx))
    xyz = [Pk[np.arange(Pk.shape[1])[None, :] < ck[:, None]] for Pk, ck in zip(polys, counts)]  # a few blocks
    counts = np.concatenate(counts) if counts else np.zeros(0, np.int64)
    poly_ptr = np.zeros(len(counts) + 1, np.int64)
    np.cumsum(counts, out=poly_ptr[1:])
    poly_xyz = np.concatenate(xyz) if xyz else np.zeros((0, 3))
    poly_plane = np.concatenate(planes) if planes else np.zeros((0, 4))
    return FaceGeometry(poly_ptr, poly_xyz, poly_plane, if_poly, scale)


def graph_face_geometry(graph: SortGraph) -> FaceGeometry | None:
    """The FaceGeometry of a graph from ``build_sort_graph(mesh, conv)``, built on first
    use; None for a graph without a convexification (or loaded from arrays)."""
    geo = graph.__dict__.get("_face_geometry")
    if geo is None and "_face_geometry_source" in graph.__dict__:
        geo = graph.__dict__["_face_geometry"] = face_geometry(*graph.__dict__.pop("_face_geometry_source"), graph)
    return geo


# ---- the pair test -----------------------------------------------------------------
def _basis(w: np.ndarray):
    """(k, 3) unit vectors u, v perpendicular to the unit rows of w."""
    helper = np.zeros_like(w)
    x_ok = np.abs(w[:, 0]) < 0.9
    helper[x_ok, 0] = 1.0
    helper[~x_ok, 1] = 1.0
    u = np.cross(w, helper)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return u, np.cross(w, u)


def _gather(geo: FaceGeometry, p: np.ndarray, k: int) -> np.ndarray:
    """(len(p), k, 3) vertices of polygons p, padded by repeating the last vertex."""
    st = geo.poly_ptr[p]
    cnt = geo.poly_ptr[p + 1] - st
    idx = st[:, None] + np.minimum(np.arange(k)[None, :], cnt[:, None] - 1)
    return geo.poly_xyz[idx]


def _sat_separated(A: np.ndarray, B: np.ndarray, tol: np.ndarray) -> np.ndarray:
    """(k,) True where convex 2-D polygons A (k, na, 2) and B (k, nb, 2) are separated by
    more than tol (k,) along one of their edge normals (padding gives zero edges)."""
    def normals(P):
        e = np.roll(P, -1, axis=1) - P
        return np.stack([-e[..., 1], e[..., 0]], axis=-1)

    ax = np.concatenate([normals(A), normals(B)], axis=1)  # (k, na + nb, 2)
    ln = np.linalg.norm(ax, axis=2)
    pa = np.einsum("kad,kpd->kap", ax, A)
    pb = np.einsum("kad,kpd->kap", ax, B)
    gap = np.maximum(pb.min(axis=2) - pa.max(axis=2), pa.min(axis=2) - pb.max(axis=2))
    with np.errstate(invalid="ignore", divide="ignore"):
        gap = np.where(ln > 0, gap / np.where(ln > 0, ln, 1.0), -np.inf)
    return (gap > tol[:, None]).any(axis=1)


def faces_overlap(geo: FaceGeometry, back: np.ndarray, front: np.ndarray, eye=None, direction=None) -> np.ndarray:
    """(k,) whether some ray of the view can cross polygon ``front[i]`` and polygon
    ``back[i]`` (polygon ids; -1 unknown: True). Conservative: True when in doubt
    (a polygon at or behind the eye, a face seen edge-on, gaps under OVERLAP_RTOL)."""
    back = np.asarray(back, np.int64)
    front = np.asarray(front, np.int64)
    out = np.ones(len(back), bool)
    known = np.flatnonzero((back >= 0) & (front >= 0))
    if not len(known):
        return out
    cnt = geo.poly_ptr[1:] - geo.poly_ptr[:-1]
    kk = np.maximum(cnt[back[known]], cnt[front[known]])
    by = known[np.argsort(kk, kind="stable")]  # similar sizes share a chunk (less padding)
    kk = np.maximum(cnt[back[by]], cnt[front[by]])
    i = 0
    while i < len(by):
        k = int(kk[min(len(by) - 1, i + 1023)])  # the chunk's largest polygon (sorted)
        step = max(1, min(len(by) - i, _CHUNK // (8 * k * k)))
        sel = by[i:i + step]
        k = int(kk[i + step - 1])
        out[sel] = ~_separated(geo, back[sel], front[sel], k, eye, direction)
        i += step
    return out


def _separated(geo, back, front, k, eye, direction):
    A, B = _gather(geo, back, k), _gather(geo, front, k)
    if direction is not None:
        w = np.broadcast_to(np.asarray(direction, float) / np.linalg.norm(direction), (len(back), 3))
        u, v = _basis(np.ascontiguousarray(w))
        a2 = np.stack([np.einsum("kpi,ki->kp", A, u), np.einsum("kpi,ki->kp", A, v)], axis=-1)
        b2 = np.stack([np.einsum("kpi,ki->kp", B, u), np.einsum("kpi,ki->kp", B, v)], axis=-1)
        doubt = np.zeros(len(back), bool)
    else:
        # central projection along the front face's normal turned away from the eye: the
        # front face lies at depth h > 0, and the cell behind it (with its other faces)
        # deeper; vertices of a (superset) polygon at or behind the eye leave it in doubt
        E = np.asarray(eye, float)
        pl = geo.poly_plane[front]
        sd = pl[:, :3] @ E + pl[:, 3]
        w = -np.sign(sd)[:, None] * pl[:, :3]
        u, v = _basis(w)
        ra, rb = A - E, B - E
        da, db = np.einsum("kpi,ki->kp", ra, w), np.einsum("kpi,ki->kp", rb, w)
        near = 1e-9 * geo.scale
        doubt = (np.abs(sd) <= near) | (da.min(axis=1) <= near) | (db.min(axis=1) <= near)
        da, db = np.maximum(da, near), np.maximum(db, near)
        a2 = np.stack([np.einsum("kpi,ki->kp", ra, u) / da, np.einsum("kpi,ki->kp", ra, v) / da], axis=-1)
        b2 = np.stack([np.einsum("kpi,ki->kp", rb, u) / db, np.einsum("kpi,ki->kp", rb, v) / db], axis=-1)
    lo = np.minimum(a2.min(axis=1), b2.min(axis=1))
    hi = np.maximum(a2.max(axis=1), b2.max(axis=1))
    tol = OVERLAP_RTOL * np.max(hi - lo, axis=1)
    box_gap = np.maximum(b2.min(axis=1) - a2.max(axis=1), a2.min(axis=1) - b2.max(axis=1)).max(axis=1)
    sep = box_gap > tol
    test = np.flatnonzero(~sep & ~doubt)
    if len(test):
        sep[test] = _sat_separated(a2[test], b2[test], tol[test])
    return sep & ~doubt


# ---- exact ray windows ------------------------------------------------------------------
def view_projection(geo: FaceGeometry, polys: np.ndarray, eye=None, direction=None):
    """A map of 3-D points to 2-D ray coordinates that is one to one on rays for all of
    ``polys`` (orthographic: the plane across ``direction``; perspective: a central
    projection onto a plane in front of the eye that all their vertices lie in front of),
    or None when no such plane is found (the eye among them)."""
    if direction is not None:
        w = np.asarray(direction, float)
        w = w / np.linalg.norm(w)
        u, v = _basis(w[None])
        return lambda X: np.stack([X @ u[0], X @ v[0]], axis=-1)
    E = np.asarray(eye, float)
    p = polys[polys >= 0]
    idx = gather_ranges(geo.poly_ptr, np.unique(p))
    X = geo.poly_xyz[idx] - E
    if not len(X):
        return None
    w = X.mean(axis=0)
    if not np.linalg.norm(w) > 0:
        return None
    w /= np.linalg.norm(w)
    dmin = float((X @ w).min())
    dist = np.linalg.norm(X, axis=1)
    if not dmin > 0.02 * float(dist.max()):  # within a cone narrower than about 177 degrees
        return None
    u, v = _basis(w[None])
    u, v = u[0], v[0]

    def project(Y):
        R = Y - E
        d = R @ w
        return np.stack([(R @ u) / d, (R @ v) / d], axis=-1)

    return project


def _signed_area(W, cnt):
    x, y = W[..., 0], W[..., 1]
    return 0.5 * (x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y).sum(axis=1)


def clip_windows(A: np.ndarray, ca: np.ndarray, B: np.ndarray, cb: np.ndarray, cap: int = WINDOW_CAP):
    """Intersections of convex 2-D polygons A (k, wa, 2) and B (k, wb, 2), padded by
    repeating their last vertex (either orientation). Returns (C (k, w, 2), cc (k,), area
    (k,)); a result with more than ``cap`` vertices is replaced by its bounding box (a
    superset). Pairs of similar size are clipped together (less padding)."""
    k = len(A)
    parts = [i for i in _by_width(np.maximum(ca, cb)) if len(i)]
    if len(parts) > 1:
        res = [_clip_windows(A[i, :int(ca[i].max())], ca[i], B[i, :int(cb[i].max())], cb[i], cap) for i in parts]
        w = max(r[0].shape[1] for r in res)
        C = np.zeros((k, w, 2))
        cc, area = np.zeros(k, np.int64), np.zeros(k)
        for i, (Ci, ci, ai) in zip(parts, res):  # a few size classes
            C[i], cc[i], area[i] = _pad(Ci, w), ci, ai
        return C, cc, area
    return _clip_windows(A, ca, B, cb, cap)


def _box_windows(P: np.ndarray, cnt: np.ndarray, cap: int):
    """Windows with more than ``cap`` vertices replaced by their bounding boxes."""
    big = cnt > cap
    if big.any():
        lo, hi = P[big].min(axis=1), P[big].max(axis=1)
        box = np.stack([lo, np.stack([hi[:, 0], lo[:, 1]], 1), hi, np.stack([lo[:, 0], hi[:, 1]], 1)], axis=1)
        P = _pad(P, cap)[:, :cap].copy()
        P[big, :4], P[big, 4:] = box, hi[:, None, :]
        cnt = np.where(big, 4, cnt)
    return P[:, :max(int(cnt.max()) if len(cnt) else 1, 1)], cnt


def _clip_windows(A, ca, B, cb, cap):
    k = len(A)
    orient = np.sign(_signed_area(B, cb))

    def edge(rows, j):  # B's edge j as a half-plane, normal pointing out of B
        e0 = B[rows, j]
        e1 = B[rows, np.where(j + 1 < cb[rows], j + 1, 0)]
        nrm = -np.stack([-(e1 - e0)[:, 1], (e1 - e0)[:, 0]], axis=1) * orient[rows, None]
        return nrm, -np.einsum("ki,ki->k", nrm, e0)

    P, cnt = _clip_many(A.copy(), ca.copy(), np.where(orient != 0, cb, 0), edge)
    area = np.where(orient != 0, np.abs(_signed_area(P, cnt)), 0.0)  # B without area: empty
    P, cnt = _box_windows(P, cnt, cap)  # keep windows small (more rays: conservative)
    return P, cnt, area


def _pad(W, w):
    if W.shape[1] >= w:
        return W
    return np.concatenate([W, np.repeat(W[:, -1:], w - W.shape[1], axis=1)], axis=1)


def eliminate_with_windows(n: int, imaginary: np.ndarray, src, dst, ps, pd, geo: FaceGeometry, project,
                           max_rounds: int = MAX_ROUNDS, trace: list | None = None):
    """Eliminate the ``imaginary`` (n,) bool nodes from the edges src -> dst (behind -> in
    front) keeping, per edge, its window: the rays (2-D, ``project``) along which its two
    cells follow each other. Initially the projection of the interface polygon (ps / pd,
    -1: every ray); eliminating C turns X -> C -> Y into X -> Y over the intersection of
    the two windows, dropped where empty: since C is convex, a ray crosses its face to X
    after its face to Y exactly when it lies in both. Returns (src, dst, cells left)."""
    src, dst = np.asarray(src, np.int64), np.asarray(dst, np.int64)
    pid = np.where(imaginary[dst], pd, ps)  # the interface's polygon (both sides are one)
    touch = imaginary[src] | imaginary[dst]
    real_s, real_d = src[~touch], dst[~touch]
    src, dst, pid = src[touch], dst[touch], pid[touch]
    # windows: projected polygons; unknown ones cover every ray (a box around all)
    cnt_all = geo.poly_ptr[1:] - geo.poly_ptr[:-1]
    w = int(cnt_all[pid[pid >= 0]].max()) if (pid >= 0).any() else 3
    W = project(_gather(geo, np.maximum(pid, 0), w)) if len(pid) else np.zeros((0, w, 2))
    Wc = np.where(pid >= 0, cnt_all[np.maximum(pid, 0)], 4)
    if (pid < 0).any():
        known = W[pid >= 0].reshape(-1, 2)
        lo = known.min(axis=0) - 1e6 if len(known) else np.full(2, -1e12)
        hi = known.max(axis=0) + 1e6 if len(known) else np.full(2, 1e12)
        box = np.array([lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]])
        W = _pad(W, 4)
        W[pid < 0] = _pad(box[None], W.shape[1])[0]
    W, Wc = _box_windows(W, Wc, WINDOW_CAP)
    span = float(np.ptp(W.reshape(-1, 2), axis=0).max()) if len(W) else 1.0
    min_area = (1e-9 * span) ** 2
    alive = imaginary.copy()
    ids = np.arange(n, dtype=np.int64)
    for _ in range(max_rounds):
        live = np.zeros(n, bool)
        live[src] = live[dst] = True
        alive &= live
        if not alive.any():
            break
        indeg = np.bincount(dst, minlength=n).astype(np.int64)
        outdeg = np.bincount(src, minlength=n).astype(np.int64)
        key = indeg * outdeg * n + ids
        both = alive[src] & alive[dst]
        nb = np.full(n, np.iinfo(np.int64).max)
        np.minimum.at(nb, src[both], key[dst[both]])
        np.minimum.at(nb, dst[both], key[src[both]])
        sel = alive & (key < nb)
        e_in = np.flatnonzero(sel[dst])
        e_out = np.flatnonzero(sel[src])
        i, j = pair_join(dst[e_in], src[e_out])
        a, c = e_in[i], e_out[j]
        keep = src[a] != dst[c]
        a, c = a[keep], c[keep]
        lo_in, hi_in = W[e_in].min(axis=1), W[e_in].max(axis=1)  # window boxes: a cheap first test
        lo_out, hi_out = W[e_out].min(axis=1), W[e_out].max(axis=1)
        ia, ic = i[keep], j[keep]
        meet = np.all((lo_in[ia] <= hi_out[ic]) & (lo_out[ic] <= hi_in[ia]), axis=1)
        a, c = a[meet], c[meet]
        new_s, new_d = src[a], dst[c]
        NW, nc, area = clip_windows(W[a], Wc[a], W[c], Wc[c])
        ok = area > min_area
        new_s, new_d, NW, nc = new_s[ok], new_d[ok], NW[ok], nc[ok]
        if trace is not None:
            trace.append(dict(cells=int(sel.sum()), pairs=len(a), kept=int(ok.sum()), edges=len(src),
                              width=int(W.shape[1])))
        rest = ~(sel[src] | sel[dst])
        fin = ~(alive[new_s] & ~sel[new_s]) & ~(alive[new_d] & ~sel[new_d])  # both ends real now
        real_s, real_d = np.r_[real_s, new_s[fin]], np.r_[real_d, new_d[fin]]
        width = max(W.shape[1], NW.shape[1])
        src, dst = np.r_[src[rest], new_s[~fin]], np.r_[dst[rest], new_d[~fin]]
        W = np.concatenate([_pad(W[rest], width), _pad(NW[~fin], width)])
        Wc = np.r_[Wc[rest], nc[~fin]]
        alive[sel] = False
        if len(real_s) > 1:  # real edges need no window: one copy each
            u = np.unique(real_s * n + real_d)
            real_s, real_d = u // n, u % n
    left = np.zeros(n, bool)
    left[src[alive[src]]] = left[dst[alive[dst]]] = True
    return np.r_[real_s, src], np.r_[real_d, dst], int(left.sum())


# ---- elimination by face pairs (fallback: the eye among the faces) --------------------
def _dedupe(src, dst, ps, pd):
    if len(src) < 2:
        return src, dst, ps, pd
    o = np.lexsort((pd, ps, dst, src))
    src, dst, ps, pd = src[o], dst[o], ps[o], pd[o]
    new = np.r_[True, (src[1:] != src[:-1]) | (dst[1:] != dst[:-1]) | (ps[1:] != ps[:-1]) | (pd[1:] != pd[:-1])]
    return src[new], dst[new], ps[new], pd[new]


def eliminate_imaginary(n: int, imaginary: np.ndarray, src, dst, ps, pd, geo: FaceGeometry, eye=None,
                        direction=None, max_rounds: int = MAX_ROUNDS):
    """Eliminate the ``imaginary`` (n,) bool nodes from the edges src -> dst (behind ->
    in front; ps/pd the polygon on each end). Returns the remaining edges (src, dst, ps,
    pd) and the number of imaginary nodes that kept their edges (rounds ran out)."""
    alive = imaginary.copy()
    norm = lambda s_, d_, a_, b_: _dedupe(s_, d_, np.where(imaginary[s_], a_, -1), np.where(imaginary[d_], b_, -1))
    src, dst, ps, pd = norm(src, dst, ps, pd)
    ids = np.arange(n, dtype=np.int64)
    for _ in range(max_rounds):
        touched = alive[src] | alive[dst]
        live = np.zeros(n, bool)
        live[src[touched]] = live[dst[touched]] = True
        alive &= live  # cells without edges are done
        if not alive.any():
            break
        indeg = np.bincount(dst, minlength=n).astype(np.int64)
        outdeg = np.bincount(src, minlength=n).astype(np.int64)
        key = indeg * outdeg * n + ids  # fewest new pairs first, unique
        both = alive[src] & alive[dst]
        nb = np.full(n, np.iinfo(np.int64).max)
        np.minimum.at(nb, src[both], key[dst[both]])
        np.minimum.at(nb, dst[both], key[src[both]])
        sel = alive & (key < nb)  # an independent set: no two selected cells share an edge
        e_in = np.flatnonzero(sel[dst])
        e_out = np.flatnonzero(sel[src])
        i, j = pair_join(dst[e_in], src[e_out])
        a, c = e_in[i], e_out[j]
        keep = src[a] != dst[c]  # X -> C -> X: no ray crosses a convex cell X twice
        a, c = a[keep], c[keep]
        ok = faces_overlap(geo, pd[a], ps[c], eye, direction)
        a, c = a[ok], c[ok]
        rest = ~(sel[src] | sel[dst])
        src, dst, ps, pd = norm(np.r_[src[rest], src[a]], np.r_[dst[rest], dst[c]],
                                np.r_[ps[rest], ps[a]], np.r_[pd[rest], pd[c]])
        alive[sel] = False
    left = np.zeros(n, bool)
    left[src[alive[src]]] = left[dst[alive[dst]]] = True
    return src, dst, ps, pd, int(left.sum())


def resolve_groups(graph: SortGraph, s: np.ndarray, seq: np.ndarray, node_groups: list, eye=None, direction=None):
    """Reorder the groups of ``node_groups`` that hold imaginary cells and at least two tets.

    s (e,): the view's interface orientation (mpvo.orient); seq (n,): all nodes back to
    front with every group contiguous. Returns (seq, groups): the new node order and the
    groups still cyclic (node arrays, contiguous in seq). Without face geometry
    (``graph_face_geometry``) nothing changes."""
    if not node_groups:
        return seq, node_groups
    geo = graph_face_geometry(graph)
    if geo is None:
        return seq, node_groups
    from ..camera import view_vector

    kind, v = view_vector(eye, direction)
    eye, direction = (v, None) if kind == "eye" else (None, v)
    m, n = graph.n_tets, graph.n_nodes
    sel = [g for g in node_groups if (g >= m).any() and np.count_nonzero(g < m) >= 2]
    if not sel:
        return seq, node_groups
    kept = [g for g in node_groups if not ((g >= m).any() and np.count_nonzero(g < m) >= 2)]
    nodes = np.concatenate(sel).astype(np.int64)
    gid = np.full(n, -1, np.int64)
    gid[nodes] = np.repeat(np.arange(len(sel)), [len(g) for g in sel])
    loc = np.full(n, -1, np.int64)
    loc[nodes] = np.arange(len(nodes))
    # the interfaces inside each group, oriented behind -> in front
    ptr, iface, other, is_src = graph.csr
    h = gather_ranges(ptr, nodes)
    owner = np.repeat(nodes, ptr[nodes + 1] - ptr[nodes])
    h_ok = is_src[h] & (gid[other[h]] == gid[owner])
    e = iface[h][h_ok]
    sv = s[e]
    e, sv = e[sv != 0], sv[sv != 0]
    fwd = sv > 0
    a, b = graph.src[e].astype(np.int64), graph.dst[e].astype(np.int64)
    src, dst = loc[np.where(fwd, a, b)], loc[np.where(fwd, b, a)]
    ps = np.where(fwd, geo.if_poly[e, 0], geo.if_poly[e, 1])
    pd = np.where(fwd, geo.if_poly[e, 1], geo.if_poly[e, 0])
    k = len(nodes)
    project = view_projection(geo, np.r_[ps, pd], eye, direction)
    if project is not None:
        src, dst, _ = eliminate_with_windows(k, nodes >= m, src, dst, ps, pd, geo, project)
    else:
        src, dst, _, _, _ = eliminate_imaginary(k, nodes >= m, src, dst, ps, pd, geo, eye, direction)
    labels, levels = condensation_order(k, src, dst)
    rank = np.empty(int(labels.max()) + 1 if k else 0, np.int64)
    flat = np.concatenate(levels) if levels else np.zeros(0, np.int64)
    rank[flat] = np.arange(len(flat))
    # each group keeps its block of positions in seq; inside it, condensation order
    pos = np.empty(n, np.int64)
    pos[seq] = np.arange(n)
    start = np.array([pos[g].min() for g in sel])  # one value per group
    by = np.lexsort((rank[labels], start[gid[nodes]]))
    seq = seq.copy()
    seq[np.sort(pos[nodes])] = nodes[by]
    size = np.bincount(labels, minlength=len(rank))
    cyc = np.flatnonzero(size > 1)
    lab_sorted = np.argsort(labels, kind="stable")
    first = np.cumsum(size) - size
    groups = [nodes[lab_sorted[first[c]:first[c] + size[c]]].astype(np.int32) for c in cyc]  # per cyclic group
    return seq, kept + groups
