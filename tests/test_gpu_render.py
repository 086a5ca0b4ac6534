"""GPU renderer (gpu_draw) against independent CPU truths.

The GPU images are rendered by tests/gpu_scripts/render_jobs.py in one Blender (bpy)
subprocess per test session (background mode, Workbench trick, Mesa llvmpipe here); every
test skips with the reason when no GPU context can be created.

The CPU truth in this file is written independently of gpu_draw: per pixel, the ray is
intersected with every tet by brute force, the segments are sorted by depth, integrated
with ``core.preintegrate.integrate_segments`` (accurate quadrature, no table) and composited
front to back. Scalars and gradients at the segment ends come from barycentric coordinates
(sub-tet volumes). A test-local MPVO-NC order (no boundary handling) and an order-following
compositor predict where a wrong order must show.
"""
from __future__ import annotations

import itertools
import pickle
import subprocess
import sys

import numpy as np
import pytest

from tetra_convexify.core.optics.lighting import Light, shade_segment
from tetra_convexify.core.optics.preintegrate import default_ref_length, integrate_segments, preintegrate
from tetra_convexify.core.mesh.tetmesh import FACE_VERTS, TetMesh, signed_volumes
from tetra_convexify.core.optics.transfer import TransferFunction

from helpers import GPU_MEAN_BOUND as MEAN_BOUND, GPU_P99_BOUND as P99_BOUND, GPU_TF as TF, ROOT, error_stats, run_gpu_jobs

W, H = 64, 64
FOV = 30.0

# Error bounds on premultiplied RGBA in [0, 1] (all channels, all pixels), GPU vs exact CPU.


# ----------------------------------------------------------------------------- meshes
def cube_grid(n=(4, 4, 4), keep=None, h=0.5) -> TetMesh:
    """Cubes of side h, each split into 6 tets along its main diagonal (Kuhn); keep masks
    cubes. Field f: a smooth non-linear function (so gradients vary across tets)."""
    nx, ny, nz = n
    keep = np.ones(n, bool) if keep is None else keep
    g = np.stack(np.meshgrid(np.arange(nx + 1), np.arange(ny + 1), np.arange(nz + 1), indexing="ij"), -1)
    pts = g.reshape(-1, 3).astype(float) * h
    vid = lambda c: (c[..., 0] * (ny + 1) + c[..., 1]) * (nz + 1) + c[..., 2]
    cells = np.argwhere(keep)
    tets = []
    e = np.eye(3, dtype=int)
    for a, b, _ in itertools.permutations(range(3)):  # 6 Kuhn tets per cube
        path = [cells, cells + e[a], cells + e[a] + e[b], cells + 1]
        tets.append(np.stack([vid(p) for p in path], 1))
    tets = np.concatenate(tets)
    neg = signed_volumes(pts, tets) < 0
    tets[neg] = tets[neg][:, [0, 2, 1, 3]]
    used, inv = np.unique(tets, return_inverse=True)
    pts = pts[used]
    c = pts - pts.mean(0)
    f = 0.5 + 0.4 * np.sin(1.3 * c[:, 0] + 0.7) * np.cos(0.9 * c[:, 1]) + 0.15 * c[:, 2]
    return TetMesh(pts, inv.reshape(-1, 4), point_data={"f": np.clip(f, 0, 1)})


def bary_vertex_gradients(mesh: TetMesh, f: np.ndarray) -> np.ndarray:
    """Unit volume-weighted vertex gradients (core.lighting's convention) from the classic
    formula grad = sum_i f_i grad(lambda_i), grad(lambda_i) = -outward area normal_i / (3 V)."""
    p = mesh.points[mesh.tets]
    grad = np.zeros((mesh.n_tets, 3))
    vol = mesh.volumes
    for i in range(4):
        q = p[:, FACE_VERTS[i]]
        area_n = 0.5 * np.cross(q[:, 1] - q[:, 0], q[:, 2] - q[:, 0])  # outward, opposite vertex i
        grad += f[mesh.tets[:, i], None] * area_n / (-3.0 * vol[:, None])
    acc = np.zeros((mesh.n_points, 3))
    ws = np.zeros(mesh.n_points)
    for i in range(4):
        np.add.at(acc, mesh.tets[:, i], grad * vol[:, None])
        np.add.at(ws, mesh.tets[:, i], vol)
    g = acc / ws[:, None]
    return g / np.linalg.norm(g, axis=1, keepdims=True)


# ----------------------------------------------------------------------------- camera
def look_at(eye, target, up=(0.0, 0.0, 1.0)):
    eye, target, up = (np.asarray(v, float) for v in (eye, target, up))
    f = target - eye
    f /= np.linalg.norm(f)
    r = np.cross(f, up)
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = r, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def perspective(fov, aspect, near, far):
    t = np.tan(np.radians(fov) / 2)
    m = np.zeros((4, 4))
    m[0, 0], m[1, 1] = 1 / (t * aspect), 1 / t
    m[2, 2], m[2, 3], m[3, 2] = (far + near) / (near - far), 2 * far * near / (near - far), -1
    return m


def pixel_rays(view, width, height, fov):
    """Unit ray directions per pixel (row 0 at the top)."""
    t = np.tan(np.radians(fov) / 2)
    i, j = np.meshgrid(np.arange(width), np.arange(height))
    x = (2 * (i + 0.5) / width - 1) * t * width / height
    y = (1 - 2 * (j + 0.5) / height) * t
    R = view[:3, :3]
    d = x[..., None] * R[0] + y[..., None] * R[1] - R[2]
    return (d / np.linalg.norm(d, axis=-1, keepdims=True)).reshape(-1, 3)


