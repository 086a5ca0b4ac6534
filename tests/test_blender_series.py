"""Time series in Blender, through the built extension: import a .pvd as one object, the
scene frame picks the step; a packed .blend renders every frame in a second process after the
source files are gone, and each frame matches the CLI's render of that step's file (the
CPU reference) within 4/255 at the 99th percentile; stepping never re-convexifies or
re-sorts the shared mesh. A relative-path series follows its files when the .blend and the
files move together."""
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from blender_harness import blender_zip, run_in_blender  # noqa: F401  (session fixture)
from tetra_convexify.sample_scenes.gen_series import write_series

pytestmark = pytest.mark.blender
ROOT = Path(__file__).resolve().parents[1]
SIZE = 64

IMPORT = r'''
import json, sys
from mathutils import Vector
pvd, blend, storage_mode, field = ARGS[:4]
bpy.ops.wm.read_homefile(use_empty=True)
bpy.context.scene.frame_start = 1
bpy.ops.import_mesh.tetra(filepath=pvd, series_storage=storage_mode, field=field)
ob = bpy.context.active_object
stor = sys.modules[ADDON + ".operators.storage"]
ser = sys.modules[ADDON + ".operators.series_state"]
vs = sys.modules[ADDON + ".operators.volume_source"]
ob.tetra.field = field
bpy.ops.tetra.fit_series()
m = stor.load_mesh(ob.data)
centre = Vector(m.bounds.mean(0).tolist())
cam = bpy.data.objects.new("cam", bpy.data.cameras.new("cam"))
bpy.context.scene.collection.objects.link(cam)
cam.location = centre + Vector((2.2, -1.7, 1.4))
cam.rotation_euler = (centre - cam.location).to_track_quat("-Z", "Y").to_euler()
bpy.context.scene.camera = cam
ob.tetra.render_width = ob.tetra.render_height = int(ARGS[4]) if len(ARGS) > 4 else 64
# a convexification and a sort graph, made once for the shared mesh
bpy.ops.tetra.convexify()
conv0 = stor.load_convexification(ob.data)
graph0 = vs.object_graph(ob)
version0 = int(ob.data[stor.VERSION_KEY])
fields = []
for f in (1, 2, 3, 2):
    bpy.context.scene.frame_set(f)
    cur = ser.current_mesh(ob)
    fields.append([float(cur.cell_data[field][:5].sum()) if field in cur.cell_data else float(cur.point_data[field][:5].sum())])
same = (stor.load_convexification(ob.data) is conv0 and vs.object_graph(ob) is graph0
        and int(ob.data[stor.VERSION_KEY]) == version0)
# interpolation: frame 1.5 (frames per step 1) blends steps 0 and 1 half and half
import numpy as np
series = ser.get_series(ob)
f0, f1 = (np.array(series.step_mesh(k).cell_data[field]) for k in (0, 1))
ob.tetra_series.interpolate = True
bpy.context.scene.frame_set(1, subframe=0.5)
mid = ser.current_mesh(ob).cell_data[field]
interp_err = float(np.abs(mid - 0.5 * (f0 + f1)).max())
ob.tetra_series.interpolate = False
bpy.context.scene.frame_set(1)
bpy.ops.wm.save_as_mainfile(filepath=blend)
report({"object": ob.name, "steps": ob.tetra_series.n_steps, "fields": fields, "same_geometry_data": same,
        "interp_err": interp_err, "interp_range": float(np.abs(f0 - f1).max()),
        "meta_storage": json.loads(ob.data[ser.META_KEY])["storage"],
        "field_list": sorted(m.field_names)})
'''

RENDER = r'''
import json, sys
blend, outdir = ARGS[0], ARGS[1]
bpy.ops.wm.open_mainfile(filepath=blend)
rop = sys.modules[ADDON + ".operators.render_op"]
tfo = sys.modules[ADDON + ".operators.volume_source"]
ser = sys.modules[ADDON + ".operators.series_state"]
ob = [o for o in bpy.data.objects if o.tetra.is_tetra][0]
bpy.context.view_layer.objects.active = ob
scene = bpy.context.scene
cam = rop.camera_from_blender(scene.camera, ob.tetra.render_width, ob.tetra.render_height)
tfo.object_transfer_function(ob).to_json(outdir + "/tf.json")
shown = []
for f in (1, 2, 3):
    scene.frame_set(f)
    shown.append(ob.tetra_series.current_step)
    bpy.ops.tetra.render_image(filepath=f"{outdir}/frame_{f:04d}.png")
report({"eye": cam.eye.tolist(), "target": (cam.eye + cam.forward).tolist(), "up": cam.up.tolist(),
        "fov": cam.fov_deg, "shown": shown, "field": ob.tetra.field})
'''


def read_image(path):
    """The PNG's stored 8-bit values (sRGB, straight alpha) scaled to [0, 1]."""
    import OpenImageIO as oiio

    cfg = oiio.ImageSpec()
    cfg.attribute("oiio:UnassociatedAlpha", 1)
    inp = oiio.ImageInput.open(str(path), cfg)
    pix = np.asarray(inp.read_image(0, 0, 0, inp.spec().nchannels, "uint8"), float) / 255
    inp.close()
    return pix


def _cli(*args):
    res = subprocess.run([sys.executable, "-m", "tetra_convexify.cli", *map(str, args)], capture_output=True,
                         text=True, cwd=ROOT, timeout=600)
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout)


