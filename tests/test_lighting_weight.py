"""The specular weight w of G_spec = w G_f + (1 - w) G_b: pre-integrated by default, or fixed."""
import numpy as np
import pytest

from tetra_convexify.core.optics.lighting import Light, shade_segment


def values(n, sf, sb):
    v = np.zeros((n, 12))
    v[:, 3] = 0.5          # tau
    v[:, 7], v[:, 11] = sf, sb  # specular front / back weights
    return v


def test_fixed_weight_against_hand_computed_highlight():
    rng = np.random.default_rng(3)
    I_f, I_b = rng.uniform(-1, 1, 50), rng.uniform(-1, 1, 50)
    v = values(50, 0.3, 0.1)
    for w in (0.0, 0.25, 1.0):
        light = Light(0.0, 0.0, 2.0, 8.0, None, weight=w)
        got = shade_segment(v, I_f, I_b, None, light)[:, 0]
        want = 2.0 * 0.4 * np.abs(w * I_f + (1 - w) * I_b) ** 8
        np.testing.assert_allclose(got, want, rtol=1e-12)
    # None: w = sf / (sf + sb) = 0.75 from the table
    auto = shade_segment(v, I_f, I_b, None, Light(0.0, 0.0, 2.0, 8.0))[:, 0]
    fixed = shade_segment(v, I_f, I_b, None, Light(0.0, 0.0, 2.0, 8.0, weight=0.75))[:, 0]
    np.testing.assert_allclose(auto, fixed, rtol=1e-12)


def test_weight_outside_unit_interval_is_refused():
    with pytest.raises(ValueError, match="weight w must be in"):
        Light(weight=1.5)
