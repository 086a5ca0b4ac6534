"""The Tetra sidebar in background Blender, with the extension installed from the zip:
every panel draws in every state (checked against the real RNA: each drawn property and
operator must exist), and each operator of the panel runs on a sample and leaves the data
it promises."""
import json

import numpy as np
import pytest

from blender_harness import blender_zip, run_in_blender  # noqa: F401

pytestmark = pytest.mark.blender

UI_SCRIPT = r'''
import json, os, sys
import numpy as np

out_dir = ARGS[0]
problems = []
storage = sys.modules[ADDON + ".operators.storage"]
panels = sys.modules[ADDON + ".operators.panels"]
registry = sys.modules[ADDON + ".gpu_draw.registry"]


class Layout:
    """Records what a panel draws and checks it against the RNA, like Blender would."""
    def __init__(self, log):
        self.log = log
    def __getattr__(self, name):  # enabled, active, alert, use_property_split, ...
        if name.startswith("template_"):
            def template(data, prop, **kw):
                self._check(data, prop)
            return template
        raise AttributeError(name)
    def _check(self, data, prop):
        if data is None or prop not in data.bl_rna.properties:
            problems.append(f"draws missing property {prop!r} of {data!r}")
        self.log.append(("prop", prop))
    def prop(self, data, prop, **kw):
        self._check(data, prop)
    def operator(self, idname, **kw):
        mod, name = idname.split(".")
        if not hasattr(getattr(bpy.ops, mod), name):
            problems.append(f"draws missing operator {idname}")
        self.log.append(("operator", idname))
    def operator_menu_enum(self, idname, prop, **kw):
        self.operator(idname)
    def label(self, **kw):
        self.log.append(("label", kw.get("text", "")))
    def separator(self, **kw):
        pass
    def row(self, **kw):
        return Layout(self.log)
    column = box = split = row


class Fake:
    def __init__(self):
        self.log = []
        self.layout = Layout(self.log)


def draw_all(state):
    drawn = {}
    for cls in panels.CLASSES:
        if hasattr(cls, "poll") and not cls.poll(bpy.context):
            continue
        f = Fake()
        try:
            if hasattr(cls, "draw_header"):
                cls.draw_header(f, bpy.context)
            cls.draw(f, bpy.context)
        except Exception as e:
            problems.append(f"{state}: {cls.__name__}.draw raised {type(e).__name__}: {e}")
        drawn[cls.__name__] = f.log
    return drawn


bpy.ops.wm.read_homefile(use_empty=True)
result = {"states": {}}
result["states"]["no object"] = draw_all("no object")

prefs = bpy.context.preferences.addons[ADDON].preferences
prefs.candidates, prefs.table_resolution = 7, 96
bpy.ops.tetra.add_sample(sample=ARGS[1])
ob = bpy.context.active_object
result["defaults_from_prefs"] = [ob.tetra.candidates, ob.tetra.table_resolution]
mesh = storage.load_mesh(ob.data)
result["tets"] = mesh.n_tets
result["field_range"] = list(mesh.field_range(ob.tetra.field))
result["states"]["imported"] = draw_all("imported")

ob.tetra.range_min, ob.tetra.range_max = -5.0, 5.0
bpy.ops.tetra.fit_range()
result["fitted"] = [ob.tetra.range_min, ob.tetra.range_max]
bpy.ops.tetra.apply_preset()
result["ramp_elements"] = len(ob.tetra.tf_texture.color_ramp.elements)

ob.tetra.candidates, ob.tetra.seed, ob.tetra.restarts = 5, 1, 2
bpy.ops.tetra.convexify()
conv = storage.load_convexification(ob.data)
result["stats"] = dict(ob.data["tetra_stats"].to_dict())
result["n_cells"] = int(conv.n_cells)
result["states"]["convexified"] = draw_all("convexified")

bpy.ops.tetra.show_cells()
coll = bpy.data.collections.get(ob.name + " imaginary cells")
result["cell_objects"] = len(coll.objects) if coll else -1
c0 = coll.objects[0] if coll and len(coll.objects) else None
ob.tetra.explode = 1.0
result["exploded_offset"] = list(c0.location) if c0 else None
result["expected_offset"] = list(c0["tetra_offset"]) if c0 else None
result["cell_colours_distinct"] = len({tuple(round(v, 3) for v in c.color) for c in coll.objects}) if coll else 0
bpy.ops.tetra.hide_cells()
result["cells_after_hide"] = bpy.data.collections.get(ob.name + " imaginary cells") is not None

glb = os.path.join(out_dir, "cells.glb")
bpy.ops.tetra.export_exterior(filepath=glb)
result["export"] = glb

result["display_before"] = ob.display_type
ob.tetra.show_volume = True
result["display_on"] = ob.display_type
result["registered"] = ob.name in registry.names()
result["states"]["volume on"] = draw_all("volume on")
for method in ("convex", "nc", "centroid"):
    ob.tetra.sort_method = method
    result.setdefault("registered_" + method, ob.name in registry.names())
ob.tetra.sort_method = "convex"

cam = bpy.data.objects.new("cam", bpy.data.cameras.new("cam"))
bpy.context.scene.collection.objects.link(cam)
lo, hi = mesh.bounds
c = (lo + hi) / 2
cam.location = tuple(c + np.array([0.0, -3.0, 1.0]) * float(np.linalg.norm(hi - lo)))
from mathutils import Vector
cam.rotation_euler = (Vector(tuple(c)) - cam.location).to_track_quat("-Z", "Y").to_euler()
bpy.context.scene.camera = cam
ob.tetra.render_width, ob.tetra.render_height = 64, 48
png = os.path.join(out_dir, "r.exr")
try:
    bpy.ops.tetra.render_image(filepath=png)
    result["render"] = png
except RuntimeError as e:
    result["render_error"] = str(e)
ob.tetra.show_volume = False
result["display_off"] = ob.display_type
result["unregistered"] = ob.name not in registry.names()
result["problems"] = problems
report(result)
'''


