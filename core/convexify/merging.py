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
from ..geometry.convexity import is_convex_exact
from .labels import LabelScheme, Piece
from ..geometry.hull import hull_gap
from ..geometry.manifold_io import from_manifold, to_manifold
from ..geometry.surfaces import concatenate_pieces, surface_volume
from .. import native
from ..geometry.tolerance import COPLANAR_COS, DUST_RATIO, TINY, VOLUME_RTOL, sliver_altitude
from ..geometry.triangles import sliver_mask, triangle_planes
from ..graph import expand_ranges


MAX_TRIES = 6  # unions tried per thin cell


def cell_thickness(verts: np.ndarray, tris: np.ndarray) -> float:
    """2 V / A: the thickness of a slab, about a third of a wedge's thick end."""
    area = triangle_planes(verts, tris)[2].sum()
    return 2.0 * surface_volume(verts, tris) / max(area, TINY)


def is_convex_within(verts: np.ndarray, tris: np.ndarray, tol: float, delta: float | None = None) -> bool:
    """No reflex edge and no vertex more than ``tol`` in front of a solid triangle's plane;
    with ``delta``, also convex by the exact test at that vertex uncertainty."""
    if reflex_edges(verts, tris, tol)[2].any():
        return False
    if len(convexity_violators(verts, tris, tol)):
        return False
    return delta is None or is_convex_exact(verts, tris, delta)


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


def merge_thin_cells(cells: list, tol: float, cut_base: int, slivers=(), should_cancel=None, delta=None):
    """Merge every cell thinner than ``tol``, and every sliver (a piece too small to cut that
    the cutting loop set aside), into an adjacent cell when their union is one closed piece,
    convex within ``tol``. A sliver no cell takes stays a cell of its own: only dust is
    dropped. Returns (cells, merged count). The loop runs over the thin cells and slivers
    only (a few percent of the cells); a merged cell that is still thin is tried again.
    With ``delta`` a union must also pass the exact convexity test (``is_convex_within``)."""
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
            if is_convex_within(v, t, tol, delta):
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



# ---- convex neighbours (Hertel-Mehlhorn) -----------------------------------------
MERGE_ROUNDS = 12        # rounds of matching; each merges at most one partner per cell
_PAIR_CHUNK = 4_000_000  # (triangle, vertex) entries of one test block


def _cut_neighbours(labels, t_cell, scheme: LabelScheme):
    """(a, b, cut id) rows, a < b, of cells with faces on opposite sides of the same cut."""
    cm = scheme.is_cut(labels)
    key = np.unique(np.stack([scheme.cut_id(labels[cm]), scheme.cut_side(labels[cm]), t_cell[cm]], axis=1),
                    axis=0).reshape(-1, 3)
    front, behind = key[key[:, 1] == 0], key[key[:, 1] == 1]
    from ..graph import pair_join

    i, j = pair_join(front[:, 0], behind[:, 0])
    a, b, cid = front[i, 2], behind[j, 2], front[i, 0]
    ok = a != b
    rows = np.stack([np.minimum(a, b), np.maximum(a, b), cid], axis=1)[ok]
    return np.unique(rows, axis=0).reshape(-1, 3)


