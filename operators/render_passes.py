"""The engine's pixels of a finished frame, and writing the composite back.

Python cannot read a Render Result's pixels directly: the Render Result is saved as a 32-bit
multilayer EXR and read back (Combined + Depth; Blender 5 writes multi-part EXR). The
composite goes into the float image "Tetra Render" and is saved with the scene's output
settings (format, depth, view transform) through ``Image.save_render``.
"""
from __future__ import annotations

import os
import tempfile

import bpy
import numpy as np

RESULT_IMAGE = "Tetra Render"


def read_multilayer(path, layer: str | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """(combined (H, W, 4), depth (H, W) or None) of one view layer of a Blender multilayer
    EXR (single- or multi-part), row 0 at the top, linear premultiplied."""
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise OSError(f"cannot read {path}: {oiio.geterror()}")
    found: dict = {}
    try:
        sub = 0
        while inp.seek_subimage(sub, 0):
            spec = inp.spec()
            names = list(spec.channelnames)
            pix = None
            for ci, name in enumerate(names):
                parts = name.split(".")
                if len(parts) < 3:
                    continue
                lay, pas, ch = ".".join(parts[:-2]), parts[-2], parts[-1]
                if layer is not None and lay != layer:
                    continue
                if (pas, ch) in found:
                    continue
                if pas in ("Combined", "Depth"):
                    if pix is None:
                        pix = np.asarray(inp.read_image(sub, 0, 0, len(names), "float"), np.float32)
                        pix = pix.reshape(spec.height, spec.width, len(names))
                    found[(pas, ch)] = pix[..., ci]
                    found.setdefault("layer", lay)
            sub += 1
    finally:
        inp.close()
    if not all(("Combined", c) in found for c in "RGBA"):
        raise ValueError(f"{path}: no Combined pass" + (f" in view layer {layer!r}" if layer else ""))
    combined = np.stack([found[("Combined", c)] for c in "RGBA"], axis=-1)
    depth = found.get(("Depth", "Z"))
    return combined, depth


def save_render_result(scene, path) -> None:
    """The scene's Render Result as a 32-bit multilayer EXR (all passes)."""
    im = bpy.data.images.get("Render Result")
    if im is None or im.type != "RENDER_RESULT":
        im = next((i for i in bpy.data.images if i.type == "RENDER_RESULT"), None)
    if im is None:
        raise RuntimeError("no Render Result image to read the engine's pixels from")
    s = scene.render.image_settings
    saved = (s.media_type, s.file_format, s.color_depth, s.exr_codec)
    try:
        s.media_type = "MULTI_LAYER_IMAGE"
        s.color_depth = "32"
        s.exr_codec = "ZIP"
        im.save_render(str(path), scene=scene)
    finally:
        s.media_type = saved[0]
        if s.file_format != saved[1]:
            s.file_format = saved[1]
        s.color_depth, s.exr_codec = saved[2], saved[3]


def store_result_image(rgba: np.ndarray):
    """Put (H, W, 4) linear premultiplied RGBA into the float image "Tetra Render"."""
    H, W = rgba.shape[:2]
    im = bpy.data.images.get(RESULT_IMAGE)
    if im is None or tuple(im.size) != (W, H) or not im.is_float:
        if im is not None:
            bpy.data.images.remove(im)
        im = bpy.data.images.new(RESULT_IMAGE, W, H, alpha=True, float_buffer=True)
    im.colorspace_settings.name = _linear_name()
    im.alpha_mode = "PREMUL"
    im.pixels.foreach_set(np.ascontiguousarray(rgba[::-1], dtype=np.float32).reshape(-1))
    im.update()
    return im


def _linear_name() -> str:
    items = bpy.types.ColorManagedInputColorspaceSettings.bl_rna.properties["name"].enum_items.keys()
    for n in ("Linear Rec.709", "Linear", "Linear CIE-XYZ D65"):
        if n in items:
            return n
    return items[0]


def output_candidates(scene) -> dict:
    """{path: mtime_ns or None} of the files the engine may write for the current frame (the
    frame path of animations, the plain path of stills). Taken at render_pre, compared after:
    file times come from a coarse kernel clock, so comparing them with time.time() misses
    files written within a few milliseconds."""
    r = scene.render
    still = bpy.path.abspath(r.filepath)
    if r.use_file_extension and not still.lower().endswith(r.file_extension.lower()):
        still += r.file_extension
    out = {}
    for p in (r.frame_path(frame=scene.frame_current), still):
        try:
            out[p] = os.stat(p).st_mtime_ns
        except OSError:
            out[p] = None
    return out


def written_file(scene, before: dict) -> str | None:
    """The file the engine wrote for the current frame, if any: a candidate whose
    modification time changed since ``before`` (``output_candidates`` at render_pre)."""
    best = None
    for p, now in output_candidates(scene).items():
        if now is not None and now != before.get(p, -1) and (best is None or now > best[0]):
            best = (now, p)
    return None if best is None else best[1]


def read_passes(scene, redirect=None, before: dict | None = None):
    """(Combined (H, W, 4), Depth (H, W) or None) of the frame just rendered."""
    if redirect is not None:  # the engine wrote its passes for us (command-line render)
        exr = scene.render.frame_path(frame=scene.frame_current)
        try:
            return read_multilayer(exr)
        finally:
            os.remove(exr)
    tmp = tempfile.mkdtemp(prefix="tetra_render_")
    exr = os.path.join(tmp, "result.exr")
    try:
        try:
            save_render_result(scene, exr)
        except RuntimeError:
            # No Render Result image and no redirect: a multilayer EXR the engine wrote has the passes.
            written = written_file(scene, before or {})
            if written is None or scene.render.image_settings.media_type != "MULTI_LAYER_IMAGE":
                raise RuntimeError("no Render Result image to read the engine's pixels from; render with "
                                   "bpy.ops.render.render or write multilayer EXR") from None
            return read_multilayer(written)
        return read_multilayer(exr)
    finally:
        if os.path.exists(exr):
            os.remove(exr)
        os.rmdir(tmp)


# ---------------------------------------------------------------------------- command line
# ``blender -b file.blend -f/-a`` renders without the render operator, which is what makes
# the "Render Result" image; without it Python cannot read the engine's pixels. Then the
# engine is made to write its passes as multilayer EXR into a temporary folder, and the
# composite is written where the user's settings say.
_OUTPUT_KEYS = ("media_type", "file_format", "color_mode", "color_depth", "exr_codec")


def output_settings(scene) -> dict:
    r, s = scene.render, scene.render.image_settings
    d = {k: getattr(s, k) for k in _OUTPUT_KEYS}
    d.update(filepath=r.filepath, use_file_extension=r.use_file_extension)
    return d


def apply_output_settings(scene, d: dict) -> None:
    r, s = scene.render, scene.render.image_settings
    for k in _OUTPUT_KEYS:  # media type first: it decides which formats exist
        try:
            if getattr(s, k) != d[k]:
                setattr(s, k, d[k])
        except (TypeError, ValueError):
            pass
    r.filepath, r.use_file_extension = d["filepath"], d["use_file_extension"]


def redirect_output(scene) -> dict | None:
    """Without a Render Result image: the engine writes its passes into a temporary folder.
    Returns what ``end_redirect`` needs, or None when nothing was changed."""
    if any(i.type == "RENDER_RESULT" for i in bpy.data.images):
        return None
    user = output_settings(scene)
    if user["media_type"] == "VIDEO":
        print("[tetra_convexify] video output cannot include the volume: render images and encode them")
        return None
    tmp = tempfile.mkdtemp(prefix="tetra_passes_")
    red = {"user": user, "tmp": tmp, "scene": scene.name}
    apply_output_settings(scene, dict(media_type="MULTI_LAYER_IMAGE", file_format="OPEN_EXR", color_mode="RGBA",
                                       color_depth="32", exr_codec="ZIP", filepath=os.path.join(tmp, "pass_####"),
                                       use_file_extension=True))
    return red


def end_redirect(scene, red: dict) -> None:
    """The user's output settings back; the temporary folder removed."""
    try:
        apply_output_settings(scene, red["user"])
    finally:
        import shutil

        shutil.rmtree(red["tmp"], ignore_errors=True)
