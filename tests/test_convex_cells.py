"""Every imaginary cell is convex by the exact test, and cells plus tets fill the hull exactly:
checked against truths computed apart from the construction (rational arithmetic on every
(triangle, vertex) pair, exact hull volumes)."""
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from tetra_convexify.core.convexify.check import hull_defects
from tetra_convexify.core.convexify.cutting import convexify, local_mesh
from tetra_convexify.core.geometry.tolerance import Tolerance
from tetra_convexify.core.geometry.triangles import triangle_areas
from tetra_convexify.sample_scenes.gen_blocks import make_voxel_mesh
from tetra_convexify.sample_scenes.generators import make_sample


def rational_excess(a, b, c, p, delta):
    """front - R' in Fractions: front = ((b-a) x (c-a)).(p-a); R' bounds the change of front
    when each vertex moves by delta, with L1 norms (>= Euclidean), so R' >= the allowance."""
    a, b, c, p = ([Fraction(float(x)) for x in q] for q in (a, b, c, p))
    u, v, w = ([q[i] - p[i] for i in range(3)] for q in (a, b, c))
    cross = lambda x, y: (x[1] * y[2] - x[2] * y[1], x[2] * y[0] - x[0] * y[2], x[0] * y[1] - x[1] * y[0])  # noqa
    l1 = lambda x: sum(abs(t) for t in x)  # noqa: E731
    vxw = cross(v, w)
    front = -(u[0] * vxw[0] + u[1] * vxw[1] + u[2] * vxw[2])
    d = Fraction(delta)
    r = 2 * d * (l1(vxw) + l1(cross(w, u)) + l1(cross(u, v))) + 4 * d * d * (l1(u) + l1(v) + l1(w)) + 8 * d ** 3
    return front - r


def cells_in_local_frame(mesh, conv):
    local, frame = local_mesh(mesh)
    return local, conv.in_frame(frame, to_file=False)


def assert_fills_the_hull(mesh, conv):
    total = conv.cell_volume.sum() + mesh.volume
    assert abs(total - mesh.hull_volume) <= 1e-9 * mesh.hull_volume


def assert_convex_by_hulls(local, lc, delta):
    """Exact hull volume minus cell volume within what a delta-thin layer over the cell holds."""
    area = np.bincount(np.repeat(np.arange(lc.n_cells), np.diff(lc.cell_tri_offsets)),
                       weights=triangle_areas(lc.verts, lc.tris), minlength=lc.n_cells)
    defect = hull_defects(lc, np.arange(lc.n_cells))
    assert np.all(defect <= 4 * delta * area + 1e-12 * lc.cell_volume), defect.max()


def jittered(seed):
    mask = np.random.default_rng(10 + seed).random((4, 4, 3)) < 0.8
    return make_voxel_mesh(mask, jitter=0.12, seed=seed)


@pytest.mark.parametrize("make", [lambda: make_sample("pinwheel_bars"), lambda: jittered(1), lambda: jittered(2)],
                         ids=["pinwheel_bars", "jittered1", "jittered2"])
def test_every_cell_convex_in_rational_arithmetic_and_cells_fill_the_hull(make):
    mesh = make()
    conv = convexify(mesh, candidates=5, seed=0)
    assert conv.n_cells > 0
    assert_fills_the_hull(mesh, conv)
    local, lc = cells_in_local_frame(mesh, conv)
    delta = Tolerance(float(np.linalg.norm(np.ptp(local.points, axis=0)))).cell_delta
    for c in range(lc.n_cells):  # brute force over every (triangle, vertex) pair: small meshes only
        v, t = lc.cell_verts(c), lc.cell_triangles(c)
        for tri in t:
            for p in v:
                assert rational_excess(v[tri[0]], v[tri[1]], v[tri[2]], p, delta) <= 0, c
    assert_convex_by_hulls(local, lc, delta)


@pytest.mark.slow
def test_fea_bracket_cells_all_convex_and_fill_the_hull(shared_data):
    """Before the repair pass two sliver cells of this mesh (k = 20) were not convex: their
    surface up to 0.006 of the diagonal inside their hulls."""
    from tetra_convexify.core.geometry.convexity import cells_beyond
    from tetra_convexify.core.mesh.readers import read_mesh

    mesh = read_mesh(shared_data / "fea_bracket_kiefer" / "fea_bracket_kiefer.off")
    conv = convexify(mesh, candidates=20, seed=0)
    assert_fills_the_hull(mesh, conv)
    local, lc = cells_in_local_frame(mesh, conv)
    delta = Tolerance(float(np.linalg.norm(np.ptp(local.points, axis=0)))).cell_delta
    assert not cells_beyond(lc.verts, lc.tris, lc.cell_vert_offsets, lc.cell_tri_offsets, delta).any()
    assert_convex_by_hulls(local, lc, delta)


