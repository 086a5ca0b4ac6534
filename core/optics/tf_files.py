"""Transfer-function files: the CLI's JSON and ParaView's colour-map presets, as ramps.

A ``Ramp`` is what a Blender colour ramp holds for the add-on: positions in [0, 1] over a
scalar range, scene-linear RGB, alpha = density relative to ``density`` (the peak density
per world unit). Both formats are read into one, and ours is written from one.

- Ours (``core.optics.transfer``): ``{"range": [lo, hi], "points": [[s, r, g, b, density],
  ...], "density_scale": f}``, colours scene-linear, density per world unit (times
  density_scale).
- ParaView (Save/Import preset, ``ColorMaps.json``): a list of presets or one preset with
  ``RGBPoints`` [x, r, g, b, ...] (display sRGB values, interpolated in ``ColorSpace``:
  RGB, Lab/CIELAB, Diverging, HSV, Step), optional ``Points`` [x, opacity, midpoint,
  sharpness, ...] (opacity in [0, 1], midpoint/sharpness must be the defaults 0.5/0 here)
  and ``Name``. Opacity becomes alpha (density relative to the object's Density); without
  ``Points`` opacity rises linearly from 0 to 1 over the range, as ParaView's default.

More points than a ramp holds (32) are thinned by ``colormaps.fit_ramp`` with the error
reported in 8-bit sRGB steps.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..image_io import srgb_to_linear
from .colormaps import RAMP_LIMIT, fit_ramp, interpolate
from .transfer import TransferFunction


class TFFileError(ValueError):
    """A transfer-function file that cannot be used; the message names the file and why."""


@dataclass
class Ramp:
    positions: np.ndarray  # (k,) in [0, 1], increasing
    colors: np.ndarray     # (k, 3) scene-linear RGB
    alpha: np.ndarray      # (k,) density / density, in [0, 1]
    range: tuple           # (lo, hi) scalar range of positions 0 and 1
    density: float | None  # peak density per world unit; None: keep the object's
    name: str = ""
    fit_error: float = 0.0  # max error of the thinning, 8-bit sRGB steps (0: exact)
    constant: bool = False  # step interpolation (ParaView's Step space)

    def transfer_function(self, density: float | None = None) -> TransferFunction:
        """The TransferFunction this ramp means (density per world unit at alpha 1)."""
        d = self.density if density is None else density
        lo, hi = self.range
        s = lo + self.positions * (hi - lo)
        pts = np.column_stack([s, self.colors, self.alpha * (1.0 if d is None else d)])
        return TransferFunction(pts, (lo, hi), 1.0, self.name)


def _fail(path, msg):
    raise TFFileError(f"{path}: {msg}")


def _thin(path, x, lin, alpha, lo, hi, density, name, max_points, keep=None, constant=False):
    """Ramp from samples (x in data units), thinned to max_points."""
    if hi <= lo:
        _fail(path, f"scalar range must be increasing, got [{lo}, {hi}]")
    pos = (np.asarray(x, float) - lo) / (hi - lo)
    err = 0.0
    lin, alpha = np.asarray(lin, float), np.asarray(alpha, float)
    if len(pos) > max_points:
        idx, err = fit_ramp(pos, lin, keep, max_points, alpha=alpha)
        pos, lin, alpha = pos[idx], lin[idx], alpha[idx]
    return Ramp(pos, np.asarray(lin, float), np.clip(np.asarray(alpha, float), 0, 1), (float(lo), float(hi)),
                density, name, err, constant)


def read_ours(d: dict, path="<json>", max_points: int = RAMP_LIMIT) -> Ramp:
    try:
        tf = TransferFunction.from_json(d)
    except ValueError as e:
        _fail(path, str(e))
    lo, hi = tf.range
    # the function on its knots (control points clipped to the range), density with its scale
    ks = tf.knots
    v = tf.evaluate(ks)
    peak = float(v[:, 3].max())
    alpha = v[:, 3] / peak if peak > 0 else np.zeros(len(ks))
    return _thin(path, ks, v[:, :3], alpha, lo, hi, peak if peak > 0 else 0.0, tf.name or Path(str(path)).stem,
                 max_points, keep=None)


def read_paraview(d, path="<json>", max_points: int = RAMP_LIMIT, preset: str | None = None) -> Ramp:
    presets = d if isinstance(d, list) else [d]
    presets = [p for p in presets if isinstance(p, dict) and "RGBPoints" in p]
    if not presets:
        _fail(path, "no ParaView preset with RGBPoints in the file")
    if preset is not None:
        named = [p for p in presets if p.get("Name") == preset]
        if not named:
            _fail(path, f"no preset named {preset!r}; the file has {[p.get('Name') for p in presets]}")
        presets = named
    p = presets[0]
    name = str(p.get("Name", Path(str(path)).stem))
    try:
        rgb_pts = np.asarray(p["RGBPoints"], float)
    except (TypeError, ValueError):
        _fail(path, f"preset {name!r}: RGBPoints must be numbers")
    if rgb_pts.ndim != 1 or len(rgb_pts) < 4 or len(rgb_pts) % 4:
        _fail(path, f"preset {name!r}: RGBPoints must be [x, r, g, b, ...] (a multiple of 4 numbers), got {len(rgb_pts)}")
    rgb_pts = rgb_pts.reshape(-1, 4)
    if not np.all(np.isfinite(rgb_pts)):
        _fail(path, f"preset {name!r}: RGBPoints contain NaN or infinite values")
    if np.any(np.diff(rgb_pts[:, 0]) < 0):
        _fail(path, f"preset {name!r}: RGBPoints x values must not decrease")
    if np.any((rgb_pts[:, 1:] < 0) | (rgb_pts[:, 1:] > 1)):
        _fail(path, f"preset {name!r}: RGBPoints colours must be in [0, 1]")
    space = str(p.get("ColorSpace", "RGB"))
    if space.upper() not in ("RGB", "LAB", "CIELAB", "DIVERGING", "HSV", "STEP"):
        _fail(path, f"preset {name!r}: ColorSpace {space!r} is not supported (RGB, Lab, CIELAB, Diverging, HSV, Step)")
    xs = rgb_pts[:, 0]
    if len(np.unique(xs)) != len(xs):  # ParaView allows repeated x (a jump): nudge them apart
        eps = 1e-9 * max(1.0, float(np.ptp(xs)))
        xs = xs + eps * np.arange(len(xs)) * (np.diff(np.append(xs, np.inf)) == 0)
    lo, hi = float(xs[0]), float(xs[-1])
    if hi <= lo:
        hi = lo + 1.0
    # opacity
    if "Points" in p and p["Points"] is not None:
        op = np.asarray(p["Points"], float)
        if op.ndim != 1 or len(op) < 4 or len(op) % 4:
            _fail(path, f"preset {name!r}: Points must be [x, opacity, midpoint, sharpness, ...], got {len(op)} numbers")
        op = op.reshape(-1, 4)
        if np.any((op[:, 1] < 0) | (op[:, 1] > 1)):
            _fail(path, f"preset {name!r}: opacities must be in [0, 1]")
        if not np.allclose(op[:, 2], 0.5) or not np.allclose(op[:, 3], 0.0):
            _fail(path, f"preset {name!r}: opacity midpoint/sharpness other than 0.5/0 are not supported")
        ox, oa = op[:, 0], op[:, 1]
    else:
        ox, oa = np.array([lo, hi]), np.array([0.0, 1.0])
    step = space.upper() == "STEP"
    if step:
        # Each colour holds until the next point: two ramp points per jump, CONSTANT interpolation.
        x = np.union1d(xs, ox)
        srgb = interpolate(xs, rgb_pts[:, 1:], x, "STEP")
        keep = None
    else:
        x = np.union1d(np.union1d(np.linspace(lo, hi, 1024), xs), ox)
        srgb = interpolate(xs, rgb_pts[:, 1:], x, space)
        keep = np.searchsorted(x, np.union1d(xs, ox))
    alpha = np.interp(x, ox, oa)
    return _thin(path, x, srgb_to_linear(srgb), alpha, lo, hi, None, name, max_points, keep, constant=step)


def read_tf_file(path, max_points: int = RAMP_LIMIT) -> Ramp:
    """Ramp from a transfer-function file (ours or a ParaView preset, told apart by content)."""
    p = Path(path)
    if not p.is_file():
        raise TFFileError(f"{p}: file not found")
    try:
        d = json.loads(p.read_text())
    except UnicodeDecodeError:
        raise TFFileError(f"{p}: not a text (JSON) file") from None
    except json.JSONDecodeError as e:
        raise TFFileError(f"{p}: line {e.lineno}: invalid JSON ({e.msg})") from None
    if isinstance(d, dict) and "points" in d:
        return read_ours(d, p, max_points)
    if isinstance(d, list) or (isinstance(d, dict) and "RGBPoints" in d):
        return read_paraview(d, p, max_points)
    raise TFFileError(f'{p}: neither a transfer function ({{"range", "points"}}) nor a ParaView preset (RGBPoints)')


def ramp_to_json(ramp: Ramp, density: float) -> dict:
    """Our JSON for a ramp with peak density ``density`` per world unit."""
    lo, hi = ramp.range
    s = lo + np.asarray(ramp.positions, float) * (hi - lo)
    pts = np.column_stack([s, ramp.colors, np.asarray(ramp.alpha, float) * float(density)])
    d = {"range": [lo, hi], "points": pts.tolist(), "density_scale": 1.0}
    if ramp.name:
        d["name"] = ramp.name
    return d


def write_tf_file(path, ramp: Ramp, density: float) -> Path:
    """Write ours; ``TransferFunction.from_json`` reads it back."""
    p = Path(path)
    p.write_text(json.dumps(ramp_to_json(ramp, density), indent=1))
    return p
