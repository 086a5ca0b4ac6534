"""The camera contract, shared by the CPU renderers, the CLI and the GPU.

Perspective: a pinhole at ``eye`` looking at ``target`` with vertical field of view
``fov_deg``. Basis: forward f = unit(target - eye), right r = unit(f x up), true up u = r x f;
``up`` defaults to +Z, or +Y when f is within 0.1 degree of the Z axis. Pixel (i, j), column i,
row j with row 0 at the TOP, has its ray through

    x = (2 (i + 0.5) / W - 1) tan(fov / 2) W / H,   y = (1 - 2 (j + 0.5) / H) tan(fov / 2)

on the image plane at distance 1: direction unit(f + x r + y u), origin the eye. Only
points in front of the eye (ray parameter t >= 0) are seen.

Lens shift (``shift = (sx, sy)``, image-plane units: tan units for perspective, world units
for orthographic) moves the image window: x and y above get + sx and + sy (an off-axis
frustum, as Blender's camera shift).

Orthographic: parallel rays along ``direction`` (or target - eye). The image covers
``ortho_scale`` world units vertically and ``ortho_scale W / H`` horizontally, centred on
``target`` (or on ``eye`` when no target is given); pixel (i, j) has its ray origin
centre + x r + y u with x = (2 (i + 0.5) / W - 1) (ortho_scale / 2) W / H and
y = (1 - 2 (j + 0.5) / H) ortho_scale / 2. Orthographic rays are whole lines: everything
along them is seen, in front of or behind the centre (ray parameter t in (-inf, inf)).

``view_matrix`` and ``projection_matrix`` are OpenGL conventions (camera looks down -Z,
column vectors, NDC in [-1, 1]^3): a GPU drawing with them produces the same pixel centres,
except that OpenGL counts rows from the bottom (row j here is row H - 1 - j there).
"""
from __future__ import annotations

import math

import numpy as np


def _unit(v, what):
    v = np.asarray(v, dtype=np.float64)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ValueError(f"{what} must be a finite 3-vector, got {v!r}")
    n = np.linalg.norm(v)
    if not n > 0:
        raise ValueError(f"{what} must be non-zero")
    return v / n


