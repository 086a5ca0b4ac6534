"""Standard colour maps with their published values, and colour-space interpolation.

Every map is defined as its source defines it: control points in sRGB-encoded display
values (0..1) and the colour space its source interpolates in (ParaView's ``ColorSpace``).
Blender's colour ramp holds scene-linear colours, interpolated linearly, with at most 32
elements, so a map enters the add-on in two steps, done once: (1) it is evaluated densely
in its own space and the sRGB values are decoded to linear with the IEC 61966-2-1 curve
(Blender's scene-linear space is Linear Rec.709, sRGB's primaries, so the transfer curve is
the whole conversion); (2) ``fit_ramp`` keeps the control points of the source and adds
points where linear interpolation in linear space strays most, until the map is within
``tol`` (in 8-bit sRGB steps) or the ramp is full. Writing sRGB values into a linear ramp
instead gives the familiar washed-out ("pastel") colours.

Sources (cited per map below): matplotlib's _cm_listed.py tables (colormap_data.py, copied
verbatim by tools/make_colormap_data.py) and ParaView's Remoting/Views/ColorMaps.json.
"""
from __future__ import annotations

import math

import numpy as np

from ..image_io import linear_to_srgb, srgb_to_linear

RAMP_LIMIT = 32  # Blender's ColorRamp holds at most 32 elements

# ---------------------------------------------------------------------------- colour spaces
# VTK's conversions (vtkMath::RGBToXYZ / XYZToLab), which ParaView's Lab and Diverging
# interpolation use: sRGB primaries, D65 white (0.9505, 1.0, 1.089).
_M = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]])
_MINV = np.linalg.inv(_M)
_WHITE = np.array([0.9505, 1.0, 1.089])


def _srgb_to_lin_unclipped(c):
    c = np.asarray(c, float)
    return np.where(c > 0.04045, ((c + 0.055) / 1.055) ** 2.4, c / 12.92)


def _lin_to_srgb_unclipped(c):
    c = np.asarray(c, float)
    return np.where(c > 0.0031308, 1.055 * np.abs(c) ** (1 / 2.4) * np.sign(c) - 0.055, 12.92 * c)


def srgb_to_lab(rgb):
    """(..., 3) sRGB -> CIE L*a*b*."""
    xyz = _srgb_to_lin_unclipped(rgb) @ _M.T / _WHITE
    f = np.where(xyz > 0.008856, np.cbrt(xyz), 7.787 * xyz + 16 / 116)
    return np.stack([116 * f[..., 1] - 16, 500 * (f[..., 0] - f[..., 1]), 200 * (f[..., 1] - f[..., 2])], -1)


def lab_to_srgb(lab):
    lab = np.asarray(lab, float)
    fy = (lab[..., 0] + 16) / 116
    f = np.stack([lab[..., 1] / 500 + fy, fy, fy - lab[..., 2] / 200], -1)
    xyz = np.where(f ** 3 > 0.008856, f ** 3, (f - 16 / 116) / 7.787) * _WHITE
    return np.clip(_lin_to_srgb_unclipped(xyz @ _MINV.T), 0.0, 1.0)


def lab_to_msh(lab):
    """Moreland's Msh (magnitude, saturation, hue) of L*a*b*."""
    lab = np.asarray(lab, float)
    M = np.linalg.norm(lab, axis=-1)
    s = np.where(M > 0, np.arccos(np.clip(lab[..., 0] / np.where(M > 0, M, 1), -1, 1)), 0.0)
    h = np.arctan2(lab[..., 2], lab[..., 1])
    return np.stack([M, s, h], -1)


def msh_to_lab(msh):
    msh = np.asarray(msh, float)
    M, s, h = msh[..., 0], msh[..., 1], msh[..., 2]
    return np.stack([M * np.cos(s), M * np.sin(s) * np.cos(h), M * np.sin(s) * np.sin(h)], -1)


def _adjust_hue(msh, unsat_m):
    M, s, h = msh
    if M >= unsat_m - 0.1:
        return h
    spin = s * math.sqrt(unsat_m ** 2 - M ** 2) / (M * math.sin(s))
    return h + spin if h > -math.pi / 3 else h - spin


