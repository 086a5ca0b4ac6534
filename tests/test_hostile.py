"""Hostile input, table-driven: bad mesh files (generated here, no blobs) through every CLI
command, and bad arguments on a good mesh. Every call must exit with status 2 and print one
line 'error: ...' naming the file (and line where there is one), no traceback, no JSON, no
change to any source file, within a 2 GiB address space.

The calls run through ``cli.main`` in one child process (``hostile_driver``) to keep the test
short on a small machine: main returns the exit status the command line gets, and the driver
catches anything that escapes main (a traceback) as a failure of that call. A few cases are
also run as real ``python -m tetra_convexify.cli`` processes to check the exit status there.
"""
from __future__ import annotations

import hashlib
import json
import os
import re
import resource
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest

from tetra_convexify.core.mesh.writers import write_mesh
from tetra_convexify.sample_scenes.generators import make_sample

ROOT = Path(__file__).resolve().parents[1]
MEMORY_LIMIT = 2 << 30  # address space of the child running the CLI

# ---- generated bad files ---------------------------------------------------------------

CUBE_PTS = "0 0 0 0\n1 0 0 1\n0 1 0 2\n0 0 1 3\n1 1 1 4\n"
GOOD_TETS = "0 1 2 3\n1 2 3 4\n"


def off(points=CUBE_PTS, tets=GOOD_TETS, header=None):
    np_, nt = points.count("\n"), tets.count("\n")
    return ((header or f"{np_} {nt}") + "\n" + points + tets).encode()


def vtu_xml(points="0 0 0 1 0 0 0 1 0 0 0 1", conn="0 1 2 3", types="10", offsets="4", ncomp=3,
            conn_type="Int64", npts=None, ncells=1, point_data=""):
    npts = npts if npts is not None else len(points.split()) // ncomp
    return (f'<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid" version="0.1">\n<UnstructuredGrid>\n'
            f'<Piece NumberOfPoints="{npts}" NumberOfCells="{ncells}">\n'
            f'<Points><DataArray type="Float64" NumberOfComponents="{ncomp}" format="ascii">{points}</DataArray></Points>\n'
            f'<Cells><DataArray type="{conn_type}" Name="connectivity" format="ascii">{conn}</DataArray>\n'
            f'<DataArray type="Int64" Name="offsets" format="ascii">{offsets}</DataArray>\n'
            f'<DataArray type="UInt8" Name="types" format="ascii">{types}</DataArray></Cells>\n'
            f'{point_data}</Piece>\n</UnstructuredGrid>\n</VTKFile>\n').encode()


def vtu_zlib_bomb(expanded=256 << 20):
    """A .vtu whose Points are one zlib block expanding to ``expanded`` bytes of zeros,
    compressed on the fly (a few hundred kB, no big buffer in the test)."""
    c = zlib.compressobj(9)
    zero = bytes(1 << 20)
    comp = b"".join(c.compress(zero) for _ in range(expanded >> 20)) + c.flush()
    header = struct.pack("<4Q", 1, expanded, expanded, len(comp))  # blocks, block size, last size, sizes
    npts = expanded // 24
    xml = (f'<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid" version="0.1" header_type="UInt64" '
           f'compressor="vtkZLibDataCompressor" byte_order="LittleEndian">\n<UnstructuredGrid>\n'
           f'<Piece NumberOfPoints="{npts}" NumberOfCells="1">\n'
           f'<Points><DataArray type="Float64" NumberOfComponents="3" format="appended" offset="0"/></Points>\n'
           f'<Cells><DataArray type="Int64" Name="connectivity" format="ascii">0 1 2 3</DataArray>\n'
           f'<DataArray type="Int64" Name="offsets" format="ascii">4</DataArray>\n'
           f'<DataArray type="UInt8" Name="types" format="ascii">10</DataArray></Cells>\n'
           f'</Piece>\n</UnstructuredGrid>\n<AppendedData encoding="raw">\n_').encode()
    return xml + header + comp + b"\n</AppendedData>\n</VTKFile>\n"


