"""Time series of tetrahedral meshes: discovery, lazy loading, shared geometry.

A series comes from a ParaView ``.pvd`` collection (``<DataSet timestep= file=>``), a
ParaView ``.series`` JSON file (``{"files": [{"name": ..., "time": ...}]}``) or numbered files
(``name_0001.vtu``, ``name.0001.vtk``, natural sort) found from any one of them. Steps are
read on demand through ``readers.read_mesh``; only the last ``cache_steps`` steps are kept,
so a long series of a large mesh never sits in memory at once.

Steps whose points and tets hash alike share one geometry (one TetMesh whose cached
topology, convexification and sort graph serve them all); a step's own mesh only carries its
fields (``TetMesh.with_fields``). ``scan`` reads every step once, checks it against the first
(point count, fields) and records hashes and per-step field ranges; it reports progress and
can be cancelled.
"""
from __future__ import annotations

import json
import os
import re
import xml.etree.ElementTree as ET
from collections import OrderedDict
from dataclasses import dataclass, field as dc_field
from pathlib import Path

import numpy as np

from ..errors import MeshError
from .readers import SUPPORTED_EXTENSIONS, read_mesh
from .tetmesh import TetMesh
from .blobs import pack_arrays, unpack_arrays

SERIES_EXTENSIONS = (".pvd", ".series")
_NUMBERED = re.compile(r"^(?P<prefix>.*?)(?P<num>\d+)$")


class SeriesError(MeshError):
    """A series is unusable: names the file (and the step) at fault."""


class SeriesCancelled(Exception):
    """Loading was cancelled through the ``cancel`` callback."""


@dataclass(frozen=True)
class Step:
    index: int
    time: float
    path: Path


def _step_error(step: Step, message: str) -> SeriesError:
    return SeriesError(f"step {step.index} (time {step.time:g}): {message}", step.path)


# ---- discovery ---------------------------------------------------------------------------

def is_series_file(path) -> bool:
    return Path(path).suffix.lower() in SERIES_EXTENSIONS


def _pvd_steps(path: Path) -> list:
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as e:
        raise SeriesError(f"not a valid .pvd (XML) file: {e}", path) from None
    except OSError as e:
        raise SeriesError(f"cannot be read: {e.strerror or e}", path) from None
    if root.tag != "VTKFile" or root.get("type", "Collection") != "Collection":
        raise SeriesError(f"not a VTK collection (root element <{root.tag} type={root.get('type')!r}>)", path)
    sets = root.findall("./Collection/DataSet")
    if not sets:
        raise SeriesError("the collection lists no DataSet", path)
    rows = []
    for k, ds in enumerate(sets):
        f = ds.get("file")
        if not f:
            raise SeriesError(f"DataSet {k} has no file attribute", path)
        try:
            t = float(ds.get("timestep", k))
        except ValueError:
            raise SeriesError(f"DataSet {k} has timestep {ds.get('timestep')!r}, not a number", path) from None
        rows.append((t, ds.get("part", "0"), f))
    parts = {}
    for t, part, _ in rows:
        parts.setdefault(t, set()).add(part)
    multi = [t for t, p in parts.items() if len(p) > 1]
    if multi:
        raise SeriesError(f"timestep {multi[0]:g} has {len(parts[multi[0]])} parts; multi-part datasets are not "
                          "supported (merge the parts into one file per step)", path)
    rows.sort(key=lambda r: r[0])  # stable: equal times keep the file's order
    return [(t, path.parent / f) for t, _, f in rows]


def _json_steps(path: Path) -> list:
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise SeriesError(f"not a valid .series (JSON) file: {e}", path) from None
    files = doc.get("files") if isinstance(doc, dict) else None
    if not isinstance(files, list) or not files:
        raise SeriesError('a .series file needs a non-empty "files" list of {"name": ..., "time": ...}', path)
    rows = []
    for k, e in enumerate(files):
        if not isinstance(e, dict) or not isinstance(e.get("name"), str):
            raise SeriesError(f'entry {k} of "files" has no "name"', path)
        try:
            t = float(e.get("time", k))
        except (TypeError, ValueError):
            raise SeriesError(f'entry {k} of "files" has time {e.get("time")!r}, not a number', path) from None
        rows.append((t, path.parent / e["name"]))
    rows.sort(key=lambda r: r[0])
    return rows


