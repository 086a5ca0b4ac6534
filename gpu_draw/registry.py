"""Volumes the viewport draw handler shows, keyed by Blender object name.

The operators fill a ``VolumeSource`` per tetrahedral object and call ``set_source``; the
draw handler (handler.py) asks each enabled source for a sort whenever the eye, seen from
the object, or the source's ``version`` changed, and draws it with a per-object
``VolumeRenderer`` that keeps its GPU data between frames.
"""
from __future__ import annotations

from dataclasses import dataclass, field as dc_field
from typing import Any, Callable

import numpy as np


@dataclass(eq=False)
class VolumeSource:
    """What the viewport needs to draw one object's volume.

    mesh:    TetMesh in object (local) coordinates
    field:   name of the point field to show (None: the mesh's only field)
    table:   () -> PreintegrationTable, cached by the caller (a new object means new textures)
    sort:    (eye) -> SortResult with ``order`` (cells back to front; indices >= mesh.n_tets
             are imaginary cells, never drawn) and ``group_spans`` ((g, 2) [start, end)
             positions of cyclic groups in ``order``). ``eye`` is a homogeneous (4,) vector in
             object space: (x, y, z, 1) the eye point of a perspective view, (dx, dy, dz, 0)
             the viewing direction of an orthographic one.
    light:   core.optics.lighting.Light (direction None: headlight)
    enabled: drawn only while True; a draw error sets it to False
    version: bump it whenever the geometry or the sort changes (forces a re-sort); a new
             mesh object or field only re-uploads the data
    real_mask: optional (m,) bool, False for imaginary tets
    max_tets_navigating: while the view moves, draw at most this many tets (an evenly
             strided subset of the sorted order); the full mesh is drawn once the view
             rests. 0 draws everything always.
    """

    mesh: Any
    table: Callable[[], Any]
    sort: Callable[[np.ndarray], Any]
    field: str | None = None
    light: Any = None  # core.optics.lighting.Light; None: unlit
    enabled: bool = True
    version: int = 0
    real_mask: np.ndarray | None = None
    max_tets_navigating: int = 0
    interpolate_cells: bool = False  # a cell field: interpolated to the points, not constant per tet
    error: str = ""  # set by the handler when drawing failed
    last_peel: dict = dc_field(default_factory=dict)  # the last frame's renderer.last_peel


@dataclass(eq=False)
class _Entry:
    source: VolumeSource
    renderer: Any = None
    data_key: tuple | None = None
    table_obj: Any = None
    sort_key: tuple | None = None
    sorted: Any = None


_ENTRIES: dict[str, _Entry] = {}


def set_source(obj_name: str, source: VolumeSource) -> None:
    """Show ``source`` as the volume of object ``obj_name`` (replaces any previous one)."""
    if not isinstance(source, VolumeSource):
        raise TypeError(f"set_source needs a VolumeSource, got {type(source).__name__}")
    old = _ENTRIES.get(obj_name)
    new = _Entry(source)
    if old is not None:  # keep GPU data, textures and the last sort; the handler's keys
        new.renderer, new.data_key, new.table_obj = old.renderer, old.data_key, old.table_obj
        new.sort_key, new.sorted = old.sort_key, old.sorted  # decide what must be redone
    _ENTRIES[obj_name] = new


def get_source(obj_name: str) -> VolumeSource | None:
    e = _ENTRIES.get(obj_name)
    return e.source if e else None


def remove_source(obj_name: str) -> None:
    e = _ENTRIES.pop(obj_name, None)
    if e is not None and e.renderer is not None:
        e.renderer.free()


def clear() -> None:
    for name in list(_ENTRIES):
        remove_source(name)


def names() -> list[str]:
    return list(_ENTRIES)


def entries():
    return list(_ENTRIES.items())
