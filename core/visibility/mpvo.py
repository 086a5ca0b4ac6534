"""Per-view MPVO on the sorting graph: exact back-to-front order of the tets.

Per view: one dot product per interface orients it (behind -> in front), then a
level-synchronous Kahn sort emits every cell whose cells behind are all emitted.
Imaginary cells are sorted with the tets and dropped from the result.

Hot-path layout (``SortKernel``, built once per graph): a tet has at most four shared
faces, so those live in dense (N+1, 4) tables whose rows are fetched as one 16-byte
item; everything else (contacts with imaginary cells, cut faces, seams) is in a small
CSR "overflow" table. Node N is a sentinel that absorbs empty slots.

If the sort stalls, the cells left contain cycles for this view. A backward trim (cells
that reach no cycle) leaves a small core whose strongly connected components are found
with cycles.py; each cyclic component is contracted into one representative (in-degree
= its external in-edges), and the same Kahn loop goes on over the condensation. A
component's cells are emitted contiguously, as a group that renderers draw exactly per
pixel (depth sort of the group's fragments); cells outside groups keep MPVO order.
"""
from __future__ import annotations
import time
from dataclasses import dataclass, field
import numpy as np
from .. import native
from ..graph import gather_ranges, strongly_connected_components
from .sortgraph import TET_TET, SortGraph, native_kernel
from ..camera import view_vector


_ROW4 = np.dtype((np.void, 16))  # four int32 as one item: 1-D gathers are much faster than 2-D


@dataclass
class SortResult:
    """order: internal tet indices, back to front; tet_ids: mesh.cell_ids[order] (made on
    first use from cell_ids, the mesh's; None: the internal indices); groups: tet index
    arrays of this view's cyclic components; group_spans (g, 2): [start, end) of each group
    inside ``order`` (its tets are contiguous there)."""

    order: np.ndarray
    cell_ids: np.ndarray | None = None
    groups: list = field(default_factory=list)
    group_spans: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.int64))
    sort_seconds: float = 0.0
    method: str = "convex"
    levels: int = 0
    n_imaginary: int = 0
    kernel: str = "numpy"  # which path sorted: "native" (core/native) or "numpy"
    # cyclic groups of two or more tets reordered by tet_pairs.order_groups: their order
    # depends on the eye's exact position, not only on the interface signs (reuse.py needs 0)
    resolved_groups: int = 0

    @property
    def tet_ids(self) -> np.ndarray:
        """mesh.cell_ids[order]: the tets' ids in the source file, back to front."""
        ids = self.__dict__.get("_tet_ids")
        if ids is None:
            ids = self.order.copy() if self.cell_ids is None else self.cell_ids[self.order]
            self.__dict__["_tet_ids"] = ids
        return ids


