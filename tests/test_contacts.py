"""Boundary contacts where a cut relabelled pieces of a boundary triangle (core/convexify/contacts.py):
the truth is the construction itself, areas of triangles given by their corners."""
import numpy as np
import pytest

from tetra_convexify.core.convexify.contacts import absorbing_cuts, boundary_contacts
from tetra_convexify.core.convexify.labels import BEHIND, FRONT, LabelScheme
from tetra_convexify.core.mesh.tetmesh import TetMesh


def _one_tet():
    mesh = TetMesh(np.array([[0.0, 0, 0], [0, 2, 0], [2, 0, 0], [0, 0, -1]]), np.array([[0, 1, 2, 3]]))
    t = int(np.flatnonzero(mesh.boundary_normals[:, 2] > 0.99)[0])  # z = 0, area 2, facing +z
    return mesh, t, len(mesh.boundary_faces)


def test_tilted_cut_and_a_stack_of_near_cuts_cover_the_triangle_once():
    """t (z = 0, area 2): cell A holds its labelled piece x + y <= 1 (area 1/2). Cut 1, a plane
    tilted against t (through z = 0 at the origin corner, 1.5e-8 off at the far ones:
    beyond any snapping distance of t's corners), absorbed the rest of t: cell B's bottom
    there is labelled cut 1, its corners snapped within 5e-11 of z = 0. Cut 0 lies 2e-10
    above all of t (within four snapping distances of every corner) and bounds cell C above
    B; it never absorbed t. Covered exactly once: A 1/2, B 3/2, C nothing (a test of t's
    corners against the cut planes misses cut 1 and credits C, which lies on B, instead)."""
    mesh, t, b = _one_tet()
    scheme = LabelScheme(b, 1)
    snap, hc = 1e-10, 2e-10
    verts = np.array([
        [0, 0, 0], [1, 0, 0], [0, 1, 0],                    # A: piece of t, labelled t
        [1, 0, 0], [2, 0, 3e-11], [0, 2, 5e-11], [0, 1, 0],  # B: rest of t, labelled cut 1
        [0, 0, hc], [2, 0, hc], [0, 2, hc],                 # C: on cut 0, over all of t
    ], dtype=float)
    tris = np.array([[0, 2, 1], [3, 5, 4], [3, 6, 5], [7, 9, 8]])  # all facing down, onto t
    labels = np.array([t, scheme.cut(1, BEHIND), scheme.cut(1, BEHIND), scheme.cut(0, BEHIND)])
    faces = np.array([0, 1, 1, 2])  # one face per cell
    absorbed = [np.zeros(0, np.int64), np.array([t])]
    key, area = boundary_contacts(mesh, verts, tris, labels, faces, b, scheme.cut_base, absorbed,
                                  np.array([[0.0, 0, 1, -100.0]]), 3.0, snap)
    got = {int(f): a for (f, tt), a in zip(key, area) if tt == t}
    assert got == pytest.approx({0: 0.5, 1: 1.5}, rel=1e-9)
    assert sum(got.values()) == pytest.approx(2.0, rel=1e-9)


def test_relabelled_piece_beyond_the_snapping_distance_is_not_credited():
    """Cut 1 absorbed t, but the cut-1 triangle over t rises 1e-8 above it at a corner: that
    is a cut face over a wedge, not a piece of t, and gets no contact."""
    mesh, t, b = _one_tet()
    scheme = LabelScheme(b, 1)
    verts = np.array([[0, 0, 0], [2, 0, 1e-8], [0, 2, 0]], dtype=float)
    key, area = boundary_contacts(mesh, verts, np.array([[0, 2, 1]]), np.array([scheme.cut(1, FRONT)]),
                                  np.array([0]), b, scheme.cut_base, [np.zeros(0, np.int64), np.array([t])],
                                  np.array([[0.0, 0, 1, -100.0]]), 3.0, 1e-10)
    assert not any(tt == t for _, tt in key)


def test_absorbing_cuts_follow_chains_of_coplanar_cuts():
    """Cut 2 absorbed a face of cut 0, which absorbed boundary triangle 4; cut 3 absorbed a
    face of cut 2; cut 1 absorbed triangle 5 and nothing takes its faces."""
    scheme = LabelScheme(10, 2)
    absorbed = [np.array([4]), np.array([5]), np.array([scheme.cut(0, FRONT), 7]), np.array([scheme.cut(2, BEHIND)])]
    tt, kk = absorbing_cuts(absorbed, scheme)
    assert sorted(zip(tt.tolist(), kk.tolist())) == [(4, 0), (4, 2), (4, 3), (5, 1), (7, 2), (7, 3)]
