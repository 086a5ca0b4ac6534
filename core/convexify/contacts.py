"""Which imaginary cells touch which boundary triangles of the mesh, and over what area.

A cell triangle labelled with boundary triangle t is a piece of t: its area is contact with
t, exactly. Labels miss a part of t only where t lay in a cutting plane (its vertices
snapped onto it): manifold3d may then label that part as the cut, and rounding debris far
thinner than the snapping tolerance is dropped between t and the cell beyond it. Only
those triangles, the ones their labelled pieces leave short, get a geometric fill: the
cut-labelled triangles of cells facing t, in a cutting plane that holds t up to the
snapping, measured in that plane, less what labelled pieces of t cover beneath them.
Filling only what the labels leave uncovered keeps a cell that lies a hair beyond a thin
wedge cell on t from being credited with t as well.
"""
from __future__ import annotations

import numpy as np

from .labels import LabelScheme
from ..geometry.tolerance import COPLANAR_COS, ON_PLANE_RTOL
from ..geometry.triangles import triangle_areas, triangle_planes
from ..graph import expand_ranges

SHORT_RTOL = 1e-9  # a triangle whose labelled pieces fall short by more than this gets a fill
PARALLEL_GRID = 1e-3  # grid spacing of unit normals when pairing nearly parallel ones


def _plane_frame(planes: np.ndarray):
    from ..geometry.polygons import plane_basis

    u, w = plane_basis(planes[:, :3])
    return -planes[:, 3:4] * planes[:, :3], u, w


def _in_plane(q: np.ndarray, org, u, w) -> np.ndarray:
    rel = q - org[:, None, :]
    return np.stack([np.einsum("rkj,rj->rk", rel, u), np.einsum("rkj,rj->rk", rel, w)], axis=-1)


def parallel_pairs(na: np.ndarray, nb: np.ndarray, h: float):
    """Index pairs (i, j) of unit vectors na[i], nb[j] in the same or neighbouring cells of a
    grid of spacing h over [-1, 1]^3: every pair closer than h (and some farther)."""
    m = int(np.ceil(2 / h)) + 4

    def code(v, off=(0, 0, 0)):
        k = np.floor(v / h).astype(np.int64) + m // 2 + np.asarray(off)
        return (k[:, 0] * m + k[:, 1]) * m + k[:, 2]

    cb = code(nb)
    ob = np.argsort(cb, kind="stable")
    cb = cb[ob]
    ii, jj = [], []
    for off in np.ndindex(3, 3, 3):  # the 27 neighbouring cells
        c = code(na, np.array(off) - 1)
        lo = np.searchsorted(cb, c)
        cnt = np.searchsorted(cb, c, side="right") - lo
        ii.append(np.repeat(np.arange(len(na)), cnt))
        jj.append(ob[expand_ranges(lo, cnt)])
    return np.concatenate(ii), np.concatenate(jj)


def on_container(points: np.ndarray, faces: np.ndarray, container_planes: np.ndarray, scale: float) -> np.ndarray:
    """Boundary triangles lying in a container plane (nothing of the exterior is beyond them)."""
    out = np.zeros(len(faces), dtype=bool)
    for j in range(len(container_planes)):  # loop over the few container planes
        d = np.abs(points[faces] @ container_planes[j, :3] + container_planes[j, 3]).max(axis=1)
        out |= d <= ON_PLANE_RTOL * scale  # in the plane to rounding: 1e-8 inside is exterior left to fill
    return out


