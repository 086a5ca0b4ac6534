"""Sample generators: valid conforming meshes with independently checked geometry.

Truths used: exact volumes (cube counts, polygon areas, prism sums), rigorous bounds
(inscribed spheres), topology (Euler characteristic, connected components by label
propagation), brute-force point-in-tet and ray-tet intersection, and the separating
axis theorem for tet pairs.
"""
import numpy as np
import pytest

from tetra_convexify.core.mesh.tetmesh import FACE_VERTS, TetMesh
from tetra_convexify.sample_scenes import gen_flow, gen_gears, gen_oring, gen_pinwheel, gen_shell
from tetra_convexify.sample_scenes.generators import (
    SAMPLES, make_cube_grid, make_sample, pinwheel_view, size_for, tet_count,
)

SMALL = {"gears": 2, "blunt_fin": 3, "cavity_sphere": 4, "tunnel_block": 1, "pinwheel_bars": 1,
         "oring_seam": 3, "cube_grid": 3}
CASES = [(n, s) for n, s in SMALL.items()] + [("pinwheel_bars", 2)]
_cache = {}


def sample(name, size):
    if (name, size) not in _cache:
        _cache[name, size] = make_sample(name, size)
    return _cache[name, size]


# ---- independent helpers ------------------------------------------------------
def edge_use_counts(tris):
    """How many triangles use each distinct undirected edge."""
    e = np.sort(tris[:, [[0, 1], [1, 2], [2, 0]]].reshape(-1, 2), axis=1)
    return np.unique(e, axis=0, return_counts=True)


def euler_characteristic(tris):
    edges, _ = edge_use_counts(tris)
    return len(np.unique(tris)) - len(edges) + len(tris)


def components(mesh):
    """Connected components over face adjacency: min-label propagation with pointer jumping."""
    nb = mesh.neighbors
    lab = np.arange(mesh.n_tets)
    while True:
        nl = np.minimum(lab, np.where(nb >= 0, lab[np.maximum(nb, 0)], lab[:, None]).min(axis=1))
        nl = nl[nl]
        if np.array_equal(nl, lab):
            return len(np.unique(lab))
        lab = nl


def quality(mesh):
    """6 sqrt(2) V / (longest edge)^3: 1 for a regular tet, 0 for a flat one."""
    p = mesh.points[mesh.tets]
    e = np.stack([np.linalg.norm(p[:, a] - p[:, b], axis=1)
                  for a, b in [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]], 1).max(1)
    return 6.0 * np.sqrt(2.0) * mesh.volumes / e**3


def tri_area(p):
    return 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)


def points_in_tets(q, pts, tets, chunk=256):
    """Brute force: which query points lie strictly inside some tet."""
    a = pts[tets[:, 0]]
    minv = np.linalg.inv(np.stack([pts[tets[:, i]] - a for i in (1, 2, 3)], axis=2))
    lo, hi = pts[tets].min(1), pts[tets].max(1)
    out = np.zeros(len(q), dtype=bool)
    for s in range(0, len(q), chunk):
        qq = q[s:s + chunk]
        qi, ti = np.nonzero(np.all((qq[:, None] >= lo[None]) & (qq[:, None] <= hi[None]), axis=2))
        lam = np.einsum("kij,kj->ki", minv[ti], qq[qi] - a[ti])
        inside = (lam.min(axis=1) > 1e-12) & (lam.sum(axis=1) < 1 - 1e-12)
        out[s + np.unique(qi[inside])] = True
    return out


def ray_entry(origins, dirs, mesh):
    """(rays, tets) parameter where each ray enters each tet, inf on a miss."""
    f = mesh.points[mesh.tets[:, FACE_VERTS]]  # (m, 4, 3, 3) outward faces
    n = np.cross(f[:, :, 1] - f[:, :, 0], f[:, :, 2] - f[:, :, 0])  # (m, 4, 3)
    den = np.einsum("mfk,rk->rmf", n, dirs)
    num = np.einsum("mfk,mfk->mf", n, f[:, :, 0])[None] - np.einsum("mfk,rk->rmf", n, origins)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = num / den
    t_in = np.where(den < 0, t, -np.inf).max(axis=2)
    t_out = np.where(den > 0, t, np.inf).min(axis=2)
    parallel_out = ((den == 0) & (num < 0)).any(axis=2)
    hit = (t_in < t_out) & ~parallel_out & (t_out > 0)
    return np.where(hit, t_in, np.inf)


