"""Convexification: exterior volume, cutting loop, result object, export.

Truth comes from meshes whose answer is known by construction (cube grids with cubes
removed) and from the invariant checker, which is itself shown to catch broken results.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tetra_convexify.core.convexify.result import ConvexifyCancelled
from tetra_convexify.core.convexify.cutting import convexify
from tetra_convexify.core.convexify.check import check_convexification
from tetra_convexify.core.convexify.exterior import exterior_volume
from tetra_convexify.core.geometry.surfaces import split_nonmanifold_vertices
from tetra_convexify.core.convexify.result import BOUNDARY, CUT, Convexification
from tetra_convexify.core.mesh.tetmesh import TetMesh
from tetra_convexify.sample_scenes.gen_blocks import make_voxel_mesh

def grid_mesh(mask, jitter=0.0, seed=0) -> TetMesh:
    """Cubes of a boolean voxel mask, each split into 6 tets; ``jitter`` moves grid points."""
    return make_voxel_mesh(mask, jitter, seed)


def pit_mesh():
    m = np.ones((3, 3, 2), bool)
    m[1, 1, 1] = False  # a one-cube pit in the top layer: exterior = that cube
    return grid_mesh(m)


# ---- exterior -------------------------------------------------------------------
def test_convex_mesh_has_empty_exterior_and_no_cells():
    mesh = grid_mesh(np.ones((3, 2, 2), bool))  # hull faces triangulated unlike the grid
    assert exterior_volume(mesh).is_empty
    assert exterior_volume(mesh, "bbox").is_empty
    conv = convexify(mesh)
    assert conv.n_cells == 0 and check_convexification(mesh, conv) == []


def test_pit_exterior_is_the_missing_cube_with_traced_faces():
    mesh = pit_mesh()
    ext = exterior_volume(mesh)
    assert len(ext.pieces) == 1
    assert ext.volume == pytest.approx(1.0, rel=1e-12)
    v, t, lab = ext.pieces[0]
    b = len(mesh.boundary_faces)
    # five pit walls/floor come from boundary triangles, the lid from the hull
    from_boundary = lab < b
    area = 0.5 * np.linalg.norm(np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]]), axis=1)
    assert area[from_boundary].sum() == pytest.approx(5.0)
    assert area[~from_boundary].sum() == pytest.approx(1.0)
    # every traced boundary triangle lies inside the pit's walls (x, y in [1, 2], z in [1, 2])
    p = mesh.points[mesh.boundary_faces[lab[from_boundary]]]
    assert p.min() >= 1 - 1e-12 and p.max() <= 2 + 1e-12


def test_internal_cavity_is_an_exterior_component():
    m = np.ones((3, 3, 3), bool)
    m[1, 1, 1] = False
    mesh = grid_mesh(m)
    ext = exterior_volume(mesh)
    assert len(ext.pieces) == 1 and ext.volume == pytest.approx(1.0)
    assert np.all(ext.pieces[0][2] < len(mesh.boundary_faces))  # walls only: no hull face


def test_disconnected_mesh_and_edge_and_vertex_contact():
    edge = np.zeros((2, 2, 1), bool)
    edge[0, 0] = edge[1, 1] = True  # two cubes sharing one edge
    vert = np.zeros((2, 2, 2), bool)
    vert[0, 0, 0] = vert[1, 1, 1] = True  # two cubes sharing one vertex
    apart = np.zeros((3, 1, 1), bool)
    apart[0] = apart[2] = True  # two separate cubes
    for mask in (edge, vert, apart):
        mesh = grid_mesh(mask)
        ext = exterior_volume(mesh)
        assert ext.volume == pytest.approx(mesh.hull_volume - mesh.volume, rel=1e-12)
        conv = convexify(mesh)
        assert check_convexification(mesh, conv) == []


def test_split_nonmanifold_vertices_makes_every_edge_manifold():
    mesh = grid_mesh(np.array([[[True], [False]], [[False], [True]]]))
    f = mesh.boundary_faces
    v, t, src = split_nonmanifold_vertices(mesh.points, f)
    assert np.array_equal(v, mesh.points[src])
    e = np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1)
    _, cnt = np.unique(e, axis=0, return_counts=True)
    assert np.all(cnt == 2)
    assert len(v) == len(np.unique(f)) + 2  # the shared edge's two vertices are doubled


def test_bad_arguments_raise_clear_errors():
    mesh = pit_mesh()
    with pytest.raises(ValueError, match="exterior"):
        exterior_volume(mesh, "sphere")
    with pytest.raises(ValueError, match="candidates"):
        convexify(mesh, candidates=0)


# ---- the cutting loop -------------------------------------------------------------
def test_pit_gives_one_cell_with_exact_provenance():
    mesh = pit_mesh()
    conv = convexify(mesh)
    assert conv.n_cells == 1 and conv.cuts == 0
    assert conv.faces_per_cell == 6
    assert conv.contact_area.sum() == pytest.approx(5.0)
    assert np.all(conv.contact_tet == mesh.boundary_tet[conv.contact_tri])
    assert np.all(conv.contact_local == mesh.boundary_local[conv.contact_tri])
    assert sorted(np.unique(conv.face_kind)) == [BOUNDARY, 2]  # five boundary faces, one hull lid
    assert check_convexification(mesh, conv) == []


def test_l_shaped_exterior_needs_a_cut_with_matching_pair():
    m = np.ones((3, 3, 2), bool)
    m[0:2, 0, 1] = False
    m[0, 0:2, 1] = False  # an L-shaped notch in a corner of the top layer
    mesh = grid_mesh(m)
    conv = convexify(mesh)
    assert conv.n_cells == 2 and conv.cuts == 1
    assert len(conv.cut_pairs) == 1 and conv.cut_area[0] > 0.5
    a, b = conv.cut_pairs[0]
    n, d = conv.cut_planes[0, :3], conv.cut_planes[0, 3]
    assert np.all(conv.cell_verts(a) @ n + d <= 1e-9) and np.all(conv.cell_verts(b) @ n + d >= -1e-9)
    assert check_convexification(mesh, conv) == []


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("exterior", ["hull", "bbox"])
def test_invariants_on_random_masks(seed, exterior):
    mask = np.random.default_rng(seed).random((4, 4, 4)) < 0.65
    mesh = grid_mesh(mask)
    conv = convexify(mesh, exterior=exterior, candidates=5, seed=seed)
    assert conv.n_cells > 0
    assert check_convexification(mesh, conv) == []


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_invariants_on_jittered_meshes(seed):
    mask = np.random.default_rng(10 + seed).random((4, 4, 3)) < 0.8
    mesh = grid_mesh(mask, jitter=0.12, seed=seed)
    conv = convexify(mesh, candidates=10, seed=seed)
    assert conv.stuck_cells == 0
    assert check_convexification(mesh, conv) == []


SAMPLES = ["blunt_fin", "cavity_sphere", "oring_seam", "pinwheel_bars", "tunnel_block", "cube_grid"]


@pytest.mark.parametrize("name", SAMPLES)
def test_invariants_on_samples(name):
    generators = pytest.importorskip("tetra_convexify.sample_scenes.generators")
    mesh = getattr(generators, f"make_{name}")(size=2)
    for exterior in ("hull", "bbox"):
        conv = convexify(mesh, exterior=exterior)
        assert check_convexification(mesh, conv) == [], (name, exterior)


def test_blunt_fin_with_bounding_box_needs_a_handful_of_cells():
    generators = pytest.importorskip("tetra_convexify.sample_scenes.generators")
    conv = convexify(generators.make_blunt_fin(size=3), exterior="bbox")
    assert 1 <= conv.n_cells <= 5


def test_same_seed_same_result_and_seeds_matter():
    mesh = grid_mesh(np.random.default_rng(3).random((4, 4, 4)) < 0.6)
    a = convexify(mesh, candidates=3, seed=7).to_arrays()
    b = convexify(mesh, candidates=3, seed=7).to_arrays()
    for k in a:
        if k != "seconds":
            assert np.array_equal(a[k], b[k]), k
    others = [convexify(mesh, candidates=3, seed=s) for s in range(1, 6)]
    key = lambda c: (c.n_cells, c.cuts, round(float(c.face_area.sum()), 9))
    assert len({key(c) for c in others} | {key(Convexification.from_arrays(a))}) > 1


def test_round_trip_through_flat_arrays():
    mesh = grid_mesh(np.random.default_rng(4).random((4, 4, 3)) < 0.7)
    conv = convexify(mesh)
    d = conv.to_arrays()
    assert all(isinstance(v, np.ndarray) for v in d.values())
    back = Convexification.from_arrays(dict(d))
    for f in dataclasses.fields(Convexification):
        x, y = getattr(conv, f.name), getattr(back, f.name)
        assert np.array_equal(np.asarray(x), np.asarray(y)), f.name
    assert back.stats() == conv.stats()
    assert set(conv.stats()) >= {"tets", "boundary_faces", "imaginary_cells", "imaginary_faces_mean", "cuts",
                                 "exterior_volume", "seconds"}
    with pytest.raises(KeyError, match="cut_pairs"):
        Convexification.from_arrays({k: v for k, v in d.items() if k != "cut_pairs"})


def test_progress_and_cancel():
    mesh = grid_mesh(np.random.default_rng(5).random((4, 4, 4)) < 0.6)
    seen = []
    convexify(mesh, progress=lambda f, msg: seen.append(f))
    assert seen and all(0 <= f <= 1 for f in seen) and seen[-1] == pytest.approx(1.0)
    assert all(b >= a - 1e-12 for a, b in zip(seen, seen[1:]))
    calls = []
    with pytest.raises(ConvexifyCancelled):
        convexify(mesh, should_cancel=lambda: calls.append(1) or len(calls) > 3)


# ---- the checker catches broken results --------------------------------------------
def _broken_variants(conv: Convexification):
    d = conv.to_arrays()
    out = {}
    # drop a cell: remove its triangles and faces from the arrays
    x = {k: v.copy() for k, v in d.items()}
    c = int(np.argmax(conv.cell_volume))
    f0, f1 = conv.cell_face_offsets[c], conv.cell_face_offsets[c + 1]
    keep_f = np.ones(len(conv.face_cell), bool)
    keep_f[f0:f1] = False
    lo = conv.face_loop_offsets
    keep_l = np.repeat(keep_f, np.diff(lo))
    x["face_loops"] = conv.face_loops[keep_l]
    x["face_loop_offsets"] = np.concatenate([[0], np.cumsum(np.diff(lo)[keep_f])])
    for k in ("face_planes", "face_cell", "face_kind", "face_area"):
        x[k] = d[k][keep_f]
    po = conv.part_offsets
    x["part_offsets"] = np.concatenate([[0], np.cumsum(np.diff(po)[keep_f])])
    keep_p = np.repeat(keep_f, np.diff(po))
    for k in ("part_kind", "part_ref", "part_tet", "part_local", "part_area"):
        x[k] = d[k][keep_p]
    cfo = conv.cell_face_offsets.copy()
    cfo[c + 1:] -= f1 - f0
    x["cell_face_offsets"] = cfo
    out["drop a cell"] = x
    # shift a vertex
    x = {k: v.copy() for k, v in d.items()}
    x["verts"][conv.face_loops[0]] += 0.3 * (conv.verts.max(0) - conv.verts.min(0))
    out["shift a vertex"] = x
    # flip a plane
    x = {k: v.copy() for k, v in d.items()}
    x["face_planes"][0] *= -1
    out["flip a plane"] = x
    # remove a contact
    x = {k: v.copy() for k, v in d.items()}
    for k in ("contact_tri", "contact_cell", "contact_area", "contact_tet", "contact_local"):
        x[k] = d[k][1:]
    out["remove a contact"] = x
    # forget a cut interface (one direction)
    x = {k: v.copy() for k, v in d.items()}
    cut = np.flatnonzero(conv.part_kind == CUT)[0]
    x["part_area"][cut] = 0.0
    out["forget a cut part"] = x
    # reverse a cut plane
    x = {k: v.copy() for k, v in d.items()}
    x["cut_planes"][0] *= -1
    out["reverse a cut plane"] = x
    # list a cut pair a second time, the other way round (its plane reversed with it)
    x = {k: v.copy() for k, v in d.items()}
    x["cut_pairs"] = np.concatenate([d["cut_pairs"], d["cut_pairs"][:1, ::-1]])
    x["cut_planes"] = np.concatenate([d["cut_planes"], -d["cut_planes"][:1]])
    x["cut_area"] = np.concatenate([d["cut_area"], d["cut_area"][:1]])
    out["list a cut pair twice"] = x
    return out


def test_checker_fails_on_broken_results():
    m = np.ones((3, 3, 2), bool)
    m[0:2, 0, 1] = False
    m[0, 0:2, 1] = False
    mesh = grid_mesh(m)
    conv = convexify(mesh)
    assert check_convexification(mesh, conv) == []
    for what, arrays in _broken_variants(conv).items():
        problems = check_convexification(mesh, Convexification.from_arrays(arrays))
        assert problems, f"checker missed: {what}"


# ---- real meshes ------------------------------------------------------------------
def test_fire_room_cavities(shared_data):
    from tetra_convexify.core.mesh.readers import read_mesh

    mesh = read_mesh(shared_data / "fire_room" / "fire_room.off")
    conv = convexify(mesh)
    assert check_convexification(mesh, conv) == []
    assert conv.n_cells <= 0.07 * mesh.n_tets


# ---- export -------------------------------------------------------------------------
@pytest.mark.parametrize("ext", ["obj", "ply", "stl", "glb", "gltf"])
def test_export_writes_one_body_per_cell(tmp_path, ext):
    trimesh = pytest.importorskip("trimesh")
    from tetra_convexify.core.graph import connected_components
    from tetra_convexify.core.convexify.export import export_cells

    mesh = grid_mesh(np.random.default_rng(6).random((4, 4, 2)) < 0.6)
    conv = convexify(mesh)
    path = export_cells(conv, tmp_path / f"cells.{ext}")
    if ext == "obj":
        assert path.read_text().count("\no ") == conv.n_cells
    scene = trimesh.load(path, process=False, force="scene")
    geoms = list(scene.geometry.values())
    if ext in ("glb", "gltf"):
        assert len(geoms) == conv.n_cells
    vol = sum(abs(g.volume) for g in geoms)
    assert vol == pytest.approx(conv.cell_volume.sum(), rel=1e-5)
    if ext == "ply":  # one mesh; each cell keeps its own vertices: one component per cell
        (g,) = geoms
        f = g.faces
        lab = connected_components(len(g.vertices), np.r_[f[:, 0], f[:, 1]], np.r_[f[:, 1], f[:, 2]])
        assert len(np.unique(lab[f[:, 0]])) == conv.n_cells
    with pytest.raises(ValueError, match="unsupported"):
        export_cells(conv, tmp_path / "cells.xyz")


@pytest.mark.parametrize("ext", ["obj", "ply", "glb", "gltf"])
def test_cells_exported_far_from_the_origin_keep_their_volumes(tmp_path, ext):
    """A 0.4-unit mesh at site coordinates (x = 5e6, where a 32-bit float is 0.5 apart):
    every body read back has its cell's volume, the scene formats holding 32-bit positions
    about a 64-bit node translation; STL, 32-bit by format, is refused with a message."""
    trimesh = pytest.importorskip("trimesh")
    from tetra_convexify.core.convexify.export import export_cells
    from tetra_convexify.core.mesh.tetmesh import TetMesh

    grid = grid_mesh(np.random.default_rng(6).random((4, 4, 2)) < 0.6)
    pts = (grid.points - grid.points.min(axis=0)) * (0.4 / np.ptp(grid.points, axis=0).max()) + [5e6, 4e6, 10.0]
    mesh = TetMesh(pts, grid.tets)
    conv = convexify(mesh, candidates=5)
    assert conv.n_cells >= 2
    scene = trimesh.load(export_cells(conv, tmp_path / f"cells.{ext}"), process=False, force="scene")
    geoms = scene.dump() if ext in ("glb", "gltf") else list(scene.geometry.values())  # dump: node transforms applied
    got = np.sort([abs(g.volume) for g in geoms])
    if ext in ("glb", "gltf"):
        assert len(geoms) == conv.n_cells
        assert got == pytest.approx(np.sort(conv.cell_volume), rel=1e-4)
        assert np.all(np.abs(np.array([g.bounds.mean(axis=0)[0] for g in geoms]) - 5e6) < 1.0)  # placed where they belong
    else:  # text with 64-bit digits, or one 64-bit PLY mesh: the bodies together
        assert got.sum() == pytest.approx(conv.cell_volume.sum(), rel=1e-6)
    with pytest.raises(ValueError, match="32-bit"):
        export_cells(conv, tmp_path / "cells.stl")


def test_splitting_long_cells_removes_spurious_cycles():
    """The tunnel block's imaginary cells are three long boxes, one per tunnel: each ties
    the far ends of its tunnel into one graph node, and some views then find cyclic groups
    of hundreds of tets. Cutting cells longer than 3x their width keeps every invariant and
    leaves no cycle in the same views."""
    from tetra_convexify.core.convexify.check import check_convexification
    from tetra_convexify.core.visibility.mpvo import mpvo_order
    from tetra_convexify.core.visibility.sortgraph import build_sort_graph
    from tetra_convexify.sample_scenes.generators import make_sample

    mesh = make_sample("tunnel_block", 2)
    dirs = np.random.default_rng(0).normal(size=(12, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)

    def grouped_tets(conv):  # the sort graph's own groups (no per-view group resolution)
        g = build_sort_graph(mesh, conv)
        return [sum(len(x) for x in mpvo_order(g, direction=d, mesh=mesh, resolve=False).groups) for d in dirs]

    plain = convexify(mesh)
    split = convexify(mesh, max_elongation=3.0)
    assert check_convexification(mesh, split) == []
    assert split.n_cells > plain.n_cells
    assert max(grouped_tets(plain)) > 100  # the raw graph has the spurious cycles without the split
    assert max(grouped_tets(split)) == 0


def test_cells_touching_many_boundary_triangles_are_split_until_none_is_long_and_busy():
    # the tunnel block's plain cells each touch some 200 boundary triangles; with
    # max_contacts = 32 every cell touching more is too short to split (its diameter within
    # the floor across its principal box), the invariants hold, and there are more cells
    from tetra_convexify.core.convexify.check import check_convexification
    from tetra_convexify.core.convexify.cutting import ELONGATION_MIN_LENGTH
    from tetra_convexify.sample_scenes.generators import make_sample

    mesh = make_sample("tunnel_block", 2)

    def contacts(conv):  # distinct boundary triangles per cell
        pairs = np.unique(np.stack([conv.contact_cell, conv.contact_tri], axis=1), axis=0)
        return np.bincount(pairs[:, 0], minlength=conv.n_cells)

    plain = convexify(mesh, candidates=5, seed=0)
    split = convexify(mesh, candidates=5, seed=0, max_contacts=32)
    assert contacts(plain).max() > 32
    assert check_convexification(mesh, split) == []
    assert split.n_cells > plain.n_cells
    diag = float(np.linalg.norm(mesh.bounds[1] - mesh.bounds[0]))
    off, verts = np.asarray(split.cell_vert_offsets), np.asarray(split.verts).reshape(-1, 3)
    for c in np.flatnonzero(contacts(split) > 32):  # the few busy cells left
        v = verts[off[c]:off[c + 1]]
        diameter = np.linalg.norm(v[:, None] - v[None], axis=2).max()
        assert diameter <= np.sqrt(3) * ELONGATION_MIN_LENGTH * diag


def test_long_cell_splits_stop_at_the_minimum_length():
    # a needle 1 long and 1e-3 wide: longer than 4 times its width, so it is split across
    # its axis at its middle; below the minimum length (a dust needle) it is left whole,
    # where halving it down to 4 widths would take about 8 splits per needle and level
    from tetra_convexify.core.convexify.cutting import elongation_plane

    corners = np.array([[x, y, z] for x in (0.0, 1.0) for y in (0.0, 1e-3) for z in (0.0, 1e-3)])
    plane = elongation_plane(corners, 4.0)
    assert plane is not None and np.allclose(np.abs(plane[:3]), [1, 0, 0]) and np.isclose(abs(plane[3]), 0.5)
    assert elongation_plane(corners, 4.0, min_length=2.0) is None
    assert elongation_plane(corners, 4.0, min_length=0.5) is not None
    assert elongation_plane(corners * [1, 300, 300], 4.0) is None  # 1 x 0.3: not elongated


# ---- bookkeeping where two cuts are nearly coplanar -------------------------------
def _wedge_stack(delta):
    """Three convex cells by hand: cut 0 (z = 0) then cut 1 (z = delta (x - 1), crossing it
    at x = 1) below it. A lies under both, a thin wedge W between them for x < 1, C above
    z = 0. A's top is one face (the bend is far below the tolerance) made of a cut-0 half
    and a cut-1 half; the truth: A-C and A-W and W-C each touch over area 1 (up to delta)."""
    from tetra_convexify.core.convexify.exterior import Exterior

    mesh = TetMesh(np.array([[5.0, 5, 5], [6, 5, 5], [5, 6, 5], [5, 5, 6]]), np.array([[0, 1, 2, 3]]))
    b, cut_base = 4, 4 + 6
    n1 = np.array([-delta, 0.0, 1.0]) / np.hypot(delta, 1.0)
    cut_planes = np.array([[0.0, 0, 1, 0], [*n1, delta / np.hypot(delta, 1.0)]])
    c0, c1, side = cut_base, cut_base + 2, b  # front labels of the cuts (+1: behind), a container label

    def cell(pts, loops):
        """Closed triangle mesh of a convex cell from its faces (vertex loops, labels)."""
        v = np.array(pts, dtype=float)
        mid = v.mean(axis=0)
        tris, labs = [], []
        for loop, lab in loops:
            p = v[loop]
            if np.cross(p[1] - p[0], p[2] - p[0]) @ (p.mean(axis=0) - mid) < 0:
                loop = loop[::-1]
            tris += [[loop[0], loop[i], loop[i + 1]] for i in range(1, len(loop) - 1)]
            labs += [lab] * (len(loop) - 2)
        return v, np.array(tris, dtype=np.int64), np.array(labs, dtype=np.int64)

    dz = -delta
    a = cell([(0, y, -1) for y in (0, 1)] + [(2, y, -1) for y in (0, 1)] + [(x, y, z) for y in (0, 1) for x, z in
                                                                              ((0, dz), (1, 0), (2, 0))],
             [([0, 2, 3, 1], side), ([0, 1, 7, 4], side), ([2, 3, 9, 6], side), ([0, 2, 6, 5, 4], side),
              ([1, 3, 9, 8, 7], side), ([4, 5, 8, 7], c1 + 1), ([5, 6, 9, 8], c0 + 1)])
    w = cell([(x, y, z) for y in (0, 1) for x, z in ((0, dz), (0, 0), (1, 0))],
             [([0, 1, 2], side), ([3, 4, 5], side), ([0, 1, 4, 3], side), ([1, 2, 5, 4], c0 + 1), ([0, 2, 5, 3], c1)])
    c = cell([(x, y, z) for x in (0, 2) for y in (0, 1) for z in (0, 1)],
             [([0, 2, 6, 4], c0), ([1, 3, 7, 5], side), ([0, 1, 3, 2], side), ([4, 5, 7, 6], side),
              ([0, 1, 5, 4], side), ([2, 3, 7, 6], side)])
    cells = [a, w, c]
    ext = Exterior(kind="hull", pieces=[], container_planes=np.zeros((6, 4)), n_boundary=b, volume=0.0,
                   container_volume=1.0, scale=3.0)
    from tetra_convexify.core.convexify.assembly import build_convexification

    conv = build_convexification(mesh, ext, cells, cut_base=cut_base, n_cuts=2, seconds=0.0, candidates=1, seed=0,
                                 rejected=0, stuck=0, tol=3e-6, cut_planes=cut_planes,
                                 absorbed=[np.zeros(0, np.int64), np.zeros(0, np.int64)])
    return conv


def test_cut_interfaces_of_a_face_spanning_two_nearly_coplanar_cuts():
    conv = _wedge_stack(1e-7)
    a_top = [f for f in range(conv.cell_face_offsets[0], conv.cell_face_offsets[1]) if conv.face_planes[f, 2] > 0.99]
    assert len(a_top) == 1  # the bend is below the tolerance: one face of A
    area = {tuple(sorted(p)): s for p, s in zip(conv.cut_pairs.tolist(), conv.cut_area)}
    # whole face polygons would credit C with all of A's top (area 2): it lies across W on half
    assert set(area) == {(0, 1), (0, 2), (1, 2)}
    for s in area.values():
        assert s == pytest.approx(1.0, rel=1e-6)
    f = a_top[0]
    parts = conv.part_area[conv.part_offsets[f]:conv.part_offsets[f + 1]].sum()
    assert parts == pytest.approx(conv.face_area[f], rel=1e-9)


def test_bisector_plane_of_a_reflex_edge_leaves_both_sides_convex_there():
    """The fallback plane through a reflex edge halves its dihedral angle: for an L-shaped
    prism (inner corner at x = y = 1) it is the plane x = y, and both halves are convex."""
    from tetra_convexify.core.convexify.cutting import bisector_planes
    from tetra_convexify.core.convexify.cut_selection import reflex_edges
    from tetra_convexify.core.geometry.triangles import triangle_planes

    ring = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], float)
    v = np.concatenate([np.column_stack([ring, np.zeros(6)]), np.column_stack([ring, np.ones(6)])])
    t = [[0, i + 1, i] for i in (4, 3, 2, 1)] + [[6, 6 + i, 6 + i + 1] for i in (1, 2, 3, 4)]
    for i in range(6):
        j = (i + 1) % 6
        t += [[i, j, j + 6], [i, j + 6, i + 6]]
    t = np.array(t)
    t1, t2, refl = reflex_edges(v, t, 1e-9)
    assert refl.sum() == 1  # the inner vertical edge
    plane = bisector_planes(v, t, t1[refl], t2[refl], triangle_planes(v, t)[0])[0]
    n = plane[:3] * np.sign(plane[0])
    assert np.allclose(n, [1 / np.sqrt(2), -1 / np.sqrt(2), 0]) and abs(plane[:3] @ [1, 1, 0.5] + plane[3]) < 1e-12


# ---- real coordinates: the core works in the mesh's local frame ---------------------
def test_a_small_part_far_from_the_origin_convexifies_like_at_the_origin():
    """A 0.4-unit pit mesh at x = 5e6 (UTM metres): same cells as the unit one, scaled and
    moved, in file coordinates; exterior volume the pit's, checker empty."""
    from tetra_convexify.core.convexify.check import nonconvex_summary

    base = pit_mesh()
    s, shift = 0.4 / 3, np.array([5e6, -2e6, 1e3])
    far = TetMesh(base.points * s + shift, base.tets)
    c0, c1 = convexify(base, candidates=5), convexify(far, candidates=5)
    assert c1.n_cells == c0.n_cells == 1
    assert c1.exterior_volume == pytest.approx(s ** 3, rel=1e-7)
    assert np.abs(c1.verts - shift).max() <= 0.4 * 1.01  # file coordinates
    assert check_convexification(far, c1) == []
    assert nonconvex_summary(far, c1)["hull_excess"] == 0


