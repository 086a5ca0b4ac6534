"""Read tetrahedral meshes: the classic tetrahedral .off format and, through meshio,
.vtu/.vtk/.msh/.mesh/.node. Every problem becomes a MeshError naming the file and
the line, cell or face; the source file is only ever opened for reading."""
from __future__ import annotations

import contextlib
import io
import os
import warnings
from pathlib import Path

import numpy as np

from .cell_split import CORNERS, split_cells
from ..errors import MeshError
from .tetmesh import TetMesh, signed_volumes

MESHIO_FORMATS = {".vtu": "vtu", ".vtk": "vtk", ".msh": "gmsh", ".mesh": "medit", ".node": "tetgen", ".ele": "tetgen"}
SUPPORTED_EXTENSIONS = (".off",) + tuple(MESHIO_FORMATS)
# meshio volume cell types we accept, mapped to their linear type (higher-order cells keep corners).
VOLUME_TYPES = {
    "tetra": "tetra", "tetra10": "tetra",
    "hexahedron": "hexahedron", "hexahedron20": "hexahedron", "hexahedron24": "hexahedron",
    "hexahedron27": "hexahedron",
    "wedge": "wedge", "wedge12": "wedge", "wedge15": "wedge", "wedge18": "wedge",
    "pyramid": "pyramid", "pyramid13": "pyramid", "pyramid14": "pyramid",
}
OTHER_VOLUME_TYPES = ("polyhedron", "voxel", "VTK_LAGRANGE_TETRAHEDRON", "VTK_LAGRANGE_HEXAHEDRON")
DEGENERATE_RTOL = 1e-12  # |6V| below this times (longest edge)^3 counts as zero volume


class MeshWarning(UserWarning):
    pass


def read_mesh(path, field: str | None = None) -> TetMesh:
    """Read a tetrahedral (or hex/wedge/pyramid, split into tets) mesh file.

    ``field`` only checks that the named scalar exists (all fields are always loaded).
    """
    path = Path(path)
    if not path.exists():
        raise MeshError("file not found", path)
    if path.is_dir():
        raise MeshError("is a folder, not a mesh file", path)
    ext = path.suffix.lower()
    if ext not in SUPPORTED_EXTENSIONS:
        raise MeshError(f"unsupported file type {ext!r} (supported: {', '.join(SUPPORTED_EXTENSIONS)})", path)
    if path.stat().st_size == 0:
        raise MeshError("file is empty", path)
    if ext == ".off":
        points, cells, fields, lines = _read_off(path)
        tets, cell_src = cells, np.arange(len(cells), dtype=np.int64)
        cell_fields = {}
    else:
        points, tets, cell_src, fields, cell_fields = _read_meshio(path, MESHIO_FORMATS[ext])
        lines = None
    mesh = build_mesh(points, tets, fields, path, cell_src=cell_src, tet_lines=lines, cell_fields=cell_fields)
    if field is not None and field not in mesh.point_data and field not in mesh.cell_data:
        raise MeshError(f"no field named {field!r} (available: {', '.join(mesh.field_names) or 'none'})", path)
    return mesh


# ---- classic tetrahedral OFF -------------------------------------------------------------

def _read_off(path: Path):
    try:
        text = path.read_text(encoding="utf-8", errors="strict")
    except UnicodeDecodeError as e:
        raise MeshError(f"not a text file (byte {e.start} is not UTF-8)", path) from None
    raw = text.splitlines()
    lineno = np.array([i + 1 for i, s in enumerate(raw) if s.strip() and not s.lstrip().startswith("#")])
    if len(lineno) == 0:
        raise MeshError("file has no content (only blank lines or comments)", path)
    lines = [raw[i - 1] for i in lineno]
    head = lines[0].split()
    if head and head[0].upper() in ("OFF", "COFF", "NOFF", "STOFF"):
        raise MeshError("this is a surface OFF file (polygons); a tetrahedral .off starts with 'nverts ntets'", path, int(lineno[0]))
    if len(head) < 2:
        raise MeshError("first line must be 'nverts ntets'", path, int(lineno[0]))
    try:
        nv, nt = int(head[0]), int(head[1])
    except ValueError:
        raise MeshError(f"first line must be 'nverts ntets', got {lines[0].strip()!r}", path, int(lineno[0])) from None
    if nv <= 0 or nt <= 0:
        raise MeshError(f"header declares {nv} vertices and {nt} tets: no volume cells", path, int(lineno[0]))
    vlines, tlines = lines[1:1 + nv], lines[1 + nv:1 + nv + nt]
    if len(vlines) < nv:
        raise MeshError(f"truncated: header declares {nv} vertices, file has {len(vlines)}", path, int(lineno[-1]))
    if len(tlines) < nt:
        raise MeshError(f"truncated: header declares {nt} tets, file has {len(tlines)}", path, int(lineno[-1]))
    verts = _parse_block(vlines, lineno[1:1 + nv], float, path, "vertex", min_cols=3)
    tet_lines = lineno[1 + nv:1 + nv + nt]
    tets = _parse_block(tlines, tet_lines, float, path, "tet", min_cols=4)
    if tets.shape[1] == 5 and np.all(tets[:, 0] == 4):
        tets = tets[:, 1:]  # some writers prefix each cell with its vertex count
    if tets.shape[1] != 4:
        raise MeshError(f"tet lines must hold 4 vertex indices, found {tets.shape[1]} values", path, int(tet_lines[0]))
    bad = np.flatnonzero(np.any(tets != np.round(tets), axis=1))
    if len(bad):
        raise MeshError(f"tet {bad[0]} has a non-integer vertex index", path, int(tet_lines[bad[0]]))
    tets = tets.astype(np.int64)
    fields = {}
    if verts.shape[1] >= 4:
        fields["scalar"] = verts[:, 3]
        for k in range(4, verts.shape[1]):
            fields[f"scalar_{k - 3}"] = verts[:, k]
    _check_points(verts[:, :3], path, lambda i: int(lineno[1 + i]))
    _check_indices(tets, nv, path, lambda i: int(tet_lines[i]))
    return verts[:, :3], tets, fields, tet_lines


