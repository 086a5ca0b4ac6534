"""Face loops of the imaginary cells: every face of a cell is a simple planar
polygon whose loop has exactly its triangles' area vector.

Hand-built box cells reproduce the ways the face construction went wrong on the real
meshes (fea_bracket_kiefer, comb): a face chained across bends each below the tolerance
that drifts off any plane; a face closed around a small bump (two boundary cycles, one
loop made of both); a face pinched at a vertex between two bumps (the old angle-sorted
fallback). The cells are convex up to the tolerance, as the cutting loop leaves them.
Truth: a triangulated disc's boundary loop has the sum of its triangles' area vectors
(3D shoelace), loop and triangle vertices lie within the tolerance of the face plane, no
loop passes a vertex twice, and the faces' cones add up to the cell's volume.
"""
from __future__ import annotations

import numpy as np
import pytest

from tetra_convexify.core.convexify.exterior import Exterior
from tetra_convexify.core.convexify.faces import boundary_loops, face_planes, planar_faces
from tetra_convexify.core.convexify.assembly import build_convexification
from tetra_convexify.core.mesh.tetmesh import TetMesh

TOL = 1e-3  # coplanarity tolerance handed to the face construction (cells of size 1)
B, CUT_BASE = 4, 4 + 6  # one-tet mesh: 4 boundary triangles, then 6 container labels


def _oriented(v, tris):
    """Triangles turned to face away from the cell's centre (the cells are star-shaped)."""
    tris = np.array(tris, dtype=np.int64)
    p = v[tris]
    nrm = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    flip = np.einsum("ij,ij->i", nrm, p.mean(axis=1) - v.mean(axis=0)) < 0
    tris[flip] = tris[flip][:, ::-1]
    return tris


def grid_box(z):
    """Closed cell over the unit square: bottom z = 0, top the grid of heights z (nx+1,
    ny+1) split along each square's diagonal, sides fanned. (verts, tris, labels)."""
    nx, ny = z.shape[0] - 1, z.shape[1] - 1
    i, j = np.meshgrid(np.arange(nx + 1), np.arange(ny + 1), indexing="ij")
    top = np.column_stack([i.ravel() / nx, j.ravel() / ny, z.ravel()])
    bot = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
    v = np.vstack([top, bot])
    t = lambda a, b: a * (ny + 1) + b
    nb = len(top)
    tris = [[nb, nb + 1, nb + 2], [nb, nb + 2, nb + 3]]
    for a in range(nx):
        for b in range(ny):
            tris += [[t(a, b), t(a + 1, b), t(a + 1, b + 1)], [t(a, b), t(a + 1, b + 1), t(a, b + 1)]]
    rims = [[nb] + [t(a, 0) for a in range(nx + 1)] + [nb + 1], [nb + 1] + [t(nx, b) for b in range(ny + 1)] + [nb + 2],
            [nb + 2] + [t(a, ny) for a in range(nx, -1, -1)] + [nb + 3], [nb + 3] + [t(0, b) for b in range(ny, -1, -1)] + [nb]]
    for ring in rims:  # each side is a convex polygon: a fan from its bottom corner
        tris += [[ring[0], ring[k], ring[k + 1]] for k in range(1, len(ring) - 1)]
    tris = _oriented(v, tris)
    return v, tris, np.full(len(tris), B, dtype=np.int64)  # all on container face 0


def build(cells):
    mesh = TetMesh(np.array([[5.0, 5, 5], [6, 5, 5], [5, 6, 5], [5, 5, 6]]), np.array([[0, 1, 2, 3]]))
    ext = Exterior(kind="hull", pieces=[], container_planes=np.zeros((6, 4)), n_boundary=B, volume=0.0,
                   container_volume=1.0, scale=1.0)
    return build_convexification(mesh, ext, cells, cut_base=CUT_BASE, n_cuts=0, seconds=0.0, candidates=1, seed=0,
                                 rejected=0, stuck=0, tol=TOL, cut_planes=np.zeros((0, 4)), absorbed=[])


