"""Independent check of a visibility order by ray casting (uses no sort graph).

Rays leave the eye (perspective) or run parallel (orthographic) through jittered sample
pixels. Each ray is intersected exactly with the tets: candidate ray/tet pairs come
from each tet's projected bounding box; the exact segment is the intersection of the
ray with the four face half-spaces. Along each ray the hit segments are sorted by
depth, and every pair of consecutive cells is checked: back to front, the farther cell
must come first in the order. Pairs inside a cyclic group are checked too: only tets that
genuinely cycle along the rays are exempt (renderers sort a group's fragments per pixel),
i.e. pairs of one group whose tets lie on one cycle of the rays' own relation (farther
cell -> nearer cell over all sampled rays). A group that holds tets with an order along
the rays, drawn out of it, shows up as violations.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..graph import expand_counts
from ..mesh.tetmesh import FACE_VERTS, TetMesh


@dataclass
class CheckResult:
    rays: int
    rays_hit: int
    hits: int
    pairs: int         # consecutive cell pairs along rays that were checked
    violations: int    # pairs the order draws front before back
    ambiguous: int     # consecutive segments overlapping by more than the tolerance
    group_pairs: int   # pairs inside one cyclic group (checked unless cyclic along the rays)
    cyclic_pairs: int = 0  # pairs of a group whose tets cycle along the rays (exempt)
    examples: list = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.violations == 0


def _basis(f: np.ndarray):
    f = f / np.linalg.norm(f)
    helper = np.array([1.0, 0, 0]) if abs(f[0]) < 0.9 else np.array([0, 1.0, 0])
    u = np.cross(f, helper)
    u /= np.linalg.norm(u)
    return f, u, np.cross(u, f)


def _tet_planes(mesh: TetMesh):
    p = mesh.points[mesh.tets[:, FACE_VERTS]]  # (m, 4, 3, 3)
    n = np.cross(p[:, :, 1] - p[:, :, 0], p[:, :, 2] - p[:, :, 0])
    n /= np.linalg.norm(n, axis=2, keepdims=True)
    d = -np.einsum("mfi,mfi->mf", n, p.mean(axis=2))
    return n, d


def _cameras(mesh: TetMesh, eye):
    """Perspective cameras (forward, right, up, half extent) covering the mesh from eye:
    one fitted frustum when the mesh lies well in front, else the six cube-map faces."""
    lo, hi = mesh.bounds
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    center = (lo + hi) / 2
    if np.linalg.norm(center - eye) > 0:
        f, u, v = _basis(center - eye)
        rel = corners - eye
        z = rel @ f
        if np.all(z > 0):
            ext = np.abs(np.c_[rel @ u, rel @ v]) / z[:, None]
            half = float(ext.max()) * 1.02
            if half < 3.0:  # narrower than about 140 degrees
                return [(f, u, v, half)]
    cams = []
    for axis in range(3):
        for sgn in (1.0, -1.0):
            f = np.zeros(3)
            f[axis] = sgn
            cams.append((*_basis(f), 1.0))
    return cams


def _candidates(x0, x1, y0, y1, half, res):
    """Ray/tet candidate pairs from projected boxes: (tet, cell index)."""
    w = 2 * half / res
    i0 = np.clip(np.floor((x0 + half) / w), 0, res - 1).astype(np.int64)
    i1 = np.clip(np.floor((x1 + half) / w), 0, res - 1).astype(np.int64)
    j0 = np.clip(np.floor((y0 + half) / w), 0, res - 1).astype(np.int64)
    j1 = np.clip(np.floor((y1 + half) / w), 0, res - 1).astype(np.int64)
    inside = (x1 >= -half) & (x0 <= half) & (y1 >= -half) & (y0 <= half)
    tets = np.flatnonzero(inside)
    nx = i1[tets] - i0[tets] + 1
    ny = j1[tets] - j0[tets] + 1
    cnt = nx * ny
    rep, k = expand_counts(cnt)
    ci = i0[tets][rep] + k % nx[rep]
    cj = j0[tets][rep] + k // nx[rep]
    return tets[rep], cj * res + ci


def _segments(n, d, tet, org, dirs, t_min, chunk=1 << 20):
    """Exact [t_in, t_out] of each (ray, tet) pair; rows with t_out < t_in miss."""
    t_in = np.empty(len(tet))
    t_out = np.empty(len(tet))
    for a in range(0, len(tet), chunk):
        b = min(a + chunk, len(tet))
        nn = n[tet[a:b]]
        num = np.einsum("kfi,ki->kf", nn, org[a:b]) + d[tet[a:b]]
        den = np.einsum("kfi,ki->kf", nn, dirs[a:b])
        with np.errstate(divide="ignore", invalid="ignore"):
            t = -num / den
        enter = np.where(den < 0, t, -np.inf)
        leave = np.where(den > 0, t, np.inf)
        parallel_out = (den == 0) & (num > 0)
        lo = np.maximum(enter.max(axis=1), t_min)
        hi = leave.min(axis=1)
        hi[parallel_out.any(axis=1)] = -np.inf
        t_in[a:b], t_out[a:b] = lo, hi
    return t_in, t_out


def _face_relation(mesh: TetMesh, kind: str, v: np.ndarray):
    """(farther, nearer) tets of every shared face the view does not see edge-on: every ray
    through the face crosses it from the tet on the far side of its plane to the other.
    Thin wedges of such rays close cycles (a helical layer seen along its axis) that
    sampled rays rarely cross, so the exemption needs them."""
    nb = mesh.neighbors
    t, f = np.nonzero(nb > np.arange(mesh.n_tets)[:, None])
    p = mesh.points[mesh.tets[t[:, None], FACE_VERTS[f]]].astype(np.float64)  # outward from t
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    s = np.einsum("ki,ki->k", n, v - p[:, 0]) if kind == "eye" else -(n @ v)
    size = float(np.linalg.norm(np.ptp(mesh.points, axis=0))) or 1.0
    lim = 1e-9 * (size if kind == "eye" else 1.0)
    a, b = t[s > lim], nb[t, f][s > lim]  # the viewer on nb's side: t is farther
    c, d = nb[t, f][s < -lim], t[s < -lim]
    return np.r_[a, c], np.r_[b, d]


def check_order(mesh: TetMesh, order, eye=None, direction=None, resolution: int = 64, seed: int = 0,
                groups=None, tol: float = 1e-9, max_examples: int = 10, inside_groups: bool = True) -> CheckResult:
    """Count consecutive cells along sample rays that ``order`` (internal tet indices,
    back to front, a permutation of all tets) draws in the wrong order.

    resolution: rays per side of each camera image (perspective views from inside the
    mesh's bounds use six cube-map faces). groups: cyclic groups; their internal pairs
    are exempt where their tets cycle along the sampled rays (``inside_groups=False``: all of
    them, as the per-pixel fallback that draws groups needs no order inside them). tol: relative
    to the bounding-box diagonal, for touching segments."""
    from ..camera import view_vector

    kind, v = view_vector(eye, direction)
    m = mesh.n_tets
    order = np.asarray(order, dtype=np.int64).ravel()
    if len(order) != m or (m and (order.min() < 0 or order.max() >= m or np.any(np.bincount(order, minlength=m) != 1))):
        raise ValueError(f"order must be a permutation of the {m} tet indices")
    pos = np.empty(m, dtype=np.int64)
    pos[order] = np.arange(m)
    gid = np.full(m, -1, dtype=np.int64)
    for i, g in enumerate(groups or []):
        gid[np.asarray(g, dtype=np.int64)] = i
    scale = float(np.linalg.norm(mesh.bounds[1] - mesh.bounds[0])) or 1.0
    eps = tol * scale
    rng = np.random.default_rng(seed)
    n, d = _tet_planes(mesh)
    P = mesh.points[mesh.tets]  # (m, 4, 3)
    res = int(resolution)
    all_ray, all_tet, all_in, all_out = [], [], [], []
    ray_base = 0
    if kind == "direction":
        f, u, w = _basis(v)
        x, y = P @ u, P @ w
        cx, cy = (x.min() + x.max()) / 2, (y.min() + y.max()) / 2
        half = max(x.max() - cx, y.max() - cy) * 1.001 + eps
        x0, x1, y0, y1 = x.min(1) - cx, x.max(1) - cx, y.min(1) - cy, y.max(1) - cy
        tets, cell = _candidates(x0, x1, y0, y1, half, res)
        jit = (np.arange(res * res)[:, None] // [1, res] % res + rng.random((res * res, 2))) * (2 * half / res) - half
        start = mesh.bounds.mean(axis=0) - scale * f  # in front of every cell
        start = start + (cx - start @ u) * u + (cy - start @ w) * w
        org = start + jit[cell, :1] * u + jit[cell, 1:] * w
        dirs = np.broadcast_to(f, org.shape)
        t_in, t_out = _segments(n, d, tets, org, dirs, -np.inf)
        all_ray.append(cell), all_tet.append(tets), all_in.append(t_in), all_out.append(t_out)
        ray_base = res * res
    else:
        for f, u, w, half in _cameras(mesh, v):
            rel = P - v
            z = rel @ f
            near = 1e-9 * scale
            x, y = (rel @ u), (rel @ w)
            front = z > near
            with np.errstate(divide="ignore", invalid="ignore"):
                px, py = np.where(front, x / z, np.nan), np.where(front, y / z, np.nan)
            # tets straddling the near plane: add the edge crossings (projected far out)
            ea, eb = np.array([0, 0, 0, 1, 1, 2]), np.array([1, 2, 3, 2, 3, 3])
            za, zb = z[:, ea], z[:, eb]
            cross = (za > near) != (zb > near)
            with np.errstate(divide="ignore", invalid="ignore"):
                s = np.where(cross, (near - za) / (zb - za), 0.0)
            qx = np.where(cross, (x[:, ea] + s * (x[:, eb] - x[:, ea])) / near, np.nan)
            qy = np.where(cross, (y[:, ea] + s * (y[:, eb] - y[:, ea])) / near, np.nan)
            allx, ally = np.c_[px, qx], np.c_[py, qy]
            seen = front.any(axis=1)
            with np.errstate(invalid="ignore"):
                x0, x1 = np.nanmin(np.where(seen[:, None], allx, 0), 1), np.nanmax(np.where(seen[:, None], allx, 0), 1)
                y0, y1 = np.nanmin(np.where(seen[:, None], ally, 0), 1), np.nanmax(np.where(seen[:, None], ally, 0), 1)
            x0[~seen] = np.inf  # entirely behind the eye
            tets, cell = _candidates(x0, x1, y0, y1, half, res)
            jit = (np.arange(res * res)[:, None] // [1, res] % res + rng.random((res * res, 2))) * (2 * half / res) - half
            dirs = f + jit[cell, :1] * u + jit[cell, 1:] * w
            org = np.broadcast_to(v, dirs.shape)
            t_in, t_out = _segments(n, d, tets, org, dirs, 0.0)
            t_in, t_out = t_in * np.linalg.norm(dirs, axis=1), t_out * np.linalg.norm(dirs, axis=1)
            all_ray.append(cell + ray_base), all_tet.append(tets), all_in.append(t_in), all_out.append(t_out)
            ray_base += res * res
    ray = np.concatenate(all_ray)
    tet = np.concatenate(all_tet)
    t_in = np.concatenate(all_in)
    t_out = np.concatenate(all_out)
    hit = t_out - t_in > eps
    ray, tet, t_in, t_out = ray[hit], tet[hit], t_in[hit], t_out[hit]
    srt = np.lexsort((t_in + t_out, ray))
    ray, tet, t_in, t_out = ray[srt], tet[srt], t_in[srt], t_out[srt]
    same = ray[1:] == ray[:-1]
    near_, far_ = np.flatnonzero(same), np.flatnonzero(same) + 1
    overlap = t_out[near_] > t_in[far_] + eps
    grouped = (gid[tet[near_]] >= 0) & (gid[tet[near_]] == gid[tet[far_]])
    # the rays' own relation (farther -> nearer); its cycles are the only exemption
    exempt = grouped.copy() if not inside_groups else np.zeros(len(near_), bool)
    if grouped.any() and inside_groups:
        from ..graph import strongly_connected_components

        fa, ne = _face_relation(mesh, kind, v)
        lab, k = strongly_connected_components(m, np.r_[tet[far_][~overlap], fa], np.r_[tet[near_][~overlap], ne])
        cyc = np.bincount(lab, minlength=k)[lab] > 1
        exempt = grouped & (lab[tet[near_]] == lab[tet[far_]]) & cyc[tet[near_]]
    counted = ~overlap & ~exempt
    wrong = counted & (pos[tet[far_]] > pos[tet[near_]])
    examples = []
    for i in np.flatnonzero(wrong)[:max_examples]:
        a, b = near_[i], far_[i]
        examples.append({"ray": int(ray[a]), "near_tet": int(tet[a]), "far_tet": int(tet[b]),
                         "near_pos": int(pos[tet[a]]), "far_pos": int(pos[tet[b]]),
                         "near_depth": float(t_in[a]), "far_depth": float(t_in[b])})
    return CheckResult(rays=ray_base, rays_hit=int(len(np.unique(ray))), hits=int(len(ray)),
                       pairs=int(counted.sum()), violations=int(wrong.sum()), ambiguous=int(overlap.sum()),
                       group_pairs=int((grouped & ~overlap).sum()), cyclic_pairs=int((exempt & ~overlap).sum()),
                       examples=examples)
