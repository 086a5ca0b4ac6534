"""Merging thin imaginary cells and slivers into a neighbour (a refinement beyond the paper).

Real meshes carry float32 coordinates: the triangles of one flat CAD face are coplanar only to
about 1e-8. A cut through one of them passes a hair above or below its neighbours and leaves
wedge cells a few ulps thick between the cut and the boundary. They are exact, but useless:
hundreds of cells that carry no volume, whose faces have planes set by rounding noise, and that
put a second layer of cells within 1e-9 of the boundary. A cell thinner than the convexity
tolerance can be merged into the neighbour across its cut: the union is convex within that
same tolerance (the wedge is the only dent), its volume and its faces on the boundary are
exactly those of the two cells, and one cell less is to be sorted.
"""
from __future__ import annotations

import numpy as np

from .cut_selection import convexity_violators, reflex_edges
from .labels import LabelScheme, Piece
from ..geometry.manifold_io import from_manifold, to_manifold
from ..geometry.surfaces import concatenate_pieces, surface_volume
from ..geometry.tolerance import DUST_RATIO, TINY, VOLUME_RTOL
from ..geometry.triangles import triangle_planes


MAX_TRIES = 6  # unions tried per thin cell


def cell_thickness(verts: np.ndarray, tris: np.ndarray) -> float:
    """2 V / A: the thickness of a slab, about a third of a wedge's thick end."""
    area = triangle_planes(verts, tris)[2].sum()
    return 2.0 * surface_volume(verts, tris) / max(area, TINY)


def is_convex_within(verts: np.ndarray, tris: np.ndarray, tol: float) -> bool:
    """No reflex edge and no vertex more than ``tol`` in front of a solid triangle's plane."""
    if reflex_edges(verts, tris, tol)[2].any():
        return False
    return len(convexity_violators(verts, tris, tol)) == 0


def _cell_measures(cells, cut_base):
    """Thickness, volume, box and cut ids of every cell, over all cells' arrays at once;
    cut ids each cell has faces on (the cell across a cut face shares the id)."""
    verts, tris, labels, vo, _, t_cell = concatenate_pieces(cells)
    # volumes about each cell's first vertex (no cancellation far from the origin)
    q = verts[tris] - verts[vo[:-1]][t_cell][:, None, :]
    vol = np.bincount(t_cell, weights=np.einsum("ij,ij->i", np.cross(q[:, 0], q[:, 1]), q[:, 2]) / 6.0,
                      minlength=len(cells))
    area = np.bincount(t_cell, weights=triangle_planes(verts, tris)[2], minlength=len(cells))
    lo, hi = np.minimum.reduceat(verts, vo[:-1], axis=0), np.maximum.reduceat(verts, vo[:-1], axis=0)
    scheme = LabelScheme(0, cut_base)  # only the cut labels are decoded here
    cm = scheme.is_cut(labels)
    pairs = np.unique(np.stack([t_cell[cm], scheme.cut_id(labels[cm])], axis=1), axis=0).reshape(-1, 2)
    split = np.searchsorted(pairs[:, 0], np.arange(len(cells) + 1))
    cut_ids = [pairs[split[c]:split[c + 1], 1] for c in range(len(cells))]  # views into one array
    return 2.0 * vol / np.maximum(area, TINY), vol, lo, hi, cut_ids, pairs


def merge_thin_cells(cells: list, tol: float, cut_base: int, slivers=(), should_cancel=None):
    """Merge every cell thinner than ``tol``, and every sliver (a piece too small to cut that
    the cutting loop set aside), into an adjacent cell when their union is one closed piece,
    convex within ``tol``. A sliver no cell takes stays a cell of its own: only dust is
    dropped. Returns (cells, merged count). The loop runs over the thin cells and slivers
    only (a few percent of the cells); a merged cell that is still thin is tried again."""
    # dust: shells a millionth of the tolerance thick are rounding debris of a split, with
    # neither volume nor a face anything could sort against (dropping more than that loses
    # boundary coverage: measured on fea_bracket_kiefer)
    slivers = [Piece(*s) for s in slivers if cell_thickness(s[0], s[1]) >= DUST_RATIO * tol]
    n_cells = len(cells)
    cells = [Piece(*c) for c in cells] + slivers
    if len(cells) < 2:
        return cells, 0
    thick, vol, lo, hi, cut_ids, pairs = _cell_measures(cells, cut_base)
    # cells by cut id (plus what merges add): a thin cell's candidates without a scan of all
    by_cut = pairs[np.argsort(pairs[:, 1], kind="stable")]
    added: dict = {}
    alive = np.ones(len(cells), dtype=bool)
    todo = (thick < tol) | (np.arange(len(cells)) >= n_cells)
    queue = list(np.flatnonzero(todo)[np.argsort(thick[todo], kind="stable")])
    merged = 0
    while queue:  # loop over thin cells
        if should_cancel is not None and should_cancel():
            from .result import ConvexifyCancelled

            raise ConvexifyCancelled("convexification cancelled")
        w = int(queue.pop(0))
        if not alive[w]:
            continue
        # cells sharing a cut with it, the biggest first: a thin cell's partner across its
        # cut face is usually the large cell it was cut from. A sliver may have lost its cut
        # faces to rounding: it tries its biggest neighbours instead.
        ids = cut_ids[w]
        a0, a1 = np.searchsorted(by_cut[:, 1], ids), np.searchsorted(by_cut[:, 1], ids, side="right")
        share = np.unique(np.concatenate([by_cut[x0:x1, 0] for x0, x1 in zip(a0, a1)]  # few ids per cell
                                         + [np.asarray(added.get(int(i), []), dtype=np.int64) for i in ids]
                                         + [np.zeros(0, np.int64)]))
        pick = share[alive[share] & (share != w)
                     & np.all(np.minimum(hi[share], hi[w]) - np.maximum(lo[share], lo[w]) >= -tol, axis=1)]
        if not len(pick) and w >= n_cells:
            pick = np.flatnonzero(alive & np.all(np.minimum(hi, hi[w]) - np.maximum(lo, lo[w]) >= -tol, axis=1))
            pick = pick[pick != w]
        if not len(pick):
            continue
        vw, tw, lw = cells[w]
        mw = to_manifold(vw, tw, lw)
        best = None
        for x in pick[np.argsort(-vol[pick], kind="stable")][:MAX_TRIES]:
            vx, tx, lx = cells[x]
            union = mw + to_manifold(vx, tx, lx)
            if union.is_empty() or len(union.decompose()) != 1:
                continue  # touching along an edge or not at all
            v, t, lab = from_manifold(union, -1)
            if (lab < 0).any() or abs(surface_volume(v, t) - vol[w] - vol[x]) > VOLUME_RTOL * max(vol[x], TINY) + tol ** 3:
                continue  # the union made new faces or lost volume: not a clean merge
            if is_convex_within(v, t, tol):
                best = (int(x), Piece(v, t, lab))
                break
        if best is None:
            continue
        x, cell = best
        cells[x] = cell
        for i in np.setdiff1d(cut_ids[w], cut_ids[x]):  # the few cut ids x gains
            added.setdefault(int(i), []).append(x)
        cut_ids[x] = np.union1d(cut_ids[x], cut_ids[w])
        alive[w] = False
        merged += 1
        vol[x] = surface_volume(cell.verts, cell.tris)
        lo[x], hi[x] = cell.verts.min(axis=0), cell.verts.max(axis=0)
        thick[x] = cell_thickness(cell.verts, cell.tris)
        if thick[x] < tol:
            queue.append(x)
    return [c for c, a in zip(cells, alive) if a], merged