def _parse_block(lines, lineno, dtype, path, what, min_cols):
    try:
        arr = np.loadtxt(io.StringIO("\n".join(lines)), dtype=np.float64, ndmin=2, comments=None)
    except ValueError:
        arr = None
    if arr is not None and arr.shape[1] >= min_cols:
        return arr
    # Locate the first bad line (only on the error path).
    ncol = len(lines[0].split())
    for i, s in enumerate(lines):
        tok = s.split()
        if len(tok) < min_cols:
            raise MeshError(f"{what} line has {len(tok)} values, expected at least {min_cols}", path, int(lineno[i]))
        if len(tok) != ncol:
            raise MeshError(f"{what} line has {len(tok)} values, previous lines have {ncol}", path, int(lineno[i]))
        for t in tok:
            try:
                float(t)
            except ValueError:
                raise MeshError(f"cannot parse {t!r} as a number in {what} line", path, int(lineno[i])) from None
    raise MeshError(f"cannot parse {what} lines", path, int(lineno[0]))


# ---- meshio formats ----------------------------------------------------------------------

def _read_meshio(path: Path, fmt: str):
    import meshio

    chatter = io.StringIO()
    try:
        # meshio prints and may even call sys.exit() on bad files: capture both, so
        # that Blender never exits and the user gets meshio's reason in one line.
        with warnings.catch_warnings(), contextlib.redirect_stdout(chatter), contextlib.redirect_stderr(chatter):
            warnings.simplefilter("ignore")
            m = meshio.read(os.fspath(path), file_format=fmt)
    except (Exception, SystemExit) as e:
        said = [s.strip() for s in chatter.getvalue().splitlines() if s.strip()]
        text = str(e).strip() if not isinstance(e, SystemExit) else ""
        msg = (text.splitlines()[0] if text else "") or (said[0] if said else type(e).__name__)
        raise MeshError(f"cannot be read as {fmt}: {msg}", path) from None
    points = np.asarray(m.points, dtype=np.float64)
    if points.ndim != 2 or points.shape[0] == 0:
        raise MeshError("file has no points", path)
    if points.shape[1] == 2:
        raise MeshError("file is 2D (points have 2 coordinates): no volume cells", path)
    points = points[:, :3]
    _check_points(points, path, None)
    tets, src, blocks = [], [], []
    offset = 0
    unsupported = sorted({b.type for b in m.cells if b.type not in VOLUME_TYPES and (b.type in OTHER_VOLUME_TYPES or b.type.startswith("polyhedron"))})
    if unsupported:
        raise MeshError(f"unsupported volume cell type(s): {', '.join(unsupported)} (supported: tetra, hexahedron, wedge, pyramid)", path)
    for bi, block in enumerate(m.cells):
        if block.type not in VOLUME_TYPES:
            continue
        linear = VOLUME_TYPES[block.type]
        data = np.asarray(block.data, dtype=np.int64)[:, :CORNERS[linear]]
        _check_indices(data, len(points), path, None, cell_offset=offset)
        t, s = split_cells(linear, data)
        if linear != "tetra":  # split tets come in arbitrary orientation: not the file's doing
            flip = signed_volumes(points, t) < 0
            t[flip] = t[flip][:, [0, 1, 3, 2]]
        tets.append(t)
        src.append(s + offset)
        blocks.append((bi, len(data)))
        offset += len(data)
    if not tets:
        kinds = sorted({b.type for b in m.cells}) or ["none"]
        raise MeshError(f"file has no volume cells (cell types found: {', '.join(kinds)})", path)
    tets = np.concatenate(tets)
    src = np.concatenate(src)
    fields = {}
    for name, arr in m.point_data.items():
        _add_field(fields, name, np.asarray(arr, dtype=np.float64), len(points))
    cell_fields = {}
    for name, per_block in m.cell_data.items():
        parts = [np.asarray(per_block[bi], dtype=np.float64) for bi, _ in blocks]
        if parts and all(len(p) == n for p, (_, n) in zip(parts, blocks)):
            _add_field(cell_fields, name, np.concatenate(parts), offset)
    return points, tets, src, fields, cell_fields


