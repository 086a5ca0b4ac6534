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
from .mpvo import SortResult, mpvo_order
from .sortgraph import SortGraph
from ..mesh.tetmesh import TetMesh
from .baselines import centroid_order, mpvo_nc_order


METHODS = ("convex", "nc", "centroid")


def sort_view(method: str, mesh: TetMesh, graph: SortGraph | None = None, eye=None, direction=None) -> SortResult:
    """One entry point for the three orders. ``graph`` is needed for "convex" (built
    from the convexification) and optional for "nc" (its tet part is used)."""
    if method == "convex":
        if graph is None:
            raise ValueError("method 'convex' needs the sort graph of the convexified mesh")
        return mpvo_order(graph, eye=eye, direction=direction, mesh=mesh, method="convex")
    if method == "nc":
        return mpvo_nc_order(graph if graph is not None else mesh, eye=eye, direction=direction, mesh=mesh)
    if method == "centroid":
        return centroid_order(mesh, eye=eye, direction=direction)
    raise ValueError(f"unknown sort method {method!r}; choose one of {', '.join(METHODS)}")
