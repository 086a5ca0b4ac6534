"""Convexifications kept in a file (``cli convexify --save CELLS.npz``, ``--cells`` on sort
and render), tied to the mesh they were made from by a fingerprint of its points and tets,
so a batch job never convexifies the same mesh twice and never uses cells of another mesh."""
from __future__ import annotations

import hashlib
import zipfile
from pathlib import Path

import numpy as np

from ..errors import MeshError
from .result import Convexification

FORMAT = "tetra_convexify.cells/1"


def mesh_fingerprint(mesh) -> str:
    """sha256 of the points (float64) and tets (int64) exactly as the reader returns them."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(mesh.points, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(mesh.tets, dtype=np.int64).tobytes())
    return h.hexdigest()


def save_cells(path, mesh, conv: Convexification) -> None:
    """Write ``conv`` and the fingerprint of ``mesh`` to ``path`` (.npz, no pickles)."""
    path = Path(path)
    if path.suffix.lower() != ".npz":
        raise MeshError("the cells file must end in .npz", path)
    arrays = {f"conv_{k}": v for k, v in conv.to_arrays().items()}
    with open(path, "wb") as fh:
        np.savez_compressed(fh, format=np.array(FORMAT), mesh_sha256=np.array(mesh_fingerprint(mesh)),
                            mesh_tets=np.array(mesh.n_tets), mesh_points=np.array(mesh.n_points), **arrays)


def load_cells(path, mesh) -> Convexification:
    """The convexification saved in ``path``; MeshError when the file is unreadable, not a
    cells file, or made from another mesh than ``mesh``."""
    try:
        with np.load(path, allow_pickle=False) as z:
            d = {k: z[k] for k in z.files}
    except FileNotFoundError:
        raise MeshError("no such cells file", path) from None
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as e:
        raise MeshError(f"not a readable .npz cells file ({e})", path) from None
    if str(d.get("format", "")) != FORMAT:
        raise MeshError(f"not a cells file (expected format {FORMAT!r}; write one with "
                        "'cli convexify MESH --save CELLS.npz')", path)
    if str(d["mesh_sha256"]) != mesh_fingerprint(mesh):
        raise MeshError(f"the cells were made from another mesh ({int(d['mesh_tets'])} tets, "
                        f"{int(d['mesh_points'])} points; this one has {mesh.n_tets} tets, "
                        f"{mesh.n_points} points, or the same counts with other coordinates)", path)
    try:
        return Convexification.from_arrays({k[5:]: v for k, v in d.items() if k.startswith("conv_")})
    except (KeyError, TypeError, ValueError) as e:
        raise MeshError(f"damaged cells file ({e})", path) from None
