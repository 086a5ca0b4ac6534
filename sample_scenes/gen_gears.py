"""Two meshing helical gears: the main demo mesh (concave, two components, a bore each).

Each gear is a polar structured grid (radial x angular x axial hexes, periodic in angle)
from the bore circle out to an involute tooth profile, extruded along z with a twist
(helix angle ``HELIX_DEG``) and split 6 tets per hex. The second gear turns the other
way at the gear ratio, so the pair meshes at every height with backlash and tip
clearance and never touches.
"""
from __future__ import annotations

import numpy as np

from ..core.mesh.tetmesh import TetMesh
from .gen_grid import check_size, finish, grid_point_shape, hex_tets

MODULE = 1.0
TEETH = (16, 24)  # gear A at the origin, gear B at (CENTER_DISTANCE, 0)
PRESSURE_DEG = 20.0
HELIX_DEG = 20.0
ADDENDUM = 1.0 * MODULE
DEDENDUM = 1.25 * MODULE  # > addendum: tip clearance at the root
THICKNESS = 0.42  # tooth arc thickness at the pitch circle, fraction of the pitch (0.5 = no backlash)
BORE = 0.4  # bore radius / pitch radius
FACE_WIDTH = 8.0 * MODULE  # gear height along z
ARC_WEIGHT_CAP = 3.0
CENTER_DISTANCE = MODULE * (TEETH[0] + TEETH[1]) / 2.0


def _inv(phi):
    return np.tan(phi) - phi


FILLET = 0.3  # the root fillet widens the tooth base by this fraction of the root land


def tooth_half_angle(r, teeth: int) -> np.ndarray:
    """Half angular thickness of a tooth at radius r in [root, tip]: an involute above
    the base circle and, below it, a straight fillet flaring out to the root circle
    (never radial, so the outline's angle always advances)."""
    r = np.asarray(r, dtype=np.float64)
    rp = MODULE * teeth / 2.0
    alpha = np.radians(PRESSURE_DEG)
    rb = rp * np.cos(alpha)
    r_root = rp - DEDENDUM
    psi_p = THICKNESS * np.pi / teeth
    phi = np.arccos(np.clip(rb / np.maximum(r, rb), -1.0, 1.0))
    psi = psi_p + _inv(alpha) - _inv(phi)
    psi_b = psi_p + _inv(alpha)
    flare = FILLET * (np.pi / teeth - psi_b) * np.clip((rb - r) / (rb - r_root), 0.0, 1.0)
    return psi + flare


def _tooth_outline(teeth: int, cells: int) -> np.ndarray:
    """(cells, 2) outer nodes of one tooth period, from the gap centre at -pi/N on.

    Node spacing follows angle plus arc length, the arc-length share capped at
    ARC_WEIGHT_CAP times the angular one: flanks get nodes, yet the angular step
    between nodes stays above 1 / (1 + cap) of the uniform one."""
    rp = MODULE * teeth / 2.0
    r_root, r_tip = rp - DEDENDUM, rp + ADDENDUM
    half = np.pi / teeth
    rf = np.linspace(r_root, r_tip, 96)
    psi = tooth_half_angle(rf, teeth)
    if psi[-1] <= 0:
        raise ValueError(f"gears: teeth of a {teeth}-tooth gear come to a point")
    # Outline in polar (angle, radius): root land, rising flank, tip land, falling flank, root land.
    ang = np.concatenate([np.linspace(-half, -psi[0], 24), -psi[1:], np.linspace(-psi[-1], psi[-1], 24)[1:],
                          psi[::-1][1:], np.linspace(psi[0], half, 24)[1:]])
    rad = np.concatenate([np.full(24, r_root), rf[1:], np.full(23, r_tip), rf[::-1][1:], np.full(23, r_root)])
    if np.any(np.diff(ang) <= 0):
        raise ValueError("gears: tooth outline does not advance in angle")
    xy = np.stack([rad * np.cos(ang), rad * np.sin(ang)], axis=1)
    d_arc = np.linalg.norm(np.diff(xy, axis=0), axis=1) / (2.0 * half * rp)
    d_ang = np.diff(ang) / (2.0 * half)
    w = d_ang + np.minimum(d_arc, ARC_WEIGHT_CAP * d_ang)
    u = np.concatenate([[0.0], np.cumsum(w)]) / w.sum()
    target = np.arange(cells) / cells
    a = np.interp(target, u, ang)
    r = np.interp(target, u, rad)
    return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)


