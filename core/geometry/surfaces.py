"""Topology and measures of closed triangle surfaces: half-edges, manifold and non-manifold
edge pairing, pinched vertices, shells, enclosed volume, winding numbers, coplanar groups.

``Piece`` is the labelled closed surface every stage passes around: (verts (n, 3) float64,
tris (t, 3) int64 outward, labels (t,) int64; what labels mean: ``convexify.labels``).
"""
from __future__ import annotations
from typing import NamedTuple

import numpy as np
from .tolerance import COPLANAR_COS, sliver_altitude
from .. import native
from .triangles import sliver_mask, triangle_planes
from ..graph import connected_components


class Piece(NamedTuple):
    """A closed, outward-oriented triangle surface whose triangles carry labels."""

    verts: np.ndarray   # (n, 3) float64
    tris: np.ndarray    # (t, 3) int64
    labels: np.ndarray  # (t,) int64


def concatenate_pieces(pieces):
    """All pieces' arrays in one: (verts, tris (indices into the joint verts), labels,
    vertex offsets (p+1,), triangle offsets (p+1,), piece of each triangle (t,)).
    Plain (verts, tris, labels) tuples are taken as pieces too."""
    pieces = [Piece(*c) for c in pieces]
    nv = np.array([len(c.verts) for c in pieces])
    nt = np.array([len(c.tris) for c in pieces])
    vo = np.concatenate([[0], np.cumsum(nv)])
    to = np.concatenate([[0], np.cumsum(nt)])
    verts = np.concatenate([c.verts for c in pieces])
    tris = np.concatenate([c.tris for c in pieces]) + np.repeat(vo[:-1], nt)[:, None]
    labels = np.concatenate([c.labels for c in pieces])
    return verts, tris, labels, vo, to, np.repeat(np.arange(len(pieces)), nt)


def edge_keys(tris: np.ndarray):
    """Directed half-edges of triangles: (start, end, triangle, corner), corner = start's slot."""
    t = len(tris)
    start = tris.reshape(-1)
    end = tris[:, [1, 2, 0]].reshape(-1)
    tri = np.repeat(np.arange(t, dtype=np.int64), 3)
    corner = np.tile(np.arange(3, dtype=np.int64), t)
    return start, end, tri, corner


def undirected_edge_groups(start: np.ndarray, end: np.ndarray, n_verts: int):
    """Group half-edges by their undirected edge: (order, new, grp, cnt) where ``order``
    sorts the half-edges by edge, ``new`` marks the first of each group in that order,
    ``grp`` is the group of each sorted half-edge and ``cnt`` the group sizes."""
    key = np.minimum(start, end) * n_verts + np.maximum(start, end)
    order = np.argsort(key, kind="stable")
    sk = key[order]
    new = np.ones(len(sk), dtype=bool)
    new[1:] = sk[1:] != sk[:-1]
    grp = np.cumsum(new) - 1
    return order, new, grp, np.bincount(grp)


def manifold_edge_pairs(tris: np.ndarray, n_verts: int):
    """Pairs of half-edges (h1, h2) forming manifold edges: the undirected edge is used by
    exactly two half-edges running in opposite directions. Half-edge h = 3*tri + corner.
    core/native gives the same pairs in the same order when it runs."""
    if native.kernel() == "native":
        out = native.manifold_edge_pairs(tris, n_verts)
        if out is not None:
            return out
    start, end, _, _ = edge_keys(tris)
    order, new, grp, cnt = undirected_edge_groups(start, end, n_verts)
    first = np.flatnonzero(new)
    two = np.flatnonzero(cnt == 2)
    h1, h2 = order[first[two]], order[first[two] + 1]
    ok = start[h1] == end[h2]  # opposite directions: consistently oriented
    return h1[ok], h2[ok]


def far_vertex_distances(verts: np.ndarray, tris: np.ndarray, n: np.ndarray, d: np.ndarray):
    """Across every manifold edge: (t1, t2, s1, s2), the two triangles and the signed
    distances of each one's far vertex (the corner off the edge) from the other's plane:
    s1 = far vertex of t2 against plane (n, d)[t1], s2 = far vertex of t1 against t2's.
    Both positive: a reflex edge; both near 0: coplanar neighbours."""
    h1, h2 = manifold_edge_pairs(tris, len(verts))
    if native.kernel() == "native" and len(h1):
        out = native.far_vertex_distances(verts, tris, n, d, h1, h2)
        if out is not None:
            return out
    t1, t2 = h1 // 3, h2 // 3
    far1 = tris[t1, (h1 % 3 + 2) % 3]
    far2 = tris[t2, (h2 % 3 + 2) % 3]
    s1 = np.einsum("ij,ij->i", n[t1], verts[far2]) + d[t1]
    s2 = np.einsum("ij,ij->i", n[t2], verts[far1]) + d[t2]
    return t1, t2, s1, s2


