"""The background batch job (tools/batch.py through ./run cli batch): a folder in, images,
exterior volumes and a JSON report out; a bad file is reported and skipped."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

from tetra_convexify.core.image_io import read_image
from tetra_convexify.core.mesh.writers import write_mesh
from tetra_convexify.sample_scenes.generators import make_sample

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.blender


def test_batch_folder(tmp_path):
    src = tmp_path / "in"
    src.mkdir()
    write_mesh(make_sample("tunnel_block", 2), src / "block.vtu")
    write_mesh(make_sample("cube_grid", 2), src / "cube.off")
    (src / "broken.off").write_text("4 1\n0 0 0 1\n")
    out = tmp_path / "out"
    res = subprocess.run([sys.executable, "-m", "tetra_convexify.cli", "batch", "--input", str(src), "--output", str(out),
                          "--frames", "2", "--size", "32", "24", "--candidates", "3", "--format", "both"],
                         capture_output=True, text=True, cwd=ROOT, timeout=900)
    report = json.loads((out / "report.json").read_text())
    assert res.returncode == 2, res.stderr  # one file failed: reported, the others done
    by_name = {Path(m["file"]).stem: m for m in report["meshes"]}
    assert "truncated" in by_name["broken"]["error"]
    block, cube = by_name["block"], by_name["cube"]
    assert block["tets"] == make_sample("tunnel_block", 2).n_tets and not block["convex"]
    assert cube["convex"] and cube["convexify"]["imaginary_cells"] == 0 and "exterior_file" not in cube
    assert block["convexify"]["imaginary_cells"] > 0 and Path(block["exterior_file"]).is_file()
    for m in (block, cube):
        assert len(m["frames"]) == 2
        for fr in m["frames"]:
            assert [Path(f).suffix for f in fr["files"]] == [".png", ".exr"]
            img = read_image(fr["files"][1])
            assert img.shape == (24, 32, 4) and img[..., 3].max() > 0.01  # the mesh is in view
    # turntable: the two frames look from different sides
    a, b = (read_image(f["files"][1]) for f in block["frames"])
    assert abs(a - b).max() > 0.01
