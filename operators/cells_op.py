"""Show or hide the imaginary cells as a collection of mesh objects (one per cell)."""
from __future__ import annotations

import colorsys

import bpy
import numpy as np

from .blender_mesh import triangle_mesh
from . import storage
from .storage import NeedsConvexification, active_tetra
from .safety import reported

COLLECTION_SUFFIX = " imaginary cells"


def cells_collection(ob, create=False):
    name = ob.name + COLLECTION_SUFFIX
    coll = bpy.data.collections.get(name)
    if coll is None and create:
        coll = bpy.data.collections.new(name)
        bpy.context.scene.collection.children.link(coll)
    return coll


def _cell_material():
    """One shared material colouring each cell by its object colour."""
    mat = bpy.data.materials.get("Tetra imaginary cell")
    if mat is None:
        mat = bpy.data.materials.new("Tetra imaginary cell")
        mat.use_nodes = True
        nt = mat.node_tree
        bsdf = next(n for n in nt.nodes if n.type == "BSDF_PRINCIPLED")
        info = nt.nodes.new("ShaderNodeObjectInfo")
        nt.links.new(info.outputs["Color"], bsdf.inputs["Base Color"])
        bsdf.inputs["Alpha"].default_value = 0.6
        mat.diffuse_color = (0.8, 0.8, 0.8, 0.6)
    return mat


def apply_explode(ob):
    """Move each cell object away from the mesh centre by the object's explode factor."""
    coll = cells_collection(ob)
    if coll is None:
        return
    f = float(ob.tetra.explode)
    for c in coll.objects:
        off = c.get("tetra_offset")
        if off is not None:
            c.location = [f * v for v in off]


class TETRA_OT_show_cells(NeedsConvexification, bpy.types.Operator):
    """Build a collection with one mesh object per imaginary cell (distinct colours), to inspect the convexification"""

    bl_idname = "tetra.show_cells"
    bl_label = "Show Imaginary Cells"
    bl_options = {"REGISTER", "UNDO"}

    @reported
    def execute(self, context):
        from ..core.convexify.export import cell_meshes

        ob = active_tetra(context)
        conv = storage.load_convexification(ob.data)
        old = cells_collection(ob)
        if old is not None:
            _remove_collection(old)
        coll = cells_collection(ob, create=True)
        mat = _cell_material()
        centre = storage.load_mesh(ob.data).bounds.mean(axis=0)
        meshes = cell_meshes(conv)
        golden = 0.61803398875
        for i, tm in enumerate(meshes):
            verts, tris = np.asarray(tm.vertices), np.asarray(tm.faces)
            me = triangle_mesh(f"{ob.name} cell {i}", verts, tris)
            me.materials.append(mat)
            c = bpy.data.objects.new(me.name, me)
            c.color = (*colorsys.hsv_to_rgb((i * golden) % 1.0, 0.65, 0.95), 1.0)
            c.parent = ob
            c["tetra_offset"] = list(np.asarray(verts).mean(axis=0) - centre)
            coll.objects.link(c)
        apply_explode(ob)
        self.report({"INFO"}, f"{len(meshes)} imaginary cells in collection {coll.name!r}")
        return {"FINISHED"}


def _remove_collection(coll):
    for c in list(coll.objects):
        me = c.data
        bpy.data.objects.remove(c)
        if me is not None and me.users == 0:
            bpy.data.meshes.remove(me)
    bpy.data.collections.remove(coll)


class TETRA_OT_hide_cells(bpy.types.Operator):
    """Remove the imaginary-cell collection of the active object"""

    bl_idname = "tetra.hide_cells"
    bl_label = "Hide Imaginary Cells"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        ob = active_tetra(context)
        return ob is not None and cells_collection(ob) is not None

    @reported
    def execute(self, context):
        _remove_collection(cells_collection(active_tetra(context)))
        return {"FINISHED"}


CLASSES = (TETRA_OT_show_cells, TETRA_OT_hide_cells)

register, unregister = bpy.utils.register_classes_factory(CLASSES)
