"""Compiled kernels (src/kernels.c) through ctypes, with the numpy code as the reference.

The library is looked up, in order: the file named by ``TETRA_CONVEXIFY_NATIVE_LIB``;
the platform wheel ``tetra_convexify_native`` that the extension zip installs; in a
development checkout, .cache/native/<platform>/ (built from the source on first use).
At first use a self-test runs every kernel on small cases with known answers; when the
library is missing or a test fails, ``kernel()`` says "numpy" and callers take the numpy
path. ``TETRA_CONVEXIFY_KERNEL=numpy|native`` forces one (native raises NativeUnavailable
when it cannot run). ctypes releases the GIL during every call.
"""
from __future__ import annotations

import ctypes
import importlib.util
import os
import threading
from pathlib import Path

import numpy as np

ENV_KERNEL = "TETRA_CONVEXIFY_KERNEL"
ENV_LIB = "TETRA_CONVEXIFY_NATIVE_LIB"
ABI = 11  # must equal TC_ABI in src/common.h


class NativeUnavailable(RuntimeError):
    """The native kernels were forced but cannot run (the message says why)."""


_lock = threading.Lock()
_state: dict | None = None  # {"lib": CDLL | None, "path": str | None, "reason": str}

class _ArrayArg:
    """An argtype taking a C-contiguous numpy array of one dtype, as ndpointer does, for
    less: a convexification makes some 300,000 kernel calls, and ndpointer's checks plus
    ``a.ctypes`` made a small piece's call about twice as slow (bench/call_overhead.py)."""

    def __init__(self, dtype):
        self.dtype = np.dtype(dtype)

    def from_param(self, a):
        if type(a) is not np.ndarray or a.dtype != self.dtype or not a.flags.c_contiguous:
            raise TypeError(f"expected a C-contiguous {self.dtype} array, got "
                            f"{getattr(a, 'dtype', type(a).__name__)}")
        if a.flags.writeable and a.nbytes:
            return ctypes.byref(ctypes.c_char.from_buffer(a))  # a pointer to its first byte
        return ctypes.c_void_p(a.ctypes.data)  # read-only or empty: the slower way


_i32p, _i8p, _u8p, _f64p = (_ArrayArg(t) for t in (np.int32, np.int8, np.uint8, np.float64))
_i32 = ctypes.c_int32
_i32ref = ctypes.POINTER(ctypes.c_int32)


def _candidates():
    env = os.environ.get(ENV_LIB)
    if env:
        yield Path(env), f"{ENV_LIB}={env}"
        return
    spec = importlib.util.find_spec("tetra_convexify_native")
    if spec is not None and spec.submodule_search_locations:
        for loc in spec.submodule_search_locations:
            for f in sorted(Path(loc).glob("*tetra_kernels.*")):
                if f.suffix in (".so", ".dll", ".dylib"):
                    yield f, "wheel tetra_convexify_native"
    from .build import NativeBuildError, dev_library

    try:
        dev = dev_library(build=True)
    except NativeBuildError as e:
        yield None, f"development build failed: {e}"
        return
    if dev is not None:
        yield dev, "development build"


