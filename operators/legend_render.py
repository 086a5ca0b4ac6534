"""Colour legend settings (``Object.tetra_legend``), the viewport overlay, and the legend
composited into final renders (operators/final_render.py calls ``composite_legend``)."""
from __future__ import annotations

import bpy
import numpy as np
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, StringProperty

from . import storage


def _redraw(self, context):
    for win in (context.window_manager.windows if context and context.window_manager else []):
        for area in win.screen.areas:
            if area.type == "VIEW_3D":
                area.tag_redraw()


class TetraLegendSettings(bpy.types.PropertyGroup):
    show_viewport: BoolProperty(name="In Viewport", description="Draw the colour legend over the 3D viewport", default=True, update=_redraw)
    show_render: BoolProperty(name="In Renders", description="Composite the colour legend into final renders and animations", default=True)
    title: StringProperty(name="Title", description="Legend title (empty: the field's name)", default="", update=_redraw)
    units: StringProperty(name="Units", description="Units shown after the title, e.g. K or m/s", default="", update=_redraw)
    position: EnumProperty(name="Position", items=[("RIGHT", "Right", ""), ("LEFT", "Left", ""), ("TOP", "Top", ""), ("BOTTOM", "Bottom", "")], default="RIGHT", update=_redraw)
    orientation: EnumProperty(name="Orientation", items=[("VERTICAL", "Vertical", ""), ("HORIZONTAL", "Horizontal", "")], default="VERTICAL", update=_redraw)
    length: FloatProperty(name="Length", description="Bar length as a fraction of the image side", default=0.6, min=0.1, max=1.0, update=_redraw)
    thickness: FloatProperty(name="Thickness", description="Bar thickness as a fraction of the image's shorter side", default=0.035, min=0.005, max=0.2, update=_redraw)
    ticks: IntProperty(name="Ticks", description="About this many round tick values", default=5, min=2, max=20, update=_redraw)
    number_format: EnumProperty(name="Format", items=[("auto", "Automatic", "As many decimals as the tick step needs"), ("fixed", "Fixed", "Fixed decimals"), ("scientific", "Scientific", "Mantissa and exponent")], default="auto", update=_redraw)
    digits: IntProperty(name="Digits", description="Decimals (fixed) or significant digits (scientific)", default=2, min=0, max=8, update=_redraw)
    slab: FloatProperty(name="Opacity thickness", description="The bar shows the opacity of a slab this thick (world units) at each value; 0: a tenth of the mesh's diagonal", default=0.0, min=0.0, update=_redraw)


def legend_inputs(ob, width: int, height: int):
    """(layout, bar pixels) of an object's legend for a width x height image."""
    from ..core.optics.legend import bar_pixels, layout_legend
    from .tf_ops import object_transfer_function
    from .volume_source import object_field

    L = ob.tetra_legend
    s = ob.tetra
    mesh = storage.load_mesh(ob.data)
    tf = object_transfer_function(ob)
    lo, hi = tf.range
    title = L.title or (object_field(ob, mesh) or "")
    lay = layout_legend(width, height, lo, hi, title, L.units, L.position, L.orientation == "VERTICAL",
                        L.length, L.thickness, L.ticks, L.number_format, L.digits)
    slab = float(L.slab)
    if slab <= 0:
        lo_b, hi_b = mesh.bounds
        scale = float(np.cbrt(abs(np.linalg.det(np.array(ob.matrix_world)[:3, :3]))) or 1.0)
        slab = 0.1 * float(np.linalg.norm(hi_b - lo_b)) * scale
    return lay, bar_pixels(tf, lay, slab)


def composite_legend(scene, objects, rgba):
    """The legends of ``objects`` (those with In Renders on) over ``rgba`` (H, W, 4, row 0 at
    the top). Text needs a GPU context; without one only the bar is drawn."""
    obs = [o for o in objects if o.tetra_legend.show_render]
    if not obs:
        return rgba
    H, W = rgba.shape[:2]
    from ..gpu_draw.context import GPUUnavailable
    from ..gpu_draw.legend import bar_only_image, render_legend_image
    from .gpu_pass import run_with_gpu

    out = rgba
    for ob in obs:
        lay, bar = legend_inputs(ob, W, H)
        try:
            leg = run_with_gpu(lambda: render_legend_image(lay, bar, W, H))
        except GPUUnavailable as e:
            print(f"[tetra_convexify] legend without labels (no GPU context: {e})")
            leg = bar_only_image(lay, bar, W, H)
        out = leg + (1.0 - leg[..., 3:4]) * out
    return out


_HANDLE = None


def _draw_overlay():
    """POST_PIXEL: the legend of the active tetra object whose volume is shown."""
    try:
        ctx = bpy.context
        ob = storage.active_tetra(ctx)
        region = ctx.region
        if ob is None or region is None or not ob.tetra.show_volume or not ob.tetra_legend.show_viewport:
            return
        from ..gpu_draw.legend import draw_legend

        lay, bar = legend_inputs(ob, region.width, region.height)
        draw_legend(lay, bar)
    except Exception as e:  # never raise into the draw loop
        print(f"[tetra_convexify] legend overlay: {type(e).__name__}: {e}")


def register():
    global _HANDLE
    bpy.utils.register_class(TetraLegendSettings)
    bpy.types.Object.tetra_legend = bpy.props.PointerProperty(type=TetraLegendSettings)
    if _HANDLE is None:
        _HANDLE = bpy.types.SpaceView3D.draw_handler_add(_draw_overlay, (), "WINDOW", "POST_PIXEL")


def unregister():
    global _HANDLE
    if _HANDLE is not None:
        bpy.types.SpaceView3D.draw_handler_remove(_HANDLE, "WINDOW")
        _HANDLE = None
    del bpy.types.Object.tetra_legend
    bpy.utils.unregister_class(TetraLegendSettings)
