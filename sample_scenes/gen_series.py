"""A small time series on a structured tet grid, written as step files plus a .pvd and a
.series index: the test and bench data for core.mesh.series.

Step k has a point field ``temperature`` (a travelling wave), a point vector ``velocity``
and a cell field ``pressure`` (constant per tet, a second wave); with ``moving_from`` the
points of the steps from that one on are displaced (another mesh, same point count).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..core.mesh.tetmesh import TetMesh
from .gen_grid import grid_point_shape, hex_tets


def grid_mesh(cells=(6, 5, 4)) -> TetMesh:
    shape = grid_point_shape(cells)
    g = np.stack(np.meshgrid(*[np.linspace(0.0, 1.0, n) * (n - 1) / max(cells) for n in shape], indexing="ij"), -1)
    return TetMesh(g.reshape(-1, 3), hex_tets(cells))


def step_fields(mesh: TetMesh, k: int, n_steps: int):
    """(point_data, cell_data) of step k."""
    ph = 2 * np.pi * k / max(n_steps, 1)
    p, c = mesh.points, mesh.centroids
    temp = 0.5 + 0.4 * np.sin(4.0 * p[:, 0] - ph) * np.cos(3.0 * p[:, 1])
    vel = np.stack([np.cos(ph + p[:, 2]), np.sin(ph + p[:, 0]), 0.3 * np.ones(len(p))], 1)
    pres = 0.5 + 0.45 * np.cos(5.0 * c[:, 1] + ph) * np.sin(3.0 * c[:, 2] + 0.5)
    return {"temperature": temp, "velocity": vel}, {"pressure": pres}


def write_series(folder, n_steps: int = 3, cells=(6, 5, 4), name: str = "flow", sep: str = "_",
                 ext: str = ".vtu", moving_from: int | None = None, times=None) -> dict:
    """Write ``name{sep}{k:04d}{ext}`` for k = 0..n_steps-1, ``name.pvd`` and
    ``name.vtu.series``; returns {"files", "pvd", "series", "times"}."""
    import meshio

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    base = grid_mesh(cells)
    times = [0.5 * k for k in range(n_steps)] if times is None else list(times)
    files = []
    for k in range(n_steps):
        pts = base.points
        if moving_from is not None and k >= moving_from:
            pts = pts + 0.02 * np.sin(3.0 * pts[:, [1, 2, 0]])
        mesh = TetMesh(pts, base.tets)
        pd, cd = step_fields(mesh, k, n_steps)
        f = folder / f"{name}{sep}{k:04d}{ext}"
        meshio.write(str(f), meshio.Mesh(pts, [("tetra", base.tets)], point_data=pd,
                                          cell_data={n: [v] for n, v in cd.items()}))
        files.append(f)
    pvd = folder / f"{name}.pvd"
    rows = "\n".join(f'    <DataSet timestep="{t:g}" group="" part="0" file="{f.name}"/>' for t, f in zip(times, files))
    pvd.write_text('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n'
                   f"{rows}\n  </Collection>\n</VTKFile>\n")
    series = folder / f"{name}{ext}.series"
    series.write_text(json.dumps({"file-series-version": "1.0",
                                  "files": [{"name": f.name, "time": t} for f, t in zip(files, times)]}))
    return {"files": files, "pvd": pvd, "series": series, "times": times}
