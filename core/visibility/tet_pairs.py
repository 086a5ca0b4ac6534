"""Exact visibility relation between pairs of tets, and the order it gives a cyclic group.

A cyclic group of the sort is drawn per pixel, and its place in the order is already
fixed by the condensation; inside it, an order is exact when, along every ray, each tet of
the group comes after the one behind it. Two such neighbours along a ray either share a
face (an interface of the graph) or both have a boundary face (only imaginary cells lie
between them). So the group's face interfaces plus the pairwise relation of its boundary
tets order it. For two convex cells with disjoint interiors the pairwise answer is the
same along every ray through both: whether any view ray passes through both (separating
axes of the projections, or planes through the eye and an edge), and which side of a
separating plane of the two tets the viewer is on (a face of either tet or a plane through
an edge of each: the separating axes in 3-D). Only what still cycles (tets that really
cycle, like the pinwheel sample) stays a group. The relation is a superset where in doubt
(tets that interpenetrate, a tet seen from too close to project): both directions, so the
pair stays in a group. ``native.tet_pairs`` is the C version of ``pair_codes``.
"""
from __future__ import annotations

import numpy as np

from .. import native
from ..camera import view_vector
from ..graph import condensation_order, expand_ranges, gather_ranges
from .sortgraph import SortGraph, native_kernel

MAX_GROUP = 1 << 20  # tets per group ordered here (candidate pairs come from a sweep, not all pairs)
REL_TOL = 1e-9     # separations thinner than this (relative to the mesh) count as touching
CHUNK = 1 << 16    # pairs tested at a time

_EDGES = np.array([(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)])
_FACES = np.array([(1, 2, 3), (0, 3, 2), (0, 1, 3), (0, 2, 1)])


def _bounds(X: np.ndarray, eye=None, direction=None):
    """Per tet X (g, 4, 3): a sweep key (g,), a centre (g, k) and a radius (g,) such that
    two tets can only share a view ray when their centres are within the radii's sum
    (orthographic: the projected centroid; perspective: the unit direction from the eye,
    the radius an angle, pi for a tet that holds the eye or is too close to bound)."""
    c = X.mean(axis=1)
    r = np.linalg.norm(X - c[:, None], axis=2).max(axis=1)
    if direction is not None:
        v = np.asarray(direction, float)
        v = v / np.linalg.norm(v)
        q = c - (c @ v)[:, None] * v
    else:
        d = c - np.asarray(eye, float)
        dist = np.linalg.norm(d, axis=1)
        q = d / np.maximum(dist, 1e-300)[:, None]
        r = np.where(dist > r * 1.0001, np.arcsin(np.clip(r / np.maximum(dist, 1e-300), 0, 1)), np.pi)
        # the angle between unit vectors is at least their chord: a chord-space bound
    axis = int(np.argmax(np.ptp(q, axis=0))) if len(q) else 0
    return q[:, axis], q, r


def candidate_pairs(X: np.ndarray, eye=None, direction=None):
    """(i, j) index pairs (i < j in sweep order) of tets X (g, 4, 3) whose bounding
    spheres (cones from the eye) overlap: every pair that can share a view ray."""
    key, q, r = _bounds(X, eye, direction)
    wide = r >= np.pi  # unbounded (the eye in or next to it): paired with every other tet
    w, o = np.flatnonzero(wide), np.flatnonzero(~wide)
    # intervals [key - r, key + r] sorted by their low end: j > i overlaps i while its low
    # end is below i's high end (two centres within r_i + r_j differ by that much in key)
    o = o[np.argsort(key[o] - r[o], kind="stable")]
    key, q, r = key[o], q[o], r[o]
    hi = np.searchsorted(key - r, key + r, side="right")
    if native.kernel() == "native":
        i, j = native.near_pairs(q, r, hi, direction is None)
    else:
        i, j = near_pairs(q, r, hi, direction is None)
    wi = np.repeat(w, len(X))
    wj = np.tile(np.arange(len(X)), len(w))
    keep = (wj != wi) & ~(wide[wj] & (wj < wi))  # each pair once
    return np.concatenate([o[i], wi[keep]]), np.concatenate([o[j], wj[keep]])


