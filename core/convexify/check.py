"""Invariants of a convexification, as one reusable check.

``check_convexification(mesh, conv)`` returns the problems it finds (empty when valid):
cells convex and closed, interior-disjoint (manifold3d union volume equals the sum),
volumes adding up to container minus mesh, every boundary triangle not on the container
exactly covered by cells, every face fully accounted for by boundary triangles, the
container and matching cut faces of the cells across it. Its tolerances are its own (an
independent judge of what the construction's tolerances produce).
"""
from __future__ import annotations

import numpy as np

from .contacts import on_container as triangles_on_container
from .result import CUT, Convexification
from ..geometry.convexity import cell_tri_vertex_pairs, cells_beyond
from ..geometry.triangles import triangle_areas
from ..graph import pair_join, expand_ranges

UNIT_RTOL = 1e-9        # face normals are unit length to this
PROBE_RTOL = 1e-6       # a seam probe sits this far (times the diagonal) in front of a triangle
AREA_FLOOR_RTOL = 1e-12  # area differences below this times the diagonal squared are rounding
BALANCE_FACTOR = 10     # area balances hold to this times gtol
CONVEX_RTOL = 1e-6      # vertex uncertainty (times the diagonal) the exact convexity test grants


def _rows(offsets: np.ndarray) -> np.ndarray:
    return np.repeat(np.arange(len(offsets) - 1), np.diff(offsets))


def _loop_geometry(conv: Convexification):
    """Area vector and area of each face loop (3D shoelace), about each cell's first vertex."""
    lo, loops = conv.face_loop_offsets, conv.face_loops
    f_of = _rows(lo)
    nxt = np.arange(len(loops)) + 1
    last = lo[1:] - 1
    nxt[last[lo[1:] > lo[:-1]]] = lo[:-1][lo[1:] > lo[:-1]]
    origin = conv.verts[conv.cell_vert_offsets[:-1]][conv.face_cell][f_of]
    p, q = conv.verts[loops] - origin, conv.verts[loops[nxt]] - origin
    vec = np.zeros((len(lo) - 1, 3))
    np.add.at(vec, f_of, 0.5 * np.cross(p, q))
    return vec, np.linalg.norm(vec, axis=1), f_of


def _box_pairs(lo: np.ndarray, hi: np.ndarray, tol: float):
    """Index pairs (i, j), i != j, of boxes overlapping by more than tol (sweep along x)."""
    order = np.argsort(lo[:, 0], kind="stable")
    xs = lo[order, 0]
    end = np.searchsorted(xs, hi[order, 0] - tol, side="left")
    start = np.arange(len(order)) + 1
    cnt = np.maximum(end - start, 0)
    i = np.repeat(np.arange(len(order)), cnt)
    j = expand_ranges(start, cnt)
    a, b = order[i], order[j]
    ok = np.all((np.minimum(hi[a], hi[b]) - np.maximum(lo[a], lo[b])) > tol, axis=1)
    return a[ok], b[ok]


def _overlapping_pairs(conv: Convexification, vcell: np.ndarray, tol: float):
    verts = conv.verts
    vo = conv.cell_vert_offsets
    lo = np.minimum.reduceat(verts, vo[:-1], axis=0)
    hi = np.maximum.reduceat(verts, vo[:-1], axis=0)
    a, b = _box_pairs(lo, hi, tol)
    if len(a) == 0:
        return []
    separated = np.zeros(len(a), dtype=bool)
    for x, y in ((a, b), (b, a)):  # faces of the first cell against vertices of the second
        pf, f = pair_join(x, conv.face_cell)
        pv, v = pair_join(y[pf], vcell)
        dist = np.einsum("ij,ij->i", conv.face_planes[f[pv], :3], verts[v]) + conv.face_planes[f[pv], 3]
        low = np.full(len(pf), np.inf)
        np.minimum.at(low, pv, dist)
        sep = np.zeros(len(x), dtype=bool)
        np.logical_or.at(sep, pf, low >= -tol)
        separated |= sep
    out = []
    if np.any(~separated):
        import manifold3d

        def cell(c):
            t = conv.tris[conv.cell_tri_offsets[c]:conv.cell_tri_offsets[c + 1]] - vo[c]
            return manifold3d.Manifold(manifold3d.Mesh64(vert_properties=np.array(verts[vo[c]:vo[c + 1]]),
                                                         tri_verts=np.array(t, dtype=np.uint64)))

        for i, j in zip(a[~separated], b[~separated]):  # the few pairs no face plane separates
            vol = (cell(i) ^ cell(j)).volume()
            if vol > tol ** 3 * 1e3:
                out.append((int(i), int(j), vol))
    return out


