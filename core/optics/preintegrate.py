"""Pre-integration tables with lighting (paper, section 8).

A ray segment of world length l crosses a tet; the scalar goes linearly from s_f (front,
where the ray enters, nearer the eye) to s_b (back, where it leaves). With t in [0, 1] the
fraction of the way from front to back, S(t) = s_f + t (s_b - s_f) and the transmittance from
the front is T(t) = exp(-l int_0^t rho(S(u)) du). The table stores, per (s_f, s_b, l):

    tex0 = (A_r, A_g, A_b, tau)    A   = int_0^1 l kappa rho T dt          ambient colour
                                   tau = l int_0^1 rho dt                  optical density
    tex1 = (F_r, F_g, F_b, sf)     F   = int_0^1 l kappa rho T (1 - t) dt  diffuse, front weight
                                   sf  = int_0^1 l rho T (1 - t) dt        specular, front weight
    tex2 = (B_r, B_g, B_b, sb)     B   = int_0^1 l kappa rho T t dt        diffuse, back weight
                                   sb  = int_0^1 l rho T t dt              specular, back weight

(The paper writes kappa_f = t kappa with its t running from the back; here the weight of the
front gradient is 1 at the front, so F + B = A and sf + sb = 1 - exp(-tau).) The shader steps
1-8 then are ``core.lighting.shade_segment``:

    I_f = G_f.L, I_b = G_b.L                           (step 4)
    s   = sf + sb,  w = sf / s  (w = 1/2 where s = 0)  specular intensity and front weight
    G_spec.L = w I_f + (1 - w) I_b                     (step 5; dot products are linear)
    I_spec = s |G_spec.L|^p                            (step 6)
    alpha = 1 - exp(-tau)                              (step 7)
    rgb = k_a A + k_d (|I_f| F + |I_b| B) + k_s I_spec (white light, premultiplied; step 8)

Layout: float32 arrays of shape (nl, ns, ns, 4) indexed [l_index, sb_index, sf_index], so a
3D texture with width = s_f, height = s_b, depth = l' maps directly. Sampling is
endpoint-inclusive: sf_index i holds s = lo + i (hi - lo) / (ns - 1) (the same for s_b) and
l_index k holds l' = k / (nl - 1), with l' = 1 - 2^(-l / ref_length) (the last layer, l' = 1,
is evaluated at l = 20 ref_length, where every emission has saturated). A GPU with linear
filtering and clamp-to-edge reads the same values as ``lookup`` at texture coordinates

    u = x (ns - 1) / ns + 0.5 / ns,  x = (s - lo) / (hi - lo)  (s_f for u, s_b for v)
    w = l' (nl - 1) / nl + 0.5 / nl.

Construction: each (s_f, s_b) path is cut into cells of equal scalar width (``substeps``
cells per table spacing, one cell when s_f = s_b); in a cell rho is its exact mean (from the
antiderivative, so tau is exact) and kappa its midpoint value, and the attenuation and the
t-weights are integrated exactly inside the cell, so optically thick cells stay accurate.
All pairs with the same index distance and all l are one array operation.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .transfer import TransferFunction

L_SATURATED = 20.0  # the l' = 1 layer is evaluated at this many reference lengths


def l_prime(l, ref_length: float) -> np.ndarray:
    """l' = 1 - 2^(-l / ref_length) in [0, 1)."""
    return -np.expm1(-np.log(2.0) * np.asarray(l, dtype=np.float64) / ref_length)


def l_from_prime(lp, ref_length: float) -> np.ndarray:
    """Inverse of ``l_prime``; l' = 1 maps to ``L_SATURATED`` reference lengths."""
    lp = np.asarray(lp, dtype=np.float64)
    return np.minimum(-ref_length * np.log2(np.maximum(1.0 - lp, 1e-300)), L_SATURATED * ref_length)


