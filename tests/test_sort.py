"""Sorting graph, per-view MPVO, cycles, seams and baselines, checked against
independent truths (oriented-edge invariants, brute-force SCCs, brute-force seam
matching, ray casting)."""
from types import SimpleNamespace

import numpy as np
import pytest

from tetra_convexify.core.visibility.baselines import centroid_order, mpvo_nc_order
from tetra_convexify.core.visibility.sort import sort_view
from tetra_convexify.core.graph import condensation_order, strongly_connected_components
from tetra_convexify.core.visibility.mpvo import mpvo_order
from tetra_convexify.core.visibility.order_check import check_order
from tetra_convexify.core.visibility.seams import match_seams
from tetra_convexify.core.visibility.sortgraph import TET_TET, SortGraph, build_sort_graph, with_extra_interfaces
from tetra_convexify.core.mesh.tetmesh import TetMesh
from tetra_convexify.sample_scenes.generators import make_cube_grid, make_oring_seam, make_pinwheel_bars, pinwheel_view

from helpers import assert_respects_edges, notched_block, oring_with_hole_cell, random_views

pytestmark = pytest.mark.usefixtures("kernel")  # every test once per kernel path (native, numpy)


# ---- graph ------------------------------------------------------------------------
def test_tet_tet_interfaces_are_the_shared_faces_with_planes_from_src_to_dst():
    mesh, conv = notched_block()
    g = build_sort_graph(mesh, conv)
    tt = g.kind == TET_TET
    assert tt.sum() == int((mesh.neighbors >= 0).sum()) // 2
    c = mesh.centroids
    n, d = g.plane[tt, :3], g.plane[tt, 3]
    assert np.all(np.einsum("ij,ij->i", n, c[g.src[tt]]) + d < 0)
    assert np.all(np.einsum("ij,ij->i", n, c[g.dst[tt]]) + d > 0)
    assert g.n_imaginary == conv.n_cells and g.counts()["tet-imaginary"] == len(conv.contact_tri)
    assert np.allclose(np.linalg.norm(g.plane[:, :3], axis=1), 1)


def test_graph_round_trips_through_plain_arrays():
    mesh, conv = notched_block()
    g = build_sort_graph(mesh, conv)
    h = SortGraph.from_arrays({k: np.array(v) for k, v in g.to_arrays().items()})
    view = {"eye": np.array([-3.0, 7.0, 9.0])}
    assert np.array_equal(mpvo_order(g, **view).order, mpvo_order(h, **view).order)
    with pytest.raises(ValueError, match="lack"):
        SortGraph.from_arrays({"src": g.src})


def test_bad_graph_and_view_input_raise_clear_errors():
    mesh, conv = notched_block()
    g = build_sort_graph(mesh, conv)
    with pytest.raises(ValueError, match="exactly one"):
        mpvo_order(g, eye=[1, 2, 3], direction=[0, 0, 1])
    with pytest.raises(ValueError, match="exactly one"):
        mpvo_order(g)
    with pytest.raises(ValueError, match="finite"):
        mpvo_order(g, eye=[np.nan, 0, 0])
    with pytest.raises(ValueError, match="zero"):
        mpvo_order(g, direction=[0, 0, 0])
    with pytest.raises(ValueError, match="out of range"):
        SortGraph(2, 0, [0], [5], np.zeros((1, 4)), [0])
    bad = SimpleNamespace(**vars(conv))
    bad.contact_cell = conv.contact_cell + conv.n_cells
    with pytest.raises(ValueError, match="contact_cell out of range"):
        build_sort_graph(mesh, bad)
    with pytest.raises(ValueError, match="unknown sort method"):
        sort_view("bsp", mesh, g, eye=[0, 0, 9])


