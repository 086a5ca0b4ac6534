"""Time series in Blender: one object holds a series, the scene frame picks the step.

The object's Mesh datablock keeps, besides the usual stored tet mesh (the geometry of the step
shown, which Convexify and the sort graph use), the series description in ID properties:

    tetra_series_meta        JSON: steps (time, file), storage ("packed" or "relative"), ranges
    tetra_series_geo_<hash>  npz bytes of each distinct mesh           (packed only)
    tetra_series_step_<k>    npz bytes of step k's fields              (packed only)
    tetra_series_conv_<hash> the convexification of a geometry not shown right now

Packed series need none of the source files; relative ones store the step files' paths
relative to the .blend (rewritten when the .blend is saved elsewhere). Steps are decoded on
demand (an LRU of two). Steps of one mesh share its convexification and sort graph: a step
change only re-uploads the field; a step with another mesh swaps the stored geometry and
brings back its convexification if it was computed before.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import bpy
from bpy.app.handlers import persistent
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty

from ..core.mesh.series import Series, SeriesError, Step, frame_to_step, iter_packed, packed_series
from . import storage
from .safety import reported

META_KEY = "tetra_series_meta"
GEO_PREFIX = "tetra_series_geo_"
STEP_PREFIX = "tetra_series_step_"
CONV_PREFIX = "tetra_series_conv_"
STATS_PREFIX = "tetra_series_stats_"
BASE_KEY = "tetra_series_base"

_open: dict = {}     # mesh datablock name -> Series
_current: dict = {}  # mesh datablock name -> (step position, TetMesh shown)
_errors: dict = {}   # mesh datablock name -> why the step could not be shown


def is_series(ob) -> bool:
    return ob is not None and ob.type == "MESH" and ob.data is not None and META_KEY in ob.data


def _meta(me) -> dict:
    return json.loads(me[META_KEY])


def _abs(path: str) -> str:
    return os.path.normpath(bpy.path.abspath(path)) if path.startswith("//") else path


def _rel(path: str, blend_path: str | None = None) -> str:
    """A path relative to the .blend ("//...") when the .blend has a folder, else absolute."""
    blend = blend_path if blend_path is not None else bpy.data.filepath
    if not blend:
        return os.path.abspath(path)
    try:
        return "//" + os.path.relpath(os.path.abspath(path), os.path.dirname(os.path.abspath(blend))).replace(os.sep, "/")
    except ValueError:  # another drive on Windows
        return os.path.abspath(path)


class _Blobs:
    """Read-only mapping of packed blobs, fetched from the datablock only when asked for."""

    def __init__(self, me_name: str, prefix: str):
        self.me_name, self.prefix = me_name, prefix

    def __getitem__(self, key):
        return bytes(bpy.data.meshes[self.me_name][self.prefix + str(key)])


def get_series(ob) -> Series | None:
    """The object's Series (opened once per session and datablock)."""
    if not is_series(ob):
        return None
    me = ob.data
    s = _open.get(me.name)
    if s is None:
        meta = _meta(me)
        if meta["storage"] == "packed":
            s = packed_series(json.dumps(meta), _Blobs(me.name, GEO_PREFIX), _Blobs(me.name, STEP_PREFIX))
        else:
            steps = [Step(k, float(e["time"]), Path(_abs(e["file"]))) for k, e in enumerate(meta["steps"])]
            missing = [st for st in steps if not st.path.is_file()]
            if missing:
                raise SeriesError(f"step {missing[0].index} of the series is missing ({len(missing)} files missing; "
                                  "pack the series into the .blend to render without its files)", missing[0].path)
            s = Series(steps, source=meta.get("source", ""), strict_points=False)
        _open[me.name] = s
    return s


def series_range(ob, field: str):
    """(lo, hi) of ``field`` over the whole series (recorded at import), or None."""
    if not is_series(ob):
        return None
    r = _meta(ob.data).get("ranges", {}).get(field)
    return tuple(r) if r else None


def step_position(ob, scene=None) -> float:
    scene = scene or bpy.context.scene
    ss = ob.tetra_series
    frame = scene.frame_current + (scene.frame_subframe if ss.interpolate else 0.0)
    return frame_to_step(frame, int(ss.n_steps), int(ss.start_frame), float(ss.frame_step), int(ss.offset),
                         ss.end_mode.lower(), bool(ss.interpolate))


