"""What a call into the compiled kernels costs beyond the kernel, against numpy's ndpointer.

    .venv/bin/python bench/call_overhead.py [--samples gears:2 proxy:4 spx_like] [--views 12]

1. Small-piece primitives of the convexification (``triangle_planes``, ``surface_volume``
   on a 60-triangle piece), called through core.native's wrappers, whose array argtype
   checks dtype and layout and passes a pointer, against the same C entry points bound
   here with ``numpy.ctypeslib.ndpointer`` argtypes (the binding before), same arrays.
2. The per-view sort of convexified samples: the whole ``mpvo_order`` (native.ViewKernel,
   the graph's tables bound once) against the same two kernels (tc_sort_view, then
   tc_order_groups when the view has groups) called through ndpointer bindings with every
   table passed per view, as the wrapper before did, followed by the same Python steps
   (mpvo's _resolved). Median over the views of the best of 5, warm caches; both orders
   are checked equal.
Ratios are ndpointer / now from the same run.
"""
from __future__ import annotations

import argparse
import ctypes
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sort import sample_case, views_for  # noqa: E402

from tetra_convexify.core import native  # noqa: E402
from tetra_convexify.core.visibility import mpvo  # noqa: E402
from tetra_convexify.core.visibility.mpvo import mpvo_order  # noqa: E402
from tetra_convexify.core.visibility.sortgraph import build_sort_graph, native_tables  # noqa: E402
from tetra_convexify.core.visibility.tet_pairs import _pair_inputs  # noqa: E402


def _nd(t):
    return np.ctypeslib.ndpointer(t, flags="C_CONTIGUOUS")


def ndpointer_bindings(lib):
    """The entry points again, with the ndpointer argtypes the loader used before."""
    i32, i64, vp, f64 = ctypes.c_int32, ctypes.c_int64, ctypes.c_void_p, ctypes.c_double
    a32, a8, au8, a64, af = _nd(np.int32), _nd(np.int8), _nd(np.uint8), _nd(np.int64), _nd(np.float64)

    def bind(name, res, *args):
        return ctypes.CFUNCTYPE(res, *args)(ctypes.cast(getattr(lib, name), vp).value)

    return {
        "tc_triangle_planes": bind("tc_triangle_planes", i32, i64, af, i64, a64, af, af, af),
        "tc_surface_volume": bind("tc_surface_volume", i32, i64, af, i64, a64, af, ctypes.POINTER(f64)),
        "tc_sort_view": bind("tc_sort_view", i32, i32, i32, a32, a32, a32, a32, af, af, a8, a32, a32,
                             ctypes.POINTER(i32), ctypes.POINTER(i32), i32, vp),
        "tc_order_groups": bind("tc_order_groups", i32, i32, i32, a32, a32, a8, a32, i32, a64, a32, af, au8, i32, af,
                                f64, a32, a32),
    }


def best(f, n=2000):
    f()
    t = time.perf_counter()
    for _ in range(n):
        f()
    return (time.perf_counter() - t) / n


def primitives(old):
    rng = np.random.default_rng(0)
    v, t = rng.random((40, 3)), rng.integers(0, 40, (60, 3))
    nt = len(t)

    def tp_old():
        n, d, a = np.empty((nt, 3)), np.empty(nt), np.empty(nt)
        old["tc_triangle_planes"](len(v), v, nt, t, n, d, a)

    def sv_old():
        out, c = np.empty(nt), ctypes.c_double(0.0)
        old["tc_surface_volume"](len(v), v, nt, t, out, ctypes.byref(c))

    for name, now, before in (("triangle_planes", lambda: native.triangle_planes(v, t), tp_old),
                              ("surface_volume", lambda: native.surface_volume(v, t), sv_old)):
        a, b = best(now), best(before)
        print(f"{name:>16}: now {a * 1e6:6.1f} us, ndpointer {b * 1e6:6.1f} us, ratio {b / a:5.2f}")


def old_order(old, graph, mesh, view):
    """mpvo's native path as it ran before: every table through ndpointer, per view."""
    t0 = time.perf_counter()
    kind, v = mpvo.view_vector(view.get("eye"), view.get("direction"))
    h = np.r_[v, 1.0] if kind == "eye" else np.r_[-v, 0.0]
    ptr, he = native_tables(graph)
    n, e, m = graph.n_nodes, len(graph.src), graph.n_tets
    seq, gp, sgn = np.empty(n, np.int32), np.empty(n + 1, np.int32), np.empty(e, np.int8)
    ng, nl = ctypes.c_int32(0), ctypes.c_int32(0)
    order = np.empty(m, np.int64)
    old["tc_sort_view"](n, e, ptr, he.reshape(-1), graph.src, graph.dst, graph.plane.reshape(-1), h, sgn, seq, gp,
                        ctypes.byref(ng), ctypes.byref(nl), m, order.ctypes.data)
    spans = gp[:2 * ng.value].reshape(-1, 2).astype(np.int64)
    groups = [seq[a:b] for a, b in spans]
    if len(spans):
        pts, tol, bmask, tets = _pair_inputs(graph, mesh)
        s2 = np.array(seq, dtype=np.int32)
        cyc, cptr = np.empty(m, np.int32), np.empty(m + 1, np.int32)
        k = old["tc_order_groups"](n, m, ptr, he.reshape(-1), sgn, s2, len(spans), spans.reshape(-1), tets.reshape(-1),
                                   pts.reshape(-1), bmask, int(kind == "eye"), np.ascontiguousarray(v), float(tol),
                                   cyc, cptr)
        seq, groups = s2, [cyc[cptr[i]:cptr[i + 1]].copy() for i in range(k)]
        return mpvo.finish_order(graph, mesh, seq, groups, t0, "convex", nl.value)
    return mpvo.finish_order(graph, mesh, seq, groups, t0, "convex", nl.value, order=order)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--samples", nargs="*", default=["gears:2", "proxy:4", "spx_like"])
    ap.add_argument("--views", type=int, default=12)
    args = ap.parse_args(argv)
    if native.kernel() != "native":
        print(f"native kernels unavailable ({native.status()['reason']})")
        return
    old = ndpointer_bindings(native.library())
    primitives(old)
    for spec in args.samples:
        mesh, conv = sample_case(spec)
        graph = build_sort_graph(mesh, conv)
        now_t, old_t = [], []
        for view in views_for(mesh, args.views):
            a = mpvo_order(graph, mesh=mesh, **view)
            b = old_order(old, graph, mesh, view)
            assert np.array_equal(a.order, b.order), "both paths must give the same order"
            now_t.append(min(mpvo_order(graph, mesh=mesh, **view).sort_seconds for _ in range(5)))
            old_t.append(min(old_order(old, graph, mesh, view).sort_seconds for _ in range(5)))
        a, b = float(np.median(now_t)), float(np.median(old_t))
        print(f"{spec:>16}: sort now {a * 1e3:6.3f} ms, tables through ndpointer per view {b * 1e3:6.3f} ms, "
              f"ratio {b / a:5.2f}")


if __name__ == "__main__":
    main()
