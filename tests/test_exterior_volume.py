"""Exterior volume exactness: container minus the mesh's solid.

Two mechanisms made comb's exterior differ from hull volume minus mesh volume:
1. manifold3d's QuickHull drops points within ~1e-7 x the largest coordinate of a face, so
   the "hull" did not contain the mesh (fixed in core/hull.py; truth: a pyramid volume).
2. comb's tets overlap (two hexes folded in the source grid): the union of the tets is
   smaller than the sum of their volumes. That is the input's fault; the exterior stays the
   container minus the union and the overlap is reported (truth: local brute-force unions,
   and the covering degree of an interior fold).
"""
from __future__ import annotations

import itertools

import numpy as np
import pytest

from tetra_convexify.core.convexify.exterior import exterior_volume, folded_faces
from tetra_convexify.core.geometry.hull import convex_hull
from tetra_convexify.core.geometry.surfaces import surface_volume
from tetra_convexify.core.mesh.readers import build_mesh
from tetra_convexify.core.mesh.tetmesh import FACE_VERTS, TetMesh, signed_volumes
from tetra_convexify.sample_scenes.gen_blocks import make_voxel_mesh

def kuhn_grid(nx, ny, nz):
    """Points and positively oriented tets of an nx x ny x nz grid of unit cubes."""
    mesh = make_voxel_mesh(np.ones((nx, ny, nz), bool))
    return mesh.points, mesh.tets


def point_index(points, xyz):
    return int(np.flatnonzero((points == xyz).all(axis=1))[0])


def hull_violations(points, verts, tris):
    """Brute force: (points beyond some hull face by more than roundoff, closed?, vertices
    are input points?). Determinants about the box centre, roundoff-scaled per face."""
    c = 0.5 * (points.min(axis=0) + points.max(axis=0))
    diag = np.linalg.norm(points.max(axis=0) - points.min(axis=0))
    a = verts[tris[:, 0]] - c
    e1, e2 = verts[tris[:, 1]] - c - a, verts[tris[:, 2]] - c - a
    n = np.cross(e1, e2)
    det = (points - c) @ n.T - np.einsum("ij,ij->i", n, a)
    outside = int(np.sum((det > 1e-12 * diag * np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1)).any(axis=1)))
    half = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    fwd = {tuple(e) for e in half.tolist()}
    closed = len(fwd) == len(half) and all((b, a_) in fwd for a_, b in half.tolist())
    inputs = {tuple(p) for p in points.tolist()}
    return outside, closed, all(tuple(v) in inputs for v in verts.tolist())


def tet_union_volume(points, tets):
    """Exact union of a few tets, each its own manifold3d solid (independent of mesh_solid)."""
    import manifold3d

    parts = []
    for t in tets:  # a few dozen tets
        m = manifold3d.Mesh64(vert_properties=np.ascontiguousarray(points[t], dtype=np.float64),
                              tri_verts=np.ascontiguousarray(FACE_VERTS, dtype=np.uint64))
        parts.append(manifold3d.Manifold(m))
    return float(manifold3d.Manifold.batch_boolean(parts, manifold3d.OpType.Add).volume())


# ---- mechanism 1: the hull must contain every point ---------------------------------
def test_point_quickhull_drops_is_in_the_hull_and_exterior_is_exact():
    """A 2x2x1 slab of cubes 100 units from the origin whose top-centre vertex is raised by
    4e-6: QuickHull (epsilon ~1e-5 there) drops it, yet the true hull is the slab plus the
    pyramid over the whole top face, volume 4 + 4 * delta / 3."""
    import manifold3d

    delta, offset = 4e-6, 100.0
    pts, tets = kuhn_grid(2, 2, 1)
    pts[point_index(pts, [1, 1, 1]), 2] += delta
    mesh = TetMesh(pts + offset, tets)
    truth = 4.0 + 4.0 * delta / 3.0
    qh = manifold3d.Manifold.hull_points(mesh.points).volume()
    assert qh < truth - 1e-6, "QuickHull no longer drops the point: the test lost its mechanism"

    assert mesh.hull_volume == pytest.approx(truth, rel=1e-13)
    ext = exterior_volume(mesh)
    # the invariant the checker uses; before the fix: 1.3e-6 of 4 off (container missed the bump)
    assert abs(ext.volume - (mesh.hull_volume - mesh.volume)) <= 1e-9 * ext.container_volume
    assert ext.volume > 0  # the top triangles not touching the raised vertex leave gaps
    assert ext.overlap_volume == pytest.approx(0.0, abs=1e-12) and len(ext.folded_pairs) == 0


@pytest.mark.parametrize("offset", [0.0, 1e4])
def test_convex_hull_contains_every_point_of_near_degenerate_sets(offset):
    rng = np.random.default_rng(3)
    grid = np.array(list(itertools.product(range(6), repeat=3)), float)
    on = (grid == 0) | (grid == 5)
    sets = {"grid": grid}
    for jitter in (1e-9, 1e-7, 1e-5):  # face points pushed out by less than QuickHull sees
        sets[f"jitter {jitter}"] = grid + on * np.sign(grid - 2.5) * rng.uniform(0, jitter, grid.shape)
    x = rng.normal(size=(1500, 3))
    sets["sphere"] = x / np.linalg.norm(x, axis=1, keepdims=True)
    t = rng.uniform(0, 2 * np.pi, 800)
    sets["cylinder"] = np.column_stack([np.cos(t), np.sin(t), rng.integers(0, 4, 800)])
    for name, p in sets.items():
        p = p + offset
        v, tr = convex_hull(p)
        outside, closed, inputs = hull_violations(p, v, tr)
        assert (outside, closed, inputs) == (0, True, True), name
    # coplanar points add nothing: a cube grid's hull is its 12 corner triangles
    v, tr = convex_hull(grid + offset)
    assert len(tr) == 12 and surface_volume(v, tr) == pytest.approx(125.0, rel=1e-13)


