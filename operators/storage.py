"""Keep the whole tetrahedral mesh (and its convexification) inside the .blend.

The arrays are stored as an .npz byte string in an ID property of the object's Mesh
datablock, so they travel with the file and need no source file. Decoded objects are
cached per datablock and per write version; bytes are read back only when that
version changes.
"""
from __future__ import annotations


import numpy as np

from ..core.mesh.tetmesh import TetMesh
from ..core.mesh.blobs import pack_arrays, unpack_arrays

MESH_KEY = "tetra_mesh_npz"
CONV_KEY = "tetra_conv_npz"
VERSION_KEY = "tetra_version"
_cache: dict = {}


def mesh_to_arrays(mesh: TetMesh) -> dict:
    out = {
        "points": mesh.points, "tets": mesh.tets.astype(np.int32 if mesh.n_points < 2**31 else np.int64),
        "cell_ids": mesh.cell_ids, "cell_part": mesh.cell_part,
        "meta": np.array([mesh.reoriented, mesh.dropped], dtype=np.int64),
        "source": np.array(mesh.source), "field_names": np.array(list(mesh.point_data), dtype=str),
    }
    for i, v in enumerate(mesh.point_data.values()):
        out[f"field_{i}"] = v.astype(np.float64)
    out["cell_field_names"] = np.array(list(mesh.cell_data), dtype=str)
    for i, v in enumerate(mesh.cell_data.values()):
        out[f"cell_field_{i}"] = v.astype(np.float64)
    return out


def mesh_from_arrays(d: dict) -> TetMesh:
    names = [str(n) for n in d["field_names"]]
    fields = {n: d[f"field_{i}"] for i, n in enumerate(names)}
    cells = {str(n): d[f"cell_field_{i}"] for i, n in enumerate(d.get("cell_field_names", []))}
    return TetMesh(d["points"], d["tets"].astype(np.int64), fields, cells, cell_ids=d["cell_ids"],
                   cell_part=d.get("cell_part"),  # absent in files saved before it was stored
                   reoriented=int(d["meta"][0]), dropped=int(d["meta"][1]), source=str(d["source"]))


def _bump(me):
    me[VERSION_KEY] = int(me.get(VERSION_KEY, 0)) + 1


def store_mesh(me, mesh: TetMesh):
    """Store the tet mesh on a bpy Mesh datablock; drops any older convexification."""
    me[MESH_KEY] = pack_arrays(mesh_to_arrays(mesh))
    if CONV_KEY in me:
        del me[CONV_KEY]
    _bump(me)


def has_mesh(me) -> bool:
    return me is not None and MESH_KEY in me


def active_tetra(context):
    """The active object when it is a tetrahedral object with its mesh stored, else None."""
    ob = context.active_object
    if ob is not None and ob.type == "MESH" and ob.tetra.is_tetra and has_mesh(ob.data):
        return ob
    return None


class NeedsActiveTetra:
    """Operator mixin: available when the active object is a tetrahedral object."""

    @classmethod
    def poll(cls, context):
        return active_tetra(context) is not None


class NeedsConvexification:
    """Operator mixin: available when the active tetrahedral object is convexified."""

    @classmethod
    def poll(cls, context):
        ob = active_tetra(context)
        return ob is not None and load_convexification(ob.data) is not None


def _cached(me, what, build):
    key = (me.session_uid, int(me.get(VERSION_KEY, 0)), what)
    hit = _cache.get(key)
    if hit is None:
        # Drop stale versions of this datablock before adding the new one.
        for k in [k for k in _cache if k[0] == me.session_uid and k[1] != key[1]]:
            del _cache[k]
        hit = _cache[key] = build()
    return hit


def load_mesh(me) -> TetMesh | None:
    if not has_mesh(me):
        return None
    return _cached(me, "mesh", lambda: mesh_from_arrays(unpack_arrays(me[MESH_KEY])))


def store_convexification(me, conv):
    me[CONV_KEY] = pack_arrays(conv.to_arrays())
    _bump(me)


def load_convexification(me):
    if me is None or CONV_KEY not in me:
        return None
    from ..core.convexify.result import Convexification

    return _cached(me, "conv", lambda: Convexification.from_arrays(unpack_arrays(me[CONV_KEY])))


def cached(me, what, build):
    """Cache any object derived from the stored data (sort graph, tables...)."""
    return _cached(me, what, build)


def clear_cache():
    _cache.clear()
