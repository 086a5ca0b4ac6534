"""Cyclic groups closed by imaginary cells are ordered by ray windows (group_resolve.py),
checked against the independent ray-cast checker; genuine tet cycles stay groups."""
from __future__ import annotations

import numpy as np
import pytest

from tetra_convexify.core.convexify.cutting import convexify
from tetra_convexify.core.mesh.tetmesh import TetMesh
from tetra_convexify.core.visibility.group_resolve import clip_windows
from tetra_convexify.core.visibility.mpvo import mpvo_order
from tetra_convexify.core.visibility.order_check import check_order
from tetra_convexify.core.visibility.sortgraph import build_sort_graph
from tetra_convexify.sample_scenes.generators import make_sample, pinwheel_view


@pytest.fixture(scope="module")
def pinwheel():
    mesh = make_sample("pinwheel_bars")
    return mesh, build_sort_graph(mesh, convexify(mesh, candidates=20, seed=0))


def test_spurious_group_goes_and_the_checker_sees_it(pinwheel):
    mesh, g = pinwheel
    d = np.array([-1.0, 1.0, -1.0]) / np.sqrt(3)  # the bars do not cycle along this view
    raw = mpvo_order(g, direction=d, resolve=False)
    res = mpvo_order(g, direction=d)
    assert [len(x) for x in raw.groups] == [3] and res.groups == []
    assert check_order(mesh, res.order, direction=d, resolution=128).violations == 0
    # the raw group's order is wrong along some rays: the checker counts it inside the group
    chk = check_order(mesh, raw.order, direction=d, groups=raw.groups, resolution=128)
    assert chk.violations > 0 and chk.cyclic_pairs == 0


def test_genuine_cycle_stays_a_group(pinwheel):
    mesh, g = pinwheel
    eye, target = pinwheel_view()
    for view in ({"eye": eye}, {"direction": target - eye}):
        res = mpvo_order(g, **view)
        assert [sorted(x.tolist()) for x in res.groups] == [[0, 1, 2]]
        chk = check_order(mesh, res.order, groups=res.groups, resolution=128, **view)
        assert chk.violations == 0 and chk.cyclic_pairs > 0
        assert check_order(mesh, res.order, resolution=128, **view).violations > 0  # really cyclic


def test_several_groups_come_with_ascending_spans():
    bar = make_sample("pinwheel_bars")
    shifts = [(0, 0, 0), (0, 0, 3), (12, 0, 0), (12, 0, 3)]
    mesh = TetMesh(np.concatenate([bar.points + s for s in shifts]),
                   np.concatenate([bar.tets + i * bar.n_points for i in range(4)]))
    g = build_sort_graph(mesh, convexify(mesh, candidates=20, seed=0))
    eye = np.array([6, 0.3, 26.575])
    for resolve in (False, True):
        res = mpvo_order(g, eye=eye, resolve=resolve)
        assert len(res.group_spans) >= 3 and np.all(np.diff(res.group_spans[:, 0]) > 0)
        for (a, b), grp in zip(res.group_spans, res.groups):
            assert sorted(res.order[a:b]) == sorted(grp)
        # fine rays: the checker exempts only the cycles it sees, and these are small
        chk = check_order(mesh, res.order, eye=eye, groups=res.groups, resolution=512)
        assert chk.violations == 0 and chk.cyclic_pairs > 0


def test_clip_windows_against_point_sampling():
    """Ray windows: the part of polygon A on the rays through polygon B (planes at random
    tilts), against counting sample rays that hit both."""
    rng = np.random.default_rng(3)
    v = np.array([0.2, -0.3, 1.0])
    v /= np.linalg.norm(v)
    u = np.cross(v, [1.0, 0, 0])
    u /= np.linalg.norm(u)
    w = np.cross(v, u)

    def lift(p2):  # a 2-D polygon of ray coordinates onto a random plane
        n = rng.normal(size=3)
        n = n if abs(n @ v) > 0.3 * np.linalg.norm(n) else v
        X = p2[:, :1] * u + p2[:, 1:] * w
        return X + ((rng.uniform(-2, 2) - X @ n) / (v @ n))[:, None] * v

    def polygon(k):
        a = np.sort(rng.uniform(0, 2 * np.pi, k))
        return rng.uniform(-0.6, 0.6, 2) + rng.uniform(0.4, 1.0) * np.c_[np.cos(a), np.sin(a)]

    A2 = [polygon(5) for _ in range(40)]
    B2 = [polygon(4) for _ in range(40)]
    A = np.array([lift(p) for p in A2])
    B = np.array([lift(p) for p in B2])
    C, cc, width = clip_windows(A, np.full(40, 5), B, np.full(40, 4), direction=v)
    pts = rng.uniform(-2, 2, size=(20000, 2))

    def inside(P, q):
        e = np.roll(P, -1, axis=0) - P
        s = e[:, 0][None] * (q[:, None, 1] - P[None, :, 1]) - e[:, 1][None] * (q[:, None, 0] - P[None, :, 0])
        return np.all(s >= 0, axis=1) | np.all(s <= 0, axis=1)

    for k in range(40):
        both = inside(A2[k], pts) & inside(B2[k], pts)
        c2 = np.c_[C[k, :cc[k]] @ u, C[k, :cc[k]] @ w]  # the window back in ray coordinates
        mc_area = 16.0 * both.mean()
        assert (width[k] > 0) == (mc_area > 0.01) or abs(mc_area) < 0.05
        if cc[k] >= 3 and mc_area > 0.05:
            win = inside(c2, pts)
            assert np.mean(win == both) > 0.995