class SortKernel:
    """Per-graph arrays laid out for the per-view sort."""

    def __init__(self, graph: SortGraph):
        ptr, iface, other, is_src = graph.csr
        n = graph.n_nodes
        self.n, self.m, self.e = n, graph.n_tets, graph.n_interfaces
        owner = np.repeat(np.arange(n, dtype=np.int32), np.diff(ptr))
        sgn = np.where(is_src, 1, -1).astype(np.int8)
        # dense part: the first four half-edges of every node (tet-tet faces first), so a
        # tet with at most one partner per boundary face never needs the overflow table
        pri = np.where(graph.kind[iface] == TET_TET, 0, 1)
        by = np.lexsort((pri, owner))
        owner_s = owner[by]
        rank = np.empty(len(iface), dtype=np.int64)
        rank[by] = np.arange(len(iface)) - ptr[:-1][owner_s]
        dense = rank < 4
        self.nbr = np.full((n + 1, 4), n, dtype=np.int32)
        self.slot_if = np.full((n + 1, 4), self.e, dtype=np.int32)
        self.slot_sgn = np.zeros((n + 1, 4), dtype=np.int8)
        self.nbr[owner[dense], rank[dense]] = other[dense]
        self.slot_if[owner[dense], rank[dense]] = iface[dense]
        self.slot_sgn[owner[dense], rank[dense]] = sgn[dense]
        # a slot is "out" (its cell is behind the neighbour) when the interface's sign
        # equals slot_out, "in" when it equals slot_in; empty slots (2) match neither
        self.slot_out = np.where(self.slot_sgn == 0, 2, self.slot_sgn).astype(np.int8)
        self.slot_in = np.where(self.slot_sgn == 0, 2, -self.slot_sgn).astype(np.int8)
        # overflow part: everything else, grouped by owner
        ov = ~dense
        self.ov_owner = owner[ov]
        self.ov_if = iface[ov]
        self.ov_other = other[ov]
        self.ov_sgn = sgn[ov]
        self.ov_ptr = np.zeros(n + 2, dtype=np.int32)
        np.cumsum(np.bincount(self.ov_owner, minlength=n + 1), out=self.ov_ptr[1:])
        self.has_ov = np.zeros(n + 1, dtype=bool)
        self.has_ov[self.ov_owner] = True
        self.any_ov = bool(ov.any())
        # the same overflow half-edges padded to one row per owner, when that stays small:
        # a level then fetches its imaginary cells' neighbours with one 2-D gather
        # instead of a CSR range expansion (about ten numpy calls per level)
        self.pad = None
        if self.any_ov:
            owners = np.flatnonzero(self.has_ov)
            deg = np.diff(self.ov_ptr)[owners]
            width = int(deg.max())
            if len(owners) * width <= 4 * len(self.ov_if) + 4096:
                self.ov_row = np.full(n + 1, -1, dtype=np.int64)
                self.ov_row[owners] = np.arange(len(owners))
                col = np.arange(len(self.ov_if)) - self.ov_ptr[self.ov_owner]
                rows = self.ov_row[self.ov_owner]
                self.pad_nbr = np.full((len(owners), width), n, dtype=np.int32)
                self.pad_if = np.full((len(owners), width), self.e, dtype=np.int32)
                self.pad_out = np.full((len(owners), width), 2, dtype=np.int8)
                self.pad_nbr[rows, col] = self.ov_other
                self.pad_if[rows, col] = self.ov_if
                self.pad_out[rows, col] = self.ov_sgn
                self.pad = True


def sort_kernel(graph: SortGraph) -> SortKernel:
    k = graph.__dict__.get("_sort_kernel")
    if k is None:
        k = SortKernel(graph)
        graph.__dict__["_sort_kernel"] = k  # cache on the (frozen) graph
    return k


def orient(graph: SortGraph, eye=None, direction=None) -> np.ndarray:
    """(e,) signed value per interface: > 0 when src is behind dst (the viewer is on
    the dst side of the plane), < 0 when dst is behind src, 0 for no constraint."""
    kind, v = view_vector(eye, direction)
    # one contiguous (e, 4) @ (4,) product: slicing plane[:, :3] would copy the array
    h = np.r_[v, 1.0] if kind == "eye" else np.r_[-v, 0.0]  # viewer at infinity opposite to the direction
    return graph.plane @ h


def _sign8(s: np.ndarray) -> np.ndarray:
    """int8 sign of s with a trailing 0 (the sentinel interface)."""
    o = np.zeros(len(s) + 1, dtype=np.int8)
    o[:-1] = s > 0
    o[:-1] -= s < 0
    return o


class _ViewTables:
    """Per-view arrays of the sort: orientation of every slot and overflow half-edge."""

    def __init__(self, k: SortKernel, s: np.ndarray):
        n = k.n
        o = _sign8(s)
        g = o[k.slot_if]  # orientation of every slot's interface, seen from its src
        self.out = g == k.slot_out
        self.inc = g == k.slot_in
        self.indeg = np.empty(n + 1, dtype=np.int32)
        self.indeg[:] = bytesum(self.inc)
        # each row holds the cells in front of the row's cell, the sentinel n elsewhere
        self.targets = np.where(self.out, k.nbr, np.int32(n)).view(_ROW4).ravel()
        self.ov_out_other = self.ov_out_ptr = self.ov_s = self.pad_targets = None
        if k.any_ov:
            self.ov_s = o[k.ov_if] * k.ov_sgn
            np.add.at(self.indeg, k.ov_owner[self.ov_s < 0], np.int32(1))
            self.ov_out_other, self.ov_out_ptr = _sub_csr(k, self.ov_s > 0)
            if k.pad:
                self.pad_targets = np.where(o[k.pad_if] == k.pad_out, k.pad_nbr, np.int32(n))
        self.indeg[n] = 1 << 30  # the sentinel never becomes ready


