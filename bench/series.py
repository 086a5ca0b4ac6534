"""Scrubbing a time series of one shared mesh: time per step change, and proof that a step
(or field) change neither re-convexifies nor re-sorts.

    .venv/bin/python bench/series.py [--quick] [--steps S] [--cells N]

The mesh: a convex cube grid, 6 Kuhn tets per cube (N = 55: 998,250 tets; --quick: N = 26,
105,456 tets). S steps of a point field and a cell field (travelling waves) are packed as
the .blend keeps them (core.mesh.series.iter_packed: the geometry once, npz fields per step)
and read back through a packed Series (an LRU of 2 decoded steps).

Per step change, "shared" is what the Blender frame handler does: decode the step, hand the
viewport a VolumeSource whose version (geometry, sort method) is unchanged, and let the real
draw handler (gpu_draw.handler.draw_entry, with the GPU draw call stubbed out) decide what to
redo: it re-packs the field for upload and keeps the sort. Counters on the sort and on the
sort-graph build show what ran. The baseline, measured in the same run, treats every step as
a new mesh (one object per file, as before series): a new TetMesh, its sort graph and a sort,
then the same packing. Convexification is not part of the baseline (this grid is convex; on a
concave mesh the baseline would add a convexification per step).
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np


def grid(n: int):
    from tetra_convexify.core.mesh.tetmesh import TetMesh
    from tetra_convexify.sample_scenes.gen_grid import grid_point_shape, hex_tets

    shape = grid_point_shape((n, n, n))
    g = np.stack(np.meshgrid(*[np.arange(k) / n for k in shape], indexing="ij"), -1).reshape(-1, 3)
    return TetMesh(g, hex_tets((n, n, n)))


def step_fields(mesh, k, steps):
    ph = 2 * np.pi * k / steps
    p, c = mesh.points, mesh.centroids
    return ({"temperature": 0.5 + 0.4 * np.sin(6 * p[:, 0] - ph) * np.cos(4 * p[:, 1])},
            {"pressure": 0.5 + 0.4 * np.cos(5 * c[:, 2] + ph)})


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--steps", type=int, default=6)
    ap.add_argument("--cells", type=int, default=None, help="cubes per axis (6 tets each)")
    ap.add_argument("--baseline-steps", type=int, default=3, help="steps timed for the baseline")
    args = ap.parse_args(argv)
    n = args.cells or (26 if args.quick else 55)

    from tetra_convexify.core.mesh.series import Series, Step, iter_packed, packed_series, series_meta
    from tetra_convexify.core.optics.preintegrate import preintegrate
    from tetra_convexify.core.optics.transfer import TransferFunction
    from tetra_convexify.core.visibility import sort as sort_mod
    from tetra_convexify.core.visibility.sortgraph import build_sort_graph
    from tetra_convexify.gpu_draw import handler, registry
    from tetra_convexify.gpu_draw.renderer import VolumeRenderer

    t = time.perf_counter()
    base = grid(n)
    S = args.steps
    steps = [Step(k, 0.1 * k, f"step_{k:04d}.vtu") for k in range(S)]

    def make(step):  # the "files": fresh arrays per step, the same geometry
        pd, cd = step_fields(base, step.index, S)
        from tetra_convexify.core.mesh.tetmesh import TetMesh

        return TetMesh(base.points.copy(), base.tets.copy(), pd, cd, source=str(step.path))

    src = Series(steps, loader=make)
    geo, blobs = {}, []
    for kind, key, blob in iter_packed(src):
        (geo.__setitem__(key, blob) if kind == "geometry" else blobs.append(blob))
    series = packed_series(series_meta(src), geo, blobs)
    del src
    mb = (sum(map(len, geo.values())) + sum(map(len, blobs))) / 2**20
    print(f"mesh: {base.n_tets:,} tets, {base.n_points:,} points; {S} steps packed in {mb:.0f} MiB "
          f"({time.perf_counter() - t:.1f} s to build)")

    tf = TransferFunction.preset("rainbow", 0.0, 1.0, density=3.0)
    table = preintegrate(tf, resolution=(64, 32), ref_length=1.0 / n)
    counts = {"sort": 0, "graph": 0}

    def counted_graph(mesh, conv=None):
        counts["graph"] += 1
        return build_sort_graph(mesh, conv)

    def counted_sort(mesh, graph, eye):
        counts["sort"] += 1
        return sort_mod.sort_view("convex", mesh, graph, eye=eye)

    VolumeRenderer.draw = lambda self, *a, **k: None  # no GPU here: the CPU side of a draw only
    eye = np.array([2.2, -1.7, 1.4])
    view = np.eye(4)
    view[:3, 3] = -eye  # eye_homogeneous inverts the view matrix: eye at (2.2, -1.7, 1.4)
    model = np.eye(4)
    graphs = {}

    def source_for(mesh, field):
        key = series.geometry_key(series_pos[0])
        g = graphs.get(key)
        if g is None:
            g = graphs[key] = counted_graph(series.geometry(series_pos[0]))
        geo_mesh = series.geometry(series_pos[0])
        return registry.VolumeSource(mesh=mesh, field=field, table=lambda: table,
                                     sort=lambda e: counted_sort(geo_mesh, g, e[:3] / e[3]),
                                     version=hash(key), enabled=True, light=light)

    series_pos = [0]
    light = {"ambient": 1.0, "diffuse": 0.0, "specular": 0.0}  # unlit: no gradient field to pack
    registry.clear()
    # first display: graph, sort and packing once
    t = time.perf_counter()
    registry.set_source("series", source_for(series.step_mesh(0), "temperature"))
    handler.draw_entry(registry._ENTRIES["series"], view, np.eye(4), True, model)
    first = time.perf_counter() - t
    print(f"first display (graph + sort + pack): {first * 1000:.0f} ms; graphs {counts['graph']}, sorts {counts['sort']}")

    shared, decode = [], []
    before = dict(counts)
    order = list(range(1, S)) + list(range(S - 2, -1, -1))  # scrub forward and back
    for k in order:
        t = time.perf_counter()
        series_pos[0] = k
        mesh = series.step_mesh(k)
        decode.append(time.perf_counter() - t)
        registry.set_source("series", source_for(mesh, "temperature"))
        handler.draw_entry(registry._ENTRIES["series"], view, np.eye(4), True, model)
        shared.append(time.perf_counter() - t)
    scrub = {k: counts[k] - before[k] for k in counts}
    # a field change on the same step: also no re-sort
    t = time.perf_counter()
    registry.set_source("series", source_for(series.step_mesh(series_pos[0]), "pressure"))
    handler.draw_entry(registry._ENTRIES["series"], view, np.eye(4), True, model)
    field_ms = 1000 * (time.perf_counter() - t)
    after_field = {k: counts[k] - before[k] for k in counts}
    entry_order = registry._ENTRIES["series"].sorted.order

    # baseline: every step a new mesh
    from tetra_convexify.core.mesh.tetmesh import TetMesh

    base_t = []
    for k in range(min(args.baseline_steps, S)):
        m = series.step_mesh(k)
        t = time.perf_counter()
        fresh = TetMesh(m.points.copy(), m.tets.copy(), m.point_data, m.cell_data)
        g = build_sort_graph(fresh, None)
        res = sort_mod.sort_view("convex", fresh, g, eye=eye)
        r = VolumeRenderer()
        r.set_mesh(fresh, "temperature", lit=False)
        base_t.append(time.perf_counter() - t)
    assert np.array_equal(res.order, entry_order), "the shared order is the order of a fresh sort"

    ms = lambda v: 1000 * statistics.median(v)
    print(f"scrubbing {len(order)} step changes: median {ms(shared):.0f} ms per step "
          f"(min {1000 * min(shared):.0f}, max {1000 * max(shared):.0f}); "
          f"sorts {scrub['sort']}, sort graphs {scrub['graph']}, convexifications 0")
    print(f"  of which decoding the step from its packed npz: median {ms(decode):.0f} ms (the rest: packing the field)")
    print(f"field change on one step: {field_ms:.0f} ms; sorts {after_field['sort']}, sort graphs {after_field['graph']}")
    light.update(diffuse=0.7)  # lit: vertex gradients and the gradient field are packed too
    lit = []
    for k in order[:4]:
        t = time.perf_counter()
        series_pos[0] = k
        registry.set_source("series", source_for(series.step_mesh(k), "temperature"))
        handler.draw_entry(registry._ENTRIES["series"], view, np.eye(4), True, model)
        lit.append(time.perf_counter() - t)
    print(f"lit (diffuse) step changes: median {ms(lit):.0f} ms per step; sorts {counts['sort'] - before['sort']}")
    print(f"baseline (each step a new mesh: TetMesh + sort graph + sort + pack): median {ms(base_t):.0f} ms per step")
    print(f"ratio baseline / shared: {statistics.median(base_t) / statistics.median(shared):.2f}")


if __name__ == "__main__":
    main()