def vtk_legacy(cells="4 0 1 2 3", types="10", ncells=1, size=5):
    return ("# vtk DataFile Version 3.0\nv\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 5 double\n"
            "0 0 0 1 0 0 0 1 0 0 0 1 1 1 1\n"
            f"CELLS {ncells} {size}\n{cells}\nCELL_TYPES {ncells}\n{types}\n").encode()


# (name, file name, bytes or callable, regex the message must match after "error: FILE")
FILE_CASES = [
    ("off_truncated", "trunc.off", off(points="0 0 0 1\n1 0 0 1\n", tets="", header="4 1"), r":3: truncated"),
    ("off_extra_tets", "extra.off", off(tets=GOOD_TETS + "0 1 2 4\n", header="5 2"), r":9: header declares 5 vertices and 2 tets, but 1 more"),
    ("off_nan_point", "nanpt.off", off(points=CUBE_PTS.replace("1 0 0 1", "nan 0 0 1")), r":3: point 1 has a NaN"),
    ("off_huge_coords", "huge.off", off(points=CUBE_PTS.replace("1 1 1 4", "1e300 1e300 1e300 4")), r":6: point 4 has a coordinate beyond"),
    # one tet twice: no face is shared by three cells, so only the duplicate check sees it
    ("off_duplicate_tet", "dup.off", off(points=CUBE_PTS[:-8], tets="0 1 2 3\n0 1 2 3\n"),
     r": cells 0 and 1 are the same tet repeated with the same vertices \(lines 6 and 7\)"),
    ("off_flipped_duplicate", "flip.off", off(points=CUBE_PTS[:-8], tets="0 1 2 3\n0 2 1 3\n"),
     r": cells 0 and 1 are the same tet repeated with the opposite orientation"),
    ("off_float_index", "fidx.off", off(tets="0 1 2 3.5\n1 2 3 4\n"), r":7: tet 0 has a non-integer vertex index"),
    ("off_index_range", "range.off", off(tets="0 1 2 3\n1 2 3 9\n"), r":8: cell 1 uses vertex index 9"),
    ("off_sparse", "sparse.off", lambda p: _sparse(p, b"5 2\n", 1 << 30), r":2: not a text file \(NUL byte"),
    ("off_binary", "bin.off", bytes(range(128, 256)) * 4, r":1: not a text file"),
    ("off_huge_counts", "counts.off", off(header="999999999 999999999"), r":\d+: truncated: header declares 999999999 vertices"),
    ("off_surface", "surf.off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", r":1: this is a surface OFF file"),
    ("off_flat", "flat.off", b"4 1\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n0 1 2 3\n", r": all 1 cells have zero volume"),
    ("off_newline_name", "bad\nname.off", off(header="9 9"), r":\d+: truncated"),
    ("off_garbage", "garbage.off", b"4 1\n0 0 0\n1 x 0\n0 1 0\n0 0 1\n0 1 2 3\n", r":3: cannot parse 'x'"),
    ("vtu_nan_point", "nan.vtu", vtu_xml(points="0 0 0 1 0 0 0 nan 0 0 0 1"), r": point 2 has a NaN"),
    ("vtu_zlib_bomb", "bomb.vtu", vtu_zlib_bomb(), r": compressed data expands to more than"),
    ("vtu_float_connectivity", "fconn.vtu", vtu_xml(conn="0 1 2.5 3", conn_type="Float64"), r": cell 0 has a non-integer vertex index"),
    ("vtu_4d_points", "p4.vtu", vtu_xml(points="0 0 0 0 1 0 0 0 0 1 0 0 0 0 1 0", ncomp=4), r": points have 4 coordinates"),
    ("vtu_truncated", "trunc.vtu", vtu_xml()[:200], r": cannot be read as vtu"),
    ("vtu_duplicate_hex", "duphex.vtu",
     vtu_xml(points="0 0 0 1 0 0 1 1 0 0 1 0 0 0 1 1 0 1 1 1 1 0 1 1", conn="0 1 2 3 4 5 6 7 0 1 2 3 4 5 6 7",
             types="12 12", offsets="8 16", ncells=2), r": cells 0 and 1 are the same tet repeated with the same vertices"),
    ("vtk_unknown_type", "t99.vtk", vtk_legacy(cells="4 0 1 2 3\n4 1 2 3 4", types="10\n99", ncells=2, size=10),
     r": cannot be read as vtk: .*types 99"),
    ("vtu_unknown_type", "t99.vtu", vtu_xml(points="0 0 0 1 0 0 0 1 0 0 0 1 1 1 1", conn="0 1 2 3 1 2 3 4", types="10 99",
                                            offsets="4 8", ncells=2), r": unsupported cell type: .*type 99"),
    ("vtu_penta_prism", "penta.vtu", vtu_xml(points=" ".join(["0 0 0 1 0 0 1 1 0 0 1 0 0.5 1.5 0"] * 2)[:-1] + "1", conn=" ".join(map(str, range(10))),
                                             types="15", offsets="10", ncells=1),
     r": cannot be read as vtu: unsupported cell type 'penta_prism'"),
    ("vtk_penta_prism", "penta.vtk",
     vtk_legacy(cells="4 0 1 2 3\n10 0 1 2 3 4 0 1 2 3 4", types="10\n15", ncells=2, size=16), r": cannot be read as vtk: unsupported cell type 'penta_prism'"),
    ("vtk_garbage", "junk.vtk", b"# vtk DataFile Version 3.0\nv\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 5 double\n1 2\n", r": cannot be read as vtk"),
    ("folder", "folder.off", lambda p: p.mkdir(), r": is a folder, not a mesh file"),
    ("fifo", "fifo.vtu", lambda p: os.mkfifo(p), r": file is empty"),
    ("vtu_xml_bomb", "laughs.vtu", ('<?xml version="1.0"?>\n<!DOCTYPE l [<!ENTITY a "aaaaaaaaaa">'
                                    + "".join(f'<!ENTITY {c} "{("&" + p + ";") * 10}">' for p, c in zip("abcdefgh", "bcdefghi"))
                                    + ']>\n<VTKFile type="UnstructuredGrid">&i;</VTKFile>\n').encode(), r": cannot be read as vtu"),
    ("node_without_ele", "lonely.node", b"4 3 0 0\n0 0 0 0\n1 1 0 0\n2 0 1 0\n3 0 0 1\n", r": cannot be read as tetgen"),
    ("symlink_loop", "loop.off", lambda p: p.symlink_to(p), r": cannot open: Too many levels of symbolic links"),
    ("vtu_huge_count", "count.vtu", vtu_xml(npts=10 ** 12), r": cannot be read as vtu"),
    ("medit_huge_count", "count.mesh", b"MeshVersionFormatted 2\nDimension 3\nVertices\n999999999\n0 0 0 0\nEnd\n",
     r": cannot be read as medit"),
    ("msh_garbage", "junk.msh", b"$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n99999999\n", r": cannot be read as gmsh"),
]


