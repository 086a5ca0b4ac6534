"""The exterior volume: convex hull (or bounding box) minus the mesh's solid, in float64.

Every exterior triangle carries a label that traces it back to where it came from:
``0 <= label < b`` is the mesh boundary triangle ``mesh.boundary_faces[label]``;
``b <= label < b + n_container`` is container face ``label - b`` (a hull plane or a box
side, see ``Exterior.container_planes``). The labels travel through manifold3d as
``face_id``, which survives booleans and ``split_by_plane``.

Overlapping tets. A mesh whose tets overlap (comb: two hexes folded in the source grid, so a
reader-reoriented tet lies inside its neighbour) has no exterior of volume container minus
``mesh.volume``: the sum of tet volumes counts the doubly covered space twice. The exterior
here is the container minus the exact union of the tets, the only region imaginary cells can
fill without overlapping the mesh. ``Exterior.overlap_volume`` (``mesh.volume`` minus that
union) and ``Exterior.folded_pairs`` (the tets either side of each folded face) say where and
by how much; the invariant that holds is ``volume == container_volume - solid_volume``.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from .tetmesh import FACE_VERTS, TetMesh

EXTERIOR_KINDS = ("hull", "bbox")
INTERNAL_LABEL = 1 << 50  # faces between tets that a union glues away; none should survive


@dataclass(eq=False)
class Exterior:
    """The exterior volume as connected closed triangle meshes with provenance labels.

    pieces:           list of (verts (n,3) f64, tris (t,3) int64, labels (t,) int64), one per
                      connected component (internal cavities are components too)
    container_planes: (h, 4) outward plane (unit n, d: n.x + d = 0) of each hull/box face
    n_boundary:       b, the number of mesh boundary triangles (label offset of the container)
    solid_volume:     volume of the union of the tets (what the exterior is the complement of)
    overlap_volume:   mesh_volume - solid_volume: space covered by more than one tet (0 for a
                      valid mesh, up to roundoff)
    folded_pairs:     (f, 2) tets on both sides of a face with both on the same side of it
                      (see ``folded_faces``); empty for a valid mesh
    """

    kind: str
    pieces: list = field(default_factory=list)
    container_planes: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    n_boundary: int = 0
    volume: float = 0.0
    container_volume: float = 0.0
    mesh_volume: float = 0.0
    scale: float = 1.0  # bounding-box diagonal, the length unit of all tolerances
    solid_volume: float = 0.0
    overlap_volume: float = 0.0
    folded_pairs: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.int64))

    @property
    def is_empty(self) -> bool:
        return len(self.pieces) == 0


# ---- small graph helper ----------------------------------------------------
def connected_components(n: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Component label (smallest member index) of n nodes joined by edges a[i]-b[i].

    Min-label propagation with pointer jumping: a few vectorised sweeps, no loop per node.
    """
    lab = np.arange(n, dtype=np.int64)
    a = np.asarray(a, dtype=np.int64)
    b = np.asarray(b, dtype=np.int64)
    if len(a) == 0:
        return lab
    while True:
        la, lb = lab[a], lab[b]
        m = np.minimum(la, lb)
        new = lab.copy()
        np.minimum.at(new, la, m)
        np.minimum.at(new, lb, m)
        new = new[new]  # pointer jumping: follow labels to their roots
        new = new[new]
        if np.array_equal(new, lab):
            return lab
        lab = new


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
    exactly two half-edges running in opposite directions. Half-edge h = 3*tri + corner."""
    start, end, _, _ = edge_keys(tris)
    order, new, grp, cnt = undirected_edge_groups(start, end, n_verts)
    first = np.flatnonzero(new)
    two = np.flatnonzero(cnt == 2)
    h1, h2 = order[first[two]], order[first[two] + 1]
    ok = start[h1] == end[h2]  # opposite directions: consistently oriented
    return h1[ok], h2[ok]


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


# ---- manifold3d plumbing -----------------------------------------------------
_RUN_ID = None


def piece_run_id() -> int:
    """One manifold3d original-id reserved for our labelled pieces, so triangles created by
    a split (the cut polygon) can be told apart from triangles the piece already had."""
    global _RUN_ID
    if _RUN_ID is None:
        import manifold3d

        _RUN_ID = int(manifold3d.Manifold.reserve_ids(1))
    return _RUN_ID


def to_manifold(verts: np.ndarray, tris: np.ndarray, labels: np.ndarray):
    import manifold3d

    mesh = manifold3d.Mesh64(
        # fresh writable copies: nanobind refuses read-only views
        vert_properties=np.array(verts, dtype=np.float64, order="C"),
        tri_verts=np.array(tris, dtype=np.uint64, order="C"),
        face_id=np.array(labels, dtype=np.uint64, order="C"),
        run_original_id=np.array([piece_run_id()], dtype=np.uint32),
        run_index=np.array([0, 3 * len(tris)], dtype=np.uint64),
    )
    man = manifold3d.Manifold(mesh)
    status = man.status()
    if status != manifold3d.Error.NoError:
        raise ValueError(f"manifold3d rejected the surface ({status.name}): it is not a closed oriented 2-manifold")
    return man


def from_manifold(man, new_label: int):
    """(verts, tris, labels) of a manifold; triangles that are not from one of our labelled
    pieces (the cut polygon added by split_by_plane) get ``new_label``."""
    mesh = man.to_mesh64()
    verts = np.array(mesh.vert_properties, dtype=np.float64)[:, :3]
    tris = np.array(mesh.tri_verts, dtype=np.int64)
    labels = np.array(mesh.face_id, dtype=np.int64)
    run_id = np.asarray(mesh.run_original_id, dtype=np.int64)
    run_index = np.asarray(mesh.run_index, dtype=np.int64) // 3
    if len(labels) != len(tris):
        labels = np.full(len(tris), new_label, dtype=np.int64)
    ours = np.repeat(run_id == piece_run_id(), np.diff(run_index))
    labels[~ours] = new_label
    return verts, tris, labels


def surface_volume(verts: np.ndarray, tris: np.ndarray) -> float:
    """Enclosed volume, taken about the first vertex to avoid cancellation far from 0."""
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
    """The vertex-connected shells of a triangle mesh as (verts, tris, labels) each, what
    manifold3d's decompose gives, found in one vectorised pass (decompose copies the whole
    mesh per shell: quadratic on an exterior of thousands of pits)."""
    if len(tris) == 0:
        return []
    comp = connected_components(len(verts), np.concatenate([tris[:, 0], tris[:, 1]]),
                                np.concatenate([tris[:, 1], tris[:, 2]]))
    tc = comp[tris[:, 0]]
    order = np.argsort(tc, kind="stable")
    bounds = np.flatnonzero(np.r_[True, tc[order][1:] != tc[order][:-1], True])
    out = []
    for s0, s1 in zip(bounds[:-1], bounds[1:]):  # a loop over shells, each sliced once
        sel = order[s0:s1]
        vid, t = np.unique(tris[sel], return_inverse=True)
        out.append((verts[vid], t.reshape(-1, 3).astype(np.int64), labels[sel]))
    return out


def group_shells(man, new_label: int, min_vol: float):
    """Connected pieces of a manifold as (verts, tris, labels). ``decompose`` returns every
    closed shell on its own; a shell of negative volume is a hole (an island of the mesh
    touching the rest only at a point or nowhere) and is merged into the shell around it."""
    shells = split_shells(*from_manifold(man, new_label))
    vols = [surface_volume(v, t) for v, t, _ in shells]
    outer = [i for i, vol in enumerate(vols) if vol > 0]
    groups = {i: [shells[i]] for i in outer}
    for i, vol in enumerate(vols):  # loop over shells of one piece
        if vol >= 0 or not outer:
            continue
        v, t, _ = shells[i]
        q = v[t[int(np.argmax(triangle_planes(v, t)[2]))]].mean(axis=0)
        inside = [o for o in outer if abs(winding_number(shells[o][0], shells[o][1], q)) > 0.5]
        host = min(inside, key=lambda o: vols[o]) if inside else outer[0]
        groups[host].append(shells[i])
    out = []
    for i in outer:
        parts = groups[i]
        if sum(surface_volume(v, t) for v, t, _ in parts) <= min_vol:
            continue
        if len(parts) == 1:
            out.append(parts[0])
            continue
        offs = np.cumsum([0] + [len(p[0]) for p in parts[:-1]])
        out.append((np.concatenate([p[0] for p in parts]),
                    np.concatenate([p[1] + o for p, o in zip(parts, offs)]),
                    np.concatenate([p[2] for p in parts])))
    return out


# ---- containers --------------------------------------------------------------
def _box_mesh(lo: np.ndarray, hi: np.ndarray):
    c = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], dtype=np.float64)
    verts = lo + c * (hi - lo)
    # two outward triangles per side, sides -x +x -y +y -z +z
    quads = [(0, 4, 6, 2), (1, 3, 7, 5), (0, 1, 5, 4), (2, 6, 7, 3), (0, 2, 3, 1), (4, 5, 7, 6)]
    tris = np.array([[q[0], q[1], q[2]] for q in quads] + [[q[0], q[2], q[3]] for q in quads], dtype=np.int64)
    side = np.array(list(range(6)) * 2, dtype=np.int64)
    normals = np.array([[-1, 0, 0], [1, 0, 0], [0, -1, 0], [0, 1, 0], [0, 0, -1], [0, 0, 1]], dtype=np.float64)
    offs = np.array([lo[0], -hi[0], lo[1], -hi[1], lo[2], -hi[2]])
    return verts, tris, side, np.column_stack([normals, offs])


def triangle_planes(verts: np.ndarray, tris: np.ndarray):
    p = verts[tris]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    area2 = np.linalg.norm(n, axis=1)
    n = n / np.where(area2 > 0, area2, 1.0)[:, None]
    d = -np.einsum("ij,ij->i", n, p.mean(axis=1))
    return n, d, 0.5 * area2


def sliver_mask(verts: np.ndarray, tris: np.ndarray, alt: float) -> np.ndarray:
    """Triangles whose smallest altitude is at most ``alt``: their normals are noise."""
    p = verts[tris]
    area2 = np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    longest = np.linalg.norm(p - p[:, [1, 2, 0]], axis=2).max(axis=1)
    return area2 <= alt * longest


def flat_groups(verts: np.ndarray, tris: np.ndarray, tol: float) -> np.ndarray:
    """Group label per triangle: triangles joined across edges where each one's far vertex
    lies within ``tol`` of the other's plane and the normals agree (coplanar faces of a
    convex surface). Slivers (altitude below tol / 1000) have no reliable plane: each joins
    the neighbouring group whose plane fits its vertices best."""
    n, d, area = triangle_planes(verts, tris)
    h1, h2 = manifold_edge_pairs(tris, len(verts))
    t1, t2 = h1 // 3, h2 // 3
    far2 = tris[t2, (h2 % 3 + 2) % 3]
    far1 = tris[t1, (h1 % 3 + 2) % 3]
    sliver = sliver_mask(verts, tris, 1e-3 * tol)
    flat = (np.abs(np.einsum("ij,ij->i", n[t1], verts[far2]) + d[t1]) <= tol) & (
        np.abs(np.einsum("ij,ij->i", n[t2], verts[far1]) + d[t2]) <= tol
    ) & (np.einsum("ij,ij->i", n[t1], n[t2]) > 1 - 1e-6) & ~sliver[t1] & ~sliver[t2]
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


def _hull_container(points: np.ndarray, tol: float):
    from .hull import convex_hull

    hv, ht = convex_hull(points)
    grp = flat_groups(hv, ht, tol)
    _, side = np.unique(grp, return_inverse=True)
    side = side.reshape(-1)
    n, d, area = triangle_planes(hv, ht)
    # area-weighted plane per hull face
    nn = np.zeros((side.max() + 1, 3))
    np.add.at(nn, side, n * area[:, None])
    nn /= np.linalg.norm(nn, axis=1, keepdims=True)
    cen = np.zeros((len(nn), 3))
    np.add.at(cen, side, hv[ht].mean(axis=1) * area[:, None])
    asum = np.bincount(side, weights=area, minlength=len(nn))
    cen /= asum[:, None]
    planes = np.column_stack([nn, -np.einsum("ij,ij->i", nn, cen)])
    return hv, ht, side, planes


def _surface_manifold(points, faces, labels):
    """Manifold of a closed triangle surface after splitting pinched vertices, or None when
    edges used by more than two triangles remain (a pinch that splitting cannot resolve)."""
    used = np.unique(faces)
    remap = np.full(len(points), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    sv, st, _ = split_nonmanifold_vertices(points[used], remap[faces])
    h1, _ = manifold_edge_pairs(st, len(sv))
    if 2 * len(h1) != 3 * len(st):
        return None, st, sv
    return to_manifold(sv, st, labels), st, sv


def _face_index(mesh: TetMesh):
    """Lookup from a sorted vertex triple to its boundary triangle index."""
    key = np.sort(mesh.boundary_faces, axis=1)
    n = max(mesh.n_points, 1)
    k = (key[:, 0] * n + key[:, 1]) * n + key[:, 2]
    order = np.argsort(k)
    return k[order], order, n


def _lookup(index, faces):
    ks, order, n = index
    f = np.sort(faces, axis=1)
    k = (f[:, 0] * n + f[:, 1]) * n + f[:, 2]
    pos = np.minimum(np.searchsorted(ks, k), len(ks) - 1)
    return np.where(ks[pos] == k, order[pos], -2)


def folded_faces(mesh: TetMesh) -> np.ndarray:
    """(f, 2) tet pairs (t < u) sharing a face with both tets on the same side of it.

    In a valid mesh the vertex of u opposite the shared face lies in front of t's outward
    face; behind it, t and u overlap (a fold, e.g. an inverted tet the reader reoriented).
    The determinant is 6 x vol(u) in magnitude, so its sign is never roundoff.
    """
    nb = mesh.neighbors
    t, i = np.nonzero(nb >= 0)
    u = nb[t, i]
    j = np.argmax(nb[u] == t[:, None], axis=1)  # u's local index of the shared face
    p = mesh.points
    f = mesh.tets[t[:, None], FACE_VERTS[i]]
    a = p[f[:, 0]]
    det = np.einsum("ij,ij->i", np.cross(p[f[:, 1]] - a, p[f[:, 2]] - a), p[mesh.tets[u, j]] - a)
    pairs = np.stack([t, u], axis=1)[(det < 0) & (t < u)]
    return pairs.astype(np.int64).reshape(-1, 2)


def mesh_solid(mesh: TetMesh, max_rounds: int = 6):
    """The mesh's solid as a manifold3d Manifold whose faces carry boundary-triangle labels.

    Cells touching at a vertex, or along an edge once, are handled by splitting vertices.
    Where an edge stays pinched (material meeting along it from both ends), or the surface
    folds over itself (inverted, overlapping tets), the tets there are taken out of the
    surface and added back by an exact manifold3d union.
    """
    import manifold3d

    faces = mesh.boundary_faces
    b = len(faces)
    if mesh.n_points ** 3 >= 2 ** 62:
        raise ValueError("too many points for the face lookup")
    man, st, sv = _surface_manifold(mesh.points, faces, np.arange(b))
    if man is not None:
        return man
    index = _face_index(mesh)
    removed = np.zeros(mesh.n_tets, dtype=bool)
    sub_faces, sub_tet = faces, mesh.boundary_tet
    for _ in range(max_rounds):  # a few rounds, each removing the tets at remaining pinches
        # half-edges left unpaired on the split surface (edges used by more than two
        # triangles, or twice in the same direction where folded tets overlap) -> their tets
        h1, h2 = manifold_edge_pairs(st, len(sv))
        paired = np.zeros(3 * len(st), dtype=bool)
        paired[h1] = paired[h2] = True
        bad_tri = np.unique(np.flatnonzero(~paired) // 3)
        removed[sub_tet[bad_tri]] = True
        keep = np.flatnonzero(~removed)
        if len(keep) == 0:
            break
        sub = TetMesh(mesh.points, mesh.tets[keep])
        sub_faces, sub_tet = sub.boundary_faces, keep[sub.boundary_tet]
        labels = _lookup(index, sub_faces)
        man, st, sv = _surface_manifold(mesh.points, sub_faces, np.where(labels >= 0, labels, INTERNAL_LABEL))
        if man is not None:
            break
    else:
        raise ValueError("the mesh boundary has pinched edges that could not be resolved")
    parts = [] if man is None else [man]
    tets = mesh.tets[removed]
    if len(tets):
        tf = tets[:, FACE_VERTS].reshape(-1, 3)  # outward faces of every removed tet
        tl = _lookup(index, tf)
        # one manifold for all removed tets (separate shells), then an exact union
        verts = mesh.points[tets].reshape(-1, 3)
        tri = (np.arange(len(tets))[:, None, None] * 4 + FACE_VERTS[None]).reshape(-1, 3)
        lab = np.where(tl >= 0, tl, INTERNAL_LABEL).reshape(-1, 4)
        # one manifold per tet (decompose of a manifold holding them all copies it per shell)
        parts.extend(to_manifold(verts[4 * i:4 * i + 4], FACE_VERTS, lab[i]) for i in range(len(tets)))
    solid = manifold3d.Manifold.batch_boolean(parts, manifold3d.OpType.Add)
    return solid


# ---- the exterior ------------------------------------------------------------
def exterior_volume(mesh: TetMesh, exterior: str = "hull", min_volume_rtol: float = 1e-13) -> Exterior:
    """Container (convex hull or bounding box of the mesh) minus the mesh's solid.

    Components with volume below ``min_volume_rtol`` times the container volume are
    zero-volume artefacts of coplanar faces and are dropped. The hull is exact
    (``core.hull.convex_hull`` adds the points manifold3d's QuickHull leaves outside), so
    the solid lies inside it and ``volume == container_volume - solid_volume`` to roundoff.
    Where tets overlap, ``solid_volume < mesh.volume``: a ``RuntimeWarning`` names the
    folded tets and the overlap (see the module docstring for why this is not hidden).
    """
    import manifold3d

    if exterior not in EXTERIOR_KINDS:
        raise ValueError(f"exterior must be one of {EXTERIOR_KINDS}, got {exterior!r}")
    if mesh.n_tets == 0:
        raise ValueError("the mesh has no tetrahedra")
    faces = mesh.boundary_faces
    b = len(faces)
    used = np.unique(faces)
    scale = float(np.linalg.norm(mesh.bounds[1] - mesh.bounds[0]))
    if scale <= 0:
        raise ValueError("the mesh has zero extent")
    tol = 1e-9 * scale

    solid = mesh_solid(mesh)

    if exterior == "hull":
        cv, ct, cside, planes = _hull_container(mesh.points[used], tol)
    else:
        cv, ct, cside, planes = _box_mesh(mesh.bounds[0], mesh.bounds[1])
    container = to_manifold(cv, ct, b + cside)
    ext = container - solid
    if ext.status() != manifold3d.Error.NoError:
        raise ValueError(f"manifold3d failed on the exterior boolean ({ext.status().name})")
    cvol = float(container.volume())
    pieces = group_shells(ext, -1, min_volume_rtol * cvol)
    volume = float(sum(surface_volume(v, t) for v, t, _ in pieces))
    svol = float(solid.volume())
    if abs(volume - (cvol - svol)) > 1e-9 * cvol:
        raise ValueError(
            f"exterior volume {volume:.12g} differs from container minus solid {cvol - svol:.12g}: the mesh "
            "boundary is probably pinched along an edge in a way manifold3d cannot represent"
        )
    folded = folded_faces(mesh)
    overlap = float(mesh.volume) - svol
    if len(folded) or overlap > 1e-9 * cvol:
        ids = mesh.cell_ids[np.unique(folded)]
        warnings.warn(
            f"{mesh.source or 'mesh'}: tets overlap by {overlap:.6g} (relative {overlap / cvol:.2g} of the "
            f"container); {len(folded)} folded face(s) between tets with file ids {ids[:12].tolist()}"
            f"{' ...' if len(ids) > 12 else ''}; the exterior is the container minus their union",
            RuntimeWarning, stacklevel=2,
        )
    return Exterior(
        kind=exterior, pieces=pieces, container_planes=planes, n_boundary=b, volume=volume,
        container_volume=cvol, mesh_volume=mesh.volume, scale=scale,
        solid_volume=svol, overlap_volume=overlap, folded_pairs=folded,
    )
