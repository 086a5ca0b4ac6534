"""A curvilinear "blunt fin": the flow domain around a blunt-nosed fin standing on a plate.

Like the NASA Blunt Fin data set: a C-grid wraps the fin (a slab with a half-cylinder
nose, cut in half by the symmetry plane y = 0) in the x-y plane and is stacked along z
from the plate (z = 0) to the top (the fin spans the full height). The domain is a box
bent around the fin: every outer face is planar except the fin wall that cuts in.
"""
from __future__ import annotations

import numpy as np

from ..core.mesh.tetmesh import TetMesh
from .gen_grid import check_size, finish, hex_tets

NOSE_RADIUS = 1.0  # fin half thickness; nose centre at the origin
FIN_LENGTH = 6.0  # the fin runs from the nose to x = FIN_LENGTH (outflow plane)
UPSTREAM = 6.0  # inflow plane at x = -UPSTREAM
WIDTH = 6.0  # side wall at y = WIDTH
HEIGHT = 6.0  # top at z = HEIGHT
SHOCK_STANDOFF = 0.6


def _c_grid(ni: int, nj: int) -> np.ndarray:
    """(ni+1, nj+1, 2) x-y points: i along the fin wall from the outflow end around
    the nose to the symmetry plane, j from the wall out to the box (clustered at the wall)."""
    a = NOSE_RADIUS
    n_side = ni // 2
    t_side = np.linspace(0.0, 1.0, n_side + 1)
    t_nose = np.linspace(0.0, 1.0, ni - n_side + 1)[1:]
    # Wall: straight side y = a from x = L to 0, then the quarter nose from 90 to 180 deg.
    side_in = np.stack([FIN_LENGTH * (1.0 - t_side), np.full_like(t_side, a)], 1)
    ang = 0.5 * np.pi * (1.0 + t_nose)
    nose_in = a * np.stack([np.cos(ang), np.sin(ang)], 1)
    # Box: top wall y = W above the straight side, then round the front corner by arc length.
    side_out = np.stack([FIN_LENGTH * (1.0 - t_side), np.full_like(t_side, WIDTH)], 1)
    s = t_nose * (UPSTREAM + WIDTH)
    nose_out = np.where((s <= UPSTREAM)[:, None], np.stack([-s, np.full_like(s, WIDTH)], 1),
                        np.stack([np.full_like(s, -UPSTREAM), WIDTH - (s - UPSTREAM)], 1))
    inner = np.concatenate([side_in, nose_in])
    outer = np.concatenate([side_out, nose_out])
    t = np.linspace(0.0, 1.0, nj + 1)
    rho = (np.expm1(2.0 * t) / np.expm1(2.0))[None, :, None]  # boundary-layer clustering
    return inner[:, None, :] + rho * (outer - inner)[:, None, :]


def blunt_fin_tet_count(size: int) -> int:
    # (4 size) x (2 size) x (2 size) hexes, 6 tets each
    return 96 * size**3


def make_blunt_fin(size: int = 6) -> TetMesh:
    """The flow domain around a blunt fin on a flat plate (half domain, y >= 0).

    Box x in [-6, 6], y in [0, 6], z in [0, 6] minus the fin: the slab y < 1, x in
    [0, 6] with a half-cylinder nose of radius 1 centred on the z axis. Curvilinear
    C-grid of 4 size (around the fin) x 2 size (wall to box) x 2 size (plate to top)
    hexes, 6 tets each: 96 * size**3 tets (size 6: 20,736; size 22: 1,022,208).
    Field "density" (free stream 1): a bow shock standing off the nose jumps it to
    about 2.6, the stagnation region in front of the nose and the horseshoe
    separation where the fin meets the plate push it higher, and it relaxes
    downstream along the fin.
    """
    n = check_size("blunt_fin", size)
    ni, nj, nk = 4 * n, 2 * n, 2 * n
    xy = _c_grid(ni, nj)  # (ni+1, nj+1, 2)
    t = np.linspace(0.0, 1.0, nk + 1)
    z = HEIGHT * np.expm1(1.5 * t) / np.expm1(1.5)  # cluster near the plate
    shape = (ni + 1, nj + 1, nk + 1)
    pts = np.empty(shape + (3,))
    pts[..., :2] = xy[:, :, None, :]
    pts[..., 2] = z[None, None, :]
    pts = pts.reshape(-1, 3)
    tets = hex_tets((ni, nj, nk), "kuhn")
    return finish("blunt_fin", pts, tets, {"density": _density(pts)})


def _density(p: np.ndarray) -> np.ndarray:
    x, y, z = p.T
    a = NOSE_RADIUS
    # Bow shock: a paraboloid-like sheet standing off the nose, sweeping back with y.
    x_shock = -(a + SHOCK_STANDOFF) + y**2 / (3.0 * a)
    behind = 0.5 * (1.0 + np.tanh((x - x_shock) / 0.15))
    decay = np.exp(-np.maximum(x, 0.0) / 8.0) * np.exp(-np.maximum(y - a, 0.0) / 6.0)
    rho = 1.0 + 1.6 * behind * decay
    d_nose = np.hypot(x, y) - a  # distance from the nose wall in front of it
    stagnation = np.exp(-((np.maximum(d_nose, 0.0) / 0.5) ** 2)) * (x < 0.5)
    horseshoe = np.exp(-(((x + 2.0 * a) / 0.6) ** 2 + (y / 1.5) ** 2 + (z / 0.5) ** 2))
    boundary_layer = 1.0 - 0.25 * np.exp(-z / 0.15)  # hot, thin gas at the plate
    return (rho + 0.8 * stagnation + 0.7 * horseshoe) * boundary_layer
