"""The viewport's draw handler on a series (GPU draw call stubbed, so no GPU is needed):
a new step or field of the same geometry re-packs the data and keeps the order; a step with
other points sorts again. The packed data must be that of the step shown."""
import numpy as np
import pytest

from tetra_convexify.core.mesh.series import Series
from tetra_convexify.core.visibility.sort import sort_view
from tetra_convexify.core.visibility.sortgraph import build_sort_graph
from tetra_convexify.gpu_draw import handler, packing, registry
from tetra_convexify.gpu_draw.renderer import VolumeRenderer
from tetra_convexify.sample_scenes.gen_series import write_series


@pytest.fixture()
def stub_draw(monkeypatch):
    monkeypatch.setattr(VolumeRenderer, "draw", lambda self, *a, **k: None)
    monkeypatch.setattr(VolumeRenderer, "set_tables", lambda self, table: None)
    registry.clear()
    yield
    registry.clear()


def test_step_and_field_changes_do_not_resort(tmp_path, stub_draw):
    w = write_series(tmp_path, 4, cells=(4, 3, 3), moving_from=3)
    s = Series.open(w["pvd"])
    sorts = []
    view = np.eye(4)
    view[:3, 3] = [-2.0, 1.5, -1.2]

    def source(i, field):
        geo = s.geometry(i)
        graph = build_sort_graph(geo, None)

        def sort(e):
            sorts.append(i)
            return sort_view("nc", geo, graph, eye=e[:3] / e[3])
        return registry.VolumeSource(mesh=s.step_mesh(i), field=field, table=lambda: "table", sort=sort,
                                     version=hash(s.geometry_key(i)), light={"ambient": 1.0})

    def show(i, field):
        registry.set_source("ob", source(i, field))
        entry = registry._ENTRIES["ob"]
        handler.draw_entry(entry, view, np.eye(4), True, np.eye(4))
        return entry

    e = show(0, "pressure")
    assert sorts == [0]
    for i, field in ((1, "pressure"), (2, "pressure"), (2, "temperature"), (1, "velocity_magnitude")):
        e = show(i, field)
        # what was packed is this step's field (texel 4: the cell value, or the affine point field)
        m = s.step_mesh(i)
        tex = e.renderer._static["tet_data"].reshape(-1, 4)[: m.n_tets * packing.TEXELS_PER_TET]
        scal = tex.reshape(m.n_tets, packing.TEXELS_PER_TET, 4)[:, 4]
        if field in m.cell_data:
            assert np.allclose(scal[:, 3], m.cell_data[field], atol=1e-6) and not np.any(scal[:, :3])
        else:
            c = m.centroids - m.bounds.mean(0)
            want = m.point_data[field][m.tets].mean(1)  # affine field at the centroid = mean of corners
            assert np.allclose((scal[:, :3] * c).sum(1) + scal[:, 3], want, atol=1e-5)
    assert sorts == [0]  # four changes of step or field, no sort
    show(3, "pressure")  # the points moved: another geometry, sorted again
    assert sorts == [0, 3]
