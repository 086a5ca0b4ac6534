"""Segments ended at an opaque surface (core.cpu_render.depth_clip) and the camera's
depth-to-ray-distance conversion, against closed forms: a constant medium's opacity is
1 - exp(-rho L) with L the ray's length inside the box before the surface."""
import numpy as np

from tetra_convexify.core.camera import Camera
from tetra_convexify.core.cpu_render.reference_render import render_exact
from tetra_convexify.core.mesh.tetmesh import TetMesh
from tetra_convexify.core.optics.transfer import TransferFunction
from tetra_convexify.sample_scenes.gen_blocks import make_voxel_mesh


def box():
    m = make_voxel_mesh(np.ones((4, 3, 2), bool))  # [0, 4] x [0, 3] x [0, 2]
    return TetMesh(m.points, m.tets, {"f": 0.3 + 0.0 * m.points[:, 0]})


def test_constant_medium_clipped_at_a_plane():
    rho = 0.7
    tf = TransferFunction([[0, 0.2, 0.5, 0.9, rho], [1, 0.2, 0.5, 0.9, rho]])
    # pixel rays off the voxels' planes (a ray lying in an interior face plane is degenerate)
    cam = Camera(eye=(2.0, -5.0, 1.0), target=(2.03, 0.0, 1.017), up=(0, 0, 1), orthographic=True,
                 direction=(0, 1, 0), ortho_scale=1.37, width=23, height=17)
    W, H = cam.width, cam.height
    # view-axis depth from the view origin (an orthographic camera's centre, on y = 0): the
    # surface is the plane y = depth, varying per column
    depth = np.tile(np.linspace(-1.0, 4.0, W), (H, 1))
    img = render_exact(box(), cam, tf, light=None, field="f", clip_distance=cam.ray_distance(depth))
    L = np.clip(depth, 0.0, 3.0)
    assert np.allclose(img[..., 3], 1 - np.exp(-rho * L), atol=1e-5)
    seen = img[..., 3] > 0.01
    assert seen.mean() > 0.5 and np.allclose(img[..., 0][seen] / img[..., 3][seen], 0.2, atol=1e-4)


def test_perspective_ray_distance():
    cam = Camera(eye=(1.0, -4.0, 2.0), target=(2.0, 1.0, 0.5), fov_deg=40, width=20, height=14, shift=(0.05, -0.1))
    o, d = cam.rays()
    t = np.random.default_rng(0).uniform(1, 9, len(d))
    z = ((o + t[:, None] * d - cam.eye) @ cam.forward).reshape(cam.height, cam.width)
    assert np.allclose(cam.ray_distance(z).reshape(-1), t, rtol=1e-12)
    # projecting the points gives back their pixels (shift included)
    ij, _ = cam.project(o + t[:, None] * d)
    jj, ii = np.divmod(np.arange(len(t)), cam.width)
    assert np.allclose(ij, np.column_stack([ii, jj]), atol=1e-9)


def test_clip_cuts_a_tet_in_the_middle():
    """Varying field: no surface (inf) changes nothing, a surface at the eye hides all, and a
    cut inside the mesh keeps a part of each ray's optical depth."""
    m = make_voxel_mesh(np.ones((2, 2, 2), bool))
    f = 0.2 + 0.3 * m.points[:, 0] + 0.1 * m.points[:, 2] ** 2
    mesh = TetMesh(m.points, m.tets, {"f": f / f.max()})
    tf = TransferFunction.preset("rainbow", 0, 1, density=1.5)
    cam = Camera(eye=(0.9, -4.0, 1.1), target=(1.0, 1.0, 1.0), fov_deg=30, width=12, height=10)
    full = render_exact(mesh, cam, tf, field="f")
    inf = np.full((10, 12), np.inf)
    assert np.allclose(render_exact(mesh, cam, tf, field="f", clip_distance=inf), full, atol=1e-7)
    zero = np.zeros((10, 12))
    assert np.abs(render_exact(mesh, cam, tf, field="f", clip_distance=zero)).max() == 0
    # clipping at t, then the rest from t on, composites to the whole ray (front over back)
    tcut = 4.0 + 0.5 * np.sin(np.arange(120)).reshape(10, 12)
    front = render_exact(mesh, cam, tf, field="f", clip_distance=tcut)
    # the optical depth in front of the cut is part of the whole ray's
    tau_full = -np.log1p(-full[..., 3])
    tau_front = -np.log1p(-front[..., 3])
    assert np.all(tau_front <= tau_full + 1e-9)
    assert np.any(tau_front < tau_full - 1e-3) and np.any(tau_front > 1e-3)