def hull_defects(conv: Convexification, cells: np.ndarray) -> np.ndarray:
    """Hull volume minus cell volume per cell (0 for a convex cell). A loop over the few cells
    the face-plane test flagged; the exact hull (QuickHull alone drops points near a face)."""
    from ..geometry.hull import convex_hull
    from ..geometry.surfaces import surface_volume

    defect = np.zeros(len(cells))
    for k, c in enumerate(cells):  # the flagged cells only
        try:
            hv, ht = convex_hull(conv.cell_verts(c))
        except ValueError:
            defect[k] = np.inf  # no exact hull of this degenerate cell: reported, not passed
            continue
        defect[k] = (surface_volume(hv, ht) if len(ht) else 0.0) - conv.cell_volume[c]
    return defect


def overlap_volume(mesh) -> float:
    """Space covered by more than one tet (a folded input mesh), from an exact union of the
    tets around each folded face; 0 for a valid mesh. The exterior can only be the container
    minus the union of the tets, so the volume sums are checked against that."""
    import manifold3d

    from .exterior import folded_faces

    pairs = folded_faces(mesh)
    if not len(pairs):
        return 0.0
    near = np.unique(pairs)
    near = np.unique(np.concatenate([near, mesh.neighbors[near].ravel()]))
    near = near[near >= 0]
    tets = [manifold3d.Manifold.hull_points(np.ascontiguousarray(mesh.points[t], dtype=np.float64))
            for t in mesh.tets[near]]  # a loop over the few tets around the folds
    union = manifold3d.Manifold.batch_boolean(tets, manifold3d.OpType.Add)
    return float(mesh.volumes[near].sum() - union.volume())


def hull_depths(conv: Convexification, cells: np.ndarray) -> np.ndarray:
    """``hull_gap`` of each of the given cells (a loop over the few flagged cells)."""
    from ..geometry.hull import hull_gap

    return np.array([hull_gap(conv.cell_verts(c), conv.cell_triangles(c)) for c in cells])


def container_volume(mesh, kind: str) -> float:
    if kind == "hull":
        return float(mesh.hull_volume)
    ext = mesh.bounds[1] - mesh.bounds[0]
    return float(np.prod(ext))


def _check_convex(conv, scale) -> list[str]:
    """Every cell convex by the exact test (``geometry.convexity``): no vertex beyond any of
    its triangles' planes by more than moving vertices ``CONVEX_RTOL`` of the diagonal could
    explain, decided exactly. A failure reports its size: hull volume minus cell volume."""
    bad = np.flatnonzero(cells_beyond(conv.verts, conv.tris, conv.cell_vert_offsets, conv.cell_tri_offsets,
                                      CONVEX_RTOL * scale))
    if not len(bad):
        return []
    defect = hull_defects(conv, bad)  # the few failing cells
    rel = defect / np.maximum(conv.cell_volume[bad], 1e-300)
    return [f"{len(bad)} cells are not convex (hull volume exceeding the cell's by up to {defect.max():.3g}, "
            f"{rel.max():.3g} of the cell's volume)"]


def _check_faces(conv, tol, scale, gtol):
    """Face loops planar and turning the way their normals say; cells closed. Returns
    (problems, loop area vectors, loop areas)."""
    problems = []
    verts, planes, n = conv.verts, conv.face_planes, conv.n_cells
    vec, area, f_of = _loop_geometry(conv)
    ld = np.einsum("ij,ij->i", planes[f_of, :3], verts[conv.face_loops]) + planes[f_of, 3]
    if np.any(np.abs(ld) > tol):
        problems.append(f"{len(np.unique(f_of[np.abs(ld) > tol]))} face loops are not planar")
    facing = np.einsum("ij,ij->i", vec, planes[:, :3])
    if np.any(facing < -tol * scale):
        problems.append(f"{int(np.sum(facing < -tol * scale))} face planes point into their cells")
    # closed: the face area vectors of each cell sum to zero
    closure = np.zeros((n, 3))
    np.add.at(closure, conv.face_cell, vec)
    cell_area = np.bincount(conv.face_cell, weights=area, minlength=n)
    open_ = np.linalg.norm(closure, axis=1) > gtol * BALANCE_FACTOR * cell_area
    if np.any(open_):
        problems.append(f"{int(np.sum(open_))} cells are not closed")
    return problems, area


