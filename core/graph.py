"""Graph and CSR primitives on explicit index arrays (nodes 0..n-1, edges src -> dst), vectorised
with numpy: range expansion of CSR lists, components, equi-joins, strongly connected components and
level-synchronous topological sorting. A leaf module: every stage imports it, it imports nothing of
the project.

The SCC algorithm is the colouring method (Orzan): trim nodes that cannot be on a cycle (no live
in-edges or no live out-edges, peeled level by level), propagate the maximum node id forward to a
fixed point, and take each colour root's backward reachable set inside its colour as one component.
Loops run per level or per round, never per node. The per-view sort uses it on the nodes it could
not emit: those contain the cycles.
When core/native runs (``native.kernel() == "native"``), strongly_connected_components and
condensation_order use its linear-time Tarjan instead; this numpy code is the reference.
"""
from __future__ import annotations

import numpy as np

from . import native


def gather_ranges(ptr: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """Concatenated index ranges ptr[v]:ptr[v+1] for v in ``nodes``."""
    st = ptr[nodes]
    return expand_ranges(st, ptr[nodes + 1] - st, dtype=ptr.dtype)


def expand_ranges(starts: np.ndarray, lengths: np.ndarray, dtype=np.int64) -> np.ndarray:
    """Concatenated index ranges starts[i]:starts[i]+lengths[i] (the CSR expansion);
    ``expand_ranges(0, lengths)`` ranks each item within its group."""
    lengths = np.asarray(lengths)
    cs = np.cumsum(lengths)
    total = int(cs[-1]) if len(cs) else 0
    if total == 0:
        return np.zeros(0, dtype=dtype)
    return np.repeat(starts - (cs - lengths), lengths) + np.arange(total, dtype=dtype)


def expand_counts(cnt: np.ndarray):
    """For runs of lengths ``cnt`` (r,): (owner, rank), each (sum(cnt),): the run each element
    belongs to and its position within the run."""
    cnt = np.asarray(cnt)
    return np.repeat(np.arange(len(cnt)), cnt), expand_ranges(0, cnt)


def csr(n: int, src: np.ndarray, dst: np.ndarray):
    """(ptr (n+1,), targets) grouping edges by source."""
    order = np.argsort(src, kind="stable")
    ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(src, minlength=n), out=ptr[1:])
    return ptr, dst[order]


def unique_keep_first(x: np.ndarray, stamp: np.ndarray) -> np.ndarray:
    """Distinct values of ``x`` without sorting; ``stamp`` is scratch indexed by value."""
    ar = np.arange(len(x), dtype=stamp.dtype)
    stamp[x] = ar
    return x[stamp[x] == ar]


def kahn_levels(n: int, src: np.ndarray, dst: np.ndarray):
    """Level-synchronous Kahn sort. Returns (levels: list of node arrays, remaining
    in-degree (n,)); nodes with remaining in-degree > 0 sit on or behind a cycle."""
    ptr, tgt_of = csr(n, src, dst)
    indeg = np.bincount(dst, minlength=n).astype(np.int64)
    stamp = np.empty(n, dtype=np.int64)
    frontier = np.flatnonzero(indeg == 0)
    levels = []
    while len(frontier):
        levels.append(frontier)
        tgt = tgt_of[gather_ranges(ptr, frontier)]
        np.subtract.at(indeg, tgt, 1)
        frontier = unique_keep_first(tgt[indeg[tgt] == 0], stamp)
    return levels, indeg


def _peel(n, src, dst, alive):
    """Remove (alive -> False) nodes with no live in-edges, level by level; return them."""
    live = alive[src] & alive[dst]
    s, d = src[live], dst[live]
    levels, indeg = kahn_levels(n, s, d)
    peeled = np.concatenate(levels) if levels else np.zeros(0, np.int64)
    peeled = peeled[alive[peeled]]
    alive[peeled] = False
    return peeled


def _checked_edges(n: int, src, dst):
    src = np.asarray(src, dtype=np.int64)
    dst = np.asarray(dst, dtype=np.int64)
    if len(src) != len(dst):
        raise ValueError("src and dst differ in length")
    if len(src) and (min(src.min(), dst.min()) < 0 or max(src.max(), dst.max()) >= n):
        raise ValueError(f"edge endpoint out of range 0..{n - 1}")
    return src, dst


