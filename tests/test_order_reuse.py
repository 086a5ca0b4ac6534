"""Re-sorting only when the order can have changed (core/visibility/reuse.py): a small eye
move that keeps every interface sign keeps the order, and that order passes the ray-cast
checker for the new eye; a move across an interface plane is seen; a result whose cyclic
groups were ordered by ray windows (eye-dependent) is never reused."""
import numpy as np
import pytest

from tetra_convexify.core.convexify.cutting import convexify
from tetra_convexify.core.visibility.background import BackgroundSorter
from tetra_convexify.core.visibility.mpvo import mpvo_order, orient
from tetra_convexify.core.visibility.order_check import check_order
from tetra_convexify.core.visibility.reuse import ReusedSort, view_signs
from tetra_convexify.core.visibility.sortgraph import TET_TET, build_sort_graph
from tetra_convexify.sample_scenes.generators import make_sample

from helpers import notched_block, random_views

pytestmark = pytest.mark.usefixtures("kernel")  # every test once per kernel path (native, numpy)


def _scene(name):
    if name == "notched_block":
        mesh, conv = notched_block()
    else:
        mesh = make_sample(name, 2)
        conv = convexify(mesh, candidates=5, seed=0)
    return mesh, build_sort_graph(mesh, conv)


def _moved(view, rng, step):
    key = "eye" if "eye" in view else "direction"
    v = np.asarray(view[key], float)
    return {key: v + rng.normal(size=3) * step * (1.0 if key == "eye" else np.linalg.norm(v))}


@pytest.mark.parametrize("name", ["notched_block", "cavity_sphere", "blunt_fin"])
def test_small_moves_with_the_same_signs_reuse_a_valid_order(name):
    mesh, g = _scene(name)
    rng = np.random.default_rng(7)
    R = float(np.linalg.norm(np.subtract(*mesh.bounds)))
    reused = crossed = 0
    for view in random_views(mesh, rng, 3):
        for step in (1e-4 * R, 3e-3 * R, 1e-1 * R):
            rs = ReusedSort(g, lambda v: mpvo_order(g, mesh=mesh, **v))
            first = rs(view)
            new = _moved(view, rng, step)
            got = rs(new)
            fresh = mpvo_order(g, mesh=mesh, **new)
            if view_signs(g, **view) != view_signs(g, **new):  # not reused: a new sort
                crossed += 1
                assert got is not first and rs.sorted == 2 and np.array_equal(got.order, fresh.order)
                continue
            reused += 1
            assert got is first and rs.reused == 1 and first.resolved_groups == 0
            assert np.array_equal(got.order, fresh.order)  # the same signs give the same order
            chk = check_order(mesh, got.order, groups=got.groups, resolution=48, **new)
            assert chk.violations == 0 and chk.pairs > 0, chk
            assert check_order(mesh, fresh.order, groups=fresh.groups, resolution=48, **new).violations == 0
    assert reused >= 4 and crossed >= 1, (reused, crossed)  # both cases were met


def test_a_move_across_an_interface_plane_is_seen_and_its_order_differs():
    mesh, g = _scene("notched_block")
    # an outside eye in the plane of one tet-tet face (x = 1 of the voxel grid), nudged
    # to either side of it
    e = int(np.flatnonzero(g.kind == TET_TET)[0])
    n, d = g.plane[e, :3], g.plane[e, 3]
    c = mesh.points[mesh.tets[g.src[e]]].mean(axis=0)
    t = np.cross(n, [0.3, 0.5, 0.7])
    eye = c - (n @ c + d) * n + 8.0 * t / np.linalg.norm(t)  # in the plane, outside the 5 x 4 x 4 block
    assert view_signs(g, eye=eye - 1e-9 * n) != view_signs(g, eye=eye + 1e-9 * n)  # the tiniest crossing
    near, far = ({"eye": eye + s * 0.05 * n} for s in (-1.0, 1.0))
    rs = ReusedSort(g, lambda v: mpvo_order(g, mesh=mesh, **v))
    a, b = rs(near), rs(far)
    assert rs.sorted == 2 and rs.reused == 0
    pa, pb = np.argsort(a.order), np.argsort(b.order)  # positions of the face's two tets
    src, dst = int(g.src[e]), int(g.dst[e])
    assert (pa[src] < pa[dst]) != (pb[src] < pb[dst])
    # reusing the first order for the second eye would have been wrong along real rays
    assert check_order(mesh, a.order, resolution=128, **far).violations > 0
    assert check_order(mesh, b.order, resolution=128, **far).violations == 0


