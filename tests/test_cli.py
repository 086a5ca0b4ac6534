"""./run cli: JSON on stdout for good input; one 'error: ...' line and exit 2 for bad input."""
import json
from pathlib import Path

import meshio
import numpy as np
import pytest

from tetra_convexify.core.mesh.writers import write_mesh
from tetra_convexify.sample_scenes.generators import SAMPLES, make_sample

from helpers import cli

ROOT = Path(__file__).resolve().parents[1]


def independent_counts(points, tets):
    """Points, tets and boundary faces counted without TetMesh: faces seen once."""
    faces = np.sort(tets[:, [[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]]].reshape(-1, 3), axis=1)
    _, counts = np.unique(faces, axis=0, return_counts=True)
    return len(points), len(tets), int(np.sum(counts == 1))


@pytest.mark.parametrize("name", sorted(SAMPLES))
def test_info_every_sample(tmp_path, name):
    mesh = make_sample(name)
    path = tmp_path / f"{name}.off"
    write_mesh(mesh, path)
    out = cli("info", path)
    assert (out["points"], out["tets"], out["boundary_faces"]) == independent_counts(mesh.points, mesh.tets)
    assert out["dropped"] == 0 and out["reoriented"] == 0
    # Of the samples only the full cube grid is convex (by construction).
    assert out["convex"] is (name == "cube_grid")
    # .off stores the fields in order as scalar, scalar_1, ...
    assert len(out["fields"]) == len(mesh.point_data)
    for (lo, hi), v in zip(out["fields"].values(), mesh.point_data.values()):
        assert lo == pytest.approx(v.min()) and hi == pytest.approx(v.max())


@pytest.mark.parametrize("fmt,ext", [("vtu", ".vtu"), ("vtk", ".vtk"), ("gmsh", ".msh"), ("medit", ".mesh"), ("tetgen", ".node")])
def test_info_every_format(tmp_path, fmt, ext):
    mesh = make_sample("gears", 2)
    path = tmp_path / f"g{ext}"
    meshio.write(str(path), meshio.Mesh(mesh.points, [("tetra", mesh.tets)]), file_format=fmt)
    raw = meshio.read(str(path), file_format=fmt)
    tets = np.concatenate([b.data for b in raw.cells if b.type == "tetra"])
    out = cli("info", path)
    assert (out["points"], out["tets"], out["boundary_faces"]) == independent_counts(raw.points, tets)
    assert out["convex"] is False  # two gears are never convex


def test_bad_input_exits_2_with_one_line(tmp_path):
    p = tmp_path / "bad.off"
    p.write_text("4 1\n0 0 0 1\n1 0 0 1\n")
    res = cli("info", p, check=False)
    assert res.returncode == 2
    assert res.stdout == ""
    assert res.stderr.strip().splitlines() == [f"error: {p}:3: truncated: header declares 4 vertices, file has 2"]
    res = cli("info", tmp_path / "nope.vtu", check=False)
    assert res.returncode == 2 and "file not found" in res.stderr and "Traceback" not in res.stderr


def test_render_rejects_bad_arguments(tmp_path):
    path = tmp_path / "s.off"
    write_mesh(make_sample("tunnel_block", 2), path)
    res = cli("render", path, "--eye", 5, 5, 5, "--out", tmp_path / "x.jpg", check=False)
    assert res.returncode == 2 and "must end in .png or .exr" in res.stderr
    res = cli("render", path, "--direction", 0, 0, 0, "--out", tmp_path / "x.png", check=False)
    assert res.returncode == 2 and "non-zero" in res.stderr
    res = cli("render", path, "--eye", 5, 5, 5, "--out", tmp_path / "x.png", "--tf", tmp_path / "missing.json", check=False)
    assert res.returncode == 2 and "--tf" in res.stderr


def test_convexify_sort_and_render_commands(tmp_path):
    from tetra_convexify.core.visibility.order_check import check_order
    from tetra_convexify.core.mesh.readers import read_mesh

    path = tmp_path / "block.off"
    write_mesh(make_sample("tunnel_block", 2), path)
    conv = cli("convexify", path, "--candidates", 3, "--export", tmp_path / "cells.glb")
    for key in ("tets", "boundary_faces", "imaginary_cells", "imaginary_faces_mean", "cuts", "exterior_volume",
                "container_volume", "seconds"):
        assert key in conv
    # the names earlier releases printed stay for one release, with the same values
    for old, new in (("aux_cells", "imaginary_cells"), ("aux_faces_mean", "imaginary_faces_mean"),
                     ("hull_volume", "container_volume")):
        assert conv[old] == conv[new]
    import trimesh

    assert len(trimesh.load(tmp_path / "cells.glb").geometry) == conv["imaginary_cells"] > 0
    mesh = read_mesh(path)
    eye = mesh.bounds[1] + (mesh.bounds[1] - mesh.bounds[0])
    for method in ("convex", "nc", "centroid"):
        out = cli("sort", path, "--eye", *eye, "--method", method, "--candidates", 3,
                  "--out", tmp_path / f"{method}.npy", "--repeat", 2)
        assert out["tets"] == mesh.n_tets and out["sort_ms"] > 0
        order = np.load(tmp_path / f"{method}.npy")
        # A permutation of the file's tet ids (no tet dropped here, so ids = indices).
        assert sorted(order.tolist()) == list(range(mesh.n_tets))
        if method == "convex":
            assert out["imaginary_cells"] == conv["imaginary_cells"]
            groups = [np.asarray(g) for g in out["cyclic_groups"]]
            assert check_order(mesh, order, eye=eye, groups=groups or None).violations == 0
    img = cli("render", path, "--eye", *eye, "--out", tmp_path / "r.png", "--size", 40, 30, "--method", "convex",
              "--candidates", 3)
    from tetra_convexify.core.image_io import read_image

    assert read_image(tmp_path / "r.png").shape == (30, 40, 4) and 0 < img["coverage"] < 1


