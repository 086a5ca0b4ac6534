"""Offscreen rendering: the viewport renderer drawn into a float GPUOffScreen, read back as a
(H, W, 4) float32 premultiplied linear RGBA image (row 0 at the top, as core.camera's pixel
contract)."""
from __future__ import annotations

import numpy as np

from .context import ensure_gpu_context
from .renderer import VolumeRenderer


def clip_planes(mesh, camera, margin: float = 1.05, model_matrix=None):
    """near/far (OpenGL eye-space distances) enclosing the mesh's bounding sphere.

    Perspective: from the eye, near kept positive (an eye inside the mesh loses what lies in
    front of the near plane). Orthographic: rays are whole lines, so the range is centred on
    the sphere whatever side of the image centre it lies on (near may be negative)."""
    lo, hi = mesh.bounds
    c, r = 0.5 * (lo + hi), 0.5 * np.linalg.norm(hi - lo)
    if model_matrix is not None:
        m = np.asarray(model_matrix, float)
        c = m[:3, :3] @ c + m[:3, 3]
        r *= np.linalg.svd(m[:3, :3], compute_uv=False)[0]
    r = r * margin + 1e-9
    view = np.asarray(camera.view_matrix(), float)
    z = -(view[:3, :3] @ c + view[:3, 3])[2]  # distance of the centre along the view axis
    if getattr(camera, "orthographic", False):
        return z - r, z + r
    return max(z - r, 1e-4 * r), z + r


def read_offscreen(off, width: int, height: int) -> np.ndarray:
    import gpu

    buf = off.texture_color.read()
    try:
        # A flat view of the pixels: the buffer protocol of a (h, w, 4) gpu Buffer reports
        # permuted strides, and to_list() takes seconds at 1080p (12 s here).
        buf.dimensions = int(width) * int(height) * 4
        img = np.array(buf, dtype=np.float32)
    except (AttributeError, TypeError, ValueError):
        img = np.array(buf.to_list(), dtype=np.float32)
    return img.reshape(height, width, 4)[::-1].copy()


def render_matrices(renderer: VolumeRenderer, view, proj, width: int, height: int, order,
                    group_spans=None, light=None, model_matrix=None, fmt: str = "RGBA32F",
                    max_layers=None, clip_depth=None) -> np.ndarray:
    """Draw with explicit 4x4 matrices into a fresh offscreen; returns the (H, W, 4) image.
    clip_depth: optional (H, W) view-axis depth of opaque surfaces (row 0 at the top, inf
    where none), at which every ray segment ends (VolumeRenderer.set_depth_clip)."""
    import gpu

    ensure_gpu_context()
    off = gpu.types.GPUOffScreen(int(width), int(height), format=fmt)
    try:
        with off.bind():
            fb = gpu.state.active_framebuffer_get()
            fb.clear(color=(0.0, 0.0, 0.0, 0.0), depth=1.0)
            gpu.state.viewport_set(0, 0, int(width), int(height))
            if clip_depth is not None:
                clip = np.asarray(clip_depth, np.float32)
                if clip.shape != (int(height), int(width)):
                    raise ValueError(f"clip_depth must be ({height}, {width}), got {clip.shape}")
                renderer.set_depth_clip(clip[::-1])
            renderer.draw(view, proj, order, group_spans, model_matrix=model_matrix, light=light,
                          max_layers=max_layers)
        return read_offscreen(off, int(width), int(height))
    finally:
        if clip_depth is not None:
            renderer.set_depth_clip(None)
        off.free()


def render_offscreen(mesh, camera, table, order, group_spans=None, light=None, field=None,
                     real_mask=None, renderer: VolumeRenderer | None = None, fmt: str = "RGBA32F",
                     model_matrix=None, max_layers=None, clip_depth=None, interpolate_cells: bool = False):
    """GPU image of ``mesh`` seen by ``camera`` (core.camera.Camera: perspective or
    orthographic) with pre-integration ``table`` (core.preintegrate.PreintegrationTable),
    tets drawn in ``order`` (back to front; indices >= mesh.n_tets are imaginary cells).
    light: core.optics.lighting.Light, or what its ``as_light`` takes (a preset name, ``Light.to_dict()``).

    clip_depth: optional (H, W) depth of opaque surfaces along the camera's view axis from
    its view-matrix origin (the eye; an orthographic camera's centre), row 0 at the top.

    Returns (H, W, 4) float32 premultiplied linear RGBA, row 0 at the top. Pass a
    ``renderer`` already holding this mesh and table to skip re-packing them."""
    ensure_gpu_context()
    if renderer is None:
        renderer = VolumeRenderer()
        renderer.set_mesh(mesh, field, real_mask=real_mask, interpolate_cells=interpolate_cells)
        renderer.set_tables(table)
    near, far = clip_planes(mesh, camera, model_matrix=model_matrix)
    view = np.asarray(camera.view_matrix(), float)
    proj = np.asarray(camera.projection_matrix(near, far), float)
    return render_matrices(renderer, view, proj, camera.width, camera.height, order, group_spans,
                           light=light, model_matrix=model_matrix, fmt=fmt, max_layers=max_layers,
                           clip_depth=clip_depth)
