"""Conforming tet splits of structured grids, shared by the sample generators.

Two ways to get a conforming tet mesh without any per-cell Python:

* ``hex_tets``: a structured (ni, nj, nk) block of hexahedra, each split into 6 tets
  along its main diagonal (Kuhn / Freudenthal split: every quad face is cut along the
  diagonal through its lowest corner, so neighbours always agree, also across a
  periodic wrap) or into 5 tets with alternating parity (neighbours have opposite
  parity and so cut their shared face the same way).
* ``extrude_prisms``: a triangulated surface extruded through layers; each prism is cut
  into 3 tets with every side quad cut from the end of the smaller surface vertex id at
  the bottom to the larger at the top, a rule both prisms on a quad agree on.

``finish`` checks orientation and returns the ``TetMesh``.
"""
from __future__ import annotations

import itertools

import numpy as np

from ..core.mesh.tetmesh import TetMesh, signed_volumes

# Corner c of a hex has local offsets (c & 1, (c >> 1) & 1, (c >> 2) & 1).
_CORNER_OFFSETS = np.array([[(c >> a) & 1 for a in range(3)] for c in range(8)], dtype=np.int64)


def _positive(local: np.ndarray) -> np.ndarray:
    """Swap the last two corners of the local tets that are negative in index space."""
    local = np.array(local, dtype=np.int64)
    ref = _CORNER_OFFSETS.astype(np.float64)
    neg = signed_volumes(ref, local) < 0
    local[neg] = local[neg][:, [0, 1, 3, 2]]
    return local


# 6 tets: one per axis permutation, the path 000 -> e_a -> e_a+e_b -> 111.
KUHN = _positive([[0, 1 << a, (1 << a) | (1 << b), 7] for a, b, _ in itertools.permutations(range(3))])
# 5 tets, even parity: corner tets at the even corners 000, 110, 101, 011 plus the
# central tet of the odd corners. Odd parity is the mirror image (flip x).
FIVE_EVEN = _positive([[0, 1, 2, 4], [3, 1, 2, 7], [5, 1, 4, 7], [6, 2, 4, 7], [1, 2, 4, 7]])
FIVE_ODD = _positive(np.array([[0, 1, 2, 4], [3, 1, 2, 7], [5, 1, 4, 7], [6, 2, 4, 7], [1, 2, 4, 7]]) ^ 1)


def grid_point_shape(cells, periodic=(False, False, False)) -> tuple[int, int, int]:
    """Vertex grid shape of a cell block: one more vertex per axis unless it wraps."""
    return tuple(int(n) if p else int(n) + 1 for n, p in zip(cells, periodic))


def hex_tets(cells, split: str = "kuhn", periodic=(False, False, False), parity_offset: int = 0) -> np.ndarray:
    """Tets (6 or 5 per hex) of a structured block of ``cells = (ni, nj, nk)`` hexahedra.

    Vertices are numbered C-order over ``grid_point_shape(cells, periodic)``; along a
    periodic axis the last cell wraps to vertex index 0. Tets are positive when the
    map from index space (i, j, k) to space preserves orientation. Cells come out in
    C order, ``5 or 6`` consecutive tets per cell.
    """
    ni, nj, nk = (int(n) for n in cells)
    if min(ni, nj, nk) < 1:
        raise ValueError(f"a hex block needs at least one cell per axis, got {cells}")
    for n, p in zip((ni, nj, nk), periodic):
        if p and n < 3:
            raise ValueError(f"a periodic axis needs at least 3 cells, got {n}")
    shape = grid_point_shape((ni, nj, nk), periodic)
    i, j, k = np.meshgrid(np.arange(ni), np.arange(nj), np.arange(nk), indexing="ij")
    base = np.stack([i.ravel(), j.ravel(), k.ravel()], axis=1)  # (C, 3)
    idx = base[:, None, :] + _CORNER_OFFSETS[None, :, :]  # (C, 8, 3)
    for a in range(3):
        if periodic[a]:
            idx[:, :, a] %= shape[a]
    corners = (idx[..., 0] * shape[1] + idx[..., 1]) * shape[2] + idx[..., 2]  # (C, 8)
    if split == "kuhn":
        return corners[:, KUHN].reshape(-1, 4)
    if split == "five":
        odd = ((base.sum(axis=1) + parity_offset) % 2 == 1)[:, None, None]
        return np.where(odd, corners[:, FIVE_ODD], corners[:, FIVE_EVEN]).reshape(-1, 4)
    raise ValueError(f"unknown hex split {split!r} (use 'kuhn' or 'five')")


