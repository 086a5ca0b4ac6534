"""Convexification benchmark: imaginary cells, faces per cell, non-convex cells (exact
test) and time for k = 1, 5, 10, 20 on the samples and the real meshes, for the paper's
plain crossing count ("paper": no reflex bonus, no merging of convex neighbours) and for
ours, side by side; a seeded random-mesh sweep (voxel masks, jitter, far-from-origin
placement) with the checker's results; and time against boundary-face count.

    .venv/bin/python bench/convexify.py [--quick] [--meshes comb,fire_room] [--ks 1,5,10,20]
        [--check] [--sweep N] [--no-scaling] [--no-samples]
    .venv/bin/python bench/convexify.py --kernels gears,fea_bracket_kiefer,comb   (native against numpy)
    .venv/bin/python bench/convexify.py --splits gears,fea_bracket_kiefer   (lazy splits against eager ones)
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from tetra_convexify.core.convexify.cutting import convexify
from tetra_convexify.core.convexify.check import check_convexification, nonconvex_summary

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data"
REAL = ["comb", "fire_room", "fea_bracket_kiefer", "bucky"]
SAMPLES = ["blunt_fin", "cavity_sphere", "gears", "oring_seam", "pinwheel_bars", "tunnel_block"]


def load_real(name):
    from tetra_convexify.core.mesh.readers import read_mesh

    return read_mesh(DATA / name / f"{name}.off")


def load_sample(name, size):
    from tetra_convexify.sample_scenes import generators

    return getattr(generators, f"make_{name}")(size=size)


HEURISTICS = {"paper": dict(reflex_bonus=False, merge_convex=False), "ours": dict(reflex_bonus=True, merge_convex=True)}


def run(mesh, label, ks, exterior="hull", check=False, heuristics=("paper", "ours")):
    rows = []
    for k in ks:
        for h in heuristics:
            t = time.perf_counter()
            try:
                conv = convexify(mesh, exterior=exterior, candidates=k, seed=0, **HEURISTICS[h])
            except Exception as exc:  # report and go on with the other meshes
                print(f"{label:28s} {exterior:4s} k={k:2d} {h}: FAILED: {type(exc).__name__}: {exc}", flush=True)
                continue
            sec = time.perf_counter() - t
            nc = nonconvex_summary(mesh, conv)
            row = {
                "mesh": label, "exterior": exterior, "k": k, "heuristic": h,
                "tets": mesh.n_tets, "boundary_faces": len(mesh.boundary_faces), "imaginary_cells": conv.n_cells,
                "imaginary_pct_of_tets": round(100.0 * conv.n_cells / mesh.n_tets, 2),
                "faces_per_cell": round(conv.faces_per_cell, 2), "cuts": conv.cuts, "merged": conv.merged_cells,
                "stuck": conv.stuck_cells, "nonconvex_exact": nc["exact"], "max_depth_rel": float(f"{nc['max_depth']:.3g}"),
                "nonconvex_hull_excess": nc["hull_excess"], "nonconvex_beyond_delta": nc["beyond_delta"],
                "seconds": round(sec, 2),
            }
            if check:
                row["problems"] = check_convexification(mesh, conv)
            print(json.dumps(row), flush=True)
            rows.append(row)
    return rows


def sweep(n: int, ks=(5, 20)):
    """Seeded random meshes: voxel masks with random holes, jittered lattice points, placed
    far from the origin; the checker's results and the exact convexity count per mesh."""
    from tetra_convexify.core.mesh.tetmesh import TetMesh
    from tetra_convexify.sample_scenes.gen_blocks import make_voxel_mesh

    print("# random-mesh sweep: voxel masks, jitter, far-from-origin placement", flush=True)
    totals = {h: 0 for h in HEURISTICS}
    failures = 0
    for seed in range(n):
        rng = np.random.default_rng(seed)
        shape = tuple(int(x) for x in rng.integers(3, 8, 3))
        mask = rng.random(shape) > rng.uniform(0.1, 0.4)
        mask[:, :, 0] = True  # a floor keeps most of it one piece
        jitter = float(rng.choice([0.0, 0.0, 0.1, 0.25]))
        offset = float(rng.choice([0.0, 1e3, 5e6])) * rng.choice([-1, 1], 3)
        base = make_voxel_mesh(mask, jitter, seed)
        mesh = TetMesh(base.points * float(rng.choice([1e-3, 1.0, 37.0])) + offset, base.tets)
        for k in ks:
            row = {"seed": seed, "shape": shape, "jitter": jitter, "offset": offset.tolist(), "k": k}
            for h, kw in HEURISTICS.items():
                try:
                    conv = convexify(mesh, candidates=k, seed=seed, **kw)
                except Exception as exc:
                    row[h] = f"FAILED: {type(exc).__name__}: {exc}"
                    failures += 1
                    continue
                probs = check_convexification(mesh, conv)
                failures += bool(probs)
                totals[h] += conv.n_cells
                row[h] = {"cells": conv.n_cells, "nonconvex_exact": nonconvex_summary(mesh, conv)["exact"],
                          "problems": probs}
            print(json.dumps(row), flush=True)
    print(json.dumps({"sweep_meshes": n, "cells_total": totals, "runs_with_problems_or_failures": failures}), flush=True)


