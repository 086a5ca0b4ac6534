"""The sorting graph: cells (tets, then imaginary cells) joined by planar interfaces.

Built once per convexification. Every interface keeps its plane (unit normal pointing
from ``src`` into ``dst``, and offset d with n.x + d = 0), so that orienting the whole
graph for a view is one dot product per interface (see ``mpvo.orient``).

Interface kinds:
  TET_TET  shared faces of the mesh
  TET_IMAGINARY  a boundary triangle and an imaginary cell touching it with positive area
           (plane of the triangle, normal out of the tet)
  IMAGINARY_IMAGINARY  cut faces between imaginary cells with positive overlap
  SEAM     coincident boundary triangles of opposite orientation (O-grid seams, see seams.py)
  EXTRA    anything a caller adds explicitly (e.g. separating planes in tests)
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .. import native
from ..geometry.triangles import triangle_planes
from ..mesh.tetmesh import FACE_VERTS, TetMesh

TET_TET, TET_IMAGINARY, IMAGINARY_IMAGINARY, SEAM, EXTRA = 0, 1, 2, 3, 4
KIND_NAMES = ("tet-tet", "tet-imaginary", "imaginary-imaginary", "seam", "extra")


@dataclass(frozen=True, eq=False)
class SortGraph:
    """Nodes 0..n_tets-1 are tets, n_tets..n_tets+n_imaginary-1 imaginary cells."""

    n_tets: int
    n_imaginary: int
    src: np.ndarray    # (e,) int32
    dst: np.ndarray    # (e,) int32
    plane: np.ndarray  # (e, 4) float64: unit normal src -> dst, offset
    kind: np.ndarray   # (e,) int8

    def __post_init__(self):
        n = self.n_tets + self.n_imaginary
        src = np.ascontiguousarray(self.src, dtype=np.int32)
        dst = np.ascontiguousarray(self.dst, dtype=np.int32)
        plane = np.ascontiguousarray(self.plane, dtype=np.float64).reshape(-1, 4)
        kind = np.ascontiguousarray(self.kind, dtype=np.int8)
        e = len(src)
        if not (len(dst) == len(plane) == len(kind) == e):
            raise ValueError(f"interface arrays differ in length: src {e}, dst {len(dst)}, "
                             f"plane {len(plane)}, kind {len(kind)}")
        if e and (min(src.min(), dst.min()) < 0 or max(src.max(), dst.max()) >= n):
            raise ValueError(f"interface node index out of range 0..{n - 1}")
        if e and np.any(src == dst):
            raise ValueError(f"{int(np.sum(src == dst))} interfaces join a cell to itself")
        if not np.all(np.isfinite(plane)):
            raise ValueError("interface planes contain NaN or infinite values")
        for name, v in (("src", src), ("dst", dst), ("plane", plane), ("kind", kind)):
            object.__setattr__(self, name, v)

    @property
    def n_nodes(self) -> int:
        return self.n_tets + self.n_imaginary

    @property
    def n_interfaces(self) -> int:
        return len(self.src)

    def counts(self) -> dict:
        c = np.bincount(self.kind, minlength=len(KIND_NAMES))
        return {name: int(c[i]) for i, name in enumerate(KIND_NAMES)}

    # ---- per-node adjacency, built once --------------------------------------
    @cached_property
    def csr(self):
        """Half-edges grouped by node: (ptr (N+1,), iface (2e,), other (2e,), is_src (2e,)).

        Half-edge h belongs to node u; iface[h] is its interface, other[h] the cell on
        the far side, is_src[h] whether u is that interface's src."""
        e = self.n_interfaces
        owner = np.concatenate([self.src, self.dst])
        order = np.argsort(owner, kind="stable").astype(np.int32)
        ptr = np.zeros(self.n_nodes + 1, dtype=np.int32)
        np.cumsum(np.bincount(owner, minlength=self.n_nodes), out=ptr[1:])
        iface = np.where(order < e, order, order - e).astype(np.int32)
        other = np.concatenate([self.dst, self.src])[order]
        is_src = order < e
        return ptr, iface, other, is_src

    @cached_property
    def tets_only(self) -> "SortGraph":
        """The same graph without imaginary cells (what MPVO-NC sorts)."""
        if self.n_imaginary == 0:
            return self
        keep = (self.src < self.n_tets) & (self.dst < self.n_tets)
        return SortGraph(self.n_tets, 0, self.src[keep], self.dst[keep], self.plane[keep], self.kind[keep])

    # ---- storage (plain arrays, e.g. for a .blend) ----------------------------
    def to_arrays(self) -> dict:
        return {"n_tets": np.array(self.n_tets, dtype=np.int64), "n_imaginary": np.array(self.n_imaginary, dtype=np.int64),
                "src": self.src, "dst": self.dst, "plane": self.plane, "kind": self.kind}

    @classmethod
    def from_arrays(cls, arrays: dict) -> "SortGraph":
        if "n_aux" in arrays and "n_imaginary" not in arrays:  # saved before the rename
            arrays = {**arrays, "n_imaginary": arrays["n_aux"]}
        missing = {"n_tets", "n_imaginary", "src", "dst", "plane", "kind"} - set(arrays)
        if missing:
            raise ValueError(f"sort graph arrays lack {sorted(missing)}")
        return cls(int(arrays["n_tets"]), int(arrays["n_imaginary"]), arrays["src"], arrays["dst"],
                   arrays["plane"], arrays["kind"])


