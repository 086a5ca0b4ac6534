"""Cell fields drawn as they are: constant inside each tet.

CPU truth: a voxel grid whose 6 Kuhn tets per voxel share the voxel's value, seen
orthographically along an axis through voxel centres. Every ray then crosses whole voxels of
length h, and with a constant scalar a segment integrates in closed form: alpha =
1 - exp(-rho h), colour = kappa alpha (however the voxel's tets cut the ray, because
pieces of equal value compose to the same closed form). GPU: the gpu_draw renderer against
the CPU reference on a cell field with a different value in every tet (test_gpu_render's
offscreen machinery)."""

import numpy as np
import pytest

from tetra_convexify.core.camera import Camera
from tetra_convexify.core.cpu_render.compositor import render_order
from tetra_convexify.core.cpu_render.reference_render import render_exact
from tetra_convexify.core.mesh.tetmesh import TetMesh
from tetra_convexify.core.optics.preintegrate import default_ref_length, preintegrate
from tetra_convexify.core.visibility.sort import sort_view
from tetra_convexify.core.visibility.sortgraph import build_sort_graph
from tetra_convexify.sample_scenes.gen_grid import grid_point_shape, hex_tets

from helpers import GPU_MEAN_BOUND as MEAN_BOUND, GPU_P99_BOUND as P99_BOUND, GPU_TF as TF, error_stats, run_gpu_jobs

N = (4, 3, 5)  # voxels along x, y, z
H_VOX = 0.25


def voxel_mesh(seed=0):
    shape = grid_point_shape(N)
    g = np.stack(np.meshgrid(*[np.arange(n) * H_VOX for n in shape], indexing="ij"), -1).reshape(-1, 3)
    tets = hex_tets(N)  # 6 consecutive tets per voxel, voxels in C order
    vox = np.random.default_rng(seed).uniform(0.05, 0.95, N)
    cell = np.repeat(vox.ravel(), 6)
    return TetMesh(g, tets, cell_data={"c": cell}), vox


def analytic_x_view(vox, tf):
    """Premultiplied RGBA per (y, z) voxel column looking along +x (front = x = 0)."""
    rgba = tf.evaluate(vox)  # (..., 4) colour, density
    kappa, rho = rgba[..., :3], rgba[..., 3]
    a = -np.expm1(-rho * H_VOX)  # alpha of each voxel, front to back along axis 0
    T = np.cumprod(np.concatenate([np.ones((1,) + vox.shape[1:]), 1 - a[:-1]]), axis=0)
    col = (T[..., None] * kappa * a[..., None]).sum(0)
    return np.concatenate([col, (1 - np.prod(1 - a, 0))[..., None]], -1)  # (ny, nz, 4)


def test_cell_field_renders_exactly_constant_per_cell():
    mesh, vox = voxel_mesh()
    ny, nz = N[1], N[2]
    # orthographic along +x, up +z: one pixel per voxel column, near its centre (off the
    # diagonal that all 6 tets of a voxel share, where a ray would graze every tet)
    centre = mesh.bounds.mean(0) + np.array([0.0, 0.11, 0.07]) * H_VOX
    cam = Camera(direction=(1, 0, 0), target=centre, up=(0, 0, 1), orthographic=True,
                 ortho_scale=nz * H_VOX, width=ny, height=nz)
    tf = TF.scaled(6.0)
    img = render_exact(mesh, cam, tf, field="c")
    truth = analytic_x_view(vox, tf)  # indexed [y, z]
    # image row 0 is the top (largest z); column i goes along +right = forward x up = -y
    want = truth[::-1, ::-1].transpose(1, 0, 2)
    assert want[..., 3].min() > 0.3  # a real image
    assert np.abs(img - want).max() < 1e-6
    # the same field interpolated to the points is another picture (so the test can fail)
    smooth = render_exact(mesh, cam, tf, field="c", interpolate_cells=True)
    assert np.abs(smooth - want).max() > 0.02
    # and interpolating is exactly rendering the point interpolation as a point field
    as_points = TetMesh(mesh.points, mesh.tets, {"p": mesh.point_values("c")})
    assert np.array_equal(smooth, render_exact(as_points, cam, tf, field="p"))


def test_table_compositor_agrees_on_a_cell_field():
    mesh, vox = voxel_mesh(1)
    cam = Camera(eye=(2.6, -1.9, 2.2), target=mesh.bounds.mean(0), width=40, height=40)
    tf = TF.scaled(4.0)
    order = sort_view("nc", mesh, build_sort_graph(mesh, None), eye=cam.eye).order
    ref = render_exact(mesh, cam, tf, field="c")
    got = render_order(mesh, cam, tf, order, field="c", resolution=(128, 64))
    mean, p99, _ = error_stats(got, ref)
    assert ref[..., 3].max() > 0.3
    assert mean < MEAN_BOUND and p99 < P99_BOUND, (mean * 255, p99 * 255)


LIT = dict(ambient=0.5, diffuse=0.7, specular=0.4, exponent=8.0)


@pytest.fixture(scope="module")
def gpu_cells(tmp_path_factory):
    """A tet-by-tet random cell field on a convex grid, rendered by the GPU path."""
    shape = grid_point_shape((4, 4, 4))
    g = np.stack(np.meshgrid(*[np.linspace(-1, 1, n) for n in shape], indexing="ij"), -1).reshape(-1, 3)
    tets = hex_tets((4, 4, 4))
    cell = np.random.default_rng(3).uniform(0.0, 1.0, len(tets))
    mesh = TetMesh(g, tets, cell_data={"f": cell})
    cam = Camera(eye=(4.2, -3.1, 3.3), target=(0, 0, 0), width=64, height=64)
    order = sort_view("nc", mesh, build_sort_graph(mesh, None), eye=cam.eye).order
    t = preintegrate(TF, resolution=(128, 64), ref_length=default_ref_length(mesh.points, mesh.tets))
    table = dict(tex0=t.tex0, tex1=t.tex1, tex2=t.tex2, lo=t.lo, hi=t.hi, ref_length=t.ref_length)
    jobs = [dict(name=name, points=mesh.points, tets=mesh.tets, values=None, cell_values=cell, gradients=None,
                 table=table, camera=cam, order=order, light=light)
            for name, light in (("ambient", None), ("lit", LIT))]
    return mesh, cam, run_gpu_jobs(jobs, tmp_path_factory.mktemp("gpu_cells"))


@pytest.mark.parametrize("name", ["ambient", "lit"])
def test_gpu_cell_field_matches_cpu(gpu_cells, name):
    from tetra_convexify.core.optics.lighting import Light

    mesh, cam, img = gpu_cells
    light = None if name == "ambient" else Light(LIT["ambient"], LIT["diffuse"], LIT["specular"], LIT["exponent"])
    ref = render_exact(mesh, cam, TF, light=light, field="f", specular="model")
    assert ref[..., 3].max() > 0.3
    mean, p99, mx = error_stats(img[name], ref)
    assert mean < MEAN_BOUND and p99 < P99_BOUND, (mean * 255, p99 * 255, mx * 255)
    # the GPU did not draw the smooth (interpolated) field instead
    smooth = render_exact(mesh, cam, TF, light=light, field="f", interpolate_cells=True, specular="model")
    assert np.percentile(np.abs(img[name] - smooth), 99) > 4 * p99