def last_resort(piece, cfg):
    """Run the repair pass's last resort (``_split_by_own_planes``) on one piece: the run,
    after checking that nothing was left stuck and that every part passes the exact
    convexity test at the repair's delta."""
    from tetra_convexify.core.convexify.cutting import _Progress, _split_by_own_planes
    from tetra_convexify.core.geometry.convexity import is_convex_exact

    run = _Progress()
    _split_by_own_planes(piece, cfg, run)
    assert run.stuck == 0 and run.cells
    assert all(is_convex_exact(c.verts, c.tris, cfg.delta) for c in run.cells)
    return run


@pytest.mark.parametrize("shape", ["L", "thin bent plate", "comb", "fin"])
def test_a_stuck_piece_is_split_by_its_own_planes_into_convex_cells(shape):
    """The repair pass's last resort (``_split_by_own_planes``) on pieces built to be
    non-convex: an L prism, a plate 3 tolerances thick bent along a crease, a block with
    three slots, and a plate carrying a zero-volume fin (one top triangle raised into a
    flat tent whose apex lies in its plane outside the plate, as rounding debris of
    booleans leaves on dust sheets of real meshes: the cut that removes it leaves one
    part). Every part passes the exact convexity test at the repair's delta, the parts'
    volumes add up to the piece's, each new face is labelled as a recorded cut, and
    nothing is left stuck."""
    import manifold3d

    from tetra_convexify.core.convexify.cutting import CutSettings
    from tetra_convexify.core.convexify.labels import LabelScheme, Piece
    from tetra_convexify.core.geometry.convexity import is_convex_exact
    from tetra_convexify.core.geometry.manifold_io import from_manifold
    from tetra_convexify.core.geometry.surfaces import surface_volume

    cube = manifold3d.Manifold.cube
    tol = Tolerance(1.0)
    if shape == "L":
        man = cube([2.0, 1.0, 1.0]) + cube([1.0, 2.0, 1.0])
    elif shape == "thin bent plate":
        t = 3 * tol.reflex
        plate = cube([1.0, 1.0, t])
        man = plate + plate.rotate([0.0, -30.0, 0.0]).translate([1.0, 0.0, 0.0])
    elif shape == "comb":
        man = cube([3.5, 1.0, 1.0])
        for x in (0.5, 1.5, 2.5):
            man = man - cube([0.5, 2.0, 0.5]).translate([x, -0.5, 0.5])
    else:
        man = cube([1.0, 1.0, 0.01])
    v, tris, lab = from_manifold(man, 0)
    if shape == "fin":
        top = np.flatnonzero(np.all(np.isclose(v[tris][:, :, 2], 0.01), axis=1))[0]
        a, b, c = tris[top]
        v, p = np.vstack([v, [1.3, 0.5, 0.01]]), len(v)
        tris = np.vstack([np.delete(tris, top, axis=0), [[a, b, p], [b, c, p], [c, a, p]]])
        lab = np.zeros(len(tris), np.int64)
    labels = LabelScheme(1, 0)
    piece = Piece(v, tris, lab)
    assert not is_convex_exact(v, tris, tol.cell_delta)
    cfg = CutSettings(tol=tol.reflex, eps=tol.snap, min_vol=0.0, radius=16.0, labels=labels, delta=tol.cell_delta)
    run = last_resort(piece, cfg)
    assert len(run.cells) >= (1 if shape == "fin" else 2) and run.n_cuts == len(run.cut_planes) >= 1
    for c in run.cells:
        new = labels.is_cut(c.labels)
        assert np.all(labels.cut_id(c.labels[new]) < run.n_cuts)
    total = sum(surface_volume(c.verts, c.tris) for c in run.cells)
    assert total == pytest.approx(surface_volume(v, tris), rel=1e-9)


