"""Assembly of the ``Convexification`` from the cells' labelled triangle meshes.

Steps, each a function below: join the cells' arrays (``_joint_cells``); group every
cell's triangles into planar faces with loops and planes (``_cell_faces``); decode the
cut labels into cut-plane groups and sides (``_cut_sides``); measure the contacts with
mesh boundary triangles (``_contacts``, labelled pieces plus a geometric fill); pair the
faces on the two sides of every cut plane and measure their overlaps (``_cut_interfaces``);
list every face's parts and its kind (``_face_parts``).
"""
from __future__ import annotations
from typing import NamedTuple

import numpy as np
from .contacts import boundary_contacts
from .labels import BEHIND, LabelScheme
from ..geometry.surfaces import concatenate_pieces
from ..geometry.tolerance import AREA_RTOL, COPLANAR_COS
from ..geometry.triangles import triangle_planes
from .faces import boundary_loops, face_planes, planar_faces
from .result import BOUNDARY, BOX, CUT, HULL, MIXED, Convexification, _empty_result
from ..geometry.polygons import convex_overlap_area, plane_basis
from ..graph import pair_join, connected_components, expand_ranges


class _Joint(NamedTuple):
    """All cells' triangle meshes in one set of arrays."""

    verts: np.ndarray      # (v, 3)
    tris: np.ndarray       # (t, 3) into verts
    labels: np.ndarray     # (t,) provenance labels
    vert_offsets: np.ndarray  # (n+1,)
    tri_offsets: np.ndarray   # (n+1,)
    tri_cell: np.ndarray   # (t,)
    tri_area: np.ndarray   # (t,)


class _Faces(NamedTuple):
    tri_face: np.ndarray     # (t,) face of each triangle
    n_faces: int
    loop_offsets: np.ndarray  # (F+1,)
    loops: np.ndarray         # vertex loops, counter-clockwise from outside
    face_cell: np.ndarray    # (F,)
    face_offsets: np.ndarray  # (n+1,) faces of each cell
    area: np.ndarray         # (F,)
    planes: np.ndarray       # (F, 4)


class _CutSides(NamedTuple):
    """Cut-labelled triangles decoded: which cut, which group of coplanar cuts, which side."""

    kind: np.ndarray       # (t,) BOUNDARY, HULL/BOX or CUT
    cut_id: np.ndarray     # (t,) the triangle's cut (0 where not a cut)
    group: np.ndarray      # (t,) its group of coplanar cuts (-1 where not a cut)
    mask: np.ndarray       # (t,) kind == CUT
    group_normal: np.ndarray  # (cuts, 3) the normal of each group (group id = a member cut id)
    below: np.ndarray      # (cut triangles,) below their own cut's plane
    same: np.ndarray       # (cut triangles,) their cut's normal agrees with the group's


class _Interfaces(NamedTuple):
    face_a: np.ndarray     # (q,) the face below a cut plane
    face_b: np.ndarray     # (q,) the face above it
    overlap: np.ndarray    # (q,) their overlap area
    cut_pairs: np.ndarray  # (p, 2) cells sharing a cut face
    cut_planes: np.ndarray  # (p, 4) from cut_pairs[:, 0] into cut_pairs[:, 1]
    cut_area: np.ndarray   # (p,)


def _joint_cells(cells) -> _Joint:
    verts, tris, labels, vo, to, tri_cell = concatenate_pieces(cells)
    return _Joint(verts, tris, labels, vo, to, tri_cell, triangle_planes(verts, tris)[2])


def _cell_faces(j: _Joint, n_cells: int, tol: float) -> _Faces:
    """Planar discs of each cell's triangles; labels are seed triangles, so the faces come
    sorted by cell."""
    lab = planar_faces(j.verts, j.tris, tol)
    _, tri_face = np.unique(lab, return_inverse=True)
    nf = int(tri_face.max()) + 1
    lo, face_loops, simple = boundary_loops(j.tris, tri_face.reshape(-1), nf, len(j.verts))
    if not simple.all():
        # planar_faces grows discs, so this is a safety net: a face whose boundary is not
        # one simple cycle is split into its triangles, each with its own exact loop
        lab = np.where(simple[tri_face.reshape(-1)], lab, np.arange(len(j.tris)))
        _, tri_face = np.unique(lab, return_inverse=True)
        nf = int(tri_face.max()) + 1
        lo, face_loops, simple = boundary_loops(j.tris, tri_face.reshape(-1), nf, len(j.verts))
    tri_face = tri_face.reshape(-1)
    face_cell = np.zeros(nf, dtype=np.int64)
    face_cell[tri_face] = j.tri_cell
    fo = np.searchsorted(face_cell, np.arange(n_cells + 1))
    face_area = np.bincount(tri_face, weights=j.tri_area, minlength=nf)
    vo = j.vert_offsets
    nv = np.diff(vo)
    centre = np.add.reduceat(j.verts, vo[:-1], axis=0) / nv[:, None]
    planes = face_planes(j.verts, j.tris, tri_face, nf, j.verts[vo[:-1]][j.tri_cell], centre[j.tri_cell])
    return _Faces(tri_face, nf, lo, face_loops, face_cell, fo, face_area, planes)


