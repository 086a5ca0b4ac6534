"""The SPX proxy (a float32 cylinder with internal channels) and cutting with restarts."""
import numpy as np
import pytest

from tetra_convexify.core.convexify.check import check_convexification
from tetra_convexify.core.convexify.cutting import convexify
from tetra_convexify.sample_scenes.gen_channels import BORE, HEIGHT, RADIUS, make_channel_cylinder


def _cell_volumes(conv):
    """Signed volume of every cell from its own triangles (divergence theorem)."""
    out = []
    for c in range(conv.n_cells):  # a test over a few dozen cells
        t = conv.tris[conv.cell_tri_offsets[c]:conv.cell_tri_offsets[c + 1]]
        p = conv.verts[t]
        out.append(np.einsum("ij,ij->i", np.cross(p[:, 0], p[:, 1]), p[:, 2]).sum() / 6.0)
    return np.array(out)


@pytest.fixture(scope="module")
def proxy():
    return make_channel_cylinder(3, channels=6)


def test_proxy_is_a_float32_cylinder_with_channels(proxy):
    assert np.array_equal(proxy.points, proxy.points.astype(np.float32).astype(np.float64))
    assert np.all(proxy.volumes > 0)
    solid = np.pi * (RADIUS ** 2 - BORE ** 2) * HEIGHT
    assert 0.6 * solid < proxy.volume < solid  # channels removed, faceted walls inside the circle
    again = make_channel_cylinder(3, channels=6)
    assert np.array_equal(again.points, proxy.points) and np.array_equal(again.tets, proxy.tets)
    assert not np.array_equal(make_channel_cylinder(3, channels=6, seed=1).tets, proxy.tets)


@pytest.mark.parametrize("restarts", [1, 3])
def test_proxy_cells_fill_hull_minus_mesh_and_pass_the_checker(proxy, restarts):
    manifold3d = pytest.importorskip("manifold3d")
    conv = convexify(proxy, candidates=5, seed=0, restarts=restarts)
    assert check_convexification(proxy, conv) == []
    hull = manifold3d.Manifold.hull_points(proxy.points).volume()  # not through the exterior code
    vols = _cell_volumes(conv)
    assert np.all(vols > 0)
    assert vols.sum() == pytest.approx(hull - proxy.volume, rel=1e-6)


def test_restarts_are_seeded():
    mesh = make_channel_cylinder(2, channels=3)
    a = convexify(mesh, candidates=2, seed=4, restarts=3)
    b = convexify(mesh, candidates=2, seed=4, restarts=3)
    assert (a.n_cells, a.cuts) == (b.n_cells, b.cuts)
    assert np.array_equal(a.verts, b.verts)
