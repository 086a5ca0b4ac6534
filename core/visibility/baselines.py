"""Baseline visibility orders behind the same interface as ``mpvo.mpvo_order``.

centroid_order: numpy argsort of the tet centroids' depth, farthest first (what VTK's
    vtkCellCenterDepthSort and ParaView do). Depth is the distance to the eye for a
    perspective view, the projection on the direction for an orthographic one.

mpvo_nc_order: Williams' MPVO for non-convex meshes (MPVONC), vectorised. Exactly:
    1. the graph is the tets only (shared faces and seams, no imaginary cells), so
       boundary faces carry no constraints;
    2. a level-synchronous Kahn sort of that graph (same kernel as the exact sort);
    3. Williams' heuristic: the sinks (cells with no neighbour in front of them) are
       processed in order of decreasing depth of their centroids, and a depth-first
       search from each sink emits everything behind it not emitted yet. We get the
       same grouping without a DFS: sinks are ranked by depth into at most 255
       batches (farthest first); every cell takes the smallest batch of the sinks it
       can reach (a min-propagation over the levels, front to back); the final order
       is a stable sort of the level order by batch (uint8, so numpy uses a radix
       sort). Both keys respect every edge, so the order is still a topological
       order of the tet graph; only the missing boundary relations can be wrong.
"""
from __future__ import annotations
import time
import numpy as np
from ..graph import gather_ranges
from .mpvo import SortResult, bytesum, finish_order, orient, sort_kernel, toposort
from ..camera import view_vector
from .sortgraph import SortGraph, build_sort_graph
from ..mesh.tetmesh import TetMesh


NC_BATCHES = 255


def centroid_depth(mesh: TetMesh, eye=None, direction=None) -> np.ndarray:
    kind, v = view_vector(eye, direction)
    c = mesh.centroids
    if kind == "eye":
        d = c - v
        return np.einsum("ij,ij->i", d, d)  # squared distance: same order, no sqrt
    return c @ v


def centroid_order(mesh: TetMesh, eye=None, direction=None) -> SortResult:
    """Back-to-front by centroid depth (approximate; wrong wherever cells of very
    different size or shape overlap)."""
    t0 = time.perf_counter()
    order = np.argsort(centroid_depth(mesh, eye, direction))[::-1].astype(np.int64)
    return SortResult(order, mesh.cell_ids, sort_seconds=time.perf_counter() - t0, method="centroid")


def _nc_graph(graph_or_mesh) -> tuple[SortGraph, TetMesh | None]:
    if isinstance(graph_or_mesh, SortGraph):
        return graph_or_mesh.tets_only, None
    if isinstance(graph_or_mesh, TetMesh):
        return build_sort_graph(graph_or_mesh), graph_or_mesh
    raise TypeError(f"expected a SortGraph or TetMesh, got {type(graph_or_mesh).__name__}")


def mpvo_nc_order(graph_or_mesh, eye=None, direction=None, mesh: TetMesh | None = None,
                  centroids: np.ndarray | None = None) -> SortResult:
    """MPVO-NC (see the module docstring). Needs tet centroids for the heuristic: from
    ``mesh`` (or the mesh passed as first argument) or ``centroids``."""
    graph, m_from_arg = _nc_graph(graph_or_mesh)
    mesh = mesh if mesh is not None else m_from_arg
    if centroids is None:
        if mesh is None:
            raise ValueError("mpvo_nc_order needs the mesh (or centroids) for Williams' depth heuristic")
        centroids = mesh.centroids
    kind, v = view_vector(eye, direction)
    t0 = time.perf_counter()
    s = orient(graph, eye, direction)
    levels, stall, node_groups, t = toposort(graph, s)
    seq = np.concatenate(levels) if levels else np.zeros(0, np.int32)
    k = sort_kernel(graph)
    rest = np.concatenate(levels[stall:]) if stall is not None else np.zeros(0, np.int32)
    levels = levels[:stall] if stall is not None else levels
    counts = bytesum(t.out).astype(np.int64)
    ov_count = np.diff(t.ov_out_ptr) if k.any_ov else None
    if k.any_ov:
        counts += ov_count
    sinks = np.flatnonzero(counts[:k.n] == 0)
    if kind == "eye":
        depth = np.einsum("ij,ij->i", centroids[sinks] - v, centroids[sinks] - v)
    else:
        depth = centroids[sinks] @ v
    rank = np.empty(len(sinks), dtype=np.int64)
    rank[np.argsort(-depth, kind="stable")] = np.arange(len(sinks))
    batch = np.full(k.n + 1, NC_BATCHES, dtype=np.uint8)  # the sentinel row k.n keeps 255
    batch[sinks] = (rank * NC_BATCHES) // max(len(sinks), 1)
    batch[rest] = NC_BATCHES  # cells behind a cycle stay last, in condensation order
    for lev in reversed(levels):  # front to back: successors are final before their cells
        tgt = t.targets[lev].view(np.int32)
        owner = np.repeat(lev, 4)
        if k.any_ov:
            fo = lev[k.has_ov[lev]]
            if len(fo):
                tgt = np.concatenate([tgt, t.ov_out_other[gather_ranges(t.ov_out_ptr, fo)]])
                owner = np.concatenate([owner, np.repeat(fo, ov_count[fo])])
        np.minimum.at(batch, owner, batch[tgt])
    seq = seq[np.argsort(batch[seq], kind="stable")]
    return finish_order(graph, mesh, seq, node_groups, t0, "nc", len(levels))
