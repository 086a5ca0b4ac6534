"""Build dist/tetra_convexify-<version>.zip with Blender's own extension builder.

Steps:
  1. read the exact pins in requirements-bundle.txt (numpy is refused: Blender ships it);
  2. for every Blender platform x Python version, find a compatible wheel of each pin in
     .cache/wheels/, downloading only what is missing (`pip download --only-binary=:all:
     --no-deps --platform ...`), so a second build needs no network;
  3. check that every bundled wheel's Requires-Dist is itself bundled (or provided by Blender);
     add the compiled kernels' platform wheels (tools/build_native.py, one per platform);
  4. mirror the chosen wheels into wheels/ and rewrite the `wheels = [...]` and
     `platforms = [...]` entries of blender_manifest.toml (nothing else in that file);
  5. run `blender_ext.py build` and `blender_ext.py validate` from the bpy wheel.

Prints the zip path on success; exits non-zero with a message naming the problem otherwise.
Usage: ./run build [--offline] [--output-dir DIR]
"""
from __future__ import annotations

import argparse
import importlib.util
import os
import re
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CACHE = ROOT / ".cache" / "wheels"
WHEELS = ROOT / "wheels"
MANIFEST = ROOT / "blender_manifest.toml"
REQUIREMENTS = ROOT / "requirements-bundle.txt"

# Modules that Blender's bundled Python already provides: never bundle, and accept them as
# satisfied when they appear in a wheel's Requires-Dist.
PROVIDED_BY_BLENDER = {"numpy", "openimageio"}

# Python of each supported Blender line: 4.2-5.0 use 3.11, 5.1+ uses 3.13.
PYTHONS = {"cp311": (3, 11), "cp313": (3, 13)}


def _manylinux_x86_64() -> list[str]:
    # Blender 4.2+ needs glibc >= 2.28, so any manylinux up to 2_28 runs there; newest first.
    tags = [f"manylinux_2_{m}_x86_64" for m in range(28, 4, -1)]
    aliases = {"manylinux_2_17_x86_64": "manylinux2014_x86_64",
               "manylinux_2_12_x86_64": "manylinux2010_x86_64",
               "manylinux_2_5_x86_64": "manylinux1_x86_64"}
    out = []
    for t in tags:
        out.append(t)
        if t in aliases:
            out.append(aliases[t])
    return out


def _macos(arch: str) -> list[str]:
    # Blender 4.2+ needs macOS 11.2+; 11_0 and every 10.x build run there; newest first.
    versions = ["11_0"] + [f"10_{m}" for m in range(16, 8, -1)]
    return [f"macosx_{v}_{a}" for v in versions for a in (arch, "universal2")]


# Blender platform name -> wheel platform tags it accepts, most preferred first.
PLATFORMS = {
    "linux-x64": _manylinux_x86_64(),
    "windows-x64": ["win_amd64"],
    "macos-x64": _macos("x86_64"),
    "macos-arm64": _macos("arm64"),
}


class BuildError(RuntimeError):
    """A build step failed; the message says which and why."""


# ----------------------------------------------------------------------------- requirements

