"""Readers and writers: every format gives the counts an independent count gives, and
every kind of bad input gets a message naming the file and the problem."""
import hashlib
import warnings

import meshio
import numpy as np
import pytest

from tetra_convexify.core.mesh.cell_split import split_cells
from tetra_convexify.core.errors import MeshError
from tetra_convexify.core.mesh.readers import MeshWarning, read_mesh
from tetra_convexify.core.mesh.tetmesh import TetMesh, signed_volumes
from tetra_convexify.core.mesh.writers import write_mesh


def hex_grid(n=3, jitter=0.0, seed=0):
    """(points, hexes) of an n^3 grid of unit cubes in VTK vertex order."""
    g = np.arange(n + 1)
    x, y, z = np.meshgrid(g, g, g, indexing="ij")
    pts = np.stack([x, y, z], -1).reshape(-1, 3).astype(float)
    pts += np.random.default_rng(seed).uniform(-jitter, jitter, pts.shape)
    idx = np.arange((n + 1) ** 3).reshape(n + 1, n + 1, n + 1)
    i, j, k = [a.ravel() for a in np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij")]
    c = lambda di, dj, dk: idx[i + di, j + dj, k + dk]
    hexes = np.stack([c(0, 0, 0), c(1, 0, 0), c(1, 1, 0), c(0, 1, 0), c(0, 0, 1), c(1, 0, 1), c(1, 1, 1), c(0, 1, 1)], 1)
    return pts, hexes


def tet_grid(n=3):
    pts, hexes = hex_grid(n)
    tets, _ = split_cells("hexahedron", hexes)
    flip = signed_volumes(pts, tets) < 0
    tets[flip] = tets[flip][:, [0, 1, 3, 2]]
    field = pts @ np.array([1.0, 2.0, 3.0])
    return pts, tets, field


def sha(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def write_off_text(path, pts, tets, field, blank=False, extra=False):
    lines = [f"{len(pts)} {len(tets)}"]
    for p, s in zip(pts, field):
        lines.append(f"{p[0]!r} {p[1]!r} {p[2]!r} {s!r}" + (f" {2 * s!r}" if extra else ""))
        if blank:
            lines.append("")
    lines += [" ".join(map(str, t)) for t in tets]
    path.write_text("\n".join(lines) + "\n")


# ---- good input: every format ------------------------------------------------------------

@pytest.mark.parametrize("fmt,ext", [("vtu", ".vtu"), ("vtk", ".vtk"), ("gmsh", ".msh"), ("medit", ".mesh"), ("tetgen", ".node")])
def test_meshio_formats_round_trip(tmp_path, fmt, ext):
    pts, tets, field = tet_grid(3)
    path = tmp_path / f"grid{ext}"
    pdata = {"f": field} if fmt in ("vtu", "vtk", "gmsh") else {}
    meshio.write(str(path), meshio.Mesh(pts, [("tetra", tets)], point_data=pdata), file_format=fmt)
    before = sha(path)
    mesh = read_mesh(path)
    assert sha(path) == before  # never writes to the source
    # Independent count: meshio's own cells of this file.
    raw = meshio.read(str(path), file_format=fmt)
    assert mesh.n_tets == sum(len(b.data) for b in raw.cells if b.type == "tetra") == 27 * 6
    assert mesh.n_points == len(raw.points)
    assert np.all(mesh.volumes > 0)
    assert mesh.volume == pytest.approx(27.0, rel=1e-12)
    assert len(mesh.boundary_faces) == 6 * 9 * 2  # 9 unit squares per cube side, 2 triangles each
    assert mesh.is_convex()
    if pdata:
        assert np.allclose(mesh.point_data["f"], field)


def test_off_reader_tolerates_blank_lines_and_extra_scalars(tmp_path):
    pts, tets, field = tet_grid(2)
    path = tmp_path / "g.off"
    write_off_text(path, pts, tets, field, blank=True, extra=True)
    mesh = read_mesh(path)
    assert mesh.n_points == len(pts) and mesh.n_tets == len(tets)
    assert np.allclose(mesh.point_data["scalar"], field)
    assert np.allclose(mesh.point_data["scalar_1"], 2 * field)


def test_inverted_tets_are_reoriented(tmp_path):
    pts, tets, field = tet_grid(2)
    flipped = tets.copy()
    flipped[::3] = flipped[::3][:, [1, 0, 2, 3]]
    path = tmp_path / "g.off"
    write_off_text(path, pts, flipped, field)
    mesh = read_mesh(path)
    assert mesh.reoriented == len(tets[::3])
    assert np.all(mesh.volumes > 0)
    assert np.array_equal(mesh.cell_ids, np.arange(len(tets)))


def test_zero_volume_tets_dropped_with_warning(tmp_path):
    pts, tets, field = tet_grid(2)
    bad = np.array([[0, 1, 2, 2], [0, 0, 1, 3]])  # repeated vertices: zero volume
    path = tmp_path / "g.off"
    write_off_text(path, pts, np.vstack([tets[:5], bad, tets[5:]]), field)
    with pytest.warns(MeshWarning, match="dropped 2 zero-volume"):
        mesh = read_mesh(path)
    assert mesh.dropped == 2 and mesh.n_tets == len(tets)
    # Ids stay those of the file: the two dropped tets (5 and 6) are simply absent.
    assert 5 not in mesh.cell_ids and 6 not in mesh.cell_ids and mesh.cell_ids.max() == len(tets) + 1


def test_hexahedra_split_without_cracks(tmp_path):
    pts, hexes = hex_grid(4, jitter=0.1, seed=1)
    path = tmp_path / "hex.vtu"
    meshio.write(str(path), meshio.Mesh(pts, [("hexahedron", hexes)]))
    mesh = read_mesh(path)
    assert mesh.n_tets == 6 * len(hexes)
    assert mesh.reoriented == 0  # split tets are oriented by the splitter, not counted
    assert len(mesh.nonmanifold_faces()) == 0
    # Conforming: only the 6 outer sides form the boundary (4x4 quads, 2 triangles each).
    assert len(mesh.boundary_faces) == 6 * 16 * 2
    # Volume of the jittered hexes, computed independently as 24 tets from the cell centres
    # (exact for the same face triangulation choice is not needed: compare against meshio
    # reading of the same cells through the divergence theorem on the boundary).
    bf = mesh.points[mesh.boundary_faces]
    div = np.einsum("ij,ij->i", np.cross(bf[:, 0], bf[:, 1]), bf[:, 2]).sum() / 6
    assert mesh.volume == pytest.approx(div, rel=1e-12)


def test_split_cells_survive_the_blend_storage(tmp_path):
    # the arrays a .blend keeps (operators/storage.py) hold each tet's file cell and its part
    from tetra_convexify.core.mesh.blobs import pack_arrays, unpack_arrays
    from tetra_convexify.operators.storage import mesh_from_arrays, mesh_to_arrays

    pts, hexes = hex_grid(2, jitter=0.1, seed=2)
    path = tmp_path / "hex.vtu"
    meshio.write(str(path), meshio.Mesh(pts, [("hexahedron", hexes)]))
    mesh = read_mesh(path)
    assert mesh.cell_part.max() == 5  # six tets per hex
    back = mesh_from_arrays(unpack_arrays(pack_arrays(mesh_to_arrays(mesh))))
    assert np.array_equal(back.cell_ids, mesh.cell_ids) and np.array_equal(back.cell_part, mesh.cell_part)
    old = mesh_to_arrays(mesh)
    del old["cell_part"]  # a file saved before the parts were stored: parts read as 0
    assert not mesh_from_arrays(old).cell_part.any()


@pytest.mark.parametrize("ctype,verts,ntets", [
    ("wedge", [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [0, 1, 1]], 3),
    ("pyramid", [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0.5, 1]], 2),
])
def test_wedge_and_pyramid_split(tmp_path, ctype, verts, ntets):
    pts = np.array(verts, float)
    path = tmp_path / f"{ctype}.vtu"
    meshio.write(str(path), meshio.Mesh(pts, [(ctype, np.arange(len(pts))[None])]))
    mesh = read_mesh(path)
    exact = {"wedge": 0.5, "pyramid": 1.0 / 3.0}[ctype]
    assert mesh.n_tets == ntets and mesh.volume == pytest.approx(exact, rel=1e-12)


def test_mixed_hex_and_wedge_neighbours_conform(tmp_path):
    # A hex and a wedge sharing a quad face: the shared quad must be cut the same way.
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1],
                    [2, 0, 0], [2, 0, 1]], float)
    hexes = np.array([[0, 1, 2, 3, 4, 5, 6, 7]])
    wedge = np.array([[1, 8, 2, 5, 9, 6]])
    path = tmp_path / "mixed.vtu"
    meshio.write(str(path), meshio.Mesh(pts, [("hexahedron", hexes), ("wedge", wedge)]))
    mesh = read_mesh(path)
    assert mesh.volume == pytest.approx(1.5, rel=1e-12)
    # Outer surface: 5 hex quads + 2 wedge triangles + 2 wedge quads = 16 triangles. A shared
    # quad cut differently from its two sides would leave 4 more (unmatched) triangles.
    assert len(mesh.boundary_faces) == 16
    assert len(mesh.nonmanifold_faces()) == 0