def _cut_sides(labels, scheme: LabelScheme, container_kind: int, cut_planes, absorbed) -> _CutSides:
    """Decode the labels: kind of each triangle and, for cut triangles, their group of
    coplanar cuts and their side in the group's frame."""
    kind = np.where(scheme.is_boundary(labels), BOUNDARY, np.where(scheme.is_container(labels), container_kind, CUT))
    n_cut_ids = len(cut_planes)
    cut_id = np.where(kind == CUT, scheme.cut_id(labels), 0)
    ab_c = np.repeat(np.arange(n_cut_ids), [len(x) for x in absorbed]) if n_cut_ids else np.zeros(0, np.int64)
    ab_l = np.concatenate(absorbed).astype(np.int64) if n_cut_ids else np.zeros(0, np.int64)
    # cuts through faces of earlier coplanar cuts share their plane: one group. Only parallel
    # planes join: a cut also "absorbs" the degenerate slivers along its line of contact with
    # another cut's face, and grouping those two planes (at any angle) made the group's normal
    # meaningless, down to an exact 0 whose sign flipped some pairs' planes (fea_bracket .vtu)
    m_cut = scheme.is_cut(ab_l)
    e_a, e_b = ab_c[m_cut], scheme.cut_id(ab_l[m_cut])
    par = np.abs(np.einsum("ij,ij->i", cut_planes[e_a, :3], cut_planes[e_b, :3])) > COPLANAR_COS if len(e_a) else e_a > 0
    group = connected_components(n_cut_ids, e_a[par], e_b[par])
    tri_group = np.where(kind == CUT, group[cut_id] if n_cut_ids else 0, -1)
    cm = kind == CUT
    # side of each cut triangle in its group's frame: the label's side says below (BEHIND)
    # or above (FRONT) its own cut's plane, whose normal may be opposite the group's
    gn = cut_planes[:, :3] if n_cut_ids else np.zeros((0, 3))  # group id = a member cut id
    below_c = scheme.cut_side(labels[cm]) == BEHIND
    same = np.einsum("ij,ij->i", cut_planes[cut_id[cm], :3], gn[tri_group[cm]]) > 0 if cm.any() else np.zeros(0, bool)
    return _CutSides(kind, cut_id, tri_group, cm, gn, below_c, same)


