"""Cutting-heuristic variants side by side, in one run: imaginary cells, faces per cell,
seconds and the checker's problems per mesh x k x variant. The SPX proxy
(``make_channel_cylinder``: a float32 cylinder with internal channels, like the paper's
SPX mesh) is the default mesh; ``spx_like`` is an unstructured one made by gmsh
(bench/make_spx_like.py), whose curved walls are far harder to convexify.

    .venv/bin/python bench/convexify_variants.py [--meshes proxy,gears,fea_bracket_kiefer,comb,PATH.off]
        [--ks 1,5,10,20] [--variants paper,ours,look2] [--check]
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from tetra_convexify.core.convexify.check import check_convexification, nonconvex_summary
from tetra_convexify.core.convexify.cutting import convexify

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
VARIANTS = {
    "paper": dict(reflex_bonus=False, merge_convex=False),
    "ours": dict(),
    "look2": dict(lookahead=2),
    "look3": dict(lookahead=3),
    "rs3": dict(restarts=3),
    "rs5": dict(restarts=5),
}


def load(name):
    if name == "proxy":
        from tetra_convexify.sample_scenes.gen_channels import make_channel_cylinder
        return make_channel_cylinder(4)
    if name == "proxy_small":
        from tetra_convexify.sample_scenes.gen_channels import make_channel_cylinder
        return make_channel_cylinder(3, channels=6)
    if name == "spx_like":  # the unstructured gmsh channel cylinder (bench/make_spx_like.py)
        from tetra_convexify.core.mesh.readers import read_mesh
        return read_mesh(Path(__file__).resolve().parent / "data" / "spx_like_gmsh.off")
    if name == "gears":
        from tetra_convexify.sample_scenes.generators import make_gears
        return make_gears(size=2)
    from tetra_convexify.core.mesh.readers import read_mesh
    if Path(name).suffix in (".off", ".vtu", ".vtk", ".msh"):  # a mesh file's path
        return read_mesh(Path(name))
    return read_mesh(DATA / name / f"{name}.off")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--meshes", default="proxy")
    ap.add_argument("--ks", default="1,5,10,20")
    ap.add_argument("--variants", default="paper,ours")
    ap.add_argument("--check", action="store_true")
    a = ap.parse_args(argv)
    for name in a.meshes.split(","):
        mesh = load(name)
        for k in (int(x) for x in a.ks.split(",")):
            for v in a.variants.split(","):
                t = time.perf_counter()
                conv = convexify(mesh, candidates=k, seed=0, **VARIANTS[v])
                row = {"mesh": name, "tets": mesh.n_tets, "k": k, "variant": v, "cells": conv.n_cells,
                       "faces_per_cell": round(conv.faces_per_cell, 2), "cuts": conv.cuts,
                       "merged": conv.merged_cells, "stuck": conv.stuck_cells,
                       "seconds": round(time.perf_counter() - t, 1)}
                if a.check:
                    row["problems"] = check_convexification(mesh, conv)
                    row["nonconvex"] = nonconvex_summary(mesh, conv)
                print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
