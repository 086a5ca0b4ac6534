"""Read tetrahedral meshes: the classic tetrahedral .off format and, through meshio,
.vtu/.vtk/.msh/.mesh/.node. Every problem becomes a MeshError naming the file and
the line, cell or face; the source file is only ever opened for reading."""
from __future__ import annotations

import contextlib
import io
import os
import re
import warnings
from pathlib import Path

import numpy as np

from .cell_split import CORNERS, split_cells
from ..errors import MeshError
from .tetmesh import TetMesh, signed_volumes

MESHIO_FORMATS = {".vtu": "vtu", ".vtk": "vtk", ".msh": "gmsh", ".mesh": "medit", ".node": "tetgen", ".ele": "tetgen"}
SUPPORTED_EXTENSIONS = (".off",) + tuple(MESHIO_FORMATS)
# meshio volume cell types we accept, mapped to their linear type. Higher-order cells of every
# order (tetra10 ... tetra286, hexahedron20 ... hexahedron1331, VTK Lagrange cells) list their
# corners first, in the linear cell's order, so they keep their corners.
_LINEAR = ("tetra", "hexahedron", "wedge", "pyramid")
_LAGRANGE = {"TETRAHEDRON": "tetra", "HEXAHEDRON": "hexahedron", "WEDGE": "wedge", "PYRAMID": "pyramid"}
# Cells that are not volumes (points, lines, faces): skipped, but they still count in the file's cell ids.
_SURFACE_TYPES = re.compile(r"^(empty|vertex|line\d*|triangle\d*|quad\d*|polygon|pixel|"
                            r"VTK_(LAGRANGE|BEZIER)_(CURVE|TRIANGLE|QUADRILATERAL))$")
DEGENERATE_RTOL = 1e-12  # |6V| below this times (longest edge)^3 counts as zero volume
MAX_COORD = 1e30  # beyond this volumes (coordinates cubed) lose range, and Blender stores float32
# Bounds on what a file can make the reader allocate: a compressed .vtu may expand at most
# this many times its size (plus a floor), and a text .off may hold at most this many bytes per
# line its header declares (plus a floor for comments).
MAX_EXPANSION, EXPANSION_FLOOR = 64, 64 << 20
OFF_BYTES_PER_LINE, OFF_FLOOR = 1024, 64 << 20
_CHUNK = 8 << 20


def volume_type(cell_type: str) -> str | None:
    """The linear cell a meshio cell type keeps the corners of, or None if it is not one we split."""
    if cell_type in _LINEAR:
        return cell_type
    m = re.match(r"^(tetra|hexahedron|wedge|pyramid)\d+$", cell_type)
    if m:
        return m.group(1)
    m = re.match(r"^VTK_LAGRANGE_(TETRAHEDRON|HEXAHEDRON|WEDGE|PYRAMID)$", cell_type)
    return _LAGRANGE[m.group(1)] if m else None


class MeshWarning(UserWarning):
    pass


def read_mesh(path, field: str | None = None) -> TetMesh:
    """Read a tetrahedral (or hex/wedge/pyramid, split into tets) mesh file.

    ``field`` only checks that the named scalar exists (all fields are always loaded).
    The returned mesh's ``cell_ids`` are the file's cell ids (every cell counted, points,
    lines and faces included, in file order) and ``cell_part`` the index of each tet within
    its file cell (0 for a tet; 0..k-1 for the k tets a hexahedron, wedge or pyramid is split into).
    """
    path = Path(path)
    try:
        st = path.stat()
    except FileNotFoundError:
        raise MeshError("file not found", path) from None
    except OSError as e:
        raise MeshError(f"cannot open: {e.strerror or e}", path) from None
    if path.is_dir():
        raise MeshError("is a folder, not a mesh file", path)
    ext = path.suffix.lower()
    if ext not in SUPPORTED_EXTENSIONS:
        raise MeshError(f"unsupported file type {ext!r} (supported: {', '.join(SUPPORTED_EXTENSIONS)})", path)
    if st.st_size == 0:
        raise MeshError("file is empty", path)
    if not os.access(path, os.R_OK):
        raise MeshError("cannot open: permission denied", path)
    if ext == ".off":
        points, cells, fields, lines = _read_off(path)
        tets, cell_src = cells, np.arange(len(cells), dtype=np.int64)
        cell_part = None
        cell_fields = {}
    else:
        points, tets, cell_src, cell_part, fields, cell_fields = _read_meshio(path, MESHIO_FORMATS[ext])
        lines = None
    mesh = build_mesh(points, tets, fields, path, cell_src=cell_src, tet_lines=lines, cell_fields=cell_fields,
                      cell_part=cell_part)
    if field is not None and field not in mesh.point_data and field not in mesh.cell_data:
        raise MeshError(f"no field named {field!r} (available: {', '.join(mesh.field_names) or 'none'})", path)
    return mesh


