"""`./run build`: the zip validates, bundles every wheel for 4 platforms x 2 Pythons, never
numpy, no dev files, and carries the source manifest. Wheel/platform facts are checked with
Blender's own helpers from blender_ext.py, not with the build tool's tag logic."""
import importlib.util
import os
import re
import subprocess
import tomllib
import zipfile
from pathlib import Path

import pytest

from blender_harness import ROOT, PYTHON, blender_zip, build_result  # noqa: F401 (fixture)

BLENDER_PLATFORMS = ["linux-x64", "windows-x64", "macos-x64", "macos-arm64"]
PYTHONS = [(3, 11), (3, 13)]
DEV_DIRS = (".venv/", "tests/", "bench/", "tools/", ".cache/", "dist/", ".git/", ".ci/", "out/")


def _load(name, path):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def tool():
    return _load("build_extension", ROOT / "tools" / "build_extension.py")


@pytest.fixture(scope="module")
def blender_ext(tool):
    return _load("blender_ext", tool.blender_ext_script())


@pytest.fixture(scope="module")
def contents(blender_zip):
    with zipfile.ZipFile(blender_zip) as z:
        return z.namelist()


def _pins():
    pins = {}
    for line in (ROOT / "requirements-bundle.txt").read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, version = line.split("==")
            pins[re.sub(r"[-_.]+", "-", name).lower()] = version
    return pins


def _wheel_parts(path):
    parts = Path(path).name[:-4].split("-")
    return re.sub(r"[-_.]+", "-", parts[0]).lower(), parts[1], parts[-3], parts[-2], parts[-1]


def test_run_build_prints_the_zip_path(blender_zip):
    res = build_result()
    assert res["returncode"] == 0
    assert res["stdout"].strip().splitlines()[-1] == str(blender_zip)
    assert blender_zip.name == "tetra_convexify-{version}.zip".format(
        **tomllib.loads((ROOT / "blender_manifest.toml").read_text()))


