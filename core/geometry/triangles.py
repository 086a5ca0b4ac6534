"""Planes of triangles: the one owner of normals, offsets and areas of triangle arrays.

A triangle (v0, v1, v2) has the area vector (v1 - v0) x (v2 - v0) / 2; its plane is the unit
normal n of that vector and the offset d with n.x + d = 0, taken through the centroid
(symmetric in the vertices, so the smallest rounding). Everything here is vectorised over
(t, 3) triangle index arrays into (n, 3) vertex arrays.
"""
from __future__ import annotations
import numpy as np

from .. import native


def triangle_normals(verts: np.ndarray, tris: np.ndarray, origin: np.ndarray | None = None) -> np.ndarray:
    """(t, 3) unnormalised normals (v1 - v0) x (v2 - v0), twice the area vectors.

    origin: optional (3,) or (t, 3) point subtracted first (no effect on the result but
    rounding: coordinates far from 0 cost no precision about a nearby origin)."""
    p = verts[tris]
    if origin is not None:
        p = p - (origin[:, None, :] if np.ndim(origin) == 2 else origin)
    return np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])


def triangle_planes(verts: np.ndarray, tris: np.ndarray):
    """(n (t, 3) unit normals, d (t,) offsets with n.x + d = 0, area (t,)) of each triangle.

    A zero-area triangle gets a zero normal and offset 0. core/native computes the same bits
    when it runs; this numpy code is the reference."""
    if native.kernel() == "native":
        out = native.triangle_planes(verts, tris)
        if out is not None:
            return out
    p = verts[tris]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    area2 = np.linalg.norm(n, axis=1)
    n = n / np.where(area2 > 0, area2, 1.0)[:, None]
    d = -np.einsum("ij,ij->i", n, p.mean(axis=1))
    return n, d, 0.5 * area2


def plane_rows(verts: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """(t, 4) planes (unit n, d) of each triangle, as rows."""
    n, d, _ = triangle_planes(verts, tris)
    return np.column_stack([n, d])


def triangle_areas(verts: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """(t,) area of each triangle."""
    return 0.5 * np.linalg.norm(triangle_normals(verts, tris), axis=1)


def sliver_mask(verts: np.ndarray, tris: np.ndarray, alt: float) -> np.ndarray:
    """Triangles whose smallest altitude is at most ``alt``: their normals are noise."""
    p = verts[tris]
    area2 = np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    longest = np.linalg.norm(p - p[:, [1, 2, 0]], axis=2).max(axis=1)
    return area2 <= alt * longest