def _add_field(out: dict, name: str, arr: np.ndarray, n: int):
    """Scalars as they are; vectors as components plus magnitude."""
    if arr.shape[0] != n:
        return
    if arr.ndim == 1 or (arr.ndim == 2 and arr.shape[1] == 1):
        out[name] = arr.reshape(n)
    elif arr.ndim == 2 and arr.shape[1] in (2, 3):
        for k, c in enumerate("XYZ"[: arr.shape[1]]):
            out[f"{name}_{c}"] = arr[:, k]
        out[f"{name}_magnitude"] = np.linalg.norm(arr, axis=1)


# ---- validation shared by all formats ----------------------------------------------------

def _check_points(points, path, line_of):
    bad = np.flatnonzero(~np.all(np.isfinite(points), axis=1))
    if len(bad):
        i = int(bad[0])
        raise MeshError(f"point {i} has a NaN or infinite coordinate ({len(bad)} such points)", path, line_of(i) if line_of else None)


def _check_indices(cells, n_points, path, line_of, cell_offset=0):
    bad = np.flatnonzero(np.any((cells < 0) | (cells >= n_points), axis=1))
    if len(bad):
        i = int(bad[0])
        v = cells[i][(cells[i] < 0) | (cells[i] >= n_points)][0]
        raise MeshError(
            f"cell {i + cell_offset} uses vertex index {int(v)}, outside 0..{n_points - 1}",
            path, line_of(i) if line_of else None)


def build_mesh(points, tets, fields, path="", cell_src=None, tet_lines=None, cell_fields=None) -> TetMesh:
    """Orient tets, drop degenerate ones (warning with the count), reject faces shared by
    three or more tets, keep cell fields per tet, and return the TetMesh."""
    points = np.asarray(points, dtype=np.float64)
    tets = np.asarray(tets, dtype=np.int64)
    cell_src = np.arange(len(tets), dtype=np.int64) if cell_src is None else np.asarray(cell_src, dtype=np.int64)
    vol = signed_volumes(points, tets)
    p = points[tets]
    edges = p[:, [1, 2, 3, 2, 3, 3]] - p[:, [0, 0, 0, 1, 1, 2]]
    longest = np.sqrt(np.max(np.einsum("ijk,ijk->ij", edges, edges), axis=1))
    degenerate = np.abs(6.0 * vol) <= DEGENERATE_RTOL * longest ** 3
    dropped = int(degenerate.sum())
    if dropped == len(tets):
        raise MeshError(f"all {len(tets)} cells have zero volume: no volume cells", path)
    if dropped:
        warnings.warn(f"{path}: dropped {dropped} zero-volume tet(s)", MeshWarning, stacklevel=2)
    keep = ~degenerate
    inverted = keep & (vol < 0)
    reoriented = int(np.count_nonzero(inverted[keep]))
    tets = tets.copy()
    tets[inverted] = tets[inverted][:, [0, 1, 3, 2]]
    tets, cell_src, vol = tets[keep], cell_src[keep], np.abs(vol[keep])
    data = dict(fields)
    # Cell fields stay per tet (constant inside each); a split cell's tets share its value.
    cdata = {(name if name not in data else f"{name}_cell"): cv[cell_src] for name, cv in (cell_fields or {}).items()}
    mesh = TetMesh(points, tets, data, cdata, cell_ids=cell_src, reoriented=reoriented, dropped=dropped, source=str(path))
    bad = mesh.nonmanifold_faces()
    if len(bad):
        f = bad[0]
        users = np.flatnonzero(np.isin(tets, f).sum(axis=1) == 3)
        ids = ", ".join(str(int(cell_src[u])) for u in users[:4])
        where = f" (line {int(tet_lines[cell_src[users[0]]])})" if tet_lines is not None and len(users) else ""
        raise MeshError(
            f"face ({f[0]}, {f[1]}, {f[2]}) is shared by {len(users)} cells ({ids}){where}: "
            f"a face may belong to at most two cells ({len(bad)} such faces)", path)
    return mesh
