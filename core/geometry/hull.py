"""Convex hull of a point set in float64: manifold3d's QuickHull, then made exact.

manifold3d's QuickHull treats points within its epsilon (about 1e-7 times the largest
coordinate) of a hull face as inside and drops them. On comb 80 boundary points lie up to
3.5e-6 outside the hull it returns, so the mesh sticks out of its own "hull" by 9.6e-7 of
volume and container minus solid loses exactly that. ``convex_hull`` therefore inserts every
point still outside (beneath-beyond, farthest first) until none is beyond any face by more
than float64 roundoff.
"""
from __future__ import annotations

import numpy as np

from .surfaces import winding_number
from .tolerance import TINY
from .triangles import triangle_normals

# A point counts as outside a face (a, b, c) when det(b - a, c - a, p - a) exceeds this
# times |b - a| |c - a| D (D: the point set's diagonal): a few hundred times the float64
# roundoff of that determinant, so a distance of about 1e-13 D over a well-shaped face.
OUTSIDE_RTOL = 1e-13
HULL_SLIVER_RTOL = 1e-9  # hull triangles thinner than this times the extent have noisy planes
_CHUNK = 1 << 22  # entries of one (points, faces) determinant block


def _face_planes(verts: np.ndarray, tris: np.ndarray, rtol: float):
    """Unnormalised outward normals n, offsets n.a, and each face's outside threshold."""
    a = verts[tris[:, 0]]
    e1, e2 = verts[tris[:, 1]] - a, verts[tris[:, 2]] - a
    n = triangle_normals(verts, tris)
    thr = rtol * np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1)
    return n, np.einsum("ij,ij->i", n, a), thr