def near_pairs(q: np.ndarray, r: np.ndarray, hi: np.ndarray, perspective: bool):
    """(i, j) with i < j < hi[i] whose centres q (g, 3) lie within r_i + r_j (the angle
    between unit directions when ``perspective``): the numpy reference of
    native.near_pairs."""
    start = np.arange(len(q)) + 1
    n = np.maximum(hi - start, 0)
    i = np.repeat(np.arange(len(q)), n)
    j = expand_ranges(start, n)
    if not perspective:
        near = np.linalg.norm(q[i] - q[j], axis=1) <= r[i] + r[j]
    else:
        ang = np.arccos(np.clip(np.einsum("ki,ki->k", q[i], q[j]), -1, 1))
        near = ang <= r[i] + r[j] + 1e-12
    return i[near], j[near]


def share_rays(A: np.ndarray, B: np.ndarray, eye=None, direction=None, tol: float = 0.0) -> np.ndarray:
    """(k,) bool: whether some view ray passes through the interiors of both tets A, B
    (k, 4, 3). Overlaps thinner than ``tol`` count as none. Orthographic: no separating
    axis among the normals of the projected edges. Perspective: no separating plane
    through the eye and an edge, once both tets lie beyond a plane through the eye (else
    True: a superset)."""
    edges = np.concatenate([A[:, _EDGES[:, 1]] - A[:, _EDGES[:, 0]], B[:, _EDGES[:, 1]] - B[:, _EDGES[:, 0]]], axis=1)
    if direction is not None:
        v = np.asarray(direction, float)
        n = np.cross(edges, v)                                   # (k, 12, 3) axes in the image plane
        ok_front = np.ones(len(A), bool)
        pa, pb = np.einsum("kai,kpi->kap", n, A), np.einsum("kai,kpi->kap", n, B)
    else:
        E = np.asarray(eye, float)
        RA, RB = A - E, B - E
        w = (RA.mean(axis=1) / np.maximum(np.linalg.norm(RA.mean(axis=1), axis=1, keepdims=True), 1e-300)
             + RB.mean(axis=1) / np.maximum(np.linalg.norm(RB.mean(axis=1), axis=1, keepdims=True), 1e-300))
        fa, fb = np.einsum("kpi,ki->kp", RA, w), np.einsum("kpi,ki->kp", RB, w)
        ok_front = (fa.min(axis=1) > 0) & (fb.min(axis=1) > 0)  # both project through the eye
        starts = np.concatenate([RA[:, _EDGES[:, 0]], RB[:, _EDGES[:, 0]]], axis=1)
        n = np.cross(starts, edges)                               # planes through the eye and an edge
        pa, pb = np.einsum("kai,kpi->kap", n, RA), np.einsum("kai,kpi->kap", n, RB)
    ln = np.linalg.norm(n, axis=2)
    scale = np.maximum(np.abs(edges).max(axis=2), 1e-300)
    valid = ln > 1e-12 * scale * (1.0 if direction is not None else np.linalg.norm(starts, axis=2) + scale)
    t = tol * ln
    if direction is not None:  # intervals on an axis of the image plane
        apart = (pa.max(axis=2) <= pb.min(axis=2) + t) | (pb.max(axis=2) <= pa.min(axis=2) + t)
    else:  # a plane through the eye: only the sides count (the projection divides by depth)
        amax, amin, bmax, bmin = pa.max(axis=2), pa.min(axis=2), pb.max(axis=2), pb.min(axis=2)
        apart = ((amax <= t) & (bmin >= -t)) | ((bmax <= t) & (amin >= -t))
    separated = (apart & valid).any(axis=1)
    return ~separated | ~ok_front


