"""Exact order inside the cyclic groups that hold imaginary cells.

MPVO over tets + imaginary cells orders a cell B behind a face of a convex imaginary cell C
before every cell F in front of any other face of C: "all behind before all in front". A
ray from the eye only needs B before F when it crosses both faces. Chained over many large
imaginary cells, the transitive relation closes cycles that no ray sees, and the strongly
connected groups can hold most of a mesh although its tets have no cycle.

Per view, for the groups that contain imaginary cells (never drawn), this module eliminates
the imaginary cells from the group's graph. Every edge carries a ray window: a planar
convex polygon whose view rays (from the eye, or along the direction) are the rays along
which the edge's two cells follow each other; at first the interface polygon itself.
Eliminating C turns X -> C -> Y into X -> Y with the part of one window on the rays through
the other (a clip by the planes through the eye and the other window's edges), dropped where
no ray is left: since C is convex, a ray crosses C's face to X after its face to Y exactly
when it crosses both. Every ray's chain of cells survives, so the reduced graph keeps
every constraint a ray imposes; supersets are used where in doubt (unknown polygons cover
every ray, windows past WINDOW_CAP vertices keep the larger polygon), and windows thinner
than MIN_WINDOW count as empty. Cells are eliminated in rounds, each an independent set
of cells with locally the fewest in x out pairs, all clips of a round vectorised. What
still cycles among the real cells afterwards is returned as (smaller) groups for the exact
per-pixel fallback; the rest of each group gets a topological order in place.

Polygons (``FaceGeometry``, built once per graph on first use): per tet-imaginary contact
its boundary triangle clipped to the imaginary cell, per cut the first cell's face that
lists the second as a part, clipped to the second cell: where a ray can cross from one
cell into the other.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..graph import pair_join, condensation_order, gather_ranges
from ..convexify.result import CUT
from .sortgraph import IMAGINARY_IMAGINARY, TET_IMAGINARY, SortGraph, face_planes

MAX_ROUNDS = 256     # elimination rounds per view; cells left keep their edges (conservative)
MIN_WINDOW = 1e-5   # ray windows narrower than this (relative to the mesh) are empty: the
                    # faces are pushed out by 1e-6 of it, so neighbours overlap in slivers
WINDOW_CAP = 12     # vertices of a ray window; a larger clip result keeps the uncut window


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
        # no unique face (rounding split it, or none lists the other): the cut plane's
        # section of both cells, from a square around the first cell clipped to each
        miss = np.setdiff1d(np.arange(len(cp)), found)
        if len(miss):
            pl = np.asarray(conv.cut_planes, np.float64).reshape(-1, 4)[miss]
            pl = pl / np.linalg.norm(pl[:, :3], axis=1, keepdims=True)
            voff = np.asarray(conv.cell_vert_offsets, np.int64)
            c0 = cp[miss, 0]
            vid = gather_ranges(voff, c0)
            owner = np.repeat(np.arange(len(miss)), voff[c0 + 1] - voff[c0])
            lo = np.full((len(miss), 3), np.inf)
            hi = np.full((len(miss), 3), -np.inf)
            np.minimum.at(lo, owner, verts[vid])
            np.maximum.at(hi, owner, verts[vid])
            ctr, rad = (lo + hi) / 2, np.linalg.norm(hi - lo, axis=1) + eps
            ctr = ctr - (np.einsum("ki,ki->k", ctr, pl[:, :3]) + pl[:, 3])[:, None] * pl[:, :3]
            hu = np.where(np.abs(pl[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]])
            u = np.cross(pl[:, :3], hu)
            u /= np.linalg.norm(u, axis=1, keepdims=True)
            v = np.cross(pl[:, :3], u)
            sq = ctr[:, None] + rad[:, None, None] * np.stack([u + v, v - u, -u - v, u - v], axis=1)
            for idx, Q, c in clip_to_cells(sq, np.full(len(miss), 4), c0, conv, eps):
                blocks = clip_to_cells(Q, c, cp[miss[idx], 1], conv, eps)
                for jdx, R, rc in blocks:
                    base = sum(len(x) for x in counts)
                    polys.append(R), counts.append(rc), planes.append(pl[idx[jdx]])
                    if_poly[ii[miss[idx[jdx]]], 0] = if_poly[ii[miss[idx[jdx]]], 1] = base + np.arange(len(jdx))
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


def _gather(geo: FaceGeometry, p: np.ndarray, k: int) -> np.ndarray:
    """(len(p), k, 3) vertices of polygons p, padded by repeating the last vertex."""
    st = geo.poly_ptr[p]
    cnt = geo.poly_ptr[p + 1] - st
    idx = st[:, None] + np.minimum(np.arange(k)[None, :], cnt[:, None] - 1)
    return geo.poly_xyz[idx]


# ---- exact ray windows ------------------------------------------------------------------
def _cone_planes(W: np.ndarray, cnt: np.ndarray, eye=None, direction=None):
    """Half-spaces (k, w, 4) whose intersection is the set of points on the view's rays
    through the convex polygons W (k, w, 3): planes through the eye (or along the
    direction) and each edge, kept side n . p + d <= 0. A zero row keeps everything
    (padding, or an edge seen end-on)."""
    k, w = W.shape[:2]
    nxt = np.where(np.arange(w)[None, :] + 1 < cnt[:, None], np.arange(w)[None, :] + 1, 0)
    Wn = np.take_along_axis(W, nxt[..., None], axis=1)
    g = W.mean(axis=1, keepdims=True)  # inside the polygon (padding repeats a vertex)
    if direction is not None:
        v = np.asarray(direction, float)
        n = np.cross(Wn - W, np.broadcast_to(v, W.shape))
        side = np.einsum("kwi,kwi->kw", n, g - W)
    else:
        E = np.asarray(eye, float)
        n = np.cross(W - E, Wn - E)
        side = np.einsum("kwi,kwi->kw", n, g - E)
    n = n * -np.sign(side)[..., None]  # the polygon's inside on the kept side
    d = -np.einsum("kwi,kwi->kw", n, W)
    return np.concatenate([n, d[..., None]], axis=2)


def clip_windows(A: np.ndarray, ca: np.ndarray, B: np.ndarray, cb: np.ndarray, eye=None, direction=None,
                 cap: int = None):
    """The part of each convex 3-D polygon A (k, wa, 3) on the view's rays through polygon
    B (k, wb, 3) (both padded by repeating their last vertex): a polygon in A's plane whose
    rays are those through both. Returns (C (k, w, 3), cc (k,), area (k,)); results with
    more than ``cap`` vertices keep A (a superset); width (k,): its area seen along the rays
