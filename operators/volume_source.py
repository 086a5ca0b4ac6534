"""Glue between an object's settings and the computations behind its volume display:
transfer function, pre-integration table, sort graph and per-view order, all cached on
the stored data's version so that nothing is rebuilt without a reason."""
from __future__ import annotations

import time

import bpy
import numpy as np
from bpy.app.handlers import persistent

from ..core.optics.transfer import TransferFunction
from . import storage

RAMP_SAMPLES = 256  # the ramp is sampled this finely into a piecewise linear function

_sort_info: dict = {}  # object name -> {"sort_ms", "cyclic_groups", "method"}


def object_transfer_function(ob) -> TransferFunction:
    """The object's transfer function: its colour ramp (RGB, alpha = density / Density)
    over [Min, Max], or the chosen preset when it has no ramp yet."""
    s = ob.tetra
    lo, hi = float(s.range_min), float(s.range_max)
    if not hi > lo:
        hi = lo + 1.0
    tex = s.tf_texture
    if tex is not None and tex.use_color_ramp:
        x = np.linspace(0.0, 1.0, RAMP_SAMPLES)
        rgba = np.array([tex.color_ramp.evaluate(float(v)) for v in x])  # 256 samples, not per cell
        return TransferFunction.from_ramp(x, rgba, lo, hi, max_density=float(s.density))
    return TransferFunction.preset(s.tf_preset, lo, hi, density=float(s.density))


def object_light(ob):
    """The panel's lighting settings as the core's one light schema (direction in object space)."""
    from ..core.optics.lighting import Light

    s = ob.tetra
    return Light(float(s.ambient), float(s.diffuse), float(s.specular), float(s.spec_exponent),
                 None if s.light_mode == "headlight" else tuple(s.light_direction),
                 weight=None if s.spec_weight_auto else float(s.spec_weight))


def object_camera_sort(ob, camera):
    """(SortResult, matrix_world): the object's order for a world-space core.camera.Camera
    (the sort runs in object space)."""
    m = np.array(ob.matrix_world, dtype=np.float64)
    inv = np.linalg.inv(m)
    if camera.orthographic:
        d = inv[:3, :3] @ np.asarray(camera.forward, float)
        return object_sort(ob, direction=d / np.linalg.norm(d)), m
    return object_sort(ob, eye=(inv @ np.append(camera.eye, 1.0))[:3]), m


def object_world_light(ob, matrix_world):
    """``object_light`` with a fixed light's direction turned into world space (what the
    renderers take)."""
    import dataclasses

    light = object_light(ob)
    if light.direction is None:
        return light
    d = np.asarray(matrix_world, dtype=np.float64)[:3, :3] @ np.asarray(light.direction, float)
    return dataclasses.replace(light, direction=tuple(d / np.linalg.norm(d)))


def object_field(ob, mesh):
    f = ob.tetra.field
    names = mesh.field_names
    if f in names:
        return f
    return names[0] if names else None


def display_mesh(ob):
    """The mesh the object shows: the current step of a series, else the stored mesh."""
    from .series_state import current_mesh, is_series

    if is_series(ob):
        m = current_mesh(ob)
        if m is not None:
            return m
    return storage.load_mesh(ob.data)


def data_range(ob, mesh, field):
    """The field's range over everything the object can show (a whole series)."""
    from .series_state import series_range

    r = series_range(ob, field)
    lo, hi = mesh.field_range(field)
    return (min(lo, r[0]), max(hi, r[1])) if r else (lo, hi)


def object_ref_length(ob, mesh) -> float:
    from ..core.optics.preintegrate import default_ref_length

    r = float(ob.tetra.ref_length)
    return r if r > 0 else storage.cached(ob.data, "ref_length", lambda: default_ref_length(mesh.points, mesh.tets))