def _beyond(pts: np.ndarray, n: np.ndarray, nd: np.ndarray, thr: np.ndarray) -> np.ndarray:
    """(k,) whether each point is beyond some face by more than that face's threshold.

    Points are binned in a coarse grid; a cell's points are tested only against faces
    whose plane comes within the cell's radius of its centre (a point beyond a plane is
    at most that radius from the centre), which leaves a thin band of faces per cell.
    """
    out = np.zeros(len(pts), dtype=bool)
    nl = np.linalg.norm(n, axis=1)
    nl = np.where(nl > 0, nl, 1.0)  # a zero-area face has det 0: never beyond, always "near"
    unit, off = n / nl[:, None], nd / nl
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    k = int(np.clip(round((len(pts) / 64) ** (1 / 3)), 1, 12))
    size = np.maximum((hi - lo) / k, TINY)
    cell = np.minimum(((pts - lo) / size).astype(np.int64), k - 1)
    key = (cell[:, 0] * k + cell[:, 1]) * k + cell[:, 2]
    order = np.argsort(key, kind="stable")
    keys, first = np.unique(key[order], return_index=True)
    bounds = np.append(first, len(order))
    radius = 0.5 * float(np.linalg.norm(size)) * (1 + 1e-9) + 1e-12 * float(np.linalg.norm(hi - lo))
    for c, s, e in zip(keys, bounds[:-1], bounds[1:]):  # a few hundred cells at most
        centre = lo + (np.array([c // (k * k), (c // k) % k, c % k]) + 0.5) * size
        near = np.flatnonzero(unit @ centre - off >= -radius)
        if len(near) == 0:
            continue
        idx = order[s:e]
        step = max(1, _CHUNK // len(near))
        for b in range(0, len(idx), step):  # blocks of points, to bound memory
            sub = idx[b:b + step]
            out[sub] = (pts[sub] @ n[near].T - nd[near] > thr[near]).any(axis=1)
    return out


def _twins(tris: np.ndarray, n_verts: int) -> np.ndarray:
    """(t, 3) face across each edge (corner c -> c+1) of a closed, consistently oriented surface."""
    start = tris.reshape(-1)
    end = tris[:, [1, 2, 0]].reshape(-1)
    key = start * n_verts + end
    order = np.argsort(key)
    pos = np.searchsorted(key[order], end * n_verts + start)
    pos = np.minimum(pos, len(key) - 1)
    if not np.array_equal(key[order[pos]], end * n_verts + start):
        raise ValueError("convex hull: the surface is not a closed oriented 2-manifold")
    return (order[pos] // 3).reshape(-1, 3)


def _flood(seed: np.ndarray, allowed: np.ndarray, nb: np.ndarray) -> np.ndarray:
    """Faces reachable from ``seed`` across edges through ``allowed`` faces."""
    reach = seed & allowed
    while True:  # a few sweeps: the regions are small patches of a small hull
        grow = allowed & ~reach & reach[nb].any(axis=1)
        if not grow.any():
            return reach
        reach |= grow


def _insert(verts: np.ndarray, tris: np.ndarray, p: int, height: np.ndarray, thr: np.ndarray):
    """Beneath-beyond step: remove the faces point p sees, cone their horizon to p.

    Visibility is the plain sign of the determinant (a threshold would leave p slightly
    beyond a kept face and the next insertions would see a non-convex hull). Its noise on
    nearly coplanar faces must not tear the visible cap: it is the faces reachable from
    the face p is farthest beyond, plus any invisible islands not connected to the far
    side; a horizon that still touches itself at a vertex takes in the faces there that p
    is coplanar with. The cap is then a disc and its horizon one simple loop.
    """
    nb = _twins(tris, len(verts))
    far = np.zeros(len(tris), dtype=bool)
    far[int(np.argmin(height))] = True
    seed = np.zeros(len(tris), dtype=bool)
    seed[int(np.argmax(height - thr))] = True
    vis = _flood(seed, height > 0, nb)
    for _ in range(4):  # rarely more than one round
        vis = ~_flood(far, ~vis, nb)  # invisible islands inside the cap join it
        f, c = np.nonzero(vis[:, None] & ~vis[nb])
        u, v = tris[f, c], tris[f, (c + 1) % 3]
        uu, cnt = np.unique(u, return_counts=True)
        if np.all(cnt == 1):
            new = np.column_stack([u, v, np.full(len(u), p, dtype=np.int64)])
            return np.concatenate([tris[~vis], new])
        pinch = np.isin(tris, uu[cnt > 1]).any(axis=1) & ~vis & (height > -thr)
        if not pinch.any():
            break
        vis |= pinch
    raise ValueError(f"convex hull: the horizon of point {p} is not a simple loop (degenerate input)")


def _extreme_tetrahedron(q: np.ndarray):
    """Indices of 4 points spanning a positively oriented tetrahedron of large volume
    (extreme in x, farthest from it, from their line, from their plane), or None."""
    i0 = int(np.argmin(q[:, 0]))
    i1 = int(np.argmax(np.linalg.norm(q - q[i0], axis=1)))
    e = q[i1] - q[i0]
    if not np.any(e):
        return None
    i2 = int(np.argmax(np.linalg.norm(np.cross(q - q[i0], e), axis=1)))
    n = np.cross(e, q[i2] - q[i0])
    h = (q - q[i0]) @ n
    i3 = int(np.argmax(np.abs(h)))
    if h[i3] == 0:
        return None
    return np.array([i0, i1, i2, i3] if h[i3] > 0 else [i0, i2, i1, i3])


def convex_hull(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return (vertices (h, 3) float64, triangles (t, 3) int64), outward oriented, such that
    no input point lies beyond any face by more than roundoff (``OUTSIDE_RTOL``, see above).

    Vertices are input points, bit for bit.
    """
    import manifold3d

    pts = np.ascontiguousarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must be (n, 3), got {pts.shape}")
    if len(pts) < 4:
        return pts[:0], np.empty((0, 3), dtype=np.int64)
    mesh = manifold3d.Manifold.hull_points(pts).to_mesh64()
    verts = np.asarray(mesh.vert_properties, dtype=np.float64)[:, :3]
    tris = np.asarray(mesh.tri_verts, dtype=np.int64)
    if len(tris) == 0:
        return verts[:0], tris
    quick = (verts, tris)
    # determinants about the box centre, so that coordinates far from 0 cost no precision
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre = 0.5 * (lo + hi)
    rtol = OUTSIDE_RTOL * float(np.linalg.norm(hi - lo))
    q = pts - centre
    hv = verts - centre
    planes = _face_planes(hv, tris, rtol)
    if _beyond(hv, *planes).any():
        # QuickHull's output is not convex (seen on small cells of nearly coplanar points):
        # build the hull from scratch, beneath-beyond from a tetrahedron of extreme points
        start = _tetrahedron_start(pts, q, rtol)
        if start is None:
            raise ValueError("convex hull: the points are coplanar")
        verts, hv, tris, cand = start
    else:
        start = None  # the start from scratch is left for a fold below
        cand = np.flatnonzero(_beyond(q, *planes))
    if len(cand) == 0:
        return verts, tris
    out = _insert_missed(verts, hv, tris, pts, q, cand, rtol)
    if not _winds_once(out[0] - centre, out[1], q):
        # an insertion folded the surface over itself (seen on a sheet of nearly coplanar
        # points: it wound twice round its inside, its "volume" 1.56 times the hull's); build
        # it from scratch, and if that folds too keep QuickHull's surface (which misses
        # points within its epsilon); a hull already from scratch would fold the same way
        start = _tetrahedron_start(pts, q, rtol) if start is None else None
        if start is not None:
            try:
                again = _insert_missed(*start[:3], pts, q, start[3], rtol)
            except ValueError:
                again = None
            if again is not None and _winds_once(again[0] - centre, again[1], q):
                return again
        return quick
    return out


def _tetrahedron_start(pts, q, rtol):
    """The start of a hull from scratch: (vertices, the same about the centre, triangles,
    indices of the points beyond it) of a tetrahedron of extreme points, or None when the
    points are coplanar."""
    start = _extreme_tetrahedron(q)
    if start is None:
        return None
    tris = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]], dtype=np.int64)
    rest = np.setdiff1d(np.arange(len(pts)), start)
    return pts[start], q[start], tris, rest[_beyond(q[rest], *_face_planes(q[start], tris, rtol))]


def _winds_once(hv: np.ndarray, tris: np.ndarray, q: np.ndarray) -> bool:
    """Whether the closed surface (hv, tris) winds once round the points' mean (inside the
    hull of points q; a surface folded over itself winds twice there)."""
    return abs(winding_number(hv, tris, q.mean(axis=0)) - 1.0) < 0.5


def _insert_missed(verts, hv, tris, pts, q, cand, rtol):
    """Beneath-beyond insertion of the points cand (indices into pts / q, the points about
    the box centre) into the hull (verts, tris; hv = verts about the centre), farthest first,
    until no point is beyond a face: (vertices, triangles)."""
    # insert the missed points one at a time (a few dozen on real meshes); each stays a vertex
    exact = np.concatenate([verts, pts[cand]])  # original coordinates, bit for bit
    hv = np.concatenate([hv, q[cand]])
    cand = len(verts) + np.arange(len(cand))
    while True:
        n, nd, thr = _face_planes(hv, tris, rtol)
        h = hv[cand] @ n.T - nd
        out = (h > thr).any(axis=1)
        cand, h = cand[out], h[out]
        if len(cand) == 0:
            break
        # farthest first (distance over the face's plane), the usual robust order
        ln = np.linalg.norm(n, axis=1)
        # a zero-area face (a flat or degenerate point set) has no direction to measure along
        i = int(np.argmax(np.where(ln > 0, h / np.where(ln > 0, ln, 1.0), -np.inf).max(axis=1)))
        tris = _insert(hv, tris, int(cand[i]), h[i], thr)
        cand = np.delete(cand, i)
    # QuickHull vertices that an insertion buried (now inside) are dropped
    used = np.unique(tris)
    remap = np.full(len(hv), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    return exact[used], remap[tris]


def point_triangle_distance(p: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Distance from each point p (n, 3) to the nearest of the triangles tri (t, 3, 3): the
    closest point on each triangle by its Voronoi regions (Ericson), all pairs at once."""
    a, b, c = (tri[None, :, i] for i in range(3))
    q = p[:, None, :]
    ab, ac, ap = b - a, c - a, q - a
    d1, d2 = (ab * ap).sum(-1), (ac * ap).sum(-1)
    bp, cp = q - b, q - c
    d3, d4 = (ab * bp).sum(-1), (ac * bp).sum(-1)
    d5, d6 = (ab * cp).sum(-1), (ac * cp).sum(-1)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    den = np.where(va + vb + vc == 0, 1.0, va + vb + vc)
    inner = a + (vb / den)[..., None] * ab + (vc / den)[..., None] * ac

    def on_edge(p0, e, num, dnm):
        return p0 + np.clip(num / np.where(dnm == 0, 1.0, dnm), 0, 1)[..., None] * e

    edges = [on_edge(a, ab, d1, d1 - d3), on_edge(a, ac, d2, d2 - d6), on_edge(b, c - b, d4 - d3, (d4 - d3) + (d5 - d6))]
    best = np.min([np.linalg.norm(x - q, axis=-1) for x in edges], axis=0)
    inside = (va >= 0) & (vb >= 0) & (vc >= 0)
    best = np.where(inside, np.linalg.norm(inner - q, axis=-1), best)
    return best.min(axis=1)


def _samples(p: np.ndarray) -> np.ndarray:
    """Vertices, edge midpoints and centroids of triangles p (t, 3, 3)."""
    return np.concatenate([p.reshape(-1, 3), 0.5 * (p + p[:, [1, 2, 0]]).reshape(-1, 3), p.mean(axis=1)])


def hull_gap(verts: np.ndarray, tris: np.ndarray, limit: float | None = None) -> float:
    """How far a closed surface and its convex hull's surface are apart, both ways, measured
    at vertices, edge midpoints and triangle centroids: 0 for a convex surface (it is its
    hull's); a dent shows from the surface's side, the missing corner of a flat L-shaped
    sliver from the hull's side. Unlike the planes of its triangles, which a dent a micron
    deep can tilt far off, this measures how non-convex the shape is. With ``limit``, stops
    as soon as the gap is known to exceed it."""
    from .triangles import sliver_mask, triangle_planes

    try:
        hv, ht = convex_hull(verts)
    except ValueError:
        return float("inf")  # no exact hull of this (degenerate) point set: not known convex
    if not len(ht):
        return 0.0  # flat: no interior to be non-convex about
    # inside a convex polytope the nearest boundary point lies on the nearest facet plane
    n, d, _ = triangle_planes(hv, ht)
    solid = ~sliver_mask(hv, ht, HULL_SLIVER_RTOL * float(np.ptp(hv, axis=0).max()))
    p, q = verts[tris], hv[ht]
    pts = _samples(p)
    gap = 0.0
    for s in range(0, len(pts), 4096 if solid.any() else len(pts) + 1):  # chunks bound the memory
        if not solid.any():
            break  # a flat hull (every face a sliver): no interior for the surface to dent
        gap = max(gap, float((-(pts[s:s + 4096] @ n[solid].T + d[solid])).min(axis=1).max()))
    if limit is not None and gap > limit:
        return gap
    hs = _samples(q)
    if limit is not None:
        # spatially coherent chunks against only the triangles near them: past ``limit``
        # the exact distance no longer matters
        hs = hs[np.lexsort((hs[:, 2], hs[:, 1], np.floor(hs[:, 0] / max(np.ptp(hs[:, 0]) / 8, TINY))))]
        plo, phi = p.min(axis=1), p.max(axis=1)
    for s in range(0, len(hs), 128):
        c = hs[s:s + 128]
        tri = p
        if limit is not None:
            near = np.all((plo <= c.max(axis=0) + limit) & (phi >= c.min(axis=0) - limit), axis=1)
            if not near.any():
                return float("inf")
            tri = p[near]
        gap = max(gap, float(point_triangle_distance(c, tri).max()))
        if limit is not None and gap > limit:
            break
    return gap
