"""The SpaceView3D POST_VIEW draw handler that draws every registered volume.

Per object and frame: the eye is transformed into object space; the source is re-sorted only
when that eye (or the view type) or the source's version changed; the renderer re-packs the
mesh only when mesh/field/version change and rebuilds table textures only when the table
object changes. Any exception while drawing one object is printed once, recorded in
``source.error`` and disables that source: the handler never raises into Blender.
"""
from __future__ import annotations

import traceback

import numpy as np

from . import registry

_HANDLE = None


def eye_homogeneous(view_matrix: np.ndarray, perspective: bool) -> np.ndarray:
    """World-space eye point (w = 1) or viewing direction (w = 0) of a view matrix."""
    inv = np.linalg.inv(view_matrix)
    if perspective:
        return inv @ np.array([0.0, 0.0, 0.0, 1.0])
    return np.array([*(inv[:3, :3] @ np.array([0.0, 0.0, -1.0])), 0.0])


def eye_in_object(eye_world: np.ndarray, model: np.ndarray) -> np.ndarray:
    e = np.linalg.inv(model) @ eye_world
    if eye_world[3] != 0:
        return np.array([*(e[:3] / e[3]), 1.0])
    d = e[:3] / (np.linalg.norm(e[:3]) or 1.0)
    return np.array([*d, 0.0])


