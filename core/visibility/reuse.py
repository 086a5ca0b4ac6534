"""Re-sort only when the order can have changed.

MPVO's order for a view is a function of the orientation sign of every interface plane
(``mpvo.orient``): same signs, same oriented graph, same Kahn order and the same cyclic
groups. The exception is the ordering inside cyclic groups (tet_pairs.py, or the ray
windows of group_resolve.py), which depends on the eye's exact position; a result that had
such groups (``SortResult.resolved_groups > 0``) is never reused.

The check costs at most one (e, 4) @ (4,) product and a packbits per view, against a full
sort, and nothing for a move shorter than the sorted view's distance to its nearest plane.
Signs are taken with numpy's ``orient`` even where the compiled kernel sorted: they can
only disagree for an eye within rounding of a plane, where the face is seen edge-on and
either side is a valid order.
"""
from __future__ import annotations

from typing import Any, Callable

import numpy as np

from ..camera import view_vector
from .mpvo import orient
from .sortgraph import SortGraph


def _packed(s: np.ndarray) -> bytes:
    return np.packbits(s > 0).tobytes() + np.packbits(s < 0).tobytes()


def view_signs(graph: SortGraph, eye=None, direction=None) -> bytes:
    """The packed orientation signs (+, -, 0) of every interface for one view."""
    return _packed(orient(graph, eye, direction))


def reusable(result) -> bool:
    """A result whose order depends on the interface signs only."""
    return getattr(result, "resolved_groups", 0) == 0


class ReusedSort:
    """``sort(view)`` (view: {"eye": ...} or {"direction": ...}) that returns the last
    result, without sorting, when the view has the signs of the view it was sorted for.

    A shortcut first: an interface's value changes by at most |normal| times the move of
    the eye (or of the unit direction), so a view closer to the sorted one than its
    smallest |value| over |normal| changes no sign, known without the (e, 4) product.
    Not thread-safe: call it from one thread at a time (BackgroundSorter does)."""

    def __init__(self, graph: SortGraph, sort: Callable[[dict], Any]):
        self.graph = graph
        self._sort = sort
        self._nmax = float(np.linalg.norm(graph.plane[:, :3], axis=1).max()) if graph.n_interfaces else 0.0
        self._signs: bytes | None = None  # of the view ``_result`` was sorted for
        self._view = None                 # (kind, vector) of that view
        self._margin = 0.0                # how far it can move with no sign change
        self._result = None
        self.sorted = 0  # counts, for the bench and tests
        self.reused = 0

    def __call__(self, view: dict):
        kind, v = view_vector(view.get("eye"), view.get("direction"))
        if self._signs is not None and kind == self._view[0]:
            if self._nmax * float(np.linalg.norm(v - self._view[1])) < self._margin:
                self.reused += 1
                return self._result
        s = orient(self.graph, view.get("eye"), view.get("direction"))
        signs = _packed(s)
        if self._signs is not None and signs == self._signs:
            self.reused += 1
            return self._result
        res = self._sort(view)
        self.sorted += 1
        self._signs, self._result = (signs, res) if reusable(res) else (None, None)
        # 1e-9 of slack: s itself is rounded; any exact zero leaves no margin
        self._view, self._margin = (kind, v), float(np.abs(s, out=s).min(initial=np.inf)) * (1 - 1e-9)
        return res
