"""Draw-handler and registry checks in a fresh Python with bpy (background mode).

usage: python handler_checks.py IN.pkl OUT.json
IN.pkl: points, tets, values, table (dict), view, proj, width, height, model.
Prints "GPU_UNAVAILABLE: reason" and exits 3 when no GPU context can be made.
"""
import contextlib
import io
import json
import pickle
import sys
from types import SimpleNamespace

import numpy as np


def main(inp, outp):
    with open(inp, "rb") as f:
        d = pickle.load(f)
    try:
        from tetra_convexify.gpu_draw.context import ensure_gpu_context

        ensure_gpu_context()
    except Exception as e:
        print(f"GPU_UNAVAILABLE: {type(e).__name__}: {e}")
        sys.exit(3)
    import bpy
    import gpu

    from tetra_convexify import gpu_draw
    from tetra_convexify.core.mesh.tetmesh import TetMesh
    from tetra_convexify.gpu_draw import handler, registry
    from tetra_convexify.gpu_draw.offscreen import read_offscreen
    from tetra_convexify.gpu_draw.registry import VolumeSource
    from tetra_convexify.gpu_draw.renderer import VolumeRenderer

    out = {}
    W, H = d["width"], d["height"]
    mesh = TetMesh(d["points"], d["tets"], point_data={"f": d["values"]})
    table = SimpleNamespace(**d["table"])
    model = d["model"]

    # --- register: one POST_VIEW handler and the load handlers, nothing drawn yet
    n_pre = len(bpy.app.handlers.load_pre)
    gpu_draw.register()
    out["registered"] = handler.is_registered()
    out["load_pre_added"] = len(bpy.app.handlers.load_pre) - n_pre
    gpu_draw.register()  # twice: still one handler
    out["load_pre_added_twice"] = len(bpy.app.handlers.load_pre) - n_pre

    # --- a source whose sort records the eye it was given (object space)
    eyes = []

    def sort(eye):
        eyes.append(np.asarray(eye, float).tolist())
        cen = mesh.centroids
        e = np.asarray(eye, float)
        key = ((cen - e[:3]) ** 2).sum(1) if e[3] else cen @ e[:3]
        return SimpleNamespace(order=np.argsort(-key) if e[3] else np.argsort(key), group_spans=np.zeros((0, 2), int))

    src = VolumeSource(mesh=mesh, table=lambda: table, sort=sort, field="f",
                       light=dict(ambient=1.0, diffuse=0.0, specular=0.0, exponent=8.0))
    registry.set_source("Vol", src)

    def frame(view, fn):
        off = gpu.types.GPUOffScreen(W, H, format="RGBA32F")
        with off.bind():
            gpu.state.active_framebuffer_get().clear(color=(0, 0, 0, 0), depth=1.0)
            gpu.state.viewport_set(0, 0, W, H)
            n = fn(view)
        img = read_offscreen(off, W, H)
        off.free()
        return img, n

    view, proj = d["view"], d["proj"]
    eye_w = np.linalg.inv(view)[:3, 3]
    draw = lambda v: handler.draw_sources(v, proj, True, lambda name: model if name == "Vol" else None)
    img1, n1 = frame(view, draw)
    img2, _ = frame(view, draw)  # same view: no re-sort
    out["sorts_after_two_frames"] = len(eyes)
    out["drawn"] = n1
    out["eye_local"] = eyes[0]
    rot = np.eye(4)  # rotate the view about the eye: same eye, same sort
    c, s_ = np.cos(0.05), np.sin(0.05)
    rot[:2, :2] = [[c, -s_], [s_, c]]
    frame(rot @ view, draw)
    out["sorts_after_rotation_about_eye"] = len(eyes)
    moved = view.copy()
    moved[:3, 3] += [0.3, 0.0, 0.0]
    frame(moved, draw)
    out["sorts_after_move"] = len(eyes)
    src.version += 1
    frame(moved, draw)
    out["sorts_after_version"] = len(eyes)

    # --- navigating: a moving view draws a strided subset and asks for a full redraw later;
    # the next frame of the resting view draws everything again
    calls = []
    src.max_tets_navigating = max(1, len(mesh.tets) // 10)
    nav = lambda v: handler.draw_sources(v, proj, True, lambda name: model if name == "Vol" else None,
                                         on_moving=lambda: calls.append(1))
    moved2 = moved.copy()
    moved2[:3, 3] += [0.0, 0.2, 0.0]
    img_nav, _ = frame(moved2, nav)
    img_rest, _ = frame(moved2, nav)
    src.max_tets_navigating = 0
    img_full, _ = frame(moved2, draw)
    out["nav_calls"] = len(calls)
    out["nav_alpha_ratio"] = float(img_nav[..., 3].sum() / img_rest[..., 3].sum())
    out["nav_rest_vs_full"] = float(np.abs(img_rest - img_full).max())

    # the same volume drawn with the object transform baked into the points
    pts_w = mesh.points @ model[:3, :3].T + model[:3, 3]
    r = VolumeRenderer()
    r.set_mesh(TetMesh(pts_w, mesh.tets, point_data={"f": d["values"]}), "f")
    r.set_tables(table)
    cen_w = pts_w[mesh.tets].mean(1)
    order_w = np.argsort(-((cen_w - eye_w) ** 2).sum(1))
    img_w, _ = frame(view, lambda v: r.draw(v, proj, order_w, light=src.light))
    out["max_diff_vs_baked_transform"] = float(np.abs(img1 - img_w).max())
    out["max_diff_repeat"] = float(np.abs(img1 - img2).max())

    # a mirroring object transform (negative determinant) against its baked copy
    mirror = model @ np.diag([-1.0, 1.0, 1.0, 1.0])
    registry.set_source("Mirror", VolumeSource(mesh=mesh, table=lambda: table, sort=sort, field="f", light=src.light))
    registry.get_source("Vol").enabled = False
    img_m, _ = frame(view, lambda v: handler.draw_sources(v, proj, True, lambda name: mirror))
    registry.get_source("Vol").enabled = True
    registry.remove_source("Mirror")
    pts_m = mesh.points @ mirror[:3, :3].T + mirror[:3, 3]
    rm = VolumeRenderer()
    rm.set_mesh(TetMesh(pts_m, mesh.tets[:, [0, 1, 3, 2]], point_data={"f": d["values"]}), "f")
    rm.set_tables(table)
    cen_m = pts_m[mesh.tets].mean(1)
    img_mb, _ = frame(view, lambda v: rm.draw(v, proj, np.argsort(-((cen_m - eye_w) ** 2).sum(1)), light=src.light))
    out["max_diff_mirror_vs_baked"] = float(np.abs(img_m - img_mb).max())
    out["mirror_alpha_max"] = float(img_m[..., 3].max())
    out["alpha_max"] = float(img1[..., 3].max())

    # --- a failing source: reported once, disabled, the others still draw
    def bad_sort(eye):
        raise RuntimeError("sorting exploded")

    bad = VolumeSource(mesh=mesh, table=lambda: table, sort=bad_sort, field="f")
    registry.set_source("Bad", bad)
    both = lambda v: handler.draw_sources(v, proj, True, lambda name: model)
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(buf):
        _, n_a = frame(view, both)
        _, n_b = frame(view, both)
    text = buf.getvalue()
    out["error_reports"] = text.count("disabled after a draw error")
    out["bad_enabled"] = bad.enabled
    out["bad_error"] = bad.error
    out["drawn_with_bad"] = [n_a, n_b]

    # --- file load drops all volumes; the handler comes back after loading
    bpy.ops.wm.read_homefile(use_empty=True)
    out["names_after_load"] = registry.names()
    out["registered_after_load"] = handler.is_registered()

    gpu_draw.unregister()
    out["registered_after_unregister"] = handler.is_registered()
    out["load_pre_after_unregister"] = len(bpy.app.handlers.load_pre) - n_pre
    with open(outp, "w") as f:
        json.dump(out, f)
    print("OK")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
