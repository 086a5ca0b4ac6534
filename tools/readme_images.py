"""./run images: the README pictures in docs/images/, rendered with the CPU compositor
(which matches the GPU path) so that no GPU is needed.

  mpvo_artifacts.png  exact | convexified MPVO | MPVO-NC | centroid sort | |MPVO-NC - convexified|
                      per sample (gears, pinwheel bars) in its ``artifacts`` view (paper, Figure 2)
  convexification.png the imaginary cells (coloured, shrunk apart) around concave meshes
  gallery.png         every sample and shippable real mesh in its view preset

Prints what it wrote and the measured errors (fraction of pixels whose largest RGBA channel
differs by more than 1/255) of each order against the exact renderer and against the
convexified (exact) order through the same compositor, for the README to quote.

Usage: ./run images [--only artifacts|convex|gallery] [--sample NAME ...] [--size N]
                    [--data DIR] [--out docs/images] [--scale 1.0]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data"
BACKGROUND = (0.015, 0.016, 0.022)  # linear RGB behind the volumes
OFF = 1.0 / 255.0


# ----------------------------------------------------------------------------- helpers
def load_view_mesh(name: str, size=None, data_dir: Path = DATA):
    from tetra_convexify.core.mesh.readers import read_mesh
    from tetra_convexify.sample_scenes.generators import make_sample
    from tetra_convexify.sample_scenes.views import view_preset

    v = view_preset(name)
    if v.source == "data":
        path = Path(data_dir) / v.data_file
        if not path.is_file():
            raise FileNotFoundError(f"real mesh {name!r} not found at {path} (use --data DIR)")
        return read_mesh(path)
    return make_sample(name, size)


def to_pixels(rgba) -> np.ndarray:
    from tetra_convexify.core.image_io import to_png_pixels

    return to_png_pixels(rgba, background=BACKGROUND)


def heat(d: np.ndarray, gain: float) -> np.ndarray:
    """(H, W, 3) uint8 black-red-yellow-white map of a difference image times ``gain``."""
    x = np.clip(np.asarray(d, dtype=np.float64) * gain, 0.0, 1.0)
    rgb = np.stack([np.clip(3 * x, 0, 1), np.clip(3 * x - 1, 0, 1), np.clip(3 * x - 2, 0, 1)], axis=-1)
    return (255 * rgb + 0.5).astype(np.uint8)


def strip_image(tiles, labels, title: str = ""):
    """PIL image: tiles (uint8 H x W x 3) side by side, a caption under each, a title above."""
    from PIL import Image, ImageDraw, ImageFont

    h = max(t.shape[0] for t in tiles)
    w = sum(t.shape[1] for t in tiles) + 4 * (len(tiles) - 1)
    top = 20 if title else 0
    canvas = Image.new("RGB", (w, h + 20 + top), (12, 12, 16))
    draw = ImageDraw.Draw(canvas)
    font = ImageFont.load_default()
    if title:
        draw.text((6, 4), title, fill=(230, 230, 230), font=font)
    x = 0
    for t, lab in zip(tiles, labels):
        canvas.paste(Image.fromarray(np.ascontiguousarray(t[..., :3])), (x, top))
        draw.text((x + 6, top + h + 4), lab, fill=(220, 220, 220), font=font)
        x += t.shape[1] + 4
    return canvas


def save_stacked(images, path: Path) -> Path:
    """PIL images one under the other, as an optimised PNG."""
    from PIL import Image

    w, h = max(im.width for im in images), sum(im.height for im in images) + 6 * (len(images) - 1)
    canvas = Image.new("RGB", (w, h), (12, 12, 16))
    y = 0
    for im in images:
        canvas.paste(im, (0, y))
        y += im.height + 6
    path.parent.mkdir(parents=True, exist_ok=True)
    canvas.save(path, optimize=True)
    return path


def labelled_strip(tiles, labels, path: Path, title: str = "") -> Path:
    return save_stacked([strip_image(tiles, labels, title)], path)


def grid(tiles, labels, cols: int, path: Path) -> Path:
    """Tiles in rows of ``cols`` with captions (the gallery)."""
    from PIL import Image, ImageDraw, ImageFont

    th, tw = tiles[0].shape[:2]
    rows = (len(tiles) + cols - 1) // cols
    canvas = Image.new("RGB", (cols * tw + 4 * (cols - 1), rows * (th + 20)), (12, 12, 16))
    draw = ImageDraw.Draw(canvas)
    font = ImageFont.load_default()
    for k, (t, lab) in enumerate(zip(tiles, labels)):
        x, y = (k % cols) * (tw + 4), (k // cols) * (th + 20)
        canvas.paste(Image.fromarray(np.ascontiguousarray(t[..., :3])), (x, y))
        draw.text((x + 6, y + th + 4), lab, fill=(220, 220, 220), font=font)
    path.parent.mkdir(parents=True, exist_ok=True)
    canvas.save(path, optimize=True)
    return path


def off_fraction(img, ref, covered=None) -> float:
    """Fraction of pixels (of ``covered`` ones if given) off by more than 1/255."""
    bad = np.abs(np.asarray(img, np.float64) - np.asarray(ref, np.float64)).max(axis=2) > OFF
    return float(bad[covered].mean()) if covered is not None else float(bad.mean())


# ----------------------------------------------------------------------------- (a) artifacts
SORT_LABELS = {"convex": "convexified MPVO", "nc": "MPVO-NC", "centroid": "centroid sort"}


def artifacts_row(name: str, size=None, width: int = 288, height: int = 216, data_dir: Path = DATA):
    """One row of the artifacts picture and its figures. Two references: the exact renderer
    (per-pixel depth sort, exact integrals) and the convexified MPVO order through the same
    table compositor as the other orders, which isolates the sorting error from the
    pre-integration table's own error."""
    from tetra_convexify.core.visibility.sort import sort_view
    from tetra_convexify.core.cpu_render.compositor import difference_image, render_image
    from tetra_convexify.core.convexify.cutting import convexify
    from tetra_convexify.core.visibility.sortgraph import build_sort_graph
    from tetra_convexify.sample_scenes import views

    mesh = load_view_mesh(name, size, data_dir)
    cam = views.view_camera(mesh, name, width, height, artifacts=True)
    tf = views.view_transfer_function(mesh, name, artifacts=True)
    light, field = views.view_light(name), views.view_field(mesh, name)
    exact = render_image(mesh, cam, tf, light=light, field=field)
    covered = exact[..., 3] > OFF
    t = time.perf_counter()
    conv = convexify(mesh)
    graph = build_sort_graph(mesh, conv)
    stats = {"sample": name, "tets": mesh.n_tets, "width": width, "height": height,
             "covered_pixels": float(covered.mean()), "convexify_s": round(time.perf_counter() - t, 2),
             "imaginary_cells": conv.n_cells}
    imgs = {}
    for m in ("convex", "nc", "centroid"):
        res = sort_view(m, mesh, graph if m == "convex" else None, eye=cam.eye)
        imgs[m] = render_image(mesh, cam, tf, method="order", order=res.order, group_spans=res.group_spans,
                               light=light, field=field)
        stats[m] = {"vs_exact": off_fraction(imgs[m], exact), "vs_exact_covered": off_fraction(imgs[m], exact, covered),
                    "max_diff_vs_exact": float(difference_image(imgs[m], exact).max()), "cyclic_groups": len(res.groups)}
        if m != "convex":
            stats[m].update(vs_convex=off_fraction(imgs[m], imgs["convex"]),
                            vs_convex_covered=off_fraction(imgs[m], imgs["convex"], covered),
                            max_diff_vs_convex=float(difference_image(imgs[m], imgs["convex"]).max()))
    d = difference_image(imgs["nc"], imgs["convex"])
    big = d[d > OFF]
    gain = float(np.clip(1.0 / (np.percentile(big, 95) if len(big) else 1.0), 1.0, 50.0))
    tiles = [to_pixels(exact)] + [to_pixels(imgs[m]) for m in ("convex", "nc", "centroid")] + [heat(d, gain)]
    labels = ["exact reference renderer",
              f"convexified MPVO (table error {100 * stats['convex']['vs_exact']:.1f}%)",
              f"MPVO-NC: {100 * stats['nc']['vs_convex']:.1f}% of pixels wrong",
              f"centroid: {100 * stats['centroid']['vs_convex']:.1f}% wrong",
              f"|MPVO-NC - convexified| x{gain:.0f}"]
    title = (f"{name} ({mesh.n_tets:,} tets, {conv.n_cells:,} imaginary cells): "
             f"pixels off by > 1/255 from the convexified (exact) order")
    return strip_image(tiles, labels, title), stats