def numbered_siblings(path: Path, allow_gaps: bool = False) -> list:
    """(number, path) of the files next to ``path`` named like it with another number,
    in numeric order. A hole in an evenly spaced numbering is a missing step (an error
    unless ``allow_gaps``)."""
    stem, ext = path.name[: -len(path.suffix)] if path.suffix else path.name, path.suffix
    m = _NUMBERED.match(stem)
    if not m:
        raise SeriesError("the file name has no step number before its extension (like name_0001.vtu)", path)
    prefix = m.group("prefix")
    rx = re.compile(re.escape(prefix) + r"(\d+)" + re.escape(ext) + r"$", re.IGNORECASE)
    found = []
    for entry in os.scandir(path.parent if str(path.parent) else "."):
        mm = rx.match(entry.name)
        if mm and entry.is_file():
            found.append((int(mm.group(1)), mm.group(1), path.parent / entry.name))
    if not found:
        raise SeriesError("file not found", path)
    found.sort(key=lambda r: (r[0], r[1]))
    nums = np.array([r[0] for r in found])
    if len(np.unique(nums)) != len(nums):
        dup = int(nums[np.flatnonzero(np.diff(nums) == 0)[0]])
        names = [r[2].name for r in found if r[0] == dup]
        raise SeriesError(f"step number {dup} appears twice ({', '.join(names)})", path)
    if len(nums) > 2 and not allow_gaps:
        d = np.diff(nums)
        stride = int(d.min())
        hole = np.flatnonzero(d != stride)
        if len(hole):
            a, b = int(nums[hole[0]]), int(nums[hole[0] + 1])
            raise SeriesError(f"step {a + stride} is missing (numbers go {a} -> {b}, stride {stride}); "
                              "pass allow_gaps to load the series anyway", found[hole[0] + 1][2])
    return [(float(n), p) for n, _, p in found]


def discover(path, sequence: bool = True, allow_gaps: bool = False) -> list:
    """Steps of the series that ``path`` belongs to: a .pvd or .series file, or (with
    ``sequence``) the numbered siblings of a mesh file; else the file alone."""
    path = Path(path)
    ext = path.suffix.lower()
    if ext in SERIES_EXTENSIONS:
        if not path.exists():
            raise SeriesError("file not found", path)
        rows = _pvd_steps(path) if ext == ".pvd" else _json_steps(path)
    elif sequence:
        rows = numbered_siblings(path, allow_gaps)
    else:
        if not path.exists():
            raise SeriesError("file not found", path)
        rows = [(0.0, path)]
    steps = [Step(k, t, Path(p)) for k, (t, p) in enumerate(rows)]
    for s in steps:
        if s.path.suffix.lower() not in SUPPORTED_EXTENSIONS:
            raise _step_error(s, f"unsupported file type {s.path.suffix!r}")
        if not s.path.is_file():
            raise _step_error(s, "file not found (listed by the series)" if ext in SERIES_EXTENSIONS else "file not found")
    return steps


# ---- the series --------------------------------------------------------------------------

@dataclass
class StepInfo:
    """What ``scan`` learnt about a step without keeping its arrays."""

    geometry: str                 # geometry_hash of the step's mesh
    n_points: int
    n_tets: int
    ranges: dict = dc_field(default_factory=dict)  # field -> (lo, hi)


