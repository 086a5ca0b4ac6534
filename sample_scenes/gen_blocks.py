"""Voxel samples: a grid of unit cubes with an optional keep mask, and a block with tunnels."""
from __future__ import annotations

import numpy as np

from ..core.mesh.tetmesh import TetMesh, signed_volumes
from .gen_grid import KUHN, _CORNER_OFFSETS, check_size, finish


def _voxel_tets(keep: np.ndarray) -> np.ndarray:
    """6 Kuhn tets per kept voxel, vertex ids over the full (nx+1, ny+1, nz+1) lattice."""
    nx, ny, nz = keep.shape
    cells = np.argwhere(keep)  # (C, 3), C order
    idx = cells[:, None, :] + _CORNER_OFFSETS[None]
    corners = (idx[..., 0] * (ny + 1) + idx[..., 1]) * (nz + 1) + idx[..., 2]
    return corners[:, KUHN].reshape(-1, 4)


def _lattice(shape) -> np.ndarray:
    nx, ny, nz = shape
    g = np.meshgrid(np.arange(nx + 1), np.arange(ny + 1), np.arange(nz + 1), indexing="ij")
    return np.stack([a.ravel() for a in g], axis=1).astype(np.float64)


def cube_grid_tet_count(size: int) -> int:
    return 6 * size**3


def make_cube_grid(n=(4, 4, 4), keep=None, size=None) -> TetMesh:
    """A grid of unit cubes [0,nx]x[0,ny]x[0,nz], each cube split into 6 tets (Kuhn).

    n:    (nx, ny, nz) cubes; ``size`` (an int) overrides it with (size, size, size).
    keep: optional bool array (nx, ny, nz); False removes that cube, so any concave,
          disconnected or hollow test mesh with a known volume can be built. Points no
          kept cube uses are dropped; the rest keep their integer coordinates.
    Field "linear" = x + 2y + 3z (exactly linear, so any interpolation is exact).
    Tets: 6 * keep.sum() (6 * size**3 for a full grid). Volume: keep.sum().
    """
    if size is not None:
        n = (check_size("cube_grid", size),) * 3
    n = tuple(int(v) for v in n)
    if len(n) != 3 or min(n) < 1:
        raise ValueError(f"cube_grid: n must be three positive ints, got {n}")
    if keep is None:
        keep = np.ones(n, dtype=bool)
    keep = np.asarray(keep)
    if keep.shape != n:
        raise ValueError(f"cube_grid: keep has shape {keep.shape}, expected {n}")
    if keep.dtype != bool:
        raise TypeError(f"cube_grid: keep must be a bool array, got {keep.dtype}")
    if not keep.any():
        raise ValueError("cube_grid: keep removes every cube")
    pts = _lattice(n)
    field = pts @ np.array([1.0, 2.0, 3.0])
    return finish("cube_grid", pts, _voxel_tets(keep), {"linear": field})


def make_voxel_mesh(keep, jitter: float = 0.0, seed: int = 0) -> TetMesh:
    """6 Kuhn tets per kept voxel over the whole (nx+1, ny+1, nz+1) lattice: unused points
    stay, so point ids are lattice ids. ``jitter`` moves every lattice point by up to that
    much (seeded), which slants the faces; a tet it inverts is turned back. Field "s" = x.
    For tests and benches that need a concave voxel mesh with a known volume (keep.sum())."""
    keep = np.asarray(keep, bool)
    pts = _lattice(keep.shape)
    if jitter:
        pts = pts + np.random.default_rng(seed).uniform(-jitter, jitter, pts.shape)
    tets = _voxel_tets(keep)
    neg = signed_volumes(pts, tets) < 0
    tets[neg] = tets[neg][:, [1, 0, 2, 3]]
    return TetMesh(pts, tets, point_data={"s": pts[:, 0].copy()})


