"""Tetra Convexify core: the pipeline without Blender (pure Python, numpy, manifold3d, trimesh).

One package per stage; a package imports only the stages above it in this list and the leaf
modules (``errors``, ``graph``, ``camera``, ``image_io``):

- ``geometry``: triangle planes, surface topology and volumes, exact hulls, manifold3d I/O
- ``mesh``: TetMesh, readers, writers, the split of other cells into tets
- ``convexify``: exterior volume -> imaginary cells -> ``Convexification``
- ``visibility``: sort graph -> per-view order (MPVO and baselines) -> order checker
- ``optics``: transfer functions, pre-integration, lighting
- ``cpu_render``: the exact reference image and the compositor of a given order

Never imports bpy or gpu (tests/test_structure.py checks both rules).
"""
