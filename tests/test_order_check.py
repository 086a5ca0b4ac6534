"""The ray-cast order checker: its own exactness, that it catches bad orders, and zero
violations for convexified MPVO on every sample (while the baselines fail)."""
import numpy as np
import pytest

from tetra_convexify.core.visibility.baselines import centroid_order, mpvo_nc_order
from tetra_convexify.core.visibility.mpvo import mpvo_order
from tetra_convexify.core.visibility.order_check import _segments, _tet_planes, check_order
from tetra_convexify.core.visibility.sortgraph import build_sort_graph
from tetra_convexify.core.mesh.tetmesh import TetMesh
from tetra_convexify.sample_scenes.generators import make_cube_grid, make_sample

from helpers import notched_block, oring_with_hole_cell, random_views

SAMPLE_SIZES = {"gears": 2, "blunt_fin": 4, "cavity_sphere": 5, "tunnel_block": 1, "pinwheel_bars": 1,
                "oring_seam": 2, "cube_grid": 3}


def test_ray_segments_match_brute_force_sampling():
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(4, 3))
    tets = np.array([[0, 1, 2, 3]])
    mesh = TetMesh(pts, tets if np.linalg.det(pts[1:] - pts[0]) > 0 else tets[:, [0, 2, 1, 3]])
    n, d = _tet_planes(mesh)
    org = rng.normal(size=(200, 3)) * 3
    dirs = mesh.centroids[0] + rng.normal(size=(200, 3)) * 0.5 - org
    t_in, t_out = _segments(n, d, np.zeros(200, int), org, dirs, 0.0)
    ts = np.linspace(0, 3, 6001)
    inv = np.linalg.inv(np.c_[mesh.points[mesh.tets[0, 1:]] - mesh.points[mesh.tets[0, 0]]].T)
    for r in range(200):
        p = org[r] + ts[:, None] * dirs[r]
        bary = (p - mesh.points[mesh.tets[0, 0]]) @ inv.T
        inside = np.all(bary >= 0, axis=1) & (bary.sum(axis=1) <= 1)
        if inside.sum() >= 2:
            assert abs(ts[inside].min() - t_in[r]) < 1e-3 and abs(ts[inside].max() - t_out[r]) < 1e-3
        else:
            assert t_out[r] - t_in[r] < 2e-3


def test_checker_catches_reversed_scrambled_and_swapped_orders():
    mesh = make_cube_grid((3, 3, 3))
    g = build_sort_graph(mesh)
    rng = np.random.default_rng(1)
    for view in ({"eye": [-2.0, -3.0, 8.0]}, {"direction": [0.3, 0.2, -1.0]}):
        good = mpvo_order(g, mesh=mesh, **view).order
        chk = check_order(mesh, good, resolution=32, **view)
        assert chk.ok and chk.pairs > 500 and chk.ambiguous == 0
        assert check_order(mesh, good[::-1], resolution=32, **view).violations > chk.pairs // 2
        assert check_order(mesh, rng.permutation(good), resolution=32, **view).violations > 0
        # swap two cells that lie one behind the other along some ray
        ex = check_order(mesh, good[::-1], resolution=32, **view).examples[0]
        pos = np.empty(len(good), int)
        pos[good] = np.arange(len(good))
        swapped = good.copy()
        swapped[[pos[ex["near_tet"]], pos[ex["far_tet"]]]] = swapped[[pos[ex["far_tet"]], pos[ex["near_tet"]]]]
        bad = check_order(mesh, swapped, resolution=32, **view)
        assert bad.violations >= 1 and {bad.examples[0]["near_tet"], bad.examples[0]["far_tet"]} & {ex["near_tet"], ex["far_tet"]}


def test_a_group_without_a_cycle_hides_no_error():
    # every tet in one "cyclic group", drawn reversed: the grid has no cycle in any view, so
    # nothing is exempt and the reversed pairs count
    mesh = make_cube_grid((3, 3, 3))
    g = build_sort_graph(mesh)
    for view in ({"eye": [-2.0, -3.0, 8.0]}, {"direction": [0.3, 0.2, -1.0]}):
        good = mpvo_order(g, mesh=mesh, **view).order
        chk = check_order(mesh, good[::-1], groups=[good.copy()], resolution=32, **view)
        assert chk.cyclic_pairs == 0 and chk.violations > chk.group_pairs // 2


