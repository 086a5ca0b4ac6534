"""Per-view visibility sort speed, 10k to 1.3M tets, all methods side by side in one run.

    .venv/bin/python bench/sort.py [--quick] [--views N] [--sizes 10000 100000 ...]
                                   [--conv hand|convexify|both] [--samples gears:2 proxy:4]

Mesh: the tunnel block sample (a block with three square tunnels, genus 3, concave) at
the smallest size reaching each target. Two convexifications (``--conv``, default both):
"hand", the exact one built from the voxel mask (one imaginary box per removed voxel,
about 1.8% of the tet count, each with up to 24 contacts: many small cells), and
"convexify", core.convexify's (3 long boxes with thousands of contacts each).

Methods, each the median over the views (perspective eyes around the mesh and
orthographic directions) of the best of --repeat sorts, per-view work only (graphs and cell centres are built once):
  native    exact MPVO on tets + imaginary cells, compiled kernel (core/native)
  numpy     the same sort on the numpy path (the reference; TETRA_CONVEXIFY_KERNEL=numpy)
  plain     the native kernel on the tets only (no imaginary cells, no heuristic)
  nc        MPVO-NC: tets only + Williams' depth heuristic (core.baselines.mpvo_nc_order, numpy)
  vtk       vtkCellCenterDepthSort: InitTraversal + draining GetNextCells
Ratios printed, all from the same run: vtk/native (>= 1: the exact sort is at least as
fast as VTK's approximate one), numpy/native, native/plain (the convexification penalty
on one kernel). Mc/s = million tets per second. The last columns put the native kernel
against memory bandwidth: bytes it touches per view (streams and random accesses,
counted from the graph's sizes) over a numpy copy's bandwidth measured at the start.
Default: 10k to 1.3M tets with the hand-made boxes, 2 to 4 minutes on the shared 2 cores.
"""
from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

from tetra_convexify.core.visibility.baselines import centroid_order, mpvo_nc_order
from tetra_convexify.core import native
from tetra_convexify.core.visibility.mpvo import mpvo_order
from tetra_convexify.core.visibility.sortgraph import build_sort_graph
from tetra_convexify.sample_scenes.gen_blocks import tunnel_keep  # noqa: E402
from tetra_convexify.sample_scenes.generators import size_for  # noqa: E402


def vtk_sorter(mesh):
    try:
        import vtk
        from vtk.util.numpy_support import numpy_to_vtk, numpy_to_vtkIdTypeArray
    except ImportError:
        return None
    ug = vtk.vtkUnstructuredGrid()
    pts = vtk.vtkPoints()
    pts.SetData(numpy_to_vtk(mesh.points, deep=True))
    ug.SetPoints(pts)
    cells = vtk.vtkCellArray()
    off = np.arange(0, 4 * mesh.n_tets + 1, 4, dtype=np.int64)
    cells.SetData(numpy_to_vtkIdTypeArray(off, deep=True),
                  numpy_to_vtkIdTypeArray(mesh.tets.ravel().astype(np.int64), deep=True))
    ug.SetCells(vtk.VTK_TETRA, cells)
    cam = vtk.vtkCamera()
    s = vtk.vtkCellCenterDepthSort()
    s.SetInput(ug)
    s.SetCamera(cam)
    s.SetModelTransform(vtk.vtkMatrix4x4())
    s.SetDirectionToBackToFront()
    center = mesh.bounds.mean(axis=0)

    def run(view):
        if "eye" in view:
            cam.SetPosition(*view["eye"])
            cam.SetFocalPoint(*center)
        else:
            cam.SetPosition(*(center - 10 * np.asarray(view["direction"])))
            cam.SetFocalPoint(*center)
        t0 = time.perf_counter()
        s.InitTraversal()
        n = 0
        while True:
            a = s.GetNextCells()
            if a is None:
                break
            n += a.GetNumberOfTuples()
        dt = time.perf_counter() - t0
        assert n == mesh.n_tets
        return dt

    run({"eye": center + 10})  # first call computes and caches the cell centres
    return run


