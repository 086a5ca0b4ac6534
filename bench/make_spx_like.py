"""Write bench/data/spx_like_gmsh.off: an unstructured, gmsh-made stand-in for the paper's
SPX mesh (a cylinder with internal channels, float32, about 12k tets).

sample_scenes/gen_channels' proxy is a structured polar grid: its curved walls are planar
quads, so it is easy to convexify. A mesher's triangulation of curved walls is not: wherever
the boundary's diagonal differs from the convex hull's, there is a thin gap, and inside a
channel every such edge is reflex. Real FEM/CFD meshes look like this one.

Geometry (seeded): cylinder R = 1, H = 2 with a central bore, a ring of axial through
channels of random radii, a blind hole and a radial duct; gmsh's default 3D mesher, mesh
size lc (0.15: 3,013 vertices, 11,929 tets). Regenerate (a development tool only, never
needed by the extension or the tests):

    .venv/bin/python -m pip install gmsh==4.15.2
    .venv/bin/python bench/make_spx_like.py [--seed 0] [--lc 0.15] [--out bench/data/spx_like_gmsh.off]
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def make(seed: int = 0, lc: float = 0.15, holes: int = 7):
    """(points (n, 3) float32, tets (m, 4) int64) of the channel cylinder."""
    import gmsh

    rng = np.random.default_rng(seed)
    gmsh.initialize()
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        occ = gmsh.model.occ
        R, H = 1.0, 2.0
        body = occ.addCylinder(0, 0, 0, 0, 0, H, R)
        tools = []
        a0 = rng.uniform(0, 2 * np.pi)
        for i in range(holes):  # axial through channels on a ring
            a = a0 + 2 * np.pi * i / holes
            r, rr = rng.uniform(0.08, 0.16), rng.uniform(0.45, 0.65)
            tools.append(occ.addCylinder(rr * np.cos(a), rr * np.sin(a), -0.1, 0, 0, H + 0.2, r))
        tools.append(occ.addCylinder(0, 0, -0.1, 0, 0, H + 0.2, 0.2))  # the bore
        a = rng.uniform(0, 2 * np.pi)
        tools.append(occ.addCylinder(0.85 * np.cos(a), 0.85 * np.sin(a), 0.4 * H, 0, 0, H, 0.07))  # blind
        b = rng.uniform(0, 2 * np.pi)
        tools.append(occ.addCylinder(0, 0, 0.5 * H, 1.2 * np.cos(b), 1.2 * np.sin(b), 0, 0.1))  # radial duct
        occ.cut([(3, body)], [(3, t) for t in tools])
        occ.synchronize()
        gmsh.option.setNumber("Mesh.MeshSizeMax", lc)
        gmsh.option.setNumber("Mesh.MeshSizeMin", 0.3 * lc)
        gmsh.model.mesh.generate(3)
        tags, coords, _ = gmsh.model.mesh.getNodes()
        _, nodes = gmsh.model.mesh.getElementsByType(4)  # 4-node tetrahedra
    finally:
        gmsh.finalize()
    lut = np.zeros(int(tags.max()) + 1, dtype=np.int64)
    lut[tags.astype(np.int64)] = np.arange(len(tags))
    tets = lut[nodes.astype(np.int64)].reshape(-1, 4)
    used, tets = np.unique(tets, return_inverse=True)
    return coords.reshape(-1, 3)[used].astype(np.float32), tets.reshape(-1, 4)


def write_off(path: Path, pts: np.ndarray, tets: np.ndarray):
    """The classic tetrahedral .off: ``nverts ntets``, ``x y z scalar`` per vertex (9
    significant digits: float32 exactly), four 0-based indices per tet. Scalar: the
    distance from the axis."""
    scalar = np.hypot(pts[:, 0].astype(np.float64), pts[:, 1])
    lines = [f"{len(pts)} {len(tets)}"]
    lines += [f"{x:.9g} {y:.9g} {z:.9g} {s:.9g}" for (x, y, z), s in zip(pts.tolist(), scalar.tolist())]
    lines += [" ".join(map(str, t)) for t in tets.tolist()]
    path.write_text("\n".join(lines) + "\n")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--lc", type=float, default=0.15)
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "data" / "spx_like_gmsh.off")
    a = ap.parse_args(argv)
    pts, tets = make(a.seed, a.lc)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    write_off(a.out, pts, tets)
    print(f"{a.out}: {len(pts)} vertices, {len(tets)} tets")


if __name__ == "__main__":
    main()
