"""Faces of convex cells: planar discs of a cell's triangles, their planes and boundary loops.

``planar_faces`` groups the closed triangle mesh of every cell into faces (edge-connected
discs within the tolerance of one plane), ``face_planes`` gives each face the plane that
keeps the cell's volume exact, and ``boundary_loops`` chains each face's boundary into one
counter-clockwise vertex loop.
"""
from __future__ import annotations
import numpy as np
from ..graph import connected_components
from ..geometry.surfaces import far_vertex_distances, manifold_edge_pairs
from ..geometry.tolerance import COPLANAR_COS, TINY, sliver_altitude
from ..geometry.triangles import sliver_mask, triangle_normals, triangle_planes


JOIN_COS = COPLANAR_COS  # a face's triangles turn at most about 1.4e-3 rad from its seed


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
    flat-connected region: joining neighbours edge by edge (surfaces.flat_groups) drifts
    across chains of bends each below the tolerance, and may close a face around a bump or
    pinch it at a vertex. Slivers (altitude below tol / 1000) have noisy normals: only their
    vertices are tested; one that fits no face is a face of its own."""
    nt = len(tris)
    n, d, area = triangle_planes(verts, tris)
    t1, t2, s1, s2 = far_vertex_distances(verts, tris, n, d)
    reliable = ~sliver_mask(verts, tris, sliver_altitude(tol))
    flat = ((np.abs(s1) <= tol) | (np.abs(s2) <= tol)) & (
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
    av = 0.5 * triangle_normals(verts, tris, origin)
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
        e /= np.maximum(np.linalg.norm(e, axis=1, keepdims=True), TINY)
        r = q.mean(axis=1) - centre[t]
        r -= np.einsum("ij,ij->i", r, e)[:, None] * e
        n[flat] = r / np.maximum(np.linalg.norm(r, axis=1, keepdims=True), TINY)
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
