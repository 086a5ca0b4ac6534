"""Per-object settings of a tetrahedral object (the Tetra sidebar edits these)."""
from __future__ import annotations

import bpy
from bpy.props import (BoolProperty, EnumProperty, FloatProperty, FloatVectorProperty,
                       IntProperty, PointerProperty, StringProperty)

from . import storage

_field_items_keepalive = []  # Blender needs dynamic enum strings kept referenced


def _field_items(self, context):
    me = self.id_data.data if self.id_data else None
    mesh = storage.load_mesh(me) if me is not None else None
    names = mesh.field_names if mesh is not None else []
    items = [(n, n, f"Colour and opacity follow the {'cell' if n in mesh.cell_data else 'point'} field {n!r}") for n in names]
    if not items:
        items = [("NONE", "(no field)", "This mesh has no point scalar field")]
    _field_items_keepalive[:] = items
    return items


def _show_volume_update(self, context):
    """The volume is drawn with a depth test: show the object as its bounds meanwhile, so
    that the boundary surface does not hide the volume, and restore the display after."""
    ob = self.id_data
    if self.show_volume:
        if ob.display_type != "BOUNDS":
            ob["tetra_display_type"] = ob.display_type
            ob.display_type = "BOUNDS"
    else:
        ob.display_type = ob.get("tetra_display_type", "TEXTURED")
    _tag_redraw(self, context)


def _tag_redraw(self, context):
    from .volume_source import refresh_object

    refresh_object(self.id_data)


def _explode_update(self, context):
    from .cells_op import apply_explode

    apply_explode(self.id_data)


TF_PRESETS = [
    ("rainbow", "Rainbow", "Blue to red through green; opacity rises with the value"),
    ("cool-warm", "Cool to warm", "Diverging blue-white-red map, for signed or centred data"),
    ("fire", "Fire", "Black-red-yellow-white, dense at high values (temperatures)"),
    ("grey", "Grey", "Linear grey ramp, for inspection"),
    ("isosurface", "Isosurface", "A thin opaque shell at the middle of the range"),
]