def default_ref_length(points: np.ndarray, tets: np.ndarray) -> float:
    """Half the 99th percentile of the longest tet edge: a ray segment in a tet is never
    longer than the tet's longest edge, so nearly all segments fall in l' < 0.75."""
    p = points[tets]
    e = np.stack([np.linalg.norm(p[:, i] - p[:, j], axis=1) for i, j in ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))], axis=1)
    longest = e.max(axis=1)
    ref = 0.5 * float(np.percentile(longest, 99)) if len(longest) else 1.0
    return ref if ref > 0 else 1.0


@dataclass(frozen=True, eq=False)
class PreintegrationTable:
    tex0: np.ndarray  # (nl, ns, ns, 4) float32: ambient RGB, tau
    tex1: np.ndarray  # front-weighted diffuse RGB, front-weighted specular
    tex2: np.ndarray  # back-weighted diffuse RGB, back-weighted specular
    lo: float
    hi: float
    ref_length: float
    density_scale: float = 1.0

    @property
    def ns(self) -> int:
        return self.tex0.shape[1]

    @property
    def nl(self) -> int:
        return self.tex0.shape[0]

    @property
    def range(self):
        return (self.lo, self.hi)

    def texcoords(self, s_f, s_b, l):
        """GPU texture coordinates (u, v, w) in [0, 1] of a segment (clamp-to-edge sampling)."""
        ns, nl = self.ns, self.nl
        xf = np.clip((np.asarray(s_f, dtype=np.float64) - self.lo) / (self.hi - self.lo), 0, 1)
        xb = np.clip((np.asarray(s_b, dtype=np.float64) - self.lo) / (self.hi - self.lo), 0, 1)
        lp = l_prime(l, self.ref_length)
        return (xf * (ns - 1) / ns + 0.5 / ns, xb * (ns - 1) / ns + 0.5 / ns, lp * (nl - 1) / nl + 0.5 / nl)

    def lookup(self, s_f, s_b, l) -> np.ndarray:
        return lookup(self, s_f, s_b, l)


def lookup(table: PreintegrationTable, s_f, s_b, l) -> np.ndarray:
    """(N, 12) trilinear lookup (tex0 | tex1 | tex2), as GPU linear texture filtering does
    with the coordinates of ``texcoords``; scalars outside the range are clamped."""
    ns, nl = table.ns, table.nl
    s_f = np.asarray(s_f, dtype=np.float64).ravel()
    s_b = np.asarray(s_b, dtype=np.float64).ravel()
    l = np.asarray(l, dtype=np.float64).ravel()
    span = table.hi - table.lo
    fx = np.clip((s_f - table.lo) / span, 0, 1) * (ns - 1)
    fy = np.clip((s_b - table.lo) / span, 0, 1) * (ns - 1)
    fz = l_prime(np.maximum(l, 0), table.ref_length) * (nl - 1)
    ix = np.minimum(fx.astype(np.int64), ns - 2)
    iy = np.minimum(fy.astype(np.int64), ns - 2)
    iz = np.minimum(fz.astype(np.int64), nl - 2)
    ax, ay, az = fx - ix, fy - iy, fz - iz
    tab = _stacked(table).reshape(-1, 12)  # flat [l, sb, sf] rows: one take per corner
    base = (iz * ns + iy) * ns + ix
    out = np.zeros((len(s_f), 12), dtype=np.float32)  # float32 like the GPU's filtering
    ax, ay, az = ax.astype(np.float32), ay.astype(np.float32), az.astype(np.float32)
    for dz, wz in ((0, 1 - az), (1, az)):
        for dy, wy in ((0, 1 - ay), (1, ay)):
            for dx, wx in ((0, 1 - ax), (1, ax)):
                w = (wz * wy * wx)[:, None]
                out += w * np.take(tab, base + (dz * ns + dy) * ns + dx, axis=0)
    return out.astype(np.float64)


def _stacked(table: PreintegrationTable) -> np.ndarray:
    st = table.__dict__.get("_stack")
    if st is None:
        st = np.concatenate([table.tex0, table.tex1, table.tex2], axis=-1)
        object.__setattr__(table, "_stack", st)
    return st