@pytest.mark.parametrize("field", ["pressure"])
def test_packed_series_renders_frames_like_the_cli_without_sources(blender_zip, tmp_path, field):
    w = write_series(tmp_path / "src", 3)
    blend = tmp_path / "scene" / "series.blend"
    blend.parent.mkdir()
    got = run_in_blender(IMPORT, user_dir=tmp_path / "user", args=[w["pvd"], blend, "PACKED", field, SIZE])
    assert got["steps"] == 3 and got["meta_storage"] == "packed"
    assert "pressure" in got["field_list"] and "velocity_magnitude" in got["field_list"]
    # the frame picked the step (3 steps, then back to step 2), and the mesh data never changed
    f = [v[0] for v in got["fields"]]
    assert f[0] != f[1] != f[2] and f[3] == f[1]
    assert got["same_geometry_data"]
    assert got["interp_err"] < 1e-12 and got["interp_range"] > 0.01  # blended, and the steps differ
    # "another machine": the step files are gone from where the .blend saw them
    moved = tmp_path / "elsewhere"
    shutil.move(str(tmp_path / "src"), str(moved))
    out = tmp_path / "frames"
    out.mkdir()
    r = run_in_blender(RENDER, user_dir=tmp_path / "user", args=[blend, out])
    assert r["shown"] == [0, 1, 2]
    frames = [read_image(out / f"frame_{k:04d}.png") for k in (1, 2, 3)]
    for k, img in enumerate(frames):
        step_file = moved / w["files"][k].name
        ref_png = tmp_path / f"cli_{k}.png"
        _cli("render", step_file, "--eye", *r["eye"], "--target", *r["target"], "--up", *r["up"], "--fov", r["fov"],
             "--size", SIZE, SIZE, "--tf", out / "tf.json", "--field", field, "--out", ref_png)
        ref = read_image(ref_png)
        assert ref[..., 3].max() > 0.3 and (ref[..., 3] > 0.05).mean() > 0.1  # a real picture
        err = np.abs(img.astype(float) - ref.astype(float))
        assert np.percentile(err, 99) <= 4 / 255, (k, np.percentile(err, 99) * 255)
    # the three frames are three different steps
    assert np.abs(frames[0].astype(float) - frames[1].astype(float)).max() > 20 / 255
    # the farm's per-frame script renders the same frames from the .blend alone
    farm = run_in_blender(FARM, user_dir=tmp_path / "user",
                          args=[blend, ROOT / "farm" / "render_frames.py", "--frames", "1", "3",
                                "--out", str(out / "farm_####.png"), "--object", got["object"]])
    assert farm["rc"] == 0
    for k in (1, 2, 3):
        assert np.array_equal(read_image(out / f"farm_{k:04d}.png"), frames[k - 1])


FARM = r'''
import runpy, sys
bpy.ops.wm.open_mainfile(filepath=ARGS[0])
sys.argv = ["blender", "--"] + ARGS[2:]
try:
    runpy.run_path(ARGS[1], run_name="__main__")
    rc = 0
except SystemExit as e:
    rc = e.code
report({"rc": rc})
'''

RELATIVE = r'''
import sys
bpy.ops.wm.open_mainfile(filepath=ARGS[0])
ser = sys.modules[ADDON + ".operators.series_state"]
ob = [o for o in bpy.data.objects if o.tetra.is_tetra][0]
bpy.context.scene.frame_set(3)
m = ser.current_mesh(ob)
report({"step": ob.tetra_series.current_step, "pressure": m.cell_data["pressure"].tolist() if m else None,
        "file": m.source if m else None, "errors": list(ser._errors.values())})
'''


BAD = r'''
bpy.ops.wm.read_homefile(use_empty=True)
msgs = []
for path in ARGS:
    try:
        bpy.ops.import_mesh.tetra(filepath=path)
        msgs.append("no error")
    except RuntimeError as e:
        msgs.append(str(e))
report({"msgs": msgs, "objects": len(bpy.data.objects)})
'''


def test_bad_series_reports_file_and_step(blender_zip, tmp_path):
    import meshio

    a = write_series(tmp_path / "a", 3)
    a["files"][2].unlink()
    b = write_series(tmp_path / "b", 3)
    m = meshio.read(str(b["files"][1]))
    del m.point_data["temperature"]
    meshio.write(str(b["files"][1]), m)
    res = run_in_blender(BAD, user_dir=tmp_path / "user", args=[a["pvd"], b["series"]])
    assert "flow_0002.vtu: step 2" in res["msgs"][0] and "file not found" in res["msgs"][0]
    assert "flow_0001.vtu: step 1" in res["msgs"][1] and "'temperature'" in res["msgs"][1]
    assert res["objects"] == 0


def test_relative_series_moves_with_its_blend(blender_zip, tmp_path):
    import meshio

    proj = tmp_path / "project"
    w = write_series(proj / "data", 3)
    blend = proj / "scene.blend"
    got = run_in_blender(IMPORT, user_dir=tmp_path / "user", args=[w["pvd"], blend, "RELATIVE", "pressure"])
    assert got["meta_storage"] == "relative"
    moved = tmp_path / "copy_on_farm"
    shutil.move(str(proj), str(moved))
    r = run_in_blender(RELATIVE, user_dir=tmp_path / "user", args=[moved / "scene.blend"])
    assert r["step"] == 2 and Path(r["file"]).resolve() == (moved / "data" / w["files"][2].name).resolve()
    want = np.asarray(meshio.read(str(moved / "data" / w["files"][2].name)).cell_data["pressure"][0], float)
    assert np.allclose(r["pressure"], want) and not r["errors"]
    # without its files a relative series reports what is missing, and Blender carries on
    shutil.rmtree(moved / "data")
    r = run_in_blender(RELATIVE, user_dir=tmp_path / "user", args=[moved / "scene.blend"])
    assert r["pressure"] is None and any("missing" in e and "pack the series" in e for e in r["errors"])
