"""The viewport draw handler's depth clip: an opaque quad is drawn into an offscreen's depth
(as the viewport's scene geometry would be), then handler.draw_sources draws a volume with
the clip read back from that framebuffer. Writes the (H, W, 4) image and the window depth.

usage: python viewport_clip.py IN.pkl OUT.npz   (exit 3: no GPU context)
"""
import pickle
import sys
from types import SimpleNamespace

import numpy as np


def main(inp, outp):
    d = pickle.load(open(inp, "rb"))
    try:
        from tetra_convexify.gpu_draw.context import ensure_gpu_context

        ensure_gpu_context()
    except Exception as e:
        print(f"GPU_UNAVAILABLE: {type(e).__name__}: {e}")
        sys.exit(3)
    import gpu
    from gpu_extras.batch import batch_for_shader
    from mathutils import Matrix

    from tetra_convexify.core.mesh.tetmesh import TetMesh
    from tetra_convexify.gpu_draw import handler, registry
    from tetra_convexify.gpu_draw.offscreen import read_offscreen
    from tetra_convexify.gpu_draw.registry import VolumeSource

    W, H = d["width"], d["height"]
    mesh = TetMesh(d["points"], d["tets"], point_data={"f": d["values"]})
    table = SimpleNamespace(**d["table"])
    view, proj = d["view"], d["proj"]
    res = SimpleNamespace(order=d["order"], group_spans=np.zeros((0, 2), int))
    registry.set_source("vol", VolumeSource(mesh=mesh, table=lambda: table, sort=lambda eye: res, field="f"))
    off = gpu.types.GPUOffScreen(W, H, format="RGBA32F")
    with off.bind():
        fb = gpu.state.active_framebuffer_get()
        fb.clear(color=(0.0, 0.0, 0.0, 0.0), depth=1.0)
        gpu.state.viewport_set(0, 0, W, H)
        sh = gpu.shader.from_builtin("UNIFORM_COLOR")
        quad = batch_for_shader(sh, "TRIS", {"pos": [tuple(p) for p in d["quad"]]}, indices=[(0, 1, 2), (0, 2, 3)])
        with gpu.matrix.push_pop():
            gpu.matrix.load_matrix(Matrix(view.tolist()))
            with gpu.matrix.push_pop_projection():
                gpu.matrix.load_projection_matrix(Matrix(proj.tolist()))
                gpu.state.depth_test_set("LESS_EQUAL")
                gpu.state.depth_mask_set(True)
                sh.bind()
                sh.uniform_float("color", (0.0, 0.0, 0.0, 1.0))
                quad.draw(sh)
                gpu.state.depth_mask_set(False)
        clip = handler.framebuffer_clip(proj)
        drawn = handler.draw_sources(view, proj, True, lambda name: np.eye(4), clip=clip)
    img = read_offscreen(off, W, H)
    off.free()
    np.savez(outp, image=img, clip=clip[::-1] if clip is not None else np.zeros(0), drawn=drawn)


if __name__ == "__main__":
    main(*sys.argv[1:3])
