"""The Tetra tab of the 3D viewport sidebar."""
from __future__ import annotations

import bpy

from ..core import native
from . import storage


_tetra = storage.active_tetra


def _last_peel(ob) -> dict:
    """The viewport's last depth-peeling figures for ``ob`` (empty without a drawn volume)."""
    try:
        from ..gpu_draw import registry
    except ImportError:
        return {}
    src = registry.get_source(ob.name)
    return dict(getattr(src, "last_peel", {}) or {}) if src is not None else {}


class TetraPanel:
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Tetra"


class TetraSubPanel(TetraPanel):
    bl_parent_id = "VIEW3D_PT_tetra"

    @classmethod
    def poll(cls, context):
        return _tetra(context) is not None


class VIEW3D_PT_tetra(TetraPanel, bpy.types.Panel):
    bl_label = "Tetrahedral Mesh"

    def draw(self, context):
        layout = self.layout
        ob = _tetra(context)
        if ob is None:
            layout.label(text="Select a tetrahedral object, or")
            layout.operator("import_mesh.tetra", icon="IMPORT")
            return
        s = ob.tetra
        mesh = storage.load_mesh(ob.data)
        col = layout.column(align=True)
        col.label(text=f"{mesh.n_tets:,} tets, {mesh.n_points:,} points", icon="MESH_ICOSPHERE")
        col.label(text=f"{len(mesh.boundary_faces):,} boundary faces")
        layout.prop(s, "field")
        if s.field in mesh.cell_data:
            layout.prop(s, "interpolate_cells")


class VIEW3D_PT_tetra_convexify(TetraSubPanel, bpy.types.Panel):
    bl_label = "Convexify"

    def draw(self, context):
        layout = self.layout
        ob = _tetra(context)
        s = ob.tetra
        col = layout.column()
        col.prop(s, "exterior")
        row = col.row(align=True)
        row.prop(s, "candidates")
        row.prop(s, "seed")
        col.prop(s, "restarts")
        col.prop(s, "max_elongation")
        col.prop(s, "max_contacts")
        col.operator("tetra.convexify", icon="MOD_SOLIDIFY")
        stats = ob.data.get("tetra_stats")
        box = layout.box()
        if stats is None:
            box.label(text="Not convexified yet: the exact order needs it")
        else:
            box.label(text=f"Imaginary cells: {int(stats.get('imaginary_cells', 0)):,}")
            box.label(text=f"Faces per cell: {float(stats.get('imaginary_faces_mean', 0.0)):.1f}")
            box.label(text=f"Cuts: {int(stats.get('cuts', 0)):,}  ({float(stats.get('seconds', 0.0)):.1f} s)")
            from .volume_source import last_sort_info

            info = last_sort_info(ob)
            if info:
                box.label(text=f"Last sort: {info['sort_ms']:.1f} ms, cyclic groups: {info['cyclic_groups']}")
            box.label(text=native.label())
            peel = _last_peel(ob)
            if peel.get("groups"):
                box.label(text=f"Depth peeling: {peel['layers']} layers, at most {peel['max_group_layers']} per group")
                if peel.get("truncated_groups"):
                    box.label(text=f"{peel['truncated_groups']} group(s) cut off at the layer limit: not exact",
                              icon="ERROR")
            row = layout.row(align=True)
            row.operator("tetra.show_cells", icon="HIDE_OFF")
            row.operator("tetra.hide_cells", icon="HIDE_ON", text="")
            layout.prop(s, "explode", slider=True)
            layout.operator("tetra.export_exterior", icon="EXPORT")


class VIEW3D_PT_tetra_volume(TetraSubPanel, bpy.types.Panel):
    bl_label = "Volume Display"

    def draw_header(self, context):
        self.layout.prop(_tetra(context).tetra, "show_volume", text="")

    def draw(self, context):
        layout = self.layout
        s = _tetra(context).tetra
        layout.prop(s, "sort_method")
        if s.sort_method == "convex" and "tetra_stats" not in _tetra(context).data:
            layout.label(text="Convexify first for the exact order", icon="INFO")
        layout.prop(s, "table_resolution")
        layout.prop(s, "ref_length")


