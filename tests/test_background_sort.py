"""BackgroundSorter (the viewport's sort thread): request() never waits for a running
sort, shows the last finished order meanwhile, sorts only the newest of the views asked
for while busy, and hands a worker's exception to the caller; with the real sort, the
worker's order for a view equals the synchronous one."""
import threading

import numpy as np
import pytest

from tetra_convexify.core.visibility.background import BackgroundSorter


class SlowSort:
    """sort(view) -> ("order for", view), blocking on a gate after the first call."""

    def __init__(self):
        self.gate = threading.Event()
        self.started = threading.Event()
        self.calls = []

    def __call__(self, view):
        self.calls.append(view)
        if len(self.calls) > 1:
            self.started.set()
            assert self.gate.wait(10)
        return type("R", (), {"order": ("order for", view)})()


def test_request_returns_the_last_order_while_the_worker_sorts_and_coalesces():
    slow = SlowSort()
    bs = BackgroundSorter(slow)
    live = bs.request("a", "A")  # first view: synchronous
    assert live.order == ("order for", "A") and bs.idle()
    assert bs.request("a", "A").order == ("order for", "A") and slow.calls == ["A"]  # same view: no sort
    bs.request("b", "B")
    assert slow.started.wait(10)  # the worker is inside sort("B"), blocked
    for k in "cde":  # the eye moves on: each request returns at once with the old order
        assert bs.request(k, k.upper()).order == ("order for", "A")
    assert not bs.idle()
    slow.gate.set()
    assert bs.wait(10) and bs.idle()
    assert live.order == ("order for", "E")  # the same live object now shows the newest view
    assert slow.calls == ["A", "B", "E"]  # C and D were superseded before they started


def test_worker_errors_reach_the_caller():
    def sort(view):
        if view == "bad":
            raise ValueError("broken view")
        return type("R", (), {"order": view})()

    bs = BackgroundSorter(sort)
    bs.request(1, "ok")
    bs.request(2, "bad")
    with pytest.raises(ValueError, match="broken view"):
        bs.wait(10)
    assert bs.request(1, "ok").order == "ok"  # reported once; the last good order stays


@pytest.mark.parametrize("kernel_name", ["numpy", "native"])
def test_worker_order_equals_the_synchronous_sort(kernel_name, monkeypatch):
    from tetra_convexify.core import native
    from tetra_convexify.core.visibility.mpvo import mpvo_order
    from tetra_convexify.core.visibility.sortgraph import build_sort_graph
    from tetra_convexify.sample_scenes.gen_blocks import tunnel_keep
    from tetra_convexify.sample_scenes.gen_blocks import voxel_mesh_and_boxes

    monkeypatch.setenv(native.ENV_KERNEL, kernel_name)
    mesh, conv = voxel_mesh_and_boxes(tunnel_keep(2))
    g = build_sort_graph(mesh, conv)
    bs = BackgroundSorter(lambda v: mpvo_order(g, mesh=mesh, **v))
    views = [{"eye": np.array([9.0, -3, 4])}, {"direction": np.array([0.3, 0.1, -1])}, {"eye": np.array([-5.0, 7, 2])}]
    bs.request(0, views[0])
    for i, v in enumerate(views[1:], 1):
        bs.request(i, v)
        assert bs.wait(30)
        assert np.array_equal(bs.live.order, mpvo_order(g, mesh=mesh, **v).order)
        assert bs.live.kernel == kernel_name
