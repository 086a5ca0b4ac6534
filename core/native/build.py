"""Compile src/kernels.c (one translation unit including the other src/ files) with the
pinned Zig C compiler (``python -m ziglang cc``).

Used by tools/build_native.py (all four platforms, packaged as wheels) and, in a
development checkout only, by the loader to build the host library into .cache/native/
when it is missing or older than the source. Standard library only.
"""
from __future__ import annotations

import hashlib
import os
import platform
import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parent / "src" / "kernels.c"
ROOT = Path(__file__).resolve().parents[2]
DEV_DIR = ROOT / ".cache" / "native"

# Blender platform -> (zig target, library file name, wheel platform tag)
TARGETS = {
    "linux-x64": ("x86_64-linux-gnu.2.28", "libtetra_kernels.so", "manylinux_2_28_x86_64"),
    "windows-x64": ("x86_64-windows-gnu", "tetra_kernels.dll", "win_amd64"),
    "macos-x64": ("x86_64-macos.11.0", "libtetra_kernels.dylib", "macosx_11_0_x86_64"),
    "macos-arm64": ("aarch64-macos.11.0", "libtetra_kernels.dylib", "macosx_11_0_arm64"),
}
# Portable code only (no -march): the binary runs on every CPU of its platform.
# No fused multiply-add: the triangle primitives must round exactly like numpy.
CFLAGS = ["-std=c99", "-O2", "-ffp-contract=off", "-fno-math-errno", "-shared", "-fPIC", "-fvisibility=hidden", "-Wall", "-Wextra", "-Werror", "-s"]


class NativeBuildError(RuntimeError):
    pass


def host_platform() -> str | None:
    """Blender platform name of this machine, or None when no target fits."""
    machine = platform.machine().lower()
    if sys.platform.startswith("linux") and machine in ("x86_64", "amd64"):
        return "linux-x64"
    if sys.platform == "win32" and machine in ("x86_64", "amd64"):
        return "windows-x64"
    if sys.platform == "darwin":
        return "macos-arm64" if machine == "arm64" else "macos-x64"
    return None


def sources() -> list[Path]:
    """Every file of the library: kernels.c and the parts it includes."""
    return sorted(p for p in SRC.parent.iterdir() if p.suffix in (".c", ".h"))


def source_stamp() -> str:
    """Hash of the sources and the flags: a library built from other ones is stale."""
    h = hashlib.sha256()
    for p in sources():
        h.update(p.name.encode() + b"\0" + p.read_bytes())
    h.update(" ".join(CFLAGS).encode())
    return h.hexdigest()[:16]


def compile_library(plat: str, out: Path, src: Path = SRC) -> Path:
    """Compile the library for Blender platform ``plat`` into ``out`` (atomically); ``src``:
    another copy of kernels.c (bench/sort_ab.py builds an earlier revision's)."""
    target, _, _ = TARGETS[plat]
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    cache = ROOT / ".cache" / "zig"
    env = {**os.environ, "ZIG_GLOBAL_CACHE_DIR": str(cache), "ZIG_LOCAL_CACHE_DIR": str(cache)}
    cmd = [sys.executable, "-m", "ziglang", "cc", "-target", target, *CFLAGS, "-o", str(tmp), str(src)]
    try:
        res = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    except FileNotFoundError as e:
        raise NativeBuildError(f"cannot run {sys.executable} -m ziglang: {e}") from None
    if res.returncode != 0:
        tmp.unlink(missing_ok=True)
        msg = (res.stderr or res.stdout).strip()
        if "No module named ziglang" in msg:
            msg = "the ziglang package is not installed (pinned in requirements-dev.txt)"
        raise NativeBuildError(f"compiling {src} for {plat} ({target}) failed:\n{msg[-3000:]}")
    for ext in (".lib", ".pdb"):  # the Windows import library and debug file: never used
        (out.parent / (SRC.stem + ext)).unlink(missing_ok=True)
    os.replace(tmp, out)
    return out


def dev_library(build: bool = True) -> Path | None:
    """The host library of a development checkout, (re)built when missing or stale.

    Returns None outside a checkout (an installed extension has no tools/ folder) or on
    a platform without a target."""
    plat = host_platform()
    if plat is None or not SRC.is_file() or not (ROOT / "tools" / "build_native.py").is_file():
        return None
    out = DEV_DIR / plat / TARGETS[plat][1]
    stamp = out.with_name(out.name + ".stamp")
    want = source_stamp()
    fresh = out.is_file() and stamp.is_file() and stamp.read_text().strip() == want
    if not fresh:
        if not build:
            return None
        compile_library(plat, out)
        stamp.write_text(want + "\n")
    return out
