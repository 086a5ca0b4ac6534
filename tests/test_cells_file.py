"""cli convexify --save CELLS.npz, then --cells on sort and render: the saved cells give
the same order as convexifying again with the same settings; cells of another mesh, a
file of another kind, a missing file and a damaged one are clear errors (exit 2)."""
import json
import subprocess
import sys

import numpy as np
import pytest

from tetra_convexify.core.mesh.writers import write_mesh
from tetra_convexify.sample_scenes.generators import make_sample

from conftest import ROOT


def cli(*args):
    return subprocess.run([sys.executable, "-m", "tetra_convexify.cli", *map(str, args)],
                          capture_output=True, text=True, cwd=ROOT, timeout=600)


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    d = tmp_path_factory.mktemp("cells")
    mesh = d / "block.off"
    write_mesh(make_sample("tunnel_block", 1), mesh)
    other = d / "other.off"
    write_mesh(make_sample("pinwheel_bars", 1), other)
    r = cli("convexify", mesh, "--candidates", "3", "--seed", "4", "--save", d / "cells.npz")
    assert r.returncode == 0, r.stderr
    return d, mesh, other, json.loads(r.stdout)


def test_saved_cells_give_the_same_order_as_convexifying_again(saved):
    d, mesh, _, stats = saved
    view = ["--eye", "9", "-7", "5"]
    a = cli("sort", mesh, *view, "--cells", d / "cells.npz", "--out", d / "a.npy")
    b = cli("sort", mesh, *view, "--candidates", "3", "--seed", "4", "--out", d / "b.npy")
    assert a.returncode == 0 and b.returncode == 0, a.stderr + b.stderr
    ja, jb = json.loads(a.stdout), json.loads(b.stdout)
    assert ja["imaginary_cells"] == jb["imaginary_cells"] == stats["imaginary_cells"] > 0
    assert np.array_equal(np.load(d / "a.npy"), np.load(d / "b.npy"))
    r = cli("render", mesh, "--direction", "0", "0", "1", "--method", "convex", "--cells", d / "cells.npz",
            "--size", "24", "24", "--out", d / "x.png")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["coverage"] > 0


def test_wrong_cells_files_are_clear_errors(saved):
    d, mesh, other, _ = saved
    (d / "junk.npz").write_bytes(b"not a zip")
    np.savez(d / "foreign.npz", x=np.arange(3))
    cases = [(other, d / "cells.npz", "another mesh"), (mesh, d / "junk.npz", "not a readable"),
             (mesh, d / "foreign.npz", "not a cells file"), (mesh, d / "missing.npz", "no such cells file")]
    for m, cells, msg in cases:
        for cmd in (["sort", m, "--direction", "0", "0", "1"], ["render", m, "--eye", "9", "9", "9",
                                                                "--method", "convex", "--out", d / "y.png"]):
            r = cli(*cmd, "--cells", cells)
            assert r.returncode == 2 and r.stderr.startswith("error: ") and msg in r.stderr, (cmd, r.stderr)
            assert "Traceback" not in r.stderr
