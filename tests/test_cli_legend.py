"""`cli render --legend`: the legend is drawn over the image and nowhere else; its bar has
the transfer function's colours (core.optics.legend computed here, independently of the
CLI's compositing). Also `--direction` renders (orthographic camera)."""
import numpy as np

from helpers import cli
from tetra_convexify.core.image_io import read_image
from tetra_convexify.core.mesh.writers import write_mesh
from tetra_convexify.core.optics.legend import bar_pixels, layout_legend
from tetra_convexify.core.optics.transfer import TransferFunction, suggest_density_scale
from tetra_convexify.sample_scenes.generators import make_sample


def test_render_legend(tmp_path):
    mesh = make_sample("blunt_fin")
    path = tmp_path / "fin.off"
    write_mesh(mesh, path)
    args = ["render", path, "--direction", 1, 0.8, -0.6, "--size", 160, 120, "--method", "nc"]
    cli(*args, "--out", tmp_path / "plain.exr")
    cli(*args, "--out", tmp_path / "legend.exr", "--legend")
    plain, leg = read_image(tmp_path / "plain.exr"), read_image(tmp_path / "legend.exr")
    field = next(iter(mesh.point_data))
    lo, hi = mesh.field_range(field)
    lay = layout_legend(160, 120, lo, hi, field)
    x0, y0, x1, y1 = lay.bar
    H = 120
    box = np.zeros((120, 160), bool)  # the legend's area (bar, ticks, labels, title), rows top first
    box[max(H - y1 - 2 * lay.font_px, 0):H - y0 + lay.font_px, max(x0 - 4 * lay.font_px, 0):] = True
    diff = np.abs(leg - plain).max(axis=2)
    assert diff[~box].max() < 1e-6 and diff[box].max() > 0.1
    tf = TransferFunction.preset("rainbow", lo, hi).scaled(suggest_density_scale(mesh.bounds))
    bar = bar_pixels(tf, lay, 0.1 * float(np.linalg.norm(mesh.bounds[1] - mesh.bounds[0])))
    got = leg[H - y1 + 1:H - y0 - 1, x0 + 1:x1 - 1][::-1]
    assert np.abs(got - bar[1:-1, 1:-1]).max() < 2e-3
