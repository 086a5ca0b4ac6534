"""Sample tetrahedral meshes, generated with numpy: the registry and one entry point.

Every generator is ``make_<name>(size: int = <default>) -> TetMesh`` with positively
oriented, conforming tets (interior faces shared by exactly two tets), welded vertices
(except the O-grid seam, on purpose) and at least one point scalar field. ``size``
sets the resolution; ``tet_count(name, size)`` gives the exact tet count without
building the mesh and ``size_for(name, n_tets)`` the smallest size reaching a count.

    name           tets(size)                default size -> tets   1M at size   field(s)
    gears          1440 s^3                  3 -> 38,880             9            stress
    blunt_fin      96 s^3                    6 -> 20,736             22           density
    cavity_sphere  36 s^3                    9 -> 26,244             31           density
    tunnel_block   948 s^3                   3 -> 25,596             11           temperature
    pinwheel_bars  3 (s = 1), else 18 s      1 -> 3                  (stays small) bar, along
    oring_seam     5 s^2 (6 s + 1)           10 -> 30,500            33           pressure
    cube_grid      6 s^3 (or 6 * keep.sum()) 4 -> 384                56           linear = x + 2y + 3z
"""
from __future__ import annotations

from ..core.mesh.tetmesh import TetMesh
from .gen_blocks import cube_grid_tet_count, make_cube_grid, make_tunnel_block, tunnel_block_tet_count
from .gen_flow import blunt_fin_tet_count, make_blunt_fin
from .gen_gears import gears_tet_count, make_gears
from .gen_oring import make_oring_seam, oring_seam_tet_count
from .gen_pinwheel import make_pinwheel_bars, pinwheel_bars_tet_count, pinwheel_view
from .gen_shell import cavity_sphere_tet_count, make_cavity_sphere

SAMPLES = {
    "gears": make_gears,
    "blunt_fin": make_blunt_fin,
    "cavity_sphere": make_cavity_sphere,
    "tunnel_block": make_tunnel_block,
    "pinwheel_bars": make_pinwheel_bars,
    "oring_seam": make_oring_seam,
    "cube_grid": make_cube_grid,
}

# Default size of each sample (what make_sample uses when size is None).
DEFAULT_SIZES = {"gears": 3, "blunt_fin": 6, "cavity_sphere": 9, "tunnel_block": 3,
                 "pinwheel_bars": 1, "oring_seam": 10, "cube_grid": 4}

_TET_COUNTS = {
    "gears": gears_tet_count,
    "blunt_fin": blunt_fin_tet_count,
    "cavity_sphere": cavity_sphere_tet_count,
    "tunnel_block": tunnel_block_tet_count,
    "pinwheel_bars": pinwheel_bars_tet_count,
    "oring_seam": oring_seam_tet_count,
    "cube_grid": cube_grid_tet_count,
}

# Smallest size each generator accepts.
MIN_SIZES = {"gears": 2, "cavity_sphere": 2}


def _check_name(name: str) -> str:
    if name not in SAMPLES:
        raise KeyError(f"unknown sample {name!r}; known samples: {', '.join(SAMPLES)}")
    return name


def make_sample(name: str, size: int | None = None, **options) -> TetMesh:
    """Build sample ``name`` at ``size`` (its default when None); ``options`` go to
    the generator (e.g. ``helix_deg`` for the gears)."""
    _check_name(name)
    return SAMPLES[name](size=DEFAULT_SIZES[name] if size is None else size, **options)


def tet_count(name: str, size: int | None = None) -> int:
    """The exact number of tets ``make_sample(name, size)`` produces."""
    _check_name(name)
    return _TET_COUNTS[name](DEFAULT_SIZES[name] if size is None else int(size))


def size_for(name: str, n_tets: int) -> int:
    """The smallest size whose sample has at least ``n_tets`` tets."""
    _check_name(name)
    count = _TET_COUNTS[name]
    lo = MIN_SIZES.get(name, 1)
    if count(lo) >= n_tets:
        return lo
    hi = lo + 1
    while count(hi) < n_tets:  # counts grow with size: double, then bisect
        lo, hi = hi, 2 * hi
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if count(mid) < n_tets else (lo, mid)
    return hi


__all__ = ["SAMPLES", "DEFAULT_SIZES", "make_sample", "tet_count", "size_for", "pinwheel_view",
           "make_gears", "make_blunt_fin", "make_cavity_sphere", "make_tunnel_block",
           "make_pinwheel_bars", "make_oring_seam", "make_cube_grid"]
