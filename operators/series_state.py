"""The data side of a time-series object: its Series, the step the scene frame shows, and
the stored geometry that follows it (no handlers, operators or panels: operators/series.py).

Time series in Blender: one object holds a series, the scene frame picks the step.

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

from ..core.mesh.series import Series, SeriesError, Step, frame_to_step, packed_series
from . import storage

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
            apply_frame(ob, bpy.context.scene)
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


def apply_frame(ob, scene) -> bool:
    """Show the step of the scene's frame; True when the shown data changed (the caller
    refreshes the volume display then)."""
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
    return True