class VIEW3D_PT_tetra_transfer(TetraSubPanel, bpy.types.Panel):
    bl_label = "Transfer Function"

    def draw(self, context):
        layout = self.layout
        s = _tetra(context).tetra
        row = layout.row(align=True)
        row.prop(s, "tf_preset", text="")
        row.operator("tetra.apply_preset", text="Apply")
        if s.tf_texture is not None and s.tf_texture.use_color_ramp:
            layout.template_color_ramp(s.tf_texture, "color_ramp", expand=True)
        else:
            layout.operator("tetra.apply_preset", text="Create colour ramp")
        layout.operator_menu_enum("tetra.apply_colormap", "colormap", text="Colour Map", icon="COLOR")
        row = layout.row(align=True)
        row.operator("tetra.load_transfer_function", text="Load", icon="FILEBROWSER")
        row.operator("tetra.save_transfer_function", text="Save", icon="FILE_TICK")
        row = layout.row(align=True)
        row.prop(s, "range_min")
        row.prop(s, "range_max")
        layout.operator("tetra.fit_range", icon="FULLSCREEN_ENTER")
        layout.prop(s, "density")
        draw_view_transform_hint(layout, context.scene)


def draw_view_transform_hint(layout, scene):
    """Quantitative colours (a colour map's values in the image) need the Standard view
    transform; Filmic/AgX change them."""
    from .tf_file_ops import standard_view

    if not standard_view(scene):
        box = layout.box()
        box.label(text=f"View transform {scene.view_settings.view_transform}: colours differ", icon="ERROR")
        box.label(text="Quantitative images want Standard")
        box.operator("tetra.use_standard_view", icon="COLOR")


class VIEW3D_PT_tetra_legend(TetraSubPanel, bpy.types.Panel):
    bl_label = "Colour Legend"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        L = _tetra(context).tetra_legend
        row = layout.row(align=True)
        row.prop(L, "show_viewport", toggle=True)
        row.prop(L, "show_render", toggle=True)
        col = layout.column()
        col.prop(L, "title")
        col.prop(L, "units")
        row = col.row(align=True)
        row.prop(L, "position", text="")
        row.prop(L, "orientation", text="")
        row = col.row(align=True)
        row.prop(L, "length")
        row.prop(L, "thickness")
        row = col.row(align=True)
        row.prop(L, "ticks")
        row.prop(L, "number_format", text="")
        if L.number_format != "auto":
            col.prop(L, "digits")
        col.prop(L, "slab")


class VIEW3D_PT_tetra_lighting(TetraSubPanel, bpy.types.Panel):
    bl_label = "Lighting"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        s = _tetra(context).tetra
        col = layout.column()
        col.prop(s, "ambient")
        col.prop(s, "diffuse")
        col.prop(s, "specular")
        col.prop(s, "spec_weight_auto")
        row = col.row()
        row.active = not s.spec_weight_auto
        row.prop(s, "spec_weight")
        col.prop(s, "spec_exponent")
        col.prop(s, "light_mode")
        if s.light_mode == "fixed":
            col.prop(s, "light_direction")


class VIEW3D_PT_tetra_render(TetraSubPanel, bpy.types.Panel):
    bl_label = "Render to Image"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        s = _tetra(context).tetra
        layout.prop(s, "render_path")
        row = layout.row(align=True)
        row.prop(s, "render_width")
        row.prop(s, "render_height")
        layout.operator("tetra.render_image", icon="RENDER_STILL")
        layout.label(text="F12 and animations include shown volumes", icon="INFO")
        draw_view_transform_hint(layout, context.scene)


CLASSES = (VIEW3D_PT_tetra, VIEW3D_PT_tetra_convexify, VIEW3D_PT_tetra_volume,
           VIEW3D_PT_tetra_transfer, VIEW3D_PT_tetra_legend, VIEW3D_PT_tetra_lighting, VIEW3D_PT_tetra_render)

register, unregister = bpy.utils.register_classes_factory(CLASSES)