def bytesum(flags: np.ndarray) -> np.ndarray:
    """Row sums of an (r, 4) bool array by one multiply (the top byte collects them)."""
    return (flags.view(np.uint32).ravel() * np.uint32(0x01010101)) >> np.uint32(24)


def _sub_csr(k: SortKernel, keep: np.ndarray):
    """The overflow half-edges where ``keep``, still grouped by owner: (other, ptr)."""
    c = np.zeros(len(keep) + 1, dtype=np.int32)
    np.cumsum(keep, out=c[1:])
    return k.ov_other[keep], c[k.ov_ptr]


def _decrement(indeg, tgt):
    """Subtract each target's multiplicity from its in-degree; return the targets that
    reach zero. Sorting dedupes and counts at once (faster than np.subtract.at plus a
    dedupe) and keeps the next frontier sorted, which helps the next gathers.
    ``tgt`` must be a temporary: it is sorted in place. Method calls, not np.*
    wrappers: this runs once per level."""
    tgt.sort()
    first = np.empty(len(tgt) + 1, dtype=np.bool_)
    first[0] = first[-1] = True
    np.not_equal(tgt[1:], tgt[:-1], out=first[1:-1])
    at = first.nonzero()[0]
    u = tgt[at[:-1]]
    left = indeg[u] - (at[1:] - at[:-1])
    indeg[u] = left
    return u.compress(left == 0)


def _levels(k: SortKernel, t: _ViewTables, frontier, levels, rep=None, group_of=None, members=None):
    """Kahn by levels from ``frontier``, appending each level to ``levels``. With
    ``rep`` (cyclic components contracted): targets map to their component's
    representative, and a representative expands to all its members when emitted."""
    targets, indeg, any_ov, has_ov, pad_targets = t.targets, t.indeg, k.any_ov, k.has_ov, t.pad_targets
    ov_row = k.ov_row if pad_targets is not None else None
    i32 = np.int32
    while len(frontier):
        if rep is not None:
            g = group_of[frontier]
            if (g >= 0).any():  # emit each group's members contiguously
                frontier = np.concatenate([frontier[g < 0]] + [members[j] for j in g[g >= 0]])
        levels.append(frontier)
        tgt = targets[frontier].view(i32)
        if any_ov:
            fo = frontier.compress(has_ov[frontier])
            if len(fo):
                more = (pad_targets[ov_row[fo]].ravel() if pad_targets is not None
                        else t.ov_out_other[gather_ranges(t.ov_out_ptr, fo)])
                tgt = np.concatenate([tgt, more])
        if rep is not None:
            tgt = rep[tgt]
        frontier = _decrement(indeg, tgt)


