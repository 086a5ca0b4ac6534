"""Pre-integration tables and the exact segment integrator against brute-force ray integrals."""
import numpy as np
import pytest

from tetra_convexify.core.optics.lighting import Light, shade_segment
from tetra_convexify.core.optics.preintegrate import PreintegrationTable, default_ref_length, integrate_segments, l_from_prime, l_prime, lookup, preintegrate
from tetra_convexify.core.optics.transfer import TransferFunction

# A smooth function and one with thin dense shells (the case pre-integration exists for).
SMOOTH = TransferFunction([[0.0, 0.1, 0.2, 1.0, 0.2], [0.4, 0.2, 1.0, 0.4, 1.5], [0.7, 1.0, 0.9, 0.1, 0.6],
                           [1.0, 1.0, 0.1, 0.1, 2.0]], (0.0, 1.0))
SHELLS = TransferFunction([[0.0, 0.2, 0.2, 1.0, 0.05], [0.28, 0.2, 0.4, 1.0, 0.05], [0.3, 0.2, 1.0, 0.4, 8.0],
                           [0.32, 0.3, 1.0, 0.2, 0.05], [0.68, 1.0, 0.5, 0.1, 0.05], [0.7, 1.0, 0.3, 0.1, 8.0],
                           [0.72, 1.0, 0.2, 0.1, 0.05], [1.0, 1.0, 0.2, 0.1, 0.05]], (0.0, 1.0))
REF = 0.5


def brute(tf, s_f, s_b, l, n=40000):
    """(N, 12) ray integrals by the midpoint rule on n steps (independent of the module):
    A, tau | F, sf | B, sb with T the transmittance from the front, t from front to back."""
    out = np.zeros((len(s_f), 12))
    t = (np.arange(n) + 0.5) / n
    for i, (a, b, L) in enumerate(zip(s_f, s_b, l)):
        v = tf.evaluate(a + t * (b - a))
        rho = v[:, 3]
        step = L * rho / n
        tau_mid = np.cumsum(step) - 0.5 * step
        e = step * np.exp(-tau_mid)  # l rho T dt
        out[i, 0:3] = e @ v[:, :3]
        out[i, 3] = step.sum()
        out[i, 4:7] = (e * (1 - t)) @ v[:, :3]
        out[i, 7] = (e * (1 - t)).sum()
        out[i, 8:11] = (e * t) @ v[:, :3]
        out[i, 11] = (e * t).sum()
    return out


@pytest.fixture(scope="module")
def tables():
    return {name: preintegrate(tf, (128, 64), ref_length=REF) for name, tf in (("smooth", SMOOTH), ("shells", SHELLS))}


def test_layout_and_invariants(tables):
    tab = tables["smooth"]
    assert isinstance(tab, PreintegrationTable)
    for t in (tab.tex0, tab.tex1, tab.tex2):
        assert t.shape == (64, 128, 128, 4) and t.dtype == np.float32
    # l' = 0: nothing; F + B = A; sf + sb = 1 - exp(-tau); all non-negative.
    assert np.all(tab.tex0[0] == 0)
    np.testing.assert_allclose(tab.tex1[..., :3] + tab.tex2[..., :3], tab.tex0[..., :3], atol=2e-6)
    np.testing.assert_allclose(tab.tex1[..., 3] + tab.tex2[..., 3], -np.expm1(-tab.tex0[..., 3].astype(float)), atol=2e-5)
    assert min(t.min() for t in (tab.tex0, tab.tex1, tab.tex2)) >= -1e-6
    # Index order [l, sb, sf]: a segment from a clear scalar into a dense one emits at its back.
    s = np.linspace(0, 1, 128)
    assert tab.tex0[10, 127, 127, 3] > 0
    f, b = 10, 120  # front at s = 0.08, back at 0.94
    assert tab.tex2[20, b, f, 3] > tab.tex1[20, b, f, 3]  # density grows towards the back
    assert tab.tex1[20, f, b, 3] > tab.tex2[20, f, b, 3]  # and the reverse segment
    assert s[f] < s[b]