class Camera:
    def __init__(self, eye=None, target=None, up=None, fov_deg: float = 30.0, width: int = 256, height: int = 256,
                 orthographic: bool = False, direction=None, ortho_scale: float | None = None,
                 shift=(0.0, 0.0)):
        self.width, self.height = int(width), int(height)
        self.shift = tuple(float(v) for v in shift)
        if len(self.shift) != 2 or not all(math.isfinite(v) for v in self.shift):
            raise ValueError(f"shift must be two finite numbers, got {shift!r}")
        if self.width < 1 or self.height < 1:
            raise ValueError(f"image size must be positive, got {width} x {height}")
        self.orthographic = bool(orthographic)
        self.fov_deg = float(fov_deg)
        if not self.orthographic and not (0 < self.fov_deg < 180):
            raise ValueError(f"fov_deg must be in (0, 180), got {fov_deg}")
        eye = None if eye is None else np.asarray(eye, dtype=np.float64)
        target = None if target is None else np.asarray(target, dtype=np.float64)
        if direction is not None:
            f = _unit(direction, "direction")
        elif eye is not None and target is not None:
            f = _unit(target - eye, "target - eye")
        else:
            raise ValueError("camera needs eye and target, or a direction")
        if self.orthographic:
            if ortho_scale is None or not ortho_scale > 0:
                raise ValueError("an orthographic camera needs ortho_scale > 0 (visible height in world units)")
            centre = target if target is not None else eye
            if centre is None:
                raise ValueError("an orthographic camera needs a target (image centre) or an eye")
            self.centre = np.asarray(centre, dtype=np.float64)
            self.eye = self.centre if eye is None else eye
        else:
            if eye is None:
                raise ValueError("a perspective camera needs an eye point")
            self.eye = eye
            self.centre = eye + f
        self.ortho_scale = None if ortho_scale is None else float(ortho_scale)
        if up is None:
            up = (0.0, 1.0, 0.0) if abs(f[2]) > math.cos(math.radians(0.1)) else (0.0, 0.0, 1.0)
        up = _unit(up, "up")
        r = np.cross(f, up)
        if np.linalg.norm(r) < 1e-9:
            raise ValueError("up is parallel to the view direction")
        self.forward = f
        self.right = r / np.linalg.norm(r)
        self.up = np.cross(self.right, f)

    # ---- helpers -----------------------------------------------------------
    @classmethod
    def fit(cls, bounds, direction=(1.0, 0.8, -0.6), width: int = 256, height: int = 256, fov_deg: float = 30.0,
            orthographic: bool = False, up=None, margin: float = 1.1) -> "Camera":
        """A camera looking along ``direction`` at the centre of ``bounds`` (2, 3), far enough
        that the bounding sphere (times ``margin``) fits the image."""
        b = np.asarray(bounds, dtype=np.float64)
        c = 0.5 * (b[0] + b[1])
        rad = 0.5 * float(np.linalg.norm(b[1] - b[0])) * margin
        f = _unit(direction, "direction")
        if orthographic:
            return cls(eye=c - 3 * rad * f, target=c, up=up, width=width, height=height, orthographic=True,
                       direction=f, ortho_scale=2 * rad * max(1.0, height / width))
        half = math.radians(fov_deg) / 2
        half = min(half, math.atan(math.tan(half) * width / height))  # the narrower image axis
        dist = rad / math.sin(half)
        return cls(eye=c - dist * f, target=c, up=up, fov_deg=fov_deg, width=width, height=height)

    def pixel_plane(self):
        """(x (W,), y (H,)) image-plane coordinates of the pixel centres (see module docstring)."""
        W, H = self.width, self.height
        half = self.ortho_scale / 2 if self.orthographic else math.tan(math.radians(self.fov_deg) / 2)
        x = (2 * (np.arange(W) + 0.5) / W - 1) * half * W / H + self.shift[0]
        y = (1 - 2 * (np.arange(H) + 0.5) / H) * half + self.shift[1]
        return x, y

    def rays(self):
        """(origins (H*W, 3), unit directions (H*W, 3)), row-major with row 0 at the top."""
        x, y = self.pixel_plane()
        X, Y = np.meshgrid(x, y)  # (H, W)
        X, Y = X.ravel(), Y.ravel()
        if self.orthographic:
            o = self.centre + X[:, None] * self.right + Y[:, None] * self.up
            d = np.broadcast_to(self.forward, o.shape).copy()
            return o, d
        d = self.forward + X[:, None] * self.right + Y[:, None] * self.up
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        return np.broadcast_to(self.eye, d.shape).copy(), d

    def to_camera(self, pts):
        """(N, 3) camera coordinates (x right, y up, z = depth along forward)."""
        q = np.asarray(pts, dtype=np.float64) - (self.centre if self.orthographic else self.eye)
        return np.stack([q @ self.right, q @ self.up, q @ self.forward], axis=-1)

    def project(self, pts):
        """(N, 2) continuous pixel coordinates (i, j) of points (pixel centres at integers)
        and (N,) depth; perspective projection is only meaningful where depth > 0."""
        c = self.to_camera(pts)
        W, H = self.width, self.height
        half = self.ortho_scale / 2 if self.orthographic else math.tan(math.radians(self.fov_deg) / 2)
        if self.orthographic:
            px, py = c[:, 0], c[:, 1]
        else:
            z = np.where(c[:, 2] > 0, c[:, 2], np.nan)
            px, py = c[:, 0] / z, c[:, 1] / z
        px, py = px - self.shift[0], py - self.shift[1]
        i = (px / (half * W / H) + 1) * W / 2 - 0.5
        j = (1 - py / half) * H / 2 - 0.5
        return np.stack([i, j], axis=-1), c[:, 2]

    # ---- OpenGL matrices ---------------------------------------------------
    def view_matrix(self) -> np.ndarray:
        """(4, 4) world -> eye space (OpenGL lookAt: camera at origin looking down -Z); the
        origin is the eye, or the image centre for orthographic cameras."""
        M = np.eye(4)
        M[0, :3], M[1, :3], M[2, :3] = self.right, self.up, -self.forward
        M[:3, 3] = -M[:3, :3] @ (self.centre if self.orthographic else self.eye)
        return M

    def projection_matrix(self, near: float, far: float) -> np.ndarray:
        """(4, 4) OpenGL projection (gluPerspective / glOrtho) with this field of view or
        orthographic extent; for orthographic cameras near and far may be negative."""
        if not far > near or (not self.orthographic and not near > 0):
            raise ValueError(f"need 0 < near < far (perspective) or near < far, got {near}, {far}")
        aspect = self.width / self.height
        P = np.zeros((4, 4))
        if self.orthographic:
            top = self.ortho_scale / 2
            P[0, 0], P[1, 1] = 1 / (top * aspect), 1 / top
            P[2, 2], P[2, 3] = -2 / (far - near), -(far + near) / (far - near)
            P[3, 3] = 1
            P[0, 3], P[1, 3] = -self.shift[0] * P[0, 0], -self.shift[1] * P[1, 1]
            return P
        f = 1 / math.tan(math.radians(self.fov_deg) / 2)
        P[0, 0], P[1, 1] = f / aspect, f
        P[0, 2], P[1, 2] = self.shift[0] * P[0, 0], self.shift[1] * P[1, 1]
        P[2, 2], P[2, 3] = (far + near) / (near - far), 2 * far * near / (near - far)
        P[3, 2] = -1
        return P

    def ray_distance(self, axis_depth) -> np.ndarray:
        """(H, W) ray parameter t (``rays()``) of the points at view-axis depth ``axis_depth``
        (H, W): the distance along ``forward`` from the origin of ``view_matrix`` (the eye;
        for orthographic cameras the image centre), as Blender's Z pass measures it from the
        camera. Perspective t = z |f + x r + y u|; orthographic rays start on the centre's
        plane, so t = z."""
        z = np.asarray(axis_depth, dtype=np.float64)
        if z.shape != (self.height, self.width):
            raise ValueError(f"depth must be ({self.height}, {self.width}), got {z.shape}")
        if self.orthographic:
            return z.copy()
        x, y = self.pixel_plane()
        return z * np.sqrt(1.0 + x[None, :] ** 2 + y[:, None] ** 2)

    def __repr__(self):
        kind = f"ortho scale={self.ortho_scale}" if self.orthographic else f"fov={self.fov_deg}"
        return f"Camera(eye={self.eye.tolist()}, forward={self.forward.round(4).tolist()}, {kind}, {self.width}x{self.height})"