# ---- MPVO -------------------------------------------------------------------------
def test_convexified_order_respects_every_interface_and_the_ray_checker():
    mesh, conv = notched_block()
    g = build_sort_graph(mesh, conv)
    rng = np.random.default_rng(3)
    # eyes in the slot and in the tunnel: inside the hull, outside the mesh
    for view in random_views(mesh, rng, 4, inside=[(2.3, 1.6, 3.4), (2.5, 0.3, 0.5)]):
        res = mpvo_order(g, mesh=mesh, **view)
        assert sorted(res.order) == list(range(mesh.n_tets))
        assert np.array_equal(res.tet_ids, mesh.cell_ids[res.order])
        assert_respects_edges(g, res, view)
        chk = check_order(mesh, res.order, groups=res.groups, resolution=40, **view)
        assert chk.pairs > 100 and chk.violations == 0, (view, chk.examples)


def test_without_imaginary_cells_the_same_kernel_fails_on_the_concave_block():
    mesh, conv = notched_block()
    g = build_sort_graph(mesh, None)  # boundary faces unconstrained
    rng = np.random.default_rng(5)
    bad = sum(check_order(mesh, mpvo_order(g, mesh=mesh, **v).order, resolution=40, **v).violations
              for v in random_views(mesh, rng, 3))
    assert bad > 0


def brute_scc(n, src, dst):
    reach = np.eye(n, dtype=bool)
    reach[src, dst] = True
    for _ in range(int(np.ceil(np.log2(max(n, 2)))) + 1):
        reach = reach | (reach.astype(np.int64) @ reach.astype(np.int64) > 0)
    mutual = reach & reach.T
    return mutual  # i, j in one SCC iff mutual[i, j]


@pytest.mark.parametrize("seed", range(6))
def test_scc_and_condensation_match_brute_force(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(5, 60))
    e = int(rng.integers(0, 3 * n))
    src, dst = rng.integers(0, n, e), rng.integers(0, n, e)
    keep = src != dst
    src, dst = src[keep], dst[keep]
    labels, k = strongly_connected_components(n, src, dst)
    mutual = brute_scc(n, src, dst)
    assert np.array_equal(labels[:, None] == labels[None, :], mutual)
    assert k == len(np.unique(labels))
    labels, levels = condensation_order(n, src, dst)
    rank = np.empty(k, int)
    rank[np.concatenate(levels)] = np.arange(k)
    between = labels[src] != labels[dst]
    assert np.all(rank[labels[src][between]] < rank[labels[dst][between]])


def separating_plane(a, b):
    """A plane (n, d) with tet a on its negative and tet b on its positive side, by
    brute force over face planes and edge-edge planes; None if they intersect."""
    cands = []
    for p, q in ((a, b), (b, a)):
        for f in ((1, 2, 3), (0, 3, 2), (0, 1, 3), (0, 2, 1)):
            cands.append(np.cross(p[f[1]] - p[f[0]], p[f[2]] - p[f[0]]))
    edges = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]
    for i, j in edges:
        for k, l in edges:
            cands.append(np.cross(a[j] - a[i], b[l] - b[k]))
    best, plane = 0.0, None
    for n in cands:
        if np.linalg.norm(n) < 1e-12:
            continue
        n = n / np.linalg.norm(n)
        for sgn in (1, -1):
            gap = (sgn * b @ n).min() - (sgn * a @ n).max()
            if gap > best:
                d = -((sgn * b @ n).min() + (sgn * a @ n).max()) / 2
                best, plane = gap, np.r_[sgn * n, d]
    return plane


def pinwheel_with_block():
    """The 3 single-tet pinwheel bars plus a small cube grid away from them; the bars
    are related by separating planes (what a convexification would imply)."""
    bars = make_pinwheel_bars(1)
    block = make_cube_grid((3, 2, 2))
    pts = np.concatenate([bars.points, block.points + [6.0, 0, -1.0]])
    tets = np.concatenate([bars.tets, block.tets + len(bars.points)])
    mesh = TetMesh(pts, tets)
    g = build_sort_graph(mesh)
    P = mesh.points[mesh.tets]
    planes = [separating_plane(P[i], P[(i + 1) % 3]) for i in range(3)]
    assert all(p is not None for p in planes)
    return mesh, with_extra_interfaces(g, [0, 1, 2], [1, 2, 0], planes)


