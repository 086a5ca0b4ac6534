"""The viewport's volume ends at the scene's opaque geometry (the depth already in the
framebuffer), the same segment clip as final renders: checked against the exact CPU
reference with the quad's distance computed analytically (tests/gpu_scripts/viewport_clip.py
runs the GPU side in a fresh bpy process; skipped without a GPU context)."""
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from helpers import block_mesh, quad_distance
from tetra_convexify.core.camera import Camera
from tetra_convexify.core.cpu_render.reference_render import render_exact
from tetra_convexify.core.optics.preintegrate import default_ref_length, preintegrate
from tetra_convexify.core.optics.transfer import TransferFunction
from tetra_convexify.core.visibility.sort import sort_view
from tetra_convexify.core.visibility.sortgraph import build_sort_graph
from tetra_convexify.gpu_draw.offscreen import clip_planes

SCRIPT = Path(__file__).resolve().parent / "gpu_scripts" / "viewport_clip.py"


def test_viewport_volume_ends_at_opaque_depth(tmp_path):
    from tetra_convexify.gpu_draw.handler import window_depth_to_distance

    mesh = block_mesh()
    W, H = 64, 48
    cam = Camera(eye=(4.0, -3.0, 2.5), target=(1.0, 0.75, 0.5), fov_deg=35, width=W, height=H)
    quad = dict(centre=[1.0, 0.8, 0.5], u=[1.3, -0.2, 0.1], v=[0.1, 0.3, 0.8])
    c, u, v = (np.array(quad[k]) for k in ("centre", "u", "v"))
    corners = np.array([c - u - v, c + u - v, c + u + v, c - u + v])
    tf = TransferFunction.preset("rainbow", 0, 1, density=2.5)
    near, far = clip_planes(mesh, cam, margin=2.0)
    proj = cam.projection_matrix(near, far)
    # the handler's depth conversion against points of known distance
    pts = corners @ cam.view_matrix()[:3, :3].T + cam.view_matrix()[:3, 3]
    clipc = np.c_[pts, np.ones(4)] @ proj.T
    wd = 0.5 * clipc[:, 2] / clipc[:, 3] + 0.5
    assert np.allclose(window_depth_to_distance(wd, proj), -pts[:, 2], rtol=1e-9)
    res = sort_view("nc", mesh, build_sort_graph(mesh, None), eye=cam.eye)
    table = preintegrate(tf, resolution=(128, 64), ref_length=default_ref_length(mesh.points, mesh.tets))
    inp = tmp_path / "in.pkl"
    pickle.dump(dict(points=mesh.points, tets=mesh.tets, values=mesh.point_data["f"], width=W, height=H,
                     view=cam.view_matrix(), proj=proj, order=res.order, quad=corners,
                     table={k: getattr(table, k) for k in ("tex0", "tex1", "tex2", "lo", "hi", "ref_length")}),
                open(inp, "wb"))
    r = subprocess.run([sys.executable, str(SCRIPT), str(inp), str(tmp_path / "out.npz")],
                       capture_output=True, text=True, timeout=600)
    if r.returncode == 3:
        pytest.skip(r.stdout.strip())
    assert r.returncode == 0, r.stderr[-3000:]
    out = np.load(tmp_path / "out.npz")
    assert int(out["drawn"]) == 1
    img = out["image"]
    dist = quad_distance(cam, quad)
    on = np.isfinite(dist)
    assert 0.2 < on.mean() < 0.8
    ref = render_exact(mesh, cam, tf, field="f", clip_distance=dist)
    full = render_exact(mesh, cam, tf, field="f")
    pad = np.pad(on, 1, mode="edge")
    edge = np.zeros_like(on)
    for dj in (0, 1, 2):
        for di in (0, 1, 2):
            edge |= pad[dj:dj + H, di:di + W] != on
    keep = ~edge
    err = np.abs(img[..., :3] - ref[..., :3])[keep]
    assert np.percentile(err, 99) <= 4 / 255 and err.max() < 8 / 255
    inside = keep & on & (ref[..., 3] > 0.01)
    assert inside.sum() > 30
    assert np.median(np.abs(full[inside][:, :3] - ref[inside][:, :3]).max(axis=1)) > 10 / 255
