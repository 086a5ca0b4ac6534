"""File > Import > Tetrahedral Mesh, and drag and drop onto the 3D viewport."""
from __future__ import annotations

import os
import warnings

import bpy
from bpy.props import BoolProperty, CollectionProperty, EnumProperty, StringProperty
from bpy_extras.io_utils import ImportHelper

from ..core.errors import MeshError
from ..core.mesh.readers import SUPPORTED_EXTENSIONS, MeshWarning, read_mesh
from .tetra_object import create_object, create_or_nothing, select_only
from .safety import reported

GLOB = ";".join(f"*{e}" for e in SUPPORTED_EXTENSIONS + (".pvd", ".series"))


def _one_line(text) -> str:
    return str(text).replace("\n", "\\n").replace("\r", "\\r")


class IMPORT_MESH_OT_tetra(bpy.types.Operator, ImportHelper):
    """Import a tetrahedral mesh (.vtk .vtu .msh .mesh .node .off); hexahedra, wedges and pyramids are split into tets"""

    bl_idname = "import_mesh.tetra"
    bl_label = "Import Tetrahedral Mesh"
    bl_options = {"REGISTER", "UNDO", "PRESET"}

    filter_glob: StringProperty(default=GLOB, options={"HIDDEN"})
    files: CollectionProperty(type=bpy.types.OperatorFileListElement, options={"HIDDEN", "SKIP_SAVE"})
    directory: StringProperty(subtype="DIR_PATH", options={"HIDDEN", "SKIP_SAVE"})
    field: StringProperty(name="Scalar field", description="Point field shown by the volume (empty: the first field in the file)", default="")
    sequence: BoolProperty(name="Sequence", description="Import the numbered files next to this one (name_0001.vtu, name.0002.vtk, ...) as one time series; .pvd and .series files always are", default=False)
    series_storage: EnumProperty(name="Series data", description="Where the .blend finds the steps of a series",
                                 items=[("PACKED", "Pack into .blend", "Copy every step into the .blend: self-contained, renders on any machine"),
                                        ("RELATIVE", "Relative paths", "Keep the step files next to the .blend and read them when needed (small .blend)")],
                                 default="PACKED")

    def invoke(self, context, event):
        # a drop onto the viewport (IO_FH_tetra) sets the path: confirm the options in a
        # popup; from the menu, the file browser
        return self.invoke_popup(context)

    @reported
    def execute(self, context):
        paths = [os.path.join(self.directory, f.name) for f in self.files if f.name] if self.files and self.directory else [self.filepath]
        series = [p for p in paths if _wants_series(self, p)]
        paths = [p for p in paths if p not in series]
        wm = context.window_manager
        wm.progress_begin(0, 100)
        imported = []
        try:
            step = 100 / max(len(paths), 1)
            for k, path in enumerate(paths):
                wm.progress_update(int(k * step))  # reading takes most of a file's time
                try:
                    with warnings.catch_warnings(record=True) as caught:
                        warnings.simplefilter("always", MeshWarning)
                        mesh = read_mesh(path, field=self.field or None)
                except MeshError as e:
                    self.report({"ERROR"}, _one_line(e))
                    continue
                except Exception as e:  # never a traceback in the UI
                    self.report({"ERROR"}, _one_line(f"{path}: could not import: {type(e).__name__}: {e}"))
                    continue
                for w in caught:
                    if issubclass(w.category, MeshWarning):
                        self.report({"WARNING"}, _one_line(w.message))
                wm.progress_update(int((k + 0.7) * step))
                name = os.path.splitext(os.path.basename(path))[0]
                try:
                    ob = create_or_nothing(create_object, context, mesh, name, self.field or None)
                except Exception as e:  # the scene stays as it was
                    self.report({"ERROR"}, _one_line(f"{path}: could not import: {type(e).__name__}: {e}"))
                    continue
                imported.append(ob)
                extra = []
                if mesh.reoriented:
                    extra.append(f"{mesh.reoriented} re-oriented")
                if mesh.dropped:
                    extra.append(f"{mesh.dropped} zero-volume dropped")
                self.report({"INFO"}, f"Imported {name}: {mesh.n_points} points, {mesh.n_tets} tets, "
                                      f"{len(mesh.boundary_faces)} boundary faces" + (f" ({', '.join(extra)})" if extra else ""))
        finally:
            wm.progress_end()
        loading = False
        if series:  # inline in background; else a modal operator reads them and makes the objects
            obs = _import_series(self, context, series)
            loading = obs is None
            imported += obs or []
        if not imported:
            return {"FINISHED"} if loading else {"CANCELLED"}
        select_only(context, imported)
        return {"FINISHED"}


def _wants_series(op, path) -> bool:
    from ..core.mesh.series import is_series_file

    return bool(op.sequence) or is_series_file(path)


def _import_series(op, context, paths):
    """The series among the imported files, one object each (operators/series_import.py):
    the objects, or None while a modal operator reads them; errors as reports."""
    from ..core.mesh.series import Series
    from .series_import import load_series

    jobs, seen = [], set()
    for path in paths:
        try:  # discovery only: no step is read yet
            s = Series.open(path, sequence=bool(op.sequence))
            steps = tuple(str(st.path) for st in s.steps)
            if steps not in seen:  # several files of one numbered sequence: one series
                seen.add(steps)
                jobs.append((path, s, op.series_storage == "PACKED"))
        except MeshError as e:
            op.report({"ERROR"}, str(e))
        except Exception as e:  # never a traceback in the UI
            op.report({"ERROR"}, f"{path}: could not import the series: {type(e).__name__}: {e}")
    if not jobs:
        return []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MeshWarning)
        return load_series(op, context, jobs, op.field or None)


class IO_FH_tetra(bpy.types.FileHandler):
    bl_idname = "IO_FH_tetra"
    bl_label = "Tetrahedral Mesh"
    bl_import_operator = "import_mesh.tetra"
    bl_file_extensions = ";".join(SUPPORTED_EXTENSIONS + (".pvd", ".series"))

    @classmethod
    def poll_drop(cls, context):
        return context.area is not None and context.area.type == "VIEW_3D"


def menu_import(self, context):
    self.layout.operator(IMPORT_MESH_OT_tetra.bl_idname, text="Tetrahedral Mesh (.vtu .vtk .msh .mesh .node .off)")


CLASSES = (IMPORT_MESH_OT_tetra, IO_FH_tetra)


_register, _unregister = bpy.utils.register_classes_factory(CLASSES)


def register():
    _register()
    bpy.types.TOPBAR_MT_file_import.append(menu_import)


def unregister():
    bpy.types.TOPBAR_MT_file_import.remove(menu_import)
    _unregister()
