"""Colour maps, colour spaces, transfer-function files and legend ticks (pure Python).

Truths: matplotlib's own tables and Moreland's published cool-warm table (matplotlib's
_coolwarm_data, 33 samples from the paper) for the maps; the IEC 61966-2-1 sRGB curve
written out here; hand-written files for the parsers.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from tetra_convexify.core.optics import colormaps as C
from tetra_convexify.core.optics.legend import format_ticks, nice_ticks
from tetra_convexify.core.optics.tf_files import TFFileError, read_tf_file, write_tf_file
from tetra_convexify.core.optics.transfer import TransferFunction

from helpers import srgb_decode, srgb_encode

mpl_listed = pytest.importorskip("matplotlib._cm_listed")


@pytest.mark.parametrize("name", ["viridis", "plasma", "inferno", "magma", "cividis", "turbo"])
def test_listed_tables_are_matplotlibs(name):
    from tetra_convexify.core.optics.colormap_data import TABLES

    assert np.array_equal(np.array(TABLES[name]), np.array(getattr(mpl_listed, f"_{name}_data")))


@pytest.mark.parametrize("name", sorted(C.COLORMAPS))
def test_ramp_is_linear_and_close_to_the_map(name):
    pos, lin, err = C.colormap_ramp(name)
    assert 2 <= len(pos) <= C.RAMP_LIMIT and pos[0] == 0 and pos[-1] == 1 and np.all(np.diff(pos) > 0)
    # every ramp element is a published value, decoded to linear
    xp, srgb_pts, space = C.control_points(name)
    x, srgb = C.sample_srgb(name, 4097)
    if len(xp) > C.RAMP_LIMIT:  # listed maps: the entries themselves
        k = np.round(pos * 255).astype(int)
        assert np.allclose(pos, k / 255)
        assert np.allclose(lin, srgb_decode(srgb_pts[k]), atol=1e-12)
    else:  # control-point maps keep their control points exactly
        for xi, ci in zip(xp, srgb_pts):
            j = np.flatnonzero(np.isclose(pos, xi))
            assert len(j) == 1 and np.allclose(lin[j[0]], srgb_decode(ci), atol=1e-12)
    # the linear ramp, shown as sRGB, stays within the reported error of the dense map
    approx = np.stack([np.interp(x, pos, lin[:, c]) for c in range(3)], -1)
    dev = np.abs(srgb_encode(approx) - srgb).max() * 255
    assert err <= 2.5 and dev <= err + 1.0, (err, dev)
    # not the "pastel" mistake: sRGB values written as linear would be far off
    if name != "grey":
        naive = np.stack([np.interp(x, pos, srgb_encode(lin)[:, c]) for c in range(3)], -1)
        assert np.abs(srgb_encode(naive) - srgb).max() * 255 > 20


def test_diverging_reproduces_morelands_table():
    from matplotlib._cm import _coolwarm_data

    table = np.array([[v for _, v, _ in _coolwarm_data[c]] for c in ("red", "green", "blue")]).T
    t = np.array([x for x, _, _ in _coolwarm_data["red"]])
    got = C.diverging(table[0], table[-1], t)
    assert np.abs(got - table).max() * 255 < 0.1
    # ParaView's Cool to Warm (8-bit end colours, grey 0.865 midpoint) is within half a step
    xp, c, space = C.control_points("cool_to_warm")
    assert space == "Diverging"
    assert np.abs(C.interpolate(xp, c, t, space) - table).max() * 255 < 0.5


def test_lab_round_trip_and_white():
    rgb = np.random.default_rng(1).uniform(0, 1, (200, 3))
    assert np.abs(C.lab_to_srgb(C.srgb_to_lab(rgb)) - rgb).max() < 1e-9
    L = C.srgb_to_lab(np.array([1.0, 1.0, 1.0]))
    assert abs(L[0] - 100) < 0.05 and abs(L[1]) < 0.5 and abs(L[2]) < 0.5


def test_step_and_hsv_spaces():
    xp, c = [0.0, 0.5, 1.0], [[1, 0, 0], [0, 0, 1], [0, 1, 0]]
    s = C.interpolate(xp, c, [0.1, 0.49, 0.5, 0.99], "Step")
    assert np.array_equal(s, [[1, 0, 0], [1, 0, 0], [0, 0, 1], [0, 0, 1]])
    h = C.interpolate([0, 1], [[1, 0, 0], [0, 0, 1]], [0.5], "HSV")  # red -> blue the short way: magenta
    assert np.allclose(h, [[1, 0, 1]])


# ---------------------------------------------------------------------------- files
def test_ours_round_trip(tmp_path):
    tf = TransferFunction([[-2.0, 0.1, 0.2, 0.9, 0.0], [0.5, 0.8, 0.7, 0.1, 3.0], [4.0, 1.0, 0.0, 0.0, 1.5]], (-2.0, 4.0))
    p = tmp_path / "tf.json"
    tf.to_json(p)
    r = read_tf_file(p)
    assert r.range == (-2.0, 4.0) and r.density == pytest.approx(3.0) and r.fit_error == 0
    s = np.linspace(-2, 4, 301)
    assert np.allclose(r.transfer_function().evaluate(s), tf.evaluate(s), atol=1e-12)
    q = write_tf_file(tmp_path / "again.json", r, r.density)
    back = TransferFunction.from_json(q)
    assert np.allclose(back.evaluate(s), tf.evaluate(s), atol=1e-12)


def test_many_points_are_thinned_with_a_bound(tmp_path):
    s = np.linspace(0, 1, 200)
    pts = np.column_stack([s, s ** 2, np.sin(3 * s) ** 2, 1 - s, 2 + np.cos(5 * s)])
    p = tmp_path / "dense.json"
    p.write_text(json.dumps({"range": [0, 1], "points": pts.tolist()}))
    r = read_tf_file(p)
    assert len(r.positions) <= C.RAMP_LIMIT
    tf = TransferFunction(pts)
    got = r.transfer_function().evaluate(s)
    want = tf.evaluate(s)
    assert np.abs(srgb_encode(np.clip(got[:, :3], 0, 1)) - srgb_encode(want[:, :3])).max() * 255 <= r.fit_error + 1e-6
    assert np.abs(got[:, 3] / want[:, 3].max() - want[:, 3] / want[:, 3].max()).max() * 255 <= r.fit_error + 1e-6


def test_paraview_preset(tmp_path):
    preset = [{"Name": "Mine", "ColorSpace": "RGB",
               "RGBPoints": [10, 0.0, 0.0, 0.0, 15, 0.5, 0.25, 1.0, 30, 1.0, 1.0, 1.0],
               "Points": [10, 0.0, 0.5, 0.0, 30, 0.8, 0.5, 0.0]}]
    p = tmp_path / "pv.json"
    p.write_text(json.dumps(preset))
    r = read_tf_file(p)
    assert r.name == "Mine" and r.range == (10.0, 30.0) and r.density is None
    for x, col in ((10, [0, 0, 0]), (15, [0.5, 0.25, 1.0]), (30, [1, 1, 1])):
        j = np.flatnonzero(np.isclose(r.positions, (x - 10) / 20))
        assert len(j) == 1 and np.allclose(r.colors[j[0]], srgb_decode(col), atol=1e-12)
    j = np.flatnonzero(np.isclose(r.positions, 0.25))[0]
    assert r.alpha[j] == pytest.approx(0.2)  # opacity linear between its points
    assert r.fit_error <= 1.0


def test_paraview_cool_to_warm_file_matches_builtin(tmp_path):
    p = tmp_path / "cw.json"
    p.write_text(json.dumps({"ColorSpace": "Diverging", "Name": "Cool to Warm", "RGBPoints": [
        0, 0.23137254902, 0.298039215686, 0.752941176471, 0.5, 0.865, 0.865, 0.865,
        1, 0.705882352941, 0.0156862745098, 0.149019607843]}))
    r = read_tf_file(p)
    x, srgb = C.sample_srgb("cool_to_warm", 257)
    approx = np.stack([np.interp(x, r.positions, r.colors[:, c]) for c in range(3)], -1)
    assert np.abs(srgb_encode(approx) - srgb).max() * 255 <= r.fit_error + 0.5
    assert np.allclose(r.alpha, r.positions)  # no opacity points: ParaView's 0 -> 1 ramp


@pytest.mark.parametrize("text, msg", [
    ("{not json", "line 1"),
    ('{"RGBPoints": [0, 1, 1]}', "multiple of 4"),
    ('{"RGBPoints": [0, 1, 1, 1, 1, 0, 0, 0], "ColorSpace": "Luv"}', "ColorSpace"),
    ('{"RGBPoints": [0, 2, 1, 1, 1, 0, 0, 0]}', "[0, 1]"),
    ('{"RGBPoints": [1, 1, 1, 1, 0, 0, 0, 0]}', "decrease"),
    ('{"points": [[0, 1, 1, 1, -1]]}', ">= 0"),
    ('{"foo": 1}', "neither"),
])
def test_bad_files_say_why(tmp_path, text, msg):
    p = tmp_path / "bad.json"
    p.write_text(text)
    with pytest.raises(TFFileError, match="bad.json") as e:
        read_tf_file(p)
    assert msg in str(e.value)


def test_missing_file(tmp_path):
    with pytest.raises(TFFileError, match="not found"):
        read_tf_file(tmp_path / "none.json")


# ---------------------------------------------------------------------------- legend
@pytest.mark.parametrize("lo, hi, n", [(0, 1, 5), (-3.7, 12.2, 6), (273.15, 373.15, 5), (1e-6, 7e-6, 4),
                                       (-1e5, 3e5, 5), (0.0013, 0.0017, 5)])
def test_nice_ticks(lo, hi, n):
    t = nice_ticks(lo, hi, n)
    assert len(t) >= 2 and t.min() >= lo - 1e-12 and t.max() <= hi + 1e-12
    step = np.diff(t)
    assert np.allclose(step, step[0], rtol=1e-9)
    m = step[0] / 10 ** math.floor(math.log10(step[0]))
    assert any(abs(m - k) < 1e-6 for k in (1, 2, 2.5, 5))
    assert abs(len(t) - n) <= 3
    labels = format_ticks(t)
    assert len(set(labels)) == len(labels)  # distinct labels
    assert all(abs(float(s) - v) <= 1e-9 + abs(v) * 1e-2 for s, v in zip(labels, t))