def artifacts_figure(out: Path, names=("gears", "pinwheel_bars"), size=None, width: int = 288, height: int = 216,
                     data_dir: Path = DATA) -> dict:
    rows, stats = [], {}
    for name in names:
        row, stats[name] = artifacts_row(name, size if name == names[0] else None, width, height, data_dir)
        rows.append(row)
    stats["path"] = str(save_stacked(rows, out / "mpvo_artifacts.png"))
    return stats


# ----------------------------------------------------------------------------- (b) convexification
def cells_as_tets(conv, shrink: float = 0.85):
    """Fan tetrahedralisation of each convex imaginary cell (apex: its first vertex), the
    cell shrunk towards its vertex mean by ``shrink`` so that neighbours separate; returns
    (points, tets, cell index per point)."""
    nv = np.diff(conv.cell_vert_offsets)
    cell_of_vert = np.repeat(np.arange(conv.n_cells), nv)
    centre = np.add.reduceat(conv.verts, conv.cell_vert_offsets[:-1], axis=0) / nv[:, None]
    pts = centre[cell_of_vert] + shrink * (conv.verts - centre[cell_of_vert])
    nt = np.diff(conv.cell_tri_offsets)
    apex = np.repeat(conv.cell_vert_offsets[:-1], nt)
    tris = conv.tris.astype(np.int64)
    tets = np.column_stack([apex, tris])
    a, b, c, e = (pts[tets[:, i]] for i in range(4))
    det = np.einsum("ij,ij->i", np.cross(b - a, c - a), e - a)
    scale = float(np.abs(pts).max()) or 1.0
    keep = np.abs(det) > 1e-12 * scale**3  # triangles through the apex give flat tets
    tets = tets[keep]
    flip = det[keep] < 0
    tets[flip] = tets[flip][:, [0, 2, 1, 3]]
    return pts, tets, cell_of_vert


