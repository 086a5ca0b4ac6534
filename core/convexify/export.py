"""Write the imaginary cells to OBJ, PLY, STL or glTF/GLB through trimesh.

OBJ, glTF and GLB hold a scene with one named geometry per cell ("cell_00000", ...). PLY and
STL hold a single mesh, so every cell is one closed connected component of it (its own
vertices, never welded to a neighbour), which mesh tools split back into bodies.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .result import Convexification

SCENE_FORMATS = {".obj": "obj", ".gltf": "gltf", ".glb": "glb"}
SINGLE_FORMATS = {".ply": "ply", ".stl": "stl"}
EXPORT_EXTENSIONS = tuple(SCENE_FORMATS) + tuple(SINGLE_FORMATS)


def cell_meshes(conv: Convexification, explode: float = 0.0) -> list:
    """One trimesh.Trimesh per cell; ``explode`` moves each cell away from the centre of
    all cells by that fraction of its centroid's offset (for display)."""
    import trimesh

    out = []
    centre = conv.verts.mean(axis=0) if len(conv.verts) else np.zeros(3)
    for c in range(conv.n_cells):  # one object per cell is what the file holds
        v = conv.cell_verts(c)
        if explode:
            v = v + explode * (v.mean(axis=0) - centre)
        out.append(trimesh.Trimesh(vertices=v, faces=conv.cell_triangles(c), process=False))
    return out


def export_cells(conv: Convexification, path, explode: float = 0.0) -> Path:
    """Write the cells to ``path``; the format follows the extension (see module doc)."""
    import trimesh

    path = Path(path)
    ext = path.suffix.lower()
    if ext not in EXPORT_EXTENSIONS:
        raise ValueError(f"{path.name}: unsupported export format {ext!r}; use one of {', '.join(EXPORT_EXTENSIONS)}")
    if conv.n_cells == 0:
        raise ValueError("there are no imaginary cells to export (the mesh is convex)")
    meshes = cell_meshes(conv, explode)
    if ext in SCENE_FORMATS:
        scene = trimesh.Scene()
        for i, m in enumerate(meshes):
            scene.add_geometry(m, geom_name=f"cell_{i:05d}", node_name=f"cell_{i:05d}")
        kw = {"embed_buffers": True} if ext == ".gltf" else {}
        data = scene.export(file_type=SCENE_FORMATS[ext], **kw)
    else:
        data = trimesh.util.concatenate(meshes).export(file_type=SINGLE_FORMATS[ext])
    if isinstance(data, dict):  # .gltf: the buffers are embedded, keep the main file
        data = data[next(k for k in data if k.endswith(".gltf"))]
    path.write_bytes(data if isinstance(data, bytes) else data.encode())
    return path