# Non-finite field values: the field is dropped with one warning line naming the file (and
# line), the mesh loads, and the JSON stays strict JSON.
FIELD_CASES = [
    ("off_inf_scalar", "infs.off", off(points=CUBE_PTS.replace("0 1 0 2", "0 1 0 inf")), "scalar",
     r":4: point field 'scalar' dropped: NaN or infinite at point 2 \(1 such values\)"),
    ("vtu_nan_field", "nanf.vtu", vtu_xml(point_data='<PointData><DataArray type="Float64" Name="T" format="ascii">1 2 nan 4</DataArray>'
                                                     '<DataArray type="Float64" Name="ok" format="ascii">1 2 3 4</DataArray></PointData>\n'),
     "T", r": point field 'T' dropped: NaN or infinite at point 2"),
    ("vtu_nan_cell_field", "nanc.vtu", vtu_xml(point_data='<CellData><DataArray type="Float64" Name="p" format="ascii">inf</DataArray></CellData>\n'),
     "p", r": cell field 'p' dropped: NaN or infinite at cell 0"),
]


def _sparse(path: Path, head: bytes, size: int):
    with open(path, "wb") as fh:
        fh.write(head)
        fh.truncate(size)  # a hole: no disk space, reads as zeros


def make_case_files(folder: Path) -> dict[str, Path]:
    folder.mkdir(parents=True, exist_ok=True)
    paths = {}
    for name, fname, content, _ in FILE_CASES:
        p = folder / fname
        content(p) if callable(content) else p.write_bytes(content)
        paths[name] = p
    return paths