def convex_panel(mesh, conv, camera, light=None):
    """Image of the mesh (faint grey) and its imaginary cells (solid colours)."""
    from tetra_convexify.core.cpu_render.compositor import render_image
    from tetra_convexify.core.optics.lighting import Light
    from tetra_convexify.core.mesh.tetmesh import TetMesh
    from tetra_convexify.core.optics.transfer import TransferFunction

    cpts, ctets, cell = cells_as_tets(conv)
    palette = np.array([[0.9, 0.35, 0.1], [0.15, 0.55, 0.95], [0.3, 0.85, 0.3], [0.95, 0.8, 0.15],
                        [0.75, 0.3, 0.85], [0.1, 0.8, 0.8], [0.95, 0.45, 0.6], [0.55, 0.6, 0.2]])
    k = len(palette)
    # Field: 0 on the real mesh, 1 + (cell mod k) on the cells; a step TF gives flat colours.
    pts = np.vstack([mesh.points, cpts])
    tets = np.vstack([mesh.tets, ctets + mesh.n_points])
    f = np.concatenate([np.zeros(mesh.n_points), 1.0 + (cell % k)])
    diag = float(np.linalg.norm(np.ptp(pts, axis=0)))
    rows = [[-0.5, 0.7, 0.7, 0.7, 0.4 / diag], [0.5, 0.7, 0.7, 0.7, 0.4 / diag]]
    for i, col in enumerate(palette):
        rows += [[i + 0.51, *col, 12.0 / diag], [i + 1.49, *col, 12.0 / diag]]
    tf = TransferFunction(rows, (-0.5, k + 0.5))
    both = TetMesh(pts, tets, {"part": f})
    return render_image(both, camera, tf, light=light or Light(), field="part")


def convexification_figure(out: Path, width: int = 288, height: int = 216) -> dict:
    from tetra_convexify.core.convexify.cutting import convexify
    from tetra_convexify.sample_scenes.generators import make_cube_grid, make_sample
    from tetra_convexify.sample_scenes.views import CameraSpec, camera_for

    keep = np.ones((5, 5, 2), dtype=bool)
    keep[1:4, 1:4, :] = False  # a square ring of cubes...
    keep[2, 0:2, :] = False    # ...cut open on one side, and a notch on another
    keep[4, 2, 1] = False
    cases = [("cube ring", make_cube_grid((5, 5, 2), keep=keep), CameraSpec((0.35, 0.55, -0.75))),
             ("pinwheel bars", make_sample("pinwheel_bars"), CameraSpec((0.3, 0.45, -0.85))),
             ("gears (size 2)", make_sample("gears", 2), CameraSpec((0.25, 0.6, -0.75)))]
    tiles, labels, stats = [], [], {}
    for label, mesh, spec in cases:
        t = time.perf_counter()
        conv = convexify(mesh)
        secs = time.perf_counter() - t
        cam = camera_for(np.vstack([conv.verts.min(0), conv.verts.max(0)]), spec, width, height)
        img = convex_panel(mesh, conv, cam)
        tiles.append(to_pixels(img))
        labels.append(f"{label}: {conv.n_cells} cells, {conv.faces_per_cell:.1f} faces")
        stats[label] = {"tets": mesh.n_tets, "imaginary_cells": conv.n_cells, "faces_per_cell": conv.faces_per_cell,
                        "cuts": conv.cuts, "seconds": round(secs, 2)}
    path = labelled_strip(tiles, labels, out / "convexification.png",
                          "imaginary cells filling the convex hull (grey: the mesh)")
    stats["path"] = str(path)
    return stats