def test_coordinates_that_cannot_resolve_the_mesh_are_refused_with_the_figures():
    from tetra_convexify.core.errors import MeshError

    base = pit_mesh()
    tiny_far = TetMesh(base.points * 0.01 + 1e12, base.tets)  # 0.01 edges at 1e12
    with pytest.raises(MeshError, match="float64 resolves"):
        convexify(tiny_far)


def test_parts_far_apart_are_refused_with_a_clear_message():
    cube = grid_mesh(np.ones((1, 1, 1), bool))
    n = len(cube.points)
    two = TetMesh(np.concatenate([cube.points, cube.points + [1e9, 0, 0]]), np.concatenate([cube.tets, cube.tets + n]))
    with pytest.raises(ValueError, match="far apart"):
        convexify(two)


# ---- merging convex neighbours ----------------------------------------------------------
def _box_piece(lo, hi, labels):
    from tetra_convexify.sample_scenes.gen_blocks import make_voxel_mesh as mk

    m = mk(np.ones((1, 1, 1), bool))
    f = m.boundary_faces
    v = lo + m.points * (np.asarray(hi, float) - lo)
    u, inv = np.unique(f, return_inverse=True)
    return v[u], inv.reshape(-1, 3), labels(v[u][inv.reshape(-1, 3)])