def _contract_cycles(k: SortKernel, t: _ViewTables):
    """After a stall: find the cycles among the cells left and contract each cyclic
    component into its first member, fixing in-degrees so that Kahn can go on.
    Returns (rep, group_of, members, frontier)."""
    n = k.n
    indeg = t.indeg
    rest = np.flatnonzero(indeg[:n] > 0).astype(np.int32)
    in_rest = np.zeros(n + 1, dtype=bool)
    in_rest[rest] = True
    # backward trim: cells that reach no cycle are plain cells of the condensation
    outdeg = bytesum(t.out).astype(np.int32)
    preds = np.where(t.inc, k.nbr, np.int32(n)).view(_ROW4).ravel()
    ov_in_other = ov_in_ptr = None
    if k.any_ov:
        outdeg[:n + 1] += np.diff(t.ov_out_ptr)
        ov_in_other, ov_in_ptr = _sub_csr(k, t.ov_s < 0)
    outdeg[~in_rest] = 1 << 30
    frontier = rest[outdeg[rest] == 0]
    peeled = np.zeros(n + 1, dtype=bool)
    while len(frontier):
        peeled[frontier] = True
        p = preds[frontier].view(np.int32)
        if k.any_ov:
            fo = frontier[k.has_ov[frontier]]
            if len(fo):
                p = np.concatenate([p, ov_in_other[gather_ranges(ov_in_ptr, fo)]])
        frontier = _decrement(outdeg, p[in_rest[p]])
    core = rest[~peeled[rest]]
    # strongly connected components of the core (small: the cycles and what joins them)
    loc = np.full(n + 1, -1, dtype=np.int64)
    loc[core] = np.arange(len(core))
    o = t.out[core]
    src = np.repeat(np.arange(len(core)), bytesum(o).astype(np.int64))
    dst = loc[k.nbr[core][o]]
    if k.any_ov:
        src = np.concatenate([src, np.repeat(np.arange(len(core)), np.diff(t.ov_out_ptr)[core])])
        dst = np.concatenate([dst, loc[t.ov_out_other[gather_ranges(t.ov_out_ptr, core)]]])
    keep = dst >= 0
    src, dst = src[keep], dst[keep]
    labels, n_comp = strongly_connected_components(len(core), src, dst)
    size = np.bincount(labels, minlength=n_comp)
    cyc = np.flatnonzero(size > 1)
    by = np.argsort(labels, kind="stable")
    start = np.cumsum(size) - size
    members = [core[by[start[c]:start[c] + size[c]]].astype(np.int32) for c in cyc]
    rep = np.arange(n + 1, dtype=np.int32)
    group_of = np.full(n + 1, -1, dtype=np.int64)
    internal = np.bincount(dst[labels[src] == labels[dst]], minlength=len(core)).astype(np.int32)
    for j, mem in enumerate(members):  # a loop over cyclic components, not cells
        r = mem[0]
        ext = indeg[mem] - internal[loc[mem]]
        rep[mem] = r
        indeg[mem] = 1 << 30
        indeg[r] = ext.sum()
        group_of[r] = j
    frontier = rest[indeg[rest] == 0]
    return rep, group_of, members, frontier


def toposort(graph: SortGraph, s: np.ndarray):
    """Kahn levels of all nodes for orientation ``s``, cycles contracted if it stalls.
    Returns (levels, levels before the stall (or None), node groups, view tables)."""
    k = sort_kernel(graph)
    t = _ViewTables(k, s)
    levels = []
    _levels(k, t, np.flatnonzero(t.indeg == 0).astype(np.int32), levels)
    done = sum(len(x) for x in levels)
    if done == k.n:
        return levels, None, [], t
    stall = len(levels)
    rep, group_of, members, frontier = _contract_cycles(k, t)
    _levels(k, t, frontier, levels, rep, group_of, members)
    assert sum(len(x) for x in levels) == k.n, "the condensation of the cycles must sort completely"
    return levels, stall, members, t


def finish_order(graph: SortGraph, mesh, seq: np.ndarray, node_groups, t0: float, method: str, levels: int,
                 order: np.ndarray | None = None) -> SortResult:
    """The SortResult of node order ``seq``; ``order`` (optional): its tets, when known."""
    m = graph.n_tets
    if order is None:
        order = seq[seq < m].astype(np.int64)
    groups, spans = [], []
    if node_groups:
        pos = np.empty(m, dtype=np.int64)
        pos[order] = np.arange(len(order))
        for g in node_groups:
            tets = g[g < m].astype(np.int64)
            if len(tets) < 2:  # one tet alone (with imaginary cells) is drawn exactly anyway
                continue
            p = pos[tets]
            lo, hi = int(p.min()), int(p.max()) + 1
            assert hi - lo == len(tets), "a cyclic group must be contiguous in the order"
            groups.append(order[lo:hi].copy())
            spans.append((lo, hi))
        by = sorted(range(len(spans)), key=spans.__getitem__)  # spans ascending, as renderers walk them
        groups, spans = [groups[i] for i in by], [spans[i] for i in by]
    seconds = time.perf_counter() - t0
    return SortResult(order, None if mesh is None else mesh.cell_ids, groups, np.array(spans, dtype=np.int64).reshape(-1, 2), seconds,
                      method, levels, graph.n_imaginary)