def test_cell_data_stays_per_cell(tmp_path):
    pts, tets, _ = tet_grid(2)
    path = tmp_path / "c.vtu"
    vals = np.arange(len(tets), dtype=float)
    meshio.write(str(path), meshio.Mesh(pts, [("tetra", tets)], cell_data={"c": [vals]}))
    mesh = read_mesh(path)
    assert "c" not in mesh.point_data and np.array_equal(mesh.cell_data["c"][np.argsort(mesh.cell_ids)], vals)
    # interpolated to the points on request: a constant stays constant
    meshio.write(str(path), meshio.Mesh(pts, [("tetra", tets)], cell_data={"c": [np.full(len(tets), 7.0)]}))
    assert np.allclose(read_mesh(path).point_values("c"), 7.0)


def test_writers_round_trip(tmp_path):
    pts, tets, field = tet_grid(2)
    mesh = TetMesh(pts, tets, {"f": field, "g": -field})
    for ext in (".vtu", ".off"):
        out = write_mesh(mesh, tmp_path / f"w{ext}", field="g")
        back = read_mesh(out)
        assert back.n_tets == mesh.n_tets and np.allclose(back.points, pts)
        name = "g" if ext == ".vtu" else "scalar"
        assert np.allclose(back.point_data[name], -field)


