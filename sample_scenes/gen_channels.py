"""A cylinder with internal coolant channels: a proxy for the paper's SPX mesh.

The paper's SPX mesh (12,936 tets, float32 coordinates) is a cylinder with internal
channels and a convex-hull exterior, so all imaginary cells fill the channels: faceted
curved walls (near-coplanar facets), channel ends, bends. Here: a polar grid of hexes
(radial x angular x axial, periodic in the angle, welded) around a central bore, with
seeded tubes removed from it (hexes whose centre lies inside a tube): straight and
wavy ones, through, blind (open at one end) and closed (a cavity inside), plus one
radial cross channel. The outer surface is the faceted cylinder, so its hull is the
mesh itself plus the channel openings. Coordinates are rounded to float32, as stored
by the real mesh's file.
"""
from __future__ import annotations

import numpy as np

from ..core.mesh.tetmesh import TetMesh
from .gen_grid import finish, hex_tets

RADIUS = 1.0
HEIGHT = 2.0
BORE = 0.18  # inner radius of the central bore (a through channel of its own)


def channel_cylinder_cells(size: int) -> tuple[int, int, int]:
    """(radial, angular, axial) hex counts: size 4 gives 7 x 32 x 10 (about 12k tets)."""
    s = int(size)
    return 2 * s - 1, 8 * s, 3 * s - 2


def _tubes(rng, n: int):
    """n tube specs (x0, y0, radius, wave amplitude, wave phase, z0, z1), seeded: tubes sit
    on a ring between the bore and the wall; a third each through, blind, closed."""
    ang = 2 * np.pi * (np.arange(n) + rng.uniform(-0.2, 0.2, n)) / n
    rad = np.where(np.arange(n) % 2, 0.72, 0.45) * RADIUS + rng.uniform(-0.05, 0.05, n)  # two rings
    kind = np.arange(n) % 3  # 0 through, 1 blind (open at the top), 2 closed
    z0 = np.where(kind == 0, -1.0, np.where(kind == 1, rng.uniform(0.3, 0.6, n) * HEIGHT,
                                             rng.uniform(0.15, 0.3, n) * HEIGHT))
    z1 = np.where(kind == 0, HEIGHT + 1, np.where(kind == 1, HEIGHT + 1, rng.uniform(0.6, 0.85, n) * HEIGHT))
    r = rng.uniform(0.08, 0.12, n) * RADIUS
    wave = np.where(rng.random(n) < 0.6, rng.uniform(0.04, 0.08, n), 0.0) * RADIUS  # some not straight
    return np.column_stack([rad * np.cos(ang), rad * np.sin(ang), r, wave, rng.uniform(0, 2 * np.pi, n), z0, z1])


def _hex_corners(cells) -> np.ndarray:
    """(C, 8) vertex ids of the hexes of a polar block periodic in the angle (C order)."""
    nr, nt, nz = cells
    i, j, k = np.meshgrid(np.arange(nr), np.arange(nt), np.arange(nz), indexing="ij")
    off = np.array([[(c >> a) & 1 for a in range(3)] for c in range(8)])
    ii = i.ravel()[:, None] + off[:, 0]
    jj = (j.ravel()[:, None] + off[:, 1]) % nt
    kk = k.ravel()[:, None] + off[:, 2]
    return (ii * nt + jj) * (nz + 1) + kk


def _snap_walls(pts, cells, label, tubes, centre):
    """Move the vertices on each tube's stair-stepped wall onto the tube's round surface
    (in the xy plane, at the vertex's height), so walls are faceted curves as a mesher
    makes them, not grid planes; halved until no tet folds."""
    corners = _hex_corners(cells)
    lab = np.broadcast_to(label[:, None], corners.shape).ravel()
    ids = corners.ravel()
    kept = np.zeros(len(pts), bool)
    kept[ids[lab < 0]] = True
    big = np.iinfo(np.int64).max
    lo = np.full(len(pts), big)
    hi = np.full(len(pts), -1)
    rem = lab >= 0
    np.minimum.at(lo, ids[rem], lab[rem])
    np.maximum.at(hi, ids[rem], lab[rem])
    wall = kept & (lo == hi) & (lo < len(tubes))  # on the wall of exactly one tube
    target = pts.copy()
    for t, c in enumerate(centre):
        m = wall & (lo == t)
        cx, cy = c(pts[m, 2])
        v = np.stack([pts[m, 0] - cx, pts[m, 1] - cy], axis=1)
        ln = np.maximum(np.linalg.norm(v, axis=1), 1e-12)[:, None]
        target[m, :2] = np.stack([cx, cy], axis=1) + v / ln * tubes[t, 2]
    hexes = corners[label < 0]
    from .gen_grid import KUHN
    local = hexes[:, KUHN].reshape(-1, 4)
    for f in (1.0, 0.75, 0.5, 0.25, 0.0):  # keep the grid valid: no folded kept tet
        p = pts + f * (target - pts)
        a, b, cc, d = (p[local[:, i]] for i in range(4))
        vol = np.einsum("ij,ij->i", np.cross(b - a, cc - a), d - a)
        if (vol > 1e-9).all() or (vol < -1e-9).all():
            return p
    return pts


