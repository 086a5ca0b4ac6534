"""Exact convexity of closed triangle surfaces, up to a stated uncertainty of their vertices.

A closed surface is convex exactly when no vertex p lies in front of the plane of any of its
triangles (a, b, c): front = ((b - a) x (c - a)) . (p - a) <= 0 (for a convex polytope every
surface triangle lies in a facet, whose plane supports it). Cells are built from rounded
intersections and snapped vertices, so the test allows every vertex to be off by up to
``delta`` (Euclidean): with u, v, w = a - p, b - p, c - p, each moved by at most 2 delta,
front changes by at most

    R = 2 delta (|v x w| + |w x u| + |u x v|) + 4 delta^2 (|u| + |v| + |w|) + 8 delta^3

(the determinant is trilinear in u, v, w), so a pair with front > R cannot be made convex by
such moves. This bound is what makes the test independent of triangle shape: a sliver's plane
is only known to within its vertices' uncertainty, and R grows with the lever arm accordingly.

front > R is decided exactly: front is evaluated in float64 with Shewchuk's static error
bound of orient3d (doubled, for numpy's evaluation order); the pairs within that bound of R
(the few near-degenerate ones) are decided with ``fractions.Fraction`` on the exact binary
values of the coordinates. With delta = 0 the test is exact convexity of the stored cell.
"""
from __future__ import annotations

from fractions import Fraction

import numpy as np

from .. import native
from ..graph import expand_ranges
from .tolerance import ORIENT_ERRBOUND

PAIR_CHUNK = 2_000_000  # (triangle, vertex) pairs per evaluation block


def _front_and_bound(a, b, c, p):
    """front (k,) in float64 and its error bound: det(a - p, b - p, c - p) = -front."""
    u, v, w = a - p, b - p, c - p
    vxw = np.cross(v, w)
    front = -np.einsum("ij,ij->i", u, vxw)
    ab = np.abs
    perm = (ab(u[:, 0]) * (ab(v[:, 1] * w[:, 2]) + ab(v[:, 2] * w[:, 1]))
            + ab(u[:, 1]) * (ab(v[:, 2] * w[:, 0]) + ab(v[:, 0] * w[:, 2]))
            + ab(u[:, 2]) * (ab(v[:, 0] * w[:, 1]) + ab(v[:, 1] * w[:, 0])))
    return front, ORIENT_ERRBOUND * perm, (u, v, w, vxw)


def allowance(u, v, w, vxw, delta: float) -> np.ndarray:
    """R per pair: how far ``front`` can move when every vertex moves by at most ``delta``."""
    if delta == 0:
        return np.zeros(len(u))
    nrm = lambda x: np.linalg.norm(x, axis=1)  # noqa: E731
    cross = nrm(vxw) + nrm(np.cross(w, u)) + nrm(np.cross(u, v))
    # rounded up a little: R is a threshold, its own rounding must not make a pass a failure
    return (2 * delta * cross + 4 * delta ** 2 * (nrm(u) + nrm(v) + nrm(w)) + 8 * delta ** 3) * (1 + 1e-12)


def exact_front(a, b, c, p) -> Fraction:
    """((b - a) x (c - a)) . (p - a) in exact rational arithmetic on the float64 values."""
    a, b, c, p = ([Fraction(float(x)) for x in q] for q in (a, b, c, p))
    e1 = [b[i] - a[i] for i in range(3)]
    e2 = [c[i] - a[i] for i in range(3)]
    e3 = [p[i] - a[i] for i in range(3)]
    n = (e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0])
    return n[0] * e3[0] + n[1] * e3[1] + n[2] * e3[2]


def beyond(a, b, c, p, delta: float = 0.0) -> np.ndarray:
    """(k,) exactly whether p lies in front of triangle (a, b, c) by more than the
    ``delta`` allowance R (see the module text); all arguments (k, 3) float64."""
    front, err, (u, v, w, vxw) = _front_and_bound(a, b, c, p)
    r = allowance(u, v, w, vxw, delta)
    out = front - err > r
    unsure = np.flatnonzero(~out & (front + err > r))
    for i in unsure:  # the few pairs rounding cannot decide
        out[i] = exact_front(a[i], b[i], c[i], p[i]) > Fraction(float(r[i]))
    return out