def test_a_result_with_resolved_groups_is_never_reused():
    mesh = make_sample("pinwheel_bars")
    g = build_sort_graph(mesh, convexify(mesh, candidates=20, seed=0))
    d = np.array([-1.0, 1.0, -1.0]) / np.sqrt(3)  # a spurious group that ray windows remove
    assert mpvo_order(g, direction=d, resolve=False).resolved_groups == 0
    rs = ReusedSort(g, lambda v: mpvo_order(g, mesh=mesh, **v))
    first = rs({"direction": d})
    assert first.resolved_groups > 0 and first.groups == []
    again = rs({"direction": d})  # the very same view: still sorted again
    assert again is not first and rs.sorted == 2 and rs.reused == 0


def test_a_stub_result_with_resolved_groups_is_sorted_every_time():
    mesh, g = _scene("notched_block")
    calls = []

    def sort(view):
        calls.append(view)
        return type("R", (), {"resolved_groups": len(calls) % 2})()  # 1, 0, 1, ...

    rs = ReusedSort(g, sort)
    view = {"eye": np.array([20.0, -11.0, 9.0])}
    rs(view), rs(view), rs(view), rs(view)
    assert len(calls) == 2 and rs.reused == 2  # resolved first result: sorted again; then kept


def test_background_sorter_keeps_its_generation_for_a_reused_order():
    mesh, g = _scene("notched_block")
    rs = ReusedSort(g, lambda v: mpvo_order(g, mesh=mesh, **v))
    bs = BackgroundSorter(rs)
    eye = np.array([20.0, -11.0, 9.0])
    bs.request(0, {"eye": eye})
    bs.request(1, {"eye": eye + 1e-6})  # same signs
    assert bs.wait(30) and bs.generation == 0 and rs.reused == 1
    bs.request(2, {"eye": -eye})
    assert bs.wait(30) and bs.generation == 1 and rs.sorted == 2
    assert np.array_equal(bs.live.order, mpvo_order(g, mesh=mesh, eye=-eye).order)


def test_a_move_within_the_nearest_plane_distance_needs_no_orientation(monkeypatch):
    from tetra_convexify.core.visibility import reuse

    mesh, g = _scene("cavity_sphere")
    calls = []
    monkeypatch.setattr(reuse, "orient", lambda *a: calls.append(1) or orient(*a))
    rs = ReusedSort(g, lambda v: mpvo_order(g, mesh=mesh, **v))
    eye = np.array([3.1, -2.3, 1.7])
    s = orient(g, eye)
    gap = np.abs(s).min() / np.linalg.norm(g.plane[:, :3], axis=1).max()  # nearest plane
    u = np.array([0.6, 0.0, -0.8])
    rs({"eye": eye})
    assert len(calls) == 1
    rs({"eye": eye + 0.5 * gap * u})  # provably no sign change: no (e, 4) product
    assert len(calls) == 1 and rs.reused == 1
    # past the nearest plane's distance: the signs are computed (and may still be the same)
    rs({"eye": eye + 1.5 * gap * u})
    assert len(calls) == 2
    # towards the nearest plane, across it: a new sort
    e = int(np.argmin(np.abs(s)))
    across = eye - 2 * s[e] * g.plane[e, :3] / (g.plane[e, :3] @ g.plane[e, :3])
    assert view_signs(g, eye=across) != view_signs(g, eye=eye)
    rs({"eye": across})
    assert rs.sorted == 2
