"""Argument and output checks for the command line, done before any work: every bad value
becomes one line naming the option (or file) and what is allowed, exit status 2.

The bounds say what input may make the program allocate: an image of at most MAX_PIXELS,
transfer functions of at most MAX_TF_POINTS points from files of at most MAX_TF_BYTES.
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np

MAX_SIDE = 16384
MAX_PIXELS = 1 << 24          # 16.8 Mpixel, e.g. 4096 x 4096
MAX_TF_POINTS = 4096
MAX_TF_BYTES = 1 << 20
MAX_TF_VALUE = 1e30           # control-point values and densities
MAX_OPTICAL_DEPTH = 1e6       # peak density times the mesh diagonal: beyond it every image is opaque
MAX_CANDIDATES = 10000
MAX_REPEAT = 10000
MAX_SEED = 2 ** 63 - 1
NAME_MAX = 255


class UsageError(Exception):
    pass


def one_line(e) -> str:
    """The message on one line: control characters in file names written as escapes."""
    text = str(e)
    return text.translate({c: f"\\x{c:02x}" for c in range(32) if c not in (9,)} | {10: "\\n", 13: "\\r"})


# ---- numbers -----------------------------------------------------------------------------

def _finite(name, values):
    if values is None:
        return None
    v = np.asarray(values, dtype=np.float64)
    if not np.all(np.isfinite(v)):
        raise UsageError(f"{name} must be finite numbers, got {' '.join(map(str, np.atleast_1d(values)))}")
    return v


def _int_range(name, value, lo, hi):
    if value is not None and not lo <= value <= hi:
        raise UsageError(f"{name} must be between {lo} and {hi}, got {value}")


def check_args(args) -> None:
    """Raise UsageError for the first bad argument of ``args`` (an argparse namespace of any
    command); outputs are checked against the inputs and the file system."""
    cmd = args.command
    eye = _finite("--eye", getattr(args, "eye", None))
    target = _finite("--target", getattr(args, "target", None))
    direction = _finite("--direction", getattr(args, "direction", None))
    up = _finite("--up", getattr(args, "up", None))
    if direction is not None and not np.linalg.norm(direction) > 0:
        raise UsageError("--direction must be a non-zero vector")
    if up is not None and not np.linalg.norm(up) > 0:
        raise UsageError("--up must be a non-zero vector")
    if eye is not None and target is not None and np.array_equal(eye, target):
        raise UsageError("--eye and --target are the same point: there is no view direction")
    view = direction if direction is not None else (target - eye if eye is not None and target is not None else None)
    if up is not None and view is not None:
        f, u = view / np.linalg.norm(view), up / np.linalg.norm(up)
        if np.linalg.norm(np.cross(f, u)) < 1e-9:
            raise UsageError("--up is parallel to the view direction")
    fov = getattr(args, "fov", None)
    if fov is not None and not (math.isfinite(fov) and 0 < fov < 180):
        raise UsageError(f"--fov must be between 0 and 180 degrees (exclusive), got {fov}")
    ds = getattr(args, "density_scale", None)
    if ds is not None and not (math.isfinite(ds) and ds > 0):
        raise UsageError(f"--density-scale must be a finite number > 0, got {ds}")
    me = getattr(args, "max_elongation", None)
    if me is not None and not (math.isfinite(me) and (me == 0 or me >= 1)):
        raise UsageError(f"--max-elongation must be at least 1 (or 0 for off), got {me}")
    mc = getattr(args, "max_contacts", None)
    if mc is not None and mc < 0:
        raise UsageError(f"--max-contacts must be at least 1 (or 0 for off), got {mc}")
    _int_range("--candidates", getattr(args, "candidates", None), 1, MAX_CANDIDATES)
    _int_range("--seed", getattr(args, "seed", None), 0, MAX_SEED)
    _int_range("--repeat", getattr(args, "repeat", None), 1, MAX_REPEAT)
    size = getattr(args, "size", None)
    if size is not None:
        w, h = size
        if not (1 <= w <= MAX_SIDE and 1 <= h <= MAX_SIDE) or w * h > MAX_PIXELS:
            raise UsageError(f"--size {w} {h}: width and height must be 1..{MAX_SIDE} with at most "
                             f"{MAX_PIXELS} pixels in all")
    mesh = getattr(args, "mesh", None)
    inputs = [mesh] if mesh else []
    tf = getattr(args, "tf", None)
    if tf is not None:
        tf_file = check_transfer_function(tf)
        if tf_file:
            inputs.append(tf_file)
    if cmd == "render":
        check_output("--out", args.out, inputs, (".png", ".exr"))
    elif cmd == "sort" and args.out:
        check_output("--out", args.out, inputs, None)
        check_output("--out", str(args.out) + ".part.npy", inputs, None)
    elif cmd == "convexify" and args.export:
        from .core.convexify.export import EXPORT_EXTENSIONS

        check_output("--export", args.export, inputs, EXPORT_EXTENSIONS)


# ---- transfer functions ------------------------------------------------------------------

def _number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) and abs(x) <= MAX_TF_VALUE


def check_transfer_function(spec: str) -> str | None:
    """Check a --tf value that is not a preset: a JSON file (returned) or inline JSON text."""
    from .core.optics.transfer import PRESETS

    if spec in PRESETS:
        return None
    if spec.lstrip().startswith("{"):
        text, path = spec, None
    else:
        p = Path(spec)
        try:
            if not p.is_file():
                raise UsageError(f"--tf {spec}: not a preset ({', '.join(sorted(PRESETS))}) and no such file")
            if p.stat().st_size > MAX_TF_BYTES:
                raise UsageError(f"--tf {spec}: file is larger than {MAX_TF_BYTES} bytes")
            text = p.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            raise UsageError(f"--tf {spec}: not a text file") from None
        except OSError as e:
            raise UsageError(f"--tf {spec}: cannot read: {e.strerror or e}") from None
        path = spec
    if len(text) > MAX_TF_BYTES:
        raise UsageError(f"--tf: JSON longer than {MAX_TF_BYTES} characters")
    try:
        d = json.loads(text)
    except json.JSONDecodeError as e:
        raise UsageError(f"--tf {spec}: invalid JSON: {e}") from None
    except RecursionError:
        raise UsageError(f"--tf {spec}: JSON nested too deeply") from None
    where = f"--tf {spec}"
    if not isinstance(d, dict) or not isinstance(d.get("points"), list):
        raise UsageError(f'{where}: needs {{"range": [lo, hi], "points": [[s, r, g, b, density], ...]}}')
    pts = d["points"]
    if not 1 <= len(pts) <= MAX_TF_POINTS:
        raise UsageError(f"{where}: needs 1 to {MAX_TF_POINTS} points, has {len(pts)}")
    for i, q in enumerate(pts):
        if not (isinstance(q, list) and len(q) == 5 and all(_number(x) for x in q)):
            raise UsageError(f"{where}: point {i} must be [s, r, g, b, density] of finite numbers "
                             f"(at most {MAX_TF_VALUE:g}), got {json.dumps(q)[:80]}")
        if min(q[1:]) < 0:
            raise UsageError(f"{where}: point {i} has a negative colour or density")
    rng = d.get("range")
    if rng is not None and not (isinstance(rng, list) and len(rng) == 2 and all(_number(x) for x in rng)
                                and rng[0] < rng[1]):
        raise UsageError(f"{where}: \"range\" must be [lo, hi] with finite lo < hi, got {json.dumps(rng)[:80]}")
    scale = d.get("density_scale", 1.0)
    if not (_number(scale) and scale >= 0):
        raise UsageError(f"{where}: \"density_scale\" must be a finite number >= 0, got {json.dumps(scale)[:80]}")
    return path


def check_optical_depth(tf, density_scale: float, mesh) -> None:
    """Refuse densities that make every ray opaque within a millionth of the mesh (or overflow)."""
    diag = float(np.linalg.norm(mesh.bounds[1] - mesh.bounds[0]))
    with np.errstate(all="ignore"):
        depth = float(np.max(tf.evaluate(tf.knots)[:, 3])) * density_scale * diag
    if not (math.isfinite(depth) and depth <= MAX_OPTICAL_DEPTH):
        raise UsageError(f"density too high: peak optical depth across the mesh would be {depth:.3g} "
                         f"(at most {MAX_OPTICAL_DEPTH:g}); lower --density-scale or the transfer function's density")


# ---- outputs -----------------------------------------------------------------------------

def check_output(flag: str, out, inputs, extensions) -> None:
    """An output path is refused when it has the wrong extension, a too-long name, is a
    folder, sits below a file, cannot be written, or is (through links) one of the inputs."""
    text = str(out)
    if not text or "\0" in text:
        raise UsageError(f"{flag}: empty or invalid file name")
    p = Path(text)
    if extensions is not None and p.suffix.lower() not in extensions:
        raise UsageError(f"{flag} {one_line(text)}: unsupported extension {p.suffix or '(none)'!r}: "
                         f"must end in {', '.join(extensions[:-1])} or {extensions[-1]}")
    long = [c for c in p.parts if len(os.fsencode(c)) > NAME_MAX]
    if long:
        raise UsageError(f"{flag} {one_line(text)[:80]}...: a file or folder name is longer than {NAME_MAX} bytes")
    if p.is_dir():
        raise UsageError(f"{flag} {one_line(text)}: is a folder; give a file name")
    target = Path(os.path.realpath(p))  # realpath: a link loop gives a path, not an exception
    for src in inputs:
        s = Path(src)
        same = target == Path(os.path.realpath(s))
        if not same and p.exists() and s.exists():
            try:
                same = os.path.samefile(p, s)
            except OSError:
                pass
        if same:
            raise UsageError(f"{flag} {one_line(text)}: is the input file {one_line(src)}; refusing to overwrite it")
    parent = target.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise UsageError(f"{flag} {one_line(text)}: {parent} is a file, not a folder")
    if not os.access(parent, os.W_OK | os.X_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise UsageError(f"{flag} {one_line(text)}: permission denied")


def save_npy(path, array) -> None:
    """np.save to exactly ``path`` (np.save itself appends .npy to a name without it)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    with open(p, "wb") as fh:
        np.save(fh, array)


def split_cells_info(mesh, order, out) -> dict:
    """JSON keys that say how ORDER.npy names tets when file cells were split into several:
    each entry is the file cell id, and ``<out>.part.npy`` holds the tet's index within it."""
    part = mesh.cell_part[order]
    n_split = int(len(np.unique(mesh.cell_ids[mesh.cell_part > 0])))
    info = {"ids": "file cell ids (every cell of the file counted, in file order), back to front",
            "split_cells": n_split}
    if n_split:
        info["ids"] += ("; a cell split into k tets appears k times, once per tet, and part_out holds "
                        "each entry's tet index 0..k-1 within its cell")
        if out:
            part_path = str(out) + ".part.npy"
            save_npy(part_path, np.asarray(part, dtype=np.int64))
            info["part_out"] = part_path
    return info