def tets_separated(p, q):
    """Separating axis theorem for two tets (4, 3) each: True when they are disjoint."""
    def normals(t):
        return np.cross(t[FACE_VERTS[:, 1]] - t[FACE_VERTS[:, 0]], t[FACE_VERTS[:, 2]] - t[FACE_VERTS[:, 0]])
    pairs = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]
    ep = np.array([p[b] - p[a] for a, b in pairs])
    eq = np.array([q[b] - q[a] for a, b in pairs])
    axes = np.concatenate([normals(p), normals(q), np.cross(ep[:, None], eq[None]).reshape(-1, 3)])
    axes = axes[np.linalg.norm(axes, axis=1) > 1e-12]
    pp, qq = p @ axes.T, q @ axes.T
    return bool(np.any((pp.max(0) < qq.min(0)) | (qq.max(0) < pp.min(0))))


# ---- every sample ----------------------------------------------------------------
@pytest.mark.parametrize("name,size", CASES)
def test_mesh_is_valid_and_conforming(name, size):
    m = sample(name, size)
    assert m.n_tets == tet_count(name, size)
    assert np.all(m.volumes > 0)
    assert quality(m).min() > 1e-3  # non-degenerate (the single long pinwheel tets are ~3e-3)
    assert len(m.nonmanifold_faces()) == 0
    # Boundary closed: every boundary edge borders exactly two boundary triangles.
    _, uses = edge_use_counts(m.boundary_faces)
    assert np.all(uses == 2)
    # Every point used, every field finite and not constant.
    assert len(np.unique(m.tets)) == m.n_points
    assert m.point_data
    for v in m.point_data.values():
        assert np.all(np.isfinite(v)) and np.ptp(v) > 0
    # Welded: no two points at the same place (the O-grid seam is the documented exception).
    n_distinct = len(np.unique(m.points, axis=0))
    if name == "oring_seam":
        nr, nt, nz = gen_oring.oring_cells(size)
        assert m.n_points - n_distinct == (nr + 1) * (nz + 1)
    else:
        assert n_distinct == m.n_points


@pytest.mark.parametrize("name,size", CASES)
def test_boundary_is_a_closed_oriented_manifold(name, size):
    """What convexification builds on: manifold3d accepts the boundary as a 2-manifold and
    the divergence theorem over the outward faces gives back the sum of tet volumes."""
    import manifold3d

    m = sample(name, size)
    used, f = np.unique(m.boundary_faces, return_inverse=True)
    mesh = manifold3d.Mesh64(vert_properties=np.ascontiguousarray(m.points[used]),
                             tri_verts=np.ascontiguousarray(f.reshape(-1, 3).astype(np.uint64)))
    man = manifold3d.Manifold(mesh)
    assert man.status() == manifold3d.Error.NoError
    assert np.isclose(man.volume(), m.volume, rtol=1e-9)
    p = m.points[m.boundary_faces]
    enclosed = np.einsum("ij,ij->i", np.cross(p[:, 0], p[:, 1]), p[:, 2]).sum() / 6
    assert np.isclose(enclosed, m.volume, rtol=1e-9)


def test_straight_gear_option():
    m = make_sample("gears", 2, helix_deg=0.0)
    assert m.n_tets == tet_count("gears", 2) and np.all(m.volumes > 0)
    f = m.points[m.boundary_faces]
    bottom = np.all(f[:, :, 2] == 0.0, axis=1)
    # Straight teeth: the volume is exactly section area x face width.
    assert np.isclose(m.volume, tri_area(f[bottom]).sum() * gen_gears.FACE_WIDTH, rtol=1e-12)
    with pytest.raises(ValueError, match="helix_deg"):
        make_sample("gears", 2, helix_deg=60)


@pytest.mark.parametrize("name", ["gears", "blunt_fin", "tunnel_block", "oring_seam", "cavity_sphere"])
def test_concave_samples_are_not_convex(name):
    assert not sample(name, SMALL[name]).is_convex()


def test_cube_grid_convex_only_when_full():
    assert make_cube_grid((3, 2, 4)).is_convex()
    keep = np.ones((3, 3, 3), dtype=bool)
    keep[2, 2, :] = False  # notch along one edge
    assert not make_cube_grid((3, 3, 3), keep=keep).is_convex()


