"""View presets: how each sample (and each real mesh that may ship) is shown best.

A preset fixes the field, the transfer function (a preset name or control points on the
field range mapped to [0, 1]), its density relative to ``suggest_density_scale(bounds)``,
the light, and a camera as a function of the mesh bounds: the camera looks along
``direction`` at a point of the box and backs off until the whole bounding box fits the
image (``margin`` > 1 leaves a border). Concave meshes also get an ``artifacts`` view
where MPVO-NC visibly sorts wrong (boundary faces overlapping along the view).

bpy-free: used by the CPU compositor (README images, tests) and by tools/scenes_blender.py
to set up the ready-to-open .blend scenes.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.camera import Camera
from ..core.optics.lighting import Light
from ..core.optics.transfer import PRESETS, TransferFunction, suggest_density_scale


@dataclass(frozen=True)
class CameraSpec:
    direction: tuple               # camera forward (towards the scene), world space
    fov_deg: float = 30.0
    margin: float = 1.08           # >1: border around the projected bounding box
    up: tuple = (0.0, 0.0, 1.0)
    target: tuple = (0.5, 0.5, 0.5)  # look-at point as a fraction of the bounding box
    zoom: float = 1.0              # >1 moves closer than the fit (crops the box)


@dataclass(frozen=True)
class ViewPreset:
    name: str
    field: str | None              # None: the mesh's first field
    tf: object                     # preset name, or [[x in 0..1, r, g, b, density], ...]
    density: float = 1.0           # times suggest_density_scale(bounds) (peak density 1)
    value_range: tuple = (0.0, 1.0)  # fraction of the field range the TF spans
    light: Light = Light(0.6, 0.6, 0.3, 24.0)
    camera: CameraSpec = CameraSpec((-0.5, 0.7, -0.5))
    artifacts: CameraSpec | None = None  # a view where MPVO-NC is visibly wrong
    artifacts_density: float = 1.0       # denser there, so that wrong orders show more
    shippable: bool = True
    source: str = "sample"         # "sample" (generators) or "data" (a real mesh file)
    data_file: str = ""            # for source "data": <folder>/<file> under the data dir
    note: str = ""


# Control points of custom ramps: [x, r, g, b, density] on x in [0, 1], linear RGB.
_STRESS = [[0.0, 0.05, 0.2, 0.7, 0.06], [0.3, 0.0, 0.6, 0.9, 0.2], [0.55, 0.3, 0.9, 0.3, 0.45],
           [0.8, 1.0, 0.75, 0.05, 0.8], [1.0, 1.0, 0.1, 0.05, 1.0]]
# Free stream (x ~ 0.1) almost clear, the shock layer bright.
_FLOW = [[0.0, 0.1, 0.2, 0.9, 0.0], [0.1, 0.1, 0.3, 1.0, 0.02], [0.3, 0.0, 0.8, 1.0, 0.25],
         [0.55, 0.2, 1.0, 0.3, 0.5], [0.8, 1.0, 0.85, 0.1, 0.8], [1.0, 1.0, 0.15, 0.05, 1.0]]
_SHELLS = [[0.0, 0.1, 0.2, 0.9, 0.0], [0.12, 0.1, 0.3, 1.0, 0.05], [0.3, 0.1, 0.6, 1.0, 0.1],
           [0.5, 0.2, 0.9, 0.4, 0.35], [0.7, 1.0, 0.8, 0.1, 0.7], [1.0, 1.0, 0.2, 0.05, 1.0]]
_BUCKY = [[0.0, 0.0, 0.0, 0.0, 0.0], [0.25, 0.1, 0.2, 0.8, 0.0], [0.4, 0.1, 0.5, 1.0, 0.15],
          [0.6, 0.3, 1.0, 0.4, 0.5], [0.8, 1.0, 0.7, 0.1, 0.9], [1.0, 1.0, 0.2, 0.1, 1.0]]

VIEWS: dict[str, ViewPreset] = {
    "gears": ViewPreset(
        "gears", "stress", _STRESS, density=6.0, value_range=(0.0, 0.45), light=Light(0.55, 0.7, 0.35, 24.0),
        camera=CameraSpec((0.25, 0.75, -0.62), fov_deg=30.0),
        # Close to the mesh zone, where teeth of the two gears interleave along the view.
        artifacts=CameraSpec((0.25, 1.0, -0.3), fov_deg=30.0, target=(0.41, 0.5, 0.5), zoom=2.5),
        artifacts_density=4.0,
        note="two meshing gears; stress peaks where the teeth mesh"),
    "blunt_fin": ViewPreset(
        "blunt_fin", "density", _FLOW, density=4.0, light=Light(0.6, 0.6, 0.3, 24.0),
        camera=CameraSpec((0.3, 0.35, -0.9), fov_deg=30.0),
        note="bow shock around the fin nose (MPVO-NC happens to sort this one right)"),
    "cavity_sphere": ViewPreset(
        "cavity_sphere", "density", _SHELLS, density=8.0, value_range=(0.0, 0.7), light=Light(0.55, 0.7, 0.35, 24.0),
        camera=CameraSpec((0.45, 0.7, -0.55), fov_deg=30.0),
        note="molecule-like blobs around a spherical cavity (MPVO-NC sorts it right)"),
    "tunnel_block": ViewPreset(
        "tunnel_block", "temperature", "isosurface", density=0.6, light=Light(0.6, 0.6, 0.3, 24.0),
        camera=CameraSpec((0.55, 0.7, -0.45), fov_deg=30.0),
        note="heated block pierced by cooling tunnels (MPVO-NC sorts it right from every view tried)"),
    "pinwheel_bars": ViewPreset(
        "pinwheel_bars", "bar", [[0.0, 1.0, 0.25, 0.1, 1.0], [0.5, 0.2, 1.0, 0.25, 1.0], [1.0, 0.2, 0.4, 1.0, 1.0]],
        density=12.0, light=Light(1.0, 0.0, 0.0), camera=CameraSpec((0.0, 0.0, -1.0), fov_deg=35.0, up=(0.0, 1.0, 0.0)),
        # Close on the three crossings around the axis (the origin).
        artifacts=CameraSpec((0.0, 0.0, -1.0), fov_deg=35.0, up=(0.0, 1.0, 0.0), target=(0.5, 0.444, 0.47), zoom=2.2),
        note="three bars occluding each other cyclically: a visibility cycle"),
    "oring_seam": ViewPreset(
        "oring_seam", "pressure", "rainbow", density=3.0, light=Light(0.45, 0.7, 0.3, 24.0),
        camera=CameraSpec((0.3, 0.75, -0.6), fov_deg=30.0),
        note="O-grid ring with a duplicated-vertex seam (MPVO-NC sorts it right)"),
    "bucky": ViewPreset(
        "bucky", "density", _BUCKY, density=5.0, light=Light(0.5, 0.8, 0.4, 24.0),
        camera=CameraSpec((0.55, 0.7, -0.45), fov_deg=30.0, zoom=1.5), source="data", data_file="bucky/bucky.vtu",
        note="C60 Bucky ball density (convex: no artifacts to show)"),
    "fire_room": ViewPreset(
        "fire_room", "t", "fire", density=5.0, light=Light(0.6, 0.5, 0.2, 24.0),
        camera=CameraSpec((0.45, 0.8, -0.4), fov_deg=30.0),
        source="data", data_file="fire_room/fire_room.vtu",
        note="fire in a room, temperature (MPVO-NC sorts it right from every view tried)"),
    "comb": ViewPreset(
        "comb", "Density", "rainbow", density=5.0, light=Light(0.6, 0.6, 0.3, 24.0),
        camera=CameraSpec((0.6, 0.6, -0.5), fov_deg=30.0),
        source="data", data_file="comb/comb.vtu",
        note="NASA combustion chamber, density"),
}

# What the ready-to-open scenes and the README gallery show.
SCENE_NAMES = ("gears", "blunt_fin", "cavity_sphere", "pinwheel_bars", "bucky", "fire_room", "comb")
SAMPLE_VIEWS = tuple(n for n, v in VIEWS.items() if v.source == "sample")
DATA_VIEWS = tuple(n for n, v in VIEWS.items() if v.source == "data")


def view_preset(name: str) -> ViewPreset:
    if name not in VIEWS:
        raise KeyError(f"no view preset {name!r}; known: {', '.join(VIEWS)}")
    return VIEWS[name]


def view_field(mesh, name: str) -> str:
    """The preset's field, or the mesh's first field when it lacks it (e.g. an .off file
    whose only field is "scalar")."""
    if not mesh.point_data:
        raise ValueError(f"mesh for view {name!r} has no point scalar field")
    f = view_preset(name).field
    return f if f in mesh.point_data else next(iter(mesh.point_data))


def view_range(mesh, name: str) -> tuple[float, float]:
    """Scalar range the transfer function spans (a fraction of the field's range)."""
    lo, hi = mesh.field_range(view_field(mesh, name))
    if not hi > lo:
        hi = lo + 1.0
    a, b = view_preset(name).value_range
    return lo + a * (hi - lo), lo + b * (hi - lo)


def tf_points(name: str) -> np.ndarray:
    """(K, 5) control points [x, r, g, b, density] on x in [0, 1] (relative densities)."""
    tf = view_preset(name).tf
    pts = np.array(PRESETS[tf] if isinstance(tf, str) else tf, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 5:
        raise ValueError(f"view {name!r}: transfer function points must be [x, r, g, b, density] rows")
    return pts


def peak_density(mesh, name: str) -> float:
    """Density per world unit where the ramp's relative density is 1."""
    return view_preset(name).density * suggest_density_scale(mesh.bounds)


def view_transfer_function(mesh, name: str, artifacts: bool = False) -> TransferFunction:
    """The preset's transfer function over ``view_range`` (densities per world unit)."""
    v = view_preset(name)
    lo, hi = view_range(mesh, name)
    pts = tf_points(name).copy()
    pts[:, 0] = lo + pts[:, 0] * (hi - lo)
    pts[:, 4] *= peak_density(mesh, name) * (v.artifacts_density if artifacts and v.artifacts else 1.0)
    tf = view_preset(name).tf
    return TransferFunction(pts, (lo, hi), 1.0, tf if isinstance(tf, str) else name)


def view_light(name: str) -> Light:
    return view_preset(name).light


def fit_distance(corners_cam: np.ndarray, tan_x: float, tan_y: float) -> float:
    """Smallest distance d to back off along the view so that every point (camera
    coordinates relative to the target: x right, y up, z depth) lies inside the frustum:
    |x| <= (d + z) tan_x and |y| <= (d + z) tan_y."""
    x, y, z = np.abs(corners_cam[:, 0]), np.abs(corners_cam[:, 1]), corners_cam[:, 2]
    return float(max(np.max(x / tan_x - z), np.max(y / tan_y - z)))


def camera_for(bounds, spec: CameraSpec, width: int, height: int) -> Camera:
    """Perspective camera along ``spec.direction`` framing the bounding box tightly."""
    b = np.asarray(bounds, dtype=np.float64)
    ext = b[1] - b[0]
    if not np.all(np.isfinite(b)) or not np.linalg.norm(ext) > 0:
        raise ValueError(f"cannot frame empty or non-finite bounds {b.tolist()}")
    target = b[0] + np.asarray(spec.target, dtype=np.float64) * ext
    f = np.asarray(spec.direction, dtype=np.float64)
    f = f / np.linalg.norm(f)
    probe = Camera(eye=target - f, target=target, up=spec.up, fov_deg=spec.fov_deg, width=width, height=height)
    corners = np.array([[b[i][0], b[j][1], b[k][2]] for i in (0, 1) for j in (0, 1) for k in (0, 1)])
    q = corners - target
    cam = np.stack([q @ probe.right, q @ probe.up, q @ probe.forward], axis=1)
    tan_y = math.tan(math.radians(spec.fov_deg) / 2) / spec.margin
    tan_x = tan_y * width / height
    d = fit_distance(cam, tan_x, tan_y) / spec.zoom
    d = max(d, 1e-6 * float(np.linalg.norm(ext)))
    return Camera(eye=target - d * f, target=target, up=spec.up, fov_deg=spec.fov_deg, width=width, height=height)


def view_camera(mesh, name: str, width: int, height: int, artifacts: bool = False) -> Camera:
    """The preset's camera for ``mesh`` at width x height; ``artifacts=True``: the view
    where MPVO-NC fails (the main view for meshes without one)."""
    v = view_preset(name)
    spec = v.artifacts if (artifacts and v.artifacts is not None) else v.camera
    return camera_for(mesh.bounds, spec, int(width), int(height))


def scene_settings(mesh, name: str, width: int = 960, height: int = 720) -> dict:
    """Everything a Blender scene needs, as plain JSON-able values (tools/scenes_blender.py)."""
    v = view_preset(name)
    cam = view_camera(mesh, name, width, height)
    lo, hi = view_range(mesh, name)
    pts = tf_points(name)
    peak = float(pts[:, 4].max()) or 1.0
    return {
        "name": name, "field": view_field(mesh, name), "range": [lo, hi],
        "ramp": [[float(p[0]), float(p[1]), float(p[2]), float(p[3]), float(p[4] / peak)] for p in pts],
        "density": peak * peak_density(mesh, name),
        "light": v.light.to_dict(),
        "camera": {"eye": cam.eye.tolist(), "target": (cam.eye + cam.forward).tolist(), "up": cam.up.tolist(),
                   "fov_deg": cam.fov_deg, "width": width, "height": height},
        "note": v.note,
    }