def test_convex_neighbours_merge_and_an_l_shape_does_not():
    """Two boxes on the two sides of cut 0: stacked to a box they merge into one cell of
    their summed volume; an L (the top box over half the bottom one) stays two."""
    from tetra_convexify.core.convexify.merging import merge_convex_neighbours
    from tetra_convexify.core.geometry.surfaces import surface_volume

    cut_base = 100  # labels below are "boundary"; 100 + 2*0 + side marks cut 0's faces

    def lab(side):
        return lambda p: np.where(np.all(np.abs(p[:, :, 2] - 1.0) < 1e-12, axis=1), cut_base + side, 0)

    bottom = _box_piece(np.zeros(3), [2, 1, 1], lab(1))     # below z = 1: behind cut 0
    top = _box_piece(np.array([0, 0, 1.0]), [2, 1, 2], lab(0))  # above: in front
    plane = np.array([[0, 0, 1, -1.0]])
    cells, merged = merge_convex_neighbours([bottom, top], 1e-9, cut_base, plane)
    assert merged == 1 and len(cells) == 1
    assert surface_volume(cells[0].verts, cells[0].tris) == pytest.approx(4.0, rel=1e-12)
    half = _box_piece(np.array([0, 0, 1.0]), [1, 1, 2], lab(0))
    cells, merged = merge_convex_neighbours([bottom, half], 1e-9, cut_base, plane)
    assert merged == 0 and len(cells) == 2