@pytest.mark.parametrize("name,count,chi", [
    ("gears", 2, 0),  # two solid tori (each gear has a bore)
    ("blunt_fin", 1, 2), ("oring_seam", 1, 2),  # the unwelded seam makes the ring a topological box
    ("cavity_sphere", 1, 4),  # two boundary spheres
    ("tunnel_block", 1, 2 - 2 * 3),  # genus 3
    ("pinwheel_bars", 3, 6), ("cube_grid", 1, 2),
])
def test_components_and_boundary_topology(name, count, chi):
    m = sample(name, SMALL[name])
    assert components(m) == count
    assert euler_characteristic(m.boundary_faces) == chi


# ---- sizes ------------------------------------------------------------------------
@pytest.mark.parametrize("name", list(SAMPLES))
def test_tet_count_formula_and_growth(name):
    sizes = (1, 2, 3) if name not in ("gears", "cavity_sphere") else (2, 3, 4)
    counts = [make_sample(name, s).n_tets for s in sizes]
    assert counts == [tet_count(name, s) for s in sizes]
    assert counts[0] < counts[1] < counts[2]
    big = size_for(name, 1_000_000)
    assert tet_count(name, big) >= 1_000_000 > tet_count(name, big - 1)


def test_default_sizes():
    for name in SAMPLES:
        assert make_sample(name).n_tets == tet_count(name)
    assert 20_000 <= tet_count("gears") <= 40_000


@pytest.mark.slow
def test_gears_reach_a_million_tets():
    m = make_sample("gears", size_for("gears", 1_000_000))
    assert m.n_tets >= 1_000_000
    assert np.all(m.volumes > 0)


def test_bad_arguments_are_named():
    with pytest.raises(KeyError, match="unknown sample 'nope'.*gears"):
        make_sample("nope")
    with pytest.raises(ValueError, match="size must be >= 1"):
        make_sample("blunt_fin", 0)
    with pytest.raises(TypeError, match="size must be an int"):
        make_sample("tunnel_block", 2.5)
    with pytest.raises(ValueError, match="keep has shape"):
        make_cube_grid((2, 2, 2), keep=np.ones((2, 2, 3), dtype=bool))


# ---- volumes against independent truths -------------------------------------------
def test_cube_grid_volume_field_and_cavity():
    rng = np.random.default_rng(1)
    keep = rng.random((4, 3, 5)) < 0.6
    m = make_cube_grid((4, 3, 5), keep=keep)
    assert m.n_tets == 6 * keep.sum()
    assert np.isclose(m.volume, keep.sum(), rtol=1e-12)
    assert np.array_equal(m.points, np.round(m.points))  # integer lattice
    x, y, z = m.points.T
    assert np.array_equal(m.point_data["linear"], x + 2 * y + 3 * z)
    hollow = np.ones((3, 3, 3), dtype=bool)
    hollow[1, 1, 1] = False
    h = make_cube_grid((3, 3, 3), keep=hollow)
    assert np.isclose(h.volume, 26) and euler_characteristic(h.boundary_faces) == 4
    assert make_cube_grid(size=2).n_tets == 48
    apart = np.ones((5, 2, 2), dtype=bool)
    apart[2] = False  # two blocks with a gap between them
    assert components(make_cube_grid((5, 2, 2), keep=apart)) == 2


def test_tunnel_block_volume_and_surface_area():
    # Block 7 x 5 x 5 (area 190); each tunnel adds 4 walls of its length minus 2 openings.
    area = 190 + (4 * 7 - 2) + (4 * 5 - 2) + (4 * 5 - 2)
    for s in (1, 2):
        m = make_sample("tunnel_block", s)
        assert np.isclose(m.volume, 7 * 5 * 5 - 7 - 5 - 5, rtol=1e-12)
        # A face missing its twin inside would add boundary area.
        assert np.isclose(tri_area(m.points[m.boundary_faces]).sum(), area, rtol=1e-12)


