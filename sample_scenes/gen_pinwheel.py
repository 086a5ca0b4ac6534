"""Three long bars in a pinwheel that occlude each other cyclically seen along z.

The classic 3-stick cycle: the bars' x-y projections are the three sides of an
equilateral triangle around the z axis, extended to long sticks; each bar climbs in z
along its length, so it passes above the next bar at one crossing and below the
previous bar at the other. No depth order of the three exists for a view down the z
axis, so a visibility sort must find (and break) the cycle.
"""
from __future__ import annotations

import numpy as np

from ..core.mesh.tetmesh import TetMesh
from .gen_grid import check_size, finish, hex_tets

HALF_LENGTH = 3.0  # each bar runs t in [-3, 3] along its direction
OFFSET = 0.6  # distance of each bar's axis from the z axis (triangle inradius)
SLOPE = 0.4  # dz/dt of each bar's axis
HALF_WIDTH = 0.15  # bar cross-section half width
EYE_HEIGHT = 12.0


def bar_axes() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(3, 3) foot point (closest to the z axis, at t = 0), (3, 3) unit direction,
    (3, 3) unit horizontal normal of each bar's axis; axis(t) = foot + t * dir + SLOPE t ez."""
    th = 2.0 * np.pi * np.arange(3) / 3.0
    d = np.stack([np.cos(th), np.sin(th), np.zeros(3)], 1)
    nrm = np.stack([np.sin(th), -np.cos(th), np.zeros(3)], 1)
    return OFFSET * nrm, d, nrm


def pinwheel_view() -> tuple[np.ndarray, np.ndarray]:
    """(eye, target) of a perspective view down the common axis in which the three bars
    overlap cyclically: eye (0, 0, 12) looking at the origin. Bar i passes in front of
    bar (i + 1) % 3 and behind bar (i + 2) % 3. The orthographic direction
    target - eye = (0, 0, -1) shows the same cycle."""
    return np.array([0.0, 0.0, EYE_HEIGHT]), np.zeros(3)


def pinwheel_bars_tet_count(size: int) -> int:
    return 3 if size == 1 else 3 * 6 * size


def make_pinwheel_bars(size: int = 1) -> TetMesh:
    """Three long, thin, disjoint bars in a pinwheel around the z axis (see
    ``pinwheel_view`` for the cyclic view).

    size 1: each bar is ONE long tet (a horizontal edge of width 0.3 at one end, a
    vertical one at the other, 6 long). size k > 1: each bar is a 0.3 x 0.3 box of k
    hexes along its length, 6 tets each. Tets: 3 for size 1, else 18 * size (meant to
    stay small; it scales only to stress-test cycle handling).
    Fields: "bar" (0, 1, 2, which bar) and "along" (-1 .. 1, position along the bar).
    """
    k = check_size("pinwheel_bars", size)
    foot, d, nrm = bar_axes()
    ez = np.array([0.0, 0.0, 1.0])
    w, L = HALF_WIDTH, HALF_LENGTH
    pts, tets, bar, along = [], [], [], []
    for i in range(3):  # three bars
        axis = lambda t: foot[i] + np.multiply.outer(t, d[i] + SLOPE * ez)  # noqa: E731
        if k == 1:
            p = np.stack([axis(-L) - w * nrm[i], axis(-L) + w * nrm[i], axis(L) - w * ez, axis(L) + w * ez])
            t = np.array([[0, 1, 2, 3]])
            s = np.array([-1.0, -1.0, 1.0, 1.0])
        else:
            tt = np.linspace(-L, L, k + 1)
            a, b = np.meshgrid([-w, w], [-w, w], indexing="ij")
            p = axis(tt)[:, None, None, :] + a[None, :, :, None] * nrm[i] + b[None, :, :, None] * ez
            p = p.reshape(-1, 3)
            t = hex_tets((k, 1, 1), "kuhn")
            s = np.repeat(tt / L, 4)
        tets.append(t + sum(len(q) for q in pts))
        pts.append(p)
        bar.append(np.full(len(p), float(i)))
        along.append(s)
    pts = np.concatenate(pts)
    # Each bar's frame handedness differs by construction: orient each tet.
    return finish("pinwheel_bars", pts, np.concatenate(tets),
                  {"bar": np.concatenate(bar), "along": np.concatenate(along)}, orient="per_tet")