def extrude_prisms(tris: np.ndarray, n_surface: int, n_layers: int) -> np.ndarray:
    """Tets of a triangulated surface (ids < n_surface) extruded through ``n_layers``.

    Layer l's copy of surface vertex v has id ``l * n_surface + v``. Orientation is
    whatever the ids give; ``finish(..., orient="per_tet")`` fixes it.
    """
    t = np.sort(np.asarray(tris, dtype=np.int64), axis=1)
    a, b, c = t[:, 0], t[:, 1], t[:, 2]
    up = n_surface
    # Side quad (p, q), p < q, is always cut along p -> q'.
    one = np.stack([np.stack([a, b, c, c + up], 1), np.stack([a, b, b + up, c + up], 1),
                    np.stack([a, a + up, b + up, c + up], 1)], axis=1).reshape(-1, 4)
    off = (np.arange(n_layers, dtype=np.int64) * n_surface)[:, None, None]
    return (one[None] + off).reshape(-1, 4)


def compact(points: np.ndarray, tets: np.ndarray, fields: dict) -> tuple[np.ndarray, np.ndarray, dict]:
    """Drop the points no tet uses and renumber."""
    used = np.zeros(len(points), dtype=bool)
    used[tets.ravel()] = True
    if used.all():
        return points, tets, fields
    new = np.cumsum(used) - 1
    return points[used], new[tets], {k: v[used] for k, v in fields.items()}


def finish(name: str, points: np.ndarray, tets: np.ndarray, fields: dict, orient: str = "global") -> TetMesh:
    """Orient, drop unused points and build the mesh; raise if the map folded cells.

    orient="global": the construction's orientation is the same for every tet (one
    consistent map), so a mix of signs means inverted cells, a generator bug.
    orient="per_tet": the local vertex order is arbitrary (``extrude_prisms``).
    """
    points = np.ascontiguousarray(points, dtype=np.float64)
    tets = np.ascontiguousarray(tets, dtype=np.int64)
    vol = signed_volumes(points, tets)
    scale = float(np.ptp(points, axis=0).max()) ** 3 if len(points) else 1.0
    tiny = np.abs(vol) <= 1e-14 * scale
    if tiny.any():
        raise RuntimeError(f"{name}: {int(tiny.sum())} degenerate tets (zero volume)")
    neg = vol < 0
    if orient == "global":
        if neg.all():
            tets = tets[:, [0, 1, 3, 2]]
        elif neg.any():
            raise RuntimeError(f"{name}: the coordinate map inverts {int(neg.sum())} of {len(tets)} tets")
    elif orient == "per_tet":
        tets = tets.copy()
        tets[neg] = tets[neg][:, [0, 1, 3, 2]]
    else:
        raise ValueError(f"unknown orient mode {orient!r}")
    points, tets, fields = compact(points, tets, fields)
    for k, v in fields.items():
        if not np.all(np.isfinite(v)):
            raise RuntimeError(f"{name}: field {k!r} has non-finite values")
    return TetMesh(points, tets, point_data=fields)


def check_size(name: str, size, minimum: int = 1) -> int:
    """Validate a size argument: an int >= minimum."""
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)):
        raise TypeError(f"{name}: size must be an int, got {type(size).__name__}")
    if size < minimum:
        raise ValueError(f"{name}: size must be >= {minimum}, got {size}")
    return int(size)
