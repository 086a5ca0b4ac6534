"""Time series: discovery from .pvd, .series and numbered files, lazy steps, shared geometry,
clear errors, progress and cancel, packing. Truths: meshio reading each step file on its own."""
import json
import shutil

import meshio
import numpy as np
import pytest

from tetra_convexify.core.mesh.series import (Series, SeriesCancelled, SeriesError, discover, frame_to_step,
                                              pack_series, packed_series)
from tetra_convexify.sample_scenes.gen_series import write_series


@pytest.fixture()
def three(tmp_path):
    return write_series(tmp_path, 3)


def _meshio_field(path, name, kind="point"):
    m = meshio.read(str(path))
    return np.asarray(m.point_data[name] if kind == "point" else m.cell_data[name][0], float)


def test_pvd_lists_steps_by_timestep(tmp_path, three):
    # shuffle the DataSets: the series follows the timestep attribute, not the file's order
    text = three["pvd"].read_text().splitlines()
    rows = [l for l in text if "<DataSet" in l]
    head, tail = text[: text.index(rows[0])], text[text.index(rows[-1]) + 1:]
    three["pvd"].write_text("\n".join(head + rows[::-1] + tail))
    s = Series.open(three["pvd"])
    assert [st.path.name for st in s.steps] == [f.name for f in three["files"]]
    assert np.allclose(s.times, three["times"])


def test_series_json_and_numbered_files_agree_with_pvd(three):
    a, b = Series.open(three["pvd"]), Series.open(three["series"])
    c = Series.open(three["files"][1])  # any one file of the numbered set
    for s in (b, c):
        assert [st.path for st in s.steps] == [st.path for st in a.steps]
    assert np.allclose(b.times, three["times"])
    assert np.allclose(c.times, [0, 1, 2])  # numbered files: the number is the time
    # a single file without "Sequence" stays one step
    assert len(Series.open(three["files"][1], sequence=False)) == 1


@pytest.mark.parametrize("sep", ["_", "."])
def test_numbered_files_sort_naturally(tmp_path, sep):
    w = write_series(tmp_path, 1, sep=sep, ext=".vtk")
    src = w["files"][0]
    for k in (2, 10, 1):  # name_2 before name_10 (a string sort puts 10 first)
        shutil.copy(src, tmp_path / f"flow{sep}{k}.vtk")
    src.unlink()
    (tmp_path / "other_3.vtk").write_bytes(b"")  # another prefix: not part of the series
    steps = discover(tmp_path / f"flow{sep}2.vtk", allow_gaps=True)
    assert [s.path.name for s in steps] == [f"flow{sep}{k}.vtk" for k in (1, 2, 10)]
    assert [s.time for s in steps] == [1, 2, 10]


def test_missing_step_is_named(tmp_path):
    w = write_series(tmp_path, 4)
    w["files"][1].unlink()
    with pytest.raises(SeriesError, match=r"flow_0001\.vtu: step 1 .*file not found"):
        Series.open(w["pvd"])
    with pytest.raises(SeriesError, match=r"flow_0002\.vtu: step 1 is missing \(numbers go 0 -> 2"):
        Series.open(w["files"][0])
    assert len(Series.open(w["files"][0], allow_gaps=True)) == 3


def test_step_with_other_point_count_is_an_error(tmp_path, three):
    other = write_series(tmp_path / "small", 1, cells=(3, 3, 3))["files"][0]
    shutil.copy(other, three["files"][2])
    s = Series.open(three["pvd"])
    with pytest.raises(SeriesError, match=r"flow_0002\.vtu: step 2 .*has 64 points, the first step .* has 210"):
        s.scan()
    # a remeshed series is accepted when asked: each mesh its own geometry
    s = Series.open(three["pvd"], strict_points=False)
    s.scan()
    assert s.shared_groups() == [[0, 1], [2]]


def test_field_missing_in_one_step_is_named(three):
    m = meshio.read(str(three["files"][1]))
    del m.cell_data["pressure"]
    meshio.write(str(three["files"][1]), m)
    with pytest.raises(SeriesError, match=r"flow_0001\.vtu: step 1 .*field 'pressure' .*missing"):
        Series.open(three["pvd"]).scan()


