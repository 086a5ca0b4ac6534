"""The per-view sort kernel of an earlier revision against this checkout's, on the same graphs.

    .venv/bin/python bench/sort_ab.py --rev REV [--samples gears:2 proxy:4 spx_like]
                                      [--tunnels 25000 691092] [--convexified-tunnels N ...]
                                      [--plain comb fire_room] [--views 12]

Builds core/native/src of git revision REV with the pinned compiler and the same flags into
a temporary folder, loads it beside this checkout's library, and times tc_sort_view through
a native.ViewKernel of each on the same graphs (the graphs bench/sort_kahn.py uses),
interleaved view by view: median over the views of the best of 7. Both libraries must give
the same queue, groups, levels and signs (checked), so only the speed differs. Ratio > 1:
this checkout is faster. Both must have this checkout's ABI (native.ABI).
"""
from __future__ import annotations

import argparse
import ctypes
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sort_kahn import add_graph_args, best_of, graphs, homogeneous  # noqa: E402
from sort import views_for  # noqa: E402

from tetra_convexify.core import native  # noqa: E402
from tetra_convexify.core.native.build import compile_library, host_platform  # noqa: E402
from tetra_convexify.core.visibility.sortgraph import native_tables  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def library_of(rev: str, folder: Path):
    """The ctypes library built from revision ``rev``'s kernel sources."""
    src = folder / "src"
    src.mkdir()
    names = subprocess.run(["git", "ls-tree", "--name-only", f"{rev}:core/native/src"], cwd=ROOT, check=True,
                           capture_output=True, text=True).stdout.split()
    for name in names:
        data = subprocess.run(["git", "show", f"{rev}:core/native/src/{name}"], cwd=ROOT, check=True,
                              capture_output=True).stdout
        (src / name).write_bytes(data)
    lib = ctypes.CDLL(str(compile_library(host_platform(), folder / "lib" / "kernel", src=src / "kernels.c")))
    native._bind(lib)
    if lib.tc_abi_version() != native.ABI:
        sys.exit(f"{rev}'s library has ABI {lib.tc_abi_version()}, this checkout {native.ABI}: not comparable")
    return lib


def compare(label, mesh, graph, libs, n_views):
    ptr, he = native_tables(graph)
    kernels = [native.ViewKernel(graph.n_nodes, ptr, he, graph.src, graph.dst, graph.plane, graph.n_tets, lib=lib)
               for lib in libs]
    times = [[] for _ in kernels]
    for view in views_for(mesh, n_views):
        h = homogeneous(view)
        outs = [k.sort(h) for k in kernels]
        assert all(np.array_equal(a, b) for a, b in zip(outs[0], outs[1])), "the two libraries differ in output"
        for t, k in zip(times, kernels):
            t.append(best_of(lambda: k.sort(h)))
    old, new = (float(np.median(t)) for t in times)
    print(f"{label:>16} {mesh.n_tets:9d} {graph.n_imaginary:6d} | {old * 1e3:9.3f} {new * 1e3:9.3f} {old / new:7.2f}",
          flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rev", required=True, help="the git revision to compare with (e.g. HEAD~2)")
    add_graph_args(ap, convexified_tunnels=())
    args = ap.parse_args(argv)
    if native.kernel() != "native":
        sys.exit(f"the native kernels do not load here: {native.status()['reason']}")
    with tempfile.TemporaryDirectory() as tmp:
        libs = [library_of(args.rev, Path(tmp)), native.library()]
        print(f"{'graph':>16} {'tets':>9} {'imag':>6} | {args.rev[:9]:>9} {'now':>9} {'ratio':>7}   (ms per view)")
        for label, mesh, graph, n_views in graphs(args):
            compare(label, mesh, graph, libs, n_views)


if __name__ == "__main__":
    main()
