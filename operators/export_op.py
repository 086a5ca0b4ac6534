"""Export the exterior volume (the imaginary cells) as OBJ, PLY, STL or glTF."""
from __future__ import annotations

import bpy
from bpy.props import EnumProperty, StringProperty
from bpy_extras.io_utils import ExportHelper

from . import storage
from .storage import NeedsConvexification, active_tetra
from .safety import reported

FORMATS = [(".glb", "glTF binary (.glb)", "One node per cell"), (".gltf", "glTF (.gltf)", "One node per cell"),
           (".obj", "Wavefront (.obj)", "One object per cell"), (".ply", "PLY (.ply)", "All cells in one file"),
           (".stl", "STL (.stl)", "All cells in one file")]


class TETRA_OT_export_exterior(NeedsConvexification, bpy.types.Operator, ExportHelper):
    """Write the imaginary cells (the exterior volume split into convex pieces) to a file, each cell a separate body"""

    bl_idname = "tetra.export_exterior"
    bl_label = "Export Exterior Volume"

    filename_ext = ".glb"
    filter_glob: StringProperty(default="*.glb;*.gltf;*.obj;*.ply;*.stl", options={"HIDDEN"})
    file_format: EnumProperty(name="Format", description="File format of the exported cells", items=FORMATS, default=".glb")

    def check(self, context):
        self.filename_ext = self.file_format
        return super().check(context)

    @reported
    def execute(self, context):
        from ..core.convexify.export import export_cells

        ob = active_tetra(context)
        conv = storage.load_convexification(ob.data)
        path = bpy.path.abspath(self.filepath)
        try:
            export_cells(conv, path)
        except Exception as e:  # status bar, never a traceback
            self.report({"ERROR"}, f"{path}: export failed: {type(e).__name__}: {e}")
            return {"CANCELLED"}
        self.report({"INFO"}, f"Wrote {conv.stats()['imaginary_cells']} imaginary cells to {path}")
        return {"FINISHED"}


CLASSES = (TETRA_OT_export_exterior,)

register, unregister = bpy.utils.register_classes_factory(CLASSES)