def _gear_points(teeth: int, size: int, center, phase: float, twist_rate: float):
    """Grid points (nr+1, ntheta, nz+1, 3) of one gear and its parameter arrays."""
    nr, per_tooth, nz = size, 3 * size, 2 * size
    rp = MODULE * teeth / 2.0
    outline = _tooth_outline(teeth, per_tooth)  # one tooth period, centred on angle 0
    k = np.arange(teeth)
    rot = 2.0 * np.pi * k / teeth
    c, s = np.cos(rot)[:, None], np.sin(rot)[:, None]
    outer = np.stack([c * outline[:, 0] - s * outline[:, 1], s * outline[:, 0] + c * outline[:, 1]], -1).reshape(-1, 2)
    # Straight radial grid lines from the bore to each outline node: every 2D cell then
    # has two vertices on each of two rays in angular order, so it is convex.
    th = np.arctan2(outer[:, 1], outer[:, 0])
    inner = BORE * rp * np.stack([np.cos(th), np.sin(th)], axis=1)
    rho = np.linspace(0.0, 1.0, nr + 1)
    xy = inner[None] + rho[:, None, None] * (outer - inner)[None]  # (nr+1, nth, 2)
    z = np.linspace(0.0, FACE_WIDTH, nz + 1)
    ang = phase + twist_rate * z  # helix: the section turns with height
    ca, sa = np.cos(ang), np.sin(ang)
    x = ca[None, None, :] * xy[..., 0:1] - sa[None, None, :] * xy[..., 1:2]
    y = sa[None, None, :] * xy[..., 0:1] + ca[None, None, :] * xy[..., 1:2]
    zz = np.broadcast_to(z, x.shape)
    pts = np.stack([x + center[0], y + center[1], zz], axis=-1)
    return pts, (nr, len(outer), nz)


def gears_tet_count(size: int) -> int:
    # per gear 6 * nr * ntheta * nz = 6 * size * (3 size * teeth) * (2 size)
    return 36 * size**3 * sum(TEETH)


def make_gears(size: int = 3, helix_deg: float = HELIX_DEG) -> TetMesh:
    """A pair of meshing helical involute gears (16 and 24 teeth, module 1, pressure
    angle 20 and helix 20 degrees, face width 8, backlash from a 0.42-pitch tooth, a
    straight root fillet) with bores: two components, concave tooth gaps. Over the
    face width each gear turns by about 0.93 of a tooth pitch, so seen along the axis
    the slanted teeth overlap.

    Gear A is centred on the z axis, gear B at (20, 0, z); both span z in [0, 8]. Per
    gear the grid has size radial, 3*size per tooth angular and 2*size axial cells.
    Tets: 1440 * size**3 (size 2: 11,520; size 3: 38,880; size 9: 1,049,760).
    helix_deg=0 gives straight spur teeth (same grid and counts).
    Field "stress": a von-Mises-like load, torsion rising with radius, plus contact
    stress along the pitch line where the teeth mesh and bending stress at the tooth
    roots next to it.
    """
    s = check_size("gears", size, minimum=2)
    if not -45.0 < helix_deg < 45.0:
        raise ValueError(f"gears: helix_deg must be in (-45, 45), got {helix_deg}")
    tb = np.tan(np.radians(helix_deg))
    ra, rb = MODULE * TEETH[0] / 2.0, MODULE * TEETH[1] / 2.0
    parts = [
        _gear_points(TEETH[0], s, (0.0, 0.0), 0.0, tb / ra),
        # B's gap faces A's tooth on the line of centres; it turns the other way.
        _gear_points(TEETH[1], s, (CENTER_DISTANCE, 0.0), np.pi + np.pi / TEETH[1], -tb / rb),
    ]
    pts, tets, stress, offset = [], [], [], 0
    for (p, cells), cx, rp in zip(parts, (0.0, CENTER_DISTANCE), (ra, rb)):
        t = hex_tets(cells, "kuhn", periodic=(False, True, False))
        assert grid_point_shape(cells, (False, True, False)) == p.shape[:3]
        pts.append(p.reshape(-1, 3))
        stress.append(_stress(pts[-1], cx, rp, ra))
        tets.append(t + offset)
        offset += len(pts[-1])
    return finish("gears", np.concatenate(pts), np.concatenate(tets), {"stress": np.concatenate(stress)})


def _stress(p: np.ndarray, cx: float, rp: float, ra: float) -> np.ndarray:
    """Stress-like field of one gear centred at (cx, 0) with pitch radius rp."""
    x, y, z = p.T
    r = np.hypot(x - cx, y)
    torsion = 40.0 * r / (rp + ADDENDUM)
    pitch_point_dist = np.hypot(x - ra, y)  # the contact line x = ra, y = 0
    contact = 260.0 * np.exp(-((pitch_point_dist / (0.8 * MODULE)) ** 2))
    root = np.exp(-(((r - (rp - DEDENDUM)) / (0.5 * MODULE)) ** 2))
    bending = 120.0 * root * np.exp(-((pitch_point_dist / (3.0 * MODULE)) ** 2))
    return torsion + contact + bending + 5.0 * (z / FACE_WIDTH)
