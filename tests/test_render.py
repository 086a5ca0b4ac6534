"""Camera contract, fragments, exact reference renderer, order-following compositor, lighting
and image files, each against an independent truth (chords by slab clipping, brute-force ray
marching, closed forms, orders derived from the rays themselves)."""
import math

import numpy as np
import pytest

from tetra_convexify.core.camera import Camera
from tetra_convexify.core.cpu_render.compositor import difference_image, render_image, render_order
from tetra_convexify.core.cpu_render.fragments import compute_fragments
from tetra_convexify.core.mesh.gradients import tet_gradients, vertex_gradients
from tetra_convexify.core.image_io import read_image, write_image
from tetra_convexify.core.optics.lighting import Light
from tetra_convexify.core.cpu_render.reference_render import render_exact
from tetra_convexify.core.mesh.tetmesh import TetMesh
from tetra_convexify.core.optics.transfer import TransferFunction
from tetra_convexify.sample_scenes.gen_blocks import make_cube_grid

A = np.array([1.0, 2.0, 3.0])  # the cube grid's field "linear" = A . x


def u_shape():
    """4 x 3 x 3 cubes with a 2 x 1 x 3 notch: concave, 30 cubes, 180 tets."""
    keep = np.ones((4, 3, 3), dtype=bool)
    keep[1:3, 1, :] = False
    return make_cube_grid((4, 3, 3), keep), keep


def slab_chords(orig, dirs, keep, t_min=None):
    """Total length of each ray inside the kept unit cubes (slab clipping per cube)."""
    total = np.zeros(len(orig))
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / dirs
    for c in np.argwhere(keep):  # a few dozen cubes
        t0 = (c - orig) * inv
        t1 = (c + 1 - orig) * inv
        lo = np.nanmax(np.minimum(t0, t1), axis=1)
        hi = np.nanmin(np.maximum(t0, t1), axis=1)
        if t_min is not None:
            lo = np.maximum(lo, t_min)
        total += np.maximum(hi - lo, 0.0)
    return total


def tf_smooth(lo, hi, density):
    x = lambda f: lo + f * (hi - lo)
    return TransferFunction([[x(0), 0.1, 0.3, 1.0, 0.1 * density], [x(0.45), 0.2, 1.0, 0.4, 1.0 * density],
                             [x(0.7), 1.0, 0.9, 0.1, 0.3 * density], [x(1), 1.0, 0.1, 0.1, 0.8 * density]], (lo, hi))


VIEW = np.array([0.83, 0.55, -0.47])  # generic: no pixel centre on a face plane


# ---------------------------------------------------------------- camera
def test_camera_pixel_contract():
    cam = Camera(eye=(5, -4, 3), target=(0.5, 0.2, 0.1), fov_deg=40, width=8, height=5)
    o, d = cam.rays()
    assert o.shape == (40, 3) and np.allclose(np.linalg.norm(d, axis=1), 1)
    f = np.array([0.5, 0.2, 0.1]) - np.array([5, -4, 3])
    f /= np.linalg.norm(f)
    r = np.cross(f, [0, 0, 1])
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    t = math.tan(math.radians(20))
    for i, j in ((0, 0), (7, 0), (3, 4), (5, 2)):
        x = (2 * (i + 0.5) / 8 - 1) * t * 8 / 5
        y = (1 - 2 * (j + 0.5) / 5) * t
        want = f + x * r + y * u
        np.testing.assert_allclose(d[j * 8 + i], want / np.linalg.norm(want), atol=1e-12)
        # project() inverts the ray, and the OpenGL matrices give the same pixel centre
        ij, depth = cam.project((o[j * 8 + i] + 3.0 * d[j * 8 + i])[None])
        np.testing.assert_allclose(ij[0], [i, j], atol=1e-9)
        clip = cam.projection_matrix(0.1, 100) @ cam.view_matrix() @ np.append(o[0] + 3.0 * d[j * 8 + i], 1)
        ndc = clip[:3] / clip[3]
        np.testing.assert_allclose([(ndc[0] + 1) * 8 / 2 - 0.5, (1 - ndc[1]) * 5 / 2 - 0.5], [i, j], atol=1e-9)
        assert -1 < ndc[2] < 1
    # default up: +Z, or +Y when looking along Z
    assert np.allclose(cam.up @ [0, 0, 1] > 0, True)
    top = Camera(eye=(0, 0, 5), target=(0, 0, 0))
    np.testing.assert_allclose(top.up, [0, 1, 0], atol=1e-12)