class View:
    """A pinhole camera (the pixel rays of core.camera), or with ``ortho_half_height`` an
    orthographic one: parallel rays from the pixel centres of an image plane through the
    eye, half height ``ortho_half_height``, half width scaled by W/H."""

    def __init__(self, mesh, eye, target=None, ortho_half_height=None):
        self.eye = np.asarray(eye, float)
        target = mesh.bounds.mean(0) if target is None else target
        self.view = look_at(self.eye, target)
        r = np.linalg.norm(mesh.bounds[1] - mesh.bounds[0])
        dist = np.linalg.norm(self.eye - target)
        near, far = max(dist - r, 0.05), dist + r
        if ortho_half_height is None:
            self.proj = perspective(FOV, W / H, near, far)
            self.dirs = pixel_rays(self.view, W, H, FOV)
            self.origins = self.eye
            return
        hh, hw = ortho_half_height, ortho_half_height * W / H
        self.proj = np.diag([1 / hw, 1 / hh, -2 / (far - near), 1.0])
        self.proj[2, 3] = -(far + near) / (far - near)
        i, j = np.meshgrid(np.arange(W), np.arange(H))
        x = ((2 * (i + 0.5) / W - 1) * hw).reshape(-1, 1)
        y = ((1 - 2 * (j + 0.5) / H) * hh).reshape(-1, 1)
        R = self.view[:3, :3]
        self.origins = self.eye + x * R[0] + y * R[1]
        self.dirs = np.broadcast_to(-R[2], self.origins.shape).copy()


# ----------------------------------------------------------------------------- CPU truth
def bary(mesh, tet, x):
    """Barycentric coordinates (N, 4) of points x in tets ``tet`` from sub-tet volumes."""
    p = mesh.points[mesh.tets[tet]]  # (N, 4, 3)
    lam = np.empty((len(tet), 4))
    for i in range(4):
        q = p.copy()
        q[:, i] = x
        e = q[:, 1:] - q[:, :1]
        lam[:, i] = np.einsum("ij,ij->i", np.cross(e[:, 0], e[:, 1]), e[:, 2])
    return lam / lam.sum(1, keepdims=True)


def ray_segments(mesh, origins, dirs, chunk=512):
    """All (ray, tet, t_in, t_out) with a non-empty intersection, by brute force; origins is
    one eye (3,) or one origin per ray (R, 3)."""
    origins = np.broadcast_to(np.asarray(origins, float), dirs.shape)
    p = mesh.points[mesh.tets[:, FACE_VERTS]]
    n = np.cross(p[:, :, 1] - p[:, :, 0], p[:, :, 2] - p[:, :, 0])  # (m, 4, 3) outward
    np0 = np.einsum("mfk,mfk->mf", n, p[:, :, 0])
    out = []
    for r0 in range(0, len(dirs), chunk):
        dn = np.einsum("rk,mfk->rmf", dirs[r0:r0 + chunk], n)
        num = np0[None] - np.einsum("rk,mfk->rmf", origins[r0:r0 + chunk], n)  # n.(p0 - o)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = num / dn
        t_in = np.where(dn < 0, t, -np.inf).max(2)
        t_out = np.where(dn > 0, t, np.inf).min(2)
        r, m = np.nonzero(t_out > t_in + 1e-12)
        out.append((r + r0, m, t_in[r, m], t_out[r, m]))
    return tuple(np.concatenate(c) for c in zip(*out))


def shade(seg12, i_f, i_b, light):
    """core.lighting.shade_segment (the formula the GPU must mirror) on exact integrals."""
    lt = Light.from_dict(light)
    out = shade_segment(seg12, i_f, i_b, None, lt)
    return out[:, :3], out[:, 3]


def segment_colours(mesh, grads, view, tf, light):
    ray, tet, t_in, t_out = ray_segments(mesh, view.origins, view.dirs)
    d = view.dirs[ray]
    o = np.broadcast_to(view.origins, view.dirs.shape)[ray]
    xf, xb = o + t_in[:, None] * d, o + t_out[:, None] * d
    f = mesh.point_data["f"]
    lf, lb = bary(mesh, tet, xf), bary(mesh, tet, xb)
    vi = mesh.tets[tet]
    s_f, s_b = (lf * f[vi]).sum(1), (lb * f[vi]).sum(1)
    g_f, g_b = np.einsum("nk,nkc->nc", lf, grads[vi]), np.einsum("nk,nkc->nc", lb, grads[vi])
    seg = integrate_segments(tf, s_f, s_b, t_out - t_in, ds_cells=256)
    if light.get("direction") is None:
        L = -d
    else:
        L = np.broadcast_to(np.asarray(light["direction"], float) / np.linalg.norm(light["direction"]), d.shape)
    rgb, alpha = shade(seg, (g_f * L).sum(1), (g_b * L).sum(1), light)
    return ray, tet, t_in, rgb, alpha


def composite(ray, key, rgb, alpha, n_rays):
    """Front-to-back 'under' compositing of segments per ray, nearest first by ``key``."""
    o = np.lexsort((key, ray))
    ray, rgb, alpha = ray[o], rgb[o], alpha[o]
    tau = -np.log(np.clip(1 - alpha, 1e-30, 1))
    cum = np.cumsum(tau)
    start = np.searchsorted(ray, ray, side="left")
    before = cum - tau - np.where(start > 0, cum[start - 1], 0.0)
    T = np.exp(-before)
    img = np.zeros((n_rays, 4))
    np.add.at(img, ray, np.concatenate([rgb, alpha[:, None]], 1) * T[:, None])
    return img.reshape(H, W, 4)