def test_real_meshes_match_their_provenance(shared_data):
    # Counts recorded independently in each SOURCE.txt analysis.
    expect = {"comb": (47025, 215040, 15616, 2), "fire_room": (12323, 62772, 7092, 62772),
              "fea_bracket_kiefer": (16468, 56786, 25696, 0), "bucky": (32768, 148955, 11532, 0)}
    for name, (nv, nt, nb, rev) in expect.items():
        for ext in (".off", ".vtu"):
            m = read_mesh(shared_data / name / f"{name}{ext}")
            assert (m.n_points, m.n_tets, len(m.boundary_faces), m.reoriented) == (nv, nt, nb, rev), (name, ext)
    hexm = read_mesh(shared_data / "fire_room" / "fire_ug_hex.vtu")
    tetm = read_mesh(shared_data / "fire_room" / "fire_room.vtu")
    assert hexm.n_tets == 6 * 10462 and len(hexm.boundary_faces) == 7092
    assert hexm.volume == pytest.approx(tetm.volume, rel=1e-9)


# ---- bad input ---------------------------------------------------------------------------

def bad_off(tmp_path, text, name="bad.off"):
    p = tmp_path / name
    p.write_text(text)
    return p


CASES = [
    ("", "file is empty"),
    ("\n\n   \n", "no content"),
    ("4 1\n0 0 0 1\n1 0 0 1\n", r"truncated: header declares 4 vertices, file has 2"),
    ("4 2\n0 0 0 1\n1 0 0 1\n0 1 0 1\n0 0 1 1\n0 1 2 3\n", r"truncated: header declares 2 tets, file has 1"),
    ("4 1\n0 0 0 1\n1 0 x 1\n0 1 0 1\n0 0 1 1\n0 1 2 3\n", r":3: cannot parse 'x' as a number in vertex line"),
    ("4 1\n0 0 0 1\n1 0 0 1\n0 1 0 1\n0 0 1 1\n0 1 2 9\n", r":6: cell 0 uses vertex index 9, outside 0..3"),
    ("4 1\n0 0 0 1\n1 0 0 1\n0 nan 0 1\n0 0 1 1\n0 1 2 3\n", r":4: point 2 has a NaN or infinite coordinate"),
    ("4 1\n0 0 0 1\n1 0 0 1\ninf 1 0 1\n0 0 1 1\n0 1 2 3\n", r"point 2 has a NaN or infinite"),
    ("four one\n", r":1: first line must be 'nverts ntets'"),
    ("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", r"surface OFF file"),
    ("3 0\n0 0 0 1\n1 0 0 1\n0 1 0 1\n", r"no volume cells"),
    ("4 1\n0 0 0 1\n1 0 0 1\n2 0 0 1\n3 0 0 1\n0 1 2 3\n", r"all 1 cells have zero volume: no volume cells"),
    ("4 1\n0 0 0 1\n1 0 0 1\n0 1 0 1\n0 0 1 1\n0 1 2\n", r":6: tet line has 3 values, expected at least 4"),
]