def test_camera_orthographic_contract():
    cam = Camera(target=(1, 2, 3), direction=(0, 1, 0), orthographic=True, ortho_scale=4.0, width=4, height=2)
    o, d = cam.rays()
    np.testing.assert_allclose(d, np.tile([0, 1, 0], (8, 1)))
    # right = f x up = (0,1,0) x (0,0,1) = +X; row 0 at the top (+Z)
    np.testing.assert_allclose(o[0], [1 + (2 * 0.5 / 4 - 1) * 2 * 2, 2, 3 + (1 - 2 * 0.5 / 2) * 2])
    np.testing.assert_allclose(o[7], [1 + (2 * 3.5 / 4 - 1) * 4, 2, 3 + (1 - 2 * 1.5 / 2) * 2])
    clip = cam.projection_matrix(-10, 10) @ cam.view_matrix() @ np.append(o[5] + 0.3 * d[5], 1)
    np.testing.assert_allclose([(clip[0] + 1) * 4 / 2 - 0.5, (1 - clip[1]) * 2 / 2 - 0.5], [1, 1], atol=1e-12)


@pytest.mark.parametrize("kw,msg", [
    (dict(eye=(0, 0, 0), target=(0, 0, 0)), "non-zero"),
    (dict(target=(0, 0, 0)), "eye and target, or a direction"),
    (dict(direction=(1, 0, 0), orthographic=True, target=(0, 0, 0)), "ortho_scale"),
    (dict(eye=(0, 0, 0), target=(1, 0, 0), fov_deg=0), "fov"),
    (dict(eye=(0, 0, 0), target=(1, 0, 0), up=(2, 0, 0)), "parallel"),
    (dict(eye=(0, 0, 0), target=(1, 0, 0), width=0), "size"),
])
def test_camera_bad_input(kw, msg):
    with pytest.raises(ValueError, match=msg):
        Camera(**kw)


# ---------------------------------------------------------------- fragments and gradients
@pytest.mark.parametrize("ortho", [False, True])
def test_fragments_sum_to_chords_and_carry_exact_scalars(ortho):
    mesh, keep = u_shape()
    cam = Camera.fit(mesh.bounds, VIEW, 40, 32, orthographic=ortho)
    fr = compute_fragments(mesh, cam, "linear", max_candidates=5000)  # forces several bands/groups
    o, d = cam.rays()
    got = np.bincount(fr.pixel, weights=fr.length, minlength=len(o))
    want = slab_chords(o, d, keep, None if ortho else 0.0)
    assert want.max() > 2.0 and (want > 0).mean() > 0.3
    np.testing.assert_allclose(got, want, atol=1e-9)
    np.testing.assert_allclose(fr.s_f, (o[fr.pixel] + fr.t_in[:, None] * d[fr.pixel]) @ A, atol=1e-9)
    np.testing.assert_allclose(fr.s_b, (o[fr.pixel] + fr.t_out[:, None] * d[fr.pixel]) @ A, atol=1e-9)
    # a linear field has the same gradient everywhere: unit A at every vertex and fragment
    np.testing.assert_allclose(fr.G_f, np.tile(A / np.linalg.norm(A), (len(fr), 1)), atol=1e-6)


def test_fragments_with_eye_inside_the_mesh():
    """Perspective rays start at the eye: tets around and behind it are clipped to t >= 0."""
    mesh, keep = u_shape()
    cam = Camera(eye=(0.5, 0.5, 1.5), target=(3.5, 2.5, 1.2), fov_deg=60, width=24, height=20)
    fr = compute_fragments(mesh, cam, "linear", with_gradients=False)
    o, d = cam.rays()
    got = np.bincount(fr.pixel, weights=fr.length, minlength=len(o))
    np.testing.assert_allclose(got, slab_chords(o, d, keep, 0.0), atol=1e-9)
    assert fr.t_in.min() >= 0


