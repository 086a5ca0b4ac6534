"""Geometry shared by the stages: triangle planes and slivers, surface topology and
volumes, manifold3d I/O, exact convex hulls, convex polygon clipping.
"""