def surface_violations(verts: np.ndarray, tris: np.ndarray, delta: float = 0.0) -> np.ndarray:
    """Triangles of a closed outward surface with some vertex exactly beyond their plane by
    more than the ``delta`` allowance (empty: convex up to ``delta``)."""
    if not len(tris):
        return np.zeros(0, dtype=np.int64)
    nv = len(verts)
    bad = np.zeros(len(tris), dtype=bool)
    step = max(1, PAIR_CHUNK // max(nv, 1))
    for s in range(0, len(tris), step):  # blocks of triangles against every vertex
        t = np.arange(s, min(s + step, len(tris)))
        tt, vv = np.repeat(t, nv), np.tile(np.arange(nv), len(t))
        q = verts[tris[tt]]
        hit = beyond(q[:, 0], q[:, 1], q[:, 2], verts[vv], delta)
        bad[np.unique(tt[hit])] = True
    return np.flatnonzero(bad)


def is_convex_exact(verts: np.ndarray, tris: np.ndarray, delta: float = 0.0) -> bool:
    return len(surface_violations(verts, tris, delta)) == 0


def cells_beyond(verts, tris, vert_offsets, tri_offsets, delta: float = 0.0) -> np.ndarray:
    """(n,) per cell of a cell complex (``Convexification`` layout: tris index ``verts``,
    cell c owning verts[vo[c]:vo[c+1]] and tris[to[c]:to[c+1]]) whether it fails the test.
    native.cells_beyond runs the same float filter (each cell stopping at its first pair in
    front); the pairs it cannot decide get the exact test here."""
    if native.kernel() == "native":
        res = native.cells_beyond(verts, tris, vert_offsets, tri_offsets, delta, ORIENT_ERRBOUND)
        if res is not None:
            bad, ut, uv = res
            cell = np.searchsorted(np.asarray(tri_offsets), ut, side="right") - 1
            open_ = ~bad[cell]  # cells already failing need no exact test
            ut, uv, cell = ut[open_], uv[open_], cell[open_]
            if len(ut):
                q = np.asarray(verts, np.float64)[np.asarray(tris)[ut]]
                hit = beyond(q[:, 0], q[:, 1], q[:, 2], np.asarray(verts, np.float64)[uv], delta)
                bad[cell[hit]] = True
            return bad
    out = np.zeros(len(vert_offsets) - 1, dtype=bool)
    for tt, vv, cell in cell_tri_vertex_pairs(vert_offsets, tri_offsets):
        q = verts[tris[tt]]
        hit = beyond(q[:, 0], q[:, 1], q[:, 2], verts[vv], delta)
        out[cell[hit]] = True
    return out


def cell_tri_vertex_pairs(vert_offsets, tri_offsets, chunk: int = PAIR_CHUNK):
    """Every (triangle, vertex) pair of each cell of a cell complex, in blocks of about
    ``chunk`` pairs: yields (triangle indices, vertex indices, their cell), each (k,)."""
    tri_cell = np.repeat(np.arange(len(vert_offsets) - 1), np.diff(tri_offsets))
    nv = np.diff(vert_offsets)
    bounds = np.r_[0, np.cumsum(nv[tri_cell])]
    starts = np.r_[0, np.flatnonzero(np.diff(bounds[1:] // chunk)) + 1, len(tri_cell)]
    for s0, s1 in zip(starts[:-1], starts[1:]):  # blocks of pairs, not a loop per cell
        t = np.arange(s0, s1)
        cnt = nv[tri_cell[t]]
        tt = np.repeat(t, cnt)
        yield tt, expand_ranges(vert_offsets[tri_cell[t]], cnt), tri_cell[tt]