def preintegrate(tf: TransferFunction, resolution=(128, 64), ref_length: float = 1.0,
                 density_scale: float = 1.0, substeps: int = 4) -> PreintegrationTable:
    """Build the three tables over tf.range; rho is tf's density times ``density_scale``."""
    ns, nl = (int(v) for v in resolution)
    if ns < 2 or nl < 2:
        raise ValueError(f"pre-integration resolution needs at least 2 x 2, got {resolution}")
    if not ref_length > 0:
        raise ValueError(f"ref_length must be > 0, got {ref_length}")
    if substeps < 1:
        raise ValueError("substeps must be >= 1")
    lo, hi = tf.range
    s = np.linspace(lo, hi, ns)
    lengths = l_from_prime(np.linspace(0.0, 1.0, nl), ref_length)  # (nl,)
    tex = np.zeros((3, nl, ns, ns, 4), dtype=np.float32)
    lengths32 = lengths.astype(np.float32)
    for d in range(ns):  # index distance |b - f|: all such pairs share one cell count
        n = 1 if d == 0 else d * substeps
        if d == 0:
            f = np.arange(ns)
            b = f
        else:
            f = np.concatenate([np.arange(ns - d), np.arange(d, ns)])
            b = np.concatenate([np.arange(d, ns), np.arange(ns - d)])
        h = 1.0 / n
        t0 = (np.arange(n) * h).astype(np.float32)  # cell starts in t
        smid = s[f][:, None] + (np.arange(n) * h + 0.5 * h)[None, :] * (s[b] - s[f])[:, None]  # (p, n)
        v = tf.evaluate(smid)  # (p, n, 4)
        kappa = v[..., :3].astype(np.float32)
        if d == 0:
            rho_h = v[..., 3] * (density_scale * h)
        else:  # exact mean density of each cell times h, from the antiderivative of rho
            edges = s[f][:, None] + (np.arange(n + 1) * h)[None, :] * (s[b] - s[f])[:, None]
            rho_h = np.diff(tf.antiderivative(edges), axis=1) * (density_scale / (s[b] - s[f]))[:, None]
        rho_h = rho_h.astype(np.float32)
        # float32 from here: (p, nl, n) is the big array; errors stay ~1e-6 of the values.
        y = rho_h[:, None, :] * lengths32[None, :, None]  # optical depth of each cell
        tau = y.sum(axis=2, dtype=np.float64)  # (p, nl)
        T = np.cumsum(y, axis=2)
        T -= y
        np.negative(T, out=T)
        np.exp(T, out=T)  # transmittance to the cell's front
        alpha = np.negative(y)
        np.expm1(alpha, out=alpha)
        np.negative(alpha, out=alpha)  # 1 - e^-y
        # t-weighted emission inside a cell, exactly: t0 alpha + h (alpha - y e^-y) / y. For
        # thin cells the difference cancels, but its absolute error (~1e-7 h) stays negligible.
        m = 1.0 - alpha  # e^-y
        m *= y
        np.subtract(alpha, m, out=m)
        np.maximum(y, np.float32(1e-30), out=y)
        m /= y
        del y
        m *= T
        m *= np.float32(h)
        a = np.multiply(T, alpha, out=alpha)  # visible fraction emitted in each cell
        del T
        back = m
        back += a * t0
        # Colour sums over cells: batched matmul over pairs, (p, nl, n) @ (p, n, 3).
        A = np.matmul(a, kappa)
        B = np.matmul(back, kappa)
        F = A - B
        sb = back.sum(axis=2)
        sf = a.sum(axis=2) - sb
        # Scatter into [l, b, f].
        tex[0, :, b, f, :3] = A
        tex[0, :, b, f, 3] = tau
        tex[1, :, b, f, :3] = F
        tex[1, :, b, f, 3] = sf
        tex[2, :, b, f, :3] = B
        tex[2, :, b, f, 3] = sb
    return PreintegrationTable(tex[0], tex[1], tex[2], lo, hi, float(ref_length), float(density_scale))


