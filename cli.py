"""Command line: ./run cli COMMAND ... (info, convexify, sort, render, batch).

Prints JSON on stdout; a bad input prints one line 'error: ...' on stderr and exits
with status 2 (set TETRA_DEBUG=1 to see tracebacks of unexpected errors).
"""
from __future__ import annotations

import argparse
import json
import os
import re
import sys
import warnings

from .cli_checks import UsageError, check_args
from .cli_checks import check_optical_depth as _check_optical_depth
from .cli_checks import one_line as _one_line
from .cli_checks import save_npy as _save_npy
from .cli_checks import split_cells_info as _split_cells_info
from .core.errors import MeshError


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors, and '-1e3', '-inf' read as numbers, not options."""

    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        self._negative_number_matcher = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|infinity|nan)$", re.I)

    def error(self, message):
        raise UsageError(f"{self.prog}: {message}")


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
    if _series_wanted(args):
        return cmd_info_series(args)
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
        "cell_fields": {k: list(mesh.field_range(k)) for k in mesh.cell_data},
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
    sub.add_argument("--restarts", type=int, default=1,
                     help="cut each exterior piece this many times with seeded streams, keep the fewest cells "
                          "(that many times the time; 1: the paper's single run)")
    sub.add_argument("--max-elongation", type=float, default=0.0,
                     help="also split imaginary cells longer than this many times their width (0: off, the paper's "
                          "method); fewer spurious cyclic groups in tunnel-like meshes")
    sub.add_argument("--max-contacts", type=int, default=0,
                     help="also split imaginary cells touching more than this many boundary triangles (0: off, the "
                          "paper's method); a few more cells, smaller cyclic groups, a faster exact sort")


def _convexification(mesh, args):
    from .core.convexify.cutting import convexify

    if getattr(args, "cells", None):  # saved by convexify --save: checked against the mesh
        from .core.convexify.saved import load_cells

        return load_cells(args.cells, mesh)
    if args.candidates < 1:
        raise UsageError("--candidates must be at least 1")
    if getattr(args, "restarts", 1) < 1:
        raise UsageError("--restarts must be at least 1")
    if args.max_elongation and args.max_elongation < 1:
        raise UsageError("--max-elongation must be at least 1 (or 0 for off)")
    return convexify(mesh, exterior=args.exterior, candidates=args.candidates, seed=args.seed,
                     max_elongation=args.max_elongation or None, restarts=getattr(args, "restarts", 1),
                     max_contacts=getattr(args, "max_contacts", 0) or None)


def cmd_convexify(args):
    mesh = _mesh(args.mesh)
    conv = _convexification(mesh, args)
    out = {"file": str(args.mesh), **conv.stats()}
    if args.export:
        from .core.convexify.export import export_cells

        try:
            export_cells(conv, args.export)
        except ValueError as e:  # e.g. a convex mesh has no imaginary cells to export
            raise UsageError(f"--export {args.export}: {e}") from None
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
    split = _split_cells_info(mesh, res.order, args.out)
    if args.out:
        _save_npy(args.out, np.asarray(mesh.cell_ids[res.order], dtype=np.int64))
    return {
        "file": str(args.mesh), "method": args.method, "tets": mesh.n_tets,
        "imaginary_cells": int(conv.n_cells) if conv is not None else 0,
        "aux_cells": int(conv.n_cells) if conv is not None else 0,  # the old name, for one release
        "cyclic_groups": [mesh.cell_ids[g].tolist() for g in res.groups],
        "sort_ms": 1000 * float(np.median(times)), "repeat": args.repeat,
        **({"out": str(args.out)} if args.out else {}), **split,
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
        try:
            return Camera(eye=target - 2 * radius * d, target=target, up=args.up, width=w, height=h,
                          orthographic=True, direction=d, ortho_scale=2.1 * radius)
        except ValueError as e:
            raise UsageError(f"camera: {e}") from None
    target = np.asarray(args.target, float) if args.target else centre
    try:
        return Camera(eye=args.eye, target=target, up=args.up, fov_deg=args.fov, width=w, height=h)
    except ValueError as e:  # e.g. the eye at the mesh centre, or up along the view
        raise UsageError(f"camera: {e}") from None


def _draw_image(engine, mesh, camera, tf, order, spans, light, density, field):
    """(rgba, peeling statistics) of ``mesh`` for ``camera``: the GPU renderer ("gpu", needs an
    order) or the CPU one (the exact reference without an order, else the table compositor)."""
    peel = {"groups": 0, "layers": 0, "max_group_layers": 0, "truncated_groups": 0}  # CPU: groups sorted per pixel
    if engine == "gpu":
        if order is None:
            raise UsageError("--engine gpu draws cells in a sorted order: use --method convex, nc or centroid")
        import bpy  # noqa: F401  (the gpu module comes with Blender)

        from .core.cpu_render.compositor import table_for
        from .core.optics.preintegrate import default_ref_length
        from .gpu_draw.offscreen import render_offscreen
        from .gpu_draw.renderer import VolumeRenderer

        # over the whole data range: the GPU clamps s_f and s_b separately (see volume_source)
        table = table_for(tf.extended(*mesh.field_range(field)), default_ref_length(mesh.points, mesh.tets), density)
        renderer = VolumeRenderer()
        renderer.set_mesh(mesh, field)
        renderer.set_tables(table)
        rgba = render_offscreen(mesh, camera, table, order, spans, light=light, field=field, renderer=renderer)
        return rgba, renderer.last_peel
    from .core.cpu_render.compositor import render_image

    if order is None:
        return render_image(mesh, camera, tf, "exact", light=light, density_scale=density, field=field), peel
    return render_image(mesh, camera, tf, "order", order=order, group_spans=spans, light=light,
                        density_scale=density, field=field), peel


def cmd_render(args):
    import time

    from .core.optics.lighting import Light
    from .core.optics.transfer import PRESETS, load_transfer_function, suggest_density_scale

    if not str(args.out).lower().endswith((".png", ".exr")):
        raise UsageError(f"--out {args.out}: the image must end in .png or .exr")
    if min(args.size) < 1:
        raise UsageError("--size needs positive width and height")
    if _series_wanted(args):
        return cmd_render_series(args)

    mesh = _mesh(args.mesh, field=args.field)
    field = args.field or next(iter(mesh.field_names), None)
    if field is None:
        raise UsageError(f"{args.mesh}: the mesh has no scalar field to render")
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
    _check_optical_depth(tf, density, mesh)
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
    rgba, peel = _draw_image(args.engine, mesh, camera, tf, order, spans, light, density, field)
    render_s = time.perf_counter() - t1
    if getattr(args, "legend", False):
        from .gpu_draw.legend import legend_over

        diag = float(sum((b - a) ** 2 for a, b in zip(*mesh.bounds)) ** 0.5)
        rgba = legend_over(rgba, tf.scaled(density), field, slab=0.1 * diag)
    from .core.image_io import write_image

    write_image(args.out, rgba)
    return {"file": str(args.mesh), "out": str(args.out), "method": args.method, "engine": args.engine,
            "size": list(args.size), "field": field, "tets": mesh.n_tets, "sort_ms": sort_ms,
            "render_seconds": render_s, "total_seconds": time.perf_counter() - t0,
            "coverage": float((rgba[..., 3] > 1.0 / 255).mean()),
            "cyclic_groups": 0 if spans is None else len(spans),
            "group_tets": 0 if spans is None else int(sum(b - a for a, b in spans)),
            "peel_layers": peel["layers"], "peel_truncated_groups": peel["truncated_groups"]}


def cmd_batch(args):
    """Run tools/batch.py in Blender (the venv's bpy) with the built extension installed
    into a private user folder, exactly as `blender -b -P tools/batch.py -- ...` would."""
    import sys as _sys
    from pathlib import Path

    root = Path(__file__).resolve().parent
    _sys.path.insert(0, str(root / "tools"))
    from blender_env import built_zip, run_script

    rc = run_script(root / "tools" / "batch.py", args.rest, root / ".cache" / "batch_user", built_zip())
    if rc not in (0, 2):  # 2: batch.py has printed its one-line errors (bad input)
        raise UsageError(f"batch failed (exit {rc})")
    return rc




# ---- time series ---------------------------------------------------------------------------

def _series_args(sub, render=False):
    sub.add_argument("--sequence", action="store_true",
                     help="treat MESH as one file of a numbered series (name_0001.vtu ...); .pvd and .series always are")
    if render:
        sub.add_argument("--frames", nargs=2, type=int, metavar=("A", "B"),
                         help="render steps A..B (0-based, inclusive) of the series; --out may hold #### for the step")
        sub.add_argument("--range", choices=["series", "step"], default="series",
                         help="transfer-function range of a preset: over the whole series (default) or per step")


def _series_wanted(args) -> bool:
    from .core.mesh.series import is_series_file

    return is_series_file(args.mesh) or bool(getattr(args, "sequence", False)) or getattr(args, "frames", None) is not None


def _open_series(args):
    from .core.mesh.series import Series

    return Series.open(args.mesh, sequence=True)


def cmd_info_series(args):
    s = _open_series(args)
    summary = s.scan()
    first = s.step_mesh(0)
    summary["fields"] = {n: {"kind": "cell" if n in first.cell_data else "point", "range": list(s.field_range(n))}
                         for n in first.field_names}
    summary["file"] = str(args.mesh)
    return summary


def _frame_path(pattern: str, k: int) -> str:
    """Blender's convention: the run of '#' is the zero-padded step number."""
    import re

    m = list(re.finditer(r"#+", pattern))
    if not m:
        root, ext = os.path.splitext(pattern)
        return f"{root}_{k:04d}{ext}"
    g = m[-1]
    return pattern[: g.start()] + str(k).zfill(len(g.group())) + pattern[g.end():]


def cmd_render_series(args):
    """Render steps A..B with one camera (from the first step); steps that share a mesh share
    one convexification and one order."""
    import time

    from .core.optics.lighting import Light
    from .core.optics.transfer import PRESETS, load_transfer_function, suggest_density_scale
    from .core.image_io import write_image

    s = _open_series(args)
    a, b = args.frames if args.frames is not None else (0, len(s) - 1)
    if not (0 <= a <= b < len(s)):
        raise UsageError(f"--frames {a} {b}: the series has steps 0..{len(s) - 1}")
    first = s.step_mesh(a)
    field = args.field or next(iter(first.field_names), None)
    if field is None:
        raise UsageError(f"{args.mesh}: the series has no scalar field to render")
    if field not in first.field_names:
        raise UsageError(f"--field {field}: not in the series (fields: {', '.join(first.field_names)})")
    series_lo, series_hi = s.field_range(field, range(a, b + 1))
    camera = _camera(first, args)
    light = Light.preset(args.light)
    density = args.density_scale * (suggest_density_scale(first.bounds) if args.tf in PRESETS else 1.0)
    orders, convexified, frames = {}, 0, []
    for k in range(a, b + 1):
        mesh = s.step_mesh(k)
        lo, hi = mesh.field_range(field) if args.range == "step" else (series_lo, series_hi)
        hi = hi if hi > lo else lo + 1.0
        try:
            tf = load_transfer_function(args.tf, lo, hi)
        except (ValueError, OSError) as e:
            raise UsageError(f"--tf {args.tf}: {e}") from None
        t0 = time.perf_counter()
        order = spans = None
        sort_ms = None
        if args.method != "exact":
            key = s.geometry_key(k)
            if key not in orders:  # once per distinct mesh: the camera does not move
                from .core.visibility.sort import sort_view
                from .core.visibility.sortgraph import build_sort_graph

                geo = s.geometry(k)
                conv = _convexification(geo, args) if args.method == "convex" else None
                convexified += conv is not None
                graph = build_sort_graph(geo, conv) if args.method != "centroid" else None
                eye, direction = (None, camera.direction) if camera.orthographic else (camera.eye, None)
                t = time.perf_counter()
                res = sort_view(args.method, geo, graph, eye=eye, direction=direction)
                sort_ms = 1000 * (time.perf_counter() - t)
                orders[key] = (res.order, res.group_spans)
            order, spans = orders[key]
        rgba, _ = _draw_image(args.engine, mesh, camera, tf, order, spans, light, density, field)
        out = _frame_path(str(args.out), k)
        os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
        write_image(out, rgba)
        frames.append({"step": k, "time": s.steps[k].time, "file": str(s.steps[k].path), "out": out,
                       "range": [lo, hi], "sort_ms": sort_ms, "seconds": time.perf_counter() - t0,
                       "coverage": float((rgba[..., 3] > 1.0 / 255).mean())})
    return {"series": str(args.mesh), "field": field, "method": args.method, "engine": args.engine,
            "size": list(args.size), "steps": len(s), "frames": frames, "meshes_sorted": len(orders),
            "convexifications": convexified}


COMMANDS = {"info": cmd_info, "convexify": cmd_convexify, "sort": cmd_sort, "render": cmd_render, "batch": cmd_batch}


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="./run cli", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("info", help="mesh statistics as JSON (a series: its steps, times and fields)")
    s.add_argument("mesh")
    _series_args(s)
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
    s.add_argument("--legend", action="store_true", help="draw a colour legend (scalar bar) into the image")
    _series_args(s, render=True)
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
    from .core import native

    try:
        with warnings.catch_warnings(record=True) as numeric:
            warnings.simplefilter("always", RuntimeWarning)
            if argv[:1] == ["batch"]:  # everything after "batch" belongs to tools/batch.py
                args = argparse.Namespace(command="batch", rest=argv[1:])
            else:
                args = parser.parse_args(argv)
                check_args(args)  # every argument and output before any work
            result = COMMANDS[args.command](args)
            if isinstance(result, dict):
                result.setdefault("kernel", native.kernel())  # which path the hot kernels took
            text = None if result is None or isinstance(result, int) else json.dumps(result, indent=1, allow_nan=False)
    except (MeshError, UsageError, native.NativeUnavailable) as e:
        print(f"error: {_one_line(e)}", file=sys.stderr)
        return 2
    except OSError as e:  # an output that cannot be written: the user's to fix
        print(f"error: {_one_line(e.filename or '')}: {e.strerror or e}", file=sys.stderr)
        return 2
    except MemoryError:
        print("error: out of memory (try a smaller --size or mesh)", file=sys.stderr)
        return 2
    except Exception as e:  # a clear line for the user; the trace only on request
        if os.environ.get("TETRA_DEBUG"):
            raise
        print(f"error: {type(e).__name__}: {_one_line(e)}", file=sys.stderr)
        return 1
    # Numerical warnings are summed up in one line (all of them with TETRA_DEBUG); others pass as they are.
    numeric, other = ([w for w in numeric if issubclass(w.category, RuntimeWarning) == k] for k in (True, False))
    if numeric and not os.environ.get("TETRA_DEBUG"):
        print(f"warning: {len(numeric)} numerical warning(s), first: {_one_line(numeric[0].message)}", file=sys.stderr)
    for w in (numeric if os.environ.get("TETRA_DEBUG") else []) + other:
        print(f"warning: {w.category.__name__}: {_one_line(w.message)}", file=sys.stderr)
    if isinstance(result, int):
        return result
    if text is not None:
        print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
