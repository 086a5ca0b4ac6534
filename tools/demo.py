"""./run demo: the main job end to end on the gear sample, in background mode.

Builds the extension zip, installs it into a private Blender user folder (.cache/demo_user,
never the real user's config), writes the gear sample, then inside Blender: import,
convexify, sort, render with the GPU path (Mesa when there is no GPU), export the exterior
volume and save. Everything lands in out/: gears.vtu, demo.png, demo.exr, exterior.glb,
demo.json, demo.blend.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

from blender_env import built_zip, run_script  # noqa: E402


def main() -> int:
    out = ROOT / "out"
    out.mkdir(exist_ok=True)
    t0 = time.perf_counter()
    zip_path = built_zip()
    from tetra_convexify.core.mesh.writers import write_mesh
    from tetra_convexify.sample_scenes.generators import make_sample

    mesh_path = out / "gears.vtu"
    write_mesh(make_sample("gears", 2), mesh_path)  # ~11.5k tets: the whole demo in about a minute
    rc = run_script(ROOT / "tools" / "demo_blender.py", [str(mesh_path), str(out)],
                    ROOT / ".cache" / "demo_user", zip_path)
    if rc != 0:
        print(f"demo failed inside Blender (exit {rc})", file=sys.stderr)
        return rc
    report = json.loads((out / "demo.json").read_text())
    print(f"\nTetra Convexify demo ({time.perf_counter() - t0:.1f} s), results in {out}/")
    imp, conv, srt, ren = report["import"], report["convexify"], report["sort"], report["render"]
    print(f"  import     {imp['tets']:,} tets, {imp['points']:,} points, {imp['boundary_faces']:,} boundary faces")
    print(f"  convexify  {conv['imaginary_cells']} imaginary cells, {conv['imaginary_faces_mean']:.1f} faces/cell, "
          f"{conv['cuts']} cuts, {conv['seconds']:.2f} s")
    print(f"  sort       {srt['sort_ms']:.1f} ms ({srt['method']}), cyclic groups: {srt['cyclic_groups']}")
    print(f"  render     {ren['width']}x{ren['height']} on {ren['gpu']} in {ren['seconds']:.2f} s -> {ren['png']}")
    print(f"  export     {report['export']}")
    print(f"  saved      {report['blend']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
