"""Which imaginary cells touch which boundary triangles of the mesh, and over what area.

A cell triangle labelled with boundary triangle t is a piece of t: its area is contact with
t, exactly. Labels miss a part of t only where a cut absorbed it: the cutting loop snapped
the vertices of t's pieces within the snapping distance onto the cutting plane, and
manifold3d may label those in-plane pieces as the cut. Every cut records the labels of the
faces it absorbed (``absorbed``), so which cuts can hold pieces of t is known, not guessed
from distances: a plane through a neighbour of t, tilted by a hair, absorbs the part of t
within the snapping distance while t's far corners lie 1e-8 of the diagonal off it, and a
stack of nearly coplanar cuts a hair above t (thin wedge cells) passes within the snapping
distance of t's corners without ever touching t. Only triangles their labelled pieces leave
short get the fill: the triangles of the cuts that absorbed t (directly, or through an
absorbed face of an earlier cut), facing t and lying in t's plane up to the snapping,
measured in that plane, less what labelled pieces of t cover beneath them.
"""
from __future__ import annotations

import numpy as np

from .labels import LabelScheme
from ..geometry.tolerance import COPLANAR_COS, ON_PLANE_RTOL
from ..geometry.triangles import triangle_areas, triangle_planes
from ..graph import expand_ranges, pair_join

SHORT_RTOL = 1e-9  # a triangle whose labelled pieces fall short by more than this gets a fill
SNAP_DRIFT = 4     # absorbed pieces lie within this many snapping distances of their triangle's plane


def _plane_frame(normals: np.ndarray, points: np.ndarray):
    from ..geometry.polygons import plane_basis

    u, w = plane_basis(normals)
    return points, u, w


def _in_plane(q: np.ndarray, org, u, w) -> np.ndarray:
    rel = q - org[:, None, :]
    return np.stack([np.einsum("rkj,rj->rk", rel, u), np.einsum("rkj,rj->rk", rel, w)], axis=-1)


def on_container(points: np.ndarray, faces: np.ndarray, container_planes: np.ndarray, scale: float) -> np.ndarray:
    """Boundary triangles lying in a container plane (nothing of the exterior is beyond them)."""
    out = np.zeros(len(faces), dtype=bool)
    for j in range(len(container_planes)):  # loop over the few container planes
        d = np.abs(points[faces] @ container_planes[j, :3] + container_planes[j, 3]).max(axis=1)
        out |= d <= ON_PLANE_RTOL * scale  # in the plane to rounding: 1e-8 inside is exterior left to fill
    return out


def absorbing_cuts(absorbed, scheme: LabelScheme):
    """(t, k) pairs: cut k may hold relabelled pieces of boundary triangle t. Cut k absorbed
    t itself, or a face labelled with an earlier cut j that may hold pieces of t (a later
    coplanar cut relabels what an earlier one relabelled). A fixpoint over those chains,
    which are as deep as the runs of coplanar cuts: a few rounds."""
    n_cuts = len(absorbed)
    if not n_cuts:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    ab_c = np.repeat(np.arange(n_cuts), [len(x) for x in absorbed])
    ab_l = np.concatenate([np.asarray(x, dtype=np.int64).reshape(-1) for x in absorbed])
    bnd = scheme.is_boundary(ab_l)
    key = np.unique(ab_l[bnd] * n_cuts + ab_c[bnd])
    cm = scheme.is_cut(ab_l, n_cuts)
    src, dst = scheme.cut_id(ab_l[cm]), ab_c[cm]  # cut dst absorbed a face of cut src
    new = key
    while len(new):  # rounds along the chains of absorbed cut faces
        i, e = pair_join(new % n_cuts, src)
        grown = np.unique((new[i] // n_cuts) * n_cuts + dst[e])
        new = np.setdiff1d(grown, key, assume_unique=True)
        key = np.union1d(key, new)
    return key // n_cuts, key % n_cuts


def boundary_contacts(mesh, verts, tris, labels, tri_face, n_boundary, cut_base, absorbed, container_planes,
                      scale, snap_tol):
    """(face, boundary triangle) rows and their contact areas: labelled pieces plus the fill.

    verts, tris, labels, tri_face: all cells' triangles; labels < n_boundary are boundary
    triangles, labels >= cut_base are cuts (cut id = (label - cut_base) // 2); absorbed:
    per cut, the labels of the faces that lay in its plane when it was made; snap_tol: how
    far the cutting loop moved vertices onto a plane.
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
    short = (labelled < (1 - SHORT_RTOL) * t_area) & ~on_container(mesh.points, mesh.boundary_faces,
                                                                  container_planes, scale)
    n_cuts = len(absorbed)
    cm = scheme.is_cut(labels, n_cuts)
    if not short.any() or not cm.any():
        return key, area
    pt, pk = absorbing_cuts(absorbed, scheme)
    keep = short[pt]
    pt, pk = pt[keep], pk[keep]
    if not len(pt):
        return key, area
    # the triangles of those cuts that face the boundary triangle, lie in its plane up to
    # the snapping and meet its box (normals and boxes once per triangle; the pairs only
    # index them, in chunks)
    ctri = np.flatnonzero(cm)
    ctri = ctri[np.einsum("ij,ij->i", tn_all[ctri], tn_all[ctri]) > 0.5]  # skip degenerate ones
    cid = scheme.cut_id(labels[ctri])
    o = np.argsort(cid, kind="stable")
    ctri, cid = ctri[o], cid[o]
    lo = np.searchsorted(cid, pk)
    cnt = np.searchsorted(cid, pk, side="right") - lo
    tlo, thi = verts[tris].min(axis=1), verts[tris].max(axis=1)
    blo, bhi = p.min(axis=1), p.max(axis=1)
    bn = mesh.boundary_normals
    bd = -np.einsum("ij,ij->i", bn, p[:, 0])
    reach = SNAP_DRIFT * snap_tol
    keep_r, keep_t = [], []
    bounds = np.r_[0, np.cumsum(cnt)]
    starts = np.r_[0, np.flatnonzero(np.diff(bounds[1:] // 4_000_000)) + 1, len(pt)]
    for s0, s1 in zip(starts[:-1], starts[1:]):  # chunks of pairs bound the memory
        c = cnt[s0:s1]
        r = np.repeat(np.arange(s0, s1), c)
        tau = ctri[expand_ranges(lo[s0:s1], c)]
        bt = pt[r]
        off = np.abs(np.einsum("ikj,ij->ik", verts[tris[tau]], bn[bt]) + bd[bt, None]).max(axis=1)
        ok = (np.einsum("ij,ij->i", tn_all[tau], bn[bt]) < -COPLANAR_COS) & (off <= reach) & np.all(
            np.minimum(thi[tau], bhi[bt]) - np.maximum(tlo[tau], blo[bt]) >= -reach, axis=1)
        keep_r.append(r[ok])
        keep_t.append(tau[ok])
    row, tau = np.concatenate(keep_r), np.concatenate(keep_t)
    if not len(row):
        return key, area
    bt = pt[row]
    tp, bp = verts[tris[tau]], p[bt]
    # measured in t's plane: the absorbed pieces lie in it up to the snapping, a cut's plane
    # may be tilted against it
    org, u, w = _plane_frame(bn[bt], bp[:, 0])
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
