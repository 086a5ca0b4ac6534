"""The viewport's volume source inside Blender, with the worker thread on (as in the
interactive UI): the first view is sorted at once, a new view returns the previous order
immediately (checked without Blender in test_background_sort.py), and once the worker is done the same result object holds the order that a
synchronous sort gives for the new view; a view with the same interface signs keeps that
order without a sort; the panel line names the kernel."""
import pytest

from blender_harness import blender_zip, run_in_blender  # noqa: F401 (fixture)

pytestmark = pytest.mark.blender


def test_volume_source_sorts_on_a_worker_thread(blender_zip, tmp_path):
    script = """
        import importlib
        import numpy as np
        vs = importlib.import_module(ADDON + ".operators.volume_source")
        storage = importlib.import_module(ADDON + ".operators.storage")
        native = importlib.import_module(ADDON + ".core.native")
        bpy.ops.wm.read_homefile(use_empty=True)
        bpy.ops.tetra.add_sample(sample="tunnel_block")
        ob = bpy.context.active_object
        ob.tetra.candidates = 3
        bpy.ops.tetra.convexify()
        vs._use_worker = lambda: True
        src = vs.make_source(ob)
        a, b = np.array([9.0, -7.0, 5.0, 1.0]), np.array([-6.0, 8.0, -3.0, 1.0])
        first = src.sort(a)
        order_a = np.array(first.order)
        second = src.sort(b)  # returns at once; the worker sorts b
        ok = src.sort.state["sorter"].wait(60)
        order_b = np.array(second.order)
        want_b = vs.object_sort(ob, eye=b[:3]).order
        c = np.array([12.3, 3.1, -7.2, 1.0])  # no group resolved by ray windows there
        src.sort(c)
        ok = ok and src.sort.state["sorter"].wait(60)
        order_c = np.array(second.order)
        gen = src.sort.state["sorter"].generation
        third = src.sort(c + [1e-6, -1e-6, 1e-6, 0])  # the same plane signs as c: no new order
        ok = ok and src.sort.state["sorter"].wait(60)
        reuse = src.sort.state["reuse"]
        want_c = vs.object_sort(ob, eye=c[:3] + [1e-6, -1e-6, 1e-6]).order
        want_a = vs.object_sort(ob, eye=a[:3]).order
        report({"ok": ok, "first_is_a": bool(np.array_equal(order_a, want_a)),
                "now_b": bool(np.array_equal(order_b, want_b)),
                "differ": not np.array_equal(want_a, want_b), "kernel": vs.last_sort_info(ob).get("kernel"),
                "label": native.label(), "sorted": reuse.sorted, "reused": reuse.reused,
                "same_generation": src.sort.state["sorter"].generation == gen,
                "third_is_c": bool(np.array_equal(np.array(third.order), want_c) and np.array_equal(order_c, want_c))})
    """
    res = run_in_blender(script, user_dir=tmp_path / "user")
    assert res["ok"] and res["first_is_a"] and res["now_b"] and res["differ"], res
    assert res["kernel"] == "native" and res["label"].startswith("Kernels: native"), res
    # the last view changes no interface sign: its order is c's, kept without a sort
    assert res["sorted"] == 3 and res["reused"] == 1 and res["same_generation"] and res["third_is_c"], res