def face_planes(points: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """(k, 4) unit normal of (v1-v0)x(v2-v0) and offset d (n.x + d = 0) of each triangle;
    a zero-area triangle is an error here (the sort needs every interface's plane)."""
    n, d, area = triangle_planes(points, tris)
    if np.any(area == 0):
        raise ValueError(f"{int(np.sum(area == 0))} degenerate (zero-area) faces")
    return np.column_stack([n, d])


def tet_tet_interfaces(mesh: TetMesh):
    """Shared faces: (src, dst, plane) with src the lower tet index."""
    nb = mesh.neighbors
    t, f = np.nonzero(nb > np.arange(mesh.n_tets)[:, None])
    tris = mesh.tets[t[:, None], FACE_VERTS[f]]
    return t, nb[t, f], face_planes(mesh.points, tris)


def _conv_arrays(mesh: TetMesh, conv):
    """Check and unpack the interface arrays of a Convexification (or look-alike)."""
    a = int(conv.n_cells)
    ct = np.asarray(conv.contact_tri, dtype=np.int64).ravel()
    cc = np.asarray(conv.contact_cell, dtype=np.int64).ravel()
    cp = np.asarray(conv.cut_pairs, dtype=np.int64).reshape(-1, 2)
    cpl = np.asarray(conv.cut_planes, dtype=np.float64).reshape(-1, 4)
    b = len(mesh.boundary_faces)
    if len(ct) != len(cc):
        raise ValueError(f"convexification: contact_tri ({len(ct)}) and contact_cell ({len(cc)}) differ in length")
    if len(cp) != len(cpl):
        raise ValueError(f"convexification: cut_pairs ({len(cp)}) and cut_planes ({len(cpl)}) differ in length")
    if len(ct) and (ct.min() < 0 or ct.max() >= b):
        raise ValueError(f"convexification: contact_tri out of range 0..{b - 1} (boundary faces)")
    if len(cc) and (cc.min() < 0 or cc.max() >= a):
        raise ValueError(f"convexification: contact_cell out of range 0..{a - 1} (imaginary cells)")
    if len(cp) and (cp.min() < 0 or cp.max() >= a):
        raise ValueError(f"convexification: cut_pairs out of range 0..{a - 1} (imaginary cells)")
    return a, ct, cc, cp, cpl


def build_sort_graph(mesh: TetMesh, conv=None, seams: bool = True, seam_tol: float = 1e-6) -> SortGraph:
    """The sorting graph of ``mesh`` and its convexification ``conv`` (None: no imaginary cells).

    ``conv`` needs ``n_cells``, ``contact_tri``/``contact_cell`` (boundary triangle, imaginary
    cell touching it) and ``cut_pairs``/``cut_planes`` (unit normal from pair[0] into pair[1]).
    ``seams`` adds interfaces between coincident boundary triangles of opposite
    orientation (tolerance ``seam_tol`` relative to the mesh size)."""
    m = mesh.n_tets
    if m == 0:
        raise ValueError("cannot build a sort graph for a mesh without tets")
    parts = []  # (src, dst, plane, kind)
    s, d, p = tet_tet_interfaces(mesh)
    parts.append((s, d, p, TET_TET))
    bplanes = None
    if seams or conv is not None:
        bplanes = face_planes(mesh.points, mesh.boundary_faces)
    if seams:
        from .seams import match_seams

        ta, tb = match_seams(mesh, tol=seam_tol)
        # Two faces of one tet thinner than the tolerance look like a seam: a tet is never in
        # front of itself, so such pairs order nothing.
        other = mesh.boundary_tet[ta] != mesh.boundary_tet[tb]
        ta, tb = ta[other], tb[other]
        parts.append((mesh.boundary_tet[ta], mesh.boundary_tet[tb], bplanes[ta], SEAM))
    a = 0
    if conv is not None:
        a, ct, cc, cp, cpl = _conv_arrays(mesh, conv)
        parts.append((mesh.boundary_tet[ct], m + cc, bplanes[ct], TET_IMAGINARY))
        norm = np.linalg.norm(cpl[:, :3], axis=1, keepdims=True)
        if np.any(norm == 0):
            raise ValueError("convexification: a cut plane has a zero normal")
        parts.append((m + cp[:, 0], m + cp[:, 1], cpl / norm, IMAGINARY_IMAGINARY))
    src = np.concatenate([q[0] for q in parts])
    dst = np.concatenate([q[1] for q in parts])
    plane = np.concatenate([q[2] for q in parts])
    kind = np.concatenate([np.full(len(q[0]), q[3], dtype=np.int8) for q in parts])
    graph = SortGraph(m, a, src, dst, plane, kind)
    graph.__dict__["_tet_source"] = mesh  # the tets' vertices, for tet_pairs.order_groups
    if conv is not None and hasattr(conv, "face_loops"):
        # the faces group_resolve orders cyclic groups by, built there on first use
        graph.__dict__["_face_geometry_source"] = (mesh, conv)
    return graph


def native_tables(graph: SortGraph):
    """(ptr (N+1,) int32, half-edges (2e, 2) int32) of core/native's sort, cached on the graph."""
    t = graph.__dict__.get("_native_tables")
    if t is None:
        ptr, iface, other, is_src = graph.csr
        t = (np.ascontiguousarray(ptr, dtype=np.int32), native.half_edges(ptr, iface, other, is_src))
        graph.__dict__["_native_tables"] = t
    return t


def native_kernel(graph: SortGraph):
    """The graph's native.ViewKernel (its tables bound once), cached on the graph."""
    k = graph.__dict__.get("_native_kernel")
    if k is None:
        ptr, he = native_tables(graph)
        k = native.ViewKernel(graph.n_nodes, ptr, he, graph.src, graph.dst, graph.plane, graph.n_tets)
        graph.__dict__["_native_kernel"] = k
    return k


def with_extra_interfaces(graph: SortGraph, src, dst, plane) -> SortGraph:
    """A copy of ``graph`` with more interfaces (kind EXTRA), e.g. separating planes."""
    src = np.asarray(src, dtype=np.int32)
    return SortGraph(graph.n_tets, graph.n_imaginary, np.concatenate([graph.src, src]),
                     np.concatenate([graph.dst, np.asarray(dst, dtype=np.int32)]),
                     np.concatenate([graph.plane, np.asarray(plane, dtype=np.float64).reshape(-1, 4)]),
                     np.concatenate([graph.kind, np.full(len(src), EXTRA, dtype=np.int8)]))
