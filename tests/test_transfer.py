"""Transfer functions: piecewise linear evaluation, clamping, exact antiderivative, JSON, presets."""
import json

import numpy as np
import pytest

from tetra_convexify.core.optics.transfer import PRESETS, TransferFunction, suggest_density_scale

PTS = [[0.0, 0.0, 0.0, 1.0, 0.0], [2.0, 1.0, 0.5, 0.0, 4.0], [5.0, 0.2, 1.0, 0.3, 1.0]]


def manual(s, pts):
    """Piecewise linear interpolation written out by hand, clamped at the ends."""
    pts = np.asarray(pts, float)
    out = []
    for x in s:
        if x <= pts[0, 0]:
            out.append(pts[0, 1:])
            continue
        if x >= pts[-1, 0]:
            out.append(pts[-1, 1:])
            continue
        k = np.flatnonzero(pts[:, 0] <= x)[-1]
        a, b = pts[k], pts[k + 1]
        w = (x - a[0]) / (b[0] - a[0])
        out.append((1 - w) * a[1:] + w * b[1:])
    return np.array(out)


def test_evaluate_and_sample():
    tf = TransferFunction(PTS)
    assert tf.range == (0.0, 5.0)
    s = np.array([-1.0, 0.0, 0.7, 2.0, 3.3, 5.0, 9.0])
    np.testing.assert_allclose(tf.evaluate(s), manual(s, PTS))
    smp = tf.sample(11)
    assert smp.shape == (11, 4)
    np.testing.assert_allclose(smp, manual(np.linspace(0, 5, 11), PTS))
    # density_scale multiplies rho only
    tf2 = TransferFunction(PTS, density_scale=3.0)
    np.testing.assert_allclose(tf2.evaluate(s)[:, 3], 3 * manual(s, PTS)[:, 3])
    np.testing.assert_allclose(tf2.evaluate(s)[:, :3], manual(s, PTS)[:, :3])
    np.testing.assert_allclose(tf.scaled(2.0).density(s), 2 * tf.density(s))


def test_range_clamps_scalars_to_the_domain():
    """Outside ``range`` the value at the nearest end of the range is used, even if control
    points lie beyond it."""
    tf = TransferFunction(PTS, range=(1.0, 4.0))
    s = np.array([-3.0, 1.0, 2.5, 4.0, 7.0])
    want = manual(np.clip(s, 1.0, 4.0), PTS)
    np.testing.assert_allclose(tf.evaluate(s), want)


def test_antiderivative_is_exact():
    tf = TransferFunction(PTS, range=(0.5, 4.5), density_scale=1.5)
    s = np.linspace(-2, 7, 37)
    # brute force: fine midpoint integration of rho(clip(u)) from lo = 0.5
    u = np.linspace(0.5, 7, 650001)
    mid = 0.5 * (u[1:] + u[:-1])
    cum = np.concatenate([[0], np.cumsum(tf.density(mid) * np.diff(u))])
    want = np.interp(s, u, cum)
    below = s < 0.5
    want[below] = -(0.5 - s[below]) * tf.density(0.5)
    np.testing.assert_allclose(tf.antiderivative(s), want, atol=1e-8)


def test_max_density_against_dense_sampling():
    pts = [[i / 10, 0.5, 0.5, 0.5, d] for i, d in enumerate([0, 3, 1, 5, 2, 2, 7, 0, 1, 4, 0.5])]
    tf = TransferFunction(pts)
    rng = np.random.default_rng(0)
    a, b = rng.uniform(-0.2, 1.2, 300), rng.uniform(-0.2, 1.2, 300)
    got = tf.max_density(a, b)
    for x, y, g in zip(a, b, got):
        lo, hi = min(x, y), max(x, y)
        knots = np.arange(11) / 10
        dense = tf.density(np.concatenate([np.linspace(lo, hi, 4001), knots[(knots >= lo) & (knots <= hi)]]))
        assert g == pytest.approx(dense.max(), abs=1e-9)


def test_json_roundtrip(tmp_path):
    tf = TransferFunction(PTS, range=(0.0, 4.0), density_scale=2.0)
    p = tmp_path / "tf.json"
    tf.to_json(p)
    for src in (p, str(p), json.loads(p.read_text()), p.read_text()):
        back = TransferFunction.from_json(src)
        assert back.range == (0.0, 4.0) and back.density_scale == 2.0
        np.testing.assert_allclose(back.sample(17), tf.sample(17))
    # the documented minimal form
    d = TransferFunction.from_json({"range": [0, 1], "points": [[0, 1, 0, 0, 0], [1, 0, 0, 1, 2]]})
    np.testing.assert_allclose(d.evaluate([0.25]), [[0.75, 0, 0.25, 0.5]])


@pytest.mark.parametrize("bad,msg", [
    ({"range": [0, 1]}, "points"),
    ({"points": [[0, 1, 1]]}, "s, r, g, b, density"),
    ({"points": [[0, 1, 1, 1, 1], [0, 0, 0, 0, 0]]}, "distinct"),
    ({"points": [[0, 1, 1, 1, -1], [1, 0, 0, 0, 0]]}, ">= 0"),
    ({"range": [1, 1], "points": [[0, 1, 1, 1, 1], [1, 0, 0, 0, 0]]}, "lo < hi"),
    ({"range": [0], "points": [[0, 1, 1, 1, 1], [1, 0, 0, 0, 0]]}, "range"),
])
def test_bad_json(bad, msg):
    with pytest.raises(ValueError, match=msg):
        TransferFunction.from_json(bad)


def test_bad_sources(tmp_path):
    with pytest.raises(FileNotFoundError):
        TransferFunction.from_json(tmp_path / "missing.json")
    (tmp_path / "x.json").write_text("{not json")
    with pytest.raises(ValueError, match="invalid"):
        TransferFunction.from_json(tmp_path / "x.json")


def test_presets():
    for name in ("rainbow", "cool-warm", "fire", "grey", "isosurface"):
        assert name in PRESETS
        tf = TransferFunction.preset(name, -2.0, 6.0, density=3.0)
        assert tf.range == (-2.0, 6.0)
        v = tf.sample(256)
        assert np.all(v >= 0) and np.all(v[:, :3] <= 1)
        assert tf.density(tf.knots).max() == pytest.approx(3.0 * max(p[4] for p in PRESETS[name]))
    with pytest.raises(ValueError, match="unknown transfer function preset"):
        TransferFunction.preset("nope", 0, 1)


def test_from_ramp_and_density_suggestion():
    tf = TransferFunction.from_ramp([0.0, 0.5, 1.0], [[1, 0, 0, 0], [0, 1, 0, 0.5], [0, 0, 1, 1]], 10, 20, max_density=4)
    np.testing.assert_allclose(tf.evaluate([10, 15, 17.5, 20]), [[1, 0, 0, 0], [0, 1, 0, 2], [0, 0.5, 0.5, 3], [0, 0, 1, 4]])
    assert suggest_density_scale([[0, 0, 0], [3, 4, 0]], optical_depth=5) == pytest.approx(1.0)


def test_extended_is_the_same_function_on_a_wider_range():
    tf = TransferFunction(PTS, range=(1.0, 4.0), density_scale=2.0)
    wide = tf.extended(-3.0, 9.0)
    assert wide.range == (-3.0, 9.0)
    s = np.linspace(-5, 11, 301)
    np.testing.assert_allclose(wide.evaluate(s), tf.evaluate(s))
    np.testing.assert_allclose(wide.antiderivative(s) - wide.antiderivative(1.0), tf.antiderivative(s), atol=1e-12)
    assert tf.extended(2.0, 3.0) is tf
