"""core/native against the numpy reference: orders from both pass the ray checker on the
samples and random views and have the same cyclic groups (SCCs are unique) and level
counts; Tarjan gives the same partition as the numpy SCC on random graphs (and brute
force); a library that fails its self-test, a missing one and a broken file fall back to
numpy, and forcing native then fails with the reason."""
import ctypes
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from tetra_convexify.core import native
from tetra_convexify.core.graph import condensation_order, strongly_connected_components
from tetra_convexify.core.visibility.mpvo import mpvo_order, oriented_edges
from tetra_convexify.core.visibility.order_check import check_order
from tetra_convexify.core.visibility.sortgraph import build_sort_graph
from tetra_convexify.sample_scenes.generators import make_sample, pinwheel_view

from conftest import ROOT

SMALL = {"gears": 2, "blunt_fin": 3, "cavity_sphere": 4, "tunnel_block": 1, "pinwheel_bars": 1,
         "oring_seam": 3, "cube_grid": 3}
_graphs = {}


def sample_graph(name):
    if name not in _graphs:
        from tetra_convexify.core.convexify.cutting import convexify

        mesh = make_sample(name, SMALL[name])
        conv = None if mesh.is_convex() else convexify(mesh, candidates=5, seed=0)
        _graphs[name] = mesh, build_sort_graph(mesh, conv)
    return _graphs[name]


def views(mesh, seed, n=2):
    rng = np.random.default_rng(seed)
    lo, hi = mesh.bounds
    c, r = (lo + hi) / 2, np.linalg.norm(hi - lo)
    out = [{"direction": np.array([0.0, 0.0, 1.0])}]  # along the gear axes: a cycle
    for _ in range(n):
        d = rng.normal(size=3)
        out += [{"eye": c + d / np.linalg.norm(d) * r * rng.uniform(0.8, 3)}, {"direction": rng.normal(size=3)}]
    return out


@pytest.fixture
def reset_native():
    native.reset()
    yield
    native.reset()


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n == "gears" else n for n in sorted(SMALL)])
def test_orders_of_both_kernels_pass_the_checker_with_the_same_groups(name, monkeypatch):
    mesh, g = sample_graph(name)
    vs = views(mesh, seed=len(name))
    if name == "pinwheel_bars":
        vs.append({"eye": pinwheel_view()[0]})
    for view in vs:
        got = {}
        for k in ("numpy", "native"):
            monkeypatch.setenv(native.ENV_KERNEL, k)
            res = mpvo_order(g, mesh=mesh, **view)
            assert res.kernel == k
            assert np.array_equal(np.sort(res.order), np.arange(mesh.n_tets))
            pos = np.empty(mesh.n_tets, int)
            pos[res.order] = np.arange(mesh.n_tets)
            gid = np.full(mesh.n_tets, -1)
            for i, (lo, hi) in enumerate(res.group_spans):  # spans really hold the groups
                assert np.array_equal(np.sort(res.order[lo:hi]), np.sort(res.groups[i]))
                gid[res.groups[i]] = i
            behind, front = oriented_edges(g, **view)
            tt = (behind < mesh.n_tets) & (front < mesh.n_tets)
            b, f = behind[tt], front[tt]
            free = (gid[b] < 0) | (gid[b] != gid[f])
            assert np.all(pos[b][free] < pos[f][free]), (k, view)
            # groups are drawn per pixel; genuine ones (gears, pinwheel) need no order inside
            chk = check_order(mesh, res.order, groups=res.groups, resolution=32, inside_groups=False, **view)
            assert chk.violations == 0, (k, name, view, chk.examples)
            got[k] = (res.levels, sorted(tuple(sorted(x.tolist())) for x in res.groups))
        assert got["native"] == got["numpy"], (name, view)


def brute_scc(n, src, dst):
    reach = np.eye(n, dtype=bool)
    reach[src, dst] = True
    for _ in range(int(np.ceil(np.log2(max(n, 2)))) + 1):
        reach = reach | (reach.astype(np.int64) @ reach.astype(np.int64) > 0)
    return reach & reach.T