def _native_scc(n: int, src: np.ndarray, dst: np.ndarray):
    """Tarjan in core/native: (labels (n,) int64 in topological order of the
    condensation, level (k,) Kahn level of each component)."""
    if n >= 2**31 or len(src) >= 2**31:
        raise ValueError("graph too large for the native SCC (int32 indices)")
    ptr, adj = csr(n, src, dst)
    labels, level = native.scc(n, ptr, adj)
    return labels.astype(np.int64), level.astype(np.int64)


def strongly_connected_components(n: int, src, dst):
    """Component label (n,) of every node, labels 0..k-1; returns (labels, k)."""
    src, dst = _checked_edges(n, src, dst)
    if native.kernel() == "native":
        labels, level = _native_scc(n, src, dst)
        return labels, len(level)
    labels = np.full(n, -1, dtype=np.int64)
    alive = np.ones(n, dtype=bool)
    k = 0
    ids = np.arange(n)
    while alive.any():
        # trim: nodes without live in-edges, then without live out-edges, are singletons
        for a, b in ((src, dst), (dst, src)):
            peeled = _peel(n, a, b, alive)
            labels[peeled] = k + np.arange(len(peeled))
            k += len(peeled)
        if not alive.any():
            break
        live = alive[src] & alive[dst]
        s, d = src[live], dst[live]
        color = np.where(alive, ids, -1)
        while True:  # forward max-propagation to a fixed point (rounds = longest path)
            new = color.copy()
            np.maximum.at(new, d, color[s])
            if np.array_equal(new, color):
                break
            color = new
        roots = np.flatnonzero(alive & (color == ids))
        # backward reachability from each root inside its colour class
        same = color[s] == color[d]
        bptr, bt = csr(n, d[same], s[same])
        reached = np.zeros(n, dtype=bool)
        reached[roots] = True
        frontier = roots
        while len(frontier):
            nxt = bt[gather_ranges(bptr, frontier)]
            nxt = np.unique(nxt[~reached[nxt]])
            reached[nxt] = True
            frontier = nxt
        rlab = np.full(n, -1, dtype=np.int64)
        rlab[roots] = k + np.arange(len(roots))
        members = np.flatnonzero(reached)
        labels[members] = rlab[color[members]]
        k += len(roots)
        alive[members] = False
    # relabel compactly in order of first appearance of each label
    _, labels = np.unique(labels, return_inverse=True)
    return labels.astype(np.int64), int(labels.max()) + 1 if n else 0


def condensation_order(n: int, src, dst):
    """Topological order of the strongly connected components (back to front).

    Returns (labels (n,), comp_levels: list of arrays of component ids); the
    condensation is acyclic, so every component appears exactly once."""
    if native.kernel() == "native":
        labels, level = _native_scc(n, *_checked_edges(n, src, dst))
        by = np.argsort(level, kind="stable")  # components level by level (Kahn levels)
        return labels, (np.split(by, np.cumsum(np.bincount(level))[:-1]) if len(level) else [])
    labels, k = strongly_connected_components(n, src, dst)
    cs, cd = labels[np.asarray(src, np.int64)], labels[np.asarray(dst, np.int64)]
    between = cs != cd
    levels, indeg = kahn_levels(k, cs[between], cd[between])
    assert not indeg.any(), "condensation must be acyclic"
    return labels, levels


# ---- small graph helper ----------------------------------------------------
def connected_components(n: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Component label (smallest member index) of n nodes joined by edges a[i]-b[i].

    Min-label propagation with pointer jumping: a few vectorised sweeps, no loop per node
    (the numpy reference of native.components, a union-find).
    """
    if native.kernel() == "native" and n > 0:
        lab = native.components(n, a, b)
        if lab is not None:
            return lab
    lab = np.arange(n, dtype=np.int64)
    a = np.asarray(a, dtype=np.int64)
    b = np.asarray(b, dtype=np.int64)
    if len(a) == 0:
        return lab
    while True:
        la, lb = lab[a], lab[b]
        m = np.minimum(la, lb)
        new = lab.copy()
        np.minimum.at(new, la, m)
        np.minimum.at(new, lb, m)
        new = new[new]  # pointer jumping: follow labels to their roots
        new = new[new]
        if np.array_equal(new, lab):
            return lab
        lab = new


def pair_join(key_a: np.ndarray, key_b: np.ndarray):
    """All index pairs (i, j) with key_a[i] == key_b[j] (a vectorised equi-join)."""
    ob = np.argsort(key_b, kind="stable")
    kb = key_b[ob]
    lo = np.searchsorted(kb, key_a, side="left")
    hi = np.searchsorted(kb, key_a, side="right")
    i, within = expand_counts(hi - lo)
    return i, ob[lo[i] + within]
