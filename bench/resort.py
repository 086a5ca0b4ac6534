"""Re-sorting only when the order can have changed (core/visibility/reuse.py), on a camera
path of small steps: fraction of steps whose order is reused, time per step with reuse
against always re-sorting, measured in the same run.

    .venv/bin/python bench/resort.py [--meshes fire_room,bucky] [--steps 200] [--repeat 5]

Meshes from ../shared/data: fire_room (concave, convexified with k = 20) and bucky (convex,
tets only). Paths: a perspective eye orbiting the mesh centre at 2 bounding-box diagonals
(elevation 25 degrees) and an orthographic direction turning the same way, each with steps
of 0.01, 0.1 and 1 degree. "always" runs mpvo_order (the kernel the viewport uses) at every
step; "reuse" runs ReusedSort around the same sort (the sign check at every step, a sort only
when a sign changed or the last result had groups ordered by ray windows). Each figure is
the best of --repeat walks. Every reused order is compared with the always-sorted one of
the same step ("mismatch" must be 0).
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from tetra_convexify.core import native
from tetra_convexify.core.convexify.cutting import convexify
from tetra_convexify.core.mesh.readers import read_mesh
from tetra_convexify.core.visibility.mpvo import mpvo_order
from tetra_convexify.core.visibility.reuse import ReusedSort
from tetra_convexify.core.visibility.sortgraph import build_sort_graph

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
MESHES = {"fire_room": ("fire_room/fire_room.vtu", 20), "bucky": ("bucky/bucky.vtu", None)}  # file, k (None: convex)


def path_views(mesh, kind: str, step_deg: float, n: int) -> list:
    lo, hi = mesh.bounds
    c, diag = (lo + hi) / 2, float(np.linalg.norm(hi - lo))
    a = np.radians(30.0 + step_deg * np.arange(n))
    el = np.radians(25.0)
    u = np.stack([np.cos(a) * np.cos(el), np.sin(a) * np.cos(el), np.full(n, np.sin(el))], axis=1)
    if kind == "eye":
        return [{"eye": c + 2.0 * diag * v} for v in u]
    return [{"direction": -v} for v in u]


def walk(sort, views):
    t = time.perf_counter()
    out = [sort(v) for v in views]
    return (time.perf_counter() - t) / len(views), out


def bench_path(mesh, graph, views, repeat: int):
    fresh = lambda v: mpvo_order(graph, mesh=mesh, **v)  # noqa: E731
    t_always = t_reuse = np.inf
    for _ in range(repeat):  # the orders are the same every walk; the times are the best
        t, always = walk(fresh, views)
        t_always = min(t_always, t)
        rs = ReusedSort(graph, fresh)
        t, reused = walk(rs, views)
        t_reuse = min(t_reuse, t)
    mismatch = sum(not np.array_equal(a.order, b.order) for a, b in zip(always, reused))
    resolved = sum(r.resolved_groups > 0 for r in always)
    return rs.reused / len(views), t_always, t_reuse, mismatch, resolved


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--meshes", default="fire_room,bucky")
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args(argv)
    print(f"kernel: {native.kernel()}; {a.steps} steps per path, best of {a.repeat} walks")
    print(f"{'mesh':10} {'tets':>8} {'interfaces':>10} {'path':5} {'step':>6} {'reused':>7} "
          f"{'always ms':>9} {'reuse ms':>9} {'ratio':>6} {'resolved':>8} {'mismatch':>8}")
    for name in a.meshes.split(","):
        rel, k = MESHES[name]
        if not (DATA / rel).is_file():
            print(f"{name}: {DATA / rel} not found, skipped")
            continue
        mesh = read_mesh(DATA / rel)
        graph = build_sort_graph(mesh, convexify(mesh, candidates=k, seed=0) if k else None)
        for kind in ("eye", "dir"):
            for step in (0.01, 0.1, 1.0):
                frac, ta, tr, mis, res = bench_path(mesh, graph, path_views(mesh, kind, step, a.steps), a.repeat)
                print(f"{name:10} {mesh.n_tets:8d} {graph.n_interfaces:10d} {kind:5} {step:5g}° {100 * frac:6.1f}% "
                      f"{1e3 * ta:9.2f} {1e3 * tr:9.2f} {ta / tr:6.2f} {res:8d} {mis:8d}")
    print("ratio = always / reuse (> 1: reuse is faster); resolved = steps whose fresh order had groups "
          "ordered by ray windows (never reused)")


if __name__ == "__main__":
    main()
