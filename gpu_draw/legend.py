"""Drawing a colour legend (core.optics.legend layout) with the gpu module and blf: into the
bound framebuffer in pixel coordinates (the viewport's POST_PIXEL overlay), or into an
offscreen image composited into final renders. One drawing function serves both."""
from __future__ import annotations

import numpy as np

TEXT_COLOR = (1.0, 1.0, 1.0, 1.0)


def _pixel_projection(width: int, height: int):
    from mathutils import Matrix

    return Matrix(((2.0 / width, 0, 0, -1.0), (0, 2.0 / height, 0, -1.0), (0, 0, -1.0, 0), (0, 0, 0, 1.0)))


def draw_legend(layout, bar_rgba: np.ndarray, text_color=TEXT_COLOR) -> None:
    """Draw the bar image (h, w, 4 premultiplied, row 0 at the bottom), its ticks and its
    labels at ``layout`` into the bound framebuffer, whose matrices map pixels."""
    import blf
    import gpu
    from gpu_extras.batch import batch_for_shader

    x0, y0, x1, y1 = layout.bar
    h, w = bar_rgba.shape[:2]
    buf = gpu.types.Buffer("FLOAT", w * h * 4, np.ascontiguousarray(bar_rgba, np.float32).reshape(-1))
    tex = gpu.types.GPUTexture((w, h), format="RGBA32F", data=buf)
    saved = gpu.state.blend_get()
    try:
        gpu.state.blend_set("ALPHA_PREMULT")
        sh = gpu.shader.from_builtin("IMAGE")
        quad = batch_for_shader(sh, "TRI_FAN", {"pos": ((x0, y0), (x1, y0), (x1, y1), (x0, y1)),
                                                "texCoord": ((0, 0), (1, 0), (1, 1), (0, 1))})
        sh.bind()
        sh.uniform_sampler("image", tex)
        quad.draw(sh)
        gpu.state.blend_set("ALPHA")
        lines = []
        tick = max(3, layout.font_px // 3)
        for p in layout.tick_pos:
            if layout.vertical:
                lines += [(x1, p), (x1 + tick, p)]
            else:
                lines += [(p, y0), (p, y0 - tick)]
        if lines:
            us = gpu.shader.from_builtin("UNIFORM_COLOR")
            b = batch_for_shader(us, "LINES", {"pos": lines})
            us.bind()
            us.uniform_float("color", text_color)
            b.draw(us)
        font = 0
        blf.size(font, layout.font_px)
        blf.color(font, *text_color)
        blf.enable(font, blf.SHADOW)
        blf.shadow(font, 3, 0.0, 0.0, 0.0, 0.9)
        blf.shadow_offset(font, 1, -1)
        for x, y, s, align in layout.text:
            tw = blf.dimensions(font, s)[0]
            dx = {"left": 0.0, "right": -tw, "center": -tw / 2}[align]
            blf.position(font, x + dx, y, 0)
            blf.draw(font, s)
        blf.disable(font, blf.SHADOW)
    finally:
        gpu.state.blend_set(saved)


def render_legend_image(layout, bar_rgba: np.ndarray, width: int, height: int, text_color=TEXT_COLOR) -> np.ndarray:
    """(H, W, 4) premultiplied linear RGBA of the legend alone, row 0 at the top (needs an
    active GPU context)."""
    import gpu

    from .offscreen import read_offscreen

    off = gpu.types.GPUOffScreen(int(width), int(height), format="RGBA32F")
    try:
        with off.bind():
            fb = gpu.state.active_framebuffer_get()
            fb.clear(color=(0.0, 0.0, 0.0, 0.0))
            gpu.state.viewport_set(0, 0, int(width), int(height))
            with gpu.matrix.push_pop():
                gpu.matrix.load_identity()
                with gpu.matrix.push_pop_projection():
                    gpu.matrix.load_projection_matrix(_pixel_projection(width, height))
                    draw_legend(layout, bar_rgba, text_color)
        return read_offscreen(off, int(width), int(height))
    finally:
        off.free()


def bar_only_image(layout, bar_rgba: np.ndarray, width: int, height: int) -> np.ndarray:
    """The bar without text (no GPU needed): (H, W, 4), row 0 at the top."""
    img = np.zeros((int(height), int(width), 4), np.float32)
    x0, y0, x1, y1 = (int(v) for v in layout.bar)
    img[y0:y1, x0:x1] = bar_rgba[: y1 - y0, : x1 - x0]
    return img[::-1].copy()


def legend_over(rgba: np.ndarray, tf, title: str = "", units: str = "", slab: float = 1.0, **layout_kw) -> np.ndarray:
    """``rgba`` (H, W, 4, row 0 at the top) with a legend of ``tf`` (TransferFunction with its
    density) on top; labels need a GPU context (made here if possible), else the bar only."""
    from ..core.optics.legend import bar_pixels, layout_legend
    from .context import GPUUnavailable, ensure_gpu_context

    H, W = rgba.shape[:2]
    lo, hi = tf.range
    lay = layout_legend(W, H, lo, hi, title, units, **layout_kw)
    bar = bar_pixels(tf, lay, slab)
    try:
        ensure_gpu_context()
        leg = render_legend_image(lay, bar, W, H)
    except (GPUUnavailable, ImportError, SystemError) as e:
        print(f"legend without labels: no GPU drawing ({e})")
        leg = bar_only_image(lay, bar, W, H)
    return leg + (1.0 - leg[..., 3:4]) * np.asarray(rgba, np.float32)