# ---- classic tetrahedral OFF -------------------------------------------------------------

def _read_text(path: Path) -> str:
    """The file as text, read in chunks: a NUL byte (binary or sparse file) or more bytes than
    the header's counts can fill is refused before the rest is read."""
    parts, total, limit = [], 0, None
    try:
        fh = open(path, "rb")
    except OSError as e:
        raise MeshError(f"cannot open: {e.strerror or e}", path) from None
    with fh:
        while True:
            try:
                chunk = fh.read(_CHUNK)
            except OSError as e:
                raise MeshError(f"cannot read: {e.strerror or e}", path) from None
            if not chunk:
                break
            nul = chunk.find(b"\0")
            if nul >= 0:
                line = b"".join(parts).count(b"\n") + chunk[:nul].count(b"\n") + 1
                raise MeshError(f"not a text file (NUL byte at offset {total + nul})", path, line)
            parts.append(chunk)
            total += len(chunk)
            if limit is None:
                limit = _off_size_limit(chunk)
            if total > limit:
                raise MeshError(f"file holds more than {limit} bytes, far more than its header's counts "
                                f"can fill ({OFF_BYTES_PER_LINE} bytes a line)", path)
    data = b"".join(parts)
    try:
        return data.decode("utf-8", errors="strict")
    except UnicodeDecodeError as e:
        raise MeshError(f"not a text file (byte {e.start} is not UTF-8)", path,
                        data[:e.start].count(b"\n") + 1) from None


def _off_size_limit(first: bytes) -> int:
    """Bytes an .off may hold, from its header 'nverts ntets' (the first non-comment line)."""
    for raw in first.splitlines()[:10000]:
        tok = raw.split()
        if not tok or tok[0].startswith(b"#"):
            continue
        try:
            n = int(tok[0]) + int(tok[1])
        except (ValueError, IndexError):
            break  # the parser reports the bad header
        return OFF_FLOOR + OFF_BYTES_PER_LINE * max(n, 0)
    return OFF_FLOOR


def _read_off(path: Path):
    text = _read_text(path)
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
    if len(lines) > 1 + nv + nt:
        extra = len(lines) - 1 - nv - nt
        raise MeshError(f"header declares {nv} vertices and {nt} tets, but {extra} more line(s) of data follow "
                        f"(fix the header's counts)", path, int(lineno[1 + nv + nt]))
    verts = _parse_block(vlines, lineno[1:1 + nv], float, path, "vertex", min_cols=3)
    tet_lines = lineno[1 + nv:1 + nv + nt]
    tets = _parse_block(tlines, tet_lines, float, path, "tet", min_cols=4)
    if tets.shape[1] == 5 and np.all(tets[:, 0] == 4):
        tets = tets[:, 1:]  # some writers prefix each cell with its vertex count
    if tets.shape[1] != 4:
        raise MeshError(f"tet lines must hold 4 vertex indices, found {tets.shape[1]} values", path, int(tet_lines[0]))
    bad = np.flatnonzero(np.any(~np.isfinite(tets) | (tets != np.round(tets)), axis=1))
    if len(bad):
        raise MeshError(f"tet {bad[0]} has a non-integer vertex index", path, int(tet_lines[bad[0]]))
    big = np.flatnonzero(np.any(np.abs(tets) > 2 ** 62, axis=1))
    if len(big):
        raise MeshError(f"tet {big[0]} has a vertex index outside 0..{nv - 1}", path, int(tet_lines[big[0]]))
    tets = tets.astype(np.int64)
    line_of = lambda i: int(lineno[1 + i])
    _check_points(verts[:, :3], path, line_of)
    fields = {}
    if verts.shape[1] >= 4:
        fields["scalar"] = verts[:, 3]
        for k in range(4, verts.shape[1]):
            fields[f"scalar_{k - 3}"] = verts[:, k]
        _check_fields(fields, path, "point", line_of)
    _check_indices(tets, nv, path, lambda i: int(tet_lines[i]))
    return verts[:, :3], tets, fields, tet_lines


def _parse_block(lines, lineno, dtype, path, what, min_cols):
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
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
                raise MeshError(f"cannot parse {t[:40]!r} as a number in {what} line", path, int(lineno[i])) from None
    raise MeshError(f"cannot parse {what} lines", path, int(lineno[0]))


# ---- meshio formats ----------------------------------------------------------------------