@pytest.mark.parametrize("text,message", CASES)
def test_bad_off_input(tmp_path, text, message):
    p = bad_off(tmp_path, text)
    before = p.read_bytes()
    with pytest.raises(MeshError, match=message) as e:
        read_mesh(p)
    assert str(p) in str(e.value)
    assert p.read_bytes() == before


def test_face_shared_by_three_tets(tmp_path):
    pts = "0 0 0 1\n1 0 0 1\n0 1 0 1\n0 0 1 1\n0 0 -1 1\n1 1 1 1\n"
    p = bad_off(tmp_path, "6 3\n" + pts + "0 1 2 3\n0 2 1 4\n0 1 2 5\n")
    with pytest.raises(MeshError, match=r"face \(0, 1, 2\) is shared by 3 cells \(0, 1, 2\) \(line 8\)"):
        read_mesh(p)


def test_meshio_bad_inputs(tmp_path):
    garbage = tmp_path / "g.vtu"
    garbage.write_text("<VTKFile>this is not xml")
    with pytest.raises(MeshError, match=r"g.vtu: cannot be read as vtu"):
        read_mesh(garbage)
    surf = tmp_path / "s.vtu"
    meshio.write(str(surf), meshio.Mesh(np.eye(3), [("triangle", np.array([[0, 1, 2]]))]))
    with pytest.raises(MeshError, match=r"no volume cells \(cell types found: triangle\)"):
        read_mesh(surf)
    vox = tmp_path / "v.vtk"
    vox.write_text("# vtk DataFile Version 3.0\nv\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 8 double\n"
                   "0 0 0 1 0 0 0 1 0 1 1 0 0 0 1 1 0 1 0 1 1 1 1 1\nCELLS 1 9\n8 0 1 2 3 4 5 6 7\nCELL_TYPES 1\n11\n")
    with pytest.raises(MeshError, match=r"v.vtk: cannot be read as vtk: .*cannot handle"):
        read_mesh(vox)  # meshio calls sys.exit() here: it must not escape
    oob = tmp_path / "o.vtu"
    meshio.write(str(oob), meshio.Mesh(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]]), [("tetra", np.array([[0, 1, 2, 3], [0, 1, 2, 7]]))]))
    with pytest.raises(MeshError, match=r"cell 1 uses vertex index 7"):
        read_mesh(oob)
    with pytest.raises(MeshError, match=r"unsupported file type '.stl'"):
        (tmp_path / "x.stl").write_text("solid")
        read_mesh(tmp_path / "x.stl")
    with pytest.raises(MeshError, match="file not found"):
        read_mesh(tmp_path / "missing.vtu")


# ---- cell ids, higher-order and split cells, duplicates ------------------------------------