def nonmanifold_edge_pairs(verts: np.ndarray, tris: np.ndarray):
    """Pair the half-edges of edges used by more than two triangles (cells touching along
    an edge): sorted by angle around the edge, each triangle pairs with its neighbour on
    the solid side (behind its outward normal), so every pair bounds one solid wedge."""
    n = len(verts)
    start, end, tri, _ = edge_keys(tris)
    lo, hi = np.minimum(start, end), np.maximum(start, end)
    order, new, grp, cnt = undirected_edge_groups(start, end, n)
    sel = cnt[grp] > 2
    if not sel.any():
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    h = order[sel]
    g = grp[sel]
    t = tri[h]
    a, b = verts[lo[h]], verts[hi[h]]
    axis = (b - a) / np.linalg.norm(b - a, axis=1, keepdims=True)
    far = verts[tris[t, (h % 3 + 2) % 3]]
    r = far - a
    r -= np.einsum("ij,ij->i", r, axis)[:, None] * axis
    # a common radial frame per edge: the first triangle's radial direction
    first = np.searchsorted(g, g)
    ref_u = r[first] / np.linalg.norm(r[first], axis=1, keepdims=True)
    ref_w = np.cross(axis, ref_u)
    theta = np.arctan2(np.einsum("ij,ij->i", r, ref_w), np.einsum("ij,ij->i", r, ref_u))
    o = np.lexsort((theta, g))
    h, g, t, r, axis = h[o], g[o], t[o], r[o], axis[o]
    p = verts[tris[t]]
    nrm = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    towards_increasing = np.einsum("ij,ij->i", nrm, np.cross(axis, r)) > 0
    gstart = np.searchsorted(g, g)
    gend = np.searchsorted(g, g, side="right")
    idx = np.arange(len(h))
    prev = np.where(idx == gstart, gend - 1, idx - 1)
    # solid lies towards decreasing angle of such a face: between it and its predecessor
    s = np.flatnonzero(towards_increasing)
    return h[s], h[prev[s]]


def split_nonmanifold_vertices(verts: np.ndarray, tris: np.ndarray):
    """Make a closed triangle surface manifold by giving every fan of triangles around a
    vertex its own copy of that vertex (cells touching along an edge or at a vertex).

    Returns (verts', tris', source_vertex) where source_vertex maps new to old vertices.
    """
    n = len(verts)
    h1, h2 = manifold_edge_pairs(tris, n)
    g1, g2 = nonmanifold_edge_pairs(verts, tris)
    h1, h2 = np.concatenate([h1, g1]), np.concatenate([h2, g2])
    # Wedge w = 3*tri + corner sits at vertex tris[tri, corner]. Across a manifold edge
    # (u -> v in t1, v -> u in t2) the wedges at u and at v of both triangles are one fan.
    t1, c1 = h1 // 3, h1 % 3
    t2, c2 = h2 // 3, h2 % 3
    w_u1 = 3 * t1 + c1            # start of h1 = u
    w_v2 = 3 * t2 + c2            # start of h2 = v
    w_v1 = 3 * t1 + (c1 + 1) % 3  # end of h1 = v
    w_u2 = 3 * t2 + (c2 + 1) % 3  # end of h2 = u
    comp = connected_components(3 * len(tris), np.concatenate([w_u1, w_v1]), np.concatenate([w_u2, w_v2]))
    vert_of_wedge = tris.reshape(-1)
    # one new vertex per (old vertex, fan); the fan containing the vertex's first wedge keeps order stable
    key = np.stack([vert_of_wedge, comp], axis=1)
    uniq, inv = np.unique(key, axis=0, return_inverse=True)
    inv = inv.reshape(-1)
    return verts[uniq[:, 0]], inv.reshape(-1, 3).astype(np.int64), uniq[:, 0]


def surface_volume(verts: np.ndarray, tris: np.ndarray) -> float:
    """Volume enclosed by an outward-oriented closed triangle mesh (divergence theorem),
    taken about the first vertex to avoid cancellation far from the origin (core/native
    computes the same bits when it runs; this numpy code is the reference)."""
    if native.kernel() == "native":
        v = native.surface_volume(verts, tris)
        if v is not None:
            return v
    if len(tris) == 0:
        return 0.0
    p = verts[tris] - verts[tris[0, 0]]
    return float(np.einsum("ij,ij->i", np.cross(p[:, 0], p[:, 1]), p[:, 2]).sum() / 6.0)


def winding_number(verts: np.ndarray, tris: np.ndarray, p: np.ndarray) -> float:
    """Generalised winding number of closed surface (verts, tris) around point p."""
    a, b, c = (verts[tris[:, i]] - p for i in range(3))
    la, lb, lc = (np.linalg.norm(x, axis=1) for x in (a, b, c))
    num = np.einsum("ij,ij->i", a, np.cross(b, c))
    den = la * lb * lc + np.einsum("ij,ij->i", a, b) * lc + np.einsum("ij,ij->i", b, c) * la + np.einsum("ij,ij->i", c, a) * lb
    return float(np.arctan2(num, den).sum() / (2 * np.pi))