def exact_image(mesh, grads, view, tf, light):
    ray, tet, t_in, rgb, alpha = segment_colours(mesh, grads, view, tf, light)
    return composite(ray, t_in, rgb, alpha, len(view.dirs))


def order_image(mesh, grads, view, tf, light, order):
    """What compositing in cell ``order`` (back to front) gives, pixel by pixel."""
    ray, tet, t_in, rgb, alpha = segment_colours(mesh, grads, view, tf, light)
    rank = np.empty(mesh.n_tets)
    rank[order] = np.arange(len(order))
    return composite(ray, -rank[tet], rgb, alpha, len(view.dirs))


def mpvo_nc(mesh, eye, direction=None):
    """MPVO without boundary handling: across every interior face the tet on the eye's side
    comes later. Kahn levels (a loop over levels, vectorised inside). Exact for convex meshes
    of acyclic grids; wrong where a concave mesh hides tets behind gaps."""
    nb = mesh.neighbors
    p = mesh.points[mesh.tets[:, FACE_VERTS]]
    n = np.cross(p[:, :, 1] - p[:, :, 0], p[:, :, 2] - p[:, :, 0])
    if direction is None:  # eye outside the face: the neighbour is in front
        faces_eye = np.einsum("mfk,mfk->mf", n, eye - p[:, :, 0]) > 0
    else:
        faces_eye = n @ -np.asarray(direction, float) > 0
    a, fi = np.nonzero((nb >= 0) & faces_eye)
    b = nb[a, fi]
    indeg = np.bincount(b, minlength=mesh.n_tets)
    order_from = np.argsort(a, kind="stable")
    a, b = a[order_from], b[order_from]
    starts = np.searchsorted(a, np.arange(mesh.n_tets + 1))
    level = np.flatnonzero(indeg == 0)
    out = []
    while len(level):
        out.append(level)
        cnt = starts[level + 1] - starts[level]
        idx = np.repeat(starts[level], cnt) + (np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt))
        dec = np.bincount(b[idx], minlength=mesh.n_tets)
        nz = dec > 0
        indeg[nz] -= dec[nz]
        level = np.flatnonzero(nz & (indeg == 0))
    order = np.concatenate(out)
    assert len(order) == mesh.n_tets, "cyclic test mesh"
    return order


# ----------------------------------------------------------------------------- fixtures
AMBIENT = dict(ambient=1.0, diffuse=0.0, specular=0.0, exponent=16.0)
LIT = dict(ambient=0.4, diffuse=0.8, specular=0.6, exponent=8.0)
FIXED = dict(ambient=0.2, diffuse=1.0, specular=0.8, exponent=16.0, direction=(0.3, -0.8, 0.6))


class Scene:
    """Meshes, views, tables and orders of all GPU cases, built once."""

    def __init__(self):
        self.convex = cube_grid((4, 4, 4))
        # Two blocks with a gap between them (concave: volume < hull volume). MPVO-NC orders
        # each block on its own, so rays through both blocks composite them wrongly. (A
        # connected U shape is not enough here: the order propagates through its base.)
        keep = np.ones((5, 2, 3), bool)
        keep[2] = False
        self.concave = cube_grid((5, 2, 3), keep)
        self.grads = {k: bary_vertex_gradients(m, m.point_data["f"]) for k, m in
                      (("convex", self.convex), ("concave", self.concave))}
        # both meshes have the same cube size, so one table (and ref_length) serves both
        t = preintegrate(TF, resolution=(128, 64), ref_length=default_ref_length(self.convex.points, self.convex.tets))
        table = dict(tex0=t.tex0, tex1=t.tex1, tex2=t.tex2, lo=t.lo, hi=t.hi, ref_length=t.ref_length)
        self.tables = {"convex": table, "concave": table}
        self.v_convex = View(self.convex, (4.2, -3.1, 3.3))
        self.v_concave = View(self.concave, (-3.5, -0.8, 1.6))


def _job(scene, name, kind, view, order, light, spans=None, real_mask=None, max_layers=None, model=None):
    mesh = getattr(scene, kind)
    return dict(name=name, points=mesh.points, tets=mesh.tets, values=mesh.point_data["f"],
                gradients=scene.grads[kind], real_mask=real_mask, table=scene.tables[kind],
                view=view.view, proj=view.proj, width=W, height=H, order=order, spans=spans,
                light=light, model=model, max_layers=max_layers)