def test_merging_convex_neighbours_never_adds_cells_and_keeps_the_checker_empty():
    rng = np.random.default_rng(3)
    mask = np.ones((6, 6, 3), bool)
    mask[:, :, 1:] = rng.random((6, 6, 2)) > 0.35
    mesh = grid_mesh(mask)
    for k in (1, 5):
        plain = convexify(mesh, candidates=k, merge_convex=False)
        merged = convexify(mesh, candidates=k)
        assert merged.n_cells <= plain.n_cells
        assert check_convexification(mesh, merged) == []


def test_exact_convexity_count_sees_a_dent():
    """convexity_violations: 0 for the cells of an axis-aligned voxel exterior (exactly
    convex), > 0 once one vertex of a cell is pushed inwards."""
    from tetra_convexify.core.convexify.check import convexity_violations

    conv = convexify(pit_mesh())
    assert convexity_violations(conv).max() == 0
    dented = Convexification.from_arrays(conv.to_arrays())
    v = dented.verts.copy()
    c = v[dented.cell_vert_offsets[0]:dented.cell_vert_offsets[1]].mean(axis=0)
    v[dented.cell_vert_offsets[0]] += 0.01 * (c - v[dented.cell_vert_offsets[0]])
    dented.verts = v
    assert convexity_violations(dented)[0] > 1e-4