class _BoundedCodec:
    """Stands in for zlib / lzma inside meshio's .vtu reader: decompresses as they do, but
    stops once everything decompressed from the file exceeds ``budget`` bytes (a zip bomb)."""

    def __init__(self, module, budget: int, path):
        self.module, self.budget, self.path = module, budget, path

    def __getattr__(self, name):
        return getattr(self.module, name)

    def decompress(self, data, *args, **kwargs):
        d = self.module.decompressobj() if self.module.__name__ == "zlib" else self.module.LZMADecompressor()
        out = d.decompress(data, self.budget + 1)
        self.budget -= len(out)
        if self.budget < 0:
            raise MeshError("compressed data expands to more than the reader allows "
                            f"({MAX_EXPANSION} times the file's size): refused as a zip bomb", self.path)
        return out


@contextlib.contextmanager
def _bounded_decompression(path: Path, fmt: str):
    if fmt != "vtu":
        yield
        return
    import lzma
    import zlib

    from meshio.vtu import _vtu

    budget = max(EXPANSION_FLOOR, MAX_EXPANSION * path.stat().st_size)
    saved = _vtu.zlib, _vtu.lzma
    _vtu.zlib, _vtu.lzma = _BoundedCodec(zlib, budget, path), _BoundedCodec(lzma, budget, path)
    try:
        yield
    finally:
        _vtu.zlib, _vtu.lzma = saved


def _read_meshio(path: Path, fmt: str):
    import meshio

    chatter = io.StringIO()
    said_warnings = []
    try:
        # meshio prints and may even call sys.exit() on bad files: capture both, so
        # that Blender never exits and the user gets meshio's reason in one line.
        with warnings.catch_warnings(record=True) as said_warnings, contextlib.redirect_stdout(chatter), \
                contextlib.redirect_stderr(chatter), np.errstate(all="ignore"), _bounded_decompression(path, fmt):
            warnings.simplefilter("always")
            m = meshio.read(os.fspath(path), file_format=fmt)
    except MeshError:
        raise
    except RecursionError:
        raise MeshError(f"cannot be read as {fmt}: nested too deeply", path) from None
    except MemoryError:
        raise MeshError(f"cannot be read as {fmt}: it declares more data than fits in memory", path) from None
    except (Exception, SystemExit) as e:
        said = [s.strip() for s in chatter.getvalue().splitlines() if s.strip()]
        text = str(e).strip() if not isinstance(e, SystemExit) else ""
        if isinstance(e, KeyError):  # meshio's tables have no entry for this cell type
            text = f"unsupported cell type {text}"
        msg = (text.splitlines()[0] if text else "") or (said[0] if said else type(e).__name__)
        raise MeshError(f"cannot be read as {fmt}: {msg[:300]}", path) from None
    said = [str(w.message) for w in said_warnings] + chatter.getvalue().splitlines()
    lost = [" ".join(t.split()) for t in said if "cannot handle" in t]
    if lost:  # meshio skips cell types it does not know; the file's cell ids would shift
        raise MeshError(f"unsupported cell type: {lost[0].replace('Warning: ', '').rstrip('.')}", path)
    points = np.asarray(m.points)
    if points.dtype.kind not in "fiu":
        raise MeshError(f"points are not numbers (type {points.dtype})", path)
    points = points.astype(np.float64)
    if points.ndim != 2 or points.shape[0] == 0:
        raise MeshError("file has no points", path)
    if points.shape[1] == 2:
        raise MeshError("file is 2D (points have 2 coordinates): no volume cells", path)
    if points.shape[1] != 3:
        raise MeshError(f"points have {points.shape[1]} coordinates, expected 3", path)
    _check_points(points, path, None)
    tets, src, part, blocks = [], [], [], []
    offset = 0  # file cell id of the block's first cell: every cell counts, volumes or not
    unsupported = sorted({b.type for b in m.cells if volume_type(b.type) is None and not _SURFACE_TYPES.match(b.type)})
    if unsupported:
        raise MeshError(f"unsupported volume cell type(s): {', '.join(unsupported)} "
                        "(supported: tetra, hexahedron, wedge, pyramid, of any order)", path)
    for bi, block in enumerate(m.cells):
        n_block = len(block.data)
        linear = volume_type(block.type)
        if linear is None:
            offset += n_block
            continue
        raw = np.asarray(block.data)
        if raw.dtype.kind == "f":
            bad = np.flatnonzero(np.any(~np.isfinite(raw) | (raw != np.round(raw)), axis=1))
            if len(bad):
                raise MeshError(f"cell {int(bad[0]) + offset} has a non-integer vertex index", path)
            if np.abs(raw).max() > 2 ** 62:
                raise MeshError("a cell has a vertex index outside the points", path)
        elif raw.dtype.kind not in "iu":
            raise MeshError(f"cell connectivity is not integers (type {raw.dtype})", path)
        if raw.ndim != 2 or raw.shape[1] < CORNERS[linear]:
            raise MeshError(f"{block.type} cells have {raw.shape[-1] if raw.ndim == 2 else 0} vertices, "
                            f"expected at least {CORNERS[linear]}", path)
        data = raw.astype(np.int64)[:, :CORNERS[linear]]
        _check_indices(data, len(points), path, None, cell_offset=offset)
        t, s = split_cells(linear, data)
        if linear != "tetra":  # split tets come in arbitrary orientation: not the file's doing
            flip = signed_volumes(points, t) < 0
            t[flip] = t[flip][:, [0, 1, 3, 2]]
        tets.append(t)
        src.append(s + offset)
        part.append(np.arange(len(s)) - np.searchsorted(s, s))  # s is non-decreasing
        blocks.append((bi, n_block, offset))
        offset += n_block
    if not tets:
        kinds = sorted({b.type for b in m.cells}) or ["none"]
        raise MeshError(f"file has no volume cells (cell types found: {', '.join(kinds)})", path)
    tets = np.concatenate(tets)
    src = np.concatenate(src)
    part = np.concatenate(part)
    fields = {}
    for name, arr in m.point_data.items():
        _add_field(fields, name, arr, len(points))
    _check_fields(fields, path, "point", None)
    cell_fields = {}
    n_vol = sum(n for _, n, _ in blocks)
    for name, per_block in m.cell_data.items():
        if str(name).startswith(("gmsh:", "medit:")) or len(per_block) != len(m.cells):
            continue
        parts = [np.asarray(per_block[bi]) for bi, _, _ in blocks]
        if parts and all(p.dtype.kind in "fiub" and len(p) == n for p, (_, n, _) in zip(parts, blocks)):
            _add_field(cell_fields, name, np.concatenate(parts), n_vol)
    if cell_fields:  # build_mesh indexes cell values by file cell id: map ids to rows
        ids = np.concatenate([np.arange(n) + start for _, n, start in blocks])
        row = np.full(offset, -1, dtype=np.int64)
        row[ids] = np.arange(n_vol)
        _check_fields(cell_fields, path, "cell", None, ids=ids)
        cell_fields = {k: _ByFileId(v, row) for k, v in cell_fields.items()}
    return points, tets, src, part, fields, cell_fields


