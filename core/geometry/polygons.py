"""Planar polygons in 2D frames: a basis of a plane, shoelace areas and the overlap area
of convex polygons (Sutherland-Hodgman), vectorised over rows of padded (r, k, 2) arrays.
"""
from __future__ import annotations
import numpy as np


def plane_basis(n: np.ndarray):
    """(u, w) unit vectors spanning the plane with unit normal n, u x w = n; n is (k, 3)."""
    n = np.atleast_2d(n)
    axis = np.eye(3)[np.argmin(np.abs(n), axis=1)]
    u = np.cross(n, axis)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return u, np.cross(n, u)


def polygon_area_2d(p: np.ndarray) -> np.ndarray:
    """Signed shoelace area of padded (r, k, 2) polygons."""
    q = np.roll(p, -1, axis=1)
    return 0.5 * (p[..., 0] * q[..., 1] - p[..., 1] * q[..., 0]).sum(axis=1)


def _ccw(p: np.ndarray) -> np.ndarray:
    flip = polygon_area_2d(p) < 0
    p = p.copy()
    p[flip] = p[flip, ::-1]
    return p


def convex_overlap_area(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Area of the intersection of convex polygons a[i] and b[i] (padded (r, k, 2) arrays,
    either orientation). Sutherland-Hodgman of a against every edge of b, all rows at once."""
    if len(a) == 0:
        return np.zeros(0)
    x = _ccw(a)
    b = _ccw(b)
    r = np.arange(len(x))[:, None]
    for j in range(b.shape[1]):  # loop over the few edges of a polygon
        p, q = b[:, j], b[:, (j + 1) % b.shape[1]]
        e = q - p
        s = e[:, None, 0] * (x[..., 1] - p[:, None, 1]) - e[:, None, 1] * (x[..., 0] - p[:, None, 0])
        xn, sn = np.roll(x, -1, axis=1), np.roll(s, -1, axis=1)
        keep = s >= 0
        cross = (s * sn) < 0
        t = np.where(cross, s / np.where(cross, s - sn, 1.0), 0.0)
        hit = x + t[..., None] * (xn - x)
        pts = np.stack([x, hit], axis=2).reshape(len(x), -1, 2)
        ok = np.stack([keep, cross], axis=2).reshape(len(x), -1)
        order = np.argsort(~ok, axis=1, kind="stable")
        cnt = ok.sum(axis=1)
        m = max(int(cnt.max()), 1)
        order = order[:, :m]
        pts = pts[r, order]
        # pad each row with its first vertex (repeated vertices add no area)
        pad = np.arange(m)[None, :] >= cnt[:, None]
        pts = np.where(pad[..., None], pts[:, :1], pts)
        pts[cnt == 0] = 0.0
        x = pts
    return np.abs(polygon_area_2d(x))
