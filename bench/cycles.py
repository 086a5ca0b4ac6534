"""Where the cyclic groups of the exact sort come from, per mesh over a set of views.

    .venv/bin/python bench/cycles.py [MESH ...] [--all] [--candidates K] [--seed S]
                                     [--eyes N] [--no-cube] [--dirs N] [--check RES]
                                     [--windows] [--peel RES] [--top N] [--json FILE]

MESH: a mesh file or a sample name (``gears``, ``pinwheel_bars``, ...); ``--all``: every
mesh in ../shared/data and every sample. Views: the 26 directions of the cube's faces,
edges and corners (orthographic) plus ``--eyes`` random perspective eyes around the mesh.
The convexification (k = ``--candidates``, ``--seed``) is cached in .cache/cycles/.

Per mesh, two sorts of every view side by side: "raw" is the sort graph's strongly
connected groups as MPVO meets them (``mpvo_order(..., resolve=False)``), "sorted" what
the exact sort returns (the tets of every group ordered by their exact pairwise relation,
core/visibility/tet_pairs.py; ``--windows`` also times the earlier ray-window method of
core/visibility/group_resolve.py). ``--peel RES`` counts what each order costs the GPU:
the tets it draws for a RES x RES frame, a group's tets once per depth-peeling pass. Columns: views with a cyclic group holding a tet;
largest group (tets) max / median over views; its imaginary cells (raw); share of the
tets in groups, max / median; the largest cycle of the tets alone (tets-only graph, any
view); median sort seconds per view and the ratio sorted / raw. Then, for the largest raw
group, the imaginary cells with the most interfaces inside it (degree, contacts, faces,
extent relative to the mesh diagonal) and the group's tets left when the 1 / 5 / 10 of
them are removed (a diagnostic: removing cells drops real constraints).
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent.parent / "shared" / "data"
if not DATA.exists():
    DATA = Path("/work/shared/data")
CACHE = ROOT / ".cache" / "cycles"

from tetra_convexify.core.convexify.cutting import convexify  # noqa: E402
from tetra_convexify.core.convexify.result import Convexification  # noqa: E402
from tetra_convexify.core.graph import strongly_connected_components  # noqa: E402
from tetra_convexify.core.mesh.readers import read_mesh  # noqa: E402
from tetra_convexify.core.visibility.mpvo import mpvo_order, oriented_edges  # noqa: E402
from tetra_convexify.core.visibility.order_check import check_order  # noqa: E402
from tetra_convexify.core.visibility.sortgraph import build_sort_graph  # noqa: E402
from tetra_convexify.sample_scenes.generators import SAMPLES, make_sample  # noqa: E402

REAL = {"bucky": "bucky/bucky.vtu", "comb": "comb/comb.vtu",
        "fea_bracket": "fea_bracket_kiefer/fea_bracket_kiefer.vtu", "fire_room": "fire_room/fire_room.vtu"}


def cube_directions() -> np.ndarray:
    """(26, 3) unit directions to the cube's faces, edges and corners."""
    d = np.array([(x, y, z) for x in (-1, 0, 1) for y in (-1, 0, 1) for z in (-1, 0, 1) if (x, y, z) != (0, 0, 0)], float)
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def random_eyes(mesh, n: int, seed: int = 1) -> np.ndarray:
    """(n, 3) eyes at 0.8 to 2.5 bounding-box diagonals from the centre, random directions."""
    rng = np.random.default_rng(seed)
    lo, hi = mesh.bounds
    c, diag = (lo + hi) / 2, float(np.linalg.norm(hi - lo))
    v = rng.normal(size=(n, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    return c + v * diag * rng.uniform(0.8, 2.5, size=(n, 1))


def load(name: str):
    """(label, mesh) for a sample name, a key of REAL or a mesh file."""
    if name in SAMPLES:
        return name, make_sample(name)
    if name in REAL:
        return name, read_mesh(DATA / REAL[name])
    p = Path(name)
    return p.stem, read_mesh(p)


def cached_convexify(label: str, mesh, k: int, seed: int) -> Convexification:
    """convexify(mesh, candidates=k, seed=seed), cached in .cache/cycles by mesh content."""
    h = hashlib.sha1()
    for a in (mesh.points, mesh.tets):
        h.update(np.ascontiguousarray(a).tobytes())
    path = CACHE / f"{label}-k{k}-s{seed}-{h.hexdigest()[:12]}.npz"
    if path.exists():
        with np.load(path, allow_pickle=False) as z:
            return Convexification.from_arrays(dict(z))
    conv = convexify(mesh, candidates=k, seed=seed)
    CACHE.mkdir(parents=True, exist_ok=True)
    np.savez(path, **conv.to_arrays())
    return conv


def view_kw(v):
    return {"direction": v[1]} if v[0] == "dir" else {"eye": v[1]}


def raw_groups(graph, kw):
    """Cyclic components of the oriented sort graph: list of node arrays (size > 1)."""
    b, f = oriented_edges(graph, **kw)
    labels, k = strongly_connected_components(graph.n_nodes, b, f)
    size = np.bincount(labels, minlength=k)
    by = np.argsort(labels, kind="stable")
    start = np.cumsum(size) - size
    return [by[start[c]:start[c] + size[c]] for c in np.flatnonzero(size > 1)], (b, f)


def tets_only_cycle(graph, kw) -> int:
    g = graph.tets_only
    b, f = oriented_edges(g, **kw)
    labels, k = strongly_connected_components(g.n_nodes, b, f)
    return int(np.bincount(labels, minlength=k).max()) if k else 1


def cell_table(mesh, conv, graph, group, edges, top: int):
    """The imaginary cells of ``group`` with the most interfaces inside it."""
    m = graph.n_tets
    ing = np.zeros(graph.n_nodes, bool)
    ing[group] = True
    b, f = edges
    inside = ing[b] & ing[f]
    deg = np.bincount(np.r_[b[inside], f[inside]], minlength=graph.n_nodes)
    cells = group[group >= m]
    cells = cells[np.argsort(-deg[cells], kind="stable")]
    contacts = np.bincount(np.asarray(conv.contact_cell, np.int64), minlength=conv.n_cells)
    nfaces = np.diff(conv.cell_face_offsets)
    diag = float(np.linalg.norm(mesh.bounds[1] - mesh.bounds[0]))
    rows = []
    for c in cells[:top]:  # a few cells for the printout
        v = conv.cell_verts(int(c - m))
        rows.append({"cell": int(c - m), "degree_in_group": int(deg[c]), "contacts": int(contacts[c - m]),
                     "faces": int(nfaces[c - m]), "extent": round(float(np.linalg.norm(np.ptp(v, axis=0))) / diag, 3)})
    shrink = {}
    for r in (1, 5, 10):  # diagnostic: drop the r cells of highest degree, recount the group
        drop = np.zeros(graph.n_nodes, bool)
        drop[cells[:r]] = True
        keep = inside & ~drop[b] & ~drop[f]
        loc = np.full(graph.n_nodes, -1)
        loc[group] = np.arange(len(group))
        lab, k = strongly_connected_components(len(group), loc[b[keep]], loc[f[keep]])
        tets_in = np.bincount(lab[group < m], minlength=k)
        shrink[r] = int(tets_in.max()) if k else 0
    return rows, shrink


def peel_draws(mesh, groups, v, res: int) -> int:
    """Tets the GPU draws for one frame of ``res`` x ``res`` pixels with these groups: a tet
    outside groups once, a group's tets once per depth-peeling pass (its most fragments on
    one pixel, plus the empty pass that ends the peel). Counted from the CPU renderer's
    fragments: the same work on any GPU."""
    from tetra_convexify.core.camera import Camera
    from tetra_convexify.core.cpu_render.fragments import iter_fragments

    if not groups:
        return mesh.n_tets
    lo, hi = mesh.bounds
    if v[0] == "dir":
        cam = Camera.fit(mesh.bounds, direction=v[1], width=res, height=res, orthographic=True)
    else:  # look at the centre, wide enough for the bounding sphere (or 150 degrees)
        c, rad = (lo + hi) / 2, float(np.linalg.norm(hi - lo)) / 2
        dist = float(np.linalg.norm(v[1] - c))
        fov = 150.0 if dist <= rad * 1.05 else min(150.0, 2.2 * np.degrees(np.arcsin(rad / dist)))
        cam = Camera(eye=v[1], target=c, fov_deg=fov, width=res, height=res)
    gid = np.full(mesh.n_tets, -1, np.int64)
    for i, g in enumerate(groups):
        gid[np.asarray(g)[np.asarray(g) < mesh.n_tets]] = i
    layers = np.zeros(len(groups), np.int64)
    for _, _, fr in iter_fragments(mesh, cam, with_gradients=False):
        g = gid[fr.tet]
        k = g >= 0
        if k.any():
            key = g[k] * (res * res) + fr.pixel[k]
            u, cnt = np.unique(key, return_counts=True)
            np.maximum.at(layers, u // (res * res), cnt)
    sizes = np.array([int(np.count_nonzero(np.asarray(g) < mesh.n_tets)) for g in groups])
    return int(mesh.n_tets - sizes.sum() + ((layers + 1) * sizes).sum())


def random_directions(n: int, seed: int = 2) -> np.ndarray:
    v = np.random.default_rng(seed).normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def measure(label, mesh, conv, views, top, check=0, windows=False, peel=0):
    graph = build_sort_graph(mesh, conv)
    m = mesh.n_tets
    raw_t, srt_t, raw_sz, raw_im, srt_sz, raw_share, srt_share = [], [], [], [], [], [], []
    win_t, win_sz, draws = [], [], []
    tet_cycle, worst = 1, None
    viol, cyc_pairs, pairs = [], [], []
    for v in views:
        kw = view_kw(v)
        t = time.perf_counter()
        raw = mpvo_order(graph, resolve=False, **kw)
        raw_t.append(time.perf_counter() - t)
        if windows:  # the earlier method: ray windows through the imaginary cells first
            t = time.perf_counter()
            w = mpvo_order(graph, resolve="windows", **kw)
            win_t.append(time.perf_counter() - t)
            win_sz.append(max([len(x) for x in w.groups], default=0))
        t = time.perf_counter()
        res = mpvo_order(graph, **kw)
        srt_t.append(time.perf_counter() - t)
        groups, edges = raw_groups(graph, kw)
        gt = [int(np.sum(g < m)) for g in groups]
        with_tets = [i for i, n in enumerate(gt) if n > 0]
        big = max(with_tets, key=lambda i: gt[i]) if with_tets else None
        raw_sz.append(gt[big] if big is not None else 0)
        raw_im.append(int(np.sum(groups[big] >= m)) if big is not None else 0)
        raw_share.append(sum(gt[i] for i in with_tets) / m)
        if big is not None and (worst is None or gt[big] > worst[0]):
            worst = (gt[big], v, groups[big], edges)
        if check:  # the independent ray-cast checker on the sorted order (groups counted too)
            c = check_order(mesh, res.order, groups=res.groups, resolution=check, **kw)
            viol.append(c.violations)
            cyc_pairs.append(c.cyclic_pairs)
            pairs.append(c.pairs)
        if peel:  # GPU draw work of the frame: raw groups peeled, against what is left
            draws.append((peel_draws(mesh, raw.groups, v, peel), peel_draws(mesh, res.groups, v, peel)))
        sz = [len(g) for g in res.groups]
        srt_sz.append(max(sz) if sz else 0)
        srt_share.append(sum(sz) / m)
        tet_cycle = max(tet_cycle, tets_only_cycle(graph, kw))
    med = lambda a: float(np.median(a))
    out = {"mesh": label, "tets": m, "imaginary_cells": conv.n_cells, "views": len(views),
           "raw": {"views_with_groups": int(np.sum(np.array(raw_sz) > 0)), "largest_max": max(raw_sz),
                   "largest_median": med(raw_sz), "imaginary_in_largest_max": max(raw_im),
                   "share_max": max(raw_share), "share_median": med(raw_share), "sort_s_median": med(raw_t)},
           "sorted": {"views_with_groups": int(np.sum(np.array(srt_sz) > 0)), "largest_max": max(srt_sz),
                      "largest_median": med(srt_sz), "share_max": max(srt_share), "share_median": med(srt_share),
                      "sort_s_median": med(srt_t)},
           "sort_ratio_sorted_over_raw": med(srt_t) / max(med(raw_t), 1e-12),
           "windows": ({"largest_max": max(win_sz), "sort_s_median": med(win_t),
                        "ratio_sorted_over_windows": med(srt_t) / max(med(win_t), 1e-12)} if windows else None),
           "tets_only_largest_cycle": tet_cycle}
    if peel:
        d = np.array(draws, float)
        out["peel"] = {"resolution": peel, "draws_per_tet_raw_median": float(np.median(d[:, 0]) / m),
                       "draws_per_tet_raw_max": float(d[:, 0].max() / m),
                       "draws_per_tet_sorted_max": float(d[:, 1].max() / m)}
    if check:
        out["check"] = {"resolution": check, "violations": int(sum(viol)), "views_with_violations": int(np.sum(np.array(viol) > 0)),
                        "pairs_checked": int(sum(pairs)), "cyclic_pairs_exempt": int(sum(cyc_pairs))}
    if worst is not None:
        rows, shrink = cell_table(mesh, conv, graph, worst[2], worst[3], top)
        out["worst_view"] = [worst[1][0], [round(float(x), 4) for x in worst[1][1]]]
        out["worst_cells"] = rows
        out["worst_tets_without_top"] = shrink
    return out


def fmt_row(r):
    a, b = r["raw"], r["sorted"]
    pct = lambda x: f"{100 * x:.2g}%"
    return (f"| {r['mesh']} | {r['tets']:,} | {r['imaginary_cells']:,} | {a['views_with_groups']} / {b['views_with_groups']} of {r['views']} "
            f"| {a['largest_max']:,} / {a['largest_median']:,.0f} | {b['largest_max']:,} / {b['largest_median']:,.0f} "
            f"| {a['imaginary_in_largest_max']:,} | {pct(a['share_max'])} / {pct(a['share_median'])} "
            f"| {pct(b['share_max'])} / {pct(b['share_median'])} | {r['tets_only_largest_cycle']} "
            f"| {1e3 * a['sort_s_median']:.1f} / {1e3 * b['sort_s_median']:.1f} ms ({r['sort_ratio_sorted_over_raw']:.2f}) |")


HEADER = ("| mesh | tets | imaginary cells | views with groups raw / sorted | largest group raw, max / median "
          "| largest group sorted, max / median | imaginary cells in largest raw group | share in groups raw, max / median "
          "| share sorted, max / median | largest tets-only cycle | sort per view raw / sorted (ratio) |\n"
          "|---|---:|---:|---|---|---|---:|---|---|---:|---|")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("meshes", nargs="*")
    ap.add_argument("--all", action="store_true", help="every mesh in ../shared/data and every sample")
    ap.add_argument("--candidates", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--eyes", type=int, default=0, help="random perspective eyes besides the 26 directions")
    ap.add_argument("--no-cube", action="store_true", help="leave out the 26 cube directions")
    ap.add_argument("--cube-views", type=int, default=26, help="only the first N of the 26 directions")
    ap.add_argument("--dirs", type=int, default=0, help="random orthographic directions besides the others")
    ap.add_argument("--check", type=int, default=0, metavar="RES",
                    help="also count order violations with the ray checker at RES x RES rays per view")
    ap.add_argument("--windows", action="store_true",
                    help="also time the earlier ray-window resolution (mpvo_order(resolve='windows'))")
    ap.add_argument("--peel", type=int, default=0, metavar="RES",
                    help="also count the tets a GPU draws per frame of RES x RES pixels (depth peeling of the groups)")
    ap.add_argument("--top", type=int, default=5)
    ap.add_argument("--json", help="write the results here")
    a = ap.parse_args(argv)
    names = list(a.meshes)
    if a.all:
        names += [n for n in REAL if (DATA / REAL[n]).exists()] + list(SAMPLES)
    if not names:
        ap.error("name a mesh or pass --all")
    results = []
    print(HEADER)
    for name in names:
        label, mesh = load(name)
        t = time.perf_counter()
        conv = cached_convexify(label, mesh, a.candidates, a.seed)
        conv_s = time.perf_counter() - t
        views = [] if a.no_cube else [("dir", d) for d in cube_directions()[:a.cube_views]]
        views += [("eye", e) for e in random_eyes(mesh, a.eyes)]
        views += [("dir", d) for d in random_directions(a.dirs)]
        r = measure(label, mesh, conv, views, a.top, a.check, a.windows, a.peel)
        r["convexify_or_cache_s"] = round(conv_s, 2)
        results.append(r)
        print(fmt_row(r), flush=True)
        if "check" in r:
            print(f"|   {r['mesh']} ray check: {r['check']}", flush=True)
        if "peel" in r:
            p = r["peel"]
            print(f"|   {r['mesh']} GPU draws per frame ({p['resolution']}^2), in tets per tet: raw groups peeled "
                  f"median {p['draws_per_tet_raw_median']:.2f}, max {p['draws_per_tet_raw_max']:.2f}; "
                  f"sorted max {p['draws_per_tet_sorted_max']:.2f}", flush=True)
        if r["windows"]:
            w = r["windows"]
            print(f"|   {r['mesh']} ray windows: largest group {w['largest_max']}, {1e3 * w['sort_s_median']:.1f} ms "
                  f"per view; sorted / windows = {w['ratio_sorted_over_windows']:.2f}", flush=True)
    for r in results:
        if "worst_cells" in r:
            print(f"\n{r['mesh']}: largest raw group in view {r['worst_view']}; its imaginary cells of highest degree:")
            for c in r["worst_cells"]:
                print("   ", c)
            print("    group tets left without the top 1 / 5 / 10 of them:", r["worst_tets_without_top"])
    if a.json:
        Path(a.json).write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    sys.exit(main())