def canonical(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def read_requirements(path: Path = REQUIREMENTS) -> list[tuple[str, str]]:
    """Exact `name==version` pins, in file order."""
    if not path.is_file():
        raise BuildError(f"{path}: missing (list the run-time wheels to bundle, one name==version a line)")
    pins: list[tuple[str, str]] = []
    for lineno, raw in enumerate(path.read_text().splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        m = re.fullmatch(r"([A-Za-z0-9][A-Za-z0-9._-]*)\s*==\s*([A-Za-z0-9._+!-]+)", line)
        if not m:
            raise BuildError(f"{path}:{lineno}: expected an exact pin 'name==version', found {line!r}")
        name, version = canonical(m.group(1)), m.group(2)
        if name in PROVIDED_BY_BLENDER:
            raise BuildError(f"{path}:{lineno}: {name} must not be bundled: Blender's Python ships it")
        pins.append((name, version))
    if not pins:
        raise BuildError(f"{path}: no pins found")
    return pins


# ----------------------------------------------------------------------------- wheel tags

def parse_wheel_name(filename: str) -> tuple[str, str, list[tuple[str, str, str]]]:
    """(canonical name, version, expanded (python, abi, platform) tag triples) of a .whl name."""
    parts = filename[:-4].split("-") if filename.endswith(".whl") else []
    if len(parts) not in (5, 6):
        raise BuildError(f"{filename}: not a wheel file name (name-version[-build]-py-abi-platform.whl)")
    py, abi, plat = parts[-3:]
    triples = [(p, a, q) for p in py.split(".") for a in abi.split(".") for q in plat.split(".")]
    return canonical(parts[0]), parts[1], triples


def _interpreter_tags(pytag: str) -> list[tuple[str, str]]:
    """(python, abi) pairs a CPython `cpXY` accepts, most specific first."""
    major, minor = PYTHONS[pytag]
    pairs = [(pytag, pytag)]
    pairs += [(f"cp{major}{m}", "abi3") for m in range(minor, 1, -1)]
    pairs += [(pytag, "none")]
    pairs += [(f"py{major}{minor}", "none"), (f"py{major}", "none")]
    pairs += [(f"py{major}{m}", "none") for m in range(minor - 1, -1, -1)]
    return pairs


def wheel_rank(filename: str, platform: str, pytag: str) -> int | None:
    """Preference of a wheel for one target (lower is better), None if incompatible."""
    _, _, triples = parse_wheel_name(filename)
    interp = _interpreter_tags(pytag)
    plats = PLATFORMS[platform] + ["any"]
    best = None
    for p, a, q in triples:
        if (p, a) in interp and q in plats:
            # Platform-specific before "any", then the more specific interpreter.
            r = plats.index(q) * len(interp) + interp.index((p, a))
            best = r if best is None else min(best, r)
    return best


def is_pure(filename: str) -> bool:
    return all(q == "any" for _, _, q in parse_wheel_name(filename)[2])


def find_cached(name: str, version: str, platform: str, pytag: str, cache: Path = CACHE) -> Path | None:
    """Best cached wheel of name==version for the target, or None."""
    best, best_rank = None, None
    for f in sorted(cache.glob("*.whl")) if cache.is_dir() else ():
        try:
            n, v, _ = parse_wheel_name(f.name)
        except BuildError:
            continue
        if n != name or v != version:
            continue
        r = wheel_rank(f.name, platform, pytag)
        if r is not None and (best_rank is None or r < best_rank):
            best, best_rank = f, r
    return best


def pip_download(pins: list[tuple[str, str]], platform: str, pytag: str, cache: Path = CACHE) -> None:
    major, minor = PYTHONS[pytag]
    cache.mkdir(parents=True, exist_ok=True)
    cmd = [sys.executable, "-m", "pip", "download", "--disable-pip-version-check", "-q",
           "--only-binary=:all:", "--no-deps", "--implementation", "cp",
           "--python-version", f"{major}.{minor}", "--dest", str(cache)]
    for tag in PLATFORMS[platform]:
        cmd += ["--platform", tag]
    cmd += [f"{n}=={v}" for n, v in pins]
    print(f"[build] downloading {', '.join(f'{n}=={v}' for n, v in pins)} for {platform} {pytag}",
          file=sys.stderr)
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        raise BuildError(f"pip download failed for {platform} {pytag} (no network, or no such wheel on the "
                         f"index):\n{res.stderr.strip()[-2000:]}")


def collect_wheels(pins: list[tuple[str, str]], *, offline: bool, cache: Path = CACHE) -> dict:
    """{(platform, pytag): [wheel path per pin]} for every target, downloading what is missing."""
    chosen = {}
    for platform in PLATFORMS:
        for pytag in PYTHONS:
            missing = [(n, v) for n, v in pins if find_cached(n, v, platform, pytag, cache) is None]
            if missing and not offline:
                pip_download(missing, platform, pytag, cache)
            still = [(n, v) for n, v in pins if find_cached(n, v, platform, pytag, cache) is None]
            if still:
                how = "--offline was given" if offline else "pip downloaded nothing compatible"
                raise BuildError(f"no wheel for {platform} {pytag} of: "
                                 f"{', '.join(f'{n}=={v}' for n, v in still)} in {cache} ({how})")
            chosen[(platform, pytag)] = [find_cached(n, v, platform, pytag, cache) for n, v in pins]
    return chosen


# ----------------------------------------------------------------------------- dependency closure

def _requirement_parser():
    try:
        from packaging.requirements import Requirement
    except ImportError:  # pip always vendors packaging
        from pip._vendor.packaging.requirements import Requirement
    return Requirement


def wheel_requires(wheel: Path) -> list[str]:
    """Requires-Dist lines of a wheel's METADATA."""
    with zipfile.ZipFile(wheel) as z:
        meta = [n for n in z.namelist() if n.endswith(".dist-info/METADATA") and n.count("/") == 1]
        if not meta:
            raise BuildError(f"{wheel.name}: no .dist-info/METADATA inside")
        text = z.read(meta[0]).decode("utf-8", "replace")
    head = text.split("\n\n", 1)[0]  # headers end at the first blank line (the body is the README)
    return [line.split(":", 1)[1].strip() for line in head.splitlines() if line.startswith("Requires-Dist:")]


def check_closure(chosen: dict) -> None:
    """Every non-extra Requires-Dist of every bundled wheel must be bundled or ship with Blender."""
    Requirement = _requirement_parser()
    problems = []
    for (platform, pytag), wheels in chosen.items():
        major, minor = PYTHONS[pytag]
        env = {"python_version": f"{major}.{minor}", "python_full_version": f"{major}.{minor}.0",
               "implementation_name": "cpython", "platform_python_implementation": "CPython",
               "sys_platform": {"linux-x64": "linux", "windows-x64": "win32"}.get(platform, "darwin"),
               "platform_system": {"linux-x64": "Linux", "windows-x64": "Windows"}.get(platform, "Darwin"),
               "platform_machine": "arm64" if platform == "macos-arm64" else "x86_64",
               "os_name": "nt" if platform == "windows-x64" else "posix", "extra": ""}
        bundled = {parse_wheel_name(w.name)[0] for w in wheels}
        for w in wheels:
            for line in wheel_requires(w):
                req = Requirement(line)
                if req.marker is not None and not req.marker.evaluate(env):
                    continue
                name = canonical(req.name)
                if name not in bundled and name not in PROVIDED_BY_BLENDER:
                    problems.append(f"{w.name} needs {line!r} on {platform} {pytag}")
    if problems:
        raise BuildError("requirements-bundle.txt is not closed under Requires-Dist; add:\n  "
                         + "\n  ".join(sorted(set(problems))))


# ----------------------------------------------------------------------------- manifest

_BLOCK = re.compile(
    r"(?:^# Generated by tools/build_extension\.py.*\n(?:^#.*\n)*)?"
    r"^wheels\s*=\s*\[[^\]]*\][ \t]*\n"
    r"(?:^platforms\s*=\s*\[[^\]]*\][ \t]*\n)?",
    re.MULTILINE,
)
_PLATFORMS_LINE = re.compile(r"^platforms\s*=\s*\[[^\]]*\][ \t]*\n", re.MULTILINE)


def manifest_block(wheel_names: list[str]) -> str:
    lines = ["# Generated by tools/build_extension.py from requirements-bundle.txt and tools/build_native.py",
             "# (the compiled kernels, tetra_convexify_native, one wheel per platform); do not edit by hand.",
             "# Never numpy or OpenImageIO: Blender's bundled Python ships both. OpenImageIO is in",
             "# bpy/5.0/python/lib/python3.11/site-packages of the bpy wheel, and Blender's core",
             "# UV-layout exporter imports it since 3.6 (with a fallback, for distro builds without it).",
             "wheels = ["]
    lines += [f'  "./wheels/{n}",' for n in wheel_names]
    lines += ["]", "platforms = [" + ", ".join(f'"{p}"' for p in PLATFORMS) + "]"]
    return "\n".join(lines) + "\n"


def rewrite_manifest(wheel_names: list[str], manifest: Path = MANIFEST) -> bool:
    """Replace only the generated wheels/platforms block; True if the file changed."""
    text = manifest.read_text()
    if len(_BLOCK.findall(text)) != 1:
        raise BuildError(f"{manifest}: expected exactly one top-level 'wheels = [...]' entry to rewrite")
    m = _BLOCK.search(text)
    rest_before, rest_after = text[:m.start()], text[m.end():]
    # A platforms entry elsewhere would be a duplicate TOML key: the generated one wins.
    rest_before = _PLATFORMS_LINE.sub("", rest_before)
    rest_after = _PLATFORMS_LINE.sub("", rest_after)
    new = rest_before + manifest_block(wheel_names) + rest_after
    try:
        data = tomllib.loads(new)
    except tomllib.TOMLDecodeError as e:
        raise BuildError(f"{manifest}: rewriting the wheels entry gave invalid TOML: {e}") from e
    if data.get("wheels") != [f"./wheels/{n}" for n in wheel_names]:
        raise BuildError(f"{manifest}: 'wheels' must be a top-level key (before any [table])")
    if new != text:
        tmp = manifest.with_name(f".{manifest.name}.{os.getpid()}.tmp")
        tmp.write_text(new)
        os.replace(tmp, manifest)  # a concurrent build never reads a half-written manifest
        return True
    return False


def _atomic_copy(src: Path, dst: Path) -> None:
    tmp = dst.with_name(f".{dst.name}.{os.getpid()}.tmp")
    shutil.copy2(src, tmp)
    os.replace(tmp, dst)


def sync_wheel_dir(wheels: list[Path], dest: Path = WHEELS) -> list[str]:
    """Make dest hold exactly these wheels (stale ones would be zipped by the builder)."""
    dest.mkdir(exist_ok=True)
    names = sorted({w.name for w in wheels})
    for f in dest.iterdir():
        if f.is_file() and f.suffix == ".whl" and not f.name.startswith(".") and f.name not in names:
            f.unlink()
    for w in sorted(set(wheels)):
        target = dest / w.name
        if not target.exists() or target.stat().st_size != w.stat().st_size:
            _atomic_copy(w, target)
    return names


# ----------------------------------------------------------------------------- Blender's builder

def blender_ext_script() -> Path:
    """blender_ext.py inside the installed bpy wheel (located without importing bpy)."""
    spec = importlib.util.find_spec("bpy")
    if spec is None or not spec.submodule_search_locations:
        raise BuildError("the bpy module is not installed in this Python (run ./run setup)")
    for loc in spec.submodule_search_locations:
        found = sorted(Path(loc).glob("*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
        if found:
            return found[-1]
    raise BuildError(f"blender_ext.py not found under {list(spec.submodule_search_locations)}")


def run_blender_ext(*args: str) -> str:
    cmd = [sys.executable, str(blender_ext_script()), *args]
    res = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    out = (res.stdout + res.stderr).strip()
    if res.returncode != 0:
        raise BuildError(f"blender_ext {args[0]} failed (exit {res.returncode}):\n{out[-3000:]}")
    return out


def native_wheels() -> dict:
    """{platform: tetra_convexify_native wheel}, compiled only when the source changed."""
    if "wheels" not in _NATIVE:
        spec = importlib.util.spec_from_file_location("build_native", ROOT / "tools" / "build_native.py")
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        try:
            _NATIVE["wheels"] = mod.build_all()
        except mod.nb.NativeBuildError as e:
            raise BuildError(f"native kernels: {e}") from None
    return _NATIVE["wheels"]


_NATIVE: dict = {}


def build(*, offline: bool = False, output_dir: Path = ROOT / "dist") -> Path:
    pins = read_requirements()
    chosen = collect_wheels(pins, offline=offline)
    check_closure(chosen)
    for (platform, _), ws in chosen.items():
        ws.append(native_wheels()[platform])
    all_wheels = [w for ws in chosen.values() for w in ws]
    names = sync_wheel_dir(all_wheels)
    if rewrite_manifest(names):
        print(f"[build] updated wheels/platforms in {MANIFEST.name}", file=sys.stderr)
    manifest = tomllib.loads(MANIFEST.read_text())
    zip_path = Path(output_dir).resolve() / f"{manifest['id']}-{manifest['version']}.zip"
    zip_path.parent.mkdir(parents=True, exist_ok=True)
    if zip_path.exists():
        zip_path.unlink()  # never let a stale zip pass for a fresh one
    run_blender_ext("build", "--source-dir", str(ROOT), "--output-filepath", str(zip_path))
    if not zip_path.is_file():
        raise BuildError(f"blender_ext build reported success but wrote no {zip_path}")
    run_blender_ext("validate", str(zip_path))
    n_pure = sum(is_pure(n) for n in names)
    print(f"[build] {len(names)} wheels ({n_pure} pure, {len(names) - n_pure} binary) for "
          f"{len(PLATFORMS)} platforms x {len(PYTHONS)} Pythons; validated", file=sys.stderr)
    return zip_path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--offline", action="store_true", help="use only .cache/wheels, never the network")
    ap.add_argument("--output-dir", type=Path, default=ROOT / "dist", help="where the zip goes (default dist/)")
    args = ap.parse_args(argv)
    try:
        path = build(offline=args.offline, output_dir=args.output_dir)
    except BuildError as e:
        print(f"build_extension: error: {e}", file=sys.stderr)
        return 1
    print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
