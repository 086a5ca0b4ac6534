"""A GPU context for drawing inside render handlers, where Blender has none active.

Blender gives one to a RenderEngine that sets ``bl_use_gpu_context``: ``run_with_gpu``
registers the tiny internal engine below (only for that moment, so it never appears in the
engine menu), renders a 4 x 4 throw-away scene with it, nested from the handler, and runs
the drawing in its ``render()``. Works in background mode without a
display (Mesa llvmpipe through EGL here). Where a context is active the function runs
directly.
"""
from __future__ import annotations

import bpy

PASS_SCENE = "tetra_gpu_pass"
_job: dict = {"fn": None, "result": None}


class TETRA_RE_gpu_pass(bpy.types.RenderEngine):
    """Internal: runs the volume drawing of a final render with a GPU context."""

    bl_idname = "TETRA_GPU_PASS"
    bl_label = "Tetra GPU pass (internal)"
    bl_use_gpu_context = True
    bl_use_preview = False

    def render(self, depsgraph):
        job = _job["fn"]
        if job is None:
            return
        try:
            _job["result"] = ("ok", job())
        except Exception as e:  # handed back to the caller, raised there
            _job["result"] = ("error", e)


def _gpu_active() -> bool:
    try:
        import gpu

        gpu.types.GPUOffScreen(4, 4).free()
        return True
    except Exception:
        return False


def _pass_scene():
    sc = bpy.data.scenes.get(PASS_SCENE)
    if sc is None:
        sc = bpy.data.scenes.new(PASS_SCENE)
        cam = bpy.data.objects.new(PASS_SCENE, bpy.data.cameras.new(PASS_SCENE))
        sc.collection.objects.link(cam)
        sc.camera = cam
        sc.render.resolution_x = sc.render.resolution_y = 4
        sc.render.resolution_percentage = 100
        sc.use_fake_user = False
    sc.render.engine = TETRA_RE_gpu_pass.bl_idname
    return sc


def _drop_pass_scene():
    sc = bpy.data.scenes.get(PASS_SCENE)
    if sc is not None:
        cam = sc.camera
        data = cam.data if cam is not None else None
        bpy.data.scenes.remove(sc)
        if cam is not None:
            bpy.data.objects.remove(cam)
        if data is not None:
            bpy.data.cameras.remove(data)


def run_with_gpu(fn):
    """fn() with an active GPU context: directly when one is active, else inside a nested
    render of the internal GPU engine. Raises GPUUnavailable when neither works."""
    from ..gpu_draw.context import GPUUnavailable

    if _gpu_active():
        return fn()
    # Registered only for the nested render, so that it never shows in the engine menu.
    registered = TETRA_RE_gpu_pass.is_registered
    if not registered:
        bpy.utils.register_class(TETRA_RE_gpu_pass)
    _job["fn"], _job["result"] = fn, None
    try:
        sc = _pass_scene()
        bpy.ops.render.render(scene=sc.name)
    except Exception as e:
        raise GPUUnavailable(f"nested GPU render failed: {e}") from e
    finally:
        _job["fn"] = None
        _drop_pass_scene()
        if not registered:
            bpy.utils.unregister_class(TETRA_RE_gpu_pass)
    res, _job["result"] = _job["result"], None
    if res is None:
        raise GPUUnavailable("the GPU pass engine did not run")
    if res[0] == "error":
        raise res[1]
    return res[1]


def register():
    pass  # the engine is registered only while run_with_gpu needs it


def unregister():
    if TETRA_RE_gpu_pass.is_registered:
        bpy.utils.unregister_class(TETRA_RE_gpu_pass)
