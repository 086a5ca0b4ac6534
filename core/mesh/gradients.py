"""Gradients of a point scalar field on a tet mesh (linear per tet).

Per tet the gradient is exact: g solves [p1-p0, p2-p0, p3-p0]^T g = [s1-s0, s2-s0, s3-s0].
Per vertex: the volume-weighted average of the gradients of the incident tets, then
normalised to unit length (vertices whose average vanishes keep a zero vector), so lighting
depends on the direction of the gradient and not on the field's units.
"""
from __future__ import annotations

import numpy as np


def tet_gradients(points: np.ndarray, tets: np.ndarray, values: np.ndarray) -> np.ndarray:
    """(m, 3) exact gradient of the linear interpolant in each tet."""
    p = points[tets]
    E = p[:, 1:] - p[:, :1]  # (m, 3, 3) rows are edges
    ds = values[tets[:, 1:]] - values[tets[:, :1]]  # (m, 3)
    # Flat tets have no gradient (and no volume weight): zero, instead of a singular solve.
    det = np.linalg.det(E)
    flat = ~(np.abs(det) > 1e-12 * np.einsum("mij,mij->m", E, E) ** 1.5)
    E = E.copy()
    E[flat] = np.eye(3)
    g = np.linalg.solve(E, ds[..., None])[..., 0]
    g[flat] = 0.0
    return g


def vertex_gradients(points: np.ndarray, tets: np.ndarray, values: np.ndarray, volumes: np.ndarray | None = None,
                     normalise: bool = True, grad_lambda: np.ndarray | None = None) -> np.ndarray:
    """(n, 3) volume-weighted average of incident tet gradients, unit length if ``normalise``.
    ``grad_lambda`` (m, 4, 3), the gradients of the barycentric coordinates, if known, gives
    the tet gradients as sum_i v_i grad(lambda_i) instead of a solve per tet."""
    if grad_lambda is not None:
        g = np.einsum("mi,mic->mc", values[tets], grad_lambda)
    else:
        g = tet_gradients(points, tets, values)
    if volumes is None:
        p = points[tets]
        volumes = np.abs(np.einsum("ij,ij->i", np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), p[:, 3] - p[:, 0])) / 6
    n = len(points)
    idx = tets.ravel()
    wg = np.repeat(g * volumes[:, None], 4, axis=0)
    acc = np.stack([np.bincount(idx, weights=wg[:, c], minlength=n) for c in range(3)], axis=1)
    wsum = np.bincount(idx, weights=np.repeat(volumes, 4), minlength=n)
    acc /= np.where(wsum > 0, wsum, 1.0)[:, None]
    if normalise:
        nrm = np.linalg.norm(acc, axis=1, keepdims=True)
        scale = np.max(nrm) if len(nrm) else 0.0
        acc = np.where(nrm > 1e-12 * max(scale, 1e-300), acc / np.where(nrm > 0, nrm, 1.0), 0.0)
    return acc


def mesh_vertex_gradients(mesh, field: str) -> np.ndarray:
    """``vertex_gradients`` of a TetMesh's point field (of a cell field: of its interpolation to
    the points), cached on the mesh object."""
    cache = mesh.__dict__.setdefault("_vertex_gradient_cache", {})
    if field not in cache:
        cache[field] = vertex_gradients(mesh.points, mesh.tets, mesh.point_values(field), mesh.volumes)
    return cache[field]
