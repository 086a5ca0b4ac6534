"""Per-tet shader data packed as float32 texels (pure numpy, no bpy).

The fragment shader intersects the eye ray with the tet's four face planes and evaluates
the scalar and gradient fields at the entry and exit points. Both fields are affine inside a
tet, so each tet is described by TEXELS_PER_TET RGBA texels fetched with texelFetch:

    texel 0..3  face plane i (opposite vertex i): outward normal n (xyz), offset d (w),
                points x on the plane satisfy n.x = d
    texel 4     scalar s(x) = g.x + c: g (xyz), c (w); a cell field has g = 0
    texel 5..7  gradient field G(x) = M x + b: row k of M (xyz), b_k (w)

Coordinates are relative to ``origin`` (the mesh bounds centre) so that float32 keeps the
precision of small tets far from the world origin; the renderer folds the shift into the
model matrix.
"""
from __future__ import annotations

import numpy as np

from ..core.mesh.tetmesh import FACE_VERTS, TetMesh

TEXELS_PER_TET = 8
TEXTURE_WIDTH = 8192  # texels per row of the 2D data textures; tet t starts at texel 8 t

# Triangle list per tet (12 vertices): each face in the outward FACE_VERTS order, so it is
# counter-clockwise, i.e. front facing, when seen from outside. Mirrored in shaders.VERTEX.
TET_TRIANGLES = FACE_VERTS.reshape(-1)
VERTS_PER_TET = 12


def _face_normals(points: np.ndarray, tets: np.ndarray):
    """(m, 4, 3) outward face normals scaled by twice the face area, and face i's first vertex."""
    p = points[tets[:, FACE_VERTS]]  # (m, 4, 3, 3)
    return np.cross(p[:, :, 1] - p[:, :, 0], p[:, :, 2] - p[:, :, 0]), p[:, :, 0]


