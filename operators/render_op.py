"""Render volume to image: the viewport's GPU path drawn offscreen from the scene camera,
written as PNG (8-bit sRGB) or EXR (linear float, premultiplied)."""
from __future__ import annotations

import os

import bpy
import numpy as np

from .storage import NeedsActiveTetra, active_tetra
from .safety import reported


def camera_from_blender(cam_ob, width: int, height: int, pixel_aspect: float = 1.0):
    """core.camera.Camera matching a Blender camera object (sensor fit, lens, shift,
    orthographic scale)."""
    from ..core.camera import camera_from_blender_params

    d = cam_ob.data
    if d.type not in ("PERSP", "ORTHO"):
        raise ValueError(f"camera {cam_ob.name!r}: {d.type} cameras are not supported (perspective or orthographic)")
    return camera_from_blender_params(
        np.array(cam_ob.matrix_world, dtype=np.float64), width, height, ortho=d.type == "ORTHO", lens=d.lens,
        sensor_width=d.sensor_width, sensor_height=d.sensor_height, sensor_fit=d.sensor_fit,
        ortho_scale=d.ortho_scale, shift_x=d.shift_x, shift_y=d.shift_y, pixel_aspect=pixel_aspect)


def world_mesh(mesh, matrix):
    """The tet mesh with the object transform applied (orientation kept positive)."""
    from ..core.mesh.tetmesh import TetMesh

    m = np.asarray(matrix, dtype=np.float64)
    if np.allclose(m, np.eye(4)):
        return mesh
    pts = mesh.points @ m[:3, :3].T + m[:3, 3]
    tets = mesh.tets if np.linalg.det(m[:3, :3]) > 0 else mesh.tets[:, [0, 1, 3, 2]]
    return TetMesh(pts, tets, mesh.point_data, mesh.cell_data, cell_ids=mesh.cell_ids, source=mesh.source)


def render_object(ob, camera):
    """(H, W, 4) premultiplied linear RGBA of the object's volume seen by ``camera``."""
    from ..gpu_draw.offscreen import render_offscreen
    from .volume_source import display_mesh, object_camera_sort, object_field, object_table, object_world_light

    mesh = display_mesh(ob)
    res, m = object_camera_sort(ob, camera)
    light = object_world_light(ob, m)
    return render_offscreen(world_mesh(mesh, m), camera, object_table(ob), res.order, res.group_spans,
                            light=light, field=object_field(ob, mesh), interpolate_cells=bool(ob.tetra.interpolate_cells))


class TETRA_OT_render_image(NeedsActiveTetra, bpy.types.Operator):
    """Render the active tetrahedral object's volume from the scene camera into an image file (PNG or EXR)"""

    bl_idname = "tetra.render_image"
    bl_label = "Render Volume to Image"

    filepath: bpy.props.StringProperty(name="File", description="Output image (.png or .exr); empty: the object's Output setting", default="", subtype="FILE_PATH")

    @reported
    def execute(self, context):
        from ..core.image_io import write_image
        from ..gpu_draw.context import GPUUnavailable

        ob = active_tetra(context)
        s = ob.tetra
        cam = context.scene.camera
        if cam is None:
            self.report({"ERROR"}, "The scene has no camera: add one and aim it at the mesh")
            return {"CANCELLED"}
        path = bpy.path.abspath(self.filepath or s.render_path)
        if not path.lower().endswith((".png", ".exr")):
            self.report({"ERROR"}, f"{path}: output must end in .png or .exr")
            return {"CANCELLED"}
        try:
            camera = camera_from_blender(cam, int(s.render_width), int(s.render_height))
            rgba = render_object(ob, camera)
            os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
            write_image(path, rgba)
        except GPUUnavailable as e:
            self.report({"ERROR"}, f"No GPU drawing available: {e}")
            return {"CANCELLED"}
        except Exception as e:  # status bar, never a traceback
            self.report({"ERROR"}, f"Render failed: {type(e).__name__}: {e}")
            return {"CANCELLED"}
        from .volume_source import last_sort_info

        info = last_sort_info(ob) or {}
        self.report({"INFO"}, f"Wrote {path} ({s.render_width}x{s.render_height}, sort {info.get('sort_ms', 0):.1f} ms)")
        return {"FINISHED"}


CLASSES = (TETRA_OT_render_image,)

register, unregister = bpy.utils.register_classes_factory(CLASSES)
