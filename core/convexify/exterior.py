"""The exterior volume: convex hull (or bounding box) minus the mesh's solid, in float64.

Every exterior triangle carries a provenance label (``labels.LabelScheme``): a mesh
boundary triangle or a container face (a hull plane or a box side, see
``Exterior.container_planes``).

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
from ..mesh.tetmesh import FACE_VERTS, TetMesh
from .labels import INTERNAL_LABEL, LabelScheme
from ..geometry.manifold_io import group_shells, to_manifold
from ..geometry.surfaces import flat_groups, manifold_edge_pairs, split_nonmanifold_vertices, surface_volume
from ..geometry.tolerance import VOLUME_RTOL, Tolerance
from ..geometry.triangles import triangle_planes


EXTERIOR_KINDS = ("hull", "bbox")
THIN_RTOL = 1e-16  # a container this small against the diagonal cubed is a sliver of space


@dataclass(eq=False)
class Exterior:
    """The exterior volume as connected closed triangle meshes with provenance labels.

    pieces:           list of ``Piece`` (verts (n,3) f64, tris (t,3) int64, labels (t,) int64),
                      one per connected component (internal cavities are components too)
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

    @property
    def labels(self) -> LabelScheme:
        """How this exterior's triangle labels are encoded."""
        return LabelScheme(self.n_boundary, len(self.container_planes))

    @property
    def tolerance(self) -> Tolerance:
        return Tolerance(self.scale)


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


def _hull_container(points: np.ndarray, tol: float):
    from ..geometry.hull import convex_hull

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
        verts = mesh.points[tets].reshape(-1, 3)
        lab = np.where(tl >= 0, tl, INTERNAL_LABEL).reshape(-1, 4)
        # one manifold per tet, then an exact union (decompose of a manifold holding them
        # all would copy it per shell)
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
    solid = mesh_solid(mesh)

    if exterior == "hull":
        cv, ct, cside, planes = _hull_container(mesh.points[used], Tolerance(scale).container)
    else:
        cv, ct, cside, planes = _box_mesh(mesh.bounds[0], mesh.bounds[1])
    container = to_manifold(cv, ct, LabelScheme(b, len(planes)).container(cside))
    if float(container.volume()) < THIN_RTOL * scale ** 3:
        # float64 cannot tell a point from the faces of so thin a container (their planes
        # are set to about 1e-16 / its thinness): the exterior would not be exact
        raise ValueError(
            f"{mesh.source or 'mesh'}: its {exterior} container's volume is only "
            f"{float(container.volume()) / scale ** 3:.2g} of its diagonal cubed (at least {THIN_RTOL:g} needed): "
            "parts far apart compared with their size, or a mesh this thin all along, cannot be convexified "
            "exactly in float64 (convexify the parts separately)")
    ext = container - solid
    if ext.status() != manifold3d.Error.NoError:
        raise ValueError(f"manifold3d failed on the exterior boolean ({ext.status().name})")
    cvol = float(container.volume())
    pieces = group_shells(ext, -1, min_volume_rtol * cvol)
    volume = float(sum(surface_volume(p.verts, p.tris) for p in pieces))
    svol = float(solid.volume())
    if abs(volume - (cvol - svol)) > VOLUME_RTOL * cvol:
        raise ValueError(
            f"exterior volume {volume:.12g} differs from container minus solid {cvol - svol:.12g}: the mesh "
            "boundary is probably pinched along an edge in a way manifold3d cannot represent"
        )
    folded = folded_faces(mesh)
    overlap = float(mesh.volume) - svol
    if len(folded) or overlap > VOLUME_RTOL * cvol:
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