def test_oring_boundary_lies_on_its_surfaces():
    m = sample("oring_seam", 3)
    g = gen_oring
    p = m.points[m.boundary_faces]
    r = np.hypot(p[..., 0], p[..., 1])
    on = lambda c: np.all(c, axis=1)  # noqa: E731
    # Outer and inner walls are inscribed polygons: vertices on the circles, faces vertical.
    walls = on(np.isclose(r, g.OUTER_RADIUS)) | on(np.isclose(r, g.INNER_RADIUS))
    caps = on(p[..., 2] == 0) | on(np.isclose(p[..., 2], g.HEIGHT))
    seam = on((p[..., 1] == 0) & (p[..., 0] > 0))
    assert np.all(walls | caps | seam)


def test_blunt_fin_volume_and_planar_box():
    m = sample("blunt_fin", 3)
    g = gen_flow
    n_nose = 2 * 3  # nose segments: half of the 4*size cells around the fin
    fin_area = g.FIN_LENGTH * g.NOSE_RADIUS + n_nose / 2 * g.NOSE_RADIUS**2 * np.sin(np.pi / 2 / n_nose)
    box_area = (g.UPSTREAM + g.FIN_LENGTH) * g.WIDTH
    assert np.isclose(m.volume, g.HEIGHT * (box_area - fin_area), rtol=1e-12)
    # Every boundary triangle lies on a box face or on the fin wall.
    p = m.points[m.boundary_faces]
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    on = lambda c: np.all(c, axis=1)  # noqa: E731
    box = (on(np.isclose(x, -g.UPSTREAM)) | on(np.isclose(x, g.FIN_LENGTH)) | on(np.isclose(y, 0))
           | on(np.isclose(y, g.WIDTH)) | on(np.isclose(z, 0)) | on(np.isclose(z, g.HEIGHT)))
    wall = on(np.isclose(y, g.NOSE_RADIUS) & (x >= -1e-12)) | on(np.isclose(np.hypot(x, y), g.NOSE_RADIUS) & (x <= 1e-12))
    assert np.all(box | wall) and wall.sum() > 0


def test_oring_volume_exact_polygon_and_analytic():
    size = 3
    m = sample("oring_seam", size)
    g = gen_oring
    nr, nt, nz = g.oring_cells(size)
    assert nt % 2 == 1
    ring = (g.OUTER_RADIUS**2 - g.INNER_RADIUS**2) * g.HEIGHT
    assert np.isclose(m.volume, nt / 2 * np.sin(2 * np.pi / nt) * ring, rtol=1e-12)
    # Inscribed polygon: relative deficit 1 - sin(x)/x <= x^2/6 with x = 2 pi / nt.
    deficit = 1 - m.volume / (np.pi * ring)
    assert 0 < deficit <= (2 * np.pi / nt) ** 2 / 6


def test_cavity_sphere_volume_within_inscribed_bounds():
    m = sample("cavity_sphere", 4)
    r_in, r_out = gen_shell.INNER_RADIUS, gen_shell.OUTER_RADIUS
    f = m.points[m.boundary_faces]
    rad = np.linalg.norm(f, axis=2)
    outer = np.all(np.isclose(rad, r_out, rtol=1e-12), axis=1)
    inner = np.all(np.isclose(rad, r_in, rtol=1e-12), axis=1)
    assert np.all(outer ^ inner)  # every boundary vertex lies on one of the spheres

    def sagitta(tris, radius):
        # circumradius of each triangle; its plane lies radius - sqrt(radius^2 - rc^2) inside.
        a = np.linalg.norm(tris[:, 1] - tris[:, 2], axis=1)
        b = np.linalg.norm(tris[:, 0] - tris[:, 2], axis=1)
        c = np.linalg.norm(tris[:, 0] - tris[:, 1], axis=1)
        rc = a * b * c / (4 * tri_area(tris))
        return (radius - np.sqrt(radius**2 - rc**2)).max()

    # Region between a sphere and an inscribed polyhedron <= 4 pi R^2 * max sagitta.
    v_out, v_in = 4 / 3 * np.pi * r_out**3, 4 / 3 * np.pi * r_in**3
    lo = v_out - 4 * np.pi * r_out**2 * sagitta(f[outer], r_out) - v_in
    hi = v_out - (v_in - 4 * np.pi * r_in**2 * sagitta(f[inner], r_in))
    assert lo <= m.volume <= hi
    assert hi - lo < 0.2 * m.volume  # the bounds are tight enough to mean something


