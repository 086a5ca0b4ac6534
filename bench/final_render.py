"""Added time per frame of a background final render with the volume.

    .venv/bin/python bench/final_render.py [--quick] [--size W H] [--frames N] [--engine E]

A ~100k-tet convex grid (6 Kuhn tets per cube, 26^3 cubes = 105,456 tets; --quick: 12^3)
with an opaque cube cutting into it, a camera moving over the frames, rendered with
``bpy.ops.render.render(animation=True)`` (background mode, this repository's add-on
registered in-process) twice in the same run: the baseline without the volume
(show_volume off) and the same scene with it. Per frame the wall time between render_pre
and the end of render_post is taken (the add-on's compositing runs in render_post); the
first frame with the volume is listed separately (it builds the sort graph and the
pre-integration table and compiles the shader). Prints one JSON object with the medians
and the ratio (volume / baseline) of the steady frames.
"""
from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--size", nargs=2, type=int, default=(1920, 1080))
    ap.add_argument("--frames", type=int, default=3)
    ap.add_argument("--engine", default="BLENDER_WORKBENCH")
    a = ap.parse_args(argv)

    import bpy

    import tetra_convexify
    from frame import cube_grid

    tetra_convexify.register()
    from tetra_convexify.operators.tetra_object import create_object

    n = 12 if a.quick else 26
    mesh = cube_grid(n)
    for ob in list(bpy.data.objects):
        bpy.data.objects.remove(ob)
    sc = bpy.context.scene
    ob = create_object(bpy.context, mesh, "grid")
    bpy.context.view_layer.objects.active = ob
    s = ob.tetra
    s.sort_method = "nc"  # a convex grid: MPVO is exact without imaginary cells
    bpy.ops.tetra.apply_colormap(colormap="viridis")
    bpy.ops.tetra.fit_range()
    s.density = 6.0
    bpy.ops.mesh.primitive_cube_add(size=0.5, location=(0.75, 0.3, 0.6))
    cam = bpy.data.objects.new("cam", bpy.data.cameras.new("cam"))
    sc.collection.objects.link(cam)
    sc.camera = cam
    for f in range(1, a.frames + 1):  # the camera circles the grid
        ang = 0.6 + 0.25 * (f - 1)
        cam.location = (0.5 + 2.6 * math.cos(ang), 0.5 - 2.6 * math.sin(ang), 1.6)
        d = [0.5 - cam.location[0], 0.5 - cam.location[1], 0.5 - cam.location[2]]
        cam.rotation_euler = (math.atan2(math.hypot(d[0], d[1]), -d[2]), 0.0, math.atan2(d[1], d[0]) - math.pi / 2)
        cam.keyframe_insert("location", frame=f)
        cam.keyframe_insert("rotation_euler", frame=f)
    sc.frame_start, sc.frame_end = 1, a.frames
    sc.render.engine = a.engine
    sc.render.resolution_x, sc.render.resolution_y = a.size
    sc.render.resolution_percentage = 100
    sc.render.image_settings.file_format = "PNG"
    tmp = tempfile.mkdtemp(prefix="tetra_bench_")

    times: list = []
    state = {}

    def pre(scene, *_):
        if scene == sc:  # not the add-on's nested GPU-pass renders
            state["t"] = time.perf_counter()

    def post(scene, *_):
        if scene == sc:
            times.append(time.perf_counter() - state["t"])

    bpy.app.handlers.render_pre.insert(0, pre)
    bpy.app.handlers.render_post.append(post)  # after the add-on's compositing

    def run(show, tag):
        s.show_volume = show
        sc.render.filepath = f"{tmp}/{tag}_"
        times.clear()
        bpy.ops.render.render(animation=True)
        return list(times)

    base = run(False, "base")
    vol = run(True, "vol")
    from tetra_convexify.operators.final_render import _state

    engines = sorted({e["engine"] for e in _state.get("log", [])})
    steady_b = statistics.median(base[1:] or base)
    steady_v = statistics.median(vol[1:] or vol)
    out = {
        "tets": mesh.n_tets, "size": list(a.size), "engine": a.engine, "frames": a.frames,
        "volume_drawn_by": engines, "baseline_s": [round(t, 3) for t in base], "with_volume_s": [round(t, 3) for t in vol],
        "first_frame_added_s": round(vol[0] - base[0], 3),
        "steady_added_s": round(steady_v - steady_b, 3),
        "ratio_steady": round(steady_v / steady_b, 2),
        "steady_parts_s": {k: statistics.median(e[k] for e in _state.get("log", [])[1:] or _state.get("log", []))
                           for k in ("read_s", "volume_s", "legend_s", "write_s")},
    }
    print(json.dumps(out, indent=1))
    return out


if __name__ == "__main__":
    main()
