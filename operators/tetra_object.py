"""The Blender object of a TetMesh: its boundary surface with every field as an attribute,
the tet mesh stored in the .blend, and settings from the add-on's defaults. Used by the
importer, the samples and time series."""
from __future__ import annotations

import bpy
import numpy as np

from . import storage
from .blender_mesh import triangle_mesh


def surface_mesh(name: str, mesh) -> bpy.types.Mesh:
    """A Blender mesh of the boundary surface with every point field as a float attribute."""
    used, inverse = np.unique(mesh.boundary_faces, return_inverse=True)
    me = triangle_mesh(name, mesh.points[used], inverse.reshape(-1, 3),
                       {k: v[used] for k, v in mesh.point_data.items()}, validate=True)
    cell_attributes(me, mesh)
    return me


def create_object(context, mesh, name: str, field: str | None = None) -> bpy.types.Object:
    me = surface_mesh(name, mesh)
    storage.store_mesh(me, mesh)
    ob = bpy.data.objects.new(name, me)
    context.collection.objects.link(ob)
    s = ob.tetra
    s.is_tetra = True
    from . import preferences

    prefs = preferences.get(context)
    if prefs is not None:  # new objects start from the add-on's defaults
        s.candidates, s.table_resolution = prefs.candidates, prefs.table_resolution
    if mesh.field_names:
        s.field = field if field in mesh.field_names else mesh.field_names[0]
        lo, hi = mesh.field_range(s.field)
        s.range_min, s.range_max = lo, hi if hi > lo else lo + 1.0
    diag = float(np.linalg.norm(mesh.bounds[1] - mesh.bounds[0]))
    s.density = 4.0 / max(diag, 1e-12)  # about e^-4 through the whole mesh at full density
    return ob


def create_or_nothing(make, *args):
    """``make(*args)`` (a function that adds an object), or on failure remove whatever it
    had added to bpy.data and re-raise: a failed import leaves no half-made object."""
    before_meshes, before_objects = set(bpy.data.meshes), set(bpy.data.objects)
    try:
        return make(*args)
    except Exception:
        for ob in set(bpy.data.objects) - before_objects:
            bpy.data.objects.remove(ob)
        for me in set(bpy.data.meshes) - before_meshes:
            bpy.data.meshes.remove(me)
        raise


def cell_attributes(me, mesh):
    """Cell fields on the boundary faces (each face shows its tet's value)."""
    for fname, values in mesh.cell_data.items():
        attr = me.attributes.new(name=fname[:63], type="FLOAT", domain="FACE")
        attr.data.foreach_set("value", values[mesh.boundary_tet].astype(np.float32))


def select_only(context, objects):
    """Select exactly ``objects`` and make the last one active."""
    for ob in context.view_layer.objects.selected:
        ob.select_set(False)
    for ob in objects:
        ob.select_set(True)
    context.view_layer.objects.active = objects[-1]