def integrate_segments(tf: TransferFunction, s_f, s_b, l, density_scale: float = 1.0, n_min: int = 1,
                       n_max: int = 256, ds_cells: int = 8, dtau: float = 0.3, order: int = 3,
                       spec_dots=None, exponent: float = 32.0, max_steps: int = 1_000_000) -> np.ndarray:
    """(N, 12) exact-model integrals of many segments, in the table's channel layout, without a
    table. Each segment is cut at the knots of the transfer function, so that on every piece
    kappa and rho are linear in t and the optical depth is an exact quadratic; each piece gets
    n uniform sub-steps (n large enough for at most ``dtau`` optical depth and 1/``ds_cells``
    of the scalar range per sub-step) integrated by Gauss-Legendre with ``order`` nodes. The
    reference renderer uses it.

    With ``spec_dots = (I_f, I_b)`` (signed G.L at front and back) a 13th column holds the exact
    specular integral int_0^1 l rho T |(1 - t) I_f + t I_b|^exponent dt, which the table's
    (sf, sb) channels approximate with one representative gradient."""
    s_f = np.asarray(s_f, dtype=np.float64).ravel()
    s_b = np.asarray(s_b, dtype=np.float64).ravel()
    l = np.maximum(np.asarray(l, dtype=np.float64).ravel(), 0.0)
    N = len(s_f)
    out = np.zeros((N, 12 if spec_dots is None else 13))
    if N == 0:
        return out
    ks = tf.knots
    smin, smax = np.minimum(s_f, s_b), np.maximum(s_f, s_b)
    first_knot = np.searchsorted(ks, smin, side="right")
    inner = np.maximum(np.searchsorted(ks, smax, side="left") - first_knot, 0)  # knots strictly inside
    inner[s_b == s_f] = 0
    # Memory bound: process about max_steps sub-steps (estimated by pieces) per pass.
    if N > 1 and int((inner + 1).sum()) * 4 > max_steps:
        step = max(1, int(N * max_steps / (4 * int((inner + 1).sum()))))
        for a in range(0, N, step):
            b = min(N, a + step)
            sd = None if spec_dots is None else (np.asarray(spec_dots[0]).ravel()[a:b], np.asarray(spec_dots[1]).ravel()[a:b])
            out[a:b] = integrate_segments(tf, s_f[a:b], s_b[a:b], l[a:b], density_scale, n_min, n_max, ds_cells,
                                          dtau, order, sd, exponent, max_steps)
        return out
    pc = _pieces(tf, s_f, s_b, l, first_knot, inner, density_scale)
    n = np.ceil(np.maximum(pc.length * pc.span * np.maximum(pc.rho_a, pc.rho_b) / dtau,
                           np.abs(pc.span * pc.ds) / (tf.range[1] - tf.range[0]) * ds_cells))
    n = np.clip(n, n_min, n_max).astype(np.int64)
    dots = None if spec_dots is None else tuple(np.asarray(d, dtype=np.float64).ravel() for d in spec_dots)
    acc, seg = _quadrature(pc, n, order, dots, exponent)
    sums = np.stack([np.bincount(seg, weights=acc[:, col], minlength=N) for col in range(9)], axis=1)
    # channel layout of the table (see the module docstring): front = total - back moments
    out[:, 0:3] = sums[:, 0:3]
    out[:, 3] = np.bincount(pc.segment, weights=pc.tau, minlength=N)
    out[:, 8:11] = sums[:, 4:7]
    out[:, 11] = sums[:, 7]
    out[:, 4:7] = sums[:, 0:3] - sums[:, 4:7]
    out[:, 7] = sums[:, 3] - sums[:, 7]
    if spec_dots is not None:
        out[:, 12] = sums[:, 8]
    return out


