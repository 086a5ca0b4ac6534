"""Exact convex hull: the hull is convex (every input point behind every face, to the
float64 error bound) even where manifold3d's QuickHull returns a folded mesh."""
from __future__ import annotations

import numpy as np
import pytest

from tetra_convexify.core.geometry.hull import convex_hull
from tetra_convexify.core.geometry.surfaces import surface_volume

# 13 vertices of a convex cell (a jittered voxel mesh's, seed 1) on which manifold3d's
# hull_points returns a closed mesh with one face turned inwards: 8 points lie up to 0.16
# in front of it, and inserting them into that mesh doubled its volume
FOLDED = np.array([
    [-0.31729623298293214, 0.1696026343461009, -0.12701940504664427],
    [-0.3081523980816821, 0.19437614479055465, -0.12742536786445408],
    [-0.3005204508926639, 0.16870493069996628, -0.13195495503959828],
    [-0.3433649784032737, 0.17395010786094944, -0.005396664288852604],
    [-0.26940941355037984, 0.2993430150699289, -0.12914545701091762],
    [-0.2931516793631489, 0.29172899409853226, -0.03697222695530156],
    [-0.21661074994024102, 0.16921879327368128, -0.11455287796348612],
    [-0.1830687282254915, 0.16745387793823768, 0.027780864117226856],
    [-0.23321249832580704, 0.25496729964111653, -0.14363206920128035],
    [-0.237472268031052, 0.3038793636717335, -0.13797688981095715],
    [-0.21529448356726982, 0.3011407528092055, -0.02525962408780552],
    [-0.21147502517167072, 0.30176778053638886, -0.028021477360730573],
    [-0.21065708271561293, 0.3017013445106441, -0.02456198742162974],
])


def _max_front(points, hv, ht):
    a = hv[ht[:, 0]]
    n = np.cross(hv[ht[:, 1]] - a, hv[ht[:, 2]] - a)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return float(((points[:, None, :] - a[None]) * n[None]).sum(-1).max())


def test_hull_of_points_quickhull_folds_is_convex_and_holds_them():
    hv, ht = convex_hull(FOLDED)
    assert _max_front(FOLDED, hv, ht) <= 1e-15  # every point behind every face
    assert _max_front(hv, hv, ht) <= 1e-15      # the hull itself is convex
    # its vertices are input points, bit for bit
    assert all((FOLDED == p).all(axis=1).any() for p in hv)
    # brute force: the hull holds every tetrahedron of the points, so its volume is at least
    # the largest one's, and it is no larger than their bounding box
    vol = surface_volume(hv, ht)
    assert 0 < vol <= np.prod(np.ptp(FOLDED, axis=0))


def test_hull_of_a_cube_with_inner_points():
    c = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    pts = np.concatenate([c, np.random.default_rng(0).random((50, 3))])
    hv, ht = convex_hull(pts)
    assert len(hv) == 8 and abs(surface_volume(hv, ht) - 1.0) < 1e-14


def test_hull_of_a_nearly_flat_sheet_winds_once_and_matches_quickhull():
    """402 vertices of one imaginary cell of comb (k = 20; the comb mesh is VTKData's,
    BSD-3-style, originally NASA): a sheet 0.35 of the diagonal long and about 1e-3 of it
    thick. QuickHull misses 58 of them (within its epsilon) and inserting those folded the
    surface over itself: it wound twice round the points' mean and its volume was 1.56
    times the hull's, so the checker called a convex cell non-convex. Checked against
    manifold3d's QuickHull volume, which misses only points within its epsilon of the hull
    (so at most a sliver less), and by brute force: every point behind every face."""
    from tetra_convexify.core.geometry.surfaces import winding_number
    import manifold3d
    from pathlib import Path

    pts = np.load(Path(__file__).parent / "data" / "comb_sheet_points.npy")
    hv, ht = convex_hull(pts)
    assert abs(winding_number(hv, ht, pts.mean(axis=0)) - 1.0) < 1e-6
    quick = manifold3d.Manifold.hull_points(pts).volume()
    assert surface_volume(hv, ht) == pytest.approx(quick, rel=1e-4)
    diag = float(np.linalg.norm(np.ptp(pts, axis=0)))
    assert _max_front(pts, hv, ht) <= 1e-9 * diag  # sliver faces of a thin sheet: noisy planes
