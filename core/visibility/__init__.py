"""Visibility ordering: the sort graph over tets and imaginary cells (``sortgraph``), the
per-view MPVO sort with its cycle handling (``mpvo``), the baselines MPVO-NC and centroid
depth (``baselines``), the public dispatch ``sort.sort_view`` and the ray-cast order checker.
"""
