"""The one public entry point for a per-view visibility order: ``sort_view(method, ...)``.

"convex" is the exact order (MPVO over tets and imaginary cells, ``mpvo.mpvo_order``), "nc" is
Williams' MPVO-NC and "centroid" the centroid-depth sort (both in ``baselines``), all returning a
``mpvo.SortResult``.
"""
from __future__ import annotations
from ..mesh.tetmesh import TetMesh
from .baselines import centroid_order, mpvo_nc_order
from .mpvo import SortResult, mpvo_order
from .sortgraph import SortGraph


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