def _check_volumes(conv, area, want, cvol, rtol) -> list[str]:
    """Cell volumes from the face loops (divergence theorem) against container minus mesh."""
    problems = []
    planes, n = conv.face_planes, conv.n_cells
    origin = conv.verts[conv.cell_vert_offsets[:-1]][conv.face_cell]
    h = -(planes[:, 3] + np.einsum("ij,ij->i", planes[:, :3], origin))
    vol = np.bincount(conv.face_cell, weights=area * h / 3.0, minlength=n)
    if np.any(vol <= 0):
        problems.append(f"{int(np.sum(vol <= 0))} cells have no volume")
    if abs(vol.sum() - want) > rtol * cvol:
        problems.append(f"cell volumes sum to {vol.sum():.12g}, container minus mesh is {want:.12g}")
    if abs(conv.exterior_volume - want) > rtol * cvol:
        problems.append(f"stored exterior volume {conv.exterior_volume:.12g} != {want:.12g}")
    return problems


def _check_coverage(mesh, conv, scale, gtol) -> list[str]:
    """Every boundary triangle off the container covered exactly; none on it touched."""
    problems = []
    tri_area = triangle_areas(mesh.points, mesh.boundary_faces)
    covered = np.bincount(conv.contact_tri, weights=conv.contact_area, minlength=len(tri_area))
    # lying in a container plane to rounding, not merely close to it: nothing is beyond it
    on_container = triangles_on_container(mesh.points, mesh.boundary_faces, conv.container_planes, scale)
    # seam faces: an uncovered boundary triangle with solid in front of it (an unwelded
    # seam, the other side's triangles overlapping it) is inside, not on the surface
    seam = np.zeros(len(tri_area), dtype=bool)
    cand = np.flatnonzero(~on_container & (covered == 0))
    if len(cand):
        from ..geometry.surfaces import winding_number

        probe = mesh.points[mesh.boundary_faces[cand]].mean(axis=1) + PROBE_RTOL * scale * mesh.boundary_normals[cand]
        wn = np.array([winding_number(mesh.points, mesh.boundary_faces, p) for p in probe])  # few probes
        seam[cand] = wn > 0.5
    need = ~on_container & ~seam
    off = np.abs(covered - tri_area) > gtol * BALANCE_FACTOR * tri_area + AREA_FLOOR_RTOL * scale * scale
    if np.any(off & need):
        problems.append(f"{int(np.sum(off & need))} boundary triangles are not exactly covered by cells")
    if np.any((covered > 0) & on_container):
        problems.append(f"{int(np.sum((covered > 0) & on_container))} triangles on the container touch cells")
    return problems