def test_sort_ids_are_those_of_the_file(tmp_path):
    # A zero-volume tet at index 0 is dropped: the order must still name file ids 1..m.
    mesh = make_sample("cube_grid", 2)
    path = tmp_path / "g.off"
    bad = np.array([[0, 0, 1, 2]])
    tets = np.vstack([bad, mesh.tets])
    lines = [f"{len(mesh.points)} {len(tets)}"] + [f"{p[0]} {p[1]} {p[2]} 0" for p in mesh.points] + [" ".join(map(str, t)) for t in tets]
    path.write_text("\n".join(lines) + "\n")
    cli("sort", path, "--direction", 0.2, 0.3, -1, "--method", "nc", "--out", tmp_path / "o.npy")
    assert sorted(np.load(tmp_path / "o.npy").tolist()) == list(range(1, len(tets)))


def test_sort_order_ids_are_file_cell_ids_for_split_cells(tmp_path):
    """A .vtu of two triangles, a line and eight hexahedra: ORDER.npy names file cells 3..10,
    each once per tet, and the part file says which tet of its cell each entry is."""
    from tetra_convexify.core.mesh.cell_split import split_cells

    g = np.arange(3)
    x, y, z = np.meshgrid(g, g, g, indexing="ij")
    pts = np.stack([x, y, z], -1).reshape(-1, 3).astype(float)
    idx = np.arange(27).reshape(3, 3, 3)
    i, j, k = [a.ravel() for a in np.meshgrid(range(2), range(2), range(2), indexing="ij")]
    c = lambda a, b, d: idx[i + a, j + b, k + d]
    hexes = np.stack([c(0, 0, 0), c(1, 0, 0), c(1, 1, 0), c(0, 1, 0), c(0, 0, 1), c(1, 0, 1), c(1, 1, 1), c(0, 1, 1)], 1)
    path = tmp_path / "h.vtu"
    meshio.write(str(path), meshio.Mesh(pts, [("triangle", np.array([[0, 1, 3], [1, 3, 4]])), ("line", np.array([[0, 1]])),
                                              ("hexahedron", hexes)]), file_format="vtu")
    out = cli("sort", path, "--direction", 0.2, 0.3, -1, "--method", "nc", "--out", tmp_path / "o.npy")
    order = np.load(tmp_path / "o.npy")
    part = np.load(out["part_out"])
    tets, src = split_cells("hexahedron", hexes)  # independent: the split of each hexahedron
    per_hex = np.bincount(src)
    assert sorted(order.tolist()) == sorted((src + 3).tolist())
    assert out["split_cells"] == len(hexes) and "once per tet" in out["ids"]
    pairs = set(zip(order.tolist(), part.tolist()))
    assert pairs == {(h + 3, p) for h in range(len(hexes)) for p in range(per_hex[h])}


def test_sort_out_exact_path_missing_folder_and_exponent_numbers(tmp_path):
    path = tmp_path / "g.off"
    write_mesh(make_sample("cube_grid", 2), path)
    target = tmp_path / "new" / "deeper" / "x"  # no .npy suffix, folder missing
    out = cli("sort", path, "--eye", 10, "-1e3", 5, "--method", "centroid", "--out", target)
    assert out["out"] == str(target) and target.is_file() and not Path(str(target) + ".npy").exists()
    assert sorted(np.load(target).tolist()) == list(range(out["tets"]))
    assert out["split_cells"] == 0 and "part_out" not in out


def test_render_refuses_nonsense_density(tmp_path):
    path = tmp_path / "g.off"
    write_mesh(make_sample("cube_grid", 2), path)
    for ds in ("-1", "0", "nan", "inf", "1e300"):
        res = cli("render", path, "--eye", 5, 4, 3, "--out", tmp_path / "x.png", "--density-scale", ds, check=False)
        assert res.returncode == 2 and len(res.stderr.splitlines()) == 1 and "density" in res.stderr, (ds, res.stderr)
    assert not (tmp_path / "x.png").exists()


def test_render_with_tets_behind_the_eye_prints_no_warnings(tmp_path):
    path = tmp_path / "g.off"
    mesh = make_sample("cube_grid", 2)
    write_mesh(mesh, path)
    centre = mesh.bounds.mean(axis=0)
    eye = centre + [0.1, 0.05, 0.02]  # inside the mesh: some corners project from behind the eye
    res = cli("render", path, "--eye", *eye, "--target", *(centre + [1, 0.3, 0.2]), "--out", tmp_path / "x.png",
              "--size", 8, 8, check=False)
    assert res.returncode == 0 and res.stderr == "", res.stderr


def _strict_json(text):
    def refuse(name):
        raise ValueError(f"{name} is not JSON")
    return json.loads(text, parse_constant=refuse)


def test_info_json_is_strict_json_for_large_coordinates(tmp_path):
    mesh = make_sample("cube_grid", 2)
    path = tmp_path / "big.off"
    lines = [f"{mesh.n_points} {mesh.n_tets}"] + [f"{x * 1e29!r} {y * 1e29!r} {z * 1e29!r} 1" for x, y, z in mesh.points]
    lines += [" ".join(map(str, t)) for t in mesh.tets]
    path.write_text("\n".join(lines) + "\n")
    res = cli("info", path, check=False)
    assert res.returncode == 0 and res.stderr == "", res.stderr
    out = _strict_json(res.stdout)
    assert out["tets"] == mesh.n_tets and out["dropped"] == 0
    assert out["volume"] == pytest.approx(mesh.volume * 1e87, rel=1e-9)
