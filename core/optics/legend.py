"""Colour legend (scalar bar): round tick values, labels, layout and the bar's pixels.

Pure numpy; the text is drawn by whoever displays the legend (gpu_draw/legend.py with
Blender's blf). Pixel coordinates here have the origin at the bottom left, as OpenGL's.

The bar shows the same colours and opacity as the volume: at each scalar value the colour
of the transfer function with the opacity of a slab of thickness ``ref_length`` at that
value's density (1 - exp(-rho l)), composited over a grey checkerboard so that low opacity
reads as see-through.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


def nice_ticks(lo: float, hi: float, n: int = 5) -> np.ndarray:
    """About ``n`` round values (1, 2, 2.5 or 5 times a power of ten apart) inside [lo, hi]
    (Heckbert, Nice numbers for graph labels, Graphics Gems 1990), ends included when round."""
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
        return np.array([lo])
    n = max(int(n), 2)
    raw = (hi - lo) / (n - 1)
    mag = 10.0 ** math.floor(math.log10(raw))
    step = min((m * mag for m in (1, 2, 2.5, 5, 10) if m * mag >= raw * 0.999), default=10 * mag)
    first = math.ceil(lo / step - 1e-9) * step
    ticks = np.arange(first, hi + step * 1e-9, step)
    ticks[np.abs(ticks) < step * 1e-9] = 0.0  # no "-0"
    return ticks


def format_ticks(ticks, style: str = "auto", digits: int = 3) -> list[str]:
    """Labels: "auto" (as few decimals as the step needs, scientific for very large or small
    values), "fixed" (``digits`` decimals), "scientific" (``digits`` significant digits)."""
    t = np.asarray(ticks, float)
    if style == "fixed":
        return [f"{v:.{int(digits)}f}" for v in t]
    if style == "scientific":
        return [f"{v:.{max(int(digits) - 1, 0)}e}" for v in t]
    if style != "auto":
        raise ValueError(f"unknown number format {style!r} (auto, fixed, scientific)")
    if len(t) == 0:
        return []
    big = np.abs(t).max()
    step = np.min(np.diff(t)) if len(t) > 1 else (abs(t[0]) or 1.0)
    if big >= 1e5 or (0 < big < 1e-3):
        exps = [f"{v:.{max(int(digits) - 1, 0)}e}" for v in t]
        return exps
    dec = max(0, -int(math.floor(math.log10(step) + 1e-9))) if step > 0 else 0
    if step > 0 and abs(step / 10 ** -dec - round(step / 10 ** -dec)) > 1e-6:  # steps of 2.5
        dec += 1
    return [f"{v:.{dec}f}" for v in t]


@dataclass
class LegendLayout:
    bar: tuple           # (x0, y0, x1, y1) pixels, origin bottom left
    vertical: bool
    ticks: np.ndarray    # scalar values
    tick_pos: np.ndarray  # pixel coordinate along the bar of each tick
    labels: list
    title: str
    font_px: int
    text: list = field(default_factory=list)  # (x, y, string, align "left"/"right"/"center")


def layout_legend(width: int, height: int, lo: float, hi: float, title: str = "", units: str = "",
                  position: str = "RIGHT", vertical: bool = True, length: float = 0.6, thickness: float = 0.035,
                  n_ticks: int = 5, style: str = "auto", digits: int = 3) -> LegendLayout:
    """Where the bar, ticks, labels and title go in a width x height image. ``length`` and
    ``thickness`` are fractions of the image's shorter side; ``position`` one of RIGHT,
    LEFT, TOP, BOTTOM (the bar is centred along that side)."""
    W, H = int(width), int(height)
    short = min(W, H)
    font = max(8, int(round(short * 0.03)))
    L = max(8, int(round(length * (H if vertical else W))))
    T = max(3, int(round(thickness * short)))
    margin = max(4, int(round(0.04 * short)))
    label_room = int(font * 4.5)
    pos = position.upper()
    if vertical:
        y0 = (H - L) // 2
        x0 = W - margin - label_room - T if pos == "RIGHT" else margin
        if pos in ("TOP", "BOTTOM"):
            x0 = (W - T) // 2
            y0 = H - margin - font * 2 - L if pos == "TOP" else margin
        bar = (x0, y0, x0 + T, y0 + L)
    else:
        x0 = (W - L) // 2
        y0 = margin + font * 2 if pos in ("BOTTOM", "RIGHT", "LEFT") else H - margin - font * 2 - T
        if pos == "LEFT":
            x0 = margin
        elif pos == "RIGHT":
            x0 = W - margin - L
        bar = (x0, y0, x0 + L, y0 + T)
    ticks = nice_ticks(lo, hi, n_ticks)
    labels = format_ticks(ticks, style, digits)
    span = (hi - lo) if hi > lo else 1.0
    a, b = (bar[1], bar[3]) if vertical else (bar[0], bar[2])
    tick_pos = a + (ticks - lo) / span * (b - a)
    text = []
    for p, s in zip(tick_pos, labels):
        if vertical:
            text.append((bar[2] + font * 0.8, p - font * 0.35, s, "left"))
        else:
            text.append((p, bar[1] - font * 1.3, s, "center"))
    name = title + (f" [{units}]" if units else "")
    if name:
        if vertical:
            text.append(((bar[0] + bar[2]) / 2, bar[3] + font * 0.6, name, "center"))
        else:
            text.append(((bar[0] + bar[2]) / 2, bar[3] + font * 0.5, name, "center"))
    return LegendLayout(bar, vertical, ticks, tick_pos, labels, name, font, text)


def bar_pixels(tf, layout: LegendLayout, ref_length: float) -> np.ndarray:
    """(h, w, 4) premultiplied linear RGBA of the bar (row 0 at the bottom): the transfer
    function ``tf`` (core.optics.transfer.TransferFunction, already including the density
    scale) from lo (bottom/left) to hi, opacity of a slab ``ref_length`` thick, over a grey
    checkerboard, with a thin dark frame."""
    x0, y0, x1, y1 = layout.bar
    w, h = int(x1 - x0), int(y1 - y0)
    n = h if layout.vertical else w
    lo, hi = tf.range
    s = lo + (np.arange(n) + 0.5) / n * (hi - lo)
    v = tf.evaluate(s)
    a = -np.expm1(-v[:, 3] * float(ref_length))
    col = v[:, :3] * a[:, None]  # premultiplied
    yy, xx = np.mgrid[0:h, 0:w]
    cell = max(2, min(w, h) // 2)
    checker = np.where(((yy // cell) + (xx // cell)) % 2 == 0, 0.18, 0.32)[..., None] * np.ones(3)
    k = yy if layout.vertical else xx
    rgb = col[k] + (1 - a[k])[..., None] * checker
    img = np.concatenate([rgb, np.ones((h, w, 1))], axis=2)
    img[[0, -1], :, :3] = 0.02
    img[:, [0, -1], :3] = 0.02
    return img.astype(np.float32)