def object_table(ob):
    """PreintegrationTable for the object's transfer function (cached on its settings)."""
    from ..core.optics.preintegrate import preintegrate

    mesh = display_mesh(ob)
    tf = object_transfer_function(ob)
    field = object_field(ob, mesh)
    if field is not None:
        # The GPU clamps s_f and s_b separately to the table's range: a table narrower than
        # the data would bend segments that cross its ends. Same function, wider domain
        # (over a whole series, so that scrubbing does not rebuild the table).
        tf = tf.extended(*data_range(ob, mesh, field))
    res = int(ob.tetra.table_resolution)
    ref = object_ref_length(ob, mesh)
    key = ("table", res, round(ref, 12), tuple(np.round(tf.points.ravel(), 9)), tf.range, tf.density_scale)
    return storage.cached(ob.data, key, lambda: preintegrate(tf, resolution=(res, max(res // 2, 8)), ref_length=ref))


def object_graph(ob):
    """Sort graph over tets + imaginary cells (or tets only before Convexify)."""
    from ..core.visibility.sortgraph import build_sort_graph

    mesh = storage.load_mesh(ob.data)
    conv = storage.load_convexification(ob.data)
    return storage.cached(ob.data, "graph", lambda: build_sort_graph(mesh, conv))


def _sort_inputs(ob, method=None):
    """(method, mesh, graph): everything a sort needs, read from bpy on the main thread."""
    mesh = storage.load_mesh(ob.data)
    method = method or ob.tetra.sort_method
    if method == "convex" and storage.load_convexification(ob.data) is None:
        # Without imaginary cells the convex method would silently be MPVO-NC.
        method = "nc" if not mesh.is_convex() else "convex"
    return method, mesh, object_graph(ob)


def _timed_sort(name, method, mesh, graph, view):
    """sort_view without bpy (safe on the worker thread); records the timing."""
    from ..core.visibility.sort import sort_view

    t = time.perf_counter()
    res = sort_view(method, mesh, graph, **view)
    _sort_info[name] = {"sort_ms": 1000 * (time.perf_counter() - t), "cyclic_groups": len(res.groups),
                        "method": method, "kernel": getattr(res, "kernel", "numpy")}
    return res


def object_sort(ob, eye=None, direction=None, method=None):
    """Order for one view, in the object's local coordinates; records the timing."""
    method, mesh, graph = _sort_inputs(ob, method)
    return _timed_sort(ob.name, method, mesh, graph, {"eye": eye, "direction": direction})


def last_sort_info(ob):
    return _sort_info.get(ob.name)


def refresh_object(ob):
    """Settings or data changed: (re)register the object's volume with the draw handler."""
    if ob is None or not getattr(ob, "tetra", None):
        return
    try:
        from ..gpu_draw import registry
    except ImportError:
        return
    if ob.tetra.show_volume and storage.has_mesh(ob.data):
        registry.set_source(ob.name, make_source(ob))
    else:
        registry.remove_source(ob.name)
    _redraw_views()


def make_source(ob):
    from ..gpu_draw.registry import VolumeSource

    name = ob.name
    mesh = display_mesh(ob)

    from ..core.visibility.background import BackgroundSorter
    from ..core.visibility.reuse import ReusedSort

    state = {}

    def sort(eye4):
        e = np.asarray(eye4, dtype=np.float64)
        view = {"direction": e[:3] / np.linalg.norm(e[:3])} if e[3] == 0.0 else {"eye": e[:3] / e[3]}
        if not _use_worker():  # renders and scripts want this view's order, now
            return object_sort(bpy.data.objects.get(name), **view)
        if "sorter" not in state:  # inputs fixed for this source (a change makes a new one)
            inputs = _sort_inputs(bpy.data.objects.get(name))
            timed = lambda v: _timed_sort(name, *inputs, v)  # noqa: E731
            if inputs[0] == "convex":  # a view with the last view's plane signs keeps its order
                timed = state["reuse"] = ReusedSort(inputs[2], timed)
            state["sorter"] = BackgroundSorter(timed)
        sorter = state["sorter"]
        res = sorter.request(tuple(np.round(e, 12)), view)
        if not sorter.idle():  # the last order is drawn meanwhile: redraw when the new one is in
            _watch(sorter)
        return res

    sort.state = state  # the sorter (and the reuse counts), for tests and final renders
    from . import preferences

    prefs = preferences.get()
    limit = int(prefs.max_tets_navigating) if prefs is not None else 0
    # The order depends on the geometry and the method only: a new field or series step
    # re-uploads the field (the mesh or field differs) without a re-sort.
    version = hash((int(ob.data.get(storage.VERSION_KEY, 0)), ob.data.session_uid, ob.tetra.sort_method))
    return VolumeSource(mesh=mesh, field=object_field(ob, mesh), table=lambda: object_table(bpy.data.objects.get(name)),
                        sort=sort, light=object_light(ob), enabled=True, version=version,
                        max_tets_navigating=limit, interpolate_cells=bool(ob.tetra.interpolate_cells))


def _use_worker() -> bool:
    """Sort on a worker thread in the interactive viewport, never in background Blender."""
    return not bpy.app.background


_watched: dict = {}  # sorter -> its generation when first watched


def _watch(sorter):
    _watched.setdefault(sorter, sorter.generation)
    if not bpy.app.timers.is_registered(_poll_sorters):
        bpy.app.timers.register(_poll_sorters, first_interval=0.02)


def _poll_sorters():
    """Main-thread timer: redraw once a background sort has finished with a new order
    (a reused one is what is drawn already)."""
    done = [s for s in _watched if s.idle()]
    new = [s for s in done if s.generation != _watched.pop(s)]
    if new:
        _redraw_views()
    return 0.02 if _watched else None


def _redraw_views():
    wm = bpy.context.window_manager if bpy.context else None
    for win in (wm.windows if wm else []):
        for area in win.screen.areas:
            if area.type == "VIEW_3D":
                area.tag_redraw()


@persistent
def _on_load_post(*_):
    storage.clear_cache()
    _sort_info.clear()
    for ob in bpy.data.objects:
        if ob.type == "MESH" and ob.tetra.is_tetra and ob.tetra.show_volume:
            refresh_object(ob)


def register():
    bpy.app.handlers.load_post.append(_on_load_post)


def unregister():
    if _on_load_post in bpy.app.handlers.load_post:
        bpy.app.handlers.load_post.remove(_on_load_post)