def diverging(c1, c2, t):
    """Moreland's diverging interpolation (Diverging Color Maps for Scientific
    Visualization, ISVC 2009; vtkColorTransferFunction's Diverging space) between two sRGB
    colours at parameters t (k,) in [0, 1]: (k, 3) sRGB."""
    m1, m2 = lab_to_msh(srgb_to_lab(c1)), lab_to_msh(srgb_to_lab(c2))
    out = np.empty((len(t), 3))
    for k, tk in enumerate(np.asarray(t, float)):  # a handful of samples per segment
        a, b, u = m1.copy(), m2.copy(), tk
        if a[1] > 0.05 and b[1] > 0.05 and abs(a[2] - b[2]) > math.pi / 3:
            mid = np.array([max(a[0], b[0], 88.0), 0.0, 0.0])  # through white
            if u < 0.5:
                b, u = mid, 2 * u
            else:
                a, u = mid, 2 * u - 1
        if a[1] < 0.05 and b[1] > 0.05:
            a[2] = _adjust_hue(b, a[0])
        elif b[1] < 0.05 and a[1] > 0.05:
            b[2] = _adjust_hue(a, b[0])
        out[k] = lab_to_srgb(msh_to_lab((1 - u) * a + u * b))
    return out


def _rgb_to_hsv(c):
    import colorsys

    return np.array(colorsys.rgb_to_hsv(*c))


def _hsv_to_rgb(c):
    import colorsys

    return np.array(colorsys.hsv_to_rgb(*c))


def interpolate(xp, srgb, x, space: str = "RGB") -> np.ndarray:
    """(n, 3) sRGB of the piecewise map with control points ``xp`` (k,) increasing and
    ``srgb`` (k, 3), interpolated in ``space`` (ParaView's ColorSpace: RGB, Lab/CIELAB,
    Diverging, HSV, Step), evaluated at ``x`` (n,) (clamped to the ends)."""
    xp = np.asarray(xp, float)
    srgb = np.asarray(srgb, float)
    x = np.clip(np.asarray(x, float), xp[0], xp[-1])
    space = space.upper()
    if space == "STEP":
        i = np.clip(np.searchsorted(xp, x, side="right") - 1, 0, len(xp) - 1)
        return srgb[i].copy()
    if space == "RGB" or len(xp) == 1:
        return np.stack([np.interp(x, xp, srgb[:, c]) for c in range(3)], -1)
    j = np.clip(np.searchsorted(xp, x, side="right") - 1, 0, len(xp) - 2)
    h = xp[j + 1] - xp[j]
    t = np.where(h > 0, (x - xp[j]) / np.where(h > 0, h, 1), 0.0)
    out = np.empty((len(x), 3))
    for seg in np.unique(j):  # per segment between control points
        sel = j == seg
        a, b = srgb[seg], srgb[seg + 1]
        if space in ("LAB", "CIELAB"):
            la, lb = srgb_to_lab(a), srgb_to_lab(b)
            out[sel] = lab_to_srgb(la + t[sel, None] * (lb - la))
        elif space == "DIVERGING":
            out[sel] = diverging(a, b, t[sel])
        elif space == "HSV":
            ha, hb = _rgb_to_hsv(a), _rgb_to_hsv(b)
            if abs(hb[0] - ha[0]) > 0.5:  # the shorter way round (VTK's HSVWrap)
                hb[0] += -1.0 if hb[0] > ha[0] else 1.0
            for k, tk in zip(np.flatnonzero(sel), t[sel]):
                v = ha + tk * (hb - ha)
                v[0] %= 1.0
                out[k] = _hsv_to_rgb(v)
        else:
            raise ValueError(f"unknown colour space {space!r} (RGB, Lab, Diverging, HSV, Step)")
    return out


# ---------------------------------------------------------------------------- the maps
def _listed(name):
    from .colormap_data import TABLES

    t = np.array(TABLES[name], float)
    return np.linspace(0.0, 1.0, len(t)), t, "RGB"


# ParaView, Remoting/Views/ColorMaps.json: "Cool to Warm" (Moreland 2009; ColorSpace
# Diverging) and "Black-Body Radiation" (ColorSpace RGB).
_COOL_WARM = ([0.0, 0.5, 1.0], [[0.23137254902, 0.298039215686, 0.752941176471], [0.865, 0.865, 0.865],
                                [0.705882352941, 0.0156862745098, 0.149019607843]], "Diverging")
_BLACK_BODY = ([0.0, 0.4, 0.8, 1.0], [[0, 0, 0], [0.901960784314, 0, 0], [0.901960784314, 0.901960784314, 0],
                                      [1, 1, 1]], "RGB")
# ParaView's "Fast" (Francesca Samsel and Alan W. Scott; ParaView's default since 5.11),
# ColorSpace RGB, as in its Fast.json (reproduced in VTK's examples, ColorMapToLUT.py).
_FAST = ([0.0, 0.17159223942480895, 0.2984914818394138, 0.4321287371255907, 0.5, 0.5882260353170073,
          0.7061412605695164, 0.8476395308725272, 1.0],
         [[0.05639999999999999, 0.05639999999999999, 0.47], [0.24300000000000013, 0.4603500000000004, 0.81],
          [0.3568143826543521, 0.7450246485363142, 0.954367702893722], [0.6882, 0.93, 0.9179099999999999],
          [0.8994959551205902, 0.944646394975174, 0.7686567142818399],
          [0.957107977357604, 0.8338185108985666, 0.5089156299842102],
          [0.9275207599610714, 0.6214389091739178, 0.31535705838676426], [0.8, 0.3520000000000001, 0.15999999999999998],
          [0.59, 0.07670000000000013, 0.11947499999999994]], "RGB")