def split_shells(verts: np.ndarray, tris: np.ndarray, labels: np.ndarray) -> list:
    """The vertex-connected shells of a triangle mesh as a ``Piece`` each, what
    manifold3d's decompose gives, found in one vectorised pass (decompose copies the whole
    mesh per shell: quadratic on an exterior of thousands of pits)."""
    if len(tris) == 0:
        return []
    comp = connected_components(len(verts), np.concatenate([tris[:, 0], tris[:, 1]]),
                                np.concatenate([tris[:, 1], tris[:, 2]]))
    if comp.max() == 0:  # one shell using every vertex (the usual case): the slicing below is the identity
        return [Piece(verts, np.asarray(tris, dtype=np.int64), labels)]
    tc = comp[tris[:, 0]]
    order = np.argsort(tc, kind="stable")
    bounds = np.flatnonzero(np.r_[True, tc[order][1:] != tc[order][:-1], True])
    out = []
    for s0, s1 in zip(bounds[:-1], bounds[1:]):  # a loop over shells, each sliced once
        sel = order[s0:s1]
        vid, t = np.unique(tris[sel], return_inverse=True)
        out.append(Piece(verts[vid], t.reshape(-1, 3).astype(np.int64), labels[sel]))
    return out


def flat_groups(verts: np.ndarray, tris: np.ndarray, tol: float) -> np.ndarray:
    """Group label per triangle: triangles joined across edges where each one's far vertex
    lies within ``tol`` of the other's plane and the normals agree (coplanar faces of a
    convex surface). Slivers (altitude below tol / 1000) have no reliable plane: each joins
    the neighbouring group whose plane fits its vertices best."""
    n, d, area = triangle_planes(verts, tris)
    t1, t2, s1, s2 = far_vertex_distances(verts, tris, n, d)
    sliver = sliver_mask(verts, tris, sliver_altitude(tol))
    flat = (np.abs(s1) <= tol) & (np.abs(s2) <= tol) & (
        np.einsum("ij,ij->i", n[t1], n[t2]) > COPLANAR_COS) & ~sliver[t1] & ~sliver[t2]
    lab = connected_components(len(tris), t1[flat], t2[flat])
    if not sliver.any():
        return lab
    # group planes from the reliable triangles
    gn = np.zeros((len(tris), 3))
    np.add.at(gn, lab[~sliver], n[~sliver] * area[~sliver, None])
    gc = np.zeros((len(tris), 3))
    np.add.at(gc, lab[~sliver], verts[tris[~sliver]].mean(axis=1) * area[~sliver, None])
    ga = np.bincount(lab[~sliver], weights=area[~sliver], minlength=len(tris))
    ok = ga > 0
    gn[ok] /= np.linalg.norm(gn[ok], axis=1, keepdims=True)
    gc[ok] /= ga[ok, None]
    gd = -np.einsum("ij,ij->i", gn, gc)
    a = np.concatenate([t1, t2])
    b = np.concatenate([t2, t1])
    known = ~sliver
    for _ in range(8):  # a few sweeps: chains of slivers are short
        m = ~known[a] & known[b]
        if not m.any():
            break
        s_, g = a[m], lab[b[m]]
        fit = np.abs(np.einsum("ikj,ij->ik", verts[tris[s_]], gn[g]) + gd[g, None]).max(axis=1)
        o = np.lexsort((fit, s_))
        first = np.ones(len(o), dtype=bool)
        first[1:] = s_[o][1:] != s_[o][:-1]
        lab[s_[o][first]] = g[o][first]
        known[s_[o][first]] = True
    return lab


def hole_triangles(verts: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """Triangles of the inner shells of a closed surface: vertex-connected shells of
    negative enclosed volume (an island of solid floating inside the region, whose surface
    faces into it). A region with such a hole is not convex however flat its shells are."""
    if len(tris) == 0:
        return np.zeros(0, np.int64)
    comp = connected_components(len(verts), np.concatenate([tris[:, 0], tris[:, 1]]),
                                np.concatenate([tris[:, 1], tris[:, 2]]))
    tc = comp[tris[:, 0]]
    if tc.min() == tc.max():
        return np.zeros(0, np.int64)
    p = verts[tris] - verts[tris[0, 0]]  # one origin: each closed shell's volume does not depend on it
    vol = np.bincount(tc, weights=np.einsum("ij,ij->i", np.cross(p[:, 0], p[:, 1]), p[:, 2]), minlength=len(verts))
    return np.flatnonzero(vol[tc] < 0)