def test_table_grid_values_match_brute_force(tables):
    """At the table's own sample points the stored values are the ray integral: max abs error
    1e-3 for the smooth function (values up to ~1) and 6e-3 on colour/specular for thin dense
    shells (optical depth per fine cell up to ~15 there); tau relative error 1e-5 (float32)."""
    rng = np.random.default_rng(1)
    s = np.linspace(0, 1, 128)
    lg = l_from_prime(np.linspace(0, 1, 64), REF)
    for name, tf, bound, rtol in (("smooth", SMOOTH, 1e-3, 1e-5), ("shells", SHELLS, 6e-3, 1e-5)):
        tab = tables[name]
        i, j, k = rng.integers(0, 128, 150), rng.integers(0, 128, 150), rng.integers(0, 64, 150)
        k[:10] = 63  # the saturated layer too
        i[:5] = j[:5]  # constant segments
        got = np.concatenate([tab.tex0, tab.tex1, tab.tex2], axis=-1)[k, j, i]
        want = brute(tf, s[i], s[j], lg[k])
        col = [0, 1, 2, 4, 5, 6, 7, 8, 9, 10, 11]
        assert np.abs(got[:, col] - want[:, col]).max() < bound, name
        np.testing.assert_allclose(got[:, 3], want[:, 3], rtol=rtol, atol=1e-6)


def test_lookup_between_samples_smooth(tables):
    """Trilinear lookup at random (s_f, s_b, l) against brute force, smooth function,
    segments up to 4 reference lengths: max abs error 1e-2, mean 5e-4."""
    rng = np.random.default_rng(2)
    n = 200
    s_f, s_b, l = rng.uniform(0, 1, n), rng.uniform(0, 1, n), rng.uniform(0, 4 * REF, n)
    got = lookup(tables["smooth"], s_f, s_b, l)
    want = brute(SMOOTH, s_f, s_b, l)
    err = np.abs(got - want)
    err[:, 3] /= np.maximum(1.0, want[:, 3])  # tau: relative where large
    assert err.max() < 1e-2
    assert err.mean() < 5e-4


def test_integrate_segments_matches_brute_force():
    """The reference renderer's integrator (no table, pieces between the function's knots):
    max abs error 1e-5 for both functions, long segments included; tau to 1e-6 relative."""
    rng = np.random.default_rng(3)
    for tf, bound in ((SMOOTH, 1e-5), (SHELLS, 1e-5)):
        n = 150
        s_f, s_b, l = rng.uniform(-0.1, 1.1, n), rng.uniform(-0.1, 1.1, n), rng.uniform(0, 3.0, n)
        s_b[:5] = s_f[:5]
        s_b[5:10] = s_f[5:10] + 1e-12
        got = integrate_segments(tf, s_f, s_b, l)
        want = brute(tf, s_f, s_b, l)
        col = [0, 1, 2, 4, 5, 6, 7, 8, 9, 10, 11]
        assert np.abs(got[:, col] - want[:, col]).max() < bound
        np.testing.assert_allclose(got[:, 3], want[:, 3], rtol=1e-6, atol=1e-9)


def test_constant_function_closed_form():
    """kappa, rho constant: A = kappa (1 - e^-y), B = kappa (1 - e^-y (1 + y)) / y, y = rho l."""
    tf = TransferFunction([[0, 0.3, 0.6, 0.9, 2.0], [1, 0.3, 0.6, 0.9, 2.0]])
    tab = preintegrate(tf, (16, 16), ref_length=1.0)
    lg = l_from_prime(np.linspace(0, 1, 16), 1.0)[1:]
    y = 2.0 * lg
    A = 1 - np.exp(-y)
    B = (1 - np.exp(-y) * (1 + y)) / y
    for (f, b) in ((0, 0), (3, 12), (15, 2)):
        np.testing.assert_allclose(tab.tex0[1:, b, f, 3], y, rtol=1e-5)
        np.testing.assert_allclose(tab.tex0[1:, b, f, 0], 0.3 * A, rtol=1e-5, atol=1e-7)
        np.testing.assert_allclose(tab.tex2[1:, b, f, 3], B, rtol=1e-4, atol=1e-7)
        np.testing.assert_allclose(tab.tex1[1:, b, f, 2], 0.9 * (A - B), rtol=1e-4, atol=1e-7)
    got = integrate_segments(tf, np.full(15, 0.2), np.full(15, 0.7), lg)
    np.testing.assert_allclose(got[:, 11], B, rtol=1e-6)


