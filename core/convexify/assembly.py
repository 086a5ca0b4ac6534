"""The convexification result: convex imaginary cells with planar faces and provenance.

Built from the labelled triangle meshes the cutting loop leaves (one closed convex mesh per
cell). Faces are planar discs of a cell's triangles (``planar_faces``); every face lists its
parts: the mesh boundary triangles it covers (BOUNDARY), the cells across it (CUT) or the
hull/box face it lies on (HULL/BOX). A face that mixes kinds (a cut plane through a
boundary triangle) has kind MIXED and several parts.
"""
from __future__ import annotations
import numpy as np
from .contacts import boundary_contacts
from .labels import INTERNAL_LABEL
from ..geometry.triangles import triangle_planes
from .faces import boundary_loops, face_planes, planar_faces
from .result import BOUNDARY, BOX, CUT, HULL, MIXED, Convexification, _empty_result
from ..geometry.polygons import convex_overlap_area, plane_basis
from ..graph import pair_join




def build_convexification(mesh, ext, cells, *, cut_base, n_cuts, seconds, candidates, seed, rejected, stuck, tol,
                          cut_planes, absorbed, snap_tol=None, merged=0):
    """Assemble the Convexification from the cells' labelled triangle meshes. ``snap_tol``:
    the distance within which the cutting loop snapped vertices onto a cutting plane."""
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
    nv = np.array([len(c[0]) for c in cells])
    nt = np.array([len(c[1]) for c in cells])
    vo = np.concatenate([[0], np.cumsum(nv)])
    to = np.concatenate([[0], np.cumsum(nt)])
    verts = np.concatenate([c[0] for c in cells])
    tris = np.concatenate([c[1] for c in cells]) + np.repeat(vo[:-1], nt)[:, None]
    labels = np.concatenate([c[2] for c in cells])
    tri_cell = np.repeat(np.arange(len(cells)), nt)
    tn, td, tarea = triangle_planes(verts, tris)

    # faces: planar discs of each cell's triangles; labels are seed triangles, so the
    # faces come sorted by cell
    lab = planar_faces(verts, tris, tol)
    _, tri_face = np.unique(lab, return_inverse=True)
    nf = int(tri_face.max()) + 1
    lo, face_loops, simple = boundary_loops(tris, tri_face.reshape(-1), nf, len(verts))
    if not simple.all():
        # planar_faces grows discs, so this is a safety net: a face whose boundary is not
        # one simple cycle is split into its triangles, each with its own exact loop
        lab = np.where(simple[tri_face.reshape(-1)], lab, np.arange(len(tris)))
        _, tri_face = np.unique(lab, return_inverse=True)
        nf = int(tri_face.max()) + 1
        lo, face_loops, simple = boundary_loops(tris, tri_face.reshape(-1), nf, len(verts))
    tri_face = tri_face.reshape(-1)
    face_cell = np.zeros(nf, dtype=np.int64)
    face_cell[tri_face] = tri_cell
    fo = np.searchsorted(face_cell, np.arange(len(cells) + 1))
    face_area = np.bincount(tri_face, weights=tarea, minlength=nf)
    centre = np.add.reduceat(verts, vo[:-1], axis=0) / nv[:, None]
    planes = face_planes(verts, tris, tri_face, nf, verts[vo[:-1]][tri_cell], centre[tri_cell])
    fn = planes[:, :3]

    # provenance: labels say which boundary triangles, container faces and cuts a face may
    # touch; the areas are measured geometrically (manifold3d may relabel faces lying in a
    # cutting plane as the cut, so labels alone are not trusted for areas)
    from ..graph import connected_components

    kind = np.where(labels < b, BOUNDARY, np.where(labels < cut_base, HULL if ext.kind == "hull" else BOX, CUT))
    n_cut_ids = len(cut_planes)
    cut_id = np.where(kind == CUT, (labels - cut_base) // 2, 0)
    ab_c = np.repeat(np.arange(n_cut_ids), [len(x) for x in absorbed]) if n_cut_ids else np.zeros(0, np.int64)
    ab_l = np.concatenate(absorbed).astype(np.int64) if n_cut_ids else np.zeros(0, np.int64)
    # cuts through faces of earlier coplanar cuts share their plane: one group
    m_cut = (ab_l >= cut_base) & (ab_l < INTERNAL_LABEL)
    group = connected_components(n_cut_ids, ab_c[m_cut], (ab_l[m_cut] - cut_base) // 2)
    tri_group = np.where(kind == CUT, group[cut_id] if n_cut_ids else 0, -1)
    cm = kind == CUT
    # side of each cut triangle in its group's frame: the label's parity says below (odd) or
    # above (even) its own cut's plane, whose normal may be opposite the group's
    gn = cut_planes[:, :3] if n_cut_ids else np.zeros((0, 3))  # group id = a member cut id
    below_c = (labels[cm] - cut_base) % 2 == 1
    same = np.einsum("ij,ij->i", cut_planes[cut_id[cm], :3], gn[tri_group[cm]]) > 0 if cm.any() else np.zeros(0, bool)

    # boundary contacts: labelled pieces, plus a geometric fill where labels fall short
    ck, b_ov = boundary_contacts(mesh, verts, tris, labels, tri_face, b, cut_base, cut_planes,
                                 ext.container_planes, ext.scale, snap_tol)
    cf, ct = ck[:, 0], ck[:, 1]
    keep = b_ov > 1e-9 * face_area[cf]
    cf, ct, b_ov = cf[keep], ct[keep], b_ov[keep]
    key = ct * len(cells) + face_cell[cf]
    ukey, inv = np.unique(key, return_inverse=True)
    c_area = np.bincount(inv.reshape(-1), weights=b_ov) if len(b_ov) else np.zeros(0)
    c_tri, c_cell = ukey // len(cells), ukey % len(cells)

    # cut interfaces: faces in the same cut plane group with opposite normals. Two sides of
    # the same cut are pieces of one polygon in one plane. Across different cuts of a group
    # the planes coincide only where a cut absorbed an earlier one's face; elsewhere they may
    # be a tolerance apart with thin wedge cells between them, so such a pair counts only
    # when each face lies on the other's plane up to the snapping.
    fgsc = np.unique(np.stack([tri_face[cm], tri_group[cm], (below_c == same).astype(np.int64), cut_id[cm]],
                              axis=1), axis=0).reshape(-1, 4)
    # a face belongs to a cut only when it lies in that plane: a sliver labelled with a cut
    # may have joined a face of another plane (planar_faces gives slivers to a neighbour)
    if len(fgsc):
        fgsc = fgsc[np.abs(np.einsum("ij,ij->i", fn[fgsc[:, 0]], cut_planes[fgsc[:, 3], :3])) > 1 - 1e-6]
    below, above = fgsc[fgsc[:, 2] == 1], fgsc[fgsc[:, 2] == 0]
    ia, ib = pair_join(below[:, 1], above[:, 1])
    fa, fb, ida, idb, grp_ab = below[ia, 0], above[ib, 0], below[ia, 3], above[ib, 3], below[ia, 1]
    ok = face_cell[fa] != face_cell[fb]
    fa, fb, ida, idb, grp_ab = fa[ok], fb[ok], ida[ok], idb[ok], grp_ab[ok]
    other = ida != idb
    if other.any():
        near = np.ones(len(fa), dtype=bool)
        for f_, id_ in ((fb, ida), (fa, idb)):  # each face against the other's cut plane
            cnt = lo[f_[other] + 1] - lo[f_[other]]
            row = np.repeat(np.arange(int(other.sum())), cnt)
            flat = np.repeat(lo[f_[other]], cnt) + (np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt))
            pl = cut_planes[id_[other]][row]
            dv = np.abs(np.einsum("ij,ij->i", verts[face_loops[flat]], pl[:, :3]) + pl[:, 3])
            far = np.zeros(int(other.sum()))
            np.maximum.at(far, row, dv)
            near[np.flatnonzero(other)] &= far <= 4 * snap_tol
        fa, fb, ida, idb, grp_ab, other = fa[near], fb[near], ida[near], idb[near], grp_ab[near], other[near]
    # each row's overlap from the triangles of fa in cut ida against those of fb in cut idb:
    # a face joining parts of two nearly coplanar cuts touches other cells with each part,
    # so whole face polygons would count the cells across one part on the other part too.
    # Measured in the plane of cut ida (a sliver's own plane is noise), its normal turned to
    # the group's: from the face below (fa) to the face above (fb).
    gp = cut_planes[ida] if len(ida) else np.zeros((0, 4))
    gp = gp * np.where(np.einsum("ij,ij->i", gp[:, :3], gn[grp_ab]) < 0, -1.0, 1.0)[:, None]
    ctri = np.flatnonzero(cm)
    tkey = tri_face[ctri] * max(n_cut_ids, 1) + cut_id[ctri]
    o = np.argsort(tkey, kind="stable")
    ctri, tkey = ctri[o], tkey[o]
    ka, kb = fa * max(n_cut_ids, 1) + ida, fb * max(n_cut_ids, 1) + idb
    sa, sb = np.searchsorted(tkey, ka), np.searchsorted(tkey, kb)
    na, nb = np.searchsorted(tkey, ka, side="right") - sa, np.searchsorted(tkey, kb, side="right") - sb
    cnt = na * nb
    row = np.repeat(np.arange(len(fa)), cnt)
    within = np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    ta, tb = ctri[sa[row] + within // nb[row]], ctri[sb[row] + within % nb[row]]
    # only triangle pairs whose boxes meet can overlap (most pairs of two big faces do not)
    tlo, thi = verts[tris].min(axis=1), verts[tris].max(axis=1)
    meet = np.all((np.minimum(thi[ta], thi[tb]) - np.maximum(tlo[ta], tlo[tb])) >= -tol, axis=1)
    row, ta, tb = row[meet], ta[meet], tb[meet]
    gu, gw = plane_basis(gp[row, :3]) if len(row) else (np.zeros((0, 3)), np.zeros((0, 3)))
    org = -gp[row, 3:4] * gp[row, :3]

    def _in_plane(t):
        rel = verts[tris[t]] - org[:, None, :]
        return np.stack([np.einsum("rkj,rj->rk", rel, gu), np.einsum("rkj,rj->rk", rel, gw)], axis=-1)

    ov_row = np.bincount(row, weights=convex_overlap_area(_in_plane(ta), _in_plane(tb)), minlength=len(fa))
    # one row per face pair: areas summed over its cut combinations (disjoint triangle sets),
    # the plane from a shared cut where there is one (it is the pair's plane exactly)
    o = np.lexsort((other, fb, fa))
    fa, fb, gp, ov_row = fa[o], fb[o], gp[o], ov_row[o]
    first = np.r_[True, (fa[1:] != fa[:-1]) | (fb[1:] != fb[:-1])] if len(fa) else np.zeros(0, bool)
    ov = np.add.reduceat(ov_row, np.flatnonzero(first)) if len(fa) else np.zeros(0)
    fa, fb, gp = fa[first], fb[first], gp[first]
    keep = ov > 1e-9 * np.minimum(face_area[fa], face_area[fb])
    fa, fb, ov, gp = fa[keep], fb[keep], ov[keep], gp[keep]
    ca, cb = face_cell[fa], face_cell[fb]
    ckey = ca * len(cells) + cb
    ucp, cfirst, cinv = np.unique(ckey, return_index=True, return_inverse=True)
    cut_area = np.bincount(cinv.reshape(-1), weights=ov) if len(ov) else np.zeros(0)
    cut_pairs = np.stack([ucp // len(cells), ucp % len(cells)], axis=1) if len(ucp) else np.zeros((0, 2), np.int64)
    cut_planes_out = gp[cfirst] if len(ucp) else np.zeros((0, 4))

    # face parts: boundary, container, cut (both directions)
    ctm = (kind == HULL) | (kind == BOX)
    hk = np.unique(np.stack([tri_face[ctm], labels[ctm] - b], axis=1), axis=0, return_inverse=True)
    h_rows, h_inv = hk[0].reshape(-1, 2), hk[1].reshape(-1)
    h_area = np.bincount(h_inv, weights=tarea[ctm]) if len(h_inv) else np.zeros(0)
    p_face = np.concatenate([cf, h_rows[:, 0], fa, fb])
    p_kind = np.concatenate([np.full(len(cf), BOUNDARY), np.full(len(h_rows), HULL if ext.kind == "hull" else BOX),
                             np.full(2 * len(fa), CUT)]).astype(np.int8)
    p_ref = np.concatenate([ct, h_rows[:, 1], face_cell[fb], face_cell[fa]])
    p_area = np.concatenate([b_ov, h_area, ov, ov])
    po = np.argsort(p_face, kind="stable")
    p_face, p_kind, p_ref, p_area = p_face[po], p_kind[po], p_ref[po], p_area[po]
    part_offsets = np.searchsorted(p_face, np.arange(nf + 1))
    # face kind: the parts' common kind, or MIXED
    kmin = np.full(nf, 127, dtype=np.int64)
    kmax = np.full(nf, -1, dtype=np.int64)
    np.minimum.at(kmin, p_face, p_kind)
    np.maximum.at(kmax, p_face, p_kind)
    face_kind = np.where(kmin == kmax, kmin, MIXED).astype(np.int8)
    is_b = p_kind == BOUNDARY
    part_tet = np.where(is_b, mesh.boundary_tet[np.where(is_b, p_ref, 0)], -1)
    part_local = np.where(is_b, mesh.boundary_local[np.where(is_b, p_ref, 0)], -1)

    # volumes about each cell's first vertex (no cancellation far from the origin)
    o = verts[vo[:-1]][tri_cell]
    q = verts[tris] - o[:, None, :]
    cv = np.einsum("ij,ij->i", np.cross(q[:, 0], q[:, 1]), q[:, 2]) / 6.0
    return Convexification(
        verts=verts, cell_vert_offsets=vo, cell_face_offsets=fo, cell_tri_offsets=to, tris=tris,
        tri_label=labels, tri_face=tri_face, face_loop_offsets=lo, face_loops=face_loops, face_planes=planes,
        face_cell=face_cell, face_kind=face_kind, face_area=face_area, part_offsets=part_offsets,
        part_kind=p_kind, part_ref=p_ref, part_tet=part_tet, part_local=part_local, part_area=p_area,
        contact_tri=c_tri, contact_cell=c_cell, contact_area=c_area,
        contact_tet=mesh.boundary_tet[c_tri], contact_local=mesh.boundary_local[c_tri],
        cut_pairs=cut_pairs, cut_planes=cut_planes_out, cut_area=cut_area,
        container_planes=np.asarray(ext.container_planes, dtype=np.float64),
        cell_volume=np.bincount(tri_cell, weights=cv, minlength=len(cells)), **scal,
    )
