"""Blender operators, properties and panels (everything here may import bpy)."""
from . import (cells_op, convexify_op, export_op, final_render, import_mesh, legend_render, panels, preferences,
               properties, render_op, samples_op, series, series_import, tf_file_ops, tf_ops, volume_source)

_MODULES = (preferences, properties, import_mesh, convexify_op, cells_op, export_op, tf_ops,
            tf_file_ops, legend_render, render_op, final_render, samples_op, volume_source, panels, series, series_import)


def register():
    for m in _MODULES:
        m.register()


def unregister():
    for m in reversed(_MODULES):
        m.unregister()
