"""Command line: ./run cli COMMAND ... (info, convexify, sort, render, batch).

Prints JSON on stdout; a bad input prints one line 'error: ...' on stderr and exits
with status 2 (set TETRA_DEBUG=1 to see tracebacks of unexpected errors).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import warnings

from .core.errors import MeshError


class UsageError(Exception):
    pass


def _mesh(path, field=None):
    from .core.mesh.readers import MeshWarning, read_mesh

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", MeshWarning)
        mesh = read_mesh(path, field=field)
    for w in caught:
        if issubclass(w.category, MeshWarning):
            print(f"warning: {w.message}", file=sys.stderr)
    return mesh


def cmd_info(args):
    mesh = _mesh(args.mesh)
    return {
        "file": str(args.mesh),
        "points": mesh.n_points,
        "tets": mesh.n_tets,
        "boundary_faces": int(len(mesh.boundary_faces)),
        "convex": bool(mesh.is_convex()),
        "volume": mesh.volume,
        "hull_volume": mesh.hull_volume,
        "bounds": mesh.bounds.tolist(),
        "fields": {k: list(mesh.field_range(k)) for k in mesh.point_data},
        "dropped": mesh.dropped,
        "reoriented": mesh.reoriented,
        "native": _native_status(),
    }


def _native_status():
    from .core import native

    return native.status()


def _view_args(sub):
    g = sub.add_mutually_exclusive_group(required=True)
    g.add_argument("--eye", nargs=3, type=float, metavar=("X", "Y", "Z"), help="perspective eye point")
    g.add_argument("--direction", nargs=3, type=float, metavar=("X", "Y", "Z"), help="orthographic view direction (into the scene)")
    sub.add_argument("--target", nargs=3, type=float, metavar=("X", "Y", "Z"), help="point looked at (default: mesh centre)")


def _convex_args(sub):
    sub.add_argument("--exterior", choices=["hull", "bbox"], default="hull")
    sub.add_argument("--candidates", type=int, default=20, help="k, candidate planes per cut")
    sub.add_argument("--seed", type=int, default=0)
    sub.add_argument("--max-elongation", type=float, default=0.0,
                     help="also split imaginary cells longer than this many times their width (0: off, the paper's "
                          "method); fewer spurious cyclic groups in tunnel-like meshes")


def _convexification(mesh, args):
    from .core.convexify.cutting import convexify

    if getattr(args, "cells", None):  # saved by convexify --save: checked against the mesh
        from .core.convexify.saved import load_cells

        return load_cells(args.cells, mesh)
    if args.candidates < 1:
        raise UsageError("--candidates must be at least 1")
    if args.max_elongation and args.max_elongation < 1:
        raise UsageError("--max-elongation must be at least 1 (or 0 for off)")
    return convexify(mesh, exterior=args.exterior, candidates=args.candidates, seed=args.seed,
                     max_elongation=args.max_elongation or None)


def cmd_convexify(args):
    mesh = _mesh(args.mesh)
    conv = _convexification(mesh, args)
    out = {"file": str(args.mesh), **conv.stats()}
    if args.export:
        from .core.convexify.export import export_cells

        export_cells(conv, args.export)
        out["export"] = str(args.export)
    if args.save:
        from .core.convexify.saved import save_cells

        save_cells(args.save, mesh, conv)
        out["save"] = str(args.save)
    return out


def _view(mesh, args):
    import numpy as np

    if args.direction is not None:
        d = np.asarray(args.direction, float)
        if not np.linalg.norm(d) > 0:
            raise UsageError("--direction must be a non-zero vector")
        return None, d / np.linalg.norm(d)
    return np.asarray(args.eye, float), None


def cmd_sort(args):
    import numpy as np

    from .core.visibility.sort import sort_view
    from .core.visibility.sortgraph import build_sort_graph

    mesh = _mesh(args.mesh)
    conv = _convexification(mesh, args) if args.method == "convex" else None
    graph = build_sort_graph(mesh, conv) if args.method != "centroid" else None
    eye, direction = _view(mesh, args)
    times = []
    if args.repeat < 1:
        raise UsageError("--repeat must be at least 1")
    import time

    for _ in range(args.repeat):
        t = time.perf_counter()
        res = sort_view(args.method, mesh, graph, eye=eye, direction=direction)
        times.append(time.perf_counter() - t)
    if args.out:
        np.save(args.out, np.asarray(mesh.cell_ids[res.order], dtype=np.int64))
    return {
        "file": str(args.mesh), "method": args.method, "tets": mesh.n_tets,
        "imaginary_cells": int(conv.n_cells) if conv is not None else 0,
        "aux_cells": int(conv.n_cells) if conv is not None else 0,  # the old name, for one release
        "cyclic_groups": [mesh.cell_ids[g].tolist() for g in res.groups],
        "sort_ms": 1000 * float(np.median(times)), "repeat": args.repeat,
        **({"out": str(args.out)} if args.out else {}),
    }


def _camera(mesh, args):
    import numpy as np

    from .core.camera import Camera

    w, h = args.size
    centre = mesh.bounds.mean(axis=0)
    if args.direction is not None:
        d = np.asarray(args.direction, float)
        if not np.linalg.norm(d) > 0:
            raise UsageError("--direction must be a non-zero vector")
        d = d / np.linalg.norm(d)
        # Parallel projection covering the mesh's bounding sphere, looking along d.
        radius = float(np.linalg.norm(mesh.bounds[1] - mesh.bounds[0])) / 2
        target = np.asarray(args.target, float) if args.target else centre
        return Camera(eye=target - 2 * radius * d, target=target, up=args.up, width=w, height=h,
                      orthographic=True, direction=d, ortho_scale=2.1 * radius)
    target = np.asarray(args.target, float) if args.target else centre
    return Camera(eye=args.eye, target=target, up=args.up, fov_deg=args.fov, width=w, height=h)


def cmd_render(args):
    import time

    from .core.optics.lighting import Light
    from .core.optics.transfer import PRESETS, load_transfer_function, suggest_density_scale

    if not str(args.out).lower().endswith((".png", ".exr")):
        raise UsageError(f"--out {args.out}: the image must end in .png or .exr")
    if min(args.size) < 1:
        raise UsageError("--size needs positive width and height")

    mesh = _mesh(args.mesh, field=args.field)
    field = args.field or next(iter(mesh.point_data), None)
    if field is None:
        raise UsageError(f"{args.mesh}: the mesh has no point scalar field to render")
    lo, hi = mesh.field_range(field)
    if not hi > lo:
        hi = lo + 1.0
    try:
        tf = load_transfer_function(args.tf, lo, hi)
    except (ValueError, OSError) as e:
        raise UsageError(f"--tf {args.tf}: {e}") from None
    # Presets have peak density 1 per world unit: scale so that the mesh is neither empty
    # nor opaque at --density-scale 1 (optical depth 4 across the bounding box).
    density = args.density_scale * (suggest_density_scale(mesh.bounds) if args.tf in PRESETS else 1.0)
    camera = _camera(mesh, args)
    light = Light.preset(args.light)
    t0 = time.perf_counter()
    order = spans = None
    sort_ms = None
    if args.method != "exact":
        from .core.visibility.sort import sort_view
        from .core.visibility.sortgraph import build_sort_graph

        conv = _convexification(mesh, args) if args.method == "convex" else None
        graph = build_sort_graph(mesh, conv) if args.method != "centroid" else None
        eye, direction = (None, camera.forward) if camera.orthographic else (camera.eye, None)
        t = time.perf_counter()
        res = sort_view(args.method, mesh, graph, eye=eye, direction=direction)
        sort_ms = 1000 * (time.perf_counter() - t)
        order, spans = res.order, res.group_spans
    t1 = time.perf_counter()
    if args.engine == "gpu":
        if order is None:
            raise UsageError("--engine gpu draws cells in a sorted order: use --method convex, nc or centroid")
        import bpy  # noqa: F401  (the gpu module comes with Blender)

        from .core.cpu_render.compositor import table_for
        from .core.optics.preintegrate import default_ref_length
        from .gpu_draw.offscreen import render_offscreen

        # over the whole data range: the GPU clamps s_f and s_b separately (see volume_source)
        table = table_for(tf.extended(*mesh.field_range(field)), default_ref_length(mesh.points, mesh.tets), density)
        rgba = render_offscreen(mesh, camera, table, order, spans, light=light, field=field)
    else:
        from .core.cpu_render.compositor import render_image

        if order is None:
            rgba = render_image(mesh, camera, tf, "exact", light=light, density_scale=density, field=field)
        else:
            rgba = render_image(mesh, camera, tf, "order", order=order, group_spans=spans, light=light,
                                density_scale=density, field=field)
    render_s = time.perf_counter() - t1
    from .core.image_io import write_image

    write_image(args.out, rgba)
    return {"file": str(args.mesh), "out": str(args.out), "method": args.method, "engine": args.engine,
            "size": list(args.size), "field": field, "tets": mesh.n_tets, "sort_ms": sort_ms,
            "render_seconds": render_s, "total_seconds": time.perf_counter() - t0,
            "coverage": float((rgba[..., 3] > 1.0 / 255).mean())}


def cmd_batch(args):
    """Run tools/batch.py in Blender (the venv's bpy) with the built extension installed
    into a private user folder, exactly as `blender -b -P tools/batch.py -- ...` would."""
    import sys as _sys
    from pathlib import Path

    root = Path(__file__).resolve().parent
    _sys.path.insert(0, str(root / "tools"))
    from blender_env import built_zip, run_script

    rc = run_script(root / "tools" / "batch.py", args.rest, root / ".cache" / "batch_user", built_zip())
    if rc != 0:
        raise UsageError(f"batch failed (exit {rc})")
    return None


COMMANDS = {"info": cmd_info, "convexify": cmd_convexify, "sort": cmd_sort, "render": cmd_render, "batch": cmd_batch}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="./run cli", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("info", help="mesh statistics as JSON")
    s.add_argument("mesh")
    s = sub.add_parser("convexify", help="split the exterior into imaginary convex cells; stats as JSON")
    s.add_argument("mesh")
    _convex_args(s)
    s.add_argument("--export", help="write the cells (.obj .ply .stl .glb .gltf)")
    s.add_argument("--save", help="CELLS.npz: keep the convexification for sort/render --cells")
    s = sub.add_parser("sort", help="back-to-front order for one view; timing as JSON")
    s.add_argument("mesh")
    _view_args(s)
    s.add_argument("--method", choices=["convex", "nc", "centroid"], default="convex")
    _convex_args(s)
    s.add_argument("--out", help="ORDER.npy: tet ids of the input file, back to front")
    s.add_argument("--repeat", type=int, default=1, help="median of N sorts")
    s.add_argument("--cells", help="CELLS.npz from convexify --save (instead of convexifying again)")
    s = sub.add_parser("render", help="render an image (CPU exact/compositor, or the GPU path)")
    s.add_argument("mesh")
    _view_args(s)
    s.add_argument("--out", required=True, help="image file: .png (8-bit sRGB) or .exr (linear float, premultiplied)")
    s.add_argument("--size", nargs=2, type=int, default=(256, 256), metavar=("W", "H"))
    s.add_argument("--fov", type=float, default=30.0, help="vertical field of view in degrees")
    s.add_argument("--up", nargs=3, type=float, metavar=("X", "Y", "Z"), help="up vector (default +Z, or +Y looking along Z)")
    s.add_argument("--method", choices=["exact", "convex", "nc", "centroid"], default="exact")
    s.add_argument("--tf", default="rainbow", help="preset name or transfer-function JSON file")
    s.add_argument("--density-scale", type=float, default=1.0, help="multiplies the density")
    s.add_argument("--light", choices=["none", "ambient", "diffuse", "specular"], default="none")
    s.add_argument("--field", help="point field (default: the first)")
    s.add_argument("--engine", choices=["cpu", "gpu"], default="cpu")
    s.add_argument("--cells", help="CELLS.npz from convexify --save (instead of convexifying again)")
    _convex_args(s)
    s = sub.add_parser("batch", help="tools/batch.py in Blender: convexify a folder, export, turntable frames, report")
    s.add_argument("rest", nargs=argparse.REMAINDER, help="arguments of tools/batch.py (--input DIR --output DIR ...)")
    for extra in _EXTRA_PARSERS:
        extra(sub)
    return p


_EXTRA_PARSERS = []


def main(argv=None) -> int:
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["batch"]:  # everything after "batch" belongs to tools/batch.py
        args = argparse.Namespace(command="batch", rest=argv[1:])
    else:
        args = parser.parse_args(argv)
    from .core.native import NativeUnavailable

    try:
        result = COMMANDS[args.command](args)
    except (MeshError, UsageError, NativeUnavailable) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except Exception as e:  # a clear line for the user; the trace only on request
        if os.environ.get("TETRA_DEBUG"):
            raise
        print(f"error: {type(e).__name__}: {e}", file=sys.stderr)
        return 1
    if result is not None:
        from .core import native

        result.setdefault("kernel", native.kernel())  # which path the hot kernels took
        print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