@pytest.mark.parametrize("seed", range(8))
def test_native_scc_matches_numpy_and_brute_force(seed, monkeypatch):
    rng = np.random.default_rng(100 + seed)
    n = int(rng.integers(1, 90))
    e = int(rng.integers(0, 4 * n))
    src, dst = rng.integers(0, n, e), rng.integers(0, n, e)  # self-loops and multi-edges too
    out = {}
    for k in ("numpy", "native"):
        monkeypatch.setenv(native.ENV_KERNEL, k)
        labels, c = strongly_connected_components(n, src, dst)
        assert c == len(np.unique(labels)) and labels.min() == 0 and labels.max() == c - 1
        assert np.array_equal(labels[:, None] == labels[None, :], brute_scc(n, src, dst))
        lab2, levels = condensation_order(n, src, dst)
        rank = np.empty(c, int)
        rank[np.concatenate(levels)] = np.arange(c)
        between = lab2[src] != lab2[dst]
        assert np.all(rank[lab2[src][between]] < rank[lab2[dst][between]])
        out[k] = (labels, [len(x) for x in levels])
    a, b = out["numpy"][0], out["native"][0]
    assert np.array_equal(a[:, None] == a[None, :], b[:, None] == b[None, :])
    assert out["numpy"][1] == out["native"][1]  # the same Kahn levels of the condensation


def check_sort_view(n, src, dst, d):
    """tc_sort_view against brute force on the graph src -> dst with interface signs d
    (h = (0, 0, 0, 1): the sign is the plane's d): every node once, each strongly
    connected component of the oriented graph contiguous (the cyclic ones as groups),
    every edge between two components forward, and the level count = Kahn prefix + the
    longest path (in components) of the condensation of what was left."""
    plane = np.zeros((len(src), 4))
    plane[:, 3] = d
    owner = np.concatenate([src, dst])
    by = np.argsort(owner, kind="stable")
    ptr = np.zeros(n + 1, np.int32)
    np.cumsum(np.bincount(owner, minlength=n), out=ptr[1:])
    m = len(src)
    he = native.half_edges(ptr, np.where(by < m, by, by - m), np.concatenate([dst, src])[by], by < m)
    h = np.array([0, 0, 0, 1.0])
    # the queue's two loops (with branches when imaginary rows hold under a twentieth of the
    # half-edges, here all nodes counted as tets; branch-free otherwise, here none) agree
    seq, spans, levels, left, sgn, _ = native.sort_view(n, ptr, he, src, dst, plane, h, n_tets=n)
    other = native.sort_view(n, ptr, he, src, dst, plane, h, n_tets=0)
    for a, z in zip((seq, spans, levels, left, sgn), other):
        assert np.array_equal(a, z)
    assert sorted(seq.tolist()) == list(range(n))
    b = np.where(sgn > 0, src, dst)[sgn != 0]
    f = np.where(sgn > 0, dst, src)[sgn != 0]
    same = brute_scc(n, b, f)
    pos = np.empty(n, int)
    pos[seq] = np.arange(n)
    comp = same.argmax(axis=1)  # a representative per node
    assert np.all((pos[b] < pos[f]) | (comp[b] == comp[f]))
    for c in np.unique(comp):
        p = np.sort(pos[comp == c])
        assert p[-1] - p[0] == len(p) - 1  # contiguous
    cyclic = sorted(tuple(sorted(seq[a:z].tolist())) for a, z in spans)
    assert cyclic == sorted(tuple(np.flatnonzero(comp == c).tolist()) for c in np.unique(comp) if (comp == c).sum() > 1)
    # levels: Kahn on the nodes with no predecessor chain into a cycle, then longest paths
    indeg = np.bincount(f, minlength=n)
    done, front, kahn = np.zeros(n, bool), list(np.flatnonzero(indeg == 0)), 0
    while front:
        kahn += 1
        done[front] = True
        nxt = []
        for u in front:
            for v in f[b == u]:
                indeg[v] -= 1
                if indeg[v] == 0:
                    nxt.append(v)
        front = nxt
    assert left == n - done.sum()
    rest = np.flatnonzero(~done)
    if len(rest):
        reps = np.unique(comp[rest])
        height = {}
        for c in sorted(reps, key=lambda c: -pos[comp == c].min()):  # sinks first: reverse order
            succ = {comp[v] for u in np.flatnonzero(comp == c) for v in f[b == u] if comp[v] != c}
            height[c] = 1 + max((height[x] for x in succ), default=0)
        kahn += max(height.values())
    assert levels == kahn
    return left, len(spans)


