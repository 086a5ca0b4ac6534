"""Image error of cell orders against the exact reference renderer.

For each mesh (the samples and the real meshes in ../shared/data) and several views, renders
the exact CPU reference, then composites the same segments through the pre-integration table
in the order of each sorter (convexified MPVO "convex", MPVO without convexification "nc",
centroid depth sort "centroid"), and prints the fraction of pixels whose error (max over
RGBA) exceeds 1/255, the 99th percentile error, and the time of each path. The "convex" row
is the table's own error (the order is exact); the others add the error of a wrong order.

    .venv/bin/python bench/image_error.py --quick            # small samples, 96 px, ~minutes
    .venv/bin/python bench/image_error.py                    # all samples + real meshes, 256 px
    .venv/bin/python bench/image_error.py --out /tmp/img     # also PNG images and error maps

View "A" is the sample's artifact view from sample_scenes.views (its own transfer function
and light), where MPVO-NC is known to sort wrong.
"""
from __future__ import annotations

import argparse
import glob
import os
import sys
import time

import numpy as np

from tetra_convexify.core.camera import Camera
from tetra_convexify.core.cpu_render.compositor import difference_image, render_order, table_for
from tetra_convexify.core.image_io import write_image
from tetra_convexify.core.optics.lighting import Light
from tetra_convexify.core.optics.preintegrate import default_ref_length
from tetra_convexify.core.cpu_render.reference_render import render_exact
from tetra_convexify.core.optics.transfer import TransferFunction, suggest_density_scale

DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "shared", "data")
QUICK_SAMPLES = {"tunnel_block": 1, "gears": 2, "cavity_sphere": 4, "oring_seam": 6}
REAL = ["fire_room", "fea_bracket_kiefer", "bucky", "comb"]
VIEWS = [(1.0, 0.8, -0.6), (-0.7, 0.3, -0.9), (0.2, -1.0, 0.35), (-0.9, -0.6, 0.2)]


def load_meshes(quick: bool, only):
    from tetra_convexify.sample_scenes.generators import DEFAULT_SIZES, SAMPLES, make_sample

    names = QUICK_SAMPLES if quick else {k: DEFAULT_SIZES[k] for k in SAMPLES if k not in ("pinwheel_bars", "cube_grid")}
    for name, size in names.items():
        if not only or name in only:
            yield name, lambda name=name, size=size: make_sample(name, size)
    try:
        from tetra_convexify.core.mesh.readers import read_mesh
    except ImportError:
        print("# core.readers not available: real meshes skipped")
        return
    for name in (REAL[:1] if quick else REAL):
        files = sorted(glob.glob(os.path.join(DATA, name, "*.off")))
        if (not only or name in only) and files:
            yield name, lambda f=files[0]: read_mesh(f)
        elif not files:
            print(f"# {name}: no .off file under {DATA}")


def sorters():
    """method -> callable(mesh, graph, eye) -> SortResult, for the sorters that exist."""
    try:
        from tetra_convexify.core.visibility.sort import sort_view
    except ImportError:
        print("# core.baselines not available: only the reference is timed")
        return {}
    return {m: (lambda mesh, graph, eye, m=m: sort_view(m, mesh, graph, eye=eye)) for m in ("convex", "nc", "centroid")}


def views_for(name, mesh, nviews, size, tf, light, field):
    """(label, camera, tf, light, field): the fitted generic views, then the sample's
    'artifacts' view from sample_scenes.views (where MPVO-NC is known to fail), if any."""
    for v in range(nviews):
        yield str(v), Camera.fit(mesh.bounds, VIEWS[v], size, size), tf, light, field
    try:
        from tetra_convexify.sample_scenes import views as presets
        vp = presets.view_preset(name)
    except (ImportError, KeyError):
        return
    if vp.artifacts is not None:
        yield ("A", presets.view_camera(mesh, name, size, size, artifacts=True),
               presets.view_transfer_function(mesh, name, artifacts=True), presets.view_light(name),
               presets.view_field(mesh, name))