def face_problems(conv, tol=TOL, scale=1.0):
    """Faces whose loop breaks an invariant, by kind (brute force, one face at a time)."""
    out = {"area": [], "loop off plane": [], "triangle off plane": [], "repeated vertex": [], "volume": []}
    lo, loops = conv.face_loop_offsets, conv.face_loops
    cell_vol = np.zeros(conv.n_cells)
    for f in range(len(conv.face_cell)):  # a few hundred faces at most
        c = conv.face_cell[f]
        o = conv.verts[conv.cell_vert_offsets[c]]
        loop = loops[lo[f]:lo[f + 1]]
        p = conv.verts[loop] - o
        vec = 0.5 * np.cross(p, np.roll(p, -1, axis=0)).sum(axis=0)
        t = conv.tris[conv.tri_face == f]
        q = conv.verts[t] - o
        tvec = 0.5 * np.cross(q[:, 1] - q[:, 0], q[:, 2] - q[:, 0]).sum(axis=0)
        # rounding of the shoelace about o: ulps of coordinates times the cell's size
        if np.linalg.norm(vec - tvec) > 1e-9 * np.linalg.norm(tvec) + 1e-13 * scale * scale:
            out["area"].append(f)
        n, d = conv.face_planes[f, :3], conv.face_planes[f, 3]
        if np.abs(conv.verts[loop] @ n + d).max() > tol:
            out["loop off plane"].append(f)
        if np.abs(conv.verts[t] @ n + d).max() > tol:
            out["triangle off plane"].append(f)
        if len(np.unique(loop)) != len(loop):
            out["repeated vertex"].append(f)
        cell_vol[c] += np.linalg.norm(vec) * -(d + n @ o) / 3.0  # the face's cone about o
    bad = np.abs(cell_vol - conv.cell_volume) > 1e-9 * np.abs(conv.cell_volume).max()
    out["volume"] = np.flatnonzero(bad).tolist()
    return {k: v for k, v in out.items() if v}


def top_faces(conv):
    return [f for f in range(len(conv.face_cell)) if conv.face_planes[f, 2] > 0.99]


# ---- the failure modes, one hand-built cell each -------------------------------------
def test_top_bending_below_the_tolerance_at_every_edge_splits_into_planar_faces():
    # z = 1 - c (x - 1/2)^2 over 20 strips: neighbours bend by 1e-3 rad (< 1.4e-3) and
    # their far vertices lie 5e-5 off each other's planes, so edge-by-edge chaining joins
    # the whole top; the arc's sagitta c / 4 = 2.5e-3 is more than twice TOL, so no
    # single plane holds it within TOL (the fea_bracket and comb non-planar faces)
    c = 0.01
    x = np.arange(21) / 20
    z = np.repeat((1 - c * (x - 0.5) ** 2)[:, None], 2, axis=1)
    conv = build([grid_box(z)])
    assert face_problems(conv) == {}
    assert len(top_faces(conv)) >= 2
    assert np.array_equal(conv.tris, grid_box(z)[1])  # the cell itself is untouched


def test_face_around_a_bump_is_a_disc_not_an_annulus():
    # an 8x8 flat top with its middle vertex raised by 5e-4 (< TOL): the six triangles
    # around it tilt by 4e-3..6e-3 rad and stay apart; the flat rest surrounds them, and
    # chained into one face it has two boundary cycles (comb cell 4937's face)
    z = np.ones((9, 9))
    z[4, 4] += 5e-4
    conv = build([grid_box(z)])
    assert face_problems(conv) == {}


def test_face_pinched_between_two_bumps_is_split_into_discs():
    # two raised vertices whose fans touch at the grid vertex (4, 4) between them: the flat
    # rest of the top meets itself there, its boundary passes that vertex twice, and the
    # old angle sort made a polygon of outer and inner vertices together
    z = np.ones((9, 9))
    z[3, 3] += 5e-4
    z[5, 5] += 5e-4
    conv = build([grid_box(z)])
    assert face_problems(conv) == {}
    flat = [f for f in top_faces(conv) if conv.face_planes[f, 2] > 1 - 1e-9]
    assert len(flat) >= 2  # the pinched region is more than one disc


def test_flat_box_keeps_one_face_per_side():
    conv = build([grid_box(np.ones((5, 4)))])
    assert face_problems(conv) == {}
    assert len(conv.face_cell) == 6
    assert conv.face_area == pytest.approx(np.ones(6), rel=1e-12)


# ---- the loop builder on its own -----------------------------------------------------
def _square_grid(n):
    """Triangles of an n x n grid of unit squares (vertex (a, b) is a * (n + 1) + b)."""
    t = lambda a, b: a * (n + 1) + b
    tris = []
    for a in range(n):
        for b in range(n):
            tris += [[t(a, b), t(a + 1, b), t(a + 1, b + 1)], [t(a, b), t(a + 1, b + 1), t(a, b + 1)]]
    return np.array(tris, dtype=np.int64), t


