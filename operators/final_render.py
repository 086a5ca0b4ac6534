"""The volume in Blender's own final renders (F12, animations, ``blender -b -f/-a``, bpy).

Design: the scene's engine (Workbench, EEVEE, Cycles, any other) renders as usual, with a
depth pass switched on for the duration of the render; then, per frame, in ``render_post``:

1. the Render Result (Combined + Depth, every pass linear float) is saved to a temporary
   multilayer EXR and read back (the only way Python can read a Render Result's pixels;
   render_passes.py);
2. each shown volume is drawn for this frame's camera with the depth as a clip: every ray
   segment ends at the opaque surface's depth (``VolumeRenderer.set_depth_clip``), so a
   surface inside a tet cuts it exactly; with a GPU context the viewport renderer draws
   offscreen, otherwise the exact CPU renderer (``core.cpu_render.reference_render``) does;
3. the volumes are composited over the engine's image (premultiplied "over": what lies
   behind the clipped segments is the surface), the colour legend on top;
4. the result goes into the image "Tetra Render" and, when the engine wrote a file for this
   frame, over that file, saved with the scene's own output settings (format, bit depth,
   view transform) through ``Image.save_render``.

A GPU context inside a render handler (gpu_pass.py): Blender gives one to a RenderEngine
that sets ``bl_use_gpu_context``. A tiny internal engine (``TETRA_GPU_PASS``) is rendered nested
from the handler (a 4 x 4 throw-away scene) and runs the drawing in its ``render()``; this
works in background mode without a display (Mesa llvmpipe through EGL here).

The volume objects' own boundary surfaces are hidden from the render meanwhile (they are
the volume's outline, not opaque geometry). Command-line renders (``-f``/``-a``) have no
Render Result image; there the engine writes its passes to a temporary multilayer EXR
instead (see "command line" below).
"""
from __future__ import annotations

import os
import time
import traceback

import bpy
import numpy as np
from bpy.app.handlers import persistent

from . import storage

from .gpu_pass import PASS_SCENE, run_with_gpu
from .render_passes import (RESULT_IMAGE, apply_output_settings, output_candidates, output_settings, read_passes,
                            end_redirect, redirect_output, store_result_image, written_file)

_state: dict = {"restore": [], "before": {}, "renderers": {}}


# ---------------------------------------------------------------------------- scene facts
def volume_objects(scene) -> list:
    """Tetra objects of ``scene`` whose volume is shown and that render."""
    out = []
    for ob in scene.objects:
        if ob.type != "MESH" or not ob.tetra.is_tetra or not ob.tetra.show_volume:
            continue
        if ob.get("tetra_hidden_for_render") is None and ob.hide_render:
            continue
        if storage.has_mesh(ob.data):
            out.append(ob)
    return out


def render_size(scene) -> tuple[int, int]:
    r = scene.render
    return (max(1, int(r.resolution_x * r.resolution_percentage / 100)),
            max(1, int(r.resolution_y * r.resolution_percentage / 100)))


def scene_camera(scene, width: int, height: int):
    """core.camera.Camera of the scene's camera at the current frame."""
    from .render_op import camera_from_blender

    if scene.camera is None:
        raise ValueError("the scene has no camera")
    r = scene.render
    return camera_from_blender(scene.camera, width, height, r.pixel_aspect_x / r.pixel_aspect_y)


# ---------------------------------------------------------------------------- drawing
def render_volume_gpu(ob, camera, depth=None) -> np.ndarray:
    """(H, W, 4) premultiplied linear RGBA of one object's volume, GPU offscreen (needs an
    active GPU context), each ray ended at ``depth`` (H, W view-axis depth, inf: none)."""
    from ..gpu_draw.offscreen import render_offscreen
    from ..gpu_draw.renderer import VolumeRenderer
    from .volume_source import display_mesh, object_camera_sort, object_field, object_table, object_world_light

    mesh = display_mesh(ob)  # a series shows its current step
    field = object_field(ob, mesh)
    cells = bool(ob.tetra.interpolate_cells)
    res, m = object_camera_sort(ob, camera)
    key = (ob.data.session_uid, int(ob.data.get(storage.VERSION_KEY, 0)), field, id(mesh), cells)
    cached = _state["renderers"].get(ob.name)
    table = object_table(ob)
    if cached is None or cached[0] != key:
        r = VolumeRenderer()
        r.set_mesh(mesh, field, interpolate_cells=cells)
        cached = [key, r, None]
        _state["renderers"][ob.name] = cached
    r = cached[1]
    if cached[2] is not table:
        r.set_tables(table)
        cached[2] = table
    return render_offscreen(mesh, camera, table, res.order, res.group_spans, light=object_world_light(ob, m),
                            renderer=r, model_matrix=m, clip_depth=depth, interpolate_cells=cells)