def _union_convex(rows, verts, tris, vo, to, n, d, usable, cut_planes, tol):
    """(r,) whether every vertex of b lies within ``tol`` behind every usable triangle plane
    of a that is not in the cut plane, and the same with a and b swapped. For two convex
    cells on either side of one plane this holds exactly when their union is convex (the
    union is then the intersection of both cells' other half-spaces). native.union_convex is
    the same test compiled, stopping at the first vertex in front."""
    if native.kernel() == "native":
        res = native.union_convex(rows, verts, tris, vo, to, n, d, usable, cut_planes, tol, COPLANAR_COS)
        if res is not None:
            return res
    ok = np.ones(len(rows), dtype=bool)
    for x, y in ((0, 1), (1, 0)):
        a, b, cid = rows[:, x], rows[:, y], rows[:, 2]
        nt = to[a + 1] - to[a]
        r_t = np.repeat(np.arange(len(rows)), nt)
        t = expand_ranges(to[a], nt)
        p = cut_planes[cid[r_t]]
        in_cut = (np.abs(np.einsum("ij,ij->i", n[t], p[:, :3])) > COPLANAR_COS) & (
            np.abs(np.einsum("ikj,ij->ik", verts[tris[t]], p[:, :3]) + p[:, 3:4]).max(axis=1) <= tol)
        keep = usable[t] & ~in_cut
        r_t, t = r_t[keep], t[keep]
        nv = (vo[b + 1] - vo[b])[r_t]
        bounds = np.r_[0, np.cumsum(nv)]
        starts = np.r_[0, np.flatnonzero(np.diff(bounds[1:] // _PAIR_CHUNK)) + 1, len(t)]
        for s0, s1 in zip(starts[:-1], starts[1:]):  # chunks bound the memory
            c = nv[s0:s1]
            tt = np.repeat(t[s0:s1], c)
            vv = expand_ranges(vo[b[r_t[s0:s1]]], c)
            dist = np.einsum("ij,ij->i", n[tt], verts[vv]) + d[tt]
            bad = np.repeat(r_t[s0:s1], c)[dist > tol]
            ok[bad] = False
    return ok


def _matching(rows, score):
    """A set of rows no two of which share a cell: each cell proposes its best row (lowest
    score), mutual proposals are taken, repeated on what is left (vectorised rounds)."""
    take = np.zeros(len(rows), dtype=bool)
    free = np.ones(len(rows), dtype=bool)
    n = int(rows[:, :2].max()) + 1 if len(rows) else 0
    for _ in range(8):  # a few proposal rounds
        idx = np.flatnonzero(free)
        if not len(idx):
            break
        # best row per cell, over both columns
        cand = np.concatenate([np.stack([rows[idx, 0], idx], 1), np.stack([rows[idx, 1], idx], 1)])
        co = np.lexsort((cand[:, 1], score[cand[:, 1]], cand[:, 0]))
        cand = cand[co]
        first = np.r_[True, cand[1:, 0] != cand[:-1, 0]]
        best = np.full(n, -1, dtype=np.int64)
        best[cand[first, 0]] = cand[first, 1]
        mutual = idx[(best[rows[idx, 0]] == idx) & (best[rows[idx, 1]] == idx)]
        if not len(mutual):
            break
        take[mutual] = True
        used = np.zeros(n, dtype=bool)
        used[rows[mutual, :2].ravel()] = True
        free &= ~used[rows[:, 0]] & ~used[rows[:, 1]]
    return np.flatnonzero(take)


def merge_convex_neighbours(cells: list, tol: float, cut_base: int, cut_planes: np.ndarray, should_cancel=None,
                            delta=None):
    """Merge cells across their cut faces while the union stays convex within ``tol``
    (Hertel and Mehlhorn's idea for convex partitions: a cut that separates two pieces
    whose union is convex was not needed). In rounds: every pair of cells on the two sides
    of a cut is tested at once (``_union_convex``), a matching of the passing pairs is
    merged by an exact manifold3d union, and a union that is not one closed convex piece
    conserving volume and labels is not taken (with ``delta``: nor one failing the exact
    convexity test). Returns (cells, merged count)."""
    cells = [Piece(*c) for c in cells]
    scheme = LabelScheme(0, cut_base)  # only the cut labels are decoded here
    cut_planes = np.asarray(cut_planes, dtype=np.float64).reshape(-1, 4)
    merged = 0
    failed = np.zeros(0, dtype=np.int64)  # a * n_cells + b of unions that did not pass
    for _ in range(MERGE_ROUNDS):
        if len(cells) < 2 or not len(cut_planes):
            break
        verts, tris, labels, vo, to, t_cell = concatenate_pieces(cells)
        rows = _cut_neighbours(labels, t_cell, scheme)
        if len(failed) and len(rows):
            rows = rows[~np.isin(rows[:, 0] * len(cells) + rows[:, 1], failed)]
        if not len(rows):
            break
        n, d, _ = triangle_planes(verts, tris)
        usable = ~sliver_mask(verts, tris, sliver_altitude(tol))
        rows = rows[_union_convex(rows, verts, tris, vo, to, n, d, usable, cut_planes, tol)]
        if not len(rows):
            break
        vol = np.bincount(t_cell, weights=_signed_tet_volumes(verts, tris, vo, t_cell), minlength=len(cells))
        # small cells first: merging them removes the cells that carry least
        pick = rows[_matching(rows, np.minimum(vol[rows[:, 0]], vol[rows[:, 1]]))]
        alive = np.ones(len(cells), dtype=bool)
        changed = np.zeros(len(cells), dtype=bool)
        bad = []
        for a, b, _c in pick:  # a loop over the merges of this round
            if should_cancel is not None and should_cancel():
                from .result import ConvexifyCancelled

                raise ConvexifyCancelled("convexification cancelled")
            union = to_manifold(*cells[a]) + to_manifold(*cells[b])
            if not union.is_empty() and len(union.decompose()) == 1:
                v, t, lab = from_manifold(union, -1)
                # a flat L-shaped union shows no reflex edge and no solid violator: its
                # hull's surface does (hull_gap, as the cutting loop asks small pieces)
                if not (lab < 0).any() and abs(surface_volume(v, t) - vol[a] - vol[b]) <= VOLUME_RTOL * max(
                        vol[a] + vol[b], TINY) + tol ** 3 and is_convex_within(v, t, tol, delta) \
                        and hull_gap(v, t, tol) <= tol:
                    cells[a] = Piece(v, t, lab)
                    alive[b] = False
                    changed[a] = True
                    continue
            bad.append(a * len(cells) + b)
        done = int((~alive).sum())
        if not done:
            break
        merged += done
        # failures between unchanged cells stay failures, under the ids after removal
        fa, fb = np.divmod(np.concatenate([failed, np.asarray(bad, dtype=np.int64)]), len(cells))
        stay = alive[fa] & alive[fb] & ~changed[fa] & ~changed[fb]
        new_id = np.cumsum(alive) - 1
        cells = [c for c, a in zip(cells, alive) if a]
        failed = new_id[fa[stay]] * len(cells) + new_id[fb[stay]]
    return cells, merged


def _signed_tet_volumes(verts, tris, vo, t_cell):
    """Per triangle: its cone's volume about its cell's first vertex (sums to cell volumes)."""
    q = verts[tris] - verts[vo[:-1]][t_cell][:, None, :]
    return np.einsum("ij,ij->i", np.cross(q[:, 0], q[:, 1]), q[:, 2]) / 6.0
