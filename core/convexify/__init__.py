"""Convexification (the paper's section 6): the exterior volume between the mesh and its
convex hull or bounding box, cut by planes through concave boundary triangles into convex
imaginary cells (``cutting.convexify``), assembled with their faces and contacts into a
``result.Convexification``; ``check`` verifies one, ``export`` writes its cells.

The cutting heuristic (which plane of the k candidates wins) is ``cut_selection``.
"""
