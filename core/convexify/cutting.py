"""Convexification (paper section 6): split the exterior volume into convex imaginary cells.

Pieces of the exterior are kept on a stack. A piece without reflex edges is a cell. Otherwise
k random triangles bordering a reflex edge propose their planes; the plane crossing the fewest
triangles (with a bonus for reflex edges lying in it, and after every plane that splits no
reflex edge) that cuts the piece into two non-empty parts, each with strictly fewer reflex
edges, splits the piece with manifold3d; the connected components of both halves go back
on the stack. Slivers a cut leaves are kept and, with cells thinner than the tolerance,
merged into a neighbour at the end (``merge_cells``). Vertices within ``eps`` of the
plane are snapped onto it first. The reflex count falls strictly along every path of the
split tree, so the loop ends.
"""
from __future__ import annotations
import time
from dataclasses import dataclass, field, replace
import numpy as np
from .cut_selection import convexity_violators, reflex_edges, score_planes
from ..geometry.hull import hull_gap
from .merging import merge_convex_neighbours, merge_thin_cells
from .exterior import Exterior, exterior_volume
from .labels import BEHIND, FRONT, LabelScheme, Piece
from ..geometry.manifold_io import group_shells, to_manifold
from ..geometry.surfaces import concatenate_pieces, hole_triangles, surface_volume
from ..geometry.tolerance import (HULL_EXCESS_RATIO, HULL_EXCESS_RTOL, REFLEX_RTOL, SNAP_RTOL,  # noqa: F401 (re-exported)
                                  STRICT_RATIO, TINY, VOLUME_RTOL, Tolerance)
from ..geometry.triangles import triangle_planes
from ..geometry.convexity import cells_beyond, surface_violations
from .result import Convexification
from .assembly import build_convexification
from ..mesh.tetmesh import TetMesh
from ..geometry.frame import RESOLUTION_RTOL, LocalFrame
from ..errors import MeshError
from .result import ConvexifyCancelled


MAX_STALL = 2        # cuts along one branch that may leave a piece's reflex count unchanged


BRUTE_MAX_TRIS = 5000  # pieces up to this size get the brute-force convexity check


HULL_GAP_MAX_TRIS = 600  # smaller pieces with violators ask their hull whether they are convex


EXTRA_TRIES = 16     # candidates tried beyond the k sampled when none of those is accepted


LAST_RESORT_CUTS = 64  # cuts of one stuck piece by its own planes in the repair pass
LAST_RESORT_TRIES = 256  # planes tried in all for one stuck piece (a bound on its cost)


LAZY_SPLITS = True   # one split for most cuts; False: both splits up front, as before (bench/convexify.py --splits)


FLAP_AREA_RATIO = 1e8  # an in-plane triangle larger than this times snap^2 is a real face, not debris
PARALLEL_NORM = 1e-9   # |z x n| below this: n is along z (unit vectors)
DEGENERATE_NORM = 1e-12  # |n1 - n2| below this: the two unit normals agree, no bisector
ELONGATION_MIN_LENGTH = 0.02  # the splits for sorting cut only cells longer than this (of the mesh's scale):
                              # a shorter one ties only nearby faces, and a dust needle would be
                              # halved about log2(length / width) times (fea_bracket: 19 min, unfinished)


@dataclass(frozen=True)
class CutSettings:
    """What every cut of one run needs: tol (reflex/convexity distance), eps (snap
    distance), min_vol (pieces at most this big are slivers), radius (half-space boxes
    reach beyond every piece), the label scheme and, in the repair pass, delta (the vertex
    uncertainty of the exact convexity test that decides when a piece is a cell)."""

    tol: float
    eps: float
    min_vol: float
    radius: float
    labels: LabelScheme
    delta: float | None = None  # set in the repair pass: pieces are judged by the exact test


def _components(man, label: int, min_vol: float):
    """(pieces, slivers): the connected pieces of a manifold, split at ``min_vol``. Slivers
    are too small to cut further but are exterior volume all the same: the caller keeps
    them (merged into a neighbouring cell at the end) so no volume and no boundary area is lost."""
    shells, vols = group_shells(man, label, 0.0, volumes=True)
    return [s for s, v in zip(shells, vols) if v > min_vol], [s for s, v in zip(shells, vols) if v <= min_vol]