@pytest.mark.skipif(native.kernel() != "native", reason="the native library does not load here")
def test_a_graphs_view_kernel_serves_many_views_and_refuses_tables_that_do_not_match():
    """The kernel bound once per graph (its addresses taken once): every view gets outputs
    of its own (an order kept from one view is not overwritten by the next), each equal
    to a kernel made for that view alone; the groups step equals the one-call wrapper; and
    tables that do not match (a short plane array, a cut ptr, a half-edge to a node that
    does not exist) raise instead of reading past an array."""
    from tetra_convexify.core.visibility.sortgraph import native_kernel, native_tables
    from tetra_convexify.core.visibility.tet_pairs import _pair_inputs

    mesh, g = sample_graph("gears")
    k = native_kernel(g)
    assert native_kernel(g) is k
    ptr, he = native_tables(g)
    rng = np.random.default_rng(5)
    hs = [np.r_[rng.normal(size=3), float(i % 2)] for i in range(6)]
    kept = [k.sort(h) for h in hs]
    pts, tol, bmask, tets = _pair_inputs(g, mesh)
    for h, out in zip(hs, kept):
        fresh = native.ViewKernel(g.n_nodes, ptr, he.copy(), g.src, g.dst, g.plane.copy(), g.n_tets).sort(h)
        for a, b in zip(out, fresh):
            assert np.array_equal(a, b)
        seq, spans, _, _, sgn, _ = out
        if len(spans):
            view = h[:3] if h[3] else None
            direction = None if h[3] else -h[:3] / np.linalg.norm(h[:3])
            got = k.order_groups(sgn, seq, spans, tets, pts, bmask, view, direction, tol)
            ref = native.order_groups(g.n_nodes, g.n_tets, ptr, he, sgn, seq, spans, tets, pts, bmask, view, direction,
                                      tol)
            assert np.array_equal(got[0], ref[0]) and len(got[1]) == len(ref[1])
            # the same call's tet order and count of groups reordered (two or more tets)
            new, _, order, n_multi = k.order_groups(sgn, seq, spans, tets, pts, bmask, view, direction, tol,
                                                    with_order=True)
            assert np.array_equal(new, got[0]) and np.array_equal(order, new[new < g.n_tets])
            assert n_multi == sum(np.count_nonzero(seq[a:b] < g.n_tets) >= 2 for a, b in spans)
    assert any(len(out[1]) for out in kept)  # the gears cycle in some of these views
    with pytest.raises(ValueError, match="do not match"):
        native.ViewKernel(g.n_nodes, ptr, he, g.src, g.dst, g.plane[:-1], g.n_tets)
    with pytest.raises(ValueError, match="do not match"):
        native.ViewKernel(g.n_nodes - 1, ptr[:-1], he, g.src, g.dst, g.plane, g.n_tets)
    bad = he.copy()
    bad[7, 0] = g.n_nodes  # a half-edge to a node that does not exist
    with pytest.raises(ValueError, match="do not match"):
        native.ViewKernel(g.n_nodes, ptr, bad, g.src, g.dst, g.plane, g.n_tets)
    with pytest.raises(ValueError, match="do not match"):
        k.order_groups(kept[0][4], kept[0][0], kept[0][1], tets[:-1], pts, bmask, None, [0, 0, 1.0], tol)


@pytest.mark.skipif(native.kernel() != "native", reason="the native library does not load here")
@pytest.mark.parametrize("seed", range(6))
def test_sort_view_on_random_cyclic_graphs(seed):
    rng = np.random.default_rng(300 + seed)
    n = int(rng.integers(5, 120))
    e = int(rng.integers(n, 3 * n))
    src = rng.integers(0, n, e).astype(np.int32)
    dst = rng.integers(0, n, e).astype(np.int32)
    keep = src != dst
    src, dst = src[keep], dst[keep]
    check_sort_view(n, src, dst, rng.choice([-1.0, 1.0, 1.0, 1.0, 0.0], len(src)))


