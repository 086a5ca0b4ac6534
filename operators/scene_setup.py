"""Apply a sample_scenes.views preset to a tetrahedral object in the current scene: colour
ramp, range, density, light and a camera framing it (used by ./run scenes and ./run demo)."""
from __future__ import annotations

import math

import bpy
import numpy as np
from mathutils import Matrix, Vector

from ..sample_scenes import views
from . import storage, tf_ops


def set_ramp(ob, ramp):
    """Colour ramp elements from [x, r, g, b, relative density] rows (alpha = density)."""
    r = np.asarray(ramp, dtype=float)
    tf_ops.set_ramp(tf_ops.ensure_ramp_texture(ob), r[:, 0], r[:, 1:4], r[:, 4])


def add_camera(cam_settings):
    """A Blender camera equal to core.camera's (vertical fov, eye, target, up)."""
    eye, target, up = (Vector(cam_settings[k]) for k in ("eye", "target", "up"))
    f = (target - eye).normalized()
    r = f.cross(up).normalized()
    u = r.cross(f)
    data = bpy.data.cameras.new("Camera")
    data.sensor_fit = "VERTICAL"  # core.camera's fov is vertical
    data.angle_y = math.radians(cam_settings["fov_deg"])
    data.clip_start = max(1e-4, 0.01 * (target - eye).length)
    data.clip_end = 100.0 * (target - eye).length
    cam = bpy.data.objects.new("Camera", data)
    bpy.context.scene.collection.objects.link(cam)
    # Blender cameras look down their local -Z with +Y up.
    rot = Matrix((r, u, -f)).transposed()
    cam.matrix_world = Matrix.Translation(eye) @ rot.to_4x4()
    bpy.context.scene.camera = cam
    return cam


def apply_view_preset(ob, name: str, width: int, height: int, camera: bool = True) -> dict:
    """Set the object's field, transfer function and light from preset ``name`` and (by
    default) add a camera framing it; returns the plain settings used."""
    mesh = storage.load_mesh(ob.data)
    st = views.scene_settings(mesh, name, width, height)
    s = ob.tetra
    s.field = st["field"]
    set_ramp(ob, st["ramp"])
    s.range_min, s.range_max = st["range"]
    s.density = st["density"]
    li = st["light"]
    s.ambient, s.diffuse, s.specular, s.spec_exponent = li["ambient"], li["diffuse"], li["specular"], li["exponent"]
    if li["direction"] is None:
        s.light_mode = "headlight"
    else:
        s.light_mode, s.light_direction = "fixed", li["direction"]
    s.render_width, s.render_height = width, height
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = width, height
    if camera:
        add_camera(st["camera"])
    return st
