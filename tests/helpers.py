"""Helpers shared by the test modules (plain functions; fixtures live in conftest.py).

Hand-made meshes with convexifications known by construction, random views, and the
oriented-edge invariant of a sort. Test modules import from here, never from each other.
"""
import json
import pickle
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from tetra_convexify.core.mesh.tetmesh import TetMesh
from tetra_convexify.core.optics.transfer import TransferFunction
from tetra_convexify.core.visibility.mpvo import oriented_edges
from tetra_convexify.sample_scenes.gen_blocks import make_voxel_mesh, voxel_mesh_and_boxes
from tetra_convexify.sample_scenes.generators import make_oring_seam


# ---- hand-made test meshes with known convexifications ---------------------------
def notched_block():
    """5x4x4 voxels with a slot and a tunnel cut out: concave, genus 1."""
    keep = np.ones((5, 4, 4), dtype=bool)
    keep[1:4, 1:3, 2:] = False   # slot open at the top
    keep[2, :, 0:1] = False       # tunnel along y at the bottom
    return voxel_mesh_and_boxes(keep)


def oring_with_hole_cell(size=2):
    """The O-grid sample and its convexification by hand: the inner hole is one convex
    prism (an inscribed polygon, the hull is the outer one)."""
    mesh = make_oring_seam(size)
    r = np.hypot(*mesh.points[mesh.boundary_faces][:, :, :2].transpose(2, 0, 1))
    tri = np.flatnonzero(np.all(np.abs(r - 1.0) < 1e-9, axis=1))
    conv = SimpleNamespace(n_cells=1, contact_tri=tri, contact_cell=np.zeros(len(tri), int),
                           cut_pairs=np.zeros((0, 2), int), cut_planes=np.zeros((0, 4)))
    return mesh, conv


def random_views(mesh, rng, n, inside=()):
    lo, hi = mesh.bounds
    c, R = (lo + hi) / 2, np.linalg.norm(hi - lo)
    views = []
    for _ in range(n):
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        views.append({"eye": c + d * R * rng.uniform(0.8, 3.0)})
        views.append({"direction": rng.normal(size=3)})
    views += [{"eye": np.asarray(p, float)} for p in inside]
    return views


def assert_respects_edges(graph, res, view, exempt_groups=True):
    """Invariant: every oriented interface between tets not in one group goes from an
    earlier to a later position (imaginary cells checked via their tet neighbours by
    the ray checker instead)."""
    m = graph.n_tets
    behind, front = oriented_edges(graph, **view)
    tt = (behind < m) & (front < m)
    pos = np.empty(m, int)
    pos[res.order] = np.arange(m)
    gid = np.full(m, -1)
    for i, g in enumerate(res.groups):
        gid[g] = i
    b, f = behind[tt], front[tt]
    same = (gid[b] >= 0) & (gid[b] == gid[f])
    assert np.all(pos[b][~same] < pos[f][~same])


# ---- the GPU tests' shared setup (tests/gpu_scripts/render_jobs.py runs in Blender) ----------
ROOT = Path(__file__).resolve().parents[1]
GPU_SCRIPT = ROOT / "tests" / "gpu_scripts" / "render_jobs.py"
GPU_MEAN_BOUND = 1.0 / 255  # GPU against the CPU reference: mean and 99th-percentile bounds
GPU_P99_BOUND = 4.0 / 255
GPU_TF = TransferFunction([[0.0, 0.1, 0.3, 1.0, 0.2], [0.45, 0.2, 1.0, 0.4, 1.5], [0.6, 1.0, 0.9, 0.1, 0.4],
                           [1.0, 1.0, 0.2, 0.1, 2.5]], range=(0.0, 1.0))


def run_gpu_jobs(jobs: list, directory: Path) -> dict:
    """Images of ``jobs`` drawn by the GPU renderer in Blender (gpu_scripts/render_jobs.py),
    {job name: (H, W, 4) array}; skips the test where no GPU context can be made."""
    import pytest

    with open(directory / "jobs.pkl", "wb") as f:
        pickle.dump(jobs, f)
    proc = subprocess.run([sys.executable, str(GPU_SCRIPT), str(directory / "jobs.pkl"), str(directory / "out.npz")],
                          capture_output=True, text=True, timeout=600, cwd=ROOT)
    if proc.returncode == 3 or "GPU_UNAVAILABLE" in proc.stdout:
        line = [ln for ln in proc.stdout.splitlines() if "GPU_UNAVAILABLE" in ln]
        pytest.skip(line[0] if line else "no GPU context")
    if proc.returncode != 0:
        raise AssertionError(f"GPU subprocess failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    return dict(np.load(directory / "out.npz"))


def error_stats(a, b):
    """(mean, 99th percentile, max) of |a - b|."""
    e = np.abs(a - b).ravel()
    return float(e.mean()), float(np.percentile(e, 99)), float(e.max())


# ---- the command line and colour spaces ------------------------------------------------------
def cli(*args, check=True):
    res = subprocess.run([sys.executable, "-m", "tetra_convexify.cli", *map(str, args)],
                         capture_output=True, text=True, cwd=ROOT, timeout=600)
    if check:
        assert res.returncode == 0, res.stderr
        return json.loads(res.stdout)
    return res


def srgb_decode(v):
    """IEC 61966-2-1, written out independently of core.image_io."""
    v = np.asarray(v, float)
    return np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)


def srgb_encode(v):
    v = np.asarray(v, float)
    return np.where(v <= 0.0031308, 12.92 * v, 1.055 * v ** (1 / 2.4) - 0.055)


# ---- final renders: a small box volume and an opaque quad cutting it ------------------------
def block_mesh():
    """A 4 x 3 x 2 voxel box (convex: MPVO-NC is exact) with a smooth field f in [0, 1]."""
    m = make_voxel_mesh(np.ones((4, 3, 2), bool))  # a convex box: MPVO-NC is exact
    pts = 0.5 * m.points
    c = pts - pts.mean(0)
    f = 0.5 + 0.35 * np.sin(1.7 * c[:, 0] + 0.4) * np.cos(1.1 * c[:, 1]) + 0.25 * c[:, 2]
    return TetMesh(pts, m.tets, {"f": np.clip(f, 0, 1)})


def quad_distance(cam, quad):
    """(H, W) distance along each pixel ray to the quad centre +- u +- v (inf: missed)."""
    c, u, v = (np.array(quad[k], float) for k in ("centre", "u", "v"))
    n = np.cross(u, v)
    o, d = cam.rays()
    t = ((c - o) @ n) / (d @ n)
    hit = o + t[:, None] * d - c
    a, b = np.linalg.lstsq(np.column_stack([u, v]), hit.T, rcond=None)[0]  # hit = a u + b v
    inside = (t > 0) & (np.abs(a) <= 1) & (np.abs(b) <= 1)
    return np.where(inside, t, np.inf).reshape(cam.height, cam.width)