# ---- cut pairs' planes against the cells' vertices --------------------------------
def _box_cell(lo, hi, labels):
    """Closed triangle mesh of an axis box; labels[(axis, side)] names each face (side 0: low)."""
    v = np.array([[(hi if (i >> k) & 1 else lo)[k] for k in range(3)] for i in range(8)], dtype=float)
    tris, labs = [], []
    for ax in range(3):
        for side in (0, 1):
            q = [i for i in range(8) if (i >> ax) & 1 == side]
            a, b = [(ax + 1) % 3, (ax + 2) % 3]
            loop = sorted(q, key=lambda i: np.arctan2(v[i, b] - 0.5 * (lo[b] + hi[b]), v[i, a] - 0.5 * (lo[a] + hi[a])))
            p = v[loop]
            if np.cross(p[1] - p[0], p[2] - p[0])[ax] * (1 if side else -1) < 0:
                loop = loop[::-1]
            tris += [[loop[0], loop[1], loop[2]], [loop[0], loop[2], loop[3]]]
            labs += [labels.get((ax, side), labels["other"])] * 2
    return v, np.array(tris, dtype=np.int64), np.array(labs, dtype=np.int64)


def _pair_side_errors(conv):
    """Per cut pair, how far the two cells' vertices lie on the wrong side of its plane."""
    out = []
    for (a, b), p in zip(conv.cut_pairs, conv.cut_planes):
        sa, sb = conv.cell_verts(a) @ p[:3] + p[3], conv.cell_verts(b) @ p[:3] + p[3]
        out.append(max(sa.max(), -sb.min()))
    return np.array(out)