def checksums(folder: Path) -> dict[str, str]:
    out = {}
    for p in sorted(folder.rglob("*")):
        if p.is_file() and not p.is_symlink():
            h = hashlib.sha256()
            with open(p, "rb") as fh:
                for block in iter(lambda: fh.read(1 << 22), b""):
                    h.update(block)
            out[str(p)] = h.hexdigest()
    return out


def commands_for(path: Path, out: Path) -> dict[str, list[str]]:
    """Every CLI command (batch runs in its own test) on one input file."""
    p = str(path)
    return {
        "info": ["info", p],
        "convexify": ["convexify", p, "--candidates", "2", "--export", str(out / "cells.glb")],
        "sort": ["sort", p, "--eye", "5", "4", "3", "--candidates", "2", "--out", str(out / "order.npy")],
        "render": ["render", p, "--eye", "5", "4", "3", "--out", str(out / "img.png"), "--size", "8", "8"],
    }


# ---- running the CLI in one bounded child ----------------------------------------------

DRIVER = r'''
import contextlib, io, json, sys, traceback, warnings
warnings.simplefilter("always")
from tetra_convexify import cli
calls = json.load(open(sys.argv[1]))
results = []
for argv in calls:
    out, err = io.StringIO(), io.StringIO()
    tb = None
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = cli.main(argv)
        except SystemExit as e:
            rc = e.code if isinstance(e.code, int) else 1
        except BaseException:
            rc, tb = None, traceback.format_exc()
    results.append({"argv": argv, "rc": rc, "stdout": out.getvalue(), "stderr": err.getvalue(), "traceback": tb})
json.dump(results, open(sys.argv[2], "w"))
'''


def _limit_memory():
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))


def run_calls(calls: list[list[str]], tmp: Path, timeout=900, limit=True) -> list[dict]:
    (tmp / "calls.json").write_text(json.dumps(calls))
    (tmp / "driver.py").write_text(DRIVER)
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    env.pop("TETRA_DEBUG", None)
    res = subprocess.run([sys.executable, str(tmp / "driver.py"), str(tmp / "calls.json"), str(tmp / "results.json")],
                         capture_output=True, text=True, cwd=ROOT, timeout=timeout, env=env,
                         preexec_fn=_limit_memory if limit else None)
    assert res.returncode == 0, f"the driver died (memory limit {MEMORY_LIMIT >> 20} MiB?):\n{res.stderr[-3000:]}"
    return json.loads((tmp / "results.json").read_text())


def assert_refused(r: dict, pattern: str):
    """Exit 2, nothing on stdout, exactly one stderr line 'error: ...' matching ``pattern``."""
    what = " ".join(r["argv"])
    assert r["traceback"] is None, f"{what}: escaped main:\n{r['traceback']}"
    assert "Traceback" not in r["stderr"], f"{what}: {r['stderr']}"
    assert r["rc"] == 2, f"{what}: exit {r['rc']}, stderr {r['stderr']!r}"
    assert r["stdout"] == "", f"{what}: printed {r['stdout'][:200]!r}"
    lines = r["stderr"].splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), f"{what}: stderr {r['stderr']!r}"
    assert re.search(pattern, lines[0]), f"{what}: {lines[0]!r} does not match {pattern!r}"


def all_refused(results, patterns):
    """assert_refused on every call, reporting every failure at once."""
    failed = []
    for r, pattern in zip(results, patterns):
        try:
            assert_refused(r, pattern)
        except AssertionError as e:
            failed.append(str(e).split("\nassert")[0])
    assert not failed, f"{len(failed)} of {len(results)} calls:\n" + "\n".join(failed)


