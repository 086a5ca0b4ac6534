"""Final renders (bpy.ops.render.render, background mode) include the volume: checked
through the installed extension zip against the exact CPU reference renderer.

Truths: ``core.cpu_render.reference_render.render_exact`` for the image of the volume alone
(film transparent, no other geometry: the render's linear EXR must equal it), and, with a
black opaque quad cutting through the volume, the same reference with every ray ended at
the quad (its distance along each pixel ray computed here analytically). The camera is
converted with ``core.camera.camera_from_blender_params``, which ``test_blender_camera``
checks against Blender's own projection matrix (calc_matrix_camera).
"""
from __future__ import annotations

import json

import numpy as np
import pytest

from blender_harness import blender_zip, run_in_blender  # noqa: F401 (fixture)
from tetra_convexify.core.camera import camera_from_blender_params
from tetra_convexify.core.cpu_render.reference_render import render_exact
from tetra_convexify.core.image_io import read_image
from tetra_convexify.core.mesh.tetmesh import TetMesh
from tetra_convexify.core.optics.lighting import Light
from tetra_convexify.core.optics.transfer import TransferFunction

from helpers import block_mesh, quad_distance

pytestmark = pytest.mark.blender

P99 = 4.0 / 255

# Blender side: build the scene from ARGS[0] (JSON), render, report what the reference needs.
SCENE_SCRIPT = r'''
import importlib, json, math
import numpy as np
cfg = json.loads(ARGS[0])
P = ADDON
TetMesh = importlib.import_module(P + ".core.mesh.tetmesh").TetMesh
create_object = importlib.import_module(P + ".operators.tetra_object").create_object
volume_source = importlib.import_module(P + ".operators.volume_source")
final = importlib.import_module(P + ".operators.final_render")

for ob in list(bpy.data.objects):
    bpy.data.objects.remove(ob)
sc = bpy.context.scene
d = np.load(cfg["mesh"])
mesh = TetMesh(d["points"], d["tets"], {"f": d["f"]})
ob = create_object(bpy.context, mesh, "vol")
bpy.context.view_layer.objects.active = ob
ob.select_set(True)
s = ob.tetra
s.range_min, s.range_max = 0.0, 1.0
s.tf_preset = cfg.get("preset", "rainbow")
bpy.ops.tetra.apply_preset()
s.density = cfg["density"]
s.sort_method = "nc"  # convex voxel blocks: MPVO-NC is exact
ob.location = cfg["location"]
ob.rotation_euler = cfg["rotation"]
s.show_volume = True
ob.tetra_legend.show_render = cfg.get("legend", False)
final._state["force_cpu"] = cfg.get("force_cpu", False)

cd = bpy.data.cameras.new("cam")
cam = bpy.data.objects.new("cam", cd)
sc.collection.objects.link(cam)
sc.camera = cam
for k, v in cfg["camera"].items():
    setattr(cd, k, v)
cam.location = cfg["cam_location"]
cam.rotation_euler = cfg["cam_rotation"]
for frame, keys in cfg.get("keys", {}).items():
    sc.frame_set(int(frame))
    if "cam_location" in keys:
        cam.location = keys["cam_location"]
        cam.keyframe_insert("location")
    if "density" in keys:
        s.density = keys["density"]
        ob.keyframe_insert('tetra.density')
    if "range_max" in keys:
        s.range_max = keys["range_max"]
        ob.keyframe_insert('tetra.range_max')

if cfg.get("quad"):
    q = cfg["quad"]
    c, u, v = (np.array(q[k], float) for k in ("centre", "u", "v"))
    verts = [tuple(c - u - v), tuple(c + u - v), tuple(c + u + v), tuple(c - u + v)]
    me = bpy.data.meshes.new("quad")
    me.from_pydata(verts, [], [(0, 1, 2, 3)])
    quad = bpy.data.objects.new("quad", me)
    sc.collection.objects.link(quad)
    mat = bpy.data.materials.new("black")
    mat.diffuse_color = (0, 0, 0, 1)
    mat.use_nodes = True
    nt = mat.node_tree
    nt.nodes.clear()
    em = nt.nodes.new("ShaderNodeEmission")
    em.inputs["Color"].default_value = (0, 0, 0, 1)
    em.inputs["Strength"].default_value = 0.0
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    nt.links.new(em.outputs[0], out.inputs["Surface"])
    me.materials.append(mat)

sc.world = None
sc.render.engine = cfg["engine"]
sc.render.film_transparent = True
sc.render.resolution_x, sc.render.resolution_y = cfg["size"]
sc.render.resolution_percentage = 100
sc.display.render_aa = "OFF"
sc.display.shading.light = "FLAT"
sc.display.shading.color_type = "MATERIAL"
sc.display.shading.show_cavity = False
sc.display.shading.show_shadows = False
sc.display.shading.show_object_outline = False
if cfg["engine"] == "CYCLES":
    sc.cycles.samples = 1
    sc.cycles.filter_width = 0.01
    sc.cycles.use_denoising = False
if cfg["engine"] == "BLENDER_EEVEE":
    sc.eevee.taa_render_samples = 1
    sc.render.filter_size = 0.0
sc.view_settings.view_transform = "Standard"
im = sc.render.image_settings
im.file_format = "OPEN_EXR"
im.color_depth = "32"
im.color_mode = "RGBA"
sc.render.filepath = cfg["out"]
if cfg.get("no_render_result"):
    # as `blender -b file.blend -f/-a` renders: without the operator's "Render Result" image
    def _drop_render_result(scene, *_):
        for i in list(bpy.data.images):
            if i.type == "RENDER_RESULT":
                bpy.data.images.remove(i)
    bpy.app.handlers.render_init.insert(0, _drop_render_result)
if cfg.get("frames"):
    sc.frame_start, sc.frame_end = cfg["frames"]
    bpy.ops.render.render(animation=True)
else:
    sc.frame_set(1)
    bpy.ops.render.render(write_still=True)

# what the reference needs: the transfer function the add-on uses, per frame
tfs, cams = {}, {}
for f in (range(cfg["frames"][0], cfg["frames"][1] + 1) if cfg.get("frames") else [1]):
    sc.frame_set(f)
    tfs[f] = volume_source.object_transfer_function(ob).to_dict()
    cams[f] = [list(r) for r in cam.matrix_world]
out_settings = [im.media_type, im.file_format, im.color_depth, sc.render.filepath]
report({"out_settings": out_settings, "tf": tfs, "cam_matrix": cams, "matrix": [list(r) for r in ob.matrix_world],
        "log": final._state.get("log", []), "hidden_after": ob.hide_render,
        "pass_z_after": sc.view_layers[0].use_pass_z})
'''