def test_convex_hull_rejects_bad_points():
    with pytest.raises(ValueError, match=r"\(n, 3\)"):
        convex_hull(np.zeros((5, 2)))


# ---- mechanism 2: overlapping tets are diagnosed, not hidden --------------------------
def test_tet_folded_into_its_neighbour_is_reported_and_excluded_once():
    """Tet 1 shares a face with tet 0 and lies inside it (it is inverted in the 'file', the
    reader flips it, as on comb): its volume is covered twice."""
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [0.2, 0.2, 0.2]], float)
    mesh = build_mesh(pts, np.array([[0, 1, 2, 3], [0, 2, 1, 4]]), {})
    assert mesh.reoriented == 1
    assert np.array_equal(folded_faces(mesh), [[0, 1]])
    with pytest.warns(RuntimeWarning, match=r"overlap by 0\.0333333.*file ids \[0, 1\]"):
        ext = exterior_volume(mesh)
    assert ext.solid_volume == pytest.approx(1 / 6, rel=1e-12)       # the union is tet 0
    assert ext.overlap_volume == pytest.approx(0.2 / 6, rel=1e-12)   # tet 1, counted twice
    assert ext.is_empty and ext.volume == 0.0
    assert ext.volume == pytest.approx(ext.container_volume - ext.solid_volume, abs=1e-15)


def test_interior_fold_overlap_is_twice_the_inverted_volume():
    """Moving an interior vertex across its star inverts tets without touching the boundary:
    the signed volumes still cover the cube once, so the union is the cube (8) and the
    overlap is twice the inverted tets' volume."""
    pts, tets = kuhn_grid(2, 2, 2)
    pts[point_index(pts, [1, 1, 1])] = [1.9, 0.3, 1.2]
    sv = signed_volumes(pts, tets)
    assert np.sum(sv < 0) == 2
    mesh = build_mesh(pts, tets, {})
    with pytest.warns(RuntimeWarning, match="tets overlap"):
        ext = exterior_volume(mesh)
    assert ext.solid_volume == pytest.approx(8.0, rel=1e-12)
    assert ext.overlap_volume == pytest.approx(-2 * sv[sv < 0].sum(), rel=1e-9)
    assert ext.is_empty
    inverted = set(np.flatnonzero(sv < 0).tolist())
    assert inverted <= set(mesh.cell_ids[np.unique(ext.folded_pairs)].tolist())


def test_valid_meshes_have_no_fold_and_no_warning(recwarn):
    pts, tets = kuhn_grid(3, 2, 2)
    keep = np.ones(len(tets), bool)
    keep[:6] = False  # one cube missing at a corner: concave
    mesh = TetMesh(pts, tets[keep])
    ext = exterior_volume(mesh)
    assert len(folded_faces(mesh)) == 0 and not [w for w in recwarn if w.category is RuntimeWarning]
    # the hull cuts the missing corner off along its three far corners: 1 - 1/6
    assert ext.volume == pytest.approx(5 / 6, rel=1e-12)
    assert abs(ext.volume - (mesh.hull_volume - mesh.volume)) <= 1e-9 * ext.container_volume


# ---- comb ---------------------------------------------------------------------------
def test_comb_exterior_is_hull_minus_the_union_of_its_tets(shared_data):
    from tetra_convexify.core.mesh.readers import read_mesh

    mesh = read_mesh(shared_data / "comb" / "comb.off")
    with pytest.warns(RuntimeWarning, match="tets overlap"):
        ext = exterior_volume(mesh)
    cvol = ext.container_volume
    # mechanism 1: every boundary point inside the hull (QuickHull left 80 outside, 3.5e-6)
    bpts = mesh.points[np.unique(mesh.boundary_faces)]
    v, t = convex_hull(bpts)
    assert hull_violations(bpts, v, t) == (0, True, True)
    assert ext.container_volume == pytest.approx(mesh.hull_volume, rel=1e-13)
    # mechanism 2: the two folded hexes, file ids 195 and 8876 reoriented by the reader
    folded = np.unique(ext.folded_pairs)
    assert mesh.reoriented == 2
    assert set(mesh.cell_ids[folded].tolist()) == {190, 195, 197, 8873, 8876, 8879}
    # independent overlap: sum minus exact union over every tet touching a folded tet
    near = np.flatnonzero(np.isin(mesh.tets, mesh.tets[folded]).any(axis=1))
    local = float(mesh.volumes[near].sum()) - tet_union_volume(mesh.points, mesh.tets[near])
    assert local == pytest.approx(3.0552e-4, rel=1e-4)
    assert abs(ext.overlap_volume - local) <= 1e-9 * cvol
    # tet 195 lies wholly inside its neighbour 197
    i195, i197 = (int(np.flatnonzero(mesh.cell_ids == k)[0]) for k in (195, 197))
    both = tet_union_volume(mesh.points, mesh.tets[[i195, i197]])
    assert both == pytest.approx(mesh.volumes[i197], rel=1e-12)
    # the exact invariant: hull minus the union of the tets
    assert abs(ext.volume - (mesh.hull_volume - (mesh.volume - local))) <= 1e-9 * cvol
    assert abs(ext.volume - (ext.container_volume - ext.solid_volume)) <= 1e-12 * cvol
    # and what a check against the plain sum of tet volumes sees: exactly the overlap
    assert (ext.volume - (mesh.hull_volume - mesh.volume)) == pytest.approx(local, rel=1e-6)
