"""Write the imaginary cells to OBJ, PLY, STL or glTF/GLB through trimesh.

OBJ, glTF and GLB hold a scene with one named geometry per cell ("cell_00000", ...); in glTF
and GLB each cell's 32-bit positions are relative to its node's translation. PLY and STL hold
a single mesh, so every cell is one closed connected component of it (its own vertices,
never welded to a neighbour), which mesh tools split back into bodies; PLY's vertices are
64-bit. STL's 32-bit coordinates are refused where they would deform the cells (far from the
origin).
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


FLOAT32_RTOL = 1e-4  # STL's 32-bit rounding beyond this fraction of the cells' diagonal: refused


def _check_float32(conv: Convexification, path: Path) -> None:
    """STL holds 32-bit floats in the file's coordinates: refuse cells that far from the
    origin, for their size, that rounding would deform them."""
    lo, hi = conv.verts.min(axis=0), conv.verts.max(axis=0)
    diag = float(np.linalg.norm(hi - lo))
    rounding = float(np.abs(conv.verts).max()) * 2.0 ** -24
    if rounding > FLOAT32_RTOL * diag:
        raise ValueError(f"{path.name}: STL stores 32-bit floats, which round coordinates of up to "
                         f"{np.abs(conv.verts).max():.6g} by {rounding:.3g}, more than {FLOAT32_RTOL:g} of the cells' "
                         f"extent ({diag:.6g}); export .ply, .obj, .glb or .gltf instead")


def ply_bytes(verts: np.ndarray, tris: np.ndarray) -> bytes:
    """A binary little-endian PLY of 64-bit vertices (trimesh writes 32-bit ones, which
    deform cells far from the origin) and triangles. verts (n, 3), tris (t, 3)."""
    head = ("ply\nformat binary_little_endian 1.0\ncomment Tetra Convexify imaginary cells\n"
            f"element vertex {len(verts)}\nproperty double x\nproperty double y\nproperty double z\n"
            f"element face {len(tris)}\nproperty list uchar int vertex_indices\nend_header\n")
    faces = np.zeros(len(tris), dtype=[("n", "u1"), ("v", "<i4", (3,))])
    faces["n"], faces["v"] = 3, tris
    return head.encode() + np.ascontiguousarray(verts, dtype="<f8").tobytes() + faces.tobytes()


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
    if ext == ".stl":
        _check_float32(conv, path)
    if ext in SCENE_FORMATS:
        scene = trimesh.Scene()
        for i, m in enumerate(meshes):
            # glTF positions are 32-bit floats: each cell is stored about its own box centre,
            # which its node's transform (64-bit in the JSON) puts back, so cells far from
            # the origin (site coordinates) keep their shape
            origin = m.bounds.mean(axis=0)
            local = trimesh.Trimesh(vertices=m.vertices - origin, faces=m.faces, process=False)
            place = np.eye(4)
            place[:3, 3] = origin
            scene.add_geometry(local, geom_name=f"cell_{i:05d}", node_name=f"cell_{i:05d}", transform=place)
        kw = {"embed_buffers": True} if ext == ".gltf" else {}
        data = scene.export(file_type=SCENE_FORMATS[ext], **kw)
    elif ext == ".ply":
        one = trimesh.util.concatenate(meshes)
        data = ply_bytes(np.asarray(one.vertices), np.asarray(one.faces))
    else:
        data = trimesh.util.concatenate(meshes).export(file_type=SINGLE_FORMATS[ext])
    if isinstance(data, dict):  # .gltf: the buffers are embedded, keep the main file
        data = data[next(k for k in data if k.endswith(".gltf"))]
    path.write_bytes(data if isinstance(data, bytes) else data.encode())
    return path