def _check_parts(conv, area, vcell, tol, scale, gtol) -> list[str]:
    """Every face's parts add up to its area; cut faces matched across with equal areas;
    cut_pairs complete and their planes separating the pairs."""
    problems = []
    n, verts = conv.n_cells, conv.verts
    parts = np.bincount(_rows(conv.part_offsets), weights=conv.part_area, minlength=len(area))
    unbal = np.abs(parts - area) > gtol * BALANCE_FACTOR * area + AREA_FLOOR_RTOL * scale * scale
    if np.any(unbal):
        problems.append(f"{int(np.sum(unbal))} faces are not fully covered by boundary, container or cut faces")
    # cut faces match across: pairs listed both ways with the same area, planes opposite
    pf = _rows(conv.part_offsets)
    cutm = conv.part_kind == CUT
    mine = conv.face_cell[pf[cutm]] * n + conv.part_ref[cutm]
    theirs = conv.part_ref[cutm] * n + conv.face_cell[pf[cutm]]
    a_m = np.bincount(np.unique(mine, return_inverse=True)[1].reshape(-1), weights=conv.part_area[cutm]) if cutm.any() else np.zeros(0)
    um, ut = np.unique(mine), np.unique(theirs)
    if not np.array_equal(um, ut):
        problems.append("cut faces are not matched by faces of the cells on the other side")
    elif cutm.any():
        a_t = np.bincount(np.unique(theirs, return_inverse=True)[1].reshape(-1), weights=conv.part_area[cutm])
        if np.any(np.abs(a_m - a_t) > gtol * BALANCE_FACTOR * np.maximum(a_m, a_t)):
            problems.append("cut face areas differ on the two sides")
    pair_keys = np.sort(conv.cut_pairs, axis=1)
    n_pairs = len(np.unique(pair_keys[:, 0] * n + pair_keys[:, 1]))
    if n_pairs * 2 != len(um):
        problems.append("cut_pairs do not list every pair of cells sharing a cut face")
    if n_pairs != len(pair_keys):  # listed both ways, the two interfaces cycle for every view
        problems.append(f"{len(pair_keys) - n_pairs} cut pairs are listed more than once")
    if len(conv.cut_pairs):
        ca, cb = conv.cut_pairs[:, 0], conv.cut_pairs[:, 1]
        # the plane separates the pair: cell a behind it, cell b in front
        va = pair_join(ca, vcell)
        sa = np.einsum("ij,ij->i", conv.cut_planes[va[0], :3], verts[va[1]]) + conv.cut_planes[va[0], 3]
        vb = pair_join(cb, vcell)
        sb = np.einsum("ij,ij->i", conv.cut_planes[vb[0], :3], verts[vb[1]]) + conv.cut_planes[vb[0], 3]
        if np.any(sa > tol) or np.any(sb < -tol):
            problems.append("cut_planes do not separate their pairs (normal must point from pair[0] to pair[1])")
    if np.any(conv.contact_area <= 0) or np.any(conv.cut_area <= 0):
        problems.append("interfaces with non-positive area")
    return problems


def check_convexification(mesh, conv: Convexification, rtol: float = 1e-9, gtol: float = 1e-5) -> list[str]:
    """Problems found in ``conv`` as a convexification of ``mesh`` (empty list: valid).

    rtol: relative tolerance of the volume sums; gtol: geometric tolerance relative to
    the mesh diagonal (convexity, planarity) and relative tolerance of area balances.
    """
    from .cutting import local_mesh

    # judged in the mesh's local frame: far from the origin, file coordinates cancel
    mesh, frame = local_mesh(mesh)
    conv = conv.in_frame(frame, to_file=False)
    problems: list[str] = []
    scale = float(np.linalg.norm(mesh.bounds[1] - mesh.bounds[0]))
    tol = gtol * scale
    cvol = container_volume(mesh, conv.exterior_kind)
    want = cvol - (mesh.volume - overlap_volume(mesh))

    if conv.n_cells == 0:
        if want > rtol * cvol:
            problems.append(f"no cells but the exterior volume is {want:.6g}")
        return problems

    nrm = np.linalg.norm(conv.face_planes[:, :3], axis=1)
    if np.any(np.abs(nrm - 1) > UNIT_RTOL):
        problems.append(f"{int(np.sum(np.abs(nrm - 1) > UNIT_RTOL))} face normals are not unit length")
    vcell = _rows(conv.cell_vert_offsets)
    problems += _check_convex(conv, scale)
    face_problems, area = _check_faces(conv, tol, scale, gtol)
    problems += face_problems
    problems += _check_volumes(conv, area, want, cvol, rtol)
    # interior-disjoint: every pair of cells with overlapping boxes is separated by a face
    # plane of one of them; the rare pair that is not gets an exact manifold3d intersection
    overlap = _overlapping_pairs(conv, vcell, tol)
    if len(overlap):
        problems.append(f"{len(overlap)} pairs of cells overlap (largest shared volume "
                        f"{max(v for _, _, v in overlap):.3g})")
    problems += _check_coverage(mesh, conv, scale, gtol)
    problems += _check_parts(conv, area, vcell, tol, scale, gtol)
    return problems


# ---- exact convexity --------------------------------------------------------------
# Shewchuk's static error bound of orient3d evaluated in float64 on differences: a
# determinant larger than this times its permanent has the sign it shows.
ORIENT3D_ERRBOUND = (7.0 + 56.0 * np.finfo(float).eps) * np.finfo(float).eps
VERTEX_ULPS = 4  # how far (in ulps of the largest coordinate) a constructed vertex may sit off its planes


