"""Exact CPU reference renderer: the truth every other image is measured against.

For every pixel all ray/tet segments (``core.fragments``) are sorted by depth and each is
integrated accurately with the exact optical model (``preintegrate.integrate_segments``: the
optical depth from the exact antiderivative of the piecewise linear density, the emission by
composite Gauss-Legendre quadrature), lit with the same formula as every renderer
(``core.lighting``; the specular term integrated exactly along the segment by default, or with
the paper's representative gradient, ``specular="model"``), and composited
front to back over a transparent black background. Output: (H, W, 4) float32 premultiplied
linear RGBA, row 0 at the top.
"""
from __future__ import annotations

import numpy as np

from ..camera import Camera
from .fragments import Fragments, iter_fragments
from ..optics.lighting import Light, as_light, shade_exact, shade_segment
from ..optics.preintegrate import integrate_segments
from ..optics.transfer import TransferFunction


def composite_sorted(pixel: np.ndarray, rgb: np.ndarray, tau: np.ndarray, n_pixels: int) -> np.ndarray:
    """(n_pixels, 4) front-to-back composite of segments already sorted by (pixel, front to
    back): C = sum_k rgb_k exp(-sum_{j<k} tau_j), alpha = 1 - exp(-sum_k tau_k)."""
    out = np.zeros((n_pixels, 4))
    if len(pixel) == 0:
        return out
    first = np.ones(len(pixel), dtype=bool)
    first[1:] = pixel[1:] != pixel[:-1]
    cum = np.cumsum(tau)
    before = cum - tau
    base = before[first]
    before = before - np.repeat(base, np.diff(np.append(np.flatnonzero(first), len(pixel))))
    T = np.exp(-np.maximum(before, 0.0))
    for c in range(3):
        out[:, c] = np.bincount(pixel, weights=T * rgb[:, c], minlength=n_pixels)
    out[:, 3] = -np.expm1(-np.bincount(pixel, weights=tau, minlength=n_pixels))
    return out


def segment_light_dots(frags: Fragments, dirs: np.ndarray, light: Light):
    """Signed I_f = G_f.L and I_b = G_b.L of every fragment (zeros when unlit)."""
    if not light.is_lit or frags.G_f is None:
        z = np.zeros(len(frags))
        return z, z
    L = light.vectors(dirs[frags.pixel])
    return np.einsum("ij,ij->i", frags.G_f, L), np.einsum("ij,ij->i", frags.G_b, L)


def render_exact(mesh, camera: Camera, tf: TransferFunction, light=None, density_scale: float = 1.0,
                 field: str | None = None, max_candidates: int = 1_500_000, specular: str = "exact",
                 clip_distance=None, interpolate_cells: bool = False, **quadrature) -> np.ndarray:
    """(H, W, 4) float32 premultiplied linear RGBA, integrated exactly per segment.
    specular "exact": the highlight integral of |G(t).L|^p along the segment (the truth);
    "model": the paper's representative gradient (w, s) from the exact integrals, i.e. the
    table's lighting model without the table, to isolate order and table errors.
    ``clip_distance``: optional (H, W) distance along each pixel's ray (``camera.rays()``'s t)
    of an opaque surface; segments are ended there (``depth_clip.clip_fragments``).
    A cell field is constant in each tet unless ``interpolate_cells``.
    ``quadrature`` is passed on to ``integrate_segments`` (n_max, ds_cells, dtau, order)."""
    if specular not in ("exact", "model"):
        raise ValueError(f'specular must be "exact" or "model", got {specular!r}')
    light = as_light(light)
    exact_spec = bool(light.specular) and specular == "exact"
    W, H = camera.width, camera.height
    image = np.zeros((H * W, 4))
    _, dirs = camera.rays()
    if clip_distance is not None:
        from .depth_clip import clip_fragments

        clip = np.asarray(clip_distance, dtype=np.float64)
        if clip.shape != (H, W):
            raise ValueError(f"clip_distance must be ({H}, {W}), got {clip.shape}")
        clip = clip.reshape(-1)
    for r0, r1, fr in iter_fragments(mesh, camera, field, light.is_lit, max_candidates, interpolate_cells):
        if clip_distance is not None:
            fr = clip_fragments(fr, clip)
        if len(fr) == 0:
            continue
        order = np.lexsort((fr.t_in, fr.pixel))
        fr = Fragments(*(None if a is None else a[order] for a in
                         (fr.pixel, fr.tet, fr.t_in, fr.t_out, fr.s_f, fr.s_b, fr.G_f, fr.G_b)))
        I_f, I_b = segment_light_dots(fr, dirs, light)
        vals = integrate_segments(tf, fr.s_f, fr.s_b, fr.length, density_scale,
                                  spec_dots=(I_f, I_b) if exact_spec else None, exponent=light.exponent,
                                  **quadrature)
        rgba = shade_exact(vals, I_f, I_b, light) if exact_spec else shade_segment(vals, I_f, I_b, None, light)
        image += composite_sorted(fr.pixel, rgba[:, :3], vals[:, 3], H * W)
    return image.reshape(H, W, 4).astype(np.float32)
