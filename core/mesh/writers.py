"""Write tetrahedral meshes as .vtu (meshio) or classic tetrahedral .off."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import MeshError
from .tetmesh import TetMesh


def write_mesh(mesh: TetMesh, path, field: str | None = None) -> Path:
    path = Path(path)
    ext = path.suffix.lower()
    if mesh.source and Path(mesh.source).resolve() == path.resolve():
        raise MeshError("refusing to overwrite the source file", path)
    if ext == ".vtu":
        import meshio

        m = meshio.Mesh(mesh.points, [("tetra", mesh.tets)], point_data=dict(mesh.point_data),
                        cell_data={k: [v] for k, v in mesh.cell_data.items()})
        meshio.write(os.fspath(path), m, file_format="vtu")
    elif ext == ".off":
        write_off(mesh, path, field)
    else:
        raise MeshError(f"cannot write {ext!r} (supported: .vtu, .off)", path)
    return path


def write_off(mesh: TetMesh, path, field: str | None = None):
    """Classic tetrahedral .off: 'nverts ntets', 'x y z scalar' per vertex, 4 indices per tet.
    The chosen field (default: the first) comes first, other fields follow as extra scalars."""
    names = list(mesh.point_data)
    if field is not None:
        if field not in mesh.point_data:
            raise MeshError(f"no point field named {field!r}", path)
        names.remove(field)
        names.insert(0, field)
    cols = [mesh.points] + [mesh.point_data[n][:, None] for n in names]
    if not names:
        cols.append(np.zeros((mesh.n_points, 1)))
    verts = np.hstack(cols)
    with open(path, "w", encoding="utf-8") as f:
        f.write(f"{mesh.n_points} {mesh.n_tets}\n")
        np.savetxt(f, verts, fmt="%.17g")
        np.savetxt(f, mesh.tets, fmt="%d")
