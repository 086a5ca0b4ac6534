"""Transfer functions: colour kappa (RGB) and density rho per scalar value.

The optical model is the volume density model (paper, section 2 and 8): along a ray the
extinction is rho(S) and the emission kappa(S) rho(S). A transfer function is piecewise
linear between control points ``[s, r, g, b, density]`` in data units; density is per
world unit and is multiplied by ``density_scale``.

Domain convention (shared by the pre-integration table and the GPU, whose 3D texture is
clamped to its edge): the function is defined on ``range = (lo, hi)`` and a scalar outside
it is clamped to it, ``f(s) = f(clip(s, lo, hi))``. Control points outside the range only
shape the values inside it.

JSON: ``{"range": [lo, hi], "points": [[s, r, g, b, density], ...], "density_scale": 1}``
(``range`` defaults to the span of the points, ``density_scale`` to 1).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np


class TransferFunction:
    """Piecewise linear (r, g, b, rho) of the scalar, clamped to ``range``."""

    def __init__(self, points, range=None, density_scale: float = 1.0, name: str = ""):
        pts = np.array(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 5 or len(pts) == 0:
            raise ValueError(f"transfer function points must be a non-empty list of [s, r, g, b, density], got shape {pts.shape}")
        if not np.all(np.isfinite(pts)):
            raise ValueError("transfer function points contain NaN or infinite values")
        pts = pts[np.argsort(pts[:, 0], kind="stable")]
        if np.any(np.diff(pts[:, 0]) <= 0):
            raise ValueError("transfer function control points need distinct scalar values s")
        if np.any(pts[:, 1:] < 0):
            raise ValueError("transfer function colours and densities must be >= 0")
        if range is None:
            range = (pts[0, 0], pts[-1, 0])
        lo, hi = (float(v) for v in range)
        if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
            raise ValueError(f"transfer function range must be finite with lo < hi, got {range!r}")
        density_scale = float(density_scale)
        if not (np.isfinite(density_scale) and density_scale >= 0):
            raise ValueError(f"density_scale must be finite and >= 0, got {density_scale}")
        self.points = pts
        self.range = (lo, hi)
        self.density_scale = density_scale
        self.name = name
        # Knots: the control points inside the range plus both ends; between knots every
        # channel is linear, which makes the density's antiderivative exact (piecewise quadratic).
        inside = pts[(pts[:, 0] > lo) & (pts[:, 0] < hi), 0]
        ks = np.concatenate([[lo], inside, [hi]])
        kv = np.stack([np.interp(ks, pts[:, 0], pts[:, c]) for c in range_(1, 5)], axis=1)
        kv[:, 3] *= density_scale
        self._ks = ks
        self._kv = kv
        rho = kv[:, 3]
        self._cum = np.concatenate([[0.0], np.cumsum(0.5 * (rho[1:] + rho[:-1]) * np.diff(ks))])

    # ---- evaluation --------------------------------------------------------
    @property
    def knots(self) -> np.ndarray:
        """(K,) scalar values where the function may bend (lo and hi included)."""
        return self._ks

    def evaluate(self, s) -> np.ndarray:
        """(..., 4) of (r, g, b, rho) at scalar values s (rho includes density_scale)."""
        s = np.clip(np.asarray(s, dtype=np.float64), *self.range)
        return np.stack([np.interp(s, self._ks, self._kv[:, c]) for c in range(4)], axis=-1)

    def density(self, s) -> np.ndarray:
        s = np.clip(np.asarray(s, dtype=np.float64), *self.range)
        return np.interp(s, self._ks, self._kv[:, 3])

    def sample(self, n: int) -> np.ndarray:
        """(n, 4) of (r, g, b, rho) at ``linspace(lo, hi, n)``."""
        if n < 2:
            raise ValueError(f"sample needs n >= 2, got {n}")
        return self.evaluate(np.linspace(*self.range, n))

    def antiderivative(self, s) -> np.ndarray:
        """R(s) = integral from lo to s of rho(clip(u)) du, exact (rho is piecewise linear);
        beyond the range rho is the clamped end value, so R continues linearly."""
        s = np.asarray(s, dtype=np.float64)
        lo, hi = self.range
        ks, rho = self._ks, self._kv[:, 3]
        c = np.clip(s, lo, hi)
        j = np.clip(np.searchsorted(ks, c, side="right") - 1, 0, len(ks) - 2)
        x = c - ks[j]
        h = ks[j + 1] - ks[j]
        r = self._cum[j] + rho[j] * x + (rho[j + 1] - rho[j]) * x * x / (2.0 * h)
        return r + rho[0] * np.minimum(s - lo, 0.0) + rho[-1] * np.maximum(s - hi, 0.0)

    def max_density(self, s0, s1) -> np.ndarray:
        """Max of rho over each closed interval between s0 and s1 (elementwise, either order)."""
        a = np.clip(np.minimum(s0, s1), *self.range)
        b = np.clip(np.maximum(s0, s1), *self.range)
        ends = np.maximum(self.density(a), self.density(b))
        rho = self._kv[:, 3]
        if len(rho) <= 2:
            return ends
        # Range max over the knots strictly inside [a, b] through a sparse table (log K levels).
        levels = [rho]
        while 2 ** len(levels) <= len(rho):
            prev, w = levels[-1], 2 ** (len(levels) - 1)
            levels.append(np.maximum(prev[:-w], prev[w:]))
        i0 = np.searchsorted(self._ks, a, side="right")
        i1 = np.searchsorted(self._ks, b, side="left")  # knots i0..i1-1 lie inside
        cnt = i1 - i0
        has = cnt > 0
        out = ends.copy()
        if np.any(has):
            k = np.floor(np.log2(np.maximum(cnt[has], 1))).astype(np.int64)
            lo_i, hi_i = i0[has], i1[has] - (1 << k)
            inner = np.empty(len(k))
            for lev in np.unique(k):  # a handful of levels
                sel = k == lev
                inner[sel] = np.maximum(levels[lev][lo_i[sel]], levels[lev][hi_i[sel]])
            out[has] = np.maximum(ends[has], inner)
        return out

    def scaled(self, factor: float) -> "TransferFunction":
        """The same function with density multiplied by ``factor``."""
        return TransferFunction(self.points, self.range, self.density_scale * float(factor), self.name)

    def extended(self, lo: float, hi: float) -> "TransferFunction":
        """The same function on the range [min(lo, lo0), max(hi, hi0)]: beyond the old range
        the values stay the old end values, so nothing changes except that a table built over
        the wider range no longer clamps scalars (data) that lie outside the old range."""
        olo, ohi = self.range
        nlo, nhi = min(float(lo), olo), max(float(hi), ohi)
        if (nlo, nhi) == (olo, ohi):
            return self
        vals = np.stack([np.interp(self._ks, self.points[:, 0], self.points[:, c]) for c in range(1, 5)], axis=1)
        return TransferFunction(np.column_stack([self._ks, vals]), (nlo, nhi), self.density_scale, self.name)

    def with_range(self, lo: float, hi: float) -> "TransferFunction":
        """Control points mapped linearly from the current range onto [lo, hi]."""
        olo, ohi = self.range
        pts = self.points.copy()
        pts[:, 0] = lo + (pts[:, 0] - olo) * (hi - lo) / (ohi - olo)
        return TransferFunction(pts, (lo, hi), self.density_scale, self.name)

    # ---- construction ------------------------------------------------------
    def to_dict(self) -> dict:
        return {"range": list(self.range), "points": self.points.tolist(), "density_scale": self.density_scale}

    def to_json(self, path) -> None:
        Path(path).write_text(json.dumps(self.to_dict(), indent=1))

    @classmethod
    def from_json(cls, src) -> "TransferFunction":
        """From a dict, a JSON string or a path to a JSON file."""
        if isinstance(src, dict):
            d, name = src, ""
        else:
            text = str(src)
            p = Path(text)
            if not text.lstrip().startswith("{"):
                if not p.is_file():
                    raise FileNotFoundError(f"transfer function file not found: {p}")
                text, name = p.read_text(), p.stem
            else:
                name = ""
            try:
                d = json.loads(text)
            except json.JSONDecodeError as e:
                raise ValueError(f"transfer function JSON is invalid: {e}") from None
        if not isinstance(d, dict) or "points" not in d:
            raise ValueError('transfer function JSON needs {"range": [lo, hi], "points": [[s, r, g, b, density], ...]}')
        rng = d.get("range")
        if rng is not None and (not isinstance(rng, (list, tuple)) or len(rng) != 2):
            raise ValueError(f'transfer function "range" must be [lo, hi], got {rng!r}')
        return cls(d["points"], rng, d.get("density_scale", 1.0), name)

    @classmethod
    def from_ramp(cls, positions, colors, lo: float, hi: float, max_density: float = 1.0) -> "TransferFunction":
        """From a colour ramp (e.g. Blender's): positions in [0, 1], linear RGBA colours;
        density = alpha * max_density. Sample non-linear ramps densely before calling."""
        pos = np.asarray(positions, dtype=np.float64)
        col = np.asarray(colors, dtype=np.float64)
        if col.ndim != 2 or col.shape[1] != 4 or len(col) != len(pos):
            raise ValueError("from_ramp needs one RGBA colour per position")
        pos, keep = np.unique(pos, return_index=True)
        col = col[keep]
        s = lo + np.clip(pos, 0, 1) * (hi - lo)
        pts = np.column_stack([s, col[:, :3], col[:, 3] * max_density])
        if len(pts) == 1:
            pts = np.vstack([pts, pts])
            pts[0, 0], pts[1, 0] = lo, hi
        return cls(pts, (lo, hi), 1.0, "ramp")

    @classmethod
    def preset(cls, name: str, lo: float, hi: float, density: float = 1.0) -> "TransferFunction":
        """A named preset over [lo, hi]; ``density`` is the peak density per world unit
        (see ``suggest_density_scale``)."""
        if name not in PRESETS:
            raise ValueError(f"unknown transfer function preset {name!r}; choose one of {sorted(PRESETS)}")
        if not lo < hi:
            raise ValueError(f"preset range needs lo < hi, got ({lo}, {hi})")
        pts = np.array(PRESETS[name], dtype=np.float64)
        pts[:, 0] = lo + pts[:, 0] * (hi - lo)
        pts[:, 4] *= density
        return cls(pts, (lo, hi), 1.0, name)

    def __repr__(self):
        return f"TransferFunction({self.name or 'custom'}, range={self.range}, {len(self.points)} points, density_scale={self.density_scale})"


range_ = range  # the builtin, shadowed by the ``range`` argument inside __init__

# Presets on x in [0, 1]: [x, r, g, b, density (relative)], linear RGB.
PRESETS = {
    "rainbow": [[0.0, 0.0, 0.0, 1.0, 0.05], [0.25, 0.0, 1.0, 1.0, 0.3], [0.5, 0.0, 1.0, 0.0, 0.55],
                [0.75, 1.0, 1.0, 0.0, 0.8], [1.0, 1.0, 0.0, 0.0, 1.0]],
    "cool-warm": [[0.0, 0.230, 0.299, 0.754, 1.0], [0.5, 0.865, 0.865, 0.865, 0.1], [1.0, 0.706, 0.016, 0.150, 1.0]],
    "fire": [[0.0, 0.0, 0.0, 0.0, 0.0], [0.35, 0.8, 0.05, 0.0, 0.3], [0.7, 1.0, 0.7, 0.0, 0.7], [1.0, 1.0, 1.0, 0.9, 1.0]],
    "grey": [[0.0, 0.0, 0.0, 0.0, 0.0], [1.0, 1.0, 1.0, 1.0, 1.0]],
    # Three thin, dense shells (x = 0.25, 0.5, 0.75) in an almost clear volume.
    "isosurface": [[0.0, 0.2, 0.2, 1.0, 0.0], [0.23, 0.2, 0.4, 1.0, 0.0], [0.25, 0.2, 0.4, 1.0, 20.0], [0.27, 0.2, 0.6, 1.0, 0.0],
                   [0.48, 0.2, 1.0, 0.2, 0.0], [0.5, 0.2, 1.0, 0.2, 20.0], [0.52, 0.4, 1.0, 0.2, 0.0],
                   [0.73, 1.0, 0.4, 0.1, 0.0], [0.75, 1.0, 0.3, 0.1, 20.0], [0.77, 1.0, 0.2, 0.1, 0.0], [1.0, 1.0, 0.2, 0.1, 0.0]],
}


def suggest_density_scale(bounds, optical_depth: float = 4.0) -> float:
    """Density factor for presets (peak density 1) such that a ray crossing the whole
    bounding box diagonal at peak density has optical depth ``optical_depth``."""
    b = np.asarray(bounds, dtype=np.float64)
    diag = float(np.linalg.norm(b[1] - b[0]))
    if not diag > 0:
        raise ValueError("bounds have zero extent")
    return optical_depth / diag


def load_transfer_function(spec: str, lo: float, hi: float) -> TransferFunction:
    """A preset name or a JSON file (the CLI's ``--tf``); a file without "range" gets [lo, hi]."""
    if spec in PRESETS:
        return TransferFunction.preset(spec, lo, hi)
    tf = TransferFunction.from_json(spec)
    return tf
