"""View presets (sample_scenes/views.py), the generated .blend scenes (tools/make_scenes.py)
and the convexification picture's cell tetrahedralisation (tools/readme_images.py)."""
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from blender_harness import blender_zip, run_in_blender  # noqa: F401  (session fixture)
from tetra_convexify.core.cpu_render.compositor import render_image
from tetra_convexify.core.mesh.readers import read_mesh
from tetra_convexify.core.optics.transfer import TransferFunction
from tetra_convexify.sample_scenes import views
from tetra_convexify.sample_scenes.generators import make_sample

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

# Small sizes keep the renders fast; the presets depend on the bounds only.
SMALL = {"gears": 2, "blunt_fin": 2, "cavity_sphere": 4, "tunnel_block": 1, "pinwheel_bars": 1, "oring_seam": 4}


def _mesh(name, shared=None):
    v = views.view_preset(name)
    if v.source == "data":
        return read_mesh(shared / v.data_file)
    return make_sample(name, SMALL[name])


def _corners(bounds):
    b = np.asarray(bounds)
    return np.array([[b[i][0], b[j][1], b[k][2]] for i in (0, 1) for j in (0, 1) for k in (0, 1)])


# ----------------------------------------------------------------------------- framing
@pytest.mark.parametrize("name", list(views.VIEWS))
@pytest.mark.parametrize("artifacts", [False, True])
def test_camera_frames_the_bounding_box_tightly(name, artifacts):
    """Every corner of the box projects inside the image, in front of the eye, and the
    fit is tight: the outermost corner sits exactly 1/margin of the way to the edge."""
    v = views.view_preset(name)
    spec = v.artifacts if artifacts and v.artifacts is not None else v.camera
    rng = np.random.default_rng(len(name))
    lo = rng.uniform(-5, 5, 3)
    bounds = np.array([lo, lo + rng.uniform(0.5, 8, 3)])
    W, H = 64, 40
    cam = views.camera_for(bounds, spec, W, H)
    assert np.allclose(cam.forward, np.asarray(spec.direction) / np.linalg.norm(spec.direction))
    c = cam.to_camera(_corners(bounds))
    half = math.tan(math.radians(spec.fov_deg) / 2)
    ndc = np.maximum(np.abs(c[:, 0]) / (c[:, 2] * half * W / H), np.abs(c[:, 1]) / (c[:, 2] * half))
    if spec.zoom == 1.0:
        assert np.all(c[:, 2] > 0)
        assert ndc.max() == pytest.approx(1.0 / spec.margin, rel=1e-9)
    else:  # zoomed in: the target stays at the image centre
        ij, _ = cam.project((bounds[0] + np.asarray(spec.target) * (bounds[1] - bounds[0]))[None])
        assert np.allclose(ij[0], [(W - 1) / 2, (H - 1) / 2])


def test_bad_names_and_bounds_raise():
    with pytest.raises(KeyError, match="nope"):
        views.view_preset("nope")
    with pytest.raises(ValueError, match="bounds"):
        views.camera_for(np.zeros((2, 3)), views.CameraSpec((1, 0, 0)), 8, 8)
    assert "fea_bracket_kiefer" not in views.VIEWS  # its licence does not allow shipping


# ----------------------------------------------------------------------------- images
def _check_image(img, what):
    a = img[..., 3]
    covered = (a > 0.02).mean()
    assert covered > 0.04, f"{what}: image is (nearly) empty, {covered:.1%} covered"
    assert a.mean() < 0.85, f"{what}: image is saturated (mean alpha {a.mean():.2f})"
    straight = img[..., :3] / np.maximum(a[..., None], 1e-6)
    clipped = (straight.min(axis=2) >= 0.999)[a > 0.02].mean()  # all channels: white
    assert clipped < 0.5, f"{what}: {clipped:.0%} of the covered pixels are clipped to white"
    assert np.ptp(straight[a > 0.02], axis=0).max() > 0.05, f"{what}: no colour variation at all"


@pytest.mark.parametrize("name", list(views.SAMPLE_VIEWS))
def test_sample_views_are_neither_empty_nor_saturated(name):
    mesh = _mesh(name)
    for art in (False, True):
        cam = views.view_camera(mesh, name, 48, 48, artifacts=art)
        img = render_image(mesh, cam, views.view_transfer_function(mesh, name, art), light=views.view_light(name),
                           field=views.view_field(mesh, name))
        _check_image(img, f"{name} ({'artifacts' if art else 'main'} view)")