def _bind(lib):
    lib.tc_abi_version.restype = _i32
    lib.tc_abi_version.argtypes = []
    lib.tc_scc.restype = _i32
    lib.tc_scc.argtypes = [_i32, _i32p, _i32p, _i32p, ctypes.c_void_p]
    i64, f64ref = ctypes.c_int64, ctypes.POINTER(ctypes.c_double)
    i64p = _ArrayArg(np.int64)
    lib.tc_triangle_planes.restype = _i32
    lib.tc_triangle_planes.argtypes = [i64, _f64p, i64, i64p, _f64p, _f64p, _f64p]
    lib.tc_surface_volume.restype = _i32
    lib.tc_surface_volume.argtypes = [i64, _f64p, i64, i64p, _f64p, f64ref]
    lib.tc_manifold_edge_pairs.restype = i64
    lib.tc_manifold_edge_pairs.argtypes = [i64, i64, i64p, i64p, i64p, i64p]
    lib.tc_tet_pairs.restype = _i32
    lib.tc_tet_pairs.argtypes = [i64, _f64p, i64, i64p, i64p, _i32, _f64p, ctypes.c_double, _i8p]
    lib.tc_near_pairs.restype = i64
    lib.tc_near_pairs.argtypes = [i64, _f64p, _f64p, i64p, _i32, i64, i64p, i64p]
    lib.tc_group_pairs.restype = i64
    lib.tc_group_pairs.argtypes = [i64, _f64p, _i32p, _u8p, _i32, _f64p, ctypes.c_double, i64, i64p, i64p, _i8p]
    lib.tc_order_groups.restype = _i32
    lib.tc_order_groups.argtypes = [_i32, _i32, _i32p, _i32p, _i8p, _i32p, _i32, i64p, _i32p, _f64p, _u8p, _i32,
                                    _f64p, ctypes.c_double, _i32p, _i32p, ctypes.c_void_p, ctypes.c_void_p]
    lib.tc_far_vertex_distances.restype = _i32
    lib.tc_far_vertex_distances.argtypes = [i64, _f64p, i64, i64p, _f64p, _f64p, i64, i64p, i64p, i64p, i64p,
                                            _f64p, _f64p]
    lib.tc_cells_beyond.restype = i64
    lib.tc_cells_beyond.argtypes = [i64, _f64p, i64, i64p, i64, i64p, i64p, ctypes.c_double, ctypes.c_double,
                                    ctypes.c_double, ctypes.c_double, _i32, ctypes.c_double, _u8p, i64, i64p, i64p]
    lib.tc_union_convex.restype = _i32
    lib.tc_union_convex.argtypes = [i64, i64p, i64, _f64p, i64, i64p, i64, i64p, i64p, _f64p, _f64p, _u8p, i64,
                                    _f64p, ctypes.c_double, ctypes.c_double, _u8p]
    lib.tc_components.restype = _i32
    lib.tc_components.argtypes = [i64, i64, i64p, i64p, i64p]
    lib.tc_sort_view.restype = _i32
    lib.tc_sort_view.argtypes = [_i32, _i32, _i32p, _i32p, _i32p, _i32p, _f64p, _f64p, _i8p,
                                 _i32p, _i32p, _i32ref, _i32ref, _i32, ctypes.c_void_p]
    # the same two kernels taking plain addresses, for ViewKernel (which checked the arrays
    # once): new function objects on the same entry points, the checked bindings unchanged
    vp = ctypes.c_void_p

    def by_address(f, restype, *argtypes):
        return ctypes.CFUNCTYPE(restype, *argtypes)(ctypes.cast(f, vp).value)

    lib.tc_sort_view_addr = by_address(lib.tc_sort_view, _i32, _i32, _i32, *[vp] * 11, _i32, vp)
    lib.tc_order_groups_addr = by_address(lib.tc_order_groups, _i32, _i32, _i32, vp, vp, vp, vp, _i32, vp, vp, vp, vp,
                                          _i32, vp, ctypes.c_double, vp, vp, vp, vp)


def _load() -> dict:
    reasons = []
    for path, where in _candidates():
        if path is None:
            reasons.append(where)
            continue
        try:
            lib = ctypes.CDLL(str(path))
            _bind(lib)
            abi = lib.tc_abi_version()
            if abi != ABI:
                raise OSError(f"library ABI {abi}, loader expects {ABI}")
            self_test(lib)
        except (OSError, AttributeError, AssertionError) as e:
            reasons.append(f"{path} ({where}): {type(e).__name__}: {e}")
            continue
        return {"lib": lib, "path": str(path), "reason": f"loaded from {where}"}
    return {"lib": None, "path": None, "reason": "; ".join(reasons) or "no native library found"}


def library():
    """The loaded, self-tested ctypes library, or None (``status()['reason']`` says why)."""
    global _state
    if _state is None:
        with _lock:
            if _state is None:
                _state = _load()
    return _state["lib"]


def reset() -> None:
    """Forget the loaded library (tests: load again with another environment)."""
    global _state
    with _lock:
        _state = None


def kernel() -> str:
    """"native" or "numpy": the path the hot kernels take now."""
    want = os.environ.get(ENV_KERNEL, "").strip().lower()
    if want == "numpy":
        return "numpy"
    if want not in ("", "auto", "native"):
        raise NativeUnavailable(f"{ENV_KERNEL}={want!r}: expected numpy, native or auto")
    if library() is not None:
        return "native"
    if want == "native":
        raise NativeUnavailable(f"{ENV_KERNEL}=native but the native library cannot run: {_state['reason']}")
    return "numpy"