def test_vertex_gradients_are_volume_weighted_and_unit():
    rng = np.random.default_rng(0)
    P = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1.0]])
    T = np.array([[0, 1, 2, 3], [1, 2, 3, 4]])
    T[1] = T[1][[1, 0, 2, 3]] if TetMesh(P, T[:1]).volumes[0] < 0 else T[1]
    v = rng.normal(size=5)
    g = tet_gradients(P, T, v)
    for k in range(2):  # exact: reproduces the vertex values
        np.testing.assert_allclose(v[T[k, 1:]] - v[T[k, 0]], (P[T[k, 1:]] - P[T[k, 0]]) @ g[k], atol=1e-12)
    vol = np.abs([np.linalg.det(P[t[1:]] - P[t[0]]) / 6 for t in T])
    gv = vertex_gradients(P, T, v, normalise=False)
    np.testing.assert_allclose(gv[0], g[0])
    np.testing.assert_allclose(gv[1], (vol[0] * g[0] + vol[1] * g[1]) / vol.sum())
    np.testing.assert_allclose(np.linalg.norm(vertex_gradients(P, T, v), axis=1), 1.0)


# ---------------------------------------------------------------- exact renderer
def single_tet():
    P = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    return TetMesh(P, np.array([[0, 1, 2, 3]]), {"s": P @ [1.0, -2.0, 0.5]})


def tet_chords(o, d, t_min):
    """Ray through {x, y, z >= 0, x + y + z <= 1} by clipping against the four half-spaces."""
    lo = np.full(len(o), -np.inf if t_min is None else t_min)
    hi = np.full(len(o), np.inf)
    for n, h in (([-1, 0, 0], 0), ([0, -1, 0], 0), ([0, 0, -1], 0), ([1, 1, 1], 1)):
        n = np.array(n, float)
        nd, no = d @ n, o @ n
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (h - no) / nd
        lo = np.where(nd < 0, np.maximum(lo, t), lo)
        hi = np.where(nd > 0, np.minimum(hi, t), hi)
        hi = np.where((nd == 0) & (no > h), -np.inf, hi)
    return np.maximum(hi - lo, 0.0)


@pytest.mark.parametrize("ortho", [False, True])
def test_single_tet_constant_function_closed_form(ortho):
    """alpha = 1 - exp(-rho chord), rgb = kappa alpha; the chord comes from plane clipping."""
    mesh = single_tet()
    rho, kappa = 2.5, np.array([0.9, 0.5, 0.2])
    tf = TransferFunction([[-3, *kappa, rho], [3, *kappa, rho]])
    if ortho:
        cam = Camera(target=(0.25, 0.25, 0.25), direction=-np.array([1.1, 0.8, 0.6]), orthographic=True,
                     ortho_scale=1.6, width=33, height=27)
    else:
        cam = Camera(eye=(1.8, 1.4, 1.1), target=(0.25, 0.25, 0.25), fov_deg=45, width=33, height=27)
    img = render_image(mesh, cam, tf, "exact")
    assert img.shape == (27, 33, 4) and img.dtype == np.float32
    o, d = cam.rays()
    chord = tet_chords(o, d, None if ortho else 0.0)
    alpha = 1 - np.exp(-rho * chord)
    assert (chord > 0).mean() > 0.2
    np.testing.assert_allclose(img[..., 3].ravel(), alpha, atol=1e-6)
    np.testing.assert_allclose(img[..., :3].reshape(-1, 3), alpha[:, None] * kappa, atol=1e-6)


