"""Transfer-function operators, colour maps and the legend through the installed zip.

Truths: matplotlib's viridis table decoded with the sRGB curve written out in
test_colormaps.py, and the 8-bit sRGB value of that entry; the round trip of the file
operators; the legend bar computed by core.optics.legend on the test side."""
from __future__ import annotations

import json

import numpy as np
import pytest

from blender_harness import blender_zip, run_in_blender  # noqa: F401 (fixture)
from helpers import srgb_decode

pytestmark = pytest.mark.blender

VIRIDIS_0 = (0.267004, 0.004874, 0.329415)  # matplotlib _viridis_data[0]

SCRIPT = r'''
import importlib, json
import numpy as np
P = ADDON
TetMesh = importlib.import_module(P + ".core.mesh.tetmesh").TetMesh
create_object = importlib.import_module(P + ".operators.tetra_object").create_object
gen = importlib.import_module(P + ".sample_scenes.gen_blocks")
out = {}
for ob in list(bpy.data.objects):
    bpy.data.objects.remove(ob)
sc = bpy.context.scene
m = gen.make_voxel_mesh(np.ones((3, 3, 3), bool))
mesh = TetMesh(m.points - 1.5, m.tets, {"f": np.zeros(len(m.points))})  # constant field: the map's first colour
ob = create_object(bpy.context, mesh, "vol")
bpy.context.view_layer.objects.active = ob
ob.select_set(True)
s = ob.tetra
s.range_min, s.range_max = 0.0, 1.0
r = bpy.ops.tetra.apply_colormap(colormap="viridis", opacity="constant")
els = s.tf_texture.color_ramp.elements
out["n_elements"] = len(els)
out["first"] = list(els[0].color)
out["first_pos"] = els[0].position
# save, load into a second object, compare
s.density = 7.5
path = ARGS[0] + "/tf.json"
out["save"] = list(bpy.ops.tetra.save_transfer_function(filepath=path))
ob2 = create_object(bpy.context, mesh, "vol2")
bpy.context.view_layer.objects.active = ob2
out["load"] = list(bpy.ops.tetra.load_transfer_function(filepath=path))
e2 = ob2.tetra.tf_texture.color_ramp.elements
out["round_trip"] = max(abs(a - b) for x, y in zip(els, e2) for a, b in zip(list(x.color) + [x.position], list(y.color) + [y.position]))
out["round_trip_n"] = (len(els), len(e2))
out["density2"] = ob2.tetra.density
out["range2"] = [ob2.tetra.range_min, ob2.tetra.range_max]
try:  # an operator's ERROR report reaches Python as RuntimeError
    out["bad"] = list(bpy.ops.tetra.load_transfer_function(filepath=ARGS[0] + "/missing.json"))
except RuntimeError as e:
    out["bad"] = str(e)
bpy.data.objects.remove(ob2)
# a dense, constant-colour volume rendered to PNG with the Standard view transform
bpy.context.view_layer.objects.active = ob
s.density = 200.0
s.show_volume = True
ob.tetra_legend.show_render = ARGS[1] == "legend"
ob.tetra_legend.title = "temperature"
ob.tetra_legend.units = "K"
cam = bpy.data.objects.new("cam", bpy.data.cameras.new("cam"))
sc.collection.objects.link(cam)
sc.camera = cam
cam.location = (0.13, -9.0, 0.07)  # off-centre: no pixel ray lies exactly in a voxel's diagonal plane
cam.rotation_euler = (1.58, 0.0, 0.013)
sc.render.engine = "BLENDER_WORKBENCH"
sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = 64, 48, 100
sc.view_settings.view_transform = "AgX"
out["hint_before"] = importlib.import_module(P + ".operators.tf_file_ops").standard_view(sc)
bpy.ops.tetra.use_standard_view()
out["view"] = sc.view_settings.view_transform
im = sc.render.image_settings
im.file_format = "PNG"
im.color_mode = "RGB"
im.color_depth = "8"
sc.render.filepath = ARGS[0] + "/out.png"
bpy.ops.render.render(write_still=True)
lr = importlib.import_module(P + ".operators.legend_render")
lay, bar = lr.legend_inputs(ob, 64, 48)
out["bar"] = list(lay.bar)
out["bar_pixels"] = bar.tolist()
out["labels"] = lay.labels
report(out)
'''


def run(tmp_path, mode):
    res = run_in_blender(SCRIPT, user_dir=tmp_path / "blender", args=[str(tmp_path), mode], timeout=900)
    from tetra_convexify.core.image_io import read_image

    return res, read_image(tmp_path / "out.png")


def test_colormap_file_ops_and_standard_view_png(blender_zip, tmp_path):
    res, png = run(tmp_path, "plain")
    # the ramp holds the published sRGB value decoded to linear, at position 0
    assert res["first_pos"] == 0.0
    assert np.allclose(res["first"][:3], srgb_decode(VIRIDIS_0), atol=2e-7)
    assert 2 < res["n_elements"] <= 32
    # file round trip
    assert res["save"] == ["FINISHED"] and res["load"] == ["FINISHED"]
    assert res["round_trip_n"][0] == res["round_trip_n"][1] and res["round_trip"] < 1e-6
    assert res["density2"] == pytest.approx(7.5) and res["range2"] == [0.0, 1.0]
    assert "missing.json: file not found" in res["bad"]
    assert res["hint_before"] is False and res["view"] == "Standard"
    # the opaque volume's pixels show the map's own 8-bit sRGB value (68, 1, 84)
    want = np.round(np.array(VIRIDIS_0) * 255)
    from tetra_convexify.core.image_io import linear_to_srgb

    px = np.round(linear_to_srgb(png[18:30, 26:38, :3]).reshape(-1, 3) * 255)
    bad = np.abs(px - want).max(axis=1) > 1
    assert not bad.any(), (px[bad][:5], np.flatnonzero(bad), want)


def test_legend_in_render(blender_zip, tmp_path):
    res, png = run(tmp_path, "legend")
    from tetra_convexify.core.image_io import linear_to_srgb

    img = np.round(linear_to_srgb(png[..., :3]) * 255)
    H = img.shape[0]
    x0, y0, x1, y1 = res["bar"]
    bar = np.array(res["bar_pixels"])  # (h, w, 4), row 0 at the bottom, over the image
    inner = img[H - y1 + 1:H - y0 - 1, x0 + 1:x1 - 1][::-1]  # PNG rows top first
    want = np.round(linear_to_srgb(bar[1:-1, 1:-1, :3]) * 255)
    assert inner.shape == want.shape
    assert np.abs(inner - want).max() <= 2
    # labels are drawn: bright pixels right of the bar
    right = img[H - y1:H - y0, x1 + 2:].max(axis=2)
    assert (right > 200).sum() > 10
    assert res["labels"][0] == "0.00" and res["labels"][-1] == "1.00"
