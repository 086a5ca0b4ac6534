"""Time series in Blender, the user side: the frame-change handler, import, settings,
operators and panel. What a series object holds and which step it shows is
operators/series_state.py.
"""
from __future__ import annotations

import json
from pathlib import Path

import bpy
from bpy.app.handlers import persistent
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty

from ..core.mesh.readers import SUPPORTED_EXTENSIONS
from ..core.mesh.series import Series
from .safety import reported
from .series_state import (BASE_KEY, GEO_PREFIX, META_KEY, STEP_PREFIX, _abs, _current, _errors, _meta, _open, _rel,
                           apply_frame, is_series, series_range)
from .tetra_object import create_object
from .volume_source import refresh_object


@persistent
def _on_frame_change(scene, depsgraph=None):
    for ob in scene.objects:
        if is_series(ob):
            try:
                if apply_frame(ob, scene):
                    refresh_object(ob)
            except Exception as e:  # a missing file must not break playback or a render
                _errors[ob.data.name] = str(e)
                print(f"Tetra: {ob.name}: cannot show the series step: {e}")


@persistent
def _on_load_pre(*_):
    _open.clear()
    _current.clear()
    _errors.clear()


@persistent
def _on_save_pre(filepath="", *_):
    """Relative series: re-express the step paths relative to the file being written."""
    if not filepath:
        return
    for me in bpy.data.meshes:
        if META_KEY not in me:
            continue
        meta = _meta(me)
        if meta.get("storage") != "relative":
            continue
        for e in meta["steps"]:
            e["file"] = _rel(_abs(e["file"]), filepath)
        me[META_KEY] = json.dumps(meta)


# ---- import ------------------------------------------------------------------------------

def series_object(op, context, path: str, s: Series, blobs, field: str | None = None):
    """The object of a series whose steps were all read (core/mesh/series_load.py):
    ``blobs`` from iter_packed for a packed series, None for relative paths."""
    packed = blobs is not None
    n = len(s)
    base = s.step_mesh(0)
    stem = Path(path).stem
    if Path(stem).suffix.lower() in SUPPORTED_EXTENSIONS:  # flow.vtu.series -> flow
        stem = Path(stem).stem
    name = stem.rstrip("._-0123456789") or stem
    ob = create_object(context, base, name, field)
    me = ob.data
    ranges = {f: list(s.field_range(f)) for f in base.field_names}
    meta = {"source": str(path), "storage": "packed" if packed else "relative", "ranges": ranges,
            "steps": [{"time": st.time, "file": str(st.path) if packed else _rel(str(st.path))} for st in s.steps]}
    if packed:
        for kind, key, blob in blobs:
            me[(GEO_PREFIX if kind == "geometry" else STEP_PREFIX) + str(key)] = blob
    me[META_KEY] = json.dumps(meta)
    me[BASE_KEY] = s.geometry_key(0)
    ss = ob.tetra_series
    ss.n_steps = n
    ss.start_frame = context.scene.frame_start
    ss.frame_step = 1.0
    if ob.tetra.field in ranges:  # "Fit to series" by default
        lo, hi = ranges[ob.tetra.field]
        ob.tetra.range_min, ob.tetra.range_max = lo, (hi if hi > lo else lo + 1.0)
    scene = context.scene
    scene.frame_end = max(scene.frame_end, scene.frame_start + n - 1)
    _open[me.name] = s
    groups = s.shared_groups()
    op.report({"INFO"}, f"Imported series {name}: {n} steps, {len(groups)} mesh(es), {base.n_tets} tets, "
                        f"{'packed into the .blend' if packed else 'files referenced relative to the .blend'}")
    return ob


# ---- settings, operators, panel ------------------------------------------------------------

def _refresh(self, context):
    ob = self.id_data
    _current.pop(ob.data.name, None)
    if context is not None and is_series(ob):
        try:
            if apply_frame(ob, context.scene):
                refresh_object(ob)
        except Exception as e:  # shown in the panel, never a traceback
            _errors[ob.data.name] = str(e)