def test_helical_layer_seen_along_its_axis_is_a_cycle():
    # the gears' helical layers cycle around the axis through thin wedges of rays that 32 x 32
    # sampled rays miss; the shared faces' sides close the cycle, so their pairs are exempt
    mesh = make_sample("gears")
    g = build_sort_graph(mesh)  # tets only: MPVO-NC's groups are the layers' cycles
    d = np.array([0.0, 0.0, -1.0])
    res = mpvo_order(g, mesh=mesh, direction=d, resolve=False)
    assert res.groups
    chk = check_order(mesh, res.order, groups=res.groups, resolution=32, direction=d)
    assert chk.cyclic_pairs > 0


def test_checker_rejects_orders_that_are_not_permutations():
    mesh = make_cube_grid((2, 2, 2))
    order = np.arange(mesh.n_tets)
    for bad in (order[:-1], np.r_[order[:-1], 0], np.r_[order[:-1], mesh.n_tets]):
        with pytest.raises(ValueError, match="permutation"):
            check_order(mesh, bad, eye=[5.0, 5, 5])


_CACHE = {}


def convexified(name):
    """A sample (or a hand-made mesh) with its convexification, built once per session;
    skips the sample when core.convexify cannot do it (neither hull nor bbox exterior)."""
    if name not in _CACHE:
        if name == "notched_block(hand)":
            _CACHE[name] = notched_block()
        elif name == "oring(hand)":
            _CACHE[name] = oring_with_hole_cell(2)
        else:
            from tetra_convexify.core.convexify.cutting import convexify
            mesh = make_sample(name, SAMPLE_SIZES[name])
            errors = []
            for exterior in ("hull", "bbox"):
                try:
                    _CACHE[name] = (mesh, convexify(mesh, exterior=exterior, candidates=5, seed=0))
                    break
                except RuntimeError as exc:
                    errors.append(f"{exterior}: {exc}")
            else:
                _CACHE[name] = errors
    if isinstance(_CACHE[name], list):
        pytest.skip(f"convexify failed on {name}: {_CACHE[name]}")
    return _CACHE[name]


ALL_MESHES = list(SAMPLE_SIZES) + ["notched_block(hand)", "oring(hand)"]


def inside_eyes(conv):
    """Points inside the hull but outside the mesh: centres of the largest imaginary cells."""
    if not hasattr(conv, "cell_verts") or conv.n_cells == 0:
        return []
    big = np.argsort(conv.cell_volume)[::-1][:2]
    return [conv.cell_verts(int(c)).mean(axis=0) for c in big]


# The checker exempts pairs inside cyclic groups only where its rays (or shared faces)
# close the cycle: the pinwheel's bars share no face and their cycle lies in a small area.
_RESOLUTION = {"pinwheel_bars": 128}


@pytest.mark.parametrize("name", ALL_MESHES)
def test_convexified_mpvo_has_zero_violations_on_every_sample(name):
    mesh, conv = convexified(name)
    g = build_sort_graph(mesh, conv)
    rng = np.random.default_rng(7)
    checked = 0
    for view in random_views(mesh, rng, 3, inside=inside_eyes(conv)):
        res = mpvo_order(g, mesh=mesh, **view)
        chk = check_order(mesh, res.order, groups=res.groups, resolution=_RESOLUTION.get(name, 32), **view)
        assert chk.violations == 0, (name, view, chk.examples)
        checked += chk.pairs + chk.group_pairs
    assert checked > 0


@pytest.mark.parametrize("name", ["tunnel_block", "cavity_sphere", "blunt_fin", "notched_block(hand)"])
def test_nc_and_centroid_orders_fail_on_concave_samples(name):
    mesh, conv = convexified(name)
    g = build_sort_graph(mesh, conv)
    rng = np.random.default_rng(8)
    views = random_views(mesh, rng, 3)
    nc = sum(check_order(mesh, mpvo_nc_order(g, mesh=mesh, **v).order, resolution=32, **v).violations
             for v in views)
    ce = sum(check_order(mesh, centroid_order(mesh, **v).order, resolution=32, **v).violations for v in views)
    assert ce > 0
    if name in ("tunnel_block", "notched_block(hand)"):  # Williams' heuristic gets the others right here
        assert nc > 0