# Tunnel block layout in units of `size` voxels: a 7 x 5 x 5 block with three straight
# square tunnels, one per axis, kept one unit apart so they never meet (genus 3).
TUNNEL_BLOCK_UNITS = (7, 5, 5)
TUNNELS = (  # (axis, (lo, hi) on the first other axis, (lo, hi) on the second)
    (0, (1, 2), (1, 2)),  # along x, at y in [1,2), z in [1,2)
    (1, (2, 3), (3, 4)),  # along y, at x in [2,3), z in [3,4)
    (2, (4, 5), (3, 4)),  # along z, at x in [4,5), y in [3,4)
)
TUNNEL_BLOCK_VOLUME = 7 * 5 * 5 - 7 - 5 - 5  # 158 unit cubes (block units are length 1)


def tunnel_block_tet_count(size: int) -> int:
    return 6 * TUNNEL_BLOCK_VOLUME * size**3


def tunnel_keep(size: int) -> np.ndarray:
    """Voxel mask of the tunnel block at ``size`` voxels per unit (False: tunnel)."""
    keep = np.ones(tuple(u * size for u in TUNNEL_BLOCK_UNITS), dtype=bool)
    for axis, (a0, a1), (b0, b1) in TUNNELS:
        others = [a for a in range(3) if a != axis]
        sl = [slice(None)] * 3
        sl[others[0]] = slice(a0 * size, a1 * size)
        sl[others[1]] = slice(b0 * size, b1 * size)
        keep[tuple(sl)] = False
    return keep


def make_tunnel_block(size: int = 3) -> TetMesh:
    """A 7 x 5 x 5 block pierced by three straight square tunnels (one along each axis,
    never meeting: genus 3), as a voxel grid of ``size`` voxels per unit.

    Volume = 158 exactly (block 175 minus tunnels 7 + 5 + 5). Tets: 948 * size**3
    (size 3: 25,596; size 11: 1,261,788). Field "temperature": the bottom face is
    heated, the tunnels carry coolant, so the block is hottest far from the tunnels.
    """
    s = check_size("tunnel_block", size)
    keep = tunnel_keep(s)
    n = keep.shape
    pts = _lattice(n) / s
    temp = 80.0 - 30.0 * pts[:, 2] / TUNNEL_BLOCK_UNITS[2]
    for axis, (a0, a1), (b0, b1) in TUNNELS:
        others = [a for a in range(3) if a != axis]
        d2 = (pts[:, others[0]] - 0.5 * (a0 + a1)) ** 2 + (pts[:, others[1]] - 0.5 * (b0 + b1)) ** 2
        temp -= 35.0 * np.exp(-d2 / 0.8)
    return finish("tunnel_block", pts, _voxel_tets(keep), {"temperature": temp})


def voxel_mesh_and_boxes(keep):
    """Cube grid with holes, and its exact bounding-box convexification built by hand:
    one imaginary box cell per removed voxel (an independent truth for the sorting tests and
    the sorting bench; only the interface arrays a sort graph needs)."""
    from types import SimpleNamespace

    keep = np.asarray(keep, dtype=bool)
    mesh = make_cube_grid(keep.shape, keep=keep)
    empty = ~keep
    imaginary_id = np.full(keep.shape, -1)
    imaginary_id[empty] = np.arange(int(empty.sum()))
    vox = np.floor(mesh.centroids[mesh.boundary_tet]).astype(int)
    nb = vox + np.rint(mesh.boundary_normals).astype(int)
    inside = np.all((nb >= 0) & (nb < keep.shape), axis=1)
    cell = np.full(len(nb), -1)
    cell[inside] = imaginary_id[tuple(nb[inside].T)]
    tri = np.flatnonzero(cell >= 0)
    pairs, planes = [], []
    for k in range(3):
        sl = [slice(None)] * 3
        sl[k] = slice(0, -1)
        sh = [slice(None)] * 3
        sh[k] = slice(1, None)
        both = np.argwhere(empty[tuple(sl)] & empty[tuple(sh)])
        other = both.copy()
        other[:, k] += 1
        pairs.append(np.c_[imaginary_id[tuple(both.T)], imaginary_id[tuple(other.T)]])
        pl = np.zeros((len(both), 4))
        pl[:, k] = 1.0
        pl[:, 3] = -(both[:, k] + 1.0)
        planes.append(pl)
    conv = SimpleNamespace(n_cells=int(empty.sum()), contact_tri=tri, contact_cell=cell[tri],
                           cut_pairs=np.concatenate(pairs), cut_planes=np.concatenate(planes))
    return mesh, conv
