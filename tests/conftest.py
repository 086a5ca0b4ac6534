"""Shared fixtures. The repository root is importable as the package ``tetra_convexify``
(./run links it into the virtual environment); plain helpers are in helpers.py."""
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = ROOT.parent / "shared" / "data"


@pytest.fixture(scope="session")
def shared_data():
    if not SHARED_DATA.is_dir():
        pytest.skip(f"real meshes not found at {SHARED_DATA}")
    return SHARED_DATA


# Fixtures that start Blender (the bpy module, in a subprocess with the built zip installed).
# A test that uses one is marked ``blender`` automatically, so ``-m "not blender"`` runs
# exactly the tests that need no Blender.
BLENDER_FIXTURES = {"blender_zip", "gpu", "handler_result", "samples"}


def pytest_collection_modifyitems(items):
    for item in items:
        if BLENDER_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.blender)


@pytest.fixture(params=["numpy", "native"])
def kernel(request, monkeypatch):
    """Run the test once per kernel path (core/native's compiled one and the numpy
    reference); the native run fails, not skips, when the library cannot load."""
    from tetra_convexify.core import native

    monkeypatch.setenv(native.ENV_KERNEL, request.param)
    monkeypatch.delenv(native.ENV_LIB, raising=False)
    assert native.kernel() == request.param, native.status()
    return request.param