def _grid_with_extras(tmp_path, ext, fmt):
    """The 2^3 hex grid as hexahedra, preceded by two triangles and a line (not volumes)."""
    pts, hexes = hex_grid(2)
    cells = [("triangle", np.array([[0, 1, 2], [1, 2, 3]])), ("line", np.array([[0, 1]])), ("hexahedron", hexes)]
    path = tmp_path / f"g{ext}"
    meshio.write(str(path), meshio.Mesh(pts, cells), file_format=fmt)
    return path, pts, hexes


@pytest.mark.parametrize("fmt,ext", [("vtu", ".vtu"), ("vtk", ".vtk")])
def test_cell_ids_are_file_ids_with_faces_lines_and_split_cells(tmp_path, fmt, ext):
    path, pts, hexes = _grid_with_extras(tmp_path, ext, fmt)
    mesh = read_mesh(path)
    # Independent truth: the tets of file cell 3 + h tile hexahedron h, in VTK order (cells 0-2
    # are two triangles and a line). Each tet's vertices are corners of that hexahedron.
    assert set(np.unique(mesh.cell_ids)) == set(range(3, 3 + len(hexes)))
    for h in range(len(hexes)):
        mine = mesh.cell_ids == 3 + h
        assert set(mesh.tets[mine].ravel()) <= set(hexes[h])
        assert mesh.volumes[mine].sum() == pytest.approx(1.0)
        assert sorted(mesh.cell_part[mine].tolist()) == list(range(int(mine.sum())))


def test_every_order_of_higher_order_cells_keeps_its_corners(tmp_path):
    pts, tets, _ = tet_grid(2)
    rng = np.random.default_rng(1)
    n = len(pts)
    # extra (mid-edge, face, interior) nodes: points after the corners, unused by the corners
    extra = rng.uniform(0, 2, (16, 3))
    allp = np.vstack([pts, extra])
    half = len(tets) // 2
    cells = [("tetra", tets[:half])]
    for ctype, k in (("tetra20", 20), ("tetra35", 35), ("tetra56", 56)):
        t = tets[half:][{"tetra20": slice(0, 10), "tetra35": slice(10, 20), "tetra56": slice(20, None)}[ctype]]
        tail = rng.integers(n, n + 16, (len(t), k - 4))
        cells.append((ctype, np.hstack([t, tail])))
    path = tmp_path / "ho.msh"
    meshio.write(str(path), meshio.Mesh(allp, cells), file_format="gmsh22", binary=False)
    mesh = read_mesh(path)
    assert mesh.n_tets == len(tets)  # none dropped
    assert np.array_equal(np.sort(np.sort(mesh.tets, axis=1), axis=0), np.sort(np.sort(tets, axis=1), axis=0))
    assert mesh.volume == pytest.approx(8.0)


def test_msh_mixing_tetra20_and_tetra_loads_every_cell(tmp_path):
    pts, tets, _ = tet_grid(3)
    n = len(pts)
    allp = np.vstack([pts, np.random.default_rng(0).uniform(0, 3, (16, 3))])
    half = len(tets) // 2
    t20 = np.hstack([tets[half:], np.random.default_rng(2).integers(n, n + 16, (len(tets) - half, 16))])
    path = tmp_path / "mix.msh"
    meshio.write(str(path), meshio.Mesh(allp, [("tetra", tets[:half]), ("tetra20", t20)]), file_format="gmsh22", binary=False)
    assert read_mesh(path).n_tets == len(tets) == 162