# ParaView's "Grayscale": black to white, linear in the (sRGB) stored values.
_GREY = ([0.0, 1.0], [[0, 0, 0], [1, 1, 1]], "RGB")

COLORMAPS = {
    "viridis": ("Viridis", "matplotlib's perceptually uniform default map", lambda: _listed("viridis")),
    "plasma": ("Plasma", "matplotlib, perceptually uniform, blue-red-yellow", lambda: _listed("plasma")),
    "inferno": ("Inferno", "matplotlib, perceptually uniform, black-red-yellow", lambda: _listed("inferno")),
    "magma": ("Magma", "matplotlib, perceptually uniform, black-purple-white", lambda: _listed("magma")),
    "cividis": ("Cividis", "matplotlib, for colour-vision deficiency", lambda: _listed("cividis")),
    "turbo": ("Turbo", "Google's improved rainbow (matplotlib's table)", lambda: _listed("turbo")),
    "cool_to_warm": ("Cool to Warm", "ParaView's diverging map (Moreland)", lambda: _COOL_WARM),
    "fast": ("Fast", "ParaView's default map (Samsel and Scott)", lambda: _FAST),
    "black_body": ("Black-Body Radiation", "ParaView's black-red-yellow-white", lambda: _BLACK_BODY),
    "grey": ("Grey", "ParaView's Grayscale, even steps in sRGB", lambda: _GREY),
}


def control_points(name: str):
    """(x (k,), sRGB (k, 3), colour space) of a map as its source defines it."""
    if name not in COLORMAPS:
        raise ValueError(f"unknown colour map {name!r}; choose one of {sorted(COLORMAPS)}")
    x, c, space = COLORMAPS[name][2]()
    return np.asarray(x, float), np.asarray(c, float), space


def sample_srgb(name: str, n: int = 1024):
    """(x (n,), sRGB (n, 3)) of a map on [0, 1] in its own interpolation."""
    xp, c, space = control_points(name)
    x = np.linspace(0.0, 1.0, n)
    return x, interpolate(xp, c, x, space)


def fit_ramp(x, linear_rgb, keep=None, max_points: int = RAMP_LIMIT, tol: float = 0.5, alpha=None):
    """Indices of the samples (x (n,), linear_rgb (n, 3)) that a linearly interpolating ramp
    keeps: both ends, the ``keep`` indices (the source's control points) while they fit, then
    greedily the sample where the ramp is worst (max over channels, in 8-bit sRGB steps;
    ``alpha`` (n,), if given, counts in steps of 1/255) until that is below ``tol`` or
    ``max_points`` are used. Returns (indices, max error)."""
    x = np.asarray(x, float)
    lin = np.asarray(linear_rgb, float)
    a = None if alpha is None else np.asarray(alpha, float)
    n = len(x)
    chosen = {0, n - 1}
    for k in (keep if keep is not None else []):
        if len(chosen) < max_points:
            chosen.add(int(k))
    ref = linear_to_srgb(lin) * 255

    def error(idx):
        xi = x[idx]
        approx = np.stack([np.interp(x, xi, lin[idx, c]) for c in range(3)], -1)
        e = np.abs(linear_to_srgb(approx) * 255 - ref).max(axis=1)
        if a is not None:
            e = np.maximum(e, 255 * np.abs(np.interp(x, xi, a[idx]) - a))
        return e

    while True:
        idx = np.array(sorted(chosen))
        err = error(idx)
        worst = int(np.argmax(err))
        if err[worst] <= tol or len(chosen) >= max_points or worst in chosen:
            return idx, float(err.max())
        chosen.add(worst)


def colormap_ramp(name: str, max_points: int = RAMP_LIMIT):
    """Ramp elements for a map: (positions (k,), scene-linear RGB (k, 3), max error in 8-bit
    sRGB steps against the map at its samples). Every element is a value of the source:
    listed maps choose among their 256 published entries; maps given by a few control
    points keep those and add points of their own interpolation."""
    xp, c, space = control_points(name)
    if len(xp) > max_points:  # a listed table: its entries are the samples
        x, srgb, keep = xp, c, None
    else:
        x = np.union1d(np.linspace(0.0, 1.0, 1024), xp)
        srgb = interpolate(xp, c, x, space)
        keep = np.searchsorted(x, xp)
        srgb[keep] = c  # exactly the published values
    lin = srgb_to_linear(srgb)
    idx, err = fit_ramp(x, lin, keep, max_points)
    return x[idx], lin[idx], err
