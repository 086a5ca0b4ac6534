"""tools/batch.py with a series in the input folder: one image per step, from one view."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tetra_convexify.core.image_io import read_image
from tetra_convexify.sample_scenes.gen_series import write_series

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.blender


def test_batch_renders_every_step_of_a_series(tmp_path):
    w = write_series(tmp_path / "data", 3, cells=(4, 3, 3))
    src = tmp_path / "in"
    src.mkdir()
    (src / "flow.pvd").write_text(w["pvd"].read_text().replace('file="', f'file="{w["pvd"].parent}/'))
    out = tmp_path / "out"
    res = subprocess.run([sys.executable, "-m", "tetra_convexify.cli", "batch", "--input", str(src), "--output", str(out),
                          "--size", "32", "32", "--candidates", "2"], capture_output=True, text=True, cwd=ROOT, timeout=900)
    assert res.returncode == 0, res.stderr[-3000:]
    (m,) = json.loads((out / "report.json").read_text())["meshes"]
    assert m["steps"] == 3 and [f["shown"] for f in m["frames"]] == [0, 1, 2]
    imgs = [read_image(f["files"][0]) for f in m["frames"]]
    assert all(i[..., 3].max() > 0.05 for i in imgs)
    assert np.abs(imgs[0] - imgs[1]).max() > 0.01 and np.abs(imgs[1] - imgs[2]).max() > 0.01