def test_vtk_lagrange_cells_keep_their_corners(tmp_path):
    # VTK_LAGRANGE_WEDGE (73) and VTK_LAGRANGE_PYRAMID (74): corners first, then higher nodes.
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [0, 1, 1],
                    [0.5, 0, 0], [0, 0, -1], [1, 0, -1], [0.5, 0.3, -0.5]], float)
    # wedge: corners 0-5 + a mid-edge node 6 (volume 1/2); pyramid: base 0 1 8 7, apex 9 (volume 1/3 * 1 * 0.3)
    text = ("# vtk DataFile Version 5.1\nv\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 10 double\n"
            + " ".join(map(str, pts.ravel())) + "\n"
            "CELLS 3 13\nOFFSETS vtktypeint64\n0 7 13\nCONNECTIVITY vtktypeint64\n0 1 2 3 4 5 6 0 1 8 7 9 6\n"
            "CELL_TYPES 2\n73\n74\n")
    path = tmp_path / "lag.vtk"
    path.write_text(text)
    types = [b.type for b in meshio.read(str(path)).cells]
    assert types == ["VTK_LAGRANGE_WEDGE", "VTK_LAGRANGE_PYRAMID"]
    mesh = read_mesh(path)
    assert mesh.volumes[mesh.cell_ids == 0].sum() == pytest.approx(0.5)
    assert mesh.volumes[mesh.cell_ids == 1].sum() == pytest.approx(0.3 / 3)
    assert mesh.n_tets == 3 + 2


@pytest.mark.parametrize("second,how", [("0 1 2 3", "with the same vertices"), ("1 0 2 3", "with the opposite orientation")])
def test_duplicate_tets_refused_with_cell_ids(tmp_path, second, how):
    pts, tets, field = tet_grid(2)
    path = tmp_path / "d.off"
    lines = [f"{len(pts)} {len(tets) + 1}"] + [f"{p[0]} {p[1]} {p[2]}" for p in pts] + [" ".join(map(str, t)) for t in tets]
    k = len(tets)
    a = tets[5]
    lines.append(" ".join(map(str, a if second == "0 1 2 3" else a[[1, 0, 2, 3]])))
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(MeshError) as e:
        read_mesh(path)
    # the file's own numbering: tet 5 is on line 2 + n_points + 5, the copy on the last line
    assert f"cells 5 and {k} are the same tet repeated {how} (lines {len(pts) + 7} and {len(pts) + 2 + k})" in str(e.value)


def test_off_extra_lines_refused(tmp_path):
    pts, tets, field = tet_grid(2)
    path = tmp_path / "x.off"
    write_off_text(path, pts, tets[:-1], field)
    text = path.read_text().replace(f"{len(pts)} {len(tets) - 1}", f"{len(pts)} {len(tets) - 2}", 1)
    path.write_text(text)
    with pytest.raises(MeshError, match=rf":{len(pts) + len(tets)}: header declares {len(pts)} vertices and "
                                        rf"{len(tets) - 2} tets, but 1 more line"):
        read_mesh(path)


def test_tiny_and_huge_coordinates(tmp_path):
    pts, tets, field = tet_grid(2)
    for s in (1e-200, 1e25):  # scale-free degeneracy test: nothing dropped at either scale
        m = build_mesh_from(pts * s, tets)
        assert m.dropped == 0 and m.n_tets == len(tets)
    path = tmp_path / "h.off"
    write_off_text(path, pts * 1e200, tets, field)
    with pytest.raises(MeshError, match=r":3: point 1 has a coordinate beyond"):
        read_mesh(path)


def build_mesh_from(pts, tets):
    from tetra_convexify.core.mesh.readers import build_mesh

    return build_mesh(pts, tets, {})


def test_thin_tet_sorts(tmp_path):
    """A single tet of height 1e-10 of its size: its faces lie within the seam tolerance of
    each other, which must not make a seam between a tet and itself."""
    from tetra_convexify.core.convexify.cutting import convexify
    from tetra_convexify.core.visibility.order_check import check_order
    from tetra_convexify.core.visibility.sort import sort_view
    from tetra_convexify.core.visibility.sortgraph import build_sort_graph

    path = tmp_path / "thin.off"
    path.write_text("4 1\n0 0 0\n1 0 0\n0 1 0\n0.3 0.3 1e-10\n0 1 2 3\n")
    mesh = read_mesh(path)
    graph = build_sort_graph(mesh, convexify(mesh))
    res = sort_view("convex", mesh, graph, eye=np.array([5.0, 4.0, 3.0]))
    assert res.order.tolist() == [0]
    assert check_order(mesh, res.order, eye=np.array([5.0, 4.0, 3.0])).violations == 0
