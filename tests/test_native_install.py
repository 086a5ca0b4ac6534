"""The compiled kernels inside Blender: the built zip installs the platform wheel
tetra_convexify_native, the add-on loads the library from it (not from the checkout),
passes its self-test and sorts a convexified sample with it; the order passes the ray
checker run in the same process."""
import pytest

from blender_harness import blender_zip, run_in_blender  # noqa: F401 (fixture)

pytestmark = pytest.mark.blender


def test_installed_extension_loads_and_runs_the_native_kernels(blender_zip, tmp_path):
    script = """
        import importlib, os
        os.environ.pop("TETRA_CONVEXIFY_KERNEL", None)
        os.environ.pop("TETRA_CONVEXIFY_NATIVE_LIB", None)
        native = importlib.import_module(ADDON + ".core.native")
        mpvo = importlib.import_module(ADDON + ".core.visibility.mpvo")
        sg = importlib.import_module(ADDON + ".core.visibility.sortgraph")
        chk = importlib.import_module(ADDON + ".core.visibility.order_check")
        blocks = importlib.import_module(ADDON + ".sample_scenes.gen_blocks")
        st = native.status()
        mesh, conv = blocks.voxel_mesh_and_boxes(blocks.tunnel_keep(2))
        g = sg.build_sort_graph(mesh, conv)
        view = {"eye": mesh.bounds[1] * 2.5}
        res = mpvo.mpvo_order(g, mesh=mesh, **view)
        c = chk.check_order(mesh, res.order, groups=res.groups, resolution=40, **view)
        report({"status": st, "kernel": res.kernel, "pairs": c.pairs, "violations": c.violations,
                "label": native.label()})
    """
    res = run_in_blender(script, user_dir=tmp_path / "user")
    st = res["status"]
    assert st["kernel"] == "native", st
    assert "wheel" in st["reason"] and "extensions" in st["library"], st
    assert res["kernel"] == "native" and res["label"].startswith("Kernels: native")
    assert res["pairs"] > 100 and res["violations"] == 0, res


def test_an_update_replaces_the_kernels_installed_before(blender_zip, tmp_path):
    # A user who had an older build installed: its kernel wheel (same extension version,
    # other library) sits in Blender's wheel folder. Blender keeps an installed wheel whose
    # dist-info it already has, so the new kernels must come with a new wheel version (the
    # source stamp, tools/build_native.py): the update replaces the old library, which
    # would otherwise fail to load and leave the numpy path running.
    site = tmp_path / "user" / "extensions" / ".local" / "lib" / "python3.11" / "site-packages"
    info = site / "tetra_convexify_native-0.1.0.dist-info"
    pkg = site / "tetra_convexify_native"
    info.mkdir(parents=True)
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "libtetra_kernels.so").write_bytes(b"an older library")
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: tetra_convexify_native\nVersion: 0.1.0\n")
    (info / "RECORD").write_text("tetra_convexify_native/__init__.py,,\ntetra_convexify_native/libtetra_kernels.so,,\n"
                                 "tetra_convexify_native-0.1.0.dist-info/RECORD,,\n")
    script = """
        import importlib, os
        os.environ.pop("TETRA_CONVEXIFY_KERNEL", None)
        os.environ.pop("TETRA_CONVEXIFY_NATIVE_LIB", None)
        native = importlib.import_module(ADDON + ".core.native")
        report({"status": native.status()})
    """
    st = run_in_blender(script, user_dir=tmp_path / "user")["status"]
    assert st["kernel"] == "native", st
    assert not info.exists()  # the stale wheel was removed