def views_for(mesh, n, seed=0):
    rng = np.random.default_rng(seed)
    lo, hi = mesh.bounds
    c, R = (lo + hi) / 2, np.linalg.norm(hi - lo)
    out = []
    for i in range(n):
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        out.append({"eye": c + d * R * 1.5} if i % 2 == 0 else {"direction": d})
    return out


def copy_bandwidth(nbytes: int = 256 << 20, repeat: int = 5) -> float:
    """Bytes per second of a large numpy copy (read + write counted)."""
    a = np.ones(nbytes // 8)
    b = np.empty_like(a)
    best = min(_timed(lambda: np.copyto(b, a)) for _ in range(repeat))
    return 2 * a.nbytes / best


def _timed(f):
    t = time.perf_counter()
    f()
    return time.perf_counter() - t


def kernel_bytes(graph) -> int:
    """Bytes tc_sort_view touches for one acyclic view: per interface the plane read and
    its sign written; per half-edge (other, code) and the sign read in the in-degree pass,
    its direction byte written there and read again with (other, code) in the queue; per
    emitted edge an in-degree read-modify-write; per node ptr twice, the in-degree written,
    the queue written and read."""
    n, e = graph.n_nodes, graph.n_interfaces
    return e * (32 + 1) + 2 * e * (8 + 1 + 1 + 1 + 8) + e * 8 + n * (8 + 4 + 8)


def _with_kernel(name, f):
    old = os.environ.get(native.ENV_KERNEL)
    os.environ[native.ENV_KERNEL] = name
    try:
        return f()
    finally:
        if old is None:
            os.environ.pop(native.ENV_KERNEL)
        else:
            os.environ[native.ENV_KERNEL] = old


def tunnel_case(target: int, conv_kind: str):
    """The tunnel block of about ``target`` tets, with hand-made or convexified cells."""
    size = size_for("tunnel_block", target)
    if conv_kind == "convexify":
        from tetra_convexify.core.convexify.cutting import convexify
        from tetra_convexify.sample_scenes.generators import make_sample

        mesh = make_sample("tunnel_block", size)
        return mesh, convexify(mesh, candidates=5, seed=0)
    from tetra_convexify.sample_scenes.gen_blocks import voxel_mesh_and_boxes

    return voxel_mesh_and_boxes(tunnel_keep(size))


def sample_mesh(spec: str):
    """The mesh of ``name:size`` of a sample (or ``proxy:size``, the SPX-like channel
    cylinder; ``spx_like``, the unstructured gmsh one of bench/make_spx_like.py; or a mesh
    file's path)."""
    name, _, size = spec.partition(":")
    if name == "spx_like" or Path(name).suffix in (".off", ".vtu", ".vtk"):
        from tetra_convexify.core.mesh.readers import read_mesh

        return read_mesh(ROOT / "bench" / "data" / "spx_like_gmsh.off" if name == "spx_like" else Path(name))
    if name == "proxy":
        from tetra_convexify.sample_scenes.gen_channels import make_channel_cylinder

        return make_channel_cylinder(size=int(size or 4))
    from tetra_convexify.sample_scenes.generators import make_sample

    return make_sample(name, int(size)) if size else make_sample(name)


def sample_case(spec: str):
    """sample_mesh(spec) convexified at k = 20, seed 0: meshes with many imaginary cells
    and cyclic groups."""
    from tetra_convexify.core.convexify.cutting import convexify

    mesh = sample_mesh(spec)
    return mesh, convexify(mesh, candidates=20, seed=0)


def bench_one(mesh, conv, n_views: int, repeat: int = 3):
    t0 = time.perf_counter()
    graph = build_sort_graph(mesh, conv)
    tets_graph = graph.tets_only
    mesh.centroids  # cached for the NC heuristic (VTK caches its centres too)
    for g in (graph, tets_graph):  # build the per-graph tables of both paths
        for k in ("native", "numpy"):
            _with_kernel(k, lambda: mpvo_order(g, eye=mesh.bounds[1] * 3))
    build = time.perf_counter() - t0
    vtk_run = vtk_sorter(mesh)
    views = views_for(mesh, n_views)
    times = {k: [] for k in ("native", "numpy", "plain", "nc", "vtk")}
    levels = []
    for v in views:  # interleave the methods so that load changes hit all alike
        best = {k: [] for k in times}
        for _ in range(repeat):
            r = _with_kernel("native", lambda: mpvo_order(graph, mesh=mesh, **v))
            best["native"].append(r.sort_seconds)
            best["numpy"].append(_with_kernel("numpy", lambda: mpvo_order(graph, mesh=mesh, **v)).sort_seconds)
            best["plain"].append(_with_kernel("native", lambda: mpvo_order(tets_graph, mesh=mesh, **v)).sort_seconds)
            best["nc"].append(_with_kernel("numpy", lambda: mpvo_nc_order(graph, mesh=mesh, **v)).sort_seconds)
            if vtk_run is not None:
                best["vtk"].append(vtk_run(v))
        levels.append(r.levels)
        for k, t in best.items():  # the best of the repeats: the least disturbed by other load
            if t:
                times[k].append(min(t))
    med = {k: float(np.median(t)) if t else float("nan") for k, t in times.items()}
    return mesh, graph, build, med, int(np.median(levels))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="10k and 100k tets, 4 views")
    ap.add_argument("--sizes", type=int, nargs="*", default=None, help="target tet counts")
    ap.add_argument("--views", type=int, default=None, help="views per size (default 6, quick 4)")
    ap.add_argument("--repeat", type=int, default=3, help="sorts per view and method; the fastest counts")
    ap.add_argument("--conv", choices=("hand", "convexify", "both"), default="hand",
                    help="imaginary cells: exact voxel boxes built by hand, core.convexify, or both")
    ap.add_argument("--samples", nargs="*", default=[], metavar="NAME:SIZE",
                    help="also samples convexified at k = 20 (e.g. gears:2, proxy:4, spx_like, a mesh file): many imaginary cells, "
                         "cyclic groups ordered in the exact sort")
    args = ap.parse_args(argv)
    if native.kernel() != "native":
        print(f"warning: native kernels unavailable ({native.status()['reason']}); 'native' runs numpy")
    sizes = args.sizes if args.sizes is not None else (
        [10_000, 100_000] if args.quick else [10_000, 30_000, 100_000, 500_000, 1_300_000])  # --sizes alone: none
    n_views = args.views or (4 if args.quick else 6)
    bw = copy_bandwidth()
    print(f"per-view sort, median over {n_views} views of the best of {args.repeat}; Mc/s = million tets per second; "
          f"numpy copy bandwidth {bw / 1e9:.1f} GB/s (read + write)")
    head = (f"{'conv':>9} {'tets':>9} {'imag':>6} {'lvls':>5} {'build s':>7} | {'native':>14} {'numpy':>14} "
            f"{'plain':>14} {'nc':>14} {'vtk':>14} | {'vtk/native':>10} {'numpy/native':>12} {'native/plain':>12} "
            f"| {'B/tet':>6} {'bw ms':>6} {'bw/native':>9}")
    print(head)
    print("-" * len(head))
    kinds = ("hand", "convexify") if args.conv == "both" else (args.conv,)
    cases = [(kind, lambda n=n, kind=kind: tunnel_case(n, kind)) for n in sizes for kind in kinds]
    cases += [(Path(spec.split(":")[0]).stem[:9], lambda spec=spec: sample_case(spec)) for spec in args.samples]
    for kind, make in cases:
        mesh, graph, build, med, lv = bench_one(*make(), n_views, args.repeat)
        cell = lambda k: f"{med[k] * 1e3:6.1f}ms {mesh.n_tets / med[k] / 1e6:5.1f}"  # noqa: E731
        nbytes = kernel_bytes(graph)
        print(f"{kind:>9} {mesh.n_tets:9d} {graph.n_imaginary:6d} {lv:5d} {build:7.2f} | {cell('native')} "
              f"{cell('numpy')} {cell('plain')} {cell('nc')} {cell('vtk')} | {med['vtk'] / med['native']:10.2f} "
              f"{med['numpy'] / med['native']:12.2f} {med['native'] / med['plain']:12.2f} "
              f"| {nbytes / mesh.n_tets:6.0f} {nbytes / bw * 1e3:6.2f} {nbytes / bw / med['native']:9.2f}", flush=True)


if __name__ == "__main__":
    main()
