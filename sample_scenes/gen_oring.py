"""A synthetic O-grid (a thick pipe section) with an unwelded, misaligned seam.

Real curvilinear O-grids store the seam plane of vertices twice (first and last
angular layer) and split hexes into tets independently on each side, so the two sides
are separate boundary surfaces lying exactly on each other with different triangle
diagonals. Here: 5 tets per hex with alternating parity (conforming everywhere inside)
and an ODD number of angular cells, so the two cells facing each other across the seam
have the same parity and cut their coincident faces along opposite diagonals.
"""
from __future__ import annotations

import numpy as np

from ..core.mesh.tetmesh import TetMesh
from .gen_grid import check_size, finish, hex_tets

INNER_RADIUS = 1.0
OUTER_RADIUS = 2.0
HEIGHT = 1.0


def oring_cells(size: int) -> tuple[int, int, int]:
    """(radial, angular, axial) hex counts; the angular count is odd."""
    return size, 6 * size + 1, size


def oring_seam_tet_count(size: int) -> int:
    nr, nt, nz = oring_cells(size)
    return 5 * nr * nt * nz


def make_oring_seam(size: int = 10) -> TetMesh:
    """A ring r in [1, 2], z in [0, 1] around the z axis, angle theta in [0, 2 pi],
    as an O-grid whose seam (the half plane y = 0, x > 0) is NOT welded.

    Grid: size radial x (6 size + 1) angular x size axial hexes, 5 tets each:
    5 size^2 (6 size + 1) tets (size 10: 30,500; size 33: 1,083,555). The vertices of
    the last angular layer (theta = 2 pi) are exact copies of the first (theta = 0),
    with their own ids; the coincident boundary triangles on the two sides use
    different diagonals. Volume: the ring with an inscribed polygon of 6 size + 1
    sides, nt/2 sin(2 pi/nt) (R^2 - r^2) h, below pi (R^2 - r^2) h by ~ (2pi/nt)^2/6.
    Field "pressure": a swirling pipe flow, high at the outer wall, varying around
    the ring and along it (continuous across the seam: the copies share values).
    """
    n = check_size("oring_seam", size)
    nr, nt, nz = oring_cells(n)
    r = np.linspace(INNER_RADIUS, OUTER_RADIUS, nr + 1)
    th = 2.0 * np.pi * np.arange(nt + 1) / nt
    c, s = np.cos(th), np.sin(th)
    c[-1], s[-1] = c[0], s[0]  # the duplicated seam layer lies exactly on the first
    z = np.linspace(0.0, HEIGHT, nz + 1)
    R, C = np.meshgrid(r, c, indexing="ij")
    S = np.meshgrid(r, s, indexing="ij")[1]
    shape = (nr + 1, nt + 1, nz + 1)
    pts = np.empty(shape + (3,))
    pts[..., 0] = (R * C)[:, :, None]
    pts[..., 1] = (R * S)[:, :, None]
    pts[..., 2] = z[None, None, :]
    pts = pts.reshape(-1, 3)
    tets = hex_tets((nr, nt, nz), "five")
    x, y, zz = pts.T
    rr = np.hypot(x, y)
    pressure = 1.0 + 0.5 * (rr - INNER_RADIUS) ** 2 + 0.2 * x / rr * np.cos(np.pi * zz / HEIGHT) + 0.1 * y / rr
    return finish("oring_seam", pts, tets, {"pressure": pressure})