def _contacts(mesh, ext, j: _Joint, f: _Faces, cut_base, absorbed, snap_tol, n_cells):
    """Boundary contacts: labelled pieces, plus a geometric fill where labels fall short.
    Returns per (face, boundary triangle) rows (face, tri, area) and per (tri, cell) the
    summed contact (tri, cell, area)."""
    ck, b_ov = boundary_contacts(mesh, j.verts, j.tris, j.labels, f.tri_face, ext.n_boundary, cut_base, absorbed,
                                 ext.container_planes, ext.scale, snap_tol)
    cf, ct = ck[:, 0], ck[:, 1]
    keep = b_ov > AREA_RTOL * f.area[cf]
    cf, ct, b_ov = cf[keep], ct[keep], b_ov[keep]
    key = ct * n_cells + f.face_cell[cf]
    ukey, inv = np.unique(key, return_inverse=True)
    c_area = np.bincount(inv.reshape(-1), weights=b_ov) if len(b_ov) else np.zeros(0)
    return (cf, ct, b_ov), (ukey // n_cells, ukey % n_cells, c_area)


def _face_pairs_across_cuts(f: _Faces, cs: _CutSides, j: _Joint, cut_planes, snap_tol):
    """Faces in the same cut plane group with opposite normals, one row per (face below,
    face above, cut of each): (fa, fb, ida, idb, group, other), other = ida != idb."""
    fn = f.planes[:, :3]
    cm = cs.mask
    fgsc = np.unique(np.stack([f.tri_face[cm], cs.group[cm], (cs.below == cs.same).astype(np.int64), cs.cut_id[cm]],
                              axis=1), axis=0).reshape(-1, 4)
    # a face belongs to a cut only when it lies in that plane: a sliver labelled with a cut
    # may have joined a face of another plane (planar_faces gives slivers to a neighbour)
    if len(fgsc):
        fgsc = fgsc[np.abs(np.einsum("ij,ij->i", fn[fgsc[:, 0]], cut_planes[fgsc[:, 3], :3])) > COPLANAR_COS]
    below, above = fgsc[fgsc[:, 2] == 1], fgsc[fgsc[:, 2] == 0]
    ia, ib = pair_join(below[:, 1], above[:, 1])
    fa, fb, ida, idb, grp_ab = below[ia, 0], above[ib, 0], below[ia, 3], above[ib, 3], below[ia, 1]
    ok = f.face_cell[fa] != f.face_cell[fb]
    fa, fb, ida, idb, grp_ab = fa[ok], fb[ok], ida[ok], idb[ok], grp_ab[ok]
    other = ida != idb
    if other.any():
        # across different cuts of a group the planes coincide only where a cut absorbed an
        # earlier one's face; elsewhere they may be a tolerance apart with thin wedge cells
        # between them: such a pair counts only when each face lies on the other's plane
        near = np.ones(len(fa), dtype=bool)
        for f_, id_ in ((fb, ida), (fa, idb)):  # each face against the other's cut plane
            cnt = f.loop_offsets[f_[other] + 1] - f.loop_offsets[f_[other]]
            row = np.repeat(np.arange(int(other.sum())), cnt)
            flat = expand_ranges(f.loop_offsets[f_[other]], cnt)
            pl = cut_planes[id_[other]][row]
            dv = np.abs(np.einsum("ij,ij->i", j.verts[f.loops[flat]], pl[:, :3]) + pl[:, 3])
            far = np.zeros(int(other.sum()))
            np.maximum.at(far, row, dv)
            near[np.flatnonzero(other)] &= far <= 4 * snap_tol
        fa, fb, ida, idb, grp_ab, other = fa[near], fb[near], ida[near], idb[near], grp_ab[near], other[near]
    return fa, fb, ida, idb, grp_ab, other


def _cut_interfaces(f: _Faces, cs: _CutSides, j: _Joint, cut_planes, snap_tol, tol, n_cells) -> _Interfaces:
    """Cut interfaces: faces in the same cut plane group with opposite normals (two sides of
    one cut are pieces of one polygon in one plane), with their overlap areas."""
    n_cut_ids = len(cut_planes)
    fa, fb, ida, idb, grp_ab, other = _face_pairs_across_cuts(f, cs, j, cut_planes, snap_tol)
    # each row's overlap from the triangles of fa in cut ida against those of fb in cut idb:
    # a face joining parts of two nearly coplanar cuts touches other cells with each part,
    # so whole face polygons would count the cells across one part on the other part too.
    # Measured in the plane of cut ida (a sliver's own plane is noise), its normal turned to
    # the group's: from the face below (fa) to the face above (fb).
    gp = cut_planes[ida] if len(ida) else np.zeros((0, 4))
    gp = gp * np.where(np.einsum("ij,ij->i", gp[:, :3], cs.group_normal[grp_ab]) < 0, -1.0, 1.0)[:, None]
    ctri = np.flatnonzero(cs.mask)
    width = max(n_cut_ids, 1)
    tkey = f.tri_face[ctri] * width + cs.cut_id[ctri]
    o = np.argsort(tkey, kind="stable")
    ctri, tkey = ctri[o], tkey[o]
    ka, kb = fa * width + ida, fb * width + idb
    sa, sb = np.searchsorted(tkey, ka), np.searchsorted(tkey, kb)
    na, nb = np.searchsorted(tkey, ka, side="right") - sa, np.searchsorted(tkey, kb, side="right") - sb
    cnt = na * nb
    row = np.repeat(np.arange(len(fa)), cnt)
    within = expand_ranges(0, cnt)
    ta, tb = ctri[sa[row] + within // nb[row]], ctri[sb[row] + within % nb[row]]
    # only triangle pairs whose boxes meet can overlap (most pairs of two big faces do not)
    tlo, thi = j.verts[j.tris].min(axis=1), j.verts[j.tris].max(axis=1)
    meet = np.all((np.minimum(thi[ta], thi[tb]) - np.maximum(tlo[ta], tlo[tb])) >= -tol, axis=1)
    row, ta, tb = row[meet], ta[meet], tb[meet]
    gu, gw = plane_basis(gp[row, :3]) if len(row) else (np.zeros((0, 3)), np.zeros((0, 3)))
    org = -gp[row, 3:4] * gp[row, :3]

    def _in_plane(t):
        rel = j.verts[j.tris[t]] - org[:, None, :]
        return np.stack([np.einsum("rkj,rj->rk", rel, gu), np.einsum("rkj,rj->rk", rel, gw)], axis=-1)

    ov_row = np.bincount(row, weights=convex_overlap_area(_in_plane(ta), _in_plane(tb)), minlength=len(fa))
    # one row per face pair: areas summed over its cut combinations (disjoint triangle sets),
    # the plane from a shared cut where there is one (it is the pair's plane exactly)
    o = np.lexsort((other, fb, fa))
    fa, fb, gp, ov_row = fa[o], fb[o], gp[o], ov_row[o]
    first = np.r_[True, (fa[1:] != fa[:-1]) | (fb[1:] != fb[:-1])] if len(fa) else np.zeros(0, bool)
    ov = np.add.reduceat(ov_row, np.flatnonzero(first)) if len(fa) else np.zeros(0)
    fa, fb, gp = fa[first], fb[first], gp[first]
    keep = ov > AREA_RTOL * np.minimum(f.area[fa], f.area[fb])
    fa, fb, ov, gp = fa[keep], fb[keep], ov[keep], gp[keep]
    ca, cb = f.face_cell[fa], f.face_cell[fb]
    # one interface per pair of cells, its plane the one that best separates the two cells'
    # vertices: among the cut's plane and the two faces' own planes of every face pair, either
    # way round. The labels' sides can be wrong, a face of a thin cell may lie on a cut of its
    # group tilted by up to the coplanar tolerance (the far vertices then cross that cut's
    # plane), and two cells touching on two tilted cuts gave two opposite interfaces
    cand = np.concatenate([gp, f.planes[fa], -f.planes[fb]])
    cand = np.concatenate([cand, -cand])  # turned round: cell a in front
    row = np.tile(np.arange(len(fa)), 6)
    err = np.zeros(len(cand))
    vo = j.vert_offsets
    for cell, sign in ((ca, 1.0), (cb, -1.0)):  # cell a behind the plane, cell b in front
        nv = np.diff(vo)[cell[row]]
        r = np.repeat(np.arange(len(cand)), nv)
        dist = sign * (np.einsum("ij,ij->i", cand[r, :3], j.verts[expand_ranges(vo[cell[row]], nv)]) + cand[r, 3])
        np.maximum.at(err, r, dist)
    ukey = np.minimum(ca, cb) * n_cells + np.maximum(ca, cb)
    ucp, cinv = np.unique(ukey, return_inverse=True)
    cinv = cinv.reshape(-1)
    cut_area = np.bincount(cinv, weights=ov, minlength=len(ucp)) if len(ov) else np.zeros(0)
    # per pair the candidate of least error (ties: the largest overlap, then the first)
    o = np.lexsort((-ov[row], err, cinv[row]))
    best = o[np.r_[True, cinv[row[o]][1:] != cinv[row[o]][:-1]]] if len(o) else o
    cut_pairs = np.stack([ca[row[best]], cb[row[best]]], axis=1) if len(ucp) else np.zeros((0, 2), np.int64)
    cut_planes_out = cand[best] if len(ucp) else np.zeros((0, 4))
    return _Interfaces(fa, fb, ov, cut_pairs, cut_planes_out, cut_area)


def _face_parts(mesh, f: _Faces, j: _Joint, cs: _CutSides, scheme: LabelScheme, container_kind, face_contacts,
                cuts: _Interfaces):
    """Parts of every face, sorted by face: boundary triangles, container faces and the cells
    across cuts (both directions); and each face's kind (the parts' common kind or MIXED)."""
    cf, ct, b_ov = face_contacts
    fa, fb, ov = cuts.face_a, cuts.face_b, cuts.overlap
    ctm = (cs.kind == HULL) | (cs.kind == BOX)
    hk = np.unique(np.stack([f.tri_face[ctm], scheme.container_face(j.labels[ctm])], axis=1), axis=0,
                   return_inverse=True)
    h_rows, h_inv = hk[0].reshape(-1, 2), hk[1].reshape(-1)
    h_area = np.bincount(h_inv, weights=j.tri_area[ctm]) if len(h_inv) else np.zeros(0)
    p_face = np.concatenate([cf, h_rows[:, 0], fa, fb])
    p_kind = np.concatenate([np.full(len(cf), BOUNDARY), np.full(len(h_rows), container_kind),
                             np.full(2 * len(fa), CUT)]).astype(np.int8)
    p_ref = np.concatenate([ct, h_rows[:, 1], f.face_cell[fb], f.face_cell[fa]])
    p_area = np.concatenate([b_ov, h_area, ov, ov])
    po = np.argsort(p_face, kind="stable")
    p_face, p_kind, p_ref, p_area = p_face[po], p_kind[po], p_ref[po], p_area[po]
    part_offsets = np.searchsorted(p_face, np.arange(f.n_faces + 1))
    kmin = np.full(f.n_faces, 127, dtype=np.int64)
    kmax = np.full(f.n_faces, -1, dtype=np.int64)
    np.minimum.at(kmin, p_face, p_kind)
    np.maximum.at(kmax, p_face, p_kind)
    face_kind = np.where(kmin == kmax, kmin, MIXED).astype(np.int8)
    is_b = p_kind == BOUNDARY
    part_tet = np.where(is_b, mesh.boundary_tet[np.where(is_b, p_ref, 0)], -1)
    part_local = np.where(is_b, mesh.boundary_local[np.where(is_b, p_ref, 0)], -1)
    return dict(part_offsets=part_offsets, part_kind=p_kind, part_ref=p_ref, part_tet=part_tet,
                part_local=part_local, part_area=p_area), face_kind


def _cell_volumes(j: _Joint, n_cells: int) -> np.ndarray:
    """Volumes about each cell's first vertex (no cancellation far from the origin)."""
    o = j.verts[j.vert_offsets[:-1]][j.tri_cell]
    q = j.verts[j.tris] - o[:, None, :]
    cv = np.einsum("ij,ij->i", np.cross(q[:, 0], q[:, 1]), q[:, 2]) / 6.0
    return np.bincount(j.tri_cell, weights=cv, minlength=n_cells)


def build_convexification(mesh, ext, cells, *, cut_base, n_cuts, seconds, candidates, seed, rejected, stuck, tol,
                          cut_planes, absorbed, snap_tol=None, merged=0):
    """Assemble the Convexification from the cells' labelled triangle meshes (``Piece``s).

    cut_planes: (cuts, 4) the plane of every cut; absorbed: per cut, the labels of the
    faces that lay in its plane; snap_tol: the distance within which the cutting loop
    snapped vertices onto a cutting plane (default: 1e-4 of ``tol``)."""
    if snap_tol is None:
        snap_tol = 1e-4 * tol
    b = ext.n_boundary
    scal = dict(
        n_tets=mesh.n_tets, n_boundary=b, cuts=n_cuts, rejected_cuts=rejected, stuck_cells=stuck, merged_cells=merged,
        seconds=seconds,
        exterior_volume=ext.volume, container_volume=ext.container_volume, mesh_volume=mesh.volume,
        exterior_kind=ext.kind, candidates=candidates, seed=seed,
    )
    if not cells:
        return _empty_result(mesh, ext, **scal)
    n = len(cells)
    scheme = LabelScheme(b, cut_base - b)
    container_kind = HULL if ext.kind == "hull" else BOX
    j = _joint_cells(cells)
    f = _cell_faces(j, n, tol)
    # provenance: labels say which boundary triangles, container faces and cuts a face may
    # touch; the areas are measured geometrically (manifold3d may relabel faces lying in a
    # cutting plane as the cut, so labels alone are not trusted for areas)
    cs = _cut_sides(j.labels, scheme, container_kind, cut_planes, absorbed)
    face_contacts, (c_tri, c_cell, c_area) = _contacts(mesh, ext, j, f, cut_base, absorbed, snap_tol, n)
    cuts = _cut_interfaces(f, cs, j, cut_planes, snap_tol, tol, n)
    parts, face_kind = _face_parts(mesh, f, j, cs, scheme, container_kind, face_contacts, cuts)
    return Convexification(
        verts=j.verts, cell_vert_offsets=j.vert_offsets, cell_face_offsets=f.face_offsets,
        cell_tri_offsets=j.tri_offsets, tris=j.tris, tri_label=j.labels, tri_face=f.tri_face,
        face_loop_offsets=f.loop_offsets, face_loops=f.loops, face_planes=f.planes,
        face_cell=f.face_cell, face_kind=face_kind, face_area=f.area, **parts,
        contact_tri=c_tri, contact_cell=c_cell, contact_area=c_area,
        contact_tet=mesh.boundary_tet[c_tri], contact_local=mesh.boundary_local[c_tri],
        cut_pairs=cuts.cut_pairs, cut_planes=cuts.cut_planes, cut_area=cuts.cut_area,
        container_planes=np.asarray(ext.container_planes, dtype=np.float64),
        cell_volume=_cell_volumes(j, n), **scal,
    )
