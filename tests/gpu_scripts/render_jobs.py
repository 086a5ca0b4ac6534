"""Render GPU jobs in a fresh Python (bpy in background mode) and save the images.

usage: python render_jobs.py JOBS.pkl OUT.npz

Each job is a dict: points, tets, values (or cell_values: a cell field), gradients (or None), real_mask, table (a
PreintegrationTable or a dict tex0, tex1, tex2, lo, hi, ref_length), order, spans, light,
max_layers, and either view, proj, width, height, model (explicit matrices) or camera (a
core.camera.Camera, rendered through offscreen.render_offscreen). Besides each image NAME,
NAME__seconds and NAME__peel (groups, layers, most layers of a group, groups cut off) are saved.
Exit code 3 with a line "GPU_UNAVAILABLE: reason" when no GPU context can be made.
"""
import pickle
import sys
import time
from types import SimpleNamespace

import numpy as np


def main(jobs_path, out_path):
    with open(jobs_path, "rb") as f:
        jobs = pickle.load(f)
    try:
        from tetra_convexify.gpu_draw.context import GPUUnavailable, ensure_gpu_context

        ensure_gpu_context()
    except Exception as e:  # GPUUnavailable, missing bpy, ...
        print(f"GPU_UNAVAILABLE: {type(e).__name__}: {e}")
        sys.exit(3)
    from tetra_convexify.core.mesh.tetmesh import TetMesh
    from tetra_convexify.gpu_draw.offscreen import render_matrices, render_offscreen
    from tetra_convexify.gpu_draw.renderer import VolumeRenderer

    out = {}
    cache = {}
    for job in jobs:
        key = (id(job["points"]), id(job["tets"]), id(job.get("values")), id(job.get("cell_values")),
               id(job.get("real_mask")))
        r = cache.get(key)
        if r is None:
            if job.get("cell_values") is not None:  # a cell field, drawn constant per tet
                mesh = TetMesh(job["points"], job["tets"], cell_data={"f": job["cell_values"]})
            else:
                mesh = TetMesh(job["points"], job["tets"], point_data={"f": job["values"]})
            r = VolumeRenderer()
            r.set_mesh(mesh, "f", gradients=job.get("gradients"), real_mask=job.get("real_mask"))
            cache[key] = r
        table = job["table"]
        r.set_tables(SimpleNamespace(**table) if isinstance(table, dict) else table)
        t = time.perf_counter()
        if "camera" in job:  # core.camera.Camera through the public offscreen entry point
            img = render_offscreen(r.mesh, job["camera"], None, job["order"], job.get("spans"),
                                   light=job.get("light"), renderer=r, max_layers=job.get("max_layers"))
        else:
            img = render_matrices(r, job["view"], job["proj"], job["width"], job["height"], job["order"],
                                  job.get("spans"), light=job.get("light"), model_matrix=job.get("model"),
                                  max_layers=job.get("max_layers"))
        out[job["name"]] = img
        peel = r.last_peel
        out[job["name"] + "__peel"] = np.array([peel["groups"], peel["layers"], peel["max_group_layers"],
                                                peel["truncated_groups"]])
        out[job["name"] + "__seconds"] = np.array(time.perf_counter() - t)
    np.savez(out_path, **out)
    print("OK", len(jobs))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