def render_volume_cpu(ob, camera, depth=None) -> np.ndarray:
    """The same image with the exact CPU reference renderer (no GPU needed; slow)."""
    from ..core.cpu_render.reference_render import render_exact
    from .render_op import world_mesh
    from .volume_source import display_mesh, object_field, object_transfer_function, object_world_light

    mesh = display_mesh(ob)
    m = np.array(ob.matrix_world, dtype=np.float64)
    clip = None if depth is None else camera.ray_distance(np.where(np.isfinite(depth), depth, np.inf))
    return render_exact(world_mesh(mesh, m), camera, object_transfer_function(ob), light=object_world_light(ob, m),
                        field=object_field(ob, mesh), clip_distance=clip,
                        interpolate_cells=bool(ob.tetra.interpolate_cells))


def composite_volumes(scene, combined, depth, camera, engine: str = "auto"):
    """Every shown volume of ``scene`` over ``combined`` (H, W, 4, row 0 at the top),
    clipped at ``depth``; the far ones first. Returns (image, engine used)."""
    obs = volume_objects(scene)

    def dist(ob):  # volumes are composited whole, by the distance of their box centres
        m = np.array(ob.matrix_world, dtype=np.float64)
        c = np.mean(np.array([tuple(v) for v in ob.bound_box], float), axis=0)
        return float(np.linalg.norm(m[:3, :3] @ c + m[:3, 3] - camera.eye))

    obs.sort(key=dist, reverse=True)
    out = np.asarray(combined, np.float32).copy()

    def draw_all(fn):
        img = out
        for ob in obs:
            vol = fn(ob, camera, depth)
            img = vol + (1.0 - vol[..., 3:4]) * img
        return img

    if engine == "auto" and _state.get("force_cpu"):  # tests: the path of machines without a GPU
        engine = "cpu"
    if engine in ("auto", "gpu"):
        from ..gpu_draw.context import GPUUnavailable

        try:
            return run_with_gpu(lambda: draw_all(render_volume_gpu)), "gpu"
        except GPUUnavailable as e:
            if engine == "gpu":
                raise
            print(f"[tetra_convexify] no GPU context for the final render ({e}); using the exact CPU renderer")
    return draw_all(render_volume_cpu), "cpu"


def finish_frame(scene) -> dict:
    """Composite the volumes into this frame's render (see the module docstring); returns
    what was done (for tests and the console)."""
    from .legend_render import composite_legend

    obs = volume_objects(scene)
    if not obs:
        return {}
    W, H = render_size(scene)
    camera = scene_camera(scene, W, H)
    clock = [time.perf_counter()]

    def lap():
        clock.append(time.perf_counter())
        return round(clock[-1] - clock[-2], 4)

    red = _state.get("redirect")
    combined, depth = read_passes(scene, red, _state["before"])
    if combined.shape[:2] != (H, W):
        raise ValueError(f"render result is {combined.shape[1]} x {combined.shape[0]}, expected {W} x {H} (border renders are not supported)")
    if depth is None:
        print("[tetra_convexify] the render has no depth pass: the volume is not clipped by opaque geometry")
    else:
        depth = np.where(depth >= 0.99e10, np.inf, depth.astype(np.float64))  # background
    t_read = lap()
    img, engine = composite_volumes(scene, combined, depth, camera)
    t_volume = lap()
    img = composite_legend(scene, obs, img)
    t_legend = lap()
    store_result_image(img)
    if red is not None:  # write where the user's settings say, as the engine would have
        saved = output_settings(scene)
        apply_output_settings(scene, red["user"])
        try:
            path = scene.render.frame_path(frame=scene.frame_current)
            os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
            bpy.data.images[RESULT_IMAGE].save_render(path, scene=scene)
        finally:
            apply_output_settings(scene, saved)
        t_write = lap()
        info = {"frame": scene.frame_current, "engine": engine, "volumes": [o.name for o in obs], "file": path,
                "seconds": clock[-1] - clock[0], "read_s": t_read, "volume_s": t_volume, "legend_s": t_legend,
                "write_s": t_write, "command_line": True}
        _state.setdefault("log", []).append(info)
        return info
    path = written_file(scene, _state["before"])
    if path is not None:
        if scene.render.image_settings.media_type == "VIDEO":
            print(f"[tetra_convexify] {path}: video output cannot be rewritten; render images and encode them")
            path = None
        else:
            bpy.data.images[RESULT_IMAGE].save_render(path, scene=scene)
    t_write = lap()
    info = {"frame": scene.frame_current, "engine": engine, "volumes": [o.name for o in obs], "file": path,
            "seconds": clock[-1] - clock[0], "read_s": t_read, "volume_s": t_volume, "legend_s": t_legend,
            "write_s": t_write}
    _state.setdefault("log", []).append(info)
    return info