def mpvo_order(graph: SortGraph, eye=None, direction=None, mesh=None, method: str = "convex",
               resolve: bool | str = True) -> SortResult:
    """Exact back-to-front order of the tets of ``graph`` for a perspective ``eye`` or an
    orthographic ``direction`` (from the viewer into the scene). ``mesh`` (optional)
    supplies cell ids; without it tet_ids equal the internal indices. ``resolve``: order
    the tets of the cyclic groups by their exact pairwise relation (tet_pairs.py), so that
    only tets that really cycle stay groups; "windows" first eliminates the imaginary
    cells by ray windows (group_resolve.py, the earlier method); False leaves every
    strongly connected group as MPVO meets it."""
    t0 = time.perf_counter()
    if native.kernel() == "native":
        return _native_order(graph, eye, direction, mesh, method, t0, resolve)
    s = orient(graph, eye, direction)
    levels, _, node_groups, _ = toposort(graph, s)
    seq = np.concatenate(levels) if levels else np.zeros(0, np.int32)
    return _resolved(graph, s, seq, node_groups, eye, direction, resolve, mesh, t0, method, len(levels))


def _resolved(graph, s, seq, node_groups, eye, direction, resolve, mesh, t0, method, n_levels, kernel="numpy",
              order=None, spans=None):
    """The finished order, with the tets of every cyclic group ordered by their exact
    relation (tet_pairs.py; "windows": after the ray windows of group_resolve.py), unless
    ``resolve`` is False. s (e,): the interface signs the sort used (numpy's orientation, or
    the native kernel's)."""
    resolved = 0
    if resolve and node_groups:
        from .tet_pairs import order_groups

        # every group of two or more tets is reordered by the exact eye position, not by the
        # signs alone (counting one that stays as it was only costs a re-sort)
        resolved = sum(1 for g in node_groups if np.count_nonzero(g < graph.n_tets) >= 2)  # per group
        if resolve == "windows":  # ray windows through the imaginary cells first
            from .group_resolve import resolve_groups

            seq, node_groups = resolve_groups(graph, s, seq, node_groups, eye=eye, direction=direction)
            spans = None
        seq, node_groups = order_groups(graph, s, seq, node_groups, eye, direction, spans=spans)
    res = finish_order(graph, mesh, seq, node_groups, t0, method, n_levels, order=order)
    res.kernel = kernel
    res.resolved_groups = resolved
    return res


def _native_order(graph: SortGraph, eye, direction, mesh, method: str, t0: float, resolve) -> SortResult:
    """The same sort in one compiled call: orientation, in-degrees, a FIFO Kahn queue
    (a concatenation of the levels), and Tarjan's SCC on the cells left at a stall,
    its components emitted in topological order, each cyclic one contiguously."""
    kind, v = view_vector(eye, direction)
    h = np.empty(4)  # (not np.r_: per view every microsecond of Python shows on 10k-tet meshes)
    h[:3], h[3] = (v, 1.0) if kind == "eye" else (-v, 0.0)
    seq, spans, n_levels, _, sgn, order = native_kernel(graph).sort(h)
    if len(spans) and resolve is True:  # the compiled order_groups reads the spans: no group arrays made here
        from .tet_pairs import order_spans

        # the compiled call also gives the tets' order and counts the groups of two or more
        # tets (the ones reordered): no numpy pass over seq here
        seq, node_groups, order, resolved = order_spans(graph, sgn, seq, spans, eye, direction, with_order=True)
        res = finish_order(graph, mesh, seq, node_groups, t0, method, n_levels, order=order)
        res.kernel, res.resolved_groups = "native", resolved
        return res
    return _resolved(graph, sgn, seq, [seq[a:b] for a, b in spans], eye, direction, resolve, mesh, t0, method,
                     n_levels, kernel="native", order=None if len(spans) else order, spans=spans)


def oriented_edges(graph: SortGraph, eye=None, direction=None):
    """(behind, front) node pairs of every constrained interface for this view."""
    s = orient(graph, eye, direction)
    keep = s != 0
    fwd = s[keep] > 0
    a, b = graph.src[keep], graph.dst[keep]
    return np.where(fwd, a, b), np.where(fwd, b, a)