def face_planes(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """(m, 4, 4) outward face planes (n, d) of every tet, n.x = d on face i."""
    nrm, p0 = _face_normals(points, tets)
    n = nrm / np.linalg.norm(nrm, axis=2, keepdims=True)
    return np.concatenate([n, np.einsum("mfi,mfi->mf", n, p0)[..., None]], axis=2)


def barycentric_gradients(points: np.ndarray, tets: np.ndarray, normals=None) -> np.ndarray:
    """(m, 4, 3) gradient of each barycentric coordinate: lambda_i falls to 0 across face i,
    so grad lambda_i = -N_i / (6 V) with N_i the area-scaled outward normal of face i."""
    nrm = _face_normals(points, tets)[0] if normals is None else normals
    a = points[tets[:, 0]]
    e = points[tets[:, 1:]] - a[:, None]
    vol6 = np.einsum("ij,ij->i", np.cross(e[:, 0], e[:, 1]), e[:, 2])
    return -nrm / vol6[:, None, None]


def affine_fit(points: np.ndarray, tets: np.ndarray, values: np.ndarray, grad_lambda=None):
    """Affine interpolant f(x) = J x + c of per-vertex ``values`` (n,) or (n, k) in each tet.

    Returns J (m, k, 3) and c (m, k) (J (m, 3) and c (m,) for scalar values)."""
    gl = barycentric_gradients(points, tets) if grad_lambda is None else grad_lambda
    v = values[:, None] if values.ndim == 1 else values
    vt = v[tets]  # (m, 4, k)
    jac = np.einsum("mik,mic->mkc", vt, gl)  # sum_i v_i grad lambda_i
    c = vt[:, 0] - np.einsum("mkc,mc->mk", jac, points[tets[:, 0]])
    if values.ndim == 1:
        return jac[:, 0], c[:, 0]
    return jac, c


def tet_geometry(mesh: TetMesh, origin: np.ndarray) -> dict:
    """What ``pack_tets`` needs of the geometry alone (computed once per mesh, reused for
    every field and series step): face planes (m, 4, 4) and barycentric gradients (m, 4, 3)
    in coordinates relative to ``origin``."""
    pts = mesh.points - origin
    nrm, p0 = _face_normals(pts, mesh.tets)
    n = nrm / np.linalg.norm(nrm, axis=2, keepdims=True)
    planes = np.concatenate([n, np.einsum("mfi,mfi->mf", n, p0)[..., None]], axis=2)
    return {"points": pts, "planes": planes.astype(np.float32), "grad_lambda": barycentric_gradients(pts, mesh.tets, nrm)}


def pack_tets(mesh: TetMesh, values: np.ndarray | None, gradients: np.ndarray, origin: np.ndarray,
              cell_values: np.ndarray | None = None, geometry: dict | None = None) -> np.ndarray:
    """(rows, TEXTURE_WIDTH, 4) float32 texel image with TEXELS_PER_TET texels per tet.

    ``values`` (n,) per point, or ``cell_values`` (m,) per tet: a cell value is the affine
    field g = 0, c = value, so the shader's front and back scalars are equal. ``geometry``:
    ``tet_geometry(mesh, origin)``, when already known."""
    if cell_values is not None:
        cell_values = np.asarray(cell_values, dtype=np.float64)
        if cell_values.shape != (mesh.n_tets,):
            raise ValueError(f"cell field has shape {cell_values.shape}, mesh has {mesh.n_tets} tets")
        values = np.zeros(mesh.n_points)  # placeholder: replaced per tet below
    if len(values) != mesh.n_points or gradients.shape != (mesh.n_points, 3):
        raise ValueError(
            f"field has {len(values)} values and gradients {gradients.shape}, mesh has {mesh.n_points} points"
        )
    geo = tet_geometry(mesh, origin) if geometry is None else geometry
    pts, gl = geo["points"], geo["grad_lambda"]
    tets = mesh.tets
    out = np.empty((mesh.n_tets, TEXELS_PER_TET, 4), dtype=np.float32)
    out[:, 0:4] = geo["planes"]
    if cell_values is None:
        g, c = affine_fit(pts, tets, values, gl)
        out[:, 4, :3], out[:, 4, 3] = g, c
    else:
        out[:, 4, :3] = 0.0
        out[:, 4, 3] = cell_values
    if np.any(gradients):
        jac, b = affine_fit(pts, tets, gradients, gl)
        out[:, 5:8, :3], out[:, 5:8, 3] = jac, b
    else:  # unlit: no gradient field to fit
        out[:, 5:8] = 0.0
    return texel_rows(out.reshape(-1, 4))


def texel_rows(values: np.ndarray, fill=0) -> np.ndarray:
    """Lay (k, c) values out as a (rows, TEXTURE_WIDTH, c) texel image, item i at texel i."""
    k, c = values.shape
    rows = max(1, -(-k // TEXTURE_WIDTH))
    flat = np.full((rows * TEXTURE_WIDTH, c), fill, dtype=values.dtype)
    flat[:k] = values
    return flat.reshape(rows, TEXTURE_WIDTH, c)


def point_texels(mesh: TetMesh, origin: np.ndarray) -> np.ndarray:
    """Point positions relative to ``origin`` as RGBA32F texels (w unused)."""
    p = np.zeros((mesh.n_points, 4), dtype=np.float32)
    p[:, :3] = mesh.points - origin
    return texel_rows(p)


# Blender's Python GPUTexture only accepts FLOAT data, so indices travel as float32, which is
# exact for integers below 2**24.
MAX_INDEX = 2**24


def _check_index_range(n: int, what: str):
    if n > MAX_INDEX:
        raise ValueError(f"{what}: {n} exceeds the GPU renderer's limit of {MAX_INDEX} (float32-exact indices)")


def tet_vertex_texels(mesh: TetMesh) -> np.ndarray:
    """The four point indices of each tet as RGBA32F texels (exact integers)."""
    _check_index_range(mesh.n_points, "number of points")
    _check_index_range(mesh.n_tets, "number of tets")
    return texel_rows(mesh.tets.astype(np.float32))


def order_texels(order: np.ndarray) -> np.ndarray:
    """The per-frame draw order (tet indices, back to front) as R32F texels (exact
    integers): the only data uploaded per frame. Draw slot k (vertices 12 k .. 12 k + 11)
    shows tet order[k]."""
    order = np.asarray(order)
    rows = max(1, -(-len(order) // TEXTURE_WIDTH))
    flat = np.zeros(rows * TEXTURE_WIDTH, dtype=np.float32)
    flat[: len(order)] = order  # one conversion pass, no temporaries
    return flat.reshape(rows, TEXTURE_WIDTH, 1)