@pytest.fixture(scope="session")
def gpu(tmp_path_factory):
    """Build every case, render them all in one Blender subprocess, return (scene, images)."""
    sc = Scene()
    sc.order_convex = mpvo_nc(sc.convex, sc.v_convex.eye)
    sc.order_concave_nc = mpvo_nc(sc.concave, sc.v_concave.eye)
    sc.imag_mask = np.ones(sc.convex.n_tets, bool)
    sc.imag_mask[sc.convex.centroids[:, 2] > 1.5] = False  # top layer of cubes is "imaginary"
    m = sc.concave.n_tets
    all_group = np.array([[0, m]])
    jobs = [
        _job(sc, "convex_ambient", "convex", sc.v_convex, sc.order_convex, AMBIENT),
        _job(sc, "convex_lit", "convex", sc.v_convex, sc.order_convex, LIT),
        _job(sc, "concave_nc", "concave", sc.v_concave, sc.order_concave_nc, AMBIENT),
        # one cyclic group spanning every tet: depth peeling must restore the exact order
        _job(sc, "concave_group", "concave", sc.v_concave, sc.order_concave_nc, AMBIENT, spans=all_group,
             max_layers=None),
        _job(sc, "convex_imaginary", "convex", sc.v_convex, sc.order_convex, AMBIENT, real_mask=sc.imag_mask),
        # indices >= n_tets stand for imaginary cells of a convexified mesh: skipped
        _job(sc, "convex_extra_ids", "convex", sc.v_convex,
             np.insert(sc.order_convex, [0, 100, len(sc.order_convex)], [10**6, 10**6 + 1, 10**6 + 2]), AMBIENT),
    ]
    sc.v_ortho = View(sc.convex, (4.2, -3.1, 3.3), ortho_half_height=1.6)
    jobs.append(_job(sc, "convex_ortho_lit", "convex", sc.v_ortho, mpvo_nc(sc.convex, None, sc.v_ortho.dirs[0]), LIT))
    jobs.append(_job(sc, "convex_fixed_light", "convex", sc.v_convex, sc.order_convex, FIXED))
    for p in (4.0, 32.0):
        jobs.append(_job(sc, f"nospec_p{p:g}", "convex", sc.v_convex, sc.order_convex,
                         dict(LIT, specular=0.0, exponent=p)))
    for w in (0.0, 1.0):
        jobs.append(_job(sc, f"lit_w{w:g}", "convex", sc.v_convex, sc.order_convex, dict(LIT, weight=w)))
    jobs.append(_job(sc, "diffuse_only", "convex", sc.v_convex, sc.order_convex,
                     dict(ambient=0.0, diffuse=1.0, specular=0.0, exponent=8.0)))
    return sc, run_gpu_jobs(jobs, tmp_path_factory.mktemp("gpu"))


# ----------------------------------------------------------------------------- tests
def test_gpu_matches_exact_reference_ambient(gpu):
    sc, img = gpu
    ref = exact_image(sc.convex, sc.grads["convex"], sc.v_convex, TF, AMBIENT)
    assert ref[..., 3].max() > 0.5 and (ref[..., 3] > 0.01).mean() > 0.2  # a real image
    mean, p99, mx = error_stats(img["convex_ambient"], ref)
    assert mean < MEAN_BOUND and p99 < P99_BOUND, (mean * 255, p99 * 255, mx * 255)


def test_fixed_specular_weight_moves_the_highlight(gpu):
    sc, img = gpu
    # w = 0 and w = 1 take the highlight from the back and the front gradient only: both
    # differ from each other and from the pre-integrated w, and alpha never changes.
    a, b, auto = img["lit_w0"], img["lit_w1"], img["convex_lit"]
    assert np.abs(a - b).max() > 0.01 and np.abs(a - auto).max() > 0.005
    assert np.abs(a[..., 3] - auto[..., 3]).max() < 1e-6


def test_gpu_matches_exact_reference_lit(gpu):
    sc, img = gpu
    ref = exact_image(sc.convex, sc.grads["convex"], sc.v_convex, TF, LIT)
    mean, p99, mx = error_stats(img["convex_lit"], ref)
    assert mean < MEAN_BOUND and p99 < P99_BOUND, (mean * 255, p99 * 255, mx * 255)
    # lighting really changed the picture (else the test above proves little)
    assert np.abs(img["convex_lit"] - img["convex_ambient"]).max() > 0.05


def test_wrong_order_differs_where_cpu_compositor_predicts(gpu):
    sc, img = gpu
    ref = exact_image(sc.concave, sc.grads["concave"], sc.v_concave, TF, AMBIENT)
    pred = order_image(sc.concave, sc.grads["concave"], sc.v_concave, TF, AMBIENT, sc.order_concave_nc)
    gpu_nc = img["concave_nc"]
    wrong = np.abs(pred - ref).max(-1) > 8 / 255  # pixels the wrong order must spoil
    right = np.abs(pred - ref).max(-1) < 1e-9
    assert wrong.sum() >= 20, "test view does not expose the MPVO-NC error"
    # the GPU follows the order it was given: it matches the prediction, not the truth
    mean, p99, _ = error_stats(gpu_nc, pred)
    assert mean < MEAN_BOUND and p99 < P99_BOUND
    gpu_err = np.abs(gpu_nc - ref).max(-1)
    assert np.mean(gpu_err[wrong] > 4 / 255) > 0.95
    assert np.percentile(gpu_err[right], 99) < P99_BOUND


def test_cyclic_group_drawn_exactly_by_peeling(gpu):
    sc, img = gpu
    ref = exact_image(sc.concave, sc.grads["concave"], sc.v_concave, TF, AMBIENT)
    mean, p99, mx = error_stats(img["concave_group"], ref)
    assert mean < MEAN_BOUND and p99 < P99_BOUND, (mean * 255, p99 * 255, mx * 255)
    # and it repaired exactly the pixels the wrong order spoils
    assert np.abs(img["concave_nc"] - ref).max() > 8 / 255


def test_imaginary_cells_leave_no_trace(gpu):
    sc, img = gpu
    real = TetMesh(sc.convex.points, sc.convex.tets[sc.imag_mask], point_data=sc.convex.point_data)
    ref = exact_image(real, sc.grads["convex"], sc.v_convex, TF, AMBIENT)
    mean, p99, mx = error_stats(img["convex_imaginary"], ref)
    assert mean < MEAN_BOUND and p99 < P99_BOUND, (mean * 255, p99 * 255, mx * 255)
    assert np.abs(img["convex_imaginary"] - img["convex_ambient"]).max() > 0.05
    # imaginary ids beyond the tets: image identical to drawing the real order alone
    assert np.array_equal(img["convex_extra_ids"], img["convex_ambient"])


