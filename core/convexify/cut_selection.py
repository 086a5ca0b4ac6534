"""Reflex edges of a closed triangle surface and the choice of a cutting plane (paper 6.2).

A candidate plane is the plane of a triangle bordering a reflex edge; its score is the
number of the piece's triangles it crosses (the paper: fewer crossings, fewer cells).
Everything here is vectorised over the piece's triangles and the k candidates.
"""
from __future__ import annotations

import numpy as np

from ..geometry.surfaces import far_vertex_distances
from ..geometry.tolerance import sliver_altitude
from ..geometry.triangles import sliver_mask, triangle_planes


def reflex_edges(verts: np.ndarray, tris: np.ndarray, tol: float):
    """(t1, t2, reflex) for every manifold edge between triangles t1 and t2.

    An edge is reflex (opening angle above 180 degrees inside the piece) when each
    triangle's far vertex lies more than ``tol`` in front of the other's plane; nearly
    coplanar neighbours are not reflex, which is what lets the cutting loop end.
    """
    n, d, _ = triangle_planes(verts, tris)
    t1, t2, s1, s2 = far_vertex_distances(verts, tris, n, d)
    return t1, t2, (s1 > tol) & (s2 > tol)


def score_planes(verts: np.ndarray, tris: np.ndarray, planes: np.ndarray, eps: float,
                 reflex_pts: tuple | None = None):
    """Score (k,) candidate planes (k, 4) on a piece; lower is better, inf = does not cut.

    score = triangles crossed by the plane - bonus, where the bonus counts reflex edges
    lying in the plane (a plane through several reflex edges removes them all at once),
    and planes that split reflex edges come after all others, fewest split first
    (``reflex_pts`` = (a, b) endpoints of the reflex edges, or None for the paper's plain
    crossing count; bench/convexify.py --paper compares the two).
    """
    dist = verts @ planes[:, :3].T + planes[:, 3]  # (n, k)
    dt = dist[tris]  # (t, 3, k)
    crossed = (dt.max(axis=1) > eps) & (dt.min(axis=1) < -eps)
    score = crossed.sum(axis=0).astype(np.float64)
    cuts = (dist > eps).any(axis=0) & (dist < -eps).any(axis=0)
    if reflex_pts is not None:
        a, b = reflex_pts
        da = a @ planes[:, :3].T + planes[:, 3]
        db = b @ planes[:, :3].T + planes[:, 3]
        in_plane = (np.abs(da) <= eps) & (np.abs(db) <= eps)
        score = score - in_plane.sum(axis=0)
        # a plane through a reflex edge's interior leaves a reflex edge on each side, more
        # work for later cuts: such planes rank after every plane that splits none
        split = ((da > eps) & (db < -eps)) | ((da < -eps) & (db > eps))
        score = score + (len(tris) + 1) * split.sum(axis=0)
    score[~cuts] = np.inf
    return score


def convexity_violators(verts: np.ndarray, tris: np.ndarray, tol: float) -> np.ndarray:
    """Triangles with some vertex more than ``tol`` in front of their plane.

    A closed surface without reflex edges is convex unless it is pinched (two convex parts
    sharing only a vertex or an edge); this brute-force check, chunked to bound memory,
    finds the planes that still separate such parts.
    """
    n, d, _ = triangle_planes(verts, tris)
    # a sliver's plane is noise: only triangles with a real altitude can witness a pinch
    solid = ~sliver_mask(verts, tris, sliver_altitude(tol))
    n, d = n[solid], d[solid]
    idx = np.flatnonzero(solid)
    bad = np.zeros(len(idx), dtype=bool)
    step = max(1, 4_000_000 // max(len(verts), 1))
    for s in range(0, len(idx), step):  # chunks of triangles, not a loop per triangle
        dist = verts @ n[s:s + step].T + d[s:s + step]
        bad[s:s + step] = (dist > tol).any(axis=0)
    return idx[bad]
