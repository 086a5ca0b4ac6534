"""Batch job for background Blender: convexify a folder of meshes, export their exterior
volumes, render turntable frames to PNG/EXR and write a JSON report.

With a real Blender (extension installed and enabled):
    blender -b -P tools/batch.py -- --input meshes/ --output results/ [--frames 8] [--size 512 512]
With the bpy module of this repository's venv (installs the built extension privately):
    ./run cli batch --input meshes/ --output results/ [--frames 8]
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import bpy
from mathutils import Vector

EXTENSIONS = (".vtu", ".vtk", ".msh", ".mesh", ".node", ".off", ".pvd", ".series")


def addon_module() -> str:
    for name in bpy.context.preferences.addons.keys():
        if name == "tetra_convexify" or name.endswith(".tetra_convexify"):
            return name
    fail("the Tetra Convexify extension is not enabled in this Blender")


def parse(argv):
    p = argparse.ArgumentParser(prog="batch.py", description=__doc__.splitlines()[0])
    p.add_argument("--input", required=True, help="folder of mesh files (or one file)")
    p.add_argument("--output", required=True, help="folder for images, exports and report.json")
    p.add_argument("--frames", type=int, default=8, help="turntable frames per mesh (0: none)")
    p.add_argument("--size", type=int, nargs=2, default=(512, 512), metavar=("W", "H"))
    p.add_argument("--exterior", choices=["hull", "bbox"], default="hull")
    p.add_argument("--candidates", type=int, default=20)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--preset", default="rainbow", help="transfer function preset")
    p.add_argument("--format", choices=["png", "exr", "both"], default="png")
    p.add_argument("--export", default="glb", choices=["glb", "obj", "ply", "stl", "gltf"], help="exterior volume format")
    args = p.parse_args(argv)
    w, h = args.size
    problems = [(args.frames < 0 or args.frames > 3600, f"--frames must be 0..3600, got {args.frames}"),
                (not (1 <= w <= 16384 and 1 <= h <= 16384) or w * h > 1 << 24,
                 f"--size {w} {h}: width and height must be 1..16384 with at most {1 << 24} pixels"),
                (not 1 <= args.candidates <= 10000, f"--candidates must be 1..10000, got {args.candidates}"),
                (args.seed < 0, f"--seed must be >= 0, got {args.seed}")]
    for bad, msg in problems:
        if bad:
            p.exit(2, f"error: {msg}\n")
    return args


def fail(msg):
    """One line on stderr and exit status 2 (bad input), as the command line does."""
    print(f"error: {one_line(msg)}", file=sys.stderr)
    raise SystemExit(2)


def one_line(text) -> str:
    return str(text).replace("\n", "\\n").replace("\r", "\\r")


def check_outputs(files, output) -> None:
    """Refuse an output folder that is a file, or whose outputs would land on an input."""
    if os.path.exists(output) and not os.path.isdir(output):
        fail(f"--output {one_line(output)}: is a file, not a folder")
    def ident(f):  # the same file through symbolic or hard links
        try:
            st = os.stat(f)
        except OSError:  # a link loop or a vanished file: the import reports it
            return None
        return st.st_dev, st.st_ino

    inputs = {ident(f) for f in files} - {None}
    if os.path.isdir(output):
        for f in os.listdir(output):
            q = os.path.join(output, f)
            if os.path.exists(q) and ident(q) in inputs:
                fail(f"--output {one_line(output)}: {one_line(f)} there is (or links to) an input "
                     "mesh; refusing to overwrite it")


def turntable_camera(mesh, frames_angle, elevation=25.0):
    lo, hi = mesh.bounds
    centre = Vector(((lo + hi) / 2).tolist())
    radius = float(((hi - lo) ** 2).sum() ** 0.5) / 2
    cam = bpy.context.scene.camera
    if cam is None:
        cam = bpy.data.objects.new("Turntable camera", bpy.data.cameras.new("Turntable camera"))
        bpy.context.scene.collection.objects.link(cam)
        bpy.context.scene.camera = cam
    cam.data.angle = math.radians(35)
    dist = 1.15 * radius / math.sin(cam.data.angle / 2)
    a, e = math.radians(frames_angle), math.radians(elevation)
    cam.location = centre + dist * Vector((math.cos(a) * math.cos(e), math.sin(a) * math.cos(e), math.sin(e)))
    cam.rotation_euler = (centre - cam.location).to_track_quat("-Z", "Y").to_euler()
    return cam


def process(path, args, addon):
    name = os.path.splitext(os.path.basename(path))[0]
    entry = {"file": path}
    t = time.perf_counter()
    try:
        bpy.ops.import_mesh.tetra(filepath=path)
    except RuntimeError as e:
        return {**entry, "error": one_line(str(e).replace("Error: ", "", 1).strip())}
    ob = bpy.context.active_object
    try:
        return _process_object(ob, path, name, entry, args, addon, t)
    except Exception as e:  # one bad mesh never ends the batch: report it and go on
        msg = str(e).replace("Error: ", "", 1).strip().splitlines()
        return {**entry, "error": one_line(f"{path}: {msg[0] if msg else type(e).__name__}")}
    finally:
        bpy.data.objects.remove(ob)


def _process_object(ob, path, name, entry, args, addon, t):
    storage = sys.modules[addon + ".operators.storage"]
    vs = sys.modules[addon + ".operators.volume_source"]
    mesh = storage.load_mesh(ob.data)
    entry.update(tets=mesh.n_tets, points=mesh.n_points, boundary_faces=int(len(mesh.boundary_faces)),
                 convex=bool(mesh.is_convex()), import_seconds=time.perf_counter() - t)
    s = ob.tetra
    s.exterior, s.candidates, s.seed = args.exterior, args.candidates, args.seed
    bpy.ops.tetra.convexify()
    entry["convexify"] = dict(ob.data["tetra_stats"].to_dict())
    if entry["convexify"].get("imaginary_cells", 0) > 0:
        out = os.path.join(args.output, f"{name}_exterior.{args.export}")
        bpy.ops.tetra.export_exterior(filepath=out)
        entry["exterior_file"] = out
    s.tf_preset = args.preset
    bpy.ops.tetra.apply_preset()
    s.render_width, s.render_height = args.size
    frames = []
    exts = {"png": [".png"], "exr": [".exr"], "both": [".png", ".exr"]}[args.format]
    series = sys.modules[addon + ".operators.series_state"]
    if series.is_series(ob):  # a time series: every step from the first turntable view
        frames = series_frames(ob, mesh, args, exts, name, vs)
        entry["steps"] = int(ob.tetra_series.n_steps)
    for k in range(0 if series.is_series(ob) else args.frames):
        turntable_camera(mesh, 360.0 * k / args.frames)
        frames.append({"frame": k, **render_frame(ob, vs, [os.path.join(args.output, f"{name}_{k:03d}{e}") for e in exts])})
    entry["frames"] = frames
    return entry


def series_frames(ob, mesh, args, exts, name, vs):
    """One image per step of a series object (the scene frame picks the step)."""
    turntable_camera(mesh, 0.0)
    scene = bpy.context.scene
    ss = ob.tetra_series
    frames = []
    for k in range(ss.n_steps):
        scene.frame_set(int(ss.start_frame + round(k * ss.frame_step)))
        files = [os.path.join(args.output, f"{name}_step{k:04d}{e}") for e in exts]
        frames.append({"step": k, "shown": int(ss.current_step), **render_frame(ob, vs, files)})
    return frames


def render_frame(ob, vs, files):
    """Render the object's volume into each of ``files``; the report entry of that frame."""
    t = time.perf_counter()
    for f in files:
        bpy.ops.tetra.render_image(filepath=f)
    info = vs.last_sort_info(ob) or {}
    return {"files": files, "seconds": time.perf_counter() - t, "sort_ms": info.get("sort_ms"),
            "cyclic_groups": info.get("cyclic_groups")}


def main(argv):
    args = parse(argv)
    addon = addon_module()
    if os.path.isdir(args.input):
        files = sorted(os.path.join(args.input, f) for f in os.listdir(args.input) if f.lower().endswith(EXTENSIONS))
    elif os.path.isfile(args.input):
        files = [args.input]
    else:
        fail(f"{args.input}: no such file or folder")
    if not files:
        fail(f"{args.input}: no mesh files ({', '.join(EXTENSIONS)})")
    check_outputs(files, args.output)
    os.makedirs(args.output, exist_ok=True)
    bpy.ops.wm.read_homefile(use_empty=True)
    report = {"meshes": [process(f, args, addon) for f in files]}
    with open(os.path.join(args.output, "report.json"), "w") as fh:
        json.dump(report, fh, indent=1)
    bad = [m for m in report["meshes"] if "error" in m]
    for m in bad:
        print(f"error: {m['error']}", file=sys.stderr)
    print(f"batch: {len(files) - len(bad)} of {len(files)} meshes done; report: {os.path.join(args.output, 'report.json')}")
    return 2 if bad else 0


if __name__ == "__main__":
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    sys.exit(main(argv))
