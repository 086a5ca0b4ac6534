"""Per-tet ray segments ("fragments") for all pixels of a camera, vectorised.

Every tet is projected to the screen; the pixels whose centres fall in the bounding box of its
projected vertices are candidates (gathered with np.repeat); each candidate ray is clipped
exactly against the tet through its barycentric coordinates, which are linear along the ray:
lambda(t) = a + t b, and the ray is inside where all four are >= 0. The entry (front) and exit
(back) points give depths, scalar values and interpolated vertex gradients.

Rays are those of ``Camera.rays`` (unit directions), so t is a distance: perspective rays start
at the eye (t >= 0), orthographic rays are whole lines. Work is split in bands of image rows
and, inside a band, in groups of tets, so that at most ``max_candidates`` candidate rays are
alive at once; every band holds complete pixels, so a renderer can finish a band and drop it.
"""
from __future__ import annotations

from dataclasses import dataclass

import warnings

import numpy as np

from ..camera import Camera
from ..graph import expand_counts
from ..mesh.gradients import mesh_vertex_gradients


@dataclass
class Fragments:
    """k ray/tet segments. pixel = row * W + column."""

    pixel: np.ndarray   # (k,) int64
    tet: np.ndarray     # (k,) int64
    t_in: np.ndarray    # (k,) entry depth along the ray
    t_out: np.ndarray   # (k,) exit depth
    s_f: np.ndarray     # (k,) scalar at entry
    s_b: np.ndarray     # (k,) scalar at exit
    G_f: np.ndarray | None = None  # (k, 3) interpolated vertex gradient at entry
    G_b: np.ndarray | None = None  # (k, 3) at exit

    def __len__(self):
        return len(self.pixel)

    @property
    def length(self) -> np.ndarray:
        return self.t_out - self.t_in

    @staticmethod
    def concatenate(parts: list) -> "Fragments":
        if not parts:
            z = np.empty(0)
            zi = np.empty(0, dtype=np.int64)
            return Fragments(zi, zi, z, z, z, z, None, None)
        grads = parts[0].G_f is not None
        cat = lambda name: np.concatenate([getattr(p, name) for p in parts])
        return Fragments(cat("pixel"), cat("tet"), cat("t_in"), cat("t_out"), cat("s_f"), cat("s_b"),
                         cat("G_f") if grads else None, cat("G_b") if grads else None)


def resolve_field(mesh, field) -> str:
    """The named point or cell field, or the first one when field is None; a clear error otherwise."""
    names = mesh.field_names
    if field is None:
        if not names:
            raise ValueError("the mesh has no scalar field to render")
        field = names[0]
    if field not in names:
        raise ValueError(f"no point field or cell field {field!r} on the mesh; it has point fields "
                         f"{sorted(mesh.point_data)} and cell fields {sorted(mesh.cell_data)}")
    return field


def field_arrays(mesh, field, interpolate_cells: bool = False):
    """(point_values (n,) or None, cell_values (m,) or None, point values for gradients (n,)).

    A cell field is constant inside each tet (front and back scalar equal) unless
    ``interpolate_cells``, which uses its volume-weighted interpolation to the points. The
    lighting gradient of a cell field is that of its point interpolation."""
    field = resolve_field(mesh, field)
    pv = mesh.point_values(field)
    if field in mesh.cell_data and not interpolate_cells:
        return None, mesh.cell_data[field], pv
    return pv, None, pv