def escaped(path) -> str:
    return re.escape(str(path).replace("\n", "\\n"))


@pytest.fixture(scope="module")
def hostile_files(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("hostile")
    return tmp, make_case_files(tmp / "src")


def test_every_bad_file_through_every_command(hostile_files):
    tmp, paths = hostile_files
    src = tmp / "src"
    out = tmp / "out"
    out.mkdir()
    before = checksums(src)
    calls, expect = [], []
    for name, _, _, pattern in FILE_CASES:
        for cmd, argv in commands_for(paths[name], out).items():
            calls.append(argv)
            expect.append((name, cmd, "^error: " + escaped(paths[name]) + pattern))
    results = run_calls(calls, tmp)
    all_refused(results, [pattern for _, _, pattern in expect])
    # one file, one message: the same line from every command
    by_case = {}
    for r, (name, _, _) in zip(results, expect):
        by_case.setdefault(name, set()).add(r["stderr"])
    assert all(len(v) == 1 for v in by_case.values()), {k: v for k, v in by_case.items() if len(v) > 1}
    assert checksums(src) == before
    assert not any(out.iterdir()), list(out.iterdir())  # nothing written for a refused input


# ---- bad arguments on a good mesh -------------------------------------------------------

def _tf(tmp: Path, name: str, obj) -> str:
    p = tmp / name
    p.write_text(obj if isinstance(obj, str) else json.dumps(obj))
    return str(p)


def argument_cases(tmp: Path, mesh: Path, out: Path):
    """(argv, pattern) pairs: every one must be refused before any work."""
    m = str(mesh)
    img = str(out / "a.png")
    view = ["--eye", "5", "4", "3"]
    deep = _tf(tmp, "deep.json", '{"points": ' + "[" * 100000 + "]" * 100000 + "}")
    many = _tf(tmp, "many.json", {"range": [0, 1], "points": [[i / 1e5, 1, 1, 1, 1] for i in range(100000)]})
    five_k = _tf(tmp, "5k.json", {"points": [[i, 1, 1, 1, 1] for i in range(5000)]})
    null_range = _tf(tmp, "nullr.json", {"range": [None, 1], "points": [[0, 1, 1, 1, 1], [1, 1, 1, 1, 1]]})
    null_dens = _tf(tmp, "nulld.json", {"points": [[0, 1, 1, 1, None], [1, 1, 1, 1, 1]]})
    dense = _tf(tmp, "dense.json", {"points": [[0, 1, 1, 1, 1e308], [1, 1, 1, 1, 1e308]]})
    link = out / "link.png"
    link.symlink_to(mesh)
    link_npy = out / "link.npy"
    link_npy.symlink_to(mesh)
    link_glb = out / "link.glb"
    link_glb.symlink_to(mesh)
    hard = out / "hard.png"
    os.link(mesh, hard)
    a_file = out / "plain_file"
    a_file.write_text("x")
    render = lambda *a: ["render", m, *a] + ([] if "--out" in a else ["--out", img]) + (
        [] if {"--eye", "--direction"} & set(a) else view)
    sort = lambda *a: ["sort", m, *a] + ([] if {"--eye", "--direction"} & set(a) else view)
    conv = lambda *a: ["convexify", m, *a]
    cases = []
    for cmd in (conv, sort):  # the hang
        cases.append((cmd("--max-elongation", "nan"), r"--max-elongation must be at least 1"))
        cases.append((cmd("--max-elongation", "0.5"), r"--max-elongation must be at least 1"))
        cases.append((cmd("--max-contacts", "-3"), r"--max-contacts must be at least 1"))
        cases.append((cmd("--seed", "-1"), r"--seed must be between 0"))
        cases.append((cmd("--candidates", "0"), r"--candidates must be between 1"))
    cases += [
        (render("--eye", "nan", "0", "0"), r"--eye must be finite"),
        (render("--eye", "inf", "0", "0"), r"--eye must be finite"),
        (render("--eye", "1", "2", "3", "--target", "1", "2", "3"), r"--eye and --target are the same point"),
        (render("--eye", "0.5", "0.5", "0.5"), r"camera: target - eye must be non-zero"),  # the mesh centre
        (render("--fov", "0"), r"--fov must be between 0 and 180"),
        (render("--fov", "180"), r"--fov must be between 0 and 180"),
        (render("--fov", "nan"), r"--fov must be between 0 and 180"),
        (render("--up", "0", "0", "0"), r"--up must be a non-zero vector"),
        (render("--eye", "0", "0", "5", "--target", "0", "0", "0", "--up", "0", "0", "-2"), r"--up is parallel"),
        (render("--direction", "0", "0", "1", "--up", "0", "0", "1"), r"--up is parallel"),
        (render("--direction", "0", "0", "0"), r"--direction must be a non-zero vector"),
        (render("--density-scale", "nan"), r"--density-scale must be a finite number > 0"),
        (render("--density-scale", "-1"), r"--density-scale must be a finite number > 0"),
        (render("--density-scale", "inf"), r"--density-scale must be a finite number > 0"),
        (render("--density-scale", "1e300"), r"density too high"),
        (render("--tf", dense), r"density too high|at most 1e\+30"),
        (render("--tf", null_range), r'"range" must be \[lo, hi\]'),
        (render("--tf", null_dens), r"point 0 must be \[s, r, g, b, density\]"),
        (render("--tf", deep), r"nested too deeply"),
        (render("--tf", many), r"file is larger than 1048576 bytes"),
        (render("--tf", five_k), r"needs 1 to 4096 points, has 5000"),
        (render("--size", "100000", "100000"), r"--size 100000 100000"),
        (render("--size", "0", "10"), r"--size 0 10"),
        (render("--size", "x", "10"), r"argument --size: invalid int value"),
        (render("--out", str(link)), r"is the input file"),
        (render("--out", str(hard)), r"is the input file"),
        (render("--out", str(out / "x.jpg")), r"must end in .png or .exr"),
        (render("--out", str(out / ("n" * 300 + ".png"))), r"longer than 255 bytes"),
        (render("--out", str(a_file / "x.png")), r"is a file, not a folder"),
        (render("--out", str(out / "dir.png"), "--size", "8", "8"), r"is a folder"),
        (sort("--out", str(link_npy)), r"is the input file"),
        (sort("--repeat", "0"), r"--repeat must be between 1"),
        (conv("--export", str(link_glb)), r"is the input file"),
        (conv("--export", str(out / "cells.xyz")), r"unsupported extension '.xyz'"),
        (conv("--export", str(out / "cells")), r"unsupported extension '\(none\)'"),
        (conv("--export", str(out / "adir.glb")), r"is a folder"),
        (["info", str(tmp / ("m" * 300 + ".off"))], r"cannot open: File name too long"),
        (["render", m, "--eye", "1", "--out", img], r"argument --eye: expected 3 arguments"),
        (["nosuchcommand"], r"invalid choice"),
    ]
    (out / "dir.png").mkdir()
    (out / "adir.glb").mkdir()
    return cases


def test_bad_arguments_refused_before_any_work(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    mesh = src / "cube.off"
    write_mesh(make_sample("cube_grid", 1), mesh)
    out = tmp_path / "out"
    out.mkdir()
    cases = argument_cases(src, mesh, out)
    before = checksums(src)
    results = run_calls([argv for argv, _ in cases], tmp_path)
    all_refused(results, [pattern for _, pattern in cases])
    assert checksums(src) == before
    assert sorted(p.name for p in out.iterdir()) == sorted(["link.png", "link.npy", "link.glb", "hard.png", "plain_file",
                                                            "dir.png", "adir.glb"])


def test_non_finite_fields_are_dropped_with_a_warning(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    paths = {}
    for name, fname, content, _, _ in FIELD_CASES:
        paths[name] = src / fname
        paths[name].write_bytes(content)
    before = checksums(src)
    results = run_calls([["info", str(p)] for p in paths.values()], tmp_path)
    for r, (name, _, _, field, pattern) in zip(results, FIELD_CASES):
        assert r["traceback"] is None and r["rc"] == 0, r
        def refuse(c):
            raise AssertionError(f"{c} in the JSON")
        info = json.loads(r["stdout"], parse_constant=refuse)
        assert field not in info["fields"] and info["tets"] == (2 if name.startswith("off") else 1)
        lines = r["stderr"].splitlines()
        assert len(lines) == 1 and re.match("^warning: " + escaped(paths[name]) + pattern, lines[0]), lines
    assert "ok" in json.loads(results[1]["stdout"])["fields"]  # the other field stays
    assert checksums(src) == before


def test_real_processes_exit_2(hostile_files, tmp_path):
    """The exit status as a shell sees it, for a few of the cases above."""
    _, paths = hostile_files
    for name in ("off_duplicate_tet", "vtu_zlib_bomb", "off_newline_name"):
        res = subprocess.run([sys.executable, "-m", "tetra_convexify.cli", "sort", str(paths[name]), "--eye", "5", "4", "3"],
                             capture_output=True, text=True, cwd=ROOT, timeout=300, preexec_fn=_limit_memory)
        assert res.returncode == 2 and res.stdout == "" and len(res.stderr.splitlines()) == 1, (name, res.stderr)
    res = subprocess.run([sys.executable, "-m", "tetra_convexify.cli", "render", str(paths["off_truncated"]),
                          "--eye", "1", "1", "1", "--size", "100000", "100000", "--out", str(tmp_path / "x.png")],
                         capture_output=True, text=True, cwd=ROOT, timeout=300, preexec_fn=_limit_memory)
    assert res.returncode == 2 and res.stderr.startswith("error: --size 100000 100000"), res.stderr


# ---- Blender: the import operator, drag and drop, and the batch job --------------------

BLENDER_IMPORT = r'''
import json, os, sys
files = json.loads(ARGS[0])
bpy.ops.wm.read_homefile(use_empty=True)
fh = getattr(bpy.types, "IO_FH_tetra", None)
out = {"file_handler": None if fh is None else [fh.bl_import_operator, fh.bl_file_extensions], "cases": {}}

def state():
    return {"objects": sorted(o.name for o in bpy.data.objects), "meshes": sorted(m.name for m in bpy.data.meshes),
            "collections": sorted(c.name for c in bpy.data.collections), "scene_objects": len(bpy.context.scene.objects)}

def attempt(**kw):
    try:
        ret = bpy.ops.import_mesh.tetra("EXEC_DEFAULT", **kw)
        return {"ret": sorted(ret), "error": None}
    except RuntimeError as e:  # how a script sees an operator's ERROR report
        return {"ret": None, "error": str(e)}

# The undo history: a marker step, then the failed imports, then one undo must remove the
# marker (a failed import that pushed a step would be undone instead).
bpy.ops.ed.undo_push(message="start")
marker = bpy.data.objects.new("Marker", None)
bpy.context.scene.collection.objects.link(marker)
bpy.ops.ed.undo_push(message="marker")
before = state()
for name, path in files.items():
    menu = attempt(filepath=path)                       # File > Import
    drop = attempt(directory=os.path.dirname(path) + os.sep, files=[{"name": os.path.basename(path)}])  # drag and drop
    out["cases"][name] = {"menu": menu, "drop": drop, "same_state": state() == before}
bpy.ops.ed.undo()
out["marker_after_undo"] = "Marker" in bpy.data.objects
out["alive"] = True
report(out)
'''


def _cli_lines(paths: dict, tmp: Path) -> dict:
    """The CLI's error line per file, without the memory limit (as Blender runs): a file that
    declares more than the limit allows gets meshio's own reason there."""
    results = run_calls([["info", str(p)] for p in paths.values()], tmp, limit=False)
    return {name: r["stderr"].strip() for name, r in zip(paths, results)}


@pytest.mark.blender
def test_blender_import_and_drop_refuse_bad_files(hostile_files, tmp_path):
    from blender_harness import built_zip, run_in_blender

    built_zip()
    _, paths = hostile_files
    src = paths["off_truncated"].parent
    before = checksums(src)
    expect = _cli_lines(paths, tmp_path)
    res = run_in_blender(BLENDER_IMPORT, user_dir=tmp_path / "user", args=[json.dumps({k: str(v) for k, v in paths.items()})])
    assert res["alive"]
    op, exts = res["file_handler"]
    assert op == "import_mesh.tetra" and {".off", ".vtu", ".vtk", ".msh"} <= set(exts.split(";"))
    bad = []
    for name, case in res["cases"].items():
        cli_line = expect[name]
        assert cli_line.startswith("error: ")
        for how in ("menu", "drop"):
            got = case[how]
            # the status bar's one line is the CLI's line (after 'Error: ' / 'error: ')
            if got["error"] is None or got["error"].strip().splitlines() != ["Error: " + cli_line[len("error: "):]]:
                bad.append((name, how, got, cli_line))
        if not case["same_state"]:
            bad.append((name, "scene changed"))
    assert not bad, bad
    assert res["marker_after_undo"] is False  # no failed import pushed an undo step
    assert checksums(src) == before


@pytest.mark.blender
def test_batch_reports_every_bad_file_and_goes_on(hostile_files, tmp_path):
    _, paths = hostile_files
    folder = tmp_path / "in"
    folder.mkdir()
    names = ("off_duplicate_tet", "off_nan_point", "vtu_zlib_bomb", "vtu_duplicate_hex", "off_extra_tets",
             "folder", "fifo", "symlink_loop", "vtu_unknown_type")
    for name in names:
        fname, content = next((f, c) for n, f, c, _ in FILE_CASES if n == name)
        content(folder / fname) if callable(content) else (folder / fname).write_bytes(content)
    write_mesh(make_sample("cube_grid", 1), folder / "zz_good.off")
    before = checksums(folder)
    expect = _cli_lines({n: folder / paths[n].name for n in names}, tmp_path)
    out = tmp_path / "out"
    res = subprocess.run([sys.executable, "-m", "tetra_convexify.cli", "batch", "--input", str(folder), "--output", str(out),
                          "--frames", "1", "--size", "8", "8", "--candidates", "2"],
                         capture_output=True, text=True, cwd=ROOT, timeout=900)
    assert res.returncode == 2, res.stderr[-3000:]
    assert "Traceback" not in res.stderr + res.stdout
    report = json.loads((out / "report.json").read_text())
    by_file = {Path(m["file"]).name: m for m in report["meshes"]}
    for name, line in expect.items():
        assert by_file[Path(line.split(": ")[1].split(":")[0]).name]["error"] == line[len("error: "):]
    errors = [ln for ln in res.stderr.splitlines() if ln.startswith("error: ")]
    assert sorted(errors) == sorted(expect.values())
    assert "error" not in by_file["zz_good.off"] and by_file["zz_good.off"]["tets"] == 6
    assert checksums(folder) == before


@pytest.mark.blender
def test_batch_refuses_outputs_that_are_inputs(tmp_path):
    folder = tmp_path / "in"
    folder.mkdir()
    mesh = folder / "cube.off"
    write_mesh(make_sample("cube_grid", 1), mesh)
    out = tmp_path / "out"
    out.mkdir()
    (out / "cube_000.png").symlink_to(mesh)  # the first frame would overwrite the mesh
    os.link(mesh, out / "cube_exterior.glb")
    before = checksums(folder)
    res = subprocess.run([sys.executable, "-m", "tetra_convexify.cli", "batch", "--input", str(folder), "--output", str(out),
                          "--frames", "1", "--size", "8", "8"], capture_output=True, text=True, cwd=ROOT, timeout=900)
    errors = [ln for ln in res.stderr.splitlines() if ln.startswith("error: ")]
    assert res.returncode == 2 and len(errors) == 1, res.stderr[-2000:]
    assert re.fullmatch(f"error: --output {re.escape(str(out))}: cube_(000.png|exterior.glb) there is \\(or links to\\) an "
                        "input mesh; refusing to overwrite it", errors[0]), errors
    assert checksums(folder) == before and not (out / "report.json").exists()