def make_channel_cylinder(size: int = 4, seed: int = 0, channels: int = 10, split: str = "kuhn",
                          float32: bool = True) -> TetMesh:
    """A cylinder r <= 1, z in [0, 2] with a central bore (r < 0.18) and ``channels`` seeded
    tubes along z (straight or wavy; through, blind or closed) and one radial cross channel
    joining a tube to the bore at mid height, on a polar hex grid of
    ``channel_cylinder_cells(size)`` cells split into 6 (``split="kuhn"``) or 5 tets.

    Tets: 6 (or 5) per kept hex; size 4, seed 0: about 12k. ``float32`` rounds the
    coordinates as a float32 file stores them. Field "temperature": hot near the channels'
    axis, rising along z.
    """
    if int(size) < 2:
        raise ValueError(f"channel_cylinder: size must be >= 2, got {size}")
    nr, nt, nz = channel_cylinder_cells(size)
    if split == "five" and nt % 2:
        raise ValueError("a 5-tet split needs an even angular count")
    rng = np.random.default_rng(seed)
    r = BORE + (RADIUS - BORE) * np.linspace(0.0, 1.0, nr + 1)
    th = 2 * np.pi * np.arange(nt) / nt
    z = np.linspace(0.0, HEIGHT, nz + 1)
    R, T, Z = np.meshgrid(r, th, z, indexing="ij")
    pts = np.stack([R * np.cos(T), R * np.sin(T), Z], axis=-1).reshape(-1, 3)
    tets = hex_tets((nr, nt, nz), split, periodic=(False, True, False))
    per = 6 if split == "kuhn" else 5
    # hex centres in cylinder coordinates (cells come out in C order)
    rc = 0.5 * (r[:-1] + r[1:])
    tc = 2 * np.pi * (np.arange(nt) + 0.5) / nt
    zc = 0.5 * (z[:-1] + z[1:])
    RC, TC, ZC = np.meshgrid(rc, tc, zc, indexing="ij")
    xc, yc = RC * np.cos(TC), RC * np.sin(TC)
    label = np.full(RC.shape, -1)  # -1: kept hex, t: inside tube t, len(tubes): the duct
    tubes = _tubes(rng, int(channels))
    centre = []
    for t, (x0, y0, rad, wave, ph, z0, z1) in enumerate(tubes):  # a loop over the few channels, not cells
        def c(zv, x0=x0, y0=y0, wave=wave, ph=ph):
            return x0 + wave * np.sin(2 * np.pi * zv / HEIGHT + ph), y0 + wave * np.cos(2 * np.pi * zv / HEIGHT + ph)
        centre.append(c)
        cx, cy = c(ZC)
        label[(label < 0) & (np.hypot(xc - cx, yc - cy) < rad) & (ZC > z0) & (ZC < z1)] = t
    if len(tubes):  # a radial duct from the first tube to the bore at mid height
        a0 = np.arctan2(tubes[0, 1], tubes[0, 0])
        dth = np.angle(np.exp(1j * (TC - a0)))
        duct = (np.abs(dth) * RC < 0.07 * RADIUS) & (RC < np.hypot(tubes[0, 0], tubes[0, 1])) & \
            (np.abs(ZC - 0.5 * HEIGHT) < 0.12 * HEIGHT)
        label[duct & (label < 0)] = len(tubes)
    label = label.ravel()
    pts = _snap_walls(pts, (nr, nt, nz), label, tubes, centre)
    keep = label < 0
    tets = tets.reshape(-1, per, 4)[keep].reshape(-1, 4)
    if float32:
        pts = pts.astype(np.float32).astype(np.float64)
    x, y, zz = pts.T
    temperature = 300.0 + 40.0 * zz / HEIGHT + 20.0 * np.exp(-((np.hypot(x, y) - 0.55) / 0.2) ** 2)
    return finish("channel_cylinder", pts, tets, {"temperature": temperature})