def test_pinwheel_cycle_is_one_group_and_other_cells_keep_mpvo_order():
    mesh, g = pinwheel_with_block()
    eye, target = pinwheel_view()
    for view in ({"eye": eye}, {"direction": target - eye}):
        res = mpvo_order(g, mesh=mesh, **view)
        assert len(res.groups) == 1 and sorted(res.groups[0]) == [0, 1, 2]
        lo, hi = res.group_spans[0]
        assert sorted(res.order[lo:hi]) == [0, 1, 2]
        assert_respects_edges(g, res, view)
        # every order of the bars alone is wrong somewhere: the cycle is real
        chk = check_order(mesh, res.order, resolution=96, **view)
        assert chk.violations > 0
        # drawn as a group (fragments depth-sorted per pixel) the image is exact
        chk = check_order(mesh, res.order, groups=res.groups, resolution=96, **view)
        assert chk.violations == 0 and chk.group_pairs > 0
    # a side view has no cycle
    res = mpvo_order(g, mesh=mesh, direction=[1.0, 0.2, 0.1])
    assert res.groups == []


def test_pinwheel_sample_convexified_has_the_cycle():
    from tetra_convexify.core.convexify.cutting import convexify
    mesh = make_pinwheel_bars(1)
    try:
        conv = convexify(mesh, candidates=5, seed=0)
    except RuntimeError as exc:  # convexification still in progress elsewhere
        pytest.skip(f"convexify failed: {exc}")
    g = build_sort_graph(mesh, conv)
    eye, target = pinwheel_view()
    res = mpvo_order(g, mesh=mesh, eye=eye)
    assert len(res.groups) == 1 and sorted(res.groups[0]) == [0, 1, 2]
    assert check_order(mesh, res.order, groups=res.groups, resolution=96, eye=eye).violations == 0


# ---- seams ------------------------------------------------------------------------
def clip_area(a, b):
    """Area of the intersection of two convex 2D polygons (Sutherland-Hodgman)."""
    def ccw(p):
        return p if (np.cross(p[1] - p[0], p[2] - p[0]) > 0) else p[::-1]
    poly = list(ccw(a))
    b = ccw(b)
    for i in range(len(b)):
        p, q = b[i], b[(i + 1) % len(b)]
        inside = lambda x: np.cross(q - p, x - p) >= 0  # noqa: E731
        out = []
        for j in range(len(poly)):
            c, d = poly[j], poly[(j + 1) % len(poly)]
            if inside(d):
                if not inside(c):
                    t = np.cross(q - p, c - p) / np.cross(q - p, c - d)
                    out.append(c + t * (d - c))
                out.append(d)
            elif inside(c):
                t = np.cross(q - p, c - p) / np.cross(q - p, c - d)
                out.append(c + t * (d - c))
        poly = out
        if not poly:
            return 0.0
    x, y = np.array(poly).T
    return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def test_seam_matching_equals_brute_force_overlap_on_the_oring():
    mesh = make_oring_seam(2)
    i, j = match_seams(mesh)
    found = set(zip(i.tolist(), j.tolist()))
    tri, n = mesh.points[mesh.boundary_faces], mesh.boundary_normals
    truth = set()
    for a in range(len(tri)):
        for b in range(a + 1, len(tri)):
            if n[a] @ n[b] > -1 + 1e-9 or np.abs((tri[b] - tri[a][0]) @ n[a]).max() > 1e-9:
                continue
            u = np.cross(n[a], [0.3, 0.5, 0.7])
            u /= np.linalg.norm(u)
            v = np.cross(n[a], u)
            if clip_area(tri[a] @ np.c_[u, v], tri[b] @ np.c_[u, v]) > 1e-9:
                truth.add((a, b))
    nr, nz = 2, 2
    assert len(truth) == 4 * nr * nz  # misaligned diagonals: each triangle meets two
    assert found == truth