def view_vector(eye=None, direction=None):
    """Validate the view: returns (kind, vector) with kind 'eye' or 'direction'."""
    if (eye is None) == (direction is None):
        raise ValueError("give exactly one of eye (perspective) or direction (orthographic)")
    # scalar checks on the three floats: called per view and per sort, where numpy's
    # isfinite/all/norm on a 3-vector cost about 15 us (norm's own formula: sqrt(v . v))
    v = np.asarray(eye if eye is not None else direction, dtype=np.float64).ravel()
    if v.shape != (3,) or not all(map(math.isfinite, v.tolist())):
        raise ValueError(f"view {'eye' if eye is not None else 'direction'} must be 3 finite numbers, got {v}")
    if direction is not None:
        norm = math.sqrt(float(v.dot(v)))
        if norm == 0:
            raise ValueError("view direction must not be zero")
        v = v / norm
    return ("eye" if eye is not None else "direction"), v


def camera_from_blender_params(matrix_world, width: int, height: int, *, ortho: bool = False,
                               lens: float = 50.0, sensor_width: float = 36.0, sensor_height: float = 24.0,
                               sensor_fit: str = "AUTO", ortho_scale: float = 1.0, shift_x: float = 0.0,
                               shift_y: float = 0.0, pixel_aspect: float = 1.0) -> Camera:
    """Camera matching a Blender camera (its parameters as plain numbers; no bpy here).

    matrix_world: (4, 4) camera object matrix (looks down its -Z, +Y up, scale ignored).
    Blender's sensor fit: AUTO fits ``sensor_width`` (or the ortho scale) to the larger image
    side, HORIZONTAL to the width, VERTICAL ``sensor_height`` to the height; the shift is in
    units of that fitted side. Square pixels only (``pixel_aspect`` must be 1)."""
    if abs(pixel_aspect - 1.0) > 1e-9:
        raise ValueError(f"non-square pixels (aspect {pixel_aspect:g}) are not supported")
    m = np.asarray(matrix_world, dtype=np.float64)
    eye = m[:3, 3]
    forward = -m[:3, 2] / np.linalg.norm(m[:3, 2])
    up = m[:3, 1] / np.linalg.norm(m[:3, 1])
    W, H = int(width), int(height)
    fit = sensor_fit.upper()
    if fit not in ("AUTO", "HORIZONTAL", "VERTICAL"):
        raise ValueError(f"unknown sensor fit {sensor_fit!r}")
    horizontal = fit == "HORIZONTAL" or (fit == "AUTO" and W >= H)
    if ortho:
        side = float(ortho_scale)  # the fitted side, world units
    else:
        size = sensor_height if fit == "VERTICAL" else sensor_width
        side = float(size) / float(lens)  # the fitted side on the image plane at distance 1
    half_y = side / 2 * (H / W if horizontal else 1.0)
    shift = (float(shift_x) * side, float(shift_y) * side)
    if ortho:
        return Camera(eye=eye, target=eye, up=up, width=W, height=H, orthographic=True, direction=forward,
                      ortho_scale=2 * half_y, shift=shift)
    return Camera(eye=eye, target=eye + forward, up=up, fov_deg=math.degrees(2 * math.atan(half_y)),
                  width=W, height=H, shift=shift)
