"""Non-convex bodies as a glTF consumer sees them: convexify with the CLI, export GLB, read it
back with trimesh (node transforms applied) and compare each body's convex hull with it.

    .venv/bin/python bench/gltf_hulls.py MESH.off [MESH.off ...] [--candidates 20] [--seed 0]

A body counts when its hull (manifold3d's QuickHull of its 32-bit vertices) exceeds its
volume by more than 0.1% and by more than 1e-9 of the mesh's diagonal cubed (the measure of
the convexification-quality issue). Prints, per mesh, the cells, the bodies read back, how
many count, and the worst three (hull / body, body / diagonal cubed).
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("meshes", nargs="+", type=Path)
    ap.add_argument("--candidates", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    import manifold3d
    import trimesh

    from tetra_convexify.core.mesh.readers import read_mesh

    for path in args.meshes:
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "cells.glb"
            run = subprocess.run([sys.executable, "-m", "tetra_convexify.cli", "convexify", str(path), "--candidates",
                                  str(args.candidates), "--seed", str(args.seed), "--export", str(out)],
                                 capture_output=True, text=True, cwd=ROOT)
            if run.returncode != 0:
                print(f"{path.name}: convexify failed: {run.stderr.strip()[-500:]}")
                continue
            info = json.loads(run.stdout)
            geoms = trimesh.load(out, force="scene").dump()
        mesh = read_mesh(path)
        diag = float(np.linalg.norm(np.ptp(mesh.points, axis=0)))
        bad = []
        for g in geoms:  # one hull per body read back: what the consumer does
            vol = abs(float(g.volume))
            hull = manifold3d.Manifold.hull_points(np.asarray(g.vertices, dtype=np.float64)).volume()
            if hull - vol > 1e-3 * vol and hull - vol > 1e-9 * diag ** 3:
                bad.append((round(hull / vol, 5), float(f"{vol / diag ** 3:.3g}")))
        print(json.dumps({"mesh": path.name, "k": args.candidates, "cells": info.get("imaginary_cells"),
                          "bodies": len(geoms), "hull_excess_bodies": len(bad), "worst": sorted(bad)[-3:]}), flush=True)


if __name__ == "__main__":
    main()