def boundary_contacts(mesh, verts, tris, labels, tri_face, n_boundary, cut_base, cut_planes, container_planes,
                      scale, snap_tol):
    """(face, boundary triangle) rows and their contact areas: labelled pieces plus the fill.

    verts, tris, labels, tri_face: all cells' triangles; labels < n_boundary are boundary
    triangles, labels >= cut_base are cuts (cut id = (label - cut_base) // 2, plane
    ``cut_planes[id]``); snap_tol: how far the cutting loop moved vertices onto a plane.
    """
    b = n_boundary
    scheme = LabelScheme(b, cut_base - b)
    tn_all, _, tarea = triangle_planes(verts, tris)
    bm = scheme.is_boundary(labels)
    key, inv = np.unique(np.stack([tri_face[bm], labels[bm]], axis=1), axis=0, return_inverse=True)
    key = key.reshape(-1, 2)
    area = np.bincount(inv.reshape(-1), weights=tarea[bm], minlength=len(key)) if len(key) else np.zeros(0)
    p = mesh.points[mesh.boundary_faces]
    t_area = triangle_areas(mesh.points, mesh.boundary_faces)
    labelled = np.bincount(labels[bm], weights=tarea[bm], minlength=b)
    short = np.flatnonzero((labelled < (1 - SHORT_RTOL) * t_area)
                           & ~on_container(mesh.points, mesh.boundary_faces, container_planes, scale))
    cm = scheme.is_cut(labels, len(cut_planes))
    if not len(short) or not cm.any():
        return key, area
    # cutting planes holding a short triangle, every corner within the snaps: such a plane is
    # parallel to it, so only pairs of nearly parallel normals are measured
    pairs_t, pairs_k = [], []
    bn = mesh.boundary_normals[short]
    for sign in (1.0, -1.0):  # a cut's normal may point either way
        i, k = parallel_pairs(bn, sign * cut_planes[:, :3], PARALLEL_GRID)
        dist = np.abs(np.einsum("ckj,cj->ck", p[short[i]], cut_planes[k, :3]) + cut_planes[k, 3:4]).max(axis=1)
        ok = dist <= 4 * snap_tol
        pairs_t.append(short[i[ok]])
        pairs_k.append(k[ok])
    pt, pk = np.concatenate(pairs_t), np.concatenate(pairs_k)
    if not len(pt):
        return key, area
    # their cut-labelled cell triangles that face the boundary triangle and meet its box
    # (normals and boxes once per triangle; the pairs only index them, in chunks)
    ctri = np.flatnonzero(cm)
    ctri = ctri[np.einsum("ij,ij->i", tn_all[ctri], tn_all[ctri]) > 0.5]  # skip degenerate ones
    cid = scheme.cut_id(labels[ctri])
    o = np.argsort(cid, kind="stable")
    ctri, cid = ctri[o], cid[o]
    lo = np.searchsorted(cid, pk)
    cnt = np.searchsorted(cid, pk, side="right") - lo
    tlo, thi = verts[tris].min(axis=1), verts[tris].max(axis=1)
    blo, bhi = p.min(axis=1), p.max(axis=1)
    keep_r, keep_t = [], []
    bounds = np.r_[0, np.cumsum(cnt)]
    starts = np.r_[0, np.flatnonzero(np.diff(bounds[1:] // 4_000_000)) + 1, len(pt)]
    for s0, s1 in zip(starts[:-1], starts[1:]):  # chunks of pairs bound the memory
        c = cnt[s0:s1]
        r = np.repeat(np.arange(s0, s1), c)
        tau = ctri[expand_ranges(lo[s0:s1], c)]
        bt = pt[r]
        ok = (np.einsum("ij,ij->i", tn_all[tau], mesh.boundary_normals[bt]) < -COPLANAR_COS) & np.all(
            np.minimum(thi[tau], bhi[bt]) - np.maximum(tlo[tau], blo[bt]) >= -4 * snap_tol, axis=1)
        keep_r.append(r[ok])
        keep_t.append(tau[ok])
    row, tau = np.concatenate(keep_r), np.concatenate(keep_t)
    bt = pt[row]
    tp, bp = verts[tris[tau]], p[bt]
    if not len(row):
        return key, area
    org, u, w = _plane_frame(cut_planes[pk[row]])
    from ..geometry.polygons import convex_overlap_area

    ov = convex_overlap_area(_in_plane(tp, org, u, w), _in_plane(bp, org, u, w))
    # minus what labelled pieces of t already cover under it: a thin cell lying on t
    # between it and this cut triangle must not give t a second layer
    lab = np.flatnonzero(bm)
    lab = lab[np.argsort(labels[lab], kind="stable")]
    lo_ = np.searchsorted(labels[lab], bt)
    cnt = np.searchsorted(labels[lab], bt, side="right") - lo_
    r2 = np.repeat(np.arange(len(row)), cnt)
    lam = lab[expand_ranges(lo_, cnt)]
    if len(r2):
        o2, u2, w2 = org[r2], u[r2], w[r2]
        under = convex_overlap_area(_in_plane(tp[r2], o2, u2, w2), _in_plane(verts[tris[lam]], o2, u2, w2))
        ov = np.maximum(ov - np.bincount(r2, weights=under, minlength=len(row)), 0.0)
    fill_key = np.stack([tri_face[tau], bt], axis=1)
    allk = np.concatenate([key, fill_key])
    alla = np.concatenate([area, ov])
    key, inv = np.unique(allk, axis=0, return_inverse=True)
    return key.reshape(-1, 2), np.bincount(inv.reshape(-1), weights=alla, minlength=len(key))
