"""The native sort's two queue loops (tc_sort_view, before a stall) on the same graphs.

    .venv/bin/python bench/sort_kahn.py [--samples gears:2 proxy:4 spx_like] [--tunnels 25000 691092]
                                        [--plain comb fire_room] [--views 12]

tc_sort_view runs the Kahn queue with branches when imaginary cells' rows hold under a
twentieth of the graph's half-edges, and branch-free otherwise; both build the same queue. A
kernel bound with n_tets = n counts every node as a tet (branches), with n_tets = 0 none
(branch-free), so the two loops can be timed on one graph; the orders are checked equal.
Graphs: samples convexified at k = 20 (bench/sort.py's sample_case), the tunnel block with
its hand-made boxes and convexified by core.convexify, and real meshes without imaginary cells ("plain": the tets' graph
alone, as the tets-only sort sees it). Per graph: the share of half-edges in imaginary rows,
the median over the views of the best of 7 for each loop, their ratio (> 1: branch-free is
faster), and the loop the kernel picks.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sort import sample_case, tunnel_case, views_for  # noqa: E402

from tetra_convexify.core import native  # noqa: E402
from tetra_convexify.core.camera import view_vector  # noqa: E402
from tetra_convexify.core.visibility.sortgraph import build_sort_graph, native_tables  # noqa: E402

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"


def homogeneous(view):
    kind, v = view_vector(view.get("eye"), view.get("direction"))
    return np.r_[v, 1.0] if kind == "eye" else np.r_[-v, 0.0]


def best_of(f, n=7):
    t = []
    for _ in range(n):
        t0 = time.perf_counter()
        f()
        t.append(time.perf_counter() - t0)
    return min(t)


def time_loops(label, mesh, graph, n_views):
    ptr, he = native_tables(graph)
    args = (graph.n_nodes, ptr, he, graph.src, graph.dst, graph.plane)
    branchy, free = native.ViewKernel(*args, graph.n_nodes), native.ViewKernel(*args, 0)
    hs = [homogeneous(v) for v in views_for(mesh, n_views)]
    tb, tf = [], []
    for h in hs:
        a, b = branchy.sort(h), free.sort(h)
        assert all(np.array_equal(x, y) for x, y in zip(a[:5], b[:5])), "the two loops must give the same queue"
        tb.append(best_of(lambda: branchy.sort(h)))  # interleaved per view: load changes hit both
        tf.append(best_of(lambda: free.sort(h)))
    share = (int(ptr[-1]) - int(ptr[graph.n_tets])) / max(int(ptr[-1]), 1)
    mb, mf = float(np.median(tb)), float(np.median(tf))
    pick = "branch-free" if 20 * (int(ptr[-1]) - int(ptr[graph.n_tets])) >= int(ptr[-1]) else "branches"
    print(f"{label:>16} {mesh.n_tets:9d} {graph.n_imaginary:6d} {share:8.3f} | {mb * 1e3:9.3f} {mf * 1e3:11.3f} "
          f"{mb / mf:7.2f} | {pick}", flush=True)


def add_graph_args(ap, convexified_tunnels=(25_000, 118_500)):
    """The graphs' options, shared with bench/sort_ab.py."""
    ap.add_argument("--samples", nargs="*", default=["gears:2", "proxy:4", "spx_like"])
    ap.add_argument("--tunnels", nargs="*", type=int, default=[25_000, 691_092])
    ap.add_argument("--convexified-tunnels", nargs="*", type=int, default=list(convexified_tunnels),
                    help="the tunnel block convexified by core.convexify (k = 5: a few long boxes)")
    ap.add_argument("--plain", nargs="*", default=["comb", "fire_room"])
    ap.add_argument("--views", type=int, default=12)


def graphs(args):
    """(label, mesh, graph, views) of every graph the options name, built one at a time."""
    for spec in args.samples:
        mesh, conv = sample_case(spec)
        yield spec, mesh, build_sort_graph(mesh, conv), args.views
    for n in args.tunnels:
        mesh, conv = tunnel_case(n, "hand")
        yield f"tunnel {n}", mesh, build_sort_graph(mesh, conv), min(args.views, 4)
    for n in args.convexified_tunnels:
        mesh, conv = tunnel_case(n, "convexify")
        yield f"tunnel cx {n}", mesh, build_sort_graph(mesh, conv), min(args.views, 6)
    from tetra_convexify.core.mesh.readers import read_mesh

    for name in args.plain:
        path = DATA / name / f"{name}.off"
        if not path.exists():
            print(f"{name}: {path} not found, skipped")
            continue
        mesh = read_mesh(path)
        yield f"{name} plain", mesh, build_sort_graph(mesh, None), min(args.views, 6)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_graph_args(ap)
    args = ap.parse_args(argv)
    if native.kernel() != "native":
        sys.exit(f"the native kernels do not load here: {native.status()['reason']}")
    print(f"{'graph':>16} {'tets':>9} {'imag':>6} {'imag he':>8} | {'branches ms':>9} {'branch-free':>11} "
          f"{'ratio':>7} | kernel picks")
    for label, mesh, graph, n_views in graphs(args):
        time_loops(label, mesh, graph, n_views)


if __name__ == "__main__":
    main()