def _orient_rows(a, b, c, p):
    """(det, bound): det((a-p), (b-p), (c-p)) per row (> 0: p in front of the outward
    triangle a, b, c) and the float64 error bound of that evaluation."""
    ad, bd, cd = a - p, b - p, c - p
    bxc = np.cross(bd, cd)
    det = np.einsum("ij,ij->i", ad, bxc)
    ab = np.abs
    perm = (ab(ad[:, 0]) * (ab(bd[:, 1] * cd[:, 2]) + ab(bd[:, 2] * cd[:, 1]))
            + ab(ad[:, 1]) * (ab(bd[:, 2] * cd[:, 0]) + ab(bd[:, 0] * cd[:, 2]))
            + ab(ad[:, 2]) * (ab(bd[:, 0] * cd[:, 1]) + ab(bd[:, 1] * cd[:, 0])))
    return -det, ORIENT3D_ERRBOUND * perm


def convexity_violations(conv: Convexification, frame=None):
    """Per cell, the largest distance (in the frame's units) by which one of its vertices is
    certainly in front of one of its triangles' planes: the orientation exceeds the float64
    error bound of its evaluation plus ``VERTEX_ULPS`` ulps of the coordinates (the rounding
    of a vertex constructed on a cut plane), so rounding cannot have made it.
    0 for a cell that is convex as stored, up to rounding. ``frame``: a ``LocalFrame`` to
    evaluate in (file coordinates far from 0 cancel); None evaluates as stored."""
    verts = conv.verts if frame is None else frame.to_local(conv.verts)
    # vertices made by a cut are rounded to float64: up to a few ulps off the planes they lie on
    slack = VERTEX_ULPS * float(np.spacing(np.abs(verts).max())) if len(verts) else 0.0
    out = np.zeros(conv.n_cells)
    for tt, vv, cell in cell_tri_vertex_pairs(conv.cell_vert_offsets, conv.cell_tri_offsets, 2_000_000):
        tri = conv.tris[tt]
        det, bound = _orient_rows(verts[tri[:, 0]], verts[tri[:, 1]], verts[tri[:, 2]], verts[vv])
        area2 = np.linalg.norm(np.cross(verts[tri[:, 1]] - verts[tri[:, 0]], verts[tri[:, 2]] - verts[tri[:, 0]]), axis=1)
        dist = np.where(det > bound + area2 * slack, det / np.maximum(area2, 1e-300), 0.0)
        np.maximum.at(out, cell, dist)
    return out


def nonconvex_summary(mesh, conv: Convexification, rel_volume: float = 1e-3, abs_volume_rtol: float = 1e-9) -> dict:
    """Non-convex cells of ``conv`` two ways, in the mesh's local frame: ``exact``, cells
    with a vertex certainly in front of one of their triangles' planes (beyond the float64
    error bound: ``convexity_violations``), with the deepest such vertex relative to the
    diagonal (``max_depth``); and ``hull_excess``, cells whose exact convex hull exceeds
    them by more than ``rel_volume`` of their volume and ``abs_volume_rtol`` of the
    diagonal cubed (what a glTF consumer that takes hulls would see); ``beyond_delta``, cells
    failing the exact test with the vertex uncertainty ``CONVEX_RTOL`` of the diagonal
    (the checker's test: what the construction guarantees)."""
    if conv.n_cells == 0:
        return {"exact": 0, "max_depth": 0.0, "hull_excess": 0, "beyond_delta": 0}
    from .cutting import local_mesh

    local, frame = local_mesh(mesh)
    lc = conv.in_frame(frame, to_file=False)
    scale = float(np.linalg.norm(local.bounds[1] - local.bounds[0]))
    depth = convexity_violations(lc)
    bad = np.flatnonzero(depth > 0)
    defect = hull_defects(lc, bad) if len(bad) else np.zeros(0)
    excess = (defect > rel_volume * lc.cell_volume[bad]) & (defect > abs_volume_rtol * scale ** 3)
    beyond = cells_beyond(lc.verts, lc.tris, lc.cell_vert_offsets, lc.cell_tri_offsets, CONVEX_RTOL * scale)
    return {"exact": int(len(bad)), "max_depth": float(depth.max() / scale), "hull_excess": int(excess.sum()),
            "beyond_delta": int(beyond.sum())}