over its diameter. Pairs of similar size go together."""
    cap = WINDOW_CAP if cap is None else cap
    k = len(A)
    C = np.zeros((k, 1, 3))
    cc, area = np.zeros(k, np.int64), np.zeros(k)
    parts = [i for i in _by_width(np.maximum(ca, cb)) if len(i)]
    out = []
    for i in parts:  # a few size classes
        a_, b_ = A[i, :int(ca[i].max())], B[i, :int(cb[i].max())]
        pl = _cone_planes(b_, cb[i], eye, direction)
        P, c = _clip_many(a_.copy(), ca[i].copy(), cb[i].copy(), lambda r, j: (pl[r, j, :3], pl[r, j, 3]))
        big = c > cap
        if big.any():
            P = _pad(P, a_.shape[1])
            P[big], c = _pad(a_, P.shape[1])[big], np.where(big, ca[i], c)
            P = P[:, :max(int(c.max()), 1)]
        # rays through both: the result's area seen along the rays (B edge-on: none)
        ar = np.where(ray_area(b_, eye, direction) > 0, ray_area(P, eye, direction), 0.0)
        ar = ar / np.maximum(np.linalg.norm(np.ptp(P, axis=1), axis=1), 1e-300)  # a width
        out.append((i, P, c, ar))
    w = max([o[1].shape[1] for o in out] + [1])
    C = np.zeros((k, w, 3))
    for i, P, c, ar in out:
        C[i], cc[i], area[i] = _pad(P, w), c, ar
    return C, cc, area


def ray_area(P: np.ndarray, eye=None, direction=None) -> np.ndarray:
    """(k,) area of padded planar polygons P (k, w, 3) seen along the view's rays: projected
    along the direction, or across the ray to the polygon's centre (perspective)."""
    e1, e2 = P - P[:, :1], np.roll(P, -1, axis=1) - P[:, :1]
    vec = 0.5 * np.cross(e1, e2).sum(axis=1)
    if direction is not None:
        v = np.asarray(direction, float)
        return np.abs(vec @ (v / np.linalg.norm(v)))
    r = P.mean(axis=1) - np.asarray(eye, float)
    return np.abs(np.einsum("ki,ki->k", vec, r)) / np.maximum(np.linalg.norm(r, axis=1), 1e-300)


def _pad(W, w):
    if W.shape[1] >= w:
        return W
    return np.concatenate([W, np.repeat(W[:, -1:], w - W.shape[1], axis=1)], axis=1)


def _cone_axis(W: np.ndarray, eye=None, direction=None):
    """A bounding cone (or cylinder) of each window's rays: axis (k, 3), cos of the half
    angle (k,) (perspective) or centre (k, 3) and radius (k,) across the direction."""
    if direction is not None:
        v = np.asarray(direction, float)
        v = v / np.linalg.norm(v)
        X = W - np.einsum("kwi,i->kw", W, v)[..., None] * v
        c = X.mean(axis=1)
        return c, np.linalg.norm(X - c[:, None], axis=2).max(axis=1)
    U = W - np.asarray(eye, float)
    U = U / np.maximum(np.linalg.norm(U, axis=2, keepdims=True), 1e-300)
    ax = U.sum(axis=1)
    ax = ax / np.maximum(np.linalg.norm(ax, axis=1, keepdims=True), 1e-300)
    return ax, np.einsum("kwi,ki->kw", U, ax).min(axis=1)