class _TetSetup:
    """Per-tet data computed once per (mesh, camera): barycentric maps and screen boxes."""

    def __init__(self, mesh, camera: Camera):
        W, H = camera.width, camera.height
        p = mesh.points[mesh.tets]  # (m, 4, 3)
        E = np.transpose(p[:, 1:] - p[:, :1], (0, 2, 1))  # columns are edges
        self.p0 = p[:, 0]
        m = len(p)
        ij, depth = camera.project(p.reshape(-1, 3))
        ij = ij.reshape(m, 4, 2)
        depth = depth.reshape(m, 4)
        with warnings.catch_warnings():  # corners behind the eye project to NaN: handled below
            warnings.simplefilter("ignore", RuntimeWarning)
            lo = np.nanmin(ij, axis=1)
            hi = np.nanmax(ij, axis=1)
        i0 = np.ceil(lo[:, 0] - 1e-9)
        i1 = np.floor(hi[:, 0] + 1e-9)
        j0 = np.ceil(lo[:, 1] - 1e-9)
        j1 = np.floor(hi[:, 1] + 1e-9)
        if not camera.orthographic:
            # A tet reaching behind the eye has no bounded projection: every pixel is a candidate.
            behind = np.any(depth <= 0, axis=1)
            all_behind = np.all(depth <= 0, axis=1)
            i0[behind], j0[behind], i1[behind], j1[behind] = 0, 0, W - 1, H - 1
            i1[all_behind] = -1
        self.i0 = np.clip(np.nan_to_num(i0, nan=0), 0, W).astype(np.int64)
        self.i1 = np.clip(np.nan_to_num(i1, nan=-1), -1, W - 1).astype(np.int64)
        self.j0 = np.clip(np.nan_to_num(j0, nan=0), 0, H).astype(np.int64)
        self.j1 = np.clip(np.nan_to_num(j1, nan=-1), -1, H - 1).astype(np.int64)
        self.width = np.maximum(self.i1 - self.i0 + 1, 0)
        self.live = (self.width > 0) & (self.j1 >= self.j0)
        # Barycentrics along a ray are linear in the pixel's image-plane coordinates (X, Y):
        # with origin o = o0 (+ X r + Y u in orthographic mode) and direction
        # f (+ X r + Y u in perspective mode, then normalised), lambda = P0 + t Pf + ...,
        # so four (m, 4) arrays per tet replace a 3 x 3 solve per candidate.
        # Degenerate (flat) tets cover no volume: never candidates, identity map to stay finite.
        det = np.linalg.det(E)
        scale = np.einsum("mij,mij->m", E, E) ** 1.5
        flat = ~(np.abs(det) > 1e-12 * scale)
        E = E.copy()
        E[flat] = np.eye(3)
        self.live &= ~flat
        Minv = np.linalg.inv(E)
        o0 = camera.centre if camera.orthographic else camera.eye

        def bary(v, affine):
            x = Minv @ v if v.ndim == 1 else np.einsum("mij,mj->mi", Minv, v)
            return np.column_stack([(1.0 if affine else 0.0) - x.sum(axis=1), x])

        self.P0 = bary(o0[None, :] - self.p0, True)
        self.Pf = bary(camera.forward, False)
        self.Pr = bary(camera.right, False)
        self.Pu = bary(camera.up, False)


def row_bands(setup: _TetSetup, H: int, max_candidates: int):
    """Split rows 0..H-1 into bands of consecutive rows with about max_candidates each."""
    live = setup.live
    per_row = np.zeros(H + 1)
    np.add.at(per_row, setup.j0[live], setup.width[live])
    np.add.at(per_row, setup.j1[live] + 1, -setup.width[live])
    per_row = np.cumsum(per_row)[:H]
    bands, start, acc = [], 0, 0.0
    for r in range(H):  # a loop over image rows, not cells
        if acc > 0 and acc + per_row[r] > max_candidates:
            bands.append((start, r))
            start, acc = r, 0.0
        acc += per_row[r]
    bands.append((start, H))
    return bands


