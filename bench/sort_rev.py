"""The whole exact sort of an earlier revision against this checkout's, on the same cells.

    .venv/bin/python bench/sort_rev.py --rev REV [--samples gears:2 spx_like MESH.off ...]
                                       [--views 6] [--repeat 5] [--rounds 2]

bench/sort_ab.py compares only the sort kernel, and only between libraries of one ABI; this
one compares everything ``mpvo_order`` does per view (the kernel, the exact ordering of the
cyclic groups, the Python around them), so it also spans changes of the kernels' interface.
REV's tree is extracted with ``git archive`` into a temporary folder and its kernels are
built there with its own ``tools/build_native.py``. Each sample is convexified once by this
checkout (k = 20, seed 0, bench/sort.py's sample_case) and saved; both trees load those
cells, so they sort the same graph. Each tree runs in its own process, the two alternating
for ``--rounds`` rounds; per sample and tree the time is the median over the views of the
best of ``--repeat`` sorts, and the fastest round counts. Ratio > 1: this checkout is faster.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

BENCH = Path(__file__).resolve().parent
ROOT = BENCH.parent


def worker(cells_dir: Path, specs: list, n_views: int, repeat: int) -> dict:
    """Median per-view seconds of mpvo_order for each sample (in this process's package)."""
    sys.path.insert(0, str(BENCH))
    from sort import sample_mesh, views_for
    from tetra_convexify.core.convexify.saved import load_cells
    from tetra_convexify.core.visibility.mpvo import mpvo_order
    from tetra_convexify.core.visibility.sortgraph import build_sort_graph

    out = {}
    for i, spec in enumerate(specs):
        mesh = sample_mesh(spec)
        graph = build_sort_graph(mesh, load_cells(cells_dir / f"{i}.npz", mesh))
        mpvo_order(graph, mesh=mesh, eye=mesh.bounds[1] * 3)  # the per-graph tables, built once
        per_view = [min(mpvo_order(graph, mesh=mesh, **v).sort_seconds for _ in range(repeat))
                    for v in views_for(mesh, n_views)]
        out[spec] = float(np.median(per_view))
    return out


def _run_worker(package_root: Path | None, cells_dir: Path, args) -> dict:
    env = dict(os.environ)
    if package_root is not None:  # ahead of the .pth entry that points at this checkout
        env["PYTHONPATH"] = os.pathsep.join([str(package_root)] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    cmd = [sys.executable, __file__, "--worker", str(cells_dir), "--views", str(args.views), "--repeat",
           str(args.repeat), "--samples", *args.samples]
    res = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if res.returncode:
        sys.exit(f"worker failed ({'REV' if package_root else 'this checkout'}):\n{res.stderr[-2000:]}")
    return json.loads(res.stdout.strip().splitlines()[-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rev", help="the earlier revision (a commit, tag or branch)")
    ap.add_argument("--samples", nargs="+", default=["gears:2", "spx_like"], metavar="SPEC",
                    help="bench/sort.py's sample specs or mesh files")
    ap.add_argument("--views", type=int, default=6)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--worker", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker is not None:
        print(json.dumps(worker(args.worker, args.samples, args.views, args.repeat)))
        return
    if not args.rev:
        ap.error("--rev is required")
    rev = subprocess.run(["git", "rev-parse", "--short", args.rev], cwd=ROOT, check=True, capture_output=True,
                         text=True).stdout.strip()
    sys.path.insert(0, str(BENCH))
    from sort import sample_case
    from tetra_convexify.core.convexify.saved import save_cells

    with tempfile.TemporaryDirectory(prefix="sort_rev_") as tmp:
        tmp = Path(tmp)
        tree, cells = tmp / "root" / "tetra_convexify", tmp / "cells"
        tree.mkdir(parents=True)
        cells.mkdir()
        archive = subprocess.run(["git", "archive", rev], cwd=ROOT, check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
        subprocess.run([sys.executable, "tools/build_native.py", "--dev"], cwd=tree, check=True, capture_output=True)
        for i, spec in enumerate(args.samples):
            mesh, conv = sample_case(spec)
            save_cells(cells / f"{i}.npz", mesh, conv)
        best = {"rev": {}, "this": {}}
        for _ in range(args.rounds):  # alternate, so that a slower minute hits both
            for key, root in (("rev", tree.parent), ("this", None)):
                for spec, t in _run_worker(root, cells, args).items():
                    best[key][spec] = min(t, best[key].get(spec, np.inf))
    print(f"exact sort per view (mpvo_order), median over {args.views} views of the best of {args.repeat}, "
          f"fastest of {args.rounds} alternating rounds; {rev} against this checkout")
    print(f"{'sample':>24} {rev:>10} {'this':>10} {'speed-up':>9}")
    for spec in args.samples:
        a, b = best["rev"][spec], best["this"][spec]
        print(f"{Path(spec).stem[:24]:>24} {a * 1e3:8.2f}ms {b * 1e3:8.2f}ms {a / b:9.2f}")


if __name__ == "__main__":
    main()
