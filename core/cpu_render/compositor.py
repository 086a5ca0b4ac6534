"""Order-following compositor: the segments of ``core.fragments`` composited in a given cell
order through the pre-integration table, as the GPU's projected tetrahedra are.

``order`` lists tet indices back to front (from MPVO, MPVO-NC or a centroid sort); per pixel
the segments are blended in that order, whatever their true depth, so a wrong order shows up
exactly where it changes the image (the paper's Figure 2). ``group_spans`` (g, 2) are
half-open position ranges [a, b) in ``order`` whose tets (a cyclic group) are blended per
pixel in exact depth order, at the position of the group. Tets missing from ``order`` are not
drawn. Segments are shaded with ``lookup`` + ``lighting.shade_segment``, the GPU's formula.

``render_image`` is the entry point for the CLI: method "exact" (``reference_render``) or
"order" (this module).
"""
from __future__ import annotations

import numpy as np

from ..camera import Camera
from .fragments import Fragments, iter_fragments, resolve_field
from ..optics.lighting import as_light, shade_segment
from ..optics.preintegrate import PreintegrationTable, default_ref_length, lookup, preintegrate
from .reference_render import composite_sorted, render_exact, segment_light_dots
from ..optics.transfer import TransferFunction

_TABLE_CACHE: dict = {}


def table_for(tf: TransferFunction, ref_length: float, density_scale: float = 1.0, resolution=(128, 64)) -> PreintegrationTable:
    """``preintegrate`` with a small cache (building a table takes seconds)."""
    key = (repr(tf.to_dict()), float(ref_length), float(density_scale), tuple(resolution))
    tab = _TABLE_CACHE.get(key)
    if tab is None:
        if len(_TABLE_CACHE) >= 4:
            _TABLE_CACHE.pop(next(iter(_TABLE_CACHE)))
        tab = _TABLE_CACHE[key] = preintegrate(tf, resolution, ref_length, density_scale)
    return tab


def order_ranks(order, n_tets: int, group_spans=None):
    """Per tet a front-to-back sort key (-position in order, -1 never drawn) and whether it
    belongs to a group (then ties within the group are broken by depth)."""
    order = np.asarray(order, dtype=np.int64).ravel()
    if np.any((order < 0) | (order >= n_tets)):
        raise ValueError(f"order holds tet indices outside 0..{n_tets - 1}")
    if len(np.unique(order)) != len(order):
        raise ValueError("order lists a tet more than once")
    pos = np.full(n_tets, -1, dtype=np.int64)
    pos[order] = np.arange(len(order))
    key = pos.copy()
    grouped = np.zeros(n_tets, dtype=bool)
    if group_spans is not None:
        spans = np.asarray(group_spans, dtype=np.int64).reshape(-1, 2)
        if np.any(spans[:, 0] < 0) or np.any(spans[:, 1] > len(order)) or np.any(spans[:, 1] < spans[:, 0]):
            raise ValueError(f"group_spans must be [a, b) ranges inside 0..{len(order)}")
        for a, b in spans:  # a few cyclic groups
            key[order[a:b]] = a
            grouped[order[a:b]] = True
    return key, grouped, pos >= 0


def render_order(mesh, camera: Camera, tf: TransferFunction, order, group_spans=None, light=None,
                 density_scale: float = 1.0, field: str | None = None, table: PreintegrationTable | None = None,
                 ref_length: float | None = None, resolution=(128, 64), max_candidates: int = 1_500_000,
                 interpolate_cells: bool = False) -> np.ndarray:
    """(H, W, 4) float32 premultiplied linear RGBA composited in the given back-to-front order
    (a cell field constant in each tet unless ``interpolate_cells``)."""
    light = as_light(light)
    if table is None:
        if ref_length is None:
            ref_length = default_ref_length(mesh.points, mesh.tets)
        # The table spans the data too: a texture lookup clamps s_f and s_b separately, which
        # would shorten the constant part of a segment that leaves the function's range.
        table = table_for(tf.extended(*mesh.field_range(resolve_field(mesh, field))), ref_length, density_scale, resolution)
    key, grouped, drawn = order_ranks(order, mesh.n_tets, group_spans)
    W, H = camera.width, camera.height
    image = np.zeros((H * W, 4))
    _, dirs = camera.rays()
    for r0, r1, fr in iter_fragments(mesh, camera, field, light.is_lit, max_candidates, interpolate_cells):
        keep = drawn[fr.tet]
        if not np.all(keep):
            fr = Fragments(*(None if a is None else a[keep] for a in
                             (fr.pixel, fr.tet, fr.t_in, fr.t_out, fr.s_f, fr.s_b, fr.G_f, fr.G_b)))
        if len(fr) == 0:
            continue
        # Front to back = descending position in the back-to-front order; a group by depth.
        depth = np.where(grouped[fr.tet], fr.t_in, 0.0)
        idx = np.lexsort((depth, -key[fr.tet], fr.pixel))
        fr = Fragments(*(None if a is None else a[idx] for a in
                         (fr.pixel, fr.tet, fr.t_in, fr.t_out, fr.s_f, fr.s_b, fr.G_f, fr.G_b)))
        I_f, I_b = segment_light_dots(fr, dirs, light)
        vals = lookup(table, fr.s_f, fr.s_b, fr.length)
        rgba = shade_segment(vals, I_f, I_b, None, light)
        image += composite_sorted(fr.pixel, rgba[:, :3], vals[:, 3], H * W)
    return image.reshape(H, W, 4).astype(np.float32)


def render_image(mesh, camera: Camera, tf: TransferFunction, method: str = "exact", order=None, group_spans=None,
                 light=None, density_scale: float = 1.0, field: str | None = None, **kw) -> np.ndarray:
    """(H, W, 4) float32 premultiplied linear RGBA. method "exact": reference renderer;
    "order": table compositor following ``order`` (tet indices back to front)."""
    if method == "exact":
        return render_exact(mesh, camera, tf, light, density_scale, field, **kw)
    if method == "order":
        if order is None:
            raise ValueError('method "order" needs an order (tet indices back to front)')
        return render_order(mesh, camera, tf, order, group_spans, light, density_scale, field, **kw)
    raise ValueError(f'unknown render method {method!r}; use "exact" or "order"')


def difference_image(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(H, W) max absolute channel difference between two RGBA images (Figure 2 style maps)."""
    return np.abs(np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)).max(axis=2)