def test_zip_passes_blender_validate(blender_zip, tool):
    res = subprocess.run([PYTHON, str(tool.blender_ext_script()), "validate", str(blender_zip)],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr


def test_validate_rejects_a_broken_zip(tmp_path, tool):
    # The check above can fail: a zip whose manifest lacks its id is refused.
    bad = tmp_path / "bad.zip"
    text = (ROOT / "blender_manifest.toml").read_text()
    with zipfile.ZipFile(bad, "w") as z:
        z.writestr("blender_manifest.toml", re.sub(r'(?m)^id = .*\n', "", text))
        z.writestr("__init__.py", "def register(): pass\ndef unregister(): pass\n")
    res = subprocess.run([PYTHON, str(tool.blender_ext_script()), "validate", str(bad)],
                         capture_output=True, text=True)
    assert res.returncode != 0


def test_manifest_inside_matches_source(blender_zip, contents):
    src = tomllib.loads((ROOT / "blender_manifest.toml").read_text())
    with zipfile.ZipFile(blender_zip) as z:
        inside = tomllib.loads(z.read("blender_manifest.toml").decode())
    assert (inside["id"], inside["version"]) == (src["id"], src["version"]) == ("tetra_convexify", src["version"])
    assert inside["platforms"] == BLENDER_PLATFORMS
    listed = [w.removeprefix("./") for w in inside["wheels"]]
    assert sorted(listed) == sorted(n for n in contents if n.endswith(".whl"))


def test_manifold3d_wheel_for_every_platform_and_python(contents, blender_ext):
    wheels = [n for n in contents if n.endswith(".whl") and _wheel_parts(n)[0] == "manifold3d"]
    pin = _pins()["manifold3d"]
    for platform in BLENDER_PLATFORMS:
        for py in PYTHONS:
            hits = [w for w in wheels
                    if blender_ext.blender_platform_compatible_with_wheel_platform(platform, _wheel_parts(w)[4])
                    and py in blender_ext.python_versions_from_wheel(Path(w).name)]
            assert len(hits) == 1, (platform, py, hits)
            assert _wheel_parts(hits[0])[1] == pin
    assert len(wheels) == len(BLENDER_PLATFORMS) * len(PYTHONS)


MAGIC = {"man": (b"\x7fELF",), "win": (b"MZ\x90\x00", b"MZx\x00"), "mac": (b"\xcf\xfa\xed\xfe",)}  # ELF, PE, Mach-O 64


def test_native_kernel_wheel_for_every_platform_and_python(contents, blender_ext, blender_zip):
    wheels = [n for n in contents if n.endswith(".whl") and _wheel_parts(n)[0] == "tetra-convexify-native"]
    for platform in BLENDER_PLATFORMS:
        for py in PYTHONS:
            hits = [w for w in wheels
                    if blender_ext.blender_platform_compatible_with_wheel_platform(platform, _wheel_parts(w)[4])
                    and {py, py[:1]} & set(blender_ext.python_versions_from_wheel(Path(w).name))]
            assert len(hits) == 1, (platform, py, hits)
    assert len(wheels) == len(BLENDER_PLATFORMS)  # py3-none: one binary serves both Pythons
    with zipfile.ZipFile(blender_zip) as z:
        for w in wheels:
            with zipfile.ZipFile(z.open(w)) as wz:
                libs = [n for n in wz.namelist() if "tetra_kernels." in n]
                assert len(libs) == 1 and wz.read(libs[0])[:4] in MAGIC[_wheel_parts(w)[4][:3]], (w, libs)


def test_every_pin_bundled_once_pure_ones_once(contents):
    pins = _pins()
    wheels = [_wheel_parts(n) for n in contents if n.endswith(".whl") and _wheel_parts(n)[0] != "tetra-convexify-native"]
    assert {w[0] for w in wheels} == set(pins)
    for name, version, _, abi, plat in wheels:
        assert version == pins[name], name
        if name != "manifold3d":
            assert (abi, plat) == ("none", "any"), name
    pure = [w for w in wheels if w[4] == "any"]
    assert len(pure) == len({w[0] for w in pure}) == len(pins) - 1


def test_pins_match_dev_requirements():
    dev = {}
    for line in (ROOT / "requirements-dev.txt").read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if "==" in line:
            name, version = line.split("==")
            dev[re.sub(r"[-_.]+", "-", name).lower()] = version
    for name, version in _pins().items():
        if name in dev:
            assert dev[name] == version, name


def test_no_numpy_no_dev_files(contents):
    assert not [n for n in contents if n.endswith(".whl") and _wheel_parts(n)[0] in ("numpy", "openimageio")]
    assert not [n for n in contents if n.startswith(DEV_DIRS) or "__pycache__" in n or n.endswith(".pyc")]
    assert not [n for n in contents if n in ("run", "pytest.ini") or n.startswith("requirements-")]
    assert "__init__.py" in contents and "blender_manifest.toml" in contents


def test_no_hidden_files(contents):
    # Dot-files (.gitignore, editor and CI config) are development files too.
    assert not [n for n in contents if any(part.startswith(".") for part in n.split("/"))]


def test_numpy_pin_is_refused(tmp_path, tool):
    req = tmp_path / "req.txt"
    req.write_text("trimesh==5.2.4\nnumpy==1.26.4\n")
    with pytest.raises(tool.BuildError, match=r"req.txt:2: numpy must not be bundled"):
        tool.read_requirements(req)
    req.write_text("trimesh>=5\n")
    with pytest.raises(tool.BuildError, match=r"req.txt:1: expected an exact pin"):
        tool.read_requirements(req)


def test_missing_dependency_is_reported(tool, blender_zip):
    # meshio alone is not closed under Requires-Dist: it needs rich (the wheel cache is the
    # session build's, hence blender_zip)
    meshio = sorted((ROOT / ".cache" / "wheels").glob("meshio-*.whl"))
    assert meshio, "the session build should have cached meshio"
    with pytest.raises(tool.BuildError, match=r"meshio-.*needs 'rich"):
        tool.check_closure({("linux-x64", "cp311"): meshio})


def test_offline_without_cache_names_the_missing_wheel(tmp_path, tool):
    with pytest.raises(tool.BuildError, match=r"no wheel for linux-x64 cp311 of: manifold3d==3\.5\.5"):
        tool.collect_wheels([("manifold3d", "3.5.5")], offline=True, cache=tmp_path)


def test_tag_ranking_prefers_specific_and_rejects_foreign(tool):
    r = tool.wheel_rank
    assert r("m-1-cp311-cp311-win_amd64.whl", "windows-x64", "cp311") is not None
    assert r("m-1-cp311-cp311-win_amd64.whl", "windows-x64", "cp313") is None
    assert r("m-1-cp311-cp311-win_amd64.whl", "linux-x64", "cp311") is None
    assert r("m-1-cp311-cp311-manylinux_2_34_x86_64.whl", "linux-x64", "cp311") is None  # glibc too new
    assert r("m-1-cp39-abi3-macosx_11_0_universal2.whl", "macos-arm64", "cp313") is not None
    assert r("m-1-cp311-cp311-manylinux2014_x86_64.whl", "linux-x64", "cp311") < \
        r("m-1-py3-none-any.whl", "linux-x64", "cp311")


def test_manifest_rewrite_touches_only_generated_lines(tmp_path, tool):
    src = (ROOT / "blender_manifest.toml").read_text()
    m = tmp_path / "blender_manifest.toml"
    m.write_text(src)
    assert tool.rewrite_manifest(["a-1-py3-none-any.whl"], m) is True
    new = m.read_text()
    data = tomllib.loads(new)
    assert data["wheels"] == ["./wheels/a-1-py3-none-any.whl"]
    assert data["platforms"] == BLENDER_PLATFORMS
    generated = ("wheels", "platforms", "  \"./wheels/", "]", "#")

    def kept(text):
        return [ln for ln in text.splitlines() if not ln.startswith(generated)]
    assert kept(new) == kept(src)
    assert tool.rewrite_manifest(["a-1-py3-none-any.whl"], m) is False  # idempotent


def test_second_build_is_offline(tmp_path, blender_zip):
    # The cache from the session build must suffice: point pip at an unreachable index.
    env = dict(os.environ, PIP_INDEX_URL="http://127.0.0.1:9/simple", PIP_NO_INDEX="1")
    res = subprocess.run([str(ROOT / "run"), "build", "--output-dir", str(tmp_path)],
                         capture_output=True, text=True, cwd=ROOT, env=env, timeout=600)
    assert res.returncode == 0, res.stderr
    assert "downloading" not in res.stderr
    out = Path(res.stdout.strip().splitlines()[-1])
    with zipfile.ZipFile(out) as a, zipfile.ZipFile(blender_zip) as b:
        assert sorted(n for n in a.namelist() if n.endswith(".whl")) == \
            sorted(n for n in b.namelist() if n.endswith(".whl"))