def world(mesh, matrix):
    m = np.asarray(matrix, float)
    return TetMesh(mesh.points @ m[:3, :3].T + m[:3, 3], mesh.tets, mesh.point_data)


BASE = dict(density=2.5, location=[0.2, -0.1, 0.3], rotation=[0.2, -0.15, 0.4],
            cam_location=[1.0, -5.2, 1.8], cam_rotation=[1.28, 0.0, 0.14],
            camera=dict(lens=38.0, sensor_fit="VERTICAL", sensor_width=32.0, sensor_height=20.0,
                        shift_x=0.06, shift_y=-0.04, clip_start=0.1, clip_end=100.0),
            size=[56, 44])


def run_scene(tmp_path, engine="BLENDER_WORKBENCH", **over):
    mesh = block_mesh()
    np.savez(tmp_path / "mesh.npz", points=mesh.points, tets=mesh.tets, f=mesh.point_data["f"])
    cfg = {**BASE, **over, "engine": engine, "mesh": str(tmp_path / "mesh.npz"),
           "out": str(tmp_path / ("frame_####" if over.get("frames") else "still.exr"))}
    res = run_in_blender(SCENE_SCRIPT, user_dir=tmp_path / "blender", args=[json.dumps(cfg)], timeout=900)
    return mesh, cfg, res


