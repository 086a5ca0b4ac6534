"""./run cli info / render on a series: steps, times and fields listed (checked against meshio
reading each file), every step rendered exactly as the CLI renders that step's file alone."""
import json
import subprocess
import sys
from pathlib import Path

import meshio
import numpy as np
import pytest

from tetra_convexify.sample_scenes.gen_series import write_series

ROOT = Path(__file__).resolve().parents[1]


def cli(*args, check=True):
    res = subprocess.run([sys.executable, "-m", "tetra_convexify.cli", *map(str, args)], capture_output=True,
                         text=True, cwd=ROOT, timeout=600)
    if check:
        assert res.returncode == 0, res.stderr
        return json.loads(res.stdout)
    return res


def test_info_lists_steps_times_fields(tmp_path):
    w = write_series(tmp_path, 3, moving_from=2, times=[0.0, 0.25, 1.5])
    out = cli("info", w["pvd"])
    assert [s["time"] for s in out["steps"]] == [0.0, 0.25, 1.5]
    assert [Path(s["file"]).name for s in out["steps"]] == [f.name for f in w["files"]]
    assert out["meshes"] == 2  # the last step moved its points
    p = [np.asarray(meshio.read(str(f)).cell_data["pressure"][0]) for f in w["files"]]
    assert out["fields"]["pressure"]["kind"] == "cell"
    assert out["fields"]["pressure"]["range"] == pytest.approx([min(a.min() for a in p), max(a.max() for a in p)])
    assert out["fields"]["velocity_magnitude"]["kind"] == "point"
    # a numbered file is a series with --sequence, one mesh without
    assert len(cli("info", w["files"][0], "--sequence")["steps"]) == 3
    assert "steps" not in cli("info", w["files"][0])


def test_render_frames_match_single_file_renders(tmp_path):
    w = write_series(tmp_path / "s", 3)
    view = ["--eye", 2.0, -1.6, 1.3, "--size", 40, 32, "--field", "pressure"]
    out = cli("render", w["pvd"], "--frames", 1, 2, "--range", "step", "--out", tmp_path / "f" / "frame_####.png", *view)
    assert [f["step"] for f in out["frames"]] == [1, 2]
    from tetra_convexify.core.image_io import read_image

    for f in out["frames"]:
        assert Path(f["out"]).name == f"frame_{f['step']:04d}.png"
        single = tmp_path / f"single_{f['step']}.png"
        cli("render", w["files"][f["step"]], "--out", single, *view)
        a, b = read_image(f["out"]), read_image(single)
        assert a[..., 3].max() > 0.2 and np.array_equal(a, b)
    a, b = (read_image(f["out"]) for f in out["frames"])
    assert np.abs(a - b).max() > 0.05  # two different steps


def test_render_series_shares_one_order_per_mesh(tmp_path):
    w = write_series(tmp_path / "s", 3, cells=(3, 3, 2), moving_from=2)
    out = cli("render", w["pvd"], "--eye", 2.0, -1.6, 1.3, "--size", 16, 16, "--method", "nc",
              "--out", tmp_path / "f" / "x.png")
    assert out["meshes_sorted"] == 2
    assert [f["sort_ms"] is not None for f in out["frames"]] == [True, False, True]
    assert sorted(p.name for p in (tmp_path / "f").iterdir()) == ["x_0000.png", "x_0001.png", "x_0002.png"]


def test_series_errors(tmp_path):
    w = write_series(tmp_path, 2)
    res = cli("render", w["pvd"], "--frames", 0, 5, "--eye", 2, 2, 2, "--out", tmp_path / "a.png", check=False)
    assert res.returncode == 2 and "steps 0..1" in res.stderr
    import shutil

    shutil.copy(write_series(tmp_path / "small", 1, cells=(2, 2, 2))["files"][0], w["files"][1])
    res = cli("info", w["pvd"], check=False)
    assert res.returncode == 2 and "flow_0001.vtu: step 1" in res.stderr and "has 27 points" in res.stderr
    w["files"][1].unlink()
    res = cli("info", w["pvd"], check=False)
    assert res.returncode == 2 and "flow_0001.vtu: step 1" in res.stderr and "file not found" in res.stderr
