"""manifold3d plumbing: labelled triangle surfaces to and from ``manifold3d.Manifold``.

A ``Piece``'s labels travel as manifold3d's ``face_id``, which survives booleans and
``split_by_plane``; one reserved original id marks the triangles that came from our pieces,
so the polygon a split adds (which has no label yet) can be told apart and labelled.
"""
from __future__ import annotations
import numpy as np
from .surfaces import Piece, split_shells, surface_volume, winding_number
from .triangles import triangle_planes


_RUN_ID = None


def piece_run_id() -> int:
    """One manifold3d original-id reserved for our labelled pieces, so triangles created by
    a split (the cut polygon) can be told apart from triangles the piece already had."""
    global _RUN_ID
    if _RUN_ID is None:
        import manifold3d

        _RUN_ID = int(manifold3d.Manifold.reserve_ids(1))
    return _RUN_ID


def to_manifold(verts: np.ndarray, tris: np.ndarray, labels: np.ndarray):
    import manifold3d

    mesh = manifold3d.Mesh64(
        # fresh writable copies: nanobind refuses read-only views
        vert_properties=np.array(verts, dtype=np.float64, order="C"),
        tri_verts=np.array(tris, dtype=np.uint64, order="C"),
        face_id=np.array(labels, dtype=np.uint64, order="C"),
        run_original_id=np.array([piece_run_id()], dtype=np.uint32),
        run_index=np.array([0, 3 * len(tris)], dtype=np.uint64),
    )
    man = manifold3d.Manifold(mesh)
    status = man.status()
    if status != manifold3d.Error.NoError:
        raise ValueError(f"manifold3d rejected the surface ({status.name}): it is not a closed oriented 2-manifold")
    return man


def from_manifold(man, new_label: int):
    """The ``Piece`` of a manifold; triangles that are not from one of our labelled
    pieces (the cut polygon added by split_by_plane) get ``new_label``."""
    mesh = man.to_mesh64()
    verts = np.array(mesh.vert_properties, dtype=np.float64)[:, :3]
    tris = np.array(mesh.tri_verts, dtype=np.int64)
    labels = np.array(mesh.face_id, dtype=np.int64)
    run_id = np.asarray(mesh.run_original_id, dtype=np.int64)
    run_index = np.asarray(mesh.run_index, dtype=np.int64) // 3
    if len(labels) != len(tris):
        labels = np.full(len(tris), new_label, dtype=np.int64)
    ours = np.repeat(run_id == piece_run_id(), np.diff(run_index))
    labels[~ours] = new_label
    return Piece(verts, tris, labels)


def group_shells(man, new_label: int, min_vol: float, volumes: bool = False):
    """Connected pieces of a manifold as ``Piece``s. ``decompose`` returns every
    closed shell on its own; a shell of negative volume is a hole (an island of the mesh
    touching the rest only at a point or nowhere) and is merged into the shell around it.
    With ``volumes``: (pieces, their volumes as surface_volume gives them)."""
    shells = split_shells(*from_manifold(man, new_label))
    vols = [surface_volume(v, t) for v, t, _ in shells]
    outer = [i for i, vol in enumerate(vols) if vol > 0]
    groups = {i: [i] for i in outer}
    for i, vol in enumerate(vols):  # loop over shells of one piece
        if vol >= 0 or not outer:
            continue
        v, t, _ = shells[i]
        q = v[t[int(np.argmax(triangle_planes(v, t)[2]))]].mean(axis=0)
        inside = [o for o in outer if abs(winding_number(shells[o][0], shells[o][1], q)) > 0.5]
        host = min(inside, key=lambda o: vols[o]) if inside else outer[0]
        groups[host].append(i)
    out, out_vols = [], []
    for i in outer:
        parts = groups[i]
        if sum(vols[j] for j in parts) <= min_vol:
            continue
        if len(parts) == 1:
            out.append(shells[i])
            out_vols.append(vols[i])
            continue
        pieces = [shells[j] for j in parts]
        offs = np.cumsum([0] + [len(p.verts) for p in pieces[:-1]])
        out.append(Piece(np.concatenate([p.verts for p in pieces]),
                         np.concatenate([p.tris + o for p, o in zip(pieces, offs)]),
                         np.concatenate([p.labels for p in pieces])))
        out_vols.append(surface_volume(out[-1].verts, out[-1].tris) if volumes else None)
    return (out, out_vols) if volumes else out