class _ByFileId:
    """Cell values of the volume cells, indexed by file cell id."""

    def __init__(self, values, row):
        self.values, self.row = values, row

    def __getitem__(self, ids):
        return self.values[self.row[ids]]


def _add_field(out: dict, name: str, arr, n: int):
    """Scalars as they are; vectors as components plus magnitude."""
    arr = np.asarray(arr)
    if arr.dtype.kind not in "fiub" or arr.shape[:1] != (n,):
        return
    arr = arr.astype(np.float64)
    if arr.ndim == 1 or (arr.ndim == 2 and arr.shape[1] == 1):
        out[name] = arr.reshape(n)
    elif arr.ndim == 2 and arr.shape[1] in (2, 3):
        for k, c in enumerate("XYZ"[: arr.shape[1]]):
            out[f"{name}_{c}"] = arr[:, k]
        with np.errstate(all="ignore"):
            out[f"{name}_magnitude"] = np.linalg.norm(arr, axis=1)


# ---- validation shared by all formats ----------------------------------------------------

def _check_points(points, path, line_of):
    bad = np.flatnonzero(~np.all(np.isfinite(points), axis=1))
    if len(bad):
        i = int(bad[0])
        raise MeshError(f"point {i} has a NaN or infinite coordinate ({len(bad)} such points)", path, line_of(i) if line_of else None)
    big = np.flatnonzero(np.any(np.abs(points) > MAX_COORD, axis=1))
    if len(big):
        i = int(big[0])
        raise MeshError(f"point {i} has a coordinate beyond +-{MAX_COORD:g} ({len(big)} such points): "
                        "rescale the mesh", path, line_of(i) if line_of else None)


def _check_fields(fields: dict, path, what, line_of, ids=None):
    """Drop every field holding a NaN or infinite value, with a warning naming the field and
    the first bad point or cell (and its line): the mesh and its other fields stay usable."""
    for name in list(fields):
        bad = np.flatnonzero(~np.isfinite(fields[name]))
        if len(bad):
            i = int(bad[0]) if ids is None else int(ids[bad[0]])
            where = MeshError("", path, line_of(int(bad[0])) if line_of else None)
            warnings.warn(f"{str(where)[:-2]}: {what} field {name!r} dropped: NaN or infinite at {what} {i} "
                          f"({len(bad)} such values)", MeshWarning, stacklevel=3)
            del fields[name]