def raymarch(mesh_keep, cam, tf, light, n=6000):
    """Brute force: march every ray through the union of kept unit cubes with n midpoint
    steps; field A.x, unit gradient A/|A| everywhere, two-sided diffuse |G.L|."""
    o, d = cam.rays()
    nrm = A / np.linalg.norm(A)
    out = np.zeros((len(o), 4))
    ext = np.array(mesh_keep.shape, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = np.nanmax(np.minimum(-o / d, (ext - o) / d), axis=1)
        t1 = np.nanmin(np.maximum(-o / d, (ext - o) / d), axis=1)
    for k in np.flatnonzero(t1 > t0):  # rays of a small image
        ts = t0[k] + (np.arange(n) + 0.5) / n * (t1[k] - t0[k])
        x = o[k] + ts[:, None] * d[k]
        cell = np.floor(x).astype(int)
        ok = np.all((cell >= 0) & (cell < mesh_keep.shape), axis=1)
        ok[ok] = mesh_keep[tuple(cell[ok].T)]
        v = tf.evaluate(x @ A)
        step = np.where(ok, v[:, 3], 0.0) * (t1[k] - t0[k]) / n
        T = np.exp(-(np.cumsum(step) - 0.5 * step))
        I = abs(nrm @ light.vectors(d[k:k + 1])[0])
        shade = light.ambient + light.diffuse * I
        out[k, :3] = (step * T * shade) @ v[:, :3]
        out[k, 3] = 1 - np.exp(-step.sum())
    return out.reshape(cam.height, cam.width, 4)


def test_exact_renderer_against_ray_marching():
    """Concave mesh, smooth function, diffuse headlight: max abs error 2e-3 per channel."""
    mesh, keep = u_shape()
    lo, hi = mesh.field_range("linear")
    tf = tf_smooth(lo, hi, 1.2)
    cam = Camera.fit(mesh.bounds, VIEW, 20, 16)
    light = Light(0.4, 0.6, 0.0)
    img = render_exact(mesh, cam, tf, light, field="linear")
    want = raymarch(keep, cam, tf, light)
    assert want[..., 3].max() > 0.5
    assert np.abs(img - want).max() < 2e-3


def test_orthographic_is_the_far_limit_of_perspective():
    mesh, _ = u_shape()
    lo, hi = mesh.field_range("linear")
    tf = tf_smooth(lo, hi, 0.8)
    c = mesh.bounds.mean(axis=0)
    f = VIEW / np.linalg.norm(VIEW)
    ortho = Camera(target=c, direction=f, orthographic=True, ortho_scale=7.0, width=24, height=20)
    dist = 2000.0
    fov = math.degrees(2 * math.atan(3.5 / dist))
    persp = Camera(eye=c - dist * f, target=c, fov_deg=fov, width=24, height=20)
    a = render_exact(mesh, ortho, tf, field="linear")
    b = render_exact(mesh, persp, tf, field="linear")
    assert a[..., 3].max() > 0.3
    assert np.abs(a - b).max() < 5e-3


# ---------------------------------------------------------------- compositor
def ray_order(mesh, cam):
    """A back-to-front order consistent with the depth order of the segments on every pixel
    ray (a topological sort of 'behind' pairs taken from the rays themselves)."""
    fr = compute_fragments(mesh, cam, None, with_gradients=False)
    idx = np.lexsort((fr.t_in, fr.pixel))
    pix, tet = fr.pixel[idx], fr.tet[idx]
    same = pix[1:] == pix[:-1]
    front, back = tet[:-1][same], tet[1:][same]
    m = mesh.n_tets
    indeg = np.bincount(front, minlength=m)  # back must come before front
    order, alive = [], np.ones(m, dtype=bool)
    while alive.any():
        ready = np.flatnonzero(alive & (indeg == 0))
        assert len(ready), "the rays' depth relation has a cycle"
        order.append(ready)
        alive[ready] = False
        hit = np.isin(back, ready)
        np.subtract.at(indeg, front[hit], 1)
        back, front = back[~hit], front[~hit]
    return np.concatenate(order), fr


def wrong_pixels(order, fr, n_pixels):
    """Pixels whose segments the order blends in a different sequence than their depth."""
    pos = np.empty(int(fr.tet.max()) + 1, dtype=np.int64)
    pos[order] = np.arange(len(order))
    idx = np.lexsort((fr.t_in, fr.pixel))
    pix, p = fr.pixel[idx], pos[fr.tet[idx]]
    same = pix[1:] == pix[:-1]
    bad = same & (p[:-1] < p[1:])  # nearer segment drawn before (behind) the farther one
    out = np.zeros(n_pixels, dtype=bool)
    out[pix[1:][bad]] = True
    return out


@pytest.fixture(scope="module")
def scene():
    mesh, keep = u_shape()
    lo, hi = mesh.field_range("linear")
    tf = tf_smooth(lo, hi, 5.0)  # dense enough that front/back within a tet matter
    cam = Camera.fit(mesh.bounds, VIEW, 48, 40)
    light = Light(0.35, 0.65, 0.0)
    ref = render_exact(mesh, cam, tf, light, field="linear")
    order, fr = ray_order(mesh, cam)
    return dict(mesh=mesh, tf=tf, cam=cam, light=light, ref=ref, order=order, fr=fr)


def test_compositor_with_exact_order_matches_reference(scene):
    """Through the 128 x 128 x 64 table: 99th percentile of the per-pixel max channel error
    below 2/255, maximum below 4/255."""
    s = scene
    img = render_image(s["mesh"], s["cam"], s["tf"], "order", order=s["order"], light=s["light"], field="linear")
    err = difference_image(img, s["ref"])
    assert s["ref"][..., 3].max() > 0.5
    assert np.percentile(err, 99) < 2 / 255
    assert err.max() < 4 / 255


def test_wrong_order_differs_exactly_where_the_order_is_wrong(scene):
    s = scene
    n_pix = s["cam"].width * s["cam"].height
    good = render_order(s["mesh"], s["cam"], s["tf"], s["order"], light=s["light"], field="linear")
    for name, bad_order in (("reversed", s["order"][::-1]), ("centroid", np.argsort(s["mesh"].centroids @ s["cam"].forward))):
        img = render_order(s["mesh"], s["cam"], s["tf"], bad_order, light=s["light"], field="linear")
        err = difference_image(img, s["ref"]).ravel()
        wrong = wrong_pixels(bad_order, s["fr"], n_pix)
        assert np.all(err[~wrong] < 4 / 255), name  # correct wherever the order is right
        np.testing.assert_allclose(img.reshape(-1, 4)[~wrong], good.reshape(-1, 4)[~wrong], atol=1e-6)
        if name == "reversed":  # back to front everywhere: most covered pixels are wrong
            covered = s["ref"][..., 3].ravel() > 0.05
            assert wrong[covered].mean() > 0.9
            assert (err[covered] > 1 / 255).mean() > 0.5


def test_group_spans_are_composited_in_depth_order(scene):
    s = scene
    order = s["order"].copy()
    a, b = 40, 140
    rng = np.random.default_rng(5)
    scrambled = order.copy()
    scrambled[a:b] = rng.permutation(order[a:b])
    exact = render_order(s["mesh"], s["cam"], s["tf"], order, light=s["light"], field="linear")
    grouped = render_order(s["mesh"], s["cam"], s["tf"], scrambled, group_spans=[[a, b]], light=s["light"], field="linear")
    plain = render_order(s["mesh"], s["cam"], s["tf"], scrambled, light=s["light"], field="linear")
    np.testing.assert_allclose(grouped, exact, atol=1e-6)
    assert np.abs(plain - exact).max() > 1e-2


def test_mpvo_nc_on_a_concave_sample_shows_errors_where_it_should():
    """With the project's sorters: convexified MPVO matches the reference, MPVO-NC on a
    concave mesh does not, and its errors lie where its order contradicts the rays."""
    from tetra_convexify.core.convexify import cutting as convexify
    from tetra_convexify.core.visibility import sort as sorting, sortgraph
    keep = np.ones((5, 3, 4), dtype=bool)
    keep[1:4, 1:, 1:3] = False  # a deep slot
    mesh = make_cube_grid((5, 3, 4), keep)
    lo, hi = mesh.field_range("linear")
    tf = tf_smooth(lo, hi, 1.0)
    eye = np.array([3.25, 0.71, 5.84])  # above the slot, close: MPVO-NC is wrong on ~180 pixels
    cam = Camera(eye=eye, target=(2.5, 1.5, 2.0), fov_deg=50, width=40, height=32)
    ref = render_exact(mesh, cam, tf, field="linear")
    graph = sortgraph.build_sort_graph(mesh, convexify.convexify(mesh))
    fr = compute_fragments(mesh, cam, "linear", with_gradients=False)
    res = {}
    for method in ("convex", "nc", "centroid"):
        r = sorting.sort_view(method, mesh, graph, eye=eye)
        img = render_order(mesh, cam, tf, r.order, r.group_spans, field="linear")
        res[method] = (difference_image(img, ref).ravel(), wrong_pixels(r.order, fr, 40 * 32))
    err, wrong = res["convex"]
    assert not wrong.any() and np.percentile(err, 99) < 2 / 255
    for method in ("nc", "centroid"):
        err, wrong = res[method]
        assert wrong.sum() > 50, method
        assert np.all(err[~wrong] < 4 / 255), method
        # MPVO-NC misorders whole runs of cells across the slot; centroid sort mostly swaps
        # neighbours of similar colour, so fewer of its wrong pixels show.
        assert (err[wrong] > 1 / 255).mean() > (0.3 if method == "nc" else 0.05), method


# ---------------------------------------------------------------- lighting
@pytest.fixture(scope="module")
def lit_scene():
    mesh = make_cube_grid((3, 3, 3))
    lo, hi = mesh.field_range("linear")
    return mesh, tf_smooth(lo, hi, 1.0)


def test_lighting_terms(lit_scene):
    mesh, tf = lit_scene
    cam = Camera(target=(1.5, 1.5, 1.5), direction=VIEW, orthographic=True, ortho_scale=6, width=24, height=24)
    r = lambda light: render_exact(mesh, cam, tf, light, field="linear")
    base = r(Light(0.5, 0.5, 0.0, 8.0))
    np.testing.assert_array_equal(r(Light(0.5, 0.5, 0.0, 64.0)), base)  # k_s = 0: p is irrelevant
    assert np.abs(r(Light(0.5, 0.9, 0.0)) - base).max() > 1e-2        # k_d matters
    assert np.abs(r(Light(0.5, 0.5, 0.8, 2.0)) - base).max() > 1e-2   # k_s matters
    # orthographic headlight = fixed light from the viewer; another fixed light differs
    np.testing.assert_allclose(r(Light(0.5, 0.5, 0.0, 8.0, tuple(-VIEW))), base, atol=1e-6)
    assert np.abs(r(Light(0.5, 0.5, 0.0, 8.0, (1.0, -1.0, 0.0))) - base).max() > 1e-2
    # unlit equals ambient 1 and alpha never depends on lighting
    unlit = r(Light.preset("none"))
    np.testing.assert_allclose(unlit[..., 3], base[..., 3], atol=1e-7)
    np.testing.assert_allclose(r(Light(0.5, 0.0, 0.0)), unlit * [0.5, 0.5, 0.5, 1.0], atol=1e-6)


def test_specular_table_approximates_exact_integral(lit_scene):
    """With a linear field the gradient is constant, so the table's representative gradient is
    exact: the specular compositor image matches the reference like the diffuse one."""
    mesh, tf = lit_scene
    cam = Camera.fit(mesh.bounds, VIEW, 24, 24)
    light = Light.preset("specular")
    ref = render_exact(mesh, cam, tf, light, field="linear")
    order, _ = ray_order(mesh, cam)
    img = render_order(mesh, cam, tf, order, light=light, field="linear")
    assert np.percentile(difference_image(img, ref), 99) < 2 / 255


# ---------------------------------------------------------------- API and images
def test_render_image_errors(lit_scene):
    mesh, tf = lit_scene
    cam = Camera.fit(mesh.bounds, VIEW, 8, 8)
    with pytest.raises(ValueError, match="needs an order"):
        render_image(mesh, cam, tf, "order")
    with pytest.raises(ValueError, match="unknown render method"):
        render_image(mesh, cam, tf, "fast")
    with pytest.raises(ValueError, match="more than once"):
        render_image(mesh, cam, tf, "order", order=[0, 0, 1])
    with pytest.raises(ValueError, match="outside"):
        render_image(mesh, cam, tf, "order", order=[mesh.n_tets])
    with pytest.raises(ValueError, match="no point field"):
        render_image(mesh, cam, tf, "exact", field="nope")
    with pytest.raises(ValueError, match="unknown light preset"):
        render_image(mesh, cam, tf, "exact", light="disco")


def test_image_files_roundtrip(tmp_path):
    rng = np.random.default_rng(0)
    img = rng.uniform(0, 1, (9, 13, 4)).astype(np.float32)
    img[..., :3] *= img[..., 3:]
    img[0, 0] = 0
    write_image(tmp_path / "a.exr", img)
    np.testing.assert_array_equal(read_image(tmp_path / "a.exr"), img)
    write_image(tmp_path / "a.png", img)
    back = read_image(tmp_path / "a.png")
    assert back.shape == img.shape
    np.testing.assert_allclose(back[..., 3], img[..., 3], atol=0.5 / 255 + 1e-6)
    np.testing.assert_allclose(back[..., :3], img[..., :3], atol=6 / 255)  # 8-bit sRGB of straight colour
    import OpenImageIO as oiio
    cfg = oiio.ImageSpec()
    cfg.attribute("oiio:UnassociatedAlpha", 1)  # the stored bytes, not premultiplied on read
    raw = oiio.ImageInput.open(str(tmp_path / "a.png"), cfg)
    px = raw.read_image(0, 0, 0, 4, "uint8")
    raw.close()
    x = img[4, 5]
    straight = x[:3] / x[3]
    srgb = np.where(straight <= 0.0031308, 12.92 * straight, 1.055 * straight ** (1 / 2.4) - 0.055)
    np.testing.assert_allclose(px[4, 5, :3], np.round(srgb * 255), atol=1)
    with pytest.raises(ValueError, match="unsupported"):
        write_image(tmp_path / "a.bmp", img)
    with pytest.raises(ValueError, match="RGBA"):
        write_image(tmp_path / "b.exr", img[..., :3])


def test_flat_tets_are_ignored():
    """A zero-volume tet adds nothing (and does not break the barycentric solve)."""
    mesh = single_tet()
    P = np.vstack([mesh.points, [[0.3, 0.3, 0.0]]])
    flat = TetMesh(P, np.array([[0, 1, 2, 3], [0, 1, 2, 4]]), {"s": P @ [1.0, -2.0, 0.5]})
    cam = Camera.fit(mesh.bounds, VIEW, 16, 16)
    tf = TransferFunction.preset("rainbow", -2.0, 1.0, density=3.0)
    np.testing.assert_array_equal(render_exact(flat, cam, tf, "diffuse"), render_exact(mesh, cam, tf, "diffuse"))


def test_compositor_with_data_outside_the_function_range(scene):
    """A function spanning only part of the data: the table is built over the data range
    too, so the compositor still matches the reference (tolerance as above)."""
    s = scene
    lo, hi = s["mesh"].field_range("linear")
    tf = tf_smooth(lo + 0.3 * (hi - lo), lo + 0.6 * (hi - lo), 3.0)
    ref = render_exact(s["mesh"], s["cam"], tf, s["light"], field="linear")
    img = render_order(s["mesh"], s["cam"], tf, s["order"], light=s["light"], field="linear")
    err = difference_image(img, ref)
    assert ref[..., 3].max() > 0.3
    assert np.percentile(err, 99) < 2 / 255 and err.max() < 4 / 255


def test_specular_model_reference_equals_table_model_without_table(lit_scene):
    """specular="model" uses the table's (w, s) formula on exact integrals; for a curved
    field it differs from the exact highlight integral, and the compositor is closer to it."""
    P = make_cube_grid((3, 3, 3))
    f = np.sin(1.3 * P.points[:, 0]) + np.cos(1.1 * P.points[:, 1]) * P.points[:, 2]
    mesh = TetMesh(P.points, P.tets, {"f": f})
    tf = tf_smooth(f.min(), f.max(), 1.5)
    cam = Camera.fit(mesh.bounds, VIEW, 24, 24)
    light = Light(0.2, 0.5, 1.0, 8.0)
    exact = render_exact(mesh, cam, tf, light, field="f")
    model = render_exact(mesh, cam, tf, light, field="f", specular="model")
    order, _ = ray_order(mesh, cam)
    table = render_order(mesh, cam, tf, order, light=light, field="f")
    assert np.abs(exact - model).max() > 1 / 255
    assert np.percentile(difference_image(table, model), 99) < 2 / 255
    np.testing.assert_allclose(render_exact(mesh, cam, tf, Light(0.2, 0.5, 0.0), field="f", specular="model"),
                               render_exact(mesh, cam, tf, Light(0.2, 0.5, 0.0), field="f"), atol=1e-7)
    with pytest.raises(ValueError, match="specular"):
        render_exact(mesh, cam, tf, light, field="f", specular="fast")