@pytest.mark.skipif(native.kernel() != "native", reason="the native library does not load here")
@pytest.mark.parametrize("seed", range(10))
def test_sort_view_peels_chains_behind_small_cycles(seed):
    # the shape of a convexified mesh's stall: a DAG (edges from lower to higher rank)
    # with a few small planted cycles, so that the queue stalls several times and most
    # nodes left at a stall only wait behind a cycle; edges listed in random direction
    rng = np.random.default_rng(500 + seed)
    n = int(rng.integers(40, 160))
    rank = rng.permutation(n)
    e = int(rng.integers(n, 3 * n))
    a, b = rng.integers(0, n, e), rng.integers(0, n, e)
    keep = a != b
    a, b = a[keep], b[keep]
    lo, hi = np.where(rank[a] < rank[b], a, b), np.where(rank[a] < rank[b], b, a)
    cyc = []
    for _ in range(int(rng.integers(1, 6))):  # planted cycles of 2 to 5 nodes
        c = rng.choice(n, int(rng.integers(2, 6)), replace=False)
        cyc += list(zip(c, np.roll(c, -1)))
    cyc = np.array(cyc)
    lo, hi = np.r_[lo, cyc[:, 0]], np.r_[hi, cyc[:, 1]]
    flip = rng.random(len(lo)) < 0.5  # stored either way round, the sign says which
    src = np.where(flip, hi, lo).astype(np.int32)
    dst = np.where(flip, lo, hi).astype(np.int32)
    left, groups = check_sort_view(n, src, dst, np.where(flip, -1.0, 1.0))
    assert left > 0 and groups >= 1


@pytest.mark.parametrize("seed", range(6))
def test_connected_components_native_equals_numpy_and_brute_force(seed, monkeypatch):
    from tetra_convexify.core.graph import connected_components

    rng = np.random.default_rng(400 + seed)
    n = int(rng.integers(1, 200))
    m = int(rng.integers(0, 2 * n))
    a, b = rng.integers(0, n, m), rng.integers(0, n, m)
    got = {}
    for k in ("numpy", "native"):
        if k == "native" and native.kernel() != "native":
            continue
        monkeypatch.setenv(native.ENV_KERNEL, k)
        got[k] = connected_components(n, a, b)
    reach = brute_scc(n, np.r_[a, b], np.r_[b, a])  # undirected: reachability both ways
    want = reach.argmax(axis=1)  # the smallest node each one reaches
    for k, lab in got.items():
        assert np.array_equal(lab, want), k