def test_orthographic_lit_matches_reference(gpu):
    sc, img = gpu
    ref = exact_image(sc.convex, sc.grads["convex"], sc.v_ortho, TF, LIT)
    assert (ref[..., 3] > 0.01).mean() > 0.2
    mean, p99, mx = error_stats(img["convex_ortho_lit"], ref)
    assert mean < MEAN_BOUND and p99 < P99_BOUND, (mean * 255, p99 * 255, mx * 255)


def test_fixed_light_matches_reference(gpu):
    sc, img = gpu
    ref = exact_image(sc.convex, sc.grads["convex"], sc.v_convex, TF, FIXED)
    mean, p99, mx = error_stats(img["convex_fixed_light"], ref)
    assert mean < MEAN_BOUND and p99 < P99_BOUND, (mean * 255, p99 * 255, mx * 255)
    assert np.abs(img["convex_fixed_light"] - img["convex_lit"]).max() > 0.05


def test_specular_strength_zero_ignores_exponent(gpu):
    sc, img = gpu
    assert np.array_equal(img["nospec_p4"], img["nospec_p32"])
    assert np.abs(img["convex_lit"] - img["nospec_p4"]).max() > 0.02  # specular on: visible


def test_diffuse_term_matches_reference(gpu):
    sc, img = gpu
    light = dict(ambient=0.0, diffuse=1.0, specular=0.0, exponent=8.0)
    ref = exact_image(sc.convex, sc.grads["convex"], sc.v_convex, TF, light)
    mean, p99, mx = error_stats(img["diffuse_only"], ref)
    assert mean < MEAN_BOUND and p99 < P99_BOUND, (mean * 255, p99 * 255, mx * 255)
    # alpha does not depend on lighting
    assert np.abs(img["diffuse_only"][..., 3] - img["convex_ambient"][..., 3]).max() < 1e-6


HANDLER_SCRIPT = ROOT / "tests" / "gpu_scripts" / "handler_checks.py"