def _cones_meet(c1, r1, c2, r2, ortho: bool):
    """Whether two bounding cones (cylinders) may share a ray (conservative)."""
    if ortho:
        return np.linalg.norm(c1 - c2, axis=1) <= r1 + r2 + 1e-12
    a1, a2 = np.arccos(np.clip(r1, -1, 1)), np.arccos(np.clip(r2, -1, 1))
    wide = (a1 > 1.4) | (a2 > 1.4)  # wider than about 80 degrees: no test
    ang = np.arccos(np.clip(np.einsum("ki,ki->k", c1, c2), -1, 1))
    return wide | (ang <= a1 + a2 + 1e-9)


def eliminate_with_windows(n: int, imaginary: np.ndarray, src, dst, ps, pd, geo: FaceGeometry, eye=None,
                           direction=None, max_rounds: int = MAX_ROUNDS, trace: list | None = None):
    """Eliminate the ``imaginary`` (n,) bool nodes from the edges src -> dst (behind -> in
    front) keeping, per edge, its window: a planar polygon whose view rays are those along
    which its two cells follow each other. Initially the interface polygon (ps / pd; -1:
    unknown, the edge is never dropped); eliminating C turns X -> C -> Y into X -> Y with
    the part of one window on the rays through the other, dropped where empty: since C
    is convex, a ray crosses its face to X after its face to Y exactly when it crosses
    both. Works for any eye (also among the cells). Returns (src, dst, cells left)."""
    src, dst = np.asarray(src, np.int64), np.asarray(dst, np.int64)
    pid = np.where(imaginary[dst], pd, ps)  # the interface's polygon (both sides are one)
    touch = imaginary[src] | imaginary[dst]
    real_s, real_d = src[~touch], dst[~touch]
    src, dst, pid = src[touch], dst[touch], pid[touch]
    cnt_all = geo.poly_ptr[1:] - geo.poly_ptr[:-1]
    w = int(cnt_all[pid[pid >= 0]].max()) if (pid >= 0).any() else 3
    W = _gather(geo, np.maximum(pid, 0), w) if len(pid) else np.zeros((0, w, 3))
    Wc = np.where(pid >= 0, cnt_all[np.maximum(pid, 0)], 0)  # 0: unknown, every ray
    min_width = MIN_WINDOW * geo.scale  # thinner: the faces' tolerance, not rays
    ortho = direction is not None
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
        keep = src[e_in[i]] != dst[e_out[j]]  # no ray crosses a convex cell twice
        i, j = i[keep], j[keep]
        ci, ri = _cone_axis(W[e_in], eye, direction)  # bounding cones: a cheap first test
        co, ro = _cone_axis(W[e_out], eye, direction)
        unk = (Wc[e_in][i] == 0) | (Wc[e_out][j] == 0)
        meet = unk | _cones_meet(ci[i], ri[i], co[j], ro[j], ortho)
        a, c = e_in[i[meet]], e_out[j[meet]]
        # the new window: one known window cut to the other's rays (unknown: the other)
        ua, uc = Wc[a] == 0, Wc[c] == 0
        NW = np.zeros((len(a), max(W.shape[1], 1), 3))
        nc = np.zeros(len(a), np.int64)
        ok = np.ones(len(a), bool)
        kn = ~ua & ~uc
        if kn.any():
            X, xc, ar = clip_windows(W[a[kn]], Wc[a[kn]], W[c[kn]], Wc[c[kn]], eye, direction)
            width = max(NW.shape[1], X.shape[1])
            NW = _pad(NW, width)
            NW[kn], nc[kn], ok[kn] = _pad(X, width), xc, ar > min_width
        NW[ua & ~uc], nc[ua & ~uc] = _pad(W[c[ua & ~uc]], NW.shape[1]), Wc[c[ua & ~uc]]
        only_a = ~ua & uc
        NW[only_a], nc[only_a] = _pad(W[a[only_a]], NW.shape[1]), Wc[a[only_a]]
        if trace is not None:
            trace.append(dict(cells=int(sel.sum()), pairs=int(len(i)), tested=int(len(a)), kept=int(ok.sum()),
                              edges=len(src), width=int(W.shape[1])))
        new_s, new_d, NW, nc = src[a][ok], dst[c][ok], NW[ok], nc[ok]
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
    src, dst, _ = eliminate_with_windows(k, nodes >= m, src, dst, ps, pd, geo, eye, direction)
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