def _halfspace_box(n, d, center, radius):
    """A box of manifold3d covering {n.x + d >= 0} near ``center`` (face exactly on the plane)."""
    import manifold3d

    r = float(radius)
    box = manifold3d.Manifold.cube([2 * r, 2 * r, r]).translate([-r, -r, 0.0])  # z >= 0 side
    z = np.array([0.0, 0.0, 1.0])
    u = np.cross(z, n)
    if np.linalg.norm(u) < PARALLEL_NORM:
        u = np.array([1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    w = np.cross(n, u)
    rot = np.column_stack([u, w, n])  # maps z to n
    origin = center - (center @ n + d) * n  # project the centre onto the plane
    return box.transform(np.column_stack([rot, origin]))


def _split_variants(man, n, d, center, radius, shift=0.0):
    """(front, behind) splits of a manifold by the plane, in several constructions: their
    symbolic perturbation treats faces lying in the plane differently, and one that keeps
    every such face on its correct side is needed (checked by the caller). Made lazily: the
    first split's two sides are nearly always right, and each further construction costs
    another split or a boolean; a side made once is yielded again as the same object."""
    # f0 and b1 come from intersections, f1 and b0 from subtractions, which drop faces
    # lying in the plane when they face the other side. f0 is taken first, one split
    # instead of two, only when not even a small such face is left in it (strict)
    f0, b0 = man.split_by_plane(n.tolist(), float(-d))
    if LAZY_SPLITS:
        yield f0, b0, True
    b1, f1 = man.split_by_plane((-n).tolist(), float(d))
    yield f1, b0, False
    yield f0, b0, False
    yield f1, b1, False
    box_b = _halfspace_box(-n, -d, center, radius)
    yield man - box_b, man ^ box_b, False
    box_f = _halfspace_box(n, d, center, radius)
    yield man ^ box_f, man - box_f, False
    if shift > 0:  # last resort: it leaves ulp-wide slivers for manifold3d to clean up
        yield (*man.split_by_plane(n.tolist(), float(-d + shift)), False)


class _Side:
    """One side of a split, judged once however many pairs it appears in: its pieces and
    slivers, its pieces' measures, and whether its faces in the plane face the right way
    (plainly, or strictly: counting even small such faces)."""

    def __init__(self, man, label, n, d, facing, cfg):
        self.man = man  # kept: its id() is the memo's key
        empty = man.is_empty()
        self.kids, self.slivers = ([], []) if empty else _components(man, label, cfg.min_vol)
        self.volume = 0.0 if empty else man.volume()  # kids and slivers together
        self._args = (n, d, cfg.eps, facing)
        self._ok, self._counts, self._cfg = {}, None, cfg

    def ok(self, strict: bool = False) -> bool:
        if strict not in self._ok:
            self._ok[strict] = _side_ok(self.kids, *self._args, 1.0 if strict else FLAP_AREA_RATIO)
        return self._ok[strict]

    @property
    def counts(self) -> list:
        if self._counts is None:
            self._counts = [_measure(kid.verts, kid.tris, self._cfg.tol, self._cfg.delta) for kid in self.kids]
        return self._counts


def _side_ok(kids, n, d, eps, facing, area_ratio=FLAP_AREA_RATIO):
    """No triangle of these children lies in the plane facing the wrong way (a zero-volume
    flap left by a coplanar face put on the wrong side); only triangles larger than
    ``area_ratio`` eps^2 count (smaller ones along the cut line have noisy normals)."""
    for v, t, _ in kids:
        dist = np.abs(v @ n + d)
        inplane = (dist[t] <= eps).all(axis=1)
        if inplane.any():
            tn, _, ta = triangle_planes(v, t[inplane])
            # degenerate slivers along the cut line have noisy normals: only real area counts
            if np.any((facing * (tn @ n) < -0.5) & (ta > eps * eps * area_ratio)):
                return False
    return True


def _measure(verts, tris, tol, delta=None):
    """What every accepted cut must reduce: (reflex edges, plus the edges of islands inside
    the piece, 0), or for a piece without either (0, triangles with a vertex in front of
    their plane: a pinched piece). With ``delta`` the second figure is the exact test's
    (``geometry.convexity``): (0, 0) then means the piece is convex by that test."""
    r = int(reflex_edges(verts, tris, tol)[2].sum())
    holes = hole_triangles(verts, tris)
    if len(holes):
        # an island inside the piece: each of its edges may become reflex once a cut
        # attaches it to the outside, so it counts as that many reflex edges
        return (r + (3 * len(holes)) // 2, 0)
    if r:
        return (r, 0)
    if delta is not None:
        return (0, len(surface_violations(verts, tris, delta)))
    # No reflex edge is not yet convex: a pinch (coincident copies of a vertex), or many
    # bends each below the tolerance adding up over small triangles. The brute-force check
    # catches both; big pieces only get it when pinched (they are cut further anyway).
    if len(tris) > BRUTE_MAX_TRIS and len(np.unique(verts, axis=0)) == len(verts):
        return (0, 0)
    bad = len(convexity_violators(verts, tris, tol))
    # the plane of a small tilted triangle sweeps far past a dent a micron deep: what a cell
    # needs is to lie within tol of its hull, which a few pieces do despite such planes
    if bad and len(tris) <= HULL_GAP_MAX_TRIS and hull_gap(verts, tris, tol) <= tol:
        return (0, 0)
    return (0, bad)


def _try_cut(piece: Piece, plane, cfg: CutSettings, n_reflex, cut_id: int, allow_equal=False):
    """Split ``piece`` by ``plane`` as cut number ``cut_id``; return (children, their
    measures, labels of the faces in the plane, slivers), or None when the cut is rejected
    (a side is empty, faces in the plane end up on the wrong side, or some child does not
    have a smaller measure; with ``allow_equal`` an equal one is accepted)."""
    verts, tris, labels = piece
    eps, radius = cfg.eps, cfg.radius
    n, d = plane[:3], plane[3]
    dist = verts @ n + d
    snap = np.abs(dist) <= eps
    v = verts.copy()
    v[snap] -= dist[snap, None] * n
    inpl = snap[tris].all(axis=1)
    # Faces lying in the plane must go to the side they face away from. Rounding leaves the
    # snapped vertices a few ulps off the plane on either side, so move the plane by a few
    # ulps to put the front-facing ones strictly behind it (manifold3d collapses the
    # resulting ulp-wide slivers); exact splits follow if that fails the checks.
    shift = 0.0
    if inpl.any():
        tn = triangle_planes(v, tris[inpl])[0] @ n
        fv = np.unique(tris[inpl][tn > 0.5])
        if len(fv):
            r = v[fv] @ n + d
            mag = np.abs(v[fv] @ n).max() + abs(d)
            shift = max(float(r.max()), 0.0) + 16 * np.finfo(float).eps * mag
    man = to_manifold(v, tris, labels)
    vol = man.volume()
    center = v.mean(axis=0)
    # labels of the faces lying in the plane: manifold3d may relabel them as the cut, so
    # the result recovers their provenance geometrically from this list
    inplane = np.unique(labels[inpl])
    sides, area = {}, None

    def side(m, which, facing):
        if id(m) not in sides:
            sides[id(m)] = _Side(m, cfg.labels.cut(cut_id, which), n, d, facing, cfg)
        return sides[id(m)]

    for front, behind, strict in _split_variants(man, n, d, center, radius, shift):
        F, B = side(front, FRONT, -1.0), side(behind, BEHIND, 1.0)
        kf, kb = F.kids, B.kids
        if not kf and not kb:
            return None
        if not kf or not kb:
            # one side is a zero-volume sliver (a reflex edge barely above the tolerance):
            # dropping it is progress only when what remains has a smaller measure
            only = F if kf else B
            if len(only.kids) != 1 or only.counts[0] >= n_reflex:
                return None
        if not (F.ok(strict) and B.ok()):
            continue
        # a construction can drop a real region next to faces lying in the plane (met on a
        # gmsh cylinder: 0.18% of a piece, its boundary triangles then uncovered): the two
        # sides must hold the piece's volume, to rounding or to what moving its surface by
        # the snap distance changes (a thin piece's rounding is a larger share of it)
        err = abs(F.volume + B.volume - vol)
        if err > VOLUME_RTOL * vol:
            if area is None:
                area = float(triangle_planes(v, tris)[2].sum())
            if err > eps * area:
                continue
        counts = F.counts + B.counts
        worst = max(counts)
        if worst > n_reflex or (worst == n_reflex and not allow_equal):
            continue
        return kf + kb, counts, inplane, F.slivers + B.slivers
    return None


def bisector_planes(verts, tris, t1, t2, normals) -> np.ndarray:
    """(r, 4) planes through reflex edges (between triangles t1 and t2) bisecting their
    dihedral angles: normal n1 - n2, through the edge's shared vertices."""
    sh = (tris[t1, :, None] == tris[t2, None, :]).any(axis=2)
    a = verts[tris[t1][sh].reshape(-1, 2)[:, 0]]
    m = normals[t1] - normals[t2]
    ln = np.linalg.norm(m, axis=1)
    m = m / np.where(ln > 0, ln, 1.0)[:, None]
    return np.column_stack([m, -np.einsum("ij,ij->i", m, a)])[ln > DEGENERATE_NORM]


def elongation_plane(verts: np.ndarray, max_elongation: float, min_length: float = 0.0):
    """The plane through the middle of a piece across its longest principal axis, when that
    axis is more than ``max_elongation`` times the next one and longer than ``min_length``;
    else None. Long imaginary cells tie many far-apart boundary faces into one node of the
    sorting graph, which makes spurious visibility cycles through them; shorter cells keep
    the relations local."""
    c = verts - verts.mean(axis=0)
    axes = np.linalg.svd(c, full_matrices=False)[2]  # rows: principal directions
    proj = c @ axes.T
    ext = np.ptp(proj, axis=0)
    if not ext[1] > 0 or ext[0] <= max(max_elongation * ext[1], min_length):
        return None
    n = axes[0]
    mid = verts.mean(axis=0) @ n + 0.5 * (proj[:, 0].max() + proj[:, 0].min())
    return np.array([*n, -mid])


def sorting_plane(piece: Piece, labels: LabelScheme, max_elongation: float | None, max_contacts: int | None,
                  min_length: float = 0.0):
    """A plane through the middle of a convex piece across its longest principal axis,
    when ``sorting_split_cells`` marks it (longer than ``min_length`` and either elongated
    or touching more than ``max_contacts`` boundary triangles of the mesh); else None. Such
    a cell ties far-apart faces into one node of the sorting graph ("all behind it before
    all in front of it"), which chains spurious cycles through it; the parts keep the
    relations local. Cutting a convex piece leaves convex parts."""
    if not sorting_split_cells([piece], labels, max_elongation, max_contacts, min_length)[0]:
        return None
    return elongation_plane(piece.verts, 1.0)


def split_min_length(cfg: CutSettings) -> float:
    """The length below which the splits for sorting leave a cell whole."""
    return ELONGATION_MIN_LENGTH * cfg.radius / 4.0  # radius: 4 times the mesh's scale


def sorting_split_cells(cells, labels: LabelScheme, max_elongation, max_contacts, min_length: float) -> np.ndarray:
    """(n,) bool: the cells the splits for sorting cut, all at once: longer than
    ``min_length`` along their principal axis and more than ``max_elongation`` times their
    next extent, or touching more than ``max_contacts`` distinct boundary triangles
    (principal extents from each cell's vertex covariance)."""
    if not cells or not (max_elongation or max_contacts):
        return np.zeros(len(cells), dtype=bool)
    verts, _, lab, vo, _, t_cell = concatenate_pieces(cells)
    n, nv = len(cells), np.diff(vo)
    owner = np.repeat(np.arange(n), nv)
    X = verts - (np.add.reduceat(verts, vo[:-1]) / nv[:, None])[owner]
    cov = np.add.reduceat((X[:, :, None] * X[:, None, :]).reshape(-1, 9), vo[:-1]).reshape(n, 3, 3)
    axes = np.linalg.eigh(cov)[1][:, :, ::-1]  # columns: principal directions, largest first
    proj = np.einsum("vi,vij->vj", X, axes[owner])
    ext = np.maximum.reduceat(proj, vo[:-1]) - np.minimum.reduceat(proj, vo[:-1])
    long = ext[:, 0] > min_length
    split = np.zeros(n, dtype=bool)
    if max_elongation:
        split |= long & (ext[:, 1] > 0) & (ext[:, 0] > max_elongation * ext[:, 1])
    if max_contacts:
        b = labels.is_boundary(lab)
        base = int(lab[b].max()) + 1 if b.any() else 1
        per = np.bincount(np.unique(t_cell[b] * base + lab[b]) // base, minlength=n)  # distinct triangles
        split |= long & (per > max_contacts)
    return split


def _ranked(scores: np.ndarray) -> np.ndarray:
    """Indices of the finite scores, best (lowest) first, ties in input order."""
    o = np.argsort(scores, kind="stable")
    return o[np.isfinite(scores[o])]


def _outlook(result):
    """What a cut leaves to do, lower is better: (children not yet convex, their summed
    measures)."""
    counts = result[1]
    return (sum(c != (0, 0) for c in counts), tuple(map(sum, zip(*counts))))


def _first_accepted(piece, planes, cfg, n_reflex, cut_id, allow_equal, lookahead: int = 1):
    """Try ``planes`` in order: (result, plane, rejections), or (None, None, all). With
    ``lookahead`` > 1, that many accepted cuts are made and the one leaving the least work
    (``_outlook``) is kept; rejections count the planes tried before the first accepted."""
    best, rejections = None, len(planes)
    accepted = 0
    for i, plane in enumerate(planes):  # nearly always the first plane is accepted
        result = _try_cut(piece, plane, cfg, n_reflex, cut_id, allow_equal)
        if result is None:
            continue
        if best is None:
            rejections = i
        if best is None or _outlook(result) < _outlook(best[0]):
            best = (result, plane)
        accepted += 1
        if accepted >= lookahead:
            break
    if best is None:
        return None, None, len(planes)
    return best[0], best[1], rejections


def _candidate_tiers(piece: Piece, cfg: CutSettings, rng, k: int, reflex_bonus: bool, stall: int):
    """Candidate cutting planes of a non-convex piece, in tiers tried one after another:
    (planes (m, 4) best first, whether their failures count as rejected, allow_equal).

    1. the k sampled triangles bordering a reflex edge (or witnessing a pinch), scored;
    2. up to EXTRA_TRIES more of them when none of those is accepted;
    3. planes bisecting a reflex edge's dihedral angle (leave both sides convex there);
    4. a cut that removes no reflex edge but adds none, a bounded number of times along a
       branch (MAX_STALL) so the loop still ends.
    Later tiers are built only when asked for (a generator): the first usually succeeds.
    """
    verts, tris, _ = piece
    t1, t2, refl = reflex_edges(verts, tris, cfg.tol)
    pool = np.unique(np.concatenate([t1[refl], t2[refl]]))
    if len(pool) == 0:
        pool = convexity_violators(verts, tris, cfg.tol)
    if len(pool) == 0 and cfg.delta is not None:  # what the exact test objects to
        pool = surface_violations(verts, tris, cfg.delta)
    if len(pool) == 0:  # convex shells around an island: planes of the island's faces
        pool = hole_triangles(verts, tris)
    n, d, _ = triangle_planes(verts, tris)
    planes = np.column_stack([n, d])
    reflex_pts = None
    if reflex_bonus:
        # endpoints of each reflex edge: the two vertices t1 and t2 share
        sh = (tris[t1[refl], :, None] == tris[t2[refl], None, :]).any(axis=2)
        ev = tris[t1[refl]][sh].reshape(-1, 2)
        reflex_pts = (verts[ev[:, 0]], verts[ev[:, 1]])

    def score(p):
        return score_planes(verts, tris, p, cfg.eps, reflex_pts)

    pick = rng.permutation(pool)
    sampled, rest = pick[:k], pick[k:]
    order = sampled[_ranked(score(planes[sampled]))]
    yield planes[order], True, False
    if len(rest):
        extra = rest[:EXTRA_TRIES]
        yield planes[extra[_ranked(score(planes[extra]))]], True, False
    if refl.any():
        bis = bisector_planes(verts, tris, t1[refl], t2[refl], n)
        yield bis[_ranked(score(bis))[:EXTRA_TRIES]], True, False
    if stall < MAX_STALL:
        yield planes[order[:EXTRA_TRIES]], False, True


@dataclass
class _Progress:
    """What the cutting loop has produced so far."""

    cells: list = field(default_factory=list)
    slivers: list = field(default_factory=list)
    cut_planes: list = field(default_factory=list)
    absorbed: list = field(default_factory=list)
    n_cuts: int = 0
    rejected: int = 0
    stuck: int = 0
    done_vol: float = 0.0

    def add_cell(self, piece: Piece):
        self.cells.append(piece)
        self.done_vol += surface_volume(piece.verts, piece.tris)

    def add_cut(self, plane, result, stack, n_reflex, stall, stalled):
        kids, counts, inplane, bits = result
        self.slivers.extend(bits)
        self.cut_planes.append(plane)
        self.absorbed.append(inplane)
        self.n_cuts += 1
        stack.extend((kid, cnt, stall + 1 if stalled and cnt == n_reflex else stall) for kid, cnt in zip(kids, counts))


def _cut_pieces(stack, cfg: CutSettings, run: _Progress, rng, k, reflex_bonus, lookahead, max_elongation,
                max_contacts, progress, should_cancel, total):
    """The one loop, over pieces: cut each non-convex piece on ``stack`` until its parts are
    cells (``run.cells``); slivers the cuts leave go to ``run.slivers``."""
    while stack:
        if should_cancel is not None and should_cancel():
            raise ConvexifyCancelled("convexification cancelled")
        piece, n_reflex, stall = stack.pop()
        if n_reflex == (0, 0):
            plane = sorting_plane(piece, cfg.labels, max_elongation, max_contacts, split_min_length(cfg))
            result = None if plane is None else _try_cut(piece, plane, cfg, n_reflex, run.n_cuts, allow_equal=True)
            if result is not None:  # convex pieces of a convex piece: still convex
                run.add_cut(plane, result, stack, n_reflex, stall, stalled=False)
                continue
            run.add_cell(piece)
            if progress is not None:
                progress(min(run.done_vol / total, 1.0),
                         f"{len(run.cells)} cells, {run.n_cuts} cuts, {run.rejected} rejected, {run.stuck} stuck")
            continue
        result = None
        for planes, counted, allow_equal in _candidate_tiers(piece, cfg, rng, k, reflex_bonus, stall):
            result, chosen, rejections = _first_accepted(piece, planes, cfg, n_reflex, run.n_cuts, allow_equal,
                                                         lookahead)
            run.rejected += rejections if counted else 0
            if result is not None:
                break
        if result is None and cfg.delta is not None:  # the repair pass: split it anyway
            _split_by_own_planes(piece, cfg, run, n_reflex)
            continue
        if result is None:
            # no plane helps (a sliver whose reflex edges sit at the tolerance): keep it as
            # a cell and count it; the repair pass cuts it again under the exact test
            run.stuck += 1
            run.add_cell(piece)
            continue
        run.add_cut(chosen, result, stack, n_reflex, stall, stalled=allow_equal)


def _split_by_own_planes(piece: Piece, cfg: CutSettings, run: _Progress, measure=None):
    """The repair pass's last resort for a piece that no accepted cut improves (a plate a
    few tolerances thick whose every cut leaves a part as bad as itself): split it by the
    planes of its own triangles that the exact test objects to, with no measure to reduce.
    A part lies behind the plane of every original triangle not used as a cutter (the
    piece's vertices already do, and new vertices are on its edges) and on one side of
    every cutter, so once no triangle objects the parts are convex by the same test. A cut
    leaving one part is taken when that part is better by the exact measure (a fin of
    rounding debris cut off a dust sheet). When none of those planes helps, the planes of
    the other triangles are tried, a cut being taken when every part is better by that
    measure. At most LAST_RESORT_CUTS cuts and LAST_RESORT_TRIES planes tried per piece; a
    part no plane improves is kept and counted as stuck. ``measure``: the piece's
    ``_measure`` under the exact test, when the caller has it."""
    # (part, its measure (None: not yet known), stall), as on _cut_pieces' stack
    stack, cuts, tries = [(piece, measure, 0)], 0, 0
    while stack:
        p, measure, _ = stack.pop()
        bad = surface_violations(p.verts, p.tris, cfg.delta)
        if not len(bad):
            run.add_cell(p)
            continue
        n, d, area = triangle_planes(p.verts, p.tris)
        if measure is None:
            measure = _measure(p.verts, p.tris, cfg.tol, cfg.delta)
        objected = np.zeros(len(p.tris), dtype=bool)
        objected[bad] = True
        # the objected-to triangles first, large ones first (the best-defined planes); then
        # the others, whose cut must leave every part better by the exact measure (a tilted
        # face across a slab ten tolerances thick: the slivers along its rim cut it right)
        order = np.lexsort((-area, ~objected))
        result = None
        for i in order:
            if cuts >= LAST_RESORT_CUTS or tries >= LAST_RESORT_TRIES:
                break
            plane = np.r_[n[i], d[i]]
            tries += 1
            result = _try_cut(p, plane, cfg, (np.inf, np.inf), run.n_cuts)
            if result is not None and (max(result[1]) < measure if not objected[i] else
                                       # two parts, or one that is better: a zero-volume fin
                                       # of rounding debris cut away
                                       len(result[0]) >= 2 or result[1][0] < measure):
                break
            result = None
        if result is None:
            run.stuck += 1
            run.add_cell(p)
            continue
        run.add_cut(plane, result, stack, measure, 0, stalled=False)  # the parts with their measures
        cuts += 1


def _cut_with_restarts(stack, cfg: CutSettings, run: _Progress, restarts: int, seed: int, loop: dict):
    """Cut each top-level piece ``restarts`` times, each attempt with its own random stream
    (seeded by (seed, piece, attempt)), and keep the attempt with the fewest cells, then
    fewest cuts. The random choice of candidates makes the cell count of a piece vary by
    tens of percent from stream to stream; pieces are independent, so the best attempt of
    each is kept. Cut ids stay consecutive: every attempt numbers its cuts from the run's
    count so far."""
    for i, item in enumerate(reversed(stack)):  # the order _cut_pieces would pop them in
        best = None
        for a in range(restarts if item[1] != (0, 0) else 1):
            att = _Progress(n_cuts=run.n_cuts, done_vol=run.done_vol)
            _cut_pieces([item], cfg, att, **{**loop, "rng": np.random.default_rng([seed, i, a]),
                                            "progress": loop["progress"] if a == 0 else None})
            if best is None or (len(att.cells), att.n_cuts) < (len(best.cells), best.n_cuts):
                best = att
            if len(best.cells) == 1:
                break
        run.cells += best.cells
        run.slivers += best.slivers
        run.cut_planes += best.cut_planes
        run.absorbed += best.absorbed
        run.n_cuts, run.done_vol = best.n_cuts, best.done_vol
        run.rejected += best.rejected
        run.stuck += best.stuck
    stack.clear()


def nonconvex_pieces(cells, delta: float) -> np.ndarray:
    """(n,) which cells fail the exact convexity test at vertex uncertainty ``delta``, all
    cells' arrays at once."""
    if not cells:
        return np.zeros(0, dtype=bool)
    verts, tris, _, vo, to, _ = concatenate_pieces(cells)
    return cells_beyond(verts, tris, vo, to, delta)


def _repair(cells, cfg: CutSettings, run: _Progress, loop: dict):
    """Cells that fail the exact convexity test (slivers no neighbour took, pieces the
    loop's reflex-edge measure passed) are cut again, now judged by that test and with no
    sliver floor, so every part is a cell of its own or cut further; what is still thin is
    merged where a union passes. Returns (cells, merged count)."""
    bad = nonconvex_pieces(cells, cfg.delta)
    if not bad.any():
        return cells, 0
    return _recut(cells, bad, cfg, run, loop)


def _recut(cells, bad: np.ndarray, cfg: CutSettings, run: _Progress, loop: dict):
    """The cells marked ``bad`` (n,) bool cut again under cfg's tolerance and exact test
    (cfg.delta), with no sliver floor; then what is thin is merged under the same two.
    Returns (cells, merged count)."""
    keep = [c for c, b in zip(cells, bad) if not b]
    stack = [(c, _measure(c.verts, c.tris, cfg.tol, cfg.delta), 0) for c, b in zip(cells, bad) if b]  # the few bad
    run.cells, run.slivers = [], []
    _cut_pieces(stack, replace(cfg, min_vol=0.0), run, **loop)
    return merge_thin_cells(keep + run.cells, cfg.tol, cfg.labels.cut_base, run.slivers, loop["should_cancel"],
                            delta=cfg.delta)


def _split_for_sorting(cells, cfg: CutSettings, run: _Progress, loop: dict):
    """The cells ``sorting_plane`` would cut (long ones, or ones touching many boundary
    triangles) cut again until none is (``_recut``: their parts are convex, judged by the
    exact test). Returns (cells, merged count)."""
    marked = sorting_split_cells(cells, cfg.labels, loop["max_elongation"], loop["max_contacts"],
                                 split_min_length(cfg))
    if not marked.any():
        return cells, 0
    return _recut(cells, marked, cfg, run, loop)


def hull_excess(piece: Piece, scale: float) -> bool:
    """Whether the convex hull of ``piece`` exceeds it by more than HULL_EXCESS_RATIO of its
    volume and HULL_EXCESS_RTOL of ``scale`` cubed (manifold3d's QuickHull, whose epsilon
    only drops points a hull-taking consumer would drop too)."""
    import manifold3d

    vol = surface_volume(piece.verts, piece.tris)
    excess = manifold3d.Manifold.hull_points(np.ascontiguousarray(piece.verts, dtype=np.float64)).volume() - vol
    return bool(excess > HULL_EXCESS_RATIO * max(vol, 0.0) and excess > HULL_EXCESS_RTOL * scale ** 3)


def _hull_excess_cells(cells, strict: float, scale: float) -> list:
    """Indices of the cells in ``hull_excess``; only those failing the exact test at the
    strict uncertainty (a few per cent, one vectorised pass) have their hulls taken."""
    suspects = np.flatnonzero(nonconvex_pieces(cells, strict))
    return [int(i) for i in suspects if hull_excess(cells[i], scale)]  # loop over the few suspects


def _hull_repair(cells, cfg: CutSettings, run: _Progress, loop: dict, scale: float):
    """Cells that pass the exact test at the reflex tolerance but whose hull exceeds them
    (``hull_excess``: sheets a few tolerances thick, where bends below the tolerance are a
    large part of the thickness) are cut again with the tolerance and the test's vertex
    uncertainty at STRICT_RATIO of it. Returns (cells, merged count, cells still in
    excess)."""
    strict = STRICT_RATIO * cfg.tol
    bad = _hull_excess_cells(cells, strict, scale)
    if not bad:
        return cells, 0, 0
    mask = np.zeros(len(cells), dtype=bool)
    mask[bad] = True
    fixed, merged = _recut(cells, mask, replace(cfg, tol=strict, delta=strict), run, loop)
    return fixed, merged, len(_hull_excess_cells(fixed, strict, scale))


def convexify(mesh: TetMesh, exterior: str = "hull", candidates: int = 20, seed: int = 0,
              progress=None, should_cancel=None, reflex_bonus: bool = True,
              ext: Exterior | None = None, max_elongation: float | None = None,
              merge_convex: bool = True, lookahead: int = 1, restarts: int = 1,
              max_contacts: int | None = None) -> Convexification:
    """Split the exterior volume of ``mesh`` into convex imaginary cells.

    candidates:    k, random candidate triangles per cut (paper: 1..20)
    seed:          the same seed gives the same result
    progress:      optional callable(fraction, message); fraction = exterior volume done
    should_cancel: optional callable() -> bool; True raises ConvexifyCancelled
    reflex_bonus:  our refinements of the score: reflex edges lying in a plane count
                   against its crossings, and planes splitting a reflex edge rank last
                   (False: the paper's plain crossing count)
    max_elongation: split convex cells whose longest principal extent exceeds this many
                   times the next one (None: never; see ``elongation_plane``)
    max_contacts:  split convex cells touching more than this many boundary triangles
                   (None: never; see ``sorting_plane``); both splits come after the merges,
                   trading a few more cells for smaller cyclic groups in the sort
    lookahead:     cuts actually made per piece among the best-scored candidates, keeping
                   the one that leaves the fewest non-convex children (1: the best score)
    restarts:      cut each connected piece of the exterior this many times with
                   independent random streams and keep the attempt with the fewest cells
                   (1: one stream for the whole run, the paper's procedure)
    merge_convex:  after cutting, merge neighbouring cells whose union is convex
                   (``merge_convex_neighbours``; False: keep every cut, as the paper does)
    """
    if int(candidates) < 1:
        raise ValueError(f"candidates must be at least 1, got {candidates}")
    t0 = time.perf_counter()
    file_mesh, frame = mesh, None
    if ext is None:  # the core works in the mesh's local frame (an exterior given is used as it is)
        mesh, frame = local_mesh(mesh)
        ext = exterior_volume(mesh, exterior)
    tolerance = Tolerance(ext.scale)
    cfg = CutSettings(tol=tolerance.reflex, eps=tolerance.snap, min_vol=Tolerance.min_volume(ext.container_volume),
                      radius=4.0 * ext.scale, labels=ext.labels)
    rng = np.random.default_rng(seed)
    k = int(candidates)

    stack = [(p, _measure(p.verts, p.tris, cfg.tol), 0) for p in reversed(ext.pieces)]
    run = _Progress()
    total = max(ext.volume, TINY)
    # the splits for sorting come after the merges (which would undo them): the first loop
    # cuts for convexity only; later loops (the repairs) keep the parts within the rule
    loop = dict(rng=rng, k=k, reflex_bonus=reflex_bonus, lookahead=lookahead, max_elongation=None,
                max_contacts=None, progress=progress, should_cancel=should_cancel, total=total)
    if int(restarts) > 1:
        _cut_with_restarts(stack, cfg, run, int(restarts), seed, loop)
    else:
        _cut_pieces(stack, cfg, run, **loop)
    delta = tolerance.cell_delta  # merges and the repair pass keep every cell convex by the exact test
    cells, merged = merge_thin_cells(run.cells, cfg.tol, cfg.labels.cut_base, run.slivers, should_cancel, delta)
    if merge_convex:
        cells, more = merge_convex_neighbours(cells, cfg.tol, cfg.labels.cut_base, np.array(run.cut_planes).reshape(-1, 4),
                                              should_cancel, delta)
        merged += more
    loop.update(max_elongation=max_elongation, max_contacts=max_contacts)
    if max_elongation or max_contacts:
        cells, more = _split_for_sorting(cells, replace(cfg, delta=delta), run, loop)
        merged += more
    cells, more = _repair(cells, replace(cfg, delta=delta), run, loop)
    merged += more
    cells, more, left = _hull_repair(cells, replace(cfg, delta=delta), run, loop, ext.scale)
    merged += more
    run.stuck += left
    cut_planes = np.array(run.cut_planes).reshape(-1, 4)
    conv = build_convexification(
        mesh, ext, cells, cut_base=cfg.labels.cut_base, n_cuts=run.n_cuts, seconds=0.0, candidates=k, seed=seed,
        rejected=run.rejected, stuck=run.stuck, tol=cfg.tol, cut_planes=cut_planes,
        absorbed=run.absorbed, snap_tol=cfg.eps, merged=merged,
    )
    if frame is not None:
        conv = conv.in_frame(frame)
        conv.mesh_volume = float(file_mesh.volume)
    conv.seconds = time.perf_counter() - t0
    return conv


_TOPOLOGY = ("_faces", "neighbors", "boundary_tet", "boundary_local", "boundary_faces")


def local_mesh(mesh: TetMesh):
    """(the mesh in its local frame, the frame): same tets, ids and topology (computed
    topology is shared, not recomputed), points about the bounding-box centre in units of
    a power of two near the diagonal. A mesh whose file coordinates cannot resolve its own
    extent finely enough to write the cells back is refused with the figures."""
    frame = LocalFrame.of_points(mesh.bounds)
    if frame.resolution() > RESOLUTION_RTOL:
        far = float(np.max(np.abs(mesh.bounds)))
        diag = float(np.linalg.norm(mesh.bounds[1] - mesh.bounds[0]))
        raise MeshError(
            f"coordinates reach {far:.6g} but the mesh's diagonal is only {diag:.3g}: float64 resolves "
            f"{np.spacing(far):.3g} there, {frame.resolution():.2g} of the extent "
            f"(at most {RESOLUTION_RTOL:g} needed); translate the mesh nearer the origin", mesh.source)
    local = TetMesh(frame.to_local(mesh.points), mesh.tets, cell_ids=mesh.cell_ids, reoriented=mesh.reoriented,
                    dropped=mesh.dropped, source=mesh.source)
    for name in _TOPOLOGY:  # topology does not depend on coordinates
        if name in mesh.__dict__:
            local.__dict__[name] = mesh.__dict__[name]
    return local, frame