def holey_grid(n: int, seed: int = 0):
    """An n x n x n/2 block of unit cubes (6 tets each) with 15% of the top half's cubes
    missing: a concave boundary whose face count grows like n^2."""
    from tetra_convexify.sample_scenes.gen_blocks import make_voxel_mesh

    nz = max(2, n // 2)
    mask = np.ones((n, n, nz), bool)
    mask[:, :, nz // 2:] = np.random.default_rng(seed).random((n, n, nz - nz // 2)) > 0.15
    return make_voxel_mesh(mask)


def scaling(sizes):
    """Time against boundary-face count; the last column divides seconds by b log^2 b and
    normalises by the smallest run, so O(b log^2 b) growth shows as a flat column."""
    print("# time against boundary faces (expect ~ b log^2 b: last column roughly flat)", flush=True)
    base = None
    for n in sizes:
        mesh = holey_grid(n)
        b = len(mesh.boundary_faces)
        t = time.perf_counter()
        conv = convexify(mesh, candidates=5)
        sec = time.perf_counter() - t
        model = b * np.log2(b) ** 2
        base = base or sec / model
        print(json.dumps({"grid": n, "tets": mesh.n_tets, "boundary_faces": b, "imaginary_cells": conv.n_cells,
                          "seconds": round(sec, 2), "seconds_per_blog2b_vs_first": round(sec / model / base, 2)}),
              flush=True)


def kernels(names, k: int = 20):
    """The same convexification on the compiled kernels and on the numpy path, one after the
    other per mesh: cells, cuts and seconds of each, and numpy / native (the cells must agree:
    the kernels round like numpy)."""
    import os

    from tetra_convexify.core import native

    for name in names:
        mesh = load_sample("gears", 2) if name == "gears" else load_real(name)
        row = {"mesh": name, "tets": mesh.n_tets, "k": k}
        for kern in ("native", "numpy"):
            os.environ[native.ENV_KERNEL] = kern
            try:
                t = time.perf_counter()
                conv = convexify(mesh, candidates=k, seed=0)
                row[kern] = {"cells": conv.n_cells, "cuts": conv.cuts, "seconds": round(time.perf_counter() - t, 2)}
            finally:
                os.environ.pop(native.ENV_KERNEL, None)
        row["same_cells"] = row["native"]["cells"] == row["numpy"]["cells"]
        row["numpy_over_native"] = round(row["numpy"]["seconds"] / row["native"]["seconds"], 2)
        print(json.dumps(row), flush=True)


def splits(names, k: int = 20, rounds: int = 3):
    """The lazy splits (cutting.LAZY_SPLITS, the default: the second split only when the
    first one's sides fail) against both splits made up front for every cut (the previous
    way), alternated ``rounds`` times per mesh on the compiled kernels: cells and the best
    seconds of each, eager / lazy. The cells differ (another split's triangulation of the
    cut changes the candidates drawn after it)."""
    from tetra_convexify.core.convexify import cutting

    for name in names:
        mesh = load_sample("gears", 2) if name == "gears" else load_real(name)
        row = {"mesh": name, "tets": mesh.n_tets, "k": k}
        times = {"lazy": [], "eager": []}
        before = cutting.LAZY_SPLITS
        try:
            for _ in range(rounds):
                for mode in times:
                    cutting.LAZY_SPLITS = mode == "lazy"
                    t = time.perf_counter()
                    conv = convexify(mesh, candidates=k, seed=0)
                    times[mode].append(time.perf_counter() - t)
                    row[mode] = {"cells": conv.n_cells, "cuts": conv.cuts}
        finally:
            cutting.LAZY_SPLITS = before
        for mode, t in times.items():
            row[mode]["seconds"] = [round(x, 2) for x in t]
        row["eager_over_lazy"] = round(min(times["eager"]) / min(times["lazy"]), 2)
        print(json.dumps(row), flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--kernels", default=None, metavar="MESHES",
                    help="only compare the compiled kernels with the numpy path on these meshes (gears = the "
                         "size-2 sample, or real mesh names), k = 20")
    ap.add_argument("--splits", default=None, metavar="MESHES",
                    help="only compare the lazy splits with both splits made up front (the previous way), k = 20")
    ap.add_argument("--quick", action="store_true", help="k=20 only, fire_room and small samples")
    ap.add_argument("--meshes", default=None, help="comma list of real meshes")
    ap.add_argument("--ks", default="1,5,10,20")
    ap.add_argument("--check", action="store_true", help="also run check_convexification")
    ap.add_argument("--heuristics", default="paper,ours", help="comma list of: " + ",".join(HEURISTICS))
    ap.add_argument("--sweep", type=int, default=None, help="random meshes in the sweep (default 12, quick 4)")
    ap.add_argument("--no-scaling", action="store_true")
    ap.add_argument("--scaling-only", action="store_true")
    ap.add_argument("--no-samples", action="store_true")
    ap.add_argument("--size", type=int, default=None, help="sample size (default 3, quick 2)")
    a = ap.parse_args(argv)
    if a.kernels:
        kernels([m for m in a.kernels.split(",") if m])
        return
    if a.splits:
        splits([m for m in a.splits.split(",") if m])
        return
    ks = [20] if a.quick else [int(x) for x in a.ks.split(",")]
    hs = tuple(a.heuristics.split(","))
    if a.scaling_only:
        scaling([8, 12, 16, 24, 32, 44, 56])
        return
    size = a.size or (2 if a.quick else 3)
    for name in ([] if a.no_samples else SAMPLES):
        try:
            mesh = load_sample(name, size)
        except Exception as exc:
            print(f"sample {name}: {exc}", file=sys.stderr)
            continue
        run(mesh, f"sample:{name}(size={size})", ks, check=a.check, heuristics=hs)
    if not a.no_samples:
        try:
            run(load_sample("blunt_fin", size), f"sample:blunt_fin(size={size})", ks, exterior="bbox", check=a.check,
                heuristics=hs)
        except Exception as exc:
            print(f"blunt_fin bbox: {exc}", file=sys.stderr)
    meshes = a.meshes.split(",") if a.meshes else (["fire_room"] if a.quick else REAL)
    for name in meshes:
        if not name:
            continue
        if not (DATA / name).is_dir():
            print(f"real mesh {name} not found under {DATA}", file=sys.stderr)
            continue
        run(load_real(name), name, ks, check=a.check, heuristics=hs)
    n_sweep = a.sweep if a.sweep is not None else (4 if a.quick else 12)
    if n_sweep:
        sweep(n_sweep)
    if not a.no_scaling and not a.quick:
        scaling([8, 12, 16, 24, 32, 44, 56])


if __name__ == "__main__":
    main()