def status() -> dict:
    """{"kernel", "library", "reason"} for reports (cli info, the panel)."""
    k = kernel()
    return {"kernel": k, "library": _state["path"] if _state else None,
            "reason": _state["reason"] if _state else f"{ENV_KERNEL}=numpy"}


# ---------------------------------------------------------------------- wrappers

def _c32(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.int32)


def scc(n: int, ptr: np.ndarray, adj: np.ndarray, lib=None):
    """Tarjan's SCC of the CSR graph (ptr (n+1,), adj): (labels (n,) numbered in
    topological order of the condensation, level (k,) Kahn level of each component)."""
    lib = lib or library()
    labels = np.empty(n, dtype=np.int32)
    level = np.empty(max(n, 1), dtype=np.int32)
    k = lib.tc_scc(int(n), _c32(ptr), _c32(adj) if len(adj) else np.zeros(1, np.int32), labels,
                   level.ctypes.data_as(ctypes.c_void_p))
    if k < 0:
        raise MemoryError("tc_scc: out of memory") if k == -1 else ValueError("tc_scc: bad input")
    return labels, level[:k]


class ViewKernel:
    """One graph's per-view kernels (tc_sort_view, then tc_order_groups on the groups it
    leaves) with the graph's arrays checked and their addresses taken once. Per view only
    the viewer and one block of outputs cross into C (bench/call_overhead.py compares it
    with passing every table per view).

    n nodes (tets 0..n_tets-1), ptr (n+1,) int32, he (2e, 2) int32 (other, iface*2 +
    is_dst), src/dst (e,) int32, plane (e, 4) float64. Arrays of another dtype or layout
    are converted (and kept) here, so every address stays valid while the kernel lives."""

    def __init__(self, n: int, ptr, he, src, dst, plane, n_tets: int = 0, lib=None):
        self.lib = lib or library()
        if self.lib is None:
            raise NativeUnavailable("the native library is not loaded")
        ptr, he = _c32(ptr), _c32(he).reshape(-1)
        self.n, self.n_tets = int(n), int(n_tets)
        self.e = len(he) // 4 if src is None else len(src)  # src None: a kernel for order_groups only
        if src is None:
            src = dst = np.zeros(0, np.int32)
            plane = np.zeros(0)
        src, dst, plane = _c32(src), _c32(dst), _f64(plane).reshape(-1)
        if len(ptr) != self.n + 1 or len(he) != 2 * int(ptr[-1]) or len(he) > 4 * self.e or (
                len(src) and (len(dst) != self.e or len(plane) != 4 * self.e)) or (
                # the kernels index with these without checks: once per graph, here
                self.n and (ptr[0] != 0 or np.any(np.diff(ptr) < 0))) or (
                len(he) and (he[0::2].min() < 0 or he[0::2].max() >= self.n or he[1::2].min() < 0
                             or (he[1::2] >> 1).max() >= self.e)):
            raise ValueError(f"ViewKernel: tables of {self.n} nodes and {self.e} interfaces do not match")
        self._sortable = len(src) == self.e
        # the arrays, kept alive for their addresses (a dummy where one is empty)
        self._keep = [a if len(a) else np.zeros(4) for a in (ptr, he, src, dst, plane)]
        self._graph = tuple(a.ctypes.data for a in self._keep)
        self._sort, self._groups = self.lib.tc_sort_view_addr, self.lib.tc_order_groups_addr
        self._pairs = None  # (tets, pts, bmask) and their addresses, bound on first use

    def sort(self, h):
        """(seq (n,) int32 all nodes back to front, spans (g, 2) int64 [start, end) of the
        cyclic groups in seq, levels, stalled (nodes left when the plain Kahn sort
        stalled), sgn (e,) int8 the interfaces' signs at h, order (n_tets,) int64 the tets
        of seq) for the homogeneous viewer h (4,): (eye, 1) or (-direction, 0)."""
        n, e, m = self.n, self.e, self.n_tets
        if not self._sortable:
            raise ValueError("this ViewKernel was made without the interfaces' planes")
        h = _f64(h)
        if h.shape != (4,):
            raise ValueError("h must be the viewer's homogeneous point (4,)")
        # the outputs in one block: order (8m), seq (4n), group bounds (4(n+1)), signs (e)
        buf = np.empty(8 * m + 8 * n + 4 + max(e, 1), np.uint8)
        base = buf.ctypes.data
        o_seq, o_gp, o_sgn = 8 * m, 8 * m + 4 * n, 8 * m + 8 * n + 4
        cnt = (ctypes.c_int32 * 2)()
        left = self._sort(n, e, *self._graph, h.ctypes.data, base + o_sgn, base + o_seq, base + o_gp,
                          ctypes.byref(cnt, 0), ctypes.byref(cnt, 4), m, base if m else None)
        if left < 0:
            raise MemoryError("tc_sort_view: out of memory") if left == -1 else ValueError("tc_sort_view: bad input")
        seq = buf[o_seq:o_gp].view(np.int32)
        spans = buf[o_gp:o_gp + 8 * cnt[0]].view(np.int32).reshape(-1, 2).astype(np.int64)
        return seq, spans, cnt[1], left, buf[o_sgn:o_sgn + e].view(np.int8), buf[:8 * m].view(np.int64)

    def order_groups(self, sgn, seq, spans, tets, pts, bmask, eye=None, direction=None, tol: float = 0.0,
                     with_order: bool = False):
        """tet_pairs.order_groups in one call: sgn (e,) int8 the view's signs, seq (n,)
        the order with each group contiguous, spans (g, 2) the groups' [start, end) in
        seq, tets (n_tets, 4) int32 into pts (p, 3) float64, bmask (n_tets,) uint8 the
        boundary local faces (checked and bound on first use; the same arrays again cost
        nothing). Returns (new seq (n,) int32, groups still cyclic: list of tet arrays);
        ``with_order``: also the tets of the new seq (n_tets,) int64 and the number of
        groups of two or more tets (those reordered), both counted in the same call."""
        n, m = self.n, self.n_tets
        given = (tets, pts, bmask)
        if self._pairs is None or any(a is not b for a, b in zip(self._pairs[0], given)):
            t, p, b = _c32(tets).reshape(-1), _f64(pts).reshape(-1), np.ascontiguousarray(bmask, np.uint8)
            if len(t) != 4 * m or len(b) != m or len(p) % 3 or (m and (int(t.max()) >= len(p) // 3 or t.min() < 0)):
                raise ValueError("order_groups: tets, points and boundary masks do not match the graph")
            keep = (t if m else np.zeros(4, np.int32), p if len(p) else np.zeros(3), b if m else np.zeros(1, np.uint8))
            self._pairs = (given, keep, tuple(a.ctypes.data for a in keep))
        sgn = np.ascontiguousarray(sgn, np.int8)
        seq = np.array(seq, dtype=np.int32)  # a copy: the kernel reorders it in place
        spans = np.ascontiguousarray(spans, np.int64).reshape(-1, 2)
        if len(sgn) < self.e or len(seq) != n:
            raise ValueError("order_groups: signs or order do not match the graph")
        cyc = np.empty(2 * max(m, 1) + 2, np.int32)  # the groups' tets, their bounds, the multi-tet count
        order = np.empty(m, np.int64) if with_order else None
        view = _f64(eye if eye is not None else direction)
        k = self._groups(n, m, self._graph[0], self._graph[1], sgn.ctypes.data, seq.ctypes.data, len(spans),
                         spans.ctypes.data, *self._pairs[2], int(eye is not None), view.ctypes.data, float(tol),
                         cyc.ctypes.data, cyc.ctypes.data + 4 * max(m, 1), cyc.ctypes.data + 4 * (2 * max(m, 1) + 1),
                         order.ctypes.data if with_order and m else None)
        if k < 0:
            raise MemoryError("tc_order_groups: out of memory") if k == -1 else ValueError("tc_order_groups: bad input")
        cptr = cyc[max(m, 1):]
        groups = [cyc[cptr[i]:cptr[i + 1]].copy() for i in range(k)]
        return (seq, groups, order, int(cyc[-1])) if with_order else (seq, groups)


def sort_view(n: int, ptr: np.ndarray, he: np.ndarray, src: np.ndarray, dst: np.ndarray,
              plane: np.ndarray, h: np.ndarray, lib=None, n_tets: int | None = None):
    """Orientation + in-degrees + Kahn + SCC of a stall, in one call (``ViewKernel.sort``
    on a kernel made for this call). Returns (seq, spans, levels, stalled, sgn); with
    ``n_tets``, a sixth item: the tets (nodes below n_tets) of seq as int64, in its order."""
    out = ViewKernel(n, ptr, he, src, dst, plane, n_tets or 0, lib).sort(h)
    return out[:5] if n_tets is None else out


def _f64(a):
    return np.ascontiguousarray(a, dtype=np.float64)


def _tri_args(verts, tris):
    v = _f64(verts)
    t = np.ascontiguousarray(tris, dtype=np.int64)
    if v.ndim != 2 or v.shape[1] != 3 or t.ndim != 2 or t.shape[1] != 3:
        return None
    return v, t


def triangle_planes(verts, tris, lib=None):
    """(normals (t, 3), offsets (t,), areas (t,)) bit-equal to geometry.triangles'
    numpy reference; None when the input is not plain (v, 3) / (t, 3) arrays with
    indices in range (the caller then runs the reference, which raises or wraps)."""
    args = _tri_args(verts, tris)
    if args is None:
        return None
    v, t = args
    nt = len(t)
    n, d, a = np.empty((nt, 3)), np.empty(nt), np.empty(nt)
    if (lib or library()).tc_triangle_planes(len(v), v, nt, t, n, d, a) < 0:
        return None
    return n, d, a


def manifold_edge_pairs(tris, n_verts: int, lib=None):
    """(h1, h2) equal to geometry.surfaces.manifold_edge_pairs' (same pairs, same order);
    None when an index is outside 0..n_verts-1 (the caller runs the reference)."""
    t = np.ascontiguousarray(tris, dtype=np.int64)
    if t.ndim != 2 or t.shape[1] != 3:
        return None
    nh = 3 * len(t)
    h1, h2 = np.empty(nh // 2 + 1, np.int64), np.empty(nh // 2 + 1, np.int64)
    k = (lib or library()).tc_manifold_edge_pairs(int(n_verts), len(t), t,
                                                  np.empty(nh + 2 * (int(n_verts) + 1), np.int64), h1, h2)
    if k < 0:
        return None
    return h1[:k], h2[:k]


def far_vertex_distances(verts, tris, n, d, h1, h2, lib=None):
    """(t1, t2, s1, s2) bit-equal to geometry.surfaces.far_vertex_distances for its edge
    pairs (h1, h2); None as above."""
    args = _tri_args(verts, tris)
    if args is None:
        return None
    v, t = args
    h1, h2 = np.ascontiguousarray(h1, np.int64), np.ascontiguousarray(h2, np.int64)
    k = len(h1)
    t1, t2 = np.empty(max(k, 1), np.int64), np.empty(max(k, 1), np.int64)
    s1, s2 = np.empty(max(k, 1)), np.empty(max(k, 1))
    if (lib or library()).tc_far_vertex_distances(len(v), v, len(t), t, _f64(n).reshape(-1, 3), _f64(d), k, h1, h2,
                                                  t1, t2, s1, s2) < 0:
        return None
    return t1[:k], t2[:k], s1[:k], s2[:k]


def surface_volume(verts, tris, lib=None):
    """Enclosed volume, bit-equal to geometry.surfaces.surface_volume; None as above."""
    args = _tri_args(verts, tris)
    if args is None:
        return None
    v, t = args
    out = ctypes.c_double(0.0)
    if (lib or library()).tc_surface_volume(len(v), v, len(t), t, np.empty(max(len(t), 1)), ctypes.byref(out)) < 0:
        return None
    return out.value


def tet_pairs(X: np.ndarray, i: np.ndarray, j: np.ndarray, eye=None, direction=None, tol: float = 0.0, lib=None):
    """(k,) int8 per tet pair (i, j) of X (g, 4, 3): 0 no view ray through both, +1 j is
    in front, -1 i is, 2 both orders (no separating plane): tet_pairs.py's relation."""
    X = _f64(X).reshape(-1, 12)
    i, j = np.ascontiguousarray(i, np.int64), np.ascontiguousarray(j, np.int64)
    out = np.empty(max(len(i), 1), np.int8)
    view = _f64(eye if eye is not None else direction)
    if (lib or library()).tc_tet_pairs(len(X), X, len(i), i, j, int(eye is not None), view, float(tol), out) < 0:
        raise ValueError("tc_tet_pairs: a pair index is out of range")
    return out[:len(i)]


def near_pairs(q: np.ndarray, r: np.ndarray, hi: np.ndarray, perspective: bool, lib=None):
    """(i, j) pairs j in (i, hi[i]) of a sweep whose centres q (g, 3) lie within r_i + r_j
    (an angle between unit vectors when ``perspective``): tet_pairs.candidate_pairs'."""
    q, r = _f64(q).reshape(-1, 3), _f64(r)
    hi = np.ascontiguousarray(hi, np.int64)
    cap = int(np.maximum(hi - np.arange(1, len(hi) + 1), 0).sum())
    oi, oj = np.empty(max(cap, 1), np.int64), np.empty(max(cap, 1), np.int64)
    k = (lib or library()).tc_near_pairs(len(q), q, r, hi, int(perspective), cap, oi, oj)
    if k < 0:
        raise ValueError("tc_near_pairs: hi out of range")
    return oi[:k], oj[:k]


def group_pairs(X: np.ndarray, label: np.ndarray, bmask: np.ndarray, eye=None, direction=None, tol: float = 0.0,
                lib=None):
    """(i, j, code) for the boundary tets X (g, 4, 3) of a view's groups (label (g,), pairs
    of equal labels; bmask (g,) uint8: bit l for a boundary local face l): every pair that
    can follow each other along a ray across imaginary cells, code as tet_pairs (+1 j in
    front, -1 i, 2 both): tet_pairs.pair_relation's candidates, facing filter and codes."""
    X = _f64(X).reshape(-1, 12)
    label = np.ascontiguousarray(label, np.int32)
    bmask = np.ascontiguousarray(bmask, np.uint8)
    view = _f64(eye if eye is not None else direction)
    lib = lib or library()
    cap = 16 * len(X) + 1024
    while True:
        oi, oj, oc = np.empty(cap, np.int64), np.empty(cap, np.int64), np.empty(cap, np.int8)
        k = lib.tc_group_pairs(len(X), X, label, bmask, int(eye is not None), view, float(tol), cap, oi, oj, oc)
        if k == -1:
            raise MemoryError("tc_group_pairs: out of memory")
        if k < 0:
            raise ValueError("tc_group_pairs: bad input")
        if k <= cap:
            return oi[:k], oj[:k], oc[:k]
        cap = int(k)


def order_groups(n: int, m: int, ptr: np.ndarray, he: np.ndarray, sgn: np.ndarray, seq: np.ndarray,
                 spans: np.ndarray, tets: np.ndarray, pts: np.ndarray, bmask: np.ndarray, eye=None, direction=None,
                 tol: float = 0.0, lib=None):
    """tet_pairs.order_groups in one call (``ViewKernel.order_groups`` on a kernel made for
    this call; the graph's planes are not needed). Returns (new seq (n,) int32, groups
    still cyclic: list of tet arrays)."""
    k = ViewKernel(n, ptr, he, None, None, None, m, lib)
    return k.order_groups(sgn, seq, spans, tets, pts, bmask, eye, direction, tol)


def components(n: int, a: np.ndarray, b: np.ndarray, lib=None):
    """graph.connected_components' labels (the smallest member index of each node's
    component) for edges a[i] - b[i]; None when an index is out of range (the caller then
    runs the reference, which raises)."""
    a, b = np.ascontiguousarray(a, np.int64), np.ascontiguousarray(b, np.int64)
    labels = np.empty(max(int(n), 1), np.int64)
    if (lib or library()).tc_components(int(n), len(a), a, b, labels) < 0:
        return None
    return labels[:n]


def union_convex(rows, verts, tris, vo, to, n, d, usable, cut_planes, tol: float, coplanar_cos: float, lib=None):
    """merging._union_convex's (r,) bool, the loops stopping at the first vertex in front;
    None when an index is out of range (the caller runs the reference)."""
    rows = np.ascontiguousarray(rows, np.int64).reshape(-1, 3)
    verts, n, d = _f64(verts).reshape(-1, 3), _f64(n).reshape(-1, 3), _f64(d)
    tris = np.ascontiguousarray(tris, np.int64).reshape(-1, 3)
    vo, to = np.ascontiguousarray(vo, np.int64), np.ascontiguousarray(to, np.int64)
    usable = np.ascontiguousarray(usable, np.uint8)
    cut_planes = _f64(cut_planes).reshape(-1, 4)
    ok = np.empty(max(len(rows), 1), np.uint8)
    if (lib or library()).tc_union_convex(len(rows), rows, len(verts), verts, len(tris), tris, len(vo) - 1, vo, to, n, d,
                                          usable, len(cut_planes), cut_planes, float(tol), float(coplanar_cos), ok) < 0:
        return None
    return ok[:len(rows)].astype(bool)


def cells_beyond(verts, tris, vo, to, delta: float, errbound: float, lib=None):
    """(bad (c,) bool, unsure triangle indices, unsure vertex indices) of
    geometry.convexity.cells_beyond's float filter: bad where a pair is decided in front,
    the undecided pairs of the other cells left for the exact test; None as above."""
    verts = _f64(verts).reshape(-1, 3)
    tris = np.ascontiguousarray(tris, np.int64).reshape(-1, 3)
    vo, to = np.ascontiguousarray(vo, np.int64), np.ascontiguousarray(to, np.int64)
    nc = len(vo) - 1
    bad = np.empty(max(nc, 1), np.uint8)
    delta = float(delta)
    consts = (2 * delta, 4 * delta ** 2, 8 * delta ** 3, 1 + 1e-12, int(delta != 0))
    cap = 1024
    while True:
        ut, uv = np.empty(cap, np.int64), np.empty(cap, np.int64)
        k = (lib or library()).tc_cells_beyond(len(verts), verts, len(tris), tris, nc, vo, to, *consts,
                                               float(errbound), bad, cap, ut, uv)
        if k < 0:
            return None
        if k <= cap:
            return bad[:nc].astype(bool), ut[:k], uv[:k]
        cap = int(k)


def half_edges(ptr: np.ndarray, iface: np.ndarray, other: np.ndarray, is_src: np.ndarray) -> np.ndarray:
    """(2e, 2) int32 rows (other, iface*2 + is_dst) from a SortGraph's csr."""
    he = np.empty((len(iface), 2), dtype=np.int32)
    he[:, 0] = other
    he[:, 1] = iface.astype(np.int32) * 2 + (~np.asarray(is_src, bool))
    return he


# ---------------------------------------------------------------------- self-test

def self_test(lib) -> None:
    """Run each kernel on small cases with known answers; AssertionError on a mismatch."""
    # sort: a pinwheel 0 -> 1 -> 2 -> 0 with 2 -> 3 in front and 4 alone, plus the chain
    # 5 -> 6 <- 7 (its last interface has the reversed plane): h = (0, 0, 0, 1) makes
    # plane (0, 0, 0, +1) mean src behind dst
    src = np.array([0, 1, 2, 2, 5, 6], np.int32)
    dst = np.array([1, 2, 0, 3, 6, 7], np.int32)
    plane = np.zeros((6, 4))
    plane[:, 3] = [1, 1, 1, 1, 1, -1]
    n = 8
    owner = np.concatenate([src, dst])
    order = np.argsort(owner, kind="stable")
    ptr = np.zeros(n + 1, np.int32)
    np.cumsum(np.bincount(owner, minlength=n), out=ptr[1:])
    e = len(src)
    he = half_edges(ptr, np.where(order < e, order, order - e), np.concatenate([dst, src])[order], order < e)
    seq, spans, levels, left, sgn = sort_view(n, ptr, he, src, dst, plane, np.array([0, 0, 0, 1.0]), lib)
    assert sgn.tolist() == [1, 1, 1, 1, 1, -1], f"sort self-test: signs {sgn.tolist()}"
    assert left == 4, f"sort self-test: {left} nodes left at the stall, expected 4"
    assert seq[:3].tolist() == [4, 5, 7] and seq[3] == 6, f"sort self-test: order {seq.tolist()}"
    assert sorted(seq[4:7].tolist()) == [0, 1, 2] and seq[7] == 3, f"sort self-test: order {seq.tolist()}"
    assert spans.tolist() == [[4, 7]], f"sort self-test: groups {spans.tolist()}"
    assert levels == 4, f"sort self-test: {levels} levels, expected 4"
    # scc: {0, 1} -> {2, 3} -> 4, and 5 alone with a self-loop
    s = np.array([0, 1, 1, 2, 3, 3, 5], np.int32)
    d = np.array([1, 0, 2, 3, 2, 4, 5], np.int32)
    p = np.zeros(7, np.int32)
    np.cumsum(np.bincount(s, minlength=6), out=p[1:])
    lab, lev = scc(6, p, d[np.argsort(s, kind="stable")], lib)
    assert lab[0] == lab[1] and lab[2] == lab[3] and len(set(lab.tolist())) == 4, f"scc self-test: {lab.tolist()}"
    assert lab[0] < lab[2] < lab[4], f"scc self-test: labels {lab.tolist()} not topological"
    assert lev[lab[0]] == 0 and lev[lab[2]] == 1 and lev[lab[4]] == 2 and lev[lab[5]] == 0, \
        f"scc self-test: levels {lev.tolist()}"
    # triangles: the unit cube's surface (volume 1, areas 1/2, planes of the faces)
    cube = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tris = np.array([t for a, b, c, e in quads for t in ((a, b, c), (a, c, e))], np.int64)
    vol = surface_volume(cube + 5.0, tris, lib)
    assert vol == 1.0, f"surface_volume self-test: {vol}"
    n, d, a = triangle_planes(cube, tris, lib)
    assert np.all(a == 0.5) and np.all(np.abs(n).sum(axis=1) == 1), "triangle_planes self-test: areas/normals"
    assert np.all(np.einsum("ij,kj->ik", n, cube)[np.arange(12)[:, None], tris] + d[:, None] == 0), \
        "triangle_planes self-test: offsets"
    assert triangle_planes(cube, tris + 8, lib) is None, "triangle_planes self-test: bad index accepted"
    # tet pairs: B is A moved by +2 x, C shares A's face x + y + z = 1
    A = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    X = np.stack([A, A + [2, 0, 0], np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]], float)])
    i, j = np.array([0, 0, 0, 0]), np.array([1, 1, 2, 2])
    r = [tet_pairs(X, i[:1], j[:1], direction=np.array([1.0, 0, 0]), lib=lib)[0],
         tet_pairs(X, i[1:2], j[1:2], direction=np.array([0, 0, 1.0]), lib=lib)[0],
         tet_pairs(X, i[2:3], j[2:3], eye=np.array([-3.0, -3, -3]), lib=lib)[0],
         tet_pairs(X, i[3:], j[3:], eye=np.array([3.0, 3, 3]), lib=lib)[0]]
    assert r == [-1, 0, -1, 1], f"tet_pairs self-test: {r}"
    # group pairs: A and A + 2z seen from above: the upper one in front; a third tet of
    # another label and one without boundary faces pair with nothing
    Y = np.stack([A, A + [0, 0, 2], A + [0, 0, 4], A + [0, 0, 6]])
    gi, gj, gc = group_pairs(Y, np.array([0, 0, 1, 0]), np.array([15, 15, 15, 0], np.uint8),
                             direction=np.array([0, 0, -1.0]), lib=lib)
    assert (gi.tolist(), gj.tolist(), gc.tolist()) == ([0], [1], [1]), f"group_pairs self-test: {gi} {gj} {gc}"
    # components: 0-2-4 and 1-3, 5 alone (labels are the smallest members)
    cl = components(6, np.array([4, 3, 2]), np.array([2, 1, 0]), lib)
    assert cl is not None and cl.tolist() == [0, 1, 0, 1, 0, 5], f"components self-test: {cl}"
    # near pairs: three points on a line 1 apart, radii 0.6: neighbours only
    pi, pj = near_pairs(np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0]]), np.full(3, 0.6), np.array([3, 3, 3]), False, lib)
    assert pi.tolist() == [0, 1] and pj.tolist() == [1, 2], f"near_pairs self-test: {pi.tolist()} {pj.tolist()}"
    h1, h2 = manifold_edge_pairs(tris, 8, lib)  # a closed surface: every edge twice, opposite
    assert len(h1) == 18 and np.all(tris.ravel()[h1] == tris[h2 // 3, (h2 % 3 + 1) % 3]), \
        "manifold_edge_pairs self-test"


def label() -> str:
    """One line for the UI, never raising: which kernels run and, for numpy, why."""
    try:
        k = kernel()
    except NativeUnavailable as e:
        return f"Kernels: numpy ({e})"
    return "Kernels: native (compiled)" if k == "native" else "Kernels: numpy"
