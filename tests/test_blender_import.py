"""The import operator inside Blender, with the extension installed from the built zip:
every format and every sample; the tet mesh survives save and reload in a fresh process
after the source files are gone."""
import hashlib
import shutil

import meshio
import numpy as np
import pytest

from blender_harness import blender_zip, run_in_blender  # noqa: F401  (session fixture)
from tetra_convexify.core.mesh.readers import read_mesh
from tetra_convexify.core.mesh.writers import write_mesh
from tetra_convexify.sample_scenes.generators import SAMPLES, make_sample

pytestmark = pytest.mark.blender

FORMATS = {".vtu": "vtu", ".vtk": "vtk", ".msh": "gmsh", ".mesh": "medit", ".node": "tetgen"}

IMPORT_AND_SAVE = r'''
import json, sys
import numpy as np
files = json.loads(ARGS[0])
out = {}
bpy.ops.wm.read_homefile(use_empty=True)
storage = sys.modules[ADDON + ".operators.storage"]
for name, path in files.items():
    bpy.ops.import_mesh.tetra(filepath=path)
    ob = bpy.context.active_object
    m = storage.load_mesh(ob.data)
    out[name] = {"object": ob.name, "tets": m.n_tets, "points": m.n_points,
                 "surface_faces": len(ob.data.polygons), "is_tetra": ob.tetra.is_tetra,
                 "fields": sorted(m.point_data), "attrs": sorted(a.name for a in ob.data.attributes if a.domain == "POINT" and a.data_type == "FLOAT"),
                 "tets_sha": __import__("hashlib").sha256(np.ascontiguousarray(m.tets, np.int64).tobytes()).hexdigest()}
bpy.ops.wm.save_as_mainfile(filepath=ARGS[1])
report(out)
'''

RELOAD = r'''
import hashlib, sys
import numpy as np
bpy.ops.wm.open_mainfile(filepath=ARGS[0])
storage = sys.modules[ADDON + ".operators.storage"]
out = {}
for ob in bpy.data.objects:
    if ob.tetra.is_tetra:
        m = storage.load_mesh(ob.data)
        out[ob.name] = {"tets": m.n_tets, "points": m.n_points,
                        "tets_sha": hashlib.sha256(np.ascontiguousarray(m.tets, np.int64).tobytes()).hexdigest()}
report(out)
'''


def _sha(tets):
    return hashlib.sha256(np.ascontiguousarray(tets, np.int64).tobytes()).hexdigest()


def test_import_every_format_and_sample_save_reload(blender_zip, tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    files, expect = {}, {}
    # Every format, on one small concave sample.
    base = make_sample("tunnel_block", 2)
    for ext, fmt in FORMATS.items():
        p = src / f"block_{fmt}{ext}"
        meshio.write(str(p), meshio.Mesh(base.points, [("tetra", base.tets)]), file_format=fmt)
        raw = meshio.read(str(p), file_format=fmt)  # independent count
        files[f"block_{fmt}"] = str(p)
        expect[f"block_{fmt}"] = (sum(len(b.data) for b in raw.cells if b.type == "tetra"), len(raw.points))
    # Every sample, as .off (classic format), counted from the file's header.
    for name in SAMPLES:
        p = src / f"{name}.off"
        write_mesh(make_sample(name, None), p)
        nv, nt = map(int, p.read_text().split("\n", 1)[0].split())
        files[name] = str(p)
        expect[name] = (nt, nv)
    blend = tmp_path / "saved.blend"
    got = run_in_blender(IMPORT_AND_SAVE, user_dir=tmp_path / "user", args=[__import__("json").dumps(files), str(blend)])
    for key, (nt, nv) in expect.items():
        g = got[key]
        assert (g["tets"], g["points"]) == (nt, nv), key
        assert g["is_tetra"]
        ref = read_mesh(files[key])
        assert g["surface_faces"] == len(ref.boundary_faces), key
        assert g["tets_sha"] == _sha(ref.tets), key
        assert set(ref.point_data) <= set(g["attrs"]), key  # every field is an attribute
    # "Another machine": the source files are gone, a fresh process reloads the .blend.
    shutil.rmtree(src)
    back = run_in_blender(RELOAD, user_dir=tmp_path / "user", args=[str(blend)])
    assert len(back) == len(expect)
    for key in expect:
        obname = got[key]["object"]
        assert back[obname]["tets_sha"] == got[key]["tets_sha"]
        assert (back[obname]["tets"], back[obname]["points"]) == expect[key]


BAD_IMPORT = r'''
import json
bpy.ops.wm.read_homefile(use_empty=True)
msgs = {}
for path in ARGS:
    try:
        bpy.ops.import_mesh.tetra(filepath=path)
        msgs[path] = "no error"
    except RuntimeError as e:  # how a script sees an operator's ERROR report
        msgs[path] = str(e)
report({"msgs": msgs, "objects": len(bpy.data.objects)})
'''


def test_bad_files_report_clear_errors_in_blender(blender_zip, tmp_path):
    trunc = tmp_path / "trunc.off"
    trunc.write_text("4 1\n0 0 0 1\n1 0 0 1\n")
    vox = tmp_path / "vox.vtk"
    vox.write_text("# vtk DataFile Version 3.0\nv\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 8 double\n"
                   "0 0 0 1 0 0 0 1 0 1 1 0 0 0 1 1 0 1 0 1 1 1 1 1\nCELLS 1 9\n8 0 1 2 3 4 5 6 7\nCELL_TYPES 1\n11\n")
    before = {p: p.read_bytes() for p in (trunc, vox)}
    res = run_in_blender(BAD_IMPORT, user_dir=tmp_path / "user", args=[str(trunc), str(vox)])
    assert "truncated: header declares 4 vertices, file has 2" in res["msgs"][str(trunc)]
    assert "cannot be read as vtk" in res["msgs"][str(vox)]  # meshio's sys.exit() did not end Blender
    assert res["objects"] == 0
    assert all(p.read_bytes() == b for p, b in before.items())