class TetraSettings(bpy.types.PropertyGroup):
    is_tetra: BoolProperty(name="Tetrahedral", description="This object holds a tetrahedral mesh", default=False)
    field: EnumProperty(name="Field", description="Point scalar field that the volume shows", items=_field_items, update=_tag_redraw)
    interpolate_cells: BoolProperty(name="Interpolate cells", description="Show a cell field interpolated to the points (smooth) instead of constant in each tet", default=False, update=_tag_redraw)
    # convexification
    exterior: EnumProperty(
        name="Exterior", description="Space filled with imaginary cells so that the mesh becomes convex",
        items=[("hull", "Convex hull", "Fill up to the convex hull (fewest, smallest cells)"),
               ("bbox", "Bounding box", "Fill up to the bounding box (simple; best for box-like domains)")],
        default="hull")
    candidates: IntProperty(name="Candidates", description="Random cutting planes tried per cut (k); more gives fewer imaginary cells but takes longer", default=20, min=1, max=200)
    max_elongation: FloatProperty(name="Split long cells", description="Also cut imaginary cells longer than this many times their width, which avoids spurious cyclic groups through long cells (tunnels); 0: off, the paper's method", default=0.0, min=0.0, soft_max=10.0)
    max_contacts: IntProperty(name="Split busy cells", description="Also cut imaginary cells touching more than this many boundary triangles: a few more cells, smaller cyclic groups and a faster exact sort on large real meshes; 0: off, the paper's method", default=0, min=0, soft_max=256)
    seed: IntProperty(name="Seed", description="Random seed of the candidate choice; the same seed gives the same cells", default=0, min=0)
    restarts: IntProperty(name="Tries", description="Cut each connected region of the exterior this many times, each with its own random stream, and keep the try with the fewest cells: a few percent fewer cells (more where the exterior falls into many regions, such as channels) for that many times the cutting time", default=1, min=1, soft_max=5, max=20)
    # imaginary cells display
    explode: FloatProperty(name="Explode", description="Push imaginary cells apart from the mesh centre to see them separately", default=0.0, min=0.0, soft_max=2.0, update=_explode_update)
    # volume display
    show_volume: BoolProperty(name="Volume", description="Draw this object as a volume in the 3D viewport (the surface is shown as bounds meanwhile)", default=False, update=_show_volume_update)
    sort_method: EnumProperty(
        name="Sort", description="Visibility order used to composite the cells",
        items=[("convex", "Exact (convexified MPVO)", "Exact back-to-front order with imaginary cells; needs Convexify"),
               ("nc", "MPVO-NC", "Williams' MPVO for non-convex meshes without imaginary cells: fast, wrong on concave meshes"),
               ("centroid", "Centroid depth", "Sort by cell centre distance, as VTK and ParaView do: approximate")],
        default="convex", update=_tag_redraw)
    tf_preset: EnumProperty(name="Preset", description="Transfer function preset applied by Apply Preset", items=TF_PRESETS, default="rainbow")
    tf_texture: PointerProperty(name="Colour ramp", description="Texture whose colour ramp gives colour (RGB) and density (alpha) over the scalar range", type=bpy.types.Texture)
    range_min: FloatProperty(name="Min", description="Scalar value at the left end of the colour ramp", default=0.0, update=_tag_redraw)
    range_max: FloatProperty(name="Max", description="Scalar value at the right end of the colour ramp", default=1.0, update=_tag_redraw)
    density: FloatProperty(name="Density", description="Optical density per world unit where the ramp's alpha is 1", default=1.0, min=0.0, soft_max=50.0, update=_tag_redraw)
    # lighting
    ambient: FloatProperty(name="Ambient", description="Weight of the unlit (emissive) colour", default=1.0, min=0.0, soft_max=2.0, update=_tag_redraw)
    diffuse: FloatProperty(name="Diffuse", description="Weight of diffuse lighting by the scalar gradient", default=0.0, min=0.0, soft_max=2.0, update=_tag_redraw)
    specular: FloatProperty(name="Strength s", description="Strength s of the specular highlight", default=0.0, min=0.0, soft_max=2.0, update=_tag_redraw)
    spec_weight_auto: BoolProperty(name="Pre-integrated w", description="Take the specular weight w of each ray segment from the pre-integration table (where its opacity accumulates), as the paper does; off: use the fixed w below", default=True, update=_tag_redraw)
    spec_weight: FloatProperty(name="Weight w", description="Fixed specular gradient weight: G_spec = w G_front + (1 - w) G_back", default=0.5, min=0.0, max=1.0, update=_tag_redraw)
    spec_exponent: FloatProperty(name="Exponent p", description="Specular exponent p (higher: smaller highlight)", default=20.0, min=1.0, soft_max=200.0, update=_tag_redraw)
    light_mode: EnumProperty(name="Light", description="Where the light comes from",
                             items=[("headlight", "Headlight", "Light from the viewer"), ("fixed", "Fixed", "Light from a fixed direction in object space")],
                             default="headlight", update=_tag_redraw)
    light_direction: FloatVectorProperty(name="Direction", description="Direction towards the fixed light, in object space", default=(0.3, -0.5, 0.8), size=3, subtype="DIRECTION", update=_tag_redraw)
    table_resolution: IntProperty(name="Table", description="Pre-integration table resolution in front and back scalar (the length axis uses half)", default=128, min=16, max=512, update=_tag_redraw)
    ref_length: FloatProperty(name="Reference length", description="Length unit l of the pre-integration table's l' = 1 - 2^-l axis (0: automatic from the mesh size)", default=0.0, min=0.0, update=_tag_redraw)
    # render to image
    render_path: StringProperty(name="Output", description="Image file written by Render Volume to Image (.png 8-bit sRGB or .exr float)", default="//volume.png", subtype="FILE_PATH")
    render_width: IntProperty(name="Width", description="Image width in pixels", default=512, min=8, max=8192)
    render_height: IntProperty(name="Height", description="Image height in pixels", default=512, min=8, max=8192)


CLASSES = (TetraSettings,)


def register():
    for c in CLASSES:
        bpy.utils.register_class(c)
    bpy.types.Object.tetra = PointerProperty(type=TetraSettings)


def unregister():
    del bpy.types.Object.tetra
    for c in reversed(CLASSES):
        bpy.utils.unregister_class(c)
