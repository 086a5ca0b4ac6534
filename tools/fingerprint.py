"""Fingerprint of behaviour for refactors: hashes of the cells, orders and images of the samples
and fire_room, written as JSON. Run it before and after a change that must not change behaviour
and compare the two files:

    .venv/bin/python tools/fingerprint.py before.json   # on the old tree
    .venv/bin/python tools/fingerprint.py after.json    # on the new tree

Per mesh: the Convexification arrays (k = 20, seed 0, without ``seconds``), 12 orders (4 views x
convex, nc, centroid) and a table-composited and an exact image, each as a sha256 prefix.
"""
import hashlib
import json
import sys
import warnings
from pathlib import Path

import numpy as np

warnings.simplefilter("ignore")
from tetra_convexify.core.convexify.cutting import convexify
from tetra_convexify.core.cpu_render.compositor import render_image
from tetra_convexify.core.mesh.readers import read_mesh
from tetra_convexify.core.optics.lighting import Light
from tetra_convexify.core.optics.transfer import TransferFunction
from tetra_convexify.core.visibility.sort import sort_view
from tetra_convexify.core.visibility.sortgraph import build_sort_graph
from tetra_convexify.core.camera import Camera
from tetra_convexify.sample_scenes.generators import make_sample

def h(*arrays):
    m = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a); m.update(str(a.dtype).encode()); m.update(a.tobytes())
    return m.hexdigest()[:16]

out = {}
cases = [("gears", 2), ("pinwheel_bars", 2), ("tunnel_block", 2), ("cavity_sphere", 2), ("blunt_fin", 2), ("oring_seam", 2)]
meshes = [(f"{n}({s})", make_sample(n, s)) for n, s in cases]
fire = Path(__file__).resolve().parents[2] / "shared" / "data" / "fire_room" / "fire_room.off"
if fire.is_file():
    meshes.append(("fire_room", read_mesh(fire)))
rng = np.random.default_rng(0)
for name, mesh in meshes:
    conv = convexify(mesh, candidates=20, seed=0)
    arr = {("container_volume" if k == "hull_volume" else k): v for k, v in conv.to_arrays().items()}
    skip = {"seconds"}
    ch = h(*[np.asarray(arr[k]) for k in sorted(arr) if k not in skip and np.asarray(arr[k]).dtype.kind in "iufb"])
    g = build_sort_graph(mesh, conv)
    lo, hi = mesh.bounds
    c, R = (lo + hi) / 2, np.linalg.norm(hi - lo)
    orders = []
    for v in range(4):
        d = rng.normal(size=3); d /= np.linalg.norm(d)
        for method in ("convex", "nc", "centroid"):
            kw = {"eye": c + 2 * R * d} if v % 2 == 0 else {"direction": d}
            r = sort_view(method, mesh, g, **kw)
            orders.append(r.order)
    field = next(iter(mesh.point_data))
    flo, fhi = mesh.field_range(field)
    tf = TransferFunction.preset("rainbow", flo, fhi, density=2.0 / R)
    cam = Camera(eye=c + 2 * R * np.array([0.3, -0.8, 0.5]), target=c, fov_deg=40, width=48, height=40)
    r = sort_view("convex", mesh, g, eye=cam.eye)
    img = render_image(mesh, cam, tf, method="order", order=r.order, group_spans=r.group_spans,
                       light=Light(0.5, 0.6, 0.3, 16.0), field=field)
    exact = render_image(mesh, cam, tf, method="exact", light=Light(0.5, 0.6, 0.3, 16.0), field=field)
    out[name] = {"cells": int(conv.n_cells), "cells_hash": ch, "orders_hash": h(*orders),
                 "image_hash": h(np.asarray(img)), "exact_hash": h(np.asarray(exact))}
    print(name, out[name], flush=True)
json.dump(out, open(sys.argv[1], "w"), indent=1)