@pytest.mark.skipif(native.kernel() != "native", reason="the native library does not load here")
def test_union_convexity_native_equals_numpy(monkeypatch):
    # merging._union_convex against native.union_convex on cells of random points and
    # triangles (the arithmetic only: same decisions, row by row), with planes through cell
    # vertices so that many tests sit near the tolerance
    from tetra_convexify.core.convexify import merging
    from tetra_convexify.core.geometry.tolerance import COPLANAR_COS

    rng = np.random.default_rng(17)
    nc, per_v, per_t = 40, 8, 10
    verts = rng.normal(size=(nc * per_v, 3))
    vo = np.arange(0, nc * per_v + 1, per_v)
    to = np.arange(0, nc * per_t + 1, per_t)
    tris = (np.repeat(vo[:-1], per_t)[:, None] + rng.integers(0, per_v, (nc * per_t, 3))).astype(np.int64)
    n = rng.normal(size=(len(tris), 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    # every vertex behind each plane, the farthest ones 0 to 0.31 in front of it (tol 0.3)
    d = -(n @ verts.T).max(axis=1) + rng.choice([0.0, 0.0, 0.1, 0.29, 0.31], len(tris))
    usable = rng.random(len(tris)) < 0.8
    cut_planes = np.c_[n[:8], d[:8]]
    cut_planes[:4, :3] = n[:4]  # some cuts coplanar with triangles
    rows = np.stack([rng.integers(0, nc, 400), rng.integers(0, nc, 400), rng.integers(0, 8, 400)], axis=1)
    nat = merging._union_convex(rows, verts, tris, vo, to, n, d, usable, cut_planes, 0.3)
    monkeypatch.setenv(native.ENV_KERNEL, "numpy")
    ref = merging._union_convex(rows, verts, tris, vo, to, n, d, usable, cut_planes, 0.3)
    assert 20 < ref.sum() < len(rows) - 20 and np.array_equal(nat, ref), (ref.sum(), (nat != ref).sum())
    assert native.union_convex(rows + [nc, 0, 0], verts, tris, vo, to, n, d, usable, cut_planes, 0.3,
                               COPLANAR_COS) is None  # a cell out of range: the reference runs


@pytest.mark.parametrize("n", [200_000])
def test_native_scc_on_a_long_cycle_and_a_long_chain(n, monkeypatch):
    # deep recursion in a recursive Tarjan: the iterative one must handle it (the numpy
    # colouring needs one round per node here, so only the native path runs this size)
    monkeypatch.setenv(native.ENV_KERNEL, "native")
    ring = np.arange(n)
    labels, c = strongly_connected_components(n, ring, (ring + 1) % n)
    assert c == 1
    labels, c = strongly_connected_components(n, ring[:-1], ring[1:])
    assert c == n and np.all(np.diff(labels[np.argsort(labels)]) == 1)


_CDLL = ctypes.CDLL


class _WrongScc:
    """The real library, but tc_scc puts every node into its own component."""

    def __init__(self, path):
        self._lib = _CDLL(path)
        native._bind(self._lib)

        def wrong(n, ptr, adj, labels, level):
            k = self._lib.tc_scc(n, ptr, adj, labels, level)
            labels[:] = np.arange(n)
            return k
        wrong.restype, wrong.argtypes = None, None
        self.tc_scc = wrong

    def __getattr__(self, name):
        return getattr(self._lib, name)


def test_self_test_failure_missing_and_broken_library_fall_back(reset_native, monkeypatch, tmp_path):
    monkeypatch.delenv(native.ENV_KERNEL, raising=False)
    assert native.kernel() == "native", native.status()  # the real library passes
    path = native.status()["library"]
    native.reset()
    monkeypatch.setattr(native.ctypes, "CDLL", _WrongScc)
    assert native.kernel() == "numpy"
    assert "scc self-test" in native.status()["reason"]
    monkeypatch.undo()
    for bad in (tmp_path / "missing.so", tmp_path / "garbage.so"):
        if bad.name == "garbage.so":
            bad.write_bytes(b"not a library")
        native.reset()
        monkeypatch.setenv(native.ENV_LIB, str(bad))
        assert native.kernel() == "numpy" and str(bad) in native.status()["reason"]
        assert native.label().startswith("Kernels: numpy")
        monkeypatch.setenv(native.ENV_KERNEL, "native")
        with pytest.raises(native.NativeUnavailable, match="cannot run"):
            native.kernel()
        assert "cannot run" in native.label()  # the panel line never raises
        monkeypatch.delenv(native.ENV_KERNEL)
    # the sort still works (numpy) with the library gone
    native.reset()
    mesh, g = sample_graph("tunnel_block")
    res = mpvo_order(g, mesh=mesh, direction=[0.2, 0.5, 1.0])
    assert res.kernel == "numpy"
    monkeypatch.setenv(native.ENV_LIB, path)
    native.reset()
    assert mpvo_order(g, mesh=mesh, direction=[0.2, 0.5, 1.0]).kernel == "native"


def test_cli_json_says_which_kernel_ran(tmp_path):
    from tetra_convexify.core.mesh.writers import write_mesh

    path = tmp_path / "block.off"
    write_mesh(make_sample("tunnel_block", 1), path)
    for forced in ("numpy", "native"):
        env = {**os.environ, native.ENV_KERNEL: forced}
        for args in (["info", path], ["sort", path, "--direction", "0", "0", "1", "--candidates", "2"]):
            r = subprocess.run([sys.executable, "-m", "tetra_convexify.cli", *map(str, args)], env=env,
                               capture_output=True, text=True, cwd=ROOT, timeout=600)
            assert r.returncode == 0, r.stderr
            assert json.loads(r.stdout)["kernel"] == forced
    env = {**os.environ, native.ENV_KERNEL: "native", native.ENV_LIB: str(tmp_path / "none.so")}
    r = subprocess.run([sys.executable, "-m", "tetra_convexify.cli", "info", str(path)], env=env,
                       capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert r.returncode == 2 and r.stderr.startswith("error: ") and "none.so" in r.stderr


def test_triangle_primitives_are_bit_equal_to_numpy(monkeypatch):
    """Same bits and same order: the convexification takes the same decisions."""
    from tetra_convexify.core.geometry.surfaces import manifold_edge_pairs, surface_volume
    from tetra_convexify.core.geometry.triangles import triangle_planes

    rng = np.random.default_rng(7)
    for t in range(60):
        nv, nt = int(rng.integers(3, 200)), int(rng.integers(0, 400))
        v = rng.normal(size=(nv, 3)) * 10 ** rng.uniform(-3, 3) + rng.normal(size=3) * 100
        tris = rng.integers(0, nv, (nt, 3))
        if nt and t % 3 == 0:
            tris[0, 1] = tris[0, 0]  # a zero-area triangle keeps a zero normal
        got = {}
        for k in ("numpy", "native"):
            monkeypatch.setenv(native.ENV_KERNEL, k)
            got[k] = (*triangle_planes(v, tris), surface_volume(v, tris), *manifold_edge_pairs(tris, nv))
        for a, b in zip(got["numpy"], got["native"]):
            assert np.array_equal(a, b), t
    # far vertex distances need manifold edges: a closed surface (the gears' boundary), jittered
    from tetra_convexify.core.geometry.surfaces import far_vertex_distances

    gears = make_sample("gears", 2)
    surf = gears.boundary_faces.astype(np.int64)
    for t in range(3):
        v = gears.points + rng.normal(scale=1e-3 * t, size=gears.points.shape)
        n, d, _ = triangle_planes(v, surf)
        got = {}
        for k in ("numpy", "native"):
            monkeypatch.setenv(native.ENV_KERNEL, k)
            got[k] = far_vertex_distances(v, surf, n, d)
        assert len(got["numpy"][0]) == 3 * len(surf) // 2
        for a, b in zip(got["numpy"], got["native"]):
            assert np.array_equal(a, b), t
    v, tris, nv = v, surf, len(v)
    # an index out of range: the reference's IndexError, not a crash in C
    monkeypatch.setenv(native.ENV_KERNEL, "native")
    assert native.triangle_planes(v, tris + nv) is None and native.manifold_edge_pairs(tris + nv, nv) is None
    with pytest.raises(IndexError):
        triangle_planes(v, tris + nv)


@pytest.mark.parametrize("name", ["fire_room", "bucky"])
def test_both_kernels_on_real_meshes(shared_data, name, monkeypatch):
    """Real meshes whose convexification is quick (fire_room: 4 cells, bucky: convex)."""
    from tetra_convexify.core.convexify.cutting import convexify
    from tetra_convexify.core.mesh.readers import read_mesh

    mesh = read_mesh(shared_data / name / f"{name}.off")
    g = build_sort_graph(mesh, convexify(mesh, seed=0))
    for view in views(mesh, seed=1, n=1):
        for k in ("numpy", "native"):
            monkeypatch.setenv(native.ENV_KERNEL, k)
            res = mpvo_order(g, mesh=mesh, **view)
            chk = check_order(mesh, res.order, groups=res.groups, resolution=32, **view)
            assert res.kernel == k and chk.pairs > 1000 and chk.violations == 0, (name, k, view, chk.examples)


@pytest.mark.skipif(native.kernel() != "native", reason="the native library does not load here")
def test_array_arguments_read_only_empty_and_wrong_ones():
    """The kernels' array argtype: a read-only array gives the same results as a writable
    copy, an empty one is accepted, and a wrong dtype or a strided view is refused (as
    numpy's ndpointer refused them) instead of being read as something else."""
    rng = np.random.default_rng(3)
    v, t = rng.random((40, 3)), rng.integers(0, 40, (50, 3))
    ro_v, ro_t = v.copy(), t.copy()
    ro_v.flags.writeable = ro_t.flags.writeable = False
    for a, b in zip(native.triangle_planes(v, t), native.triangle_planes(ro_v, ro_t)):
        assert np.array_equal(a, b)
    assert all(len(x) == 0 for x in native.triangle_planes(v, np.zeros((0, 3), np.int64)))
    lib = native.library()
    n, d, area = np.empty((50, 3)), np.empty(50), np.empty(50)
    with pytest.raises(ctypes.ArgumentError):
        lib.tc_triangle_planes(40, v.astype(np.float32), 50, t, n, d, area)
    with pytest.raises(ctypes.ArgumentError):
        lib.tc_triangle_planes(40, np.repeat(v, 2, axis=0)[::2], 50, t, n, d, area)
