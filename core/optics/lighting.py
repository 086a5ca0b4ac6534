"""The shading formula shared by every renderer (paper, section 8, shader steps 4-8).

Conventions (the GPU shader implements exactly ``shade_segment``):
- Gradients: per-vertex unit gradients (``core.gradients``) interpolated linearly along the
  segment, not renormalised, so G(t) . L is linear in t and the diffuse term of the table is
  exact: I(t) = (1 - t) I_f + t I_b with I_f = G_f . L, I_b = G_b . L.
- Two-sided lighting: the diffuse factors are |I_f| and |I_b| (a gradient pointing away from
  the light lights as much as one pointing at it), the specular factor is |G_spec . L|^p.
- L is the unit vector towards the light. Headlight (``direction=None``): L is the direction
  to the eye, i.e. minus the unit ray direction (constant along a ray; -view direction in
  orthographic mode). Fixed light: ``direction`` in world coordinates, towards the light.
- Light colour is white; the specular highlight adds k_s I_spec to every colour channel.

    rgb   = k_a A + k_d (|I_f| F + |I_b| B) + k_s s |w I_f + (1 - w) I_b|^p
    alpha = 1 - exp(-tau),   s = sf + sb,   w = sf / s

with (A, tau, F, sf, B, sb) the 12 integrals documented in ``core.preintegrate``. Unlit
rendering is k_a = 1, k_d = k_s = 0 (``Light.preset("none")``).
"""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np


@dataclass(frozen=True)
class Light:
    ambient: float = 1.0     # k_a
    diffuse: float = 0.0     # k_d
    specular: float = 0.0    # k_s
    exponent: float = 32.0  # p, the specular exponent
    direction: tuple | None = None  # towards the light, world space; None = headlight
    # w of G_spec = w G_f + (1 - w) G_b. None: the pre-integrated weight of each segment
    # (Meissner et al.: where along the segment the opacity accumulates); a number in
    # [0, 1] fixes it for all segments.
    weight: float | None = None

    def __post_init__(self):
        for k in ("ambient", "diffuse", "specular", "exponent"):
            v = getattr(self, k)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"light {k} must be finite and >= 0, got {v}")
        if self.weight is not None and not (0.0 <= float(self.weight) <= 1.0):
            raise ValueError(f"light weight w must be in [0, 1] or None, got {self.weight}")
        if self.direction is not None:
            d = np.asarray(self.direction, dtype=np.float64)
            if d.shape != (3,) or not np.linalg.norm(d) > 0:
                raise ValueError(f"light direction must be a non-zero 3-vector, got {self.direction!r}")

    @classmethod
    def preset(cls, name: str, direction=None) -> "Light":
        """'none' / 'ambient' (unlit: k_a = 1), 'diffuse', 'specular' (the CLI's --light)."""
        table = {"none": (1.0, 0.0, 0.0), "ambient": (1.0, 0.0, 0.0),
                 "diffuse": (0.3, 0.7, 0.0), "specular": (0.3, 0.7, 0.5)}
        if name not in table:
            raise ValueError(f"unknown light preset {name!r}; choose one of {sorted(table)}")
        a, d, s = table[name]
        return cls(a, d, s, 32.0, None if direction is None else tuple(float(x) for x in direction))

    @property
    def is_lit(self) -> bool:
        return self.diffuse > 0 or self.specular > 0

    def vectors(self, ray_dirs: np.ndarray) -> np.ndarray:
        """(N, 3) unit L for rays with unit directions ``ray_dirs`` (N, 3)."""
        ray_dirs = np.asarray(ray_dirs, dtype=np.float64)
        if self.direction is None:
            return -ray_dirs
        d = np.asarray(self.direction, dtype=np.float64)
        return np.broadcast_to(d / np.linalg.norm(d), ray_dirs.shape)


    def to_dict(self) -> dict:
        """Plain JSON-able values (for subprocesses and stored settings); ``from_dict`` inverts it."""
        return {"ambient": self.ambient, "diffuse": self.diffuse, "specular": self.specular,
                "exponent": self.exponent, "weight": self.weight,
                "direction": None if self.direction is None else [float(x) for x in self.direction]}

    @classmethod
    def from_dict(cls, d: dict) -> "Light":
        unknown = set(d) - {f.name for f in fields(cls)}
        if unknown:
            raise ValueError(f"unknown light parameters {sorted(unknown)}; known: {sorted(f.name for f in fields(cls))}")
        d = dict(d)
        if d.get("direction") is not None:
            d["direction"] = tuple(float(x) for x in d["direction"])
        return cls(**d)


def as_light(light) -> Light:
    """The one light schema from what callers hold: None (unlit), a Light, a preset name, or
    the dict of ``Light.to_dict``."""
    if light is None:
        return Light()
    if isinstance(light, Light):
        return light
    if isinstance(light, str):
        return Light.preset(light)
    if isinstance(light, dict):
        return Light.from_dict(light)
    raise TypeError(f"light must be a Light, a preset name or a dict of its fields, got {type(light).__name__}")


def shade_segment(values: np.ndarray, I_f, I_b, G_spec_dot_L=None, light: Light = Light()) -> np.ndarray:
    """(N, 4) premultiplied RGBA of segments from their 12 table values (N, 12) and the signed
    dot products I_f = G_f.L, I_b = G_b.L. ``G_spec_dot_L`` defaults to w I_f + (1 - w) I_b
    with w from the table, or ``light.weight`` when set (exact, since the dot product is
    linear)."""
    v = np.asarray(values, dtype=np.float64)
    light = as_light(light)
    I_f = np.asarray(I_f, dtype=np.float64)
    I_b = np.asarray(I_b, dtype=np.float64)
    rgb = light.ambient * v[:, 0:3]
    if light.diffuse:
        rgb = rgb + light.diffuse * (np.abs(I_f)[:, None] * v[:, 4:7] + np.abs(I_b)[:, None] * v[:, 8:11])
    if light.specular:
        s = v[:, 7] + v[:, 11]
        if light.weight is None:
            w = np.where(s > 1e-12, v[:, 7] / np.where(s > 1e-12, s, 1.0), 0.5)
        else:
            w = float(light.weight)
        gs = w * I_f + (1 - w) * I_b if G_spec_dot_L is None else np.asarray(G_spec_dot_L, dtype=np.float64)
        rgb = rgb + (light.specular * s * np.abs(gs) ** light.exponent)[:, None]
    alpha = -np.expm1(-v[:, 3])
    return np.column_stack([rgb, alpha])


def shade_exact(values: np.ndarray, I_f, I_b, light: Light = Light()) -> np.ndarray:
    """(N, 4) premultiplied RGBA from exact integrals (N, 12 or 13, see
    ``preintegrate.integrate_segments``): as ``shade_segment`` but the specular term is the
    exact integral of |G(t).L|^p (column 12) instead of the representative-gradient estimate."""
    v = np.asarray(values, dtype=np.float64)
    light = as_light(light)
    out = shade_segment(v[:, :12], I_f, I_b, None, Light(light.ambient, light.diffuse, 0.0, light.exponent, light.direction))
    if light.specular:
        if v.shape[1] < 13:
            raise ValueError("shade_exact needs the exact specular integral (column 12) when k_s > 0")
        out[:, :3] += (light.specular * v[:, 12])[:, None]
    return out
