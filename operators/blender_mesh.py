"""The one place that builds Blender meshes from numpy arrays (no Python loop per vertex)."""
from __future__ import annotations

import bpy
import numpy as np


def triangle_mesh(name: str, verts: np.ndarray, tris: np.ndarray, point_attributes: dict | None = None,
                  validate: bool = False) -> bpy.types.Mesh:
    """A Blender mesh of triangles ``tris`` (t, 3) over ``verts`` (n, 3), with optional float
    point attributes {name: (n,) values} (names cut to Blender's 63 characters)."""
    verts = np.asarray(verts, dtype=np.float32).reshape(-1, 3)
    tris = np.asarray(tris, dtype=np.int32).reshape(-1, 3)
    me = bpy.data.meshes.new(name)
    me.vertices.add(len(verts))
    me.vertices.foreach_set("co", verts.ravel())
    me.loops.add(tris.size)
    me.loops.foreach_set("vertex_index", tris.ravel())
    me.polygons.add(len(tris))
    me.polygons.foreach_set("loop_start", np.arange(0, tris.size, 3, dtype=np.int32))
    me.polygons.foreach_set("loop_total", np.full(len(tris), 3, dtype=np.int32))
    for key, values in (point_attributes or {}).items():
        attr = me.attributes.new(name=key[:63], type="FLOAT", domain="POINT")
        attr.data.foreach_set("value", np.asarray(values, dtype=np.float32))
    me.update(calc_edges=True)
    if validate:
        me.validate(clean_customdata=False)
    return me