def _check_indices(cells, n_points, path, line_of, cell_offset=0):
    bad = np.flatnonzero(np.any((cells < 0) | (cells >= n_points), axis=1))
    if len(bad):
        i = int(bad[0])
        v = cells[i][(cells[i] < 0) | (cells[i] >= n_points)][0]
        raise MeshError(
            f"cell {i + cell_offset} uses vertex index {int(v)}, outside 0..{n_points - 1}",
            path, line_of(i) if line_of else None)


def _duplicates(tets, cell_src, vol, path, tet_lines):
    """Refuse tets with the same four vertices (repeated, or repeated with the opposite
    orientation): they fill the same space twice and hide each other's faces."""
    key = np.sort(tets, axis=1)
    order = np.lexsort(key.T[::-1])
    sk = key[order]
    same = np.flatnonzero(np.all(sk[1:] == sk[:-1], axis=1))
    if len(same) == 0:
        return
    a, b = order[same[0]], order[same[0] + 1]
    a, b = min(a, b), max(a, b)
    how = "with the opposite orientation" if np.sign(vol[a]) != np.sign(vol[b]) else "with the same vertices"
    where = f" (lines {int(tet_lines[cell_src[a]])} and {int(tet_lines[cell_src[b]])})" if tet_lines is not None else ""
    what = "tets" if cell_src[a] != cell_src[b] else "tets of one cell"
    raise MeshError(f"cells {int(cell_src[a])} and {int(cell_src[b])} are the same tet repeated {how}{where}: "
                    f"{len(same)} duplicate {what} in all; remove the copies", path)


def build_mesh(points, tets, fields, path="", cell_src=None, tet_lines=None, cell_fields=None,
               cell_part=None) -> TetMesh:
    """Orient tets, drop degenerate ones (warning with the count), reject duplicate tets and
    faces shared by three or more tets, keep cell fields per tet, and return the TetMesh.

    cell_src: (m,) file cell id of each tet; cell_part: (m,) its index within that cell."""
    points = np.asarray(points, dtype=np.float64)
    tets = np.asarray(tets, dtype=np.int64)
    cell_src = np.arange(len(tets), dtype=np.int64) if cell_src is None else np.asarray(cell_src, dtype=np.int64)
    cell_part = np.zeros(len(tets), dtype=np.int64) if cell_part is None else np.asarray(cell_part, dtype=np.int64)
    # Degeneracy and orientation in a unit frame, so that tiny or huge coordinates
    # neither underflow nor overflow (the test is scale-free).
    lo, hi = points.min(axis=0), points.max(axis=0)
    scale = float(np.max(hi - lo)) or 1.0
    unit = (points - lo) / scale
    vol = signed_volumes(unit, tets)
    p = unit[tets]
    edges = p[:, [1, 2, 3, 2, 3, 3]] - p[:, [0, 0, 0, 1, 1, 2]]
    longest = np.sqrt(np.max(np.einsum("ijk,ijk->ij", edges, edges), axis=1))
    degenerate = np.abs(6.0 * vol) <= DEGENERATE_RTOL * longest ** 3
    dropped = int(degenerate.sum())
    if dropped == len(tets):
        raise MeshError(f"all {len(tets)} cells have zero volume: no volume cells", path)
    if dropped:
        warnings.warn(f"{path}: dropped {dropped} zero-volume tet(s)", MeshWarning, stacklevel=2)
    keep = ~degenerate
    _duplicates(tets[keep], cell_src[keep], vol[keep], path, tet_lines)
    inverted = keep & (vol < 0)
    reoriented = int(np.count_nonzero(inverted[keep]))
    tets = tets.copy()
    tets[inverted] = tets[inverted][:, [0, 1, 3, 2]]
    tets, cell_src, cell_part = tets[keep], cell_src[keep], cell_part[keep]
    vol = np.abs(signed_volumes(points, tets))
    data = dict(fields)
    # Cell fields stay per tet (constant inside each); a split cell's tets share its value.
    cdata = {(name if name not in data else f"{name}_cell"): cv[cell_src] for name, cv in (cell_fields or {}).items()}
    mesh = TetMesh(points, tets, data, cdata, cell_ids=cell_src, reoriented=reoriented, dropped=dropped, source=str(path),
                   cell_part=cell_part)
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
