"""The README's F12 picture: a final render (bpy.ops.render.render, background mode) of a
tetrahedral volume with an opaque object through it and the colour legend.

    .venv/bin/python tools/readme_f12.py [--out docs/images/f12_render.png] [--size W H]
                                         [--engine BLENDER_WORKBENCH|BLENDER_EEVEE|CYCLES]

The add-on is this repository, registered in-process (the bpy module). The sample is the
cavity sphere (convexified, so the order is exact), shown with the viridis map; an opaque
rod pierces it: where the rod is in front only the volume between the eye and the rod is
seen, behind it the volume continues around it. Prints the frame's timing as JSON.
"""
from __future__ import annotations

import argparse
import json
import math
import shutil
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=str(ROOT / "docs" / "images" / "f12_render.png"))
    ap.add_argument("--size", nargs=2, type=int, default=(800, 500))
    ap.add_argument("--engine", default="BLENDER_WORKBENCH")
    a = ap.parse_args(argv)

    import bpy

    import tetra_convexify

    tetra_convexify.register()
    from tetra_convexify.operators import final_render

    for ob in list(bpy.data.objects):
        bpy.data.objects.remove(ob)
    sc = bpy.context.scene
    bpy.ops.tetra.add_sample(sample="cavity_sphere")
    ob = bpy.context.active_object
    s = ob.tetra
    bpy.ops.tetra.convexify()
    bpy.ops.tetra.apply_colormap(colormap="viridis")
    bpy.ops.tetra.fit_range()
    s.density *= 5.0
    s.ambient, s.diffuse, s.specular = 0.7, 0.5, 0.2
    s.show_volume = True
    L = ob.tetra_legend
    L.units = "a.u."
    lo, hi = (float(v) for v in ob.bound_box[0]), (float(v) for v in ob.bound_box[6])
    lo, hi = list(lo), list(hi)
    c = [(p + q) / 2 for p, q in zip(lo, hi)]
    r = max(q - p for p, q in zip(lo, hi)) / 2
    # an opaque rod through the volume, tilted towards the camera
    bpy.ops.mesh.primitive_cylinder_add(radius=0.09 * r, depth=3.0 * r, location=c, rotation=(0.9, 0.0, 0.5))
    rod = bpy.context.active_object
    mat = bpy.data.materials.new("rod")
    mat.diffuse_color = (0.8, 0.35, 0.2, 1.0)
    rod.data.materials.append(mat)
    cam = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    sc.collection.objects.link(cam)
    sc.camera = cam
    d = 4.2 * r
    ang = math.radians(35)
    cam.location = (c[0] + d * math.cos(ang), c[1] - d * math.sin(ang), c[2] + 0.45 * d)
    v = [c[i] - cam.location[i] for i in range(3)]
    cam.rotation_euler = (math.atan2(math.hypot(v[0], v[1]), -v[2]), 0.0, math.atan2(v[1], v[0]) - math.pi / 2)
    cam.data.lens = 40
    sc.render.engine = a.engine
    sc.display.shading.color_type = "MATERIAL"
    sc.render.resolution_x, sc.render.resolution_y = a.size
    sc.render.resolution_percentage = 100
    world = bpy.data.worlds.new("bg")
    world.color = (0.02, 0.022, 0.03)
    sc.world = world
    bpy.ops.tetra.use_standard_view()
    im = sc.render.image_settings
    im.file_format, im.color_mode, im.color_depth = "PNG", "RGB", "8"
    tmp = Path(tempfile.mkdtemp(prefix="tetra_f12_"))
    sc.render.filepath = str(tmp / "f12.png")
    bpy.ops.render.render(write_still=True)
    log = final_render._state.get("log", [])
    if not log or not log[-1].get("file"):
        raise SystemExit("the volume was not composited into the render (see the messages above)")
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy(log[-1]["file"], out)
    info = {k: log[-1][k] for k in ("engine", "seconds", "read_s", "volume_s", "legend_s", "write_s")}
    from tetra_convexify.operators.storage import load_mesh

    info.update(out=str(out), tets=int(load_mesh(ob.data).n_tets), size=list(a.size), render_engine=a.engine)
    print(json.dumps(info, indent=1))


if __name__ == "__main__":
    main()