def _planes(A: np.ndarray, B: np.ndarray):
    """(k, 44, 4) candidate separating planes of tets A, B (k, 4, 3): the 4 face planes of
    each and the 36 planes through an edge of A parallel to an edge of B (unit normals,
    zero rows where degenerate)."""
    fa = np.cross(A[:, _FACES[:, 1]] - A[:, _FACES[:, 0]], A[:, _FACES[:, 2]] - A[:, _FACES[:, 0]])
    fb = np.cross(B[:, _FACES[:, 1]] - B[:, _FACES[:, 0]], B[:, _FACES[:, 2]] - B[:, _FACES[:, 0]])
    ea = A[:, _EDGES[:, 1]] - A[:, _EDGES[:, 0]]
    eb = B[:, _EDGES[:, 1]] - B[:, _EDGES[:, 0]]
    ee = np.cross(ea[:, :, None], eb[:, None, :]).reshape(len(A), 36, 3)
    n = np.concatenate([fa, fb, ee], axis=1)
    p = np.concatenate([A[:, _FACES[:, 0]], B[:, _FACES[:, 0]], np.repeat(A[:, _EDGES[:, 0]], 6, axis=1)], axis=1)
    ln = np.linalg.norm(n, axis=2, keepdims=True)
    ref = np.concatenate([np.abs(ea).max(axis=2), np.abs(eb).max(axis=2)], axis=1).max(axis=1)[:, None, None]
    good = ln > 1e-12 * ref ** 2
    n = np.where(good, n / np.maximum(ln, 1e-300), 0.0)
    return np.concatenate([n, -np.einsum("kci,kci->kc", n, p)[..., None]], axis=2), good[..., 0]


def front_of(A: np.ndarray, B: np.ndarray, eye=None, direction=None, tol: float = 0.0) -> np.ndarray:
    """(k,) int8 for tets A, B (k, 4, 3) that share view rays: +1 when B is in front of A
    (a ray meets B first), -1 when A is, 0 when no plane separates them (they
    interpenetrate) or the best one holds the viewer (no ray crosses it)."""
    pl, good = _planes(A, B)
    da = np.einsum("kci,kpi->kcp", pl[..., :3], A) + pl[..., 3:]
    db = np.einsum("kci,kpi->kcp", pl[..., :3], B) + pl[..., 3:]
    m1 = db.min(axis=2) - da.max(axis=2)  # A on the negative side
    m2 = da.min(axis=2) - db.max(axis=2)  # A on the positive side
    margin = np.where(good, np.maximum(m1, m2), -np.inf)
    # the first plane that separates (any one gives the same answer for disjoint tets),
    # else the one that comes closest (within the tolerance: touching)
    clear = margin >= 0
    best = np.where(clear.any(axis=1), np.argmax(clear, axis=1), np.argmax(margin, axis=1))
    rows = np.arange(len(A))
    sep = margin[rows, best] >= -tol
    below = m1[rows, best] >= m2[rows, best]  # A on the negative side
    flip = np.where(below, 1.0, -1.0)
    # the separating plane lies between the two tets' extremes, not always through p
    mid = np.where(below, da[rows, best].max(axis=1) + db[rows, best].min(axis=1),
                   da[rows, best].min(axis=1) + db[rows, best].max(axis=1)) / 2
    if direction is None:
        s = pl[rows, best, :3] @ np.asarray(eye, float) + pl[rows, best, 3] - mid
    else:
        s = -(pl[rows, best, :3] @ np.asarray(direction, float))
    s = s * flip  # > 0: the viewer is on B's side, B is in front
    return np.where(sep, np.sign(s), 0).astype(np.int8)


def pair_codes(X: np.ndarray, i: np.ndarray, j: np.ndarray, eye=None, direction=None, tol: float = 0.0):
    """(k,) int8 per pair (i, j) of tets X (g, 4, 3): 0 no view ray through both, +1 j is in
    front (a ray meets it first), -1 i is, 2 both orders (no plane separates them). The
    numpy reference of native.tet_pairs."""
    out = np.zeros(len(i), np.int8)
    for a in range(0, len(i), CHUNK):  # bounded memory: (chunk, 44, 8) distances at a time
        ii, jj = i[a:a + CHUNK], j[a:a + CHUNK]
        hit = share_rays(X[ii], X[jj], eye, direction, tol)
        f = front_of(X[ii[hit]], X[jj[hit]], eye, direction, tol)
        out[a + np.flatnonzero(hit)] = np.where(f == 0, 2, f)
    return out