class Series:
    """A sequence of steps, read lazily.

    steps:        list of Step (index, time, path)
    cache_steps:  how many decoded steps to keep (LRU)
    strict_points: a step whose point count differs from the first step's is an error
                  (off: each distinct mesh simply gets its own geometry)
    """

    def __init__(self, steps, source="", cache_steps: int = 2, strict_points: bool = True, loader=None):
        if not steps:
            raise SeriesError("the series has no steps", source)
        self.steps = list(steps)
        self.source = str(source)
        self.cache_steps = max(1, int(cache_steps))
        self.strict_points = strict_points
        self._read = loader or (lambda step: read_mesh(step.path))
        self._lru: OrderedDict = OrderedDict()   # index -> TetMesh
        self._geometry: dict = {}                # hash -> TetMesh holding only the geometry
        self.info: dict = {}                     # index -> StepInfo
        self.reads = 0                           # files read so far (for tests and benches)

    @classmethod
    def open(cls, path, sequence: bool = True, allow_gaps: bool = False, **kw) -> "Series":
        return cls(discover(path, sequence, allow_gaps), source=path, **kw)

    def __len__(self):
        return len(self.steps)

    @property
    def times(self) -> np.ndarray:
        return np.array([s.time for s in self.steps])

    # ---- loading -----------------------------------------------------------------------
    def _load(self, i: int) -> TetMesh:
        step = self.steps[i]
        try:
            mesh = self._read(step)
        except SeriesError:
            raise
        except MeshError as e:
            raise SeriesError(f"step {step.index} (time {step.time:g}): {e}") from None
        self.reads += 1
        if i != 0:
            self._check_against_first(step, mesh, self._first_info())
        key = mesh.geometry_hash
        geo = self._geometry.get(key)
        if geo is None:
            geo = self._geometry[key] = mesh.with_fields(source=mesh.source)
            geo.volumes, geo.bounds  # computed once here, so that every step mesh shares them
        out = geo.with_fields(mesh.point_data, mesh.cell_data, source=mesh.source)
        if i not in self.info:
            self.info[i] = StepInfo(key, mesh.n_points, mesh.n_tets,
                                    {n: mesh.field_range(n) for n in mesh.field_names})
        return out

    def _first_info(self) -> StepInfo:
        if 0 not in self.info:
            self.step_mesh(0)
        return self.info[0]

    def _check_against_first(self, step, mesh, first: StepInfo):
        if self.strict_points and mesh.n_points != first.n_points:
            raise _step_error(step, f"has {mesh.n_points} points, the first step ({self.steps[0].path.name}) has "
                                    f"{first.n_points}: not a series of one mesh")
        missing = [n for n in first.ranges if n not in mesh.point_data and n not in mesh.cell_data]
        if missing:
            raise _step_error(step, f"field {missing[0]!r} of the first step is missing"
                                    f" (this step has: {', '.join(mesh.field_names) or 'no fields'})")

    def step_mesh(self, i: int) -> TetMesh:
        """The TetMesh of step i (its geometry shared with every step of the same mesh)."""
        if not 0 <= i < len(self.steps):
            raise IndexError(f"step {i} out of range 0..{len(self.steps) - 1}")
        hit = self._lru.get(i)
        if hit is not None:
            self._lru.move_to_end(i)
            return hit
        mesh = self._load(i)
        self._lru[i] = mesh
        while len(self._lru) > self.cache_steps:
            self._lru.popitem(last=False)
        return mesh

    def geometry(self, i: int) -> TetMesh:
        """The shared geometry mesh (no fields) of step i: convexify and sort this one."""
        return self._geometry[self.geometry_key(i)]

    def geometry_key(self, i: int) -> str:
        if i not in self.info:
            self.step_mesh(i)
        return self.info[i].geometry

    @property
    def field_names(self) -> list:
        return self.step_mesh(0).field_names

    # ---- whole-series passes ---------------------------------------------------------------
    def scan(self, progress=None, cancel=None) -> dict:
        """Read every step once: checks, geometry hashes and field ranges. ``progress(done,
        total)`` is called after each step; ``cancel()`` returning True stops with
        SeriesCancelled. Returns ``summary()``."""
        n = len(self.steps)
        for i in range(n):
            if cancel is not None and cancel():
                raise SeriesCancelled(f"cancelled after {i} of {n} steps")
            if i not in self.info:
                self._lru.pop(i, None)
                self.step_mesh(i)
            if progress is not None:
                progress(i + 1, n)
        return self.summary()

    def field_range(self, name: str, steps=None) -> tuple:
        """(lo, hi) of a field over the given steps (default: the whole series, "Fit to
        series"); steps not yet read are read (and dropped again)."""
        idx = range(len(self.steps)) if steps is None else steps
        lo, hi = np.inf, -np.inf
        for i in idx:
            if i not in self.info:
                self.step_mesh(i)
            r = self.info[i].ranges.get(name)
            if r is None:
                raise _step_error(self.steps[i], f"has no field {name!r}")
            lo, hi = min(lo, r[0]), max(hi, r[1])
        return float(lo), float(hi)

    def shared_groups(self) -> list:
        """Lists of step indices sharing one geometry, in order of first appearance (steps
        not read yet are read)."""
        groups: dict = {}
        for i in range(len(self.steps)):
            groups.setdefault(self.geometry_key(i), []).append(i)
        return list(groups.values())

    def summary(self) -> dict:
        first = self.step_mesh(0)
        groups = self.shared_groups() if len(self.info) == len(self.steps) else None
        return {
            "source": self.source,
            "steps": [{"index": s.index, "time": s.time, "file": str(s.path),
                       **({"points": self.info[s.index].n_points, "tets": self.info[s.index].n_tets,
                           "mesh": self.info[s.index].geometry[:12]} if s.index in self.info else {})}
                      for s in self.steps],
            "point_fields": list(first.point_data),
            "cell_fields": list(first.cell_data),
            "meshes": len(groups) if groups is not None else None,
        }

    # ---- interpolation ---------------------------------------------------------------------
    def interpolated(self, x: float) -> TetMesh:
        """Step mesh at fractional step position x: fields blended linearly between steps
        floor(x) and floor(x) + 1 when they share a geometry, else the nearer step."""
        n = len(self.steps)
        x = float(np.clip(x, 0, n - 1))
        i = int(np.floor(x))
        a = x - i
        if a < 1e-12 or i + 1 >= n:
            return self.step_mesh(i)
        m0, m1 = self.step_mesh(i), self.step_mesh(i + 1)
        if self.geometry_key(i) != self.geometry_key(i + 1):
            return m0 if a < 0.5 else m1
        mix = lambda d0, d1: {k: (1 - a) * v + a * d1[k] for k, v in d0.items() if k in d1}
        return m0.with_fields(mix(m0.point_data, m1.point_data), mix(m0.cell_data, m1.cell_data))


