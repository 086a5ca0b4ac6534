"""Transfer functions from and to files, standard colour maps, the Standard view transform.

Thin operators over core.optics.tf_files and core.optics.colormaps: they only move a
``Ramp`` in and out of the object's Blender colour ramp (RGB = scene-linear colour, alpha =
density relative to the object's Density)."""
from __future__ import annotations

import bpy
import numpy as np
from bpy.props import BoolProperty, EnumProperty, StringProperty
from bpy_extras.io_utils import ExportHelper, ImportHelper

from ..core.optics.colormaps import COLORMAPS, colormap_ramp
from ..core.optics.tf_files import Ramp, TFFileError, read_tf_file, write_tf_file
from .safety import reported
from .storage import NeedsActiveTetra, active_tetra
from .tf_ops import ensure_ramp_texture, set_ramp
from .volume_source import refresh_object

COLORMAP_ITEMS = [(k, v[0], v[1]) for k, v in COLORMAPS.items()]


def ramp_of(ob) -> Ramp:
    """The object's colour ramp as a core Ramp (its own elements, no resampling)."""
    s = ob.tetra
    tex = s.tf_texture
    if tex is None or not tex.use_color_ramp:
        raise ValueError(f"{ob.name} has no colour ramp yet: apply a preset or colour map first")
    els = tex.color_ramp.elements
    pos = np.array([e.position for e in els], float)
    rgba = np.array([tuple(e.color) for e in els], float)
    lo, hi = float(s.range_min), float(s.range_max)
    return Ramp(pos, rgba[:, :3], rgba[:, 3], (lo, hi if hi > lo else lo + 1.0), float(s.density),
                tex.name, 0.0, tex.color_ramp.interpolation == "CONSTANT")


class TETRA_OT_load_transfer_function(NeedsActiveTetra, bpy.types.Operator, ImportHelper):
    """Load a transfer function: this add-on's JSON (range, points of s, r, g, b, density) or a ParaView colour-map preset (.json with RGBPoints, optional opacity Points)"""

    bl_idname = "tetra.load_transfer_function"
    bl_label = "Load Transfer Function"
    bl_options = {"REGISTER", "UNDO"}

    filename_ext = ".json"
    filter_glob: StringProperty(default="*.json", options={"HIDDEN"})
    use_file_range: BoolProperty(name="Use the file's range", description="Set Min/Max to the scalar range stored in the file; off: stretch the map over the current Min/Max", default=True)

    @reported
    def execute(self, context):
        ob = active_tetra(context)
        try:
            r = read_tf_file(self.filepath)
        except TFFileError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        tex = ensure_ramp_texture(ob)
        set_ramp(tex, r.positions, r.colors, r.alpha, r.constant)
        s = ob.tetra
        if self.use_file_range:
            s.range_min, s.range_max = r.range
        if r.density is not None:
            s.density = r.density
        refresh_object(ob)
        note = f" (thinned to {len(r.positions)} ramp points, within {r.fit_error:.1f}/255)" if r.fit_error > 0 else ""
        self.report({"INFO"}, f"Loaded {r.name or 'transfer function'}{note}")
        return {"FINISHED"}


class TETRA_OT_save_transfer_function(NeedsActiveTetra, bpy.types.Operator, ExportHelper):
    """Save the colour ramp, range and density as a transfer-function JSON file (the command line's --tf format)"""

    bl_idname = "tetra.save_transfer_function"
    bl_label = "Save Transfer Function"

    filename_ext = ".json"
    filter_glob: StringProperty(default="*.json", options={"HIDDEN"})

    @reported
    def execute(self, context):
        ob = active_tetra(context)
        try:
            r = ramp_of(ob)
        except ValueError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        path = write_tf_file(bpy.path.abspath(self.filepath), r, float(ob.tetra.density))
        self.report({"INFO"}, f"Wrote {path}")
        return {"FINISHED"}


class TETRA_OT_apply_colormap(NeedsActiveTetra, bpy.types.Operator):
    """Replace the ramp's colours by a standard colour map (published values, converted to scene-linear once)"""

    bl_idname = "tetra.apply_colormap"
    bl_label = "Apply Colour Map"
    bl_options = {"REGISTER", "UNDO"}

    colormap: EnumProperty(name="Colour map", items=COLORMAP_ITEMS, default="viridis")
    opacity: EnumProperty(name="Opacity", description="Density (alpha) of the new ramp",
                          items=[("ramp", "Rising", "Density rises linearly from 0 to the Density over the range"),
                                 ("keep", "Keep", "Keep the current ramp's alpha"),
                                 ("constant", "Constant", "The same density everywhere")],
                          default="ramp")

    @reported
    def execute(self, context):
        ob = active_tetra(context)
        tex = ensure_ramp_texture(ob)
        pos, lin, err = colormap_ramp(self.colormap)
        if self.opacity == "keep":
            alpha = np.array([tex.color_ramp.evaluate(float(p))[3] for p in pos])  # <= 32 samples
        elif self.opacity == "constant":
            alpha = np.ones(len(pos))
        else:
            alpha = np.asarray(pos, float)
        set_ramp(tex, pos, lin, alpha)
        refresh_object(ob)
        self.report({"INFO"}, f"{COLORMAPS[self.colormap][0]}: {len(pos)} ramp points, within {err:.1f}/255 of the published map")
        return {"FINISHED"}


class TETRA_OT_use_standard_view(bpy.types.Operator):
    """Set the scene's view transform to Standard (no look, exposure 0, gamma 1), so that rendered colours are the colour map's values"""

    bl_idname = "tetra.use_standard_view"
    bl_label = "Use Standard View Transform"
    bl_options = {"REGISTER", "UNDO"}

    @reported
    def execute(self, context):
        v = context.scene.view_settings
        v.view_transform = "Standard"
        v.look = "None"
        v.exposure, v.gamma = 0.0, 1.0
        v.use_curve_mapping = False
        return {"FINISHED"}


def standard_view(scene) -> bool:
    v = scene.view_settings
    return v.view_transform == "Standard" and v.look == "None" and v.exposure == 0.0 and v.gamma == 1.0 \
        and not v.use_curve_mapping


CLASSES = (TETRA_OT_load_transfer_function, TETRA_OT_save_transfer_function, TETRA_OT_apply_colormap,
           TETRA_OT_use_standard_view)

register, unregister = bpy.utils.register_classes_factory(CLASSES)