@pytest.mark.parametrize("name", list(views.DATA_VIEWS))
def test_real_mesh_views_are_neither_empty_nor_saturated(name, shared_data):
    mesh = _mesh(name, shared_data)
    cam = views.view_camera(mesh, name, 48, 48)
    img = render_image(mesh, cam, views.view_transfer_function(mesh, name), light=views.view_light(name),
                       field=views.view_field(mesh, name))
    _check_image(img, name)


def test_artifact_view_shows_mpvo_nc_errors():
    """In the pinwheel's artifacts view MPVO-NC and the centroid sort really are wrong
    against the convexified order (same compositor, so only the order differs), by far more
    than the compositor itself differs from the exact renderer."""
    from tetra_convexify.core.visibility.sort import sort_view
    from tetra_convexify.core.convexify.cutting import convexify
    from tetra_convexify.core.visibility.sortgraph import build_sort_graph

    mesh = make_sample("pinwheel_bars")
    graph = build_sort_graph(mesh, convexify(mesh))
    cam = views.view_camera(mesh, "pinwheel_bars", 96, 72, artifacts=True)
    tf, light = views.view_transfer_function(mesh, "pinwheel_bars", True), views.view_light("pinwheel_bars")
    exact = render_image(mesh, cam, tf, light=light, field="bar")
    imgs = {}
    for method in ("convex", "nc", "centroid"):
        res = sort_view(method, mesh, graph if method == "convex" else None, eye=cam.eye)
        imgs[method] = render_image(mesh, cam, tf, method="order", order=res.order, group_spans=res.group_spans,
                                    light=light, field="bar")
    table_err = np.abs(imgs["convex"] - exact).max()
    for method in ("nc", "centroid"):
        d = np.abs(imgs[method] - imgs["convex"]).max(axis=2)
        assert (d > 1 / 255).sum() >= 10, method
        assert d.max() > 0.15 and d.max() > 2 * table_err, method


# ----------------------------------------------------------------------------- settings
@pytest.mark.parametrize("name", ["gears", "cavity_sphere", "pinwheel_bars"])
def test_scene_settings_ramp_reproduces_the_view_transfer_function(name):
    """What Blender gets (ramp with alpha = density / Density, over [Min, Max]) is the
    same function as the CPU preset, through the add-on's own ramp conversion."""
    mesh = _mesh(name)
    st = views.scene_settings(mesh, name, 96, 72)
    ramp = np.array(st["ramp"])
    assert ramp[:, 4].max() == pytest.approx(1.0)
    tf_b = TransferFunction.from_ramp(ramp[:, 0], ramp[:, 1:5], *st["range"], max_density=st["density"])
    tf_c = views.view_transfer_function(mesh, name)
    s = np.linspace(*st["range"], 301)
    assert np.allclose(tf_b.evaluate(s), tf_c.evaluate(s), rtol=1e-9, atol=1e-12)
    cam = st["camera"]
    assert cam["width"] == 96 and cam["height"] == 72
    assert np.allclose(np.array(cam["target"]) - cam["eye"], views.view_camera(mesh, name, 96, 72).forward)


# ----------------------------------------------------------------------------- pictures
def test_cells_as_tets_fill_each_imaginary_cell():
    """The fan tetrahedralisation of the convex cells (shrink 1) has exactly the cells'
    volumes, every tet positive."""
    from readme_images import cells_as_tets
    from tetra_convexify.core.convexify.cutting import convexify

    conv = convexify(make_sample("pinwheel_bars"))
    pts, tets, cell = cells_as_tets(conv, shrink=1.0)
    a, b, c, d = (pts[tets[:, i]] for i in range(4))
    vol = np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a) / 6
    assert np.all(vol > 0)
    per_cell = np.bincount(cell[tets[:, 0]], weights=vol, minlength=conv.n_cells)
    assert np.allclose(per_cell, conv.cell_volume, rtol=1e-9)
    assert np.all(cell[tets] == cell[tets[:, :1]])  # no tet mixes two cells


