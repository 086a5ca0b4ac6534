"""What the splits for sorting cost in cells and gain in the exact sort.

    .venv/bin/python bench/sort_splits.py [--samples gears:2 proxy:4 spx_like MESH.off ...]
                                          [--contacts 32] [--elongation 4] [--views 6]

Per sample (bench/sort.py's specs or a mesh file), convexified at k = 20, seed 0: the
paper's cells (no split), then with ``max_contacts`` (cells touching more boundary
triangles are cut across their longest axis) and with ``max_elongation`` (cells longer than
that many times their width). For each: cells, faces per cell, convexification time, the
exact sort per view (mpvo_order: median over the views of the best of 5) and its speed-up
over the paper's cells in the same run, and the share of the tets that MPVO's raw strongly
connected groups hold (median over the views): the groups the exact sort has to order.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sort import sample_mesh, views_for  # noqa: E402

from tetra_convexify.core.convexify.cutting import convexify  # noqa: E402
from tetra_convexify.core.visibility.mpvo import mpvo_order  # noqa: E402
from tetra_convexify.core.visibility.sortgraph import build_sort_graph  # noqa: E402


def measure(mesh, n_views: int, **split):
    t0 = time.perf_counter()
    conv = convexify(mesh, candidates=20, seed=0, **split)
    seconds = time.perf_counter() - t0
    graph = build_sort_graph(mesh, conv)
    mpvo_order(graph, mesh=mesh, eye=mesh.bounds[1] * 3)  # the per-graph tables, built once
    views = views_for(mesh, n_views)
    sort = [min(mpvo_order(graph, mesh=mesh, **v).sort_seconds for _ in range(5)) for v in views]
    raw = [sum(len(g) for g in mpvo_order(graph, mesh=mesh, resolve=False, **v).groups) / mesh.n_tets for v in views]
    faces = float(np.diff(np.asarray(conv.cell_face_offsets)).mean()) if conv.n_cells else 0.0
    return conv.n_cells, faces, seconds, float(np.median(sort)), float(np.median(raw))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--samples", nargs="+", default=["gears:2", "proxy:4", "spx_like"], metavar="SPEC")
    ap.add_argument("--contacts", type=int, nargs="*", default=[32], help="max_contacts values")
    ap.add_argument("--elongation", type=float, nargs="*", default=[4.0], help="max_elongation values")
    ap.add_argument("--views", type=int, default=6)
    args = ap.parse_args(argv)
    print(f"k = 20, seed 0; exact sort: median over {args.views} views of the best of 5; "
          "speed-up and cells against the paper's cells of the same sample in this run")
    head = (f"{'sample':>20} {'split':>16} {'cells':>7} {'x cells':>7} {'faces':>6} {'conv s':>7} "
            f"{'sort ms':>8} {'speed-up':>8} {'raw groups':>10}")
    print(head)
    print("-" * len(head))
    for spec in args.samples:
        mesh = sample_mesh(spec)
        runs = [("none", {})] + [(f"contacts {c}", {"max_contacts": c}) for c in args.contacts] + [
            (f"elongation {e:g}", {"max_elongation": e}) for e in args.elongation]
        base = None
        for label, split in runs:
            cells, faces, secs, sort, raw = measure(mesh, args.views, **split)
            base = base or (cells, sort)
            ratio = f"{cells / base[0]:7.3f}" if base[0] else f"{'-':>7}"  # a convex mesh has none
            print(f"{Path(spec).stem[:20]:>20} {label:>16} {cells:7d} {ratio} {faces:6.2f} "
                  f"{secs:7.1f} {sort * 1e3:8.2f} {base[1] / sort:8.2f} {100 * raw:9.0f}%", flush=True)


if __name__ == "__main__":
    main()