@pytest.mark.parametrize("size", [3, 4])
def test_cavity_sphere_surfaces_are_convex(size):
    """Outer surface = its own convex hull, cavity = a convex hole (one imaginary cell)."""
    from tetra_convexify.core.geometry.hull import convex_hull
    from tetra_convexify.core.geometry.surfaces import surface_volume as closed_volume

    m = make_sample("cavity_sphere", size)
    faces = m.boundary_faces
    outer = np.all(np.isclose(np.linalg.norm(m.points[faces], axis=2), gen_shell.OUTER_RADIUS), axis=1)
    for part, sign in ((faces[outer], 1.0), (faces[~outer], -1.0)):  # the cavity's faces point inwards
        enclosed = sign * closed_volume(m.points, part)
        hull = closed_volume(*convex_hull(m.points[np.unique(part)]))
        assert np.isclose(enclosed, hull, rtol=1e-12)
    assert np.isclose(closed_volume(m.points, faces[outer]) - m.volume,
                      -closed_volume(m.points, faces[~outer]), rtol=1e-9)


def test_gears_volume_is_section_area_times_width():
    size = 2
    m = sample("gears", size)
    f = m.points[m.boundary_faces]
    bottom = np.all(f[:, :, 2] == 0.0, axis=1)
    top = np.all(np.isclose(f[:, :, 2], gen_gears.FACE_WIDTH), axis=1)
    a_bot, a_top = tri_area(f[bottom]).sum(), tri_area(f[top]).sum()
    assert np.isclose(a_bot, a_top, rtol=1e-12)  # the twist turns the section, keeps its area
    # Linear tets between turned sections lose O((twist per layer)^2): measured
    # 0.013 / nz^2 relative at nz = 4, 6, 8; allow 0.02 / nz^2.
    nz = 2 * size
    assert abs(m.volume / (a_bot * gen_gears.FACE_WIDTH) - 1) < 0.02 / nz**2


# ---- gears: slanted, interleaved, not touching ---------------------------------------
def _gear_split(m, size):
    n_a = 36 * size**3 * gen_gears.TEETH[0]  # gear A's tets come first
    return m.tets[:n_a], m.tets[n_a:]


def test_gear_teeth_are_helical():
    size = 2
    m = sample("gears", size)
    a, _ = _gear_split(m, size)
    pa = m.points[np.unique(a)]
    bot, top = pa[pa[:, 2] == 0], pa[np.isclose(pa[:, 2], gen_gears.FACE_WIDTH)]
    rp = gen_gears.MODULE * gen_gears.TEETH[0] / 2
    twist = np.tan(np.radians(gen_gears.HELIX_DEG)) * gen_gears.FACE_WIDTH / rp

    def gap(p, q):  # largest distance from a point of p to its nearest point of q
        return np.sqrt(((p[:, None, :2] - q[None, :, :2]) ** 2).sum(2).min(1)).max()

    def turn(p, angle):
        c, s = np.cos(angle), np.sin(angle)
        return p @ np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]])

    pitch = 2 * np.pi / gen_gears.TEETH[0]
    assert gap(turn(top, -twist), bot) < 1e-9  # the top section is the bottom one turned by the twist
    # The twist is large (over half a tooth pitch: teeth overlap seen along the axis) and no
    # whole number of pitches, so the sections differ: the teeth really slant.
    assert twist > 0.5 * pitch
    assert gap(top, bot) > 0.1 * gen_gears.MODULE


def test_gears_interleave_without_touching():
    size = 2
    m = sample("gears", size)
    a, b = _gear_split(m, size)
    d = gen_gears.CENTER_DISTANCE
    ra = np.hypot(*m.points[np.unique(a)][:, :2].T).max()
    rb = np.hypot(*(m.points[np.unique(b)][:, :2] - [d, 0]).T).max()
    assert ra + rb > d + gen_gears.MODULE  # tip circles overlap: teeth reach into the other gear
    rng = np.random.default_rng(0)
    for own, other in ((a, b), (b, a)):
        sub = TetMesh(m.points, own)
        tri = m.points[sub.boundary_faces]
        w = rng.dirichlet([1, 1, 1], size=(len(tri), 8))
        q = np.einsum("fkj,fjd->fkd", w, tri).reshape(-1, 3)
        q = np.concatenate([q, m.points[np.unique(own)]])
        q = q[(q[:, 0] > 6) & (q[:, 0] < 10)]  # the meshing zone: A's tips reach x = 9, B's x = 7
        assert len(q) > 1000
        assert not points_in_tets(q, m.points, other).any()


