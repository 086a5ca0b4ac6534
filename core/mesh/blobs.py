"""Named arrays as compressed .npz bytes and back: how meshes, convexifications and the steps
of a packed time series are kept inside a .blend (no pickles are ever loaded)."""
from __future__ import annotations

import io

import numpy as np


def pack_arrays(arrays: dict) -> bytes:
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return buf.getvalue()


def unpack_arrays(blob) -> dict:
    with np.load(io.BytesIO(bytes(blob)), allow_pickle=False) as z:
        return {k: z[k] for k in z.files}