# ---------------------------------------------------------------------------- handlers
def _prepare(scene):
    """Before a render: depth passes on, the volumes' boundary surfaces hidden."""
    restore = _state["restore"]
    obs = volume_objects(scene)
    if not obs:
        return
    for vl in scene.view_layers:
        if vl.use and not vl.use_pass_z:
            vl.use_pass_z = True
            restore.append((vl, "use_pass_z", False))
    for ob in obs:
        if not ob.hide_render:
            ob["tetra_hidden_for_render"] = 1
            ob.hide_render = True
            restore.append((ob, "hide_render", False))
    red = redirect_output(scene)
    if red is not None:
        _state["redirect"] = red


def _restore(*_args):
    for target, attr, value in reversed(_state["restore"]):
        try:
            setattr(target, attr, value)
            if attr == "hide_render" and "tetra_hidden_for_render" in target:
                del target["tetra_hidden_for_render"]
        except ReferenceError:  # removed meanwhile
            pass
    _state["restore"].clear()
    _state["renderers"].clear()
    if "redirect" in _state:
        red = _state.pop("redirect")
        sc = bpy.data.scenes.get(red["scene"])
        if sc is not None:
            end_redirect(sc, red)


@persistent
def _on_render_init(scene, *_):
    if scene.name == PASS_SCENE:
        return
    try:
        _prepare(scene)
    except Exception:
        traceback.print_exc()


@persistent
def _on_render_pre(scene, *_):
    if scene.name != PASS_SCENE:
        _state["before"] = output_candidates(scene)


@persistent
def _on_render_post(scene, *_):
    if scene.name == PASS_SCENE or not volume_objects(scene):
        return
    if not bpy.app.background:
        return  # the UI renders in a job thread: finished on the main thread when done
    try:
        if hasattr(scene, "frame_set"):
            scene.frame_set(scene.frame_current)  # originals follow this frame's animation
        info = finish_frame(scene)
        print(f"[tetra_convexify] frame {info.get('frame')}: volume composited ({info.get('engine')}, "
              f"{info.get('seconds', 0):.2f} s){' -> ' + info['file'] if info.get('file') else ''}")
    except Exception as e:
        print(f"[tetra_convexify] the volume could not be added to the render: {type(e).__name__}: {e}")
        traceback.print_exc()


def _finish_in_ui(scene_name, cancelled):
    scene = bpy.data.scenes.get(scene_name)
    if scene is None or cancelled:
        _restore()
        return None
    try:
        finish_frame(scene)
        im = bpy.data.images.get(RESULT_IMAGE)
        for win in bpy.context.window_manager.windows:
            for area in win.screen.areas:
                if area.type == "IMAGE_EDITOR" and area.spaces.active.image is not None \
                        and area.spaces.active.image.type == "RENDER_RESULT":
                    area.spaces.active.image = im
    except Exception as e:
        print(f"[tetra_convexify] the volume could not be added to the render: {type(e).__name__}: {e}")
    _restore()
    return None


def _done(scene, cancelled):
    if scene.name == PASS_SCENE:
        return
    if bpy.app.background:
        _restore()
    else:  # UI: the last frame is finished on the main thread (a one-shot timer)
        name = scene.name
        bpy.app.timers.register(lambda: _finish_in_ui(name, cancelled), first_interval=0.0)


@persistent
def _on_render_complete(scene, *_):
    _done(scene, False)


@persistent
def _on_render_cancel(scene, *_):
    _done(scene, True)


HANDLERS = (("render_init", _on_render_init), ("render_pre", _on_render_pre), ("render_post", _on_render_post),
            ("render_complete", _on_render_complete), ("render_cancel", _on_render_cancel))
def register():
    from . import gpu_pass

    gpu_pass.register()
    for name, fn in HANDLERS:
        lst = getattr(bpy.app.handlers, name)
        if fn not in lst:
            lst.append(fn)


def unregister():
    for name, fn in HANDLERS:
        lst = getattr(bpy.app.handlers, name)
        if fn in lst:
            lst.remove(fn)
    from . import gpu_pass

    gpu_pass.unregister()