def facing(X: np.ndarray, bmask: np.ndarray, eye=None, direction=None, faces: bool = False):
    """(away, toward) (g,) bool per tet X (g, 4, 3): whether one of its boundary faces (bit l
    of bmask (g,) set: local face l, opposite vertex l) faces away from the viewer (a ray
    leaves the tet through it) or towards the viewer (a ray enters through it). With
    ``faces``: (g, 4) bool, per local face."""
    F = X[:, _FACES]                                              # (g, 4, 3, 3)
    n = np.cross(F[:, :, 1] - F[:, :, 0], F[:, :, 2] - F[:, :, 0])
    inward = np.einsum("gli,gli->gl", n, X - F[:, :, 0]) > 0      # an inverted tet
    if direction is not None:
        s = -(n @ np.asarray(direction, float))
    else:
        s = np.einsum("gli,gli->gl", n, np.asarray(eye, float) - F[:, :, 0])
    s = np.where(inward, -s, s)
    isb = ((np.asarray(bmask, np.uint8)[:, None] >> np.arange(4, dtype=np.uint8)) & 1).astype(bool)
    if faces:
        return (s < 0) & isb, (s > 0) & isb
    return ((s < 0) & isb).any(axis=1), ((s > 0) & isb).any(axis=1)


def face_boxes(X: np.ndarray, away: np.ndarray, toward: np.ndarray, eye=None, direction=None):
    """Projected boxes of each tet's away and toward boundary faces (away, toward (g, 4):
    ``facing(..., faces=True)``), on the image plane of
    native.group_pairs: perspective onto the plane across the mean direction from the eye).
    Returns (proj (g,) bool: the tet projects, every vertex in front of the eye; away box,
    toward box (g, 4): x lo, hi, y lo, hi, inflated by a 1e-9 of the boxes' span; empty
    where the tet has no such face). A ray that leaves one tet through an away face and
    enters another through a toward face lies in both boxes."""
    X = np.asarray(X, float)
    if direction is not None:
        f, R = np.asarray(direction, float), X
    else:
        R = X - np.asarray(eye, float)
        c = R.mean(axis=1)
        ln = np.linalg.norm(c, axis=1)
        f = (c[ln > 0] / ln[ln > 0, None]).sum(axis=0)
    lf = np.linalg.norm(f)
    f = f / lf if lf > 0 else np.array([0.0, 0.0, 1.0])
    t0 = np.array([0.0, 1.0, 0.0]) if abs(f[0]) > 0.6 else np.array([1.0, 0.0, 0.0])
    u = np.cross(f, t0)
    u /= np.linalg.norm(u)
    w = np.cross(f, u)
    if direction is not None:
        P, proj = np.stack([R @ u, R @ w], axis=-1), np.ones(len(X), bool)
    else:
        d = R @ f
        proj = (d > 1e-9 * np.linalg.norm(R, axis=2)).all(axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            P = np.stack([(R @ u) / d, (R @ w) / d], axis=-1)
    proj &= np.isfinite(P).all(axis=(1, 2))
    use = proj & (away | toward).any(axis=1)
    span = float(np.ptp(P[use].reshape(-1, 2), axis=0).max()) if use.any() else 1.0
    eps = 1e-9 * (span if span > 0 else 1.0) + 1e-300
    onface = np.zeros((4, 4), bool)  # onface[l, q]: vertex q lies on local face l
    onface[np.arange(4)[:, None], _FACES] = True

    def box(mask):  # (g, 4): vertices of the faces in mask (g, 4)
        on = (mask[:, :, None] & onface[None]).any(axis=1)[:, :, None]  # (g, 4 vertices, 1)
        lo = np.where(on, P, np.inf).min(axis=1) - eps
        hi = np.where(on, P, -np.inf).max(axis=1) + eps
        return np.stack([lo[:, 0], hi[:, 0], lo[:, 1], hi[:, 1]], axis=1)

    return proj, box(away), box(toward)


def _boxes_meet(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return ((np.maximum(a[:, 0], b[:, 0]) <= np.minimum(a[:, 1], b[:, 1]))
            & (np.maximum(a[:, 2], b[:, 2]) <= np.minimum(a[:, 3], b[:, 3])))


def pair_relation(X: np.ndarray, eye=None, direction=None, tol: float = 0.0, label=None, bmask=None):
    """Edges (behind, front) of the exact visibility relation among tets X (g, 4, 3):
    one per pair that shares a view ray, both directions where no plane separates the
    two (a superset, so such pairs stay together). ``label`` (g,): only pairs of equal
    labels (several groups at once). ``bmask`` (g,): the tets' boundary local faces; then
    only pairs that can follow each other along a ray with imaginary cells between them
    count: the ray leaves the front tet through a boundary face facing away from the viewer
    and enters the back one through a face facing the viewer, so the projected boxes of
    those faces meet; an order is kept only in a direction where they do (native.group_pairs,
    the same relation from a screen-space grid of those boxes, when the kernels run)."""
    if bmask is not None and native.kernel() == "native":
        lab = np.zeros(len(X), np.int32) if label is None else label
        i, j, f = native.group_pairs(X, lab, bmask, eye, direction, tol)
    else:
        i, j = candidate_pairs(X, eye, direction)
        if label is not None:
            same = label[i] == label[j]
            i, j = i[same], j[same]
        if bmask is not None:
            away_f, toward_f = facing(X, bmask, eye, direction, faces=True)
            away, toward = away_f.any(axis=1), toward_f.any(axis=1)
            use = (away[i] & toward[j]) | (away[j] & toward[i])
            i, j = i[use], j[use]
            proj, abox, tbox = face_boxes(X, away_f, toward_f, eye, direction)  # a ray through both faces
            unknown = ~(proj[i] & proj[j])
            lead_i = away[i] & toward[j] & (_boxes_meet(abox[i], tbox[j]) | unknown)  # i in front, across
            lead_j = away[j] & toward[i] & (_boxes_meet(abox[j], tbox[i]) | unknown)
            keep = lead_i | lead_j
            i, j, lead_i, lead_j = i[keep], j[keep], lead_i[keep], lead_j[keep]
        if native.kernel() == "native":
            f = native.tet_pairs(X, i, j, eye, direction, tol)
        else:
            f = pair_codes(X, i, j, eye, direction, tol)
        if bmask is not None:  # the front tet's ray leaves through an away face, the back one's enters
            f = np.where(((f == 1) & ~lead_j) | ((f == -1) & ~lead_i), 0, f)
    both = f == 2
    back = np.concatenate([i[f == 1], j[f == -1], i[both], j[both]])
    front = np.concatenate([j[f == 1], i[f == -1], j[both], i[both]])
    return back, front


def _depth(c: np.ndarray, eye=None, direction=None) -> np.ndarray:
    """(g,) distance of points c (g, 3) from the viewer along the view."""
    if direction is not None:
        return c @ np.asarray(direction, float)
    return np.linalg.norm(c - np.asarray(eye, float), axis=1)


def _inner_edges(graph: SortGraph, s: np.ndarray, t: np.ndarray, loc: np.ndarray):
    """(behind, front) local indices of the interfaces joining two tets of t (loc: node ->
    index in t, -1 elsewhere), oriented for the view (s: mpvo.orient)."""
    ptr, iface, other, is_src = graph.csr
    h = gather_ranges(ptr, t)
    h = h[is_src[h] & (loc[other[h]] >= 0)]
    e = iface[h]
    sv = s[e]
    e, fwd = e[sv != 0], sv[sv != 0] > 0
    a, b = loc[graph.src[e]], loc[graph.dst[e]]
    return np.where(fwd, a, b), np.where(fwd, b, a)


def _pair_inputs(graph: SortGraph, src):
    """(points float64, tolerance, boundary local faces (m,) uint8: bit l for local face l,
    tets (m, 4) int32) of the graph's mesh, kept on the graph: per view only the groups'
    tets are touched."""
    c = graph.__dict__.get("_pair_inputs")
    if c is None:
        pts = np.ascontiguousarray(src.points, np.float64)
        bmask = np.zeros(graph.n_tets, np.uint8)
        np.bitwise_or.at(bmask, src.boundary_tet, (1 << src.boundary_local).astype(np.uint8))
        c = graph.__dict__["_pair_inputs"] = (pts, REL_TOL * (float(np.linalg.norm(np.ptp(pts, axis=0))) or 1.0),
                                              bmask, np.ascontiguousarray(src.tets, np.int32))
    return c


def order_spans(graph: SortGraph, s: np.ndarray, seq: np.ndarray, spans: np.ndarray, eye=None, direction=None,
                with_order: bool = False):
    """order_groups on the compiled path, for groups given as spans (g, 2) of seq (the
    native sort's output: no group arrays are made). Returns (seq, groups still cyclic);
    ``with_order``: also the tets of seq (int64) and the number of groups reordered (two
    or more tets), which the compiled call counts on the way."""
    src = graph.__dict__.get("_tet_source")
    if src is None or not len(spans):
        groups = [seq[a:b] for a, b in spans]
        if not with_order:
            return seq, groups
        return seq, groups, seq[seq < graph.n_tets].astype(np.int64), 0
    kind, v = view_vector(eye, direction)
    eye, direction = (v, None) if kind == "eye" else (None, v)
    pts, tol, bmask, tets32 = _pair_inputs(graph, src)
    sg = s if s.dtype == np.int8 else np.sign(s).astype(np.int8)
    return native_kernel(graph).order_groups(sg, seq, spans, tets32, pts, bmask, eye, direction, tol, with_order)


def order_groups(graph: SortGraph, s: np.ndarray, seq: np.ndarray, node_groups: list, eye=None, direction=None,
                 max_group: int = MAX_GROUP, spans=None):
    """Reorder the tets of each cyclic group of the sort exactly; only what really cycles
    stays a group.

    Along a ray, two tets of a group that follow each other either share a face (an
    interface of the graph, oriented by s (e,), mpvo.orient) or both have a boundary face
    (only imaginary cells lie between them): so those interfaces plus the pairwise
    relation of the group's boundary tets order it (on the numpy path groups of up to
    ``max_group`` tets, larger ones stay as they are; the compiled one has no limit). All groups of a view are done together (edges never
    join two groups). seq (n,): all nodes back to front, each group contiguous. Returns
    (seq, groups): the new order and the groups that still cycle (tet arrays, contiguous
    among the tets of seq). spans (g, 2), optional: each group's [start, end) in seq, when
    the sort knows them (the native one)."""
    src = graph.__dict__.get("_tet_source")
    if not node_groups or src is None:
        return seq, node_groups
    if native.kernel() == "native":  # the same steps in one compiled call (it checks the view)
        if spans is None:
            pos = np.empty(len(seq), np.int64)
            pos[seq] = np.arange(len(seq))
            lens = np.array([len(g) for g in node_groups])
            starts = np.minimum.reduceat(pos[np.concatenate(node_groups)], np.r_[0, np.cumsum(lens)[:-1]])
            spans = np.stack([starts, starts + lens], axis=1)
        return order_spans(graph, s, seq, spans, eye, direction)
    kind, v = view_vector(eye, direction)
    eye, direction = (v, None) if kind == "eye" else (None, v)
    pts, tol, bmask, tets32 = _pair_inputs(graph, src)
    m = graph.n_tets
    nodes = np.concatenate(node_groups).astype(np.int64)
    gi = np.repeat(np.arange(len(node_groups)), [len(g) for g in node_groups])
    tet = nodes < m
    n_tets = np.bincount(gi[tet], minlength=len(node_groups))
    ok = (n_tets >= 2) & (n_tets <= max_group)
    kept = [node_groups[i] for i in np.flatnonzero(~ok)]  # one tet, or too many: as they are
    T, gid = nodes[tet & ok[gi]], gi[tet & ok[gi]]
    if not len(T):
        return seq, kept
    loc = np.full(graph.n_nodes, -1, np.int64)
    loc[T] = np.arange(len(T))
    back, front = _inner_edges(graph, s, T, loc)
    same = gid[back] == gid[front]
    b = np.flatnonzero(bmask[T])
    pb, pf = pair_relation(pts[src.tets[T[b]]], eye, direction, tol, label=gid[b], bmask=bmask[T[b]])
    back, front = np.concatenate([back[same], b[pb]]), np.concatenate([front[same], b[pf]])
    labels, levels = condensation_order(len(T), back, front)
    flat = np.concatenate(levels)
    rank = np.empty(len(flat), np.int64)
    rank[flat] = np.arange(len(flat))
    # inside what still cycles, far to near by centroid: a linear order that breaks the
    # cycles where few rays disagree (the image does not depend on it: drawn per pixel)
    depth = _depth(pts[src.tets[T]].mean(axis=1), eye, direction)
    by = np.lexsort((-depth, rank[labels], gid))
    pos = np.empty(len(seq), np.int64)
    pos[seq] = np.arange(len(seq))
    p = pos[T]
    seq = seq.copy()
    seq[p[np.lexsort((p, gid))]] = T[by]  # each group's tet positions, in the relation's order
    size = np.bincount(labels)
    cyc = np.flatnonzero(size[labels] > 1)
    cyc = cyc[np.argsort(labels[cyc], kind="stable")]
    cut = np.cumsum(size[size > 1])[:-1]
    return seq, kept + (np.split(T[cyc], cut) if len(cyc) else [])
