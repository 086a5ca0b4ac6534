"""Compile core/native/src/ (kernels.c and the parts it includes) for every Blender platform and package each library
as a platform wheel ``tetra_convexify_native-<version>-py3-none-<tag>.whl``.

One binary per platform serves every Python and numpy version (ctypes, no C-API), hence
the py3-none tag. The compiler is the pinned ``ziglang`` package (requirements-dev.txt),
which cross-compiles for all four platforms from any of them.

Usage: .venv/bin/python tools/build_native.py [--dev] [--out DIR]
  --dev   only the host library into .cache/native/ (what ./run setup does; no-op when fresh)
Prints the wheel paths (or the dev library path).
"""
from __future__ import annotations

import argparse
import base64
import hashlib
import sys
import tomllib
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

from importlib import util as _util  # noqa: E402

_spec = _util.spec_from_file_location("_tc_native_build", ROOT / "core" / "native" / "build.py")
nb = _util.module_from_spec(_spec)
_spec.loader.exec_module(nb)  # the build helpers alone, without importing the package (numpy)

OUT = ROOT / ".cache" / "native" / "wheels"
DIST = "tetra_convexify_native"
# A fixed timestamp: the same library gives the same wheel bytes.
_DATE = (2020, 1, 1, 0, 0, 0)


def _version() -> str:
    """The extension's version plus the kernels' source stamp as a fourth number. Blender
    keeps an installed wheel whose dist-info folder (name and version) it already has
    (``wheel_manager.apply_action``), so an update with other kernels under the same version
    would keep the old library, which then fails the loader's checks: every change to the
    source or the flags must give a new version."""
    base = tomllib.loads((ROOT / "blender_manifest.toml").read_text())["version"]
    return f"{base}.{int(nb.source_stamp()[:8], 16)}"


def _record_line(name: str, data: bytes) -> str:
    digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
    return f"{name},sha256={digest},{len(data)}"


def make_wheel(lib: Path, plat: str, out_dir: Path, version: str) -> Path:
    """Write the platform wheel holding ``lib``; returns its path."""
    tag = nb.TARGETS[plat][2]
    info = f"{DIST}-{version}.dist-info"
    files = {
        f"{DIST}/__init__.py": (b'"""The compiled kernels of Tetra Convexify (a ctypes library, no Python C-API)."""\n'
                                b"from pathlib import Path\n\n"
                                + f"LIBRARY = Path(__file__).with_name({lib.name!r})\n".encode()),
        f"{DIST}/{lib.name}": lib.read_bytes(),
        f"{info}/METADATA": (f"Metadata-Version: 2.1\nName: {DIST}\nVersion: {version}\n"
                             f"Summary: Compiled kernels of the Tetra Convexify Blender extension ({plat})\n"
                             "License: GPL-3.0-or-later\n").encode(),
        f"{info}/WHEEL": (f"Wheel-Version: 1.0\nGenerator: tetra_convexify build_native\n"
                          f"Root-Is-Purelib: false\nTag: py3-none-{tag}\n").encode(),
    }
    record = [_record_line(n, d) for n, d in files.items()] + [f"{info}/RECORD,,"]
    files[f"{info}/RECORD"] = ("\n".join(record) + "\n").encode()
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / f"{DIST}-{version}-py3-none-{tag}.whl"
    tmp = path.with_name(f".{path.name}.tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in files.items():
            zi = zipfile.ZipInfo(name, _DATE)
            zi.external_attr = (0o755 if name.endswith((".so", ".dylib", ".dll")) else 0o644) << 16
            zi.compress_type = zipfile.ZIP_DEFLATED
            z.writestr(zi, data)
    tmp.replace(path)
    return path


def build_all(out_dir: Path = OUT) -> dict[str, Path]:
    """Compile every platform (into .cache/native/<platform>/) and write its wheel."""
    version = _version()
    wheels = {}
    for stale in out_dir.glob(f"{DIST}-*.whl") if out_dir.is_dir() else ():
        stale.unlink()  # another version's wheels must not be bundled
    want = nb.source_stamp()
    for plat, (_, libname, _) in nb.TARGETS.items():
        lib = ROOT / ".cache" / "native" / "release" / plat / libname
        stamp = lib.with_name(lib.name + ".stamp")
        if not (lib.is_file() and stamp.is_file() and stamp.read_text().strip() == want):
            nb.compile_library(plat, lib)  # only when the source or the flags changed
            stamp.write_text(want + "\n")
        wheels[plat] = make_wheel(lib, plat, out_dir, version)
        print(f"[native] {plat}: {libname} {lib.stat().st_size} bytes -> {wheels[plat].name}", file=sys.stderr)
    return wheels


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dev", action="store_true", help="only the host library of this checkout")
    ap.add_argument("--out", type=Path, default=OUT, help="wheel folder (default .cache/native/wheels)")
    args = ap.parse_args(argv)
    try:
        if args.dev:
            path = nb.dev_library(build=True)
            if path is None:
                print("[native] no native target for this platform; the numpy path will run", file=sys.stderr)
                return 0
            print(path)
        else:
            for w in build_all(args.out).values():
                print(w)
    except nb.NativeBuildError as e:
        print(f"build_native: error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
