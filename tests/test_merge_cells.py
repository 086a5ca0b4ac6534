"""Thin imaginary cells and slivers are merged into a neighbour only when the union stays convex,
and no exterior volume is ever dropped; the checker's convexity decider measures against the hull."""
from types import SimpleNamespace

import numpy as np
import pytest

from tetra_convexify.core.convexify.check import hull_defects, hull_depths
from tetra_convexify.core.geometry.hull import point_triangle_distance
from tetra_convexify.core.geometry.surfaces import surface_volume
from tetra_convexify.core.convexify.merging import cell_thickness, merge_thin_cells

CUT = 1000  # cut_base: labels from here on are cut faces (even: front side, odd: behind)


def box(lo, hi, labels):
    """Closed outward box mesh; labels per side (-x, +x, -y, +y, -z, +z), two triangles each."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    c = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], dtype=float)
    v = lo + c * (hi - lo)
    quads = [(0, 4, 6, 2), (1, 3, 7, 5), (0, 1, 5, 4), (2, 6, 7, 3), (0, 2, 3, 1), (4, 5, 7, 6)]
    t = np.array([[q[0], q[1], q[2]] for q in quads] + [[q[0], q[2], q[3]] for q in quads])
    lab = np.array(list(labels) * 2, dtype=np.int64)
    return v, t, lab


def needle(base_z, edge, height, label_bottom):
    """A tetrahedron standing on the plane z = base_z: a tiny base, a tall apex."""
    v = np.array([[0.4, 0.4, base_z], [0.4 + edge, 0.4, base_z], [0.4, 0.4 + edge, base_z],
                  [0.4, 0.4, base_z + height]])
    t = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [2, 0, 3]])
    return v, t, np.array([label_bottom, 7, 8, 9], dtype=np.int64)


def test_thin_slab_merges_into_the_cell_across_its_cut():
    x = box([0, 0, 0], [1, 1, 1], [1, 2, 3, 4, 5, CUT + 1])  # its top is the behind side of cut 0
    h = 1e-9
    w = box([0, 0, 1], [1, 1, 1 + h], [11, 12, 13, 14, CUT, 16])  # a slab on top, front side of cut 0
    tol = 1e-6
    assert cell_thickness(w[0], w[1]) < tol < cell_thickness(x[0], x[1])
    cells, merged = merge_thin_cells([x, w], tol, CUT)
    assert merged == 1 and len(cells) == 1
    v, t, lab = cells[0]
    assert abs(surface_volume(v, t) - (1 + h)) < 1e-12
    # the slab's outer faces keep their provenance in the merged cell, the shared cut is gone
    assert {11, 12, 13, 14, 16} <= set(lab.tolist()) and CUT not in lab and CUT + 1 not in lab


def test_a_sliver_whose_union_is_not_convex_stays_a_cell_of_its_own():
    x = box([0, 0, 0], [1, 1, 1], [1, 2, 3, 4, 5, CUT + 1])
    n = needle(1.0, 1e-6, 1.0, CUT)  # thin by volume over area, but sticking far out
    tol = 1e-6
    assert cell_thickness(n[0], n[1]) < tol
    cells, merged = merge_thin_cells([x], tol, CUT, slivers=[n])
    assert merged == 0 and len(cells) == 2  # kept, not dropped: its volume is exterior volume
    total = sum(surface_volume(v, t) for v, t, _ in cells)
    assert abs(total - (1 + surface_volume(n[0], n[1]))) < 1e-15


def test_dust_slivers_are_dropped_and_thin_slivers_merged():
    x = box([0, 0, 0], [1, 1, 1], [1, 2, 3, 4, 5, CUT + 1])
    tol = 1e-6
    dust = box([0, 0, 1], [1, 1, 1 + 1e-14], [11, 12, 13, 14, CUT, 16])  # 1e-8 of the tolerance
    thin = box([0, 0, 1], [1, 1, 1 + 1e-9], [11, 12, 13, 14, CUT, 16])
    assert merge_thin_cells([x], tol, CUT, slivers=[dust]) == ([x], 0)
    cells, merged = merge_thin_cells([x], tol, CUT, slivers=[thin])
    assert merged == 1 and len(cells) == 1


def test_convexity_decider_of_an_l_prism_and_of_a_box():
    """The checker's second opinion on a flagged cell: an L-shaped prism of unit squares (volume
    3, hull 3.5, its reflex edge 0.5 to 0.71 inside the hull); a box has neither defect."""
    ring = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], float)
    l_verts = np.concatenate([np.column_stack([ring, np.zeros(6)]), np.column_stack([ring, np.ones(6)])])
    quads = [(0, 5, 4, 3, 2, 1), (6, 7, 8, 9, 10, 11)]  # bottom (outward -z) and top fans
    l_tris = [[q[0], q[i], q[i + 1]] for q in quads for i in range(1, 5)]
    for i in range(6):  # side walls
        j = (i + 1) % 6
        l_tris += [[i, j, j + 6], [i, j + 6, i + 6]]
    b_verts, b_tris, _ = box([0, 0, 0], [2, 1, 1], range(6))
    verts = np.concatenate([l_verts, b_verts])
    tris = np.concatenate([np.array(l_tris), b_tris + 12])
    assert abs(surface_volume(l_verts, np.array(l_tris)) - 3) < 1e-12  # outward, closed
    conv = SimpleNamespace(verts=verts, cell_vert_offsets=np.array([0, 12, 20]), cell_volume=np.array([3.0, 2.0]),
                           cell_verts=lambda c: verts[[0, 12][c]:[12, 20][c]],
                           cell_triangles=lambda c: [np.array(l_tris), b_tris][c])
    defect = hull_defects(conv, np.array([0, 1]))
    assert abs(defect[0] - 0.5) < 1e-12 and abs(defect[1]) < 1e-12
    depth = hull_depths(conv, np.array([0, 1]))
    assert abs(depth[0] - 0.5) < 1e-12  # the reflex edge's midpoint, half-way up the prism
    assert depth[1] < 1e-12


def test_point_triangle_distance_matches_dense_sampling():
    rng = np.random.default_rng(0)
    tri = rng.random((4, 3, 3))
    p = rng.random((100, 3)) * 2 - 0.5
    u = rng.random((40000, 2))
    flip = u.sum(axis=1) > 1
    u[flip] = 1 - u[flip]
    e1, e2 = tri[:, None, 1] - tri[:, None, 0], tri[:, None, 2] - tri[:, None, 0]
    s = tri[:, None, 0] + u[None, :, :1] * e1 + u[None, :, 1:] * e2
    w = np.linspace(0, 1, 2001)[None, :, None]  # and the edges, where closest points often lie
    s = np.concatenate([s] + [tri[:, None, i] + w * (tri[:, None, (i + 1) % 3] - tri[:, None, i]) for i in range(3)], axis=1)
    brute = np.linalg.norm(p[:, None, None, :] - s[None], axis=-1).min(axis=(1, 2))
    exact = point_triangle_distance(p, tri)
    assert np.all(exact <= brute + 1e-12)  # never farther than a sampled point
    assert np.all(brute - exact < 5e-3)  # and the samples get close to it


def test_contact_fill_covers_only_what_labelled_pieces_leave():
    """Boundary triangle t (z = 0, facing +z) of one tet: a thin cell W lies on a quarter of it
    (its piece labelled t), the rest of t lost its label to cut 0 (which absorbed t), and
    cell X lies a hair above all of t on cut 0. X is credited with the three quarters W does
    not cover: t is covered exactly once, not once plus W's quarter again."""
    from tetra_convexify.core.convexify.contacts import boundary_contacts
    from tetra_convexify.core.mesh.tetmesh import TetMesh

    mesh = TetMesh(np.array([[0.0, 0, 0], [0, 2, 0], [2, 0, 0], [0, 0, -1]]), np.array([[0, 1, 2, 3]]))  # positive
    t = int(np.flatnonzero(mesh.boundary_normals[:, 2] > 0.99)[0])
    b, h = len(mesh.boundary_faces), 1e-12
    cut_base = b + 1
    verts = np.array([
        [0, 0, 0], [1, 0, 0], [0, 1, 0],           # W's bottom: a quarter of t, labelled t
        [0, 0, h], [1, 0, h], [0, 1, h],           # W's top on cut 0 (faces away from t)
        [0, 0, h], [2, 0, h], [0, 2, h],           # X's bottom on cut 0, over all of t
    ], dtype=float)
    tris = np.array([[0, 2, 1], [3, 4, 5], [6, 8, 7]])  # outward: down, up, down
    labels = np.array([t, cut_base, cut_base + 1])
    key, area = boundary_contacts(mesh, verts, tris, labels, np.arange(3), b, cut_base,
                                  [np.array([t])], np.array([[0.0, 0, 1, -100.0]]), 3.0, 1e-10)
    got = {int(f): a for (f, tt), a in zip(key, area) if tt == t}
    assert got == pytest.approx({0: 0.5, 2: 1.5}, rel=1e-12)