def test_steps_share_geometry_by_hash_and_load_lazily(tmp_path):
    w = write_series(tmp_path, 5, moving_from=3)
    s = Series.open(w["pvd"], cache_steps=2)
    assert s.reads == 0  # opening reads no step
    s.scan()
    assert s.shared_groups() == [[0, 1, 2], [3, 4]]
    assert len(s._lru) <= 2  # never every step
    m0, m1 = s.step_mesh(0), s.step_mesh(1)
    # one geometry: the same arrays and the same cached topology serve both steps
    assert m0.points is m1.points and m0.tets is m1.tets
    assert s.geometry(0) is s.geometry(2) and s.geometry(3) is not s.geometry(0)
    assert m0.volumes is m1.volumes and m0.bounds is m1.bounds
    # but each step has its own fields, equal to the file's
    assert np.array_equal(m1.point_data["temperature"], _meshio_field(w["files"][1], "temperature"))
    assert np.array_equal(m1.cell_data["pressure"], _meshio_field(w["files"][1], "pressure", "cell"))
    assert not np.array_equal(m0.cell_data["pressure"], m1.cell_data["pressure"])


def test_series_range_is_over_all_steps(three):
    s = Series.open(three["pvd"])
    vals = [_meshio_field(f, "pressure", "cell") for f in three["files"]]
    assert s.field_range("pressure") == pytest.approx((min(v.min() for v in vals), max(v.max() for v in vals)))
    assert s.field_range("pressure", [1]) == pytest.approx((vals[1].min(), vals[1].max()))
    v = [np.linalg.norm(meshio.read(str(f)).point_data["velocity"], axis=1) for f in three["files"]]
    assert s.field_range("velocity_magnitude") == pytest.approx((min(a.min() for a in v), max(a.max() for a in v)))


def test_progress_and_cancel(three):
    seen = []
    Series.open(three["pvd"]).scan(progress=lambda d, n: seen.append((d, n)))
    assert seen == [(1, 3), (2, 3), (3, 3)]
    calls = []
    s = Series.open(three["pvd"])
    with pytest.raises(SeriesCancelled):
        s.scan(progress=lambda d, n: calls.append(d), cancel=lambda: len(calls) >= 1)
    assert calls == [1]


def test_bad_series_files(tmp_path):
    (tmp_path / "a.pvd").write_text("<VTKFile type='Collection'><Collection>")
    with pytest.raises(SeriesError, match=r"a\.pvd: not a valid \.pvd"):
        Series.open(tmp_path / "a.pvd")
    (tmp_path / "b.series").write_text(json.dumps({"files": []}))
    with pytest.raises(SeriesError, match=r"b\.series: .*non-empty \"files\""):
        Series.open(tmp_path / "b.series")
    with pytest.raises(SeriesError, match="no step number"):
        discover(tmp_path / "plain.vtu")


def test_packed_series_needs_no_source_files(tmp_path):
    w = write_series(tmp_path / "src", 4, moving_from=2)
    s = Series.open(w["pvd"])
    expect = [(s.step_mesh(i).points.copy(), s.step_mesh(i).cell_data["pressure"].copy()) for i in range(4)]
    blobs = pack_series(s)
    assert len(blobs["geometry"]) == 2  # each distinct mesh once
    shutil.rmtree(tmp_path / "src")
    p = packed_series(blobs["meta"], blobs["geometry"], blobs["steps"])
    assert np.allclose(p.times, w["times"])
    for i, (pts, pres) in enumerate(expect):
        m = p.step_mesh(i)
        assert np.array_equal(m.points, pts) and np.array_equal(m.cell_data["pressure"], pres)
    assert p.shared_groups() == [[0, 1], [2, 3]]


def test_interpolation_between_steps_of_one_mesh(tmp_path):
    w = write_series(tmp_path, 4, moving_from=3)
    s = Series.open(w["pvd"])
    f = [_meshio_field(w["files"][k], "temperature") for k in range(4)]
    m = s.interpolated(1.25)
    assert np.allclose(m.point_data["temperature"], 0.75 * f[1] + 0.25 * f[2])
    assert m.points is s.step_mesh(1).points
    # across a mesh change there is nothing to blend: the nearer step
    assert np.array_equal(s.interpolated(2.4).point_data["temperature"], f[2])
    assert np.array_equal(s.interpolated(2.6).point_data["temperature"], f[3])


def test_frame_to_step():
    # start 10, 2 frames per step, 3 steps
    got = [frame_to_step(f, 3, start=10, frame_step=2) for f in range(8, 18)]
    assert got == [0, 0, 0, 0, 1, 1, 2, 2, 2, 2]
    assert [frame_to_step(f, 3, start=1, mode="loop") for f in range(1, 8)] == [0, 1, 2, 0, 1, 2, 0]
    assert frame_to_step(0, 3, start=1, mode="blank") == -1 and frame_to_step(4, 3, start=1, mode="blank") == -1
    assert frame_to_step(3, 3, start=1, offset=1) == 2
    assert frame_to_step(2, 3, start=1, frame_step=2, interpolate=True) == pytest.approx(0.5)
