"""Dropping a series onto the viewport, and loading it without a window, through the built
extension: the file handler takes .pvd and .series files (in the 3D viewport only), the
import operator called as a drop calls it (directory + files, or filepath) makes one object
of the 3-step series, the load operator reads inline in background Blender, and a load
cancelled between steps leaves no object and says where it stopped."""
import pytest

from blender_harness import blender_zip, run_in_blender  # noqa: F401  (session fixture)
from tetra_convexify.sample_scenes.gen_series import write_series

pytestmark = pytest.mark.blender

DROP = r'''
import json, os, sys
from types import SimpleNamespace
pvd, series_file = ARGS
si = sys.modules[ADDON + ".operators.series_import"]
core_series = sys.modules[ADDON + ".core.mesh.series"]
core_load = sys.modules[ADDON + ".core.mesh.series_load"]
out = {}

fh = bpy.types.IO_FH_tetra
exts = fh.bl_file_extensions.split(";")
out["handler_op"] = fh.bl_import_operator
out["accepts"] = {p: any(p.lower().endswith(e) for e in exts) for p in (pvd, series_file, "a.txt")}
out["poll"] = [fh.poll_drop(SimpleNamespace(area=a)) for a in
               (SimpleNamespace(type="VIEW_3D"), SimpleNamespace(type="IMAGE_EDITOR"), None)]

def series_objects():
    return [(o.name, o.tetra_series.n_steps, json.loads(o.data["tetra_series_meta"])["storage"])
            for o in bpy.data.objects if "tetra_series_meta" in o.data]

# a drop of the .pvd: Blender sets directory and files
bpy.ops.wm.read_homefile(use_empty=True)
out["dir_files"] = sorted(bpy.ops.import_mesh.tetra(directory=os.path.dirname(pvd), files=[{"name": os.path.basename(pvd)}]))
out["dir_files_objects"] = series_objects()
out["dir_files_count"] = len(bpy.data.objects)
# a drop onto an operator taking one path: filepath
bpy.ops.wm.read_homefile(use_empty=True)
out["filepath"] = sorted(bpy.ops.import_mesh.tetra(filepath=series_file, series_storage="RELATIVE"))
out["filepath_objects"] = series_objects()

# the load operator without a window reads inline
bpy.ops.wm.read_homefile(use_empty=True)
load = core_load.SeriesLoad([(core_series.Series.open(pvd), True)])
si._pending.append(si.PendingSeries(load, [pvd], None))
out["invoke_in_background"] = sorted(bpy.ops.tetra.load_series("INVOKE_DEFAULT"))
out["invoke_objects"] = series_objects()
out["pending_left"] = len(si._pending)

# Esc while step 1 is read (the load stops before step 2): no object, no mesh, a clear report
bpy.ops.wm.read_homefile(use_empty=True)
s = core_series.Series.open(pvd)
load = core_load.SeriesLoad([(s, True)])
read = s._read
s._read = lambda step: (load.cancel() if step.index == 1 else None, read(step))[1]
reports = []
op = SimpleNamespace(report=lambda kind, msg: reports.append((sorted(kind), msg)))
load.run()
out["cancel_objects"] = [o.name for o in si.finish(op, bpy.context, si.PendingSeries(load, [pvd], None))]
out["cancel_reports"] = reports
out["cancel_left"] = [len(bpy.data.objects), len(bpy.data.meshes)]
report(out)
'''


def test_a_dropped_series_imports_as_one_object_and_a_cancelled_load_leaves_nothing(blender_zip, tmp_path):
    w = write_series(tmp_path / "data", 3)
    res = run_in_blender(DROP, user_dir=tmp_path / "user", args=[w["pvd"], w["series"]])
    assert res["handler_op"] == "import_mesh.tetra"
    assert res["accepts"] == {str(w["pvd"]): True, str(w["series"]): True, "a.txt": False}, res["accepts"]
    assert res["poll"] == [True, False, False]
    assert res["dir_files"] == ["FINISHED"] and res["dir_files_count"] == 1
    assert res["dir_files_objects"] == [["flow", 3, "packed"]], res
    assert res["filepath"] == ["FINISHED"] and res["filepath_objects"] == [["flow", 3, "relative"]], res
    assert res["invoke_in_background"] == ["FINISHED"] and res["invoke_objects"] == [["flow", 3, "packed"]]
    assert res["pending_left"] == 0
    assert res["cancel_objects"] == [] and res["cancel_left"] == [0, 0]
    (kind, msg), = res["cancel_reports"]
    assert kind == ["WARNING"] and "cancelled after 2 of 3 steps" in msg and "nothing was added" in msg, msg
