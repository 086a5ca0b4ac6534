"""The exact pairwise relation of tet_pairs.py against rays cast by brute force, and groups
reordered by it against the ray checker."""
import numpy as np
import pytest

from tetra_convexify.core import native
from tetra_convexify.core.visibility.mpvo import orient
from tetra_convexify.core.visibility.order_check import check_order
from tetra_convexify.core.visibility.sortgraph import build_sort_graph
from tetra_convexify.core.visibility.tet_pairs import (_FACES, _pair_inputs, candidate_pairs, front_of, near_pairs, order_groups,
                                                       pair_relation,
                                                      pair_codes, share_rays)
from tetra_convexify.sample_scenes.generators import make_cube_grid, make_sample, pinwheel_view

from helpers import random_views


def _ray_interval(T, P, D):
    """Entry and exit parameters of the rays P + t D (r, 3) through the tet T (4, 3)."""
    lo, hi = np.full(len(P), -np.inf), np.full(len(P), np.inf)
    c = T.mean(axis=0)
    for f in _FACES:
        a, b, cc = T[f]
        n = np.cross(b - a, cc - a)
        n = -n if n @ (c - a) > 0 else n  # inside: n . (x - a) <= 0
        num, den = -(P - a) @ n, D @ n
        with np.errstate(divide="ignore", invalid="ignore"):
            t = num / den
        lo = np.where(den < 0, np.maximum(lo, t), lo)
        hi = np.where(den > 0, np.minimum(hi, t), hi)
        lo = np.where((den == 0) & (num < 0), np.inf, lo)
    return lo, hi


def _disjoint_pair(rng, share_face):
    """Two tets on either side of a random plane (sharing a face on it, or not)."""
    n = rng.normal(size=3)
    n /= np.linalg.norm(n)
    u = np.cross(n, rng.normal(size=3))
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    while True:
        if share_face:
            tri = np.array([rng.normal() * u + rng.normal() * v for _ in range(3)])
            A = np.r_[tri, [-rng.uniform(0.05, 1) * n + 0.3 * rng.normal() * u]]
            B = np.r_[tri, [rng.uniform(0.05, 1) * n + 0.3 * rng.normal() * v]]
        else:
            A, B = rng.normal(size=(4, 3)), rng.normal(size=(4, 3))
            A -= np.maximum(A @ n + rng.uniform(0, 0.3), 0)[:, None] * n
            B += np.maximum(-(B @ n) + rng.uniform(0, 0.3), 0)[:, None] * n
        if min(abs(np.linalg.det(A[1:] - A[0])), abs(np.linalg.det(B[1:] - B[0]))) > 1e-2:
            off = 3 * rng.normal(size=3)
            return A + off, B + off


@pytest.mark.parametrize("perspective", [False, True])
def test_relation_matches_brute_force_rays(perspective):
    rng = np.random.default_rng(11)
    found = 0
    for trial in range(600):
        A, B = _disjoint_pair(rng, share_face=trial % 3 == 0)
        c = np.r_[A, B].mean(axis=0)
        if perspective:
            e = rng.normal(size=3)
            E = c + e / np.linalg.norm(e) * rng.uniform(2, 8)
            D = rng.normal(size=(4000, 3)) * 1.5 + c - E
            P, view = np.repeat(E[None], len(D), axis=0), {"eye": E}
        else:
            d = rng.normal(size=3)
            d /= np.linalg.norm(d)
            P = rng.normal(size=(4000, 3)) * 1.5 + c - 20 * d
            D, view = np.repeat(d[None], len(P), axis=0), {"direction": d}
        la, ha = _ray_interval(A, P, D)
        lb, hb = _ray_interval(B, P, D)
        both = (ha - np.maximum(la, 0) > 1e-6) & (hb - np.maximum(lb, 0) > 1e-6)
        if not both.any():
            continue
        found += 1
        # a pair some ray crosses is never called separated, and its front is the rays' front
        assert share_rays(A[None], B[None], tol=1e-12, **view)[0], trial
        b_first = lb[both] < la[both]
        assert b_first.all() or not b_first.any()  # disjoint convex cells: one order on every ray
        assert front_of(A[None], B[None], tol=1e-12, **view)[0] == (1 if b_first[0] else -1), trial
    assert found > 50


