"""Transfer-function operators: presets into an editable colour ramp, fit range to data."""
from __future__ import annotations

import bpy
import numpy as np

from ..core.optics.colormaps import RAMP_LIMIT
from ..core.optics.transfer import PRESETS
from .storage import NeedsActiveTetra, active_tetra
from .safety import reported
from .volume_source import refresh_object

def ensure_ramp_texture(ob) -> bpy.types.Texture:
    s = ob.tetra
    tex = s.tf_texture
    if tex is None:
        tex = bpy.data.textures.new(f"{ob.name} transfer function", type="BLEND")
        tex.use_color_ramp = True
        tex.use_fake_user = False
        s.tf_texture = tex
    tex.use_color_ramp = True
    return tex


def set_ramp(tex, positions, colors, alpha, constant: bool = False) -> None:
    """Replace the texture's colour ramp elements (at most 32)."""
    n = len(positions)
    if n > RAMP_LIMIT:
        raise ValueError(f"a colour ramp holds at most {RAMP_LIMIT} elements, got {n}")
    ramp = tex.color_ramp
    ramp.color_mode = "RGB"
    ramp.interpolation = "CONSTANT" if constant else "LINEAR"
    els = ramp.elements
    while len(els) > 1:
        els.remove(els[-1])
    els[0].position = float(positions[0])
    els[0].color = (*map(float, colors[0]), float(alpha[0]))
    for p, c, a in zip(positions[1:], colors[1:], alpha[1:]):
        e = els.new(float(p))
        e.color = (*map(float, c), float(a))


def set_ramp_from_preset(tex, name: str) -> float:
    """Write a preset into the ramp (alpha = density relative to the preset's peak);
    returns the peak so that the caller can keep densities as the preset meant them."""
    pts = np.array(PRESETS[name], dtype=float)
    peak = float(pts[:, 4].max()) or 1.0
    set_ramp(tex, pts[:, 0], pts[:, 1:4], pts[:, 4] / peak)
    return peak


class TETRA_OT_apply_preset(NeedsActiveTetra, bpy.types.Operator):
    """Replace the colour ramp by the chosen transfer-function preset"""

    bl_idname = "tetra.apply_preset"
    bl_label = "Apply Preset"
    bl_options = {"REGISTER", "UNDO"}

    @reported
    def execute(self, context):
        ob = active_tetra(context)
        set_ramp_from_preset(ensure_ramp_texture(ob), ob.tetra.tf_preset)
        refresh_object(ob)
        return {"FINISHED"}


class TETRA_OT_fit_range(bpy.types.Operator):
    """Set the transfer function's scalar range to the field's minimum and maximum"""

    bl_idname = "tetra.fit_range"
    bl_label = "Fit to Data"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        ob = active_tetra(context)
        return ob is not None and ob.tetra.field != "NONE"

    @reported
    def execute(self, context):
        ob = active_tetra(context)
        from .volume_source import display_mesh

        mesh = display_mesh(ob)  # a series: the step shown (Fit to Series takes every step)
        if ob.tetra.field not in mesh.field_names:
            self.report({"ERROR"}, f"{ob.name} has no field {ob.tetra.field!r}")
            return {"CANCELLED"}
        lo, hi = mesh.field_range(ob.tetra.field)
        ob.tetra.range_min, ob.tetra.range_max = lo, (hi if hi > lo else lo + 1.0)
        self.report({"INFO"}, f"Range {lo:g} .. {hi:g}")
        return {"FINISHED"}


CLASSES = (TETRA_OT_apply_preset, TETRA_OT_fit_range)

register, unregister = bpy.utils.register_classes_factory(CLASSES)
