"""Render the Tetra Convexify volumes of a saved scene, one image per frame, in background
Blender (a farm task, or a local batch):

    blender -b scene.blend -P farm/render_frames.py -- --frames 1 48 --out //render/frame_####.png

For every frame the scene frame is set (so a series shows its step) and each tetrahedral
object with its volume shown is rendered from the scene camera with Render Volume to Image
(the object's size settings; .png 8-bit sRGB or .exr linear). #### is the frame number;
with several volume objects their names are appended. Exit status 1 if any frame failed.
"""
import argparse
import os
import re
import sys

import bpy


def frame_path(pattern: str, frame: int, suffix: str = "") -> str:
    path = bpy.path.abspath(pattern)
    runs = list(re.finditer(r"#+", path))
    if runs:
        g = runs[-1]
        path = path[: g.start()] + str(frame).zfill(len(g.group())) + path[g.end():]
    else:
        root, ext = os.path.splitext(path)
        path = f"{root}{frame:04d}{ext}"
    if suffix:
        root, ext = os.path.splitext(path)
        path = f"{root}_{suffix}{ext}"
    return path


def main(argv) -> int:
    p = argparse.ArgumentParser(prog="render_frames.py", description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, nargs=2, metavar=("A", "B"), help="first and last frame (default: the scene's)")
    p.add_argument("--out", default="//render/frame_####.png", help="image path, #### = frame, // = next to the .blend")
    p.add_argument("--object", action="append", help="only these objects (default: every volume shown)")
    args = p.parse_args(argv)
    scene = bpy.context.scene
    a, b = args.frames or (scene.frame_start, scene.frame_end)
    obs = [o for o in scene.objects if o.type == "MESH" and getattr(o, "tetra", None) and o.tetra.is_tetra
           and (o.name in args.object if args.object else o.tetra.show_volume)]
    if not obs:
        print("render_frames: no tetrahedral volume to render (tick Volume on the object, or pass --object)", file=sys.stderr)
        return 1
    failed = 0
    for f in range(a, b + 1):
        scene.frame_set(f)
        for ob in obs:
            bpy.context.view_layer.objects.active = ob
            out = frame_path(args.out, f, ob.name if len(obs) > 1 else "")
            os.makedirs(os.path.dirname(out) or ".", exist_ok=True)
            try:
                bpy.ops.tetra.render_image(filepath=out)
                print(f"render_frames: frame {f}: {out}")
            except RuntimeError as e:
                failed += 1
                print(f"render_frames: frame {f}, {ob.name}: {e}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    sys.exit(main(argv))