def test_panel_and_operators(blender_zip, tmp_path):
    res = run_in_blender(UI_SCRIPT, user_dir=tmp_path / "user", args=[str(tmp_path), "tunnel_block"])
    assert res["problems"] == []
    assert res["defaults_from_prefs"] == [7, 96]
    # Every state drew the main panel; the convexify panel shows stats only once convexified.
    assert set(res["states"]) == {"no object", "imported", "convexified", "volume on"}
    assert list(res["states"]["no object"]) == ["VIEW3D_PT_tetra"]
    labels = lambda st: " ".join(t for k, t in sum(res["states"][st].values(), []) if k == "label")
    assert "Not convexified" in labels("imported")
    assert f"Imaginary cells: {res['n_cells']:,}" in labels("convexified")
    assert res["fitted"] == pytest.approx(res["field_range"])
    assert res["ramp_elements"] >= 2
    assert res["stats"]["imaginary_cells"] == res["n_cells"] > 0
    assert res["cell_objects"] == res["n_cells"]
    assert res["exploded_offset"] == pytest.approx(res["expected_offset"])
    assert res["cell_colours_distinct"] == res["n_cells"]
    assert res["cells_after_hide"] is False
    import trimesh

    scene = trimesh.load(res["export"])
    assert len(scene.geometry) == res["n_cells"]
    assert res["registered"] and res["unregistered"]
    assert res["display_on"] == "BOUNDS" and res["display_off"] == res["display_before"]
    if "render_error" in res:
        assert "No GPU drawing available" in res["render_error"], res["render_error"]
    else:
        from tetra_convexify.core.image_io import read_image

        img = read_image(res["render"])
        assert img.shape == (48, 64, 4) and img[..., 3].max() > 0.05