class TetraSeriesSettings(bpy.types.PropertyGroup):
    n_steps: IntProperty(name="Steps", default=0, min=0)
    current_step: IntProperty(name="Step shown", default=0)
    start_frame: IntProperty(name="Start frame", description="Scene frame that shows the first step", default=1, update=_refresh)
    frame_step: FloatProperty(name="Frames per step", description="Scene frames each step is shown for", default=1.0, min=0.01, soft_max=100.0, update=_refresh)
    offset: IntProperty(name="Offset", description="Steps to skip at the start frame", default=0, update=_refresh)
    end_mode: EnumProperty(name="Outside", description="What frames before the first or after the last step show",
                           items=[("HOLD", "Hold", "Keep the first / last step"),
                                  ("LOOP", "Loop", "Start over after the last step"),
                                  ("BLANK", "Blank", "Show nothing")], default="HOLD", update=_refresh)
    interpolate: BoolProperty(name="Interpolate", description="Blend the fields linearly between steps of the same mesh (sub-frames too)", default=False, update=_refresh)
    range_mode: EnumProperty(name="Range", description="Scalar range of the transfer function while the step changes",
                             items=[("FIXED", "Fixed", "Keep Min / Max (Fit to Series sets them to the whole series)"),
                                    ("STEP", "Per step", "Fit Min / Max to each step's data")], default="FIXED", update=_refresh)


class TETRA_OT_fit_series(bpy.types.Operator):
    """Set the transfer function's range to the field's minimum and maximum over every step"""

    bl_idname = "tetra.fit_series"
    bl_label = "Fit to Series"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return is_series(context.active_object)

    @reported
    def execute(self, context):
        ob = context.active_object
        r = series_range(ob, ob.tetra.field)
        if r is None:
            self.report({"ERROR"}, f"no field {ob.tetra.field!r} in the series")
            return {"CANCELLED"}
        ob.tetra_series.range_mode = "FIXED"
        ob.tetra.range_min, ob.tetra.range_max = r[0], (r[1] if r[1] > r[0] else r[0] + 1.0)
        return {"FINISHED"}


class VIEW3D_PT_tetra_series(bpy.types.Panel):
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Tetra"
    bl_parent_id = "VIEW3D_PT_tetra"
    bl_label = "Time Series"

    @classmethod
    def poll(cls, context):
        return is_series(context.active_object)

    def draw(self, context):
        ob = context.active_object
        ss = ob.tetra_series
        meta = _meta(ob.data)
        layout = self.layout
        layout.label(text=f"Step {ss.current_step + 1} of {ss.n_steps}, "
                          f"{'packed' if meta['storage'] == 'packed' else 'relative files'}")
        if ob.data.name in _errors:
            layout.label(text=_errors[ob.data.name], icon="ERROR")
        col = layout.column(align=True)
        col.prop(ss, "start_frame")
        col.prop(ss, "frame_step")
        col.prop(ss, "offset")
        layout.prop(ss, "end_mode")
        layout.prop(ss, "interpolate")
        layout.prop(ss, "range_mode")
        layout.operator("tetra.fit_series", icon="FULLSCREEN_ENTER")


CLASSES = (TetraSeriesSettings, TETRA_OT_fit_series, VIEW3D_PT_tetra_series)


def register():
    for c in CLASSES:
        bpy.utils.register_class(c)
    bpy.types.Object.tetra_series = PointerProperty(type=TetraSeriesSettings)
    bpy.app.handlers.frame_change_post.append(_on_frame_change)
    bpy.app.handlers.load_pre.append(_on_load_pre)
    bpy.app.handlers.save_pre.append(_on_save_pre)


def unregister():
    for lst, fn in ((bpy.app.handlers.frame_change_post, _on_frame_change), (bpy.app.handlers.load_pre, _on_load_pre),
                    (bpy.app.handlers.save_pre, _on_save_pre)):
        if fn in lst:
            lst.remove(fn)
    del bpy.types.Object.tetra_series
    for c in reversed(CLASSES):
        bpy.utils.unregister_class(c)
    _open.clear()
    _current.clear()