class _Pieces(NamedTuple):
    """Pieces of segments between transfer-function knots: kappa and rho are linear on each."""

    segment: np.ndarray  # (P,) segment of each piece
    t_start: np.ndarray  # (P,) t in [0, 1] along the segment where the piece starts
    span: np.ndarray     # (P,) length of the piece in t
    ds: np.ndarray       # (P,) s_b - s_f of its segment
    length: np.ndarray   # (P,) l of its segment
    value_a: np.ndarray  # (P, 4) transfer function at the piece's start
    value_b: np.ndarray  # (P, 4) and at its end
    rho_a: np.ndarray    # (P,) density at the start (times density_scale)
    rho_b: np.ndarray    # (P,) and at the end
    tau: np.ndarray      # (P,) the piece's optical depth (exact: rho is linear)
    tau_front: np.ndarray  # (P,) optical depth of the segment in front of the piece


def _pieces(tf, s_f, s_b, l, first_knot, inner, density_scale) -> _Pieces:
    """Cut every segment at the transfer function's knots strictly between s_f and s_b."""
    ks = tf.knots
    ds = s_b - s_f
    npc = inner + 1
    seg = np.repeat(np.arange(len(s_f)), npc)
    pstart = np.cumsum(npc) - npc
    j = np.arange(len(seg)) - pstart[seg]  # piece index within its segment
    ascending = ds[seg] > 0
    safe_ds = np.where(ds == 0, 1.0, ds)

    def knot_t(k):  # t of the k-th inner knot (1-based) of each piece's segment
        idx = np.where(ascending, first_knot[seg] + k - 1, first_knot[seg] + inner[seg] - k)
        return (ks[np.clip(idx, 0, len(ks) - 1)] - s_f[seg]) / safe_ds[seg]

    ta = np.where(j == 0, 0.0, knot_t(j))
    tb = np.where(j == inner[seg], 1.0, knot_t(j + 1))
    span = np.maximum(tb - ta, 0.0)
    va = tf.evaluate(s_f[seg] + ta * ds[seg])
    vb = tf.evaluate(s_f[seg] + tb * ds[seg])
    ra, rb = va[:, 3] * density_scale, vb[:, 3] * density_scale
    tau = l[seg] * span * 0.5 * (ra + rb)
    cum = np.cumsum(tau)
    tau_front = cum - tau - (cum - tau)[pstart][seg]
    return _Pieces(seg, ta, span, ds[seg], l[seg], va, vb, ra, rb, tau, tau_front)


def _quadrature(pc: _Pieces, n: np.ndarray, order: int, dots, exponent: float):
    """Gauss-Legendre over ``n`` uniform sub-steps of every piece: per sub-step the moments
    (int rho T c, int rho T, int t rho T c, int t rho T, specular) and the segment it belongs to."""
    sp = np.repeat(np.arange(len(pc.segment)), n)  # sub-step -> piece
    k = np.arange(len(sp)) - (np.cumsum(n) - n)[sp]
    h = (pc.span / n)[sp]
    xg, wg = np.polynomial.legendre.leggauss(order)
    xg, wg = 0.5 * (xg + 1.0), 0.5 * wg
    acc = np.zeros((len(sp), 9))
    seg = pc.segment[sp]
    if dots is not None:
        d_f, d_b = dots[0][seg], dots[1][seg]
    spn = np.where(pc.span > 0, pc.span, 1.0)[sp]
    dv = (pc.value_b - pc.value_a)[sp]
    va, ra, drho = pc.value_a[sp], pc.rho_a[sp], (pc.rho_b - pc.rho_a)[sp]
    length, tau0, ta = pc.length[sp], pc.tau_front[sp], pc.t_start[sp]
    for x, w in zip(xg, wg):  # a loop over the few quadrature nodes
        u = (k + x) * h  # distance in t from the piece start
        frac = (u / spn)[:, None]
        v = va + frac * dv
        rho = ra + frac[:, 0] * drho
        tau_t = tau0 + length * (u * ra + drho * u * u / (2 * spn))
        t = ta + u
        e = (w * h) * length * rho * np.exp(-tau_t)
        acc[:, 0:3] += e[:, None] * v[:, :3]
        acc[:, 3] += e
        acc[:, 4:7] += (e * t)[:, None] * v[:, :3]
        acc[:, 7] += e * t
        if dots is not None:
            acc[:, 8] += e * np.abs((1.0 - t) * d_f + t * d_b) ** exponent
    return acc, seg
