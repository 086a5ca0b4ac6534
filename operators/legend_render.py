"""The colour legend composited into final renders (filled in below)."""
from __future__ import annotations


def composite_legend(scene, objects, rgba):
    return rgba
