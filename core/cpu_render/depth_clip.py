"""Ray segments ended at an opaque surface: the part of each segment beyond the surface's
distance along its pixel's ray is cut off (not the whole fragment depth-tested).

Scalars are affine inside a tet and the interpolated vertex gradients are linear in the
barycentric coordinates, which are linear along the ray, so the values at the cut are the
linear interpolation between the segment's entry and exit values: exact.
"""
from __future__ import annotations

import numpy as np

from .fragments import Fragments


def clip_fragments(frags: Fragments, t_max: np.ndarray) -> Fragments:
    """Fragments ended at ``t_max`` (flat (H*W,) ray distances, ``inf`` where nothing opaque
    is hit): segments starting at or behind it are dropped, segments crossing it end there."""
    if len(frags) == 0:
        return frags
    lim = np.asarray(t_max, dtype=np.float64)[frags.pixel]
    keep = frags.t_in < lim
    f = Fragments(*(None if a is None else a[keep] for a in
                    (frags.pixel, frags.tet, frags.t_in, frags.t_out, frags.s_f, frags.s_b, frags.G_f, frags.G_b)))
    lim = lim[keep]
    cut = f.t_out > lim
    if not cut.any():
        return f
    span = f.t_out[cut] - f.t_in[cut]
    u = np.where(span > 0, (lim[cut] - f.t_in[cut]) / np.where(span > 0, span, 1.0), 0.0)
    f.s_b = f.s_b.copy()
    f.t_out = f.t_out.copy()
    f.s_b[cut] = f.s_f[cut] + u * (f.s_b[cut] - f.s_f[cut])
    f.t_out[cut] = lim[cut]
    if f.G_b is not None:
        f.G_b = f.G_b.copy()
        uu = u[:, None].astype(f.G_b.dtype)
        f.G_b[cut] = f.G_f[cut] + uu * (f.G_b[cut] - f.G_f[cut])
    return f
