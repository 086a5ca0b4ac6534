"""Add > Tetrahedral Sample: generated demo meshes, so the tool can be tried without files."""
from __future__ import annotations

import bpy
from bpy.props import EnumProperty, IntProperty

from .tetra_object import select_only
from .tetra_object import create_object
from .safety import reported

SAMPLE_ITEMS = [
    ("gears", "Gear pair", "Two interleaving gears with slanted teeth: concave and disconnected"),
    ("blunt_fin", "Blunt fin", "Curvilinear flow domain around a fin on a plate"),
    ("cavity_sphere", "Cavity sphere", "Sphere shell with an internal cavity, molecule-like field"),
    ("tunnel_block", "Block with tunnels", "A block with tunnels through it (genus > 0)"),
    ("pinwheel_bars", "Pinwheel bars", "Three long bars that occlude each other cyclically"),
    ("oring_seam", "O-grid with seam", "Ring whose seam vertices are duplicated with misaligned diagonals"),
]


class TETRA_OT_add_sample(bpy.types.Operator):
    """Add a generated tetrahedral sample mesh"""

    bl_idname = "tetra.add_sample"
    bl_label = "Tetrahedral Sample"
    bl_options = {"REGISTER", "UNDO"}

    sample: EnumProperty(name="Sample", description="Which sample mesh to generate", items=SAMPLE_ITEMS, default="gears")
    size: IntProperty(name="Size", description="Resolution of the sample (0: its default); tets grow roughly with the cube of it", default=0, min=0, max=200)

    @reported
    def execute(self, context):
        from ..sample_scenes.generators import make_sample

        try:
            mesh = make_sample(self.sample, self.size or None)
        except Exception as e:
            self.report({"ERROR"}, f"Could not generate {self.sample}: {e}")
            return {"CANCELLED"}
        ob = create_object(context, mesh, self.sample)
        select_only(context, [ob])
        self.report({"INFO"}, f"Added {self.sample}: {mesh.n_tets:,} tets")
        return {"FINISHED"}


def menu_add(self, context):
    self.layout.operator_menu_enum(TETRA_OT_add_sample.bl_idname, "sample", text="Tetrahedral Sample", icon="MESH_ICOSPHERE")


CLASSES = (TETRA_OT_add_sample,)


_register, _unregister = bpy.utils.register_classes_factory(CLASSES)


def register():
    _register()
    bpy.types.VIEW3D_MT_add.append(menu_add)


def unregister():
    bpy.types.VIEW3D_MT_add.remove(menu_add)
    _unregister()