# ----------------------------------------------------------------------------- (c) gallery
def gallery(out: Path, names=None, width: int = 240, height: int = 180, data_dir: Path = DATA) -> dict:
    from tetra_convexify.core.cpu_render.compositor import render_image
    from tetra_convexify.sample_scenes import views

    names = list(names or [n for n, v in views.VIEWS.items() if v.shippable])
    tiles, labels, stats = [], [], {}
    for name in names:
        try:
            mesh = load_view_mesh(name, None, data_dir)
        except FileNotFoundError as e:
            print(f"  skipped {name}: {e}", file=sys.stderr)
            continue
        t = time.perf_counter()
        cam = views.view_camera(mesh, name, width, height)
        img = render_image(mesh, cam, views.view_transfer_function(mesh, name), light=views.view_light(name),
                           field=views.view_field(mesh, name))
        tiles.append(to_pixels(img))
        labels.append(f"{name} ({mesh.n_tets:,} tets)")
        stats[name] = {"tets": mesh.n_tets, "seconds": round(time.perf_counter() - t, 2),
                       "coverage": float((img[..., 3] > OFF).mean())}
    path = grid(tiles, labels, 3, out / "gallery.png")
    stats["path"] = str(path)
    return stats


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", choices=["artifacts", "convex", "gallery"], action="append",
                    help="make only this picture (repeatable)")
    ap.add_argument("--sample", action="append", help="sample of a row of the artifacts picture (repeatable; "
                    "default: gears and pinwheel_bars)")
    ap.add_argument("--size", type=int, default=None, help="size of the first sample (default: its default)")
    ap.add_argument("--data", type=Path, default=DATA, help="folder with the real meshes")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "images")
    ap.add_argument("--scale", type=float, default=1.0, help="image size factor")
    a = ap.parse_args(argv)
    a.sample = a.sample or ["gears", "pinwheel_bars"]
    which = a.only or ["artifacts", "convex", "gallery"]
    w, h = int(288 * a.scale), int(216 * a.scale)
    report = {}
    t0 = time.perf_counter()
    try:
        if "artifacts" in which:
            report["artifacts"] = s = artifacts_figure(a.out, tuple(a.sample), a.size, w, h, a.data)
            print(f"wrote {s['path']} ({w}x{h} per image)")
            for name in a.sample:
                r = s[name]
                print(f"  {name} ({r['tets']:,} tets, {r['imaginary_cells']} imaginary cells, "
                      f"{100 * r['covered_pixels']:.0f}% of pixels covered): pixels off by > 1/255")
                for m in ("convex", "nc", "centroid"):
                    line = (f"    {SORT_LABELS[m]:17s} vs exact renderer {100 * r[m]['vs_exact']:5.2f}% "
                            f"(max {r[m]['max_diff_vs_exact']:.3f})")
                    if m != "convex":
                        line += (f"; vs convexified order {100 * r[m]['vs_convex']:5.2f}% of all, "
                                 f"{100 * r[m]['vs_convex_covered']:5.2f}% of covered (max {r[m]['max_diff_vs_convex']:.3f})")
                    print(line)
        if "convex" in which:
            report["convexification"] = s = convexification_figure(a.out, w, h)
            print(f"wrote {s['path']}")
            for k, v in s.items():
                if k != "path":
                    print(f"  {k}: {v['tets']:,} tets -> {v['imaginary_cells']} imaginary cells, "
                          f"{v['faces_per_cell']:.1f} faces/cell, {v['cuts']} cuts, {v['seconds']} s")
        if "gallery" in which:
            report["gallery"] = s = gallery(a.out, None, int(240 * a.scale), int(180 * a.scale), a.data)
            print(f"wrote {s['path']}: {', '.join(k for k in s if k != 'path')}")
    except (FileNotFoundError, KeyError, ValueError) as e:
        print(f"readme_images: {e}", file=sys.stderr)
        return 2
    figures = a.out / "images.json"  # merged, so that --only keeps the other pictures' figures
    old = json.loads(figures.read_text()) if figures.is_file() else {}
    figures.write_text(json.dumps({**old, **report}, indent=1))
    print(f"done in {time.perf_counter() - t0:.0f} s; figures in {a.out / 'images.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