def _order_as_one_group(mesh, rng, view):
    """Every tet of ``mesh`` put in one group in a random order, then ordered by
    order_groups: (the random order, the new order, the groups left)."""
    g = build_sort_graph(mesh)
    seq = rng.permutation(mesh.n_tets)
    new, groups = order_groups(g, orient(g, **view), seq, [seq.copy()], **view)
    return seq, new, groups


def test_one_group_of_an_acyclic_grid_gets_an_exact_order(kernel):
    # a concave, disconnected part of a Kuhn grid: a regular triangulation has an order from
    # every view, so every subset of its tets has one too (occlusion is pairwise)
    rng = np.random.default_rng(3)
    mesh = make_cube_grid((4, 4, 4), keep=rng.random((4, 4, 4)) < 0.6)
    for view in random_views(mesh, rng, 4):
        seq, new, groups = _order_as_one_group(mesh, rng, view)
        assert check_order(mesh, seq, resolution=32, **view).violations > 0  # the random order is wrong
        assert groups == []
        assert check_order(mesh, new, resolution=32, **view).violations == 0


def test_pinwheel_cycle_stays_and_other_views_dissolve(kernel):
    mesh = make_sample("pinwheel_bars")
    eye, target = pinwheel_view()
    rng = np.random.default_rng(4)
    for view in ({"eye": eye}, {"direction": target - eye}):
        _, _, groups = _order_as_one_group(mesh, rng, view)
        assert [sorted(g.tolist()) for g in groups] == [[0, 1, 2]]
    d = np.array([-1.0, 1.0, -1.0]) / np.sqrt(3)  # no cycle along this view
    _, new, groups = _order_as_one_group(mesh, rng, {"direction": d})
    assert groups == []
    assert check_order(mesh, new, resolution=128, direction=d).violations == 0


@pytest.mark.skipif(native.kernel() != "native", reason="the native library does not load here")
@pytest.mark.parametrize("view", [{"eye": np.array([9.0, -7.0, 5.0])}, {"direction": np.array([0.3, -0.8, 0.52])}])
def test_native_relation_equals_the_numpy_reference(view):
    rng = np.random.default_rng(9)
    mesh = make_cube_grid((5, 5, 5), keep=rng.random((5, 5, 5)) < 0.5)
    X = mesh.points[mesh.tets].astype(np.float64)
    X += rng.normal(scale=0.05, size=X.shape)  # jittered: tets overlap, touch and separate
    i, j = candidate_pairs(X, **view)
    ref = pair_codes(X, i, j, tol=1e-9, **view)
    nat = native.tet_pairs(X, i, j, tol=1e-9, **view)
    assert len(i) > 1000 and {0, 1, -1} <= set(ref.tolist())
    assert np.array_equal(ref, nat)


@pytest.mark.skipif(native.kernel() != "native", reason="the native library does not load here")
@pytest.mark.parametrize("perspective", [False, True])
def test_native_sweep_pairs_equal_the_numpy_reference(perspective):
    rng = np.random.default_rng(10)
    q = rng.normal(size=(3000, 3))
    if perspective:
        q /= np.linalg.norm(q, axis=1, keepdims=True)
    r = rng.uniform(0.0, 0.08 if perspective else 0.3, size=len(q))
    key = q[:, 0]
    o = np.argsort(key - r, kind="stable")
    q, r, key = q[o], r[o], key[o]
    hi = np.searchsorted(key - r, key + r, side="right")
    ref = near_pairs(q, r, hi, perspective)
    nat = native.near_pairs(q, r, hi, perspective)
    assert len(ref[0]) > 1000
    assert np.array_equal(ref[0], nat[0]) and np.array_equal(ref[1], nat[1])
    # and nothing the sweep skips is near: every pair by brute force
    d = (np.arccos(np.clip(q @ q.T, -1, 1)) if perspective else np.linalg.norm(q[:, None] - q[None], axis=2))
    i, j = np.nonzero(np.triu(d <= (r[:, None] + r[None]) + (1e-12 if perspective else 0), 1))
    assert set(zip(i.tolist(), j.tolist())) == set(zip(ref[0].tolist(), ref[1].tolist()))