def navigation_subset(order, limit: int):
    """An evenly strided subset of a back-to-front order (still back to front), or None
    when the whole order fits under ``limit``."""
    if limit <= 0 or len(order) <= limit:
        return None
    stride = -(-len(order) // limit)
    return np.asarray(order)[::stride]


def window_depth_to_distance(depth: np.ndarray, proj: np.ndarray) -> np.ndarray:
    """View-axis distance of framebuffer depths in [0, 1] (OpenGL window depth of the
    projection ``proj``); the cleared far value 1 (nothing drawn) becomes inf."""
    d = np.asarray(depth, dtype=np.float64)
    z = 2.0 * d - 1.0
    P = np.asarray(proj, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        if abs(P[3, 3]) < 1e-12:  # perspective: z_ndc = -P22 + P23 / D
            dist = P[2, 3] / (z + P[2, 2])
        else:  # orthographic: z_ndc = -P22 D + P23
            dist = (P[2, 3] - z) / P[2, 2]
    return np.where(d >= 1.0, np.inf, dist)


def framebuffer_clip(proj) -> np.ndarray | None:
    """View-axis distance of what the bound framebuffer's depth holds (the scene's opaque
    geometry in the viewport), rows bottom first, or None when it cannot be read."""
    try:
        import gpu

        x, y, w, h = gpu.state.viewport_get()
        fb = gpu.state.active_framebuffer_get()
        W, H = int(x + w), int(y + h)
        buf = fb.read_depth(0, 0, W, H)
        buf.dimensions = W * H  # a flat view: see offscreen.read_offscreen
        depth = np.array(buf, dtype=np.float32).reshape(H, W)
    except Exception:
        return None
    return window_depth_to_distance(depth, proj)


def draw_entry(entry, view, proj, perspective, model, depth_test="LESS_EQUAL", on_moving=None, clip=None):
    """Sort if needed and draw one registered volume (raises on error). While the eye moves
    (it changed since the previous frame) at most ``source.max_tets_navigating`` tets are
    drawn and ``on_moving()`` is called so that the caller can ask for a full redraw later."""
    from .renderer import VolumeRenderer

    src = entry.source
    if entry.renderer is None:
        entry.renderer = VolumeRenderer()
    r = entry.renderer
    # The order depends on the geometry only: another field or series step on the same
    # points and tets (shared arrays, same version) is re-packed but not re-sorted.
    geometry = (id(src.mesh.points), id(src.mesh.tets), src.version, id(src.real_mask))
    lit = bool(src.light.get("diffuse", 0.0) or src.light.get("specular", 0.0)) if src.light else True
    data_key = (id(src.mesh), src.field, src.interpolate_cells, lit, geometry)
    if entry.data_key != data_key:
        r.set_mesh(src.mesh, src.field, real_mask=src.real_mask, interpolate_cells=src.interpolate_cells, lit=lit)
        if entry.data_key is None or entry.data_key[-1] != geometry:
            entry.sort_key = None
        entry.data_key = data_key
    table = src.table()
    if table is not entry.table_obj:
        r.set_tables(table)
        entry.table_obj = table
    eye = eye_in_object(eye_homogeneous(view, perspective), model)
    sort_key = (tuple(np.round(eye, 12)), src.version)
    moving = entry.sort_key is not None and entry.sort_key != sort_key
    if entry.sort_key != sort_key:
        entry.sorted = src.sort(eye)
        entry.sort_key = sort_key
    res = entry.sorted
    order, spans = res.order, getattr(res, "group_spans", None)
    subset = navigation_subset(order, src.max_tets_navigating) if moving else None
    if subset is not None:
        order, spans = subset, None  # a preview: cyclic groups are exact again at rest
        if on_moving is not None:
            on_moving()
    r.set_depth_clip(clip)  # segments end at the opaque geometry already drawn
    try:
        r.draw(view, proj, order, spans, model_matrix=model,
               light=src.light, eye_or_direction=None, depth_test=depth_test)
    finally:
        r.set_depth_clip(None)
    src.last_peel = dict(r.last_peel)


def report_error(name: str, src, exc: BaseException) -> None:
    """Print the failure once and switch the source off."""
    src.enabled = False
    src.error = f"{type(exc).__name__}: {exc}"
    print(f"[tetra_convexify] volume display of {name!r} disabled after a draw error: {src.error}")
    traceback.print_exception(type(exc), exc, exc.__traceback__, limit=4)


def draw_sources(view, proj, perspective: bool, object_matrix, depth_test="LESS_EQUAL", on_moving=None,
                 clip=None) -> int:
    """Draw every enabled registered source into the bound framebuffer; ``object_matrix(name)``
    gives the object's matrix_world, or None when it is missing or hidden. Returns how many
    were drawn. Never raises: a failing source is reported once and disabled."""
    drawn = 0
    for name, entry in registry.entries():
        src = entry.source
        if not src.enabled:
            continue
        try:
            model = object_matrix(name)
            if model is None:
                continue
            draw_entry(entry, view, proj, perspective, np.asarray(model, dtype=float), depth_test, on_moving, clip)
            drawn += 1
        except Exception as exc:  # never raise into Blender's draw loop
            report_error(name, src, exc)
    return drawn


def draw_all():
    """POST_VIEW callback: every enabled source whose object exists and is visible."""
    import bpy

    try:
        ctx = bpy.context
        rv3d = ctx.region_data
        if rv3d is None or not registry.names():
            return
        view = np.array(rv3d.view_matrix, dtype=float)
        proj = np.array(rv3d.window_matrix, dtype=float)
        perspective = bool(rv3d.is_perspective)
        view_layer = ctx.view_layer
    except Exception:  # no 3D view context: nothing to draw
        return

    def object_matrix(name):
        obj = bpy.data.objects.get(name)
        if obj is None or not obj.visible_get(view_layer=view_layer):
            return None
        return np.array(obj.matrix_world, dtype=float)

    if not any(e.source.enabled for _, e in registry.entries()):
        return
    draw_sources(view, proj, perspective, object_matrix, on_moving=_schedule_full_redraw, clip=framebuffer_clip(proj))


def _redraw_views():
    import bpy

    for win in bpy.context.window_manager.windows:
        for area in win.screen.areas:
            if area.type == "VIEW_3D":
                area.tag_redraw()
    return None  # a one-shot timer


def _schedule_full_redraw():
    """After a reduced frame, redraw the 3D views once the view has rested a moment."""
    import bpy

    if not bpy.app.timers.is_registered(_redraw_views):
        bpy.app.timers.register(_redraw_views, first_interval=0.3)


def _add_draw_handler():
    global _HANDLE
    import bpy

    if _HANDLE is None:
        _HANDLE = bpy.types.SpaceView3D.draw_handler_add(draw_all, (), "WINDOW", "POST_VIEW")


def _remove_draw_handler():
    global _HANDLE
    import bpy

    if _HANDLE is not None:
        bpy.types.SpaceView3D.draw_handler_remove(_HANDLE, "WINDOW")
        _HANDLE = None


def _on_load_pre(*_args):
    """A file is being loaded: the old objects go away, so drop the handler and every
    volume (and its GPU data); load_post adds the handler back for the new file."""
    _remove_draw_handler()
    registry.clear()


def _on_load_post(*_args):
    _add_draw_handler()


def is_registered() -> bool:
    return _HANDLE is not None


def register():
    import bpy

    _add_draw_handler()
    for lst, fn in ((bpy.app.handlers.load_pre, _on_load_pre), (bpy.app.handlers.load_post, _on_load_post)):
        bpy.app.handlers.persistent(fn)  # survive the file load they react to
        if fn not in lst:
            lst.append(fn)


def unregister():
    import bpy

    _remove_draw_handler()
    for lst, fn in ((bpy.app.handlers.load_pre, _on_load_pre), (bpy.app.handlers.load_post, _on_load_post)):
        if fn in lst:
            lst.remove(fn)
    registry.clear()