# ----------------------------------------------------------------------------- .blend scenes
def test_make_scenes_refuses_unknown_and_unshippable(tmp_path, capsys):
    from make_scenes import main

    assert main(["--only", "fea_bracket_kiefer", "--out", str(tmp_path)]) == 2
    assert "fea_bracket_kiefer" in capsys.readouterr().err
    assert main(["--only", "bucky", "--data", str(tmp_path / "none"), "--out", str(tmp_path)]) == 2
    assert "bucky" in capsys.readouterr().err


def test_make_scenes_blend_holds_a_ready_scene(blender_zip, tmp_path):
    from make_scenes import main

    out, user = tmp_path / "scenes", tmp_path / "blender"
    assert main(["--only", "cavity_sphere", "--size", "3", "--out", str(out), "--zip", str(blender_zip),
                 "--user-dir", str(user), "--width", "160", "--height", "120"]) == 0
    blend = out / "cavity_sphere.blend"
    assert blend.is_file()
    truth = make_sample("cavity_sphere", 3)
    res = run_in_blender(r'''
import sys
import numpy as np
bpy.ops.wm.open_mainfile(filepath=ARGS[0])
storage = sys.modules[ADDON + ".operators.storage"]
render_op = sys.modules[ADDON + ".operators.render_op"]
ob = bpy.data.objects["cavity_sphere"]
mesh = storage.load_mesh(ob.data)
conv = storage.load_convexification(ob.data)
scene = bpy.context.scene
cam = render_op.camera_from_blender(scene.camera, ob.tetra.render_width, ob.tetra.render_height) if scene.camera else None
ij, depth = cam.project(mesh.points) if cam else (np.zeros((0, 2)), np.zeros(0))
tex = ob.tetra.tf_texture
report({"tets": mesh.tets.tolist(), "points": mesh.points.tolist(),
        "cells": None if conv is None else conv.n_cells,
        "cell_volume": None if conv is None else float(conv.cell_volume.sum()),
        "container_volume": None if conv is None else float(conv.container_volume),
        "camera": scene.camera is not None and scene.camera.type == "CAMERA",
        "min_depth": float(depth.min()), "ij_min": ij.min(0).tolist(), "ij_max": ij.max(0).tolist(),
        "size": [ob.tetra.render_width, ob.tetra.render_height], "display": ob.display_type,
        "cam": None if cam is None else [cam.eye.tolist(), cam.forward.tolist(), cam.up.tolist(), cam.fov_deg],
        "show_volume": bool(ob.tetra.show_volume), "field": ob.tetra.field, "sort": ob.tetra.sort_method,
        "range": [ob.tetra.range_min, ob.tetra.range_max], "density": ob.tetra.density,
        "ramp": None if tex is None else len(tex.color_ramp.elements)})
''', user_dir=user, args=[str(blend)])
    assert np.array_equal(np.array(res["tets"]), truth.tets)
    assert np.allclose(np.array(res["points"]), truth.points)
    assert res["cells"] and res["cells"] > 0
    # The imaginary cells fill exactly what the mesh leaves of its convex hull.
    assert res["cell_volume"] + truth.volume == pytest.approx(truth.hull_volume, rel=1e-6)
    assert res["camera"] and res["size"] == [160, 120]
    assert res["min_depth"] > 0  # the mesh is in front of the camera ...
    assert np.all(np.array(res["ij_min"]) > -0.5) and res["ij_max"][0] < 159.5 and res["ij_max"][1] < 119.5  # ... and in frame
    # The Blender camera is the view preset's camera (through the add-on's own conversion).
    view = views.view_camera(truth, "cavity_sphere", 160, 120)
    eye, fwd, up, fov = res["cam"]
    assert np.allclose(eye, view.eye, atol=1e-5) and np.allclose(fwd, view.forward, atol=1e-6)
    assert np.allclose(up, view.up, atol=1e-6) and fov == pytest.approx(view.fov_deg, rel=1e-6)
    assert res["display"] == "BOUNDS"  # a solid surface would hide the volume behind it
    want = views.scene_settings(truth, "cavity_sphere", 160, 120)
    assert res["show_volume"] and res["sort"] == "convex" and res["field"] == want["field"]
    assert np.allclose(res["range"], want["range"], rtol=1e-6)
    assert res["density"] == pytest.approx(want["density"], rel=1e-6)
    assert res["ramp"] == len(want["ramp"])