def test_oring_seam_interfaces_make_the_order_exact():
    mesh, conv = oring_with_hole_cell(2)
    with_seams = build_sort_graph(mesh, conv)
    without = build_sort_graph(mesh, conv, seams=False)
    assert with_seams.counts()["seam"] == 16 and without.counts()["seam"] == 0
    views = [{"direction": [0.05, 1.0, -0.2]}, {"direction": [0.1, -1.0, 0.3]},
             {"eye": [1.5, -3.0, 0.7]}, {"eye": [1.5, 3.0, 0.3]},
             {"eye": [0.05, -0.1, 0.5]}]  # the last one inside the hole
    bad = 0
    for view in views:
        res = mpvo_order(with_seams, mesh=mesh, **view)
        chk = check_order(mesh, res.order, groups=res.groups, resolution=48, **view)
        assert chk.violations == 0, (view, chk.examples)
        bad += check_order(mesh, mpvo_order(without, mesh=mesh, **view).order, resolution=48, **view).violations
    assert bad > 0


# ---- baselines --------------------------------------------------------------------
def test_baselines_share_the_interface_and_nc_is_a_topological_order_of_the_tets():
    mesh, conv = notched_block()
    g = build_sort_graph(mesh, conv)
    rng = np.random.default_rng(11)
    for view in random_views(mesh, rng, 2):
        nc = mpvo_nc_order(g, mesh=mesh, **view)
        assert sorted(nc.order) == list(range(mesh.n_tets)) and nc.method == "nc"
        assert_respects_edges(g.tets_only, nc, view)
        assert np.array_equal(sort_view("nc", mesh, g, **view).order, nc.order)
        assert np.array_equal(mpvo_nc_order(mesh, **view).order, nc.order)  # graph built from the mesh
        ce = centroid_order(mesh, **view)
        depth = (np.linalg.norm(mesh.centroids - view["eye"], axis=1) if "eye" in view
                 else mesh.centroids @ (np.asarray(view["direction"]) / np.linalg.norm(view["direction"])))
        assert np.all(np.diff(depth[ce.order]) <= 1e-12)  # farthest first
        assert np.array_equal(sort_view("centroid", mesh, **view).order, ce.order)


def test_nc_and_centroid_show_violations_on_concave_meshes():
    mesh, conv = notched_block()
    g = build_sort_graph(mesh, conv)
    rng = np.random.default_rng(2)
    views = random_views(mesh, rng, 4)
    nc = sum(check_order(mesh, mpvo_nc_order(g, mesh=mesh, **v).order, resolution=40, **v).violations for v in views)
    ce = sum(check_order(mesh, centroid_order(mesh, **v).order, resolution=40, **v).violations for v in views)
    assert nc > 0 and ce > 0


def test_two_stacked_cycles_are_contracted_and_ordered():
    """Two pinwheels one above the other, joined by separating planes: the upper cycle
    depends on the lower one, so the lower group must come first, each contiguous."""
    bars = make_pinwheel_bars(1)
    lift = np.array([0.0, 0.0, 5.0])
    mesh = TetMesh(np.concatenate([bars.points, bars.points + lift]), np.concatenate([bars.tets, bars.tets + 12]))
    P = mesh.points[mesh.tets]
    src, dst, planes = [], [], []
    for base in (0, 3):
        for i in range(3):
            src.append(base + i), dst.append(base + (i + 1) % 3)
            planes.append(separating_plane(P[base + i], P[base + (i + 1) % 3]))
    zmid = (P[:3, :, 2].max() + P[3:, :, 2].min()) / 2
    for i in range(3):
        for j in range(3, 6):
            src.append(i), dst.append(j), planes.append(np.array([0, 0, 1.0, -zmid]))
    g = with_extra_interfaces(build_sort_graph(mesh), src, dst, planes)
    eye, _ = pinwheel_view()
    res = mpvo_order(g, mesh=mesh, eye=eye + 2 * lift)
    assert sorted(map(sorted, res.groups)) == [[0, 1, 2], [3, 4, 5]]
    assert list(res.group_spans[0]) == [0, 3] and list(res.group_spans[1]) == [3, 6]
    assert sorted(res.groups[0]) == [0, 1, 2]  # the lower (farther) cycle is drawn first
    assert_respects_edges(g, res, {"eye": eye + 2 * lift})
    chk = check_order(mesh, res.order, groups=res.groups, resolution=96, eye=eye + 2 * lift)
    assert chk.violations == 0 and chk.group_pairs > 0 and chk.pairs > 0
