"""Per-frame cost of the GPU volume renderer: CPU (sort, index build, upload) and draw.

    .venv/bin/python bench/frame.py [--quick] [--size W H] [--frames N]

Meshes: convex cube grids (6 Kuhn tets per cube) of about 100k and 1M tets (--quick: 100k
only), and (--mesh tunnel or both) the concave tunnel-block sample at about 1M tets,
convexified by core.convexify, sorted exactly with its imaginary cells. Per frame:
  sort    core.baselines.sort_view("convex", mesh, build_sort_graph(mesh), eye) for a new
          eye (MPVO on the convex mesh; a centroid argsort if the sorting module is missing)
  index   drop imaginary cells, remap cyclic groups, order -> float32 texels (numpy)
  upload  the order texture (GPUTexture of one texel per tet)
  draw    the draw calls until the image is finished (a 1-pixel read-back forces the end)
Baselines measured in the same run, for the design choice:
  ibo     the classic alternative: rebuild a 12-index-per-tet GPUIndexBuf each frame
  st-cls  a lower bound for CPU Shirley-Tuchman: project all vertices and classify every
          tet's silhouette (no triangle emission) in numpy
Each figure is the median over --frames frames (eye moving on a circle). One line per size,
then the ratios (baseline / ours) for the CPU part.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np


def cube_grid(n: int):
    from tetra_convexify.core.mesh.tetmesh import TetMesh, signed_volumes

    g = np.stack(np.meshgrid(*(np.arange(n + 1),) * 3, indexing="ij"), -1).reshape(-1, 3).astype(float)
    cells = np.stack(np.meshgrid(*(np.arange(n),) * 3, indexing="ij"), -1).reshape(-1, 3)
    vid = lambda c: (c[:, 0] * (n + 1) + c[:, 1]) * (n + 1) + c[:, 2]
    e = np.eye(3, dtype=int)
    tets = []
    for a, b, _ in ((0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0)):
        tets.append(np.stack([vid(cells), vid(cells + e[a]), vid(cells + e[a] + e[b]), vid(cells + 1)], 1))
    tets = np.concatenate(tets)
    neg = signed_volumes(g, tets) < 0
    tets[neg] = tets[neg][:, [0, 2, 1, 3]]
    c = g / n - 0.5
    f = np.exp(-8 * (c ** 2).sum(1)) + 0.3 * c[:, 2]
    return TetMesh(g / n, tets, point_data={"f": f})


def tunnel_block(n_tets: int):
    """The concave tunnel-block sample with at least n_tets tets, rescaled into the unit
    cube like the grids (so the same camera frames it) and its convexification."""
    from tetra_convexify.core.convexify.cutting import convexify
    from tetra_convexify.core.mesh.tetmesh import TetMesh
    from tetra_convexify.sample_scenes.generators import make_sample, size_for

    m = make_sample("tunnel_block", size_for("tunnel_block", n_tets))
    lo, hi = m.bounds
    pts = (m.points - lo) / (hi - lo).max()
    mesh = TetMesh(pts, m.tets, point_data={"f": m.point_data["temperature"]})
    t = time.perf_counter()
    conv = convexify(mesh)
    print(f"{'':>9}       tunnel block {mesh.n_tets:,} tets convexified in {time.perf_counter() - t:.1f} s: "
          f"{conv.n_cells} imaginary cells")
    return mesh, conv


def make_sorter(mesh, conv=None):
    try:
        from tetra_convexify.core.visibility.sort import sort_view
        from tetra_convexify.core.visibility.sortgraph import build_sort_graph

        t = time.perf_counter()
        graph = build_sort_graph(mesh, conv)
        setup = time.perf_counter() - t
        return "mpvo-convex", (lambda eye: sort_view("convex", mesh, graph, eye=eye)), setup
    except ImportError as e:  # sorting module not available
        cen = mesh.centroids

        class R:
            pass

        def sort(eye):
            r = R()
            r.order = np.argsort(-((cen - eye) ** 2).sum(1))
            r.group_spans = np.zeros((0, 2), np.int64)
            return r

        return f"centroid (core.baselines unavailable: {type(e).__name__})", sort, 0.0


def st_classify(points, tets, mvp):
    """Lower bound of CPU Shirley-Tuchman work: clip-space projection of every vertex and the
    screen-space sign of every tet face (the classification input)."""
    ph = np.c_[points, np.ones(len(points))] @ mvp.T
    s = ph[:, :2] / ph[:, 3:4]
    p = s[tets]  # (m, 4, 2)
    from tetra_convexify.core.mesh.tetmesh import FACE_VERTS

    q = p[:, FACE_VERTS]  # (m, 4, 3, 2)
    a, b = q[:, :, 1] - q[:, :, 0], q[:, :, 2] - q[:, :, 0]
    front = (a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]) > 0
    return front.sum(1)  # 1, 2 or 3 front faces -> ST class


def view_and_projection(eye, target, width, height):
    """The renderer's matrices for a pinhole camera (core.camera's contract)."""
    from tetra_convexify.core.camera import Camera

    cam = Camera(eye=eye, target=target, fov_deg=30.0, width=width, height=height)
    return cam.view_matrix(), cam.projection_matrix(0.5, 5.0)


def bench_size(n_cubes, width, height, frames, tunnel=False):
    import gpu

    from tetra_convexify.core.optics.preintegrate import default_ref_length, preintegrate
    from tetra_convexify.core.optics.transfer import TransferFunction
    from tetra_convexify.gpu_draw import packing, textures
    from tetra_convexify.gpu_draw.renderer import VolumeRenderer

    mesh, conv = tunnel_block(6 * n_cubes ** 3) if tunnel else (cube_grid(n_cubes), None)
    lo, hi = mesh.field_range("f")
    tf = TransferFunction([[lo, 0.1, 0.2, 1.0, 0.5], [0.5 * (lo + hi), 1.0, 0.8, 0.2, 4.0], [hi, 1.0, 0.1, 0.1, 8.0]])
    t = time.perf_counter()
    table = preintegrate(tf, resolution=(128, 64), ref_length=default_ref_length(mesh.points, mesh.tets))
    t_table = time.perf_counter() - t
    r = VolumeRenderer()
    t = time.perf_counter()
    r.set_mesh(mesh, "f")
    r.set_tables(table)
    t_pack = time.perf_counter() - t
    sort_name, sort, t_graph = make_sorter(mesh, conv)
    if tunnel:
        sort_name += " tunnel+imaginary"
    target = np.array([0.5, 0.5, 0.5])
    off = gpu.types.GPUOffScreen(width, height, format="RGBA16F")
    rows = {k: [] for k in ("sort", "index", "upload", "draw", "ibo", "st")}
    t_first = None
    with off.bind():
        fb = gpu.state.active_framebuffer_get()
        gpu.state.viewport_set(0, 0, width, height)
        for k in range(frames + 1):
            ang = 0.3 + 0.25 * k
            eye = target + 2.2 * np.array([np.cos(ang), np.sin(ang), 0.6])
            view, proj = view_and_projection(eye, target, width, height)
            t0 = time.perf_counter()
            res = sort(eye)
            t1 = time.perf_counter()
            fb.clear(color=(0.0, 0.0, 0.0, 0.0))
            r.draw(view, proj, res.order, res.group_spans)
            fb.read_color(0, 0, 1, 1, 4, 0, "FLOAT")  # waits for the image
            t2 = time.perf_counter()
            lt = r.last_timings
            # baselines
            order, _ = r.prepare_order(res.order, res.group_spans)
            t3 = time.perf_counter()
            idx = (order.astype(np.int64)[:, None] * 4 + packing.TET_TRIANGLES[None]).astype(np.int32)
            ibo = gpu.types.GPUIndexBuf(type="TRIS", seq=idx.reshape(-1, 3))
            t4 = time.perf_counter()
            del ibo
            st_classify(mesh.points, mesh.tets, proj @ view)
            t5 = time.perf_counter()
            if k == 0:  # first frame uploads the static data and compiles the shader
                t_first = t2 - t1
                continue
            rows["sort"].append(t1 - t0)
            rows["index"].append(lt["index"])
            rows["upload"].append(lt["upload"])
            rows["draw"].append(t2 - t1 - lt["index"] - lt["upload"])  # submit + GPU until done
            rows["ibo"].append(t4 - t3 + lt["index"])  # same order filtering, then the IBO
            rows["st"].append(t5 - t4)
    off.free()
    med = {k: 1000 * statistics.median(v) for k, v in rows.items()}
    cpu = med["sort"] + med["index"] + med["upload"]
    ours = med["index"] + med["upload"]
    print(f"{mesh.n_tets:>9,d} tets  {width}x{height}  sort[{sort_name}] {med['sort']:7.1f} ms  "
          f"index {med['index']:6.1f} ms  upload {med['upload']:6.1f} ms  | CPU/frame {cpu:7.1f} ms  "
          f"| draw {med['draw']:8.1f} ms")
    print(f"{'':>9}       setup: pack {1000 * t_pack:.0f} ms, table {1000 * t_table:.0f} ms, sort graph "
          f"{1000 * t_graph:.0f} ms, first frame (static upload + shader) {1000 * t_first:.0f} ms")
    print(f"{'':>9}       baselines: rebuilt index buffer {med['ibo']:.1f} ms ({med['ibo'] / ours:.1f}x our "
          f"index+upload), ST classification alone {med['st']:.1f} ms ({med['st'] / ours:.1f}x)")
    return med


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="100k tets only, 3 frames")
    ap.add_argument("--size", nargs=2, type=int, default=(512, 512))
    ap.add_argument("--frames", type=int, default=5)
    ap.add_argument("--mesh", choices=["grid", "tunnel", "both"], default="both",
                    help="convex cube grids, the convexified tunnel block at 1M tets, or both")
    a = ap.parse_args(argv)
    from tetra_convexify.gpu_draw.context import GPUUnavailable, ensure_gpu_context

    try:
        ensure_gpu_context()
    except GPUUnavailable as e:
        print(f"no GPU context: {e}")
        return 1
    import gpu

    print(f"GPU: {gpu.platform.renderer_get()} ({gpu.platform.backend_type_get()})")
    sizes = [26] if a.quick else [26, 55]  # 6 n^3 tets: 105,456 and 998,250
    frames = 3 if a.quick else a.frames
    if a.mesh in ("grid", "both"):
        for n in sizes:
            bench_size(n, a.size[0], a.size[1], frames)
    if a.mesh in ("tunnel", "both") and not a.quick:
        bench_size(sizes[-1], a.size[0], a.size[1], frames, tunnel=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
