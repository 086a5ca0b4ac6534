"""Split linear hexahedra, wedges and pyramids into tets without cracks.

Every quad face is cut along the diagonal through its smallest global vertex id; two
cells sharing a quad therefore cut it the same way. Each cell is then coned from its
smallest-id vertex to every face triangle not touching that vertex, which tiles a
convex cell (faces through the apex contribute nothing, and a quad through the apex is
always cut through it, so both of its halves touch the apex).
"""
from __future__ import annotations

import numpy as np

# Faces in VTK / meshio local vertex order; quads listed as 4, triangles as 3 (+ -1).
CELL_FACES = {
    "hexahedron": np.array(
        [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]]
    ),
    "wedge": np.array([[0, 1, 2, -1], [3, 5, 4, -1], [0, 3, 4, 1], [1, 4, 5, 2], [2, 5, 3, 0]]),
    "pyramid": np.array([[0, 3, 2, 1], [0, 1, 4, -1], [1, 2, 4, -1], [2, 3, 4, -1], [3, 0, 4, -1]]),
}
CORNERS = {"tetra": 4, "hexahedron": 8, "wedge": 6, "pyramid": 5}


def split_cells(cell_type: str, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return (tets (t, 4), source cell index (t,)) for an array of linear cells.

    Orientation of the produced tets is arbitrary; the caller orients them.
    """
    cells = np.asarray(cells, dtype=np.int64)
    n = len(cells)
    if cell_type == "tetra":
        return cells[:, :4].copy(), np.arange(n, dtype=np.int64)
    faces = CELL_FACES[cell_type]
    apex = cells[np.arange(n), np.argmin(cells, axis=1)]  # (n,)
    tris = []
    for f in faces:  # at most 6 faces per cell type: a loop over the table, not the cells
        if f[3] < 0:
            tris.append(cells[:, f[:3]])
            continue
        q = cells[:, f]  # (n, 4)
        k = np.argmin(q, axis=1)
        through_ac = (k % 2) == 0  # diagonal a-c when the smallest id is a or c
        t1 = np.where(through_ac[:, None], q[:, [0, 1, 2]], q[:, [0, 1, 3]])
        t2 = np.where(through_ac[:, None], q[:, [0, 2, 3]], q[:, [1, 2, 3]])
        tris += [t1, t2]
    tri = np.stack(tris, axis=1)  # (n, T, 3)
    keep = ~np.any(tri == apex[:, None, None], axis=2)  # (n, T)
    src = np.broadcast_to(np.arange(n)[:, None], keep.shape)[keep]
    tets = np.concatenate([apex[:, None, None].repeat(tri.shape[1], 1), tri], axis=2)[keep]
    return tets, src
