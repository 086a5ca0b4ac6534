"""A spherical shell with a spherical cavity: a cube-sphere surface extruded radially."""
from __future__ import annotations

import numpy as np

from ..core.mesh.tetmesh import TetMesh
from .gen_grid import check_size, extrude_prisms, finish

OUTER_RADIUS = 1.0
INNER_RADIUS = 0.45


def cube_sphere(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Unit directions (v, 3) and triangles (12 n^2, 3) of a welded cube-sphere.

    The 6 faces of the cube [0, n]^3 are gridded on the integer lattice, so shared
    edges weld exactly by their integer coordinates; the equiangular map
    tan(pi/4 * s) evens out the cell sizes before projecting onto the sphere.
    """
    u, v = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
    u, v = u.ravel(), v.ravel()
    lattice = []
    for axis in range(3):
        for side in (0, n):
            p = np.empty((len(u), 3), dtype=np.int64)
            p[:, axis] = side
            p[:, (axis + 1) % 3] = u
            p[:, (axis + 2) % 3] = v
            lattice.append(p)
    lattice = np.concatenate(lattice)  # (6 (n+1)^2, 3), edge points repeated
    key = (lattice[:, 0] * (n + 1) + lattice[:, 1]) * (n + 1) + lattice[:, 2]
    uniq, first, weld = np.unique(key, return_index=True, return_inverse=True)
    # Quads of each face patch, in patch-local numbering, then welded.
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    q = (i * (n + 1) + j).ravel()
    quad = np.stack([q, q + (n + 1), q + (n + 1) + 1, q + 1], axis=1)
    patches = quad[None] + (np.arange(6) * (n + 1) ** 2)[:, None, None]
    quads = weld[patches.reshape(-1, 4)]
    s = 2.0 * lattice[first] / n - 1.0
    d = np.tan(0.25 * np.pi * s)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    # Cut each (generally non-planar) quad along the diagonal that keeps the polyhedron
    # convex: with a -> c, the fourth corner d must lie inside the plane of (a, b, c).
    # Then the surface is the convex hull of its vertices at every radius.
    a, b, c, e = (d[quads[:, i]] for i in range(4))
    nrm = np.cross(b - a, c - a)
    nrm *= np.sign(np.einsum("ij,ij->i", nrm, a + b + c))[:, None]  # outward
    use_ac = np.einsum("ij,ij->i", nrm, e - a) <= 0
    tris = np.concatenate([
        np.where(use_ac[:, None], quads[:, [0, 1, 2]], quads[:, [0, 1, 3]]),
        np.where(use_ac[:, None], quads[:, [0, 2, 3]], quads[:, [1, 2, 3]]),
    ])
    return d, tris


def cavity_sphere_tet_count(size: int) -> int:
    # 12 size^2 surface triangles, size radial layers, 3 tets per prism
    return 36 * size**3


def atoms() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The molecule-like field's "atoms": centres (12, 3), amplitudes, widths.

    12 atoms on an icosahedron at mid-shell radius, every third one a bigger kind."""
    g = (1.0 + 5**0.5) / 2.0
    ico = np.array([[-1, g, 0], [1, g, 0], [-1, -g, 0], [1, -g, 0], [0, -1, g], [0, 1, g],
                    [0, -1, -g], [0, 1, -g], [g, 0, -1], [g, 0, 1], [-g, 0, -1], [-g, 0, 1]], dtype=float)
    ico /= np.linalg.norm(ico, axis=1, keepdims=True)
    big = np.arange(12) % 3 == 0
    return ico * 0.5 * (OUTER_RADIUS + INNER_RADIUS), np.where(big, 1.6, 1.0), np.where(big, 0.16, 0.12)


def make_cavity_sphere(size: int = 9) -> TetMesh:
    """A spherical shell, outer radius 1, with a concentric spherical cavity of radius
    0.45, from a welded cube-sphere surface (size x size cells per cube face) extruded
    through ``size`` radial layers, 3 tets per prism.

    Boundary vertices lie on both spheres, so the volume is a little below
    4/3 pi (1 - 0.45^3) (inscribed polyhedra). Each quad is cut along the diagonal
    that keeps both polyhedra convex: the outer surface is its own convex hull and
    the cavity is a single convex hole (exactly one imaginary cell to convexify). Tets: 36 * size**3 (size 9: 26,244;
    size 31: 1,072,476). Field "density": a molecule-like sum of Gaussians at 12
    "atoms" on an icosahedron at mid-shell radius (two kinds, different size), plus a
    faint electron cloud falling off with radius.
    """
    n = check_size("cavity_sphere", size, minimum=2)
    d, tris = cube_sphere(n)
    radii = np.linspace(INNER_RADIUS, OUTER_RADIUS, n + 1)
    pts = (radii[:, None, None] * d[None]).reshape(-1, 3)
    tets = extrude_prisms(tris, len(d), n)
    centres, amp, wid = atoms()
    r2 = ((pts[:, None, :] - centres[None]) ** 2).sum(axis=2)
    density = (amp * np.exp(-r2 / (2.0 * wid**2))).sum(axis=1)
    density += 0.15 * np.exp(-np.linalg.norm(pts, axis=1) / 0.3)
    return finish("cavity_sphere", pts, tets, {"density": density}, orient="per_tet")