def _boundary_tets(mesh, rng):
    """(X (b, 4, 3) jittered, bmask (b,), label (b,)) of a mesh's boundary tets, in two labels."""
    g = build_sort_graph(mesh)
    pts, _, bmask, _ = _pair_inputs(g, mesh)
    b = np.flatnonzero(bmask)
    X = pts[mesh.tets[b]] + rng.normal(scale=0.03, size=(len(b), 4, 3))  # tets touch, overlap and separate
    return X, bmask[b], rng.integers(0, 2, len(b)).astype(np.int32)


@pytest.mark.skipif(native.kernel() != "native", reason="the native library does not load here")
@pytest.mark.parametrize("view", [{"eye": np.array([9.0, -7.0, 5.0])}, {"direction": np.array([0.3, -0.8, 0.52])}])
def test_grid_relation_equals_the_numpy_sweep(view, monkeypatch):
    # native.group_pairs (screen grid, facing filter, one pass) against pair_relation's
    # numpy path (sweep candidates, facing filter, pair_codes): the same edges
    rng = np.random.default_rng(11)
    mesh = make_cube_grid((5, 5, 5), keep=rng.random((5, 5, 5)) < 0.5)
    X, bmask, label = _boundary_tets(mesh, rng)
    nat = pair_relation(X, tol=1e-9, label=label, bmask=bmask, **view)
    monkeypatch.setenv(native.ENV_KERNEL, "numpy")
    ref = pair_relation(X, tol=1e-9, label=label, bmask=bmask, **view)
    edges = lambda r: set(zip(r[0].tolist(), r[1].tolist()))  # noqa: E731
    assert len(ref[0]) > 300 and edges(nat) == edges(ref)
    assert (label[ref[0]] == label[ref[1]]).all()


def test_eye_inside_a_hole_gets_an_exact_order(kernel):
    # the eye in an empty voxel among the tets: tets all around it (wide ones, paired by
    # cones from the eye), still an order with no ray violation
    rng = np.random.default_rng(12)
    keep = rng.random((5, 5, 5)) < 0.5
    keep[2, 2, 2] = False
    mesh = make_cube_grid((5, 5, 5), keep=keep)
    for eye in ([2.41, 2.57, 2.52], [2.3, 2.6, 2.45]):  # off the grid's planes (an eye on one: both orders)
        view = {"eye": np.array(eye)}
        seq, new, groups = _order_as_one_group(mesh, rng, view)
        assert check_order(mesh, seq, resolution=48, **view).violations > 0
        assert groups == []
        assert check_order(mesh, new, resolution=48, **view).violations == 0


def test_facing_filter_keeps_only_pairs_across_imaginary_cells():
    # two unit cubes one behind the other along z, seen along -z: the
    # front cube's ray leaves it through its bottom (away) face and enters the back cube
    # through its top (toward) face, so exactly the front cube's bottom tets precede the back
    # cube's top tets; the reverse pair of faces never follows along a ray
    mesh = make_cube_grid((1, 1, 3), keep=np.array([True, False, True]).reshape(1, 1, 3))
    g = build_sort_graph(mesh)
    pts, _, bmask, _ = _pair_inputs(g, mesh)
    X = pts[mesh.tets]
    back, front = pair_relation(X, direction=np.array([0, 0, -1.0]), bmask=bmask)  # side faces: edge-on
    cz = X.mean(axis=1)[:, 2]
    assert len(back) > 0 and (cz[back] < 1).all() and (cz[front] > 2).all()
    n = X[:, _FACES]
    normal = np.cross(n[:, :, 1] - n[:, :, 0], n[:, :, 2] - n[:, :, 0])
    bottom = ((bmask[:, None] >> np.arange(4)) & 1).astype(bool) & (normal[:, :, 2] < -1e-9)
    top = ((bmask[:, None] >> np.arange(4)) & 1).astype(bool) & (normal[:, :, 2] > 1e-9)
    assert top[back].any(axis=1).all() and bottom[front].any(axis=1).all()
    # and seen from below, the same pairs the other way round
    b2, f2 = pair_relation(X, direction=np.array([0, 0, 1.0]), bmask=bmask)
    assert (cz[b2] > 2).all() and (cz[f2] < 1).all()
    assert set(zip(b2.tolist(), f2.tolist())) == set(zip(front.tolist(), back.tolist()))
