"""The exact convexity predicate (core/geometry/convexity.py) against brute force in rational
arithmetic, on random near-degenerate cases where float64 alone decides wrongly."""
from fractions import Fraction

import numpy as np

import pytest

from tetra_convexify.core import native
from tetra_convexify.core.geometry.convexity import beyond, cells_beyond, surface_violations


def rational_front(a, b, c, p):
    """((b - a) x (c - a)) . (p - a) by cofactor expansion along the rows, in Fractions."""
    m = [[Fraction(float(q[i])) - Fraction(float(a[i])) for i in range(3)] for q in (b, c, p)]
    return (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]))


def near_coplanar(rng, k, offset, spread=1.0):
    """k cases: p an affine combination of a, b, c (rounded, so a few ulps off their plane),
    nudged by a few ulps; coordinates ``offset`` away from the origin."""
    a, b, c = (offset + spread * rng.standard_normal((k, 3)) for _ in range(3))
    s, t = rng.uniform(-2, 3, (2, k, 1))
    p = a + s * (b - a) + t * (c - a)
    p = p + rng.integers(-3, 4, (k, 3)) * np.spacing(np.abs(p))
    return a, b, c, p


def test_zero_delta_is_the_exact_sign_on_near_degenerate_cases():
    rng = np.random.default_rng(0)
    cases = [near_coplanar(rng, 400, off, spread) for off, spread in ((0.0, 1.0), (1e3, 1.0), (0.5, 1e-6))]
    wrong_float = 0
    for a, b, c, p in cases:
        got = beyond(a, b, c, p, 0.0)
        truth = np.array([rational_front(*q) > 0 for q in zip(a, b, c, p)])
        assert np.array_equal(got, truth)
        naive = np.einsum("ij,ij->i", np.cross(b - a, c - a), p - a) > 0
        wrong_float += int((naive != truth).sum())
    assert wrong_float > 0  # the cases are hard: plain float64 gets some signs wrong


def test_delta_allowance_is_rigorous_and_only_allows():
    """A pair beyond the delta allowance stays in front under every move of its vertices by
    up to delta (random moves, checked exactly); and beyond(delta) implies beyond(0)."""
    rng = np.random.default_rng(1)
    k = 300
    a, b, c = (rng.standard_normal((k, 3)) for _ in range(3))
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    delta = 1e-3
    # heights around the allowance's scale so both outcomes occur
    p = a + rng.uniform(-1, 2, (k, 1)) * (b - a) + rng.uniform(-1, 2, (k, 1)) * (c - a) \
        + rng.uniform(-0.02, 0.05, (k, 1)) * n
    far = beyond(a, b, c, p, delta)
    assert 0 < far.sum() < k
    assert np.all(beyond(a, b, c, p, 0.0)[far])
    for i in np.flatnonzero(far)[:60]:
        for _ in range(20):
            moved = []
            for q in (a[i], b[i], c[i], p[i]):
                e = rng.standard_normal(3)
                moved.append(q + delta * rng.uniform(0, 1) * e / np.linalg.norm(e))
            assert rational_front(*moved) > 0


def _cube():
    c = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], dtype=float) + 0.1
    quads = [(0, 4, 6, 2), (1, 3, 7, 5), (0, 1, 5, 4), (2, 6, 7, 3), (0, 2, 3, 1), (4, 5, 7, 6)]
    return c, np.array([[q[0], q[1], q[2]] for q in quads] + [[q[0], q[2], q[3]] for q in quads])


def test_cells_beyond_of_both_kernels_agree_on_dented_cubes(monkeypatch):
    # 60 cubes, jittered, with corners moved in or out by a few ulps to 1e-6 (unsure pairs
    # for the exact test among them), at four deltas: the same cells fail on both paths
    if native.kernel() != "native":
        pytest.skip("the native library does not load here")
    rng = np.random.default_rng(5)
    c, t = _cube()
    verts, tris = [], []
    for i in range(60):
        # odd cubes jittered; even ones integer parallelepipeds (exactly planar slanted faces:
        # pairs the float filter cannot decide)
        if i % 2:
            v = c * rng.uniform(0.5, 2.0) + rng.normal(size=3) * 10
        else:
            bits = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], dtype=float)
            v = bits @ np.array([[2.0, 1, 0], [0, 2, 1], [1, 0, 2]]) + rng.integers(-9, 9, 3)
        k = int(rng.integers(0, 8))
        v[k] += np.spacing(v[k]) * rng.integers(-4, 5) * rng.choice([1.0, 1e6, 1e9, 1e10])
        verts.append(v)
        tris.append(t + 8 * i)
    verts, tris = np.concatenate(verts), np.concatenate(tris)
    vo, to = np.arange(0, 8 * 60 + 1, 8), np.arange(0, 12 * 60 + 1, 12)
    from tetra_convexify.core.geometry.tolerance import ORIENT_ERRBOUND
    assert len(native.cells_beyond(verts, tris, vo, to, 0.0, ORIENT_ERRBOUND)[1]) > 20  # the exact test runs
    for delta in (0.0, 1e-12, 1e-9, 1e-6):
        got = {}
        for k in ("native", "numpy"):
            monkeypatch.setenv(native.ENV_KERNEL, k)
            got[k] = cells_beyond(verts, tris, vo, to, delta)
        assert np.array_equal(got["native"], got["numpy"]), delta
        if delta == 0.0:
            assert 5 < got["numpy"].sum() < 55


def test_cells_of_a_cube_exactly_convex_until_one_corner_moves_in_by_an_ulp(kernel):
    c = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], dtype=float) + 0.1
    quads = [(0, 4, 6, 2), (1, 3, 7, 5), (0, 1, 5, 4), (2, 6, 7, 3), (0, 2, 3, 1), (4, 5, 7, 6)]
    t = np.array([[q[0], q[1], q[2]] for q in quads] + [[q[0], q[2], q[3]] for q in quads])
    assert len(surface_violations(c, t, 0.0)) == 0
    dented = c.copy()
    dented[7] -= np.spacing(dented[7]) * np.array([0, 0, 1])  # the top face bends in by one ulp
    assert len(surface_violations(dented, t, 0.0)) > 0
    assert len(surface_violations(dented, t, 1e-12)) == 0
    # two cells side by side in one complex: only the dented one fails
    verts = np.concatenate([c, dented + [2, 0, 0]])
    tris = np.concatenate([t, t + 8])
    assert cells_beyond(verts, tris, np.array([0, 8, 16]), np.array([0, 12, 24]), 0.0).tolist() == [False, True]