def _clip(setup, tets, X, Y, scale, orthographic):
    """Exact ray/tet clipping of candidate (tet, pixel) pairs, the pixel given by its
    image-plane coordinates X, Y and its direction's norm ``scale`` (perspective); returns
    mask, t_in, t_out, lam_in, lam_out (t along the unit direction)."""
    Xc, Yc = X[:, None], Y[:, None]
    if orthographic:
        a = setup.P0[tets] + Xc * setup.Pr[tets] + Yc * setup.Pu[tets]
        b = setup.Pf[tets]
    else:
        a = setup.P0[tets]
        b = (setup.Pf[tets] + Xc * setup.Pr[tets] + Yc * setup.Pu[tets]) / scale[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = -a / b
    enter = np.where(b > 0, bound, -np.inf).max(axis=1)
    leave = np.where(b < 0, bound, np.inf).min(axis=1)
    if not orthographic:
        enter = np.maximum(enter, 0.0)
    ok = enter < leave
    parallel = b == 0
    if parallel.any():
        ok &= ~np.any(parallel & (a < 0), axis=1)
    ok &= np.isfinite(enter) & np.isfinite(leave)
    enter, leave, a, b = enter[ok], leave[ok], a[ok], b[ok]
    lam_in = np.clip(a + enter[:, None] * b, 0.0, None)
    lam_out = np.clip(a + leave[:, None] * b, 0.0, None)
    lam_in /= lam_in.sum(axis=1, keepdims=True)
    lam_out /= lam_out.sum(axis=1, keepdims=True)
    return ok, enter, leave, lam_in, lam_out


def iter_fragments(mesh, camera: Camera, field: str | None = None, with_gradients: bool = True,
                   max_candidates: int = 1_500_000, interpolate_cells: bool = False):
    """Yield (row_start, row_stop, Fragments) for consecutive bands of image rows. A cell
    field gives s_f = s_b = the tet's value (see ``field_arrays``)."""
    field = resolve_field(mesh, field)
    values, cell_values, _ = field_arrays(mesh, field, interpolate_cells)
    grads = mesh_vertex_gradients(mesh, field) if with_gradients else None
    setup = _TetSetup(mesh, camera)
    W, H = camera.width, camera.height
    xs, ys = camera.pixel_plane()
    for r0, r1 in row_bands(setup, H, max_candidates):
        rj0 = np.maximum(setup.j0, r0)
        rj1 = np.minimum(setup.j1, r1 - 1)
        sel = np.flatnonzero(setup.live & (rj1 >= rj0))
        counts = setup.width[sel] * (rj1[sel] - rj0[sel] + 1)
        parts = []
        csum = np.cumsum(counts)
        # Tet groups within the band, each with <= max_candidates candidates (one tet at least).
        edges = np.searchsorted(csum, np.arange(max_candidates, csum[-1] if len(csum) else 0, max_candidates), side="left")
        edges = np.unique(np.concatenate([[0], edges + 1, [len(sel)]])).clip(0, len(sel))
        for g0, g1 in zip(edges[:-1], edges[1:]):
            if g1 <= g0:
                continue
            ts = sel[g0:g1]
            cnt = counts[g0:g1]
            tot = int(cnt.sum())
            if tot == 0:
                continue
            run, q = expand_counts(cnt)
            tet = ts[run]
            w = setup.width[tet]
            row = rj0[tet] + q // w
            col = setup.i0[tet] + q % w
            pix = row * W + col
            X, Y = xs[col], ys[row]
            scale = None if camera.orthographic else np.sqrt(1.0 + X * X + Y * Y)  # |f + X r + Y u|
            ok, t_in, t_out, lam_in, lam_out = _clip(setup, tet, X, Y, scale, camera.orthographic)
            tet, pix = tet[ok], pix[ok]
            vt = mesh.tets[tet]
            if cell_values is not None:
                s_f = cell_values[tet]
                s_b = s_f.copy()
            else:
                s_f = np.einsum("ck,ck->c", lam_in, values[vt])
                s_b = np.einsum("ck,ck->c", lam_out, values[vt])
            if with_gradients:
                gv = grads[vt]  # (k, 4, 3)
                G_f = np.einsum("ck,ckj->cj", lam_in, gv).astype(np.float32)
                G_b = np.einsum("ck,ckj->cj", lam_out, gv).astype(np.float32)
            else:
                G_f = G_b = None
            parts.append(Fragments(pix, tet, t_in, t_out, s_f, s_b, G_f, G_b))
        yield r0, r1, Fragments.concatenate(parts)


def compute_fragments(mesh, camera: Camera, field: str | None = None, with_gradients: bool = True,
                      max_candidates: int = 1_500_000, interpolate_cells: bool = False) -> Fragments:
    """All fragments of the image at once (for small images or tests)."""
    return Fragments.concatenate([f for _, _, f in iter_fragments(mesh, camera, field, with_gradients, max_candidates,
                                                                  interpolate_cells)])
