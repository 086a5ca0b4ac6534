"""Convexification benchmark: imaginary cells, faces per cell and time for
k = 1, 5, 10, 20 on the samples and the real meshes, the paper's plain crossing count as a
baseline next to our reflex-edge bonus, and time against boundary-face count.

    .venv/bin/python bench/convexify.py [--quick] [--meshes comb,fire_room] [--ks 1,5,10,20]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from tetra_convexify.core.convexify.cutting import convexify
from tetra_convexify.core.convexify.check import check_convexification

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data"
REAL = ["comb", "fire_room", "fea_bracket_kiefer"]
SAMPLES = ["blunt_fin", "cavity_sphere", "gears", "oring_seam", "pinwheel_bars", "tunnel_block"]


def load_real(name):
    from tetra_convexify.core.mesh.readers import read_mesh

    return read_mesh(DATA / name / f"{name}.off")


def load_sample(name, size):
    from tetra_convexify.sample_scenes import generators

    return getattr(generators, f"make_{name}")(size=size)


def run(mesh, label, ks, exterior="hull", check=False, paper=False):
    rows = []
    for k in ks:
        for bonus in ([True, False] if paper else [True]):
            t = time.perf_counter()
            try:
                conv = convexify(mesh, exterior=exterior, candidates=k, seed=0, reflex_bonus=bonus)
            except Exception as exc:  # report and go on with the other meshes
                print(f"{label:28s} {exterior:4s} k={k:2d} FAILED: {type(exc).__name__}: {exc}", flush=True)
                continue
            sec = time.perf_counter() - t
            row = {
                "mesh": label, "exterior": exterior, "k": k, "heuristic": "bonus" if bonus else "paper",
                "tets": mesh.n_tets, "boundary_faces": len(mesh.boundary_faces), "imaginary_cells": conv.n_cells,
                "imaginary_pct_of_tets": round(100.0 * conv.n_cells / mesh.n_tets, 2),
                "faces_per_cell": round(conv.faces_per_cell, 2), "cuts": conv.cuts, "seconds": round(sec, 2),
            }
            if check:
                row["problems"] = check_convexification(mesh, conv)
            print(json.dumps(row), flush=True)
            rows.append(row)
    return rows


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


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="k=20 only, fire_room and small samples")
    ap.add_argument("--meshes", default=None, help="comma list of real meshes")
    ap.add_argument("--ks", default="1,5,10,20")
    ap.add_argument("--check", action="store_true", help="also run check_convexification")
    ap.add_argument("--paper", action="store_true", help="also run the paper's plain crossing count")
    ap.add_argument("--no-scaling", action="store_true")
    ap.add_argument("--scaling-only", action="store_true")
    ap.add_argument("--no-samples", action="store_true")
    a = ap.parse_args(argv)
    ks = [20] if a.quick else [int(x) for x in a.ks.split(",")]
    if a.scaling_only:
        scaling([8, 12, 16, 24, 32, 44, 56])
        return
    size = 2 if a.quick else 3
    for name in ([] if a.no_samples else SAMPLES):
        try:
            mesh = load_sample(name, size)
        except Exception as exc:
            print(f"sample {name}: {exc}", file=sys.stderr)
            continue
        run(mesh, f"sample:{name}(size={size})", ks, check=a.check)
    if not a.no_samples:
        try:
            run(load_sample("blunt_fin", size), f"sample:blunt_fin(size={size})", ks, exterior="bbox", check=a.check)
        except Exception as exc:
            print(f"blunt_fin bbox: {exc}", file=sys.stderr)
    meshes = a.meshes.split(",") if a.meshes else (["fire_room"] if a.quick else REAL)
    for name in meshes:
        if not (DATA / name).is_dir():
            print(f"real mesh {name} not found under {DATA}", file=sys.stderr)
            continue
        run(load_real(name), name, ks, check=a.check, paper=a.paper)
    if not a.no_scaling and not a.quick:
        scaling([8, 12, 16, 24, 32, 44, 56])


if __name__ == "__main__":
    main()