# ---- pinwheel: cyclic occlusion, disjoint bars ---------------------------------------
@pytest.mark.parametrize("size", [1, 2])
def test_pinwheel_bars_overlap_cyclically(size):
    m = sample("pinwheel_bars", size)
    bar = m.point_data["bar"][m.tets[:, 0]].astype(int)
    assert np.array_equal(np.bincount(bar), [m.n_tets // 3] * 3)
    eye, target = pinwheel_view()
    g = np.linspace(-3.5, 3.5, 201)
    gx, gy = (a.ravel() for a in np.meshgrid(g, g))
    plane = np.stack([gx, gy, np.zeros_like(gx)], 1)
    views = {
        "perspective": (np.broadcast_to(eye, plane.shape), plane - eye),
        "orthographic": (plane - 20 * (target - eye), np.broadcast_to(target - eye, plane.shape)),
    }
    for kind, (o, dvec) in views.items():
        t = ray_entry(np.ascontiguousarray(o), np.ascontiguousarray(dvec), m)  # (rays, tets)
        depth = np.stack([t[:, bar == i].min(axis=1) for i in range(3)], 1)  # nearest entry per bar
        front = set()
        for i in range(3):
            for j in range(3):
                both = np.isfinite(depth[:, i]) & np.isfinite(depth[:, j])
                if i != j and np.any(both & (depth[:, i] < depth[:, j])):
                    front.add((i, j))
        # Documented: bar i in front of bar (i+1)%3, never the other way: a 3-cycle.
        assert front == {(0, 1), (1, 2), (2, 0)}, kind


@pytest.mark.parametrize("size", [1, 2])
def test_pinwheel_bars_do_not_intersect(size):
    m = sample("pinwheel_bars", size)
    bar = m.point_data["bar"][m.tets[:, 0]].astype(int)
    p = m.points[m.tets]
    for i, j in ((0, 1), (1, 2), (2, 0)):
        for ti in np.flatnonzero(bar == i):
            for tj in np.flatnonzero(bar == j):
                assert tets_separated(p[ti], p[tj])
    # Long: each bar is much longer than it is wide.
    ext = [np.ptp(m.points[m.point_data["bar"] == i], axis=0) for i in range(3)]
    assert all(np.linalg.norm(e) > 10 * 2 * gen_pinwheel.HALF_WIDTH for e in ext)


def test_separating_axis_helper_can_fail():
    t = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
    assert not tets_separated(t, t + 0.2)
    assert tets_separated(t, t + [1.1, 0, 0])


# ---- O-grid seam -------------------------------------------------------------------
def test_oring_seam_is_duplicated_with_mismatched_diagonals():
    size = 3
    m = sample("oring_seam", size)
    g = gen_oring
    _, first, inv, cnt = np.unique(m.points, axis=0, return_index=True, return_inverse=True, return_counts=True)
    inv = inv.ravel()
    dup = cnt[inv] == 2
    assert cnt.max() == 2
    seam_pts = m.points[dup]
    assert np.all(seam_pts[:, 1] == 0) and np.all(seam_pts[:, 0] > 0)  # on the half plane y = 0, x > 0
    canon = first[inv]  # weld the copies for comparison
    f = m.boundary_faces
    on_seam = np.all(dup[f], axis=1)
    ny = m.boundary_normals[:, 1]
    side_a, side_b = f[on_seam & (ny < -0.99)], f[on_seam & (ny > 0.99)]
    assert len(side_a) + len(side_b) == on_seam.sum()
    seam_area = (g.OUTER_RADIUS - g.INNER_RADIUS) * g.HEIGHT
    for side in (side_a, side_b):  # both sides cover the same seam rectangle
        assert np.isclose(tri_area(m.points[side]).sum(), seam_area, rtol=1e-12)
    # Same vertices geometrically, but no triangle in common: every quad is cut the other way.
    ta = {tuple(r) for r in np.sort(canon[side_a], axis=1)}
    tb = {tuple(r) for r in np.sort(canon[side_b], axis=1)}
    assert len(ta) == len(side_a) and not (ta & tb)
    assert set(np.unique(canon[side_a])) == set(np.unique(canon[side_b]))
    # The two sides are distinct boundary surfaces: they share no vertex ids.
    assert not set(np.unique(side_a)) & set(np.unique(side_b))