def current_mesh(ob):
    """The TetMesh of the step the scene frame shows (None: not a series, or blank)."""
    if not is_series(ob):
        return None
    hit = _current.get(ob.data.name)
    if hit is None:
        try:
            apply_frame(ob, bpy.context.scene, refresh=False)
        except Exception as e:  # shown in the panel; the stored step is drawn meanwhile
            _errors[ob.data.name] = str(e)
            return None
        hit = _current.get(ob.data.name)
    return hit[1] if hit else None


def _ensure_geometry(ob, s: Series, i: int):
    """Make step i's mesh the stored one (convexification and sort graph follow it)."""
    me = ob.data
    key = s.geometry_key(i)
    if me.get(BASE_KEY) == key:
        return
    old = me.get(BASE_KEY)
    if old and storage.CONV_KEY in me:
        me[CONV_PREFIX + old] = me[storage.CONV_KEY]
        if "tetra_stats" in me:
            me[STATS_PREFIX + old] = me["tetra_stats"]
    m = s.step_mesh(i)
    storage.store_mesh(me, m)  # drops the other geometry's convexification
    me.pop("tetra_stats", None)
    if CONV_PREFIX + key in me:
        me[storage.CONV_KEY] = me[CONV_PREFIX + key]
        if STATS_PREFIX + key in me:
            me["tetra_stats"] = me[STATS_PREFIX + key]
        storage._bump(me)
    me[BASE_KEY] = key


def apply_frame(ob, scene, refresh: bool = True) -> bool:
    """Show the step of the scene's frame; True when the shown data changed."""
    ss = ob.tetra_series
    x = step_position(ob, scene)
    name = ob.data.name
    hit = _current.get(name)
    if hit is not None and abs(hit[0] - x) < 1e-9:
        return False
    if x < 0:
        _current[name] = (x, None)
    else:
        s = get_series(ob)
        i = int(round(x)) if not ss.interpolate else int(x)
        _ensure_geometry(ob, s, i)
        mesh = s.interpolated(x) if ss.interpolate else s.step_mesh(i)
        _current[name] = (x, mesh)
        _errors.pop(name, None)
        ss.current_step = int(round(x))
        if ss.range_mode == "STEP" and ob.tetra.field in mesh.field_names:
            lo, hi = mesh.field_range(ob.tetra.field)
            ob.tetra.range_min, ob.tetra.range_max = lo, (hi if hi > lo else lo + 1.0)
    if refresh:
        from .volume_source import refresh_object

        refresh_object(ob)
    return True


@persistent
def _on_frame_change(scene, depsgraph=None):
    for ob in scene.objects:
        if is_series(ob):
            try:
                apply_frame(ob, scene)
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

def import_series(op, context, path: str, sequence: bool, packed: bool, field: str | None = None):
    """Open, check and (if ``packed``) copy a series into a new object; returns it."""
    from .import_mesh import create_object

    s = Series.open(path, sequence=sequence)
    wm = context.window_manager
    n = len(s)
    wm.progress_begin(0, n)
    try:
        # One pass over the files: packing reads (and checks) every step, as scan does. The
        # blobs are what the .blend will hold anyway.
        blobs = list(iter_packed(s, progress=lambda d, _n: wm.progress_update(d))) if packed else None
        if not packed:
            s.scan(progress=lambda d, _n: wm.progress_update(d))
        base = s.step_mesh(0)
        name = Path(path).stem.rstrip("._-0123456789") or Path(path).stem
        ob = create_object(context, base, name, field)
        me = ob.data
        ranges = {f: list(s.field_range(f)) for f in base.field_names}
        meta = {"source": str(path), "storage": "packed" if packed else "relative", "ranges": ranges,
                "steps": [{"time": st.time, "file": str(st.path) if packed else _rel(str(st.path))} for st in s.steps]}
        if packed:
            for kind, key, blob in blobs:
                me[(GEO_PREFIX if kind == "geometry" else STEP_PREFIX) + str(key)] = blob
            del blobs
        me[META_KEY] = json.dumps(meta)
        me[BASE_KEY] = s.geometry_key(0)
    finally:
        wm.progress_end()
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
            apply_frame(ob, context.scene)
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