def test_a_slab_whose_objected_plane_makes_it_worse_is_cut_by_a_plane_along_its_rim():
    """A piece the repair pass met on the unstructured channel cylinder (bench/data, k = 20;
    12 vertices, 20 triangles): a slab ten tolerances thick with one tilted face, the only
    triangle the exact test objects to, whose own plane cuts the slab into a part with
    three reflex edges. The last resort then tries the other triangles' planes, taking a cut
    only when every part is better: the piece ends convex, with its volume, none stuck."""
    from tetra_convexify.core.convexify.cutting import CutSettings
    from tetra_convexify.core.convexify.labels import LabelScheme, Piece
    from tetra_convexify.core.geometry.convexity import surface_violations
    from tetra_convexify.core.geometry.surfaces import surface_volume

    z = np.load(Path(__file__).parent / "data" / "stuck_slab.npz")
    v, tris, lab = z["verts"], z["tris"], z["labels"]
    delta = float(z["delta"])
    assert len(surface_violations(v, tris, delta)) == 1
    cfg = CutSettings(tol=float(z["tol"]), eps=float(z["eps"]), min_vol=0.0, radius=float(z["radius"]),
                      labels=LabelScheme(int(lab.max()) + 1, 0), delta=delta)
    run = last_resort(Piece(v, tris, lab), cfg)
    assert run.n_cuts >= 1
    total = sum(surface_volume(c.verts, c.tris) for c in run.cells)
    assert total == pytest.approx(surface_volume(v, tris), rel=1e-6)


@pytest.mark.parametrize("lazy", [True, False], ids=["lazy splits", "both splits"])
@pytest.mark.parametrize("shape", ["L", "comb", "stairs"])
def test_a_cut_through_a_face_plane_puts_every_face_in_that_plane_on_its_side(shape, lazy, monkeypatch):
    """_try_cut by the plane of each of a piece's own triangles, both orientations (the
    planes the cutting loop tries: every one holds faces of the piece). The first split's
    sides are taken only when they pass, further constructions made only when needed (or,
    as the bench's baseline, both splits up front): what comes back must still have each
    part on its side of the plane, no face lying in the plane facing its own part's outside
    (a flap), however small, and the parts' volumes (with slivers) adding up to the
    piece's."""
    import manifold3d

    from tetra_convexify.core.convexify import cutting

    monkeypatch.setattr(cutting, "LAZY_SPLITS", lazy)

    from tetra_convexify.core.convexify.cutting import CutSettings, _try_cut
    from tetra_convexify.core.convexify.labels import BEHIND, FRONT, LabelScheme, Piece
    from tetra_convexify.core.geometry.manifold_io import from_manifold
    from tetra_convexify.core.geometry.surfaces import surface_volume
    from tetra_convexify.core.geometry.triangles import triangle_planes

    cube = manifold3d.Manifold.cube
    if shape == "L":
        man = cube([2.0, 1.0, 1.0]) + cube([1.0, 2.0, 1.0])
    elif shape == "comb":
        man = cube([3.5, 1.0, 1.0])
        for x in (0.5, 1.5, 2.5):
            man = man - cube([0.5, 2.0, 0.5]).translate([x, -0.5, 0.5])
    else:
        man = cube([3.0, 1.0, 1.0]) + cube([2.0, 1.0, 2.0]) + cube([1.0, 1.0, 3.0])
    v, tris, lab = from_manifold(man.rotate([10.0, 20.0, 30.0]), 0)  # planes off the axes
    tol = Tolerance(float(np.linalg.norm(np.ptp(v, axis=0))))
    cfg = CutSettings(tol=tol.reflex, eps=tol.snap, min_vol=0.0, radius=16.0, labels=LabelScheme(1, 0))
    vol = surface_volume(v, tris)
    nrm, off, _ = triangle_planes(v, tris)
    planes = np.unique(np.round(np.column_stack([nrm, off]), 9), axis=0)
    cuts = 0
    for plane in np.vstack([planes, -planes]):
        plane = plane / np.linalg.norm(plane[:3])
        result = _try_cut(Piece(v, tris, lab), plane, cfg, (10 ** 6, 0), 0, allow_equal=True)
        if result is None:
            continue
        kids, _, _, slivers = result
        cuts += 1
        total = sum(surface_volume(k.verts, k.tris) for k in kids + slivers)
        assert total == pytest.approx(vol, rel=1e-9)
        for k in kids:
            dist = k.verts @ plane[:3] + plane[3]
            front = dist.max() > cfg.eps
            assert dist.min() >= -cfg.eps if front else dist.max() <= cfg.eps
            inplane = (np.abs(dist[k.tris]) <= cfg.eps).all(axis=1)
            tn, _, ta = triangle_planes(k.verts, k.tris[inplane])
            facing = (tn @ plane[:3]) * (-1.0 if front else 1.0)
            assert not np.any((facing < -0.5) & (ta > cfg.eps ** 2)), "a face in the plane on the wrong side"
            # the cut's new faces carry the label of this part's side
            assert not np.any(k.labels == cfg.labels.cut(0, BEHIND if front else FRONT))
    assert cuts >= 2