def reference(mesh, cfg, res, frame=1, quad=None):
    cam = camera_from_blender_params(res["cam_matrix"][str(frame)], *cfg["size"], **{
        k: cfg["camera"][k] for k in ("lens", "sensor_width", "sensor_height", "sensor_fit", "shift_x", "shift_y")})
    tf = TransferFunction.from_json(res["tf"][str(frame)])
    clip = None if quad is None else quad_distance(cam, quad)
    ref = render_exact(world(mesh, res["matrix"]), cam, tf, light=Light(), field="f", clip_distance=clip)
    return ref, cam, clip


def p99(a, b):
    return float(np.percentile(np.abs(np.asarray(a, float) - b), 99))


def test_blender_camera(blender_zip, tmp_path):
    """camera_from_blender_params reproduces Blender's projection (every fit, shift, ortho)."""
    script = r'''
import importlib, itertools
import numpy as np
conv = importlib.import_module(ADDON + ".core.camera").camera_from_blender_params
cd = bpy.data.cameras.new("c"); ob = bpy.data.objects.new("c", cd); bpy.context.scene.collection.objects.link(ob)
ob.location = (1, -4, 2); ob.rotation_euler = (1.2, 0.1, 0.3)
dg = bpy.context.evaluated_depsgraph_get()
worst = 0.0
for typ, fit, (W, H), sx, sy in itertools.product(["PERSP", "ORTHO"], ["AUTO", "HORIZONTAL", "VERTICAL"],
                                                  [(64, 48), (40, 70)], [0, 0.13], [0, -0.21]):
    cd.type, cd.sensor_fit, cd.lens, cd.sensor_width, cd.sensor_height = typ, fit, 37, 30, 21
    cd.ortho_scale, cd.shift_x, cd.shift_y = 3.3, sx, sy
    dg.update()
    P = np.array(ob.calc_matrix_camera(dg, x=W, y=H)) @ np.array(ob.matrix_world.inverted())
    c = conv(ob.matrix_world, W, H, ortho=typ == "ORTHO", lens=cd.lens, sensor_width=cd.sensor_width,
             sensor_height=cd.sensor_height, sensor_fit=fit, ortho_scale=cd.ortho_scale, shift_x=sx, shift_y=sy)
    Q = c.projection_matrix(cd.clip_start, cd.clip_end) @ c.view_matrix()
    worst = max(worst, float(np.abs(P - Q).max() / np.abs(P).max()))
report({"worst": worst})
'''
    res = run_in_blender(script, user_dir=tmp_path / "blender")
    assert res["worst"] < 1e-6


@pytest.mark.parametrize("engine", ["BLENDER_WORKBENCH", "CYCLES", "BLENDER_EEVEE"])
def test_volume_alone_equals_reference(blender_zip, tmp_path, engine):
    mesh, cfg, res = run_scene(tmp_path, engine)
    img = read_image(tmp_path / "still.exr")
    ref, _, _ = reference(mesh, cfg, res)
    assert res["log"] and res["log"][-1]["file"], res
    assert ref[..., 3].max() > 0.5 and (ref[..., 3] > 0.01).mean() > 0.2  # a real image
    assert p99(img, ref) <= P99, (engine, p99(img, ref) * 255)
    assert not res["hidden_after"] and not res["pass_z_after"]  # the user's settings are back