def test_a_cut_absorbing_a_sliver_of_a_crossing_cut_keeps_its_pairs_plane_oriented():
    """Cut 1 (x = 1) parts A = [0,1]^3 from B = [1,2]x[0,1]^2 and absorbs a degenerate sliver
    labelled with cut 0 (z = 0, crossing it at right angles) along their line of contact, as
    the cutting loop records it. Joining the two cuts into one coplanar group gave the group a
    normal at right angles to cut 1 (dot product exactly 0), and the pair's plane came out
    pointing from B into A. Truth: A is behind x = 1 and B in front of it, from the vertices."""
    from tetra_convexify.core.convexify.assembly import build_convexification
    from tetra_convexify.core.convexify.exterior import Exterior

    mesh = TetMesh(np.array([[5.0, 5, 5], [6, 5, 5], [5, 6, 5], [5, 5, 6]]), np.array([[0, 1, 2, 3]]))
    b, cut_base = 4, 4 + 6
    c0, c1, side = cut_base, cut_base + 2, b  # FRONT labels of the cuts (+1: BEHIND), a container label
    cut_planes = np.array([[0.0, 0, 1, 0], [1.0, 0, 0, -1]])
    cells = [_box_cell(np.array([0.0, 0, 0]), np.array([1.0, 1, 1]), {(2, 0): c0, (0, 1): c1 + 1, "other": side}),
             _box_cell(np.array([1.0, 0, 0]), np.array([2.0, 1, 1]), {(2, 0): c0, (0, 0): c1, "other": side})]
    ext = Exterior(kind="hull", pieces=[], container_planes=np.zeros((6, 4)), n_boundary=b, volume=0.0,
                   container_volume=2.0, scale=3.0)
    conv = build_convexification(mesh, ext, cells, cut_base=cut_base, n_cuts=2, seconds=0.0, candidates=1, seed=0,
                                 rejected=0, stuck=0, tol=3e-6, cut_planes=cut_planes,
                                 absorbed=[np.zeros(0, np.int64), np.array([c0])])
    assert len(conv.cut_pairs) == 1 and conv.cut_area[0] == pytest.approx(1.0)
    assert _pair_side_errors(conv).max() <= 1e-12
    assert conv.cut_pairs[0].tolist() == [0, 1]


@pytest.mark.parametrize("seed", [3, 4])
def test_every_cut_pairs_plane_separates_its_cells_on_jittered_meshes(seed):
    mask = np.random.default_rng(20 + seed).random((4, 4, 3)) < 0.75
    mesh = grid_mesh(mask, jitter=0.1, seed=seed)
    for kw in (dict(), dict(reflex_bonus=False, merge_convex=False)):
        conv = convexify(mesh, candidates=5, seed=seed, **kw)
        assert len(conv.cut_pairs)
        scale = float(np.linalg.norm(mesh.bounds[1] - mesh.bounds[0]))
        assert _pair_side_errors(conv).max() <= 1e-9 * scale
        key = np.sort(conv.cut_pairs, axis=1)
        assert len(np.unique(key[:, 0] * conv.n_cells + key[:, 1])) == len(key)  # each pair once