def test_a_sheet_convex_to_the_tolerance_but_not_to_its_hull_is_cut_until_every_part_is():
    """A cell of an unstructured channel cylinder (bench/make_spx_like.py, seed 1, k = 5;
    25 vertices): a sheet 7e-6 of the diagonal thick between a cut face and boundary
    triangles that bend by less than the reflex tolerance. The exact test at that tolerance
    passes it, yet its exact hull is 7% larger than it (a consumer taking hulls sees a
    non-convex body). The hull repair cuts it at the strict tolerance: every part's exact
    hull then matches it, the volumes add up, and the new faces carry this run's cut labels."""
    from tetra_convexify.core.convexify.cutting import CutSettings, _hull_repair, _Progress, nonconvex_pieces
    from tetra_convexify.core.convexify.labels import LabelScheme, Piece
    from tetra_convexify.core.geometry.hull import convex_hull
    from tetra_convexify.core.geometry.surfaces import surface_volume

    z = np.load(Path(__file__).parent / "data" / "sheet_cell.npz")
    piece = Piece(z["verts"], z["tris"], z["labels"])
    scale, tol = float(z["scale"]), float(z["tol"])

    def excess(c):  # our exact hull: independent of the QuickHull the repair asks
        hv, ht = convex_hull(c.verts)
        return surface_volume(hv, ht) - surface_volume(c.verts, c.tris)

    vol = surface_volume(piece.verts, piece.tris)
    assert not nonconvex_pieces([piece], tol).any()  # convex by the exact test at the tolerance
    assert excess(piece) > 0.05 * vol and excess(piece) > 1e-9 * scale ** 3
    labels = LabelScheme(int(z["n_boundary"]), int(z["n_container"]))
    cfg = CutSettings(tol=tol, eps=float(z["eps"]), min_vol=0.0, radius=float(z["radius"]), labels=labels, delta=tol)
    old = labels.is_cut(piece.labels)
    first = int(labels.cut_id(piece.labels[old]).max()) + 1  # the run's cuts so far: new ids follow
    run = _Progress(n_cuts=first)
    loop = dict(rng=np.random.default_rng(0), k=5, reflex_bonus=True, lookahead=1, max_elongation=None,
                max_contacts=None, progress=None, should_cancel=None, total=vol)
    cells, _, left = _hull_repair([piece], cfg, run, loop, scale)
    assert left == 0 and len(cells) >= 2 and run.n_cuts > first
    for c in cells:
        v = surface_volume(c.verts, c.tris)
        assert v > 0 and (excess(c) <= 1e-3 * v or excess(c) <= 1e-9 * scale ** 3)
        new = ~np.isin(c.labels, piece.labels)
        assert np.all(labels.is_cut(c.labels[new]))
        assert np.all((labels.cut_id(c.labels[new]) >= first) & (labels.cut_id(c.labels[new]) < run.n_cuts))
    assert sum(surface_volume(c.verts, c.tris) for c in cells) == pytest.approx(vol, rel=1e-9)


@pytest.mark.parametrize("lazy", [True, False])
def test_a_cut_whose_first_split_drops_a_region_by_the_plane_keeps_the_pieces_volume(lazy, monkeypatch):
    """A piece of an unstructured channel cylinder (bench/make_spx_like.py, seed 1, k = 20,
    the paper's score; 250 triangles, 4 of them in the plane) and the plane the loop chose
    for it: the first split's behind side passes the face checks but lacks 0.18% of the
    piece (a region next to the faces in the plane, whose boundary triangles were then
    left uncovered). The accepted cut's parts and slivers must hold the piece's volume."""
    from tetra_convexify.core.convexify import cutting
    from tetra_convexify.core.convexify.cutting import CutSettings, _measure, _try_cut
    from tetra_convexify.core.convexify.labels import LabelScheme, Piece
    from tetra_convexify.core.geometry.surfaces import surface_volume

    monkeypatch.setattr(cutting, "LAZY_SPLITS", lazy)
    z = np.load(Path(__file__).parent / "data" / "volume_drop_cut.npz")
    piece = Piece(z["verts"], z["tris"], z["labels"])
    tol = float(z["tol"])
    cfg = CutSettings(tol=tol, eps=float(z["eps"]), min_vol=0.0, radius=float(z["radius"]),
                      labels=LabelScheme(int(z["n_boundary"]), int(z["n_container"])))
    result = _try_cut(piece, z["plane"], cfg, _measure(piece.verts, piece.tris, tol), int(z["cut_id"]))
    assert result is not None
    kids, _, _, slivers = result
    held = sum(surface_volume(k.verts, k.tris) for k in kids) + sum(surface_volume(s[0], s[1]) for s in slivers)
    assert held == pytest.approx(surface_volume(piece.verts, piece.tris), rel=1e-9)