def test_opaque_quad_clips_segments(blender_zip, tmp_path):
    """A black quad through the middle of the volume: in front of it only the volume between
    the eye and the quad shows, with tets cut at the quad (not dropped or kept whole)."""
    quad = dict(centre=[0.4, -0.3, 0.6], u=[1.4, 0.0, 0.1], v=[0.0, 0.3, 0.9])
    mesh, cfg, res = run_scene(tmp_path, quad=quad)
    img = read_image(tmp_path / "still.exr")
    ref, cam, clip = reference(mesh, cfg, res, quad=quad)
    full, _, _ = reference(mesh, cfg, res)
    on = np.isfinite(clip)
    assert 0.2 < on.mean() < 0.8
    want = ref.copy()
    want[..., 3] = ref[..., 3] + (1 - ref[..., 3]) * on  # the black quad behind the volume
    # Pixels next to the quad's silhouette are left out (a pixel centre within rounding of
    # the edge may fall either way); everything else is compared.
    pad = np.pad(on, 1, mode="edge")
    edge = np.zeros_like(on)
    for dj in (0, 1, 2):
        for di in (0, 1, 2):
            edge |= pad[dj:dj + on.shape[0], di:di + on.shape[1]] != on
    keep = ~edge
    assert keep.mean() > 0.8
    assert p99(img[keep], want[keep]) <= P99, p99(img[keep], want[keep]) * 255
    assert np.abs(img[keep & on] - want[keep & on]).max() < 8 / 255
    # the clip matters: unclipped colour over the quad is far off where the quad cuts tets
    inside = keep & on & (ref[..., 3] > 0.01)
    assert inside.sum() > 40
    assert np.percentile(np.abs(full[inside][:, :3] - ref[inside][:, :3]).max(axis=1), 50) > 10 / 255


def test_animation_follows_camera_and_keyframes(blender_zip, tmp_path):
    keys = {"1": {"cam_location": [1.0, -5.2, 1.8], "density": 1.0, "range_max": 1.0},
            "2": {"cam_location": [2.2, -4.6, 1.2], "density": 4.0, "range_max": 0.7}}
    mesh, cfg, res = run_scene(tmp_path, frames=[1, 2], keys=keys)
    imgs = [read_image(tmp_path / f"frame_{f:04d}.exr") for f in (1, 2)]
    refs = [reference(mesh, cfg, res, frame=f)[0] for f in (1, 2)]
    assert res["tf"]["1"]["range"] == [0.0, 1.0] and res["tf"]["2"]["range"] == pytest.approx([0.0, 0.7])
    for img, ref in zip(imgs, refs):
        assert p99(img, ref) <= P99
    assert p99(imgs[0], refs[1]) > 10 * P99  # the frames differ


def test_cpu_path_without_gpu(blender_zip, tmp_path):
    """The path taken where no GPU context exists (the exact CPU renderer with the clip)."""
    quad = dict(centre=[0.4, -0.3, 0.6], u=[1.4, 0.0, 0.1], v=[0.0, 0.3, 0.9])
    mesh, cfg, res = run_scene(tmp_path, quad=quad, force_cpu=True, size=[40, 32])
    assert res["log"][-1]["engine"] == "cpu"
    img = read_image(tmp_path / "still.exr")
    ref, cam, clip = reference(mesh, cfg, res, quad=quad)
    on = np.isfinite(clip)
    want = ref.copy()
    want[..., 3] = ref[..., 3] + (1 - ref[..., 3]) * on
    pad = np.pad(on, 1, mode="edge")
    edge = np.zeros_like(on)
    for dj in (0, 1, 2):
        for di in (0, 1, 2):
            edge |= pad[dj:dj + on.shape[0], di:di + on.shape[1]] != on
    assert p99(img[~edge], want[~edge]) <= 1 / 255


def test_command_line_render_without_render_result(blender_zip, tmp_path):
    """`blender -b file.blend -f 1 / -a` renders without the Render Result image the render
    operator makes: the passes are then written as EXR by the engine into a temporary folder,
    and the composite goes where the user's settings say (here frame_####.exr)."""
    mesh, cfg, res = run_scene(tmp_path, frames=[1, 2], no_render_result=True)
    assert all(e.get("command_line") for e in res["log"]) and len(res["log"]) == 2
    assert res["out_settings"] == ["IMAGE", "OPEN_EXR", "32", cfg["out"]]
    for f in (1, 2):
        img = read_image(tmp_path / f"frame_{f:04d}.exr")
        assert p99(img, reference(mesh, cfg, res, frame=f)[0]) <= P99
    assert sorted(p.name for p in tmp_path.iterdir() if p.suffix == ".exr") == ["frame_0001.exr", "frame_0002.exr"]