def build_graph(mesh):
    try:
        from tetra_convexify.core.convexify.cutting import convexify
        from tetra_convexify.core.visibility.sortgraph import build_sort_graph
    except ImportError as e:
        print(f"# convexification not available ({e}): 'convex' skipped")
        return None, 0.0
    t = time.perf_counter()
    try:
        graph = build_sort_graph(mesh, convexify(mesh))
    except Exception as e:  # report and go on with the other orders
        print(f"# convexification failed ({type(e).__name__}: {e}): 'convex' skipped")
        return None, time.perf_counter() - t
    return graph, time.perf_counter() - t


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="small samples, one real mesh, 96 px, 2 views")
    ap.add_argument("--size", type=int, default=None, help="image width = height (default 256, quick 96)")
    ap.add_argument("--views", type=int, default=None, help="views per mesh (default 3, quick 2)")
    ap.add_argument("--mesh", action="append", default=[], help="only these meshes (repeatable)")
    ap.add_argument("--light", default="diffuse", choices=["none", "ambient", "diffuse", "specular"])
    ap.add_argument("--tf", default="rainbow", help="transfer function preset")
    ap.add_argument("--optical-depth", type=float, default=6.0,
                    help="peak density such that the bounding-box diagonal has this optical depth")
    ap.add_argument("--out", default=None, help="folder for reference/order PNGs and error maps")
    ap.add_argument("--no-convex", action="append", default=[], metavar="MESH",
                    help="skip convexification (and the 'convex' order) for this mesh (repeatable)")
    a = ap.parse_args(argv)
    size = a.size or (96 if a.quick else 256)
    nviews = min(a.views or (2 if a.quick else 3), len(VIEWS))
    light = Light.preset(a.light)
    methods = sorters()
    if a.out:
        os.makedirs(a.out, exist_ok=True)
    print(f"# image error against the exact reference: {size}x{size}, light {a.light}, tf {a.tf}, "
          f"table 128x128x64; err = max |RGBA difference| per pixel")
    head = f"{'mesh':<20}{'tets':>9}{'view':>5} {'method':<9}{'>1/255':>9}{'p99/255':>9}{'sort ms':>9}{'render s':>9}{'vs exact':>9}"
    print(head)
    print("-" * len(head))
    summary = {}
    for name, make in load_meshes(a.quick, a.mesh):
        mesh = make()
        field = next(iter(mesh.point_data))
        lo, hi = mesh.field_range(field)
        tf = TransferFunction.preset(a.tf, lo, hi, density=suggest_density_scale(mesh.bounds, a.optical_depth))
        graph, conv_s = build_graph(mesh) if "convex" in methods and name not in a.no_convex else (None, 0.0)
        ref_len = default_ref_length(mesh.points, mesh.tets)
        t = time.perf_counter()
        table = table_for(tf.extended(lo, hi), ref_len)  # the table spans the data (see compositor)
        table_s = time.perf_counter() - t
        print(f"# {name}: {mesh.n_tets} tets, convex={mesh.is_convex()}, convexify+graph {conv_s:.2f} s, table {table_s:.2f} s")
        for v, cam, vtf, vlight, vfield in views_for(name, mesh, nviews, size, tf, light, field):
            vtable = table if vtf is tf else table_for(vtf.extended(*mesh.field_range(vfield)), ref_len)
            t = time.perf_counter()
            ref = render_exact(mesh, cam, vtf, vlight, field=vfield)
            ref_s = time.perf_counter() - t
            covered = ref[..., 3] > 1 / 255
            print(f"{name:<20}{mesh.n_tets:>9}{v:>5} {'exact':<9}{'':>9}{'':>9}{'':>9}{ref_s:>9.2f}{1.0:>9.2f}")
            if a.out:
                write_image(os.path.join(a.out, f"{name}_v{v}_exact.png"), ref, background=(1, 1, 1))
            for method, sort in methods.items():
                if method == "convex" and graph is None:
                    continue
                g = graph if method != "centroid" else None  # nc uses its tet part, or builds its own
                t = time.perf_counter()
                res = sort(mesh, g, cam.eye)
                sort_ms = 1000 * (time.perf_counter() - t)
                t = time.perf_counter()
                img = render_order(mesh, cam, vtf, res.order, res.group_spans, vlight, field=vfield, table=vtable)
                ren_s = time.perf_counter() - t
                err = difference_image(img, ref)
                frac = float((err > 1 / 255).mean())
                p99 = float(np.percentile(err[covered], 99)) if covered.any() else 0.0
                summary.setdefault((method, v == "A"), []).append(frac)
                print(f"{name:<20}{mesh.n_tets:>9}{v:>5} {method:<9}{frac:>9.4f}{p99 * 255:>9.2f}{sort_ms:>9.1f}"
                      f"{ren_s:>9.2f}{ren_s / ref_s:>9.2f}")
                if a.out:
                    write_image(os.path.join(a.out, f"{name}_v{v}_{method}.png"), img, background=(1, 1, 1))
                    emap = np.clip(err / (8 / 255), 0, 1)  # red = error >= 8/255
                    write_image(os.path.join(a.out, f"{name}_v{v}_{method}_err.png"),
                                np.dstack([emap, np.zeros_like(emap), np.zeros_like(emap), np.maximum(emap, 0)]).astype(np.float32),
                                background=(1, 1, 1))
            sys.stdout.flush()
    print("-" * len(head))
    print("# p99 in units of 1/255 over covered pixels; '>1/255' over all pixels")
    for (method, art), fr in sorted(summary.items()):
        kind = "artifact views" if art else "generic views"
        print(f"# {method:<9} {kind:<15} mean fraction of pixels > 1/255: {np.mean(fr):.4f}  (max {np.max(fr):.4f}, {len(fr)} views)")


if __name__ == "__main__":
    main()