def test_boundary_loops_orders_a_disc_and_rejects_an_annulus_a_pinch_and_two_pieces():
    tris, t = _square_grid(3)
    nv = 16
    disc = np.zeros(len(tris), dtype=np.int64)
    lo, loops, simple = boundary_loops(tris, disc, 1, nv)
    assert simple.all()
    ring = [t(a, 0) for a in range(4)] + [t(3, b) for b in range(1, 4)] + [t(a, 3) for a in (2, 1, 0)] + [t(0, 2), t(0, 1)]
    k = list(loops).index(ring[0])
    assert list(np.roll(loops, -k)) == ring  # counter-clockwise, every boundary vertex once
    hole = disc.copy()
    hole[[8, 9]] = 1  # the middle square: face 0 is an annulus
    assert not boundary_loops(tris, hole, 2, nv)[2][0]
    pinch = disc.copy()
    pinch[[0, 1, 8, 9]] = 1  # squares (0, 0) and (1, 1) meet at one vertex: both faces pinch
    assert list(boundary_loops(tris, pinch, 2, nv)[2]) == [False, False]
    apart = disc.copy()
    apart[[0, 1, 16, 17]] = 1  # opposite corner squares: face 1 has two cycles, face 0 is a disc
    assert list(boundary_loops(tris, apart, 2, nv)[2]) == [True, False]


def test_planar_faces_labels_are_triangles_of_their_face_and_every_face_is_a_disc():
    z = np.ones((9, 9))
    z[3, 3] += 5e-4
    z[5, 5] += 5e-4
    v, tris, _ = grid_box(z)
    lab = planar_faces(v, tris, TOL)
    assert np.array_equal(lab[lab], lab)  # a face's label is one of its own triangles
    _, face = np.unique(lab, return_inverse=True)
    assert boundary_loops(tris, face.reshape(-1), int(face.max()) + 1, len(v))[2].all()


def test_face_planes_keep_the_cone_volume_of_a_bent_face_and_place_a_degenerate_one():
    v = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0.01], [0, 1, 0], [2, 0, 0], [3, 0, 0]])
    tris = np.array([[0, 1, 2], [0, 2, 3], [0, 4, 5]])  # a bent square, a zero-area triangle
    tri_face = np.array([0, 0, 1])
    o = np.array([[0.3, 0.2, -1.0]] * 3)  # any point: cones are measured from it
    centre = np.array([[0.5, 0.5, -1.0]] * 3)
    pl = face_planes(v, tris, tri_face, 2, o, centre)
    assert np.linalg.norm(pl[:, :3], axis=1) == pytest.approx([1.0, 1.0], rel=1e-12)
    q = v[tris[:2]] - o[0]
    cones = np.einsum("ij,ij->i", 0.5 * np.cross(q[:, 1] - q[:, 0], q[:, 2] - q[:, 0]), q.mean(axis=1)).sum()
    area = np.linalg.norm(0.5 * np.cross(q[:, 1] - q[:, 0], q[:, 2] - q[:, 0]).sum(axis=0))
    assert area * -(pl[0, 3] + pl[0, :3] @ o[0]) == pytest.approx(cones, rel=1e-12)
    assert np.abs(v[[0, 4, 5]] @ pl[1, :3] + pl[1, 3]).max() < 1e-12  # through the segment
    assert pl[1, :3] @ (v[4] - centre[0]) > 0  # facing away from the cell


# ---- the invariant on convexified samples --------------------------------------------
def jittered_voxels(mask, jitter, seed=0) -> TetMesh:
    """Cubes of a voxel mask, 6 tets each, grid points moved at random: slanted cuts."""
    from tetra_convexify.sample_scenes.gen_blocks import make_voxel_mesh

    return make_voxel_mesh(mask, jitter, seed)


def _check_samples(mesh):
    from tetra_convexify.core.convexify.cutting import REFLEX_RTOL, convexify

    conv = convexify(mesh)
    assert conv.n_cells > 0
    scale = float(np.linalg.norm(mesh.bounds[1] - mesh.bounds[0]))
    assert face_problems(conv, tol=REFLEX_RTOL * scale, scale=scale) == {}


def test_every_face_loop_matches_its_triangles_on_jittered_voxels():
    mask = np.ones((4, 4, 3), bool)
    mask[1:3, 1:3, 1:] = False  # a pit
    mask[0, 3, :] = False  # a notch in a corner
    _check_samples(jittered_voxels(mask, 0.15, seed=1))


@pytest.mark.parametrize("name,size", [("cavity_sphere", 3), ("pinwheel_bars", 3), ("oring_seam", 6)])
def test_every_face_loop_matches_its_triangles_on_samples(name, size):
    from tetra_convexify.sample_scenes.generators import make_sample

    _check_samples(make_sample(name, size=size))