# ---- frame -> step -----------------------------------------------------------------------

def frame_to_step(frame: float, n_steps: int, start: int = 1, frame_step: float = 1.0, offset: int = 0,
                  mode: str = "hold", interpolate: bool = False) -> float:
    """Step position shown at scene ``frame``: step k is shown from frame
    start + k * frame_step on (shifted by ``offset`` steps). Outside the series, "hold" keeps
    the first/last step, "loop" wraps around, "blank" returns -1. An integer unless
    ``interpolate``."""
    if n_steps < 1:
        return -1.0
    if not frame_step > 0:
        raise ValueError(f"frame step must be positive, got {frame_step}")
    x = (float(frame) - start) / frame_step + offset
    if not interpolate:
        x = float(np.floor(x + 1e-9))
    if mode == "loop":
        x = x % n_steps
        if interpolate and x > n_steps - 1:  # between the last and the first step: hold
            x = float(n_steps - 1)
    elif mode == "blank":
        if x < 0 or x > n_steps - 1:
            return -1.0
    else:
        x = float(np.clip(x, 0, n_steps - 1))
    return x


# ---- packing (a self-contained copy: one geometry per distinct mesh, fields per step) ----

def series_meta(series: Series) -> str:
    """JSON text describing the steps (times and files) of ``series``."""
    return json.dumps({"source": series.source, "steps": [{"time": s.time, "file": str(s.path)} for s in series.steps]})


def pack_series(series: Series, progress=None, cancel=None) -> dict:
    """A self-contained copy of ``series`` as bytes: {"meta": JSON text, "geometry": {hash:
    npz bytes}, "steps": [npz bytes per step]}; each distinct mesh is stored once."""
    geometry, steps = {}, []
    for kind, key, blob in iter_packed(series, progress, cancel):
        if kind == "geometry":
            geometry[key] = blob
        else:
            steps.append(blob)
    return {"meta": series_meta(series), "geometry": geometry, "steps": steps}


def iter_packed(series: Series, progress=None, cancel=None):
    """Yield ("geometry", hash, npz bytes) for each distinct mesh (before its first step) and
    ("step", index, npz bytes) per step, reading one step at a time (``progress`` and
    ``cancel`` as in ``Series.scan``), so that a caller can store each blob and drop it."""
    seen = set()
    n = len(series)
    for i in range(n):
        if cancel is not None and cancel():
            raise SeriesCancelled(f"cancelled after {i} of {n} steps")
        m = series.step_mesh(i)
        key = series.geometry_key(i)
        if key not in seen:
            seen.add(key)
            yield "geometry", key, pack_arrays({"points": m.points, "tets": m.tets, "cell_ids": m.cell_ids,
                                         "meta": np.array([m.reoriented, m.dropped], dtype=np.int64)})
        arrays = {"geometry": np.array(key)}
        for kind, data in (("p", m.point_data), ("c", m.cell_data)):
            arrays[f"{kind}_names"] = np.array(list(data), dtype=str)
            for k, v in enumerate(data.values()):
                arrays[f"{kind}_{k}"] = v
        yield "step", i, pack_arrays(arrays)
        if progress is not None:
            progress(i + 1, n)


def packed_series(meta: str, geometry: dict, steps, cache_steps: int = 2) -> Series:
    """The Series stored by ``pack_series`` (``geometry`` and ``steps`` map to bytes-like
    blobs, read only when a step is needed); it needs none of the source files."""
    info = json.loads(meta)
    rows = [Step(k, float(e["time"]), Path(e["file"])) for k, e in enumerate(info["steps"])]
    decoded: dict = {}

    def load(step: Step) -> TetMesh:
        d = unpack_arrays(steps[step.index])
        key = str(d["geometry"])
        geo = decoded.get(key)
        if geo is None:
            g = unpack_arrays(geometry[key])
            geo = decoded[key] = TetMesh(g["points"], g["tets"], cell_ids=g["cell_ids"], reoriented=int(g["meta"][0]),
                                         dropped=int(g["meta"][1]), source=str(step.path))
        fields = {kind: {str(nm): d[f"{kind}_{k}"] for k, nm in enumerate(d[f"{kind}_names"])} for kind in ("p", "c")}
        return geo.with_fields(fields["p"], fields["c"], source=str(step.path))

    return Series(rows, source=info.get("source", ""), cache_steps=cache_steps, strict_points=False, loader=load)