def test_lookup_follows_gpu_texture_convention(tables):
    """At texel centres the lookup returns the texel; ``texcoords`` put s = lo, hi and l' = 0
    on the first / last texel centres (GPU linear filtering, clamp to edge)."""
    tab = tables["smooth"]
    s = np.linspace(0, 1, 128)
    lg = l_from_prime(np.linspace(0, 1, 64), REF)
    f, b, k = np.array([0, 5, 127, 64]), np.array([127, 9, 0, 64]), np.array([0, 7, 62, 40])
    got = lookup(tab, s[f], s[b], lg[k])
    np.testing.assert_allclose(got[:, :4], tab.tex0[k, b, f], rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(got[:, 8:], tab.tex2[k, b, f], rtol=1e-5, atol=1e-7)
    u, v, w = tab.texcoords(np.array([0.0, 1.0, -5.0]), np.array([1.0, 0.0, 9.0]), np.array([0.0, 1e9, 0.0]))
    np.testing.assert_allclose(u, [0.5 / 128, 1 - 0.5 / 128, 0.5 / 128])
    np.testing.assert_allclose(v, [1 - 0.5 / 128, 0.5 / 128, 1 - 0.5 / 128])
    np.testing.assert_allclose(w, [0.5 / 64, 1 - 0.5 / 64, 0.5 / 64])
    # Emulated GPU filtering from the texture coordinates gives the same as lookup.
    rng = np.random.default_rng(4)
    sf, sb, l = rng.uniform(0, 1, 50), rng.uniform(0, 1, 50), rng.uniform(0, 2, 50)
    u, v, w = tab.texcoords(sf, sb, l)
    x, y, z = u * 128 - 0.5, v * 128 - 0.5, w * 64 - 0.5  # texel space, centres at integers
    x0, y0, z0 = np.floor(x).astype(int), np.floor(y).astype(int), np.floor(z).astype(int)
    acc = 0
    for dz in (0, 1):
        for dy in (0, 1):
            for dx in (0, 1):
                wt = (np.where(dx, x - x0, 1 - (x - x0)) * np.where(dy, y - y0, 1 - (y - y0)) * np.where(dz, z - z0, 1 - (z - z0)))
                acc = acc + wt[:, None] * tab.tex0[np.clip(z0 + dz, 0, 63), np.clip(y0 + dy, 0, 127), np.clip(x0 + dx, 0, 127)]
    np.testing.assert_allclose(lookup(tab, sf, sb, l)[:, :4], acc, rtol=1e-6, atol=1e-7)


def test_l_prime_roundtrip_and_ref_length():
    l = np.array([0.0, 0.1, 1.0, 3.0])
    np.testing.assert_allclose(l_from_prime(l_prime(l, 0.7), 0.7), l, atol=1e-12)
    np.testing.assert_allclose(l_prime(0.7, 0.7), 0.5)
    pts = np.array([[0, 0, 0], [2, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    assert default_ref_length(pts, np.array([[0, 1, 2, 3]])) == pytest.approx(0.5 * np.sqrt(5))


def test_shade_segment_terms():
    """Unlit = ambient table colour; diffuse uses |I|; specular = k_s s |w I_f + (1-w) I_b|^p."""
    v = np.array([[0.2, 0.3, 0.4, 1.0, 0.1, 0.1, 0.1, 0.4, 0.1, 0.2, 0.3, 0.2]])
    out = shade_segment(v, np.array([0.5]), np.array([-1.0]), None, Light())
    np.testing.assert_allclose(out[0], [0.2, 0.3, 0.4, 1 - np.exp(-1)])
    out = shade_segment(v, np.array([0.5]), np.array([-1.0]), None, Light(0.0, 1.0, 0.0))
    np.testing.assert_allclose(out[0, :3], [0.5 * 0.1 + 0.1, 0.5 * 0.1 + 0.2, 0.5 * 0.1 + 0.3])
    out = shade_segment(v, np.array([0.5]), np.array([-1.0]), None, Light(0.0, 0.0, 2.0, 3.0))
    s, w = 0.6, 0.4 / 0.6
    np.testing.assert_allclose(out[0, :3], 2.0 * s * abs(w * 0.5 - (1 - w) * 1.0) ** 3, atol=1e-12)
    out = shade_segment(v, np.array([0.5]), np.array([1.0]), None, Light(0.0, 0.0, 2.0, 3.0))
    np.testing.assert_allclose(out[0, :3], 2.0 * s * (w * 0.5 + (1 - w)) ** 3)


def test_bad_input():
    with pytest.raises(ValueError, match="resolution"):
        preintegrate(SMOOTH, (1, 64))
    with pytest.raises(ValueError, match="ref_length"):
        preintegrate(SMOOTH, (8, 8), ref_length=0)