@pytest.fixture(scope="session")
def handler_result(tmp_path_factory):
    import json

    mesh = cube_grid((3, 3, 3))
    t = preintegrate(TF, resolution=(64, 32), ref_length=default_ref_length(mesh.points, mesh.tets))
    ang = 0.7
    model = np.eye(4)
    model[:3, :3] = [[np.cos(ang), -np.sin(ang), 0], [np.sin(ang), np.cos(ang), 0], [0, 0, 1]]
    model[:3, :3] *= 1.5
    model[:3, 3] = [2.0, -1.0, 0.5]
    center_w = model[:3, :3] @ mesh.bounds.mean(0) + model[:3, 3]
    eye = center_w + np.array([4.0, -5.0, 3.0])
    view = look_at(eye, center_w)
    d = dict(points=mesh.points, tets=mesh.tets, values=mesh.point_data["f"],
             table=dict(tex0=t.tex0, tex1=t.tex1, tex2=t.tex2, lo=t.lo, hi=t.hi, ref_length=t.ref_length),
             view=view, proj=perspective(FOV, 1.0, 1.0, 20.0), width=48, height=48, model=model)
    tmp = tmp_path_factory.mktemp("handler")
    with open(tmp / "in.pkl", "wb") as f:
        pickle.dump(d, f)
    proc = subprocess.run([sys.executable, str(HANDLER_SCRIPT), str(tmp / "in.pkl"), str(tmp / "out.json")],
                          capture_output=True, text=True, timeout=300, cwd=ROOT)
    if proc.returncode == 3 or "GPU_UNAVAILABLE" in proc.stdout:
        pytest.skip([l for l in proc.stdout.splitlines() if "GPU_UNAVAILABLE" in l][0])
    if proc.returncode != 0:
        raise AssertionError(f"handler subprocess failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    res = json.loads((tmp / "out.json").read_text())
    res["expected_eye_local"] = (np.linalg.inv(model) @ np.append(eye, 1.0)).tolist()
    return res


def test_handler_register_unregister_and_file_load(handler_result):
    r = handler_result
    assert r["registered"] and r["load_pre_added"] == 1 and r["load_pre_added_twice"] == 1
    assert r["names_after_load"] == [] and r["registered_after_load"]
    assert not r["registered_after_unregister"] and r["load_pre_after_unregister"] == 0


def test_handler_sorts_in_object_space_only_when_needed(handler_result):
    r = handler_result
    assert r["drawn"] == 1 and r["alpha_max"] > 0.3
    np.testing.assert_allclose(r["eye_local"], r["expected_eye_local"], atol=1e-9)
    assert r["sorts_after_two_frames"] == 1
    assert r["sorts_after_rotation_about_eye"] == 1  # the eye did not move
    assert r["sorts_after_move"] == 2 and r["sorts_after_version"] == 3
    assert r["max_diff_repeat"] == 0.0
    # object transform (rotation, uniform scale 1.5, translation) handled like baked points
    assert r["max_diff_vs_baked_transform"] < 2 / 255
    # a mirroring transform (det < 0) flips the winding: still the front faces are drawn
    assert r["mirror_alpha_max"] > 0.3 and r["max_diff_mirror_vs_baked"] < 2 / 255


def test_handler_draws_a_subset_while_navigating(handler_result):
    r = handler_result
    assert r["nav_calls"] == 1  # only the moving frame was reduced and asked for a redraw
    assert r["nav_alpha_ratio"] < 0.8  # a tenth of the tets cover visibly less
    assert r["nav_rest_vs_full"] == 0.0  # at rest: exactly the full image


def test_navigation_subset_keeps_back_to_front_order():
    from tetra_convexify.gpu_draw.handler import navigation_subset

    order = np.array([5, 3, 9, 1, 0, 7, 2, 8, 4, 6])
    assert navigation_subset(order, 0) is None and navigation_subset(order, 10) is None
    assert list(navigation_subset(order, 4)) == [5, 1, 2, 6]  # every third, in the same order


def test_handler_draw_error_reported_once_and_disabled(handler_result):
    r = handler_result
    assert r["error_reports"] == 1
    assert r["bad_enabled"] is False and "sorting exploded" in r["bad_error"]
    assert r["drawn_with_bad"] == [1, 1]  # the healthy volume keeps drawing


# ----------------------------------------------------------------------------- samples
# The project's sample scenes through the public path (core.camera.Camera ->
# offscreen.render_offscreen) against core.reference_render.render_exact. All tets form one
# cyclic group, so depth peeling gives the exact per-pixel order whatever the mesh's shape;
# max_layers is the largest number of segments on any pixel ray (enough, and fast).
SAMPLE_CASES = [  # name, size, field, camera direction, orthographic, light preset
    ("blunt_fin", 1, None, (1.0, 0.8, -0.6), False, "diffuse"),
    ("cavity_sphere", 2, None, (0.3, 1.0, -0.4), False, "diffuse"),
    ("tunnel_block", 1, None, (1.0, 0.7, -0.5), True, "diffuse"),
    ("oring_seam", 1, None, (0.2, -1.0, -0.7), False, "ambient"),
    ("pinwheel_bars", 1, "along", (0.0, 0.0, -1.0), False, "diffuse"),
]
SW = SH = 48
SAMPLE_TF = TransferFunction([[0.0, 0.1, 0.3, 1.0, 1.0], [0.5, 0.3, 1.0, 0.3, 6.0], [1.0, 1.0, 0.3, 0.1, 3.0]],
                             range=(0.0, 1.0))  # densities per unit diagonal: a few optical depths


_SAMPLE_TABLE = {}


def sample_setup(name, size, field, direction, ortho, preset):
    """The sample scaled to unit diagonal and its field to [0, 1], so that one transfer
    function and one table (built once) serve every sample."""
    from tetra_convexify.core.camera import Camera
    from tetra_convexify.core.optics.lighting import Light
    from tetra_convexify.sample_scenes.generators import make_sample

    raw = make_sample(name, size)
    field = field or sorted(raw.point_data)[0]
    lo, hi = raw.field_range(field)
    diag = float(np.linalg.norm(raw.bounds[1] - raw.bounds[0]))
    mesh = TetMesh((raw.points - raw.bounds.mean(0)) / diag, raw.tets,
                   point_data={field: (raw.point_data[field] - lo) / (hi - lo)})
    tf = SAMPLE_TF
    cam = Camera.fit(mesh.bounds, direction=direction, width=SW, height=SH, orthographic=ortho)
    if "table" not in _SAMPLE_TABLE:
        _SAMPLE_TABLE["table"] = preintegrate(tf, resolution=(128, 64), ref_length=0.05)
    return mesh, field, tf, cam, _SAMPLE_TABLE["table"], Light.preset(preset)


def max_layers(mesh, cam, field):
    from tetra_convexify.core.cpu_render.fragments import iter_fragments

    most = 1
    for _, _, fr in iter_fragments(mesh, cam, field, False):
        if len(fr):
            most = max(most, int(np.bincount(fr.pixel).max()))
    return most


@pytest.fixture(scope="session")
def samples(tmp_path_factory):
    pytest.importorskip("tetra_convexify.sample_scenes.generators")
    from tetra_convexify.core.visibility.sort import sort_view

    jobs, cases = [], {}
    for case in SAMPLE_CASES:
        mesh, field, tf, cam, table, light = sample_setup(*case)
        name = case[0]
        cases[name] = (mesh, field, tf, cam, light)
        base = dict(points=mesh.points, tets=mesh.tets, values=mesh.point_data[field], gradients=None,
                    real_mask=None, table=table, camera=cam, light=light)
        m = mesh.n_tets
        jobs.append(dict(base, name=name, order=np.arange(m), spans=np.array([[0, m]]),
                         max_layers=max_layers(mesh, cam, field)))
        if name == "cavity_sphere":  # a deliberately wrong order: MPVO-NC's, reversed
            nc = sort_view("nc", mesh, eye=cam.eye)
            wrong = nc.order[::-1].copy()
            cases["wrong_order"] = (wrong, table)
            jobs.append(dict(base, name=name + "_wrong", order=wrong, spans=None))
    # several cyclic groups in one view: four pinwheel_bars copies seen along their axes
    mesh, field, tf, cam, light = four_pinwheels()
    res = four_pinwheels_sort(mesh, cam)
    cases["four_pinwheels"] = (mesh, field, tf, cam, light, res)
    base = dict(points=mesh.points, tets=mesh.tets, values=mesh.point_data[field], gradients=None,
                real_mask=None, table=_SAMPLE_TABLE["four"], camera=cam, light=light, order=res.order)
    jobs.append(dict(base, name="four_pinwheels", spans=res.group_spans))
    jobs.append(dict(base, name="four_pinwheels_spans_reversed", spans=res.group_spans[::-1].copy()))
    jobs.append(dict(base, name="four_pinwheels_one_layer", spans=res.group_spans, max_layers=1))
    return cases, run_gpu_jobs(jobs, tmp_path_factory.mktemp("samples"))


# the bars are thin at this scale: denser, so that a wrong order shows
FOUR_TF = TransferFunction([[0.0, 0.1, 0.3, 1.0, 40.0], [0.5, 0.3, 1.0, 0.3, 150.0], [1.0, 1.0, 0.3, 0.1, 80.0]],
                           range=(0.0, 1.0))


def four_pinwheels():
    """Four pinwheel_bars copies shifted by (0,0,0), (0,0,3), (12,0,0), (12,0,3), scaled
    like sample_setup, and a camera looking down their axes from (6, 0.3, 26.575) at
    (6, 0.3, 1.575), up +Y: every copy is a genuine visibility cycle of three tets."""
    from tetra_convexify.core.camera import Camera
    from tetra_convexify.core.optics.lighting import Light
    from tetra_convexify.sample_scenes.generators import make_sample

    bar = make_sample("pinwheel_bars")
    shifts = np.array([(0, 0, 0), (0, 0, 3), (12, 0, 0), (12, 0, 3)], float)
    pts = np.concatenate([bar.points + s for s in shifts])
    tets = np.concatenate([bar.tets + i * bar.n_points for i in range(len(shifts))])
    f = np.tile(bar.point_data["along"], len(shifts))
    lo, hi = f.min(), f.max()
    c = 0.5 * (pts.min(0) + pts.max(0))
    diag = float(np.linalg.norm(pts.max(0) - pts.min(0)))
    mesh = TetMesh((pts - c) / diag, tets, point_data={"along": (f - lo) / (hi - lo)})
    cam = Camera(eye=(np.array([6, 0.3, 26.575]) - c) / diag, target=(np.array([6, 0.3, 1.575]) - c) / diag,
                 up=(0, 1, 0), width=128, height=64)
    if "four" not in _SAMPLE_TABLE:
        _SAMPLE_TABLE["four"] = preintegrate(FOUR_TF, resolution=(128, 64), ref_length=0.05)
    return mesh, "along", FOUR_TF, cam, Light.preset("diffuse")


def four_pinwheels_sort(mesh, cam):
    from tetra_convexify.core.convexify.cutting import convexify
    from tetra_convexify.core.visibility.sort import sort_view
    from tetra_convexify.core.visibility.sortgraph import build_sort_graph

    graph = build_sort_graph(mesh, convexify(mesh, candidates=20, seed=0))
    return sort_view("convex", mesh, graph, eye=cam.eye)


def test_several_groups_in_one_view_match_cpu(samples):
    """The GPU walks the group spans by position (in whatever order they are passed) and
    peels each group to its last layer: it matches the exact CPU reference and the CPU
    compositor given the same order and spans."""
    from tetra_convexify.core.cpu_render.compositor import render_order
    from tetra_convexify.core.cpu_render.reference_render import render_exact

    cases, img = samples
    mesh, field, tf, cam, light, res = cases["four_pinwheels"]
    assert len(res.group_spans) >= 2, "the view must hold several cyclic groups"
    assert np.all(np.diff(res.group_spans[:, 0]) > 0), "the sort returns spans ascending"
    ref = render_exact(mesh, cam, tf, light, field=field)
    cpu = render_order(mesh, cam, tf, res.order, res.group_spans[::-1], light, field=field)
    assert ref[..., 3].max() > 0.3
    mean, p99, mx = error_stats(cpu, ref)  # the CPU compositor, spans in any order
    assert mean < MEAN_BOUND and p99 < P99_BOUND, (mean * 255, p99 * 255, mx * 255)
    no_groups = render_order(mesh, cam, tf, res.order, None, light, field=field)
    assert np.abs(no_groups - ref).max() > 8 / 255  # the groups' order matters in this view
    for name in ("four_pinwheels", "four_pinwheels_spans_reversed"):
        for truth in (ref, cpu):
            mean, p99, mx = error_stats(img[name], truth)
            assert mean < MEAN_BOUND and p99 < P99_BOUND and mx < 6 / 255, (name, mean * 255, p99 * 255, mx * 255)
        groups, layers, most, cut = img[name + "__peel"]
        assert groups == len(res.group_spans) and cut == 0 and most >= 2


def test_peeling_cap_is_reported(samples):
    """A layer cap below what the groups need is reported as truncation, not hidden."""
    from tetra_convexify.core.cpu_render.fragments import iter_fragments

    cases, img = samples
    mesh, field, _, cam, _, res = cases["four_pinwheels"]
    # the groups some pixel ray crosses more than once (CPU fragments, per group)
    gid = np.full(mesh.n_tets, -1)
    for g, (a, b) in enumerate(res.group_spans):
        gid[res.order[a:b]] = g
    most_per_group = np.zeros(len(res.group_spans), int)
    for _, _, fr in iter_fragments(mesh, cam, field, False):
        g = gid[fr.tet]
        for k in range(len(most_per_group)):  # four groups
            if np.any(g == k):
                most_per_group[k] = max(most_per_group[k], np.bincount(fr.pixel[g == k]).max())
    groups, layers, most, cut = img["four_pinwheels_one_layer__peel"]
    assert groups == len(res.group_spans) and most == 1
    assert cut == np.sum(most_per_group > 1) >= 1, (cut, most_per_group)
    assert img["four_pinwheels__peel"][2] >= most_per_group.max()  # uncapped: peeled at least that deep
    assert np.abs(img["four_pinwheels_one_layer"] - img["four_pinwheels"]).max() > 4 / 255


@pytest.mark.parametrize("name", [c[0] for c in SAMPLE_CASES])
def test_sample_matches_core_reference(samples, name):
    from tetra_convexify.core.cpu_render.reference_render import render_exact

    cases, img = samples
    mesh, field, tf, cam, light = cases[name]
    ref = render_exact(mesh, cam, tf, light, field=field)
    assert ref[..., 3].max() > 0.1, "sample view shows nothing"
    mean, p99, mx = error_stats(img[name], ref)
    assert mean < MEAN_BOUND and p99 < P99_BOUND, (mean * 255, p99 * 255, mx * 255)


def test_sample_wrong_order_matches_core_compositor(samples):
    """A wrong order (core.baselines' MPVO-NC reversed) on the cavity sphere: the GPU
    composites it as core.compositor does, and differs from the exact image where that does.
    (MPVO-NC itself happens to be right for these sample views; the two-block mesh above
    shows a genuine MPVO-NC failure.)"""
    from tetra_convexify.core.cpu_render.compositor import render_order
    from tetra_convexify.core.cpu_render.reference_render import render_exact

    cases, img = samples
    mesh, field, tf, cam, light = cases["cavity_sphere"]
    order, table = cases["wrong_order"]
    pred = render_order(mesh, cam, tf, order, None, light, field=field)
    ref = render_exact(mesh, cam, tf, light, field=field)
    gpu_img = img["cavity_sphere_wrong"]
    mean, p99, mx = error_stats(gpu_img, pred)
    assert mean < MEAN_BOUND and p99 < P99_BOUND, (mean * 255, p99 * 255, mx * 255)
    wrong = np.abs(pred - ref).max(-1) > 8 / 255
    assert wrong.sum() >= 20
    assert np.mean(np.abs(gpu_img - ref).max(-1)[wrong] > 4 / 255) > 0.95


# ----------------------------------------------------------------------------- packing (no GPU)
def test_packing_reproduces_vertex_fields_and_planes():
    from tetra_convexify.gpu_draw import packing

    mesh = cube_grid((2, 3, 2))
    rng = np.random.default_rng(1)
    pts = mesh.points + rng.normal(scale=0.05, size=mesh.points.shape)  # irregular tets
    mesh = TetMesh(pts, mesh.tets, point_data=mesh.point_data)
    f = mesh.point_data["f"]
    grads = rng.normal(size=(mesh.n_points, 3))
    origin = mesh.bounds.mean(0)
    tex = packing.pack_tets(mesh, f, grads, origin).reshape(-1, 4)[: mesh.n_tets * 8].reshape(-1, 8, 4)
    corners = mesh.points[mesh.tets] - origin  # (m, 4, 3)
    # the affine fields give back the vertex values at all four corners
    s = np.einsum("mk,mvk->mv", tex[:, 4, :3], corners) + tex[:, 4, 3:4]
    np.testing.assert_allclose(s, f[mesh.tets], atol=1e-5)
    G = np.einsum("mck,mvk->mvc", tex[:, 5:8, :3], corners) + tex[:, None, 5:8, 3]
    np.testing.assert_allclose(G, grads[mesh.tets], atol=1e-4)
    # plane i holds the three other corners and has corner i strictly inside
    dist = np.einsum("mfk,mvk->mfv", tex[:, :4, :3], corners) - tex[:, :4, 3:4]
    for i in range(4):
        others = [v for v in range(4) if v != i]
        assert np.abs(dist[:, i, others]).max() < 1e-5
        assert dist[:, i, i].max() < -1e-3
    # draw order travels as exact float32 integers
    order = rng.permutation(70000)
    tx = packing.order_texels(order).reshape(-1)
    assert np.array_equal(tx[: len(order)].astype(np.int64), order)


def test_renderer_rejects_bad_input_clearly():
    from types import SimpleNamespace

    from tetra_convexify.core.optics.lighting import as_light
    from tetra_convexify.gpu_draw.renderer import VolumeRenderer

    mesh = cube_grid((1, 1, 1))
    r = VolumeRenderer()
    with pytest.raises(KeyError, match="nope"):
        r.set_mesh(mesh, "nope")
    with pytest.raises(ValueError, match="real_mask"):
        r.set_mesh(mesh, "f", real_mask=np.ones(3, bool))
    r.set_mesh(mesh, "f")
    with pytest.raises(ValueError, match="group_spans"):
        r.prepare_order(np.arange(6), [[2, 9]])
    t = np.zeros((4, 8, 8, 4), np.float32)
    with pytest.raises(ValueError, match="scalar range"):
        r.set_tables(SimpleNamespace(tex0=t, tex1=t, tex2=t, lo=1.0, hi=1.0, ref_length=1.0))
    with pytest.raises(ValueError, match="unknown light"):
        as_light(dict(ambiant=1.0))
    with pytest.raises(ValueError, match="specular"):
        as_light(dict(specular=-1.0))
    # imaginary cells (ids >= n_tets, or masked) drop out and group spans follow them
    r.set_mesh(mesh, "f", real_mask=np.array([1, 1, 0, 1, 1, 1], bool))
    order, spans = r.prepare_order([5, 7, 2, 4, 3, 1, 0, 9], [[1, 6]])
    assert order.tolist() == [5, 4, 3, 1, 0] and spans.tolist() == [[1, 4]]
